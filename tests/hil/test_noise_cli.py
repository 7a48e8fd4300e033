"""`lapnav run` on the liver scene with the simulated tracker's noise known (world.tracker_noise),
on the lockstep clock: each tool's filter learns that noise, the metrics, the frame log and the
summary report it, the HUD warns of a field noisier than the specification, and learning
brings the overlay's tracker error down against the same run with learning off."""
import numpy as np
import pytest
import yaml

from lapnav_hil import frame_log_rows, lapnav_run_ok, number, read_png, scene_with

CONFIGURED_MM, CONFIGURED_DEG = 0.29, 0.17  # config/filter.yaml's sigmas per axis
NOISY = {"position_sigma_mm": 0.7, "rotation_sigma_deg": 0.4}  # 2.4 times the configured


def run(tmp_path, name, noise=None, learn=True, *args):
    filter_cfg = tmp_path / f"{name}-filter.yaml"
    filter_cfg.write_text(f"filter:\n  learn_noise: {'true' if learn else 'false'}\n")
    scene = scene_with(tmp_path, name=f"{name}.yaml", set={"world.tracker_noise": noise} if noise else None)
    edited = yaml.safe_load(scene.read_text())
    edited["tracker"]["filter"] = str(filter_cfg)
    scene.write_text(yaml.safe_dump(edited, sort_keys=False))
    out = tmp_path / name
    out.mkdir()
    m, p = lapnav_run_ok(scene, out, "--lockstep", "--duration", 10, *args)
    return m, p, out


def test_a_noisy_field_is_learned_reported_and_warned_of(tmp_path):
    m, p, out = run(tmp_path, "learned", NOISY, True, "--snapshot-every", 250)
    for tool in ("0A", "0B"):  # the camera sensor and the instrument
        n = m["tool_noise"][tool]
        assert n["learned_position_sigma_mm"] == pytest.approx(NOISY["position_sigma_mm"], rel=0.15), n
        assert n["learned_rotation_sigma_deg"] == pytest.approx(NOISY["rotation_sigma_deg"], rel=0.15), n
        assert n["position_ratio"] == pytest.approx(n["learned_position_sigma_mm"] / CONFIGURED_MM, rel=1e-9)
        assert n["rotation_ratio"] == pytest.approx(n["learned_rotation_sigma_deg"] / CONFIGURED_DEG, rel=1e-9)
    assert "camera sensor 0A: noise 0." in p.stdout and "instrument 0B: noise 0." in p.stdout
    # The frame log: the camera sensor's noise on each screen once learned (2 s of samples), and
    # the warning on every screen whose noise is 2 times the configured or more.
    rows = frame_log_rows(out)
    learned = [r for r in rows if r["sensor_noise_mm"] != ""]
    assert len(learned) > 0.6 * len(rows)
    for r in learned:
        ratio = max(number(r, "sensor_noise_mm") / CONFIGURED_MM, number(r, "sensor_noise_deg") / CONFIGURED_DEG)
        if ratio >= 2.0:
            assert r["noise_warning"] == "1", r
    warned = sum(r["noise_warning"] == "1" for r in rows)
    assert warned == m["noise_warning_frames"] and warned > 0.5 * len(rows)
    assert all(r["noise_warning"] == "0" for r in rows if r["sensor_noise_mm"] == "")
    assert "the HUD warned of a noisy field on" in p.stdout
    # The 250th screen: the HUD's warning band, amber, across its top (the overlay shown).
    assert rows[249]["shown"] == "1" and rows[249]["noise_warning"] == "1"
    top = read_png(out / "frame_000250.png")[1]
    amber = (top[:, 0] > 240) & (top[:, 1] > 170) & (top[:, 1] < 210) & (top[:, 2] < 30)
    assert amber.all()
    # Against the same run with learning off: the tracker's part of the overlay error is lower.
    fixed, _, _ = run(tmp_path, "fixed", NOISY, False)
    assert fixed["tool_noise"]["0A"]["learned_position_sigma_mm"] is None
    assert fixed["noise_warning_frames"] == 0
    with_learning = m["overlay_error_parts_px"]["tracker"]["mean"]
    without = fixed["overlay_error_parts_px"]["tracker"]["mean"]
    assert with_learning < 0.85 * without, (with_learning, without)


def test_the_specified_noise_is_learned_and_not_warned_of(tmp_path):
    m, _, out = run(tmp_path, "quiet")
    scene_noise = yaml.safe_load((tmp_path / "quiet.yaml").read_text())["world"]["tracker_noise"]
    n = m["tool_noise"]["0A"]
    assert n["learned_position_sigma_mm"] == pytest.approx(scene_noise["position_sigma_mm"], rel=0.15), n
    assert n["learned_rotation_sigma_deg"] == pytest.approx(scene_noise["rotation_sigma_deg"], rel=0.15), n
    # Quieter than the configured: the configured is the floor.
    assert n["position_ratio"] == 1 and n["rotation_ratio"] == 1
    assert m["noise_warning_frames"] == 0
    noise = np.array([number(r, "sensor_noise_mm") for r in frame_log_rows(out)])
    assert np.nanmax(noise) < CONFIGURED_MM
