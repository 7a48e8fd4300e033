"""The appliance soak: `lapnav run` on the liver scene for LAPNAV_SOAK_S seconds (20 in the
suite; scripts/soak runs 600 on a release build), its resident memory read from /proc every
second. Once warmed up (the first 30 % of the run, at least 5 s) the unit's memory must stay
flat, and the frame log must hold a row for every screen the run reports; and the same while
the session is recorded (docs/recording.md), every screen and every frame the device gave in
the recording, nothing dropped.

Under AddressSanitizer freed memory waits in a quarantine before it is reused, which would
read as growth: the run is given no quarantine, so what it holds is what the unit holds."""
import csv
import json
import os
import subprocess
import time

import pytest

from lapnav_hil import LAPNAV, scene_with

SECONDS = float(os.environ.get("LAPNAV_SOAK_S", "20"))
MAX_GROWTH_MB = float(os.environ.get("LAPNAV_SOAK_MAX_GROWTH_MB", "2"))


def rss_mb(pid):
    """The process's resident memory; None once it is exiting (a zombie's status has no VmRSS)."""
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return None


@pytest.mark.parametrize("recording", [False, True], ids=["plain", "recording"])
def test_the_unit_holds_its_memory_and_logs_every_screen(tmp_path, recording):
    scene = scene_with(tmp_path)
    out = tmp_path / "out"
    env = dict(os.environ)
    env["ASAN_OPTIONS"] = ":".join(filter(None, [env.get("ASAN_OPTIONS", ""), "quarantine_size_mb=0"]))
    record = ["--record", str(tmp_path / "rec")] if recording else []
    p = subprocess.Popen([LAPNAV, "run", "--scene", scene, "--headless", "--duration", str(SECONDS), "--out", out,
                          "--metrics", out / "m.json", *record], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, env=env)
    samples = []  # (seconds since the loop began, MB)
    started = None
    while p.poll() is None:
        if started is None and (out / "frames.csv").exists():
            started = time.monotonic()  # the frame log opens as the loop starts
        if started is not None:
            try:
                mb = rss_mb(p.pid)
            except (FileNotFoundError, ProcessLookupError):
                break
            if mb is None:
                break
            samples.append((time.monotonic() - started, mb))
        time.sleep(1.0)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == 0, stderr
    (out / "rss.csv").write_text("t_s,rss_mb\n" + "".join(f"{t:.1f},{mb:.2f}\n" for t, mb in samples))  # for the soak's report
    warm = max(5.0, 0.3 * SECONDS)
    steady = [mb for t, mb in samples if warm <= t <= SECONDS - 1]
    assert len(steady) >= 3, samples
    assert max(steady) - steady[0] <= MAX_GROWTH_MB, f"resident memory grew from {steady[0]:.1f} to {max(steady):.1f} MB"
    metrics = json.loads((out / "m.json").read_text())
    with open(out / "frames.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert metrics["frames"] > 0 and len(rows) == metrics["frames"]
    assert metrics["frame_log_lost"] == 0 and metrics["gl_errors"] == 0
    if recording:
        assert "(0 dropped)" in stdout, stdout
        r = subprocess.run([LAPNAV, "record", "info", "--json", tmp_path / "rec"], capture_output=True, text=True)
        info = json.loads(r.stdout)
        assert info["whole"] and info["dropped"] == 0
        assert info["streams"]["/lapnav/frames"]["count"] == metrics["frames"]
        # Every frame the device gave: those drawn, and those the renderer had no time for.
        assert info["video_frames"] == metrics["capture"]["frames"], (info["video_frames"], metrics["capture"])
