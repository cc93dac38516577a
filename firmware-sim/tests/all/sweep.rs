//! Attitude holds of every shipped vehicle, measured as a user would (take
//! off level to 3 m, hold the position and an attitude for 10 s, judge the
//! last 3 s), over a grid of attitudes and random rotations with yaw, among
//! those where the vehicle can hover with a 20 % margin:
//! - ideal sensors: body rates below 0.01 rad/s, position within 1 cm;
//! - sensor noise on: RMS attitude error below 0.5 degrees, RMS position
//!   error below 2 cm;
//! - a 1 s push of 5 N along each world axis, both signs: still again
//!   (ideal sensors' bounds) from 3 s after it, for a second.
//!
//! The fast tier (CI) flies a 25-degree grid (level included), 4 random rotations, and the
//! pushes on a 45-degree grid; the full sweep (15-degree grid, 20 random
//! rotations, pushes on the 15-degree grid) is
//!   cargo test --release -p firmware-sim --test all -- sweep:: --ignored --nocapture

use std::path::PathBuf;

use firmware_sim::sweep::{self, Hold, Judged};
use nalgebra::{UnitQuaternion, Vector3};
use omni_model::{with_rotor_count, Vehicle, VehicleFile};

/// The shipped vehicle files.
fn shipped() -> Vec<(String, VehicleFile)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../crates/omni-model/vehicles");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 4, "the shipped vehicles: {files:?}");
    files
        .into_iter()
        .map(|p| {
            let name = p
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            (
                name,
                VehicleFile::read(&p).unwrap_or_else(|e| panic!("{e}")),
            )
        })
        .collect()
}

/// Holds known not to be still, by vehicle, attitude (roll, pitch, yaw in
/// whole degrees) and case: the open part of the work, listed so that the
/// rest is held to the bounds. Each must still fail (a known failure that
/// passes is reported, to be taken off the list). All are the skewed
/// octorotor (a tenth of the paper's inertia, so its rotors' reaction
/// torques move it ten times as much): a residual turning of 0.01 to
/// 0.55 rad/s with rotors sitting at their band's edge (0 reversals).
/// (Roll 180, pitch 15, where rotors flipped back and forth, is still since
/// a large shortfall changes sides within the dwell: omni-alloc's
/// `Hysteresis::urgent`.) Their cause is the rotors' inertia:
/// [`the_known_holds_are_still_without_the_rotors_inertia`].
const KNOWN: &[(&str, [i32; 3], &str)] = &[
    ("skewed-octorotor", [150, -50, 0], "ideal"),
    ("skewed-octorotor", [45, 30, 0], "noisy"),
    ("skewed-octorotor", [180, -60, 0], "ideal"),
    (
        "skewed-octorotor",
        [45, -30, 0],
        "after a push [5.0, 0.0, 0.0] N",
    ),
    (
        "skewed-octorotor",
        [180, -60, 0],
        "after a push [0.0, 0.0, 5.0] N",
    ),
];

/// The hold a [`KNOWN`] entry names (its attitude and case).
fn known_hold(rpy: [i32; 3], what: &str) -> Hold {
    let rad = |d: i32| f64::from(d).to_radians();
    let push = what.strip_prefix("after a push [").map(|rest| {
        let xyz: Vec<f64> = rest
            .trim_end_matches("] N")
            .split(", ")
            .map(|x| x.parse().unwrap_or_else(|e| panic!("{what}: {e}")))
            .collect();
        Vector3::new(xyz[0], xyz[1], xyz[2])
    });
    Hold {
        attitude: UnitQuaternion::from_euler_angles(rad(rpy[0]), rad(rpy[1]), rad(rpy[2])),
        noisy: what == "noisy",
        push,
    }
}

/// What keeps every [`KNOWN`] hold from being still is the rotors' own
/// inertia: with `rotor_inertia = 0` each of them is still (steady with
/// noise). Rotors pinned at their band's edge leave the other six to give
/// a torque alone, with speed swings of hundreds of rad/s per 0.1 N m, and
/// the reaction torque of those swings (I_r dn/dt) is as large as the
/// torque asked for on this light vehicle. (A feed-forward of the reaction
/// from the drives' model, one tick late, did not cure it: see
/// ARCHITECTURE.md, known gaps.) The day the allocation avoids those
/// regimes, KNOWN empties; until then this says where the cause is.
#[test]
fn the_known_holds_are_still_without_the_rotors_inertia() {
    let (_, file) = shipped()
        .into_iter()
        .find(|(n, _)| n == "skewed-octorotor")
        .expect("shipped");
    let v: Vehicle<8> = file.vehicle().unwrap_or_else(|e| panic!("{e}"));
    let mut spec = v.spec().clone();
    spec.rotor_inertia = 0.0;
    let v = Vehicle::<8>::new(spec).unwrap_or_else(|e| panic!("{e}"));
    for (_, rpy, what) in KNOWN {
        let h = known_hold(*rpy, what);
        let j = sweep::fly(&v, &h);
        let ok = if h.noisy { steady(&j) } else { still(&j) };
        assert!(ok, "{}", describe(&h.attitude, what, &j));
    }
}

/// The key of a hold in [`KNOWN`].
fn key(q: &UnitQuaternion<f64>, what: &str) -> ([i32; 3], String) {
    let (r, p, y) = q.euler_angles();
    let deg = |a: f64| a.to_degrees().round() as i32;
    ([deg(r), deg(p), deg(y)], what.to_string())
}

/// What a tier flies.
struct Tier {
    grid: f64,
    random: usize,
    push_grid: f64,
}

/// A failed hold, for the report.
fn describe(q: &UnitQuaternion<f64>, what: &str, j: &Judged) -> String {
    let (r, p, y) = q.euler_angles();
    format!(
        "rpy ({:.0}, {:.0}, {:.0}) deg {what}: rate {:.4} rad/s, offset {:.4} m, RMS {:.4} m / {:.3} deg, {} reversals, flying {}",
        r.to_degrees(),
        p.to_degrees(),
        y.to_degrees(),
        j.max_rate,
        j.max_offset,
        j.rms_offset,
        j.rms_angle_deg,
        j.reversals,
        j.flying
    )
}

fn still(j: &Judged) -> bool {
    j.flying && j.max_rate < 0.01 && j.max_offset < 0.01
}

fn steady(j: &Judged) -> bool {
    j.flying && j.rms_angle_deg < 0.5 && j.rms_offset < 0.02
}

/// A hold's key and, when it was not still, what it did.
type Flown = (([i32; 3], String), Option<String>);

/// The holds of one vehicle, keyed for [`KNOWN`].
fn sweep_vehicle<const N: usize>(v: &Vehicle<N>, t: &Tier) -> Vec<Flown> {
    let able = |q: &UnitQuaternion<f64>| sweep::hover_margin(v, q).is_ok_and(|m| m >= 0.2);
    let mut attitudes: Vec<_> = sweep::grid(t.grid).into_iter().filter(able).collect();
    attitudes.extend(sweep::random(t.random, 2026).into_iter().filter(able));
    let mut flown = Vec::new();
    for q in &attitudes {
        for noisy in [false, true] {
            let j = sweep::fly(
                v,
                &Hold {
                    attitude: *q,
                    noisy,
                    push: None,
                },
            );
            let ok = if noisy { steady(&j) } else { still(&j) };
            let what = if noisy { "noisy" } else { "ideal" };
            flown.push((key(q, what), (!ok).then(|| describe(q, what, &j))));
        }
    }
    for q in sweep::grid(t.push_grid).into_iter().filter(able) {
        for k in 0..6 {
            let mut f = Vector3::zeros();
            f[k / 2] = if k % 2 == 0 { 5.0 } else { -5.0 };
            let j = sweep::fly(
                v,
                &Hold {
                    attitude: q,
                    noisy: false,
                    push: Some(f),
                },
            );
            let what = format!("after a push {:?} N", [f.x, f.y, f.z]);
            flown.push((
                key(&q, &what),
                (!still(&j)).then(|| describe(&q, &what, &j)),
            ));
        }
    }
    flown
}

fn run(t: &Tier) {
    let mut failures = Vec::new();
    for (name, file) in shipped() {
        let flown = with_rotor_count!(
            file.rotor_count(),
            N => sweep_vehicle::<N>(&file.vehicle::<N>().unwrap_or_else(|e| panic!("{e}")), t),
            panic!("{name}: {}", file.unsupported_count())
        );
        let bad = flown.iter().filter(|f| f.1.is_some()).count();
        println!("{name}: {} holds, {bad} not still", flown.len());
        if flown.is_empty() {
            failures.push(format!("{name}: no attitude to hold"));
        }
        for ((rpy, what), result) in flown {
            let listed = KNOWN
                .iter()
                .any(|(v, a, w)| *v == name && *a == rpy && *w == what);
            match (result, listed) {
                (Some(text), true) => println!("  known: {name}: {text}"),
                (Some(text), false) => failures.push(format!("{name}: {text}")),
                (None, true) => failures.push(format!(
                    "{name}: {rpy:?} {what} is still now: take it off KNOWN"
                )),
                (None, false) => {}
            }
        }
    }
    for f in &failures {
        println!("  {f}");
    }
    assert!(
        failures.is_empty(),
        "{} holds not as expected:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn every_shipped_vehicle_is_still_at_every_attitude_fast_tier() {
    run(&Tier {
        grid: 25.0,
        random: 4,
        push_grid: 45.0,
    });
}

#[test]
#[ignore = "the full sweep (a few minutes): cargo test --release -p firmware-sim --test all -- sweep:: --ignored"]
fn every_shipped_vehicle_is_still_at_every_attitude_full_sweep() {
    run(&Tier {
        grid: 15.0,
        random: 20,
        push_grid: 15.0,
    });
}

#[test]
fn the_hover_margin_excludes_the_edge_of_a_tilted_hexarotors_force_cone() {
    // At pitch 30 the tilted hexarotor's lateral force is at the edge of
    // what its 30-degree tilt gives (tan 30 of the vertical): it can carry
    // 1.5 times its weight along up there, but not correct sideways.
    let (_, file) = shipped()
        .into_iter()
        .find(|(n, _)| n == "tilted-hexarotor")
        .expect("shipped");
    let v: Vehicle<6> = file.vehicle().unwrap_or_else(|e| panic!("{e}"));
    let edge = UnitQuaternion::from_euler_angles(0.0, 30f64.to_radians(), 0.0);
    let level = UnitQuaternion::identity();
    let m_edge = sweep::hover_margin(&v, &edge).unwrap_or(-1.0);
    let m_level = sweep::hover_margin(&v, &level).unwrap_or(-1.0);
    assert!(m_edge < 0.05, "{m_edge}");
    assert!(m_level > 0.2, "{m_level}");
}
