"""The SITL's parameter file (`--params FILE`): read at start, read again
and written by MAV_CMD_PREFLIGHT_STORAGE (param1 0 read, 1 write, 2 reset
to defaults), as PX4 does with its parameter storage: on the ground only,
and at most one request a second (of simulation time).

A corrupt or partial file is reported with its line (on stderr and, to the
first ground station that talks, in a STATUSTEXT), the defaults fly, and
the file is never overwritten silently: a write first keeps it aside as
FILE.corrupt and says so.
"""

import pytest

from omnigcs import MAV


def storage(s, action):
    """MAV_CMD_PREFLIGHT_STORAGE, a second of simulation time after the last
    (read meanwhile: a client asleep for it overflowed its socket with
    telemetry under load, and lost a chunk of the answer's STATUSTEXT)."""
    s.pump(sim=1.1)
    return s.command_long(MAV.MAV_CMD_PREFLIGHT_STORAGE, action)


@pytest.fixture
def params_file(tmp_path):
    return tmp_path / "omni.params"


def test_a_good_file_is_loaded_and_written_back(connect_sitl, params_file):
    params_file.write_text("# tuned\nMIS_TAKEOFF_ALT = 3.5\nPOS_KP = 1.5\n")
    s = connect_sitl("--params", params_file)
    assert s.param_get("MIS_TAKEOFF_ALT") == 3.5 and s.param_get("POS_KP") == 1.5
    assert s.param_set("MIS_TAKEOFF_ALT", 4.0) == (4.0, None)
    assert "4" not in params_file.read_text().split("MIS_TAKEOFF_ALT")[1].splitlines()[0], \
        "a set alone does not write the file"
    result, texts = storage(s, 1)
    assert result == MAV.MAV_RESULT_ACCEPTED and any("written" in t for t in texts), texts
    assert "MIS_TAKEOFF_ALT = 4" in params_file.read_text()
    # Reset to defaults, then read the file back.
    result, _ = storage(s, 2)
    assert result == MAV.MAV_RESULT_ACCEPTED
    assert s.param_get("MIS_TAKEOFF_ALT") == 2.0
    result, texts = storage(s, 0)
    assert result == MAV.MAV_RESULT_ACCEPTED and any("read" in t for t in texts), texts
    assert s.param_get("MIS_TAKEOFF_ALT") == 4.0 and s.param_get("POS_KP") == 1.5
    result, _ = storage(s, 7)
    assert result == MAV.MAV_RESULT_DENIED
    # Back to back: the second waits its turn; in the air: refused.
    assert storage(s, 1)[0] == MAV.MAV_RESULT_ACCEPTED
    result, texts = s.command_long(MAV.MAV_CMD_PREFLIGHT_STORAGE, 1)
    assert result == MAV.MAV_RESULT_TEMPORARILY_REJECTED and any("a second" in t for t in texts), texts
    assert s.command_long(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)[0] == MAV.MAV_RESULT_ACCEPTED
    result, texts = storage(s, 2)
    assert result == MAV.MAV_RESULT_DENIED and any("armed" in t for t in texts), texts


@pytest.mark.parametrize("text, line, why", [
    ("MIS_TAKEOFF_ALT = 3.5\nPOS_KP = fast\n", 2, "not a number"),
    ("MIS_TAKEOFF_ALT = 3.5\nPOS_K", 2, "expected `NAME = value`"),  # cut short
    ("MIS_TAKEOFF_ALT = 3.5\n\nNO_SUCH_PARAM = 1\n", 3, "no parameter named"),
    ("MIS_TAKEOFF_ALT = -1\n", 1, "outside"),
])
def test_a_corrupt_file_is_reported_defaults_fly_and_it_is_kept(start_sitl, params_file, text, line, why):
    params_file.write_text(text)
    sitl = start_sitl("--params", params_file)
    s = sitl.connect(timeout=5.0, verbose=False)
    # The first ground station to talk hears about it.
    s.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    st = s.recv("STATUSTEXT", cond=lambda m: "param file" in m.text)
    assert f"line {line}" in st.text, st.text
    # All or nothing: the good first line did not apply either.
    assert s.param_get("MIS_TAKEOFF_ALT") == 2.0
    # A failing read changes nothing and says why.
    result, texts = storage(s, 0)
    assert result == MAV.MAV_RESULT_FAILED and any(f"line {line}" in t for t in texts), texts
    assert params_file.read_text() == text, "nothing written"
    # A write keeps the corrupt file aside first, and says so.
    result, texts = storage(s, 1)
    assert result == MAV.MAV_RESULT_ACCEPTED and any("corrupt" in t for t in texts), texts
    aside = params_file.with_name(params_file.name + ".corrupt")
    assert aside.read_text() == text
    assert "MIS_TAKEOFF_ALT = 2" in params_file.read_text()
    err = sitl.stop()
    assert f"line {line}" in err and why in err and "defaults in force" in err, err
