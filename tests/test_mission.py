"""System tests: the mission protocol of `omni-sitl run` with pymavlink:
upload, download, refusal, clear, and a mission flown item by item with the
attitude item held on its leg."""

import math
import struct
import time

import pytest

from test_mavlink import MAV, Sitl, sim_time

LAT0, LON0 = 47.397742, 8.545594  # HOME_LAT, HOME_LON defaults
R = 6378137.0


def latlon(north, east):
    lat = LAT0 + math.degrees(north / R)
    lon = LON0 + math.degrees(east / (R * math.cos(math.radians(LAT0))))
    return int(round(lat * 1e7)), int(round(lon * 1e7))


def item(seq, cmd, p=(0, 0, 0, 0), north=0.0, east=0.0, alt=0.0, frame=None):
    x, y = latlon(north, east)
    frame = MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT if frame is None else frame
    return MAV.MAVLink_mission_item_int_message(1, 1, seq, frame, cmd, 0, 1, *p, x, y, alt, 0)


def plan():
    return [
        item(0, MAV.MAV_CMD_NAV_TAKEOFF, alt=2.0),
        item(1, MAV.MAV_CMD_NAV_WAYPOINT, (0.5, 0.1, 0, float("nan")), north=2.0, alt=2.0),
        item(2, MAV.MAV_CMD_USER_1, (45.0, 0.0, 0.0, 0), frame=MAV.MAV_FRAME_MISSION),
        item(3, MAV.MAV_CMD_NAV_WAYPOINT, (1.0, 0.1, 0, float("nan")), north=2.0, east=2.0, alt=2.0),
        item(4, MAV.MAV_CMD_CONDITION_DELAY, (0.5, 0, 0, 0), frame=MAV.MAV_FRAME_MISSION),
        item(5, MAV.MAV_CMD_NAV_LAND, north=2.0, east=2.0),
    ]


def upload(s, items):
    """Runs the upload protocol; returns the MISSION_ACK result."""
    s.m.mav.mission_count_send(1, 1, len(items), 0)
    end = time.time() + 10
    while time.time() < end:
        msg = s.m.recv_match(type=["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], blocking=True, timeout=1)
        if msg is None:
            continue
        if msg.get_type() == "MISSION_ACK":
            return msg.type
        s.m.mav.send(items[msg.seq])
    pytest.fail("upload did not finish")


def download(s):
    s.m.mav.mission_request_list_send(1, 1, 0)
    count = s.recv("MISSION_COUNT").count
    got = []
    for seq in range(count):
        s.m.mav.mission_request_int_send(1, 1, seq, 0)
        got.append(s.recv("MISSION_ITEM_INT", cond=lambda m, seq=seq: m.seq == seq))
    s.m.mav.mission_ack_send(1, 1, MAV.MAV_MISSION_ACCEPTED, 0)
    return got


FIELDS = ("seq", "frame", "command", "autocontinue", "param1", "param2", "param3", "param4", "x", "y", "z")


def same(a, b):
    for f in FIELDS:
        va, vb = getattr(a, f), getattr(b, f)
        if isinstance(va, float) and math.isnan(va):
            assert math.isnan(vb), f
        elif isinstance(va, float):
            # Exactly what was sent, as the float32 on the wire.
            assert struct.unpack("<f", struct.pack("<f", va))[0] == vb, (f, va, vb)
        else:
            assert va == vb, (f, va, vb)


@pytest.fixture
def sitl():
    s = Sitl()
    yield s
    s.close()


def test_upload_download_refuse_clear(sitl):
    items = plan()
    assert upload(sitl, items) == MAV.MAV_MISSION_ACCEPTED
    back = download(sitl)
    assert len(back) == len(items)
    for a, b in zip(items, back):
        same(a, b)
    # A plan with an item the vehicle cannot fly is refused; the old one stays.
    bad = plan()[:2] + [item(2, MAV.MAV_CMD_DO_SET_SERVO, (1, 1500, 0, 0), frame=MAV.MAV_FRAME_MISSION)]
    assert upload(sitl, bad) == MAV.MAV_MISSION_UNSUPPORTED
    assert len(download(sitl)) == len(items)
    bad_frame = [item(0, MAV.MAV_CMD_NAV_WAYPOINT, frame=MAV.MAV_FRAME_BODY_FRD)]
    assert upload(sitl, bad_frame) == MAV.MAV_MISSION_UNSUPPORTED_FRAME
    jump = [item(0, MAV.MAV_CMD_DO_JUMP, (7, 1, 0, 0), frame=MAV.MAV_FRAME_MISSION)]
    assert upload(sitl, jump) == MAV.MAV_MISSION_INVALID
    # A plain MISSION_REQUEST gets a float MISSION_ITEM, as PX4 answers it.
    sitl.m.mav.mission_request_send(1, 1, 1, 0)
    mi = sitl.recv("MISSION_ITEM", cond=lambda m: m.seq == 1)
    assert abs(mi.x - items[1].x * 1e-7) < 1e-5 and mi.command == MAV.MAV_CMD_NAV_WAYPOINT
    sitl.m.mav.mission_clear_all_send(1, 1, 0)
    assert sitl.recv("MISSION_ACK").type == MAV.MAV_MISSION_ACCEPTED
    assert download(sitl) == []


def test_mission_flown_item_by_item_with_the_attitude_leg(sitl):
    assert upload(sitl, plan()) == MAV.MAV_MISSION_ACCEPTED
    assert sitl.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)[0] == MAV.MAV_RESULT_ACCEPTED
    result, _ = sitl.command(MAV.MAV_CMD_DO_SET_MODE, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 4)
    assert result == MAV.MAV_RESULT_ACCEPTED
    reached, rolls, on_leg = [], [], None
    end = time.time() + 60
    while time.time() < end:
        msg = sitl.next(0.5)
        if msg is None:
            continue
        kind = msg.get_type()
        if kind == "MISSION_ITEM_REACHED" and (not reached or reached[-1] != msg.seq):
            reached.append(msg.seq)
            if msg.seq == 2:
                on_leg = None
        elif kind == "ATTITUDE" and reached and reached[-1] == 2:
            # The leg after the attitude item: settle 1.5 s, then hold.
            on_leg = on_leg or msg.time_boot_ms
            if msg.time_boot_ms - on_leg > 1500:
                rolls.append(math.degrees(msg.roll))
        elif kind == "HEARTBEAT" and reached and reached[-1] == 5 and not (msg.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED):
            break
    assert reached == [0, 1, 2, 3, 4, 5], reached
    assert rolls and max(abs(r - 45.0) for r in rolls) < 2.0, (min(rolls), max(rolls))
    pos = sitl.position()
    assert math.dist((pos.x, pos.y), (2.0, 2.0)) < 0.1 and abs(pos.z + 0.25) < 0.05
    ext = sitl.state("EXTENDED_SYS_STATE")
    assert ext.landed_state == MAV.MAV_LANDED_STATE_ON_GROUND


def test_upload_survives_a_lost_item_by_retrying(sitl):
    items = plan()
    sitl.m.mav.mission_count_send(1, 1, len(items), 0)
    dropped, requests = False, []
    end = time.time() + 15
    while time.time() < end:
        msg = sitl.m.recv_match(type=["MISSION_REQUEST_INT", "MISSION_ACK"], blocking=True, timeout=1)
        if msg is None:
            continue
        if msg.get_type() == "MISSION_ACK":
            assert msg.type == MAV.MAV_MISSION_ACCEPTED
            break
        requests.append(msg.seq)
        if msg.seq == 2 and not dropped:
            dropped = True  # as if the item were lost on the way
            continue
        sitl.m.mav.send(items[msg.seq])
    else:
        pytest.fail("upload did not finish")
    assert requests.count(2) >= 2, "item 2 asked for again"
    assert len(download(sitl)) == len(items)


def test_pause_into_hold_and_resume(sitl):
    assert upload(sitl, plan()) == MAV.MAV_MISSION_ACCEPTED
    assert sitl.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)[0] == MAV.MAV_RESULT_ACCEPTED
    assert sitl.command(MAV.MAV_CMD_MISSION_START)[0] == MAV.MAV_RESULT_ACCEPTED
    sitl.recv("MISSION_ITEM_REACHED", timeout=30, cond=lambda m: m.seq == 0)
    # Pause on the way to item 1: the vehicle holds where it is.
    assert sitl.command(MAV.MAV_CMD_DO_SET_MODE, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 3)[0] == MAV.MAV_RESULT_ACCEPTED
    t0 = sim_time(sitl)
    while sim_time(sitl) - t0 < 1.0:
        time.sleep(0.05)
    a = sitl.position()
    t1 = sim_time(sitl)
    while sim_time(sitl) - t1 < 2.0:
        time.sleep(0.05)
    b = sitl.position()
    assert math.dist((a.x, a.y, a.z), (b.x, b.y, b.z)) < 0.02, "held while paused"
    assert sitl.state("MISSION_CURRENT").seq == 1
    # Resume: on from item 1, to the end.
    assert sitl.command(MAV.MAV_CMD_DO_SET_MODE, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 4)[0] == MAV.MAV_RESULT_ACCEPTED
    reached = []
    end = time.time() + 60
    while time.time() < end and 5 not in reached:
        msg = sitl.next(0.5)
        if msg is not None and msg.get_type() == "MISSION_ITEM_REACHED" and msg.seq not in reached:
            reached.append(msg.seq)
    assert reached == [1, 2, 3, 4, 5], reached
