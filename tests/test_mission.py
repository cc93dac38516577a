"""System tests: the mission protocol of `omni-sitl run` with pymavlink
through omnigcs (its mission items and protocol): upload, download,
refusal, clear, and a mission flown item by item with the attitude item held
on its leg."""

import math
import time

from omnigcs import MAV, mission, units

FIELDS = ("seq", "frame", "command", "autocontinue", "param1", "param2", "param3", "param4", "x", "y", "z")


def plan():
    nan = math.nan
    return [
        mission.item_ned(0, MAV.MAV_CMD_NAV_TAKEOFF, alt=2.0),
        mission.item_ned(1, MAV.MAV_CMD_NAV_WAYPOINT, north=2.0, alt=2.0, params=(0.5, 0.1, 0, nan)),
        mission.item(2, MAV.MAV_CMD_USER_1, MAV.MAV_FRAME_MISSION, (45.0, 0.0, 0.0, 0)),
        mission.item_ned(3, MAV.MAV_CMD_NAV_WAYPOINT, north=2.0, east=2.0, alt=2.0, params=(1.0, 0.1, 0, nan)),
        mission.item(4, MAV.MAV_CMD_CONDITION_DELAY, MAV.MAV_FRAME_MISSION, (0.5, 0, 0, 0)),
        mission.item_ned(5, MAV.MAV_CMD_NAV_LAND, north=2.0, east=2.0),
    ]


def same(a, b):
    for f in FIELDS:
        va, vb = getattr(a, f), getattr(b, f)
        if isinstance(va, float) and math.isnan(va):
            assert math.isnan(vb), f
        elif isinstance(va, float):
            # Exactly what was sent, as the float32 on the wire.
            assert units.param_to_float32(va) == vb, (f, va, vb)
        else:
            assert va == vb, (f, va, vb)


def test_upload_download_refuse_clear(sitl):
    items = plan()
    assert mission.upload(sitl, items) == MAV.MAV_MISSION_ACCEPTED
    back = mission.download(sitl)
    assert len(back) == len(items)
    for a, b in zip(items, back):
        same(a, b)
    # A plan with an item the vehicle cannot fly is refused; the old one stays.
    bad = plan()[:2] + [mission.item(2, MAV.MAV_CMD_DO_SET_SERVO, MAV.MAV_FRAME_MISSION, (1, 1500, 0, 0))]
    assert mission.upload(sitl, bad) == MAV.MAV_MISSION_UNSUPPORTED
    assert len(mission.download(sitl)) == len(items)
    bad_frame = [mission.item(0, MAV.MAV_CMD_NAV_WAYPOINT, MAV.MAV_FRAME_BODY_FRD)]
    assert mission.upload(sitl, bad_frame) == MAV.MAV_MISSION_UNSUPPORTED_FRAME
    jump = [mission.item(0, MAV.MAV_CMD_DO_JUMP, MAV.MAV_FRAME_MISSION, (7, 1, 0, 0))]
    assert mission.upload(sitl, jump) == MAV.MAV_MISSION_INVALID
    # A plain MISSION_REQUEST gets a float MISSION_ITEM, as PX4 answers it.
    sitl.mav.mission_request_send(1, 1, 1, 0)
    mi = sitl.recv("MISSION_ITEM", cond=lambda m: m.seq == 1)
    assert abs(mi.x - items[1].x * 1e-7) < 1e-5 and mi.command == MAV.MAV_CMD_NAV_WAYPOINT
    assert mission.clear(sitl) == MAV.MAV_MISSION_ACCEPTED
    assert mission.download(sitl) == []


def test_mission_flown_item_by_item_with_the_attitude_leg(sitl):
    assert mission.upload(sitl, plan()) == MAV.MAV_MISSION_ACCEPTED
    assert sitl.command_long(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)[0] == MAV.MAV_RESULT_ACCEPTED
    assert sitl.set_mode("MISSION") == MAV.MAV_RESULT_ACCEPTED
    reached, rolls, on_leg = [], [], None
    end = time.time() + 60
    while time.time() < end:
        msg = sitl.read(0.5)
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
    sitl.mav.mission_count_send(1, 1, len(items), 0)
    dropped, requests = False, []
    end = time.time() + 15
    while True:
        msg = sitl.recv(["MISSION_REQUEST_INT", "MISSION_ACK"], end - time.time(), what="the end of the upload")
        if msg.get_type() == "MISSION_ACK":
            assert msg.type == MAV.MAV_MISSION_ACCEPTED
            break
        requests.append(msg.seq)
        if msg.seq == 2 and not dropped:
            dropped = True  # as if the item were lost on the way
            continue
        sitl.mav.send(items[msg.seq])
    assert requests.count(2) >= 2, "item 2 asked for again"
    assert len(mission.download(sitl)) == len(items)


def test_pause_into_hold_and_resume(sitl):
    assert mission.upload(sitl, plan()) == MAV.MAV_MISSION_ACCEPTED
    assert sitl.command_long(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)[0] == MAV.MAV_RESULT_ACCEPTED
    assert sitl.command_long(MAV.MAV_CMD_MISSION_START)[0] == MAV.MAV_RESULT_ACCEPTED
    sitl.recv("MISSION_ITEM_REACHED", 30, cond=lambda m: m.seq == 0)
    # Pause on the way to item 1: the vehicle holds where it is.
    assert sitl.set_mode("LOITER") == MAV.MAV_RESULT_ACCEPTED
    sitl.pump(sim=1.0)
    a = sitl.position()
    sitl.pump(sim=2.0)
    b = sitl.position()
    assert math.dist((a.x, a.y, a.z), (b.x, b.y, b.z)) < 0.02, "held while paused"
    assert sitl.state("MISSION_CURRENT").seq == 1
    # Resume: on from item 1, to the end.
    assert sitl.set_mode("MISSION") == MAV.MAV_RESULT_ACCEPTED
    reached = []
    end = time.time() + 60
    while time.time() < end and 5 not in reached:
        msg = sitl.read(0.5)
        if msg is not None and msg.get_type() == "MISSION_ITEM_REACHED" and msg.seq not in reached:
            reached.append(msg.seq)
    assert reached == [1, 2, 3, 4, 5], reached


def test_mission_replies_go_to_the_sender(start_sitl):
    """As PX4: MISSION_REQUEST_INT and MISSION_ACK are addressed to the
    system and component that sent MISSION_COUNT (here 245/158), not to a
    fixed 255/0."""
    link = start_sitl().connect(timeout=5.0, verbose=False, source=(245, 158))
    items = plan()
    link.mav.mission_count_send(1, 1, len(items), MAV.MAV_MISSION_TYPE_MISSION)
    for seq in range(len(items)):
        req = link.recv("MISSION_REQUEST_INT", what=f"request {seq}")
        assert (req.seq, req.target_system, req.target_component) == (seq, 245, 158), req
        link.mav.send(items[seq])
    ack = link.recv("MISSION_ACK")
    assert (ack.type, ack.target_system, ack.target_component) == (MAV.MAV_MISSION_ACCEPTED, 245, 158), ack
    link.mav.mission_clear_all_send(1, 1, MAV.MAV_MISSION_TYPE_MISSION)
    ack = link.recv("MISSION_ACK")
    assert (ack.target_system, ack.target_component) == (245, 158), ack


def test_change_speed_during_a_mission_slows_the_mission(sitl):
    """MAV_CMD_DO_CHANGE_SPEED sent while a mission flies sets the mission's
    speed (as PX4), until an item sets another; it was taken only for the
    position modes, and the mission flew on at REF_VEL_MAX (3 m/s)."""
    points = mission.waypoint_mission([(0.0, 0.0, 3.0), (40.0, 0.0, 3.0)])
    assert mission.upload(sitl, points) == MAV.MAV_MISSION_ACCEPTED
    assert sitl.command_long(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)[0] == MAV.MAV_RESULT_ACCEPTED
    assert sitl.command_long(MAV.MAV_CMD_MISSION_START)[0] == MAV.MAV_RESULT_ACCEPTED
    sitl.recv("MISSION_ITEM_REACHED", 30, cond=lambda m: m.seq == 1)
    seen = []
    sitl.pump(sim=4.0, timeout=20, keep=seen)
    fast = max(math.hypot(m.vx, m.vy) for m in seen if m.get_type() == "LOCAL_POSITION_NED")
    assert fast > 2.7, fast
    assert sitl.command_long(MAV.MAV_CMD_DO_CHANGE_SPEED, 1, 1.0, -1)[0] == MAV.MAV_RESULT_ACCEPTED
    sitl.pump(sim=3.0, timeout=20)
    seen = []
    sitl.pump(sim=3.0, timeout=20, keep=seen)
    slow = [math.hypot(m.vx, m.vy) for m in seen if m.get_type() == "LOCAL_POSITION_NED"]
    assert 0.9 < min(slow) and max(slow) < 1.1, (min(slow), max(slow))
    assert sitl.mode() == "MISSION"
