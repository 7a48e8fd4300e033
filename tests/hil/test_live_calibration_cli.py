"""`lapnav calibrate camera --device`: live calibration from the simulated capture card while a
simulated technician holds the board still at random stations and moves it between them. The
guide takes only still, new views; the lens recovered is the card's (sim::default_sim_camera:
fx = fy = 648, cx = 362.7, cy = 285.4, k1 = -0.25 at 720x576); the views it saved calibrate
to the same camera offline; bad arguments get one sentence."""
import re
import struct
import subprocess

import pytest

from lapnav_hil import LAPNAV, expect_one_sentence, opencv_yaml_matrix
from test_calibrate_cli import run

TRUTH = {"fx": 648.0, "fy": 648.0, "cx": 362.7, "cy": 285.4, "k1": -0.25}


def check_lens(text, tolerance_px):
    m = opencv_yaml_matrix(text, "camera_matrix")
    d = opencv_yaml_matrix(text, "distortion_coefficients")
    assert abs(m[0] - TRUTH["fx"]) < tolerance_px and abs(m[4] - TRUTH["fy"]) < tolerance_px, m
    assert abs(m[2] - TRUTH["cx"]) < tolerance_px and abs(m[5] - TRUTH["cy"]) < tolerance_px, m
    assert abs(d[0] - TRUTH["k1"]) < 0.01, d
    return m


def test_live_calibration_from_a_handheld_chessboard(tmp_path):
    out, saved, preview = tmp_path / "live.yaml", tmp_path / "views", tmp_path / "guide.png"
    p = run("camera", "--device", "sim:chessboard?hold_ms=1500&move_ms=300&seed=2", "--views", 5, "--pattern",
            "chessboard:9x6:20", "--out", out, "--save-views", saved, "--preview", preview, "--timeout-s", 250)
    assert p.returncode == 0, p.stderr + p.stdout
    taken = re.findall(r"^\[(\d)/5\] (frame_\d{6}\.png): view \d of 5 taken", p.stdout, re.M)
    assert [n for n, _ in taken] == ["1", "2", "3", "4", "5"], p.stdout
    assert "hold the pattern still (it moved" in p.stdout  # frames in motion were refused
    live = check_lens(out.read_text(), 3.0)
    # The guidance picture: a whole PNG of the frame's size, and no temporary file left behind.
    head = preview.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and struct.unpack(">II", head[16:24]) == (720, 576)
    assert not (tmp_path / "guide.png.part.png").exists()
    assert sorted(f.name for f in saved.iterdir()) == sorted(name for _, name in taken)
    # The saved views calibrate offline to the same camera.
    again = tmp_path / "again.yaml"
    p = run("camera", "--images", saved, "--pattern", "chessboard:9x6:20", "--out", again)
    assert p.returncode == 0, p.stderr
    offline = opencv_yaml_matrix(again.read_text(), "camera_matrix")
    assert all(abs(a - b) < 0.05 for a, b in zip(live, offline)), (live, offline)


def test_live_calibration_from_a_charuco_board(tmp_path):
    probe = run("camera", "--device", "sim:charuco?hold_ms=1", "--pattern", "charuco:7x5:30:22", "--out",
                tmp_path / "x.yaml", "--timeout-s", 0.001)
    if "no ChArUco support" in probe.stderr or "(and sim:charuco in a build" in probe.stderr:
        pytest.skip("this build has no OpenCV aruco")
    out = tmp_path / "charuco.yaml"
    p = run("camera", "--device", "sim:charuco?hold_ms=1500&move_ms=300&seed=3", "--views", 5, "--pattern",
            "charuco:7x5:30:22", "--out", out, "--timeout-s", 250)
    assert p.returncode == 0, p.stderr + p.stdout
    assert "[5/5] frame_" in p.stdout
    check_lens(out.read_text(), 4.0)


def test_live_calibration_errors_are_one_sentence(tmp_path):
    out = tmp_path / "c.yaml"
    cases = [
        (("--device", "sim:chessboard?hold=3", "--pattern", "chessboard:9x6:20", "--out", out),
         "--device sim:chessboard?hold=3: unknown parameter 'hold' (hold_ms, move_ms, seed)"),
        (("--device", "sim:chessboard?hold_ms=-4", "--pattern", "chessboard:9x6:20", "--out", out),
         "--device sim:chessboard?hold_ms=-4: 'hold_ms=-4': expected hold_ms, move_ms or seed with a positive number"),
        (("--device", "sim:teapot", "--pattern", "chessboard:9x6:20", "--out", out),
         "--device sim:teapot: the simulated card offers sim:pattern..."),
        (("--pattern", "chessboard:9x6:20", "--out", out), "camera: give --images DIR or --device URI"),
        (("--device", "sim:pattern", "--pattern", "chessboard:9x6:20", "--out", out, "--timeout-s", 1),
         "--timeout-s: 0 of 15 views after 1 s; nothing written"),
        (("--device", "sim:chessboard", "--size", "big", "--pattern", "chessboard:9x6:20", "--out", out),
         "--size: expected WIDTHxHEIGHT such as 720x576, got 'big'"),
        (("--device", "sim:chessboard", "--pattern", "chessboard:9x6:20", "--out", out, "--preview", tmp_path / "no" / "g.png"),
         f"--preview: cannot write {tmp_path / 'no' / 'g.png'}"),
    ]
    for args, sentence in cases:
        expect_one_sentence(run("camera", *args), "calibrate", sentence)
    assert not out.exists()
    p = subprocess.run([LAPNAV, "calibrate", "camera", "--images", tmp_path, "--device", "sim:chessboard", "--pattern",
                        "chessboard:9x6:20", "--out", out], capture_output=True, text=True, timeout=60)
    assert p.returncode != 0 and "excludes" in p.stderr, p.stderr
