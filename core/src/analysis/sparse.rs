//! The analysis of a large system with sparse factorisations only: no dense matrix of the system's
//! size is ever formed.
//!
//! * N_s and N0: the zero eigenvalues of one Gram matrix, counted from its lowest eigenpairs by
//!   shift-invert subspace iteration ([`crate::linalg::partial`]) with the gap to the first
//!   nonzero one: R R^T (M x M) when M < N_dof, R^T R otherwise, so that the count is of the
//!   side that has few zeros (a floppy network has ~N/2 zero modes and few self stresses, an
//!   overconstrained framework the reverse). The other count follows from Maxwell-Calladine,
//!   N0 - N_s = N_dof - M, which holds exactly as the two share their nonzero eigenvalues.
//!   Where even that side has more than 64 zeros (many floppy parts beside many overconstrained
//!   ones), they are counted by the inertia of LDL^T factorisations at shifts a decade apart
//!   ([`crate::analysis::modes::count_zeros_by_inertia`]), without eigenvectors.
//! * The lowest k eigenpairs of H and of P (and of R^T R) by the same method. The zero-mode
//!   count and these two spectra are independent: where their three factorisations together
//!   take less than 1/64 of the machine's memory they run concurrently (rayon), each with its own
//!   numeric factor; above that, one after the other, P's factorisation taking H's storage.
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

use faer::sparse::SparseColMat;
use faer::Mat;

use crate::analysis::active::ActiveRows;
use crate::analysis::classify::energetic_case;
use crate::analysis::modes::{check_trivial_motions, count_zeros_by_inertia, ModeCounts};
use crate::analysis::second_order::{Method as How, Verdict};
use crate::analysis::shear::{pressure, shear_modulus_sparse_regularised};
use crate::analysis::{
    case_inputs, one_signed, Analysis, AnalysisOptions, Clock, Method, SecondOrder, Spectrum,
};
use crate::error::Result;
use crate::linalg::cholesky::ShiftedCholesky;
use crate::linalg::eigen::{from_columns, norm_inf, orthonormal_basis, sparse_times_dense};
use crate::linalg::partial::{
    count_lowest_zeros, count_lowest_zeros_upto, lowest_eigenpairs, lowest_eigenpairs_with,
    PartialSpectrum,
};
use crate::linalg::sparse::{largest_magnitude, sparse_outer_gram};
use crate::system::assembly::Assembly;
use crate::system::System;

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

/// Analyse `system` at its current configuration, assembled in `asm`, with sparse
/// factorisations only.
pub(super) fn analyze_sparse(
    system: &System,
    asm: Assembly,
    active: &ActiveRows,
    opts: &AnalysisOptions,
    clock: &mut Clock<'_>,
) -> Result<Analysis> {
    let trivial = system.trivial_motions();
    let undeclared = check_trivial_motions(&asm.rigidity, system)?;
    let restricted = active.restrict(&asm.rigidity);
    let r = restricted.as_ref().unwrap_or(&asm.rigidity);
    let ground = ground_dofs(trivial);
    let first = first_stages(r, &asm, ground.len(), opts)?;
    let FirstStages { mut counts, stresses, hessian, h_vectors, prestress, .. } = first;
    counts.undeclared_rigid = undeclared;
    counts.trivial = ground.len();
    counts.nontrivial = counts.rigidity.count.saturating_sub(ground.len());
    let (n_s, n0) = (counts.self_stress.count, counts.rigidity.count);
    let beside = if first.concurrent { "; H's and P's spectra alongside" } else { "" };
    let detail = format!("N_s = {n_s}, N0 = {n0} ({}){beside}", first.counted);
    clock.stage("zero modes", detail, first.seconds[0]);
    clock.stage("Hessian", lowest_detail(&hessian), first.seconds[1]);
    clock.stage("prestress", lowest_detail(&prestress), first.seconds[2]);
    let prestress_chol = first.prestress_chol;

    // The held H is on H's pattern too (P's factorisation lends the symbolic analysis), and H's
    // zero eigenvalues beyond the trivial motions say that it is floppy; the factorisation is
    // freed after G either way (its storage is the size of a factor).
    let floppy = hessian.zeros.count > ground.len();
    let (shear, shear_regularised) = match (system.shear_parameter(), system.volume()) {
        (Some(g), Some(v)) => {
            let (s, r) = shear_modulus_sparse_regularised(
                &asm,
                g,
                v,
                &ground,
                SHEAR_REGULARISATION,
                Some(prestress_chol),
                floppy,
            )?;
            (Some(s), r)
        }
        _ => (None, false),
    };
    let pressure = match (system.dilation_parameter(), system.volume()) {
        (Some(d), Some(v)) => Some(pressure(&asm, d, v, system.point_dim())),
        _ => None,
    };
    clock.lap("G", "");

    let max_residual = norm_inf(&asm.residuals);
    let gram_max = largest_magnitude(&asm.gram, 60, opts.partial.seed);
    let p_max = largest_magnitude(&asm.prestress, 60, opts.partial.seed);
    clock.lap("spectral scales", "");
    let p_min = prestress.values.first().copied().unwrap_or(0.0);
    let case_inputs = case_inputs(max_residual, gram_max, p_max, p_min, opts);
    let case = energetic_case(&case_inputs);
    let stress = match (counts.self_stress.count, stresses) {
        (1, Some(spec)) => Some(active.expand_vector(&first_vector(&spec))),
        (1, None) if counts.nontrivial > 0 && max_residual > opts.unstressed_tol => {
            let rrt = sparse_outer_gram(r)?;
            let spec = lowest_eigenpairs(&rrt, 1, &opts.partial)?;
            Some(active.expand_vector(&first_vector(&spec)))
        }
        _ => None,
    };
    drop(restricted);
    let found = Found { counts: &counts, hessian: &hessian, h_vectors: &h_vectors, p_max };
    let second_order = second_order(&asm, trivial, found, stress.as_deref(), opts)?;
    clock.lap("second order", second_order.verdict.as_str());
    Ok(Analysis {
        method: Method::Sparse,
        energy: asm.energy,
        max_force: asm.max_force(),
        max_residual,
        residuals: asm.residuals,
        self_stress_positive: stress.as_deref().map(one_signed),
        self_stress: stress,
        counts,
        bases: None,
        hessian,
        gram: None,
        prestress,
        hessian_vectors: opts.keep_hessian_vectors.then_some(h_vectors),
        shear,
        shear_regularised,
        pressure,
        second_order,
        case,
        case_inputs,
        prestress_inertia: None,
        energetic_rigidity: None,
        stages: std::mem::take(&mut clock.stages),
        inactive: active.inactive.clone(),
        zero_tol: opts.zero_tol,
    })
}

/// `f`'s result and the seconds it took.
fn timed<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let start = std::time::Instant::now();
    let out = f();
    (out, start.elapsed().as_secs_f64())
}

/// The three factorisations of the first stages (the smaller Gram matrix's, H's and P's) are
/// held at once, and the stages run concurrently, when together they take less than this
/// fraction of the machine's memory; otherwise they run one after the other and P's
/// factorisation takes H's storage.
const CONCURRENT_MEMORY_FRACTION: f64 = 1.0 / 64.0;

/// H's lowest eigenpairs, with its zeros counted whole by inertia where every one computed is a
/// zero (unstressed pockets of a large network).
fn hessian_lowest(
    asm: &Assembly,
    k: usize,
    opts: &AnalysisOptions,
    chol: &mut ShiftedCholesky,
) -> Result<(Spectrum, Mat<f64>)> {
    let h = lowest_eigenpairs_with(&asm.hessian, k, &opts.partial, Some(chol))?;
    let (mut hessian, h_vectors) = Spectrum::lowest(h, opts.zero_tol, opts.clear_gap);
    if !hessian.counts_known() {
        if let Some(z) = count_zeros_by_inertia(&asm.hessian, opts.zero_tol, opts.clear_gap)? {
            hessian.zeros = z;
        }
    }
    Ok((hessian, h_vectors))
}

/// What the three independent first stages give, with the seconds each took.
struct FirstStages {
    counts: ModeCounts,
    /// R R^T's lowest eigenpairs where the counts came from them (a self stress among them).
    stresses: Option<PartialSpectrum>,
    /// How the zeros were counted, for the progress line.
    counted: String,
    hessian: Spectrum,
    h_vectors: Mat<f64>,
    prestress: Spectrum,
    /// Seconds of the zero modes, H's and P's spectra.
    seconds: [f64; 3],
    concurrent: bool,
    /// P's factorisation, for G (its symbolic analysis is H's).
    prestress_chol: ShiftedCholesky,
}

/// The zero-mode counts, H's lowest eigenpairs and P's: concurrently (rayon) where the factors
/// are small beside the machine's memory, one after the other otherwise. P is assembled on the
/// pattern of H (each constraint's stencil block), so H's ordering and symbolic analysis serve
/// it either way.
fn first_stages(
    r: &SparseColMat<usize, f64>,
    asm: &Assembly,
    trivial: usize,
    opts: &AnalysisOptions,
) -> Result<FirstStages> {
    let mut hessian_chol = ShiftedCholesky::new(&asm.hessian, None)?;
    let kh = opts.lowest.max(trivial + 1);
    let kp = opts.lowest_prestress.unwrap_or(opts.lowest).max(1);
    let bytes = 3.0 * 8.0 * hessian_chol.factor_len() as f64;
    // The machine's memory, where the options do not give it.
    let memory = opts.memory.or_else(crate::analysis::method::machine_memory);
    let concurrent = rayon::current_num_threads() > 1
        && memory.is_some_and(|m| bytes < CONCURRENT_MEMORY_FRACTION * m);
    let prestress = |chol: &mut ShiftedCholesky| {
        let p = lowest_eigenpairs_with(&asm.prestress, kp, &opts.partial, Some(chol))?;
        Ok(Spectrum::lowest(p, opts.zero_tol, opts.clear_gap))
    };
    let (modes, h, p, prestress_chol) = if concurrent {
        let mut prestress_chol = hessian_chol.sharing(&asm.prestress)?;
        let (modes, (h, p)) = rayon::join(
            || timed(|| count_modes(r, &asm.gram, opts)),
            || {
                rayon::join(
                    || timed(|| hessian_lowest(asm, kh, opts, &mut hessian_chol)),
                    || timed(|| prestress(&mut prestress_chol)),
                )
            },
        );
        (modes, h, p, prestress_chol)
    } else {
        let modes = timed(|| count_modes(r, &asm.gram, opts));
        let h = timed(|| hessian_lowest(asm, kh, opts, &mut hessian_chol));
        let mut prestress_chol = ShiftedCholesky::new(&asm.prestress, Some(hessian_chol))?;
        let p = timed(|| prestress(&mut prestress_chol));
        (modes, h, p, prestress_chol)
    };
    let ((counts, stresses, counted), (hessian, h_vectors), (prestress, _)) =
        (modes.0?, h.0?, p.0?);
    Ok(FirstStages {
        counts,
        stresses,
        counted,
        hessian,
        h_vectors,
        prestress,
        seconds: [modes.1, h.1, p.1],
        concurrent,
        prestress_chol,
    })
}

/// The eigensolver's work on a partial spectrum, for the progress line.
fn lowest_detail(s: &Spectrum) -> String {
    let solves = s.solver.as_ref().map_or(0, |x| x.solves);
    format!("lowest {} eigenvalues, {solves} solves", s.values.len())
}

/// The first eigenvector of `spec`.
fn first_vector(spec: &PartialSpectrum) -> Vec<f64> {
    (0..spec.vectors.nrows()).map(|a| spec.vectors[(a, 0)]).collect()
}

/// What the sparse second-order test reads of the rest of the analysis.
struct Found<'a> {
    counts: &'a ModeCounts,
    hessian: &'a Spectrum,
    h_vectors: &'a Mat<f64>,
    p_max: f64,
}

/// The second-order test for N_s <= 1 (see the module documentation); `stress` is the unit
/// self stress when N_s = 1 and the state is stressed.
fn second_order(
    asm: &Assembly,
    trivial: &[Vec<f64>],
    found: Found<'_>,
    stress: Option<&[f64]>,
    opts: &AnalysisOptions,
) -> Result<SecondOrder> {
    let Found { counts, hessian, h_vectors, p_max } = found;
    let (tol, n_trivial, n_s) = (opts.zero_tol, counts.trivial, counts.self_stress.count);
    let max_residual = norm_inf(&asm.residuals);
    let decided = |verdict, method, exact, note: String, witness| SecondOrder {
        verdict,
        exact,
        note,
        n_forms: None,
        best_min_eigenvalue: None,
        certificate: None,
        witness,
        dual: None,
        homotopy: None,
        method,
        improper_rows: None,
        proper_bound: None,
        witness_localisation: None,
    };
    if counts.nontrivial == 0 {
        let note = "no nontrivial linear zero mode".to_string();
        return Ok(decided(Verdict::FirstOrderRigid, How::NoZeroModes, true, note, None));
    }
    if n_s == 0 {
        let note =
            "no state of self stress: every nontrivial linear zero mode extends to second order";
        return Ok(decided(Verdict::NotSecondOrderRigid, How::NoForms, true, note.into(), None));
    }
    let Some(s) = stress.filter(|_| n_s == 1 && max_residual > opts.unstressed_tol) else {
        let unstressed = if max_residual <= opts.unstressed_tol { ", unstressed" } else { "" };
        let note = format!("{n_s} self stresses{unstressed}: the sparse test decides N_s <= 1 at a stressed state; use the dense test");
        return Ok(decided(Verdict::Undetermined, How::NotAttempted, false, note, None));
    };
    // f = c S at a stressed minimum (R^T f = grad E = 0): H = R^T R + c Q_S.
    let c: f64 = s.iter().zip(&asm.residuals).map(|(x, y)| x * y).sum();
    let parallel =
        asm.residuals.iter().zip(s).map(|(f, x)| (f - c * x).abs()).fold(0.0f64, f64::max)
            <= 1e-6 * max_residual;
    let (zeros, negative) = (hessian.zeros.count, hessian.negative);
    if parallel && negative == 0 && zeros > n_trivial {
        let form_tol = opts.second_order.form_tol;
        let undetected = undetected_mode(asm, hessian, h_vectors, trivial, tol, p_max, form_tol)?;
        if let Some((u, r2, q)) = undetected {
            let note = format!("one self stress; a nontrivial linear zero mode u from the Hessian's {zeros} zero eigenvalues (|R u|^2 = {r2:.1e}) has u^T Q_S u = 0 to {q:.1e} of the scale of P: no self stress detects it (witness)");
            let witness = Some((u, q));
            return Ok(decided(
                Verdict::NotSecondOrderRigid,
                How::HessianZeroMode,
                true,
                note,
                witness,
            ));
        }
    }
    match hessian.values.get(n_trivial).copied() {
        Some(l) if parallel && negative == 0 && zeros == n_trivial && l >= tol => {
            let note = format!("one self stress, carried by the constraints (f = {c:.3e} S); H = R^T R + c Q_S is positive definite modulo the {n_trivial} trivial motions (lowest nontrivial eigenvalue {l:.3e}): Finsler's lemma with t = 1/c");
            Ok(decided(Verdict::PrestressStable, How::Finsler, true, note, None))
        }
        _ => {
            let note = format!(
                "one self stress, but H is not positive definite modulo the trivial motions ({zeros} zero, {negative} negative among the lowest {}) or f is not parallel to it: use the dense test",
                hessian.values.len()
            );
            Ok(decided(Verdict::Undetermined, How::NotAttempted, false, note, None))
        }
    }
}

/// A unit nontrivial linear zero mode that the one self stress does not detect, among the
/// Hessian's zero eigenvectors (|lambda| < `tol`) with the trivial motions projected out: |R u|^2 <
/// `tol` and |u^T P u| <= `form_tol` times P's scale `p_max`. At a stressed minimum f = c S, so
/// u^T Q_S u = u^T P u / c, and relative to Q_S's scale (p_max / |c|) it is |u^T P u| / p_max.
/// Returns (u, |R u|^2, |u^T P u| / p_max) for the candidate with the smallest form value.
fn undetected_mode(
    asm: &Assembly,
    hessian: &Spectrum,
    vectors: &Mat<f64>,
    trivial: &[Vec<f64>],
    tol: f64,
    p_max: f64,
    form_tol: f64,
) -> Result<Option<(Vec<f64>, f64, f64)>> {
    let n = asm.gradient.len();
    let zeros: Vec<usize> =
        (0..hessian.values.len()).filter(|&j| hessian.values[j].abs() < tol).collect();
    let hz = Mat::from_fn(n, zeros.len(), |i, j| vectors[(i, zeros[j])]);
    let t = orthonormal_basis(from_columns(n, trivial).as_ref(), 1e-8)?;
    let u = crate::analysis::modes::project_out(hz.as_ref(), t.as_ref())?;
    let ru = sparse_times_dense(&asm.rigidity, u.as_ref());
    let pu = sparse_times_dense(&asm.prestress, u.as_ref());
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

/// N0 and N_s with their gaps, counted on whichever Gram matrix has fewer zero eigenvalues to
/// find: R R^T (M x M) when M < N_dof, where N_s is usually small and N0 >= N_dof - M is large;
/// R^T R (N_dof x N_dof) otherwise, where N_s >= M - N_dof is large and N0 small. The two share
/// their nonzero eigenvalues, so the other count is the same spectrum with |M - N_dof| exact
/// zeros added ([`ModeCounts::from_smaller_gram`]). Where even the smaller side has more than
/// [`EIGEN_COUNT_LIMIT`] zeros (N0 and N_s both large: many floppy parts and many
/// overconstrained ones), they are counted by inertia instead, without eigenvectors
/// ([`count_zeros_by_inertia`]). Returns R R^T's lowest eigenpairs when they were computed (the
/// single stress of the second-order test), and what was counted, for the progress line.
fn count_modes(
    rigidity: &SparseColMat<usize, f64>,
    gram: &SparseColMat<usize, f64>,
    opts: &AnalysisOptions,
) -> Result<(ModeCounts, Option<PartialSpectrum>, String)> {
    let (n, m) = (rigidity.ncols(), rigidity.nrows());
    let (tol, clear) = (opts.zero_tol, opts.clear_gap);
    let rrt = if m < n { Some(sparse_outer_gram(rigidity)?) } else { None };
    let (smaller, side) = match &rrt {
        Some(rrt) => (rrt, "R R^T"),
        None => (gram, "R^T R"),
    };
    let from_pairs = |spec: PartialSpectrum| {
        let counts = ModeCounts::from_smaller_gram(&spec.values, n, m, tol, clear);
        let what = format!("{side}, {} solves", spec.solves);
        (counts, rrt.is_some().then_some(spec), what)
    };
    let found = count_lowest_zeros_upto(smaller, 4, EIGEN_COUNT_LIMIT, tol, clear, &opts.partial)?;
    if let Some((_, spec)) = found {
        return Ok(from_pairs(spec));
    }
    let Some(z) = count_zeros_by_inertia(smaller, tol, clear)? else {
        // No shift gave pivots to trust: the eigenpairs, however many.
        let (_, spec) =
            count_lowest_zeros(smaller, 2 * EIGEN_COUNT_LIMIT, tol, clear, &opts.partial)?;
        return Ok(from_pairs(spec));
    };
    Ok((ModeCounts::from_smaller_count(z, n, m), None, format!("{side}, by inertia")))
}

/// The most zero eigenvalues counted from eigenpairs; more are counted by inertia.
const EIGEN_COUNT_LIMIT: usize = 64;
