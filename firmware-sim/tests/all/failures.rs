//! Rotor failures during attitude holds (the failure issue's measurement):
//! take off level to 3 m, hold an attitude, a rotor fails 10 s in, the
//! next 7 s judged in simulation time. The default vehicle, 8 attitudes x
//! 8 rotors; the figures are floors measured on this code (59 of 64 still
//! and in place, none on the ground; 58 at FD_ATT_TARGET 0.1 before its
//! default became 0.15; 53 before the allocation's weights
//! changed with a failure, FD_W_*; 35 before the band clearance,
//! FD_BAND_CLEAR; 20 and 24 without the feasible-attitude clamp and the
//! torque cap).

use firmware_sim::failure_sweep::{
    failure_grid, fly_failure, FailureHold, FailureJudged, TABLE_ATTITUDES,
};
use nalgebra::UnitQuaternion;
use omni_model::Vehicle;

fn q(roll: f64, pitch: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(roll.to_radians(), pitch.to_radians(), 0.0)
}

fn every_case(noisy: bool) -> Vec<((f64, f64), usize, FailureJudged)> {
    let v = Vehicle::paper_default();
    let mut out = Vec::new();
    for (r, p) in TABLE_ATTITUDES {
        for i in 0..8 {
            let failed: [bool; 8] = std::array::from_fn(|k| k == i);
            let h = FailureHold {
                attitude: q(r, p),
                noisy,
                failed,
            };
            out.push(((r, p), i + 1, fly_failure(&v, &h)));
        }
    }
    out
}

fn shipped<const N: usize>(name: &str) -> Vehicle<N> {
    let path = format!(
        "{}/../crates/omni-model/vehicles/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    Vehicle::<N>::from_file(std::path::Path::new(&path)).expect("a shipped vehicle")
}

/// The grid, every single failure on every shipped vehicle that
/// stays fully actuated, judged by its criterion: floors measured on this
/// code (the criterion is not yet met everywhere: ARCHITECTURE.md, known
/// gaps). Every case still and turned says where it turned.
fn grid_floor<const N: usize>(name: &str, step: f64, still: usize, ground: usize, lost: usize) {
    let c = failure_grid(&shipped::<N>(name), step);
    eprintln!("{name} at {step} degrees: {c:?}");
    assert!(c.still >= still, "{name}: {c:?}");
    assert!(c.ground <= ground, "{name}: {c:?}");
    assert!(c.attitude_lost <= lost, "{name}: {c:?}");
    assert_eq!(c.untold, 0, "{name}: {c:?}");
}

/// CI's fast tier: the 60-degree grid (12 attitudes), each vehicle a
/// test of its own (they run side by side).
#[test]
fn single_failures_over_a_coarse_grid_paper_octorotor_floor() {
    grid_floor::<8>("paper-octorotor", 60.0, 85, 0, 0);
}

#[test]
fn single_failures_over_a_coarse_grid_skewed_octorotor_floor() {
    grid_floor::<8>("skewed-octorotor", 60.0, 89, 0, 1);
}

#[test]
fn single_failures_over_a_coarse_grid_dodecarotor_floor() {
    grid_floor::<12>("dodecarotor", 60.0, 144, 0, 0);
}

/// The full 15-degree grid (1144, 1144 and 1716 cases, minutes each):
///   cargo test --release -p firmware-sim --test all -- failures:: --ignored --nocapture
#[test]
#[ignore = "the full grid (minutes): cargo test --release -p firmware-sim --test all -- failures:: --ignored"]
fn single_failures_over_the_15_degree_grid_paper_octorotor_floor() {
    grid_floor::<8>("paper-octorotor", 15.0, 1005, 0, 0);
}

#[test]
#[ignore = "the full grid (minutes): cargo test --release -p firmware-sim --test all -- failures:: --ignored"]
fn single_failures_over_the_15_degree_grid_skewed_octorotor_floor() {
    // 1053 and none on the ground before OFFBOARD's own accelerations
    // turned the holds more slowly (2026-12-22): 1050, one on the ground
    // (roll 135 pitch -60, rotor 5: the attitude kept at margin 0.04 sank
    // 3 m). Since a sinking vehicle turns to FD_ATT_TARGET's margin
    // (SINK_ALT): 1049, none on the ground, the deepest sink 1.53 m.
    grid_floor::<8>("skewed-octorotor", 15.0, 1049, 0, 10);
}

#[test]
#[ignore = "the full grid (minutes): cargo test --release -p firmware-sim --test all -- failures:: --ignored"]
fn single_failures_over_the_15_degree_grid_dodecarotor_floor() {
    grid_floor::<12>("dodecarotor", 15.0, 1716, 0, 0);
}

#[test]
fn single_failures_at_eight_attitudes_keep_the_vehicle() {
    let cases = every_case(false);
    let still = cases.iter().filter(|c| c.2.still_in_place()).count();
    let grounded: Vec<_> = cases
        .iter()
        .filter(|c| c.2.sank > 2.9)
        .map(|c| (c.0, c.1))
        .collect();
    eprintln!("{still} of 64 still and in place; on the ground: {grounded:?}");
    assert!(still >= 59, "{still} of 64 still and in place");
    assert!(grounded.is_empty(), "{grounded:?}");
    // Measured: at most 1.27 m of sink and 1.14 m of drift (large turns;
    // 1.32 and 1.18 m at FD_ATT_TARGET 0.1; 1.68 and 3.06 m with the
    // all-rotor weights, lift along body x or y weighted a tenth of body
    // z's).
    let worst = cases.iter().map(|c| c.2.sank).fold(f64::MIN, f64::max);
    assert!(worst < 1.35, "sank {worst} m");
    let drift = cases
        .iter()
        .map(|c| c.2.horizontal)
        .fold(f64::MIN, f64::max);
    assert!(drift < 1.2, "drifted {drift} m");
    for (att, rotor, j) in &cases {
        // Every failure that mattered is found and told, with what the
        // rest can do (a rotor stopped where it was near zero speed is
        // not found: its speed is as commanded; the flight goes on).
        let found = j
            .said
            .iter()
            .any(|s| s.contains(&format!("rotor {rotor} failed")));
        if found {
            assert!(
                j.said.iter().any(|s| s.contains("7 rotors left")),
                "{att:?} {rotor}: {:?}",
                j.said
            );
        } else {
            assert!(j.still_in_place(), "{att:?} {rotor}: not found, {j:?}");
        }
        // A vehicle that turned away from its command said where to.
        if j.turned > 2.0 && j.still_in_place() {
            assert!(
                j.said.iter().any(|s| s.contains("instead")),
                "{att:?} {rotor}: turned {} without a word: {:?}",
                j.turned,
                j.said
            );
            assert!(j.late_off_reference < 0.5, "{att:?} {rotor}: {j:?}");
        }
    }
}

#[test]
fn with_sensor_noise_no_single_failure_reaches_the_ground() {
    let cases = every_case(true);
    let grounded: Vec<_> = cases
        .iter()
        .filter(|c| c.2.sank > 2.9 || !c.2.flying)
        .map(|c| (c.0, c.1))
        .collect();
    assert!(grounded.is_empty(), "{grounded:?}");
    let worst = cases.iter().map(|c| c.2.sank).fold(f64::MIN, f64::max);
    assert!(worst < 2.0, "sank {worst} m");
}

#[test]
fn a_hexarotor_that_loses_a_rotor_is_underactuated_and_lands() {
    let v = shipped::<6>("tilted-hexarotor");
    let mut failed = [false; 6];
    failed[0] = true;
    let h = FailureHold {
        attitude: UnitQuaternion::identity(),
        noisy: false,
        failed,
    };
    let j = fly_failure(&v, &h);
    assert!(
        j.said
            .iter()
            .any(|s| s.contains("cannot give every wrench")),
        "{:?}",
        j.said
    );
    assert!(
        j.said.iter().any(|s| s.contains("mode Land")),
        "{:?}",
        j.said
    );
    assert!(!j.flying);
}

#[test]
fn double_failures_that_admit_hover_land_near_where_they_failed_floor() {
    use firmware_sim::failure_sweep::{fly_to_landing, hover_possible};
    let v = Vehicle::paper_default();
    let (mut cases, mut bad, mut level) = (0, Vec::<String>::new(), 0);
    let (mut lost, mut untold) = (Vec::<String>::new(), Vec::<String>::new());
    for i in 0..8 {
        for k in i + 1..8 {
            let failed: [bool; 8] = std::array::from_fn(|r| r == i || r == k);
            if !hover_possible(&v, &failed) {
                continue;
            }
            for roll in [0.0, 90.0] {
                let h = FailureHold {
                    attitude: q(roll, 0.0),
                    noisy: false,
                    failed,
                };
                let j = fly_to_landing(&v, &h);
                cases += 1;
                eprintln!(
                    "rotors {} {} at roll {roll}: landed {} {:.3} m away at {:.2} m/s, tilt {:.1}",
                    i + 1,
                    k + 1,
                    j.landed,
                    j.offset,
                    j.touchdown_speed,
                    j.touchdown_tilt
                );
                let what = format!("rotors {} {} at roll {roll}: {j:?}", i + 1, k + 1);
                let told = j
                    .said
                    .iter()
                    .any(|s| s.contains("failsafe (rotor failure)"));
                if told && !(j.landed && j.offset < 20.0) {
                    lost.push(what.clone());
                } else if !told {
                    untold.push(what.clone());
                }
                if !(j.landed && j.offset < 1.0 && j.touchdown_speed < 1.0 && told) {
                    bad.push(what);
                } else if j.touchdown_tilt < 10.0 {
                    level += 1;
                }
            }
        }
    }
    assert!(cases >= 2, "{cases} cases");
    // Never lost: every failure found comes down within 20 m (measured at
    // most 6.6 m). Before the thrust was vectored where no attitude has a
    // margin (`Failover::thrust_axis`), rotors 6+8 level flew 133 m up
    // and 340 m away in 17 s, and 5+6 level landed 34.6 m off.
    assert!(lost.is_empty(), "{lost:#?}");
    // Not found, so not lost either: rotors 4+5 at roll 90 run near zero
    // speed there, and stopping them changes nothing (the hold goes on).
    assert!(untold.len() <= 1, "{untold:#?}");
    // Not yet what the issue asks (every one): a floor, measured 31 of 48
    // landed within 1 m below 1 m/s (32 at FD_ATT_TARGET 0.15, the extra
    // one a sliver pair by luck: rotors 1+2 at roll 90, 0.99 m off,
    // touching down inverted; 28 before the allocation's weights
    // changed with a failure, FD_W_*: 3+5 level, 2+6 and 2+7 at roll
    // 90 now land; 19 before the descent turned only
    // where the turn keeps the margin, `FailoverSettings::descent`; 27
    // before no turn for the band's clearance crossed attitudes without
    // hover; 29 before the descent kept the heading held, which landed 4+6
    // at roll 90 but moved 3+5 level and 2+6 at roll 90 past the bounds:
    // 1.55 m, 1.04 m/s; 0.97 m, 1.83 m/s). The 16 cases of the 8 pairs
    // that leave only a sliver of attitudes crash (1.2-7.1 m/s, at most
    // 6.6 m off: 14.2 m before the failure's weights, FD_W_*); all the
    // others land but 4+5 at roll 90 (not found).
    let good = cases - bad.len();
    assert!(good >= 31, "{good} of {cases} good; the rest: {bad:#?}");
    // Levelled before touchdown as far as the turn keeps the margin (the
    // last metre: FailoverSettings::touchdown): 16 of those 31 touch down
    // within 10 degrees of level (15 of 28 before FD_W_*); the other
    // 15 at 48-100 degrees, where
    // levelling would cross attitudes that do not hover (it did before,
    // 18 of 19 level, and the crossing put 8 others on the ground).
    assert!(
        level >= 16,
        "{level} of {good} good landings within 10 degrees of level"
    );
}

/// While a rotor is failed the allocation flies the failure's weights
/// (the forces in world axes, FD_W_HOR and FD_W_UP, the torques
/// FD_W_TORQUE; a change of either taken at once), and the all-rotor
/// weights again once the rotor is back.
#[test]
fn the_allocation_weights_follow_the_failed_set() {
    use firmware_sim::sweep::take_off;
    use omni_alloc::Weights;
    use omni_control::params::Params;
    use omni_control::Command;
    let v = Vehicle::paper_default();
    let (mut tick, _, sp) = take_off(&v, &q(90.0, 0.0), false, Params::default());
    macro_rules! fly {
        ($ms:expr) => {
            for _ in 0..$ms {
                tick.controller_mut().command(Command::Offboard(sp));
                tick.step(None);
            }
        };
    }
    // The force weights at the attitude aimed at: the diagonal of
    // R^T diag(hor, hor, up) R (its trace 2 hor + up), the body axis
    // nearest the world vertical weighted most.
    macro_rules! check {
        ($hor:expr, $up:expr, $torque:expr) => {{
            let w = *tick.controller().allocator().weights();
            let aim = tick.controller().references().1.attitude;
            let z = aim.inverse_transform_vector(&nalgebra::Vector3::z()).abs();
            let f = w.fixed_rows::<3>(0);
            assert!((f.sum() - (2.0 * $hor + $up)).abs() < 1e-9, "{w:?}");
            assert!(
                f.iter().all(|x| *x >= $hor - 1e-9 && *x <= $up + 1e-9),
                "{w:?}"
            );
            assert_eq!(f.imax(), z.imax(), "{w:?} at {aim:?}");
            assert!(w.fixed_rows::<3>(3).iter().all(|t| *t == $torque), "{w:?}");
        }};
    }
    let all = Weights::new(1.0, 1.0, 10.0, 100.0, 100.0, 100.0);
    assert_eq!(*tick.controller().allocator().weights(), all);
    tick.set_rotor_failed(1, true);
    fly!(500);
    assert!(tick.controller().failed_rotors()[1], "rotor 2 found failed");
    check!(10.0, 20.0, 600.0);
    let fc = tick.controller_mut();
    fc.set_param("FD_W_TORQUE", 900.0).expect("in range");
    fc.set_param("FD_W_UP", 30.0).expect("in range");
    fly!(2);
    check!(10.0, 30.0, 900.0);
    tick.set_rotor_failed(1, false);
    tick.controller_mut().command(Command::RotorRepaired(1));
    fly!(2);
    assert!(!tick.controller().failed_rotors()[1]);
    assert_eq!(*tick.controller().allocator().weights(), all);
}

/// Staying in the air comes before the attitude: the skewed octorotor at
/// roll 135, pitch -60 loses rotor 5. That attitude still hovers with
/// FD_ATT_MARGIN (0.04), so it was kept; the failure's first 0.3 s tumble
/// the vehicle, it sinks, and at a 4 % margin it cannot stop the sink: it
/// reached the ground 3 m down. Sinking SINK_ALT below its reference, it
/// now holds an attitude with FD_ATT_TARGET's margin, says so, and comes
/// back (measured: 1.50 m at the deepest, still and in place at roll 159
/// pitch -43).
#[test]
fn a_vehicle_that_sinks_with_rotors_failed_turns_to_more_lift() {
    let v = shipped::<8>("skewed-octorotor");
    let q = UnitQuaternion::from_euler_angles(135f64.to_radians(), -60f64.to_radians(), 0.0);
    let failed: [bool; 8] = std::array::from_fn(|k| k == 4);
    let j = fly_failure(
        &v,
        &FailureHold {
            attitude: q,
            noisy: false,
            failed,
        },
    );
    eprintln!("{j:?}");
    assert!(j.flying && j.sank < 2.0, "{j:?}");
    assert!(j.said.iter().any(|t| t.starts_with("sinking")), "{j:?}");
    assert!(
        j.said.iter().any(|t| t.starts_with("holding roll")),
        "{j:?}"
    );
    assert!(j.late_rate < 0.01 && j.late_offset < 0.05, "{j:?}");
}
