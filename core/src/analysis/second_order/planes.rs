//! The largest lowest eigenvalue of a unit combination of the forms, and the dual certificate
//! that bounds it.
//!
//! phi(c) = lambda_min(sum_J c_J Q_J) is concave on the unit ball; its maximum decides prestress
//! stability (a positive maximum, with its combination, is the certificate). On a small
//! zero-mode space ([`LARGE_ZERO_MODE_SPACE`] or fewer modes) a circle scan (two forms) or a
//! projected supergradient ascent finds it; on a larger one, Kelley's cutting planes ([`planes`]),
//! whose minimum-norm point is also the dual certificate: a density matrix X on the zero modes
//! with every tr(Q_J X) small bounds phi from above ([`DualCertificate`]).

use faer::Mat;

use super::{normalize, quad, unit, SecondOrderOptions};
use crate::error::Result;
use crate::linalg::eigen::eigh;
use crate::random::SplitMix64;

/// sum_J c_J Q_J, column by column, the forms added in order.
pub(super) fn combine(forms: &[Mat<f64>], c: &[f64]) -> Mat<f64> {
    let m = forms[0].nrows();
    let mut out = Mat::<f64>::zeros(m, m);
    for (f, &w) in forms.iter().zip(c) {
        for j in 0..m {
            for (o, x) in out.col_as_slice_mut(j).iter_mut().zip(f.col_as_slice(j)) {
                *o += w * x;
            }
        }
    }
    out
}

/// The lowest eigenvalue of sum_J c_J Q_J and a unit eigenvector for it. On a large zero-mode
/// space, by the eigenvalues alone and inverse iteration ([`lowest_eigenvector`]), 1.6x faster
/// than the full decomposition at m = 1007.
pub(super) fn lambda_min(forms: &[Mat<f64>], c: &[f64]) -> Result<(f64, Vec<f64>)> {
    let a = combine(forms, c);
    let what = "a combination of self-stress forms";
    if a.nrows() > LARGE_ZERO_MODE_SPACE {
        let values = eigh(a.as_ref(), false, what)?.values;
        if let Some(u) = lowest_eigenvector(&a, &values) {
            return Ok((values[0], u));
        }
    }
    let e = eigh(a.as_ref(), true, what)?;
    let u = e.vectors.unwrap();
    Ok((e.values[0], (0..u.nrows()).map(|i| u[(i, 0)]).collect()))
}

/// A unit eigenvector of the symmetric `a` for the lowest of its eigenvalues `values`
/// (ascending), by inverse iteration: Cholesky of A - sigma I at sigma = lambda_0 - delta,
/// delta = 1e-10 max |lambda| (far above the eigenvalues' rounding, so the shifted matrix is
/// positive definite), at most four solves from a fixed start, stopped when
/// |A u - lambda_0 u| <= 1e-11 max |lambda| (rounding is near 1e-16 sqrt(m) of it). Each solve
/// shrinks the components beyond the lowest eigenvalue by delta / (lambda_k - sigma); where
/// lambda_0 is in a cluster the result lies in the cluster's span, which is what the cutting
/// planes need (any unit u gives a valid plane, phi(c') <= u^T (sum c'_J Q_J) u). `None` where
/// the shifted matrix is not positive definite or the residual is not reached.
fn lowest_eigenvector(a: &Mat<f64>, values: &[f64]) -> Option<Vec<f64>> {
    use faer::linalg::solvers::Solve;
    let m = a.nrows();
    let scale = values[0].abs().max(values[m - 1].abs());
    if scale == 0.0 {
        return None;
    }
    let mut shifted = a.clone();
    for i in 0..m {
        shifted[(i, i)] -= values[0] - 1e-10 * scale;
    }
    let llt = shifted.llt(faer::Side::Lower).ok()?;
    let mut rng = SplitMix64::new(0x5EED);
    let mut u = Mat::from_fn(m, 1, |_, _| rng.normal());
    for _ in 0..4 {
        u = llt.solve(&u);
        let n = u.norm_l2();
        if !(n.is_finite() && n > 0.0) {
            return None;
        }
        u /= faer::Scale(n);
        let r = a * &u - faer::Scale(values[0]) * &u;
        if r.norm_l2() <= 1e-11 * scale {
            return Some(u.col(0).iter().copied().collect());
        }
    }
    None
}

/// max over |c| = 1 of lambda_min(sum c_J Q_J) (the maximum over the ball, when positive, lies on
/// the sphere by homogeneity), for forms of largest spectral radius `fscale`. One form: c = +-1.
/// Two: a scan of the circle refined by golden sections. More: projected supergradient ascent
/// from the best of many directions, or on a large zero-mode space the cutting planes, which are
/// returned for the dual certificate to reuse.
pub(super) fn max_min_eigenvalue(
    forms: &[Mat<f64>],
    fscale: f64,
    opts: &SecondOrderOptions,
) -> Result<(Vec<f64>, f64, Option<Planes>)> {
    let k = forms.len();
    if k > 1 && forms[0].nrows() > LARGE_ZERO_MODE_SPACE {
        let p = planes(forms, opts.form_tol * fscale)?;
        return Ok((p.best.0.clone(), p.best.1, Some(p)));
    }
    let (c, v) = ascent(forms, opts)?;
    Ok((c, v, None))
}

/// [`max_min_eigenvalue`] on a small zero-mode space or for fewer than two forms.
fn ascent(forms: &[Mat<f64>], opts: &SecondOrderOptions) -> Result<(Vec<f64>, f64)> {
    let k = forms.len();
    if k == 1 {
        let (a, _) = lambda_min(forms, &[1.0])?;
        let (b, _) = lambda_min(forms, &[-1.0])?;
        return Ok(if a >= b { (vec![1.0], a) } else { (vec![-1.0], b) });
    }
    let eval = |c: &[f64]| lambda_min(forms, c).map(|r| r.0);
    if k == 2 {
        let n = 720;
        let mut best = (0.0, f64::NEG_INFINITY);
        for i in 0..n {
            let t = std::f64::consts::TAU * i as f64 / n as f64;
            let v = eval(&[t.cos(), t.sin()])?;
            if v > best.1 {
                best = (t, v);
            }
        }
        // Golden-section refinement on [t - h, t + h] (lambda_min is concave along the circle near
        // its maximum when positive; elsewhere this only sharpens the estimate).
        let h = std::f64::consts::TAU / n as f64;
        let (mut a, mut b) = (best.0 - h, best.0 + h);
        let g = 0.5 * (5f64.sqrt() - 1.0);
        for _ in 0..60 {
            let (x1, x2) = (b - g * (b - a), a + g * (b - a));
            if eval(&[x1.cos(), x1.sin()])? > eval(&[x2.cos(), x2.sin()])? {
                b = x2;
            } else {
                a = x1;
            }
        }
        let t = 0.5 * (a + b);
        let v = eval(&[t.cos(), t.sin()])?;
        return Ok(if v >= best.1 {
            (vec![t.cos(), t.sin()], v)
        } else {
            (vec![best.0.cos(), best.0.sin()], best.1)
        });
    }
    let mut rng = SplitMix64::new(opts.seed);
    let mut best = (vec![0.0; k], f64::NEG_INFINITY);
    let mut starts: Vec<Vec<f64>> =
        (0..k).flat_map(|j| [1.0, -1.0].map(|s| unit(k, j, s))).collect();
    starts.extend((0..opts.starts).map(|_| normalize((0..k).map(|_| rng.normal()).collect())));
    let mut ranked: Vec<(f64, Vec<f64>)> =
        starts.into_iter().map(|c| (eval(&c).unwrap_or(f64::NEG_INFINITY), c)).collect();
    ranked.sort_by(|a, b| b.0.total_cmp(&a.0));
    for (_, c0) in ranked.into_iter().take(8) {
        let mut c = c0;
        let mut step = 0.5;
        let (mut v, mut u) = lambda_min(forms, &c)?;
        for _ in 0..300 {
            // Supergradient of lambda_min: g_J = u^T Q_J u, projected on the sphere's tangent.
            let g: Vec<f64> = forms.iter().map(|f| quad(f, &u)).collect();
            let gc: f64 = g.iter().zip(&c).map(|(a, b)| a * b).sum();
            let t: Vec<f64> = g.iter().zip(&c).map(|(a, b)| a - gc * b).collect();
            let tn = t.iter().map(|x| x * x).sum::<f64>().sqrt();
            if tn < 1e-15 {
                break;
            }
            let trial = normalize(c.iter().zip(&t).map(|(a, b)| a + step * b / tn).collect());
            let (tv, tu) = lambda_min(forms, &trial)?;
            if tv > v {
                c = trial;
                v = tv;
                u = tu;
                step *= 1.2;
            } else {
                step *= 0.5;
                if step < 1e-12 {
                    break;
                }
            }
        }
        if v > best.1 {
            best = (c, v);
        }
    }
    Ok(best)
}

/// Above this many zero modes each eigendecomposition of a combination costs enough that the
/// circle scan and the ascent (hundreds of them) give way to the cutting-plane method.
pub(super) const LARGE_ZERO_MODE_SPACE: usize = 48;

/// The cutting planes of [`planes`]: each probe's lowest eigenvector u_i (whose point
/// s_i = (u_i^T Q_J u_i)_J of the joint numerical range gives the plane), the best probe, the
/// weights alpha of the point of conv{s_i} nearest the origin, and the tolerance they ran to.
pub(super) struct Planes {
    tol: f64,
    vectors: Vec<Vec<f64>>,
    best: (Vec<f64>, f64),
    alpha: Vec<f64>,
}

/// max over |c| <= 1 of phi(c) = lambda_min(sum c_J Q_J) by cutting planes (Kelley's method, the
/// dual of Wolfe's minimum-norm point): phi is concave, and each evaluation at c, with lowest
/// eigenvector u, gives the plane phi(c') <= c' . s with s_J = u^T Q_J u. Over the planes found,
/// max_{|c'| <= 1} min_i c' . s_i = |w| with w the point of conv{s_i} nearest the origin, reached
/// at c' = w / |w| (when w != 0), where phi is evaluated next. |w| bounds the maximum from above and
/// each phi(c) from below, so the loop stops when they meet, or when |w| <= `tol` (no combination
/// exceeds tol: the origin is in the convex hull of the joint numerical range, up to tol). Each
/// step is one eigendecomposition; a few dozen suffice where the scan needs hundreds.
fn planes(forms: &[Mat<f64>], tol: f64) -> Result<Planes> {
    let k = forms.len();
    let mut atoms: Vec<Vec<f64>> = Vec::new();
    let mut vectors: Vec<Vec<f64>> = Vec::new();
    let mut best = (unit(k, 0, 1.0), f64::NEG_INFINITY);
    let mut probe = |c: Vec<f64>, atoms: &mut Vec<Vec<f64>>, best: &mut (Vec<f64>, f64)| {
        let (v, u) = lambda_min(forms, &c)?;
        atoms.push(forms.iter().map(|f| quad(f, &u)).collect());
        vectors.push(u);
        if v > best.1 {
            *best = (c, v);
        }
        Ok::<f64, crate::error::RigidityError>(v)
    };
    for j in 0..k {
        for sgn in [1.0, -1.0] {
            probe(unit(k, j, sgn), &mut atoms, &mut best)?;
        }
    }
    let (mut w, mut alpha) = min_norm_point(&atoms);
    for _ in 0..120 {
        let wn = w.iter().map(|x| x * x).sum::<f64>().sqrt();
        if wn <= tol || best.1 >= wn * (1.0 - 1e-9) {
            break;
        }
        probe(w.iter().map(|x| x / wn).collect(), &mut atoms, &mut best)?;
        (w, alpha) = min_norm_point(&atoms);
    }
    Ok(Planes { tol, vectors, best, alpha })
}

/// Evidence that no combination of the forms is positive definite: a density matrix
/// X = sum_i alpha_i u_i u_i^T on the zero modes (alpha on the simplex, each u_i a unit vector)
/// with q_J = tr(Q_J X) small. For every unit c, lambda_min(sum c_J Q_J) <= tr((sum c_J Q_J) X)
/// = c . q <= |q|: no combination has its smallest eigenvalue above `bound` = |q| (the dual of
/// the semidefinite programme max lambda_min over the unit ball). X of rank 1 is u u^T with
/// every u^T Q_J u within the bound of zero: a common zero.
#[derive(Debug, Clone, PartialEq)]
pub struct DualCertificate {
    /// |q|, recomputed from X: an upper bound on lambda_min of every unit combination.
    pub bound: f64,
    /// The rank of X (eigenvalues above 1e-9 of its largest).
    pub rank: usize,
    /// X's leading eigenvector (zero-mode coordinates): the common zero when the rank is 1.
    pub leading: Vec<f64>,
}

/// The dual certificate from the cutting planes' minimum-norm point, run until |q| <= `tol` or
/// their budget ends (the bound is then what was reached): `found`, the planes of the maximum's
/// search, where they ran to the same tolerance (they are the same planes), else planes run now.
pub(super) fn dual_certificate(
    forms: &[Mat<f64>],
    tol: f64,
    found: Option<Planes>,
) -> Result<DualCertificate> {
    let p = match found {
        Some(p) if p.tol == tol => p,
        _ => planes(forms, tol)?,
    };
    let m = forms[0].nrows();
    let x = Mat::from_fn(m, m, |i, j| {
        p.vectors.iter().zip(&p.alpha).map(|(u, a)| a * u[i] * u[j]).sum::<f64>()
    });
    // q from X itself, not from the planes' points, so that the bound is of the matrix reported.
    let q: Vec<f64> = forms
        .iter()
        .map(|f| {
            (0..m)
                .flat_map(|i| (0..m).map(move |j| (i, j)))
                .map(|(i, j)| f[(i, j)] * x[(j, i)])
                .sum()
        })
        .collect();
    let e = eigh(x.as_ref(), true, "the dual certificate")?;
    let top = e.values[m - 1];
    let rank = e.values.iter().filter(|v| **v > 1e-9 * top).count();
    let u = e.vectors.unwrap();
    Ok(DualCertificate {
        bound: q.iter().map(|v| v * v).sum::<f64>().sqrt(),
        rank,
        leading: (0..m).map(|i| u[(i, m - 1)]).collect(),
    })
}

/// The point of conv{atoms} nearest the origin and its weights: min |S a|^2 over the simplex, by
/// Frank-Wolfe with away steps (exact line searches), run to a duality gap of 1e-15 of the
/// largest |atom|^2.
fn min_norm_point(atoms: &[Vec<f64>]) -> (Vec<f64>, Vec<f64>) {
    let n = atoms.len();
    let k = atoms[0].len();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let scale = atoms.iter().map(|a| dot(a, a)).fold(0.0f64, f64::max).max(f64::MIN_POSITIVE);
    let mut alpha = vec![0.0; n];
    let first = (0..n)
        .min_by(|&i, &j| dot(&atoms[i], &atoms[i]).total_cmp(&dot(&atoms[j], &atoms[j])))
        .unwrap_or(0);
    alpha[first] = 1.0;
    let mut w = atoms[first].clone();
    for _ in 0..20_000 {
        let scores: Vec<f64> = atoms.iter().map(|a| dot(a, &w)).collect();
        let toward = (0..n).min_by(|&i, &j| scores[i].total_cmp(&scores[j])).unwrap_or(0);
        let away = (0..n)
            .filter(|&i| alpha[i] > 0.0)
            .max_by(|&i, &j| scores[i].total_cmp(&scores[j]))
            .unwrap_or(toward);
        let ww = dot(&w, &w);
        let gap_fw = ww - scores[toward];
        let gap_away = scores[away] - ww;
        if gap_fw.max(gap_away) <= 1e-15 * scale {
            break;
        }
        // Direction d in weight space; in point space w + t e with e = atom - w or w - atom.
        let (e, tmax, idx, fw): (Vec<f64>, f64, usize, bool) = if gap_fw >= gap_away {
            ((0..k).map(|i| atoms[toward][i] - w[i]).collect(), 1.0, toward, true)
        } else {
            let a = alpha[away];
            (
                (0..k).map(|i| w[i] - atoms[away][i]).collect(),
                if a < 1.0 { a / (1.0 - a) } else { f64::INFINITY },
                away,
                false,
            )
        };
        let ee = dot(&e, &e);
        if ee <= 0.0 {
            break;
        }
        let t = (-dot(&w, &e) / ee).clamp(0.0, tmax);
        if t <= 0.0 {
            break;
        }
        for i in 0..k {
            w[i] += t * e[i];
        }
        if fw {
            for a in alpha.iter_mut() {
                *a *= 1.0 - t;
            }
            alpha[idx] += t;
        } else {
            for a in alpha.iter_mut() {
                *a *= 1.0 + t;
            }
            alpha[idx] -= t;
            if alpha[idx] < 1e-15 {
                alpha[idx] = 0.0;
            }
        }
    }
    (w, alpha)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::second_order::{apply, dot, normalize};

    #[test]
    fn inverse_iteration_finds_the_lowest_eigenspace() {
        // A = O diag(d) O^T on 80 modes, O a product of three reflections, the lowest eigenvalue
        // -2 simple, then of multiplicity 3, with the next at -1.9: u is a unit vector of the
        // lowest eigenspace (its projection on the first columns of O has length 1).
        let m = 80;
        let mut rng = SplitMix64::new(3);
        let mut o = Mat::<f64>::identity(m, m);
        for _ in 0..3 {
            let v: Vec<f64> = normalize((0..m).map(|_| rng.normal()).collect());
            o = Mat::from_fn(m, m, |i, j| {
                o[(i, j)] - 2.0 * v[i] * (0..m).map(|k| v[k] * o[(k, j)]).sum::<f64>()
            });
        }
        for multiplicity in [1, 3] {
            let d: Vec<f64> = (0..m)
                .map(|i| if i < multiplicity { -2.0 } else { -1.9 + 0.08 * i as f64 })
                .collect();
            let a = Mat::from_fn(m, m, |i, j| (0..m).map(|k| o[(i, k)] * d[k] * o[(j, k)]).sum());
            let values = eigh(a.as_ref(), false, "test").unwrap().values;
            assert!((values[0] + 2.0).abs() < 1e-13);
            let u = lowest_eigenvector(&a, &values).expect("converged");
            assert!((dot(&u, &u) - 1.0).abs() < 1e-13);
            let inside: f64 = (0..multiplicity)
                .map(|k| (0..m).map(|i| o[(i, k)] * u[i]).sum::<f64>().powi(2))
                .sum();
            assert!((inside - 1.0).abs() < 1e-12, "multiplicity {multiplicity}: {inside}");
            let au = apply(&a, &u);
            let r = au.iter().zip(&u).map(|(x, y)| (x + 2.0 * y).powi(2)).sum::<f64>().sqrt();
            assert!(r <= 1e-11 * values[m - 1], "multiplicity {multiplicity}: residual {r:e}");
        }
    }
}
