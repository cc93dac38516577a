"""System tests: the battery failsafe over MAVLink, as PX4 SITL users test
it: PX4's SIM_BAT_DRAIN drains the pack while armed, and BAT_LOW_THR,
BAT_CRIT_THR, BAT_EMERGEN_THR with COM_LOW_BAT_ACT warn, return and land
during a mission. Times are the vehicle's."""

import pytest

import omnigcs
from omnigcs import MAV
from test_failsafes import is_disarmed, on_the_ground, param, texts_since

ms = omnigcs.mission


@pytest.mark.parametrize("action,modes", [(0, []), (2, ["LAND"]), (3, ["RTL", "LAND"])])
def test_a_battery_drained_in_a_mission_warns_returns_and_lands_at_px4s_thresholds(sitl, action, modes):
    for name, value in (("SIM_BAT_DRAIN", 30.0), ("SIM_BAT_MIN_PCT", 0.0), ("COM_LOW_BAT_ACT", action)):
        param(sitl, name, value)
    thresholds = [param(sitl, n) for n in ("BAT_LOW_THR", "BAT_CRIT_THR", "BAT_EMERGEN_THR")]
    assert thresholds == pytest.approx([0.15, 0.07, 0.05]), "PX4's defaults"
    # Out and back at 3 m, long enough to outlast the pack (30 s of drain).
    legs = [(15.0, 0.0, 3.0), (15.0, 15.0, 3.0), (0.0, 15.0, 3.0), (0.0, 0.0, 3.0)] * 3
    assert ms.upload(sitl, ms.waypoint_mission(legs)) == MAV.MAV_MISSION_ACCEPTED
    sitl.pump(lambda m: m.get_type() == "LOCAL_POSITION_NED", timeout=20, what="a position")
    assert sitl.command_long(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)[0] == MAV.MAV_RESULT_ACCEPTED
    mark, texts = len(sitl.log), len(sitl.texts)
    assert sitl.command_long(MAV.MAV_CMD_MISSION_START, 0, 0)[0] == MAV.MAV_RESULT_ACCEPTED
    if action == 0:
        sitl.wait_text("battery emergency", after=texts, timeout=60)
        sitl.pump(sim=3.0, timeout=30)
        assert sitl.mode() == "MISSION", "a warning only: the mission goes on"
    else:
        sitl.pump(is_disarmed, timeout=90, what="disarm after the landing")
        sitl.pump(lambda m: m.get_type() == "EXTENDED_SYS_STATE", timeout=5)
        assert on_the_ground(sitl)
    said = [t for t in texts_since(sitl, mark) if t.startswith("battery") or t.startswith("failsafe (battery)")]
    print(said)
    levels = [t.split(":")[0] for t in said if t.startswith("battery")]
    assert levels == ["battery low", "battery critical", "battery emergency"], said
    # Each told as the pack crossed its threshold: the BATTERY_STATUS
    # before and after the text bracket it, and their charge states do:
    # less severe before, at least this one after (BATTERY_STATUS comes at
    # 1 Hz and the pack drains from 7 % to 5 % in 0.6 s, so the one after
    # "battery critical" may already say emergency).
    log = sitl.log
    for (name, thr, state) in zip(levels, thresholds, (MAV.MAV_BATTERY_CHARGE_STATE_LOW,
                                                       MAV.MAV_BATTERY_CHARGE_STATE_CRITICAL,
                                                       MAV.MAV_BATTERY_CHARGE_STATE_EMERGENCY)):
        i = sitl.find("STATUSTEXT", lambda m, n=name: m.text.startswith(n), mark)
        before = [m for _, m in log[:i] if m.get_type() == "BATTERY_STATUS"][-1]
        after = next(m for _, m in log[i:] if m.get_type() == "BATTERY_STATUS")
        assert before.battery_remaining >= round(thr * 100) - 1 and after.battery_remaining <= round(thr * 100), (
            name, before.battery_remaining, after.battery_remaining)
        assert before.charge_state < state <= after.charge_state, (
            name, before.charge_state, after.charge_state)
    flown = [m for _, m, _ in sitl.heartbeats()]
    changes = [m for a, m in zip(["MISSION"] + flown, flown) if m != a]
    assert [m for m in changes if m in ("RTL", "LAND")] == modes, changes
