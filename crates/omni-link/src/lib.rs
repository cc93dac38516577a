//! omni-link: MAVLink 2 (common dialect) for the octorotor SITL, speaking as
//! PX4 does so that pymavlink, MAVSDK and QGroundControl work unchanged.
//!
//! Pure: the [`Gateway`] is a thin facade ([`Gateway::ingest`],
//! [`Gateway::periodic`], [`Gateway::encode`]) over one module per concern:
//! framing and signing, identity and modes, commands (one function per
//! MAV_CMD), offboard setpoints, the parameter protocol, the mission
//! protocol, geodesy, and one telemetry builder per message (`streams`).
//! The shell owns the sockets and the clock (time comes in [`Vitals`]).

// PING, SET_MODE, GET_HOME_POSITION and friends are deprecated in the
// dialect but still sent by the clients we serve.
#![allow(deprecated)]

mod commands;
pub mod framing;
pub mod ftp;
pub mod geo;
pub mod identity;
pub mod logs;
pub mod manual;
pub mod mission;
pub mod offboard;
pub mod param;
pub mod signing;
pub mod snapshot;
pub mod streams;
pub mod text;
pub mod unparsed;

use mavlink::common::*;
use mavlink::MavHeader;
use omni_control::{Command, FlightController};

pub use framing::FRAMES_PER_DATAGRAM;
pub use identity::{custom_mode, mode_from_px4, Identity, COMPONENT_ID, SYSTEM_ID};
pub use offboard::thrust_body;
pub use param::param_value;
pub use snapshot::{Snapshot, Vitals};
pub use text::{command_ack, events, statustext};

use commands::Cmd;
use framing::Piece;
use signing::Signer;
use unparsed::Answer;
pub use unparsed::RawAck;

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
    /// MAV_CMD_INJECT_FAILURE on a sensor: a fault into one of its fixes
    /// (`Fault::Ok` repairs it).
    Sensor {
        /// Which fix.
        fix: omni_model::sensing::Fix,
        /// What it does now.
        fault: omni_model::sensing::Fault,
    },
    /// MAV_CMD_PREFLIGHT_STORAGE for parameters; the shell answers the ack.
    Storage {
        /// Link to answer on.
        link: usize,
        /// 0 read the file, 1 write it, 2 reset to defaults.
        action: u8,
        /// The sender (system, component), the ack's target.
        to: (u8, u8),
    },
    /// A log-protocol request; the shell, which holds the logs, answers it.
    Log {
        /// Link to answer on.
        link: usize,
        /// What was asked.
        request: logs::LogRequest,
    },
}

/// What one datagram gave.
#[derive(Debug, Clone, Default)]
pub struct Ingested {
    /// Replies for the sender.
    pub replies: Vec<MavMessage>,
    /// Replies already framed for the link, sent after `replies`: the
    /// COMMAND_ACKs (UNSUPPORTED) of commands the dialect has no name for.
    pub frames: Vec<Vec<u8>>,
    /// At least one frame was valid and (when signing is on) authentic:
    /// the sender may become the link's peer.
    pub authentic: bool,
}

/// At most one STATUSTEXT per link this often about dropped frames, s.
const REFUSAL_TELL_S: f64 = 5.0;

/// One link's state.
#[derive(Debug, Clone)]
struct LinkState {
    streams: streams::Schedule,
    params: param::ListTransfer,
    ftp: ftp::Ftp,
    sequence: u8,
    /// When a dropped frame was last told in a STATUSTEXT, s (sim time).
    refusal_told: f64,
    /// When an unreadable target was last told, s (sim time).
    unreadable_told: f64,
}

impl Default for LinkState {
    fn default() -> Self {
        LinkState {
            streams: streams::Schedule::default(),
            params: param::ListTransfer::default(),
            ftp: ftp::Ftp::default(),
            sequence: 0,
            refusal_told: f64::NEG_INFINITY,
            unreadable_told: f64::NEG_INFINITY,
        }
    }
}

/// The MAVLink side of the autopilot, for all links.
pub struct Gateway {
    /// Our system id.
    id: Identity,
    /// How much later than t = 0 every link's streams start, s.
    phase: f64,
    links: Vec<LinkState>,
    signer: Option<Signer>,
    requests: Vec<Request>,
    /// Frames dropped for want of a valid signature.
    dropped: u64,
    /// Frames dropped for other reasons.
    dropped_frames: u64,
    offboard: offboard::Offboard,
    mission: mission::MissionLink,
    /// The shell's flight logs, for FTP.
    logs: Option<Box<dyn ftp::LogFiles>>,
}

impl Gateway {
    /// A gateway for `links` links, each with the default streams.
    pub fn new(links: usize) -> Gateway {
        Gateway {
            id: Identity::default(),
            phase: 0.0,
            links: vec![LinkState::default(); links],
            signer: None,
            requests: Vec::new(),
            dropped: 0,
            dropped_frames: 0,
            offboard: offboard::Offboard::default(),
            mission: mission::MissionLink::default(),
            logs: None,
        }
    }

    /// Speaks as system `system` (PX4's instance `i` is `i + 1`); 0 is
    /// broadcast, not an id, and is refused.
    pub fn set_system(&mut self, system: u8) -> Result<(), String> {
        if system == 0 {
            return Err("system id 0 is broadcast, not an id".into());
        }
        self.id = Identity { system };
        Ok(())
    }

    /// Every link's streams start `phase` s later than t = 0 (a fleet's
    /// vehicles apart, so that their ticks do not all send at once).
    pub fn set_phase(&mut self, phase: f64) {
        let by = phase - self.phase;
        self.phase = phase;
        for l in &mut self.links {
            l.streams = l.streams.clone().shifted(by);
        }
    }

    /// A new link's state: the default streams at our phase.
    fn fresh(&self) -> LinkState {
        let mut l = LinkState::default();
        l.streams = l.streams.shifted(self.phase);
        l
    }

    /// At least `count` links: new ones with the default streams.
    pub fn ensure_links(&mut self, count: usize) {
        while self.links.len() < count {
            self.links.push(self.fresh());
        }
    }

    /// A link (re)opened for a new peer (a TCP client): its state as new
    /// (the default streams, sequence 0, no transfer under way).
    pub fn reset_link(&mut self, link: usize) {
        self.ensure_links(link + 1);
        self.links[link] = self.fresh();
    }

    /// Makes `link` a viewer feed: it streams what PX4 sends its 3-D
    /// viewer (Hawkeye) and nothing else ([`streams::Schedule::feed`]).
    pub fn feed(&mut self, link: usize) {
        if let Some(l) = self.links.get_mut(link) {
            l.streams = streams::Schedule::feed();
        }
    }

    /// Serves these flight logs under FTP's /logs/.
    pub fn serve_logs(&mut self, logs: Box<dyn ftp::LogFiles>) {
        self.logs = Some(logs);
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
    pub fn encode<M: mavlink::Message>(&mut self, link: usize, msg: &M, unix_us: u64) -> Vec<u8> {
        let Some(state) = self.links.get_mut(link) else {
            return Vec::new();
        };
        let sequence = state.sequence;
        state.sequence = state.sequence.wrapping_add(1);
        framing::encode(msg, self.id, sequence, self.signer.as_mut(), unix_us)
    }

    /// Handles one received datagram: every valid MAVLink 2 frame in it
    /// (junk, bad CRCs and unknown ids skipped). With signing on, frames
    /// that are not authentic are dropped unless they only read.
    pub fn ingest<const N: usize>(
        &mut self,
        link: usize,
        datagram: &[u8],
        unix_us: u64,
        fc: &mut FlightController<N>,
        v: &Vitals<N>,
    ) -> Ingested {
        let mut out = Ingested::default();
        if link >= self.links.len() {
            return out;
        }
        let cut = framing::cut(datagram, self.id, self.signer.as_mut(), unix_us);
        self.dropped_frames += cut.other;
        for piece in cut.pieces {
            match piece {
                Piece::Refused(verdict, name) => {
                    self.dropped += 1;
                    let state = &mut self.links[link];
                    if v.t - state.refusal_told >= REFUSAL_TELL_S {
                        state.refusal_told = v.t;
                        let why = format!("{verdict:?} {name} dropped: signing");
                        out.replies.extend(statustext(true, &why));
                    }
                }
                Piece::Frame(f) => {
                    if f.authentic {
                        out.authentic = true;
                        // A ground station's authentic message keeps the link alive.
                        fc.command(Command::LinkAlive);
                    }
                    let replies = self.dispatch(link, &f.from, &f.msg, &f.payload, fc, v);
                    out.replies.extend(replies);
                }
                Piece::Unparsed(id, payload, from) => {
                    out.authentic = true;
                    fc.command(Command::LinkAlive);
                    match unparsed::answer(self.id, id, &payload, from) {
                        Answer::Ack(ack) => out.frames.push(self.encode(link, &ack, unix_us)),
                        Answer::Text(why) => {
                            let state = &mut self.links[link];
                            if v.t - state.unreadable_told >= unparsed::UNREADABLE_TELL_S {
                                state.unreadable_told = v.t;
                                out.replies.extend(statustext(true, &why));
                            }
                        }
                        Answer::SetMode { base, custom } => {
                            out.replies.extend(set_mode(base, custom, fc))
                        }
                        Answer::Nothing => {}
                    }
                }
            }
        }
        out
    }

    /// One received message to the module that handles it; its replies.
    fn dispatch<const N: usize>(
        &mut self,
        link: usize,
        from: &MavHeader,
        msg: &MavMessage,
        payload: &[u8],
        fc: &mut FlightController<N>,
        v: &Vitals<N>,
    ) -> Vec<MavMessage> {
        use MavMessage as M;
        let t = v.t;
        match msg {
            M::COMMAND_LONG(c) if self.id.for_us(c.target_system, c.target_component) => {
                let p = [
                    c.param1, c.param2, c.param3, c.param4, c.param5, c.param6, c.param7,
                ];
                let cmd = Cmd {
                    id: c.command,
                    p,
                    int_pos: None,
                    frame: None,
                    from: (from.system_id, from.component_id),
                };
                self.command(link, &cmd, fc, v)
            }
            M::COMMAND_INT(c) if self.id.for_us(c.target_system, c.target_component) => {
                let p = [
                    c.param1, c.param2, c.param3, c.param4, c.x as f32, c.y as f32, c.z,
                ];
                let cmd = Cmd {
                    id: c.command,
                    p,
                    int_pos: Some((c.x, c.y, c.z)),
                    frame: Some(c.frame),
                    from: (from.system_id, from.component_id),
                };
                self.command(link, &cmd, fc, v)
            }
            M::SET_MODE(m) if self.id.for_our_system(m.target_system) => {
                set_mode(m.base_mode as u8, m.custom_mode, fc)
            }
            M::PARAM_REQUEST_LIST(m) if self.id.for_us(m.target_system, m.target_component) => {
                self.links[link].params.start();
                vec![]
            }
            M::LOG_REQUEST_LIST(LOG_REQUEST_LIST_DATA {
                target_system: s,
                target_component: c,
                ..
            })
            | M::LOG_REQUEST_DATA(LOG_REQUEST_DATA_DATA {
                target_system: s,
                target_component: c,
                ..
            })
            | M::LOG_ERASE(LOG_ERASE_DATA {
                target_system: s,
                target_component: c,
            })
            | M::LOG_REQUEST_END(LOG_REQUEST_END_DATA {
                target_system: s,
                target_component: c,
            }) if self.id.for_us(*s, *c) => {
                if let Some(request) = logs::request(msg) {
                    self.requests.push(Request::Log { link, request });
                }
                vec![]
            }
            M::MANUAL_CONTROL(m) if self.id.for_our_system(m.target) => {
                use omni_control::{Command, CommandResult as R};
                let why = match manual::sticks(m).map(|s| fc.command(Command::Sticks(s))) {
                    Ok(R::Accepted) => return vec![],
                    Ok(R::Denied(why) | R::TemporarilyRejected(why)) | Err(why) => why,
                };
                self.offboard.refuse(t, "manual control", &why)
            }
            M::FILE_TRANSFER_PROTOCOL(m) if self.id.for_us(m.target_system, m.target_component) => {
                let to = (from.system_id, from.component_id);
                let logs = self.logs.as_deref();
                self.links[link].ftp.handle(m, to, fc.params(), logs)
            }
            M::PARAM_REQUEST_READ(m) if self.id.for_us(m.target_system, m.target_component) => {
                param::read(m, fc.params())
            }
            M::PARAM_SET(m)
                if self.id.for_us(m.target_system, m.target_component) && param::is_hash_set(m) =>
            {
                self.links[link].params.stop();
                vec![]
            }
            M::PARAM_SET(m) if self.id.for_us(m.target_system, m.target_component) => {
                param::set(m, fc)
            }
            M::SET_POSITION_TARGET_LOCAL_NED(m)
                if self.id.for_us(m.target_system, m.target_component) =>
            {
                self.offboard.local(m, fc, t)
            }
            M::SET_POSITION_TARGET_GLOBAL_INT(m)
                if self.id.for_us(m.target_system, m.target_component) =>
            {
                self.offboard.global(m, fc, t)
            }
            M::SET_ATTITUDE_TARGET(m) if self.id.for_us(m.target_system, m.target_component) => {
                self.offboard.attitude(m, payload, fc, t)
            }
            M::SET_ACTUATOR_CONTROL_TARGET(m)
                if self.id.for_us(m.target_system, m.target_component) =>
            {
                self.offboard.actuator_control(m, fc, t)
            }
            _ => self.dispatch_mission(link, from, msg, fc, v),
        }
    }

    /// The mission protocol's messages, PING and TIMESYNC.
    fn dispatch_mission<const N: usize>(
        &mut self,
        link: usize,
        from: &MavHeader,
        msg: &MavMessage,
        fc: &mut FlightController<N>,
        v: &Vitals<N>,
    ) -> Vec<MavMessage> {
        use MavMessage as M;
        let m = &mut self.mission;
        match msg {
            M::MISSION_COUNT(c) if self.id.for_us(c.target_system, c.target_component) => {
                m.count(link, from.into(), (c.count, c.mission_type), fc, v.t)
            }
            M::MISSION_ITEM_INT(it) if self.id.for_us(it.target_system, it.target_component) => {
                m.item(link, it, fc)
            }
            M::MISSION_REQUEST_LIST(r) if self.id.for_us(r.target_system, r.target_component) => {
                m.list(from, r.mission_type)
            }
            M::MISSION_REQUEST_INT(r) if self.id.for_us(r.target_system, r.target_component) => {
                m.get_int(r.seq, from, r.mission_type)
            }
            M::MISSION_REQUEST(r) if self.id.for_us(r.target_system, r.target_component) => {
                m.get_float(r.seq, from, r.mission_type)
            }
            M::MISSION_CLEAR_ALL(c) if self.id.for_us(c.target_system, c.target_component) => {
                m.clear(from.into(), c.mission_type, fc)
            }
            M::MISSION_SET_CURRENT(s) if self.id.for_our_system(s.target_system) => {
                m.set_current(s.seq, fc)
            }
            M::PING(p) if p.target_system == 0 && p.target_component == 0 => {
                vec![M::PING(PING_DATA {
                    time_usec: p.time_usec,
                    seq: p.seq,
                    target_system: from.system_id,
                    target_component: from.component_id,
                })]
            }
            M::TIMESYNC(s) if s.tc1 == 0 => vec![M::TIMESYNC(TIMESYNC_DATA {
                tc1: (v.t * 1e9) as i64,
                ts1: s.ts1,
                ..Default::default()
            })],
            _ => vec![],
        }
    }

    /// Mission progress for every link: MISSION_ITEM_REACHED for each item
    /// reached since the last call, MISSION_CURRENT when it changes.
    pub fn broadcast<const N: usize>(&mut self, fc: &FlightController<N>) -> Vec<MavMessage> {
        self.mission.progress(fc)
    }

    /// The current rate of a stream on a link, Hz (0 when off).
    pub fn rate(&self, link: usize, id: u32) -> f64 {
        self.links.get(link).map_or(0.0, |l| l.streams.rate(id))
    }

    /// Periodic output of one link at this tick: due streams, a mission
    /// upload's retry, and a few parameters of a list transfer in progress.
    pub fn periodic<const N: usize>(
        &mut self,
        link: usize,
        fc: &FlightController<N>,
        v: &Vitals<N>,
    ) -> Vec<MavMessage> {
        let Some(state) = self.links.get_mut(link) else {
            return Vec::new();
        };
        let due = state.streams.due(v.t);
        let mut out = Vec::new();
        if !due.is_empty() {
            let snap = Snapshot::capture(fc, v, self.dropped);
            for id in due {
                out.extend(streams::build(id, &snap).unwrap_or_default());
            }
        }
        out.extend(self.mission.retry(link, v.t));
        out.extend(self.links[link].params.next(fc.params()));
        out
    }
}

/// The legacy SET_MODE: PX4's custom mode in custom_mode, with
/// CUSTOM_MODE_ENABLED in base_mode (a flag the dialect's MavMode cannot
/// hold, so most SET_MODEs arrive unparsed). It has no ack: a refusal is
/// a text.
fn set_mode<const N: usize>(
    base_mode: u8,
    custom_mode: u32,
    fc: &mut FlightController<N>,
) -> Vec<MavMessage> {
    const CUSTOM_MODE_ENABLED: u8 = 1;
    if base_mode & CUSTOM_MODE_ENABLED == 0 {
        return statustext(true, "mode refused: base_mode lacks CUSTOM_MODE_ENABLED");
    }
    let (main, sub) = ((custom_mode >> 16) & 0xff, (custom_mode >> 24) & 0xff);
    let why = match mode_from_px4(main, sub) {
        Ok(mode) => match fc.command(Command::SetMode(mode)) {
            omni_control::CommandResult::Accepted => return vec![],
            omni_control::CommandResult::Denied(why)
            | omni_control::CommandResult::TemporarilyRejected(why) => why,
        },
        Err(why) => why,
    };
    statustext(true, &format!("mode refused: {why}"))
}
