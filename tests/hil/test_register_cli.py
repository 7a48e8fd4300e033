"""`lapnav register` as a separate process: skin markers in CT millimetres (LPS, far from the
origin) and the same markers digitised in the tracker's field through a known transform with
noise; the transform, FRE and per-fiducial figures come back, the file holds them, and bad
lists get one sentence naming the file and line."""
import re
import subprocess

import numpy as np

from test_calibrate_cli import LAPNAV, angle_deg, homogeneous, read_pose_yaml, rotation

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
        ((tmp_path / "absent.csv", ct), f"{tmp_path / 'absent.csv'}: cannot be read"),
        ((tmp_path / "header.csv", ct), f"{tmp_path / 'header.csv'}:1: expected the header name,x_mm,y_mm,z_mm"),
        ((tmp_path / "row.csv", ct), f"{tmp_path / 'row.csv'}:3: 'two' is not a number"),
        ((tmp_path / "twice.csv", ct), f"{tmp_path / 'twice.csv'}:3: F1 appears twice"),
        ((tmp_path / "nan.csv", ct), f"{tmp_path / 'nan.csv'}:2: the position is not finite"),
        ((tmp_path / "line.csv", tmp_path / "line.csv"), None),
    ]
    for (a, b), sentence in cases:
        p = run("--ct-fiducials", a, "--tracker-fiducials", b, "--out", out)
        assert p.returncode == 1, (a, p.stdout)
        if sentence is None:
            assert p.stderr.startswith("lapnav register: the fiducials are nearly on one line"), p.stderr
        else:
            assert p.stderr == f"lapnav register: {sentence}\n", p.stderr
    assert not out.exists()
    p = run("--ct-fiducials", ct, "--tracker-fiducials", ct, "--out", tmp_path / "nodir" / "r.yaml")
    assert p.stderr == f"lapnav register: cannot write {tmp_path / 'nodir' / 'r.yaml'}: {tmp_path / 'nodir'} is not a directory\n"
