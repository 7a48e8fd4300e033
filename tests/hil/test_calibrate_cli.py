"""`lapnav calibrate` as a separate process: a camera calibrated from chessboard images that
Python renders here through its own pinhole model (independent of lapnav's renderer), OpenCV's
real left*.jpg set, a pointer pivot-calibrated from a pose stream with a known tip, and the
error sentences for bad arguments and files."""
import csv
import math
import re
import subprocess

import numpy as np
import pytest

from lapnav_hil import (HEADER, LAPNAV, SHARED, angle_deg, homogeneous, opencv_yaml_matrix, quaternion,
                        read_pose_yaml, rotation, write_grey_png, write_opencv_camera)


def run(*args):
    return subprocess.run([LAPNAV, "calibrate", *map(str, args)], capture_output=True, text=True, timeout=300)


def render_board(k, r, t, w=640, h=480, cols=9, rows=6, square=20.0, ss=4):
    """A chessboard (inner corners at (i, j) * square) seen by a distortion-free pinhole
    camera: each of ss x ss samples per pixel back-projected onto the board plane."""
    hom = k @ np.column_stack([r[:, 0], r[:, 1], t])  # board (x, y, 1) -> pixel
    inv = np.linalg.inv(hom)
    offs = (np.arange(ss) + 0.5) / ss - 0.5
    acc = np.zeros((h, w))
    vv, uu = np.mgrid[0:h, 0:w].astype(float)
    for dy in offs:
        for dx in offs:
            p = inv @ np.stack([uu.ravel() + dx, vv.ravel() + dy, np.ones(w * h)])
            x, y = (p[0] / p[2]).reshape(h, w) / square, (p[1] / p[2]).reshape(h, w) / square
            a, b = np.floor(x), np.floor(y)
            inside = (a >= -1) & (a < cols) & (b >= -1) & (b < rows)
            margin = (a >= -2) & (a < cols + 1) & (b >= -2) & (b < rows + 1)
            acc += np.where(inside, np.where((a + b) % 2 == 1, 220, 30), np.where(margin, 220, 128))
    return np.clip(np.rint(acc / ss**2), 0, 255).astype(np.uint8)


def test_a_pinhole_camera_is_recovered_from_rendered_images(tmp_path):
    k = np.array([[560.0, 0, 323.5], [0, 560.0, 236.0], [0, 0, 1]])
    rng = np.random.default_rng(5)
    written = 0
    while written < 8:
        r = rotation(*rng.uniform(-0.5, 0.5, 2), rng.uniform(-0.3, 0.3))
        centre = np.array([80.0, 50.0, 0.0])
        t = np.array([rng.uniform(-40, 40), rng.uniform(-30, 30), rng.uniform(330, 420)]) - r @ centre
        corners = [k @ (r @ np.array([i * 20.0, j * 20.0, 0]) + t) for j in range(6) for i in range(9)]
        if not all(8 < c[0] / c[2] < 632 and 8 < c[1] / c[2] < 472 for c in corners):
            continue
        write_grey_png(tmp_path / f"view{written:02d}.png", render_board(k, r, t))
        written += 1
    out = tmp_path / "camera.yaml"
    p = run("camera", "--images", tmp_path, "--pattern", "chessboard:9x6:20", "--out", out)
    assert p.returncode == 0, p.stderr
    assert "[8/8] view07.png: 54 features" in p.stdout
    assert "RMS reprojection error" in p.stdout
    m = opencv_yaml_matrix(out.read_text(), "camera_matrix")
    d = opencv_yaml_matrix(out.read_text(), "distortion_coefficients")
    assert abs(m[0] - 560) < 3 and abs(m[4] - 560) < 3, m
    assert abs(m[2] - 323.5) < 3 and abs(m[5] - 236) < 3, m
    assert abs(d[0]) < 0.03, d  # no distortion was put in
    rms = float(re.search(r"RMS reprojection error ([0-9.]+) px", p.stdout).group(1))
    assert rms < 0.15


@pytest.mark.skipif(not (SHARED / "calibration/opencv_left_chessboard_9x6").exists(), reason="../shared/data is absent")
def test_opencvs_left_images(tmp_path):
    out = tmp_path / "left.yaml"
    p = run("camera", "--images", SHARED / "calibration/opencv_left_chessboard_9x6", "--pattern", "chessboard:9x6:1",
            "--out", out)
    assert p.returncode == 0, p.stderr
    assert "[13/13] left15.jpg: 54 features" in p.stdout
    m = opencv_yaml_matrix(out.read_text(), "camera_matrix")
    assert 520 < m[0] < 545 and abs(m[0] - m[4]) < 5, m


def test_camera_errors_are_one_sentence(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    write_grey_png(tmp_path / "flat.png", np.full((48, 64), 128, np.uint8))
    (tmp_path / "broken.png").write_bytes(b"not a png")
    cases = [
        (("--images", tmp_path, "--pattern", "chessboard:9x6", "--out", tmp_path / "c.yaml"),
         "--pattern: expected chessboard:COLSxROWS:SQUARE_MM, circles:COLSxROWS:SPACING_MM or "
         "charuco:COLSxROWS:SQUARE_MM:MARKER_MM[:DICT] (e.g. chessboard:9x6:25), "
         "got 'chessboard:9x6'"),
        (("--images", tmp_path / "absent", "--pattern", "chessboard:9x6:20", "--out", tmp_path / "c.yaml"),
         f"--images {tmp_path / 'absent'}: not a directory"),
        (("--images", empty, "--pattern", "chessboard:9x6:20", "--out", tmp_path / "c.yaml"),
         f"--images {empty}: no images (.png, .jpg, .bmp, .tif) in it"),
        (("--images", tmp_path, "--pattern", "chessboard:9x6:20", "--out", tmp_path / "c.yaml"),
         "calibration needs at least 3 views of the pattern, got 0"),
        (("--images", tmp_path, "--pattern", "chessboard:9x6:20", "--out", tmp_path / "nodir" / "c.yaml"),
         f"cannot write {tmp_path / 'nodir' / 'c.yaml'}: {tmp_path / 'nodir'} is not a directory"),
    ]
    for args, sentence in cases:
        p = run("camera", *args)
        assert p.returncode == 1, (args, p.stdout)
        assert p.stderr == f"lapnav calibrate: {sentence}\n", p.stderr
    p = run("camera", "--images", tmp_path, "--pattern", "chessboard:9x6:20", "--out", tmp_path / "c.yaml")
    assert "broken.png: skipped: not an image OpenCV can read" in p.stdout
    assert "flat.png: skipped: no chessboard:9x6:20 chessboard in view" in p.stdout
    assert not (tmp_path / "c.yaml").exists()


def pivot_rows(tip, pivot, n=200, seed=3, tool="0A", noise=0.2):
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(n):
        r = rotation(*rng.uniform(-0.35, 0.35, 2), rng.uniform(-0.5, 0.5))
        t = pivot - r @ tip + rng.normal(0, noise, 3)
        q = quaternion(r)
        rows.append(f"{i * 25_000_000},{tool},ok,{t[0]:.3f},{t[1]:.3f},{t[2]:.3f},{q[0]:.6f},{q[1]:.6f},{q[2]:.6f},"
                    f"{q[3]:.6f},0.1,{i}")
    return rows


def yaml_vector(text, key):
    return [float(v) for v in re.search(key + r": \[([^\]]*)\]", text).group(1).split(",")]


def test_pivot_finds_a_known_tip(tmp_path):
    tip, pivot = np.array([4.0, -2.0, 160.0]), np.array([30.0, -60.0, -180.0])
    samples = tmp_path / "pivot.csv"
    samples.write_text("\n".join([HEADER, *pivot_rows(tip, pivot)]) + "\n")
    out = tmp_path / "pointer.yaml"
    p = run("pivot", "--in", samples, "--out", out)
    assert p.returncode == 0, p.stderr
    assert "RMS" in p.stdout and "of 200 samples" in p.stdout
    text = out.read_text()
    assert np.linalg.norm(np.array(yaml_vector(text, "tip_mm")) - tip) < 0.5, text
    assert np.linalg.norm(np.array(yaml_vector(text, "pivot_mm")) - pivot) < 0.5, text
    assert "five_dof: false" in text


def test_pivot_errors_are_one_sentence(tmp_path):
    tip, pivot = np.array([0.0, 0.0, 150.0]), np.array([0.0, 0.0, -200.0])
    two = tmp_path / "two.csv"
    two.write_text("\n".join([HEADER, *pivot_rows(tip, pivot, 20), *pivot_rows(tip, pivot, 20, tool="0B")]) + "\n")
    bad = tmp_path / "bad.csv"
    bad.write_text(HEADER + "\n1,0A,ok,1,2,3,1,0,0,0,,1\n2,0A,ok,1,2,x,1,0,0,0,,2\n")
    still = tmp_path / "still.csv"
    still.write_text(HEADER + "\n" + "\n".join(f"{i},0A,ok,1,2,3,1,0,0,0,,{i}" for i in range(50)) + "\n")
    cases = [
        (("--in", tmp_path / "absent.csv", "--out", tmp_path / "p.yaml"), f"{tmp_path / 'absent.csv'}: cannot be read (No such file or directory)"),
        (("--in", two, "--out", tmp_path / "p.yaml"), f"{two} holds several tools (0A, 0B): choose one with --tool"),
        (("--in", two, "--tool", "0C", "--out", tmp_path / "p.yaml"), f"{two} has no tool 0C"),
        (("--in", still, "--out", tmp_path / "p.yaml"),
         f"{still}: the pointer's swing spreads only 0.0 deg RMS (at least 5.0 needed): swing it wider about its tip"),
    ]
    for args, sentence in cases:
        p = run("pivot", *args)
        assert p.returncode == 1, (args, p.stdout)
        assert p.stderr == f"lapnav calibrate: {sentence}\n", p.stderr
    p = run("pivot", "--in", bad, "--out", tmp_path / "p.yaml")
    assert p.returncode == 1
    assert p.stderr.startswith(f"lapnav calibrate: {bad}:3: "), p.stderr
    p = run("pivot", "--in", two, "--tool", "0B", "--out", tmp_path / "p.yaml")
    assert p.returncode == 0, p.stderr
    assert not any(tmp_path.glob("p.yaml.*"))


PAIRS_HEADER = ("sensor_x_mm,sensor_y_mm,sensor_z_mm,sensor_qw,sensor_qx,sensor_qy,sensor_qz,"
                "target_x_mm,target_y_mm,target_z_mm,target_qw,target_qx,target_qy,target_qz")


def pose_row(m):
    return [*m[:3, 3], *quaternion(m[:3, :3])]


def write_pairs(path, stations):
    lines = [PAIRS_HEADER] + [",".join(f"{v:.9g}" for v in pose_row(n) + pose_row(e)) for n, e in stations]
    path.write_text("\n".join(lines) + "\n")


def test_handeye_recovers_a_known_camera_offset(tmp_path):
    rng = np.random.default_rng(8)
    x = homogeneous(rotation(0.3, -0.5, 0.2), [10.0, -6.0, 30.0])     # T_sensor_camera
    y = homogeneous(rotation(2.0, 0.1, -0.4), [-50.0, 100.0, -250.0])  # T_field_target
    stations = []
    for _ in range(14):
        e = homogeneous(rotation(*rng.uniform(-0.6, 0.6, 3)), [*rng.uniform(-20, 20, 2), rng.uniform(260, 340)])
        n = y @ np.linalg.inv(e) @ np.linalg.inv(x)
        n[:3, 3] += rng.normal(0, 0.2, 3)
        stations.append((n, e))
    pairs = tmp_path / "pairs.csv"
    write_pairs(pairs, stations)
    out = tmp_path / "handeye.yaml"
    p = run("handeye", "--poses", pairs, "--out", out)
    assert p.returncode == 0, p.stderr
    assert "14 stations" in p.stdout and "closure RMS" in p.stdout
    got = read_pose_yaml(out.read_text(), "T_sensor_camera")
    assert np.linalg.norm(got[:3, 3] - x[:3, 3]) < 1.0, got
    assert angle_deg(got, x) < 0.2
    assert re.search(r"rotation_sd_deg: [0-9.e-]+", out.read_text())


def test_handeye_reads_pairs_as_pythons_csv_module_and_spreadsheets_write_them(tmp_path):
    """csv.writer ends lines with CRLF; a spreadsheet's "CSV UTF-8" starts with a byte-order mark
    and may pad fields. Each reads as the plain file does, to the same result."""
    rng = np.random.default_rng(3)
    x = homogeneous(rotation(-0.2, 0.4, 0.1), [5.0, 8.0, 25.0])
    y = homogeneous(rotation(1.0, -0.3, 0.6), [30.0, -80.0, -220.0])
    stations = []
    for _ in range(10):
        e = homogeneous(rotation(*rng.uniform(-0.6, 0.6, 3)), [*rng.uniform(-20, 20, 2), rng.uniform(260, 340)])
        stations.append((y @ np.linalg.inv(e) @ np.linalg.inv(x), e))
    plain = tmp_path / "plain.csv"
    write_pairs(plain, stations)
    rows = [[f"{v:.9g}" for v in pose_row(n) + pose_row(e)] for n, e in stations]
    crlf = tmp_path / "crlf.csv"
    with open(crlf, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(PAIRS_HEADER.split(","))
        w.writerows(rows)
    assert crlf.read_bytes().count(b"\r\n") == len(stations) + 1
    sheet = tmp_path / "sheet.csv"
    with open(sheet, "w", newline="", encoding="utf-8-sig") as f:
        w = csv.writer(f, quoting=csv.QUOTE_ALL)
        w.writerow(PAIRS_HEADER.split(","))
        w.writerows([[f" {v} " for v in r] for r in rows])
    results = []
    for path in (plain, crlf, sheet):
        out = tmp_path / (path.stem + ".yaml")
        p = run("handeye", "--poses", path, "--out", out)
        assert p.returncode == 0, p.stderr
        results.append(read_pose_yaml(out.read_text(), "T_sensor_camera"))
    assert np.linalg.norm(results[0][:3, 3] - x[:3, 3]) < 0.1
    assert np.array_equal(results[0], results[1]) and np.array_equal(results[0], results[2])


@pytest.mark.skipif(not (SHARED / "tracking/ucl_viking_handeye_18_36_09").exists(), reason="../shared/data is absent")
def test_handeye_on_ucls_laparoscope(tmp_path):
    d = SHARED / "tracking/ucl_viking_handeye_18_36_09"
    load = lambda name: np.loadtxt(d / name)
    stations = [(np.linalg.inv(load(f"calib.calib_obj_tracking.{i}.txt")) @ load(f"calib.device_tracking.{i}.txt"),
                 load(f"calib.left.extrinsics.{i}.txt")) for i in range(10)]
    pairs = tmp_path / "ucl.csv"
    write_pairs(pairs, stations)
    out = tmp_path / "ucl.yaml"
    p = run("handeye", "--poses", pairs, "--out", out)
    assert p.returncode == 0, p.stderr
    got = read_pose_yaml(out.read_text(), "T_sensor_camera")
    upstream = np.linalg.inv(load("calib.left.handeye.txt"))
    sd = [float(v) for v in re.search(r"translation_sd_mm: \[([^\]]*)\]", out.read_text()).group(1).split(",")]
    assert np.linalg.norm(got[:3, 3] - upstream[:3, 3]) < 3.5 * np.linalg.norm(sd) + 0.5
    assert angle_deg(got, upstream) < 1.0


def test_handeye_errors_are_one_sentence(tmp_path):
    bad_header = tmp_path / "h.csv"
    bad_header.write_text("a,b\n")
    short = tmp_path / "s.csv"
    short.write_text(PAIRS_HEADER + "\n1,2,3,1,0,0,0,1,2,3,1,0,0\n")
    word = tmp_path / "w.csv"
    word.write_text(PAIRS_HEADER + "\n1,2,3,1,0,0,0,1,2,x,1,0,0,0\n")
    few = tmp_path / "f.csv"
    few.write_text(PAIRS_HEADER + "\n1,2,3,1,0,0,0,1,2,3,1,0,0,0\n")
    cases = [
        (bad_header, f"{bad_header}:1: expected the header {PAIRS_HEADER}: 14 columns, got 2"),
        (short, f"{short}:2: expected 14 columns, got 13"),
        (word, f"{word}:2: column 'target_z_mm': expected a finite number, got 'x'"),
        (few, f"{few}: hand-eye calibration needs at least 3 stations, got 1"),
    ]
    for path, sentence in cases:
        p = run("handeye", "--poses", path, "--out", tmp_path / "o.yaml")
        assert p.returncode == 1, p.stdout
        assert p.stderr == f"lapnav calibrate: {sentence}\n", p.stderr
    assert not (tmp_path / "o.yaml").exists()


def rotation_at(t):
    """A laparoscope swinging at a surgeon's pace: slow sinusoids about three axes."""
    return rotation(0.4 * math.sin(1.3 * t), 0.3 * math.sin(0.7 * t + 1), 0.25 * math.sin(1.9 * t + 2))


def test_temporal_finds_a_known_video_delay(tmp_path):
    rng = np.random.default_rng(4)
    late_ms = 42.0
    rows = []
    for i in range(int(40 * 40)):  # 40 Hz for 40 s
        t = 1 + i / 40
        q = quaternion(rotation_at(t) @ rotation(*rng.normal(0, 0.0005, 3)))
        rows.append(f"{int(t * 1e9)},0A,ok,1,2,3,{q[0]:.6f},{q[1]:.6f},{q[2]:.6f},{q[3]:.6f},0.1,{i}")
    tracker = tmp_path / "track.csv"
    tracker.write_text("\n".join([HEADER, *rows]) + "\n")
    x = rotation(0.3, -0.2, 1.0)  # the camera is turned on its sensor: the speeds still agree
    frames = []
    for i in range(int(25 * 40)):  # 25 fps, each frame stamped late_ms after it was taken
        t = 1 + i / 25
        # T_camera_target = (T_field_sensor X)^-1 T_field_target, with the target fixed
        r = (rotation_at(t) @ x).T @ rotation(0.1, 0.2, 0.3)
        q = quaternion(r @ rotation(*rng.normal(0, 0.0005, 3)))
        frames.append(f"{int((t + late_ms / 1000) * 1e9)},5,-3,300,{q[0]:.6f},{q[1]:.6f},{q[2]:.6f},{q[3]:.6f}")
    camera = tmp_path / "camera_poses.csv"
    camera.write_text("\n".join(["t_ns,x_mm,y_mm,z_mm,qw,qx,qy,qz", *frames]) + "\n")
    out = tmp_path / "temporal.yaml"
    p = run("temporal", "--tracker", tracker, "--camera", camera, "--out", out)
    assert p.returncode == 0, p.stderr
    offset = float(re.search(r"video_to_tracker_offset_ms: (-?[0-9.e-]+)", out.read_text()).group(1))
    sd = float(re.search(r"offset_sd_ms: ([0-9.e-]+)", out.read_text()).group(1))
    assert abs(offset + late_ms) < max(3.5 * sd, 0.5), (offset, sd)
    assert abs(offset + late_ms) < 2.0
    bad = tmp_path / "bad_camera.csv"
    bad.write_text("t_ns,x_mm,y_mm,z_mm,qw,qx,qy,qz\n1,2,3,4,2,0,0,0\n")
    p = run("temporal", "--tracker", tracker, "--camera", bad, "--out", out)
    assert p.returncode == 1 and p.stderr == f"lapnav calibrate: {bad}:2: column 'qw': expected a unit quaternion (|q| = 2.000000)\n", p.stderr
    bad.write_text("t_ns,x_mm,y_mm,z_mm,qw,qx,qy,qz\n1,2,nan,4,1,0,0,0\n")
    p = run("temporal", "--tracker", tracker, "--camera", bad, "--out", out)
    assert p.returncode == 1 and p.stderr == f"lapnav calibrate: {bad}:2: column 'y_mm': expected a finite number, got 'nan'\n", p.stderr
    p = run("temporal", "--tracker", tracker, "--camera", tracker, "--out", out)
    assert p.returncode == 1 and p.stderr == (f"lapnav calibrate: {tracker}:1: expected the header "
                                                        "t_ns,x_mm,y_mm,z_mm,qw,qx,qy,qz: 8 columns, got 12\n")


FRAMES_HEADER = "sequence,t_capture_ns,t_dequeued_ns,width,height,format"


def tracker_row(t_ns, n, frame):
    """A `lapnav track` row of tool 0A at pose n (4x4)."""
    p, q = n[:3, 3], quaternion(n[:3, :3])
    return f"{t_ns},0A,ok,{p[0]:.4f},{p[1]:.4f},{p[2]:.4f},{q[0]:.7f},{q[1]:.7f},{q[2]:.7f},{q[3]:.7f},0.1,{frame}"


def write_session(folder, frames, tracker, k):
    """frames.csv and tracker.csv as lapnav capture and lapnav track write them, and the camera file."""
    (folder / "frames.csv").write_text("\n".join([FRAMES_HEADER, *frames]) + "\n")
    (folder / "tracker.csv").write_text("\n".join([HEADER, *tracker]) + "\n")
    write_opencv_camera(folder / "camera.yaml", k, 640, 480)


def run_on_session(kind, folder, out, *extra):
    """lapnav calibrate KIND --session FOLDER (as write_session left it), which must succeed."""
    p = run(kind, "--session", folder, "--pattern", "chessboard:9x6:20", "--intrinsics", folder / "camera.yaml", "--out", out,
            *extra)
    assert p.returncode == 0, p.stderr
    return p


def test_handeye_from_a_recorded_session(tmp_path):
    """What lapnav capture --out and lapnav track write while the laparoscope visits stations:
    frames of the board, their frames.csv, and the sensor's pose stream."""
    k = np.array([[560.0, 0, 319.5], [0, 560.0, 239.5], [0, 0, 1]])
    x = homogeneous(rotation(0.2, -0.4, 0.3), [8.0, -5.0, 25.0])       # T_sensor_camera
    y = homogeneous(rotation(2.2, 0.1, -0.3), [-30.0, 80.0, -220.0])   # T_field_target
    rng = np.random.default_rng(12)
    frames, tracker, seq = [], [], 0
    while seq < 10:
        r = rotation(*rng.uniform(-0.45, 0.45, 2), rng.uniform(-0.4, 0.4))
        t = np.array([rng.uniform(-30, 30), rng.uniform(-20, 20), rng.uniform(330, 400)]) - r @ np.array([80.0, 50.0, 0])
        corners = [k @ (r @ np.array([i * 20.0, j * 20.0, 0]) + t) for j in range(6) for i in range(9)]
        if not all(10 < c[0] / c[2] < 630 and 10 < c[1] / c[2] < 470 for c in corners):
            continue
        write_grey_png(tmp_path / f"frame_{seq:06d}.png", render_board(k, r, t))
        t_ns = (seq + 1) * 1_000_000_000
        frames.append(f"{seq},{t_ns},{t_ns + 5_000_000},640,480,YUYV")
        n = y @ np.linalg.inv(homogeneous(r, t)) @ np.linalg.inv(x)  # T_field_sensor, held still at each station
        tracker += [tracker_row(t_ns + dt, n, seq) for dt in (-20_000_000, 0, 20_000_000)]
        seq += 1
    write_session(tmp_path, frames, tracker, k)
    out = tmp_path / "he.yaml"
    p = run_on_session("handeye", tmp_path, out)
    assert "10 frames with the target" in p.stdout
    got = read_pose_yaml(out.read_text(), "T_sensor_camera")
    assert np.linalg.norm(got[:3, 3] - x[:3, 3]) < 1.5, got
    assert angle_deg(got, x) < 0.3
    assert "refined_on: closures" in out.read_text()
    # On the features themselves: the same camera, and the rendering's own error as the fit's.
    p = run_on_session("handeye", tmp_path, out, "--refine-on-images", "--pixel-sd", 0.05)
    assert "refined on the features' reprojection" in p.stdout
    text = out.read_text()
    assert "refined_on: images" in text
    assert float(re.search(r"reprojection_rms_px: ([0-9.e-]+)", text).group(1)) < 0.15
    got = read_pose_yaml(text, "T_sensor_camera")
    assert np.linalg.norm(got[:3, 3] - x[:3, 3]) < 1.5, got
    assert angle_deg(got, x) < 0.3
    p = run("handeye", "--poses", tmp_path / "x.csv", "--out", out, "--refine-on-images")
    assert p.stderr == "lapnav calibrate: --refine-on-images needs --session (the features come from its frames)\n"
    p = run("handeye", "--session", tmp_path, "--out", out)
    assert p.returncode == 1
    assert p.stderr == "lapnav calibrate: --session needs --pattern and --intrinsics (the camera file)\n"
    p = run("handeye", "--poses", tmp_path / "x.csv", "--session", tmp_path, "--out", out)
    assert p.stderr == "lapnav calibrate: give either --poses or --session\n"
    # A session folder with broken parts: each named in one sentence.
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "tracker.csv").write_text((tmp_path / "tracker.csv").read_text())
    args = ("handeye", "--session", broken, "--pattern", "chessboard:9x6:20", "--intrinsics", tmp_path / "camera.yaml", "--out", out)
    p = run(*args)
    assert p.stderr == f"lapnav calibrate: cannot read {broken}/frames.csv (a session is what lapnav capture --out DIR --png writes)\n"
    (broken / "frames.csv").write_text("seq,t\n")
    p = run(*args)
    assert p.stderr == (f"lapnav calibrate: {broken}/frames.csv:1: expected the header "
                        "sequence,t_capture_ns,t_dequeued_ns,width,height,format: 6 columns, got 2\n")
    (broken / "frames.csv").write_text(FRAMES_HEADER + "\n0,1000,1001,720,576,YUYV\n")
    p = run(*args)
    assert p.stderr == f"lapnav calibrate: {broken}/frames.csv:2: frames are 720x576, the camera file is for 640x480\n"
    (broken / "frames.csv").write_text(FRAMES_HEADER + "\n0,1000,x,640,480,YUYV\n")
    p = run(*args)
    assert p.stderr == f"lapnav calibrate: {broken}/frames.csv:2: column 't_dequeued_ns': expected an integer, got 'x'\n"


def test_temporal_from_a_recorded_session(tmp_path):
    """A session recorded while the laparoscope swings before the board: each frame is stamped
    late_ms after it was taken (the capture path's delay), the tracker stream is on time."""
    k = np.array([[560.0, 0, 319.5], [0, 560.0, 239.5], [0, 0, 1]])
    x = homogeneous(rotation(0.2, -0.4, 0.3), [8.0, -5.0, 25.0])       # T_sensor_camera
    y = homogeneous(rotation(2.2, 0.1, -0.3), [-30.0, 80.0, -220.0])   # T_field_target
    late_ms = 60.0

    def camera_from_target(t):  # the camera swings about the board's centre, 350 mm away
        r = rotation(0.3 * math.sin(2.1 * t), 0.25 * math.sin(1.3 * t + 1), 0.3 * math.sin(1.7 * t + 2))
        return homogeneous(r, np.array([0, 0, 350.0]) - r @ np.array([80.0, 50.0, 0]))

    frames, tracker = [], []
    for seq in range(250):  # 10 s at 25 fps
        t = 1 + seq / 25
        m = camera_from_target(t)
        write_grey_png(tmp_path / f"frame_{seq:06d}.png", render_board(k, m[:3, :3], m[:3, 3], ss=2))
        t_ns = int((t + late_ms / 1000) * 1e9)
        frames.append(f"{seq},{t_ns},{t_ns + 5_000_000},640,480,YUYV")
    for i in range(440):  # 40 Hz, on time
        t = 0.9 + i / 40
        tracker.append(tracker_row(int(t * 1e9), y @ np.linalg.inv(camera_from_target(t)) @ np.linalg.inv(x), i))  # T_field_sensor
    write_session(tmp_path, frames, tracker, k)
    out = tmp_path / "temporal.yaml"
    p = run_on_session("temporal", tmp_path, out)
    assert "250 frames with the target" in p.stdout
    offset = float(re.search(r"video_to_tracker_offset_ms: (-?[0-9.e-]+)", out.read_text()).group(1))
    sd = float(re.search(r"offset_sd_ms: ([0-9.e-]+)", out.read_text()).group(1))
    assert abs(offset + late_ms) < max(3.5 * sd, 1.0), (offset, sd)
    assert abs(offset + late_ms) < 3.0, (offset, sd)
