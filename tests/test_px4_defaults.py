"""What PX4 users' tools see at connect and in a log, as against PX4 SITL:
no geofence by default (GF_MAX_HOR_DIST / GF_MAX_VER_DIST 0, GF_ACTION 1:
MAVSDK's goto.py flies 190 m and used to hit a 100 m fence), SYS_STATUS's
geofence bit healthy unless breached (MAVProxy said "fence breach" at
connect), the relative altitude 0 before arming as after, and a tlog that
pymavlink's own `mavloss` reads as one link's traffic."""

import math
import re
import struct
import subprocess
import sys
from pathlib import Path

from omnigcs import MAV, units

GEOFENCE = MAV.MAV_SYS_STATUS_GEOFENCE


def test_geofence_is_off_by_default_and_its_health_bit_is_set(sitl):
    assert sitl.param_get("GF_MAX_HOR_DIST") == 0.0
    assert sitl.param_get("GF_MAX_VER_DIST") == 0.0
    assert sitl.param_get("GF_ACTION") == 1
    st = sitl.recv("SYS_STATUS", fresh=True)
    assert st.onboard_control_sensors_health & GEOFENCE, "healthy: no breach"
    assert not st.onboard_control_sensors_present & GEOFENCE, "no fence set"
    now, refused = sitl.param_set("GF_MAX_HOR_DIST", 50.0)
    assert refused is None
    st = sitl.recv("SYS_STATUS", fresh=True)
    assert st.onboard_control_sensors_present & GEOFENCE and st.onboard_control_sensors_health & GEOFENCE


def test_relative_altitude_is_zero_on_the_ground_before_and_after_arming(sitl):
    before = sitl.recv("GLOBAL_POSITION_INT", fresh=True)
    assert abs(before.relative_alt) < 20, before.relative_alt  # mm
    assert sitl.command_long(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)[0] == MAV.MAV_RESULT_ACCEPTED
    after = sitl.recv("GLOBAL_POSITION_INT", fresh=True)
    assert abs(after.relative_alt) < 20, after.relative_alt
    home = sitl.state("HOME_POSITION")
    assert abs(home.altitude - before.alt) < 20, (home.altitude, before.alt)


def raw_frames(path):
    """(system, sequence, message id) of every MAVLink 2 frame of a tlog
    (each frame after an 8-byte timestamp), parsed without a dialect."""
    data, i, out = path.read_bytes(), 0, []
    while i + 8 + 12 <= len(data):
        f = data[i + 8:]
        assert f[0] == 0xFD, f"not a MAVLink 2 frame at byte {i + 8}"
        length = 12 + f[1] + (13 if f[2] & 1 else 0)
        out.append((f[5], f[4], int.from_bytes(f[7:10], "little")))
        i += 8 + length
    return out


def test_the_tlog_is_one_links_traffic_and_mavloss_reads_it(start_sitl, tmp_path):
    tlog = tmp_path / "flight.tlog"
    sitl = start_sitl("--tlog", str(tlog), links=2)
    a, b = sitl.connect(0, verbose=False), sitl.connect(1, verbose=False)
    for link in (a, b):
        link.pump(sim=3.0, timeout=20)
    sitl.stop()
    frames = [f for f in raw_frames(tlog) if f[0] == 1]
    gaps = [(x[1], y[1]) for x, y in zip(frames, frames[1:]) if (x[1] + 1) % 256 != y[1]]
    assert len(frames) > 300 and not gaps, (len(frames), gaps[:10])
    mavloss = Path(sys.executable).with_name("mavloss.py")
    out = subprocess.run([sys.executable, str(mavloss), str(tlog)], capture_output=True, text=True,
                         timeout=60).stdout
    print(out)
    m = re.search(r"(\d+) packets, (\d+) lost ([\d.]+)%", out)
    assert m, out
    # pymavlink has no ESC_STATUS (291) in any dialect: those frames are
    # what mavloss counts as lost, and nothing else (it said 95 % when
    # both links were in one file).
    unknown = sum(1 for f in frames if f[2] == 291)
    assert int(m.group(2)) == unknown, (out, unknown)
    assert int(m.group(1)) + unknown == len(frames), (out, len(frames))


def test_protocol_version_set_home_and_change_speed_are_answered_as_px4(hover):
    """MAV_CMD_REQUEST_PROTOCOL_VERSION (QGroundControl falls back to
    MAVLink 1 without it), DO_SET_HOME (here, and at a point), and
    DO_CHANGE_SPEED outside a mission (the repositioning flies at it)."""
    sitl, home = hover
    result, _ = sitl.command_long(MAV.MAV_CMD_REQUEST_PROTOCOL_VERSION, 1)
    assert result == MAV.MAV_RESULT_ACCEPTED
    # pymavlink's dialects lack PROTOCOL_VERSION (300): read its frame.
    pv = bytes(sitl.recv("UNKNOWN_300").get_msgbuf())
    payload = pv[10:10 + pv[1]].ljust(22, b"\0")
    assert struct.unpack_from("<3H", payload) == (200, 200, 200), payload
    result, _ = sitl.command_long(MAV.MAV_CMD_REQUEST_MESSAGE, 300)
    assert result == MAV.MAV_RESULT_ACCEPTED
    sitl.recv("UNKNOWN_300")
    # Home at a point 10 m north (param5-7), then back where the vehicle is.
    h = sitl.state("HOME_POSITION")
    lat = h.latitude * 1e-7 + 10.0 / 111_195.0
    result, _ = sitl.command_long(MAV.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, lat, h.longitude * 1e-7, h.altitude / 1e3)
    assert result == MAV.MAV_RESULT_ACCEPTED
    moved = sitl.recv("HOME_POSITION", fresh=True, cond=lambda m: abs(m.x - h.x) > 1.0)
    assert abs((moved.x - h.x) - 10.0) < 0.1, (moved.x, h.x)
    assert sitl.command_long(MAV.MAV_CMD_DO_SET_HOME, 1)[0] == MAV.MAV_RESULT_ACCEPTED
    assert sitl.command_long(MAV.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, math.nan, 0, 0)[0] == MAV.MAV_RESULT_DENIED
    # 1 m/s instead of REF_VEL_MAX (3 m/s) for a 6 m repositioning.
    assert sitl.command_long(MAV.MAV_CMD_DO_CHANGE_SPEED, 1, 1.0, -1)[0] == MAV.MAV_RESULT_ACCEPTED
    assert sitl.command_long(MAV.MAV_CMD_DO_CHANGE_SPEED, 1, 50.0, -1)[0] == MAV.MAV_RESULT_DENIED
    pos = sitl.position()
    lat, lon = units.ned_to_latlon(pos.x + 6.0, pos.y, h.latitude, h.longitude)
    sitl.mav.command_int_send(1, 1, MAV.MAV_FRAME_GLOBAL, MAV.MAV_CMD_DO_REPOSITION, 0, 0,
                              -1, 0, 0, math.nan, lat, lon, h.altitude / 1e3 + 2.0)
    seen = []
    sitl.pump(sim=4.0, timeout=20, keep=seen)
    speeds = [math.hypot(m.vx, m.vy) for m in seen if m.get_type() == "LOCAL_POSITION_NED"]
    # The reference flies at 1 m/s; the tracking overshoots it by ~11 %.
    assert speeds and 0.9 < max(speeds) < 1.2, max(speeds, default=None)


def crc32_part(crc, data):
    """PX4's and QGroundControl's parameter CRC, written from the polynomial
    (reflected 0xEDB88320, no inversions)."""
    for b in data:
        c = (crc ^ b) & 0xFF
        for _ in range(8):
            c = (0xEDB88320 ^ (c >> 1)) if c & 1 else c >> 1
        crc = c ^ (crc >> 8)
    return crc


def value_bytes(pv):
    """The 4 bytes of a PARAM_VALUE's param_value as sent (its frame's
    first payload field), not as pymavlink's float decodes them."""
    buf = bytes(pv.get_msgbuf())
    return buf[10:14]


def qgc_hash(values):
    """_HASH_CHECK as QGroundControl computes it over its cache: names in
    byte order, each its name then its value's 4 bytes."""
    crc = 0
    for name in sorted(values, key=str.encode):
        crc = crc32_part(crc32_part(crc, name.encode()), value_bytes(values[name]))
    return crc


def test_qgroundcontrol_reads_a_set_up_vehicle_and_its_hash_matches_a_full_read(sitl):
    """QGroundControl's PX4 plugin counts a vehicle set up when SYS_AUTOSTART,
    CAL_ACC0_ID and CAL_GYRO0_ID are not 0, SYS_HAS_MAG is 0 (or a mag id
    set), COM_RC_IN_MODE is 1 (no RC) and the BAT1_* are set; it caches the
    parameters by PX4's _HASH_CHECK, sent first in a list, and stops the list
    with a PARAM_SET of it."""
    values = sitl.param_values()
    got = {name: sitl.decode_param(pv) for name, pv in values.items()}
    assert got["SYS_AUTOSTART"] != 0 and got["CAL_ACC0_ID"] != 0 and got["CAL_GYRO0_ID"] != 0
    assert got["SYS_HAS_MAG"] == 0 and got["COM_RC_IN_MODE"] == 1 and got["SYS_HITL"] == 0
    assert got["BAT1_N_CELLS"] == 4 and got["BAT1_V_CHARGED"] > got["BAT1_V_EMPTY"] > 0
    assert got["BAT1_CAPACITY"] == 5000.0 and got["MAV_SYS_ID"] == 1
    # The hash came first, as PX4 sends it, and is that of the full read.
    h = sitl.hash_check
    assert h is not None and h.param_type == MAV.MAV_PARAM_TYPE_UINT32 and h.param_index == 65535
    sent = int.from_bytes(value_bytes(h), "little")
    assert sent == qgc_hash(values), (hex(sent), hex(qgc_hash(values)))
    # Read by name too; a change of one parameter changes it as QGC's would.
    sitl.mav.param_request_read_send(1, 1, b"_HASH_CHECK", -1)
    again = sitl.recv("PARAM_VALUE", cond=lambda m: m.param_id == "_HASH_CHECK", fresh=True)
    assert int.from_bytes(value_bytes(again), "little") == sent
    assert sitl.param_set("MPC_LAND_SPEED", 0.7)[1] is None
    values["MPC_LAND_SPEED"] = sitl.param_get_msg("MPC_LAND_SPEED")
    sitl.mav.param_request_read_send(1, 1, b"_HASH_CHECK", -1)
    changed = sitl.recv("PARAM_VALUE", cond=lambda m: m.param_id == "_HASH_CHECK", fresh=True)
    assert int.from_bytes(value_bytes(changed), "little") == qgc_hash(values) != sent
    # What the vehicle is cannot be set to something else, and says why.
    now, refused = sitl.param_set("SYS_AUTOSTART", 4001)
    assert now == got["SYS_AUTOSTART"] and refused and "outside" in refused, refused
    # A PARAM_SET of _HASH_CHECK (QGC's cache was good) ends a list (the
    # unit test in param.rs shows it; a list here is over within a tick):
    # it is no parameter, so neither echoed nor refused.
    start = len(sitl.texts)
    sitl.mav.param_set_send(1, 1, b"_HASH_CHECK", h.param_value, MAV.MAV_PARAM_TYPE_UINT32)
    seen = []
    sitl.pump(sim=1.0, keep=seen)
    assert not [m for m in seen if m.get_type() == "PARAM_VALUE"]
    assert not sitl.texts[start:], sitl.texts[start:]
