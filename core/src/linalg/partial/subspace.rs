//! Block subspace iteration on the shift-inverted operator (see the family's documentation).

use super::*;

/// Block subspace iteration (see the module docs).
pub(super) fn subspace_iteration(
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
