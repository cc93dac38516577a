//! AUTO.RTL: choose where to return (home or a rally point, by RTL_TYPE);
//! climb (level) to RTL_RETURN_ALT above home, or stay higher if higher
//! already; fly above the destination; settle; land.

use nalgebra::Vector3;

use super::{land, level, Done, NavContext};
use crate::commander::LandDetector;
use crate::params::limits::{RETURN_ARRIVED, RETURN_SETTLED_SPEED};
use crate::setpoint::Translation;
use crate::topics::{Log, Targets};

/// Where a return is.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum RtlPhase {
    /// Not begun: the climb target is set at the first step.
    #[default]
    Start,
    /// Climbing to the return altitude.
    Climb,
    /// Flying above home, then settling.
    Return,
    /// Descending to touchdown.
    Land,
}

/// A return in progress.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Rtl {
    /// Its phase.
    pub phase: RtlPhase,
    /// Where it returns to, NED, m (set at the first step).
    pub destination: Vector3<f64>,
}

/// Where PX4's RTL_TYPE returns to.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum ReturnType {
    /// The nearest of home and the rally points (RTL_TYPE 0).
    #[default]
    Nearest,
    /// The nearest rally point; home only without one (RTL_TYPE 1).
    RallyFirst,
}

impl ReturnType {
    /// From RTL_TYPE.
    pub fn from_rtl_type(v: i32) -> ReturnType {
        if v == 1 {
            ReturnType::RallyFirst
        } else {
            ReturnType::Nearest
        }
    }
}

/// The destination of a return from `from` (NED, m): home or a rally
/// point, the nearest horizontally, by `kind`; with its rally index.
pub fn destination(
    from: &Vector3<f64>,
    home: Vector3<f64>,
    rally: &[Vector3<f64>],
    kind: ReturnType,
) -> (Vector3<f64>, Option<usize>) {
    let d = |p: &Vector3<f64>| (p - from).xy().norm();
    let nearest = rally
        .iter()
        .enumerate()
        .min_by(|a, b| d(a.1).total_cmp(&d(b.1)));
    match nearest {
        Some((i, p)) if kind == ReturnType::RallyFirst || d(p) < d(&home) => (*p, Some(i)),
        _ => (home, None),
    }
}

impl Rtl {
    /// One step; Landed at touchdown.
    pub fn step(
        &mut self,
        c: &NavContext,
        t: &mut Targets,
        land: &mut LandDetector,
        log: &mut Log,
    ) -> Option<Done> {
        let e = c.estimate;
        let leg = match t.translation {
            Translation::Position { position, .. } => Some(position),
            _ => None,
        };
        let near = |p: Vector3<f64>| (e.position - p).norm() < RETURN_ARRIVED;
        match self.phase {
            RtlPhase::Start => {
                let (to, rally) = destination(&e.position, c.home, c.rally, c.settings.return_type);
                self.destination = to;
                let how_far = (to - e.position).xy().norm();
                log.say(
                    false,
                    match rally {
                        Some(i) => format!("RTL: to rally point {}, {how_far:.0} m", i + 1),
                        None => format!("RTL: to home, {how_far:.0} m"),
                    },
                );
                let alt = c.settings.return_alt.max(c.home.z - e.position.z);
                let z = c.home.z - alt;
                t.translation = Translation::hold_at(Vector3::new(e.position.x, e.position.y, z));
                t.rotation = level(&e.attitude);
                self.phase = RtlPhase::Climb;
            }
            RtlPhase::Climb => {
                if let Some(p) = leg.filter(|p| near(*p)) {
                    let to = self.destination;
                    t.translation = Translation::hold_at(Vector3::new(to.x, to.y, p.z));
                    self.phase = RtlPhase::Return;
                }
            }
            RtlPhase::Return => {
                if leg.is_some_and(near) && e.velocity.norm() < RETURN_SETTLED_SPEED {
                    self.phase = RtlPhase::Land;
                    land.restart_touchdown();
                }
            }
            RtlPhase::Land => return land::descend(c, t, land),
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_nearest_of_home_and_the_rally_points_by_rtl_type() {
        let home = Vector3::zeros();
        let rally = [Vector3::new(30.0, 0.0, 0.0), Vector3::new(0.0, -12.0, -2.0)];
        let at = |x, y| Vector3::new(x, y, -5.0);
        use ReturnType::*;
        assert_eq!(
            destination(&at(1.0, 1.0), home, &rally, Nearest),
            (home, None)
        );
        assert_eq!(
            destination(&at(25.0, 0.0), home, &rally, Nearest),
            (rally[0], Some(0))
        );
        assert_eq!(
            destination(&at(1.0, 1.0), home, &rally, RallyFirst),
            (rally[1], Some(1))
        );
        assert_eq!(
            destination(&at(1.0, 1.0), home, &[], RallyFirst),
            (home, None)
        );
    }
}
