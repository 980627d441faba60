//! The whole analysis of one configuration: what the paper computes, in one call.
//!
//! The parts: [`modes`](mod@modes) (zero counts with their gaps, linear zero modes, self stresses),
//! [`shear`] (G and p), [`second_order`] (the test of Eq. 5 with its certificate or witness),
//! [`classify`] (the energetic case and energetic rigidity), [`spectrum`] (densities of states).
//! [`analyze`] runs them by one of two [`Method`]s: dense eigendecompositions of every matrix,
//! or sparse factorisations only ([`sparse`]), for systems too large for a dense matrix. Both
//! give one [`Analysis`]; what a method does not compute is `None` there.
//!
//! Both count N0 and N_s from the spectrum of the smaller Gram matrix (R^T R or R R^T, which
//! share their nonzero eigenvalues), all of it (dense) or its lowest eigenvalues (sparse), so
//! that Maxwell-Calladine, N_dof - M = N0 - N_s, holds by construction and the two methods
//! count alike.

mod active;
pub mod classify;
mod dense;
pub mod method;
pub mod modes;
pub mod second_order;
pub mod shear;
pub mod sparse;
pub mod spectrum;

use faer::Mat;

pub use method::Method;

use crate::analysis::classify::{CaseInputs, EnergeticCase, EnergeticRigidity};
use crate::analysis::modes::{count_zeros, ModeBases, ModeCounts, ZeroCount};
use crate::analysis::second_order::{SecondOrderOptions, Verdict};
use crate::analysis::shear::ShearModulus;
use crate::constraint::Order;
use crate::error::Result;
use crate::linalg::partial::{Inertia, PartialOptions, PartialSpectrum};
use crate::system::System;

/// Settings of [`analyze`].
#[derive(Debug, Clone, PartialEq)]
pub struct AnalysisOptions {
    /// Dense, sparse, or chosen by size.
    pub method: Method,
    /// The machine's memory in bytes, against which [`Method::Auto`] and [`Method::Dense`] weigh
    /// the dense analysis (`None`: not checked).
    pub memory: Option<f64>,
    /// |lambda| below this is a zero eigenvalue (paper: 1e-10).
    pub zero_tol: f64,
    /// If given, the zero tolerance is this times the largest eigenvalue of R^T R at the state
    /// (|R|_2^2, by power iteration), in place of `zero_tol`: for stiff or heavily duplicated
    /// constraints, whose Gram's rounding (~1e-16 of its scale) reaches an absolute 1e-10. The
    /// analysis records the tolerance it used ([`Analysis::zero_tol`]).
    pub relative_zero_tol: Option<f64>,
    /// A zero count's gap is clear when smallest nonzero / largest zero is at least this.
    pub clear_gap: f64,
    /// max |f_a| below this: unstressed (case 1). The default, 1e-12, lies far above the rounding
    /// of a constraint value (~1e-16 times its terms) and far below any physical prestress,
    /// including a jammed packing at p ~ 1e-8, whose overlaps are ~1e-10.
    pub unstressed_tol: f64,
    /// max |lambda(P)| / max lambda(R^T R) below this: prestress vanishing (case 2A).
    pub vanishing_prestress: f64,
    /// The second-order test's settings.
    pub second_order: SecondOrderOptions,
    /// How many of the lowest nonzero Hessian eigenvalues to report (dense), or of the lowest
    /// Hessian eigenpairs to compute (sparse).
    pub lowest: usize,
    /// Sparse: how many of P's lowest eigenpairs to compute instead of `lowest`, if given. The
    /// energetic case needs only P's lowest eigenvalue, and the number of its negative
    /// eigenvalues comes exactly from an LDL^T inertia count whatever this is; separating the
    /// next ones from P's null space of ~N_dof / 4 dimensions is the costliest stage of a large
    /// analysis (1 keeps it to a few dozen solves).
    pub lowest_prestress: Option<usize>,
    /// Sparse: the eigensolver's settings.
    pub partial: PartialOptions,
    /// Amplitudes eps of the quartic-order probe E(x + eps u), in units of the coordinates.
    pub quartic_steps: Vec<f64>,
    /// Keep the eigenvectors of H (for plots and modes): dense, all of them; sparse, the lowest
    /// eigenpairs computed.
    pub keep_hessian_vectors: bool,
    /// Dense: form a basis of the self stresses even where the analysis itself does not need one.
    pub keep_self_stresses: bool,
}

impl Default for AnalysisOptions {
    fn default() -> Self {
        Self {
            method: Method::Auto,
            memory: None,
            zero_tol: 1e-10,
            relative_zero_tol: None,
            clear_gap: 1e3,
            unstressed_tol: 1e-12,
            vanishing_prestress: 1e-10,
            second_order: SecondOrderOptions::default(),
            lowest: 10,
            lowest_prestress: None,
            partial: PartialOptions::default(),
            quartic_steps: vec![4e-2, 2e-2, 1e-2, 5e-3],
            keep_hessian_vectors: false,
            keep_self_stresses: false,
        }
    }
}

/// How an iterative eigensolver reached the lowest eigenpairs of a matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct SolverStats {
    /// |A x_j - lambda_j x_j| for each pair.
    pub residuals: Vec<f64>,
    /// Krylov blocks or subspace iterations.
    pub iterations: usize,
    /// Solves with the factorisation.
    pub solves: usize,
    /// Whether every residual reached the tolerance.
    pub converged: bool,
    /// The number of eigenvalues below a second shift, counted exactly by the inertia of an
    /// LDL^T factorisation, for an indefinite matrix.
    pub inertia: Option<Inertia>,
}

/// Eigenvalues of one matrix, every one (dense) or the lowest (sparse), with their zero count.
#[derive(Debug, Clone, PartialEq)]
pub struct Spectrum {
    /// Ascending eigenvalues.
    pub values: Vec<f64>,
    /// Whether `values` is the whole spectrum.
    pub complete: bool,
    /// Zero eigenvalues among `values`, and the gap.
    pub zeros: ZeroCount,
    /// Eigenvalues among `values` below -tolerance.
    pub negative: usize,
    /// For the lowest eigenvalues: how the eigensolver found them.
    pub solver: Option<SolverStats>,
}

impl Spectrum {
    /// The whole spectrum `values` (ascending).
    pub fn complete(values: Vec<f64>, tol: f64, clear: f64) -> Self {
        let zeros = count_zeros(&values, tol, clear);
        let negative = values.iter().filter(|v| **v <= -tol).count();
        Self { values, complete: true, zeros, negative, solver: None }
    }

    /// The lowest eigenpairs `p` found by the eigensolver; returns the eigenvectors beside.
    pub fn lowest(p: PartialSpectrum, tol: f64, clear: f64) -> (Self, Mat<f64>) {
        let zeros = count_zeros(&p.values, tol, clear);
        let negative = p.values.iter().filter(|v| **v <= -tol).count();
        let solver = SolverStats {
            residuals: p.residuals,
            iterations: p.iterations,
            solves: p.solves,
            converged: p.converged,
            inertia: p.inertia,
        };
        let s = Self { values: p.values, complete: false, zeros, negative, solver: Some(solver) };
        (s, p.vectors)
    }

    /// Whether the zero and negative counts are the matrix's: the spectrum is complete, or its
    /// largest computed eigenvalue is at least the tolerance (the computed ones are the lowest,
    /// so every eigenvalue below the tolerance is among them), or the zeros were counted by
    /// inertia ([`ZeroCount::bracketed`]; no eigenvalue computed is then below -tolerance, so
    /// none is).
    pub fn counts_known(&self) -> bool {
        self.complete
            || self.zeros.bracketed
            || self.values.last().is_some_and(|v| *v >= self.zeros.tolerance)
    }

    /// Largest |lambda| among `values`.
    pub fn scale(&self) -> f64 {
        self.values.iter().fold(0.0f64, |a, v| a.max(v.abs()))
    }

    /// Zero eigenvalues counted against `rel` times the largest |lambda| instead of the absolute
    /// tolerance. For a matrix whose scale vanishes at a transition (the prestress of a packing
    /// at the jamming point, P ~ pressure), this is the count that does not depend on how close
    /// to the transition the sample was taken. `None` for a partial spectrum, whose largest
    /// |lambda| is not known.
    pub fn zeros_relative(&self, rel: f64, clear: f64) -> Option<ZeroCount> {
        self.complete.then(|| count_zeros(&self.values, rel * self.scale(), clear))
    }

    /// The eigenvalues with |lambda| >= the tolerance (zero modes removed), ascending.
    pub fn nonzero(&self) -> Vec<f64> {
        self.values.iter().copied().filter(|v| v.abs() >= self.zeros.tolerance).collect()
    }
}

/// The second-order test's outcome, mapped back to constraints and dofs.
#[derive(Debug, Clone, PartialEq)]
pub struct SecondOrder {
    /// The verdict.
    pub verdict: Verdict,
    /// Whether it is established exactly rather than left open by a numerical search.
    pub exact: bool,
    /// How it was reached, in words.
    pub note: String,
    /// Dense: the independent forms left after vanishing combinations are dropped.
    pub n_forms: Option<usize>,
    /// Dense: the best lambda_min(sum c_J Q_J) over |c| <= 1 found (relative to the form scale).
    pub best_min_eigenvalue: Option<f64>,
    /// Certificate stress sum_I c_I S_I over the constraints, and lambda_min on the zero modes.
    pub certificate: Option<(Vec<f64>, f64)>,
    /// Witness: a unit nontrivial linear zero mode over the dofs, and its relative residual.
    pub witness: Option<(Vec<f64>, f64)>,
    /// Dense, two or more forms with no positive definite combination: the dual certificate's
    /// bound on lambda_min of every unit combination (relative to the form scale) and its rank
    /// ([`second_order::DualCertificate`]).
    pub dual: Option<(f64, usize)>,
    /// Dense, three or more forms: what the certified homotopy found
    /// ([`second_order::HomotopyEvidence`]).
    pub homotopy: Option<second_order::HomotopyEvidence>,
    /// How the verdict was reached.
    pub method: second_order::Method,
    /// Dense, a certificate and one-sided constraints in the system
    /// ([`crate::ConstraintSet::one_sided`]): the one-sided rows on which the certificate's stress
    /// is negative (a cable asked to push), empty where the stress is proper (>= 0 on all of
    /// them, within 1e-9 of its largest entry).
    pub improper_rows: Option<Vec<usize>>,
    /// Dense, two or more self stresses and the best combination improper: no proper combination
    /// (>= 0 on every one-sided row) has lambda_min above this (relative to the largest form);
    /// where a proper one is positive definite, it is the certificate
    /// ([`second_order::proper`]).
    pub proper_bound: Option<f64>,
    /// Where the witness lives ([`Localisation`]).
    pub witness_localisation: Option<Localisation>,
}

/// How a mode u spreads over the points: with a_p = |u_p|^2 its weight on point p, the
/// participation ratio PR = (sum_p a_p)^2 / (n sum_p a_p^2) over the n points (1 for a mode
/// spread evenly, 1/n for one point), and the fewest points holding half of sum_p a_p.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Localisation {
    /// PR, in [1/n, 1].
    pub participation_ratio: f64,
    /// The fewest points holding half the weight.
    pub points_holding_half: usize,
}

impl Localisation {
    /// The localisation of `u` over the dofs of `system`.
    pub fn of(system: &System, u: &[f64]) -> Result<Self> {
        let mut a: Vec<f64> =
            system.per_point(u)?.iter().map(|p| p.iter().map(|x| x * x).sum()).collect();
        let total: f64 = a.iter().sum();
        let squares: f64 = a.iter().map(|x| x * x).sum();
        let participation_ratio =
            if squares > 0.0 { total * total / (a.len() as f64 * squares) } else { 0.0 };
        a.sort_by(|x, y| y.total_cmp(x));
        let mut held = 0.0;
        let points_holding_half = a
            .iter()
            .position(|x| {
                held += x;
                held >= 0.5 * total
            })
            .map_or(a.len(), |k| k + 1);
        Ok(Self { participation_ratio, points_holding_half })
    }
}

/// One finished stage of an analysis, as the observer of [`analyze_observed`] sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct Stage {
    /// What was computed ("assembly", "N_s", "Hessian", ...).
    pub name: &'static str,
    /// What came out, in words (a count, the solves taken).
    pub detail: String,
    /// Wall-clock seconds.
    pub seconds: f64,
}

/// Everything the analysis found.
#[derive(Debug, Clone)]
pub struct Analysis {
    /// The method that ran: [`Method::Dense`] or [`Method::Sparse`].
    pub method: Method,
    /// E.
    pub energy: f64,
    /// Largest |dE/dx_n|.
    pub max_force: f64,
    /// max |f_a|.
    pub max_residual: f64,
    /// Every f_a.
    pub residuals: Vec<f64>,
    /// N0, N_s, the trivial and nontrivial zero modes.
    pub counts: ModeCounts,
    /// Dense: bases of the zero modes and self stresses.
    pub bases: Option<ModeBases>,
    /// Spectrum of H.
    pub hessian: Spectrum,
    /// Dense: spectrum of R^T R.
    pub gram: Option<Spectrum>,
    /// Spectrum of P.
    pub prestress: Spectrum,
    /// Eigenvectors of H, if kept (columns in the order of `hessian.values` where sparse; every
    /// eigenvalue's, ascending, where dense).
    pub hessian_vectors: Option<Mat<f64>>,
    /// Shear modulus (periodic boxes).
    pub shear: Option<ShearModulus>,
    /// Sparse: G needed the regularisation of a floppy Hessian.
    pub shear_regularised: bool,
    /// Pressure (periodic boxes).
    pub pressure: Option<f64>,
    /// Second-order test.
    pub second_order: SecondOrder,
    /// Energetic case.
    pub case: EnergeticCase,
    /// Inputs of the case, with thresholds.
    pub case_inputs: CaseInputs,
    /// Dense: inertia (positive, zero, negative) of Z^T P Z on the nontrivial linear zero modes.
    pub prestress_inertia: Option<(usize, usize, usize)>,
    /// For N_s = 1 where its basis was formed: whether the self stress has one sign throughout.
    pub self_stress_positive: Option<bool>,
    /// Sparse: that self stress over every constraint, where N_s = 1 and it was formed (the dense
    /// analysis keeps its stresses in `bases`).
    pub self_stress: Option<Vec<f64>>,
    /// Dense: energetic rigidity.
    pub energetic_rigidity: Option<EnergeticRigidity>,
    /// The stages, in order, with their times.
    pub stages: Vec<Stage>,
    /// The inactive constraints (rows): no first or second derivative over the dofs at this
    /// state (all their points pinned, or one-sided and slack); not counted in M or N_s (the
    /// module `analysis::active` states why).
    pub inactive: Vec<usize>,
    /// The zero tolerance used: `zero_tol`, or `relative_zero_tol` times R^T R's largest
    /// eigenvalue.
    pub zero_tol: f64,
}

/// Analyse `system` at its current configuration by `opts.method`. The system is left as it was
/// found.
pub fn analyze(system: &mut System, opts: &AnalysisOptions) -> Result<Analysis> {
    analyze_observed(system, opts, &mut |_| {})
}

/// [`analyze`], telling `observer` each stage as it finishes.
pub fn analyze_observed(
    system: &mut System,
    opts: &AnalysisOptions,
    observer: &mut dyn FnMut(&Stage),
) -> Result<Analysis> {
    let method = opts.method.resolve(system.n_dof(), system.n_constraints(), opts.memory)?;
    let mut clock = Clock::new(observer);
    let ev = system.evaluate(Order::Hessian)?;
    let asm = ev.assemble();
    let active = active::ActiveRows::new(system, &ev);
    clock.lap("assembly", format!("{} constraints", asm.residuals.len()));
    let settled;
    let opts = match opts.relative_zero_tol {
        Some(rel) => {
            let scale = crate::linalg::sparse::largest_magnitude(&asm.gram, 60, opts.partial.seed);
            // A Gram that vanishes (no active constraint) keeps the absolute tolerance.
            let zero_tol = if scale > 0.0 { rel * scale } else { opts.zero_tol };
            settled = AnalysisOptions { zero_tol, ..opts.clone() };
            &settled
        }
        None => opts,
    };
    let mut a = match method {
        Method::Sparse => {
            // The local derivatives are in the assembly now; at 10^6 vertices they are as
            // large as it is.
            drop(ev);
            sparse::analyze_sparse(system, asm, &active, opts, &mut clock)
        }
        _ => dense::analyze_dense(system, &ev, asm, &active, opts, &mut clock),
    }?;
    if let Some((w, _)) = &a.second_order.witness {
        a.second_order.witness_localisation = Some(Localisation::of(system, w)?);
    }
    Ok(a)
}

/// Times the stages and tells the observer.
pub(crate) struct Clock<'a> {
    start: std::time::Instant,
    observer: &'a mut dyn FnMut(&Stage),
    stages: Vec<Stage>,
}

impl<'a> Clock<'a> {
    fn new(observer: &'a mut dyn FnMut(&Stage)) -> Self {
        Self { start: std::time::Instant::now(), observer, stages: Vec::new() }
    }

    /// Record the stage `name` that took `seconds` (run beside others, so not timed by laps);
    /// the next lap starts now.
    pub(crate) fn stage(&mut self, name: &'static str, detail: impl Into<String>, seconds: f64) {
        let stage = Stage { name, detail: detail.into(), seconds };
        (self.observer)(&stage);
        self.stages.push(stage);
        self.start = std::time::Instant::now();
    }

    /// Close the stage `name` that began at the previous lap.
    pub(crate) fn lap(&mut self, name: &'static str, detail: impl Into<String>) {
        let seconds = self.start.elapsed().as_secs_f64();
        self.stage(name, detail, seconds);
    }
}

/// Whether the vector `c` has one sign throughout (entries below 1e-12 of its largest count as
/// zero): for a single self stress, all bars in tension or all in compression.
pub(crate) fn one_signed(c: &[f64]) -> bool {
    let big = c.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let pos = c.iter().filter(|x| **x > 1e-12 * big).count();
    let neg = c.iter().filter(|x| **x < -1e-12 * big).count();
    pos == 0 || neg == 0
}

/// The case's inputs: max |f|, P's lowest eigenvalue and the ratio of the spectral scales of P
/// and R^T R.
pub(crate) fn case_inputs(
    max_residual: f64,
    gram_max: f64,
    p_max: f64,
    prestress_min: f64,
    opts: &AnalysisOptions,
) -> CaseInputs {
    CaseInputs {
        max_residual,
        unstressed_tol: opts.unstressed_tol,
        prestress_ratio: if gram_max > 0.0 { p_max / gram_max } else { 0.0 },
        vanishing_ratio: opts.vanishing_prestress,
        prestress_min,
        zero_tol: opts.zero_tol,
    }
}
