//! `--ulog FILE`: the flight as a ULog file with PX4's topics (PX4 v1.15's
//! message definitions, [`omni_ulog::px4`]), for PX4's log tools (pyulog,
//! Flight Review, PlotJuggler). Written by the shell around any runner
//! ([`Logged`]): the definitions and the parameters before the first tick,
//! then every topic at [`FAST_HZ`] (status and battery at [`SLOW_HZ`] and
//! on a change of arming or mode), what the controller said as logged
//! strings, parameter changes as they happen, a sync marker every second.
//! Flushed every [`FLUSH_EVERY`] s of simulation time, so a killed run
//! leaves a file that reads up to its last flush.

pub mod topics;

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use anyhow::Context;
use omni_control::params::ParamType;
use omni_control::{Event as FcEvent, Mode};
use omni_sim::Tick;
use omni_ulog::px4::*;
use omni_ulog::{Level, Topic, UlogError, Value, Writer};

use crate::scenario::Shell;
use topics::{us, Since};

/// Rate of the state, setpoint, actuator and sensor topics, Hz.
pub const FAST_HZ: f64 = 100.0;
/// Rate of `vehicle_status` and `battery_status` (also on every change of arming or mode), Hz.
pub const SLOW_HZ: f64 = 10.0;
/// Simulation time between flushes to the file, s.
pub const FLUSH_EVERY: f64 = 0.1;

/// The subscriptions, one per topic.
struct Topics {
    position: Topic<VehicleLocalPosition>,
    attitude: Topic<VehicleAttitude>,
    rates: Topic<VehicleAngularVelocity>,
    position_truth: Topic<VehicleLocalPosition>,
    attitude_truth: Topic<VehicleAttitude>,
    rates_truth: Topic<VehicleAngularVelocity>,
    trajectory: Topic<TrajectorySetpoint>,
    position_sp: Topic<VehicleLocalPositionSetpoint>,
    attitude_sp: Topic<VehicleAttitudeSetpoint>,
    thrust: Topic<VehicleThrustSetpoint>,
    torque: Topic<VehicleTorqueSetpoint>,
    motors: Topic<ActuatorMotors>,
    escs: Topic<EscStatus>,
    status: Topic<VehicleStatus>,
    battery: Topic<BatteryStatus>,
    imu: Topic<SensorCombined>,
}

/// The ground-truth topics: PX4's names, the estimate's message types.
const POSITION_TRUTH: &str = "vehicle_local_position_groundtruth";
const ATTITUDE_TRUTH: &str = "vehicle_attitude_groundtruth";
const RATES_TRUTH: &str = "vehicle_angular_velocity_groundtruth";

/// A ULog file being written; its first write error ends the run.
pub struct FlightLog {
    path: PathBuf,
    w: Writer<BufWriter<File>>,
    topics: Option<Topics>,
    error: Option<UlogError>,
    /// Ticks between fast samples, slow samples, flushes, syncs.
    every: [u64; 4],
    /// The parameters' revision and values last logged.
    params: (u64, Vec<f64>),
    /// What the last vehicle_status said: armed, mode.
    said: Option<(bool, Mode)>,
    since: Since,
    airborne: bool,
    esc_counter: u16,
    dt_us: u32,
    /// Lines noted before the definitions were written: time, us; text.
    pending: Vec<(u64, String)>,
}

impl FlightLog {
    /// Creates the file and writes the header; the rest waits for the first tick.
    pub fn create(path: &Path, dt: f64) -> anyhow::Result<FlightLog> {
        let f = File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
        let w = Writer::new(BufWriter::new(f), 0)
            .with_context(|| format!("cannot write {}", path.display()))?;
        let ticks = |s: f64| ((s / dt).round() as u64).max(1);
        Ok(FlightLog {
            path: path.to_path_buf(),
            w,
            topics: None,
            error: None,
            every: [
                ticks(1.0 / FAST_HZ),
                ticks(1.0 / SLOW_HZ),
                ticks(FLUSH_EVERY),
                ticks(1.0),
            ],
            params: (u64::MAX, Vec::new()),
            said: None,
            since: Since::default(),
            airborne: false,
            esc_counter: 0,
            dt_us: (dt * 1e6).round() as u32,
            pending: Vec::new(),
        })
    }

    /// Whether a write failed (the run ends).
    pub fn failed(&self) -> bool {
        self.error.is_some()
    }

    /// Keeps the first error.
    fn keep(&mut self, r: Result<(), UlogError>) {
        if let (Err(e), None) = (r, &self.error) {
            self.error = Some(e);
        }
    }

    /// The definitions: info, formats, the parameters' initial values, the subscriptions.
    fn begin<const N: usize>(&mut self, tick: &Tick<N>) -> Result<Topics, UlogError> {
        let w = &mut self.w;
        w.info_str("sys_name", "omni-sitl")?;
        w.info_str("ver_hw", "SITL")?;
        w.info_str("ver_sw", env!("CARGO_PKG_VERSION"))?;
        w.info_str("px4_msgs_release", RELEASE)?;
        w.info_u32("ver_sw_release", 0)?;
        w.define::<VehicleLocalPosition>()?;
        w.define::<VehicleAttitude>()?;
        w.define::<VehicleAngularVelocity>()?;
        w.define_as::<VehicleLocalPosition>(POSITION_TRUTH)?;
        w.define_as::<VehicleAttitude>(ATTITUDE_TRUTH)?;
        w.define_as::<VehicleAngularVelocity>(RATES_TRUTH)?;
        w.define::<TrajectorySetpoint>()?;
        w.define::<VehicleLocalPositionSetpoint>()?;
        w.define::<VehicleAttitudeSetpoint>()?;
        w.define::<VehicleThrustSetpoint>()?;
        w.define::<VehicleTorqueSetpoint>()?;
        w.define::<ActuatorMotors>()?;
        w.define::<EscStatus>()?;
        w.define::<VehicleStatus>()?;
        w.define::<BatteryStatus>()?;
        w.define::<SensorCombined>()?;
        self.log_params(tick.controller().params())?;
        let w = &mut self.w;
        Ok(Topics {
            position: w.subscribe(0)?,
            attitude: w.subscribe(0)?,
            rates: w.subscribe(0)?,
            position_truth: w.subscribe_as(POSITION_TRUTH, 0)?,
            attitude_truth: w.subscribe_as(ATTITUDE_TRUTH, 0)?,
            rates_truth: w.subscribe_as(RATES_TRUTH, 0)?,
            trajectory: w.subscribe(0)?,
            position_sp: w.subscribe(0)?,
            attitude_sp: w.subscribe(0)?,
            thrust: w.subscribe(0)?,
            torque: w.subscribe(0)?,
            motors: w.subscribe(0)?,
            escs: w.subscribe(0)?,
            status: w.subscribe(0)?,
            battery: w.subscribe(0)?,
            imu: w.subscribe(0)?,
        })
    }

    /// Every parameter whose value differs from the last logged (all, the first time).
    fn log_params(&mut self, p: &omni_control::params::Params) -> Result<(), UlogError> {
        if p.revision() == self.params.0 {
            return Ok(());
        }
        let first = self.params.1.is_empty();
        let mut values = Vec::new();
        for (k, (spec, v)) in p.iter().enumerate() {
            values.push(v);
            if first || self.params.1.get(k) != Some(&v) {
                let value = match spec.ty {
                    ParamType::Int => Value::Int(v as i32),
                    ParamType::Float => Value::Float(v as f32),
                };
                self.w.param(spec.name, value)?;
            }
        }
        self.params = (p.revision(), values);
        Ok(())
    }

    /// The vehicle at tick number `step` (its time in the tick), and what
    /// the controller said during it.
    pub fn record<const N: usize>(&mut self, step: u64, tick: &Tick<N>, said: &[FcEvent]) {
        let r = self.try_record(step, tick, said);
        self.keep(r);
    }

    fn try_record<const N: usize>(
        &mut self,
        step: u64,
        tick: &Tick<N>,
        said: &[FcEvent],
    ) -> Result<(), UlogError> {
        if self.error.is_some() {
            return Ok(());
        }
        let topics = match self.topics.take() {
            Some(t) => t,
            None => {
                let t = self.begin(tick)?;
                for (at, text) in std::mem::take(&mut self.pending) {
                    self.w.log(Level::Warning, at, &text)?;
                }
                t
            }
        };
        let r = self.samples(step, tick, said, &topics);
        self.topics = Some(topics);
        r
    }

    fn samples<const N: usize>(
        &mut self,
        step: u64,
        tick: &Tick<N>,
        said: &[FcEvent],
        t: &Topics,
    ) -> Result<(), UlogError> {
        let ts = us(tick.time());
        let fc = tick.controller();
        self.log_params(fc.params())?;
        for e in said {
            let level = if e.warning {
                Level::Warning
            } else {
                Level::Info
            };
            self.w.log(level, us(e.t), &e.text)?;
        }
        let [fast, slow, flush, sync] = self.every;
        if step.is_multiple_of(fast) {
            let w = &mut self.w;
            let (p, a, r) = topics::estimate(tick, ts);
            w.write(&t.position, &p)?;
            w.write(&t.attitude, &a)?;
            w.write(&t.rates, &r)?;
            let (p, a, r) = topics::truth(tick, ts);
            w.write(&t.position_truth, &p)?;
            w.write(&t.attitude_truth, &a)?;
            w.write(&t.rates_truth, &r)?;
            let (traj, pos, att) = topics::setpoints(fc, ts);
            w.write(&t.trajectory, &traj)?;
            w.write(&t.position_sp, &pos)?;
            w.write(&t.attitude_sp, &att)?;
            let (thrust, torque) = topics::wrench(fc, ts);
            w.write(&t.thrust, &thrust)?;
            w.write(&t.torque, &torque)?;
            w.write(&t.motors, &topics::motors(tick, ts))?;
            self.esc_counter = self.esc_counter.wrapping_add(1);
            w.write(&t.escs, &topics::escs(tick, ts, self.esc_counter))?;
            w.write(&t.imu, &topics::imu(tick, self.dt_us))?;
        }
        let now = (fc.armed(), fc.mode());
        if step.is_multiple_of(slow) || self.said != Some(now) {
            self.note_changes(ts, tick);
            self.w
                .write(&t.status, &topics::status(fc, ts, &self.since))?;
            self.w.write(&t.battery, &topics::battery(tick, ts))?;
            self.said = Some(now);
        }
        if step.is_multiple_of(sync) {
            self.w.sync()?;
        }
        if step.is_multiple_of(flush) {
            self.w.flush()?;
        }
        Ok(())
    }

    /// Arming, takeoff and mode times for vehicle_status.
    fn note_changes<const N: usize>(&mut self, ts: u64, tick: &Tick<N>) {
        let fc = tick.controller();
        let (armed, mode) = (fc.armed(), fc.mode());
        let before = self.said;
        if armed && before.is_none_or(|(a, _)| !a) {
            self.since.armed = ts;
            self.airborne = false;
        }
        if armed && !self.airborne && !tick.plant().on_ground() {
            self.airborne = true;
            self.since.takeoff = ts;
        }
        if before.is_none_or(|(_, m)| m != mode) {
            self.since.nav_state = ts;
        }
    }

    /// A line for the log that the controller did not say (a refused scenario command).
    pub fn note(&mut self, t: f64, text: &str) {
        if self.topics.is_none() {
            self.pending.push((us(t), text.to_string()));
            return;
        }
        let r = self.w.log(Level::Warning, us(t), text);
        self.keep(r);
    }

    /// Flushes; the first write error, naming the file.
    pub fn finish(&mut self) -> anyhow::Result<()> {
        let r = self.w.flush();
        self.keep(r);
        match self.error.take() {
            Some(e) => Err(e).with_context(|| format!("cannot write {}", self.path.display())),
            None => Ok(()),
        }
    }
}

/// A shell with a flight log: the inner shell's inputs and outputs, and
/// after each tick (and before the first) the log's samples.
pub struct Logged<'a, S> {
    /// The shell logged around.
    pub shell: &'a mut S,
    /// The log.
    pub log: &'a mut FlightLog,
}

impl<const N: usize, S: Shell<N>> Shell<N> for Logged<'_, S> {
    fn before(&mut self, step: u64, tick: &mut Tick<N>) -> bool {
        if step == 0 {
            self.log.record(0, tick, &[]);
        }
        !self.log.failed() && self.shell.before(step, tick)
    }
    fn after(&mut self, tick: &Tick<N>, said: &[FcEvent]) {
        self.shell.after(tick, said);
        let step = (tick.time() / tick.plant().config().dt).round() as u64;
        self.log.record(step, tick, said);
    }
    fn refused(&mut self, t: f64, text: String) {
        self.log.note(t, &text);
        self.shell.refused(t, text);
    }
    fn diverged(&mut self, t: f64) {
        self.log.note(t, "simulation diverged: state not finite");
        self.shell.diverged(t);
    }
}
