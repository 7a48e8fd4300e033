"""Second, independent emulators of the NDI Aurora and the Ascension MiniBird, written from
the protocols' public descriptions (docs/protocols.md), not from the C++ code, so the wire protocol is checked
by two implementations. Each runs on the master side of a pty in a thread and records the
pose it put on the wire for every frame (its ground truth)."""
import math
import os
import random
import select
import struct
import threading
import tty


def crc16_arc(data: bytes) -> int:
    """CRC-16/ARC (docs/protocols.md §1.4): reflected 0xA001, init 0, bit by bit."""
    crc = 0
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = (crc >> 1) ^ 0xA001 if crc & 1 else crc >> 1
    return crc


def quat_mul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def pose_at(seed, tool, t):
    """A smooth pose of its own: centre plus slow sinusoids; rotation about a fixed axis."""
    rng = random.Random(seed * 1000 + tool)
    centre = [rng.uniform(-100, 100), rng.uniform(-100, 100), rng.uniform(-350, -250)]
    amp = [rng.uniform(10, 50) for _ in range(3)]
    freq = [rng.uniform(0.05, 0.35) for _ in range(3)]
    axis = [rng.uniform(-1, 1) for _ in range(3)]
    n = math.sqrt(sum(a * a for a in axis))
    axis = [a / n for a in axis]
    pos = [centre[i] + amp[i] * math.sin(2 * math.pi * freq[i] * t) for i in range(3)]
    angle = 1.2 * math.sin(2 * math.pi * 0.1 * t)
    s = math.sin(angle / 2)
    q = (math.cos(angle / 2), axis[0] * s, axis[1] * s, axis[2] * s)
    if q[0] < 0:
        q = tuple(-c for c in q)
    return pos, q


class PtyEmulator:
    def __init__(self):
        self.master, slave = os.openpty()
        tty.setraw(slave)
        self.slave_path = os.ttyname(slave)
        self._keeper = slave  # keeps the slave open: no hang-up between host sessions
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self.truth = {}  # (tool, frame) -> (position, quaternion)
        self.received = bytearray()  # every byte from the host, and every byte to it, in order
        self.sent_bytes = bytearray()

    def start(self):
        self._thread.start()
        return self

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=2)
        os.close(self.master)
        os.close(self._keeper)

    def send(self, data: bytes):
        os.write(self.master, data)
        self.sent_bytes += data

    def _run(self):
        while not self._stop.is_set():
            ready, _, _ = select.select([self.master], [], [], 0.005)
            if ready:
                try:
                    data = os.read(self.master, 4096)
                except OSError:
                    continue
                self.received += data
                self.on_bytes(data)
            self.on_tick()

    def on_tick(self):
        pass


class PyAurora(PtyEmulator):
    """Aurora subset a host driver needs (docs/protocols.md §1.14): INIT, VER, APIREV, COMM, PHSR, PHF, PINIT,
    PHINF, PENA, TSTART, TSTOP, TX/BX with option 0x0001 (0x0800 accepted)."""

    RATE_HZ = 40.0

    def __init__(self, tools=2, seed=1, corrupt=0.0, garbage=0.0):
        super().__init__()
        self.seed = seed
        # Faults, per tracking reply: flip one bit after the CRC was computed; junk before it.
        self.rng = random.Random(seed)
        self.corrupt, self.garbage = corrupt, garbage
        self.faults_injected = 0
        self.handles = {0x0A + i: {"init": False, "enabled": False} for i in range(tools)}
        self.line = b""
        self.tracking = False
        self.t0 = 0.0
        self.commands = []

    def reply(self, payload: bytes):
        self.send(payload + b"%04X" % crc16_arc(payload) + b"\r")

    def pose(self, handle, frame):
        """What the tool at `handle` reports at `frame`; subclasses move it otherwise."""
        return pose_at(self.seed, handle, frame / self.RATE_HZ)

    def on_bytes(self, data):
        for b in data:
            if b == 0x0D:
                self.handle(self.line)
                self.line = b""
            else:
                self.line += bytes([b])

    def handle(self, line: bytes):
        if b":" in line:
            name, rest = line.split(b":", 1)
            params, crc = rest[:-4], rest[-4:]
            if int(crc, 16) != crc16_arc(name + b":" + params):
                return self.reply(b"ERROR04")
        else:
            name, _, params = line.partition(b" ")
        self.commands.append(name.decode())
        h = lambda: int(params[:2], 16)
        if name == b"INIT" or name == b"PHF" or name == b"COMM":
            return self.reply(b"OKAY")  # the pty carries any rate, so COMM needs no switch here
        if name == b"VER":
            return self.reply(b"Aurora Control Firmware\nFreeze Tag: AURORA Rev 008 (python)\n")
        if name == b"APIREV":
            return self.reply(b"D.001.006")
        if name == b"PHSR":
            opt = params.decode() or "00"
            sel = [k for k, v in sorted(self.handles.items())
                   if opt == "00" or (opt == "02" and not v["init"]) or (opt == "03" and v["init"] and not v["enabled"])
                   or (opt == "04" and v["enabled"])]
            body = b"%02X" % len(sel)
            for k in sel:
                v = self.handles[k]
                body += b"%02X%03X" % (k, 0x01 | (0x10 if v["init"] else 0) | (0x20 if v["enabled"] else 0))
            return self.reply(body)
        if name == b"PINIT":
            self.handles[h()]["init"] = True
            return self.reply(b"OKAY")
        if name == b"PHINF":
            return self.reply(b"0B000000" + b"NDI         " + b"001" + b"PY%06X" % h() + b"31")
        if name == b"PENA":
            self.handles[h()]["enabled"] = True
            return self.reply(b"OKAY")
        if name == b"TSTART":
            self.tracking, self.t0 = True, _now()
            return self.reply(b"OKAY")
        if name == b"TSTOP":
            self.tracking = False
            return self.reply(b"OKAY")
        if name in (b"TX", b"BX"):
            if not self.tracking:
                return self.reply(b"ERROR0C")
            frame = int((_now() - self.t0) * self.RATE_HZ)
            records = []
            for k in sorted(self.handles):
                if self.handles[k]["enabled"]:
                    pos, q = self.pose(k, frame)
                    self.truth[("%02X" % k, frame)] = (pos, q)
                    records.append((k, pos, q, frame))
            return self.send_bx(records) if name == b"BX" else self.send_tx(records)
        self.reply(b"ERROR01")

    def send_faulty(self, data: bytes, body_start: int, body_end: int):
        data = bytearray(data)
        if self.rng.random() < self.corrupt:
            i = self.rng.randrange(body_start, body_end)
            data[i] ^= 1 << self.rng.randrange(7)
            if data[i] == 0x0D:  # keep the reply one reply
                data[i] = 0x58
            self.faults_injected += 1
        if self.rng.random() < self.garbage:
            data[0:0] = bytes(self.rng.randrange(256) for _ in range(self.rng.randrange(3, 30)))
            self.faults_injected += 1
        self.send(bytes(data))

    def send_tx(self, records):
        def signed(v, digits, scale):
            n = int(round(abs(v) / scale))
            return ("-" if v < 0 and n else "+") + str(n).zfill(digits)
        body = "%02X" % len(records)
        for k, pos, q, frame in records:
            body += "%02X" % k + "".join(signed(c, 5, 1e-4) for c in q) + "".join(signed(c, 6, 0.01) for c in pos)
            body += signed(0.1, 5, 1e-4) + "%08X%08X\n" % (0x31, frame)
        payload = (body + "0000").encode()
        self.send_faulty(payload + b"%04X" % crc16_arc(payload) + b"\r", 0, len(payload))

    def send_bx(self, records):
        body = bytes([len(records)])
        for k, pos, q, frame in records:
            body += bytes([k, 0x01]) + struct.pack("<8f", *q, *pos, 0.1) + struct.pack("<II", 0x31, frame)
        body += struct.pack("<H", 0)
        header = struct.pack("<HH", 0xA5C4, len(body))
        self.send_faulty(header + struct.pack("<H", crc16_arc(header)) + body + struct.pack("<H", crc16_arc(body)),
                         6, 6 + len(body))


def zyx_angles(q):
    """Azimuth, elevation, roll with R = Rz(az) Ry(el) Rx(roll), from a unit quaternion."""
    w, x, y, z = q
    r00, r10, r20 = 1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)
    r21, r22 = 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    return math.atan2(r10, r00), math.asin(max(-1.0, min(1.0, -r20))), math.atan2(r21, r22)


class PyMiniBird(PtyEmulator):
    """One MiniBird streaming records (docs/protocols.md §2.2-2.4): words LS byte first, phasing bit on the first
    byte, 36 in full scale. POSITION/QUATERNION (']', 7 words; the quaternion words are the
    rotation of the bird's matrix M = R^T) or POSITION/ANGLES ('Y', 6 words: Zang, Yang, Xang
    as W/32768 x 180 deg). Answers EXAMINE 1 and 3; the format command selects the record."""

    RATE_HZ = 100.0
    FULL_SCALE_MM = 36 * 25.4

    def __init__(self, seed=1, drop=0.0):
        super().__init__()
        self.seed = seed
        self.rng = random.Random(seed)
        self.drop = drop  # per record: one byte lost on the line (a phasing error downstream)
        self.streaming = False
        self.format = "Y"  # the power-up format
        self.pending = b""
        self.sent = []  # every record's (position, quaternion of the pose), in order

    def on_bytes(self, data):
        self.pending += data
        while self.pending:
            c = self.pending[0]
            if c == ord("O"):
                if len(self.pending) < 2:
                    return
                param = self.pending[1]
                self.pending = self.pending[2:]
                self.send({1: b"\x03\x43", 3: b"\x00\x00"}.get(param, b"\x00\x00"))
                continue
            self.pending = self.pending[1:]
            if c in (ord("]"), ord("Y")):
                self.format = chr(c)
            elif c == ord("@"):
                self.streaming, self.t0, self.count = True, _now(), 0
            elif c == ord("B"):
                self.streaming = False

    def on_tick(self):
        if not self.streaming:
            return
        while self.count < int((_now() - self.t0) * self.RATE_HZ):
            pos, q = pose_at(self.seed, 1, self.count / self.RATE_HZ)
            self.sent.append((pos, q))
            words = [p / self.FULL_SCALE_MM for p in pos]
            if self.format == "]":  # the rotation of M = R^T: the conjugate
                words += [q[0], -q[1], -q[2], -q[3]]
            else:
                words += [a / math.pi for a in zyx_angles(q)]
            out = b""
            for i, v in enumerate(words):
                w = max(-32768, min(32764, int(round(v * 32768 / 4)) * 4)) & 0xFFFF
                out += bytes([((w >> 2) & 0x7F) | (0x80 if i == 0 else 0), (w >> 9) & 0x7F])
            if self.rng.random() < self.drop:
                i = self.rng.randrange(len(out))
                out = out[:i] + out[i + 1:]
            self.send(out)
            self.count += 1


def _now():
    import time
    return time.monotonic()
