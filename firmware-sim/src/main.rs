//! `omni-sitl`: the octorotor SITL's command line.

mod campaign_cli;

use std::path::PathBuf;

use anyhow::Context;
use clap::{Parser, Subcommand, ValueEnum};
use firmware_sim::run;
use firmware_sim::scenario::{self, Scenario};
use omni_alloc::{Allocator, Method, Weights};
use omni_control::params::Params;
use omni_model::{with_rotor_count, VehicleFile, Wrench, MAX_ROTORS, MIN_ROTORS, RPM};
use serde_json::json;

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
    /// Start the SITL: MAVLink 2 over UDP, like PX4 SITL (GCS link from
    /// port 18570 to 127.0.0.1:14550, API link from 14580 to 127.0.0.1:14540;
    /// each replies to whoever talks to it), and over TCP with --link.
    Run(RunArgs),
    /// Run a scenario headless (no network, as fast as possible) and write a CSV.
    Sim {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Output CSV: t,px,py,pz,roll,pitch,yaw,u,v,w,p,q,r,f1..f8,n1..n8.
        #[arg(long)]
        out: PathBuf,
        /// Also write the flight as a ULog file with PX4's topics (PX4 v1.15 definitions).
        #[arg(long, value_name = "FILE")]
        ulog: Option<PathBuf>,
    },
    /// Allocate one body wrench (FRD, N and N m) to rotor thrusts and speeds.
    Alloc {
        /// Demanded wrench FX,FY,FZ,TX,TY,TZ (body FRD; z is down, so hover is 0,0,-mg,0,0,0).
        #[arg(long, value_parser = six_numbers, allow_hyphen_values = true)]
        wrench: [f64; 6],
        /// Vehicle file (TOML); the embedded paper vehicle if not given.
        #[arg(long)]
        vehicle: Option<PathBuf>,
        /// Allocation method.
        #[arg(long, value_enum, default_value_t = MethodArg::Qp)]
        method: MethodArg,
        /// Per-axis weights of the squared wrench error W1..W6 (QP only).
        #[arg(long, value_parser = six_numbers)]
        weights: Option<[f64; 6]>,
        /// Print JSON: {"method","thrust_n","rpm","achieved","saturated"}.
        #[arg(long)]
        json: bool,
    },
    /// What the vehicle can do: largest pure forces and torques, hover, failures.
    Analyze {
        /// Vehicle file (TOML); the embedded paper vehicle if not given.
        #[arg(long)]
        vehicle: Option<PathBuf>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// Draw the largest pure force over the sphere of directions, and
        /// the rotor sides that hold a hover by body direction, as a PNG.
        #[arg(long)]
        plot: Option<PathBuf>,
    },
    /// Write a vehicle file from a PX4 airframe's geometry (CA_ROTOR_COUNT,
    /// CA_ROTORi_PX..AZ, CT, KM, CA_R_REV in an airframe script or a QGC
    /// parameter file) and what PX4 does not store.
    Px4Vehicle(Px4Args),
    /// Fly a scenario many times with what is uncertain drawn at random
    /// (mass, inertia, rotors, a failure, a push, parameters), on every
    /// core; judge each run and summarise.
    Campaign(campaign_cli::CampaignArgs),
}

/// `omni-sitl px4-vehicle`'s options.
#[derive(clap::Args)]
struct Px4Args {
    /// PX4 parameters: an airframe script (`param set-default ...`), a QGC
    /// .params file, or `NAME VALUE` lines.
    params: PathBuf,
    /// Vehicle mass, kg.
    #[arg(long)]
    mass: f64,
    /// Inertia, kg m^2, body FRD: JXX,JYY,JZZ or all nine, row by row.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    inertia: Vec<f64>,
    /// Built-in propeller whose shape every rotor takes (speed range
    /// scaled to each rotor's CT).
    #[arg(long, default_value = "apc2")]
    propeller: String,
    /// Motor time constant, s.
    #[arg(long, default_value_t = 0.02)]
    motor_time_constant: f64,
    /// Rotor (bell and propeller) inertia, kg m^2.
    #[arg(long, default_value_t = 2e-5)]
    rotor_inertia: f64,
    /// Height of the centre above the ground at rest, m.
    #[arg(long, default_value_t = 0.1)]
    contact_height: f64,
    /// Vehicle name (the parameter file's stem if not given).
    #[arg(long)]
    name: Option<String>,
    /// Output vehicle file (TOML); standard output if not given.
    #[arg(long)]
    out: Option<PathBuf>,
}

/// `omni-sitl run`'s options.
#[derive(clap::Args)]
struct RunArgs {
    /// Vehicle file (TOML); the embedded paper vehicle if not given.
    #[arg(long)]
    vehicle: Option<PathBuf>,
    /// Simulation time per wall time (1: real time).
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Another link: `udp://HOST:PORT` (sends there until someone talks to
    /// it), `udpin://HOST:PORT` (listens there), `tcp://HOST:PORT` (connects
    /// there), `tcpin://HOST:PORT` (serves TCP there, each client a link).
    #[arg(long = "link", value_name = "URL")]
    links: Vec<String>,
    /// PX4 SITL's instance number: system id I + 1, GCS link from port
    /// 18570 + I to 14550, API link from 14580 + I to 14540 + I (14549 from
    /// instance 10 on).
    #[arg(long, value_name = "I")]
    instance: Option<u32>,
    /// Fly N vehicles in this process on one clock: instances I to I + N - 1
    /// (I: --instance, 0 by default), each with its own links, parameters and
    /// logs, 3 m apart eastwards; a --link says whose it is (`I=URL`).
    #[arg(long, value_name = "N", default_value_t = 1)]
    count: u32,
    /// Fly the vehicles of this fleet file (TOML: `[[vehicle]]` with
    /// instance, file, start = [north, east] m, yaw deg, links).
    #[arg(long, value_name = "FILE", conflicts_with_all = ["vehicle", "scenario", "count", "instance"])]
    fleet: Option<PathBuf>,
    /// Only the --link links, not the default GCS and API ones.
    #[arg(long)]
    no_default_links: bool,
    /// Write every message sent and received as a .tlog (as MAVProxy does).
    #[arg(long)]
    tlog: Option<PathBuf>,
    /// Stop after this many seconds of simulation time.
    #[arg(long)]
    duration: Option<f64>,
    /// Parameter file (`NAME = value` lines) loaded at start (a corrupt
    /// one is reported and the defaults fly); MAV_CMD_PREFLIGHT_STORAGE
    /// reads (0) and writes (1) it.
    #[arg(long)]
    params: Option<PathBuf>,
    /// Fly this scenario (as `sim` does) with the network live; stops at its end.
    #[arg(long, conflicts_with = "vehicle")]
    scenario: Option<PathBuf>,
    /// Require MAVLink 2 signing with this key (a file of 64 hex digits)
    /// for every message that changes state; sign what is sent.
    #[arg(long, value_name = "FILE")]
    signing_key: Option<PathBuf>,
    /// Write the trajectory as `sim` does (same columns, NED).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Record every received datagram with its tick, for --replay.
    #[arg(long)]
    record: Option<PathBuf>,
    /// Feed datagrams recorded with --record at their ticks.
    #[arg(long)]
    replay: Option<PathBuf>,
    /// Write the flight as a ULog file with PX4's topics (PX4 v1.15
    /// definitions); the log protocol serves every .ulg file in its folder.
    #[arg(long, value_name = "FILE")]
    ulog: Option<PathBuf>,
    /// Feed PX4's 3-D viewer (Hawkeye) as PX4 does: HIL_STATE_QUATERNION and
    /// GLOBAL_POSITION_INT at 50 Hz, HEARTBEAT and HOME_POSITION, to 127.0.0.1:19410.
    #[arg(long)]
    hawkeye: bool,
}

#[derive(Clone, Copy, ValueEnum)]
enum MethodArg {
    /// Constrained QP (Clarabel), exact.
    Qp,
    /// Pseudo-inverse, clipped to the rotor bounds.
    Pinv,
}

fn six_numbers(s: &str) -> Result<[f64; 6], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>().map_err(|e| format!("`{x}`: {e}")))
        .collect::<Result<_, _>>()?;
    v.try_into()
        .map_err(|v: Vec<f64>| format!("expected 6 comma-separated numbers, got {}", v.len()))
}

/// The vehicle file given, or the embedded default's.
fn vehicle_file(path: &Option<PathBuf>) -> anyhow::Result<VehicleFile> {
    Ok(match path {
        Some(p) => VehicleFile::read(p)?,
        None => VehicleFile::paper_default(),
    })
}

/// A count of rotors this build does not fly, as an error naming `what`.
fn unsupported(what: &std::path::Path, n: usize) -> anyhow::Error {
    anyhow::anyhow!(
        "{}: the vehicle has {n} rotors: omni-sitl flies vehicles of {MIN_ROTORS} to {MAX_ROTORS} rotors",
        what.display()
    )
}

fn main() -> std::process::ExitCode {
    firmware_sim::signals::install();
    match run(Cli::parse().command) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("omni-sitl: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Sim {
            scenario,
            out,
            ulog,
        } => {
            let n = scenario::rotor_count(&scenario)?;
            let ulog = ulog.as_deref();
            with_rotor_count!(n, N => sim::<N>(&scenario, &out, ulog), Err(unsupported(&scenario, n)))
        }
        Command::Run(args) => run_sitl(args),
        Command::Alloc {
            wrench,
            vehicle,
            method,
            weights,
            json,
        } => {
            let file = vehicle_file(&vehicle)?;
            let n = file.rotor_count();
            with_rotor_count!(n, N => alloc::<N>(wrench, &file, method, weights, json), Err(file.unsupported_count().into()))
        }
        Command::Analyze {
            vehicle,
            json,
            plot,
        } => {
            let file = vehicle_file(&vehicle)?;
            let n = file.rotor_count();
            with_rotor_count!(n, N => firmware_sim::report::analyze::<N>(&file, json, plot.as_deref()), Err(file.unsupported_count().into()))
        }
        Command::Px4Vehicle(args) => px4_vehicle(args),
        Command::Campaign(args) => campaign_cli::campaign(args),
    }
}

/// `omni-sitl px4-vehicle`: converts, then loads what it wrote (so that a
/// geometry that is not fully actuated is refused with its reason).
fn px4_vehicle(a: Px4Args) -> anyhow::Result<()> {
    use omni_model::px4;
    let origin = a.params.display().to_string();
    let src =
        std::fs::read_to_string(&a.params).with_context(|| format!("cannot read {origin}"))?;
    let rotors = px4::rotors(&px4::parse_params(&src, &origin)?, &origin)?;
    let j = &a.inertia;
    let inertia = match j.len() {
        3 => [[j[0], 0.0, 0.0], [0.0, j[1], 0.0], [0.0, 0.0, j[2]]],
        9 => [[j[0], j[1], j[2]], [j[3], j[4], j[5]], [j[6], j[7], j[8]]],
        n => anyhow::bail!("--inertia takes 3 (diagonal) or 9 numbers, got {n}"),
    };
    let propeller = omni_model::file::builtin_propellers()
        .into_iter()
        .find(|p| p.name == a.propeller)
        .with_context(|| {
            format!(
                "unknown propeller `{}` (built in: apc1, apc2, apc3)",
                a.propeller
            )
        })?;
    let stem = a
        .params
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned());
    let inputs = px4::Px4Inputs {
        name: a.name.or(stem).unwrap_or_else(|| "px4-vehicle".into()),
        mass: a.mass,
        inertia,
        propeller,
        motor_time_constant: a.motor_time_constant,
        rotor_inertia: a.rotor_inertia,
        contact_height: a.contact_height,
    };
    let text = px4::vehicle_toml(&rotors, &inputs, &origin);
    let file = VehicleFile::parse(
        text.clone(),
        &format!("the vehicle converted from {origin}"),
    )?;
    let n = file.rotor_count();
    with_rotor_count!(n, N => file.vehicle::<N>().map(|_| ())?, return Err(file.unsupported_count().into()));
    match &a.out {
        Some(path) => std::fs::write(path, &text)
            .with_context(|| format!("cannot write {}", path.display()))?,
        None => print!("{text}"),
    }
    Ok(())
}

/// `omni-sitl run`: the vehicle's rotor count chooses the build of the core.
fn run_sitl(a: RunArgs) -> anyhow::Result<()> {
    if let Some(path) = &a.fleet {
        let entries = run::fleet_file::read(path)?;
        let n = entries[0].vehicle.rotor_count();
        let what = path.clone();
        return with_rotor_count!(n, N => {
            let vehicles = run::members::of_fleet::<N>(&entries, !a.no_default_links, &a.links)?;
            run::run(run_config(a, vehicles))
        }, Err(unsupported(&what, n)));
    }
    let file = vehicle_file(&a.vehicle)?;
    let n = match &a.scenario {
        Some(path) => scenario::rotor_count(path)?,
        None => file.rotor_count(),
    };
    let what = a.scenario.clone().or(a.vehicle.clone()).unwrap_or_default();
    with_rotor_count!(n, N => run_with::<N>(a, &file), Err(unsupported(&what, n)))
}

fn run_with<const N: usize>(a: RunArgs, file: &VehicleFile) -> anyhow::Result<()> {
    let flown = match &a.scenario {
        Some(path) => Scenario::<N>::from_file(path)?,
        None => Scenario::idle(file.vehicle::<N>()?, Params::default(), u64::MAX),
    };
    let defaults = !a.no_default_links;
    let vehicles = if flown.fleet.is_empty() {
        run::members::of_count(&flown, a.instance, a.count, defaults, &a.links)?
    } else if a.count > 1 || a.instance.is_some() {
        anyhow::bail!("the scenario describes its fleet: --count and --instance do not apply");
    } else {
        run::members::of_scenario(&flown, defaults, &a.links)?
    };
    run::run(run_config(a, vehicles))
}

/// The run of these vehicles as the options say.
fn run_config<const N: usize>(a: RunArgs, vehicles: Vec<run::Member<N>>) -> run::RunConfig<N> {
    run::RunConfig {
        vehicles,
        speed: a.speed,
        tlog: a.tlog,
        duration: a.duration,
        params: a.params,
        signing_key: a.signing_key,
        out: a.out,
        record: a.record,
        replay: a.replay,
        ulog: a.ulog,
        hawkeye: a.hawkeye,
    }
}

fn alloc<const N: usize>(
    wrench: [f64; 6],
    file: &VehicleFile,
    method: MethodArg,
    weights: Option<[f64; 6]>,
    as_json: bool,
) -> anyhow::Result<()> {
    let v = file.vehicle::<N>()?;
    let method = match method {
        MethodArg::Qp => Method::Qp,
        MethodArg::Pinv => Method::Pinv,
    };
    let mut a = Allocator::new(&v, method);
    if let Some(w) = weights {
        a.set_weights(Weights::from(w))?;
    }
    let r = a.allocate(&Wrench::from(wrench))?;
    let rpm: Vec<f64> = (r.speed / RPM).iter().copied().collect();
    if as_json {
        let out = json!({
            "method": method.name(),
            "thrust_n": r.thrust.as_slice(),
            "rpm": rpm,
            "achieved": r.achieved.as_slice(),
            "saturated": r.saturated,
        });
        println!("{out}");
    } else {
        println!("method {}  saturated {}", method.name(), r.saturated);
        for (i, (t, n)) in r.thrust.iter().zip(&rpm).enumerate() {
            println!("  rotor {}: {t:9.4} N  {n:9.1} rpm", i + 1);
        }
        let f = |x: &[f64]| {
            x.iter()
                .map(|v| format!("{v:.4}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        println!("  demanded [{}]", f(&wrench));
        println!("  achieved [{}]", f(r.achieved.as_slice()));
    }
    Ok(())
}

/// `omni-sitl sim`: the scenario, or each vehicle of its fleet one after
/// the other (each its own CSV and ULog, named with its instance).
fn sim<const N: usize>(
    path: &std::path::Path,
    out: &std::path::Path,
    ulog: Option<&std::path::Path>,
) -> anyhow::Result<()> {
    let scenario = Scenario::<N>::from_file(path)?;
    if scenario.fleet.is_empty() {
        return sim_one(&scenario, out, ulog);
    }
    for (i, one) in scenario.fleet_scenarios() {
        println!("vehicle of instance {i}:");
        let out = run::per_vehicle(&Some(out.to_path_buf()), i, true).unwrap_or_default();
        let ulog = run::per_vehicle(&ulog.map(|p| p.to_path_buf()), i, true);
        sim_one(&one, &out, ulog.as_deref())?;
    }
    Ok(())
}

/// One vehicle's headless flight: its CSV, its ULog, a summary per stage.
fn sim_one<const N: usize>(
    scenario: &Scenario<N>,
    out: &std::path::Path,
    ulog: Option<&std::path::Path>,
) -> anyhow::Result<()> {
    let mut w = firmware_sim::run::recorder::Output::create(out)?;
    let mut log = ulog
        .map(|p| firmware_sim::flight_log::FlightLog::create(p, scenario.plant.dt))
        .transpose()?;
    w.write_all(format!("{}\n", scenario::csv_header(N)).as_bytes());
    let mut stage_ends = Vec::new();
    let mut end = 0;
    for s in &scenario.stages {
        end += s.steps;
        stage_ends.push(end as f64 * scenario.plant.dt);
    }
    let mut summary = Vec::new();
    // A write error stops the run at once (a full disk is not filled on).
    let stop = std::rc::Rc::new(std::cell::Cell::new(false));
    let outcome = scenario::run_until(
        scenario,
        |row| {
            w.write_all(format!("{}\n", row.csv()).as_bytes());
            stop.set(w.failed());
            if stage_ends
                .iter()
                .any(|t| (t - row.t).abs() < 0.5 * scenario.plant.dt)
            {
                summary.push(*row);
            }
        },
        stop.clone(),
        log.as_mut(),
    );
    // Both outputs flushed and checked before either error is reported.
    let logged = log.as_mut().map_or(Ok(()), |l| l.finish());
    w.finish()?;
    logged?;
    if let Some(t) = outcome.diverged {
        anyhow::bail!("the simulation diverged at t = {t:.3} s (state not finite)");
    }
    if firmware_sim::signals::stop_requested() {
        println!("stopped by a signal at t = {:.3} s", outcome.tick.time());
    }
    for (t, text) in &outcome.events {
        println!("  [{t:7.3} s] {text}");
    }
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
