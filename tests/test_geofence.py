"""System tests: the geofence and the rally points, the mission protocol's
other two lists (MISSION_TYPE_FENCE, MISSION_TYPE_RALLY), end to end over
MAVLink with pymavlink and MAVSDK against a real `omni-sitl run`.

The lists are kept apart and given back as uploaded; malformed ones are
refused with the item named; arming outside the fence is refused (PX4);
the fence is enforced in flight by GF_ACTION, swept over directions and
actions; a return goes to the nearest of home and the rally points
(RTL_TYPE), swept over where it starts. Times are the vehicle's.
"""

import asyncio
import math

import pytest

import omnigcs
from omnigcs import MAV, mode_of
from test_failsafes import horizontal, interval, is_disarmed, on_the_ground, param, setpoint, text_index, texts_since
from test_mavsdk import first

ms = omnigcs.mission
ACCEPTED = MAV.MAV_MISSION_ACCEPTED
ALL = MAV.MAV_MISSION_TYPE_ALL
ALT = 2.0  # takeoff altitude above home, m
# An irregular pentagon around home, (north, east) m: each direction
# crosses it at another distance.
PENTAGON = [(12.0, -8.0), (8.0, 12.0), (-10.0, 10.0), (-12.0, -6.0), (0.0, -14.0)]


def key(it):
    return (it.seq, it.command, it.frame, it.param1, it.x, it.y, it.z, it.mission_type)


def crossing(polygon, bearing):
    """Distance (m) from home along `bearing` (deg from north) to the
    polygon's edge: the ray's nearest intersection with an edge."""
    u = (math.cos(math.radians(bearing)), math.sin(math.radians(bearing)))
    best = math.inf
    for (an, ae), (bn, be) in zip(polygon, polygon[1:] + polygon[:1]):
        en, ee = bn - an, be - ae
        det = u[0] * (-ee) - u[1] * (-en)
        if abs(det) < 1e-12:
            continue
        t = (an * (-ee) - ae * (-en)) / det  # distance along the ray
        s = (u[0] * ae - u[1] * an) / det  # fraction along the edge
        if t > 0 and 0 <= s <= 1:
            best = min(best, t)
    return best


def test_the_three_lists_are_kept_apart_and_given_back_as_uploaded(sitl):
    """Mission, fence and rally points: each upload, download, float
    MISSION_ITEM and ack names its list; clearing one leaves the others,
    ALL clears the three; AUTOPILOT_VERSION offers both lists."""
    mission = ms.waypoint_mission([(0.0, 0.0, 3.0), (2.0, 0.0, 3.0)])
    fence = ms.fence_items([(True, PENTAGON), (False, [(2.0, 2.0), (4.0, 2.0), (3.0, 4.0)])],
                           [(False, (-5.0, 0.0), 2.0), (True, (0.0, 0.0), 0.0)])
    rally = ms.rally_items([(30.0, 0.0, 0.0), (0.0, -15.0, 2.0)])
    for kind, items in ((ms.MISSION, mission), (ms.FENCE, fence), (ms.RALLY, rally)):
        assert ms.upload(sitl, items, mission_type=kind) == ACCEPTED, kind
    for kind, items in ((ms.MISSION, mission), (ms.FENCE, fence), (ms.RALLY, rally)):
        assert [key(i) for i in ms.download(sitl, mission_type=kind)] == [key(i) for i in items], kind
    sitl.mav.mission_request_send(1, 1, 6, ms.FENCE)
    m = sitl.recv("MISSION_ITEM", 5)
    assert (m.seq, m.command, m.mission_type, m.param1) == (6, fence[6].command, ms.FENCE, 3.0)
    assert abs(m.x - fence[6].x * 1e-7) < 1e-6
    assert ms.clear(sitl, mission_type=ms.FENCE) == ACCEPTED
    assert ms.download(sitl, mission_type=ms.FENCE) == []
    assert len(ms.download(sitl, mission_type=ms.RALLY)) == 2 and len(ms.download(sitl)) == len(mission)
    assert ms.upload(sitl, [], mission_type=ms.RALLY) == ACCEPTED, "an empty upload clears"
    assert ms.download(sitl, mission_type=ms.RALLY) == [] and len(ms.download(sitl)) == len(mission)
    assert ms.upload(sitl, fence, mission_type=ms.FENCE) == ACCEPTED
    assert ms.clear(sitl, mission_type=ALL) == ACCEPTED
    assert all(ms.download(sitl, mission_type=k) == [] for k in (ms.MISSION, ms.FENCE, ms.RALLY))
    sitl.mav.mission_count_send(1, 1, 2, ALL)
    ack = sitl.recv("MISSION_ACK", 5)
    assert (ack.type, ack.mission_type) == (MAV.MAV_MISSION_UNSUPPORTED, ALL)
    sitl.mav.mission_request_list_send(1, 1, ALL)
    ack = sitl.recv("MISSION_ACK", 5)
    assert (ack.type, ack.mission_type) == (MAV.MAV_MISSION_UNSUPPORTED, ALL)
    sitl.command_long(MAV.MAV_CMD_REQUEST_MESSAGE, MAV.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    caps = sitl.recv("AUTOPILOT_VERSION", 5).capabilities
    assert caps & MAV.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE and caps & MAV.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY


def malformed():
    """(name, list, items, MAV_MISSION_RESULT, item named)."""
    incl = MAV.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
    mixed = ms.fence_items([(True, PENTAGON[:3])])
    mixed[2].param1 = 4
    short = ms.fence_items([(False, PENTAGON[:4])])[:3]
    far = ms.fence_items([(True, PENTAGON[:3])])
    far[1].x = 910_000_000
    nan_alt = ms.rally_items([(1.0, 1.0, 0.0), (2.0, 2.0, 0.0)])
    nan_alt[1].z = math.nan
    return [
        ("two vertices", ms.FENCE, ms.fence_items([(True, PENTAGON[:2])]), MAV.MAV_MISSION_INVALID_PARAM1, "item 0"),
        ("vertex counts disagree", ms.FENCE, mixed, MAV.MAV_MISSION_INVALID_PARAM1, "item 2"),
        ("fewer vertices than counted", ms.FENCE, short, MAV.MAV_MISSION_INVALID_PARAM1, "item 0"),
        ("radius NaN", ms.FENCE, ms.fence_items(circles=[(True, (0, 0), math.nan)]),
         MAV.MAV_MISSION_INVALID_PARAM1, "item 0"),
        ("radius negative", ms.FENCE, ms.fence_items(circles=[(False, (0, 0), -1.0)]),
         MAV.MAV_MISSION_INVALID_PARAM1, "item 0"),
        ("latitude 91", ms.FENCE, far, MAV.MAV_MISSION_INVALID_PARAM5_X, "item 1"),
        ("waypoint in the fence", ms.FENCE,
         [ms.item_ned(0, MAV.MAV_CMD_NAV_WAYPOINT, mission_type=ms.FENCE)], MAV.MAV_MISSION_UNSUPPORTED, "item 0"),
        ("fence vertex in the rally list", ms.RALLY,
         [ms.item_ned(0, incl, params=(3, 0, 0, 0), mission_type=ms.RALLY)], MAV.MAV_MISSION_UNSUPPORTED, "item 0"),
        ("rally altitude NaN", ms.RALLY, nan_alt, MAV.MAV_MISSION_INVALID_PARAM7, "item 1"),
    ]


def test_malformed_lists_are_refused_naming_the_item_and_the_old_list_stays(sitl):
    good = {ms.FENCE: ms.fence_items([(True, PENTAGON)]), ms.RALLY: ms.rally_items([(3.0, 4.0, 0.0)])}
    for kind, items in good.items():
        assert ms.upload(sitl, items, mission_type=kind) == ACCEPTED
    names = {ms.FENCE: "geofence", ms.RALLY: "rally points"}
    for name, kind, items, code, item in malformed():
        mark = len(sitl.log)
        assert ms.upload(sitl, items, mission_type=kind) == code, name
        said = texts_since(sitl, mark)
        assert any(t.startswith(f"{names[kind]} refused: {item}") for t in said), (name, said)
        assert [key(i) for i in ms.download(sitl, mission_type=kind)] == [key(i) for i in good[kind]], name


@pytest.mark.parametrize("polygons,circles,why", [
    ([(True, [(5.0, 5.0), (15.0, 5.0), (15.0, 15.0), (5.0, 15.0)])], [], "outside the inclusion fence"),
    ([], [(False, (1.0, 1.0), 3.0)], "inside an exclusion fence"),
])
def test_arming_outside_the_fence_is_refused_unless_gf_action_is_none(sitl, polygons, circles, why):
    sitl.pump(lambda m: m.get_type() == "LOCAL_POSITION_NED", timeout=20, what="a position")
    assert ms.upload(sitl, ms.fence_items(polygons, circles), mission_type=ms.FENCE) == ACCEPTED
    result, texts = sitl.command_long(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert result == MAV.MAV_RESULT_DENIED and any(why in t for t in texts), (result, texts)
    param(sitl, "GF_ACTION", 0)
    result, texts = sitl.command_long(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert result == MAV.MAV_RESULT_ACCEPTED, texts


def fly_out(sitl, home, bearing, distance=30.0):
    """Streams an offboard setpoint `distance` m out along `bearing` at
    ALT; returns the sender (to go on streaming) and the log mark. The
    stream is paced in wall time: COM_OF_LOSS_T 2 s keeps a loaded host's
    pause (0.1 s of wall time is 0.5 s of flight at --speed 5) from being
    taken for an offboard loss, which these tests are not about."""
    param(sitl, "COM_OF_LOSS_T", 2.0)
    b = math.radians(bearing)
    target = (home[0] + distance * math.cos(b), home[1] + distance * math.sin(b), home[2] - ALT)
    send = lambda t: setpoint(sitl, *target)  # noqa: E731
    sitl.pump(sim=0.3, send=send, timeout=20)
    mark = len(sitl.log)
    assert sitl.set_mode("OFFBOARD", send=send) == MAV.MAV_RESULT_ACCEPTED
    return send, mark


@pytest.mark.parametrize("bearing", [0, 72, 135, 200, 290])
def test_offboard_across_the_polygon_holds_at_its_edge(sitl, take_off, bearing):
    """GF_ACTION 2: leaving the inclusion polygon in offboard, the breach is
    told where the edge is (the positions either side of the STATUSTEXT
    within 5 cm of it) and the vehicle holds there, the setpoints 30 m out
    still streaming: the reference brakes at REF_ACC_MAX from 3 m/s (an
    overshoot under 1.5 m beyond the edge) and comes back to rest where
    the breach was seen, on the edge (within 5 cm)."""
    param(sitl, "GF_ACTION", 2)
    interval(sitl, MAV.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 200)
    assert ms.upload(sitl, ms.fence_items([(True, PENTAGON)]), mission_type=ms.FENCE) == ACCEPTED
    home = take_off(sitl)
    edge = crossing(PENTAGON, bearing)
    send, mark = fly_out(sitl, home, bearing)
    sitl.pump(lambda m: m.get_type() == "HEARTBEAT" and mode_of(m) == "LOITER", send=send, timeout=30,
              what="the hold")
    sitl.pump(sim=6.0, send=send, timeout=30)
    said = texts_since(sitl, mark)
    breach = text_index(sitl, "geofence breached: outside the inclusion fence", mark)
    assert breach is not None, said
    bb, ba = sitl.when(breach)
    at = [horizontal(p[1:], home) for p in sitl.track if p[0] in (bb, ba)]
    print(f"bearing {bearing}: edge {edge:.2f} m, breach told at {at}")
    assert at and all(edge - 0.05 < d < edge + 0.05 for d in at), (edge, at)
    last = sitl.track[-1]
    out = horizontal(last[1:], home)
    still = max(math.dist(p[1:], last[1:]) for p in sitl.between(last[0] - 1.0))
    far = max(horizontal(p[1:], home) for p in sitl.track)
    print(f"overshoot {far - edge:.2f} m; at rest {out - edge:+.3f} m beyond the edge (moved {still:.4f} m in 1 s)")
    assert edge < far < edge + 1.5 and abs(out - edge) < 0.05 and still < 0.01, (edge, far, out, still)
    assert all(mode != "OFFBOARD" for _, mode, _ in sitl.heartbeats(ba)), "the setpoints do not take it back"


@pytest.mark.parametrize("action,mode", [(1, "OFFBOARD"), (3, "RTL"), (5, "LAND")])
def test_an_exclusion_circle_entered_in_offboard_acts_by_gf_action(sitl, take_off, action, mode):
    """Flying into an exclusion circle 8 m north (radius 3 m): 1 warns and
    flies on to the setpoint, 3 returns home and lands there, 5 lands
    where it is (inside the circle's edge by its braking distance)."""
    param(sitl, "GF_ACTION", action)
    assert ms.upload(sitl, ms.fence_items(circles=[(False, (8.0, 0.0), 3.0)]), mission_type=ms.FENCE) == ACCEPTED
    home = take_off(sitl)
    send, mark = fly_out(sitl, home, 0.0, distance=15.0)
    if action == 1:
        sitl.pump(lambda m: m.get_type() == "LOCAL_POSITION_NED" and m.x > home[0] + 14.95, send=send, timeout=30,
                  what="arrival beyond the circle")
    else:
        sitl.pump(is_disarmed, send=send, timeout=60, what="disarm after the failsafe")
        sitl.pump(lambda m: m.get_type() == "EXTENDED_SYS_STATE", timeout=5)
        assert on_the_ground(sitl)
    said = texts_since(sitl, mark)
    assert sum("geofence breached: inside an exclusion fence" in t for t in said) == 1, said
    assert mode in {m for _, m, _ in sitl.heartbeats()}, said
    final = sitl.track[-1]
    north = final[1] - home[0]
    expected = {1: 15.0, 3: 0.0, 5: 5.0}[action]
    assert abs(north - expected) < (0.1 if action != 5 else 1.5), (action, north)


@pytest.mark.parametrize("start,rtl_type,rally", [
    ((0.0, 0.0), 0, None),  # home is the nearest
    ((20.0, 0.0), 0, 1),  # 10 m to rally point 1, 20 m to home
    ((0.0, -10.0), 0, 2),  # 5 m to rally point 2, 10 m to home
    ((-3.0, 0.0), 1, 2),  # RTL_TYPE 1: a rally point, though home is nearer
])
def test_a_return_lands_at_the_nearest_of_home_and_the_rally_points(sitl, take_off, start, rtl_type, rally):
    points = [(30.0, 0.0, 0.0), (0.0, -15.0, 0.0)]
    assert ms.upload(sitl, ms.rally_items(points), mission_type=ms.RALLY) == ACCEPTED
    param(sitl, "RTL_TYPE", rtl_type)
    home = take_off(sitl)
    target = (home[0] + start[0], home[1] + start[1], home[2] - ALT)
    if start != (0.0, 0.0):
        send, _ = fly_out(sitl, home, math.degrees(math.atan2(start[1], start[0])), math.hypot(*start))
        sitl.pump(lambda m: m.get_type() == "LOCAL_POSITION_NED" and math.dist((m.x, m.y, m.z), target) < 0.05,
                  send=send, timeout=30, what="the start")
    mark = len(sitl.log)
    result, texts = sitl.command_long(MAV.MAV_CMD_NAV_RETURN_TO_LAUNCH)
    assert result == MAV.MAV_RESULT_ACCEPTED, texts
    sitl.pump(is_disarmed, timeout=60, what="disarm after the return")
    said = texts_since(sitl, mark)
    told = "RTL: to home" if rally is None else f"RTL: to rally point {rally}"
    assert any(t.startswith(told) for t in said), said
    goal = home[:2] if rally is None else (home[0] + points[rally - 1][0], home[1] + points[rally - 1][1])
    final = sitl.track[-1]
    assert horizontal(final[1:], goal) < 0.1 and abs(final[3] - omnigcs.units.REST_Z) < 0.05, (goal, final)


def test_mavsdk_fence_and_rally_point_a_breach_returns_to_the_rally_point(start_sitl):
    """Classic MAVSDK uploads the geofence as its example geofence.py does
    (a polygon 0.0001 deg around home) with an exclusion circle 5 m south,
    and a rally point 9 m north with mission_raw; GF_ACTION 3 (return).
    (The example's own "no circle", a circle of radius 0, is refused by
    MAVSDK 4.0.5 itself, INVALID_ARGUMENT with nothing sent, against any
    vehicle; so that example cannot run unchanged.)
    Offboard 30 m north breaches the polygon (11.1 m out); the return goes
    to the rally point, the nearer destination, and lands there."""
    from mavsdk_grpc import System
    from mavsdk_grpc.geofence import Circle, FenceType, GeofenceData, Point, Polygon
    from mavsdk_grpc.mission_raw import MissionItem
    from mavsdk_grpc.offboard import PositionNedYaw

    sitl = start_sitl(speed=2.0, links=2)
    port, grpc = sitl.ports[0], omnigcs.sitl.free_port(tcp=True)
    watch = sitl.connect(1, timeout=10.0, verbose=False, log=True)
    lat0, lon0 = omnigcs.units.HOME_LAT * 1e-7, omnigcs.units.HOME_LON * 1e-7
    rally_lat, rally_lon = (v * 1e-7 for v in omnigcs.units.ned_to_latlon(9.0, 0.0))

    async def drain():
        while True:  # the watching link read as the flight goes (its socket buffer is finite)
            watch.poll()
            await asyncio.sleep(0.01)

    async def fly():
        draining = asyncio.create_task(drain())
        drone = System(port=grpc)
        await asyncio.wait_for(drone.connect(system_address=f"udpin://127.0.0.1:{port}"), 20)
        await first(drone.core.connection_state(), lambda s: s.is_connected, 20)
        await first(drone.telemetry.health(), lambda h: h.is_armable, 20)
        d = 0.0001
        polygon = Polygon([Point(lat0 - d, lon0 - d), Point(lat0 + d, lon0 - d), Point(lat0 + d, lon0 + d),
                           Point(lat0 - d, lon0 + d)], FenceType.INCLUSION)
        south = [v * 1e-7 for v in omnigcs.units.ned_to_latlon(-5.0, 0.0)]
        circle = Circle(Point(*south), 2.0, FenceType.EXCLUSION)
        await drone.geofence.upload_geofence(GeofenceData([polygon], [circle]))
        rally = MissionItem(0, MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, MAV.MAV_CMD_NAV_RALLY_POINT, 0, 1, 0, 0, 0, 0,
                            int(round(rally_lat * 1e7)), int(round(rally_lon * 1e7)), 0.0, ms.RALLY)
        await drone.mission_raw.upload_rally_points([rally])
        await drone.param.set_param_int("GF_ACTION", 3)
        await drone.action.arm()
        await drone.action.takeoff()
        await first(drone.telemetry.position_velocity_ned(), lambda p: p.position.down_m < -2.2, 30)
        await drone.offboard.set_position_ned(PositionNedYaw(30.0, 0.0, -2.25, 0.0))
        await drone.offboard.start()
        await first(drone.telemetry.flight_mode(), lambda m: m.name == "RETURN_TO_LAUNCH", 30)
        await first(drone.telemetry.armed(), lambda a: not a, 90)
        draining.cancel()

    asyncio.run(asyncio.wait_for(fly(), 150))
    watch.pump(sim=0.5, timeout=10)
    fence = ms.download(watch, mission_type=ms.FENCE)
    assert [f.command for f in fence] == [MAV.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION] * 4 + [
        MAV.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION], fence
    texts = [m.text for _, m in watch.logged("STATUSTEXT")]
    assert any("geofence breached: outside the inclusion fence" in t for t in texts), texts
    assert any(t.startswith("RTL: to rally point 1") for t in texts), texts
    # The return brakes from 3 m/s at MPC_ACC_HOR (3 m/s^2): 1.5 m plus
    # the lag; measured 1.85 m beyond the polygon.
    top = max(p[1] for p in watch.track)
    assert 11.1 < top < 11.1 + 2.2, top
    final = watch.track[-1]
    assert math.hypot(final[1] - 9.0, final[2]) < 0.15, final
