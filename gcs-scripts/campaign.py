#!/usr/bin/env python3
"""Fly an `omni-sitl campaign` on Ray: split its runs into chunks, fly each
chunk as a Ray task (`omni-sitl campaign FILE --runs A..B --rows ROWS`),
and merge the rows with the binary's own merge (`--merge`), so the summary
is the same, byte for byte, as `omni-sitl campaign FILE` run locally.

Without --ray a local Ray is started on this machine (one CPU per worker).
With --ray ADDRESS (e.g. `auto` on a cluster's node, or
`ray://HEAD:10001` from outside it) the chunks go to that cluster.

The workers get the binary and the campaign's files through Ray's runtime
environment (`working_dir`): this script stages the binary, the campaign
file, its scenario, the scenario's vehicle file and mission plans into a
temporary folder (their relative layout kept), which Ray uploads to every
node. The workers need nothing else but Ray (and the binary's platform:
Linux x86_64 as built here).

Writes the campaign's folder as the binary does (summary.json, runs.jsonl,
runs.csv, the worst runs' CSVs), plots it (plot_campaign.py) unless
--no-plot, and prints the wall time and the Ray overhead. Exits non-zero if
a chunk fails, the campaign fails its pass rate, or a wait times out.
"""

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

HERE = Path(__file__).resolve().parent
DEFAULT_BINARY = HERE.parent / "target" / "release" / "omni-sitl"


class CampaignError(Exception):
    """A failure to report to the user as a one-line message."""


def read_toml(path):
    try:
        return tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise CampaignError(f"{path}: {e}") from None


def files_of(campaign):
    """The campaign file and every file it needs (its scenario, the
    scenario's vehicle and mission plans), as absolute paths."""
    c = read_toml(campaign)
    if "scenario" not in c:
        raise CampaignError(f"{campaign}: no `scenario`")
    scenario = (campaign.parent / c["scenario"]).resolve()
    s = read_toml(scenario)
    files = [campaign.resolve(), scenario]
    if "vehicle" in s:
        files.append((scenario.parent / s["vehicle"]).resolve())
    for stage in s.get("stages", []):
        if "mission" in stage:
            files.append((scenario.parent / stage["mission"]).resolve())
    return c, files


def stage(binary, campaign, into):
    """Copies the binary and the campaign's files into `into` (their
    layout relative to their common folder kept); returns the campaign's
    path relative to `into`."""
    c, files = files_of(campaign)
    root = Path(os.path.commonpath([f.parent for f in files]))
    for f in files:
        dest = into / f.relative_to(root)
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(f, dest)
    shutil.copy2(binary, into / "omni-sitl")
    return c, campaign.resolve().relative_to(root)


def chunks(runs, count):
    """`count` contiguous ranges covering 0..runs."""
    count = max(1, min(count, runs))
    edges = [runs * k // count for k in range(count + 1)]
    return [(edges[k], edges[k + 1]) for k in range(count) if edges[k] < edges[k + 1]]


def fly_chunk(campaign, first, end):
    """A Ray task: fly runs first..end-1 in the task's working directory;
    returns (first, rows as JSON lines)."""
    rows = f"rows-{first}-{end}.jsonl"
    cmd = ["./omni-sitl", "campaign", str(campaign), "--runs", f"{first}..{end}", "--rows", rows, "--workers", "1"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"runs {first}..{end}: {done.stderr.strip() or done.stdout.strip()}")
    return first, Path(rows).read_text()


def run_on_ray(args, binary, campaign):
    import ray  # noqa: PLC0415 (imported only when needed: it is slow)

    started = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="omni-campaign-") as tmp:
        c, rel = stage(binary, campaign, Path(tmp))
        env = {"working_dir": tmp}
        if args.ray:
            ray.init(address=args.ray, runtime_env=env, log_to_driver=False)
        else:
            ray.init(num_cpus=args.workers, runtime_env=env, include_dashboard=False, log_to_driver=False)
        up = time.monotonic() - started
        try:
            cpus = int(ray.cluster_resources().get("CPU", 1))
            parts = chunks(int(c["runs"]), args.chunks or 4 * cpus)
            task = ray.remote(num_cpus=1)(fly_chunk)
            pending = [task.remote(str(rel), a, b) for a, b in parts]
            results = ray.get(pending, timeout=args.timeout)
        except ray.exceptions.GetTimeoutError:
            raise CampaignError(f"the chunks did not finish within {args.timeout} s") from None
        except ray.exceptions.RayTaskError as e:
            raise CampaignError(f"a chunk failed: {e.cause if hasattr(e, 'cause') else e}") from None
        finally:
            ray.shutdown()
    flown = time.monotonic() - started
    return results, len(parts), cpus, up, flown


def merge(binary, campaign, results, out, timeout):
    """The binary's merge of the chunks' rows into the campaign's folder."""
    with tempfile.TemporaryDirectory(prefix="omni-rows-") as tmp:
        paths = []
        for first, text in sorted(results):
            p = Path(tmp) / f"rows-{first}.jsonl"
            p.write_text(text)
            paths.append(str(p))
        cmd = [str(binary), "campaign", str(campaign), "--merge", *paths, "--out", str(out)]
        try:
            done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            raise CampaignError(f"the merge did not finish within {timeout} s") from None
    sys.stdout.write(done.stdout)
    if done.returncode != 0:
        raise CampaignError(done.stderr.strip())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("campaign", type=Path, help="campaign file (TOML)")
    ap.add_argument("--ray", metavar="ADDRESS", help="a Ray cluster's address (default: start a local Ray)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                    help="CPUs of the local Ray (default: this machine's)")
    ap.add_argument("--chunks", type=int, default=0, help="chunks of runs (default: 4 per CPU of the cluster)")
    ap.add_argument("--out", type=Path, help="output folder (default: out/campaign-NAME)")
    ap.add_argument("--binary", type=Path, default=Path(os.environ.get("OMNI_SITL", DEFAULT_BINARY)),
                    help="the omni-sitl binary (default: $OMNI_SITL or target/release/omni-sitl)")
    ap.add_argument("--timeout", type=float, default=3600.0, help="longest wait for the chunks, s (default 3600)")
    ap.add_argument("--no-plot", action="store_true", help="do not plot the results")
    a = ap.parse_args(argv)
    try:
        if not a.binary.is_file():
            raise CampaignError(f"no binary at {a.binary} (build it: cargo build --release)")
        name = read_toml(a.campaign).get("name") or "campaign"
        out = a.out or Path("out") / f"campaign-{name}"
        results, parts, cpus, up, flown = run_on_ray(a, a.binary, a.campaign)
        merge(a.binary, a.campaign, results, out, a.timeout)
        print(f"ray: {parts} chunks on {cpus} CPUs, {flown:.2f} s wall ({up:.2f} s to start Ray and stage the files)")
        if not a.no_plot:
            import plot_campaign  # noqa: PLC0415

            if plot_campaign.main([str(out)]) != 0:
                return 1
    except CampaignError as e:
        print(f"campaign: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
