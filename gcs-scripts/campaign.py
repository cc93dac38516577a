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
temporary folder (flat, each path in them rewritten to the staged copy),
which Ray uploads to every node. The workers need nothing else but Ray and
the binary's platform (Linux x86_64 as built here). Rows equal bit for bit
across nodes also need the same libm results: the same glibc on CPUs of
the same features (FMA or not), as the nodes of one cluster image have.

Writes the campaign's folder as the binary does (summary.json, runs.jsonl,
runs.csv, the worst runs' CSVs), plots it (plot_campaign.py) unless
--no-plot, and prints the wall time and the Ray overhead. Exits non-zero if
a chunk fails, the campaign fails its pass rate, or a wait times out.
"""

import argparse
import json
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


def toml_string(value):
    """`value` as a TOML basic string (JSON's escapes are TOML's)."""
    return json.dumps(value)


def repoint(text, old, new, where):
    """`text` with the TOML string `old` (a path as the file wrote it)
    replaced by `new`: the staged copy names its staged neighbour."""
    quoted = toml_string(old)
    if text.count(quoted) != 1:
        raise CampaignError(f"{where}: cannot stage {old!r} (write the path once, as a plain string)")
    return text.replace(quoted, toml_string(new))


def stage(binary, campaign, into):
    """Copies the binary and the campaign's files into `into`, flat: the
    campaign as campaign.toml, its scenario as scenario.toml, the
    scenario's vehicle file as vehicle.toml, its plans as plan-K.plan, each
    path in them rewritten to its staged neighbour (so nothing points back
    at this machine). Returns the campaign's TOML and its staged name."""
    c = read_toml(campaign)
    if "scenario" not in c:
        raise CampaignError(f"{campaign}: no `scenario`")
    scenario = (campaign.parent / c["scenario"]).resolve()
    s = read_toml(scenario)
    text = scenario.read_text()
    if "vehicle" in s:
        shutil.copy2((scenario.parent / s["vehicle"]).resolve(), into / "vehicle.toml")
        text = repoint(text, s["vehicle"], "vehicle.toml", scenario)
    for k, st in enumerate(x for x in s.get("stages", []) if "mission" in x):
        shutil.copy2((scenario.parent / st["mission"]).resolve(), into / f"plan-{k}.plan")
        text = repoint(text, st["mission"], f"plan-{k}.plan", scenario)
    (into / "scenario.toml").write_text(text)
    (into / "campaign.toml").write_text(repoint(campaign.read_text(), c["scenario"], "scenario.toml", campaign))
    shutil.copy2(binary, into / "omni-sitl")
    return c, s, "campaign.toml"


def chunks(runs, count):
    """`count` contiguous ranges covering 0..runs."""
    count = max(1, min(count, runs))
    edges = [runs * k // count for k in range(count + 1)]
    return [(edges[k], edges[k + 1]) for k in range(count) if edges[k] < edges[k + 1]]


def fly_chunk(campaign, first, end, timeout):
    """A Ray task: fly runs first..end-1 in the task's working directory
    (within `timeout` s); returns (first, rows as JSON lines)."""
    rows = f"rows-{first}-{end}.jsonl"
    cmd = ["./omni-sitl", "campaign", str(campaign), "--runs", f"{first}..{end}", "--rows", rows, "--workers", "1"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if done.returncode != 0:
        raise RuntimeError(f"runs {first}..{end}: {done.stderr.strip() or done.stdout.strip()}")
    return first, Path(rows).read_text()


def run_on_ray(args, binary, campaign):
    import ray  # noqa: PLC0415 (imported only when needed: it is slow)

    started = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="omni-campaign-") as tmp:
        c, _, rel = stage(binary, campaign, Path(tmp))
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
            pending = [task.remote(rel, a, b, args.timeout) for a, b in parts]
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
        c = read_toml(a.campaign)
        # As the binary names it: the campaign's name, else its scenario's.
        scenario = read_toml(a.campaign.parent / c.get("scenario", "")) if "scenario" in c else {}
        name = c.get("name") or scenario.get("name") or "scenario"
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
