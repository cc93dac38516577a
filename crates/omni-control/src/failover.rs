//! Flying on after rotors fail: the attitudes the working rotors can hover
//! at with margin (`omni_alloc::feasible`, found when the failed set
//! changes, about 20 ms), every attitude target clamped into them (the
//! nearest such attitude, or the one of largest margin, FD_ATT_MODE), and
//! what to do next: go on (one failure, still fully actuated), or land
//! (COM_ACT_FAIL_ACT after a double failure; level, as a conventional
//! multirotor, when the rest cannot give every wrench).

use nalgebra::{UnitQuaternion, Vector3};
use omni_alloc::band::Band;
use omni_alloc::clearance::Clearance;
use omni_alloc::feasible::{turn_between, FeasibleSet};
use omni_model::Vehicle;

use crate::commander::FailsafeAction;
use crate::topics::Log;

/// Time between two STATUSTEXTs about a clamped attitude target, s.
const CLAMP_TEXT_EVERY: f64 = 1.0;

/// The least acceleration a position reference keeps while rotors are
/// failed, m/s^2 (an attitude at the set's edge still moves).
pub const ACCEL_FLOOR: f64 = 0.3;

/// The distance a position reference stops within while rotors are
/// failed, m: its speed is held to sqrt(limit x FAILED_STOP), from which
/// the reference model stops at half its acceleration limit (1 m: about
/// 1 m/s for the paper's vehicle).
pub const FAILED_STOP: f64 = 1.0;

/// How a target attitude without the margin is replaced (FD_ATT_MODE).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AttitudeChoice {
    /// The nearest attitude with the margin (least turn), 0.
    Nearest,
    /// The attitude of largest margin (most control left), 1.
    Strongest,
}

/// The failover settings, from parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FailoverSettings {
    /// FD_ATT_MARGIN: hover margin a commanded attitude must have to be
    /// held, share of the weight.
    pub margin: f64,
    /// FD_ATT_TARGET: hover margin of the attitude held instead (room for
    /// the position loop's corrections), share of the weight.
    pub target: f64,
    /// FD_ATT_MODE.
    pub choice: AttitudeChoice,
    /// FD_TORQUE_MAX: largest torque asked for while rotors are failed, N m.
    pub torque_max: f64,
    /// FD_ACC_SHARE: share of the held attitude's force margin a position
    /// reference accelerates with while rotors are failed (0: no limit).
    pub accel_share: f64,
    /// FD_BAND_CLEAR: least band clearance of an attitude held, N
    /// (`omni_alloc::clearance`; 0: not judged).
    pub band_clear: f64,
    /// CA_BAND_MARGIN: the band's edges the clearance is measured from.
    pub band_margin: f64,
    /// COM_ACT_FAIL_ACT: what a double failure (or worse) does once turned.
    pub action: FailsafeAction,
}

/// Height above home below which a landing with failed rotors levels as
/// far as hover allows, m ([`FailoverSettings::touchdown`]).
pub const TOUCHDOWN_LEVEL_ALT: f64 = 1.0;

/// Hover margin of the attitude a landing touches down at, share of the
/// weight: the least tilt from level that still hovers with a little to
/// spare (the ground contact is the centre only).
const TOUCHDOWN_MARGIN: f64 = 0.02;

impl FailoverSettings {
    /// The settings of the last [`TOUCHDOWN_LEVEL_ALT`] of a landing: the
    /// nearest attitude to the level target that hovers with
    /// [`TOUCHDOWN_MARGIN`] and keeps every working rotor off zero thrust
    /// (a band clearance of 0 N where the set judges it): a tilt tips the
    /// vehicle over its contact point, a small margin lasts the seconds left.
    pub fn touchdown(self) -> FailoverSettings {
        FailoverSettings {
            margin: TOUCHDOWN_MARGIN,
            target: TOUCHDOWN_MARGIN,
            choice: AttitudeChoice::Nearest,
            band_clear: 0.0,
            ..self
        }
    }
}

/// What the failover asks of the controller after a change of failed set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Degraded {
    /// Go on in the present mode, attitudes clamped.
    Continue,
    /// The working rotors cannot give every wrench: land level now.
    Underactuated,
    /// Turn into the set, then (after [`ACTION_DELAY`] s) this action.
    ActAfterTurn(FailsafeAction),
}

/// Time a double failure leaves the vehicle to turn before its action, s.
pub const ACTION_DELAY: f64 = 3.0;

/// The failover state: the feasible set of the present failures, at the
/// full supply and as the battery's cap on the drives leaves it.
#[derive(Debug, Clone, Default)]
pub struct Failover {
    /// The set with the drives' full top speed.
    full: Option<FeasibleSet>,
    /// The set under the supply's cap (the one clamped to).
    set: Option<FeasibleSet>,
    /// The supply's share of the drives' top speed (None: full).
    supply: Option<f64>,
    /// The last target clamped, what it became, and that attitude's hover
    /// margin (share of the weight).
    last: Option<(UnitQuaternion<f64>, UnitQuaternion<f64>, f64)>,
    /// The settings the last target was clamped with.
    last_settings: Option<FailoverSettings>,
    /// When a clamp was last told, s.
    told: Option<f64>,
    /// The set's strongest force axis (body FRD, unit) and its lift beyond
    /// the weight (share of the weight), when no attitude has a margin.
    axis: Option<(Vector3<f64>, f64)>,
}

impl Failover {
    /// The failed set changed to `failed` (rotor i failed when true):
    /// finds its feasible set and says what it means.
    pub fn failed<const N: usize>(
        &mut self,
        v: &Vehicle<N>,
        failed: &[bool; N],
        s: &FailoverSettings,
        log: &mut Log,
    ) -> Degraded {
        self.last = None;
        self.told = None;
        self.full = None;
        self.axis = None;
        let count = failed.iter().filter(|f| **f).count();
        if count == 0 {
            self.set = None;
            return Degraded::Continue;
        }
        // Rank of the working rotors (held ones count: holding is brief).
        if omni_model::vehicle::working_rank(v.effectiveness(), failed) < 6 {
            self.set = None;
            log.say(
                true,
                format!(
                    "{} rotors cannot give every wrench: landing level",
                    N - count
                ),
            );
            return Degraded::Underactuated;
        }
        let set = match FeasibleSet::new(v, failed) {
            Ok(full) => {
                let full = Self::judge_clearance(full, v, failed, s);
                let capped = self.capped(&full);
                self.full = Some(full);
                capped
            }
            Err(e) => {
                self.set = None;
                log.say(true, format!("hover set not found ({e}): landing level"));
                return Degraded::Underactuated;
            }
        };
        let (best, best_margin) = set.best();
        let share = set.share(s.margin);
        // Each text fits one STATUSTEXT (50 characters).
        let left = N - count;
        log.say(
            true,
            format!(
                "{left} rotors left: margin {:.2} at {:.0}% of attitudes",
                s.margin,
                100.0 * share
            ),
        );
        log.say(
            false,
            format!("best: margin {best_margin:.2} at {}", up_text(&best)),
        );
        self.set = Some(set);
        self.refresh_axis();
        if count >= 2 || best_margin < 0.0 {
            // No attitude hovers: the best one, and down as slowly as it can.
            let action = if best_margin < 0.0 {
                FailsafeAction::Land
            } else {
                s.action
            };
            return Degraded::ActAfterTurn(action);
        }
        Degraded::Continue
    }

    /// `set` judging attitudes by their band clearance too, when
    /// FD_BAND_CLEAR asks and the clearance can be found.
    fn judge_clearance<const N: usize>(
        set: FeasibleSet,
        v: &Vehicle<N>,
        failed: &[bool; N],
        s: &FailoverSettings,
    ) -> FeasibleSet {
        if !(s.band_clear > 0.0) {
            return set;
        }
        let edges = Band::new(v, s.band_margin).edges();
        match Clearance::new(v, failed, &edges) {
            Some(c) => set.with_clearance(c),
            None => set,
        }
    }

    /// `full` under the supply's cap (itself at full supply).
    fn capped(&self, full: &FeasibleSet) -> FeasibleSet {
        match self.supply {
            Some(f) if f < 1.0 => full.with_supply(f),
            _ => full.clone(),
        }
    }

    /// The drives' top speed is now `fraction` of their rating (the
    /// battery's sag): the set clamped to shrinks with it (exactly: every
    /// thrust bound by its square).
    pub fn set_supply(&mut self, fraction: f64) {
        self.supply = Some(fraction);
        if let Some(full) = &self.full {
            self.set = Some(self.capped(full));
            self.last = None;
            self.refresh_axis();
        }
    }

    /// Where no attitude hovers with a margin (a double failure leaving a
    /// sliver, or none): the body direction (FRD, unit) of the working
    /// rotors' largest pure force, to be turned onto the force the position
    /// loop asks for, as a conventional multirotor turns its thrust axis.
    /// None while some attitude has a margin (the clamp holds one).
    pub fn thrust_axis(&self) -> Option<Vector3<f64>> {
        self.axis.map(|(d, _)| d)
    }

    /// [`Failover::thrust_axis`] found again for the present set.
    fn refresh_axis(&mut self) {
        self.axis = self
            .set
            .as_ref()
            .filter(|set| set.best().1 < 0.0)
            .map(FeasibleSet::most_lift);
    }

    /// Whether an attitude set is in force (some rotor failed, full rank).
    pub fn active(&self) -> bool {
        self.set.is_some()
    }

    /// The attitude to hold for a target `q` (body FRD to NED): `q` when
    /// the working rotors hover there with the margin, else `q` turned
    /// (least rotation of its up direction) to the chosen attitude with it;
    /// told at most once a second.
    pub fn clamp(
        &mut self,
        q: &UnitQuaternion<f64>,
        s: &FailoverSettings,
        t: f64,
        log: &mut Log,
    ) -> UnitQuaternion<f64> {
        let Some(set) = &self.set else { return *q };
        if let Some((from, to, _)) = self.last {
            if from == *q && self.last_settings == Some(*s) {
                return to;
            }
        }
        self.last_settings = Some(*s);
        let up = q.inverse_transform_vector(&-Vector3::z());
        let (best, best_margin) = set.best();
        let clear = s.band_clear;
        let to_up = if set.margin(&up) >= s.margin.min(best_margin) && set.clear(&up, clear) {
            None
        } else if s.choice == AttitudeChoice::Strongest || best_margin < s.target {
            Some(best)
        } else {
            // Clear of the band if some attitude with the margin is.
            set.nearest_clear(&up, s.target, clear)
                .or_else(|| set.nearest(&up, s.target))
        };
        let to = match to_up {
            None => *q,
            Some(u) => {
                let to = q * turn_between(&u, &up);
                if self.told.is_none_or(|at| t - at >= CLAMP_TEXT_EVERY) {
                    self.told = Some(t);
                    let (r, p, y) = to.euler_angles();
                    log.say(
                        true,
                        format!(
                            "holding roll {:.0} pitch {:.0} yaw {:.0} instead",
                            r.to_degrees(),
                            p.to_degrees(),
                            y.to_degrees()
                        ),
                    );
                }
                to
            }
        };
        let margin = set.margin(&to.inverse_transform_vector(&-Vector3::z()));
        self.last = Some((*q, to, margin));
        to
    }

    /// The largest acceleration a position reference may ask while rotors
    /// are failed, m/s^2: the share FD_ACC_SHARE of what the held
    /// attitude's margin leaves in every direction (margin times g; with
    /// the thrust vectored, the strongest axis's lift beyond the weight), at
    /// least [`ACCEL_FLOOR`] (the rest holds the attitude and meets
    /// disturbances); None with every rotor working, before an attitude is
    /// held, or with the share 0.
    pub fn accel_limit(&self, s: &FailoverSettings) -> Option<f64> {
        self.set.as_ref()?;
        let margin = match self.axis {
            Some((_, lift)) => lift,
            None => self.last?.2,
        };
        (s.accel_share > 0.0)
            .then(|| (margin * omni_model::GRAVITY * s.accel_share).max(ACCEL_FLOOR))
    }
}

/// An up direction (body FRD) as the level-yaw roll and pitch that put it
/// there, in words.
fn up_text(up: &Vector3<f64>) -> String {
    let q = omni_alloc::feasible::attitude_with_up(up);
    let (r, p, _) = q.euler_angles();
    format!("roll {:.0} pitch {:.0}", r.to_degrees(), p.to_degrees())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> FailoverSettings {
        FailoverSettings {
            margin: 0.1,
            target: 0.1,
            choice: AttitudeChoice::Nearest,
            torque_max: 4.0,
            accel_share: 0.5,
            band_clear: 0.0,
            band_margin: 1.5,
            action: FailsafeAction::Land,
        }
    }

    #[test]
    fn the_reference_accelerates_with_a_share_of_the_held_attitudes_margin() {
        let v = Vehicle::paper_default();
        let (mut f, mut log, s) = (Failover::default(), Log::default(), settings());
        assert_eq!(f.accel_limit(&s), None, "no failure: no limit");
        let failed: [bool; 8] = std::array::from_fn(|i| i == 1);
        f.failed(&v, &failed, &s, &mut log);
        assert_eq!(f.accel_limit(&s), None, "no attitude held yet");
        let set = FeasibleSet::new(&v, &failed).unwrap();
        for roll in [0.0, 0.8, 1.6, 2.4] {
            let q = UnitQuaternion::from_euler_angles(roll, 0.3, 0.0);
            let to = f.clamp(&q, &s, 0.0, &mut log);
            let m = set.margin(&to.inverse_transform_vector(&-Vector3::z()));
            let want = (m * omni_model::GRAVITY * 0.5).max(ACCEL_FLOOR);
            let got = f.accel_limit(&s).unwrap();
            assert!((got - want).abs() < 1e-12, "roll {roll}: {got} vs {want}");
            let off = FailoverSettings {
                accel_share: 0.0,
                ..s
            };
            assert_eq!(f.accel_limit(&off), None, "FD_ACC_SHARE 0: no limit");
        }
        assert_eq!(f.thrust_axis(), None, "one rotor out: an attitude is held");
        // Rotors 1 and 2: no attitude has a margin, the thrust is vectored
        // and the limit is the strongest axis's lift, with no clamp needed.
        let failed: [bool; 8] = std::array::from_fn(|i| i < 2);
        f.failed(&v, &failed, &s, &mut log);
        let (axis, lift) = FeasibleSet::new(&v, &failed).unwrap().most_lift();
        assert_eq!(f.thrust_axis(), Some(axis));
        let want = (lift * omni_model::GRAVITY * 0.5).max(ACCEL_FLOOR);
        assert_eq!(f.accel_limit(&s), Some(want));
    }

    #[test]
    fn a_level_hover_with_a_rotor_out_is_tilted_clear_of_the_band() {
        let v = Vehicle::paper_default();
        let level = UnitQuaternion::identity();
        let up = |q: &UnitQuaternion<f64>| q.inverse_transform_vector(&-Vector3::z());
        for rotor in 0..8 {
            let failed: [bool; 8] = std::array::from_fn(|i| i == rotor);
            let judged = FailoverSettings {
                margin: 0.04,
                band_clear: 1.0,
                ..settings()
            };
            let (mut f, mut log) = (Failover::default(), Log::default());
            f.failed(&v, &failed, &judged, &mut log);
            let to = f.clamp(&level, &judged, 0.0, &mut log);
            // Level leaves a working rotor at zero thrust whatever the
            // null space does: a few degrees away it is clear.
            let edges = Band::new(&v, 1.5).edges();
            let c = Clearance::new(&v, &failed, &edges).unwrap();
            assert!(c.at(&up(&level)) < 0.0, "rotor {rotor}");
            assert!(c.at(&up(&to)) >= 1.0 - 1e-9, "rotor {rotor}: {to:?}");
            let set = FeasibleSet::new(&v, &failed).unwrap();
            assert!(set.margin(&up(&to)) >= 0.1 - 1e-9, "rotor {rotor}");
            let turned = level.angle_to(&to).to_degrees();
            assert!((1.0..8.0).contains(&turned), "rotor {rotor}: {turned}");
            assert!(log.take().iter().any(|e| e.text.contains("instead")));
            // Not judged (FD_BAND_CLEAR 0): level has the margin, kept.
            let off = FailoverSettings {
                band_clear: 0.0,
                ..judged
            };
            let (mut f, mut log) = (Failover::default(), Log::default());
            f.failed(&v, &failed, &off, &mut log);
            assert_eq!(f.clamp(&level, &off, 0.0, &mut log), level, "rotor {rotor}");
        }
    }

    #[test]
    fn a_landing_levels_as_far_as_hover_allows_before_touchdown() {
        // Rotor 2 out: level hovers (margin 0.047, above FD_ATT_MARGIN 0.04)
        // but holds a rotor at zero thrust, so the clearance of 1 N tilts it
        // by a few degrees; the touchdown's settings (0 N) by less.
        let v = Vehicle::paper_default();
        let (mut f, mut log, s) = (Failover::default(), Log::default(), settings());
        let s = FailoverSettings {
            margin: 0.04,
            band_clear: 1.0,
            ..s
        };
        let failed: [bool; 8] = std::array::from_fn(|i| i == 1);
        f.failed(&v, &failed, &s, &mut log);
        let level = UnitQuaternion::identity();
        let held = f.clamp(&level, &s, 0.0, &mut log);
        let down = f.clamp(&level, &s.touchdown(), 0.0, &mut log);
        let (tilt, tilt_down) = (held.angle_to(&level), down.angle_to(&level));
        assert!(tilt > 0.02 && tilt_down < 0.5 * tilt, "{tilt} {tilt_down}");
        // A target level cannot hover at: the nearest with the touchdown's margin.
        let set = FeasibleSet::new(&v, &failed).unwrap();
        let up = |q: &UnitQuaternion<f64>| q.inverse_transform_vector(&-Vector3::z());
        let outside: Vec<_> = (0..12)
            .map(|k| UnitQuaternion::from_euler_angles(f64::from(k) * 0.26, 0.5, 0.0))
            .filter(|q| set.margin(&up(q)) < 0.02)
            .collect();
        assert!(!outside.is_empty());
        for q in outside {
            let to = f.clamp(&q, &s.touchdown(), 0.0, &mut log);
            assert!(set.margin(&up(&to)) >= 0.02 - 1e-9, "{q:?}");
        }
        // The cache follows the settings: level under both, in turn.
        assert_eq!(f.clamp(&level, &s.touchdown(), 0.0, &mut log), down);
        assert_eq!(f.clamp(&level, &s, 0.0, &mut log), held);
        assert_eq!(f.clamp(&level, &s.touchdown(), 0.0, &mut log), down);
    }

    #[test]
    fn targets_without_the_margin_are_turned_into_the_set_and_told_once_a_second() {
        let v = Vehicle::paper_default();
        let (mut f, mut log, s) = (Failover::default(), Log::default(), settings());
        let q = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.3);
        assert_eq!(f.clamp(&q, &s, 0.0, &mut log), q, "no failure: no clamp");
        let failed: [bool; 8] = std::array::from_fn(|i| i == 1);
        assert_eq!(f.failed(&v, &failed, &s, &mut log), Degraded::Continue);
        assert!(f.active());
        let said = log.take();
        assert!(
            said.len() == 2 && said[0].text.contains("7 rotors left"),
            "{said:?}"
        );
        assert!(said.iter().all(|e| e.text.len() <= 50), "{said:?}");
        let set = FeasibleSet::new(&v, &failed).unwrap();
        let mut turned = 0;
        for (k, roll) in (0..180).step_by(15).enumerate() {
            let q = UnitQuaternion::from_euler_angles(f64::from(roll).to_radians(), 0.4, 0.3);
            let to = f.clamp(&q, &s, k as f64 * 0.1, &mut log);
            let m = set.margin(&to.inverse_transform_vector(&-Vector3::z()));
            assert!(m >= 0.1 - 1e-9, "roll {roll}: margin {m}");
            if to != q {
                turned += 1;
                // Only the up direction moved: the least turn.
                let up = q.inverse_transform_vector(&-Vector3::z());
                let to_up = to.inverse_transform_vector(&-Vector3::z());
                let angle = q.angle_to(&to);
                assert!((angle - up.angle(&to_up)).abs() < 1e-6, "{angle}");
            }
        }
        assert!(turned >= 3, "{turned}");
        // Twelve targets over 1.2 s: told at 0 s and again from 1 s on.
        let told = log.take();
        assert!((1..=2).contains(&told.len()), "{told:?}");
        assert!(told
            .iter()
            .all(|e| e.text.contains("instead") && e.text.len() <= 50));
    }

    #[test]
    fn a_sagging_supply_shrinks_the_set_the_clamp_holds_to() {
        let v = Vehicle::paper_default();
        let (mut f, mut log, s) = (Failover::default(), Log::default(), settings());
        let failed: [bool; 8] = std::array::from_fn(|i| i == 1);
        f.failed(&v, &failed, &s, &mut log);
        let full = FeasibleSet::new(&v, &failed).unwrap();
        let capped = full.with_supply(0.85);
        // An attitude with the margin at full supply, not under the cap.
        let q = (0..360)
            .step_by(5)
            .flat_map(|r| (-85..=85).step_by(5).map(move |p| (r, p)))
            .map(|(r, p)| {
                UnitQuaternion::from_euler_angles(
                    f64::from(r).to_radians(),
                    f64::from(p).to_radians(),
                    0.0,
                )
            })
            .find(|q| {
                let up = q.inverse_transform_vector(&-Vector3::z());
                full.margin(&up) >= 0.15 && capped.margin(&up) < 0.1
            })
            .expect("an attitude the sag takes away");
        assert_eq!(f.clamp(&q, &s, 0.0, &mut log), q, "kept at full supply");
        f.set_supply(0.85);
        let to = f.clamp(&q, &s, 0.0, &mut log);
        assert_ne!(to, q, "turned under the cap");
        // The target margin, or the best there is under the cap (0.07 here).
        let m = capped.margin(&to.inverse_transform_vector(&-Vector3::z()));
        let want = capped.best().1.min(0.1);
        assert!(m >= want - 1e-9, "{m} < {want}");
        f.set_supply(1.0);
        assert_eq!(f.clamp(&q, &s, 0.0, &mut log), q, "the full set again");
    }

    #[test]
    fn a_double_failure_acts_after_the_turn_and_a_repair_ends_the_clamp() {
        let v = Vehicle::paper_default();
        let (mut f, mut log, s) = (Failover::default(), Log::default(), settings());
        let failed: [bool; 8] = std::array::from_fn(|i| i == 1 || i == 6);
        let d = f.failed(&v, &failed, &s, &mut log);
        assert!(
            matches!(d, Degraded::ActAfterTurn(FailsafeAction::Land)),
            "{d:?}"
        );
        assert_eq!(f.failed(&v, &[false; 8], &s, &mut log), Degraded::Continue);
        assert!(!f.active());
    }
}
