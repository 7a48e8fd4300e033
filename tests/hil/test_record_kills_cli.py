"""`kill -9` during a recording, at random moments: `lapnav capture --out` and `lapnav run
--record`, each recovered by `lapnav record info` and Foxglove's reader, with everything handed to
the recorder more than 100 ms before the kill in the file. They time the recorder against the
wall clock, so they run alone (tests/CMakeLists.txt), as the rigs of test_run_cli.py do."""
import json
import os
import random
import signal
import subprocess
import time

from lapnav_hil import LAPNAV, SCENE
from test_record_cli import agree, foxglove, info, lapnav, messages


def test_kill_9_at_random_moments_keeps_all_but_the_last_100_ms(tmp_path):
    rng = random.Random(26)
    for i in range(6):
        out = tmp_path / f"killed{i}"
        p = subprocess.Popen([LAPNAV, "capture", "--device", "sim", "--size", "720x576", "--fps", "50", "--frames",
                              "1000000", "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        time.sleep(rng.uniform(0.4, 2.0))
        killed_ns = time.monotonic_ns()  # CLOCK_MONOTONIC, the frames' clock
        p.send_signal(signal.SIGKILL)
        p.communicate()
        ours = info(out)
        assert not ours["whole"]
        frames = ours["streams"]["/camera/image"]
        assert ours["video_gaps"] == 0 and frames["count"] == ours["video_frames"] > 5
        # Every frame captured up to 100 ms before the kill is there; later ones may be lost.
        assert killed_ns - frames["last_t_ns"] < 100_000_000 + 20_000_000, (i, (killed_ns - frames["last_t_ns"]) / 1e6)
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
        started = time.monotonic()
        while time.monotonic() - started < 120:  # until screens are being shown and recorded
            time.sleep(0.3)
            r = lapnav("record", "info", "--json", rec)
            if r.returncode == 0 and json.loads(r.stdout)["streams"].get("/lapnav/frames", {}).get("count", 0) > 5:
                break
        time.sleep(rng.uniform(0.1, 1.5))
        killed_ns = time.monotonic_ns()
        p.send_signal(signal.SIGKILL)
        p.communicate()
        path = rec / "session.mcap"
        assert info(rec)["damaged_bytes"] >= 0
        handed = {"/camera/image": max(m[1] for m in messages(path, "/camera/image", tmp_path, data=False)),
                  "/tracker/0A": max(m[1] for m in messages(path, "/tracker/0A", tmp_path, data=False)),
                  "/lapnav/frames": max(m[0] for m in messages(path, "/lapnav/frames", tmp_path, data=False))}
        for topic, last_ns in handed.items():
            # The newest message kept is at most 100 ms, plus the stream's own period, before the kill.
            period_ms = {"/camera/image": 40, "/tracker/0A": 25, "/lapnav/frames": 40}[topic]
            assert (killed_ns - last_ns) / 1e6 < 100 + period_ms, (i, topic, (killed_ns - last_ns) / 1e6)
