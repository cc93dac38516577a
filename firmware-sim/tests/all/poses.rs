//! What the random-pose sweeps share (OFFBOARD's streamed poses, missions'
//! attitude items): the draws, the figures of one flight, and the sweep
//! that judges them against bounds.

use firmware_sim::sweep::take_off;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use omni_control::setpoint::Setpoint;
use omni_control::{params::Params, Command};
use omni_model::Vehicle;
use omni_plant::rng::{mix, SplitMix};
use omni_sim::Tick;

/// The skewed octorotor (the paper's axes turned, uneven arms, a tenth of
/// its inertia), as shipped.
pub fn skewed() -> Vehicle<8> {
    let path = format!(
        "{}/../crates/omni-model/vehicles/skewed-octorotor.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    Vehicle::<8>::from_file(std::path::Path::new(&path)).expect("a shipped vehicle")
}

/// Takes off to 3 m and holds the first two poses of draw `seed` in
/// OFFBOARD, 4 s each: the tick there and home (NED, m).
pub fn posed(v: &Vehicle<8>, seed: u64, noisy: bool) -> (Tick<8>, Vector3<f64>) {
    let level = UnitQuaternion::identity();
    let (mut tick, _, _) = take_off(v, &level, noisy, Params::default());
    let home = tick.controller().home();
    for (p, q, _) in &legs(seed)[..2] {
        let sp = Setpoint::pose(home + p, *q);
        for i in 0..4000 {
            if i % 20 == 0 {
                tick.controller_mut().command(Command::Offboard(sp));
            }
            tick.step(None);
        }
    }
    (tick, home)
}

/// Random draws: the plant's splitmix64 stream.
pub struct Draws(SplitMix);

impl Draws {
    /// The stream of one seed.
    pub fn new(seed: u64) -> Draws {
        Draws(SplitMix(mix(seed ^ 0x2545_F491_4F6C_DD1D)))
    }

    /// Uniform in [lo, hi).
    pub fn within(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.0.uniform()
    }

    /// A rotation uniform over all rotations (Shoemake's method).
    pub fn rotation(&mut self) -> UnitQuaternion<f64> {
        use std::f64::consts::TAU;
        let (u1, u2, u3) = (self.0.uniform(), self.0.uniform(), self.0.uniform());
        let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
        UnitQuaternion::from_quaternion(Quaternion::new(
            a * (TAU * u2).sin(),
            a * (TAU * u2).cos(),
            b * (TAU * u3).sin(),
            b * (TAU * u3).cos(),
        ))
    }
}

/// What one flight did.
#[derive(Debug)]
pub struct Figures {
    /// Largest distance from the position reference, m.
    pub error: f64,
    /// Largest angle from the attitude reference, rad.
    pub att_error: f64,
    /// Lowest height above home, m.
    pub lowest: f64,
    /// Share of ticks the allocator saturated.
    pub saturated: f64,
    /// Over the last 3 s: largest body rate (rad/s), distance from the last
    /// pose's position (m) and angle from its attitude (rad).
    pub late_rate: f64,
    pub late_off: f64,
    pub late_att: f64,
}

impl Default for Figures {
    fn default() -> Figures {
        Figures {
            error: 0.0,
            att_error: 0.0,
            lowest: f64::INFINITY,
            saturated: 0.0,
            late_rate: 0.0,
            late_off: 0.0,
            late_att: 0.0,
        }
    }
}

impl Figures {
    /// The bounds of the paper's vehicle, ideal sensors.
    pub fn ideal_bounds() -> Figures {
        Figures {
            error: 0.5,
            att_error: 5.0_f64.to_radians(),
            lowest: 1.8,
            saturated: 0.3,
            late_rate: 0.02,
            late_off: 0.01,
            late_att: 0.2_f64.to_radians(),
        }
    }

    /// The bounds of the paper's vehicle with sensor noise.
    pub fn noisy_bounds() -> Figures {
        Figures {
            late_rate: 0.1,
            late_off: 0.03,
            late_att: 1.0_f64.to_radians(),
            ..Figures::ideal_bounds()
        }
    }

    /// The bounds of the skewed octorotor, ideal sensors: its attitude
    /// lags more in the turns (a tenth of the inertia, uneven arms).
    pub fn skewed_bounds() -> Figures {
        Figures {
            att_error: 12.0_f64.to_radians(),
            late_att: 0.5_f64.to_radians(),
            ..Figures::ideal_bounds()
        }
    }

    /// The figures one tick adds (home: NED, m).
    pub fn judge<const N: usize>(&mut self, tick: &Tick<N>, home: Vector3<f64>) {
        let s = tick.plant().state();
        let (pos_ref, att_ref) = tick.controller().references();
        self.error = self.error.max((s.position - pos_ref.position).norm());
        self.att_error = self.att_error.max(s.attitude.angle_to(&att_ref.attitude));
        self.lowest = self.lowest.min(home.z - s.position.z);
    }

    /// A tick of the last 3 s, judged against the last pose (NED, m).
    pub fn judge_late<const N: usize>(&mut self, tick: &Tick<N>, pose: &Leg) {
        let s = tick.plant().state();
        self.late_rate = self.late_rate.max(s.rates.norm());
        self.late_off = self.late_off.max((s.position - pose.0).norm());
        self.late_att = self.late_att.max(s.attitude.angle_to(&pose.1));
    }
}

/// One pose to hold: where (NED, m, from home), at which attitude, for how
/// long (s).
pub type Leg = (Vector3<f64>, UnitQuaternion<f64>, f64);

/// A draw: six poses anywhere in a 6 m box 2 to 5 m up at any attitude,
/// 0.5-4 s each, then a seventh held 8 s.
pub fn legs(seed: u64) -> Vec<Leg> {
    let mut d = Draws::new(seed);
    (0..7)
        .map(|k| {
            let p = Vector3::new(
                d.within(-3.0, 3.0),
                d.within(-3.0, 3.0),
                -d.within(2.0, 5.0),
            );
            let hold = if k == 6 { 8.0 } else { d.within(0.5, 4.0) };
            (p, d.rotation(), hold)
        })
        .collect()
}

/// A flight of a vehicle through legs: noisy sensors or not; the label
/// names it in a failure.
pub type Fly = fn(&Vehicle<8>, &[Leg], bool, &str) -> Figures;

/// The sweep: `draws` flights of [`legs`], each judged against the
/// bounds; prints the worst figures (and every flight's with
/// `POSES_LIST` set).
pub fn sweep(v: &Vehicle<8>, fly: Fly, draws: u64, noisy: bool, bounds: &Figures) {
    let flights: Vec<(u64, Figures)> = (0..draws)
        .map(|seed| (seed, fly(v, &legs(seed), noisy, &format!("seed {seed}"))))
        .collect();
    let worst = |g: fn(&Figures) -> f64| flights.iter().map(|(_, f)| g(f)).fold(f64::MIN, f64::max);
    let median = |g: fn(&Figures) -> f64| {
        let mut v: Vec<f64> = flights.iter().map(|(_, f)| g(f)).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!(
        "{draws} draws, noisy {noisy}: from the position reference at most {:.3} m (median {:.3}), \
         from the attitude reference {:.2} deg (median {:.2}), lowest {:.2} m above home, \
         saturated at most {:.1} % of the time (median {:.1}); last 3 s: rates below {:.4} rad/s, \
         within {:.4} m and {:.3} deg of the pose",
        worst(|f| f.error),
        median(|f| f.error),
        worst(|f| f.att_error).to_degrees(),
        median(|f| f.att_error).to_degrees(),
        -worst(|f| -f.lowest),
        100.0 * worst(|f| f.saturated),
        100.0 * median(|f| f.saturated),
        worst(|f| f.late_rate),
        worst(|f| f.late_off),
        worst(|f| f.late_att).to_degrees()
    );
    if std::env::var("POSES_LIST").is_ok() {
        for (seed, f) in &flights {
            println!("seed {seed}: {f:?}");
        }
    }
    for (seed, f) in &flights {
        let label = format!("seed {seed}, noisy {noisy}");
        assert!(f.error < bounds.error, "{label}: {f:?}");
        assert!(f.att_error < bounds.att_error, "{label}: {f:?}");
        assert!(f.lowest > bounds.lowest, "{label}: {f:?}");
        assert!(f.saturated < bounds.saturated, "{label}: {f:?}");
        assert!(f.late_rate < bounds.late_rate, "{label}: {f:?}");
        assert!(f.late_off < bounds.late_off, "{label}: {f:?}");
        assert!(f.late_att < bounds.late_att, "{label}: {f:?}");
    }
}
