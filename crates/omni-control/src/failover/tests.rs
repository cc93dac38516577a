//! The failover's unit tests: the clamp, its limits, the touchdown, the thrust axis.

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
        let to = f.clamp(&q, None, &s, 0.0, &mut log);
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
        let to = f.clamp(&level, None, &judged, 0.0, &mut log);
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
        assert_eq!(
            f.clamp(&level, None, &off, 0.0, &mut log),
            level,
            "rotor {rotor}"
        );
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
    let held = f.clamp(&level, None, &s, 0.0, &mut log);
    let down = f.clamp(&level, None, &s.touchdown(), 0.0, &mut log);
    let (tilt, tilt_down) = (held.angle_to(&level), down.angle_to(&level));
    assert!(tilt > 0.02 && tilt_down < 0.5 * tilt, "{tilt} {tilt_down}");
    // Targets that cannot hover with the touchdown's margin: what the
    // touchdown holds instead has it (each turn starts from the last).
    let set = FeasibleSet::new(&v, &failed).unwrap();
    let up = |q: &UnitQuaternion<f64>| q.inverse_transform_vector(&-Vector3::z());
    let outside: Vec<_> = (0..12)
        .map(|k| UnitQuaternion::from_euler_angles(f64::from(k) * 0.26, 0.5, 0.0))
        .filter(|q| set.margin(&up(q)) < 0.02)
        .collect();
    assert!(!outside.is_empty());
    for q in outside {
        let to = f.clamp(&q, None, &s.touchdown(), 0.0, &mut log);
        assert!(set.margin(&up(&to)) >= 0.02 - 1e-9, "{q:?}");
    }
    // The cache follows the settings: level under both, in turn (a
    // landing's turn starts from the attitude held: held first).
    assert_eq!(f.clamp(&level, None, &s, 0.0, &mut log), held);
    assert_eq!(f.clamp(&level, None, &s.touchdown(), 0.0, &mut log), down);
    assert_eq!(f.clamp(&level, None, &s, 0.0, &mut log), held);
    assert_eq!(f.clamp(&level, None, &s.touchdown(), 0.0, &mut log), down);
}

#[test]
fn targets_without_the_margin_are_turned_into_the_set_and_told_once_a_second() {
    let v = Vehicle::paper_default();
    let (mut f, mut log, s) = (Failover::default(), Log::default(), settings());
    let q = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.3);
    assert_eq!(
        f.clamp(&q, None, &s, 0.0, &mut log),
        q,
        "no failure: no clamp"
    );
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
        let to = f.clamp(&q, None, &s, k as f64 * 0.1, &mut log);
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
    assert_eq!(
        f.clamp(&q, None, &s, 0.0, &mut log),
        q,
        "kept at full supply"
    );
    f.set_supply(0.85);
    let to = f.clamp(&q, None, &s, 0.0, &mut log);
    assert_ne!(to, q, "turned under the cap");
    // The target margin, or the best there is under the cap (0.07 here).
    let m = capped.margin(&to.inverse_transform_vector(&-Vector3::z()));
    let want = capped.best().1.min(0.1);
    assert!(m >= want - 1e-9, "{m} < {want}");
    f.set_supply(1.0);
    assert_eq!(
        f.clamp(&q, None, &s, 0.0, &mut log),
        q,
        "the full set again"
    );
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

/// A landing's descent turns towards level only where the turn keeps the
/// hover margin (defaults), over holds at roll 60..120 with two rotors
/// out (4 and 6, or 1 and 8): it never leaves the great circle towards
/// level nor the margin on the way, and it does turn part of the way
/// where the nearest level attitude with the margin lies across
/// attitudes without it (the hold's own settings would turn there); the
/// turn is a pure tilt from the attitude held.
#[test]
fn a_landing_descent_never_turns_across_attitudes_that_do_not_hover() {
    let v = Vehicle::paper_default();
    let base = crate::gains::Gains::read(&crate::params::Params::default()).failover;
    let up = |q: &UnitQuaternion<f64>| q.inverse_transform_vector(&-Vector3::z());
    // Level at a heading of its own (AUTO.LAND's is the estimate's).
    let level = UnitQuaternion::from_euler_angles(0.0, 0.0, 1.0);
    let (mut across, mut part_way) = (0, 0);
    // FD_ATT_TARGET's default (0.15) and 0.1: at the default most of these
    // cases find no attitude with the target margin (26 across, 1 part
    // way); at 0.1 more stop part way.
    let cases = [0.15, 0.1]
        .into_iter()
        .flat_map(|t| [(t, [3, 5]), (t, [0, 7])]);
    for (target, pair) in cases {
        let s = FailoverSettings { target, ..base };
        let failed: [bool; 8] = std::array::from_fn(|i| pair.contains(&i));
        for roll in (60..=120).step_by(5) {
            let (mut f, mut log) = (Failover::default(), Log::default());
            f.failed(&v, &failed, &s, &mut log);
            let set = f.set.clone().unwrap();
            let hold = UnitQuaternion::from_euler_angles(f64::from(roll).to_radians(), 0.0, 0.0);
            let held = f.clamp(&hold, None, &s, 0.0, &mut log);
            let down = f.clamp(&level, None, &s.descent(), 0.0, &mut log);
            let (a, b, c) = (up(&held), up(&down), up(&level));
            let what = format!("{pair:?} roll {roll}: {down:?} from {held:?}");
            if set.path_keeps(&a, &c, s.margin, s.band_clear) {
                assert_eq!(down, level, "{what}: level is on the way");
                continue;
            }
            assert!(set.path_keeps(&a, &b, s.margin, s.band_clear), "{what}");
            // A pure tilt from the attitude held: no turn about the vertical
            // (the level target's heading is not turned to).
            assert!(
                (held.angle_to(&down) - a.angle(&b)).abs() < 1e-6,
                "{what}: yawed"
            );
            // As the clamp: the nearest with the target margin if the way
            // there keeps the margin (at FD_ATT_TARGET 0.15 some pairs have
            // none), else as far along the arc as the margin lasts.
            let nearest = set.nearest_clear(&c, s.target, s.band_clear);
            if let Some(n) = nearest.filter(|n| set.path_keeps(&a, n, s.margin, s.band_clear)) {
                assert!(b.angle(&n) < 1e-6, "{what}: not the nearest");
            } else {
                across += 1;
                let on_arc = a.angle(&b) + b.angle(&c) - a.angle(&c);
                assert!(on_arc.abs() < 1e-6, "{what}: off the arc");
                part_way += usize::from(b.angle(&c) < a.angle(&c) - 0.1);
            }
        }
    }
    assert!(
        across >= 10 && part_way >= 3,
        "{across} across, {part_way} part way"
    );
}

/// A target that hovers with the margin but holds a rotor in its band is
/// turned clear of it only where the turn hovers all the way: rotors 4+8
/// (or 1+5) failing level (margin 0.047 there) stay level, where the
/// nearest clear attitude with FD_ATT_TARGET is 76 degrees away through a
/// 7.5 % shortfall of lift (defaults).
#[test]
fn no_turn_for_the_band_crosses_attitudes_that_do_not_hover() {
    let v = Vehicle::paper_default();
    let s = crate::gains::Gains::read(&crate::params::Params::default()).failover;
    let level = UnitQuaternion::identity();
    let up = -Vector3::z();
    for pair in [[3, 7], [0, 4]] {
        let (mut f, mut log) = (Failover::default(), Log::default());
        let failed: [bool; 8] = std::array::from_fn(|i| pair.contains(&i));
        f.failed(&v, &failed, &s, &mut log);
        let set = f.set.clone().unwrap();
        assert!(set.margin(&up) >= s.margin && !set.clear(&up, s.band_clear));
        let clear = set.nearest_clear(&up, s.target, s.band_clear).unwrap();
        assert!(!set.path_keeps(&up, &clear, 0.0, f64::NEG_INFINITY));
        assert_eq!(f.clamp(&level, None, &s, 0.0, &mut log), level, "{pair:?}");
    }
}
