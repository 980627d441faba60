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
}

impl Default for NewtonOptions {
    fn default() -> Self {
        Self { force_tol: 1e-13, zero_tol: 1e-10, max_halvings: 30 }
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
}

impl Newton {
    /// Start at the system's current configuration.
    pub fn new(system: &System, options: NewtonOptions) -> Result<Self> {
        let (energy, g) = system.energy_gradient()?;
        let max_force = norm_inf(&g);
        let status = if max_force <= options.force_tol { NewtonStatus::Converged } else { NewtonStatus::Running };
        Ok(Self { options, iterations: 0, energy, max_force, status })
    }

    /// One Newton step; updates the system's dofs.
    pub fn step(&mut self, system: &mut System) -> Result<NewtonStatus> {
        if self.status != NewtonStatus::Running {
            return Ok(self.status);
        }
        let asm = system.evaluate(Order::Hessian)?.assemble(system);
        let e = eigh(asm.hessian.to_dense().as_ref(), true, "the Hessian")?;
        let u = e.vectors.as_ref().unwrap();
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
                self.energy = energy;
                self.max_force = max_force;
                self.status = if max_force <= self.options.force_tol { NewtonStatus::Converged } else { NewtonStatus::Running };
                return Ok(self.status);
            }
            t *= 0.5;
        }
        system.set_dofs(&x0)?;
        self.status = NewtonStatus::Stalled;
        Ok(self.status)
    }

    /// Step until converged or stalled, at most `max_steps` steps.
    pub fn run(&mut self, system: &mut System, max_steps: usize) -> Result<NewtonStatus> {
        while self.status == NewtonStatus::Running && self.iterations < max_steps {
            self.step(system)?;
        }
        Ok(self.status)
    }
}
