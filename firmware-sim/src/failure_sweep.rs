//! Rotor failures during attitude holds, measured as a user would: take
//! off level to 3 m, hold that position at an attitude, rotor(s) fail
//! 10 s into the hold, look at the next [`AFTER_S`] s. Used by the
//! failure sweep tests over every attitude and every rotor.

use nalgebra::{UnitQuaternion, Vector3};
use omni_control::params::Params;
use omni_control::{Command, LandedState, Mode};
use omni_model::Vehicle;

use crate::sweep::take_off;

/// Hold before the failure, s.
pub const BEFORE_S: f64 = 10.0;
/// What is judged after the failure, s.
pub const AFTER_S: f64 = 7.0;
/// The vehicle must be still again this long after the failure, s.
pub const STILL_AFTER_S: f64 = 5.0;

/// The failure issue's table: (roll, pitch) degrees, yaw 0: level, roll
/// 45/90/135/180, roll 45 and 90 with pitch 45, roll 30 with pitch -60.
pub const TABLE_ATTITUDES: [(f64, f64); 8] = [
    (0.0, 0.0),
    (45.0, 0.0),
    (90.0, 0.0),
    (135.0, 0.0),
    (180.0, 0.0),
    (45.0, 45.0),
    (90.0, 45.0),
    (30.0, -60.0),
];

/// One failure case.
#[derive(Debug, Clone, Copy)]
pub struct FailureHold<const N: usize> {
    /// The attitude commanded (body FRD to NED), before and after.
    pub attitude: UnitQuaternion<f64>,
    /// Sensor noise on or off.
    pub noisy: bool,
    /// Rotors that fail (at the same instant).
    pub failed: [bool; N],
}

/// What a failure gave over the [`AFTER_S`] s after it (the plant's state).
#[derive(Debug, Clone, PartialEq)]
pub struct FailureJudged {
    /// Deepest sink below the held altitude, m (negative: never below).
    pub sank: f64,
    /// Largest horizontal distance from the held position, m.
    pub horizontal: f64,
    /// Largest body rate from [`STILL_AFTER_S`] s on, rad/s.
    pub late_rate: f64,
    /// Largest distance from the held position from then on, m.
    pub late_offset: f64,
    /// Largest angle between the body and the attitude reference (what
    /// the controller chose and reported) from then on, degrees.
    pub late_off_reference: f64,
    /// Angle between the final attitude and the commanded one, degrees.
    pub turned: f64,
    /// Everything the controller said after the failure.
    pub said: Vec<String>,
    /// Armed, in the air, in OFFBOARD at the end.
    pub flying: bool,
}

/// Flies one failure case with default parameters.
pub fn fly_failure<const N: usize>(v: &Vehicle<N>, h: &FailureHold<N>) -> FailureJudged {
    fly_failure_with(v, h, Params::default())
}

/// [`fly_failure`] with these parameters.
pub fn fly_failure_with<const N: usize>(
    v: &Vehicle<N>,
    h: &FailureHold<N>,
    params: Params,
) -> FailureJudged {
    let (mut tick, target, sp) = take_off(v, &h.attitude, h.noisy, params);
    let _ = tick.take_events();
    let fail_at = (BEFORE_S * 1000.0) as usize;
    let end = fail_at + (AFTER_S * 1000.0) as usize;
    let late = fail_at + (STILL_AFTER_S * 1000.0) as usize;
    let mut j = FailureJudged {
        sank: f64::NEG_INFINITY,
        horizontal: 0.0,
        late_rate: 0.0,
        late_offset: 0.0,
        late_off_reference: 0.0,
        turned: 0.0,
        said: Vec::new(),
        flying: false,
    };
    for k in 0..end {
        if k == fail_at {
            for i in (0..N).filter(|&i| h.failed[i]) {
                tick.set_rotor_failed(i, true);
            }
            let _ = tick.take_events();
        }
        tick.controller_mut().command(Command::Offboard(sp));
        tick.step(None);
        if k < fail_at {
            continue;
        }
        j.said
            .extend(tick.take_events().into_iter().map(|e| e.text));
        let s = tick.plant().state();
        let d = s.position - target;
        j.sank = j.sank.max(d.z);
        j.horizontal = j.horizontal.max(d.xy().norm());
        if k >= late {
            j.late_rate = j.late_rate.max(s.rates.norm());
            j.late_offset = j.late_offset.max(d.norm());
            let reference = tick.controller().references().1.attitude;
            let off = s.attitude.angle_to(&reference).to_degrees();
            j.late_off_reference = j.late_off_reference.max(off);
        }
    }
    j.turned = tick
        .plant()
        .state()
        .attitude
        .angle_to(&h.attitude)
        .to_degrees();
    let fc = tick.controller();
    j.flying = fc.armed() && fc.mode() == Mode::Offboard && fc.landed_state() == LandedState::InAir;
    j
}

impl FailureJudged {
    /// The criterion: flying, never 0.5 m below the held altitude
    /// nor 0.5 m away horizontally, and still from [`STILL_AFTER_S`] s on
    /// (rates below 0.01 rad/s, within 5 cm).
    pub fn still_in_place(&self) -> bool {
        self.flying && self.kept_height() && self.kept_place() && self.settled()
    }

    /// Never 0.5 m below the held altitude.
    pub fn kept_height(&self) -> bool {
        self.sank < 0.5
    }

    /// Never 0.5 m away horizontally.
    pub fn kept_place(&self) -> bool {
        self.horizontal < 0.5
    }

    /// From [`STILL_AFTER_S`] s on, rates below 0.01 rad/s and within 5 cm.
    pub fn settled(&self) -> bool {
        self.late_rate < 0.01 && self.late_offset < 0.05
    }
}

/// What every single rotor failure at every attitude of a grid gave.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GridCounts {
    /// Cases flown (attitudes x rotors).
    pub cases: usize,
    /// Still and in place ([`FailureJudged::still_in_place`]).
    pub still: usize,
    /// Sunk to the ground (more than 2.9 m below the 3 m hold).
    pub ground: usize,
    /// Sunk 0.5 m or more below the held altitude at some point.
    pub sank: usize,
    /// Drifted 0.5 m or more horizontally at some point.
    pub drifted: usize,
    /// Not still from [`STILL_AFTER_S`] s on (a rate of 0.01 rad/s, or
    /// 5 cm from the held position, or no longer flying).
    pub restless: usize,
    /// Attitude lost: from [`STILL_AFTER_S`] s on, more than
    /// [`LOST_ATTITUDE_DEG`] degrees from the attitude reference.
    pub attitude_lost: usize,
    /// Still cases that ended more than 2 degrees from their command
    /// without a STATUSTEXT saying where they turned to.
    pub untold: usize,
    /// Deepest sink of any case, m.
    pub deepest: f64,
}

/// Degrees from the attitude reference, late in a case, that count as the
/// attitude lost (the vehicle turning away, not a wobble about it).
pub const LOST_ATTITUDE_DEG: f64 = 10.0;

/// One case of a grid: the attitude held, the rotor failed (0-based) and
/// what it gave.
pub type GridCase = (UnitQuaternion<f64>, usize, FailureJudged);

/// Every single rotor failure at every attitude of `sweep::grid(step)`
/// (roll 0..180, pitch -75..75), noise off, with these parameters.
pub fn failure_cases<const N: usize>(v: &Vehicle<N>, step: f64, params: &Params) -> Vec<GridCase> {
    let mut out = Vec::new();
    for q in crate::sweep::grid(step) {
        for i in 0..N {
            let failed: [bool; N] = std::array::from_fn(|k| k == i);
            let h = FailureHold {
                attitude: q,
                noisy: false,
                failed,
            };
            out.push((q, i, fly_failure_with(v, &h, params.clone())));
        }
    }
    out
}

/// What the cases of a grid gave, counted.
pub fn grid_counts(cases: &[GridCase]) -> GridCounts {
    let mut c = GridCounts::default();
    for (_, _, j) in cases {
        c.cases += 1;
        c.deepest = c.deepest.max(j.sank);
        c.ground += usize::from(j.sank > 2.9);
        c.sank += usize::from(!j.kept_height());
        c.drifted += usize::from(!j.kept_place());
        c.restless += usize::from(!j.flying || !j.settled());
        c.attitude_lost += usize::from(j.late_off_reference > LOST_ATTITUDE_DEG);
        let still = j.still_in_place();
        c.still += usize::from(still);
        let told = j.said.iter().any(|s| s.contains("instead"));
        c.untold += usize::from(still && j.turned > 2.0 && !told);
    }
    c
}

/// [`failure_cases`] with default parameters, counted.
pub fn failure_grid<const N: usize>(v: &Vehicle<N>, step: f64) -> GridCounts {
    grid_counts(&failure_cases(v, step, &Params::default()))
}

/// Whether some attitude of the vehicle with these rotors failed hovers
/// (the LP along some direction reaches the weight).
pub fn hover_possible<const N: usize>(v: &Vehicle<N>, failed: &[bool; N]) -> bool {
    omni_alloc::feasible::FeasibleSet::new(v, failed).is_ok_and(|s| s.hover_share() > 0.0)
}

/// What a failure that ends in a landing gave (a double failure: turn,
/// hold, COM_ACT_FAIL_ACT's landing).
#[derive(Debug, Clone, PartialEq)]
pub struct LandingJudged {
    /// Whether it landed and disarmed within [`LANDING_S`] s.
    pub landed: bool,
    /// Horizontal distance of the touchdown from the point of the failure, m.
    pub offset: f64,
    /// Fastest descent in the last 0.3 m above the ground, m/s.
    pub touchdown_speed: f64,
    /// Tilt at touchdown, degrees.
    pub touchdown_tilt: f64,
    /// Everything the controller said after the failure.
    pub said: Vec<String>,
}

/// Time a failure that ends in a landing is given, s.
pub const LANDING_S: f64 = 40.0;

/// Flies a failure that should end in a landing: the hold of
/// [`fly_failure`], the rotors fail, then until disarmed (at most
/// [`LANDING_S`] s), default parameters.
pub fn fly_to_landing<const N: usize>(v: &Vehicle<N>, h: &FailureHold<N>) -> LandingJudged {
    let (mut tick, _, sp) = take_off(v, &h.attitude, h.noisy, Params::default());
    for _ in 0..(BEFORE_S * 1000.0) as usize {
        tick.controller_mut().command(Command::Offboard(sp));
        tick.step(None);
    }
    let _ = tick.take_events();
    let at = tick.plant().state().position;
    for i in (0..N).filter(|&i| h.failed[i]) {
        tick.set_rotor_failed(i, true);
    }
    let floor = -v.spec().contact_height;
    let mut j = LandingJudged {
        landed: false,
        offset: f64::INFINITY,
        touchdown_speed: 0.0,
        touchdown_tilt: 0.0,
        said: Vec::new(),
    };
    for _ in 0..(LANDING_S * 1000.0) as usize {
        tick.controller_mut().command(Command::Offboard(sp));
        tick.step(None);
        j.said
            .extend(tick.take_events().into_iter().map(|e| e.text));
        let s = tick.plant().state();
        if s.position.z > floor - 0.3 && !tick.plant().on_ground() {
            j.touchdown_speed = j.touchdown_speed.max(s.velocity_ned().z);
        }
        if tick.plant().on_ground() && j.offset.is_infinite() {
            j.offset = (s.position - at).xy().norm();
            let up = s.attitude * -Vector3::z();
            j.touchdown_tilt = up.angle(&-Vector3::z()).to_degrees();
        }
        if !tick.controller().armed() {
            j.landed = tick.plant().on_ground();
            break;
        }
    }
    j
}
