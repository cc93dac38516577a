//! AUTO.MISSION: the executor of a [`MissionPlan`]. Its progress report
//! ([`MissionProgress`]) is apart from its own state (timers, jump counts,
//! the attitude and speed the plan set, the phase of a landing or return):
//! a speed change is state of the mission, never a parameter write.

use nalgebra::{UnitQuaternion, Vector3};

use super::{land, level, takeoff, Done, NavContext, Rtl};
use crate::commander::LandDetector;
use crate::mission::{MissionItem, MissionPlan};
use crate::params::limits::{LAND_POINT_ARRIVED, LAND_POINT_SPEED, MISSION_SPEED, YAW_TOL};
use crate::reference::log as rotation_log;
use crate::setpoint::{Rotation, Translation};
use crate::topics::{CommandResult, Log, MissionProgress, Targets};

/// Where a mission landing is.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
enum LandPhase {
    /// Flying over the landing point.
    #[default]
    Approach,
    /// Descending.
    Descend,
}

/// What the executor keeps between steps; a restart clears it.
#[derive(Debug, Clone, Default)]
struct Run {
    /// Times each item jumped so far.
    jumps: Vec<u32>,
    /// When the current item began (waits), or whether it began.
    timer: Option<f64>,
    /// The body attitude the plan asked for (MAV_CMD_USER_1), if any.
    attitude: Option<UnitQuaternion<f64>>,
    /// The speed the plan asked for (DO_CHANGE_SPEED), m/s.
    cruise: Option<f64>,
    /// A landing item's phase.
    landing: LandPhase,
    /// A return item's state.
    rtl: Rtl,
    /// A takeoff item's target, NED, m.
    climb: Vector3<f64>,
}

/// The plan, its progress and the executor's state.
#[derive(Debug, Clone, Default)]
pub struct MissionExecutor {
    plan: MissionPlan,
    progress: MissionProgress,
    run: Run,
}

impl MissionExecutor {
    /// The plan.
    pub fn plan(&self) -> &MissionPlan {
        &self.plan
    }

    /// Progress so far.
    pub fn progress(&self) -> &MissionProgress {
        &self.progress
    }

    /// The largest reference speed the plan set, m/s (None: REF_VEL_MAX).
    pub fn cruise(&self) -> Option<f64> {
        self.run.cruise
    }

    /// The largest reference speed from now on, m/s (None: REF_VEL_MAX), as
    /// a DO_CHANGE_SPEED item would set it (the command's, mid-mission).
    pub fn set_cruise(&mut self, speed: Option<f64>) {
        self.run.cruise = speed.map(|v| v.clamp(MISSION_SPEED.0, MISSION_SPEED.1));
    }

    /// Replaces the plan (checked first); progress starts over.
    pub fn upload(&mut self, plan: MissionPlan) -> CommandResult {
        match plan.validate() {
            Ok(()) => {
                self.plan = plan;
                self.restart();
                CommandResult::Accepted
            }
            Err((i, why)) => CommandResult::Denied(format!("mission item {i}: {why}")),
        }
    }

    /// From the first item again, nothing of an earlier run kept.
    pub fn restart(&mut self) {
        self.progress = MissionProgress::default();
        self.run = Run::default();
    }

    /// Makes item `i` (0-based) the one flown next.
    pub fn set_current(&mut self, i: usize) -> CommandResult {
        if i >= self.plan.items.len() {
            return CommandResult::Denied(format!("no mission item {i}"));
        }
        self.progress.current = i;
        self.progress.finished = false;
        self.run.timer = None;
        CommandResult::Accepted
    }

    /// Touchdown while flying the mission: a landing or return item is done.
    pub fn landed(&mut self) {
        let p = &mut self.progress;
        if let Some(MissionItem::Land { .. } | MissionItem::ReturnToLaunch) =
            self.plan.items.get(p.current)
        {
            p.reach(p.current);
            p.current += 1;
            p.finished = p.current >= self.plan.items.len();
            self.run.timer = None;
        }
    }

    /// One step of the current item.
    pub fn step(
        &mut self,
        c: &NavContext,
        t: &mut Targets,
        land: &mut LandDetector,
        log: &mut Log,
    ) -> Option<Done> {
        let n = self.plan.items.len();
        let Some(&item) = self.plan.items.get(self.progress.current) else {
            if !self.progress.finished {
                self.progress.finished = true;
                log.say(false, "mission finished");
            }
            return None;
        };
        let done = match item {
            MissionItem::Land { at } => return self.land(at, c, t, land),
            MissionItem::ReturnToLaunch => {
                if self.run.timer.is_none() {
                    self.run.timer = Some(c.t);
                    self.run.rtl = Rtl::default();
                }
                return self.run.rtl.step(c, t, land, log);
            }
            MissionItem::Jump { target, repeat } => {
                self.jump(n, target, repeat);
                return None;
            }
            _ => self.item(item, c, t, land),
        };
        if done {
            let p = &mut self.progress;
            let i = p.current;
            p.reach(i);
            p.current += 1;
            self.run.timer = None;
            log.say(false, format!("mission item {i} reached"));
        }
        None
    }

    /// An item that ends by itself (not a landing, return or jump): true when done.
    fn item(
        &mut self,
        item: MissionItem,
        c: &NavContext,
        t: &mut Targets,
        land: &mut LandDetector,
    ) -> bool {
        let (e, run) = (c.estimate, &mut self.run);
        match item {
            MissionItem::Waypoint {
                position,
                hold,
                acceptance,
                yaw,
            } => {
                t.translation = Translation::hold_at(position);
                t.rotation = Rotation::Attitude(match (run.attitude, yaw) {
                    (Some(q), _) => q,
                    (None, Some(y)) => UnitQuaternion::from_euler_angles(0.0, 0.0, y),
                    (None, None) => c.reference_attitude,
                });
                if (e.position - position).norm() > acceptance {
                    return false;
                }
                c.t - *run.timer.get_or_insert(c.t) >= hold
            }
            MissionItem::Takeoff { altitude } => {
                if run.timer.is_none() {
                    run.timer = Some(c.t);
                    run.climb = takeoff::above(e, &c.home, altitude);
                    t.translation = Translation::hold_at(run.climb);
                    t.rotation = run
                        .attitude
                        .map_or_else(|| level(&e.attitude), Rotation::Attitude);
                    land.taking_off();
                }
                let up = takeoff::reached(e, &run.climb);
                if up {
                    land.airborne();
                }
                up
            }
            MissionItem::LoiterTime { seconds } | MissionItem::Delay { seconds } => {
                let since = *run.timer.get_or_insert(c.t);
                if matches!(item, MissionItem::LoiterTime { .. }) && since == c.t {
                    t.translation = Translation::hold_at(c.reference_position);
                }
                c.t - since >= seconds
            }
            MissionItem::ChangeSpeed { speed } => {
                run.cruise = Some(speed.clamp(MISSION_SPEED.0, MISSION_SPEED.1));
                true
            }
            MissionItem::Yaw { yaw } => {
                let (r, p, _) = run.attitude.unwrap_or(c.reference_attitude).euler_angles();
                let target = UnitQuaternion::from_euler_angles(r, p, yaw);
                t.rotation = Rotation::Attitude(target);
                rotation_log(&(e.attitude.inverse() * target)).norm() < YAW_TOL
            }
            MissionItem::Attitude { roll, pitch, yaw } => {
                let q = UnitQuaternion::from_euler_angles(roll, pitch, yaw);
                run.attitude = Some(q);
                t.rotation = Rotation::Attitude(q);
                true
            }
            MissionItem::LandStart => true,
            MissionItem::Land { .. } | MissionItem::ReturnToLaunch | MissionItem::Jump { .. } => {
                false
            }
        }
    }

    /// DO_JUMP: back to `target` until it jumped `repeat` times, then on.
    fn jump(&mut self, n: usize, target: usize, repeat: u32) {
        let (p, run) = (&mut self.progress, &mut self.run);
        if run.jumps.len() < n {
            run.jumps.resize(n, 0);
        }
        let i = p.current;
        p.reach(i);
        run.timer = None;
        if run.jumps[i] < repeat {
            run.jumps[i] += 1;
            p.current = target;
        } else {
            p.current += 1;
        }
    }

    /// NAV_LAND: over the point first (if it has one), level; then descend.
    fn land(
        &mut self,
        at: Option<Vector3<f64>>,
        c: &NavContext,
        t: &mut Targets,
        land: &mut LandDetector,
    ) -> Option<Done> {
        let (e, run) = (c.estimate, &mut self.run);
        if run.timer.is_none() {
            run.timer = Some(c.t);
            run.landing = LandPhase::Approach;
            land.restart_touchdown();
            let r = c.reference_position;
            let over = at.map_or(r, |a| Vector3::new(a.x, a.y, r.z));
            t.translation = Translation::hold_at(over);
            t.rotation = level(&e.attitude);
        }
        if run.landing == LandPhase::Descend {
            return land::descend(c, t, land);
        }
        if let Translation::Position { position, .. } = t.translation {
            let there = (e.position - position).norm() < LAND_POINT_ARRIVED;
            if there && e.velocity.norm() < LAND_POINT_SPEED {
                run.landing = LandPhase::Descend;
            }
        }
        None
    }
}
