"""The appliance's goals, measured by running `lapnav run` as the unit runs it, each
against its goal as a ratio (under 1: met), on this machine, headless, llvmpipe:
  latency     a tracker reply's last byte to the frame composed, p99 / (5 ms + one frame period); on
              the liver scene, and with its video the simulated card's test pattern instead of
              the simulated camera's picture (whose rendering shares the unit's two cores);
  jitter      the render period's deviation at 60 Hz (the simulated card's 1280x720 test pattern), p99 / 1 ms,
              without and with SCHED_FIFO; and, as the baseline, the timer floor: the same p99
              for a bare loop that only sleeps to 60 Hz deadlines, run just before on this VM
              (whose own wake-ups vary from minute to minute), and the unit's p99 over it;
  software    the overlay error the unit adds itself with true calibrations and a noiseless
              tracker (filter lag, interpolation, timestamps, projection), mean px / 0.5 px;
              and, since nearly all of it is the pose filter's lag, the error against the
              filter's responsiveness with the scene's tracker noise and without it, with the
              pose history's fixed-lag smoother and without it;
  fps         the liver scene with the CT ray cast (cropped to the liver's labels' box, as the
              scene says), 25 fps / fps, with a ray a pixel and a ray every 2nd and every 4th
              pixel across and down; and with a ray a pixel on the test pattern, where the
              simulated camera's rendering no longer shares the unit's two cores;
  memory      resident memory of the liver scene, sampled every 5 s for --minutes (10), its
              maximum / 1 GB, and its growth after the first minute.
Writes build/reports/appliance.csv, appliance_rss.csv (the samples), appliance_rss.png and
overlay_error_vs_responsiveness.csv (plotted by plot_reports.py).

  /usr/bin/python3 bench/bench_appliance.py [--lapnav build/release/app/lapnav] [--minutes 10]
"""
import argparse
import csv
import json
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "hil"))
from lapnav_hil import scene_with  # noqa: E402  (the tests' scene editor: one for both)
NOISELESS = {"world.tracker_noise": {"position_sigma_mm": 0.0, "rotation_sigma_deg": 0.0}}
TRUE_CALIBRATIONS = {"world.calibration_error": {}}


def run(lapnav, scene, seconds, folder, sample_rss=False):
    metrics = Path(folder) / (scene.stem + ".json")
    p = subprocess.Popen([lapnav, "run", "--scene", scene, "--duration", str(seconds), "--metrics", metrics],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    rss = []
    start = time.monotonic()
    while p.poll() is None:
        if sample_rss:
            try:
                kb = next(int(line.split()[1]) for line in open(f"/proc/{p.pid}/status") if line.startswith("VmRSS:"))
                rss.append((time.monotonic() - start, kb / 1024))
            except (OSError, StopIteration):
                pass
        time.sleep(5 if sample_rss else 0.2)
    out, err = p.communicate()
    if p.returncode != 0:
        raise SystemExit(f"lapnav run {scene} failed: {err}")
    return json.loads(metrics.read_text()), rss


# A bare thread sleeping to 60 Hz deadlines (SCHED_FIFO when asked and permitted): the period
# deviation's p99 in ms, what this machine gives any thread at that moment.
TIMER_FLOOR = r'''
import os, sys, time
if sys.argv[1] == "true":
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(60))
    except PermissionError:
        pass
period, n = 1e9 / 60, int(float(sys.argv[2]) * 60)
start, previous, deviations = time.monotonic_ns(), None, []
for k in range(1, n + 1):
    wait = start + k * period - time.monotonic_ns()
    if wait > 0:
        time.sleep(wait / 1e9)
    now = time.monotonic_ns()
    if previous is not None:
        deviations.append(abs(now - previous - period) / 1e6)
    previous = now
deviations.sort()
print(deviations[-(-99 * len(deviations) // 100) - 1])
'''


def timer_floor_p99_ms(fifo, seconds):
    out = subprocess.run(["/usr/bin/python3", "-c", TIMER_FLOOR, fifo, str(seconds)], capture_output=True, text=True, check=True)
    return float(out.stdout)


def responsiveness_sweep(lapnav, folder, seconds=12):
    """Overlay error (px, mean and p95) against the filter's responsiveness, with the scene's
    tracker noise and without it, calibrations true: lag against noise, the filter's trade;
    with the pose history's fixed-lag smoother (the default, 8 steps) and without it (0)."""
    base = (REPO / "config" / "filter.yaml").read_text()
    rows = []
    for hz in (1.0, 2.0, 3.0, 4.0, 6.0):
        for steps in (0, 8):
            filter_file = Path(folder) / f"filter_{hz:g}hz_{steps}.yaml"
            text = base
            for key, value in (("responsiveness_hz", hz), ("smoothing_steps", steps)):
                text, n = re.subn(rf"^(\s*){key}:.*$", rf"\g<1>{key}: {value}", text, count=1, flags=re.M)
                assert n == 1, key
            filter_file.write_text(text)
            row = [hz, steps]
            for noise in ({}, NOISELESS):
                scene = scene_with(Path(folder), "sweep.yaml",
                                   set={**TRUE_CALIBRATIONS, **noise, "tracker.filter": str(filter_file)})
                m, _ = run(lapnav, scene, seconds, folder)
                row += [m["overlay_error_px"]["mean"], m["overlay_error_px"]["p95"]]
            rows.append(row)
            print(f"responsiveness {hz:4g} Hz, smoothing {steps}: with tracker noise mean {row[2]:.3f} p95 {row[3]:.3f} px; "
                  f"noiseless mean {row[4]:.3f} p95 {row[5]:.3f} px")
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--lapnav", default=str(REPO / "build" / "release" / "app" / "lapnav"))
    ap.add_argument("--minutes", type=float, default=10)
    ap.add_argument("--reports", default=str(REPO / "build" / "reports"))
    a = ap.parse_args()
    reports = Path(a.reports)
    reports.mkdir(parents=True, exist_ok=True)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        liver = scene_with(Path(tmp), "liver.yaml")
        m, rss = run(a.lapnav, liver, a.minutes * 60, tmp, sample_rss=True)
        period_ms = 1000 / m["fps"] if m["fps"] > 0 else float("nan")
        rows.append(("latency_p99_ms", m["latency_ms"]["p99"], 5 + period_ms))
        # The same overlay on the simulated card's test pattern: the simulated camera's
        # rendering (llvmpipe, on the unit's two cores) is then no longer in the unit's way.
        pattern = scene_with(Path(tmp), "liver_on_pattern.yaml", set={"video.device": "sim:pattern"})
        mp, _ = run(a.lapnav, pattern, 30, tmp)
        rows.append(("latency_p99_ms_on_test_pattern", mp["latency_ms"]["p99"], 5 + 1000 / mp["fps"]))
        rows.append(("liver_fps_labels", m["fps"], 25))
        rows.append(("peak_rss_mb", max(r for _, r in rss), 1024))
        after_minute = [r for t, r in rss if t >= 60]
        growth = after_minute[-1] - after_minute[0] if len(after_minute) > 1 else float("nan")
        rows.append(("rss_growth_after_1_min_mb", growth, float("nan")))

        truth = scene_with(Path(tmp), "truth.yaml", set={**TRUE_CALIBRATIONS, **NOISELESS})
        m, _ = run(a.lapnav, truth, 20, tmp)
        rows.append(("software_overlay_error_px", m["overlay_error_px"]["mean"], 0.5))
        rows.append(("software_overlay_error_p95_px", m["overlay_error_px"]["p95"], 0.5))

        sweep = responsiveness_sweep(a.lapnav, tmp)

        for fifo in ("false", "true"):  # SCHED_FIFO applies where permitted (root, or the service's limits)
            jitter = Path(tmp) / f"jitter_fifo_{fifo}.yaml"
            jitter.write_text("name: 60 Hz test pattern\ntracker: {device: \"sim:aurora?tools=1\"}\n"
                              "video: {device: \"sim:pattern\", format: YUYV, size: 1280x720, fps: 60}\nlayers: [video, hud]\n"
                              f"realtime: {{fifo: {fifo}}}\n")
            floor = timer_floor_p99_ms(fifo, 20)
            m, _ = run(a.lapnav, jitter, 20, tmp)
            suffix = "_fifo" if fifo == "true" else ""
            rows.append((f"timer_floor_p99_ms_at_60hz{suffix}", floor, 1.0))
            rows.append((f"jitter_p99_ms_at_60hz{suffix}", m["jitter_ms"]["p99"], 1.0))
            rows.append((f"jitter_p99_over_timer_floor{suffix}", m["jitter_ms"]["p99"] / floor, float("nan")))
            rows.append((f"fps_at_60hz{suffix}", m["fps"], 60))

        with_volume = {"layers": ["video", "volume", "labels", "tools", "hud"]}
        for spacing in (1, 2, 4):  # a ray a pixel, and every 2nd or 4th across and down (bench_liver_scene: their error)
            volume = scene_with(Path(tmp), f"volume_{spacing}.yaml",
                                set={**with_volume, "patient.volume_ray_spacing_px": spacing})
            m, _ = run(a.lapnav, volume, 20, tmp)
            rows.append(("liver_fps_with_volume" + ("" if spacing == 1 else f"_ray_every_{spacing}_px"), m["fps"], 25))
        # A ray a pixel on the test pattern: the unit's own frame rate, with the simulated
        # camera's rendering out of its way, as on the cart, where a capture card paints nothing.
        volume = scene_with(Path(tmp), "volume_on_pattern.yaml", set={**with_volume, "video.device": "sim:pattern"})
        m, _ = run(a.lapnav, volume, 20, tmp)
        rows.append(("liver_fps_with_volume_on_test_pattern", m["fps"], 25))

    with open(reports / "appliance.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["metric", "value", "goal", "ratio_to_goal"])
        for name, value, goal in rows:
            # fps: the goal over the value, so that under 1 is met for every row
            ratio = goal / value if "fps" in name else value / goal
            w.writerow([name, f"{value:.4g}", f"{goal:.4g}", f"{ratio:.3g}"])
            print(f"{name:38s} {value:10.4g}   goal {goal:8.4g}   ratio {ratio:.3g}")
    with open(reports / "overlay_error_vs_responsiveness.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["responsiveness_hz", "smoothing_steps", "noisy_mean_px", "noisy_p95_px", "noiseless_mean_px", "noiseless_p95_px"])
        w.writerows([f"{v:.4g}" for v in row] for row in sweep)
    with open(reports / "appliance_rss.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t_s", "rss_mb"])
        w.writerows((f"{t:.1f}", f"{r:.2f}") for t, r in rss)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot([t / 60 for t, _ in rss], [r for _, r in rss])
    ax.set_xlabel("minutes")
    ax.set_ylabel("resident MB")
    ax.set_title("lapnav run, simulated liver scene")
    fig.tight_layout()
    fig.savefig(reports / "appliance_rss.png")


if __name__ == "__main__":
    main()
