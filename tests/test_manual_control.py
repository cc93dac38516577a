"""MANUAL_CONTROL in POSCTL, as PX4's position mode flies sticks, measured
in vehicle time: forward and right along the heading at up to REF_VEL_MAX,
the throttle about its centre a climb (MPC_Z_VEL_MAX_UP) or descent,
never lower than 0.5 m above home; the yaw stick a yaw rate (MPC_MAN_Y_MAX); centred sticks
stop and hold; the extension axes s and t the body's pitch and roll (up to
MPC_MAN_TILT_MAX); sticks lost for COM_RC_LOSS_T: NAV_RCL_ACT (return);
out-of-range sticks refused with a text. MAVSDK's own manual_control.py is
flown in test_client_examples.py."""

import math

from omnigcs import MAV


def sticks(link, x=0, y=0, z=500, r=0, s=None, t=None):
    """A MANUAL_CONTROL sender for pump(send=...): axes as MAVLink sends them."""
    ext = (1 if s is not None else 0) | (2 if t is not None else 0)

    def send(_t):
        link.mav.manual_control_send(1, x, y, z, r, 0, 0, ext, s or 0, t or 0)
    return send


def flown(link, seconds, send):
    seen = []
    link.pump(sim=seconds, send=send, rate=20, keep=seen)
    pos = [m for m in seen if m.get_type() == "LOCAL_POSITION_NED"]
    att = [m for m in seen if m.get_type() == "ATTITUDE"]
    return pos, att


def test_sticks_fly_posctl_as_px4s_position_mode(hover):
    sitl, home = hover
    # The sticks are sent paced in wall time: a host that stalls the sender
    # for 0.1 s (0.5 s of the vehicle's at --speed 5) must not end the test
    # in a stick-loss return; the loss itself is the next test's.
    assert sitl.param_set("COM_RC_LOSS_T", 5.0)[0] == 5.0
    centred = sticks(sitl)
    sitl.pump(sim=0.5, send=centred, rate=20)
    sitl.set_mode("POSCTL", send=centred)
    start_yaw = sitl.recv("ATTITUDE", fresh=True).yaw
    # Full forward for 3 s: 3 m/s along the heading, altitude held.
    pos, _ = flown(sitl, 3.0, sticks(sitl, x=1000))
    late = pos[len(pos) // 2:]
    for m in late:
        assert abs(m.vx - 3.0 * math.cos(start_yaw)) < 0.1 and abs(m.vy - 3.0 * math.sin(start_yaw)) < 0.1, m
        assert abs(m.z - (home[2] - 2.0)) < 0.05, m.z
    # Centred: it stops and holds where it came to rest.
    pos, _ = flown(sitl, 4.0, centred)
    rest = pos[-1]
    assert math.hypot(rest.vx, rest.vy) < 0.02
    assert max(math.hypot(m.x - rest.x, m.y - rest.y) for m in pos[len(pos) * 3 // 4:]) < 0.02
    # Full yaw stick for 2 s: MPC_MAN_Y_MAX (set to 45 deg/s here; PX4's
    # 150 by default), clockwise, in place; the turn starts and stops at
    # REF_MAN_ANGACC (3 rad/s^2), so it lags by as much as it overshoots.
    assert sitl.param_set("MPC_MAN_Y_MAX", 45.0)[0] == 45.0
    before = sitl.recv("ATTITUDE", fresh=True).yaw
    pos, att = flown(sitl, 2.0, sticks(sitl, r=1000))
    turned = math.degrees(sum(math.remainder(b.yaw - a.yaw, math.tau) for a, b in zip(att, att[1:])))
    assert 80.0 < turned < 95.0, turned
    assert max(math.hypot(m.x - rest.x, m.y - rest.y) for m in pos) < 0.05
    # Now "right" is the new heading's right: full right for 2 s.
    heading = sitl.recv("ATTITUDE", fresh=True).yaw
    assert abs(math.degrees(math.remainder(heading - before, math.tau)) - 90.0) < 5.0
    pos, _ = flown(sitl, 2.0, sticks(sitl, y=1000))
    m = pos[-1]
    assert abs(m.vx - 3.0 * math.cos(heading + math.pi / 2)) < 0.15, m
    assert abs(m.vy - 3.0 * math.sin(heading + math.pi / 2)) < 0.15, m
    # Full throttle: 3 m/s up; extension axes: pitch 35 deg, roll -17.5 deg
    # (half, past the dead zone: 0.55 -> 0.5), flown while climbing.
    pos, att = flown(sitl, 2.0, sticks(sitl, z=1000, s=1000, t=-550))
    assert abs(pos[-1].vz + 3.0) < 0.1, pos[-1].vz
    a = att[-1]
    assert abs(math.degrees(a.pitch) - 35.0) < 1.0 and abs(math.degrees(a.roll) + 17.5) < 1.0, a
    # Zero throttle for long: down to the floor 0.5 m above home's height
    # (FLOOR_CLEARANCE), not onto the ground.
    floor = home[2] - 0.5
    pos, _ = flown(sitl, 12.0, sticks(sitl, z=0))
    assert max(m.z for m in pos) < floor + 0.15, max(m.z for m in pos)
    assert abs(pos[-1].z - floor) < 0.05 and abs(pos[-1].vz) < 0.05, pos[-1]


def test_lost_sticks_return_and_bad_sticks_are_refused(hover):
    sitl, home = hover
    sitl.pump(sim=0.5, send=sticks(sitl), rate=20)
    sitl.set_mode("POSCTL", send=sticks(sitl))
    flown(sitl, 1.0, sticks(sitl, x=400))
    # x 2000 is out of range: refused (one text), never flown.
    start = len(sitl.texts)
    pos, _ = flown(sitl, 1.0, sticks(sitl, x=2000))
    refusals = [t for t in sitl.texts[start:] if "manual control refused" in t]
    assert len(refusals) == 1 and "x 2000" in refusals[0], sitl.texts[start:]
    # Those refused are no input: after COM_RC_LOSS_T (0.5 s) without
    # valid sticks, NAV_RCL_ACT (2: return) flies (the text comes at once,
    # the 1 Hz heartbeat within a second).
    assert any("manual control lost" in t for t in sitl.texts[start:]), sitl.texts[start:]
    sitl.wait_until(lambda m: m.get_type() == "HEARTBEAT" and sitl.mode() == "RTL", "AUTO.RTL", timeout=5)
    assert max(math.hypot(m.vx, m.vy) for m in pos) < 1.5
