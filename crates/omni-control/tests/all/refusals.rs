//! Non-finite values in any setpoint kind are refused and never reach the
//! rotors; out-of-range parameters are refused and change nothing.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use omni_control::params::Params;
use omni_control::setpoint::{Rotation, Setpoint, Translation};
use omni_control::{Command, CommandResult, FlightController, Mode};
use omni_model::{Vehicle, Wrench};
use omni_sim::Tick;
use proptest::prelude::*;

fn poison() -> impl Strategy<Value = f64> {
    prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)]
}

/// A setpoint of one of the kinds with one component made non-finite.
fn bad_setpoint() -> impl Strategy<Value = Setpoint> {
    (0usize..8, 0usize..6, poison()).prop_map(|(kind, slot, bad)| {
        let mut v = [0.5, -1.0, -2.0, 0.1, 0.2, 0.3];
        // Kinds 4 and 6 read their quaternion from the first four only.
        v[if kind == 4 || kind == 6 {
            slot % 4
        } else {
            slot
        }] = bad;
        let v3 = Vector3::new(v[0], v[1], v[2]);
        let w3 = Vector3::new(v[3], v[4], v[5]);
        let q = UnitQuaternion::new_unchecked(Quaternion::new(v[0], v[1], v[2], v[3]));
        let pose = |t, r| Setpoint::Pose {
            translation: t,
            rotation: r,
        };
        match kind {
            0 => pose(
                Translation::Position {
                    position: v3,
                    velocity: w3,
                    acceleration: Vector3::zeros(),
                },
                Rotation::Hold,
            ),
            1 => pose(
                Translation::Position {
                    position: Vector3::zeros(),
                    velocity: Vector3::zeros(),
                    acceleration: v3 + w3,
                },
                Rotation::Hold,
            ),
            2 => pose(Translation::Velocity(v3 + w3), Rotation::Hold),
            3 => pose(Translation::BodyForce(v3 + w3), Rotation::Hold),
            4 => pose(Translation::Hold, Rotation::Attitude(q)),
            5 => pose(Translation::Hold, Rotation::Rates(v3 + w3)),
            6 => pose(Translation::BodyForce(v3), Rotation::Attitude(q)),
            _ => Setpoint::Wrench(Wrench::new(v[0], v[1], v[2], v[3], v[4], v[5])),
        }
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn non_finite_setpoints_are_refused_and_never_reach_the_rotors(sp in bad_setpoint()) {
        prop_assert!(!sp.is_finite());
        let mut tick = Tick::resting_default();
        let fc = tick.controller_mut();
        prop_assert_eq!(fc.command(Command::Arm { force: false }), CommandResult::Accepted);
        let good = Setpoint::pose(Vector3::new(0.0, 0.0, -1.25), UnitQuaternion::identity());
        fc.command(Command::Offboard(good));
        prop_assert_eq!(fc.command(Command::SetMode(Mode::Offboard)), CommandResult::Accepted);
        for k in 0..300 {
            if k % 20 == 0 {
                // The bad one is refused; the good one keeps the stream fresh.
                let fc = tick.controller_mut();
                prop_assert!(matches!(fc.command(Command::Offboard(sp)), CommandResult::Denied(_)));
                fc.command(Command::Offboard(good));
            }
            let out = tick.step(None);
            prop_assert!(out.speeds.iter().all(|s| s.is_finite()));
            prop_assert!(out.demand.iter().all(|s| s.is_finite()));
        }
        prop_assert!(tick.plant().state().position.iter().all(|p| p.is_finite()));
        prop_assert_eq!(tick.controller().mode(), Mode::Offboard);
    }

    #[test]
    fn out_of_range_parameters_change_nothing(i in 0usize..omni_control::params::SPECS.len(), bad in prop_oneof![poison(), Just(1e12), Just(-1e12)]) {
        let v = Vehicle::paper_default();
        let mut fc = FlightController::new(&v, Params::default());
        let spec = &omni_control::params::SPECS[i];
        let before = fc.params().clone();
        prop_assert!(fc.set_param(spec.name, bad).is_err());
        prop_assert_eq!(fc.params(), &before);
    }
}

#[test]
fn absurd_finite_setpoints_are_refused_too() {
    let v = Vehicle::paper_default();
    let mut fc = FlightController::new(&v, Params::default());
    let far = Setpoint::pose(Vector3::new(1e6, 0.0, -2.0), UnitQuaternion::identity());
    let fast = Setpoint::Pose {
        translation: Translation::Velocity(Vector3::new(0.0, 500.0, 0.0)),
        rotation: Rotation::Hold,
    };
    let spin = Setpoint::Pose {
        translation: Translation::Hold,
        rotation: Rotation::Rates(Vector3::new(0.0, 0.0, 1e3)),
    };
    let shove = Setpoint::Wrench(Wrench::new(1e6, 0.0, 0.0, 0.0, 0.0, 0.0));
    let skew = Setpoint::Pose {
        translation: Translation::Hold,
        rotation: Rotation::Attitude(UnitQuaternion::new_unchecked(Quaternion::new(
            2.0, 0.0, 0.0, 0.0,
        ))),
    };
    for sp in [far, fast, spin, shove, skew] {
        match fc.command(Command::Offboard(sp)) {
            CommandResult::Denied(why) => assert!(why.contains("out of range"), "{why}"),
            other => panic!("{sp:?}: {other:?}"),
        }
    }
    let ok = Setpoint::pose(
        Vector3::new(100.0, -50.0, -20.0),
        UnitQuaternion::from_euler_angles(3.0, 1.0, -2.0),
    );
    assert_eq!(fc.command(Command::Offboard(ok)), CommandResult::Accepted);
}
