#!/usr/bin/env python3
"""Benchmarks of `omni-sitl run` over loopback, printed as figures (not a
test): COMMAND_LONG -> COMMAND_ACK round trip (median, p99, max), telemetry
rates achieved against configured (counted in simulation time and in wall
time), and resident memory of the process (VmRSS, VmHWM).

    bench/link.py [--binary target/release/omni-sitl] [--commands 2000] [--tcp]

--tcp: the same over a TCP link (`run --link tcpin://...`, pymavlink `tcp:`).
"""

import argparse
import os
import random
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

REPO = Path(__file__).resolve().parent.parent


def free_port(tcp=False):
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM if tcp else socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def memory(pid):
    fields = {}
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        key, _, value = line.partition(":")
        if key in ("VmRSS", "VmHWM"):
            fields[key] = value.strip()
    return fields


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--binary", default=str(REPO / "target" / "release" / "omni-sitl"))
    ap.add_argument("--commands", type=int, default=2000, help="round trips to time (default 2000)")
    ap.add_argument("--seconds", type=float, default=10.0, help="wall seconds per rate window (default 10)")
    ap.add_argument("--tcp", action="store_true", help="over TCP (tcpin:// served by the SITL) instead of UDP")
    args = ap.parse_args()
    if not Path(args.binary).is_file():
        sys.exit(f"bench: no binary at {args.binary} (cargo build --release)")
    port = free_port(tcp=args.tcp)
    link = f"tcpin://127.0.0.1:{port}" if args.tcp else f"udp://127.0.0.1:{port}"
    proc = subprocess.Popen([args.binary, "run", "--no-default-links", "--link", link,
                             "--speed", "1"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if args.tcp:
        time.sleep(0.3)  # the server's socket is open before the first tick
    url = f"tcp:127.0.0.1:{port}" if args.tcp else f"udpin:127.0.0.1:{port}"
    m = mavutil.mavlink_connection(url, source_system=255, source_component=190, dialect="common")
    mav = mavutil.mavlink
    try:
        if m.wait_heartbeat(timeout=5) is None:
            sys.exit("bench: no heartbeat within 5 s")
        # Round trips: one command at a time, the next after its ack and a
        # random pause (0-1 ms), so that sends fall at every phase of the
        # 1 kHz tick (back to back they would lock to one phase).
        rtts = []
        for _ in range(args.commands):
            pause = time.perf_counter() + random.random() * 1e-3
            while time.perf_counter() < pause:
                pass
            t0 = time.perf_counter()
            m.mav.command_long_send(1, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0, mav.MAVLINK_MSG_ID_HEARTBEAT,
                                    0, 0, 0, 0, 0, 0)
            while True:
                msg = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=2)
                if msg is None:
                    sys.exit("bench: a command was not acknowledged within 2 s")
                if msg.command == mav.MAV_CMD_REQUEST_MESSAGE:
                    break
            rtts.append(time.perf_counter() - t0)
        rtts.sort()
        p99 = rtts[int(0.99 * len(rtts)) - 1]
        print(f"command round trip ({len(rtts)} COMMAND_LONG -> COMMAND_ACK, --speed 1, {'TCP' if args.tcp else 'UDP'}): "
              f"median {statistics.median(rtts) * 1e3:.3f} ms, p99 {p99 * 1e3:.3f} ms, "
              f"max {rtts[-1] * 1e3:.3f} ms")

        def rates(label):
            seen = {}
            end = time.time() + args.seconds
            while time.time() < end:
                msg = m.recv_match(blocking=True, timeout=0.5)
                if msg is None:
                    continue
                if hasattr(msg, "time_boot_ms"):
                    stamp = msg.time_boot_ms / 1000.0
                elif hasattr(msg, "time_usec"):
                    stamp = msg.time_usec / 1e6
                else:
                    continue
                seen.setdefault(msg.get_type(), []).append((time.time(), stamp))
            for kind in ("ATTITUDE", "LOCAL_POSITION_NED", "GLOBAL_POSITION_INT", "HIGHRES_IMU"):
                s = seen.get(kind, [])
                if len(s) > 2:
                    sim = (len(s) - 1) / (s[-1][1] - s[0][1])
                    wall = (len(s) - 1) / (s[-1][0] - s[0][0])
                    print(f"  {label} {kind}: {sim:.2f} Hz in simulation time, {wall:.2f} Hz wall")

        print("telemetry, default rates (ATTITUDE and LOCAL_POSITION_NED 20 Hz, GLOBAL_POSITION_INT and "
              "HIGHRES_IMU 10 Hz):")
        rates("default")
        m.mav.command_long_send(1, 1, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0, mav.MAVLINK_MSG_ID_ATTITUDE,
                                1000, 0, 0, 0, 0, 0)
        m.mav.command_long_send(1, 1, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0, mav.MAVLINK_MSG_ID_HIGHRES_IMU,
                                2000, 0, 0, 0, 0, 0)
        print("telemetry, configured ATTITUDE 1000 Hz, HIGHRES_IMU 500 Hz:")
        rates("configured")
        mem = memory(proc.pid)
        print(f"resident memory of omni-sitl run: VmRSS {mem.get('VmRSS')}, peak VmHWM {mem.get('VmHWM')}")
    finally:
        proc.terminate()
        try:
            _, err = proc.communicate(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            err = ""
        m.close()
    last = [line for line in err.splitlines() if "ticks" in line]
    if last:
        print(last[-1])


if __name__ == "__main__":
    main()
