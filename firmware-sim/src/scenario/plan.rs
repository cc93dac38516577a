//! A QGroundControl `.plan` file's mission, read for a headless mission
//! stage: each SimpleItem becomes the MISSION_ITEM_INT that QGroundControl
//! (or `gcs-scripts/mission.py`) would upload, and goes through the
//! gateway's own conversion (`omni_link::mission::items::plan`), so a plan
//! flies headless as it flies over MAVLink.

use mavlink::common::{MavCmd, MavFrame, MavMissionType, MISSION_ITEM_INT_DATA};
use num_traits::FromPrimitive;
use omni_control::mission::MissionPlan;
use omni_control::params::Params;
use serde_json::Value;

/// Frames whose x and y are latitude and longitude (degrees, sent as 1e-7;
/// the `_INT` synonyms are deprecated but still in older plans).
#[allow(deprecated)]
fn global(frame: MavFrame) -> bool {
    use MavFrame::*;
    matches!(
        frame,
        MAV_FRAME_GLOBAL
            | MAV_FRAME_GLOBAL_RELATIVE_ALT
            | MAV_FRAME_GLOBAL_INT
            | MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
            | MAV_FRAME_GLOBAL_TERRAIN_ALT
            | MAV_FRAME_GLOBAL_TERRAIN_ALT_INT
    )
}

/// A parameter: a number, or null (QGC's "unset"), which is NaN.
fn number(v: Option<&Value>) -> Result<f64, String> {
    match v {
        None | Some(Value::Null) => Ok(f64::NAN),
        Some(v) => v.as_f64().ok_or_else(|| format!("{v} is not a number")),
    }
}

/// Item `k` (0-based) of the plan's `mission.items`.
fn item(k: usize, it: &Value) -> Result<MISSION_ITEM_INT_DATA, String> {
    let kind = it.get("type").and_then(Value::as_str).unwrap_or("");
    if kind != "SimpleItem" {
        return Err(format!(
            "a {kind:?} item: only SimpleItem is read (not survey, corridor, ...)"
        ));
    }
    let field = |name: &str| {
        it.get(name)
            .and_then(Value::as_u64)
            .ok_or(format!("no `{name}`"))
    };
    let command = u16::try_from(field("command")?)
        .ok()
        .and_then(MavCmd::from_u16)
        .ok_or("`command` is not a MAV_CMD")?;
    let frame = u8::try_from(field("frame")?)
        .ok()
        .and_then(MavFrame::from_u8)
        .ok_or("`frame` is not a MAV_FRAME")?;
    let params = it
        .get("params")
        .and_then(Value::as_array)
        .ok_or("no `params`")?;
    if params.len() != 7 {
        return Err(format!("`params` holds {} values, not 7", params.len()));
    }
    let p = (0..7)
        .map(|i| number(params.get(i)))
        .collect::<Result<Vec<f64>, _>>()?;
    let scale = if global(frame) {
        1e7
    } else if frame == MavFrame::MAV_FRAME_LOCAL_NED {
        1e4
    } else {
        1.0
    };
    let int = |v: f64| {
        let v = if v.is_nan() { 0.0 } else { (v * scale).round() };
        if (f64::from(i32::MIN)..=f64::from(i32::MAX)).contains(&v) {
            Ok(v as i32)
        } else {
            Err(format!("{v} is out of range"))
        }
    };
    let auto = it
        .get("autoContinue")
        .and_then(Value::as_bool)
        .unwrap_or(true);
    Ok(MISSION_ITEM_INT_DATA {
        param1: p[0] as f32,
        param2: p[1] as f32,
        param3: p[2] as f32,
        param4: p[3] as f32,
        x: int(p[4])?,
        y: int(p[5])?,
        z: if p[6].is_nan() { 0.0 } else { p[6] as f32 },
        seq: u16::try_from(k).map_err(|_| "too many items")?,
        command,
        frame,
        autocontinue: u8::from(auto),
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        ..Default::default()
    })
}

/// The mission of a `.plan` file's text, as the gateway would take it
/// (`home_z`: home's NED z, m); errors name the item (0-based, as its
/// MAVLink `seq`, and as the gateway's refusals do) and what is wrong.
pub fn read(text: &str, params: &Params, home_z: f64) -> Result<MissionPlan, String> {
    let plan: Value = serde_json::from_str(text).map_err(|e| format!("not JSON: {e}"))?;
    let items = plan
        .pointer("/mission/items")
        .and_then(Value::as_array)
        .ok_or("not a QGroundControl plan: no mission.items")?;
    if items.is_empty() {
        return Err("the plan has no mission items".into());
    }
    let raw = items
        .iter()
        .enumerate()
        .map(|(k, it)| item(k, it).map_err(|e| format!("item {k}: {e}")))
        .collect::<Result<Vec<_>, _>>()?;
    omni_link::mission::items::plan(&raw, params, home_z).map_err(|(_, why)| why)
}
