//! GPS_RAW_INT: a 3-D fix at the estimated position, ground speed and
//! course; no fix (and no satellites) while the position fix is lost.

use mavlink::common::*;

use crate::snapshot::Snapshot;

/// GPS_RAW_INT from a snapshot.
pub fn build<const N: usize>(s: &Snapshot<N>) -> MavMessage {
    let e = &s.estimate;
    let (lat, lon, alt) = s.origin.global(&e.position);
    let course = e
        .velocity
        .y
        .atan2(e.velocity.x)
        .to_degrees()
        .rem_euclid(360.0);
    MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
        time_usec: s.us(),
        lat,
        lon,
        alt,
        eph: 50,
        epv: 80,
        vel: (e.velocity.xy().norm() * 100.0) as u16,
        cog: (course * 100.0) as u16,
        fix_type: if s.position_fix {
            GpsFixType::GPS_FIX_TYPE_3D_FIX
        } else {
            GpsFixType::GPS_FIX_TYPE_NO_FIX
        },
        satellites_visible: if s.position_fix { 16 } else { 0 },
        ..Default::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn speed_and_course_over_ground() {
        let mut s = Snapshot::<8>::resting(0.0);
        s.estimate.velocity = Vector3::new(0.0, -2.0, 1.0);
        let MavMessage::GPS_RAW_INT(m) = build(&s) else {
            panic!()
        };
        assert_eq!((m.vel, m.cog), (200, 27000));
        assert_eq!(m.fix_type, GpsFixType::GPS_FIX_TYPE_3D_FIX);
        s.position_fix = false;
        let MavMessage::GPS_RAW_INT(m) = build(&s) else {
            panic!()
        };
        assert_eq!(
            (m.fix_type, m.satellites_visible),
            (GpsFixType::GPS_FIX_TYPE_NO_FIX, 0)
        );
    }
}
