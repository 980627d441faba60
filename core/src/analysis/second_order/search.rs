//! The search for a common zero of the forms, z^T Q_J z = 0 for every J on the unit sphere, where
//! no theorem or homotopy decides: Levenberg-Marquardt from the forms' null directions and seeded
//! random starts.

use faer::Mat;

use super::planes::LARGE_ZERO_MODE_SPACE;
use super::{apply, dot, normalize, null_direction, SecondOrderOptions};
use crate::random::SplitMix64;

/// Search for a unit z with z^T Q_J z = 0 for all J: Levenberg-Marquardt on the residuals
/// r_J = z^T Q_J z in the tangent space of the sphere, from the eigenvectors of the forms and
/// seeded random starts. Returns the point of smallest residual and the number of starts run.
pub(super) fn common_zero(
    forms: &[Mat<f64>],
    tol: f64,
    opts: &SecondOrderOptions,
) -> (Option<Vec<f64>>, usize) {
    let m = forms[0].nrows();
    let norm2 = |r: &[f64]| r.iter().map(|x| x * x).sum::<f64>();
    let mut rng = SplitMix64::new(opts.seed ^ 0xC0FFEE);
    let mut starts: Vec<Vec<f64>> = Vec::new();
    for f in forms {
        if let Ok(z) = null_direction(f, tol) {
            starts.push(z);
        }
    }
    // Each start costs hundreds of O(k m^2) iterations: fewer random starts on a large space.
    let random = if m > LARGE_ZERO_MODE_SPACE { opts.starts.min(8) } else { opts.starts };
    starts.extend((0..random).map(|_| normalize((0..m).map(|_| rng.normal()).collect())));
    let mut best: Option<(f64, Vec<f64>)> = None;
    let mut run = 0;
    for z0 in starts {
        run += 1;
        let (z, r) = levenberg_marquardt(forms, z0, tol);
        let n = norm2(&r).sqrt();
        if best.as_ref().is_none_or(|b| n < b.0) {
            best = Some((n, z));
        }
        if n <= 1e-8 * tol {
            break;
        }
    }
    (best.map(|b| b.1), run)
}

/// One start of [`common_zero`]'s search: the point reached from `z` and its residuals. Each
/// step needs the products Q_J z, which give both the residuals z^T Q_J z and the tangent
/// Jacobian (rows 2 Q_J z projected orthogonal to z); an accepted trial's products are the next
/// step's.
fn levenberg_marquardt(forms: &[Mat<f64>], mut z: Vec<f64>, tol: f64) -> (Vec<f64>, Vec<f64>) {
    let (m, k) = (z.len(), forms.len());
    let products = |z: &[f64]| -> Vec<Vec<f64>> { forms.iter().map(|f| apply(f, z)).collect() };
    let residuals =
        |z: &[f64], q: &[Vec<f64>]| -> Vec<f64> { q.iter().map(|g| dot(z, g)).collect() };
    let norm2 = |r: &[f64]| r.iter().map(|x| x * x).sum::<f64>();
    let mut q = products(&z);
    let mut r = residuals(&z, &q);
    let mut mu = 1e-3;
    // Near a degenerate common zero (where the Jacobian vanishes, as for semi-definite forms)
    // the iteration converges linearly, so run well past the acceptance tolerance.
    for _ in 0..500 {
        if norm2(&r).sqrt() <= 1e-8 * tol {
            break;
        }
        let jrows: Vec<Vec<f64>> = q
            .iter()
            .map(|qz| {
                let gz = 2.0 * dot(qz, &z);
                qz.iter().zip(&z).map(|(a, b)| 2.0 * a - gz * b).collect()
            })
            .collect();
        // Minimum-norm step: dz = -J^T (J J^T + mu I)^{-1} r.
        let jjt =
            Mat::from_fn(k, k, |a, b| dot(&jrows[a], &jrows[b]) + if a == b { mu } else { 0.0 });
        let Some(y) = solve_spd(&jjt, &r) else { break };
        let dz: Vec<f64> =
            (0..m).map(|i| -(0..k).map(|a| jrows[a][i] * y[a]).sum::<f64>()).collect();
        let trial = normalize(z.iter().zip(&dz).map(|(a, b)| a + b).collect());
        let qt = products(&trial);
        let rt = residuals(&trial, &qt);
        if norm2(&rt) < norm2(&r) {
            (z, q, r) = (trial, qt, rt);
            mu = (mu * 0.3).max(1e-15);
        } else {
            mu *= 10.0;
            if mu > 1e12 {
                break;
            }
        }
    }
    (z, r)
}

/// Solve A y = b for a small symmetric positive definite A by faer's dense Cholesky; `None`
/// where A is not positive definite.
fn solve_spd(a: &Mat<f64>, b: &[f64]) -> Option<Vec<f64>> {
    use faer::linalg::solvers::Solve;
    let llt = a.as_ref().llt(faer::Side::Lower).ok()?;
    let y = llt.solve(Mat::from_fn(b.len(), 1, |i, _| b[i]));
    Some((0..b.len()).map(|i| y[(i, 0)]).collect())
}
