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


for plot, csv_name in ((codecs, "emtracker_codecs.csv"), (latency, "tracker_latency.csv")):
    if (reports / csv_name).exists():
        plot()
        print("wrote", reports / csv_name.replace(".csv", ".png"))
