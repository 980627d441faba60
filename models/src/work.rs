//! The work done on a configuration, shared by the `rigidity` command and the Python package:
//! minimise it in place (FIRE then Newton; a vertex model with its T1 transitions, a disk packing
//! with its neighbour list), analyse it into a report, check its derivatives against finite
//! differences. Nothing here prints: progress goes to an observer.

use rigidity_core::analysis::{analyze_observed, Analysis, AnalysisOptions, Stage};
use rigidity_core::system::fd::{check_energy, check_sets, FdOptions, FdReport};
use rigidity_core::Method;

use crate::error::ModelError;
use crate::format::config::{Configuration, Kind};
use crate::format::report::{summary, Report};
use crate::model::minimize::{
    handover_for, minimize_observed, minimize_vertex_observed, MinimizeOptions, MinimizeReport,
    Observer,
};
use crate::model::voronoi::relax::minimize_voronoi_observed;
use crate::model::{build_system, Model};

/// The T1 transitions of a vertex model's minimisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct T1Counts {
    /// Transitions taken.
    pub transitions: usize,
    /// Transitions refused as raising the energy.
    pub refused: usize,
    /// Restarts at a tiling met before.
    pub revisits: usize,
}

/// The flips of a Voronoi model's minimisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FlipCounts {
    /// Rebuilds on new Delaunay neighbours.
    pub flips: usize,
    /// Rounds that ended on neighbours met before.
    pub revisits: usize,
    /// It stopped on a Voronoi edge of length zero.
    pub on_a_flip: bool,
}

/// What a minimisation of a configuration did.
#[derive(Debug, Clone, PartialEq)]
pub struct Minimized {
    /// E at the end.
    pub energy: f64,
    /// Largest |dE/dx| at the end.
    pub max_force: f64,
    /// FIRE steps in all.
    pub fire_steps: usize,
    /// Newton steps in all.
    pub newton_steps: usize,
    /// Whether the force reached its tolerance.
    pub converged: bool,
    /// The FIRE -> Newton schedule's own report (every kind but disks).
    pub schedule: Option<MinimizeReport>,
    /// A vertex model's T1 transitions.
    pub t1: Option<T1Counts>,
    /// A Voronoi model's flips.
    pub flips: Option<FlipCounts>,
}

impl Minimized {
    fn from_schedule(r: MinimizeReport, t1: Option<T1Counts>) -> Self {
        Self {
            energy: r.energy,
            max_force: r.max_force,
            fire_steps: r.fire_steps,
            newton_steps: r.newton_steps,
            converged: r.converged,
            schedule: Some(r),
            t1,
            flips: None,
        }
    }

    /// The record kept in the configuration's `metadata.minimization`.
    pub fn metadata(&self) -> serde_json::Value {
        let mut m = serde_json::json!({
            "fire_steps": self.fire_steps,
            "newton_steps": self.newton_steps,
            "energy": self.energy,
            "max_force": self.max_force,
            "converged": self.converged,
        });
        if let Some(f) = self.flips {
            m["flips"] = f.flips.into();
            m["on_a_flip"] = f.on_a_flip.into();
        }
        m
    }
}

/// Settings of [`minimize_configuration`]; `None` takes the `minimize` command's defaults.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MinimizeSettings {
    /// FIRE alone, to its own cutoff.
    pub fire_only: bool,
    /// FIRE hands over to Newton below this max |F| ([`handover_for`] the system's size).
    pub handover: Option<f64>,
    /// Most FIRE steps.
    pub fire_steps: Option<usize>,
}

/// Minimise `cfg` in place and record the result in its metadata. On
/// [`ModelError::Interrupted`] (the observer's break) `cfg` holds the state reached.
pub fn minimize_configuration(
    cfg: &mut Configuration,
    settings: &MinimizeSettings,
    observe: Observer<'_>,
) -> Result<Minimized, ModelError> {
    if let Some(h) = settings.handover {
        if !(h > 0.0 && h.is_finite()) {
            return Err(ModelError::Invalid(format!("handover must be positive, got {h}")));
        }
    }
    let fire_steps = settings.fire_steps.unwrap_or(MinimizeOptions::default().fire_steps);
    let done = if cfg.kind == Kind::Disks {
        if settings.fire_only || settings.handover.is_some() {
            return Err(ModelError::Invalid("fire_only and handover do not apply to disks: their relaxation alternates FIRE and Newton as the neighbour list follows the disks".into()));
        }
        let r = crate::model::jamming::minimize_disks(cfg, fire_steps, observe)?;
        Minimized {
            energy: r.energy,
            max_force: r.max_force,
            fire_steps: r.fire_steps,
            newton_steps: r.newton_steps,
            converged: r.converged,
            schedule: None,
            t1: None,
            flips: None,
        }
    } else {
        let mut model = build_system(cfg)?;
        let handover = settings.handover.unwrap_or_else(|| handover_for(model.system.n_dof()));
        let mut opts = MinimizeOptions { handover, fire_steps, ..Default::default() };
        if settings.fire_only {
            opts.newton_steps = 0;
        }
        if cfg.kind == Kind::Voronoi {
            let v = minimize_voronoi_observed(cfg, &opts, observe)?;
            let flips = FlipCounts { flips: v.flips, revisits: v.revisits, on_a_flip: v.on_a_flip };
            Minimized { flips: Some(flips), ..Minimized::from_schedule(v.minimize, None) }
        } else if cfg.kind == Kind::Vertex {
            let v = minimize_vertex_observed(cfg, &opts, &Default::default(), observe)?;
            let t1 =
                T1Counts { transitions: v.transitions, refused: v.refused, revisits: v.revisits };
            Minimized::from_schedule(v.minimize, Some(t1))
        } else {
            let r = minimize_observed(&mut model.system, &opts, observe);
            model.write_positions(cfg);
            Minimized::from_schedule(r?, None)
        }
    };
    cfg.metadata.insert("minimization".into(), done.metadata());
    Ok(done)
}

/// An analysed configuration: the built model, the analysis and the options it ran with (the
/// method resolved), from which the report and the summary are written.
#[derive(Debug)]
pub struct Analyzed {
    /// The model the analysis ran on.
    pub model: Model,
    /// The analysis.
    pub analysis: Analysis,
    /// The options, with the method resolved to dense or sparse.
    pub options: AnalysisOptions,
}

impl Analyzed {
    /// The report, `rigidity-report/1`.
    pub fn report(&self) -> Report {
        let m = &self.model;
        Report::new(m.kind.as_str(), &self.analysis, &self.options, &m.rattlers, &m.warnings)
    }

    /// The summary the `analyze` command prints.
    pub fn summary(&self) -> String {
        summary(self.model.kind.as_str(), &self.analysis, &self.model.rattlers)
    }
}

/// A configuration's model built and its analysis's options settled (the method resolved by
/// the system's size), ready to [`run`](PreparedAnalysis::run).
#[derive(Debug)]
pub struct PreparedAnalysis {
    model: Model,
    options: AnalysisOptions,
}

impl PreparedAnalysis {
    /// Build `cfg`'s model and settle `opts` for it; `lowest` is the number of lowest Hessian
    /// eigenvalues asked for (`None`: 10 dense, 20 sparse).
    pub fn new(
        cfg: &Configuration,
        opts: &AnalysisOptions,
        lowest: Option<usize>,
    ) -> Result<Self, ModelError> {
        Self::with_model(|| build_system(cfg), opts, lowest)
    }

    /// As [`Self::new`], with the model from `model` (called once the options are checked): a
    /// model built before, for a host that keeps it between calls.
    pub fn with_model(
        model: impl FnOnce() -> Result<Model, ModelError>,
        opts: &AnalysisOptions,
        lowest: Option<usize>,
    ) -> Result<Self, ModelError> {
        if !(opts.zero_tol > 0.0 && opts.zero_tol.is_finite()) {
            let z = opts.zero_tol;
            return Err(ModelError::Invalid(format!(
                "zero_tol must be a finite positive number, got {z}"
            )));
        }
        if let Some(r) = opts.relative_zero_tol.filter(|r| !(*r > 0.0 && r.is_finite())) {
            return Err(ModelError::Invalid(format!(
                "zero_tol_relative must be a finite positive number, got {r}"
            )));
        }
        let model = model()?;
        let (n, m) = (model.system.n_dof(), model.system.n_constraints());
        let method = opts.method.resolve(n, m, opts.memory)?;
        let mut options = AnalysisOptions { method, ..opts.clone() };
        options.lowest = match (lowest, method) {
            (Some(k), _) => k,
            (None, Method::Sparse) => 20,
            (None, _) => AnalysisOptions::default().lowest,
        };
        Ok(Self { model, options })
    }

    /// The method the analysis will use: dense or sparse.
    pub fn method(&self) -> Method {
        self.options.method
    }

    /// What the model says about its input (a vertex cell that is not simple).
    pub fn warnings(&self) -> &[String] {
        &self.model.warnings
    }

    /// Run the analysis, each stage to `observe`.
    pub fn run(mut self, observe: &mut dyn FnMut(&Stage)) -> Result<Analyzed, ModelError> {
        let analysis = analyze_observed(&mut self.model.system, &self.options, observe)?;
        Ok(Analyzed { model: self.model, analysis, options: self.options })
    }
}

/// Analyse `cfg` with `opts` ([`PreparedAnalysis::new`], then its `run`).
pub fn analyze_configuration(
    cfg: &Configuration,
    opts: &AnalysisOptions,
    lowest: Option<usize>,
    observe: &mut dyn FnMut(&Stage),
) -> Result<Analyzed, ModelError> {
    PreparedAnalysis::new(cfg, opts, lowest)?.run(observe)
}

/// Largest system whose assembled energy [`check_configuration`] differentiates numerically
/// (O(N_dof M) work).
pub const CHECK_ENERGY_DOFS: usize = 600;

/// The finite-difference check of every constraint family of `cfg` (every `stride`-th
/// constraint), and of the assembled energy up to [`CHECK_ENERGY_DOFS`] dofs: one named report
/// each.
pub fn check_configuration(
    cfg: &Configuration,
    stride: usize,
) -> Result<Vec<(String, FdReport)>, ModelError> {
    if stride == 0 {
        return Err(ModelError::Invalid("the stride must be at least 1".into()));
    }
    let mut model = build_system(cfg)?;
    let opts = FdOptions { stride, ..FdOptions::default() };
    let mut rows = check_sets(&model.system, &opts)?;
    if model.system.n_dof() <= CHECK_ENERGY_DOFS {
        rows.push(("energy (assembled)".into(), check_energy(&mut model.system, &opts)?));
    }
    Ok(rows)
}
