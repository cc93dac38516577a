//! `omni-sitl run`: the SITL on the network. It flies a scenario (by default
//! [`Scenario::idle`]: resting, waiting for commands) through the same core
//! tick as `omni-sitl sim`, with a shell around it that owns the network
//! and the clock: before each tick it drains the links' queues ([`net`]:
//! the sockets themselves are read and written by tokio tasks on a thread of
//! their own), so what a client sent takes effect at that tick boundary;
//! after it, it sends what is due and sleeps until the tick's wall-clock
//! deadline ([`pacer`]). The core stays on this thread, synchronous. Inputs can be recorded with their ticks and
//! replayed ([`recorder`]), which gives the same trajectory bit for bit; the
//! parameter file is the [`param_store`]'s.

pub mod log_server;
pub mod net;
pub mod pacer;
pub mod param_store;
pub mod recorder;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::{SystemTime, UNIX_EPOCH};

use std::cell::Cell;
use std::rc::Rc;

use mavlink::common::{MavCmd, MavMessage, MavResult};
use omni_control::params::MAV_SYS_ID;
use omni_control::Event as FcEvent;
use omni_link::{Gateway, Request, Vitals};
use omni_sim::Tick;

use crate::flight_log::{FlightLog, Logged};
use crate::scenario::{self, Row, Scenario, Shell};
use net::{Io, LinkUrl, Recv, RoundRobin};
use pacer::Pacer;
use param_store::ParamStore;
use recorder::{Input, Kind, Sink};

/// The link whose traffic `--tlog` records (the first: the GCS link by default).
const TLOG_LINK: usize = 0;
/// What `omni-sitl run` was asked for (a vehicle of `N` rotors).
pub struct RunConfig<const N: usize = 8> {
    /// What is flown: a scenario, or [`Scenario::idle`].
    pub scenario: Scenario<N>,
    /// Simulation time per wall time; infinite: as fast as possible.
    pub speed: f64,
    /// The links (URLs), in the order of their numbers.
    pub links: Vec<LinkUrl>,
    /// PX4's instance number: the system id is this + 1 (None: MAV_SYS_ID's, 1 by default).
    pub instance: Option<u32>,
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
    /// Records every received datagram with its tick.
    pub record: Option<PathBuf>,
    /// Replays recorded datagrams at their ticks.
    pub replay: Option<PathBuf>,
    /// The flight as a ULog file (PX4's topics).
    pub ulog: Option<PathBuf>,
    /// Feed PX4's 3-D viewer (Hawkeye) at 127.0.0.1:[`net::url::hawkeye_port`] of the instance.
    pub hawkeye: bool,
}

fn unix_us() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_micros() as u64)
}

/// The network shell around the core tick.
struct Net {
    io: Io,
    reading: RoundRobin,
    gw: Gateway,
    dt: f64,
    stop_at: Option<u64>,
    pacer: Pacer,
    tlog: Sink,
    record: Sink,
    replay: std::iter::Peekable<std::vec::IntoIter<Input>>,
    /// Inputs come from a recording (live sockets are not read).
    replaying: bool,
    params: ParamStore,
    /// Told to each link's first peer.
    boot_warnings: Vec<String>,
    step: u64,
    /// Set to end the run before the next tick (the trajectory's write failed).
    stop: Rc<Cell<bool>>,
    /// When the plant's state turned non-finite, s.
    diverged: Option<f64>,
    /// The ULog files the log protocol serves.
    logs: log_server::LogServer,
    /// The viewer feed's link (it gets its streams only, no events).
    feed: Option<usize>,
}

impl Net {
    fn vitals<const N: usize>(&self, tick: &Tick<N>, t: f64) -> Vitals<N> {
        let (r, b, timing) = (tick.reading(), tick.battery(), self.pacer.timing());
        Vitals {
            t,
            gyro: r.imu.gyro,
            accel: r.imu.accel,
            esc: r.rotor_speeds,
            voltage: b.voltage(),
            current: b.current,
            consumed_mah: b.used_mah,
            remaining: b.remaining(),
            load: timing.load,
            overruns: timing.overruns,
            late_ticks: timing.late,
            longest_tick: timing.longest,
            stalls: timing.stalls,
        }
    }

    fn send(&mut self, link: usize, msg: &MavMessage, to: Option<SocketAddr>) {
        let now = unix_us();
        let bytes = self.gw.encode(link, msg, now);
        self.send_frame(link, &bytes, to, now);
    }

    /// One frame (encoded for the link) to `to`, or the link's peer.
    fn send_frame(&mut self, link: usize, bytes: &[u8], to: Option<SocketAddr>, now: u64) {
        // The tlog is what a ground station on the first link received and
        // sent (every link has its own sequence numbers: all of them in
        // one file read as 95 % loss to mavloss).
        if link == TLOG_LINK {
            recorder::tlog_write(&mut self.tlog, now, bytes);
        }
        self.io.send(link, bytes, to);
    }

    /// One datagram from `from` (None: replayed) on a link.
    fn input<const N: usize>(
        &mut self,
        link: usize,
        bytes: &[u8],
        unix_us: u64,
        from: Option<SocketAddr>,
        tick: &mut Tick<N>,
    ) {
        if link == TLOG_LINK {
            recorder::tlog_write(&mut self.tlog, self::unix_us(), bytes);
        }
        self.record_input(link, Kind::Bytes, bytes, unix_us);
        let v = self.vitals(tick, self.step as f64 * self.dt);
        let got = self
            .gw
            .ingest(link, bytes, unix_us, tick.controller_mut(), &v);
        let first = match from.filter(|_| got.authentic) {
            Some(from) => self.io.heard(link, from),
            None => false,
        };
        for r in &got.replies {
            self.send(link, r, from);
        }
        for f in &got.frames {
            self.send_frame(link, f, from, self::unix_us());
        }
        if first {
            self.tell_boot_warnings(link, from);
        }
        self.serve_requests(from, tick);
    }

    /// One input into the recording (if one is made).
    fn record_input(&mut self, link: usize, kind: Kind, bytes: &[u8], unix_us: u64) {
        if let Some(w) = self.record.as_mut() {
            let rec = Input {
                step: self.step,
                unix_us,
                vehicle: 0,
                link: link as u8,
                kind,
                bytes: bytes.to_vec(),
            };
            let mut bytes = Vec::with_capacity(rec.bytes.len() + 21);
            let _ = recorder::write_input(&mut bytes, &rec); // into memory
            w.write_all(&bytes);
        }
    }

    /// What was wrong at start (a corrupt parameter file), to a new peer.
    fn tell_boot_warnings(&mut self, link: usize, to: Option<SocketAddr>) {
        for w in self.boot_warnings.clone() {
            for m in omni_link::statustext(true, &w) {
                self.send(link, &m, to);
            }
        }
    }

    /// A link starts afresh for a new peer (a TCP connection).
    fn link_opened(&mut self, link: usize) {
        self.gw.reset_link(link);
        self.logs.reset_link(link);
    }

    /// The TCP connections that opened before this tick (a replay refuses live ones).
    fn accept(&mut self) {
        for (k, peer, url) in self.io.accept(!self.replaying) {
            eprintln!(
                "omni-sitl: t = {:.3} s: link {k}: TCP {peer} connected (link URL {url})",
                self.step as f64 * self.dt
            );
            self.link_opened(k);
            self.record_input(k, Kind::Opened, &[], unix_us());
            self.tell_boot_warnings(k, None);
        }
    }

    /// This tick's input from the links' queues, round robin.
    fn read_links<const N: usize>(
        &mut self,
        until: Option<std::time::Instant>,
        tick: &mut Tick<N>,
    ) {
        self.reading.start(self.io.len(), !self.replaying, until);
        while let Some(k) = self.reading.next_link() {
            match self.io.recv(k) {
                Recv::Got(d) => self.input(k, &d.bytes, unix_us(), Some(d.from), tick),
                Recv::Empty => self.reading.close(k),
                Recv::Closed(peer) => {
                    let t = self.step as f64 * self.dt;
                    eprintln!("omni-sitl: t = {t:.3} s: link {k}: TCP {peer} closed");
                    self.reading.close(k);
                }
            }
        }
    }

    /// What the gateway asked of the shell: a rotor of the plant, the file.
    fn serve_requests<const N: usize>(&mut self, from: Option<SocketAddr>, tick: &mut Tick<N>) {
        for req in self.gw.take_requests() {
            match req {
                Request::Rotor { index, failed } => {
                    tick.plant_mut().set_rotor_failed(index, failed)
                }
                Request::Sensor { fix, fault } => tick.sensors_mut().set_fault(fix, fault),
                Request::Storage { link, action, to } => {
                    let t = self.step as f64 * self.dt;
                    let (result, text) = self.params.serve(action, tick.controller_mut(), t);
                    let ack = omni_link::command_ack(MavCmd::MAV_CMD_PREFLIGHT_STORAGE, result, to);
                    self.send(link, &ack, from);
                    let failed = result != MavResult::MAV_RESULT_ACCEPTED;
                    for m in omni_link::statustext(failed, &text) {
                        self.send(link, &m, from);
                    }
                }
                Request::Log { link, request } => {
                    for m in self.logs.serve(link, request, from) {
                        self.send(link, &m, from);
                    }
                }
            }
        }
    }

    /// Telemetry of every link after tick number `steps`.
    fn telemetry<const N: usize>(&mut self, tick: &Tick<N>, said: &[FcEvent], steps: u64) {
        let v = self.vitals(tick, steps as f64 * self.dt);
        let mut events = omni_link::events(said);
        events.extend(self.gw.broadcast(tick.controller()));
        for k in 0..self.io.len() {
            if !self.io.reachable(k) {
                continue;
            }
            let due = self.gw.periodic(k, tick.controller(), &v);
            let told = if self.feed == Some(k) {
                &[][..]
            } else {
                &events[..]
            };
            for m in told.iter().chain(due.iter()) {
                self.send(k, m, None);
            }
            let (data, to) = self.logs.due(k);
            for m in &data {
                self.send(k, m, to);
            }
        }
    }

    /// The logs, for flushing and checking.
    fn logs(&mut self) -> impl Iterator<Item = &mut recorder::Output> {
        [self.tlog.as_mut(), self.record.as_mut()]
            .into_iter()
            .flatten()
    }

    /// Whether the run must end before the next tick: a signal, a failed
    /// write (of a log, or of the trajectory: `stop`).
    fn must_stop(&mut self) -> bool {
        self.stop.get() || crate::signals::stop_requested() || self.logs().any(|w| w.failed())
    }
}

impl<const N: usize> Shell<N> for Net {
    fn before(&mut self, step: u64, tick: &mut Tick<N>) -> bool {
        self.step = step;
        if self.stop_at.is_some_and(|s| step >= s) || self.must_stop() {
            return false;
        }
        let until = self.pacer.begin();
        while let Some(i) = self.replay.next_if(|i| i.step <= step) {
            let k = usize::from(i.link);
            match i.kind {
                Kind::Opened => self.link_opened(k),
                Kind::Bytes => {
                    self.gw.ensure_links(k + 1);
                    self.input(k, &i.bytes, i.unix_us, None, tick);
                }
            }
        }
        // A replay takes its input from the recording alone.
        self.accept();
        self.read_links(until, tick);
        true
    }

    fn after(&mut self, tick: &Tick<N>, said: &[FcEvent]) {
        let steps = self.step + 1;
        self.telemetry(tick, said, steps);
        // Flush the logs ten times a second, so that a killed SITL loses little.
        if steps.is_multiple_of(100) {
            self.logs().for_each(|w| w.flush());
        }
        if let Some(late) = self.pacer.end(steps) {
            let text = format!("host stalled {late:.2} s: pacing re-anchored");
            eprintln!("omni-sitl: t = {:.3} s: {text}", steps as f64 * self.dt);
            for k in 0..self.io.len() {
                for m in omni_link::statustext(true, &text) {
                    self.send(k, &m, None);
                }
            }
        }
    }

    fn refused(&mut self, t: f64, text: String) {
        eprintln!("omni-sitl: t = {t:.3} s: {text}");
    }

    fn diverged(&mut self, t: f64) {
        self.diverged = Some(t);
        let text = omni_link::statustext(true, "simulation diverged: SITL stopped");
        for k in 0..self.io.len() {
            for m in &text {
                self.send(k, m, None);
            }
        }
    }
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
    let mut scenario = cfg.scenario;
    let replaying = cfg.replay.is_some();
    let (params, warning) = ParamStore::open(cfg.params.clone(), &mut scenario.params, replaying);
    if let Some(i) = cfg.instance {
        scenario
            .params
            .set(MAV_SYS_ID, i as i32 + 1)
            .map_err(|e| anyhow::anyhow!("--instance {i}: {e}"))?;
    }
    let dt = scenario.plant.dt;
    let made = Identified {
        links: &cfg.links,
        instance: cfg.instance,
        hawkeye: cfg.hawkeye,
        signing_key: &cfg.signing_key,
    };
    let (gw, io, feed) = open_links(&made, &scenario.params)?;
    let folder = cfg.ulog.as_deref().map(log_server::LogFolder::of);
    let mut gw = gw;
    if let Some(f) = &folder {
        gw.serve_logs(Box::new(f.clone()));
    }
    let replay = match &cfg.replay {
        Some(p) => recorder::read_inputs(p)?,
        None => Vec::new(),
    };
    let mut out = recorder::create(&cfg.out)?;
    if let Some(w) = out.as_mut() {
        w.write_all(format!("{}\n", scenario::csv_header(N)).as_bytes());
    }
    let stop = Rc::new(Cell::new(false));
    let links = io.len();
    let mut net = Net {
        io,
        reading: RoundRobin::default(),
        gw,
        dt,
        stop_at: cfg.duration.map(|d| (d / dt).round() as u64),
        pacer: Pacer::new(cfg.speed, dt),
        tlog: recorder::create(&cfg.tlog)?,
        record: recorder::create_record(&cfg.record)?,
        replay: replay.into_iter().peekable(),
        replaying,
        params,
        boot_warnings: warning.into_iter().collect(),
        step: 0,
        stop: stop.clone(),
        diverged: None,
        logs: log_server::LogServer::new(folder, links),
        feed,
    };
    let mut write_row = |row: &Row<N>| {
        if let Some(w) = out.as_mut() {
            w.write_all(format!("{}\n", row.csv()).as_bytes());
            if w.failed() {
                stop.set(true);
            }
        }
    };
    let sink: Option<&mut dyn FnMut(&Row<N>)> = if cfg.out.is_some() {
        Some(&mut write_row)
    } else {
        None
    };
    let mut log = cfg
        .ulog
        .as_deref()
        .map(|p| FlightLog::create(p, dt))
        .transpose()?;
    let tick = match log.as_mut() {
        Some(log) => {
            let mut logged = Logged {
                shell: &mut net,
                log,
            };
            scenario::fly(&scenario, sink, &mut logged)
        }
        None => scenario::fly(&scenario, sink, &mut net),
    };
    // Every output flushed and checked, whatever ended the run.
    let mut written = out.as_mut().map_or(Ok(()), |w| w.finish());
    if let Some(log) = log.as_mut() {
        written = written.and(log.finish());
    }
    for w in net.logs() {
        written = written.and(w.finish());
    }
    if crate::signals::stop_requested() {
        eprintln!("omni-sitl: stopped by a signal at t = {:.3} s", tick.time());
    }
    summary(&net, &tick);
    written?;
    if let Some(t) = net.diverged {
        anyhow::bail!("the simulation diverged at t = {t:.3} s (state not finite)");
    }

    Ok(())
}

/// What the links and the gateway are made of.
struct Identified<'a> {
    links: &'a [LinkUrl],
    instance: Option<u32>,
    hawkeye: bool,
    signing_key: &'a Option<PathBuf>,
}

/// The gateway (our system id, signing, the viewer feed) and the links
/// opened; the feed's link.
fn open_links(
    cfg: &Identified,
    params: &omni_control::params::Params,
) -> anyhow::Result<(Gateway, Io, Option<usize>)> {
    let mut urls = cfg.links.to_vec();
    if cfg.hawkeye {
        let port = net::url::hawkeye_port(cfg.instance.unwrap_or(0));
        let peer = SocketAddr::from(([127, 0, 0, 1], port));
        urls.push(LinkUrl::Udp { peer, bind: None });
    }
    let (io, slots) = Io::start(&urls)?;
    let mut gw = Gateway::new(io.len());
    let system = params.get(MAV_SYS_ID);
    let id = u8::try_from(system).unwrap_or(0);
    gw.set_system(id)
        .map_err(|e| anyhow::anyhow!("MAV_SYS_ID {system}: {e}"))?;
    let feed = cfg
        .hawkeye
        .then(|| slots.last().copied().flatten())
        .flatten();
    if let Some(k) = feed {
        gw.feed(k);
    }
    if let Some(k) = &cfg.signing_key {
        gw.require_signing(omni_link::signing::read_key(k)?);
        eprintln!("omni-sitl: MAVLink 2 signing required for anything that changes state");
    }
    eprintln!(
        "omni-sitl: MAVLink system {id}, component {}",
        omni_link::COMPONENT_ID
    );
    Ok((gw, io, feed))
}

/// The loop's figures on stderr (paced runs).
fn summary<const N: usize>(net: &Net, tick: &Tick<N>) {
    if !net.pacer.paced() {
        return;
    }
    let t = net.pacer.timing();
    let ticks = (tick.time() / net.dt).round() as u64;
    eprintln!(
        "omni-sitl: {ticks} ticks; {} overran (longest {:.3} ms); {} ended late (worst {:.3} ms); {} host stalls ({:.2} s); frames dropped: {} for signing, {} other, {} in full queues",
        t.overruns,
        t.longest * 1e3,
        t.late,
        t.worst * 1e3,
        t.stalls,
        t.stalled,
        net.gw.dropped(),
        net.gw.dropped_frames(),
        net.io.dropped()
    );
}
