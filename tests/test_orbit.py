"""MAV_CMD_DO_ORBIT as PX4's Orbit mode flies it (MAVSDK's do_orbit.py,
QGroundControl's "Orbit at location"), measured in vehicle time over the
GCS link: the circle's radius, speed and direction, the yaw behaviours,
ORBIT_EXECUTION_STATUS, NaN keeping what the orbit has, DO_SET_MODE into
ORBIT, and the refusals. The unchanged MAVSDK example itself is flown in
test_client_examples.py."""

import math

import pytest

from omnigcs import MAV, units

CENTRE_NORTH = 6.0  # the circle's centre, m north of the hover
CLIMB = 2.0  # the circle above the hover, m


def orbit_int(link, radius, speed, yaw, centre, alt_amsl, frame=MAV.MAV_FRAME_GLOBAL, orbits=0.0):
    """DO_ORBIT as COMMAND_INT (as MAVSDK and QGroundControl send it)."""
    lat, lon = units.ned_to_latlon(*centre)
    return link.command_int(MAV.MAV_CMD_DO_ORBIT, frame, (radius, speed, yaw, orbits),
                            x=lat, y=lon, z=alt_amsl)


def circling(link, centre, seconds):
    """Positions (t, north, east, down), yaws and ORBIT_EXECUTION_STATUS
    seen over `seconds` of vehicle time."""
    seen = []
    link.pump(sim=seconds, keep=seen)
    track = [(m.time_boot_ms / 1e3, m.x, m.y, m.z, m.vx, m.vy) for m in seen
             if m.get_type() == "LOCAL_POSITION_NED"]
    yaws = [(m.time_boot_ms / 1e3, m.yaw) for m in seen if m.get_type() == "ATTITUDE"]
    status = [m for m in seen if m.get_type() == "ORBIT_EXECUTION_STATUS"]
    return track, yaws, status


def angle_travelled(track, centre):
    """Signed angle swept round the centre, rad (positive clockwise from above)."""
    a = [math.atan2(p[2] - centre[1], p[1] - centre[0]) for p in track]
    return sum(math.remainder(y - x, math.tau) for x, y in zip(a, a[1:]))


def expected_yaw(behaviour, p, centre, clockwise, initial):
    bearing = math.atan2(p[2] - centre[1], p[1] - centre[0])
    return {0: bearing + math.pi, 1: initial,
            3: bearing + (math.pi / 2 if clockwise else -math.pi / 2)}[behaviour]


@pytest.mark.parametrize("radius, speed, behaviour", [
    (4.0, 1.5, 0), (-4.0, 1.5, 0), (4.0, -1.5, 3), (-3.0, 2.0, 3), (5.0, 1.0, 1), (2.5, 1.2, 2),
])
def test_orbit_flies_its_circle_direction_speed_and_yaw(hover, radius, speed, behaviour):
    sitl, home = hover
    here = sitl.position()
    initial_yaw = sitl.recv("ATTITUDE", fresh=True).yaw
    centre = (here.x + CENTRE_NORTH, here.y)
    alt = units.HOME_ALT - here.z + CLIMB  # AMSL
    result, texts = orbit_int(sitl, radius, speed, behaviour, centre, alt)
    assert result == MAV.MAV_RESULT_ACCEPTED, texts
    sitl.wait_until(lambda m: m.get_type() == "HEARTBEAT" and sitl.mode() == "ORBIT", "ORBIT mode")
    # Approach (at most ~4 m at REF_VEL_MAX) and settle, then measure 6 s.
    sitl.pump(sim=6.0)
    track, yaws, status = circling(sitl, centre, 6.0)
    r = [math.hypot(p[1] - centre[0], p[2] - centre[1]) for p in track]
    assert max(abs(x - abs(radius)) for x in r) < 0.05, (min(r), max(r))
    assert max(abs(p[3] - (here.z - CLIMB)) for p in track) < 0.05
    v = [math.hypot(p[4], p[5]) for p in track]
    assert max(abs(x - abs(speed)) for x in v) < 0.05, (min(v), max(v))
    clockwise = (radius > 0) == (speed > 0)
    swept = angle_travelled(track, centre)
    duration = track[-1][0] - track[0][0]
    assert abs(swept - math.copysign(abs(speed) / abs(radius) * duration, 1 if clockwise else -1)) < 0.1, swept
    # The nose as asked (2: uncontrolled, kept where it was).
    for t, yaw in yaws:
        p = min(track, key=lambda q: abs(q[0] - t))
        want = initial_yaw if behaviour == 2 else expected_yaw(behaviour, p, centre, clockwise, initial_yaw)
        assert abs(math.degrees(math.remainder(yaw - want, math.tau))) < 2.0, (t, yaw, want)
    # ORBIT_EXECUTION_STATUS at PX4's 2 Hz: the radius signed as the direction.
    assert 10 <= len(status) <= 14, len(status)
    s = status[-1]
    assert s.radius == pytest.approx(abs(radius) if clockwise else -abs(radius))
    assert s.frame == MAV.MAV_FRAME_GLOBAL and abs(s.z - alt) < 0.01
    north, east = units.latlon_to_ned(s.x, s.y)
    assert math.hypot(north - centre[0], east - centre[1]) < 0.02


def test_nan_keeps_the_orbit_and_set_mode_starts_px4s_own(hover):
    sitl, home = hover
    here = sitl.position()
    centre = (here.x + CENTRE_NORTH, here.y)
    alt = units.HOME_ALT - here.z
    assert orbit_int(sitl, -4.0, 1.0, 0, centre, alt)[0] == MAV.MAV_RESULT_ACCEPTED
    sitl.pump(sim=6.0)
    # A new speed only: NaN radius, yaw, centre (INT32_MAX) and altitude.
    nan = math.nan
    result, texts = sitl.command_int(MAV.MAV_CMD_DO_ORBIT, MAV.MAV_FRAME_GLOBAL, (nan, 2.0, nan, nan),
                                     x=2**31 - 1, y=2**31 - 1, z=nan)
    assert result == MAV.MAV_RESULT_ACCEPTED, texts
    sitl.pump(sim=3.0)
    track, _, status = circling(sitl, centre, 3.0)
    r = [math.hypot(p[1] - centre[0], p[2] - centre[1]) for p in track]
    assert max(abs(x - 4.0) for x in r) < 0.05, (min(r), max(r))
    assert angle_travelled(track, centre) < -1.0, "still counter-clockwise"
    assert max(abs(math.hypot(p[4], p[5]) - 2.0) for p in track) < 0.05
    assert status[-1].radius == -4.0
    # Loiter, then DO_SET_MODE ORBIT: PX4's start, 1 m round a centre 1 m
    # south of where it is, clockwise at 1 m/s.
    sitl.set_mode("LOITER")
    sitl.pump(sim=3.0)
    here = sitl.position()
    sitl.set_mode("ORBIT")
    track, _, status = circling(sitl, (here.x - 1.0, here.y), 8.0)
    late = track[len(track) // 2:]
    r = [math.hypot(p[1] - (here.x - 1.0), p[2] - here.y) for p in late]
    assert max(abs(x - 1.0) for x in r) < 0.05, (min(r), max(r))
    assert angle_travelled(late, (here.x - 1.0, here.y)) > 3.0
    assert status and status[-1].radius == 1.0


def test_orbit_refusals_each_get_one_answer_and_a_reason(sitl, take_off):
    here = sitl.position()
    centre = (here.x + CENTRE_NORTH, here.y)
    alt = units.HOME_ALT + 3.0
    result, texts = orbit_int(sitl, 4.0, 1.0, 0, centre, alt)
    assert result == MAV.MAV_RESULT_TEMPORARILY_REJECTED, texts  # on the ground
    take_off(sitl)
    cases = [
        ((4.0, 10.0, 0, centre, alt), "speed limit"),  # over REF_VEL_MAX
        ((1.0, 2.9, 0, centre, alt), "REF_ACC_MAX"),  # 8.4 m/s^2 centripetal
        ((4.0, 1.0, 7, centre, alt), "yaw behaviour"),
        ((4.0, 1.0, 0, centre, units.HOME_ALT + 0.2), "above ground"),
        ((4.0, math.inf, 0, centre, alt), "not finite"),
    ]
    for args, why in cases:
        result, texts = orbit_int(sitl, *args)
        assert result == MAV.MAV_RESULT_DENIED, (args, texts)
        assert any(why in t for t in texts), (why, texts)
    result, texts = orbit_int(sitl, 4.0, 1.0, 0, centre, alt, orbits=2 * math.pi)
    assert result == MAV.MAV_RESULT_DENIED and any("endless" in t for t in texts), texts
    result, texts = orbit_int(sitl, 4.0, 1.0, 0, centre, alt, frame=MAV.MAV_FRAME_LOCAL_NED)
    assert result == MAV.MAV_RESULT_DENIED and any("frame" in t for t in texts), texts
    assert sitl.mode() == "LOITER", "nothing refused changed the mode"
    # Lowering the speed limit under the orbit's is refused while orbiting.
    assert orbit_int(sitl, 4.0, 2.0, 0, centre, alt)[0] == MAV.MAV_RESULT_ACCEPTED
    result, texts = sitl.command_long(MAV.MAV_CMD_DO_CHANGE_SPEED, 1, 1.0, -1)
    assert result == MAV.MAV_RESULT_DENIED and any("orbit" in t for t in texts), texts
