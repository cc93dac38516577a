"""A rotor fails during an offboard hold at a 90-degree roll (the failure
issue's MAVLink check): MAV_CMD_INJECT_FAILURE turns rotor 3 off; the
vehicle says it was found, what the other seven can do and the attitude it
holds instead (the commanded one has no hover margin left), turns there
and holds its position, and ATTITUDE shows the new attitude. Offboard goes
on: the streamed roll-90 setpoints are clamped, told at most once a second."""

import math

import omnigcs
from omnigcs import MAV

POS_MASK = 0b0000_1111_1111_1000 | (1 << 10) | (1 << 11)  # position only, no yaw
ATT_MASK = 0b0100_0111  # attitude only (rates and thrust ignored)
TARGET = (0.0, 0.0, -3.25)  # 3 m above the ground (the vehicle rests at z = -0.25)


def test_a_motor_failure_at_a_90_degree_roll_turns_to_an_attitude_it_can_hold(sitl):
    now, refused = sitl.param_set("SYS_FAILURE_EN", 1)
    assert refused is None and now == 1
    # The stream is paced in wall time: COM_OF_LOSS_T 2 s keeps a loaded
    # host's pauses from ending offboard (0.5 s is 0.1 s of wall time at
    # --speed 5; a fresh clone's run lost offboard so).
    now, refused = sitl.param_set("COM_OF_LOSS_T", 2.0)
    assert refused is None and abs(now - 2.0) < 1e-6
    assert sitl.command_long(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)[0] == MAV.MAV_RESULT_ACCEPTED
    q = omnigcs.quat_from_euler(math.radians(90), 0, 0)

    def send(t):
        sitl.mav.set_position_target_local_ned_send(0, 1, 1, MAV.MAV_FRAME_LOCAL_NED, POS_MASK,
                                                    *TARGET, 0, 0, 0, 0, 0, 0, 0, 0)
        sitl.mav.set_attitude_target_send(0, 1, 1, ATT_MASK, q, 0, 0, 0, 0)

    sitl.pump(sim=0.5, send=send)
    result, _ = sitl.command_long(MAV.MAV_CMD_DO_SET_MODE, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 6, 0)
    assert result == MAV.MAV_RESULT_ACCEPTED
    sitl.pump(sim=10.0, send=send)
    att = sitl.state("ATTITUDE")
    assert abs(math.degrees(att.roll) - 90) < 1.0, att
    mark = len(sitl.log)
    result, texts = sitl.command_long(MAV.MAV_CMD_INJECT_FAILURE, MAV.FAILURE_UNIT_SYSTEM_MOTOR,
                                      MAV.FAILURE_TYPE_OFF, 3)
    assert result == MAV.MAV_RESULT_ACCEPTED, texts
    sitl.pump(sim=8.0, send=send)
    said = [m.text for _, m in sitl.logged("STATUSTEXT", mark)]
    print("said:", said)
    assert any("rotor 3 failed" in t for t in said), said
    assert any("7 rotors left" in t for t in said), said
    instead = [t for t in said if "instead" in t]
    assert instead, said
    # At most one a second over the 8 s of clamped setpoints.
    assert len(instead) <= 9, instead
    roll, pitch = (float(instead[0].split(w)[1].split()[0]) for w in ("roll", "pitch"))
    sitl.recv("HEARTBEAT", 3, fresh=True)
    assert sitl.m.flightmode == "OFFBOARD"
    att = sitl.state("ATTITUDE")
    print(f"told roll {roll} pitch {pitch}; flying roll {math.degrees(att.roll):.1f} "
          f"pitch {math.degrees(att.pitch):.1f}")
    assert abs(math.degrees(att.roll) - roll) < 1.5 and abs(math.degrees(att.pitch) - pitch) < 1.5, att
    assert abs(math.degrees(att.roll) - 90) > 10, "turned away from the roll it cannot hold"
    pos = sitl.position()
    assert math.dist((pos.x, pos.y, pos.z), TARGET) < 0.05, pos
    assert max(abs(att.rollspeed), abs(att.pitchspeed), abs(att.yawspeed)) < 0.01, att
    # It sank while it turned, never to the ground: measured 0.50 m (the
    # SITL's sensors are noisy; the noise-free grid of the Rust tests
    # measured 0.06 m for this case).
    flown = sitl.between(sitl.when(mark)[0], sitl.t)
    sank = max(p[3] for p in flown) - TARGET[2]
    print(f"sank {sank:.3f} m")
    assert flown and sank < 1.0, sank
