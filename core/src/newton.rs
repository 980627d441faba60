//! Newton's method with the exact Hessian, as a state machine whose caller owns the loop.
//!
//! Each step solves H dx = -g on the nonzero spectrum of H (|lambda| >= zero_tol), with |lambda|
//! in place of lambda so that a negative direction is descended rather than climbed, then backtracks
//! until the energy does not rise. Zero modes (trivial motions, floppy modes) are left alone. This
//! dense version factorises H by a symmetric eigendecomposition: for systems up to a few thousand
//! dofs; it takes the force to the limit of double precision in a few steps from a point FIRE has
//! brought near the minimum.

use crate::constraint::Order;
use crate::eigen::{eigh, norm_inf};
use crate::error::Result;
use crate::system::System;

/// Settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonOptions {
    /// Converged when max |dE/dx| is at most this.
    pub force_tol: f64,
    /// Eigenvalues of H with |lambda| below this are not inverted.
    pub zero_tol: f64,
    /// Halvings of the step before giving up on a descent.
    pub max_halvings: usize,
    /// Above this many dofs the step is solved by a sparse Cholesky factorisation of H + mu I
    /// (mu = `shift` times the largest diagonal entry, raised tenfold until H + mu I is positive
    /// definite) instead of the dense eigendecomposition.
    pub dense_limit: usize,
    /// Relative regularisation of the sparse step.
    pub shift: f64,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        Self { force_tol: 1e-13, zero_tol: 1e-10, max_halvings: 30, dense_limit: 800, shift: 1e-12 }
    }
}

/// Where the iteration stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NewtonStatus {
    /// Keep stepping.
    Running,
    /// max |dE/dx| <= force_tol.
    Converged,
    /// No step lowers the energy or the force any more: the limit of the arithmetic.
    Stalled,
}

/// The state: iteration count, energy and max force at the current point.
#[derive(Debug, Clone)]
pub struct Newton {
    /// Settings.
    pub options: NewtonOptions,
    /// Steps taken.
    pub iterations: usize,
    /// E at the current point.
    pub energy: f64,
    /// max |dE/dx| at the current point.
    pub max_force: f64,
    /// Status after the last step.
    pub status: NewtonStatus,
    slow: usize,
}

impl Newton {
    /// Start at the system's current configuration.
    pub fn new(system: &System, options: NewtonOptions) -> Result<Self> {
        let (energy, g) = system.energy_gradient()?;
        let max_force = norm_inf(&g);
        let status = if max_force <= options.force_tol { NewtonStatus::Converged } else { NewtonStatus::Running };
        Ok(Self { options, iterations: 0, energy, max_force, status, slow: 0 })
    }

    /// One Newton step; updates the system's dofs.
    pub fn step(&mut self, system: &mut System) -> Result<NewtonStatus> {
        if self.status != NewtonStatus::Running {
            return Ok(self.status);
        }
        let asm = system.evaluate(Order::Hessian)?.assemble(system);
        let dx = if asm.gradient.len() <= self.options.dense_limit {
            self.dense_step(&asm)?
        } else {
            self.sparse_step(&asm)?
        };
        let x0 = system.dofs();
        let mut t = 1.0;
        self.iterations += 1;
        for _ in 0..=self.options.max_halvings {
            system.set_dofs(&x0)?;
            system.displace(&dx, t);
            let (energy, grad) = system.energy_gradient()?;
            let max_force = norm_inf(&grad);
            // Accept a step that lowers the energy, or (at the precision limit, where energy
            // differences are rounding) one that keeps the energy to within rounding and lowers
            // the force.
            let rounding = 16.0 * f64::EPSILON * self.energy.abs();
            if energy < self.energy || (energy <= self.energy + rounding && max_force < self.max_force) {
                // Newton near a minimum cuts the force by orders of magnitude per step; three steps
                // in a row that do not halve it mean the arithmetic's limit is reached.
                self.slow = if max_force > 0.5 * self.max_force { self.slow + 1 } else { 0 };
                self.energy = energy;
                self.max_force = max_force;
                self.status = if max_force <= self.options.force_tol {
                    NewtonStatus::Converged
                } else if self.slow >= 3 {
                    NewtonStatus::Stalled
                } else {
                    NewtonStatus::Running
                };
                return Ok(self.status);
            }
            t *= 0.5;
        }
        system.set_dofs(&x0)?;
        self.status = NewtonStatus::Stalled;
        Ok(self.status)
    }

    /// dx = -sum over |lambda| >= zero_tol of (u . g) u / |lambda|.
    fn dense_step(&self, asm: &crate::assembly::Assembly) -> Result<Vec<f64>> {
        let e = eigh(asm.hessian.to_dense().as_ref(), true, "the Hessian")?;
        let u = e.vectors.as_ref().expect("vectors were asked for");
        let g = &asm.gradient;
        let n = g.len();
        let mut dx = vec![0.0; n];
        for (l, &lambda) in e.values.iter().enumerate() {
            if lambda.abs() < self.options.zero_tol {
                continue;
            }
            let ug: f64 = (0..n).map(|i| u[(i, l)] * g[i]).sum();
            let c = -ug / lambda.abs();
            for (i, d) in dx.iter_mut().enumerate() {
                *d += c * u[(i, l)];
            }
        }
        Ok(dx)
    }

    /// dx = -(H + mu I)^{-1} g by a sparse Cholesky factorisation.
    fn sparse_step(&self, asm: &crate::assembly::Assembly) -> Result<Vec<f64>> {
        use faer::linalg::solvers::Solve;
        let h = &asm.hessian;
        let n = h.nrows();
        let (sym, vals) = h.parts();
        let mut diag_max = 0.0f64;
        for j in 0..n {
            for e in sym.col_ptr()[j]..sym.col_ptr()[j + 1] {
                if sym.row_idx()[e] == j {
                    diag_max = diag_max.max(vals[e].abs());
                }
            }
        }
        let mut mu = self.options.shift * diag_max.max(f64::MIN_POSITIVE);
        for _ in 0..20 {
            let mut shifted = vals.to_vec();
            for j in 0..n {
                for e in sym.col_ptr()[j]..sym.col_ptr()[j + 1] {
                    if sym.row_idx()[e] == j {
                        shifted[e] += mu;
                    }
                }
            }
            let m = faer::sparse::SparseColMat::new(sym.to_owned().map_err(|_| crate::RigidityError::Numerical { what: "copying the Hessian pattern".into() })?, shifted);
            if let Ok(llt) = m.sp_cholesky(faer::Side::Lower) {
                let rhs = faer::Mat::from_fn(n, 1, |i, _| -asm.gradient[i]);
                let x = llt.solve(&rhs);
                return Ok((0..n).map(|i| x[(i, 0)]).collect());
            }
            mu *= 10.0;
        }
        Err(crate::RigidityError::Numerical { what: "the sparse Cholesky factorisation of H + mu I".into() })
    }

    /// Step until converged or stalled, at most `max_steps` steps.
    pub fn run(&mut self, system: &mut System, max_steps: usize) -> Result<NewtonStatus> {
        while self.status == NewtonStatus::Running && self.iterations < max_steps {
            self.step(system)?;
        }
        Ok(self.status)
    }
}
