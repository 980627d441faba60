//! Constraints over more than one polygon: each cyclic sum runs over the polygon its term
//! indexes, with that polygon's corner count `n` and the per-corner parameters that follow it.
//! The compiled kernels against the run-time tape (1e-14), both against num-dual closures of
//! the same functions (1e-12) and against finite differences, in 2D, in 3D and in a sheared
//! periodic box, with polygons of mixed corner counts batched together; and the errors a user
//! meets.

use num_dual::{Dual2DVec64, DualNum};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rigidity_core::constraint::dsl::{KernelSet, LocalKernel};
use rigidity_core::constraint::dual::DynFnSet;
use rigidity_core::constraint::tape::{Kernel, Options, TapeSet, LANES};
use rigidity_core::{constraint, ConstraintSet, Order, System};

use crate::common::{agree, fd_ok};

/// The shoelace area of one polygon (n_p times, through `n` in its sum) times the weighted mean
/// squared edge of another: f = n_p A(p) M(q) - d0, M(q) = sum_k w_k.x |q_{k+1} - q_k|^2 / n_q.
/// The product of two sums couples the polygons in the Hessian.
#[constraint]
fn area_edges(p: Polygon, q: Polygon, #[param] w: Polygon, #[param] d0: f64) -> f64 {
    sum(k, cross(p[k], p[k + 1]) * n) / 2.0 * sum(k, w[k].x * norm2(q[k + 1] - q[k]) / n) - d0
}

/// A hinge between two faces in space: 1 - cos of the angle between their vector areas a and b,
/// plus a point's height along a over |b|.
#[constraint]
fn hinge(p: Polygon3, o: Point3, q: Polygon3, #[param] c: f64) -> f64 {
    let a = sum(k, cross(p[k], p[k + 1]));
    let b = sum(k, cross(q[k], q[k + 1]));
    c * (1.0 - dot(a, b) / (norm(a) * norm(b))) + dot(o, a) / norm(b)
}

type D = Dual2DVec64;

fn shoelace(c: &[D]) -> D {
    let n = c.len() / 2;
    (0..n).fold(D::from_re(0.0), |s, k| {
        let m = (k + 1) % n;
        s + &c[2 * k] * &c[2 * m + 1] - &c[2 * m] * &c[2 * k + 1]
    }) * 0.5
}

/// The num-dual reference of `area_edges` on stencil values [p (2 n_p), q (2 n_q)].
fn area_edges_ref(q: &[D], np: usize, w: &[f64], d0: f64) -> D {
    let (p, q) = q.split_at(2 * np);
    let nq = q.len() / 2;
    let m = (0..nq).fold(D::from_re(0.0), |s, k| {
        let j = (k + 1) % nq;
        let (dx, dy) = (&q[2 * j] - &q[2 * k], &q[2 * j + 1] - &q[2 * k + 1]);
        s + (&dx * &dx + &dy * &dy) * w[2 * k]
    }) / nq as f64;
    shoelace(p) * np as f64 * m - d0
}

/// One random constraint of `area_edges`: corner counts, points and weights.
struct Pair {
    corners: [usize; 2],
    points: Vec<usize>,
    w: Vec<f64>,
    d0: f64,
}

/// `count` pairs of polygons over `n` random points, corner counts drawn from `p_counts` and
/// `q_counts` so that every combination fills several lane blocks and leaves a remainder.
fn pairs(n: usize, count: usize, seed: u64) -> (Vec<f64>, Vec<Pair>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let coords: Vec<f64> = (0..2 * n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let pairs = (0..count)
        .map(|_| {
            let corners = [rng.random_range(3..6), rng.random_range(3..5)];
            let points = (0..corners[0] + corners[1]).map(|_| rng.random_range(0..n)).collect();
            let w = (0..2 * corners[1]).map(|_| rng.random_range(0.5..1.5)).collect();
            Pair { corners, points, w, d0: rng.random_range(-0.5..0.5) }
        })
        .collect();
    (coords, pairs)
}

fn system(coords: &[f64], set: Box<dyn ConstraintSet>) -> System {
    System::builder(coords.to_vec(), 2).boxed_constraints(set).build().unwrap()
}

#[test]
fn two_polygons_agree_across_back_ends_num_dual_and_finite_differences() {
    // 6 combinations of corner counts over 40 LANES constraints: full blocks and remainders.
    let (coords, pairs) = pairs(30, 40 * LANES + 3, 5);
    let mut compiled = KernelSet::<AreaEdges>::new();
    let mut tape = TapeSet::new(Kernel::compile_one(AreaEdges::SOURCE).unwrap());
    for pr in &pairs {
        let w: Vec<[f64; 2]> = pr.w.chunks(2).map(|c| [c[0], c[1]]).collect();
        let params = AreaEdgesParams { corners: pr.corners, w, d0: pr.d0 };
        compiled.push_points(&pr.points, params).unwrap();
        let stencil = compiled.stencil(compiled.len() - 1).to_vec();
        tape.push_with_corners(&stencil, &pr.corners, &[pr.w.as_slice(), &[pr.d0]].concat())
            .unwrap();
    }
    let stencils = (0..compiled.len()).map(|a| compiled.stencil(a).to_vec()).collect();
    let reference = DynFnSet::new("area_edges", stencils, move |a, q: &[D]| {
        area_edges_ref(q, pairs[a].corners[0], &pairs[a].w, pairs[a].d0)
    });
    let (t, c, r) = (
        system(&coords, Box::new(tape)),
        system(&coords, Box::new(compiled)),
        system(&coords, Box::new(reference)),
    );
    agree(&t, &c, 1e-14, "two polygons, tape against compiled");
    agree(&c, &r, 1e-12, "two polygons, compiled against num-dual");
    fd_ok(&t, "two polygons, tape");
}

/// The num-dual reference of `hinge` on [p (3 n_p), o (3), q (3 n_q)].
fn hinge_ref(x: &[D], np: usize, c: f64) -> D {
    let vector_area = |f: &[D]| {
        let n = f.len() / 3;
        let mut a = [D::from_re(0.0), D::from_re(0.0), D::from_re(0.0)];
        for k in 0..n {
            let (u, v) = (&f[3 * k..3 * k + 3], &f[3 * ((k + 1) % n)..3 * ((k + 1) % n) + 3]);
            for (i, s) in a.iter_mut().enumerate() {
                let (j, l) = ((i + 1) % 3, (i + 2) % 3);
                *s = s.clone() + &u[j] * &v[l] - &u[l] * &v[j];
            }
        }
        a
    };
    let dot = |a: &[D], b: &[D]| (0..3).fold(D::from_re(0.0), |s, i| s + &a[i] * &b[i]);
    let a = vector_area(&x[..3 * np]);
    let o = &x[3 * np..3 * np + 3];
    let b = vector_area(&x[3 * np + 3..]);
    let (na, nb) = (dot(&a, &a).sqrt(), dot(&b, &b).sqrt());
    (D::from_re(1.0) - dot(&a, &b) / (&na * &nb)) * c + dot(o, &a) / nb
}

#[test]
fn hinges_between_faces_in_space_agree_across_back_ends_and_num_dual() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let n = 40;
    let coords: Vec<f64> = (0..3 * n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut compiled = KernelSet::<Hinge>::new();
    let mut tape = TapeSet::new(Kernel::compile_one(Hinge::SOURCE).unwrap());
    let mut meta = Vec::new();
    for _ in 0..10 * LANES + 1 {
        let corners = [rng.random_range(3..5), rng.random_range(3..6)];
        // Distinct points: no face degenerates to a zero vector area.
        let points = rand::seq::index::sample(&mut rng, n, corners[0] + corners[1] + 1).into_vec();
        let c = rng.random_range(0.5..2.0);
        compiled.push_points(&points, HingeParams { corners, c }).unwrap();
        let stencil = compiled.stencil(compiled.len() - 1).to_vec();
        tape.push_with_corners(&stencil, &corners, &[c]).unwrap();
        meta.push((corners[0], c));
    }
    let stencils = (0..compiled.len()).map(|a| compiled.stencil(a).to_vec()).collect();
    let reference =
        DynFnSet::new("hinge", stencils, move |a, x: &[D]| hinge_ref(x, meta[a].0, meta[a].1));
    let build = |set: Box<dyn ConstraintSet>| {
        System::builder(coords.clone(), 3).boxed_constraints(set).build().unwrap()
    };
    let (t, c, r) = (build(Box::new(tape)), build(Box::new(compiled)), build(Box::new(reference)));
    agree(&t, &c, 1e-14, "hinges, tape against compiled");
    agree(&c, &r, 1e-12, "hinges, compiled against num-dual");
    fd_ok(&t, "hinges, tape");
}

#[test]
fn two_polygons_in_a_sheared_box_read_their_own_images() {
    let kernel =
        Kernel::compile_with(AreaEdges::SOURCE, Options { periodic: true }).unwrap().remove(0);
    let (lx, ly, gamma, eps) = (3.0, 2.5, 0.07, -0.02);
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let (coords, pairs) = pairs(30, 8 * LANES + 5, 17);
    let g = coords.len();
    let mut tape = TapeSet::new(kernel);
    let mut stencils = Vec::new();
    let mut shifts = Vec::new();
    for pr in &pairs {
        let st: Vec<usize> =
            pr.points.iter().flat_map(|&i| [2 * i, 2 * i + 1]).chain([g, g + 1]).collect();
        let sh: Vec<f64> =
            (0..2 * pr.points.len()).map(|_| rng.random_range(-1..=1) as f64).collect();
        let (sp, sq) = sh.split_at(2 * pr.corners[0]);
        // The parameters in order: w, d0, the image shifts of p's corners then q's, lx, ly.
        let params = [pr.w.as_slice(), &[pr.d0], sp, sq, &[lx, ly]].concat();
        tape.push_with_corners(&st, &pr.corners, &params).unwrap();
        stencils.push(st);
        shifts.push(sh);
    }
    // The reference moves each corner to its image x -> (1 + eps) (x + sx a1 + sy a2) itself.
    let reference = DynFnSet::new("area_edges", stencils, move |a, x: &[D]| {
        let (sh, m) = (&shifts[a], x.len() - 2);
        let (gm, ep) = (&x[m], &x[m + 1]);
        let image: Vec<D> = (0..m / 2)
            .flat_map(|k| {
                let (sx, sy) = (sh[2 * k], sh[2 * k + 1]);
                let scale = ep.clone() + 1.0;
                let px = (x[2 * k].clone() + sx * lx + gm.clone() * (sy * ly)) * &scale;
                let py = (x[2 * k + 1].clone() + sy * ly) * &scale;
                [px, py]
            })
            .collect();
        area_edges_ref(&image, pairs[a].corners[0], &pairs[a].w, pairs[a].d0)
    });
    let build = |set: Box<dyn ConstraintSet>| {
        System::builder(coords.clone(), 2)
            .parameter("gamma", gamma)
            .parameter("dilation", eps)
            .boxed_constraints(set)
            .build()
            .unwrap()
    };
    let t = build(Box::new(tape));
    agree(&t, &build(Box::new(reference)), 1e-12, "two polygons in a box, tape against num-dual");
    fd_ok(&t, "two polygons in a box");
}

#[test]
fn errors_over_several_polygons_name_the_polygons() {
    let cases = [
        (
            "fn f(p: Polygon, q: Polygon) -> f64 { sum(k, cross(p[k], q[k])) }",
            "a sum runs over the corners of one polygon, and this term indexes `p` and `q`",
        ),
        (
            "fn f(p: Polygon, q: Polygon) -> f64 { sum(k, p[k].x) * n }",
            "with several polygons it is defined only inside a sum",
        ),
        (
            "fn f(p: Polygon, q: Polygon) -> f64 { sum(k, 1.0) }",
            "a sum runs over the one its term indexes, and this term indexes none",
        ),
        (
            "fn f(p: Polygon, q: Polygon, #[param] w: Polygon) -> f64 { sum(k, w[k].x * p[k].x) + sum(k, w[k].x * q[k].y) }",
            "the per-corner parameter `w` follows one polygon, and is read in sums over `p` and `q`",
        ),
        (
            "fn f(p: Polygon, q: Polygon, #[param] w: Polygon) -> f64 { sum(k, p[k].x) + sum(k, q[k].y) }",
            "the per-corner parameter `w` is read in no sum, so it follows no polygon",
        ),
        (
            "fn f(p: Polygon3, q: Polygon, #[param] w: Polygon) -> f64 { sum(k, w[k].x * p[k].z) + sum(k, q[k].y) }",
            "the per-corner parameter `w` follows the corners of `p`: declare it `Polygon3`",
        ),
        (
            "fn f(p: Polygon, corners: f64, q: Polygon) -> f64 { sum(k, p[k].x) + sum(k, q[k].y) * corners }",
            "`corners` is the parameter field holding the corner counts",
        ),
    ];
    for (source, want) in cases {
        let e = Kernel::compile(source).unwrap_err().to_string();
        assert!(e.contains(want), "{source}\n  gives: {e}\n  wanted: {want}");
    }

    let mut tape = TapeSet::new(Kernel::compile_one(AreaEdges::SOURCE).unwrap());
    let params = [[1.0; 8].as_slice(), &[0.0]].concat();
    let e = tape.push(&[0; 14], &params).unwrap_err().to_string();
    assert!(e.contains("the kernel reads 2 polygons, whose corner counts must be given"), "{e}");
    let e = tape.push_with_corners(&[0; 14], &[3], &params).unwrap_err().to_string();
    assert!(e.contains("1 corner counts given, and the kernel reads 2 polygons"), "{e}");
    let e = tape.push_with_corners(&[0; 14], &[5, 2], &params).unwrap_err().to_string();
    assert!(e.contains("polygon 1 has 2 corners, fewer than 3"), "{e}");
    let e = tape.push_with_corners(&[0; 12], &[3, 4], &params).unwrap_err().to_string();
    assert!(e.contains("polygons of [3, 4] corners: 14 slots"), "{e}");
    // The weights follow q: 4 corners, 8 values, then d0.
    let e = tape.push_with_corners(&[0; 14], &[4, 3], &params).unwrap_err().to_string();
    assert!(e.contains("parameter values"), "{e}");
    tape.push_with_corners(&[0; 14], &[3, 4], &params).unwrap();

    let mut compiled = KernelSet::<AreaEdges>::new();
    let params = |corners| AreaEdgesParams { corners, w: vec![[1.0, 0.0]; 4], d0: 0.0 };
    let e = compiled.push(&[0; 12], params([3, 4])).unwrap_err().to_string();
    assert!(e.contains("reads polygons of [3, 4] corners: 14 slots"), "{e}");
    let e = compiled.push(&[0; 14], params([5, 2])).unwrap_err().to_string();
    assert!(e.contains("polygon 1 has 2 corners, fewer than 3"), "{e}");
    // Per-corner parameters are checked where the kernel reads them.
    let mut short = KernelSet::<AreaEdges>::new();
    short.push(&[0; 14], params([4, 3])).unwrap();
    let e = system(&[0.0; 2], Box::new(short)).evaluate(Order::Value).unwrap_err().to_string();
    assert!(e.contains("parameter `w` has 4 entries for a polygon of 3 corners"), "{e}");
    let e = compiled.push_points(&[0, 1, 2, 3, 4, 5], params([3, 4])).unwrap_err().to_string();
    assert!(e.contains("6 points given, and the kernel `area_edges` reads 0 points and polygons of [3, 4] corners"), "{e}");
    compiled.push_points(&[0, 1, 2, 3, 4, 5, 6], params([3, 4])).unwrap();
    assert_eq!(compiled.stencil(0), (0..14).collect::<Vec<_>>());
}
