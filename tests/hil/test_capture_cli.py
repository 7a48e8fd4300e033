"""`lapnav capture` as a separate process on the simulated capture card: files and timing,
the barcode read back from the PNGs it wrote from its recording, negotiation notes, and the
error sentences (the recording itself: test_record_cli.py)."""
import csv
import subprocess

import numpy as np
import pytest

from lapnav_hil import LAPNAV, read_png


def run_capture(*args):
    return subprocess.run([LAPNAV, "capture", *map(str, args)], capture_output=True, text=True, timeout=180)


def read_barcode(img):
    """The test pattern's three rows of 32 blocks (sim/include/lapnav/sim/test_pattern.hpp)."""
    block = img.shape[1] // 40
    words = []
    for row in range(3):
        v = 0
        for bit in range(32):
            luma = img[row * block + block // 2, bit * block + block // 2].mean()
            v = (v << 1) | (1 if luma >= 192 else 0)
        words.append(v)
    return words[0], (words[1] << 32) | words[2]


def test_captures_frames_pngs_and_their_times(tmp_path):
    out = tmp_path / "session"
    r = run_capture("--device", "sim:pattern", "--size", "720x576", "--fps", 25, "--frames", 12, "--out", out, "--png")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("frames=12 dropped=0 rate=25.")
    assert r.stdout.rstrip().endswith("recorded=12 record_dropped=0")
    with open(out / "frames.csv") as f:
        rows = list(csv.DictReader(f))
    assert [int(x["sequence"]) for x in rows] == list(range(12))
    t = [int(x["t_capture_ns"]) for x in rows]
    assert all(abs((b - a) - 40_000_000) < 1_000_000 for a, b in zip(t, t[1:]))
    assert all(int(x["t_dequeued_ns"]) >= int(x["t_capture_ns"]) for x in rows)
    assert {(x["width"], x["height"], x["format"]) for x in rows} == {("720", "576", "YUYV")}
    for x in rows[::4]:
        img = read_png(out / ("frame_%06d.png" % int(x["sequence"])))
        assert img.shape == (576, 720, 3)
        seq, t_ns = read_barcode(img)
        assert seq == int(x["sequence"])
        assert abs(t_ns - int(x["t_capture_ns"])) < 1000  # the buffer stamp has microseconds


def test_other_formats_and_what_the_device_changed(tmp_path):
    r = run_capture("--device", "sim", "--format", "NV12", "--size", "1920x1080", "--fps", 60, "--frames", 5)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("frames=5 dropped=0")
    assert r.stderr == ""
    r = run_capture("--device", "sim", "--format", "H264", "--size", "1280x720", "--fps", 30, "--frames", 3)
    assert r.returncode == 0, r.stderr
    assert "asked for H264 1280x720 at 30 fps, the device gives YUYV 1280x720 at 30 fps" in r.stderr
    out = tmp_path / "mjpg"
    r = run_capture("--device", "sim", "--format", "MJPG", "--size", "720x576", "--fps", 25, "--frames", 3, "--out", out, "--png")
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    seq, _ = read_barcode(read_png(out / "frame_000002.png"))
    assert seq == 2


@pytest.mark.parametrize("target", ["chessboard", "circles"])
def test_the_calibration_targets_are_devices_too(tmp_path, target):
    out = tmp_path / target
    r = run_capture("--device", "sim:" + target, "--size", "720x576", "--fps", 25, "--frames", 2, "--out", out, "--png")
    assert r.returncode == 0, r.stderr
    img = read_png(out / "frame_000000.png")
    # Black squares or circles on white (30 and 220), and grey around the target.
    values = set(np.unique(img[::4, ::4, 0]))
    assert {30, 128, 220} <= values
    dark = np.count_nonzero(img[:, :, 0] < 60) / img[:, :, 0].size
    # The board (about 475 x 345 px) is half black: 13 % of PAL; 44 circles of about 21 px cover 4 %.
    assert (0.08 < dark < 0.2) if target == "chessboard" else (0.02 < dark < 0.08), dark


def test_list_shows_the_simulated_card():
    r = run_capture("--list")
    assert r.returncode == 0, r.stderr
    assert "sim:pattern: lapnav simulated capture card" in r.stdout
    assert "  NV12 1920x1080 fps 25 30 50 60" in r.stdout


def test_bad_arguments_and_devices_get_one_sentence(tmp_path):
    cases = [
        (("--size", "1920"), "--size: expected WIDTHxHEIGHT such as 1920x1080, got '1920'"),
        (("--format", "YU"), "--format: expected a four-character code such as YUYV or NV12, got 'YU'"),
        (("--device", "/dev/video-lapnav-absent"),
         "cannot open /dev/video-lapnav-absent: No such file or directory (no such video device)"),
        (("--device", "/dev/null"), "/dev/null is not a V4L2 device"),
        # ... and sim:charuco, or a note that this build has no aruco
        (("--device", "sim:bogus"), "--device sim:bogus: the simulated card offers sim:pattern, sim:chessboard, sim:circles"),
    ]
    for args, sentence in cases:
        r = run_capture(*args, "--frames", 1)
        assert r.returncode == 1, (args, r.stdout, r.stderr)
        assert sentence in r.stderr, (args, r.stderr)
    r = run_capture("--fps", -3)
    assert r.returncode != 0 and "--fps" in r.stderr
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    r = run_capture("--device", "sim", "--frames", 1, "--out", blocker / "frames")
    assert r.returncode == 1
    assert r.stderr == f"lapnav capture: {blocker}/frames: cannot create the recording folder: Not a directory\n"
