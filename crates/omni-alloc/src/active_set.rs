//! A primal active-set method for the allocation's box QP, the cold start
//! that finds which bounds are active before the exact polish (`exact`):
//!
//!   minimise 1/2 u^T (Y^T W Y + eps I) u - (Y^T W w)^T u
//!   subject to lo <= u <= hi,
//!
//! the same lightly regularised problem the Clarabel QP (`qp`) solves, so
//! that its active set is (nearly always) the lexicographic optimum's. It
//! starts from a feasible point (the clipped pseudo-inverse), solves the
//! free thrusts' equality problem (a Cholesky of at most N x N), steps to
//! the first bound in the way and holds it there, or, when no step is left,
//! frees the bound whose multiplier has the wrong sign (Nocedal and Wright,
//! Numerical Optimization, 2nd ed., algorithm 16.3, on a box). Each step
//! lowers the strictly convex objective, so no working set repeats;
//! [`MAX_ITERATIONS`] is a guard, not a tuning.

use nalgebra::SMatrix;
use omni_model::RotorVector;

use crate::exact::{Bound, Problem};

/// Steps before the method gives up (each either holds one more bound or
/// frees one; a cold start from the clipped pseudo-inverse takes a few).
const MAX_ITERATIONS: usize = 64;

/// The relative regularisation eps / (trace(Y^T W Y) / N), as the QP's.
pub(crate) const REGULARISATION: f64 = 1e-7;

/// The active set of the regularised problem of `p`, from `start` (clipped
/// to the box first), or None when [`MAX_ITERATIONS`] did not suffice or
/// the numbers are not finite.
pub(crate) fn solve<const N: usize>(
    p: &Problem<'_, N>,
    start: &RotorVector<N>,
) -> Option<[Bound; N]> {
    let (lo, hi) = (p.lo, p.hi);
    let ytw = SMatrix::<f64, N, 6>::from_fn(|r, c| p.y[(c, r)] * p.weights[c]);
    let mut h = ytw * p.y;
    let eps = REGULARISATION * h.trace() / N as f64;
    for i in 0..N {
        h[(i, i)] += eps;
    }
    let g = ytw * p.demand;
    let mut x = start.zip_zip_map(lo, hi, |v, l, u| v.clamp(l, u));
    let mut sets: [Bound; N] = std::array::from_fn(|i| {
        if lo[i] == hi[i] {
            Bound::Fixed
        } else if x[i] <= lo[i] {
            Bound::Lower
        } else if x[i] >= hi[i] {
            Bound::Upper
        } else {
            Bound::Free
        }
    });
    let scale = 1.0 + (hi - lo).amax();
    for _ in 0..MAX_ITERATIONS {
        let target = equality_optimum(&h, &g, &x, &sets)?;
        let step = target - x;
        if step.amax() <= 1e-13 * scale {
            // Stationary on the free thrusts: a held bound whose multiplier
            // has the wrong sign is freed, the worst first.
            let grad = h * x - g;
            let worst = (0..N)
                .filter_map(|i| match sets[i] {
                    Bound::Upper if grad[i] > 0.0 => Some((grad[i], i)),
                    Bound::Lower if grad[i] < 0.0 => Some((-grad[i], i)),
                    _ => None,
                })
                .max_by(|a, b| a.0.total_cmp(&b.0));
            match worst {
                Some((_, i)) => sets[i] = Bound::Free,
                None => return Some(sets),
            }
            continue;
        }
        // The longest step within the box, and the bound that stops it.
        let mut alpha = 1.0;
        let mut blocking = None;
        for i in (0..N).filter(|&i| sets[i] == Bound::Free) {
            let (room, bound) = if step[i] > 0.0 {
                ((hi[i] - x[i]) / step[i], Bound::Upper)
            } else if step[i] < 0.0 {
                ((lo[i] - x[i]) / step[i], Bound::Lower)
            } else {
                continue;
            };
            if room < alpha {
                alpha = room.max(0.0);
                blocking = Some((i, bound));
            }
        }
        x += step * alpha;
        if let Some((i, bound)) = blocking {
            sets[i] = bound;
            x[i] = if bound == Bound::Upper { hi[i] } else { lo[i] };
        }
    }
    None
}

/// The minimiser with the held thrusts at `x` and the free ones solved:
/// H_FF u_F = g_F - H_FA x_A (a Cholesky of H with the held rows and
/// columns replaced by the identity).
fn equality_optimum<const N: usize>(
    h: &SMatrix<f64, N, N>,
    g: &RotorVector<N>,
    x: &RotorVector<N>,
    sets: &[Bound; N],
) -> Option<RotorVector<N>> {
    let free: [bool; N] = std::array::from_fn(|i| sets[i] == Bound::Free);
    let held = RotorVector::<N>::from_fn(|i, _| if free[i] { 0.0 } else { x[i] });
    let rhs = g - h * held;
    let mut m = *h;
    let mut b = RotorVector::<N>::zeros();
    for i in 0..N {
        if free[i] {
            b[i] = rhs[i];
        } else {
            m.row_mut(i).fill(0.0);
            m.column_mut(i).fill(0.0);
            m[(i, i)] = 1.0;
        }
    }
    let solved = m.cholesky()?.solve(&b);
    let u = RotorVector::<N>::from_fn(|i, _| if free[i] { solved[i] } else { x[i] });
    u.iter().all(|v| v.is_finite()).then_some(u)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::default_weights;
    use omni_model::{Vehicle, Wrench, GRAVITY};

    /// The paper's vehicle and its hover wrench.
    fn hover() -> (Vehicle, Wrench) {
        let v = Vehicle::paper_default();
        let w = v.hover_wrench(GRAVITY);
        (v, w)
    }

    /// Inside the box the method ends at once with every rotor free; a
    /// push beyond the rotors ends with bounds held, and the polish from
    /// that set is the exact optimum (KKT to 1e-10).
    #[test]
    fn finds_the_exact_active_set_inside_and_beyond_the_box() {
        let (v, hover) = hover();
        let (lo, hi) = v.thrust_limits();
        let weights = default_weights();
        for (k, extra) in [
            Wrench::zeros(),
            Wrench::new(40.0, 0.0, 0.0, 0.0, 0.0, 0.0),
            Wrench::new(-20.0, 30.0, -10.0, 2.0, -4.0, 3.0),
            Wrench::new(400.0, -300.0, 200.0, 50.0, -40.0, 30.0),
        ]
        .iter()
        .enumerate()
        {
            let demand = hover + extra;
            let p = Problem {
                y: v.effectiveness(),
                weights: &weights,
                lo: &lo,
                hi: &hi,
                demand: &demand,
            };
            let start = v.pseudo_inverse() * demand;
            let sets = solve(&p, &start).expect("converges");
            if k == 0 {
                assert!(sets.iter().all(|s| *s == Bound::Free));
            } else {
                assert!(sets.iter().any(|s| *s != Bound::Free), "case {k}");
            }
            let u = p.polish(&sets);
            assert_eq!(p.violation(&u, &sets, 1e-10), None, "case {k}: {sets:?}");
        }
    }
}
