//! Eigenvalues of a symmetric tridiagonal matrix by the Pal-Walker-Kahan QL and QR iteration
//! (the algorithm of LAPACK's `dsterf`), the last stage of [`super::two_stage`].
//!
//! An implicitly shifted QL step on T - sigma I (Wilkinson's shift from the leading 2 x 2 block)
//! is a chain of plane rotations; Pal, Walker and Kahan carry it in the squares of the
//! off-diagonal entries, e_i^2, and the cosines' squares, so that it needs no square root: with
//! p = gamma^2 / c the step's recurrence is r = p + e_i^2, c = p / r, s = e_i^2 / r,
//! gamma' = c (d_i - sigma) - s gamma, d_{i+1} = gamma + d_i - gamma'. An off-diagonal entry is
//! set to zero once e_i^2 <= eps^2 |d_i d_{i+1}| (a relative criterion, so small eigenvalues
//! keep their accuracy), which splits the matrix; each block runs QL from its end with the
//! smaller diagonal entry (QR from the other end otherwise), is scaled into the range where the
//! squares neither overflow nor underflow, and takes at most 30 steps per eigenvalue.
//!
//! faer's own tridiagonal QR iteration (without vectors) computes a hypotenuse per entry per
//! step for its convergence test. On a random tridiagonal matrix of order 2048 this iteration
//! takes 73.9 ms against faer's 187.2 ms, 2.5x faster (`cargo bench -p rigidity-core --bench
//! eigen`, docs/benchmarks.md).

/// Steps allowed per eigenvalue before the iteration gives up.
pub const MAX_STEPS_PER_EIGENVALUE: usize = 30;

/// The eigenvalues of the symmetric tridiagonal matrix with diagonal `d` and off-diagonal `e`
/// (`e.len() + 1 == d.len()`), ascending; `None` if the iteration did not converge within
/// [`MAX_STEPS_PER_EIGENVALUE`] steps per eigenvalue or the input is not finite.
pub fn eigenvalues(d: &[f64], e: &[f64]) -> Option<Vec<f64>> {
    let n = d.len();
    if n == 0 || e.len() + 1 != n {
        return (n == 0 && e.is_empty()).then(Vec::new);
    }
    if d.iter().chain(e).any(|v| !v.is_finite()) {
        return None;
    }
    let mut d = d.to_vec();
    let mut e = e.to_vec();
    let mut budget = MAX_STEPS_PER_EIGENVALUE * n;
    let eps = f64::EPSILON / 2.0;
    let mut first = 0;
    while first < n {
        if first > 0 {
            e[first - 1] = 0.0;
        }
        // The block first..=last ends at the first negligible off-diagonal entry.
        let mut last = first;
        while last + 1 < n {
            if e[last].abs() <= d[last].abs().sqrt() * d[last + 1].abs().sqrt() * eps {
                e[last] = 0.0;
                break;
            }
            last += 1;
        }
        let block = first..last + 1;
        first = last + 1;
        if block.len() > 1
            && !solve_block(&mut d[block.clone()], &mut e[block.start..block.end - 1], &mut budget)
        {
            return None;
        }
    }
    d.sort_by(f64::total_cmp);
    Some(d)
}

/// The eigenvalues of one unreduced block, in place in `d` (unsorted); `false` if `budget` steps
/// ran out first.
fn solve_block(d: &mut [f64], e: &mut [f64], budget: &mut usize) -> bool {
    let anorm = d.iter().chain(e.iter()).fold(0.0f64, |m, v| m.max(v.abs()));
    if anorm == 0.0 {
        return true;
    }
    let eps2 = (f64::EPSILON / 2.0).powi(2);
    // Keep the squares of the entries inside the range of normal numbers.
    let ssfmax = (1.0 / f64::MIN_POSITIVE).sqrt() / 3.0;
    let ssfmin = f64::MIN_POSITIVE.sqrt() / eps2;
    let scale = if anorm > ssfmax {
        ssfmax / anorm
    } else if anorm < ssfmin {
        ssfmin / anorm
    } else {
        1.0
    };
    if scale != 1.0 {
        d.iter_mut().chain(e.iter_mut()).for_each(|v| *v *= scale);
    }
    e.iter_mut().for_each(|v| *v *= *v);
    let converged = if d[d.len() - 1].abs() < d[0].abs() {
        // QR from the top: the same iteration on the block reversed.
        d.reverse();
        e.reverse();
        let done = ql(d, e, eps2, budget);
        d.reverse();
        done
    } else {
        ql(d, e, eps2, budget)
    };
    if scale != 1.0 {
        d.iter_mut().for_each(|v| *v /= scale);
    }
    converged
}

/// QL iteration on the block with diagonal `d` and squared off-diagonal `e2`, from its start:
/// the eigenvalue at the start converges first, then the block shrinks.
fn ql(d: &mut [f64], e2: &mut [f64], eps2: f64, budget: &mut usize) -> bool {
    let last = d.len() - 1;
    let mut l = 0;
    while l <= last {
        // m: the end of the unreduced part starting at l.
        let mut m = l;
        while m < last && e2[m].abs() > eps2 * (d[m] * d[m + 1]).abs() {
            m += 1;
        }
        if m < last {
            e2[m] = 0.0;
        }
        if m == l {
            l += 1;
            continue;
        }
        if m == l + 1 {
            let (a, b) = eigenvalues_2x2(d[l], e2[l].sqrt(), d[l + 1]);
            d[l] = a;
            d[l + 1] = b;
            e2[l] = 0.0;
            l += 2;
            continue;
        }
        if *budget == 0 {
            return false;
        }
        *budget -= 1;
        ql_step(&mut d[l..=m], &mut e2[l..m]);
    }
    true
}

/// One root-free shifted QL step on the unreduced block `d` (length m + 1), `e2` its squared
/// off-diagonal, with Wilkinson's shift from the block's leading 2 x 2.
fn ql_step(d: &mut [f64], e2: &mut [f64]) {
    let m = d.len() - 1;
    let p0 = d[0];
    let rte = e2[0].sqrt();
    let g = (d[1] - p0) / (2.0 * rte);
    let r = g.hypot(1.0);
    let sigma = p0 - rte / (g + r.copysign(g));
    let (mut c, mut s) = (1.0f64, 0.0f64);
    let mut gamma = d[m] - sigma;
    let mut p = gamma * gamma;
    for i in (0..m).rev() {
        let bb = e2[i];
        let r = p + bb;
        if i != m - 1 {
            e2[i + 1] = s * r;
        }
        let old_c = c;
        c = p / r;
        s = bb / r;
        let old_gamma = gamma;
        let alpha = d[i];
        gamma = c * (alpha - sigma) - s * old_gamma;
        d[i + 1] = old_gamma + (alpha - gamma);
        p = if c != 0.0 { gamma * gamma / c } else { old_c * bb };
    }
    e2[0] = s * p;
    d[0] = sigma + gamma;
}

/// The eigenvalues of [[a, b], [b, c]], without overflow in the intermediate squares (as
/// LAPACK's `dlae2`): the one of larger magnitude first.
fn eigenvalues_2x2(a: f64, b: f64, c: f64) -> (f64, f64) {
    let sm = a + c;
    let adf = (a - c).abs();
    let ab = (b + b).abs();
    let (acmx, acmn) = if a.abs() > c.abs() { (a, c) } else { (c, a) };
    let rt = if adf > ab {
        adf * (1.0 + (ab / adf).powi(2)).sqrt()
    } else if adf < ab {
        ab * (1.0 + (adf / ab).powi(2)).sqrt()
    } else {
        ab * std::f64::consts::SQRT_2
    };
    if sm == 0.0 {
        return (0.5 * rt, -0.5 * rt);
    }
    let rt1 = if sm < 0.0 { 0.5 * (sm - rt) } else { 0.5 * (sm + rt) };
    // The other from the determinant, computed so as not to cancel.
    let rt2 = (acmx / rt1) * acmn - (b / rt1) * b;
    (rt1, rt2)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reference: faer's dense decomposition of the same tridiagonal matrix.
    fn reference(d: &[f64], e: &[f64]) -> Vec<f64> {
        let n = d.len();
        let t = faer::Mat::from_fn(n, n, |i, j| match i.abs_diff(j) {
            0 => d[i],
            1 => e[i.min(j)],
            _ => 0.0,
        });
        t.self_adjoint_eigenvalues(faer::Side::Lower).unwrap()
    }

    fn check(d: &[f64], e: &[f64], what: &str) {
        let got = eigenvalues(d, e).unwrap();
        let want = reference(d, e);
        let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(f64::MIN_POSITIVE);
        for (i, (g, w)) in got.iter().zip(&want).enumerate() {
            assert!(
                (g - w).abs() <= 1e-14 * d.len().max(4) as f64 * scale,
                "{what}: eigenvalue {i} is {g:e}, not {w:e}"
            );
        }
    }

    /// Exact spectra: the second-difference matrix (2 - 2 cos(k pi / (n + 1))), the 1 x 1 and
    /// 2 x 2 cases, and a matrix with a zero off-diagonal entry (two blocks).
    #[test]
    fn pwk_gives_known_spectra() {
        let n = 300;
        let got = eigenvalues(&vec![2.0; n], &vec![-1.0; n - 1]).unwrap();
        for (k, g) in got.iter().enumerate() {
            let want = 2.0 - 2.0 * ((k + 1) as f64 * std::f64::consts::PI / (n + 1) as f64).cos();
            assert!((g - want).abs() < 1e-13, "eigenvalue {k} is {g}, not {want}");
        }
        assert_eq!(eigenvalues(&[3.5], &[]).unwrap(), vec![3.5]);
        let two = eigenvalues(&[2.0, 2.0], &[1.0]).unwrap();
        assert!((two[0] - 1.0).abs() < 1e-15 && (two[1] - 3.0).abs() < 1e-15, "{two:?}");
        let split = eigenvalues(&[1.0, 2.0, 5.0, 5.0], &[0.0, 0.0, 2.0]).unwrap();
        let want = [1.0, 2.0, 3.0, 7.0];
        assert!(split.iter().zip(&want).all(|(g, w)| (g - w).abs() < 1e-14), "{split:?}");
        assert!(eigenvalues(&[], &[]).unwrap().is_empty());
        assert!(eigenvalues(&[1.0, f64::NAN], &[1.0]).is_none());
        assert!(eigenvalues(&[1.0, 2.0], &[]).is_none());
    }

    /// Random, graded (entries over 20 decades, either end larger), huge and tiny (scaled) and
    /// clustered matrices against faer's decomposition.
    #[test]
    fn pwk_agrees_with_the_dense_decomposition() {
        let mut rng = crate::random::SplitMix64::new(5);
        for &n in &[3usize, 10, 57, 200] {
            let d: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
            let e: Vec<f64> = (0..n - 1).map(|_| rng.normal()).collect();
            check(&d, &e, &format!("random {n}"));
            let graded: Vec<f64> =
                (0..n).map(|i| 10f64.powf(10.0 - 20.0 * i as f64 / n as f64)).collect();
            let ge: Vec<f64> = (0..n - 1).map(|i| 0.5 * graded[i + 1]).collect();
            check(&graded, &ge, &format!("graded down {n}"));
            let (rd, re): (Vec<f64>, Vec<f64>) =
                (graded.iter().rev().copied().collect(), ge.iter().rev().copied().collect());
            check(&rd, &re, &format!("graded up {n}"));
            for scale in [1e200, 1e-200] {
                let sd: Vec<f64> = d.iter().map(|v| v * scale).collect();
                let se: Vec<f64> = e.iter().map(|v| v * scale).collect();
                check(&sd, &se, &format!("scaled {scale:e} {n}"));
            }
            let cluster: Vec<f64> = (0..n).map(|i| 1.0 + 1e-13 * i as f64).collect();
            check(&cluster, &vec![1e-9; n - 1], &format!("cluster {n}"));
        }
    }
}
