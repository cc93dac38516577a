//! Traces attitude holds, the diagnosis aid of the sweep tests: takes off
//! to 3 m as `firmware_sim::sweep` does, then holds each attitude given
//! (roll, pitch, yaw in degrees, three numbers per 4-s hold), printing every
//! 20 ms and at each change of a rotor's side: time, distance from the
//! held position (m), angle from the held attitude (deg), body rate
//! (rad/s), the band's sides, the reversing drives, the demanded wrench and
//! the commanded thrusts (N).
//!
//!   cargo run --release --example hold_trace -- 150 -50 0
//!   VEHICLE=crates/omni-model/vehicles/skewed-octorotor.toml NOISY=1 cargo run ...
//!   PARAMS=CA_BAND_TARGET=2,ATT_KD=30 cargo run ...   (parameters by name)
//!   EVERY=1 cargo run ...   (print every tick; default every 20)
//!   SHORT=1 cargo run ...   (also each rotor's speed short of its command, rad/s)
//!   PUSH=5,0,0 cargo run ...   (a world force, N, from 7 s to 8 s, as the sweep's push)

use nalgebra::{UnitQuaternion, Vector3};
use omni_control::params::Params;
use omni_control::setpoint::Setpoint;
use omni_control::{Command, Mode};
use omni_model::{with_rotor_count, Vehicle, VehicleFile};
use omni_plant::sensors::SensorConfig;
use omni_plant::{PlantConfig, State};
use omni_sim::Tick;

fn rounded(v: impl Iterator<Item = f64>, k: f64) -> Vec<f64> {
    v.map(|x| (x * k).round() / k).collect()
}

fn trace<const N: usize>(v: &Vehicle<N>, holds: &[UnitQuaternion<f64>]) -> Result<(), String> {
    let sensors = match std::env::var("NOISY") {
        Ok(_) => SensorConfig::noisy(),
        Err(_) => SensorConfig::default(),
    };
    let start = State::resting(v);
    let mut params = Params::default();
    for pair in std::env::var("PARAMS").unwrap_or_default().split(',') {
        if let Some((name, value)) = pair.split_once('=') {
            let value: f64 = value.parse().map_err(|e| format!("{pair}: {e}"))?;
            params
                .set_named(name, value)
                .map_err(|e| format!("{pair}: {e:?}"))?;
        }
    }
    let mut tick =
        Tick::new(v, PlantConfig::default(), start, sensors, params).map_err(|e| e.to_string())?;
    tick.controller_mut().command(Command::Arm { force: false });
    tick.controller_mut().command(Command::Takeoff {
        altitude: Some(3.0),
    });
    while tick.controller().mode() != Mode::Loiter {
        tick.step(None);
    }
    let home = tick.controller().home();
    let target = Vector3::new(home.x, home.y, home.z - 3.0);
    let push: Option<Vector3<f64>> = match std::env::var("PUSH") {
        Ok(s) => {
            let f: Vec<f64> = s
                .split(',')
                .map(|x| x.parse().map_err(|e| format!("PUSH {s}: {e}")))
                .collect::<Result<_, _>>()?;
            match f[..] {
                [x, y, z] if f.iter().all(|v| v.is_finite()) => Some(Vector3::new(x, y, z)),
                _ => return Err(format!("PUSH {s}: give fx,fy,fz, finite, in N")),
            }
        }
        Err(_) => None,
    };
    let mut last = [0.0; N];
    let every: usize = std::env::var("EVERY")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    for (k, q) in holds
        .iter()
        .flat_map(|q| std::iter::repeat_n(q, 4000))
        .enumerate()
    {
        let sp = Setpoint::pose(target, *q);
        tick.controller_mut().command(Command::Offboard(sp));
        if k == 0 {
            tick.controller_mut()
                .command(Command::SetMode(Mode::Offboard));
        }
        if let Some(f) = push {
            let on = (7000..8000).contains(&k);
            tick.plant_mut().set_external(omni_plant::ExternalWrench {
                force_world: if on { f } else { Vector3::zeros() },
                ..Default::default()
            });
        }
        tick.step(None);
        let (fc, st) = (tick.controller(), tick.plant().state());
        let sides = *fc.allocator().band().signs();
        if k % every == 0 || sides != last {
            let o = fc.output();
            println!(
                "{:6.3} off {:6.3} ang {:6.2} rate {:.3} sides {:?} reversing {:?} demand {:?} thrust {:?} sat {}",
                k as f64 * 1e-3,
                (st.position - target).norm(),
                st.attitude.angle_to(q).to_degrees(),
                st.rates.norm(),
                sides.map(|x| x as i8),
                fc.reversing().map(u8::from),
                rounded(o.demand.iter().copied(), 1000.0),
                rounded(v.thrusts_for_speeds(&o.speeds).iter().copied(), 1000.0),
                o.saturated,
            );
            if std::env::var("SHORT").is_ok() {
                let short = st.rotor_speeds - o.speeds;
                println!(
                    "        speeds short of the commands (rad/s) {:?}",
                    rounded(short.iter().copied(), 1.0)
                );
            }
            last = sides;
        }
    }
    Ok(())
}

fn main() -> Result<(), String> {
    let a: Vec<f64> = std::env::args()
        .skip(1)
        .map(|s| s.parse().map_err(|e| format!("`{s}`: {e}")))
        .collect::<Result<_, _>>()?;
    if a.is_empty() || !a.len().is_multiple_of(3) {
        return Err("give roll pitch yaw (degrees) for each hold".into());
    }
    let holds: Vec<_> = a
        .chunks(3)
        .map(|c| {
            UnitQuaternion::from_euler_angles(
                c[0].to_radians(),
                c[1].to_radians(),
                c[2].to_radians(),
            )
        })
        .collect();
    let file = match std::env::var("VEHICLE") {
        Ok(p) => VehicleFile::read(std::path::Path::new(&p)).map_err(|e| e.to_string())?,
        Err(_) => VehicleFile::paper_default(),
    };
    with_rotor_count!(
        file.rotor_count(),
        N => trace::<N>(&file.vehicle::<N>().map_err(|e| e.to_string())?, &holds),
        Err(file.unsupported_count().to_string())
    )
}
