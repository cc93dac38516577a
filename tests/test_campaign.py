"""Campaigns on Ray: gcs-scripts/campaign.py on a local Ray gives the same
summary and runs, byte for byte, as `omni-sitl campaign` on this machine;
its plots are written; bad input is refused with a clear message."""

import json
import subprocess

import pytest

CAMPAIGN = """name = "ray-check"
scenario = "{scenario}"
runs = 9
seed = 3
sensors = "noisy"

[vary]
mass_scale = {{ uniform = [0.8, 1.2] }}
failed_rotor = {{ choice = [0, 2, 7] }}
failure_time = {{ uniform = [3.0, 8.0] }}

[criteria]
max_position_error = 0.05
land_within = 0.5
"""


@pytest.fixture
def campaign_file(tmp_path, repo):
    path = tmp_path / "c.toml"
    path.write_text(CAMPAIGN.format(scenario=repo / "scenarios" / "takeoff-land.toml"))
    return path


# Ray's own processes take both cores while it starts: not beside the
# timing-sensitive tests.
@pytest.mark.serial
def test_ray_gives_the_local_summary_byte_for_byte(tmp_path, campaign_file, binary, run_script):
    local = tmp_path / "local"
    done = subprocess.run([binary, "campaign", campaign_file, "--out", local, "--workers", "1"],
                          capture_output=True, text=True, timeout=120)
    # The failures make some runs miss their criteria: a failed run is a
    # result, and without min_pass_rate the campaign still exits 0.
    assert done.returncode == 0, done.stderr
    on_ray = tmp_path / "ray"
    res = run_script("campaign.py", campaign_file, "--out", on_ray, "--binary", binary, "--workers", "2",
                     "--chunks", "4", "--timeout", "120", timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "ray: 4 chunks on 2 CPUs" in res.stdout, res.stdout
    for name in ("summary.json", "runs.jsonl", "runs.csv"):
        assert (on_ray / name).read_bytes() == (local / name).read_bytes(), name
    summary = json.loads((on_ray / "summary.json").read_text())
    assert summary["finished"] == 9 and summary["campaign_passed"] is True
    assert summary["failed"] >= 1, "a criterion that can fail did: the test sees both kinds"
    for png in ("figures.png", "drawn.png", "worst.png"):
        assert (on_ray / png).stat().st_size > 10_000, png


def test_campaign_script_refuses_bad_input(tmp_path, campaign_file, binary, run_script):
    res = run_script("campaign.py", "--help")
    assert res.returncode == 0 and "--ray ADDRESS" in res.stdout
    res = run_script("campaign.py", campaign_file, "--binary", tmp_path / "nothing", "--no-plot")
    assert res.returncode == 1 and "no binary at" in res.stderr, res.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text("runs = 3\n")
    res = run_script("campaign.py", bad, "--binary", binary, "--no-plot")
    assert res.returncode == 1 and "no `scenario`" in res.stderr, res.stderr
    res = run_script("plot_campaign.py", tmp_path)
    assert res.returncode == 1 and "not a campaign's output" in res.stderr, res.stderr


def test_staged_campaign_flies_with_its_originals_gone(tmp_path, repo, binary):
    """What Ray uploads to a worker is self-contained: the campaign, its
    scenario and the scenario's plan staged flat with their paths
    rewritten, flown by the staged binary after the originals are moved
    away (a worker on another machine has none of them)."""
    import campaign as runner  # gcs-scripts/campaign.py

    src = tmp_path / "src"
    (src / "campaigns").mkdir(parents=True)
    (src / "scenarios").mkdir()
    (src / "plans").mkdir()
    scenario = (repo / "scenarios" / "demo-mission.toml").read_text()
    assert '"../gcs-scripts/plans/demo.plan"' in scenario
    (src / "scenarios" / "demo-mission.toml").write_text(
        scenario.replace('"../gcs-scripts/plans/demo.plan"', '"../plans/demo.plan"'))
    (src / "plans" / "demo.plan").write_text((repo / "gcs-scripts" / "plans" / "demo.plan").read_text())
    c = src / "campaigns" / "c.toml"
    c.write_text('name = "staged"\nscenario = "../scenarios/demo-mission.toml"\nruns = 3\n'
                 '[vary]\nmass_scale = { uniform = [0.9, 1.1] }\n')
    staged = tmp_path / "staged"
    staged.mkdir()
    _, _, name = runner.stage(binary, c, staged)
    src.rename(tmp_path / "gone")
    done = subprocess.run(["./omni-sitl", "campaign", name, "--runs", "0..3", "--rows", "r.jsonl"],
                          cwd=staged, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    rows = [json.loads(line) for line in (staged / "r.jsonl").read_text().splitlines()]
    assert [r["run"] for r in rows] == [0, 1, 2]
    assert all(r["figures"]["landed"] for r in rows), rows
