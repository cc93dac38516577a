"""A flood of 10,000 valid MAVLink messages a second from one client for
10 s, at a SITL hovering in real time (--speed 1) with a second client on
the other link. Measured from the second client:

- the control loop kept its deadline: SYS_STATUS.errors_count1 counts the
  ticks whose work (inputs, controller, plant, outputs, wall time from start
  to end) took longer than their 1 ms slot. On this 2-vCPU VM a tick
  sometimes takes over a millisecond with nothing to do (measured idle, on
  the ground: 2 in 20,000 ticks, up to 1.7 ms), so the assertion is on the
  rate: at most 1 in 1,000 ticks during the flood, and simulation time kept
  pace with the wall clock (at least 98 % of it over the flood). Ticks that
  ended late for any reason (errors_count2, including a late wake-up) are
  printed, not asserted: they are the machine's figure, in BENCHMARKS.md;
- the vehicle held its position (within 5 cm);
- telemetry kept its rates (ATTITUDE 20 Hz, LOCAL_POSITION_NED 20 Hz,
  HEARTBEAT 1 Hz, counted over simulation time);
- the second client's commands were all answered.

The flooder is a separate process (no GIL shared with the measuring client).
"""

import math
import statistics
import subprocess
import sys
import textwrap
import time

import pytest

from omnigcs import MAV

FLOODER = textwrap.dedent("""
    import os, socket, sys, time
    os.environ["MAVLINK20"] = "1"
    from pymavlink.dialects.v20 import common as mavlink
    port, rate, seconds = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", port))
    s.settimeout(5)
    _, sitl = s.recvfrom(4096)  # the SITL's first telemetry tells its address
    mav = mavlink.MAVLink(None, srcSystem=200, srcComponent=1)
    frames = []
    for k in range(1000):
        kind = k % 5
        if kind == 0:
            m = mav.heartbeat_encode(6, 8, 0, 0, 4)
        elif kind == 1:
            m = mav.param_request_read_encode(1, 1, b"", k % 40)
        elif kind == 2:
            m = mav.command_long_encode(1, 1, 512, 0, 30, 0, 0, 0, 0, 0, 0)  # REQUEST_MESSAGE ATTITUDE
        elif kind == 3:
            m = mav.set_position_target_local_ned_encode(0, 1, 1, 1, 0b0000111111111000,
                                                         0, 0, -2.25, 0, 0, 0, 0, 0, 0, 0, 0)
        else:
            m = mav.ping_encode(k, k, 0, 0)
        frames.append(m.pack(mav))
    s.setblocking(False)
    sent, start, batch = 0, time.time(), 50
    while time.time() - start < seconds:
        for f in frames[sent % 1000: sent % 1000 + batch]:
            try:
                s.sendto(f, sitl)
            except BlockingIOError:
                pass
            sent += 1
        try:
            while True:
                s.recv(4096)  # replies: read and forget
        except BlockingIOError:
            pass
        ahead = sent / rate - (time.time() - start)
        if ahead > 0:
            time.sleep(ahead)
    print(sent, time.time() - start)
""")


@pytest.mark.serial
def test_a_10k_per_second_flood_from_one_client_starves_nobody(start_sitl):
    sitl = start_sitl(speed=1, links=2)  # link 0: the measuring client, link 1: the flooder
    m = sitl.connect(0, timeout=5.0, verbose=False)
    flooder = None
    try:
        m.mav.command_long_send(1, 1, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        m.mav.command_long_send(1, 1, MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, math.nan, 0, 0, math.nan)
        # Take off (2 m above the 0.25 m resting height) and settle.
        msg = m.recv("LOCAL_POSITION_NED", 20, cond=lambda p: p.time_boot_ms > 8000)
        assert abs(msg.z + 2.25) < 0.03, msg
        hold = (msg.x, msg.y, msg.z)

        st = m.recv("SYS_STATUS", 3)
        over_before, late_before = st.errors_count1, st.errors_count2
        flooder = subprocess.Popen([sys.executable, "-c", FLOODER, str(sitl.ports[1]), "10000", "10"],
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        counts = {"ATTITUDE": [], "LOCAL_POSITION_NED": [], "HEARTBEAT": []}
        worst = 0.0
        rtts, asked, answered = [], 0, 0
        last_ask = 0.0
        loads = []
        pace = []  # (wall, sim) of each ATTITUDE
        t_flood_end = time.time() + 10.5
        while time.time() < t_flood_end:
            now = time.time()
            if now - last_ask > 0.2:
                m.mav.command_long_send(1, 1, MAV.MAV_CMD_REQUEST_MESSAGE, 0,
                                        MAV.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0)
                asked += 1
                last_ask = now
            msg = m.read(0.05)
            if msg is None:
                continue
            kind = msg.get_type()
            if kind == "COMMAND_ACK" and msg.command == MAV.MAV_CMD_REQUEST_MESSAGE:
                answered += 1
                rtts.append(time.time() - last_ask)
            elif kind == "SYS_STATUS":
                loads.append(msg.load / 10.0)
            elif kind in counts:
                stamp = msg.time_boot_ms if kind != "HEARTBEAT" else None
                counts[kind].append(stamp if stamp is not None else time.time())
                if kind == "ATTITUDE":
                    pace.append((time.time(), msg.time_boot_ms / 1000.0))
                if kind == "LOCAL_POSITION_NED":
                    worst = max(worst, math.dist((msg.x, msg.y, msg.z), hold))
        out, err = flooder.communicate(timeout=10)
        sent, seconds = out.split()
        sent, seconds = int(sent), float(seconds)
        st = m.recv("SYS_STATUS", 3)
        over_after, late_after = st.errors_count1, st.errors_count2
    finally:
        if flooder is not None and flooder.poll() is None:
            flooder.kill()
        sitl.stop()

    ratio = (pace[-1][1] - pace[0][1]) / (pace[-1][0] - pace[0][0])
    print(f"\nflood: {sent} messages in {seconds:.2f} s ({sent / seconds:.0f}/s); "
          f"overruns {over_before} -> {over_after}, late ticks {late_before} -> {late_after}; worst position error {worst * 100:.2f} cm; "
          f"commands answered {answered}/{asked}, round trip median "
          f"{statistics.median(rtts) * 1e3:.2f} ms, max {max(rtts) * 1e3:.2f} ms; "
          f"loop load {min(loads):.1f}-{max(loads):.1f} %; simulation/wall {ratio:.4f}")
    # The flooder paces itself in batches of 50: its last batch may miss the
    # end (99,950 seen once); the rate is what matters.
    assert sent >= 95_000 and sent / seconds > 9_500, (sent, seconds)
    assert over_after - over_before <= 10, f"{over_after - over_before} of 10,000 ticks overran their slot"
    assert worst < 0.05, worst
    assert 0.98 < ratio < 1.02, ratio
    assert answered >= asked - 1 and answered > 40, (answered, asked)  # the last may be in flight
    for kind, hz in (("ATTITUDE", 20.0), ("LOCAL_POSITION_NED", 20.0)):
        stamps = counts[kind]
        span = (stamps[-1] - stamps[0]) / 1000.0
        rate = (len(stamps) - 1) / span
        assert span > 9.5 and abs(rate - hz) < 0.5, (kind, rate, span)
        gaps = [b - a for a, b in zip(stamps, stamps[1:])]
        assert max(gaps) <= 1000 / hz + 1, (kind, max(gaps))
    assert 9 <= len(counts["HEARTBEAT"]) <= 12
