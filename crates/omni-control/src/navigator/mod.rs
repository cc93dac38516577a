//! The navigator: where each mode goes. Takeoff, land, return and the
//! mission are small state machines, each with an `enum` of phases, that
//! set the [`Targets`] the loops hold. It writes no parameters: a takeoff's
//! altitude belongs to that takeoff, a mission's speed change to that
//! mission.

pub mod land;
pub mod manual;
pub mod mission;
pub mod orbit;
pub mod rtl;
pub mod takeoff;

use nalgebra::{UnitQuaternion, Vector3};
use omni_model::Wrench;

use crate::commander::LandDetector;
use crate::estimator::Estimate;
use crate::params::{self, Params};
use crate::setpoint::{Rotation, Setpoint, Translation};
use crate::topics::{Log, Mode, Targets};

pub use manual::{Manual, StickLimits, Sticks, FLOOR_CLEARANCE};
pub use mission::MissionExecutor;
pub use orbit::{Orbit, OrbitRequest, YawBehaviour};
pub use rtl::{ReturnType, Rtl};
pub use takeoff::Takeoff;

/// What the navigator reads in one step.
#[derive(Debug, Clone, Copy)]
pub struct NavContext<'a> {
    /// Time, s.
    pub t: f64,
    /// Step, s.
    pub dt: f64,
    /// The estimate.
    pub estimate: &'a Estimate,
    /// Home, NED, m.
    pub home: Vector3<f64>,
    /// Where the position reference is, NED, m.
    pub reference_position: Vector3<f64>,
    /// How fast the position reference moves, NED, m/s.
    pub reference_velocity: Vector3<f64>,
    /// The attitude reference, body FRD to NED.
    pub reference_attitude: UnitQuaternion<f64>,
    /// The offboard setpoint in force (OFFBOARD).
    pub offboard: Option<&'a Setpoint>,
    /// The stick input, while fresh (COM_RC_LOSS_T).
    pub sticks: Option<&'a Sticks>,
    /// The rally points, NED, m.
    pub rally: &'a [Vector3<f64>],
    /// Settings from parameters.
    pub settings: NavSettings,
}

/// The navigator's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavSettings {
    /// MIS_TAKEOFF_ALT: takeoff altitude above home when none is given, m.
    pub takeoff_alt: f64,
    /// MPC_LAND_SPEED, m/s.
    pub land_speed: f64,
    /// LNDMC_TRIG_TIME, s.
    pub touchdown_time: f64,
    /// RTL_RETURN_ALT, m.
    pub return_alt: f64,
    /// RTL_TYPE: where a return goes.
    pub return_type: ReturnType,
    /// MC_ORBIT_YAW_MOD: the yaw of an orbit that gives none.
    pub orbit_yaw: YawBehaviour,
    /// REF_POS_W: the position reference's bandwidth, rad/s.
    pub position_omega: f64,
    /// Position mode's stick limits.
    pub sticks: StickLimits,
}

impl NavSettings {
    /// The settings in a parameter set.
    pub fn of(p: &Params) -> NavSettings {
        NavSettings {
            takeoff_alt: p.get(params::MIS_TAKEOFF_ALT),
            land_speed: p.get(params::MPC_LAND_SPEED),
            touchdown_time: p.get(params::LNDMC_TRIG_TIME),
            return_alt: p.get(params::RTL_RETURN_ALT),
            return_type: ReturnType::from_rtl_type(p.get(params::RTL_TYPE)),
            orbit_yaw: YawBehaviour::from_mavlink(p.get(params::MC_ORBIT_YAW_MOD) as u32)
                .unwrap_or(YawBehaviour::FrontToCentre),
            position_omega: p.get(params::REF_POS_W),
            sticks: StickLimits {
                speed: p.get(params::REF_VEL_MAX),
                climb: p.get(params::MPC_Z_VEL_MAX_UP),
                descent: p.get(params::MPC_Z_VEL_MAX_DN),
                yaw_rate: p.get(params::MPC_MAN_Y_MAX).to_radians(),
                tilt: p.get(params::MPC_MAN_TILT_MAX).to_radians(),
                accel: p.get(params::MPC_ACC_HOR),
                angular_accel: p.get(params::REF_MAN_ANGACC),
            },
        }
    }
}

impl Default for NavSettings {
    /// The parameters' defaults.
    fn default() -> Self {
        NavSettings::of(&Params::default())
    }
}

impl<'a> NavContext<'a> {
    /// At time 0 in 1 ms steps, the references at rest where the estimate
    /// is, home at the origin, no setpoints, default settings (for tests
    /// and tools that step one part alone).
    pub fn at_rest(estimate: &'a Estimate) -> NavContext<'a> {
        NavContext {
            t: 0.0,
            dt: 0.001,
            estimate,
            home: Vector3::zeros(),
            reference_position: estimate.position,
            reference_velocity: Vector3::zeros(),
            reference_attitude: estimate.attitude,
            offboard: None,
            sticks: None,
            rally: &[],
            settings: NavSettings::default(),
        }
    }
}

/// A mode's work that ends in something the commander must act on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Done {
    /// Takeoff reached its target (NED, m): loiter there.
    TakeoffComplete(Vector3<f64>),
    /// Touchdown: disarm.
    Landed,
}

impl Navigator {
    /// POSCTL: the sticks while fresh; when they go stale, a stop and hold
    /// where the vehicle comes to rest (the RC-loss failsafe acts beside).
    fn sticks(&mut self, c: &NavContext) {
        let t = &mut self.targets;
        match (c.sticks, &mut self.manual) {
            (Some(s), manual) => {
                manual
                    .get_or_insert_with(|| Manual::start(c))
                    .step(s, &c.settings.sticks, c, t);
            }
            (None, manual @ Some(_)) => {
                *manual = None;
                t.translation = Translation::hold_at(manual::stop_point(c));
                t.rotation = Rotation::Attitude(c.reference_attitude);
            }
            (None, None) => {}
        }
    }
}

/// Level at the yaw of an attitude (for takeoff, landing and return).
pub fn level(q: &UnitQuaternion<f64>) -> Rotation {
    Rotation::Attitude(UnitQuaternion::from_euler_angles(
        0.0,
        0.0,
        q.euler_angles().2,
    ))
}

/// The navigator's state.
#[derive(Debug, Clone, Default)]
pub struct Navigator {
    /// What the loops hold.
    pub targets: Targets,
    /// AUTO.TAKEOFF.
    pub takeoff: Takeoff,
    /// AUTO.RTL.
    pub rtl: Rtl,
    /// AUTO.MISSION: plan, progress, execution.
    pub mission: MissionExecutor,
    /// The orbit flown in Orbit mode (None in other modes).
    pub orbit: Option<Orbit>,
    /// Position mode flown by sticks (None while they are not in use).
    pub manual: Option<Manual>,
}

impl Navigator {
    /// Entering `mode`: capture what it holds.
    pub fn enter(&mut self, mode: Mode, c: &NavContext, land: &mut LandDetector) {
        if mode != Mode::Orbit {
            self.orbit = None;
        }
        self.manual = None;
        let t = &mut self.targets;
        match mode {
            Mode::Orbit => {
                // A DO_ORBIT sets its orbit first; a mode change starts PX4's.
                let o = self
                    .orbit
                    .get_or_insert_with(|| Orbit::start(c, c.settings.orbit_yaw));
                o.step(c, t);
            }
            Mode::Hold | Mode::Loiter => {
                t.translation = Translation::hold_at(c.reference_position);
                t.rotation = Rotation::Attitude(c.reference_attitude);
            }
            Mode::Takeoff => self.takeoff.start(c, t, land),
            Mode::Land => land::start(c, t, land),
            Mode::Rtl => self.rtl = Rtl::default(),
            Mode::Mission | Mode::Offboard => {}
        }
    }

    /// One step of `mode`: the targets move on; an open-loop wrench when
    /// the offboard setpoint is one; what ended, if anything.
    #[inline]
    pub fn step(
        &mut self,
        mode: Mode,
        c: &NavContext,
        land: &mut LandDetector,
        log: &mut Log,
    ) -> (Option<Wrench>, Option<Done>) {
        let t = &mut self.targets;
        let done = match mode {
            Mode::Hold => {
                self.sticks(c);
                None
            }
            Mode::Loiter => None,
            Mode::Orbit => {
                if let Some(o) = &mut self.orbit {
                    o.step(c, t);
                }
                None
            }
            Mode::Takeoff => self.takeoff.step(c),
            Mode::Land => land::descend(c, t, land),
            Mode::Rtl => self.rtl.step(c, t, land, log),
            Mode::Mission => self.mission.step(c, t, land, log),
            Mode::Offboard => match c.offboard {
                Some(Setpoint::Wrench(w)) => return (Some(*w), None),
                Some(&Setpoint::Pose {
                    translation,
                    rotation,
                }) => {
                    *t = Targets {
                        translation,
                        rotation,
                    };
                    None
                }
                None => None,
            },
        };
        (None, done)
    }
}
