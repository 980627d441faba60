//! The full analysis (three spectra, modes, G, the second-order test) of a 2000-dof system, with
//! the dense symmetric eigendecomposition of its Hessian alone beside it, and the shear modulus by
//! the dense and by the sparse path. The second-order decision on m = 6 zero modes and k = 9
//! forms: by the certified homotopy (traceless forms: no definite combination), against the same
//! forms made definite (the certificate alone) as the baseline.

use criterion::{criterion_group, criterion_main, Criterion};
use rigidity_core::analysis::{analyze, AnalysisOptions, Method};
use rigidity_core::constraint::spring::{triangulated_lattice, HandSpringSet};
use rigidity_core::linalg::eigen::eigh;
use rigidity_core::system::motions::translations;
use rigidity_core::system::PeriodicBox;
use rigidity_core::System;

fn network() -> (System, f64) {
    // 32 x 32 points: 2048 dofs, 3072 springs.
    let (coords, springs, side) = triangulated_lattice(32, 0.2, 0.9, 1);
    let n = coords.len() / 2;
    let dof: Vec<Option<usize>> = (0..2 * n).map(Some).collect();
    let mut b = System::builder(coords, 2);
    let le = b.periodic_box(PeriodicBox { lx: side, ly: side, gamma: 0.0, lz: None });
    let sys = b
        .constraints(HandSpringSet::new(springs, le, 2.0))
        .trivial_motions(translations(n, 2, &dof, 2 * n))
        .build()
        .unwrap();
    (sys, side * side)
}

fn analysis(c: &mut Criterion) {
    let (mut sys, volume) = network();
    let opts = AnalysisOptions { method: Method::Dense, ..Default::default() };
    let h = sys.assemble().unwrap().hessian.to_dense();
    let mut g = c.benchmark_group("analysis-2048-dof");
    g.sample_size(10);
    g.bench_function("eigh of H (values and vectors)", |b| {
        b.iter(|| eigh(h.as_ref(), true, "H").unwrap())
    });
    g.bench_function("eigh of H (values)", |b| b.iter(|| eigh(h.as_ref(), false, "H").unwrap()));
    g.bench_function("full analysis", |b| b.iter(|| analyze(&mut sys, &opts).unwrap()));
    // G by Eq. 1 from the eigenpairs against G by a sparse Cholesky solve with one point held.
    let asm = sys.assemble().unwrap();
    let gamma = sys.shear_parameter().unwrap();
    g.bench_function("shear modulus, dense (eigh with vectors + Eq. 1)", |b| {
        b.iter(|| {
            let e = eigh(asm.hessian.to_dense().as_ref(), true, "H").unwrap();
            rigidity_core::analysis::shear::shear_modulus(&asm, &e, gamma, volume, 1e-10)
        })
    });
    g.bench_function("shear modulus, sparse (Cholesky, one point held)", |b| {
        b.iter(|| {
            rigidity_core::analysis::shear::shear_modulus_sparse(&asm, gamma, volume, &[0, 1])
                .unwrap()
        })
    });
    g.finish();
}

/// k traceless symmetric m x m forms from a seeded generator.
fn traceless_forms(k: usize, m: usize, seed: u64) -> Vec<faer::Mat<f64>> {
    let mut rng = rigidity_core::random::SplitMix64::new(seed);
    (0..k)
        .map(|_| {
            let a = faer::Mat::from_fn(m, m, |_, _| rng.normal());
            let mut a = faer::Mat::from_fn(m, m, |i, j| 0.5 * (a[(i, j)] + a[(j, i)]));
            let t = (0..m).map(|i| a[(i, i)]).sum::<f64>() / m as f64;
            (0..m).for_each(|i| a[(i, i)] -= t);
            a
        })
        .collect()
}

fn second_order(c: &mut Criterion) {
    use rigidity_core::analysis::second_order::{decide, Method, SecondOrderOptions};
    let (k, m) = (9, 6);
    let opts = SecondOrderOptions::default();
    let forms = traceless_forms(k, m, 3);
    let mut definite = forms.clone();
    (0..m).for_each(|i| definite[0][(i, i)] += 50.0);
    let scales = vec![1.0; k];
    assert_eq!(decide(&forms, &scales, m, &opts).unwrap().method, Method::Homotopy);
    assert_eq!(decide(&definite, &scales, m, &opts).unwrap().method, Method::DefiniteCombination);
    let mut g = c.benchmark_group("second-order-m6-k9");
    g.sample_size(10);
    g.bench_function("homotopy (no definite combination)", |b| {
        b.iter(|| decide(&forms, &scales, m, &opts).unwrap())
    });
    g.bench_function("certificate (a definite combination)", |b| {
        b.iter(|| decide(&definite, &scales, m, &opts).unwrap())
    });
}

criterion_group!(benches, analysis, second_order);
criterion_main!(benches);
