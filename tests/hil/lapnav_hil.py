"""What the tests of every command share: where the lapnav binary and the data sets are, the
one-sentence refusal check, the geometry the calibration and registration tests compute in,
image and calibration files written and read as the tools around lapnav write and read them,
the main job's scene edited as YAML, `lapnav run` started with its frame log read back, and
recordings read by Foxglove's MCAP library."""
import base64
import csv
import json
import math
import os
import re
import struct
import subprocess
import zlib
from pathlib import Path

import numpy as np
import yaml

LAPNAV = os.environ.get("LAPNAV_BIN", "build/release/app/lapnav")
REPO = Path(__file__).resolve().parents[2]
SHARED = REPO.parent / "shared" / "data"
SCENE = REPO / "config" / "scenes" / "sim-liver.yaml"
READER = REPO / "tests" / "js" / "read_mcap.mjs"


HEADER = "t_ns,tool,status,x_mm,y_mm,z_mm,qw,qx,qy,qz,quality,frame"


def expect_one_sentence(p, command, sentence):
    """A refusal: exit status 1 and the one sentence on stderr (its start, when it ends in ...)."""
    assert p.returncode == 1, (sentence, p.stdout)
    if sentence.endswith("..."):
        assert p.stderr.startswith(f"lapnav {command}: {sentence[:-3]}"), p.stderr
    else:
        assert p.stderr == f"lapnav {command}: {sentence}\n", p.stderr


def rotation(ax, ay, az):
    cx, sx, cy, sy, cz, sz = math.cos(ax), math.sin(ax), math.cos(ay), math.sin(ay), math.cos(az), math.sin(az)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rz @ ry @ rx


def quaternion(r):
    """Rotation matrix to (w, x, y, z), w >= 0, by Shepperd's method (stable at any angle)."""
    tr = np.trace(r)
    i = int(np.argmax([tr, r[0, 0], r[1, 1], r[2, 2]]))
    if i == 0:
        w = math.sqrt(1 + tr) / 2
        q = [w, (r[2, 1] - r[1, 2]) / (4 * w), (r[0, 2] - r[2, 0]) / (4 * w), (r[1, 0] - r[0, 1]) / (4 * w)]
    else:
        a, b, c = [(0, 1, 2), (1, 2, 0), (2, 0, 1)][i - 1]
        v = math.sqrt(1 + r[a, a] - r[b, b] - r[c, c]) / 2
        q = [0.0] * 4
        q[0] = (r[c, b] - r[b, c]) / (4 * v)
        q[1 + a] = v
        q[1 + b] = (r[b, a] + r[a, b]) / (4 * v)
        q[1 + c] = (r[c, a] + r[a, c]) / (4 * v)
    return q if q[0] >= 0 else [-x for x in q]


def homogeneous(r, t):
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = r, t
    return m


def angle_deg(a, b):
    c = (np.trace(a[:3, :3].T @ b[:3, :3]) - 1) / 2
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def read_pose_yaml(text, key):
    body = re.search(key + r": \{translation_mm: \[([^\]]*)\], rotation_wxyz: \[([^\]]*)\]\}", text)
    t = np.array([float(v) for v in body.group(1).split(",")])
    w, x, y, z = [float(v) for v in body.group(2).split(",")]
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    return homogeneous(r, t)


def opencv_yaml_matrix(text, key):
    block = text.split(key + ":", 1)[1]
    data = re.search(r"data:\s*\[([^\]]*)\]", block).group(1)
    return [float(v) for v in data.replace("\n", " ").split(",")]


def write_opencv_camera(path, k, w, h):
    path.write_text("%YAML:1.0\n---\n"
                    f"image_width: {w}\nimage_height: {h}\n"
                    "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
                    f"   data: [ {k[0, 0]}, 0., {k[0, 2]}, 0., {k[1, 1]}, {k[1, 2]}, 0., 0., 1. ]\n"
                    "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n"
                    "   data: [ 0., 0., 0., 0., 0. ]\n")


def write_grey_png(path, img):
    h, w = img.shape
    raw = b"".join(b"\x00" + img[y].tobytes() for y in range(h))

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)

    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)) +
                     chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def read_png(path):
    """8-bit RGB, non-interlaced PNG to an (h, w, 3) array: chunks, zlib, the five filters."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, w = 8, b"", 0
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert (depth, colour, interlace) == (8, 2, 0)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(h, 1 + 3 * w)
    out = np.zeros((h, 3 * w), np.int32)
    for y in range(h):
        f, line = raw[y, 0], raw[y, 1:].astype(np.int32)
        up = out[y - 1] if y else np.zeros(3 * w, np.int32)
        if f in (0, 2):
            out[y] = (line + (up if f == 2 else 0)) % 256
        else:
            row = np.zeros(3 * w, np.int32)
            for x in range(3 * w):
                a = row[x - 3] if x >= 3 else 0
                b, c = up[x], (up[x - 3] if x >= 3 else 0)
                if f == 1:
                    pred = a
                elif f == 3:
                    pred = (a + b) // 2
                else:
                    p = a + b - c
                    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                    pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                row[x] = (line[x] + pred) % 256
            out[y] = row
    return out.reshape(h, w, 3).astype(np.uint8)


def scene_with(tmp_path, name="scene.yaml", set=None, drop=()):
    """The main job's scene as YAML with fields set and removed, by dotted path
    ("tracker.device", "world.calibration_error"); its paths made absolute."""
    scene = yaml.safe_load(SCENE.read_text())
    scene["tracker"]["filter"] = str(REPO / "config" / "filter.yaml")
    for path, value in (set or {}).items():
        *parents, key = path.split(".")
        node = scene
        for p in parents:
            node = node.setdefault(p, {})
        node[key] = value
    for path in drop:
        *parents, key = path.split(".")
        node = scene
        for p in parents:
            node = node[p]
        del node[key]
    out = tmp_path / name
    out.write_text(yaml.safe_dump(scene, sort_keys=False))
    return out


def lapnav_run(*args, timeout=300):
    """`lapnav run` with these arguments, as a separate process."""
    return subprocess.run([LAPNAV, "run", *map(str, args)], capture_output=True, text=True, timeout=timeout)


def lapnav_run_ok(scene, out, *args):
    """Runs a scene that must succeed, with its reports in `out`: its metrics and the process."""
    p = lapnav_run("--scene", scene, *args, "--out", out, "--metrics", out / "m.json")
    assert p.returncode == 0, p.stderr
    return json.loads((out / "m.json").read_text()), p


def frame_log_rows(out):
    """The rows of the run's frame log, `out`/frames.csv, read by Python's csv module."""
    with open(out / "frames.csv") as f:
        return list(csv.DictReader(f))


def number(row, key):
    """A frame log's number; NaN where the field is empty."""
    return float(row[key]) if row[key] != "" else math.nan


def foxglove(path, *args):
    """What @mcap/core reads in the file (node_modules from `npm ci --prefix tests/js`)."""
    assert (READER.parent / "node_modules" / "@mcap" / "core").is_dir(), "run: npm ci --prefix tests/js"
    r = subprocess.run(["node", str(READER), str(path), *map(str, args)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def messages(path, topic, tmp_path, data=True):
    """Every message of `topic` as Foxglove's reader returns it: (log, publish, sequence, bytes or None)."""
    out = tmp_path / (topic.strip("/").replace("/", "_") + ".jsonl")
    foxglove(path, "--messages" if data else "--times", topic, out)
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    return [(int(r["log_time"]), int(r["publish_time"]), r["sequence"], r["data"] and base64.b64decode(r["data"]))
            for r in rows]
