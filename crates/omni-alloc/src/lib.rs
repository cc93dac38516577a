//! omni-alloc: body wrench to rotor thrusts and speeds.
//!
//! Two methods behind one interface ([`Allocator::allocate`]):
//! - [`Method::Pinv`]: the paper's Eq. 13 with the real Y, clipped to the
//!   rotor bounds (PX4's "method 0"): the baseline.
//! - [`Method::Qp`] (default): the exact lexicographic optimum of `exact`:
//!   the demanded wrench as closely as possible in a weighted norm, then the
//!   least thrust. The pseudo-inverse answer is returned without a solve when
//!   it is inside the bounds (it is then the optimum); otherwise an active
//!   set is found (the last solution's, else a primal active-set method on
//!   a lightly regularised QP, else Clarabel on the same QP: `solve`) and
//!   corrected and polished to the exact optimum (KKT checked to 1e-10).
//!
//! Pure: no I/O, no clocks, deterministic.

// `!(x > 0.0)` is deliberate throughout: it refuses NaN along with the rest.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod active_set;
pub mod analysis;
pub mod attitude;
pub mod band;
pub mod clearance;
pub mod exact;
pub mod feasible;
mod qp;
mod setup;
mod sides;
mod solve;

use nalgebra::SVector;
use omni_model::{AllocationMatrix, Effectiveness, RotorVector, Vehicle, Wrench};

use band::Band;
use exact::Bound;

/// Which allocator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// Constrained, exact (default).
    #[default]
    Qp,
    /// Pseudo-inverse, clipped to the bounds.
    Pinv,
}

impl Method {
    /// The name used on the command line and in JSON (`qp`, `pinv`).
    pub fn name(self) -> &'static str {
        match self {
            Method::Qp => "qp",
            Method::Pinv => "pinv",
        }
    }
}

/// Per-axis priority weights of the squared wrench error, [fx fy fz tx ty tz]
/// (per N^2 and per (N m)^2).
pub type Weights = SVector<f64, 6>;

/// Default weights: attitude (torques) first, then altitude (body z force),
/// then horizontal force.
pub fn default_weights() -> Weights {
    Weights::new(1.0, 1.0, 10.0, 100.0, 100.0, 100.0)
}

/// One allocation for `N` rotors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Allocation<const N: usize = 8> {
    /// Method that produced it.
    pub method: Method,
    /// Rotor thrusts, N (signed along each axis).
    pub thrust: RotorVector<N>,
    /// Rotor speeds for those thrusts, rad/s (signed).
    pub speed: RotorVector<N>,
    /// Wrench the thrusts give, body FRD (Y u).
    pub achieved: Wrench,
    /// Whether any working rotor is at a thrust bound.
    pub saturated: bool,
    /// Whether the QP solver ran (false on the pseudo-inverse fast path).
    pub solved: bool,
}

/// The weights an allocation takes (their squares stay far from overflow).
pub const WEIGHT_RANGE: (f64, f64) = (1e-6, 1e6);

/// Largest demanded force or torque component, N or N m (far beyond any
/// rotor; larger ones overflow the QP's squares).
pub const MAX_DEMAND: f64 = 1e6;

/// Why an allocation was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AllocError {
    /// The demand has a NaN or infinite component, or one beyond
    /// [`MAX_DEMAND`].
    #[error("the demanded wrench is not finite or not within 1e6 N / N m: {0:?}")]
    NonFinite([f64; 6]),
    /// A weight outside [`WEIGHT_RANGE`].
    #[error("allocation weights must be in [1e-6, 1e6], got {0:?}")]
    BadWeights([f64; 6]),
    /// The solver failed and no exact optimum was found.
    #[error("the QP solver failed: {0}")]
    Solver(String),
}

/// Allocator for one vehicle of `N` rotors: bounds, weights, failed and
/// held rotors, the band's signs, and the QP built once per set of fixed
/// rotors.
pub struct Allocator<const N: usize = 8> {
    method: Method,
    y: Effectiveness<N>,
    weights: Weights,
    /// Thrust limits of the rotors at their rated top speed, N.
    rated: (RotorVector<N>, RotorVector<N>),
    /// The share of the rated top speed the supply allows, 0..1.
    supply: f64,
    /// Thrust limits of the rotors now (rated, scaled by the supply), N.
    limits: (RotorVector<N>, RotorVector<N>),
    /// The full box: the limits, zero for fixed (failed or held) rotors, N.
    full: (RotorVector<N>, RotorVector<N>),
    /// A thrust at or beyond these (within 1e-9 of a limit) is saturated;
    /// fixed rotors never count.
    saturation_band: (RotorVector<N>, RotorVector<N>),
    failed: [bool; N],
    held: [bool; N],
    /// The present thrust of each held rotor, N (its drive is spinning it
    /// down to reverse: the others allow for what it still gives).
    held_thrust: RotorVector<N>,
    /// Pseudo-inverse of Y with fixed columns removed (zero rows).
    pinv: AllocationMatrix<N>,
    /// Whether the working rotors still span all six axes.
    full_rank: bool,
    speeds: Vehicle<N>,
    speed_limits: (RotorVector<N>, RotorVector<N>),
    band: Band<N>,
    /// The target the sides' box is least squares about (instead of zero):
    /// each free rotor at `target_scale` times its band thrust on its side.
    target_scale: f64,
    /// The last thrusts, N (with the band: the reference drifts from them).
    previous: Option<RotorVector<N>>,
    /// With the band, the demand's least squares weigh rotor i's change by
    /// 1 / scale_i^2 = 1 / |u_i| (its squared change of speed, as n goes
    /// as the root of thrust): scales from the thrusts, sqrt(N), refreshed
    /// every [`SCALE_EVERY`] allocations; 1 for fixed rotors.
    scale: RotorVector<N>,
    /// Pseudo-inverse of Y diag(scale) over the free rotors.
    pinv_scaled: AllocationMatrix<N>,
    /// The low-passed thrust magnitudes the scales come from, N.
    magnitude: RotorVector<N>,
    /// Allocations since `scale` was refreshed.
    scale_age: u32,
    /// The demand the sides are chosen on: the demand low-passed over
    /// [`SIDES_FILTER`] allocations.
    sides_demand: Option<Wrench>,
    /// That target's part in the null space of the free rotors' Y, N.
    target_null: RotorVector<N>,
    /// The target of the sides' box now ([`Allocator::target`]), N.
    target_now: RotorVector<N>,
    /// The sides' box now (the band's bounds of the sides in the full box), N.
    sides_box: (RotorVector<N>, RotorVector<N>),
    /// The box the last allocation is the optimum over.
    last_box: (RotorVector<N>, RotorVector<N>),
    /// The QP of the problem (failed and held rotors fixed).
    qp: Option<qp::Qp>,
    /// The active sets of the last solutions of each [`Slot`]: the next
    /// solve starts there.
    warm: [Option<[Bound; N]>; 3],
    /// The factorisations of each [`Slot`]'s last warm polish (reused while
    /// its active set and matrix stay).
    factors: [exact::Factors<N>; 3],
    /// What finds the active set.
    solver: Solver,
    /// The last allocation's secondary objective: its centre and scales.
    secondary: (RotorVector<N>, RotorVector<N>),
}

/// A problem solved each tick, with its own warm start: the demand on the
/// sides' box, and the low-passed demand the sides are chosen on, on the
/// sides' box and on the full box.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Slot {
    Demand = 0,
    ChosenSides = 1,
    ChosenFull = 2,
}

impl Slot {
    fn boxed(self) -> Boxed {
        match self {
            Slot::Demand | Slot::ChosenSides => Boxed::Sides,
            Slot::ChosenFull => Boxed::Full,
        }
    }
}

/// What finds the active set that the exact polish starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Solver {
    /// The last solution's set (warm), else the primal active-set method
    /// (cold), else Clarabel (default).
    #[default]
    ActiveSet,
    /// Clarabel on every solve: the reference the tests compare with.
    Clarabel,
}

/// Which box: the band's sides, or the full range.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Boxed {
    Sides,
    Full,
}

impl<const N: usize> std::fmt::Debug for Allocator<N> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Allocator")
            .field("method", &self.method)
            .field("weights", &self.weights)
            .field("failed", &self.failed)
            .field("held", &self.held)
            .field("signs", self.band.signs())
            .finish()
    }
}

/// With the band, the share of the way from the last thrusts to the band's
/// target that the reference moves each allocation (a time constant of 200
/// allocations, 0.2 s at 1 kHz): least squares about a fixed target moved
/// the null space by a newton at a small change of demand where bounds
/// came and went, and the reaction of slow rotors' speed changes kept the
/// body turning at 0.02 rad/s.
const REFERENCE_DRIFT: f64 = 0.005;

/// Allocations between refreshes of the speed scales (0.02 s at 1 kHz).
const SCALE_EVERY: u32 = 20;

/// The band margin flown (CA_BAND_MARGIN): rotor speeds kept at least this
/// many times the drive's band away from zero. Measured on the 10-degree
/// grid of the skewed octorotor: 1.25 left four attitudes turning, 2.0 two,
/// 2.5 nine; 1.5 none on the paper's vehicle, where 1.25 left two.
pub const DEFAULT_BAND_MARGIN: f64 = 1.5;

/// The sides' box is least squares about each rotor at this many times its
/// band thrust on its side (CA_BAND_TARGET): rotors the null space can move
/// are kept clear of the band, not pinned at its edge (measured: at roll 90,
/// pitch -75 four rotors pinned at the edge switched in and out of it and
/// kept the body turning at 0.014 rad/s).
pub const DEFAULT_TARGET_SCALE: f64 = 3.0;

impl<const N: usize> Allocator<N> {
    /// An allocator for `vehicle`, with default weights, all rotors working
    /// and no band (the exact optimum over the thrust limits: what the
    /// rotors can do); [`Allocator::set_band_margin`] keeps them out of
    /// their drives' band, as the flight controller does.
    pub fn new(vehicle: &Vehicle<N>, method: Method) -> Allocator<N> {
        let limits = vehicle.thrust_limits();
        let mut a = Allocator {
            method,
            y: *vehicle.effectiveness(),
            weights: default_weights(),
            rated: limits,
            supply: 1.0,
            limits,
            full: limits,
            saturation_band: limits,
            failed: [false; N],
            held: [false; N],
            held_thrust: RotorVector::<N>::zeros(),
            pinv: *vehicle.pseudo_inverse(),
            full_rank: true,
            speeds: vehicle.clone(),
            speed_limits: (vehicle.min_speeds(), vehicle.max_speeds()),
            band: Band::new(vehicle, 0.0),
            target_scale: DEFAULT_TARGET_SCALE,
            sides_demand: None,
            previous: None,
            scale: RotorVector::<N>::repeat(1.0),
            pinv_scaled: AllocationMatrix::<N>::zeros(),
            magnitude: RotorVector::<N>::zeros(),
            scale_age: u32::MAX,
            target_null: RotorVector::<N>::zeros(),
            target_now: RotorVector::<N>::zeros(),
            sides_box: limits,
            last_box: limits,
            qp: None,
            warm: [None; 3],
            factors: Default::default(),
            solver: Solver::default(),
            secondary: (RotorVector::<N>::zeros(), RotorVector::<N>::repeat(1.0)),
        };
        a.refresh();
        a
    }

    /// Allocates a demanded body wrench (FRD, N and N m).
    pub fn allocate(&mut self, demand: &Wrench) -> Result<Allocation<N>, AllocError> {
        if !demand.iter().all(|v| v.abs() <= MAX_DEMAND) {
            return Err(AllocError::NonFinite((*demand).into()));
        }
        // What the fixed rotors give is given: the rest allocate the remainder.
        let held = self.held.iter().any(|h| *h);
        let rest = if held {
            demand - self.y * self.held_thrust
        } else {
            *demand
        };
        if self.method == Method::Pinv {
            let u = self.pinv * rest + self.held_thrust;
            let (lo, hi) = self.full;
            self.last_box = self.full;
            let clipped = u.zip_zip_map(&lo, &hi, |v, l, h| v.clamp(l, h));
            return Ok(self.finish(clipped, false, demand));
        }
        if self.band.active() {
            self.choose_sides(demand)?;
            self.band.tick();
        }
        // Least squares about a reference: with the band, the last thrusts
        // drawn towards the band's target (the null space then moves slowly
        // and a change of demand moves every rotor by the least); without,
        // zero (the least thrust).
        let r = self.reference();
        let u = if self.band.active() {
            self.refresh_scale();
            self.secondary = (r, self.scale);
            let v = self.pinv_scaled * (rest - self.y * r);
            v.component_mul(&self.scale) + r + self.held_thrust
        } else {
            // Without the band the reference is zero: the least thrust
            // (the held thrusts, +0 when none, also make a -0 thrust +0).
            self.secondary = (r, RotorVector::<N>::repeat(1.0));
            self.pinv * rest + self.held_thrust
        };
        let (lo, hi) = self.sides_box;
        self.last_box = (lo, hi);
        // Branch-free: this is the fast path's test.
        let inside = (0..N).fold(true, |ok, i| ok & (u[i] >= lo[i]) & (u[i] <= hi[i]));
        let (thrust, solved) = if inside && self.full_rank {
            // Inside the box: the optimum about the reference.
            (u, false)
        } else {
            (self.solve_box(demand, Slot::Demand, &r)?, true)
        };
        let a = self.finish(thrust, solved, demand);
        if self.band.active() {
            self.previous = Some(a.thrust);
        }
        Ok(a)
    }

    /// Refreshes the scales from the last thrusts every [`SCALE_EVERY`]
    /// allocations (each at least the band's edge thrust).
    fn refresh_scale(&mut self) {
        self.scale_age = self.scale_age.saturating_add(1);
        if self.scale_age < SCALE_EVERY {
            return;
        }
        self.scale_age = 0;
        let fixed = self.fixed();
        let edge = self.band.target(self.band.signs(), 1.0);
        let last = self.previous.unwrap_or(self.target_now);
        // The thrust magnitudes low-passed (a tenth each refresh: 0.2 s),
        // so that the weights do not chase the thrusts they shape.
        let first = self.magnitude.iter().all(|m| *m == 0.0);
        for i in 0..N {
            let m = last[i].abs().max(edge[i].abs()).max(1e-3);
            self.magnitude[i] = if first {
                m
            } else {
                self.magnitude[i] + 0.1 * (m - self.magnitude[i])
            };
        }
        self.scale = RotorVector::<N>::from_fn(|i, _| {
            if fixed[i] {
                1.0
            } else {
                self.magnitude[i].sqrt()
            }
        });
        let mut ys = self.y;
        for (i, fixed) in fixed.iter().enumerate() {
            let k = if *fixed { 0.0 } else { self.scale[i] };
            ys.column_mut(i).scale_mut(k);
        }
        self.pinv_scaled =
            omni_model::pseudo_inverse(&ys).unwrap_or_else(AllocationMatrix::<N>::zeros);
    }

    /// The reference the demand's thrusts are least squares about (zero
    /// for fixed rotors): without the band zero; with it, the last thrusts
    /// moved [`REFERENCE_DRIFT`] of the way to the band's target. (Drifting
    /// to the unbounded optimum about the target instead left the paper's
    /// vehicle turning at roll 150, pitch -50.)
    #[inline]
    fn reference(&self) -> RotorVector<N> {
        match self.previous {
            Some(p) if self.band.active() => {
                let fixed = self.fixed();
                let r = p + (self.target_now - p) * REFERENCE_DRIFT;
                RotorVector::<N>::from_fn(|i, _| if fixed[i] { 0.0 } else { r[i] })
            }
            _ => self.target_now,
        }
    }

    #[inline]
    fn finish(&self, thrust: RotorVector<N>, solved: bool, demand: &Wrench) -> Allocation<N> {
        let (lo, hi) = &self.last_box;
        // Rounding may leave a polished thrust 1e-13 N past its bound, and a
        // fixed rotor's pseudo-inverse row is zero only to rounding.
        let thrust = thrust.zip_zip_map(lo, hi, |v, l, h| v.clamp(l, h));
        let (band_lo, band_hi) = &self.saturation_band;
        let at_limit = (0..N).fold(false, |s, i| {
            s | (thrust[i] >= band_hi[i]) | (thrust[i] <= band_lo[i])
        });
        // Saturated: a rotor at a limit, or the demand not attained (the
        // band's sides, or a rotor held, can cost some of it).
        let saturated = at_limit || (solved && self.short_of(&thrust, demand));
        let (min, max) = &self.speed_limits;
        let mut speed = self
            .speeds
            .speeds_for_thrusts(&thrust)
            .zip_zip_map(min, max, |s, l, h| s.clamp(l, h));
        // A held rotor gives no thrust, but its drive is told the side it
        // is reversing to, so that the reversal goes on.
        if self.held.contains(&true) {
            for i in (0..N).filter(|&i| self.held[i] && !self.failed[i]) {
                speed[i] = self.band.edge_speed(i, &self.speeds);
            }
        }
        Allocation {
            method: self.method,
            thrust,
            speed,
            achieved: self.y * thrust,
            saturated,
            solved,
        }
    }

    /// Whether `u` falls short of the demand (beyond rounding).
    fn short_of(&self, u: &RotorVector<N>, demand: &Wrench) -> bool {
        let tiny = 1e-12 * (1.0 + self.error(&RotorVector::<N>::zeros(), demand));
        self.error(u, demand) > tiny
    }

    /// f1 of the problem: half the weighted squared wrench error.
    fn error(&self, u: &RotorVector<N>, demand: &Wrench) -> f64 {
        let r = self.y * u - demand;
        0.5 * r.component_mul(&r).dot(&self.weights)
    }
}
