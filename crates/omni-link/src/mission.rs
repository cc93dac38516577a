//! The mission protocol (mission_type 0): upload, download, clear, set
//! current, progress; and the mapping of MISSION_ITEM_INT onto the
//! controller's mission plan. Items are kept as uploaded, so that a download
//! gives back exactly what was sent.

use mavlink::common::*;
use nalgebra::Vector3;
use omni_control::mission::{MissionItem, MissionPlan};
use omni_control::params::Params;

/// Seconds (simulation time) before a missing item is asked for again.
pub const RETRY_S: f64 = 0.5;
/// How often it is asked for before the transfer is given up.
pub const RETRIES: u8 = 5;

/// An upload in progress.
#[derive(Debug, Clone)]
pub struct Upload {
    /// Link it runs on.
    pub link: usize,
    /// Items expected.
    pub count: u16,
    /// Items received, in order.
    pub items: Vec<MISSION_ITEM_INT_DATA>,
    /// When the last request went out, s.
    pub asked: f64,
    /// Requests repeated so far for the current item.
    pub retries: u8,
}

/// The mission's MAVLink side.
#[derive(Debug, Clone, Default)]
pub struct MissionLink {
    /// Items as last accepted.
    pub items: Vec<MISSION_ITEM_INT_DATA>,
    /// Upload in progress.
    pub upload: Option<Upload>,
    /// Items reached already told (index into the controller's list).
    pub reached_told: usize,
    /// Current item last told.
    pub current_told: Option<u16>,
}

/// MISSION_REQUEST_INT for item `seq`.
pub fn request(seq: u16) -> MavMessage {
    MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq,
        target_system: 255,
        target_component: 0,
    })
}

/// MISSION_ACK with a result.
pub fn ack(result: MavMissionResult) -> MavMessage {
    MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: 255,
        target_component: 0,
        mavtype: result,
    })
}

/// One item in the controller's terms, or the MISSION_RESULT that refuses it.
/// `home_z` is home's NED z (m), for altitudes relative to home.
pub fn convert(
    it: &MISSION_ITEM_INT_DATA,
    params: &Params,
    home_z: f64,
) -> Result<MissionItem, MavMissionResult> {
    use MavCmd::*;
    use MavMissionResult::*;
    let finite = |v: f32| v.is_finite();
    let position = || -> Result<Vector3<f64>, MavMissionResult> {
        match it.frame {
            MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT
            | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT => {
                if !finite(it.z) {
                    return Err(MAV_MISSION_INVALID_PARAM7);
                }
                let (lat, lon) = (f64::from(it.x) * 1e-7, f64::from(it.y) * 1e-7);
                let ned = crate::Gateway::local(params, lat, lon, 0.0);
                Ok(Vector3::new(ned.x, ned.y, home_z - f64::from(it.z)))
            }
            MavFrame::MAV_FRAME_LOCAL_NED => {
                if !finite(it.z) {
                    return Err(MAV_MISSION_INVALID_PARAM7);
                }
                Ok(Vector3::new(
                    f64::from(it.x) * 1e-4,
                    f64::from(it.y) * 1e-4,
                    f64::from(it.z),
                ))
            }
            _ => Err(MAV_MISSION_UNSUPPORTED_FRAME),
        }
    };
    let p = [it.param1, it.param2, it.param3, it.param4];
    let item = match it.command {
        MAV_CMD_NAV_WAYPOINT => {
            if !finite(p[0]) || p[0] < 0.0 {
                return Err(MAV_MISSION_INVALID_PARAM1);
            }
            let acceptance = if finite(p[1]) && p[1] > 0.0 {
                f64::from(p[1])
            } else {
                0.3
            };
            let yaw = finite(p[3]).then(|| f64::from(p[3]).to_radians());
            MissionItem::Waypoint {
                position: position()?,
                hold: f64::from(p[0]),
                acceptance,
                yaw,
            }
        }
        MAV_CMD_NAV_TAKEOFF => {
            if !(finite(it.z) && it.z > 0.0) {
                return Err(MAV_MISSION_INVALID_PARAM7);
            }
            MissionItem::Takeoff {
                altitude: f64::from(it.z),
            }
        }
        MAV_CMD_NAV_LAND => MissionItem::Land {
            // A land point with a position is flown to first, as PX4 does.
            at: if it.x != 0 || it.y != 0 {
                Some(position()?)
            } else {
                None
            },
        },
        MAV_CMD_NAV_RETURN_TO_LAUNCH => MissionItem::ReturnToLaunch,
        MAV_CMD_NAV_LOITER_TIME => {
            if !(finite(p[0]) && p[0] >= 0.0) {
                return Err(MAV_MISSION_INVALID_PARAM1);
            }
            MissionItem::LoiterTime {
                seconds: f64::from(p[0]),
            }
        }
        MAV_CMD_DO_CHANGE_SPEED => {
            if !(finite(p[1]) && p[1] > 0.0) {
                return Err(MAV_MISSION_INVALID_PARAM2);
            }
            MissionItem::ChangeSpeed {
                speed: f64::from(p[1]),
            }
        }
        MAV_CMD_CONDITION_YAW => {
            if !finite(p[0]) {
                return Err(MAV_MISSION_INVALID_PARAM1);
            }
            if p[3] != 0.0 {
                // Relative yaw is not supported: say so rather than guess.
                return Err(MAV_MISSION_INVALID_PARAM4);
            }
            MissionItem::Yaw {
                yaw: f64::from(p[0]).to_radians(),
            }
        }
        MAV_CMD_NAV_DELAY if p[0] >= 0.0 && finite(p[0]) => MissionItem::Delay {
            seconds: f64::from(p[0]),
        },
        MAV_CMD_NAV_DELAY => return Err(MAV_MISSION_INVALID_PARAM1),
        MAV_CMD_CONDITION_DELAY => {
            if !(finite(p[0]) && p[0] >= 0.0) {
                return Err(MAV_MISSION_INVALID_PARAM1);
            }
            MissionItem::Delay {
                seconds: f64::from(p[0]),
            }
        }
        MAV_CMD_DO_JUMP => {
            if !(finite(p[0]) && p[0] >= 0.0 && finite(p[1]) && p[1] >= 0.0) {
                return Err(MAV_MISSION_INVALID_PARAM1);
            }
            MissionItem::Jump {
                target: p[0] as usize,
                repeat: p[1] as u32,
            }
        }
        MAV_CMD_USER_1 => {
            if !(finite(p[0]) && finite(p[1]) && finite(p[2])) {
                return Err(MAV_MISSION_INVALID_PARAM1);
            }
            MissionItem::Attitude {
                roll: f64::from(p[0]).to_radians(),
                pitch: f64::from(p[1]).to_radians(),
                yaw: f64::from(p[2]).to_radians(),
            }
        }
        _ => return Err(MAV_MISSION_UNSUPPORTED),
    };
    Ok(item)
}

/// The plan for a list of items, or the first refusal.
pub fn plan(
    items: &[MISSION_ITEM_INT_DATA],
    params: &Params,
    home_z: f64,
) -> Result<MissionPlan, MavMissionResult> {
    let items: Result<Vec<MissionItem>, MavMissionResult> =
        items.iter().map(|it| convert(it, params, home_z)).collect();
    let plan = MissionPlan { items: items? };
    plan.validate()
        .map_err(|_| MavMissionResult::MAV_MISSION_INVALID)?;
    Ok(plan)
}
