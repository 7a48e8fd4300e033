"""Runs the benchmarks and writes the measured tables of docs/performance.md and docs/accuracy.md.

Each benchmark writes CSV reports to build/reports/. This script runs each benchmark's command,
notes when, at which commit and on which machine it ran (build/reports/stamps.json), and then
rewrites every table a page marks as a report's:

    <!-- report: liver_scene_fps -->
    (the table: written by this script, with its stamp)
    <!-- end report -->

A table whose report was not measured keeps its text and its old stamp. Prose around the
tables explains them; numbers live in the tables only.

  /usr/bin/python3 bench/reports.py [--minutes 1] [--only NAME ...]  runs, then writes the pages
  /usr/bin/python3 bench/reports.py --pages-only                     writes the pages from build/reports
"""
import argparse
import csv
import datetime
import json
import os
import platform
import re
import shlex
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BIN = "build/release/bench/"
PAGES = ("docs/performance.md", "docs/accuracy.md")
STAMP_FIELDS = {"date", "commit", "machine", "command"}
MARKER = re.compile(r"<!-- report: ([a-z0-9_]+) -->\n(.*?)<!-- end report -->\n", re.S)


def main_job_overlay(reports):
    """The README's main job's metrics as the overlay error's table: total and its parts."""
    m = json.loads((reports / "main_job.json").read_text())
    rows = [("total", m["overlay_error_px"], m["overlay_error_mm"])]
    rows += [(f"{part} alone", spread, None) for part, spread in m["overlay_error_parts_px"].items()]
    with open(reports / "main_job_overlay.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["error", "samples", "mean_px", "p95_px", "max_px", "mean_mm"])
        for name, px, mm in rows:
            w.writerow([name, px["count"], *(f"{px[k]:.3f}" for k in ("mean", "p95", "max")),
                        f"{mm['mean']:.3f}" if mm else ""])


# name: (the command, the reports it writes, what turns its output into them if not itself)
BENCHES = {
    "emtracker_codecs": ([BIN + "bench_emtracker_codecs", "--benchmark_min_time=0.2"], ["emtracker_codecs"]),
    "tracker_latency": ([BIN + "bench_tracker_latency"], ["tracker_latency"]),
    "pose_filter": ([BIN + "bench_pose_filter", "--benchmark_min_time=0.2"], ["pose_filter_cost"]),
    "filter_lag": ([BIN + "bench_filter_lag"], ["filter_error_vs_lag"]),
    "learned_noise": ([BIN + "bench_learned_noise"], ["learned_noise_levels", "learned_noise_window"]),
    "capture": ([BIN + "bench_capture", "--benchmark_min_time=0.2"], ["capture_cost"]),
    "calibration": ([BIN + "bench_calibration"],
                    ["handeye_error", "camera_calibration_error", "undistortion_grid_error"]),
    "recorder": ([BIN + "bench_recorder", "10"], ["recorder_throughput", "recorder_cost"]),
    "registration": ([BIN + "bench_registration", "--benchmark_min_time=0.2"], ["registration_cost"]),
    "igtl": ([BIN + "bench_igtl"], ["igtl_poses", "igtl_images"]),
    "volume_io": ([BIN + "bench_volume_io", "--benchmark_min_time=1"], ["volume_loading"]),
    "video_layer": ([BIN + "bench_video_layer"], ["undistortion_gpu"]),
    # Under an X server of its own: the VTK baseline draws through GLX (bench/vtk_volume_baseline.hpp).
    "volume_render": (["xvfb-run", "-a", "-s", "-screen 0 1920x1080x24", BIN + "bench_volume_render"],
                      ["volume_render_fps", "volume_render_step", "volume_render_vtk"]),
    "liver_scene": ([BIN + "bench_liver_scene"],
                    ["liver_scene_fps", "liver_volume_crop", "liver_block_size", "liver_block_size_coarse",
                     "liver_ray_spacing", "liver_ray_step", "liver_mesh_budget", "scene_camera_cost"]),
    "main_job": (["build/release/app/lapnav", "run", "--scene", "config/scenes/sim-liver.yaml", "--headless",
                  "--frames", "250", "--metrics", "build/reports/main_job.json"], ["main_job_overlay"],
                 main_job_overlay),
    "appliance": (["/usr/bin/python3", "bench/bench_appliance.py", "--minutes", "{minutes}"],
                  ["appliance", "overlay_error_vs_responsiveness"]),
}


def machine():
    """The machine in a line: CPU, cores, memory, OS, and the GL ES driver (Mesa's llvmpipe here)."""
    cpu = next((line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if line.startswith("model name")),
               platform.machine())
    mem_kb = next(int(line.split()[1]) for line in open("/proc/meminfo") if line.startswith("MemTotal:"))
    os_name = next((line.split("=", 1)[1].strip().strip('"') for line in open("/etc/os-release")
                    if line.startswith("PRETTY_NAME=")), platform.system())
    mesa = subprocess.run(["dpkg-query", "-W", "-f", "${Version}", "libgl1-mesa-dri"], capture_output=True, text=True)
    gl = f"Mesa {mesa.stdout.split('-')[0]}" if mesa.returncode == 0 else "GL driver unknown"
    return f"{cpu}, {os.cpu_count()} cores, {mem_kb / 2**20:.0f} GiB, {os_name}, {gl}"


def commit():
    """The commit measured; "-dirty" where tracked files differ from it, other than what this
    script writes itself."""
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True, text=True)
    changed = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", ".",
                              *(f":!{page}" for page in PAGES)],
                             cwd=REPO, capture_output=True, text=True)
    return (head.stdout.strip() or "unknown") + ("-dirty" if changed.stdout.strip() else "")


def read_stamps(reports):
    """What build/reports/stamps.json says of each report; nothing if it is not there yet."""
    stamps_file = reports / "stamps.json"
    if not stamps_file.exists():
        return {}
    try:
        stamps = json.loads(stamps_file.read_text())
    except ValueError as e:
        raise SystemExit(f"{stamps_file}: not JSON ({e}); delete it and measure again")
    if not isinstance(stamps, dict) or not all(isinstance(v, dict) and set(v) >= STAMP_FIELDS for v in stamps.values()):
        raise SystemExit(f"{stamps_file}: each report needs its {', '.join(sorted(STAMP_FIELDS))}; "
                         "delete it and measure again")
    return stamps


def run_benches(names, minutes, reports):
    stamps_file = reports / "stamps.json"
    stamps = read_stamps(reports)
    where = {"commit": commit(), "machine": machine()}
    for name in names:
        command, written, *convert = BENCHES[name]
        command = [part.format(minutes=minutes) for part in command]
        print("==>", shlex.join(command), flush=True)
        subprocess.run(command, cwd=REPO, check=True)
        if convert:
            convert[0](reports)
        date = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d")
        for report in written:
            stamps[report] = {**where, "date": date, "command": shlex.join(command)}
        stamps_file.write_text(json.dumps(stamps, indent=1) + "\n")
    return stamps


def table(csv_path):
    with open(csv_path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        raise SystemExit(f"{csv_path}: empty report")
    head = [h.replace("_", " ") for h in rows[0]]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in rows[1:]]
    return "\n".join(lines) + "\n"


def write_page(page, reports, stamps):
    """Rewrites the page's marked tables whose reports are stamped; returns the names rewritten."""
    text = page.read_text()
    if text.count("<!-- report:") != text.count("<!-- end report -->"):
        raise SystemExit(f"{page}: a '<!-- report: NAME -->' without its '<!-- end report -->', or the reverse")
    rewritten = []

    def rewrite(m):
        name = m.group(1)
        if name not in {r for bench in BENCHES.values() for r in bench[1]}:
            raise SystemExit(f"{page}: report '{name}' is written by no benchmark in bench/reports.py")
        stamp, csv_path = stamps.get(name), reports / f"{name}.csv"
        if not stamp or not csv_path.exists():
            return m.group(0)
        rewritten.append(name)
        return (f"<!-- report: {name} -->\n_Measured {stamp['date']} at commit `{stamp['commit']}` by "
                f"`{stamp['command']}`, on {stamp['machine']}._\n\n{table(csv_path)}<!-- end report -->\n")

    page.write_text(MARKER.sub(rewrite, text))
    return rewritten


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--minutes", type=float, default=1, help="how long bench_appliance.py samples memory")
    ap.add_argument("--only", nargs="+", choices=sorted(BENCHES), help="run only these benchmarks")
    ap.add_argument("--pages-only", action="store_true", help="run nothing; write the pages from build/reports")
    ap.add_argument("--reports", type=Path, default=REPO / "build" / "reports")
    ap.add_argument("--pages", type=Path, nargs="+", default=[REPO / p for p in PAGES])
    a = ap.parse_args()
    a.reports.mkdir(parents=True, exist_ok=True)
    if a.pages_only:
        stamps = read_stamps(a.reports)
    else:
        stamps = run_benches(a.only or list(BENCHES), a.minutes, a.reports)
    for page in a.pages:
        print(f"{page}: {', '.join(write_page(page, a.reports, stamps)) or 'no table rewritten'}")


if __name__ == "__main__":
    sys.exit(main())
