//! The failure issue's grid, measured (its tiers are tests in
//! firmware-sim/tests/all/failures.rs): every single rotor
//! failure at every attitude of a grid (roll 0..180, pitch -75..75, step
//! STEP degrees) on a shipped vehicle; counts of cases still and in place
//! (sank < 0.5 m, drift < 0.5 m, still within 5 s: rates < 0.01 rad/s,
//! within 5 cm) and on the ground, noise off.
//!   cargo run --release -p firmware-sim --example failure_grid -- VEHICLE [STEP]
//! VEHICLE: a file name in crates/omni-model/vehicles (paper-octorotor, ...).

use firmware_sim::failure_sweep::failure_grid;
use omni_model::{with_rotor_count, Vehicle};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map_or("paper-octorotor", String::as_str);
    let step: f64 = args.get(2).map_or(Ok(15.0), |s| s.parse())?;
    let path = format!(
        "{}/../crates/omni-model/vehicles/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let file = omni_model::file::VehicleFile::read(std::path::Path::new(&path))?;
    with_rotor_count!(file.rotor_count(), N => run::<N>(&file.vehicle::<N>()?, &path, step),
        anyhow::bail!("{path}: not 6 to 12 rotors"))
}

fn run<const N: usize>(v: &Vehicle<N>, path: &str, step: f64) -> anyhow::Result<()> {
    let c = failure_grid(v, step);
    println!(
        "{path}: {} cases, {} still and in place, {} on the ground, {} turned untold, deepest sink {:.2} m",
        c.cases, c.still, c.ground, c.untold, c.deepest
    );
    Ok(())
}
