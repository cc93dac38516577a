"""System test: 100,000 random and mutated datagrams at both links of a
hovering `omni-sitl run`: it keeps flying where it was, every tick keeps its
deadline (SYS_STATUS.errors_count1: ticks whose work took longer than their
slot, 0.5 ms of wall time at --speed 2; at most 1 in 1,000, as this VM
sometimes stalls a tick with nothing to do, see test_flood.py), and it keeps
answering."""

import math
import random
import subprocess
import time

from pymavlink import mavutil

from test_mavlink import MAV, free_port, sim_time
from test_sim_plot import REPO, sitl_binary


def datagrams(mav, rng, n):
    """Junk, truncated and bit-flipped frames, unknown ids, and well-formed
    messages with absurd values (which must be refused, not flown)."""
    nan, big = float("nan"), 1e30
    good = [
        mav.set_position_target_local_ned_encode(0, 1, 1, MAV.MAV_FRAME_LOCAL_NED, 0b1101_1111_1000, big, 0, -2, 0, 0, 0, 0, 0, 0, 0, 0),
        mav.set_position_target_local_ned_encode(0, 1, 1, MAV.MAV_FRAME_LOCAL_NED, 0b1101_1111_1000, nan, nan, nan, 0, 0, 0, 0, 0, 0, 0, 0),
        mav.set_attitude_target_encode(0, 1, 1, 0b111, [nan, 0, 0, 0], 0, 0, 0, 0),
        mav.set_actuator_control_target_encode(0, 0, 1, 1, [big] * 8),
        mav.param_set_encode(1, 1, b"POS_KP", nan, MAV.MAV_PARAM_TYPE_REAL32),
        mav.param_set_encode(1, 1, b"NO_SUCH_PARAM", 1.0, MAV.MAV_PARAM_TYPE_REAL32),
        mav.command_long_encode(1, 1, MAV.MAV_CMD_DO_REPOSITION, 0, -1, 0, 0, 0, big, big, big),
        mav.command_long_encode(1, 1, 45000, 0, nan, nan, nan, nan, nan, nan, nan),
        mav.command_long_encode(1, 1, MAV.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 30, nan, 0, 0, 0, 0, 0),
        mav.mission_item_int_encode(1, 1, 900, 6, 16, 0, 1, nan, nan, nan, nan, 2**31 - 1, -2**31, nan, 0),
    ]
    frames = [m.pack(mav) for m in good]
    for _ in range(n):
        kind = rng.random()
        if kind < 0.2:
            yield bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 280)))
        elif kind < 0.4:
            f = frames[rng.randrange(len(frames))]
            yield f[: rng.randint(1, len(f) - 1)]
        elif kind < 0.7:
            f = bytearray(frames[rng.randrange(len(frames))])
            for _ in range(rng.randint(1, 4)):
                f[rng.randrange(len(f))] ^= 1 << rng.randrange(8)
            yield bytes(f)
        elif kind < 0.8:
            f = bytearray(frames[rng.randrange(len(frames))])
            f[7:10] = rng.getrandbits(24).to_bytes(3, "little")  # another message id
            yield bytes(f)
        else:
            yield frames[rng.randrange(len(frames))]


def test_a_flood_of_bad_datagrams_changes_nothing():
    gcs, api = free_port(), free_port()
    proc = subprocess.Popen([str(sitl_binary()), "run", "--no-default-links", "--link", f"udp://127.0.0.1:{gcs}",
                             "--link", f"udp://127.0.0.1:{api}", "--speed", "2"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=REPO)
    links = [mavutil.mavlink_connection(f"udpin:127.0.0.1:{p}", source_system=255, dialect="common") for p in (gcs, api)]
    try:
        for link in links:
            assert link.wait_heartbeat(timeout=5) is not None
        m = links[0]
        m.mav.command_long_send(1, 1, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        m.mav.command_long_send(1, 1, MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, math.nan, 0, 0, math.nan)

        class Probe:  # the small part of test_mavlink.Sitl that sim_time needs
            def __init__(self, conn):
                self.m, self.pending, self.track = conn, [], []
            def state(self, kind):
                latest = None
                while (msg := self.m.recv_match(blocking=False)) is not None:
                    if msg.get_type() == kind:
                        latest = msg
                return latest or self.m.recv_match(type=kind, blocking=True, timeout=5)

        probe = Probe(m)
        t0 = sim_time(probe)
        while sim_time(probe) - t0 < 6.0:
            time.sleep(0.05)
        hover = probe.state("LOCAL_POSITION_NED")
        assert abs(hover.z + 2.25) < 0.02, hover

        before, t_before = probe.state("SYS_STATUS"), sim_time(probe)
        rng = random.Random(7)
        peers = [next(iter(link.clients)) for link in links]  # udpin: who talked to us
        socks = [link.port for link in links]
        worst, sent = 0.0, 0
        for i, d in enumerate(datagrams(links[0].mav, rng, 100_000)):
            socks[i % 2].sendto(d, peers[i % 2])
            sent += 1
            if i % 5000 == 0:
                p = probe.state("LOCAL_POSITION_NED")
                worst = max(worst, math.dist((p.x, p.y, p.z), (hover.x, hover.y, hover.z)))
        assert sent == 100_000
        time.sleep(0.5)
        assert proc.poll() is None, "the SITL is still running"
        p = probe.state("LOCAL_POSITION_NED")
        worst = max(worst, math.dist((p.x, p.y, p.z), (hover.x, hover.y, hover.z)))
        assert worst < 0.05, worst
        time.sleep(1.2)  # SYS_STATUS is sent at 1 Hz of simulation time
        st = probe.state("SYS_STATUS")
        overruns = st.errors_count1 - before.errors_count1
        ticks = round((sim_time(probe) - t_before) * 1000)
        print(f"overruns {overruns} of {ticks} ticks, longest tick {st.errors_count3} us, "
              f"{st.errors_count2 - before.errors_count2} ticks ended late")
        assert overruns <= max(1, ticks // 1000), f"{overruns} of {ticks} ticks overran their slot"
        # Still answering, on both links (what queued up meanwhile read first).
        for link in links:
            while link.recv_match(blocking=False) is not None:
                pass
            link.mav.command_long_send(1, 1, MAV.MAV_CMD_REQUEST_MESSAGE, 0, MAV.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0)
            end = time.time() + 10
            got = None
            while time.time() < end and got is None:
                got = link.recv_match(type="AUTOPILOT_VERSION", blocking=True, timeout=0.5)
            assert got is not None
        m.mav.param_request_read_send(1, 1, b"POS_KP", -1)
        end = time.time() + 5
        pv = None
        while time.time() < end and (pv is None or pv.param_id != "POS_KP"):
            pv = m.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.5)
        assert pv is not None and pv.param_value == 108.0, "the NaN sets changed nothing"
    finally:
        proc.kill()
        proc.wait(timeout=10)
        for link in links:
            link.close()
