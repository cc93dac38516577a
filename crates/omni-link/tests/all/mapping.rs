//! The gateway's message mapping without sockets: MAVLink messages in,
//! controller commands and replies out, on a real controller flying the
//! core tick (simulation time only).

// SET_MODE is deprecated in the dialect but still sent by the clients we serve.
#![allow(deprecated)]

use mavlink::common::*;
use mavlink::{MAVLinkV2MessageRaw, MavHeader, MessageData};
use omni_control::params::{HOME_ALT, SPECS};
use omni_control::setpoint::Translation;
use omni_control::{LandedState, Mode};
use omni_link::{Gateway, Request, Vitals};
use omni_sim::Tick;

const NOW_US: u64 = 1_765_000_000_000_000;

/// A gateway on the core tick of the default vehicle, one link.
struct Bench {
    tick: Tick,
    gw: Gateway,
}

impl Bench {
    fn new() -> Bench {
        Bench {
            tick: Tick::resting_default(),
            gw: Gateway::new(1),
        }
    }

    fn vitals(&self) -> Vitals {
        Vitals::resting(self.tick.time())
    }

    /// One message from a ground station (255, 190): the replies.
    fn send(&mut self, msg: &MavMessage) -> Vec<MavMessage> {
        let header = MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: 0,
        };
        let mut raw = MAVLinkV2MessageRaw::new();
        raw.serialize_message(header, msg);
        let v = self.vitals();
        let fc = self.tick.controller_mut();
        self.gw.ingest(0, raw.raw_bytes(), NOW_US, fc, &v).replies
    }

    fn command(&mut self, command: MavCmd, p: [f32; 7]) -> Vec<MavMessage> {
        self.send(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: p[0],
            param2: p[1],
            param3: p[2],
            param4: p[3],
            param5: p[4],
            param6: p[5],
            param7: p[6],
            command,
            target_system: 1,
            target_component: 1,
            confirmation: 0,
        }))
    }

    /// Flies `seconds`, collecting the link's periodic output.
    fn fly(&mut self, seconds: f64, mut each: impl FnMut(&mut Bench)) -> Vec<MavMessage> {
        let mut out = Vec::new();
        for _ in 0..(seconds * 1000.0).round() as usize {
            each(self);
            self.tick.step(None);
            self.tick.take_events();
            let v = self.vitals();
            out.extend(self.gw.periodic(0, self.tick.controller(), &v));
        }
        out
    }
}

fn acks(replies: &[MavMessage]) -> Vec<MavResult> {
    replies
        .iter()
        .filter_map(|m| match m {
            MavMessage::COMMAND_ACK(a) => Some(a.result),
            _ => None,
        })
        .collect()
}

fn texts(replies: &[MavMessage]) -> Vec<String> {
    replies
        .iter()
        .filter_map(|m| match m {
            MavMessage::STATUSTEXT(s) => Some(
                s.text
                    .to_str()
                    .unwrap_or("")
                    .trim_end_matches('\0')
                    .to_string(),
            ),
            _ => None,
        })
        .collect()
}

const NO: [f32; 7] = [0.0; 7];

#[test]
fn each_command_gets_one_ack_first_and_a_refusal_says_why() {
    use MavCmd::*;
    use MavResult::*;
    let mut b = Bench::new();
    let arm = b.command(
        MAV_CMD_COMPONENT_ARM_DISARM,
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    assert_eq!(acks(&arm), [MAV_RESULT_ACCEPTED]);
    assert!(b.tick.controller().armed());
    let odd = b.command(
        MAV_CMD_COMPONENT_ARM_DISARM,
        [2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    assert!(matches!(odd[0], MavMessage::COMMAND_ACK(_)));
    assert_eq!(acks(&odd), [MAV_RESULT_DENIED]);
    assert!(texts(&odd)[0].contains("param1 must be 0 or 1"));
    let gripper = b.command(MAV_CMD_DO_GRIPPER, NO);
    assert_eq!(
        (acks(&gripper), gripper.len()),
        (vec![MAV_RESULT_UNSUPPORTED], 1)
    );
    let hb = b.command(
        MAV_CMD_REQUEST_MESSAGE,
        [HEARTBEAT_DATA::ID as f32, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    assert_eq!(acks(&hb), [MAV_RESULT_ACCEPTED]);
    assert!(matches!(hb[1], MavMessage::HEARTBEAT(_)));
    let none = b.command(
        MAV_CMD_REQUEST_MESSAGE,
        [9999.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    assert_eq!(acks(&none), [MAV_RESULT_DENIED]);
    let inject = b.command(
        MAV_CMD_INJECT_FAILURE,
        [101.0, 1.0, 3.0, 0.0, 0.0, 0.0, 0.0],
    );
    assert_eq!(acks(&inject), [MAV_RESULT_DENIED], "SYS_FAILURE_EN is 0");
    let storage = b.command(MAV_CMD_PREFLIGHT_STORAGE, NO);
    assert_eq!(acks(&storage), [MAV_RESULT_DENIED], "armed");
    b.command(MAV_CMD_COMPONENT_ARM_DISARM, NO);
    assert!(
        b.command(MAV_CMD_PREFLIGHT_STORAGE, NO).is_empty(),
        "the shell answers"
    );
    assert_eq!(
        b.gw.take_requests(),
        [Request::Storage {
            link: 0,
            action: 0,
            to: (255, 190)
        }]
    );
    let interval = b.command(
        MAV_CMD_SET_MESSAGE_INTERVAL,
        [ATTITUDE_DATA::ID as f32, 2000.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    assert_eq!(acks(&interval), [MAV_RESULT_ACCEPTED]);
    assert!((b.gw.rate(0, ATTITUDE_DATA::ID) - 500.0).abs() < 1e-6);
}

#[test]
fn takeoff_altitude_is_amsl_and_modes_are_px4_custom_modes() {
    use MavCmd::*;
    let mut b = Bench::new();
    b.command(
        MAV_CMD_COMPONENT_ARM_DISARM,
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    let home = b.tick.controller().home();
    let amsl = (b.tick.controller().params().get(HOME_ALT) - home.z + 3.0) as f32;
    let up = b.command(
        MAV_CMD_NAV_TAKEOFF,
        [0.0, 0.0, 0.0, f32::NAN, 0.0, 0.0, amsl],
    );
    assert_eq!(acks(&up), [MavResult::MAV_RESULT_ACCEPTED]);
    b.fly(6.0, |_| {});
    let z = b.tick.plant().state().position.z;
    assert!((home.z - z - 3.0).abs() < 0.01, "{z}");
    assert_eq!(b.tick.controller().mode(), Mode::Loiter);
    let base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED.bits() as f32;
    let rtl = b.command(MAV_CMD_DO_SET_MODE, [base, 4.0, 5.0, 0.0, 0.0, 0.0, 0.0]);
    assert_eq!(acks(&rtl), [MavResult::MAV_RESULT_ACCEPTED]);
    assert_eq!(b.tick.controller().mode(), Mode::Rtl);
    let manual = b.command(MAV_CMD_DO_SET_MODE, [base, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert_eq!(acks(&manual), [MavResult::MAV_RESULT_DENIED]);
    // The legacy SET_MODE message needs CUSTOM_MODE_ENABLED in base_mode,
    // which no MavMode value holds (those arrive unparsed: see
    // tests/test_robustness.py); without it, a text and no change.
    let legacy = b.send(&MavMessage::SET_MODE(SET_MODE_DATA {
        custom_mode: 3 << 16,
        target_system: 1,
        base_mode: MavMode::MAV_MODE_PREFLIGHT,
    }));
    assert!(texts(&legacy)[0].contains("lacks CUSTOM_MODE_ENABLED"));
    assert_eq!(b.tick.controller().mode(), Mode::Rtl);
}

fn position_target(x: f32, y: f32, z: f32, yaw: Option<f32>) -> MavMessage {
    use PositionTargetTypemask as M;
    let mut mask = M::POSITION_TARGET_TYPEMASK_VX_IGNORE
        | M::POSITION_TARGET_TYPEMASK_VY_IGNORE
        | M::POSITION_TARGET_TYPEMASK_VZ_IGNORE
        | M::POSITION_TARGET_TYPEMASK_AX_IGNORE
        | M::POSITION_TARGET_TYPEMASK_AY_IGNORE
        | M::POSITION_TARGET_TYPEMASK_AZ_IGNORE
        | M::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE;
    if yaw.is_none() {
        mask |= M::POSITION_TARGET_TYPEMASK_YAW_IGNORE;
    }
    MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
        x,
        y,
        z,
        yaw: yaw.unwrap_or(0.0),
        type_mask: mask,
        target_system: 1,
        target_component: 1,
        coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
        ..Default::default()
    })
}

#[test]
fn offboard_position_and_yaw_targets_are_flown() {
    let mut b = Bench::new();
    b.command(
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    let target = position_target(1.0, -1.0, -2.0, Some(1.0));
    assert!(b.send(&target).is_empty(), "accepted quietly");
    let base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED.bits() as f32;
    let offboard = b.command(
        MavCmd::MAV_CMD_DO_SET_MODE,
        [base, 6.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    assert_eq!(acks(&offboard), [MavResult::MAV_RESULT_ACCEPTED]);
    let mut k = 0;
    b.fly(8.0, |b| {
        k += 1;
        if k % 20 == 0 {
            b.send(&target);
        }
    });
    let s = b.tick.plant().state();
    assert!(
        (s.position - nalgebra::Vector3::new(1.0, -1.0, -2.0)).norm() < 0.01,
        "{}",
        s.position
    );
    assert!((s.attitude.euler_angles().2 - 1.0).abs() < 0.01);
    assert_eq!(b.tick.controller().landed_state(), LandedState::InAir);
    // As PX4: an offset from where the vehicle is (LOCAL_OFFSET_NED), and
    // in body axes (BODY_OFFSET_NED: level and yawed 1 rad here).
    let in_frame = |x: f32, y: f32, frame: MavFrame| {
        let mut m = position_target(x, y, 0.0, Some(1.0));
        if let MavMessage::SET_POSITION_TARGET_LOCAL_NED(t) = &mut m {
            t.coordinate_frame = frame;
        }
        m
    };
    let target_now = |b: &Bench| match b.tick.controller().targets().translation {
        omni_control::setpoint::Translation::Position { position, .. } => position,
        t => panic!("{t:?}"),
    };
    let at = b.tick.controller().estimate().position;
    assert!(b
        .send(&in_frame(0.5, 0.0, MavFrame::MAV_FRAME_LOCAL_OFFSET_NED))
        .is_empty());
    b.fly(0.1, |_| {});
    let moved = target_now(&b) - at;
    assert!(
        (moved - nalgebra::Vector3::new(0.5, 0.0, 0.0)).norm() < 1e-4,
        "{moved}"
    );
    let at = b.tick.controller().estimate().position;
    assert!(b
        .send(&in_frame(1.0, 0.0, MavFrame::MAV_FRAME_BODY_OFFSET_NED))
        .is_empty());
    b.fly(0.1, |_| {});
    let moved = target_now(&b) - at;
    let forward = nalgebra::Vector3::new(1.0f64.cos(), 1.0f64.sin(), 0.0);
    assert!((moved - forward).norm() < 0.01, "{moved}");
    let other = in_frame(0.0, 0.0, MavFrame::MAV_FRAME_BODY_FRD);
    assert!(texts(&b.send(&other))[0].contains("frame not LOCAL/BODY NED"));
    // Refusals of a stream are told at most once a second.
    let nan = position_target(f32::NAN, 0.0, -2.0, None);
    assert!(texts(&b.send(&nan)).is_empty());
    b.fly(1.0, |_| {});
    assert!(texts(&b.send(&nan))[0].contains("not finite"));
}

#[test]
fn attitude_targets_with_a_body_force_and_direct_wrenches() {
    let mut b = Bench::new();
    let mut payload = SET_ATTITUDE_TARGET_DATA {
        q: [1.0, 0.0, 0.0, 0.0],
        type_mask: AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_THRUST_BODY_SET,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    };
    // thrust_body is an extension this dialect does not decode: build the
    // frame by hand with it at byte 39.
    let header = MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 0,
    };
    let mut raw = MAVLinkV2MessageRaw::new();
    raw.serialize_message(header, &MavMessage::SET_ATTITUDE_TARGET(payload.clone()));
    let mut body = raw.payload().to_vec();
    body.resize(39, 0);
    for f in [0.1f32, 0.0, -0.6] {
        body.extend_from_slice(&f.to_le_bytes());
    }
    assert_eq!(omni_link::thrust_body(&body), [0.1, 0.0, -0.6]);
    let v = b.vitals();
    let fc = b.tick.controller_mut();
    // The mapping itself, through the offboard module.
    let mut off = omni_link::offboard::Offboard::default();
    assert!(off.attitude(&payload, &body, fc, v.t).is_empty());
    fc.command(omni_control::Command::Arm { force: false });
    fc.command(omni_control::Command::SetMode(Mode::Offboard));
    b.tick.step(None);
    match b.tick.controller().targets().translation {
        Translation::BodyForce(f) => assert!(
            (f - nalgebra::Vector3::new(5.0, 0.0, -30.0)).norm() < 1e-5,
            "{f}"
        ),
        other => panic!("{other:?}"),
    }
    payload.q = [2.0, 0.0, 0.0, 0.0];
    assert!(texts(&b.send(&MavMessage::SET_ATTITUDE_TARGET(payload)))[0]
        .contains("quaternion not unit"));
    let wrench = SET_ACTUATOR_CONTROL_TARGET_DATA {
        controls: [0.0, 0.0, 0.5, 0.0, 0.0, -0.6, 0.0, 0.0],
        target_system: 1,
        target_component: 1,
        ..Default::default()
    };
    assert!(b
        .send(&MavMessage::SET_ACTUATOR_CONTROL_TARGET(wrench.clone()))
        .is_empty());
    b.tick.step(None);
    let d = b.tick.controller().output().demand;
    assert!(
        (d[2] + 30.0).abs() < 1e-5 && (d[5] - 8.0).abs() < 1e-5,
        "{d}"
    );
    let too_big = SET_ACTUATOR_CONTROL_TARGET_DATA {
        controls: [1.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        ..wrench
    };
    b.fly(1.0, |_| {});
    assert!(texts(&b.send(&MavMessage::SET_ACTUATOR_CONTROL_TARGET(too_big)))[0].contains("-1..1"));
}

fn item(seq: u16, command: MavCmd, north_m: f64) -> MISSION_ITEM_INT_DATA {
    MISSION_ITEM_INT_DATA {
        seq,
        command,
        frame: MavFrame::MAV_FRAME_LOCAL_NED,
        x: (north_m * 1e4) as i32,
        // A takeoff's altitude is above home; a local waypoint's z is NED.
        z: if command == MavCmd::MAV_CMD_NAV_TAKEOFF {
            2.0
        } else {
            -2.0
        },
        target_system: 1,
        target_component: 1,
        autocontinue: 1,
        ..Default::default()
    }
}

fn count(n: u16) -> MavMessage {
    MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: n,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    })
}

fn requested(replies: &[MavMessage]) -> Vec<u16> {
    replies
        .iter()
        .filter_map(|m| match m {
            MavMessage::MISSION_REQUEST_INT(r) => Some(r.seq),
            _ => None,
        })
        .collect()
}

#[test]
fn a_mission_uploads_with_retries_and_downloads_as_sent() {
    let mut b = Bench::new();
    let items = [
        item(0, MavCmd::MAV_CMD_NAV_TAKEOFF, 0.0),
        item(1, MavCmd::MAV_CMD_NAV_WAYPOINT, 3.0),
    ];
    assert_eq!(requested(&b.send(&count(2))), [0]);
    assert_eq!(
        requested(&b.send(&MavMessage::MISSION_ITEM_INT(items[1].clone()))),
        [0],
        "out of order"
    );
    assert_eq!(
        requested(&b.send(&MavMessage::MISSION_ITEM_INT(items[0].clone()))),
        [1]
    );
    // Item 1 is lost: asked again every 0.5 s of simulation time.
    let retries = requested(&b.fly(1.2, |_| {}));
    assert_eq!(retries, [1, 1]);
    let done = b.send(&MavMessage::MISSION_ITEM_INT(items[1].clone()));
    assert!(
        matches!(&done[0], MavMessage::MISSION_ACK(a) if a.mavtype == MavMissionResult::MAV_MISSION_ACCEPTED)
    );
    let list = b.send(&MavMessage::MISSION_REQUEST_LIST(
        MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            ..Default::default()
        },
    ));
    assert!(
        matches!(&list[0], MavMessage::MISSION_COUNT(c) if c.count == 2 && c.target_system == 255)
    );
    let back = b.send(&MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq: 1,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    }));
    match &back[0] {
        MavMessage::MISSION_ITEM_INT(it) => {
            assert_eq!((it.x, it.command), (items[1].x, items[1].command))
        }
        other => panic!("{other:?}"),
    }
    let float = b.send(&MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
        seq: 1,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    }));
    assert!(matches!(&float[0], MavMessage::MISSION_ITEM(it) if (it.x - 3.0).abs() < 1e-6));
    // An upload never finished is given up after five retries.
    b.send(&count(3));
    let gave_up = b.fly(3.5, |_| {});
    assert_eq!(requested(&gave_up).len(), 5);
    assert!(gave_up
        .iter()
        .any(|m| matches!(m, MavMessage::MISSION_ACK(a)
        if a.mavtype == MavMissionResult::MAV_MISSION_OPERATION_CANCELLED)));
    // An unsupported command is refused at upload, naming why.
    b.send(&count(1));
    let bad = b.send(&MavMessage::MISSION_ITEM_INT(item(
        0,
        MavCmd::MAV_CMD_DO_GRIPPER,
        0.0,
    )));
    assert!(bad.iter().any(|m| matches!(m, MavMessage::MISSION_ACK(a)
        if a.mavtype == MavMissionResult::MAV_MISSION_UNSUPPORTED)));
}

#[test]
fn a_parameter_list_streams_every_parameter_once() {
    let mut b = Bench::new();
    b.send(&MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
        target_system: 1,
        target_component: 1,
    }));
    let out = b.fly(0.5, |_| {});
    let mut seen: Vec<u16> = out
        .iter()
        .filter_map(|m| match m {
            MavMessage::PARAM_VALUE(p) => Some(p.param_index),
            _ => None,
        })
        .collect();
    seen.dedup();
    // PX4's _HASH_CHECK (index -1 as u16) first, then every parameter.
    let mut want = vec![u16::MAX];
    want.extend(0..SPECS.len() as u16);
    assert_eq!(seen, want);
}
