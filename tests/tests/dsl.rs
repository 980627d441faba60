//! The constraint language's two back-ends (the `#[constraint]` macro's generated code and the
//! run-time tape compiled from the same source) against each other (1e-14 relative), against
//! num-dual on the same expressions (1e-13) and against finite differences (1e-7), on random
//! inputs; and random expressions through the run-time compiler against num-dual.

use num_dual::DualNum;
use proptest::prelude::*;
use rigidity_core::constraint::dsl::{KernelSet, LocalKernel};
use rigidity_core::constraint::dual::{DualConstraint, DualSet, FnSet, Scalar};
use rigidity_core::constraint::tape::{Kernel, TapeSet};
use rigidity_core::system::fd::{check_constraints, FdOptions};
use rigidity_core::{constraint, ConstraintSet, LocalBuffers, Order, System};
use rigidity_models::model::constraints::*;

/// Local value, gradient and Hessian of constraint 0 of the first set.
fn local(system: &System) -> LocalBuffers {
    system.local_derivatives(0, 0, Order::Hessian).unwrap()
}

/// Two exact back-ends differ by rounding, which is relative to the size of the terms a
/// derivative is summed from, not to the derivative itself: near a stationary shape (an almost
/// equilateral triangle for the shape index) the gradient is a cancellation of O(|f| / size)
/// terms. The inputs here have size ~1, so the gradient's scale is at least |f| and the Hessian's
/// at least the gradient's.
fn agree(a: &LocalBuffers, b: &LocalBuffers, tol: f64, what: &str) {
    let scale = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let gs = scale(&b.gradient).max(b.value.abs()).max(1e-300);
    let hs = scale(&b.hessian).max(gs);
    assert!(
        (a.value - b.value).abs() <= tol * b.value.abs().max(gs),
        "{what}: value {} vs {}",
        a.value,
        b.value
    );
    for (k, (x, y)) in a.gradient.iter().zip(&b.gradient).enumerate() {
        assert!((x - y).abs() <= tol * gs, "{what}: gradient[{k}] {x} vs {y}");
    }
    for (k, (x, y)) in a.hessian.iter().zip(&b.hessian).enumerate() {
        assert!((x - y).abs() <= tol * hs, "{what}: Hessian[{k}] {x} vs {y}");
    }
}

fn fd_ok(system: &System, what: &str) {
    let r = check_constraints(system, &FdOptions::default()).unwrap();
    assert!(r.worst_error() < 1e-7, "{what}: {r}");
}

#[derive(Clone, Copy)]
enum Cell {
    Area,
    Perimeter,
    ShapeIndex,
}

/// num-dual reference for the cell constraints, N = 2 n + 2.
struct CellRef<const N: usize> {
    stencil: [usize; N],
    which: Cell,
    shifts: Vec<[f64; 2]>,
    lx: f64,
    ly: f64,
    target: f64,
    c: f64,
}

impl<const N: usize> DualConstraint<N> for CellRef<N> {
    fn name(&self) -> &str {
        "reference"
    }
    fn len(&self) -> usize {
        1
    }
    fn stencil(&self, _a: usize) -> &[usize; N] {
        &self.stencil
    }
    fn value<D: Scalar>(&self, _a: usize, q: [D; N]) -> D {
        let n = (N - 2) / 2;
        let (gamma, s) = (q[N - 2], q[N - 1] + 1.0);
        let corner = |k: usize| {
            let sh = self.shifts[k];
            (q[2 * k] + gamma * (sh[1] * self.ly) + sh[0] * self.lx, q[2 * k + 1] + sh[1] * self.ly)
        };
        let (mut twice, mut per) = (D::from(0.0), D::from(0.0));
        for k in 0..n {
            let (a, b) = (corner(k), corner((k + 1) % n));
            twice += a.0 * b.1 - a.1 * b.0;
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            per += (dx * dx + dy * dy).sqrt();
        }
        match self.which {
            Cell::Area => (twice * s * s * 0.5 - self.target) * self.c,
            Cell::Perimeter => (per * s - self.target) * self.c,
            Cell::ShapeIndex => per / (twice * 0.5).sqrt() - self.target,
        }
    }
}

fn cell_case<const N: usize>(radii: &[f64], shifts_in: &[i32], gamma: f64, eps: f64) {
    let n = (N - 2) / 2;
    let (lx, ly) = (3.0, 2.5);
    // Corners of a star-shaped polygon, each stored as the image -shift of the point it shows.
    let mut coords = Vec::new();
    let mut shifts = Vec::new();
    for k in 0..n {
        let t = std::f64::consts::TAU * k as f64 / n as f64;
        let r = radii[k % radii.len()];
        let sh = [
            shifts_in[(2 * k) % shifts_in.len()] as f64,
            shifts_in[(2 * k + 1) % shifts_in.len()] as f64,
        ];
        let (px, py) = (1.0 + r * t.cos(), 1.0 + r * t.sin());
        coords.push(px - sh[0] * lx - sh[1] * gamma * ly);
        coords.push(py - sh[1] * ly);
        shifts.push(sh);
    }
    let stencil: Vec<usize> = (0..N).collect();
    for which in [Cell::Area, Cell::Perimeter, Cell::ShapeIndex] {
        let build = |set: Box<dyn ConstraintSet>| {
            System::builder(coords.clone(), 2)
                .parameter("gamma", gamma)
                .parameter("dilation", eps)
                .boxed_constraints(set)
                .build()
                .unwrap()
        };
        let (target, c) = (0.7, 1.3);
        let dsl: Box<dyn ConstraintSet> = match which {
            Cell::Area => {
                let mut s = KernelSet::<CellArea>::new();
                s.push(&stencil, CellAreaParams { shifts: shifts.clone(), lx, ly, a0: target, c })
                    .unwrap();
                Box::new(s)
            }
            Cell::Perimeter => {
                let mut s = KernelSet::<CellPerimeter>::new();
                s.push(
                    &stencil,
                    CellPerimeterParams { shifts: shifts.clone(), lx, ly, p0: target, c },
                )
                .unwrap();
                Box::new(s)
            }
            Cell::ShapeIndex => {
                let mut s = KernelSet::<CellShapeIndex>::new();
                s.push(
                    &stencil,
                    CellShapeIndexParams { shifts: shifts.clone(), lx, ly, s0: target },
                )
                .unwrap();
                Box::new(s)
            }
        };
        let reference = DualSet::new(CellRef::<N> {
            stencil: core::array::from_fn(|i| i),
            which,
            shifts: shifts.clone(),
            lx,
            ly,
            target,
            c,
        });
        let source =
            [CellArea::SOURCE, CellPerimeter::SOURCE, CellShapeIndex::SOURCE][which as usize];
        let mut flat: Vec<f64> = shifts.iter().flatten().copied().collect();
        flat.extend([lx, ly, target]);
        if !matches!(which, Cell::ShapeIndex) {
            flat.push(c);
        }
        let mut tape = TapeSet::new(Kernel::compile_one(source).unwrap());
        tape.push(&stencil, &flat).unwrap();
        let (sd, sr, st) = (build(dsl), build(Box::new(reference)), build(Box::new(tape)));
        let name =
            format!("{} corners, {}", n, ["area", "perimeter", "shape index"][which as usize]);
        agree(&local(&sd), &local(&sr), 1e-13, &name);
        agree(&local(&st), &local(&sd), 1e-14, &format!("{name}, run-time tape"));
        fd_ok(&sd, &name);
    }
}

/// Regular polygons are stationary points of the shape index: its gradient vanishes by
/// cancellation, and the back-ends must still agree to the rounding of the terms.
#[test]
fn regular_polygons_agree_at_the_shape_index_minimum() {
    cell_case::<8>(&[1.0], &[0], 0.0, 0.0);
    cell_case::<10>(&[1.0], &[1, -1], 0.1, 0.0);
    cell_case::<14>(&[0.8], &[0], -0.1, 0.02);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, .. ProptestConfig::default() })]

    #[test]
    fn cells_agree_with_num_dual_and_finite_differences(
        radii in prop::collection::vec(0.6f64..1.4, 9),
        shifts in prop::collection::vec(-1i32..=1, 18),
        gamma in -0.2f64..0.2, eps in -0.05f64..0.05,
    ) {
        cell_case::<8>(&radii, &shifts, gamma, eps);
        cell_case::<10>(&radii, &shifts, gamma, eps);
        cell_case::<12>(&radii, &shifts, gamma, eps);
        cell_case::<14>(&radii, &shifts, gamma, eps);
        cell_case::<16>(&radii, &shifts, gamma, eps);
        cell_case::<18>(&radii, &shifts, gamma, eps);
        cell_case::<20>(&radii, &shifts, gamma, eps);
    }

    #[test]
    fn hand_written_cells_agree_with_the_dsl(
        radii in prop::collection::vec(0.6f64..1.4, 6),
        shifts in prop::collection::vec(-1i32..=1, 12),
        gamma in -0.2f64..0.2, eps in -0.05f64..0.05,
    ) {
        use rigidity_models::model::baseline::{CellKind, HandCells};
        let (lx, ly) = (3.0, 2.5);
        let n = 6;
        let mut coords = Vec::new();
        let mut sh = Vec::new();
        for k in 0..n {
            let t = std::f64::consts::TAU * k as f64 / n as f64;
            coords.push(1.0 + radii[k] * t.cos());
            coords.push(1.0 + radii[k] * t.sin());
            sh.push([shifts[2 * k] as f64, shifts[2 * k + 1] as f64]);
        }
        let stencil: Vec<usize> = (0..2 * n + 2).collect();
        let build = |set: Box<dyn ConstraintSet>| System::builder(coords.clone(), 2).parameter("gamma", gamma).parameter("dilation", eps).boxed_constraints(set).build().unwrap();
        let mut ha = HandCells::new(CellKind::Area, lx, ly, 0.7, 1.3);
        ha.push(&stencil, sh.clone());
        let mut da = KernelSet::<CellArea>::new();
        da.push(&stencil, CellAreaParams { shifts: sh.clone(), lx, ly, a0: 0.7, c: 1.3 }).unwrap();
        agree(&local(&build(Box::new(ha))), &local(&build(Box::new(da))), 1e-13, "hand-written area");
        let mut hp = HandCells::new(CellKind::Perimeter, lx, ly, 0.7, 1.3);
        hp.push(&stencil, sh.clone());
        let mut dp = KernelSet::<CellPerimeter>::new();
        dp.push(&stencil, CellPerimeterParams { shifts: sh.clone(), lx, ly, p0: 0.7, c: 1.3 }).unwrap();
        agree(&local(&build(Box::new(hp))), &local(&build(Box::new(dp))), 1e-13, "hand-written perimeter");
    }

    #[test]
    fn disk_overlap_agrees(q in prop::array::uniform4(-1.0f64..1.0), sy in -1i32..=1, gamma in -0.2f64..0.2, eps in -0.05f64..0.05) {
        let (lx, ly, sigma, k) = (4.0, 4.0, 1.7, 2.0);
        let rho2 = (q[2] - q[0] + sy as f64 * gamma * ly).powi(2) + (q[3] - q[1] + sy as f64 * ly).powi(2);
        prop_assume!(rho2 > 1e-4);
        let mut dsl = KernelSet::<DiskOverlap>::new();
        dsl.push(&[0, 1, 2, 3, 4, 5], DiskOverlapParams { shift: [0.0, sy as f64], lx, ly, sigma, c: f64::sqrt(k) }).unwrap();
        let reference = FnSet::new("reference", vec![[0, 1, 2, 3, 4, 5]], move |_a, [xi, yi, xj, yj, g, e]| {
            let s = e + 1.0;
            let dx = (xj - xi + g * (sy as f64 * ly)) * s;
            let dy = (yj - yi + sy as f64 * ly) * s;
            (-(dx * dx + dy * dy).sqrt() / sigma + 1.0) * f64::sqrt(k)
        });
        let build = |set: Box<dyn ConstraintSet>| System::builder(q.to_vec(), 2).parameter("gamma", gamma).parameter("dilation", eps).boxed_constraints(set).build().unwrap();
        let mut tape = TapeSet::new(Kernel::compile_one(DiskOverlap::SOURCE).unwrap());
        tape.push(&[0, 1, 2, 3, 4, 5], &[0.0, sy as f64, lx, ly, sigma, f64::sqrt(k)]).unwrap();
        let (a, b, t) = (build(Box::new(dsl)), build(Box::new(reference)), build(Box::new(tape)));
        agree(&local(&a), &local(&b), 1e-13, "disk overlap");
        agree(&local(&t), &local(&a), 1e-14, "disk overlap, run-time tape");
        fd_ok(&a, "disk overlap");
    }

    #[test]
    fn every_function_agrees(x in 0.2f64..1.5, y in -1.0f64..1.0, u in prop::array::uniform2(-1.0f64..1.0)) {
        let mut dsl = KernelSet::<EveryFunction>::new();
        dsl.push(&[0, 1, 2, 3], EveryFunctionParams { w: 0.3 }).unwrap();
        let reference = FnSet::new("reference", vec![[0, 1, 2, 3]], |_a, [x, y, ux, uy]| {
            let w = 0.3;
            (x * x + 1.0).sqrt() + (-(y * y)).exp() + (x.sin() + 2.0).ln() + y.cos() * (x * w).tan()
                + y.atan2(x + 3.0) + (x * x + y * y).sqrt() + ((x - y * 0.1) * (x - y * 0.1)).sqrt() + x.powi(3)
                + (y * y + 1.5).powf(1.7) + (ux * ux + uy * uy) + (ux * y - uy * x)
                + (ux * ux + uy * uy).sqrt() + (ux * ux + uy * uy) / 2.0 - x / (y * y + 2.0) + ((x * x + 1.0).ln() * (y * 0.5)).exp()
        });
        let build = |set: Box<dyn ConstraintSet>| System::builder(vec![x, y, u[0], u[1]], 1).boxed_constraints(set).build().unwrap();
        let mut tape = TapeSet::new(Kernel::compile_one(EveryFunction::SOURCE).unwrap());
        tape.push(&[0, 1, 2, 3], &[0.3]).unwrap();
        let (a, b, t) = (build(Box::new(dsl)), build(Box::new(reference)), build(Box::new(tape)));
        agree(&local(&a), &local(&b), 1e-13, "every function");
        agree(&local(&t), &local(&a), 1e-14, "every function, run-time tape");
        fd_ok(&a, "every function");
    }
}

/// Every function of the language in one constraint.
#[constraint]
fn every_function(x: f64, y: f64, u: Point, #[param] w: f64) -> f64 {
    sqrt(x * x + 1.0)
        + exp(-y * y)
        + ln(sin(x) + 2.0)
        + cos(y) * tan(w * x)
        + atan2(y, x + 3.0)
        + hypot(x, y)
        + abs(x - 0.1 * y)
        + powi(x, 3)
        + powf(y * y + 1.5, 1.7)
        + dot(u, u)
        + cross(u, vec2(x, y))
        + norm(u)
        + norm2(u) / 2.0
        - x / (y * y + 2.0)
        + (x * x + 1.0).powf(0.5 * y)
}

/// The inverse trigonometric functions, the signed angle, the one-sided functions and the named
/// constants, away from the ties where min, max and pos switch side.
#[constraint]
fn more_functions(x: f64, y: f64, u: Point, #[param] w: f64) -> f64 {
    acos(0.6 * sin(x))
        + asin(0.5 * y * w)
        + angle(u, vec2(x, y))
        + angle(vec2(1.0, 0.0), vec2(-1.0, 1e-3 + y * y))
        + min(x, y) * max(u.x, u.y + 3.0)
        + pos(x - 2.0)
        + pos(x + 2.0) * PI
        + std::f64::consts::TAU * y
        - E
}

proptest! {
    #[test]
    fn more_functions_agree(x in 0.2f64..1.5, y in -1.0f64..-0.25, u in prop::array::uniform2(-1.0f64..1.0)) {
        // Away from angle's branch cut (u antiparallel to (x, y)).
        let (nu, nv) = ((u[0] * u[0] + u[1] * u[1]).sqrt(), (x * x + y * y).sqrt());
        prop_assume!(nu > 0.1 && u[0] * x + u[1] * y > -0.9 * nu * nv);
        let mut dsl = KernelSet::<MoreFunctions>::new();
        dsl.push(&[0, 1, 2, 3], MoreFunctionsParams { w: 0.7 }).unwrap();
        let mut tape = TapeSet::new(Kernel::compile_one(MoreFunctions::SOURCE).unwrap());
        tape.push(&[0, 1, 2, 3], &[0.7]).unwrap();
        let reference = FnSet::new("reference", vec![[0, 1, 2, 3]], |_a, [x, y, ux, uy]| {
            type D = num_dual::Dual2SVec64<4>;
            let pos = |t: D| if t.re > 0.0 { t } else { t * 0.0 };
            let angle = |ax: D, ay: D, bx: D, by: D| (ax * by - ay * bx).atan2(ax * bx + ay * by);
            // num-dual's atan2(c, d) is atan(c / d), whose derivatives cancel catastrophically
            // where d = u . v vanishes; the half-angle form 2 atan(c / (|u| |v| + d)) is the same
            // angle and well conditioned away from antiparallel (excluded above).
            let half_angle = |ax: D, ay: D, bx: D, by: D| {
                let n = ((ax * ax + ay * ay) * (bx * bx + by * by)).sqrt();
                ((ax * by - ay * bx) / (n + ax * bx + ay * by)).atan() * 2.0
            };
            let one = D::from(1.0);
            let zero = one * 0.0;
            (x.sin() * 0.6).acos() + (y * 0.5 * 0.7).asin() + half_angle(ux, uy, x, y)
                + angle(one, zero, -one, y * y + 1e-3)
                + y * (uy + 3.0) // x > y and u.y + 3 > u.x here
                + pos(x - 2.0) + pos(x + 2.0) * std::f64::consts::PI
                + y * std::f64::consts::TAU - std::f64::consts::E
        });
        let build = |set: Box<dyn ConstraintSet>| System::builder(vec![x, y, u[0], u[1]], 1).boxed_constraints(set).build().unwrap();
        let (a, b, t) = (build(Box::new(dsl)), build(Box::new(reference)), build(Box::new(tape)));
        // angle(u, v) = arg v - arg u, so its mixed second derivatives in u and v vanish exactly;
        // num-dual forms them from products of 1 / |u|^2-sized terms that cancel to ~1e-12.
        agree(&local(&a), &local(&b), 1e-12, "more functions");
        agree(&local(&t), &local(&a), 1e-14, "more functions, run-time tape");
        fd_ok(&a, "more functions");
    }
}

#[test]
fn kernel_metadata() {
    assert_eq!(CellArea::FIXED_SLOTS, None);
    assert_eq!(DiskOverlap::FIXED_SLOTS, Some(6));
    assert_eq!(EveryFunction::NAME, "every_function");
    // A stencil of the wrong length is refused when it is added.
    let mut s = KernelSet::<DiskOverlap>::new();
    assert!(s.push(&[0, 1, 2], DiskOverlapParams::default()).is_err());
    // A per-corner parameter of the wrong length is an error at evaluation, not a panic.
    let mut a = KernelSet::<CellArea>::new();
    a.push(
        &[0, 1, 2, 3, 4, 5, 6, 7],
        CellAreaParams { shifts: vec![[0.0, 0.0]; 2], lx: 1.0, ly: 1.0, a0: 1.0, c: 1.0 },
    )
    .unwrap();
    let sys = System::builder(vec![0.0, 0.0, 1.0, 0.0, 0.0, 1.0], 2)
        .parameter("gamma", 0.0)
        .parameter("dilation", 0.0)
        .constraints(a)
        .build()
        .unwrap();
    let e = sys.assemble().unwrap_err().to_string();
    assert!(e.contains("parameter `shifts` has 2 entries for a polygon of 3 corners"), "{e}");
}
