//! The shear modulus of Eq. 1 (with the square) against the second difference of the relaxed
//! energy under imposed shear, on a prestressed periodic network.

use crate::common;

use rigidity_core::analysis::{analyze, AnalysisOptions};
use rigidity_core::constraint::spring::HandSpringSet;
use rigidity_core::relax::newton::{Newton, NewtonOptions, NewtonStatus};
use rigidity_core::system::motions::translations;
use rigidity_core::system::PeriodicBox;
use rigidity_core::System;

fn network(gamma: f64) -> (System, f64) {
    // A triangulated lattice with rest lengths 10% short: under tension, rigid, prestressed.
    let l = common::lattice(5, 0.15, 0.9, 11);
    let n = l.coords.len() / 2;
    let dof: Vec<Option<usize>> = (0..2 * n).map(Some).collect();
    let mut b = System::builder(l.coords.clone(), 2);
    let le = b.periodic_box(PeriodicBox { lx: l.lx, ly: l.ly, gamma, lz: None });
    assert_eq!(le, common::lees_edwards(&l));
    let sys = b
        .constraints(HandSpringSet::new(l.springs.clone(), le, 2.0))
        .trivial_motions(translations(n, 2, &dof, 2 * n))
        .build()
        .unwrap();
    (sys, l.lx * l.ly)
}

fn relaxed_energy(sys: &mut System) -> f64 {
    let mut newton =
        Newton::new(sys, NewtonOptions { force_tol: 1e-14, ..Default::default() }).unwrap();
    let status = newton.run(sys, 100).unwrap();
    assert!(
        status == NewtonStatus::Converged
            || (status == NewtonStatus::Stalled && newton.max_force < 1e-12),
        "{status:?} at {}",
        newton.max_force
    );
    newton.energy
}

#[test]
fn shear_modulus_matches_second_difference_of_relaxed_energy() {
    let (mut sys, volume) = network(0.0);
    let e0 = relaxed_energy(&mut sys);
    assert!(e0 > 1e-3, "the network must be prestressed");
    let x0 = sys.dofs();
    let opts = AnalysisOptions::default();
    let a = analyze(&mut sys, &opts).unwrap();
    assert_eq!(
        a.counts.self_stress.count,
        a.counts.n_constraints - (a.counts.n_dof - a.counts.rigidity.count)
    );
    let g = a.shear.unwrap().g;
    assert!(g > 0.0);
    // Relaxation matters here: G is well below its affine part.
    assert!(a.shear.unwrap().relaxation > 1e-3 * a.shear.unwrap().affine);

    let k = sys.shear_parameter().unwrap();
    let delta = 2e-4;
    let mut e = [0.0; 2];
    for (s, sign) in [1.0, -1.0].iter().enumerate() {
        sys.set_dofs(&x0).unwrap();
        sys.set_parameter(k, sign * delta);
        e[s] = relaxed_energy(&mut sys);
    }
    let g_fd = (e[0] - 2.0 * e0 + e[1]) / (delta * delta) / volume;
    let rel = (g - g_fd).abs() / g.abs();
    assert!(rel < 1e-4, "G = {g}, second difference {g_fd}, relative {rel:e}");
    // The affine estimate alone does not pass the same test.
    let affine = a.shear.unwrap().affine;
    assert!((affine - g_fd).abs() / g_fd.abs() > 1e-3);
}

#[test]
fn pressure_is_minus_de_dv() {
    let (mut sys, volume) = network(0.0);
    relaxed_energy(&mut sys);
    let opts = AnalysisOptions::default();
    let a = analyze(&mut sys, &opts).unwrap();
    let p = a.pressure.unwrap();
    // Dilate by (1 + eps): V = V0 (1 + eps)^2; dE/dV by central differences at fixed reduced
    // positions (affine), which is the relaxed derivative at a force-balanced state.
    let k = sys.dilation_parameter().unwrap();
    let h = 1e-6;
    sys.set_parameter(k, h);
    let ep = sys.energy().unwrap();
    sys.set_parameter(k, -h);
    let em = sys.energy().unwrap();
    let dv = volume * ((1.0 + h).powi(2) - (1.0 - h).powi(2));
    let p_fd = -(ep - em) / dv;
    // Tension: negative pressure.
    assert!(p < 0.0);
    assert!((p - p_fd).abs() / p.abs() < 1e-6, "p = {p}, finite differences {p_fd}");
}

#[test]
fn the_solve_and_the_eigenpair_sum_give_the_same_shear_modulus() {
    use rigidity_core::analysis::shear::{
        shear_modulus, shear_modulus_by_solve, shear_modulus_sparse,
    };
    use rigidity_core::analysis::sparse::ground_dofs;
    use rigidity_core::linalg::eigen::eigh;
    let (mut sys, volume) = network(0.0);
    relaxed_energy(&mut sys);
    let opts = AnalysisOptions::default();
    let a = analyze(&mut sys, &opts).unwrap();
    let asm = &sys.assemble().unwrap();
    let gamma = sys.shear_parameter().unwrap();
    let h = asm.hessian.to_dense();
    let by_sum = shear_modulus(asm, &eigh(h.as_ref(), true, "H").unwrap(), gamma, volume, 1e-10);
    let ground = ground_dofs(sys.trivial_motions());
    let by_solve = shear_modulus_sparse(asm, gamma, volume, &ground).unwrap();
    // Both are b^T H^+ b in exact arithmetic (b is orthogonal to the trivial motions, so holding
    // them changes nothing); the solve's rounding is that of H's condition number on the nonzero
    // modes (here ~1e3) times the machine epsilon.
    let rel = (by_sum.g - by_solve.g).abs() / by_sum.g.abs();
    assert!(rel < 1e-10, "sum {}, solve {}, relative {rel:e}", by_sum.g, by_solve.g);
    assert_eq!(by_sum.modes, by_solve.modes);
    // The dense LU solve of H + T T^T, which an H that is not positive definite takes.
    let t = &a.bases.as_ref().unwrap().trivial_basis;
    let by_lu = shear_modulus_by_solve(asm, h.as_ref(), t.as_ref(), gamma, volume).unwrap();
    let rel = (by_sum.g - by_lu.g).abs() / by_sum.g.abs();
    assert!(rel < 1e-10, "sum {}, LU solve {}, relative {rel:e}", by_sum.g, by_lu.g);
    assert_eq!(by_sum.modes, by_lu.modes);
    // The analysis took the solve: its G is the solve's to the last bit.
    assert_eq!(a.shear.unwrap().g, by_solve.g);
}
