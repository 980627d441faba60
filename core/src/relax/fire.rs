//! FIRE, the fast inertial relaxation engine (Bitzek et al. 2006), as a state machine whose caller
//! owns the loop.
//!
//! Unit masses, semi-implicit Euler steps. After each step, with power F.V: if positive, mix the
//! velocity towards the force, V <- (1 - alpha) V + alpha |V| F/|F|, and after `n_min` such steps grow
//! dt (up to dt_max) and shrink alpha; if not, stop (V = 0), halve dt and reset alpha. Converged when
//! max_n |F_n| <= force_tol, with no additive floor on |F| (one that some codes add is fatal near
//! jamming).

use crate::constraint::Order;
use crate::error::Result;
use crate::linalg::eigen::norm_inf;
use crate::system::assembly::Evaluation;
use crate::system::System;

/// Settings (the paper's: dt from 0.001 up to 0.1, force cutoff 1e-12).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FireOptions {
    /// Initial time step.
    pub dt: f64,
    /// Largest time step.
    pub dt_max: f64,
    /// Converged when max |F| is at most this.
    pub force_tol: f64,
    /// Initial mixing alpha.
    pub alpha: f64,
    /// Steps of positive power before dt grows.
    pub n_min: usize,
    /// dt growth factor.
    pub f_inc: f64,
    /// dt cut on negative power.
    pub f_dec: f64,
    /// alpha decay factor.
    pub f_alpha: f64,
}

impl Default for FireOptions {
    fn default() -> Self {
        Self {
            dt: 1e-3,
            dt_max: 0.1,
            force_tol: 1e-12,
            alpha: 0.1,
            n_min: 5,
            f_inc: 1.1,
            f_dec: 0.5,
            f_alpha: 0.99,
        }
    }
}

/// The state.
#[derive(Debug, Clone)]
pub struct Fire {
    /// Settings.
    pub options: FireOptions,
    /// Steps taken.
    pub iterations: usize,
    /// E at the current point.
    pub energy: f64,
    /// max |F| at the current point.
    pub max_force: f64,
    v: Vec<f64>,
    f: Vec<f64>,
    /// The constraints' values and local gradients, re-evaluated in place every step.
    evaluation: Evaluation,
    dt: f64,
    alpha: f64,
    positive: usize,
}

impl Fire {
    /// Start at the system's configuration, at rest.
    pub fn new(system: &System, options: FireOptions) -> Result<Self> {
        let evaluation = system.evaluate(Order::Gradient)?;
        let mut f = vec![0.0; system.n_dof()];
        evaluation.energy_gradient_into(&mut f);
        f.iter_mut().for_each(|x| *x = -*x);
        Ok(Self {
            options,
            iterations: 0,
            energy: evaluation.energy(),
            max_force: norm_inf(&f),
            v: vec![0.0; f.len()],
            f,
            evaluation,
            dt: options.dt,
            alpha: options.alpha,
            positive: 0,
        })
    }

    /// Carry on with another system of the same degrees of freedom at its configuration (the
    /// same energy written on new constraints, as after a topology change), keeping the
    /// velocities, the step and the mixing: the forces are re-evaluated there.
    pub fn rebind(&mut self, system: &System) -> Result<()> {
        if system.n_dof() != self.v.len() {
            return Err(crate::error::RigidityError::Invalid(format!(
                "FIRE carried over to a system of {} degrees of freedom from one of {}",
                system.n_dof(),
                self.v.len()
            )));
        }
        self.evaluation = system.evaluate(Order::Gradient)?;
        self.evaluation.energy_gradient_into(&mut self.f);
        self.f.iter_mut().for_each(|x| *x = -*x);
        self.energy = self.evaluation.energy();
        self.max_force = norm_inf(&self.f);
        Ok(())
    }

    /// Whether max |F| <= force_tol.
    pub fn converged(&self) -> bool {
        self.max_force <= self.options.force_tol
    }

    /// One step; updates the system's dofs.
    pub fn step(&mut self, system: &mut System) -> Result<bool> {
        if self.converged() {
            return Ok(true);
        }
        let o = self.options;
        // Velocity update, then position (semi-implicit Euler).
        // One pass for the update and the three sums (each summed in index order, as three
        // separate passes would).
        let (mut power, mut vv, mut ff) = (-0.0, -0.0, -0.0);
        for (v, f) in self.v.iter_mut().zip(&self.f) {
            *v += self.dt * f;
            power += *v * f;
            vv += *v * *v;
            ff += f * f;
        }
        if power > 0.0 {
            let (vn, fnorm) = (f64::sqrt(vv), f64::sqrt(ff));
            if fnorm > 0.0 {
                for (v, f) in self.v.iter_mut().zip(&self.f) {
                    *v = (1.0 - self.alpha) * *v + self.alpha * vn * f / fnorm;
                }
            }
            self.positive += 1;
            if self.positive > o.n_min {
                self.dt = (self.dt * o.f_inc).min(o.dt_max);
                self.alpha *= o.f_alpha;
            }
        } else {
            self.v.iter_mut().for_each(|v| *v = 0.0);
            self.dt *= o.f_dec;
            self.alpha = o.alpha;
            self.positive = 0;
        }
        system.displace(&self.v, self.dt);
        self.evaluation.recompute(system, Order::Gradient)?;
        self.energy = self.evaluation.energy();
        self.evaluation.energy_gradient_into(&mut self.f);
        let mut max_force = 0.0f64;
        for f in self.f.iter_mut() {
            *f = -*f;
            max_force = max_force.max(f.abs());
        }
        self.max_force = max_force;
        self.iterations += 1;
        Ok(self.converged())
    }

    /// Step until converged or `max_steps` steps; returns whether it converged.
    pub fn run(&mut self, system: &mut System, max_steps: usize) -> Result<bool> {
        while !self.converged() && self.iterations < max_steps {
            self.step(system)?;
        }
        Ok(self.converged())
    }
}
