"""`lapnav register` as a separate process: skin markers in CT millimetres (LPS, far from the
origin) and the same markers digitised in the tracker's field through a known transform with
noise; the transform, FRE and per-fiducial figures come back, the file holds them, and bad
lists get one sentence naming the file and line."""
import math
import re
import subprocess

import numpy as np

from lapnav_hil import HEADER, LAPNAV, angle_deg, expect_one_sentence, homogeneous, quaternion, read_pose_yaml, rotation

CT = {"F1": (-160, -310, -180), "F2": (-40, -330, -175), "F3": (80, -300, -185), "F4": (-150, -180, -120),
      "F5": (70, -190, -110), "F6": (-50, -260, -60)}


def run(*args):
    return subprocess.run([LAPNAV, "register", *map(str, args)], capture_output=True, text=True, timeout=120)


def write_points(path, points):
    path.write_text("name,x_mm,y_mm,z_mm\n" + "".join(f"{n},{p[0]:.4f},{p[1]:.4f},{p[2]:.4f}\n" for n, p in points.items()))


def test_register_recovers_a_known_transform(tmp_path):
    truth = homogeneous(rotation(0.4, -1.1, 2.0), [-412.5, 88.25, 1305.0])  # T_field_ct
    rng = np.random.default_rng(3)
    field = {n: (truth @ np.array([*p, 1.0]))[:3] + rng.normal(0, 0.3, 3) for n, p in CT.items()}
    write_points(tmp_path / "ct.csv", CT)
    # The tracker's list in another order: they pair by name.
    write_points(tmp_path / "tracker.csv", dict(reversed(list(field.items()))))
    write_points(tmp_path / "targets.csv", {"tumour": (-40, -250, -130)})
    out = tmp_path / "registration.yaml"
    p = run("--ct-fiducials", tmp_path / "ct.csv", "--tracker-fiducials", tmp_path / "tracker.csv", "--targets",
            tmp_path / "targets.csv", "--out", out)
    assert p.returncode == 0, p.stderr
    text = out.read_text()
    got = read_pose_yaml(text, "T_field_ct")
    assert angle_deg(got, truth) < 0.5
    tumour = np.array([-40.0, -250.0, -130.0, 1.0])
    assert np.linalg.norm((got @ tumour)[:3] - (truth @ tumour)[:3]) < 1.0
    fre = float(re.search(r"fre_rms_mm: ([0-9.e-]+)", text).group(1))
    assert 0.1 < fre < 0.6, fre  # 0.3 mm per axis: FRE about sqrt(3 (1 - 2/6)) 0.3 = 0.42
    assert re.search(r"F6 +[0-9.]+ mm +[0-9.]+ mm", p.stdout)
    assert "predicted TRE" in p.stdout and "tumour" in p.stdout
    assert "fle_estimated: true" in text
    assert "leave_one_out_mm" in text
    p = run("--ct-fiducials", tmp_path / "ct.csv", "--tracker-fiducials", tmp_path / "tracker.csv", "--fle-mm", 0.5, "--out", out)
    assert p.returncode == 0 and "FLE 0.50 mm RMS (given)" in p.stdout


def test_register_errors_are_one_sentence(tmp_path):
    write_points(tmp_path / "ct.csv", CT)
    line = {n: (float(i) * 10, 0.0, 0.0) for i, n in enumerate(CT)}
    write_points(tmp_path / "line.csv", line)
    (tmp_path / "header.csv").write_text("label,x,y,z\nF1,1,2,3\n")
    (tmp_path / "row.csv").write_text("name,x_mm,y_mm,z_mm\nF1,1,2,3\nF2,1,two,3\n")
    (tmp_path / "twice.csv").write_text("name,x_mm,y_mm,z_mm\nF1,1,2,3\nF1,4,5,6\n")
    (tmp_path / "nan.csv").write_text("name,x_mm,y_mm,z_mm\nF1,1,nan,3\n")
    ct, out = tmp_path / "ct.csv", tmp_path / "r.yaml"
    cases = [
        ((tmp_path / "absent.csv", ct), f"{tmp_path / 'absent.csv'}: cannot be read (No such file or directory)"),
        ((tmp_path / "header.csv", ct), f"{tmp_path / 'header.csv'}:1: expected the header name,x_mm,y_mm,z_mm: column 1 is 'label', expected 'name'"),
        ((tmp_path / "row.csv", ct), f"{tmp_path / 'row.csv'}:3: column 'y_mm': expected a finite number, got 'two'"),
        ((tmp_path / "twice.csv", ct), f"{tmp_path / 'twice.csv'}:3: column 'name': 'F1' appears twice"),
        ((tmp_path / "nan.csv", ct), f"{tmp_path / 'nan.csv'}:2: column 'y_mm': expected a finite number, got 'nan'"),
        ((tmp_path / "line.csv", tmp_path / "line.csv"), "the fiducials are nearly on one line..."),
    ]
    for (a, b), sentence in cases:
        expect_one_sentence(run("--ct-fiducials", a, "--tracker-fiducials", b, "--out", out), "register", sentence)
    assert not out.exists()
    p = run("--ct-fiducials", ct, "--tracker-fiducials", ct, "--out", tmp_path / "nodir" / "r.yaml")
    assert p.stderr == f"lapnav register: cannot write {tmp_path / 'nodir' / 'r.yaml'}: {tmp_path / 'nodir'} is not a directory\n"


def test_register_from_a_pointer_held_on_each_fiducial(tmp_path):
    """The pointer's pose stream as `lapnav track` writes it (tool 0B, 40 Hz), held 2 s on each
    fiducial in the CT list's order with tremor, moving 1.5 s between them; its tip offset as
    `lapnav calibrate pivot` writes it."""
    truth = homogeneous(rotation(0.4, -1.1, 2.0), [-412.5, 88.25, 1305.0])  # T_field_ct
    tip = np.array([2.0, -1.5, 160.0])
    rng = np.random.default_rng(9)
    targets = [(truth @ np.array([*p, 1.0]))[:3] for p in CT.values()]
    rows, t = [], 0

    def pose_row(at, tilt):
        r = rotation(tilt, 0.3, 0.1)
        p, q = at - r @ tip, quaternion(r)
        return f"{t},0B,ok,{p[0]:.4f},{p[1]:.4f},{p[2]:.4f},{q[0]:.7f},{q[1]:.7f},{q[2]:.7f},{q[3]:.7f},0.1,{len(rows)}"

    for i, at in enumerate(targets):
        for k in range(80):
            rows.append(pose_row(at + rng.normal(0, 0.08, 3), 0.3 + 0.05 * math.sin(k / 5)))
            t += 25_000_000
        if i + 1 < len(targets):
            for k in range(60):
                a = k / 60
                rows.append(pose_row((1 - a) * at + a * targets[i + 1] + [0, 0, 40 * math.sin(math.pi * a)], 0.3))
                t += 25_000_000
    (tmp_path / "pointer.csv").write_text("\n".join([HEADER, *rows]) + "\n")
    (tmp_path / "pointer.yaml").write_text(f"tool: 0B\ntip_mm: [{tip[0]}, {tip[1]}, {tip[2]}]\n")
    write_points(tmp_path / "ct.csv", CT)
    out, saved = tmp_path / "registration.yaml", tmp_path / "digitised.csv"
    p = run("--ct-fiducials", tmp_path / "ct.csv", "--pointer-stream", tmp_path / "pointer.csv", "--pointer",
            tmp_path / "pointer.yaml", "--save-digitised", saved, "--out", out)
    assert p.returncode == 0, p.stderr
    assert "pointer 0B: 6 still windows" in p.stdout
    got = read_pose_yaml(out.read_text(), "T_field_ct")
    assert angle_deg(got, truth) < 0.2
    assert float(re.search(r"fre_rms_mm: ([0-9.e-]+)", out.read_text()).group(1)) < 0.15
    assert saved.read_text().splitlines()[0] == "name,x_mm,y_mm,z_mm" and len(saved.read_text().splitlines()) == 7
    # One fiducial fewer in the CT list than holds: refused, saying what was found.
    write_points(tmp_path / "five.csv", dict(list(CT.items())[:5]))
    p = run("--ct-fiducials", tmp_path / "five.csv", "--pointer-stream", tmp_path / "pointer.csv", "--pointer",
            tmp_path / "pointer.yaml", "--out", out)
    assert p.stderr == (f"lapnav register: {tmp_path / 'pointer.csv'}: 6 still windows, but the CT lists 5 fiducials; "
                        "hold the pointer still on each, in the list's order\n"), p.stderr
    (tmp_path / "bad.yaml").write_text("tool: 0B\ntip: [1, 2, 3]\n")
    p = run("--ct-fiducials", tmp_path / "ct.csv", "--pointer-stream", tmp_path / "pointer.csv", "--pointer", tmp_path / "bad.yaml",
            "--out", out)
    assert p.stderr == f"lapnav register: {tmp_path / 'bad.yaml'}: expected tip_mm: [x, y, z], as lapnav calibrate pivot writes it\n"
    p = run("--ct-fiducials", tmp_path / "ct.csv", "--out", out)
    assert p.stderr == "lapnav register: give --tracker-fiducials, or --pointer-stream and --pointer\n"
