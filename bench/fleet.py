#!/usr/bin/env python3
"""How many vehicles one process flies in real time (not a test): for each
N, `omni-sitl run --count N --speed 1 --duration S` on PX4's default ports
(in a network namespace of its own, so they clash with nothing), every
vehicle resting with its two links' telemetry going out; prints the loop's
figures from the summary (ticks that overran their 1 ms slot, ended late,
the longest) and the resident memory near the end, per N and per added
vehicle.

    unshare -n bench/fleet.py [--binary target/release/omni-sitl] [--counts 1 10 20 40 80] [--seconds 20]
"""

import argparse
import re
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def rss_kb(pid):
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--binary", default=str(REPO / "target" / "release" / "omni-sitl"))
    ap.add_argument("--counts", type=int, nargs="+", default=[1, 10, 20, 40, 80])
    ap.add_argument("--seconds", type=float, default=20.0, help="simulation (= wall) seconds per run")
    args = ap.parse_args()
    if not Path(args.binary).is_file():
        sys.exit(f"bench: no binary at {args.binary} (cargo build --release)")
    subprocess.run(["ip", "link", "set", "lo", "up"], check=False)
    base = None
    for n in args.counts:
        proc = subprocess.Popen([args.binary, "run", "--count", str(n), "--speed", "1", "--duration",
                                 str(args.seconds)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        time.sleep(args.seconds * 0.8)
        rss = rss_kb(proc.pid)
        try:
            _, err = proc.communicate(timeout=args.seconds * 3 + 30)
        except subprocess.TimeoutExpired:
            proc.kill()
            sys.exit(f"bench: {n} vehicles did not finish")
        line = next((x for x in err.splitlines() if " ticks; " in x), "")
        m = re.search(r"(\d+) ticks; (\d+) overran \(longest ([\d.]+) ms\); (\d+) ended late \(worst ([\d.]+) ms\)",
                      line)
        if proc.returncode != 0 or m is None:
            sys.exit(f"bench: {n} vehicles: exit {proc.returncode}: {err[-500:]}")
        ticks, over, longest, late, worst = m.groups()
        base = base if base is not None else (n, rss)
        per = (rss - base[1]) / (n - base[0]) if n > base[0] else float("nan")
        print(f"{n:4d} vehicles: {ticks} ticks, {over} overran (longest {longest} ms), {late} ended late "
              f"(worst {worst} ms); VmRSS {rss / 1024:.1f} MB ({per:.0f} kB per vehicle over {base[0]})",
              flush=True)


if __name__ == "__main__":
    main()
