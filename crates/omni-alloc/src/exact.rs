//! The allocation problem, stated exactly, and its optimality conditions.
//!
//! Problem (lexicographic, thrusts u in N):
//!   1. minimise f1(u) = 1/2 (Y u - w)^T W (Y u - w) over lo <= u <= hi;
//!   2. among all minimisers of 1, minimise 1/2 |u|^2.
//!
//! Failed rotors have lo = hi = 0. The achieved wrench Y u* is unique (f1 is
//! strictly convex in Y u), and so is u* (|u|^2 is strictly convex).
//!
//! Given which bounds are active, u* has a closed form: the free thrusts are
//! the minimum-norm weighted least-squares solution (W^1/2 Y_F)^+ W^1/2 r,
//! r = w - Y_A u_A. [`polish`] computes it; [`violation`] checks the KKT
//! conditions of both stages, so that an active set can be corrected until
//! the answer is exact to rounding.

use nalgebra::{Cholesky, Const, SMatrix, SVector};
use omni_model::{Effectiveness, RotorVector, Wrench};

/// Where each rotor's thrust stands relative to its bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Bound {
    /// Strictly inside its bounds.
    Free,
    /// At its lower (most negative) thrust.
    Lower,
    /// At its upper thrust.
    Upper,
    /// Fixed: its bounds are one value (a failed rotor's zero, or a
    /// reversing rotor's present thrust).
    Fixed,
}

/// The data of one allocation problem.
#[derive(Debug, Clone, Copy)]
pub struct Problem<'a, const N: usize = 8> {
    /// Effectiveness matrix, body FRD.
    pub y: &'a Effectiveness<N>,
    /// Diagonal of W (per-axis weights of the squared wrench error).
    pub weights: &'a SVector<f64, 6>,
    /// Lower thrust bounds, N.
    pub lo: &'a RotorVector<N>,
    /// Upper thrust bounds, N.
    pub hi: &'a RotorVector<N>,
    /// Demanded wrench, body FRD.
    pub demand: &'a Wrench,
}

/// A KKT condition that fails, and the change of active set that mends it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Violation {
    /// A free thrust is outside its bounds: hold it at that bound.
    Outside(usize, Bound),
    /// An active bound has the wrong multiplier sign: free the thrust.
    WrongSign(usize),
    /// Stationarity fails on a free thrust (should not happen for a polished u).
    Stationarity(usize, f64),
}

impl<const N: usize> Problem<'_, N> {
    /// f1's gradient Y^T W (Y u - w), N.
    pub fn gradient(&self, u: &RotorVector<N>) -> RotorVector<N> {
        self.y.transpose() * (self.y * u - self.demand).component_mul(self.weights)
    }

    /// Scale of the gradient, for relative tolerances.
    fn gradient_scale(&self) -> f64 {
        1.0 + (self.y.transpose() * self.demand.component_mul(self.weights)).amax()
            + self.weights.amax() * self.hi.amax().max(self.lo.amax()) * 8.0
    }

    /// The exact optimum for a given active set (`Free` entries are solved).
    pub fn polish(&self, sets: &[Bound; N]) -> RotorVector<N> {
        self.polish_with_lambda(sets, &self.weights.map(f64::sqrt), &mut Factors::default())
            .0
    }

    /// [`Problem::polish`], and stage 2's multipliers lambda of the wrench
    /// when the free thrusts span all six axes (then u_F = -Y_F^T lambda
    /// exactly, from the same factorisation).
    fn polish_with_lambda(
        &self,
        sets: &[Bound; N],
        sqrt_w: &SVector<f64, 6>,
        factors: &mut Factors<N>,
    ) -> (RotorVector<N>, Option<SVector<f64, 6>>) {
        let mut u = RotorVector::<N>::zeros();
        for (i, s) in sets.iter().enumerate() {
            u[i] = match s {
                Bound::Lower | Bound::Fixed => self.lo[i],
                Bound::Upper => self.hi[i],
                Bound::Free => 0.0,
            };
        }
        let rhs = (self.demand - self.y * u).component_mul(sqrt_w);
        let mut m = SMatrix::<f64, 6, N>::zeros();
        for (i, s) in sets.iter().enumerate() {
            if *s == Bound::Free {
                m.set_column(i, &self.y.column(i).component_mul(sqrt_w));
            }
        }
        // Only the free thrusts move (the SVD may leave 1e-11 on zero columns).
        let (delta, dual) = least_squares(&m, &rhs, factors);
        for (i, s) in sets.iter().enumerate() {
            if *s == Bound::Free {
                u[i] += delta[i];
            }
        }
        // delta_F = M^T y = Y_F^T W^1/2 y: lambda = -W^1/2 y.
        (u, dual.map(|y| -y.component_mul(sqrt_w)))
    }

    /// The first KKT violation of u under the active set, or None if u is the
    /// exact optimum (to the relative tolerance `tol`).
    pub fn violation(&self, u: &RotorVector<N>, sets: &[Bound; N], tol: f64) -> Option<Violation> {
        self.violation_given(u, sets, tol, None, self.gradient_scale())
    }

    /// [`Problem::violation`], with stage 2's lambda when it is known and
    /// the gradient's scale.
    fn violation_given(
        &self,
        u: &RotorVector<N>,
        sets: &[Bound; N],
        tol: f64,
        lambda: Option<SVector<f64, 6>>,
        gradient_scale: f64,
    ) -> Option<Violation> {
        let span = (self.hi - self.lo).amax().max(1.0);
        // Primal feasibility of the free thrusts.
        let mut worst: Option<(f64, Violation)> = None;
        for i in 0..N {
            if sets[i] != Bound::Free {
                continue;
            }
            let over = u[i] - self.hi[i];
            let under = self.lo[i] - u[i];
            let (excess, v) = if over > under {
                (over, Violation::Outside(i, Bound::Upper))
            } else {
                (under, Violation::Outside(i, Bound::Lower))
            };
            if excess > tol * span && worst.is_none_or(|(e, _)| excess > e) {
                worst = Some((excess, v));
            }
        }
        if let Some((_, v)) = worst {
            return Some(v);
        }
        // Stage 1: g = Y^T W (Y u - w) is zero on free thrusts, <= 0 at an
        // upper bound (raising would not help), >= 0 at a lower one.
        let g = self.gradient(u);
        let gtol = tol * gradient_scale;
        let mut worst: Option<(f64, Violation)> = None;
        for i in 0..N {
            let bad = match sets[i] {
                Bound::Free => {
                    if g[i].abs() > gtol {
                        return Some(Violation::Stationarity(i, g[i]));
                    }
                    0.0
                }
                Bound::Upper => g[i],
                Bound::Lower => -g[i],
                Bound::Fixed => 0.0,
            };
            if bad > gtol && worst.is_none_or(|(b, _)| bad > b) {
                worst = Some((bad, Violation::WrongSign(i)));
            }
        }
        if let Some((_, v)) = worst {
            return Some(v);
        }
        // Stage 2 on the bounds that stage 1 leaves indifferent (|g| ~ 0):
        // u + Y^T lambda + mu = 0, with lambda from the free thrusts and mu of
        // the right sign (>= 0 at upper, <= 0 at lower).
        let weak = |i: usize| matches!(sets[i], Bound::Upper | Bound::Lower) && g[i].abs() <= gtol;
        if !(0..N).any(weak) {
            return None;
        }
        // lambda = argmin |u_F + Y_F^T lambda|: (Y_F Y_F^T) lambda = -Y_F u_F.
        let lambda = lambda.unwrap_or_else(|| {
            let mut yf = SMatrix::<f64, 6, N>::zeros();
            for i in (0..N).filter(|&i| sets[i] == Bound::Free) {
                yf.set_column(i, &self.y.column(i));
            }
            least_squares_lambda(&yf, u)
        });
        let ytl = self.y.transpose() * lambda;
        let utol = tol * span;
        let mut worst: Option<(f64, Violation)> = None;
        for i in 0..N {
            let mu = -(u[i] + ytl[i]);
            let bad = match sets[i] {
                Bound::Upper if weak(i) => -mu,
                Bound::Lower if weak(i) => mu,
                _ => 0.0,
            };
            if bad > utol && worst.is_none_or(|(b, _)| bad > b) {
                worst = Some((bad, Violation::WrongSign(i)));
            }
        }
        worst.map(|(_, v)| v)
    }

    /// Active set read off a thrust vector: within `tol` (relative) of a bound.
    pub fn sets_of(&self, u: &RotorVector<N>, tol: f64) -> [Bound; N] {
        let span = (self.hi - self.lo).amax().max(1.0);
        std::array::from_fn(|i| {
            if self.lo[i] == self.hi[i] {
                Bound::Fixed
            } else if u[i] >= self.hi[i] - tol * span {
                Bound::Upper
            } else if u[i] <= self.lo[i] + tol * span {
                Bound::Lower
            } else {
                Bound::Free
            }
        })
    }

    /// Corrects an active set (one change per round) until KKT holds; returns
    /// the exact optimum and its set, or None if no set was found in `rounds`.
    pub fn solve_from(
        &self,
        sets: [Bound; N],
        rounds: usize,
    ) -> Option<(RotorVector<N>, [Bound; N])> {
        self.solve_from_with(sets, rounds, &mut Factors::default())
    }

    /// [`Problem::solve_from`], reusing the factorisations in `factors`
    /// where the same M comes again (the same active set and matrix as a
    /// solve before: a warm start whose set holds).
    pub(crate) fn solve_from_with(
        &self,
        mut sets: [Bound; N],
        rounds: usize,
        factors: &mut Factors<N>,
    ) -> Option<(RotorVector<N>, [Bound; N])> {
        let mut seen: Vec<[Bound; N]> = Vec::new();
        let (sqrt_w, gradient_scale) = (factors.sqrt_weights(self.weights), self.gradient_scale());
        for _ in 0..rounds {
            let (u, lambda) = self.polish_with_lambda(&sets, &sqrt_w, factors);
            match self.violation_given(&u, &sets, 1e-10, lambda, gradient_scale) {
                None => return Some((u, sets)),
                Some(Violation::Outside(i, b)) => sets[i] = b,
                Some(Violation::WrongSign(i)) => sets[i] = Bound::Free,
                Some(Violation::Stationarity(..)) => return None,
            }
            if seen.contains(&sets) {
                return None;
            }
            seen.push(sets);
        }
        None
    }
}

/// Minimum-norm lambda minimising |u_F + Y_F^T lambda| (Y_F: free columns only).
fn least_squares_lambda<const N: usize>(
    yf: &SMatrix<f64, 6, N>,
    u: &RotorVector<N>,
) -> SVector<f64, 6> {
    let rhs = -(yf * u);
    let gram = yf * yf.transpose();
    let scale = gram.diagonal().amax();
    if let Some(ch) = gram.cholesky() {
        let d = ch.l_dirty().diagonal();
        if scale > 0.0 && d.amin() * d.amin() > 1e-12 * scale {
            return ch.solve(&rhs);
        }
    }
    let svd = gram.svd(true, true);
    svd.pseudo_inverse(1e-12 * scale.max(1e-300))
        .map_or_else(|_| SVector::zeros(), |p| p * rhs)
}

/// Minimum-norm least-squares solution x of min |M x - b|, where M's
/// zero columns are the thrusts held fixed (x = 0 there). Cholesky of M M^T
/// when M has full row rank, of M^T M (on the nonzero columns) when it has
/// full column rank, and SVD only when it has neither.
pub fn min_norm_least_squares<const N: usize>(
    m: &SMatrix<f64, 6, N>,
    b: &SVector<f64, 6>,
) -> RotorVector<N> {
    least_squares(m, b, &mut Factors::default()).0
}

/// The Cholesky factors (of M M^T and of M^T M, where well conditioned) of
/// the last M a problem's warm solves polished with: from one tick to the
/// next a problem's active set and matrix rarely change, and then neither
/// do they. Keyed by M itself, bit for bit.
#[derive(Clone, Debug, Default)]
pub(crate) struct Factors<const N: usize> {
    key: Option<SMatrix<f64, 6, N>>,
    rows: Option<Option<Cholesky<f64, Const<6>>>>,
    cols: Option<Option<Cholesky<f64, Const<N>>>>,
    /// The weights and their square roots.
    sqrt_w: Option<(SVector<f64, 6>, SVector<f64, 6>)>,
}

impl<const N: usize> Factors<N> {
    /// Forgets the factors unless they are of `m`.
    fn keep_if_of(&mut self, m: &SMatrix<f64, 6, N>) {
        // Bit for bit, in one branch-free pass (nalgebra's == iterates
        // element by element through its strides: a quarter of a warm solve).
        let same = self
            .key
            .as_ref()
            .is_some_and(|k| bits_equal(k.as_slice(), m.as_slice()));
        if !same {
            *self = Factors {
                key: Some(*m),
                rows: None,
                cols: None,
                sqrt_w: self.sqrt_w,
            };
        }
    }

    /// The square roots of the weights, kept while the weights stay.
    fn sqrt_weights(&mut self, w: &SVector<f64, 6>) -> SVector<f64, 6> {
        match self.sqrt_w {
            Some((k, r)) if bits_equal(k.as_slice(), w.as_slice()) => r,
            _ => {
                let r = w.map(f64::sqrt);
                self.sqrt_w = Some((*w, r));
                r
            }
        }
    }
}

/// Whether two slices hold the same bits, in one branch-free pass.
fn bits_equal(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .fold(true, |same, (x, y)| same & (x.to_bits() == y.to_bits()))
}

/// Steps of iterative refinement of a least-squares solution, at most.
const REFINEMENTS: usize = 2;

/// The relative residual of the normal equations a Cholesky solution may
/// leave; beyond it the next method (in the end the SVD) solves.
const RESIDUAL: f64 = 1e-11;

/// [`min_norm_least_squares`], and y = (M M^T)^-1 b (x = M^T y) when M has
/// full row rank.
fn least_squares<const N: usize>(
    m: &SMatrix<f64, 6, N>,
    b: &SVector<f64, 6>,
    factors: &mut Factors<N>,
) -> (RotorVector<N>, Option<SVector<f64, 6>>) {
    let well = |d: &[f64], scale: f64| {
        let min = d.iter().fold(f64::INFINITY, |a, v| a.min(*v));
        scale > 0.0 && min * min > 1e-12 * scale
    };
    let used: [bool; N] = std::array::from_fn(|i| m.column(i).iter().any(|v| *v != 0.0));
    let count = used.iter().filter(|u| **u).count();
    if count == 0 {
        // Every thrust held: nothing to solve.
        return (RotorVector::<N>::zeros(), None);
    }
    factors.keep_if_of(m);
    if count >= 6 {
        let rows = factors.rows.get_or_insert_with(|| {
            let mmt = m * m.transpose();
            let scale = mmt.diagonal().amax();
            mmt.cholesky()
                .filter(|ch| well(ch.l_dirty().diagonal().as_slice(), scale))
        });
        if let Some(ch) = rows {
            // Refined, and checked: the normal equations square M's
            // condition, and an M of rank 5 whose rounding left its
            // Gram matrix a pivot above the test gave thrusts 1e-5 N
            // off (seen on random walks); such an M goes on below.
            let mut y = ch.solve(b);
            let mut r = b - m * (m.transpose() * y);
            for _ in 0..REFINEMENTS {
                if r.amax() <= 1e-15 * b.amax() {
                    break;
                }
                y += ch.solve(&r);
                r = b - m * (m.transpose() * y);
            }
            if r.amax() <= RESIDUAL * b.amax() {
                return (m.transpose() * y, Some(y));
            }
        }
    }
    if count <= 6 {
        let cols = factors.cols.get_or_insert_with(|| {
            let mut g = m.transpose() * m;
            let scale = g.diagonal().amax();
            for i in (0..N).filter(|&i| !used[i]) {
                g[(i, i)] = scale.max(1.0);
            }
            g.cholesky()
                .filter(|ch| well(ch.l_dirty().diagonal().as_slice(), scale))
        });
        if let Some(ch) = cols {
            let mtb = m.transpose() * b;
            let mut x = ch.solve(&mtb);
            let mut r = m.transpose() * (b - m * x);
            for _ in 0..REFINEMENTS {
                if r.amax() <= 1e-15 * mtb.amax() {
                    break;
                }
                x += ch.solve(&r);
                r = m.transpose() * (b - m * x);
            }
            if r.amax() <= RESIDUAL * mtb.amax() {
                return (x, None);
            }
        }
    }
    // Neither has full rank: x = M^T (M M^T)^+ b, the pseudo-inverse of the
    // 6 x 6 Gram matrix from its symmetric eigen decomposition (eigenvalues
    // below 1e-12 of the largest, singular values below 1e-6 of the
    // largest, are its null space). Zero columns of M get exactly zero.
    // nalgebra's SVD was tried and left: of the wide 6 x N it put 6e-4 N on
    // a zero column, of the used columns' transpose it gave gradients of
    // 1.5e-5 for another M of rank 5 (both from the random walks of
    // tests/band_exactness.rs).
    let gram = m * m.transpose();
    let eig = nalgebra::SymmetricEigen::new(gram);
    let tol = 1e-12 * eig.eigenvalues.amax();
    let vtb = eig.eigenvectors.transpose() * b;
    let mut z = SVector::<f64, 6>::zeros();
    for k in 0..6 {
        if eig.eigenvalues[k] > tol {
            z += eig.eigenvectors.column(k) * (vtb[k] / eig.eigenvalues[k]);
        }
    }
    let x = m.transpose() * z;
    (x, None)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An M of rank 5 with two zero columns (held thrusts): the answer is
    /// the least-squares one (M^T (M x - b) = 0), zero on the zero columns,
    /// and of least norm (in M's row space: x = M^T z). nalgebra's SVD of
    /// the wide matrix, the solver before, put 6e-4 N on a zero column of
    /// such an M.
    #[test]
    fn a_rank_deficient_m_gets_the_minimum_norm_least_squares_answer() {
        let mut m = SMatrix::<f64, 6, 8>::from_fn(|r, c| {
            ((r * 7 + c * 3) % 11) as f64 - 5.0 + 0.1 * c as f64
        });
        m.column_mut(0).fill(0.0);
        m.column_mut(3).fill(0.0);
        let combo = m.column(1) * 0.7 - m.column(2) * 1.3 + m.column(4) * 0.2;
        m.set_column(7, &combo);
        let b = SVector::<f64, 6>::new(1.0, -2.0, 0.5, 3.0, -1.0, 2.0);
        let x = min_norm_least_squares(&m, &b);
        assert_eq!((x[0], x[3]), (0.0, 0.0));
        let normal = m.transpose() * (m * x - b);
        assert!(
            normal.amax() < 1e-10 * (m.transpose() * b).amax(),
            "{normal:?}"
        );
        // In the row space: x equals its projection M^T (M M^T)^+ M x.
        let gram = nalgebra::DMatrix::from_column_slice(6, 6, (m * m.transpose()).as_slice());
        let pinv = gram.pseudo_inverse(1e-10).expect("pseudo-inverse");
        let mx = nalgebra::DVector::from_column_slice((m * x).as_slice());
        let z = SVector::<f64, 6>::from_column_slice((pinv * mx).as_slice());
        assert!((m.transpose() * z - x).amax() < 1e-10, "not of least norm");
    }
}
