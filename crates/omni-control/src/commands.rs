//! Commands, applied between steps: each is checked and either changes the
//! commander's or the navigator's state, or is refused with the reason.

use nalgebra::Vector3;

use crate::commander::{Commander, FailsafeAction};
use crate::controller::FlightController;
use crate::navigator::{Orbit, OrbitRequest};
use crate::params::{
    limits, COM_ARM_MAX_VEL, COM_OF_LOSS_T, MC_ORBIT_RAD_MAX, MIS_TAKEOFF_ALT, REF_ACC_MAX,
    REF_VEL_MAX,
};
use crate::reference::{AttitudeRef, PositionRef};
use crate::setpoint::{Setpoint, Translation};
use crate::topics::{Command, CommandResult, Mode, Targets};

use CommandResult::{Accepted, Denied, TemporarilyRejected};

impl<const N: usize> FlightController<N> {
    /// Applies a command (between steps).
    pub fn command(&mut self, cmd: Command) -> CommandResult {
        // A parameter set earlier in this tick holds for this command too
        // (MIS_TAKEOFF_ALT before NAV_TAKEOFF in one burst).
        self.refresh_gains();
        match cmd {
            Command::RotorRepaired(i) => self.repair(i),
            Command::LinkAlive => {
                let c = &mut self.commander;
                c.failsafes.link_alive(self.t, &mut self.log);
                Accepted
            }
            Command::Arm { force } => self.arm(force),
            Command::Disarm { force } => {
                if self.commander.armed && !self.land.on_ground() && !force {
                    return Denied("in the air: land first, or force".into());
                }
                self.disarm("disarmed");
                Accepted
            }
            Command::SetMode(mode) => self.set_mode(mode),
            Command::Takeoff { altitude } => self.takeoff(altitude),
            Command::Land => self.set_mode(Mode::Land),
            Command::ReturnToLaunch => self.set_mode(Mode::Rtl),
            Command::Reposition { position } => self.reposition(position),
            Command::Offboard(sp) => self.offboard(sp),
            Command::UploadMission(plan) => self.navigator.mission.upload(plan),
            Command::UploadFence(fence) => {
                self.commander.fence = fence;
                Accepted
            }
            Command::UploadRally(points) => {
                if !points.iter().all(|p| p.iter().all(|v| v.is_finite())) {
                    return Denied("rally point not finite".into());
                }
                self.commander.rally = points;
                Accepted
            }
            Command::StartMission => {
                self.navigator.mission.restart();
                self.set_mode(Mode::Mission)
            }
            Command::SetMissionCurrent(i) => self.navigator.mission.set_current(i),
            Command::SetHome(at) => self.set_home(at),
            Command::ChangeSpeed(speed) => self.change_speed(speed),
            Command::Orbit(request) => self.start_orbit(&request),
            Command::Sticks(s) => {
                if !s.valid() {
                    return Denied("stick input out of range or not finite".into());
                }
                self.commander.sticks = Some((s, self.t));
                Accepted
            }
        }
    }

    /// MAV_CMD_DO_ORBIT: the orbit in progress (or a new one from here)
    /// with what the request gives, flown in Orbit mode. Refused when its
    /// speed is over the speed limit (REF_VEL_MAX, or DO_CHANGE_SPEED's) or
    /// its centripetal acceleration over REF_ACC_MAX (PX4 checks its own
    /// limits alike).
    fn start_orbit(&mut self, r: &OrbitRequest) -> CommandResult {
        let finite = |v: Option<f64>| v.is_none_or(f64::is_finite);
        let centre_ok = r
            .centre
            .is_none_or(|c| c.iter().all(|v| v.is_finite() && v.abs() < 1e7));
        if !(finite(r.radius) && finite(r.speed) && finite(r.z) && centre_ok) {
            return Denied("orbit: not finite".into());
        }
        if r.z.is_some_and(|z| z > -limits::REPOSITION_MIN_HEIGHT) {
            return Denied(format!(
                "orbit: under {} m above ground",
                limits::REPOSITION_MIN_HEIGHT
            ));
        }
        if !self.commander.armed || self.land.on_ground() {
            return TemporarilyRejected("not flying".into());
        }
        let c = self.nav_context();
        let mut o = match self.navigator.orbit {
            Some(o) if self.commander.mode == Mode::Orbit => o,
            _ => Orbit::start(&c, c.settings.orbit_yaw),
        };
        o.apply(r, self.params.get(MC_ORBIT_RAD_MAX), &c);
        let (v, a) = (o.speed.abs(), o.speed * o.speed / o.radius);
        let v_max = self.speed_override.unwrap_or(self.params.get(REF_VEL_MAX));
        let a_max = self.params.get(REF_ACC_MAX);
        if v > v_max {
            return Denied(format!("orbit: {v} m/s over the speed limit, {v_max} m/s"));
        }
        if a > a_max {
            return Denied(format!(
                "orbit: {v} m/s on {} m needs {a:.1} m/s^2, over REF_ACC_MAX {a_max}",
                o.radius
            ));
        }
        self.commander.failsafes.cancel_pending_landing();
        self.navigator.orbit = Some(o);
        // Entering keeps the orbit just set; in Orbit the next step flies it.
        if self.commander.mode != Mode::Orbit {
            self.enter(Mode::Orbit);
        }
        Accepted
    }

    /// MAV_CMD_DO_SET_HOME: home at a finite point, or where the vehicle is.
    fn set_home(&mut self, at: Option<Vector3<f64>>) -> CommandResult {
        let at = at.unwrap_or(self.estimator.estimate().position);
        if !at.iter().all(|v| v.is_finite()) {
            return Denied("home must be finite".into());
        }
        self.commander.home = at;
        self.commander.home_fixed = true;
        self.log.say(false, "home set");
        Accepted
    }

    /// MAV_CMD_DO_CHANGE_SPEED outside a mission: the reference's speed
    /// limit in the position modes, within limits::MISSION_SPEED.
    fn change_speed(&mut self, speed: Option<f64>) -> CommandResult {
        use crate::params::limits::MISSION_SPEED;
        match speed {
            Some(v) if !(MISSION_SPEED.0..=MISSION_SPEED.1).contains(&v) => Denied(format!(
                "speed {v} m/s outside {}..{}",
                MISSION_SPEED.0, MISSION_SPEED.1
            )),
            // In a mission it is the mission's speed until an item sets
            // another (PX4); elsewhere the position modes' (-2: back to
            // REF_VEL_MAX in either).
            Some(v) if self.orbit().is_some_and(|o| o.speed.abs() > v) => Denied(format!(
                "speed {v} m/s under the orbit's: give the orbit a lower speed first"
            )),
            _ if self.commander.mode == Mode::Mission => {
                self.navigator.mission.set_cruise(speed);
                Accepted
            }
            _ => {
                self.speed_override = speed;
                Accepted
            }
        }
    }

    /// Why arming would be refused now (None: it would be accepted).
    pub fn preflight(&self) -> Option<String> {
        if let Some(i) = self.failures.failed().iter().position(|f| *f) {
            return Some(format!("rotor {} failed: repair it before arming", i + 1));
        }
        if let Some(why) = self.hover.refusal(&self.vehicle) {
            return Some(why);
        }
        if !self.estimator.healthy() {
            return Some("estimate not healthy (no attitude or position fix)".into());
        }
        if let Some(why) = self.fence_refusal() {
            return Some(why);
        }
        Commander::moving(self.estimator.estimate(), self.params.get(COM_ARM_MAX_VEL))
    }

    /// Why the fence refuses arming here, if it does (PX4: outside the
    /// geofence while GF_ACTION acts). Home moves here at arming, so only
    /// the regions can refuse.
    fn fence_refusal(&self) -> Option<String> {
        let l = &self.gains.failsafe;
        if l.fence_action == FailsafeAction::None {
            return None;
        }
        let here = self.estimator.estimate().position;
        let breach = self.commander.fence.breach(&here, &here, &l.fence)?;
        Some(format!("vehicle {breach}"))
    }

    fn repair(&mut self, i: usize) -> CommandResult {
        if i >= N {
            return Denied(format!("no rotor {}", i + 1));
        }
        if self.failures.repair(i) {
            self.log
                .say(false, format!("rotor {} back in the allocation", i + 1));
            self.allocation_changed();
        }
        Accepted
    }

    fn arm(&mut self, force: bool) -> CommandResult {
        if self.commander.armed {
            return Accepted;
        }
        if !force {
            if let Some(why) = self.preflight() {
                self.log.say(true, format!("arming refused: {why}"));
                return Denied(why);
            }
        }
        let e = *self.estimator.estimate();
        let c = &mut self.commander;
        c.armed = true;
        c.failsafes.armed(self.t);
        c.home = e.position;
        c.home_fixed = true;
        self.pos_ref = PositionRef::at(e.position);
        self.att_ref = AttitudeRef::at(e.attitude);
        self.navigator.targets = Targets::default();
        self.reset_pose();
        self.log.say(false, "armed");
        Accepted
    }

    fn set_mode(&mut self, mode: Mode) -> CommandResult {
        let c = &self.commander;
        match mode {
            Mode::Offboard if !c.offboard_fresh(self.t, self.params.get(COM_OF_LOSS_T)) => {
                return TemporarilyRejected("offboard needs a fresh setpoint first".into());
            }
            Mode::Mission if self.navigator.mission.plan().items.is_empty() => {
                return Denied("no mission uploaded".into());
            }
            Mode::Orbit if !c.armed || self.land.on_ground() => {
                return TemporarilyRejected("orbit needs the vehicle flying".into());
            }
            Mode::Takeoff | Mode::Land | Mode::Rtl | Mode::Mission if !c.armed => {
                return TemporarilyRejected("not armed".into());
            }
            _ => {}
        }
        // A mode the user chose ends a failsafe's pending landing.
        self.commander.failsafes.cancel_pending_landing();
        if mode != self.commander.mode {
            self.enter(mode);
        }
        Accepted
    }

    /// NAV_TAKEOFF: to `altitude` m above home for this takeoff (None:
    /// MIS_TAKEOFF_ALT); the parameter is not changed.
    fn takeoff(&mut self, altitude: Option<f64>) -> CommandResult {
        if let Some(a) = altitude {
            let s = MIS_TAKEOFF_ALT.spec();
            if !(a > 0.0 && a.is_finite()) {
                return Denied(format!("takeoff altitude must be positive, got {a}"));
            }
            if a < s.min || a > s.max {
                return Denied(format!("takeoff altitude {a} m is out of range"));
            }
        }
        if !self.commander.armed {
            return TemporarilyRejected("not armed".into());
        }
        self.navigator.takeoff.requested = altitude;
        if self.commander.mode == Mode::Takeoff {
            // A new altitude for the takeoff under way.
            self.commander.failsafes.cancel_pending_landing();
            self.enter(Mode::Takeoff);
            return Accepted;
        }
        self.set_mode(Mode::Takeoff)
    }

    /// DO_REPOSITION: as PX4, fly there in AUTO.LOITER, holding the
    /// attitude it has (no rates carried over).
    fn reposition(&mut self, position: Vector3<f64>) -> CommandResult {
        if !position.iter().all(|v| v.is_finite()) || position.norm() > 1e4 {
            return Denied("position is not finite".into());
        }
        if position.z > -limits::REPOSITION_MIN_HEIGHT {
            return Denied(format!(
                "{:.1} m above ground: under {} m",
                -position.z,
                limits::REPOSITION_MIN_HEIGHT
            ));
        }
        if !self.commander.armed || self.land.on_ground() {
            return TemporarilyRejected("not flying".into());
        }
        self.commander.failsafes.cancel_pending_landing();
        self.enter(Mode::Loiter);
        self.navigator.targets.translation = Translation::hold_at(position);
        Accepted
    }

    fn offboard(&mut self, sp: Setpoint) -> CommandResult {
        // A stream repeats its setpoint: the one taken last needs no check.
        let same = self.commander.offboard.is_some_and(|(last, _)| last == sp);
        if let Some(why) = (!same).then(|| sp.refusal()).flatten() {
            self.log
                .say(true, format!("offboard setpoint refused: {why}"));
            return Denied(format!("setpoint is {why}"));
        }
        self.commander.offboard = Some((sp, self.t));
        Accepted
    }
}
