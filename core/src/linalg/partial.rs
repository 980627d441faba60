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
//!
//! Each returned pair carries its residual |A x - lambda x|, so the eigenvalues are certified to
//! that accuracy (for a symmetric A some eigenvalue lies within the residual of each Ritz value).
//!
//! An indefinite A with fewer than k eigenvalues below [`SECOND_SHIFT`] times its scale (a
//! prestress matrix: a few negative eigenvalues under a null space of thousands) takes two shifts:
//! the eigenvalues below the second shift, exactly as many as an LDL^T factorisation there has
//! negative pivots, from a shift below them all; then the rest from the second shift, with the
//! first ones deflated.

use faer::sparse::{SparseColMat, Triplet};
use faer::Mat;

use crate::analysis::modes::{count_zeros, ZeroCount};
use crate::error::{Result, RigidityError};
use crate::linalg::cholesky::{Cholesky, ShiftedCholesky};
use crate::linalg::eigen::{eigh, max_abs_diagonal, symmetric_times_dense, symmetric_times_vec};
use crate::linalg::ldlt::{Ldlt, ShiftedLdlt};
use crate::random::SplitMix64;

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

fn numerical(what: impl Into<String>) -> RigidityError {
    RigidityError::Numerical { what: what.into() }
}

/// Replace a square matrix that is symmetric up to rounding by its symmetric part.
fn symmetrize(t: &mut Mat<f64>) {
    for i in 0..t.nrows() {
        for j in i + 1..t.ncols() {
            let v = 0.5 * (t[(i, j)] + t[(j, i)]);
            t[(i, j)] = v;
            t[(j, i)] = v;
        }
    }
}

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
        return Err(numerical("lowest eigenpairs of a non-square matrix"));
    }
    let k = k.min(n);
    let scale = max_abs_diagonal(a).max(f64::MIN_POSITIVE);
    if k == 0 || a.val().iter().all(|v| *v == 0.0) {
        // Nothing asked for, or the zero matrix (the prestress of a framework at its own
        // lengths): every eigenvalue is exactly 0 and any orthonormal vectors are eigenvectors. No
        // shift separates anything (sigma would be -1e-8 of a zero scale, and A - sigma I as
        // singular as A).
        return Ok(PartialSpectrum {
            values: vec![0.0; k],
            vectors: Mat::from_fn(n, k, |i, j| if i == j { 1.0 } else { 0.0 }),
            residuals: vec![0.0; k],
            scale,
            shift: 0.0,
            iterations: 0,
            solves: 0,
            converged: true,
            inertia: None,
        });
    }
    // Factorise A - sigma I, moving sigma down until it is positive definite.
    let mut own;
    let chol = match chol {
        Some(c) => c,
        None => {
            own = ShiftedCholesky::new(a, None)?;
            &mut own
        }
    };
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
        // A shift close below the lowest eigenvalue (the convergence ratios (lambda_j - sigma) /
        // (lambda_{b+1} - sigma) depend on it): the lowest eigenvalue is an end of the spectrum,
        // where a short Lanczos on A itself converges first, one product with A per step and no
        // factorisation; a Cholesky factorisation confirms the shift below it.
        // For k = 1, an estimate within a quarter of the inertia margin of an eigenvalue puts
        // sigma half that margin below it: convergence in a block or two, and the factorisation at
        // sigma is the proof that no eigenvalue lies further below lambda_1 than the margin. Not
        // for k > 1: T's largest value 1 / (lambda_1 - sigma) would then be so large that the
        // Rayleigh-Ritz rounding, eps |T|, keeps the other pairs from converging.
        let tol = opts.tolerance * scale;
        // For k > 1 the fewest steps only: nothing would stop it earlier, and a longer
        // recurrence without reorthogonalisation grows ghost copies of theta.
        let (steps, target) = if k == 1 {
            (ESTIMATE_STEPS, 0.25 * INERTIA_MARGIN * tol)
        } else {
            ((ESTIMATE_STEPS.0, ESTIMATE_STEPS.0), 0.0)
        };
        let est = lowest_estimate(a, steps, target, opts.seed);
        if let Some((theta, bound)) = est {
            let mut margin = if k == 1 && bound <= target {
                0.5 * INERTIA_MARGIN * tol
            } else {
                2.0 * bound + 1e-3 * theta.abs()
            };
            for _ in 0..4 {
                let s = theta - margin;
                if s < sigma {
                    if let Some(f) = chol.factor(s) {
                        (sigma, llt) = (s, Some(f));
                        break;
                    }
                }
                margin *= 4.0;
            }
        }
    }
    if llt.is_none() && opts.shift.is_none() {
        // Otherwise move sigma down tenfold until A - sigma I factorises, then bisect between the
        // last failure and it.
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
    }
    let llt = llt.ok_or_else(|| numerical(format!("the Cholesky factorisation of A - sigma I (sigma = {sigma:.3e}): not positive definite")))?;
    let from_below = ShiftInvert {
        solver: Solver::Llt(&llt),
        deflated: faer::MatRef::from_column_major_slice(&[], n, 0),
    };
    let Some(ldlt) = second else {
        return run(a, &from_below, sigma, k, scale, opts, Stage::default());
    };
    let inertia = Inertia { shift: ldlt.shift, below: ldlt.below };
    if ldlt.below == 0 || ldlt.below >= k {
        // The lowest k all lie below the first trial shift: seen from below them, they are the
        // largest values of T.
        let mut s = run(a, &from_below, sigma, k, scale, opts, Stage::default())?;
        s.inertia = Some(inertia);
        return Ok(s);
    }
    // Stage one: the eigenvalues below the second shift, exactly `below` of them (no check for
    // more is needed), from sigma below them all.
    let first = run(
        a,
        &from_below,
        sigma,
        ldlt.below,
        scale,
        opts,
        Stage { found: None, all_below: Some(ldlt.shift) },
    )?;
    if !first.converged
        || first.values.len() != ldlt.below
        || first.values.iter().any(|&v| v >= ldlt.shift)
    {
        return Ok(PartialSpectrum { converged: false, inertia: Some(inertia), ..first });
    }
    // Stage two: from the second shift, with the first stage's pairs deflated, T is positive
    // definite and its largest values are the lowest eigenvalues above the shift.
    let op = ShiftInvert { solver: Solver::Ldlt(&ldlt), deflated: first.vectors.as_ref() };
    let mut s =
        run(a, &op, ldlt.shift, k, scale, opts, Stage { found: Some(&first), all_below: None })?;
    s.solves += first.solves;
    s.iterations += first.iterations;
    s.inertia = Some(inertia);
    Ok(s)
}

/// The first trial shift, times the matrix scale. Seen from it, a null space of H (a floppy
/// network's zero modes) and an eigenvalue mu above it converge in the ratio
/// |sigma| / (mu + |sigma|) per Lanczos block: close to zero it singles the null space out within a
/// few blocks. A 10^6-vertex network's Hessian has soft modes at 1.5e-6 of its scale above a
/// cluster of 22 zeros: from -1e-6 the ratio is 0.4 a block, from -1e-8 it is 0.007. A Cholesky
/// factorisation stays safe there: it fails only for an eigenvalue below sigma, which sends the
/// search down as for any indefinite matrix.
pub const FIRST_SHIFT: f64 = -1e-8;

/// The second shift of an indefinite matrix, times its scale: just below zero, so that the
/// eigenvalues nearest zero (a prestress matrix's null space and the bottom of its positive
/// spectrum) map to well separated values of T, and far enough from it that the pivots of the
/// LDL^T factorisation there stay above [`crate::linalg::ldlt::PIVOT_FLOOR`].
pub const SECOND_SHIFT: f64 = -1e-9;

/// An LDL^T factorisation of A - sigma I at the second shift of an indefinite matrix, moved by a
/// few factors of 2 if a pivot there is too small to trust its inertia; `None` if none works.
fn inertia_shift(
    a: &SparseColMat<usize, f64>,
    sigma: f64,
    scale: f64,
    chol: &ShiftedCholesky,
) -> Result<Option<Ldlt>> {
    let mut ldlt = ShiftedLdlt::with_symbolic(a, scale, chol.symbolic().clone())?;
    for factor in [1.0, 2.0, 0.5, 4.0] {
        if let Some(f) = ldlt.factor(factor * sigma) {
            return Ok(Some(f));
        }
    }
    Ok(None)
}

/// Lanczos steps of the estimate of an indefinite matrix's lowest eigenvalue: at least the first,
/// at most the second.
const ESTIMATE_STEPS: (usize, usize) = (80, 160);

/// Steps between the estimate's checks of its bound, once past the fewest.
const ESTIMATE_CHECK: usize = 10;

/// The lowest eigenvalue of the symmetric `a` estimated by Lanczos on `a` itself (three-term
/// recurrence, no reorthogonalisation, from a seeded random start): the lowest Ritz value theta
/// and its residual bound |beta_m y_m| (an eigenvalue lies within it of theta; for a converged
/// theta, the lowest one, which is at most theta). `steps.0` steps, then more, `steps.1` in all
/// at most, until the bound is at most `target`; the first estimate that meets it is returned,
/// before the loss of orthogonality of a long recurrence (ghost copies of theta) can spoil it.
/// `None` if the recurrence breaks down.
fn lowest_estimate(
    a: &SparseColMat<usize, f64>,
    steps: (usize, usize),
    target: f64,
    seed: u64,
) -> Option<(f64, f64)> {
    let n = a.nrows();
    let mut rng = SplitMix64::new(seed ^ 0x9e37_79b9_7f4a_7c15);
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let mut q: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
    let q0 = norm(&q);
    q.iter_mut().for_each(|x| *x /= q0);
    let mut q_prev = vec![0.0; n];
    let (mut alpha, mut beta) = (Vec::new(), Vec::new());
    let mut b_prev = 0.0;
    let ritz = |alpha: &[f64], beta: &[f64]| -> Option<(f64, f64)> {
        let m = alpha.len();
        if m == 0 || alpha.iter().chain(beta).any(|x| !x.is_finite()) {
            return None;
        }
        let t = Mat::from_fn(m, m, |i, j| {
            if i == j {
                alpha[i]
            } else if i == j + 1 {
                beta[j]
            } else if j == i + 1 {
                beta[i]
            } else {
                0.0
            }
        });
        let e = eigh(t.as_ref(), true, "the Lanczos tridiagonal").ok()?;
        let y = e.vectors?;
        Some((e.values[0], (beta[m - 1] * y[(m - 1, 0)]).abs()))
    };
    for step in 0..steps.1.min(n) {
        let mut w = symmetric_times_vec(a, &q);
        let al: f64 = w.iter().zip(&q).map(|(x, y)| x * y).sum();
        for i in 0..n {
            w[i] -= al * q[i] + b_prev * q_prev[i];
        }
        let b = norm(&w);
        alpha.push(al);
        beta.push(b);
        if !(b > 1e-300) {
            break;
        }
        if step + 1 >= steps.0 && (step + 1 - steps.0) % ESTIMATE_CHECK == 0 {
            if let Some((theta, bound)) = ritz(&alpha, &beta) {
                if bound <= target {
                    return Some((theta, bound));
                }
            }
        }
        w.iter_mut().for_each(|x| *x /= b);
        q_prev = std::mem::replace(&mut q, w);
        b_prev = b;
    }
    ritz(&alpha, &beta)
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
                    let mut s = block_lanczos(a, op, sigma, k, scale, opts, false, kept)?
                        .map_err(|_| numerical("Lanczos handed over without being asked to"))?;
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
            .map_err(|_| numerical("Lanczos handed over without being asked to")),
        PartialMethod::SubspaceIteration => subspace(a, op, sigma, k, scale, opts, stage),
    }
}

/// Block subspace iteration (see the module docs).
fn subspace_iteration(
    a: &SparseColMat<usize, f64>,
    op: &ShiftInvert<'_>,
    sigma: f64,
    k: usize,
    scale: f64,
    opts: &PartialOptions,
) -> Result<PartialSpectrum> {
    let n = a.nrows();
    let b = (k + opts.extra).min(n);
    let mut rng = SplitMix64::new(opts.seed);
    let mut start = Mat::from_fn(n, b, |_, _| rng.normal());
    project_out(&mut start, op.deflated);
    let mut x = orthonormalize(&start);
    let mut values = vec![0.0; b];
    let mut residuals = vec![f64::INFINITY; b];
    let mut iterations = 0;
    let mut converged = false;
    while iterations < opts.max_iterations {
        iterations += 1;
        let y = op.apply(&x);
        x = orthonormalize(&y);
        let axr = symmetric_times_dense(a, x.as_ref());
        let mut t = tmul(x.as_ref(), axr.as_ref());
        symmetrize(&mut t);
        let e = eigh(t.as_ref(), true, "the Rayleigh-Ritz matrix")?;
        let w = e.vectors.as_ref().expect("vectors were asked for");
        x = mul(x.as_ref(), w.as_ref());
        let ax = mul(axr.as_ref(), w.as_ref());
        values = e.values.clone();
        residuals = residual_norms(ax.as_ref(), x.as_ref(), &values);
        if residuals[..k].iter().all(|r| *r <= opts.tolerance * scale) {
            converged = true;
            break;
        }
    }
    Ok(PartialSpectrum {
        values: values[..k].to_vec(),
        vectors: Mat::from_fn(n, k, |i, j| x[(i, j)]),
        residuals: residuals[..k].to_vec(),
        scale,
        shift: sigma,
        iterations,
        solves: iterations * b,
        converged,
        inertia: None,
    })
}

/// Below this many multiply-adds a product runs on one thread: the products of a tall basis with
/// a thin block are too small for the synchronisation of a parallel product to pay (measured: the
/// Lanczos iteration on 8 x 10^4 dofs, 3.6 x 10^7 multiply-adds a projection, ran 3x faster
/// sequentially). Above it they are bound by memory, which two threads read faster than one: on
/// 4 x 10^5 dofs a basis of 112 vectors times a block of 4 (1.8 x 10^8) is 3x faster on the
/// two-thread pool than on one.
const PARALLEL_FLOPS: usize = 50_000_000;

fn par_for(flops: usize) -> faer::Par {
    if flops >= PARALLEL_FLOPS {
        faer::get_global_parallelism()
    } else {
        faer::Par::Seq
    }
}

/// a b.
fn mul(a: faer::MatRef<'_, f64>, b: faer::MatRef<'_, f64>) -> Mat<f64> {
    let mut out = Mat::zeros(a.nrows(), b.ncols());
    faer::linalg::matmul::matmul(
        out.as_mut(),
        faer::Accum::Replace,
        a,
        b,
        1.0,
        par_for(a.nrows() * a.ncols() * b.ncols()),
    );
    out
}

/// a^T b.
fn tmul(a: faer::MatRef<'_, f64>, b: faer::MatRef<'_, f64>) -> Mat<f64> {
    mul(a.transpose(), b)
}

/// x minus its projection on the orthonormal columns of q, twice (classical Gram-Schmidt with
/// reorthogonalisation): the coefficients of the two passes, summed.
fn project_out(x: &mut Mat<f64>, q: faer::MatRef<'_, f64>) -> Mat<f64> {
    let mut total = Mat::<f64>::zeros(q.ncols(), x.ncols());
    if q.ncols() == 0 {
        return total;
    }
    for _ in 0..2 {
        let c = tmul(q, x.as_ref());
        let par = par_for(q.nrows() * q.ncols() * c.ncols());
        faer::linalg::matmul::matmul(x.as_mut(), faer::Accum::Add, q, c.as_ref(), -1.0, par);
        total += &c;
    }
    total
}

/// Orthonormalise a block that has been made orthogonal to `against` (and to `locked`): thin QR;
/// a column that has lost (nearly) all of its norm to the projections, so that the Krylov space
/// has become invariant, is replaced by a random vector orthogonal to everything, so that the
/// basis keeps growing. Returns Q and the p x p R (with the replaced columns' rows zero).
fn orthonormal_block(
    mut w: Mat<f64>,
    norms_before: &[f64],
    locked: faer::MatRef<'_, f64>,
    against: faer::MatRef<'_, f64>,
    rng: &mut SplitMix64,
) -> (Mat<f64>, Mat<f64>) {
    if let Some(qr) = cholesky_qr2(&w, norms_before) {
        return qr;
    }
    let (n, p) = (w.nrows(), w.ncols());
    let qr = w.qr();
    let mut q = qr.compute_thin_Q();
    let mut r = Mat::from_fn(p, p, |i, j| if i <= j { qr.thin_R()[(i, j)] } else { 0.0 });
    let mut replaced = false;
    for j in 0..p {
        if !(r[(j, j)].abs() > 1e-10 * norms_before[j].max(f64::MIN_POSITIVE)) {
            replaced = true;
            for c in 0..p {
                r[(j, c)] = 0.0;
            }
        }
    }
    if replaced {
        // Replace the lost directions by random ones, orthogonal to everything so far.
        for j in 0..p {
            if r[(j, j)] == 0.0 {
                for i in 0..n {
                    q[(i, j)] = rng.normal();
                }
            }
        }
        w = q;
        project_out(&mut w, locked);
        project_out(&mut w, against);
        // Keep the good columns, orthonormalise the new ones against them (Gram-Schmidt, twice).
        for j in 0..p {
            for _ in 0..2 {
                for c in 0..j {
                    let d: f64 = (0..n).map(|i| w[(i, j)] * w[(i, c)]).sum();
                    for i in 0..n {
                        let v = w[(i, c)];
                        w[(i, j)] -= d * v;
                    }
                }
            }
            let nrm = (0..n).map(|i| w[(i, j)].powi(2)).sum::<f64>().sqrt();
            for i in 0..n {
                w[(i, j)] /= nrm;
            }
        }
        q = w;
    }
    (q, r)
}

/// The least r_jj / |w_j| (the sine of the angle between a column and the span of the columns
/// before it) for which [`cholesky_qr2`] is used: its first pass loses orthogonality as
/// kappa(W)^2 times the rounding error, which its second pass removes while that stays below 1.
const CHOLESKY_QR_ANGLE: f64 = 1e-4;

/// W = Q R by Cholesky QR, twice (CholQR2): the Gram matrix W^T W = R1^T R1 by Cholesky, Q1 = W
/// R1^-1, and again from Q1, so Q = Q1 R2^-1 and R = R2 R1. Two products with W per pass, where
/// a Householder QR of a tall block reads it column by column (a thin QR of 4 x 10^5 x 4 took 43
/// ms, most of the orthonormalisation's time). `None` when some column is too close to the span
/// of the ones before it ([`CHOLESKY_QR_ANGLE`]) or has lost its norm to the projections (as the
/// Householder path judges it): that path then replaces it.
fn cholesky_qr2(w: &Mat<f64>, norms_before: &[f64]) -> Option<(Mat<f64>, Mat<f64>)> {
    let p = w.ncols();
    let mut q: Option<Mat<f64>> = None;
    let mut r_total = Mat::<f64>::identity(p, p);
    for pass in 0..2 {
        let current = q.as_ref().unwrap_or(w).as_ref();
        let mut g = tmul(current, current);
        symmetrize(&mut g);
        // Upper-triangular R with R^T R = G, column by column.
        let mut r = Mat::<f64>::zeros(p, p);
        for j in 0..p {
            for i in 0..=j {
                let dot: f64 = (0..i).map(|k| r[(k, i)] * r[(k, j)]).sum();
                if i < j {
                    r[(i, j)] = (g[(i, j)] - dot) / r[(i, i)];
                } else {
                    let pivot = g[(j, j)] - dot;
                    let norm = g[(j, j)].max(0.0).sqrt();
                    // A NaN or infinite entry of W shows here too.
                    if !(pivot > 0.0 && pivot.is_finite()) {
                        return None;
                    }
                    let rjj = pivot.sqrt();
                    if pass == 0
                        && !(rjj > CHOLESKY_QR_ANGLE * norm
                            && rjj > 1e-10 * norms_before[j].max(f64::MIN_POSITIVE))
                    {
                        return None;
                    }
                    r[(j, j)] = rjj;
                }
            }
        }
        // R^-1, upper triangular, by back substitution on the identity.
        let mut inv = Mat::<f64>::zeros(p, p);
        for c in 0..p {
            for i in (0..=c).rev() {
                let rhs = if i == c { 1.0 } else { 0.0 };
                let s: f64 = (i + 1..=c).map(|k| r[(i, k)] * inv[(k, c)]).sum();
                inv[(i, c)] = (rhs - s) / r[(i, i)];
            }
        }
        q = Some(mul(current, inv.as_ref()));
        r_total = &r * &r_total;
    }
    Some((q.expect("two passes ran"), r_total))
}

/// What a Lanczos run asked to hand a cluster over returns: the solves it spent and the pairs it
/// had locked (those of its `stage.found` among them), which the next run starts from.
struct HandOver {
    solves: usize,
    locked: PartialSpectrum,
}

/// Block Lanczos on T = (A - sigma I)^-1 with full reorthogonalisation, locking and restarts (see
/// the module docs).
///
/// With `hand_over`, returns `Err` (the solves so far and the pairs locked) as soon as a block's
/// Ritz pairs all converge onto one eigenvalue (a cluster at least as large as the block) that, by an inertia count, holds every
/// pair still wanted: subspace iteration settles such a cluster in a few steps whatever its size.
fn block_lanczos(
    a: &SparseColMat<usize, f64>,
    op: &ShiftInvert<'_>,
    sigma: f64,
    k: usize,
    scale: f64,
    opts: &PartialOptions,
    mut hand_over: bool,
    stage: Stage<'_>,
) -> Result<std::result::Result<PartialSpectrum, HandOver>> {
    let n = a.nrows();
    let mut p = opts.block.max(1);
    let p_max = (k + opts.extra).max(p);
    let d_max = if opts.max_basis > 0 { opts.max_basis } else { (4 * (k + opts.extra)).max(96) }
        .max(2 * p_max);
    if n <= d_max + 2 * p_max {
        // Small enough that the Krylov space would be most of the space: subspace iteration.
        return subspace(a, op, sigma, k, scale, opts, stage).map(Ok);
    }
    let tol = opts.tolerance * scale;
    let mut rng = SplitMix64::new(opts.seed);
    // Pairs found from an earlier shift start out locked: every vector is kept orthogonal to them
    // and they count among the k lowest.
    let (mut locked, mut locked_values, mut locked_residuals) = match stage.found {
        Some(f) => (f.vectors.clone(), f.values.clone(), f.residuals.clone()),
        None => (Mat::<f64>::zeros(n, 0), Vec::new(), Vec::new()),
    };
    let mut start = Mat::from_fn(n, p, |_, _| rng.normal());
    let (mut iterations, mut solves) = (0usize, 0usize);
    let mut verified = false;
    let (mut inertia_checks, mut checked_below, mut ldlt, mut missing) =
        (0, None::<f64>, None::<ShiftedLdlt>, 1usize);
    let mut idle_cycles = 0;
    for _cycle in 0..opts.max_cycles {
        // The cycle's target: the k lowest while fewer are locked; then the pairs an inertia
        // count found missing below the k-th locked one, or one, to check that none is.
        let want =
            if locked_values.len() < k { k - locked_values.len() } else { missing.clamp(1, k) };
        let kth = if locked_values.len() >= k {
            let mut v = locked_values.clone();
            v.sort_by(f64::total_cmp);
            v[k - 1]
        } else {
            f64::INFINITY
        };
        // Basis size: whole blocks.
        let d_cap = (d_max / p) * p;
        let mut saturated;
        let mut w = start.clone();
        project_out(&mut w, locked.as_ref());
        let norms: Vec<f64> = (0..p).map(|j| w.col(j).norm_l2()).collect();
        let (q0, _) = orthonormal_block(
            w,
            &norms,
            locked.as_ref(),
            Mat::<f64>::zeros(n, 0).as_ref(),
            &mut rng,
        );
        // The basis, its storage reserved for d_max columns but touched only as blocks join it
        // (at 10^6 dofs the whole reservation is 1-2 GB, of which a run often uses a fraction).
        let mut v = Mat::<f64>::with_capacity(n, d_max);
        v.resize_with(n, p, |i, j| q0[(i, j)]);
        let mut t = Mat::<f64>::zeros(d_max, d_max);
        let mut d = p;
        let (ritz, ritz_vecs) = loop {
            iterations += 1;
            solves += p;
            let vj = v.as_ref().subcols(d - p, p).to_owned();
            let mut w = op.apply(&vj);
            let norms: Vec<f64> = (0..p).map(|j| w.col(j).norm_l2()).collect();
            project_out(&mut w, locked.as_ref());
            let c = project_out(&mut w, v.as_ref().subcols(0, d));
            t.as_mut().submatrix_mut(0, d - p, d, p).copy_from(&c);
            let (q, r) =
                orthonormal_block(w, &norms, locked.as_ref(), v.as_ref().subcols(0, d), &mut rng);
            // Ritz pairs of T on the basis so far.
            let mut td = t.as_ref().submatrix(0, 0, d, d).to_owned();
            symmetrize(&mut td);
            let e = eigh(td.as_ref(), true, "the Lanczos projection")?;
            let y = e.vectors.expect("vectors were asked for");
            // Descending nu: column d - 1 - i of y is the i-th largest.
            // The block Arnoldi relation T V = V T_d + Q R E^T gives, for a Ritz pair (nu, x = V y),
            // T x - nu x = Q c with c = R y_last, and so, with lambda = sigma + 1/nu,
            // A x - lambda x = -(A - sigma I) Q c / nu: its norm is sqrt(c^T Z c) / nu with
            // Z = Q^T (A - sigma I)^2 Q (p x p), exact rather than a bound, so that a cluster of
            // nearly equal eigenvalues (a prestress's thousands of zeros) is not judged
            // unconverged for being unresolved.
            let aq = symmetric_times_dense(a, q.as_ref()) - sigma * &q;
            let z = tmul(aq.as_ref(), aq.as_ref());
            let est = |i: usize| -> f64 {
                let col = d - 1 - i;
                let nu = e.values[col];
                let c = &r * y.as_ref().submatrix(d - p, col, p, 1);
                let res2 = (c.transpose() * &z * &c)[(0, 0)].max(0.0);
                if nu > 0.0 {
                    res2.sqrt() / nu
                } else {
                    f64::INFINITY
                }
            };
            let top = want.min(d);
            let done = (0..top).all(|i| est(i) <= 0.5 * tol);
            // The block's p top Ritz pairs converged onto one eigenvalue: this cycle cannot resolve
            // more copies of it; end the cycle and double the block.
            let lambda = |i: usize| sigma + 1.0 / e.values[d - 1 - i];
            let on_one_value = |residual: f64| {
                (0..p).all(|i| est(i) <= residual * tol) && (lambda(p - 1) - lambda(0)).abs() <= tol
            };
            saturated = p < p_max && on_one_value(0.5);
            if hand_over && p < p_max && on_one_value(CLUSTER_RESIDUAL) {
                // Subspace iteration settles a cluster that holds every pair still wanted (a
                // prestress's null space); one smaller than that (the Hessian's few zero modes
                // below its positive spectrum) Lanczos resolves itself, its block doubled. The
                // inertia just above the cluster tells which. The question is asked as soon as the
                // block's values agree, before its vectors have converged: new copies of a large
                // cluster keep entering the Krylov space from rounding, each unsettling the top
                // Ritz vectors for a few blocks (a 10^6-vertex Hessian's 22 zeros took 21 blocks
                // to converge four of them, and were settled by subspace iteration in three steps).
                let bound = lambda(0) + INERTIA_MARGIN * tol;
                if ldlt.is_none() {
                    ldlt = Some(ShiftedLdlt::with_symbolic(a, scale, op.symbolic())?);
                }
                let count = ldlt.as_mut().and_then(|l| l.count_below(bound));
                let locked_below = locked_values.iter().filter(|&&l| l < bound).count();
                match count {
                    Some(c) if c.saturating_sub(locked_below) < want => hand_over = false,
                    _ => {
                        let locked = PartialSpectrum {
                            values: locked_values,
                            vectors: locked,
                            residuals: locked_residuals,
                            scale,
                            shift: sigma,
                            iterations,
                            solves,
                            converged: false,
                            inertia: None,
                        };
                        return Ok(Err(HandOver { solves, locked }));
                    }
                }
            }
            if done || saturated || d + p > d_cap {
                break (e.values, y);
            }
            v.resize_with(n, d + p, |i, j| q[(i, j - d)]);
            t.as_mut().submatrix_mut(d, d - p, p, p).copy_from(&r);
            d += p;
        };
        // Ritz vectors of the top candidates, their eigenvalues of A and residuals with A.
        let cand = (want + opts.extra).min(d);
        let cols: Vec<usize> = (0..cand).map(|i| d - 1 - i).collect();
        let yc = Mat::from_fn(d, cand, |i, j| ritz_vecs[(i, cols[j])]);
        let (x, ax) = {
            let x = mul(v.as_ref().subcols(0, d), yc.as_ref());
            let ax = symmetric_times_dense(a, x.as_ref());
            (x, ax)
        };
        let mut newly = Vec::new();
        let mut unconverged = Vec::new();
        let mut best_converged_below = false;
        let mut top_converged = false;
        for (j, &col) in cols.iter().enumerate() {
            let nu = ritz[col];
            if nu <= 0.0 {
                continue;
            }
            // The Rayleigh quotient with A (more accurate than sigma + 1/nu).
            let lambda: f64 = x.col(j).iter().zip(ax.col(j).iter()).map(|(u, v)| u * v).sum();
            let res =
                residual_norms(ax.as_ref().subcols(j, 1), x.as_ref().subcols(j, 1), &[lambda])[0];
            if res <= tol {
                if j == 0 {
                    top_converged = true;
                }
                if lambda < kth - tol {
                    best_converged_below = true;
                }
                newly.push((lambda, res, j));
            } else {
                unconverged.push(j);
            }
        }
        if locked_values.len() >= k && top_converged && !best_converged_below {
            verified = true;
        }

        // Cycles that lock nothing: the wanted pairs lie in a cluster this shift cannot resolve
        // (eigenvalues near zero seen from a shift below a far negative one, where every
        // eigenvalue of the cluster maps to nearly the same nu). Stop, unconverged, rather than
        // spend every remaining cycle.
        idle_cycles = if newly.is_empty() && !saturated { idle_cycles + 1 } else { 0 };
        if idle_cycles >= IDLE_CYCLES {
            break;
        }
        if !newly.is_empty() {
            let l = locked.ncols();
            let mut grown = Mat::<f64>::zeros(n, l + newly.len());
            grown.as_mut().subcols_mut(0, l).copy_from(&locked);
            for (c, &(lambda, res, j)) in newly.iter().enumerate() {
                grown.as_mut().col_mut(l + c).copy_from(x.col(j));
                locked_values.push(lambda);
                locked_residuals.push(res);
            }
            // No re-orthonormalisation needed: the new columns are Ritz vectors of one orthonormal
            // basis, orthonormal to rounding, and that basis is orthogonal to the earlier locked ones.
            locked = grown;
        }
        // Exactly k eigenvalues lie below `all_below` (an inertia count): k locked pairs below it
        // are all of them, with no cycle needed to check that nothing lies lower.
        if let Some(bound) = stage.all_below {
            if locked_values.iter().filter(|&&l| l < bound).count() >= k {
                verified = true;
            }
        }
        // k pairs locked: an inertia count just above the k-th checks that none was missed below
        // it, in one factorisation instead of a verification cycle.
        if !verified && inertia_checks < INERTIA_CHECKS && locked_values.len() >= k {
            let mut sorted = locked_values.clone();
            sorted.sort_by(f64::total_cmp);
            let bound = sorted[k - 1] + INERTIA_MARGIN * tol;
            // Again only once the k-th locked value has moved down (a pair found below it).
            // The lowest eigenvalue alone, from below every eigenvalue: a Cholesky factorisation
            // of A - (lambda_1 - margin) I shows that none lies below lambda_1 - margin, and the
            // Rayleigh quotient lambda_1 bounds it from above. Cheaper than the LDL^T count, and
            // enough for k = 1 (at 10^6 vertices the LDL^T count of P costs 4.5 times a
            // Cholesky factorisation).
            // The factorisation T solves with is that proof already where sigma lies within the
            // margin below lambda_1 (a shift placed by a converged estimate).
            if k == 1
                && stage.found.is_none()
                && op.deflated.ncols() == 0
                && checked_below.is_none()
            {
                let below = sorted[0] - INERTIA_MARGIN * tol;
                if matches!(op.solver, Solver::Llt(_)) && sigma >= below {
                    verified = true;
                } else {
                    let mut chol = ShiftedCholesky::with_symbolic(a, op.symbolic())?;
                    if chol.factor(below).is_some() {
                        verified = true;
                    }
                }
            }
            if !verified && checked_below.is_none_or(|b| bound < b) {
                inertia_checks += 1;
                checked_below = Some(bound);
                if ldlt.is_none() {
                    ldlt = Some(ShiftedLdlt::with_symbolic(a, scale, op.symbolic())?);
                }
                let count = ldlt.as_mut().and_then(|l| l.count_below(bound));
                let locked_below = sorted.iter().filter(|&&l| l < bound).count();
                if count == Some(locked_below) {
                    verified = true;
                }
                missing = count.map_or(1, |c| c.saturating_sub(locked_below));
            }
        }
        if verified {
            break;
        }
        if saturated {
            p = (2 * p).min(p_max);
        }
        // Restart from the unconverged candidates, padded with random vectors.
        start = Mat::from_fn(n, p, |_, _| rng.normal());
        for (c, &j) in unconverged.iter().take(p).enumerate() {
            start.as_mut().col_mut(c).copy_from(x.col(j));
        }
    }
    // The k lowest locked pairs, ascending.
    let mut order: Vec<usize> = (0..locked_values.len()).collect();
    order.sort_by(|&i, &j| locked_values[i].total_cmp(&locked_values[j]));
    order.truncate(k);
    let converged = verified && order.len() == k;
    Ok(Ok(PartialSpectrum {
        values: order.iter().map(|&i| locked_values[i]).collect(),
        vectors: Mat::from_fn(n, order.len(), |i, j| locked[(i, order[j])]),
        residuals: order.iter().map(|&i| locked_residuals[i]).collect(),
        scale,
        shift: sigma,
        iterations,
        solves,
        converged,
        inertia: None,
    }))
}

/// A direction of negative curvature of the symmetric sparse matrix `a`: the lowest Ritz pair of
/// `a` on a short block Krylov space of T = (A - sigma I)^-1, `factor` being the Cholesky factor of
/// A - sigma I (so sigma lies below the lowest eigenvalue).
///
/// The space is spanned by `steps` blocks of `block` vectors from a seeded random start, T V_j
/// made orthogonal to all earlier blocks (twice). Rayleigh-Ritz with `a` itself (not T) gives the
/// unit vector x of the space with the smallest x^T A x, returned with that Rayleigh quotient,
/// which is exact for x however far from converged it is. The eigenvalues lambda of A nearest
/// sigma are the largest 1 / (lambda - sigma) of T, so a negative lambda a shift just below it
/// singles out dominates the space within a few blocks. Not an eigensolver: x is only as good as
/// a steps * block dimensional space makes it, which is what a descent step along it needs (a
/// full eigensolve there cost a large minimisation several times more than all its other steps).
pub(crate) fn negative_curvature(
    a: &SparseColMat<usize, f64>,
    factor: &Cholesky,
    steps: usize,
    block: usize,
    seed: u64,
) -> Result<Option<(f64, Vec<f64>)>> {
    let n = a.nrows();
    let p = block.max(1).min(n);
    let d_max = (steps.max(1) * p).min(n);
    if n == 0 {
        return Ok(None);
    }
    let mut rng = SplitMix64::new(seed);
    let mut v = Mat::<f64>::with_capacity(n, d_max);
    let start = Mat::from_fn(n, p, |_, _| rng.normal());
    let norms: Vec<f64> = (0..p).map(|j| start.col(j).norm_l2()).collect();
    let empty = Mat::<f64>::zeros(n, 0);
    let (q0, _) = orthonormal_block(start, &norms, empty.as_ref(), empty.as_ref(), &mut rng);
    v.resize_with(n, p, |i, j| q0[(i, j)]);
    let mut d = p;
    while d + p <= d_max {
        let mut w = factor.solve(&v.as_ref().subcols(d - p, p).to_owned());
        let norms: Vec<f64> = (0..p).map(|j| w.col(j).norm_l2()).collect();
        project_out(&mut w, v.as_ref().subcols(0, d));
        let (q, _) =
            orthonormal_block(w, &norms, empty.as_ref(), v.as_ref().subcols(0, d), &mut rng);
        v.resize_with(n, d + p, |i, j| q[(i, j - d)]);
        d += p;
    }
    let basis = v.as_ref().subcols(0, d);
    let av = symmetric_times_dense(a, basis);
    let mut g = tmul(basis, av.as_ref());
    symmetrize(&mut g);
    let e = eigh(g.as_ref(), true, "the Rayleigh-Ritz matrix")?;
    let Some(&theta) = e.values.first() else {
        return Ok(None);
    };
    let y = e.vectors.as_ref().expect("vectors were asked for");
    let x = mul(basis, y.as_ref().subcols(0, 1));
    let norm = x.col(0).norm_l2();
    if !(norm > 0.0) || !theta.is_finite() {
        return Ok(None);
    }
    Ok(Some((theta, (0..n).map(|i| x[(i, 0)] / norm).collect())))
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
    let n = a.nrows();
    let mut k = start.max(1).min(n);
    loop {
        let spec = lowest_eigenpairs(a, k, opts)?;
        let count = count_zeros(&spec.values, tolerance, clear_ratio);
        if count.count < spec.values.len() || k == n {
            return Ok((count, spec));
        }
        k = (2 * k).min(n);
    }
}

/// R R^T (M x M, both triangles) from the sparse R: the sum over the columns of R of their outer
/// products.
pub fn sparse_outer_gram(r: &SparseColMat<usize, f64>) -> Result<SparseColMat<usize, f64>> {
    let (sym, vals) = r.parts();
    let mut t = Vec::new();
    for j in 0..r.ncols() {
        let range = sym.col_ptr()[j]..sym.col_ptr()[j + 1];
        for a in range.clone() {
            for b in range.clone() {
                t.push(Triplet::new(sym.row_idx()[a], sym.row_idx()[b], vals[a] * vals[b]));
            }
        }
    }
    SparseColMat::try_new_from_triplets(r.nrows(), r.nrows(), &t)
        .map_err(|_| numerical("building R R^T"))
}

/// The largest |eigenvalue| of the symmetric sparse matrix `a`, estimated by `iterations` steps of
/// power iteration from a seeded random start (a lower bound that converges to it; a few dozen
/// steps give it to a few digits, enough for ratios of spectral scales).
pub fn largest_magnitude(a: &SparseColMat<usize, f64>, iterations: usize, seed: u64) -> f64 {
    let n = a.nrows();
    if n == 0 {
        return 0.0;
    }
    let mut rng = SplitMix64::new(seed);
    let mut x: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
    let mut estimate = 0.0;
    for _ in 0..iterations {
        let norm = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm == 0.0 {
            return 0.0;
        }
        x.iter_mut().for_each(|v| *v /= norm);
        let y = symmetric_times_vec(a, &x);
        estimate = y.iter().map(|v| v * v).sum::<f64>().sqrt();
        x = y;
    }
    estimate
}
