//! Value + gradient + Hessian of the springs of a network: hand-written, the DSL compiled by the
//! macro, the same source compiled at run time to a tape, and num-dual (throughput in springs);
//! and the time to compile the spring's source at run time.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rigidity_core::constraint::dsl::LocalKernel;
use rigidity_core::constraint::dual::DualSet;
use rigidity_core::constraint::spring::DslSpring;
use rigidity_core::constraint::spring::{
    triangulated_lattice, DualSpring, HandSpringSet, LeesEdwards,
};
use rigidity_core::constraint::tape::{Kernel, TapeSet};
use rigidity_core::{ConstraintSet, Order};

/// Every constraint of each set evaluated as the system evaluates them: one `evaluate_block` over
/// the set, stencils gathered from the global variables, outputs checked for finiteness.
fn bench_set(c: &mut Criterion, group: &str, sets: &[(&str, &dyn ConstraintSet)], vars: &[f64]) {
    let mut g = c.benchmark_group(group);
    let m = sets[0].1.len();
    let n = sets[0].1.max_stencil();
    g.throughput(Throughput::Elements(m as u64));
    for order in [Order::Gradient, Order::Hessian] {
        for (name, set) in sets {
            let id = BenchmarkId::new(*name, format!("{order:?}"));
            let mut values = vec![0.0; m];
            let mut grads = vec![0.0; m * n];
            let nh = if order == Order::Hessian { m * n * n } else { 0 };
            let mut hess = vec![0.0; nh];
            g.bench_function(id, |b| {
                b.iter(|| {
                    set.evaluate_block(0, vars, order, &mut values, &mut grads, &mut hess).unwrap();
                    std::hint::black_box(
                        values[m - 1] + grads[5] + hess.first().copied().unwrap_or(0.0),
                    )
                })
            });
        }
    }
    g.finish();
}

fn springs(c: &mut Criterion) {
    let (coords, springs, side) = triangulated_lattice(20, 0.2, 0.9, 1);
    let le = LeesEdwards::square(side, coords.len());
    let mut vars = coords.clone();
    vars.extend([0.01, 0.0]);
    let hand = HandSpringSet::new(springs.clone(), le, 2.0);
    let dsl = rigidity_core::constraint::spring::dsl_spring_set(&springs, le, 2.0);
    let mut tape = TapeSet::named(Kernel::compile_one(DslSpring::SOURCE).unwrap(), "spring");
    for a in 0..dsl.len() {
        let p = dsl.params(a);
        tape.push(dsl.stencil(a), &[p.shift[0], p.shift[1], p.lx, p.ly, p.l0, p.c]).unwrap();
    }
    let dual = DualSet::new(DualSpring::new(springs, le, 2.0));
    bench_set(
        c,
        "spring",
        &[("hand-written", &hand), ("DSL", &dsl), ("run-time tape", &tape), ("num-dual", &dual)],
        &vars,
    );
}

/// Compiling the spring from source at run time: parse, lower, differentiate twice, order.
fn compile(c: &mut Criterion) {
    c.bench_function("compile the spring from source", |b| {
        b.iter(|| Kernel::compile_one(std::hint::black_box(DslSpring::SOURCE)).unwrap())
    });
}

criterion_group!(benches, springs, compile);
criterion_main!(benches);
