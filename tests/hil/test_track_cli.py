"""`lapnav track` (the C++ driver, as a separate process) against the Python emulators over
real ptys: every pose it prints is compared with what the Python side put on the wire."""
import csv
import io
import math
import os
import subprocess

import pytest
import serial

from emulators import PyAurora, PyMiniBird, crc16_arc, quat_mul

from lapnav_hil import LAPNAV


def run_track(args, timeout=20):
    return subprocess.run([LAPNAV, "track", *args], capture_output=True, text=True, timeout=timeout)


def track_with(emu, tmp_path, args, config=None):
    """Runs lapnav track against a started emulator (with a device file if given), stops the
    emulator, and returns the process result and the CSV rows it printed."""
    if config is not None:
        cfg = tmp_path / "device.yaml"
        cfg.write_text(config)
        args = [*args, "--config", str(cfg)]
    try:
        r = run_track(["--port", emu.slave_path, *args])
    finally:
        emu.stop()
    assert r.returncode == 0, r.stderr
    return r, list(csv.DictReader(io.StringIO(r.stdout)))


def angle_between(q1, q2):
    # Rotation angle of q1^-1 q2, via atan2 (acos near 1 loses the small angles we test).
    w, x, y, z = quat_mul((q1[0], -q1[1], -q1[2], -q1[3]), q2)
    return 2 * math.atan2(math.sqrt(x * x + y * y + z * z), abs(w))


def test_python_emulator_speaks_the_documented_golden_vectors():
    # The host side here is pyserial on the pty slave: INIT:E3A5 must get OKAYA896 (docs/protocols.md §3.1).
    assert crc16_arc(b"123456789") == 0xBB3D
    emu = PyAurora().start()
    try:
        with serial.Serial(emu.slave_path, 9600, timeout=1) as port:
            port.write(b"INIT:E3A5\r")
            assert port.read_until(b"\r") == b"OKAYA896\r"
            port.write(b"INIT:0000\r")  # wrong CRC
            assert port.read_until(b"\r") == b"ERROR046802\r"
    finally:
        emu.stop()


@pytest.mark.parametrize("reply", ["bx", "tx"])
def test_track_aurora_poses_match_the_python_truth(tmp_path, reply):
    emu = PyAurora(tools=2, seed=5).start()
    r, rows = track_with(emu, tmp_path, ["--tracker", "aurora", "--frames", "30"],
                         "aurora:\n  baud: 115200\n  reply: %s\n" % reply)
    assert len(rows) >= 60
    pos_tol = 0.0087 if reply == "tx" else 1e-3  # TX: 0.01 mm digits; BX: float32
    rot_tol = 4e-4 if reply == "tx" else 1e-5
    for row in rows:
        assert row["status"] == "ok"
        pos, q = emu.truth[(row["tool"], int(row["frame"]))]
        got = [float(row[k]) for k in ("x_mm", "y_mm", "z_mm")]
        assert math.dist(got, pos) <= pos_tol
        assert angle_between([float(row[k]) for k in ("qw", "qx", "qy", "qz")], q) <= rot_tol
    assert "INIT" in emu.commands and "TSTOP" in emu.commands
    assert "crc_errors=0" in r.stderr


@pytest.mark.parametrize("reply", ["bx", "tx"])
def test_corrupted_replies_are_counted_and_never_printed(tmp_path, reply):
    emu = PyAurora(tools=2, seed=11, corrupt=0.15, garbage=0.1).start()
    r, rows = track_with(emu, tmp_path, ["--tracker", "aurora", "--frames", "40"], "aurora:\n  reply: %s\n" % reply)
    assert emu.faults_injected > 5
    counters = dict(kv.split("=") for kv in r.stderr.strip().splitlines()[-1].split())
    assert int(counters["crc_errors"]) + int(counters["resyncs"]) > 0
    assert len(rows) >= 70
    for row in rows:  # every printed pose is one the emulator really sent, bit for bit in tolerance
        pos, q = emu.truth[(row["tool"], int(row["frame"]))]
        assert math.dist([float(row[k]) for k in ("x_mm", "y_mm", "z_mm")], pos) <= 0.0087


def test_minibird_lost_bytes_cost_records_not_correctness(tmp_path):
    emu = PyMiniBird(seed=4, drop=0.1).start()
    r, rows = track_with(emu, tmp_path, ["--tracker", "minibird", "--frames", "80"])
    assert "resyncs=0" not in r.stderr
    step = 36 * 25.4 * 4 / 32768
    sent = [p for p, _ in emu.sent]
    for row in rows:
        got = [float(row[k]) for k in ("x_mm", "y_mm", "z_mm")]
        # The driver's count falls behind the bird's by the records lost: search forward.
        k = int(row["frame"])
        assert any(math.dist(got, p) <= step for p in sent[k:k + 40]), row


@pytest.mark.parametrize("fmt, rot_tol", [("position_quaternion", 1.5e-3), ("position_angles", 1.5e-3)])
def test_track_minibird_records_match_the_python_truth(tmp_path, fmt, rot_tol):
    emu = PyMiniBird(seed=3).start()
    r, rows = track_with(emu, tmp_path, ["--tracker", "minibird", "--frames", "50"], "minibird:\n  format: %s\n" % fmt)
    assert len(rows) >= 50
    step = 36 * 25.4 * 4 / 32768  # one 14-bit step
    for row in rows:
        pos, q = emu.sent[int(row["frame"])]
        assert math.dist([float(row[k]) for k in ("x_mm", "y_mm", "z_mm")], pos) <= step
        assert angle_between([float(row[k]) for k in ("qw", "qx", "qy", "qz")], q) <= rot_tol
        assert row["quality"] == ""  # the bird reports none
    assert emu.format == ("]" if fmt == "position_quaternion" else "Y")


def test_track_exits_with_one_sentence_when_nothing_answers():
    master, slave = os.openpty()
    try:
        r = run_track(["--tracker", "minibird", "--port", os.ttyname(slave), "--frames", "1"])
    finally:
        os.close(master)
        os.close(slave)
    assert r.returncode != 0
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith("lapnav track: no bird answers on") and "DIP-switch" in last


def test_track_names_file_line_and_field_of_a_bad_config(tmp_path):
    cases = {
        "aurora:\n  baud: 115200\n  reply: bx\n  tracking_timeout_ms: -3\n": ":4: field 'aurora.tracking_timeout_ms': expected 1 to 60000 ms",
        "aurora:\n  baud: fast\n": ":2: field 'aurora.baud': expected a baud rate",
        "aurora:\n  reply: xml\n": ":2: field 'aurora.reply': expected bx or tx",
        "aurora:\n  bauds: 9600\n": ":2: field 'aurora.bauds': unknown field",
        "minibird:\n  baud: 9600\n": ":1: field 'aurora': expected a 'aurora:' mapping",
        "aurora: [unclosed\n": "not valid YAML",
    }
    for text, expected in cases.items():
        cfg = tmp_path / "bad.yaml"
        cfg.write_text(text)
        r = run_track(["--tracker", "aurora", "--port", "/dev/null", "--config", str(cfg)])
        assert r.returncode == 1
        assert r.stderr.strip().startswith("lapnav track: %s" % cfg), r.stderr
        assert expected in r.stderr, (text, r.stderr)


def test_track_port_auto_says_what_it_found():
    r = run_track(["--port", "auto", "--frames", "1"])
    assert r.returncode == 1
    assert r.stderr.strip().splitlines()[-1].startswith("lapnav track: --port auto:")


def test_sim_refuses_bad_fault_specs():
    for protocol, spec, expected in (("aurora", "crc=3", "a rate must be a number in 0..1"),
                                     ("minibird", "crc=0.1", "not crc")):
        r = subprocess.run([LAPNAV, "sim", "tracker", "--protocol", protocol, "--faults", spec],
                           capture_output=True, text=True, timeout=10)
        assert r.returncode == 2 and expected in r.stderr, r.stderr


def start_cpp_sim(tmp_path, *args):
    link = str(tmp_path / "aurora-link")
    sim = subprocess.Popen([LAPNAV, "sim", "tracker", "--protocol", "aurora", "--link", link, *args],
                           stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    assert sim.stdout.readline().startswith("/dev/pts/")  # the slave path comes first
    return sim, link


@pytest.mark.parametrize("down_s, expect_rc", [("0.4", 0), ("30", 1)])
def test_track_survives_a_cable_pull_or_says_the_link_is_down(tmp_path, down_s, expect_rc):
    sim, link = start_cpp_sim(tmp_path, "--faults", "unplug=0.5:" + down_s)
    try:
        r = run_track(["--port", link, "--duration", "2.5"])
    finally:
        sim.terminate()
        sim.wait(timeout=35)
    assert r.returncode == expect_rc, r.stderr
    rows = list(csv.DictReader(io.StringIO(r.stdout)))
    assert len(rows) > 10  # what was tracked before the pull is all there
    if expect_rc == 0:
        assert "reconnects=1" in r.stderr
        # The power-cycled device counts frames from 0 again: poses after the pull are there.
        frames = [int(row["frame"]) for row in rows]
        restart = next(i for i in range(1, len(frames)) if frames[i] < frames[i - 1])
        assert len(rows) - restart > 10
    else:
        assert r.stderr.strip().splitlines()[-1].startswith("lapnav track: the run ended with the link down:")


def test_track_against_an_in_process_simulator():
    r = run_track(["--port", "sim:minibird?tools=3&seed=2", "--frames", "10", "--format", "jsonl"])
    assert r.returncode == 0, r.stderr
    import json
    lines = [json.loads(l) for l in r.stdout.splitlines()]
    assert {l["tool"] for l in lines} == {"bird1", "bird2", "bird3"}  # --birds follows the sim's flock
    assert all(l["status"] == "ok" and l["quality"] is None for l in lines)


def test_track_explains_a_permission_denied_port():
    # As root nothing is denied: run lapnav as nobody against a root-only pty.
    if os.geteuid() != 0 or not os.path.exists("/usr/bin/setpriv"):
        pytest.skip("needs root and setpriv to drop privileges")
    as_nobody = ["/usr/bin/setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"]
    if subprocess.run(as_nobody + [os.path.abspath(LAPNAV), "--help"], capture_output=True).returncode != 0:
        pytest.skip("user nobody cannot execute %s here" % LAPNAV)
    master, slave = os.openpty()
    path = os.ttyname(slave)
    os.chmod(path, 0o600)
    try:
        r = subprocess.run(as_nobody + [os.path.abspath(LAPNAV), "track", "--port", path],
                           capture_output=True, text=True, timeout=10)
    finally:
        os.close(master)
        os.close(slave)
    assert r.returncode == 1
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith("lapnav track: permission denied opening " + path)
    assert "dialout" in last and "99-lapnav-trackers.rules" in last


def test_track_rejects_bad_device_uris():
    for uri, expected in (("sim:polaris", "sim: takes aurora or minibird"),
                          ("serial:/dev/x?baud=7", "baud=7 is not a tracker rate"),
                          ("ftp:host", "unknown scheme 'ftp'"),
                          ("sim:aurora?tools=0", "tools takes 1 to 14"),
                          ("pty:/tmp/x?baud=9600", "unknown parameter 'baud' for pty:"),
                          ("sim:aurora?faults=crc=7", "a rate must be a number in 0..1")):
        r = run_track(["--port", uri])
        assert r.returncode == 1 and expected in r.stderr, (uri, r.stderr)
    r = run_track(["--tracker", "minibird", "--port", "sim:aurora"])
    assert r.returncode == 1 and "cannot be driven with --tracker minibird" in r.stderr


def test_track_rejects_bad_command_lines():
    r = run_track(["--tracker", "polaris", "--port", "/dev/null"])
    assert r.returncode != 0 and "polaris" in r.stderr
    r = run_track(["--port", "/dev/null", "--baud", "12345"])
    assert r.returncode != 0 and "12345" in r.stderr
