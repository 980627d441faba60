//! The constraints the analysis counts, and the ones it sets apart.
//!
//! A constraint whose first and second derivatives over the dofs vanish at the state analysed
//! (every point it reads is pinned, or a one-sided constraint f = pos(g) that is slack, g <= 0)
//! adds a zero row to R, nothing to P = sum_a f_a d2f_a (its d2f_a is zero) and nothing to any
//! second-order form sum_a S_a d2f_a. Its unit vector e_a is then a left null vector of R, which a
//! plain count would report as a state of self stress, though no stress of the structure uses it:
//! a bar between two pinned points, or a slack cable, would each add one to N_s.
//!
//! Such rows are inactive: N_s, the self stresses and Maxwell-Calladine (N_dof - M_active = N0 -
//! N_s) are taken over the active rows of R only, and the inactive rows are listed in the report.
//! Their residuals still enter E, and their parameter derivatives G and p (a bar between pinned
//! points across a sheared box resists the shear). A row with any nonzero derivative over the
//! dofs stays active: a constraint at a stationary point of its own (df = 0, d2f != 0) is a
//! genuine zero row whose stress enters the second-order test.

use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::Mat;

use crate::system::assembly::Evaluation;
use crate::system::System;

/// The inactive rows of a system at its evaluated state, and R restricted to the active ones.
#[derive(Debug)]
pub(crate) struct ActiveRows {
    /// The inactive rows, ascending.
    pub(crate) inactive: Vec<usize>,
    /// For each row, its index among the active rows (`None`: inactive).
    position: Vec<Option<usize>>,
}

impl ActiveRows {
    /// Find the inactive rows of `system` in the evaluation `ev` (of order Hessian).
    pub(crate) fn new(system: &System, ev: &Evaluation) -> Self {
        let m = system.n_constraints();
        let mut inactive = Vec::new();
        for r in 0..m {
            let (s, a) = system.locate_row(r);
            let stencil = system.sets()[s].stencil(a);
            let dof = |k: usize| system.dof_of_var(stencil[k]).is_some();
            let (g, h) = (ev.local_gradient(r), ev.local_hessian(r));
            let n = stencil.len();
            let first = (0..n).any(|k| g[k] != 0.0 && dof(k));
            let second = (0..n * n).any(|kl| h[kl] != 0.0 && dof(kl / n) && dof(kl % n));
            if !first && !second {
                inactive.push(r);
            }
        }
        let mut position = vec![None; m];
        let mut next = 0;
        let mut skip = inactive.iter().peekable();
        for (r, p) in position.iter_mut().enumerate() {
            if skip.peek() == Some(&&r) {
                skip.next();
            } else {
                *p = Some(next);
                next += 1;
            }
        }
        Self { inactive, position }
    }

    /// M_active.
    pub(crate) fn count(&self) -> usize {
        self.position.len() - self.inactive.len()
    }

    /// R's active rows, renumbered in order (`None` when every row is active: use R itself).
    pub(crate) fn restrict(
        &self,
        r: &SparseColMat<usize, f64>,
    ) -> Option<SparseColMat<usize, f64>> {
        if self.inactive.is_empty() {
            return None;
        }
        let s = r.symbolic();
        let (ptr, idx, val) = (s.col_ptr(), s.row_idx(), r.val());
        let mut col_ptr = Vec::with_capacity(r.ncols() + 1);
        let (mut rows, mut vals) = (Vec::new(), Vec::new());
        col_ptr.push(0);
        for j in 0..r.ncols() {
            for k in ptr[j]..ptr[j + 1] {
                if let Some(p) = self.position[idx[k]] {
                    rows.push(p);
                    vals.push(val[k]);
                }
            }
            col_ptr.push(rows.len());
        }
        let symbolic =
            SymbolicSparseColMat::new_checked(self.count(), r.ncols(), col_ptr, None, rows);
        Some(SparseColMat::new(symbolic, vals))
    }

    /// A vector over the active rows as one over every row, zero on the inactive ones.
    pub(crate) fn expand_vector(&self, v: &[f64]) -> Vec<f64> {
        if self.inactive.is_empty() {
            return v.to_vec();
        }
        self.position.iter().map(|p| p.map_or(0.0, |p| v[p])).collect()
    }

    /// Vectors over the active rows (the columns of `s`) as vectors over every row, zero on the
    /// inactive ones.
    pub(crate) fn expand(&self, s: Mat<f64>) -> Mat<f64> {
        if self.inactive.is_empty() {
            return s;
        }
        let mut out = Mat::zeros(self.position.len(), s.ncols());
        for (r, p) in self.position.iter().enumerate() {
            if let Some(p) = *p {
                for j in 0..s.ncols() {
                    out[(r, j)] = s[(p, j)];
                }
            }
        }
        out
    }
}
