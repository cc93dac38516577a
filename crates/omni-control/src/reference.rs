//! Reference models: what the tracking loops follow. A step in the setpoint
//! becomes a smooth, critically damped trajectory whose speed and
//! acceleration are limited, so that the stiff tracking loops neither
//! overshoot nor ask the rotors for more than they have.

use nalgebra::{UnitQuaternion, Vector3};

/// Limits and bandwidth of a reference model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shaping {
    /// Natural frequency (critically damped), rad/s.
    pub omega: f64,
    /// Largest rate (m/s or rad/s).
    pub rate_max: f64,
    /// Largest acceleration (m/s^2 or rad/s^2).
    pub accel_max: f64,
}

/// v, shortened to length `max` if longer.
pub fn clamp_norm(v: Vector3<f64>, max: f64) -> Vector3<f64> {
    let n = v.norm();
    if n > max {
        v * (max / n)
    } else {
        v
    }
}

/// Translational reference: position, velocity, acceleration, world NED.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionRef {
    /// m.
    pub position: Vector3<f64>,
    /// m/s.
    pub velocity: Vector3<f64>,
    /// m/s^2.
    pub acceleration: Vector3<f64>,
}

impl PositionRef {
    /// At rest at a position.
    pub fn at(position: Vector3<f64>) -> PositionRef {
        PositionRef {
            position,
            velocity: Vector3::zeros(),
            acceleration: Vector3::zeros(),
        }
    }

    /// One step towards a target moving with velocity `target_vel` (m/s)
    /// and acceleration `target_acc` (m/s^2), both fed forward: a target
    /// that moves within the limits is followed without lag (a circle too).
    pub fn to_position(
        &mut self,
        target: &Vector3<f64>,
        target_vel: &Vector3<f64>,
        target_acc: &Vector3<f64>,
        s: &Shaping,
        dt: f64,
    ) {
        // The PD law written as a velocity loop: a = 2w (v_d - v) + a_t with
        // v_d = v_t + (w/2) e. The approach speed in v_d is capped at
        // sqrt(a |e|), the speed that stops within the error at half of
        // accel_max (the other half lets the velocity loop follow the
        // curve; at the full limit it lags and overshoots by up to 0.46 m):
        // a reference whose acceleration limit binds (a failed rotor's
        // share, a fast cruise) stops at its target instead of swinging
        // past it. The cap binds only beyond |e| = 4 a / w^2 (2.7 m at the
        // defaults); within that the law is the plain PD.
        let e = target - self.position;
        let n = e.norm();
        let approach = (0.5 * s.omega * n).min((s.accel_max * n).sqrt());
        let v_d = target_vel + e * (approach / n.max(1e-12));
        let a = (v_d - self.velocity) * (2.0 * s.omega) + target_acc;
        self.advance(a, s, dt);
    }

    /// One step towards a target velocity.
    pub fn to_velocity(&mut self, target_vel: &Vector3<f64>, s: &Shaping, dt: f64) {
        let a = (target_vel - self.velocity) * (2.0 * s.omega);
        self.advance(a, s, dt);
    }

    fn advance(&mut self, a: Vector3<f64>, s: &Shaping, dt: f64) {
        let a = clamp_norm(a, s.accel_max);
        let v = clamp_norm(self.velocity + a * dt, s.rate_max);
        self.acceleration = (v - self.velocity) / dt.max(1e-9);
        self.position += (self.velocity + v) * (0.5 * dt);
        self.velocity = v;
    }
}

/// Rotational reference: attitude, body rates and angular acceleration (in
/// the reference body frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeRef {
    /// Body FRD to NED.
    pub attitude: UnitQuaternion<f64>,
    /// rad/s.
    pub rates: Vector3<f64>,
    /// rad/s^2.
    pub acceleration: Vector3<f64>,
}

/// Rotation vector (axis * angle, angle in [0, pi]) of q: the shortest way.
pub fn log(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    let c = q.coords;
    let (v, w) = if c.w < 0.0 {
        (-c.xyz(), -c.w)
    } else {
        (c.xyz(), c.w)
    };
    let s = v.norm();
    if s < 1e-12 {
        return v * 2.0;
    }
    v * (2.0 * s.atan2(w) / s)
}

impl AttitudeRef {
    /// At rest at an attitude.
    pub fn at(attitude: UnitQuaternion<f64>) -> AttitudeRef {
        AttitudeRef {
            attitude,
            rates: Vector3::zeros(),
            acceleration: Vector3::zeros(),
        }
    }

    /// One step towards a target attitude, the shortest way.
    pub fn to_attitude(&mut self, target: &UnitQuaternion<f64>, s: &Shaping, dt: f64) {
        self.to_turning(target, &Vector3::zeros(), s, dt);
    }

    /// One step towards a target attitude that turns at `rates` (rad/s,
    /// body), the rates fed forward: no lag once it follows.
    pub fn to_turning(
        &mut self,
        target: &UnitQuaternion<f64>,
        rates: &Vector3<f64>,
        s: &Shaping,
        dt: f64,
    ) {
        // The position reference's law (there: why), in the body frame:
        // a = 2w (w_d - w) with w_d = rates + (w/2) e, the approach rate
        // capped at sqrt(a |e|); within |e| = 4 a / w^2 (2 rad at the
        // defaults) it is the plain PD. Without the cap a turn at a low
        // limit (POSCTL's and OFFBOARD's 3 rad/s^2) went 6 degrees past a
        // 180-degree target and took 2 s more to settle.
        let e = log(&(self.attitude.inverse() * target));
        let n = e.norm();
        let approach = (0.5 * s.omega * n).min((s.accel_max * n).sqrt());
        let w_d = rates + e * (approach / n.max(1e-12));
        let a = (w_d - self.rates) * (2.0 * s.omega);
        self.advance(a, s, dt);
    }

    /// One step towards target body rates.
    pub fn to_rates(&mut self, target: &Vector3<f64>, s: &Shaping, dt: f64) {
        let a = (target - self.rates) * (2.0 * s.omega);
        self.advance(a, s, dt);
    }

    fn advance(&mut self, a: Vector3<f64>, s: &Shaping, dt: f64) {
        let a = clamp_norm(a, s.accel_max);
        let w = clamp_norm(self.rates + a * dt, s.rate_max);
        self.acceleration = (w - self.rates) / dt.max(1e-9);
        self.attitude *= UnitQuaternion::from_scaled_axis((self.rates + w) * (0.5 * dt));
        self.rates = w;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shaping(accel_max: f64) -> Shaping {
        Shaping {
            omega: 3.0,
            rate_max: 3.0,
            accel_max,
        }
    }

    /// Flies a reference from rest at the origin to a target `d` m north;
    /// returns the largest distance it went past the target, m.
    fn overshoot(d: f64, s: &Shaping) -> f64 {
        let (dt, target, z) = (1e-3, Vector3::new(d, 0.0, 0.0), Vector3::zeros());
        let mut r = PositionRef::at(z);
        let mut past: f64 = 0.0;
        for _ in 0..30_000 {
            r.to_position(&target, &z, &z, s, dt);
            past = past.max(r.position.x - d);
        }
        assert!((r.position - target).norm() < 1e-6, "settles at the target");
        past
    }

    #[test]
    fn an_acceleration_limited_reference_stops_at_its_target() {
        // The cap's case: a failed rotor's share, about 1 m/s^2; every
        // distance from inside the linear region (4 a / w^2 = 0.44 m at 1
        // m/s^2) to past the cruise speed's stopping distance (9 m).
        for a in [0.5, 1.0, 2.0] {
            for d in [0.2, 0.5, 1.0, 2.0, 4.0, 8.0, 20.0] {
                let o = overshoot(d, &shaping(a));
                assert!(o < 1e-3, "a {a} m/s^2, {d} m: {o:.4} m past the target");
            }
        }
    }

    #[test]
    fn a_fast_cruise_stops_at_its_target_where_the_plain_pd_overshot() {
        // The defaults (REF_POS_W 3, REF_ACC_MAX 6) at a 10 m/s cruise
        // (DO_CHANGE_SPEED allows 20): the plain PD went 2.06 m past a
        // 20 m step (a model of it in Python, 2026-12-21).
        let s = Shaping {
            rate_max: 10.0,
            ..shaping(6.0)
        };
        let o = overshoot(20.0, &s);
        assert!(o < 1e-3, "{o:.4} m past the target");
    }

    #[test]
    fn a_reference_within_4a_over_w2_of_its_target_is_the_plain_pd() {
        // REF_ACC_MAX 6 at REF_POS_W 3: the cap binds beyond 4 a / w^2 =
        // 2.7 m only; within it the two laws are one.
        let (s, dt) = (shaping(6.0), 1e-3);
        let (target, z) = (Vector3::new(0.6, -0.3, 0.2), Vector3::zeros());
        let (mut r, mut pd) = (PositionRef::at(z), PositionRef::at(z));
        for _ in 0..5000 {
            r.to_position(&target, &z, &z, &s, dt);
            let a = (target - pd.position) * (s.omega * s.omega) - pd.velocity * (2.0 * s.omega);
            pd.advance(a, &s, dt);
            assert!((r.position - pd.position).norm() < 1e-12);
        }
    }

    /// Turns a reference from rest at level to `target`; returns the
    /// largest angle it went past the target (rad: the angle from the
    /// target beyond what is left of a monotonic approach) and the time
    /// it took to come within 1e-3 rad, s.
    fn turn(target: &UnitQuaternion<f64>, s: &Shaping) -> (f64, f64) {
        let dt = 1e-3;
        let mut r = AttitudeRef::at(UnitQuaternion::identity());
        let (mut least, mut past, mut arrived) = (f64::INFINITY, 0.0_f64, f64::NAN);
        for i in 0..20_000 {
            r.to_attitude(target, s, dt);
            let e = r.attitude.angle_to(target);
            past = past.max(e - least);
            least = least.min(e);
            if e < 1e-3 && arrived.is_nan() {
                arrived = i as f64 * dt;
            }
        }
        assert!(r.attitude.angle_to(target) < 1e-6, "settles at the target");
        (past, arrived)
    }

    #[test]
    fn an_acceleration_limited_turn_stops_at_its_target() {
        // POSCTL's and OFFBOARD's 3 rad/s^2 and the auto modes' 8 at
        // REF_ATT_W 4, REF_RATE_MAX 3: turns of 10 to 180 degrees about
        // axes spread over the sphere approach monotonically (the plain PD
        // went 6 degrees past a 180-degree turn at 3 rad/s^2), and in a
        // time near the bang-bang turn's 2 sqrt(angle / a).
        for a in [3.0, 8.0] {
            let s = Shaping {
                omega: 4.0,
                rate_max: 3.0,
                accel_max: a,
            };
            for k in 0..40 {
                let z = 1.0 - 2.0 * (k as f64 + 0.5) / 40.0;
                let phi = k as f64 * 2.399_963;
                let r = (1.0 - z * z).sqrt();
                let axis =
                    nalgebra::Unit::new_normalize(Vector3::new(r * phi.cos(), r * phi.sin(), z));
                for deg in [10.0_f64, 45.0, 90.0, 135.0, 179.9] {
                    let target = UnitQuaternion::from_axis_angle(&axis, deg.to_radians());
                    let (past, arrived) = turn(&target, &s);
                    let bang = 2.0 * (deg.to_radians() / a).sqrt();
                    assert!(
                        past < 1e-4,
                        "a {a}, {deg} deg about {axis:?}: {past} rad past"
                    );
                    assert!(
                        arrived < bang + 2.0,
                        "a {a}, {deg} deg: {arrived} s (bang-bang {bang:.2} s)"
                    );
                }
            }
        }
    }
}
