//! The tests' independent reference: the lexicographic optimum by
//! enumeration of every active set.

use omni_alloc::exact::{Bound, Problem};
use omni_model::RotorVector;

/// Every assignment of each working rotor to {free, lower, upper} gives a
/// candidate (its polished point); among the feasible candidates the
/// optimum has the least weighted wrench error, then the least thrust norm.
/// Independent of the KKT logic and the solvers.
pub fn brute_force<const N: usize>(p: &Problem<'_, N>) -> RotorVector<N> {
    let working: Vec<usize> = (0..N).filter(|&i| p.lo[i] != p.hi[i]).collect();
    let span = (p.hi - p.lo).amax();
    let f1 = |u: &RotorVector<N>| {
        let r = p.y * u - p.demand;
        0.5 * r.component_mul(&r).dot(p.weights)
    };
    let mut best: Option<(f64, f64, RotorVector<N>)> = None;
    for code in 0..3usize.pow(working.len() as u32) {
        let mut sets = [Bound::Fixed; N];
        let mut c = code;
        for &i in &working {
            sets[i] = [Bound::Free, Bound::Lower, Bound::Upper][c % 3];
            c /= 3;
        }
        let u = p.polish(&sets);
        if (0..N).any(|i| u[i] > p.hi[i] + 1e-12 * span || u[i] < p.lo[i] - 1e-12 * span) {
            continue;
        }
        let (f, n) = (f1(&u), u.norm_squared());
        let better = best.as_ref().is_none_or(|(bf, bn, _)| {
            let tol = 1e-11 * (1.0 + bf.abs());
            f < bf - tol || (f <= bf + tol && n < *bn)
        });
        if better {
            best = Some((f, n, u));
        }
    }
    best.expect("the clipped point is always a candidate").2
}
