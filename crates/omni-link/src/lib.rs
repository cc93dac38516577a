//! omni-link: MAVLink 2 (common dialect) for the octorotor SITL, speaking as
//! PX4 does so that pymavlink, MAVSDK and QGroundControl work unchanged.
//!
//! Pure: the [`Gateway`] turns received messages into flight-controller
//! commands and replies, and produces the periodic telemetry of each link;
//! the shell owns the sockets and the clock (time comes in [`Vitals`]).

// PING, SET_MODE, GET_HOME_POSITION and friends are deprecated in the
// dialect but still sent by the clients we serve.
#![allow(deprecated)]

use mavlink::common::*;
use mavlink::{MAVLinkV2MessageRaw, MavHeader, MavlinkVersion, Message, MessageData};
use nalgebra::{UnitQuaternion, Vector3};
use omni_control::params::{ParamType, Params, SPECS};
use omni_control::setpoint::{Rotation, Setpoint, Translation};
use omni_control::{Command, CommandResult, Event, FlightController, LandedState, Mode};
use omni_model::{RotorVector, Wrench, N_ROTORS, RPM};

pub mod mission;
pub mod signing;

use signing::{Signer, Verdict};

/// Our system id.
pub const SYSTEM_ID: u8 = 1;
/// Our component id (autopilot).
pub const COMPONENT_ID: u8 = 1;

/// What the shell measures besides the controller: sensors and battery.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vitals {
    /// Simulation time, s.
    pub t: f64,
    /// Gyro, body FRD, rad/s.
    pub gyro: Vector3<f64>,
    /// Accelerometer (specific force), body FRD, m/s^2.
    pub accel: Vector3<f64>,
    /// ESC telemetry: rotor speeds, rad/s.
    pub esc: RotorVector,
    /// Battery voltage, V.
    pub voltage: f64,
    /// Battery current, A.
    pub current: f64,
    /// Charge used, mAh.
    pub consumed_mah: f64,
    /// Remaining fraction, 0..1.
    pub remaining: f64,
    /// Share of wall time the loop spent working, 0..1 (SYS_STATUS load).
    pub load: f64,
    /// Ticks whose work (wall time, start to end) took longer than their
    /// slot so far (SYS_STATUS errors_count1).
    pub overruns: u64,
    /// Ticks that ended after their slot of wall time so far, for any
    /// reason (SYS_STATUS errors_count2).
    pub late_ticks: u64,
    /// Longest wall time of one tick's work so far, s (SYS_STATUS errors_count3, in us).
    pub longest_tick: f64,
}

impl Vitals {
    /// A vehicle at rest at time `t`, s: no motion, rotors still, a full
    /// battery (16 V), an idle loop.
    pub fn resting(t: f64) -> Vitals {
        Vitals {
            t,
            gyro: Vector3::zeros(),
            accel: Vector3::zeros(),
            esc: RotorVector::zeros(),
            voltage: 16.0,
            current: 0.0,
            consumed_mah: 0.0,
            remaining: 1.0,
            load: 0.0,
            overruns: 0,
            late_ticks: 0,
            longest_tick: 0.0,
        }
    }
}

/// What the shell must do for a command the gateway accepted or passed on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Request {
    /// MAV_CMD_INJECT_FAILURE on a motor: rotor (0-based) off, or on again.
    Rotor {
        /// Rotor index, 0-based.
        index: usize,
        /// True: stops; false: works again.
        failed: bool,
    },
    /// MAV_CMD_PREFLIGHT_STORAGE for parameters; the shell answers the ack.
    Storage {
        /// Link to answer on.
        link: usize,
        /// 0 read the file, 1 write it, 2 reset to defaults.
        action: u8,
    },
}

/// What one datagram gave.
#[derive(Debug, Clone, Default)]
pub struct Ingested {
    /// Replies for the sender.
    pub replies: Vec<MavMessage>,
    /// At least one frame was valid and (when signing is on) authentic:
    /// the sender may become the link's peer.
    pub authentic: bool,
}

/// Messages that only read; with signing on, these are answered unsigned too.
fn read_only(msg: &MavMessage) -> bool {
    matches!(
        msg,
        MavMessage::HEARTBEAT(_)
            | MavMessage::PING(_)
            | MavMessage::TIMESYNC(_)
            | MavMessage::PARAM_REQUEST_READ(_)
            | MavMessage::PARAM_REQUEST_LIST(_)
            | MavMessage::MISSION_REQUEST_LIST(_)
            | MavMessage::MISSION_REQUEST_INT(_)
            | MavMessage::MISSION_REQUEST(_)
    )
}

/// PX4's custom mode for a mode: main << 16 | sub << 24.
pub fn custom_mode(mode: Mode) -> u32 {
    let (main, sub): (u32, u32) = match mode {
        Mode::Hold => (3, 0),
        Mode::Takeoff => (4, 2),
        Mode::Loiter => (4, 3),
        Mode::Mission => (4, 4),
        Mode::Rtl => (4, 5),
        Mode::Land => (4, 6),
        Mode::Offboard => (6, 0),
    };
    (main << 16) | (sub << 24)
}

/// Our mode for PX4's main and sub mode, or why there is none.
pub fn mode_from_px4(main: u32, sub: u32) -> Result<Mode, String> {
    match (main, sub) {
        (3, _) => Ok(Mode::Hold),
        (4, 2) => Ok(Mode::Takeoff),
        (4, 3) => Ok(Mode::Loiter),
        (4, 4) => Ok(Mode::Mission),
        (4, 5) => Ok(Mode::Rtl),
        (4, 6) => Ok(Mode::Land),
        (6, _) => Ok(Mode::Offboard),
        (1, _) | (2, _) | (5, _) | (7, _) => {
            Err("manual modes need an RC link, which this SITL has not".into())
        }
        _ => Err(format!("no mode main {main} sub {sub}")),
    }
}

/// Messages streamed by default, with their rates (Hz).
const DEFAULT_STREAMS: &[(u32, f64)] = &[
    (HEARTBEAT_DATA::ID, 1.0),
    (SYS_STATUS_DATA::ID, 1.0),
    (EXTENDED_SYS_STATE_DATA::ID, 2.0),
    (ATTITUDE_DATA::ID, 20.0),
    (ATTITUDE_QUATERNION_DATA::ID, 20.0),
    (LOCAL_POSITION_NED_DATA::ID, 20.0),
    (GLOBAL_POSITION_INT_DATA::ID, 10.0),
    (GPS_RAW_INT_DATA::ID, 5.0),
    (HOME_POSITION_DATA::ID, 0.5),
    (HIGHRES_IMU_DATA::ID, 10.0),
    (ODOMETRY_DATA::ID, 10.0),
    (ATTITUDE_TARGET_DATA::ID, 10.0),
    (POSITION_TARGET_LOCAL_NED_DATA::ID, 10.0),
    (ESC_STATUS_DATA::ID, 5.0),
    (ACTUATOR_OUTPUT_STATUS_DATA::ID, 5.0),
    (BATTERY_STATUS_DATA::ID, 1.0),
    (MISSION_CURRENT_DATA::ID, 1.0),
];

#[derive(Debug, Clone, Copy)]
struct Stream {
    id: u32,
    period: f64,
    next: f64,
}

#[derive(Debug, Clone)]
struct LinkState {
    streams: Vec<Stream>,
    params_next: Option<usize>,
    sequence: u8,
    /// When a dropped frame was last told in a STATUSTEXT, s (sim time).
    refusal_told: f64,
}

/// Frames handled per datagram; the rest of a packed datagram is dropped.
pub const FRAMES_PER_DATAGRAM: usize = 8;

/// At most one STATUSTEXT per link this often about dropped frames, s.
const REFUSAL_TELL_S: f64 = 5.0;

impl LinkState {
    fn new() -> LinkState {
        LinkState {
            streams: DEFAULT_STREAMS
                .iter()
                .map(|&(id, hz)| Stream {
                    id,
                    period: 1.0 / hz,
                    next: 0.0,
                })
                .collect(),
            params_next: None,
            sequence: 0,
            refusal_told: f64::NEG_INFINITY,
        }
    }
}

/// Earth radius for the local flat-earth projection, m.
const EARTH_RADIUS: f64 = 6_378_137.0;

/// The MAVLink side of the autopilot, for all links.
pub struct Gateway {
    links: Vec<LinkState>,
    signer: Option<Signer>,
    requests: Vec<Request>,
    /// Frames dropped for want of a valid signature.
    dropped: u64,
    /// Frames dropped for other reasons: ours reflected back (each), and
    /// the rest of a datagram past FRAMES_PER_DATAGRAM (once per datagram).
    dropped_frames: u64,
    translation: Option<(Translation, f64)>,
    rotation: Option<(Rotation, f64)>,
    yaw: Option<(f64, f64)>,
    mission: mission::MissionLink,
}

fn text<const N: usize>(s: &str) -> mavlink::types::CharArray<N> {
    let mut b = [0u8; N];
    for (d, c) in b.iter_mut().zip(s.bytes()) {
        *d = c;
    }
    b.into()
}

/// The value of a stamped setpoint part if it is at most `timeout` s old.
fn fresh<T: Copy>(x: &Option<(T, f64)>, t: f64, timeout: f64) -> Option<T> {
    x.filter(|(_, at)| t - at <= timeout).map(|(v, _)| v)
}

/// SET_ATTITUDE_TARGET's extension field thrust_body (float[3] at byte 39),
/// which this dialect version does not decode; MAVLink 2 trims trailing
/// zero bytes, so missing bytes read as 0.
pub fn thrust_body(payload: &[u8]) -> [f32; 3] {
    std::array::from_fn(|k| {
        let mut b = [0u8; 4];
        for (j, x) in b.iter_mut().enumerate() {
            *x = payload.get(39 + 4 * k + j).copied().unwrap_or(0);
        }
        f32::from_le_bytes(b)
    })
}

fn finite(v: &[f32]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl Gateway {
    /// A gateway for `links` links, each with the default streams.
    pub fn new(links: usize) -> Gateway {
        Gateway {
            links: (0..links).map(|_| LinkState::new()).collect(),
            signer: None,
            requests: Vec::new(),
            dropped: 0,
            dropped_frames: 0,
            translation: None,
            rotation: None,
            yaw: None,
            mission: mission::MissionLink::default(),
        }
    }

    /// Requires MAVLink 2 signing with this key for everything that changes
    /// state, and signs what we send.
    pub fn require_signing(&mut self, key: [u8; 32]) {
        self.signer = Some(Signer::new(key, 0));
    }

    /// Frames dropped so far because they were unsigned, forged or replayed.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Frames dropped so far for other reasons: each with our own id
    /// (reflected back), and once per datagram the rest beyond
    /// [`FRAMES_PER_DATAGRAM`].
    pub fn dropped_frames(&self) -> u64 {
        self.dropped_frames
    }

    /// What the shell must do, in the order asked.
    pub fn take_requests(&mut self) -> Vec<Request> {
        std::mem::take(&mut self.requests)
    }

    /// One message as a MAVLink 2 frame for a link (signed when signing is
    /// on); `unix_us` is the wall clock, for the signature's timestamp.
    pub fn encode(&mut self, link: usize, msg: &MavMessage, unix_us: u64) -> Vec<u8> {
        let Some(state) = self.links.get_mut(link) else {
            return Vec::new();
        };
        let header = MavHeader {
            system_id: SYSTEM_ID,
            component_id: COMPONENT_ID,
            sequence: state.sequence,
        };
        state.sequence = state.sequence.wrapping_add(1);
        let mut raw = MAVLinkV2MessageRaw::new();
        match self.signer.as_mut() {
            Some(signer) => {
                raw.serialize_message_for_signing(header, msg);
                signer.sign(&mut raw, signing::timestamp(unix_us));
            }
            None => raw.serialize_message(header, msg),
        }
        raw.raw_bytes().to_vec()
    }

    /// Handles one received datagram: every valid MAVLink 2 frame in it
    /// (junk, bad CRCs and unknown ids skipped). With signing on, frames
    /// that are not authentic are dropped unless they only read.
    pub fn ingest(
        &mut self,
        link: usize,
        datagram: &[u8],
        unix_us: u64,
        fc: &mut FlightController,
        v: &Vitals,
    ) -> Ingested {
        let mut out = Ingested::default();
        if link >= self.links.len() {
            return out;
        }
        let mut reader = mavlink::peek_reader::PeekReader::new(datagram);
        let mut frames = 0;
        while let Ok(raw) = mavlink::read_v2_raw_message::<MavMessage, _>(&mut reader) {
            frames += 1;
            if frames > FRAMES_PER_DATAGRAM {
                // Clients send one frame per datagram; a datagram packed
                // with thousands must not buy thousands of replies (nor
                // their parsing): the rest is dropped, counted once.
                self.dropped_frames += 1;
                break;
            }
            if raw.system_id() == SYSTEM_ID && raw.component_id() == COMPONENT_ID {
                // Our own frames reflected back (signed by us, so they would
                // verify): never a command, never a sign of a live link.
                self.dropped_frames += 1;
                continue;
            }
            let verdict = self.signer.as_mut().map_or(Verdict::Authentic, |s| {
                s.verify(&raw, signing::timestamp(unix_us))
            });
            let Ok(msg) = MavMessage::parse(MavlinkVersion::V2, raw.message_id(), raw.payload())
            else {
                continue;
            };
            if verdict == Verdict::Authentic {
                out.authentic = true;
                // A ground station's authentic message keeps the link alive.
                fc.command(Command::LinkAlive);
            } else if !read_only(&msg) {
                self.dropped += 1;
                let state = &mut self.links[link];
                if v.t - state.refusal_told >= REFUSAL_TELL_S {
                    state.refusal_told = v.t;
                    out.replies.push(statustext(
                        true,
                        &format!("{:?} {} dropped: signing", verdict, msg.message_name()),
                    ));
                }
                continue;
            }
            let header = MavHeader {
                system_id: raw.system_id(),
                component_id: raw.component_id(),
                sequence: raw.sequence(),
            };
            let replies = self.on_message(link, &header, &msg, raw.payload(), fc, v);
            out.replies.extend(replies);
        }
        out
    }

    /// Home and NED origin (lat, lon in degrees, alt AMSL in m) from parameters.
    fn origin(p: &Params) -> (f64, f64, f64) {
        (
            p.value("HOME_LAT") * 1e-7,
            p.value("HOME_LON") * 1e-7,
            p.value("HOME_ALT"),
        )
    }

    /// Local NED (m) to (lat 1e7 deg, lon 1e7 deg, alt mm AMSL).
    fn global(p: &Params, ned: &Vector3<f64>) -> (i32, i32, i32) {
        let (lat0, lon0, alt0) = Gateway::origin(p);
        let lat = lat0 + (ned.x / EARTH_RADIUS).to_degrees();
        let lon = lon0 + (ned.y / (EARTH_RADIUS * lat0.to_radians().cos())).to_degrees();
        (
            (lat * 1e7).round() as i32,
            (lon * 1e7).round() as i32,
            ((alt0 - ned.z) * 1000.0).round() as i32,
        )
    }

    /// (lat deg, lon deg, alt AMSL m) to local NED, m.
    pub fn local(p: &Params, lat: f64, lon: f64, alt: f64) -> Vector3<f64> {
        let (lat0, lon0, alt0) = Gateway::origin(p);
        Vector3::new(
            (lat - lat0).to_radians() * EARTH_RADIUS,
            (lon - lon0).to_radians() * EARTH_RADIUS * lat0.to_radians().cos(),
            alt0 - alt,
        )
    }

    /// Handles one received message; returns the replies for that link.
    /// `payload` is the message's raw payload (for extension fields).
    fn on_message(
        &mut self,
        link: usize,
        _from: &MavHeader,
        msg: &MavMessage,
        payload: &[u8],
        fc: &mut FlightController,
        v: &Vitals,
    ) -> Vec<MavMessage> {
        let for_us = |sys: u8, comp: u8| {
            (sys == SYSTEM_ID || sys == 0) && (comp == COMPONENT_ID || comp == 0)
        };
        match msg {
            MavMessage::COMMAND_LONG(c) if for_us(c.target_system, c.target_component) => {
                let p = [
                    c.param1, c.param2, c.param3, c.param4, c.param5, c.param6, c.param7,
                ];
                self.command(link, c.command, p, None, fc, v)
            }
            MavMessage::COMMAND_INT(c) if for_us(c.target_system, c.target_component) => {
                let p = [
                    c.param1, c.param2, c.param3, c.param4, c.x as f32, c.y as f32, c.z,
                ];
                self.command(link, c.command, p, Some((c.x, c.y, c.z)), fc, v)
            }
            MavMessage::SET_MODE(m) if m.target_system == SYSTEM_ID || m.target_system == 0 => {
                let (main, sub) = ((m.custom_mode >> 16) & 0xff, (m.custom_mode >> 24) & 0xff);
                match mode_from_px4(main, sub) {
                    Ok(mode) => {
                        fc.command(Command::SetMode(mode));
                    }
                    Err(why) => return vec![statustext(true, &format!("mode refused: {why}"))],
                }
                vec![]
            }
            MavMessage::PARAM_REQUEST_LIST(m) if for_us(m.target_system, m.target_component) => {
                self.links[link].params_next = Some(0);
                vec![]
            }
            MavMessage::PARAM_REQUEST_READ(m) if for_us(m.target_system, m.target_component) => {
                let index = if m.param_index >= 0 {
                    Some(m.param_index as usize).filter(|&i| i < SPECS.len())
                } else {
                    m.param_id
                        .to_str()
                        .ok()
                        .and_then(|n| Params::index(n.trim_end_matches('\0')))
                };
                index
                    .map(|i| vec![param_value(fc.params(), i)])
                    .unwrap_or_default()
            }
            MavMessage::PARAM_SET(m) if for_us(m.target_system, m.target_component) => {
                let name = m
                    .param_id
                    .to_str()
                    .unwrap_or("")
                    .trim_end_matches('\0')
                    .to_string();
                let Some(i) = Params::index(&name) else {
                    return vec![statustext(true, &format!("no parameter {name}"))];
                };
                let value = match SPECS[i].ty {
                    ParamType::Int => f64::from(m.param_value.to_bits() as i32),
                    ParamType::Float => f64::from(m.param_value),
                };
                let mut out = Vec::new();
                if let Err(e) = fc.set_param(&name, value) {
                    out.push(statustext(true, &format!("parameter refused: {e}")));
                }
                // Echo the stored value: changed, or unchanged when refused.
                out.push(param_value(fc.params(), i));
                out
            }
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(m)
                if for_us(m.target_system, m.target_component) =>
            {
                if !matches!(m.coordinate_frame, MavFrame::MAV_FRAME_LOCAL_NED) {
                    return vec![statustext(
                        true,
                        "position target refused: only MAV_FRAME_LOCAL_NED",
                    )];
                }
                self.position_target(
                    m.type_mask,
                    [m.x, m.y, m.z],
                    [m.vx, m.vy, m.vz],
                    [m.afx, m.afy, m.afz],
                    m.yaw,
                    fc,
                    v,
                )
            }
            MavMessage::SET_POSITION_TARGET_GLOBAL_INT(m)
                if for_us(m.target_system, m.target_component) =>
            {
                let ned = Gateway::local(
                    fc.params(),
                    f64::from(m.lat_int) * 1e-7,
                    f64::from(m.lon_int) * 1e-7,
                    f64::from(m.alt),
                );
                let alt_rel = matches!(
                    m.coordinate_frame,
                    MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
                        | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT
                );
                let z = if alt_rel {
                    fc.home().z - f64::from(m.alt)
                } else {
                    ned.z
                };
                let p = [ned.x as f32, ned.y as f32, z as f32];
                self.position_target(
                    m.type_mask,
                    p,
                    [m.vx, m.vy, m.vz],
                    [m.afx, m.afy, m.afz],
                    m.yaw,
                    fc,
                    v,
                )
            }
            MavMessage::SET_ATTITUDE_TARGET(m) if for_us(m.target_system, m.target_component) => {
                self.attitude_target(m, thrust_body(payload), fc, v)
            }
            MavMessage::SET_ACTUATOR_CONTROL_TARGET(m)
                if for_us(m.target_system, m.target_component) =>
            {
                if m.group_mlx != 0
                    || !finite(&m.controls)
                    || m.controls[..6].iter().any(|c| c.abs() > 1.0)
                {
                    return vec![statustext(
                        true,
                        "actuator control refused: group 0, values in -1..1",
                    )];
                }
                let (tmax, fmax) = (
                    fc.params().value("OFF_T_MAX"),
                    fc.params().value("OFF_F_MAX"),
                );
                let c = m.controls.map(f64::from);
                let w = Wrench::new(
                    c[3] * fmax,
                    c[4] * fmax,
                    c[5] * fmax,
                    c[0] * tmax,
                    c[1] * tmax,
                    c[2] * tmax,
                );
                self.offboard(fc, Setpoint::Wrench(w))
            }
            MavMessage::MISSION_COUNT(m) if for_us(m.target_system, m.target_component) => {
                self.mission_count(link, m.count, fc, v)
            }
            MavMessage::MISSION_ITEM_INT(m) if for_us(m.target_system, m.target_component) => {
                self.mission_item(link, m, fc)
            }
            MavMessage::MISSION_REQUEST_LIST(m) if for_us(m.target_system, m.target_component) => {
                vec![MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                    count: self.mission.items.len() as u16,
                    target_system: _from.system_id,
                    target_component: _from.component_id,
                })]
            }
            MavMessage::MISSION_REQUEST_INT(m) if for_us(m.target_system, m.target_component) => {
                match self.mission.items.get(usize::from(m.seq)) {
                    Some(it) => vec![MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
                        target_system: _from.system_id,
                        target_component: _from.component_id,
                        ..it.clone()
                    })],
                    None => vec![mission::ack(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE)],
                }
            }
            MavMessage::MISSION_REQUEST(m) if for_us(m.target_system, m.target_component) => {
                // As PX4: a float request gets a float MISSION_ITEM.
                match self.mission.items.get(usize::from(m.seq)) {
                    Some(it) => vec![MavMessage::MISSION_ITEM(MISSION_ITEM_DATA {
                        param1: it.param1,
                        param2: it.param2,
                        param3: it.param3,
                        param4: it.param4,
                        x: if matches!(it.frame, MavFrame::MAV_FRAME_LOCAL_NED) {
                            it.x as f32 * 1e-4
                        } else {
                            (f64::from(it.x) * 1e-7) as f32
                        },
                        y: if matches!(it.frame, MavFrame::MAV_FRAME_LOCAL_NED) {
                            it.y as f32 * 1e-4
                        } else {
                            (f64::from(it.y) * 1e-7) as f32
                        },
                        z: it.z,
                        seq: it.seq,
                        command: it.command,
                        target_system: _from.system_id,
                        target_component: _from.component_id,
                        frame: it.frame,
                        current: it.current,
                        autocontinue: it.autocontinue,
                    })],
                    None => vec![mission::ack(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE)],
                }
            }
            MavMessage::MISSION_CLEAR_ALL(m) if for_us(m.target_system, m.target_component) => {
                fc.command(Command::UploadMission(
                    omni_control::mission::MissionPlan::default(),
                ));
                self.mission.items.clear();
                self.mission.reached_told = 0;
                vec![mission::ack(MavMissionResult::MAV_MISSION_ACCEPTED)]
            }
            MavMessage::MISSION_SET_CURRENT(m)
                if m.target_system == SYSTEM_ID || m.target_system == 0 =>
            {
                match fc.command(Command::SetMissionCurrent(usize::from(m.seq))) {
                    CommandResult::Accepted => {
                        vec![MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
                            seq: m.seq,
                        })]
                    }
                    _ => vec![statustext(true, &format!("no mission item {}", m.seq))],
                }
            }
            MavMessage::PING(p) if p.target_system == 0 && p.target_component == 0 => {
                vec![MavMessage::PING(PING_DATA {
                    time_usec: p.time_usec,
                    seq: p.seq,
                    target_system: _from.system_id,
                    target_component: _from.component_id,
                })]
            }
            MavMessage::TIMESYNC(t) if t.tc1 == 0 => {
                vec![MavMessage::TIMESYNC(TIMESYNC_DATA {
                    tc1: (v.t * 1e9) as i64,
                    ts1: t.ts1,
                })]
            }
            _ => vec![],
        }
    }

    fn offboard(&mut self, fc: &mut FlightController, sp: Setpoint) -> Vec<MavMessage> {
        match fc.command(Command::Offboard(sp)) {
            CommandResult::Accepted => vec![],
            CommandResult::Denied(why) | CommandResult::TemporarilyRejected(why) => {
                vec![statustext(true, &format!("setpoint refused: {why}"))]
            }
        }
    }

    /// A fresh translation or rotation, combined with the other part if that
    /// is fresh too (a client may stream both independently).
    fn combine(&mut self, fc: &mut FlightController, t: f64) -> Vec<MavMessage> {
        let timeout = fc.params().value("COM_OF_LOSS_T");
        let translation = fresh(&self.translation, t, timeout).unwrap_or(Translation::Hold);
        // A streamed attitude wins; else the yaw of a position target; else hold.
        let rotation = fresh(&self.rotation, t, timeout)
            .or_else(|| {
                fresh(&self.yaw, t, timeout)
                    .map(|y| Rotation::Attitude(UnitQuaternion::from_euler_angles(0.0, 0.0, y)))
            })
            .unwrap_or(Rotation::Hold);
        self.offboard(
            fc,
            Setpoint::Pose {
                translation,
                rotation,
            },
        )
    }

    #[allow(clippy::too_many_arguments)]
    fn position_target(
        &mut self,
        mask: PositionTargetTypemask,
        p: [f32; 3],
        vel: [f32; 3],
        acc: [f32; 3],
        yaw: f32,
        fc: &mut FlightController,
        v: &Vitals,
    ) -> Vec<MavMessage> {
        use PositionTargetTypemask as M;
        let pos_set = !mask.intersects(
            M::POSITION_TARGET_TYPEMASK_X_IGNORE
                | M::POSITION_TARGET_TYPEMASK_Y_IGNORE
                | M::POSITION_TARGET_TYPEMASK_Z_IGNORE,
        );
        let vel_set = !mask.intersects(
            M::POSITION_TARGET_TYPEMASK_VX_IGNORE
                | M::POSITION_TARGET_TYPEMASK_VY_IGNORE
                | M::POSITION_TARGET_TYPEMASK_VZ_IGNORE,
        );
        let acc_set = !mask.intersects(
            M::POSITION_TARGET_TYPEMASK_AX_IGNORE
                | M::POSITION_TARGET_TYPEMASK_AY_IGNORE
                | M::POSITION_TARGET_TYPEMASK_AZ_IGNORE,
        );
        let yaw_set = !mask.contains(M::POSITION_TARGET_TYPEMASK_YAW_IGNORE);
        let used: Vec<f32> = [(pos_set, p), (vel_set, vel), (acc_set, acc)]
            .iter()
            .filter(|(s, _)| *s)
            .flat_map(|(_, x)| x.to_vec())
            .chain(yaw_set.then_some(yaw))
            .collect();
        if !finite(&used) {
            return vec![statustext(true, "position target refused: not finite")];
        }
        let v3 = |x: [f32; 3]| Vector3::new(f64::from(x[0]), f64::from(x[1]), f64::from(x[2]));
        let translation = if pos_set {
            Translation::Position {
                position: v3(p),
                velocity: if vel_set { v3(vel) } else { Vector3::zeros() },
                acceleration: if acc_set { v3(acc) } else { Vector3::zeros() },
            }
        } else if vel_set {
            Translation::Velocity(v3(vel))
        } else {
            Translation::Hold
        };
        self.translation = Some((translation, v.t));
        if yaw_set {
            self.yaw = Some((f64::from(yaw), v.t));
        }
        self.combine(fc, v.t)
    }

    fn attitude_target(
        &mut self,
        m: &SET_ATTITUDE_TARGET_DATA,
        thrust_body: [f32; 3],
        fc: &mut FlightController,
        v: &Vitals,
    ) -> Vec<MavMessage> {
        use AttitudeTargetTypemask as M;
        let rates_used = !m.type_mask.contains(
            M::ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
                | M::ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
                | M::ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE,
        );
        let att_used = !m
            .type_mask
            .contains(M::ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE);
        let force_used = m
            .type_mask
            .contains(M::ATTITUDE_TARGET_TYPEMASK_THRUST_BODY_SET);
        let rates = [m.body_roll_rate, m.body_pitch_rate, m.body_yaw_rate];
        if (att_used && !finite(&m.q))
            || (rates_used && !att_used && !finite(&rates))
            || (force_used && (!finite(&thrust_body) || thrust_body.iter().any(|f| f.abs() > 1.0)))
        {
            return vec![statustext(
                true,
                "attitude target refused: not finite or out of range",
            )];
        }
        let rotation = if att_used {
            let q = nalgebra::Quaternion::new(
                f64::from(m.q[0]),
                f64::from(m.q[1]),
                f64::from(m.q[2]),
                f64::from(m.q[3]),
            );
            if (q.norm() - 1.0).abs() > 0.05 {
                return vec![statustext(
                    true,
                    "attitude target refused: quaternion not unit",
                )];
            }
            Rotation::Attitude(UnitQuaternion::from_quaternion(q))
        } else if rates_used {
            Rotation::Rates(Vector3::new(
                f64::from(rates[0]),
                f64::from(rates[1]),
                f64::from(rates[2]),
            ))
        } else {
            Rotation::Hold
        };
        self.rotation = Some((rotation, v.t));
        if force_used {
            let fmax = fc.params().value("OFF_F_MAX");
            let f = thrust_body.map(|x| f64::from(x) * fmax);
            self.translation = Some((Translation::BodyForce(Vector3::new(f[0], f[1], f[2])), v.t));
        }
        self.combine(fc, v.t)
    }

    fn command(
        &mut self,
        link: usize,
        cmd: MavCmd,
        p: [f32; 7],
        int_pos: Option<(i32, i32, f32)>,
        fc: &mut FlightController,
        v: &Vitals,
    ) -> Vec<MavMessage> {
        use MavCmd::*;
        let mut out = Vec::new();
        let result = match cmd {
            MAV_CMD_COMPONENT_ARM_DISARM => {
                let force = (p[1] - 21196.0).abs() < 0.5;
                if p[0] == 1.0 {
                    fc.command(Command::Arm { force })
                } else if p[0] == 0.0 {
                    fc.command(Command::Disarm { force })
                } else {
                    CommandResult::Denied(format!("param1 must be 0 or 1, got {}", p[0]))
                }
            }
            MAV_CMD_NAV_TAKEOFF => {
                // param7: takeoff altitude AMSL (as PX4); NaN: MIS_TAKEOFF_ALT.
                let altitude = if p[6].is_nan() {
                    None
                } else {
                    Some(f64::from(p[6]) - fc.params().value("HOME_ALT") - (-fc.home().z))
                };
                match altitude {
                    Some(a) if !(a > 0.0 && a.is_finite()) => CommandResult::Denied(format!(
                        "takeoff altitude {} m AMSL is not above home",
                        p[6]
                    )),
                    _ => fc.command(Command::Takeoff { altitude }),
                }
            }
            MAV_CMD_NAV_LAND => fc.command(Command::Land),
            MAV_CMD_MISSION_START => {
                self.mission.reached_told = 0;
                fc.command(Command::StartMission)
            }
            MAV_CMD_NAV_RETURN_TO_LAUNCH => fc.command(Command::ReturnToLaunch),
            MAV_CMD_DO_SET_MODE => {
                let base = p[0] as u32;
                if base & MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED.bits() as u32 == 0 {
                    CommandResult::Denied("only custom (PX4) modes are supported".into())
                } else {
                    match mode_from_px4(p[1] as u32, p[2] as u32) {
                        Ok(mode) => fc.command(Command::SetMode(mode)),
                        Err(why) => CommandResult::Denied(why),
                    }
                }
            }
            MAV_CMD_DO_REPOSITION => {
                let (lat, lon, alt) = match int_pos {
                    Some((x, y, z)) => (f64::from(x) * 1e-7, f64::from(y) * 1e-7, f64::from(z)),
                    None => (f64::from(p[4]), f64::from(p[5]), f64::from(p[6])),
                };
                if !(lat.is_finite() && lon.is_finite() && alt.is_finite()) {
                    CommandResult::Denied("position is not finite".into())
                } else {
                    fc.command(Command::Reposition {
                        position: Gateway::local(fc.params(), lat, lon, alt),
                    })
                }
            }
            MAV_CMD_SET_MESSAGE_INTERVAL => {
                let (id, us) = (p[0] as u32, p[1]);
                if !us.is_finite() || (us < 0.0 && us != -1.0) {
                    CommandResult::Denied(format!("interval {us} us"))
                } else if self.set_interval(link, id, us) {
                    CommandResult::Accepted
                } else {
                    CommandResult::Denied(format!("message {id} is not streamed by this autopilot"))
                }
            }
            MAV_CMD_REQUEST_MESSAGE => match self.message(p[0] as u32, fc, v) {
                Some(m) => {
                    out.push(m);
                    CommandResult::Accepted
                }
                None => CommandResult::Denied(format!("message {} not available", p[0])),
            },
            MAV_CMD_GET_HOME_POSITION => {
                out.extend(self.message(HOME_POSITION_DATA::ID, fc, v));
                CommandResult::Accepted
            }
            MAV_CMD_INJECT_FAILURE => match self.inject_failure(p, fc) {
                Some(r) => r,
                None => return vec![command_ack(cmd, MavResult::MAV_RESULT_UNSUPPORTED)],
            },
            MAV_CMD_PREFLIGHT_STORAGE => {
                if fc.armed() {
                    // As PX4: not in flight (a reset would change the gains).
                    CommandResult::Denied("parameter storage refused while armed".into())
                } else if p[0] == 0.0 || p[0] == 1.0 || p[0] == 2.0 {
                    // The shell owns the file; it answers.
                    self.requests.push(Request::Storage {
                        link,
                        action: p[0] as u8,
                    });
                    return out;
                } else {
                    CommandResult::Denied(format!(
                        "param1 must be 0 (read), 1 (write) or 2 (reset), got {}",
                        p[0]
                    ))
                }
            }
            MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES => {
                out.extend(self.message(AUTOPILOT_VERSION_DATA::ID, fc, v));
                CommandResult::Accepted
            }
            _ => {
                out.insert(0, command_ack(cmd, MavResult::MAV_RESULT_UNSUPPORTED));
                return out;
            }
        };
        let r = match &result {
            CommandResult::Accepted => MavResult::MAV_RESULT_ACCEPTED,
            CommandResult::Denied(why) => {
                out.push(statustext(true, why));
                MavResult::MAV_RESULT_DENIED
            }
            CommandResult::TemporarilyRejected(why) => {
                out.push(statustext(true, why));
                MavResult::MAV_RESULT_TEMPORARILY_REJECTED
            }
        };
        out.insert(0, command_ack(cmd, r));
        out
    }

    /// MAV_CMD_INJECT_FAILURE: motors only, off (1) or on again (0), as PX4;
    /// None for other units and types (unsupported).
    fn inject_failure(&mut self, p: [f32; 7], fc: &mut FlightController) -> Option<CommandResult> {
        const UNIT_MOTOR: f32 = 101.0; // FAILURE_UNIT_SYSTEM_MOTOR
        if fc.params().value("SYS_FAILURE_EN") != 1.0 {
            return Some(CommandResult::Denied(
                "failure injection is off: set SYS_FAILURE_EN 1".into(),
            ));
        }
        if p[0] != UNIT_MOTOR || !(p[1] == 0.0 || p[1] == 1.0) {
            return None;
        }
        let n = p[2];
        if !(n >= 1.0 && n <= N_ROTORS as f32 && n.fract() == 0.0) {
            return Some(CommandResult::Denied(format!(
                "motor {n}: give one of 1 to {N_ROTORS}"
            )));
        }
        let index = n as usize - 1;
        let failed = p[1] == 1.0;
        self.requests.push(Request::Rotor { index, failed });
        if !failed {
            // The motor works again: the controller takes it back.
            return Some(fc.command(Command::RotorRepaired(index)));
        }
        Some(CommandResult::Accepted)
    }

    fn mission_count(
        &mut self,
        link: usize,
        count: u16,
        fc: &mut FlightController,
        v: &Vitals,
    ) -> Vec<MavMessage> {
        if count == 0 {
            fc.command(Command::UploadMission(
                omni_control::mission::MissionPlan::default(),
            ));
            self.mission.items.clear();
            self.mission.upload = None;
            return vec![mission::ack(MavMissionResult::MAV_MISSION_ACCEPTED)];
        }
        self.mission.upload = Some(mission::Upload {
            link,
            count,
            items: Vec::new(),
            asked: v.t,
            retries: 0,
        });
        vec![mission::request(0)]
    }

    fn mission_item(
        &mut self,
        link: usize,
        it: &MISSION_ITEM_INT_DATA,
        fc: &mut FlightController,
    ) -> Vec<MavMessage> {
        let Some(up) = self.mission.upload.as_mut().filter(|u| u.link == link) else {
            return vec![];
        };
        if usize::from(it.seq) != up.items.len() {
            // Out of order (a retry crossed a reply): ask again for the one we need.
            return vec![mission::request(up.items.len() as u16)];
        }
        up.items.push(it.clone());
        up.retries = 0;
        if up.items.len() < usize::from(up.count) {
            return vec![mission::request(up.items.len() as u16)];
        }
        let items = std::mem::take(&mut up.items);
        self.mission.upload = None;
        let home_z = if fc.armed() {
            fc.home().z
        } else {
            fc.estimate().position.z
        };
        match mission::plan(&items, fc.params(), home_z) {
            Ok(plan) => match fc.command(Command::UploadMission(plan)) {
                CommandResult::Accepted => {
                    self.mission.items = items;
                    self.mission.reached_told = 0;
                    vec![mission::ack(MavMissionResult::MAV_MISSION_ACCEPTED)]
                }
                CommandResult::Denied(why) | CommandResult::TemporarilyRejected(why) => {
                    vec![
                        statustext(true, &format!("mission refused: {why}")),
                        mission::ack(MavMissionResult::MAV_MISSION_INVALID),
                    ]
                }
            },
            Err(result) => vec![
                statustext(true, &format!("mission refused: {result:?}")),
                mission::ack(result),
            ],
        }
    }

    /// Mission progress for every link: MISSION_ITEM_REACHED for each item
    /// reached since the last call, MISSION_CURRENT when it changes.
    pub fn broadcast(&mut self, fc: &FlightController) -> Vec<MavMessage> {
        let p = fc.mission_progress();
        let mut out = Vec::new();
        if p.reached.len() < self.mission.reached_told {
            self.mission.reached_told = 0;
        }
        for &seq in &p.reached[self.mission.reached_told..] {
            out.push(MavMessage::MISSION_ITEM_REACHED(
                MISSION_ITEM_REACHED_DATA { seq: seq as u16 },
            ));
        }
        self.mission.reached_told = p.reached.len();
        let current = p.current as u16;
        if self.mission.current_told != Some(current) && !self.mission.items.is_empty() {
            self.mission.current_told = Some(current);
            out.push(MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
                seq: current,
            }));
        }
        out
    }

    /// Sets a stream's interval: microseconds, 0 default, -1 off.
    fn set_interval(&mut self, link: usize, id: u32, us: f32) -> bool {
        let Some(default) = DEFAULT_STREAMS
            .iter()
            .find(|(i, _)| *i == id)
            .map(|(_, hz)| 1.0 / hz)
        else {
            return false;
        };
        let period = match us {
            x if x < 0.0 => 0.0,
            0.0 => default,
            x => f64::from(x) * 1e-6,
        };
        if let Some(s) = self.links[link].streams.iter_mut().find(|s| s.id == id) {
            s.period = period;
        }
        true
    }

    /// The current rate of a stream on a link, Hz (0 when off).
    pub fn rate(&self, link: usize, id: u32) -> f64 {
        self.links[link]
            .streams
            .iter()
            .find(|s| s.id == id)
            .map_or(0.0, |s| if s.period > 0.0 { 1.0 / s.period } else { 0.0 })
    }

    /// Periodic output of one link at this tick: due streams and a few
    /// parameters of a list transfer in progress.
    pub fn periodic(&mut self, link: usize, fc: &FlightController, v: &Vitals) -> Vec<MavMessage> {
        let mut out = Vec::new();
        let due: Vec<u32> = self.links[link]
            .streams
            .iter_mut()
            .filter(|s| s.period > 0.0 && v.t + 1e-9 >= s.next)
            .map(|s| {
                s.next = if v.t - s.next > s.period {
                    v.t + s.period
                } else {
                    s.next + s.period
                };
                s.id
            })
            .collect();
        for id in due {
            if id == ESC_STATUS_DATA::ID {
                out.extend(esc_status(v));
            } else if let Some(m) = self.message(id, fc, v) {
                out.push(m);
            }
        }
        if let Some(up) = self.mission.upload.as_mut().filter(|u| u.link == link) {
            if v.t - up.asked > mission::RETRY_S {
                up.asked = v.t;
                up.retries += 1;
                if up.retries > mission::RETRIES {
                    self.mission.upload = None;
                    out.push(mission::ack(
                        MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
                    ));
                } else {
                    out.push(mission::request(up.items.len() as u16));
                }
            }
        }
        if let Some(i) = self.links[link].params_next {
            for k in i..(i + 5).min(SPECS.len()) {
                out.push(param_value(fc.params(), k));
            }
            self.links[link].params_next = Some(i + 5).filter(|&n| n < SPECS.len());
        }
        out
    }

    /// One message by id, built from the controller's state.
    pub fn message(&self, id: u32, fc: &FlightController, v: &Vitals) -> Option<MavMessage> {
        let e = fc.estimate();
        let ms = (v.t * 1000.0) as u32;
        let us = (v.t * 1e6) as u64;
        let (roll, pitch, yaw) = e.attitude.euler_angles();
        let q = e.attitude.coords;
        let quat = [q.w as f32, q.x as f32, q.y as f32, q.z as f32];
        let p = fc.params();
        Some(match id {
            HEARTBEAT_DATA::ID => heartbeat(fc),
            SYS_STATUS_DATA::ID => {
                use MavSysStatusSensor as S;
                let present = S::MAV_SYS_STATUS_SENSOR_3D_GYRO
                    | S::MAV_SYS_STATUS_SENSOR_3D_ACCEL
                    | S::MAV_SYS_STATUS_SENSOR_GPS
                    | S::MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
                    | S::MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
                    | S::MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
                    | S::MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
                    | S::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
                    | S::MAV_SYS_STATUS_SENSOR_BATTERY;
                let present = present | S::MAV_SYS_STATUS_PREARM_CHECK;
                let mut health = present;
                if fc.failed_rotors().iter().any(|f| *f) {
                    health.remove(S::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS);
                }
                if fc.armed() || fc.preflight().is_some() {
                    // The prearm bit says whether arming would pass now.
                    health.remove(S::MAV_SYS_STATUS_PREARM_CHECK);
                }
                MavMessage::SYS_STATUS(SYS_STATUS_DATA {
                    onboard_control_sensors_present: present,
                    onboard_control_sensors_enabled: present,
                    onboard_control_sensors_health: health,
                    load: (v.load * 1000.0).round().clamp(0.0, 1000.0) as u16,
                    errors_comm: self.dropped.min(u64::from(u16::MAX)) as u16,
                    errors_count1: v.overruns.min(u64::from(u16::MAX)) as u16,
                    errors_count2: v.late_ticks.min(u64::from(u16::MAX)) as u16,
                    errors_count3: (v.longest_tick * 1e6).round().clamp(0.0, 65535.0) as u16,
                    voltage_battery: (v.voltage * 1000.0) as u16,
                    current_battery: (v.current * 100.0) as i16,
                    battery_remaining: (v.remaining * 100.0).round() as i8,
                    ..Default::default()
                })
            }
            EXTENDED_SYS_STATE_DATA::ID => {
                MavMessage::EXTENDED_SYS_STATE(EXTENDED_SYS_STATE_DATA {
                    vtol_state: MavVtolState::MAV_VTOL_STATE_UNDEFINED,
                    landed_state: match fc.landed_state() {
                        LandedState::OnGround => MavLandedState::MAV_LANDED_STATE_ON_GROUND,
                        LandedState::Takeoff => MavLandedState::MAV_LANDED_STATE_TAKEOFF,
                        LandedState::InAir => MavLandedState::MAV_LANDED_STATE_IN_AIR,
                        LandedState::Landing => MavLandedState::MAV_LANDED_STATE_LANDING,
                    },
                })
            }
            ATTITUDE_DATA::ID => MavMessage::ATTITUDE(ATTITUDE_DATA {
                time_boot_ms: ms,
                roll: roll as f32,
                pitch: pitch as f32,
                yaw: yaw as f32,
                rollspeed: e.rates.x as f32,
                pitchspeed: e.rates.y as f32,
                yawspeed: e.rates.z as f32,
            }),
            ATTITUDE_QUATERNION_DATA::ID => {
                MavMessage::ATTITUDE_QUATERNION(ATTITUDE_QUATERNION_DATA {
                    time_boot_ms: ms,
                    q1: quat[0],
                    q2: quat[1],
                    q3: quat[2],
                    q4: quat[3],
                    rollspeed: e.rates.x as f32,
                    pitchspeed: e.rates.y as f32,
                    yawspeed: e.rates.z as f32,
                })
            }
            LOCAL_POSITION_NED_DATA::ID => {
                MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                    time_boot_ms: ms,
                    x: e.position.x as f32,
                    y: e.position.y as f32,
                    z: e.position.z as f32,
                    vx: e.velocity.x as f32,
                    vy: e.velocity.y as f32,
                    vz: e.velocity.z as f32,
                })
            }
            GLOBAL_POSITION_INT_DATA::ID => {
                let (lat, lon, alt) = Gateway::global(p, &e.position);
                let heading = (yaw.to_degrees().rem_euclid(360.0) * 100.0) as u16;
                MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
                    time_boot_ms: ms,
                    lat,
                    lon,
                    alt,
                    relative_alt: ((fc.home().z - e.position.z) * 1000.0) as i32,
                    vx: (e.velocity.x * 100.0) as i16,
                    vy: (e.velocity.y * 100.0) as i16,
                    vz: (e.velocity.z * 100.0) as i16,
                    hdg: heading,
                })
            }
            GPS_RAW_INT_DATA::ID => {
                let (lat, lon, alt) = Gateway::global(p, &e.position);
                MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
                    time_usec: us,
                    lat,
                    lon,
                    alt,
                    eph: 50,
                    epv: 80,
                    vel: (e.velocity.xy().norm() * 100.0) as u16,
                    cog: (e
                        .velocity
                        .y
                        .atan2(e.velocity.x)
                        .to_degrees()
                        .rem_euclid(360.0)
                        * 100.0) as u16,
                    fix_type: GpsFixType::GPS_FIX_TYPE_3D_FIX,
                    satellites_visible: 16,
                })
            }
            HOME_POSITION_DATA::ID => {
                let h = fc.home();
                let (lat, lon, alt) = Gateway::global(p, &h);
                MavMessage::HOME_POSITION(HOME_POSITION_DATA {
                    latitude: lat,
                    longitude: lon,
                    altitude: alt,
                    x: h.x as f32,
                    y: h.y as f32,
                    z: h.z as f32,
                    q: [1.0, 0.0, 0.0, 0.0],
                    ..Default::default()
                })
            }
            HIGHRES_IMU_DATA::ID => MavMessage::HIGHRES_IMU(HIGHRES_IMU_DATA {
                time_usec: us,
                xacc: v.accel.x as f32,
                yacc: v.accel.y as f32,
                zacc: v.accel.z as f32,
                xgyro: v.gyro.x as f32,
                ygyro: v.gyro.y as f32,
                zgyro: v.gyro.z as f32,
                fields_updated: HighresImuUpdatedFlags::from_bits_truncate(0b11_1111),
                ..Default::default()
            }),
            ODOMETRY_DATA::ID => MavMessage::ODOMETRY(ODOMETRY_DATA {
                time_usec: us,
                x: e.position.x as f32,
                y: e.position.y as f32,
                z: e.position.z as f32,
                q: quat,
                vx: e.velocity.x as f32,
                vy: e.velocity.y as f32,
                vz: e.velocity.z as f32,
                rollspeed: e.rates.x as f32,
                pitchspeed: e.rates.y as f32,
                yawspeed: e.rates.z as f32,
                pose_covariance: [f32::NAN; 21],
                velocity_covariance: [f32::NAN; 21],
                frame_id: MavFrame::MAV_FRAME_LOCAL_NED,
                child_frame_id: MavFrame::MAV_FRAME_LOCAL_NED,
            }),
            ATTITUDE_TARGET_DATA::ID => {
                let (_, a) = fc.references();
                let c = a.attitude.coords;
                MavMessage::ATTITUDE_TARGET(ATTITUDE_TARGET_DATA {
                    time_boot_ms: ms,
                    q: [c.w as f32, c.x as f32, c.y as f32, c.z as f32],
                    body_roll_rate: a.rates.x as f32,
                    body_pitch_rate: a.rates.y as f32,
                    body_yaw_rate: a.rates.z as f32,
                    thrust: (fc.output().demand.fixed_rows::<3>(0).norm() / p.value("OFF_F_MAX"))
                        as f32,
                    type_mask: AttitudeTargetTypemask::empty(),
                })
            }
            POSITION_TARGET_LOCAL_NED_DATA::ID => {
                let (r, _) = fc.references();
                MavMessage::POSITION_TARGET_LOCAL_NED(POSITION_TARGET_LOCAL_NED_DATA {
                    time_boot_ms: ms,
                    x: r.position.x as f32,
                    y: r.position.y as f32,
                    z: r.position.z as f32,
                    vx: r.velocity.x as f32,
                    vy: r.velocity.y as f32,
                    vz: r.velocity.z as f32,
                    afx: r.acceleration.x as f32,
                    afy: r.acceleration.y as f32,
                    afz: r.acceleration.z as f32,
                    type_mask: PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_IGNORE
                        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE,
                    coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
                    ..Default::default()
                })
            }
            ACTUATOR_OUTPUT_STATUS_DATA::ID => {
                let mut actuator = [0.0f32; 32];
                for (i, a) in actuator.iter_mut().take(N_ROTORS).enumerate() {
                    *a = (fc.output().speeds[i] / RPM) as f32;
                }
                MavMessage::ACTUATOR_OUTPUT_STATUS(ACTUATOR_OUTPUT_STATUS_DATA {
                    time_usec: us,
                    active: N_ROTORS as u32,
                    actuator,
                })
            }
            BATTERY_STATUS_DATA::ID => {
                let mut voltages = [u16::MAX; 10];
                voltages[0] = (v.voltage * 1000.0) as u16;
                MavMessage::BATTERY_STATUS(BATTERY_STATUS_DATA {
                    current_consumed: v.consumed_mah as i32,
                    energy_consumed: -1,
                    temperature: i16::MAX,
                    voltages,
                    current_battery: (v.current * 100.0) as i16,
                    id: 0,
                    battery_function: MavBatteryFunction::MAV_BATTERY_FUNCTION_ALL,
                    mavtype: MavBatteryType::MAV_BATTERY_TYPE_LIPO,
                    battery_remaining: (v.remaining * 100.0).round() as i8,
                })
            }
            MISSION_CURRENT_DATA::ID => MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
                seq: fc.mission_progress().current as u16,
            }),
            AUTOPILOT_VERSION_DATA::ID => {
                use MavProtocolCapability as C;
                MavMessage::AUTOPILOT_VERSION(AUTOPILOT_VERSION_DATA {
                    capabilities: C::MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                        | C::MAV_PROTOCOL_CAPABILITY_MISSION_INT
                        | C::MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                        | C::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
                        | C::MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
                        | C::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                        | C::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
                        | C::MAV_PROTOCOL_CAPABILITY_MAVLINK2,
                    uid: 0x6f6d_6e69,
                    flight_sw_version: (1 << 24) | (15 << 16) | 0xff,
                    ..Default::default()
                })
            }
            _ => return None,
        })
    }
}

/// PARAM_VALUE for parameter `i`, integers encoded bytewise as PX4 does.
pub fn param_value(p: &Params, i: usize) -> MavMessage {
    let spec = &SPECS[i];
    let value = p.value(spec.name);
    let (param_value, param_type) = match spec.ty {
        ParamType::Float => (value as f32, MavParamType::MAV_PARAM_TYPE_REAL32),
        ParamType::Int => (
            f32::from_bits(value as i32 as u32),
            MavParamType::MAV_PARAM_TYPE_INT32,
        ),
    };
    MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
        param_value,
        param_count: SPECS.len() as u16,
        param_index: i as u16,
        param_id: text(spec.name),
        param_type,
    })
}

/// HEARTBEAT: octorotor, PX4, armed flag, custom mode.
pub fn heartbeat(fc: &FlightController) -> MavMessage {
    let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        | MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED;
    if fc.armed() {
        base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
    }
    match fc.mode() {
        Mode::Offboard => base |= MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED,
        Mode::Hold => {}
        _ => {
            base |=
                MavModeFlag::MAV_MODE_FLAG_AUTO_ENABLED | MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED
        }
    }
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: custom_mode(fc.mode()),
        mavtype: MavType::MAV_TYPE_OCTOROTOR,
        autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
        base_mode: base,
        system_status: if fc.armed() {
            MavState::MAV_STATE_ACTIVE
        } else {
            MavState::MAV_STATE_STANDBY
        },
        mavlink_version: 3,
    })
}

/// COMMAND_ACK of a command.
pub fn command_ack(command: MavCmd, result: MavResult) -> MavMessage {
    MavMessage::COMMAND_ACK(COMMAND_ACK_DATA { command, result })
}

/// STATUSTEXT (cut to 50 characters).
pub fn statustext(warning: bool, s: &str) -> MavMessage {
    let s: String = s.chars().take(50).collect();
    MavMessage::STATUSTEXT(STATUSTEXT_DATA {
        severity: if warning {
            MavSeverity::MAV_SEVERITY_WARNING
        } else {
            MavSeverity::MAV_SEVERITY_INFO
        },
        text: text(&s),
    })
}

/// STATUSTEXTs for controller events.
pub fn events(evs: &[Event]) -> Vec<MavMessage> {
    evs.iter().map(|e| statustext(e.warning, &e.text)).collect()
}

fn esc_status(v: &Vitals) -> Vec<MavMessage> {
    (0..N_ROTORS / 4)
        .map(|k| {
            let rpm = std::array::from_fn(|i| (v.esc[4 * k + i] / RPM).round() as i32);
            MavMessage::ESC_STATUS(ESC_STATUS_DATA {
                time_usec: (v.t * 1e6) as u64,
                rpm,
                voltage: [v.voltage as f32; 4],
                current: [(v.current / N_ROTORS as f64) as f32; 4],
                index: (4 * k) as u8,
            })
        })
        .collect()
}
