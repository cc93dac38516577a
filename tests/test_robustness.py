"""System tests of the robustness issue: input a client may send by
mistake (or on purpose) gets a clear answer and never flies the vehicle
somewhere it was not asked to go. Each case failed on the binary before
its fix (the closing note names the commit)."""

import math
import random
import signal
import socket
import subprocess
import time

import pytest

import omnigcs
from omnigcs import MAV, units
from omnigcs import mission as ms

REL = MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


def settle_at(link, z, what, timeout=30):
    """Waits until the vehicle holds NED z (m) within 5 cm, slowly."""
    return link.wait_until(lambda m: m.get_type() == "LOCAL_POSITION_NED" and abs(m.z - z) < 0.05
                           and abs(m.vz) < 0.05, what, timeout)


def test_reposition_honours_its_frame_and_refuses_what_it_cannot_fly(hover):
    """DO_REPOSITION as COMMAND_INT in GLOBAL_RELATIVE_ALT_INT: z is above
    home, not above sea level (which flew the vehicle into the ground);
    NaN latitude and longitude keep the horizontal position (as PX4);
    terrain and local frames, off-globe coordinates and targets under
    0.5 m above the ground are refused with a text."""
    sitl, home = hover
    h = sitl.state("HOME_POSITION")
    here = sitl.position()
    lat, lon = (v * 1e-7 for v in units.ned_to_latlon(here.x, here.y, h.latitude, h.longitude))
    result, texts = sitl.command_int(MAV.MAV_CMD_DO_REPOSITION, REL, (-1, 0, 0, math.nan), round(lat * 1e7),
                                     round(lon * 1e7), 3.0)
    assert result == MAV.MAV_RESULT_ACCEPTED, texts
    pos = settle_at(sitl, home[2] - 3.0, "3 m above home")
    assert math.dist((pos.x, pos.y), (here.x, here.y)) < 0.05
    # NaN lat/lon: only the altitude changes (x, y = INT32_MAX in COMMAND_INT).
    big = 2**31 - 1
    result, texts = sitl.command_int(MAV.MAV_CMD_DO_REPOSITION, REL, (-1, 0, 0, math.nan), big, big, 4.0)
    assert result == MAV.MAV_RESULT_ACCEPTED, texts
    pos = settle_at(sitl, home[2] - 4.0, "4 m above home")
    assert math.dist((pos.x, pos.y), (here.x, here.y)) < 0.05
    refused = [
        (MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT, lat, lon, 3.0, "frame"),
        (MAV.MAV_FRAME_LOCAL_NED, 0, 0, -3.0, "frame"),
        (REL, 100.0, lon, 3.0, "latitude"),
        (REL, -200.0, lon, 3.0, "latitude"),
        (REL, lat, 200.0, 3.0, "longitude"),
        (REL, lat, lon, 0.2, "above ground"),
        (MAV.MAV_FRAME_GLOBAL_INT, lat, lon, 3.0, "above ground"),  # 3 m AMSL: underground
    ]
    for frame, la, lo, alt, why in refused:
        x, y = (int(la * 1e7), int(lo * 1e7)) if frame != MAV.MAV_FRAME_LOCAL_NED else (0, 0)
        result, texts = sitl.command_int(MAV.MAV_CMD_DO_REPOSITION, frame, (-1, 0, 0, math.nan), x, y, alt)
        assert result == MAV.MAV_RESULT_DENIED, (frame, la, lo, alt)
        assert any(why in t for t in texts), (why, texts)
    pos = sitl.position()
    assert abs(pos.z - (home[2] - 4.0)) < 0.05, "a refused reposition moved it"


def upload_refused(link, items):
    """Uploads items that must be refused: (MISSION_ACK type, texts)."""
    start = len(link.texts)
    result = ms.upload(link, items)
    link.pump(sim=0.1)
    return result, link.texts[start:]


def test_missions_with_impossible_coordinates_or_endless_jumps_are_refused(sitl):
    """Latitude 100 or -200 and longitude 200 were ACCEPTED (and flown north
    until the fence); a DO_JUMP to itself with 4e9 repeats was accepted and
    spun every tick. Each is refused with the MAV_MISSION_RESULT that names
    the field, and a text naming the item."""
    wp = lambda seq, lat, lon: ms.item(seq, MAV.MAV_CMD_NAV_WAYPOINT, x=lat, y=lon, z=3.0)
    lat, lon = units.HOME_LAT * 1e-7, units.HOME_LON * 1e-7
    cases = [
        ([wp(0, lat, lon), wp(1, 100.0, lon)], MAV.MAV_MISSION_INVALID_PARAM5_X, "item 1"),
        ([wp(0, -200.0, lon)], MAV.MAV_MISSION_INVALID_PARAM5_X, "item 0"),
        ([wp(0, lat, 200.0)], MAV.MAV_MISSION_INVALID_PARAM6_Y, "item 0"),
        ([wp(0, lat, lon), ms.item(1, MAV.MAV_CMD_DO_JUMP, params=(1, 4, 0, 0))], MAV.MAV_MISSION_INVALID,
         "item 1: jump loop"),
        ([wp(0, lat, lon), ms.item(1, MAV.MAV_CMD_DO_JUMP, params=(0, 4e9, 0, 0))], MAV.MAV_MISSION_INVALID,
         "item 1: jump repeat"),
    ]
    for items, expected, text in cases:
        result, texts = upload_refused(sitl, items)
        assert result == expected, (text, result, texts)
        assert any(text in t for t in texts), (text, texts)
    # A loop that flies something is fine.
    ok = [wp(0, lat, lon), ms.item(1, MAV.MAV_CMD_DO_JUMP, params=(0, 3, 0, 0))]
    assert ms.upload(sitl, ok) == MAV.MAV_MISSION_ACCEPTED


def test_message_interval_refuses_ids_that_are_not_messages(sitl):
    """SET_MESSAGE_INTERVAL with an id of NaN or -5 was ACCEPTED and applied
    to HEARTBEAT (id 0): heartbeats stopped and clients dropped the link.
    REQUEST_MESSAGE likewise sent a HEARTBEAT for NaN."""
    for bad in (math.nan, -5.0, 1.5, 1e9):
        result, texts = sitl.command_long(MAV.MAV_CMD_SET_MESSAGE_INTERVAL, bad, -1)
        assert result == MAV.MAV_RESULT_DENIED, (bad, result)
        assert any("whole number" in t for t in texts), texts
        result, _ = sitl.command_long(MAV.MAV_CMD_REQUEST_MESSAGE, bad)
        assert result == MAV.MAV_RESULT_DENIED, (bad, result)
    t0 = sitl.sim_time()
    sitl.pump(sim=2.0, timeout=10)
    beats = sitl.heartbeats(t0)
    assert len(beats) >= 1, "heartbeats stopped"


def test_a_parameter_index_out_of_range_gets_a_text(sitl):
    """PARAM_REQUEST_READ past the table got no reply at all (as PX4; the
    PARAM_ERROR of the newer protocol is not in the dialect): a STATUSTEXT
    names the range."""
    start = len(sitl.texts)
    sitl.mav.param_request_read_send(1, 1, b"", 999)
    sitl.wait_text("no parameter 999", after=start, timeout=5)


def test_every_command_gets_exactly_one_ack(sitl):
    """COMMAND_LONG with an id the SITL does not handle got no COMMAND_ACK
    for 65,371 of the 65,536 ids (35, 36, 43000-43002 among them), though
    the README promises UNSUPPORTED. Over the socket: those ids, the ends of
    the range and random draws each get exactly one ack, UNSUPPORTED for
    the ids not handled (every id is swept without sockets in
    crates/omni-link/tests/every_command.rs)."""
    rng = random.Random(15)
    ids = [35, 36, 43000, 43001, 43002, 0, 1, 65535, 31000] + [rng.randrange(65536) for _ in range(40)]
    handled = {MAV.MAV_CMD_COMPONENT_ARM_DISARM, MAV.MAV_CMD_NAV_TAKEOFF, MAV.MAV_CMD_NAV_LAND,
               MAV.MAV_CMD_REQUEST_MESSAGE, MAV.MAV_CMD_SET_MESSAGE_INTERVAL}
    ids = [i for i in ids if i not in handled]
    start = len(sitl.log)
    for cmd in ids:
        result, _ = sitl.command_long(cmd, 0)
        assert result == MAV.MAV_RESULT_UNSUPPORTED, (cmd, result)
    sitl.pump(sim=0.5)
    acks = [m.command for _, m in sitl.logged("COMMAND_ACK", after=start)]
    for cmd in set(ids):
        assert acks.count(cmd) == ids.count(cmd), (cmd, acks.count(cmd))


def test_position_targets_the_sitl_cannot_read_are_refused_once_a_second(hover):
    """SET_POSITION_TARGET_LOCAL_NED with type_mask bits 12-15, or a frame
    the dialect has no name for, was dropped silently: offboard timed out
    and landed with no reason. Streamed at 20 Hz for 3 s, each is refused
    with a text naming the field, at most once a second; a global target
    in a local frame, or off the globe, likewise."""
    sitl, home = hover
    pos_only = 0b110111111000
    cases = [
        (lambda _t: sitl.mav.set_position_target_local_ned_send(0, 1, 1, MAV.MAV_FRAME_LOCAL_NED, pos_only | 1 << 12,
                                                             0, 0, -3, 0, 0, 0, 0, 0, 0, 0, 0), "type_mask 0x1000"),
        (lambda _t: sitl.mav.set_position_target_local_ned_send(0, 1, 1, 99, pos_only, 0, 0, -3, 0, 0, 0, 0, 0, 0, 0, 0),
         "frame 99"),
        (lambda _t: sitl.mav.set_position_target_global_int_send(0, 1, 1, MAV.MAV_FRAME_LOCAL_NED, pos_only,
                                                              units.HOME_LAT, units.HOME_LON, 3.0,
                                                              0, 0, 0, 0, 0, 0, 0, 0), "frame 1"),
        (lambda _t: sitl.mav.set_position_target_global_int_send(0, 1, 1, REL, pos_only, 1_000_000_000, units.HOME_LON,
                                                              3.0, 0, 0, 0, 0, 0, 0, 0, 0), "latitude 100"),
    ]
    for send, why in cases:
        start = len(sitl.texts)
        t0 = sitl.sim_time()
        sitl.pump(sim=3.0, send=send, rate=20.0, timeout=20)
        # What the last targets of this case were answered with is still
        # on its way: let it arrive before the next case counts its own
        # (0.5 s was not always enough on a loaded host: a 'frame 1'
        # refusal was counted with the next case).
        sitl.pump(sim=1.5, timeout=10)
        told = [t for t in sitl.texts[start:] if "target refused" in t]
        assert told and all(why in t for t in told), (why, told)
        assert 2 <= len(told) <= 4, (why, told, sitl.sim_time() - t0)
    pos = sitl.position()
    assert abs(pos.z - home[2] + 2.0) < 0.05, "a refused target moved it"


def test_legacy_set_mode_with_px4_custom_modes(hover):
    """SET_MODE with base_mode CUSTOM_MODE_ENABLED and a PX4 custom_mode (as
    pymavlink's older helpers send) changed nothing and said nothing: the
    dialect's MavMode has no value 1. It switches the mode, and a refusal
    (manual modes, no CUSTOM_MODE_ENABLED) comes as a text."""
    sitl, _ = hover
    rtl = (4 << 16) | (5 << 24)
    sitl.mav.set_mode_send(1, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, rtl)
    sitl.wait_until(lambda m: m.get_type() == "HEARTBEAT" and omnigcs.mode_of(m) == "RTL", "AUTO.RTL", 10)
    start = len(sitl.texts)
    sitl.mav.set_mode_send(1, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 2 << 16)  # ALTCTL
    sitl.wait_text("mode refused: manual modes", after=start, timeout=5)
    sitl.mav.set_mode_send(1, MAV.MAV_MODE_FLAG_SAFETY_ARMED, (4 << 16) | (3 << 24))
    sitl.wait_text("lacks CUSTOM_MODE_ENABLED", after=start, timeout=5)
    assert sitl.mode() == "RTL"


@pytest.mark.serial
def test_a_host_stall_is_not_a_failsafe(start_sitl, take_off):
    """The SITL stopped for 3 s (SIGSTOP: any host stall) then caught up
    the 3 s of simulation in 40 ms, so a client that kept streaming was 3 s
    stale at once: the vehicle failed safe to LOITER and landed. Past 0.1 s
    behind, the pacing re-anchors: the offboard hold goes on, the stall is
    counted in SYS_STATUS (errors_count4) and told once."""
    sitl = start_sitl(speed=1)
    link = sitl.connect(timeout=5.0, verbose=False, log=True)
    take_off(link)
    here = link.position()
    target = (here.x, here.y, here.z)
    send = lambda _t: link.mav.set_position_target_local_ned_send(  # noqa: E731
        0, 1, 1, MAV.MAV_FRAME_LOCAL_NED, 0b110111111000, *target, 0, 0, 0, 0, 0, 0, 0, 0)
    link.pump(sim=0.3, send=send, timeout=10)
    assert link.set_mode("OFFBOARD", send=send) == MAV.MAV_RESULT_ACCEPTED
    link.pump(sim=1.0, send=send, timeout=10)
    before = link.sim_time()
    sitl.proc.send_signal(signal.SIGSTOP)
    try:
        end = time.time() + 3.0
        while time.time() < end:
            send(0)  # the client goes on streaming
            time.sleep(0.02)
    finally:
        sitl.proc.send_signal(signal.SIGCONT)
    start = len(link.texts)
    link.pump(sim=3.0, send=send, timeout=15)
    # This VM also stalls by itself now and then (a few 0.1 s): the 3 s
    # stall is told exactly once, and every stall told is counted.
    told = [float(t.split()[2]) for t in link.texts[start:] if "host stalled" in t]
    assert len([s for s in told if 2.5 < s < 4.0]) == 1, link.texts[start:]
    modes = {m for t, m, _ in link.heartbeats(before)}
    assert modes == {"OFFBOARD"}, modes
    status = link.state("SYS_STATUS")
    assert status.errors_count4 >= len(told) >= 1, (status, told)
    pos = link.position()
    assert math.dist((pos.x, pos.y, pos.z), target) < 0.05


LONG = '[[stages]]\nduration = 100000.0\ncommand = "wait"\n'


def csv_complete(path):
    """Rows of a CSV that ends with a whole line; the last row's t."""
    text = path.read_text()
    assert text.endswith("\n"), text[-200:]
    rows = text.splitlines()
    assert rows[0].startswith("t,") and len(rows) > 2
    return len(rows) - 1, float(rows[-1].split(",")[0])


def test_sigint_and_sigterm_end_runs_cleanly(binary, tmp_path):
    """`run --out` lost the unflushed tail of its CSV on SIGTERM (it ended at
    2.43 s of 3.0 s): Ctrl-C and SIGTERM now end `sim` and `run` as their
    end would, files flushed and closed, the summary printed, exit 0."""
    scenario = tmp_path / "long.toml"
    scenario.write_text(LONG)
    for sig in (signal.SIGINT, signal.SIGTERM):
        runs = {
            "sim": [binary, "sim", "--out", tmp_path / "sim.csv", scenario],
            "run": [binary, "run", "--no-default-links", "--link", f"udp://127.0.0.1:{omnigcs.sitl.free_port()}",
                    "--speed", "5", "--out", tmp_path / "run.csv", "--tlog", tmp_path / "run.tlog"],
        }
        for name, argv in runs.items():
            p = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            time.sleep(1.5)
            p.send_signal(sig)
            out, err = p.communicate(timeout=20)
            assert p.returncode == 0, (name, sig, err)
            assert "stopped by a signal" in out + err, (name, out, err)
            rows, last_t = csv_complete(tmp_path / f"{name}.csv")
            assert last_t > 1.0, (name, last_t)
            if name == "run":
                assert "ticks;" in err, err
                assert (tmp_path / "run.tlog").stat().st_size > 1000


def test_a_write_error_stops_the_run_at_once_naming_the_file(binary, tmp_path):
    """`--record /dev/full` (or any output) ran to the end and reported only
    at exit, without the file's name: a write error stops `sim` and `run` at
    once, exit 1, naming the file."""
    scenario = tmp_path / "long.toml"
    scenario.write_text(LONG)
    cases = [
        [binary, "sim", "--out", "/dev/full", scenario],
        [binary, "run", "--no-default-links", "--speed", "inf", "--duration", "100000", "--out", "/dev/full"],
        [binary, "run", "--no-default-links", "--link", f"udp://127.0.0.1:{omnigcs.sitl.free_port()}", "--speed",
         "inf", "--duration", "100000", "--tlog", "/dev/full"],
    ]
    for argv in cases:
        p = subprocess.run(argv, capture_output=True, text=True, timeout=60)
        assert p.returncode == 1, (argv, p.stderr)
        assert "cannot write /dev/full" in p.stderr, (argv, p.stderr)
    # --record writes what arrives: a client's datagrams fill it.
    port = omnigcs.sitl.free_port()
    p = subprocess.Popen([binary, "run", "--no-default-links", "--link", f"udp://127.0.0.1:{port}", "--speed", "1",
                          "--duration", "600", "--record", "/dev/full"], stderr=subprocess.PIPE, text=True)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        # The link sends to this port; its own address is where to send.
        sock.bind(("127.0.0.1", port))
        sock.settimeout(10)
        _, sitl_addr = sock.recvfrom(4096)
        end = time.time() + 30
        while p.poll() is None and time.time() < end:
            sock.sendto(b"\xfe" * 200, sitl_addr)
            time.sleep(0.002)
        _, err = p.communicate(timeout=10)
    finally:
        sock.close()
        if p.poll() is None:
            p.kill()
    assert p.returncode == 1 and "cannot write /dev/full" in err, (p.returncode, err)


def test_bad_numbers_on_the_command_line_are_refused(binary):
    """`alloc --weights 1e308,...` printed NaN thrusts; `run --duration nan`
    and `--duration=-1` were accepted and exited 0 at once."""
    cases = [
        (["alloc", "--wrench", "0,0,-29.43,0,0,0", "--weights", "1e308,1,1,1,1,1"], "weights must be in"),
        (["alloc", "--wrench", "1e308,0,-29.43,0,0,0"], "not within 1e6"),
        (["run", "--no-default-links", "--duration", "nan"], "--duration must be"),
        (["run", "--no-default-links", "--duration=-1"], "--duration must be"),
    ]
    for args, why in cases:
        p = subprocess.run([binary, *args], capture_output=True, text=True, timeout=30)
        assert p.returncode != 0 and why in p.stderr, (args, p.returncode, p.stderr, p.stdout)
        assert "nan" not in p.stdout.lower(), p.stdout


def test_long_texts_arrive_whole_in_chunks_and_acks_name_their_sender(sitl):
    """STATUSTEXT was cut at 50 characters; MAVLink 2 chunks longer texts
    with `id` and `chunk_seq`. A refusal of 70-odd characters arrives
    whole (omnigcs joins the chunks, as QGroundControl does), its chunks
    numbered 0, 1 under one nonzero id. COMMAND_ACK names its sender in
    target_system/target_component, as PX4's do."""
    lat, lon = units.HOME_LAT * 1e-7, units.HOME_LON * 1e-7
    start = len(sitl.log)
    bad = [ms.item(0, MAV.MAV_CMD_NAV_WAYPOINT, x=lat, y=200.0, z=3.0)]
    assert ms.upload(sitl, bad) == MAV.MAV_MISSION_INVALID_PARAM6_Y
    text = sitl.wait_text("mission refused", timeout=5)
    assert text == "mission refused: item 0: bad longitude or y (MAV_MISSION_INVALID_PARAM6_Y)", text
    chunks = [m for _, m in sitl.logged("STATUSTEXT", after=start) if m.id != 0]
    assert [c.chunk_seq for c in chunks] == [0, 1] and len({c.id for c in chunks}) == 1, chunks
    ack_start = len(sitl.log)
    sitl.command_long(MAV.MAV_CMD_REQUEST_MESSAGE, 242)  # HOME_POSITION
    sitl.command_long(43001, 0)  # a command id the dialect does not know
    acks = [m for _, m in sitl.logged("COMMAND_ACK", after=ack_start)]
    assert len(acks) == 2 and all((a.target_system, a.target_component) == (255, 190) for a in acks), acks


def test_geofence_and_rally_lists_do_not_touch_the_mission(sitl):
    """The mission protocol's other lists (mission_type FENCE, RALLY) were
    taken for the mission: QGroundControl's empty fence upload cleared it.
    Each is answered as a list of its own type (tests/test_geofence.py
    keeps them), and the mission stays."""
    points = ms.waypoint_mission([(0.0, 0.0, 3.0), (2.0, 0.0, 3.0)])
    assert ms.upload(sitl, points) == MAV.MAV_MISSION_ACCEPTED
    fence, rally = MAV.MAV_MISSION_TYPE_FENCE, MAV.MAV_MISSION_TYPE_RALLY
    sitl.mav.mission_count_send(1, 1, 0, fence)
    ack = sitl.recv("MISSION_ACK", 5)
    assert (ack.type, ack.mission_type) == (MAV.MAV_MISSION_ACCEPTED, fence)
    sitl.mav.mission_request_list_send(1, 1, rally)
    count = sitl.recv("MISSION_COUNT", 5)
    assert (count.count, count.mission_type) == (0, rally)
    sitl.mav.mission_count_send(1, 1, 3, fence)
    asked = sitl.recv("MISSION_REQUEST_INT", 5)
    assert (asked.seq, asked.mission_type) == (0, fence)
    sitl.mav.mission_clear_all_send(1, 1, rally)
    assert sitl.recv("MISSION_ACK", 5).mission_type == rally
    assert len(ms.download(sitl)) == len(points), "the mission stays"
