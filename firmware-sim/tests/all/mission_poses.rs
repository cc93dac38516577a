//! Missions with attitude items (MAV_CMD_USER_1 on the link), flown as a
//! plan uploaded by a ground station would be: the random poses of the
//! OFFBOARD sweep (positions in a 6 m box 2 to 5 m up, attitudes from
//! every rotation) as an attitude item and a waypoint each, the waypoint
//! held for the pose's time once within 0.3 m; with and without sensor
//! noise, in simulation time. The vehicle stays under control, finishes
//! the mission, and is still at its last pose for 3 s after.

use super::poses::{skewed, sweep, Figures, Leg};
use firmware_sim::sweep::take_off;
use nalgebra::UnitQuaternion;
use omni_control::mission::{MissionItem, MissionPlan};
use omni_control::{params::Params, Command, Mode};
use omni_model::Vehicle;

/// Longest mission flown before it counts as unfinished, ticks.
const MOST_TICKS: u32 = 200_000;

/// Late figures are taken over this many ticks after the mission finished.
const LATE_TICKS: u32 = 3000;

/// The plan of the legs (from `home`, NED m): for each, its attitude then
/// a waypoint held for its time.
fn plan(legs: &[Leg], home: nalgebra::Vector3<f64>) -> MissionPlan {
    let items = legs
        .iter()
        .flat_map(|(position, attitude, hold)| {
            let (roll, pitch, yaw) = attitude.euler_angles();
            [
                MissionItem::Attitude { roll, pitch, yaw },
                MissionItem::Waypoint {
                    position: home + position,
                    hold: *hold,
                    acceptance: 0.3,
                    yaw: None,
                },
            ]
        })
        .collect();
    MissionPlan { items }
}

/// Takes off to 3 m, uploads the legs' plan and starts it; flies until it
/// has finished and 3 s more, judged against the last leg's pose.
fn fly(v: &Vehicle<8>, legs: &[Leg], noisy: bool, label: &str) -> Figures {
    let level = UnitQuaternion::identity();
    let (mut tick, _, _) = take_off(v, &level, noisy, Params::default());
    let home = tick.controller().home();
    let fc = tick.controller_mut();
    fc.command(Command::UploadMission(plan(legs, home)));
    fc.command(Command::StartMission);
    assert_eq!(tick.controller().mode(), Mode::Mission, "{label}");
    let Some(&(position, attitude, hold)) = legs.last() else {
        unreachable!("a draw has legs");
    };
    let last = (home + position, attitude, hold);
    let mut f = Figures::default();
    let (mut saturated, mut ticks, mut late) = (0u32, 0u32, 0u32);
    while late < LATE_TICKS {
        assert!(ticks < MOST_TICKS, "{label}: unfinished, {f:?}");
        saturated += u32::from(tick.step(None).saturated);
        ticks += 1;
        f.judge(&tick, home);
        if tick.controller().mission_progress().finished {
            f.judge_late(&tick, &last);
            late += 1;
        }
    }
    assert!(tick.controller().armed(), "{label}");
    f.saturated = f64::from(saturated) / f64::from(ticks);
    f
}

#[test]
fn random_missions_with_attitude_items_keep_the_vehicle_and_it_settles() {
    sweep(
        &Vehicle::paper_default(),
        fly,
        60,
        false,
        &Figures::ideal_bounds(),
    );
}

#[test]
fn random_missions_with_attitude_items_and_sensor_noise_keep_the_vehicle() {
    sweep(
        &Vehicle::paper_default(),
        fly,
        30,
        true,
        &Figures::noisy_bounds(),
    );
}

/// The skewed octorotor (the paper's axes turned, uneven arms, a tenth of
/// its inertia) under the same missions.
#[test]
fn random_missions_with_attitude_items_keep_the_skewed_octorotor() {
    sweep(&skewed(), fly, 30, false, &Figures::skewed_bounds());
}
