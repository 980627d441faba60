//! The lowest eigenpairs of a large sparse symmetric matrix, without a dense eigendecomposition.
//!
//! Both methods work with the shift-inverted operator T = (A - sigma I)^-1, sigma below the lowest
//! eigenvalue, so that A - sigma I is positive definite and is factorised once by a sparse
//! Cholesky factorisation; the lowest eigenvalues lambda of A are the largest nu = 1/(lambda -
//! sigma) of T.
//!
//! * [`PartialMethod::Lanczos`]: block Lanczos on T with full reorthogonalisation
//!   and locking. A block of p vectors generates the Krylov space span{X, T X, T^2 X, ...}; the
//!   Ritz pairs of T on it converge to the largest nu at a rate set by the relative gaps of the
//!   inverted spectrum, far faster than subspace iteration when the low spectrum of A is dense (a
//!   network's phonons: lambda_j ~ j lambda_1). Converged pairs are locked (every later vector is
//!   kept orthogonal to them) and the iteration restarts from the unconverged Ritz vectors; a pair
//!   is locked only after its residual |A x - lambda x| is computed with A itself. A block of p
//!   vectors sees at most p copies of a repeated eigenvalue per cycle, so the result is accepted
//!   only when nothing was missed below the k-th locked pair: by an inertia count (the negative
//!   pivots of an LDL^T factorisation of A - s I just above it, Sylvester's law) equal to the
//!   number locked below s, or, where that count cannot be had, when a cycle started orthogonal
//!   to the locked pairs finds nothing below the k-th of them. The count also says how many are
//!   missing, which the next cycle then looks for: the remaining copies of a repeated eigenvalue
//!   (a floppy network's ~N/2 zero modes) are found cycle by cycle.
//! * [`PartialMethod::SubspaceIteration`]: a block of b = k + `extra` orthonormal vectors X is
//!   mapped to T X and re-orthonormalised, and a Rayleigh-Ritz step with A extracts the Ritz pairs.
//!   The component along lambda_j shrinks relative to the (b+1)-th by (lambda_j - sigma) /
//!   (lambda_{b+1} - sigma) per iteration: a few iterations for a cluster of exact zeros of any
//!   multiplicity up to b, many when the spectrum is dense.
//! * [`null_space`]: the whole null space of a positive semidefinite A whose eigenvalues are
//!   already known (how many are zero, and the gap), by inverse subspace iteration at one shift.
//!
//! Each returned pair carries its residual |A x - lambda x|, so the eigenvalues are certified to
//! that accuracy (for a symmetric A some eigenvalue lies within the residual of each Ritz value).
//!
//! An indefinite A with fewer than k eigenvalues below [`SECOND_SHIFT`] times its scale (a
//! prestress matrix: a few negative eigenvalues under a null space of thousands) takes two shifts:
//! the eigenvalues below the second shift, exactly as many as an LDL^T factorisation there has
//! negative pivots, from a shift below them all; then the rest from the second shift, with the
//! first ones deflated.

use faer::sparse::SparseColMat;
use faer::Mat;

use crate::error::{Result, RigidityError};
use crate::linalg::cholesky::{Cholesky, ShiftedCholesky};
use crate::linalg::eigen::{
    eigh, max_abs_diagonal, symmetric_times_dense, symmetric_times_vec, symmetrize,
};
use crate::linalg::ldlt::{Ldlt, ShiftedLdlt};
use crate::linalg::zeros::{count_zeros, ZeroCount};
use crate::random::SplitMix64;

mod block;
mod curvature;
mod lanczos;
mod null_space;
mod shift;
mod subspace;

use block::*;
pub(crate) use curvature::negative_curvature;
use lanczos::*;
pub use null_space::{null_space, NullSpectrum};
use shift::*;
pub use shift::{FIRST_SHIFT, SECOND_SHIFT};
use subspace::*;

/// Which iteration computes the lowest eigenpairs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PartialMethod {
    /// Block Lanczos, handing over to subspace iteration as soon as a block's Ritz pairs all
    /// converge onto one eigenvalue: Lanczos wins on a dense low spectrum, subspace iteration on
    /// a cluster of (numerically) equal eigenvalues larger than the block, such as the thousands
    /// of zeros of a network's prestress matrix or of a floppy network's Hessian. If a few
    /// subspace steps do not converge (the cluster is smaller than k), Lanczos again, with its
    /// block doubled on each saturation; if that gives up, subspace iteration in full. The
    /// default.
    Auto,
    /// Block Lanczos on the shift-inverted operator, with locking (see the module docs).
    Lanczos,
    /// Block subspace iteration on the shift-inverted operator.
    SubspaceIteration,
}

impl PartialMethod {
    /// The name used on the command line and in reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Auto => "auto",
            Self::Lanczos => "lanczos",
            Self::SubspaceIteration => "subspace",
        }
    }
}

/// Settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PartialOptions {
    /// The iteration.
    pub method: PartialMethod,
    /// Lanczos: vectors per block (the largest multiplicity resolved in one cycle).
    pub block: usize,
    /// Lanczos: the largest Krylov basis of a cycle; 0: max(4 (k + extra), 96).
    pub max_basis: usize,
    /// Lanczos: most restart cycles.
    pub max_cycles: usize,
    /// Block vectors beyond the k wanted (more: faster convergence of the k-th pair).
    pub extra: usize,
    /// Most iterations.
    pub max_iterations: usize,
    /// Converged when every residual is at most this times the matrix scale (the largest
    /// |diagonal entry|).
    pub tolerance: f64,
    /// The shift sigma; `None`: [`FIRST_SHIFT`] times the scale if A - sigma I factorises there; otherwise
    /// (an indefinite matrix) just below a Lanczos estimate of the lowest eigenvalue, or, failing
    /// that, moved down tenfold and bisected, so that sigma ends just below the lowest eigenvalue.
    pub shift: Option<f64>,
    /// Seed of the starting block.
    pub seed: u64,
}

impl Default for PartialOptions {
    fn default() -> Self {
        Self {
            method: PartialMethod::Auto,
            block: 4,
            max_basis: 0,
            max_cycles: 60,
            extra: 8,
            max_iterations: 300,
            tolerance: 1e-10,
            shift: None,
            seed: 0x1a2c,
        }
    }
}

/// The lowest eigenpairs found.
#[derive(Debug, Clone)]
pub struct PartialSpectrum {
    /// Eigenvalues, ascending.
    pub values: Vec<f64>,
    /// Orthonormal eigenvectors (n x k).
    pub vectors: Mat<f64>,
    /// |A x_j - lambda_j x_j| for each pair.
    pub residuals: Vec<f64>,
    /// The matrix scale the tolerance is relative to (largest |diagonal entry|).
    pub scale: f64,
    /// The shift used.
    pub shift: f64,
    /// Iterations taken: applications of T to a block (subspace iteration), or Krylov blocks
    /// generated over all cycles (Lanczos).
    pub iterations: usize,
    /// Vectors T was applied to (solves with the factorisation).
    pub solves: usize,
    /// Whether every residual reached the tolerance.
    pub converged: bool,
    /// For an indefinite matrix (and k > 1): the second shift, [`SECOND_SHIFT`] times the scale,
    /// and the number of eigenvalues below it, counted exactly by the inertia of an LDL^T
    /// factorisation there (see [`crate::linalg::ldlt`]); when fewer than k, the rest of the k came from
    /// that shift.
    pub inertia: Option<Inertia>,
}

/// The number of eigenvalues below a shift, from the signs of the pivots of an LDL^T
/// factorisation of A - sigma I (Sylvester's law of inertia).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertia {
    /// The shift sigma.
    pub shift: f64,
    /// Eigenvalues of A below sigma.
    pub below: usize,
}

/// The shift-inverted operator T = (A - sigma I)^-1 on the orthogonal complement of `deflated`
/// (eigenvectors found from an earlier shift): T x is computed for x with its components along
/// `deflated` removed, and the result has them removed again. From a shift inside the spectrum
/// the eigenvalues below it, once deflated, leave T positive definite on what remains.
struct ShiftInvert<'a> {
    solver: Solver<'a>,
    deflated: faer::MatRef<'a, f64>,
}

enum Solver<'a> {
    Llt(&'a Cholesky),
    Ldlt(&'a Ldlt),
}

impl ShiftInvert<'_> {
    /// The symbolic analysis of the factorisation T solves with, for an LDL^T count of the same
    /// matrix.
    fn symbolic(&self) -> std::sync::Arc<faer::sparse::linalg::cholesky::SymbolicCholesky<usize>> {
        match self.solver {
            Solver::Llt(f) => f.symbolic().clone(),
            Solver::Ldlt(f) => f.symbolic().clone(),
        }
    }

    fn apply(&self, x: &Mat<f64>) -> Mat<f64> {
        let mut x = x.clone();
        project_out(&mut x, self.deflated);
        let mut y = match self.solver {
            Solver::Llt(f) => f.solve(&x),
            Solver::Ldlt(f) => f.solve(&x),
        };
        project_out(&mut y, self.deflated);
        y
    }
}

/// A block's top Ritz pairs with values within the tolerance of one another and residuals
/// below this times the tolerance are taken for a cluster (by [`PartialMethod::Auto`], to be
/// handed to subspace iteration if it holds every pair still wanted). The values of Ritz pairs
/// converge as the square of their vectors' residuals, so theirs are settled well before.
const CLUSTER_RESIDUAL: f64 = 1e3;

/// Subspace-iteration steps [`PartialMethod::Auto`] gives a cluster before it returns to Lanczos.
const AUTO_SUBSPACE_STEPS: usize = 4;

/// Once k pairs are locked, the eigenvalues below lambda_k + this times the tolerance are counted
/// by the inertia of an LDL^T factorisation there (Sylvester's law): as many as are locked below
/// it means that none was missed, with no verification cycle. Any eigenvalue between lambda_k and
/// that bound only makes the count disagree, and the cycle is run as before.
const INERTIA_MARGIN: f64 = 1e3;

/// At most this many inertia checks per Lanczos run (each one LDL^T factorisation).
const INERTIA_CHECKS: usize = 4;

/// Lanczos cycles in a row that lock no pair before the iteration gives up, unconverged.
const IDLE_CYCLES: usize = 3;

/// Bisections of the shift of an indefinite matrix (each one factorisation): sigma ends within
/// 2^-12 of the bracket below the lowest eigenvalue.
const BISECTIONS: usize = 12;

/// Orthonormalise the columns of `x`: Cholesky QR twice ([`cholesky_qr2`]), or a Householder QR
/// where that is not safe.
fn orthonormalize(x: &Mat<f64>) -> Mat<f64> {
    let norms: Vec<f64> =
        x.col_iter().map(|c| c.iter().map(|v| v * v).sum::<f64>().sqrt()).collect();
    match cholesky_qr2(x, &norms) {
        Some((q, _)) => q,
        None => x.qr().compute_thin_Q(),
    }
}

/// sqrt(sum_i (a_ij - s_j b_ij)^2) for each column j: the residual norms |A x_j - lambda_j x_j|.
fn residual_norms(ax: faer::MatRef<'_, f64>, x: faer::MatRef<'_, f64>, values: &[f64]) -> Vec<f64> {
    (0..x.ncols())
        .map(|j| {
            ax.col(j)
                .iter()
                .zip(x.col(j).iter())
                .map(|(a, b)| (a - values[j] * b).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .collect()
}

/// The `k` lowest eigenpairs of the symmetric sparse matrix `a` (both triangles stored, as every
/// matrix the assembly produces), by shift-invert block subspace iteration.
pub fn lowest_eigenpairs(
    a: &SparseColMat<usize, f64>,
    k: usize,
    opts: &PartialOptions,
) -> Result<PartialSpectrum> {
    lowest_eigenpairs_with(a, k, opts, None)
}

/// [`lowest_eigenpairs`] with the shift factorisations taken from `chol` when given: it must have
/// been made from `a` itself (as Newton's, for the Hessian of the same step), so that its symbolic
/// analysis is not repeated.
pub(crate) fn lowest_eigenpairs_with(
    a: &SparseColMat<usize, f64>,
    k: usize,
    opts: &PartialOptions,
    chol: Option<&mut ShiftedCholesky>,
) -> Result<PartialSpectrum> {
    let n = a.nrows();
    if a.ncols() != n {
        return Err(RigidityError::numerical("lowest eigenpairs of a non-square matrix"));
    }
    let k = k.min(n);
    let scale = max_abs_diagonal(a).max(f64::MIN_POSITIVE);
    if k == 0 || a.val().iter().all(|v| *v == 0.0) {
        return Ok(zero_spectrum(n, k, scale));
    }
    let mut own;
    let chol = match chol {
        Some(c) => c,
        None => {
            own = ShiftedCholesky::new(a, None)?;
            &mut own
        }
    };
    let (sigma, llt, second) = shift_below(a, k, scale, opts, chol)?;
    let from_below = ShiftInvert {
        solver: Solver::Llt(&llt),
        deflated: faer::MatRef::from_column_major_slice(&[], n, 0),
    };
    match second {
        None => run(a, &from_below, sigma, k, scale, opts, Stage::default()),
        Some(ldlt) => in_two_stages(a, &from_below, sigma, k, scale, opts, &ldlt),
    }
}

/// The k lowest pairs when nothing is asked for (k = 0) or `a` is the zero matrix (the prestress
/// of a framework at its own lengths): every eigenvalue is exactly 0 and any orthonormal vectors
/// are eigenvectors. No shift separates anything (sigma would be -1e-8 of a zero scale, and
/// A - sigma I as singular as A).
fn zero_spectrum(n: usize, k: usize, scale: f64) -> PartialSpectrum {
    PartialSpectrum {
        values: vec![0.0; k],
        vectors: Mat::from_fn(n, k, |i, j| if i == j { 1.0 } else { 0.0 }),
        residuals: vec![0.0; k],
        scale,
        shift: 0.0,
        iterations: 0,
        solves: 0,
        converged: true,
        inertia: None,
    }
}

/// A shift sigma with A - sigma I positive definite and its Cholesky factorisation; where `a` is
/// indefinite at the first trial shift, also the LDL^T factorisation at the second shift, with
/// the number of eigenvalues below it.
fn shift_below(
    a: &SparseColMat<usize, f64>,
    k: usize,
    scale: f64,
    opts: &PartialOptions,
    chol: &mut ShiftedCholesky,
) -> Result<(f64, Cholesky, Option<Ldlt>)> {
    let mut sigma = opts.shift.unwrap_or(FIRST_SHIFT * scale);
    let mut llt = chol.factor(sigma);
    let mut second = None;
    if llt.is_none() && opts.shift.is_none() {
        // Indefinite. How many eigenvalues lie below this first trial shift? If fewer than k (a
        // prestress matrix: a few negative eigenvalues below a null space of thousands), the
        // lowest k are those and the lowest above the shift, which a shift-invert from below
        // every eigenvalue cannot separate (the whole null space maps to nearly one value of T):
        // they come from this shift itself, with an LDL^T factorisation.
        // The count is worth its factorisation even for k = 1: it is the exact number of negative
        // eigenvalues, which no eigensolve gives.
        second = inertia_shift(a, SECOND_SHIFT * scale, scale, chol)?;
        if let Some((s, f)) = shift_below_estimate(a, k, scale, opts, sigma, chol) {
            (sigma, llt) = (s, Some(f));
        }
    }
    if llt.is_none() && opts.shift.is_none() {
        (sigma, llt) = descend_and_bisect(chol, sigma);
    }
    let llt = llt.ok_or_else(|| RigidityError::numerical(format!("the Cholesky factorisation of A - sigma I (sigma = {sigma:.3e}): not positive definite")))?;
    Ok((sigma, llt, second))
}

/// A shift close below the lowest eigenvalue of an indefinite `a`, below the trial `sigma`, from
/// a short Lanczos estimate of that eigenvalue, with its Cholesky factorisation; `None` where no
/// shift near the estimate factorises.
fn shift_below_estimate(
    a: &SparseColMat<usize, f64>,
    k: usize,
    scale: f64,
    opts: &PartialOptions,
    sigma: f64,
    chol: &mut ShiftedCholesky,
) -> Option<(f64, Cholesky)> {
    // The convergence ratios (lambda_j - sigma) / (lambda_{b+1} - sigma) depend on the shift's
    // distance: the lowest eigenvalue is an end of the spectrum, where a short Lanczos on A
    // itself converges first, one product with A per step and no factorisation; a Cholesky
    // factorisation confirms the shift below it.
    // For k = 1, an estimate within a quarter of the inertia margin of an eigenvalue puts sigma
    // half that margin below it: convergence in a block or two, and the factorisation at sigma is
    // the proof that no eigenvalue lies further below lambda_1 than the margin. Not for k > 1:
    // T's largest value 1 / (lambda_1 - sigma) would then be so large that the Rayleigh-Ritz
    // rounding, eps |T|, keeps the other pairs from converging.
    let tol = opts.tolerance * scale;
    // For k > 1 the fewest steps only: nothing would stop it earlier, and a longer recurrence
    // without reorthogonalisation grows ghost copies of theta.
    let (steps, target) = if k == 1 {
        (ESTIMATE_STEPS, 0.25 * INERTIA_MARGIN * tol)
    } else {
        ((ESTIMATE_STEPS.0, ESTIMATE_STEPS.0), 0.0)
    };
    let (theta, bound) = lowest_estimate(a, steps, target, opts.seed)?;
    let mut margin = if k == 1 && bound <= target {
        0.5 * INERTIA_MARGIN * tol
    } else {
        2.0 * bound + 1e-3 * theta.abs()
    };
    for _ in 0..4 {
        let s = theta - margin;
        if s < sigma {
            if let Some(f) = chol.factor(s) {
                return Some((s, f));
            }
        }
        margin *= 4.0;
    }
    None
}

/// From a trial `sigma` (negative) at which A - sigma I does not factorise, sigma moved down
/// tenfold until it does, then bisected between the last failure and it: the shift and its
/// factorisation, or the last shift tried and `None`.
fn descend_and_bisect(chol: &mut ShiftedCholesky, mut sigma: f64) -> (f64, Option<Cholesky>) {
    let mut llt = None;
    let mut fail = sigma;
    for _ in 0..40 {
        sigma *= 10.0;
        llt = chol.factor(sigma);
        if llt.is_some() {
            break;
        }
        fail = sigma;
    }
    if llt.is_some() {
        for _ in 0..BISECTIONS {
            let mid = 0.5 * (sigma + fail);
            match chol.factor(mid) {
                Some(f) => {
                    sigma = mid;
                    if let Some(old) = llt.replace(f) {
                        chol.recycle(old);
                    }
                }
                None => fail = mid,
            }
        }
    }
    (sigma, llt)
}

/// The k lowest pairs of an indefinite `a` whose LDL^T factorisation at the second shift counted
/// `ldlt.below` eigenvalues below it: from below all of them where that count is 0 or at least
/// k; otherwise those below the second shift from sigma (stage one), then the rest from the
/// second shift with them deflated (stage two).
fn in_two_stages(
    a: &SparseColMat<usize, f64>,
    from_below: &ShiftInvert<'_>,
    sigma: f64,
    k: usize,
    scale: f64,
    opts: &PartialOptions,
    ldlt: &Ldlt,
) -> Result<PartialSpectrum> {
    let inertia = Inertia { shift: ldlt.shift, below: ldlt.below };
    if ldlt.below == 0 || ldlt.below >= k {
        // The lowest k all lie below the first trial shift: seen from below them, they are the
        // largest values of T.
        let mut s = run(a, from_below, sigma, k, scale, opts, Stage::default())?;
        s.inertia = Some(inertia);
        return Ok(s);
    }
    // Stage one: the eigenvalues below the second shift, exactly `below` of them (no check for
    // more is needed), from sigma below them all.
    let all_below = Stage { found: None, all_below: Some(ldlt.shift) };
    let first = run(a, from_below, sigma, ldlt.below, scale, opts, all_below)?;
    if !first.converged
        || first.values.len() != ldlt.below
        || first.values.iter().any(|&v| v >= ldlt.shift)
    {
        return Ok(PartialSpectrum { converged: false, inertia: Some(inertia), ..first });
    }
    // Stage two: from the second shift, with the first stage's pairs deflated, T is positive
    // definite and its largest values are the lowest eigenvalues above the shift.
    let op = ShiftInvert { solver: Solver::Ldlt(ldlt), deflated: first.vectors.as_ref() };
    let found = Stage { found: Some(&first), all_below: None };
    let mut s = run(a, &op, ldlt.shift, k, scale, opts, found)?;
    s.solves += first.solves;
    s.iterations += first.iterations;
    s.inertia = Some(inertia);
    Ok(s)
}

/// Pairs found at an earlier shift, and what is known from an inertia count.
#[derive(Debug, Clone, Copy, Default)]
struct Stage<'a> {
    /// Eigenpairs from an earlier shift, deflated from the operator; they count among the k.
    found: Option<&'a PartialSpectrum>,
    /// Exactly k eigenvalues lie below this value.
    all_below: Option<f64>,
}

/// The `found` pairs and the new ones of `s`, the k lowest, ascending.
fn merge(found: Option<&PartialSpectrum>, mut s: PartialSpectrum, k: usize) -> PartialSpectrum {
    let Some(f) = found else {
        return s;
    };
    let n = s.vectors.nrows();
    let mut all: Vec<(f64, f64, usize, bool)> = Vec::new();
    all.extend(f.values.iter().zip(&f.residuals).enumerate().map(|(j, (&v, &r))| (v, r, j, true)));
    all.extend(s.values.iter().zip(&s.residuals).enumerate().map(|(j, (&v, &r))| (v, r, j, false)));
    all.sort_by(|x, y| x.0.total_cmp(&y.0));
    all.truncate(k);
    let vectors = Mat::from_fn(n, all.len(), |i, c| {
        let (_, _, j, old) = all[c];
        if old {
            f.vectors[(i, j)]
        } else {
            s.vectors[(i, j)]
        }
    });
    s.values = all.iter().map(|x| x.0).collect();
    s.residuals = all.iter().map(|x| x.1).collect();
    s.vectors = vectors;
    s.converged = s.converged && f.converged && all.len() == k;
    s
}

/// Subspace iteration for the pairs not yet found, merged with those found.
fn subspace(
    a: &SparseColMat<usize, f64>,
    op: &ShiftInvert<'_>,
    sigma: f64,
    k: usize,
    scale: f64,
    opts: &PartialOptions,
    stage: Stage<'_>,
) -> Result<PartialSpectrum> {
    let known = stage.found.map_or(0, |f| f.values.len());
    let s = subspace_iteration(a, op, sigma, k.saturating_sub(known), scale, opts)?;
    Ok(merge(stage.found, s, k))
}

/// The chosen method on one shift-inverted operator.
fn run(
    a: &SparseColMat<usize, f64>,
    op: &ShiftInvert<'_>,
    sigma: f64,
    k: usize,
    scale: f64,
    opts: &PartialOptions,
    stage: Stage<'_>,
) -> Result<PartialSpectrum> {
    match opts.method {
        PartialMethod::Auto => {
            let mut spent = 0;
            match block_lanczos(a, op, sigma, k, scale, opts, true, stage)? {
                Ok(s) if s.converged => return Ok(s),
                Ok(s) => spent += s.solves,
                Err(handed) => {
                    // A cluster at least as large as the block: if it holds all k wanted, a few
                    // subspace steps settle it; if not (a few zero modes below a dense spectrum),
                    // Lanczos again, its block doubled on every saturation, keeping the pairs the
                    // first run locked.
                    spent += handed.solves;
                    let quick = PartialOptions {
                        max_iterations: opts.max_iterations.min(AUTO_SUBSPACE_STEPS),
                        ..*opts
                    };
                    let mut s = subspace(a, op, sigma, k, scale, &quick, stage)?;
                    spent += s.solves;
                    if s.converged {
                        s.solves = spent;
                        return Ok(s);
                    }
                    let kept = Stage { found: Some(&handed.locked), ..stage };
                    let mut s = block_lanczos(a, op, sigma, k, scale, opts, false, kept)?.map_err(
                        |_| RigidityError::numerical("Lanczos handed over without being asked to"),
                    )?;
                    spent += s.solves;
                    if s.converged {
                        s.solves = spent;
                        return Ok(s);
                    }
                }
            }
            // Lanczos gave up (a cluster it cannot resolve from this shift): subspace iteration
            // in full, which converges wherever the shift separates the k-th eigenvalue from the
            // (k + extra)-th.
            let mut s = subspace(a, op, sigma, k, scale, opts, stage)?;
            s.solves += spent;
            Ok(s)
        }
        PartialMethod::Lanczos => block_lanczos(a, op, sigma, k, scale, opts, false, stage)?
            .map_err(|_| RigidityError::numerical("Lanczos handed over without being asked to")),
        PartialMethod::SubspaceIteration => subspace(a, op, sigma, k, scale, opts, stage),
    }
}

/// Count the zero eigenvalues (|lambda| < `tolerance`) of a positive semi-definite sparse matrix
/// from its lowest eigenpairs, asking for more (doubling from `start`) until a nonzero one is
/// among them, so the count comes with the gap to the first nonzero eigenvalue.
pub fn count_lowest_zeros(
    a: &SparseColMat<usize, f64>,
    start: usize,
    tolerance: f64,
    clear_ratio: f64,
    opts: &PartialOptions,
) -> Result<(ZeroCount, PartialSpectrum)> {
    let found = count_lowest_zeros_upto(a, start, a.nrows(), tolerance, clear_ratio, opts)?;
    found.ok_or_else(|| {
        RigidityError::numerical("the zero count of a matrix with every eigenvalue computed")
    })
}

/// As [`count_lowest_zeros`], asking for at most `limit` eigenpairs: `None` when all of them
/// are zeros (the count is then at least `limit`, and better had by inertia,
/// `analysis::modes::count_zeros_by_inertia`).
pub fn count_lowest_zeros_upto(
    a: &SparseColMat<usize, f64>,
    start: usize,
    limit: usize,
    tolerance: f64,
    clear_ratio: f64,
    opts: &PartialOptions,
) -> Result<Option<(ZeroCount, PartialSpectrum)>> {
    let n = a.nrows();
    let limit = limit.min(n);
    let mut k = start.max(1).min(limit);
    loop {
        let spec = lowest_eigenpairs(a, k, opts)?;
        let count = count_zeros(&spec.values, tolerance, clear_ratio);
        if count.count < spec.values.len() || k == n {
            return Ok(Some((count, spec)));
        }
        if k == limit {
            return Ok(None);
        }
        k = (2 * k).min(limit);
    }
}
