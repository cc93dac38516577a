#!/usr/bin/env python3
"""Plot a campaign's results (the folder `omni-sitl campaign` writes).

Writes into the folder:

* ``figures.png`` - the distribution of each figure over the runs (passed
  and failed runs stacked), with each criterion's limit as a dashed line;
* ``worst.png`` - the trajectories of the worst runs the campaign flew
  again (``worst-run-K.csv``): position and attitude against time;
* ``drawn.png`` - each drawn value against the largest position error,
  failed runs marked, to see which draws break the criteria.

Exits non-zero with a one-line message if the folder holds no campaign.
"""

import argparse
import csv
import json
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

FIGURES = [
    ("position_error", "position error [m]", "position_error"),
    ("attitude_error", "attitude error [rad]", "attitude_error"),
    ("saturation_time", "saturated [s]", "saturation_time"),
    ("max_speed", "largest speed [m/s]", None),
    ("touchdown_speed", "touchdown speed [m/s]", None),
    ("touchdown_tilt", "touchdown tilt [rad]", None),
    ("landing_distance", "landing distance [m]", "land_within"),
]


class PlotError(Exception):
    """A failure to report to the user as a one-line message."""


def load(folder):
    """(summary dict, list of run rows as dicts of str) of a campaign folder."""
    try:
        summary = json.loads((folder / "summary.json").read_text())
        with open(folder / "runs.csv", newline="") as f:
            rows = list(csv.DictReader(f))
    except (OSError, ValueError) as e:
        raise PlotError(f"{folder}: not a campaign's output ({e})") from None
    if not rows:
        raise PlotError(f"{folder}: the campaign has no finished runs")
    return summary, rows


def plot_figures(summary, rows, out):
    """Histograms of every figure, passed and failed stacked."""
    fig, axes = plt.subplots(2, 4, figsize=(16, 7))
    for ax, (key, label, criterion) in zip(axes.flat, FIGURES):
        good = [float(r[key]) for r in rows if r["passed"] == "1"]
        bad = [float(r[key]) for r in rows if r["passed"] != "1"]
        values = [v for v in good + bad if math.isfinite(v) and v < 1e8]
        bins = 30 if values and max(values) > min(values) else 1
        ax.hist([[v for v in good if v < 1e8], [v for v in bad if v < 1e8]], bins=bins,
                stacked=True, color=["tab:green", "tab:red"], label=["passed", "failed"])
        limit = summary.get("criteria", {}).get(criterion or "", {}).get("limit")
        if limit is not None:
            ax.axvline(limit, color="k", linestyle="--", label=f"limit {limit}")
        ax.set_xlabel(label)
        ax.set_ylabel("runs")
        ax.legend(fontsize=7)
    ax = axes.flat[-1]
    ax.axis("off")
    ax.text(0.0, 0.9, f"{summary['campaign']}\n{summary['finished']} of {summary['runs']} runs\n"
            f"{summary['passed']} passed, {summary['failed']} failed\n"
            f"pass rate {summary['pass_rate']:.3f}", va="top", fontsize=11)
    fig.tight_layout()
    fig.savefig(out / "figures.png", dpi=90)
    plt.close(fig)


def plot_drawn(rows, out):
    """Each drawn value against the position error."""
    fixed = {"run", "passed", "broken"} | {k for k, _, _ in FIGURES} | {"crashed", "landed"}
    drawn = [k for k in rows[0] if k not in fixed]
    if not drawn:
        return
    cols = min(4, len(drawn))
    fig, axes = plt.subplots(math.ceil(len(drawn) / cols), cols, figsize=(4 * cols, 3.2 * math.ceil(len(drawn) / cols)),
                             squeeze=False)
    for ax, key in zip(axes.flat, drawn):
        for passed, colour in (("1", "tab:green"), ("0", "tab:red")):
            sel = [r for r in rows if r["passed"] == passed]
            ax.scatter([float(r[key]) for r in sel], [float(r["position_error"]) for r in sel], s=8, c=colour,
                       label="passed" if passed == "1" else "failed")
        ax.set_xlabel(key)
        ax.set_ylabel("position error [m]")
    for ax in list(axes.flat)[len(drawn):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "drawn.png", dpi=90)
    plt.close(fig)


def plot_worst(folder, out):
    """Position and attitude of the worst runs flown again."""
    files = sorted(folder.glob("worst-run-*.csv"), key=lambda p: int(p.stem.rsplit("-", 1)[1]))
    if not files:
        return False
    fig, axes = plt.subplots(len(files), 2, figsize=(13, 3.2 * len(files)), squeeze=False)
    for (left, right), path in zip(axes, files):
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
        t = [float(r["t"]) for r in rows]
        for key in ("px", "py", "pz"):
            left.plot(t, [float(r[key]) for r in rows], label=key)
        for key in ("roll", "pitch", "yaw"):
            right.plot(t, [math.degrees(float(r[key])) for r in rows], label=key)
        left.set_title(f"{path.stem}: position [m]")
        right.set_title(f"{path.stem}: attitude [deg]")
        for ax in (left, right):
            ax.set_xlabel("t [s]")
            ax.legend(fontsize=7)
            ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "worst.png", dpi=80)
    plt.close(fig)
    return True


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("folder", type=Path, help="the campaign's output folder (runs.csv, summary.json)")
    a = ap.parse_args(argv)
    try:
        summary, rows = load(a.folder)
        plot_figures(summary, rows, a.folder)
        plot_drawn(rows, a.folder)
        worst = plot_worst(a.folder, a.folder)
    except PlotError as e:
        print(f"plot_campaign: {e}", file=sys.stderr)
        return 1
    made = ["figures.png", "drawn.png"] + (["worst.png"] if worst else [])
    print(f"plots in {a.folder}: {', '.join(made)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
