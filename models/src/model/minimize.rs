//! Energy minimisation: FIRE as the paper (dt 0.001 up to 0.1, force cutoff 1e-12), then damped
//! Newton steps with the exact Hessian ([`rigidity_core::relax::newton`]), which take the force to the
//! limit of double precision. Where Newton stops short of FIRE's cutoff (a soft valley of a
//! marginal system that it crawls along), rounds of FIRE and Newton follow, and if those stop
//! short too, FIRE goes on alone from Newton's point to its cutoff, as in the paper, and a last
//! Newton polish is kept if it lowers the force.

use std::ops::ControlFlow;

use rigidity_core::relax::fire::{Fire, FireOptions};
use rigidity_core::relax::newton::{Newton, NewtonOptions, NewtonStatus};
use rigidity_core::System;

use crate::error::ModelError;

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
    /// Wall-clock seconds in FIRE (for a vertex model, with the T1 transitions between its steps).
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
/// [`minimize_vertex_observed`]).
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
/// [`ControlFlow::Break`] ends the minimisation with [`ModelError::Interrupted`], the system (or
/// the configuration) left at the state it had reached.
pub type Observer<'a> = &'a mut dyn FnMut(Progress) -> ControlFlow<()>;

/// Tell `observe` of `p`; a break is [`ModelError::Interrupted`].
pub(crate) fn tell(
    observe: &mut dyn FnMut(Progress) -> ControlFlow<()>,
    p: Progress,
) -> Result<(), ModelError> {
    match observe(p) {
        ControlFlow::Continue(()) => Ok(()),
        ControlFlow::Break(()) => Err(ModelError::Interrupted),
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
) -> Result<Fire, ModelError> {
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
fn timed<T>(total: &mut f64, f: impl FnOnce() -> T) -> T {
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
) -> Result<Newton, ModelError> {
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
pub fn minimize(system: &mut System, opts: &MinimizeOptions) -> Result<MinimizeReport, ModelError> {
    minimize_observed(system, opts, &mut |_| ControlFlow::Continue(()))
}

/// [`minimize`], reporting every step to `observe` (a progress display).
pub fn minimize_observed(
    system: &mut System,
    opts: &MinimizeOptions,
    observe: Observer<'_>,
) -> Result<MinimizeReport, ModelError> {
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
        let polish = timed(&mut report.newton_seconds, || -> Result<Newton, ModelError> {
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
fn newton_progress(steps: usize, newton: &Newton) -> Progress {
    Progress::Newton {
        steps,
        max_force: newton.max_force,
        energy: newton.energy,
        damping: newton.damping,
    }
}

/// Restarts of FIRE from the last valid configuration after a fold no T1 undoes.
pub const FOLD_RETRIES: usize = 3;

/// A fingerprint of a tiling: every cell's corners and their image shifts, in order.
fn tiling_hash(cfg: &crate::format::config::Configuration) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    for cell in &cfg.cells {
        cell.len().hash(&mut h);
        for c in cell {
            (c.v, c.shift).hash(&mut h);
        }
    }
    h.finish()
}

/// T1 settings of the vertex-model minimisation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct T1Options {
    /// An edge shorter than this undergoes a T1 transition (paper: 0.01).
    pub threshold: f64,
    /// Length of the new edge.
    pub new_length: f64,
    /// FIRE steps between edge checks.
    pub check_every: usize,
    /// At most this many transitions (a guard against flip-flopping).
    pub max_transitions: usize,
}

impl Default for T1Options {
    fn default() -> Self {
        Self { threshold: 0.01, new_length: 0.015, check_every: 1, max_transitions: 100_000 }
    }
}

/// What a vertex-model minimisation did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VertexReport {
    /// The last minimisation's report (FIRE and Newton steps summed over restarts).
    pub minimize: MinimizeReport,
    /// T1 transitions performed.
    pub transitions: usize,
    /// T1 transitions refused because they raised the energy.
    pub refused: usize,
    /// Restarts at a tiling met before (each refuses the T1s taken from that tiling last time).
    pub revisits: usize,
}

/// Minimise a vertex model with T1 transitions: FIRE, checking edges every few steps; a short edge
/// is flipped when the flip lowers the energy (or when it has shrunk below a tenth of the
/// threshold, so that no zero-length edge is ever left); a cell that folds is unfolded by a T1
/// of its edges or, if none does, FIRE restarts at rest from the last valid configuration (at
/// most [`FOLD_RETRIES`] times); a tiling met again refuses the transitions taken from it before,
/// so that a tissue cannot cycle between tilings (a flip, a cell folding, the unfolding flip
/// leading back); then Newton, and again if Newton made an edge short. The configuration is
/// updated in place.
pub fn minimize_vertex(
    cfg: &mut crate::format::config::Configuration,
    opts: &MinimizeOptions,
    t1o: &T1Options,
) -> Result<VertexReport, ModelError> {
    minimize_vertex_observed(cfg, opts, t1o, &mut |_| ControlFlow::Continue(()))
}

/// [`minimize_vertex`], reporting FIRE's progress at every T1 check and each Newton run's end to
/// `observe`; on a break `cfg` holds the last configuration FIRE or Newton reached.
pub fn minimize_vertex_observed(
    cfg: &mut crate::format::config::Configuration,
    opts: &MinimizeOptions,
    t1o: &T1Options,
    observe: Observer<'_>,
) -> Result<VertexReport, ModelError> {
    use crate::model::t1::{edge_lengths, t1};
    let mut transitions = 0;
    let mut refused = 0;
    let mut revisits = 0;
    let mut fold_retries = 0;
    let mut fold_restart = false;
    let mut total_fire = 0;
    let mut total_newton = 0;
    let start = std::time::Instant::now();
    let mut newton_seconds = 0.0;
    let mut fire_opts = opts.fire;
    // Newton is used until a step of it leaves the tiling invalid; from then on FIRE alone goes
    // to its own cutoff, as in the paper.
    let mut use_newton = opts.newton_steps > 0;
    if use_newton {
        fire_opts.force_tol = opts.fire.force_tol.max(opts.handover);
    }
    // Every tiling a restart began from, with the voluntary T1s (those that lowered E) taken from
    // it. A restart at a tiling met before refuses those T1s (until their edges are short enough
    // to be forced): taking them again would repeat the cycle that led back here.
    let mut visited: std::collections::HashMap<u64, Vec<(usize, usize)>> =
        std::collections::HashMap::new();
    'outer: loop {
        let mut system = crate::model::vertex::vertex_system(cfg)?;
        let mut fire = Fire::new(&system, fire_opts)?;
        let tiling = tiling_hash(cfg);
        let mut skip: Vec<(usize, usize)> = match visited.get(&tiling) {
            Some(taken) => {
                // (A restart after a fold returns to the tiling it left: not a revisit.)
                if !std::mem::take(&mut fold_restart) {
                    revisits += 1;
                }
                taken.clone()
            }
            None => Vec::new(),
        };
        visited.entry(tiling).or_default();
        // FIRE steps over all restarts are bounded by four times the per-run limit, so that
        // transitions that keep undoing each other end in an unconverged report, not a hang.
        let budget = opts.fire_steps.min((4 * opts.fire_steps).saturating_sub(total_fire));
        let mut last_valid = cfg.positions.clone();
        loop {
            let target = fire.iterations + t1o.check_every;
            fire.run(&mut system, target.min(budget))?;
            cfg.positions = system.coordinates().to_vec();
            let steps = total_fire + fire.iterations;
            let target = fire_opts.force_tol;
            tell(observe, Progress::Fire { steps, max_force: fire.max_force, target })?;
            // A cell folded over itself (a vertex carried across one of its edges): flip the
            // cell's shortest edge, which unfolds it, if the result is a valid tiling.
            if let Some((ci, _)) = crate::model::vertex::first_bad_cell(cfg) {
                let m = cfg.cells[ci].len();
                let len = |k: usize| {
                    let b = cfg.periodic_box.expect("vertex models have a box");
                    let (p, q) = (cfg.cells[ci][k], cfg.cells[ci][(k + 1) % m]);
                    let (sp, sq) =
                        (b.shift(p.shift[0], p.shift[1]), b.shift(q.shift[0], q.shift[1]));
                    let dx = cfg.positions[2 * q.v] + sq[0] - cfg.positions[2 * p.v] - sp[0];
                    let dy =
                        cfg.positions[2 * q.v + 1] + sq[1] - cfg.positions[2 * p.v + 1] - sp[1];
                    (dx * dx + dy * dy).sqrt()
                };
                let mut order: Vec<usize> = (0..m).collect();
                order.sort_by(|&x, &y| len(x).total_cmp(&len(y)));
                let saved = cfg.clone();
                let mut unfolded = false;
                for k in order {
                    if transitions < t1o.max_transitions
                        && t1(cfg, ci, k, t1o.new_length)?
                        && crate::model::vertex::validate(cfg).is_ok()
                    {
                        unfolded = true;
                        break;
                    }
                    *cfg = saved.clone();
                }
                if unfolded {
                    transitions += 1;
                    total_fire += fire.iterations;
                    continue 'outer;
                }
                if fold_retries < FOLD_RETRIES {
                    // No T1 of its edges unfolds it: back to the last valid configuration and a
                    // fresh FIRE from there (at rest, from its smallest time step), in case the
                    // fold was FIRE's inertia carrying a vertex across an edge.
                    fold_retries += 1;
                    fold_restart = true;
                    cfg.positions = last_valid;
                    total_fire += fire.iterations;
                    continue 'outer;
                }
            } else {
                last_valid.copy_from_slice(&cfg.positions);
            }
            // A refused edge is looked at again once it is short enough to be forced.
            let short = edge_lengths(cfg)
                .into_iter()
                .filter(|e| {
                    e.2 < t1o.threshold
                        && (e.2 < 0.1 * t1o.threshold || !skip.contains(&(e.0, e.1)))
                })
                .min_by(|x, y| x.2.total_cmp(&y.2));
            if let Some((a, k, len)) = short.filter(|_| budget > fire.iterations) {
                if transitions >= t1o.max_transitions {
                    return Err(ModelError::Invalid(format!(
                        "more than {} T1 transitions: the minimisation flip-flops",
                        t1o.max_transitions
                    )));
                }
                let before = fire.energy;
                let saved = cfg.clone();
                if t1(cfg, a, k, t1o.new_length)? {
                    // A flip that leaves the tiling invalid (a cell not simple) is refused too.
                    let after =
                        crate::model::vertex::vertex_system(cfg).ok().and_then(|t| t.energy().ok());
                    let forced = len < 0.1 * t1o.threshold;
                    if let Some(after) = after {
                        if after < before || forced {
                            transitions += 1;
                            total_fire += fire.iterations;
                            if !forced {
                                visited.entry(tiling).or_default().push((a, k));
                            }
                            continue 'outer;
                        }
                    }
                    refused += 1;
                }
                *cfg = saved;
                skip.push((a, k));
            }
            if fire.converged() || fire.iterations >= budget {
                break;
            }
        }
        total_fire += fire.iterations;
        let mut report = MinimizeReport {
            fire_steps: total_fire,
            fire_force: fire.max_force,
            newton_steps: total_newton,
            energy: fire.energy,
            max_force: fire.max_force,
            converged: fire.max_force <= opts.fire.force_tol,
            fire_seconds: 0.0,
            newton_seconds: 0.0,
            rounds: 0,
            fallback: opts.newton_steps > 0 && !use_newton,
            precision_limited: false,
        };
        if use_newton {
            let before_newton = cfg.positions.clone();
            let newton = timed(&mut newton_seconds, || -> Result<Newton, ModelError> {
                let mut newton = Newton::new(&system, opts.newton)?;
                newton.run(&mut system, opts.newton_steps)?;
                Ok(newton)
            })?;
            total_newton += newton.iterations;
            cfg.positions = system.coordinates().to_vec();
            tell(observe, newton_progress(total_newton, &newton))?;
            let shortest = edge_lengths(cfg).into_iter().min_by(|x, y| x.2.total_cmp(&y.2));
            if crate::model::vertex::validate(cfg).is_err() {
                // Newton's step left the tiling (a cell not simple): back to FIRE's configuration,
                // and FIRE alone from there.
                cfg.positions = before_newton;
                if let Err(e) = crate::model::vertex::validate(cfg) {
                    // FIRE's own configuration is folded (a k_a = 0 cell can fold at no cost in
                    // area), and no T1 transition of the folded cell's edges unfolded it.
                    return Err(ModelError::Invalid(format!("the minimisation folded a cell that no T1 transition of its edges unfolds: {e}")));
                }
                if total_fire < 4 * opts.fire_steps {
                    use_newton = false;
                    fire_opts.force_tol = opts.fire.force_tol;
                    continue 'outer;
                }
            } else if let Some((a, k, _)) =
                shortest.filter(|e| e.2 < 0.1 * t1o.threshold && total_fire < 4 * opts.fire_steps)
            {
                // Newton moved an edge below a tenth of the threshold: flip it and minimise
                // again. (A minimum with an edge between a tenth of the threshold and the
                // threshold is kept: flipping it and minimising again can bring it back, the
                // flip-flop a floppy tissue, where edge lengths cost nothing, falls into.)
                let saved = cfg.clone();
                if transitions < t1o.max_transitions
                    && t1(cfg, a, k, t1o.new_length)?
                    && crate::model::vertex::validate(cfg).is_ok()
                {
                    transitions += 1;
                    continue 'outer;
                }
                *cfg = saved;
            } else {
                report.newton_steps = total_newton;
                report.energy = newton.energy;
                report.max_force = newton.max_force;
                report.converged = newton.max_force <= opts.fire.force_tol
                    || newton.status == NewtonStatus::Converged;
                if !report.converged && total_fire < 4 * opts.fire_steps {
                    // Newton stopped short (a soft valley it crawls along, or its precision limit
                    // above FIRE's cutoff): FIRE alone from Newton's point, to its own cutoff.
                    use_newton = false;
                    fire_opts.force_tol = opts.fire.force_tol;
                    continue 'outer;
                }
            }
        } else if opts.newton_steps > 0 {
            // FIRE took over from Newton and reached its cutoff or its step budget: a last Newton
            // polish from there, kept if it leaves the tiling valid and lowers the force. (FIRE
            // can end its budget near a minimum that Newton, which stalled farther away, now
            // reaches in a step or two.)
            let before = cfg.positions.clone();
            let newton = timed(&mut newton_seconds, || -> Result<Newton, ModelError> {
                let mut newton = Newton::new(&system, opts.newton)?;
                newton.run(&mut system, opts.newton_steps)?;
                Ok(newton)
            })?;
            total_newton += newton.iterations;
            report.newton_steps = total_newton;
            cfg.positions = system.coordinates().to_vec();
            tell(observe, newton_progress(total_newton, &newton))?;
            if newton.max_force < report.max_force && crate::model::vertex::validate(cfg).is_ok() {
                report.energy = newton.energy;
                report.max_force = newton.max_force;
                report.converged = newton.max_force <= opts.fire.force_tol
                    || newton.status == NewtonStatus::Converged;
            } else {
                cfg.positions = before;
            }
            if !report.converged && total_fire < 4 * opts.fire_steps {
                // Still short (a marginal state near the transition, where both methods crawl):
                // another round of FIRE alone and a polish, while the budget lasts. A fresh FIRE
                // from the polished point gets on where the long run had stalled (p0 = 3.86 seed
                // 5 at N_cell = 500: 3.4e-9 after the first round, 1.2e-13 after the second).
                continue 'outer;
            }
        }
        report.newton_seconds = newton_seconds;
        report.fire_seconds = start.elapsed().as_secs_f64() - newton_seconds;
        return Ok(VertexReport { minimize: report, transitions, refused, revisits });
    }
}
