//! Self-propelled Voronoi (SPV) dynamics (Bi, Yang, Marchetti and Manning, PRX 6, 021011 (2016)):
//! overdamped motion of the cell centres under the Voronoi model's forces and a self-propulsion
//! of fixed speed along a director that diffuses in angle,
//!
//!   dr_i/dt = mu F_i + v0 n_i,  n_i = (cos theta_i, sin theta_i),  d theta_i = sqrt(2 D_r) dW_i,
//!
//! with F_i = -dE/dr_i. Integrated by Euler-Maruyama with step dt, as cellGPU's
//! `selfPropelledParticleDynamics` does: r += dt (mu F + v0 n), theta += sqrt(2 D_r dt) xi with
//! xi a standard normal; the neighbour rings are checked at every step and recomputed from the
//! centres where they are no longer Delaunay. The
//! directors start uniform in angle. Everything is reproducible from the seed.
//!
//! The defaults are those of cellGPU's `examples/voronoi.cpp`: dt = 0.01, v0 = 0.1, D_r = 1,
//! mu = 1, and the energy's k_a = k_p = 1, a0 = 1, p0 = 3.8.

use std::ops::ControlFlow;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rigidity_core::Order;

use crate::delaunay::wrap_into;
use crate::error::ModelError;
use crate::format::config::Configuration;
use crate::model::voronoi::{neighbour_rings, still_delaunay, system_of};

/// SPV settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpvOptions {
    /// Time steps.
    pub steps: usize,
    /// Self-propulsion speed v0.
    pub v0: f64,
    /// Rotational diffusion constant D_r.
    pub dr: f64,
    /// Time step dt.
    pub dt: f64,
    /// Mobility mu.
    pub mu: f64,
    /// Seed of the directors and their noise.
    pub seed: u64,
}

impl Default for SpvOptions {
    fn default() -> Self {
        Self { steps: 100, v0: 0.1, dr: 1.0, dt: 0.01, mu: 1.0, seed: 0 }
    }
}

impl SpvOptions {
    /// Every setting finite and not negative, the step positive.
    pub fn check(&self) -> Result<(), ModelError> {
        for (name, x) in [("v0", self.v0), ("dr", self.dr), ("mu", self.mu)] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(ModelError::Invalid(format!(
                    "SPV {name} must be a finite number, not negative, got {x}"
                )));
            }
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(ModelError::Invalid(format!(
                "SPV dt must be a positive number, got {}",
                self.dt
            )));
        }
        Ok(())
    }
}

/// What a run did: the largest force at the last step and the mean displacement of a centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpvReport {
    /// Steps taken.
    pub steps: usize,
    /// Largest |F_i| component at the last step.
    pub max_force: f64,
    /// Energy at the last step.
    pub energy: f64,
}

/// A standard normal number (Box-Muller).
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Run SPV dynamics on the Voronoi model `cfg` in place; `observe` hears the step number after
/// every step and can stop the run (the state reached is kept). The centres end wrapped into the
/// box.
pub fn run_spv(
    cfg: &mut Configuration,
    opts: &SpvOptions,
    observe: &mut dyn FnMut(usize) -> ControlFlow<()>,
) -> Result<SpvReport, ModelError> {
    opts.check()?;
    let b = cfg.periodic_box.ok_or_else(|| ModelError::Key {
        key: "box".into(),
        message: "a Voronoi model needs a periodic box".into(),
    })?;
    let n = cfg.n_points();
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let mut theta: Vec<f64> =
        (0..n).map(|_| rng.random_range(0.0..std::f64::consts::TAU)).collect();
    let noise = (2.0 * opts.dr * opts.dt).sqrt();
    let mut report = SpvReport { steps: 0, max_force: 0.0, energy: 0.0 };
    let mut rings = neighbour_rings(&cfg.positions, &b)?;
    for step in 0..opts.steps {
        if step > 0 && !still_delaunay(&cfg.positions, &b, &rings) {
            rings = neighbour_rings(&cfg.positions, &b)?;
        }
        let system = system_of(cfg, &b, &rings)?;
        let ev = system.evaluate(Order::Gradient)?;
        let grad = ev.energy_gradient();
        report.energy = ev.energy();
        report.max_force = grad.iter().fold(0.0f64, |m, g| m.max(g.abs()));
        for i in 0..n {
            let (s, c) = theta[i].sin_cos();
            cfg.positions[2 * i] += opts.dt * (-opts.mu * grad[2 * i] + opts.v0 * c);
            cfg.positions[2 * i + 1] += opts.dt * (-opts.mu * grad[2 * i + 1] + opts.v0 * s);
            theta[i] += noise * normal(&mut rng);
        }
        report.steps = step + 1;
        if observe(step + 1).is_break() {
            break;
        }
    }
    cfg.positions = wrap_into(&b, &cfg.positions).0;
    Ok(report)
}
