"""`lapnav run` as a separate process on the monotonic clock, driven from outside it: the
latency/jitter rig (the Python Aurora emulator on a real pty, stepping the laparoscope's pose,
and the frame log telling when the first presented frame showed each step), the rig's faults
(garbage, silence, a cable pull), the service manager's watchdog, and a run killed mid-way.
These time the process on the wall clock and run alone on the machine (tests/CMakeLists.txt);
the simulated scene's timing is checked on the lockstep clock in test_run_lockstep_cli.py."""
import json
import math
import os
import subprocess
import threading
import time
from pathlib import Path

import numpy as np

from emulators import PyAurora, _now
from lapnav_hil import LAPNAV, SCENE, frame_log_rows, lapnav_run_ok, number, scene_with, write_opencv_camera

REPORTS = Path(LAPNAV).resolve().parents[1] / "reports"


def test_the_frame_log_is_on_disk_while_the_unit_runs_and_a_killed_run_keeps_it(tmp_path):
    """frames.csv is written as the screens are shown (flushed every 200 ms), not at exit: a
    unit that dies (SIGKILL: no exit handler runs) keeps every row it had written, each whole."""
    out = tmp_path / "out"
    p = subprocess.Popen([LAPNAV, "run", "--scene", SCENE, "--duration", "120", "--out", out],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    seen = 0
    try:
        deadline = time.monotonic() + 90
        while seen < 30 and time.monotonic() < deadline and p.poll() is None:
            time.sleep(0.2)
            if (out / "frames.csv").exists():
                seen = (out / "frames.csv").read_text().count("\n") - 1
    finally:
        p.kill()
        _, err = p.communicate()
    assert seen >= 30, err
    rows = frame_log_rows(out)
    assert len(rows) >= seen
    assert all(None not in r.values() and r["reason"] and float(r["t_s"]) >= 0 for r in rows)
    assert [int(r["t_composed_ns"]) for r in rows] == sorted(int(r["t_composed_ns"]) for r in rows)

class SteppingAurora(PyAurora):
    """One tool that holds still and jumps 20 mm along x and back every `period` seconds. Each
    step's first reply is timed as the rig would time the wire: when its last byte was written."""

    def __init__(self, period=0.5):
        super().__init__(tools=1, seed=1)
        self.period = period
        self.step_written = {}  # step index -> CLOCK_MONOTONIC seconds of its first reply's last byte
        self.step_of_reply = None

    def pose(self, handle, frame):
        step = int(frame / self.RATE_HZ / self.period)
        self.step_of_reply = step
        return [20.0 * (step % 2), 0.0, -300.0], (1.0, 0.0, 0.0, 0.0)

    def handle(self, line):
        self.step_of_reply = None
        super().handle(line)
        if self.step_of_reply is not None and self.step_of_reply not in self.step_written:
            self.step_written[self.step_of_reply] = _now()


def rig_scene(tmp_path, port):
    """Real devices as the unit sees them: the tracker on a pty, the simulated capture card's test
    pattern, calibration files; no world."""
    camera = tmp_path / "camera.yaml"
    write_opencv_camera(camera, np.array([[560.0, 0, 383.5], [0, 560.0, 287.5], [0, 0, 1]]), 768, 576)
    (tmp_path / "hand_eye.yaml").write_text("T_sensor_camera: {translation_mm: [0, 0, 0], rotation_wxyz: [1, 0, 0, 0]}\n")
    (tmp_path / "registration.yaml").write_text("T_field_ct: {translation_mm: [0, 0, 0], rotation_wxyz: [1, 0, 0, 0]}\n")
    # No gate and a fast filter: the rig times the software, not the filter's smoothing.
    (tmp_path / "filter.yaml").write_text("filter:\n  responsiveness_hz: 40\n  gate_probability: 1\n")
    scene = tmp_path / "rig.yaml"
    scene.write_text(f"""name: latency rig
tracker: {{device: "{port}", camera_sensor: "0A", filter: filter.yaml}}
video: {{device: "sim:pattern", format: YUYV, size: 768x576, fps: 25}}
calibration: {{camera: camera.yaml, hand_eye: hand_eye.yaml, registration: registration.yaml}}
layers: [video, hud]
realtime: {{fifo: false}}
""")
    return scene


def write_histogram(values_ms, path, title):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.hist(values_ms, bins=30)
    ax.set_xlabel("ms")
    ax.set_ylabel("count")
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def percentile(values, p):
    v = sorted(values)
    return v[max(0, math.ceil(p * len(v)) - 1)]


def test_latency_rig_pose_steps_from_outside_the_process(tmp_path):
    emu = SteppingAurora(period=0.5)
    emu.start()
    out = tmp_path / "out"
    try:
        m, p = lapnav_run_ok(rig_scene(tmp_path, emu.slave_path), out, "--duration", 8)
    finally:
        emu.stop()
    rows = [r for r in frame_log_rows(out) if r["video"] == "1" and r["sensor_x_mm"] != ""]
    assert rows and all(r["shown"] == "1" for r in rows[5:])  # calibrated, tracked: the overlay is up
    # Each step after the first: the first presented frame whose pose shows it (within 2 mm).
    latencies, checked = [], 0
    for step, written in sorted(emu.step_written.items()):
        if step == 0:
            continue
        x_new = 20.0 * (step % 2)
        later = [r for r in rows if int(r["t_composed_ns"]) / 1e9 > written]
        first = next((r for r in later if abs(number(r, "sensor_x_mm") - x_new) < 2), None)
        if first is None:
            assert written > int(rows[-1]["t_composed_ns"]) / 1e9 - 0.3, f"step {step} never shown"
            continue
        checked += 1
        latencies.append((int(first["t_composed_ns"]) / 1e9 - written) * 1e3)
        # Correctness: no frame composed before the step's bytes were written showed it.
        earlier = [r for r in rows if int(r["t_composed_ns"]) / 1e9 < written and int(r["t_composed_ns"]) / 1e9 > written - 0.4]
        assert all(abs(number(r, "sensor_x_mm") - x_new) > 2 for r in earlier), step
    assert checked >= 10
    REPORTS.mkdir(parents=True, exist_ok=True)
    with open(REPORTS / "latency_rig.csv", "w") as f:
        f.write("step_latency_ms\n" + "".join(f"{x:.3f}\n" for x in latencies))
    write_histogram(latencies, REPORTS / "latency_rig.png", "pose step (last byte on the wire) to the first frame showing it")
    summary = {"p50": percentile(latencies, 0.5), "p95": percentile(latencies, 0.95), "p99": percentile(latencies, 0.99),
               "max": max(latencies), "render_jitter_ms": m["jitter_ms"], "tracker_period_ms": m["stages_ms"]["tracker_sample_period"],
               "tracker_reply_period_ms": m["stages_ms"]["tracker_reply_period"]}
    (REPORTS / "latency_rig.json").write_text(json.dumps(summary, indent=2))
    print("latency rig:", json.dumps(summary))
    # A step can only show in a frame captured after it: at least the rest of a tracker period.
    assert min(latencies) > 0


def test_fault_rig_garbage_and_silence_from_outside(tmp_path):
    """Garbage on the wire is survived without hiding; silence hides the overlay within the limit
    and it returns once replies come again."""

    class SilentAurora(SteppingAurora):
        def __init__(self):
            super().__init__(period=1000)  # still
            self.garbage = 0.05
            self.silent = (None, None)

        def send(self, data):
            a, b = self.silent
            if a is not None and a <= _now() < b:
                return
            super().send(data)

    emu = SilentAurora()
    emu.start()
    out = tmp_path / "out"

    def go_silent():
        time.sleep(3.0)
        emu.silent = (_now(), _now() + 1.0)

    threading.Thread(target=go_silent, daemon=True).start()
    try:
        m, p = lapnav_run_ok(rig_scene(tmp_path, emu.slave_path), out, "--duration", 7)
    finally:
        emu.stop()
    a, b = emu.silent
    assert a is not None
    rows = [r for r in frame_log_rows(out) if r["video"] == "1"]
    assert m["tracker_link"]["resyncs"] + m["tracker_link"]["crc_errors"] + m["tracker_link"]["malformed"] > 0
    # Hidden while silent, by 100 ms (the limit) plus a frame and a tracker period after it began.
    hidden_by = a + 0.1 + 0.04 + 0.025 + 0.05
    during = [r for r in rows if hidden_by < int(r["t_capture_ns"]) / 1e9 < b]
    assert during and all(r["shown"] == "0" for r in during), [(r["reason"]) for r in during]
    assert any(r["shown"] == "1" for r in rows if int(r["t_capture_ns"]) / 1e9 > b + 1.5)
    recovered = next(int(r["t_composed_ns"]) / 1e9 for r in rows if int(r["t_capture_ns"]) / 1e9 > b and r["shown"] == "1")
    print(f"fault rig: overlay back {1e3 * (recovered - b):.0f} ms after the tracker spoke again")
    REPORTS.mkdir(parents=True, exist_ok=True)
    with open(REPORTS / "fault_rig_silence.csv", "w") as f:
        f.write(f"silence_s,recovery_ms\n{b - a:.3f},{1e3 * (recovered - b):.1f}\n")


def test_as_a_systemd_service_it_says_ready_and_feeds_the_watchdog(tmp_path):
    """The service manager's end of config/systemd/lapnav.service (Type=notify, WatchdogSec):
    a datagram socket named by NOTIFY_SOCKET."""
    import socket
    path = str(tmp_path / "notify")
    manager = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    manager.bind(path)
    manager.settimeout(0.2)
    messages, done = [], threading.Event()

    def listen():  # as systemd does, while the service runs
        while not done.is_set():
            try:
                messages.append(manager.recv(64).decode())
            except socket.timeout:
                pass

    listener = threading.Thread(target=listen)
    listener.start()
    env = dict(os.environ, NOTIFY_SOCKET=path, WATCHDOG_USEC="400000")
    try:
        p = subprocess.run([LAPNAV, "run", "--scene", str(scene_with(tmp_path)), "--duration", "3"], capture_output=True, text=True, timeout=120, env=env)
    finally:
        done.set()
        listener.join()
    assert p.returncode == 0, p.stderr
    assert messages[0] == "READY=1" and messages[-1] == "STOPPING=1", messages
    # Pinged at least every 200 ms (half of WATCHDOG_USEC) while the loop ran its ~3 s.
    assert messages.count("WATCHDOG=1") >= 8, messages


class PulledAurora(SteppingAurora):
    """The rig's cable pull: the pty goes away (the unit reads an I/O error) and, `down_s` later,
    a new one appears under the same path, as a USB-serial adapter re-enumerates under its udev
    name, with the device powered up again (it needs its handshake anew)."""

    def __init__(self, link):
        super().__init__(period=1000)  # still
        self.link = link
        self.lock = threading.Lock()
        self.pulled = False
        os.symlink(self.slave_path, link)

    def pull(self):
        with self.lock:
            self.pulled = True
            os.close(self.master)
            os.close(self._keeper)
            os.remove(self.link)

    def replug(self):
        with self.lock:
            master, slave = os.openpty()
            import tty
            tty.setraw(slave)
            self.master, self._keeper, self.slave_path = master, slave, os.ttyname(slave)
            self.tracking, self.line = False, b""
            for h in self.handles.values():
                h["init"] = h["enabled"] = False
            os.symlink(self.slave_path, self.link)
            self.pulled = False

    def send(self, data):
        if not self.pulled:
            super().send(data)

    def _run(self):
        import select
        while not self._stop.is_set():
            with self.lock:
                if self.pulled:
                    ready = []
                else:
                    ready, _, _ = select.select([self.master], [], [], 0.005)
                    data = os.read(self.master, 4096) if ready else b""
                    if data:
                        self.on_bytes(data)
            if self.pulled:
                time.sleep(0.005)

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=2)
        if not self.pulled:
            os.close(self.master)
            os.close(self._keeper)
            os.remove(self.link)


def test_fault_rig_cable_pull_from_outside(tmp_path):
    emu = PulledAurora(str(tmp_path / "tracker"))
    emu.start()
    times = {}

    def pull_and_replug():
        time.sleep(3.0)
        emu.pull()
        times["pulled"] = _now()
        time.sleep(1.0)
        emu.replug()
        times["replugged"] = _now()

    threading.Thread(target=pull_and_replug, daemon=True).start()
    out = tmp_path / "out"
    try:
        m, p = lapnav_run_ok(rig_scene(tmp_path, emu.link), out, "--duration", 8)
    finally:
        emu.stop()
    assert m["tracker_link"]["link_losses"] >= 1 and m["tracker_link"]["reconnects"] >= 1, m["tracker_link"]
    rows = [r for r in frame_log_rows(out) if r["video"] == "1"]
    pulled, replugged = times["pulled"], times["replugged"]
    # Hidden within the limit after the pull (100 ms, a frame and a tracker period), until the replug.
    during = [r for r in rows if pulled + 0.2 < int(r["t_capture_ns"]) / 1e9 < replugged]
    assert during and all(r["shown"] == "0" for r in during), [r["reason"] for r in during]
    back = next((int(r["t_composed_ns"]) / 1e9 for r in rows if int(r["t_capture_ns"]) / 1e9 > replugged and r["shown"] == "1"), None)
    assert back is not None, "the overlay never came back"
    print(f"fault rig: cable pulled for {replugged - pulled:.2f} s, overlay back {1e3 * (back - replugged):.0f} ms after the replug")
    REPORTS.mkdir(parents=True, exist_ok=True)
    with open(REPORTS / "fault_rig_cable_pull.csv", "w") as f:
        f.write(f"down_s,recovery_ms\n{replugged - pulled:.3f},{1e3 * (back - replugged):.1f}\n")
