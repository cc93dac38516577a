"""System tests of the ground-station scripts in gcs-scripts/: each runs as
a subprocess against a real `omni-sitl run` (`--speed 5`, its own link on a
free port), and the test checks what a user would: the exit status and
what the script printed (and wrote)."""

import json
import re
import subprocess
import sys

import pytest

from test_mavlink import free_port
from test_sim_plot import REPO, sitl_binary

SPEED = 5
SCRIPTS = REPO / "gcs-scripts"
NAMES = ["takeoff_land.py", "mission.py", "offboard.py", "wrench_replay.py", "params.py", "plot_tlog.py",
         "mavsdk_offboard.py"]
PNG = b"\x89PNG\r\n\x1a\n"


class Sitl:
    def __init__(self, *extra):
        self.port = free_port()
        self.proc = subprocess.Popen(
            [str(sitl_binary()), "run", "--no-default-links", "--link", f"udp://127.0.0.1:{self.port}",
             "--speed", str(SPEED), "--duration", "300", *map(str, extra)],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=REPO)

    def close(self):
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)

    def run(self, script, *args, timeout=60, mavsdk=False):
        url = f"udpin://127.0.0.1:{self.port}" if mavsdk else f"udpin:127.0.0.1:{self.port}"
        # Options first: params.py's subcommands follow them.
        return script_run(script, "--connect", url, "--speed", str(SPEED), "--timeout", "15", *args,
                          timeout=timeout)


def script_run(script, *args, timeout=60):
    return subprocess.run([sys.executable, str(SCRIPTS / script), *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, cwd=REPO)


@pytest.fixture
def sitl():
    s = Sitl()
    yield s
    s.close()


def ok(proc):
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc.stdout


@pytest.mark.parametrize("name", NAMES)
def test_help_exits_zero(name):
    proc = script_run(name, "--help", timeout=30)
    assert proc.returncode == 0, proc.stderr
    assert "usage:" in proc.stdout and "--help" in proc.stdout


def test_no_vehicle_fails_with_a_one_line_error():
    proc = script_run("takeoff_land.py", "--connect", f"udpin:127.0.0.1:{free_port()}", "--timeout", "1",
                      timeout=30)
    assert proc.returncode != 0
    assert re.fullmatch(r"takeoff_land: error: no heartbeat .*\n", proc.stderr), proc.stderr


def test_takeoff_land(sitl):
    out = ok(sitl.run("takeoff_land.py", "--altitude", "2", "--hold", "1"))
    at = re.search(r"at ([\d.]+) m above the ground", out)
    assert at and abs(float(at.group(1)) - 2.0) < 0.06, out
    assert "landed and disarmed" in out and "MAV_LANDED_STATE_ON_GROUND" in out, out


def test_mission_waypoint_list_reached_in_order(sitl):
    out = ok(sitl.run("mission.py", "2,0,2;2,2,2"))
    reached = [int(s) for s in re.findall(r"^reached item (\d+)", out, re.M)]
    assert reached == [0, 1, 2, 3], out
    assert "NAV_TAKEOFF" in out.split("reached item 0")[1].splitlines()[0]
    assert "landed and disarmed" in out


def test_mission_plan_with_an_unsupported_item_is_refused(sitl, tmp_path):
    def simple(cmd, frame, params):
        return {"type": "SimpleItem", "autoContinue": True, "command": cmd, "frame": frame, "params": params}
    plan = {"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
            "mission": {"version": 2, "firmwareType": 12, "plannedHomePosition": [47.397742, 8.545594, 488],
                        "items": [simple(22, 3, [0, 0, 0, None, 47.397742, 8.545594, 2]),
                                  simple(183, 2, [1, 1500, 0, 0, 0, 0, 0]),
                                  simple(21, 3, [0, 0, 0, None, 47.397742, 8.545594, 0])]}}
    path = tmp_path / "servo.plan"
    path.write_text(json.dumps(plan))
    proc = sitl.run("mission.py", path)
    assert proc.returncode != 0
    assert "mission: error: mission refused: MAV_MISSION_UNSUPPORTED" in proc.stderr, proc.stderr
    assert "arming" not in proc.stdout
    # A ComplexItem is refused before anything is sent.
    plan["mission"]["items"][1] = {"type": "ComplexItem", "complexItemType": "survey"}
    path.write_text(json.dumps(plan))
    proc = sitl.run("mission.py", path, timeout=30)
    assert proc.returncode != 0 and "ComplexItem" in proc.stderr, proc.stderr


def test_offboard_figure_eight(sitl):
    out = ok(sitl.run("offboard.py", "--size", "1.5", "--period", "8"))
    rolls = [float(r) for r in re.findall(r"roll\s+(-?[\d.]+) deg", out)]
    assert len(rolls) >= 4 and max(abs(r) for r in rolls) > 100, out  # rolled through upside down
    assert "landed and disarmed" in out


def test_wrench_replay_three_stages(sitl):
    out = ok(sitl.run("wrench_replay.py"))
    xs = {int(k): float(x) for k, x in re.findall(r"^stage (\d) .* end: x (-?[\d.]+) m", out, re.M)}
    assert sorted(xs) == [1, 2, 3], out
    assert abs(xs[1]) < 0.05 and 0.5 < xs[2] < 1.2, xs
    assert "landed and disarmed" in out


def test_params_set_get_save_load(sitl, tmp_path):
    assert ok(sitl.run("params.py", "set", "MIS_TAKEOFF_ALT", "3.5")).strip() == "MIS_TAKEOFF_ALT = 3.5"
    assert ok(sitl.run("params.py", "get", "MIS_TAKEOFF_ALT")).strip() == "MIS_TAKEOFF_ALT = 3.5"
    assert ok(sitl.run("params.py", "set", "NAV_DLL_ACT", "2")).strip() == "NAV_DLL_ACT = 2"
    assert ok(sitl.run("params.py", "get", "NAV_DLL_ACT")).strip() == "NAV_DLL_ACT = 2", "int, bytewise"
    refused = sitl.run("params.py", "set", "MIS_TAKEOFF_ALT", "-5")
    assert refused.returncode != 0 and refused.stdout.strip() == "MIS_TAKEOFF_ALT = 3.5"
    assert "refused" in refused.stderr
    saved = tmp_path / "saved.params"
    ok(sitl.run("params.py", "save", saved))
    lines = dict(line.split(" = ") for line in saved.read_text().splitlines() if not line.startswith("#"))
    assert len(lines) > 30 and lines["MIS_TAKEOFF_ALT"] == "3.5" and lines["NAV_DLL_ACT"] == "2"
    ok(sitl.run("params.py", "set", "MIS_TAKEOFF_ALT", "2"))
    ok(sitl.run("params.py", "load", saved))
    assert ok(sitl.run("params.py", "get", "MIS_TAKEOFF_ALT")).strip() == "MIS_TAKEOFF_ALT = 3.5"
    bad = tmp_path / "bad.params"
    bad.write_text("MIS_TAKEOFF_ALT = 4  # fine\nOFF_F_MAX = -1\n")
    proc = sitl.run("params.py", "load", bad)
    assert proc.returncode != 0 and "1 of 2" in proc.stderr, proc.stdout + proc.stderr
    assert "OFF_F_MAX = 50" in proc.stdout and "refused" in proc.stdout
    assert ok(sitl.run("params.py", "get", "MIS_TAKEOFF_ALT")).strip() == "MIS_TAKEOFF_ALT = 4"


def test_plot_tlog_writes_three_pngs(tmp_path):
    tlog = tmp_path / "flight.tlog"
    s = Sitl("--tlog", tlog)
    try:
        ok(s.run("takeoff_land.py", "--hold", "0.5"))
    finally:
        s.close()
    out = tmp_path / "plots"
    ok(script_run("plot_tlog.py", tlog, "--out", out))
    for name in ("trajectory3d.png", "attitude.png", "rotor_speeds.png"):
        data = (out / name).read_bytes()
        assert data.startswith(PNG) and len(data) > 10_000, name
    # A log without the messages fails clearly.
    empty = tmp_path / "empty.tlog"
    empty.write_bytes(b"")
    proc = script_run("plot_tlog.py", empty, "--out", out)
    assert proc.returncode != 0 and "plot_tlog: error:" in proc.stderr and "no LOCAL_POSITION_NED" in proc.stderr


def test_mavsdk_offboard(sitl):
    out = ok(sitl.run("mavsdk_offboard.py", "--size", "1.5", "--period", "6", mavsdk=True, timeout=90))
    assert "OFFBOARD" in out and "landed and disarmed (ON_GROUND)" in out, out
