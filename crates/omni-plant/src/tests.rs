//! The plant's own shortcuts against the long way.

use nalgebra::Vector3;
use omni_model::{RotorVector, Vehicle};

use crate::{Plant, PlantConfig, State};

/// The rotors' force and torque kept from a step's end for the next step's
/// start and the accelerometer change nothing: a busy flight (commands
/// changing every step, rotors reversing, one failing) flown with them
/// and with every evaluation made afresh gives the same bits.
#[test]
fn the_step_ends_forces_kept_give_the_same_bits() {
    let v = Vehicle::paper_default();
    let mut s = State::at_rest(Vector3::new(0.0, 0.0, -50.0));
    s.rates = Vector3::new(0.5, -1.0, 2.0);
    s.rotor_speeds = RotorVector::from_fn(|i, _| 1500.0 - 400.0 * i as f64);
    let config = PlantConfig {
        ground: false,
        ..PlantConfig::default()
    };
    let mut kept = Plant::new(v.clone(), config, s).expect("valid");
    let mut fresh = kept.clone();
    for k in 0..3000 {
        if k == 1500 {
            kept.set_rotor_failed(3, true);
            fresh.set_rotor_failed(3, true);
        }
        let t = k as f64 * 1e-3;
        let cmd = RotorVector::from_fn(|i, _| 2500.0 * (3.0 * t + i as f64).sin());
        fresh.end = None;
        kept.step(&cmd);
        fresh.step(&cmd);
        let (a, b) = (kept.state(), fresh.state());
        assert_eq!(a.position, b.position, "step {k}");
        assert_eq!(a.attitude, b.attitude, "step {k}");
        assert_eq!((a.velocity, a.rates), (b.velocity, b.rates), "step {k}");
        assert_eq!(a.rotor_speeds, b.rotor_speeds, "step {k}");
        fresh.end = None;
        assert_eq!(kept.specific_force(), fresh.specific_force(), "step {k}");
    }
}
