//! The shift sigma of the shift-inverted operator: just below the lowest eigenvalue, found by
//! trial factorisations, a short Lanczos estimate and bisection, and the second shift inside an
//! indefinite spectrum where an LDL^T inertia counts the eigenvalues below it.

use super::*;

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
pub(super) fn inertia_shift(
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
pub(super) const ESTIMATE_STEPS: (usize, usize) = (80, 160);

/// Steps between the estimate's checks of its bound, once past the fewest.
pub(super) const ESTIMATE_CHECK: usize = 10;

/// The lowest eigenvalue of the symmetric `a` estimated by Lanczos on `a` itself (three-term
/// recurrence, no reorthogonalisation, from a seeded random start): the lowest Ritz value theta
/// and its residual bound |beta_m y_m| (an eigenvalue lies within it of theta; for a converged
/// theta, the lowest one, which is at most theta). `steps.0` steps, then more, `steps.1` in all
/// at most, until the bound is at most `target`; the first estimate that meets it is returned,
/// before the loss of orthogonality of a long recurrence (ghost copies of theta) can spoil it.
/// `None` if the recurrence breaks down.
pub(super) fn lowest_estimate(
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
