//! The attitudes a vehicle can hover at with some rotors failed, fast
//! enough to find at the failure (about 40 ms).
//!
//! Hover at an attitude needs the pure force (zero torque) W up_b, where
//! up_b is world up in body axes. The pure forces the working rotors can
//! give form a convex set F holding zero; its radial function L(d), the
//! largest pure force along d, is one LP per direction, solved at
//! [`CANDIDATES`] directions spread over the sphere. The hover margin at
//! up_b is the largest share r of the weight such that every pure force
//! within r W of the hover force is available: such forces point within
//! asin(r) of up_b and are at most (1 + r) W long, so F holds them when
//! L >= (1 + r) W over that cap of directions (F is star-shaped from
//! zero). The cap is widened by the candidates' spacing, so that the sampled
//! test errs on the safe side. Negative margins are L(up_b) / W - 1
//! (no hover there). (Support functions, bounding F from outside, were
//! tried first: with 256 normals they called 81 % of attitudes hoverable
//! with rotor 1 out, where the LP along up says 61 %.)

use nalgebra::{UnitQuaternion, Vector3};
use omni_model::{Vehicle, GRAVITY};

use crate::analysis::{sphere, Pure, PureWrenchLp};
use crate::clearance::Clearance;
use crate::AllocError;

/// Directions the radial function is solved at (an LP each).
pub const CANDIDATES: usize = 600;

/// The hover margins of one set of failed rotors over every attitude.
#[derive(Debug, Clone)]
pub struct FeasibleSet {
    /// Candidate directions (unit, body FRD), L(d) / W - 1 there, and
    /// their hover margin.
    candidates: Vec<(Vector3<f64>, f64, f64)>,
    /// The candidates' spacing, rad.
    spacing: f64,
    /// The band clearance of hovers ([`Clearance`]) and its value at each
    /// candidate, N (when found).
    clearance: Option<(Clearance, Vec<f64>)>,
}

impl FeasibleSet {
    /// The set of a vehicle with rotors `failed` (their thrust zero), over
    /// the full thrust range of the rest.
    pub fn new<const N: usize>(v: &Vehicle<N>, failed: &[bool; N]) -> Result<Self, AllocError> {
        if failed.iter().all(|f| *f) {
            return Err(AllocError::Solver("every rotor has failed".into()));
        }
        let weight = v.mass() * GRAVITY;
        let (lo, hi) = v.thrust_limits();
        let mut lp = PureWrenchLp::new(v.effectiveness(), &lo, &hi, failed, Pure::Force)?;
        let candidates = sphere(CANDIDATES)
            .into_iter()
            .map(|d| lp.max_along(&d).map(|l| (d, l / weight - 1.0, 0.0)))
            .collect::<Result<Vec<_>, _>>()?;
        let mut set = FeasibleSet {
            candidates,
            spacing: (4.0 * std::f64::consts::PI / CANDIDATES as f64).sqrt(),
            clearance: None,
        };
        for k in 0..set.candidates.len() {
            let m = set.margin(&set.candidates[k].0);
            set.candidates[k].2 = m;
        }
        Ok(set)
    }

    /// The same set with every rotor's top speed scaled by `fraction`
    /// (a battery's sag, `omni_model::esc::speed_fraction`): every thrust
    /// bound scales by its square, so the pure force set does too (exactly:
    /// L(d) f^2 along every direction), and the margins are found again.
    pub fn with_supply(&self, fraction: f64) -> FeasibleSet {
        let k = fraction * fraction;
        let mut set = FeasibleSet {
            candidates: self
                .candidates
                .iter()
                .map(|&(d, l, _)| (d, (1.0 + l) * k - 1.0, 0.0))
                .collect(),
            spacing: self.spacing,
            clearance: None,
        };
        for i in 0..set.candidates.len() {
            let m = set.margin(&set.candidates[i].0);
            set.candidates[i].2 = m;
        }
        match &self.clearance {
            Some((c, _)) => set.with_clearance(c.with_limits_scaled(k)),
            None => set,
        }
    }

    /// The same set judging attitudes by their band clearance `c` too
    /// (found at every candidate now: 600 queries, a fifth of the LPs' time).
    pub fn with_clearance(mut self, c: Clearance) -> FeasibleSet {
        let at = self.candidates.iter().map(|(d, _, _)| c.at(d)).collect();
        self.clearance = Some((c, at));
        self
    }

    /// The band clearance of a hover with world up along `up` (body FRD,
    /// any length), N; None when not judged.
    pub fn clearance(&self, up: &Vector3<f64>) -> Option<f64> {
        let (c, _) = self.clearance.as_ref()?;
        Some(c.at(&up.normalize()))
    }

    /// Whether a hover at `up` keeps `clear` newtons of band clearance
    /// (true when clearance is not judged).
    pub fn clear(&self, up: &Vector3<f64>, clear: f64) -> bool {
        self.clearance(up).is_none_or(|c| c >= clear)
    }

    /// The hover margin with world up along `up` (body FRD, any length):
    /// the share of the weight every pure force can move by around the
    /// hover force (see the module); negative where hover is not possible.
    pub fn margin(&self, up: &Vector3<f64>) -> f64 {
        let d = up.normalize();
        // (angle from d, lift) of each candidate, nearest first.
        let mut near: Vec<(f64, f64)> = self
            .candidates
            .iter()
            .map(|(c, l, _)| (c.dot(&d).clamp(-1.0, 1.0).acos(), *l))
            .collect();
        near.sort_by(|a, b| a.0.total_cmp(&b.0));
        let least_within = |angle: f64| {
            near.iter()
                .take_while(|(a, _)| *a <= angle)
                .map(|(_, l)| *l)
                .fold(f64::INFINITY, f64::min)
        };
        let at_d = least_within(self.spacing).min(near[0].1);
        if at_d < 0.0 {
            return at_d;
        }
        let holds = |r: f64| least_within(r.min(1.0).asin() + self.spacing) >= r;
        let (mut lo, mut hi) = (0.0, 2.0);
        for _ in 0..20 {
            let mid = 0.5 * (lo + hi);
            if holds(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }

    /// The share of all attitudes (up directions) with at least `margin`.
    pub fn share(&self, margin: f64) -> f64 {
        let n = self.candidates.iter().filter(|c| c.2 >= margin).count();
        n as f64 / self.candidates.len() as f64
    }

    /// The share of all attitudes where hover is possible at all (the LP
    /// along up reaches the weight).
    pub fn hover_share(&self) -> f64 {
        let n = self.candidates.iter().filter(|c| c.1 >= 0.0).count();
        n as f64 / self.candidates.len() as f64
    }

    /// The up direction of largest margin (body FRD, unit) and that margin.
    pub fn best(&self) -> (Vector3<f64>, f64) {
        self.largest(|c| c.2)
    }

    /// The direction (body FRD, unit) along which the working rotors give
    /// the largest pure force, and that force beyond the weight (share of
    /// the weight; negative: no hover anywhere). Every force along it up to
    /// that length is available (the set is convex and holds zero).
    pub fn most_lift(&self) -> (Vector3<f64>, f64) {
        self.largest(|c| c.1)
    }

    /// The candidate of largest `key` (its direction) and that key.
    fn largest(&self, key: impl Fn(&(Vector3<f64>, f64, f64)) -> f64) -> (Vector3<f64>, f64) {
        self.candidates
            .iter()
            .fold((Vector3::z(), f64::NEG_INFINITY), |b, c| {
                if key(c) > b.1 {
                    (c.0, key(c))
                } else {
                    b
                }
            })
    }

    /// The up direction nearest to `up` (body FRD) with at least `margin`:
    /// `up` itself when it has it; else the nearest candidate that has it,
    /// moved along the great circle towards `up` to where the margin is
    /// just `margin` (bisection). None when no attitude has that margin.
    pub fn nearest(&self, up: &Vector3<f64>, margin: f64) -> Option<Vector3<f64>> {
        self.nearest_clear(up, margin, f64::NEG_INFINITY)
    }

    /// [`FeasibleSet::nearest`] among the up directions that also keep
    /// `clear` newtons of band clearance ([`FeasibleSet::clear`]).
    pub fn nearest_clear(
        &self,
        up: &Vector3<f64>,
        margin: f64,
        clear: f64,
    ) -> Option<Vector3<f64>> {
        let d = up.normalize();
        let ok = |u: &Vector3<f64>| self.margin(u) >= margin && self.clear(u, clear);
        if ok(&d) {
            return Some(d);
        }
        let cleared = |k: usize| match &self.clearance {
            Some((_, at)) => at[k] >= clear,
            None => true,
        };
        let inside = self
            .candidates
            .iter()
            .enumerate()
            .filter(|(k, c)| c.2 >= margin && cleared(*k))
            .map(|(_, c)| c.0)
            .fold(None, |b: Option<Vector3<f64>>, c| match b {
                Some(b) if b.dot(&d) >= c.dot(&d) => Some(b),
                _ => Some(c),
            })?;
        // Along the great circle from the candidate (has the margin)
        // towards `up` (has not).
        let angle = inside.dot(&d).clamp(-1.0, 1.0).acos();
        let Some(axis) = nalgebra::Unit::try_new(inside.cross(&d), 1e-12) else {
            return Some(inside);
        };
        let at = |s: f64| nalgebra::Rotation3::from_axis_angle(&axis, s * angle) * inside;
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..12 {
            let mid = 0.5 * (lo + hi);
            if ok(&at(mid)) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(at(lo))
    }
}

/// The step a turn's path is judged at ([`FeasibleSet::toward`]), rad.
const PATH_STEP: f64 = 0.035;

impl FeasibleSet {
    /// The up direction farthest along the great circle from `from`
    /// towards `to` (body FRD) that is reached with at least `margin` and
    /// `clear` newtons of band clearance ([`FeasibleSet::clear`]) all the
    /// way (judged every [`PATH_STEP`] from `from`): `to` when the whole turn keeps
    /// them, `from` when the first step does not (or when the two are
    /// opposite, with no one great circle between them).
    pub fn toward(
        &self,
        from: &Vector3<f64>,
        to: &Vector3<f64>,
        margin: f64,
        clear: f64,
    ) -> Vector3<f64> {
        self.walk(from, to, margin, clear).0
    }

    /// Whether the whole turn from `from` to `to` (body FRD up directions,
    /// along their great circle) keeps `margin` and `clear`
    /// ([`FeasibleSet::toward`] reaches `to`).
    pub fn path_keeps(
        &self,
        from: &Vector3<f64>,
        to: &Vector3<f64>,
        margin: f64,
        clear: f64,
    ) -> bool {
        self.walk(from, to, margin, clear).1
    }

    /// Whether the margin at `up` (body FRD, unit) is at least `margin`
    /// ([`FeasibleSet::margin`]); for `margin` <= 0 without the ball's
    /// bisection (one pass over the candidates: the margin is below 0
    /// exactly where the least lift within the spacing, or at the nearest
    /// candidate, is, and is that lift there).
    fn has_margin(&self, up: &Vector3<f64>, margin: f64) -> bool {
        if margin > 0.0 {
            return self.margin(up) >= margin;
        }
        let (mut nearest, mut least) = ((f64::NEG_INFINITY, 0.0), f64::INFINITY);
        for (c, l, _) in &self.candidates {
            let cos = c.dot(up).clamp(-1.0, 1.0);
            if cos > nearest.0 {
                nearest = (cos, *l);
            }
            if cos.acos() <= self.spacing {
                least = least.min(*l);
            }
        }
        least.min(nearest.1) >= margin
    }

    /// [`FeasibleSet::toward`]'s walk: the point reached (unit) and whether
    /// it is `to` (exactly, when the whole turn keeps the margin). `from`
    /// itself is not judged (a walk out of attitudes without the margin
    /// judges where it goes).
    fn walk(
        &self,
        from: &Vector3<f64>,
        to: &Vector3<f64>,
        margin: f64,
        clear: f64,
    ) -> (Vector3<f64>, bool) {
        let (a, b) = (from.normalize(), to.normalize());
        let angle = a.dot(&b).clamp(-1.0, 1.0).acos();
        let Some(axis) = nalgebra::Unit::try_new(a.cross(&b), 1e-9) else {
            return if angle < 1.0 { (b, true) } else { (a, false) };
        };
        // At whole steps from `from` (a turn to a point reached is judged
        // at the same attitudes), and at `to`.
        let steps = (angle / PATH_STEP).ceil().max(1.0) as usize;
        let mut reached = a;
        for k in 1..=steps {
            let p = if k == steps {
                b
            } else {
                nalgebra::Rotation3::from_axis_angle(&axis, k as f64 * PATH_STEP) * a
            };
            if !self.has_margin(&p, margin) || !self.clear(&p, clear) {
                return (reached, false);
            }
            reached = p;
        }
        (b, true)
    }
}

/// The least rotation taking `a` to `b` (half a turn about a normal of
/// `a` when they are opposite).
pub fn turn_between(a: &Vector3<f64>, b: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(a, b).unwrap_or_else(|| {
        let normal = a
            .cross(&Vector3::x())
            .try_normalize(1e-6)
            .unwrap_or(Vector3::y());
        UnitQuaternion::from_axis_angle(
            &nalgebra::Unit::new_unchecked(normal),
            std::f64::consts::PI,
        )
    })
}

/// The attitude (body FRD to NED) of least tilt from level, yaw zero, whose
/// world up lies along `up` in body axes.
pub fn attitude_with_up(up: &Vector3<f64>) -> UnitQuaternion<f64> {
    turn_between(up, &-Vector3::z())
}

#[cfg(test)]
mod tests;
