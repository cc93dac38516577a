"""MAVSDK-Python's own examples (tests/clients/mavsdk, unchanged) against
`omni-sitl run` at real time on PX4's default ports, each in a network
namespace of its own (`unshare -n`). They pace themselves in wall time, so
these tests take as long as the examples do (about 60 s, 12 s, 35 s and
75 s)."""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
REST = 0.25  # height of the resting vehicle's centre, m


def run_example(binary, name, timeout=150, runs_for_ever=False, mode="OFFBOARD", server=False, lists=False,
                extra=()):
    """Runs an example; `runs_for_ever`: it loops until killed (goto.py),
    so the runner's timeout ends it; `server`: a mavsdk_server is started
    for it (netns_run.py --server); `lists`: the vehicle's mission, fence
    and rally lists are downloaded after it (netns_run.py --lists);
    `extra`: more netns_run.py options."""
    proc = subprocess.run(
        ["unshare", "-n", sys.executable, str(HERE / "clients/netns_run.py"), "--sitl", str(binary),
         "--example", str(HERE / "clients/mavsdk" / name), "--timeout", str(timeout)]
        + (["--server"] if server else []) + (["--lists"] if lists else []) + list(map(str, extra)),
        capture_output=True, text=True, timeout=timeout + 60)
    assert proc.returncode == 0, proc.stderr[-2000:]
    seen = json.loads(proc.stdout.strip().splitlines()[-1])
    print(seen["output"])
    assert seen["rc"] == ("timeout" if runs_for_ever else 0), seen["output"][-2000:]
    assert "failed with error code" not in seen["output"], seen["output"]
    assert mode in seen["modes"], set(seen["modes"])
    return seen


def height(p):
    return -p[3] - REST


def test_mavsdk_offboard_velocity_body_climbs_turns_and_circles(binary):
    seen = run_example(binary, "offboard_velocity_body.py")
    track, att = seen["track"], seen["attitude"]
    # "Turn clock-wise and climb": 1 m/s up for 5 s.
    assert max(height(p) for p in track) > 3.5, max(height(p) for p in track)
    # 60 deg/s for 5 s, and back: the yaw travels about 10 rad in all.
    travel = sum(abs(math.remainder(b[3] - a[3], math.tau)) for a, b in zip(att, att[1:]))
    assert travel > 8.0, travel
    # "Fly a circle" at 5 m/s forward (REF_VEL_MAX 3 m/s here).
    speed = max(math.hypot(p[4], p[5]) for p in track)
    assert 2.5 < speed < 3.3, speed


def test_mavsdk_offboard_attitude_flies_on_its_thrust(binary):
    seen = run_example(binary, "offboard_attitude.py", timeout=60)
    track, att = seen["track"], seen["attitude"]
    # "Go up at 70% thrust": it leaves the ground (it did not when the
    # scalar thrust was ignored), then rolls 30 degrees each way.
    assert max(height(p) for p in track) > 1.0, max(height(p) for p in track)
    rolls = [math.degrees(a[1]) for a in att]
    assert max(rolls) > 25.0 and min(rolls) < -25.0, (max(rolls), min(rolls))


def test_mavsdk_goto_flies_towards_its_global_target(binary):
    """goto.py: takeoff, then action.goto_location (MAV_CMD_DO_REPOSITION as
    COMMAND_INT, altitude AMSL) to a point 191 m west, 15 m south and 20 m
    above home; it then stays connected for ever, so it is ended after 35 s.
    The vehicle holds AUTO.LOITER while it flies there: on the straight line
    from where it took off (2 m up) to the target at REF_VEL_MAX, so 20 m
    high only at the end."""
    seen = run_example(binary, "goto.py", timeout=35, runs_for_ever=True, mode="LOITER")
    last = seen["track"][-1]
    east, target_east = last[2], -191.4
    assert east < -40.0, last  # well on its way west
    heading = math.degrees(math.atan2(east, last[1]))
    assert -100.0 < heading < -88.0, heading  # the target's bearing: -94.5 degrees
    progress = east / target_east
    on_line = 2.0 + (20.0 - 2.0) * progress
    assert abs(height(last) - on_line) < 1.0, (height(last), on_line)


def test_mavsdk_do_orbit_circles_its_centre_facing_it(binary):
    """do_orbit.py: takeoff, then action.do_orbit (DO_ORBIT as COMMAND_INT,
    its altitude AMSL in MAVSDK's default frame, as PX4 reads it): 10 m
    round a point 54 m away, 10 m above where it took off, at 2 m/s,
    facing the centre; 60 s later it returns. About 75 s."""
    seen = run_example(binary, "do_orbit.py", timeout=120, mode="ORBIT")
    lat0, lon0 = 47.3977420, 8.5455940  # HOME_LAT, HOME_LON
    north = math.radians(47.398036222362471 - lat0) * 6378137.0
    east = math.radians(8.5450146439425509 - lon0) * 6378137.0 * math.cos(math.radians(lat0))
    track, att = seen["track"], seen["attitude"]
    on = [p for p in track if abs(math.hypot(p[1] - north, p[2] - east) - 10.0) < 0.5]
    assert on and on[-1][0] - on[0][0] > 30.0, len(on)
    # Settled from 5 s after reaching the circle until it returns.
    settled = [p for p in track if on[0][0] + 5.0 < p[0] < on[-1][0] - 1.0]
    r = [math.hypot(p[1] - north, p[2] - east) for p in settled]
    assert max(abs(x - 10.0) for x in r) < 0.05, (min(r), max(r))
    assert max(abs(-p[3] - REST - 10.0) for p in settled) < 0.05
    assert max(abs(math.hypot(p[4], p[5]) - 2.0) for p in settled) < 0.05
    t0, t1 = settled[0][0], settled[-1][0]
    for t, _, _, yaw in (a for a in att if t0 < a[0] < t1):
        p = min(settled, key=lambda q: abs(q[0] - t))
        face = math.atan2(east - p[2], north - p[1])
        assert abs(math.degrees(math.remainder(yaw - face, math.tau))) < 2.0, (t, yaw, face)


def test_mavsdk_mission_import_uploads_the_plans_mission_and_rally_points(binary):
    """mission_import.py: imports example-mission.plan (5 mission items, 2
    rally points) and uploads both lists; the vehicle gives both back."""
    seen = run_example(binary, "mission_import.py", timeout=30, mode="POSCTL", lists=True)
    assert "5 mission items and2 rally items imported." in seen["output"], seen["output"]
    assert "Mission uploaded" in seen["output"], seen["output"]
    assert seen["lists"] == {"mission": [22, 16, 16, 16, 20], "fence": [], "rally": [5100, 5100]}, seen["lists"]


def test_mavsdk_ftp_list_dir_lists_the_root(binary):
    """ftp_list_dir.py talks to a mavsdk_server already running (started
    here on its port 50051, on PX4's API link): the root's two entries."""
    seen = run_example(binary, "ftp_list_dir.py", timeout=30, mode="POSCTL", server=True)
    assert "directory list ListDirectoryData: [entries: [" in seen["output"]
    assert seen["output"].count("FilesystemEntry object") == 2, seen["output"]


def test_mavsdk_logfile_download_lists_and_downloads_every_log_and_pyulog_reads_them(binary, tmp_path):
    """logfile_download.py: lists the logs (an earlier run's ULog, and this
    run's, growing as it flies) and downloads each into its folder; pyulog
    reads both, and each download is its file's bytes (this run's: the
    part written when it was listed)."""
    from pyulog import ULog

    logs, downloads = tmp_path / "logs", tmp_path / "downloads"
    logs.mkdir()
    downloads.mkdir()
    earlier = logs / "earlier.ulg"
    proc = subprocess.run([str(binary), "sim", str(HERE.parent / "scenarios" / "takeoff-land.toml"),
                           "--out", str(tmp_path / "earlier.csv"), "--ulog", str(earlier)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    current = logs / "current.ulg"
    seen = run_example(binary, "logfile_download.py", timeout=60, mode="POSCTL",
                       extra=["--ulog", current, "--cwd", downloads])
    got = sorted(downloads.glob("log-*.ulog"), key=lambda p: p.stat().st_size, reverse=True)
    assert len(got) == 2, (list(downloads.iterdir()), seen["output"])
    # (MAVSDK-Python ends the progress stream at success without its last
    # figure, so "100 %" is printed only when the one before rounds to it.)
    assert got[0].read_bytes() == earlier.read_bytes(), "the earlier run's whole file"
    part = got[1].read_bytes()
    assert len(part) > 10_000 and current.read_bytes()[:len(part)] == part, len(part)
    for path, topics in ((got[0], 16), (got[1], 16)):
        log = ULog(str(path))
        assert len({d.name for d in log.data_list}) == topics, path
        assert log.initial_parameters["OFF_F_MAX"] == 50.0
    landed = ULog(str(got[0]))
    status = next(d for d in landed.data_list if d.name == "vehicle_status").data
    assert 18 in status["nav_state"], "the earlier run's landing (AUTO.LAND)"


def test_mavsdk_manual_control_moves_it_in_posctl_and_keeps_it(binary):
    """manual_control.py: takeoff, POSCTL (start_position_control), then
    random full sticks every 0.1 s for ever (ended after 40 s). The sticks
    move and turn it; whatever the draws, it stays under control: never
    faster than REF_VEL_MAX and a margin, never near the ground (the same
    sticks over 200 draws in simulation time: firmware-sim's
    tests/sticks.rs)."""
    seen = run_example(binary, "manual_control.py", timeout=40, runs_for_ever=True, mode="POSCTL")
    track, att = seen["track"], seen["attitude"]
    t0 = next(t for t, *_ in track if t > 10.0)  # the sticks' part, after the takeoff
    part = [p for p in track if p[0] >= t0]
    # Moved: over 200 draws of these sticks in simulation time the slowest
    # top speed was 0.86 m/s (sticks.rs; a fresh-clone run here reached
    # 0.96 m/s, so 1.0 was too tight for random sticks).
    assert max(math.hypot(p[4], p[5]) for p in part) > 0.5, "the sticks moved it"
    turned = sum(abs(math.remainder(b[3] - a[3], math.tau)) for a, b in zip(att, att[1:]) if a[0] >= t0)
    assert turned > 1.0, turned
    fastest = max(part, key=lambda p: math.sqrt(p[4] ** 2 + p[5] ** 2 + p[6] ** 2))
    assert math.sqrt(fastest[4] ** 2 + fastest[5] ** 2 + fastest[6] ** 2) < 4.5, (fastest, seen["texts"])
    # The throttle's floor is 0.5 m above where it rests (FLOOR_CLEARANCE).
    assert max(p[3] for p in part) < -REST - 0.3, "never near the ground"
    # The sticks were never lost while it ran; once it is ended, they are:
    # PX4's RC-loss failsafe (NAV_RCL_ACT 2) returns, and that comes last.
    texts = seen["texts"]
    assert texts[-4:-1] == ["failsafe: manual control lost", "failsafe (manual control loss): Rtl", "mode Rtl"], texts
    assert texts[-1].startswith("RTL: to home"), texts
    assert sum("failsafe" in t for t in texts) == 2, texts


def test_mavsdk_failure_injection_gps_off_descends(binary):
    """failure_injection.py: takeoff, goto 20 m up, GPS off (the position
    fix), wait 20 s. As PX4 it fails safe: descends (AUTO.LAND) level at
    MPC_LAND_SPEED from where it was; the example runs to its end."""
    seen = run_example(binary, "failure_injection.py", timeout=90, mode="LAND")
    assert "failsafe: position fix lost, descending" in seen["texts"], seen["texts"]
    track = seen["track"]
    top = min(p[3] for p in track)
    assert top < -12.0, top  # it flew up before the failure
    # After the top: descending at 0.5 m/s, and not drifting sideways.
    i = min(range(len(track)), key=lambda k: track[k][3])
    late = [p for p in track[i:] if p[0] > track[i][0] + 8.0]
    assert late and all(abs(p[6] - 0.5) < 0.05 for p in late), [p[6] for p in late[:5]]
    assert max(math.hypot(p[1] - late[0][1], p[2] - late[0][2]) for p in late) < 0.1
