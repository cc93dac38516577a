//! The one loop every runner flies: stages and events around the core
//! [`Tick`], with a [`Shell`] (network, clock, logs) before and after each
//! tick; and the CSV rows it logs.

use nalgebra::UnitQuaternion;
use omni_control::{Command, CommandResult, Event as FcEvent, FlightController, Mode};
use omni_model::{RotorVector, RPM};
use omni_plant::{ExternalWrench, Plant};
use omni_sim::Tick;

use super::{Actuation, EventKind, Scenario, Stage, StageKind};

/// One CSV row, in the scenario's frame, for `N` rotors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row<const N: usize = 8> {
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
    pub thrust: [f64; N],
    /// Rotor speeds, rpm (signed).
    pub rpm: [f64; N],
}

/// The CSV header matching [`Row::csv`] for `rotors` rotors:
/// `t,px,py,pz,roll,pitch,yaw,u,v,w,p,q,r,f1..fN,n1..nN`.
pub fn csv_header(rotors: usize) -> String {
    let mut h = String::from("t,px,py,pz,roll,pitch,yaw,u,v,w,p,q,r");
    for i in 1..=rotors {
        h += &format!(",f{i}");
    }
    for i in 1..=rotors {
        h += &format!(",n{i}");
    }
    h
}

impl<const N: usize> Row<N> {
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

/// What a run leaves: the final tick (plant, controller, battery) and what happened.
pub struct Outcome<const N: usize = 8> {
    /// The simulated vehicle at the end.
    pub tick: Tick<N>,
    /// Time-stamped events: the controller's messages and refused commands.
    pub events: Vec<(f64, String)>,
    /// When the state turned non-finite and the run stopped, s.
    pub diverged: Option<f64>,
}

/// What runs around the core's ticks: the network, the clock, a log. The
/// core tick is the same whatever the shell, so the same inputs at the same
/// ticks give the same trajectory.
pub trait Shell<const N: usize> {
    /// Before tick `step` (at time step * dt), after the scenario's own
    /// inputs: the shell's inputs take effect here. False ends the run.
    fn before(&mut self, step: u64, tick: &mut Tick<N>) -> bool;
    /// After the tick: the vehicle as it is now, and what the controller said.
    fn after(&mut self, tick: &Tick<N>, events: &[FcEvent]);
    /// A scenario command was refused: time, s, and why.
    fn refused(&mut self, t: f64, text: String);
    /// The plant's state turned non-finite at time `t`, s: the run ends.
    fn diverged(&mut self, t: f64);
}

/// The headless shell: no inputs, keeps every event; ends the run when
/// `stop` is set (a write error of the caller's) or on SIGINT/SIGTERM.
#[derive(Debug, Default)]
pub struct Headless {
    /// Time-stamped events and refusals, s.
    pub events: Vec<(f64, String)>,
    /// Set to end the run before the next tick.
    pub stop: std::rc::Rc<std::cell::Cell<bool>>,
    /// When the state turned non-finite, s.
    pub diverged: Option<f64>,
}

impl<const N: usize> Shell<N> for Headless {
    fn before(&mut self, _: u64, _: &mut Tick<N>) -> bool {
        !self.stop.get() && !crate::signals::stop_requested()
    }
    fn after(&mut self, _: &Tick<N>, events: &[FcEvent]) {
        self.events
            .extend(events.iter().map(|e| (e.t, e.text.clone())));
    }
    fn refused(&mut self, t: f64, text: String) {
        self.events.push((t, text));
    }

    fn diverged(&mut self, t: f64) {
        self.diverged = Some(t);
    }
}

/// Gives a command; a refusal goes to the shell.
fn give<const N: usize>(
    fc: &mut FlightController<N>,
    cmd: Command,
    shell: &mut impl Shell<N>,
    t: f64,
) {
    let what = format!("{cmd:?}");
    match fc.command(cmd) {
        CommandResult::Accepted => {}
        CommandResult::Denied(why) | CommandResult::TemporarilyRejected(why) => {
            shell.refused(t, format!("command {what} refused: {why}"));
        }
    }
}

/// Flies a scenario headless: [`fly`] with the [`Headless`] shell.
pub fn run<const N: usize>(scenario: &Scenario<N>, sink: impl FnMut(&Row<N>)) -> Outcome<N> {
    run_until(scenario, sink, Default::default(), None)
}

/// [`run`], ended early when `stop` is set (by the sink, say on a write
/// error), by SIGINT/SIGTERM or by a failed write of the flight log, if
/// one is kept.
pub fn run_until<const N: usize>(
    scenario: &Scenario<N>,
    sink: impl FnMut(&Row<N>),
    stop: std::rc::Rc<std::cell::Cell<bool>>,
    log: Option<&mut crate::flight_log::FlightLog>,
) -> Outcome<N> {
    let mut shell = Headless {
        stop,
        ..Headless::default()
    };
    let mut sink = sink;
    let tick = match log {
        Some(log) => {
            let mut logged = crate::flight_log::Logged {
                shell: &mut shell,
                log,
            };
            fly(scenario, Some(&mut sink), &mut logged)
        }
        None => fly(scenario, Some(&mut sink), &mut shell),
    };
    Outcome {
        tick,
        events: shell.events,
        diverged: shell.diverged,
    }
}

/// How a stage drives the tick.
#[derive(Clone, Copy)]
struct Drive<const N: usize> {
    /// Open loop: rotor speed commands (rad/s) that bypass the controller.
    open_loop: Option<RotorVector<N>>,
    /// The paper's ideal actuation: this wrench on the body directly.
    ideal: Option<omni_model::Wrench>,
    /// The CSV's rotor columns when the rotors do not show the stage (ideal).
    shown: Option<(RotorVector<N>, RotorVector<N>)>,
    /// A setpoint streamed every step.
    stream: Option<omni_control::setpoint::Setpoint>,
}

/// Starts a stage: its command given, its wrench or setpoint prepared.
fn begin<const N: usize>(
    stage: &Stage,
    s: &Scenario<N>,
    tick: &mut Tick<N>,
    shell: &mut impl Shell<N>,
) -> Drive<N> {
    let mut d = Drive {
        open_loop: None,
        ideal: None,
        shown: None,
        stream: None,
    };
    let t = tick.time();
    match &stage.kind {
        StageKind::Wrench(w) => {
            let allocated = s.vehicle.pseudo_inverse() * w;
            match s.actuation {
                Actuation::Rotors => d.open_loop = Some(s.vehicle.speeds_for_thrusts(&allocated)),
                Actuation::Ideal => {
                    d.open_loop = Some(RotorVector::<N>::zeros());
                    d.ideal = Some(*w);
                    d.shown = Some((allocated, s.vehicle.speeds_for_thrusts(&allocated)));
                }
            }
        }
        StageKind::Setpoint(sp) => {
            let fc = tick.controller_mut();
            if !fc.armed() {
                give(fc, Command::Arm { force: false }, shell, t);
            }
            give(fc, Command::Offboard(*sp), shell, t);
            give(fc, Command::SetMode(Mode::Offboard), shell, t);
            d.stream = Some(*sp);
        }
        StageKind::Command(c) => give(tick.controller_mut(), c.clone(), shell, t),
        StageKind::Mission(plan) => {
            let fc = tick.controller_mut();
            give(fc, Command::UploadMission(plan.clone()), shell, t);
            if !fc.armed() {
                give(fc, Command::Arm { force: false }, shell, t);
            }
            give(fc, Command::StartMission, shell, t);
        }
        StageKind::Wait => {}
    }
    d
}

/// The disturbance, plus the ideal stage's wrench, on the plant.
fn apply<const N: usize>(plant: &mut Plant<N>, disturbance: &ExternalWrench, d: &Drive<N>) {
    let mut ext = *disturbance;
    if let Some(w) = d.ideal {
        ext.force_body += w.fixed_rows::<3>(0);
        ext.torque_body += w.fixed_rows::<3>(3);
    }
    plant.set_external(ext);
}

/// The CSV rows of a run, with continuous Euler angles.
struct Log<'a, const N: usize> {
    sink: Option<&'a mut dyn FnMut(&Row<N>)>,
    frame: omni_model::Frame,
    unwrap: Unwrap,
}

impl<const N: usize> Log<'_, N> {
    fn euler(&self, q: &UnitQuaternion<f64>) -> [f64; 3] {
        let (r, p, y) = q.euler_angles();
        self.frame.map_euler([r, p, y])
    }

    /// A row of the plant now (rotor columns as the stage shows them).
    fn row(&mut self, plant: &Plant<N>, rpy: [f64; 3], d: &Drive<N>) {
        let Some(sink) = self.sink.as_mut() else {
            return;
        };
        let (thrust, speeds) = d
            .shown
            .unwrap_or_else(|| (plant.rotor_thrusts(), plant.state().rotor_speeds));
        let st = plant.state();
        let frame = self.frame;
        sink(&Row {
            t: plant.time(),
            position: frame.map(st.position).into(),
            rpy,
            velocity: frame.map(st.velocity).into(),
            rates: frame.map(st.rates).into(),
            thrust: thrust.into(),
            rpm: (speeds / RPM).into(),
        });
    }

    /// After a step: angles unwrapped (every step, so that they stay
    /// continuous between rows), a row when one is due.
    fn stepped(&mut self, plant: &Plant<N>, due: bool, d: &Drive<N>) {
        if self.sink.is_none() {
            return;
        }
        let rpy = self.unwrap.next(self.euler(&plant.state().attitude));
        if due {
            self.row(plant, rpy, d);
        }
    }
}

/// Flies a scenario, calling `sink` (if any: without one, no rows are made,
/// not even the unwrapped angles) for every logged row (t = 0, every
/// `log_every` steps, and each stage's end). Before each tick: the events
/// due, the stage's streamed setpoint, the shell's inputs; then the tick
/// (open-loop wrench stages bypass the controller's output); then the
/// shell. Returns the vehicle at the end.
pub fn fly<'a, const N: usize>(
    scenario: &'a Scenario<N>,
    sink: Option<&'a mut dyn FnMut(&Row<N>)>,
    shell: &mut impl Shell<N>,
) -> Tick<N> {
    let mut flight = Flight::new(scenario, sink);
    while flight.step(shell) {}
    flight.tick
}

/// A scenario in flight, one tick at a time ([`Flight::step`]), so that
/// several vehicles can fly on one clock: [`fly`] is one of them alone.
pub struct Flight<'a, const N: usize> {
    s: &'a Scenario<N>,
    /// The simulated vehicle.
    pub tick: Tick<N>,
    log: Log<'a, N>,
    disturbance: ExternalWrench,
    /// Index of the next event.
    event: usize,
    step: u64,
    /// The stage under way (its index, its drive, its last step), if begun.
    stage: Option<(usize, Drive<N>, u64)>,
}

impl<'a, const N: usize> Flight<'a, N> {
    /// The scenario at its start (nothing flown yet).
    pub fn new(scenario: &'a Scenario<N>, sink: Option<&'a mut dyn FnMut(&Row<N>)>) -> Self {
        let s = scenario;
        let truth = s.truth.as_ref().unwrap_or(&s.vehicle);
        let (plant, initial, sensors) = (s.plant, s.initial, s.sensors);
        let mut tick =
            match Tick::with_model(truth, &s.vehicle, plant, initial, sensors, s.params.clone()) {
                Ok(t) => t,
                Err(e) => unreachable!("validated at load: {e}"),
            };
        if s.wind != omni_plant::wind::WindConfig::default() {
            tick.plant_mut().set_wind(s.wind);
        }
        let mut log = Log {
            sink,
            frame: s.frame,
            unwrap: Unwrap([0.0; 3]),
        };
        log.unwrap = Unwrap(log.euler(&s.initial.attitude));
        Flight {
            s,
            tick,
            log,
            disturbance: ExternalWrench::default(),
            event: 0,
            step: 0,
            stage: None,
        }
    }

    /// The stage that flies the next tick (begun when its turn comes), or
    /// None when the scenario is over.
    fn stage(&mut self, shell: &mut impl Shell<N>) -> Option<Drive<N>> {
        loop {
            let next = match self.stage {
                Some((_, d, end)) if self.step < end => return Some(d),
                Some((k, _, _)) => k + 1,
                None => 0,
            };
            let stage = self.s.stages.get(next)?;
            let d = begin(stage, self.s, &mut self.tick, shell);
            apply(self.tick.plant_mut(), &self.disturbance, &d);
            if self.step == 0 {
                self.log.row(self.tick.plant(), self.log.unwrap.0, &d);
            }
            self.stage = Some((next, d, self.step.saturating_add(stage.steps)));
        }
    }

    /// One tick: false when the flight is over (the scenario's end, the
    /// shell ended it, or the state turned non-finite).
    pub fn step(&mut self, shell: &mut impl Shell<N>) -> bool {
        let Some(d) = self.stage(shell) else {
            return false;
        };
        let tick = &mut self.tick;
        while let Some(e) = self
            .s
            .events
            .get(self.event)
            .filter(|e| e.step <= self.step)
        {
            self.event += 1;
            match e.kind {
                EventKind::Disturbance(w) => self.disturbance = w,
                EventKind::RotorFailure(i) => tick.set_rotor_failed(i, true),
                EventKind::RotorRepair(i) => tick.set_rotor_failed(i, false),
            }
            apply(tick.plant_mut(), &self.disturbance, &d);
        }
        if let Some(sp) = d.stream {
            tick.controller_mut().command(Command::Offboard(sp));
        }
        if !shell.before(self.step, tick) {
            return false;
        }
        tick.step(d.open_loop.as_ref());
        let st = tick.plant().state();
        // NaN and infinities reach position, velocity and rates within
        // the step; their sum is finite only if each of them is.
        if !(st.position.sum() + st.velocity.sum() + st.rates.sum()).is_finite() {
            shell.diverged(tick.time());
            return false;
        }
        let said = tick.take_events();
        shell.after(tick, &said);
        self.step += 1;
        let end = self.stage.map_or(0, |(_, _, end)| end);
        let due = self.step.is_multiple_of(self.s.log_every) || self.step == end;
        self.log.stepped(self.tick.plant(), due, &d);
        true
    }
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
