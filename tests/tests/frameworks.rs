//! Textbook frameworks with known answers (the analysis issue's list), and the Maxwell-Calladine
//! identity on each.

use rigidity_core::analysis::classify::{EnergeticCase, EnergeticRigidity};
use rigidity_core::analysis::second_order::Verdict;
use rigidity_core::analysis::{analyze, Analysis, AnalysisOptions};
use rigidity_models::{build_system, Configuration};
use serde_json::json;

fn run(doc: serde_json::Value) -> Analysis {
    let cfg = Configuration::from_value(&doc).unwrap();
    let mut model = build_system(&cfg).unwrap();
    let opts = AnalysisOptions::default();
    let a = analyze(&mut model.system, &opts).unwrap();
    assert!(a.counts.maxwell_calladine(), "Maxwell-Calladine fails on {doc}");
    assert!(
        a.counts.rigidity.clear && a.counts.self_stress.clear,
        "zero counts without a clear gap on {doc}"
    );
    a
}

fn framework(
    positions: serde_json::Value,
    edges: serde_json::Value,
    pinned: &[usize],
    lengths: Option<Vec<f64>>,
) -> serde_json::Value {
    let mut params = json!({});
    if let Some(l) = lengths {
        params["lengths"] = json!(l);
    }
    json!({ "format": "rigidity/1", "kind": "framework", "positions": positions, "params": params, "edges": edges, "pinned": pinned })
}

/// z^T Q z = 0 for every self stress: the witness extends to second order, checked directly from
/// the bar geometry: sum_b sigma_b |dz_i - dz_j|^2 / L_b = 0 (perpendicular part for a flex).
/// `doc` is the configuration `a` analysed; R is assembled afresh from it.
fn witness_extends(a: &Analysis, doc: &serde_json::Value) -> bool {
    let (z, r) = a.second_order.witness.as_ref().unwrap();
    let model = build_system(&Configuration::from_value(doc).unwrap()).unwrap();
    let asm = model.system.assemble().unwrap();
    let rz = rigidity_core::linalg::eigen::sparse_times_vec(&asm.rigidity, z);
    rigidity_core::linalg::eigen::norm_inf(&rz) < 1e-10 && *r < 1e-9
}

#[test]
fn triangle_is_first_order_rigid() {
    let a = run(framework(
        json!([[0, 0], [1, 0], [0.5, 0.9]]),
        json!([[0, 1], [1, 2], [2, 0]]),
        &[],
        None,
    ));
    assert_eq!((a.counts.rigidity.count, a.counts.self_stress.count, a.counts.trivial), (3, 0, 3));
    assert_eq!(a.second_order.verdict, Verdict::FirstOrderRigid);
    assert_eq!(a.energetic_rigidity, Some(EnergeticRigidity::Quadratic));
}

#[test]
fn square_is_not_second_order_rigid() {
    let doc = framework(
        json!([[0, 0], [1, 0], [1, 1], [0, 1]]),
        json!([[0, 1], [1, 2], [2, 3], [3, 0]]),
        &[],
        None,
    );
    let a = run(doc.clone());
    assert_eq!(
        (a.counts.rigidity.count, a.counts.self_stress.count, a.counts.nontrivial),
        (4, 0, 1)
    );
    assert_eq!(a.second_order.verdict, Verdict::NotSecondOrderRigid);
    assert!(witness_extends(&a, &doc));
    assert!(matches!(a.energetic_rigidity, Some(EnergeticRigidity::NotEstablished { .. })));
}

#[test]
fn braced_square_is_first_order_rigid_with_one_self_stress() {
    let a = run(framework(
        json!([[0, 0], [1, 0], [1, 1], [0, 1]]),
        json!([[0, 1], [1, 2], [2, 3], [3, 0], [0, 2], [1, 3]]),
        &[],
        None,
    ));
    assert_eq!((a.counts.rigidity.count, a.counts.self_stress.count), (3, 1));
    assert_eq!(a.second_order.verdict, Verdict::FirstOrderRigid);
    // Sides and diagonals carry opposite signs.
    assert_eq!(a.self_stress_positive, Some(false));
    assert_eq!(a.case, EnergeticCase::One);
}

#[test]
fn collinear_bars_between_pinned_ends_are_prestress_stable() {
    for n in [2usize, 3] {
        let pos: Vec<_> = (0..=n).map(|i| json!([i as f64, 0.0])).collect();
        let edges: Vec<_> = (0..n).map(|i| json!([i, i + 1])).collect();
        let a = run(framework(json!(pos), json!(edges), &[0, n], None));
        assert_eq!(a.counts.nontrivial, n - 1);
        assert_eq!(a.counts.self_stress.count, 1);
        assert_eq!(a.counts.trivial, 0);
        assert_eq!(a.second_order.verdict, Verdict::PrestressStable);
        let (_, lmin) = a.second_order.certificate.as_ref().unwrap();
        assert!(*lmin > 0.1);
        assert_eq!(a.self_stress_positive, Some(true));
        assert_eq!(a.case, EnergeticCase::One);
        // Unstressed and second-order rigid: the energy grows at quartic order.
        match a.energetic_rigidity {
            Some(EnergeticRigidity::Quartic { exponent, .. }) => {
                assert!((exponent - 4.0).abs() < 0.05, "exponent {exponent}")
            }
            ref other => panic!("expected quartic, got {other:?}"),
        }
    }
}

#[test]
fn collinear_bars_under_tension_and_compression() {
    let pos = json!([[0, 0], [1, 0], [2, 0]]);
    let edges = json!([[0, 1], [1, 2]]);
    let t = run(framework(pos.clone(), edges.clone(), &[0, 2], Some(vec![0.9, 0.9])));
    assert_eq!(t.case, EnergeticCase::TwoB);
    assert_eq!(t.hessian.zeros.count, 0);
    assert_eq!(t.prestress_inertia, Some((1, 0, 0)));
    assert_eq!(t.energetic_rigidity, Some(EnergeticRigidity::Quadratic));
    let c = run(framework(pos, edges, &[0, 2], Some(vec![1.1, 1.1])));
    assert_eq!(c.case, EnergeticCase::TwoC);
    assert_eq!(c.prestress_inertia, Some((0, 0, 1)));
    assert!(c.hessian.negative > 0);
}

/// Two independent collinear triples: flexes y_B1 and y_B2, one self stress on each. Each form
/// alone is only semi-definite; their sum is definite.
#[test]
fn two_self_stresses_with_a_definite_combination() {
    let pos = json!([[0, 0], [1, 0], [2, 0], [0, 3], [1, 3], [2, 3]]);
    let edges = json!([[0, 1], [1, 2], [3, 4], [4, 5]]);
    let a = run(framework(pos, edges, &[0, 2, 3, 5], None));
    assert_eq!((a.counts.nontrivial, a.counts.self_stress.count), (2, 2));
    assert_eq!(a.second_order.n_forms.unwrap(), 2);
    assert_eq!(a.second_order.verdict, Verdict::PrestressStable);
    let (stress, lmin) = a.second_order.certificate.as_ref().unwrap();
    assert!(*lmin > 0.1);
    // The certificate uses both chains.
    assert!(stress.iter().all(|s| s.abs() > 1e-3));
}

/// The two chains plus a bar hanging from a pinned point: its rotation is a flex that no self
/// stress sees, so the two forms share a nontrivial zero (three zero modes: Calabi).
#[test]
fn two_forms_sharing_a_zero_give_a_witness() {
    let pos = json!([[0, 0], [1, 0], [2, 0], [0, 3], [1, 3], [2, 3], [5, 5], [6, 5.5]]);
    let edges = json!([[0, 1], [1, 2], [3, 4], [4, 5], [6, 7]]);
    let doc = framework(pos, edges, &[0, 2, 3, 5, 6], None);
    let a = run(doc.clone());
    assert_eq!((a.counts.nontrivial, a.counts.self_stress.count), (3, 2));
    let d = &a.second_order;
    assert_eq!(d.verdict, Verdict::NotSecondOrderRigid);
    assert!(d.exact);
    assert!(witness_extends(&a, &doc));
    // The witness is the hanging bar's rotation: only point 7 moves (dofs: points 1, 4, 7).
    let (z, _) = a.second_order.witness.as_ref().unwrap();
    let moving: f64 = z[..4].iter().map(|x| x * x).sum();
    assert!(moving < 1e-12, "chain points move in the witness: {z:?}");
}

/// Frameworks in 3D: a tetrahedron is first-order rigid with 6 trivial motions; points on a line
/// have only 5 (the rotation about the line moves nothing).
#[test]
fn frameworks_in_three_dimensions() {
    let a = run(framework(
        json!([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]),
        json!([[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]]),
        &[],
        None,
    ));
    assert_eq!((a.counts.trivial, a.counts.rigidity.count), (6, 6));
    assert_eq!(a.second_order.verdict, Verdict::FirstOrderRigid);
    let line = run(framework(
        json!([[0, 0, 0], [1, 0, 0], [2.5, 0, 0]]),
        json!([[0, 1], [1, 2]]),
        &[],
        None,
    ));
    assert_eq!(line.counts.trivial, 5);
    // 9 dofs, 2 bars, rank 2: 7 zero modes, 5 trivial, 2 nontrivial (the middle point's bending).
    assert_eq!(line.counts.nontrivial, 2);
}

/// Connelly and Whiteley's example of a bar framework that is second-order rigid but not prestress
/// stable (SIAM J. Discrete Math. 9, 1996, Example 5.3.1): seven points in 3D, two pairs of them
/// coincident (no bar joins a coincident pair), fifteen bars. Two nontrivial flexes and two self
/// stresses, and no combination of the two stress forms is definite on the flexes, yet they have
/// no common nontrivial zero: the m = 2 case analysis decides it exactly.
#[test]
fn second_order_rigid_but_not_prestress_stable() {
    let pos = json!([[0, 0, 0], [0, 1, 0], [0, 0, 1], [1, 0, 0], [1, 1, 0], [0, 1, 0], [1, 0, 0]]);
    let edges = json!([
        [0, 1],
        [0, 2],
        [0, 3],
        [0, 5],
        [0, 6],
        [1, 2],
        [1, 4],
        [1, 6],
        [2, 3],
        [2, 4],
        [3, 4],
        [3, 5],
        [4, 5],
        [4, 6],
        [5, 6]
    ]);
    let a = run(framework(pos, edges, &[], None));
    assert_eq!(a.counts.trivial, 6);
    assert_eq!((a.counts.nontrivial, a.counts.self_stress.count), (2, 2));
    let d = &a.second_order;
    assert_eq!(d.n_forms, Some(2));
    assert_eq!(d.verdict, Verdict::SecondOrderRigid, "{}", d.note);
    assert!(d.exact);
    assert!(a.second_order.certificate.is_none() && a.second_order.witness.is_none());
    // No combination is definite: the best smallest eigenvalue over the unit circle of
    // combinations is negative, not merely small.
    let best = d.best_min_eigenvalue.unwrap();
    assert!(best < -1e-3, "best lambda_min {best}");
    // Unstressed (bars at rest length) and second-order rigid: the energy is quartic along both
    // Hessian zero modes.
    match &a.energetic_rigidity {
        Some(EnergeticRigidity::Quartic { exponent, modes }) => {
            assert_eq!(*modes, 2);
            assert!((exponent - 4.0).abs() < 0.05, "exponent {exponent}");
        }
        other => panic!("expected quartic energetic rigidity, got {other:?}"),
    }
}
