//! The periodic Voronoi tessellation of N_cell uniform random points (the generator's first
//! step, before the Lloyd steps): the points with their images within the default margin of the
//! box, against all eight images (the baseline), in the same run.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rigidity_models::generate::voronoi::{tessellate, tessellate_from};

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("periodic Voronoi tessellation");
    g.sample_size(10);
    for cells in [10_000usize, 100_000] {
        let side = (cells as f64).sqrt();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let points: Vec<f64> = (0..2 * cells).map(|_| rng.random_range(0.0..side)).collect();
        g.throughput(Throughput::Elements(cells as u64));
        g.bench_function(BenchmarkId::new("images near the box", cells), |b| {
            b.iter(|| tessellate(&points, side).unwrap())
        });
        g.bench_function(BenchmarkId::new("all eight images", cells), |b| {
            b.iter(|| tessellate_from(&points, side, side).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
