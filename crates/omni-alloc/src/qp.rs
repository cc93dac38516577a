//! The Clarabel QP: built once per failure set, then only q changes.
//!
//!   minimise 1/2 u^T (Y^T W Y + eps I) u - (Y^T W w)^T u
//!   subject to  u <= hi, -u <= -lo   (working rotors only)
//!
//! The small eps makes the problem strictly convex and near the lexicographic
//! optimum, so that its active set is (nearly always) the optimum's; the
//! exact answer is then polished from that set (see `exact`).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus,
    SupportedConeT::NonnegativeConeT,
};
use omni_model::{Effectiveness, RotorVector, Wrench};

use crate::exact::Bound;
use crate::{AllocError, Weights};

pub(crate) struct Qp {
    solver: DefaultSolver<f64>,
    /// Rotor index of each QP variable.
    index: Vec<usize>,
    /// Y^T W restricted to working rotors (rows), for q = -(Y^T W) w.
    ytw: Vec<[f64; 6]>,
    q: Vec<f64>,
    /// b = [hi; -lo] over the working rotors, as the solver has it.
    b: Vec<f64>,
}

fn settings() -> Result<DefaultSettings<f64>, AllocError> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .tol_gap_abs(1e-7)
        .tol_gap_rel(1e-7)
        .tol_feas(1e-7)
        .max_iter(100)
        .build()
        .map_err(|e| AllocError::Solver(format!("settings: {e}")))
}

impl Qp {
    pub(crate) fn new<const N: usize>(
        y: &Effectiveness<N>,
        weights: &Weights,
        lo: &RotorVector<N>,
        hi: &RotorVector<N>,
        failed: &[bool; N],
    ) -> Result<Qp, AllocError> {
        let index: Vec<usize> = (0..N).filter(|&i| !failed[i]).collect();
        let n = index.len();
        if n == 0 {
            return Err(AllocError::Solver("every rotor has failed".into()));
        }
        let h = y.transpose() * Effectiveness::<N>::from_fn(|r, c| y[(r, c)] * weights[r]);
        let eps = crate::active_set::REGULARISATION * h.trace() / N as f64;
        // Dense upper triangle of P, column by column.
        let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
        for (cj, &j) in index.iter().enumerate() {
            for (ri, &i) in index.iter().enumerate().take(cj + 1) {
                rowval.push(ri);
                nzval.push(h[(i, j)] + if ri == cj { eps } else { 0.0 });
            }
            colptr.push(rowval.len());
        }
        let p = CscMatrix::new(n, n, colptr, rowval, nzval);
        // A = [I; -I], b = [hi; -lo].
        let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
        for k in 0..n {
            rowval.extend([k, n + k]);
            nzval.extend([1.0, -1.0]);
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(2 * n, n, colptr, rowval, nzval);
        let mut b: Vec<f64> = index.iter().map(|&i| hi[i]).collect();
        b.extend(index.iter().map(|&i| -lo[i]));
        let q = vec![0.0; n];
        let cones = [NonnegativeConeT(2 * n)];
        let solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings()?)
            .map_err(|e| AllocError::Solver(format!("setup: {e}")))?;
        let ytw = index
            .iter()
            .map(|&i| std::array::from_fn(|r| y[(r, i)] * weights[r]))
            .collect();
        Ok(Qp {
            solver,
            index,
            ytw,
            q,
            b,
        })
    }

    /// Solves for a demand and reads off which bounds are active: a bound is
    /// active where its slack is smaller than its dual (strict complementarity).
    pub(crate) fn active_set<const N: usize>(
        &mut self,
        demand: &Wrench,
        lo: &RotorVector<N>,
        hi: &RotorVector<N>,
        failed: &[bool; N],
    ) -> Result<[Bound; N], AllocError> {
        let n = self.index.len();
        let b: Vec<f64> = self
            .index
            .iter()
            .map(|&i| hi[i])
            .chain(self.index.iter().map(|&i| -lo[i]))
            .collect();
        if b != self.b {
            self.solver
                .update_b(&b)
                .map_err(|e| AllocError::Solver(format!("update: {e}")))?;
            self.b = b;
        }
        for (q, row) in self.q.iter_mut().zip(&self.ytw) {
            *q = -row
                .iter()
                .zip(demand.iter())
                .map(|(a, b)| a * b)
                .sum::<f64>();
        }
        self.solver
            .update_q(&self.q)
            .map_err(|e| AllocError::Solver(format!("update: {e}")))?;
        self.solver.solve();
        let sol = &self.solver.solution;
        if !matches!(
            sol.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ) {
            return Err(AllocError::Solver(format!("status {:?}", sol.status)));
        }
        let mut sets = [Bound::Fixed; N];
        for (k, &i) in self.index.iter().enumerate() {
            sets[i] = if sol.s[k] < sol.z[k] {
                Bound::Upper
            } else if sol.s[n + k] < sol.z[n + k] {
                Bound::Lower
            } else {
                Bound::Free
            };
        }
        debug_assert!((0..N).all(|i| failed[i] == (sets[i] == Bound::Fixed)));
        Ok(sets)
    }
}
