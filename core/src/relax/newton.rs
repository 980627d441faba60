//! Newton's method with the exact Hessian, damped in the Levenberg-Marquardt way, as a state
//! machine whose caller owns the loop. (About 660 lines: the chord, damped and curvature steps
//! share the state of one machine, and their dense and sparse kernels follow it.)
//!
//! Each step solves (|H| + mu I) dx = -g, where |H| replaces every eigenvalue lambda of H by
//! |lambda| (so that a negative direction is descended rather than climbed) and mu >= `zero_tol`
//! is the damping: dx_l = -(u_l . g) / (|lambda_l| + mu) along each eigenvector u_l. Directions
//! stiffer than mu get the full Newton step; softer ones (zero modes, the nearly flat valleys of a
//! marginal system) a gradient step of length 1/mu, so a step never runs off along a direction the
//! quadratic model cannot see. mu falls tenfold after an accepted step and rises tenfold after a
//! rejected one. This dense version factorises H by a symmetric eigendecomposition (systems up to
//! `dense_limit` dofs); above it, H + mu I is factorised by a sparse Cholesky factorisation, with mu
//! raised until H + mu I is positive definite.
//!
//! Where H has a negative eigenvalue, a second trial step goes along its eigenvector (on the
//! sparse path, a direction of negative curvature from a short shift-invert Krylov space of the
//! damped step's factor), downhill, with a doubling line search, and the step that lowers E more
//! is kept. On a flat, slightly concave stretch (a marginal vertex model near its transition) the
//! damped step is the gradient divided by mu and only crawls; the curvature step leaves the
//! stretch in a few steps.
//!
//! A step is accepted when it lowers E. Near the minimum a Newton step changes E by
//! ~ g^T H^-1 g / 2, far below the rounding of E; when the decrease a step promises is below that
//! rounding, E cannot judge it and the force does: the step is accepted if E stays within its
//! rounding and |grad E| falls. So the force goes to the limit of double precision in a few steps
//! from a point FIRE has brought near the minimum.
//!
//! On the sparse path, a step accepted at the smallest damping keeps its factor of H + mu I, and
//! the next step first tries it (a chord step: the Hessian of the last point, one solve instead of
//! an assembly and a factorisation). Near the minimum H hardly changes from step to step, and the
//! chord step is as good as a fresh one; it is kept under the same acceptance test, and is only
//! tried again after it at least halved the force, so that a stall is never judged from chord
//! steps alone (at 10^6 vertices a chord step costs under a tenth of a step with a
//! factorisation).

use crate::constraint::Order;
use crate::error::Result;
use crate::linalg::cholesky::{Cholesky, ShiftedCholesky};
use crate::linalg::eigen::{eigh, max_abs_diagonal, norm_inf, Eigen};
use crate::system::assembly::Assembly;
use crate::system::System;

/// Rounding of the energy in units of ulp(E): E is a sum of many nonnegative terms, each a few
/// roundings from exact, so two evaluations at points closer than the rounding of x differ by up
/// to ~10 ulps (measured on vertex models: 1e-15 at E = 0.38).
const ENERGY_ROUNDING_ULPS: f64 = 64.0;

/// Euclidean norm.
fn norm2(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonOptions {
    /// Converged when max |dE/dx| is at most this.
    pub force_tol: f64,
    /// The smallest damping mu (units of H): directions with |lambda| below this are never
    /// inverted beyond 1 / zero_tol.
    pub zero_tol: f64,
    /// Tenfold raises of mu within one step before giving up on a descent.
    pub max_rejections: usize,
    /// Above this many dofs the step is solved by a sparse Cholesky factorisation of H + mu I
    /// instead of the dense eigendecomposition.
    pub dense_limit: usize,
    /// The sparse path's smallest mu, relative to the largest diagonal entry of H.
    pub shift: f64,
    /// Where H has a negative eigenvalue (below -zero_tol, or -shift on the sparse path), also
    /// try a step along its eigenvector and keep whichever step lowers E more: the damped step
    /// alone crawls across a flat, slightly concave region.
    pub negative_curvature: bool,
    /// The largest displacement of any dof in one curvature step (units of the coordinates).
    pub curvature_step: f64,
    /// On the sparse path's first step (no damping to start from), find the first tenfold raise
    /// of mu at which H + mu I factorises by bisection between the floor and Gershgorin's bound,
    /// instead of one raise at a time. Both find the same mu, so the steps are the same; after
    /// FIRE at 10^6 vertices the first step needs nine raises, which bisection finds with five
    /// factorisations (the floor's and four probes) instead of ten.
    pub bisect_first_damping: bool,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        Self {
            force_tol: 1e-13,
            zero_tol: 1e-10,
            max_rejections: 30,
            dense_limit: 800,
            shift: 1e-12,
            negative_curvature: true,
            curvature_step: 1e-2,
            bisect_first_damping: true,
        }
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

/// The state: iteration count, energy and max force at the current point, and the damping.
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
    /// The damping the next step starts from (0 until the first step sets its floor).
    pub damping: f64,
    slow: usize,
    /// Whether H + floor I was shown positive definite at an earlier point and every damped step
    /// since was accepted at the damping it started from: a step's definiteness test is then
    /// skipped (the sparse path).
    definite: bool,
    /// The sparse path's symbolic Cholesky analysis, kept across steps (the Hessian's pattern is
    /// the same while the constraints are).
    cholesky: Option<ShiftedCholesky>,
    /// The sparse path's factor of H + mu I from the last step, kept for a chord step when that
    /// step was accepted at the floor damping mu (see the module's documentation).
    kept: Option<Kept>,
    /// Chord steps taken.
    chords: usize,
    /// Numeric factorisations of H + mu I tried on the sparse path (each damped step's and each
    /// definiteness test's, failed ones included).
    factorisations: std::cell::Cell<usize>,
}

/// A factor of H + mu I kept for the next step's chord step, and the damping mu it was formed
/// with (the floor).
#[derive(Debug, Clone)]
struct Kept {
    factor: Cholesky,
    mu: f64,
}

/// How a step's dx is computed from the factorised Hessian.
enum Factorisation {
    Dense(Eigen),
    Sparse(ShiftedCholesky),
}

/// A trial step: its displacement, the energy and max force after it, and the damping it was
/// solved with (0 for a curvature step).
struct Candidate {
    dx: Vec<f64>,
    energy: f64,
    max_force: f64,
    mu: f64,
    /// Whether mu had to be raised above its starting value to make H + mu I positive definite.
    raised: bool,
    /// The sparse path's Cholesky factor of H + mu I the step was solved with.
    factor: Option<Cholesky>,
}

impl Newton {
    /// Start at the system's current configuration.
    pub fn new(system: &System, options: NewtonOptions) -> Result<Self> {
        let (energy, g) = system.energy_gradient()?;
        let max_force = norm_inf(&g);
        let status = if max_force <= options.force_tol {
            NewtonStatus::Converged
        } else {
            NewtonStatus::Running
        };
        Ok(Self {
            options,
            iterations: 0,
            energy,
            max_force,
            status,
            damping: 0.0,
            slow: 0,
            definite: false,
            cholesky: None,
            kept: None,
            chords: 0,
            factorisations: std::cell::Cell::new(0),
        })
    }

    /// Chord steps taken (the sparse path's steps with the previous step's factor).
    pub fn chord_steps(&self) -> usize {
        self.chords
    }

    /// Numeric factorisations of H + mu I tried on the sparse path so far, failed ones included
    /// (the damped steps' and the definiteness tests'; not those of a fallback eigensolve).
    pub fn factorisations(&self) -> usize {
        self.factorisations.get()
    }

    /// One damped Newton step; updates the system's dofs.
    pub fn step(&mut self, system: &mut System) -> Result<NewtonStatus> {
        if self.status != NewtonStatus::Running {
            return Ok(self.status);
        }
        if let Some(kept) = self.kept.take() {
            if self.damping <= kept.mu {
                if let Some(status) = self.chord_step(system, kept)? {
                    return Ok(status);
                }
            } else if let Some(chol) = &mut self.cholesky {
                chol.recycle(kept.factor);
            }
        }
        let asm = system.evaluate(Order::Hessian)?.assemble();
        let n = asm.gradient.len();
        let (mut factor, floor) = if n <= self.options.dense_limit {
            (
                Factorisation::Dense(eigh(asm.hessian.to_dense().as_ref(), true, "the Hessian")?),
                self.options.zero_tol,
            )
        } else {
            (
                Factorisation::Sparse(ShiftedCholesky::new(&asm.hessian, self.cholesky.take())?),
                self.options.shift * max_abs_diagonal(&asm.hessian).max(f64::MIN_POSITIVE),
            )
        };
        let x0 = system.dofs();
        let rounding = ENERGY_ROUNDING_ULPS * f64::EPSILON * self.energy.abs();
        self.iterations += 1;
        let start = self.damping.max(floor);
        let mut damped = self.damped_step(system, &asm, &mut factor, floor, &x0, rounding)?;
        // A step that had to raise its damping (H + mu I indefinite, or E rising) may have left
        // the region where H + floor I was shown definite.
        self.definite &= damped.as_ref().is_some_and(|d| !d.raised && d.mu <= start);
        let curved = if self.options.negative_curvature {
            let pair = match &mut factor {
                Factorisation::Dense(e) => dense_negative_pair(e, floor),
                Factorisation::Sparse(chol) => {
                    let crawling = !self.definite
                        && damped.as_ref().is_none_or(|d| d.max_force > 0.1 * self.max_force);
                    let (pair, definite) = sparse_negative_pair(
                        &asm,
                        chol,
                        floor,
                        damped.as_mut().map(|d| (d.mu, d.raised, &mut d.factor)),
                        crawling,
                        &self.factorisations,
                    )?;
                    self.definite |= definite;
                    pair
                }
            };
            match pair {
                Some((lambda, v)) => {
                    self.curvature_step(system, &asm.gradient, &x0, lambda, v, rounding)?
                }
                None => None,
            }
        } else {
            None
        };
        let damped_wins = match (&damped, &curved) {
            (Some(d), Some(c)) => !(c.energy < d.energy),
            (d, _) => d.is_some(),
        };
        if let Factorisation::Sparse(mut chol) = factor {
            // The damped step's factor, unless the curvature search took it: kept for a chord
            // step if the step is taken and was accepted at the floor, else its storage serves
            // the next step's factorisation.
            if let Some(d) = damped.as_mut() {
                match d.factor.take() {
                    // (The floor follows max |H_jj|, which moves a little from step to step.)
                    Some(f) if damped_wins && d.mu <= floor * (1.0 + 1e-3) => {
                        self.kept = Some(Kept { factor: f, mu: d.mu })
                    }
                    Some(f) => chol.recycle(f),
                    None => {}
                }
            }
            self.cholesky = Some(chol);
        }
        let best = if damped_wins { damped } else { curved };
        let Some(best) = best else {
            system.set_dofs(&x0)?;
            self.status = NewtonStatus::Stalled;
            return Ok(self.status);
        };
        system.set_dofs(&x0)?;
        system.displace(&best.dx, 1.0);
        Ok(self.advance(best.energy, best.max_force, best.mu, floor, rounding))
    }

    /// Book an accepted step that took E to `energy` and max |dE/dx| to `max_force`, solved
    /// with damping `mu` (0 for a curvature step): the next damping, the stall count and the
    /// status.
    fn advance(
        &mut self,
        energy: f64,
        max_force: f64,
        mu: f64,
        floor: f64,
        rounding: f64,
    ) -> NewtonStatus {
        // Newton near a minimum cuts the force by orders of magnitude per step; three steps in a
        // row that neither halve it nor lower E measurably mean the arithmetic's limit is
        // reached. (A damped step along a soft valley may lower E while the force grows: that is
        // progress.)
        let progress = max_force <= 0.5 * self.max_force || energy < self.energy - rounding;
        self.slow = if progress { 0 } else { self.slow + 1 };
        self.energy = energy;
        self.max_force = max_force;
        if mu > 0.0 {
            self.damping = (mu / 10.0).max(floor);
        }
        self.status = if max_force <= self.options.force_tol {
            NewtonStatus::Converged
        } else if self.slow >= 3 {
            NewtonStatus::Stalled
        } else {
            NewtonStatus::Running
        };
        self.status
    }

    /// A chord step with the factor `kept` of H + mu I at the previous point: dx = -(H + mu I)^-1 g,
    /// accepted under the damped step's test. Returns the status if accepted, having kept the
    /// factor again when the step at least halved the force; None (the configuration unchanged,
    /// the factor's storage returned) if it was not.
    fn chord_step(&mut self, system: &mut System, kept: Kept) -> Result<Option<NewtonStatus>> {
        let (energy0, g0) = system.energy_gradient()?;
        let rounding = ENERGY_ROUNDING_ULPS * f64::EPSILON * energy0.abs();
        let n = g0.len();
        let x = kept.factor.solve(&faer::Mat::from_fn(n, 1, |i, _| -g0[i]));
        let dx: Vec<f64> = (0..n).map(|i| x[(i, 0)]).collect();
        let slope = -g0.iter().zip(&dx).map(|(g, d)| g * d).sum::<f64>();
        let x0 = system.dofs();
        system.displace(&dx, 1.0);
        let (energy, grad) = system.energy_gradient()?;
        let unmeasurable = slope <= rounding;
        if energy < energy0
            || (unmeasurable && energy <= energy0 + rounding && norm2(&grad) < norm2(&g0))
        {
            let max_force = norm_inf(&grad);
            let halved = max_force <= 0.5 * self.max_force;
            self.iterations += 1;
            self.chords += 1;
            let status = self.advance(energy, max_force, kept.mu, kept.mu, rounding);
            if halved && status == NewtonStatus::Running {
                self.kept = Some(kept);
            } else if let Some(chol) = &mut self.cholesky {
                chol.recycle(kept.factor);
            }
            return Ok(Some(status));
        }
        system.set_dofs(&x0)?;
        if let Some(chol) = &mut self.cholesky {
            chol.recycle(kept.factor);
        }
        Ok(None)
    }

    /// The damped step from `x0`: mu raised tenfold until the step is accepted (it lowers E, or,
    /// when the decrease it promises is below the rounding of E, keeps E within its rounding and
    /// lowers |grad E|). None if no mu within `max_rejections` raises gives such a step.
    fn damped_step(
        &self,
        system: &mut System,
        asm: &Assembly,
        factor: &mut Factorisation,
        floor: f64,
        x0: &[f64],
        rounding: f64,
    ) -> Result<Option<Candidate>> {
        let g0 = &asm.gradient;
        let force0 = norm2(g0);
        let mut mu = self.damping.max(floor);
        let mut raised = false;
        let mut first = None;
        let mut raises = 0;
        if let (true, true, Factorisation::Sparse(chol)) =
            (self.options.bisect_first_damping, self.damping == 0.0, &mut *factor)
        {
            if let Some((k, m, step)) = first_definite_raise(
                asm,
                chol,
                mu,
                self.options.max_rejections,
                &self.factorisations,
            ) {
                (raises, mu, raised, first) = (k, m, k > 0, Some(step));
            }
        }
        for _ in raises..=self.options.max_rejections {
            let Some((dx, llt)) = (match (first.take(), &mut *factor) {
                (Some((dx, llt)), _) => Some((dx, Some(llt))),
                (None, Factorisation::Dense(e)) => Some((dense_step(e, g0, mu), None)),
                (None, Factorisation::Sparse(chol)) => {
                    self.factorisations.set(self.factorisations.get() + 1);
                    sparse_step(asm, chol, mu).map(|(dx, llt)| (dx, Some(llt)))
                }
            }) else {
                // H + mu I is not positive definite: more damping.
                mu *= 10.0;
                raised = true;
                continue;
            };
            // First-order decrease of the step, -g . dx (> 0: dx is a descent direction).
            let slope = -g0.iter().zip(&dx).map(|(g, d)| g * d).sum::<f64>();
            system.set_dofs(x0)?;
            system.displace(&dx, 1.0);
            let (energy, grad) = system.energy_gradient()?;
            let unmeasurable = slope <= rounding;
            if energy < self.energy
                || (unmeasurable && energy <= self.energy + rounding && norm2(&grad) < force0)
            {
                return Ok(Some(Candidate {
                    dx,
                    energy,
                    max_force: norm_inf(&grad),
                    mu,
                    raised,
                    factor: llt,
                }));
            }
            if let (Factorisation::Sparse(chol), Some(f)) = (&mut *factor, llt) {
                chol.recycle(f);
            }
            mu *= 10.0;
        }
        Ok(None)
    }

    /// A step along the eigenvector `v` of H's lowest eigenvalue `lambda < 0`, signed downhill:
    /// along it E falls at least quadratically, ~ lambda alpha^2 / 2, however flat the gradient,
    /// which is where the damped step (the gradient divided by the damping) only crawls. The
    /// length alpha starts where that decrease exceeds the rounding of E and doubles while E
    /// falls, up to a largest displacement of any dof of `curvature_step`. None unless E falls
    /// measurably.
    fn curvature_step(
        &self,
        system: &mut System,
        g0: &[f64],
        x0: &[f64],
        lambda: f64,
        mut v: Vec<f64>,
        rounding: f64,
    ) -> Result<Option<Candidate>> {
        if g0.iter().zip(&v).map(|(g, d)| g * d).sum::<f64>() > 0.0 {
            v.iter_mut().for_each(|d| *d = -*d);
        }
        let vmax = norm_inf(&v);
        if !(vmax > 0.0) || !(lambda < 0.0) {
            return Ok(None);
        }
        let alpha_max = self.options.curvature_step / vmax;
        let mut alpha =
            (4.0 * (2.0 * rounding).max(f64::MIN_POSITIVE) / -lambda).sqrt().min(alpha_max);
        let mut best: Option<(f64, f64)> = None;
        loop {
            system.set_dofs(x0)?;
            system.displace(&v, alpha);
            let e = system.energy()?;
            if e < best.map_or(self.energy - rounding, |b| b.1) {
                best = Some((alpha, e));
            } else if best.is_some() {
                break;
            }
            if alpha >= alpha_max {
                break;
            }
            alpha = (2.0 * alpha).min(alpha_max);
        }
        let Some((alpha, _)) = best else {
            return Ok(None);
        };
        v.iter_mut().for_each(|d| *d *= alpha);
        system.set_dofs(x0)?;
        system.displace(&v, 1.0);
        let (energy, grad) = system.energy_gradient()?;
        Ok(Some(Candidate {
            dx: v,
            energy,
            max_force: norm_inf(&grad),
            mu: 0.0,
            raised: false,
            factor: None,
        }))
    }

    /// Step until converged or stalled, at most `max_steps` steps.
    pub fn run(&mut self, system: &mut System, max_steps: usize) -> Result<NewtonStatus> {
        while self.status == NewtonStatus::Running && self.iterations < max_steps {
            self.step(system)?;
        }
        Ok(self.status)
    }
}

/// dx = -sum_l (u_l . g) u_l / (|lambda_l| + mu).
fn dense_step(e: &Eigen, g: &[f64], mu: f64) -> Vec<f64> {
    let u = e.vectors.as_ref().expect("vectors were asked for");
    let n = g.len();
    let mut dx = vec![0.0; n];
    for (l, &lambda) in e.values.iter().enumerate() {
        let ug: f64 = (0..n).map(|i| u[(i, l)] * g[i]).sum();
        let c = -ug / (lambda.abs() + mu);
        for (i, d) in dx.iter_mut().enumerate() {
            *d += c * u[(i, l)];
        }
    }
    dx
}

/// The lowest eigenpair of H if its eigenvalue is below -floor.
fn dense_negative_pair(e: &Eigen, floor: f64) -> Option<(f64, Vec<f64>)> {
    let u = e.vectors.as_ref().expect("vectors were asked for");
    let lambda = *e.values.first()?;
    (lambda < -floor).then(|| (lambda, (0..u.nrows()).map(|i| u[(i, 0)]).collect()))
}

/// Blocks and block size of the Krylov space the sparse path's curvature direction is taken from
/// (see [`crate::linalg::partial::negative_curvature`]): 6 x 4 = 24 solves with the damped step's factor.
const CURVATURE_BLOCKS: usize = 6;
const CURVATURE_BLOCK: usize = 4;

/// A direction of negative curvature of H (Rayleigh quotient below -floor), if H + floor I is not
/// positive definite. `damped` gives the damped step's damping mu, whether it had to be raised,
/// and its factor of H + mu I (taken only if the search uses it). When mu was raised, H + mu I / 10 is known indefinite, so H has an
/// eigenvalue in (-mu, -mu / 10); when mu is the floor, its factor shows H + floor I definite;
/// otherwise definiteness at the floor is tested with one factorisation, and only when the damped
/// step is `crawling` (it failed, or cut the force less than tenfold, and no earlier test holds;
/// see `Newton::definite`). Also returns whether H + floor I was shown positive definite. The
/// direction is the lowest Ritz vector of H on a short shift-invert Krylov space of the damped
/// step's factor, whose shift -mu lies below H's spectrum: a descent step needs negative
/// curvature, not an accurate eigenvector. Without a damped step, a loose eigensolve gives it.
fn sparse_negative_pair(
    asm: &Assembly,
    chol: &mut ShiftedCholesky,
    floor: f64,
    damped: Option<(f64, bool, &mut Option<Cholesky>)>,
    crawling: bool,
    count: &std::cell::Cell<usize>,
) -> Result<(Option<(f64, Vec<f64>)>, bool)> {
    let factor = match damped {
        Some((_, true, factor)) => factor.take(),
        Some((mu, false, _)) if mu <= floor => return Ok((None, true)),
        _ if !crawling => return Ok((None, false)),
        damped => {
            count.set(count.get() + 1);
            if let Some(f) = chol.factor(-floor) {
                chol.recycle(f);
                return Ok((None, true));
            }
            damped.and_then(|(_, _, factor)| factor.take())
        }
    };
    let pair = match factor {
        Some(llt) => {
            let pair = crate::linalg::partial::negative_curvature(
                &asm.hessian,
                &llt,
                CURVATURE_BLOCKS,
                CURVATURE_BLOCK,
                0x5eed,
            )?;
            chol.recycle(llt);
            pair
        }
        None => {
            let opts = crate::linalg::partial::PartialOptions {
                tolerance: 1e-5,
                max_cycles: 6,
                max_iterations: 20,
                ..Default::default()
            };
            let p =
                crate::linalg::partial::lowest_eigenpairs_with(&asm.hessian, 1, &opts, Some(chol))?;
            p.values.first().map(|&lambda| (lambda, p.vectors.col(0).iter().copied().collect()))
        }
    };
    Ok((pair.filter(|(lambda, _)| *lambda < -floor), false))
}

/// The first k in 0..=max_raises at which H + mu_k I factorises, mu_k = mu0 raised tenfold k times
/// (by repeated multiplication, as the one-at-a-time search computes it), with mu_k and the step
/// and factor there. k = 0 is tried first; then bisection between the last failure and the
/// first raise above Gershgorin's bound max_i (sum_j |H_ij| - H_ii), where H + mu I is certainly
/// positive definite. Definiteness is monotone in mu, so this is the k the one-at-a-time
/// search finds. None if even that raise is beyond `max_raises` (the caller then searches one
/// raise at a time).
fn first_definite_raise(
    asm: &Assembly,
    chol: &mut ShiftedCholesky,
    mu0: f64,
    max_raises: usize,
    count: &std::cell::Cell<usize>,
) -> Option<(usize, f64, (Vec<f64>, Cholesky))> {
    let raise = |k: usize| (0..k).fold(mu0, |m, _| m * 10.0);
    let attempt = |chol: &mut ShiftedCholesky, k: usize| {
        count.set(count.get() + 1);
        sparse_step(asm, chol, raise(k))
    };
    if let Some(step) = attempt(chol, 0) {
        return Some((0, mu0, step));
    }
    let h = &asm.hessian;
    let mut bound = 0.0f64;
    for j in 0..h.ncols() {
        let (rows, vals) = (h.symbolic().row_idx_of_col_raw(j), h.val_of_col(j));
        let (mut off, mut diag) = (0.0, 0.0);
        for (&i, &v) in rows.iter().zip(vals) {
            if i == j {
                diag += v
            } else {
                off += v.abs()
            }
        }
        bound = bound.max(off - diag);
    }
    let top = (1..=max_raises).find(|&k| raise(k) > bound)?;
    // Invariant: raise `lo` fails; raise `hi` succeeds (`best` holds its step, or hi = top untried).
    let (mut lo, mut hi) = (0usize, top);
    let mut best: Option<(Vec<f64>, Cholesky)> = None;
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        match attempt(chol, mid) {
            Some(step) => {
                if let Some((_, old)) = best.replace(step) {
                    chol.recycle(old);
                }
                hi = mid;
            }
            None => lo = mid,
        }
    }
    let step = match best {
        Some(step) => step,
        None => attempt(chol, hi)?,
    };
    Some((hi, raise(hi), step))
}

/// dx = -(H + mu I)^{-1} g by a sparse Cholesky factorisation, with the factor; None if H + mu I is
/// not positive definite.
fn sparse_step(
    asm: &Assembly,
    chol: &mut ShiftedCholesky,
    mu: f64,
) -> Option<(Vec<f64>, Cholesky)> {
    let n = asm.hessian.nrows();
    chol.factor(-mu).map(|llt| {
        let rhs = faer::Mat::from_fn(n, 1, |i, _| -asm.gradient[i]);
        let x = llt.solve(&rhs);
        ((0..n).map(|i| x[(i, 0)]).collect(), llt)
    })
}
