//! `omni-sitl`: the octorotor SITL's command line.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use clap::{Parser, Subcommand};
use firmware_sim::scenario::{self, Scenario};

#[derive(Parser)]
#[command(
    name = "omni-sitl",
    version,
    about = "SITL flight stack for the omnidirectional octorotor"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario headless (no network, as fast as possible) and write a CSV.
    Sim {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Output CSV: t,px,py,pz,roll,pitch,yaw,u,v,w,p,q,r,f1..f8,n1..n8.
        #[arg(long)]
        out: PathBuf,
    },
}

fn main() -> anyhow::Result<()> {
    match Cli::parse().command {
        Command::Sim { scenario, out } => sim(&scenario, &out),
    }
}

fn sim(path: &std::path::Path, out: &std::path::Path) -> anyhow::Result<()> {
    let scenario = Scenario::from_file(path)?;
    let file =
        std::fs::File::create(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut w = std::io::BufWriter::new(file);
    writeln!(w, "{}", scenario::csv_header())?;
    let mut result = Ok(());
    let mut stage_ends = Vec::new();
    let mut end = 0;
    for s in &scenario.stages {
        end += s.steps;
        stage_ends.push(end as f64 * scenario.plant.dt);
    }
    let mut summary = Vec::new();
    scenario::run(&scenario, |row| {
        if result.is_ok() {
            result = writeln!(w, "{}", row.csv());
        }
        if stage_ends
            .iter()
            .any(|t| (t - row.t).abs() < 0.5 * scenario.plant.dt)
        {
            summary.push(*row);
        }
    });
    result?;
    w.flush()?;
    println!(
        "{}: {} stages, {:.3} s simulated, frame {:?}, CSV in {}",
        scenario.name,
        scenario.stages.len(),
        scenario.total_steps() as f64 * scenario.plant.dt,
        scenario.frame,
        out.display()
    );
    for (s, r) in scenario.stages.iter().zip(&summary) {
        println!(
            "  end of {:<10} t={:6.3}  p=({:8.3},{:8.3},{:8.3}) m  rpy=({:7.3},{:7.3},{:7.3}) rad  uvw=({:7.3},{:7.3},{:7.3}) m/s  pqr=({:6.3},{:6.3},{:6.3}) rad/s",
            s.name, r.t, r.position[0], r.position[1], r.position[2], r.rpy[0], r.rpy[1], r.rpy[2],
            r.velocity[0], r.velocity[1], r.velocity[2], r.rates[0], r.rates[1], r.rates[2]
        );
    }
    Ok(())
}
