//! The run-time back-end of the constraint language: whole systems evaluated through the batched
//! tape against the compiled kernels of the same source (every constraint, every order, blocks of
//! lanes and their remainders), random source text against num-dual and finite differences, and
//! the errors a user meets.

use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rigidity_core::constraint::dsl::{KernelSet, LocalKernel};
use rigidity_core::constraint::dual::{DualConstraint, DualSet, Scalar};
use rigidity_core::constraint::spring::{DslSpring, DslSpringParams};
use rigidity_core::constraint::tape::{Kernel, TapeSet, LANES};
use rigidity_core::system::fd::{check_constraints, FdOptions};
use rigidity_core::{ConstraintSet, Order, System};
use rigidity_models::model::constraints::{
    CellPerimeter, CellPerimeterParams, CellShapeIndex, CellShapeIndexParams,
};

use crate::common::agree;

/// A random periodic spring network: `m` springs between `n` points in a sheared box, through
/// images -1..=1, as compiled kernels and as a tape of the same source.
fn springs(n: usize, m: usize, seed: u64) -> (System, System) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (lx, ly) = (3.0, 2.5);
    let coords: Vec<f64> =
        (0..2 * n).map(|i| rng.random::<f64>() * if i % 2 == 0 { lx } else { ly }).collect();
    let (g, e) = (2 * n, 2 * n + 1);
    let mut compiled = KernelSet::<DslSpring>::new();
    let mut tape = TapeSet::new(Kernel::compile_one(DslSpring::SOURCE).unwrap());
    for _ in 0..m {
        let (i, j) = (rng.random_range(0..n), rng.random_range(0..n));
        let j = if i == j { (j + 1) % n } else { j };
        let shift = [rng.random_range(-1..=1) as f64, rng.random_range(-1..=1) as f64];
        let (l0, c) = (rng.random_range(0.5..1.5), rng.random_range(0.5..2.0));
        let st = [2 * i, 2 * i + 1, 2 * j, 2 * j + 1, g, e];
        compiled.push(&st, DslSpringParams { shift, lx, ly, l0, c }).unwrap();
        tape.push(&st, &[shift[0], shift[1], lx, ly, l0, c]).unwrap();
    }
    let build = |set: Box<dyn ConstraintSet>| {
        System::builder(coords.clone(), 2)
            .parameter("gamma", 0.07)
            .parameter("dilation", -0.02)
            .boxed_constraints(set)
            .build()
            .unwrap()
    };
    (build(Box::new(compiled)), build(Box::new(tape)))
}

#[test]
fn spring_networks_agree_in_full_blocks_and_remainders() {
    for m in [1, LANES - 1, LANES, 3 * LANES + 5, 2500] {
        let (compiled, tape) = springs(40, m, m as u64);
        agree(&tape, &compiled, 1e-14, &format!("{m} springs"));
    }
}

/// Polygons of 3 to 9 corners, each corner through a random image, in one set: perimeter
/// (linear in its sum) and shape index (two sums and a nonlinear outer expression).
#[test]
fn cell_tissues_agree_constraint_by_constraint() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (lx, ly) = (3.0, 2.5);
    let mut coords = Vec::new();
    let mut stencils = Vec::new();
    let mut shifts = Vec::new();
    for cell in 0..60 {
        let nc = 3 + cell % 7;
        let (cx, cy) = (rng.random::<f64>() * lx, rng.random::<f64>() * ly);
        let mut st = Vec::new();
        let mut sh = Vec::new();
        for k in 0..nc {
            let t = std::f64::consts::TAU * (k as f64 + rng.random::<f64>() * 0.4) / nc as f64;
            let r = rng.random_range(0.6..1.2);
            let s = [rng.random_range(-1..=1) as f64, rng.random_range(-1..=1) as f64];
            st.push(coords.len());
            st.push(coords.len() + 1);
            coords.push(cx + r * t.cos() - s[0] * lx);
            coords.push(cy + r * t.sin() - s[1] * ly);
            sh.push(s);
        }
        stencils.push(st);
        shifts.push(sh);
    }
    let (g, e) = (coords.len(), coords.len() + 1);
    let mut cp = KernelSet::<CellPerimeter>::new();
    let mut cs = KernelSet::<CellShapeIndex>::new();
    let mut tp = TapeSet::new(Kernel::compile_one(CellPerimeter::SOURCE).unwrap());
    let mut ts = TapeSet::new(Kernel::compile_one(CellShapeIndex::SOURCE).unwrap());
    for (st, sh) in stencils.iter().zip(&shifts) {
        let mut st = st.clone();
        st.extend([g, e]);
        let flat: Vec<f64> = sh.iter().flatten().copied().collect();
        cp.push(&st, CellPerimeterParams { shifts: sh.clone(), lx, ly, p0: 3.8, c: 1.1 }).unwrap();
        cs.push(&st, CellShapeIndexParams { shifts: sh.clone(), lx, ly, s0: 3.8 }).unwrap();
        tp.push(&st, &[flat.as_slice(), &[lx, ly, 3.8, 1.1]].concat()).unwrap();
        ts.push(&st, &[flat.as_slice(), &[lx, ly, 3.8]].concat()).unwrap();
    }
    let build = |a: Box<dyn ConstraintSet>, b: Box<dyn ConstraintSet>| {
        System::builder(coords.clone(), 2)
            .parameter("gamma", 0.05)
            .parameter("dilation", 0.01)
            .boxed_constraints(a)
            .boxed_constraints(b)
            .build()
            .unwrap()
    };
    agree(&build(Box::new(tp), Box::new(ts)), &build(Box::new(cp), Box::new(cs)), 1e-14, "cells");
}

/// A random expression of the language over scalars x, y, a point u and a parameter w, printed
/// as source text and evaluated generically (num-dual).
#[derive(Debug, Clone)]
enum E {
    X,
    Y,
    Ux,
    Uy,
    W,
    C(f64),
    Neg(Box<E>),
    Bin(char, Box<E>, Box<E>),
    /// A function of one argument, with its argument made safe for its domain.
    F(&'static str, Box<E>),
    /// A function of two arguments, of two 2D points built from four scalars, or of 3D points
    /// built from six.
    G(&'static str, Vec<E>),
}

fn show(e: &E) -> String {
    match e {
        E::X => "x".into(),
        E::Y => "y".into(),
        E::Ux => "u.x".into(),
        E::Uy => "u.y".into(),
        E::W => "w".into(),
        E::C(c) => format!("{c:?}"),
        E::Neg(a) => format!("-({})", show(a)),
        E::Bin('/', a, b) => format!("({}) / (({b}) * ({b}) + 0.5)", show(a), b = show(b)),
        E::Bin(op, a, b) => format!("({}) {op} ({})", show(a), show(b)),
        E::F(f, a) => {
            let a = show(a);
            match *f {
                "sqrt" => format!("sqrt(({a}) * ({a}) + 0.1)"),
                "ln" => format!("ln(({a}) * ({a}) + 0.5)"),
                "tan" => format!("tan(sin({a}))"),
                "exp" => format!("exp(sin({a}))"),
                "powi3" => format!("powi({a}, 3)"),
                "msqrt" => format!("(({a}) * ({a}) + 0.2).sqrt()"),
                "acos" => format!("acos(0.9 * sin({a}))"),
                "asin" => format!("asin(0.9 * cos({a}))"),
                f => format!("{f}({a})"),
            }
        }
        E::G(f, v) => {
            let s: Vec<String> = v.iter().map(show).collect();
            match *f {
                "powf" => format!("powf(({0}) * ({0}) + 0.5, {1})", s[0], s[1]),
                "atan2" => format!("atan2({}, ({}) * ({}) + 0.3)", s[0], s[1], s[1]),
                "hypot" => format!("hypot({}, ({}) * ({}) + 0.3)", s[0], s[1], s[1]),
                "dot" | "cross" => {
                    format!("{f}(vec2({}, {}), u + vec2({}, {}))", s[0], s[1], s[2], s[3])
                }
                "norm" => format!("norm(u + vec2({}, {}) * 0.1 + vec2(2.0, 0.0))", s[0], s[1]),
                "norm2" => format!("norm2(vec2({}, {}) - u)", s[0], s[1]),
                // Both vectors in the right half-plane: never on the branch cut.
                "angle" => format!(
                    "angle(vec2(1.0 + ({0}) * ({0}), {1}), vec2(1.0 + ({2}) * ({2}), {3}))",
                    s[0], s[1], s[2], s[3]
                ),
                "dot3" => format!(
                    "dot(vec3({}, {}, {}), vec3({}, {}, {}) + vec3(u.x, u.y, 1.0))",
                    s[0], s[1], s[2], s[3], s[4], s[5]
                ),
                "cross3" => format!(
                    "dot(cross(vec3({}, {}, {}), vec3({}, {}, {})), vec3(u.x, 1.0, u.y))",
                    s[0], s[1], s[2], s[3], s[4], s[5]
                ),
                "norm3" => format!(
                    "norm(vec3({}, {}, {}) * 0.1 + vec3(2.0, u.x, u.y)) + norm2(vec3({}, {}, {}) - vec3(u.x, u.y, 0.5)) * vec3({}, u.x, {}).z",
                    s[0], s[1], s[2], s[3], s[4], s[5], s[0], s[5]
                ),
                _ => unreachable!(),
            }
        }
    }
}

fn eval<D: Scalar>(e: &E, x: D, y: D, u: [D; 2], w: f64) -> D {
    let ev = |e: &E| eval(e, x, y, u, w);
    match e {
        E::X => x,
        E::Y => y,
        E::Ux => u[0],
        E::Uy => u[1],
        E::W => D::from(w),
        E::C(c) => D::from(*c),
        E::Neg(a) => -ev(a),
        E::Bin(op, a, b) => {
            let (a, b) = (ev(a), ev(b));
            match op {
                '+' => a + b,
                '-' => a - b,
                '*' => a * b,
                _ => a / (b * b + 0.5),
            }
        }
        E::F(f, a) => {
            let a = ev(a);
            match *f {
                "sqrt" => (a * a + 0.1).sqrt(),
                "ln" => (a * a + 0.5).ln(),
                "tan" => a.sin().tan(),
                "exp" => a.sin().exp(),
                "powi3" => a.powi(3),
                "msqrt" => (a * a + 0.2).sqrt(),
                "acos" => (a.sin() * 0.9).acos(),
                "asin" => (a.cos() * 0.9).asin(),
                "sin" => a.sin(),
                "cos" => a.cos(),
                "abs" => a.abs(),
                _ => unreachable!(),
            }
        }
        E::G(f, v) => {
            let s: Vec<D> = v.iter().map(ev).collect();
            match *f {
                "powf" => (s[0] * s[0] + 0.5).powd(s[1]),
                "atan2" => s[0].atan2(s[1] * s[1] + 0.3),
                "hypot" => {
                    let b = s[1] * s[1] + 0.3;
                    (s[0] * s[0] + b * b).sqrt()
                }
                "dot" => s[0] * (u[0] + s[2]) + s[1] * (u[1] + s[3]),
                "cross" => s[0] * (u[1] + s[3]) - s[1] * (u[0] + s[2]),
                "norm" => {
                    let (a, b) = (u[0] + s[0] * 0.1 + 2.0, u[1] + s[1] * 0.1);
                    (a * a + b * b).sqrt()
                }
                "norm2" => {
                    let (a, b) = (s[0] - u[0], s[1] - u[1]);
                    a * a + b * b
                }
                "angle" => {
                    let (ax, ay) = (s[0] * s[0] + 1.0, s[1]);
                    let (bx, by) = (s[2] * s[2] + 1.0, s[3]);
                    (ax * by - ay * bx).atan2(ax * bx + ay * by)
                }
                "dot3" => s[0] * (s[3] + u[0]) + s[1] * (s[4] + u[1]) + s[2] * (s[5] + 1.0),
                "cross3" => {
                    let c = [
                        s[1] * s[5] - s[2] * s[4],
                        s[2] * s[3] - s[0] * s[5],
                        s[0] * s[4] - s[1] * s[3],
                    ];
                    c[0] * u[0] + c[1] + c[2] * u[1]
                }
                "norm3" => {
                    let a = [s[0] * 0.1 + 2.0, s[1] * 0.1 + u[0], s[2] * 0.1 + u[1]];
                    let b = [s[3] - u[0], s[4] - u[1], s[5] - 0.5];
                    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
                        + (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]) * s[5]
                }
                _ => unreachable!(),
            }
        }
    }
}

fn expr() -> impl Strategy<Value = E> {
    let leaf = prop_oneof![
        Just(E::X),
        Just(E::Y),
        Just(E::Ux),
        Just(E::Uy),
        Just(E::W),
        (-2.0f64..2.0).prop_map(|c| E::C((c * 8.0).round() / 8.0)),
    ];
    leaf.prop_recursive(4, 24, 4, |inner| {
        let b = || inner.clone().prop_map(Box::new);
        prop_oneof![
            b().prop_map(E::Neg),
            (prop::sample::select(vec!['+', '-', '*', '/']), b(), b())
                .prop_map(|(o, a, c)| E::Bin(o, a, c)),
            (
                prop::sample::select(vec![
                    "sqrt", "ln", "tan", "exp", "powi3", "msqrt", "sin", "cos", "abs", "acos",
                    "asin"
                ]),
                b()
            )
                .prop_map(|(f, a)| E::F(f, a)),
            (
                prop::sample::select(vec!["powf", "atan2", "hypot", "norm", "norm2"]),
                inner.clone(),
                inner.clone()
            )
                .prop_map(|(f, a, c)| E::G(f, vec![a, c])),
            (
                prop::sample::select(vec!["dot", "cross", "angle"]),
                prop::collection::vec(inner.clone(), 4)
            )
                .prop_map(|(f, v)| E::G(f, v)),
            (
                prop::sample::select(vec!["dot3", "cross3", "norm3"]),
                prop::collection::vec(inner.clone(), 6)
            )
                .prop_map(|(f, v)| E::G(f, v)),
        ]
    })
}

struct Reference {
    e: E,
    w: f64,
}

impl DualConstraint<4> for Reference {
    fn name(&self) -> &str {
        "reference"
    }
    fn len(&self) -> usize {
        1
    }
    fn stencil(&self, _a: usize) -> &[usize; 4] {
        &[0, 1, 2, 3]
    }
    fn value<D: Scalar>(&self, _a: usize, q: [D; 4]) -> D {
        eval(&self.e, q[0], q[1], [q[2], q[3]], self.w)
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, .. ProptestConfig::default() })]

    /// Random source text over every function of the language but the one-sided `min`, `max`
    /// and `pos` (whose kinks finite differences cannot straddle; dsl.rs checks them away from
    /// their ties), in 2D and 3D, half of it inside a helper function: the tape's value,
    /// gradient and Hessian against num-dual's (1e-11 of the output's scale: an expression of
    /// depth 4 rounds each of its ~50 operations) and against finite differences.
    #[test]
    fn random_expressions_agree_with_num_dual_and_finite_differences(
        e in expr(), q in prop::array::uniform4(-1.0f64..1.0), w in -1.0f64..1.0, helper in any::<bool>(),
    ) {
        // Half the cases through a helper function, inlined where the constraint calls it.
        let source = if helper {
            format!("fn h(x: f64, y: f64, u: Point, w: f64) -> f64 {{ {} }}\nfn random(x: f64, y: f64, u: Point, #[param] w: f64) -> f64 {{ 0.5 * h(x, y, u, w) + h(x, y, u, w) / 2.0 }}", show(&e))
        } else {
            format!("fn random(x: f64, y: f64, u: Point, #[param] w: f64) -> f64 {{ {} }}", show(&e))
        };
        let kernels = Kernel::compile(&source).unwrap_or_else(|err| panic!("{source}: {err}"));
        let kernel = kernels.into_iter().find(|k| k.name() == "random").unwrap();
        let mut tape = TapeSet::new(kernel);
        tape.push(&[0, 1, 2, 3], &[w]).unwrap();
        let build = |set: Box<dyn ConstraintSet>| System::builder(q.to_vec(), 1).boxed_constraints(set).build().unwrap();
        let (t, r) = (build(Box::new(tape)), build(Box::new(DualSet::new(Reference { e: e.clone(), w }))));
        let (Ok(lt), Ok(lr)) = (t.local_derivatives(0, 0, Order::Hessian), r.local_derivatives(0, 0, Order::Hessian)) else {
            return Err(TestCaseError::reject("not finite here"));
        };
        let all = |l: &rigidity_core::LocalBuffers| [&[l.value][..], &l.gradient, &l.hessian].concat();
        let (a, b) = (all(&lt), all(&lr));
        let scale = b.iter().fold(1.0f64, |m, x| m.max(x.abs()));
        prop_assume!(scale < 1e6);
        for (k, (x, y)) in a.iter().zip(&b).enumerate() {
            prop_assert!((x - y).abs() <= 1e-11 * scale, "{source}: entry {k}: {x} vs {y}");
        }
        let fd = check_constraints(&t, &FdOptions::default()).unwrap();
        prop_assert!(fd.worst_error() < 1e-6, "{source}: {fd}");
    }
}

#[test]
fn errors_name_the_line_the_column_and_the_constraint() {
    let e = Kernel::compile("fn f(x: f64) -> f64 {\n  let a = x * 2.0;\n  a + vec2(x, x)\n}")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("line 3, column 5: type mismatch: cannot add or subtract a point and a scalar"),
        "{e}"
    );
    let e = Kernel::compile("fn f(x: f64) -> f64 { x }\nfn f(y: f64) -> f64 { y }")
        .unwrap_err()
        .to_string();
    assert!(e.contains("line 2, column 4: the constraint `f` is defined twice"), "{e}");
    let e = Kernel::compile("struct S;").unwrap_err().to_string();
    assert!(e.contains("holds functions only"), "{e}");
    let e =
        Kernel::compile("fn f(x: f64, #[param] s: Polygon) -> f64 { x }").unwrap_err().to_string();
    assert!(e.contains("needs a polygon input"), "{e}");
    let e = Kernel::compile("fn f(x: f64) -> f64 { sum(k, x) }").unwrap_err().to_string();
    assert!(e.contains("runs over the corners of a polygon input"), "{e}");
    assert!(Kernel::compile("fn f(x: f64) -> f64 { x ").is_err());
    let e = Kernel::compile("fn f(p: Polygon) -> f64 { { let a = 2.0; sum(k, a * p[k].x) } }")
        .unwrap_err()
        .to_string();
    assert!(e.contains("`a` is bound in a block outside this sum"), "{e}");
    let e = Kernel::compile("fn f(p: Polygon) -> f64 { sum(k, { let a = p[k].x; a }) + a }")
        .unwrap_err()
        .to_string();
    assert!(e.contains("cannot find `a`"), "{e}");

    let k = Kernel::compile_one(
        "fn bar(xi: Point, xj: Point, #[param] l0: f64) -> f64 { norm(xj - xi) - l0 }",
    )
    .unwrap();
    let mut s = TapeSet::new(k);
    let e = s.push(&[0, 1, 2], &[1.0]).unwrap_err().to_string();
    assert!(e.contains("bar[0]: stencil has 3 variables, the kernel reads exactly 4"), "{e}");
    let e = s.push(&[0, 1, 2, 3], &[]).unwrap_err().to_string();
    assert!(e.contains("bar[0]: 0 parameter values, the kernel `bar` reads 1 (l0: Scalar)"), "{e}");
    let e = s.push(&[0, 1, 2, 3], &[f64::NAN]).unwrap_err().to_string();
    assert!(e.contains("parameter value 0 is not finite"), "{e}");
    // Coincident points: the gradient of |xj - xi| does not exist, and the system says where.
    s.push(&[0, 1, 2, 3], &[1.0]).unwrap();
    let sys = System::builder(vec![1.0, 1.0, 1.0, 1.0], 2).constraints(s).build().unwrap();
    let e = sys.assemble().unwrap_err().to_string();
    assert!(e.contains("constraint bar[0] produced a non-finite gradient"), "{e}");
}
