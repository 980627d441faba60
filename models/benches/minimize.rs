//! Minimising a 1000-vertex spring network (N_cell = 500) from its Voronoi start at l0 = 0.61:
//! FIRE alone (force cutoff 1e-12, the paper's) against FIRE to 1e-6 then Newton with the exact
//! Hessian. The final max force of each is printed once before timing.

use criterion::{criterion_group, criterion_main, Criterion};
use rigidity_models::build_system;
use rigidity_models::generate::{spring_network, Preparation};
use rigidity_models::model::minimize::{minimize, MinimizeOptions};

fn bench(c: &mut Criterion) {
    let cfg = spring_network(&Preparation { cells: 500, seed: 1, lloyd: 5, spv: None }, 2.0, 0.61)
        .unwrap();
    let fire_only = MinimizeOptions { newton_steps: 0, ..Default::default() };
    let with_newton = MinimizeOptions::default();
    for (name, opts) in [("FIRE alone", &fire_only), ("FIRE + Newton", &with_newton)] {
        let mut m = build_system(&cfg).unwrap();
        let r = minimize(&mut m.system, opts).unwrap();
        eprintln!(
            "{name}: {} FIRE steps, {} Newton steps, final max force {:.3e}, energy {:.15e}",
            r.fire_steps, r.newton_steps, r.max_force, r.energy
        );
    }
    let mut g = c.benchmark_group("minimize 1000-vertex spring network, l0 = 0.61");
    g.sample_size(10);
    for (name, opts) in [("FIRE alone", fire_only), ("FIRE + Newton", with_newton)] {
        g.bench_function(name, |b| {
            b.iter_batched(
                || build_system(&cfg).unwrap(),
                |mut m| minimize(&mut m.system, &opts).unwrap(),
                criterion::BatchSize::LargeInput,
            )
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
