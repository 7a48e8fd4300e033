"""Recordings held to the wall clock: `lapnav capture --out` at 1080p30 loses no frame and
records each as captured; `kill -9` at random moments during `lapnav capture --out` and `lapnav
run --record`, each recovered by `lapnav record info` and Foxglove's reader, keeps everything
handed to the recorder more than 100 ms before the kill; a run recorded on the wall clock and
replayed at its recorded timing shows what it showed. They run alone (tests/CMakeLists.txt),
as the rigs of test_run_cli.py do, so that another test's load does not stretch what they time."""
import json
import os
import random
import signal
import subprocess
import shutil
import time

import numpy as np
import pytest

from lapnav_hil import LAPNAV, SCENE, foxglove, frame_log_rows, messages
from test_capture_cli import read_barcode
from test_record_cli import agree, info, lapnav


def wait_for(rec, topic, count):
    """Until the recording being written holds `count` messages of `topic` (two minutes at most)."""
    started = time.monotonic()
    while time.monotonic() - started < 120:
        time.sleep(0.2)
        r = lapnav("record", "info", "--json", rec)
        if r.returncode == 0 and json.loads(r.stdout)["streams"].get(topic, {}).get("count", 0) >= count:
            return
    raise AssertionError(f"{rec}: no {count} messages on {topic} in two minutes")


def test_capture_at_30_fps_records_every_frame_as_captured(tmp_path):
    out = tmp_path / "rec"
    r = lapnav("capture", "--device", "sim", "--fps", 30, "--frames", 120, "--out", out)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("frames=120 dropped=0 rate=30.00 fps"), r.stdout
    assert r.stdout.rstrip().endswith("recorded=120 record_dropped=0"), r.stdout
    ours = info(out)
    assert ours["whole"] and ours["damaged_bytes"] == 0 and ours["damage"] == []
    assert (ours["video_frames"], ours["video_gaps"], ours["dropped"]) == (120, 0, 0)
    image = ours["streams"]["/camera/image"]
    assert image["schema"] == "sensor_msgs/msg/Image"
    assert ours["duration_s"] == pytest.approx(119 / 30, abs=2e-3)
    check = lapnav("record", "check", out)
    assert check.returncode == 0, check.stderr
    assert check.stdout.endswith("120 messages, 1 attachments, every CRC matches\n")
    theirs = foxglove(out / "session.mcap", "--image", 77, tmp_path / "frame77.yuyv")
    agree(ours, theirs)
    assert theirs["stream_error"] is None and theirs["stream_done"]
    assert theirs["topics"]["/camera/image"]["sequences"] == list(range(120))
    assert theirs["indexed"] == {"counts": {"/camera/image": 120}, "chunks": theirs["indexed"]["chunks"], "message_count": 120}
    # Frame 77 as Foxglove's reader and a CDR decoder of its own see it: the fields, and the
    # simulated card's barcode (sequence and capture time) in its luma.
    img = theirs["image"]
    assert (img["width"], img["height"], img["encoding"], img["step"], img["data_bytes"]) == (
        1920, 1080, "yuv422_yuy2", 3840, 1920 * 1080 * 2)
    assert img["stamp_ns"] == img["log_time"] and int(img["publish_time"]) >= int(img["log_time"])
    luma = np.fromfile(tmp_path / "frame77.yuyv", dtype=np.uint8).reshape(1080, 1920, 2)[:, :, 0]
    seq, t_ns = read_barcode(luma)
    assert seq == 77 and abs(t_ns - int(img["stamp_ns"])) < 1000
    shutil.rmtree(out)  # half a gigabyte


def test_kill_9_at_random_moments_keeps_all_but_the_last_100_ms(tmp_path):
    """`lapnav capture --out` killed: every frame the driver gave more than 100 ms (plus a frame
    period) before the kill is in the file, in sequence, read alike by Foxglove's reader."""
    rng = random.Random(26)
    for i in range(6):
        out = tmp_path / f"killed{i}"
        p = subprocess.Popen([LAPNAV, "capture", "--device", "sim", "--size", "720x576", "--fps", "50", "--frames",
                              "1000000", "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        wait_for(out, "/camera/image", 5)
        time.sleep(rng.uniform(0.0, 1.5))
        killed_ns = time.monotonic_ns()  # CLOCK_MONOTONIC, the frames' clock
        p.send_signal(signal.SIGKILL)
        p.communicate()
        ours = info(out)
        assert not ours["whole"]
        frames = ours["streams"]["/camera/image"]
        assert ours["video_gaps"] == 0 and frames["count"] == ours["video_frames"] > 5
        given_ns = max(m[1] for m in messages(out / "session.mcap", "/camera/image", tmp_path, data=False))
        assert (killed_ns - given_ns) / 1e6 < 100 + 20, (i, (killed_ns - given_ns) / 1e6)
        assert lapnav("record", "check", out).returncode == 1
        theirs = foxglove(out / "session.mcap")
        agree(ours, theirs)
        assert theirs["topics"]["/camera/image"]["sequences"] == list(range(frames["count"]))


def test_kill_9_during_a_run_keeps_all_but_the_last_100_ms(tmp_path):
    """What each thread handed the recorder more than 100 ms before the kill is in the file
    (frames by the time the driver gave them, samples by their arrival, screens when shown).
    Three kills here; scripts/soak kills fifty (LAPNAV_RECORD_KILLS)."""
    rng = random.Random(260)
    for i in range(int(os.environ.get("LAPNAV_RECORD_KILLS", "3"))):
        rec = tmp_path / f"killed{i}"
        p = subprocess.Popen([LAPNAV, "run", "--scene", str(SCENE), "--frames", "100000", "--record", str(rec)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        wait_for(rec, "/lapnav/frames", 5)  # screens are being shown and recorded
        time.sleep(rng.uniform(0.1, 1.5))
        killed_ns = time.monotonic_ns()
        p.send_signal(signal.SIGKILL)
        p.communicate()
        path = rec / "session.mcap"
        ours = info(rec)
        assert not ours["whole"]
        assert all(d["offset"] + d["length"] == ours["file_bytes"] for d in ours["damage"])  # only the cut end
        # When each message was handed over: a frame when the driver gave it, a sample on its
        # arrival (publish times), a screen when shown (log time).
        handed = {"/camera/image": sorted(m[1] for m in messages(path, "/camera/image", tmp_path, data=False)),
                  "/tracker/0A": sorted(m[1] for m in messages(path, "/tracker/0A", tmp_path, data=False)),
                  "/lapnav/frames": sorted(m[0] for m in messages(path, "/lapnav/frames", tmp_path, data=False))}
        for topic, times in handed.items():
            # The newest message kept is at most 100 ms, plus the stream's own longest gap, before
            # the kill: a sanitizer's build shows a screen only every few frames.
            gap_ms = max(max(b - a for a, b in zip(times, times[1:])) / 1e6, {"/tracker/0A": 25}.get(topic, 40))
            assert (killed_ns - times[-1]) / 1e6 < 100 + gap_ms, (i, topic, (killed_ns - times[-1]) / 1e6, gap_ms)


def test_a_wall_clock_recording_replayed_at_its_timing_shows_what_it_showed(tmp_path):
    """Recorded and replayed on the wall clock, each screen waits on real threads, so the two
    runs differ by the machine's timing: nearly every frame is drawn in both, with the same
    decision, and its pose differs by what a sample arriving a little earlier or later changes.
    That needs a build that draws at the video's rate (a sanitizer's does not: which frames it
    draws is then its timing's choice; scripts/soak runs this on a release build)."""
    rec, out = tmp_path / "rec", tmp_path / "replayed"
    r = lapnav("run", "--scene", SCENE, "--duration", 4, "--record", rec)
    assert r.returncode == 0, r.stderr
    screens = [json.loads(m[3]) for m in messages(rec / "session.mcap", "/lapnav/frames", tmp_path)]
    drawn, given = sum(s["video"] for s in screens), info(rec)["video_frames"]
    if drawn < 0.9 * given:
        pytest.skip(f"this build drew {drawn} of the {given} frames the card gave: it does not keep up with the video")
    p = lapnav("run", "--scene", SCENE, "--replay", rec, "--out", out)
    assert p.returncode == 0, p.stderr
    assert "stopped answering" not in p.stderr
    recorded = {s["sequence"]: s for s in screens if s["video"]}
    replayed = {int(r["sequence"]): r for r in frame_log_rows(out) if r["video"] == "1"}
    both = sorted(set(recorded) & set(replayed))
    assert len(both) >= 0.8 * len(recorded), (len(both), len(recorded))
    offsets = {int(replayed[k]["t_capture_ns"]) - recorded[k]["t_capture_ns"] for k in both}
    assert len(offsets) == 1  # every frame with its recorded capture time, moved by one offset
    same = [k for k in both if replayed[k]["reason"] == recorded[k]["reason"]]
    assert len(same) >= 0.9 * len(both), [(recorded[k]["reason"], replayed[k]["reason"]) for k in both]
    shown = [k for k in same if recorded[k]["shown"]]
    assert len(shown) > 0.5 * len(both)
    moved = sorted(max(abs(float(replayed[k][f"sensor_{a}_mm"]) - recorded[k][f"sensor_{a}_mm"]) for a in "xyz")
                   for k in shown)
    assert moved[len(moved) // 2] < 0.05 and moved[int(0.95 * (len(moved) - 1))] < 0.5, moved
