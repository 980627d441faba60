//! The language where models need it: 3D points, helper functions, the corner count `n` and
//! constraints read in a periodic box. Each is checked against an independent path: num-dual
//! closures of the same function, the built-in kernels of the paper's models (the periodic box),
//! and finite differences; and the errors a user meets name what is wrong.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rigidity_core::constraint::dsl::{KernelSet, LocalKernel};
use rigidity_core::constraint::dual::FnSet;
use rigidity_core::constraint::spring::{DslSpring, DslSpringParams};
use rigidity_core::constraint::tape::{Kernel, Options, TapeSet};
use rigidity_core::{constraint, ConstraintSet, Order, System};
use rigidity_models::model::constraints::{CellArea, CellAreaParams};

type D9 = num_dual::Dual2SVec64<9>;
type D8 = num_dual::Dual2SVec64<8>;
use num_dual::DualNum;

use crate::common::{agree, fd_ok};

fn random_coords(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()
}

/// A 3D term: the normal of triangle (a, b, c) against a fixed direction, a bar and a height.
#[constraint]
fn facet(a: Point3, b: Point3, c: Point3, #[param] w: Point3) -> f64 {
    let nrm = cross(b - a, c - a);
    dot(nrm, w) / norm(nrm) + norm2(b - a) * a.z - vec3(c.x, c.y, 2.0 * c.z).z
}

#[test]
fn points_in_3d_agree_between_both_back_ends_num_dual_and_finite_differences() {
    let w = [0.3, -0.5, 0.8];
    let tape = || {
        let mut s = TapeSet::new(Kernel::compile_one(Facet::SOURCE).unwrap());
        s.push(&[0, 1, 2, 3, 4, 5, 6, 7, 8], &w).unwrap();
        s
    };
    let compiled = || {
        let mut s = KernelSet::<Facet>::new();
        s.push(&[0, 1, 2, 3, 4, 5, 6, 7, 8], FacetParams { w }).unwrap();
        s
    };
    let reference = || {
        FnSet::new("reference", vec![[0, 1, 2, 3, 4, 5, 6, 7, 8]], move |_, q: [D9; 9]| {
            let (a, b, c) = ([q[0], q[1], q[2]], [q[3], q[4], q[5]], [q[6], q[7], q[8]]);
            let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
            let n =
                [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
            let nn = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            (n[0] * w[0] + n[1] * w[1] + n[2] * w[2]) / nn
                + (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) * a[2]
                - c[2] * 2.0
        })
    };
    for seed in 0..20 {
        let build = |set: Box<dyn ConstraintSet>| {
            System::builder(random_coords(9, seed), 3).boxed_constraints(set).build().unwrap()
        };
        let (t, c, r) =
            (build(Box::new(tape())), build(Box::new(compiled())), build(Box::new(reference())));
        agree(&t, &c, 1e-14, "3D, tape against the compiled kernel");
        agree(&c, &r, 1e-12, "3D, compiled against num-dual");
        fd_ok(&t, "3D");
    }
}

/// Helpers: the circumcentre, written once and called twice; the distance between the
/// circumcentres of two triangles sharing the edge (a, c), as in a Voronoi cell's edge.
const HELPERS: &str = "
/// The circumcentre of triangle (a, b, c).
fn circumcentre(a: Point, b: Point, c: Point) -> Point {
    let u = b - a;
    let v = c - a;
    let d = 2.0 * cross(u, v);
    a + vec2(v.y * norm2(u) - u.y * norm2(v), u.x * norm2(v) - v.x * norm2(u)) / d
}

fn twice(x: f64) -> f64 { 2.0 * x }

fn voronoi_edge(a: Point, b: Point, c: Point, d: Point) -> f64 {
    twice(norm(circumcentre(a, b, c) - circumcentre(a, c, d))) / 2.0
}
";

#[test]
fn helper_functions_are_inlined_and_agree_with_num_dual() {
    let kernels = Kernel::compile(HELPERS).unwrap();
    let names: Vec<&str> = kernels.iter().map(|k| k.name()).collect();
    assert_eq!(names, ["twice", "voronoi_edge"], "a function returning a point is a helper only");
    let circ = |a: [D8; 2], b: [D8; 2], c: [D8; 2]| {
        let (u, v) = ([b[0] - a[0], b[1] - a[1]], [c[0] - a[0], c[1] - a[1]]);
        let (nu, nv) = (u[0] * u[0] + u[1] * u[1], v[0] * v[0] + v[1] * v[1]);
        let d = (u[0] * v[1] - u[1] * v[0]) * 2.0;
        [a[0] + (v[1] * nu - u[1] * nv) / d, a[1] + (u[0] * nv - v[0] * nu) / d]
    };
    let reference = || {
        FnSet::new("reference", vec![[0, 1, 2, 3, 4, 5, 6, 7]], move |_, q: [D8; 8]| {
            let (o1, o2) = (
                circ([q[0], q[1]], [q[2], q[3]], [q[4], q[5]]),
                circ([q[0], q[1]], [q[4], q[5]], [q[6], q[7]]),
            );
            ((o1[0] - o2[0]).powi(2) + (o1[1] - o2[1]).powi(2)).sqrt()
        })
    };
    // A convex quadrilateral (0, 0), (1, -0.2), (1.1, 1), (-0.1, 0.9), perturbed.
    let base = [0.0, 0.0, 1.0, -0.2, 1.1, 1.0, -0.1, 0.9];
    for seed in 0..20 {
        let x: Vec<f64> =
            base.iter().zip(random_coords(8, seed)).map(|(b, r)| b + 0.05 * r).collect();
        let mut tape = TapeSet::new(kernels[1].clone());
        tape.push(&[0, 1, 2, 3, 4, 5, 6, 7], &[]).unwrap();
        let build = |set: Box<dyn ConstraintSet>| {
            System::builder(x.clone(), 2).boxed_constraints(set).build().unwrap()
        };
        let (t, r) = (build(Box::new(tape)), build(Box::new(reference())));
        agree(&t, &r, 1e-11, "helpers against num-dual");
        fd_ok(&t, "helpers");
    }
}

/// The corner count: the mean squared edge of a polygon, sum |p_{k+1} - p_k|^2 / n.
#[constraint]
fn mean_edge(p: Polygon, #[param] s: f64) -> f64 {
    sum(k, norm2(p[k + 1] - p[k])) / n - s * n
}

#[test]
fn the_corner_count_n_is_the_polygons_and_agrees_in_both_back_ends() {
    for nc in 3..9 {
        let x = random_coords(2 * nc, nc as u64);
        let st: Vec<usize> = (0..2 * nc).collect();
        let mut tape = TapeSet::new(Kernel::compile_one(MeanEdge::SOURCE).unwrap());
        tape.push(&st, &[0.25]).unwrap();
        let mut compiled = KernelSet::<MeanEdge>::new();
        compiled.push(&st, MeanEdgeParams { s: 0.25 }).unwrap();
        let build = |set: Box<dyn ConstraintSet>| {
            System::builder(x.clone(), 2).boxed_constraints(set).build().unwrap()
        };
        let (t, c) = (build(Box::new(tape)), build(Box::new(compiled)));
        agree(&t, &c, 1e-14, "n, tape against compiled");
        let v = t.evaluate(Order::Value).unwrap().values()[0];
        let direct: f64 = (0..nc)
            .map(|k| {
                let m = (k + 1) % nc;
                (x[2 * m] - x[2 * k]).powi(2) + (x[2 * m + 1] - x[2 * k + 1]).powi(2)
            })
            .sum::<f64>()
            / nc as f64
            - 0.25 * nc as f64;
        assert!(
            (v - direct).abs() <= 1e-14 * direct.abs().max(1.0),
            "{nc} corners: {v} vs {direct}"
        );
    }
}

#[test]
fn a_periodic_spring_agrees_with_the_built_in_lees_edwards_spring() {
    let source = "fn spring(xi: Point, xj: Point, #[param] l0: f64, #[param] c: f64) -> f64 { c * (norm(xj - xi) - l0) }";
    let kernel = Kernel::compile_with(source, Options { periodic: true }).unwrap().remove(0);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (n, lx, ly) = (30, 3.0, 2.5);
    let coords: Vec<f64> =
        (0..2 * n).map(|i| rng.random::<f64>() * if i % 2 == 0 { lx } else { ly }).collect();
    let (g, e) = (2 * n, 2 * n + 1);
    let mut built_in = KernelSet::<DslSpring>::new();
    let mut tape = TapeSet::new(kernel);
    for _ in 0..200 {
        let (i, j) = (rng.random_range(0..n), rng.random_range(0..n));
        let j = if i == j { (j + 1) % n } else { j };
        let s = [rng.random_range(-1..=1) as f64, rng.random_range(-1..=1) as f64];
        let (l0, c) = (rng.random_range(0.5..1.5), rng.random_range(0.5..2.0));
        let st = [2 * i, 2 * i + 1, 2 * j, 2 * j + 1, g, e];
        built_in.push(&st, DslSpringParams { shift: s, lx, ly, l0, c }).unwrap();
        // l0, c; the shifts of xi (none) and xj; lx, ly.
        tape.push(&st, &[l0, c, 0.0, 0.0, s[0], s[1], lx, ly]).unwrap();
    }
    let build = |set: Box<dyn ConstraintSet>| {
        System::builder(coords.clone(), 2)
            .parameter("gamma", 0.07)
            .parameter("dilation", -0.02)
            .boxed_constraints(set)
            .build()
            .unwrap()
    };
    // The two graphs differ (images of both ends against the shifted bond vector), so they
    // agree to rounding of coordinates of size ~3, not bit for bit.
    agree(&build(Box::new(tape)), &build(Box::new(built_in)), 1e-12, "periodic spring");
}

#[test]
fn a_periodic_polygon_area_agrees_with_the_built_in_cell_area() {
    let source = "fn area(p: Polygon, #[param] a0: f64, #[param] c: f64) -> f64 { c * (sum(k, cross(p[k], p[k + 1])) / 2.0 - a0) }";
    let kernel = Kernel::compile_with(source, Options { periodic: true }).unwrap().remove(0);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (lx, ly) = (3.0, 2.5);
    let mut coords = Vec::new();
    let mut cells = Vec::new();
    for cell in 0..40 {
        let nc = 3 + cell % 6;
        let (cx, cy) = (rng.random::<f64>() * lx, rng.random::<f64>() * ly);
        let (mut st, mut sh) = (Vec::new(), Vec::new());
        for k in 0..nc {
            let t = std::f64::consts::TAU * (k as f64 + rng.random::<f64>() * 0.4) / nc as f64;
            let s = [rng.random_range(-1..=1) as f64, rng.random_range(-1..=1) as f64];
            st.extend([coords.len(), coords.len() + 1]);
            coords.push(cx + 0.8 * t.cos() - s[0] * lx);
            coords.push(cy + 0.8 * t.sin() - s[1] * ly);
            sh.push(s);
        }
        cells.push((st, sh));
    }
    let (g, e) = (coords.len(), coords.len() + 1);
    let mut built_in = KernelSet::<CellArea>::new();
    let mut tape = TapeSet::new(kernel);
    for (st, sh) in &cells {
        let mut st = st.clone();
        st.extend([g, e]);
        built_in.push(&st, CellAreaParams { shifts: sh.clone(), lx, ly, a0: 1.0, c: 1.3 }).unwrap();
        let flat: Vec<f64> = sh.iter().flatten().copied().collect();
        tape.push(&st, &[&[1.0, 1.3], flat.as_slice(), &[lx, ly]].concat()).unwrap();
    }
    let build = |set: Box<dyn ConstraintSet>| {
        System::builder(coords.clone(), 2)
            .parameter("gamma", 0.05)
            .parameter("dilation", 0.01)
            .boxed_constraints(set)
            .build()
            .unwrap()
    };
    agree(&build(Box::new(tape)), &build(Box::new(built_in)), 1e-12, "periodic area");
}

fn error(source: &str) -> String {
    Kernel::compile(source).unwrap_err().to_string()
}

#[test]
fn errors_of_the_grown_language_name_what_is_wrong() {
    let cases = [
        (
            "fn f(a: Point, b: Point3) -> f64 { norm(a - b) }",
            "line 1, column 43: type mismatch: a sum or difference of a 2D point and a 3D point",
        ),
        ("fn f(a: Point) -> f64 { a.z }", "a 2D point has components `.x` and `.y`"),
        (
            "fn f(a: Point3, b: Point3) -> f64 { angle(a, b) }",
            "`angle` expects a 2D point, found a 3D point",
        ),
        ("fn f(a: Point3, b: Point) -> f64 { dot(a, b) }", "`dot` of a 3D point and a 2D point"),
        ("fn g(x: f64) -> f64 { g(x) }", "`g` calls itself"),
        ("fn h(x: f64) -> f64 { f(x) }\nfn f(x: f64) -> f64 { h(x) }", "`h` calls itself"),
        (
            "fn h(x: f64) -> f64 { x + y }\nfn f(x: f64, y: f64) -> f64 { h(x) }",
            "cannot find `y` in the helper `h`",
        ),
        (
            "fn h(a: Point) -> Point { a }\nfn f(x: f64) -> f64 { norm(h(x)) }",
            "argument `a` of `h` is a 2D point, found a scalar",
        ),
        (
            "fn h(a: Point) -> Point3 { a }\nfn f(a: Point) -> f64 { norm(h(a)) }",
            "`h` does not return the type it declares",
        ),
        (
            "fn h(x: f64, #[param] w: f64) -> f64 { w * x }\nfn f(x: f64) -> f64 { h(x, x) }",
            "`h` reads parameters or a polygon",
        ),
        ("fn norm(x: f64) -> f64 { x }", "`norm` is a function of the language"),
        ("fn h(a: Point) -> Point { a }", "holds only helper functions"),
        (
            "fn h(a: Point, #[param] w: f64) -> Point { a * w }",
            "a function returning a point is a helper",
        ),
        ("fn f(x: f64) -> f64 { n * x }", "cannot find `n`"),
    ];
    for (source, want) in cases {
        let e = error(source);
        assert!(e.contains(want), "{source}\n  gives: {e}\n  wanted: {want}");
    }
    let e = Kernel::compile_with(
        "fn f(a: Point3, p: Polygon) -> f64 { a.z + sum(k, p[k].x) }",
        Options { periodic: true },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("a periodic box has one dimension: `a` is 3D and `p` is 2D"), "{e}");
}

#[test]
fn constraints_pushed_by_their_points_read_the_points_coordinates() {
    // 3D points: facet(a, b, c) over points 4, 0, 2 reads coordinates 12..15, 0..3, 6..9.
    let mut facets = KernelSet::<Facet>::new();
    facets.push_points(&[4, 0, 2], FacetParams { w: [0.0, 0.0, 1.0] }).unwrap();
    assert_eq!(facets.stencil(0), [12, 13, 14, 0, 1, 2, 6, 7, 8]);
    // Two 2D points then two variables (the box's shear and dilation), as the built-in springs.
    let mut springs = KernelSet::<DslSpring>::new();
    let params = || DslSpringParams { shift: [1.0, 0.0], lx: 3.0, ly: 2.0, l0: 1.0, c: 1.0 };
    springs.push_points(&[3, 1, 40, 41], params()).unwrap();
    springs.push(&[6, 7, 2, 3, 40, 41], params()).unwrap();
    assert_eq!(springs.stencil(0), springs.stencil(1));
    // A polygon first, then two variables: every entry but the last two is a corner.
    let mut cells = KernelSet::<CellArea>::new();
    let cell = || CellAreaParams { shifts: vec![[0.0; 2]; 4], lx: 2.0, ly: 2.0, a0: 1.0, c: 1.0 };
    cells.push_points(&[0, 1, 5, 4, 16, 17], cell()).unwrap();
    assert_eq!(cells.stencil(0), [0, 1, 2, 3, 10, 11, 8, 9, 16, 17]);
    // A corner count the polygon cannot have, and a point too many, named.
    let mut edges = KernelSet::<MeanEdge>::new();
    let e = edges.push_points(&[0, 1], MeanEdgeParams { s: 1.0 }).unwrap_err().to_string();
    assert!(e.contains("2 points given") && e.contains("a polygon of at least 3 corners"), "{e}");
    let e = springs.push_points(&[0, 1, 2, 3, 4], params()).unwrap_err().to_string();
    assert!(
        e.contains("constraint dsl_spring[2]: 5 points given") && e.contains("reads 4 points"),
        "{e}"
    );
    // Evaluated, the points' form is the coordinates' form: one value for both springs.
    let x: Vec<f64> = (0..42).map(|i| (i as f64 * 0.37).sin()).collect();
    let system = System::builder(x, 2).constraints(springs).trivial_motions(Vec::new()).build();
    let v = system.unwrap().evaluate(Order::Value).unwrap().values().to_vec();
    assert_eq!(v[0], v[1]);
}

/// A rope: it pulls when stretched and is slack otherwise.
#[constraint]
fn rope(a: Point, b: Point, #[param] l0: f64) -> f64 {
    (pos(norm(b - a) - l0))
}

#[test]
fn a_function_whose_value_is_pos_is_one_sided_in_both_back_ends() {
    assert!(KernelSet::<Rope>::new().one_sided());
    assert!(TapeSet::new(Kernel::compile_one(Rope::SOURCE).unwrap()).one_sided());
    assert!(!KernelSet::<Facet>::new().one_sided());
    assert!(!TapeSet::new(Kernel::compile_one(MeanEdge::SOURCE).unwrap()).one_sided());
    let wrapped = rigidity_core::constraint::one_sided::OneSided::new(KernelSet::<Facet>::new());
    assert!(wrapped.one_sided());
}
