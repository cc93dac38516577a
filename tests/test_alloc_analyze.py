"""System tests: `omni-sitl alloc` and `omni-sitl analyze` as a user calls them.

Checks the JSON contract of design.md (keys and shapes), the physics a user
would check by hand (hover thrust per rotor, the APC model 1 refusal), and
bad input (a clear error, a non-zero exit, nothing printed as a result).
"""

import json
import math

import numpy as np

from omnigcs.sitl import run as omni_sitl

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
WEIGHT = 3.0 * 9.80665


def alloc_json(*args):
    proc = omni_sitl("alloc", *args, "--json")
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_alloc_hover_json_contract_and_values():
    out = alloc_json("--wrench", f"0,0,{-WEIGHT},0,0,0")
    assert set(out) == {"method", "thrust_n", "rpm", "achieved", "saturated"}
    assert out["method"] == "qp"
    assert len(out["thrust_n"]) == 8 and len(out["rpm"]) == 8 and len(out["achieved"]) == 6
    assert out["saturated"] is False
    # The digest: 6.37 N per rotor, rotors 1, 4, 5, 8 along their axes, the rest reversed.
    signs = [1, -1, -1, 1, 1, -1, -1, 1]
    for f, n, s in zip(out["thrust_n"], out["rpm"], signs):
        assert abs(abs(f) - 6.37) < 0.01 and math.copysign(1, f) == s
        assert math.copysign(1, n) == s and 22_000 < abs(n) < 23_500
    for got, want in zip(out["achieved"], [0, 0, -WEIGHT, 0, 0, 0]):
        assert abs(got - want) < 1e-9


def test_alloc_saturating_demand_qp_beats_clipping():
    wrench = f"0,0,{-WEIGHT},12,0,0"
    qp = alloc_json("--wrench", wrench)
    pinv = alloc_json("--wrench", wrench, "--method", "pinv")
    assert qp["saturated"] and pinv["saturated"] and pinv["method"] == "pinv"
    want = [0, 0, -WEIGHT, 12, 0, 0]
    err = lambda a: math.dist(a["achieved"], want)
    assert err(qp) < 1e-6 < err(pinv), (err(qp), err(pinv))
    assert max(abs(f) for f in qp["thrust_n"]) <= 15.41


def test_alloc_refuses_bad_input():
    for bad in ["nan,0,0,0,0,0", "0,0,inf,0,0,0"]:
        proc = omni_sitl("alloc", "--wrench", bad, "--json")
        assert proc.returncode != 0 and proc.stdout == ""
        assert "not finite" in proc.stderr
    proc = omni_sitl("alloc", "--wrench", "1,2,3", "--json")
    assert proc.returncode != 0 and "6 comma-separated" in proc.stderr
    proc = omni_sitl("alloc", "--wrench", "0,0,-29,0,0,0", "--weights", "1,1,1,1,1,0", "--json")
    assert proc.returncode != 0 and "weights" in proc.stderr


def test_analyze_json_contract_and_paper_vehicle(tmp_path):
    png = tmp_path / "force.png"
    proc = omni_sitl("analyze", "--json", "--plot", png, timeout=120)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    # design.md's keys, and `attitude` beside them (ARCHITECTURE.md).
    assert set(out) == {"max_force_n", "max_torque_nm", "hover", "hover_any_attitude", "failures", "attitude"}
    assert set(out["max_force_n"]) == {"+x", "-x", "+y", "-y", "+z", "-z", "min_any", "max_any"}
    assert set(out["max_torque_nm"]) == {"x", "y", "z"}
    assert set(out["hover"]) == {"rpm", "margin", "feasible"}
    f = out["max_force_n"]
    assert f["min_any"] <= min(f[k] for k in ("+x", "-x", "+y", "-y", "+z", "-z")) <= f["max_any"]
    assert f["min_any"] > WEIGHT and out["hover_any_attitude"] is True
    assert out["hover"]["feasible"] is True and 0.3 < out["hover"]["margin"] < 0.4
    assert len(out["failures"]) == 8 + 28
    for case in out["failures"]:
        assert set(case) == {"failed", "hover_feasible", "rank", "hover_share", "best_attitude"}
        assert 0.0 <= case["hover_share"] <= 1.0
        if len(case["failed"]) == 1:
            assert case["rank"] == 6 and case["hover_feasible"] is True
            # The failure issue's figure: hover at 53-60 % of attitudes with
            # one rotor out (an LP over 400 body directions); the best
            # attitude keeps a ball margin of about a quarter of the weight.
            assert 0.53 <= case["hover_share"] <= 0.63, case
            best = case["best_attitude"]
            assert set(best) == {"roll_deg", "pitch_deg", "margin"} and 0.2 < best["margin"] < 0.3, best
    # Rotor 1 and 8 are opposite corners: the same share, by symmetry.
    share = {tuple(c["failed"]): c["hover_share"] for c in out["failures"]}
    assert share[(1,)] == share[(8,)] and share[(2,)] == share[(7,)], share
    # The attitude map: the cube's 6 faces and 8 corners, each a set of rotor
    # sides that holds a hover clear of the drives' band; level is rotors
    # 1, 4, 5, 8 forward, upside down the opposite.
    att = out["attitude"]
    assert abs(att["hover_share"] - 1.0) < 1e-9 and abs(att["clear_share"] - 1.0) < 1e-9
    assert abs(att["in_band_share"]) < 1e-9
    sides = {r["sides"]: r for r in att["regions"]}
    assert len(sides) == 14 and abs(sum(r["share"] for r in att["regions"]) - 1.0) < 1e-9
    for pattern, up in (("+--++--+", -1.0), ("-++--++-", 1.0)):
        assert math.dist(sides[pattern]["centre_up"], (0.0, 0.0, up)) < 1e-6, sides[pattern]
    assert 0.0 < att["crossing_share"] < 0.5
    data = png.read_bytes()
    assert data.startswith(PNG_SIGNATURE) and len(data) > 10_000
    # Three panels: the force map, the attitude map, each failure's set.
    assert (int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")) == (900, 1410)
    # Rotor 1's small map (the third panel's first): its black cells, the
    # attitudes without hover, weighted by cos(elevation) (an equal-angle
    # grid), are the JSON's share without hover (the LP along up), and a
    # band along the edge: the margin is negative within the candidates'
    # spacing (8 degrees) of it, on the safe side. Measured 0.46 vs 0.39.
    import matplotlib.image
    img = matplotlib.image.imread(str(png))
    top, left, w = 940 + 70, 20, 200
    h = w // 2
    cells = img[top:top + h, left:left + w, :3]
    black = np.all(cells < 0.02, axis=2)
    weight = np.cos(np.radians(90.0 - 180.0 * (np.arange(h) + 0.5) / h))[:, None]
    no_hover = float((black * weight).sum() / (weight.sum() * w))
    assert 0.0 <= no_hover - (1.0 - share[(1,)]) < 0.1, (no_hover, share[(1,)])


def test_analyze_says_plainly_that_apc1_cannot_hover(apc1_vehicle):
    out = json.loads(omni_sitl("analyze", "--vehicle", apc1_vehicle, "--json").stdout)
    assert out["hover"]["feasible"] is False and out["hover"]["margin"] < 0
    assert 27_500 < max(abs(r) for r in out["hover"]["rpm"]) < 28_500
    proc = omni_sitl("analyze", "--vehicle", apc1_vehicle)
    assert proc.returncode == 0
    assert "NOT FEASIBLE" in proc.stdout and "23000 rpm" in proc.stdout, proc.stdout


def test_bad_vehicle_file_names_field_and_line(repo, tmp_path):
    text = (repo / "crates/omni-model/vehicles/paper-octorotor.toml").read_text()
    lines = text.splitlines()
    at = next(i for i, l in enumerate(lines) if l.startswith("mass ="))
    lines[at] = "mass = -3.0"
    vehicle = tmp_path / "bad.toml"
    vehicle.write_text("\n".join(lines))
    proc = omni_sitl("analyze", "--vehicle", vehicle)
    assert proc.returncode != 0
    assert f"line {at + 1}" in proc.stderr and "`mass`" in proc.stderr, proc.stderr
