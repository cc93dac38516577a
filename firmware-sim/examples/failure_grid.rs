//! The failure issue's grid, measured (its tiers are tests in
//! firmware-sim/tests/all/failures.rs): every single rotor
//! failure at every attitude of a grid (roll 0..180, pitch -75..75, step
//! STEP degrees) on a shipped vehicle; counts of cases still and in place
//! (sank < 0.5 m, drift < 0.5 m, still within 5 s: rates < 0.01 rad/s,
//! within 5 cm) and on the ground, noise off.
//!   cargo run --release -p firmware-sim --example failure_grid -- VEHICLE [STEP] [NAME=VALUE ...]
//! VEHICLE: a file name in crates/omni-model/vehicles (paper-octorotor, ...).
//! Then the sinks of 0.5 m or more by depth, and every case that reached
//! the ground or lost its attitude, one line each.

use firmware_sim::failure_sweep::{failure_cases, grid_counts, FailureJudged, LOST_ATTITUDE_DEG};
use omni_control::params::Params;
use omni_model::{with_rotor_count, Vehicle};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map_or("paper-octorotor", String::as_str);
    let step: f64 = args.get(2).map_or(Ok(15.0), |s| s.parse())?;
    let mut params = Params::default();
    for pair in args.iter().skip(3) {
        let (name, value) = pair
            .split_once('=')
            .ok_or_else(|| anyhow::anyhow!("{pair}: not NAME=VALUE"))?;
        params
            .set_named(name, value.parse()?)
            .map_err(|e| anyhow::anyhow!("{pair}: {e:?}"))?;
    }
    let path = format!(
        "{}/../crates/omni-model/vehicles/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let file = omni_model::file::VehicleFile::read(std::path::Path::new(&path))?;
    with_rotor_count!(file.rotor_count(), N => run::<N>(&file.vehicle::<N>()?, &path, step, &params),
        anyhow::bail!("{path}: not 6 to 12 rotors"))
}

fn run<const N: usize>(
    v: &Vehicle<N>,
    path: &str,
    step: f64,
    params: &Params,
) -> anyhow::Result<()> {
    let cases = failure_cases(v, step, params);
    let c = grid_counts(&cases);
    println!(
        "{path}: {} cases, {} still and in place, {} on the ground, {} turned untold, deepest sink {:.2} m",
        c.cases, c.still, c.ground, c.untold, c.deepest
    );
    println!(
        "  not still and in place: {} sank 0.5 m or more, {} drifted 0.5 m or more, {} restless, {} lost the attitude",
        c.sank, c.drifted, c.restless, c.attitude_lost
    );
    let sinks: Vec<&FailureJudged> = cases
        .iter()
        .map(|c| &c.2)
        .filter(|j| j.sank >= 0.5)
        .collect();
    let bins = [0.5, 0.75, 1.0, 1.5, 2.0, f64::INFINITY];
    let counts: Vec<String> = bins
        .windows(2)
        .map(|w| {
            let n = sinks
                .iter()
                .filter(|j| j.sank >= w[0] && j.sank < w[1])
                .count();
            format!("{}-{}: {n}", w[0], w[1])
        })
        .collect();
    let turned = sinks.iter().map(|j| j.turned).sum::<f64>() / sinks.len().max(1) as f64;
    println!(
        "  sinks of 0.5 m or more by depth (m): {}; their mean turn {turned:.0} degrees",
        counts.join(", ")
    );
    for (q, i, j) in cases.iter().filter(|c| c.2.sank > 2.9) {
        let (r, p, y) = q.euler_angles();
        println!(
            "  on the ground: roll {:.0} pitch {:.0} yaw {:.0}, rotor {}: drift {:.2} m, said {:?}",
            r.to_degrees(),
            p.to_degrees(),
            y.to_degrees(),
            i + 1,
            j.horizontal,
            j.said
        );
    }
    for (q, i, j) in cases
        .iter()
        .filter(|c| c.2.late_off_reference > LOST_ATTITUDE_DEG)
    {
        let (r, p, y) = q.euler_angles();
        println!(
            "  lost the attitude: roll {:.0} pitch {:.0} yaw {:.0}, rotor {}: {:.0} degrees off, {:.2} rad/s, sank {:.2} m",
            r.to_degrees(),
            p.to_degrees(),
            y.to_degrees(),
            i + 1,
            j.late_off_reference,
            j.late_rate,
            j.sank
        );
    }
    Ok(())
}
