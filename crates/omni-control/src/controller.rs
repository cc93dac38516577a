//! The flight controller: its parts and the order they run in each step.
//! Commands are applied between steps ([`FlightController::command`]).

use nalgebra::{UnitQuaternion, Vector3};
use omni_alloc::analysis::{hover, Hover};
use omni_alloc::{Allocator, Method};
use omni_model::sensing::{BatteryReading, Reading};
use omni_model::{RotorVector, Vehicle, Wrench, GRAVITY};

use crate::commander::{Commander, FailsafeAction, LandDetector};
use crate::demand;
use crate::estimator::{Estimate, Estimator};
use crate::failover::{Degraded, Failover, ACTION_DELAY};
use crate::failure::FailureDetector;
use crate::gains::Gains;
use crate::navigator::{Done, NavContext, Navigator};
use crate::params::{self, Params};
use crate::pose::{ForceDemand, PoseController};
use crate::reference::{AttitudeRef, PositionRef, Shaping};
use crate::setpoint::{Rotation, Translation};
use crate::topics::{LandedState, Log, Mode, Output};

mod access;
mod limits;
mod weights;

/// How much slower the position loop's poles are while the thrust is
/// vectored (`Failover::thrust_axis`): it then steers through the
/// attitude, whose reference turns at REF_ATT_W.
const VECTORED_SLOWER: f64 = 3.0;

/// What the navigator reads, borrowed field by field (so that the
/// navigator, the land detector and the log stay free to change).
macro_rules! context {
    ($fc:expr) => {{
        let g = &$fc.gains;
        NavContext {
            t: $fc.t,
            dt: $fc.dt,
            estimate: $fc.estimator.estimate(),
            home: $fc.commander.home,
            reference_position: $fc.pos_ref.position,
            reference_velocity: $fc.pos_ref.velocity,
            reference_attitude: $fc.att_ref.attitude,
            offboard: $fc.commander.offboard.as_ref().map(|(sp, _)| sp),
            sticks: $fc.commander.sticks_fresh($fc.t, g.failsafe.sticks_timeout),
            rally: &$fc.commander.rally,
            settings: g.nav,
        }
    }};
}

/// The flight controller of a vehicle of `N` rotors.
pub struct FlightController<const N: usize = 8> {
    pub(crate) vehicle: Vehicle<N>,
    pub(crate) params: Params,
    pub(crate) gains: Gains,
    pub(crate) estimator: Estimator,
    pub(crate) failures: FailureDetector<N>,
    pub(crate) failover: Failover,
    /// A failure's action and when it is due, s.
    pub(crate) failure_action: Option<(f64, FailsafeAction)>,
    /// The battery as last measured.
    pub(crate) battery: BatteryReading,
    /// When the allocation last took the supply's top speed, s.
    pub(crate) supply_at: f64,
    /// The supply the failover plans with.
    pub(crate) supply_plan: crate::supply::SupplyPlan,
    /// DO_CHANGE_SPEED outside a mission: the position reference's speed
    /// limit instead of REF_VEL_MAX, m/s.
    pub(crate) speed_override: Option<f64>,
    pub(crate) commander: Commander,
    pub(crate) land: LandDetector,
    pub(crate) navigator: Navigator,
    pub(crate) pos_ref: PositionRef,
    pub(crate) att_ref: AttitudeRef,
    pose: PoseController,
    /// Whether a landing is in its last metre
    /// ([`TOUCHDOWN_LEVEL_ALT`](crate::failover::TOUCHDOWN_LEVEL_ALT)).
    touchdown: bool,
    /// Whether the vehicle sank [`SINK_ALT`](crate::failover::SINK_ALT)
    /// below its reference with rotors failed (latched while they stay
    /// failed).
    sinking: bool,
    pub(crate) alloc: Allocator<N>,
    /// The attitude the allocation's weights were last set for (None:
    /// to be set again).
    weights_for: Option<UnitQuaternion<f64>>,
    pub(crate) hover: Hover<N>,
    last: Output<N>,
    /// Rotor speeds the ESCs report, rad/s (the last reading).
    esc_speeds: RotorVector<N>,
    pub(crate) t: f64,
    pub(crate) dt: f64,
    pub(crate) log: Log,
}

impl<const N: usize> FlightController<N> {
    /// A disarmed controller in Hold for a vehicle, with parameters.
    pub fn new(vehicle: &Vehicle<N>, params: Params) -> FlightController<N> {
        let gains = Gains::read(&params);
        let mut alloc = Allocator::new(vehicle, Method::Qp);
        // The ranges in SPECS keep every weight positive and finite.
        let _ = alloc.set_weights(gains.weights);
        alloc.set_band_margin(gains.band_margin, gains.band_target);
        let hover_check = hover(vehicle, &alloc).unwrap_or(Hover {
            rpm: [0.0; N],
            margin: -1.0,
            feasible: false,
        });
        FlightController {
            vehicle: vehicle.clone(),
            gains,
            params,
            estimator: Estimator::new(GRAVITY),
            failures: FailureDetector::new(vehicle),
            failover: Failover::default(),
            failure_action: None,
            battery: BatteryReading::default(),
            supply_at: f64::NEG_INFINITY,
            supply_plan: Default::default(),
            speed_override: None,
            commander: Commander::default(),
            land: LandDetector::default(),
            navigator: Navigator::default(),
            pos_ref: PositionRef::at(Vector3::zeros()),
            att_ref: AttitudeRef::at(UnitQuaternion::identity()),
            pose: PoseController::default(),
            touchdown: false,
            sinking: false,
            alloc,
            weights_for: None,
            hover: hover_check,
            last: Output::idle(),
            esc_speeds: RotorVector::<N>::zeros(),
            t: 0.0,
            dt: 0.001,
            log: Log::default(),
        }
    }

    /// One control step on a sensor reading.
    pub fn step(&mut self, r: &Reading<N>) -> &Output<N> {
        self.dt = if r.t > self.t { r.t - self.t } else { self.dt };
        self.t = r.t;
        self.log.at(r.t);
        self.refresh_gains();
        self.estimator.update(r, &self.gains.est);
        self.detect_failures(r);
        self.follow_supply(r.battery);
        if !self.commander.armed {
            self.follow_estimate();
            if !self.commander.home_fixed && self.land.on_ground() {
                self.commander.home = self.estimator.estimate().position;
            }
            // Fixes lost and regained are told on the ground too.
            let (ages, l) = (self.estimator.fix_ages(), self.gains.failsafe);
            self.commander
                .failsafes
                .fix_loss(ages, false, &l, &mut self.log);
            return self.idle();
        }
        self.failsafes();
        let open_loop = self.navigate();
        if !self.commander.armed {
            return self.idle();
        }
        let p = &self.params;
        let (thr, trigger) = (
            p.get(params::LNDMC_FFALL_THR),
            p.get(params::LNDMC_FFALL_TTRI),
        );
        if self
            .land
            .free_fall(r.imu.accel.norm(), self.dt, thr, trigger)
        {
            self.log.say(false, "falling: in the air");
        }
        if self.land.on_ground() && open_loop.is_none() {
            // Armed on the ground, not taking off: rotors idle, references
            // follow the vehicle so that a takeoff starts from where it is.
            self.follow_estimate();
            return self.idle();
        }
        let e = *self.estimate();
        let demand = match open_loop {
            Some(w) => {
                self.pose.world_force = None; // not this tick's: not steered by
                w
            }
            None => self.track(&e),
        };
        let max_torque = self
            .failover
            .active()
            .then_some(self.gains.failover.torque_max);
        let demand = demand::spare_the_torque(demand, max_torque);
        let landing = self.land.state() == LandedState::Landing;
        let aim = self.att_ref.attitude;
        self.follow_weights(&aim);
        self.allocate(demand::spare_the_ground(demand, &e.attitude, landing))
    }

    /// The gains read again if a parameter changed since they were read.
    pub(crate) fn refresh_gains(&mut self) {
        if self.gains.revision == self.params.revision() {
            return;
        }
        let gains = Gains::read(&self.params);
        if gains.weights != self.gains.weights || gains.failed_weights != self.gains.failed_weights
        {
            self.weights_for = None;
        }
        if (gains.band_margin, gains.band_target)
            != (self.gains.band_margin, self.gains.band_target)
        {
            self.alloc
                .set_band_margin(gains.band_margin, gains.band_target);
        }
        self.gains = gains;
    }

    fn follow_estimate(&mut self) {
        let e = self.estimator.estimate();
        self.pos_ref = PositionRef::at(e.position);
        self.att_ref = AttitudeRef::at(e.attitude);
    }

    fn idle(&mut self) -> &Output<N> {
        self.pose.reset();
        self.last = Output::idle();
        &self.last
    }

    fn detect_failures(&mut self, r: &Reading<N>) {
        self.esc_speeds = r.rotor_speeds;
        let changed = self.failures.update(
            &r.rotor_speeds,
            &self.last.speeds,
            self.commander.armed,
            self.dt,
            &self.gains.failure,
            &mut self.log,
        );
        if changed {
            self.allocation_changed();
        }
    }

    /// The failed set changed: allocator, hover check and the attitudes
    /// allowed follow it; in the air, what the failure asks for begins.
    pub(crate) fn allocation_changed(&mut self) {
        let failed = *self.failures.failed();
        self.alloc.set_failed(failed);
        self.weights_for = None;
        self.refresh_hover();
        let (v, s) = (&self.vehicle, &self.gains.failover);
        let degraded = self.failover.failed(v, &failed, s, &mut self.log);
        self.failure_action = None;
        if !self.commander.armed || self.land.on_ground() {
            return;
        }
        match degraded {
            Degraded::Continue => {}
            Degraded::Underactuated => self.failsafe(FailsafeAction::Land, "rotor failure"),
            Degraded::ActAfterTurn(a) => self.failure_action = Some((self.t + ACTION_DELAY, a)),
        }
    }

    /// What the navigator reads now.
    pub(crate) fn nav_context(&self) -> NavContext<'_> {
        context!(self)
    }

    /// Switches mode, capturing what the new mode holds.
    pub(crate) fn enter(&mut self, mode: Mode) {
        self.commander.mode = mode;
        let c = context!(self);
        self.navigator.enter(mode, &c, &mut self.land);
        self.log.say(false, format!("mode {mode:?}"));
    }

    /// The mode's step: targets, an open-loop wrench, what ended.
    fn navigate(&mut self) -> Option<Wrench> {
        let mode = self.commander.mode;
        let c = context!(self);
        let (open_loop, done) = self.navigator.step(mode, &c, &mut self.land, &mut self.log);
        match done {
            Some(Done::TakeoffComplete(at)) => {
                self.land.airborne();
                self.log.say(false, "takeoff complete");
                self.enter(Mode::Loiter);
                // Loiter at the takeoff target, not where the reference is.
                self.navigator.targets.translation = Translation::hold_at(at);
            }
            Some(Done::Landed) => {
                self.land.grounded();
                self.log.say(false, "landed");
                self.disarm("disarmed after landing");
                self.commander.mode = Mode::Hold;
                if mode == Mode::Mission {
                    self.navigator.mission.landed();
                }
            }
            None => {}
        }
        if open_loop.is_none() {
            let (c, e) = (&self.commander, self.estimator.estimate());
            let translation = &self.navigator.targets.translation;
            self.land.update(c.mode, translation, &c.home, &e.position);
        }
        open_loop
    }

    /// Advances the reference models towards the targets and runs the pose
    /// PID: the body wrench that tracks them.
    fn track(&mut self, e: &Estimate) -> Wrench {
        let dt = self.dt;
        let (mut pos, att) = self.shaping();
        self.limit_failed(&mut pos);
        let t = &mut self.navigator.targets;
        let force = match t.translation {
            Translation::Hold => {
                t.translation = Translation::hold_at(self.pos_ref.position);
                ForceDemand::Track(self.pos_ref)
            }
            Translation::Position {
                position,
                velocity,
                acceleration,
            } => {
                self.pos_ref
                    .to_position(&position, &velocity, &acceleration, &pos, dt);
                ForceDemand::Track(self.pos_ref)
            }
            Translation::Velocity(v) => {
                self.pos_ref.to_velocity(&v, &pos, dt);
                ForceDemand::Track(self.pos_ref)
            }
            Translation::BodyForce(f) => {
                self.pos_ref = PositionRef::at(e.position);
                ForceDemand::Body(f)
            }
        };
        let mut gains = self.gains.pose;
        let tracked = matches!(force, ForceDemand::Track(_));
        if let Some(q) = self.thrust_vectored().filter(|_| tracked) {
            self.att_ref.to_attitude(&q, &att, dt);
            // The force's direction is now the attitude's: the position
            // loop slower than the attitude's (its poles at a third).
            gains.pos_kp /= VECTORED_SLOWER * VECTORED_SLOWER;
            gains.pos_kd /= VECTORED_SLOWER;
            gains.pos_ki = 0.0;
        } else {
            self.track_rotation(&att, dt, e);
        }
        let v = &self.vehicle;
        let (m, j, sat) = (v.mass(), v.inertia(), self.last.saturated);
        self.pose
            .wrench(e, &force, &self.att_ref, &gains, m, j, GRAVITY, dt, sat)
    }

    /// The attitude that turns the failover's thrust axis onto the force
    /// the position loop asked for last tick (the least turn from the
    /// attitude reference), when no attitude has a margin; None otherwise,
    /// or when the loop did not run last tick (open loop, body force).
    fn thrust_vectored(&self) -> Option<UnitQuaternion<f64>> {
        let axis = self.failover.thrust_axis()?;
        let f = self.pose.world_force?.try_normalize(1e-9)?;
        let now = self.att_ref.attitude;
        Some(omni_alloc::feasible::turn_between(&(now * axis), &f) * now)
    }

    /// Advances the attitude reference towards the rotation target, clamped
    /// into the failover's set.
    fn track_rotation(&mut self, att: &Shaping, dt: f64, e: &Estimate) {
        let fs = self.failover_settings(e);
        let t = &mut self.navigator.targets;
        match t.rotation {
            Rotation::Hold => t.rotation = Rotation::Attitude(self.att_ref.attitude),
            Rotation::Attitude(q) => {
                let now = Some(&self.att_ref.attitude);
                let q = self.failover.clamp(&q, now, &fs, self.t, &mut self.log);
                self.att_ref.to_attitude(&q, att, dt)
            }
            Rotation::Rates(w) => self.att_ref.to_rates(&w, att, dt),
            Rotation::Turning { attitude, rates } => {
                let now = Some(&self.att_ref.attitude);
                let q = self
                    .failover
                    .clamp(&attitude, now, &fs, self.t, &mut self.log);
                // A clamped attitude does not turn as asked: no feed-forward.
                let ff = if q == attitude {
                    rates
                } else {
                    Vector3::zeros()
                };
                self.att_ref.to_turning(&q, &ff, att, dt)
            }
        }
    }

    fn allocate(&mut self, demand: Wrench) -> &Output<N> {
        // A rotor whose drive is reversing is spun down, then still, then
        // started the other way: until then it gives what it gives now.
        let reversing = self.failures.reversing();
        let thrust = if reversing.iter().any(|r| *r) {
            self.vehicle.thrusts_for_speeds(&self.esc_speeds)
        } else {
            RotorVector::<N>::zeros() // unused: no rotor is held
        };
        self.alloc.set_held(*reversing, &thrust);
        match self.alloc.allocate(&demand) {
            Ok(a) => {
                let last = &mut self.last;
                last.speeds = a.speed;
                last.demand = demand;
                last.achieved = a.achieved;
                last.saturated = a.saturated;
            }
            // Only a non-finite demand fails; never pass it to the rotors.
            Err(_) => {
                self.last.demand = Wrench::zeros();
                self.last.saturated = true;
            }
        }
        &self.last
    }

    pub(crate) fn disarm(&mut self, why: &str) {
        if self.commander.armed {
            self.log.say(false, why.to_string());
        }
        self.commander.armed = false;
        self.land.grounded();
        self.pose.reset();
    }

    pub(crate) fn reset_pose(&mut self) {
        self.pose.reset();
    }
}
