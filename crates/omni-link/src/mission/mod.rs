//! The mission protocol (mission_type 0): upload with retries, download
//! (MISSION_ITEM_INT, or float MISSION_ITEM as PX4 answers a plain
//! MISSION_REQUEST), clear, set current, and progress (MISSION_CURRENT,
//! MISSION_ITEM_REACHED). Items are kept as uploaded, so that a download
//! gives back exactly what was sent; [`items`] maps them onto the plan.

pub mod items;

use mavlink::common::*;
use mavlink::MavHeader;
use omni_control::mission::MissionPlan;
use omni_control::{Command, CommandResult, FlightController};

use crate::text::statustext;

/// Seconds (simulation time) before a missing item is asked for again.
pub const RETRY_S: f64 = 0.5;
/// How often it is asked for before the transfer is given up.
pub const RETRIES: u8 = 5;

/// Who a reply goes to: the system and component of the request's sender
/// (as PX4 answers; MAVProxy ignores mission requests addressed to
/// another component).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Peer {
    /// The sender's system id.
    pub system: u8,
    /// The sender's component id.
    pub component: u8,
}

impl From<&MavHeader> for Peer {
    fn from(h: &MavHeader) -> Peer {
        Peer {
            system: h.system_id,
            component: h.component_id,
        }
    }
}

/// MISSION_REQUEST_INT for item `seq`, to `to`.
pub fn request(seq: u16, to: Peer) -> MavMessage {
    MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq,
        target_system: to.system,
        target_component: to.component,
        ..Default::default()
    })
}

/// MISSION_ACK with a result, to `to`.
pub fn ack(result: MavMissionResult, to: Peer) -> MavMessage {
    typed_ack(result, to, MavMissionType::MAV_MISSION_TYPE_MISSION)
}

/// MISSION_ACK with a result for a list of `kind`, to `to`.
fn typed_ack(result: MavMissionResult, to: Peer, kind: MavMissionType) -> MavMessage {
    MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: to.system,
        target_component: to.component,
        mavtype: result,
        mission_type: kind,
        ..Default::default()
    })
}

/// The protocol for the lists other than the mission (geofence, rally
/// points), which this SITL does not keep: an empty list to download,
/// clearing and empty uploads accepted, uploads of items refused; each
/// answer names its list. None for the mission's own messages (and
/// MAV_MISSION_TYPE_ALL, which clears the mission). Without this, an empty
/// fence upload (QGroundControl sends one) cleared the mission.
pub fn other_list(msg: &MavMessage, to: Peer) -> Option<Vec<MavMessage>> {
    use MavMissionType::*;
    let kind = match msg {
        MavMessage::MISSION_COUNT(m) => m.mission_type,
        MavMessage::MISSION_REQUEST_LIST(m) => m.mission_type,
        MavMessage::MISSION_CLEAR_ALL(m) => m.mission_type,
        MavMessage::MISSION_ITEM_INT(m) => m.mission_type,
        MavMessage::MISSION_REQUEST_INT(m) => m.mission_type,
        _ => return None,
    };
    if matches!(kind, MAV_MISSION_TYPE_MISSION | MAV_MISSION_TYPE_ALL) {
        return None;
    }
    let accepted = MavMissionResult::MAV_MISSION_ACCEPTED;
    Some(match msg {
        MavMessage::MISSION_REQUEST_LIST(_) => {
            vec![MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count: 0,
                target_system: to.system,
                target_component: to.component,
                mission_type: kind,
                ..Default::default()
            })]
        }
        MavMessage::MISSION_COUNT(m) if m.count == 0 => vec![typed_ack(accepted, to, kind)],
        MavMessage::MISSION_CLEAR_ALL(_) => vec![typed_ack(accepted, to, kind)],
        MavMessage::MISSION_COUNT(_) => {
            let mut out = statustext(true, &format!("{kind:?} lists are not kept: refused"));
            out.push(typed_ack(
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
                to,
                kind,
            ));
            out
        }
        _ => vec![typed_ack(
            MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
            to,
            kind,
        )],
    })
}

/// An upload in progress.
#[derive(Debug, Clone)]
struct Upload {
    /// Link it runs on.
    link: usize,
    /// Who uploads: every request and the ack go there.
    peer: Peer,
    /// Items expected.
    count: u16,
    /// Items received, in order.
    items: Vec<MISSION_ITEM_INT_DATA>,
    /// When the last request went out, s.
    asked: f64,
    /// Requests repeated so far for the current item.
    retries: u8,
}

/// The mission's MAVLink side.
#[derive(Debug, Clone, Default)]
pub struct MissionLink {
    /// Items as last accepted.
    items: Vec<MISSION_ITEM_INT_DATA>,
    /// Upload in progress.
    upload: Option<Upload>,
    /// How many items reached were told (of the controller's count).
    reached_told: u64,
    /// Current item last told.
    current_told: Option<u16>,
}

impl MissionLink {
    /// The mission was started again: its progress is told from the start.
    pub fn restarted(&mut self) {
        self.reached_told = 0;
    }

    /// MISSION_COUNT: an upload begins (0 clears the mission).
    pub fn count<const N: usize>(
        &mut self,
        link: usize,
        from: Peer,
        count: u16,
        fc: &mut FlightController<N>,
        t: f64,
    ) -> Vec<MavMessage> {
        if count == 0 {
            fc.command(Command::UploadMission(MissionPlan::default()));
            self.items.clear();
            self.upload = None;
            return vec![ack(MavMissionResult::MAV_MISSION_ACCEPTED, from)];
        }
        self.upload = Some(Upload {
            link,
            peer: from,
            count,
            items: Vec::new(),
            asked: t,
            retries: 0,
        });
        vec![request(0, from)]
    }

    /// MISSION_ITEM_INT of an upload on this link: the next request, or
    /// the plan given to the controller and the ack.
    pub fn item<const N: usize>(
        &mut self,
        link: usize,
        it: &MISSION_ITEM_INT_DATA,
        fc: &mut FlightController<N>,
    ) -> Vec<MavMessage> {
        let Some(up) = self.upload.as_mut().filter(|u| u.link == link) else {
            return vec![];
        };
        let peer = up.peer;
        if usize::from(it.seq) != up.items.len() {
            // Out of order (a retry crossed a reply): ask again for the one we need.
            return vec![request(up.items.len() as u16, peer)];
        }
        up.items.push(it.clone());
        up.retries = 0;
        if up.items.len() < usize::from(up.count) {
            return vec![request(up.items.len() as u16, peer)];
        }
        let items = std::mem::take(&mut up.items);
        self.upload = None;
        self.accept(items, peer, fc)
    }

    /// A complete upload: mapped, checked, and given to the controller.
    fn accept<const N: usize>(
        &mut self,
        items: Vec<MISSION_ITEM_INT_DATA>,
        to: Peer,
        fc: &mut FlightController<N>,
    ) -> Vec<MavMessage> {
        let home_z = if fc.armed() {
            fc.home().z
        } else {
            fc.estimate().position.z
        };
        let refused = |why: String, result| {
            let mut out = statustext(true, &format!("mission refused: {why}"));
            out.push(ack(result, to));
            out
        };
        let plan = match items::plan(&items, fc.params(), home_z) {
            Ok(plan) => plan,
            Err((result, why)) => return refused(why, result),
        };
        match fc.command(Command::UploadMission(plan)) {
            CommandResult::Accepted => {
                self.items = items;
                self.reached_told = 0;
                vec![ack(MavMissionResult::MAV_MISSION_ACCEPTED, to)]
            }
            CommandResult::Denied(why) | CommandResult::TemporarilyRejected(why) => {
                refused(why, MavMissionResult::MAV_MISSION_INVALID)
            }
        }
    }

    /// MISSION_REQUEST_LIST: the count, to the sender.
    pub fn list(&self, from: &MavHeader) -> Vec<MavMessage> {
        vec![MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: self.items.len() as u16,
            target_system: from.system_id,
            target_component: from.component_id,
            ..Default::default()
        })]
    }

    /// MISSION_REQUEST_INT: the item as uploaded, to the sender.
    pub fn get_int(&self, seq: u16, from: &MavHeader) -> Vec<MavMessage> {
        match self.items.get(usize::from(seq)) {
            Some(it) => vec![MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
                target_system: from.system_id,
                target_component: from.component_id,
                ..it.clone()
            })],
            None => vec![ack(
                MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
                from.into(),
            )],
        }
    }

    /// MISSION_REQUEST (float): as PX4, a float MISSION_ITEM.
    pub fn get_float(&self, seq: u16, from: &MavHeader) -> Vec<MavMessage> {
        let Some(it) = self.items.get(usize::from(seq)) else {
            return vec![ack(
                MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
                from.into(),
            )];
        };
        let local = matches!(it.frame, MavFrame::MAV_FRAME_LOCAL_NED);
        let coordinate = |v: i32| {
            if local {
                v as f32 * 1e-4
            } else {
                (f64::from(v) * 1e-7) as f32
            }
        };
        vec![MavMessage::MISSION_ITEM(MISSION_ITEM_DATA {
            param1: it.param1,
            param2: it.param2,
            param3: it.param3,
            param4: it.param4,
            x: coordinate(it.x),
            y: coordinate(it.y),
            z: it.z,
            seq: it.seq,
            command: it.command,
            target_system: from.system_id,
            target_component: from.component_id,
            frame: it.frame,
            current: it.current,
            autocontinue: it.autocontinue,
            ..Default::default()
        })]
    }

    /// MISSION_CLEAR_ALL.
    pub fn clear<const N: usize>(
        &mut self,
        from: Peer,
        fc: &mut FlightController<N>,
    ) -> Vec<MavMessage> {
        fc.command(Command::UploadMission(MissionPlan::default()));
        self.items.clear();
        self.reached_told = 0;
        vec![ack(MavMissionResult::MAV_MISSION_ACCEPTED, from)]
    }

    /// MISSION_SET_CURRENT: MISSION_CURRENT when accepted.
    pub fn set_current<const N: usize>(
        &mut self,
        seq: u16,
        fc: &mut FlightController<N>,
    ) -> Vec<MavMessage> {
        match fc.command(Command::SetMissionCurrent(usize::from(seq))) {
            CommandResult::Accepted => {
                vec![MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
                    seq,
                    ..Default::default()
                })]
            }
            _ => statustext(true, &format!("no mission item {seq}")),
        }
    }

    /// An upload on this link that waits too long: the request again, or
    /// after RETRIES the transfer given up.
    pub fn retry(&mut self, link: usize, t: f64) -> Option<MavMessage> {
        let up = self.upload.as_mut().filter(|u| u.link == link)?;
        if t - up.asked <= RETRY_S {
            return None;
        }
        up.asked = t;
        up.retries += 1;
        let peer = up.peer;
        if up.retries > RETRIES {
            self.upload = None;
            return Some(ack(MavMissionResult::MAV_MISSION_OPERATION_CANCELLED, peer));
        }
        Some(request(up.items.len() as u16, peer))
    }

    /// Progress for every link: MISSION_ITEM_REACHED for each item reached
    /// since the last call, MISSION_CURRENT when it changes.
    pub fn progress<const N: usize>(&mut self, fc: &FlightController<N>) -> Vec<MavMessage> {
        let p = fc.mission_progress();
        if p.reached_count < self.reached_told {
            self.reached_told = 0;
        }
        // Those reached since the last call that are still kept.
        let new = (p.reached_count - self.reached_told).min(p.reached.len() as u64) as usize;
        let mut out: Vec<MavMessage> = p
            .reached
            .range(p.reached.len() - new..)
            .map(|&seq| {
                MavMessage::MISSION_ITEM_REACHED(MISSION_ITEM_REACHED_DATA { seq: seq as u16 })
            })
            .collect();
        self.reached_told = p.reached_count;
        let current = p.current as u16;
        if self.current_told != Some(current) && !self.items.is_empty() {
            self.current_told = Some(current);
            out.push(MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
                seq: current,
                ..Default::default()
            }));
        }
        out
    }
}
