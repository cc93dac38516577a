"""A fleet in one process (`omni-sitl run --count N`, or `--fleet FILE`) on
one simulation clock: each vehicle its own system id (instance + 1), links,
parameters and logs, 3 m apart eastwards or where the fleet file puts it;
pymavlink flies three of them to three different waypoints at the same
time."""

import math
import subprocess
import time

import omnigcs
import pytest
from omnigcs import MAV
from omnigcs.units import latlon_to_ned, ned_to_latlon

# Where each vehicle goes: (north, east) m from the fleet's origin (vehicle 0's home).
GOALS = [(6.0, -2.0), (-4.0, 3.0), (2.0, 10.0)]
ALT = 3.0  # m above the ground


def positions(link):
    """(north, east) of the newest GLOBAL_POSITION_INT from the fleet's origin, and its altitude AMSL."""
    gp = link.latest["GLOBAL_POSITION_INT"]
    return latlon_to_ned(gp.lat, gp.lon), gp.alt / 1e3


@pytest.mark.serial
def test_three_vehicles_of_one_process_fly_to_three_waypoints_at_the_same_time(start_sitl, take_off, tmp_path):
    sitl = start_sitl("--out", tmp_path / "fleet.csv", count=3)
    links = [sitl.connect(0, vehicle=k, timeout=5.0, verbose=False, log=True) for k in range(3)]
    for k, link in enumerate(links):
        assert link.latest["HEARTBEAT"].get_srcSystem() == k + 1
        link.pump(lambda m: m.get_type() == "GLOBAL_POSITION_INT", timeout=5, what="a global position")
        (north, east), _ = positions(link)
        assert abs(north) < 0.05 and abs(east - 3.0 * k) < 0.05, (k, north, east)
        # Each vehicle's local frame is its own: it starts at its origin.
        assert abs(link.track[-1][1]) < 0.01 and abs(link.track[-1][2]) < 0.01, link.track[-1]
    for link in links:
        # What the others said meanwhile overflowed their sockets: read it first.
        for other in links:
            other.poll()
        take_off(link)
    ground = positions(links[0])[1] - 2.0  # take_off climbs 2 m (MIS_TAKEOFF_ALT)
    # All three repositioned at once (PX4's goto, DO_REPOSITION in the global frame).
    for link, (n, e) in zip(links, GOALS):
        for other in links:
            other.poll()
        lat, lon = ned_to_latlon(n, e)
        result, texts = link.command_int(MAV.MAV_CMD_DO_REPOSITION, MAV.MAV_FRAME_GLOBAL, (-1, 1, 0, math.nan),
                                         lat, lon, ground + ALT)
        assert result == MAV.MAV_RESULT_ACCEPTED, texts
    t0 = links[0].t
    arrived = [None] * 3
    while None in arrived:
        time.sleep(0.005)
        for k, link in enumerate(links):
            link.poll()
            (n, e), alt = positions(link)
            near = math.hypot(n - GOALS[k][0], e - GOALS[k][1]) < 0.2 and abs(alt - ground - ALT) < 0.2
            if near and arrived[k] is None:
                arrived[k] = link.t
            assert link.t - t0 < 40, f"vehicle {k} at {(n, e, alt)} after 40 s"
    # They flew at the same time: the trips (6.3, 4.0 and 4.5 m) end in the
    # order of their lengths, the last before twice the first's time.
    trips = [math.hypot(n, e - 3.0 * k) for k, (n, e) in enumerate(GOALS)]
    assert sorted(range(3), key=lambda k: arrived[k]) == sorted(range(3), key=lambda k: trips[k]), (arrived, trips)
    assert max(arrived) - t0 < 2 * (min(arrived) - t0), (arrived, t0)
    # Each vehicle's trajectory is its own CSV.
    for k in range(3):
        lines = (tmp_path / f"fleet-{k}.csv").read_text().splitlines()
        assert lines[0].startswith("t,px,py,pz") and len(lines) > 100, k


def test_a_fleets_link_must_say_whose_it_is(binary):
    r = omnigcs.sitl.run("run", "--no-default-links", "--count", "2", "--link", "udp://127.0.0.1:15000",
                         "--duration", "1", timeout=20)
    assert r.returncode != 0 and "says whose it is" in r.stderr, r.stderr
    r = omnigcs.sitl.run("run", "--no-default-links", "--count", "2", "--link", "7=udp://127.0.0.1:15000",
                         "--duration", "1", timeout=20)
    assert r.returncode != 0 and "no instance 7" in r.stderr, r.stderr


def test_a_fleet_file_gives_each_vehicle_its_instance_vehicle_start_and_heading(binary, apc1_vehicle, tmp_path):
    """Two vehicles of a fleet file: instance 4 at 5 m north heading east,
    instance 7 with its own vehicle file (APC model 1 propellers: it cannot
    hover) 2 m south and 4 m east; each on its own link."""
    ports = [omnigcs.sitl.free_port() for _ in range(2)]
    fleet = tmp_path / "fleet.toml"
    fleet.write_text(f"""
[[vehicle]]
instance = 4
start = [5.0, 0.0]
yaw = 90.0
links = ["udp://127.0.0.1:{ports[0]}"]

[[vehicle]]
instance = 7
file = "{apc1_vehicle.name}"
start = [-2.0, 4.0]
links = ["udp://127.0.0.1:{ports[1]}"]
""")
    proc = subprocess.Popen([str(binary), "run", "--no-default-links", "--fleet", str(fleet), "--speed", "5"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    try:
        links = [omnigcs.connect(f"udpin:127.0.0.1:{p}", timeout=5.0, verbose=False, target=(sysid, 1), speed=5)
                 for p, sysid in zip(ports, (5, 8))]
        for link, sysid, start, yaw in zip(links, (5, 8), ((5.0, 0.0), (-2.0, 4.0)), (90.0, 0.0)):
            assert link.latest["HEARTBEAT"].get_srcSystem() == sysid
            link.pump(lambda m: m.get_type() == "GLOBAL_POSITION_INT", timeout=5, what="a global position")
            (n, e), _ = positions(link)
            assert math.hypot(n - start[0], e - start[1]) < 0.05, (sysid, n, e)
            att = link.recv("ATTITUDE", 5)
            assert abs(math.degrees(att.yaw) - yaw) < 0.5, (sysid, math.degrees(att.yaw))
            assert link.param_get("MAV_SYS_ID") == sysid
        result, _ = links[0].command_long(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        assert result == MAV.MAV_RESULT_ACCEPTED
        result, texts = links[1].command_long(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        assert result == MAV.MAV_RESULT_DENIED and any("cannot hover" in t for t in texts), texts
    finally:
        proc.terminate()
        err = proc.communicate(timeout=10)[1]
    assert "vehicle 1: MAVLink system 8," in err, err


def test_a_bad_fleet_file_is_refused_with_its_field_and_line(binary, tmp_path):
    fleet = tmp_path / "fleet.toml"
    fleet.write_text("[[vehicle]]\ninstance = 3\n\n[[vehicle]]\ninstance = 3\n")
    r = omnigcs.sitl.run("run", "--fleet", fleet, "--duration", "1", timeout=20)
    assert r.returncode != 0 and "vehicle[1].instance" in r.stderr and "line 5" in r.stderr, r.stderr


FLEET_SCENARIO = """
name = "fleet"
frame = "ned"
log_interval = 0.01

[[fleet]]
[[fleet]]
start = [0.0, 4.0]
[[fleet]]
instance = 5
start = [-3.0, 0.0]

[[stages]]
name = "to the point"
duration = 6.0
setpoint = { position = [2.0, 0.0, -2.0], attitude = [0.0, 0.0, 0.0] }
"""


def test_a_scenarios_fleet_flies_headless_one_csv_per_vehicle_from_its_own_start(tmp_path):
    scen = tmp_path / "fleet.toml"
    scen.write_text(FLEET_SCENARIO)
    r = omnigcs.sitl.run("sim", scen, "--out", tmp_path / "f.csv")
    assert r.returncode == 0, r.stderr
    for i, start in ((0, (0.0, 0.0)), (1, (0.0, 4.0)), (5, (-3.0, 0.0))):
        rows = [[float(x) for x in line.split(",")] for line in (tmp_path / f"f-{i}.csv").read_text().splitlines()[1:]]
        assert rows[0][1:3] == list(start), (i, rows[0][:4])
        # Every vehicle goes to the scenario's one setpoint, from where it started.
        end = rows[-1]
        assert math.dist(end[1:4], (2.0, 0.0, -2.0)) < 0.05, (i, end[:4])
    assert "vehicle of instance 5:" in r.stdout, r.stdout
    # The same file live: instances 0, 1 and 5 (systems 1, 2, 6), each on its own link.
    ports = [omnigcs.sitl.free_port() for _ in range(3)]
    links = [f"{i}=udp://127.0.0.1:{p}" for i, p in zip((0, 1, 5), ports)]
    r = omnigcs.sitl.run("run", "--no-default-links", "--scenario", scen, "--speed", "inf",
                         *[x for link in links for x in ("--link", link)], timeout=60)
    assert r.returncode == 0 and "vehicle 2: MAVLink system 6," in r.stderr, r.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text(FLEET_SCENARIO.replace("instance = 5", "instance = 1"))
    r = omnigcs.sitl.run("sim", bad, "--out", tmp_path / "b.csv")
    assert r.returncode != 0 and "fleet[2].instance" in r.stderr and "line 10" in r.stderr, r.stderr
