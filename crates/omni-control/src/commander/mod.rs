//! The commander: armed or not, the mode, home, the offboard setpoint in
//! force and the failsafes; beside it the land detector (a part of its own,
//! so that the navigator can move it while it reads the commander). It
//! decides *which* mode flies; the navigator decides *where* that mode goes.

pub mod battery;
pub mod failsafe;
pub mod land_detector;

use nalgebra::Vector3;

use crate::estimator::Estimate;
use crate::geofence::Fence;
use crate::navigator::Sticks;
use crate::params::limits::ARM_MAX_RATE;
use crate::setpoint::Setpoint;
use crate::topics::Mode;

pub use battery::{BatteryLimits, BatteryWatch};
pub use failsafe::{FailsafeAction, Failsafes};
pub use land_detector::LandDetector;

/// The commander's state.
#[derive(Debug, Clone)]
pub struct Commander {
    /// Whether the rotors may turn.
    pub armed: bool,
    /// The mode flown.
    pub mode: Mode,
    /// Home, NED, m: where the vehicle rests until it first arms (as PX4
    /// sets home on the ground), then where it armed.
    pub home: Vector3<f64>,
    /// Whether the vehicle has armed (home no longer follows it).
    pub home_fixed: bool,
    /// The last offboard setpoint and when it came, s.
    pub offboard: Option<(Setpoint, f64)>,
    /// The last stick input and when it came, s.
    pub sticks: Option<(Sticks, f64)>,
    /// Failsafe state.
    pub failsafes: Failsafes,
    /// The geofence's regions (MISSION_TYPE_FENCE).
    pub fence: Fence,
    /// The rally points, NED, m (MISSION_TYPE_RALLY).
    pub rally: Vec<Vector3<f64>>,
    /// The battery's level reached so far.
    pub battery: BatteryWatch,
}

impl Default for Commander {
    /// Disarmed in Hold, home at the origin, no setpoint.
    fn default() -> Self {
        Commander {
            armed: false,
            mode: Mode::Hold,
            home: Vector3::zeros(),
            home_fixed: false,
            offboard: None,
            sticks: None,
            failsafes: Failsafes::default(),
            fence: Fence::default(),
            rally: Vec::new(),
            battery: BatteryWatch::default(),
        }
    }
}

impl Commander {
    /// Whether the offboard setpoint is at most `timeout` s old at `t`, s.
    #[inline]
    pub fn offboard_fresh(&self, t: f64, timeout: f64) -> bool {
        self.offboard.is_some_and(|(_, at)| t - at <= timeout)
    }

    /// The stick input if at most `timeout` s old at `t`, s.
    #[inline]
    pub fn sticks_fresh(&self, t: f64, timeout: f64) -> Option<&Sticks> {
        self.sticks
            .as_ref()
            .filter(|(_, at)| t - at <= timeout)
            .map(|(s, _)| s)
    }

    /// Why the vehicle is moving too much to arm (speed above `max_speed`
    /// m/s, or turning), or None.
    pub fn moving(e: &Estimate, max_speed: f64) -> Option<String> {
        let (v, w) = (e.velocity.norm(), e.rates.norm());
        (v > max_speed || w > ARM_MAX_RATE)
            .then(|| format!("vehicle is moving ({v:.2} m/s, {w:.2} rad/s)"))
    }
}
