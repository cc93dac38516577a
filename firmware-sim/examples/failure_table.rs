//! The measurement as a table: the default vehicle at 8 attitudes
//! (level, roll 45/90/135/180, roll 45 and 90 with pitch 45, roll 30 with
//! pitch -60), each rotor failing 10 s into the hold; the next 7 s.
//!   cargo run --release -p firmware-sim --example failure_table [noisy] [NAME=VALUE ...]

use firmware_sim::failure_sweep::{fly_failure_with, FailureHold, TABLE_ATTITUDES};
use nalgebra::UnitQuaternion;
use omni_control::params::Params;
use omni_model::Vehicle;

fn main() {
    let noisy = std::env::args().any(|a| a == "noisy");
    let v = Vehicle::paper_default();
    let mut params = Params::default();
    for a in std::env::args().skip(1) {
        if let Some((name, value)) = a.split_once('=') {
            let value: f64 = value.parse().expect("a number");
            params.set_named(name, value).expect("a parameter");
        }
    }
    println!("roll pitch rotor   sank  horiz  late_rate late_off  off_ref turned flying");
    let (mut good, mut falls) = (0, 0);
    for (r, p) in TABLE_ATTITUDES {
        let q = UnitQuaternion::from_euler_angles(f64::to_radians(r), f64::to_radians(p), 0.0);
        for i in 0..8 {
            let failed: [bool; 8] = std::array::from_fn(|k| k == i);
            let j = fly_failure_with(
                &v,
                &FailureHold {
                    attitude: q,
                    noisy,
                    failed,
                },
                params.clone(),
            );
            falls += (j.sank > 2.9) as usize;
            let ok = j.still_in_place();
            good += ok as usize;
            println!(
                "{r:4.0} {p:5.0} {:5} {:6.3} {:6.3} {:9.4} {:8.3} {:8.2} {:6.1} {} {}",
                i + 1,
                j.sank,
                j.horizontal,
                j.late_rate,
                j.late_offset,
                j.late_off_reference,
                j.turned,
                j.flying,
                if ok { "" } else { "  <-- FAIL" }
            );
        }
    }
    println!("{good} of 64 still and in place; {falls} of 64 on the ground");
}
