//! HIL_STATE_QUATERNION: the whole state in one message, as PX4 feeds its
//! 3-D viewer (Hawkeye): the estimate's attitude (w, x, y, z) and body
//! rates, its position on the globe (1e-7 deg, mm AMSL), NED velocity
//! (cm/s), the accelerometer (body FRD, mg) and the ground speed as both
//! airspeeds (no wind here).

use mavlink::common::*;

use crate::snapshot::Snapshot;

/// Standard gravity, m/s^2 (the unit of mg).
const G: f64 = 9.80665;

/// HIL_STATE_QUATERNION from a snapshot.
pub fn build<const N: usize>(s: &Snapshot<N>) -> MavMessage {
    let e = &s.estimate;
    let (lat, lon, alt) = s.origin.global(&e.position);
    let q = e.attitude.coords; // (x, y, z, w)
    let mg = |a: f64| (a / G * 1000.0).round().clamp(-32768.0, 32767.0) as i16;
    let cm = |v: f64| (v * 100.0).round().clamp(-32768.0, 32767.0) as i16;
    let speed = ((e.velocity.norm() * 100.0).round().min(65535.0)) as u16;
    let acc = s.vitals.accel;
    MavMessage::HIL_STATE_QUATERNION(HIL_STATE_QUATERNION_DATA {
        time_usec: s.us(),
        attitude_quaternion: [q.w as f32, q.x as f32, q.y as f32, q.z as f32],
        rollspeed: e.rates.x as f32,
        pitchspeed: e.rates.y as f32,
        yawspeed: e.rates.z as f32,
        lat,
        lon,
        alt,
        vx: cm(e.velocity.x),
        vy: cm(e.velocity.y),
        vz: cm(e.velocity.z),
        ind_airspeed: speed,
        true_airspeed: speed,
        xacc: mg(acc.x),
        yacc: mg(acc.y),
        zacc: mg(acc.z),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{UnitQuaternion, Vector3};

    #[test]
    fn the_state_in_one_message() {
        let mut s = Snapshot::<8>::resting(2.5);
        s.estimate.position = Vector3::new(0.0, 0.0, -3.25);
        s.estimate.velocity = Vector3::new(3.0, -4.0, 0.0);
        s.estimate.attitude = UnitQuaternion::from_euler_angles(0.0, 0.0, 1.0);
        s.vitals.accel = Vector3::new(0.0, 0.0, -G);
        let MavMessage::HIL_STATE_QUATERNION(m) = build(&s) else {
            panic!()
        };
        assert_eq!(m.time_usec, 2_500_000);
        assert_eq!((m.lat, m.lon, m.alt), (473977420, 85455940, 491250));
        assert_eq!((m.vx, m.vy, m.true_airspeed), (300, -400, 500));
        assert_eq!(m.zacc, -1000);
        let q = m.attitude_quaternion;
        assert!((q[0] - 0.5f32.cos()).abs() < 1e-6 && (q[3] - 0.5f32.sin()).abs() < 1e-6);
    }
}
