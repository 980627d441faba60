//! Prestress stability of a tensegrity: a positive definite combination of the self stresses
//! that is proper on the one-sided constraints.
//!
//! A one-sided constraint (a cable, a contact) carries stress of one sign only: the stress on its
//! row must be >= 0. A tensegrity is prestress stable when some self stress w = sum_I c_I S_I is
//! proper (w_r >= 0 on every one-sided row r) and sum_I c_I Q_I is positive definite on the
//! nontrivial zero modes (Connelly and Whiteley, "Second-order rigidity and prestress stability
//! for tensegrity frameworks", SIAM J. Discrete Math. 9, 1996). With a_r the row r of S, so that
//! a_r . c = w_r, the best proper combination is
//!
//!   max phi(c) = lambda_min(sum_I c_I Q_I)  over |c| <= 1 with a_r . c >= 0 for every r.
//!
//! phi is concave, and each evaluation at c, with lowest eigenvector u, gives the plane
//! phi(c') <= c' . s with s_I = u^T Q_I u (Kelley's cutting planes, as in the unconstrained
//! search). Over the planes found and the cone, by minimax (the Lagrangian of A c >= 0 adds
//! mu^T A c with mu >= 0),
//!
//!   max_{|c| <= 1, A c >= 0} min_i c . s_i = min { |w| : w in conv{s_i} + cone{a_r} },
//!
//! reached at c = w / |w| where w != 0. That c is proper: w is the point nearest the origin of a
//! set holding w + t a_r for every t >= 0, so a_r . w >= 0. The next plane is taken there, and |w|
//! bounds the maximum from above: where it falls below the tolerance, no proper combination has
//! lambda_min above it. The nearest point is a nonnegative least-squares problem,
//! min |S lambda + A^T mu| over lambda >= 0 with sum lambda = 1 and mu >= 0, solved by Lawson and
//! Hanson's active-set method ("Solving least squares problems", 1974, ch. 23) with the sum as a
//! heavily weighted extra row; lambda is then rescaled to sum to 1 exactly, which keeps w in the
//! set.

use faer::linalg::solvers::SolveLstsq;
use faer::Mat;

use super::planes::lambda_min;
use super::quad;
use crate::error::Result;

/// What the proper search found.
#[derive(Debug, Clone, PartialEq)]
pub struct ProperSearch {
    /// Coefficients c over the forms with a_r . c >= 0 on every one-sided row, and
    /// lambda_min(sum c_I Q_I) > 0: the tensegrity's certificate.
    pub certificate: Option<(Vec<f64>, f64)>,
    /// No proper unit combination has lambda_min above this (absolute, like the forms).
    pub bound: f64,
}

/// The best proper combination of `forms` (k of them), where `signs` holds each one-sided row's
/// a_r (k entries: the row of S). `tol` is the absolute size below which lambda_min counts as
/// zero.
pub fn proper_combination(
    forms: &[Mat<f64>],
    signs: &[Vec<f64>],
    tol: f64,
) -> Result<ProperSearch> {
    let k = forms.len();
    let mut atoms: Vec<Vec<f64>> = Vec::new();
    let mut best: Option<(Vec<f64>, f64)> = None;
    let proper = |c: &[f64]| {
        signs.iter().all(|a| {
            let size = a.iter().map(|x| x.abs()).fold(0.0, f64::max);
            a.iter().zip(c).map(|(x, y)| x * y).sum::<f64>() >= -1e-12 * size
        })
    };
    let probe = |c: Vec<f64>,
                 atoms: &mut Vec<Vec<f64>>,
                 best: &mut Option<(Vec<f64>, f64)>|
     -> Result<()> {
        let (v, u) = lambda_min(forms, &c)?;
        atoms.push(forms.iter().map(|f| quad(f, &u)).collect());
        if proper(&c) && best.as_ref().is_none_or(|b| v > b.1) {
            *best = Some((c, v));
        }
        Ok(())
    };
    for j in 0..k {
        for sign in [1.0, -1.0] {
            let mut c = vec![0.0; k];
            c[j] = sign;
            probe(c, &mut atoms, &mut best)?;
        }
    }
    let mut bound = f64::INFINITY;
    for _ in 0..200 {
        let w = nearest_point(&atoms, signs);
        bound = w.iter().map(|x| x * x).sum::<f64>().sqrt();
        let found = best.as_ref().map_or(f64::NEG_INFINITY, |b| b.1);
        if bound <= tol || found > tol || found >= bound * (1.0 - 1e-9) {
            break;
        }
        probe(w.iter().map(|x| x / bound).collect(), &mut atoms, &mut best)?;
    }
    let certificate = best.filter(|b| b.1 > tol);
    Ok(ProperSearch { certificate, bound })
}

/// The point of conv{atoms} + cone{signs} nearest the origin, with a_r . w >= 0 for every sign
/// row a_r ([`proper_side`]).
fn nearest_point(atoms: &[Vec<f64>], signs: &[Vec<f64>]) -> Vec<f64> {
    let w = nearest_point_solved(atoms, signs);
    proper_side(w, signs)
}

/// The nearest point w satisfies a_r . w >= 0 exactly (w + t a_r is in the set for t >= 0), but
/// the solve's rounding, relative to |w|, can leave a_r . w slightly negative, and w / |w| is
/// then improper by as much. Adding t a_r with t = -a_r . w / |a_r|^2 (for each such row, twice
/// over, since one row's step can move another's product) keeps w in the set and on the proper
/// side, moving it by the rounding alone.
fn proper_side(mut w: Vec<f64>, signs: &[Vec<f64>]) -> Vec<f64> {
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    for _ in 0..2 {
        for a in signs {
            let (aw, aa) = (dot(a, &w), dot(a, a));
            if aw < 0.0 && aa > 0.0 {
                let t = -aw / aa;
                w.iter_mut().zip(a).for_each(|(wi, ai)| *wi += t * ai);
            }
        }
    }
    w
}

/// [`nearest_point`] as the least-squares solve gives it.
fn nearest_point_solved(atoms: &[Vec<f64>], signs: &[Vec<f64>]) -> Vec<f64> {
    let k = atoms[0].len();
    let scale = atoms.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs())).max(f64::MIN_POSITIVE);
    let rho = 1e4 * scale;
    let cols: Vec<&Vec<f64>> = atoms.iter().chain(signs).collect();
    let m = Mat::from_fn(k + 1, cols.len(), |i, j| {
        if i < k {
            cols[j][i]
        } else if j < atoms.len() {
            rho
        } else {
            0.0
        }
    });
    let mut b = vec![0.0; k + 1];
    b[k] = rho;
    let x = nnls(&m, &b);
    let sum: f64 = x[..atoms.len()].iter().sum();
    let sum = if sum > 0.0 { sum } else { 1.0 };
    (0..k).map(|i| cols.iter().zip(&x).map(|(c, xj)| c[i] * xj).sum::<f64>() / sum).collect()
}

/// min |M x - b| over x >= 0, by Lawson and Hanson's active-set method.
fn nnls(m: &Mat<f64>, b: &[f64]) -> Vec<f64> {
    let (rows, n) = (m.nrows(), m.ncols());
    let mut x = vec![0.0; n];
    let mut passive = vec![false; n];
    let tol = 1e-13 * m.norm_max() * b.iter().fold(0.0f64, |a, v| a.max(v.abs())).max(1.0);
    for _ in 0..3 * n + 10 {
        let r: Vec<f64> =
            (0..rows).map(|i| b[i] - (0..n).map(|j| m[(i, j)] * x[j]).sum::<f64>()).collect();
        let grad: Vec<f64> = (0..n).map(|j| (0..rows).map(|i| m[(i, j)] * r[i]).sum()).collect();
        let Some(t) = (0..n)
            .filter(|&j| !passive[j] && grad[j] > tol)
            .max_by(|&i, &j| grad[i].total_cmp(&grad[j]))
        else {
            break;
        };
        passive[t] = true;
        for _ in 0..n + 1 {
            let set: Vec<usize> = (0..n).filter(|&j| passive[j]).collect();
            if set.len() > rows {
                return x;
            }
            let sub = Mat::from_fn(rows, set.len(), |i, j| m[(i, set[j])]);
            let z = sub.qr().solve_lstsq(Mat::from_fn(rows, 1, |i, _| b[i]));
            if (0..set.len()).all(|l| z[(l, 0)] > 0.0) {
                x.iter_mut().for_each(|v| *v = 0.0);
                set.iter().enumerate().for_each(|(l, &j)| x[j] = z[(l, 0)]);
                break;
            }
            // Step from x towards z until the first passive entry reaches zero; drop it.
            let alpha = set
                .iter()
                .enumerate()
                .filter(|(l, _)| z[(*l, 0)] <= 0.0)
                .map(|(l, &j)| x[j] / (x[j] - z[(l, 0)]))
                .fold(f64::INFINITY, f64::min);
            for (l, &j) in set.iter().enumerate() {
                x[j] += alpha * (z[(l, 0)] - x[j]);
                if x[j] <= 1e-15 {
                    x[j] = 0.0;
                    passive[j] = false;
                }
            }
        }
    }
    x
}
