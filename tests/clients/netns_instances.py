"""Several `omni-sitl run --instance I` side by side on their default links
(PX4 SITL's numbering), inside the network namespace this is started in
(`unshare -n`), so that the fixed ports clash with nothing. Watches the
ports as a ground station (14550, shared) and as API clients (14540 + I,
14549 from instance 10 on) do, arms one instance through its API link
with pymavlink, flies others with MAVSDK (classic, one System each) on
their own API ports, and starts one instance twice. With --fleet the
instances (consecutive) are one process (`run --count N`). Prints one JSON
object.

    unshare -n python netns_instances.py --sitl BIN [--instances 0 1 11] [--mavsdk I ...] [--fleet]
"""

import argparse
import asyncio
import json
import subprocess
import sys
import time
from pathlib import Path

from pymavlink import mavutil

HERE = Path(__file__).resolve().parent
SPEED = 5


def api_port(i):
    """Where PX4's instance i sends its API link."""
    return 14540 + i if i < 10 else 14549


def listen(conns, seconds):
    """Every message each connection gets for `seconds` (wall): {name: [msg]}."""
    got = {name: [] for name in conns}
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        idle = True
        for name, c in conns.items():
            m = c.recv_match(blocking=False)
            if m is not None:
                got[name].append(m)
                idle = False
        if idle:
            time.sleep(0.002)
    return got


def systems(msgs):
    """The systems whose heartbeats are among msgs (sorted)."""
    return sorted({m.get_srcSystem() for m in msgs if m.get_type() == "HEARTBEAT"})


def armed(msgs):
    """{system: armed} from the newest heartbeat of each."""
    out = {}
    for m in msgs:
        if m.get_type() == "HEARTBEAT":
            out[m.get_srcSystem()] = bool(m.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
    return out


def acks(msgs):
    """(command, result) of every COMMAND_ACK."""
    return [(m.command, m.result) for m in msgs if m.get_type() == "COMMAND_ACK"]


async def fly_mavsdk(instance, grpc_port):
    """MAVSDK classic on the API port of `instance`: connect, arm, take off;
    the system id MAVSDK saw and its altitude."""
    sys.path.insert(0, str(HERE / "classic"))
    from mavsdk import System
    drone = System(port=grpc_port)
    await drone.connect(system_address=f"udpin://0.0.0.0:{api_port(instance)}")
    async for state in drone.core.connection_state():
        if state.is_connected:
            break
    async for health in drone.telemetry.health():
        if health.is_global_position_ok and health.is_home_position_ok:
            break
    await drone.action.set_takeoff_altitude(3.0)
    await drone.action.arm()
    await drone.action.takeoff()
    async for pos in drone.telemetry.position():
        if pos.relative_altitude_m > 2.5:
            return pos.relative_altitude_m


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sitl", required=True, help="the omni-sitl binary")
    ap.add_argument("--instances", type=int, nargs="+", default=[0, 1, 11], help="instances to start")
    ap.add_argument("--mavsdk", type=int, nargs="*", default=[], help="fly these instances with MAVSDK (classic)")
    ap.add_argument("--fleet", action="store_true", help="the instances are one process (--count)")
    ap.add_argument("--timeout", type=float, default=60.0, help="the MAVSDK flight's wall-time limit, s")
    args = ap.parse_args()
    subprocess.run(["ip", "link", "set", "lo", "up"], check=True)
    runs = ([["--instance", str(args.instances[0]), "--count", str(len(args.instances))]] if args.fleet
            else [["--instance", str(i)] for i in args.instances])
    procs = [subprocess.Popen([args.sitl, "run", *run, "--speed", str(SPEED)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
             for run in runs]
    out = {}
    try:
        conns = {"gcs": mavutil.mavlink_connection("udpin:127.0.0.1:14550", source_system=255,
                                                   dialect="common")}
        for i in args.instances:
            conns[f"api{i}"] = mavutil.mavlink_connection(f"udpin:127.0.0.1:{api_port(i)}",
                                                          source_system=254, dialect="common")
        heard = listen(conns, 3.0)
        out["heard"] = {name: systems(msgs) for name, msgs in heard.items()}
        # Through instance 1's API link: arm system 2 (itself), then system 1 (not on this link).
        api = conns[f"api{args.instances[1]}"]
        target = args.instances[1] + 1
        api.mav.command_long_send(target, 1, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        api.mav.command_long_send(args.instances[0] + 1, 1, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                  1, 0, 0, 0, 0, 0, 0)
        after = listen(conns, 2.0)
        out["acks"] = {name: acks(msgs) for name, msgs in after.items()}
        out["armed"] = armed(after["gcs"])
        # The same instance twice: the second finds its ports taken.
        twice = subprocess.run([args.sitl, "run", "--instance", str(args.instances[0]), "--duration", "1"],
                               capture_output=True, text=True, timeout=20)
        out["twice"] = {"code": twice.returncode, "stderr": twice.stderr}
        if args.mavsdk:
            for i in args.mavsdk:
                conns.pop(f"api{i}").close()

            async def fly_all():
                flights = [fly_mavsdk(i, 50061 + k) for k, i in enumerate(args.mavsdk)]
                return await asyncio.wait_for(asyncio.gather(*flights), args.timeout)
            out["mavsdk_altitude"] = dict(zip(map(str, args.mavsdk), asyncio.run(fly_all())))
            out["armed_after_mavsdk"] = armed(listen({"gcs": conns["gcs"]}, 1.0)["gcs"])
    finally:
        for p in procs:
            p.terminate()
        out["stderr"] = [p.communicate(timeout=10)[1] for p in procs]
    print(json.dumps(out))


if __name__ == "__main__":
    main()
