//! What a campaign measures of each run, in simulation time, and the pass
//! criteria it holds them to.

use nalgebra::Vector2;
use omni_control::Event as FcEvent;
use omni_sim::Tick;
use serde::{Deserialize, Serialize};

use crate::scenario::{Headless, Shell};

/// One run's figures (NED, SI).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Figures {
    /// Largest distance from the controller's position reference while
    /// armed and off the ground, m.
    pub position_error: f64,
    /// Largest angle from the controller's attitude reference while armed
    /// and off the ground, rad.
    pub attitude_error: f64,
    /// Time the allocator was saturated, s.
    pub saturation_time: f64,
    /// Largest speed, m/s.
    pub max_speed: f64,
    /// Fastest downward speed at a touchdown (the step before contact), m/s.
    pub touchdown_speed: f64,
    /// Largest tilt (body z from world z) at a touchdown, rad.
    pub touchdown_tilt: f64,
    /// The state turned non-finite, or a touchdown broke `crash_speed` or
    /// `crash_tilt`.
    pub crashed: bool,
    /// On the ground and disarmed at the end.
    pub landed: bool,
    /// Horizontal distance from `land_at` at the end, m ([`LOST`] if the
    /// state turned non-finite).
    pub landing_distance: f64,
}

/// The landing distance of a run whose state turned non-finite, m.
pub const LOST: f64 = 1e9;

/// The figures' names as columns, in the order of [`Figures::values`].
pub const COLUMNS: [&str; 9] = [
    "position_error",
    "attitude_error",
    "saturation_time",
    "max_speed",
    "touchdown_speed",
    "touchdown_tilt",
    "crashed",
    "landed",
    "landing_distance",
];

impl Figures {
    /// Every figure as a number (booleans 0 or 1), in [`COLUMNS`]' order.
    pub fn values(&self) -> [f64; 9] {
        [
            self.position_error,
            self.attitude_error,
            self.saturation_time,
            self.max_speed,
            self.touchdown_speed,
            self.touchdown_tilt,
            f64::from(u8::from(self.crashed)),
            f64::from(u8::from(self.landed)),
            self.landing_distance,
        ]
    }
}

/// What a run must stay within (a criterion left out is not judged).
#[derive(Debug, Clone, PartialEq)]
pub struct Criteria {
    /// Largest position error allowed, m.
    pub position_error: Option<f64>,
    /// Largest attitude error allowed, rad.
    pub attitude_error: Option<f64>,
    /// Longest saturation allowed, s.
    pub saturation_time: Option<f64>,
    /// A touchdown faster than this is a crash, m/s.
    pub crash_speed: f64,
    /// A touchdown tilted more than this is a crash, rad.
    pub crash_tilt: f64,
    /// Whether a crash fails the run.
    pub no_crash: bool,
    /// It must end landed within this horizontal distance of `land_at`, m.
    pub land_within: Option<f64>,
    /// Where it should land (north, east), m; the start if not given.
    pub land_at: Option<Vector2<f64>>,
}

impl Default for Criteria {
    fn default() -> Self {
        Criteria {
            position_error: None,
            attitude_error: None,
            saturation_time: None,
            crash_speed: 2.0,
            crash_tilt: 45f64.to_radians(),
            no_crash: true,
            land_within: None,
            land_at: None,
        }
    }
}

impl Criteria {
    /// The criteria `f` breaks, by name (empty: it passed).
    pub fn broken(&self, f: &Figures) -> Vec<&'static str> {
        let over = |v: f64, max: Option<f64>| max.is_some_and(|m| !(v <= m));
        let mut out = Vec::new();
        if over(f.position_error, self.position_error) {
            out.push("position_error");
        }
        if over(f.attitude_error, self.attitude_error) {
            out.push("attitude_error");
        }
        if over(f.saturation_time, self.saturation_time) {
            out.push("saturation_time");
        }
        if self.no_crash && f.crashed {
            out.push("crashed");
        }
        if let Some(r) = self.land_within {
            if !f.landed || !(f.landing_distance <= r) {
                out.push("land_within");
            }
        }
        out
    }
}

/// The headless shell that measures as the run flies.
pub struct Judge {
    /// What runs the flight (events, stop on a signal).
    pub inner: Headless,
    figures: Figures,
    airborne: bool,
    /// Downward speed of the last airborne step, m/s.
    sink_rate: f64,
    crash: (f64, f64),
    land_at: Vector2<f64>,
}

impl Judge {
    /// A judge for a flight that should land at `land_at` (NED north,
    /// east, m), crashing beyond `crash` (speed m/s, tilt rad).
    pub fn new(land_at: Vector2<f64>, crash: (f64, f64)) -> Judge {
        Judge {
            inner: Headless::default(),
            figures: Figures::default(),
            airborne: false,
            sink_rate: 0.0,
            crash,
            land_at,
        }
    }

    /// The figures at the end of the flight (`tick`: its last state).
    pub fn finish<const N: usize>(mut self, tick: &Tick<N>) -> Figures {
        let f = &mut self.figures;
        let st = tick.plant().state();
        f.landed = tick.plant().on_ground() && !tick.controller().armed();
        f.landing_distance = (st.position.xy() - self.land_at).norm();
        if !f.landing_distance.is_finite() {
            f.landing_distance = LOST;
        }
        f.crashed |= self.inner.diverged.is_some();
        self.figures
    }
}

impl<const N: usize> Shell<N> for Judge {
    fn before(&mut self, step: u64, tick: &mut Tick<N>) -> bool {
        self.inner.before(step, tick)
    }

    fn after(&mut self, tick: &Tick<N>, events: &[FcEvent]) {
        Shell::<N>::after(&mut self.inner, tick, events);
        let (plant, fc) = (tick.plant(), tick.controller());
        let st = plant.state();
        let f = &mut self.figures;
        let on_ground = plant.on_ground();
        if fc.armed() && !on_ground {
            let (p, a) = fc.references();
            f.position_error = f.position_error.max((st.position - p.position).norm());
            f.attitude_error = f.attitude_error.max(st.attitude.angle_to(&a.attitude));
        }
        if tick.output().saturated {
            f.saturation_time += plant.config().dt;
        }
        let v = st.velocity_ned();
        f.max_speed = f.max_speed.max(v.norm());
        if on_ground && self.airborne {
            let z = st.attitude * nalgebra::Vector3::z();
            let tilt = z.z.clamp(-1.0, 1.0).acos();
            f.touchdown_speed = f.touchdown_speed.max(self.sink_rate);
            f.touchdown_tilt = f.touchdown_tilt.max(tilt);
            f.crashed |= self.sink_rate > self.crash.0 || tilt > self.crash.1;
        }
        self.airborne = !on_ground;
        self.sink_rate = v.z;
    }

    fn refused(&mut self, t: f64, text: String) {
        Shell::<N>::refused(&mut self.inner, t, text);
    }

    fn diverged(&mut self, t: f64) {
        Shell::<N>::diverged(&mut self.inner, t);
    }
}
