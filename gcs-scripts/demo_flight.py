#!/usr/bin/env python3
"""Fly the octorotor over MAVLink with pymavlink: arm, take off, fly a square
in OFFBOARD while the body rolls 45 degrees and yaws round (position and
attitude independent: what no common multirotor can do), land, disarm.

Prints each step as it happens and writes the flown track (vehicle time,
NED position, roll/pitch/yaw) as CSV; with --plot, a PNG of it. Exits
non-zero, with the reason, if any step fails or times out.

    omni-sitl run &            # GCS link sends to 127.0.0.1:14550
    gcs-scripts/demo_flight.py --track out/demo_track.csv --plot out/demo_track.png
"""

import argparse
import csv
import math
import sys
import time

from pymavlink import mavutil

mavutil.set_dialect("common")
MAV = mavutil.mavlink


class Failure(Exception):
    """A step that did not happen in time."""


class Vehicle:
    """A pymavlink connection with waits that time out."""

    def __init__(self, url, timeout):
        self.m = mavutil.mavlink_connection(url, source_system=255, dialect="common")
        self.timeout = timeout
        self.track = []
        if self.m.wait_heartbeat(timeout=timeout) is None:
            raise Failure(f"no heartbeat on {url} within {timeout} s (is omni-sitl run started?)")

    def pump(self, seconds=0.0):
        """Reads what has arrived (recording the track) for up to `seconds`."""
        end = time.time() + seconds
        while True:
            msg = self.m.recv_match(blocking=seconds > 0, timeout=max(0.001, end - time.time()))
            if msg is None:
                if time.time() >= end:
                    return
                continue
            kind = msg.get_type()
            if kind == "LOCAL_POSITION_NED":
                self.pos = msg
            elif kind == "ATTITUDE":
                self.att = msg
                if hasattr(self, "pos"):
                    p = self.pos
                    self.track.append((msg.time_boot_ms / 1000.0, p.x, p.y, p.z, msg.roll, msg.pitch, msg.yaw))
            elif kind == "STATUSTEXT":
                print(f"    vehicle: {msg.text}")
            elif kind == "COMMAND_ACK":
                self.last_ack = msg
            if time.time() >= end:
                return

    def command(self, cmd, *params):
        self.last_ack = None
        p = list(params) + [0.0] * (7 - len(params))
        self.m.mav.command_long_send(1, 1, cmd, 0, *p)
        end = time.time() + self.timeout
        while time.time() < end:
            self.pump(0.05)
            if self.last_ack is not None and self.last_ack.command == cmd:
                if self.last_ack.result != MAV.MAV_RESULT_ACCEPTED:
                    raise Failure(f"command {cmd} refused (MAV_RESULT {self.last_ack.result})")
                return
        raise Failure(f"no COMMAND_ACK for command {cmd}")

    def wait(self, what, cond, timeout=None):
        end = time.time() + (timeout or self.timeout)
        while time.time() < end:
            self.pump(0.05)
            if cond():
                return
        raise Failure(f"timed out waiting for {what}")


def fly(v, altitude, side, speed_factor):
    print("arming")
    v.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    print(f"taking off to {altitude} m")
    v.m.mav.param_set_send(1, 1, b"MIS_TAKEOFF_ALT", altitude, MAV.MAV_PARAM_TYPE_REAL32)
    v.command(MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), 0, 0, float("nan"))
    z = -0.25 - altitude
    v.wait("takeoff altitude", lambda: hasattr(v, "pos") and abs(v.pos.z - z) < 0.1)
    print(f"  at {-v.pos.z:.2f} m above the ground")

    corners = [(0, 0), (side, 0), (side, side), (0, side), (0, 0)]
    roll = math.radians(45)
    print(f"OFFBOARD: a {side} m square at a 45-degree roll, yawing round")
    for k, (x, y) in enumerate(corners):
        yaw = math.radians(90 * k)
        q = [math.cos(roll / 2) * math.cos(yaw / 2), math.sin(roll / 2) * math.cos(yaw / 2),
             math.sin(roll / 2) * math.sin(yaw / 2), math.cos(roll / 2) * math.sin(yaw / 2)]
        end = time.time() + 4.0 / speed_factor
        while time.time() < end:
            v.m.mav.set_position_target_local_ned_send(0, 1, 1, MAV.MAV_FRAME_LOCAL_NED, 0b1101_1111_1000,
                                                       x, y, z, 0, 0, 0, 0, 0, 0, 0, 0)
            v.m.mav.set_attitude_target_send(0, 1, 1, 0b111, q, 0, 0, 0, 0)
            if k == 0 and getattr(v, "offboard", False) is False:
                v.command(MAV.MAV_CMD_DO_SET_MODE, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 6, 0)
                v.offboard = True
            v.pump(0.02 / speed_factor)
        p, a = v.pos, v.att
        print(f"  corner {k}: at ({p.x:5.2f}, {p.y:5.2f}, {p.z:5.2f}) m, roll {math.degrees(a.roll):5.1f} deg, "
              f"yaw {math.degrees(a.yaw):6.1f} deg")
    print("landing")
    v.command(MAV.MAV_CMD_NAV_LAND)
    v.wait("disarm after touchdown", lambda: not v.m.motors_armed(), 60)
    print("  landed and disarmed")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--connect", default="udpin:127.0.0.1:14550",
                    help="pymavlink connection string (default: the SITL's GCS link, udpin:127.0.0.1:14550)")
    ap.add_argument("--altitude", type=float, default=2.0, help="takeoff altitude above home, m (default 2)")
    ap.add_argument("--side", type=float, default=2.0, help="side of the square, m (default 2)")
    ap.add_argument("--speed", type=float, default=1.0,
                    help="the SITL's --speed factor, to pace the setpoint stream (default 1)")
    ap.add_argument("--timeout", type=float, default=30.0, help="longest wait for any step, s (default 30)")
    ap.add_argument("--track", help="write the flown track as CSV to this file")
    ap.add_argument("--plot", help="draw the flown track as a PNG to this file")
    args = ap.parse_args(argv)
    try:
        v = Vehicle(args.connect, args.timeout)
        print(f"connected: system {v.m.target_system}, mode {v.m.flightmode}")
        fly(v, args.altitude, args.side, args.speed)
    except Failure as e:
        print(f"demo_flight: error: {e}", file=sys.stderr)
        return 1
    if args.track:
        with open(args.track, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["t", "x", "y", "z", "roll", "pitch", "yaw"])
            w.writerows(v.track)
        print(f"track: {args.track} ({len(v.track)} samples)")
    if args.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        t = [r[0] for r in v.track]
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 7), sharex=True, layout="constrained")
        for i, name in enumerate(["north", "east", "down"]):
            a1.plot(t, [r[1 + i] for r in v.track], label=name)
        for i, name in enumerate(["roll", "pitch", "yaw"]):
            a2.plot(t, [math.degrees(r[4 + i]) for r in v.track], label=name)
        a1.set_ylabel("position [m]"), a2.set_ylabel("attitude [deg]"), a2.set_xlabel("vehicle time [s]")
        for a in (a1, a2):
            a.legend(), a.grid(alpha=0.3)
        fig.suptitle("omni-sitl over MAVLink: a square at a 45-degree roll")
        fig.savefig(args.plot, dpi=120)
        print(f"plot: {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
