//! `omni-sitl run`: the SITL on the network, one vehicle or a fleet on one
//! simulation clock. Each vehicle flies a scenario (by default
//! [`Scenario::idle`]: resting, waiting for commands) through the same core
//! tick as `omni-sitl sim`, with a shell around it ([`shell::Net`], made by
//! [`seat::Seat`]) that owns its links: before each tick it drains their
//! queues ([`net`]: the sockets themselves are read and written by tokio
//! tasks on a thread of their own), so what a client sent takes effect at
//! that tick boundary; after it, it sends what is due. The loop here steps
//! every vehicle one tick, then sleeps until the tick's wall-clock deadline
//! ([`pacer`]). The core stays on this thread, synchronous. Inputs can be
//! recorded with their ticks (every vehicle's in one file) and replayed
//! ([`recorder`]), which gives the same trajectories bit for bit; the
//! parameter file is the [`param_store`]'s.

pub mod fleet_file;
pub mod log_server;
pub mod members;
pub mod net;
pub mod pacer;
pub mod param_store;
pub mod recorder;
pub mod seat;
pub mod shell;

use std::cell::Cell;
use std::path::{Path, PathBuf};
use std::rc::Rc;

use omni_sim::Tick;

use crate::flight_log::{FlightLog, Logged};
use crate::scenario::{self, Flight, Row, Scenario};
use net::LinkUrl;
use pacer::Pacer;
use recorder::{Input, Output, Sink};
use seat::Seat;
use shell::Net;

/// One vehicle of a run.
pub struct Member<const N: usize = 8> {
    /// What it flies: a scenario, or [`Scenario::idle`].
    pub scenario: Scenario<N>,
    /// PX4's instance number: the system id is this + 1 (None: MAV_SYS_ID's, 1 by default).
    pub instance: Option<u32>,
    /// Its links (URLs), in the order of their numbers.
    pub links: Vec<LinkUrl>,
    /// Its start north and east of the fleet's origin, m.
    pub start: [f64; 2],
}

/// What `omni-sitl run` was asked for (vehicles of `N` rotors).
pub struct RunConfig<const N: usize = 8> {
    /// The vehicles, at least one; with more than one, each file below is
    /// one per vehicle, named by [`per_vehicle`].
    pub vehicles: Vec<Member<N>>,
    /// Simulation time per wall time; infinite: as fast as possible.
    pub speed: f64,
    /// Telemetry log of every message sent and received.
    pub tlog: Option<PathBuf>,
    /// Stop after this much simulation time, s.
    pub duration: Option<f64>,
    /// Parameter file loaded at start, read and written by MAV_CMD_PREFLIGHT_STORAGE.
    pub params: Option<PathBuf>,
    /// MAVLink 2 signing key file (64 hex digits).
    pub signing_key: Option<PathBuf>,
    /// Trajectory CSV (the columns of `omni-sitl sim`).
    pub out: Option<PathBuf>,
    /// Records every received datagram with its tick (one file for the fleet).
    pub record: Option<PathBuf>,
    /// Replays recorded datagrams at their ticks.
    pub replay: Option<PathBuf>,
    /// The flight as a ULog file (PX4's topics).
    pub ulog: Option<PathBuf>,
    /// Feed PX4's 3-D viewer (Hawkeye) at 127.0.0.1:[`net::url::hawkeye_port`] of the instance.
    pub hawkeye: bool,
}

/// A fleet's file for the vehicle of instance `i`: `DIR/NAME-I.EXT`
/// (`flight.csv` -> `flight-2.csv`); a single vehicle's is the path itself.
pub fn per_vehicle(path: &Option<PathBuf>, i: u32, fleet: bool) -> Option<PathBuf> {
    let p = path.as_ref()?;
    if !fleet {
        return Some(p.clone());
    }
    let stem = p.file_stem().map_or("".into(), |s| s.to_string_lossy());
    let name = match p.extension() {
        Some(e) => format!("{stem}-{i}.{}", e.to_string_lossy()),
        None => format!("{stem}-{i}"),
    };
    Some(p.with_file_name(name))
}

/// A trajectory CSV that stops the run on a write error.
struct CsvOut {
    w: Sink,
    stop: Rc<Cell<bool>>,
}

impl CsvOut {
    fn create<const N: usize>(
        path: &Option<PathBuf>,
        stop: Rc<Cell<bool>>,
    ) -> anyhow::Result<CsvOut> {
        let mut w = recorder::create(path)?;
        if let Some(w) = w.as_mut() {
            w.write_all(format!("{}\n", scenario::csv_header(N)).as_bytes());
        }
        Ok(CsvOut { w, stop })
    }

    fn write<const N: usize>(&mut self, row: &Row<N>) {
        if let Some(w) = self.w.as_mut() {
            w.write_all(format!("{}\n", row.csv()).as_bytes());
            if w.failed() {
                self.stop.set(true);
            }
        }
    }
}

/// Every vehicle's inputs of a recording, or why it does not fit this run.
fn replays(path: &Path, vehicles: usize) -> anyhow::Result<Vec<Vec<Input>>> {
    let mut out: Vec<Vec<Input>> = (0..vehicles).map(|_| Vec::new()).collect();
    for i in recorder::read_inputs(path)? {
        let k = usize::from(i.vehicle);
        let Some(v) = out.get_mut(k) else {
            anyhow::bail!(
                "{}: inputs for vehicle {k}, and this run has {vehicles} (--count)",
                path.display()
            );
        };
        v.push(i);
    }
    Ok(out)
}

/// Runs the SITL until the scenario or the duration ends (or forever).
pub fn run<const N: usize>(cfg: RunConfig<N>) -> anyhow::Result<()> {
    if !(cfg.speed > 0.0) {
        anyhow::bail!("--speed must be a positive number, got {}", cfg.speed);
    }
    if let Some(d) = cfg.duration {
        if !(d > 0.0 && d.is_finite()) {
            anyhow::bail!("--duration must be a positive number of seconds, got {d}");
        }
    }
    let count = cfg.vehicles.len();
    if count == 0 || count > usize::from(u8::MAX) {
        anyhow::bail!("a run flies 1 to 255 vehicles, not {count}");
    }
    let fleet = count > 1;
    let mut replay = match &cfg.replay {
        Some(p) => replays(p, count)?.into_iter().map(Some).collect(),
        None => vec![None; count],
    };
    let stop = Rc::new(Cell::new(false));
    let folder = cfg.ulog.as_deref().map(log_server::LogFolder::of);
    let (mut scenarios, mut nets, mut csvs, mut ulogs) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (k, m) in cfg.vehicles.into_iter().enumerate() {
        let mut scenario = m.scenario;
        let dt = scenario.plant.dt;
        let i = m.instance.unwrap_or(0);
        let seat = Seat {
            vehicle: k as u8,
            instance: m.instance,
            links: m.links,
            hawkeye: cfg.hawkeye,
            signing_key: cfg.signing_key.as_deref(),
            params: per_vehicle(&cfg.params, i, fleet),
            tlog: per_vehicle(&cfg.tlog, i, fleet),
            ulog_folder: folder.clone(),
            replay: replay[k].take(),
            recording: cfg.record.is_some(),
            stop_at: cfg.duration.map(|d| (d / dt).round() as u64),
            stop: stop.clone(),
            start: m.start,
        };
        nets.push(seat.open(&mut scenario.params, dt)?);
        csvs.push(CsvOut::create::<N>(
            &per_vehicle(&cfg.out, i, fleet),
            stop.clone(),
        )?);
        let ulog = per_vehicle(&cfg.ulog, i, fleet);
        ulogs.push(
            ulog.as_deref()
                .map(|p| FlightLog::create(p, dt))
                .transpose()?,
        );
        scenarios.push(scenario);
    }
    let mut record = recorder::create_record(&cfg.record)?;
    let dt = scenarios[0].plant.dt;
    let mut pacer = Pacer::new(cfg.speed, dt);
    let ticks = {
        let has_out = cfg.out.is_some();
        let mut sinks: Vec<_> = csvs
            .iter_mut()
            .map(|c| move |row: &Row<N>| c.write(row))
            .collect();
        let mut flights: Vec<Flight<N>> = scenarios
            .iter()
            .zip(sinks.iter_mut())
            .map(|(s, f)| Flight::new(s, has_out.then_some(f as &mut dyn FnMut(&Row<N>))))
            .collect();
        fly_fleet(&mut flights, &mut nets, &mut ulogs, &mut pacer, &mut record);
        nets.iter_mut().for_each(Net::close_links);
        flights
            .into_iter()
            .map(|f| f.tick)
            .collect::<Vec<Tick<N>>>()
    };
    // Every output flushed and checked, whatever ended the run.
    let mut written: anyhow::Result<()> = Ok(());
    for c in &mut csvs {
        written = written.and(c.w.as_mut().map_or(Ok(()), Output::finish));
    }
    for log in ulogs.iter_mut().flatten() {
        written = written.and(log.finish());
    }
    for w in nets
        .iter_mut()
        .flat_map(|n| n.logs())
        .chain(record.as_mut())
    {
        written = written.and(w.finish());
    }
    let t = ticks[0].time();
    if crate::signals::stop_requested() {
        eprintln!("omni-sitl: stopped by a signal at t = {t:.3} s");
    }
    summary(&pacer, &nets, (t / dt).round() as u64);
    written?;
    if let Some((k, t)) = nets
        .iter()
        .enumerate()
        .find_map(|(k, n)| n.diverged.map(|t| (k, t)))
    {
        anyhow::bail!("vehicle {k}'s simulation diverged at t = {t:.3} s (state not finite)");
    }
    Ok(())
}

/// Every vehicle one tick at a time on one clock, until one of them ends
/// (the scenario, the duration, a signal, a failed write, divergence).
fn fly_fleet<const N: usize>(
    flights: &mut [Flight<N>],
    nets: &mut [Net],
    ulogs: &mut [Option<FlightLog>],
    pacer: &mut Pacer,
    record: &mut Sink,
) {
    let mut steps = 0u64;
    loop {
        let until = pacer.begin();
        for ((flight, net), ulog) in flights
            .iter_mut()
            .zip(nets.iter_mut())
            .zip(ulogs.iter_mut())
        {
            net.until = until;
            net.timing = pacer.timing();
            let going = match ulog {
                Some(log) => flight.step(&mut Logged {
                    shell: &mut *net,
                    log,
                }),
                None => flight.step(net),
            };
            if !going {
                return;
            }
        }
        // The tick's inputs, vehicle by vehicle, into the one recording.
        for net in nets.iter_mut() {
            if let (Some(w), Some(buf)) = (record.as_mut(), net.record.as_mut()) {
                w.write_all(buf);
                buf.clear();
            }
        }
        steps += 1;
        if steps.is_multiple_of(100) {
            record.iter_mut().for_each(Output::flush);
        }
        if record.as_ref().is_some_and(Output::failed) {
            return;
        }
        if let Some(late) = pacer.end(steps) {
            let text = format!("host stalled {late:.2} s: pacing re-anchored");
            eprintln!("omni-sitl: t = {:.3} s: {text}", steps as f64 * pacer.dt());
            nets.iter_mut().for_each(|n| n.tell_all(&text));
        }
    }
}

/// The loop's figures on stderr (paced runs).
fn summary(pacer: &Pacer, nets: &[Net], ticks: u64) {
    if !pacer.paced() {
        return;
    }
    let t = pacer.timing();
    eprintln!(
        "omni-sitl: {ticks} ticks; {} overran (longest {:.3} ms); {} ended late (worst {:.3} ms); {} host stalls ({:.2} s)",
        t.overruns,
        t.longest * 1e3,
        t.late,
        t.worst * 1e3,
        t.stalls,
        t.stalled,
    );
    for (k, n) in nets.iter().enumerate() {
        let (signing, other, queues) = n.dropped();
        eprintln!("omni-sitl: vehicle {k}: frames dropped: {signing} for signing, {other} other, {queues} in full queues");
    }
}
