//! The mission protocol for its three lists (MAV_MISSION_TYPE_MISSION,
//! FENCE and RALLY; every message names its list): upload with retries,
//! download (MISSION_ITEM_INT, or float MISSION_ITEM as PX4 answers a plain
//! MISSION_REQUEST), clear (ALL clears the three), set current, and the
//! mission's progress (MISSION_CURRENT, MISSION_ITEM_REACHED). Items are
//! kept as uploaded, so that a download gives back exactly what was sent;
//! [`items`] maps the mission onto the plan, [`fence`] the other two.

pub mod fence;
pub mod items;

use mavlink::common::*;
use mavlink::MavHeader;
use omni_control::geofence::Fence;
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

/// MISSION_REQUEST_INT for item `seq` of a list of `kind`, to `to`.
pub fn request(seq: u16, to: Peer, kind: MavMissionType) -> MavMessage {
    MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq,
        target_system: to.system,
        target_component: to.component,
        mission_type: kind,
    })
}

/// MISSION_ACK with a result for a list of `kind`, to `to`.
pub fn ack(result: MavMissionResult, to: Peer, kind: MavMissionType) -> MavMessage {
    MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: to.system,
        target_component: to.component,
        mavtype: result,
        mission_type: kind,
        ..Default::default()
    })
}

/// A list's place among the three kept (None for MAV_MISSION_TYPE_ALL).
fn slot(kind: MavMissionType) -> Option<usize> {
    use MavMissionType::*;
    match kind {
        MAV_MISSION_TYPE_MISSION => Some(0),
        MAV_MISSION_TYPE_FENCE => Some(1),
        MAV_MISSION_TYPE_RALLY => Some(2),
        MAV_MISSION_TYPE_ALL => None,
    }
}

/// A list emptied in the controller.
fn cleared<const N: usize>(kind: MavMissionType, fc: &mut FlightController<N>) {
    use MavMissionType::*;
    fc.command(match kind {
        MAV_MISSION_TYPE_FENCE => Command::UploadFence(Fence::default()),
        MAV_MISSION_TYPE_RALLY => Command::UploadRally(Vec::new()),
        _ => Command::UploadMission(MissionPlan::default()),
    });
}

/// An upload in progress.
#[derive(Debug, Clone)]
struct Upload {
    /// Link it runs on.
    link: usize,
    /// Who uploads: every request and the ack go there.
    peer: Peer,
    /// Which list.
    kind: MavMissionType,
    /// Items expected.
    count: u16,
    /// Items received, in order.
    items: Vec<MISSION_ITEM_INT_DATA>,
    /// When the last request went out, s.
    asked: f64,
    /// Requests repeated so far for the current item.
    retries: u8,
}

/// The mission protocol's MAVLink side.
#[derive(Debug, Clone, Default)]
pub struct MissionLink {
    /// Items as last accepted: the mission, the fence, the rally points.
    lists: [Vec<MISSION_ITEM_INT_DATA>; 3],
    /// Upload in progress (one at a time, of any list, as PX4).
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

    /// MISSION_COUNT: an upload of a list begins (0 clears the list).
    pub fn count<const N: usize>(
        &mut self,
        link: usize,
        from: Peer,
        (count, kind): (u16, MavMissionType),
        fc: &mut FlightController<N>,
        t: f64,
    ) -> Vec<MavMessage> {
        let Some(slot) = slot(kind) else {
            return vec![ack(MavMissionResult::MAV_MISSION_UNSUPPORTED, from, kind)];
        };
        if count == 0 {
            cleared(kind, fc);
            self.lists[slot].clear();
            self.upload = None;
            return vec![ack(MavMissionResult::MAV_MISSION_ACCEPTED, from, kind)];
        }
        self.upload = Some(Upload {
            link,
            peer: from,
            kind,
            count,
            items: Vec::new(),
            asked: t,
            retries: 0,
        });
        vec![request(0, from, kind)]
    }

    /// MISSION_ITEM_INT of an upload on this link: the next request, or
    /// the list given to the controller and the ack.
    pub fn item<const N: usize>(
        &mut self,
        link: usize,
        it: &MISSION_ITEM_INT_DATA,
        fc: &mut FlightController<N>,
    ) -> Vec<MavMessage> {
        let Some(up) = self.upload.as_mut().filter(|u| u.link == link) else {
            return vec![];
        };
        let (peer, kind) = (up.peer, up.kind);
        if usize::from(it.seq) != up.items.len() || it.mission_type != kind {
            // Out of order (a retry crossed a reply): ask again for the one we need.
            return vec![request(up.items.len() as u16, peer, kind)];
        }
        up.items.push(it.clone());
        up.retries = 0;
        if up.items.len() < usize::from(up.count) {
            return vec![request(up.items.len() as u16, peer, kind)];
        }
        let items = std::mem::take(&mut up.items);
        self.upload = None;
        self.accept(kind, items, peer, fc)
    }

    /// A complete upload: mapped, checked, and given to the controller.
    fn accept<const N: usize>(
        &mut self,
        kind: MavMissionType,
        items: Vec<MISSION_ITEM_INT_DATA>,
        to: Peer,
        fc: &mut FlightController<N>,
    ) -> Vec<MavMessage> {
        use MavMissionType::*;
        let home_z = if fc.armed() {
            fc.home().z
        } else {
            fc.estimate().position.z
        };
        let name = match kind {
            MAV_MISSION_TYPE_FENCE => "geofence",
            MAV_MISSION_TYPE_RALLY => "rally points",
            _ => "mission",
        };
        let refused = |why: String, result| {
            let mut out = statustext(true, &format!("{name} refused: {why}"));
            out.push(ack(result, to, kind));
            out
        };
        let p = fc.params();
        let command = match kind {
            MAV_MISSION_TYPE_FENCE => fence::fence(&items, p).map(Command::UploadFence),
            MAV_MISSION_TYPE_RALLY => fence::rally(&items, p, home_z).map(Command::UploadRally),
            _ => items::plan(&items, p, home_z).map(Command::UploadMission),
        };
        let command = match command {
            Ok(command) => command,
            Err((result, why)) => return refused(why, result),
        };
        match fc.command(command) {
            CommandResult::Accepted => {
                if kind == MAV_MISSION_TYPE_MISSION {
                    self.reached_told = 0;
                }
                if let Some(slot) = slot(kind) {
                    self.lists[slot] = items;
                }
                vec![ack(MavMissionResult::MAV_MISSION_ACCEPTED, to, kind)]
            }
            CommandResult::Denied(why) | CommandResult::TemporarilyRejected(why) => {
                refused(why, MavMissionResult::MAV_MISSION_INVALID)
            }
        }
    }

    /// The list of `kind` (MAV_MISSION_TYPE_ALL is none).
    fn kept(&self, kind: MavMissionType) -> Result<&[MISSION_ITEM_INT_DATA], MavMissionResult> {
        let i = slot(kind).ok_or(MavMissionResult::MAV_MISSION_UNSUPPORTED)?;
        Ok(&self.lists[i])
    }

    /// MISSION_REQUEST_LIST: the count of the list, to the sender.
    pub fn list(&self, from: &MavHeader, kind: MavMissionType) -> Vec<MavMessage> {
        vec![match self.kept(kind) {
            Ok(items) => MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count: items.len() as u16,
                target_system: from.system_id,
                target_component: from.component_id,
                mission_type: kind,
                ..Default::default()
            }),
            Err(r) => ack(r, from.into(), kind),
        }]
    }

    /// Item `seq` of the list of `kind` as uploaded.
    fn kept_item(
        &self,
        seq: u16,
        kind: MavMissionType,
    ) -> Result<&MISSION_ITEM_INT_DATA, MavMissionResult> {
        self.kept(kind)?
            .get(usize::from(seq))
            .ok_or(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE)
    }

    /// MISSION_REQUEST_INT: the item as uploaded, to the sender.
    pub fn get_int(&self, seq: u16, from: &MavHeader, kind: MavMissionType) -> Vec<MavMessage> {
        vec![match self.kept_item(seq, kind) {
            Ok(it) => MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
                target_system: from.system_id,
                target_component: from.component_id,
                ..it.clone()
            }),
            Err(r) => ack(r, from.into(), kind),
        }]
    }

    /// MISSION_REQUEST (float): as PX4, a float MISSION_ITEM.
    pub fn get_float(&self, seq: u16, from: &MavHeader, kind: MavMissionType) -> Vec<MavMessage> {
        let it = match self.kept_item(seq, kind) {
            Ok(it) => it,
            Err(r) => return vec![ack(r, from.into(), kind)],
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
            mission_type: kind,
        })]
    }

    /// MISSION_CLEAR_ALL of a list (ALL: of the three).
    pub fn clear<const N: usize>(
        &mut self,
        from: Peer,
        kind: MavMissionType,
        fc: &mut FlightController<N>,
    ) -> Vec<MavMessage> {
        use MavMissionType::*;
        for k in [
            MAV_MISSION_TYPE_MISSION,
            MAV_MISSION_TYPE_FENCE,
            MAV_MISSION_TYPE_RALLY,
        ] {
            if kind == k || kind == MAV_MISSION_TYPE_ALL {
                cleared(k, fc);
                if let Some(slot) = slot(k) {
                    self.lists[slot].clear();
                }
            }
        }
        if matches!(kind, MAV_MISSION_TYPE_MISSION | MAV_MISSION_TYPE_ALL) {
            self.reached_told = 0;
        }
        vec![ack(MavMissionResult::MAV_MISSION_ACCEPTED, from, kind)]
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
        let (peer, kind) = (up.peer, up.kind);
        if up.retries > RETRIES {
            self.upload = None;
            let cancelled = MavMissionResult::MAV_MISSION_OPERATION_CANCELLED;
            return Some(ack(cancelled, peer, kind));
        }
        Some(request(up.items.len() as u16, peer, kind))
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
        if self.current_told != Some(current) && !self.lists[0].is_empty() {
            self.current_told = Some(current);
            out.push(MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
                seq: current,
                ..Default::default()
            }));
        }
        out
    }
}
