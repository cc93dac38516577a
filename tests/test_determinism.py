"""Determinism: the core tick is the same whether `omni-sitl sim` runs it
headless or `omni-sitl run` paces it against the wall clock with the network
live, so the same inputs at the same ticks give the same trajectory, bit for
bit (the CSVs are compared as bytes: every value is written as the shortest
decimal that round-trips its f64).

1. A scenario with setpoints, a disturbance and a rotor failure: `sim`,
   `run --scenario --speed 1` and `run --scenario --speed 10`.
2. A live pymavlink session at --speed 1 (arm, takeoff, offboard setpoints,
   a parameter change), recorded with --record; replayed with --replay at
   --speed 10 and unpaced (--speed inf): the same trajectory as the live one.
"""

import filecmp
import math
import threading
import time

import omnigcs
from omnigcs import MAV
from omnigcs.sitl import Sitl

SCENARIO = """
name = "determinism"
frame = "ned"
log_interval = 0.001

[[stages]]
name = "takeoff"
duration = 2.5
setpoint = { position = [0.0, 0.0, -2.0], attitude = [0.0, 0.0, 0.0] }

[[stages]]
name = "step and roll"
duration = 1.5
setpoint = { position = [1.0, -0.5, -2.5], attitude = [0.3, 0.0, 0.5] }

[[events]]
t = 1.0
disturbance = { frame = "world", force = [3.0, 0.0, 0.0], torque = [0.0, 0.2, 0.0] }

[[events]]
t = 3.0
rotor_failure = 4
"""


def sitl_run(*args, speed, timeout=60, count=1):
    """`omni-sitl run` on a link nobody listens to (each vehicle's), to its end."""
    with Sitl(*args, speed=speed, count=count) as s:
        assert s.wait(timeout) == 0, s.stderr


def rows(path):
    lines = path.read_text().splitlines()
    assert lines[0].startswith("t,px,py,pz,roll,pitch,yaw,"), lines[0]
    return lines


def test_a_scenario_flies_bit_identically_in_sim_and_at_speed_1_and_10(tmp_path):
    scen = tmp_path / "s.toml"
    scen.write_text(SCENARIO)
    sim = tmp_path / "sim.csv"
    res = omnigcs.sitl.run("sim", scen, "--out", sim)
    assert res.returncode == 0, res.stderr
    outs = {}
    for speed in (1, 10):
        outs[speed] = tmp_path / f"run{speed}.csv"
        sitl_run("--scenario", scen, "--out", outs[speed], speed=speed)
    lines = rows(sim)
    assert len(lines) == 4001 + 1, "t = 0, every ms to 4 s, the header"
    # The scenario did something worth comparing: it climbed, the failed
    # rotor stopped, and the position moved under the disturbance.
    last = [float(x) for x in lines[-1].split(",")]
    assert last[3] < -2.0 and abs(last[21 + 3]) < 1.0, last
    for speed, path in outs.items():
        other = rows(path)
        assert len(other) == len(lines), speed
        for k, (a, b) in enumerate(zip(lines, other)):
            assert a == b, f"--speed {speed} differs from sim at row {k}:\n{a}\n{b}"
        assert filecmp.cmp(sim, path, shallow=False)


def fly_live(link, seconds=6.0, key=None):
    """A short pymavlink session against a SITL at --speed 1 on a Link
    (signed with `key` if given)."""
    if key is not None:
        link.m.setup_signing(key, sign_outgoing=True, link_id=1)
    link.mav.param_set_send(1, 1, b"MIS_TAKEOFF_ALT", 1.5, MAV.MAV_PARAM_TYPE_REAL32)
    link.mav.command_long_send(1, 1, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    link.mav.command_long_send(1, 1, MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, float("nan"), 0, 0,
                               float("nan"))
    start = time.time()
    mask = 0b0000_1111_1111_1000  # position only
    offboard = False
    while time.time() - start < seconds:
        t = time.time() - start
        if t > 2.5:
            link.mav.set_position_target_local_ned_send(0, 1, 1, MAV.MAV_FRAME_LOCAL_NED, mask,
                                                        0.5 * (t - 2.5), 0, -1.75, 0, 0, 0,
                                                        0, 0, 0, 0, 0)
            if not offboard and t > 2.7:
                link.m.set_mode("OFFBOARD")
                offboard = True
        link.read(0.02)


def record_live(rec, live, *extra, key=None):
    """A live session (`fly_live`) at --speed 1 for 7 s, recorded to `rec`,
    its trajectory in `live`; returns the CSV lines, checked that it flew."""
    with Sitl("--duration", 7, "--record", rec, "--out", live, *extra, speed=1) as s:
        fly_live(s.connect(timeout=5.0, verbose=False), key=key)
        assert s.wait(30) == 0, s.stderr
    lines = rows(live)
    # It flew: climbed to 1.5 m above the 0.25 m resting height and moved north.
    final = [float(x) for x in lines[-1].split(",")]
    assert final[3] < -1.2 and final[1] > 0.3, lines[-1]
    return lines


def test_recorded_client_inputs_replay_bit_identically_at_any_speed(tmp_path):
    rec, live = tmp_path / "inputs.rec", tmp_path / "live.csv"
    duration = "7"
    lines = record_live(rec, live)
    assert rec.stat().st_size > 1000, "the session's datagrams were recorded"
    for speed in (10, math.inf):
        out = tmp_path / f"replay-{speed}.csv"
        sitl_run("--replay", rec, "--duration", duration, "--out", out, speed=speed)
        other = rows(out)
        assert len(other) == len(lines), speed
        for k, (a, b) in enumerate(zip(lines, other)):
            assert a == b, f"replay at --speed {speed} differs at row {k}:\n{a}\n{b}"
    # A replay reads no live socket: a client that talks to it meanwhile
    # (force disarm, land, mode changes) changes nothing.
    out = tmp_path / "replay-disturbed.csv"
    sent = 0
    with Sitl("--duration", duration, "--replay", rec, "--out", out, speed=2) as s:
        m = s.connect(timeout=5.0, verbose=False)
        while s.proc.poll() is None:
            m.mav.command_long_send(1, 1, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 21196, 0, 0, 0, 0, 0)
            m.mav.command_long_send(1, 1, MAV.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 0, 0, 0, 0)
            sent += 2
            time.sleep(0.01)
        assert s.wait(10) == 0, s.stderr
    assert sent > 100
    assert rows(out) == lines, "a live client changed a replay"


def test_a_tcp_session_with_clients_coming_and_going_replays_bit_identically(tmp_path):
    """Over a TCP server: the pilot's connection, a second client that
    connects and drops mid-flight, a third that takes its link and sends a
    mode change: the recording holds each connection's opening, and the
    replay equals the live flight."""
    rec, live = tmp_path / "tcp.rec", tmp_path / "tcp.csv"
    with Sitl("--duration", 7, "--record", rec, "--out", live, speed=1, tcp=True, links=0) as s:
        pilot = s.connect("tcp", timeout=5.0, verbose=False)
        others = []

        def visitors():
            time.sleep(1.5)
            others.append(s.connect("tcp", timeout=5.0, verbose=False, source=(254, 190)))
            time.sleep(1.0)
            others[0].close()
            time.sleep(0.5)
            third = s.connect("tcp", timeout=5.0, verbose=False, source=(253, 190))
            others.append(third)
            # Hold (AUTO.LOITER) after the pilot's offboard start: the vehicle stops moving north.
            time.sleep(2.0)
            third.m.set_mode("LOITER")

        thread = threading.Thread(target=visitors, daemon=True)
        thread.start()
        fly_live(pilot)
        thread.join(timeout=10)
        assert s.wait(30) == 0, s.stderr
        err = s.stderr
    assert err.count("connected") == 3 and "link 1: TCP" in err, err
    lines = rows(live)
    out = tmp_path / "tcp-replay.csv"
    sitl_run("--replay", rec, "--duration", 7, "--out", out, speed=math.inf)
    assert rows(out) == lines


def test_a_fleet_session_replays_bit_identically(tmp_path):
    """Three vehicles in one process, each commanded on its own link to its
    own takeoff altitude at its own time: the one recording replays all
    three trajectories bit for bit; replayed as fewer vehicles it is refused."""
    rec, live = tmp_path / "fleet.rec", tmp_path / "fleet.csv"
    with Sitl("--duration", 6, "--record", rec, "--out", live, speed=1, count=3) as s:
        links = [s.connect(0, vehicle=k, timeout=5.0, verbose=False) for k in range(3)]
        for k, link in enumerate(links):
            link.mav.param_set_send(k + 1, 1, b"MIS_TAKEOFF_ALT", 2.5 + 0.5 * k, MAV.MAV_PARAM_TYPE_REAL32)
            link.mav.command_long_send(k + 1, 1, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
            link.mav.command_long_send(k + 1, 1, MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, float("nan"), 0, 0,
                                       float("nan"))
            for _ in range(25):
                for other in links:
                    other.poll()
                time.sleep(0.02)
        assert s.wait(30) == 0, s.stderr
    flown = [rows(tmp_path / f"fleet-{k}.csv") for k in range(3)]
    heights = [-float(f[-1].split(",")[3]) - 0.25 for f in flown]
    assert heights[0] > 2.3 and heights[1] > heights[0] + 0.2 and heights[2] > heights[1] + 0.2, heights
    out = tmp_path / "again.csv"
    sitl_run("--replay", rec, "--duration", 6, "--out", out, speed=math.inf, count=3)
    for k in range(3):
        assert rows(tmp_path / f"again-{k}.csv") == flown[k], f"vehicle {k}'s replay differs"
    res = omnigcs.sitl.run("run", "--no-default-links", "--replay", rec, "--duration", 1)
    assert res.returncode != 0 and "this run has 1" in res.stderr, res.stderr


def test_a_signed_session_replays_bit_identically(tmp_path):
    """Replayed frames are verified against the clock they were recorded
    at, so a signed session replays as it flew (and so would one recorded
    long ago: see crates/omni-link/tests/ingest.rs)."""
    key = bytes(range(32))
    key_file = tmp_path / "key.hex"
    key_file.write_text(key.hex())
    rec, live = tmp_path / "signed.rec", tmp_path / "signed.csv"
    lines = record_live(rec, live, "--signing-key", key_file, key=key)
    out = tmp_path / "signed-replay.csv"
    sitl_run("--replay", rec, "--duration", 7, "--signing-key", key_file, "--out", out, speed=math.inf)
    assert rows(out) == lines
    # With another key every command of the recording is dropped: the
    # vehicle stays on the ground.
    other = tmp_path / "other.hex"
    other.write_text(bytes(32).hex())
    out2 = tmp_path / "wrong-key.csv"
    sitl_run("--replay", rec, "--duration", 7, "--signing-key", other, "--out", out2, speed=math.inf)
    last = [float(x) for x in rows(out2)[-1].split(",")]
    assert abs(last[3] + 0.25) < 1e-6, "with the wrong key nothing flew: " + rows(out2)[-1]


def test_a_cut_recording_is_refused_with_its_place(tmp_path):
    rec = tmp_path / "cut.rec"
    rec.write_bytes(b"OMNIREC\x02" + bytes(30))  # one empty record (21 bytes) and 9 of the next
    res = omnigcs.sitl.run("run", "--no-default-links", "--replay", rec, "--duration", 1)
    assert res.returncode != 0
    assert "byte 29" in res.stderr and "cut short" in res.stderr, res.stderr
