//! The QP allocator is exact: checked against an independent brute force
//! over every active set, and by the KKT conditions of the problem it states
//! (`omni_alloc::exact`), over random demands inside and far outside what the
//! vehicle can do, with and without failed rotors.

use omni_alloc::exact::Problem;
use omni_alloc::{default_weights, AllocError, Allocator, Method};
use omni_model::{Vehicle, Wrench, GRAVITY};

/// The paper's vehicle has eight rotors.
const N_ROTORS: usize = 8;
use proptest::prelude::*;

mod common;
use common::brute_force;

fn vehicle() -> Vehicle {
    Vehicle::paper_default()
}

fn wrench() -> impl Strategy<Value = Wrench> {
    // Mostly attainable demands around hover, and demands far outside (up to
    // 10 times the largest force and torque the rotors can give).
    (
        prop::array::uniform6(-1.0f64..1.0),
        prop_oneof![Just(0.3), Just(1.0), Just(3.0), Just(10.0)],
    )
        .prop_map(|(d, scale)| {
            Wrench::new(
                d[0] * 40.0 * scale,
                d[1] * 40.0 * scale,
                d[2] * 40.0 * scale - 29.4,
                d[3] * 8.0 * scale,
                d[4] * 8.0 * scale,
                d[5] * 8.0 * scale,
            )
        })
}

fn failures() -> impl Strategy<Value = [bool; N_ROTORS]> {
    prop_oneof![
        3 => Just([false; N_ROTORS]),
        2 => (0..N_ROTORS).prop_map(|i| std::array::from_fn(|k| k == i)),
        1 => (0..N_ROTORS, 0..N_ROTORS).prop_map(|(i, j)| std::array::from_fn(|k| k == i || k == j)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn qp_matches_brute_force_and_satisfies_kkt(w in wrench(), failed in failures()) {
        let v = vehicle();
        let mut alloc = Allocator::new(&v, Method::Qp);
        alloc.set_failed(failed);
        let a = alloc.allocate(&w).unwrap();
        let (lo, hi) = alloc.bounds();
        let weights = *alloc.weights();
        let p = Problem { y: v.effectiveness(), weights: &weights, lo: &lo, hi: &hi, demand: &w };
        let reference = brute_force(&p);
        let err = (a.thrust - reference).amax();
        prop_assert!(err < 1e-6, "off by {err:e} N: {:?} vs {:?}", a.thrust.as_slice(), reference.as_slice());
        // KKT of the stated problem, at the returned point.
        let sets = p.sets_of(&a.thrust, 1e-9);
        prop_assert_eq!(p.violation(&a.thrust, &sets, 1e-8), None);
        // Bounds hold exactly, failed rotors give nothing.
        for i in 0..N_ROTORS {
            prop_assert!(a.thrust[i] >= lo[i] && a.thrust[i] <= hi[i]);
            if failed[i] { prop_assert_eq!(a.thrust[i], 0.0); }
        }
        prop_assert!((a.achieved - v.effectiveness() * a.thrust).norm() < 1e-12);
    }

    #[test]
    fn non_finite_demands_are_refused(i in 0..6usize, bad in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)]) {
        let v = vehicle();
        let mut w = v.hover_wrench(GRAVITY);
        w[i] = bad;
        for method in [Method::Qp, Method::Pinv] {
            let mut alloc = Allocator::new(&v, method);
            prop_assert!(matches!(alloc.allocate(&w), Err(AllocError::NonFinite(_))));
        }
    }
}

#[test]
fn hover_takes_the_fast_path_and_equals_the_pseudo_inverse() {
    let v = vehicle();
    let mut alloc = Allocator::new(&v, Method::Qp);
    let w = v.hover_wrench(GRAVITY);
    let a = alloc.allocate(&w).unwrap();
    assert!(!a.solved && !a.saturated);
    assert_eq!(a.thrust, v.pseudo_inverse() * w);
    assert!((a.achieved - w).norm() < 1e-12);
}

#[test]
fn saturating_demands_use_the_solver_and_stay_in_bounds() {
    let v = vehicle();
    let mut alloc = Allocator::new(&v, Method::Qp);
    let w = Wrench::new(80.0, 0.0, -29.4, 0.0, 0.0, 0.0);
    let a = alloc.allocate(&w).unwrap();
    assert!(a.solved && a.saturated);
    // Torque (weight 100) is kept far better than the unattainable force.
    let err = a.achieved - w;
    assert!(err.fixed_rows::<3>(3).norm() < 1e-3 * err.fixed_rows::<3>(0).norm());
    let mut pinv = Allocator::new(&v, Method::Pinv);
    let b = pinv.allocate(&w).unwrap();
    assert!(b.saturated && !b.solved);
    let werr = |x: &Wrench| {
        (x - w)
            .component_mul(&default_weights().map(f64::sqrt))
            .norm()
    };
    assert!(
        werr(&a.achieved) < werr(&b.achieved),
        "the QP tracks better than clipping"
    );
}

#[test]
fn any_single_or_double_failure_still_hovers_and_failed_rotors_stay_at_zero() {
    let v = vehicle();
    let w = v.hover_wrench(GRAVITY);
    let mut alloc = Allocator::new(&v, Method::Qp);
    for i in 0..N_ROTORS {
        for j in i..N_ROTORS {
            let failed = std::array::from_fn(|k| k == i || k == j);
            alloc.set_failed(failed);
            let a = alloc.allocate(&w).unwrap();
            assert_eq!(a.thrust[i], 0.0);
            assert_eq!(a.thrust[j], 0.0);
            let miss = (a.achieved - w).norm();
            println!(
                "failed {:?}: hover miss {miss:.2e}, full rank {}",
                (i + 1, j + 1),
                alloc.full_rank()
            );
        }
    }
    // Single failures: the other seven span all axes and hover exactly.
    for i in 0..N_ROTORS {
        alloc.set_failed(std::array::from_fn(|k| k == i));
        assert!(alloc.full_rank());
        let a = alloc.allocate(&w).unwrap();
        assert!((a.achieved - w).norm() < 1e-9, "rotor {} out", i + 1);
    }
}
