//! OFFBOARD under streamed pose setpoints, as pymavlink and MAVSDK users
//! send them (a position target and an attitude target renewed at 50 Hz,
//! each pose held for a while, then the next): over many random draws of
//! positions within a 6 m box, 2 to 5 m up, and attitudes from every
//! rotation (uniform on the sphere of quaternions, any yaw: the paper's
//! vehicle and the skewed octorotor hover at every attitude), with and
//! without sensor noise, in simulation time. The vehicle stays under control (never far from its
//! references, never near the ground, never saturated for long), and
//! after the last pose it is still there. And the demo's square at a
//! 45-degree roll, yawing round through 180 degrees (`demo_flight.py`),
//! streamed as the script streams it.

use super::poses::{skewed, sweep, Figures, Leg};
use firmware_sim::sweep::take_off;
use nalgebra::{UnitQuaternion, Vector3};
use omni_control::setpoint::Setpoint;
use omni_control::{params::Params, Command, Mode};
use omni_model::Vehicle;

/// Ticks between two streamed setpoints (50 Hz at 1 kHz).
const STREAM_EVERY: usize = 20;

/// Takes off to 3 m and switches to OFFBOARD, then streams each leg's pose
/// every [`STREAM_EVERY`] ticks for its time; the last leg is judged over
/// its last 3 s.
fn fly(v: &Vehicle<8>, legs: &[Leg], noisy: bool, label: &str) -> Figures {
    let level = UnitQuaternion::identity();
    let (mut tick, _, _) = take_off(v, &level, noisy, Params::default());
    let home = tick.controller().home();
    let mut f = Figures::default();
    let (mut saturated, mut ticks) = (0u32, 0u32);
    for (k, (position, attitude, hold)) in legs.iter().enumerate() {
        let pose = (home + position, *attitude, *hold);
        let sp = Setpoint::pose(pose.0, pose.1);
        let n = (hold * 1000.0).round() as usize;
        let last = k + 1 == legs.len();
        for i in 0..n {
            if i % STREAM_EVERY == 0 {
                tick.controller_mut().command(Command::Offboard(sp));
            }
            saturated += u32::from(tick.step(None).saturated);
            ticks += 1;
            f.judge(&tick, home);
            if last && i + 3000 >= n {
                f.judge_late(&tick, &pose);
            }
        }
    }
    assert_eq!(tick.controller().mode(), Mode::Offboard, "{label}");
    assert!(tick.controller().armed(), "{label}");
    f.saturated = f64::from(saturated) / f64::from(ticks);
    f
}

// Measured (60 ideal draws, 30 noisy): at most 0.36 / 0.29 m from the
// position reference, 2.7 / 2.3 degrees from the attitude reference,
// never below 2.01 m, saturated at most 24 / 20 % of the time; over the
// last 3 s within 1.7 mm / 1 cm and 0.09 / 0.23 degrees. Seed 38's last
// attitude keeps a limit cycle of 0.013 rad/s (a rotor at the band:
// ARCHITECTURE.md, known gaps). Before OFFBOARD took POSCTL's
// accelerations (REF_ACC_MAX 6 m/s^2 and REF_ANGACC_MAX 8 rad/s^2 then)
// the same draws went 9.6 m from the reference, 160 degrees off and onto
// the ground.
#[test]
fn random_streamed_poses_keep_the_vehicle_and_it_settles() {
    sweep(
        &Vehicle::paper_default(),
        fly,
        60,
        false,
        &Figures::ideal_bounds(),
    );
}

#[test]
fn random_streamed_poses_with_sensor_noise_keep_the_vehicle() {
    sweep(
        &Vehicle::paper_default(),
        fly,
        30,
        true,
        &Figures::noisy_bounds(),
    );
}

/// The skewed octorotor (the paper's axes turned, uneven arms, a tenth of
/// its inertia) under the same draws. Measured (60 draws): within 0.31 m
/// and 8.6 degrees of the references, never below 2.01 m, saturated at
/// most 24 %; over the last 3 s within 1 mm and 0.27 degrees.
#[test]
fn random_streamed_poses_keep_the_skewed_octorotor() {
    sweep(&skewed(), fly, 30, false, &Figures::skewed_bounds());
}

/// `demo_flight.py`'s square: 2 m sides at 2 m up (the script's
/// defaults), each corner at a 45-degree roll and 90 degrees more yaw
/// (through 180 at the third), 4 s each: the references go straight from
/// corner to corner, and the vehicle keeps near them while each turn
/// reverses rotors.
#[test]
fn the_demo_square_at_a_45_degree_roll_keeps_near_its_references() {
    let corners = [(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0), (0.0, 0.0)];
    let legs: Vec<Leg> = corners
        .iter()
        .enumerate()
        .map(|(k, (x, y))| {
            let yaw = std::f64::consts::FRAC_PI_2 * k as f64;
            let q = UnitQuaternion::from_euler_angles(45f64.to_radians(), 0.0, yaw);
            let hold = if k == 4 { 8.0 } else { 4.0 };
            (Vector3::new(*x, *y, -2.0), q, hold)
        })
        .collect();
    let f = fly(&Vehicle::paper_default(), &legs, false, "the demo square");
    println!("the demo square: {f:?}");
    // Measured: 2 cm from the references (22 cm at the auto modes'
    // accelerations), saturated 0.6 % of the time.
    assert!(f.error < 0.05, "{f:?}");
    assert!(f.late_off < 0.01 && f.late_rate < 0.01, "{f:?}");
}
