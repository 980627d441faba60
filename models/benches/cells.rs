//! A hexagonal cell's area and perimeter (value + gradient + Hessian): the DSL's generated code
//! and the same source compiled at run time to a tape, against the hand-written baseline and
//! num-dual, ns per cell.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rigidity_core::constraint::dsl::{KernelSet, LocalKernel};
use rigidity_core::constraint::dual::{DualConstraint, DualSet, Scalar};
use rigidity_core::constraint::tape::{Kernel, TapeSet};
use rigidity_core::{ConstraintSet, Order};
use rigidity_models::model::baseline::{CellKind, HandCells};
use rigidity_models::model::constraints::{
    CellArea, CellAreaParams, CellPerimeter, CellPerimeterParams,
};

const N: usize = 14; // 6 corners, gamma, eps
const CELLS: usize = 1000;

/// Area and perimeter of a hexagon through num-dual: f = c (A - a0) + 0 and c (P - p0).
struct DualCells {
    stencils: Vec<[usize; N]>,
    shifts: Vec<[[f64; 2]; 6]>,
    perimeter: bool,
}

impl DualConstraint<N> for DualCells {
    fn name(&self) -> &str {
        "cell"
    }
    fn len(&self) -> usize {
        self.stencils.len()
    }
    fn stencil(&self, a: usize) -> &[usize; N] {
        &self.stencils[a]
    }
    fn value<D: Scalar>(&self, a: usize, q: [D; N]) -> D {
        let (lx, ly) = (30.0, 30.0);
        let (gamma, s) = (q[12], q[13] + 1.0);
        let sh = &self.shifts[a];
        let corner = |k: usize| {
            (q[2 * k] + gamma * (sh[k][1] * ly) + sh[k][0] * lx, q[2 * k + 1] + sh[k][1] * ly)
        };
        let mut acc = D::from(0.0);
        for k in 0..6 {
            let (p, r) = (corner(k), corner((k + 1) % 6));
            acc += if self.perimeter {
                let (dx, dy) = (r.0 - p.0, r.1 - p.1);
                (dx * dx + dy * dy).sqrt()
            } else {
                (p.0 * r.1 - p.1 * r.0) * 0.5
            };
        }
        if self.perimeter {
            (acc * s - 3.8) * 1.0
        } else {
            (acc * s * s - 1.0) * 1.0
        }
    }
}

fn bench(c: &mut Criterion) {
    // 1000 jittered hexagons, each with its own 12 coordinates, plus gamma and eps.
    let mut vars = Vec::new();
    let mut stencils = Vec::new();
    let mut shifts = Vec::new();
    let mut rng = rigidity_core::random::SplitMix64::new(3);
    for a in 0..CELLS {
        let base = vars.len();
        for k in 0..6 {
            let t = std::f64::consts::TAU * k as f64 / 6.0;
            vars.push((a % 30) as f64 + 0.62 * t.cos() + 0.05 * rng.uniform());
            vars.push((a / 30) as f64 + 0.62 * t.sin() + 0.05 * rng.uniform());
        }
        let mut st = [0usize; N];
        for (i, s) in st.iter_mut().take(12).enumerate() {
            *s = base + i;
        }
        stencils.push(st);
        shifts.push([
            [0.0, 0.0],
            [0.0, 0.0],
            [0.0, (a % 2) as f64],
            [0.0, 0.0],
            [(a % 3 == 0) as i32 as f64, 0.0],
            [0.0, 0.0],
        ]);
    }
    let (gv, ev) = (vars.len(), vars.len() + 1);
    vars.extend([0.01, 0.0]);
    for st in &mut stencils {
        st[12] = gv;
        st[13] = ev;
    }
    let mut hand_a = HandCells::new(CellKind::Area, 30.0, 30.0, 1.0, 1.0);
    let mut hand_p = HandCells::new(CellKind::Perimeter, 30.0, 30.0, 3.8, 1.0);
    let mut dsl_a = KernelSet::<CellArea>::new();
    let mut dsl_p = KernelSet::<CellPerimeter>::new();
    for (st, sh) in stencils.iter().zip(&shifts) {
        hand_a.push(st, sh.to_vec());
        hand_p.push(st, sh.to_vec());
        dsl_a
            .push(st, CellAreaParams { shifts: sh.to_vec(), lx: 30.0, ly: 30.0, a0: 1.0, c: 1.0 })
            .unwrap();
        dsl_p
            .push(
                st,
                CellPerimeterParams { shifts: sh.to_vec(), lx: 30.0, ly: 30.0, p0: 3.8, c: 1.0 },
            )
            .unwrap();
    }
    let dual_a = DualSet::new(DualCells {
        stencils: stencils.clone(),
        shifts: shifts.clone(),
        perimeter: false,
    });
    let mut tape_a = TapeSet::new(Kernel::compile_one(CellArea::SOURCE).unwrap());
    let mut tape_p = TapeSet::new(Kernel::compile_one(CellPerimeter::SOURCE).unwrap());
    for (st, sh) in stencils.iter().zip(&shifts) {
        let mut flat: Vec<f64> = sh.iter().flatten().copied().collect();
        flat.extend([30.0, 30.0, 1.0, 1.0]);
        tape_a.push(st, &flat).unwrap();
        *flat.last_mut().unwrap() = 1.0;
        flat[2 * sh.len() + 2] = 3.8;
        tape_p.push(st, &flat).unwrap();
    }
    let dual_p = DualSet::new(DualCells { stencils, shifts, perimeter: true });
    let backends: [(&str, &dyn ConstraintSet, &dyn ConstraintSet); 4] = [
        ("hand-written", &hand_a, &hand_p),
        ("DSL", &dsl_a, &dsl_p),
        ("run-time tape", &tape_a, &tape_p),
        ("num-dual", &dual_a, &dual_p),
    ];

    let mut g = c.benchmark_group("hexagonal cell, area + perimeter");
    g.throughput(Throughput::Elements(CELLS as u64));
    for order in [Order::Gradient, Order::Hessian] {
        for (name, area, per) in backends {
            // As the system evaluates: one evaluate_block per set, gathering from the variables.
            let mut values = vec![0.0; CELLS];
            let mut grads = vec![0.0; CELLS * N];
            let mut hess = vec![0.0; if order == Order::Hessian { CELLS * N * N } else { 0 }];
            g.bench_function(BenchmarkId::new(name, format!("{order:?}")), |b| {
                b.iter(|| {
                    let mut acc = 0.0;
                    for set in [area, per] {
                        set.evaluate_block(0, &vars, order, &mut values, &mut grads, &mut hess)
                            .unwrap();
                        acc += values[CELLS - 1] + grads[3] + hess.get(5).copied().unwrap_or(0.0);
                    }
                    std::hint::black_box(acc)
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
