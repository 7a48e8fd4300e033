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


for plot, csv_name in ((codecs, "emtracker_codecs.csv"), (latency, "tracker_latency.csv"),
                       (filter_cost, "pose_filter_cost.csv"), (filter_lag, "filter_error_vs_lag.csv")):
    if (reports / csv_name).exists():
        plot()
        print("wrote", reports / csv_name.replace(".csv", ".png"))
