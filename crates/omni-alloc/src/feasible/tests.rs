//! The feasible set's tests: against the LP, under a supply cap, the
//! nearest attitude and the turn's path.
use super::*;
use crate::analysis::{Pure, PureWrenchLp};
use crate::{Allocator, Method};

/// A sagging supply's set, scaled from the full one, agrees with the
/// LP over the allocator's own capped bounds (a second method), and
/// shrinks: fewer attitudes, smaller margins.
#[test]
fn the_set_under_a_supply_cap_is_the_lp_over_the_capped_bounds() {
    let v = Vehicle::paper_default();
    let w = v.mass() * GRAVITY;
    let failed: [bool; 8] = std::array::from_fn(|i| i == 5);
    let full = FeasibleSet::new(&v, &failed).unwrap();
    let same = full.with_supply(1.0);
    assert_eq!(same.share(0.1), full.share(0.1));
    assert_eq!(same.best(), full.best());
    let mut last = (full.hover_share(), full.best().1);
    for f in [0.95, 0.9, 0.85, 0.8] {
        let set = full.with_supply(f);
        let mut alloc = Allocator::new(&v, Method::Qp);
        alloc.set_failed(failed);
        alloc.set_supply(f);
        let (lo, hi) = alloc.bounds();
        let mut lp = PureWrenchLp::new(v.effectiveness(), &lo, &hi, &failed, Pure::Force).unwrap();
        for d in sphere(200) {
            let lift = lp.max_along(&d).unwrap() / w - 1.0;
            let m = set.margin(&d);
            assert!(m <= lift + 0.01, "f {f} {d:?}: {m} > {lift}");
            if m >= 0.0 {
                assert!(lift >= -0.01, "f {f} {d:?}: {m} at lift {lift}");
            }
        }
        let now = (set.hover_share(), set.best().1);
        assert!(
            now.0 <= last.0 && now.1 < last.1,
            "f {f}: {now:?} after {last:?}"
        );
        last = now;
    }
    assert!(last.0 < 0.9 * full.hover_share(), "{last:?}");
}

/// The margin's sign agrees with the exact LP along up (the largest
/// pure force there against the weight), away from the edge.
#[test]
fn the_margin_agrees_with_the_exact_lp_at_every_direction() {
    let v = Vehicle::paper_default();
    let w = v.mass() * GRAVITY;
    for failed_rotor in [None, Some(0), Some(5)] {
        let failed: [bool; 8] = std::array::from_fn(|i| Some(i) == failed_rotor);
        let set = FeasibleSet::new(&v, &failed).unwrap();
        let mut alloc = Allocator::new(&v, Method::Qp);
        alloc.set_failed(failed);
        let (lo, hi) = alloc.bounds();
        let mut lp = PureWrenchLp::new(v.effectiveness(), &lo, &hi, &failed, Pure::Force).unwrap();
        for d in sphere(300) {
            let lift = lp.max_along(&d).unwrap() / w - 1.0;
            let m = set.margin(&d);
            // The ball margin is at most the margin along up itself,
            // and hover is possible wherever it is not negative.
            // (Sampling: within a hundredth.)
            assert!(m <= lift + 0.01, "{failed_rotor:?} {d:?}: {m} > {lift}");
            if m >= 0.0 {
                assert!(lift >= -0.01, "{failed_rotor:?} {d:?}: {m} at lift {lift}");
            }
            // It is a ball: every pure force within it is available.
            if m > 0.01 {
                let f = d * w;
                for e in sphere(40) {
                    let g = f + e * (0.98 * m * w);
                    let reach = lp.max_along(&g).unwrap();
                    assert!(reach >= g.norm() * (1.0 - 1e-6), "{d:?} {e:?}: {m}");
                }
            }
        }
    }
}

#[test]
fn two_adjacent_rotors_out_hover_only_in_a_sliver_that_most_lift_finds() {
    // Rotors 1 and 2: hover at a few candidates, none with a ball margin
    // (the sliver is narrower than the spacing): `best` is no hover.
    let v = Vehicle::paper_default();
    let failed: [bool; 8] = std::array::from_fn(|i| i < 2);
    let set = FeasibleSet::new(&v, &failed).unwrap();
    let (best, m) = set.best();
    let (up, lift) = set.most_lift();
    assert!(
        m < 0.0 && set.hover_share() > 0.0,
        "{m} {}",
        set.hover_share()
    );
    assert!(lift >= 0.0, "{lift}");
    // Against the LP: the most lift is the LP's there, more than at the
    // best margin's direction, and no candidate has more.
    let w = v.mass() * GRAVITY;
    let (lo, hi) = v.thrust_limits();
    let mut lp = PureWrenchLp::new(v.effectiveness(), &lo, &hi, &failed, Pure::Force).unwrap();
    let mut at = |d: &Vector3<f64>| lp.max_along(d).unwrap() / w - 1.0;
    assert!((at(&up) - lift).abs() < 1e-6 && at(&best) < lift, "{lift}");
    for d in sphere(CANDIDATES) {
        assert!(at(&d) <= lift + 1e-9);
    }
}

#[test]
fn one_rotor_out_leaves_part_of_the_sphere_and_a_strong_best() {
    let v = Vehicle::paper_default();
    let all = FeasibleSet::new(&v, &[false; 8]).unwrap();
    assert!(all.share(0.2) == 1.0, "{}", all.share(0.2));
    let failed: [bool; 8] = std::array::from_fn(|i| i == 5);
    let set = FeasibleSet::new(&v, &failed).unwrap();
    // The figure: hover at 53-60 % of attitudes.
    let share = set.hover_share();
    assert!((0.53..0.62).contains(&share), "{share}");
    assert!(set.share(0.0) <= share && set.share(0.1) < set.share(0.0));
    let (best, m) = set.best();
    assert!(m > 0.2, "{m} at {best:?}");
    let level = set.margin(&Vector3::new(0.0, 0.0, -1.0));
    assert!((0.04..m).contains(&level), "{level}");
    // The nearest attitude with margin 0.2 is on the set's edge.
    let up_level = Vector3::new(0.0, 0.0, -1.0);
    let roll45 = nalgebra::UnitQuaternion::from_euler_angles(0.785, 0.0, 0.0)
        .inverse_transform_vector(&up_level);
    for up in sphere(50).into_iter().chain([up_level, roll45]) {
        let near = set.nearest(&up, 0.2).unwrap();
        let m = set.margin(&near);
        assert!(m >= 0.2 - 1e-9, "{m}");
        if set.margin(&up) < 0.2 {
            // On the edge, within the bisection's resolution.
            assert!(m < 0.25, "not on the edge: {m}");
        } else {
            assert_eq!(near, up.normalize());
        }
    }
}

/// The turn's path, against a second method (a walk 8 times finer): over
/// random pairs of up directions and three failed sets, `toward` stops
/// on the great circle, where the margin still holds, no earlier than a
/// step before the fine walk's first attitude without it; `path_keeps`
/// says whether it got all the way.
#[test]
fn a_turn_goes_as_far_as_the_margin_lasts_along_it() {
    let v = Vehicle::paper_default();
    let ups = sphere(24);
    let mut stopped = 0;
    for failed_rotor in [Some(1), Some(4), Some(6)] {
        let failed: [bool; 8] = std::array::from_fn(|i| Some(i) == failed_rotor);
        let set = FeasibleSet::new(&v, &failed).unwrap();
        for (k, a) in ups.iter().enumerate() {
            let b = ups[(k * 7 + 5) % ups.len()];
            let m = 0.05;
            let r = set.toward(a, &b, m, f64::NEG_INFINITY);
            let (ab, ar, rb) = (a.angle(&b), a.angle(&r), r.angle(&b));
            assert!(
                (ar + rb - ab).abs() < 1e-9,
                "off the arc: {a:?} {b:?} {r:?}"
            );
            if ar > 0.0 {
                assert!(set.margin(&r) >= m, "{a:?} -> {r:?}");
            }
            let axis = nalgebra::Unit::new_normalize(a.cross(&b));
            let step = PATH_STEP;
            let n = (8.0 * ab / PATH_STEP).ceil();
            let fine_step = ab / n;
            let gap = (0..=n as usize)
                .map(|i| ab * i as f64 / n)
                .find(|s| set.margin(&(nalgebra::Rotation3::from_axis_angle(&axis, *s) * a)) < m);
            match gap {
                // No gap skipped before the stop, and none far beyond it.
                Some(g) => assert!(
                    g >= ar - fine_step && (rb < 1e-9 || g <= ar + step + fine_step),
                    "stopped at {ar}, first gap at {g}"
                ),
                None => assert!(rb < 1e-9, "stopped at {ar} of {ab} with no gap"),
            }
            assert_eq!(set.path_keeps(a, &b, m, f64::NEG_INFINITY), rb < 1e-9);
            stopped += usize::from(rb > 1e-9 && ar > 0.0);
        }
    }
    assert!(stopped > 5, "only {stopped} turns stopped part way");
}

/// The walk's quick test agrees with the margin itself, at every margin
/// (the quick pass below 0, the bisection above), over a dense sphere and
/// a set with a sliver (rotors 1 and 2 out) as well as one rotor out.
#[test]
fn the_walks_quick_margin_test_is_the_margin() {
    let v = Vehicle::paper_default();
    for failed_rotors in [vec![5], vec![0, 1]] {
        let failed: [bool; 8] = std::array::from_fn(|i| failed_rotors.contains(&i));
        let set = FeasibleSet::new(&v, &failed).unwrap();
        for d in sphere(2000) {
            let m = set.margin(&d);
            for at in [-0.9, -0.3, -0.05, -1e-3, 0.0, 0.05, 0.2] {
                assert_eq!(set.has_margin(&d, at), m >= at, "{d:?} {at}: margin {m}");
            }
        }
    }
}
