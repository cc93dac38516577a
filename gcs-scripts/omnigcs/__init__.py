"""omnigcs: a small pymavlink toolkit for omni-sitl ground-station scripts
and the system tests.

    import omnigcs
    v = omnigcs.connect("udpin:127.0.0.1:14550", timeout=10)   # waits for a heartbeat
    v.arm(); v.takeoff(2.0); v.set_mode("LAND"); v.wait_disarmed(60)

Modules: `link` (Link, the one MAVLink client: every message registered as
it arrives (newest of each type, STATUSTEXTs, the position track, the
vehicle clock, optionally a log of all), recv and pump with timeouts, paced
setpoint streams in vehicle time, command_long -> (MAV_RESULT, STATUSTEXTs),
set_mode by PX4 name, arm/disarm, parameters), `mission` (items, QGC
plans, upload/download/clear), `logs` (the log protocol: list, download), `sitl` (find and start omni-sitl), `units`
(angles, NED <-> lat/lon around HOME_LAT/HOME_LON, quaternions). Failures
raise GcsError (waits: its subclass Timeout) with a clear message.
"""

from . import logs, mission, sitl, units
from .link import (INT_PARAM_TYPES, MAV, PX4_MODES, EscStatus, GcsError, Link, Timeout, connect, enum_name,
                   esc_status, mavutil, mode_of)
from .units import deg, euler_from_quat, latlon_to_ned, ned_to_latlon, ned_to_up, quat_from_euler, rad


def common_args(ap, timeout=30.0):
    """Adds --connect, --speed, --timeout to an ArgumentParser."""
    ap.add_argument("--connect", default="udpin:127.0.0.1:14550",
                    help="pymavlink connection string (default: the SITL's GCS link, udpin:127.0.0.1:14550)")
    ap.add_argument("--speed", type=float, default=1.0,
                    help="the SITL's --speed factor, to pace setpoint streams (default 1)")
    ap.add_argument("--timeout", type=float, default=timeout,
                    help=f"longest wait for any step, wall s (default {timeout:g})")
    return ap


def run(name, body):
    """Runs body(); on GcsError prints `name: error: ...` and returns 1."""
    try:
        return body() or 0
    except GcsError as e:
        import sys
        print(f"{name}: error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130


__all__ = ["connect", "common_args", "run", "Link", "GcsError", "Timeout", "MAV", "PX4_MODES", "INT_PARAM_TYPES",
           "EscStatus", "enum_name", "esc_status", "mode_of", "mavutil", "mission", "sitl", "units", "deg", "rad",
           "ned_to_latlon", "latlon_to_ned", "ned_to_up", "quat_from_euler", "euler_from_quat"]
