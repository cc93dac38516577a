"""Runs one client example unchanged against `omni-sitl run` (real time,
default links: GCS 14550, API 14540) inside the network namespace it is
started in (`unshare -n`), watching over the GCS link with pymavlink.
Prints one JSON object: the example's exit status and output, and what the
vehicle did (track, attitude, modes, texts), in vehicle time.

    unshare -n python netns_run.py --sitl BIN --example FILE [--timeout S] [--server] [--lists]
        [--ulog FILE] [--cwd DIR]

The example runs in its own folder (mission_import.py opens its plan by a
relative name), or in --cwd (logfile_download.py writes what it downloads
there). --ulog: the SITL writes the flight there (its folder's .ulg files
are the logs the log protocol serves). --lists: after it, the vehicle's mission, fence and rally
lists are downloaded over the GCS link and reported (their items' commands).

--server: start MAVSDK's own mavsdk_server first (gRPC port 50051, MAVLink
udpin://0.0.0.0:14540), for examples that connect to a running server
(`System(mavsdk_server_address="localhost", port=50051)`: then the
example's own system_address is not used).
"""

import argparse
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "gcs-scripts"))
import omnigcs  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sitl", required=True, help="the omni-sitl binary")
    ap.add_argument("--example", required=True, help="the client example to run")
    ap.add_argument("--timeout", type=float, default=150.0, help="wall-time limit of the example, s")
    ap.add_argument("--server", action="store_true", help="start mavsdk_server on 50051 for the example")
    ap.add_argument("--lists", action="store_true", help="download the mission, fence and rally lists after it")
    ap.add_argument("--ulog", help="the SITL writes this ULog file (--ulog)")
    ap.add_argument("--cwd", help="run the example here (default: its own folder)")
    args = ap.parse_args()
    subprocess.run(["ip", "link", "set", "lo", "up"], check=True)
    extra = ["--ulog", args.ulog] if args.ulog else []
    sitl = subprocess.Popen([args.sitl, "run", "--speed", "1", *extra], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    seen = {"track": [], "attitude": [], "modes": [], "texts": []}
    server = None
    if args.server:
        import mavsdk_grpc
        exe = Path(mavsdk_grpc.__file__).resolve().parent / "bin" / "mavsdk_server"
        server = subprocess.Popen([str(exe), "-p", "50051", "udpin://0.0.0.0:14540"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        watch = omnigcs.connect("udpin:127.0.0.1:14550", timeout=10.0, verbose=False)
        stop = threading.Event()

        def record():
            while not stop.is_set():
                m = watch.m.recv_match(blocking=True, timeout=0.2)
                if m is None:
                    continue
                kind = m.get_type()
                if kind == "LOCAL_POSITION_NED":
                    seen["track"].append((m.time_boot_ms / 1e3, m.x, m.y, m.z, m.vx, m.vy, m.vz))
                elif kind == "ATTITUDE":
                    seen["attitude"].append((m.time_boot_ms / 1e3, m.roll, m.pitch, m.yaw))
                elif kind == "HEARTBEAT" and m.get_srcSystem() == 1:
                    seen["modes"].append(omnigcs.mode_of(m))
                elif kind == "STATUSTEXT":
                    seen["texts"].append(m.text)

        thread = threading.Thread(target=record, daemon=True)
        thread.start()
        try:
            # MAVSDK-Python's examples import the classic API as `mavsdk`.
            env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parent / "classic"))
            run = subprocess.run([sys.executable, args.example], capture_output=True, text=True,
                                 timeout=args.timeout, env=env, cwd=args.cwd or Path(args.example).resolve().parent)
            rc, out = run.returncode, run.stdout + run.stderr
        except subprocess.TimeoutExpired as e:
            out = e.stdout.decode(errors="replace") if isinstance(e.stdout, bytes) else e.stdout or ""
            rc = "timeout"
        time.sleep(1.0)
        stop.set()
        thread.join(timeout=2)
        if args.lists:
            ms = omnigcs.mission
            seen["lists"] = {name: [it.command for it in ms.download(watch, timeout=5.0, mission_type=kind)]
                             for name, kind in (("mission", ms.MISSION), ("fence", ms.FENCE), ("rally", ms.RALLY))}
    finally:
        for proc in (server, sitl):
            if proc is not None:
                proc.terminate()
                proc.wait(timeout=5)
    print(json.dumps({"rc": rc, "output": out, **seen}))


if __name__ == "__main__":
    main()
