"""System test: 100,000 random and mutated datagrams at both links of a
hovering `omni-sitl run`: it keeps flying where it was, every tick keeps its
deadline (SYS_STATUS.errors_count1: ticks whose work took longer than their
slot, 0.5 ms of wall time at --speed 2; at most 1 in 1,000, as this VM
sometimes stalls a tick with nothing to do, see test_flood.py), and it keeps
answering."""

import math
import random
import time

import pytest

from omnigcs import MAV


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


@pytest.mark.serial
def test_a_flood_of_bad_datagrams_changes_nothing(start_sitl):
    sitl = start_sitl(speed=2, links=2)
    links = [sitl.connect(k, timeout=5.0, verbose=False) for k in (0, 1)]
    m = links[0]
    m.mav.command_long_send(1, 1, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    m.mav.command_long_send(1, 1, MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, math.nan, 0, 0, math.nan)
    m.pump(sim=6.0)
    hover = m.position()
    assert abs(hover.z + 2.25) < 0.02, hover

    before, t_before = m.state("SYS_STATUS"), m.sim_time()
    rng = random.Random(7)
    peers = [next(iter(link.m.clients)) for link in links]  # udpin: who talked to us
    socks = [link.m.port for link in links]
    worst, sent = 0.0, 0
    for i, d in enumerate(datagrams(links[0].mav, rng, 100_000)):
        socks[i % 2].sendto(d, peers[i % 2])
        sent += 1
        if i % 5000 == 0:
            p = m.position()
            worst = max(worst, math.dist((p.x, p.y, p.z), (hover.x, hover.y, hover.z)))
    assert sent == 100_000
    time.sleep(0.5)
    assert sitl.proc.poll() is None, "the SITL is still running"
    p = m.position()
    worst = max(worst, math.dist((p.x, p.y, p.z), (hover.x, hover.y, hover.z)))
    assert worst < 0.05, worst
    time.sleep(1.2)  # SYS_STATUS is sent at 1 Hz of simulation time
    st = m.state("SYS_STATUS")
    overruns = st.errors_count1 - before.errors_count1
    ticks = round((m.sim_time() - t_before) * 1000)
    print(f"overruns {overruns} of {ticks} ticks, longest tick {st.errors_count3} us, "
          f"{st.errors_count2 - before.errors_count2} ticks ended late")
    assert overruns <= max(1, ticks // 1000), f"{overruns} of {ticks} ticks overran their slot"
    # Still answering, on both links (what queued up meanwhile read first).
    for link in links:
        link.poll()
        link.mav.command_long_send(1, 1, MAV.MAV_CMD_REQUEST_MESSAGE, 0, MAV.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0)
        link.recv("AUTOPILOT_VERSION", 10)
    assert m.param_get("POS_KP") == 108.0, "the NaN sets changed nothing"
