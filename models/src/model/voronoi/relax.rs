//! Energy minimisation of a Voronoi model with its topology changes.
//!
//! FIRE runs on the constraints of the current neighbour rings; after every step the rings are
//! checked against the centres (6 N in-circle tests, [`still_delaunay`]) and, where a flip has
//! happened (four centres passed through a common circle), the system is rebuilt on the new
//! Delaunay rings and FIRE carries on with its velocities. The energy is continuous across a flip
//! (the Voronoi edge between the two flipping corners has length zero there). Below the handover
//! force Newton polishes on the rings reached; where the polished centres are no longer Delaunay
//! for them, FIRE goes on from there. A round that ends on rings met at the end of an earlier
//! round counts as a revisit; after [`MAX_REVISITS`] the minimisation stops.
//!
//! Where the minimum lies on a flip, the force jumps there (the flipping edge's length enters
//! the perimeters as |l|) and never falls below its jump: FIRE then crosses the flip back and
//! forth. A window of [`WINDOW`] steps with [`DITHER_REBUILDS`] rebuilds or more whose smallest
//! force is above half of the window before's ends the minimisation there, reported as not
//! converged and on a flip; so does a Voronoi edge of length exactly zero, whose length has no
//! gradient.

use std::collections::HashSet;
use std::ops::ControlFlow;

use rigidity_core::relax::fire::Fire;

use rigidity_core::RigidityError;

use crate::error::ModelError;
use crate::format::config::{Configuration, Corner, PeriodicBox};
use crate::model::minimize::{
    minimize_observed, tell, MinimizeOptions, MinimizeReport, Observer, Progress,
};
use crate::model::voronoi::{neighbour_rings, still_delaunay, system_of};

/// Rounds that end on rings met before, before the minimisation stops.
pub const MAX_REVISITS: usize = 3;

/// What [`minimize_voronoi_observed`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VoronoiReport {
    /// The FIRE -> Newton schedule summed over the rounds (its energy and force the last round's).
    pub minimize: MinimizeReport,
    /// Rebuilds on new rings (each one or more flips).
    pub flips: usize,
    /// Rounds that ended on rings met at the end of an earlier round.
    pub revisits: usize,
    /// It stopped on a Voronoi edge of length zero (four centres on one circle), where the
    /// energy is not differentiable.
    pub on_a_flip: bool,
}

/// Minimise the Voronoi model `cfg` in place (see the module documentation). On
/// [`ModelError::Interrupted`] `cfg` holds the state reached.
pub fn minimize_voronoi_observed(
    cfg: &mut Configuration,
    opts: &MinimizeOptions,
    observe: Observer<'_>,
) -> Result<VoronoiReport, ModelError> {
    let b = cfg.periodic_box.ok_or_else(|| ModelError::Key {
        key: "box".into(),
        message: "a Voronoi model needs a periodic box".into(),
    })?;
    let mut rings = neighbour_rings(&cfg.positions, &b)?;
    let mut total: Option<MinimizeReport> = None;
    let (mut flips, mut revisits) = (0, 0);
    let mut ends: HashSet<Vec<Vec<Corner>>> = HashSet::new();
    let mut fire_steps = 0;
    loop {
        // Explore with FIRE down to the handover, following the flips.
        let budget = opts.fire_steps.saturating_sub(fire_steps);
        let e = explore(cfg, &b, &mut rings, opts, budget, fire_steps, observe)?;
        fire_steps += e.steps;
        flips += e.changes;
        if e.degenerate {
            return Ok(stopped_on_a_flip(cfg, &b, &rings, fire_steps, flips, revisits));
        }
        // Polish on these rings: Newton alone (FIRE on fixed rings would leave the Delaunay
        // region unchecked; the exploration is where FIRE runs).
        let mut system = system_of(cfg, &b, &rings)?;
        let left = MinimizeOptions { fire_steps: 0, ..*opts };
        let start = cfg.positions.clone();
        let r = match minimize_observed(&mut system, &left, observe) {
            Err(RigidityError::NonFiniteOutput { .. }) => {
                cfg.positions = start;
                return Ok(stopped_on_a_flip(cfg, &b, &rings, fire_steps, flips, revisits));
            }
            r => {
                cfg.positions = system.coordinates().to_vec();
                r?
            }
        };
        fire_steps += r.fire_steps;
        if !r.converged {
            // Stopped short on these rings (a minimum on a flip, where the force jumps): the
            // state reached, as it is.
            let mut m = merge(total, r);
            m.fire_steps = fire_steps;
            return Ok(VoronoiReport { minimize: m, flips, revisits, on_a_flip: false });
        }
        total = Some(merge(total, r));
        let now = neighbour_rings(&cfg.positions, &b).unwrap_or_else(|_| rings.clone());
        if now == rings {
            break;
        }
        flips += 1;
        if !ends.insert(rings) {
            revisits += 1;
        }
        rings = now;
        if revisits >= MAX_REVISITS || fire_steps >= opts.fire_steps {
            let mut m = total.expect("one round done");
            m.converged = false;
            m.fire_steps = fire_steps;
            return Ok(VoronoiReport { minimize: m, flips, revisits, on_a_flip: false });
        }
    }
    let mut m = total.expect("one round done");
    m.fire_steps = fire_steps;
    Ok(VoronoiReport { minimize: m, flips, revisits, on_a_flip: false })
}

/// FIRE down to the handover force (or `budget` steps), the triangulation checked after every
/// step and FIRE carried over, velocities kept, to the system on new rings.
/// `rings` ends on the last rings and `cfg` on the centres reached.
fn explore(
    cfg: &mut Configuration,
    b: &PeriodicBox,
    rings: &mut Vec<Vec<Corner>>,
    opts: &MinimizeOptions,
    budget: usize,
    before: usize,
    observe: Observer<'_>,
) -> Result<Explored, ModelError> {
    let mut system = system_of(cfg, b, rings)?;
    let mut fire_opts = opts.fire;
    if opts.newton_steps > 0 {
        fire_opts.force_tol = opts.fire.force_tol.max(opts.handover);
    }
    let mut fire = Fire::new(&system, fire_opts)?;
    let mut changes = 0;
    let mut window = Window::default();
    while !fire.converged() && fire.iterations < budget {
        if window.stalled(fire.iterations, fire.max_force, changes) {
            return Ok(Explored { steps: fire.iterations, changes, degenerate: true });
        }
        if let Err(e) = fire.step(&mut system) {
            // A Voronoi edge of length exactly zero, whose length's gradient is undefined: the
            // minimisation ends at the last state before it (kept in `cfg`).
            return match e {
                RigidityError::NonFiniteOutput { .. } => {
                    Ok(Explored { steps: fire.iterations, changes, degenerate: true })
                }
                e => Err(e.into()),
            };
        }
        let p = Progress::Fire {
            steps: before + fire.iterations,
            max_force: fire.max_force,
            target: fire_opts.force_tol,
        };
        let stop = tell(observe, p);
        cfg.positions.copy_from_slice(system.coordinates());
        stop?;
        if !still_delaunay(&cfg.positions, b, rings) {
            // Centres exactly on one circle have no unique triangulation: the rings stay (both
            // give the same energy there, the flipping edge having length zero).
            let Ok(now) = neighbour_rings(&cfg.positions, b) else { continue };
            if now != *rings {
                *rings = now;
                system = system_of(cfg, b, rings)?;
                fire.rebind(&system)?;
                changes += 1;
            }
        }
    }
    Ok(Explored { steps: fire.iterations, changes, degenerate: false })
}

/// FIRE steps of a window in which the force must halve while the rings change.
pub const WINDOW: usize = 2000;

/// Rebuilds within a window above which the minimisation is crossing flips back and forth.
pub const DITHER_REBUILDS: usize = 50;

/// The force over windows of [`WINDOW`] FIRE steps, to see a minimisation that dithers across a
/// flip: where the minimum lies on a flip, the force jumps there and never falls below its jump.
#[derive(Default)]
struct Window {
    /// The smallest force in the window before, and in this one.
    before: Option<f64>,
    best: f64,
    /// Rebuilds when this window began.
    changes: usize,
}

impl Window {
    /// Whether, at the end of a window, that window held [`DITHER_REBUILDS`] rebuilds or more and
    /// its smallest force was above half of the window before's.
    fn stalled(&mut self, step: usize, force: f64, changes: usize) -> bool {
        self.best = if step % WINDOW == 1 { force } else { self.best.min(force) };
        if step == 0 || step % WINDOW != 0 {
            return false;
        }
        let dithering = changes - self.changes >= DITHER_REBUILDS
            && self.before.is_some_and(|b| self.best > 0.5 * b);
        self.before = Some(self.best);
        self.changes = changes;
        dithering
    }
}

/// What one exploration did.
struct Explored {
    steps: usize,
    changes: usize,
    /// It stopped at a Voronoi edge of length zero.
    degenerate: bool,
}

/// The report of a minimisation that met a Voronoi edge of length zero: the energy and force of
/// the centres `cfg` holds (the largest force over the finite entries), not converged.
fn stopped_on_a_flip(
    cfg: &Configuration,
    b: &PeriodicBox,
    rings: &[Vec<Corner>],
    fire_steps: usize,
    flips: usize,
    revisits: usize,
) -> VoronoiReport {
    let (energy, max_force) = system_of(cfg, b, rings)
        .and_then(|s| {
            let ev = s.evaluate(rigidity_core::Order::Value).map_err(ModelError::from)?;
            let g = s.evaluate(rigidity_core::Order::Gradient).ok().map(|e| e.energy_gradient());
            let f = g.map_or(f64::NAN, |g| g.iter().fold(0.0f64, |m, x| m.max(x.abs())));
            Ok((ev.energy(), f))
        })
        .unwrap_or((f64::NAN, f64::NAN));
    let minimize = MinimizeReport {
        fire_steps,
        fire_force: max_force,
        newton_steps: 0,
        energy,
        max_force,
        converged: false,
        fire_seconds: 0.0,
        newton_seconds: 0.0,
        rounds: 0,
        fallback: false,
        precision_limited: false,
    };
    VoronoiReport { minimize, flips, revisits, on_a_flip: true }
}

/// The schedule of two rounds summed: steps and times added, the end state the later round's.
fn merge(a: Option<MinimizeReport>, b: MinimizeReport) -> MinimizeReport {
    let Some(a) = a else { return b };
    MinimizeReport {
        fire_steps: a.fire_steps + b.fire_steps,
        newton_steps: a.newton_steps + b.newton_steps,
        fire_seconds: a.fire_seconds + b.fire_seconds,
        newton_seconds: a.newton_seconds + b.newton_seconds,
        rounds: a.rounds + b.rounds,
        fallback: a.fallback || b.fallback,
        ..b
    }
}

/// [`minimize_voronoi_observed`] without an observer.
pub fn minimize_voronoi(
    cfg: &mut Configuration,
    opts: &MinimizeOptions,
) -> Result<VoronoiReport, ModelError> {
    minimize_voronoi_observed(cfg, opts, &mut |_| ControlFlow::Continue(()))
}
