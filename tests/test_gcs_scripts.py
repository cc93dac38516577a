"""System tests of the ground-station scripts in gcs-scripts/: each runs as
a subprocess against a real `omni-sitl run` (`--speed 5`, its own link on a
free port), and the test checks what a user would: the exit status and
what the script printed (and wrote)."""

import json
import math
import re

import pytest

import omnigcs
from omnigcs import MAV

NAMES = ["takeoff_land.py", "mission.py", "offboard.py", "wrench_replay.py", "params.py", "plot_tlog.py",
         "mavsdk_offboard.py"]
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def vehicle(start_sitl):
    """A SITL of this test's own, for 300 s at most."""
    return start_sitl("--duration", 300)


@pytest.fixture
def script_at(run_script):
    """script_at(sitl, name, *args, timeout=60, mavsdk=False): a script run
    at a started SITL (--connect, --speed, --timeout 15 first: params.py's
    subcommands follow them)."""
    def run(sitl, name, *args, timeout=60, mavsdk=False):
        url = f"udpin://127.0.0.1:{sitl.ports[0]}" if mavsdk else sitl.url()
        return run_script(name, "--connect", url, "--speed", sitl.speed, "--timeout", 15, *args, timeout=timeout)
    return run


def ok(proc):
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc.stdout


@pytest.mark.parametrize("name", NAMES)
def test_help_exits_zero(run_script, name):
    proc = run_script(name, "--help", timeout=30)
    assert proc.returncode == 0, proc.stderr
    assert "usage:" in proc.stdout and "--help" in proc.stdout


def test_no_vehicle_fails_with_a_one_line_error(run_script):
    proc = run_script("takeoff_land.py", "--connect", f"udpin:127.0.0.1:{omnigcs.sitl.free_port()}", "--timeout", 1,
                      timeout=30)
    assert proc.returncode != 0
    assert re.fullmatch(r"takeoff_land: error: no heartbeat .*\n", proc.stderr), proc.stderr


def test_takeoff_land(vehicle, script_at):
    out = ok(script_at(vehicle, "takeoff_land.py", "--altitude", "2", "--hold", "1"))
    at = re.search(r"at ([\d.]+) m above the ground", out)
    assert at and abs(float(at.group(1)) - 2.0) < 0.06, out
    assert "landed and disarmed" in out and "MAV_LANDED_STATE_ON_GROUND" in out, out


def test_mission_waypoint_list_reached_in_order(vehicle, script_at):
    out = ok(script_at(vehicle, "mission.py", "2,0,2;2,2,2"))
    reached = [int(s) for s in re.findall(r"^reached item (\d+)", out, re.M)]
    assert reached == [0, 1, 2, 3], out
    assert "NAV_TAKEOFF" in out.split("reached item 0")[1].splitlines()[0]
    assert "landed and disarmed" in out


def test_mission_plan_uploads_its_geofence_and_rally_points_and_returns_to_the_rally_point(vehicle, script_at,
                                                                                             tmp_path):
    """A QGroundControl plan with a fence (an inclusion polygon, an
    exclusion circle) and a rally point: mission.py uploads the three lists;
    the mission's RTL lands at the rally point (nearer than home), and the
    vehicle gives the fence and the rally point back."""
    def at(n, e):
        lat, lon = omnigcs.units.ned_to_latlon(n, e)
        return [lat * 1e-7, lon * 1e-7]

    def simple(cmd, frame, params):
        return {"type": "SimpleItem", "autoContinue": True, "command": cmd, "frame": frame, "params": params}
    plan = {"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
            "geoFence": {"version": 2, "polygons": [{"inclusion": True, "version": 1,
                                                     "polygon": [at(-20, -20), at(20, -20), at(20, 20), at(-20, 20)]}],
                         "circles": [{"inclusion": False, "version": 1, "circle": {"center": at(-8, 0), "radius": 3}}]},
            "rallyPoints": {"version": 2, "points": [at(12, 4) + [0]]},
            "mission": {"version": 2, "firmwareType": 12, "plannedHomePosition": [47.397742, 8.545594, 488],
                        "items": [simple(22, 3, [0, 0, 0, None] + at(0, 0) + [2]),
                                  simple(16, 3, [0, 0, 0, None] + at(10, 0) + [2]),
                                  simple(20, 2, [0, 0, 0, 0, 0, 0, 0])]}}
    path = tmp_path / "fenced.plan"
    path.write_text(json.dumps(plan))
    out = ok(script_at(vehicle, "mission.py", path, timeout=90))
    assert "uploading 5 geofence items" in out and "uploading 1 rally point items" in out, out
    assert "landed and disarmed" in out, out
    link = vehicle.connect(timeout=5.0, verbose=False)
    fence = omnigcs.mission.download(link, mission_type=omnigcs.mission.FENCE)
    assert [f.command for f in fence] == [MAV.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION] * 4 + [
        MAV.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION]
    assert len(omnigcs.mission.download(link, mission_type=omnigcs.mission.RALLY)) == 1
    pos = link.position()
    assert math.hypot(pos.x - 12.0, pos.y - 4.0) < 0.15, (pos.x, pos.y)


def test_mission_plan_with_an_unsupported_item_is_refused(vehicle, script_at, tmp_path):
    def simple(cmd, frame, params):
        return {"type": "SimpleItem", "autoContinue": True, "command": cmd, "frame": frame, "params": params}
    plan = {"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
            "mission": {"version": 2, "firmwareType": 12, "plannedHomePosition": [47.397742, 8.545594, 488],
                        "items": [simple(22, 3, [0, 0, 0, None, 47.397742, 8.545594, 2]),
                                  simple(183, 2, [1, 1500, 0, 0, 0, 0, 0]),
                                  simple(21, 3, [0, 0, 0, None, 47.397742, 8.545594, 0])]}}
    path = tmp_path / "servo.plan"
    path.write_text(json.dumps(plan))
    proc = script_at(vehicle, "mission.py", path)
    assert proc.returncode != 0
    assert "mission: error: mission refused: MAV_MISSION_UNSUPPORTED" in proc.stderr, proc.stderr
    assert "arming" not in proc.stdout
    # A ComplexItem is refused before anything is sent.
    plan["mission"]["items"][1] = {"type": "ComplexItem", "complexItemType": "survey"}
    path.write_text(json.dumps(plan))
    proc = script_at(vehicle, "mission.py", path, timeout=30)
    assert proc.returncode != 0 and "ComplexItem" in proc.stderr, proc.stderr


def test_offboard_figure_eight(vehicle, script_at):
    out = ok(script_at(vehicle, "offboard.py", "--size", "1.5", "--period", "8"))
    rolls = [float(r) for r in re.findall(r"roll\s+(-?[\d.]+) deg", out)]
    assert len(rolls) >= 4 and max(abs(r) for r in rolls) > 100, out  # rolled through upside down
    assert "landed and disarmed" in out


def test_wrench_replay_three_stages(vehicle, script_at):
    out = ok(script_at(vehicle, "wrench_replay.py"))
    xs = {int(k): float(x) for k, x in re.findall(r"^stage (\d) .* end: x (-?[\d.]+) m", out, re.M)}
    assert sorted(xs) == [1, 2, 3], out
    assert abs(xs[1]) < 0.05 and 0.5 < xs[2] < 1.2, xs
    assert "landed and disarmed" in out


def test_params_set_get_save_load(vehicle, script_at, tmp_path):
    assert ok(script_at(vehicle, "params.py", "set", "MIS_TAKEOFF_ALT", "3.5")).strip() == "MIS_TAKEOFF_ALT = 3.5"
    assert ok(script_at(vehicle, "params.py", "get", "MIS_TAKEOFF_ALT")).strip() == "MIS_TAKEOFF_ALT = 3.5"
    assert ok(script_at(vehicle, "params.py", "set", "NAV_DLL_ACT", "2")).strip() == "NAV_DLL_ACT = 2"
    assert ok(script_at(vehicle, "params.py", "get", "NAV_DLL_ACT")).strip() == "NAV_DLL_ACT = 2", "int, bytewise"
    refused = script_at(vehicle, "params.py", "set", "MIS_TAKEOFF_ALT", "-5")
    assert refused.returncode != 0 and refused.stdout.strip() == "MIS_TAKEOFF_ALT = 3.5"
    assert "refused" in refused.stderr
    saved = tmp_path / "saved.params"
    ok(script_at(vehicle, "params.py", "save", saved))
    lines = dict(line.split(" = ") for line in saved.read_text().splitlines() if not line.startswith("#"))
    assert len(lines) > 30 and lines["MIS_TAKEOFF_ALT"] == "3.5" and lines["NAV_DLL_ACT"] == "2"
    ok(script_at(vehicle, "params.py", "set", "MIS_TAKEOFF_ALT", "2"))
    ok(script_at(vehicle, "params.py", "load", saved))
    assert ok(script_at(vehicle, "params.py", "get", "MIS_TAKEOFF_ALT")).strip() == "MIS_TAKEOFF_ALT = 3.5"
    bad = tmp_path / "bad.params"
    bad.write_text("MIS_TAKEOFF_ALT = 4  # fine\nOFF_F_MAX = -1\n")
    proc = script_at(vehicle, "params.py", "load", bad)
    assert proc.returncode != 0 and "1 of 2" in proc.stderr, proc.stdout + proc.stderr
    assert "OFF_F_MAX = 50" in proc.stdout and "refused" in proc.stdout
    assert ok(script_at(vehicle, "params.py", "get", "MIS_TAKEOFF_ALT")).strip() == "MIS_TAKEOFF_ALT = 4"


def test_plot_tlog_writes_three_pngs(start_sitl, script_at, run_script, tmp_path):
    tlog = tmp_path / "flight.tlog"
    s = start_sitl("--duration", 300, "--tlog", tlog)
    ok(script_at(s, "takeoff_land.py", "--hold", "0.5"))
    s.stop()
    out = tmp_path / "plots"
    ok(run_script("plot_tlog.py", tlog, "--out", out))
    for name in ("trajectory3d.png", "attitude.png", "rotor_speeds.png"):
        data = (out / name).read_bytes()
        assert data.startswith(PNG) and len(data) > 10_000, name
    # A log without the messages fails clearly.
    empty = tmp_path / "empty.tlog"
    empty.write_bytes(b"")
    proc = run_script("plot_tlog.py", empty, "--out", out)
    assert proc.returncode != 0 and "plot_tlog: error:" in proc.stderr and "no LOCAL_POSITION_NED" in proc.stderr


def test_mavsdk_offboard(vehicle, script_at):
    out = ok(script_at(vehicle, "mavsdk_offboard.py", "--size", "1.5", "--period", "6", mavsdk=True, timeout=90))
    assert "OFFBOARD" in out and "landed and disarmed (ON_GROUND)" in out, out
