"""System tests: `--ulog` on `omni-sitl sim` and `run`, read by pyulog
(PX4's own reader): every topic is there, the ground truth equals the CSV
of the same run, the estimate and the setpoints say what the flight did,
PX4 v1.15's state numbers, the parameters; a file cut at any byte after the
definitions reads up to the cut; a killed `run` leaves a readable file.
"""

import math
import random
import signal
import struct
import subprocess
import time

import numpy as np
import pytest
from pyulog import ULog

import omnigcs
from test_sim_plot import read_csv

TOPICS = {
    "vehicle_local_position", "vehicle_attitude", "vehicle_angular_velocity",
    "vehicle_local_position_groundtruth", "vehicle_attitude_groundtruth",
    "vehicle_angular_velocity_groundtruth", "trajectory_setpoint",
    "vehicle_local_position_setpoint", "vehicle_attitude_setpoint",
    "vehicle_thrust_setpoint", "vehicle_torque_setpoint", "actuator_motors",
    "esc_status", "vehicle_status", "battery_status", "sensor_combined",
}
# PX4 v1.15's vehicle_status numbers.
POSCTL, AUTO_LOITER, OFFBOARD, AUTO_TAKEOFF, AUTO_LAND = 2, 4, 14, 17, 18
DISARMED, ARMED = 1, 2
ATTITUDE = (0.7, -0.5, 1.0)  # roll, pitch, yaw held in offboard, rad
FAILS_AT = 8.0  # rotor 3 fails, s

SCENARIO = f"""
name = "ulog"
frame = "ned"
log_interval = 0.01

[[stages]]
name = "arm"
duration = 0.5
command = "arm"

[[stages]]
name = "takeoff"
duration = 5.0
command = "takeoff"
altitude = 2.0

[[stages]]
name = "turned"
duration = 5.0
setpoint = {{ position = [1.0, -0.5, -2.5], attitude = [{ATTITUDE[0]}, {ATTITUDE[1]}, {ATTITUDE[2]}] }}

[[stages]]
name = "land"
duration = 10.0
command = "land"

[[events]]
t = {FAILS_AT}
rotor_failure = 3
"""


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    """The scenario flown once by `sim` with --out and --ulog: (csv rows, ULog, path)."""
    d = tmp_path_factory.mktemp("ulog")
    (d / "s.toml").write_text(SCENARIO)
    proc = omnigcs.sitl.run("sim", d / "s.toml", "--out", d / "s.csv", "--ulog", d / "s.ulg")
    assert proc.returncode == 0, proc.stderr
    _, rows = read_csv(d / "s.csv")
    return np.array(rows), ULog(str(d / "s.ulg")), d / "s.ulg"


def topic(ulog, name):
    """The data of topic `name` (instance 0): a dict of numpy arrays."""
    hits = [d for d in ulog.data_list if d.name == name and d.multi_id == 0]
    assert len(hits) == 1, f"{name}: {len(hits)} instances"
    return hits[0].data


def at_csv_times(rows, data):
    """(CSV rows, the topic's indices) at the times both hold."""
    t_csv = np.round(rows[:, 0] * 1e6).astype(np.int64)
    ts = data["timestamp"].astype(np.int64)
    common, i_csv, i_log = np.intersect1d(t_csv, ts, return_indices=True)
    return rows[i_csv], i_log


def quat(roll, pitch, yaw):
    """ZYX Euler angles to (w, x, y, z)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])


def angle_between(q1, q2):
    """Rotation angle between two unit quaternions, rad (from their chord,
    which stays accurate near zero where an arccosine of the dot does not)."""
    s = 1.0 if float(np.dot(q1, q2)) >= 0 else -1.0
    return 4 * math.asin(min(1.0, float(np.linalg.norm(q1 - s * q2)) / 2))


def rotate(q, v):
    """v (body) turned by q (w, x, y, z) into the world frame."""
    w, x, y, z = q
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    return r @ v


def test_every_topic_is_there_at_100_hz_with_the_info_and_parameters(flown):
    rows, ulog, _ = flown
    names = {d.name for d in ulog.data_list}
    assert TOPICS <= names, TOPICS - names
    duration = rows[-1, 0]
    for name in TOPICS - {"vehicle_status", "battery_status"}:
        ts = topic(ulog, name)["timestamp"]
        # The IMU is stamped when it was sampled: before the tick it is logged after.
        late = 0.001 if name == "sensor_combined" and ts[-1] else 0.0
        assert ts[0] == 0 and abs(ts[-1] * 1e-6 + late - duration) < 1e-9, name
        assert np.all(np.diff(ts[1:]) == 10_000), f"{name}: 100 Hz, no gap"
    for name in ("vehicle_status", "battery_status"):
        ts = topic(ulog, name)["timestamp"]
        assert np.all(np.diff(ts) > 0) and np.max(np.diff(ts)) <= 100_000, name
    assert ulog.msg_info_dict["sys_name"] == "omni-sitl"
    assert ulog.msg_info_dict["px4_msgs_release"] == "v1.15"
    params = ulog.initial_parameters
    assert params["OFF_F_MAX"] == pytest.approx(50.0)
    assert params["NAV_DLL_ACT"] == 0 and isinstance(params["NAV_DLL_ACT"], int)
    assert params["MIS_TAKEOFF_ALT"] == pytest.approx(2.0)
    assert len(params) > 50
    assert not ulog.dropouts


def test_the_ground_truth_equals_the_csv_of_the_same_run(flown):
    rows, ulog, _ = flown
    pos = topic(ulog, "vehicle_local_position_groundtruth")
    att = topic(ulog, "vehicle_attitude_groundtruth")
    rates = topic(ulog, "vehicle_angular_velocity_groundtruth")
    esc = topic(ulog, "esc_status")
    r, i = at_csv_times(rows, pos)
    assert len(r) == len(rows), "a ULog sample at every CSV row (10 ms, stage ends on it)"
    eps = 2e-6  # float32
    for k, axis in enumerate("xyz"):
        np.testing.assert_allclose(pos[axis][i], r[:, 1 + k], atol=eps * 10, rtol=eps)
    worst = 0.0
    for j, row in zip(i, r):
        q = np.array([att[f"q[{k}]"][j] for k in range(4)], dtype=float)
        worst = max(worst, angle_between(q, quat(*row[4:7])))
        # Body velocity (CSV u, v, w) turned by the attitude is NED velocity.
        v_ned = rotate(q / np.linalg.norm(q), row[7:10])
        v_log = np.array([pos["vx"][j], pos["vy"][j], pos["vz"][j]])
        assert np.max(np.abs(v_log - v_ned)) < 1e-5, (row[0], v_log, v_ned)
        w = np.array([rates[f"xyz[{k}]"][j] for k in range(3)])
        assert np.max(np.abs(w - row[10:13])) < 1e-5, row[0]
    assert worst < 1e-5, f"attitude differs from the CSV's Euler angles by {worst} rad"
    # ESC speeds (rpm, rounded to whole rpm) are the CSV's n1..n8.
    r, i = at_csv_times(rows, esc)
    for k in range(8):
        assert np.max(np.abs(esc[f"esc[{k}].esc_rpm"][i] - r[:, 21 + k])) <= 0.5 + 1e-6, k


def test_the_estimate_setpoints_and_wrench_say_what_was_flown(flown):
    rows, ulog, _ = flown
    est, truth = topic(ulog, "vehicle_local_position"), topic(ulog, "vehicle_local_position_groundtruth")
    for axis in "xyz":
        assert np.max(np.abs(est[axis] - truth[axis])) < 0.1, axis
    assert np.all(est["xy_valid"] == 1) and est["ref_lat"][0] != 0
    sp = topic(ulog, "vehicle_attitude_setpoint")
    ts = sp["timestamp"] * 1e-6
    held = (ts > 7.0) & (ts < FAILS_AT)  # the turned stage, after the turn
    want = quat(*ATTITUDE)
    for j in np.flatnonzero(held):
        q = np.array([sp[f"q_d[{k}]"][j] for k in range(4)], dtype=float)
        assert angle_between(q, want) < 0.1, (ts[j], q)
    traj = topic(ulog, "trajectory_setpoint")
    end_turn = np.flatnonzero(np.isclose(traj["timestamp"], 10.5e6))[0]
    np.testing.assert_allclose([traj[f"position[{k}]"][end_turn] for k in range(3)],
                               [1.0, -0.5, -2.5], atol=0.02)
    # In the hover before the turn the thrust demand carries the weight:
    # its NED z is -m g / OFF_F_MAX.
    pos_sp = topic(ulog, "vehicle_local_position_setpoint")
    hover = np.flatnonzero((pos_sp["timestamp"] > 4.5e6) & (pos_sp["timestamp"] < 5.5e6))
    fz = pos_sp["thrust[2]"][hover]
    weight = ulog.initial_parameters["OFF_F_MAX"]
    assert np.all(fz < 0)
    mg = -np.median(fz) * weight
    assert 15 < mg < 40, f"weight carried {mg} N"
    thrust = topic(ulog, "vehicle_thrust_setpoint")
    assert np.max(np.abs([thrust[f"xyz[{k}]"] for k in range(3)])) > 0.2
    motors = topic(ulog, "actuator_motors")
    armed = motors["timestamp"] > 1e6
    assert np.all(np.isnan(motors["control[8]"]))  # no ninth motor
    assert np.all(np.abs(motors["control[0]"][armed][:500]) <= 1.0)
    imu = topic(ulog, "sensor_combined")
    rest = imu["timestamp"] < 0.4e6
    assert np.median(imu["accelerometer_m_s2[2]"][rest]) == pytest.approx(-9.81, abs=0.1)


def test_states_as_px4_v115_numbers_them_and_what_was_said(flown):
    rows, ulog, _ = flown
    st = topic(ulog, "vehicle_status")
    seq = [int(s) for k, s in enumerate(st["nav_state"]) if k == 0 or s != st["nav_state"][k - 1]]
    # Disarmed after the landing, the commander is back in position control.
    assert seq == [POSCTL, AUTO_TAKEOFF, AUTO_LOITER, OFFBOARD, AUTO_LAND, POSCTL], seq
    arming = st["arming_state"]
    # Armed by the first stage (at t = 0), disarmed by the touchdown.
    assert arming[0] == ARMED and arming[-1] == DISARMED
    disarmed_at = st["timestamp"][np.flatnonzero(arming == DISARMED)[0]] * 1e-6
    assert disarmed_at > 12.0, disarmed_at
    took_off = st["takeoff_time"][arming == ARMED]
    assert np.all(took_off[-10:] > st["armed_time"][arming == ARMED][-10:])
    # The failure: found by the controller, shown in ESC and status.
    failed = st["failure_detector_status"] & 128
    t_fail = st["timestamp"][np.flatnonzero(failed)[0]] * 1e-6
    assert FAILS_AT < t_fail < FAILS_AT + 0.3
    esc = topic(ulog, "esc_status")
    assert np.all(esc["esc[2].failures"][esc["timestamp"] > (t_fail + 0.1) * 1e6] != 0)
    assert np.all(esc["esc[0].failures"] == 0)
    said = [(m.timestamp * 1e-6, m.message) for m in ulog.logged_messages]
    assert any("rotor 3" in text and FAILS_AT < t < FAILS_AT + 0.3 for t, text in said), said
    battery = topic(ulog, "battery_status")
    assert np.all(np.diff(battery["remaining"]) <= 1e-7)
    assert 13.0 < battery["voltage_v"][-1] < 16.9 and battery["cell_count"][0] == 4


def messages(data):
    """The file's messages after its header, walked by their own sizes:
    (offset, type, payload) of each whole one."""
    at, out = 16, []
    while at + 3 <= len(data):
        size, kind = struct.unpack_from("<HB", data, at)
        if at + 3 + size > len(data):
            break
        out.append((at, chr(kind), data[at + 3:at + 3 + size]))
        at += 3 + size
    return out


def counts_before(msgs, cut):
    """Data samples per topic name in the messages wholly before byte `cut`."""
    names, counts = {}, {}
    for at, kind, p in msgs:
        if at + 3 + len(p) > cut:
            break
        if kind == "A":
            names[struct.unpack_from("<H", p, 1)[0]] = p[3:].decode()
        elif kind == "D":
            name = names[struct.unpack_from("<H", p, 0)[0]]
            counts[name] = counts.get(name, 0) + 1
    return counts


def test_a_file_cut_at_any_byte_after_the_definitions_reads_up_to_the_cut(tmp_path):
    scenario = tmp_path / "s.toml"
    scenario.write_text(SCENARIO.replace("duration = 5.0\ncommand", "duration = 0.5\ncommand"))
    full = tmp_path / "f.ulg"
    proc = omnigcs.sitl.run("sim", scenario, "--out", tmp_path / "f.csv", "--ulog", full)
    assert proc.returncode == 0, proc.stderr
    data = full.read_bytes()
    msgs = messages(data)
    assert msgs[-1][0] + 3 + len(msgs[-1][2]) == len(data), "the whole file is whole messages"
    defs_end = next(at for at, kind, _ in msgs if kind == "A")
    whole = ULog(str(full))
    rng = random.Random(18)
    # Every byte of the first samples (more than one 10 ms sample of all
    # topics), then random cuts over the rest.
    cuts = list(range(defs_end, defs_end + 1600)) + rng.sample(range(defs_end, len(data)), 150)
    cut_file = tmp_path / "cut.ulg"
    for cut in cuts:
        cut_file.write_bytes(data[:cut])
        part = ULog(str(cut_file))
        got = {d.name: len(d.data["timestamp"]) for d in part.data_list}
        want = counts_before(msgs, cut)
        assert {k: v for k, v in got.items() if v} == want, cut
        for d in part.data_list:
            ref = next(w for w in whole.data_list if w.name == d.name)
            n = len(d.data["timestamp"])
            for field in ("timestamp", next(iter(k for k in d.data if k != "timestamp"))):
                np.testing.assert_array_equal(d.data[field], ref.data[field][:n], err_msg=f"{cut} {field}")
        assert part.initial_parameters == whole.initial_parameters


def test_a_killed_run_leaves_a_readable_log_and_a_stopped_one_a_whole_one(tmp_path):
    for sig in (signal.SIGKILL, signal.SIGTERM):
        path = tmp_path / f"run-{sig.name}.ulg"
        proc = subprocess.Popen([str(omnigcs.sitl.binary()), "run", "--no-default-links",
                                 "--speed", "4", "--ulog", str(path)],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        try:
            deadline = time.monotonic() + 20
            while (not path.exists() or path.stat().st_size < 200_000) and time.monotonic() < deadline:
                time.sleep(0.05)
            proc.send_signal(sig)
            proc.wait(timeout=10)
        finally:
            proc.kill()
        data = path.read_bytes()
        assert len(data) >= 200_000, "it wrote as it flew"
        log = ULog(str(path))
        ts = topic(log, "vehicle_attitude")["timestamp"]
        assert len(ts) > 50 and np.all(np.diff(ts) == 10_000)
        msgs = messages(data)
        whole = msgs[-1][0] + 3 + len(msgs[-1][2]) == len(data)
        if sig == signal.SIGTERM:
            assert proc.returncode == 0 and whole, "a stopped run ends its last message"
        assert counts_before(msgs, len(data))["vehicle_attitude"] == len(ts)


def log_data(link, seconds=1.0):
    """Every LOG_DATA that comes within `seconds` wall s."""
    got, end = [], time.time() + seconds
    while time.time() < end:
        m = link.absent("LOG_DATA", max(end - time.time(), 0.01))
        if m is not None:
            got.append(m)
    return got


def test_the_log_protocol_serves_the_folders_ulog_files_and_answers_bad_requests(start_sitl, run_script, tmp_path):
    logs = tmp_path / "logs"
    logs.mkdir()
    earlier = logs / "a-earlier.ulg"
    proc = omnigcs.sitl.run("sim", omnigcs.sitl.REPO / "scenarios" / "takeoff-land.toml",
                            "--out", tmp_path / "e.csv", "--ulog", earlier)
    assert proc.returncode == 0, proc.stderr
    (logs / "notes.txt").write_text("not a log")
    sitl = start_sitl("--ulog", logs / "b-now.ulg")
    v = sitl.connect(timeout=5.0, verbose=False)
    v.pump(sim=1.0)
    found = omnigcs.logs.entries(v)
    assert [e.id for e in found] == [0, 1], found
    assert found[0].size == earlier.stat().st_size and found[1].size > 0
    assert abs(found[0].time_utc - earlier.stat().st_mtime) < 2
    whole = omnigcs.logs.download(v, found[0])
    assert whole == earlier.read_bytes()
    # This run's log, as far as it was written when listed, reads in pyulog.
    now = omnigcs.logs.download(v, found[1])
    (tmp_path / "now.ulg").write_bytes(now)
    assert TOPICS <= {d.name for d in ULog(str(tmp_path / "now.ulg")).data_list}
    # A part: 200 bytes from byte 1000 come as 90, 90 and 20.
    v.m.mav.log_request_data_send(1, 1, 0, 1000, 200)
    part = log_data(v)
    assert [(m.ofs, m.count) for m in part] == [(1000, 90), (1090, 90), (1180, 20)], part
    assert b"".join(bytes(m.data[:m.count]) for m in part) == earlier.read_bytes()[1000:1200]
    # No such log, or past its end: one empty LOG_DATA at once.
    for log_id, ofs in ((7, 0), (0, found[0].size), (0, 2**32 - 1)):
        v.m.mav.log_request_data_send(1, 1, log_id, ofs, 90)
        got = log_data(v, 0.5)
        assert [(m.id, m.ofs, m.count) for m in got] == [(log_id, ofs, 0)], (log_id, ofs, got)
    # LOG_REQUEST_END stops a download under way.
    v.m.mav.log_request_data_send(1, 1, 0, 0, 0xFFFFFFFF)
    v.recv("LOG_DATA")
    v.m.mav.log_request_end_send(1, 1)
    time.sleep(0.2)
    v.poll()
    assert v.absent("LOG_DATA", 0.5) is None, "the download went on after LOG_REQUEST_END"
    # Erase is refused: the files stay.
    after = len(v.texts)
    v.m.mav.log_erase_send(1, 1)
    assert "log erase refused" in v.wait_text("log erase", after)
    assert earlier.exists() and (logs / "b-now.ulg").exists()
    # The script lists and downloads as a user runs it.
    out = run_script("logs.py", "--connect", sitl.url(), "--speed", "5", "list")
    assert out.returncode == 0 and "2 logs" in out.stdout, out.stderr
    out = run_script("logs.py", "--connect", sitl.url(), "--speed", "5", "download", "0", "--dir", tmp_path / "d")
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "d" / "log-0.ulg").read_bytes() == earlier.read_bytes()
    out = run_script("logs.py", "--connect", sitl.url(), "--speed", "5", "download", "9")
    assert out.returncode != 0 and "no log '9'" in out.stderr, out.stderr


def test_without_ulog_there_are_no_logs(sitl):
    assert omnigcs.logs.entries(sitl) == []
    sitl.m.mav.log_request_data_send(1, 1, 0, 0, 90)
    got = log_data(sitl, 0.5)
    assert [(m.id, m.ofs, m.count) for m in got] == [(0, 0, 0)], got


def test_a_write_error_on_the_ulog_stops_the_run_and_names_the_file(tmp_path):
    scenario = tmp_path / "s.toml"
    scenario.write_text(SCENARIO)
    proc = omnigcs.sitl.run("sim", scenario, "--out", tmp_path / "s.csv", "--ulog", "/dev/full")
    assert proc.returncode == 1, (proc.returncode, proc.stderr)
    assert "cannot write /dev/full" in proc.stderr, proc.stderr
    rows = (tmp_path / "s.csv").read_text().splitlines()
    assert 2 <= len(rows) < 200, "stopped at once, the CSV flushed up to there"
    proc = omnigcs.sitl.run("sim", scenario, "--out", tmp_path / "s.csv", "--ulog", tmp_path / "no" / "x.ulg")
    assert proc.returncode == 1 and "cannot create" in proc.stderr, proc.stderr


def test_a_parameter_changed_in_flight_is_logged_when_it_changed(start_sitl, tmp_path):
    path = tmp_path / "p.ulg"
    sitl = start_sitl("--ulog", path)
    v = sitl.connect(timeout=5.0, verbose=False)
    v.pump(sim=1.0)
    now, refused = v.param_set("MIS_TAKEOFF_ALT", 3.5)
    assert not refused and now == pytest.approx(3.5)
    t_set = v.t
    v.pump(sim=1.0)
    sitl.stop()
    log = ULog(str(path))
    assert log.initial_parameters["MIS_TAKEOFF_ALT"] == pytest.approx(2.0)
    changed = [(ts * 1e-6, name, value) for ts, name, value in log.changed_parameters]
    hits = [c for c in changed if c[1] == "MIS_TAKEOFF_ALT"]
    assert len(hits) == 1 and hits[0][2] == pytest.approx(3.5), changed
    assert abs(hits[0][0] - t_set) < 0.2, (hits, t_set)
