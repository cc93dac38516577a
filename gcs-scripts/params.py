#!/usr/bin/env python3
"""Read and write the vehicle's parameters over MAVLink: list, get NAME,
set NAME VALUE, save FILE (NAME = value lines, the SITL's --params format),
load FILE (sets each; refusals reported with the vehicle's reason).
Integer parameters travel bytewise as PX4 does. Exits non-zero if a set is
refused or a step times out.

    gcs-scripts/params.py get MIS_TAKEOFF_ALT
    gcs-scripts/params.py set MIS_TAKEOFF_ALT 3
    gcs-scripts/params.py save my.params && gcs-scripts/params.py load my.params
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import omnigcs  # noqa: E402
from omnigcs import GcsError  # noqa: E402


def fmt(value):
    return str(value) if isinstance(value, int) else f"{value:.9g}"


def read_file(path):
    """[(line number, NAME, value text)] of a NAME = value file (# comments)."""
    try:
        lines = open(path).read().splitlines()
    except OSError as e:
        raise GcsError(f"cannot read {path}: {e}") from None
    out = []
    for n, raw in enumerate(lines, 1):
        line = raw.split("#")[0].strip()
        if not line:
            continue
        name, eq, value = line.partition("=")
        if not eq or not name.strip():
            raise GcsError(f"{path}:{n}: expected `NAME = value`, got `{line}`")
        try:
            float(value)
        except ValueError:
            raise GcsError(f"{path}:{n}: `{name.strip()}`: `{value.strip()}` is not a number") from None
        out.append((n, name.strip(), value.strip()))
    return out


def run(args):
    v = omnigcs.connect(args.connect, args.timeout, args.speed, verbose=False)
    if args.cmd == "list":
        for name, value in v.param_list().items():
            print(f"{name} = {fmt(value)}")
    elif args.cmd == "get":
        print(f"{args.name} = {fmt(v.param_get(args.name))}")
    elif args.cmd == "set":
        now, refused = v.param_set(args.name, args.value)
        print(f"{args.name} = {fmt(now)}")
        if refused:
            raise GcsError(f"set {args.name} {args.value} refused: {refused}")
    elif args.cmd == "save":
        params = v.param_list()
        try:
            with open(args.file, "w") as fh:
                fh.write("# omni-sitl parameters: NAME = value\n")
                for name, value in params.items():
                    fh.write(f"{name} = {fmt(value)}\n")
        except OSError as e:
            raise GcsError(f"cannot write {args.file}: {e}") from None
        print(f"saved {len(params)} parameters to {args.file}")
    elif args.cmd == "load":
        refusals = 0
        entries = read_file(args.file)
        for n, name, value in entries:
            now, refused = v.param_set(name, value)
            if refused:
                refusals += 1
                print(f"{name} = {fmt(now)}  (line {n}: {value} refused: {refused})")
            else:
                print(f"{name} = {fmt(now)}")
        if refusals:
            raise GcsError(f"{refusals} of {len(entries)} parameters from {args.file} refused")
        print(f"loaded {len(entries)} parameters from {args.file}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    omnigcs.common_args(ap, timeout=10.0)
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("list", help="print every parameter as NAME = value")
    sub.add_parser("get", help="print one parameter").add_argument("name")
    s = sub.add_parser("set", help="set one parameter")
    s.add_argument("name")
    s.add_argument("value")
    sub.add_parser("save", help="write every parameter to FILE").add_argument("file")
    sub.add_parser("load", help="set every parameter in FILE").add_argument("file")
    args = ap.parse_args(argv)
    return omnigcs.run("params", lambda: run(args))


if __name__ == "__main__":
    sys.exit(main())
