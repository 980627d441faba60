//! The sparse shear modulus (b^T H^+ b by a sparse Cholesky factorisation with one point held)
//! equals the dense one of Eq. 1 (the Hessian's eigendecomposition) on 2000-dof systems.

use rigidity_core::analysis::{analyze, AnalysisOptions};
use rigidity_core::shear::shear_modulus_sparse;
use rigidity_models::generate::{spring_network, vertex_model, Preparation};
use rigidity_models::minimize::{minimize, minimize_vertex, MinimizeOptions};
use rigidity_models::{build_system, Configuration};

fn compare(cfg: &Configuration) {
    let mut model = build_system(cfg).unwrap();
    assert_eq!(model.system.n_dof(), 2000);
    let opts = AnalysisOptions { volume: model.volume, dim: 2, ..Default::default() };
    let a = analyze(&mut model.system, &opts).unwrap();
    let dense = a.shear.unwrap();
    assert!(dense.g > 1e-3, "a rigid sample: G = {}", dense.g);
    assert_eq!(a.hessian.zeros.count, 2, "only the translations are zero modes");
    let asm = model.system.assemble().unwrap();
    let gamma = model.system.parameter_index("gamma").unwrap();
    // Hold point 0: its two coordinates fix both translations.
    let sparse = shear_modulus_sparse(&asm, gamma, model.volume.unwrap(), &[0, 1]).unwrap();
    let rel = (sparse.g - dense.g).abs() / dense.g;
    assert!(rel < 1e-8, "sparse G {} against dense G {}: relative difference {rel:e}", sparse.g, dense.g);
    assert!(((sparse.relaxation - dense.relaxation) / dense.relaxation).abs() < 1e-10);
}

#[test]
fn sparse_shear_modulus_equals_dense_on_a_spring_network() {
    let mut cfg = spring_network(&Preparation { cells: 500, seed: 3, lloyd: 5 }, 2.0, 0.58).unwrap();
    let mut model = build_system(&cfg).unwrap();
    minimize(&mut model.system, &MinimizeOptions::default()).unwrap();
    cfg.positions = model.system.coordinates().to_vec();
    compare(&cfg);
}

#[test]
fn sparse_shear_modulus_equals_dense_on_a_vertex_model() {
    let mut cfg = vertex_model(&Preparation { cells: 500, seed: 3, lloyd: 5 }, 1.0, 1.0, 1.0, 3.7).unwrap();
    minimize_vertex(&mut cfg, &MinimizeOptions::default(), &Default::default()).unwrap();
    compare(&cfg);
}
