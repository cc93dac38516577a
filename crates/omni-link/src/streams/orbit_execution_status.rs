//! ORBIT_EXECUTION_STATUS: the orbit flown, while in Orbit mode (as PX4
//! sends it; nothing in other modes).

use mavlink::common::*;
use nalgebra::Vector3;

use crate::snapshot::Snapshot;

/// ORBIT_EXECUTION_STATUS from a snapshot: none unless orbiting. The
/// centre in MAV_FRAME_GLOBAL (latitude, longitude 1e-7 degree, altitude
/// AMSL, m), the radius signed as the direction (positive clockwise).
pub fn build<const N: usize>(s: &Snapshot<N>) -> Vec<MavMessage> {
    let Some(o) = s.orbit else { return vec![] };
    let (x, y, mm) = s.origin.global(&Vector3::new(o.centre.x, o.centre.y, o.z));
    vec![MavMessage::ORBIT_EXECUTION_STATUS(
        ORBIT_EXECUTION_STATUS_DATA {
            time_usec: s.us(),
            radius: (o.radius as f32).copysign(o.speed as f32),
            frame: MavFrame::MAV_FRAME_GLOBAL,
            x,
            y,
            z: mm as f32 / 1000.0,
        },
    )]
}

#[cfg(test)]
mod tests {
    use super::*;
    use omni_control::estimator::Estimate;
    use omni_control::navigator::{NavContext, Orbit, OrbitRequest, YawBehaviour};

    #[test]
    fn sent_only_while_orbiting_with_the_signed_radius_and_global_centre() {
        let mut s = Snapshot::<8>::resting(2.0);
        assert!(build(&s).is_empty());
        let e = Estimate::default();
        let c = NavContext {
            reference_position: Vector3::new(0.0, 0.0, -3.0),
            ..NavContext::at_rest(&e)
        };
        let mut o = Orbit::start(&c, YawBehaviour::FrontToCentre);
        let r = OrbitRequest {
            radius: Some(-7.0),
            speed: Some(1.5),
            centre: Some(nalgebra::Vector2::new(100.0, 0.0)),
            z: Some(-10.0),
            ..Default::default()
        };
        o.apply(&r, 1000.0, &c);
        s.orbit = Some(o);
        let [MavMessage::ORBIT_EXECUTION_STATUS(m)] = &build(&s)[..] else {
            panic!()
        };
        assert_eq!(m.radius, -7.0);
        assert_eq!(m.frame, MavFrame::MAV_FRAME_GLOBAL);
        let (lat, lon, _) = s.origin.global(&Vector3::new(100.0, 0.0, 0.0));
        assert_eq!((m.x, m.y), (lat, lon));
        assert!(
            (f64::from(m.z) - (s.origin.alt + 10.0)).abs() < 1e-3,
            "{}",
            m.z
        );
        assert_eq!(m.time_usec, 2_000_000);
    }
}
