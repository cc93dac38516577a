"""Links by URL against a real `omni-sitl run`: a TCP server (`tcpin://`)
with several clients at once, each answered on its own connection (its
own sequence numbers, its own acks), one of them dropped mid-flight
without disturbing the others; MAVProxy (the real one) over TCP arming
and switching modes; a `tcp://` link that connects out to a server and
again after the server drops it; `udpin://`."""

import socket
import struct
import threading
import time

import omnigcs
import pytest
from omnigcs import MAV
from test_mavproxy import MavProxy


class Drain:
    """Reads a Link on a thread of its own (so its socket never fills):
    (type, srcSystem, seq) of every message, and its COMMAND_ACKs."""

    def __init__(self, link):
        self.link, self.seen, self.acks = link, [], []
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        while not self.stop.is_set():
            m = self.link.m.recv_match(blocking=True, timeout=0.1)
            if m is None:
                continue
            self.seen.append((m.get_type(), m.get_srcSystem(), m.get_seq()))
            if m.get_type() == "COMMAND_ACK":
                self.acks.append(m)

    def end(self):
        self.stop.set()
        self.thread.join(timeout=5)
        return self


def gaps(seen):
    """Where a connection's sequence numbers skip: (index, expected, got).
    Messages pymavlink's dialect cannot read (ESC_STATUS) come without
    their header, and each takes one number."""
    out, last = [], None
    for i, (kind, _, seq) in enumerate(seen):
        if kind.startswith("UNKNOWN"):
            last = None if last is None else (last + 1) % 256
            continue
        if last is not None and seq != (last + 1) % 256:
            out.append((i, (last + 1) % 256, seq))
        last = seq
    return out


def reset(link):
    """Drops a TCP client abruptly: the connection reset, not closed in order."""
    sock = link.m.port
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
    link.m.close()


def test_tcp_clients_are_answered_each_on_its_own_connection_and_a_dropped_one_disturbs_none(
        start_sitl, take_off):
    sitl = start_sitl(tcp=True, links=0)
    pilot = sitl.connect("tcp", timeout=5.0, verbose=False, log=True)
    watcher = sitl.connect("tcp", timeout=5.0, verbose=False, source=(254, 190))
    dropped = sitl.connect("tcp", timeout=5.0, verbose=False, source=(253, 190))
    watching, dropping = Drain(watcher), Drain(dropped)
    try:
        home = take_off(pilot)
        dropping.end()
        reset(dropped)
        # The pilot goes on: it lands (a mode change acked) and the vehicle disarms.
        pilot.land(timeout=60)
        p = pilot.track[-1]
        assert abs(p[3] - home[2]) < 0.1 and abs(p[1] - home[0]) < 0.2, (p, home)
    finally:
        watching.end()
    # The watcher saw the whole flight (the takeoff's climb), none of the
    # pilot's acks, and no gap in the sequence of its own connection.
    kinds = [k for k, _, _ in watching.seen]
    assert kinds.count("LOCAL_POSITION_NED") > 50, kinds[-20:]
    assert watching.acks == [], watching.acks
    assert gaps(watching.seen) == [], gaps(watching.seen)[:5]
    # Every ack the pilot asked for came to the pilot.
    assert pilot.logged("COMMAND_ACK"), "the pilot got no ack"
    err = sitl.stderr
    assert err.count("connected") == 3 and err.count("closed") == 1, err


def test_mavproxy_over_tcp_arms_and_switches_modes(start_sitl, tmp_path):
    sitl = start_sitl(tcp=True, links=1)
    watch = sitl.connect(0, timeout=5.0, verbose=False, log=True)
    mp = MavProxy(sitl.tcp_url(), tmp_path)
    try:
        mp.expect("online system 1", 20)
        mp.type("arm throttle")
        mp.expect("COMPONENT_ARM_DISARM: ACCEPTED", 20)
        mp.type("long DO_SET_MODE 1 4 2")  # AUTO.TAKEOFF
        mp.expect("DO_SET_MODE: ACCEPTED", 20)
        watch.pump(lambda m: m.get_type() == "HEARTBEAT" and omnigcs.mode_of(m) == "LOITER", timeout=30,
                   what="AUTO.LOITER after the takeoff")
        mp.type("long DO_SET_MODE 1 4 6")  # AUTO.LAND
        mp.expect("DO_SET_MODE: ACCEPTED", 20)
        watch.pump(lambda m: m.get_type() == "HEARTBEAT" and not m.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED,
                   timeout=60, what="the landing and disarm")
        modes = [omnigcs.mode_of(m) for _, m in watch.logged("HEARTBEAT")]
        assert "TAKEOFF" in modes and "LAND" in modes, modes
    finally:
        mp.stop()


class Server:
    """A TCP server on a free port, one client at a time; what it received."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(1)
        self.sock.settimeout(10.0)
        self.port = self.sock.getsockname()[1]

    def accept(self):
        conn, _ = self.sock.accept()
        conn.settimeout(5.0)
        return conn


def heartbeats_in(data):
    """The HEARTBEATs (as system, type) in a byte stream."""
    mav = MAV.MAVLink(None)
    mav.robust_parsing = True
    out = []
    for m in mav.parse_buffer(data) or []:
        if m.get_type() == "HEARTBEAT":
            out.append((m.get_srcSystem(), m.type))
    return out


def test_a_tcp_link_connects_out_and_again_after_the_server_drops_it(start_sitl):
    server = Server()
    sitl = start_sitl("--link", f"tcp://127.0.0.1:{server.port}", links=0)
    try:
        for round_ in range(2):
            conn = server.accept()
            data = b""
            end = time.monotonic() + 5
            while time.monotonic() < end and len(heartbeats_in(data)) < 2:
                data += conn.recv(65536)
            assert heartbeats_in(data)[:2] == [(1, MAV.MAV_TYPE_OCTOROTOR)] * 2, (round_, data[:64])
            conn.close()  # the server drops it; the SITL connects again within a second
    finally:
        server.sock.close()
    assert sitl.stderr.count("connected") == 2, sitl.stderr


def test_an_udpin_link_is_silent_until_talked_to_then_answers(start_sitl):
    port = omnigcs.sitl.free_port()
    sitl = start_sitl("--link", f"udpin://127.0.0.1:{port}", links=0)
    try:
        link = omnigcs.Link(f"udpout:127.0.0.1:{port}", timeout=5.0, verbose=False, speed=sitl.speed)
        assert link.m.recv_match(blocking=True, timeout=1.0) is None, "it spoke before it was talked to"
        link.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        hb = link.wait_heartbeat(timeout=5)
        assert hb.get_srcSystem() == 1
        link.close()
    finally:
        sitl.stop()
    assert "udpin" in sitl.stderr


@pytest.mark.parametrize("url", ["serial:///dev/ttyS0", "tcp://127.0.0.1", "tcpin://192.0.2.1:5760",
                                 "udpin://192.0.2.1:14550"])
def test_a_bad_link_url_is_refused_with_its_reason(binary, url):
    """A URL this SITL cannot read, or an address it cannot bind (not one of this machine's)."""
    r = omnigcs.sitl.run("run", "--no-default-links", "--link", url, "--duration", "1", timeout=20)
    assert r.returncode != 0 and url.split("://")[1] in r.stderr and "panicked" not in r.stderr, r.stderr
