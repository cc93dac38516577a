//! Landing and returning from any attitude: the vehicle holds a random pose
//! in OFFBOARD (two of the pose sweep's draws, 4 s each: a position in a
//! 6 m box 2 to 5 m up, an attitude from every rotation), then gets
//! MAV_CMD_NAV_LAND or MAV_CMD_NAV_RETURN_TO_LAUNCH, as a ground station or
//! a failsafe sends them. It levels while it goes, stays near its
//! references, touches down level at the landing speed where it should,
//! and disarms. In simulation time, with and without sensor noise.

use super::poses::{posed, skewed, Figures};
use nalgebra::{UnitQuaternion, Vector3};
use omni_control::Command;
use omni_model::Vehicle;

/// Ticks a landing or return may take before it counts as lost.
const MOST_TICKS: u32 = 60_000;

/// Height above home (m) from which the flight counts as the approach to
/// touchdown: the reference goes below the ground, so its distance there
/// says nothing.
const TOUCHDOWN_FROM: f64 = 0.3;

/// What one landing did.
#[derive(Debug, Default)]
struct Landing {
    /// In the air (above [`TOUCHDOWN_FROM`]): the pose sweep's figures.
    air: Figures,
    /// Speed (m/s) and tilt from level (rad) at [`TOUCHDOWN_FROM`].
    speed: f64,
    tilt: f64,
    /// Horizontal distance of the touchdown from where it should be, m.
    off: f64,
}

/// Holds two random poses of `seed` in OFFBOARD, sends `command`, and
/// flies until disarmed; `rtl`: the touchdown belongs at home, else below
/// where the command found the vehicle.
fn fly(v: &Vehicle<8>, seed: u64, noisy: bool, rtl: bool) -> Landing {
    let (mut tick, home) = posed(v, seed, noisy);
    let goal = if rtl {
        home
    } else {
        tick.plant().state().position
    };
    let command = if rtl {
        Command::ReturnToLaunch
    } else {
        Command::Land
    };
    tick.controller_mut().command(command);
    let mut l = Landing::default();
    let mut ticks = 0;
    while tick.controller().armed() {
        assert!(
            ticks < MOST_TICKS,
            "seed {seed}, rtl {rtl}: not down, {l:?}"
        );
        tick.step(None);
        ticks += 1;
        let s = tick.plant().state();
        if home.z - s.position.z > TOUCHDOWN_FROM {
            l.air.judge(&tick, home);
            l.speed = s.velocity.norm();
            let yaw = s.attitude.euler_angles().2;
            l.tilt = s
                .attitude
                .angle_to(&UnitQuaternion::from_euler_angles(0.0, 0.0, yaw));
        }
    }
    let end = tick.plant().state().position - goal;
    l.off = Vector3::new(end.x, end.y, 0.0).norm();
    l
}

/// `draws` landings (or returns) judged: within `error` m of the position
/// reference in the air, `att_error` rad of the attitude one; touching
/// down level (0.5 degrees) at MPC_LAND_SPEED (0.5 m/s, to 0.1), within
/// `off` m of where it should.
fn sweep(v: &Vehicle<8>, draws: u64, noisy: bool, rtl: bool, error: f64, att_error: f64, off: f64) {
    let flights: Vec<Landing> = (0..draws).map(|seed| fly(v, seed, noisy, rtl)).collect();
    let worst = |g: fn(&Landing) -> f64| flights.iter().map(g).fold(f64::MIN, f64::max);
    println!(
        "{draws} {}, noisy {noisy}: from the position reference at most {:.3} m, from the attitude \
         reference {:.2} deg; at {TOUCHDOWN_FROM} m up at most {:.3} m/s and {:.3} deg from level; \
         down within {:.4} m",
        if rtl { "returns" } else { "landings" },
        worst(|l| l.air.error),
        worst(|l| l.air.att_error).to_degrees(),
        worst(|l| l.speed),
        worst(|l| l.tilt).to_degrees(),
        worst(|l| l.off)
    );
    for (seed, l) in flights.iter().enumerate() {
        let label = format!("seed {seed}, noisy {noisy}, rtl {rtl}: {l:?}");
        assert!(
            l.air.error < error && l.air.att_error < att_error,
            "{label}"
        );
        assert!((l.speed - 0.5).abs() < 0.1, "{label}");
        assert!(l.tilt < 0.5_f64.to_radians(), "{label}");
        assert!(l.off < off, "{label}");
    }
}

// Measured (30 draws each): within 0.11 m of the position reference, 2.6
// degrees of the attitude one (0.83 m and 1.8 m for landings and returns
// at the auto modes' REF_ACC_MAX and REF_ANGACC_MAX, before they took
// POSCTL's accelerations), touching down level at 0.5 m/s within 1 mm.
#[test]
fn landings_from_random_poses_level_and_touch_down_below() {
    let v = Vehicle::paper_default();
    sweep(&v, 30, false, false, 0.25, 5.0_f64.to_radians(), 0.05);
    sweep(&v, 15, true, false, 0.25, 5.0_f64.to_radians(), 0.1);
}

#[test]
fn returns_from_random_poses_level_and_touch_down_at_home() {
    let v = Vehicle::paper_default();
    sweep(&v, 30, false, true, 0.25, 5.0_f64.to_radians(), 0.05);
    sweep(&v, 15, true, true, 0.25, 5.0_f64.to_radians(), 0.1);
}

/// The skewed octorotor (the paper's axes turned, uneven arms, a tenth of
/// its inertia) from the same poses.
#[test]
fn the_skewed_octorotor_lands_and_returns_from_random_poses() {
    let v = skewed();
    sweep(&v, 15, false, false, 0.25, 12.0_f64.to_radians(), 0.05);
    sweep(&v, 15, false, true, 0.25, 12.0_f64.to_radians(), 0.05);
}
