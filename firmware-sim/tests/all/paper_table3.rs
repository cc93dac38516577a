//! The paper's Table 3 scenario reproduces its self-consistent figures, and
//! scenario files are checked like vehicle files.

use std::path::PathBuf;

use firmware_sim::scenario::{self, Actuation, Row, Scenario};
use omni_model::{FileError, GRAVITY};

fn paper() -> Scenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenarios/paper-table3.toml");
    Scenario::<8>::from_file(&path).expect("the paper scenario loads")
}

/// All rows, and the rows at the end of each stage.
fn fly(s: &Scenario) -> (Vec<Row>, Vec<Row>) {
    let mut rows = Vec::new();
    scenario::run(s, |r| rows.push(*r));
    let mut ends = Vec::new();
    let mut step = 0;
    for stage in &s.stages {
        step += stage.steps;
        let t = step as f64 * s.plant.dt;
        ends.push(
            *rows
                .iter()
                .find(|r| (r.t - t).abs() < 1e-9)
                .expect("stage end logged"),
        );
    }
    (rows, ends)
}

#[test]
fn ideal_wrench_reproduces_the_papers_figures() {
    let s = paper();
    assert_eq!(s.actuation, Actuation::Ideal);
    let (rows, end) = fly(&s);
    // Stage 1: 35 N up for 1 s from rest at 0.25 m: "about 1.2 m".
    let a1 = 35.0 / 3.0 - GRAVITY;
    assert!((end[0].position[2] - (0.25 + 0.5 * a1)).abs() < 1e-9);
    assert!(
        (end[0].position[2] - 1.18).abs() < 0.005,
        "{}",
        end[0].position[2]
    );
    // Stage 2: +5 N along x: p_x = 0.833 m, u = 1.667 m/s.
    assert!((end[1].position[0] - 5.0 / 6.0).abs() < 1e-9);
    assert!((end[1].velocity[0] - 5.0 / 3.0).abs() < 1e-9);
    // Stage 3: -5 N brakes x back to rest.
    assert!(end[2].velocity[0].abs() < 1e-9);
    // Stage 4: 5 N m about x: roll 3.125 rad, roll rate 6.25 rad/s.
    assert!((end[3].rpy[0] - 3.125).abs() < 1e-9, "{}", end[3].rpy[0]);
    assert!((end[3].rates[0] - 6.25).abs() < 1e-9);
    // Stage 5: -2.5 N m: roll 3.125 + 6.25 - 1.5625 = 7.8125 rad, unwrapped.
    assert!((end[4].rpy[0] - 7.8125).abs() < 1e-9, "{}", end[4].rpy[0]);
    assert!((end[4].rates[0] - 3.125).abs() < 1e-9);
    // No coupling: pitch, yaw and their rates stay zero throughout; y stays
    // zero while the body is level (stages 1-3).
    for r in &rows {
        assert!(
            r.rpy[1].abs() < 1e-9 && r.rpy[2].abs() < 1e-9,
            "t={} {:?}",
            r.t,
            r.rpy
        );
        assert!(r.rates[1].abs() < 1e-9 && r.rates[2].abs() < 1e-9);
        if r.t <= 3.0 + 1e-9 {
            assert!(r.position[1].abs() < 1e-9 && r.rpy[0].abs() < 1e-12);
        }
    }
    // The vehicle never touched the ground after lift-off.
    assert!(rows.iter().skip(1).all(|r| r.position[2] > 0.25));
    // Rotor columns: the Eq. 13 thrusts, signs as Table 4's lifting column.
    let lift = [1.0, -1.0, -1.0, 1.0, 1.0, -1.0, -1.0, 1.0];
    for (f, sign) in rows[1].thrust.iter().zip(lift) {
        assert_eq!(f.signum(), sign);
    }
}

#[test]
fn through_the_rotors_the_figures_hold_within_the_motor_lag() {
    let mut s = paper();
    s.actuation = Actuation::Rotors;
    let (rows, end) = fly(&s);
    let (_, ideal) = fly(&paper());
    let report: Vec<String> = end
        .iter()
        .zip(&ideal)
        .map(|(r, i)| {
            format!(
                "z {:.3}/{:.3} x {:.3}/{:.3} roll {:.3}/{:.3}",
                r.position[2], i.position[2], r.position[0], i.position[0], r.rpy[0], i.rpy[0]
            )
        })
        .collect();
    println!("rotors/ideal at stage ends: {report:#?}");
    // A first-order lag of tau on the wrench acts, after a time T >> tau, as
    // a delay of tau: a rate deficit of a * tau, a position (or angle)
    // deficit of a * tau * T against the ideal (T = 1 s here).
    let tau = s.vehicle.spec().motor_time_constant;
    assert!((end[1].position[0] - (5.0 / 6.0 - 5.0 / 3.0 * tau)).abs() < 0.005);
    assert!((end[1].velocity[0] - 5.0 / 3.0 * (1.0 - tau)).abs() < 0.005);
    assert!((end[3].rpy[0] - (3.125 - 6.25 * tau)).abs() < 0.01);
    assert!((end[3].rates[0] - 6.25 * (1.0 - tau)).abs() < 0.01);
    // Spinning up from rest (thrust ~ speed^2) costs more than tau: the
    // vehicle rests on the ground until the thrust passes its weight.
    assert!(end[0].position[2] < ideal[0].position[2]);
    assert!(end[0].position[2] > ideal[0].position[2] - 0.15);
    // Open loop, pitch and yaw still stay small, but not zero as in the
    // ideal model: while the body rolls, the unequal rotor speeds leave a net
    // rotor angular momentum (gyroscopic torque), the speeds change (reaction
    // torque), and the drag arm varies with speed where Y is linearised.
    let worst = rows
        .iter()
        .filter(|r| r.t <= 4.0)
        .map(|r| r.rpy[1].abs().max(r.rpy[2].abs()))
        .fold(0.0, f64::max);
    println!("largest pitch or yaw over stages 1-4: {worst:.4} rad");
    assert!(worst < 0.05 && worst > 1e-4, "{worst}");
    // The rotor columns are real: 0.99 s into stage 1 (50 time constants)
    // the thrusts are the allocation of the stage's wrench.
    let scenario::StageKind::Wrench(w) = s.stages[0].kind else {
        panic!("the paper's stages are wrenches");
    };
    let allocated = s.vehicle.pseudo_inverse() * w;
    let late = rows.iter().find(|r| (r.t - 0.99).abs() < 1e-9).unwrap();
    for k in 0..8 {
        assert!((late.thrust[k] - allocated[k]).abs() < 1e-6, "rotor {k}");
    }
}

#[test]
fn events_start_disturbances_and_fail_rotors() {
    let src = r#"
        frame = "ned"
        wrench_actuation = "ideal"
        [initial]
        position = [0.0, 0.0, -10.0]
        [[stages]]
        duration = 2.0
        wrench = { force = [0.0, 0.0, -29.41995], torque = [0.0, 0.0, 0.0] }
        [[events]]
        t = 0.5
        disturbance = { frame = "world", force = [0.0, 3.0, 0.0] }
        [[events]]
        t = 1.5
        disturbance = { frame = "world", force = [0.0, 0.0, 0.0] }
    "#;
    let s = Scenario::<8>::from_toml(src, "inline", None).unwrap();
    let (rows, _) = fly(&s);
    let at = |t: f64| rows.iter().find(|r| (r.t - t).abs() < 1e-9).unwrap();
    // Hover force mg cancels gravity; 3 N east from 0.5 s to 1.5 s on 3 kg.
    assert!(at(0.5).position[1].abs() < 1e-12);
    assert!((at(1.5).position[1] - 0.5).abs() < 1e-9);
    assert!((at(2.0).position[1] - 1.0).abs() < 1e-9, "coasts at 1 m/s");
    assert!((at(2.0).position[2] + 10.0).abs() < 1e-6);

    let src = r#"
        [initial]
        position = [0.0, 0.0, -10.0]
        [[stages]]
        duration = 0.5
        wrench = { force = [0.0, 0.0, -29.41995] }
        [[events]]
        t = 0.1
        rotor_failure = 3
    "#;
    let s = Scenario::<8>::from_toml(src, "inline", None).unwrap();
    let (rows, _) = fly(&s);
    let last = rows.last().unwrap();
    assert!(
        last.rpm[2].abs() < 1.0,
        "failed rotor stopped: {}",
        last.rpm[2]
    );
    assert!(last.rpm[0].abs() > 20_000.0);
}

fn refused(src: &str) -> (String, Option<usize>, String) {
    match Scenario::<8>::from_toml(src, "bad.toml", None) {
        Err(FileError::Field {
            field,
            line,
            message,
            ..
        }) => (field, line, message),
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("accepted"),
    }
}

#[test]
fn bad_scenarios_are_refused_with_field_and_line() {
    let stage = "[[stages]]\nduration = 1.0\nwrench = { force = [0.0, 0.0, 30.0] }\n";
    let (f, l, m) = refused(&format!(
        "dt = 0.001\n{stage}[[stages]]\nduration = 0.0005\nwrench = {{}}\n"
    ));
    assert_eq!((f.as_str(), l), ("stages[1].duration", Some(6)), "{m}");
    let (f, _, m) = refused("[[stages]]\nduration = 1.0\n");
    assert_eq!(f, "stages[0]");
    assert!(m.contains("wrench"), "{m}");
    let (f, l, _) = refused(&format!("{stage}[[events]]\nt = 0.5\nrotor_failure = 9\n"));
    assert_eq!((f.as_str(), l), ("events[0].rotor_failure", Some(6)));
    let (f, _, m) = refused(&format!(
        "{stage}[[events]]\nt = 0.5\nrotor_failure = 1\nrotor_repair = 1\n"
    ));
    assert_eq!(f, "events[0]");
    assert!(m.contains("exactly one"), "{m}");
    let (f, l, m) = refused(&format!(
        "frame = \"zup\"\n[initial]\nposition = [0.0, 0.0, 0.1]\n{stage}"
    ));
    assert_eq!((f.as_str(), l), ("initial.position", Some(3)));
    assert!(m.contains("below the ground"), "{m}");
    let (f, l, m) = refused(&format!("{stage}wrench_actuation = \"magic\"\n"));
    assert_eq!(l, Some(4), "{f}: {m}");
    let (f, l, m) = refused(&format!("{stage}[vehicle_overrides]\nmass = -1.0\n"));
    assert_eq!((f.as_str(), l), ("vehicle_overrides.mass", Some(5)), "{m}");
    let (f, l, m) = refused("[[stages]]\nduration = 1.0\nwrench = { force = [0.0, nan, 1.0] }\n");
    assert_eq!(
        (f.as_str(), l),
        ("stages[0].wrench.force[1]", Some(3)),
        "{m}"
    );
}
