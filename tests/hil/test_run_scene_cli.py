"""`lapnav run` as a separate process, where nothing checked depends on timing: the volume
layer's pictures and crop against the label meshes and the CT's voxels, a temporal calibration
file's offset, and every refusal of a bad scene, controls section, calibration file or command
line, each naming what was wrong. These run beside other tests; test_run_cli.py has the rest."""
import json

import numpy as np
import pytest
import yaml

from lapnav_hil import SCENE, expect_one_sentence, frame_log_rows, lapnav_run, lapnav_run_ok, number, read_png, scene_with


def test_the_volume_layer_with_a_ray_every_4th_pixel_composes_its_frames(tmp_path):
    # Its rays into an image of their own, spread over the overlay and its depth (GL's blit
    # between the two targets): every frame composed without a GL error.
    scene = scene_with(tmp_path, set={"layers": ["video", "volume", "labels", "tools", "hud"], "patient.volume_ray_spacing_px": 4})
    out = tmp_path / "out"
    p = lapnav_run("--scene", scene, "--headless", "--frames", 10, "--out", out, "--metrics", out / "metrics.json")
    assert p.returncode == 0, p.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["frames"] == 10 and m["gl_errors"] == 0


def test_the_volume_layer_draws_the_contrast_vessels_where_their_label_meshes_lie(tmp_path):
    """The CT ray cast through its vessels' window (140-220 HU) and the portal and hepatic veins'
    label meshes are the same vessels by two paths (the CT's grid into a 3D texture; the label
    map's into meshes in CT millimetres). Each alone over black, in two runs, compared in the two
    frames whose laparoscope stood nearest: their pixels must coincide, and the volume's be its
    transfer function's colour (0.9, 0.3, 0.3) at some opacity."""
    shots = {}
    for name, layers in (("volume", ["volume"]), ("labels", ["labels"])):
        scene = scene_with(tmp_path, f"{name}.yaml", set={"layers": layers, "patient.show": ["portal vein", "hepatic veins"]})
        out = tmp_path / name
        p = lapnav_run("--scene", scene, "--headless", "--frames", 30, "--snapshot-every", 1, "--out", out)
        assert p.returncode == 0, p.stderr
        # Row i of the frame log is frame_{i + 1}.png; where the sensor was for the shown ones.
        shots[name] = [(np.array([number(r, f"sensor_{a}_mm") for a in "xyz"]), out / f"frame_{i + 1:06d}.png")
                       for i, r in enumerate(frame_log_rows(out)) if r["shown"] == "1"]
        assert len(shots[name]) > 10, name
    gap, volume_png, labels_png = min(((np.linalg.norm(v - l), vp, lp) for v, vp in shots["volume"] for l, lp in shots["labels"]),
                                      key=lambda x: x[0])
    assert gap < 0.3, f"the runs' laparoscopes never stood within 0.3 mm of each other (nearest {gap:.2f} mm)"
    volume, labels = read_png(volume_png).astype(float), read_png(labels_png).astype(float)
    drawn_volume, drawn_labels = volume.max(axis=2) > 25, labels.max(axis=2) > 25
    overlap = (drawn_volume & drawn_labels).sum() / (drawn_volume | drawn_labels).sum()
    print(f"vessels: the volume's pixels {drawn_volume.mean():.3f} of the image, the meshes' {drawn_labels.mean():.3f}, "
          f"intersection over union {overlap:.3f} ({gap:.2f} mm apart)")
    assert drawn_labels.mean() > 0.03 and overlap > 0.8
    red = volume[drawn_volume & (volume[..., 0] > 100)]
    assert len(red) > 1000 and np.abs(red[:, 1] / red[:, 0] - 1 / 3).max() < 0.03 and np.abs(red[:, 2] / red[:, 0] - 1 / 3).max() < 0.03


# The label map's first voxel centre on CT voxel (18.5, 0.5, 0.5) (the CT's origin is 10, 20, 30).
LABELS_ORIGIN = (10 + 18.5, 20 + 0.5, 30 + 0.5)


def cropped_file_scene(tmp_path, crop, labels_origin=LABELS_ORIGIN):
    """A CT and a label map from files on different grids: the CT at 1 mm, the labels at 2 mm
    with their i axis reversed, label voxel (i, j, k) spanning CT voxels 18 - 2i .. 19 - 2i,
    2j .. 2j + 1 and 2k .. 2k + 1 (at LABELS_ORIGIN). Label 3 ("box") fills label voxels
    i 2..4, j 1..3, k 0..5; label 7 ("none") is in the table only."""
    from test_volume_cli import write_nrrd
    write_nrrd(tmp_path / "ct.nrrd", np.full((12, 16, 20), -1000, np.int16), [1, 1, 1], np.eye(3), [10, 20, 30])
    labels = np.zeros((6, 8, 10), np.uint8)
    labels[0:6, 1:4, 2:5] = 3
    labels[5, 7, 0] = 1
    write_nrrd(tmp_path / "labels.nrrd", labels, [2, 2, 2], np.diag([-1.0, 1, 1]), labels_origin)
    (tmp_path / "labels.yaml").write_text("labels:\n  - {value: 1, name: other, colour: [9, 9, 9]}\n"
                                          "  - {value: 3, name: box, colour: [250, 230, 0]}\n"
                                          "  - {value: 7, name: none, colour: [0, 0, 0]}\n")
    return scene_with(tmp_path, set={"patient.ct": "ct.nrrd", "patient.labels": "labels.nrrd", "patient.label_table": "labels.yaml",
                                  "patient.show": ["box"], "patient.volume_crop": [crop],
                                  "layers": ["video", "volume", "labels", "hud"]})


def test_the_volume_is_cast_through_the_box_of_the_labels_it_names_in_the_cts_voxels(tmp_path):
    m, p = lapnav_run_ok(cropped_file_scene(tmp_path, "box"), tmp_path / "out", "--frames", 3)
    assert m["volume_crop_voxels"] == {"first": [10, 2, 0], "last": [15, 7, 11], "ct_size": [20, 16, 12]}
    assert "volume layer: cast through CT voxels 10-15, 2-7, 0-11 of 20 x 16 x 12 (11 % of them" in p.stdout, p.stdout
    assert m["frames"] == 3 and m["gl_errors"] == 0


@pytest.mark.parametrize("crop,labels_origin,sentence", [
    ("none", LABELS_ORIGIN, "patient.volume_crop: the labels it names have no voxels in {dir}/labels.nrrd"),
    ("box", (LABELS_ORIGIN[0], LABELS_ORIGIN[1], LABELS_ORIGIN[2] + 12),  # CT voxels 12 to 23 along k: past its last
     "patient.volume_crop: the labels it names lie outside the CT ({dir}/ct.nrrd)"),
])
def test_a_crop_with_nothing_to_cast_through_is_refused(tmp_path, crop, labels_origin, sentence):
    scene = cropped_file_scene(tmp_path, crop, labels_origin)
    p = lapnav_run("--scene", scene, "--frames", 1)
    assert p.returncode == 1 and p.stderr.startswith(f"lapnav run: {scene}:") and p.stderr.count("\n") == 1, p.stderr
    assert sentence.format(dir=tmp_path) in p.stderr, p.stderr


@pytest.mark.parametrize("changes,sentence", [
    ({"unknown_section": 1}, "field 'scene.unknown_section': unknown field"),
    ({"layers": ["video", "sparkles"]}, "field 'layers': 'sparkles' is not a layer"),
    ({"video.size": "768by576"}, "field 'video.size': expected WIDTHxHEIGHT"),
    ({"world.T_field_ct": {"translation_mm": [0, 0, 0], "rotation_wxyz": [1, 1, 0, 0]}},
     "field 'world.T_field_ct.rotation_wxyz': expected a unit quaternion"),
    ({"safety.max_pose_age_ms": 0}, "field 'safety.max_pose_age_ms': expected a time from"),
    ({"patient.volume_ray_spacing_px": 1.5}, "field 'patient.volume_ray_spacing_px': expected a whole number of pixels from 1 to 8"),
    ({"patient.volume_ray_spacing_px": 9}, "field 'patient.volume_ray_spacing_px': expected a whole number of pixels from 1 to 8"),
    ({"tracker.colour": "red"}, "field 'tracker.colour': unknown field"),
    ({"patient.volume_crop": "liver"}, "field 'patient.volume_crop': expected a list of label names"),
    ({"patient.volume_crop": ["liver", "gallbladder"]}, "patient.volume_crop: no label named 'gallbladder' in the label table"),
    ({"patient.show": ["tumour", "gallbladder"]}, "patient.show: no label named 'gallbladder' in the label table"),
    ({"patient.labels": None, "layers": ["video", "volume", "hud"]},
     "field 'patient.volume_crop': needs patient.labels, the label map its names are in"),
])
def test_a_bad_scene_is_refused_naming_the_field(tmp_path, changes, sentence):
    drop = [k for k, v in changes.items() if v is None]
    scene = scene_with(tmp_path, set={k: v for k, v in changes.items() if v is not None}, drop=drop)
    p = lapnav_run("--scene", scene, "--frames", 1)
    assert p.returncode == 1
    assert p.stderr.startswith(f"lapnav run: {scene}:") and sentence in p.stderr and p.stderr.count("\n") == 1, p.stderr


def test_a_simulated_camera_without_a_world_is_refused(tmp_path):
    scene = scene_with(tmp_path, drop=["world"])
    p = lapnav_run("--scene", scene, "--frames", 1)
    assert p.returncode == 1 and "need a world: section" in p.stderr, p.stderr


@pytest.mark.parametrize("device,sentence", [
    ("foot_switch: {device: hid:05f3:00ff, pedals: {\"01\": toggle_overlay}}", "lapnav run: controls.foot_switch: "),
    ("gpio: {device: gpiochip9, buttons: {\"17\": toggle_overlay}}", "lapnav run: controls.gpio: gpio gpiochip9: no such GPIO chip"),
    ("foot_switch: {device: sim, script: \"1:01,0.5:00\", pedals: {\"01\": toggle_overlay}}", "field 'controls.foot_switch.script': input script item '0.5:00': the times go back"),
    ("foot_switch: {device: sim, pedals: {\"01\": dance}}", "field 'controls.foot_switch.pedals.01': 'dance' is not an action"),
    ("foot_switch: {device: hid:zz, pedals: {\"01\": toggle_overlay}}", "controls.foot_switch.device 'hid:zz': expected sim or hid:VVVV:PPPP"),
    ("gpio: {device: sim, leds: {ok: 1, blue: 2}}", "field 'controls.gpio.leds.blue': unknown field"),
])
def test_controls_that_are_not_there_or_wrong_are_refused(tmp_path, device, sentence):
    """The real hidapi and libgpiod, started for real on a machine with neither device."""
    scene = scene_with(tmp_path, set={"controls": yaml.safe_load(device)})
    p = lapnav_run("--scene", scene, "--frames", 5)
    assert p.returncode == 1 and sentence in p.stderr and p.stderr.count("\n") <= 3, p.stderr


@pytest.mark.parametrize("field,device", [
    ("tracker.device", "/dev/ttyUSB7"),
    ("video.device", "/dev/video4"),
    ("controls", {"foot_switch": {"device": "hid:05f3:00ff", "pedals": {"01": "toggle_overlay"}}}),
])
def test_the_lockstep_clock_is_refused_for_a_real_device(tmp_path, field, device):
    """A real device keeps its own time: --lockstep names the first one, before anything opens."""
    scene = scene_with(tmp_path, set={field: device})
    name = field if isinstance(device, str) else "controls.foot_switch.device"
    value = device if isinstance(device, str) else device["foot_switch"]["device"]
    expect_one_sentence(lapnav_run("--scene", scene, "--lockstep", "--frames", 5), "run",
                        f"--lockstep: {scene}: {name} '{value}' is a real device, and a lockstep clock drives "
                        "simulated devices only")


def test_a_temporal_calibration_file_shifts_the_pose_to_the_frame(tmp_path):
    """lapnav calibrate temporal's file: the pose is taken at capture time plus its offset. The
    simulated card's stamps are true, so an 80 ms offset is an error the tracker part shows (the
    scope moving for 80 ms), and the file and tracker.time_offset_ms together are refused."""
    (tmp_path / "temporal.yaml").write_text("video_to_tracker_offset_ms: 80\n")
    results = {}
    for name, drop in {"none": [], "80ms": ["tracker.time_offset_ms"]}.items():
        out = tmp_path / name
        temporal = {"calibration.temporal": "temporal.yaml"} if drop else {}
        p = lapnav_run("--scene", scene_with(tmp_path, f"{name}.yaml", set=temporal, drop=drop), "--frames", 60, "--out", out,
                "--metrics", out / "m.json")
        assert p.returncode == 0, p.stderr
        results[name] = json.loads((out / "m.json").read_text())["overlay_error_parts_px"]["tracker"]["mean"]
    assert results["80ms"] > 2.5 * results["none"], results
    both = scene_with(tmp_path, "both.yaml", set={"calibration.temporal": "temporal.yaml"})
    p = lapnav_run("--scene", both, "--frames", 1)
    assert p.returncode == 1 and "field 'tracker.time_offset_ms': given twice" in p.stderr, p.stderr


def test_bad_command_lines_are_refused_before_anything_runs(tmp_path):
    p = lapnav_run("--scene", SCENE, "--frames", 5, "--snapshot-every", 2)
    assert p.returncode == 1 and p.stderr == "lapnav run: --snapshot-every needs --out DIR\n", p.stderr
    blocked = tmp_path / "a-file"
    blocked.write_text("")
    p = lapnav_run("--scene", SCENE, "--frames", 5, "--out", blocked / "sub")
    assert p.returncode == 1 and p.stderr.startswith(f"lapnav run: --out {blocked / 'sub'}: cannot create the folder"), p.stderr
    p = lapnav_run("--scene", tmp_path / "absent.yaml")
    assert p.returncode != 0 and "absent.yaml" in p.stderr + p.stdout
    p = lapnav_run("--scene", SCENE, "--frames", 0)
    assert p.returncode != 0


@pytest.mark.parametrize("name,text,sentence", [
    ("temporal.yaml", "video_to_tracker_offset_ms: soon\n", "field 'temporal.video_to_tracker_offset_ms': expected -1000 to 1000 ms"),
    ("temporal.yaml", "offset: 3\n", "field 'video_to_tracker_offset_ms': missing"),
    ("hand_eye.yaml", "T_sensor_camera: {translation_mm: [0, 0], rotation_wxyz: [1, 0, 0, 0]}\n",
     "field 'T_sensor_camera.translation_mm': expected 3 finite numbers"),
    ("hand_eye.yaml", "T_field_ct: {translation_mm: [0, 0, 0], rotation_wxyz: [1, 0, 0, 0]}\n", "no T_sensor_camera in the file"),
    ("hand_eye.yaml", "T_sensor_camera: [unclosed\n", "not valid YAML"),
])
def test_bad_calibration_files_are_refused_naming_the_file_and_field(tmp_path, name, text, sentence):
    (tmp_path / name).write_text(text)
    key = "temporal" if name == "temporal.yaml" else "hand_eye"
    changes = {"set": {"calibration.temporal": name}, "drop": ["tracker.time_offset_ms"]} if key == "temporal" \
        else {"set": {"calibration.hand_eye": name}}
    p = lapnav_run("--scene", scene_with(tmp_path, **changes), "--frames", 1)
    assert p.returncode == 1 and str(tmp_path / name) in p.stderr and sentence in p.stderr, p.stderr
