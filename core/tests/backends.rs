//! Every derivative back-end against finite differences and against each other.

use crate::common;

use num_dual::DualNum;
use proptest::prelude::*;
use rigidity_core::constraint::dual::{DualConstraint, DualSet, FnSet, Scalar};
use rigidity_core::constraint::spring::{DualSpring, HandSpringSet, LeesEdwards, Spring};
use rigidity_core::system::fd::{check_constraints, FdOptions};
use rigidity_core::{ConstraintSet, LocalBuffers, Order, System};

const FD_TOL: f64 = 1e-7;

/// One spring through the hand-written, num-dual and DSL back-ends.
fn three_springs(q: [f64; 4], shift: [i32; 2], gamma: f64, eps: f64) -> (System, System, System) {
    let lattice = LeesEdwards { lx: 3.0, ly: 2.5, lz: None, gamma_var: 4, dilation_var: 5 };
    let springs = vec![Spring { i: 0, j: 1, shift, rest_length: 0.8 }];
    let build = |set: Box<dyn ConstraintSet>| {
        System::builder(q.to_vec(), 2)
            .parameter("gamma", gamma)
            .parameter("dilation", eps)
            .boxed_constraints(set)
            .build()
            .unwrap()
    };
    (
        build(Box::new(HandSpringSet::new(springs.clone(), lattice, 2.0))),
        build(Box::new(DualSet::new(DualSpring::new(springs.clone(), lattice, 2.0)))),
        build(Box::new(rigidity_core::constraint::spring::dsl_spring_set(&springs, lattice, 2.0))),
    )
}

fn assert_fd(system: &System, what: &str) {
    let report = check_constraints(system, &FdOptions::default()).unwrap();
    assert!(report.checked > 0);
    assert!(report.worst_error() < FD_TOL, "{what}: {report}");
}

/// Local value, gradient and Hessian of constraint 0 of the first set.
fn local(system: &System) -> LocalBuffers {
    system.local_derivatives(0, 0, Order::Hessian).unwrap()
}

fn assert_same(a: &LocalBuffers, b: &LocalBuffers, tol: f64) {
    let scale = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let gs = scale(&a.gradient);
    let hs = scale(&a.hessian);
    assert!(
        common::rel(a.value, b.value, a.value.abs().max(gs)) < tol,
        "value {} vs {}",
        a.value,
        b.value
    );
    for (x, y) in a.gradient.iter().zip(&b.gradient) {
        assert!(common::rel(*x, *y, gs) < tol, "gradient {x} vs {y}");
    }
    for (x, y) in a.hessian.iter().zip(&b.hessian) {
        assert!(common::rel(*x, *y, hs) < tol, "Hessian {x} vs {y}");
    }
}

/// A polygon of N/2 corners (N coordinates): area (shoelace) or perimeter.
struct Polygon<const N: usize> {
    stencil: [usize; N],
    perimeter: bool,
}

impl<const N: usize> DualConstraint<N> for Polygon<N> {
    fn name(&self) -> &str {
        if self.perimeter {
            "perimeter"
        } else {
            "area"
        }
    }
    fn len(&self) -> usize {
        1
    }
    fn stencil(&self, _a: usize) -> &[usize; N] {
        &self.stencil
    }
    fn value<D: Scalar>(&self, _a: usize, q: [D; N]) -> D {
        let k = N / 2;
        let mut acc = D::from(0.0);
        for c in 0..k {
            let n = (c + 1) % k;
            let (x0, y0, x1, y1) = (q[2 * c], q[2 * c + 1], q[2 * n], q[2 * n + 1]);
            if self.perimeter {
                let (dx, dy) = (x1 - x0, y1 - y0);
                acc += (dx * dx + dy * dy).sqrt();
            } else {
                acc += (x0 * y1 - x1 * y0) * 0.5;
            }
        }
        acc - 1.0
    }
}

/// Corners of a random star-shaped polygon around (cx, cy).
fn polygon(k: usize, radii: &[f64], cx: f64, cy: f64) -> Vec<f64> {
    let mut q = Vec::with_capacity(2 * k);
    for c in 0..k {
        let t = std::f64::consts::TAU * c as f64 / k as f64;
        let r = radii[c % radii.len()];
        q.push(cx + r * t.cos());
        q.push(cy + r * t.sin());
    }
    q
}

fn check_polygon<const N: usize>(radii: &[f64], cx: f64, cy: f64) {
    for perimeter in [false, true] {
        let q = polygon(N / 2, radii, cx, cy);
        let set = DualSet::new(Polygon::<N> { stencil: core::array::from_fn(|i| i), perimeter });
        let system = System::builder(q, 2).constraints(set).build().unwrap();
        assert_fd(&system, &format!("polygon with {} corners (perimeter: {perimeter})", N / 2));
    }
}

/// Disk overlap h = 1 - rho / (r_i + r_j) with a Lees-Edwards image, as f = sqrt(k) h.
struct Overlap {
    stencil: [usize; 6],
    shift: [f64; 2],
    radii: [f64; 2],
    k: f64,
    lx: f64,
    ly: f64,
}

impl DualConstraint<6> for Overlap {
    fn name(&self) -> &str {
        "contact"
    }
    fn len(&self) -> usize {
        1
    }
    fn stencil(&self, _a: usize) -> &[usize; 6] {
        &self.stencil
    }
    fn value<D: Scalar>(&self, _a: usize, q: [D; 6]) -> D {
        let s = q[5] + 1.0;
        let dx = (q[2] - q[0] + q[4] * (self.shift[1] * self.ly) + self.shift[0] * self.lx) * s;
        let dy = (q[3] - q[1] + self.shift[1] * self.ly) * s;
        let rho = (dx * dx + dy * dy).sqrt();
        (-rho / (self.radii[0] + self.radii[1]) + 1.0) * self.k.sqrt()
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, .. ProptestConfig::default() })]

    #[test]
    fn spring_hand_and_dual_agree_and_match_fd(
        q in prop::array::uniform4(-2.0f64..2.0),
        sx in -1i32..=1, sy in -1i32..=1,
        gamma in -0.3f64..0.3, eps in -0.1f64..0.1,
    ) {
        let (hand, dual, dsl) = three_springs(q, [sx, sy], gamma, eps);
        prop_assume!(local(&hand).gradient.iter().all(|g| g.is_finite()));
        let (a, b, c) = (local(&hand), local(&dual), local(&dsl));
        // Bond lengths here are >= ~1e-2, so the two formulas agree to rounding.
        let ux = q[2] - q[0] + sx as f64 * 3.0 + sy as f64 * gamma * 2.5;
        let uy = q[3] - q[1] + sy as f64 * 2.5;
        prop_assume!((ux * ux + uy * uy).sqrt() > 1e-2);
        assert_same(&a, &b, 1e-13);
        assert_same(&c, &b, 1e-13);
        assert_fd(&hand, "hand-written spring");
        assert_fd(&dsl, "DSL spring");
        assert_fd(&dual, "num-dual spring");
        // The gamma column (slot 4) must be active when the bond crosses the top boundary.
        if sy != 0 {
            prop_assert!(a.gradient[4].abs() > 0.0);
        }
    }

    #[test]
    fn polygons_match_fd(
        radii in prop::collection::vec(0.5f64..1.5, 9),
        cx in -3.0f64..3.0, cy in -3.0f64..3.0,
    ) {
        check_polygon::<6>(&radii, cx, cy);
        check_polygon::<8>(&radii, cx, cy);
        check_polygon::<10>(&radii, cx, cy);
        check_polygon::<12>(&radii, cx, cy);
        check_polygon::<14>(&radii, cx, cy);
        check_polygon::<16>(&radii, cx, cy);
        check_polygon::<18>(&radii, cx, cy);
    }

    #[test]
    fn disk_overlap_matches_fd(
        q in prop::array::uniform4(-1.0f64..1.0),
        r in prop::array::uniform2(0.5f64..1.4),
        sy in -1i32..=1, gamma in -0.2f64..0.2,
    ) {
        let set = DualSet::new(Overlap {
            stencil: [0, 1, 2, 3, 4, 5], shift: [0.0, sy as f64], radii: r, k: 1.5, lx: 4.0, ly: 4.0,
        });
        let system = System::builder(q.to_vec(), 2)
            .parameter("gamma", gamma).parameter("dilation", 0.0)
            .constraints(set).build().unwrap();
        let rho2 = (q[2] - q[0] + sy as f64 * gamma * 4.0).powi(2) + (q[3] - q[1] + sy as f64 * 4.0).powi(2);
        prop_assume!(rho2 > 1e-4);
        assert_fd(&system, "disk overlap");
    }

    #[test]
    fn user_closure_matches_fd(q in prop::array::uniform3(-2.0f64..2.0)) {
        // sqrt, exp and atan2 in one constraint.
        let set = FnSet::new("user", vec![[0, 1, 2]], |_a, [x, y, z]| {
            (x * x + y * y + 1.0).sqrt() * (-(z * z)).exp() + y.atan2(x + 3.0) * z
        });
        let system = System::builder(q.to_vec(), 3).constraints(set).build().unwrap();
        assert_fd(&system, "user closure");
    }
}

#[test]
fn fd_checker_detects_a_wrong_derivative() {
    // A set whose Hessian is off by 1e-4 in one entry must fail the 1e-7 check.
    struct Wrong;
    impl ConstraintSet for Wrong {
        fn name(&self) -> &str {
            "wrong"
        }
        fn len(&self) -> usize {
            1
        }
        fn stencil(&self, _a: usize) -> &[usize] {
            &[0, 1]
        }
        fn evaluate(
            &self,
            _a: usize,
            q: &[f64],
            out: &mut rigidity_core::Local<'_>,
        ) -> Result<(), rigidity_core::LocalError> {
            out.value = q[0] * q[0] * q[1];
            if out.wants_gradient() {
                out.gradient[0] = 2.0 * q[0] * q[1];
                out.gradient[1] = q[0] * q[0];
            }
            if out.wants_hessian() {
                out.hessian.copy_from_slice(&[2.0 * q[1], 2.0 * q[0] + 1e-4, 2.0 * q[0], 0.0]);
            }
            Ok(())
        }
    }
    let system = System::builder(vec![0.7, 1.3], 1).constraints(Wrong).build().unwrap();
    let report = check_constraints(&system, &FdOptions::default()).unwrap();
    assert!(report.gradient.as_ref().unwrap().error < FD_TOL, "{report}");
    let h = report.hessian.as_ref().unwrap();
    assert!(h.error > 1e-5, "{report}");
    assert_eq!(h.labels, vec!["coordinate 0".to_string(), "coordinate 1".to_string()]);
}
