"""Session recordings from `lapnav capture --out`, `lapnav track --record` and `lapnav run
--record`, read back by `lapnav record info` and `check` and, independently, by Foxglove's MCAP
library (@mcap/core, tests/js/read_mcap.mjs): frames with their times and formats, the
tracker's bytes both ways against the Python emulator's own log, the run's streams against its
frame log, a full disk, flipped bits, a cut, the exports, and the refusals (1080p30 without a
lost frame, and the kills: test_record_wall_clock_cli.py)."""
import json
import re
import subprocess
import time

import pytest

from emulators import PyAurora
from lapnav_hil import LAPNAV, SCENE, expect_one_sentence, foxglove, frame_log_rows, lapnav_run_ok, messages, scene_with

def lapnav(*args, timeout=300):
    return subprocess.run([LAPNAV, *map(str, args)], capture_output=True, text=True, timeout=timeout)


def info(folder):
    r = lapnav("record", "info", "--json", folder)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def agree(ours, theirs):
    """Our reader and Foxglove's find the same streams, counts, times and attachments."""
    assert set(theirs["topics"]) == set(ours["streams"])
    for topic, s in ours["streams"].items():
        t = theirs["topics"][topic]
        assert (t["count"], int(t["first_t_ns"]), int(t["last_t_ns"]), t["schema"]) == (
            s["count"], s["first_t_ns"], s["last_t_ns"], s["schema"]), topic
    assert theirs["attachments"] == ours["attachments"]


def test_compressed_recordings_read_the_same(tmp_path):
    raw, packed = tmp_path / "raw", tmp_path / "zstd"
    for folder, compression in ((raw, "none"), (packed, "zstd")):
        r = lapnav("capture", "--device", "sim", "--size", "720x576", "--fps", 25, "--frames", 30, "--out", folder,
                   "--compression", compression)
        assert r.returncode == 0, r.stderr
    a, b = info(raw), info(packed)
    assert a["video_frames"] == b["video_frames"] == 30
    assert b["file_bytes"] < a["file_bytes"] / 4  # the test pattern is mostly flat colour
    agree(b, foxglove(packed / "session.mcap"))


def test_a_full_disk_stops_the_recording_with_one_sentence_and_keeps_what_was_written(tmp_path):
    if subprocess.run(["unshare", "-rm", "true"], capture_output=True).returncode != 0:
        pytest.fail("unshare -rm (a user and mount namespace for the small tmpfs) is refused on this machine")
    disk = tmp_path / "disk"
    disk.mkdir()
    script = (f'mount -t tmpfs -o size=6m tmpfs "{disk}" && "{LAPNAV}" capture --device sim --size 720x576 --fps 50 '
              f'--frames 40 --out "{disk}/rec" > "{tmp_path}/stdout" 2> "{tmp_path}/stderr"; '
              f'echo $? > "{tmp_path}/rc"; cp "{disk}/rec/session.mcap" "{tmp_path}/kept.mcap"')
    subprocess.run(["unshare", "-rm", "sh", "-c", script], check=True, timeout=120)
    stderr = (tmp_path / "stderr").read_text()
    assert (tmp_path / "rc").read_text().strip() == "1"
    assert stderr == (f"lapnav capture: the recording stopped: cannot write {disk}/rec/session.mcap: No space left on "
                      "device; what was written before stays readable\n"), stderr
    # The capture went on to the end: every frame was taken, fewer recorded.
    stdout = (tmp_path / "stdout").read_text()
    assert stdout.startswith("frames=40 dropped=0"), stdout
    ours = info(tmp_path / "kept.mcap")
    assert 2 < ours["video_frames"] < 40
    assert ours["damaged_bytes"] == 0  # cut back to its last whole record
    assert ours["damage"][0]["what"].startswith("the file ends before the data end record")
    agree(ours, foxglove(tmp_path / "kept.mcap"))


def test_a_flipped_bit_and_a_cut_are_found_and_the_rest_is_read(tmp_path):
    out = tmp_path / "rec"
    assert lapnav("capture", "--device", "sim", "--size", "320x240", "--fps", 25, "--frames", 40, "--out", out).returncode == 0
    whole = (out / "session.mcap").read_bytes()
    flipped = bytearray(whole)
    flipped[len(whole) // 2] ^= 0x04
    (tmp_path / "flipped.mcap").write_bytes(flipped)
    ours = info(tmp_path / "flipped.mcap")
    assert ours["damaged_bytes"] > 0 and not ours["whole"]
    assert 36 <= ours["video_frames"] < 40  # one chunk (a frame or two) lost, the rest read
    assert "CRC" in ours["damage"][0]["what"], ours["damage"]
    check = lapnav("record", "check", tmp_path / "flipped.mcap")
    assert check.returncode == 1 and "CRC does not match" in check.stderr
    # Foxglove's reader, checking CRCs, stops at the same chunk.
    assert "crc" in foxglove(tmp_path / "flipped.mcap")["stream_error"].lower()
    (tmp_path / "cut.mcap").write_bytes(whole[: len(whole) * 2 // 3])
    cut = info(tmp_path / "cut.mcap")
    assert 20 < cut["video_frames"] < 30 and cut["damage"][-1]["what"].endswith("(the recording was cut short)")
    agree(cut, foxglove(tmp_path / "cut.mcap"))


def test_refusals_name_what_was_wrong(tmp_path):
    out = tmp_path / "rec"
    out.mkdir()
    (out / "session.mcap").write_text("earlier")
    p = lapnav("capture", "--device", "sim", "--frames", 1, "--out", out)
    expect_one_sentence(p, "capture", f"{out}: the recording folder exists already; name a new one")
    assert (out / "session.mcap").read_text() == "earlier"
    expect_one_sentence(lapnav("record", "info", out), "record",
                        f"{out}/session.mcap: not an MCAP file (it does not start with the MCAP magic)")
    expect_one_sentence(lapnav("record", "check", tmp_path / "none"), "record",
                        f"{tmp_path}/none: cannot open: No such file or directory")
    p = lapnav("record", "info")
    assert p.returncode != 0 and "DIR is required" in p.stderr


def test_track_records_the_bytes_both_ways_and_the_samples(tmp_path):
    """The Python Aurora logs every byte it got and sent; the recording must hold exactly those,
    and the samples `lapnav track` printed."""
    emu = PyAurora(tools=2, seed=3).start()
    config = tmp_path / "aurora.yaml"
    config.write_text("aurora:\n  baud: 115200\n  reply: bx\n")
    out = tmp_path / "rec"
    try:
        r = lapnav("track", "--tracker", "aurora", "--port", emu.slave_path, "--config", config, "--frames", 30,
                   "--format", "jsonl", "--record", out)
    finally:
        emu.stop()
    assert r.returncode == 0, r.stderr
    printed = [json.loads(line) for line in r.stdout.splitlines()]
    assert len(printed) == 60 and r.stderr.rstrip().endswith("record_dropped=0")
    ours = info(out)
    assert ours["whole"] and ours["tracker_samples"] == 60 and ours["attachments"] == ["track.json", "aurora.yaml"]
    path = out / "session.mcap"
    agree(ours, foxglove(path))
    tx = messages(path, "/serial/tx", tmp_path)
    rx = messages(path, "/serial/rx", tmp_path)
    assert b"".join(m[3] for m in tx) == bytes(emu.received)
    assert b"".join(m[3] for m in rx) == bytes(emu.sent_bytes)
    assert [m[2] for m in rx] == list(range(len(rx))) and all(a[0] <= b[0] for a, b in zip(rx, rx[1:]))
    assert tx[0][3] == b"INIT:E3A5\r"
    events = [json.loads(m[3]) for m in messages(path, "/serial/events", tmp_path)]
    assert events[0]["event"] == "open" and {"baud": 115200, "hardware_flow_control": False}.items() <= next(
        e for e in events if e["event"] == "configure").items()
    # Each tool's stream is what `lapnav track --format jsonl` printed for it, dated as it was.
    for tool in ("0A", "0B"):
        samples = messages(path, f"/tracker/{tool}", tmp_path)
        assert [json.loads(m[3]) for m in samples] == [p for p in printed if p["tool"] == tool]
        assert all(m[0] == json.loads(m[3])["t_ns"] and m[1] >= m[0] and m[2] == json.loads(m[3])["frame"]
                   for m in samples)
    assert ours["streams"]["/tf"]["count"] == 60


def read_plus_header(path):
    """A PLUS sequence file's header, read here: its fields, and each frame's Seq_FrameNNNN_ fields."""
    header, frames = {}, {}
    with open(path, "rb") as f:
        while True:
            line = f.readline().decode().rstrip("\n")
            key, _, value = line.partition(" = ")
            if key.startswith("Seq_Frame"):
                index, _, name = key[len("Seq_Frame"):].partition("_")
                frames.setdefault(int(index), {})[name] = value.strip()
            else:
                header[key] = value.strip()
            if key == "ElementDataFile":
                header["_data_offset"] = f.tell()
                return header, [frames[i] for i in sorted(frames)]


def test_run_records_what_the_unit_saw_and_showed(tmp_path):
    """`lapnav run --record` on the simulated liver, on the lockstep clock: the recording's frame
    log is the frame log's, each screen's video frame is in it as captured, each tool's samples
    and filter states are there, the scene's files are attached, and the PLUS export gives each
    frame the pose the loop drew it with."""
    out, rec = tmp_path / "out", tmp_path / "rec"
    _, p = lapnav_run_ok(SCENE, out, "--lockstep", "--frames", 40, "--record", rec)
    ours = info(rec)
    assert ours["whole"] and ours["dropped"] == 0
    assert f"recorded {sum(s['count'] for s in ours['streams'].values())} messages into {rec}/session.mcap (0 dropped)" \
        in p.stdout
    assert ours["attachments"] == ["sim-liver.yaml", "filter.yaml", "session.json"]
    path = rec / "session.mcap"
    agree(ours, foxglove(path))
    logged = frame_log_rows(out)
    screens = [json.loads(m[3]) for m in messages(path, "/lapnav/frames", tmp_path)]
    assert len(screens) == len(logged) == 40
    for row, screen in zip(logged, screens):
        assert (int(row["t_capture_ns"]), int(row["sequence"]), row["reason"]) == (
            screen["t_capture_ns"], screen["sequence"], screen["reason"])
        assert (row["shown"] == "1") == screen["shown"]
        if row["sensor_x_mm"]:
            assert float(row["sensor_x_mm"]) == pytest.approx(screen["sensor_x_mm"], abs=2e-3)
    # Every screen with video drew a frame the recording holds, with its capture time.
    frames = {m[2]: m for m in messages(path, "/camera/image", tmp_path, data=False)}
    for screen in screens:
        if screen["video"]:
            assert frames[screen["sequence"]][0] == screen["t_capture_ns"]
    for tool in ("0A", "0B"):
        assert ours["streams"][f"/tracker/{tool}"]["count"] == ours["streams"][f"/filter/{tool}"]["count"] > 20
    events = [json.loads(m[3]) for m in messages(path, "/lapnav/events", tmp_path)]
    # Exported for 3D Slicer: each frame's camera sensor pose is the one the loop drew it with.
    plus = tmp_path / "run.igs.mha"
    e = lapnav("record", "export", rec, "--plus", plus)
    assert e.returncode == 0, e.stderr
    header, fields = read_plus_header(plus)
    assert header["DimSize"] == f"768 576 {ours['video_frames']}" and header["ElementNumberOfChannels"] == "3"
    assert plus.stat().st_size == header["_data_offset"] + 768 * 576 * 3 * ours["video_frames"]
    by_sequence = {int(f["FrameNumber"]): f for f in fields}
    checked = 0
    for screen in screens:
        if not screen["video"]:
            continue
        f = by_sequence[screen["sequence"]]
        assert float(f["Timestamp"]) == pytest.approx(screen["t_capture_ns"] / 1e9, abs=2e-6)
        assert (f["Tool0AToTrackerTransformStatus"] == "OK") == (screen["sensor_x_mm"] is not None)
        if screen["sensor_x_mm"] is not None:
            m = [float(x) for x in f["Tool0AToTrackerTransform"].split()]
            assert m[3] == pytest.approx(screen["sensor_x_mm"], abs=2e-3)
            assert m[7] == pytest.approx(screen["sensor_y_mm"], abs=2e-3)
            assert m[11] == pytest.approx(screen["sensor_z_mm"], abs=2e-3)
            checked += 1
    assert checked > 20
    links = [e for e in events if e["event"] == "tracker_link"]
    assert links == [{"event": "tracker_link", "up": True, "link_losses": 0, "reconnects": 0}]
    overlay = [e for e in events if e["event"] == "overlay"]
    changes = [s for a, s in zip([None] + screens, screens) if a is None or a["reason"] != s["reason"]]
    assert [(e["shown"], e["reason"]) for e in overlay] == [(s["shown"], s["reason"]) for s in changes]


def test_a_scene_that_records_makes_a_new_folder_for_each_run(tmp_path):
    scene = scene_with(tmp_path, set={"record": "sessions"})  # relative: to the scene's folder
    for _ in range(2):
        p = lapnav("run", "--scene", scene, "--lockstep", "--frames", 3)
        assert p.returncode == 0, p.stderr
        time.sleep(1.1)  # the folders are named by the second the run started
    runs = sorted((tmp_path / "sessions").iterdir())
    assert len(runs) == 2 and all(re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d-\d\d-\d\dZ", r.name) for r in runs)
    for r in runs:
        ours = info(r)
        assert ours["whole"] and ours["streams"]["/lapnav/frames"]["count"] == 3
    bad = scene_with(tmp_path, "bad.yaml", set={"record": ["a"]})
    p = lapnav("run", "--scene", bad)
    assert p.returncode == 1
    assert re.fullmatch(rf"lapnav run: {bad}:\d+: field 'scene.record': expected a folder the runs' recordings go into\n",
                        p.stderr), p.stderr


def test_export_csv_gives_back_what_track_and_capture_wrote(tmp_path):
    rec = tmp_path / "track"
    r = lapnav("track", "--port", "sim:aurora?tools=2&seed=4", "--frames", 25, "--record", rec)
    assert r.returncode == 0, r.stderr
    e = lapnav("record", "export", rec, "--csv", tmp_path / "csv")
    assert e.returncode == 0, e.stderr
    assert e.stdout == f"wrote {tmp_path}/csv/tracker.csv (50 samples) and {tmp_path}/csv/frames.csv (0 frames)\n"
    assert (tmp_path / "csv" / "tracker.csv").read_text() == r.stdout  # byte for byte
    cap = tmp_path / "capture"
    assert lapnav("capture", "--device", "sim", "--size", "320x240", "--fps", 25, "--frames", 8, "--out", cap,
                  "--png").returncode == 0
    assert lapnav("record", "export", cap, "--csv", tmp_path / "csv2").returncode == 0
    assert (tmp_path / "csv2" / "frames.csv").read_text() == (cap / "frames.csv").read_text()
    expect_one_sentence(lapnav("record", "export", cap, "--csv", tmp_path / "csv2"), "record",
                        f"{tmp_path}/csv2: the folder exists already; name a new one")


def test_export_refuses_by_name(tmp_path):
    cap, trk = tmp_path / "cap", tmp_path / "trk"
    assert lapnav("capture", "--device", "sim", "--size", "320x240", "--frames", 2, "--out", cap).returncode == 0
    assert lapnav("track", "--port", "sim:aurora?tools=1", "--frames", 3, "--record", trk).returncode == 0
    expect_one_sentence(lapnav("record", "export", cap), "record",
                        "export: name what to write, --csv DIR or --plus FILE.igs.mha")
    expect_one_sentence(lapnav("record", "export", trk, "--plus", tmp_path / "t.igs.mha"), "record",
                        f"{trk}/session.mcap: no video frames: a PLUS sequence needs them")
    expect_one_sentence(lapnav("record", "export", cap, "--plus", tmp_path / "t.txt"), "record",
                        f"{tmp_path}/t.txt: a PLUS sequence file is .igs.mha (MetaImage) or .seq.nrrd (NRRD)")
    assert not (tmp_path / "t.igs.mha").exists() and not (tmp_path / "t.txt").exists()
