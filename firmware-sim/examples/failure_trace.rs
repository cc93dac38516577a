//! One failure case traced every 0.1 s: roll, pitch, rotor (1-based; two
//! as "1,3" for a double failure, traced to 30 s), [ideal] [speeds].
//!   cargo run --release -p firmware-sim --example failure_trace 45 0 6
//!   VEHICLE=crates/omni-model/vehicles/skewed-octorotor.toml cargo run ...
//!   PARAMS=CA_W_FXY=10,FD_ATT_MARGIN=0.1 cargo run ...   (parameters by name)

use firmware_sim::sweep::take_off;
use nalgebra::UnitQuaternion;
use omni_control::params::Params;
use omni_control::Command;
use omni_model::Vehicle;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let num = |i: usize| a.get(i).and_then(|s| s.parse::<f64>().ok()).unwrap_or(0.0);
    let (roll, pitch) = (num(1), num(2));
    let rotors: Vec<usize> = a.get(3).map_or(vec![], |s| {
        s.split(',')
            .filter_map(|r| r.parse::<usize>().ok())
            .collect()
    });
    let speeds = a.iter().any(|s| s == "speeds");
    let end = if rotors.len() > 1 { 30_000 } else { 17_000 };
    let mut v = match std::env::var("VEHICLE") {
        Ok(p) => omni_model::VehicleFile::read(std::path::Path::new(&p))
            .and_then(|f| f.vehicle::<8>())
            .expect("an 8-rotor vehicle file"),
        Err(_) => Vehicle::paper_default(),
    };
    if a.iter().any(|s| s == "ideal") {
        let mut spec = v.spec().clone();
        spec.esc.band = 0.0;
        spec.esc.reversal_delay = 0.0;
        v = Vehicle::new(spec).expect("valid");
    }
    let q = UnitQuaternion::from_euler_angles(roll.to_radians(), pitch.to_radians(), 0.0);
    let mut params = Params::default();
    for pair in std::env::var("PARAMS").unwrap_or_default().split(',') {
        if let Some((name, value)) = pair.split_once('=') {
            let value: f64 = value.parse().expect("a number");
            params.set_named(name, value).expect("a parameter");
        }
    }
    let (mut tick, target, sp) = take_off(&v, &q, false, params);
    for k in 0..end {
        if k == 10_000 {
            for r in rotors.iter().filter(|r| (1..=8).contains(*r)) {
                tick.set_rotor_failed(r - 1, true);
            }
        }
        tick.controller_mut().command(Command::Offboard(sp));
        let out = *tick.step(None);
        for e in tick.take_events() {
            println!("{:8.3} says: {}", e.t, e.text);
        }
        if k >= 9_900 && k % 100 == 0 {
            let s = tick.plant().state();
            let (r, p, y) = s.attitude.euler_angles();
            let (rr, rp, ry) = tick.controller().references().1.attitude.euler_angles();
            let d = s.position - target;
            let fw = s.attitude * out.achieved.fixed_rows::<3>(0).into_owned();
            let dw = s.attitude * out.demand.fixed_rows::<3>(0).into_owned();
            let torque = out.demand.fixed_rows::<3>(3).norm();
            println!(
                "{:6.1} dz {:6.3} dxy {:5.3} att {:6.1} {:6.1} {:6.1} ref {:6.1} {:6.1} {:6.1} rate {:6.3} sat {} up: want {:6.1} got {:6.1} |tq| {:5.2} err {:?}",
                k as f64 / 1000.0, d.z, d.xy().norm(), r.to_degrees(), p.to_degrees(), y.to_degrees(),
                rr.to_degrees(), rp.to_degrees(), ry.to_degrees(), s.rates.norm(), out.saturated, -dw.z, -fw.z, torque,
                (out.demand - out.achieved).iter().map(|x| (x * 10.0).round() / 10.0).collect::<Vec<_>>()
            );
            if speeds {
                println!(
                    "       speeds {:?}",
                    out.speeds.iter().map(|x| x.round()).collect::<Vec<_>>()
                );
                println!(
                    "       actual {:?}",
                    s.rotor_speeds.iter().map(|x| x.round()).collect::<Vec<_>>()
                );
            }
        }
    }
}
