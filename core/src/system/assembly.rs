//! Evaluation of all constraints and assembly of the global sparse matrices.
//!
//! With R_an = df_a/dx_n (M x N_dof), the energy E = sum_a f_a^2 / 2 has
//!
//! * gradient dE/dx = R^T f,
//! * Gram term (R^T R)_nm = sum_a R_an R_am,
//! * prestress P_nm = sum_a f_a d2f_a/dx_n dx_m,
//! * Hessian H = R^T R + P,
//!
//! and for every global parameter p (gamma, dilation) the blocks df_a/dp, dE/dp, d2E/dp dx and
//! d2E/dp dq, from the same local derivatives. All four matrices share one sparsity pattern: the
//! union of the stencil-by-stencil blocks, built once per topology.
//!
//! Determinism: each entry of every global matrix or vector is a sum of local contributions in one
//! fixed order (row order of the constraints, then stencil order), whatever the number of threads.
//! Evaluation runs in parallel over blocks of constraints writing disjoint buffers; assembly runs in
//! parallel over matrix entries, each gathering its own contributions.

use std::sync::Arc;

use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::Mat;
use rayon::prelude::*;

use super::layout::Layout;
use super::pattern::{parallel, Pattern};
use super::{Structure, System};
use crate::constraint::{BlockError, Order};
use crate::error::{Result, RigidityError};

/// Constraints per parallel task.
const BLOCK: usize = 1024;

/// Values, local gradients and local Hessians of every constraint at one configuration, with
/// the system's constraint sets, numbering and sparsity pattern they are laid out by (shared,
/// not copied), so that everything assembled from them needs nothing else.
#[derive(Clone)]
pub struct Evaluation {
    order: Order,
    values: Vec<f64>,
    gradients: Vec<f64>,
    hessians: Vec<f64>,
    /// The global variables read by the last evaluation (kept for reuse).
    vars: Vec<f64>,
    structure: Arc<Structure>,
}

impl std::fmt::Debug for Evaluation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Evaluation")
            .field("order", &self.order)
            .field("n_constraints", &self.values.len())
            .field("n_dof", &self.layout().n_dof())
            .finish()
    }
}

impl Evaluation {
    pub(crate) fn compute(system: &System, order: Order) -> Result<Self> {
        let mut ev = Self {
            order,
            values: Vec::new(),
            gradients: Vec::new(),
            hessians: Vec::new(),
            vars: Vec::new(),
            structure: Arc::clone(system.structure()),
        };
        ev.recompute(system, order)?;
        Ok(ev)
    }

    fn layout(&self) -> &Layout {
        &self.structure.layout
    }

    fn pattern(&self) -> &Pattern {
        self.structure.pattern()
    }

    /// Evaluate again, at the system's current variables, to `order`, in this evaluation's own
    /// buffers: an iteration that evaluates once per step (FIRE) allocates nothing after its
    /// first step. The result is the same as [`System::evaluate`]'s.
    pub fn recompute(&mut self, system: &System, order: Order) -> Result<()> {
        if !Arc::ptr_eq(&self.structure, system.structure()) {
            self.structure = Arc::clone(system.structure());
        }
        system.variable_values_into(&mut self.vars)?;
        let m = system.n_constraints();
        // Every buffer is overwritten in full (each stencil's slices are zeroed before its
        // constraint writes them), so a resize without clearing is enough.
        self.values.resize(m, 0.0);
        self.gradients
            .resize(if order >= Order::Gradient { system.layout().grad_offset[m] } else { 0 }, 0.0);
        self.hessians
            .resize(if order >= Order::Hessian { system.layout().hess_offset[m] } else { 0 }, 0.0);
        self.order = order;
        let vars = &self.vars;
        let (values, gradients, hessians) =
            (&mut self.values, &mut self.gradients, &mut self.hessians);

        // Cut the three buffers into blocks of BLOCK constraints (never crossing a set boundary).
        struct Task<'a> {
            set: usize,
            a0: usize,
            values: &'a mut [f64],
            gradients: &'a mut [f64],
            hessians: &'a mut [f64],
        }
        let mut tasks = Vec::new();
        let (mut vrest, mut grest, mut hrest) =
            (&mut values[..], &mut gradients[..], &mut hessians[..]);
        for (s, set) in system.sets().iter().enumerate() {
            let mut a0 = 0;
            while a0 < set.len() {
                let a1 = (a0 + BLOCK).min(set.len());
                let (r0, r1) = (system.row(s, a0), system.row(s, a1 - 1) + 1);
                let ng = if order >= Order::Gradient {
                    system.layout().grad_offset[r1] - system.layout().grad_offset[r0]
                } else {
                    0
                };
                let nh = if order >= Order::Hessian {
                    system.layout().hess_offset[r1] - system.layout().hess_offset[r0]
                } else {
                    0
                };
                let (v, vr) = core::mem::take(&mut vrest).split_at_mut(a1 - a0);
                let (g, gr) = core::mem::take(&mut grest).split_at_mut(ng);
                let (h, hr) = core::mem::take(&mut hrest).split_at_mut(nh);
                (vrest, grest, hrest) = (vr, gr, hr);
                tasks.push(Task { set: s, a0, values: v, gradients: g, hessians: h });
                a0 = a1;
            }
        }
        let run = |t: Task<'_>| {
            let set = &system.sets()[t.set];
            set.evaluate_block(t.a0, vars, order, t.values, t.gradients, t.hessians)
                .map_err(|(a, e)| (t.set, a, e))
        };
        let results: Vec<_> = if tasks.len() > 1 && parallel(m) {
            tasks.into_par_iter().map(run).collect()
        } else {
            tasks.into_iter().map(run).collect()
        };
        if let Some(Err((s, a, e))) = results.into_iter().find(|r| r.is_err()) {
            let set = &system.sets()[s];
            let name = set.name().to_string();
            return Err(match e {
                BlockError::Local(le) => {
                    let var = le.local_var.and_then(|k| set.stencil(a).get(k).copied());
                    RigidityError::Singular {
                        set: name,
                        constraint: a,
                        var,
                        label: var.map(|v| system.label(v)).unwrap_or_default(),
                        reason: le.reason,
                    }
                }
                BlockError::NonFinite { what, value, slot } => {
                    let var = slot.and_then(|k| set.stencil(a).get(k).copied());
                    RigidityError::NonFiniteOutput {
                        set: name,
                        constraint: a,
                        what,
                        value,
                        var,
                        label: var.map(|v| system.label(v)).unwrap_or_default(),
                    }
                }
            });
        }
        Ok(())
    }

    /// The order this evaluation was made to.
    pub fn order(&self) -> Order {
        self.order
    }

    /// f_a for every row.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Local gradient of row `r` (empty below [`Order::Gradient`]).
    pub fn local_gradient(&self, r: usize) -> &[f64] {
        if self.order < Order::Gradient {
            return &[];
        }
        &self.gradients[self.layout().grad_offset[r]..self.layout().grad_offset[r + 1]]
    }

    /// Local Hessian of row `r`, row-major (empty below [`Order::Hessian`]).
    pub fn local_hessian(&self, r: usize) -> &[f64] {
        if self.order < Order::Hessian {
            return &[];
        }
        &self.hessians[self.layout().hess_offset[r]..self.layout().hess_offset[r + 1]]
    }

    /// E = sum_a f_a^2 / 2, summed in row order (from +0.0, so that no constraints give 0, not
    /// Rust's empty sum -0.0).
    pub fn energy(&self) -> f64 {
        0.5 * self.values.iter().fold(0.0, |e, f| e + f * f)
    }

    /// dE/dx = R^T f over the dofs. Needs [`Order::Gradient`].
    pub fn energy_gradient(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.layout().n_dof()];
        self.energy_gradient_into(&mut out);
        out
    }

    /// dE/dx = R^T f over the dofs, written into `out` (length N_dof), without assembling R:
    /// each dof gathers f_a times its entries of R, formed straight from the local gradients, in
    /// the order R^T f with R assembled sums them (the same bits as [`Assembly::gradient`]).
    /// Needs [`Order::Gradient`].
    pub fn energy_gradient_into(&self, out: &mut [f64]) {
        assert!(
            self.order >= Order::Gradient,
            "energy_gradient needs an evaluation of order Gradient"
        );
        assert_eq!(
            out.len(),
            self.layout().n_dof(),
            "energy_gradient_into needs one entry per dof"
        );
        self.pattern().r_transpose_times_local(&self.gradients, &self.values, out);
    }

    /// dE/dp for every parameter p. Needs [`Order::Gradient`].
    pub fn parameter_gradient(&self) -> Vec<f64> {
        assert!(
            self.order >= Order::Gradient,
            "parameter_gradient needs an evaluation of order Gradient"
        );
        let mut out = vec![0.0; self.structure.param_names.len()];
        for &(r, k, p) in &self.pattern().param_slots {
            out[p] += self.values[r] * self.gradients[self.layout().grad_offset[r] + k];
        }
        out
    }

    /// Assemble every global matrix. Needs [`Order::Hessian`].
    pub fn assemble(&self) -> Assembly {
        assert!(self.order >= Order::Hessian, "assemble needs an evaluation of order Hessian");
        let pat = self.pattern();
        let r_vals = pat.rigidity_values(&self.gradients);
        let gradient = pat.r_transpose_times(&r_vals, &self.values);
        let (gram, pre) =
            pat.gram_and_weighted(self.layout(), &self.gradients, &self.hessians, &self.values);
        let hess: Vec<f64> = if parallel(gram.len()) {
            gram.par_iter().zip(pre.par_iter()).map(|(g, p)| g + p).collect()
        } else {
            gram.iter().zip(&pre).map(|(g, p)| g + p).collect()
        };
        let (m, n) = (self.layout().n_constraints(), self.layout().n_dof());
        let symbolic_r = SymbolicSparseColMat::new_checked(
            m,
            n,
            pat.r_col_ptr.clone(),
            None,
            pat.r_row_idx.clone(),
        );
        Assembly {
            energy: self.energy(),
            residuals: self.values.clone(),
            gradient,
            rigidity: SparseColMat::new(symbolic_r, r_vals),
            gram: SparseColMat::new(self.symbolic_h(), gram),
            prestress: SparseColMat::new(self.symbolic_h(), pre),
            hessian: SparseColMat::new(self.symbolic_h(), hess),
            parameters: self.parameter_blocks(),
        }
    }

    /// The pattern of R^T R, P and H (N_dof x N_dof).
    fn symbolic_h(&self) -> SymbolicSparseColMat<usize> {
        let (pat, n) = (self.pattern(), self.layout().n_dof());
        SymbolicSparseColMat::new_checked(n, n, pat.h_col_ptr.clone(), None, pat.h_row_idx.clone())
    }

    /// df_a/dp, dE/dp = sum_a f_a df_a/dp and the mixed second derivatives
    /// d2E/dp dx_n = sum_a (df_a/dx_n df_a/dp + f_a d2f_a/dp dx_n) (and likewise d2E/dp dq), from
    /// every row whose stencil holds a parameter, sequentially in row order.
    fn parameter_blocks(&self) -> ParameterBlocks {
        let (layout, sets) = (self.layout(), &self.structure.sets);
        let (m, n, np) = (layout.n_constraints(), layout.n_dof(), self.structure.param_names.len());
        let mut df_dp = vec![vec![0.0; m]; np];
        let mut de_dp = vec![0.0; np];
        let mut d2e_dp_dx = vec![vec![0.0; n]; np];
        let mut d2e_dp_dq = vec![0.0; np * np];
        let slots = &self.pattern().param_slots;
        let mut slot = 0;
        while slot < slots.len() {
            let r = slots[slot].0;
            let end = slot + slots[slot..].iter().take_while(|s| s.0 == r).count();
            let (s, a) = layout.locate_row(r);
            let stencil = sets[s].stencil(a);
            let (g0, h0, nr) = (layout.grad_offset[r], layout.hess_offset[r], stencil.len());
            let f = self.values[r];
            for &(_, k, p) in &slots[slot..end] {
                let gk = self.gradients[g0 + k];
                df_dp[p][r] += gk;
                de_dp[p] += f * gk;
                for (l, &var) in stencil.iter().enumerate() {
                    let h = self.gradients[g0 + l] * gk + f * self.hessians[h0 + k * nr + l];
                    if let Some(d) = layout.dof_of_var(var) {
                        d2e_dp_dx[p][d] += h;
                    } else if let Some(q) = layout.param_of_var(var) {
                        d2e_dp_dq[p * np + q] += h;
                    }
                }
            }
            slot = end;
        }
        ParameterBlocks {
            names: self.structure.param_names.clone(),
            df_dp,
            de_dp,
            d2e_dp_dx,
            d2e_dp_dq,
        }
    }

    /// The stress-weighted second derivative sum_a w_a d2f_a/dx dx (N_dof x N_dof), for any
    /// weights w over the rows: w = f gives P, w = a self stress gives the form of the
    /// second-order test. Needs [`Order::Hessian`].
    pub fn weighted_hessian(&self, w: &[f64]) -> Result<SparseColMat<usize, f64>> {
        assert!(
            self.order >= Order::Hessian,
            "weighted_hessian needs an evaluation of order Hessian"
        );
        if w.len() != self.values.len() {
            return Err(RigidityError::Invalid(format!(
                "{} weights given for {} constraints",
                w.len(),
                self.values.len()
            )));
        }
        let (_, vals) = self.pattern().gram_and_weighted(self.layout(), &[], &self.hessians, w);
        Ok(SparseColMat::new(self.symbolic_h(), vals))
    }
}

/// Derivatives with respect to the global parameters, next to the matrices over dofs.
#[derive(Debug, Clone)]
pub struct ParameterBlocks {
    /// Parameter names, in the system's order.
    pub names: Vec<String>,
    /// df_a/dp: one vector of length M per parameter.
    pub df_dp: Vec<Vec<f64>>,
    /// dE/dp.
    pub de_dp: Vec<f64>,
    /// d2E/dp dx: one vector of length N_dof per parameter (the `b` of the shear modulus).
    pub d2e_dp_dx: Vec<Vec<f64>>,
    /// d2E/dp dq, row-major n_params x n_params.
    pub d2e_dp_dq: Vec<f64>,
}

impl ParameterBlocks {
    /// Index of the parameter called `name`.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// d2E/dp dq for parameters `p` and `q`.
    pub fn second(&self, p: usize, q: usize) -> f64 {
        self.d2e_dp_dq[p * self.names.len() + q]
    }
}

/// Every global derivative of E at one configuration.
#[derive(Debug, Clone)]
pub struct Assembly {
    /// E = sum f^2 / 2.
    pub energy: f64,
    /// f_a, in row order.
    pub residuals: Vec<f64>,
    /// dE/dx over the dofs.
    pub gradient: Vec<f64>,
    /// The rigidity matrix R (M x N_dof).
    pub rigidity: SparseColMat<usize, f64>,
    /// The Gram term R^T R (N_dof x N_dof, both triangles stored).
    pub gram: SparseColMat<usize, f64>,
    /// The prestress matrix P = sum_a f_a d2f_a (both triangles stored).
    pub prestress: SparseColMat<usize, f64>,
    /// The Hessian H = R^T R + P (both triangles stored).
    pub hessian: SparseColMat<usize, f64>,
    /// Parameter blocks.
    pub parameters: ParameterBlocks,
}

impl Assembly {
    /// Largest |dE/dx_n|.
    pub fn max_force(&self) -> f64 {
        self.gradient.iter().fold(0.0, |m, g| m.max(g.abs()))
    }
}

/// A sparse matrix as a dense faer matrix.
pub fn dense(m: &SparseColMat<usize, f64>) -> Mat<f64> {
    m.to_dense()
}

impl System {
    /// Evaluate every constraint to `order`, in parallel; deterministic for any thread count.
    pub fn evaluate(&self, order: Order) -> Result<Evaluation> {
        Evaluation::compute(self, order)
    }

    /// The energy E = sum_a f_a^2 / 2.
    pub fn energy(&self) -> Result<f64> {
        Ok(self.evaluate(Order::Value)?.energy())
    }

    /// The constraint values f_a, in row order.
    pub fn residuals(&self) -> Result<Vec<f64>> {
        Ok(self.evaluate(Order::Value)?.values().to_vec())
    }

    /// E and dE/dx over the dofs.
    pub fn energy_gradient(&self) -> Result<(f64, Vec<f64>)> {
        let ev = self.evaluate(Order::Gradient)?;
        Ok((ev.energy(), ev.energy_gradient()))
    }

    /// Assemble R, Gram, P, H and the parameter blocks.
    pub fn assemble(&self) -> Result<Assembly> {
        Ok(self.evaluate(Order::Hessian)?.assemble())
    }
}

#[cfg(test)]
mod tests {
    use crate::constraint::spring::{dsl_spring_set, triangulated_lattice};
    use crate::system::{PeriodicBox, System};
    use crate::Order;

    #[test]
    fn the_gradient_scatter_has_the_column_sums_bits() {
        // R^T f by one pass over the constraints' gradients, against one sum per column of R,
        // on a prestressed periodic network under shear (every dof in six springs).
        let (coords, springs, side) = triangulated_lattice(6, 0.2, 0.9, 5);
        let mut b = System::builder(coords, 2);
        let le = b.periodic_box(PeriodicBox { lx: side, ly: side, gamma: 0.05, lz: None });
        let system = b.constraints(dsl_spring_set(&springs, le, 2.0)).build().unwrap();
        let ev = system.evaluate(Order::Gradient).unwrap();
        let n = system.n_dof();
        let (mut scatter, mut columns) = (vec![1.0; n], vec![1.0; n]);
        ev.pattern().r_transpose_times_local(&ev.gradients, &ev.values, &mut scatter);
        ev.pattern().r_transpose_by_columns(&ev.gradients, &ev.values, &mut columns);
        let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&scatter), bits(&columns));
        assert!(scatter.iter().any(|&g| g.abs() > 1e-3), "a stressed network has forces");
    }
}
