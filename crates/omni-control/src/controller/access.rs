//! What a flight controller lets others read (the link, the plant's
//! shell, tests): its parameters, estimate, modes, plans and outputs.

use nalgebra::Vector3;
use omni_alloc::analysis::Hover;
use omni_alloc::Allocator;

use super::FlightController;
use crate::commander::battery::Level;
use crate::estimator::Estimate;
use crate::geofence::Fence;
use crate::mission::MissionPlan;
use crate::navigator::Orbit;
use crate::params::{self, Params};
use crate::reference::{AttitudeRef, PositionRef};
use crate::topics::{LandedState, MissionProgress, Mode, Output};

impl<const N: usize> FlightController<N> {
    /// Parameters in force.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Sets a parameter by name (refused sets change nothing); returns the
    /// stored value. Takes effect at the next step.
    pub fn set_param(&mut self, name: &str, value: f64) -> Result<f64, params::ParamError> {
        self.params.set_named(name, value)
    }

    /// The estimate.
    pub fn estimate(&self) -> &Estimate {
        self.estimator.estimate()
    }

    /// Whether armed.
    pub fn armed(&self) -> bool {
        self.commander.armed
    }

    /// Current mode.
    pub fn mode(&self) -> Mode {
        self.commander.mode
    }

    /// How long since the last (attitude, position) fix, s.
    pub fn fix_ages(&self) -> (f64, f64) {
        self.estimator.fix_ages()
    }

    /// The orbit flown, in Orbit mode.
    pub fn orbit(&self) -> Option<&Orbit> {
        self.navigator
            .orbit
            .as_ref()
            .filter(|_| self.commander.mode == Mode::Orbit)
    }

    /// Landed state.
    pub fn landed_state(&self) -> LandedState {
        self.land.state()
    }

    /// Home, NED, m: where the vehicle rests until it first arms, then
    /// where it armed.
    pub fn home(&self) -> Vector3<f64> {
        self.commander.home
    }

    /// Whether a geofence is set (regions uploaded, or GF_MAX_HOR_DIST or
    /// GF_MAX_VER_DIST above 0) and whether the vehicle is outside it.
    pub fn geofence(&self) -> (bool, bool) {
        let l = &self.gains.failsafe.fence;
        let set =
            !self.commander.fence.regions.is_empty() || l.horizontal > 0.0 || l.vertical > 0.0;
        (set, self.commander.failsafes.fence_breached())
    }

    /// The battery's level (BAT_*_THR) reached.
    pub fn battery_level(&self) -> Level {
        self.commander.battery.level()
    }

    /// The geofence's regions.
    pub fn fence(&self) -> &Fence {
        &self.commander.fence
    }

    /// The rally points, NED, m.
    pub fn rally_points(&self) -> &[Vector3<f64>] {
        &self.commander.rally
    }

    /// Rotors the controller has found failed.
    pub fn failed_rotors(&self) -> &[bool; N] {
        self.failures.failed()
    }

    /// The mission plan uploaded.
    pub fn mission_plan(&self) -> &MissionPlan {
        self.navigator.mission.plan()
    }

    /// Mission progress.
    pub fn mission_progress(&self) -> &MissionProgress {
        self.navigator.mission.progress()
    }

    /// What the loops are to hold now.
    pub fn targets(&self) -> &crate::topics::Targets {
        &self.navigator.targets
    }

    /// The references the loops follow (position, attitude).
    pub fn references(&self) -> (&PositionRef, &AttitudeRef) {
        (&self.pos_ref, &self.att_ref)
    }

    /// The last step's output.
    pub fn output(&self) -> &Output<N> {
        &self.last
    }

    /// Events since the last call (for STATUSTEXT).
    pub fn take_events(&mut self) -> Vec<crate::topics::Event> {
        self.log.take()
    }

    /// The allocator (its sides and boxes, for inspection).
    pub fn allocator(&self) -> &Allocator<N> {
        &self.alloc
    }

    /// The drives' state as the controller models them (reversing rotors).
    pub fn reversing(&self) -> &[bool; N] {
        self.failures.reversing()
    }

    /// The preflight hover check (with the rotors found failed).
    pub fn hover_check(&self) -> &Hover<N> {
        &self.hover
    }
}
