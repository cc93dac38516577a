#!/usr/bin/env python3
"""List and download the vehicle's flight logs over MAVLink's log protocol
(the ULog files of `omni-sitl run --ulog FILE`'s folder, as PX4 serves its
SD card's): list, download ID... (or all) into --dir as log-ID.ulg. Exits
non-zero if the vehicle has no such log or a download times out.

    gcs-scripts/logs.py list
    gcs-scripts/logs.py download all --dir downloaded
"""

import argparse
import datetime
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import omnigcs  # noqa: E402
from omnigcs import GcsError  # noqa: E402


def when(entry):
    if not entry.time_utc:
        return "unknown time"
    return datetime.datetime.fromtimestamp(entry.time_utc, datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def run(args):
    v = omnigcs.connect(args.connect, args.timeout, args.speed, verbose=False)
    found = omnigcs.logs.entries(v, timeout=args.timeout)
    if args.cmd == "list":
        for e in found:
            print(f"log {e.id}: {e.size} bytes, {when(e)}")
        print(f"{len(found)} logs")
        return
    wanted = found if args.ids == ["all"] else []
    if not wanted:
        by_id = {e.id: e for e in found}
        for text in args.ids:
            if not text.isdigit() or int(text) not in by_id:
                raise GcsError(f"no log {text!r}: the vehicle has {sorted(by_id) or 'none'}")
            wanted.append(by_id[int(text)])
    os.makedirs(args.dir, exist_ok=True)
    for e in wanted:
        data = omnigcs.logs.download(v, e, timeout=args.timeout)
        path = os.path.join(args.dir, f"log-{e.id}.ulg")
        try:
            with open(path, "wb") as fh:
                fh.write(data)
        except OSError as err:
            raise GcsError(f"cannot write {path}: {err}") from None
        print(f"log {e.id}: {len(data)} bytes to {path}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    omnigcs.common_args(ap, timeout=30.0)
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("list", help="print each log's id, size and time")
    d = sub.add_parser("download", help="download logs by id (or all)")
    d.add_argument("ids", nargs="+", help="log ids, or `all`")
    d.add_argument("--dir", default=".", help="where to write log-ID.ulg (default: here)")
    args = ap.parse_args(argv)
    return omnigcs.run("logs", lambda: run(args))


if __name__ == "__main__":
    sys.exit(main())
