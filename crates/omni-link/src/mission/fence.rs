//! The mapping of the other two lists of the mission protocol: the geofence
//! (MISSION_TYPE_FENCE: polygon vertices, param1 the polygon's vertex
//! count, and circles, param1 the radius in m; a return point is kept but
//! not used, as PX4 keeps it) and the rally points (MISSION_TYPE_RALLY:
//! NAV_RALLY_POINT, a position and altitude). Each refusal names the item
//! (0-based) and what is wrong.

use mavlink::common::*;
use nalgebra::{Vector2, Vector3};
use omni_control::geofence::{Fence, Region};
use omni_control::params::Params;

use super::items::{position, what};

/// A refusal: its code and a text naming the item.
pub type Refusal = (MavMissionResult, String);

fn refusal(i: usize, r: MavMissionResult) -> Refusal {
    (r, format!("item {i}: bad {} ({r:?})", what(r)))
}

/// An item's horizontal position, NED x, y, m (its altitude is not used,
/// but must be a number).
fn point(i: usize, it: &MISSION_ITEM_INT_DATA, params: &Params) -> Result<Vector2<f64>, Refusal> {
    position(it, params, 0.0)
        .map(|p| p.xy())
        .map_err(|r| refusal(i, r))
}

/// The fence's regions for a list of items, or the first refusal.
pub fn fence(items: &[MISSION_ITEM_INT_DATA], params: &Params) -> Result<Fence, Refusal> {
    use MavCmd::*;
    let mut regions = Vec::new();
    let mut i = 0;
    while i < items.len() {
        let it = &items[i];
        let inclusion = matches!(
            it.command,
            MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION | MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION
        );
        let region = match it.command {
            MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
            | MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION => {
                let vertices = polygon(items, i, params)?;
                i += vertices.len();
                Region::Polygon {
                    vertices,
                    inclusion,
                }
            }
            MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION | MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION => {
                i += 1;
                Region::Circle {
                    centre: point(i - 1, it, params)?,
                    radius: f64::from(it.param1),
                    inclusion,
                }
            }
            MAV_CMD_NAV_FENCE_RETURN_POINT => {
                point(i, it, params)?;
                i += 1;
                continue;
            }
            _ => return Err(refusal(i, MavMissionResult::MAV_MISSION_UNSUPPORTED)),
        };
        let first = i - 1;
        regions.push(region.checked().map_err(|e| {
            (
                MavMissionResult::MAV_MISSION_INVALID_PARAM1,
                format!("item {first}: {e}"),
            )
        })?);
    }
    Ok(Fence { regions })
}

/// The vertices of the polygon that starts at item `first`: param1 of
/// them, each of the same command and count.
fn polygon(
    items: &[MISSION_ITEM_INT_DATA],
    first: usize,
    params: &Params,
) -> Result<Vec<Vector2<f64>>, Refusal> {
    let head = &items[first];
    let count = head.param1;
    let bad_count = |i: usize, why: &str| {
        (
            MavMissionResult::MAV_MISSION_INVALID_PARAM1,
            format!("item {i}: polygon vertex count {count}: {why}"),
        )
    };
    if !(count.is_finite() && count.fract() == 0.0 && count >= 3.0) {
        return Err(bad_count(first, "needs a whole number of at least 3"));
    }
    let n = count as usize;
    let Some(group) = items.get(first..first + n) else {
        return Err(bad_count(first, "more than the items that follow"));
    };
    group
        .iter()
        .enumerate()
        .map(|(k, it)| {
            if it.command != head.command || it.param1 != count {
                return Err(bad_count(first + k, "the polygon's vertices disagree"));
            }
            point(first + k, it, params)
        })
        .collect()
}

/// The rally points for a list of items (NED, m; `home_z` is home's NED
/// z for altitudes relative to home), or the first refusal.
pub fn rally(
    items: &[MISSION_ITEM_INT_DATA],
    params: &Params,
    home_z: f64,
) -> Result<Vec<Vector3<f64>>, Refusal> {
    items
        .iter()
        .enumerate()
        .map(|(i, it)| {
            if it.command != MavCmd::MAV_CMD_NAV_RALLY_POINT {
                return Err(refusal(i, MavMissionResult::MAV_MISSION_UNSUPPORTED));
            }
            position(it, params, home_z).map_err(|r| refusal(i, r))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::Origin;

    fn at(command: MavCmd, param1: f32, ned: (f64, f64), params: &Params) -> MISSION_ITEM_INT_DATA {
        let (x, y, _) = Origin::of(params).global(&Vector3::new(ned.0, ned.1, 0.0));
        MISSION_ITEM_INT_DATA {
            command,
            param1,
            x,
            y,
            frame: MavFrame::MAV_FRAME_GLOBAL,
            mission_type: MavMissionType::MAV_MISSION_TYPE_FENCE,
            ..Default::default()
        }
    }

    #[test]
    fn polygons_and_circles_in_the_local_frame_to_a_centimetre() {
        use MavCmd::*;
        let p = Params::default();
        let v = MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION;
        let items = [
            at(v, 3.0, (0.0, 0.0), &p),
            at(v, 3.0, (20.0, 0.0), &p),
            at(v, 3.0, (0.0, 20.0), &p),
            at(MAV_CMD_NAV_FENCE_RETURN_POINT, 0.0, (1.0, 1.0), &p),
            at(MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, 2.5, (5.0, 5.0), &p),
        ];
        let f = fence(&items, &p).expect("accepted");
        let [Region::Polygon {
            vertices,
            inclusion: true,
        }, Region::Circle {
            centre,
            radius,
            inclusion: false,
        }] = &f.regions[..]
        else {
            panic!("{f:?}")
        };
        assert!(
            (vertices[1] - Vector2::new(20.0, 0.0)).norm() < 0.01,
            "{vertices:?}"
        );
        assert!((centre - Vector2::new(5.0, 5.0)).norm() < 0.01 && *radius == 2.5);
    }

    #[test]
    fn malformed_fences_name_the_item() {
        use MavCmd::*;
        use MavMissionResult::*;
        let p = Params::default();
        let v = MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION;
        let short = [at(v, 4.0, (0.0, 0.0), &p), at(v, 4.0, (1.0, 0.0), &p)];
        let two = [at(v, 2.0, (0.0, 0.0), &p), at(v, 2.0, (1.0, 0.0), &p)];
        let mixed = [
            at(v, 3.0, (0.0, 0.0), &p),
            at(v, 3.0, (1.0, 0.0), &p),
            at(v, 4.0, (1.0, 1.0), &p),
        ];
        let nan = [at(
            MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
            f32::NAN,
            (0.0, 0.0),
            &p,
        )];
        let waypoint = [at(MAV_CMD_NAV_WAYPOINT, 0.0, (0.0, 0.0), &p)];
        for (items, code, item) in [
            (&short[..], MAV_MISSION_INVALID_PARAM1, "item 0"),
            (&two[..], MAV_MISSION_INVALID_PARAM1, "item 0"),
            (&mixed[..], MAV_MISSION_INVALID_PARAM1, "item 2"),
            (&nan[..], MAV_MISSION_INVALID_PARAM1, "item 0"),
            (&waypoint[..], MAV_MISSION_UNSUPPORTED, "item 0"),
        ] {
            let (r, why) = fence(items, &p).expect_err("refused");
            assert_eq!(r, code, "{why}");
            assert!(why.starts_with(item), "{why}");
        }
        let mut far = at(v, 3.0, (0.0, 0.0), &p);
        far.x = 91_0000000;
        let (r, _) = fence(&[far.clone(), far.clone(), far], &p).expect_err("refused");
        assert_eq!(r, MAV_MISSION_INVALID_PARAM5_X);
    }

    #[test]
    fn rally_points_are_positions_and_nothing_else() {
        let p = Params::default();
        let mut r = at(MavCmd::MAV_CMD_NAV_RALLY_POINT, 0.0, (30.0, -12.0), &p);
        r.frame = MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT;
        r.z = 4.0;
        let points = rally(&[r.clone()], &p, 0.0).expect("accepted");
        assert!((points[0] - Vector3::new(30.0, -12.0, -4.0)).norm() < 0.01);
        r.command = MavCmd::MAV_CMD_NAV_WAYPOINT;
        assert!(rally(&[r], &p, 0.0).is_err());
    }
}
