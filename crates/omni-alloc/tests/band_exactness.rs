//! The allocation with the drives' band (the flight controller's setting)
//! is exact too: along random walks of demand (so that warm starts, side
//! changes and the speed scales' refreshes all happen), every answer is the
//! lexicographic optimum of the problem it reports (its box, and least
//! squares about its centre in its scales), checked against an independent
//! brute force over every active set; and the active-set solver gives the
//! same thrusts as Clarabel, the reference, on the same walk.

mod common;
use common::brute_force;
use omni_alloc::exact::{Problem, Violation};
use omni_alloc::{Allocator, Method, Solver, DEFAULT_BAND_MARGIN, DEFAULT_TARGET_SCALE};
use omni_model::{Effectiveness, RotorVector, Vehicle, Wrench, GRAVITY};
use proptest::prelude::*;

const N: usize = 8;

/// The optimum over the box by the brute force, in v = (u - centre) / scale
/// (where the secondary objective is |v|^2): the least weighted wrench
/// error, then the least |v|; and the first KKT condition `answer` fails
/// there (the brute force polishes as the solver does: the KKT check, its
/// gradients taken afresh, is what sees a polish that is off).
fn optimum_about(
    y: &Effectiveness<N>,
    weights: &nalgebra::SVector<f64, 6>,
    (lo, hi): (RotorVector<N>, RotorVector<N>),
    demand: &Wrench,
    (centre, scale): (RotorVector<N>, RotorVector<N>),
    answer: &RotorVector<N>,
) -> (RotorVector<N>, Option<Violation>) {
    let centre = RotorVector::<N>::from_fn(|i, _| if lo[i] == hi[i] { 0.0 } else { centre[i] });
    let ys = Effectiveness::<N>::from_fn(|r, c| y[(r, c)] * scale[c]);
    let (vlo, vhi) = (
        (lo - centre).component_div(&scale),
        (hi - centre).component_div(&scale),
    );
    let shifted = demand - y * centre;
    let p = Problem {
        y: &ys,
        weights,
        lo: &vlo,
        hi: &vhi,
        demand: &shifted,
    };
    let v = brute_force(&p);
    let mine = (answer - centre).component_div(&scale);
    let kkt = p.violation(&mine, &p.sets_of(&mine, 1e-9), 1e-8);
    (v.component_mul(&scale) + centre, kkt)
}

/// An allocator as the flight controller sets it: the band kept clear.
fn allocator(v: &Vehicle, failed: [bool; N], solver: Solver) -> Allocator<N> {
    let mut a = Allocator::new(v, Method::Qp);
    a.set_band_margin(DEFAULT_BAND_MARGIN, DEFAULT_TARGET_SCALE);
    a.set_failed(failed);
    a.set_solver(solver);
    a
}

/// A walk of demands about hover: each step a random change, some small
/// (a tick's), some large (a gust, a new setpoint), up to 3 times the push
/// the rotors have.
fn walk() -> impl Strategy<Value = Vec<[f64; 6]>> {
    prop::collection::vec(prop::array::uniform6(-1.0f64..1.0), 12)
}

fn failures() -> impl Strategy<Value = [bool; N]> {
    prop_oneof![
        2 => Just([false; N]),
        1 => (0..N).prop_map(|i| std::array::from_fn(|k| k == i)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn every_answer_on_a_walk_is_its_problems_optimum_and_equals_clarabels(
        steps in walk(), failed in failures(), reach in prop_oneof![Just(0.5), Just(1.5), Just(3.0)],
    ) {
        let v = Vehicle::paper_default();
        let mut fast = allocator(&v, failed, Solver::ActiveSet);
        let mut reference = allocator(&v, failed, Solver::Clarabel);
        let mut w = v.hover_wrench(GRAVITY);
        let hover = w;
        let mut compared = 0;
        for (k, d) in steps.iter().enumerate() {
            // Alternately a tick's change and a jump.
            let size = if k % 2 == 0 { 0.05 } else { 1.0 };
            let push = Wrench::new(40.0 * d[0], 40.0 * d[1], 40.0 * d[2], 8.0 * d[3], 8.0 * d[4], 8.0 * d[5]);
            w = hover + (w - hover) * (1.0 - size) + push * (size * reach);
            // A few repeats of each demand, as ticks hold a setpoint.
            for _ in 0..3 {
                let a = fast.allocate(&w).unwrap();
                let (expect, kkt) = optimum_about(v.effectiveness(), fast.weights(), fast.last_box(), &w, fast.last_secondary(), &a.thrust);
                let err = (a.thrust - expect).amax();
                prop_assert!(err < 1e-6, "step {k}: off by {err:e} N: {:?} vs {:?}", a.thrust.as_slice(), expect.as_slice());
                prop_assert_eq!(kkt, None, "step {}: KKT", k);
                let b = reference.allocate(&w).unwrap();
                let (ca, sa) = fast.last_secondary();
                let (cb, sb) = reference.last_secondary();
                let same = (ca - cb).amax() < 1e-9 && (sa - sb).amax() < 1e-9;
                if fast.last_box() == reference.last_box() && same {
                    let diff = (a.thrust - b.thrust).amax();
                    prop_assert!(diff < 1e-6, "step {k}: active set {:e} N from Clarabel", diff);
                    compared += 1;
                }
            }
        }
        // The two walks stay on the same problems (they choose sides on
        // the same answers), so most answers are compared.
        prop_assert!(compared >= 30, "only {compared} of 36 answers on the same problem");
    }
}
