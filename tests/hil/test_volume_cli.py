"""`lapnav volume` and `lapnav register --detect-ct` as separate processes: the real CTs of
../shared/data report the geometry SOURCES.md states; label maps written here in NRRD (LPS and
RAS) report each label's voxels and millilitres as numpy counts them; bad label tables and
paths get one sentence; markers placed in a CT written here are found at their true places and
register to a known transform."""
import json
import os
import re
import subprocess

import numpy as np
import pytest

from lapnav_hil import LAPNAV, SHARED, angle_deg, expect_one_sentence, homogeneous, read_pose_yaml, rotation

CT_DATA = SHARED / "ct"


def run(*args, cwd=None):
    return subprocess.run([os.path.abspath(LAPNAV), *map(str, args)], capture_output=True, text=True, timeout=300, cwd=cwd)


def info(path, *extra):
    p = run("volume", "info", path, "--json", *extra)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def write_nrrd(path, voxels, spacing, direction, origin, space="left-posterior-superior"):
    """voxels indexed [k, j, i]; direction's columns are the index axes in `space`."""
    kinds = {np.dtype(np.uint8): "uchar", np.dtype(np.int16): "short", np.dtype(np.uint16): "ushort"}
    nz, ny, nx = voxels.shape
    axes = " ".join("(" + ",".join(f"{v:.12g}" for v in direction[:, a] * spacing[a]) + ")" for a in range(3))
    header = (f"NRRD0004\ntype: {kinds[voxels.dtype]}\ndimension: 3\nspace: {space}\nsizes: {nx} {ny} {nz}\n"
              f"space directions: {axes}\nspace origin: ({','.join(f'{v:.12g}' for v in origin)})\n"
              "endian: little\nencoding: raw\n\n")
    path.write_bytes(header.encode() + voxels.astype(voxels.dtype.newbyteorder("<")).tobytes())


def physical(ijk, spacing, direction, origin):
    return np.asarray(origin) + direction @ (np.asarray(spacing) * np.asarray(ijk))


@pytest.mark.skipif(not CT_DATA.exists(), reason="needs ../shared/data/ct")
def test_real_ct_geometry_as_sources_states():
    d = info(CT_DATA / "igstk_E000192_ct_dicom")
    assert d["dims"] == [512, 512, 5]
    assert d["spacing_mm"] == [0.671875, 0.671875, 5.0]
    assert np.allclose(d["origin_mm"], [-153.66406, -307.66406, -196.0], atol=1e-5)
    assert np.allclose(d["direction"], np.eye(3))
    assert (d["min"], d["max"], d["units"]) == (-1024, 1282, "HU")
    assert "labels" not in d
    # One file of the series, named as a user in its folder would: the whole series.
    p = run("volume", "info", "I0092934.dcm", "--json", cwd=CT_DATA / "igstk_E000192_ct_dicom")
    assert p.returncode == 0 and json.loads(p.stdout)["dims"] == [512, 512, 5], p.stderr
    licence = CT_DATA / "slicer_CTHeadAxialDicom" / "LICENSE-3DSlicer.txt"
    expect_one_sentence(run("volume", "info", licence), "volume", f"{licence}: is not a volume lapnav reads...")
    q = info(CT_DATA / "vtk_headsq_quarter" / "quarter.nhdr")
    assert (q["dims"], q["spacing_mm"], q["min"], q["max"]) == ([64, 64, 93], [3.2, 3.2, 1.5], 0, 3926)
    assert any("space directions" in w for w in q["warnings"])


@pytest.mark.skipif(not CT_DATA.exists(), reason="needs ../shared/data/ct")
def test_convert_keeps_geometry_and_values(tmp_path):
    for name in ("ct.nrrd", "ct.nii.gz", "ct.mha"):
        p = run("volume", "convert", CT_DATA / "igstk_E000192_ct_dicom", tmp_path / name)
        assert p.returncode == 0, p.stderr
        d = info(tmp_path / name)
        assert d["dims"] == [512, 512, 5] and (d["min"], d["max"]) == (-1024, 1282)
        assert np.allclose(d["origin_mm"], [-153.66406, -307.66406, -196.0], atol=1e-4)
        assert np.allclose(d["spacing_mm"], [0.671875, 0.671875, 5.0], atol=1e-6)


def liver_labels():
    """A small label map: parenchyma, a vessel, a tumour, and a value the table does not list."""
    labels = np.zeros((20, 30, 40), np.uint8)
    labels[2:18, 5:25, 5:35] = 1
    labels[8:12, 14:16, 5:35] = 2
    k, j, i = np.mgrid[0:20, 0:30, 0:40]
    labels[(i - 25) ** 2 + (j - 10) ** 2 + ((k - 10) * 2.5) ** 2 <= 16] = 4
    labels[0, 0, 0:3] = 9
    return labels


TABLE = """labels:
  - {value: 1, name: parenchyma, colour: [205, 110, 90], opacity: 0.25}
  - {value: 2, name: portal vein, colour: [60, 90, 220], opacity: 0.8}
  - {value: 4, name: tumour, colour: [250, 230, 0], opacity: 1}
  - {value: 5, name: hepatic vein, colour: [80, 200, 240], opacity: 0.8}
"""


def test_label_map_counts_and_millilitres(tmp_path):
    labels = liver_labels()
    spacing, origin = [0.8, 0.8, 2.0], [-120.5, 30.25, 980.0]
    direction = rotation(0.2, -0.3, 0.5)
    write_nrrd(tmp_path / "liver.nrrd", labels, spacing, direction, origin)
    (tmp_path / "liver.labels.yaml").write_text(TABLE)  # found beside the volume
    d = info(tmp_path / "liver.nrrd")
    assert d["dims"] == [40, 30, 20]
    assert np.allclose(d["spacing_mm"], spacing) and np.allclose(d["origin_mm"], origin)
    assert np.allclose(d["direction"], direction, atol=1e-9)
    got = {l["value"]: l for l in d["labels"]}
    assert sorted(got) == [1, 2, 4, 9]
    for value, l in got.items():
        count = int((labels == value).sum())
        assert l["voxels"] == count
        assert l["volume_ml"] == pytest.approx(count * 0.8 * 0.8 * 2.0 / 1000)
    assert got[4]["name"] == "tumour" and got[4]["colour"] == [250, 230, 0] and got[9]["name"] is None
    assert any("value 9" in w for w in d["warnings"]) and any("hepatic vein" in w for w in d["warnings"])
    text = run("volume", "info", tmp_path / "liver.nrrd").stdout
    assert re.search(r"4 tumour +%d voxels" % int((labels == 4).sum()), text), text


def test_ras_nrrd_is_turned_into_lps(tmp_path):
    direction = rotation(0.1, 0.2, -0.4)
    write_nrrd(tmp_path / "ras.nrrd", liver_labels(), [1.0, 1.5, 2.0], direction, [10.0, -20.0, 30.0],
               space="right-anterior-superior")
    d = info(tmp_path / "ras.nrrd")
    flip = np.diag([-1.0, -1.0, 1.0])
    assert np.allclose(d["origin_mm"], [-10.0, 20.0, 30.0])
    assert np.allclose(d["direction"], flip @ direction, atol=1e-9)


def test_bad_label_tables_and_paths_are_one_sentence(tmp_path):
    write_nrrd(tmp_path / "liver.nrrd", liver_labels(), [1, 1, 1], np.eye(3), [0, 0, 0])
    cases = {
        "opacity.yaml": ("labels:\n  - {value: 1, name: a, colour: [1, 2, 3], opacity: 2}\n",
                         "opacity.yaml:2: field 'labels[0].opacity': expected a number from 0 to 1"),
        "colour.yaml": ("labels:\n  - {value: 1, name: a, colour: [1, 2]}\n",
                        "colour.yaml:2: field 'labels[0].colour': expected [red, green, blue], each 0 to 255"),
        "twice.yaml": ("labels:\n  - {value: 1, name: a, colour: [1, 2, 3]}\n  - {value: 1, name: b, colour: [1, 2, 3]}\n",
                       "twice.yaml:3: field 'labels[1].value': the value 1 is listed twice"),
        "zero.yaml": ("labels:\n  - {value: 0, name: a, colour: [1, 2, 3]}\n",
                      "zero.yaml:2: field 'labels[0].value': expected 1 to 65535 (0 is the background)"),
        "typo.yaml": ("labels:\n  - {value: 1, name: a, color: [1, 2, 3]}\n",
                      "typo.yaml:2: field 'labels[0].color': unknown field (known: colour, name, opacity, value)"),
    }
    for name, (text, sentence) in cases.items():
        (tmp_path / name).write_text(text)
        p = run("volume", "info", tmp_path / "liver.nrrd", "--labels", tmp_path / name)
        expect_one_sentence(p, "volume", f"{tmp_path / sentence}")
    expect_one_sentence(run("volume", "info", tmp_path / "absent.nrrd"), "volume", f"{tmp_path / 'absent.nrrd'}: does not exist")
    (tmp_path / "notes.txt").write_text("hello\n")
    expect_one_sentence(run("volume", "info", tmp_path / "notes.txt"), "volume",
                        f"{tmp_path / 'notes.txt'}: is not a volume lapnav reads (a DICOM folder or file, .nrrd, .nhdr, .nii, "
                        ".nii.gz, .mhd, .mha)")
    expect_one_sentence(run("volume", "convert", tmp_path / "liver.nrrd", tmp_path / "out.vtk"), "volume",
                        f"{tmp_path / 'out.vtk'}: names no volume format lapnav writes (.nrrd, .nhdr, .nii, .nii.gz, .mhd, .mha)")


def marker_ct(centres_ijk, shape=(40, 80, 80), spacing=(0.9, 0.9, 2.0)):
    """Soft tissue with noise and 4 mm spheres of 2500 HU, partial volume from 4x4x4 sub-samples."""
    rng = np.random.default_rng(5)
    ct = np.full(shape, 40.0)
    sub = (np.arange(4) + 0.5) / 4 - 0.5
    for c in centres_ijk:
        lo = np.floor(np.array(c) - np.array([3, 3, 2])).astype(int)
        for k in range(lo[2], lo[2] + 6):
            for j in range(lo[1], lo[1] + 8):
                for i in range(lo[0], lo[0] + 8):
                    di, dj, dk = np.meshgrid(i + sub - c[0], j + sub - c[1], k + sub - c[2], indexing="ij")
                    r2 = (di * spacing[0]) ** 2 + (dj * spacing[1]) ** 2 + (dk * spacing[2]) ** 2
                    ct[k, j, i] += 2460.0 * np.mean(r2 <= 4.0)
    return np.round(ct + rng.normal(0, 15, shape)).astype(np.int16), spacing


def test_detect_markers_then_register(tmp_path):
    centres = [(15.3, 20.7, 8.2), (60.6, 18.1, 12.5), (40.2, 62.4, 20.8), (18.9, 58.3, 30.1), (65.1, 55.5, 26.4)]
    ct, spacing = marker_ct(centres)
    direction, origin = rotation(0.05, -0.1, 0.3), np.array([-140.0, -260.0, -310.0])
    write_nrrd(tmp_path / "ct.nrrd", ct, spacing, direction, origin)
    truth = [physical(c, spacing, direction, origin) for c in centres]
    p = run("register", "--detect-ct", tmp_path / "ct.nrrd", "--marker-mm", 4, "--save-detected", tmp_path / "ct.csv")
    assert p.returncode == 0, p.stderr
    assert "5 markers among 5 candidates" in p.stdout, p.stdout
    rows = [line.split(",") for line in (tmp_path / "ct.csv").read_text().splitlines()[1:]]
    found = {r[0]: np.array([float(v) for v in r[1:]]) for r in rows}
    assert len(found) == 5
    for t in truth:
        assert min(np.linalg.norm(f - t) for f in found.values()) < 0.15  # sub-voxel
    # The true markers in the field through a known transform, without tracker noise: what is
    # left of the registration's error is the detection's.
    T = homogeneous(rotation(0.3, 0.8, -1.2), [250.0, -40.0, 1100.0])
    field = {n: (T @ np.array([*min(truth, key=lambda t: np.linalg.norm(f - t)), 1.0]))[:3] for n, f in found.items()}
    (tmp_path / "field.csv").write_text("name,x_mm,y_mm,z_mm\n" + "".join(f"{n},{v[0]},{v[1]},{v[2]}\n" for n, v in field.items()))
    p = run("register", "--ct-fiducials", tmp_path / "ct.csv", "--tracker-fiducials", tmp_path / "field.csv", "--out",
            tmp_path / "registration.yaml")
    assert p.returncode == 0, p.stderr
    text = (tmp_path / "registration.yaml").read_text()
    got = read_pose_yaml(text, "T_field_ct")
    assert angle_deg(got, T) < 0.2
    for t in truth:
        assert np.linalg.norm((got @ np.array([*t, 1.0]))[:3] - (T @ np.array([*t, 1.0]))[:3]) < 0.2
    assert float(re.search(r"fre_rms_mm: ([0-9.e-]+)", text).group(1)) < 0.1


def test_detect_refuses_registration_options(tmp_path):
    write_nrrd(tmp_path / "ct.nrrd", np.zeros((4, 4, 4), np.int16), [1, 1, 1], np.eye(3), [0, 0, 0])
    p = run("register", "--detect-ct", tmp_path / "ct.nrrd", "--ct-fiducials", tmp_path / "ct.csv")
    expect_one_sentence(p, "register", "--detect-ct finds markers in a CT; it does not register...")
    p = run("register", "--detect-ct", tmp_path / "ct.nrrd", "--threshold", "nan")
    expect_one_sentence(p, "register", "--threshold must be a finite value (HU for CT)")
    p = run("register", "--detect-ct", tmp_path / "ct.nrrd", "--marker-mm", "-4")
    assert p.returncode != 0 and "--marker-mm" in p.stderr, p.stderr
    p = run("register", "--detect-ct", tmp_path / "ct.nrrd", "--save-detected", tmp_path / "f.csv")
    expect_one_sentence(p, "register", f"no marker found: {tmp_path / 'f.csv'} not written")
