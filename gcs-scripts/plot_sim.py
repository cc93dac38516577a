#!/usr/bin/env python3
"""Plot an `omni-sitl sim` CSV the way the paper's Figures 2-11 do.

For each stage k (1-based) two figures are written to the output directory:

* ``stage{k}_dynamics.png`` - positions, attitude, body velocities and body
  rates over the stage (the paper's "dynamical behaviour", Fig. 2k);
* ``stage{k}_thrust.png`` - the eight rotor thrusts over the stage (the
  paper's "thrust directions", Fig. 2k+1);

plus ``overview.png`` with the whole run and dashed lines at stage boundaries.

Stages come from the scenario's ``[[stages]]`` (``--scenario``), from fixed
``--stage-length`` slices, or else the whole run is one stage. A row lying
exactly on a boundary belongs to both neighbouring stages. Rotor thrusts are
drawn as a zero-order hold ending at each sample (``steps-pre``): the row at a
boundary carries the thrust of the stage that ends there.
"""

import argparse
import csv
import math
import sys
import tomllib
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROTORS = range(1, 9)
COLUMNS = (["t", "px", "py", "pz", "roll", "pitch", "yaw", "u", "v", "w", "p", "q", "r"]
           + [f"f{i}" for i in ROTORS] + [f"n{i}" for i in ROTORS])
EPS = 1e-7  # s: tolerance when comparing row times with stage boundaries

# (title, columns, y label) of the four dynamics panels
DYNAMICS_PANELS = [
    ("Position (world)", ["px", "py", "pz"], "position [m]"),
    ("Attitude", ["roll", "pitch", "yaw"], "angle [rad]"),
    ("Linear velocity (body)", ["u", "v", "w"], "velocity [m/s]"),
    ("Angular rate (body)", ["p", "q", "r"], "rate [rad/s]"),
]


class PlotError(Exception):
    """A failure to report to the user as a one-line message."""


def load_csv(path):
    """Read the simulation CSV into a dict of column name -> float array."""
    try:
        with open(path, newline="") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            if header is None:
                raise PlotError(f"{path}: empty file (no header)")
            header = [h.strip() for h in header]
            missing = [c for c in COLUMNS if c not in header]
            if missing:
                raise PlotError(f"{path}: missing column(s): {', '.join(missing)}")
            index = [header.index(c) for c in COLUMNS]
            rows = []
            for lineno, row in enumerate(reader, start=2):
                if not row:
                    continue
                try:
                    rows.append([float(row[i]) for i in index])
                except (ValueError, IndexError):
                    raise PlotError(f"{path}, line {lineno}: bad or missing value") from None
    except OSError as exc:
        raise PlotError(f"{path}: {exc.strerror or exc}") from None
    if not rows:
        raise PlotError(f"{path}: no data rows")
    data = np.array(rows)
    if np.any(np.diff(data[:, 0]) < 0):
        raise PlotError(f"{path}: column t is not monotonic")
    return {c: data[:, j] for j, c in enumerate(COLUMNS)}


def scenario_stages(path):
    """Return [(name, start, end)] from a scenario TOML's [[stages]] array."""
    try:
        with open(path, "rb") as fh:
            doc = tomllib.load(fh)
    except OSError as exc:
        raise PlotError(f"{path}: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise PlotError(f"{path}: invalid TOML: {exc}") from None
    raw = doc.get("stages")
    if not isinstance(raw, list) or not raw:
        raise PlotError(f"{path}: no [[stages]] array")
    stages, start = [], 0.0
    for i, st in enumerate(raw):
        dur = st.get("duration") if isinstance(st, dict) else None
        if isinstance(dur, bool) or not isinstance(dur, (int, float)) \
                or not math.isfinite(dur) or dur <= 0:
            raise PlotError(f"{path}: stages[{i}].duration must be a positive number")
        stages.append((str(st.get("name", "")), start, start + dur))
        start += dur
    return stages


def fixed_stages(t_end, length):
    """Split [0, t_end] into consecutive stages of `length` seconds."""
    count = max(1, math.ceil(t_end / length - 1e-9))
    return [("", k * length, min((k + 1) * length, t_end))
            for k in range(count)]


def stage_mask(t, start, end):
    """Rows in [start, end], boundary rows included on both sides."""
    return (t >= start - EPS) & (t <= end + EPS)


def stage_title(what, k, stage):
    """Figure title such as 'Stage 1 "lift", t = 0.00-1.00 s: ...'."""
    name, start, end = stage
    label = f'Stage {k} "{name}"' if name else f"Stage {k}"
    return f"{label}, t = {start:.2f}\u2013{end:.2f} s: {what}"


def plot_dynamics(data, mask, k, stage, out, dpi):
    """Write the 2x2 dynamics figure of one stage."""
    t = data["t"][mask]
    fig, axes = plt.subplots(2, 2, figsize=(12, 7.5), sharex=True, layout="constrained")
    for ax, (title, cols, ylabel) in zip(axes.flat, DYNAMICS_PANELS):
        for c in cols:
            ax.plot(t, data[c][mask], label=c)
        ax.set_title(title)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(stage_title("dynamical behaviour", k, stage))
    fig.savefig(out, dpi=dpi)
    plt.close(fig)


def plot_thrust(data, mask, k, stage, out, dpi):
    """Write the 2x4 grid of rotor thrusts of one stage."""
    t = data["t"][mask]
    fig, axes = plt.subplots(2, 4, figsize=(13, 6), sharex=True, sharey=True,
                             layout="constrained")
    for ax, i in zip(axes.flat, ROTORS):
        ax.plot(t, data[f"f{i}"][mask], color=f"C{i - 1}", drawstyle="steps-pre")
        ax.axhline(0.0, color="0.5", linewidth=0.8)
        ax.set_title(f"rotor {i}")
        ax.grid(True, alpha=0.3)
    for ax in axes[:, 0]:
        ax.set_ylabel("thrust [N]")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(stage_title("rotor thrusts", k, stage))
    fig.savefig(out, dpi=dpi)
    plt.close(fig)


def plot_overview(data, stages, title, out, dpi):
    """Write the whole-run figure with dashed lines at stage boundaries."""
    t = data["t"]
    fig, axes = plt.subplots(3, 1, figsize=(12, 10), sharex=True, layout="constrained")
    panels = DYNAMICS_PANELS[:2] + [("Rotor thrust", [f"f{i}" for i in ROTORS], "thrust [N]")]
    for ax, (ptitle, cols, ylabel) in zip(axes, panels):
        for c in cols:
            if c.startswith("f"):  # dashed 5-8 so rotors with equal thrust stay visible
                rotor = int(c[1:])
                ax.plot(t, data[c], label=f"rotor {rotor}", drawstyle="steps-pre",
                        linestyle="-" if rotor <= 4 else "--")
            else:
                ax.plot(t, data[c], label=c)
        for _, start, _ in stages[1:]:
            ax.axvline(start, color="k", linestyle="--", linewidth=0.8, alpha=0.6)
        ax.set_title(ptitle)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize="small")
    top = axes[0]
    for k, (name, start, end) in enumerate(stages, start=1):
        top.text((start + end) / 2, 1.0, f"{k}: {name}" if name else str(k), transform=top.get_xaxis_transform(),
                 ha="center", va="bottom", fontsize="small")
    top.set_title(panels[0][0], pad=16)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)


def parse_args(argv):
    """Parse the command line."""
    ap = argparse.ArgumentParser(
        description="Plot an omni-sitl sim CSV: per-stage dynamics and thrust "
                    "figures (paper Figs. 2-11 style) and a whole-run overview.")
    ap.add_argument("csv", type=Path, metavar="FILE.csv", help="CSV written by `omni-sitl sim`")
    ap.add_argument("--out", type=Path, required=True, metavar="DIR",
                    help="output directory (created if missing)")
    split = ap.add_mutually_exclusive_group()
    split.add_argument("--scenario", type=Path, metavar="SCENARIO.toml",
                       help="take stage boundaries from the scenario's [[stages]]")
    split.add_argument("--stage-length", type=float, metavar="S",
                       help="split the run into stages of S seconds")
    ap.add_argument("--dpi", type=int, default=150, metavar="N", help="PNG resolution (default 150)")
    args = ap.parse_args(argv)
    if args.stage_length is not None and not (math.isfinite(args.stage_length)
                                              and args.stage_length > 0):
        ap.error("--stage-length must be a positive number")
    if args.dpi <= 0:
        ap.error("--dpi must be positive")
    return args


def main(argv=None):
    """Run the CLI; return the process exit code."""
    args = parse_args(argv)
    try:
        data = load_csv(args.csv)
        t = data["t"]
        if args.scenario is not None:
            stages = scenario_stages(args.scenario)
        elif args.stage_length is not None:
            stages = fixed_stages(t[-1], args.stage_length)
        else:
            stages = [("", t[0], t[-1])]
        try:
            args.out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise PlotError(f"{args.out}: {exc.strerror or exc}") from None
        figures = []
        for k, stage in enumerate(stages, start=1):
            mask = stage_mask(t, stage[1], stage[2])
            if not mask.any():
                print(f"plot_sim: warning: stage {k} ({stage[0]}) has no rows, skipped",
                      file=sys.stderr)
                continue
            for kind, plot in (("dynamics", plot_dynamics), ("thrust", plot_thrust)):
                path = args.out / f"stage{k}_{kind}.png"
                plot(data, mask, k, stage, path, args.dpi)
                print(path)
                figures.append((2 * k if kind == "dynamics" else 2 * k + 1, path.name))
        path = args.out / "overview.png"
        plot_overview(data, stages, f"{args.csv.name}: whole run", path, args.dpi)
        print(path)
    except OSError as exc:
        print(f"plot_sim: error: {exc}", file=sys.stderr)
        return 1
    except PlotError as exc:
        print(f"plot_sim: error: {exc}", file=sys.stderr)
        return 1
    print("paper " + ", ".join(f"Fig. {n} -> {name}" for n, name in figures))
    return 0


if __name__ == "__main__":
    sys.exit(main())
