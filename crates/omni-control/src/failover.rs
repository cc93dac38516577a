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
    /// From the attitude reference (else the attitude held): the target
    /// if the turn there keeps the margin, else the nearest with it if
    /// that turn does, else as far towards the target as it does (a
    /// landing's; no parameter value: [`FailoverSettings::descent`]).
    Along,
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

/// Depth below the position reference (m) at which a vehicle with failed
/// rotors that is going down counts as sinking
/// ([`FailoverSettings::sinking`]).
pub const SINK_ALT: f64 = 0.25;

/// Height above home below which a landing with failed rotors levels as
/// far as hover allows, m ([`FailoverSettings::touchdown`]).
pub const TOUCHDOWN_LEVEL_ALT: f64 = 1.0;

/// Hover margin of the attitude a landing touches down at, share of the
/// weight: the least tilt from level that still hovers with a little to
/// spare (the ground contact is the centre only).
const TOUCHDOWN_MARGIN: f64 = 0.02;

impl FailoverSettings {
    /// The settings of the last [`TOUCHDOWN_LEVEL_ALT`] of a landing: the
    /// descent's, with [`TOUCHDOWN_MARGIN`] for FD_ATT_MARGIN and
    /// FD_ATT_TARGET and every working rotor kept off zero thrust (a band
    /// clearance of 0 N where the set judges it): the attitude nearest
    /// level that the turn from the attitude reference reaches with that margin (a
    /// tilt tips the vehicle over its contact point, a small margin lasts
    /// the seconds left).
    pub fn touchdown(self) -> FailoverSettings {
        FailoverSettings {
            margin: TOUCHDOWN_MARGIN,
            target: TOUCHDOWN_MARGIN,
            band_clear: 0.0,
            ..self.descent()
        }
    }

    /// The settings once the vehicle sank [`SINK_ALT`] below its reference:
    /// an attitude is held only with FD_ATT_TARGET's margin (staying in the
    /// air comes before the attitude asked for).
    pub fn sinking(self) -> FailoverSettings {
        FailoverSettings {
            margin: self.margin.max(self.target),
            ..self
        }
    }

    /// The settings of a landing's descent ([`AttitudeChoice::Along`]):
    /// the level target itself, or else its nearest attitude with
    /// FD_ATT_TARGET, when the turn there from the attitude reference
    /// keeps FD_ATT_MARGIN all the way, else as far towards level as the
    /// turn keeps FD_ATT_TARGET (a tilt, no turn about the vertical). The nearest
    /// may lie across attitudes that do not hover: rotors 4+6 failing in a
    /// roll-90 hold held roll 134, and the landing's level target turned
    /// it 145 degrees to roll -11 at 3 m, onto the ground at 2.5 m/s.
    pub fn descent(self) -> FailoverSettings {
        FailoverSettings {
            choice: AttitudeChoice::Along,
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
    /// told at most once a second. A landing's choice
    /// ([`AttitudeChoice::Along`], whatever FD_ATT_MODE says) starts from
    /// `now` (the attitude reference, body FRD to NED), else the attitude
    /// last held: `q` if the turn there keeps the margin, else `now`
    /// tilted (no turn about the vertical: `q`'s heading is not taken) to
    /// the up direction chosen.
    pub fn clamp(
        &mut self,
        q: &UnitQuaternion<f64>,
        now: Option<&UnitQuaternion<f64>>,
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
        let held = now.copied().or(self.last.map(|(_, to, _)| to));
        let along = held.filter(|_| s.choice == AttitudeChoice::Along);
        // What is turned to the chosen up direction: the target, or, along
        // a landing's turn, the attitude reference (else the one last held;
        // the target's heading, AUTO.LAND's level at the estimate's, is not
        // turned to: rotors 4+6 out at roll 134 yawed 90 degrees on it and
        // sank 2 m).
        let (base, to_up) = if let Some(h) = along {
            let from = h.inverse_transform_vector(&-Vector3::z());
            if set.path_keeps(&from, &up, s.margin, clear) {
                // The target itself, heading and all.
                (*q, None)
            } else {
                // The nearest with the margin where the turn there keeps
                // FD_ATT_MARGIN all the way, else as far towards the
                // target as the margin lasts.
                let u = set
                    .nearest_clear(&up, s.target, clear)
                    .filter(|n| set.path_keeps(&from, n, s.margin, clear))
                    .unwrap_or_else(|| set.toward(&from, &up, s.target, clear));
                (h, Some(u))
            }
        } else if set.margin(&up) >= s.margin.min(best_margin) {
            // Hovers with the margin: turned only to be clear of the band,
            // and only where the turn there hovers all the way (rotors 4+8
            // failing level, margin 0.047 there, turned 76 degrees for the
            // clearance, through a 7.5 % shortfall, and fell 3 m).
            let u = (!set.clear(&up, clear))
                .then(|| set.nearest_clear(&up, s.target, clear))
                .flatten()
                .filter(|n| set.path_keeps(&up, n, 0.0, f64::NEG_INFINITY));
            (*q, u)
        } else if s.choice == AttitudeChoice::Strongest || best_margin < s.target {
            (*q, Some(best))
        } else {
            // Clear of the band if some attitude with the margin is.
            let u = set
                .nearest_clear(&up, s.target, clear)
                .or_else(|| set.nearest(&up, s.target));
            (*q, u)
        };
        let to = to_up
            .map(|u| base * turn_between(&u, &base.inverse_transform_vector(&-Vector3::z())))
            .filter(|to| to.angle_to(q) >= 1e-9);
        let margin = to.map_or(set.margin(&up), |to| {
            set.margin(&to.inverse_transform_vector(&-Vector3::z()))
        });
        if let Some(to) = &to {
            self.tell(to, t, log);
        }
        let to = to.unwrap_or(*q);
        self.last = Some((*q, to, margin));
        to
    }

    /// Tells the attitude held instead of the target, at most once every
    /// [`CLAMP_TEXT_EVERY`] s.
    fn tell(&mut self, to: &UnitQuaternion<f64>, t: f64, log: &mut Log) {
        if self.told.is_some_and(|at| t - at < CLAMP_TEXT_EVERY) {
            return;
        }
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
mod tests;
