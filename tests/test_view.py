"""System tests: gcs-scripts/view.py draws a run in Rerun and saves it
(--save FILE.rrd), from a CSV, a ULog, a tlog and a live `omni-sitl run`;
each recording is read back with Rerun's own reader (rerun.chunk.RrdReader)
and holds the body, the thrust arrows, the path, the ghost, the plots, one
pose per sample, the CSV's positions, arrows along each rotor's axis with
the thrust's sign."""

import math

import numpy as np
import pytest
from rerun.chunk import RrdReader

import omnigcs
from conftest import fly_to_hover
from test_sim_plot import read_csv

SCENARIO = """
name = "view"
frame = "ned"
log_interval = 0.01

[[stages]]
name = "takeoff"
duration = 3.0
setpoint = { position = [0.0, 0.0, -2.25], attitude = [0.0, 0.0, 0.0] }

[[stages]]
name = "roll 120"
duration = 3.0
setpoint = { position = [0.5, 0.0, -2.25], attitude = [2.0943951, 0.0, 0.0] }
"""
BODY = {"/world/vehicle", "/world/vehicle/body", "/world/vehicle/body/rotors", "/world/vehicle/thrust",
        "/world/path"}
PLOTS = ({f"/plots/position/{a}" for a in "xyz"} | {f"/plots/attitude/{a}" for a in ("roll", "pitch", "yaw")}
         | {f"/plots/thrust/{i}" for i in range(1, 9)} | {f"/plots/rpm/{i}" for i in range(1, 9)})
# The paper octorotor's rotor axes, body FRD (its file gives them in FLU).
AXES_FLU = [(-0.788675, 0.211325, 0.57735), (0.211325, 0.788675, -0.57735), (-0.211325, -0.788675, -0.57735),
            (0.788675, -0.211325, 0.57735), (0.788675, -0.211325, 0.57735), (-0.211325, -0.788675, -0.57735),
            (0.211325, 0.788675, -0.57735), (-0.788675, 0.211325, 0.57735)]


def read_rrd(path):
    """{entity path: [record batches]} of a recording, by Rerun's reader."""
    out = {}
    for chunk in RrdReader(str(path)).stream():
        out.setdefault(chunk.entity_path, []).append(chunk.to_record_batch())
    return out


def column(batches, name):
    """A component's values over all of an entity's chunks, in time order."""
    rows = []
    for b in batches:
        times = b.column("sim_time").to_pylist() if "sim_time" in b.schema.names else [None] * b.num_rows
        rows += zip(times, b.column(name).to_pylist())
    return [v for _, v in sorted(rows, key=lambda r: (r[0] is not None, r[0]))]


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    d = tmp_path_factory.mktemp("view")
    (d / "s.toml").write_text(SCENARIO)
    proc = omnigcs.sitl.run("sim", d / "s.toml", "--out", d / "s.csv", "--ulog", d / "s.ulg")
    assert proc.returncode == 0, proc.stderr
    return d


def view(run_script, *args):
    out = run_script("view.py", *args, timeout=120)
    assert out.returncode == 0, out.stderr
    return out


def test_a_csv_is_drawn_pose_by_pose_with_thrust_arrows_along_the_axes(flown, run_script):
    view(run_script, flown / "s.csv", "--save", flown / "csv.rrd")
    rec = read_rrd(flown / "csv.rrd")
    assert BODY | PLOTS <= set(rec), sorted(BODY | PLOTS - set(rec))
    assert "/world/setpoint" not in rec, "a CSV has no setpoint: no ghost"
    _, rows = read_csv(flown / "s.csv")
    poses = [p[0] for p in column(rec["/world/vehicle"], "Transform3D:translation")]
    assert len(poses) == len(rows)
    np.testing.assert_allclose(poses[-1], rows[-1][1:4], atol=1e-5)
    rotors = column(rec["/world/vehicle/body/rotors"], "Points3D:positions")[0]
    assert len(rotors) == 8 and all(abs(np.linalg.norm(p) - 0.323316) < 1e-4 for p in rotors)
    arrows = column(rec["/world/vehicle/thrust"], "Arrows3D:vectors")
    assert len(arrows) == len(rows)
    for k in (len(rows) // 2, len(rows) - 1):
        for i, vec in enumerate(arrows[k]):
            axis = np.array(AXES_FLU[i]) * (1, -1, -1)
            f = rows[k][13 + i]
            assert np.linalg.norm(np.cross(vec, axis)) < 1e-4, (k, i)  # along the axis
            assert np.dot(vec, axis) * f >= 0, (k, i, f)  # with the thrust's sign
            assert abs(np.linalg.norm(vec) - 0.03 * abs(f)) < 1e-4
    roll = column(rec["/plots/attitude/roll"], "Scalars:scalars")
    assert abs(roll[-1][0] - 120.0) < 1.0, roll[-1]
    path = column(rec["/world/path"], "LineStrips3D:strips")[0][0]
    assert len(path) == len(rows)


def test_a_ulog_is_drawn_with_the_setpoint_ghost_and_a_window(flown, run_script):
    view(run_script, flown / "s.ulg", "--save", flown / "ulog.rrd")
    rec = read_rrd(flown / "ulog.rrd")
    assert BODY | PLOTS | {"/world/setpoint", "/world/setpoint/body"} <= set(rec)
    ghost = [q[0] for q in column(rec["/world/setpoint"], "Transform3D:quaternion")]
    w = math.cos(math.radians(60))  # the roll of 120 degrees, xyzw
    assert np.allclose(ghost[-1], [math.sin(math.radians(60)), 0, 0, w], atol=1e-3), ghost[-1]
    view(run_script, flown / "s.ulg", "--save", flown / "win.rrd", "--from", "4", "--to", "5")
    poses = [p[0] for p in column(read_rrd(flown / "win.rrd")["/world/vehicle"], "Transform3D:translation")]
    assert len(poses) == 101, len(poses)  # 4.00 .. 5.00 s at 100 Hz


def test_a_tlog_is_drawn_with_the_setpoint_ghost(start_sitl, run_script, tmp_path):
    sitl = start_sitl("--tlog", tmp_path / "f.tlog")
    v = sitl.connect(timeout=5.0, verbose=False)
    fly_to_hover(v)
    sitl.stop()
    view(run_script, tmp_path / "f.tlog", "--save", tmp_path / "tlog.rrd")
    rec = read_rrd(tmp_path / "tlog.rrd")
    assert BODY | {"/world/setpoint", "/plots/rpm/8"} <= set(rec), sorted(rec)
    poses = [p[0] for p in column(rec["/world/vehicle"], "Transform3D:translation")]
    assert len(poses) > 50 and poses[-1][2] < -2.0, poses[-1]


def test_view_of_a_live_sitl(start_sitl, run_script, tmp_path):
    sitl = start_sitl()
    out = run_script("view.py", "--live", sitl.url(), "--duration", "2", "--save", tmp_path / "live.rrd",
                     timeout=60)
    assert out.returncode == 0, out.stderr
    rec = read_rrd(tmp_path / "live.rrd")
    poses = [p[0] for p in column(rec["/world/vehicle"], "Transform3D:translation")]
    assert len(poses) >= 30, len(poses)  # ATTITUDE_QUATERNION at 20 Hz for 2 vehicle seconds
    assert abs(poses[-1][2] - omnigcs.units.REST_Z) < 0.01


def test_bad_input_is_named(run_script, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    out = run_script("view.py", bad, "--save", tmp_path / "x.rrd")
    assert out.returncode == 1 and "line 1: not a trajectory CSV" in out.stderr, out.stderr
    bad.write_text("t,px,py,pz,roll,pitch,yaw\n0,0,0,x,0,0,0\n")
    out = run_script("view.py", bad, "--save", tmp_path / "x.rrd")
    assert out.returncode == 1 and "line 2" in out.stderr, out.stderr
    out = run_script("view.py", tmp_path / "none.ulg", "--save", tmp_path / "x.rrd")
    assert out.returncode == 1 and "cannot read" in out.stderr, out.stderr
    out = run_script("view.py", "--help")
    assert out.returncode == 0 and "--live" in out.stdout
