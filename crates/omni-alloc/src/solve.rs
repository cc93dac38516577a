//! Solving one problem of the allocation exactly over its box: shifted and
//! scaled to a problem of least norm, then its active set from the last
//! solution of that problem (warm), the active-set method (cold), Clarabel,
//! and the other starts, each made exact by the polish. A child of the
//! crate root: it works on `Allocator`'s own state.

use omni_model::{Effectiveness, RotorVector, Wrench};

use crate::exact::{Bound, Problem};
use crate::{active_set, qp, AllocError, Allocator, Boxed, Slot, Solver};

impl<const N: usize> Allocator<N> {
    /// The box of a problem: the full one (failed and held rotors fixed at
    /// their thrust), or its sides' box.
    fn box_of(&self, boxed: Boxed) -> (RotorVector<N>, RotorVector<N>) {
        match boxed {
            Boxed::Full => self.full,
            Boxed::Sides => self.sides_box,
        }
    }

    /// The exact optimum of a problem over its box: from the last active
    /// set of that problem (warm), else from the solver's, the clipped
    /// pseudo-inverse's, then all free.
    pub(crate) fn solve_box(
        &mut self,
        demand: &Wrench,
        slot: Slot,
        about: &RotorVector<N>,
    ) -> Result<RotorVector<N>, AllocError> {
        // Least squares about `about`: in v = u - t it is the problem of
        // least norm, with bounds and demand shifted.
        let boxed = slot.boxed();
        let t = match boxed {
            Boxed::Sides => *about,
            Boxed::Full => RotorVector::<N>::zeros(),
        };
        let (lo, hi) = self.box_of(boxed);
        let t = RotorVector::<N>::from_fn(|i, _| if lo[i] == hi[i] { 0.0 } else { t[i] });
        // The demand's problem weighs changes by speed (see `scale`): in
        // v = (u - t) / scale it is again the problem of least norm.
        let scaled = slot == Slot::Demand && self.band.active();
        let s = if scaled {
            self.scale
        } else {
            RotorVector::<N>::repeat(1.0)
        };
        let (lo, hi) = ((lo - t).component_div(&s), (hi - t).component_div(&s));
        let v = self.solve_shifted(
            &(demand - self.y * t),
            &(lo, hi),
            slot as usize,
            scaled.then_some(&s),
        )?;
        Ok(v.component_mul(&s) + t)
    }

    /// The exact least-norm optimum over a box (see `solve_box`).
    fn solve_shifted(
        &mut self,
        demand: &Wrench,
        (lo, hi): &(RotorVector<N>, RotorVector<N>),
        slot: usize,
        scale: Option<&RotorVector<N>>,
    ) -> Result<RotorVector<N>, AllocError> {
        let (lo, hi) = (*lo, *hi);
        let y = match scale {
            Some(s) => Effectiveness::<N>::from_fn(|r, c| self.y[(r, c)] * s[c]),
            None => self.y,
        };
        let problem = Problem {
            y: &y,
            weights: &self.weights,
            lo: &lo,
            hi: &hi,
            demand,
        };
        if self.solver == Solver::ActiveSet {
            if let Some(start) = self.warm[slot] {
                if let Some((u, sets)) = problem.solve_from_with(start, 8, &mut self.factors[slot])
                {
                    self.warm[slot] = Some(sets);
                    return Ok(u);
                }
            }
            // Cold: the active-set method from the least thrust in the box.
            let cold = active_set::solve(&problem, &RotorVector::<N>::zeros());
            if let Some((u, sets)) = cold.and_then(|start| problem.solve_from(start, 64)) {
                self.warm[slot] = Some(sets);
                return Ok(u);
            }
        }
        let fixed: [bool; N] = std::array::from_fn(|i| lo[i] == hi[i]);
        let given = RotorVector::<N>::from_fn(|i, _| if fixed[i] { lo[i] } else { 0.0 });
        let mut own;
        let qp = match (&mut self.qp, scale) {
            // Scaled problems change with the scales: their own QP.
            (_, Some(_)) => {
                own = qp::Qp::new(&y, &self.weights, &lo, &hi, &fixed)?;
                &mut own
            }
            (Some(qp), None) => qp,
            (empty, None) => empty.insert(qp::Qp::new(&y, &self.weights, &lo, &hi, &fixed)?),
        };
        let from_solver = qp.active_set(&(demand - y * given), &lo, &hi, &fixed).ok();
        let mut y_free = y;
        for i in (0..N).filter(|&i| fixed[i]) {
            y_free.column_mut(i).fill(0.0);
        }
        let pinv = omni_model::pseudo_inverse(&y_free).unwrap_or(self.pinv);
        let free = pinv * (demand - y * given) + given;
        let clipped = free.zip_zip_map(&lo, &hi, |v, l, h| v.clamp(l, h));
        // Last, the active-set method from the clipped pseudo-inverse (with
        // Solver::Clarabel it has not run yet; the corrections of the other
        // starts can cycle on degenerate sides' boxes: seen on random walks).
        let starts = from_solver
            .into_iter()
            .chain([problem.sets_of(&clipped, 1e-12), fixed_or_free(&fixed)])
            .chain(active_set::solve(&problem, &clipped));
        for start in starts {
            if let Some((u, sets)) = problem.solve_from(start, 64) {
                self.warm[slot] = Some(sets);
                return Ok(u);
            }
        }
        Err(AllocError::Solver(format!(
            "no exact optimum found for demand {:?}",
            demand.as_slice()
        )))
    }
}

fn fixed_or_free<const N: usize>(fixed: &[bool; N]) -> [Bound; N] {
    std::array::from_fn(|i| if fixed[i] { Bound::Fixed } else { Bound::Free })
}
