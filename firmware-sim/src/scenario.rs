//! Headless scenarios: a list of stages, each held for its duration, plus
//! timed events, flown on the plant without network or wall clock.
//!
//! A scenario file declares its frame (`ned`, or the paper's `zup`); every
//! vector and angle in it, and every CSV column out of it, is in that frame.
//! Stage kinds: `wrench` (an open-loop body wrench, the paper's mode, not
//! through the flight controller), `setpoint` (streamed to the flight
//! controller in OFFBOARD; arms it first if needed) and `command` (arm,
//! takeoff, land, rtl, hold, disarm: given once, then the controller flies;
//! wait: nothing, the controller goes on). Event
//! kinds: `disturbance` (an external wrench starts, replaces the previous one,
//! or stops when zero), `rotor_failure` and `rotor_repair` (1-based rotor).

use std::path::Path;

use nalgebra::{UnitQuaternion, Vector3};
use omni_control::params::Params;
use omni_control::setpoint::{Rotation, Setpoint, Translation};
use omni_control::{Command, CommandResult, Event as FcEvent, FlightController};
use omni_model::file::{model_error, parse_toml, spec_from_toml, vec3};
use omni_model::{FileError, Finite, Frame, RotorVector, Vehicle, Wrench, GRAVITY, N_ROTORS, RPM};
use omni_plant::sensors::{Reading, SensorConfig, Sensors};
use omni_plant::{ExternalWrench, Plant, PlantConfig, State};
use serde::Deserialize;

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

/// A validated scenario, internally in NED/FRD.
#[derive(Debug, Clone)]
pub struct Scenario {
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
    /// The vehicle flown.
    pub vehicle: Vehicle,
    /// Initial state (NED/FRD).
    pub initial: State,
    /// Stages in order.
    pub stages: Vec<Stage>,
    /// Events sorted by step.
    pub events: Vec<Event>,
    /// The flight controller's sensors.
    pub sensors: SensorConfig,
    /// The flight controller's parameters.
    pub params: Params,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawOverrides {
    mass: Option<Finite>,
    inertia: Option<[[Finite; 3]; 3]>,
    motor_time_constant: Option<Finite>,
    rotor_inertia: Option<Finite>,
    contact_height: Option<Finite>,
    drag_torque: Option<bool>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawInitial {
    position: Option<[Finite; 3]>,
    attitude: Option<[Finite; 3]>,
    velocity: Option<[Finite; 3]>,
    rates: Option<[Finite; 3]>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawWrench {
    #[serde(default)]
    force: Option<[Finite; 3]>,
    #[serde(default)]
    torque: Option<[Finite; 3]>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawSetpoint {
    position: Option<[Finite; 3]>,
    velocity: Option<[Finite; 3]>,
    force: Option<[Finite; 3]>,
    attitude: Option<[Finite; 3]>,
    rates: Option<[Finite; 3]>,
}

#[derive(Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
enum RawCommand {
    Arm,
    ForceArm,
    Disarm,
    Takeoff,
    Land,
    Rtl,
    Hold,
    Wait,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStage {
    name: Option<String>,
    duration: Finite,
    wrench: Option<RawWrench>,
    setpoint: Option<RawSetpoint>,
    command: Option<RawCommand>,
    altitude: Option<Finite>,
}

#[derive(Deserialize, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
enum RawSensors {
    #[default]
    Ideal,
    Noisy,
}

#[derive(Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
enum WrenchFrame {
    World,
    Body,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDisturbance {
    frame: WrenchFrame,
    #[serde(flatten)]
    wrench: RawWrench,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEvent {
    t: Finite,
    disturbance: Option<RawDisturbance>,
    rotor_failure: Option<usize>,
    rotor_repair: Option<usize>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: Option<String>,
    #[serde(default)]
    description: Option<String>,
    #[serde(default)]
    frame: Frame,
    dt: Option<Finite>,
    log_interval: Option<Finite>,
    gravity: Option<Finite>,
    #[serde(default)]
    wrench_actuation: Actuation,
    vehicle: Option<String>,
    #[serde(default)]
    vehicle_overrides: RawOverrides,
    #[serde(default)]
    initial: RawInitial,
    stages: Vec<RawStage>,
    #[serde(default)]
    events: Vec<RawEvent>,
    #[serde(default)]
    sensors: RawSensors,
    seed: Option<u64>,
    #[serde(default)]
    params: std::collections::BTreeMap<String, Finite>,
}

fn triple(v: Option<[Finite; 3]>) -> Vector3<f64> {
    v.map_or_else(Vector3::zeros, vec3)
}

impl Scenario {
    /// Reads a scenario file; a relative `vehicle` path is taken from its folder.
    pub fn from_file(path: &Path) -> Result<Scenario, FileError> {
        let src = std::fs::read_to_string(path).map_err(|source| FileError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Scenario::from_toml(&src, &path.display().to_string(), path.parent())
    }

    /// Parses and validates a scenario's text; `origin` names it in errors.
    pub fn from_toml(src: &str, origin: &str, dir: Option<&Path>) -> Result<Scenario, FileError> {
        let raw: RawScenario = parse_toml(src, origin)?;
        let err = |field: &str, msg: String| FileError::at(origin, src, field, msg);
        let frame = raw.frame;
        let _ = raw.description;

        let mut spec = match &raw.vehicle {
            None => Vehicle::paper_default().spec().clone(),
            Some(file) => {
                let path = dir.map_or_else(|| Path::new(file).to_path_buf(), |d| d.join(file));
                let vsrc = std::fs::read_to_string(&path)
                    .map_err(|e| err("vehicle", format!("cannot read {}: {e}", path.display())))?;
                let vorigin = path.display().to_string();
                let spec = spec_from_toml(&vsrc, &vorigin)?;
                Vehicle::new(spec.clone()).map_err(|e| model_error(&vorigin, &vsrc, &e))?;
                spec
            }
        };
        let o = &raw.vehicle_overrides;
        if let Some(m) = o.mass {
            spec.mass = m.0;
        }
        if let Some(j) = o.inertia {
            let j = nalgebra::Matrix3::from_fn(|r, c| j[r][c].0);
            let c = nalgebra::Matrix3::from_diagonal(&frame.map(Vector3::new(1.0, 1.0, 1.0)));
            spec.inertia = c * j * c;
        }
        if let Some(t) = o.motor_time_constant {
            spec.motor_time_constant = t.0;
        }
        if let Some(r) = o.rotor_inertia {
            spec.rotor_inertia = r.0;
        }
        if let Some(h) = o.contact_height {
            spec.contact_height = h.0;
        }
        if let Some(d) = o.drag_torque {
            spec.drag_torque = d;
        }
        let vehicle = Vehicle::new(spec).map_err(|e| {
            err(
                &format!("vehicle_overrides.{}", e.field()),
                format!("the overridden vehicle is invalid: {e}"),
            )
        })?;

        let dt = raw.dt.map_or(0.001, |d| d.0);
        if !(dt > 0.0) {
            return Err(err("dt", format!("must be positive, got {dt}")));
        }
        let steps_of = |field: &str, seconds: f64| -> Result<u64, FileError> {
            let n = (seconds / dt).round();
            if !(seconds >= 0.0) || (n * dt - seconds).abs() > 1e-9 * seconds.max(1.0) {
                return Err(err(
                    field,
                    format!("must be a non-negative multiple of dt = {dt} s, got {seconds}"),
                ));
            }
            Ok(n as u64)
        };
        let log_every = steps_of("log_interval", raw.log_interval.map_or(0.01, |l| l.0))?;
        if log_every == 0 {
            return Err(err("log_interval", "must be at least one step".into()));
        }
        let plant = PlantConfig {
            dt,
            gravity: raw.gravity.map_or(GRAVITY, |g| g.0),
            ground: true,
        };

        let i = &raw.initial;
        let [r, p, y] = {
            let a = triple(i.attitude);
            frame.map_euler([a.x, a.y, a.z])
        };
        let initial = State {
            position: match i.position {
                Some(p) => frame.map(vec3(p)),
                None => State::resting(&vehicle).position,
            },
            attitude: UnitQuaternion::from_euler_angles(r, p, y),
            velocity: frame.map(triple(i.velocity)),
            rates: frame.map(triple(i.rates)),
            rotor_speeds: RotorVector::zeros(),
        };
        Plant::new(vehicle.clone(), plant, initial)
            .map_err(|e| err("initial.position", e.to_string()))?;

        if raw.stages.is_empty() {
            return Err(err("stages", "a scenario needs at least one stage".into()));
        }
        let mut stages = Vec::with_capacity(raw.stages.len());
        for (k, s) in raw.stages.iter().enumerate() {
            let steps = steps_of(&format!("stages[{k}].duration"), s.duration.0)?;
            let field = |f: &str| format!("stages[{k}].{f}");
            let kinds = [
                s.wrench.is_some(),
                s.setpoint.is_some(),
                s.command.is_some(),
            ];
            if kinds.iter().filter(|x| **x).count() != 1 {
                return Err(err(
                    &format!("stages[{k}]"),
                    "a stage holds exactly one of `wrench = { force, torque }`, `setpoint = { .. }`, `command = \"..\"`"
                        .into(),
                ));
            }
            if s.altitude.is_some() && s.command != Some(RawCommand::Takeoff) {
                return Err(err(
                    &field("altitude"),
                    "only a `takeoff` command takes an altitude".into(),
                ));
            }
            let kind = if let Some(w) = &s.wrench {
                let f = frame.map(triple(w.force));
                let t = frame.map(triple(w.torque));
                StageKind::Wrench(Wrench::new(f.x, f.y, f.z, t.x, t.y, t.z))
            } else if let Some(sp) = &s.setpoint {
                let translation =
                    match (sp.position, sp.velocity, sp.force) {
                        (Some(p), v, None) => Translation::Position {
                            position: frame.map(vec3(p)),
                            velocity: frame.map(triple(v)),
                            acceleration: Vector3::zeros(),
                        },
                        (None, Some(v), None) => Translation::Velocity(frame.map(vec3(v))),
                        (None, None, Some(f)) => Translation::BodyForce(frame.map(vec3(f))),
                        (None, None, None) => Translation::Hold,
                        _ => return Err(err(
                            &field("setpoint"),
                            "give one of position (with an optional velocity), velocity, or force"
                                .into(),
                        )),
                    };
                let rotation = match (sp.attitude, sp.rates) {
                    (Some(a), None) => {
                        let [r, p, y] = frame.map_euler([a[0].0, a[1].0, a[2].0]);
                        Rotation::Attitude(UnitQuaternion::from_euler_angles(r, p, y))
                    }
                    (None, Some(w)) => Rotation::Rates(frame.map(vec3(w))),
                    (None, None) => Rotation::Hold,
                    _ => {
                        return Err(err(
                            &field("setpoint"),
                            "give attitude or rates, not both".into(),
                        ))
                    }
                };
                StageKind::Setpoint(Setpoint::Pose {
                    translation,
                    rotation,
                })
            } else {
                StageKind::Command(match s.command {
                    Some(RawCommand::Arm) => Command::Arm { force: false },
                    Some(RawCommand::ForceArm) => Command::Arm { force: true },
                    Some(RawCommand::Disarm) => Command::Disarm { force: false },
                    Some(RawCommand::Takeoff) => Command::Takeoff {
                        altitude: s.altitude.map(|a| a.0),
                    },
                    Some(RawCommand::Land) => Command::Land,
                    Some(RawCommand::Rtl) => Command::ReturnToLaunch,
                    Some(RawCommand::Hold) => Command::SetMode(omni_control::Mode::Hold),
                    Some(RawCommand::Wait) | None => Command::LinkAlive,
                })
            };
            stages.push(Stage {
                name: s.name.clone().unwrap_or_else(|| format!("stage {}", k + 1)),
                steps,
                kind,
            });
        }

        let mut events = Vec::with_capacity(raw.events.len());
        for (k, e) in raw.events.iter().enumerate() {
            let step = steps_of(&format!("events[{k}].t"), e.t.0)?;
            let rotor = |field: &str, n: usize| -> Result<usize, FileError> {
                if (1..=N_ROTORS).contains(&n) {
                    Ok(n - 1)
                } else {
                    Err(err(
                        &format!("events[{k}].{field}"),
                        format!("rotors are numbered 1 to {N_ROTORS}, got {n}"),
                    ))
                }
            };
            let kinds = [
                e.disturbance.as_ref().map(|d| {
                    let f = frame.map(triple(d.wrench.force));
                    let t = frame.map(triple(d.wrench.torque));
                    Ok(EventKind::Disturbance(match d.frame {
                        WrenchFrame::Body => ExternalWrench {
                            force_body: f,
                            torque_body: t,
                            ..Default::default()
                        },
                        WrenchFrame::World => ExternalWrench {
                            force_world: f,
                            torque_world: t,
                            ..Default::default()
                        },
                    }))
                }),
                e.rotor_failure
                    .map(|n| rotor("rotor_failure", n).map(EventKind::RotorFailure)),
                e.rotor_repair
                    .map(|n| rotor("rotor_repair", n).map(EventKind::RotorRepair)),
            ];
            let mut given = kinds.into_iter().flatten();
            let (Some(kind), None) = (given.next(), given.next()) else {
                return Err(err(
                    &format!("events[{k}]"),
                    "an event needs exactly one of `disturbance`, `rotor_failure`, `rotor_repair`"
                        .into(),
                ));
            };
            events.push(Event { step, kind: kind? });
        }
        events.sort_by_key(|e| e.step);

        Ok(Scenario {
            name: raw.name.unwrap_or_else(|| "scenario".into()),
            frame,
            plant,
            log_every,
            actuation: raw.wrench_actuation,
            vehicle,
            initial,
            stages,
            events,
            params: {
                let mut p = Params::default();
                for (name, v) in &raw.params {
                    p.set(name, v.0)
                        .map_err(|e| err(&format!("params.{name}"), e.to_string()))?;
                }
                p
            },
            sensors: match raw.sensors {
                RawSensors::Ideal => SensorConfig {
                    seed: raw.seed.unwrap_or(1),
                    ..SensorConfig::default()
                },
                RawSensors::Noisy => SensorConfig {
                    seed: raw.seed.unwrap_or(1),
                    ..SensorConfig::noisy()
                },
            },
        })
    }

    /// Total number of steps over all stages.
    pub fn total_steps(&self) -> u64 {
        self.stages.iter().fold(0, |n, s| n.saturating_add(s.steps))
    }

    /// What `omni-sitl run` flies without a scenario: the vehicle resting
    /// on the ground at the origin (NED), 1 kHz, waiting for commands for
    /// `steps` steps.
    pub fn idle(vehicle: Vehicle, params: Params, steps: u64) -> Scenario {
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
            stages: vec![Stage {
                name: "run".into(),
                steps,
                kind: StageKind::Command(Command::LinkAlive),
            }],
            events: Vec::new(),
            sensors: SensorConfig::default(),
            params,
        }
    }
}

/// One CSV row, in the scenario's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// Simulation time, s.
    pub t: f64,
    /// Position, m.
    pub position: [f64; 3],
    /// Roll, pitch, yaw (ZYX Euler), rad, unwrapped.
    pub rpy: [f64; 3],
    /// Body velocity u, v, w, m/s.
    pub velocity: [f64; 3],
    /// Body rates p, q, r, rad/s.
    pub rates: [f64; 3],
    /// Rotor thrusts, N (signed along each axis).
    pub thrust: [f64; N_ROTORS],
    /// Rotor speeds, rpm (signed).
    pub rpm: [f64; N_ROTORS],
}

/// The CSV header matching [`Row::csv`].
pub fn csv_header() -> String {
    let mut h = String::from("t,px,py,pz,roll,pitch,yaw,u,v,w,p,q,r");
    for i in 1..=N_ROTORS {
        h += &format!(",f{i}");
    }
    for i in 1..=N_ROTORS {
        h += &format!(",n{i}");
    }
    h
}

impl Row {
    /// The row as CSV (shortest round-trip decimal of every value).
    pub fn csv(&self) -> String {
        let mut values = vec![self.t];
        values.extend(self.position);
        values.extend(self.rpy);
        values.extend(self.velocity);
        values.extend(self.rates);
        values.extend(self.thrust);
        values.extend(self.rpm);
        values
            .iter()
            .map(|v| (v + 0.0).to_string()) // + 0.0 turns -0 into 0
            .collect::<Vec<_>>()
            .join(",")
    }
}

/// Continuous Euler angles. A ZYX triple (r, p, y) and (r + pi, pi - p,
/// y + pi) are the same attitude; each step takes whichever of the two,
/// moved by whole turns, lies closest to the previous angles. So the angles
/// stay continuous through 2 pi wraps and through pitch +-90 degrees too
/// (where pitch then goes on past 90 degrees instead of roll and yaw jumping).
#[derive(Debug, Clone, Copy)]
struct Unwrap([f64; 3]);

impl Unwrap {
    fn next(&mut self, wrapped: [f64; 3]) -> [f64; 3] {
        use std::f64::consts::PI;
        let [r, p, y] = wrapped;
        let near = |prev: f64, w: f64| w + 2.0 * PI * ((prev - w) / (2.0 * PI)).round();
        let best = [[r, p, y], [r + PI, PI - p, y + PI]]
            .map(|c| std::array::from_fn::<f64, 3, _>(|k| near(self.0[k], c[k])))
            .into_iter()
            .min_by(|a, b| {
                let d = |c: &[f64; 3]| (0..3).map(|k| (c[k] - self.0[k]).abs()).sum::<f64>();
                d(a).total_cmp(&d(b))
            });
        if let Some(b) = best {
            self.0 = b;
        }
        self.0
    }
}

/// What a run leaves: the final plant and controller, and what happened.
pub struct Outcome {
    /// The plant at the end.
    pub plant: Plant,
    /// The flight controller at the end.
    pub controller: FlightController,
    /// Time-stamped events: the controller's messages and refused commands.
    pub events: Vec<(f64, String)>,
}

/// What runs around the core's ticks: the network, the clock, a log. The
/// core tick (sensors, controller, plant) is the same whatever the shell,
/// so the same inputs at the same ticks give the same trajectory.
pub trait Shell {
    /// Before tick `step` (at time step * dt), after the scenario's own
    /// inputs: the shell's inputs take effect here. False ends the run.
    fn before(&mut self, step: u64, fc: &mut FlightController, plant: &mut Plant) -> bool;
    /// After the tick: what the controller read and what it said.
    fn after(
        &mut self,
        fc: &FlightController,
        plant: &Plant,
        reading: &Reading,
        events: &[FcEvent],
    );
    /// A scenario command was refused: time, s, and why.
    fn refused(&mut self, t: f64, text: String);
}

/// The headless shell: no inputs, keeps every event.
#[derive(Debug, Default)]
pub struct Headless {
    /// Time-stamped events and refusals, s.
    pub events: Vec<(f64, String)>,
}

impl Shell for Headless {
    fn before(&mut self, _: u64, _: &mut FlightController, _: &mut Plant) -> bool {
        true
    }
    fn after(&mut self, _: &FlightController, _: &Plant, _: &Reading, events: &[FcEvent]) {
        self.events
            .extend(events.iter().map(|e| (e.t, e.text.clone())));
    }
    fn refused(&mut self, t: f64, text: String) {
        self.events.push((t, text));
    }
}

/// Gives a command; a refusal goes to the shell.
fn give(fc: &mut FlightController, cmd: Command, shell: &mut impl Shell, t: f64) {
    let what = format!("{cmd:?}");
    match fc.command(cmd) {
        CommandResult::Accepted => {}
        CommandResult::Denied(why) | CommandResult::TemporarilyRejected(why) => {
            shell.refused(t, format!("command {what} refused: {why}"));
        }
    }
}

/// Flies a scenario headless: [`fly`] with the [`Headless`] shell.
pub fn run(scenario: &Scenario, sink: impl FnMut(&Row)) -> Outcome {
    let mut shell = Headless::default();
    let mut sink = sink;
    let (plant, controller) = fly(scenario, Some(&mut sink), &mut shell);
    Outcome {
        plant,
        controller,
        events: shell.events,
    }
}

/// Flies a scenario, calling `sink` (if any: without one, no rows are made,
/// not even the unwrapped angles) for every logged row (t = 0, every
/// `log_every` steps, and each stage's end). Every step the sensors sample
/// the plant and the flight controller steps; open-loop wrench stages then
/// bypass its output. Returns the plant and controller at the end.
pub fn fly(
    scenario: &Scenario,
    mut sink: Option<&mut dyn FnMut(&Row)>,
    shell: &mut impl Shell,
) -> (Plant, FlightController) {
    let s = scenario;
    let mut plant = match Plant::new(s.vehicle.clone(), s.plant, s.initial) {
        Ok(p) => p,
        Err(e) => unreachable!("validated at load: {e}"),
    };
    let mut sensors = Sensors::new(s.sensors, s.plant.dt);
    let mut fc = FlightController::new(&s.vehicle, s.params.clone());
    // Boot: the controller sees the sensors once before the first stage's
    // command, as a real one would have been running before.
    let boot = fc.step(&sensors.sample(&plant));
    debug_assert!(boot.speeds.iter().all(|v| *v == 0.0));
    let frame = s.frame;
    let euler = |q: &UnitQuaternion<f64>| {
        let (r, p, y) = q.euler_angles();
        frame.map_euler([r, p, y])
    };
    let mut unwrap = Unwrap(euler(&s.initial.attitude));
    let mut disturbance = ExternalWrench::default();
    let mut events = s.events.iter().peekable();
    let mut step: u64 = 0;

    let row = |plant: &Plant, rpy: [f64; 3], thrust: RotorVector, speeds: RotorVector| {
        let st = plant.state();
        Row {
            t: plant.time(),
            position: frame.map(st.position).into(),
            rpy,
            velocity: frame.map(st.velocity).into(),
            rates: frame.map(st.rates).into(),
            thrust: thrust.into(),
            rpm: (speeds / RPM).into(),
        }
    };

    for stage in &s.stages {
        // Open loop: (speed commands, wrench, applied to the body directly).
        let (open_loop, shown, stream) = match &stage.kind {
            StageKind::Wrench(w) => {
                let allocated = s.vehicle.pseudo_inverse() * w;
                match s.actuation {
                    Actuation::Rotors => (
                        Some((s.vehicle.speeds_for_thrusts(&allocated), *w, false)),
                        None,
                        None,
                    ),
                    Actuation::Ideal => (
                        Some((RotorVector::zeros(), *w, true)),
                        Some((allocated, s.vehicle.speeds_for_thrusts(&allocated))),
                        None,
                    ),
                }
            }
            StageKind::Setpoint(sp) => {
                let t = plant.time();
                if !fc.armed() {
                    give(&mut fc, Command::Arm { force: false }, shell, t);
                }
                give(&mut fc, Command::Offboard(*sp), shell, t);
                give(
                    &mut fc,
                    Command::SetMode(omni_control::Mode::Offboard),
                    shell,
                    t,
                );
                (None, None, Some(*sp))
            }
            StageKind::Command(c) => {
                give(&mut fc, c.clone(), shell, plant.time());
                (None, None, None)
            }
        };
        let columns = |plant: &Plant| match shown {
            Some(t) => t,
            None => (plant.rotor_thrusts(), plant.state().rotor_speeds),
        };
        let stage_start = step;
        let apply = |plant: &mut Plant, disturbance: &ExternalWrench| {
            let mut ext = *disturbance;
            if let Some((_, w, true)) = open_loop {
                ext.force_body += w.fixed_rows::<3>(0);
                ext.torque_body += w.fixed_rows::<3>(3);
            }
            plant.set_external(ext);
        };
        apply(&mut plant, &disturbance);
        if step == 0 {
            if let Some(sink) = sink.as_mut() {
                let (t, n) = columns(&plant);
                sink(&row(&plant, unwrap.0, t, n));
            }
        }
        while step < stage_start.saturating_add(stage.steps) {
            while let Some(e) = events.next_if(|e| e.step <= step) {
                match e.kind {
                    EventKind::Disturbance(d) => disturbance = d,
                    EventKind::RotorFailure(i) => plant.set_rotor_failed(i, true),
                    EventKind::RotorRepair(i) => {
                        plant.set_rotor_failed(i, false);
                        // The motor works again: the controller takes it back.
                        fc.command(Command::RotorRepaired(i));
                    }
                }
                apply(&mut plant, &disturbance);
            }
            if let Some(sp) = stream {
                fc.command(Command::Offboard(sp));
            }
            if !shell.before(step, &mut fc, &mut plant) {
                return (plant, fc);
            }
            let reading = sensors.sample(&plant);
            let out = fc.step(&reading);
            let said = fc.take_events();
            match open_loop {
                Some((speeds, _, _)) => plant.step(&speeds),
                None => plant.step(&out.speeds),
            }
            shell.after(&fc, &plant, &reading, &said);
            step += 1;
            if let Some(sink) = sink.as_mut() {
                // Every step, so that the angles stay continuous between rows.
                let rpy = unwrap.next(euler(&plant.state().attitude));
                if step.is_multiple_of(s.log_every)
                    || step == stage_start.saturating_add(stage.steps)
                {
                    let (t, n) = columns(&plant);
                    sink(&row(&plant, rpy, t, n));
                }
            }
        }
    }
    (plant, fc)
}

#[cfg(test)]
mod tests {
    use super::Unwrap;
    use nalgebra::UnitQuaternion;

    #[test]
    fn euler_angles_stay_continuous_through_a_full_pitch_loop_and_roll_turns() {
        // A pure pitch loop passes pitch 90 degrees, where ZYX roll and yaw
        // would jump by pi; and a double roll passes the 2 pi wrap.
        for (axis, turns) in [(1usize, 1.0), (0usize, 2.0)] {
            let mut u = Unwrap([0.0; 3]);
            let mut prev = [0.0; 3];
            let n = 3600;
            for k in 1..=n {
                let a = turns * 2.0 * std::f64::consts::PI * f64::from(k) / f64::from(n);
                let mut rpy = [0.0; 3];
                rpy[axis] = a;
                let q = UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]);
                let (r, p, y) = q.euler_angles();
                let got = u.next([r, p, y]);
                for i in 0..3 {
                    assert!(
                        (got[i] - prev[i]).abs() < 0.01,
                        "axis {axis} step {k}: {got:?} after {prev:?}"
                    );
                }
                prev = got;
                let back = UnitQuaternion::from_euler_angles(got[0], got[1], got[2]);
                assert!(back.angle_to(&q) < 1e-9, "same attitude");
            }
            assert!(
                (prev[axis].abs() - turns * 2.0 * std::f64::consts::PI).abs() < 1e-6 || axis == 1,
                "{prev:?}"
            );
        }
    }
}
