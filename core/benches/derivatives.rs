//! Value + gradient + Hessian of one spring: hand-written against num-dual (ns per constraint).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rigidity_core::constraint::dual::DualSet;
use rigidity_core::constraint::spring::{
    triangulated_lattice, DualSpring, HandSpringSet, LeesEdwards,
};
use rigidity_core::{ConstraintSet, Local, Order};

fn bench_set(c: &mut Criterion, group: &str, sets: &[(&str, &dyn ConstraintSet)], vars: &[f64]) {
    let mut g = c.benchmark_group(group);
    let n = sets[0].1.len();
    g.throughput(Throughput::Elements(n as u64));
    for order in [Order::Gradient, Order::Hessian] {
        for (name, set) in sets {
            let id = BenchmarkId::new(*name, format!("{order:?}"));
            let mut q = [0.0; 16];
            let mut grad = [0.0; 16];
            let mut hess = vec![0.0; 256];
            g.bench_function(id, |b| {
                b.iter(|| {
                    let mut acc = 0.0;
                    for a in 0..n {
                        let st = set.stencil(a);
                        let k = st.len();
                        for (slot, &v) in st.iter().enumerate() {
                            q[slot] = vars[v];
                        }
                        let nh = if order == Order::Hessian { k * k } else { 0 };
                        let mut out = Local::new(order, &mut grad[..k], &mut hess[..nh]);
                        set.evaluate(a, &q[..k], &mut out).unwrap();
                        acc += out.value
                            + out.gradient[0]
                            + out.hessian.first().copied().unwrap_or(0.0);
                    }
                    std::hint::black_box(acc)
                })
            });
        }
    }
    g.finish();
}

fn springs(c: &mut Criterion) {
    let (coords, springs, side) = triangulated_lattice(20, 0.2, 0.9, 1);
    let le =
        LeesEdwards { lx: side, ly: side, gamma_var: coords.len(), dilation_var: coords.len() + 1 };
    let mut vars = coords.clone();
    vars.extend([0.01, 0.0]);
    let hand = HandSpringSet::new(springs.clone(), le, 2.0);
    let dsl = rigidity_core::constraint::spring::dsl_spring_set(&springs, le, 2.0);
    let dual = DualSet::new(DualSpring::new(springs, le, 2.0));
    bench_set(c, "spring", &[("hand-written", &hand), ("DSL", &dsl), ("num-dual", &dual)], &vars);
}

criterion_group!(benches, springs);
criterion_main!(benches);
