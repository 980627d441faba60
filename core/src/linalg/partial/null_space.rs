//! The null space of a positive semidefinite sparse matrix whose spectrum is known, by inverse
//! subspace iteration.
//!
//! The eigenvalues of A (a values-only decomposition) say how many are zero, d, the largest of
//! them, lambda_z, and the smallest nonzero one, lambda_n. A block X of d - t vectors orthogonal
//! to t known null vectors T (the trivial motions) is mapped to (A + sigma I)^-1 X, with T
//! projected out and each column rescaled, until it spans the rest of the null space. The
//! component of X along an eigenvector with eigenvalue lambda shrinks relative to the null space
//! by (lambda_z + sigma) / (lambda + sigma) <= rho = (lambda_z + sigma) / (lambda_n + sigma) per
//! step. With sigma = sqrt(z lambda_n), z = max(lambda_z, eps lambda_max), rho is about
//! sqrt(z / lambda_n), and log(eps / 10 d) / log(rho) steps take a random start (whose share of
//! the null space has a smallest singular value of about 1/d) to rounding: 13 steps at a gap
//! lambda_n / lambda_z of 10^3, 3 at the 10^13 of a network's zero modes. One sparse Cholesky
//! factorisation of A + sigma I serves every step; the block is orthonormalised once, at the end
//! (Householder QR).
//!
//! The result is checked with A itself. For orthonormal columns Q, |A Q|_F bounds every Ritz
//! value x^T A x (|x| = 1), so |A Q|_F below the zero tolerance says every direction of span(Q)
//! is a zero mode by the count's criterion. And |A q| >= lambda_n sin theta for a unit q at angle
//! theta to the null space, so the largest angle between span(Q) and the null space has
//! sin theta <= |A Q|_F / lambda_n. A basis exact but for rounding has |A Q|_F of about
//! sqrt(d) (lambda_z + c eps lambda_max), with c some 10 for the null vectors of a dense
//! eigendecomposition and 40 to 80 for this iteration (1000-vertex networks and vertex models,
//! rings); the basis is accepted up to c = [`ROUNDING`], so that its angle to the null space is
//! within a small factor of a dense eigendecomposition's. Where a check fails (the gap is not
//! clear enough to converge in [`MAX_STEPS`] steps, the factorisation fails or fills more than
//! a quarter of the dense matrix, or the residual is above rounding), `None`: the caller takes
//! the null space from a dense eigendecomposition.

use faer::sparse::SparseColMat;
use faer::{Mat, MatRef};

use crate::linalg::cholesky::ShiftedCholesky;
use crate::linalg::eigen::symmetric_times_dense;
use crate::random::SplitMix64;

/// Most inverse-iteration steps tried.
pub const MAX_STEPS: usize = 40;

/// The most rounding accepted in the basis, as c in |A Q|_F <= sqrt(d) (lambda_z + c eps
/// lambda_max) (see the module docs).
pub const ROUNDING: f64 = 256.0;

/// What the values-only spectrum says about A's null space.
#[derive(Debug, Clone, Copy)]
pub struct NullSpectrum {
    /// d, the number of eigenvalues below the zero tolerance.
    pub dim: usize,
    /// The zero tolerance.
    pub tolerance: f64,
    /// lambda_z, the largest |eigenvalue| counted as zero.
    pub largest_zero: f64,
    /// lambda_n, the smallest eigenvalue counted as nonzero.
    pub smallest_nonzero: f64,
    /// The largest eigenvalue.
    pub largest: f64,
}

/// An orthonormal basis of the null space of the symmetric positive semidefinite `a` (both
/// triangles stored) orthogonal to the orthonormal columns of `known` (null vectors of `a`):
/// `spec.dim - known.ncols()` columns, or `None` where the iteration cannot certify them (see the
/// module docs), which it is too where `spec.dim` is not below `a.nrows()` or not at least
/// `known.ncols()`.
pub fn null_space(
    a: &SparseColMat<usize, f64>,
    spec: &NullSpectrum,
    known: MatRef<'_, f64>,
    seed: u64,
) -> Option<Mat<f64>> {
    let n = a.nrows();
    if spec.dim >= n {
        return None;
    }
    let d = spec.dim.checked_sub(known.ncols())?;
    if d == 0 {
        return Some(Mat::zeros(n, 0));
    }
    let z = spec.largest_zero.max(f64::EPSILON * spec.largest);
    let sigma = (z * spec.smallest_nonzero).sqrt();
    let rho = (z + sigma) / (spec.smallest_nonzero + sigma);
    if !(rho < 0.5 && sigma > 0.0) {
        return None;
    }
    // The random start's share of the null space has a smallest singular value of about 1/d.
    let steps = ((f64::EPSILON / (10.0 * d as f64)).ln() / rho.ln()).ceil() as usize;
    if steps > MAX_STEPS {
        return None;
    }
    // A factor denser than a quarter of the dense matrix is no sparse factor to iterate with.
    let mut chol = ShiftedCholesky::new(a, None).ok()?;
    if chol.factor_len() > n * n / 4 {
        return None;
    }
    let factor = chol.factor(-sigma)?;
    let mut rng = SplitMix64::new(seed);
    let mut x = Mat::from_fn(n, d, |_, _| rng.normal());
    for _ in 0..steps {
        project_out_and_scale(&mut x, known);
        x = factor.solve(&x);
    }
    project_out_and_scale(&mut x, known);
    let q = x.qr().compute_thin_Q();
    let aq = symmetric_times_dense(a, q.as_ref());
    let residual = aq.norm_l2();
    let rounding = (d as f64).sqrt() * (spec.largest_zero + ROUNDING * f64::EPSILON * spec.largest);
    let certified = residual < spec.tolerance && residual <= rounding;
    certified.then_some(q)
}

/// X minus its projection on the orthonormal columns of `t`, each column then scaled to unit
/// length (the inverse steps multiply the null space's share by about 1 / sigma).
fn project_out_and_scale(x: &mut Mat<f64>, t: MatRef<'_, f64>) {
    if t.ncols() > 0 {
        let c = t.transpose() * &*x;
        *x -= t * c;
    }
    for j in 0..x.ncols() {
        let norm = x.col(j).norm_l2();
        if norm > 0.0 {
            x.col_mut(j).iter_mut().for_each(|v| *v /= norm);
        }
    }
}
