//! omni-control: the flight controller core, pure (no I/O but the parameter
//! file, time from the sensor readings).
//!
//! One [`FlightController::step`] per sensor reading: estimate, failure
//! detection, failsafes, the commander's mode logic (which targets to hold),
//! reference models, pose PID, allocation to rotor speeds. Commands
//! ([`Command`]) are applied between steps, so they take effect at a defined
//! time.

// `!(x > 0.0)` is deliberate throughout: it refuses NaN along with the rest.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod estimator;
pub mod mission;
pub mod params;
pub mod pose;
pub mod reference;
pub mod setpoint;

use nalgebra::{UnitQuaternion, Vector3};
use omni_alloc::analysis::{hover, Hover};
use omni_alloc::{Allocator, Method, Weights};
use omni_model::{RotorVector, Vehicle, Wrench, GRAVITY, N_ROTORS};
use omni_plant::sensors::Reading;

use estimator::{Estimate, Estimator, EstimatorGains};
use mission::{MissionItem, MissionPlan};
use params::Params;
use pose::{ForceDemand, PoseController, PoseGains};
use reference::{log, AttitudeRef, PositionRef, Shaping};
use setpoint::{Rotation, Setpoint, Translation};

/// Flight modes, as PX4 names them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// POSCTL: hold position and attitude.
    Hold,
    /// AUTO.LOITER: hold position and attitude.
    Loiter,
    /// AUTO.TAKEOFF: climb to the takeoff altitude, then loiter.
    Takeoff,
    /// AUTO.LAND: descend, detect touchdown, disarm.
    Land,
    /// AUTO.RTL: climb to the return altitude, fly home, land.
    Rtl,
    /// AUTO.MISSION: fly the mission plan.
    Mission,
    /// OFFBOARD: follow streamed setpoints.
    Offboard,
}

/// Landed state, for telemetry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LandedState {
    /// On the ground.
    OnGround,
    /// Leaving the ground.
    Takeoff,
    /// Flying.
    InAir,
    /// Descending to land.
    Landing,
}

/// What the ground or an API can ask.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// Arm (force: skip the preflight checks).
    Arm {
        /// Skip the checks.
        force: bool,
    },
    /// Disarm (force: also in the air).
    Disarm {
        /// Also in the air.
        force: bool,
    },
    /// Change mode.
    SetMode(Mode),
    /// Take off to an altitude above home (None: MIS_TAKEOFF_ALT), m.
    Takeoff {
        /// Altitude above home, m.
        altitude: Option<f64>,
    },
    /// Land here.
    Land,
    /// Return to launch.
    ReturnToLaunch,
    /// Fly to a position (NED, m) and hold it.
    Reposition {
        /// NED, m.
        position: Vector3<f64>,
    },
    /// An offboard setpoint, fresh now.
    Offboard(Setpoint),
    /// Replace the mission plan.
    UploadMission(MissionPlan),
    /// Start the mission from its first item (switches to AUTO.MISSION).
    StartMission,
    /// Make item `0-based index` the one flown next (the mode is unchanged).
    SetMissionCurrent(usize),
    /// The ground link is alive (any message from a ground station).
    LinkAlive,
    /// A rotor (0-based) was repaired: it rejoins the allocation.
    RotorRepaired(usize),
}

/// The answer to a command (maps onto MAV_RESULT).
#[derive(Debug, Clone, PartialEq)]
pub enum CommandResult {
    /// Done.
    Accepted,
    /// Refused for a reason (MAV_RESULT_DENIED).
    Denied(String),
    /// Refused now, may work later (MAV_RESULT_TEMPORARILY_REJECTED).
    TemporarilyRejected(String),
}

/// Something worth telling the ground (STATUSTEXT).
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// Time, s.
    pub t: f64,
    /// Whether it is a warning or worse.
    pub warning: bool,
    /// Text.
    pub text: String,
}

/// What one step commands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output {
    /// Rotor speed commands, rad/s.
    pub speeds: RotorVector,
    /// Wrench demanded of the allocator, body FRD.
    pub demand: Wrench,
    /// Wrench the allocation gives, body FRD.
    pub achieved: Wrench,
    /// Whether the allocator saturated.
    pub saturated: bool,
}

/// Mission progress.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MissionProgress {
    /// Item being flown (0-based).
    pub current: usize,
    /// Items reached so far, in order (with repeats from jumps).
    pub reached: Vec<usize>,
    /// Whether the last item has been reached.
    pub finished: bool,
    jumps: Vec<u32>,
    timer: Option<f64>,
    attitude: Option<UnitQuaternion<f64>>,
    rtl_phase: u8,
}

struct Gains {
    revision: u64,
    limits: Limits,
    pose: PoseGains,
    pos: Shaping,
    att: Shaping,
    est: EstimatorGains,
}

/// Parameters read every tick, looked up once per parameter change.
#[derive(Debug, Clone, Copy)]
struct Limits {
    fd_rotor_tol: f64,
    fd_rotor_t: f64,
    com_of_loss_t: f64,
    com_obl_hold_t: f64,
    nav_dll_act: i32,
    com_dl_loss_t: f64,
    gf_max_hor_dist: f64,
    gf_max_ver_dist: f64,
    gf_action: i32,
}

fn gains(p: &Params) -> Gains {
    Gains {
        revision: p.revision(),
        limits: Limits {
            fd_rotor_tol: p.value("FD_ROTOR_TOL"),
            fd_rotor_t: p.value("FD_ROTOR_T"),
            com_of_loss_t: p.value("COM_OF_LOSS_T"),
            com_obl_hold_t: p.value("COM_OBL_HOLD_T"),
            nav_dll_act: p.value("NAV_DLL_ACT") as i32,
            com_dl_loss_t: p.value("COM_DL_LOSS_T"),
            gf_max_hor_dist: p.value("GF_MAX_HOR_DIST"),
            gf_max_ver_dist: p.value("GF_MAX_VER_DIST"),
            gf_action: p.value("GF_ACTION") as i32,
        },
        pose: PoseGains {
            pos_kp: p.value("POS_KP"),
            pos_kd: p.value("POS_KD"),
            pos_ki: p.value("POS_KI"),
            pos_i_max: p.value("POS_I_MAX"),
            att_kp: p.value("ATT_KP"),
            att_kd: p.value("ATT_KD"),
            att_ki: p.value("ATT_KI"),
            att_i_max: p.value("ATT_I_MAX"),
        },
        pos: Shaping {
            omega: p.value("REF_POS_W"),
            rate_max: p.value("REF_VEL_MAX"),
            accel_max: p.value("REF_ACC_MAX"),
        },
        att: Shaping {
            omega: p.value("REF_ATT_W"),
            rate_max: p.value("REF_RATE_MAX"),
            accel_max: p.value("REF_ANGACC_MAX"),
        },
        est: EstimatorGains {
            attitude: p.value("EST_ATT_GAIN"),
            bias: p.value("EST_BIAS_GAIN"),
            position: p.value("EST_POS_GAIN"),
            velocity: p.value("EST_VEL_GAIN"),
        },
    }
}

/// Level at the yaw of an attitude (for takeoff, landing and return).
fn level(q: &UnitQuaternion<f64>) -> Rotation {
    Rotation::Attitude(UnitQuaternion::from_euler_angles(
        0.0,
        0.0,
        q.euler_angles().2,
    ))
}

/// The flight controller.
pub struct FlightController {
    vehicle: Vehicle,
    params: Params,
    gains: Gains,
    estimator: Estimator,
    pose: PoseController,
    alloc: Allocator,
    hover: Hover,
    armed: bool,
    mode: Mode,
    landed: LandedState,
    home: Vector3<f64>,
    pos_ref: PositionRef,
    att_ref: AttitudeRef,
    translation: Translation,
    rotation: Rotation,
    offboard: Option<(Setpoint, f64)>,
    offboard_lost: Option<f64>,
    link_last: f64,
    link_lost: bool,
    fence_breached: bool,
    mission: MissionPlan,
    progress: MissionProgress,
    expected: RotorVector,
    fault_time: [f64; N_ROTORS],
    failed: [bool; N_ROTORS],
    touchdown: f64,
    last: Output,
    t: f64,
    dt: f64,
    events: Vec<Event>,
}

impl FlightController {
    /// A disarmed controller in Hold for a vehicle, with parameters.
    pub fn new(vehicle: &Vehicle, params: Params) -> FlightController {
        let mut alloc = Allocator::new(vehicle, Method::Qp);
        let w = Weights::new(
            params.value("CA_W_FXY"),
            params.value("CA_W_FXY"),
            params.value("CA_W_FZ"),
            params.value("CA_W_TORQUE"),
            params.value("CA_W_TORQUE"),
            params.value("CA_W_TORQUE"),
        );
        // The ranges in SPECS keep every weight positive and finite.
        let _ = alloc.set_weights(w);
        let hover_check = hover(vehicle, &mut alloc).unwrap_or(Hover {
            rpm: [0.0; N_ROTORS],
            margin: -1.0,
            feasible: false,
        });
        FlightController {
            vehicle: vehicle.clone(),
            gains: gains(&params),
            params,
            estimator: Estimator::new(GRAVITY),
            pose: PoseController::default(),
            alloc,
            hover: hover_check,
            armed: false,
            mode: Mode::Hold,
            landed: LandedState::OnGround,
            home: Vector3::zeros(),
            pos_ref: PositionRef::at(Vector3::zeros()),
            att_ref: AttitudeRef::at(UnitQuaternion::identity()),
            translation: Translation::Hold,
            rotation: Rotation::Hold,
            offboard: None,
            offboard_lost: None,
            link_last: 0.0,
            link_lost: false,
            fence_breached: false,
            mission: MissionPlan::default(),
            progress: MissionProgress::default(),
            expected: RotorVector::zeros(),
            fault_time: [0.0; N_ROTORS],
            failed: [false; N_ROTORS],
            touchdown: 0.0,
            last: Output {
                speeds: RotorVector::zeros(),
                demand: Wrench::zeros(),
                achieved: Wrench::zeros(),
                saturated: false,
            },
            t: 0.0,
            dt: 0.001,
            events: Vec::new(),
        }
    }

    /// Parameters in force.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Sets a parameter (refused sets change nothing); returns the stored value.
    pub fn set_param(&mut self, name: &str, value: f64) -> Result<f64, params::ParamError> {
        let v = self.params.set(name, value)?;
        if name.starts_with("CA_W_") {
            let p = &self.params;
            let w = Weights::new(
                p.value("CA_W_FXY"),
                p.value("CA_W_FXY"),
                p.value("CA_W_FZ"),
                p.value("CA_W_TORQUE"),
                p.value("CA_W_TORQUE"),
                p.value("CA_W_TORQUE"),
            );
            let _ = self.alloc.set_weights(w);
        }
        Ok(v)
    }

    /// The estimate.
    pub fn estimate(&self) -> &Estimate {
        self.estimator.estimate()
    }

    /// Whether armed.
    pub fn armed(&self) -> bool {
        self.armed
    }

    /// Current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Landed state.
    pub fn landed_state(&self) -> LandedState {
        self.landed
    }

    /// Home (set at arming), NED, m.
    pub fn home(&self) -> Vector3<f64> {
        self.home
    }

    /// Rotors the controller has found failed.
    pub fn failed_rotors(&self) -> &[bool; N_ROTORS] {
        &self.failed
    }

    /// Mission progress.
    pub fn mission_progress(&self) -> &MissionProgress {
        &self.progress
    }

    /// The references the loops follow (position, attitude).
    pub fn references(&self) -> (&PositionRef, &AttitudeRef) {
        (&self.pos_ref, &self.att_ref)
    }

    /// The last step's output.
    pub fn output(&self) -> &Output {
        &self.last
    }

    /// Events since the last call (for STATUSTEXT).
    pub fn take_events(&mut self) -> Vec<Event> {
        std::mem::take(&mut self.events)
    }

    /// The preflight hover check (with the rotors found failed).
    pub fn hover_check(&self) -> &Hover {
        &self.hover
    }

    fn say(&mut self, warning: bool, text: impl Into<String>) {
        self.events.push(Event {
            t: self.t,
            warning,
            text: text.into(),
        });
    }

    /// Applies a command (between steps).
    pub fn command(&mut self, cmd: Command) -> CommandResult {
        use CommandResult::*;
        match cmd {
            Command::RotorRepaired(i) => {
                if i >= N_ROTORS {
                    return Denied(format!("no rotor {}", i + 1));
                }
                if self.failed[i] {
                    self.failed[i] = false;
                    self.fault_time[i] = 0.0;
                    self.say(false, format!("rotor {} back in the allocation", i + 1));
                    self.allocation_changed();
                }
                Accepted
            }
            Command::LinkAlive => {
                self.link_last = self.t;
                if self.link_lost {
                    self.link_lost = false;
                    self.say(false, "ground link regained");
                }
                Accepted
            }
            Command::Arm { force } => {
                if self.armed {
                    return Accepted;
                }
                if !force {
                    if let Some(why) = self.preflight() {
                        self.say(true, format!("arming refused: {why}"));
                        return Denied(why);
                    }
                }
                self.arm();
                Accepted
            }
            Command::Disarm { force } => {
                if self.armed && self.landed != LandedState::OnGround && !force {
                    return Denied("in the air: land first, or force".into());
                }
                self.disarm("disarmed");
                Accepted
            }
            Command::SetMode(mode) => self.set_mode(mode),
            Command::Takeoff { altitude } => {
                if let Some(a) = altitude {
                    if !(a > 0.0 && a.is_finite()) {
                        return Denied(format!("takeoff altitude must be positive, got {a}"));
                    }
                    if self.params.set("MIS_TAKEOFF_ALT", a).is_err() {
                        return Denied(format!("takeoff altitude {a} m is out of range"));
                    }
                }
                if !self.armed {
                    return TemporarilyRejected("not armed".into());
                }
                self.set_mode(Mode::Takeoff)
            }
            Command::Land => self.set_mode(Mode::Land),
            Command::ReturnToLaunch => self.set_mode(Mode::Rtl),
            Command::Reposition { position } => {
                if !position.iter().all(|v| v.is_finite()) || position.norm() > 1e4 {
                    return Denied("position is not finite".into());
                }
                if !self.armed || self.landed == LandedState::OnGround {
                    return TemporarilyRejected("not flying".into());
                }
                // As PX4: DO_REPOSITION flies there in AUTO.LOITER (Hold),
                // holding the attitude it has (no rates carried over).
                self.offboard_lost = None;
                self.enter(Mode::Loiter);
                self.translation = Translation::hold_at(position);
                Accepted
            }
            Command::Offboard(sp) => {
                if let Some(why) = sp.refusal() {
                    self.say(true, format!("offboard setpoint refused: {why}"));
                    return Denied(format!("setpoint is {why}"));
                }
                self.offboard = Some((sp, self.t));
                Accepted
            }
            Command::UploadMission(plan) => match plan.validate() {
                Ok(()) => {
                    self.mission = plan;
                    self.progress = MissionProgress::default();
                    Accepted
                }
                Err((i, why)) => Denied(format!("mission item {i}: {why}")),
            },
            Command::StartMission => {
                self.progress = MissionProgress::default();
                self.set_mode(Mode::Mission)
            }
            Command::SetMissionCurrent(i) => {
                if i >= self.mission.items.len() {
                    return Denied(format!("no mission item {i}"));
                }
                self.progress.current = i;
                self.progress.timer = None;
                self.progress.finished = false;
                Accepted
            }
        }
    }

    /// Why arming would be refused now (None: it would be accepted).
    pub fn preflight(&self) -> Option<String> {
        if let Some(i) = self.failed.iter().position(|f| *f) {
            return Some(format!("rotor {} failed: repair it before arming", i + 1));
        }
        if let Some(why) = self.hover.refusal(&self.vehicle) {
            return Some(why);
        }
        if !self.estimator.healthy() {
            return Some("estimate not healthy (no attitude or position fix)".into());
        }
        let e = self.estimate();
        let max_v = self.params.value("COM_ARM_MAX_VEL");
        if e.velocity.norm() > max_v || e.rates.norm() > 0.2 {
            return Some(format!(
                "vehicle is moving ({:.2} m/s, {:.2} rad/s)",
                e.velocity.norm(),
                e.rates.norm()
            ));
        }
        None
    }

    fn arm(&mut self) {
        let e = *self.estimate();
        self.armed = true;
        // A new flight: no failsafe of the last one carries over.
        self.offboard_lost = None;
        self.home = e.position;
        self.pos_ref = PositionRef::at(e.position);
        self.att_ref = AttitudeRef::at(e.attitude);
        self.translation = Translation::Hold;
        self.rotation = Rotation::Hold;
        self.pose.reset();
        self.link_last = self.t;
        self.say(false, "armed");
    }

    fn disarm(&mut self, why: &str) {
        if self.armed {
            self.say(false, why.to_string());
        }
        self.armed = false;
        self.landed = LandedState::OnGround;
        self.pose.reset();
    }

    fn set_mode(&mut self, mode: Mode) -> CommandResult {
        match mode {
            Mode::Offboard => {
                let fresh = self
                    .offboard
                    .is_some_and(|(_, t)| self.t - t <= self.params.value("COM_OF_LOSS_T"));
                if !fresh {
                    return CommandResult::TemporarilyRejected(
                        "offboard needs a fresh setpoint first".into(),
                    );
                }
                self.offboard_lost = None;
            }
            Mode::Mission if self.mission.items.is_empty() => {
                return CommandResult::Denied("no mission uploaded".into());
            }
            Mode::Takeoff | Mode::Land | Mode::Rtl | Mode::Mission if !self.armed => {
                return CommandResult::TemporarilyRejected("not armed".into());
            }
            _ => {}
        }
        // A mode the user chose ends a failsafe's pending landing.
        self.offboard_lost = None;
        if mode != self.mode {
            self.enter(mode);
        }
        CommandResult::Accepted
    }

    /// Switches mode, capturing what the new mode holds.
    fn enter(&mut self, mode: Mode) {
        self.mode = mode;
        let e = *self.estimate();
        match mode {
            Mode::Hold | Mode::Loiter => {
                self.translation = Translation::hold_at(self.pos_ref.position);
                self.rotation = Rotation::Attitude(self.att_ref.attitude);
            }
            Mode::Takeoff => {
                let alt = self.params.value("MIS_TAKEOFF_ALT");
                let target = Vector3::new(e.position.x, e.position.y, self.home.z - alt);
                self.translation = Translation::hold_at(target);
                self.rotation = level(&e.attitude);
                if self.landed == LandedState::OnGround {
                    self.landed = LandedState::Takeoff;
                }
            }
            Mode::Land => {
                self.touchdown = 0.0;
                self.translation = Translation::hold_at(self.pos_ref.position);
                self.rotation = level(&e.attitude);
            }
            Mode::Rtl => self.progress.rtl_phase = 0,
            Mode::Mission | Mode::Offboard => {}
        }
        self.say(false, format!("mode {mode:?}"));
    }

    /// One control step on a sensor reading.
    pub fn step(&mut self, r: &Reading) -> Output {
        let dt = if r.t > self.t { r.t - self.t } else { self.dt };
        self.dt = dt;
        self.t = r.t;
        if self.gains.revision != self.params.revision() {
            self.gains = gains(&self.params);
        }
        self.estimator.update(r, &self.gains.est);
        self.detect_rotor_failures(r, dt);
        if !self.armed {
            self.pos_ref = PositionRef::at(self.estimate().position);
            self.att_ref = AttitudeRef::at(self.estimate().attitude);
            return self.idle();
        }
        self.failsafes();
        let open_loop = self.mode_logic(dt);
        if !self.armed {
            return self.idle();
        }
        let e = *self.estimate();
        if self.landed == LandedState::OnGround && open_loop.is_none() {
            // Armed on the ground, not taking off: rotors idle, references
            // follow the vehicle so that a takeoff starts from where it is.
            self.pos_ref = PositionRef::at(e.position);
            self.att_ref = AttitudeRef::at(e.attitude);
            return self.idle();
        }
        let demand = match open_loop {
            Some(w) => w,
            None => {
                let force = self.advance_references(&e, dt);
                self.pose.wrench(
                    &e,
                    &force,
                    &self.att_ref,
                    &self.gains.pose,
                    self.vehicle.mass(),
                    self.vehicle.inertia(),
                    GRAVITY,
                    dt,
                    self.last.saturated,
                )
            }
        };
        // Landing: never push the vehicle into the ground (once it sits
        // there the position loop would ask for full downward thrust).
        let demand = if self.landed == LandedState::Landing {
            let mut f = e.attitude * demand.fixed_rows::<3>(0).into_owned();
            f.z = f.z.min(0.0);
            let f = e.attitude.inverse_transform_vector(&f);
            Wrench::new(f.x, f.y, f.z, demand[3], demand[4], demand[5])
        } else {
            demand
        };
        let out = match self.alloc.allocate(&demand) {
            Ok(a) => Output {
                speeds: a.speed,
                demand,
                achieved: a.achieved,
                saturated: a.saturated,
            },
            // Only a non-finite demand fails; never pass it to the rotors.
            Err(_) => Output {
                speeds: self.last.speeds,
                demand: Wrench::zeros(),
                achieved: self.last.achieved,
                saturated: true,
            },
        };
        self.last = out;
        out
    }

    fn idle(&mut self) -> Output {
        self.pose.reset();
        self.last = Output {
            speeds: RotorVector::zeros(),
            demand: Wrench::zeros(),
            achieved: Wrench::zeros(),
            saturated: false,
        };
        self.last
    }

    /// A rotor whose measured speed leaves what its commands predict (a
    /// first-order model of the motor) by FD_ROTOR_TOL of its limit for
    /// FD_ROTOR_T is failed: the allocator goes on without it.
    fn detect_rotor_failures(&mut self, r: &Reading, dt: f64) {
        let tau = self.vehicle.spec().motor_time_constant;
        let max = self.vehicle.max_speeds();
        let cmd = self.last.speeds.zip_map(&max, |c, m| c.clamp(-m, m));
        self.expected += (cmd - self.expected) * (1.0 - (-dt / tau).exp());
        if !self.armed {
            self.fault_time = [0.0; N_ROTORS];
            return;
        }
        let tol = self.gains.limits.fd_rotor_tol;
        let hold = self.gains.limits.fd_rotor_t;
        let mut changed = false;
        for i in 0..N_ROTORS {
            if self.failed[i] {
                continue;
            }
            if (r.rotor_speeds[i] - self.expected[i]).abs() > tol * max[i] {
                self.fault_time[i] += dt;
            } else {
                self.fault_time[i] = 0.0;
            }
            if self.fault_time[i] >= hold {
                self.failed[i] = true;
                changed = true;
                self.say(
                    true,
                    format!("rotor {} failed: allocation continues without it", i + 1),
                );
            }
        }
        if changed {
            self.allocation_changed();
        }
    }

    /// The failed set changed: allocator and hover check follow it.
    fn allocation_changed(&mut self) {
        self.alloc.set_failed(self.failed);
        if let Ok(h) = hover(&self.vehicle, &mut self.alloc) {
            self.hover = h;
        }
    }

    fn failsafes(&mut self) {
        let t = self.t;
        // Offboard setpoints lost: hold, then land.
        if self.mode == Mode::Offboard {
            let stale = self
                .offboard
                .is_none_or(|(_, ts)| t - ts > self.gains.limits.com_of_loss_t);
            if stale {
                self.say(true, "failsafe: offboard setpoints lost, holding");
                // As PX4 without RC: hold in AUTO.LOITER (POSCTL wants sticks).
                self.enter(Mode::Loiter);
                self.offboard_lost = Some(t);
            }
        }
        if let Some(since) = self.offboard_lost {
            if self.mode == Mode::Loiter && t - since >= self.gains.limits.com_obl_hold_t {
                self.offboard_lost = None;
                self.say(true, "failsafe: offboard still lost, landing");
                self.enter(Mode::Land);
            } else if self.mode != Mode::Loiter {
                self.offboard_lost = None;
            }
        }
        // Ground link lost.
        let action = self.gains.limits.nav_dll_act;
        if action > 0 && !self.link_lost && t - self.link_last > self.gains.limits.com_dl_loss_t {
            self.link_lost = true;
            self.say(true, "failsafe: ground link lost");
            self.failsafe_action(action, "link loss");
        }
        // Geofence.
        let e = *self.estimate();
        let d = e.position - self.home;
        let out = d.xy().norm() > self.gains.limits.gf_max_hor_dist
            || -d.z > self.gains.limits.gf_max_ver_dist;
        if out && !self.fence_breached {
            self.fence_breached = true;
            self.say(true, "geofence breached");
            let action = self.gains.limits.gf_action;
            self.failsafe_action(
                match action {
                    2 => 1,
                    3 => 2,
                    5 => 3,
                    _ => 0,
                },
                "geofence",
            );
        } else if !out {
            self.fence_breached = false;
        }
    }

    /// 1 hold, 2 return, 3 land.
    fn failsafe_action(&mut self, action: i32, why: &str) {
        let mode = match action {
            1 => Mode::Loiter,
            2 => Mode::Rtl,
            3 => Mode::Land,
            _ => return,
        };
        if self.landed != LandedState::OnGround && self.mode != mode && self.mode != Mode::Land {
            self.say(true, format!("failsafe ({why}): {mode:?}"));
            self.enter(mode);
        }
    }

    /// Mode logic for one step: sets the targets; returns an open-loop wrench
    /// when the setpoint is one.
    fn mode_logic(&mut self, dt: f64) -> Option<Wrench> {
        let e = *self.estimate();
        let above_home = self.home.z - e.position.z;
        match self.mode {
            Mode::Hold | Mode::Loiter => {}
            Mode::Takeoff => {
                if let Translation::Position { position, .. } = self.translation {
                    if (e.position.z - position.z).abs() < 0.05 && e.velocity.norm() < 0.2 {
                        self.landed = LandedState::InAir;
                        self.say(false, "takeoff complete");
                        self.enter(Mode::Loiter);
                        // Loiter at the takeoff target, not where the reference is.
                        self.translation = Translation::hold_at(position);
                    }
                }
            }
            Mode::Land => self.land_step(&e, dt),
            Mode::Rtl => self.rtl_step(&e, dt),
            Mode::Mission => self.mission_step(&e, dt),
            Mode::Offboard => {
                if let Some((sp, _)) = self.offboard {
                    match sp {
                        Setpoint::Wrench(w) => return Some(w),
                        Setpoint::Pose {
                            translation,
                            rotation,
                        } => {
                            self.translation = translation;
                            self.rotation = rotation;
                        }
                    }
                }
            }
        }
        // Landed state from the estimate.
        match self.landed {
            LandedState::OnGround if self.mode != Mode::Land => {
                let wants_up = matches!(self.translation, Translation::Position { position, .. } if position.z < self.home.z - 0.1)
                    || matches!(self.translation, Translation::Velocity(v) if v.z < -0.05)
                    || matches!(self.translation, Translation::BodyForce(_));
                if wants_up {
                    self.landed = LandedState::Takeoff;
                }
            }
            LandedState::Takeoff if above_home > 0.2 && self.mode != Mode::Takeoff => {
                self.landed = LandedState::InAir;
            }
            LandedState::InAir | LandedState::Takeoff if self.mode == Mode::Land => {
                self.landed = LandedState::Landing;
            }
            _ => {}
        }
        None
    }

    /// Descend at MPC_LAND_SPEED; touchdown when the vehicle stops sinking
    /// though the reference goes on down, for LNDMC_TRIG_TIME: disarm.
    fn land_step(&mut self, e: &Estimate, dt: f64) {
        let speed = self.params.value("MPC_LAND_SPEED");
        // The target sinks at the landing speed, never more than 1 m below
        // the vehicle; horizontally it stays.
        let mut target = match self.translation {
            Translation::Position { position, .. } => position,
            _ => self.pos_ref.position,
        };
        target.z = (target.z + speed * dt).min(e.position.z + 1.0);
        self.translation = Translation::Position {
            position: target,
            velocity: Vector3::new(0.0, 0.0, speed),
            acceleration: Vector3::zeros(),
        };
        if self.landed == LandedState::InAir || self.landed == LandedState::Takeoff {
            self.landed = LandedState::Landing;
        }
        let stopped = e.velocity.z.abs() < 0.1 && target.z - e.position.z > 0.25;
        self.touchdown = if stopped { self.touchdown + dt } else { 0.0 };
        if self.touchdown >= self.params.value("LNDMC_TRIG_TIME") {
            self.landed = LandedState::OnGround;
            self.say(false, "landed");
            self.disarm("disarmed after landing");
            self.mode = Mode::Hold;
            if self.progress.current < self.mission.items.len()
                && matches!(
                    self.mission.items[self.progress.current],
                    MissionItem::Land { .. } | MissionItem::ReturnToLaunch
                )
            {
                let i = self.progress.current;
                self.progress.reached.push(i);
                self.progress.current += 1;
                self.progress.finished = self.progress.current >= self.mission.items.len();
            }
        }
    }

    /// Climb to RTL_RETURN_ALT, fly above home, descend and land.
    fn rtl_step(&mut self, e: &Estimate, dt: f64) {
        let alt = self
            .params
            .value("RTL_RETURN_ALT")
            .max(self.home.z - e.position.z);
        let z = self.home.z - alt;
        let hold = Translation::hold_at;
        match self.progress.rtl_phase {
            0 => {
                self.translation = hold(Vector3::new(e.position.x, e.position.y, z));
                self.rotation = level(&e.attitude);
                self.progress.rtl_phase = 1;
            }
            1 => {
                if let Translation::Position { position, .. } = self.translation {
                    if (e.position - position).norm() < 0.3 {
                        self.translation = hold(Vector3::new(self.home.x, self.home.y, position.z));
                        self.progress.rtl_phase = 2;
                    }
                }
            }
            2 => {
                if let Translation::Position { position, .. } = self.translation {
                    if (e.position - position).norm() < 0.3 && e.velocity.norm() < 0.3 {
                        self.progress.rtl_phase = 3;
                        self.touchdown = 0.0;
                    }
                }
            }
            _ => self.land_step(e, dt),
        }
    }

    fn mission_step(&mut self, e: &Estimate, dt: f64) {
        let n = self.mission.items.len();
        let p = &mut self.progress;
        if p.current >= n {
            if !p.finished {
                p.finished = true;
                self.say(false, "mission finished");
            }
            return;
        }
        let hold = Translation::hold_at;
        let attitude = p.attitude;
        let item = self.mission.items[p.current];
        let mut done = false;
        match item {
            MissionItem::Waypoint {
                position,
                hold: t_hold,
                acceptance,
                yaw,
            } => {
                self.translation = hold(position);
                self.rotation = Rotation::Attitude(match (attitude, yaw) {
                    (Some(q), _) => q,
                    (None, Some(y)) => UnitQuaternion::from_euler_angles(0.0, 0.0, y),
                    (None, None) => self.att_ref.attitude,
                });
                if (e.position - position).norm() <= acceptance {
                    let since = *p.timer.get_or_insert(self.t);
                    done = self.t - since >= t_hold;
                }
            }
            MissionItem::Takeoff { altitude } => {
                let target = Vector3::new(e.position.x, e.position.y, self.home.z - altitude);
                if p.timer.is_none() {
                    p.timer = Some(self.t);
                    self.translation = hold(target);
                    self.rotation = attitude.map_or_else(|| level(&e.attitude), Rotation::Attitude);
                    if self.landed == LandedState::OnGround {
                        self.landed = LandedState::Takeoff;
                    }
                }
                if let Translation::Position { position, .. } = self.translation {
                    if (e.position.z - position.z).abs() < 0.1 {
                        self.landed = LandedState::InAir;
                        done = true;
                    }
                }
            }
            MissionItem::LoiterTime { seconds } | MissionItem::Delay { seconds } => {
                let since = *p.timer.get_or_insert(self.t);
                if matches!(item, MissionItem::LoiterTime { .. }) && since == self.t {
                    self.translation = hold(self.pos_ref.position);
                }
                done = self.t - since >= seconds;
            }
            MissionItem::Land { at } => {
                if p.timer.is_none() {
                    p.timer = Some(self.t);
                    p.rtl_phase = 0;
                    self.touchdown = 0.0;
                    let over = at.map_or(self.pos_ref.position, |a| {
                        Vector3::new(a.x, a.y, self.pos_ref.position.z)
                    });
                    self.translation = hold(over);
                    self.rotation = level(&e.attitude);
                }
                // Fly over the landing point first (phase 0), then descend.
                if p.rtl_phase == 0 {
                    if let Translation::Position { position, .. } = self.translation {
                        if (e.position - position).norm() < 0.1 && e.velocity.norm() < 0.2 {
                            self.progress.rtl_phase = 1;
                        }
                    }
                    return;
                }
                self.land_step(e, dt);
                return;
            }
            MissionItem::ReturnToLaunch => {
                if p.timer.is_none() {
                    p.timer = Some(self.t);
                    p.rtl_phase = 0;
                }
                self.rtl_step(e, dt);
                return;
            }
            MissionItem::ChangeSpeed { speed } => {
                let _ = self.params.set("REF_VEL_MAX", speed.clamp(0.1, 20.0));
                done = true;
            }
            MissionItem::Yaw { yaw } => {
                let (r, pi, _) = self.att_ref.attitude.euler_angles();
                let target = attitude.map_or(UnitQuaternion::from_euler_angles(r, pi, yaw), |q| {
                    let (r, pi, _) = q.euler_angles();
                    UnitQuaternion::from_euler_angles(r, pi, yaw)
                });
                self.rotation = Rotation::Attitude(target);
                done = log(&(e.attitude.inverse() * target)).norm() < 2f64.to_radians();
            }
            MissionItem::Jump { target, repeat } => {
                if p.jumps.len() < n {
                    p.jumps.resize(n, 0);
                }
                let i = p.current;
                p.reached.push(i);
                p.timer = None;
                if p.jumps[i] < repeat {
                    p.jumps[i] += 1;
                    p.current = target;
                } else {
                    p.current += 1;
                }
                return;
            }
            MissionItem::Attitude { roll, pitch, yaw } => {
                let q = UnitQuaternion::from_euler_angles(roll, pitch, yaw);
                p.attitude = Some(q);
                self.rotation = Rotation::Attitude(q);
                done = true;
            }
        }
        if done {
            let p = &mut self.progress;
            let i = p.current;
            p.reached.push(i);
            p.current += 1;
            p.timer = None;
            self.say(false, format!("mission item {i} reached"));
        }
    }

    /// Advances the reference models towards the targets; returns what the
    /// translational loop tracks.
    fn advance_references(&mut self, e: &Estimate, dt: f64) -> ForceDemand {
        let g = &self.gains;
        let force = match self.translation {
            Translation::Hold => {
                self.translation = Translation::hold_at(self.pos_ref.position);
                ForceDemand::Track(self.pos_ref)
            }
            Translation::Position {
                position,
                velocity,
                acceleration,
            } => {
                self.pos_ref.to_position(&position, &velocity, &g.pos, dt);
                self.pos_ref.acceleration += acceleration;
                let r = self.pos_ref;
                self.pos_ref.acceleration -= acceleration;
                ForceDemand::Track(r)
            }
            Translation::Velocity(v) => {
                self.pos_ref.to_velocity(&v, &g.pos, dt);
                ForceDemand::Track(self.pos_ref)
            }
            Translation::BodyForce(f) => {
                self.pos_ref = PositionRef::at(e.position);
                ForceDemand::Body(f)
            }
        };
        match self.rotation {
            Rotation::Hold => {
                self.rotation = Rotation::Attitude(self.att_ref.attitude);
            }
            Rotation::Attitude(q) => self.att_ref.to_attitude(&q, &g.att, dt),
            Rotation::Rates(w) => self.att_ref.to_rates(&w, &g.att, dt),
        }
        force
    }
}
