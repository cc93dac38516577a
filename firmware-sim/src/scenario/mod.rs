//! Headless scenarios: a list of stages, each held for its duration, plus
//! timed events, flown on the core tick without network or wall clock.
//!
//! A scenario file declares its frame (`ned`, or the paper's `zup`); every
//! vector and angle in it, and every CSV column out of it, is in that frame.
//! Stage kinds: `wrench` (an open-loop body wrench, the paper's mode, not
//! through the flight controller), `setpoint` (streamed to the flight
//! controller in OFFBOARD; arms it first if needed) and `command` (arm,
//! takeoff, land, rtl, hold, disarm: given once, then the controller flies;
//! wait: nothing, the controller goes on) and `mission` (a QGroundControl
//! `.plan` uploaded and started, [`plan`]). Event kinds: `disturbance` (an
//! external wrench starts, replaces the previous one, or stops when zero),
//! `rotor_failure` and `rotor_repair` (1-based rotor). The file format is
//! read in [`file`]; the loop is [`fly`].

mod file;
pub mod fleet;
mod fly;
pub mod plan;

use omni_control::params::Params;
use omni_control::setpoint::Setpoint;
use omni_control::Command;
use omni_model::{Frame, Vehicle, Wrench};
use omni_plant::sensors::SensorConfig;
use omni_plant::wind::WindConfig;
use omni_plant::{ExternalWrench, PlantConfig, State};
use serde::Deserialize;

pub(crate) use file::read;
pub use file::rotor_count;
pub use fleet::Seat;
pub use fly::{csv_header, fly, run, run_until, Flight, Headless, Outcome, Row, Shell};

/// How an open-loop wrench stage acts on the vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Actuation {
    /// Through the rotors: the pseudo-inverse gives thrusts, then speeds,
    /// which the motors follow with their lag and limits.
    #[default]
    Rotors,
    /// Applied to the rigid body directly, as the paper's simulation does;
    /// rotors stay still and the CSV's rotor columns show the Eq. 13
    /// allocation of the wrench.
    Ideal,
}

/// What a stage holds.
#[derive(Debug, Clone, PartialEq)]
pub enum StageKind {
    /// An open-loop body wrench, body FRD, N and N m.
    Wrench(Wrench),
    /// A setpoint streamed to the flight controller (NED/FRD).
    Setpoint(Setpoint),
    /// A command given to the flight controller at the stage's start.
    Command(Command),
    /// A mission (a `.plan` file's) uploaded and started at the stage's
    /// start, arming first if needed; the controller flies it.
    Mission(omni_control::mission::MissionPlan),
    /// Nothing: the controller goes on with what it was doing.
    Wait,
}

/// One stage: a name, a duration and what it holds.
#[derive(Debug, Clone, PartialEq)]
pub struct Stage {
    /// Display name.
    pub name: String,
    /// Number of plant steps the stage lasts.
    pub steps: u64,
    /// What is held.
    pub kind: StageKind,
}

/// What a timed event does.
#[derive(Debug, Clone, PartialEq)]
pub enum EventKind {
    /// Sets the external disturbance wrench (zero stops it).
    Disturbance(ExternalWrench),
    /// Rotor (0-based) fails.
    RotorFailure(usize),
    /// Rotor (0-based) works again.
    RotorRepair(usize),
}

/// An event at a step index.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// Step before which it takes effect (time = step * dt).
    pub step: u64,
    /// What it does.
    pub kind: EventKind,
}

/// A validated scenario of a vehicle of `N` rotors, internally in NED/FRD.
#[derive(Debug, Clone)]
pub struct Scenario<const N: usize = 8> {
    /// Name.
    pub name: String,
    /// Frame of the file and of the CSV.
    pub frame: Frame,
    /// Plant settings.
    pub plant: PlantConfig,
    /// Steps between CSV rows.
    pub log_every: u64,
    /// How wrench stages act.
    pub actuation: Actuation,
    /// The vehicle flown, as the flight controller knows it.
    pub vehicle: Vehicle<N>,
    /// The vehicle the plant flies when it differs from `vehicle` (a
    /// campaign's drawn mass, inertia or rotor errors); None: the same.
    pub truth: Option<Vehicle<N>>,
    /// Initial state (NED/FRD).
    pub initial: State<N>,
    /// Stages in order.
    pub stages: Vec<Stage>,
    /// Events sorted by step.
    pub events: Vec<Event>,
    /// The flight controller's sensors.
    pub sensors: SensorConfig,
    /// The wind (NED; it pushes a vehicle with airframe drag only).
    pub wind: WindConfig,
    /// The flight controller's parameters.
    pub params: Params,
    /// Its fleet: every vehicle flies the same stages and events from its
    /// own start (empty: one vehicle, from the initial state).
    pub fleet: Vec<Seat>,
}

impl<const N: usize> Scenario<N> {
    /// Each vehicle of the fleet with the scenario it flies (its start
    /// moved by its offset); none for a scenario of one vehicle.
    pub fn fleet_scenarios(&self) -> Vec<(u32, Scenario<N>)> {
        self.fleet
            .iter()
            .map(|seat| {
                let mut s = self.clone();
                s.fleet.clear();
                s.initial.position += seat.offset;
                (seat.instance, s)
            })
            .collect()
    }

    /// Total number of steps over all stages.
    pub fn total_steps(&self) -> u64 {
        self.stages.iter().fold(0, |n, s| n.saturating_add(s.steps))
    }

    /// What `omni-sitl run` flies without a scenario: the vehicle resting
    /// on the ground at the origin (NED), 1 kHz, waiting for commands for
    /// `steps` steps.
    pub fn idle(vehicle: Vehicle<N>, params: Params, steps: u64) -> Scenario<N> {
        Scenario {
            name: "run".into(),
            frame: Frame::Ned,
            plant: PlantConfig {
                dt: 0.001,
                ..PlantConfig::default()
            },
            log_every: 10,
            actuation: Actuation::default(),
            initial: State::resting(&vehicle),
            vehicle,
            truth: None,
            stages: vec![Stage {
                name: "run".into(),
                steps,
                kind: StageKind::Wait,
            }],
            events: Vec::new(),
            sensors: SensorConfig::default(),
            wind: WindConfig::default(),
            params,
            fleet: Vec::new(),
        }
    }
}
