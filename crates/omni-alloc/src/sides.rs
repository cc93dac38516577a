//! How the allocator chooses the sides the band's rotors run on (see
//! `band`): on the demand low-passed over [`SIDES_FILTER`] allocations,
//! with hysteresis, all at once, never while a drive reverses; and, when
//! the full box's optimum leaves rotors inside the band, sign patterns of
//! the null space. A child of the crate root: it works on `Allocator`'s
//! own state.

use omni_model::{RotorVector, Wrench};

use crate::{AllocError, Allocator, Slot};

/// Allocations the demand that chooses the sides is low-passed over
/// (a first-order filter; 0.1 s at 1 kHz).
const SIDES_FILTER: f64 = 100.0;

/// Sides that attain the demand are changed when they need more than this
/// many times the squared thrust of the full box's optimum (and target).
const THRUST_RATIO: f64 = 2.0;

/// Sign patterns tried when the rotors that block a force are all inside
/// the band (see `Allocator::null_sides`).
const NULL_PATTERNS: usize = 4;

impl<const N: usize> Allocator<N> {
    /// Chooses the sides on the demand low-passed over [`SIDES_FILTER`]
    /// allocations (the torque of a turn comes and goes; what holds an
    /// attitude stays): the sides stay while their box attains it, or while
    /// the full box does not do better by the hysteresis gain. Otherwise
    /// the rotors take the sides of the full box's optimum (those it leaves
    /// inside the band keep theirs), together, and no side changes while a
    /// drive is reversing: each crossing is made once. Measured on the
    /// 15-degree grid of the three reversible vehicles: changing one rotor
    /// at a time, choosing on the present demand, or on its chosen alone,
    /// each left attitudes where rotors flipped for ever or the vehicle was
    /// lost; filtering over 50 or 200 allocations did worse than 100.
    pub(crate) fn choose_sides(&mut self, demand: &Wrench) -> Result<(), AllocError> {
        let chosen = match self.sides_demand {
            Some(d) => d + (demand - d) / SIDES_FILTER,
            None => *demand,
        };
        self.sides_demand = Some(chosen);
        if !self.band.decided() {
            let u = self.pinv * (chosen - self.y * self.held_thrust) + self.held_thrust;
            let sides = self.band.proposal(&u, false);
            self.set_sides(sides);
        }
        if self.held.iter().zip(&self.failed).any(|(h, f)| *h && !*f) {
            return Ok(());
        }
        // No rotor is held here: the held thrusts are all zero.
        let (lo, hi) = self.sides_box;
        let u = self.pinv * chosen + self.target_null;
        if (0..N).all(|i| u[i] >= lo[i] && u[i] <= hi[i]) && self.full_rank {
            return Ok(());
        }
        let us = self.solve_box(&chosen, Slot::ChosenSides, &{ self.target_now })?;
        let tiny = 1e-12 * (1.0 + self.error(&RotorVector::<N>::zeros(), &chosen));
        let e = self.error(&us, &chosen);
        let t = self.band.target(self.band.signs(), self.target_scale);
        // Decided without the full box's optimum where it cannot change the
        // decision below: its error is at least 0, and where the sides
        // attain the demand its squared thrust is at least
        // `least_attaining` (the saturated circle of the closed-loop bench:
        // 1589 of 1636 full-box solves skipped).
        if e <= tiny
            && us.norm_squared()
                <= THRUST_RATIO * (self.least_attaining(&chosen, e) + t.norm_squared())
        {
            return Ok(());
        }
        if e > tiny && (2.0 * e).sqrt() <= self.band.hysteresis.gain {
            return Ok(());
        }
        let uf = self.solve_box(&chosen, Slot::ChosenFull, &RotorVector::<N>::zeros())?;
        let ef = self.error(&uf, &chosen);
        // Hysteresis: a change of side must gain, in the weighted error
        // norm |W^1/2 (Y u - w)| = sqrt(2 f1), or, when the sides attain
        // the demand, in thrust: sides that need THRUST_RATIO times the
        // full box's squared thrust (internal forces the band forced) leave
        // no room to control.
        let costly = us.norm_squared() > THRUST_RATIO * (uf.norm_squared() + t.norm_squared());
        if e <= tiny && !costly {
            return Ok(());
        }
        let loss = (2.0 * e).sqrt() - (2.0 * ef).sqrt();
        let h = self.band.hysteresis;
        if e > tiny && loss <= h.gain {
            return Ok(());
        }
        let sides = self
            .band
            .proposal(&uf, e > tiny && loss > h.urgent * h.gain);
        if sides != *self.band.signs() {
            self.set_sides(sides);
            return Ok(());
        }
        // The full optimum attains the demand but leaves the rotors that
        // block inside the band (a level hover of a vehicle with rotors
        // across the lift, whose thrusts are all zero there): sides the
        // null space can hold them clear on, if some do better.
        if ef > tiny {
            return Ok(());
        }
        let saved = (self.band, self.target_null, self.target_now, self.sides_box);
        for pattern in 0..NULL_PATTERNS {
            let tried = self.null_sides(&uf, pattern);
            if tried == sides {
                continue;
            }
            self.set_sides(tried);
            let ut = self.solve_box(&chosen, Slot::ChosenSides, &{ self.target_now })?;
            if (2.0 * e).sqrt() - (2.0 * self.error(&ut, &chosen)).sqrt()
                > self.band.hysteresis.gain
            {
                return Ok(());
            }
            // Not taken: as if never tried (dwell counts included).
            (self.band, self.target_null, self.target_now, self.sides_box) = saved;
        }
        Ok(())
    }

    /// A lower bound on the squared thrust of the full box's optimum for a
    /// demand `w` that the sides' box attains within the error `e` (f1):
    /// the full box then attains a wrench w* within that error too, with
    /// at least the least norm that gives w* at all, |Y+ w*| >=
    /// |Y+ w| - |Y+ W^-1/2|_F sqrt(2 e); less a millionth for rounding.
    fn least_attaining(&self, w: &Wrench, e: f64) -> f64 {
        let gain = self
            .pinv
            .column_iter()
            .zip(self.weights.iter())
            .map(|(c, wk)| c.norm_squared() / wk)
            .sum::<f64>()
            .sqrt();
        let least = ((self.pinv * w).norm() - gain * (2.0 * e).sqrt()).max(0.0);
        least * least * (1.0 - 1e-6)
    }

    /// The sides of `u` moved along the null space of the free rotors (the
    /// projection of a fixed sign pattern, one of [`NULL_PATTERNS`]): the
    /// rotors inside the band take the sides of that move.
    fn null_sides(&self, u: &RotorVector<N>, pattern: usize) -> [f64; N] {
        let r = RotorVector::<N>::from_fn(|i, _| {
            let bit = (i * (pattern + 1) + pattern / 2) % 2;
            (if bit == 0 { 1.0 } else { -1.0 }) * (1.0 + 0.1 * i as f64)
        });
        let fixed = self.fixed();
        let mut y = self.y;
        for i in (0..N).filter(|&i| fixed[i]) {
            y.column_mut(i).fill(0.0);
        }
        let move_ = r - self.pinv * (y * r);
        let now = *self.band.signs();
        std::array::from_fn(|i| {
            if fixed[i] || !self.band.inside(i, u[i]) || !self.band.may_change(i) || move_[i] == 0.0
            {
                now[i]
            } else {
                move_[i].signum()
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Method;
    use omni_model::{Vehicle, GRAVITY};

    /// The bound the sides' shortcut stands on: the full box's optimum of a
    /// demand it attains needs at least `least_attaining` of squared
    /// thrust. Over random demands from hover to beyond the rotors, with
    /// no, one and two failed rotors; it must bind (within 1 % of the
    /// optimum) for most attained demands, or it would skip nothing.
    #[test]
    fn the_least_attaining_thrust_bounds_the_full_box_optimum() {
        let v = Vehicle::paper_default();
        let hover = v.hover_wrench(GRAVITY);
        let mut seed = 12345u64;
        let mut draw = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for failed in [vec![], vec![2], vec![0, 5]] {
            let mut a = Allocator::new(&v, Method::Qp);
            a.set_failed(std::array::from_fn(|i| failed.contains(&i)));
            let (mut attained, mut tight) = (0, 0);
            for k in 0..400 {
                let reach = [5.0, 20.0, 60.0][k % 3];
                let w = hover
                    + Wrench::from_fn(|i, _| draw() * if i < 3 { reach } else { reach / 10.0 });
                let uf = a
                    .solve_box(&w, Slot::ChosenFull, &RotorVector::<8>::zeros())
                    .expect("solved");
                let e = a.error(&uf, &w);
                let tiny = 1e-12 * (1.0 + a.error(&RotorVector::<8>::zeros(), &w));
                if e > tiny {
                    continue;
                }
                attained += 1;
                let least = a.least_attaining(&w, e);
                let norm = uf.norm_squared();
                assert!(least <= norm, "{failed:?} {k}: {least} > {norm}");
                if least >= 0.99 * norm {
                    tight += 1;
                }
            }
            assert!(attained >= 100, "{failed:?}: {attained} attained");
            assert!(
                2 * tight >= attained,
                "{failed:?}: {tight} of {attained} tight"
            );
        }
    }
}
