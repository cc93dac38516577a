//! The network shell around one vehicle's core tick: before it, the
//! recording's or the links' inputs into the gateway; after it, telemetry.
//! Its time comes from the fleet's loop (`until`, `timing`), which paces.

use std::net::SocketAddr;
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use std::cell::Cell;
use std::rc::Rc;

use mavlink::common::{MavCmd, MavMessage, MavResult};
use omni_control::Event as FcEvent;
use omni_link::{Gateway, Request, Vitals};
use omni_sim::Tick;

use super::log_server;
use super::net::{Io, Recv, RoundRobin};
use super::pacer::Timing;
use super::param_store::ParamStore;
use super::recorder::{self, Input, Kind, Sink};
use crate::scenario::Shell;

/// The link whose traffic `--tlog` records (the first: the GCS link by default).
const TLOG_LINK: usize = 0;

/// The wall clock, us since the Unix epoch.
pub fn unix_us() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_micros() as u64)
}

/// The network shell around one vehicle's core tick.
pub struct Net {
    /// The links.
    pub(super) io: Io,
    /// The order this tick reads them in.
    pub(super) reading: RoundRobin,
    /// MAVLink: ours, per link.
    pub(super) gw: Gateway,
    /// The simulation step, s.
    pub(super) dt: f64,
    /// The tick before which the run ends (--duration).
    pub(super) stop_at: Option<u64>,
    /// When this tick's input reading stops (paced runs), set by the fleet's loop.
    pub until: Option<Instant>,
    /// The loop's figures, for telemetry, set by the fleet's loop.
    pub timing: Timing,
    /// The telemetry log of link 0 (--tlog).
    pub(super) tlog: Sink,
    /// This tick's records (the fleet's loop writes every vehicle's in order), if recording.
    pub record: Option<Vec<u8>>,
    /// Which vehicle of the run this is (the recording's vehicle id).
    pub(super) vehicle: u8,
    pub(super) replay: std::iter::Peekable<std::vec::IntoIter<Input>>,
    /// Inputs come from a recording (live sockets are not read).
    pub(super) replaying: bool,
    pub(super) params: ParamStore,
    /// Told to each link's first peer.
    pub(super) boot_warnings: Vec<String>,
    /// The tick under way.
    pub(super) step: u64,
    /// Set to end the run before the next tick (the trajectory's write failed).
    pub(super) stop: Rc<Cell<bool>>,
    /// When the plant's state turned non-finite, s.
    pub diverged: Option<f64>,
    /// The ULog files the log protocol serves.
    pub(super) logs: log_server::LogServer,
    /// The viewer feed's link (it gets its streams only, no events).
    pub(super) feed: Option<usize>,
}

impl Net {
    /// Ends the links' tasks (see [`Io::close`]).
    pub fn close_links(&mut self) {
        self.io.close();
    }

    /// Frames dropped: for signing, for other reasons, in full queues.
    pub fn dropped(&self) -> (u64, u64, u64) {
        (
            self.gw.dropped(),
            self.gw.dropped_frames(),
            self.io.dropped(),
        )
    }

    fn vitals<const N: usize>(&self, tick: &Tick<N>, t: f64) -> Vitals<N> {
        let (r, b, timing) = (tick.reading(), tick.battery(), self.timing);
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
                vehicle: self.vehicle,
                link: link as u8,
                kind,
                bytes: bytes.to_vec(),
            };
            let _ = recorder::write_input(w, &rec); // into memory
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

    /// A warning as a STATUSTEXT on every link.
    pub fn tell_all(&mut self, text: &str) {
        let texts = omni_link::statustext(true, text);
        for k in 0..self.io.len() {
            for m in &texts {
                self.send(k, m, None);
            }
        }
    }

    /// The logs, for flushing and checking.
    pub fn logs(&mut self) -> impl Iterator<Item = &mut recorder::Output> {
        self.tlog.as_mut().into_iter()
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
        let until = self.until;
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
    }

    fn refused(&mut self, t: f64, text: String) {
        eprintln!("omni-sitl: t = {t:.3} s: {text}");
    }

    fn diverged(&mut self, t: f64) {
        self.diverged = Some(t);
        self.tell_all("simulation diverged: SITL stopped");
    }
}
