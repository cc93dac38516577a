//! `omni-sitl run`: the SITL on the network. It flies a scenario (by default
//! [`Scenario::idle`]: resting, waiting for commands) through the same core
//! tick as `omni-sitl sim`, with a shell around it that owns the network
//! and the clock: before each tick it drains every link's UDP socket (non-
//! blocking, round robin, at most [`DATAGRAMS_PER_TICK`] per link and
//! [`INPUT_SHARE`] of the tick's slot), so what a client sent
//! takes effect at that tick boundary; after it, it sends what is due and
//! sleeps until the tick's wall-clock deadline (`speed` times faster than
//! real time). No threads, no async runtime. Inputs can be recorded with
//! their ticks and replayed, which gives the same trajectory bit for bit.

use std::io::{BufWriter, Read, Write};
use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::Context;
use mavlink::common::{MavMessage, MavResult};
use omni_control::params::{ParamError, Params, SPECS};
use omni_control::{Event as FcEvent, FlightController};
use omni_link::{Gateway, Request, Vitals};
use omni_plant::battery::Battery;
use omni_plant::sensors::Reading;
use omni_plant::Plant;

use crate::scenario::{self, Row, Scenario, Shell};

/// At most this many datagrams are read per link per tick (64,000 a second
/// at 1 kHz): a flood waits in the socket buffer instead of starving the loop.
pub const DATAGRAMS_PER_TICK: usize = 64;

/// Share of a tick's slot of wall time that reading input may use (paced runs).
pub const INPUT_SHARE: f64 = 0.3;

/// What `omni-sitl run` was asked for.
pub struct RunConfig {
    /// What is flown: a scenario, or [`Scenario::idle`].
    pub scenario: Scenario,
    /// Simulation time per wall time; infinite: as fast as possible.
    pub speed: f64,
    /// Where each link sends until someone talks to it.
    pub links: Vec<SocketAddr>,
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
}

struct Link {
    socket: UdpSocket,
    peer: SocketAddr,
    /// Nobody has talked to this link yet.
    silent: bool,
}

/// One recorded input: tick, wall clock (us since the Unix epoch), link, bytes.
struct Input {
    step: u64,
    unix_us: u64,
    link: u8,
    bytes: Vec<u8>,
}

fn unix_us() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_micros() as u64)
}

/// Input record: `step u64 | unix_us u64 | link u8 | length u16 | bytes`, little endian.
fn write_input(w: &mut impl Write, i: &Input) -> std::io::Result<()> {
    w.write_all(&i.step.to_le_bytes())?;
    w.write_all(&i.unix_us.to_le_bytes())?;
    w.write_all(&[i.link])?;
    w.write_all(&(i.bytes.len() as u16).to_le_bytes())?;
    w.write_all(&i.bytes)
}

fn read_inputs(path: &Path) -> anyhow::Result<Vec<Input>> {
    let mut data = Vec::new();
    std::fs::File::open(path)
        .and_then(|mut f| f.read_to_end(&mut data))
        .with_context(|| format!("cannot read {}", path.display()))?;
    let mut out = Vec::new();
    let mut at = 0usize;
    while at < data.len() {
        let head = data
            .get(at..at + 19)
            .with_context(|| format!("{}: record at byte {at} is cut short", path.display()))?;
        let u64_at = |k: usize| {
            let mut b = [0u8; 8];
            b.copy_from_slice(&head[k..k + 8]);
            u64::from_le_bytes(b)
        };
        let len = usize::from(u16::from_le_bytes([head[17], head[18]]));
        let bytes = data
            .get(at + 19..at + 19 + len)
            .with_context(|| format!("{}: record at byte {at} is cut short", path.display()))?;
        let input = Input {
            step: u64_at(0),
            unix_us: u64_at(8),
            link: head[16],
            bytes: bytes.to_vec(),
        };
        if out.last().is_some_and(|p: &Input| p.step > input.step) {
            anyhow::bail!("{}: record at byte {at} goes back in time", path.display());
        }
        out.push(input);
        at += 19 + len;
    }
    Ok(out)
}

/// Tick timing in paced mode. A tick overruns when its work (inputs,
/// controller, plant, outputs: wall time from its start to its end) takes
/// longer than its slot. It is late when it ends after its slot, also when
/// it started late (the OS or the host did not wake us in time).
#[derive(Debug, Default, Clone, Copy)]
struct Timing {
    /// Ticks whose work took longer than one slot.
    overruns: u64,
    /// Longest work of a tick, s.
    longest: f64,
    /// Ticks that ended after their slot.
    late: u64,
    /// Worst lateness, s.
    worst: f64,
    /// Wall time spent working in the current window, s.
    busy: f64,
    /// Share of wall time busy over the last window.
    load: f64,
}

/// The network shell around the core tick.
struct Net {
    links: Vec<Link>,
    gw: Gateway,
    speed: f64,
    dt: f64,
    stop_at: Option<u64>,
    battery: Battery,
    reading: Option<Reading>,
    tlog: Option<BufWriter<std::fs::File>>,
    record: Option<BufWriter<std::fs::File>>,
    replay: std::iter::Peekable<std::vec::IntoIter<Input>>,
    params_file: Option<PathBuf>,
    /// The parameter file was corrupt at the last read: it is kept aside before a write.
    params_corrupt: bool,
    /// When the last storage request was served, s (simulation time).
    storage_at: f64,
    /// Inputs come from a recording (live sockets are not read).
    replaying: bool,
    /// Told to each link's first peer.
    boot_warnings: Vec<String>,
    start: Instant,
    /// When the tick's work began.
    tick_start: Instant,
    step: u64,
    /// Ticks done.
    ticks: u64,
    timing: Timing,
    /// Receive buffer and which links may still have input this tick
    /// (kept between ticks: no allocation per tick).
    buf: Vec<u8>,
    open: Vec<bool>,
}

impl Net {
    fn vitals(&self, t: f64) -> Vitals {
        let r = self.reading.as_ref();
        Vitals {
            t,
            gyro: r.map_or_else(Default::default, |r| r.imu.gyro),
            accel: r.map_or_else(Default::default, |r| r.imu.accel),
            esc: r.map_or_else(Default::default, |r| r.rotor_speeds),
            voltage: self.battery.voltage(),
            current: self.battery.current,
            consumed_mah: self.battery.used_mah,
            remaining: self.battery.remaining(),
            load: self.timing.load,
            overruns: self.timing.overruns,
            late_ticks: self.timing.late,
            longest_tick: self.timing.longest,
        }
    }

    fn send(&mut self, link: usize, msg: &MavMessage, to: Option<SocketAddr>) {
        let bytes = self.gw.encode(link, msg, unix_us());
        tlog_write(&mut self.tlog, &bytes);
        if let Some(l) = self.links.get(link) {
            // Nobody listening is normal for a SITL: ignore send errors.
            let _ = l.socket.send_to(&bytes, to.unwrap_or(l.peer));
        }
    }

    /// One datagram from `from` (None: replayed) on a link.
    fn input(
        &mut self,
        link: usize,
        bytes: &[u8],
        unix_us: u64,
        from: Option<SocketAddr>,
        fc: &mut FlightController,
        plant: &mut Plant,
    ) {
        tlog_write(&mut self.tlog, bytes);
        if let Some(w) = self.record.as_mut() {
            let rec = Input {
                step: self.step,
                unix_us,
                link: link as u8,
                bytes: bytes.to_vec(),
            };
            let _ = write_input(w, &rec);
        }
        let v = self.vitals(self.step as f64 * self.dt);
        let got = self.gw.ingest(link, bytes, unix_us, fc, &v);
        let first =
            got.authentic && from.is_some() && self.links.get(link).is_some_and(|l| l.silent);
        if got.authentic {
            if let (Some(l), Some(from)) = (self.links.get_mut(link), from) {
                l.peer = from;
                l.silent = false;
            }
        }
        for r in &got.replies {
            self.send(link, r, from);
        }
        if first {
            for w in self.boot_warnings.clone() {
                self.send(link, &omni_link::statustext(true, &w), from);
            }
        }
        for req in self.gw.take_requests() {
            match req {
                Request::Rotor { index, failed } => plant.set_rotor_failed(index, failed),
                Request::Storage { link, action } => {
                    let (result, text) = self.storage(action, fc);
                    let ack = omni_link::command_ack(
                        mavlink::common::MavCmd::MAV_CMD_PREFLIGHT_STORAGE,
                        result,
                    );
                    self.send(link, &ack, from);
                    let failed = result != MavResult::MAV_RESULT_ACCEPTED;
                    self.send(link, &omni_link::statustext(failed, &text), from);
                }
            }
        }
    }

    /// MAV_CMD_PREFLIGHT_STORAGE: 0 read the file, 1 write it, 2 defaults;
    /// at most one a second of simulation time (file I/O runs in the tick).
    fn storage(&mut self, action: u8, fc: &mut FlightController) -> (MavResult, String) {
        if fc.armed() {
            // Checked again: an ARM later in the same datagram came first.
            return (
                MavResult::MAV_RESULT_DENIED,
                "parameter storage refused while armed".into(),
            );
        }
        let t = self.step as f64 * self.dt;
        if t - self.storage_at < STORAGE_EVERY_S {
            return (
                MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
                "parameter storage: one request a second".into(),
            );
        }
        self.storage_at = t;
        let apply = |fc: &mut FlightController, p: &Params| {
            for (spec, value) in p.iter() {
                // Every value of a Params is valid: set cannot fail here.
                let _ = fc.set_param(spec.name, value);
            }
        };
        if action == 2 {
            apply(fc, &Params::default());
            return (
                MavResult::MAV_RESULT_ACCEPTED,
                "parameters reset to defaults".into(),
            );
        }
        let Some(path) = self.params_file.clone() else {
            return (
                MavResult::MAV_RESULT_DENIED,
                "no parameter file: start with --params FILE".into(),
            );
        };
        if action == 0 {
            let mut p = fc.params().clone();
            return match p.load(&path) {
                Ok(n) => {
                    apply(fc, &p);
                    self.params_corrupt = false;
                    (
                        MavResult::MAV_RESULT_ACCEPTED,
                        format!("{n} parameters read"),
                    )
                }
                Err(e) => {
                    eprintln!("omni-sitl: {e}; parameters unchanged");
                    // Never overwrite it silently later either.
                    self.params_corrupt = true;
                    let why = match &e {
                        ParamError::File { line, message, .. } => format!("line {line}: {message}"),
                        other => other.to_string(),
                    };
                    (MavResult::MAV_RESULT_FAILED, format!("read failed, {why}"))
                }
            };
        }
        if self.replaying {
            // A replay re-enacts a session; it does not write the user's file.
            return (
                MavResult::MAV_RESULT_ACCEPTED,
                "replay: parameters not written".into(),
            );
        }
        let mut kept = String::new();
        if self.params_corrupt && path.exists() {
            let aside = aside_name(&path);
            if let Err(e) = std::fs::rename(&path, &aside) {
                return (
                    MavResult::MAV_RESULT_FAILED,
                    format!("cannot keep the corrupt file aside: {e}"),
                );
            }
            kept = format!("; corrupt file kept as {}", aside.display());
        }
        match fc.params().save(&path) {
            Ok(()) => {
                self.params_corrupt = false;
                eprintln!("omni-sitl: parameters written to {}{kept}", path.display());
                (
                    MavResult::MAV_RESULT_ACCEPTED,
                    format!("{} parameters written{kept}", SPECS.len()),
                )
            }
            Err(e) => (MavResult::MAV_RESULT_FAILED, format!("write failed: {e}")),
        }
    }
}

/// Where a corrupt FILE is kept: FILE.corrupt, or FILE.corrupt.N when
/// that exists already (never overwriting an earlier one).
fn aside_name(path: &Path) -> PathBuf {
    let named = |suffix: String| {
        let mut name = path.as_os_str().to_owned();
        name.push(suffix);
        PathBuf::from(name)
    };
    let first = named(".corrupt".into());
    if !first.exists() {
        return first;
    }
    (1..)
        .map(|n| named(format!(".corrupt.{n}")))
        .find(|p| !p.exists())
        .unwrap_or(first)
}

/// At most one MAV_CMD_PREFLIGHT_STORAGE this often, s of simulation time.
const STORAGE_EVERY_S: f64 = 1.0;

impl Shell for Net {
    fn before(&mut self, step: u64, fc: &mut FlightController, plant: &mut Plant) -> bool {
        self.step = step;
        if self.stop_at.is_some_and(|s| step >= s) {
            return false;
        }
        self.tick_start = Instant::now();
        while let Some(i) = self.replay.next_if(|i| i.step <= step) {
            self.input(usize::from(i.link), &i.bytes, i.unix_us, None, fc, plant);
        }
        // Round robin over the links, one datagram each per round, until
        // every socket is empty, or DATAGRAMS_PER_TICK rounds, or (paced)
        // INPUT_SHARE of the tick's slot is used: the rest waits in the
        // socket buffers for the next tick, so no flood delays the control.
        let budget = self.speed.is_finite().then(|| {
            let slot = Duration::from_secs_f64(self.dt / self.speed);
            Instant::now() + slot.mul_f64(INPUT_SHARE)
        });
        let mut buf = std::mem::take(&mut self.buf);
        let mut open = std::mem::take(&mut self.open);
        open.clear();
        // A replay takes its input from the recording alone.
        open.resize(self.links.len(), !self.replaying);
        for round in 0..DATAGRAMS_PER_TICK {
            // At least one round, however short the slot (a very high --speed).
            let spent = round > 0 && budget.is_some_and(|b| Instant::now() > b);
            if spent || !open.iter().any(|o| *o) {
                break;
            }
            for (k, is_open) in open.iter_mut().enumerate() {
                if !*is_open {
                    continue;
                }
                // Until WouldBlock; another error (say an ICMP report of an
                // absent peer) skips this datagram, not the link's input.
                match self.links[k].socket.recv_from(&mut buf) {
                    Ok((n, from)) => self.input(k, &buf[..n], unix_us(), Some(from), fc, plant),
                    Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => *is_open = false,
                    Err(_) => {}
                }
            }
        }
        self.buf = buf;
        self.open = open;
        true
    }

    fn after(&mut self, fc: &FlightController, plant: &Plant, reading: &Reading, said: &[FcEvent]) {
        self.reading = Some(*reading);
        self.battery
            .drain(plant.vehicle().power(&plant.state().rotor_speeds), self.dt);
        let steps = self.step + 1;
        self.ticks = steps;
        let t = steps as f64 * self.dt;
        let v = self.vitals(t);
        let mut events = omni_link::events(said);
        events.extend(self.gw.broadcast(fc));
        for k in 0..self.links.len() {
            let due = self.gw.periodic(k, fc, &v);
            for m in events.iter().chain(due.iter()) {
                self.send(k, m, None);
            }
        }
        // Flush the logs ten times a second, so that a killed SITL loses little.
        if steps.is_multiple_of(100) {
            for w in [self.tlog.as_mut(), self.record.as_mut()]
                .into_iter()
                .flatten()
            {
                let _ = w.flush();
            }
        }
        if !self.speed.is_finite() {
            return;
        }
        // Deadline: the end of this tick's slot of wall time.
        let period = self.dt / self.speed;
        let deadline = steps as f64 * period;
        let now = self.start.elapsed().as_secs_f64();
        let late = now - deadline;
        if late > 0.0 {
            self.timing.late += 1;
            self.timing.worst = self.timing.worst.max(late);
        }
        let work = self.tick_start.elapsed().as_secs_f64();
        self.timing.busy += work;
        self.timing.longest = self.timing.longest.max(work);
        if work > period {
            self.timing.overruns += 1;
        }
        // Load over windows of one second of wall time.
        let window = (1.0 / period).round().max(1.0) as u64;
        if steps.is_multiple_of(window) {
            self.timing.load = self.timing.busy / (window as f64 * period);
            self.timing.busy = 0.0;
        }
        if late < 0.0 {
            std::thread::sleep(Duration::from_secs_f64(-late));
        }
    }

    fn refused(&mut self, t: f64, text: String) {
        eprintln!("omni-sitl: t = {t:.3} s: {text}");
    }
}

fn tlog_write(tlog: &mut Option<BufWriter<std::fs::File>>, bytes: &[u8]) {
    if let Some(w) = tlog {
        // A failing log must not stop the flight; the error shows at the end.
        let _ = w
            .write_all(&unix_us().to_be_bytes())
            .and_then(|_| w.write_all(bytes));
    }
}

fn create(path: &Option<PathBuf>) -> anyhow::Result<Option<BufWriter<std::fs::File>>> {
    path.as_ref()
        .map(|p| {
            std::fs::File::create(p)
                .map(BufWriter::new)
                .with_context(|| format!("cannot create {}", p.display()))
        })
        .transpose()
}

/// Runs the SITL until the scenario or the duration ends (or forever).
pub fn run(cfg: RunConfig) -> anyhow::Result<()> {
    if !(cfg.speed > 0.0) {
        anyhow::bail!("--speed must be a positive number, got {}", cfg.speed);
    }
    let mut scenario = cfg.scenario;
    let mut boot_warnings = Vec::new();
    let mut params_corrupt = false;
    if let Some(p) = &cfg.params {
        if p.exists() {
            let mut params = scenario.params.clone();
            match params.load(p) {
                Ok(_) => scenario.params = params,
                Err(e) => {
                    // Fly on defaults, say so, and never overwrite the file silently.
                    let text = format!("{e}; defaults in force");
                    eprintln!("omni-sitl: {text}");
                    // STATUSTEXT has 50 characters: the line first, no path.
                    boot_warnings.push(match &e {
                        ParamError::File { line, message, .. } => {
                            format!("param file line {line}: {message}")
                        }
                        other => format!("param file: {other}"),
                    });
                    params_corrupt = true;
                }
            }
        } else {
            eprintln!(
                "omni-sitl: {} does not exist yet: defaults in force; MAV_CMD_PREFLIGHT_STORAGE writes it",
                p.display()
            );
        }
    }
    let dt = scenario.plant.dt;
    let mut gw = Gateway::new(cfg.links.len());
    if let Some(k) = &cfg.signing_key {
        gw.require_signing(omni_link::signing::read_key(k)?);
        eprintln!("omni-sitl: MAVLink 2 signing required for anything that changes state");
    }
    let mut links = Vec::new();
    for peer in &cfg.links {
        let socket = UdpSocket::bind("127.0.0.1:0").context("cannot open a UDP socket")?;
        socket.set_nonblocking(true)?;
        eprintln!("omni-sitl: link {} -> {peer}", socket.local_addr()?);
        links.push(Link {
            socket,
            peer: *peer,
            silent: true,
        });
    }
    let replay = match &cfg.replay {
        Some(p) => read_inputs(p)?,
        None => Vec::new(),
    };
    let mut out = create(&cfg.out)?;
    if let Some(w) = out.as_mut() {
        writeln!(w, "{}", scenario::csv_header())?;
    }
    let now = Instant::now();
    let mut net = Net {
        links,
        gw,
        speed: cfg.speed,
        dt,
        stop_at: cfg.duration.map(|d| (d / dt).round() as u64),
        battery: Battery::default(),
        reading: None,
        tlog: create(&cfg.tlog)?,
        record: create(&cfg.record)?,
        replay: replay.into_iter().peekable(),
        params_file: cfg.params,
        params_corrupt,
        storage_at: f64::NEG_INFINITY,
        replaying: cfg.replay.is_some(),
        boot_warnings,
        start: now,
        tick_start: now,
        step: 0,
        ticks: 0,
        timing: Timing::default(),
        buf: vec![0u8; 65536],
        open: Vec::new(),
    };
    let mut out_err = None;
    let mut write_row = |row: &Row| {
        if let Some(w) = out.as_mut() {
            if let Err(e) = writeln!(w, "{}", row.csv()) {
                out_err.get_or_insert(e);
            }
        }
    };
    let sink: Option<&mut dyn FnMut(&Row)> = if cfg.out.is_some() {
        Some(&mut write_row)
    } else {
        None
    };
    scenario::fly(&scenario, sink, &mut net);
    if let Some(e) = out_err {
        return Err(e).context("cannot write the trajectory CSV");
    }
    if let Some(mut w) = out {
        w.flush().context("cannot write the trajectory CSV")?;
    }
    for w in [net.tlog.as_mut(), net.record.as_mut()]
        .into_iter()
        .flatten()
    {
        w.flush().context("cannot write a log")?;
    }
    let t = net.timing;
    if net.speed.is_finite() {
        eprintln!(
            "omni-sitl: {} ticks; {} overran (longest {:.3} ms); {} ended late (worst {:.3} ms); frames dropped: {} for signing, {} other",
            net.ticks,
            t.overruns,
            t.longest * 1e3,
            t.late,
            t.worst * 1e3,
            net.gw.dropped(),
            net.gw.dropped_frames()
        );
    }
    Ok(())
}
