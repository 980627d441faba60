//! Energy minimisation: FIRE as the paper (dt 0.001 up to 0.1, force cutoff 1e-12), then damped
//! Newton steps with the exact Hessian ([`crate::relax::newton`]), which take the force to the
//! limit of double precision. Where Newton stops short of FIRE's cutoff (a soft valley of a
//! marginal system that it crawls along), rounds of FIRE and Newton follow, and if those stop
//! short too, FIRE goes on alone from Newton's point to its cutoff, as in the paper, and a last
//! Newton polish is kept if it lowers the force.

use std::ops::ControlFlow;

use crate::error::RigidityError;
use crate::relax::fire::{Fire, FireOptions};
use crate::relax::newton::{Newton, NewtonOptions, NewtonStatus};
use crate::system::System;

/// Settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MinimizeOptions {
    /// FIRE settings.
    pub fire: FireOptions,
    /// Most FIRE steps.
    pub fire_steps: usize,
    /// Newton settings.
    pub newton: NewtonOptions,
    /// Most Newton steps (0: FIRE alone).
    pub newton_steps: usize,
    /// FIRE hands over to Newton once max |F| is below this.
    pub handover: f64,
}

impl Default for MinimizeOptions {
    fn default() -> Self {
        Self {
            fire: FireOptions::default(),
            fire_steps: 200_000,
            newton: NewtonOptions { force_tol: 1e-14, ..Default::default() },
            newton_steps: 30,
            handover: 1e-6,
        }
    }
}

/// Above this many dofs [`handover_for`] hands FIRE over to Newton early.
pub const LARGE_SYSTEM_DOFS: usize = 100_000;

/// The early handover of large systems.
pub const EARLY_HANDOVER: f64 = 1e-3;

/// The handover the `minimize` command uses for a system of `ndof` dofs unless told: the default
/// 1e-6 up to [`LARGE_SYSTEM_DOFS`], [`EARLY_HANDOVER`] above. FIRE's steps grow with the system
/// (its slowest modes soften), Newton's do not: on a 2 x 10^5-vertex spring network the early
/// handover makes the minimisation 3x faster, while at 4 x 10^4 vertices both take about as long.
pub fn handover_for(ndof: usize) -> f64 {
    if ndof > LARGE_SYSTEM_DOFS {
        EARLY_HANDOVER
    } else {
        MinimizeOptions::default().handover
    }
}

/// What the minimisation did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MinimizeReport {
    /// FIRE steps.
    pub fire_steps: usize,
    /// max |F| when FIRE stopped.
    pub fire_force: f64,
    /// Newton steps.
    pub newton_steps: usize,
    /// Final energy.
    pub energy: f64,
    /// Final max |F|.
    pub max_force: f64,
    /// Whether the force tolerance was reached.
    pub converged: bool,
    /// Wall-clock seconds in FIRE (with a changing topology, with the changes between its steps).
    pub fire_seconds: f64,
    /// Wall-clock seconds in Newton.
    pub newton_seconds: f64,
    /// Rounds of FIRE and Newton after the first Newton run (at most [`ROUNDS`]).
    pub rounds: usize,
    /// Whether the last resort ran: FIRE alone to its cutoff and a Newton polish.
    pub fallback: bool,
    /// Whether Newton stalled above the cutoff: three steps that neither halved the force nor
    /// lowered E beyond its rounding, the limit of double precision at that point (the positions
    /// themselves are stored to ulp(x): ~1e-13 in a box of side 700, whose forces cannot all
    /// fall below ~1e-12).
    pub precision_limited: bool,
}

/// Where a minimisation is, reported after every FIRE and Newton step to the observer of
/// [`minimize_observed`] (and after every stretch of FIRE steps between the T1 checks of
/// [`minimize_topology`](crate::relax::topology::minimize_topology)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Progress {
    /// A FIRE step: steps so far (over every FIRE run), max |F| and the run's force target.
    Fire { steps: usize, max_force: f64, target: f64 },
    /// A Newton step: steps so far (over every Newton run), max |F|, E and the damping.
    Newton { steps: usize, max_force: f64, energy: f64, damping: f64 },
    /// A Newton run ended short of the cutoff: FIRE takes over (round `round`, or the last
    /// resort when `round` is 0).
    HandBack { round: usize, max_force: f64 },
}

/// An observer of a minimisation: shown each [`Progress`], it answers whether to go on.
/// [`ControlFlow::Break`] ends the minimisation with [`RigidityError::Interrupted`], the system (or
/// the model) left at the state it had reached.
pub type Observer<'a> = &'a mut dyn FnMut(Progress) -> ControlFlow<()>;

/// Tell `observe` of `p`; a break is [`RigidityError::Interrupted`].
pub fn tell(
    observe: &mut dyn FnMut(Progress) -> ControlFlow<()>,
    p: Progress,
) -> Result<(), RigidityError> {
    match observe(p) {
        ControlFlow::Continue(()) => Ok(()),
        ControlFlow::Break(()) => Err(RigidityError::Interrupted),
    }
}

/// FIRE from the system's configuration with `options`, for at most `steps` steps; `before` FIRE
/// steps were taken earlier (for the report to the observer).
fn fire_run(
    system: &mut System,
    options: FireOptions,
    steps: usize,
    before: usize,
    observe: Observer<'_>,
) -> Result<Fire, RigidityError> {
    let mut fire = Fire::new(system, options)?;
    while !fire.converged() && fire.iterations < steps {
        fire.step(system)?;
        tell(
            observe,
            Progress::Fire {
                steps: before + fire.iterations,
                max_force: fire.max_force,
                target: options.force_tol,
            },
        )?;
    }
    Ok(fire)
}

/// Run `f`, adding its wall-clock seconds to `total`.
pub(crate) fn timed<T>(total: &mut f64, f: impl FnOnce() -> T) -> T {
    let t = std::time::Instant::now();
    let out = f();
    *total += t.elapsed().as_secs_f64();
    out
}

/// Rounds of FIRE and Newton after the first Newton run stops short: FIRE down to
/// [`ROUND_REDUCTION`] of the force Newton stopped at, then Newton again.
pub const ROUNDS: usize = 3;

/// How far each round's FIRE lowers the force Newton stopped at before Newton takes over again.
pub const ROUND_REDUCTION: f64 = 1e-3;

/// Newton steps over which a run must cut its best force tenfold, or lower E by
/// [`CRAWL_ENERGY`] of |E|, or have a step that does not lower the force steadily, to go on: damped Newton converges faster than that, and far from the
/// minimum it lowers E by much more, while a crawl along a soft, strongly nonlinear valley (where
/// the damping only cuts the force by some 10% a step and E hardly changes) does neither, and
/// FIRE crosses such a valley in fewer evaluations than Newton's factorisations take.
pub const NEWTON_WINDOW: usize = 8;

/// The relative fall of E over [`NEWTON_WINDOW`] steps below which a Newton run that does not
/// cut its force tenfold is crawling (measured: 5e-9 on a crawl at 4 x 10^4 vertices; 4e-3 over
/// the first, erratic but productive, steps at 2 x 10^5 vertices).
pub const CRAWL_ENERGY: f64 = 1e-6;

/// Newton from the system's configuration for at most `steps` steps, stopped once the force is
/// below `cutoff` and a step no longer halves it, or early once, over
/// the last [`NEWTON_WINDOW`] steps, every step has lowered max |F| by less than half, the best
/// max |F| is not a tenth of the best before them, and E has fallen by less than
/// [`CRAWL_ENERGY`] of |E|.
fn newton_run(
    system: &mut System,
    options: NewtonOptions,
    steps: usize,
    cutoff: f64,
    before: usize,
    observe: Observer<'_>,
) -> Result<Newton, RigidityError> {
    let mut newton = Newton::new(system, options)?;
    let mut forces = vec![newton.max_force];
    let mut energies = vec![newton.energy];
    while newton.status == NewtonStatus::Running && newton.iterations < steps {
        newton.step(system)?;
        tell(
            observe,
            Progress::Newton {
                steps: before + newton.iterations,
                max_force: newton.max_force,
                energy: newton.energy,
                damping: newton.damping,
            },
        )?;
        forces.push(newton.max_force);
        energies.push(newton.energy);
        let w = forces.len();
        // Below the minimisation's cutoff, a step that does not halve the force is at the limit
        // of double precision: Newton's own stall test would take two more such steps to see it.
        if newton.max_force <= cutoff && newton.max_force > 0.5 * forces[w - 2] {
            break;
        }
        if w > NEWTON_WINDOW && newton.status == NewtonStatus::Running {
            let before = forces[..w - NEWTON_WINDOW].iter().copied().fold(f64::INFINITY, f64::min);
            let recent = forces[w - NEWTON_WINDOW..].iter().copied().fold(f64::INFINITY, f64::min);
            // A crawl converges linearly: every step lowers the force, none halves it. (Newton's
            // first steps from far away, and its last ones near the minimum, are erratic.)
            let steady = forces[w - 1 - NEWTON_WINDOW..]
                .windows(2)
                .all(|f| f[1] < f[0] && f[1] > 0.5 * f[0]);
            let fall = energies[w - 1 - NEWTON_WINDOW] - newton.energy;
            if steady && recent > 0.1 * before && fall < CRAWL_ENERGY * newton.energy.abs() {
                break;
            }
        }
    }
    Ok(newton)
}

/// Minimise: FIRE down to `handover` (or its own cutoff when Newton is off), then Newton. Where
/// Newton stops short on a crawl, up to [`ROUNDS`] rounds of FIRE (to [`ROUND_REDUCTION`] of
/// Newton's final force) and Newton follow; if they too stop short, FIRE goes on to its own
/// cutoff, as in the paper, and a last Newton polish is kept if it lowers the force. A Newton
/// run that stalls above the cutoff (the limit of double precision there) ends the minimisation,
/// reported as [`MinimizeReport::precision_limited`].
pub fn minimize(
    system: &mut System,
    opts: &MinimizeOptions,
) -> Result<MinimizeReport, RigidityError> {
    minimize_observed(system, opts, &mut |_| ControlFlow::Continue(()))
}

/// [`minimize`], reporting every step to `observe` (a progress display).
pub fn minimize_observed(
    system: &mut System,
    opts: &MinimizeOptions,
    observe: Observer<'_>,
) -> Result<MinimizeReport, RigidityError> {
    let mut fire_opts = opts.fire;
    if opts.newton_steps > 0 {
        fire_opts.force_tol = opts.fire.force_tol.max(opts.handover);
    }
    let mut fire_seconds = 0.0;
    let fire =
        timed(&mut fire_seconds, || fire_run(system, fire_opts, opts.fire_steps, 0, observe))?;
    let mut report = MinimizeReport {
        fire_steps: fire.iterations,
        fire_force: fire.max_force,
        newton_steps: 0,
        energy: fire.energy,
        max_force: fire.max_force,
        converged: fire.max_force <= opts.fire.force_tol,
        fire_seconds,
        newton_seconds: 0.0,
        rounds: 0,
        fallback: false,
        precision_limited: false,
    };
    if opts.newton_steps == 0 {
        return Ok(report);
    }
    let converged = |newton: &Newton| {
        newton.max_force <= opts.fire.force_tol || newton.status == NewtonStatus::Converged
    };
    let mut newton = timed(&mut report.newton_seconds, || {
        newton_run(system, opts.newton, opts.newton_steps, opts.fire.force_tol, 0, observe)
    })?;
    report.newton_steps = newton.iterations;
    for _ in 0..ROUNDS {
        // Rounds follow a crawl, not a stall: FIRE goes no further below the limit of double
        // precision than Newton (at 10^6 vertices FIRE from Newton's stall at 1.1e-12 ran for
        // thousands of steps with the force between 3e-12 and 2e-11).
        if converged(&newton)
            || newton.status == NewtonStatus::Stalled
            || report.fire_steps >= opts.fire_steps
        {
            break;
        }
        // Newton stopped short: FIRE across the stretch it crawled on, then Newton again.
        report.rounds += 1;
        tell(observe, Progress::HandBack { round: report.rounds, max_force: newton.max_force })?;
        let target = opts.fire.force_tol.max(ROUND_REDUCTION * newton.max_force);
        let (budget, before) = (opts.fire_steps - report.fire_steps, report.fire_steps);
        let fire = timed(&mut report.fire_seconds, || {
            fire_run(
                system,
                FireOptions { force_tol: target, ..opts.fire },
                budget,
                before,
                observe,
            )
        })?;
        report.fire_steps += fire.iterations;
        let before = report.newton_steps;
        newton = timed(&mut report.newton_seconds, || {
            newton_run(system, opts.newton, opts.newton_steps, opts.fire.force_tol, before, observe)
        })?;
        report.newton_steps += newton.iterations;
    }
    report.energy = newton.energy;
    report.max_force = newton.max_force;
    report.converged = converged(&newton);
    report.precision_limited = !report.converged && newton.status == NewtonStatus::Stalled;
    if !report.converged && !report.precision_limited {
        // Newton stopped short (a soft valley it crawls along, or its precision limit above
        // FIRE's cutoff): FIRE alone from Newton's point to its own cutoff, as in the paper,
        // then a last Newton polish, kept if it lowers the force.
        report.fallback = true;
        tell(observe, Progress::HandBack { round: 0, max_force: newton.max_force })?;
        let before = report.fire_steps;
        let fire = timed(&mut report.fire_seconds, || {
            fire_run(system, opts.fire, opts.fire_steps, before, observe)
        })?;
        report.fire_steps += fire.iterations;
        report.energy = fire.energy;
        report.max_force = fire.max_force;
        report.converged = fire.max_force <= opts.fire.force_tol;
        let before = system.dofs();
        let polish = timed(&mut report.newton_seconds, || -> Result<Newton, RigidityError> {
            let mut polish = Newton::new(system, opts.newton)?;
            polish.run(system, opts.newton_steps)?;
            Ok(polish)
        })?;
        report.newton_steps += polish.iterations;
        if polish.max_force < report.max_force {
            report.energy = polish.energy;
            report.max_force = polish.max_force;
            report.converged |= polish.max_force <= opts.fire.force_tol;
        } else {
            system.set_dofs(&before)?;
        }
    }
    Ok(report)
}

/// The progress of a Newton run that has ended, `steps` Newton steps taken in all.
pub(crate) fn newton_progress(steps: usize, newton: &Newton) -> Progress {
    Progress::Newton {
        steps,
        max_force: newton.max_force,
        energy: newton.energy,
        damping: newton.damping,
    }
}
