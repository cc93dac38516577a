//! Sensors: what the flight controller sees of the plant. An IMU (gyro and
//! accelerometer, with white noise and a constant bias), an attitude fix and
//! a position/velocity fix at their own rates, and ESC telemetry (rotor
//! speeds). Ideal by default (no noise, no bias). Deterministic: a seeded
//! generator, and rates counted in plant steps. Failures can be injected
//! into the fixes (off, stuck, wrong), as PX4 SITL injects them.

use nalgebra::{UnitQuaternion, Vector3};
pub use omni_model::sensing::{BatteryReading, Fault, Fix, Imu, PositionFix, Reading};

use crate::Plant;

/// Noise, bias and rates of the sensors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorConfig {
    /// Gyro white noise, rad/s (standard deviation per sample).
    pub gyro_noise: f64,
    /// Gyro bias, body FRD, rad/s.
    pub gyro_bias: Vector3<f64>,
    /// Accelerometer white noise, m/s^2.
    pub accel_noise: f64,
    /// Accelerometer bias, body FRD, m/s^2.
    pub accel_bias: Vector3<f64>,
    /// Attitude fix noise, rad (each axis of a small rotation).
    pub attitude_noise: f64,
    /// Position fix noise, m (each axis).
    pub position_noise: f64,
    /// Velocity fix noise, m/s (each axis).
    pub velocity_noise: f64,
    /// Attitude fix rate, Hz.
    pub attitude_rate: f64,
    /// Position and velocity fix rate, Hz.
    pub position_rate: f64,
    /// Seed of the noise generator.
    pub seed: u64,
}

impl Default for SensorConfig {
    /// Ideal sensors: IMU every step, attitude at 250 Hz, position at 50 Hz.
    fn default() -> Self {
        SensorConfig {
            gyro_noise: 0.0,
            gyro_bias: Vector3::zeros(),
            accel_noise: 0.0,
            accel_bias: Vector3::zeros(),
            attitude_noise: 0.0,
            position_noise: 0.0,
            velocity_noise: 0.0,
            attitude_rate: 250.0,
            position_rate: 50.0,
            seed: 1,
        }
    }
}

impl SensorConfig {
    /// Typical consumer-grade noise: gyro 0.003 rad/s with a 0.005 rad/s bias,
    /// accelerometer 0.05 m/s^2, attitude fix 0.005 rad, position 0.01 m,
    /// velocity 0.02 m/s (a motion-capture-like position source).
    pub fn noisy() -> Self {
        SensorConfig {
            gyro_noise: 0.003,
            gyro_bias: Vector3::new(0.005, -0.003, 0.004),
            accel_noise: 0.05,
            accel_bias: Vector3::new(0.02, -0.01, 0.03),
            attitude_noise: 0.005,
            position_noise: 0.01,
            velocity_noise: 0.02,
            ..SensorConfig::default()
        }
    }
}

/// The sensor suite on one plant.
#[derive(Debug, Clone)]
pub struct Sensors {
    config: SensorConfig,
    rng: crate::rng::SplitMix,
    attitude_every: u64,
    position_every: u64,
    count: u64,
    faults: Faults,
}

/// How far north a WRONG position fix is, m.
pub const WRONG_POSITION: f64 = 20.0;
/// How far a WRONG attitude fix is turned about the vertical, rad (30 deg).
pub const WRONG_YAW: f64 = std::f64::consts::FRAC_PI_6;

/// The faults in force, and the last good fixes (for STUCK).
#[derive(Debug, Clone, Copy, Default)]
struct Faults {
    position: Fault,
    attitude: Fault,
    last_position: Option<PositionFix>,
    last_attitude: Option<UnitQuaternion<f64>>,
}

impl Sensors {
    /// Sensors sampling at the plant step `dt` (s).
    pub fn new(config: SensorConfig, dt: f64) -> Sensors {
        let every = |rate: f64| ((1.0 / (rate * dt)).round() as u64).max(1);
        Sensors {
            rng: crate::rng::SplitMix(config.seed),
            attitude_every: every(config.attitude_rate),
            position_every: every(config.position_rate),
            count: 0,
            config,
            faults: Faults::default(),
        }
    }

    /// Injects a fault into a fix (`Fault::Ok` repairs it).
    pub fn set_fault(&mut self, fix: Fix, fault: Fault) {
        match fix {
            Fix::Position => self.faults.position = fault,
            Fix::Attitude => self.faults.attitude = fault,
        }
    }

    /// The fault in force on a fix.
    pub fn fault(&self, fix: Fix) -> Fault {
        match fix {
            Fix::Position => self.faults.position,
            Fix::Attitude => self.faults.attitude,
        }
    }

    /// A due position fix as its fault makes it.
    fn faulty_position(&mut self, fix: PositionFix) -> Option<PositionFix> {
        let f = &mut self.faults;
        match f.position {
            Fault::Ok => {
                f.last_position = Some(fix);
                Some(fix)
            }
            Fault::Off => None,
            Fault::Stuck => f.last_position.or(Some(fix)),
            Fault::Wrong => Some(PositionFix {
                position: fix.position + Vector3::new(WRONG_POSITION, 0.0, 0.0),
                ..fix
            }),
        }
    }

    /// A due attitude fix as its fault makes it.
    fn faulty_attitude(&mut self, q: UnitQuaternion<f64>) -> Option<UnitQuaternion<f64>> {
        let f = &mut self.faults;
        match f.attitude {
            Fault::Ok => {
                f.last_attitude = Some(q);
                Some(q)
            }
            Fault::Off => None,
            Fault::Stuck => f.last_attitude.or(Some(q)),
            Fault::Wrong => Some(UnitQuaternion::from_euler_angles(0.0, 0.0, WRONG_YAW) * q),
        }
    }

    /// Samples the plant into `out` (call once per plant step).
    #[inline]
    pub fn sample_into<const N: usize>(&mut self, plant: &Plant<N>, out: &mut Reading<N>) {
        *out = self.sample(plant);
    }

    /// Samples the plant (call once per plant step).
    pub fn sample<const N: usize>(&mut self, plant: &Plant<N>) -> Reading<N> {
        let s = *plant.state();
        let c = self.config;
        let gyro = s.rates + c.gyro_bias + self.gauss3(c.gyro_noise);
        let accel = plant.specific_force() + c.accel_bias + self.gauss3(c.accel_noise);
        let attitude = self.count.is_multiple_of(self.attitude_every).then(|| {
            let e = self.gauss3(c.attitude_noise);
            s.attitude * UnitQuaternion::from_scaled_axis(e)
        });
        let position = self
            .count
            .is_multiple_of(self.position_every)
            .then(|| PositionFix {
                position: s.position + self.gauss3(c.position_noise),
                velocity: s.velocity_ned() + self.gauss3(c.velocity_noise),
            });
        self.count += 1;
        Reading {
            t: plant.time(),
            imu: Imu { gyro, accel },
            attitude: attitude.and_then(|q| self.faulty_attitude(q)),
            position: position.and_then(|p| self.faulty_position(p)),
            rotor_speeds: s.rotor_speeds,
            battery: BatteryReading::default(),
        }
    }

    /// Three independent normal samples of standard deviation `sigma`.
    fn gauss3(&mut self, sigma: f64) -> Vector3<f64> {
        if sigma == 0.0 {
            return Vector3::zeros();
        }
        Vector3::from_fn(|_, _| sigma * self.rng.normal())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{PlantConfig, State};
    use omni_model::Vehicle;

    #[test]
    fn faults_turn_fixes_off_stuck_or_wrong_and_ok_repairs_them() {
        let at = |p: Vector3<f64>| {
            crate::Plant::new(
                Vehicle::paper_default(),
                PlantConfig::default(),
                State::at_rest(p),
            )
            .unwrap()
        };
        let plant = at(Vector3::new(1.0, 2.0, -3.0));
        let mut s = Sensors::new(SensorConfig::default(), 0.001);
        let fixes = |s: &mut Sensors, plant: &crate::Plant<8>, n: usize| {
            (0..n).map(|_| s.sample(plant)).collect::<Vec<_>>()
        };
        // 50 Hz position, 250 Hz attitude: 20 and 100 in a second.
        let ok = fixes(&mut s, &plant, 1000);
        assert_eq!(ok.iter().filter(|r| r.position.is_some()).count(), 50);
        assert_eq!(ok.iter().filter(|r| r.attitude.is_some()).count(), 250);
        s.set_fault(Fix::Position, Fault::Off);
        s.set_fault(Fix::Attitude, Fault::Wrong);
        let off = fixes(&mut s, &plant, 1000);
        assert!(off.iter().all(|r| r.position.is_none()), "the IMU goes on");
        let q = off.iter().find_map(|r| r.attitude).unwrap();
        assert!((q.euler_angles().2 - WRONG_YAW).abs() < 1e-12);
        // Stuck: the last good fix, however the vehicle moves.
        s.set_fault(Fix::Position, Fault::Stuck);
        let plant = at(Vector3::new(9.0, 9.0, -9.0));
        let stuck = fixes(&mut s, &plant, 100);
        let p = stuck.iter().find_map(|r| r.position).unwrap();
        assert_eq!(p.position, Vector3::new(1.0, 2.0, -3.0));
        s.set_fault(Fix::Position, Fault::Wrong);
        let p = fixes(&mut s, &plant, 100)
            .iter()
            .find_map(|r| r.position)
            .unwrap();
        assert_eq!(p.position, Vector3::new(9.0 + WRONG_POSITION, 9.0, -9.0));
        s.set_fault(Fix::Position, Fault::Ok);
        let p = fixes(&mut s, &plant, 100)
            .iter()
            .find_map(|r| r.position)
            .unwrap();
        assert_eq!(
            (p.position, s.fault(Fix::Position)),
            (Vector3::new(9.0, 9.0, -9.0), Fault::Ok)
        );
    }
}
