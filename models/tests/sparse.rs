//! The sparse analysis (no dense matrix of the system's size) against the dense one on every model
//! at 2000 dofs: the same N_s and N0, the same lowest eigenvalues of H and P, G within 1e-8
//! relative (b^T H^+ b by a sparse Cholesky factorisation with the translations held), and the
//! same second-order verdict wherever the sparse test decides.

use rigidity_core::analysis::second_order::{Method as How, Verdict};
use rigidity_core::analysis::shear::shear_modulus_sparse;
use rigidity_core::analysis::{analyze, Analysis, AnalysisOptions, Method};
use rigidity_models::generate::{spring_network, vertex_model, Preparation};
use rigidity_models::model::minimize::{minimize, minimize_vertex, MinimizeOptions};
use rigidity_models::{build_system, Configuration};

/// The sparse analysis of `cfg`, computing the lowest 20 eigenvalues.
fn sparse_analysis(cfg: &Configuration) -> Analysis {
    let mut model = build_system(cfg).unwrap();
    let opts = AnalysisOptions { method: Method::Sparse, lowest: 20, ..Default::default() };
    analyze(&mut model.system, &opts).unwrap()
}

/// Compare the two paths; returns (dense G, sparse verdict).
fn compare(cfg: &Configuration, dofs: usize) -> (f64, Verdict) {
    let mut model = build_system(cfg).unwrap();
    assert_eq!(model.system.n_dof(), dofs);
    let opts = AnalysisOptions { method: Method::Dense, ..Default::default() };
    let sparse = sparse_analysis(cfg);
    assert_eq!(sparse.method, Method::Sparse);
    let a = analyze(&mut model.system, &opts).unwrap();
    assert_eq!(a.method, Method::Dense);
    assert_eq!(sparse.counts.numbers(), a.counts.numbers(), "N0, N_s, trivial, nontrivial");
    assert!(sparse.counts.self_stress.clear);
    for s in [&sparse.hessian, &sparse.prestress] {
        let solver = s.solver.as_ref().unwrap();
        assert!(solver.converged, "{solver:?}, values {:?}", s.values);
    }
    let h_scale = a.hessian.values.last().unwrap().abs();
    for (j, v) in sparse.hessian.values.iter().enumerate() {
        assert!(
            (v - a.hessian.values[j]).abs() < 1e-9 * h_scale,
            "Hessian eigenvalue {j}: {v} vs {}",
            a.hessian.values[j]
        );
    }
    let p_scale = a.prestress.values.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
    for (j, v) in sparse.prestress.values.iter().enumerate() {
        assert!(
            (v - a.prestress.values[j]).abs() < 1e-9 * p_scale,
            "prestress eigenvalue {j}: {v} vs {}",
            a.prestress.values[j]
        );
    }
    let (gd, gs) = (a.shear.unwrap().g, sparse.shear.unwrap().g);
    if gd > 1e-3 {
        assert!(((gs - gd) / gd).abs() < 1e-8, "sparse G {gs} against dense G {gd}");
    } else {
        assert!(gd.abs() < 1e-9 && gs.abs() < 1e-9, "floppy: sparse G {gs}, dense G {gd}");
    }
    assert_eq!(sparse.case, a.case, "energetic case");
    let verdict = sparse.second_order.verdict;
    if verdict != Verdict::Undetermined {
        assert_eq!(verdict, a.second_order.verdict, "{}", sparse.second_order.note);
    }
    // The dense test proves prestress stability by a definite combination, the sparse one by
    // Finsler's lemma on H.
    if verdict == Verdict::PrestressStable {
        assert_eq!(a.second_order.method, How::DefiniteCombination);
        assert_eq!(sparse.second_order.method, How::Finsler);
    }
    (gd, verdict)
}

fn spring(l0: f64) -> Configuration {
    let mut cfg =
        spring_network(&Preparation { cells: 500, seed: 3, lloyd: 5, spv: None }, 2.0, l0).unwrap();
    let mut model = build_system(&cfg).unwrap();
    minimize(&mut model.system, &MinimizeOptions::default()).unwrap();
    cfg.positions = model.system.coordinates().to_vec();
    cfg
}

fn vertex(k_a: f64, p0: f64) -> Configuration {
    let mut cfg =
        vertex_model(&Preparation { cells: 500, seed: 3, lloyd: 5, spv: None }, k_a, 1.0, 1.0, p0)
            .unwrap();
    minimize_vertex(&mut cfg, &MinimizeOptions::default(), &Default::default()).unwrap();
    cfg
}

#[test]
fn spring_networks_rigid_and_floppy() {
    let (g, verdict) = compare(&spring(0.58), 2000);
    assert!(g > 1e-3);
    // One self stress carried by the springs: the sparse test decides prestress stability.
    assert_eq!(verdict, Verdict::PrestressStable);
    let (g, verdict) = compare(&spring(0.68), 2000);
    assert!(g.abs() < 1e-9);
    assert_eq!(verdict, Verdict::NotSecondOrderRigid);
}

#[test]
fn vertex_models_rigid_and_floppy() {
    let (g, _) = compare(&vertex(1.0, 3.7), 2000);
    assert!(g > 1e-3);
    compare(&vertex(1.0, 3.95), 2000);
    let (g, _) = compare(&vertex(0.0, 3.6), 2000);
    assert!(g > 1e-3);
}

#[test]
fn sparse_shear_modulus_with_one_point_held() {
    // The lower-level entry point on its own: hold point 0's two coordinates.
    let cfg = spring(0.58);
    let mut model = build_system(&cfg).unwrap();
    let a = analyze(&mut model.system, &AnalysisOptions::default()).unwrap();
    let asm = model.system.assemble().unwrap();
    let gamma = model.system.shear_parameter().unwrap();
    let volume = model.system.volume().unwrap();
    let s = shear_modulus_sparse(&asm, gamma, volume, &[0, 1]).unwrap();
    let d = a.shear.unwrap();
    assert!(((s.g - d.g) / d.g).abs() < 1e-8);
    assert!(((s.relaxation - d.relaxation) / d.relaxation).abs() < 1e-10);
}

#[test]
fn an_unstressed_dangling_bond_is_a_mode_no_self_stress_detects() {
    // The prestress-stable network above with one more point, hung from point 0 by one spring at
    // its rest length: that spring carries no stress, so the new point's motion across it is a
    // nontrivial linear zero mode u with u^T Q_S u = 0 (a third zero of H): not second-order rigid.
    // The sparse test finds u among H's zero eigenvectors; the dense test decides the same.
    let mut cfg = spring(0.58);
    let l0 = cfg.params["l0"].as_f64().unwrap();
    let n = cfg.positions.len() / 2;
    let (x0, y0) = (cfg.positions[0], cfg.positions[1]);
    cfg.positions.extend([x0 + 0.6 * l0, y0 + 0.8 * l0]);
    cfg.edges.push(rigidity_models::format::config::Edge { i: 0, j: n, shift: [0, 0] });
    let (_, verdict) = compare(&cfg, 2002);
    assert_eq!(verdict, Verdict::NotSecondOrderRigid);
    let sparse = sparse_analysis(&cfg);
    assert_eq!(sparse.hessian.zeros.count, 3);
    let (u, q) = sparse.second_order.witness.expect("a witness");
    assert!(q < 1e-12, "u^T Q_S u relative {q}");
    // The witness is the new point moving across its bond, (-0.8, 0.6) up to sign and the
    // component along the trivial motions already removed.
    let (ux, uy) = (u[2 * n], u[2 * n + 1]);
    assert!(
        (ux * 0.6 + uy * 0.8).abs() < 1e-8 && (ux * ux + uy * uy).sqrt() > 0.9,
        "witness at the new point: ({ux}, {uy})"
    );
}
