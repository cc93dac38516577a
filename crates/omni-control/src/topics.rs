//! The plain messages between the controller's parts and its users, as
//! PX4's uORB topics are: modes and states, commands and their results,
//! targets, the output of a step, events for the ground station.

use nalgebra::Vector3;
use omni_model::{RotorVector, Wrench};

use crate::geofence::Fence;
use crate::mission::MissionPlan;
use crate::navigator::manual::Sticks;
use crate::navigator::orbit::OrbitRequest;
use crate::setpoint::{Rotation, Setpoint, Translation};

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
    /// Orbit (MAV_CMD_DO_ORBIT): round a circle, the yaw as asked.
    Orbit,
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
    /// Replace the geofence's regions.
    UploadFence(Fence),
    /// Replace the rally points (NED, m): a return goes to the nearest of
    /// them and home (RTL_TYPE).
    UploadRally(Vec<Vector3<f64>>),
    /// Start the mission from its first item (switches to AUTO.MISSION).
    StartMission,
    /// Make item `0-based index` the one flown next (the mode is unchanged).
    SetMissionCurrent(usize),
    /// The ground link is alive (any message from a ground station).
    LinkAlive,
    /// A rotor (0-based) was repaired: it rejoins the allocation.
    RotorRepaired(usize),
    /// Home here (None: where the vehicle is), NED, m (MAV_CMD_DO_SET_HOME).
    SetHome(Option<Vector3<f64>>),
    /// Horizontal speed in the position modes (not in a mission, which has
    /// its own), m/s; None goes back to REF_VEL_MAX (MAV_CMD_DO_CHANGE_SPEED).
    ChangeSpeed(Option<f64>),
    /// Orbit a circle (MAV_CMD_DO_ORBIT); what it leaves out is kept.
    Orbit(OrbitRequest),
    /// Stick input, fresh now (MANUAL_CONTROL): flies POSCTL.
    Sticks(Sticks),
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

/// Where the parts of the controller say what happened, stamped with the
/// time of the step.
#[derive(Debug, Clone, Default)]
pub struct Log {
    t: f64,
    events: Vec<Event>,
}

impl Log {
    /// Stamps what follows with time `t`, s.
    pub fn at(&mut self, t: f64) {
        self.t = t;
    }

    /// Says something; `warning` for a warning or worse.
    pub fn say(&mut self, warning: bool, text: impl Into<String>) {
        self.events.push(Event {
            t: self.t,
            warning,
            text: text.into(),
        });
    }

    /// Everything said since the last call.
    pub fn take(&mut self) -> Vec<Event> {
        std::mem::take(&mut self.events)
    }
}

/// What the loops are to hold: a translation and a rotation, flown
/// independently (the navigator's output, PX4's position setpoint).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Targets {
    /// Translational target.
    pub translation: Translation,
    /// Rotational target.
    pub rotation: Rotation,
}

impl Default for Targets {
    fn default() -> Self {
        Targets {
            translation: Translation::Hold,
            rotation: Rotation::Hold,
        }
    }
}

/// What one step commands, for `N` rotors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output<const N: usize = 8> {
    /// Rotor speed commands, rad/s.
    pub speeds: RotorVector<N>,
    /// Wrench demanded of the allocator, body FRD.
    pub demand: Wrench,
    /// Wrench the allocation gives, body FRD.
    pub achieved: Wrench,
    /// Whether the allocator saturated.
    pub saturated: bool,
}

impl<const N: usize> Output<N> {
    /// Rotors still, nothing demanded.
    pub fn idle() -> Output<N> {
        Output {
            speeds: RotorVector::<N>::zeros(),
            demand: Wrench::zeros(),
            achieved: Wrench::zeros(),
            saturated: false,
        }
    }
}

/// Mission progress, as reported (the executor's own state is apart).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MissionProgress {
    /// Item being flown (0-based).
    pub current: usize,
    /// The last items reached, oldest first (with repeats from jumps; at
    /// most [`MissionProgress::KEPT`] of them).
    pub reached: std::collections::VecDeque<usize>,
    /// How many items were reached in all.
    pub reached_count: u64,
    /// Whether the last item has been reached.
    pub finished: bool,
}

impl MissionProgress {
    /// How many of the last items reached are kept (memory stays bounded
    /// however long a mission loops).
    pub const KEPT: usize = 64;

    /// Item `i` (0-based) was reached.
    pub fn reach(&mut self, i: usize) {
        if self.reached.len() == Self::KEPT {
            self.reached.pop_front();
        }
        self.reached.push_back(i);
        self.reached_count += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mission_progress_keeps_the_last_items_reached_and_counts_all() {
        let mut p = MissionProgress::default();
        for k in 0..10_000 {
            p.reach(k % 3);
        }
        assert_eq!(p.reached_count, 10_000);
        assert_eq!(p.reached.len(), MissionProgress::KEPT);
        assert_eq!(p.reached.back(), Some(&(9_999 % 3)));
    }
}
