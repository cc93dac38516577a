//! Bad scenario files are refused at load with the field (and its line),
//! never run to garbage: each case here was accepted before (dt = 10 s ran
//! to 6.9e38 N with exit 0, a four-number attitude was read as roll, pitch,
//! yaw, an out-of-range setpoint was refused 5,000 times at run time, an
//! event after the end was ignored).

use firmware_sim::scenario::Scenario;
use omni_model::FileError;

const BASE: &str = "[initial]\nposition = [0.0, 0.0, -2.25]\n";

/// (TOML after BASE, field at fault, part of the message).
const BAD: &[(&str, &str, &str)] = &[
    (
        "dt = 10.0\n[[stages]]\nduration = 10.0\ncommand = \"wait\"\n",
        "dt",
        "in [0.0001, 0.005] s",
    ),
    (
        "dt = 0.05\n[[stages]]\nduration = 1.0\ncommand = \"wait\"\n",
        "dt",
        "in [0.0001, 0.005] s",
    ),
    (
        "[[stages]]\nduration = 1.0\nsetpoint = { attitude = [0.1, 0.2, 0.3, 0.4] }\n",
        "stages[0].setpoint.attitude",
        "3 values, got 4",
    ),
    (
        "[[stages]]\nduration = 1.0\nsetpoint = { position = [1e6, 0.0, -2.0] }\n",
        "stages[0].setpoint",
        "out of range",
    ),
    (
        "[[stages]]\nduration = 1.0\ncommand = \"wait\"\n[[events]]\nt = 2.0\nrotor_failure = 1\n",
        "events[0].t",
        "after the scenario's end",
    ),
    (
        "[[stages]]\nduration = 1.0\ncommand = \"wait\"\n[[events]]\nt = 0.5\ndisturbance = { frame = \"world\", force = [1e300, 0.0, 0.0] }\n",
        "events[0].disturbance.force",
        "at most 10000 N",
    ),
    (
        "gravity = -9.8\n[[stages]]\nduration = 1.0\ncommand = \"wait\"\n",
        "gravity",
        "in [0, 30]",
    ),
    (
        "[[stages]]\nduration = 1.0\ncommand = \"wait\"\n[wind]\nmean = [60.0, 0.0, 0.0]\n",
        "wind.mean",
        "at most 50 m/s",
    ),
    (
        "[[stages]]\nduration = 1.0\ncommand = \"wait\"\n[wind]\nturbulence = -1.0\n",
        "wind.turbulence",
        "in [0, 50] m/s",
    ),
    (
        "[[stages]]\nduration = 1.0\ncommand = \"wait\"\n[vehicle_overrides]\nairframe_drag = { coefficient = [1.0, 1.0, 1.0], area = [0.1, 20.0, 0.1] }\n",
        "vehicle_overrides.airframe_drag.area",
        "in [0, 10] m^2",
    ),
];

#[test]
fn bad_scenarios_are_refused_with_the_field() {
    for (rest, field, part) in BAD {
        let src = format!("{rest}{BASE}");
        match Scenario::<8>::from_toml(&src, "bad.toml", None) {
            Err(FileError::Field {
                field: f, message, ..
            }) => {
                assert_eq!(&f, field, "{rest}: {message}");
                assert!(message.contains(part), "{rest}: {message}");
            }
            Err(e) => panic!("{rest}: {e}"),
            Ok(_) => panic!("{rest}: accepted"),
        }
    }
}

#[test]
fn an_initial_velocity_of_1e300_is_refused() {
    let src = "[initial]\nposition = [0.0, 0.0, -2.25]\nvelocity = [1e300, 0.0, 0.0]\n\
               [[stages]]\nduration = 1.0\ncommand = \"wait\"\n";
    let Err(FileError::Field { field, line, .. }) = Scenario::<8>::from_toml(src, "v.toml", None)
    else {
        panic!("accepted")
    };
    assert_eq!(field, "initial.velocity");
    assert_eq!(line, Some(3));
}

#[test]
fn a_state_that_turns_non_finite_stops_the_run() {
    // Past every check at load (a NaN disturbance can only be made in code):
    // the run stops at the tick the state turns non-finite, and says when.
    let src =
        "[initial]\nposition = [0.0, 0.0, -2.25]\n[[stages]]\nduration = 5.0\ncommand = \"wait\"\n";
    let mut s = Scenario::<8>::from_toml(src, "nan.toml", None).unwrap();
    s.events.push(firmware_sim::scenario::Event {
        step: 1000,
        kind: firmware_sim::scenario::EventKind::Disturbance(omni_plant::ExternalWrench {
            force_world: nalgebra::Vector3::new(0.0, 0.0, f64::NAN),
            ..Default::default()
        }),
    });
    let mut rows = 0;
    let out = firmware_sim::scenario::run(&s, |_| rows += 1);
    let t = out
        .diverged
        .unwrap_or_else(|| panic!("not stopped: {:?}", out.tick.plant().state()));
    assert!((t - 1.001).abs() < 1e-9, "{t}");
    assert!(out.tick.time() < 1.01);
    assert!(rows < 150, "{rows} rows: no NaN rows written after it");
}
