//! Dense kernels on blocks of vectors: products, projections, and the orthonormalisation of a
//! new block against earlier ones (Cholesky QR twice where it is well conditioned, Householder
//! otherwise).

use super::*;

/// Below this many multiply-adds a product runs on one thread: the products of a tall basis with
/// a thin block are too small for the synchronisation of a parallel product to pay (measured: the
/// Lanczos iteration on 8 x 10^4 dofs, 3.6 x 10^7 multiply-adds a projection, ran 3x faster
/// sequentially). Above it they are bound by memory, which two threads read faster than one: on
/// 4 x 10^5 dofs a basis of 112 vectors times a block of 4 (1.8 x 10^8) is 3x faster on the
/// two-thread pool than on one.
pub(super) const PARALLEL_FLOPS: usize = 50_000_000;

pub(super) fn par_for(flops: usize) -> faer::Par {
    if flops >= PARALLEL_FLOPS {
        faer::get_global_parallelism()
    } else {
        faer::Par::Seq
    }
}

/// a b.
pub(super) fn mul(a: faer::MatRef<'_, f64>, b: faer::MatRef<'_, f64>) -> Mat<f64> {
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
pub(super) fn tmul(a: faer::MatRef<'_, f64>, b: faer::MatRef<'_, f64>) -> Mat<f64> {
    mul(a.transpose(), b)
}

/// x minus its projection on the orthonormal columns of q, twice (classical Gram-Schmidt with
/// reorthogonalisation): the coefficients of the two passes, summed.
pub(super) fn project_out(x: &mut Mat<f64>, q: faer::MatRef<'_, f64>) -> Mat<f64> {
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
pub(super) fn orthonormal_block(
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
pub(super) const CHOLESKY_QR_ANGLE: f64 = 1e-4;

/// W = Q R by Cholesky QR, twice (CholQR2): the Gram matrix W^T W = R1^T R1 by Cholesky, Q1 = W
/// R1^-1, and again from Q1, so Q = Q1 R2^-1 and R = R2 R1. Two products with W per pass, where
/// a Householder QR of a tall block reads it column by column (a thin QR of 4 x 10^5 x 4 took 43
/// ms, most of the orthonormalisation's time). `None` when some column is too close to the span
/// of the ones before it ([`CHOLESKY_QR_ANGLE`]) or has lost its norm to the projections (as the
/// Householder path judges it): that path then replaces it.
pub(super) fn cholesky_qr2(w: &Mat<f64>, norms_before: &[f64]) -> Option<(Mat<f64>, Mat<f64>)> {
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
