#!/usr/bin/python3
"""Plots the benchmark CSVs in build/reports as PNGs beside them (Debian's python3-matplotlib)."""
import csv
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

reports = Path(sys.argv[1] if len(sys.argv) > 1 else "build/reports")


def rows(name):
    with open(reports / name) as f:
        return list(csv.DictReader(f))


def codecs():
    r = rows("emtracker_codecs.csv")
    fig, ax = plt.subplots(figsize=(8, 4))
    names = [x["benchmark"].replace("BM_", "") for x in r]
    ax.barh(names, [float(x["ns_per_reply"]) for x in r], color="tab:blue")
    for i, x in enumerate(r):
        ax.text(float(x["ns_per_reply"]), i, "  %.2fx CRC" % float(x["ratio_to_crc_baseline"]), va="center", fontsize=8)
    ax.set_xlabel("ns per reply (parse incl. CRC check)")
    ax.set_title("Tracker codec parse cost; ratio to CRC-16 over the same bytes")
    fig.tight_layout()
    fig.savefig(reports / "emtracker_codecs.png", dpi=120)


def latency():
    r = rows("tracker_latency.csv")
    fig, ax = plt.subplots(figsize=(8, 4))
    names = [x["case"] for x in r]
    y = range(len(r))
    ax.barh([i + 0.2 for i in y], [float(x["p50_us"]) for x in r], 0.4, label="last byte -> sample, p50")
    ax.barh([i - 0.2 for i in y], [float(x["wire_us_921600"]) for x in r], 0.4, label="wire time at 921600 baud")
    ax.set_yticks(list(y), names)
    ax.set_xscale("log")
    ax.axvline(200, color="red", lw=1, ls="--", label="goal 200 us")
    ax.set_xlabel("microseconds")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(reports / "tracker_latency.png", dpi=120)


def filter_cost():
    r = rows("pose_filter_cost.csv")
    fig, ax = plt.subplots(figsize=(8, 3.5))
    names = [x["benchmark"].replace("BM_", "") for x in r]
    ax.barh(names, [float(x["ns"]) for x in r], color="tab:blue", label="lapnav")
    for i, x in enumerate(r):
        ax.text(float(x["ns"]), i, "  %.1fx faster than OpenCV" % float(x["speedup"]), va="center", fontsize=8)
    ax.axvline(1000, color="red", lw=1, ls="--", label="goal 1 us per update")
    ax.set_xlabel("ns per call (Release, one core)")
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(reports / "pose_filter_cost.png", dpi=120)


def filter_lag():
    r = rows("filter_error_vs_lag.csv")
    streams = sorted({x["stream"] for x in r}, reverse=True)
    fig, axes = plt.subplots(2, len(streams), figsize=(12, 8))
    for col, stream in enumerate(streams):
        for method, style in (("raw", "ko"), ("moving_average", "s-"), ("exponential", "^-"), ("filter_cv", "o-"),
                              ("filter_ca", "d-")):
            pts = [x for x in r if x["stream"] == stream and x["method"] == method]
            lag = [float(x["lag_ms"]) for x in pts]
            for row, key, unit in ((0, "rms_position_mm", "mm"), (1, "jitter_position_mm", "mm")):
                ax = axes[row][col]
                ax.plot(lag, [float(x[key]) for x in pts], style, label=method, ms=4)
                ax.set_ylabel(("RMS position error, moving tool" if row == 0 else "jitter, still tool") + " (%s)" % unit)
        axes[0][col].set_title("%s stream: error against truth vs effective lag" % stream)
        for row in range(2):
            axes[row][col].set_xscale("symlog", linthresh=5)
            axes[row][col].set_yscale("log")
            axes[row][col].axvline(5, color="red", lw=1, ls="--")
            axes[row][col].set_xlabel("effective lag (ms)")
            axes[row][col].legend(fontsize=7)
        raw = [x for x in r if x["stream"] == stream and x["method"] == "raw"][0]
        axes[1][col].axhline(float(raw["jitter_position_mm"]) / 2, color="gray", lw=1, ls=":", label="half the raw jitter")
    fig.tight_layout()
    fig.savefig(reports / "filter_error_vs_lag.png", dpi=120)


def handeye():
    r = rows("handeye_error.csv")
    methods = sorted({x["method"] for x in r})
    fig, axes = plt.subplots(3, 3, figsize=(15, 12))
    for row, (sweep, key, label) in enumerate((("noise", "tracker_noise_deg", "tracker angular noise (deg, 1 sd)"),
                                               ("span", "span_deg", "station tilt span (deg)"),
                                               ("pixels", "tracker_noise_deg",
                                                "tracker angular noise (deg), features at 0.2 px: closures vs images"))):
        for m in methods:
            pts = [x for x in r if x["sweep"] == sweep and x["method"] == m]
            if not pts:
                continue
            xs = [float(x[key]) for x in pts]
            style = (dict(lw=2.5, color="black") if m == "lapnav" else dict(lw=2.5, color="tab:red") if m == "lapnav_images"
                     else dict(lw=1, ls="--" if m.startswith("opencv") else ":"))
            for col, (y, unit) in enumerate((("rotation_error_deg", "deg"), ("translation_error_mm", "mm"),
                                             ("us_per_solve", "us"))):
                axes[row][col].plot(xs, [float(x[y]) for x in pts], marker="o", ms=3, label=m, **style)
                axes[row][col].set_xlabel(label)
                axes[row][col].set_ylabel("mean %s (%s)" % (y.split("_")[0], unit) if col < 2 else "time per solve (us)")
        axes[row][0].legend(fontsize=7)
    fig.suptitle("Hand-eye: error of X against the truth and time (20 sets of 15 stations a point; pixels: 12 sets of 12)")
    fig.tight_layout()
    fig.savefig(reports / "handeye_error.png", dpi=120)


def camera_calibration():
    r = rows("camera_calibration_error.csv")
    models = sorted({x["model"] for x in r})
    fig, axes = plt.subplots(len(models), 3, figsize=(15, 4 * len(models)), squeeze=False)
    for row, model in enumerate(models):
        for noise in sorted({x["noise_px"] for x in r}, key=float):
            pts = [x for x in r if x["noise_px"] == noise and x["model"] == model]
            v = [int(x["views"]) for x in pts]
            for col, (key, label) in enumerate((("fx_error_percent", "fx error (%)"),
                                                ("principal_point_error_px", "principal point error (px)"),
                                                ("ms_per_calibration", "time per calibration (ms)"))):
                axes[row][col].plot(v, [float(x[key]) for x in pts], "o-", label="noise %s px" % noise)
                axes[row][col].set_xlabel("views (%s model)" % model)
                axes[row][col].set_ylabel(label)
        axes[row][0].legend(fontsize=8)
    fig.suptitle("Camera calibration against ground truth: error and time vs views and detection noise (10 sets a point)")
    fig.tight_layout()
    fig.savefig(reports / "camera_calibration_error.png", dpi=120)


def undistortion_grid():
    r = rows("undistortion_grid_error.csv")
    fig, ax = plt.subplots(figsize=(7, 4))
    for cam in sorted({x["camera"] for x in r}):
        pts = [x for x in r if x["camera"] == cam]
        v = [int(x["vertices"]) for x in pts]
        ax.loglog(v, [float(x["max_error_px"]) for x in pts], "o-", label="%s max" % cam)
        ax.loglog(v, [float(x["rms_error_px"]) for x in pts], "s--", label="%s RMS" % cam)
        for x in pts:
            ax.annotate("N=%s" % x["n"], (int(x["vertices"]), float(x["max_error_px"])), fontsize=7)
    ax.set_xlabel("grid vertices per frame ((N+1)^2)")
    ax.set_ylabel("error against the exact map (px)")
    ax.set_title("Distortion correction by a grid of N x N quads")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(reports / "undistortion_grid_error.png", dpi=120)


def undistortion_gpu():
    r = rows("undistortion_gpu.csv")
    fig, ax = plt.subplots(figsize=(7, 4))
    grid = [x for x in r if x["method"] == "grid"]
    ax.loglog([float(x["ms_per_frame"]) for x in grid], [float(x["max_px"]) for x in grid], "o-", label="grid, max")
    ax.loglog([float(x["ms_per_frame"]) for x in grid], [float(x["rms_px"]) for x in grid], "s--", label="grid, RMS")
    for x in grid:
        ax.annotate("N=%s" % x["n"], (float(x["ms_per_frame"]), float(x["max_px"])), fontsize=7)
    for x in r:
        if x["method"] == "map":
            ax.axvline(float(x["ms_per_frame"]), color="grey", ls=":", label="per-pixel map (exact)")
        elif x["method"].startswith("remap/"):  # OpenCV's, on the CPU: the baseline
            ax.loglog([float(x["ms_per_frame"])], [float(x["max_px"])], "D", label="cv::remap %s, max" % x["method"][6:])
    ax.set_xlabel("ms per 768x576 frame (YUYV upload, conversion, undistortion)")
    ax.set_ylabel("sampled point against the exact model (px)")
    ax.set_title("Undistortion on the GPU: error against frame time")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(reports / "undistortion_gpu.png", dpi=120)


def error_against_time(name, x_key, label_key, label_format, title, groups=None):
    """One error-against-frame-time plot: RMS and max image error (0..1) against ms per frame."""
    r = rows(name + ".csv")
    fig, ax = plt.subplots(figsize=(7, 4))
    for group in groups or [None]:
        pts = [x for x in r if group is None or x["method"] == group]
        ms = [float(x["ms_per_frame"]) for x in pts]
        prefix = "" if group is None else group + ", "
        ax.semilogx(ms, [max(float(x["max_error"]), 1e-7) for x in pts], "o-", label=prefix + "max")
        ax.semilogx(ms, [max(float(x["rms_error"]), 1e-7) for x in pts], "s--", label=prefix + "RMS")
        for x in pts:
            ax.annotate(label_format % x[label_key], (float(x["ms_per_frame"]), max(float(x["max_error"]), 1e-7)), fontsize=7)
    ax.set_yscale("log")
    ax.set_xlabel("ms per %s frame (llvmpipe)" % x_key)
    ax.set_ylabel("image difference from the reference (0..1)")
    ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(reports / (name + ".png"), dpi=120)


def volume_step():
    error_against_time("volume_render_step", "768x576", "step_voxels", "%s vx", "Volume rendering: step against frame time",
                       ["ray casting", "2D slicing"])


def liver_blocks():
    error_against_time("liver_block_size", "768x576", "block_mm", "%s mm", "Empty-space skipping: block size (0: none)")
    if (reports / "liver_block_size_coarse.csv").exists():
        error_against_time("liver_block_size_coarse", "768x576", "block_mm", "%s mm",
                           "Empty-space skipping: block size, lapnav run's coarse phantom (0: none)")


def liver_ray_spacing():
    error_against_time("liver_ray_spacing", "768x576", "ray_spacing_px", "%s px", "Volume layer: a ray every N pixels against frame time")


def liver_ray_step():
    error_against_time("liver_ray_step", "768x576", "step_of_mean_spacing", "%s", "Volume layer: the rays' step (mean voxel spacings)")


def liver_budget():
    error_against_time("liver_mesh_budget", "768x576", "triangles", "%s tris", "Label meshes: triangle budget against frame time")


def liver_fps():
    r = rows("liver_scene_fps.csv")
    fig, ax = plt.subplots(figsize=(8, 4))
    names = ["%sx%s %s %s" % (x["width"], x["height"], "corrected" if x["distortion_correction"] == "1" else "plain", x["layers"])
             for x in r]
    ax.barh(names, [float(x["fps"]) for x in r], color="tab:blue")
    ax.axvline(25, color="red", lw=1, ls="--", label="goal 25 fps at 768x576")
    ax.set_xscale("log")
    ax.set_xlabel("frames per second (llvmpipe, two cores)")
    ax.tick_params(axis="y", labelsize=6)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(reports / "liver_scene_fps.png", dpi=120)


def overlay_responsiveness():
    r = rows("overlay_error_vs_responsiveness.csv")
    fig, ax = plt.subplots(figsize=(7, 4))
    for steps, smoothing in (("0", "filtered"), ("8", "smoothed")):
        part = [x for x in r if x["smoothing_steps"] == steps]
        hz = [float(x["responsiveness_hz"]) for x in part]
        for key, label, style in (("noisy", "scene's tracker noise", "o-"), ("noiseless", "noiseless (the filter's lag)", "s--")):
            line, = ax.plot(hz, [float(x[key + "_mean_px"]) for x in part], style, alpha=1 if steps == "8" else 0.45,
                            label=f"{smoothing}, {label}, mean")
            ax.plot(hz, [float(x[key + "_p95_px"]) for x in part], style, color=line.get_color(), alpha=0.3 if steps == "8" else 0.15,
                    label=f"{smoothing}, {label}, p95")
    ax.axhline(0.5, color="red", lw=1, ls=":", label="goal: 0.5 px added by the software")
    ax.set_xlabel("pose filter responsiveness (Hz)")
    ax.set_ylabel("overlay error of the plan's targets (px)")
    ax.set_title("Simulated liver scene, true calibrations: lag against noise")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(reports / "overlay_error_vs_responsiveness.png", dpi=120)


for plot, csv_name in ((codecs, "emtracker_codecs.csv"), (latency, "tracker_latency.csv"),
                       (filter_cost, "pose_filter_cost.csv"), (filter_lag, "filter_error_vs_lag.csv"),
                       (handeye, "handeye_error.csv"), (camera_calibration, "camera_calibration_error.csv"),
                       (undistortion_grid, "undistortion_grid_error.csv"), (undistortion_gpu, "undistortion_gpu.csv"),
                       (volume_step, "volume_render_step.csv"), (liver_blocks, "liver_block_size.csv"),
                       (liver_ray_spacing, "liver_ray_spacing.csv"), (liver_ray_step, "liver_ray_step.csv"),
                       (liver_budget, "liver_mesh_budget.csv"), (liver_fps, "liver_scene_fps.csv"),
                       (overlay_responsiveness, "overlay_error_vs_responsiveness.csv")):
    if (reports / csv_name).exists():
        plot()
        print("wrote", reports / csv_name.replace(".csv", ".png"))
