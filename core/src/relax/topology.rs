//! Minimisation of a model whose topology changes as it relaxes: a vertex model's T1
//! transitions, a Voronoi model's flips, a contact network's new contacts.
//!
//! The model implements [`Topology`]: it keeps the record the system is built from (which points
//! each constraint reads) and the coordinates, says whether a state is valid (a tiling whose
//! cells are simple), mends an invalid one by a change of topology where it can, and takes the
//! changes a valid state calls for (an edge that has become too short). [`minimize_topology`]
//! drives it:
//!
//! 1. FIRE, from rest, down to the handover force (or to its own cutoff once Newton is off),
//!    asking the model after every [`Topology::check_every`] steps. An invalid state is mended
//!    (and FIRE starts again on the new system) or, if it cannot be, FIRE starts again from the
//!    last valid state, at most [`INVALID_RESTARTS`] times, in case the fold was FIRE's inertia
//!    carrying a point across an edge. A valid state is offered a change (with FIRE's energy, so
//!    that the model can refuse one that raises it); a change taken starts FIRE again.
//! 2. Newton from FIRE's end, its state checked: an invalid one is undone and FIRE goes on alone
//!    from FIRE's end (a state no change mends ends the minimisation with an error); a valid one
//!    is offered a change that it forces (a change taken starts again at 1); otherwise it is the
//!    result, and where Newton stopped short, FIRE goes on alone.
//! 3. With Newton off after a hand-back, each FIRE run to the cutoff ends in a Newton polish,
//!    kept if its state is valid and its force lower, and runs again while the budget lasts.
//!
//! FIRE's steps over all runs, and Newton's, are bounded by [`RUN_BUDGETS`] times their per-run
//! limits, so that changes that keep undoing each other (at FIRE's states or at Newton's) end in
//! an unconverged report, not a hang. With a model
//! that never changes, [`crate::relax::schedule::minimize_observed`] is the schedule: its rounds of
//! FIRE and Newton assume one system throughout.

use std::time::Instant;

use crate::error::RigidityError;
use crate::relax::fire::Fire;
use crate::relax::newton::{Newton, NewtonStatus};
use crate::relax::schedule::{
    newton_progress, tell, timed, MinimizeOptions, MinimizeReport, Observer, Progress,
};
use crate::system::System;

/// Restarts of FIRE from the last valid state after an invalid one that no change mends.
pub const INVALID_RESTARTS: usize = 3;

/// FIRE's steps over all runs, in units of the per-run limit [`MinimizeOptions::fire_steps`], and
/// Newton's, in units of [`MinimizeOptions::newton_steps`].
pub const RUN_BUDGETS: usize = 4;

/// Why a FIRE run begins, told to [`Topology::system`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Start {
    /// The first run.
    First,
    /// The topology changed.
    Changed,
    /// Back at the last valid state after an invalid one that no change mended.
    Restored,
    /// FIRE alone after Newton (its state invalid, or stopped short), or another round of it.
    Resumed,
}

/// When a change is offered, told to [`Topology::change`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Offer {
    /// After FIRE steps at a valid state of energy `energy`: a change that lowers it, or one the
    /// state forces.
    Fire { energy: f64 },
    /// At the valid state Newton reached: only a change the state forces.
    Newton,
}

/// A model whose topology changes with its coordinates: the hook of [`minimize_topology`].
pub trait Topology {
    /// The model's error; the engine's errors convert into it.
    type Error: From<RigidityError>;

    /// The system of the current topology at the current coordinates, built at the start of
    /// every FIRE run.
    fn system(&mut self, start: Start) -> Result<System, Self::Error>;

    /// The current coordinates (the system's dofs).
    fn coordinates(&self) -> &[f64];

    /// Move to `x`: FIRE's or Newton's state, or a return to an earlier one.
    fn set_coordinates(&mut self, x: &[f64]);

    /// Whether the current state is valid; if not, why.
    fn validate(&self) -> Result<(), String>;

    /// Mend an invalid state by a change of topology; whether it was mended.
    fn mend(&mut self) -> Result<bool, Self::Error>;

    /// The change of topology a valid state calls for, if any; whether one was taken.
    fn change(&mut self, offer: Offer) -> Result<bool, Self::Error>;

    /// FIRE steps between checks.
    fn check_every(&self) -> usize {
        1
    }
}

/// Minimise `model` (see the module documentation), reporting every FIRE stretch between checks
/// and each Newton run's end to `observe`. On [`RigidityError::Interrupted`] (converted into the
/// model's error) the model holds the last state FIRE or Newton reached.
pub fn minimize_topology<T: Topology + ?Sized>(
    model: &mut T,
    opts: &MinimizeOptions,
    observe: Observer<'_>,
) -> Result<MinimizeReport, T::Error> {
    let mut run = Schedule::new(opts);
    let clock = Instant::now();
    let mut start = Start::First;
    loop {
        let mut system = model.system(start)?;
        let fire = match run.fire(model, &mut system, observe)? {
            Fired::Restart(why) => {
                start = why;
                continue;
            }
            Fired::Done(fire) => fire,
        };
        let mut report = run.fire_report(&fire);
        let next = if run.use_newton {
            run.newton(model, &mut system, &mut report, observe)?
        } else if opts.newton_steps > 0 {
            run.polish(model, &mut system, &mut report, observe)?
        } else {
            None
        };
        if let Some(why) = next {
            start = why;
            continue;
        }
        report.newton_seconds = run.newton_seconds;
        report.fire_seconds = clock.elapsed().as_secs_f64() - run.newton_seconds;
        return Ok(report);
    }
}

/// How a FIRE run ended.
enum Fired {
    /// At its force target or its budget.
    Done(Box<Fire>),
    /// FIRE must start again.
    Restart(Start),
}

/// The state of [`minimize_topology`] across its runs.
struct Schedule<'a> {
    opts: &'a MinimizeOptions,
    /// FIRE's settings of the current run (its force target the handover while Newton is on).
    fire_opts: crate::relax::fire::FireOptions,
    /// Newton runs after FIRE until a Newton state is invalid or stops short.
    use_newton: bool,
    fire_steps: usize,
    newton_steps: usize,
    newton_seconds: f64,
    invalid_restarts: usize,
}

impl<'a> Schedule<'a> {
    fn new(opts: &'a MinimizeOptions) -> Self {
        let use_newton = opts.newton_steps > 0;
        let mut fire_opts = opts.fire;
        if use_newton {
            fire_opts.force_tol = opts.fire.force_tol.max(opts.handover);
        }
        Self {
            opts,
            fire_opts,
            use_newton,
            fire_steps: 0,
            newton_steps: 0,
            newton_seconds: 0.0,
            invalid_restarts: 0,
        }
    }

    /// Whether FIRE's and Newton's steps over all runs are within [`RUN_BUDGETS`] per-run
    /// limits.
    fn budget_left(&self) -> bool {
        self.fire_steps < RUN_BUDGETS * self.opts.fire_steps
            && self.newton_steps < RUN_BUDGETS * self.opts.newton_steps.max(1)
    }

    /// Newton off: FIRE alone to its own cutoff from now on.
    fn fire_alone(&mut self) -> Option<Start> {
        self.use_newton = false;
        self.fire_opts.force_tol = self.opts.fire.force_tol;
        Some(Start::Resumed)
    }

    /// One FIRE run from rest on `system`, the model asked after every stretch of steps.
    fn fire<T: Topology + ?Sized>(
        &mut self,
        model: &mut T,
        system: &mut System,
        observe: Observer<'_>,
    ) -> Result<Fired, T::Error> {
        let mut fire = Fire::new(system, self.fire_opts)?;
        let limit = RUN_BUDGETS * self.opts.fire_steps;
        let budget = self.opts.fire_steps.min(limit.saturating_sub(self.fire_steps));
        let mut last_valid = model.coordinates().to_vec();
        loop {
            fire.run(system, (fire.iterations + model.check_every()).min(budget))?;
            model.set_coordinates(system.coordinates());
            let steps = self.fire_steps + fire.iterations;
            let target = self.fire_opts.force_tol;
            tell(observe, Progress::Fire { steps, max_force: fire.max_force, target })?;
            if model.validate().is_err() {
                if model.mend()? {
                    self.fire_steps += fire.iterations;
                    return Ok(Fired::Restart(Start::Changed));
                }
                if self.invalid_restarts < INVALID_RESTARTS {
                    self.invalid_restarts += 1;
                    model.set_coordinates(&last_valid);
                    self.fire_steps += fire.iterations;
                    return Ok(Fired::Restart(Start::Restored));
                }
            } else {
                last_valid.copy_from_slice(model.coordinates());
            }
            if budget > fire.iterations && model.change(Offer::Fire { energy: fire.energy })? {
                self.fire_steps += fire.iterations;
                return Ok(Fired::Restart(Start::Changed));
            }
            if fire.converged() || fire.iterations >= budget {
                self.fire_steps += fire.iterations;
                return Ok(Fired::Done(Box::new(fire)));
            }
        }
    }

    /// The report of FIRE's end.
    fn fire_report(&self, fire: &Fire) -> MinimizeReport {
        MinimizeReport {
            fire_steps: self.fire_steps,
            fire_force: fire.max_force,
            newton_steps: self.newton_steps,
            energy: fire.energy,
            max_force: fire.max_force,
            converged: fire.max_force <= self.opts.fire.force_tol,
            fire_seconds: 0.0,
            newton_seconds: 0.0,
            rounds: 0,
            fallback: self.opts.newton_steps > 0 && !self.use_newton,
            precision_limited: false,
        }
    }

    /// A Newton run from the system's coordinates, timed and told to `observe`; the model moved
    /// to its state.
    fn run_newton<T: Topology + ?Sized>(
        &mut self,
        model: &mut T,
        system: &mut System,
        observe: Observer<'_>,
    ) -> Result<Newton, T::Error> {
        let newton = timed(&mut self.newton_seconds, || -> Result<Newton, RigidityError> {
            let mut newton = Newton::new(system, self.opts.newton)?;
            newton.run(system, self.opts.newton_steps)?;
            Ok(newton)
        })?;
        self.newton_steps += newton.iterations;
        model.set_coordinates(system.coordinates());
        tell(observe, newton_progress(self.newton_steps, &newton))?;
        Ok(newton)
    }

    /// Whether Newton's run converged.
    fn converged(&self, newton: &Newton) -> bool {
        newton.max_force <= self.opts.fire.force_tol || newton.status == NewtonStatus::Converged
    }

    /// Newton after FIRE's handover (step 2 of the module documentation); the start of the next
    /// FIRE run, if one follows.
    fn newton<T: Topology + ?Sized>(
        &mut self,
        model: &mut T,
        system: &mut System,
        report: &mut MinimizeReport,
        observe: Observer<'_>,
    ) -> Result<Option<Start>, T::Error> {
        let fire_end = model.coordinates().to_vec();
        let newton = self.run_newton(model, system, observe)?;
        if model.validate().is_err() {
            model.set_coordinates(&fire_end);
            if let Err(why) = model.validate() {
                let message = format!("the minimisation reached a state that no change of topology makes valid: {why}");
                return Err(RigidityError::Invalid(message).into());
            }
            return Ok(if self.budget_left() { self.fire_alone() } else { None });
        }
        if self.budget_left() && model.change(Offer::Newton)? {
            return Ok(Some(Start::Changed));
        }
        report.newton_steps = self.newton_steps;
        report.energy = newton.energy;
        report.max_force = newton.max_force;
        report.converged = self.converged(&newton);
        Ok(if !report.converged && self.budget_left() { self.fire_alone() } else { None })
    }

    /// The Newton polish after FIRE alone (step 3 of the module documentation); the start of the
    /// next FIRE run, if one follows.
    fn polish<T: Topology + ?Sized>(
        &mut self,
        model: &mut T,
        system: &mut System,
        report: &mut MinimizeReport,
        observe: Observer<'_>,
    ) -> Result<Option<Start>, T::Error> {
        let fire_end = model.coordinates().to_vec();
        let newton = self.run_newton(model, system, observe)?;
        report.newton_steps = self.newton_steps;
        if newton.max_force < report.max_force && model.validate().is_ok() {
            report.energy = newton.energy;
            report.max_force = newton.max_force;
            report.converged = self.converged(&newton);
        } else {
            model.set_coordinates(&fire_end);
        }
        Ok(if !report.converged && self.budget_left() { Some(Start::Resumed) } else { None })
    }
}
