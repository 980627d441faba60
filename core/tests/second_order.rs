//! The second-order decision on hand-built forms whose answers are known exactly.

use faer::Mat;
use rigidity_core::analysis::second_order::{decide, Method, SecondOrderOptions, Verdict};

fn m(rows: &[&[f64]]) -> Mat<f64> {
    Mat::from_fn(rows.len(), rows.len(), |i, j| rows[i][j])
}

fn residual(forms: &[Mat<f64>], z: &[f64]) -> f64 {
    forms
        .iter()
        .map(|q| {
            let n = z.len();
            (0..n)
                .flat_map(|i| (0..n).map(move |j| (i, j)))
                .map(|(i, j)| z[i] * q[(i, j)] * z[j])
                .sum::<f64>()
                .abs()
        })
        .fold(0.0, f64::max)
}

fn run(forms: &[Mat<f64>]) -> rigidity_core::analysis::second_order::FormDecision {
    let scales = vec![1.0; forms.len()];
    decide(forms, &scales, forms.first().map_or(0, |f| f.nrows()), &SecondOrderOptions::default())
        .unwrap()
}

#[test]
fn no_zero_modes_is_first_order_rigid() {
    let d = decide(&[], &[], 0, &SecondOrderOptions::default()).unwrap();
    assert_eq!((d.verdict, d.method), (Verdict::FirstOrderRigid, Method::NoZeroModes));
}

#[test]
fn x2_minus_y2_and_xy_are_second_order_rigid_without_prestress_stability() {
    // c1 (x^2 - y^2) + c2 (2xy) has eigenvalues +-|c|: never definite; common zeros: only 0.
    let forms = [m(&[&[1.0, 0.0], &[0.0, -1.0]]), m(&[&[0.0, 1.0], &[1.0, 0.0]])];
    let d = run(&forms);
    assert_eq!((d.verdict, d.method), (Verdict::SecondOrderRigid, Method::TwoZeroModes));
    assert!(d.exact);
    assert!(d.certificate.is_none() && d.witness.is_none());
    // The best lambda_min is -|c| = -1 at |c| = 1.
    assert!((d.best_min_eigenvalue.unwrap() + 1.0).abs() < 1e-6, "{:?}", d.best_min_eigenvalue);
}

#[test]
fn two_forms_on_two_modes_sharing_a_line() {
    // x^2 - y^2 and (x + y)^2 vanish together on x = -y; no combination is definite.
    let forms = [m(&[&[1.0, 0.0], &[0.0, -1.0]]), m(&[&[1.0, 1.0], &[1.0, 1.0]])];
    let d = run(&forms);
    assert_eq!(d.verdict, Verdict::NotSecondOrderRigid);
    let (z, _) = d.witness.unwrap();
    assert!(residual(&forms, &z) < 1e-12);
    assert!((z[0] + z[1]).abs() < 1e-12);
}

#[test]
fn calabi_two_forms_on_three_modes_share_a_zero() {
    let forms = [
        m(&[&[1.0, 0.0, 0.0], &[0.0, -1.0, 0.0], &[0.0, 0.0, 0.0]]),
        m(&[&[0.0, 0.0, 0.0], &[0.0, 1.0, 0.0], &[0.0, 0.0, -1.0]]),
    ];
    let d = run(&forms);
    assert_eq!((d.verdict, d.method), (Verdict::NotSecondOrderRigid, Method::Calabi));
    assert!(d.exact);
    let (z, r) = d.witness.unwrap();
    assert!(r < 1e-9 && residual(&forms, &z) < 1e-9, "residual {r}");
    // The zero set is z1^2 = z2^2 = z3^2.
    assert!(
        (z[0].abs() - z[2].abs()).abs() < 1e-6 && (z[1].abs() - z[2].abs()).abs() < 1e-6,
        "{z:?}"
    );
}

#[test]
fn a_single_indefinite_form_gives_a_null_witness() {
    let forms = [m(&[&[2.0, 0.0, 0.0], &[0.0, -0.5, 0.0], &[0.0, 0.0, 1.0]])];
    let d = run(&forms);
    assert_eq!((d.verdict, d.method), (Verdict::NotSecondOrderRigid, Method::OneForm));
    let (z, _) = d.witness.unwrap();
    assert!(residual(&forms, &z) < 1e-12);
    assert!(((z.iter().map(|x| x * x).sum::<f64>()) - 1.0).abs() < 1e-12);
}

#[test]
fn three_forms_with_a_definite_combination_are_prestress_stable() {
    let e = |k: usize| Mat::from_fn(3, 3, |i, j| if i == k && j == k { 1.0 } else { 0.0 });
    // Mix them so no single form is definite: Q1 = e1 - e2, Q2 = e2 - e3, Q3 = e1 + e2 + e3 - 0.1 e1.
    let forms =
        [&e(0) - &e(1), &e(1) - &e(2), &(&(&e(0) + &e(1)) + &e(2)) - &(&e(0) * faer::Scale(0.1))];
    let d = run(&forms);
    assert_eq!(d.verdict, Verdict::PrestressStable);
    let (c, l) = d.certificate.unwrap();
    // Verify the certificate independently.
    let q = Mat::from_fn(3, 3, |i, j| (0..3).map(|k| c[k] * forms[k][(i, j)]).sum::<f64>());
    let ev = q.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
    assert!((ev[0] - l).abs() < 1e-12 && l > 0.0);
}

#[test]
fn vanishing_combinations_are_dropped() {
    // Q2 = -Q1 exactly: one independent form.
    let q = m(&[&[1.0, 0.0], &[0.0, 2.0]]);
    let forms = [q.clone(), &q * faer::Scale(-1.0)];
    let d = run(&forms);
    assert_eq!(d.n_forms, 1);
    assert_eq!(d.verdict, Verdict::PrestressStable);
    // All forms vanish: not second-order rigid.
    let zero = [Mat::<f64>::zeros(2, 2)];
    assert_eq!(run(&zero).verdict, Verdict::NotSecondOrderRigid);
}

#[test]
fn three_traceless_forms_with_a_common_zero() {
    let forms = [
        m(&[&[1.0, 0.0, 0.0], &[0.0, -1.0, 0.0], &[0.0, 0.0, 0.0]]),
        m(&[&[0.0, 0.0, 0.0], &[0.0, 1.0, 0.0], &[0.0, 0.0, -1.0]]),
        m(&[&[0.0, -1.0, 0.0], &[-1.0, 0.0, 1.0], &[0.0, 1.0, 0.0]]),
    ];
    let d = run(&forms);
    assert_eq!(d.verdict, Verdict::NotSecondOrderRigid);
    assert!(d.exact);
    let (z, _) = d.witness.unwrap();
    assert!(residual(&forms, &z) < 1e-9);
}

#[test]
fn three_forms_without_common_zero_or_definite_combination_are_decided_by_the_homotopy() {
    // W = diag(1, 1, 2) is orthogonal to all three, so no combination is definite; the first two
    // force x = y = 0 (over the complex numbers too) and the third then gives -z^2: no common
    // zero at all. Two random combinations have 4 zeros, every one certified, and every real one
    // misses a form: second-order rigid, proved.
    let forms = [
        m(&[&[1.0, 0.0, 0.0], &[0.0, -1.0, 0.0], &[0.0, 0.0, 0.0]]),
        m(&[&[0.0, 1.0, 0.0], &[1.0, 0.0, 0.0], &[0.0, 0.0, 0.0]]),
        m(&[&[2.0, 0.0, 0.0], &[0.0, 0.0, 0.0], &[0.0, 0.0, -1.0]]),
    ];
    let d = run(&forms);
    assert_eq!(d.verdict, Verdict::SecondOrderRigid, "{}", d.note);
    assert_eq!(d.method, Method::Homotopy);
    assert!(d.exact);
    assert!(d.best_min_eigenvalue.unwrap() <= 1e-9);
    let h = d.homotopy.unwrap();
    assert_eq!((h.paths, h.certified), (4, 4));
    assert!(h.max_alpha < 0.03);
}

#[test]
fn fewer_forms_than_zero_modes_less_one_are_left_undetermined_with_the_reason() {
    // Three forms on five zero modes: their complex common zeros form a curve, which the
    // homotopy does not decide. These have no real common zero (the first two force
    // x = y = 0 as above, then -z^2 - w^2 - v^2 < 0), so the search finds none.
    let mut forms = vec![Mat::<f64>::zeros(5, 5), Mat::zeros(5, 5), Mat::zeros(5, 5)];
    (forms[0][(0, 0)], forms[0][(1, 1)]) = (1.0, -1.0);
    (forms[1][(0, 1)], forms[1][(1, 0)]) = (1.0, 1.0);
    forms[2][(0, 0)] = 3.0;
    (2..5).for_each(|i| forms[2][(i, i)] = -1.0);
    let d = run(&forms);
    assert_eq!(d.verdict, Verdict::Undetermined, "{}", d.note);
    assert!(d.homotopy.is_none());
    assert!(d.note.contains("fewer forms than m - 1"), "{}", d.note);
}

/// Forms V D_J V^T with diagonal D_J and one orthogonal V: the joint numerical range is the convex
/// hull of the points p_i = (D_1[i], D_2[i]), so max_{|c| <= 1} lambda_min(sum c_J Q_J) =
/// max_{|c| = 1} min_i c . p_i, the distance from the origin to that hull when it is outside.
fn rotated_diagonal(points: &[[f64; 2]], seed: u64) -> Vec<Mat<f64>> {
    let n = points.len();
    // A random orthogonal V: the eigenvectors of a random symmetric matrix.
    let mut s = seed;
    let mut next = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((s >> 11) as f64) / ((1u64 << 53) as f64) - 0.5
    };
    let mut a = Mat::from_fn(n, n, |_, _| next());
    a = &a + a.transpose();
    let v = rigidity_core::linalg::eigen::eigh(a.as_ref(), true, "test").unwrap().vectors.unwrap();
    (0..2)
        .map(|j| {
            let d = Mat::from_fn(n, n, |r, c| if r == c { points[r][j] } else { 0.0 });
            &v * &d * v.transpose()
        })
        .collect()
}

/// The distance from the origin to conv{p_i} (origin outside): the least distance to a segment.
fn exact_best(points: &[[f64; 2]]) -> f64 {
    let mut best = f64::INFINITY;
    for a in points {
        for b in points {
            let e = [b[0] - a[0], b[1] - a[1]];
            let ee = e[0] * e[0] + e[1] * e[1];
            let t =
                if ee > 0.0 { (-(a[0] * e[0] + a[1] * e[1]) / ee).clamp(0.0, 1.0) } else { 0.0 };
            let q = [a[0] + t * e[0], a[1] + t * e[1]];
            best = best.min((q[0] * q[0] + q[1] * q[1]).sqrt());
        }
    }
    best
}

#[test]
fn many_zero_modes_prestress_stability_by_cutting_planes() {
    // 60 zero modes (above the scan's size): points in the half-plane x + 2y > 0.3.
    let mut points = Vec::new();
    for i in 0..60 {
        let t = i as f64 / 59.0;
        let (x, y) = (2.0 * t - 1.0, 1.5 * (1.0 - t) - 0.2 * (7.0 * t).sin());
        points.push([x, y.max((0.31 - x) / 2.0)]);
    }
    let forms = rotated_diagonal(&points, 7);
    let d = run(&forms);
    assert_eq!(d.verdict, Verdict::PrestressStable, "{}", d.note);
    let (c, lmin) = d.certificate.clone().unwrap();
    let want = exact_best(&points);
    assert!(want > 0.0);
    assert!(
        (lmin - want).abs() < 1e-6 * want.abs().max(1.0),
        "cutting planes {lmin}, exact {want}"
    );
    // The certificate is verified: lambda_min of the combination is lmin.
    let combo = Mat::from_fn(60, 60, |i, j| c[0] * forms[0][(i, j)] + c[1] * forms[1][(i, j)]);
    let e = rigidity_core::linalg::eigen::eigh(combo.as_ref(), false, "test").unwrap();
    assert!((e.values[0] - lmin).abs() < 1e-9);
}

#[test]
fn many_zero_modes_around_the_origin_are_not_prestress_stable() {
    // Points on a circle around the origin: no combination is definite; on >= 3 modes Calabi gives
    // a common zero, which the search finds.
    let points: Vec<[f64; 2]> = (0..60)
        .map(|i| {
            let t = std::f64::consts::TAU * i as f64 / 60.0 + 0.1;
            [t.cos() * (1.0 + 0.3 * (3.0 * t).sin()), t.sin()]
        })
        .collect();
    let forms = rotated_diagonal(&points, 11);
    let d = run(&forms);
    assert_eq!(d.verdict, Verdict::NotSecondOrderRigid, "{}", d.note);
    assert!(d.exact);
    assert!(d.best_min_eigenvalue.unwrap() <= 1e-9);
    let (z, _) = d.witness.unwrap();
    assert!(residual(&forms, &z) < 1e-9);
}

/// lambda_min of sum c_J Q_J.
fn lambda_min(forms: &[Mat<f64>], c: &[f64]) -> f64 {
    let n = forms[0].nrows();
    let a = Mat::from_fn(n, n, |i, j| forms.iter().zip(c).map(|(f, w)| w * f[(i, j)]).sum());
    rigidity_core::linalg::eigen::eigh(a.as_ref(), false, "test").unwrap().values[0]
}

/// Symmetric m x m forms from a seeded generator, each made traceless when asked.
fn random_forms(k: usize, m: usize, seed: u64, traceless: bool) -> Vec<Mat<f64>> {
    let mut rng = rigidity_core::random::SplitMix64::new(seed);
    (0..k)
        .map(|_| {
            let mut a = Mat::from_fn(m, m, |_, _| rng.normal());
            a = Mat::from_fn(m, m, |i, j| 0.5 * (a[(i, j)] + a[(j, i)]));
            if traceless {
                let t = (0..m).map(|i| a[(i, i)]).sum::<f64>() / m as f64;
                (0..m).for_each(|i| a[(i, i)] -= t);
            }
            a
        })
        .collect()
}

#[test]
fn traceless_forms_have_a_dual_certificate_that_bounds_every_combination() {
    // tr(Q_J I/m) = 0 for traceless forms: no combination is positive definite (its trace is
    // zero), and the identity over m is one density matrix annihilating every form. The dual
    // found must bound lambda_min of every unit combination, which random ones check.
    for (k, m, seed) in [(3, 4, 1), (5, 6, 2), (9, 6, 3)] {
        let forms = random_forms(k, m, seed, true);
        let d = run(&forms);
        assert!(d.certificate.is_none(), "k = {k}: {:?}", d.certificate);
        let dual = d.dual.expect("a dual certificate");
        assert!(dual.bound <= 1e-9, "k = {k}, m = {m}: bound {}", dual.bound);
        // The bound is relative to the largest spectral radius of the forms.
        let radius = |f: &Mat<f64>| {
            let one = std::slice::from_ref(f);
            lambda_min(one, &[1.0]).abs().max(lambda_min(one, &[-1.0]).abs())
        };
        let scale = forms.iter().map(radius).fold(0.0, f64::max);
        let mut rng = rigidity_core::random::SplitMix64::new(seed + 100);
        for _ in 0..200 {
            let c: Vec<f64> = (0..k).map(|_| rng.normal()).collect();
            let n = c.iter().map(|x| x * x).sum::<f64>().sqrt();
            let c: Vec<f64> = c.iter().map(|x| x / n).collect();
            assert!(lambda_min(&forms, &c) <= dual.bound * scale + 1e-12);
        }
    }
}

#[test]
fn a_planted_common_zero_is_found_by_the_witness_and_a_definite_combination_by_its_certificate() {
    // Forms Q_J = A_J - (u^T A_J u) u u^T... made to vanish on a planted unit u: every u^T Q_J u
    // is 0, so the system is not second-order rigid; the witness must satisfy every equation
    // to 1e-12. Adding a large multiple of the identity to the first form makes it definite:
    // then the verdict is prestress stability, decided by the certificate, with no dual.
    let (k, m) = (4, 5);
    let u: Vec<f64> = {
        let v = [0.3, -0.5, 0.2, 0.7, -0.1];
        let n = v.iter().map(|x: &f64| x * x).sum::<f64>().sqrt();
        v.iter().map(|x| x / n).collect()
    };
    let mut forms = random_forms(k, m, 7, false);
    for f in forms.iter_mut() {
        let q: f64 = (0..m)
            .flat_map(|i| (0..m).map(move |j| (i, j)))
            .map(|(i, j)| u[i] * f[(i, j)] * u[j])
            .sum();
        for i in 0..m {
            for j in 0..m {
                f[(i, j)] -= q * u[i] * u[j];
            }
        }
    }
    let d = run(&forms);
    assert_eq!(d.verdict, Verdict::NotSecondOrderRigid, "{}", d.note);
    assert!(matches!(
        d.method,
        Method::Homotopy | Method::CommonZeroSearch | Method::DualCertificate
    ));
    let (z, _) = d.witness.clone().unwrap();
    assert!(residual(&forms, &z) < 1e-12, "{}", residual(&forms, &z));
    assert!(d.dual.unwrap().bound <= 1e-9);
    let mut definite = forms.clone();
    let shift = 1.0 + lambda_min(std::slice::from_ref(&forms[0]), &[1.0]).abs() * 2.0;
    (0..m).for_each(|i| definite[0][(i, i)] += shift);
    let d = run(&definite);
    assert_eq!(d.verdict, Verdict::PrestressStable, "{}", d.note);
    assert_eq!(d.method, Method::DefiniteCombination);
    let (c, l) = d.certificate.unwrap();
    assert!(l > 0.0 && lambda_min(&definite, &c) > 0.0);
    assert!(d.dual.is_none());
}

/// Traceless forms (so that no combination is definite) that vanish at the complex point
/// w = a + i b, and so at its conjugate: a random symmetric matrix with its components along
/// I, a a^T - b b^T (Re w^T Q w) and a b^T + b a^T (Im w^T Q w) projected out.
fn forms_vanishing_at(a: &[f64], b: &[f64], k: usize, seed: u64) -> Vec<Mat<f64>> {
    let m = a.len();
    let basis = [
        Mat::<f64>::identity(m, m),
        Mat::from_fn(m, m, |i, j| a[i] * a[j] - b[i] * b[j]),
        Mat::from_fn(m, m, |i, j| a[i] * b[j] + b[i] * a[j]),
    ];
    let dot = |x: &Mat<f64>, y: &Mat<f64>| {
        (0..m)
            .flat_map(|i| (0..m).map(move |j| (i, j)))
            .map(|(i, j)| x[(i, j)] * y[(i, j)])
            .sum::<f64>()
    };
    let gram = Mat::from_fn(3, 3, |i, j| dot(&basis[i], &basis[j]));
    random_forms(k, m, seed, false)
        .into_iter()
        .map(|f| {
            use faer::linalg::solvers::Solve;
            let rhs = Mat::from_fn(3, 1, |i, _| dot(&basis[i], &f));
            let c = gram.partial_piv_lu().solve(rhs);
            Mat::from_fn(m, m, |i, j| {
                f[(i, j)] - (0..3).map(|l| c[(l, 0)] * basis[l][(i, j)]).sum::<f64>()
            })
        })
        .collect()
}

/// V^T Q V s for a seeded orthogonal V (a product of reflections) and a scale s.
fn rotated_scaled(forms: &[Mat<f64>], s: f64, seed: u64) -> Vec<Mat<f64>> {
    let m = forms[0].nrows();
    let mut rng = rigidity_core::random::SplitMix64::new(seed);
    let mut v = Mat::<f64>::identity(m, m);
    for _ in 0..m {
        let w: Vec<f64> = (0..m).map(|_| rng.normal()).collect();
        let ww: f64 = w.iter().map(|x| x * x).sum();
        let h = Mat::from_fn(m, m, |i, j| f64::from(i == j) - 2.0 * w[i] * w[j] / ww);
        v = &v * &h;
    }
    forms.iter().map(|q| Mat::from_fn(m, m, |i, j| s * (v.transpose() * q * &v)[(i, j)])).collect()
}

#[test]
fn forms_with_only_complex_common_zeros_are_second_order_rigid_by_the_homotopy() {
    // Five traceless forms on five zero modes, all vanishing at w and conj(w) and (generically)
    // nowhere else: no real common zero, no definite combination. The homotopy finds all 16
    // zeros of four combinations; w and conj(w) are two of them and not real.
    let a = [0.4, -0.2, 0.7, 0.1, -0.5];
    let b = [0.3, 0.6, -0.1, -0.4, 0.2];
    let forms = forms_vanishing_at(&a, &b, 5, 11);
    for f in &forms {
        let re: f64 = (0..5)
            .flat_map(|i| (0..5).map(move |j| (i, j)))
            .map(|(i, j)| (a[i] * a[j] - b[i] * b[j]) * f[(i, j)])
            .sum();
        assert!(re.abs() < 1e-12, "the construction: Re w^T Q w = {re}");
    }
    for forms in [forms.clone(), rotated_scaled(&forms, 37.0, 3)] {
        let d = run(&forms);
        assert_eq!(d.verdict, Verdict::SecondOrderRigid, "{}", d.note);
        assert_eq!(d.method, Method::Homotopy);
        assert!(d.exact && d.witness.is_none() && d.certificate.is_none());
        let h = d.homotopy.unwrap();
        assert_eq!((h.paths, h.certified), (16, 16));
    }
}

#[test]
fn random_forms_decided_every_way_by_the_homotopy() {
    // k = m - 1 traceless forms: the 2^(m-1) common zeros of the forms themselves are all
    // found, and a real one is an exact common zero (the witness, to 1e-12). k > m - 1: generic
    // forms have no common zero at all, so the system is second-order rigid. Either verdict holds
    // on a rotated, scaled copy.
    for (k, m, seed) in [(3, 4, 1), (5, 6, 2), (9, 6, 3), (6, 5, 4), (4, 5, 5), (7, 8, 6)] {
        let forms = random_forms(k, m, seed, true);
        for (copy, forms) in [forms.clone(), rotated_scaled(&forms, 0.01, seed)].iter().enumerate()
        {
            let d = run(forms);
            let h = d.homotopy.clone().expect("the homotopy ran");
            assert_eq!(
                (h.paths, h.certified),
                (1 << (m - 1), 1 << (m - 1)),
                "k {k} m {m} copy {copy}"
            );
            assert_eq!(d.method, Method::Homotopy, "k {k} m {m}: {}", d.note);
            if k > m - 1 {
                assert_eq!(d.verdict, Verdict::SecondOrderRigid, "k {k} m {m}: {}", d.note);
            } else if h.real > 0 {
                assert_eq!(d.verdict, Verdict::NotSecondOrderRigid, "k {k} m {m}: {}", d.note);
                let (z, _) = d.witness.unwrap();
                let scale = forms.iter().map(|f| f.norm_l2()).fold(0.0, f64::max);
                assert!(residual(forms, &z) < 1e-12 * scale, "{}", residual(forms, &z));
            } else {
                assert_eq!(d.verdict, Verdict::SecondOrderRigid, "k {k} m {m}: {}", d.note);
            }
        }
    }
}

#[test]
fn the_homotopy_decides_alike_with_subnormals_flushed() {
    // The `rigidity` command flushes subnormals to zero on every thread, where faer's complex
    // kernels go wrong; the homotopy keeps them for its own work, so its counts and verdicts are
    // the same either way.
    use rigidity_core::linalg::subnormal::with_subnormals_flushed;
    for (k, m, seed) in [(9, 6, 3), (4, 5, 5)] {
        let forms = random_forms(k, m, seed, true);
        let plain = run(&forms);
        let flushed = with_subnormals_flushed(|| run(&forms));
        assert_eq!(plain.verdict, flushed.verdict);
        assert_eq!(plain.homotopy, flushed.homotopy);
        assert_eq!(flushed.homotopy.unwrap().certified, 1 << (m - 1));
    }
}

#[test]
fn a_surface_of_common_zeros_is_not_missed() {
    // x1 x2, x1 x3, x1 x4 on four zero modes vanish on the whole plane x1 = 0, a surface of
    // real common zeros where the homotopy's endpoints are singular and cannot be certified,
    // and at the isolated point e1. Not all 8 zeros are certified, so no proof of rigidity could
    // follow; the witness is a real common zero (e1, certified, or a point of the plane).
    let mut forms = vec![Mat::<f64>::zeros(4, 4), Mat::zeros(4, 4), Mat::zeros(4, 4)];
    for (j, f) in forms.iter_mut().enumerate() {
        (f[(0, j + 1)], f[(j + 1, 0)]) = (0.5, 0.5);
    }
    let d = run(&forms);
    assert_eq!(d.verdict, Verdict::NotSecondOrderRigid, "{}", d.note);
    assert!(matches!(d.method, Method::Homotopy | Method::CommonZeroSearch), "{:?}", d.method);
    let h = d.homotopy.unwrap();
    assert!(h.certified < h.paths, "{h:?}");
    let (z, _) = d.witness.unwrap();
    assert!(residual(&forms, &z) < 1e-12);
}

mod proper {
    use super::{lambda_min, m, random_forms};
    use rigidity_core::analysis::second_order::proper::proper_combination;

    fn dot(a: &[f64], c: &[f64]) -> f64 {
        a.iter().zip(c).map(|(x, y)| x * y).sum()
    }

    #[test]
    fn a_proper_certificate_where_the_best_combination_is_improper() {
        // lambda_min(c1 I + c2 diag(3, 1)) = c1 + c2 is largest at c = (1, 1) / sqrt 2, which
        // the first sign row (-c1 >= 0) forbids; over the proper combinations (c1 <= 0,
        // c2 >= 0) the best is c = (0, 1), lambda_min 1.
        let forms = [m(&[&[1.0, 0.0], &[0.0, 1.0]]), m(&[&[3.0, 0.0], &[0.0, 1.0]])];
        let signs = vec![vec![-1.0, 0.0], vec![0.0, 1.0]];
        let found = proper_combination(&forms, &signs, 1e-9).unwrap();
        let (c, l) = found.certificate.expect("a proper certificate");
        assert!(signs.iter().all(|a| dot(a, &c) >= -1e-12), "{c:?}");
        assert!(l > 0.9 && (lambda_min(&forms, &c) - l).abs() < 1e-12, "{c:?} {l}");
    }

    #[test]
    fn no_proper_combination_is_definite_and_the_bound_says_so() {
        // Proper means c1, c2 <= 0, where lambda_min((c1 + c2) I) <= 0.
        let forms = [m(&[&[1.0, 0.0], &[0.0, 1.0]]), m(&[&[1.0, 0.0], &[0.0, 1.0]])];
        let signs = vec![vec![-1.0, 0.0], vec![0.0, -1.0]];
        let found = proper_combination(&forms, &signs, 1e-9).unwrap();
        assert!(found.certificate.is_none());
        assert!(found.bound <= 1e-9, "{}", found.bound);
    }

    #[test]
    fn random_cones_are_decided_with_a_bound_every_proper_combination_respects() {
        // Either a certificate that is proper and verified, or a bound no sampled proper
        // combination exceeds.
        let mut outcomes = [0, 0];
        for seed in 0..12 {
            let (k, mm) = (4, 3);
            let mut forms = random_forms(k, mm, 40 + seed, false);
            (0..mm).for_each(|i| forms[0][(i, i)] += 1.5);
            let mut rng = rigidity_core::random::SplitMix64::new(seed);
            let signs: Vec<Vec<f64>> =
                (0..5).map(|_| (0..k).map(|_| rng.normal()).collect()).collect();
            let found = proper_combination(&forms, &signs, 1e-9).unwrap();
            if let Some((c, l)) = &found.certificate {
                outcomes[0] += 1;
                assert!(signs.iter().all(|a| dot(a, c) >= -1e-12), "seed {seed}: {c:?}");
                assert!(*l > 0.0 && (lambda_min(&forms, c) - l).abs() < 1e-12);
                assert!(found.bound >= *l * (1.0 - 1e-9), "the bound is above what is reached");
            } else {
                outcomes[1] += 1;
                for _ in 0..4000 {
                    let c: Vec<f64> = (0..k).map(|_| rng.normal()).collect();
                    let n = dot(&c, &c).sqrt();
                    let c: Vec<f64> = c.iter().map(|x| x / n).collect();
                    if signs.iter().all(|a| dot(a, &c) >= 0.0) {
                        assert!(lambda_min(&forms, &c) <= found.bound + 1e-12, "seed {seed}");
                    }
                }
            }
        }
        assert!(outcomes[0] > 0 && outcomes[1] > 0, "both outcomes among the seeds: {outcomes:?}");
    }
}
