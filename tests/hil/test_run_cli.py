"""`lapnav run` as a separate process, where what is checked depends on when things happen:
the README's simulated liver scene, its metrics and reports against the simulator's truth, the
safety rules under injected faults (tracker tool missing, tracker cable pull, camera unplug),
the controls and the service's watchdog, and the latency/jitter rig: the Python Aurora emulator
on a real pty, stepping the laparoscope's pose from outside the process, and the frame log
telling when the first presented frame showed each step. These run alone on the machine
(tests/CMakeLists.txt); the checks that do not depend on timing are in test_run_scene_cli.py."""
import csv
import json
import math
import os
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from emulators import PyAurora, _now
from lapnav_hil import LAPNAV, SCENE, frame_log_rows, lapnav_run, lapnav_run_ok, number, scene_with, write_opencv_camera

REPORTS = Path(LAPNAV).resolve().parents[1] / "reports"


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
    p = lapnav_run("--scene", SCENE, "--headless", "--frames", 60, "--snapshot-every", 30, "--out", out, "--metrics", out / "metrics.json")
    assert p.returncode == 0, p.stderr
    m = json.loads((out / "metrics.json").read_text())
    for key in ("frames", "fps", "latency_ms", "jitter_ms", "overlay_error_px", "overlay_error_mm", "hidden_fraction", "dropped_frames", "rss_mb"):
        assert key in m, key
    for key in ("latency_ms", "jitter_ms"):
        assert set(m[key]) >= {"p50", "p95", "p99", "max"} and m[key]["p50"] <= m[key]["p99"] <= m[key]["max"]
    for key in ("overlay_error_px", "overlay_error_mm"):
        assert set(m[key]) >= {"mean", "p95", "max"} and 0 < m[key]["mean"] <= m[key]["p95"] <= m[key]["max"]
    assert m["frames"] == 60 and m["gl_errors"] == 0 and m["fps"] > 0 and 0 < m["rss_mb"] < 4096
    # Hidden only while starting (frames older than the first pose) or, on a slow build (ASan),
    # when the simulated camera falls behind the scene's 200 ms video timeout.
    assert set(m["hidden_by_reason"]) <= {"frame_too_old", "no_tracker_data", "no_video"}
    assert sum(share for reason, share in m["hidden_by_reason"].items() if reason != "no_video") < 0.1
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
    assert all(r["reason"] in ("shown", "frame_too_old", "no_tracker_data", "no_video") for r in rows)
    assert all(r["shown"] == "1" for r in rows[-20:] if r["video"] == "1")
    assert "overlay error of the plan's targets" in p.stdout



def test_the_frame_log_is_on_disk_while_the_unit_runs_and_a_killed_run_keeps_it(tmp_path):
    """frames.csv is written as the screens are shown (flushed every 200 ms), not at exit: a
    unit that dies (SIGKILL: no exit handler runs) keeps every row it had written, each whole."""
    out = tmp_path / "out"
    p = subprocess.Popen([LAPNAV, "run", "--scene", SCENE, "--duration", "120", "--out", out],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    seen = 0
    try:
        deadline = time.monotonic() + 90
        while seen < 30 and time.monotonic() < deadline and p.poll() is None:
            time.sleep(0.2)
            if (out / "frames.csv").exists():
                seen = (out / "frames.csv").read_text().count("\n") - 1
    finally:
        p.kill()
        _, err = p.communicate()
    assert seen >= 30, err
    rows = frame_log_rows(out)
    assert len(rows) >= seen
    assert all(None not in r.values() and r["reason"] and float(r["t_s"]) >= 0 for r in rows)
    assert [int(r["t_composed_ns"]) for r in rows] == sorted(int(r["t_composed_ns"]) for r in rows)

def test_with_true_calibrations_only_the_tracker_and_timing_err(tmp_path):
    scene = scene_with(tmp_path, set={"world.calibration_error": {}})
    out = tmp_path / "out"
    m, p = lapnav_run_ok(scene, out, "--frames", 50)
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
    # noiseless tracker's filter lag and sample dating add (a few tenths on a slow build).
    scene = scene_with(tmp_path, set={"world.calibration_error": {"seed": 4, "registration_mm": 2.0},
                                   "world.tracker_noise": {"position_sigma_mm": 0.0, "rotation_sigma_deg": 0.0}})
    out = tmp_path / "out"
    m, p = lapnav_run_ok(scene, out, "--frames", 40)
    parts = m["overlay_error_parts_px"]
    assert 0.5 < m["overlay_error_mm"]["mean"] < 2.3 and m["overlay_error_mm"]["max"] < 2.6
    assert parts["tracker"]["mean"] < 0.25 * parts["calibration"]["mean"]


@pytest.mark.parametrize("fault,reason", [("missing", "tool_missing"), ("oov", "out_of_volume")])
def test_a_sensor_not_seen_hides_the_overlay_and_it_comes_back(tmp_path, fault, reason):
    # The laparoscope's sensor goes missing (or leaves the tracker's volume) for 0.5 s at the end of every 2 s.
    scene = scene_with(tmp_path, set={"tracker.device": f"sim:aurora?tools=2&seed=3&faults={fault}=2:0.5"})
    out = tmp_path / "out"
    m, p = lapnav_run_ok(scene, out, "--duration", 9)
    rows = [r for r in frame_log_rows(out) if r["video"] == "1"]
    # The overlay's hidden stretches that the fault caused (a slow build may say "stale" for a frame
    # or two of one); whole faults only, not one the run's start or end cuts.
    def caused(run):
        inside = rows[rows.index(run[0]):rows.index(run[1]) + 1]
        return any(r["reason"] == reason for r in inside)
    hidden = [h for h in runs_of(rows, lambda r: r["shown"] == "0") if caused(h) and h[0] is not rows[0] and h[1] is not rows[-1]]
    assert len(hidden) >= 2, [r["reason"] for r in rows]
    period = max(float(b["t_capture_ns"]) - float(a["t_capture_ns"]) for a, b in zip(rows, rows[1:])) / 1e9
    for first, last in hidden:
        # By capture time (what the gate judges): 0.5 s, give or take the frame period and the
        # tracker's 25 ms at either end.
        span = (float(last["t_capture_ns"]) - float(first["t_capture_ns"])) / 1e9
        assert abs(span - 0.5) < period + 0.06, span
    # Two seconds apart, or a whole number of times that: a slow build (ASan, a few video frames a
    # second) may have no frame inside one fault; but a frame surely inside a fault between is hidden.
    def captured_s(r):
        return float(r["t_capture_ns"]) / 1e9
    for a, b in zip(hidden, hidden[1:]):
        apart = captured_s(b[0]) - captured_s(a[0])
        assert round(apart / 2.0) >= 1 and abs(apart - 2.0 * round(apart / 2.0)) < period + 0.06, apart
        for k in range(1, round(apart / 2.0)):
            start = captured_s(a[0]) + 2.0 * k
            inside = [r for r in rows if start + period + 0.06 < captured_s(r) < start + 0.5 - period - 0.06]
            assert all(r["shown"] == "0" for r in inside), (start, [r["reason"] for r in inside])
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
    m, p = lapnav_run_ok(scene, out, "--duration", 12)
    f = m["filter"]
    assert f["rejected_gate"] >= 20 and m["hidden_by_reason"].get("gate_rejected", 0) > 0, f
    assert f["reacquisitions_refuted"] >= 1 and f["reacquisitions_confirmed"] == 0, f
    # A slow build (ASan, two cores shared) draws few frames between the spikes' hidden ones.
    shown = [r for r in frame_log_rows(out) if r["shown"] == "1" and r["max_error_px"] != ""]
    assert len(shown) > 10 and max(number(r, "max_error_px") for r in shown) < 8


def test_a_tracker_cable_pull_hides_the_overlay_until_the_link_is_back(tmp_path):
    scene = scene_with(tmp_path, set={"tracker.device": "sim:aurora?tools=2&seed=3&faults=unplug=1.5:1"})
    out = tmp_path / "out"
    m, p = lapnav_run_ok(scene, out, "--duration", 7)
    assert m["tracker_link"]["link_losses"] >= 1 and m["tracker_link"]["reconnects"] >= 1
    rows = [r for r in frame_log_rows(out) if r["video"] == "1"]
    lost = runs_of(rows, lambda r: r["shown"] == "0" and r["reason"] in ("pose_stale", "tracker_link_down"))
    assert len(lost) == 1, [r["reason"] for r in rows]
    first, last = lost[0]
    # Stale within the 100 ms limit: every shown frame's pose is younger than that.
    assert max(number(r, "pose_age_ms") for r in rows if r["shown"] == "1") <= 100
    assert 0.9 < (float(last["t_capture_ns"]) - float(first["t_capture_ns"])) / 1e9 < 6
    assert rows[-1]["shown"] == "1"  # back after the reconnect


def test_a_camera_unplug_shows_no_video_and_recovers(tmp_path):
    scene = scene_with(tmp_path, set={"world.video": {"timestamp_jitter_us": 150, "unplug_after_s": 1.5, "replug_after_s": 1.0}})
    out = tmp_path / "out"
    m, p = lapnav_run_ok(scene, out, "--duration", 6)
    assert m["capture"]["device_losses"] >= 1 and m["capture"]["reconnects"] >= 1
    rows = frame_log_rows(out)
    # The unplugged second (and the reconnect's back-off); a slow build (ASan) may add short gaps
    # where the simulated camera falls behind the 200 ms timeout.
    gaps = sorted(runs_of(rows, lambda r: r["reason"] == "no_video"), key=lambda g: float(g[1]["t_s"]) - float(g[0]["t_s"]))
    first, last = gaps[-1]
    assert 0.8 < float(last["t_s"]) - float(first["t_s"]) < 4
    assert all(float(b["t_s"]) - float(a["t_s"]) < 0.5 for a, b in gaps[:-1])
    after = [r for r in rows[rows.index(last) + 1:] if r["video"] == "1"]
    assert len(after) > 5 and after[-1]["shown"] == "1"


class SteppingAurora(PyAurora):
    """One tool that holds still and jumps 20 mm along x and back every `period` seconds. Each
    step's first reply is timed as the rig would time the wire: when its last byte was written."""

    def __init__(self, period=0.5):
        super().__init__(tools=1, seed=1)
        self.period = period
        self.step_written = {}  # step index -> CLOCK_MONOTONIC seconds of its first reply's last byte
        self.step_of_reply = None

    def pose(self, handle, frame):
        step = int(frame / self.RATE_HZ / self.period)
        self.step_of_reply = step
        return [20.0 * (step % 2), 0.0, -300.0], (1.0, 0.0, 0.0, 0.0)

    def handle(self, line):
        self.step_of_reply = None
        super().handle(line)
        if self.step_of_reply is not None and self.step_of_reply not in self.step_written:
            self.step_written[self.step_of_reply] = _now()


def rig_scene(tmp_path, port):
    """Real devices as the unit sees them: the tracker on a pty, the simulated capture card's test
    pattern, calibration files; no world."""
    camera = tmp_path / "camera.yaml"
    write_opencv_camera(camera, np.array([[560.0, 0, 383.5], [0, 560.0, 287.5], [0, 0, 1]]), 768, 576)
    (tmp_path / "hand_eye.yaml").write_text("T_sensor_camera: {translation_mm: [0, 0, 0], rotation_wxyz: [1, 0, 0, 0]}\n")
    (tmp_path / "registration.yaml").write_text("T_field_ct: {translation_mm: [0, 0, 0], rotation_wxyz: [1, 0, 0, 0]}\n")
    # No gate and a fast filter: the rig times the software, not the filter's smoothing.
    (tmp_path / "filter.yaml").write_text("filter:\n  responsiveness_hz: 40\n  gate_probability: 1\n")
    scene = tmp_path / "rig.yaml"
    scene.write_text(f"""name: latency rig
tracker: {{device: "{port}", camera_sensor: "0A", filter: filter.yaml}}
video: {{device: "sim:pattern", format: YUYV, size: 768x576, fps: 25}}
calibration: {{camera: camera.yaml, hand_eye: hand_eye.yaml, registration: registration.yaml}}
layers: [video, hud]
realtime: {{fifo: false}}
""")
    return scene


def write_histogram(values_ms, path, title):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.hist(values_ms, bins=30)
    ax.set_xlabel("ms")
    ax.set_ylabel("count")
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def percentile(values, p):
    v = sorted(values)
    return v[max(0, math.ceil(p * len(v)) - 1)]


def test_latency_rig_pose_steps_from_outside_the_process(tmp_path):
    emu = SteppingAurora(period=0.5)
    emu.start()
    out = tmp_path / "out"
    try:
        m, p = lapnav_run_ok(rig_scene(tmp_path, emu.slave_path), out, "--duration", 8)
    finally:
        emu.stop()
    rows = [r for r in frame_log_rows(out) if r["video"] == "1" and r["sensor_x_mm"] != ""]
    assert rows and all(r["shown"] == "1" for r in rows[5:])  # calibrated, tracked: the overlay is up
    # Each step after the first: the first presented frame whose pose shows it (within 2 mm).
    latencies, checked = [], 0
    for step, written in sorted(emu.step_written.items()):
        if step == 0:
            continue
        x_new = 20.0 * (step % 2)
        later = [r for r in rows if int(r["t_composed_ns"]) / 1e9 > written]
        first = next((r for r in later if abs(number(r, "sensor_x_mm") - x_new) < 2), None)
        if first is None:
            assert written > int(rows[-1]["t_composed_ns"]) / 1e9 - 0.3, f"step {step} never shown"
            continue
        checked += 1
        latencies.append((int(first["t_composed_ns"]) / 1e9 - written) * 1e3)
        # Correctness: no frame composed before the step's bytes were written showed it.
        earlier = [r for r in rows if int(r["t_composed_ns"]) / 1e9 < written and int(r["t_composed_ns"]) / 1e9 > written - 0.4]
        assert all(abs(number(r, "sensor_x_mm") - x_new) > 2 for r in earlier), step
    assert checked >= 10
    REPORTS.mkdir(parents=True, exist_ok=True)
    with open(REPORTS / "latency_rig.csv", "w") as f:
        f.write("step_latency_ms\n" + "".join(f"{x:.3f}\n" for x in latencies))
    write_histogram(latencies, REPORTS / "latency_rig.png", "pose step (last byte on the wire) to the first frame showing it")
    summary = {"p50": percentile(latencies, 0.5), "p95": percentile(latencies, 0.95), "p99": percentile(latencies, 0.99),
               "max": max(latencies), "render_jitter_ms": m["jitter_ms"], "tracker_period_ms": m["stages_ms"]["tracker_sample_period"],
               "tracker_reply_period_ms": m["stages_ms"]["tracker_reply_period"]}
    (REPORTS / "latency_rig.json").write_text(json.dumps(summary, indent=2))
    print("latency rig:", json.dumps(summary))
    # A step can only show in a frame captured after it: at least the rest of a tracker period.
    assert min(latencies) > 0


def test_fault_rig_garbage_and_silence_from_outside(tmp_path):
    """Garbage on the wire is survived without hiding; silence hides the overlay within the limit
    and it returns once replies come again."""

    class SilentAurora(SteppingAurora):
        def __init__(self):
            super().__init__(period=1000)  # still
            self.garbage = 0.05
            self.silent = (None, None)

        def send(self, data):
            a, b = self.silent
            if a is not None and a <= _now() < b:
                return
            super().send(data)

    emu = SilentAurora()
    emu.start()
    out = tmp_path / "out"

    def go_silent():
        time.sleep(3.0)
        emu.silent = (_now(), _now() + 1.0)

    threading.Thread(target=go_silent, daemon=True).start()
    try:
        m, p = lapnav_run_ok(rig_scene(tmp_path, emu.slave_path), out, "--duration", 7)
    finally:
        emu.stop()
    a, b = emu.silent
    assert a is not None
    rows = [r for r in frame_log_rows(out) if r["video"] == "1"]
    assert m["tracker_link"]["resyncs"] + m["tracker_link"]["crc_errors"] + m["tracker_link"]["malformed"] > 0
    # Hidden while silent, by 100 ms (the limit) plus a frame and a tracker period after it began.
    hidden_by = a + 0.1 + 0.04 + 0.025 + 0.05
    during = [r for r in rows if hidden_by < int(r["t_capture_ns"]) / 1e9 < b]
    assert during and all(r["shown"] == "0" for r in during), [(r["reason"]) for r in during]
    assert any(r["shown"] == "1" for r in rows if int(r["t_capture_ns"]) / 1e9 > b + 1.5)
    recovered = next(int(r["t_composed_ns"]) / 1e9 for r in rows if int(r["t_capture_ns"]) / 1e9 > b and r["shown"] == "1")
    print(f"fault rig: overlay back {1e3 * (recovered - b):.0f} ms after the tracker spoke again")
    REPORTS.mkdir(parents=True, exist_ok=True)
    with open(REPORTS / "fault_rig_silence.csv", "w") as f:
        f.write(f"silence_s,recovery_ms\n{b - a:.3f},{1e3 * (recovered - b):.1f}\n")


def test_as_a_systemd_service_it_says_ready_and_feeds_the_watchdog(tmp_path):
    """The service manager's end of config/systemd/lapnav.service (Type=notify, WatchdogSec):
    a datagram socket named by NOTIFY_SOCKET."""
    import socket
    path = str(tmp_path / "notify")
    manager = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    manager.bind(path)
    manager.settimeout(0.2)
    messages, done = [], threading.Event()

    def listen():  # as systemd does, while the service runs
        while not done.is_set():
            try:
                messages.append(manager.recv(64).decode())
            except socket.timeout:
                pass

    listener = threading.Thread(target=listen)
    listener.start()
    env = dict(os.environ, NOTIFY_SOCKET=path, WATCHDOG_USEC="400000")
    try:
        p = subprocess.run([LAPNAV, "run", "--scene", str(scene_with(tmp_path)), "--duration", "3"], capture_output=True, text=True, timeout=120, env=env)
    finally:
        done.set()
        listener.join()
    assert p.returncode == 0, p.stderr
    assert messages[0] == "READY=1" and messages[-1] == "STOPPING=1", messages
    # Pinged at least every 200 ms (half of WATCHDOG_USEC) while the loop ran its ~3 s.
    assert messages.count("WATCHDOG=1") >= 8, messages


def controls(pedals):
    """A scripted foot switch with all three pedals, and simulated GPIO buttons and LEDs."""
    return {"debounce_ms": 20,
            "foot_switch": {"device": "sim", "script": pedals, "pedals": {"01": "toggle_overlay", "02": "cycle_layers", "04": "capture_pose"}},
            "gpio": {"device": "sim", "script": "", "buttons": {"17": "toggle_overlay"}, "leds": {"ok": 22, "warning": 23, "fault": 24}}}


def test_the_foot_switch_toggles_the_overlay_cycles_layers_and_captures_a_pose(tmp_path):
    scene = scene_with(tmp_path, set={"controls": controls("1.0:01,1.2:00,2.5:01,2.7:00,3.0:04,3.1:00,3.5:02,3.7:00")})
    out = tmp_path / "out"
    m, p = lapnav_run_ok(scene, out, "--duration", 5)
    assert (m["controls"]["toggle_overlay"], m["controls"]["cycle_layers"], m["controls"]["capture_pose"]) == (2, 1, 1)
    rows = [r for r in frame_log_rows(out) if r["video"] == "1"]
    off = runs_of(rows, lambda r: r["reason"] == "switched_off")
    assert len(off) == 1
    # Off from the press (1.0 s, plus the 20 ms debounce and a frame) to the next (2.5 s).
    period = max(float(b["t_s"]) - float(a["t_s"]) for a, b in zip(rows, rows[1:]))
    assert abs(float(off[0][0]["t_s"]) - 1.02) < period + 0.05 and abs(float(off[0][1]["t_s"]) - 2.52) < period + 0.05
    assert {r["layers"] for r in rows if float(r["t_s"]) < 3.4} == {"labels+tools"}
    # The cycle's next, labels alone, from the first frame started after the press (3.5 s, plus the
    # debounce): a frame starts once the one before is composed, and a loaded build (ASan) may take
    # half a second to draw one.
    assert {b["layers"] for a, b in zip(rows, rows[1:]) if float(a["t_s"]) > 3.57} == {"labels"}
    with open(out / "captured_poses.csv") as f:
        captured = list(csv.DictReader(f))
    assert len(captured) == 1 and Path(captured[0]["image"]).exists()
    # The pose captured is the one that frame was drawn with.
    frame = next(r for r in rows if r["t_capture_ns"] == captured[0]["t_capture_ns"])
    assert abs(float(frame["sensor_x_mm"]) - float(captured[0]["x_mm"])) < 1e-3
    # The status LED: ok while tracking, the surgeon's switching off included (not a warning).
    # A slow build also misses frames ("no video", a fault) at any time; so, from the first
    # switched-off frame to the frame after the last: no warning, and ok lit at some point.
    lights = m["controls"]["status_lights"]
    t0, last = float(off[0][0]["t_s"]), rows.index(off[0][1])
    t1 = float(rows[last + 1]["t_s"]) if last + 1 < len(rows) else math.inf
    before = [name for at, name in lights if at < t0]
    during = [name for at, name in lights if t0 <= at <= t1]
    assert "warning" not in during and "ok" in before[-1:] + during, lights


def test_the_status_leds_show_a_tracker_fault_and_its_end(tmp_path):
    scene = scene_with(tmp_path, set={"tracker.device": "sim:aurora?tools=2&seed=3&faults=unplug=1.5:1", "controls": controls("")})
    out = tmp_path / "out"
    m, p = lapnav_run_ok(scene, out, "--duration", 6)
    lights = json.loads((out / "m.json").read_text())["controls"]["status_lights"]
    names = [name for _, name in lights]
    assert "ok" in names
    # After the pull (1.5 s after tracking began): a warning (stale pose) or a fault (link down),
    # then ok again once reconnected.
    after_pull = [(t, name) for t, name in lights if t > 1.0 and name != "ok"]
    assert after_pull, lights
    assert any(name == "ok" and t > after_pull[0][0] + 0.9 for t, name in lights)


class PulledAurora(SteppingAurora):
    """The rig's cable pull: the pty goes away (the unit reads an I/O error) and, `down_s` later,
    a new one appears under the same path, as a USB-serial adapter re-enumerates under its udev
    name, with the device powered up again (it needs its handshake anew)."""

    def __init__(self, link):
        super().__init__(period=1000)  # still
        self.link = link
        self.lock = threading.Lock()
        self.pulled = False
        os.symlink(self.slave_path, link)

    def pull(self):
        with self.lock:
            self.pulled = True
            os.close(self.master)
            os.close(self._keeper)
            os.remove(self.link)

    def replug(self):
        with self.lock:
            master, slave = os.openpty()
            import tty
            tty.setraw(slave)
            self.master, self._keeper, self.slave_path = master, slave, os.ttyname(slave)
            self.tracking, self.line = False, b""
            for h in self.handles.values():
                h["init"] = h["enabled"] = False
            os.symlink(self.slave_path, self.link)
            self.pulled = False

    def send(self, data):
        if not self.pulled:
            super().send(data)

    def _run(self):
        import select
        while not self._stop.is_set():
            with self.lock:
                if self.pulled:
                    ready = []
                else:
                    ready, _, _ = select.select([self.master], [], [], 0.005)
                    data = os.read(self.master, 4096) if ready else b""
                    if data:
                        self.on_bytes(data)
            if self.pulled:
                time.sleep(0.005)

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=2)
        if not self.pulled:
            os.close(self.master)
            os.close(self._keeper)
            os.remove(self.link)


def test_fault_rig_cable_pull_from_outside(tmp_path):
    emu = PulledAurora(str(tmp_path / "tracker"))
    emu.start()
    times = {}

    def pull_and_replug():
        time.sleep(3.0)
        emu.pull()
        times["pulled"] = _now()
        time.sleep(1.0)
        emu.replug()
        times["replugged"] = _now()

    threading.Thread(target=pull_and_replug, daemon=True).start()
    out = tmp_path / "out"
    try:
        m, p = lapnav_run_ok(rig_scene(tmp_path, emu.link), out, "--duration", 8)
    finally:
        emu.stop()
    assert m["tracker_link"]["link_losses"] >= 1 and m["tracker_link"]["reconnects"] >= 1, m["tracker_link"]
    rows = [r for r in frame_log_rows(out) if r["video"] == "1"]
    pulled, replugged = times["pulled"], times["replugged"]
    # Hidden within the limit after the pull (100 ms, a frame and a tracker period), until the replug.
    during = [r for r in rows if pulled + 0.2 < int(r["t_capture_ns"]) / 1e9 < replugged]
    assert during and all(r["shown"] == "0" for r in during), [r["reason"] for r in during]
    back = next((int(r["t_composed_ns"]) / 1e9 for r in rows if int(r["t_capture_ns"]) / 1e9 > replugged and r["shown"] == "1"), None)
    assert back is not None, "the overlay never came back"
    print(f"fault rig: cable pulled for {replugged - pulled:.2f} s, overlay back {1e3 * (back - replugged):.0f} ms after the replug")
    REPORTS.mkdir(parents=True, exist_ok=True)
    with open(REPORTS / "fault_rig_cable_pull.csv", "w") as f:
        f.write(f"down_s,recovery_ms\n{replugged - pulled:.3f},{1e3 * (back - replugged):.1f}\n")


def test_the_world_drives_a_simulated_minibird_too(tmp_path):
    """The same scene with a flock of two MiniBirds (the real bird driver on the emulator's pty):
    the overlay follows the world as with the Aurora."""
    scene = scene_with(tmp_path, set={"tracker.device": "sim:minibird?tools=2&seed=3", "tracker.camera_sensor": "bird1",
                                  "tracker.instrument": "bird2", "world.calibration_error": {}})
    out = tmp_path / "out"
    m, p = lapnav_run_ok(scene, out, "--frames", 50)
    # Hidden only while starting, or where a slow build's simulated camera misses the video timeout.
    assert set(m["hidden_by_reason"]) <= {"frame_too_old", "no_tracker_data", "no_video"}, m["hidden_by_reason"]
    assert sum(share for reason, share in m["hidden_by_reason"].items() if reason != "no_video") < 0.1
    assert m["overlay_error_px"]["count"] > 50
    assert m["overlay_error_px"]["mean"] < 4 and m["overlay_error_parts_px"]["calibration"]["max"] < 1e-6
