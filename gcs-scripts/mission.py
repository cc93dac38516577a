#!/usr/bin/env python3
"""Upload a mission and fly it: PLAN is a QGroundControl .plan file or a
waypoint list "N,E,ALT;N,E,ALT" (m from home, altitude above home; a
takeoff is put first and a landing at the last waypoint last). Uploads,
checks the MISSION_ACK (a .plan's geofence and rally points are uploaded
too, as QGroundControl does: empty lists clear the vehicle's), arms, starts AUTO.MISSION, prints each item
reached, and ends when landed and disarmed (or after the last item if the
mission does not land). Exits non-zero with the MISSION_RESULT if refused.

    gcs-scripts/mission.py "2,0,2;2,2,2"
    gcs-scripts/mission.py survey.plan
"""

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import omnigcs  # noqa: E402
from omnigcs import MAV, GcsError, enum_name  # noqa: E402

LANDS = {MAV.MAV_CMD_NAV_LAND, MAV.MAV_CMD_NAV_RETURN_TO_LAUNCH}


def load_plan(plan):
    """(mission items, fence items, rally items); the last two are None for
    a waypoint list (the vehicle's lists stay as they are)."""
    ms = omnigcs.mission
    if os.path.isfile(plan) or plan.endswith(".plan"):
        try:
            with open(plan) as fh:
                data = json.load(fh)
        except (OSError, ValueError) as e:
            raise GcsError(f"cannot read plan {plan}: {e}") from None
        return ms.qgc_plan_items(data), ms.qgc_plan_fence(data), ms.qgc_plan_rally(data)
    return ms.waypoint_mission(ms.parse_waypoints(plan)), None, None


def fly(args):
    items, fence, rally = load_plan(args.plan)
    v = omnigcs.connect(args.connect, args.timeout, args.speed)
    for name, kind, extra in (("geofence", omnigcs.mission.FENCE, fence),
                              ("rally point", omnigcs.mission.RALLY, rally)):
        if extra is not None:
            print(f"uploading {len(extra)} {name} items", flush=True)
            omnigcs.mission.upload_or_fail(v, extra, mission_type=kind)
    print(f"uploading {len(items)} items", flush=True)
    for it in items:
        print(f"  {it.seq}: {enum_name('MAV_CMD', it.command)} frame {it.frame} "
              f"params ({it.param1:g}, {it.param2:g}, {it.param3:g}, {it.param4:g}) x {it.x} y {it.y} z {it.z:g}",
              flush=True)
    omnigcs.mission.upload_or_fail(v, items)
    print("  accepted", flush=True)
    print("arming", flush=True)
    v.arm()
    print("starting AUTO.MISSION", flush=True)
    v.set_mode("MISSION")
    last = len(items) - 1
    lands = any(it.command in LANDS for it in items)
    reached = []
    while True:
        msg = v.recv(["MISSION_ITEM_REACHED", "HEARTBEAT"], args.timeout,
                     what=f"mission progress (items reached so far: {reached})")
        if msg.get_type() == "MISSION_ITEM_REACHED" and (not reached or reached[-1] != msg.seq):
            reached.append(msg.seq)
            pos = v.latest.get("LOCAL_POSITION_NED")
            where = f" at ({pos.x:.2f}, {pos.y:.2f}, {pos.z:.2f}) m NED" if pos else ""
            print(f"reached item {msg.seq}: {enum_name('MAV_CMD', items[msg.seq].command)}{where}", flush=True)
            if msg.seq == last and not lands:
                print("mission complete (it does not land)", flush=True)
                return
        elif msg.get_type() == "HEARTBEAT" and msg.get_srcSystem() == v.target_system \
                and not msg.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED:
            if reached and reached[-1] == last:
                print("landed and disarmed: mission complete", flush=True)
                return
            raise GcsError(f"disarmed before the mission ended (items reached: {reached})")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("plan", help='a QGroundControl .plan file, or waypoints "N,E,ALT;..." in m')
    omnigcs.common_args(ap, timeout=60.0)
    args = ap.parse_args(argv)
    return omnigcs.run("mission", lambda: fly(args))


if __name__ == "__main__":
    sys.exit(main())
