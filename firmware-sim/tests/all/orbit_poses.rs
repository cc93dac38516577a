//! Orbits (MAV_CMD_DO_ORBIT) begun at any attitude: the vehicle holds a
//! random pose in OFFBOARD (two of the pose sweep's draws, 4 s each), then
//! orbits with a random radius (1-5 m), speed (0.5-3 m/s) and each yaw
//! behaviour in turn, keeping its tilt, for 20 s. It stays near its
//! references and in the air. In simulation time.

use super::poses::{posed, Draws, Figures};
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
fn fly(v: &Vehicle<8>, seed: u64) -> (Figures, String) {
    let (mut tick, home) = posed(v, seed, false);
    let mut d = Draws::new(seed ^ 0x0b17);
    let (radius, speed) = (d.within(1.0, 5.0), d.within(0.5, 3.0));
    let yaw = YAWS[seed as usize % YAWS.len()];
    let label = format!("seed {seed}: radius {radius:.2} m, {speed:.2} m/s, {yaw:?}");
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

// Measured (30 draws): within 0.44 m of the position reference and 2.0
// degrees of the attitude one, never below 1.98 m, saturated at most 8 %.
// While orbits turned at REF_ANGACC_MAX (8 rad/s^2), the same draws went
// up to 5.0 m from the reference (a tilted vehicle yawing to face the
// centre or the path, and moving).
#[test]
fn orbits_begun_at_random_attitudes_keep_near_their_references() {
    let v = Vehicle::paper_default();
    let flights: Vec<(Figures, String)> = (0..30).map(|seed| fly(&v, seed)).collect();
    let worst = |g: fn(&Figures) -> f64| flights.iter().map(|(f, _)| g(f)).fold(f64::MIN, f64::max);
    println!(
        "30 orbits: from the position reference at most {:.3} m, from the attitude reference \
         {:.2} deg, lowest {:.2} m above home, saturated at most {:.1} %",
        worst(|f| f.error),
        worst(|f| f.att_error).to_degrees(),
        -worst(|f| -f.lowest),
        100.0 * worst(|f| f.saturated)
    );
    for (f, label) in &flights {
        assert!(
            f.error < 0.6 && f.att_error < 5.0_f64.to_radians(),
            "{label}: {f:?}"
        );
        assert!(f.lowest > 1.8 && f.saturated < 0.2, "{label}: {f:?}");
    }
}
