"""`lapnav filter` as a separate process on pose streams written here with known truth: a
slow hand-held motion sampled at 40 Hz with Aurora-like noise (0.5 mm, 0.3 deg RMS) and a few
5 mm distortion spikes."""
import csv
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from lapnav_hil import LAPNAV
HEADER = "t_ns,tool,status,x_mm,y_mm,z_mm,qw,qx,qy,qz,quality,frame"
RATE_HZ = 40.0
T0_NS = 5_000_000_000


def truth(t):
    """Position (mm) and quaternion (w, x, y, z) of the tool at t seconds."""
    p = np.array([30 * math.sin(0.8 * t), 20 * math.sin(0.5 * t + 1), -250 + 10 * math.sin(0.3 * t)])
    angle = 0.4 * math.sin(0.6 * t)
    q = np.array([math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)])
    return p, q


def quat_angle(a, b):
    return 2 * math.acos(min(1.0, abs(float(np.dot(a, b)))))


def write_stream(path, n=1200, spikes=(), seed=1, noise=1.0):
    """`noise` times the Aurora's noise, the quality value nominal whatever it is."""
    rng = np.random.default_rng(seed)
    rows = [HEADER]
    for i in range(n):
        t = i / RATE_HZ
        p, q = truth(t)
        p = p + rng.normal(0, noise * 0.5 / math.sqrt(3), 3)
        if i in spikes:
            p = p + np.array([5.0, 0, 0])
        dq = rng.normal(0, noise * math.radians(0.3) / math.sqrt(3), 3) / 2
        q = np.array([q[0] - q[1:] @ dq, *(q[0] * dq + q[1:] + np.cross(dq, q[1:]))])
        q /= np.linalg.norm(q)
        if q[0] < 0:
            q = -q
        rows.append(f"{T0_NS + round(t * 1e9)},0A,ok,{p[0]:.3f},{p[1]:.3f},{p[2]:.3f},"
                    f"{q[0]:.6f},{q[1]:.6f},{q[2]:.6f},{q[3]:.6f},0.1000,{i}")
    path.write_text("\n".join(rows) + "\n")


def run_filter(*args):
    return subprocess.run([LAPNAV, "filter", *map(str, args)], capture_output=True, text=True, timeout=60)


def read_rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def errors(rows, skip=40):
    pos, rot = [], []
    for r in rows[skip:]:
        if r["status"] != "ok":
            continue
        p, q = truth((int(r["t_ns"]) - T0_NS) * 1e-9)
        pos.append(np.linalg.norm(np.array([float(r[k]) for k in ("x_mm", "y_mm", "z_mm")]) - p))
        rot.append(quat_angle(np.array([float(r[k]) for k in ("qw", "qx", "qy", "qz")]), q))
    return math.sqrt(np.mean(np.square(pos))), math.sqrt(np.mean(np.square(rot)))


@pytest.mark.parametrize("model", ["cv", "ca"])
def test_filtered_stream_is_closer_to_truth(tmp_path, model):
    raw, out = tmp_path / "raw.csv", tmp_path / "filtered.csv"
    write_stream(raw)
    r = run_filter("--in", raw, "--out", out, "--model", model)
    assert r.returncode == 0, r.stderr
    assert out.read_text().splitlines()[0] == HEADER
    raw_rows, rows = read_rows(raw), read_rows(out)
    assert len(rows) == len(raw_rows)
    assert [r["frame"] for r in rows] == [r["frame"] for r in raw_rows]
    raw_p, raw_r = errors(raw_rows)
    p, rot = errors(rows)
    assert raw_p == pytest.approx(0.5, rel=0.1)
    assert p < 0.7 * raw_p
    assert rot < 0.7 * raw_r
    assert "0A: 1199 accepted, 1 started" in r.stderr


@pytest.mark.parametrize("noise", [1, 2, 4])
def test_the_noise_is_learned_and_printed(tmp_path, noise):
    """The filter learns the stream's noise and smooths as at the configured one; lapnav filter
    prints what it learned."""
    raw, out = tmp_path / "raw.csv", tmp_path / "filtered.csv"
    write_stream(raw, noise=noise, n=2400)
    r = run_filter("--in", raw, "--out", out)
    assert r.returncode == 0, r.stderr
    line = next(x for x in r.stderr.splitlines() if x.startswith("lapnav filter: 0A: noise "))
    words = line.split()
    position_mm, rotation_deg = float(words[4]), float(words[7])
    assert position_mm == pytest.approx(noise * 0.5 / math.sqrt(3), rel=0.15), line
    assert rotation_deg == pytest.approx(noise * 0.3 / math.sqrt(3), rel=0.15), line
    assert "times the configured 0.290 mm and 0.170 deg" in line
    raw_p, raw_r = errors(read_rows(raw), skip=400)
    p, rot = errors(read_rows(out), skip=400)
    assert p < 0.75 * raw_p and rot < 0.75 * raw_r, (p / raw_p, rot / raw_r)


def test_spikes_come_out_rejected_and_counted(tmp_path):
    raw, out = tmp_path / "raw.csv", tmp_path / "filtered.csv"
    spikes = (300, 600, 900)
    write_stream(raw, spikes=spikes)
    r = run_filter("--in", raw, "--out", out)
    assert r.returncode == 0, r.stderr
    rows = read_rows(out)
    assert [i for i, row in enumerate(rows) if row["status"] == "rejected"] == list(spikes)
    for i in spikes:  # the row carries the prediction, not the spike
        p, _ = truth((int(rows[i]["t_ns"]) - T0_NS) * 1e-9)
        assert abs(float(rows[i]["x_mm"]) - p[0]) < 1.0
    assert "3 gated" in r.stderr


def test_at_times_interpolates_between_samples(tmp_path):
    raw, out, times = tmp_path / "raw.csv", tmp_path / "at.csv", tmp_path / "times.csv"
    write_stream(raw)
    # Midway between samples, one past the last sample within the horizon, one far beyond.
    wanted = [T0_NS + round((i + 0.5) / RATE_HZ * 1e9) for i in range(100, 1100, 7)]
    last = T0_NS + round(1199 / RATE_HZ * 1e9)
    wanted += [last + 20_000_000, last + 5_000_000_000]
    times.write_text("t_ns\n" + "\n".join(map(str, wanted)) + "\n")
    r = run_filter("--in", raw, "--out", out, "--at-times", times)
    assert r.returncode == 0, r.stderr
    rows = read_rows(out)
    assert [int(r["t_ns"]) for r in rows] == sorted(wanted)
    assert all(r["status"] == "ok" for r in rows[:-1])
    assert rows[-1]["status"] == "missing"  # beyond the prediction horizon: no pose yet
    p, rot = errors(rows[:-1], skip=0)
    assert p < 0.35 and rot < math.radians(0.25)


def test_malformed_rows_name_the_line_or_are_skipped_and_counted(tmp_path):
    raw, out = tmp_path / "raw.csv", tmp_path / "o.csv"
    write_stream(raw, n=50)
    lines = raw.read_text().splitlines()
    lines[3] = lines[3].replace(",ok,", ",okay,")
    lines[7] = ",".join(lines[7].split(",")[:5])
    raw.write_text("\n".join(lines) + "\n")
    r = run_filter("--in", raw, "--out", out)
    assert r.returncode == 1
    assert f"{raw}:4: column 'status': expected ok, missing" in r.stderr
    r = run_filter("--in", raw, "--out", out, "--skip-bad")
    assert r.returncode == 0, r.stderr
    assert len(read_rows(out)) == 48
    assert f"skipped 2 malformed rows; the first: {raw}:4:" in r.stderr


def test_bad_inputs_get_one_clear_sentence(tmp_path):
    raw, out = tmp_path / "raw.csv", tmp_path / "o.csv"
    raw.write_text("time,x\n1,2\n")
    r = run_filter("--in", raw, "--out", out)
    assert r.returncode == 1 and f"{raw}:1: expected the header t_ns,tool,status," in r.stderr
    write_stream(raw, n=10)
    cfg = tmp_path / "filter.yaml"
    cfg.write_text("filter:\n  responsiveness_hz: 2\n  tools:\n    0A:\n      gate_probability: 3\n")
    r = run_filter("--in", raw, "--out", out, "--config", cfg)
    assert r.returncode == 1
    assert f"{cfg}:5: field 'filter.tools.0A.gate_probability': expected a probability" in r.stderr
    cfg.write_text("filter:\n  smoothing_steps: -1\n")
    r = run_filter("--in", raw, "--out", out, "--config", cfg)
    assert r.returncode == 1 and f"{cfg}:2: field 'filter.smoothing_steps': expected 0 (off) to 64" in r.stderr
    for field, value, expected in (("noise_window_s", "0.1", "expected 0.5 to 600 seconds"),
                                   ("noise_max_ratio", "0.5", "expected 1 (learn nothing above the sigmas) to 1000"),
                                   ("learn_noise", "sometimes", "true or false")):
        cfg.write_text(f"filter:\n  {field}: {value}\n")
        r = run_filter("--in", raw, "--out", out, "--config", cfg)
        assert r.returncode == 1 and f"{cfg}:2: field 'filter.{field}': " in r.stderr and expected in r.stderr, r.stderr
    cfg.write_text("filter:\n  responsivness_hz: 2\n")
    r = run_filter("--in", raw, "--out", out, "--config", cfg)
    assert r.returncode == 1 and "field 'filter.responsivness_hz': unknown field" in r.stderr
    r = run_filter("--in", tmp_path / "absent.csv", "--out", out)
    assert r.returncode == 1 and "absent.csv: cannot be read (No such file or directory)" in r.stderr
    r = run_filter("--in", raw, "--out", out, "--model", "kalman")
    assert r.returncode != 0 and "--model" in r.stderr
    times = tmp_path / "times.csv"
    times.write_text("t_ns\n5000000000\n12.5e9\n")
    r = run_filter("--in", raw, "--out", out, "--at-times", times)
    assert r.returncode == 1 and f"{times}:3: column 't_ns': expected integer nanoseconds, got '12.5e9'" in r.stderr
    times.write_text("time\n1\n")
    r = run_filter("--in", raw, "--out", out, "--at-times", times)
    assert r.returncode == 1 and f"{times}:1: expected the header t_ns: column 1 is 'time', expected 't_ns'" in r.stderr
    r = run_filter("--in", raw, "--out", tmp_path / "no-such-dir" / "o.csv")
    assert r.returncode == 1 and "cannot write" in r.stderr


def test_the_shipped_config_gives_the_defaults(tmp_path):
    raw, with_cfg, without = tmp_path / "raw.csv", tmp_path / "a.csv", tmp_path / "b.csv"
    write_stream(raw)
    shipped = Path(__file__).resolve().parents[2] / "config" / "filter.yaml"
    r = run_filter("--in", raw, "--out", with_cfg, "--config", shipped)
    assert r.returncode == 0, r.stderr
    assert run_filter("--in", raw, "--out", without).returncode == 0
    assert with_cfg.read_text() == without.read_text()


def test_a_config_file_sets_tools_apart(tmp_path):
    raw, out = tmp_path / "raw.csv", tmp_path / "o.csv"
    write_stream(raw)
    cfg = tmp_path / "filter.yaml"
    cfg.write_text("filter:\n  model: cv\n  tools:\n    0A: {responsiveness_hz: 50}\n")
    r = run_filter("--in", raw, "--out", out, "--config", cfg)
    assert r.returncode == 0, r.stderr
    fast, _ = errors(read_rows(out))
    raw_p, _ = errors(read_rows(raw))
    assert 0.9 * raw_p < fast < raw_p  # a 50 Hz "filter" passes almost all of the noise
