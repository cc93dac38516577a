"""A pymavlink connection to omni-sitl with bounded waits.

Every wait raises `Timeout` (a `GcsError`) with a message saying what did
not arrive; refusals raise `GcsError` with the vehicle's STATUSTEXT reason.
"""

import collections
import math
import os
import struct
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from . import units  # noqa: E402

mavutil.set_dialect("common")
MAV = mavutil.mavlink

# PX4 custom modes: name -> (main mode, sub mode), as DO_SET_MODE params 2, 3.
PX4_MODES = {
    "POSCTL": (3, 0),
    "ORBIT": (3, 1),
    "TAKEOFF": (4, 2),
    "LOITER": (4, 3),
    "MISSION": (4, 4),
    "RTL": (4, 5),
    "LAND": (4, 6),
    "OFFBOARD": (6, 0),
}
MODE_NAMES = {modes: name for name, modes in PX4_MODES.items()}
INT_PARAM_TYPES = {MAV.MAV_PARAM_TYPE_UINT8, MAV.MAV_PARAM_TYPE_INT8, MAV.MAV_PARAM_TYPE_UINT16,
                   MAV.MAV_PARAM_TYPE_INT16, MAV.MAV_PARAM_TYPE_UINT32, MAV.MAV_PARAM_TYPE_INT32}
ESC_STATUS_ID = 291
EscStatus = collections.namedtuple("EscStatus", "system time_usec rpm index")


class GcsError(Exception):
    """A step that failed (refused, or not possible)."""


class Timeout(GcsError):
    """A wait that ran out."""


def enum_name(enum, value):
    """The MAVLink enum entry name of a value, e.g. MAV_RESULT_DENIED."""
    entry = MAV.enums.get(enum, {}).get(value)
    return entry.name if entry is not None else f"{enum} {value}"


def mode_of(hb):
    """The PX4 mode name (a PX4_MODES key) of a HEARTBEAT's custom_mode;
    "main.sub" for a mode not in PX4_MODES."""
    main, sub = (hb.custom_mode >> 16) & 0xFF, (hb.custom_mode >> 24) & 0xFF
    return MODE_NAMES.get((main, sub), f"{main}.{sub}")


def esc_status(msg):
    """An ESC_STATUS as EscStatus(system, time_usec, rpm[4], index); None for
    any other message. pymavlink's common dialect lacks ESC_STATUS, so it
    arrives as UNKNOWN_291 and is decoded here from its MAVLink 2 frame
    (0xFD, len, flags, flags, seq, sys, comp, id24, payload with trailing
    zeros trimmed: time_usec u64, rpm i32[4], voltage f32[4], current
    f32[4], index u8)."""
    if msg.get_type() == "ESC_STATUS":
        return EscStatus(msg.get_srcSystem(), msg.time_usec, tuple(msg.rpm), msg.index)
    if not msg.get_type().startswith("UNKNOWN_"):
        return None
    buf = bytes(msg.get_msgbuf())
    if len(buf) < 12 or buf[0] != 0xFD or int.from_bytes(buf[7:10], "little") != ESC_STATUS_ID:
        return None
    raw = buf[10:10 + buf[1]].ljust(57, b"\0")
    time_usec, = struct.unpack_from("<Q", raw, 0)
    return EscStatus(buf[5], time_usec, struct.unpack_from("<4i", raw, 8), raw[56])


class Link:
    """A pymavlink connection to the vehicle `target` (system, component).

    Every message read, by whichever method, is registered once as it
    arrives: `latest` (the newest of each type), `texts` (STATUSTEXTs, chunks
    joined; printed when `verbose`), `track` ((t, x, y, z) of every
    LOCAL_POSITION_NED, t its time_boot_ms in s), `t` (the vehicle's clock:
    the newest time_boot_ms, s) and, with `log`, `log` ((t, message) of
    every message in arrival order, t the newest stamp at or before it).
    What command_long reads besides its ack is set aside (`aside`) for the
    next reader, so that nothing is lost to it. `speed`: the SITL's speed
    factor, to pace streams."""

    def __init__(self, url, timeout=10.0, verbose=True, target=(1, 1), source=(255, 190), speed=1.0, log=False):
        self.url, self.timeout, self.verbose, self.speed = url, timeout, verbose, speed
        self.target_system, self.target_component = target
        self.m = mavutil.mavlink_connection(url, source_system=source[0], source_component=source[1],
                                            dialect="common")
        self.mav = self.m.mav
        self.latest, self.texts, self.track = {}, [], []
        self.log = [] if log else None
        self.t = None
        self.aside = collections.deque()
        self.hash_check = None  # the last _HASH_CHECK PARAM_VALUE seen by param_values
        self._chunks = {}
        self.m.message_hooks.append(lambda _conn, msg: self._seen(msg))

    def close(self):
        self.m.close()

    # -- receiving -------------------------------------------------------
    def _seen(self, msg):
        kind = msg.get_type()
        if kind == "BAD_DATA":
            return
        self.latest[kind] = msg
        if msg.get_srcSystem() == self.target_system and hasattr(msg, "time_boot_ms"):
            self.t = msg.time_boot_ms / 1000.0
        if self.log is not None:
            self.log.append((self.t, msg))
        if kind == "LOCAL_POSITION_NED":
            self.track.append((msg.time_boot_ms / 1000.0, msg.x, msg.y, msg.z))
        elif kind == "STATUSTEXT":
            text = msg.text
            if getattr(msg, "id", 0):  # MAVLink 2 chunks: join those of one id
                text = self._chunks.pop(msg.id, "") + text
                if len(msg.text) == 50:
                    self._chunks[msg.id] = text
                    return
            self.texts.append(text)
            if self.verbose:
                print(f"    vehicle: {text}", flush=True)

    def read(self, timeout=0.0, fresh=False):
        """The next message: the oldest one set aside (unless `fresh`), else
        one from the socket within `timeout` s; None if none came."""
        if self.aside and not fresh:
            return self.aside.popleft()
        end = time.time() + timeout
        while True:
            left = end - time.time()
            msg = self.m.recv_match(blocking=True, timeout=left) if left > 0 else self.m.recv_match()
            if msg is None or msg.get_type() != "BAD_DATA":
                return msg

    def poll(self):
        """Reads everything queued in the socket without waiting."""
        while self.read(fresh=True) is not None:
            pass

    def pump(self, until=None, sim=None, send=None, rate=50.0, timeout=None, what=None, fresh=False, keep=None):
        """Reads messages until until(msg) is true (returns that message) or,
        with `sim`, until the vehicle's clock has advanced `sim` s (returns
        the message that showed it). Meanwhile calls send(t), t the vehicle
        seconds since the start, `rate` times per vehicle second (paced by
        `speed`). Timeout after `timeout` wall s (default: the link's, plus
        ten times the expected wall time of `sim`). `fresh`: leave what was
        set aside; `keep`: a list that gets every message read."""
        if timeout is None:
            timeout = self.timeout + (10 * sim / self.speed if sim else 0.0)
        if until is None and sim is not None:
            why = f"{what or 'waiting'}: the vehicle clock did not advance {sim:g} s within {timeout:g} s"
        else:
            why = f"no {what or 'condition'} within {timeout:g} s"
        start, end = self.t, time.time() + timeout
        period, next_send = 1.0 / (rate * self.speed), time.time()
        while True:
            now = time.time()
            if now >= end:
                raise Timeout(why)
            if send is not None and now >= next_send:
                send(0.0 if start is None else self.t - start)
                next_send = max(next_send + period, now)
            msg = self.read(max(min(end, next_send if send is not None else end) - time.time(), 0.0005), fresh)
            if msg is None:
                continue
            if keep is not None:
                keep.append(msg)
            if until is not None and until(msg):
                return msg
            if start is None:
                start = self.t
            if sim is not None and start is not None and self.t - start >= sim:
                return msg

    def recv(self, types=None, timeout=None, cond=None, what=None, fresh=False):
        """The next message of `types` (str, list or None = any) meeting
        `cond`; raises Timeout after `timeout` s (default: the link's)."""
        if isinstance(types, str):
            types = [types]
        return self.pump(lambda m: (types is None or m.get_type() in types) and (cond is None or cond(m)),
                         timeout=timeout, what=what or "/".join(types or ["message"]), fresh=fresh)

    def wait_until(self, cond, what, timeout=None, types=None):
        """Reads messages until cond(msg) is true; Timeout naming `what`."""
        return self.recv(types, timeout, cond=cond, what=what)

    def wait_text(self, needle, after=0, timeout=None):
        """The first STATUSTEXT from texts[after] on containing `needle`,
        waiting for it if it has not come yet."""
        def found():
            return next((t for t in self.texts[after:] if needle in t), None)
        if found() is None:
            self.pump(lambda m: m.get_type() == "STATUSTEXT" and found() is not None, timeout=timeout,
                      what=f"STATUSTEXT with {needle!r}")
        return found()

    def absent(self, types, seconds, cond=None):
        """None if no new message of `types` meeting cond arrives within
        `seconds`; else the first that did."""
        try:
            return self.recv(types, seconds, cond, fresh=True)
        except Timeout:
            return None

    def wait_heartbeat(self, timeout=None):
        timeout = self.timeout if timeout is None else timeout
        try:
            hb = self.recv("HEARTBEAT", timeout, cond=lambda m: m.get_srcSystem() == self.target_system)
        except Timeout:
            raise Timeout(f"no heartbeat on {self.url} within {timeout:g} s (is omni-sitl run started?)") from None
        self.m.target_system, self.m.target_component = self.target_system, self.target_component
        return hb

    def state(self, kind, timeout=None):
        """The current value of a telemetry message (queued ones read first)."""
        self.latest.pop(kind, None)
        self.poll()
        return self.latest.get(kind) or self.recv(kind, timeout, fresh=True)

    def position(self, timeout=None):
        """The current LOCAL_POSITION_NED."""
        return self.state("LOCAL_POSITION_NED", timeout)

    def sim_time(self):
        """The vehicle's clock, s: the newest time_boot_ms once what is
        queued is read (waits for one if none came yet)."""
        self.poll()
        if self.t is None:
            self.recv(cond=lambda m: self.t is not None, what="vehicle time (a time_boot_ms)")
        return self.t

    # -- the log ---------------------------------------------------------
    def _log(self):
        if self.log is None:
            raise GcsError("this Link keeps no log (open it with log=True)")
        return self.log

    def logged(self, kind, after=0):
        """(t, message) of every logged message of `kind` from log index `after` on."""
        return [(t, m) for t, m in self._log()[after:] if m.get_type() == kind]

    def find(self, kind, cond=None, after=0):
        """Log index of the first message of `kind` meeting `cond` from index
        `after` on; None if there is none."""
        log = self._log()
        return next((i for i in range(after, len(log)) if log[i][1].get_type() == kind
                     and (cond is None or cond(log[i][1]))), None)

    def when(self, i):
        """(newest stamp before, first stamp after) log entry i, s: the
        vehicle time of an unstamped message (a STATUSTEXT) lies between."""
        log = self._log()
        return log[i][0], next((t for t, m in log[i + 1:] if hasattr(m, "time_boot_ms")), None)

    def heartbeats(self, t0=None, t1=None):
        """(t, mode, armed) of the vehicle's logged HEARTBEATs from vehicle time t0 to t1."""
        return [(t, mode_of(m), bool(m.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED))
                for t, m in self.logged("HEARTBEAT") if m.get_srcSystem() == self.target_system
                and (t0 is None or (t is not None and t >= t0)) and (t1 is None or (t is not None and t <= t1))]

    def between(self, t0, t1=math.inf):
        """The track's (t, x, y, z) from vehicle time t0 to t1."""
        return [p for p in self.track if t0 <= p[0] <= t1]

    # -- sending ---------------------------------------------------------
    def send_timed(self, *msgs):
        """Sends `msgs` and a TIMESYNC in one datagram; returns the vehicle
        time (s) of the tick that took them all: the reply's tc1."""
        key = int(time.time() * 1e6) & 0x7FFFFFFF
        buf = b""
        for msg in list(msgs) + [MAV.MAVLink_timesync_message(0, key)]:
            buf += msg.pack(self.mav)
            self.mav.seq = (self.mav.seq + 1) % 256
        self.m.write(buf)
        reply = self.recv("TIMESYNC", cond=lambda m: m.ts1 == key and m.tc1 != 0, what="TIMESYNC reply")
        return reply.tc1 / 1e9

    def command_long(self, cmd, *params, send=None, rate=50.0, timeout=None):
        """Sends COMMAND_LONG; returns (MAV_RESULT, STATUSTEXTs that came
        with it). The vehicle sends a tick's replies before its telemetry,
        so these are the texts up to the first stamped message after the
        ack. What is read besides the ack is set aside for the next reader.
        `send`, `rate`: a stream kept up meanwhile (see pump)."""
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        start = len(self.texts)
        self.mav.command_long_send(self.target_system, self.target_component, cmd, 0, *p)
        return self._answer(cmd, start, send, rate, timeout)

    def command_int(self, cmd, frame, params=(0, 0, 0, 0), x=0, y=0, z=0.0, timeout=None):
        """Sends COMMAND_INT (x, y as sent: 1e-7 degree integers in the
        global frames); returns (MAV_RESULT, STATUSTEXTs with it), as
        command_long."""
        p = [float(v) for v in params] + [0.0] * (4 - len(params))
        start = len(self.texts)
        self.mav.command_int_send(self.target_system, self.target_component, frame, cmd, 0, 0, *p,
                                  int(x), int(y), float(z))
        return self._answer(cmd, start, None, 50.0, timeout)

    def _answer(self, cmd, start, send, rate, timeout):
        """The COMMAND_ACK of `cmd` and the texts since texts[start]."""
        kept, ack = [], None
        try:
            ack = self.pump(lambda m: m.get_type() == "COMMAND_ACK" and m.command == cmd, send=send, rate=rate,
                            timeout=timeout, what=f"COMMAND_ACK for {enum_name('MAV_CMD', cmd)}", fresh=True,
                            keep=kept)
            self.pump(lambda m: hasattr(m, "time_boot_ms"), send=send, rate=rate, timeout=timeout,
                      what="telemetry after the COMMAND_ACK", fresh=True, keep=kept)
        finally:
            self.aside.extend(m for m in kept if m is not ack)
        return ack.result, self.texts[start:]

    def command(self, cmd, *params, send=None, timeout=None):
        """COMMAND_LONG that must be accepted: GcsError with the reason otherwise."""
        result, texts = self.command_long(cmd, *params, send=send, timeout=timeout)
        if result != MAV.MAV_RESULT_ACCEPTED:
            why = f": {'; '.join(texts)}" if texts else ""
            raise GcsError(f"{enum_name('MAV_CMD', cmd)} refused ({enum_name('MAV_RESULT', result)}){why}")
        return result

    def set_mode(self, name, send=None):
        """DO_SET_MODE to a PX4 mode by name (see PX4_MODES)."""
        try:
            main, sub = PX4_MODES[name.upper()]
        except KeyError:
            raise GcsError(f"unknown mode {name!r} (known: {', '.join(PX4_MODES)})") from None
        return self.command(MAV.MAV_CMD_DO_SET_MODE, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub, send=send)

    def mode(self):
        """The PX4 mode name from the newest heartbeat."""
        self.poll()
        return mode_of(self.latest["HEARTBEAT"])

    def armed(self):
        """Whether the newest heartbeat says armed."""
        self.poll()
        return bool(self.latest["HEARTBEAT"].base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED)

    def arm(self, force=False):
        self.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196 if force else 0)
        self.wait_until(lambda m: m.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED, "armed heartbeat", types="HEARTBEAT")

    def disarm(self, force=False):
        self.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196 if force else 0)

    def wait_disarmed(self, timeout=None):
        return self.wait_until(lambda m: m.get_srcSystem() == self.target_system
                               and not m.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED,
                               "disarm", timeout, types="HEARTBEAT")

    def land(self, timeout=None):
        """AUTO.LAND, then waits for the disarm that follows touchdown."""
        print("landing", flush=True)
        self.set_mode("LAND")
        self.wait_disarmed(timeout)

    def takeoff(self, altitude, timeout=None, tolerance=0.05):
        """Sets MIS_TAKEOFF_ALT, NAV_TAKEOFF, waits until at `altitude` m above the ground."""
        self.param_set("MIS_TAKEOFF_ALT", altitude)
        self.command(MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, math.nan)
        z = units.REST_Z - altitude
        return self.wait_until(lambda m: abs(m.z - z) < tolerance, f"takeoff to {altitude:g} m",
                               timeout, types="LOCAL_POSITION_NED")

    # -- parameters ------------------------------------------------------
    @staticmethod
    def decode_param(msg):
        """A PARAM_VALUE's value: int for integer types (bytewise), else float."""
        if msg.param_type in INT_PARAM_TYPES:
            return units.param_to_int(msg.param_value)
        return msg.param_value

    def param_get_msg(self, name, timeout=None):
        self.mav.param_request_read_send(self.target_system, self.target_component, name.encode(), -1)
        return self.recv("PARAM_VALUE", timeout, cond=lambda m: m.param_id == name, what=f"PARAM_VALUE {name}",
                         fresh=True)

    def param_get(self, name, timeout=None):
        return self.decode_param(self.param_get_msg(name, timeout))

    def param_set(self, name, value, timeout=None):
        """Sets a parameter (its type read first); returns (value now, refusal
        text or None). A refused set is echoed unchanged with a STATUSTEXT."""
        ptype = self.param_get_msg(name, timeout).param_type
        if ptype in INT_PARAM_TYPES:
            if float(value) != int(float(value)):
                return self.param_get(name), f"{name} is an integer parameter, {value} is not an integer"
            wire = units.int_to_param(int(float(value)))
        else:
            wire = float(value)
        start = len(self.texts)
        self.mav.param_set_send(self.target_system, self.target_component, name.encode(), wire, ptype)
        pv = self.recv("PARAM_VALUE", timeout, cond=lambda m: m.param_id == name, what=f"PARAM_VALUE {name}",
                       fresh=True)
        now = self.decode_param(pv)
        texts = [t for t in self.texts[start:] if name in t]
        refused = next((t for t in texts if "refused" in t), None)
        if refused is None and now != (int(float(value)) if ptype in INT_PARAM_TYPES else
                                       units.param_to_float32(float(value))):
            refused = texts[0] if texts else f"{name} stayed {now}"
        return now, refused

    def param_values(self, timeout=None):
        """Every parameter's PARAM_VALUE: {name: message}, in the vehicle's
        order. PX4's `_HASH_CHECK` (index 65535, before the list) is not a
        parameter: its PARAM_VALUE is kept as `self.hash_check`."""
        self.mav.param_request_list_send(self.target_system, self.target_component)
        seen, count = {}, None
        while count is None or len(seen) < count:
            pv = self.recv("PARAM_VALUE", timeout, what=f"PARAM_VALUE ({len(seen)} of {count or '?'} so far)",
                           fresh=True)
            if pv.param_id == "_HASH_CHECK":
                self.hash_check = pv
                continue
            count = pv.param_count
            seen[pv.param_index] = pv
        return {seen[i].param_id: seen[i] for i in sorted(seen)}

    def param_list(self, timeout=None):
        """All parameters: {name: value}, in the vehicle's order."""
        return {name: self.decode_param(pv) for name, pv in self.param_values(timeout).items()}


def connect(url, timeout=10.0, speed=1.0, verbose=True, **kw):
    """A Link (see Link for `kw`) to the vehicle once its heartbeat arrived
    (Timeout otherwise); `verbose` also prints that it connected. `speed`:
    the SITL's speed factor, used to pace streams."""
    link = Link(url, timeout, verbose, speed=speed, **kw)
    try:
        link.wait_heartbeat()
    except Timeout:
        link.close()
        raise
    if verbose:
        print(f"connected: system {link.target_system}, mode {link.mode()}", flush=True)
    return link
