//! COMMAND_LONG and COMMAND_INT: one function per MAV_CMD. Each command
//! gets one COMMAND_ACK (first), then what it asked for, then a STATUSTEXT
//! with the reason of a refusal. PREFLIGHT_STORAGE is answered by the shell,
//! which owns the file.

use mavlink::common::*;
use mavlink::MessageData;
use omni_control::mission::MissionItem;
use omni_control::navigator::{OrbitRequest, YawBehaviour};
use omni_control::params::{HOME_ALT, MIS_TAKEOFF_ALT, SYS_FAILURE_EN};
use omni_control::{Command, CommandResult, FlightController, Mode};
use omni_model::sensing::{Fault, Fix};

use crate::geo::Origin;
use crate::identity::mode_from_px4;
use crate::snapshot::{Snapshot, Vitals};
use crate::streams;
use crate::text::{command_ack, statustext};
use crate::{Gateway, Request};

use CommandResult::{Accepted, Denied};

/// A command as received: its id, params 1-7, and COMMAND_INT's integer
/// position (x, y as 1e-7 degree, z) when it came as one.
#[derive(Debug, Clone, Copy)]
pub struct Cmd {
    /// Which command.
    pub id: MavCmd,
    /// param1..param7 (COMMAND_INT: x, y as floats in 5, 6).
    pub p: [f32; 7],
    /// COMMAND_INT's x, y, z.
    pub int_pos: Option<(i32, i32, f32)>,
    /// COMMAND_INT's frame (COMMAND_LONG: none; its altitudes are AMSL).
    pub frame: Option<MavFrame>,
    /// The sender (system, component): the ack's target.
    pub from: (u8, u8),
}

/// What a command comes to.
enum Outcome {
    /// A result (ACCEPTED, DENIED, TEMPORARILY_REJECTED).
    Result(CommandResult),
    /// MAV_RESULT_UNSUPPORTED, without a text.
    Unsupported,
    /// Answered later by the shell.
    Deferred,
    /// MAV_RESULT_CANCELLED, with the reason.
    Cancelled(String),
}

impl From<CommandResult> for Outcome {
    fn from(r: CommandResult) -> Self {
        Outcome::Result(r)
    }
}

impl Gateway {
    /// One command on a link: its COMMAND_ACK and what follows it.
    pub(crate) fn command<const N: usize>(
        &mut self,
        link: usize,
        c: &Cmd,
        fc: &mut FlightController<N>,
        v: &Vitals<N>,
    ) -> Vec<MavMessage> {
        use MavCmd::*;
        let mut extra = Vec::new();
        let outcome = match c.id {
            MAV_CMD_COMPONENT_ARM_DISARM => arm_disarm(&c.p, fc).into(),
            MAV_CMD_NAV_TAKEOFF => takeoff(&c.p, fc, &mut extra).into(),
            MAV_CMD_NAV_LAND => fc.command(Command::Land).into(),
            MAV_CMD_MISSION_START => {
                self.mission.restarted();
                fc.command(Command::StartMission).into()
            }
            MAV_CMD_NAV_RETURN_TO_LAUNCH => fc.command(Command::ReturnToLaunch).into(),
            MAV_CMD_DO_SET_MODE => set_mode(&c.p, fc).into(),
            MAV_CMD_DO_REPOSITION => reposition(c, fc).into(),
            MAV_CMD_SET_MESSAGE_INTERVAL => self.message_interval(link, &c.p).into(),
            MAV_CMD_REQUEST_MESSAGE => {
                let snap = self.snapshot(fc, v);
                match message_id(c.p[0]).and_then(|id| streams::build(id, &snap)) {
                    Some(m) => {
                        extra = m;
                        Accepted.into()
                    }
                    None => Denied(format!("message {} not available", c.p[0])).into(),
                }
            }
            MAV_CMD_GET_HOME_POSITION => self.send(HOME_POSITION_DATA::ID, fc, v, &mut extra),
            MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES => {
                self.send(AUTOPILOT_VERSION_DATA::ID, fc, v, &mut extra)
            }
            MAV_CMD_INJECT_FAILURE => self.inject_failure(&c.p, fc),
            MAV_CMD_REQUEST_PROTOCOL_VERSION => {
                self.send(PROTOCOL_VERSION_DATA::ID, fc, v, &mut extra)
            }
            MAV_CMD_DO_SET_HOME => set_home(c, fc).into(),
            MAV_CMD_DO_CHANGE_SPEED => change_speed(&c.p, fc).into(),
            MAV_CMD_DO_ORBIT => orbit(c, fc).into(),
            MAV_CMD_DO_LAND_START => land_start(fc),
            MAV_CMD_PREFLIGHT_STORAGE => self.storage(link, c, fc),
            _ => Outcome::Unsupported,
        };
        let (result, why) = match outcome {
            Outcome::Deferred => return extra,
            Outcome::Unsupported => (MavResult::MAV_RESULT_UNSUPPORTED, None),
            Outcome::Cancelled(why) => (MavResult::MAV_RESULT_CANCELLED, Some(why)),
            Outcome::Result(Accepted) => (MavResult::MAV_RESULT_ACCEPTED, None),
            Outcome::Result(Denied(why)) => (MavResult::MAV_RESULT_DENIED, Some(why)),
            Outcome::Result(CommandResult::TemporarilyRejected(why)) => {
                (MavResult::MAV_RESULT_TEMPORARILY_REJECTED, Some(why))
            }
        };
        let mut out = vec![command_ack(c.id, result, c.from)];
        out.extend(extra);
        out.extend(why.iter().flat_map(|w| statustext(true, w)));
        out
    }

    /// A message that a command asks for, into `out`.
    fn send<const N: usize>(
        &self,
        id: u32,
        fc: &FlightController<N>,
        v: &Vitals<N>,
        out: &mut Vec<MavMessage>,
    ) -> Outcome {
        out.extend(streams::build(id, &self.snapshot(fc, v)).unwrap_or_default());
        Accepted.into()
    }

    /// MAV_CMD_SET_MESSAGE_INTERVAL: param1 the id, param2 us (0 default, -1 off).
    fn message_interval(&mut self, link: usize, p: &[f32; 7]) -> CommandResult {
        let Some(id) = message_id(p[0]) else {
            return Denied(format!("message id {} is not a whole number", p[0]));
        };
        let us = p[1];
        if !us.is_finite() || (us < 0.0 && us != -1.0) {
            Denied(format!("interval {us} us"))
        } else if self.links[link].streams.set_interval(id, us) {
            Accepted
        } else {
            Denied(format!("message {id} is not streamed by this autopilot"))
        }
    }

    /// MAV_CMD_INJECT_FAILURE, only with SYS_FAILURE_EN (as PX4): a motor
    /// off (1) or on again (0); the GPS (the position fix) or the
    /// magnetometer (the attitude fix, this vehicle's heading source) ok
    /// (0), off (1), stuck (2) or wrong (4), instance 0 or 1. Other units
    /// and types unsupported.
    fn inject_failure<const N: usize>(
        &mut self,
        p: &[f32; 7],
        fc: &mut FlightController<N>,
    ) -> Outcome {
        const UNIT_MOTOR: f32 = 101.0; // FAILURE_UNIT_SYSTEM_MOTOR
        if fc.params().get(SYS_FAILURE_EN) != 1 {
            return Denied("failure injection is off: set SYS_FAILURE_EN 1".into()).into();
        }
        if let Some(fix) = sensor_fix(p[0]) {
            let fault = match p[1] {
                0.0 => Fault::Ok,
                1.0 => Fault::Off,
                2.0 => Fault::Stuck,
                4.0 => Fault::Wrong,
                _ => return Outcome::Unsupported,
            };
            if !(p[2] == 0.0 || p[2] == 1.0) {
                return Denied(format!("sensor instance {}: there is one (0 or 1)", p[2])).into();
            }
            self.requests.push(Request::Sensor { fix, fault });
            return Accepted.into();
        }
        if p[0] != UNIT_MOTOR || !(p[1] == 0.0 || p[1] == 1.0) {
            return Outcome::Unsupported;
        }
        let n = p[2];
        if !(n >= 1.0 && n <= N as f32 && n.fract() == 0.0) {
            return Denied(format!("motor {n}: give one of 1 to {N}")).into();
        }
        let index = n as usize - 1;
        let failed = p[1] == 1.0;
        self.requests.push(Request::Rotor { index, failed });
        if !failed {
            // The motor works again: the controller takes it back.
            return fc.command(Command::RotorRepaired(index)).into();
        }
        Accepted.into()
    }

    /// MAV_CMD_PREFLIGHT_STORAGE: param1 0 read, 1 write, 2 reset; not armed.
    fn storage<const N: usize>(
        &mut self,
        link: usize,
        c: &Cmd,
        fc: &FlightController<N>,
    ) -> Outcome {
        let p = &c.p;
        if fc.armed() {
            // As PX4: not in flight (a reset would change the gains).
            return Denied("parameter storage refused while armed".into()).into();
        }
        if !(p[0] == 0.0 || p[0] == 1.0 || p[0] == 2.0) {
            let why = format!(
                "param1 must be 0 (read), 1 (write) or 2 (reset), got {}",
                p[0]
            );
            return Denied(why).into();
        }
        // The shell owns the file; it answers.
        let action = p[0] as u8;
        self.requests.push(Request::Storage {
            link,
            action,
            to: c.from,
        });
        Outcome::Deferred
    }

    fn snapshot<const N: usize>(&self, fc: &FlightController<N>, v: &Vitals<N>) -> Snapshot<N> {
        Snapshot::capture(fc, v, self.dropped)
    }
}

/// MAV_CMD_COMPONENT_ARM_DISARM: param1 1 arm, 0 disarm; param2 21196 forces.
fn arm_disarm<const N: usize>(p: &[f32; 7], fc: &mut FlightController<N>) -> CommandResult {
    let force = (p[1] - 21196.0).abs() < 0.5;
    if p[0] == 1.0 {
        fc.command(Command::Arm { force })
    } else if p[0] == 0.0 {
        fc.command(Command::Disarm { force })
    } else {
        Denied(format!("param1 must be 0 or 1, got {}", p[0]))
    }
}

/// MAV_CMD_NAV_TAKEOFF: param7 the altitude AMSL (as PX4); NaN: MIS_TAKEOFF_ALT.
/// As PX4's navigator: a target below home + MIS_TAKEOFF_ALT (MAVProxy's
/// `takeoff 3` means 3 m, sent as 3 m AMSL) is raised to that minimum, and
/// a STATUSTEXT says so; a non-finite one is refused.
fn takeoff<const N: usize>(
    p: &[f32; 7],
    fc: &mut FlightController<N>,
    extra: &mut Vec<MavMessage>,
) -> CommandResult {
    if p[6].is_nan() {
        return fc.command(Command::Takeoff { altitude: None });
    }
    if !p[6].is_finite() {
        return Denied(format!("takeoff altitude {} m AMSL is not finite", p[6]));
    }
    let above_home = f64::from(p[6]) - fc.params().get(HOME_ALT) - (-fc.home().z);
    let minimum = fc.params().get(MIS_TAKEOFF_ALT);
    let altitude = if above_home < minimum {
        minimum
    } else {
        above_home
    };
    let result = fc.command(Command::Takeoff {
        altitude: Some(altitude),
    });
    if result == Accepted && above_home < minimum {
        let text = format!("Using minimum takeoff altitude: {minimum:.2} m");
        extra.extend(statustext(false, &text));
    }
    result
}

/// MAV_CMD_DO_SET_MODE: PX4 custom modes (param2 main, param3 sub) only.
fn set_mode<const N: usize>(p: &[f32; 7], fc: &mut FlightController<N>) -> CommandResult {
    let base = p[0] as u32;
    if base & MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED.bits() as u32 == 0 {
        return Denied("only custom (PX4) modes are supported".into());
    }
    match mode_from_px4(p[1] as u32, p[2] as u32) {
        Ok(mode) => fc.command(Command::SetMode(mode)),
        Err(why) => Denied(why),
    }
}

/// MAV_CMD_DO_REPOSITION: to latitude, longitude (deg) and altitude AMSL (m).
/// MAV_CMD_DO_SET_HOME: param1 1 where the vehicle is, else the position
/// of params 5-7 (latitude, longitude, altitude AMSL).
fn set_home<const N: usize>(c: &Cmd, fc: &mut FlightController<N>) -> CommandResult {
    if c.p[0] == 1.0 {
        return fc.command(Command::SetHome(None));
    }
    let (frame, at) = global_position(c);
    match Origin::of(fc.params()).local_in_frame(frame, at, fc.home().z) {
        Ok(at) => fc.command(Command::SetHome(Some(at))),
        Err(e) => Denied(format!("home: {e}")),
    }
}

/// MAV_CMD_DO_CHANGE_SPEED: param2 the ground speed, m/s (-2: back to the
/// default; -1: no change), for the position modes (a mission keeps its own).
fn change_speed<const N: usize>(p: &[f32; 7], fc: &mut FlightController<N>) -> CommandResult {
    let v = p[1];
    if v == -1.0 {
        Accepted
    } else if v == -2.0 {
        fc.command(Command::ChangeSpeed(None))
    } else if v.is_finite() {
        fc.command(Command::ChangeSpeed(Some(f64::from(v))))
    } else {
        Denied(format!("speed {v} is not finite"))
    }
}

/// A message id given as a float parameter: a whole number from 0 (NaN,
/// negative, fractional and too large ones are none).
fn message_id(p: f32) -> Option<u32> {
    ((0.0..=16_777_215.0).contains(&p) && p.fract() == 0.0).then_some(p as u32)
}

/// A command's latitude, longitude (degrees) and altitude (m): params 5-7,
/// or COMMAND_INT's integer position (INT32_MAX in both x and y: none, as
/// NaN in a COMMAND_LONG), and the frame they are in (GLOBAL for
/// COMMAND_LONG).
fn global_position(c: &Cmd) -> (MavFrame, (f64, f64, f64)) {
    let at = match c.int_pos {
        Some((i32::MAX, i32::MAX, z)) => (f64::NAN, f64::NAN, f64::from(z)),
        Some((x, y, z)) => (f64::from(x) * 1e-7, f64::from(y) * 1e-7, f64::from(z)),
        None => (f64::from(c.p[4]), f64::from(c.p[5]), f64::from(c.p[6])),
    };
    (c.frame.unwrap_or(MavFrame::MAV_FRAME_GLOBAL), at)
}

/// MAV_CMD_DO_REPOSITION: to a global position in the command's frame
/// (AMSL, or relative to home); as PX4, a NaN latitude and longitude keep
/// the horizontal position and a NaN altitude the altitude.
fn reposition<const N: usize>(c: &Cmd, fc: &mut FlightController<N>) -> CommandResult {
    let (frame, (lat, lon, alt)) = global_position(c);
    let origin = Origin::of(fc.params());
    let here = fc.estimate().position;
    let z = if alt.is_nan() {
        Ok(here.z)
    } else {
        origin.z_in_frame(frame, alt, fc.home().z)
    };
    let horizontal = if lat.is_nan() && lon.is_nan() {
        Ok(here)
    } else {
        origin.local_in_frame(frame, (lat, lon, 0.0), 0.0)
    };
    match (horizontal, z) {
        (Ok(h), Ok(z)) => fc.command(Command::Reposition {
            position: nalgebra::Vector3::new(h.x, h.y, z),
        }),
        (Err(e), _) | (_, Err(e)) => Denied(format!("reposition: {e}")),
    }
}

/// MAV_CMD_DO_ORBIT: param1 radius (m, signed: positive clockwise), param2
/// tangential speed (m/s), param3 ORBIT_YAW_BEHAVIOUR, params 5-7 the
/// centre (latitude, longitude, altitude AMSL as PX4 reads it); NaN (or
/// INT32_MAX x and y) keeps the orbit's own. param4 (orbits before
/// stopping) is not supported: 0 and NaN (for ever) only.
fn orbit<const N: usize>(c: &Cmd, fc: &mut FlightController<N>) -> CommandResult {
    let given = |v: f32| (!v.is_nan()).then_some(f64::from(v));
    if !(c.p[3].is_nan() || c.p[3] == 0.0) {
        return Denied(format!(
            "orbit: only endless orbits (param4 0), not {} rad",
            c.p[3]
        ));
    }
    let yaw = match given(c.p[2]) {
        None => None,
        Some(v) => {
            match (v.fract() == 0.0 && v >= 0.0).then(|| YawBehaviour::from_mavlink(v as u32)) {
                Some(Some(y)) => Some(y),
                _ => return Denied(format!("orbit: yaw behaviour {v} is not 0 to 4")),
            }
        }
    };
    let (frame, (lat, lon, alt)) = global_position(c);
    let origin = Origin::of(fc.params());
    let centre = if lat.is_nan() && lon.is_nan() {
        None
    } else {
        match origin.local_in_frame(frame, (lat, lon, 0.0), 0.0) {
            Ok(p) => Some(nalgebra::Vector2::new(p.x, p.y)),
            Err(e) => return Denied(format!("orbit centre: {e}")),
        }
    };
    let z = if alt.is_nan() {
        None
    } else {
        // As PX4's orbit: the altitude is AMSL whatever the frame says
        // (MAVSDK sends AMSL in its default frame, GLOBAL_RELATIVE_ALT).
        match origin.z_in_frame(MavFrame::MAV_FRAME_GLOBAL, alt, fc.home().z) {
            Ok(z) => Some(z),
            Err(e) => return Denied(format!("orbit altitude: {e}")),
        }
    };
    fc.command(Command::Orbit(OrbitRequest {
        radius: given(c.p[0]),
        speed: given(c.p[1]),
        yaw,
        centre,
        z,
    }))
}

/// MAV_CMD_DO_LAND_START (MAVProxy's `land`): as PX4, the mission flown
/// from its DO_LAND_START item (the first, when it has several; the
/// command's latitude and longitude are not used to choose); without one,
/// MAV_RESULT_CANCELLED and PX4's "planned mission landing not available".
fn land_start<const N: usize>(fc: &mut FlightController<N>) -> Outcome {
    let at = fc
        .mission_plan()
        .items
        .iter()
        .position(|it| *it == MissionItem::LandStart);
    let Some(i) = at else {
        return Outcome::Cancelled("planned mission landing not available".into());
    };
    match fc.command(Command::SetMissionCurrent(i)) {
        Accepted => fc.command(Command::SetMode(Mode::Mission)).into(),
        refused => refused.into(),
    }
}

/// The fix of a FAILURE_UNIT sensor: GPS (4) the position fix, MAG (2) the
/// attitude fix; None for the others.
fn sensor_fix(unit: f32) -> Option<Fix> {
    const SENSOR_MAG: f32 = 2.0;
    const SENSOR_GPS: f32 = 4.0;
    match unit {
        SENSOR_GPS => Some(Fix::Position),
        SENSOR_MAG => Some(Fix::Attitude),
        _ => None,
    }
}
