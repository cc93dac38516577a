#!/usr/bin/env python3
"""Campaign throughput: runs per second of a 20 s flight on 1 and 2
workers (`omni-sitl campaign --workers N`), the same campaign through
gcs-scripts/campaign.py on a local Ray, and the cost per simulated second.
Rounds alternate the three, so a change of the machine's load shows in
every column. Prints one line per measurement and a summary; the
summaries of all of them must be equal byte for byte (checked).
"""

import argparse
import filecmp
import os
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
SIMULATED = 20.0  # s per run of bench/campaign-20s.toml


def timed(cmd, timeout):
    t = time.monotonic()
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if done.returncode != 0:
        sys.exit(f"bench: {' '.join(map(str, cmd))} failed: {done.stderr.strip()}")
    return time.monotonic() - t


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--binary", type=Path, default=Path(os.environ.get("OMNI_SITL", REPO / "target/release/omni-sitl")))
    ap.add_argument("--campaign", type=Path, default=REPO / "bench/campaign-20s.toml")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--no-ray", action="store_true", help="leave the Ray runner out")
    ap.add_argument("--timeout", type=float, default=1800.0, help="longest single measurement, s")
    a = ap.parse_args()
    a.runs = tomllib.loads(a.campaign.read_text())["runs"]
    times = {"1 worker": [], "2 workers": [], "ray (2 CPUs)": []}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(a.rounds):
            for label, workers in (("1 worker", 1), ("2 workers", 2)):
                out = Path(tmp) / f"{workers}-{r}"
                t = timed([a.binary, "campaign", a.campaign, "--workers", str(workers), "--out", out], a.timeout)
                times[label].append(t)
                print(f"round {r}: {label:<13} {t:7.2f} s  {a.runs / t:6.1f} runs/s", flush=True)
            if not a.no_ray:
                out = Path(tmp) / f"ray-{r}"
                cmd = [sys.executable, REPO / "gcs-scripts/campaign.py", a.campaign, "--binary", a.binary,
                       "--workers", "2", "--out", out, "--no-plot"]
                t = timed(cmd, a.timeout)
                times["ray (2 CPUs)"].append(t)
                print(f"round {r}: {'ray (2 CPUs)':<13} {t:7.2f} s  {a.runs / t:6.1f} runs/s", flush=True)
        first = Path(tmp) / "1-0" / "summary.json"
        for d in sorted(Path(tmp).iterdir()):
            if not filecmp.cmp(first, d / "summary.json", shallow=False):
                sys.exit(f"bench: {d.name}'s summary differs from 1-0's")
    print(f"summary ({a.runs} runs of {SIMULATED:.0f} s, every summary equal):")
    one = min(times["1 worker"])
    for label, ts in times.items():
        if ts:
            best = min(ts)
            cost = best / (a.runs * SIMULATED) * 1e6
            print(f"  {label:<13} best {best:7.2f} s  {a.runs / best:6.1f} runs/s  speed-up {one / best:4.2f}x  "
                  f"{cost:7.1f} us wall per simulated s")
    if times["ray (2 CPUs)"]:
        over = min(times["ray (2 CPUs)"]) - min(times["2 workers"])
        print(f"  ray overhead against 2 local workers: {over:+.2f} s")


if __name__ == "__main__":
    main()
