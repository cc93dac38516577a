//! State estimate from sensors: a complementary filter. The IMU propagates
//! attitude (gyro minus estimated bias) and position/velocity (specific force
//! rotated to NED plus gravity); each fix pulls the estimate towards itself by
//! a fixed fraction, and attitude fixes also teach the gyro bias.

use nalgebra::{UnitQuaternion, Vector3};
use omni_model::sensing::Reading;

/// The controller's view of the vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Time of the last update, s.
    pub t: f64,
    /// Position, world NED, m.
    pub position: Vector3<f64>,
    /// Velocity, world NED, m/s.
    pub velocity: Vector3<f64>,
    /// Attitude, body FRD to NED.
    pub attitude: UnitQuaternion<f64>,
    /// Angular rate (bias-corrected gyro), body FRD, rad/s.
    pub rates: Vector3<f64>,
    /// Estimated gyro bias, body FRD, rad/s.
    pub gyro_bias: Vector3<f64>,
}

impl Default for Estimate {
    /// At the origin at time 0, level, still, no bias.
    fn default() -> Self {
        Estimate {
            t: 0.0,
            position: Vector3::zeros(),
            velocity: Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
            rates: Vector3::zeros(),
            gyro_bias: Vector3::zeros(),
        }
    }
}

/// Filter gains, as fractions of a fix's error corrected per fix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorGains {
    /// Attitude correction.
    pub attitude: f64,
    /// Gyro bias learning.
    pub bias: f64,
    /// Position correction.
    pub position: f64,
    /// Velocity correction.
    pub velocity: f64,
}

/// The complementary filter.
#[derive(Debug, Clone)]
pub struct Estimator {
    est: Estimate,
    gravity: f64,
    initialised: (bool, bool),
    last_attitude_fix: f64,
    last_position_fix: f64,
    last_t: Option<f64>,
}

impl Estimator {
    /// An estimator under gravity g (m/s^2); it takes its first fixes as is.
    pub fn new(gravity: f64) -> Estimator {
        Estimator {
            est: Estimate::default(),
            gravity,
            initialised: (false, false),
            last_attitude_fix: f64::NEG_INFINITY,
            last_position_fix: f64::NEG_INFINITY,
            last_t: None,
        }
    }

    /// The current estimate.
    pub fn estimate(&self) -> &Estimate {
        &self.est
    }

    /// How long since the last (attitude, position) fix, s (infinite: none yet).
    pub fn fix_ages(&self) -> (f64, f64) {
        let t = self.est.t;
        (t - self.last_attitude_fix, t - self.last_position_fix)
    }

    /// Healthy: both fixes seen within the last 0.5 s and every value finite.
    pub fn healthy(&self) -> bool {
        let e = &self.est;
        self.initialised == (true, true)
            && e.t - self.last_attitude_fix < 0.5
            && e.t - self.last_position_fix < 0.5
            && e.position
                .iter()
                .chain(e.velocity.iter())
                .chain(e.rates.iter())
                .all(|v| v.is_finite())
            && e.attitude.coords.iter().all(|v| v.is_finite())
    }

    /// Takes one sensor reading.
    pub fn update<const N: usize>(&mut self, r: &Reading<N>, gains: &EstimatorGains) {
        let dt = self.last_t.map_or(0.0, |t| (r.t - t).max(0.0));
        self.last_t = Some(r.t);
        let e = &mut self.est;
        e.t = r.t;
        // Propagate with the IMU.
        let w = r.imu.gyro - e.gyro_bias;
        e.rates = w;
        let acc = e.attitude * r.imu.accel + Vector3::new(0.0, 0.0, self.gravity);
        e.position += e.velocity * dt + acc * (0.5 * dt * dt);
        e.velocity += acc * dt;
        e.attitude *= UnitQuaternion::from_scaled_axis(w * dt);
        // Correct with the fixes.
        if let Some(q) = r.attitude {
            if self.initialised.0 {
                // err = -(b - b_est) T after T s of a gyro bias b: learn it.
                let err = (e.attitude.inverse() * q).scaled_axis();
                e.attitude *= UnitQuaternion::from_scaled_axis(err * gains.attitude);
                let since = (r.t - self.last_attitude_fix).max(1e-3);
                e.gyro_bias -= err * (gains.bias / since);
            } else {
                e.attitude = q;
                self.initialised.0 = true;
            }
            self.last_attitude_fix = r.t;
        }
        if let Some(p) = r.position {
            if self.initialised.1 {
                e.position += (p.position - e.position) * gains.position;
                e.velocity += (p.velocity - e.velocity) * gains.velocity;
            } else {
                e.position = p.position;
                e.velocity = p.velocity;
                self.initialised.1 = true;
            }
            self.last_position_fix = r.t;
        }
    }
}
