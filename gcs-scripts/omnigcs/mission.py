"""Mission items and the upload / download protocol."""

import math

from . import units
from .link import MAV, GcsError, Timeout, enum_name

GLOBAL_FRAMES = {MAV.MAV_FRAME_GLOBAL, MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV.MAV_FRAME_GLOBAL_INT,
                 MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT,
                 MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT}


MISSION, FENCE, RALLY = MAV.MAV_MISSION_TYPE_MISSION, MAV.MAV_MISSION_TYPE_FENCE, MAV.MAV_MISSION_TYPE_RALLY


def item(seq, command, frame=MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, params=(0, 0, 0, 0), x=0.0, y=0.0, z=0.0,
         autocontinue=1, mission_type=MISSION):
    """A MISSION_ITEM_INT of a list (MISSION, FENCE or RALLY). Global
    frames: x, y = lat, lon in degrees; local NED (frame 1): x, y in m (sent
    as int 1e-4 m); others: x, y as given."""
    if frame in GLOBAL_FRAMES:
        xi, yi = int(round(x * 1e7)), int(round(y * 1e7))
    elif frame == MAV.MAV_FRAME_LOCAL_NED:
        xi, yi = int(round(x * 1e4)), int(round(y * 1e4))
    else:
        xi, yi = int(round(x)), int(round(y))
    p = [math.nan if v is None else float(v) for v in params]
    return MAV.MAVLink_mission_item_int_message(1, 1, seq, frame, command, 0, autocontinue, *p, xi, yi,
                                                float(z), mission_type)


def item_ned(seq, command, north=0.0, east=0.0, alt=0.0, params=(0, 0, 0, 0), mission_type=MISSION):
    """A MISSION_ITEM_INT in frame 6 (global, altitude above home) at
    (north, east) m from home, `alt` m above it."""
    lat, lon = units.ned_to_latlon(north, east)
    return item(seq, command, params=params, x=lat * 1e-7, y=lon * 1e-7, z=alt, mission_type=mission_type)


def _latlon(point, global_):
    """(lat, lon) in degrees of a point given in degrees (global_) or as
    (north, east) m from home."""
    if global_:
        return float(point[0]), float(point[1])
    lat, lon = units.ned_to_latlon(point[0], point[1])
    return lat * 1e-7, lon * 1e-7


def fence_items(polygons=(), circles=(), global_=False):
    """A geofence as FENCE items: polygons [(inclusion, [vertex, ...])],
    then circles [(inclusion, centre, radius m)]; points are (north, east)
    m from home, or (lat, lon) degrees if `global_`."""
    items = []

    def add(cmd, point, param1):
        lat, lon = _latlon(point, global_)
        items.append(item(len(items), cmd, MAV.MAV_FRAME_GLOBAL, (param1, 0, 0, 0), lat, lon, mission_type=FENCE))

    for inclusion, vertices in polygons:
        cmd = (MAV.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION if inclusion
               else MAV.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION)
        for v in vertices:
            add(cmd, v, len(vertices))
    for inclusion, centre, radius in circles:
        add(MAV.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION if inclusion else MAV.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
            centre, radius)
    return items


def rally_items(points, global_=False):
    """Rally points [(north, east, alt above home)] (m; (lat, lon, alt) with
    degrees if `global_`) as RALLY items, altitude relative to home."""
    items = []
    for k, p in enumerate(points):
        lat, lon = _latlon(p, global_)
        items.append(item(k, MAV.MAV_CMD_NAV_RALLY_POINT, x=lat, y=lon, z=p[2], mission_type=RALLY))
    return items


def waypoint_mission(points, acceptance=0.0):
    """[(north, east, alt above home m)] -> TAKEOFF, WAYPOINTs (acceptance
    radius m, 0: the vehicle's), LAND at the last one (frame 6)."""
    if not points:
        raise GcsError("empty waypoint list")
    nan = math.nan
    items = [item_ned(0, MAV.MAV_CMD_NAV_TAKEOFF, alt=points[0][2], params=(0, 0, 0, nan))]
    for n, e, alt in points:
        items.append(item_ned(len(items), MAV.MAV_CMD_NAV_WAYPOINT, n, e, alt, params=(0, acceptance, 0, nan)))
    items.append(item_ned(len(items), MAV.MAV_CMD_NAV_LAND, points[-1][0], points[-1][1], params=(0, 0, 0, nan)))
    return items


def parse_waypoints(text):
    """'2,0,2;2,2,2' -> [(2.0, 0.0, 2.0), (2.0, 2.0, 2.0)]."""
    points = []
    for k, part in enumerate(p for p in text.split(";") if p.strip()):
        try:
            n, e, a = (float(v) for v in part.split(","))
        except ValueError:
            raise GcsError(f"waypoint {k + 1} {part!r}: expected north,east,alt in m") from None
        points.append((n, e, a))
    return points


def qgc_plan_items(plan):
    """MISSION_ITEM_INTs of a QGroundControl .plan (parsed JSON)."""
    try:
        raw = plan["mission"]["items"]
    except (KeyError, TypeError):
        raise GcsError("not a QGroundControl plan: no mission.items") from None
    items = []
    for k, it in enumerate(raw):
        kind = it.get("type")
        if kind != "SimpleItem":
            raise GcsError(f"plan item {k + 1}: {kind} items (survey, corridor, ...) are not supported; "
                           "only SimpleItem")
        params = list(it.get("params", [])) + [0] * 7
        frame, cmd = int(it["frame"]), int(it["command"])
        items.append(item(len(items), cmd, frame, params[:4], params[4] or 0.0, params[5] or 0.0,
                          params[6] or 0.0, int(it.get("autoContinue", True))))
    if not items:
        raise GcsError("the plan has no mission items")
    return items


def qgc_plan_fence(plan):
    """The FENCE items of a QGroundControl .plan's geoFence (none if it has none)."""
    fence = plan.get("geoFence") or {}
    try:
        polygons = [(bool(p.get("inclusion", True)), p["polygon"]) for p in fence.get("polygons", [])]
        circles = [(bool(c.get("inclusion", True)), c["circle"]["center"], float(c["circle"]["radius"]))
                   for c in fence.get("circles", [])]
    except (KeyError, TypeError, ValueError) as e:
        raise GcsError(f"plan geoFence: malformed ({e!r})") from None
    return fence_items(polygons, circles, global_=True)


def qgc_plan_rally(plan):
    """The RALLY items of a QGroundControl .plan's rallyPoints (lat, lon,
    altitude above home; none if it has none)."""
    points = (plan.get("rallyPoints") or {}).get("points", [])
    if not all(isinstance(p, list) and len(p) == 3 for p in points):
        raise GcsError("plan rallyPoints: each point must be [lat, lon, alt]")
    return rally_items(points, global_=True)


def upload(link, items, timeout=None, mission_type=MISSION):
    """Runs the upload protocol for a list; returns the MISSION_ACK type
    (MAV_MISSION_RESULT). Every answer must name the list."""
    link.mav.mission_count_send(link.target_system, link.target_component, len(items), mission_type)
    while True:
        msg = link.recv(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], timeout,
                        what="MISSION_REQUEST or MISSION_ACK during upload")
        if msg.mission_type != mission_type:
            raise GcsError(f"{msg.get_type()} for list {msg.mission_type}, not {mission_type}")
        if msg.get_type() == "MISSION_ACK":
            return msg.type
        if not 0 <= msg.seq < len(items):
            raise GcsError(f"vehicle asked for item {msg.seq} of {len(items)}")
        link.mav.send(items[msg.seq])


def upload_or_fail(link, items, timeout=None, mission_type=MISSION):
    result = upload(link, items, timeout, mission_type)
    if result != MAV.MAV_MISSION_ACCEPTED:
        name = {MISSION: "mission", FENCE: "geofence", RALLY: "rally points"}.get(mission_type, "list")
        raise GcsError(f"{name} refused: {enum_name('MAV_MISSION_RESULT', result)}")


def download(link, timeout=None, mission_type=MISSION):
    """The vehicle's list (the mission by default) as MISSION_ITEM_INTs."""
    link.mav.mission_request_list_send(link.target_system, link.target_component, mission_type)
    count = link.recv("MISSION_COUNT", timeout, cond=lambda m: m.mission_type == mission_type).count
    got = []
    for seq in range(count):
        link.mav.mission_request_int_send(link.target_system, link.target_component, seq, mission_type)
        got.append(link.recv("MISSION_ITEM_INT", timeout,
                             cond=lambda m, s=seq: m.seq == s and m.mission_type == mission_type,
                             what=f"MISSION_ITEM_INT {seq}"))
    link.mav.mission_ack_send(link.target_system, link.target_component, MAV.MAV_MISSION_ACCEPTED, mission_type)
    return got


def clear(link, timeout=None, mission_type=MISSION):
    """Clears a list of the vehicle's (the mission by default; ALL: every
    list); returns the MISSION_ACK type (MAV_MISSION_RESULT)."""
    link.mav.mission_clear_all_send(link.target_system, link.target_component, mission_type)
    return link.recv("MISSION_ACK", timeout, cond=lambda m: m.mission_type == mission_type).type


__all__ = ["MISSION", "FENCE", "RALLY", "item", "item_ned", "fence_items", "rally_items", "qgc_plan_fence", "qgc_plan_rally", "waypoint_mission", "parse_waypoints", "qgc_plan_items", "upload", "upload_or_fail",
           "download", "clear", "Timeout"]
