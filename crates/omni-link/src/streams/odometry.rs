//! ODOMETRY: pose and twist of the estimate in local NED (no covariance).

use mavlink::common::*;

use crate::snapshot::Snapshot;

/// ODOMETRY from a snapshot.
pub fn build<const N: usize>(s: &Snapshot<N>) -> MavMessage {
    let e = &s.estimate;
    let q = e.attitude.coords;
    MavMessage::ODOMETRY(ODOMETRY_DATA {
        time_usec: s.us(),
        x: e.position.x as f32,
        y: e.position.y as f32,
        z: e.position.z as f32,
        q: [q.w as f32, q.x as f32, q.y as f32, q.z as f32],
        vx: e.velocity.x as f32,
        vy: e.velocity.y as f32,
        vz: e.velocity.z as f32,
        rollspeed: e.rates.x as f32,
        pitchspeed: e.rates.y as f32,
        yawspeed: e.rates.z as f32,
        pose_covariance: [f32::NAN; 21],
        velocity_covariance: [f32::NAN; 21],
        frame_id: MavFrame::MAV_FRAME_LOCAL_NED,
        child_frame_id: MavFrame::MAV_FRAME_LOCAL_NED,
        ..Default::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_ned_without_covariance() {
        let MavMessage::ODOMETRY(m) = build(&Snapshot::<8>::resting(0.0)) else {
            panic!()
        };
        assert_eq!((m.z, m.q[0]), (-0.25, 1.0));
        assert!(m.pose_covariance[0].is_nan());
        assert_eq!(m.frame_id, MavFrame::MAV_FRAME_LOCAL_NED);
    }
}
