//! How an allocator's problem is set and read: the solver, the weights,
//! the band's margin and hysteresis, the supply's share of top speed,
//! failed and held rotors, and what follows from them (`refresh`: the full
//! box, the pseudo-inverse, the QP and the warm starts dropped). A child
//! of the crate root: it works on `Allocator`'s own state.

use omni_model::{Effectiveness, RotorVector, Wrench};

use crate::band::{self, Band};
use crate::{AllocError, AllocationMatrix, Allocator, Method, Solver, Weights, WEIGHT_RANGE};

impl<const N: usize> Allocator<N> {
    /// Chooses what finds the active set (the answer is the same exact
    /// optimum either way; [`Solver::Clarabel`] is the tests' reference).
    pub fn set_solver(&mut self, solver: Solver) {
        self.solver = solver;
        self.warm = [None; 3];
    }

    /// Method in use.
    pub fn method(&self) -> Method {
        self.method
    }

    /// Thrust bounds of each rotor, N: (lower, upper); zero for failed and
    /// held rotors (the full box, band aside).
    pub fn bounds(&self) -> (RotorVector<N>, RotorVector<N>) {
        self.full
    }

    /// The box the last allocation is the exact optimum over: the band's
    /// box of the rotors' sides, or the full box when no side could attain
    /// the demand as well (a crossing through the band).
    pub fn last_box(&self) -> (RotorVector<N>, RotorVector<N>) {
        self.last_box
    }

    /// The secondary objective the last allocation is exact for, as
    /// (centre, scales), N and sqrt(N): among the thrusts u of least
    /// weighted wrench error over [`Allocator::last_box`], the least
    /// sum_i ((u_i - centre_i) / scale_i)^2 (without the band: centre 0,
    /// scales 1, the least thrust).
    pub fn last_secondary(&self) -> (RotorVector<N>, RotorVector<N>) {
        self.secondary
    }

    /// Effectiveness matrix used, body FRD.
    pub fn effectiveness(&self) -> &Effectiveness<N> {
        &self.y
    }

    /// Weights in use.
    pub fn weights(&self) -> &Weights {
        &self.weights
    }

    /// Sets the per-axis weights (all positive and finite).
    pub fn set_weights(&mut self, weights: Weights) -> Result<(), AllocError> {
        // Squared errors of 1e308-weighted newtons overflow to NaN.
        if !weights
            .iter()
            .all(|w| (WEIGHT_RANGE.0..=WEIGHT_RANGE.1).contains(w))
        {
            return Err(AllocError::BadWeights(weights.into()));
        }
        self.weights = weights;
        self.qp = None;
        self.warm = [None; 3];
        Ok(())
    }

    /// Keeps reversible rotors at least `margin` times their drive's band
    /// speed from zero (0: no band), and least squares about `target`
    /// times it on their sides.
    pub fn set_band_margin(&mut self, margin: f64, target: f64) {
        let signs = *self.band.signs();
        let hysteresis = self.band.hysteresis;
        self.band = Band::new(&self.speeds, margin);
        self.band.hysteresis = hysteresis;
        if self.band.active() {
            self.band.set_signs(signs);
        }
        self.target_scale = target;
        self.update_target();
    }

    /// The target of the sides' box, N (zero for fixed rotors or no band).
    pub(crate) fn target(&self) -> RotorVector<N> {
        if !self.band.active() {
            return RotorVector::<N>::zeros();
        }
        let fixed = self.fixed();
        let t = self.band.target(self.band.signs(), self.target_scale);
        RotorVector::<N>::from_fn(|i, _| if fixed[i] { 0.0 } else { t[i] })
    }

    /// The target's null-space part for the free rotors (after the sides
    /// or the fixed rotors changed).
    pub(crate) fn update_target(&mut self) {
        let t = self.target();
        let fixed = self.fixed();
        let mut y = self.y;
        for i in (0..N).filter(|&i| fixed[i]) {
            y.column_mut(i).fill(0.0);
        }
        self.target_null = t - self.pinv * (y * t);
        self.target_now = t;
        self.sides_box = self.band.bounds(&self.full, self.band.signs());
    }

    /// Takes new sides.
    pub(crate) fn set_sides(&mut self, sides: [f64; N]) {
        if sides != *self.band.signs() {
            self.band.set_signs(sides);
            self.update_target();
        }
    }

    /// The band's state: each rotor's side.
    pub fn band(&self) -> &Band<N> {
        &self.band
    }

    /// The band's hysteresis (when a change of a rotor's side is worth it).
    pub fn set_band_hysteresis(&mut self, h: band::Hysteresis) {
        self.band.hysteresis = h;
    }

    /// The share (0..1) of their rated top speed the drives reach on the
    /// battery now: the speed limits scale by it, the thrust limits by its
    /// square (thrust goes as n|n|).
    pub fn set_supply(&mut self, fraction: f64) {
        let f = if fraction.is_finite() {
            fraction.clamp(0.0, 1.0)
        } else {
            1.0
        };
        if f == self.supply {
            return;
        }
        self.supply = f;
        self.limits = (self.rated.0 * (f * f), self.rated.1 * (f * f));
        let v = &self.speeds;
        self.speed_limits = (v.min_speeds() * f, v.max_speeds() * f);
        self.refresh();
    }

    /// The share of the rated top speed the allocation allows (0..1).
    pub fn supply(&self) -> f64 {
        self.supply
    }

    /// Marks rotors failed (thrust held at 0); allocation goes on with the rest.
    pub fn set_failed(&mut self, failed: [bool; N]) {
        if failed != self.failed {
            self.failed = failed;
            self.refresh();
        }
    }

    /// Holds rotors at their present thrust (N) for now: their drives are
    /// reversing, and the allocation goes on with the rest.
    pub fn set_held(&mut self, held: [bool; N], thrust: &RotorVector<N>) {
        let thrust = RotorVector::<N>::from_fn(|i, _| {
            if held[i] && !self.failed[i] {
                thrust[i]
            } else {
                0.0
            }
        });
        if held != self.held {
            self.held = held;
            self.held_thrust = thrust;
            self.refresh();
        } else if thrust != self.held_thrust {
            self.held_thrust = thrust;
            for i in (0..N).filter(|&i| held[i] && !self.failed[i]) {
                self.full.0[i] = thrust[i];
                self.full.1[i] = thrust[i];
                self.sides_box.0[i] = thrust[i];
                self.sides_box.1[i] = thrust[i];
            }
        }
    }

    /// Failed rotors.
    pub fn failed(&self) -> &[bool; N] {
        &self.failed
    }

    /// Thrusts of the pseudo-inverse over the working rotors, unclipped, N.
    pub fn pseudo_inverse_thrust(&self, demand: &Wrench) -> RotorVector<N> {
        self.pinv * demand
    }

    /// Whether the working rotors can still produce every wrench direction.
    pub fn full_rank(&self) -> bool {
        self.full_rank
    }

    pub(crate) fn fixed(&self) -> [bool; N] {
        std::array::from_fn(|i| self.failed[i] || self.held[i])
    }

    pub(crate) fn refresh(&mut self) {
        let fixed = self.fixed();
        let mut y = self.y;
        self.full = self.limits;
        for i in (0..N).filter(|&i| fixed[i]) {
            y.column_mut(i).fill(0.0);
            let held = if self.failed[i] {
                0.0
            } else {
                self.held_thrust[i]
            };
            self.full.0[i] = held;
            self.full.1[i] = held;
        }
        let (lo, hi) = self.full;
        let tol = 1e-9 * (self.limits.1 - self.limits.0).amax().max(1.0);
        let edge = |i: usize, v: f64| if fixed[i] { v } else { 0.0 };
        self.saturation_band = (
            RotorVector::<N>::from_fn(|i, _| lo[i] + tol - edge(i, f64::INFINITY)),
            RotorVector::<N>::from_fn(|i, _| hi[i] - tol + edge(i, f64::INFINITY)),
        );
        let (rank, _) = omni_model::vehicle::rank(&y);
        self.full_rank = rank == 6;
        self.pinv = if self.full_rank {
            omni_model::pseudo_inverse(&y).unwrap_or_else(AllocationMatrix::<N>::zeros)
        } else {
            AllocationMatrix::<N>::zeros()
        };
        self.qp = None;
        self.warm = [None; 3];
        self.scale_age = u32::MAX;
        self.last_box = self.full;
        self.update_target();
    }
}
