//! The mapping of MISSION_ITEM_INT onto the controller's mission plan:
//! frames (global with altitude relative to home or above mean sea level,
//! local NED), commands and their
//! parameters, each refusal as the MAV_MISSION_RESULT that names it.

use mavlink::common::*;
use nalgebra::Vector3;
use omni_control::mission::{MissionItem, MissionPlan};
use omni_control::params::limits::WAYPOINT_ACCEPTANCE;
use omni_control::params::Params;

use crate::geo::{Origin, PositionError};

/// An item's position as local NED (m), by its frame. `home_z` is home's
/// NED z (m), for altitudes relative to home.
pub(crate) fn position(
    it: &MISSION_ITEM_INT_DATA,
    params: &Params,
    home_z: f64,
) -> Result<Vector3<f64>, MavMissionResult> {
    use MavMissionResult::*;
    if it.frame == MavFrame::MAV_FRAME_LOCAL_NED {
        if !it.z.is_finite() {
            return Err(MAV_MISSION_INVALID_PARAM7);
        }
        return Ok(Vector3::new(
            f64::from(it.x) * 1e-4,
            f64::from(it.y) * 1e-4,
            f64::from(it.z),
        ));
    }
    let global = (
        f64::from(it.x) * 1e-7,
        f64::from(it.y) * 1e-7,
        f64::from(it.z),
    );
    // GLOBAL: altitude above mean sea level (MAVProxy's waypoint files,
    // QGC's home item): the local frame's origin is HOME_ALT on the ground.
    Origin::of(params)
        .local_in_frame(it.frame, global, home_z)
        .map_err(|e| match e {
            PositionError::Latitude(_) => MAV_MISSION_INVALID_PARAM5_X,
            PositionError::Longitude(_) => MAV_MISSION_INVALID_PARAM6_Y,
            PositionError::Altitude(_) => MAV_MISSION_INVALID_PARAM7,
            PositionError::Frame(_) => MAV_MISSION_UNSUPPORTED_FRAME,
        })
}

/// A time parameter (param1, s): finite and not negative.
fn seconds(p: f32) -> Result<f64, MavMissionResult> {
    if p.is_finite() && p >= 0.0 {
        Ok(f64::from(p))
    } else {
        Err(MavMissionResult::MAV_MISSION_INVALID_PARAM1)
    }
}

/// NAV_* items: where to fly and how to leave the ground or land.
fn navigation(
    it: &MISSION_ITEM_INT_DATA,
    params: &Params,
    home_z: f64,
) -> Result<MissionItem, MavMissionResult> {
    use MavCmd::*;
    use MavMissionResult::*;
    let p = [it.param1, it.param2, it.param3, it.param4];
    Ok(match it.command {
        MAV_CMD_NAV_WAYPOINT => {
            let hold = seconds(p[0])?;
            let acceptance = if p[1].is_finite() && p[1] > 0.0 {
                f64::from(p[1])
            } else {
                WAYPOINT_ACCEPTANCE
            };
            MissionItem::Waypoint {
                position: position(it, params, home_z)?,
                hold,
                acceptance,
                yaw: p[3].is_finite().then(|| f64::from(p[3]).to_radians()),
            }
        }
        MAV_CMD_NAV_TAKEOFF => {
            if !(it.z.is_finite() && it.z > 0.0) {
                return Err(MAV_MISSION_INVALID_PARAM7);
            }
            MissionItem::Takeoff {
                altitude: f64::from(it.z),
            }
        }
        // A land point with a position is flown to first, as PX4 does.
        MAV_CMD_NAV_LAND => MissionItem::Land {
            at: if it.x != 0 || it.y != 0 {
                Some(position(it, params, home_z)?)
            } else {
                None
            },
        },
        MAV_CMD_NAV_RETURN_TO_LAUNCH => MissionItem::ReturnToLaunch,
        MAV_CMD_NAV_LOITER_TIME => MissionItem::LoiterTime {
            seconds: seconds(p[0])?,
        },
        MAV_CMD_NAV_DELAY => MissionItem::Delay {
            seconds: seconds(p[0])?,
        },
        _ => return Err(MAV_MISSION_UNSUPPORTED),
    })
}

/// DO_* and CONDITION_* items, and the body attitude (MAV_CMD_USER_1).
fn action(it: &MISSION_ITEM_INT_DATA) -> Result<MissionItem, MavMissionResult> {
    use MavCmd::*;
    use MavMissionResult::*;
    let p = [it.param1, it.param2, it.param3, it.param4];
    let finite = |v: f32| v.is_finite();
    Ok(match it.command {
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
        MAV_CMD_DO_LAND_START => MissionItem::LandStart,
        MAV_CMD_CONDITION_DELAY => MissionItem::Delay {
            seconds: seconds(p[0])?,
        },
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
    })
}

/// One item in the controller's terms, or the MISSION_RESULT that refuses it.
/// `home_z` is home's NED z (m), for altitudes relative to home.
pub fn convert(
    it: &MISSION_ITEM_INT_DATA,
    params: &Params,
    home_z: f64,
) -> Result<MissionItem, MavMissionResult> {
    match navigation(it, params, home_z) {
        Err(MavMissionResult::MAV_MISSION_UNSUPPORTED) => action(it),
        other => other,
    }
}

/// What a refusal's code names, for the STATUSTEXT beside it.
pub(crate) fn what(r: MavMissionResult) -> &'static str {
    use MavMissionResult::*;
    match r {
        MAV_MISSION_INVALID_PARAM5_X => "latitude or x",
        MAV_MISSION_INVALID_PARAM6_Y => "longitude or y",
        MAV_MISSION_INVALID_PARAM7 => "altitude",
        MAV_MISSION_UNSUPPORTED_FRAME => "frame",
        MAV_MISSION_UNSUPPORTED => "command",
        _ => "parameter",
    }
}

/// The plan for a list of items, or the first refusal: its code and a text
/// naming the item (0-based) and what is wrong.
pub fn plan(
    items: &[MISSION_ITEM_INT_DATA],
    params: &Params,
    home_z: f64,
) -> Result<MissionPlan, (MavMissionResult, String)> {
    let mut plan = MissionPlan::default();
    for (i, it) in items.iter().enumerate() {
        let item = convert(it, params, home_z)
            .map_err(|r| (r, format!("item {i}: bad {} ({r:?})", what(r))))?;
        plan.items.push(item);
    }
    plan.validate().map_err(|(i, e)| {
        (
            MavMissionResult::MAV_MISSION_INVALID,
            format!("item {i}: {e}"),
        )
    })?;
    Ok(plan)
}
