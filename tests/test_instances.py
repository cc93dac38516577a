"""PX4 SITL's numbering of instances (`omni-sitl run --instance I`), four
processes side by side on their default ports, in a network namespace of
their own (`unshare -n`, tests/clients/netns_instances.py): each has system
id I + 1, every ground-station link reaches 14550, each API link its own
port (14540 + I; 14549 from instance 10 on), a command reaches only the
vehicle it is addressed to on the link it is sent on, MAVSDK (classic)
flies instance 2 on its port, and an instance started twice is refused
with the port it found taken. Four SITLs and MAVSDK load both cores: the
test runs alone (`serial`), so it does not starve the others' clocks."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent


@pytest.mark.serial
def test_instances_side_by_side_are_numbered_as_px4_sitl_and_do_not_cross_talk(binary):
    proc = subprocess.run(
        ["unshare", "-n", sys.executable, str(HERE / "clients/netns_instances.py"), "--sitl", str(binary),
         "--instances", "0", "1", "2", "11", "--mavsdk", "2"],
        capture_output=True, text=True, timeout=150)
    assert proc.returncode == 0, proc.stderr[-3000:]
    got = json.loads(proc.stdout.strip().splitlines()[-1])
    assert got["heard"] == {"gcs": [1, 2, 3, 12], "api0": [1], "api1": [2], "api2": [3], "api11": [12]}, got
    # Instance 1's API link: the arm of system 2 acked there alone; the arm
    # of system 1 sent on it reached nobody.
    assert got["acks"] == {"gcs": [], "api0": [], "api1": [[400, 0]], "api2": [], "api11": []}, got["acks"]
    assert got["armed"] == {"1": False, "2": True, "3": False, "12": False}, got["armed"]
    assert got["twice"]["code"] != 0 and "18570" in got["twice"]["stderr"], got["twice"]
    assert got["mavsdk_altitude"]["2"] > 2.5, got
    assert got["armed_after_mavsdk"] == {"1": False, "2": True, "3": True, "12": False}, got
    for i, err in zip((0, 1, 2, 11), got["stderr"]):
        assert f"MAVLink system {i + 1}," in err and "panicked" not in err, err


@pytest.mark.serial
def test_a_fleet_in_one_process_is_numbered_as_instances_and_flies_a_mavsdk_system_each(binary):
    """`run --count 3 --instance 1`: instances 1 to 3 in one process, on the
    ports separate processes would have; MAVSDK flies two of them at once,
    one System each."""
    proc = subprocess.run(
        ["unshare", "-n", sys.executable, str(HERE / "clients/netns_instances.py"), "--sitl", str(binary),
         "--instances", "1", "2", "3", "--fleet", "--mavsdk", "1", "3"],
        capture_output=True, text=True, timeout=150)
    assert proc.returncode == 0, proc.stderr[-3000:]
    got = json.loads(proc.stdout.strip().splitlines()[-1])
    assert got["heard"] == {"gcs": [2, 3, 4], "api1": [2], "api2": [3], "api3": [4]}, got
    assert got["acks"] == {"gcs": [], "api1": [], "api2": [[400, 0]], "api3": []}, got["acks"]
    assert got["armed"] == {"2": False, "3": True, "4": False}, got["armed"]
    assert got["twice"]["code"] != 0 and "18571" in got["twice"]["stderr"], got["twice"]
    assert got["mavsdk_altitude"]["1"] > 2.5 and got["mavsdk_altitude"]["3"] > 2.5, got
    assert got["armed_after_mavsdk"] == {"2": True, "3": True, "4": True}, got
    (err,) = got["stderr"]
    assert all(f"vehicle {k}: MAVLink system {k + 2}," in err for k in range(3)), err
