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
fn three_forms_without_common_zero_or_definite_combination_are_reported_undetermined() {
    // W = diag(1, 1, 2) is orthogonal to all three, so no combination is definite; the first two
    // force x = y = 0 and the third then gives -z^2: no common zero. The search cannot decide
    // this, and the verdict must say so rather than guess.
    let forms = [
        m(&[&[1.0, 0.0, 0.0], &[0.0, -1.0, 0.0], &[0.0, 0.0, 0.0]]),
        m(&[&[0.0, 1.0, 0.0], &[1.0, 0.0, 0.0], &[0.0, 0.0, 0.0]]),
        m(&[&[2.0, 0.0, 0.0], &[0.0, 0.0, 0.0], &[0.0, 0.0, -1.0]]),
    ];
    let d = run(&forms);
    assert_eq!(d.verdict, Verdict::Undetermined);
    assert!(!d.exact);
    assert!(d.best_min_eigenvalue.unwrap() <= 1e-9);
    assert!(d.note.contains("no common zero"), "{}", d.note);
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
    assert!(matches!(d.method, Method::CommonZeroSearch | Method::DualCertificate));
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
