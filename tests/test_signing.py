"""MAVLink 2 message signing (`omni-sitl run --signing-key FILE`), with
pymavlink's own signing as the client side.

With a key: everything the SITL sends is signed; a message that changes
anything (commands, setpoints, parameters, missions, modes) is dropped
unless it is signed with the key and newer than the last one of its stream;
messages that only read (heartbeat, parameter and mission reads, ping,
timesync) are answered either way. Without a key: as before (the other
test files).
"""

import secrets
import time

import pytest
from pymavlink import mavutil

from test_mavlink import MAV, SPEED, Sitl

KEY = secrets.token_bytes(32)


@pytest.fixture
def signed_sitl(tmp_path):
    key = tmp_path / "key.hex"
    key.write_text(KEY.hex() + "\n")
    s = Sitl("--signing-key", key)
    yield s
    s.close()


def no_reply(sitl, kinds, seconds, cond=lambda m: True):
    """Fails if a message of `kinds` meeting cond arrives within `seconds`."""
    end = time.time() + seconds
    while time.time() < end:
        msg = sitl.m.recv_match(type=kinds, blocking=True, timeout=0.1)
        if msg is not None and cond(msg):
            pytest.fail(f"unexpected {msg}")


def sign(sitl, key=KEY, link_id=1, initial_timestamp=None):
    sitl.m.setup_signing(key, sign_outgoing=True, link_id=link_id,
                         initial_timestamp=initial_timestamp)


def takeoff_alt(sitl):
    sitl.m.mav.param_request_read_send(1, 1, b"MIS_TAKEOFF_ALT", -1)
    return sitl.recv("PARAM_VALUE", cond=lambda m: m.param_id == "MIS_TAKEOFF_ALT").param_value


def test_unsigned_clients_can_read_but_change_nothing(signed_sitl):
    s = signed_sitl
    buf = s.hb.get_msgbuf()
    assert buf[2] & 1 and len(buf) == 12 + 9 + 13, "the SITL signs what it sends"
    # Reads are answered.
    assert takeoff_alt(s) == 2.0
    # Changes are dropped: no ack, no new value, still disarmed; a
    # STATUSTEXT says why (once per 5 s of simulation time per link).
    s.m.mav.command_long_send(1, 1, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    st = s.recv("STATUSTEXT", cond=lambda m: "dropped" in m.text)
    assert "Unsigned" in st.text and "COMMAND_LONG" in st.text and "signing" in st.text, st.text
    no_reply(s, "COMMAND_ACK", 1.0)
    s.m.mav.param_set_send(1, 1, b"MIS_TAKEOFF_ALT", 3.5, MAV.MAV_PARAM_TYPE_REAL32)
    s.m.mav.set_mode_send(1, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4 << 16 | 3 << 24)
    s.m.mav.mission_count_send(1, 1, 1)
    no_reply(s, ["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"], 1.0)
    assert takeoff_alt(s) == 2.0
    hb = s.recv("HEARTBEAT", fresh=True)
    assert not hb.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED
    assert s.m.flightmode == "POSCTL", "SET_MODE was dropped"


def test_a_client_signed_with_another_key_changes_nothing(signed_sitl):
    s = signed_sitl
    sign(s, key=bytes(32))
    s.m.mav.command_long_send(1, 1, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    # pymavlink now rejects the SITL's frames (signed with another key), so
    # listen unsigned again for the answer.
    time.sleep(0.5)
    s.m.disable_signing()
    st = s.recv("STATUSTEXT", cond=lambda m: "dropped" in m.text)
    assert "BadSignature" in st.text, st.text
    hb = s.recv("HEARTBEAT", fresh=True)
    assert not hb.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED


def test_a_signed_client_flies_and_replays_are_refused(signed_sitl):
    s = signed_sitl
    sign(s)
    s.m.mav.param_set_send(1, 1, b"MIS_TAKEOFF_ALT", 1.5, MAV.MAV_PARAM_TYPE_REAL32)
    assert s.recv("PARAM_VALUE", cond=lambda m: m.param_id == "MIS_TAKEOFF_ALT").param_value == 1.5
    result, _ = s.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert result == MAV.MAV_RESULT_ACCEPTED
    result, _ = s.command(MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), 0, 0, float("nan"))
    assert result == MAV.MAV_RESULT_ACCEPTED
    s.wait_until(lambda m: m.get_type() == "LOCAL_POSITION_NED" and abs(m.z + 1.75) < 0.05,
                 what="1.5 m above home", timeout=30)

    # A signed frame captured on the wire and sent again is a replay.
    frame = s.m.mav.command_long_encode(1, 1, MAV.MAV_CMD_REQUEST_MESSAGE, 0,
                                        MAV.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0)
    wire = frame.pack(s.m.mav)
    s.m.mav.signing.timestamp += 1
    s.m.write(wire)
    ack = s.recv("COMMAND_ACK", cond=lambda m: m.command == MAV.MAV_CMD_REQUEST_MESSAGE)
    assert ack.result == MAV.MAV_RESULT_ACCEPTED
    s.m.write(wire)
    no_reply(s, "COMMAND_ACK", 1.5, cond=lambda m: m.command == MAV.MAV_CMD_REQUEST_MESSAGE)

    # A new stream (another link id) that starts two minutes in the past is
    # a replay too; the same stream with a current timestamp is accepted.
    now = int((time.time() - 1420070400) * 100_000)
    sign(s, link_id=7, initial_timestamp=now - 120 * 100_000)
    s.m.mav.command_long_send(1, 1, MAV.MAV_CMD_REQUEST_MESSAGE, 0,
                              MAV.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0)
    no_reply(s, "COMMAND_ACK", 1.5, cond=lambda m: m.command == MAV.MAV_CMD_REQUEST_MESSAGE)
    sign(s, link_id=8)
    result, _ = s.command(MAV.MAV_CMD_NAV_LAND)
    assert result == MAV.MAV_RESULT_ACCEPTED
    s.wait_until(lambda m: m.get_type() == "HEARTBEAT" and not s.m.motors_armed(), timeout=40,
                 what="landed and disarmed")


def test_a_bad_key_file_is_refused_with_its_reason(tmp_path):
    from test_sim_plot import run, sitl_binary
    key = tmp_path / "key.hex"
    key.write_text("not a key\n")
    res = run([sitl_binary(), "run", "--no-default-links", "--signing-key", key, "--duration", "1"])
    assert res.returncode != 0
    assert "64 hexadecimal digits" in res.stderr and "found 9" in res.stderr, res.stderr
