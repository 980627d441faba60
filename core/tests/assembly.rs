//! The assembled matrices against independent computations, determinism, and bad input.

use crate::common;

use nalgebra::SVector;
use num_dual::{hessian, Dual2SVec64, DualNum};
use rigidity_core::constraint::dual::DualSet;
use rigidity_core::constraint::spring::{DslSpring, DualSpring, HandSpringSet, Spring};
use rigidity_core::system::fd::{check_energy, FdOptions};
use rigidity_core::{RigidityError, System};

/// 3 x 3 lattice: 9 points, 18 dofs, 27 springs; plus gamma and dilation: 20 variables.
const NV: usize = 20;

fn network(seed: u64, hand: bool) -> (System, common::Lattice) {
    let l = common::lattice(3, 0.2, 0.9, seed);
    let le = common::lees_edwards(&l);
    let b =
        System::builder(l.coords.clone(), 2).parameter("gamma", 0.03).parameter("dilation", 0.01);
    let b = if hand {
        b.constraints(HandSpringSet::new(l.springs.clone(), le, 2.0))
    } else {
        b.constraints(DualSet::new(DualSpring::new(l.springs.clone(), le, 2.0)))
    };
    (b.build().unwrap(), l)
}

/// E(x, gamma, eps) = k_l sum (|d| - l0)^2 written out directly, for num-dual.
fn energy<D: DualNum<Primitive = f64> + Copy>(v: &SVector<D, NV>, l: &common::Lattice) -> D {
    let (gamma, s) = (v[18], v[19] + 1.0);
    let mut e = D::from(0.0);
    for sp in &l.springs {
        let (sx, sy) = (sp.shift[0] as f64, sp.shift[1] as f64);
        let dx = (v[2 * sp.j] - v[2 * sp.i] + gamma * (sy * l.ly) + sx * l.lx) * s;
        let dy = (v[2 * sp.j + 1] - v[2 * sp.i + 1] + sy * l.ly) * s;
        let len = (dx * dx + dy * dy).sqrt();
        e += (len - sp.rest_length).powi(2) * 2.0;
    }
    e
}

#[test]
fn hessian_is_gram_plus_prestress_and_matches_num_dual_energy() {
    for seed in 0..4 {
        for hand in [true, false] {
            let (system, l) = network(seed, hand);
            let asm = system.assemble().unwrap();
            let mut x = l.coords.clone();
            x.extend([0.03, 0.01]);
            let (e, g, h) = hessian(
                |v: SVector<Dual2SVec64<NV>, NV>| energy(&v, &l),
                &SVector::from_column_slice(&x),
            );
            let scale = h.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let gscale = g.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            assert!(common::rel(asm.energy, e, e) < 1e-12);
            let (hd, gd, pd) =
                (asm.hessian.to_dense(), asm.gram.to_dense(), asm.prestress.to_dense());
            for i in 0..18 {
                assert!(common::rel(asm.gradient[i], g[i], gscale) < 1e-12, "gradient {i}");
                for j in 0..18 {
                    // Exactly the sum, entry by entry.
                    assert_eq!(hd[(i, j)], gd[(i, j)] + pd[(i, j)]);
                    assert!(
                        common::rel(hd[(i, j)], h[(i, j)], scale) < 1e-12,
                        "H[{i},{j}] {} vs {}",
                        hd[(i, j)],
                        h[(i, j)]
                    );
                }
            }
            let pb = &asm.parameters;
            for p in 0..2 {
                assert!(common::rel(pb.de_dp[p], g[18 + p], gscale) < 1e-12);
                for i in 0..18 {
                    assert!(common::rel(pb.d2e_dp_dx[p][i], h[(18 + p, i)], scale) < 1e-12);
                }
                for q in 0..2 {
                    assert!(common::rel(pb.second(p, q), h[(18 + p, 18 + q)], scale) < 1e-12);
                }
            }
            // Gram = R^T R.
            let r = asm.rigidity.to_dense();
            let rtr = r.transpose() * &r;
            for i in 0..18 {
                for j in 0..18 {
                    assert!((rtr[(i, j)] - gd[(i, j)]).abs() <= 1e-13 * scale);
                }
            }
        }
    }
}

#[test]
fn energy_derivatives_match_finite_differences() {
    let (mut system, _) = network(7, true);
    let report = check_energy(&mut system, &FdOptions::default()).unwrap();
    assert!(report.worst_error() < 1e-7, "{report}");
    // Left as found.
    let (again, _) = network(7, true);
    assert_eq!(system.coordinates(), again.coordinates());
}

#[test]
fn assembly_is_bitwise_identical_for_any_thread_count() {
    // 40 x 40 points (4800 springs) run every loop on the calling thread; 120 x 120 (43200
    // springs, above the assembly's 2^15 threshold) on the pool.
    for side in [40, 120] {
        check_thread_counts(side);
    }
}

fn check_thread_counts(side: usize) {
    let l = common::lattice(side, 0.2, 0.9, 3);
    let le = common::lees_edwards(&l);
    let system = System::builder(l.coords.clone(), 2)
        .parameter("gamma", 0.01)
        .parameter("dilation", 0.0)
        .constraints(HandSpringSet::new(l.springs.clone(), le, 2.0))
        .build()
        .unwrap();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| system.assemble().unwrap())
    };
    let (a, b) = (run(1), run(3));
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(a.hessian.val()), bits(b.hessian.val()));
    assert_eq!(bits(a.rigidity.val()), bits(b.rigidity.val()));
    assert_eq!(bits(&a.gradient), bits(&b.gradient));
    assert_eq!(bits(&a.parameters.d2e_dp_dx[0]), bits(&b.parameters.d2e_dp_dx[0]));
    assert_eq!(a.energy.to_bits(), b.energy.to_bits());
}

fn spring_system(coords: Vec<f64>, springs: Vec<Spring>) -> Result<System, RigidityError> {
    let n = coords.len();
    let le = rigidity_core::constraint::spring::LeesEdwards {
        lx: 5.0,
        ly: 5.0,
        lz: None,
        gamma_var: n,
        dilation_var: n + 1,
    };
    System::builder(coords, 2)
        .parameter("gamma", 0.0)
        .parameter("dilation", 0.0)
        .constraints(HandSpringSet::new(springs, le, 2.0))
        .build()
}

#[test]
fn bad_input_gives_named_errors() {
    let s = |i, j| Spring { i, j, shift: [0, 0], rest_length: 1.0 };
    // Stencil out of range: spring 1 names point 5 of a 3-point system.
    let err =
        spring_system(vec![0.0, 0.0, 1.0, 0.0, 0.0, 1.0], vec![s(0, 1), s(1, 5)]).unwrap_err();
    assert!(
        matches!(err, RigidityError::StencilOutOfRange { constraint: 1, var: 10, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("spring[1]"), "{err}");

    // Non-finite coordinate: named by point and axis.
    let sys = spring_system(vec![0.0, 0.0, f64::NAN, 0.0], vec![s(0, 1)]).unwrap();
    let err = sys.assemble().unwrap_err();
    assert!(matches!(err, RigidityError::NonFiniteVariable { var: 2, .. }), "{err}");
    assert!(err.to_string().contains("point 1 x"), "{err}");

    // Zero-length bond: hand-written and num-dual both give an error naming spring and variable.
    let sys = spring_system(vec![0.0, 0.0, 1.0, 1.0, 1.0, 1.0], vec![s(0, 1), s(1, 2)]).unwrap();
    let err = sys.assemble().unwrap_err();
    assert!(matches!(err, RigidityError::Singular { constraint: 1, var: Some(4), .. }), "{err}");
    assert!(
        err.to_string().contains("spring[1]") && err.to_string().contains("zero-length"),
        "{err}"
    );
    // The value alone is still defined there.
    assert_eq!(sys.energy().unwrap(), 2.0 * (2f64.sqrt() - 1.0).powi(2) + 2.0);

    let coords = vec![0.0, 0.0, 1.0, 1.0, 1.0, 1.0];
    let le = rigidity_core::constraint::spring::LeesEdwards {
        lx: 5.0,
        ly: 5.0,
        lz: None,
        gamma_var: 6,
        dilation_var: 7,
    };
    let sys = System::builder(coords, 2)
        .parameter("gamma", 0.0)
        .parameter("dilation", 0.0)
        .constraints(DualSet::new(DualSpring::new(vec![s(0, 1), s(1, 2)], le, 2.0)))
        .build()
        .unwrap();
    let err = sys.assemble().unwrap_err();
    assert!(
        matches!(err, RigidityError::NonFiniteOutput { constraint: 1, var: Some(_), .. }),
        "{err}"
    );

    // A pinned point that does not exist.
    let err = System::builder(vec![0.0; 4], 2).pin_point(2).unwrap_err();
    assert!(err.to_string().contains("pinned point 2"), "{err}");
}

#[test]
fn pinned_points_are_not_dofs() {
    let s = |i, j| Spring { i, j, shift: [0, 0], rest_length: 1.0 };
    let n = 6;
    let le = rigidity_core::constraint::spring::LeesEdwards {
        lx: 5.0,
        ly: 5.0,
        lz: None,
        gamma_var: n,
        dilation_var: n + 1,
    };
    let sys = System::builder(vec![0.0, 0.0, 1.2, 0.1, 0.5, 0.9], 2)
        .parameter("gamma", 0.0)
        .parameter("dilation", 0.0)
        .pin_point(0)
        .unwrap()
        .constraints(HandSpringSet::new(vec![s(0, 1), s(1, 2), s(2, 0)], le, 2.0))
        .build()
        .unwrap();
    assert_eq!(sys.n_dof(), 4);
    let asm = sys.assemble().unwrap();
    assert_eq!(asm.rigidity.nrows(), 3);
    assert_eq!(asm.rigidity.ncols(), 4);
    assert_eq!(asm.hessian.nrows(), 4);
    let report = check_energy(&mut { sys }, &FdOptions::default()).unwrap();
    assert!(report.worst_error() < 1e-7, "{report}");
}

#[test]
fn streamed_gradient_is_r_transpose_f_bit_for_bit_and_reused_buffers_change_nothing() {
    use rigidity_core::constraint::dual::FnSet;
    use rigidity_core::Order;
    // Springs, plus a constraint whose stencil reads one dof twice (two contributions to one
    // entry of R) and one that reads the parameter gamma; and without the first (every entry of
    // R one contribution: the gather's short path).
    for (side, twice_too) in [(6, true), (120, true), (6, false), (120, false)] {
        let l = common::lattice(side, 0.2, 0.9, 5);
        let le = common::lees_edwards(&l);
        let n = l.coords.len();
        let twice = FnSet::new("twice", vec![[0, 3, 0], [7, 7, 2]], |_a, [x, y, z]| {
            x * y + (z * 0.5).sin() - 0.3
        });
        let with_gamma = FnSet::new("gamma", vec![[1, n]], |_a, [x, g]| x * g + g.powi(2));
        let mut builder = System::builder(l.coords.clone(), 2)
            .parameter("gamma", 0.02)
            .parameter("dilation", 0.01)
            .constraints(HandSpringSet::new(l.springs.clone(), le, 2.0));
        if twice_too {
            builder = builder.constraints(twice);
        }
        let mut system = builder.constraints(with_gamma).build().unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        // The evaluation kept and recomputed in place (after a Hessian evaluation filled its
        // buffers) must give what a fresh one gives, at every point.
        let mut kept = system.evaluate(Order::Hessian).unwrap();
        for step in 0..3 {
            let dx: Vec<f64> =
                (0..system.n_dof()).map(|d| 1e-3 * ((d * 7 + step) % 11) as f64 - 5e-3).collect();
            system.displace(&dx, 1.0);
            kept.recompute(&system, Order::Gradient).unwrap();
            let fresh = system.evaluate(Order::Gradient).unwrap();
            assert_eq!(bits(kept.values()), bits(fresh.values()));
            let mut streamed = vec![f64::NAN; system.n_dof()];
            kept.energy_gradient_into(&mut streamed);
            // Assembly forms R first, then R^T f column by column.
            let asm = system.assemble().unwrap();
            assert_eq!(
                bits(&streamed),
                bits(&asm.gradient),
                "side {side}, step {step}, twice {twice_too}"
            );
            assert_eq!(kept.energy().to_bits(), asm.energy.to_bits());
            // And R^T f is the gradient: the duplicated dof's entry sums both contributions.
            let mut rtf = vec![0.0; system.n_dof()];
            let r = &asm.rigidity;
            for j in 0..r.ncols() {
                for (i, v) in r.row_idx_of_col(j).zip(r.val_of_col(j)) {
                    rtf[j] += v * asm.residuals[i];
                }
            }
            let scale = rtf.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            assert!(streamed.iter().zip(&rtf).all(|(a, b)| (a - b).abs() <= 1e-14 * scale));
        }
    }
}

/// f_a = w_a x_a^2 over one variable each, with a NaN weight or a reported error where asked: the
/// default `evaluate_block`, which checks finiteness once per block, names the first failure.
struct Faulty {
    weights: Vec<f64>,
    error_at: Option<usize>,
    stencils: Vec<[usize; 1]>,
}

impl rigidity_core::ConstraintSet for Faulty {
    fn name(&self) -> &str {
        "faulty"
    }
    fn len(&self) -> usize {
        self.weights.len()
    }
    fn stencil(&self, a: usize) -> &[usize] {
        &self.stencils[a]
    }
    fn evaluate(
        &self,
        a: usize,
        q: &[f64],
        out: &mut rigidity_core::constraint::Local<'_>,
    ) -> Result<(), rigidity_core::LocalError> {
        if self.error_at == Some(a) {
            return Err(rigidity_core::LocalError::singular(Some(0), "asked to fail"));
        }
        let w = self.weights[a];
        out.value = w * q[0] * q[0];
        if out.wants_gradient() {
            out.gradient[0] = 2.0 * w * q[0];
        }
        if out.wants_hessian() {
            out.hessian[0] = 2.0 * w;
        }
        Ok(())
    }
}

#[test]
fn an_evaluation_carries_its_systems_numbering() {
    use rigidity_core::Order;
    // An evaluation assembles from the constraint sets, numbering and pattern it was made
    // with: after its system is gone, and after recomputing it in place on a system of another
    // size, it gives what that system's own assembly gives, bit for bit.
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let same = |a: &rigidity_core::system::assembly::Assembly,
                b: &rigidity_core::system::assembly::Assembly| {
        assert_eq!(bits(&a.gradient), bits(&b.gradient));
        assert_eq!(bits(a.hessian.val()), bits(b.hessian.val()));
        assert_eq!(bits(a.rigidity.val()), bits(b.rigidity.val()));
        assert_eq!(bits(&a.parameters.de_dp), bits(&b.parameters.de_dp));
        assert_eq!(bits(&a.parameters.d2e_dp_dx[0]), bits(&b.parameters.d2e_dp_dx[0]));
        assert_eq!(a.parameters.names, b.parameters.names);
    };
    let (small, _) = network(1, true);
    let expected = small.assemble().unwrap();
    let mut ev = small.evaluate(Order::Hessian).unwrap();
    drop(small);
    same(&ev.assemble(), &expected);

    let l = common::lattice(5, 0.2, 0.9, 2);
    let le = common::lees_edwards(&l);
    let large = System::builder(l.coords.clone(), 2)
        .parameter("gamma", 0.01)
        .parameter("dilation", -0.02)
        .constraints(HandSpringSet::new(l.springs.clone(), le, 2.0))
        .build()
        .unwrap();
    ev.recompute(&large, Order::Hessian).unwrap();
    assert_eq!(ev.values().len(), large.n_constraints());
    assert_eq!(ev.energy_gradient().len(), large.n_dof());
    same(&ev.assemble(), &large.assemble().unwrap());
}

#[test]
fn a_block_names_its_first_failing_constraint() {
    use rigidity_core::constraint::BlockError;
    use rigidity_core::{ConstraintSet, Order};
    let m = 6;
    let vars: Vec<f64> = (0..m).map(|i| 1.0 + i as f64).collect();
    let run = |weights: Vec<f64>, error_at: Option<usize>, order: Order| {
        let set = Faulty { weights, error_at, stencils: (0..m).map(|a| [a]).collect() };
        let (mut v, mut g, mut h) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
        set.evaluate_block(0, &vars, order, &mut v, &mut g, &mut h).map(|()| (v, g, h))
    };
    let ones = vec![1.0; m];
    let (v, g, h) = run(ones.clone(), None, Order::Hessian).unwrap();
    for i in 0..m {
        let x = vars[i];
        assert_eq!((v[i], g[i], h[i]), (x * x, 2.0 * x, 2.0), "constraint {i}");
    }
    let nan_at = |a: usize| {
        let mut w = ones.clone();
        w[a] = f64::NAN;
        w
    };
    // A NaN before a reported error is the first failure; a NaN after it is never reached.
    let (a, e) = run(nan_at(2), Some(4), Order::Value).unwrap_err();
    assert_eq!(a, 2);
    assert!(matches!(e, BlockError::NonFinite { what: "value", .. }), "{e:?}");
    let (a, e) = run(nan_at(5), Some(4), Order::Hessian).unwrap_err();
    assert_eq!(a, 4);
    assert!(matches!(e, BlockError::Local(_)), "{e:?}");
    // Of two NaNs the first; found in the value, as its gradient and Hessian are NaN too.
    let mut w = nan_at(3);
    w[1] = f64::INFINITY;
    let (a, e) = run(w, None, Order::Gradient).unwrap_err();
    assert_eq!(a, 1);
    assert!(matches!(e, BlockError::NonFinite { what: "value", .. }), "{e:?}");
}

#[test]
fn gradients_in_lanes_are_the_one_by_one_bits_and_name_the_first_failure() {
    use rigidity_core::constraint::spring::{dsl_spring_set, LeesEdwards};
    use rigidity_core::constraint::BlockError;
    use rigidity_core::{ConstraintSet, Local, Order};
    // The language's spring evaluates four constraints at a time at order Gradient. A lattice's
    // 48 springs and one more between two points of its own: 49, twelve groups of four and a
    // tail of one.
    let l = common::lattice(4, 0.2, 0.9, 3);
    let points = l.coords.len() / 2;
    let mut springs = l.springs.clone();
    springs.push(Spring { i: points, j: points + 1, shift: [0, 0], rest_length: 0.9 });
    let mut vars = l.coords.clone();
    vars.extend([0.1, 0.2, 0.9, 0.7, 0.03, -0.01]);
    let le = LeesEdwards {
        lx: l.lx,
        ly: l.ly,
        lz: None,
        gamma_var: 2 * points + 4,
        dilation_var: 2 * points + 5,
    };
    let set = dsl_spring_set(&springs, le, 2.0);
    const { assert!(<DslSpring as rigidity_core::constraint::dsl::LocalKernel>::HAS_LANES) };
    let (m, n) = (springs.len(), 6);
    let block = |vars: &[f64], a0: usize, len: usize| {
        let (mut v, mut g) = (vec![0.0; len], vec![7.0; len * n]);
        set.evaluate_block(a0, vars, Order::Gradient, &mut v, &mut g, &mut []).map(|()| (v, g))
    };
    // Blocks of every length from 1 to 11 (whole groups and tails) at two starts, and the whole
    // set, against `evaluate` one constraint at a time.
    let bits = |x: &[f64]| x.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for (a0, len) in (1..=11).flat_map(|len| [(0, len), (3, len)]).chain([(0, m)]) {
        let (v, g) = block(&vars, a0, len).unwrap();
        for i in 0..len {
            let q: Vec<f64> = set.stencil(a0 + i).iter().map(|&k| vars[k]).collect();
            let mut grad = vec![0.0; n];
            let mut local = Local::new(Order::Gradient, &mut grad, &mut []);
            set.evaluate(a0 + i, &q, &mut local).unwrap();
            assert_eq!(v[i].to_bits(), local.value.to_bits(), "value of {}", a0 + i);
            assert_eq!(bits(&g[i * n..(i + 1) * n]), bits(&grad), "gradient of {}", a0 + i);
        }
    }
    // A NaN coordinate: the first spring reading its point is the failure, inside a group of
    // four (a lattice point) or in the tail (the last spring's own point).
    let reads = |a: usize, p: usize| springs[a].i == p || springs[a].j == p;
    for point in [springs[5].j, springs[21].i, points + 1] {
        let mut bad = vars.clone();
        bad[2 * point] = f64::NAN;
        let first = (0..m).find(|&a| reads(a, point)).unwrap();
        let (a, e) = block(&bad, 0, m).unwrap_err();
        assert_eq!(a, first, "NaN at point {point}");
        assert!(matches!(e, BlockError::NonFinite { what: "value", .. }), "{e:?}");
    }
}

/// A kernel reading most of the language's functions (for the lanes test).
#[rigidity_core::constraint]
fn everything(a: Point, b: Point, c: Point, #[param] t0: f64, #[param] w: f64) -> f64 {
    let u = a - b;
    let v = c - b;
    let t = angle(u, v) - t0;
    let r = hypot(u.x, v.y) + exp(-norm2(u)) * cos(w * t) + abs(sin(t)) + powi(tan(0.3 * t), 3);
    pos(r - 1.0)
        + min(ln(1.0 + norm(v)), max(dot(u, v), acos(0.5 * w / (1.0 + w))))
        + sqrt(1.0 + powf(norm2(v), 0.75)) * asin(0.1 * w)
        + atan2(cross(u, v), 1.0 + dot(u, u))
}

#[test]
fn every_function_of_the_language_in_lanes_gives_the_one_by_one_bits() {
    use rigidity_core::constraint::dsl::{KernelSet, LocalKernel};
    use rigidity_core::{ConstraintSet, Local, Order};
    const { assert!(Everything::HAS_LANES, "a kernel without polygons evaluates in lanes") };
    let points = 23;
    let coords: Vec<f64> =
        (0..2 * points).map(|i| ((i * 37 % 101) as f64 * 0.618).sin() * 2.0).collect();
    let mut set = KernelSet::<Everything>::new();
    for a in 0..19 {
        let (i, j, k) = (a, a + 1, (a + 2) % points);
        let p = EverythingParams { t0: 0.1 * a as f64, w: 0.5 + 0.05 * a as f64 };
        set.push_points(&[i, j, k], p).unwrap();
    }
    let (m, n) = (set.len(), 6);
    let (mut v, mut g) = (vec![0.0; m], vec![0.0; m * n]);
    set.evaluate_block(0, &coords, Order::Gradient, &mut v, &mut g, &mut []).unwrap();
    for a in 0..m {
        let q: Vec<f64> = set.stencil(a).iter().map(|&k| coords[k]).collect();
        let mut grad = vec![0.0; n];
        let mut local = Local::new(Order::Gradient, &mut grad, &mut []);
        set.evaluate(a, &q, &mut local).unwrap();
        assert_eq!(v[a].to_bits(), local.value.to_bits(), "value of {a}");
        for k in 0..n {
            assert_eq!(g[a * n + k].to_bits(), grad[k].to_bits(), "gradient {k} of {a}");
        }
    }
}

/// A hand-written kernel of one slot taking the default lanes: f = 1 / (q - 1), an error at q = 2.
struct Picky;

impl rigidity_core::constraint::dsl::LocalKernel for Picky {
    type Params = ();
    const NAME: &'static str = "picky";
    const SOURCE: &'static str = "";
    const FIXED_SLOTS: Option<usize> = Some(1);
    const INPUTS: &'static [rigidity_core::constraint::dsl::Input] =
        &[rigidity_core::constraint::dsl::Input::Scalar];
    const ONE_SIDED: bool = false;
    const HAS_LANES: bool = true;
    fn evaluate(
        _: &(),
        q: &[f64],
        out: &mut rigidity_core::Local<'_>,
    ) -> Result<(), rigidity_core::LocalError> {
        if q[0] == 2.0 {
            return Err(rigidity_core::LocalError::singular(None, "q = 2"));
        }
        out.value = 1.0 / (q[0] - 1.0);
        if out.wants_gradient() {
            out.gradient[0] = -out.value * out.value;
        }
        Ok(())
    }
}

#[test]
fn in_lanes_a_nan_before_an_error_in_the_same_group_is_the_first_failure() {
    use rigidity_core::constraint::dsl::KernelSet;
    use rigidity_core::constraint::BlockError;
    use rigidity_core::{ConstraintSet, Order};
    let mut set = KernelSet::<Picky>::new();
    for a in 0..8 {
        set.push(&[a], ()).unwrap();
    }
    let run = |vars: &[f64]| {
        let (mut v, mut g) = (vec![0.0; 8], vec![0.0; 8]);
        set.evaluate_block(0, vars, Order::Gradient, &mut v, &mut g, &mut []).map(|()| v)
    };
    // Constraint 5 divides by zero (infinity), constraint 6 reports an error: 5 fails first.
    let vars = [3.0, 4.0, 5.0, 6.0, 7.0, 1.0, 2.0, 8.0];
    let (a, e) = run(&vars).unwrap_err();
    assert_eq!(a, 5);
    assert!(matches!(e, BlockError::NonFinite { what: "value", .. }), "{e:?}");
    // Without the infinity the error is constraint 6's own.
    let vars = [3.0, 4.0, 5.0, 6.0, 7.0, 9.0, 2.0, 8.0];
    let (a, e) = run(&vars).unwrap_err();
    assert_eq!(a, 6);
    assert!(matches!(e, BlockError::Local(_)), "{e:?}");
    let v = run(&[3.0, 4.0, 5.0, 6.0, 7.0, 9.0, 10.0, 8.0]).unwrap();
    assert_eq!(v[7], 1.0 / 7.0);
}
