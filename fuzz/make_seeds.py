"""Writes the fuzzer's seed inputs (fuzz/seeds/): one valid message of each
kind the gateway handles, in the harness's structured form
(byte 0 = 1, then [id u16 LE][len u8][payload] per frame)."""
import os
import struct
from pathlib import Path

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as m  # noqa: E402

mav = m.MAVLink(None, srcSystem=255, srcComponent=190)
nan = float("nan")
C = m.MAV_CMD_COMPONENT_ARM_DISARM
seeds = {
    "heartbeat": [mav.heartbeat_encode(6, 8, 0, 0, 4)],
    "arm_takeoff": [mav.command_long_encode(1, 1, C, 0, 1, 0, 0, 0, 0, 0, 0),
                    mav.command_long_encode(1, 1, m.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, nan, 0, 0, nan)],
    "set_mode_offboard": [mav.command_long_encode(1, 1, m.MAV_CMD_DO_SET_MODE, 0, 1, 6, 0, 0, 0, 0, 0)],
    "inject_failure": [mav.command_long_encode(1, 1, m.MAV_CMD_INJECT_FAILURE, 0, 101, 1, 3, 0, 0, 0, 0)],
    "request_message": [mav.command_long_encode(1, 1, m.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)],
    "interval": [mav.command_long_encode(1, 1, m.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 30, 1000, 0, 0, 0, 0, 0)],
    "storage": [mav.command_long_encode(1, 1, m.MAV_CMD_PREFLIGHT_STORAGE, 0, 2, 0, 0, 0, 0, 0, 0)],
    "reposition": [mav.command_int_encode(1, 1, 0, m.MAV_CMD_DO_REPOSITION, 0, 0, -1, 0, 0, nan,
                                          473977418, 85455939, 500)],
    "set_mode": [mav.set_mode_encode(1, 1, 4 << 16 | 3 << 24)],
    "param_set": [mav.param_set_encode(1, 1, b"POS_KP", 1.5, m.MAV_PARAM_TYPE_REAL32)],
    "param_read": [mav.param_request_read_encode(1, 1, b"", 3), mav.param_request_list_encode(1, 1)],
    "mission": [mav.mission_count_encode(1, 1, 2, 0),
                mav.mission_item_int_encode(1, 1, 0, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 16, 0, 1,
                                            0, 0, 0, nan, 473977418, 85455939, 2, 0),
                mav.mission_item_int_encode(1, 1, 1, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 21, 0, 1,
                                            0, 0, 0, nan, 473977418, 85455939, 0, 0),
                mav.command_long_encode(1, 1, m.MAV_CMD_MISSION_START, 0, 0, 0, 0, 0, 0, 0, 0)],
    "mission_read": [mav.mission_request_list_encode(1, 1, 0), mav.mission_request_int_encode(1, 1, 0, 0),
                     mav.mission_set_current_encode(1, 1, 1), mav.mission_clear_all_encode(1, 1, 0)],
    "offboard_local": [mav.set_position_target_local_ned_encode(0, 1, 1, 1, 0b0000_1111_1111_1000,
                                                                1, 0, -2, 0, 0, 0, 0, 0, 0, 0, 0)],
    "offboard_global": [mav.set_position_target_global_int_encode(0, 1, 1, 6, 0b0000_1111_1111_1000,
                                                                  473977418, 85455939, 2, 0, 0, 0,
                                                                  0, 0, 0, 0, 0)],
    "attitude": [mav.set_attitude_target_encode(0, 1, 1, 0b0000_0111, [0.966, 0.259, 0, 0], 0, 0, 0, 0.5)],
    "wrench": [mav.set_actuator_control_target_encode(0, 0, 1, 1, [0, 0, 0.1, 0, 0, -0.5, 0, 0])],
    "ping_timesync": [mav.ping_encode(1, 0, 0, 0), mav.timesync_encode(0, 5)],
}
out = Path(__file__).parent / "seeds"
out.mkdir(exist_ok=True)
for name, msgs in seeds.items():
    data = bytearray([1])
    for msg in msgs:
        frame = msg.pack(mav)
        length = frame[1]
        msgid = frame[7] | frame[8] << 8 | frame[9] << 16
        data += struct.pack("<HB", msgid, length) + frame[10:10 + length]
    (out / name).write_bytes(bytes(data))
    # The same frames as they come off the wire (byte 0 = 0: raw).
    (out / f"{name}.raw").write_bytes(b"\x00" + b"".join(msg.pack(mav) for msg in msgs))
print(f"{len(seeds) * 2} seeds in {out}")


def mission_item(cmd, frame, params, x, y, z):
    """One item of the harness's mission path (byte 0 bit 4)."""
    return struct.pack("<HB4fiif", cmd, frame, *params, x, y, z)


# Take off to 2 m, a waypoint, DO_JUMP back to it 65535 times.
loop = (mission_item(22, 6, (0, 0, 0, 0), 0, 0, 2.0) + mission_item(16, 1, (0, 5, 0, nan), 0, 0, -2.25)
        + mission_item(177, 2, (1, 65535, 0, 0), 0, 0, 0.0))
(out / "mission_jump_loop").write_bytes(bytes([16]) + loop)
