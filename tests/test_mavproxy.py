"""MAVProxy (the real one, from PyPI) against omni-sitl run, driven through
its command line as a user types: `wp load` of a waypoint file (home-relative
and absolute altitudes), `arm throttle`, then the mission started with
MAV_CMD_DO_SET_MODE (`long DO_SET_MODE 1 4 4`, AUTO.MISSION: MAVProxy's own
`mode MISSION` fails inside pymavlink for PX4 vehicles, as against PX4 SITL).
A second link watches with omnigcs: the mission is flown to its return and
landing. Before replies were addressed to their sender, MAVProxy ignored the
mission requests (sent to 255/0, not to its component 230) and the upload
ended in OPERATION_CANCELLED."""

import math
import queue
import subprocess
import sys
import threading
import time
from pathlib import Path

import omnigcs
from omnigcs import MAV

# The origin (HOME_LAT, HOME_LON, HOME_ALT) and points 6.4 m north and 4.3 m east.
LAT, LON, ALT_AMSL = 47.397742, 8.545594, 488.0
PLAN = (
    "QGC WPL 110\n"
    f"0\t1\t3\t22\t0\t0\t0\t0\t{LAT}\t{LON}\t3.0\t1\n"  # takeoff to 3 m above home
    f"1\t0\t0\t16\t0\t0\t0\t0\t{LAT + 0.0000576}\t{LON}\t{ALT_AMSL + 3.0}\t1\n"  # absolute altitude
    f"2\t0\t3\t16\t0\t0\t0\t0\t{LAT + 0.0000576}\t{LON + 0.0000576}\t3.0\t1\n"
    "3\t0\t3\t20\t0\t0\t0\t0\t0\t0\t0\t1\n"  # return to launch
)


class MavProxy:
    """A MAVProxy process on a SITL link, its console lines in a queue."""

    def __init__(self, url, state_dir, modules="wp,mode,cmdlong,param,arm,misc,link"):
        """`modules`: MAVProxy's --default-modules (None: its own defaults)."""
        exe = Path(sys.executable).with_name("mavproxy.py")
        chosen = [] if modules is None else [f"--default-modules={modules}"]
        self.proc = subprocess.Popen(
            [str(exe), f"--master={url}", f"--state-basedir={state_dir}", "--nodtr", *chosen],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=state_dir)
        self.lines = queue.Queue()
        self.seen = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.proc.stdout:
            self.lines.put(line.rstrip())

    def type(self, command):
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def expect(self, needle, timeout, refuse=()):
        """The first console line containing `needle` within `timeout` s
        (wall time); fails on a line containing one of `refuse`."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                line = self.lines.get(timeout=0.1)
            except queue.Empty:
                continue
            self.seen.append(line)
            assert not any(r in line for r in refuse), (line, self.seen[-20:])
            if needle in line:
                return line
        raise AssertionError(f"MAVProxy never said {needle!r}: {self.seen[-30:]}")

    def stop(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=5)


def test_mavproxy_loads_a_waypoint_file_and_the_mission_is_flown(start_sitl, tmp_path):
    sitl = start_sitl(links=2)
    (tmp_path / "plan.txt").write_text(PLAN)
    mp = MavProxy(sitl.url(0), tmp_path)
    try:
        watch = sitl.connect(1, timeout=5.0, verbose=False, log=True)
        mp.expect("online system 1", 20)
        mp.type("wp load plan.txt")
        mp.expect("Got MISSION_ACK: TYPE_MISSION: ACCEPTED", 20, refuse=("CANCELLED", "UNSUPPORTED"))
        # What the vehicle keeps is what the file says (MAVProxy reads it back).
        mp.type("wp list")
        mp.expect(f"{ALT_AMSL + 3.0:.6f}", 20)
        mp.type("arm throttle")
        mp.expect("COMPONENT_ARM_DISARM: ACCEPTED", 20)  # not "DISARMED"
        mp.type("long DO_SET_MODE 1 4 4")
        mp.expect("DO_SET_MODE: ACCEPTED", 20)
        reached = set()
        watch.pump(lambda m: m.get_type() == "MISSION_ITEM_REACHED" and (reached.add(m.seq) or m.seq == 2),
                   timeout=60, what="waypoint 2")
        # At the absolute-altitude waypoint it flew 3 m above the ground.
        heights = [-(p[3] - omnigcs.units.REST_Z) for p in watch.track[-50:]]
        assert all(abs(h - 3.0) < 0.3 for h in heights), heights[-5:]
        watch.pump(lambda m: m.get_type() == "HEARTBEAT" and not m.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED,
                   timeout=60, what="the return, landing and disarm")
        home = watch.track[0][1:]
        end = watch.track[-1][1:]
        assert math.hypot(end[0] - home[0], end[1] - home[1]) < 0.5, (home, end)
        assert reached >= {0, 1, 2}, reached
    finally:
        mp.stop()


def test_mavproxy_takeoff_below_the_minimum_uses_the_minimum(start_sitl, tmp_path):
    """`takeoff 3` sends NAV_TAKEOFF with param7 = 3 (m AMSL, far below
    home): as PX4, accepted at home + MIS_TAKEOFF_ALT, and said so."""
    sitl = start_sitl(links=2)
    mp = MavProxy(sitl.url(0), tmp_path)
    try:
        watch = sitl.connect(1, timeout=5.0, verbose=False, log=True)
        mp.expect("online system 1", 20)
        mp.type("arm throttle")
        mp.expect("COMPONENT_ARM_DISARM: ACCEPTED", 20)  # not "DISARMED"
        mp.type("takeoff 3")
        mp.expect("NAV_TAKEOFF: ACCEPTED", 20, refuse=("NAV_TAKEOFF: DENIED",))
        mp.expect("Using minimum takeoff altitude: 2.00 m", 20)
        watch.pump(lambda m: m.get_type() == "HEARTBEAT" and omnigcs.mode_of(m) == "LOITER", timeout=30,
                   what="AUTO.LOITER after the takeoff")
        height = -(watch.position().z - omnigcs.units.REST_Z)
        assert abs(height - 2.0) < 0.1, height
    finally:
        mp.stop()


# A mission whose landing sequence starts at item 2 (DO_LAND_START, 189):
# a waypoint 4.3 m east, then NAV_LAND there.
LANDING_PLAN = (
    "QGC WPL 110\n"
    f"0\t1\t3\t22\t0\t0\t0\t0\t{LAT}\t{LON}\t3.0\t1\n"
    f"1\t0\t3\t16\t0\t0\t0\t0\t{LAT + 0.0000576}\t{LON}\t3.0\t1\n"
    "2\t0\t2\t189\t0\t0\t0\t0\t0\t0\t0\t1\n"
    f"3\t0\t3\t16\t0\t0\t0\t0\t{LAT}\t{LON + 0.0000576}\t3.0\t1\n"
    f"4\t0\t3\t21\t0\t0\t0\t0\t{LAT}\t{LON + 0.0000576}\t0.0\t1\n"
)


def test_mavproxy_land_flies_the_missions_landing_sequence(start_sitl, tmp_path):
    """`land` sends MAV_CMD_DO_LAND_START: as PX4, CANCELLED ("planned
    mission landing not available") without a DO_LAND_START item, else the
    mission flown from that item: here from a hover, past the waypoint
    after the marker (never the one before it), landing 4.3 m east."""
    sitl = start_sitl(links=2)
    (tmp_path / "landing.txt").write_text(LANDING_PLAN)
    mp = MavProxy(sitl.url(0), tmp_path)
    try:
        watch = sitl.connect(1, timeout=5.0, verbose=False, log=True)
        mp.expect("online system 1", 20)
        mp.type("land")
        # MAVProxy prints an ack of MAV_RESULT_CANCELLED (6) as the message.
        mp.expect("command : 189, result : 6", 20)
        mp.expect("planned mission landing not available", 20)
        mp.type("wp load landing.txt")
        mp.expect("Got MISSION_ACK: TYPE_MISSION: ACCEPTED", 20, refuse=("CANCELLED", "UNSUPPORTED"))
        mp.type("arm throttle")
        mp.expect("COMPONENT_ARM_DISARM: ACCEPTED", 20)
        mp.type("takeoff 3")
        mp.expect("NAV_TAKEOFF: ACCEPTED", 20)
        watch.pump(lambda m: m.get_type() == "HEARTBEAT" and omnigcs.mode_of(m) == "LOITER", timeout=30,
                   what="AUTO.LOITER after the takeoff")
        mp.type("land")
        mp.expect("DO_LAND_START: ACCEPTED", 20, refuse=("command : 189",))
        reached = set()
        watch.pump(lambda m: m.get_type() == "MISSION_ITEM_REACHED" and (reached.add(m.seq) or m.seq == 3),
                   timeout=60, what="the waypoint after the marker")
        assert omnigcs.mode_of(watch.state("HEARTBEAT")) == "MISSION"
        watch.pump(lambda m: m.get_type() == "HEARTBEAT" and not m.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED,
                   timeout=60, what="the landing and disarm")
        assert 0 not in reached and 1 not in reached, reached
        home, end = watch.track[0][1:], watch.track[-1][1:]
        assert math.hypot(end[0] - home[0], end[1] - (home[1] + 4.3)) < 0.3, (home, end)
        assert abs(end[2] - omnigcs.units.REST_Z) < 0.05, end
    finally:
        mp.stop()


def test_mavproxy_ftp_lists_and_gets_and_its_param_pck_is_refused(start_sitl, tmp_path):
    """MAVProxy with its default modules (ftp among them) asks for
    ArduPilot's `@PARAM/param.pck` at connect: refused at once
    (FileNotFound), it reads the parameters by the list. Then `ftp list /`
    and `ftp get parameters.params -` (printed to the console)."""
    sitl = start_sitl(links=1)
    mp = MavProxy(sitl.url(0), tmp_path, modules=None)
    try:
        mp.expect("online system 1", 20)
        line = mp.expect("Received ", 30, refuse=("FTP: retry",))
        count = int(line.split("Received ")[1].split()[0])
        assert count > 60, line
        mp.type("ftp list /")
        mp.expect(" D logs", 20)
        mp.expect("parameters.params", 20)
        mp.type("ftp get parameters.params -")
        mp.expect("# Vehicle-Id Component-Id Name Value Type", 20)
        mp.expect("1\t1\tSYS_AUTOSTART\t22001\t6", 20)
    finally:
        mp.stop()


def test_mavproxy_ftp_lists_the_logs_folder_and_gets_a_ulog(start_sitl, tmp_path):
    """`run --ulog` makes its folder's .ulg files FTP's /logs/ (as PX4's
    log folder): MAVProxy lists it and gets an earlier run's log, which is
    that file byte for byte and reads in pyulog."""
    from pyulog import ULog

    logs = tmp_path / "logs"
    logs.mkdir()
    earlier = logs / "earlier.ulg"
    proc = omnigcs.sitl.run("sim", omnigcs.sitl.REPO / "scenarios" / "takeoff-hover.toml",
                            "--out", tmp_path / "e.csv", "--ulog", earlier)
    assert proc.returncode == 0, proc.stderr
    sitl = start_sitl("--ulog", logs / "now.ulg", links=1)
    mp = MavProxy(sitl.url(0), tmp_path, modules=None)
    got = tmp_path / "got.ulg"
    try:
        mp.expect("online system 1", 20)
        mp.type("ftp list /logs")
        mp.expect(f"earlier.ulg\t{earlier.stat().st_size}", 20)
        mp.expect("now.ulg", 20)
        mp.type(f"ftp get logs/earlier.ulg {got}")
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not (got.exists() and got.stat().st_size == earlier.stat().st_size):
            time.sleep(0.2)
        time.sleep(0.5)
    finally:
        mp.stop()
    assert got.read_bytes() == earlier.read_bytes()
    assert "vehicle_status" in {d.name for d in ULog(str(got)).data_list}
