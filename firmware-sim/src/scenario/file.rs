//! The scenario file (TOML): parsed, checked, and turned into NED/FRD.
//! Every error names the field and its line.

use std::path::Path;

use nalgebra::{UnitQuaternion, Vector3};
use omni_control::params::Params;
use omni_control::setpoint::{Rotation, Setpoint, Translation};
use omni_control::Command;
use omni_model::file::Three;
use omni_model::file::{parse_toml, vec3};
use omni_model::{FileError, Finite, Frame, RotorVector, Vehicle, Wrench, GRAVITY};
use omni_plant::sensors::SensorConfig;
use omni_plant::{ExternalWrench, Plant, PlantConfig, State};
use serde::Deserialize;

use super::{Actuation, Event, EventKind, Scenario, Stage, StageKind};

mod world;
use world::{RawOverrides, RawWind};

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawInitial {
    position: Option<Three>,
    attitude: Option<Three>,
    velocity: Option<Three>,
    rates: Option<Three>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawWrench {
    #[serde(default)]
    force: Option<Three>,
    #[serde(default)]
    torque: Option<Three>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawSetpoint {
    position: Option<Three>,
    velocity: Option<Three>,
    force: Option<Three>,
    attitude: Option<Three>,
    rates: Option<Three>,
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
    mission: Option<String>,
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
    wind: Option<RawWind>,
    #[serde(default)]
    params: std::collections::BTreeMap<String, Finite>,
    #[serde(default)]
    fleet: Vec<super::fleet::RawSeat>,
}

/// The plant's step, s: the controller runs at it, and is tuned for 1 kHz.
pub const DT_RANGE: (f64, f64) = (1e-4, 5e-3);

/// What a setpoint may ask (`Setpoint::refusal`).
const SETPOINT_RANGE: &str = "position within 10 km, speed 100 m/s, rates 50 rad/s, force 10 kN";

fn triple(v: Option<Three>) -> Vector3<f64> {
    v.map_or_else(Vector3::zeros, vec3)
}

/// The file being read: its text and name, for errors at a field's line.
struct Src<'a> {
    src: &'a str,
    origin: &'a str,
    frame: Frame,
    dt: f64,
    /// The scenario's folder: relative paths in it start there.
    dir: Option<&'a Path>,
}

impl Src<'_> {
    fn err(&self, field: &str, msg: String) -> FileError {
        FileError::at(self.origin, self.src, field, msg)
    }

    /// A number inside its physical range (README, "Bad input").
    fn within(
        &self,
        field: &str,
        v: f64,
        (lo, hi): (f64, f64),
        unit: &str,
    ) -> Result<(), FileError> {
        if (lo..=hi).contains(&v) {
            return Ok(());
        }
        Err(self.err(field, format!("must be in [{lo}, {hi}] {unit}, got {v:e}")))
    }

    /// A vector no longer than `max`.
    fn at_most(
        &self,
        field: &str,
        v: Option<Three>,
        max: f64,
        unit: &str,
    ) -> Result<(), FileError> {
        let n = v.map_or(0.0, |v| vec3(v).norm());
        if n <= max {
            return Ok(());
        }
        Err(self.err(
            field,
            format!("must be at most {max} {unit} long, got {n:e}"),
        ))
    }

    /// A time as a whole number of steps.
    fn steps(&self, field: &str, seconds: f64) -> Result<u64, FileError> {
        let dt = self.dt;
        let n = (seconds / dt).round();
        if !(seconds >= 0.0) || (n * dt - seconds).abs() > 1e-9 * seconds.max(1.0) {
            let msg = format!("must be a non-negative multiple of dt = {dt} s, got {seconds}");
            return Err(self.err(field, msg));
        }
        Ok(n as u64)
    }

    /// The initial state, checked against the ground.
    fn initial<const N: usize>(
        &self,
        i: &RawInitial,
        vehicle: &Vehicle<N>,
        plant: PlantConfig,
    ) -> Result<State<N>, FileError> {
        self.at_most("initial.position", i.position, 1e4, "m")?;
        self.at_most("initial.velocity", i.velocity, 100.0, "m/s")?;
        self.at_most("initial.rates", i.rates, 50.0, "rad/s")?;
        let frame = self.frame;
        let [r, p, y] = {
            let a = triple(i.attitude);
            frame.map_euler([a.x, a.y, a.z])
        };
        let initial = State {
            position: match i.position {
                Some(p) => frame.map(vec3(p)),
                None => State::resting(vehicle).position,
            },
            attitude: UnitQuaternion::from_euler_angles(r, p, y),
            velocity: frame.map(triple(i.velocity)),
            rates: frame.map(triple(i.rates)),
            rotor_speeds: RotorVector::<N>::zeros(),
        };
        Plant::new(vehicle.clone(), plant, initial)
            .map_err(|e| self.err("initial.position", e.to_string()))?;
        Ok(initial)
    }

    /// A mission stage's `.plan` file (relative to the scenario's folder).
    fn mission(
        &self,
        field: &str,
        file: &str,
        home: (&Params, f64),
    ) -> Result<StageKind, FileError> {
        let path = self
            .dir
            .map_or_else(|| Path::new(file).to_path_buf(), |d| d.join(file));
        let text = std::fs::read_to_string(&path)
            .map_err(|e| self.err(field, format!("cannot read {}: {e}", path.display())))?;
        let plan = super::plan::read(&text, home.0, home.1)
            .map_err(|e| self.err(field, format!("{}: {e}", path.display())))?;
        Ok(StageKind::Mission(plan))
    }

    /// Stage `k` (`home`: the parameters and home's NED z, m, a mission's
    /// positions are converted with).
    fn stage(&self, k: usize, s: &RawStage, home: (&Params, f64)) -> Result<Stage, FileError> {
        let steps = self.steps(&format!("stages[{k}].duration"), s.duration.0)?;
        let field = |f: &str| format!("stages[{k}].{f}");
        let kinds = [
            s.wrench.is_some(),
            s.setpoint.is_some(),
            s.command.is_some(),
            s.mission.is_some(),
        ];
        if kinds.iter().filter(|x| **x).count() != 1 {
            let msg = "a stage holds exactly one of `wrench = { force, torque }`, `setpoint = { .. }`, `command = \"..\"`, `mission = \"FILE.plan\"`";
            return Err(self.err(&format!("stages[{k}]"), msg.into()));
        }
        if s.altitude.is_some() && s.command != Some(RawCommand::Takeoff) {
            let msg = "only a `takeoff` command takes an altitude".into();
            return Err(self.err(&field("altitude"), msg));
        }
        let frame = self.frame;
        let kind = if let Some(w) = &s.wrench {
            self.at_most(&field("wrench.force"), w.force, 1e4, "N")?;
            self.at_most(&field("wrench.torque"), w.torque, 1e4, "N m")?;
            let f = frame.map(triple(w.force));
            let t = frame.map(triple(w.torque));
            StageKind::Wrench(Wrench::new(f.x, f.y, f.z, t.x, t.y, t.z))
        } else if let Some(sp) = &s.setpoint {
            let setpoint = self.setpoint(sp, &field("setpoint"))?;
            if let Some(why) = setpoint.refusal() {
                let msg = format!("{why}: {SETPOINT_RANGE}");
                return Err(self.err(&field("setpoint"), msg));
            }
            StageKind::Setpoint(setpoint)
        } else if let Some(file) = &s.mission {
            self.mission(&field("mission"), file, home)?
        } else {
            command(s)
        };
        let name = s.name.clone().unwrap_or_else(|| format!("stage {}", k + 1));
        Ok(Stage { name, steps, kind })
    }

    /// A stage's setpoint in NED/FRD.
    fn setpoint(&self, sp: &RawSetpoint, field: &str) -> Result<Setpoint, FileError> {
        let frame = self.frame;
        let translation = match (sp.position, sp.velocity, sp.force) {
            (Some(p), v, None) => Translation::Position {
                position: frame.map(vec3(p)),
                velocity: frame.map(triple(v)),
                acceleration: Vector3::zeros(),
            },
            (None, Some(v), None) => Translation::Velocity(frame.map(vec3(v))),
            (None, None, Some(f)) => Translation::BodyForce(frame.map(vec3(f))),
            (None, None, None) => Translation::Hold,
            _ => {
                let msg = "give one of position (with an optional velocity), velocity, or force";
                return Err(self.err(field, msg.into()));
            }
        };
        let rotation = match (sp.attitude, sp.rates) {
            (Some(a), None) => {
                let [r, p, y] = frame.map_euler([a[0].0, a[1].0, a[2].0]);
                Rotation::Attitude(UnitQuaternion::from_euler_angles(r, p, y))
            }
            (None, Some(w)) => Rotation::Rates(frame.map(vec3(w))),
            (None, None) => Rotation::Hold,
            _ => return Err(self.err(field, "give attitude or rates, not both".into())),
        };
        Ok(Setpoint::Pose {
            translation,
            rotation,
        })
    }

    /// Event `k`.
    fn event(&self, k: usize, e: &RawEvent, rotors: usize) -> Result<Event, FileError> {
        let step = self.steps(&format!("events[{k}].t"), e.t.0)?;
        let rotor = |field: &str, n: usize| -> Result<usize, FileError> {
            if (1..=rotors).contains(&n) {
                Ok(n - 1)
            } else {
                let msg = format!("rotors are numbered 1 to {rotors}, got {n}");
                Err(self.err(&format!("events[{k}].{field}"), msg))
            }
        };
        let kinds = [
            e.disturbance.as_ref().map(|d| {
                let at = format!("events[{k}].disturbance");
                self.at_most(&format!("{at}.force"), d.wrench.force, 1e4, "N")?;
                self.at_most(&format!("{at}.torque"), d.wrench.torque, 1e4, "N m")?;
                Ok(EventKind::Disturbance(self.disturbance(d)))
            }),
            e.rotor_failure
                .map(|n| rotor("rotor_failure", n).map(EventKind::RotorFailure)),
            e.rotor_repair
                .map(|n| rotor("rotor_repair", n).map(EventKind::RotorRepair)),
        ];
        let mut given = kinds.into_iter().flatten();
        let (Some(kind), None) = (given.next(), given.next()) else {
            let msg =
                "an event needs exactly one of `disturbance`, `rotor_failure`, `rotor_repair`";
            return Err(self.err(&format!("events[{k}]"), msg.into()));
        };
        Ok(Event { step, kind: kind? })
    }

    fn disturbance(&self, d: &RawDisturbance) -> ExternalWrench {
        let f = self.frame.map(triple(d.wrench.force));
        let t = self.frame.map(triple(d.wrench.torque));
        match d.frame {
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
        }
    }

    fn params(&self, raw: &RawScenario) -> Result<Params, FileError> {
        let mut p = Params::default();
        for (name, v) in &raw.params {
            p.set_named(name, v.0)
                .map_err(|e| self.err(&format!("params.{name}"), e.to_string()))?;
        }
        Ok(p)
    }
}

/// A stage's command (given once at its start), or a wait.
fn command(s: &RawStage) -> StageKind {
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
        Some(RawCommand::Wait) | None => return StageKind::Wait,
    })
}

/// The rotor count of a scenario file's vehicle (to choose the
/// `Scenario<N>` to load).
pub fn rotor_count(path: &Path) -> Result<usize, FileError> {
    let (src, origin) = (read(path)?, path.display().to_string());
    let raw: RawScenario = parse_toml(&src, &origin)?;
    let s = Src {
        src: &src,
        origin: &origin,
        frame: raw.frame,
        dt: 0.001,
        dir: path.parent(),
    };
    Ok(s.vehicle_file(&raw, path.parent())?.rotor_count())
}

/// A file's text, or the error naming it.
pub(crate) fn read(path: &Path) -> Result<String, FileError> {
    std::fs::read_to_string(path).map_err(|source| FileError::Io {
        path: path.display().to_string(),
        source,
    })
}

impl<const N: usize> Scenario<N> {
    /// Reads a scenario file; a relative `vehicle` path is taken from its folder.
    pub fn from_file(path: &Path) -> Result<Scenario<N>, FileError> {
        Scenario::<N>::from_toml(&read(path)?, &path.display().to_string(), path.parent())
    }

    /// Parses and validates a scenario's text; `origin` names it in errors.
    pub fn from_toml(
        src: &str,
        origin: &str,
        dir: Option<&Path>,
    ) -> Result<Scenario<N>, FileError> {
        let raw: RawScenario = parse_toml(src, origin)?;
        let _ = &raw.description;
        let dt = raw.dt.map_or(0.001, |d| d.0);
        let s = Src {
            src,
            origin,
            frame: raw.frame,
            dt,
            dir,
        };
        s.within(
            "dt",
            dt,
            DT_RANGE,
            "s (the controller runs at the plant's step)",
        )?;
        let vehicle = s.vehicle::<N>(&raw, dir)?;
        let log_every = s.steps("log_interval", raw.log_interval.map_or(0.01, |l| l.0))?;
        if log_every == 0 {
            return Err(s.err("log_interval", "must be at least one step".into()));
        }
        let gravity = raw.gravity.map_or(GRAVITY, |g| g.0);
        s.within("gravity", gravity, (0.0, 30.0), "m/s^2")?;
        let plant = PlantConfig {
            dt,
            gravity,
            ground: true,
        };
        let initial = s.initial(&raw.initial, &vehicle, plant)?;
        if raw.stages.is_empty() {
            return Err(s.err("stages", "a scenario needs at least one stage".into()));
        }
        let params = s.params(&raw)?;
        let home = (&params, initial.position.z);
        let stages = raw
            .stages
            .iter()
            .enumerate()
            .map(|(k, st)| s.stage(k, st, home));
        let stages = stages.collect::<Result<Vec<_>, _>>()?;
        let events = raw.events.iter().enumerate().map(|(k, e)| s.event(k, e, N));
        let mut events = events.collect::<Result<Vec<_>, _>>()?;
        let end: u64 = stages.iter().map(|st| st.steps).sum();
        if let Some(k) = events.iter().position(|e| e.step > end) {
            let msg = format!("is after the scenario's end, {} s", end as f64 * dt);
            return Err(s.err(&format!("events[{k}].t"), msg));
        }
        events.sort_by_key(|e| e.step);
        let seed = raw.seed.unwrap_or(1);
        let sensors = match raw.sensors {
            RawSensors::Ideal => SensorConfig::default(),
            RawSensors::Noisy => SensorConfig::noisy(),
        };
        Ok(Scenario {
            name: raw.name.clone().unwrap_or_else(|| "scenario".into()),
            frame: raw.frame,
            plant,
            log_every,
            actuation: raw.wrench_actuation,
            vehicle,
            truth: None,
            initial,
            stages,
            events,
            params,
            sensors: SensorConfig { seed, ..sensors },
            wind: s.wind(raw.wind.as_ref(), seed)?,
            fleet: super::fleet::seats(&raw.fleet, raw.frame, |f, m| s.err(f, m))?,
        })
    }
}
