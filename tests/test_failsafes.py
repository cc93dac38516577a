"""System tests: the failsafes of `omni-sitl run`, end to end over MAVLink
(real UDP, real pymavlink, a real SITL process per test).

Offboard loss, ground-link loss, geofence breach and a rotor failed by
MAV_CMD_INJECT_FAILURE during a mission. Every time that matters is the
vehicle's own (time_boot_ms, TIMESYNC tc1), never the wall clock; every wait
has a wall-clock timeout. A STATUSTEXT carries no time stamp, so its time is
bracketed by the stamped telemetry either side of it: the SITL sends, each
tick, first the replies to what it received, then the controller's events,
then the telemetry due, all in order on loopback UDP.
"""

import math
import struct
import time

import pytest

from test_mavlink import MAV, SPEED, Sitl
from test_mission import item, upload

# PX4 custom modes (main, sub), as the HEARTBEAT's custom_mode carries them.
POSCTL = (3, 0)
LOITER = (4, 3)
MISSION = (4, 4)
RTL = (4, 5)
LAND = (4, 6)
OFFBOARD = (6, 0)

INT_PARAMS = {"NAV_DLL_ACT", "GF_ACTION", "SYS_FAILURE_EN"}
POS_MASK = 0b0000_1111_1111_1000 | (1 << 10) | (1 << 11)  # position only, no yaw
GROUND_Z = -0.25  # LOCAL_POSITION_NED z of the vehicle sitting on the ground
ALT = 2.0  # takeoff altitude above home (MIS_TAKEOFF_ALT default)


def mode_of(hb):
    return (hb.custom_mode >> 16) & 0xFF, (hb.custom_mode >> 24) & 0xFF


def horizontal(a, b):
    return math.hypot(a[0] - b[0], a[1] - b[1])


class Flight:
    """Everything one SITL sends, in arrival order, each message with the
    simulation time of the newest stamped message before it; and the
    vehicle's state as the messages tell it."""

    def __init__(self, sitl):
        self.s = sitl
        self.log = []  # [t or None, msg]: t, s, of the newest stamp at or before msg
        self.t = None
        self.track = []  # (t, x, y, z) of every LOCAL_POSITION_NED
        self.targets = {}  # time_boot_ms -> (x, y, z) of POSITION_TARGET_LOCAL_NED (the reference)
        self.mode = mode_of(sitl.hb)
        self.armed = bool(sitl.hb.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED)
        self.landed = None
        self.health = None
        self.esc3 = []  # (t, rpm of rotor 3) from ESC_STATUS
        self.absorb()

    def take(self, msg):
        kind = msg.get_type()
        if kind == "BAD_DATA":
            return
        stamp = getattr(msg, "time_boot_ms", None)
        if stamp is not None:
            self.t = stamp / 1000.0
        self.log.append((self.t, msg))
        if kind == "LOCAL_POSITION_NED":
            self.track.append((self.t, msg.x, msg.y, msg.z))
        elif kind == "POSITION_TARGET_LOCAL_NED":
            self.targets[msg.time_boot_ms] = (msg.x, msg.y, msg.z)
        elif kind == "HEARTBEAT" and msg.get_srcSystem() == 1:
            self.mode = mode_of(msg)
            self.armed = bool(msg.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED)
        elif kind == "EXTENDED_SYS_STATE":
            self.landed = msg.landed_state
        elif kind == "SYS_STATUS":
            self.health = msg.onboard_control_sensors_health
        elif kind in ("ESC_STATUS", "UNKNOWN_291"):
            # pymavlink's common dialect may lack ESC_STATUS: then decode it
            # (time_usec u64, rpm i32[4], ..., index u8 at 56; MAVLink 2
            # trims trailing zeros).
            if kind == "ESC_STATUS":
                index, rpm = msg.index, list(msg.rpm)
            else:
                raw = bytes(msg.get_msgbuf())[10:-2].ljust(57, b"\0")
                index, rpm = raw[56], list(struct.unpack_from("<4i", raw, 8))
            if index == 0 and self.t is not None:
                self.esc3.append((self.t, rpm[2]))

    def absorb(self):
        """Takes over what the Sitl helper put aside."""
        for msg in self.s.pending:
            self.take(msg)
        self.s.pending = []

    def now(self):
        return self.t

    def pump(self, until=None, sim=None, timeout=20.0, send=None, hz=50.0, what="condition"):
        """Reads everything, calling send() about `hz` times per simulated
        second, until until(msg) holds (returns that msg) or, with `sim`,
        until the vehicle's clock has advanced `sim` s; fails after `timeout`
        wall seconds."""
        start = self.t
        end = time.time() + timeout
        next_send = 0.0
        period = 1.0 / hz / SPEED
        while time.time() < end:
            now = time.time()
            if send is not None and now >= next_send:
                send()
                next_send = max(next_send + period, now)
            wait = max(0.0005, next_send - time.time()) if send is not None else 0.05
            msg = self.s.m.recv_match(blocking=True, timeout=wait)
            if msg is None:
                continue
            self.take(msg)
            if until is not None and until(msg):
                return msg
            if sim is not None and start is not None and self.t is not None and self.t - start >= sim:
                return msg
            if start is None:
                start = self.t
        pytest.fail(f"timed out ({timeout} s wall) waiting for {what}")

    def command(self, cmd, *params, send=None, timeout=5.0):
        """COMMAND_LONG; returns (result, STATUSTEXTs up to the first stamped
        message after the ack: replies come before the tick's telemetry)."""
        p = list(params) + [0.0] * (7 - len(params))
        first = len(self.log)
        self.s.m.mav.command_long_send(1, 1, cmd, 0, *p)
        ack = self.pump(lambda m: m.get_type() == "COMMAND_ACK" and m.command == cmd,
                        timeout=timeout, send=send, what=f"COMMAND_ACK for {cmd}")
        self.pump(lambda m: getattr(m, "time_boot_ms", None) is not None, timeout=timeout, send=send,
                  what="telemetry after an ack")
        texts = [m.text for _, m in self.log[first:] if m.get_type() == "STATUSTEXT"]
        return ack.result, texts

    def set_mode(self, main, sub=0, send=None):
        return self.command(MAV.MAV_CMD_DO_SET_MODE, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub, send=send)[0]

    def param(self, name, value=None):
        """Sets (when value is given) or reads a parameter; returns the value
        the vehicle echoes."""
        is_int = name in INT_PARAMS
        if value is None:
            self.s.m.mav.param_request_read_send(1, 1, name.encode(), -1)
        else:
            wire = struct.unpack("<f", struct.pack("<i", int(value)))[0] if is_int else float(value)
            ptype = MAV.MAV_PARAM_TYPE_INT32 if is_int else MAV.MAV_PARAM_TYPE_REAL32
            self.s.m.mav.param_set_send(1, 1, name.encode(), wire, ptype)
        pv = self.pump(lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == name, timeout=5,
                       what=f"PARAM_VALUE {name}")
        got = struct.unpack("<i", struct.pack("<f", pv.param_value))[0] if is_int else pv.param_value
        if value is not None:
            assert got == pytest.approx(value), (name, got)
        return got

    def setpoint(self, x, y, z):
        self.s.m.mav.set_position_target_local_ned_send(0, 1, 1, MAV.MAV_FRAME_LOCAL_NED, POS_MASK,
                                                        x, y, z, 0, 0, 0, 0, 0, 0, 0, 0)

    def last_words(self, *msgs):
        """Sends messages in one datagram, the last a TIMESYNC: its reply's
        tc1 is the vehicle time at the tick that took them all; returns it, s.
        Nothing is sent after this until the caller sends again."""
        mav = self.s.m.mav
        key = int(time.time() * 1e6) & 0x7FFFFFFF
        buf = b""
        for msg in list(msgs) + [MAV.MAVLink_timesync_message(0, key)]:
            buf += msg.pack(mav)
            mav.seq = (mav.seq + 1) % 256
        self.s.m.write(buf)
        reply = self.pump(lambda m: m.get_type() == "TIMESYNC" and m.ts1 == key and m.tc1 != 0, timeout=5,
                          what="TIMESYNC reply")
        return reply.tc1 / 1e9

    def text_index(self, needle, after=0):
        """Index in the log of the first STATUSTEXT containing needle."""
        for i in range(after, len(self.log)):
            msg = self.log[i][1]
            if msg.get_type() == "STATUSTEXT" and needle in msg.text:
                return i
        return None

    def when(self, i):
        """(newest stamp before, first stamp after) log entry i, s: the
        simulation time of an unstamped message lies between."""
        before = self.log[i][0]
        after = next((t for t, m in self.log[i + 1:] if getattr(m, "time_boot_ms", None) is not None), None)
        return before, after

    def texts(self, after=0):
        return [m.text for _, m in self.log[after:] if m.get_type() == "STATUSTEXT"]

    def heartbeats(self, t0=None, t1=None):
        """(t, mode, armed) of the vehicle's HEARTBEATs between two times."""
        return [(t, mode_of(m), bool(m.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED))
                for t, m in self.log
                if m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 1
                and (t0 is None or t >= t0) and (t1 is None or t <= t1)]

    def between(self, t0, t1=math.inf):
        return [p for p in self.track if t0 <= p[0] <= t1]


def interval(f, msg_id, hz):
    result, _ = f.command(MAV.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz)
    assert result == MAV.MAV_RESULT_ACCEPTED


def take_off(f):
    """Arms and takes off to ALT in AUTO.TAKEOFF; returns home (x, y, z), NED."""
    f.pump(lambda m: m.get_type() == "LOCAL_POSITION_NED", what="a position")
    result, texts = f.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert result == MAV.MAV_RESULT_ACCEPTED, texts
    home = f.track[-1][1:]
    assert abs(home[2] - GROUND_Z) < 0.01, home
    result, texts = f.command(MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), 0, 0, float("nan"))
    assert result == MAV.MAV_RESULT_ACCEPTED, texts
    f.pump(lambda m: m.get_type() == "HEARTBEAT" and f.mode == LOITER, timeout=15, what="AUTO.LOITER after takeoff")
    f.pump(lambda m: m.get_type() == "EXTENDED_SYS_STATE" and f.landed == MAV.MAV_LANDED_STATE_IN_AIR,
           timeout=5, what="in the air")
    p = f.track[-1]
    assert abs(p[3] - (home[2] - ALT)) < 0.1, p
    return home


def fly_offboard_to(f, target, settle=0.05, timeout=15):
    """Streams a position setpoint, enters OFFBOARD, streams until the
    vehicle is within `settle` m of it (and slow)."""
    send = lambda: f.setpoint(*target)  # noqa: E731
    f.pump(sim=0.3, send=send)
    assert f.set_mode(*OFFBOARD, send=send) == MAV.MAV_RESULT_ACCEPTED
    f.pump(lambda m: m.get_type() == "HEARTBEAT" and f.mode == OFFBOARD, send=send, timeout=5, what="OFFBOARD")

    def there(m):
        if m.get_type() != "LOCAL_POSITION_NED":
            return False
        return math.dist((m.x, m.y, m.z), target) < settle and math.hypot(m.vx, m.vy, m.vz) < 0.05

    f.pump(there, send=send, timeout=timeout, what=f"arrival at {target}")
    return send


@pytest.fixture
def sitl():
    s = Sitl()
    yield s
    s.close()


def test_offboard_loss_holds_then_lands(sitl):
    f = Flight(sitl)
    loss_t = f.param("COM_OF_LOSS_T")
    hold_t = f.param("COM_OBL_HOLD_T")
    assert (loss_t, hold_t) == (0.5, 5.0), "the PX4-like defaults"
    # 200 Hz positions: brackets a STATUSTEXT's time to 5 ms.
    interval(f, MAV.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 200)
    home = take_off(f)
    target = (home[0] + 1.0, home[1] + 0.5, home[2] - ALT)
    fly_offboard_to(f, target)
    # The last setpoint, and with it a TIMESYNC: the reply stamps that tick.
    sp = MAV.MAVLink_set_position_target_local_ned_message(0, 1, 1, MAV.MAV_FRAME_LOCAL_NED, POS_MASK,
                                                           *target, 0, 0, 0, 0, 0, 0, 0, 0)
    t_last = f.last_words(sp)
    mark = len(f.log)
    f.pump(lambda m: m.get_type() == "HEARTBEAT" and not f.armed, timeout=30, what="disarm after the failsafe land")
    f.pump(lambda m: m.get_type() == "EXTENDED_SYS_STATE", timeout=5, what="EXTENDED_SYS_STATE")
    texts = f.texts(mark)
    print("texts:", texts)

    lost = f.text_index("offboard setpoints lost", mark)
    assert lost is not None, texts
    lb, la = f.when(lost)
    # The check is `age > COM_OF_LOSS_T` each 1 ms tick: the failsafe tick
    # is t_last + COM_OF_LOSS_T + 1 tick (the setpoint is stamped with the
    # previous tick's time, so +-1 tick); the bracket adds the 5 ms between
    # positions. So: the bracket lies within [-6 ms, +7 ms] of t_last + T.
    expected = t_last + loss_t
    print(f"offboard lost: t_last {t_last:.3f}, said in [{lb:.3f}, {la:.3f}], expected {expected:.3f}")
    assert expected - 0.006 <= lb <= la <= expected + 0.007, (lb, la, expected)
    # It holds where it was, to 0.2 m (measured: a few mm; it had settled
    # on the setpoint, and the hold takes the reference there).
    landing = f.text_index("still lost, landing", lost)
    assert landing is not None, texts
    hb, ha = f.when(landing)
    held = f.between(la, hb)
    assert held and held[-1][0] - held[0][0] > hold_t - 0.05
    worst = max(math.dist(p[1:], target) for p in held)
    print(f"hold: largest distance from the last setpoint {worst:.4f} m over {held[-1][0] - held[0][0]:.2f} s")
    assert worst < 0.2, worst
    # After COM_OBL_HOLD_T of holding, it lands (the same brackets, on both ends).
    print(f"landing said in [{hb:.3f}, {ha:.3f}], expected {lb:.3f}..{la:.3f} + {hold_t}")
    assert lb + hold_t - 0.002 <= ha and hb <= la + hold_t + 0.002, (hb, ha, lb, la)
    modes = [mode for t, mode, armed in f.heartbeats(ha)]
    assert LAND in modes, modes
    # Straight down, touchdown, disarmed, on the ground.
    final = f.track[-1]
    print(f"touchdown at {final[1:]}, {horizontal(final[1:], target):.4f} m from the hold point")
    assert horizontal(final[1:], target) < 0.1 and abs(final[3] - GROUND_Z) < 0.05, final
    assert not f.armed and f.landed == MAV.MAV_LANDED_STATE_ON_GROUND
    # The hold in between is PX4's Hold (AUTO.LOITER): POSCTL needs manual
    # control, which this SITL has not.
    hold_modes = [mode for t, mode, armed in f.heartbeats(la, hb)]
    print("modes while holding:", hold_modes)
    assert hold_modes and all(mode == LOITER for mode in hold_modes), \
        f"held in {hold_modes} (main, sub), not AUTO.LOITER {LOITER}"


def test_ground_link_loss_returns_home_and_lands(sitl):
    f = Flight(sitl)
    f.param("NAV_DLL_ACT", 2)  # 0 none, 1 hold, 2 return, 3 land
    dl_t = f.param("COM_DL_LOSS_T", 3.0)
    rtl_alt = f.param("RTL_RETURN_ALT")
    interval(f, MAV.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 200)
    home = take_off(f)
    away = (home[0] + 5.0, home[1], home[2] - ALT)
    send = fly_offboard_to(f, away)
    # Hold there (AUTO.LOITER), so that no offboard loss comes first.
    assert f.set_mode(*LOITER, send=send) == MAV.MAV_RESULT_ACCEPTED
    f.pump(lambda m: m.get_type() == "HEARTBEAT" and f.mode == LOITER, timeout=5, what="AUTO.LOITER")
    # Silence: the last thing sent is a TIMESYNC, then nothing at all.
    t_last = f.last_words()
    seq = sitl.m.mav.seq
    mark = len(f.log)
    f.pump(lambda m: m.get_type() == "HEARTBEAT" and not f.armed, timeout=40, what="disarm after the return")
    f.pump(lambda m: m.get_type() == "EXTENDED_SYS_STATE", timeout=5, what="EXTENDED_SYS_STATE")
    assert sitl.m.mav.seq == seq, "the client sent nothing"
    texts = f.texts(mark)
    print("texts:", texts)

    lost = f.text_index("ground link lost", mark)
    assert lost is not None, texts
    lb, la = f.when(lost)
    # `silent > COM_DL_LOSS_T` checked each tick, link last heard at the
    # tick before the TIMESYNC's reply: the same [-6 ms, +7 ms] as offboard.
    expected = t_last + dl_t
    print(f"link lost: t_last {t_last:.3f}, said in [{lb:.3f}, {la:.3f}], expected {expected:.3f}")
    assert expected - 0.006 <= lb <= la <= expected + 0.007, (lb, la, expected)
    # Before that, it held where it was sent.
    held = f.between(t_last, lb)
    worst = max(math.dist(p[1:], away) for p in held)
    print(f"held before the loss within {worst:.4f} m of {away}")
    assert worst < 0.1
    action = f.text_index("link loss", lost)
    assert action is not None and "Rtl" in f.log[action][1].text, texts
    hbs = f.heartbeats(la)
    assert hbs and hbs[0][1] == RTL, hbs
    # The return: straight up to RTL_RETURN_ALT, over home at that height,
    # then down. Measured: it climbs within a few mm of the vertical and
    # turns home once within the RTL's 0.3 m acceptance of the return
    # altitude (measured lowest 4.707 m of 5 m: at the turn, still climbing)
    # and never sinks on the way; margins 0.1 m and 0.35 m.
    back = f.between(la)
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
    final = f.track[-1]
    print(f"touchdown {horizontal(final[1:], home):.4f} m from home, after {final[0] - la:.2f} s")
    assert horizontal(final[1:], home) < 0.1 and abs(final[3] - GROUND_Z) < 0.05, final
    assert not f.armed and f.landed == MAV.MAV_LANDED_STATE_ON_GROUND
    assert "landed" in texts and "disarmed after landing" in texts
    # Talking again: the link is back, and says so.
    mark = len(f.log)
    sitl.m.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    f.pump(lambda m: m.get_type() == "STATUSTEXT" and "regained" in m.text, timeout=5, what="link regained")


def test_ground_link_silence_does_nothing_by_default(sitl):
    f = Flight(sitl)
    assert f.param("NAV_DLL_ACT") == 0
    dl_t = f.param("COM_DL_LOSS_T")
    assert dl_t == 10.0
    home = take_off(f)
    f.pump(sim=1.0)
    t_last = f.last_words()
    seq = sitl.m.mav.seq
    mark = len(f.log)
    f.pump(sim=dl_t + 5.0, timeout=30)
    assert sitl.m.mav.seq == seq, "the client sent nothing"
    texts = f.texts(mark)
    print("texts:", texts, f"silent for {f.now() - t_last:.2f} s")
    assert f.now() - t_last > dl_t + 4.9
    assert texts == [], texts
    hbs = f.heartbeats(t_last)
    assert len(hbs) >= dl_t and all(mode == LOITER and armed for _, mode, armed in hbs), hbs
    hover = (home[0], home[1], home[2] - ALT)
    worst = max(math.dist(p[1:], hover) for p in f.between(t_last))
    print(f"held within {worst:.4f} m")
    assert worst < 0.05
    assert f.landed == MAV.MAV_LANDED_STATE_IN_AIR
    # Nothing was lost, so nothing is regained.
    mark = len(f.log)
    sitl.m.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    f.pump(sim=1.0)
    assert f.texts(mark) == []


def test_geofence_breach_returns_home(sitl):
    f = Flight(sitl)
    fence = f.param("GF_MAX_HOR_DIST", 5.0)
    f.param("GF_ACTION", 3)  # 0 none, 1 warn, 2 hold, 3 return, 5 land
    rtl_alt = f.param("RTL_RETURN_ALT")
    interval(f, MAV.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 200)
    home = take_off(f)
    beyond = (home[0] + 10.0, home[1], home[2] - ALT)
    send = lambda: f.setpoint(*beyond)  # noqa: E731
    f.pump(sim=0.3, send=send)
    assert f.set_mode(*OFFBOARD, send=send) == MAV.MAV_RESULT_ACCEPTED
    mark = len(f.log)
    # The client goes on streaming its setpoint 10 m out all along: the
    # return must not give way to it.
    f.pump(lambda m: m.get_type() == "HEARTBEAT" and not f.armed, send=send, timeout=40,
           what="disarm after the return")
    f.pump(lambda m: m.get_type() == "EXTENDED_SYS_STATE", send=send, timeout=5, what="EXTENDED_SYS_STATE")
    texts = f.texts(mark)
    print("texts:", texts)
    breach = f.text_index("geofence breached", mark)
    assert breach is not None, texts
    bb, ba = f.when(breach)
    action = f.text_index("failsafe (geofence)", breach)
    assert action is not None and "Rtl" in f.log[action][1].text, texts
    # Breached as it crossed the fence: the positions either side of the
    # STATUSTEXT are at the fence, to what 5 ms of flight at 3 m/s covers.
    at = [horizontal(p[1:], home) for p in f.track if p[0] in (bb, ba)]
    print(f"breach said in [{bb:.3f}, {ba:.3f}] at {at} m from home")
    assert all(fence - 0.05 < d < fence + 0.05 for d in at), at
    hbs = f.heartbeats(ba)
    assert hbs and hbs[0][1] == RTL, hbs
    assert all(mode != OFFBOARD for _, mode, _ in hbs), hbs
    # The overshoot: it crosses at the cruise speed REF_VEL_MAX (3 m/s) and
    # the return first holds where the breach was seen, so the reference
    # brakes at REF_ACC_MAX (6 m/s^2): 0.75 m, plus the tracking lag.
    # Measured 1.09 m beyond the fence; asserted < 1.5 m.
    far = max(horizontal(p[1:], home) for p in f.track)
    print(f"farthest {far:.3f} m from home, {far - fence:.3f} m beyond the fence")
    assert fence < far < fence + 1.5, far
    top = max(home[2] - p[3] for p in f.between(ba))
    assert abs(top - rtl_alt) < 0.15, top
    final = f.track[-1]
    print(f"touchdown {horizontal(final[1:], home):.4f} m from home, {final[0] - ba:.2f} s after the breach")
    assert horizontal(final[1:], home) < 0.1 and abs(final[3] - GROUND_Z) < 0.05, final
    assert not f.armed and f.landed == MAV.MAV_LANDED_STATE_ON_GROUND


def interpolate(track, t):
    """The tracked position at time t, linearly between samples."""
    for a, b in zip(track, track[1:]):
        if a[0] <= t <= b[0]:
            w = 0.0 if b[0] == a[0] else (t - a[0]) / (b[0] - a[0])
            return tuple(a[k] + w * (b[k] - a[k]) for k in (1, 2, 3))
    return None


def tracking_errors(f, t0, t1=math.inf):
    """(t, |position - reference|) from POSITION_TARGET_LOCAL_NED, which
    carries the reference the controller tracks."""
    out = []
    for ms, ref in sorted(f.targets.items()):
        t = ms / 1000.0
        if t0 <= t <= t1:
            pos = interpolate(f.track, t)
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
    wp = lambda seq, n, e: item(seq, MAV.MAV_CMD_NAV_WAYPOINT, (0, 0.2, 0, float("nan")),  # noqa: E731
                                north=n, east=e, alt=ALT)
    return ([item(0, MAV.MAV_CMD_NAV_TAKEOFF, alt=ALT)]
            + [wp(k, n, e) for k, (n, e) in enumerate(SQUARE[1:], start=1)]
            + [item(len(SQUARE), MAV.MAV_CMD_NAV_LAND)])


def t_last_wp_of(f, mark):
    """When the square's last waypoint was reached, s."""
    return next(t for t, m in f.log[mark:] if m.get_type() == "MISSION_ITEM_REACHED" and m.seq == len(SQUARE) - 1)


def inject_motor(f, failure_type, instance, unit=MAV.FAILURE_UNIT_SYSTEM_MOTOR):
    return f.command(MAV.MAV_CMD_INJECT_FAILURE, unit, failure_type, instance)


def test_rotor_failure_injected_during_a_mission(sitl):
    f = Flight(sitl)
    # As PX4: refused unless SYS_FAILURE_EN is 1, with the reason.
    assert f.param("SYS_FAILURE_EN") == 0
    result, texts = inject_motor(f, MAV.FAILURE_TYPE_OFF, 3)
    assert result == MAV.MAV_RESULT_DENIED, result
    assert any("SYS_FAILURE_EN" in t for t in texts), texts
    f.param("SYS_FAILURE_EN", 1)
    for instance in (0, 9):
        assert inject_motor(f, MAV.FAILURE_TYPE_OFF, instance)[0] == MAV.MAV_RESULT_DENIED, instance
    assert inject_motor(f, MAV.FAILURE_TYPE_STUCK, 3)[0] == MAV.MAV_RESULT_UNSUPPORTED
    assert inject_motor(f, MAV.FAILURE_TYPE_OFF, 0, unit=MAV.FAILURE_UNIT_SENSOR_GYRO)[0] == MAV.MAV_RESULT_UNSUPPORTED
    assert inject_motor(f, MAV.FAILURE_TYPE_OFF, 3, unit=MAV.FAILURE_UNIT_SYSTEM_SERVO)[0] == MAV.MAV_RESULT_UNSUPPORTED
    assert not any("failed" in t for t in f.texts()), "nothing was failed"

    motors = MAV.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    interval(f, MAV.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 100)
    interval(f, MAV.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED, 50)
    assert upload(sitl, square_plan()) == MAV.MAV_MISSION_ACCEPTED
    f.absorb()
    result, texts = f.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert result == MAV.MAV_RESULT_ACCEPTED, texts
    home = f.track[-1][1:]
    assert f.command(MAV.MAV_CMD_MISSION_START)[0] == MAV.MAV_RESULT_ACCEPTED
    mark = len(f.log)
    f.pump(lambda m: m.get_type() == "MISSION_ITEM_REACHED" and m.seq == 1, timeout=20, what="waypoint 1")
    t_leg = f.now()
    # On the leg to waypoint 2 (east), at cruise speed: rotor 3 off.
    f.pump(lambda m: m.get_type() == "LOCAL_POSITION_NED" and m.y - home[1] > INJECT_AT, timeout=10, what="mid-leg")
    assert f.health & motors, "motor outputs healthy before (the newest SYS_STATUS, 1 Hz, in flight)"
    inject = len(f.log)
    result, texts = inject_motor(f, MAV.FAILURE_TYPE_OFF, 3)
    assert result == MAV.MAV_RESULT_ACCEPTED, (result, texts)
    ack = next(i for i in range(inject, len(f.log)) if f.log[i][1].get_type() == "COMMAND_ACK")
    ack_before, t_inject = f.when(ack)  # the tick that took the command lies between
    f.pump(lambda m: m.get_type() == "STATUSTEXT" and "rotor 3 failed" in m.text, timeout=5,
           what="'rotor 3 failed'")
    found = len(f.log) - 1
    f.pump(lambda m: m.get_type() == "SYS_STATUS", timeout=5, what="SYS_STATUS after the failure")
    assert not f.health & motors, "motor outputs no longer healthy"
    f.pump(lambda m: m.get_type() == "HEARTBEAT" and not f.armed, timeout=40, what="the mission's landing and disarm")
    f.pump(lambda m: m.get_type() == "EXTENDED_SYS_STATE", timeout=5, what="EXTENDED_SYS_STATE")
    texts = f.texts(mark)
    print("texts:", texts)
    found_before, found_after = f.when(found)
    where = interpolate(f.track, t_inject)
    print(f"injected at {t_inject:.3f} s, {where[1] - home[1]:.3f} m along the leg; rotor 3 found failed "
          f"{found_before - t_inject:.3f}..{found_after - ack_before:.3f} s later")
    # The figures below hold for a failure early on the leg: the client must
    # not have been late by more than about 30 ms of wall time.
    assert INJECT_AT <= where[1] - home[1] < 1.3, where
    # Found within FD_ROTOR_T (0.05 s) of the rotor leaving its command by a
    # quarter of its limit, which its spin-down takes a few ms: measured
    # 0.05 to 0.08 s after the command; asserted under 0.3 s.
    assert found > ack and found_after - ack_before < 0.3
    assert [t for t in texts if "failed" in t] == [f.log[found][1].text], "rotor 3, and no other, found failed"
    statuses = [m.onboard_control_sensors_health for _, m in f.log[found:] if m.get_type() == "SYS_STATUS"]
    assert statuses and all(not h & motors for h in statuses), "stays unhealthy to the end"
    # The rotor itself stopped (ESC telemetry of rotor 3; measured 0 rpm).
    stopped = [rpm for t, rpm in f.esc3 if t > t_inject + 0.5]
    assert stopped and all(abs(rpm) < 100 for rpm in stopped), stopped[:5]

    reached = []
    for _, m in f.log[mark:]:
        if m.get_type() == "MISSION_ITEM_REACHED" and (not reached or reached[-1] != m.seq):
            reached.append(m.seq)
    assert reached == list(range(len(SQUARE) + 1)), reached
    # No failsafe took over: AUTO.MISSION from the failure to the landing.
    modes = [mode for t, mode, _ in f.heartbeats(t_inject, t_last_wp_of(f, mark))]
    assert modes and all(mode == MISSION for mode in modes), modes

    # The error: position against the reference the controller tracks
    # (POSITION_TARGET_LOCAL_NED), horizontally against the planned square,
    # in altitude, and the tilt, from the failure to the last waypoint (the
    # landing's reference sinks ahead of the vehicle by design: no error).
    t_last_wp = t_last_wp_of(f, mark)
    before = max(e for _, e in tracking_errors(f, t_leg, t_inject))
    after = max(e for _, e in tracking_errors(f, t_inject, t_last_wp))
    flown = f.between(t_inject, t_last_wp)
    off_path = max(cross_track((p[1] - home[0], p[2] - home[1]), SQUARE) for p in flown)
    sank = max(abs(p[3] - (home[2] - ALT)) for p in flown)
    tilt = max(math.degrees(math.hypot(m.roll, m.pitch)) for t, m in f.log[inject:]
               if m.get_type() == "ATTITUDE" and t <= t_last_wp)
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
    # the vehicle is within 8 mm of its reference.
    assert before < 0.05, before
    assert after < 1.2, after
    assert off_path < 0.8, off_path
    assert sank < 0.3, sank
    assert tilt < 7.0, tilt
    final = f.track[-1]
    print(f"touchdown {horizontal(final[1:], home):.4f} m from home")
    assert horizontal(final[1:], home) < 0.1 and abs(final[3] - GROUND_Z) < 0.05, final
    assert not f.armed and f.landed == MAV.MAV_LANDED_STATE_ON_GROUND

    # On the ground with rotor 3 still failed: arming is refused with the
    # reason; repairing it (FAILURE_TYPE_OK) puts it back into the allocation
    # and the motor-outputs health bit; then arming is accepted.
    result, texts = f.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert result == MAV.MAV_RESULT_TEMPORARILY_REJECTED or result == MAV.MAV_RESULT_DENIED, result
    assert any("rotor 3 failed" in t for t in texts), texts
    result, texts = inject_motor(f, MAV.FAILURE_TYPE_OK, 3)
    assert result == MAV.MAV_RESULT_ACCEPTED
    assert any("rotor 3 back in the allocation" in t for t in texts), texts
    f.pump(lambda m: m.get_type() == "SYS_STATUS"
           and m.onboard_control_sensors_health & MAV.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS,
           timeout=5, what="motor outputs healthy again")
    result, _ = f.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert result == MAV.MAV_RESULT_ACCEPTED
