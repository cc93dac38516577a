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
        let a = (target - self.position) * (s.omega * s.omega)
            + (target_vel - self.velocity) * (2.0 * s.omega)
            + target_acc;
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
        let e = log(&(self.attitude.inverse() * target));
        let a = e * (s.omega * s.omega) + (rates - self.rates) * (2.0 * s.omega);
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
