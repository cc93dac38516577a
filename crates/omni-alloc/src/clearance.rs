//! How far the rotors of a hover stay from their drives' band, with some
//! rotors failed: the band clearance of an attitude.
//!
//! A hover at world up `up_b` (body FRD) needs the pure force W up_b. With
//! one rotor out of eight, the working rotors' Y has a null space of one
//! dimension, so every thrust vector giving that force is
//! u(t) = W P_f up_b + t n (P_f: the force columns of the working rotors'
//! pseudo-inverse; n: the unit null vector), and a rotor the line passes
//! near zero may have no side to run on: its thrust has to cross the band
//! whenever the demand moves (the rocking of a level hover after a
//! failure). The clearance is max over t of min over the working rotors
//! of g_i(t): the distance of u_i from its band's edge on its side
//! (|u_i| - delta_i) and from its limits (hi_i - u_i, u_i - lo_i), N. Each
//! g_i is piecewise linear in t, so the maximum lies where two of their
//! lines cross: it is exact, found at every query, no sampling. With a
//! null space of two dimensions or more (twelve rotors less one) the
//! clearance is not found (`None`): a side for every rotor is then
//! usually there to take.

use nalgebra::{DMatrix, Vector3};
use omni_model::{RotorVector, Vehicle, GRAVITY};

/// The band clearance of hovers with a set of failed rotors.
#[derive(Debug, Clone)]
pub struct Clearance {
    /// Working rotors: (thrust per unit up along x, y, z; null vector
    /// component; band edges up and down; limits lo, hi), N.
    rotors: Vec<RotorLine>,
}

#[derive(Debug, Clone, Copy)]
struct RotorLine {
    /// u_i at t = 0 per unit up component (W times the pseudo-inverse's
    /// force row), N.
    force: Vector3<f64>,
    /// The null vector's component (u_i's change per unit t).
    null: f64,
    /// Least forward and reverse thrust magnitude clear of the band, N.
    delta: (f64, f64),
    /// Thrust limits, N.
    limits: (f64, f64),
    /// Whether the rotor runs one way only (no band: it may stop).
    one_way: bool,
}

impl Clearance {
    /// The clearance of `v` with rotors `failed`, over its thrust limits,
    /// each rotor kept `edges` (forward, reverse magnitudes, N) from zero;
    /// None unless the working rotors span every wrench with a null space
    /// of at most one dimension.
    pub fn new<const N: usize>(
        v: &Vehicle<N>,
        failed: &[bool; N],
        edges: &(RotorVector<N>, RotorVector<N>),
    ) -> Option<Clearance> {
        let working: Vec<usize> = (0..N).filter(|&i| !failed[i]).collect();
        if working.len() < 6 || working.len() > 7 {
            return None;
        }
        let y = v.effectiveness();
        let yw = DMatrix::from_fn(6, working.len(), |r, c| y[(r, working[c])]);
        let svd = yw.clone().svd(true, true);
        let s = &svd.singular_values;
        let smax = s.max();
        if s.iter().filter(|x| **x > 1e-9 * smax).count() < 6 {
            return None;
        }
        let pinv = svd.pseudo_inverse(1e-9 * smax).ok()?;
        // The null vector: I - pinv Y's column of largest norm, made unit.
        let k = working.len();
        let p = DMatrix::<f64>::identity(k, k) - &pinv * &yw;
        let null = if k == 6 {
            vec![0.0; 6]
        } else {
            let c = (0..k)
                .max_by(|a, b| p.column(*a).norm().total_cmp(&p.column(*b).norm()))
                .unwrap_or(0);
            let col = p.column(c).into_owned();
            let norm = col.norm();
            (0..k).map(|i| col[i] / norm).collect()
        };
        let weight = v.mass() * GRAVITY;
        let (lo, hi) = v.thrust_limits();
        let rotors = working
            .iter()
            .enumerate()
            .map(|(r, &i)| RotorLine {
                force: Vector3::new(pinv[(r, 0)], pinv[(r, 1)], pinv[(r, 2)]) * weight,
                null: null[r],
                delta: (edges.0[i], edges.1[i]),
                limits: (lo[i], hi[i]),
                one_way: !v.rotors()[i].reversible,
            })
            .collect();
        Some(Clearance { rotors })
    }

    /// The same with every thrust limit scaled by `k` (a battery's sag:
    /// the square of the top speed's share); the band's edges stay.
    pub fn with_limits_scaled(&self, k: f64) -> Clearance {
        let mut c = self.clone();
        for r in &mut c.rotors {
            r.limits = (r.limits.0 * k, r.limits.1 * k);
        }
        c
    }

    /// The clearance of a hover with world up along `up` (body FRD, unit),
    /// N: how far the best thrusts giving it stay from every rotor's band
    /// and limits (negative: some rotor inside its band or beyond a limit).
    pub fn at(&self, up: &Vector3<f64>) -> f64 {
        // Lines a + b t: per rotor, u - delta+, -u - delta-, hi - u, u - lo.
        let mut lines = Vec::with_capacity(4 * self.rotors.len());
        for r in &self.rotors {
            let (a, b) = (r.force.dot(up), r.null);
            lines.extend([
                (a - r.delta.0, b),
                (-a - r.delta.1, -b),
                (r.limits.1 - a, -b),
                (a - r.limits.0, b),
            ]);
        }
        let mut best = self.least(up, 0.0);
        for (j, &(a1, b1)) in lines.iter().enumerate() {
            for &(a2, b2) in &lines[j + 1..] {
                if (b1 - b2).abs() > 1e-12 {
                    best = best.max(self.least(up, (a2 - a1) / (b1 - b2)));
                }
            }
        }
        best
    }

    /// min over rotors of g_i(t) at world up `up`, N.
    fn least(&self, up: &Vector3<f64>, t: f64) -> f64 {
        self.rotors
            .iter()
            .map(|r| {
                let u = r.force.dot(up) + t * r.null;
                if r.one_way {
                    // It may stop: only its top limit counts, and below
                    // zero it is outside.
                    (r.limits.1 - u).min(if u < r.limits.0 {
                        u - r.limits.0
                    } else {
                        f64::INFINITY
                    })
                } else {
                    let limits = (r.limits.1 - u).min(u - r.limits.0);
                    (u - r.delta.0).max(-u - r.delta.1).min(limits)
                }
            })
            .fold(f64::INFINITY, f64::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::band::Band;

    /// The exact maximum agrees with a fine scan of t (a second method).
    #[test]
    fn the_clearance_is_the_maximum_over_the_null_line() {
        let v = Vehicle::paper_default();
        let edges = Band::new(&v, 1.5).edges();
        for rotor in 0..8 {
            let failed: [bool; 8] = std::array::from_fn(|i| i == rotor);
            let c = Clearance::new(&v, &failed, &edges).expect("one dimension");
            for up in crate::analysis::sphere(40) {
                let exact = c.at(&up);
                let scan = (-4000..=4000)
                    .map(|k| c.least(&up, f64::from(k) * 0.01))
                    .fold(f64::NEG_INFINITY, f64::max);
                assert!(exact >= scan - 1e-9, "{rotor} {up:?}: {exact} < {scan}");
                assert!(exact <= scan + 0.01, "{rotor} {up:?}: {exact} > {scan}");
            }
        }
        let all = Clearance::new(&v, &[false; 8], &edges);
        assert!(all.is_none(), "two dimensions: not found");
    }
}
