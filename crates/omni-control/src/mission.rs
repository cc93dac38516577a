//! Mission plans: what AUTO.MISSION flies. Positions are local NED (m) from
//! the origin; altitudes are above home. The protocol that uploads a plan
//! (MAVLink's mission items) maps onto these in the link crate.

use nalgebra::Vector3;

/// One mission item.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MissionItem {
    /// Fly to a point, NED m; wait `hold` s within `acceptance` m; optional
    /// yaw (rad) to hold there.
    Waypoint {
        /// Target, NED, m.
        position: Vector3<f64>,
        /// Hold time once reached, s.
        hold: f64,
        /// Acceptance radius, m.
        acceptance: f64,
        /// Yaw to hold, rad (None: keep).
        yaw: Option<f64>,
    },
    /// Take off to an altitude above home, m.
    Takeoff {
        /// Altitude above home, m.
        altitude: f64,
    },
    /// Land, then disarm: first over `at` (NED, m; its z is ignored) if
    /// given, else where the vehicle is.
    Land {
        /// Where to land, NED (horizontal part used).
        at: Option<Vector3<f64>>,
    },
    /// Hold position for a time, s.
    LoiterTime {
        /// Seconds.
        seconds: f64,
    },
    /// Return to home and land.
    ReturnToLaunch,
    /// Change the largest reference speed, m/s.
    ChangeSpeed {
        /// m/s.
        speed: f64,
    },
    /// Turn to an absolute yaw, rad, and continue once there (2 degrees).
    Yaw {
        /// rad (NED: 0 north, positive clockwise from above).
        yaw: f64,
    },
    /// Wait, s.
    Delay {
        /// Seconds.
        seconds: f64,
    },
    /// Go back to item `target` (0-based), `repeat` times in all.
    Jump {
        /// Item index to jump to.
        target: usize,
        /// How many times to jump.
        repeat: u32,
    },
    /// Where a landing sequence starts (DO_LAND_START): a marker, passed at
    /// once; MAV_CMD_DO_LAND_START flies the mission from here.
    LandStart,
    /// The body attitude to hold on the following legs (roll, pitch, yaw,
    /// rad): what no common multirotor can do (MAV_CMD_USER_1 on the link).
    Attitude {
        /// Roll, rad.
        roll: f64,
        /// Pitch, rad.
        pitch: f64,
        /// Yaw, rad.
        yaw: f64,
    },
}

impl MissionItem {
    /// Whether the item can be flown: finite numbers, positive radii and
    /// times where they must be. A plan with an item that fails is refused.
    pub fn validate(&self, count: usize) -> Result<(), String> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        match *self {
            MissionItem::Waypoint {
                position,
                hold,
                acceptance,
                yaw,
            } => {
                if !finite(position.as_slice()) || !finite(&[hold, acceptance, yaw.unwrap_or(0.0)])
                {
                    return Err("waypoint has a non-finite value".into());
                }
                if hold < 0.0 || acceptance <= 0.0 {
                    return Err("waypoint needs hold >= 0 and acceptance > 0".into());
                }
            }
            MissionItem::Takeoff { altitude } if !(altitude > 0.0 && altitude.is_finite()) => {
                return Err(format!("takeoff altitude must be positive, got {altitude}"));
            }
            MissionItem::LoiterTime { seconds } | MissionItem::Delay { seconds }
                if !(seconds >= 0.0 && seconds.is_finite()) =>
            {
                return Err(format!("time must be >= 0, got {seconds}"));
            }
            MissionItem::ChangeSpeed { speed } if !(speed > 0.0 && speed.is_finite()) => {
                return Err(format!("speed must be positive, got {speed}"));
            }
            MissionItem::Yaw { yaw } if !yaw.is_finite() => return Err("yaw is not finite".into()),
            MissionItem::Jump { target, .. } if target >= count => {
                return Err(format!("jump to item {target} of a {count}-item plan"));
            }
            MissionItem::Jump { repeat, .. } if repeat > MAX_JUMP_REPEAT => {
                return Err(format!("jump repeat {repeat} over {MAX_JUMP_REPEAT}"));
            }
            MissionItem::Attitude { roll, pitch, yaw } if !finite(&[roll, pitch, yaw]) => {
                return Err("attitude is not finite".into());
            }
            _ => {}
        }
        Ok(())
    }
}

/// A mission: items flown in order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MissionPlan {
    /// The items.
    pub items: Vec<MissionItem>,
}

/// Most times a DO_JUMP may repeat (PX4 keeps the count in 16 bits).
pub const MAX_JUMP_REPEAT: u32 = u16::MAX as u32;

impl MissionPlan {
    /// Checks every item; the first bad one is named (0-based).
    pub fn validate(&self) -> Result<(), (usize, String)> {
        for (i, item) in self.items.iter().enumerate() {
            item.validate(self.items.len()).map_err(|e| (i, e))?;
        }
        if let Some(i) = self.idle_loop() {
            return Err((i, "jump loop with nothing to fly".into()));
        }
        Ok(())
    }

    /// A DO_JUMP whose loop flies nothing: from its target, only jumps and
    /// items done at once (speed, attitude, landing markers) until a jump is
    /// met again. Flown,
    /// it would spin through items every tick.
    fn idle_loop(&self) -> Option<usize> {
        let n = self.items.len();
        self.items.iter().enumerate().find_map(|(i, item)| {
            let MissionItem::Jump { target, .. } = *item else {
                return None;
            };
            let mut seen = vec![false; n];
            let mut k = target;
            while k < n {
                match self.items[k] {
                    MissionItem::Jump { target, .. } => {
                        if seen[k] {
                            return Some(i);
                        }
                        seen[k] = true;
                        k = target;
                    }
                    MissionItem::ChangeSpeed { .. }
                    | MissionItem::Attitude { .. }
                    | MissionItem::LandStart => k += 1,
                    _ => return None,
                }
            }
            None
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(items: Vec<MissionItem>) -> Result<(), (usize, String)> {
        MissionPlan { items }.validate()
    }

    fn jump(target: usize, repeat: u32) -> MissionItem {
        MissionItem::Jump { target, repeat }
    }

    #[test]
    fn jump_loops_that_fly_nothing_and_huge_repeats_are_refused() {
        let wp = MissionItem::Waypoint {
            position: nalgebra::Vector3::new(1.0, 0.0, -3.0),
            hold: 0.0,
            acceptance: 0.3,
            yaw: None,
        };
        let speed = MissionItem::ChangeSpeed { speed: 2.0 };
        assert!(plan(vec![wp, jump(0, 3)]).is_ok());
        assert!(plan(vec![jump(1, 3), wp]).is_ok(), "a jump forward");
        assert_eq!(plan(vec![wp, jump(1, 4)]).unwrap_err().0, 1, "to itself");
        assert_eq!(plan(vec![wp, speed, jump(1, 4)]).unwrap_err().0, 2);
        // Attitude items and landing markers are passed at once too.
        let tilt = MissionItem::Attitude {
            roll: 0.1,
            pitch: 0.0,
            yaw: 0.0,
        };
        let marker = MissionItem::LandStart;
        assert_eq!(plan(vec![wp, tilt, marker, jump(1, 4)]).unwrap_err().0, 3);
        assert!(plan(vec![wp, marker, wp, jump(1, 4)]).is_ok());
        assert_eq!(
            plan(vec![jump(2, 1), wp, jump(0, 1)]).unwrap_err().0,
            0,
            "two jumps chasing each other"
        );
        assert!(plan(vec![wp, jump(0, MAX_JUMP_REPEAT)]).is_ok());
        let (i, why) = plan(vec![wp, jump(0, 4_000_000_000)]).unwrap_err();
        assert_eq!(i, 1, "{why}");
    }
}
