"""System tests: a real `omni-sitl run` on a free UDP port, flown with the
real pymavlink from PyPI, as a ground station script would.

Each test starts its own SITL (`--speed 5`, only its own link) and talks
MAVLink 2 over loopback. Waits have timeouts; times that matter are read
from the vehicle's own time_boot_ms (simulation time), not the wall clock.
"""

import csv
import math
import os
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink import mavutil

from test_sim_plot import REPO, sitl_binary

os.environ.setdefault("MAVLINK20", "1")
mavutil.set_dialect("common")
MAV = mavutil.mavlink
SPEED = 5.0


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Sitl:
    """A running omni-sitl and a pymavlink connection to it."""

    def __init__(self, *extra):
        port = free_port()
        self.proc = subprocess.Popen(
            [str(sitl_binary()), "run", "--no-default-links", "--link", f"udp://127.0.0.1:{port}",
             "--speed", str(SPEED), *map(str, extra)],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=REPO)
        self.m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, dialect="common",
                                            source_component=190)
        hb = self.m.wait_heartbeat(timeout=5)
        assert hb is not None, "no heartbeat within 5 s"
        self.hb = hb
        self.pending = []
        self.track = []  # (time_boot_ms, x, y, z) of every LOCAL_POSITION_NED drained

    def close(self):
        self.proc.terminate()
        try:
            self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        self.m.close()

    def next(self, timeout):
        """The next message, from those put aside first."""
        if self.pending:
            return self.pending.pop(0)
        return self.m.recv_match(blocking=True, timeout=timeout)

    def recv(self, kind, timeout=5.0, cond=lambda m: True, fresh=False):
        """The next message of a type meeting a condition, or fail; `fresh`
        skips what was put aside while waiting for a command's ack."""
        if fresh:
            self.pending = [m for m in self.pending if m.get_type() != kind]
        end = time.time() + timeout
        while time.time() < end:
            msg = self.next(max(0.05, end - time.time()))
            if msg is not None and msg.get_type() == kind and cond(msg):
                return msg
        pytest.fail(f"no {kind} within {timeout} s")

    def command(self, cmd, *params, timeout=5.0):
        """COMMAND_LONG; returns (COMMAND_ACK result, STATUSTEXTs seen with it)."""
        p = list(params) + [0.0] * (7 - len(params))
        self.m.mav.command_long_send(1, 1, cmd, 0, *p)
        texts = []
        kept = []
        end = time.time() + timeout
        try:
            while time.time() < end:
                msg = self.m.recv_match(blocking=True, timeout=0.5)
                if msg is None:
                    continue
                if msg.get_type() == "STATUSTEXT":
                    texts.append(msg.text)
                if msg.get_type() == "COMMAND_ACK" and msg.command == cmd:
                    # The reason, if any, follows the ack in the same tick.
                    for _ in range(50):
                        more = self.m.recv_match(blocking=True, timeout=0.2)
                        if more is None:
                            break
                        kept.append(more)
                        if more.get_type() == "STATUSTEXT":
                            texts.append(more.text)
                            break
                    return msg.result, texts
                kept.append(msg)
        finally:
            self.pending.extend(kept)
        pytest.fail(f"no COMMAND_ACK for {cmd} within {timeout} s")

    def position(self):
        return self.state("LOCAL_POSITION_NED")

    def state(self, kind):
        """The current value of a telemetry message: everything queued in the
        socket is read first (it may be old), and the newest of `kind` kept."""
        self.pending = [m for m in self.pending if m.get_type() != kind]
        latest = None
        while True:
            msg = self.m.recv_match(blocking=False)
            if msg is None:
                break
            if msg.get_type() == "LOCAL_POSITION_NED":
                self.track.append((msg.time_boot_ms, msg.x, msg.y, msg.z))
            if msg.get_type() == kind:
                latest = msg
            elif msg.get_type() in ("STATUSTEXT", "COMMAND_ACK", "PARAM_VALUE"):
                self.pending.append(msg)
        return latest if latest is not None else self.recv(kind)

    def wait_until(self, cond, timeout=20.0, what="condition"):
        end = time.time() + timeout
        while time.time() < end:
            msg = self.m.recv_match(type=["LOCAL_POSITION_NED", "HEARTBEAT", "EXTENDED_SYS_STATE"],
                                    blocking=True, timeout=0.5)
            if msg is not None and cond(msg):
                return msg
        pytest.fail(f"timed out waiting for {what}")


@pytest.fixture
def sitl():
    s = Sitl()
    yield s
    s.close()


def test_identity_is_px4_octorotor(sitl):
    hb = sitl.hb
    assert hb.type == MAV.MAV_TYPE_OCTOROTOR
    assert hb.autopilot == MAV.MAV_AUTOPILOT_PX4
    assert hb.base_mode & MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert sitl.m.target_system == 1
    assert sitl.m.flightmode == "POSCTL"
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
    assert sitl.m.WIRE_PROTOCOL_VERSION == "2.0"
    result, _ = sitl.command(MAV.MAV_CMD_REQUEST_MESSAGE, MAV.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert result == MAV.MAV_RESULT_ACCEPTED
    ver = sitl.recv("AUTOPILOT_VERSION")
    for cap in ("COMMAND_INT", "PARAM_FLOAT", "SET_POSITION_TARGET_LOCAL_NED", "SET_ATTITUDE_TARGET", "MAVLINK2"):
        assert ver.capabilities & getattr(MAV, f"MAV_PROTOCOL_CAPABILITY_{cap}"), cap


def test_takeoff_hold_land_disarm(sitl):
    result, _ = sitl.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert result == MAV.MAV_RESULT_ACCEPTED
    sitl.m.wait_heartbeat(timeout=3)
    assert sitl.m.motors_armed()
    result, _ = sitl.command(MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), 0, 0, float("nan"))
    assert result == MAV.MAV_RESULT_ACCEPTED
    sitl.wait_until(lambda m: m.get_type() == "LOCAL_POSITION_NED" and abs(m.z + 2.25) < 0.05,
                    what="2 m above home")
    sitl.wait_until(lambda m: m.get_type() == "HEARTBEAT" and sitl.m.flightmode == "LOITER",
                    what="AUTO.LOITER after takeoff")
    ext = sitl.state("EXTENDED_SYS_STATE")
    assert ext.landed_state == MAV.MAV_LANDED_STATE_IN_AIR
    gp = sitl.state("GLOBAL_POSITION_INT")
    assert abs(gp.relative_alt - 2000) < 60, gp.relative_alt
    sitl.m.set_mode("LAND")
    sitl.wait_until(lambda m: m.get_type() == "HEARTBEAT" and not sitl.m.motors_armed(), timeout=30,
                    what="disarm after landing")
    pos = sitl.position()
    assert abs(pos.z + 0.25) < 0.05, pos.z
    ext = sitl.state("EXTENDED_SYS_STATE")
    assert ext.landed_state == MAV.MAV_LANDED_STATE_ON_GROUND


def test_commands_get_the_right_results(sitl):
    # Takeoff before arming: temporarily rejected, with the reason.
    result, texts = sitl.command(MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), 0, 0, float("nan"))
    assert result == MAV.MAV_RESULT_TEMPORARILY_REJECTED and any("not armed" in t for t in texts)
    result, _ = sitl.command(MAV.MAV_CMD_DO_SET_MODE, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 1, 0)
    assert result == MAV.MAV_RESULT_DENIED, "MANUAL needs an RC link"
    result, _ = sitl.command(MAV.MAV_CMD_DO_SET_MODE, 0, 3, 0)
    assert result == MAV.MAV_RESULT_DENIED, "base mode without CUSTOM_MODE_ENABLED"
    result, _ = sitl.command(MAV.MAV_CMD_DO_SET_MODE, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | MAV.MAV_MODE_FLAG_SAFETY_ARMED, 3, 0)
    assert result == MAV.MAV_RESULT_ACCEPTED
    sitl.m.wait_heartbeat(timeout=3)
    assert not sitl.m.motors_armed(), "never arm from base_mode bits"
    result, _ = sitl.command(MAV.MAV_CMD_DO_SET_MODE, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 6, 0)
    assert result == MAV.MAV_RESULT_TEMPORARILY_REJECTED, "offboard needs a setpoint first"
    result, _ = sitl.command(MAV.MAV_CMD_DO_FLIGHTTERMINATION, 1)
    assert result == MAV.MAV_RESULT_UNSUPPORTED
    result, _ = sitl.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 7)
    assert result == MAV.MAV_RESULT_DENIED
    result, _ = sitl.command(MAV.MAV_CMD_GET_HOME_POSITION)
    assert result == MAV.MAV_RESULT_ACCEPTED
    sitl.recv("HOME_POSITION")


def test_parameters_list_get_set_and_refuse(sitl):
    sitl.m.mav.param_request_list_send(1, 1)
    seen = {}
    end = time.time() + 10
    while time.time() < end:
        pv = sitl.m.recv_match(type="PARAM_VALUE", blocking=True, timeout=1)
        if pv is None:
            continue
        seen[pv.param_id] = pv
        if len(seen) == pv.param_count:
            break
    assert len(seen) == next(iter(seen.values())).param_count > 30
    assert seen["MIS_TAKEOFF_ALT"].param_type == MAV.MAV_PARAM_TYPE_REAL32
    nav = seen["NAV_DLL_ACT"]
    assert nav.param_type == MAV.MAV_PARAM_TYPE_INT32
    assert struct.unpack("<i", struct.pack("<f", nav.param_value))[0] == 0, "integers bytewise, as PX4"

    sitl.m.mav.param_set_send(1, 1, b"MIS_TAKEOFF_ALT", 3.5, MAV.MAV_PARAM_TYPE_REAL32)
    pv = sitl.recv("PARAM_VALUE", cond=lambda m: m.param_id == "MIS_TAKEOFF_ALT")
    assert pv.param_value == 3.5
    sitl.m.mav.param_request_read_send(1, 1, b"MIS_TAKEOFF_ALT", -1)
    assert sitl.recv("PARAM_VALUE", cond=lambda m: m.param_id == "MIS_TAKEOFF_ALT").param_value == 3.5
    # Integer set, bytewise.
    raw = struct.unpack("<f", struct.pack("<i", 2))[0]
    sitl.m.mav.param_set_send(1, 1, b"NAV_DLL_ACT", raw, MAV.MAV_PARAM_TYPE_INT32)
    pv = sitl.recv("PARAM_VALUE", cond=lambda m: m.param_id == "NAV_DLL_ACT")
    assert struct.unpack("<i", struct.pack("<f", pv.param_value))[0] == 2
    # Out of range and NaN: refused, echoed unchanged, with a STATUSTEXT.
    for bad in (-5.0, float("nan")):
        sitl.m.mav.param_set_send(1, 1, b"MIS_TAKEOFF_ALT", bad, MAV.MAV_PARAM_TYPE_REAL32)
        st = sitl.recv("STATUSTEXT", cond=lambda m: "MIS_TAKEOFF_ALT" in m.text)
        assert "refused" in st.text
        pv = sitl.recv("PARAM_VALUE", cond=lambda m: m.param_id == "MIS_TAKEOFF_ALT")
        assert pv.param_value == 3.5


def test_message_interval_changes_the_rate_in_simulation_time(sitl):
    def rate(kind, n=20):
        stamps = [sitl.recv(kind).time_boot_ms for _ in range(n)]
        return (n - 1) / ((stamps[-1] - stamps[0]) / 1000.0)
    assert abs(rate("ATTITUDE") - 20.0) < 1.0
    result, _ = sitl.command(MAV.MAV_CMD_SET_MESSAGE_INTERVAL, MAV.MAVLINK_MSG_ID_ATTITUDE, 20000)
    assert result == MAV.MAV_RESULT_ACCEPTED
    sitl.recv("ATTITUDE")
    assert abs(rate("ATTITUDE", 40) - 50.0) < 2.0
    result, _ = sitl.command(MAV.MAV_CMD_SET_MESSAGE_INTERVAL, MAV.MAVLINK_MSG_ID_ATTITUDE, -1)
    assert result == MAV.MAV_RESULT_ACCEPTED
    time.sleep(0.3)
    while sitl.m.recv_match(type="ATTITUDE", blocking=False):
        pass
    assert sitl.m.recv_match(type="ATTITUDE", blocking=True, timeout=1.0) is None, "stream off"
    result, _ = sitl.command(MAV.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 1000)
    assert result == MAV.MAV_RESULT_DENIED


def sim_time(sitl):
    """The vehicle's clock, s (from the newest ATTITUDE)."""
    return sitl.state("ATTITUDE").time_boot_ms / 1000.0


def stream_offboard(sitl, seconds, send, hz=50.0):
    """Calls send() at about `hz` of simulation time until the vehicle's own
    clock has advanced `seconds` (wall time bounded at 10x that)."""
    start = sim_time(sitl)
    wall_end = time.time() + 10 * seconds / SPEED + 5
    k = 0
    while time.time() < wall_end:
        send()
        time.sleep(1.0 / hz / SPEED)
        k += 1
        if sim_time(sitl) - start >= seconds:
            return
    pytest.fail(f"the SITL did not advance {seconds} s")


def test_offboard_position_while_holding_a_30_degree_roll(sitl):
    assert sitl.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)[0] == MAV.MAV_RESULT_ACCEPTED
    pos_mask = 0b0000_1111_1111_1000 | (1 << 10) | (1 << 11)  # position only, no yaw
    att_mask = 0b0000_0111  # attitude only (rates ignored)
    roll = math.radians(30)
    q = [math.cos(roll / 2), math.sin(roll / 2), 0.0, 0.0]

    def send():
        sitl.m.mav.set_position_target_local_ned_send(0, 1, 1, MAV.MAV_FRAME_LOCAL_NED, pos_mask,
                                                      1.0, -1.0, -2.25, 0, 0, 0, 0, 0, 0, 0, 0)
        sitl.m.mav.set_attitude_target_send(0, 1, 1, att_mask, q, 0, 0, 0, 0)

    stream_offboard(sitl, 0.5, send)
    result, _ = sitl.command(MAV.MAV_CMD_DO_SET_MODE, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 6, 0)
    assert result == MAV.MAV_RESULT_ACCEPTED
    stream_offboard(sitl, 8.0, send)
    sitl.m.wait_heartbeat(timeout=3)
    assert sitl.m.flightmode == "OFFBOARD"
    pos = sitl.position()
    assert math.dist((pos.x, pos.y, pos.z), (1.0, -1.0, -2.25)) < 0.03, pos
    att = sitl.state("ATTITUDE")
    assert abs(math.degrees(att.roll) - 30) < 0.5 and abs(att.pitch) < 0.01 and abs(att.yaw) < 0.01
    # Stop streaming: the failsafe holds, says so, and later lands.
    st = sitl.recv("STATUSTEXT", timeout=5, cond=lambda m: "offboard" in m.text)
    assert "lost" in st.text
    sitl.m.wait_heartbeat(timeout=3)
    assert sitl.m.flightmode == "LOITER"


def test_non_finite_setpoints_are_refused(sitl):
    assert sitl.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)[0] == MAV.MAV_RESULT_ACCEPTED
    nan = float("nan")
    sitl.m.mav.set_position_target_local_ned_send(0, 1, 1, MAV.MAV_FRAME_LOCAL_NED, 0b1111_1111_1000,
                                                  nan, 0, -2, 0, 0, 0, 0, 0, 0, 0, 0)
    st = sitl.recv("STATUSTEXT", cond=lambda m: "refused" in m.text)
    assert "not finite" in st.text
    sitl.m.mav.set_actuator_control_target_send(0, 0, 1, 1, [0, 0, 0, 0, 0, 2.0, 0, 0])
    st = sitl.recv("STATUSTEXT", cond=lambda m: "actuator" in m.text)
    assert "refused" in st.text
    result, _ = sitl.command(MAV.MAV_CMD_DO_SET_MODE, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 6, 0)
    assert result == MAV.MAV_RESULT_TEMPORARILY_REJECTED, "no valid setpoint was taken"
    pos = sitl.position()
    assert abs(pos.z + 0.25) < 1e-3, "still on the ground"


def test_arming_refused_with_a_reason_when_hover_is_impossible(tmp_path):
    text = (REPO / "crates/omni-model/vehicles/paper-octorotor.toml").read_text()
    vehicle = tmp_path / "apc1.toml"
    vehicle.write_text(text.replace('propeller = "apc2"', 'propeller = "apc1"'))
    s = Sitl("--vehicle", vehicle)
    try:
        result, texts = s.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        assert result == MAV.MAV_RESULT_DENIED
        assert any("cannot hover" in t for t in texts), texts
        s.m.wait_heartbeat(timeout=3)
        assert not s.m.motors_armed()
    finally:
        s.close()


def test_ping_timesync_and_telemetry_set(sitl):
    kinds = {"SYS_STATUS", "EXTENDED_SYS_STATE", "ATTITUDE", "ATTITUDE_QUATERNION", "LOCAL_POSITION_NED",
             "GLOBAL_POSITION_INT", "GPS_RAW_INT", "HOME_POSITION", "HIGHRES_IMU", "ODOMETRY",
             "ATTITUDE_TARGET", "POSITION_TARGET_LOCAL_NED", "ESC_STATUS", "ACTUATOR_OUTPUT_STATUS",
             "BATTERY_STATUS"}
    seen = set()
    end = time.time() + 6
    while time.time() < end and seen != kinds:
        msg = sitl.next(0.5)
        if msg is None:
            continue
        if msg.get_type() in ("ESC_STATUS", "UNKNOWN_291"):
            # ESC_STATUS: pymavlink's bundled common dialect lacks it, so
            # decode it: time_usec u64, rpm i32[4], voltage f32[4], current
            # f32[4], index u8 (trailing zeros trimmed by MAVLink 2).
            raw = bytes(msg.get_msgbuf())[10:-2].ljust(57, b"\0")
            assert raw[56] in (0, 4)
            seen.add("ESC_STATUS")
        else:
            seen.add(msg.get_type())
    assert kinds <= seen, kinds - seen
    sitl.m.mav.ping_send(12345, 7, 0, 0)
    pong = sitl.recv("PING", cond=lambda m: m.seq == 7)
    assert pong.time_usec == 12345 and pong.target_system == 255
    sitl.m.mav.timesync_send(0, 987654321)
    ts = sitl.recv("TIMESYNC", cond=lambda m: m.ts1 == 987654321)
    assert ts.tc1 > 0
    status = sitl.state("SYS_STATUS")
    assert status.onboard_control_sensors_health & MAV.MAV_SYS_STATUS_SENSOR_3D_GYRO
    assert 0 < status.battery_remaining <= 100


def test_paper_table3_flown_as_wrench_setpoints(sitl, tmp_path):
    """The paper's first three stages as normalised body wrenches over
    MAVLink, against `omni-sitl sim` of the same stages through the rotors."""
    fmax, tmax = 50.0, 16.0
    stages = [(0.0, 35.0, 0.0), (5.0, 32.5, 0.0), (-5.0, 29.5, 0.0)]  # paper z-up: fx, fz, tx

    scenario = tmp_path / "three.toml"
    text = (REPO / "scenarios/paper-table3.toml").read_text().replace('wrench_actuation = "ideal"', 'wrench_actuation = "rotors"')
    scenario.write_text(text.split("[[stages]]\nname = \"+roll\"")[0])
    csv_path = tmp_path / "three.csv"
    proc = subprocess.run([str(sitl_binary()), "sim", scenario, "--out", csv_path], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    last = open(csv_path).read().strip().splitlines()[-1].split(",")
    sim_x, sim_climb, sim_t = float(last[1]), float(last[3]) - 0.25, float(last[0])
    assert abs(sim_t - 3.0) < 1e-9

    def controls(fx, fz, tx):
        # Body FRD: paper's +z up is -z; controls = [tx, ty, tz, fx, fy, fz].
        return [tx / tmax, 0, 0, fx / fmax, 0, -fz / fmax, 0, 0]

    assert sitl.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)[0] == MAV.MAV_RESULT_ACCEPTED
    start = sitl.position()
    sitl.m.mav.set_actuator_control_target_send(0, 0, 1, 1, controls(*stages[0]))
    assert sitl.command(MAV.MAV_CMD_DO_SET_MODE, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 6, 0)[0] == MAV.MAV_RESULT_ACCEPTED
    t0 = sim_time(sitl)
    for st in stages:
        stream_offboard(sitl, 1.0, lambda st=st: sitl.m.mav.set_actuator_control_target_send(0, 0, 1, 1, controls(*st)))
    # Where the vehicle was 3 s (its clock) after the wrench began.
    at = min(sitl.track, key=lambda s: abs(s[0] / 1000.0 - (t0 + 3.0)))
    assert abs(at[0] / 1000.0 - (t0 + 3.0)) < 0.06
    climb, x = -(at[3] - start.z), at[1] - start.x
    end = start
    print(f"over MAVLink: x {x:.3f} m, climb {climb:.3f} m; sim: x {sim_x:.3f} m, climb {sim_climb:.3f} m")
    # Robust figures: stage switches over the network land within a few
    # ticks of the sim's, so the displacements agree to a few tens of cm.
    assert abs(x - sim_x) < 0.3, (x, sim_x)
    assert abs(climb - sim_climb) < 1.0, (climb, sim_climb)
    assert abs(at[2] - start.y) < 0.05
    att = sitl.state("ATTITUDE")
    assert abs(att.roll) < 0.05 and abs(att.pitch) < 0.05 and abs(att.yaw) < 0.05


def test_tlog_records_both_directions_and_pymavlink_reads_it(tmp_path):
    tlog = tmp_path / "flight.tlog"
    port = free_port()
    listener = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, dialect="common")
    proc = subprocess.Popen([str(sitl_binary()), "run", "--no-default-links", "--link", f"udp://127.0.0.1:{port}",
                             "--speed", "10", "--duration", "3", "--tlog", str(tlog)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=REPO)
    try:
        assert listener.wait_heartbeat(timeout=5) is not None
        listener.mav.ping_send(4242, 3, 0, 0)
        assert proc.wait(timeout=20) == 0, "exits by itself after --duration"
    finally:
        if proc.poll() is None:
            proc.kill()
        listener.close()
    log = mavutil.mavlink_connection(str(tlog), dialect="common")
    counts, pings = {}, []
    while (msg := log.recv_match()) is not None:
        counts[msg.get_type()] = counts.get(msg.get_type(), 0) + 1
        if msg.get_type() == "PING":
            pings.append((msg.get_srcSystem(), msg.time_usec))
    assert 3 <= counts.get("HEARTBEAT", 0) <= 4, counts
    assert (255, 4242) in pings, "the message received"
    assert (1, 4242) in pings, "and the reply sent"


def test_demo_flight_script_flies_and_writes_its_track(tmp_path):
    script = REPO / "gcs-scripts" / "demo_flight.py"
    assert subprocess.run([sys.executable, script, "--help"], capture_output=True, timeout=30).returncode == 0
    port = free_port()
    proc = subprocess.Popen([str(sitl_binary()), "run", "--no-default-links", "--link", f"udp://127.0.0.1:{port}",
                             "--speed", "5", "--duration", "200"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=REPO)
    try:
        track, png = tmp_path / "track.csv", tmp_path / "track.png"
        run = subprocess.run([sys.executable, script, "--connect", f"udpin:127.0.0.1:{port}", "--speed", "5",
                              "--track", track, "--plot", png], capture_output=True, text=True, timeout=120)
        assert run.returncode == 0, run.stdout + run.stderr
        assert "landed and disarmed" in run.stdout
        rows = list(csv.DictReader(open(track)))
        # The square's far corner was reached at a 45-degree roll.
        far = [r for r in rows if abs(float(r["x"]) - 2) < 0.05 and abs(float(r["y"]) - 2) < 0.05]
        assert far and all(abs(math.degrees(float(r["roll"])) - 45) < 2 for r in far)
        assert png.read_bytes().startswith(b"\x89PNG")
    finally:
        proc.kill()
        proc.wait(timeout=10)
    # Without a SITL it fails clearly, with a non-zero exit.
    run = subprocess.run([sys.executable, script, "--connect", f"udpin:127.0.0.1:{free_port()}", "--timeout", "1"],
                         capture_output=True, text=True, timeout=30)
    assert run.returncode != 0 and "no heartbeat" in run.stderr


def test_reposition_flies_there_in_auto_loiter(sitl):
    """MAV_CMD_DO_REPOSITION (COMMAND_INT, as QGroundControl's "go to"):
    the vehicle flies to the point and holds it in AUTO.LOITER, as PX4."""
    assert sitl.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)[0] == MAV.MAV_RESULT_ACCEPTED
    assert sitl.command(MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), 0, 0, float("nan"))[0] \
        == MAV.MAV_RESULT_ACCEPTED
    sitl.wait_until(lambda m: m.get_type() == "HEARTBEAT" and sitl.m.flightmode == "LOITER",
                    what="AUTO.LOITER after takeoff")
    home = sitl.state("HOME_POSITION")
    north, east = 3.0, -2.0
    lat = home.latitude + round(math.degrees(north / 6378137.0) * 1e7)
    lon = home.longitude + round(math.degrees(east / (6378137.0 * math.cos(math.radians(home.latitude * 1e-7)))) * 1e7)
    alt = home.altitude / 1000.0 + 3.0
    sitl.m.mav.command_int_send(1, 1, MAV.MAV_FRAME_GLOBAL, MAV.MAV_CMD_DO_REPOSITION, 0, 0,
                                -1, 0, 0, float("nan"), lat, lon, alt)
    ack = sitl.recv("COMMAND_ACK", cond=lambda m: m.command == MAV.MAV_CMD_DO_REPOSITION)
    assert ack.result == MAV.MAV_RESULT_ACCEPTED
    pos = sitl.wait_until(lambda m: m.get_type() == "LOCAL_POSITION_NED"
                          and math.dist((m.x, m.y, m.z), (north, east, -3.25)) < 0.05,
                          what="at the reposition point", timeout=30)
    sitl.m.wait_heartbeat(timeout=3)
    assert sitl.m.flightmode == "LOITER", sitl.m.flightmode
    assert math.dist((pos.x, pos.y), (north, east)) < 0.05
