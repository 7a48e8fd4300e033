"""`lapnav run` on the lockstep clock (--lockstep), as a separate process: what depends on when
things happen in the simulated liver scene, judged against the simulator's truth. The README's
scene, its metrics and reports; the safety rules under injected faults (tool missing, out of the
volume, distortion spikes, tracker cable pull, camera unplug); the controls and the status LEDs.
On that clock time passes only while every thread of the unit waits, so each run takes the
same clock time on any machine, a sanitizer build's included, and these tests share it with
others (tests/CMakeLists.txt)."""
import csv
import json
import math
from pathlib import Path

import pytest

from lapnav_hil import SCENE, frame_log_rows, lapnav_run, lapnav_run_ok, number, scene_with


def runs_of(rows, predicate):
    """Maximal runs of consecutive rows for which predicate holds, as (first, last) rows."""
    runs, start, last = [], None, None
    for r in rows:
        if predicate(r):
            start = start or r
            last = r
        elif start:
            runs.append((start, last))
            start = None
    if start:
        runs.append((start, last))
    return runs


def test_the_readme_scene_reports_every_metric_against_the_truth(tmp_path):
    out = tmp_path / "out"
    p = lapnav_run("--scene", SCENE, "--lockstep", "--headless", "--frames", 60, "--snapshot-every", 30, "--out", out, "--metrics", out / "metrics.json")
    assert p.returncode == 0, p.stderr
    m = json.loads((out / "metrics.json").read_text())
    for key in ("frames", "fps", "latency_ms", "jitter_ms", "overlay_error_px", "overlay_error_mm", "hidden_fraction", "dropped_frames", "rss_mb"):
        assert key in m, key
    for key in ("latency_ms", "jitter_ms"):
        assert set(m[key]) >= {"p50", "p95", "p99", "max"} and m[key]["p50"] <= m[key]["p99"] <= m[key]["max"]
    for key in ("overlay_error_px", "overlay_error_mm"):
        assert set(m[key]) >= {"mean", "p95", "max"} and 0 < m[key]["mean"] <= m[key]["p95"] <= m[key]["max"]
    assert m["frames"] == 60 and m["gl_errors"] == 0 and m["fps"] > 0 and 0 < m["rss_mb"] < 4096
    # Hidden only while starting: frames older than the first pose, before the first sample, or
    # while the filter waits for a second to confirm it.
    assert set(m["hidden_by_reason"]) <= {"frame_too_old", "no_tracker_data", "pose_unconfirmed"}
    assert sum(m["hidden_by_reason"].values()) < 0.1
    # On the lockstep clock drawing takes no time and no frame is late: one screen a period of the
    # 25 Hz video, every frame drawn. Only the frames queued while the devices opened come at once,
    # and the newest of them is drawn.
    stages = m["stages_ms"]
    assert stages["render"]["max"] == 0 and stages["render_period"]["max"] < 41
    assert stages["render_period"]["p50"] == pytest.approx(40, abs=0.5)
    # The scene's calibrations are wrong by ~1 mm (registration) and 0.5 mm (hand-eye): they
    # dominate the tracker's 0.2 mm noise, and eq. 4.17 puts the error near a millimetre.
    parts = m["overlay_error_parts_px"]
    assert parts["calibration"]["mean"] > parts["tracker"]["mean"]
    assert 0.3 < m["overlay_error_mm"]["mean"] < 4
    assert sorted(x.name for x in out.glob("frame_*.png")) == ["frame_000030.png", "frame_000060.png"]
    assert (out / "frame_000030.png").read_bytes()[16:24] == (768).to_bytes(4, "big") + (576).to_bytes(4, "big")
    assert (out / "errors.png").stat().st_size > 1000
    rows = frame_log_rows(out)
    assert len(rows) == 60 and m["frame_log_lost"] == 0
    steady = [int(r["sequence"]) for r in rows if float(r["t_s"]) > 0.1]
    assert steady == list(range(steady[0], steady[0] + len(steady))), steady
    assert all(r["reason"] in ("shown", "frame_too_old", "no_tracker_data", "pose_unconfirmed") for r in rows)
    assert all(r["shown"] == "1" for r in rows[-20:] if r["video"] == "1")
    assert "overlay error of the plan's targets" in p.stdout


def test_with_true_calibrations_only_the_tracker_and_timing_err(tmp_path):
    scene = scene_with(tmp_path, set={"world.calibration_error": {}})
    out = tmp_path / "out"
    m, p = lapnav_run_ok(scene, out, "--lockstep", "--frames", 50)
    rows = [r for r in frame_log_rows(out) if r["shown"] == "1" and r["error_px"] != ""]
    assert len(rows) > 10
    # The unit's lens, hand-eye and registration are the truth: that part is zero but for rounding.
    assert max(number(r, "calibration_px") for r in rows) < 1e-6
    # What is left: 0.2 mm / 0.06 deg of tracker noise through the filter, at ~100 mm from the liver.
    assert m["overlay_error_px"]["mean"] < 3 and m["overlay_error_mm"]["mean"] < 0.6
    for r in rows:
        assert abs(number(r, "error_px") - number(r, "tracker_px")) < number(r, "timing_px") + 0.05


def test_a_registration_error_shows_as_its_size_in_millimetres(tmp_path):
    # The CT shifted 2 mm in the field (no rotation): eq. 4.17 measures the part of the shift
    # across each target's line of sight, so between 0 and 2 mm per target, plus what the
    # noiseless tracker's filter lag and sample dating add.
    scene = scene_with(tmp_path, set={"world.calibration_error": {"seed": 4, "registration_mm": 2.0},
                                   "world.tracker_noise": {"position_sigma_mm": 0.0, "rotation_sigma_deg": 0.0}})
    out = tmp_path / "out"
    m, p = lapnav_run_ok(scene, out, "--lockstep", "--frames", 40)
    parts = m["overlay_error_parts_px"]
    assert 0.5 < m["overlay_error_mm"]["mean"] < 2.3 and m["overlay_error_mm"]["max"] < 2.6
    assert parts["tracker"]["mean"] < 0.25 * parts["calibration"]["mean"]


@pytest.mark.parametrize("fault,reason", [("missing", "tool_missing"), ("oov", "out_of_volume")])
def test_a_sensor_not_seen_hides_the_overlay_and_it_comes_back(tmp_path, fault, reason):
    # The laparoscope's sensor goes missing (or leaves the tracker's volume) for 0.5 s at the end of every 2 s.
    scene = scene_with(tmp_path, set={"tracker.device": f"sim:aurora?tools=2&seed=3&faults={fault}=2:0.5"})
    out = tmp_path / "out"
    m, p = lapnav_run_ok(scene, out, "--lockstep", "--duration", 9)
    rows = [r for r in frame_log_rows(out) if r["video"] == "1"]
    # The overlay's hidden stretches after the start; whole faults only, not one the run's end cuts.
    hidden = [h for h in runs_of(rows, lambda r: r["shown"] == "0") if h[0] is not rows[0] and h[1] is not rows[-1]]
        # The fault's reason, then the filter's wait for a second sample to confirm the sensor back.
    for first, last in hidden:
        reasons = [r["reason"] for r in rows[rows.index(first):rows.index(last) + 1]]
        assert reasons[0] == reason and set(reasons) <= {reason, "pose_unconfirmed"}, reasons
    # Every fault of the 9 s (at 1.5, 3.5, 5.5 and 7.5 s after tracking began).
    assert len(hidden) == 4, [r["reason"] for r in rows]
    period = max(float(b["t_capture_ns"]) - float(a["t_capture_ns"]) for a, b in zip(rows, rows[1:])) / 1e9
    for first, last in hidden:
        # By capture time (what the gate judges): 0.5 s, give or take the frame period and the
        # tracker's 25 ms at either end.
        span = (float(last["t_capture_ns"]) - float(first["t_capture_ns"])) / 1e9
        assert abs(span - 0.5) < period + 0.06, span
    # Two seconds apart: none missed.
    for a, b in zip(hidden, hidden[1:]):
        apart = (float(b[0]["t_capture_ns"]) - float(a[0]["t_capture_ns"])) / 1e9
        assert abs(apart - 2.0) < period + 0.06, apart
    # Between the faults the overlay is back, and never shown with a pose older than the limit.
    assert rows[-1]["shown"] == "1" or rows[-1]["reason"] == reason
    shown = [r for r in rows if r["shown"] == "1"]
    assert len(shown) > len(rows) / 2 and max(number(r, "pose_age_ms") for r in shown) <= 100
    # A quarter of the frames fall in a fault (0.5 s in 2), within three binomial deviations.
    share = sum(r["reason"] == reason for r in rows) / len(rows)
    assert abs(share - 0.25) < 3 * math.sqrt(0.25 * 0.75 / len(rows)), (share, len(rows))


def test_distortion_spikes_are_gated_and_never_drawn(tmp_path):
    # 10 % of the replies put the sensor 10 mm off (metal near the field): drawn, that would move
    # the overlay by ~50 px. The filter's gate rejects them; the overlay hides for those frames.
    # At that rate some come two in a row, which look like a move: the filter tries a candidate
    # track, the next good reply refutes it, and the candidate is never drawn. (The spikes are
    # drawn per reply from the seed: these replies are the same in every run.)
    scene = scene_with(tmp_path, set={"tracker.device": "sim:aurora?tools=2&seed=3&faults=jump=0.1", "world.calibration_error": {}})
    out = tmp_path / "out"
    m, p = lapnav_run_ok(scene, out, "--lockstep", "--duration", 12)
    f = m["filter"]
    assert f["rejected_gate"] >= 20 and m["hidden_by_reason"].get("gate_rejected", 0) > 0, f
    assert f["reacquisitions_refuted"] >= 1 and f["reacquisitions_confirmed"] == 0, f
    # Shown between the spikes' hidden frames: most of the 300.
    shown = [r for r in frame_log_rows(out) if r["shown"] == "1" and r["max_error_px"] != ""]
    assert len(shown) > 200 and max(number(r, "max_error_px") for r in shown) < 8


def test_a_tracker_cable_pull_hides_the_overlay_until_the_link_is_back(tmp_path):
    scene = scene_with(tmp_path, set={"tracker.device": "sim:aurora?tools=2&seed=3&faults=unplug=1.5:1"})
    out = tmp_path / "out"
    m, p = lapnav_run_ok(scene, out, "--lockstep", "--duration", 7)
    assert m["tracker_link"]["link_losses"] >= 1 and m["tracker_link"]["reconnects"] >= 1
    rows = [r for r in frame_log_rows(out) if r["video"] == "1"]
    lost = runs_of(rows, lambda r: r["shown"] == "0" and r["reason"] in ("pose_stale", "tracker_link_down"))
    assert len(lost) == 1, [r["reason"] for r in rows]
    first, last = lost[0]
    # Stale within the 100 ms limit: every shown frame's pose is younger than that.
    assert max(number(r, "pose_age_ms") for r in rows if r["shown"] == "1") <= 100
    # The unplugged second, then the back-off's next try (100, 200, 400, 800 ms apart: 1.5 s after
    # the pull) and the handshake.
    assert 1.0 < (float(last["t_capture_ns"]) - float(first["t_capture_ns"])) / 1e9 < 2.5
    assert rows[-1]["shown"] == "1"  # back after the reconnect


def test_a_camera_unplug_shows_no_video_and_recovers(tmp_path):
    scene = scene_with(tmp_path, set={"world.video": {"timestamp_jitter_us": 150, "unplug_after_s": 1.5, "replug_after_s": 1.0}})
    out = tmp_path / "out"
    m, p = lapnav_run_ok(scene, out, "--lockstep", "--duration", 6)
    assert m["capture"]["device_losses"] >= 1 and m["capture"]["reconnects"] >= 1
    rows = frame_log_rows(out)
    # One stretch without video: the unplugged second, then the back-off's next try (100, 200,
    # 400, 800 ms apart: 1.5 s after the loss was seen).
    gaps = runs_of(rows, lambda r: r["reason"] == "no_video")
    assert len(gaps) == 1, [r["reason"] for r in rows]
    first, last = gaps[0]
    assert 1.0 < float(last["t_s"]) - float(first["t_s"]) < 2.0
    after = [r for r in rows[rows.index(last) + 1:] if r["video"] == "1"]
    assert len(after) > 5 and after[-1]["shown"] == "1"


def controls(pedals):
    """A scripted foot switch with all three pedals, and simulated GPIO buttons and LEDs."""
    return {"debounce_ms": 20,
            "foot_switch": {"device": "sim", "script": pedals, "pedals": {"01": "toggle_overlay", "02": "cycle_layers", "04": "capture_pose"}},
            "gpio": {"device": "sim", "script": "", "buttons": {"17": "toggle_overlay"}, "leds": {"ok": 22, "warning": 23, "fault": 24}}}


def test_the_foot_switch_toggles_the_overlay_cycles_layers_and_captures_a_pose(tmp_path):
    scene = scene_with(tmp_path, set={"controls": controls("1.0:01,1.2:00,2.5:01,2.7:00,3.0:04,3.1:00,3.5:02,3.7:00")})
    out = tmp_path / "out"
    m, p = lapnav_run_ok(scene, out, "--lockstep", "--duration", 5)
    assert (m["controls"]["toggle_overlay"], m["controls"]["cycle_layers"], m["controls"]["capture_pose"]) == (2, 1, 1)
    rows = [r for r in frame_log_rows(out) if r["video"] == "1"]
    off = runs_of(rows, lambda r: r["reason"] == "switched_off")
    assert len(off) == 1
    # Off from the press (1.0 s, plus the 20 ms debounce and a frame) to the next (2.5 s).
    period = max(float(b["t_s"]) - float(a["t_s"]) for a, b in zip(rows, rows[1:]))
    assert abs(float(off[0][0]["t_s"]) - 1.02) < period + 0.05 and abs(float(off[0][1]["t_s"]) - 2.52) < period + 0.05
    assert {r["layers"] for r in rows if float(r["t_s"]) < 3.4} == {"labels+tools"}
    # The cycle's next, labels alone, from the first frame after the press (3.5 s, plus the debounce).
    assert {r["layers"] for r in rows if float(r["t_s"]) > 3.52 + period} == {"labels"}
    with open(out / "captured_poses.csv") as f:
        captured = list(csv.DictReader(f))
    assert len(captured) == 1 and Path(captured[0]["image"]).exists()
    # The pose captured is the one that frame was drawn with.
    frame = next(r for r in rows if r["t_capture_ns"] == captured[0]["t_capture_ns"])
    assert abs(float(frame["sensor_x_mm"]) - float(captured[0]["x_mm"])) < 1e-3
    # The status LED: lit as the tracking starts (a fault until a pose, a warning until it is
    # confirmed), then ok for good, the surgeon's switching off included (not a warning).
    lights = m["controls"]["status_lights"]
    assert lights[-1][1] == "ok" and all(t < 0.2 for t, _ in lights), lights


def test_the_status_leds_show_a_tracker_fault_and_its_end(tmp_path):
    scene = scene_with(tmp_path, set={"tracker.device": "sim:aurora?tools=2&seed=3&faults=unplug=1.5:1", "controls": controls("")})
    out = tmp_path / "out"
    m, p = lapnav_run_ok(scene, out, "--lockstep", "--duration", 6)
    lights = json.loads((out / "m.json").read_text())["controls"]["status_lights"]
    names = [name for _, name in lights]
    assert "ok" in names
    # At the pull (1.5 s after tracking began): a fault (link down) within a tracker period or two,
    # then, once reconnected, ok again: after the unplugged second, and for good.
    after_pull = [(t, name) for t, name in lights if t > 1.0]
    assert after_pull[0][1] == "fault" and 1.5 <= after_pull[0][0] < 1.6, lights
    assert after_pull[-1][1] == "ok" and after_pull[-1][0] > after_pull[0][0] + 1.0, lights


def test_the_world_drives_a_simulated_minibird_too(tmp_path):
    """The same scene with a flock of two MiniBirds (the real bird driver on the emulator's pty):
    the overlay follows the world as with the Aurora."""
    scene = scene_with(tmp_path, set={"tracker.device": "sim:minibird?tools=2&seed=3", "tracker.camera_sensor": "bird1",
                                  "tracker.instrument": "bird2", "world.calibration_error": {}})
    out = tmp_path / "out"
    m, p = lapnav_run_ok(scene, out, "--lockstep", "--frames", 50)
    # Hidden only while starting.
    assert set(m["hidden_by_reason"]) <= {"frame_too_old", "no_tracker_data", "pose_unconfirmed"}, m["hidden_by_reason"]
    assert sum(m["hidden_by_reason"].values()) < 0.1
    assert m["overlay_error_px"]["count"] > 50
    assert m["overlay_error_px"]["mean"] < 4 and m["overlay_error_parts_px"]["calibration"]["max"] < 1e-6
