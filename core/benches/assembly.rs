//! Assembly of R and H (with Gram, P and the parameter blocks) for large spring networks.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rigidity_core::Order;

mod common;
use common::network;

fn assembly(c: &mut Criterion) {
    let mut g = c.benchmark_group("assembly");
    g.sample_size(10);
    // 3 n^2 springs: n = 183 gives 1.0e5, n = 577 gives 1.0e6.
    for n in [183usize, 577] {
        let system = network(n);
        let m = system.n_constraints();
        g.throughput(Throughput::Elements(m as u64));
        system.assemble().unwrap(); // the pattern is built once per topology
        g.bench_function(BenchmarkId::new("R, Gram, P, H", m), |b| {
            b.iter(|| system.assemble().unwrap())
        });
        g.bench_function(BenchmarkId::new("energy gradient", m), |b| {
            b.iter(|| system.evaluate(Order::Gradient).unwrap().energy_gradient())
        });
        // As a FIRE step does it: the evaluation's buffers and the gradient's kept.
        let mut kept = system.evaluate(Order::Gradient).unwrap();
        let mut grad = vec![0.0; system.n_dof()];
        g.bench_function(BenchmarkId::new("energy gradient, buffers reused", m), |b| {
            b.iter(|| {
                kept.recompute(&system, Order::Gradient).unwrap();
                kept.energy_gradient_into(&mut grad);
                kept.energy()
            })
        });
        g.bench_function(BenchmarkId::new("pattern (once per topology)", m), |b| {
            b.iter_with_large_drop(|| network(n).assemble().unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, assembly);
criterion_main!(benches);
