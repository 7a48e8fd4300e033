"""`lapnav run --replay DIR --fast`: a session recorded by `lapnav run --record` on the lockstep
clock, played back through the unit's drivers (the tracker's bytes through a pty, the frames
through the simulated capture card, the foot switch's actions as recorded), composes the
recorded screens: frame by frame the same video frame, the same pose and the same shown/hidden
decision, compared with the recorded frame log as Foxglove's reader (@mcap/core) reads it. Also
a recording cut short, and the refusals.
A wall-clock recording replayed at its recorded timing: test_record_wall_clock_cli.py."""
import json
import subprocess

import pytest

from lapnav_hil import LAPNAV, SCENE, expect_one_sentence, frame_log_rows, lapnav_run_ok, messages, scene_with


def lapnav(*args, timeout=300):
    return subprocess.run([LAPNAV, *map(str, args)], capture_output=True, text=True, timeout=timeout)


def replay(scene, rec, out, *args):
    p = lapnav("run", "--scene", scene, "--replay", rec, "--out", out, *args)
    assert p.returncode == 0, p.stderr
    return p


def recorded_screens(rec, tmp_path):
    return [json.loads(m[3]) for m in messages(rec / "session.mcap", "/lapnav/frames", tmp_path)]


def assert_composed_as_recorded(screens, rows):
    """Each replayed screen against the recorded one: the recording's times moved by one offset."""
    assert len(rows) == len(screens)
    offset = int(rows[0]["t_composed_ns"]) - screens[0]["t_composed_ns"]
    for i, (s, r) in enumerate(zip(screens, rows)):
        where = f"screen {i}: {s} / {r}"
        assert int(r["t_composed_ns"]) - offset == s["t_composed_ns"], where
        assert (r["video"] == "1", r["shown"] == "1", r["reason"]) == (s["video"], s["shown"], s["reason"]), where
        assert r["layers"] == "+".join(n for bit, n in ((1, "volume"), (2, "labels"), (4, "tools")) if s["layers"] & bit), where
        if s["video"]:
            assert (int(r["sequence"]), int(r["t_capture_ns"]) - offset) == (s["sequence"], s["t_capture_ns"]), where
        assert (r["pose_age_ms"] == "") == (s["pose_age_ms"] is None), where
        if s["pose_age_ms"] is not None:
            assert float(r["pose_age_ms"]) == pytest.approx(s["pose_age_ms"], abs=6e-4), where
        assert (r["sensor_x_mm"] == "") == (s["sensor_x_mm"] is None), where
        if s["sensor_x_mm"] is not None:  # the CSV's 4 decimals against the recording's 3
            for axis in "xyz":
                assert float(r[f"sensor_{axis}_mm"]) == pytest.approx(s[f"sensor_{axis}_mm"], abs=6e-4), where


FAULTS = {
    # Spikes the gate rejects, the sensor missing, and the tracker's cable pulled for a second.
    "tracker faults": ({"tracker.device": "sim:aurora?tools=2&seed=3&baud=921600&faults=jump=0.05,missing=2:0.3,unplug=1.5:1"},
                       {"gate_rejected", "tool_missing", "tracker_link_down"}),
    # The camera unplugged for a second: no video, then frames again.
    "camera unplug": ({"world.video": {"timestamp_jitter_us": 150, "unplug_after_s": 1.5, "replug_after_s": 1.0}},
                      {"no_video"}),
    # The foot switch: the overlay off and on, the layers cycled, a pose captured.
    "foot switch": ({"controls": {"debounce_ms": 20, "foot_switch": {
        "device": "sim", "script": "1.0:01,1.2:00,2.0:01,2.2:00,2.5:04,2.6:00,3.0:02,3.2:00",
        "pedals": {"01": "toggle_overlay", "02": "cycle_layers", "04": "capture_pose"}}}},
                    {"switched_off"}),
}


@pytest.mark.parametrize("case", list(FAULTS))
def test_a_replay_composes_the_recorded_screens(tmp_path, case):
    fields, reasons = FAULTS[case]
    scene = scene_with(tmp_path, set=fields)
    rec, recorded_out, replayed_out = tmp_path / "rec", tmp_path / "recorded", tmp_path / "replayed"
    lapnav_run_ok(scene, recorded_out, "--lockstep", "--duration", 4.5, "--record", rec)
    screens = recorded_screens(rec, tmp_path)
    assert reasons <= {s["reason"] for s in screens} and sum(s["shown"] for s in screens) > 30
    events = [json.loads(m[3]) for m in messages(rec / "session.mcap", "/lapnav/events", tmp_path)]
    controls = [(e["action"], e["count"]) for e in events if e["event"] == "control"]
    video = [(e["up"], e["device_losses"], e["reconnects"]) for e in events if e["event"] == "video_device"]
    assert controls == ([("toggle_overlay", 1), ("toggle_overlay", 2), ("capture_pose", 1), ("cycle_layers", 1)]
                        if case == "foot switch" else [])
    assert video == ([(False, 1, 0), (True, 1, 1)] if case == "camera unplug" else [])
    p = replay(scene, rec, replayed_out, "--fast")
    assert f"replayed {rec}/session.mcap: {len(screens)} screens (it holds {len(screens)})" in p.stdout
    assert "stopped answering" not in p.stderr
    assert_composed_as_recorded(screens, frame_log_rows(replayed_out))
    # And the recording's own frame log, digit for digit.
    columns = ("sequence", "video", "shown", "reason", "layers", "pose_age_ms", "sensor_x_mm", "sensor_y_mm",
               "sensor_z_mm")
    assert [[r[c] for c in columns] for r in frame_log_rows(replayed_out)] == \
        [[r[c] for c in columns] for r in frame_log_rows(recorded_out)]
    if case == "foot switch":  # the pose captured at the press, with the same frame, drawn to the pixel
        captured = (recorded_out / "captured_poses.csv").read_text()
        assert captured.count("\n") == 2
        assert (replayed_out / "captured_poses.csv").read_text() == captured.replace(str(recorded_out), str(replayed_out))
        assert (replayed_out / "capture_001.png").read_bytes() == (recorded_out / "capture_001.png").read_bytes()


def test_a_recording_cut_short_replays_up_to_the_cut(tmp_path):
    rec = tmp_path / "rec"
    lapnav_run_ok(SCENE, tmp_path / "recorded", "--lockstep", "--frames", 60, "--record", rec)
    path = rec / "session.mcap"
    data = path.read_bytes()
    path.write_bytes(data[:len(data) * 2 // 3])  # a power cut
    screens = recorded_screens(rec, tmp_path)
    assert 20 < len(screens) < 60
    p = replay(SCENE, rec, tmp_path / "replayed", "--fast")
    assert f"{len(screens)} screens (it holds {len(screens)})" in p.stdout
    # The tracker's bytes end where the file does: up to the last few screens, all as recorded.
    assert_composed_as_recorded(screens[:-3], frame_log_rows(tmp_path / "replayed")[:-3])


def test_replay_refusals_name_what_was_wrong(tmp_path):
    rec = tmp_path / "rec"
    lapnav_run_ok(SCENE, tmp_path / "recorded", "--lockstep", "--frames", 5, "--record", rec)
    p = lapnav("run", "--scene", SCENE, "--fast")
    assert p.returncode != 0 and "--fast requires --replay" in p.stderr, p.stderr
    expect_one_sentence(lapnav("run", "--scene", SCENE, "--replay", tmp_path), "run",
                        f"--replay {tmp_path}: no recording there (no {tmp_path}/session.mcap)")
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "session.mcap").write_bytes(bytes(range(256)) * 8)
    expect_one_sentence(lapnav("run", "--scene", SCENE, "--replay", junk), "run",
                        f"--replay {junk}: {junk}/session.mcap: not an MCAP file (it does not start with the MCAP magic)")
    uyvy = scene_with(tmp_path, set={"video.format": "UYVY"})
    expect_one_sentence(lapnav("run", "--scene", uyvy, "--replay", rec), "run",
                        f"--replay {rec}: its video is YUYV 768x576 and the scene's UYVY 768x576; "
                        "replay it with the scene it was recorded with")
    cap = tmp_path / "cap"
    assert lapnav("capture", "--device", "sim", "--frames", 3, "--out", cap).returncode == 0
    expect_one_sentence(lapnav("run", "--scene", SCENE, "--replay", cap), "run",
                        f"--replay {cap}: the recording holds no tracker bytes to drive the tracker's driver with")
    trk = tmp_path / "trk"
    assert lapnav("track", "--port", "sim:aurora?tools=1", "--frames", 3, "--record", trk).returncode == 0
    expect_one_sentence(lapnav("run", "--scene", SCENE, "--replay", trk), "run",
                        f"--replay {trk}: the recording holds no video frames")
    # The devices a scene names for the OR are the recording's in a replay: none is opened.
    real = scene_with(tmp_path, "real.yaml", set={"tracker.device": "serial:/dev/ttyUSB7?baud=921600", "video.device": "/dev/video7",
                                                  "controls": {"foot_switch": {"device": "/dev/hidraw9", "pedals": {"01": "toggle_overlay"}}}})
    p = lapnav("run", "--scene", real, "--replay", rec, "--fast", "--out", tmp_path / "real")
    assert p.returncode == 0 and "replayed" in p.stdout, p.stderr
    # A driver set up otherwise than the recording's asks for another rate: the replay cannot answer.
    slow = scene_with(tmp_path, "slow.yaml", set={"tracker.device": "sim:aurora?tools=2&seed=3&baud=115200"})
    expect_one_sentence(lapnav("run", "--scene", slow, "--replay", rec, "--fast", "--log-level", "error"), "run",
                        "the replayed tracker: no complete reply within 1000 ms (0 bytes pending); the driver wrote "
                        r"'COMM:500000048\x0d' where the recording has 'COMM:60000000C\x0d', 0.128 s into the "
                        "recorded line")
