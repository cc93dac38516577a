//! The plain state the telemetry is built from: what the shell measures
//! ([`Vitals`]) and what the controller knows, captured once so that every
//! stream builder is a pure function of it.

use nalgebra::{UnitQuaternion, Vector3};
use omni_control::commander::battery::Level;
use omni_control::estimator::Estimate;
use omni_control::navigator::Orbit;
use omni_control::params::OFF_F_MAX;
use omni_control::reference::{AttitudeRef, PositionRef};
use omni_control::{FlightController, LandedState, Mode};
use omni_model::{RotorVector, Wrench};

use crate::geo::Origin;

/// What the shell measures besides the controller: sensors, battery, loop
/// (a vehicle of `N` rotors).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vitals<const N: usize = 8> {
    /// Simulation time, s.
    pub t: f64,
    /// Gyro, body FRD, rad/s.
    pub gyro: Vector3<f64>,
    /// Accelerometer (specific force), body FRD, m/s^2.
    pub accel: Vector3<f64>,
    /// ESC telemetry: rotor speeds, rad/s.
    pub esc: RotorVector<N>,
    /// Battery voltage, V.
    pub voltage: f64,
    /// Battery current, A.
    pub current: f64,
    /// Charge used, mAh.
    pub consumed_mah: f64,
    /// Remaining fraction, 0..1.
    pub remaining: f64,
    /// Share of wall time the loop spent working, 0..1 (SYS_STATUS load).
    pub load: f64,
    /// Ticks whose work (wall time, start to end) took longer than their
    /// slot so far (SYS_STATUS errors_count1).
    pub overruns: u64,
    /// Ticks that ended after their slot of wall time so far, for any
    /// reason (SYS_STATUS errors_count2).
    pub late_ticks: u64,
    /// Longest wall time of one tick's work so far, s (SYS_STATUS errors_count3, in us).
    pub longest_tick: f64,
    /// Host stalls so far: the pacing re-anchored (SYS_STATUS errors_count4).
    pub stalls: u64,
}

impl<const N: usize> Vitals<N> {
    /// A vehicle at rest at time `t`, s: no motion, rotors still, a full
    /// battery (16 V), an idle loop.
    pub fn resting(t: f64) -> Vitals<N> {
        Vitals {
            t,
            gyro: Vector3::zeros(),
            accel: Vector3::zeros(),
            esc: RotorVector::<N>::zeros(),
            voltage: 16.0,
            current: 0.0,
            consumed_mah: 0.0,
            remaining: 1.0,
            load: 0.0,
            overruns: 0,
            late_ticks: 0,
            longest_tick: 0.0,
            stalls: 0,
        }
    }
}

/// Everything a telemetry message says, at one time (`N` rotors).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Snapshot<const N: usize = 8> {
    /// Simulation time, s.
    pub t: f64,
    /// Armed.
    pub armed: bool,
    /// Mode.
    pub mode: Mode,
    /// Landed state.
    pub landed: LandedState,
    /// Arming would pass now (and not armed).
    pub prearm_ok: bool,
    /// A rotor has been found failed.
    pub rotor_failed: bool,
    /// A geofence is set, and the vehicle is outside it.
    pub fence: (bool, bool),
    /// The controller's estimate (NED, FRD, SI).
    pub estimate: Estimate,
    /// Home, NED, m.
    pub home: Vector3<f64>,
    /// The NED origin on the globe.
    pub origin: Origin,
    /// The position reference the loops follow.
    pub position_ref: PositionRef,
    /// The attitude reference the loops follow.
    pub attitude_ref: AttitudeRef,
    /// Wrench demanded of the allocator, body FRD.
    pub demand: Wrench,
    /// Rotor speed commands, rad/s.
    pub commanded: RotorVector<N>,
    /// The mission item flown (0-based).
    pub mission_current: usize,
    /// OFF_F_MAX: the force of a normalised thrust of 1, N.
    pub off_f_max: f64,
    /// The orbit flown (Orbit mode only).
    pub orbit: Option<Orbit>,
    /// Whether a position fix came within the last 0.5 s (the GPS is healthy).
    pub position_fix: bool,
    /// Frames dropped for want of a valid signature.
    pub dropped: u64,
    /// The battery's level (BAT_*_THR) reached.
    pub battery_level: Level,
    /// What the shell measured.
    pub vitals: Vitals<N>,
}

impl<const N: usize> Snapshot<N> {
    /// Captures the controller's state with the shell's vitals.
    pub fn capture(fc: &FlightController<N>, v: &Vitals<N>, dropped: u64) -> Snapshot<N> {
        let (position_ref, attitude_ref) = fc.references();
        let out = fc.output();
        Snapshot {
            t: v.t,
            armed: fc.armed(),
            mode: fc.mode(),
            landed: fc.landed_state(),
            prearm_ok: !fc.armed() && fc.preflight().is_none(),
            rotor_failed: fc.failed_rotors().iter().any(|f| *f),
            fence: fc.geofence(),
            estimate: *fc.estimate(),
            home: fc.home(),
            origin: Origin::of(fc.params()),
            position_ref: *position_ref,
            attitude_ref: *attitude_ref,
            demand: out.demand,
            commanded: out.speeds,
            mission_current: fc.mission_progress().current,
            orbit: fc.orbit().copied(),
            position_fix: fc.fix_ages().1 < 0.5,
            off_f_max: fc.params().get(OFF_F_MAX),
            dropped,
            battery_level: fc.battery_level(),
            vitals: *v,
        }
    }

    /// Time since boot, ms (time_boot_ms), to the nearest (t is a whole
    /// number of ticks, which the product may miss by a rounding).
    pub fn ms(&self) -> u32 {
        (self.t * 1000.0).round() as u32
    }

    /// Time since boot, us (time_usec), to the nearest.
    pub fn us(&self) -> u64 {
        (self.t * 1e6).round() as u64
    }

    /// A vehicle resting disarmed at the origin at time `t` (for tests).
    pub fn resting(t: f64) -> Snapshot<N> {
        let e = Estimate {
            t,
            position: Vector3::new(0.0, 0.0, -0.25),
            velocity: Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
            rates: Vector3::zeros(),
            gyro_bias: Vector3::zeros(),
        };
        Snapshot {
            t,
            armed: false,
            mode: Mode::Hold,
            landed: LandedState::OnGround,
            prearm_ok: true,
            rotor_failed: false,
            fence: (false, false),
            estimate: e,
            home: Vector3::zeros(),
            origin: Origin::of(&omni_control::params::Params::default()),
            position_ref: PositionRef::at(e.position),
            attitude_ref: AttitudeRef::at(e.attitude),
            demand: Wrench::zeros(),
            commanded: RotorVector::<N>::zeros(),
            mission_current: 0,
            orbit: None,
            position_fix: true,
            off_f_max: 50.0,
            dropped: 0,
            battery_level: Level::Fine,
            vitals: Vitals::resting(t),
        }
    }
}
