//! What the sensors report: the plain message between the plant's sensors
//! and the flight controller, so that the controller needs nothing of the
//! plant but this.

use nalgebra::{UnitQuaternion, Vector3};

use crate::RotorVector;

/// One IMU sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Imu {
    /// Angular rate, body FRD, rad/s.
    pub gyro: Vector3<f64>,
    /// Specific force, body FRD, m/s^2.
    pub accel: Vector3<f64>,
}

/// A position and velocity fix, world NED.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionFix {
    /// Position, m.
    pub position: Vector3<f64>,
    /// Velocity, m/s.
    pub velocity: Vector3<f64>,
}

/// What the sensors give at one step, for a vehicle of `N` rotors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading<const N: usize = 8> {
    /// Time of the sample, s.
    pub t: f64,
    /// IMU, every step.
    pub imu: Imu,
    /// Attitude fix (body FRD to NED), when one is due.
    pub attitude: Option<UnitQuaternion<f64>>,
    /// Position fix, when one is due.
    pub position: Option<PositionFix>,
    /// ESC telemetry: rotor speeds, rad/s (signed).
    pub rotor_speeds: RotorVector<N>,
    /// The battery's power module.
    pub battery: BatteryReading,
}

/// What the battery's power module measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatteryReading {
    /// Terminal voltage under load, V.
    pub voltage: f64,
    /// Remaining charge, 0..1.
    pub remaining: f64,
}

impl Default for BatteryReading {
    /// A full 4S pack at rest (16.8 V).
    fn default() -> Self {
        BatteryReading {
            voltage: 16.8,
            remaining: 1.0,
        }
    }
}

/// A fix of the sensors that a failure can be injected into.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fix {
    /// The position and velocity fix (PX4's GPS).
    Position,
    /// The attitude fix (the heading source: PX4's magnetometer).
    Attitude,
}

/// What an injected failure does to a fix (MAVLink FAILURE_TYPE).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Fault {
    /// Works (FAILURE_TYPE_OK).
    #[default]
    Ok,
    /// Gives nothing (OFF).
    Off,
    /// Repeats the last good fix (STUCK).
    Stuck,
    /// Wrong by a fixed amount (WRONG): 20 m (omni-plant's `WRONG_POSITION`) north, or the
    /// attitude turned 30 degrees (`WRONG_YAW`) about the vertical.
    Wrong,
}
