"""A pymavlink connection to omni-sitl with bounded waits.

Every wait raises `Timeout` (a `GcsError`) with a message saying what did
not arrive; refusals raise `GcsError` with the vehicle's STATUSTEXT reason.
"""

import math
import os
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from . import units  # noqa: E402

mavutil.set_dialect("common")
MAV = mavutil.mavlink

# PX4 custom modes: name -> (main mode, sub mode), as DO_SET_MODE params 2, 3.
PX4_MODES = {
    "POSCTL": (3, 0),
    "TAKEOFF": (4, 2),
    "LOITER": (4, 3),
    "MISSION": (4, 4),
    "RTL": (4, 5),
    "LAND": (4, 6),
    "OFFBOARD": (6, 0),
}
INT_PARAM_TYPES = {MAV.MAV_PARAM_TYPE_UINT8, MAV.MAV_PARAM_TYPE_INT8, MAV.MAV_PARAM_TYPE_UINT16,
                   MAV.MAV_PARAM_TYPE_INT16, MAV.MAV_PARAM_TYPE_UINT32, MAV.MAV_PARAM_TYPE_INT32}


class GcsError(Exception):
    """A step that failed (refused, or not possible)."""


class Timeout(GcsError):
    """A wait that ran out."""


def enum_name(enum, value):
    """The MAVLink enum entry name of a value, e.g. MAV_RESULT_DENIED."""
    entry = MAV.enums.get(enum, {}).get(value)
    return entry.name if entry is not None else f"{enum} {value}"


class Link:
    """A pymavlink connection: the newest message of each type is kept in
    `latest`, STATUSTEXTs in `texts` (and printed when `verbose`)."""

    def __init__(self, url, timeout=10.0, verbose=True, target=(1, 1)):
        self.url, self.timeout, self.verbose = url, timeout, verbose
        self.target_system, self.target_component = target
        self.m = mavutil.mavlink_connection(url, source_system=255, source_component=190, dialect="common")
        self.mav = self.m.mav
        self.latest, self.texts = {}, []
        self._boot = None  # (time_boot_ms, wall time it arrived)

    def close(self):
        self.m.close()

    # -- receiving -------------------------------------------------------
    def _seen(self, msg):
        kind = msg.get_type()
        self.latest[kind] = msg
        if kind == "STATUSTEXT":
            text = msg.text
            if getattr(msg, "id", 0):  # MAVLink 2 chunks: join those of one id
                self._chunks = getattr(self, "_chunks", {})
                text = self._chunks.get(msg.id, "") + text
                if len(msg.text) == 50:
                    self._chunks[msg.id] = text
                    return
                self._chunks.pop(msg.id, None)
            self.texts.append(text)
            if self.verbose:
                print(f"    vehicle: {text}", flush=True)
        if msg.get_srcSystem() == self.target_system and hasattr(msg, "time_boot_ms") and kind != "HEARTBEAT":
            if self._boot is None or msg.time_boot_ms >= self._boot[0]:
                self._boot = (msg.time_boot_ms, time.time())

    def poll(self):
        """Reads everything queued without waiting; returns the messages."""
        got = []
        while (msg := self.m.recv_match(blocking=False)) is not None:
            self._seen(msg)
            got.append(msg)
        return got

    def recv(self, types=None, timeout=None, cond=None, what=None):
        """The next message of `types` (str, list or None = any) meeting
        `cond`; raises Timeout after `timeout` s (default: the link's)."""
        if isinstance(types, str):
            types = [types]
        timeout = self.timeout if timeout is None else timeout
        end = time.time() + timeout
        while True:
            left = end - time.time()
            if left <= 0:
                raise Timeout(f"no {what or '/'.join(types or ['message'])} within {timeout:g} s")
            msg = self.m.recv_match(blocking=True, timeout=min(left, 0.5))
            if msg is None:
                continue
            self._seen(msg)
            if (types is None or msg.get_type() in types) and (cond is None or cond(msg)):
                return msg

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
        return self.latest.get(kind) or self.recv(kind, timeout)

    def wait_until(self, cond, what, timeout=None, types=None):
        """Reads messages until cond(msg) is true; Timeout naming `what`."""
        return self.recv(types, timeout, cond=cond, what=what)

    def sim_time(self):
        """The vehicle's clock, s: the newest time_boot_ms, advanced by the
        wall time since it arrived times `speed` (set by the caller)."""
        self.poll()
        if self._boot is None:
            self.recv("ATTITUDE", what="vehicle time (ATTITUDE)")
        ms, wall = self._boot
        return ms / 1000.0 + min(time.time() - wall, 0.5) * getattr(self, "speed", 1.0)

    def stream(self, seconds, send, rate=30.0, speed=None, what="setpoint stream"):
        """Calls send(t) at `rate` Hz of simulation time, t = simulation
        seconds since the start, until the vehicle's clock advanced `seconds`.
        Wall time bounded (10x the expected plus the link timeout)."""
        speed = speed or getattr(self, "speed", 1.0)
        t0 = self.sim_time()
        wall_end = time.time() + 10 * seconds / speed + self.timeout
        period = 1.0 / (rate * speed)
        next_wall = time.time()
        while True:
            t = self.sim_time() - t0
            if t >= seconds:
                return
            if time.time() > wall_end:
                raise Timeout(f"{what}: the vehicle clock did not advance {seconds:g} s")
            send(t)
            next_wall += period
            delay = next_wall - time.time()
            if delay > 0:
                time.sleep(delay)
            else:
                next_wall = time.time()

    # -- commands --------------------------------------------------------
    def command_long(self, cmd, *params, timeout=None):
        """Sends COMMAND_LONG; returns (MAV_RESULT, STATUSTEXTs seen with it)."""
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        start = len(self.texts)
        self.mav.command_long_send(self.target_system, self.target_component, cmd, 0, *p)
        ack = self.recv("COMMAND_ACK", timeout, cond=lambda m: m.command == cmd,
                        what=f"COMMAND_ACK for {enum_name('MAV_CMD', cmd)}")
        # A refusal's reason follows its ack within the same tick.
        if ack.result != MAV.MAV_RESULT_ACCEPTED:
            try:
                self.recv("STATUSTEXT", 0.3)
            except Timeout:
                pass
        return ack.result, self.texts[start:]

    def command(self, cmd, *params, timeout=None):
        """COMMAND_LONG that must be accepted: GcsError with the reason otherwise."""
        result, texts = self.command_long(cmd, *params, timeout=timeout)
        if result != MAV.MAV_RESULT_ACCEPTED:
            why = f": {'; '.join(texts)}" if texts else ""
            raise GcsError(f"{enum_name('MAV_CMD', cmd)} refused ({enum_name('MAV_RESULT', result)}){why}")
        return result

    def set_mode(self, name):
        """DO_SET_MODE to a PX4 mode by name (see PX4_MODES)."""
        try:
            main, sub = PX4_MODES[name.upper()]
        except KeyError:
            raise GcsError(f"unknown mode {name!r} (known: {', '.join(PX4_MODES)})") from None
        return self.command(MAV.MAV_CMD_DO_SET_MODE, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub)

    def mode(self):
        """The PX4 mode name from the newest heartbeat."""
        self.poll()
        return self.m.flightmode

    def armed(self):
        self.poll()
        return self.m.motors_armed()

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
        return self.recv("PARAM_VALUE", timeout, cond=lambda m: m.param_id == name, what=f"PARAM_VALUE {name}")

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
        pv = self.recv("PARAM_VALUE", timeout, cond=lambda m: m.param_id == name, what=f"PARAM_VALUE {name}")
        now = self.decode_param(pv)
        texts = [t for t in self.texts[start:] if name in t]
        refused = next((t for t in texts if "refused" in t), None)
        if refused is None and now != (int(float(value)) if ptype in INT_PARAM_TYPES else
                                       units.param_to_float32(float(value))):
            refused = texts[0] if texts else f"{name} stayed {now}"
        return now, refused

    def param_list(self, timeout=None):
        """All parameters: {name: value}, in the vehicle's order."""
        self.mav.param_request_list_send(self.target_system, self.target_component)
        seen, count = {}, None
        while count is None or len(seen) < count:
            pv = self.recv("PARAM_VALUE", timeout, what=f"PARAM_VALUE ({len(seen)} of {count or '?'} so far)")
            count = pv.param_count
            seen[pv.param_index] = (pv.param_id, self.decode_param(pv))
        return dict(seen[i] for i in sorted(seen))
