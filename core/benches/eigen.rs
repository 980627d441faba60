//! Dense eigenvalues, values only, where the crate's own reductions replace faer's: the
//! tridiagonal eigenvalues (faer's QR iteration against the Pal-Walker-Kahan QL of
//! `linalg::eigen::pwk`), one spectrum (faer's one-stage `self_adjoint_eigenvalues` against
//! `linalg::eigen::two_stage`), and the dense analysis's pair of spectra, H's and P's (faer's two
//! one after the other against `linalg::eigen::eigenvalues_of_pair`). The matrices are a
//! disordered, stretched triangular spring network's Hessian and prestress matrix, 2048 dofs.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use rigidity_core::faer::dyn_stack::{MemBuffer, MemStack};
use rigidity_core::faer::linalg::evd::tridiagonal_self_adjoint_evd;
use rigidity_core::faer::{Col, Mat, Par, Side};
use rigidity_core::linalg::eigen::{eigenvalues_of_pair, pwk, two_stage};
use rigidity_core::linalg::parallelism::{deterministic, use_deterministic_parallelism};

mod common;
use common::network;

/// The dense Hessian and prestress matrix of a 2 n^2-dof network.
fn matrices(n: usize) -> (Mat<f64>, Mat<f64>) {
    let asm = network(n).assemble().unwrap();
    (asm.hessian.to_dense(), asm.prestress.to_dense())
}

fn faer_tridiagonal(d: &[f64], e: &[f64]) -> Vec<f64> {
    let n = d.len();
    let (dc, ec) =
        (Col::from_fn(n, |i| d[i]), Col::from_fn(n, |i| e.get(i).copied().unwrap_or(0.0)));
    let mut s = Col::<f64>::zeros(n);
    let mut buf =
        MemBuffer::new(rigidity_core::faer::linalg::temp_mat_scratch::<f64>(n, 1).array(2));
    let stack = MemStack::new(&mut buf);
    tridiagonal_self_adjoint_evd(
        dc.as_diagonal(),
        ec.as_diagonal(),
        s.as_diagonal_mut(),
        None,
        Par::Seq,
        stack,
        Default::default(),
    )
    .unwrap();
    s.iter().copied().collect()
}

fn eigen(c: &mut Criterion) {
    rigidity_core::linalg::subnormal::flush_subnormals_to_zero();
    use_deterministic_parallelism();
    let (h, p) = matrices(32);
    let n = h.nrows();

    let mut g = c.benchmark_group("tridiagonal eigenvalues");
    g.sample_size(20);
    let mut state = 1u64;
    let mut next = move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let d: Vec<f64> = (0..n).map(|_| next()).collect();
    let e: Vec<f64> = (0..n - 1).map(|_| next()).collect();
    g.bench_function(BenchmarkId::new("faer QR", n), |b| b.iter(|| faer_tridiagonal(&d, &e)));
    g.bench_function(BenchmarkId::new("PWK QL", n), |b| b.iter(|| pwk::eigenvalues(&d, &e)));
    g.finish();

    let mut g = c.benchmark_group("Hessian eigenvalues");
    g.sample_size(10);
    g.bench_function(BenchmarkId::new("faer one-stage", n), |b| {
        b.iter(|| h.self_adjoint_eigenvalues(Side::Lower).unwrap())
    });
    g.bench_function(BenchmarkId::new("two-stage", n), |b| {
        b.iter(|| two_stage::eigenvalues(h.as_ref(), deterministic()).unwrap())
    });
    g.finish();

    let mut g = c.benchmark_group("Hessian and prestress eigenvalues");
    g.sample_size(10);
    g.bench_function(BenchmarkId::new("faer one after the other", n), |b| {
        b.iter(|| {
            let x = h.self_adjoint_eigenvalues(Side::Lower).unwrap();
            (x, p.self_adjoint_eigenvalues(Side::Lower).unwrap())
        })
    });
    g.bench_function(BenchmarkId::new("pair side by side", n), |b| {
        b.iter(|| eigenvalues_of_pair(h.as_ref(), p.as_ref(), ["H", "P"]).unwrap())
    });
    g.finish();
}

criterion_group!(benches, eigen);
criterion_main!(benches);
