//! The analysis of a large system with sparse factorisations only: no dense matrix of the system's
//! size is ever formed.
//!
//! * N_s and N0: the zero eigenvalues of one Gram matrix, counted from its lowest eigenpairs by
//!   shift-invert subspace iteration ([`crate::linalg::partial`]) with the gap to the first
//!   nonzero one: R R^T (M x M) when M < N_dof, R^T R otherwise, so that the count is of the
//!   side that has few zeros (a floppy network has ~N/2 zero modes and few self stresses, an
//!   overconstrained framework the reverse). The other count follows from Maxwell-Calladine,
//!   N0 - N_s = N_dof - M, which holds exactly as the two share their nonzero eigenvalues.
//! * The lowest k eigenpairs of H and of P (and of R^T R) by the same method.
//! * G by Eq. 1 as b^T H^+ b from a sparse Cholesky factorisation of H with the trivial motions
//!   held ([`crate::analysis::shear::shear_modulus_sparse`]); a floppy H (more zero modes than trivial
//!   motions) is regularised by mu = 1e-12 of its scale, which changes b^T H^+ b by O(mu) since b
//!   lies in the range of H.
//! * The second-order test for N_s <= 1, exactly: no nontrivial zero mode: first-order rigid; no
//!   self stress: not second-order rigid; one self stress S: second-order rigidity is prestress
//!   stability (one-dimensional stress space), i.e. +-Q_S positive definite on ker R modulo the
//!   trivial motions, which by Finsler's lemma holds iff +-Q_S + t R^T R is positive definite
//!   there for some t > 0; at a stressed minimum f = c S and H = R^T R + c Q_S, so t = 1/c and
//!   the lowest nontrivial Hessian eigenvalue decides. Where H has zero eigenvalues beyond the
//!   trivial motions, a nontrivial combination u of their eigenvectors with |R u|^2 below the zero
//!   tolerance (a linear zero mode, as the dense count) and u^T P u = c u^T Q_S u vanishing
//!   relative to P's scale is a mode no self stress detects: not second-order rigid, with u as
//!   the witness. N_s >= 2 is left to the dense test.

use crate::analysis::classify::{energetic_case, CaseInputs, EnergeticCase};
use crate::analysis::modes::{count_zeros, with_zeros, ZeroCount};
use crate::analysis::second_order::Verdict;
use crate::analysis::shear::{pressure, shear_modulus_sparse_regularised, ShearModulus};
use crate::constraint::Order;
use crate::error::Result;
use crate::linalg::cholesky::ShiftedCholesky;
use crate::linalg::eigen::norm_inf;
use crate::linalg::partial::{
    count_lowest_zeros, largest_magnitude, lowest_eigenpairs, lowest_eigenpairs_with,
    sparse_outer_gram, PartialOptions, PartialSpectrum,
};
use crate::system::assembly::Assembly;
use crate::system::System;

/// Settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SparseAnalysisOptions {
    /// |lambda| below this is a zero eigenvalue (as the dense analysis).
    pub zero_tol: f64,
    /// A count's gap is clear when smallest nonzero / largest zero is at least this.
    pub clear_gap: f64,
    /// max |f_a| below this: unstressed.
    pub unstressed_tol: f64,
    /// max |lambda(P)| / max lambda(R^T R) below this: prestress vanishing (case 2A).
    pub vanishing_prestress: f64,
    /// How many of the lowest eigenpairs of H and P to compute.
    pub lowest: usize,
    /// How many of P's lowest eigenpairs to compute instead, if given. The energetic case needs
    /// only P's lowest eigenvalue, and the number of its negative eigenvalues comes exactly from
    /// an LDL^T inertia count whatever this is; separating the next ones from P's null space of
    /// ~N_dof / 4 dimensions is the costliest stage of a large analysis (1 keeps it to a few
    /// dozen solves).
    pub lowest_prestress: Option<usize>,
    /// The eigensolver's settings.
    pub partial: PartialOptions,
    /// Box volume V; `None` for a free boundary.
    pub volume: Option<f64>,
    /// Spatial dimension.
    pub dim: usize,
    /// Name of the shear parameter.
    pub shear_parameter: String,
    /// Name of the dilation parameter.
    pub dilation_parameter: String,
    /// A second-order form value below this, relative to the form's scale, is zero (as the dense
    /// test's `form_tol`).
    pub form_tol: f64,
    /// Print each stage's time and solver statistics to stderr as it finishes.
    pub verbose: bool,
}

impl Default for SparseAnalysisOptions {
    /// The dense analysis's thresholds and names, so that the two paths count alike.
    fn default() -> Self {
        let dense = crate::analysis::AnalysisOptions::default();
        Self {
            zero_tol: dense.zero_tol,
            clear_gap: dense.clear_gap,
            unstressed_tol: dense.unstressed_tol,
            vanishing_prestress: dense.vanishing_prestress,
            lowest: 20,
            lowest_prestress: None,
            partial: PartialOptions::default(),
            volume: dense.volume,
            dim: dense.dim,
            shear_parameter: dense.shear_parameter,
            dilation_parameter: dense.dilation_parameter,
            form_tol: dense.second_order.form_tol,
            verbose: false,
        }
    }
}

/// What the sparse analysis found.
#[derive(Debug, Clone)]
pub struct SparseAnalysis {
    /// N_dof.
    pub n_dof: usize,
    /// M.
    pub n_constraints: usize,
    /// E.
    pub energy: f64,
    /// max |dE/dx|.
    pub max_force: f64,
    /// max |f_a|.
    pub max_residual: f64,
    /// N_s, counted with its gap.
    pub self_stress: ZeroCount,
    /// N0 = N_dof - M + N_s.
    pub n0: usize,
    /// Rank of the trivial motions.
    pub trivial: usize,
    /// The lowest eigenpairs of H.
    pub hessian: PartialSpectrum,
    /// Zero eigenvalues among them.
    pub hessian_zeros: usize,
    /// Negative eigenvalues among them.
    pub hessian_negative: usize,
    /// The lowest eigenpairs of P.
    pub prestress: PartialSpectrum,
    /// G, if the system has a shear parameter and a volume.
    pub shear: Option<ShearModulus>,
    /// Whether G needed the regularisation of a floppy Hessian.
    pub shear_regularised: bool,
    /// Pressure, if the system has a dilation parameter and a volume.
    pub pressure: Option<f64>,
    /// The energetic case, from max |f|, P's lowest eigenvalue and the ratio of the spectral
    /// scales of P and R^T R (largest |eigenvalue| of each by power iteration).
    pub case: EnergeticCase,
    /// The second-order verdict.
    pub verdict: Verdict,
    /// Whether the verdict is established exactly.
    pub exact: bool,
    /// How it was reached.
    pub note: String,
    /// For `not-second-order-rigid` found from the Hessian's zero eigenvectors: a unit nontrivial
    /// linear zero mode over the dofs that no self stress detects, and |u^T Q_S u| relative to the
    /// form's scale.
    pub witness: Option<(Vec<f64>, f64)>,
    /// Wall-clock seconds of each stage.
    pub timings: SparseTimings,
}

/// Wall-clock seconds of the stages of [`analyze_sparse`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SparseTimings {
    /// Evaluating the constraints and assembling R, R^T R, P, H.
    pub assembly: f64,
    /// R R^T and the count of its zero eigenvalues (N_s).
    pub self_stress: f64,
    /// The lowest eigenpairs of H.
    pub hessian: f64,
    /// The lowest eigenpairs of P.
    pub prestress: f64,
    /// G (and the pressure).
    pub shear: f64,
    /// The spectral scales of P and R^T R (power iteration).
    pub scales: f64,
}

/// Dofs to hold so that the trivial motions are removed: for each trivial motion, the dof where
/// it is largest after the earlier ones are projected out (a pivoted Gram-Schmidt).
pub fn ground_dofs(trivial: &[Vec<f64>]) -> Vec<usize> {
    let mut basis: Vec<Vec<f64>> = Vec::new();
    let mut ground = Vec::new();
    for t in trivial {
        let mut v = t.clone();
        for b in &basis {
            let c: f64 = v.iter().zip(b).map(|(x, y)| x * y).sum();
            for (x, y) in v.iter_mut().zip(b) {
                *x -= c * y;
            }
        }
        let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if n < 1e-8 {
            continue;
        }
        v.iter_mut().for_each(|x| *x /= n);
        let d = (0..v.len())
            .filter(|d| !ground.contains(d))
            .max_by(|&a, &b| v[a].abs().total_cmp(&v[b].abs()));
        if let Some(d) = d {
            ground.push(d);
        }
        basis.push(v);
    }
    ground
}

/// Analyse `system` at its current configuration with sparse factorisations only.
pub fn analyze_sparse(system: &System, opts: &SparseAnalysisOptions) -> Result<SparseAnalysis> {
    let mut timings = SparseTimings::default();
    let mut clock = std::time::Instant::now();
    let verbose = opts.verbose;
    let mut lap = move |stage: &str| {
        let t = clock.elapsed().as_secs_f64();
        clock = std::time::Instant::now();
        if verbose {
            eprintln!("sparse analysis: {stage} in {t:.2} s");
        }
        t
    };
    let ev = system.evaluate(Order::Hessian)?;
    let asm = ev.assemble(system);
    timings.assembly = lap("assembly");
    let (n, m) = (asm.gradient.len(), asm.residuals.len());
    let tol = opts.zero_tol;
    let trivial = system.trivial_motions();

    let (self_stress, stresses, counted) = count_self_stresses(&asm, tol, opts)?;
    timings.self_stress = lap(&format!("N_s = {} ({counted})", self_stress.count));
    let n_s = self_stress.count;
    let n0 = (n + n_s).saturating_sub(m);
    let ground = ground_dofs(trivial);
    let n_trivial = ground.len();

    let mut hessian_chol = ShiftedCholesky::new(&asm.hessian, None)?;
    let hessian = lowest_eigenpairs_with(
        &asm.hessian,
        opts.lowest.max(n_trivial + 1),
        &opts.partial,
        Some(&mut hessian_chol),
    )?;
    let hessian_zeros = hessian.values.iter().filter(|v| v.abs() < tol).count();
    let hessian_negative = hessian.values.iter().filter(|v| **v <= -tol).count();
    timings.hessian = lap(&format!(
        "lowest {} Hessian eigenvalues ({} solves)",
        hessian.values.len(),
        hessian.solves
    ));
    // P = sum f d2f is assembled on the pattern of H (each constraint's stencil block), so H's
    // ordering and symbolic analysis serve it: no second ordering. (ShiftedCholesky::new compares
    // the patterns and orders afresh where they differ.)
    let mut prestress_chol = ShiftedCholesky::new(&asm.prestress, Some(hessian_chol))?;
    let prestress = lowest_eigenpairs_with(
        &asm.prestress,
        opts.lowest_prestress.unwrap_or(opts.lowest).max(1),
        &opts.partial,
        Some(&mut prestress_chol),
    )?;
    // Kept for G's factorisations, and freed after them either way (its factor storage is the
    // size of a factor).
    let mut pattern_chol = Some(prestress_chol);
    timings.prestress = lap(&format!(
        "lowest {} prestress eigenvalues ({} solves)",
        prestress.values.len(),
        prestress.solves
    ));

    let (shear, shear_regularised) =
        match (system.parameter_index(&opts.shear_parameter), opts.volume) {
            (Some(g), Some(v)) => {
                // The held H is on H's pattern too (P's factorisation lends the symbolic analysis),
                // and H's zero eigenvalues beyond the trivial motions say that it is floppy.
                let floppy = hessian_zeros > n_trivial;
                let (s, regularised) = shear_modulus_sparse_regularised(
                    &asm,
                    g,
                    v,
                    &ground,
                    SHEAR_REGULARISATION,
                    pattern_chol.take(),
                    floppy,
                )?;
                (Some(s), regularised)
            }
            _ => (None, false),
        };
    drop(pattern_chol);
    let pressure = match (system.parameter_index(&opts.dilation_parameter), opts.volume) {
        (Some(d), Some(v)) => Some(pressure(&asm, d, v, opts.dim)),
        _ => None,
    };

    timings.shear = lap("G");
    let max_residual = norm_inf(&asm.residuals);
    let gram_max = largest_magnitude(&asm.gram, 60, opts.partial.seed);
    let p_max = largest_magnitude(&asm.prestress, 60, opts.partial.seed);
    timings.scales = lap("spectral scales");
    let case = energetic_case(&CaseInputs {
        max_residual,
        unstressed_tol: opts.unstressed_tol,
        prestress_ratio: if gram_max > 0.0 { p_max / gram_max } else { 0.0 },
        vanishing_ratio: opts.vanishing_prestress,
        prestress_min: prestress.values.first().copied().unwrap_or(0.0),
        zero_tol: tol,
    });
    let nontrivial = n0.saturating_sub(n_trivial);
    let mut witness = None;
    let (verdict, exact, note) = if nontrivial == 0 {
        (Verdict::FirstOrderRigid, true, "no nontrivial linear zero mode".to_string())
    } else if n_s == 0 {
        (
            Verdict::NotSecondOrderRigid,
            true,
            "no state of self stress: every nontrivial linear zero mode extends to second order"
                .to_string(),
        )
    } else if n_s == 1 && max_residual > opts.unstressed_tol {
        // f = c S at a stressed minimum (R^T f = grad E = 0): H = R^T R + c Q_S.
        let stresses = match stresses {
            Some(spec) => spec,
            None => lowest_eigenpairs(&sparse_outer_gram(&asm.rigidity)?, 1, &opts.partial)?,
        };
        let s: Vec<f64> = (0..m).map(|a| stresses.vectors[(a, 0)]).collect();
        let c: f64 = s.iter().zip(&asm.residuals).map(|(x, y)| x * y).sum();
        let parallel =
            asm.residuals.iter().zip(&s).map(|(f, x)| (f - c * x).abs()).fold(0.0f64, f64::max)
                <= 1e-6 * max_residual;
        let first_nontrivial = hessian.values.get(n_trivial).copied();
        let undetected = if parallel && hessian_negative == 0 && hessian_zeros > n_trivial {
            undetected_mode(&asm, &hessian, trivial, tol, p_max, opts.form_tol)?
        } else {
            None
        };
        match first_nontrivial {
            _ if undetected.is_some() => {
                let (u, r2, q) = undetected.expect("checked");
                witness = Some((u, q));
                (
                    Verdict::NotSecondOrderRigid,
                    true,
                    format!("one self stress; a nontrivial linear zero mode u from the Hessian's {hessian_zeros} zero eigenvalues (|R u|^2 = {r2:.1e}) has u^T Q_S u = 0 to {q:.1e} of the scale of P: no self stress detects it (witness)"),
                )
            }
            Some(l) if parallel && hessian_negative == 0 && hessian_zeros == n_trivial && l >= tol => (
                Verdict::PrestressStable,
                true,
                format!("one self stress, carried by the constraints (f = {c:.3e} S); H = R^T R + c Q_S is positive definite modulo the {n_trivial} trivial motions (lowest nontrivial eigenvalue {l:.3e}): Finsler's lemma with t = 1/c"),
            ),
            _ => (
                Verdict::Undetermined,
                false,
                format!(
                    "one self stress, but H is not positive definite modulo the trivial motions ({} zero, {} negative among the lowest {}) or f is not parallel to it: use the dense test",
                    hessian_zeros,
                    hessian_negative,
                    hessian.values.len()
                ),
            ),
        }
    } else {
        (Verdict::Undetermined, false, format!("{n_s} self stresses{}: the sparse test decides N_s <= 1 at a stressed state; use the dense test", if max_residual <= opts.unstressed_tol { ", unstressed" } else { "" }))
    };
    Ok(SparseAnalysis {
        n_dof: n,
        n_constraints: m,
        energy: asm.energy,
        max_force: asm.max_force(),
        max_residual,
        self_stress,
        n0,
        trivial: n_trivial,
        hessian,
        hessian_zeros,
        hessian_negative,
        prestress,
        shear,
        shear_regularised,
        pressure,
        case,
        verdict,
        exact,
        note,
        witness,
        timings,
    })
}

/// A unit nontrivial linear zero mode that the one self stress does not detect, among the
/// Hessian's zero eigenvectors (|lambda| < `tol`) with the trivial motions projected out: |R u|^2 <
/// `tol` and |u^T P u| <= `form_tol` times P's scale `p_max`. At a stressed minimum f = c S, so
/// u^T Q_S u = u^T P u / c, and relative to Q_S's scale (p_max / |c|) it is |u^T P u| / p_max.
/// Returns (u, |R u|^2, |u^T P u| / p_max) for the candidate with the smallest form value.
fn undetected_mode(
    asm: &crate::system::assembly::Assembly,
    hessian: &PartialSpectrum,
    trivial: &[Vec<f64>],
    tol: f64,
    p_max: f64,
    form_tol: f64,
) -> Result<Option<(Vec<f64>, f64, f64)>> {
    let n = asm.gradient.len();
    let zeros: Vec<usize> =
        (0..hessian.values.len()).filter(|&j| hessian.values[j].abs() < tol).collect();
    let hz = faer::Mat::from_fn(n, zeros.len(), |i, j| hessian.vectors[(i, zeros[j])]);
    let t = crate::linalg::eigen::orthonormal_basis(
        crate::linalg::eigen::from_columns(n, trivial).as_ref(),
        1e-8,
    )?;
    let u = crate::analysis::modes::project_out(hz.as_ref(), t.as_ref())?;
    let ru = crate::linalg::eigen::sparse_times_dense(&asm.rigidity, u.as_ref());
    let pu = crate::linalg::eigen::sparse_times_dense(&asm.prestress, u.as_ref());
    let mut best: Option<(usize, f64, f64)> = None;
    for j in 0..u.ncols() {
        let r2: f64 = (0..ru.nrows()).map(|a| ru[(a, j)].powi(2)).sum();
        let q = (0..n).map(|i| u[(i, j)] * pu[(i, j)]).sum::<f64>().abs()
            / p_max.max(f64::MIN_POSITIVE);
        if r2 < tol && q <= form_tol && best.is_none_or(|(_, _, b)| q < b) {
            best = Some((j, r2, q));
        }
    }
    Ok(best.map(|(j, r2, q)| ((0..n).map(|i| u[(i, j)]).collect(), r2, q)))
}

/// The shift, relative to max_j |H_jj|, that makes a floppy H's held part factorisable for G.
const SHEAR_REGULARISATION: f64 = 1e-12;

/// N_s with its gap, counted on whichever Gram matrix has fewer zero eigenvalues to find:
/// R R^T (M x M) when M < N_dof, where N_s is usually small and N0 >= N_dof - M is large; R^T R
/// (N_dof x N_dof) otherwise, where N_s >= M - N_dof is large and N0 small. The two share their
/// nonzero eigenvalues, so N_s = N0 + M - N_dof with the same gap. Returns R R^T's lowest
/// eigenpairs when they were computed (the single stress of the second-order test), and what
/// was counted, for the progress line.
fn count_self_stresses(
    asm: &Assembly,
    tol: f64,
    opts: &SparseAnalysisOptions,
) -> Result<(ZeroCount, Option<PartialSpectrum>, String)> {
    let (n, m) = (asm.gradient.len(), asm.residuals.len());
    if m < n {
        let rrt = sparse_outer_gram(&asm.rigidity)?;
        let (count, spec) = count_lowest_zeros(&rrt, 4, tol, opts.clear_gap, &opts.partial)?;
        let what = format!("R R^T, {} solves", spec.solves);
        return Ok((count, Some(spec), what));
    }
    let (n0, spec) = count_lowest_zeros(&asm.gram, 4, tol, opts.clear_gap, &opts.partial)?;
    // The lowest eigenvalues of R R^T: R^T R's, after M - N_dof exact zeros.
    let count = count_zeros(&with_zeros(&spec.values, m - n), tol, opts.clear_gap);
    let what = format!("R^T R: N0 = {}, {} solves", n0.count, spec.solves);
    Ok((count, None, what))
}
