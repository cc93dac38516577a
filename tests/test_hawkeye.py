"""System test: `run --hawkeye` feeds PX4's 3-D viewer as PX4 does:
HIL_STATE_QUATERNION and GLOBAL_POSITION_INT at 50 Hz (vehicle time),
HEARTBEAT and HOME_POSITION, to 127.0.0.1:19410, and nothing else; the
feed's state is the telemetry's (LOCAL_POSITION_NED, ATTITUDE_QUATERNION
of the same instant) while the vehicle takes off and turns."""

import collections
import math
import socket

import pytest

import omnigcs
from conftest import fly_to_hover
from omnigcs import MAV

PORT = 19410


@pytest.fixture
def viewer():
    """A pymavlink link listening where the feed goes (fails if taken)."""
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind(("127.0.0.1", PORT))
    except OSError as e:
        pytest.fail(f"127.0.0.1:{PORT} is taken, the viewer feed cannot be received: {e}")
    m = omnigcs.mavutil.mavlink_connection(f"udpin:127.0.0.1:{PORT}")
    yield m
    m.close()


def test_the_viewer_feed_is_the_state_at_50_hz(start_sitl, viewer):
    sitl = start_sitl("--hawkeye")
    v = sitl.connect(timeout=5.0, verbose=False, log=True)
    fly_to_hover(v)
    v.pump(sim=1.0)
    # What queued while nobody read (the socket's buffer may have dropped some) goes.
    while viewer.recv_match(blocking=False) is not None:
        pass
    feed = collections.defaultdict(list)
    q = omnigcs.units.quat_from_euler(0.3, 0.0, 1.0)
    here = v.position()
    pos_mask = 0b110111111000  # position only

    def send(t):
        # Hold here, turned to roll 0.3, yaw 1 rad (offboard); read the feed meanwhile.
        v.m.mav.set_position_target_local_ned_send(0, 1, 1, MAV.MAV_FRAME_LOCAL_NED, pos_mask,
                                                   here.x, here.y, here.z, 0, 0, 0, 0, 0, 0, 0, 0)
        v.m.mav.set_attitude_target_send(0, 1, 1, 0b01000111, q, 0, 0, 0, 0)  # attitude only
        while (m := viewer.recv_match(blocking=False)) is not None:
            feed[m.get_type()].append(m)

    v.pump(sim=0.3, send=send)
    result, _ = v.command_long(MAV.MAV_CMD_DO_SET_MODE, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 6, 0, send=send)
    assert result == MAV.MAV_RESULT_ACCEPTED
    v.pump(sim=3.0, send=send)
    kinds = set(feed) - {"BAD_DATA"}
    assert kinds == {"HIL_STATE_QUATERNION", "GLOBAL_POSITION_INT", "HEARTBEAT", "HOME_POSITION"}, kinds
    hil = feed["HIL_STATE_QUATERNION"]
    ts = [m.time_usec for m in hil]
    steps = {b - a for a, b in zip(ts, ts[1:])}
    assert steps == {20_000}, f"50 Hz in vehicle time: steps {sorted(steps)[:5]}"
    assert all(m.get_srcSystem() == 1 for m in hil)
    # The same instants' telemetry on the GCS link.
    local = {m.time_boot_ms: m for _, m in v.log if m.get_type() == "LOCAL_POSITION_NED"}
    quats = {m.time_boot_ms: m for _, m in v.log if m.get_type() == "ATTITUDE_QUATERNION"}
    matched = 0
    for m in hil:
        ms = m.time_usec // 1000
        if ms in local and ms in quats:
            matched += 1
            p, aq = local[ms], quats[ms]
            north, east = omnigcs.units.latlon_to_ned(m.lat, m.lon)
            assert abs(north - p.x) < 0.02 and abs(east - p.y) < 0.02, (ms, north, east, p)
            assert abs((m.vx - p.vx * 100)) <= 1 and abs(m.vz - p.vz * 100) <= 1
            assert list(m.attitude_quaternion) == pytest.approx([aq.q1, aq.q2, aq.q3, aq.q4], abs=1e-6)
            assert (m.rollspeed, m.yawspeed) == pytest.approx((aq.rollspeed, aq.yawspeed), abs=1e-6)
    assert matched >= 10, matched
    home = feed["HOME_POSITION"][-1]
    alts = [m.alt for m in feed["GLOBAL_POSITION_INT"]]
    assert max(alts) - home.altitude > 1500, "2 m above home, in mm"
    last = hil[-1].attitude_quaternion
    turned = 2 * math.acos(min(1.0, abs(sum(a * b for a, b in zip(last, q)))))
    assert turned < 0.05, f"the feed shows it turned to roll 0.3, yaw 1: {turned:.3f} rad away"
