//! Closed-loop scenarios (scenarios/*.toml) flown through sensors, estimate,
//! commander, pose PID and the QP allocator on the default vehicle; all
//! figures in simulation time, with sensor noise off and on.

use std::path::PathBuf;

use firmware_sim::scenario::{self, EventKind, Outcome, Row, Scenario};
use omni_control::{LandedState, Mode};
use omni_model::{EscSpec, Vehicle};
use omni_plant::sensors::SensorConfig;

fn load(name: &str) -> Scenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../scenarios/{name}.toml"));
    Scenario::<8>::from_file(&path).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn noisy(mut s: Scenario) -> Scenario {
    s.sensors = SensorConfig::noisy();
    s
}

fn fly(s: &Scenario) -> (Vec<Row>, Outcome) {
    let mut rows = Vec::new();
    let out = scenario::run(s, |r| rows.push(*r));
    (rows, out)
}

/// The scenario with drives that hold any speed and reverse at once.
fn ideal_esc(mut s: Scenario) -> Scenario {
    let mut spec = s.vehicle.spec().clone();
    spec.esc = EscSpec {
        band: 0.0,
        reversal_delay: 0.0,
    };
    s.vehicle = Vehicle::new(spec).unwrap_or_else(|e| panic!("{e}"));
    s
}

fn dist(r: &Row, p: [f64; 3]) -> f64 {
    ((r.position[0] - p[0]).powi(2)
        + (r.position[1] - p[1]).powi(2)
        + (r.position[2] - p[2]).powi(2))
    .sqrt()
}

fn between(rows: &[Row], a: f64, b: f64) -> impl Iterator<Item = &Row> {
    rows.iter()
        .filter(move |r| r.t >= a - 1e-9 && r.t <= b + 1e-9)
}

fn max_tilt_deg(rows: &[Row], a: f64, b: f64) -> f64 {
    between(rows, a, b)
        .map(|r| r.rpy.iter().fold(0.0f64, |m, v| m.max(v.abs())))
        .fold(0.0, f64::max)
        .to_degrees()
}

const HOVER: [f64; 3] = [0.0, 0.0, -2.25];

#[test]
fn takeoff_to_2_m_and_hover_within_1_cm() {
    for (label, s, tol) in [
        ("ideal", load("takeoff-hover"), 0.01),
        ("noisy", noisy(load("takeoff-hover")), 0.03),
    ] {
        let (rows, out) = fly(&s);
        let worst = between(&rows, 6.0, 10.5)
            .map(|r| dist(r, HOVER))
            .fold(0.0, f64::max);
        println!("{label}: hover error after settling {worst:.4} m");
        assert!(worst < tol, "{label}: {worst}");
        assert!(out.tick.controller().armed());
        assert_eq!(out.tick.controller().landed_state(), LandedState::InAir);
    }
}

/// (overshoot fraction, 2 % settling time, largest attitude angle in deg).
fn step(rows: &[Row], t0: f64, axis: usize, from: f64, to: f64) -> (f64, f64, f64) {
    let d = to - from;
    let seg: Vec<&Row> = between(rows, t0, t0 + 5.0).collect();
    let peak = seg
        .iter()
        .map(|r| (r.position[axis] - from) / d)
        .fold(f64::MIN, f64::max);
    let settle = seg
        .iter()
        .filter(|r| (r.position[axis] - to).abs() > 0.02 * d.abs())
        .map(|r| r.t - t0)
        .fold(0.0, f64::max);
    (peak - 1.0, settle, max_tilt_deg(rows, t0, t0 + 5.0))
}

#[test]
fn one_metre_steps_overshoot_under_10_percent_and_settle_under_3_s() {
    for (label, s) in [("ideal", load("steps")), ("noisy", noisy(load("steps")))] {
        let (rows, _) = fly(&s);
        for (t0, axis, from, to) in [
            (5.0, 0, 0.0, 1.0),
            (10.0, 1, 0.0, 1.0),
            (15.0, 2, -2.25, -3.25),
        ] {
            let (over, settle, tilt) = step(&rows, t0, axis, from, to);
            println!("{label} axis {axis}: overshoot {:.2} %, settle {settle:.3} s, attitude {tilt:.4} deg", over * 100.0);
            assert!(over < 0.10, "{label} axis {axis}: overshoot {over}");
            assert!(settle < 3.0, "{label} axis {axis}: settle {settle}");
            assert!(tilt < 0.5, "{label} axis {axis}: attitude moved {tilt} deg");
        }
    }
}

#[test]
fn attitude_steps_while_holding_position() {
    // The target of each 4-s stage (roll, pitch, yaw in degrees); over the
    // last second of each stage the attitude must stay within a tolerance of
    // it (compared as rotations, so Euler wrapping does not matter).
    let targets = [
        (9.0, [90.0, 0.0, 0.0]),
        (13.0, [0.0, 45.0, 180.0]),
        (17.0, [180.0, 0.0, 0.0]),
        (21.0, [0.0, 0.0, 0.0]),
    ];
    let q = |rpy: [f64; 3]| nalgebra::UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]);
    // With the drives' band and reversal delay (the default), a turn that
    // reverses rotors loses their thrust for a reversal each (measured:
    // 13 cm ideal, 15 cm noisy); drives that reverse at once keep within
    // a centimetre. Turns follow OFFBOARD's 3 rad/s^2 (REF_MAN_ANGACC):
    // over a 4-s stage's last second the 150-degree turn to pitch 45, yaw
    // 180 is within 0.17 degrees, the 180-degree one to level within 0.34
    // (measured; 0.1 at the auto modes' 8 rad/s^2).
    for (label, s, pos_tol, att_tol) in [
        ("ideal", load("attitude-steps"), 0.20, 0.5),
        ("noisy", noisy(load("attitude-steps")), 0.20, 1.0),
        (
            "ideal, ideal ESC",
            ideal_esc(load("attitude-steps")),
            0.01,
            0.5,
        ),
    ] {
        let (rows, _) = fly(&s);
        let worst = between(&rows, 5.0, 21.0)
            .map(|r| dist(r, HOVER))
            .fold(0.0, f64::max);
        println!("{label}: largest position error while turning {worst:.4} m");
        assert!(worst < pos_tol, "{label}: {worst}");
        for (t, rpy) in targets {
            let target = q(rpy.map(f64::to_radians));
            let off = between(&rows, t - 1.0, t)
                .map(|r| q(r.rpy).angle_to(&target).to_degrees())
                .fold(0.0, f64::max);
            println!("{label}: attitude within {off:.4} deg of {rpy:?} over the last second");
            assert!(off < att_tol, "{label} t={t}: {off} deg from {rpy:?}");
        }
    }
}

#[test]
fn ten_newton_disturbance_is_rejected() {
    for (label, s) in [
        ("ideal", load("disturbance")),
        ("noisy", noisy(load("disturbance"))),
    ] {
        let (rows, _) = fly(&s);
        let on = between(&rows, 6.0, 12.0)
            .map(|r| dist(r, HOVER))
            .fold(0.0, f64::max);
        let off = between(&rows, 12.0, 18.0)
            .map(|r| dist(r, HOVER))
            .fold(0.0, f64::max);
        let end = between(&rows, 16.0, 18.0)
            .map(|r| dist(r, HOVER))
            .fold(0.0, f64::max);
        let tilt = max_tilt_deg(&rows, 6.0, 18.0);
        println!("{label}: deviation on {on:.4} m, off {off:.4} m, at the end {end:.4} m, attitude {tilt:.4} deg");
        assert!(on < 0.10 && off < 0.10, "{label}");
        assert!(end < 0.02, "{label}: recovered {end}");
        assert!(tilt < 0.5, "{label}: attitude {tilt}");
    }
}

#[test]
fn any_single_rotor_failing_in_hover_is_survived() {
    for (rotor, noise) in (0..8).map(|r| (r, false)).chain([(2, true), (5, true)]) {
        let mut s = load("rotor-failure");
        if noise {
            s = noisy(s);
        }
        for e in &mut s.events {
            e.kind = EventKind::RotorFailure(rotor);
        }
        let (rows, out) = fly(&s);
        let worst = between(&rows, 5.0, 15.0)
            .map(|r| dist(r, HOVER))
            .fold(0.0, f64::max);
        let end = dist(rows.last().unwrap(), HOVER);
        println!(
            "rotor {}: largest deviation {worst:.4} m, at the end {end:.5} m",
            rotor + 1
        );
        assert!(worst < 0.5, "rotor {}: {worst}", rotor + 1);
        assert!(end < if noise { 0.03 } else { 0.01 });
        let found: Vec<usize> = (0..8)
            .filter(|&i| out.tick.controller().failed_rotors()[i])
            .collect();
        assert_eq!(found, vec![rotor], "the controller found the failed rotor");
        assert!(out
            .events
            .iter()
            .any(|(_, e)| e.contains(&format!("rotor {} failed", rotor + 1))));
    }
}

#[test]
fn take_off_hold_land_and_disarm() {
    take_off_hold_land_and_disarm_with(load("takeoff-land"));
    take_off_hold_land_and_disarm_with(noisy(load("takeoff-land")));
}

fn take_off_hold_land_and_disarm_with(s: Scenario) {
    let (rows, out) = fly(&s);
    let top = rows.iter().map(|r| -r.position[2]).fold(0.0, f64::max);
    assert!((top - 2.25).abs() < 0.05, "climbed to {top}");
    let last = rows.last().unwrap();
    assert!((last.position[2] + 0.25).abs() < 1e-9, "on the ground");
    assert!(last.rpm.iter().all(|n| n.abs() < 1.0), "rotors stopped");
    assert!(!out.tick.controller().armed());
    assert_eq!(out.tick.controller().landed_state(), LandedState::OnGround);
    let texts: Vec<&str> = out.events.iter().map(|(_, e)| e.as_str()).collect();
    for want in [
        "armed",
        "takeoff complete",
        "mode Land",
        "landed",
        "disarmed after landing",
    ] {
        assert!(texts.contains(&want), "{want} in {texts:?}");
    }
    let land_t = out.events.iter().find(|(_, e)| e == "landed").unwrap().0;
    assert!(land_t < 18.0);
    // Sitting on the ground while touchdown is confirmed, the rotors must not
    // push it into the ground: no rotor near its limit (35,000 rpm) then.
    let down_t = rows
        .iter()
        .find(|r| r.t > 9.5 && (r.position[2] + 0.25).abs() < 1e-9)
        .unwrap()
        .t;
    let worst = between(&rows, down_t, land_t)
        .flat_map(|r| r.rpm.iter().map(|n| n.abs()))
        .fold(0.0, f64::max);
    println!("touchdown at {down_t:.2} s, landed at {land_t:.2} s, fastest rotor meanwhile {worst:.0} rpm");
    assert!(worst < 25_000.0, "{worst} rpm");
}

#[test]
fn offboard_loss_holds_then_lands() {
    let src = r#"
        [[stages]]
        duration = 6.0
        setpoint = { position = [0.0, 0.0, -2.25] }
        [[stages]]
        duration = 14.0
        command = "wait"
    "#;
    let s = Scenario::<8>::from_toml(src, "inline", None).unwrap();
    let (rows, out) = fly(&s);
    let texts: Vec<&(f64, String)> = out.events.iter().collect();
    let at = |what: &str| {
        texts
            .iter()
            .find(|(_, e)| e.contains(what))
            .map(|(t, _)| *t)
    };
    let lost = at("offboard setpoints lost").expect("failsafe");
    assert!(
        (lost - 6.5).abs() < 0.01,
        "after COM_OF_LOSS_T = 0.5 s: {lost}"
    );
    let land = at("offboard still lost, landing").expect("then land");
    assert!(
        (land - lost - 5.0).abs() < 0.01,
        "after COM_OBL_HOLD_T = 5 s"
    );
    // Held position while waiting, then landed and disarmed.
    assert!(between(&rows, 6.5, land).all(|r| dist(r, HOVER) < 0.01));
    assert!(!out.tick.controller().armed());
    // After the landing the disarmed vehicle rests in POSCTL (hold).
    assert_eq!(out.tick.controller().mode(), Mode::Hold);
}

#[test]
fn arming_is_refused_when_the_vehicle_cannot_hover() {
    let mut s = load("takeoff-land");
    let mut spec = s.vehicle.spec().clone();
    for r in &mut spec.rotors {
        r.propeller = omni_model::propeller::apc_models()[0].clone();
    }
    s.vehicle = omni_model::Vehicle::<8>::new(spec).unwrap();
    let (rows, out) = fly(&s);
    assert!(!out.tick.controller().armed());
    assert!(
        rows.iter().all(|r| (r.position[2] + 0.25).abs() < 1e-12),
        "never left the ground"
    );
    let refused = out
        .events
        .iter()
        .find(|(_, e)| e.contains("arming refused"))
        .expect("refusal");
    assert!(
        refused.1.contains("cannot hover") && refused.1.contains("23000 rpm"),
        "{}",
        refused.1
    );
}

#[test]
fn the_same_scenario_flies_bit_identically_twice() {
    // Noise on: the seeded generator too must repeat exactly.
    let s = noisy(load("attitude-steps"));
    let (a, _) = fly(&s);
    let (b, _) = fly(&s);
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.csv(), y.csv(), "t = {}", x.t);
    }
}

#[test]
fn sim_drains_the_battery_by_the_rotors_power() {
    let s = load("takeoff-hover");
    let (rows, out) = fly(&s);
    // The shaft energy of the flight from the logged rotor speeds (rows
    // every 10 ms), and the charge it takes from a 4S pack through 85 %
    // efficient drives at between its loaded and full voltage.
    let energy: f64 = rows
        .windows(2)
        .map(|w| {
            let speeds = omni_model::RotorVector::from(w[1].rpm) * omni_model::RPM;
            s.vehicle.power(&speeds) * (w[1].t - w[0].t)
        })
        .sum();
    let used = out.tick.battery().used_mah;
    let (low, high) = (energy / (0.85 * 16.8) / 3.6, energy / (0.85 * 15.5) / 3.6);
    println!(
        "shaft energy {energy:.0} J; charge used {used:.2} mAh (expected {low:.2}..{high:.2})"
    );
    assert!(energy > 1000.0, "{energy}");
    assert!((low..high).contains(&used), "{used} mAh");
}

#[test]
fn a_wait_stage_is_not_a_sign_of_a_live_ground_link() {
    let waits = "[[stages]]\nduration = 1.0\ncommand = \"wait\"\n".repeat(10);
    let src = format!(
        "[params]\nNAV_DLL_ACT = 3\nCOM_DL_LOSS_T = 3.0\n\
         [[stages]]\nduration = 0.5\ncommand = \"arm\"\n\
         [[stages]]\nduration = 1.0\ncommand = \"takeoff\"\naltitude = 2.0\n{waits}"
    );
    let s = Scenario::<8>::from_toml(&src, "wait", None).unwrap();
    let (_, out) = fly(&s);
    let lost = out
        .events
        .iter()
        .find(|(_, e)| e == "failsafe: ground link lost")
        .map(|(t, _)| *t);
    println!("{:?}", out.events);
    // Silent since arming at 0 s: lost after COM_DL_LOSS_T, though wait
    // stages began at 1.5, 2.5, ... s; then NAV_DLL_ACT 3 lands it.
    assert!(lost.is_some_and(|t| (3.0..3.01).contains(&t)), "{lost:?}");
    assert!(out
        .events
        .iter()
        .any(|(_, e)| e == "failsafe (link loss): Land"));
    assert!(!out.tick.controller().armed(), "landed and disarmed");
}

fn load_n<const N: usize>(name: &str) -> Scenario<N> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../scenarios/{name}.toml"));
    Scenario::<N>::from_file(&path).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn fly_n<const N: usize>(s: &Scenario<N>) -> Vec<Row<N>> {
    let mut rows = Vec::new();
    scenario::run(s, |r| rows.push(*r));
    rows
}

#[test]
fn arming_at_rest_in_the_air_holds_where_it_starts() {
    for (label, s) in [
        ("ideal", load("air-start")),
        ("noisy", noisy(load("air-start"))),
    ] {
        let rows = fly_n(&s);
        let start = [0.0, 0.0, -3.0];
        let worst = rows.iter().map(|r| dist(r, start)).fold(0.0, f64::max);
        let end = rows.last().map_or(f64::NAN, |r| dist(r, start));
        println!("{label}: largest drop from the start {worst:.4} m, at the end {end:.4} m");
        // The free-fall detector needs LNDMC_FFALL_TTRI (0.05 s, 1.2 cm of
        // fall), then the rotors spin up from standstill (20 ms lag) while
        // it falls on: 6.6 cm measured; then the position loop brings it back.
        assert!(worst < 0.10, "{label}: {worst}");
        assert!(end < 0.01, "{label}: {end}");
    }
}

#[test]
fn a_mid_air_disarm_and_rearm_catches_the_vehicle_as_on_the_ground() {
    use omni_control::Command;
    use omni_sim::Tick;
    let v = Vehicle::paper_default();
    let initial = omni_plant::State::resting(&v);
    let params = omni_control::params::Params::default();
    let mut tick = Tick::new(
        &v,
        Default::default(),
        initial,
        SensorConfig::default(),
        params,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let fc = tick.controller_mut();
    fc.command(Command::Arm { force: false });
    fc.command(Command::Takeoff {
        altitude: Some(3.0),
    });
    for _ in 0..8000 {
        tick.step(None);
    }
    let z0 = tick.plant().state().position.z;
    assert!((z0 + 3.0 + 0.25).abs() < 0.05, "took off to {z0}");
    tick.controller_mut()
        .command(Command::Disarm { force: true });
    for _ in 0..200 {
        tick.step(None);
    }
    assert!(!tick.controller().armed());
    let fell = tick.plant().state().position.z - z0;
    assert!(fell > 0.15, "falling for 0.2 s: {fell} m");
    // Re-armed in free fall (forced: it is moving): in the air at once,
    // holding where the estimate is, and it catches itself.
    tick.controller_mut().command(Command::Arm { force: true });
    let mut lowest = f64::MIN;
    for _ in 0..6000 {
        tick.step(None);
        lowest = lowest.max(tick.plant().state().position.z);
    }
    let s = tick.plant().state();
    println!(
        "caught {:.3} m below the disarm, ends at z {:.3} m, speed {:.4} m/s",
        lowest - z0,
        s.position.z,
        s.velocity.norm()
    );
    assert!(tick.controller().armed());
    assert_eq!(tick.controller().landed_state(), LandedState::InAir);
    // 0.2 s of free fall (0.2 m, 2 m/s down), then caught at POS_ACC_MAX
    // (8 m/s^2, 0.25 m) once the rotors are up: 0.79 m measured.
    assert!(lowest - z0 < 1.0, "fell {} m", lowest - z0);
    assert!(
        s.velocity.norm() < 0.01,
        "still moving at {}",
        s.velocity.norm()
    );
}

#[test]
fn a_six_rotor_vehicle_flies_steps_and_holds_a_tilt_in_place() {
    for (label, s) in [
        ("ideal", load_n::<6>("hexarotor-steps")),
        ("noisy", {
            let mut s = load_n::<6>("hexarotor-steps");
            s.sensors = SensorConfig::noisy();
            s
        }),
    ] {
        let rows = fly_n(&s);
        let at = |t: f64| {
            rows.iter()
                .find(|r| r.t >= t - 1e-9)
                .map(|r| r.position)
                .unwrap_or([f64::NAN; 3])
        };
        for (t, p) in [
            (5.0, [0.0, 0.0, -2.1]),
            (10.0, [1.0, 0.0, -2.1]),
            (15.0, [1.0, 1.0, -2.1]),
            (20.0, [1.0, 1.0, -3.1]),
            (25.0, [1.0, 1.0, -3.1]),
        ] {
            let q = at(t);
            let e = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2)).sqrt();
            println!("{label} t={t}: {e:.4} m from {p:?}");
            assert!(e < 0.03, "{label} t={t}: {e}");
        }
        let roll = rows.last().map_or(f64::NAN, |r| r.rpy[0]).to_degrees();
        assert!((roll - 10.0).abs() < 0.5, "{label}: roll {roll}");
    }
}

#[test]
fn a_twelve_rotor_vehicle_turns_through_every_attitude_step_in_place() {
    let s = load_n::<12>("dodecarotor-attitude-steps");
    let rows = fly_n(&s);
    let worst = rows
        .iter()
        .filter(|r| r.t >= 5.0)
        .map(|r| {
            ((r.position[0]).powi(2) + (r.position[1]).powi(2) + (r.position[2] + 2.25).powi(2))
                .sqrt()
        })
        .fold(0.0, f64::max);
    println!("largest position error while turning {worst:.4} m");
    assert!(worst < 0.2, "{worst}");
    let last = rows.last().map_or([f64::NAN; 3], |r| r.rpy);
    let q = nalgebra::UnitQuaternion::from_euler_angles(last[0], last[1], last[2]);
    // 4 s after the last turn's start at OFFBOARD's 3 rad/s^2: 0.10
    // degrees (measured).
    assert!(
        q.angle() < 0.2f64.to_radians(),
        "ends {} deg from level",
        q.angle().to_degrees()
    );
}
