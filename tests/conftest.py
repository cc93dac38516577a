"""Fixtures of the system tests: the repository, the omni-sitl binary,
started `omni-sitl run`s with omnigcs Links to them, a vehicle flown to a
hover, and the ground-station scripts run as a user runs them.

Every SITL and every client go through gcs-scripts/omnigcs, as the scripts
do: `omnigcs.sitl` starts the binary ($OMNI_SITL, else
target/release/omni-sitl; a test fails, not skips, when it is missing),
`omnigcs.Link` talks to it. SITLs run at --speed 5 on links of their own;
waits have timeouts; times that matter are the vehicle's (time_boot_ms).
"""

import math
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "gcs-scripts"))
import omnigcs  # noqa: E402
from omnigcs import MAV  # noqa: E402

SPEED = 5.0  # the fixtures' SITL speed factor
ALT = 2.0  # takeoff altitude above home (MIS_TAKEOFF_ALT default), m


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "serial: measures the host's timing (tick overruns, a stall); test.sh runs these "
        "alone, after the others, which it runs on parallel workers")


@pytest.fixture(scope="session")
def repo():
    """The repository root."""
    return REPO


@pytest.fixture(scope="session")
def binary():
    """Path of the omni-sitl binary; fails the test when it does not exist."""
    try:
        return omnigcs.sitl.binary()
    except omnigcs.GcsError as e:
        pytest.fail(str(e))


@pytest.fixture
def start_sitl(binary):
    """start_sitl(*extra, speed=5, links=1, tcp=False, count=1): a running
    `omni-sitl run` (omnigcs.sitl.Sitl) with `extra` arguments, stopped
    after the test."""
    started = []

    def start(*extra, speed=SPEED, links=1, tcp=False, count=1):
        started.append(omnigcs.sitl.Sitl(*extra, speed=speed, links=links, tcp=tcp, count=count))
        return started[-1]

    yield start
    for s in started:
        s.stop()


@pytest.fixture
def connect_sitl(start_sitl):
    """connect_sitl(*extra): a Link (5 s timeout, quiet, every message
    logged) to a SITL of its own started with `extra` arguments."""
    return lambda *extra: start_sitl(*extra).connect(timeout=5.0, verbose=False, log=True)


@pytest.fixture
def sitl(connect_sitl):
    """A Link to a SITL of this test's own, its heartbeat seen."""
    return connect_sitl()


def fly_to_hover(link):
    """Arms, takes off in AUTO.TAKEOFF to MIS_TAKEOFF_ALT (ALT), waits for
    AUTO.LOITER in the air; returns home (x, y, z), NED, where it armed."""
    link.pump(lambda m: m.get_type() == "LOCAL_POSITION_NED", timeout=20, what="a position")
    result, texts = link.command_long(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert result == MAV.MAV_RESULT_ACCEPTED, texts
    home = link.track[-1][1:]
    assert abs(home[2] - omnigcs.units.REST_Z) < 0.01, home
    result, texts = link.command_long(MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, math.nan)
    assert result == MAV.MAV_RESULT_ACCEPTED, texts
    link.pump(lambda m: m.get_type() == "HEARTBEAT" and omnigcs.mode_of(m) == "LOITER", timeout=15,
              what="AUTO.LOITER after takeoff")
    link.pump(lambda m: m.get_type() == "EXTENDED_SYS_STATE" and m.landed_state == MAV.MAV_LANDED_STATE_IN_AIR,
              timeout=5, what="in the air")
    p = link.track[-1]
    assert abs(p[3] - (home[2] - ALT)) < 0.1, p
    return home


@pytest.fixture
def take_off():
    """take_off(link) -> home: flies a Link's vehicle to a hover (fly_to_hover)."""
    return fly_to_hover


@pytest.fixture
def hover(sitl):
    """(link, home): the `sitl` Link's vehicle hovering ALT m above home."""
    return sitl, fly_to_hover(sitl)


@pytest.fixture
def apc1_vehicle(tmp_path):
    """The default vehicle with APC model 1 propellers (it cannot hover)."""
    text = (REPO / "crates/omni-model/vehicles/paper-octorotor.toml").read_text()
    path = tmp_path / "apc1.toml"
    path.write_text(text.replace('propeller = "apc2"', 'propeller = "apc1"'))
    return path


@pytest.fixture(scope="session")
def run_script():
    """run_script(name, *args, timeout=60): gcs-scripts/NAME run with this
    interpreter in the repository, output captured as text."""
    def run(name, *args, timeout=60):
        return subprocess.run([sys.executable, str(REPO / "gcs-scripts" / name), *map(str, args)],
                              capture_output=True, text=True, timeout=timeout, cwd=REPO)
    return run
