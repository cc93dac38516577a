//! omni-control: the flight controller core, pure (no I/O but the parameter
//! file, time from the sensor readings).
//!
//! One [`FlightController::step`] per sensor reading: estimate, failure
//! detection, failsafes (commander), the mode's targets (navigator),
//! reference models, pose PID, allocation to rotor speeds. Commands
//! ([`Command`]) are applied between steps, so they take effect at a defined
//! time. The parts talk through plain structs ([`topics`]).

// `!(x > 0.0)` is deliberate throughout: it refuses NaN along with the rest.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod commander;
mod commands;
mod controller;
pub mod demand;
pub mod estimator;
pub mod failover;
mod failsafes;
pub mod failure;
mod gains;
pub mod geofence;
pub mod mission;
pub mod navigator;
pub mod params;
pub mod pose;
pub mod reference;
pub mod setpoint;
mod supply;
pub mod topics;

pub use controller::FlightController;
pub use topics::{
    Command, CommandResult, Event, LandedState, MissionProgress, Mode, Output, Targets,
};
