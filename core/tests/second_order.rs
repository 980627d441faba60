//! The second-order decision on hand-built forms whose answers are known exactly.

use faer::Mat;
use rigidity_core::second_order::{decide, SecondOrderOptions, Verdict};

fn m(rows: &[&[f64]]) -> Mat<f64> {
    Mat::from_fn(rows.len(), rows.len(), |i, j| rows[i][j])
}

fn residual(forms: &[Mat<f64>], z: &[f64]) -> f64 {
    forms
        .iter()
        .map(|q| {
            let n = z.len();
            (0..n).flat_map(|i| (0..n).map(move |j| (i, j))).map(|(i, j)| z[i] * q[(i, j)] * z[j]).sum::<f64>().abs()
        })
        .fold(0.0, f64::max)
}

fn run(forms: &[Mat<f64>]) -> rigidity_core::second_order::FormDecision {
    let scales = vec![1.0; forms.len()];
    decide(forms, &scales, forms.first().map_or(0, |f| f.nrows()), &SecondOrderOptions::default()).unwrap()
}

#[test]
fn no_zero_modes_is_first_order_rigid() {
    let d = decide(&[], &[], 0, &SecondOrderOptions::default()).unwrap();
    assert_eq!(d.verdict, Verdict::FirstOrderRigid);
}

#[test]
fn x2_minus_y2_and_xy_are_second_order_rigid_without_prestress_stability() {
    // c1 (x^2 - y^2) + c2 (2xy) has eigenvalues +-|c|: never definite; common zeros: only 0.
    let forms = [m(&[&[1.0, 0.0], &[0.0, -1.0]]), m(&[&[0.0, 1.0], &[1.0, 0.0]])];
    let d = run(&forms);
    assert_eq!(d.verdict, Verdict::SecondOrderRigid);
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
    let forms = [m(&[&[1.0, 0.0, 0.0], &[0.0, -1.0, 0.0], &[0.0, 0.0, 0.0]]), m(&[&[0.0, 0.0, 0.0], &[0.0, 1.0, 0.0], &[0.0, 0.0, -1.0]])];
    let d = run(&forms);
    assert_eq!(d.verdict, Verdict::NotSecondOrderRigid);
    assert!(d.exact);
    let (z, r) = d.witness.unwrap();
    assert!(r < 1e-9 && residual(&forms, &z) < 1e-9, "residual {r}");
    // The zero set is z1^2 = z2^2 = z3^2.
    assert!((z[0].abs() - z[2].abs()).abs() < 1e-6 && (z[1].abs() - z[2].abs()).abs() < 1e-6, "{z:?}");
}

#[test]
fn a_single_indefinite_form_gives_a_null_witness() {
    let forms = [m(&[&[2.0, 0.0, 0.0], &[0.0, -0.5, 0.0], &[0.0, 0.0, 1.0]])];
    let d = run(&forms);
    assert_eq!(d.verdict, Verdict::NotSecondOrderRigid);
    let (z, _) = d.witness.unwrap();
    assert!(residual(&forms, &z) < 1e-12);
    assert!(((z.iter().map(|x| x * x).sum::<f64>()) - 1.0).abs() < 1e-12);
}

#[test]
fn three_forms_with_a_definite_combination_are_prestress_stable() {
    let e = |k: usize| Mat::from_fn(3, 3, |i, j| if i == k && j == k { 1.0 } else { 0.0 });
    // Mix them so no single form is definite: Q1 = e1 - e2, Q2 = e2 - e3, Q3 = e1 + e2 + e3 - 0.1 e1.
    let forms = [&e(0) - &e(1), &e(1) - &e(2), &(&(&e(0) + &e(1)) + &e(2)) - &(&e(0) * faer::Scale(0.1))];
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
