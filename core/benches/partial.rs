//! The lowest 20 eigenpairs of a large sparse Hessian by the three shift-invert eigensolvers: a
//! stretched, disordered triangular spring network, whose low spectrum is dense (phonons,
//! lambda_j ~ j lambda_1) above the two exact zeros of the translations. And a zero count with
//! many zeros, from eigenpairs and by inertia: the Laplacian of r disjoint rings (r exact zeros).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use rigidity_core::linalg::partial::{lowest_eigenpairs, PartialMethod, PartialOptions};

mod common;
use common::network;

fn hessian(n: usize) -> rigidity_core::faer::sparse::SparseColMat<usize, f64> {
    network(n).assemble().unwrap().hessian
}

fn partial(c: &mut Criterion) {
    let mut g = c.benchmark_group("lowest 20 Hessian eigenpairs");
    g.sample_size(10);
    // 2 n^2 dofs: n = 100 gives 2 x 10^4, n = 200 gives 8 x 10^4.
    for n in [100usize, 200] {
        let h = hessian(n);
        for (name, method) in [
            ("auto", PartialMethod::Auto),
            ("lanczos", PartialMethod::Lanczos),
            ("subspace", PartialMethod::SubspaceIteration),
        ] {
            let opts = PartialOptions { method, ..Default::default() };
            let s = lowest_eigenpairs(&h, 20, &opts).unwrap();
            assert!(s.converged, "{name}: not converged");
            eprintln!(
                "{name}, {} dofs: {} solves, lambda_20 = {:.6e}",
                h.nrows(),
                s.solves,
                s.values[19]
            );
            g.bench_function(BenchmarkId::new(name, h.nrows()), |b| {
                b.iter(|| lowest_eigenpairs(&h, 20, &opts).unwrap())
            });
        }
    }
    g.finish();
}

/// The graph Laplacian of `rings` disjoint rings of `n` points: `rings` exact zero eigenvalues.
fn rings(rings: usize, n: usize) -> rigidity_core::faer::sparse::SparseColMat<usize, f64> {
    use rigidity_core::faer::sparse::{SparseColMat, Triplet};
    let mut t = Vec::new();
    for r in 0..rings {
        for i in 0..n {
            let (a, b) = (r * n + i, r * n + (i + 1) % n);
            t.extend([
                Triplet::new(a, a, 1.0),
                Triplet::new(b, b, 1.0),
                Triplet::new(a, b, -1.0),
                Triplet::new(b, a, -1.0),
            ]);
        }
    }
    SparseColMat::try_new_from_triplets(rings * n, rings * n, &t).unwrap()
}

fn zero_count(c: &mut Criterion) {
    use rigidity_core::analysis::modes::count_zeros_by_inertia;
    use rigidity_core::linalg::partial::count_lowest_zeros;
    let mut g = c.benchmark_group("zero count of r disjoint rings of 20");
    g.sample_size(10);
    for r in [100usize, 250] {
        let a = rings(r, 20);
        let opts = PartialOptions::default();
        let (z, _) = count_lowest_zeros(&a, 4, 1e-10, 1e3, &opts).unwrap();
        let by_inertia = count_zeros_by_inertia(&a, 1e-10, 1e3).unwrap().unwrap();
        assert_eq!((z.count, by_inertia.count), (r, r));
        g.bench_function(BenchmarkId::new("eigenpairs", r), |b| {
            b.iter(|| count_lowest_zeros(&a, 4, 1e-10, 1e3, &opts).unwrap())
        });
        g.bench_function(BenchmarkId::new("inertia", r), |b| {
            b.iter(|| count_zeros_by_inertia(&a, 1e-10, 1e3).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, partial, zero_count);
criterion_main!(benches);
