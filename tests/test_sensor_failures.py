"""Sensor failures injected as PX4 SITL injects them (MAV_CMD_INJECT_FAILURE
with SYS_FAILURE_EN 1), measured in vehicle time: the GPS (this SITL's
position fix) off makes the vehicle descend and land where it is, as PX4's
failsafe does, and GPS_RAW_INT and SYS_STATUS say so; the magnetometer (the
attitude fix, the heading source) off is told and flown through on the
gyro; each comes back with FAILURE_TYPE_OK. MAVSDK's own
failure_injection.py is flown in test_client_examples.py."""

import math

from omnigcs import MAV

GPS, MAG, BARO = 4, 2, 3  # FAILURE_UNIT_SENSOR_*
OK, OFF, STUCK, SLOW = 0, 1, 2, 5  # FAILURE_TYPE_*


def inject(link, unit, kind, instance=0):
    return link.command_long(MAV.MAV_CMD_INJECT_FAILURE, unit, kind, instance)


def test_failures_need_sys_failure_en_and_unknown_ones_are_unsupported(sitl):
    result, texts = inject(sitl, GPS, OFF)
    assert result == MAV.MAV_RESULT_DENIED and any("SYS_FAILURE_EN" in t for t in texts), texts
    assert sitl.param_set("SYS_FAILURE_EN", 1)[1] is None
    assert inject(sitl, BARO, OFF)[0] == MAV.MAV_RESULT_UNSUPPORTED
    assert inject(sitl, GPS, SLOW)[0] == MAV.MAV_RESULT_UNSUPPORTED
    result, texts = inject(sitl, GPS, OFF, instance=3)
    assert result == MAV.MAV_RESULT_DENIED and any("instance" in t for t in texts), texts
    assert inject(sitl, GPS, STUCK)[0] == MAV.MAV_RESULT_ACCEPTED
    assert inject(sitl, GPS, OK)[0] == MAV.MAV_RESULT_ACCEPTED


def test_gps_off_in_flight_descends_and_lands_where_it_is(hover):
    sitl, home = hover
    assert sitl.param_set("SYS_FAILURE_EN", 1)[1] is None
    here = sitl.position()
    start = len(sitl.texts)
    assert inject(sitl, GPS, OFF)[0] == MAV.MAV_RESULT_ACCEPTED
    t0 = sitl.sim_time()
    sitl.wait_text("failsafe: position fix lost, descending", after=start, timeout=20)
    lost_after = sitl.sim_time() - t0
    # COM_POS_FS_DELAY (1 s) after the last fix, which came up to a fix
    # period (20 ms) and the ack's own wait before t0.
    assert 0.8 < lost_after < 1.2, lost_after
    assert sitl.recv("GPS_RAW_INT", fresh=True).fix_type == MAV.GPS_FIX_TYPE_NO_FIX
    status = sitl.recv("SYS_STATUS", fresh=True)
    assert not status.onboard_control_sensors_health & MAV.MAV_SYS_STATUS_SENSOR_GPS
    sitl.wait_until(lambda m: m.get_type() == "HEARTBEAT" and sitl.mode() == "LAND", "AUTO.LAND")
    sitl.wait_disarmed(timeout=60)
    # Landed under where it was (the estimate dead-reckoned on the IMU).
    end = sitl.position()
    assert math.hypot(end.x - here.x, end.y - here.y) < 0.1, (here, end)
    assert abs(end.z - home[2]) < 0.05, end.z
    # Back: told, and the GPS is healthy again.
    start = len(sitl.texts)
    assert inject(sitl, GPS, OK)[0] == MAV.MAV_RESULT_ACCEPTED
    sitl.wait_text("position fix regained", after=start, timeout=10)
    assert sitl.recv("GPS_RAW_INT", fresh=True).fix_type == MAV.GPS_FIX_TYPE_3D_FIX


def test_mag_off_is_told_and_flown_through_on_the_gyro(hover):
    sitl, home = hover
    assert sitl.param_set("SYS_FAILURE_EN", 1)[1] is None
    here = sitl.position()
    start = len(sitl.texts)
    assert inject(sitl, MAG, OFF)[0] == MAV.MAV_RESULT_ACCEPTED
    sitl.wait_text("attitude fix lost", after=start, timeout=10)
    seen = []
    sitl.pump(sim=5.0, keep=seen)
    assert sitl.mode() == "LOITER", "no failsafe for the attitude fix"
    pos = [m for m in seen if m.get_type() == "LOCAL_POSITION_NED"]
    att = [m for m in seen if m.get_type() == "ATTITUDE"]
    assert max(math.dist((m.x, m.y, m.z), (here.x, here.y, here.z)) for m in pos) < 0.02
    assert max(max(abs(m.roll), abs(m.pitch)) for m in att) < math.radians(0.5)
    assert inject(sitl, MAG, OK)[0] == MAV.MAV_RESULT_ACCEPTED
    sitl.wait_text("attitude fix regained", after=start, timeout=10)
