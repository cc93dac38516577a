//! Orbits (MAV_CMD_DO_ORBIT) begun at any attitude: the vehicle holds a
//! random pose in OFFBOARD (two of the pose sweep's draws, 4 s each), then
//! orbits with a random radius (1-5 m), speed (0.5-3 m/s) and each yaw
//! behaviour in turn, keeping its tilt, for 20 s. It stays near its
//! references and in the air. In simulation time, with and without sensor
//! noise.

use super::poses::{posed, skewed, Draws, Figures};
use omni_control::navigator::{OrbitRequest, YawBehaviour};
use omni_control::{Command, CommandResult, Mode};
use omni_model::Vehicle;

/// MAV_CMD_DO_ORBIT's yaw behaviours, 0 to 4.
const YAWS: [YawBehaviour; 5] = [
    YawBehaviour::FrontToCentre,
    YawBehaviour::InitialHeading,
    YawBehaviour::Uncontrolled,
    YawBehaviour::FrontTangent,
    YawBehaviour::RcControlled,
];

/// Ticks orbited.
const ORBIT_TICKS: u32 = 20_000;

/// One orbit of draw `seed`: its figures (saturated: the share of the
/// orbit's ticks) and what it was.
fn fly(v: &Vehicle<8>, seed: u64, noisy: bool) -> (Figures, String) {
    let (mut tick, home) = posed(v, seed, noisy);
    let mut d = Draws::new(seed ^ 0x0b17);
    let (radius, speed) = (d.within(1.0, 5.0), d.within(0.5, 3.0));
    let yaw = YAWS[seed as usize % YAWS.len()];
    let label =
        format!("seed {seed}, noisy {noisy}: radius {radius:.2} m, {speed:.2} m/s, {yaw:?}");
    let request = OrbitRequest {
        radius: Some(radius),
        speed: Some(speed),
        yaw: Some(yaw),
        centre: None,
        z: None,
    };
    let answer = tick.controller_mut().command(Command::Orbit(request));
    assert_eq!(answer, CommandResult::Accepted, "{label}");
    let mut f = Figures::default();
    let mut saturated = 0u32;
    for _ in 0..ORBIT_TICKS {
        saturated += u32::from(tick.step(None).saturated);
        f.judge(&tick, home);
    }
    assert_eq!(tick.controller().mode(), Mode::Orbit, "{label}");
    f.saturated = f64::from(saturated) / f64::from(ORBIT_TICKS);
    (f, label)
}

/// `draws` orbits judged: within `error` m of the position reference and
/// `att_error` rad of the attitude one, above 1.8 m, saturated less than
/// a fifth of the time.
fn sweep(v: &Vehicle<8>, draws: u64, noisy: bool, error: f64, att_error: f64) {
    let flights: Vec<(Figures, String)> = (0..draws).map(|seed| fly(v, seed, noisy)).collect();
    let worst = |g: fn(&Figures) -> f64| flights.iter().map(|(f, _)| g(f)).fold(f64::MIN, f64::max);
    println!(
        "{draws} orbits, noisy {noisy}: from the position reference at most {:.3} m, from the \
         attitude reference {:.2} deg, lowest {:.2} m above home, saturated at most {:.1} %",
        worst(|f| f.error),
        worst(|f| f.att_error).to_degrees(),
        -worst(|f| -f.lowest),
        100.0 * worst(|f| f.saturated)
    );
    for (f, label) in &flights {
        assert!(f.error < error && f.att_error < att_error, "{label}: {f:?}");
        assert!(f.lowest > 1.8 && f.saturated < 0.2, "{label}: {f:?}");
    }
}

// Measured (30 draws): within 0.45 m of the position reference and 1.4
// degrees of the attitude one, never below 2.0 m, saturated at most 7 %;
// 15 with sensor noise within 0.21 m and 0.8 degrees.
// While orbits turned at REF_ANGACC_MAX (8 rad/s^2), the same draws went
// up to 5.0 m from the reference (a tilted vehicle yawing to face the
// centre or the path, and moving).
#[test]
fn orbits_begun_at_random_attitudes_keep_near_their_references() {
    let v = Vehicle::paper_default();
    sweep(&v, 30, false, 0.6, 5.0_f64.to_radians());
    sweep(&v, 15, true, 0.6, 5.0_f64.to_radians());
}

/// The skewed octorotor (the paper's axes turned, uneven arms, a tenth of
/// its inertia) from the same poses. Measured: within 0.30 m and 8.8
/// degrees, saturated at most 6.5 %.
#[test]
fn the_skewed_octorotor_orbits_from_random_attitudes() {
    sweep(&skewed(), 15, false, 0.6, 12.0_f64.to_radians());
}
