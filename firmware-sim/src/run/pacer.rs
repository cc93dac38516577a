//! Pacing: each tick's slot of wall time is `dt / speed`; after its work a
//! tick sleeps until the end of its slot. The pacer also keeps the loop's
//! figures. A tick *overruns* when its work (wall time from its start to
//! its end) takes longer than its slot; it is *late* when it ends after its
//! slot for any reason, also when it started late (the OS or the host did
//! not wake us in time). A tick that ends more than [`STALL_S`] after its
//! slot means the host stalled (SIGSTOP, a suspended VM, swapping): the
//! pacing is re-anchored at now instead of sprinting to catch up, which
//! would make every client's stream seconds stale at once.

use std::time::{Duration, Instant};

/// Share of a tick's slot of wall time that reading input may use (paced runs).
pub const INPUT_SHARE: f64 = 0.3;

/// Lateness past which the host stalled, s of wall time.
pub const STALL_S: f64 = 0.1;

/// The loop's figures so far.
#[derive(Debug, Default, Clone, Copy)]
pub struct Timing {
    /// Ticks whose work took longer than one slot.
    pub overruns: u64,
    /// Longest work of a tick, s.
    pub longest: f64,
    /// Ticks that ended after their slot.
    pub late: u64,
    /// Worst lateness, s.
    pub worst: f64,
    /// Share of wall time busy over the last window.
    pub load: f64,
    /// Host stalls (ticks more than STALL_S late): the pacing re-anchored.
    pub stalls: u64,
    /// Wall time lost to them, s.
    pub stalled: f64,
}

/// The wall clock of a run at `speed` times real time (infinite: unpaced).
pub struct Pacer {
    speed: f64,
    dt: f64,
    start: Instant,
    /// When the tick's work began.
    tick_start: Instant,
    /// Wall time spent working in the current window, s.
    busy: f64,
    timing: Timing,
}

impl Pacer {
    /// A pacer for steps of `dt` s at `speed`, starting now.
    pub fn new(speed: f64, dt: f64) -> Pacer {
        let now = Instant::now();
        Pacer {
            speed,
            dt,
            start: now,
            tick_start: now,
            busy: 0.0,
            timing: Timing::default(),
        }
    }

    /// The simulation step, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Whether wall time paces the run.
    pub fn paced(&self) -> bool {
        self.speed.is_finite()
    }

    /// The figures so far.
    pub fn timing(&self) -> Timing {
        self.timing
    }

    /// A tick's work begins; when paced, the instant by which its input
    /// reading should stop.
    pub fn begin(&mut self) -> Option<Instant> {
        self.tick_start = Instant::now();
        self.paced().then(|| {
            let slot = Duration::from_secs_f64(self.dt / self.speed);
            self.tick_start + slot.mul_f64(INPUT_SHARE)
        })
    }

    /// Tick number `steps` (1-based) is done: figures, then sleep until
    /// the end of its slot. A host stall is returned (how late, s) once the
    /// pacing is re-anchored.
    pub fn end(&mut self, steps: u64) -> Option<f64> {
        if !self.paced() {
            return None;
        }
        let period = self.dt / self.speed;
        let deadline = steps as f64 * period;
        let late = self.start.elapsed().as_secs_f64() - deadline;
        let t = &mut self.timing;
        if late > 0.0 {
            t.late += 1;
            t.worst = t.worst.max(late);
        }
        let work = self.tick_start.elapsed().as_secs_f64();
        self.busy += work;
        t.longest = t.longest.max(work);
        if work > period {
            t.overruns += 1;
        }
        // Load over windows of one second of wall time.
        let window = (1.0 / period).round().max(1.0) as u64;
        if steps.is_multiple_of(window) {
            t.load = self.busy / (window as f64 * period);
            self.busy = 0.0;
        }
        if late > STALL_S {
            self.start += Duration::from_secs_f64(late);
            t.stalls += 1;
            t.stalled += late;
            return Some(late);
        }
        if late < 0.0 {
            std::thread::sleep(Duration::from_secs_f64(-late));
        }
        None
    }
}
