"""System tests: the failsafes of `omni-sitl run`, end to end over MAVLink
(real UDP, real pymavlink, a real SITL process per test).

Offboard loss, ground-link loss, geofence breach and a rotor failed by
MAV_CMD_INJECT_FAILURE during a mission. The omnigcs.Link logs everything
the SITL sends, in arrival order, each message with the simulation time of
the newest stamped message before it. Every time that matters is the
vehicle's own (time_boot_ms, TIMESYNC tc1), never the wall clock; every wait
has a wall-clock timeout. A STATUSTEXT carries no time stamp, so its time is
bracketed by the stamped telemetry either side of it: the SITL sends, each
tick, first the replies to what it received, then the controller's events,
then the telemetry due, all in order on loopback UDP.
"""

import math

import pytest

import omnigcs
from omnigcs import MAV, mode_of

POS_MASK = 0b0000_1111_1111_1000 | (1 << 10) | (1 << 11)  # position only, no yaw
GROUND_Z = omnigcs.units.REST_Z  # LOCAL_POSITION_NED z of the vehicle sitting on the ground
ALT = 2.0  # takeoff altitude above home (MIS_TAKEOFF_ALT default)


def horizontal(a, b):
    return math.hypot(a[0] - b[0], a[1] - b[1])


def param(link, name, value=None):
    """Sets (when value is given) or reads a parameter; returns the value
    the vehicle echoes."""
    if value is None:
        return link.param_get(name)
    now, refused = link.param_set(name, value)
    assert refused is None and now == pytest.approx(value), (name, now, refused)
    return now


def interval(link, msg_id, hz):
    result, _ = link.command_long(MAV.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz)
    assert result == MAV.MAV_RESULT_ACCEPTED


def setpoint(link, x, y, z):
    link.mav.set_position_target_local_ned_send(0, 1, 1, MAV.MAV_FRAME_LOCAL_NED, POS_MASK,
                                                x, y, z, 0, 0, 0, 0, 0, 0, 0, 0)


def is_disarmed(m):
    return m.get_type() == "HEARTBEAT" and not m.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED


def on_the_ground(link):
    """Disarmed and landed, as the newest HEARTBEAT and EXTENDED_SYS_STATE say."""
    return not link.armed() and link.latest["EXTENDED_SYS_STATE"].landed_state == MAV.MAV_LANDED_STATE_ON_GROUND


def texts_since(link, after):
    return [m.text for _, m in link.logged("STATUSTEXT", after)]


def text_index(link, needle, after):
    """Log index of the first STATUSTEXT containing needle."""
    return link.find("STATUSTEXT", lambda m: needle in m.text, after)


def fly_offboard_to(link, target, settle=0.05, timeout=15):
    """Streams a position setpoint, enters OFFBOARD, streams until the
    vehicle is within `settle` m of it (and slow)."""
    send = lambda t: setpoint(link, *target)  # noqa: E731
    link.pump(sim=0.3, send=send, timeout=20)
    assert link.set_mode("OFFBOARD", send=send) == MAV.MAV_RESULT_ACCEPTED
    link.pump(lambda m: m.get_type() == "HEARTBEAT" and mode_of(m) == "OFFBOARD", send=send, timeout=5,
              what="OFFBOARD")

    def there(m):
        if m.get_type() != "LOCAL_POSITION_NED":
            return False
        return math.dist((m.x, m.y, m.z), target) < settle and math.hypot(m.vx, m.vy, m.vz) < 0.05

    t0, mark = link.t, len(link.log)
    try:
        link.pump(there, send=send, timeout=timeout, what=f"arrival at {target}")
    except omnigcs.Timeout as e:
        last = link.latest.get("LOCAL_POSITION_NED")
        modes = sorted({mode for _, mode, _ in link.heartbeats(t0)})
        raise AssertionError(f"{e}: from t {t0} to {link.t}, last {last}, modes {modes}, "
                             f"texts {texts_since(link, mark)}") from e
    print(f"arrived at {target} after {link.t - t0:.3f} s (vehicle time)")
    return send


def said_when_lost(link, needle, mark, expected):
    """(log index, lb, la) of the first STATUSTEXT containing needle from
    log index mark on, its time bracketed in [lb, la] and asserted to be
    when the loss was due. The check is
    `age > limit` each 1 ms tick: the failsafe tick is the last message's
    tick + limit + 1 tick (the message is stamped with the previous tick's
    time, so +-1 tick); the bracket adds the 5 ms between positions. So: the
    bracket lies within [-6 ms, +7 ms] of the last message's time + limit."""
    lost = text_index(link, needle, mark)
    assert lost is not None, texts_since(link, mark)
    lb, la = link.when(lost)
    print(f"{needle}: said in [{lb:.3f}, {la:.3f}], expected {expected:.3f}")
    assert expected - 0.006 <= lb <= la <= expected + 0.007, (lb, la, expected)
    return lost, lb, la


@pytest.fixture
def realtime_sitl(start_sitl):
    """A Link to a SITL of its own at real time. The tests that stream
    setpoints up to a loss failsafe fly at speed 1: at the fixtures' speed 5,
    COM_OF_LOSS_T's 0.5 s is 0.1 s of wall time, and a client stalled that
    long on a loaded host is a real loss (it happened once in CI: the vehicle
    held and landed short of the setpoint the test waited for)."""
    return start_sitl(speed=1).connect(timeout=5.0, verbose=False, log=True)


def test_offboard_loss_holds_then_lands(realtime_sitl, take_off):
    sitl = realtime_sitl
    loss_t = param(sitl, "COM_OF_LOSS_T")
    hold_t = param(sitl, "COM_OBL_HOLD_T")
    assert (loss_t, hold_t) == (0.5, 5.0), "the PX4-like defaults"
    # 200 Hz positions: brackets a STATUSTEXT's time to 5 ms.
    interval(sitl, MAV.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 200)
    home = take_off(sitl)
    target = (home[0] + 1.0, home[1] + 0.5, home[2] - ALT)
    fly_offboard_to(sitl, target)
    # The last setpoint, and with it a TIMESYNC: the reply stamps that tick.
    sp = MAV.MAVLink_set_position_target_local_ned_message(0, 1, 1, MAV.MAV_FRAME_LOCAL_NED, POS_MASK,
                                                           *target, 0, 0, 0, 0, 0, 0, 0, 0)
    t_last = sitl.send_timed(sp)
    mark = len(sitl.log)
    sitl.pump(is_disarmed, timeout=30, what="disarm after the failsafe land")
    sitl.recv("EXTENDED_SYS_STATE", 5)
    print("texts:", texts_since(sitl, mark))

    print(f"offboard lost: t_last {t_last:.3f}")
    lost, lb, la = said_when_lost(sitl, "offboard setpoints lost", mark, t_last + loss_t)
    # It holds where it was, to 0.2 m (measured: a few mm; it had settled
    # on the setpoint, and the hold takes the reference there).
    landing = text_index(sitl, "still lost, landing", lost)
    assert landing is not None, texts_since(sitl, mark)
    hb, ha = sitl.when(landing)
    held = sitl.between(la, hb)
    assert held and held[-1][0] - held[0][0] > hold_t - 0.05
    worst = max(math.dist(p[1:], target) for p in held)
    print(f"hold: largest distance from the last setpoint {worst:.4f} m over {held[-1][0] - held[0][0]:.2f} s")
    assert worst < 0.2, worst
    # After COM_OBL_HOLD_T of holding, it lands (the same brackets, on both ends).
    print(f"landing said in [{hb:.3f}, {ha:.3f}], expected {lb:.3f}..{la:.3f} + {hold_t}")
    assert lb + hold_t - 0.002 <= ha and hb <= la + hold_t + 0.002, (hb, ha, lb, la)
    modes = [mode for t, mode, armed in sitl.heartbeats(ha)]
    assert "LAND" in modes, modes
    # Straight down, touchdown, disarmed, on the ground.
    final = sitl.track[-1]
    print(f"touchdown at {final[1:]}, {horizontal(final[1:], target):.4f} m from the hold point")
    assert horizontal(final[1:], target) < 0.1 and abs(final[3] - GROUND_Z) < 0.05, final
    assert on_the_ground(sitl)
    # The hold in between is PX4's Hold (AUTO.LOITER): POSCTL needs manual
    # control, which this SITL has not.
    hold_modes = [mode for t, mode, armed in sitl.heartbeats(la, hb)]
    print("modes while holding:", hold_modes)
    assert hold_modes and all(mode == "LOITER" for mode in hold_modes), f"held in {hold_modes}, not AUTO.LOITER"


def test_ground_link_loss_returns_home_and_lands(realtime_sitl, take_off):
    sitl = realtime_sitl
    param(sitl, "NAV_DLL_ACT", 2)  # 0 none, 1 hold, 2 return, 3 land
    dl_t = param(sitl, "COM_DL_LOSS_T", 3.0)
    rtl_alt = param(sitl, "RTL_RETURN_ALT")
    interval(sitl, MAV.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 200)
    home = take_off(sitl)
    away = (home[0] + 5.0, home[1], home[2] - ALT)
    send = fly_offboard_to(sitl, away)
    # Hold there (AUTO.LOITER), so that no offboard loss comes first.
    assert sitl.set_mode("LOITER", send=send) == MAV.MAV_RESULT_ACCEPTED
    sitl.pump(lambda m: m.get_type() == "HEARTBEAT" and mode_of(m) == "LOITER", timeout=5, what="AUTO.LOITER")
    # Silence: the last thing sent is a TIMESYNC, then nothing at all.
    t_last = sitl.send_timed()
    seq = sitl.mav.seq
    mark = len(sitl.log)
    sitl.pump(is_disarmed, timeout=40, what="disarm after the return")
    sitl.recv("EXTENDED_SYS_STATE", 5)
    assert sitl.mav.seq == seq, "the client sent nothing"
    said = texts_since(sitl, mark)
    print("texts:", said)

    # `silent > COM_DL_LOSS_T` checked each tick, link last heard at the
    # tick before the TIMESYNC's reply: the same [-6 ms, +7 ms] as offboard.
    print(f"link lost: t_last {t_last:.3f}")
    lost, lb, la = said_when_lost(sitl, "ground link lost", mark, t_last + dl_t)
    # Before that, it held where it was sent.
    held = sitl.between(t_last, lb)
    worst = max(math.dist(p[1:], away) for p in held)
    print(f"held before the loss within {worst:.4f} m of {away}")
    assert worst < 0.1
    action = text_index(sitl, "link loss", lost)
    assert action is not None and "Rtl" in sitl.log[action][1].text, said
    hbs = sitl.heartbeats(la)
    assert hbs and hbs[0][1] == "RTL", hbs
    # The return: straight up to RTL_RETURN_ALT, over home at that height,
    # then down. Measured: it climbs within a few mm of the vertical and
    # turns home once within the RTL's 0.3 m acceptance of the return
    # altitude (measured lowest 4.707 m of 5 m: at the turn, still climbing)
    # and never sinks on the way; margins 0.1 m and 0.35 m.
    back = sitl.between(la)
    top = max(home[2] - p[3] for p in back)
    t_top = next(p[0] for p in back if home[2] - p[3] > rtl_alt - 0.3)
    climb_off = max(horizontal(p[1:], away) for p in back if p[0] <= t_top)
    transit = [p for p in back if p[0] > t_top and horizontal(p[1:], home) > 0.3]
    low = min(home[2] - p[3] for p in transit)
    print(f"return: climb {climb_off:.4f} m off the vertical, highest {top:.3f} m above home, "
          f"lowest {low:.3f} m while more than 0.3 m from home")
    assert abs(top - rtl_alt) < 0.15, top
    assert climb_off < 0.1, climb_off
    assert low > rtl_alt - 0.35, low
    final = sitl.track[-1]
    print(f"touchdown {horizontal(final[1:], home):.4f} m from home, after {final[0] - la:.2f} s")
    assert horizontal(final[1:], home) < 0.1 and abs(final[3] - GROUND_Z) < 0.05, final
    assert on_the_ground(sitl)
    assert "landed" in said and "disarmed after landing" in said
    # Talking again: the link is back, and says so.
    sitl.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    sitl.recv("STATUSTEXT", 5, cond=lambda m: "regained" in m.text, what="link regained")


def test_ground_link_silence_does_nothing_by_default(hover):
    sitl, home = hover
    assert param(sitl, "NAV_DLL_ACT") == 0
    dl_t = param(sitl, "COM_DL_LOSS_T")
    assert dl_t == 10.0
    sitl.pump(sim=1.0, timeout=20)
    t_last = sitl.send_timed()
    seq = sitl.mav.seq
    mark = len(sitl.log)
    sitl.pump(sim=dl_t + 5.0, timeout=30)
    assert sitl.mav.seq == seq, "the client sent nothing"
    said = texts_since(sitl, mark)
    print("texts:", said, f"silent for {sitl.t - t_last:.2f} s")
    assert sitl.t - t_last > dl_t + 4.9
    assert said == [], said
    hbs = sitl.heartbeats(t_last)
    assert len(hbs) >= dl_t and all(mode == "LOITER" and armed for _, mode, armed in hbs), hbs
    hover_at = (home[0], home[1], home[2] - ALT)
    worst = max(math.dist(p[1:], hover_at) for p in sitl.between(t_last))
    print(f"held within {worst:.4f} m")
    assert worst < 0.05
    assert sitl.latest["EXTENDED_SYS_STATE"].landed_state == MAV.MAV_LANDED_STATE_IN_AIR
    # Nothing was lost, so nothing is regained.
    mark = len(sitl.log)
    sitl.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    sitl.pump(sim=1.0, timeout=20)
    assert texts_since(sitl, mark) == []


def test_geofence_breach_returns_home(sitl, take_off):
    fence = param(sitl, "GF_MAX_HOR_DIST", 5.0)
    param(sitl, "GF_ACTION", 3)  # 0 none, 1 warn, 2 hold, 3 return, 5 land
    rtl_alt = param(sitl, "RTL_RETURN_ALT")
    interval(sitl, MAV.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 200)
    home = take_off(sitl)
    beyond = (home[0] + 10.0, home[1], home[2] - ALT)
    send = lambda t: setpoint(sitl, *beyond)  # noqa: E731
    sitl.pump(sim=0.3, send=send, timeout=20)
    assert sitl.set_mode("OFFBOARD", send=send) == MAV.MAV_RESULT_ACCEPTED
    mark = len(sitl.log)
    # The client goes on streaming its setpoint 10 m out all along: the
    # return must not give way to it.
    sitl.pump(is_disarmed, send=send, timeout=40, what="disarm after the return")
    sitl.pump(lambda m: m.get_type() == "EXTENDED_SYS_STATE", send=send, timeout=5, what="EXTENDED_SYS_STATE")
    said = texts_since(sitl, mark)
    print("texts:", said)
    breach = text_index(sitl, "geofence breached", mark)
    assert breach is not None, said
    bb, ba = sitl.when(breach)
    action = text_index(sitl, "failsafe (geofence)", breach)
    assert action is not None and "Rtl" in sitl.log[action][1].text, said
    # Breached as it crossed the fence: the positions either side of the
    # STATUSTEXT are at the fence, to what 5 ms of flight at 3 m/s covers.
    at = [horizontal(p[1:], home) for p in sitl.track if p[0] in (bb, ba)]
    print(f"breach said in [{bb:.3f}, {ba:.3f}] at {at} m from home")
    assert all(fence - 0.05 < d < fence + 0.05 for d in at), at
    hbs = sitl.heartbeats(ba)
    assert hbs and hbs[0][1] == "RTL", hbs
    assert all(mode != "OFFBOARD" for _, mode, _ in hbs), hbs
    # The overshoot: it crosses at the cruise speed REF_VEL_MAX (3 m/s) and
    # the return first holds where the breach was seen, so the reference
    # brakes at the return's MPC_ACC_HOR (3 m/s^2, as PX4's): 1.5 m, plus
    # the tracking lag. Measured 1.82 m beyond the fence (1.09 when returns
    # braked at REF_ACC_MAX, 6 m/s^2); asserted < 2.2 m.
    far = max(horizontal(p[1:], home) for p in sitl.track)
    print(f"farthest {far:.3f} m from home, {far - fence:.3f} m beyond the fence")
    assert fence < far < fence + 2.2, far
    top = max(home[2] - p[3] for p in sitl.between(ba))
    assert abs(top - rtl_alt) < 0.15, top
    final = sitl.track[-1]
    print(f"touchdown {horizontal(final[1:], home):.4f} m from home, {final[0] - ba:.2f} s after the breach")
    assert horizontal(final[1:], home) < 0.1 and abs(final[3] - GROUND_Z) < 0.05, final
    assert on_the_ground(sitl)


def interpolate(track, t):
    """The tracked position at time t, linearly between samples."""
    for a, b in zip(track, track[1:]):
        if a[0] <= t <= b[0]:
            w = 0.0 if b[0] == a[0] else (t - a[0]) / (b[0] - a[0])
            return tuple(a[k] + w * (b[k] - a[k]) for k in (1, 2, 3))
    return None


def tracking_errors(link, t0, t1=math.inf):
    """(t, |position - reference|) from POSITION_TARGET_LOCAL_NED, which
    carries the reference the controller tracks."""
    targets = {m.time_boot_ms: (m.x, m.y, m.z) for _, m in link.logged("POSITION_TARGET_LOCAL_NED")}
    out = []
    for ms, ref in sorted(targets.items()):
        t = ms / 1000.0
        if t0 <= t <= t1:
            pos = interpolate(link.track, t)
            if pos is not None:
                out.append((t, math.dist(pos, ref)))
    return out


def cross_track(p, path):
    """Horizontal distance of p from the polyline path."""
    best = math.inf
    for (ax, ay), (bx, by) in zip(path, path[1:]):
        dx, dy = bx - ax, by - ay
        u = max(0.0, min(1.0, ((p[0] - ax) * dx + (p[1] - ay) * dy) / (dx * dx + dy * dy)))
        best = min(best, math.hypot(p[0] - ax - u * dx, p[1] - ay - u * dy))
    return best


SQUARE = [(0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (0.0, 4.0), (0.0, 0.0)]  # north, east, m
INJECT_AT = 0.8  # east, m, on the leg from waypoint 1 to 2, at cruise speed


def square_plan():
    return omnigcs.mission.waypoint_mission([(n, e, ALT) for n, e in SQUARE[1:]], acceptance=0.2)


def t_last_wp_of(link, mark):
    """When the square's last waypoint was reached, s."""
    return next(t for t, m in link.logged("MISSION_ITEM_REACHED", mark) if m.seq == len(SQUARE) - 1)


def inject_motor(link, failure_type, instance, unit=MAV.FAILURE_UNIT_SYSTEM_MOTOR):
    return link.command_long(MAV.MAV_CMD_INJECT_FAILURE, unit, failure_type, instance)


def test_rotor_failure_injected_during_a_mission(sitl):
    # As PX4: refused unless SYS_FAILURE_EN is 1, with the reason.
    assert param(sitl, "SYS_FAILURE_EN") == 0
    result, texts = inject_motor(sitl, MAV.FAILURE_TYPE_OFF, 3)
    assert result == MAV.MAV_RESULT_DENIED, result
    assert any("SYS_FAILURE_EN" in t for t in texts), texts
    param(sitl, "SYS_FAILURE_EN", 1)
    for instance in (0, 9):
        assert inject_motor(sitl, MAV.FAILURE_TYPE_OFF, instance)[0] == MAV.MAV_RESULT_DENIED, instance
    assert inject_motor(sitl, MAV.FAILURE_TYPE_STUCK, 3)[0] == MAV.MAV_RESULT_UNSUPPORTED
    assert inject_motor(sitl, MAV.FAILURE_TYPE_OFF, 0, unit=MAV.FAILURE_UNIT_SENSOR_GYRO)[0] == MAV.MAV_RESULT_UNSUPPORTED
    assert inject_motor(sitl, MAV.FAILURE_TYPE_OFF, 3, unit=MAV.FAILURE_UNIT_SYSTEM_SERVO)[0] == MAV.MAV_RESULT_UNSUPPORTED
    assert not any("failed" in t for t in sitl.texts), "nothing was failed"

    motors = MAV.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    interval(sitl, MAV.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 100)
    interval(sitl, MAV.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED, 50)
    assert omnigcs.mission.upload(sitl, square_plan()) == MAV.MAV_MISSION_ACCEPTED
    result, texts = sitl.command_long(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert result == MAV.MAV_RESULT_ACCEPTED, texts
    home = sitl.track[-1][1:]
    assert sitl.command_long(MAV.MAV_CMD_MISSION_START)[0] == MAV.MAV_RESULT_ACCEPTED
    mark = len(sitl.log)
    sitl.recv("MISSION_ITEM_REACHED", 20, cond=lambda m: m.seq == 1, what="waypoint 1")
    t_leg = sitl.t
    # On the leg to waypoint 2 (east), at cruise speed: rotor 3 off.
    sitl.recv("LOCAL_POSITION_NED", 10, cond=lambda m: m.y - home[1] > INJECT_AT, what="mid-leg")
    assert sitl.latest["SYS_STATUS"].onboard_control_sensors_health & motors, \
        "motor outputs healthy before (the newest SYS_STATUS, 1 Hz, in flight)"
    inject = len(sitl.log)
    result, texts = inject_motor(sitl, MAV.FAILURE_TYPE_OFF, 3)
    assert result == MAV.MAV_RESULT_ACCEPTED, (result, texts)
    ack = sitl.find("COMMAND_ACK", after=inject)
    ack_before, t_inject = sitl.when(ack)  # the tick that took the command lies between
    sitl.recv("STATUSTEXT", 5, cond=lambda m: "rotor 3 failed" in m.text, what="'rotor 3 failed'")
    found = text_index(sitl, "rotor 3 failed", inject)
    status = sitl.recv("SYS_STATUS", 5, what="SYS_STATUS after the failure", fresh=True)
    assert not status.onboard_control_sensors_health & motors, "motor outputs no longer healthy"
    sitl.pump(is_disarmed, timeout=40, what="the mission's landing and disarm")
    sitl.recv("EXTENDED_SYS_STATE", 5)
    said = texts_since(sitl, mark)
    print("texts:", said)
    found_before, found_after = sitl.when(found)
    where = interpolate(sitl.track, t_inject)
    print(f"injected at {t_inject:.3f} s, {where[1] - home[1]:.3f} m along the leg; rotor 3 found failed "
          f"{found_before - t_inject:.3f}..{found_after - ack_before:.3f} s later")
    # The figures below hold for a failure early on the leg: the client must
    # not have been late by more than about 30 ms of wall time.
    assert INJECT_AT <= where[1] - home[1] < 1.3, where
    # Found within FD_ROTOR_T (0.05 s) of the rotor leaving its command by a
    # quarter of its limit, which its spin-down takes a few ms: measured
    # 0.05 to 0.08 s after the command; asserted under 0.3 s.
    assert found > ack and found_after - ack_before < 0.3
    assert [t for t in said if "failed" in t] == [sitl.log[found][1].text], "rotor 3, and no other, found failed"
    statuses = [m.onboard_control_sensors_health for _, m in sitl.logged("SYS_STATUS", found)]
    assert statuses and all(not h & motors for h in statuses), "stays unhealthy to the end"
    # The rotor itself stopped (ESC telemetry of rotor 3; measured 0 rpm).
    esc3 = [(t, esc.rpm[2]) for t, m in sitl.log if (esc := omnigcs.esc_status(m)) is not None and esc.index == 0]
    stopped = [rpm for t, rpm in esc3 if t > t_inject + 0.5]
    assert stopped and all(abs(rpm) < 100 for rpm in stopped), stopped[:5]

    reached = []
    for _, m in sitl.logged("MISSION_ITEM_REACHED", mark):
        if not reached or reached[-1] != m.seq:
            reached.append(m.seq)
    assert reached == list(range(len(SQUARE) + 1)), reached
    # No failsafe took over: AUTO.MISSION from the failure to the landing.
    modes = [mode for t, mode, _ in sitl.heartbeats(t_inject, t_last_wp_of(sitl, mark))]
    assert modes and all(mode == "MISSION" for mode in modes), modes

    # The error: position against the reference the controller tracks
    # (POSITION_TARGET_LOCAL_NED), horizontally against the planned square,
    # in altitude, and the tilt, from the failure to the last waypoint (the
    # landing's reference sinks ahead of the vehicle by design: no error).
    t_last_wp = t_last_wp_of(sitl, mark)
    before = max(e for _, e in tracking_errors(sitl, t_leg, t_inject))
    after = max(e for _, e in tracking_errors(sitl, t_inject, t_last_wp))
    flown = sitl.between(t_inject, t_last_wp)
    off_path = max(cross_track((p[1] - home[0], p[2] - home[1]), SQUARE) for p in flown)
    sank = max(abs(p[3] - (home[2] - ALT)) for p in flown)
    tilt = max(math.degrees(math.hypot(m.roll, m.pitch)) for t, m in sitl.logged("ATTITUDE", inject)
               if t <= t_last_wp)
    print(f"tracking error: before {before:.4f} m, after {after:.4f} m; off the square {off_path:.4f} m; "
          f"altitude error {sank:.4f} m; tilt {tilt:.2f} deg")
    # On seven rotors the allocation saturates at the 3 m/s cruise (nothing
    # slows the mission down), so the vehicle falls behind its reference,
    # overshoots the next corner (waypoints are accepted on distance alone)
    # and sinks. Measured with the failure 0.3 to 1.3 m along the leg: at
    # most 0.92 m behind, 0.52 m off the square, 0.19 m low, 4.7 deg of tilt
    # (0.88, 0.19, 0.17, 4.6 at 0.8 m); asserted with about 1.3x to 1.5x.
    # Later on the leg it is worse (failing 2 m along: 1.65 m, 1.57 m,
    # 0.37 m, 8.7 deg), hence the window asserted above. Before the failure
    # the vehicle is within 8 mm of its reference. Those figures were with
    # ideal drives; with bidirectional ones (issue 12: a band around zero,
    # a reversal delay) seven rotors' one-dimensional null space cannot keep
    # them clear of the band, each reversal loses a rotor for ~80 ms, and at
    # 0.8 m along the leg it was 2.34 m behind, 2.31 m off the square, 0.27 m
    # low, 1.1 deg. With the band clearance (FD_BAND_CLEAR: the vehicle
    # tilts 6 degrees to where no rotor sits at zero thrust) it is 0.80 m
    # behind, 0.13 m off the square, 0.04 m low, 5.1 deg (0.83 m along).
    # With FD_ACC_SHARE 1 (the default: the reference slows to about 1 m/s
    # and stops at each corner; ARCHITECTURE "Known gaps") 0.94 m behind
    # while the reference brakes from 3 m/s, 0.42 m off the square, 0.05 m
    # low, 5.05 deg (0.86 m along); at share 1 without the speed held it
    # left the square by 5.09 m. With the failure's allocation weights in
    # world axes (FD_W_*: the vertical 20, the horizontal 10, the torques
    # 600, against body z 10, body x and y 1 and the torques 100 before),
    # which the attitude grids gain from, the level flight here gives more
    # of its lift to the horizontal: 0.89 m behind, 0.43 m off the square,
    # 0.36 m low, 5.1 deg (0.86 m along; 0.54 m low with every body axis
    # weighted alike). With FD_ATT_TARGET 0.15 (0.1 before) the attitude
    # held has more margin and so more tilt (roll -15 pitch -5 instead of
    # roll -6 pitch -1): 0.82 m behind, 0.40 m off the square, 0.34 m low,
    # 7.4 deg (0.86 m along).
    assert before < 0.05, before
    assert after < 2.0, after
    assert off_path < 1.0, off_path
    assert sank < 0.5, sank
    assert tilt < 10.0, tilt
    final = sitl.track[-1]
    print(f"touchdown {horizontal(final[1:], home):.4f} m from home")
    assert horizontal(final[1:], home) < 0.1 and abs(final[3] - GROUND_Z) < 0.05, final
    assert on_the_ground(sitl)

    # On the ground with rotor 3 still failed: arming is refused with the
    # reason; repairing it (FAILURE_TYPE_OK) puts it back into the allocation
    # and the motor-outputs health bit; then arming is accepted.
    result, texts = sitl.command_long(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert result == MAV.MAV_RESULT_TEMPORARILY_REJECTED or result == MAV.MAV_RESULT_DENIED, result
    assert any("rotor 3 failed" in t for t in texts), texts
    result, texts = inject_motor(sitl, MAV.FAILURE_TYPE_OK, 3)
    assert result == MAV.MAV_RESULT_ACCEPTED
    assert any("rotor 3 back in the allocation" in t for t in texts), texts
    sitl.recv("SYS_STATUS", 5, cond=lambda m: m.onboard_control_sensors_health & motors,
              what="motor outputs healthy again")
    result, texts = sitl.command_long(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert result == MAV.MAV_RESULT_ACCEPTED, texts
