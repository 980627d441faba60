//! The language in space: polygons of 3D corners (`Polygon3`), sums of vectors, per-corner
//! 3-vector parameters, and constraints read in a 3D periodic box. Each is checked against an
//! independent path (num-dual closures of the same function, the exact area of a planar polygon,
//! the explicit image of a point in the box) and against finite differences; the errors a user
//! meets name what is wrong.

use num_dual::DualNum;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rigidity_core::constraint::dsl::{KernelSet, LocalKernel};
use rigidity_core::constraint::dual::FnSet;
use rigidity_core::constraint::dual::Scalar;
use rigidity_core::constraint::tape::{Kernel, Options, TapeSet};
use rigidity_core::{constraint, ConstraintSet, Order, System};

use crate::common::{agree, fd_ok};

type D15 = num_dual::Dual2SVec64<15>;
type D8 = num_dual::Dual2SVec64<8>;

/// A face's area: half the norm of its vector area sum_k p_k x p_{k+1} (a sum of vectors).
#[constraint]
fn face_area(p: Polygon3, #[param] a0: f64) -> f64 {
    norm(sum(k, cross(p[k], p[k + 1]))) / 2.0 - a0
}

/// A per-corner 3-vector parameter and the corner count: sum_k |p_k - w_k|^2 - |sum_k p_k|^2 / n.
#[constraint]
fn spread(p: Polygon3, #[param] w: Polygon3) -> f64 {
    sum(k, norm2(p[k] - w[k])) - norm2(sum(k, p[k])) / n
}

fn cross3<D: Scalar>(a: [D; 3], b: [D; 3]) -> [D; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// A random rotation (a unit quaternion's matrix).
fn rotation(rng: &mut ChaCha8Rng) -> [[f64; 3]; 3] {
    let q: [f64; 4] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
    let m = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    let [w, x, y, z] = q.map(|c| c / m);
    [
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ]
}

#[test]
fn a_face_in_space_agrees_between_both_back_ends_num_dual_and_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let st: Vec<usize> = (0..15).collect();
    let w: Vec<[f64; 3]> = (0..5).map(|k| [0.1 * k as f64, -0.2, 0.3]).collect();
    for seed in 0..10 {
        // A pentagon near a plane, rotated in space and bent a little out of it.
        let rot = rotation(&mut rng);
        let mut x = Vec::new();
        for k in 0..5 {
            let t = std::f64::consts::TAU * (k as f64 + rng.random::<f64>() * 0.3) / 5.0;
            let local = [t.cos(), t.sin(), 0.1 * rng.random_range(-1.0..1.0)];
            x.extend((0..3).map(|r| (0..3).map(|c| rot[r][c] * local[c]).sum::<f64>()));
        }
        let build = |set: Box<dyn ConstraintSet>| {
            System::builder(x.clone(), 3).boxed_constraints(set).build().unwrap()
        };
        let mut tape = TapeSet::new(Kernel::compile_one(FaceArea::SOURCE).unwrap());
        tape.push(&st, &[0.5]).unwrap();
        let mut compiled = KernelSet::<FaceArea>::new();
        compiled.push(&st, FaceAreaParams { a0: 0.5 }).unwrap();
        let all: [usize; 15] = std::array::from_fn(|i| i);
        let reference = FnSet::new("reference", vec![all], |_, q: [D15; 15]| {
            let p = |k: usize| [q[3 * (k % 5)], q[3 * (k % 5) + 1], q[3 * (k % 5) + 2]];
            let mut s = cross3(p(0), p(1));
            for k in 1..5 {
                let c = cross3(p(k), p(k + 1));
                s = [s[0] + c[0], s[1] + c[1], s[2] + c[2]];
            }
            (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt() * 0.5 - 0.5
        });
        let (t, c, r) =
            (build(Box::new(tape)), build(Box::new(compiled)), build(Box::new(reference)));
        agree(&t, &c, 1e-14, &format!("face area {seed}, tape against compiled"));
        agree(&c, &r, 1e-12, &format!("face area {seed}, compiled against num-dual"));
        fd_ok(&t, "face area");

        let mut tape = TapeSet::new(Kernel::compile_one(Spread::SOURCE).unwrap());
        let flat: Vec<f64> = w.iter().flatten().copied().collect();
        tape.push(&st, &flat).unwrap();
        let mut compiled = KernelSet::<Spread>::new();
        compiled.push(&st, SpreadParams { w: w.clone() }).unwrap();
        let (t, c) = (build(Box::new(tape)), build(Box::new(compiled)));
        agree(&t, &c, 1e-14, &format!("spread {seed}, tape against compiled"));
        fd_ok(&t, "spread");
        let v = t.evaluate(Order::Value).unwrap().values()[0];
        let mut direct = 0.0;
        let mut mean = [0.0; 3];
        for k in 0..5 {
            for d in 0..3 {
                direct += (x[3 * k + d] - w[k][d]).powi(2);
                mean[d] += x[3 * k + d];
            }
        }
        direct -= mean.iter().map(|m| m * m).sum::<f64>() / 5.0;
        assert!((v - direct).abs() <= 1e-14 * direct.abs().max(1.0), "spread: {v} vs {direct}");
    }
}

#[test]
fn the_area_of_a_planar_polygon_in_space_is_exact_in_any_orientation() {
    // A regular n-gon of circumradius 1 has area (n / 2) sin(2 pi / n).
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for nc in 3..9 {
        let rot = rotation(&mut rng);
        let shift: [f64; 3] = std::array::from_fn(|_| rng.random_range(-2.0..2.0));
        let mut x = Vec::new();
        for k in 0..nc {
            let t = std::f64::consts::TAU * k as f64 / nc as f64;
            let local = [t.cos(), t.sin(), 0.0];
            x.extend((0..3).map(|r| shift[r] + (0..3).map(|c| rot[r][c] * local[c]).sum::<f64>()));
        }
        let mut faces = KernelSet::<FaceArea>::new();
        faces.push_points(&(0..nc).collect::<Vec<_>>(), FaceAreaParams { a0: 0.0 }).unwrap();
        let system = System::builder(x, 3).constraints(faces).build().unwrap();
        let a = system.evaluate(Order::Value).unwrap().values()[0];
        let exact = nc as f64 / 2.0 * (std::f64::consts::TAU / nc as f64).sin();
        assert!((a - exact).abs() < 1e-14, "{nc} corners: {a} vs {exact}");
    }
}

#[test]
fn polygon3_stencils_by_points_and_their_errors() {
    let mut faces = KernelSet::<FaceArea>::new();
    faces.push_points(&[4, 0, 2], FaceAreaParams { a0: 0.0 }).unwrap();
    assert_eq!(faces.stencil(0), [12, 13, 14, 0, 1, 2, 6, 7, 8]);
    let mut tape = TapeSet::new(Kernel::compile_one(FaceArea::SOURCE).unwrap());
    let e = tape.push(&[0, 1, 2, 3, 4, 5, 6, 7], &[0.0]).unwrap_err().to_string();
    assert!(e.contains("a polygon of at least 3 corners (3 slots each)"), "{e}");
    let compiled = System::builder(vec![0.0; 12], 3)
        .constraints({
            let mut s = KernelSet::<FaceArea>::new();
            s.push(&[0, 1, 2, 3, 4, 5, 6, 7, 8, 9], FaceAreaParams { a0: 0.0 }).unwrap();
            s
        })
        .build()
        .unwrap();
    let e = compiled.evaluate(Order::Value).unwrap_err().to_string();
    assert!(
        e.contains("a polygon of at least 3 corners (3 slots each); the stencil has 10"),
        "{e}"
    );
    let cases = [
        (
            "fn f(p: Polygon3, #[param] w: Polygon) -> f64 { sum(k, dot(p[k], p[k + 1])) }",
            "a per-corner parameter has the dimension of the polygon's corners: declare it `Polygon3`",
        ),
        (
            "fn f(p: Polygon, #[param] w: Polygon3) -> f64 { sum(k, cross(p[k], p[k + 1])) }",
            "declare it `Polygon`",
        ),
        (
            "fn f(p: Polygon3, q: Polygon3) -> f64 { sum(k, dot(p[k], q[k])) }",
            "a sum runs over the corners of one polygon, and this term indexes `p` and `q`",
        ),
        (
            "fn f(p: Polygon3) -> f64 { sum(k, cross(p[k], p[k + 1])) }",
            "the constraint's value expects a scalar, found a point",
        ),
    ];
    for (source, want) in cases {
        let e = Kernel::compile(source).unwrap_err().to_string();
        assert!(e.contains(want), "{source}\n  gives: {e}\n  wanted: {want}");
    }
    let periodic = Options { periodic: true };
    let e = Kernel::compile_with("fn f(a: Point, b: Point3) -> f64 { a.x + b.z }", periodic)
        .unwrap_err()
        .to_string();
    assert!(e.contains("a periodic box has one dimension: `a` is 2D and `b` is 3D"), "{e}");
}

#[test]
fn a_spring_in_a_3d_box_agrees_with_the_explicit_image_in_num_dual() {
    // x -> (1 + eps) (x + sx a1 + sy a2 + sz a3), a1 = (lx, 0, 0), a2 = (gamma ly, ly, 0),
    // a3 = (0, 0, lz): the image of xj against xi's, written out in num-dual.
    let source =
        "fn spring(xi: Point3, xj: Point3, #[param] l0: f64) -> f64 { norm(xj - xi) - l0 }";
    let kernel = Kernel::compile_with(source, Options { periodic: true }).unwrap().remove(0);
    let names: Vec<&str> = kernel.tape().params.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["l0", "__shift_xi", "__shift_xj", "__lx", "__ly", "__lz"]);
    let (lx, ly, lz) = (3.0, 2.5, 2.0);
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let n = 12;
    let side = [lx, ly, lz];
    let coords: Vec<f64> = (0..3 * n).map(|i| rng.random::<f64>() * side[i % 3]).collect();
    let (g, e) = (3 * n, 3 * n + 1);
    let mut tape = TapeSet::new(kernel);
    let mut bonds = Vec::new();
    for _ in 0..60 {
        let (i, j) = (rng.random_range(0..n), rng.random_range(0..n));
        let j = if i == j { (j + 1) % n } else { j };
        let s: [f64; 3] = std::array::from_fn(|_| rng.random_range(-1..=1) as f64);
        let l0 = rng.random_range(0.5..1.5);
        let st = [3 * i, 3 * i + 1, 3 * i + 2, 3 * j, 3 * j + 1, 3 * j + 2, g, e];
        tape.push(&st, &[l0, 0.0, 0.0, 0.0, s[0], s[1], s[2], lx, ly, lz]).unwrap();
        bonds.push((st, s, l0));
    }
    let stencils: Vec<[usize; 8]> = bonds.iter().map(|b| b.0).collect();
    let reference = FnSet::new("image", stencils, move |a, q: [D8; 8]| {
        let (s, l0) = (bonds[a].1, bonds[a].2);
        let (gamma, eps) = (q[6], q[7]);
        let d = [
            q[3] - q[0] + gamma * (s[1] * ly) + s[0] * lx,
            q[4] - q[1] + s[1] * ly,
            q[5] - q[2] + s[2] * lz,
        ];
        (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() * (eps + 1.0) - l0
    });
    let build = |set: Box<dyn ConstraintSet>| {
        System::builder(coords.clone(), 3)
            .parameter("gamma", 0.07)
            .parameter("dilation", -0.02)
            .boxed_constraints(set)
            .build()
            .unwrap()
    };
    let (t, r) = (build(Box::new(tape)), build(Box::new(reference)));
    agree(&t, &r, 1e-12, "3D periodic spring against its explicit image");
    fd_ok(&t, "3D periodic spring");
}
