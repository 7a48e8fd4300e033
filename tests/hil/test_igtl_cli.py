"""OpenIGTLink against the protocol's own example programs (Debian's openigtlink-examples,
built from their sources by tests/CMakeLists.txt). `lapnav run --igtl-port` read by two
ReceiveClients: the poses they print are checked against the run's session recording of its
pose filter, every pose the filter gave after they connected, at its measurement time, and
nothing else; the video's IMAGEs against the scene's mode and lens. `lapnav track --port igtl://` reading TrackerServer, whose poses are known."""
import csv
import io
import json
import re
import signal
import socket
import subprocess
import time
from pathlib import Path

import numpy as np

from lapnav_hil import LAPNAV, expect_one_sentence, lapnav_run, messages, scene_with

RECEIVE_CLIENT = Path(LAPNAV).resolve().parents[1] / "tests" / "igtl_ReceiveClient"
TRACKER_SERVER = Path(LAPNAV).resolve().parents[1] / "tests" / "igtl_TrackerServer"


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_listening(port, proc, timeout=120):
    """Until the unit accepts on `port` (the probe is one more client, gone at once)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            return
        except OSError:
            time.sleep(0.1)
    raise AssertionError(f"nothing listening on {port}")


def receive_client(port, out):
    """ReceiveClient, its stdout (the matrices) and stderr (the rest) in one file, in order."""
    return subprocess.Popen(["stdbuf", "-o0", RECEIVE_CLIENT, "127.0.0.1", str(port)], stdout=out,
                            stderr=subprocess.STDOUT)


def parse_receive_client(text):
    """ReceiveClient's print-out as messages: (time ns, type, what it printed of the body)."""
    out = []
    for block in text.split("Time stamp: ")[1:]:
        sec, nsec = block.split("\n", 1)[0].strip().split(".")
        t = int(sec) * 1_000_000_000 + int(nsec)
        kind = re.search(r"Receiving (\w+) data type", block).group(1)
        body = None
        if kind == "TRANSFORM":
            rows = re.search(r"=============\n(.*?)\n=============", block, re.S).group(1).splitlines()
            body = np.array([[float(v) for v in row.split(",")] for row in rows])
        elif kind == "STATUS":
            body = (int(re.search(r"Code\s+: (\d+)", block).group(1)),
                    re.search(r"Status\s+: (.*)", block).group(1))
        elif kind == "STRING":
            body = re.search(r"String: (.*)", block).group(1)
        elif kind == "IMAGE":
            body = {key: re.search(key + r"\s+: (.*)", block).group(1)
                    for key in ("Device Name", "Scalar Type", "Dimensions", "Spacing")}
        out.append((t, kind, body))
    return out


def matrix(state):
    """A recorded filter state's pose as a 4x4 matrix."""
    w, x, y, z = state["qw"], state["qx"], state["qy"], state["qz"]
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = r, [state["x_mm"], state["y_mm"], state["z_mm"]]
    return m


def same_pose(a, b):
    """Within what the recording (3 decimals of a mm, 6 of a quaternion) and ReceiveClient's
    print-out (6 significant digits) keep."""
    return np.abs(a[:3, 3] - b[:3, 3]).max() < 2e-3 and np.abs(a[:3, :3] - b[:3, :3]).max() < 1e-4


def on_the_units_clock(received, states):
    """The TRANSFORMs ReceiveClient printed, by time on the unit's clock, checked against
    `states` (poses by measurement time): one offset from the unit's clock to the wall clock,
    from the first pose found; each message time a state's time (within the few nanoseconds the
    protocol's 32-bit fraction of a second rounds), one of its transforms that state; and every
    state from the first received to the last one there, none lost, none sent twice."""
    transforms = [(t, m) for t, kind, m in received if kind == "TRANSFORM"]
    assert len(transforms) > 100
    t0, m0 = next((t, m) for t, m in transforms if any(same_pose(m, s) for s in states.values()))
    offset = t0 - next(t for t, s in states.items() if same_pose(m0, s))
    by_time = {}
    for t, m in transforms:
        by_time.setdefault(t - offset, []).append(m)
    recorded = np.array(sorted(states))
    for t, ms in by_time.items():
        nearest = recorded[np.abs(recorded - t).argmin()]
        assert abs(nearest - t) <= 10, (t, nearest)
        assert any(same_pose(m, states[nearest]) for m in ms), t
    times = sorted(by_time)
    expected = recorded[(recorded >= times[0] - 10) & (recorded <= times[-1] + 10)]
    assert len(times) == len(expected), (len(times), len(expected))
    return by_time, recorded


def test_two_reference_clients_read_every_pose_the_filter_gave(tmp_path):
    assert RECEIVE_CLIENT.exists(), f"{RECEIVE_CLIENT}: built by tests/CMakeLists.txt"
    port = free_port()
    scene = scene_with(tmp_path, set={"openigtlink.image_hz": 5})
    unit = subprocess.Popen([LAPNAV, "run", "--scene", scene, "--duration", "6", "--igtl-port", str(port), "--record",
                             tmp_path / "rec"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_listening(port, unit)
    outs = [open(tmp_path / f"client{k}.txt", "w") for k in range(2)]
    clients = [receive_client(port, out) for out in outs]
    stdout, stderr = unit.communicate(timeout=300)
    assert unit.returncode == 0, stderr
    for c in clients:
        c.wait(timeout=30)  # ReceiveClient ends when the server closes
    for out in outs:
        out.close()
    summary = re.search(r"OpenIGTLink on port (\d+): (\d+) clients .* (\d+) messages sent, (\d+) lost", stdout)
    assert summary and int(summary.group(1)) == port, stdout
    assert int(summary.group(2)) == 3  # the probe and the two
    assert int(summary.group(4)) == 0

    def filtered(tool):
        """The poses the filter gave for `tool`, by measurement time."""
        out = {}
        for _, _, _, data in messages(tmp_path / "rec" / "session.mcap", f"/filter/{tool}", tmp_path):
            s = json.loads(data)
            if s["outcome"] in ("accepted", "initialised"):
                out[s["t_ns"]] = matrix(s)
        return out

    states, instrument = filtered("0A"), filtered("0B")  # the scene's camera sensor and instrument
    assert len(states) > 150, len(states)  # 6 s at 40 Hz

    received = [parse_receive_client((tmp_path / f"client{k}.txt").read_text()) for k in range(2)]
    for got in received:
        by_time, recorded = on_the_units_clock(got, states)
        for t, ms in by_time.items():
            nearest = recorded[np.abs(recorded - t).argmin()]
            # LaparoscopeToTracker, CameraToTracker and CTToTracker; InstrumentToTracker when the
            # instrument had a pose in the same frame of the tracker's.
            assert len(ms) == 3 + (nearest in instrument), t
            if nearest in instrument:
                assert any(same_pose(m, instrument[nearest]) for m in ms), t
        # CTToTracker, the registration, the same in each.
        ct = [m for ms in by_time.values() for m in ms]
        constant = [m for m in ct if sum(same_pose(m, o) for o in ct) >= len(by_time)]
        assert constant, "no transform the same at every time"
        # The video at 5 Hz: 8-bit RGB 768x576, its pixels depth/fx apart on the plane 100 mm
        # ahead (the world's fx of 560 px, within the scene's 0.5 % focal error).
        images = [body for _, kind, body in got if kind == "IMAGE"]
        assert len(images) >= 15, len(images)  # 6 s, less the moment before the client connected
        for image in images:
            assert image["Device Name"] == "Video" and image["Scalar Type"] == "3", image
            assert image["Dimensions"] == "(768, 576, 1)", image
            sx, sy, sz = (float(v) for v in image["Spacing"].strip("()").split(","))
            assert abs(sx - 100 / 560) < 0.01 * 100 / 560 and abs(sy - sx) < 1e-6 * sx and sz == 1, image
        statuses = [body for _, kind, body in got if kind == "STATUS"]
        assert (1, "tracking") in statuses
        assert "shown" in [body for _, kind, body in got if kind == "STRING"]
    # Both clients read the same stream (the second connected a moment after the first).
    common = set(t for t, kind, _ in received[0] if kind == "TRANSFORM") & set(
        t for t, kind, _ in received[1] if kind == "TRANSFORM")
    assert len(common) > 100


def test_a_unit_tracks_from_another_units_server(tmp_path):
    """Unit B's tracker is unit A's OpenIGTLink server (igtl://): B's samples are A's filtered
    poses, dated through B's clock model at A's measurement times (both units' clocks are this
    machine's CLOCK_MONOTONIC), no later than the delivery."""
    port = free_port()
    a = subprocess.Popen([LAPNAV, "run", "--scene", scene_with(tmp_path, name="a.yaml"), "--igtl-port", str(port),
                          "--record", tmp_path / "a"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_listening(port, a)
        b_scene = scene_with(tmp_path, name="b.yaml", set={
            "tracker.device": f"igtl://127.0.0.1:{port}?transform=LaparoscopeToTracker,InstrumentToTracker",
            "tracker.camera_sensor": "Laparoscope", "tracker.instrument": "Instrument"})
        b = subprocess.run([LAPNAV, "run", "--scene", b_scene, "--duration", "4", "--record", tmp_path / "b"],
                           capture_output=True, text=True, timeout=300)
    finally:
        a.send_signal(signal.SIGINT)  # the unit's clean stop: its recording closed whole
        _, a_err = a.communicate(timeout=120)
    assert a.returncode == 0, a_err
    assert b.returncode == 0, b.stderr
    states = {}
    for _, _, _, data in messages(tmp_path / "a" / "session.mcap", "/filter/0A", tmp_path):
        st = json.loads(data)
        if st["outcome"] in ("accepted", "initialised"):
            states[st["t_ns"]] = matrix(st)
    samples = [(json.loads(data), publish) for _, publish, _, data in
               messages(tmp_path / "b" / "session.mcap", "/tracker/Laparoscope", tmp_path)]
    good = [(smp, received) for smp, received in samples if smp["status"] == "ok"]
    assert len(good) > 80, len(samples)  # 4 s at 40 Hz, less B's start
    recorded = np.array(sorted(states))
    delays, deliveries = [], []
    for smp, received in good:
        got = matrix({k: smp[k] for k in ("x_mm", "y_mm", "z_mm", "qw", "qx", "qy", "qz")})
        # B's recording keeps 3 decimals of a mm and 6 of a quaternion, as A's does.
        t = next((t for t in recorded if same_pose(got, states[t])), None)
        assert t is not None, smp
        delays.append(smp["t_ns"] - t)
        deliveries.append(received - smp["t_ns"])
    # B dates each pose on the line below every arrival it has seen (the clock model of
    # docs/openigtlink.md): no earlier than A's measurement (to 0.1 ms: the stamps' microseconds
    # and the fitted rate), and no later than the pose's own arrival at B.
    assert min(delays) >= -100_000, min(delays)
    assert min(deliveries) >= 0, min(deliveries)
    print(f"B's time after A's measurement: median {np.median(delays) / 1e6:.2f} ms, "
          f"greatest {max(delays) / 1e6:.2f} ms")


def test_the_loop_with_and_without_clients(tmp_path):
    """The unit's own fps, latency and jitter without clients and with two reading everything,
    measured here one after the other and printed (pytest -s), not asserted as timings."""
    results = {}
    for with_clients in (False, True):
        port = free_port()
        metrics = tmp_path / f"m{with_clients}.json"
        unit = subprocess.Popen([LAPNAV, "run", "--scene", scene_with(tmp_path), "--duration", "8", "--igtl-port",
                                 str(port), "--metrics", metrics], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        wait_listening(port, unit)
        clients = []
        if with_clients:
            clients = [receive_client(port, subprocess.DEVNULL) for _ in range(2)]
        _, stderr = unit.communicate(timeout=300)
        assert unit.returncode == 0, stderr
        for c in clients:
            c.wait(timeout=30)
        results[with_clients] = json.loads(metrics.read_text())
    for with_clients, m in results.items():
        assert m["frames"] > 10 and m["latency_ms"]["count"] > 10  # it drew, with poses (a sanitizer's build draws few)
        print(f"{'two clients' if with_clients else 'no clients '}: {m['fps']:.2f} fps, latency p50 "
              f"{m['latency_ms']['p50']:.1f} ms p99 {m['latency_ms']['p99']:.1f} ms, jitter p99 "
              f"{m['jitter_ms']['p99']:.2f} ms")


def test_track_serves_a_tracker_alone(tmp_path):
    """lapnav track --igtl-port: ReceiveClient reads each sample lapnav track prints, at its
    measurement time."""
    port = free_port()
    track = subprocess.Popen([LAPNAV, "track", "--port", "sim:aurora?tools=2&seed=4", "--duration", "4",
                              "--igtl-port", str(port)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not listening(port):
        assert time.monotonic() < deadline and track.poll() is None, track.communicate()
        time.sleep(0.05)
    with open(tmp_path / "client.txt", "w") as out:
        client = receive_client(port, out)
        stdout, stderr = track.communicate(timeout=120)
        client.wait(timeout=30)
    assert track.returncode == 0, stderr
    rows = list(csv.DictReader(io.StringIO(stdout)))
    samples = {}
    for r in rows:
        if r["tool"] == "0A" and r["status"] == "ok":
            samples[int(r["t_ns"])] = matrix({k: float(r[k]) for k in ("x_mm", "y_mm", "z_mm", "qw", "qx", "qy",
                                                                       "qz")})
    by_time, _ = on_the_units_clock(parse_receive_client((tmp_path / "client.txt").read_text()), samples)
    assert all(len(ms) == 2 for ms in by_time.values())  # 0AToTracker and 0BToTracker, one Aurora frame


def listening(port):
    """Whether a socket listens on `port` (from /proc/net/tcp, without connecting to it)."""
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        local, state = line.split()[1], line.split()[3]
        if state == "0A" and int(local.split(":")[1], 16) == port:
            return True
    return False


def test_track_reads_the_reference_tracker_server_across_its_reconnects(tmp_path):
    """TrackerServer sends 100 poses at the rate asked to the client that connects, then drops
    it and waits for the next: lapnav track reconnects, and reads every pose in order."""
    assert TRACKER_SERVER.exists(), f"{TRACKER_SERVER}: built by tests/CMakeLists.txt"
    port = free_port()
    server = subprocess.Popen([TRACKER_SERVER, str(port), "100"], stdout=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 30
        while not listening(port):
            assert time.monotonic() < deadline and server.poll() is None
            time.sleep(0.05)
        p = subprocess.run([LAPNAV, "track", "--port", f"igtl://127.0.0.1:{port}?transform=Tracker", "--frames",
                            "150", "--format", "csv"], capture_output=True, text=True, timeout=120)
    finally:
        server.kill()
        server.wait()
    assert p.returncode == 0, p.stderr
    rows = list(csv.DictReader(io.StringIO(p.stdout)))
    assert len(rows) >= 150, p.stderr
    # TrackerServer's k-th pose (its float arithmetic): position 50 (cos, sin, cos) of 0.2 k; the
    # quaternion (x, y, z, w) = (0, 2/3 cos 0.1 k, 0.5774, 2/3 sin 0.1 k), normalised.
    phi = theta = np.float32(0)
    for row in rows:
        assert row["tool"] == "Tracker" and row["status"] == "ok", row
        want = np.array([50 * np.cos(phi), 50 * np.sin(phi), 50 * np.cos(phi)], dtype=np.float32)
        got = np.array([float(row[k]) for k in ("x_mm", "y_mm", "z_mm")])
        assert np.abs(got - want).max() < 1e-3, (row, want)
        q = np.array([np.float32(0.6666666666) * np.sin(theta), 0, np.float32(0.6666666666) * np.cos(theta),
                      np.float32(0.577350269189626)])  # w, x, y, z
        q /= np.linalg.norm(q)
        g = np.array([float(row[k]) for k in ("qw", "qx", "qy", "qz")])
        assert abs(abs(g @ q) - 1) < 1e-5, (row, q)
        phi, theta = np.float32(phi + np.float32(0.2)), np.float32(theta + np.float32(0.1))
    times = [int(r["t_ns"]) for r in rows]
    assert times == sorted(times)  # undated messages: dated by their arrival
    assert "link_losses=1 reconnects=1" in p.stderr, p.stderr


def test_refusals(tmp_path):
    everywhere = scene_with(tmp_path, set={"openigtlink.bind": "0.0.0.0"})
    p = lapnav_run("--scene", everywhere, "--frames", "1")
    expect_one_sentence(p, "run", f"{everywhere}:...")
    assert "openigtlink.bind '0.0.0.0' listens on every interface" in p.stderr
    assert "allow_remote: true" in p.stderr
    p = lapnav_run("--scene", scene_with(tmp_path, set={"openigtlink.image_format": "bgr"}), "--frames", "1")
    assert p.returncode == 1 and "field 'openigtlink.image_format': expected rgb or grey" in p.stderr, p.stderr
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        p = lapnav_run("--scene", scene_with(tmp_path), "--frames", "1", "--igtl-port", port)
        assert p.returncode == 1
        assert f"OpenIGTLink server: cannot listen on 127.0.0.1:{port}: Address already in use" in p.stderr
    p = lapnav_run("--scene", scene_with(tmp_path), "--frames", "1", "--igtl-port", "70000")
    assert p.returncode != 0 and "--igtl-port" in p.stderr
