//! A direction of negative curvature for Newton's method: a few Krylov blocks of the
//! shift-inverted operator and one Rayleigh-Ritz step.

use super::*;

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
