//! ATTITUDE_QUATERNION: the estimate's attitude (w, x, y, z) and body rates.

use mavlink::common::*;

use crate::snapshot::Snapshot;

/// ATTITUDE_QUATERNION from a snapshot.
pub fn build<const N: usize>(s: &Snapshot<N>) -> MavMessage {
    let e = &s.estimate;
    let q = e.attitude.coords;
    MavMessage::ATTITUDE_QUATERNION(ATTITUDE_QUATERNION_DATA {
        time_boot_ms: s.ms(),
        q1: q.w as f32,
        q2: q.x as f32,
        q3: q.y as f32,
        q4: q.z as f32,
        rollspeed: e.rates.x as f32,
        pitchspeed: e.rates.y as f32,
        yawspeed: e.rates.z as f32,
        ..Default::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    #[test]
    fn scalar_first() {
        let mut s = Snapshot::<8>::resting(0.0);
        s.estimate.attitude = UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0);
        let MavMessage::ATTITUDE_QUATERNION(m) = build(&s) else {
            panic!()
        };
        assert!(m.q1.abs() < 1e-6 && (m.q2 - 1.0).abs() < 1e-6);
    }
}
