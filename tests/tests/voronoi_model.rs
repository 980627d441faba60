//! The Voronoi (SPV) model: its cells' areas and perimeters as functions of the centres, against
//! finite differences (1e-7) and an independent num-dual implementation (1e-12), across the
//! periodic boundary and under shear; the areas tiling the box (an identity); G of Eq. 1 against
//! the second difference of the relaxed energy under shear (1e-4); minimisation through flips;
//! SPV dynamics making the cells more uniform; a user's Voronoi model (the num-dual cells)
//! re-tessellated through the minimiser's topology hook.

use num_dual::{Dual2DVec64, DualNum};
use rigidity_core::analysis::{analyze, AnalysisOptions};
use rigidity_core::constraint::dual::DynFnSet;
use rigidity_core::relax::newton::{Newton, NewtonOptions, NewtonStatus};
use rigidity_core::relax::schedule::minimize_observed;
use rigidity_core::relax::topology::{minimize_topology, Offer, Start, Topology};
use rigidity_core::system::fd::{check_constraints, FdOptions};
use rigidity_core::{Order, RigidityError, System};
use rigidity_models::format::config::{Corner, PeriodicBox};
use rigidity_models::generate::{voronoi_model, Preparation};
use rigidity_models::model::minimize::MinimizeOptions;
use rigidity_models::model::voronoi::relax::minimize_voronoi;
use rigidity_models::model::voronoi::spv::{run_spv, SpvOptions};
use rigidity_models::model::voronoi::{cell_polygons, neighbour_rings, still_delaunay, system_of};
use rigidity_models::{build_system, Configuration};

fn model(cells: usize, seed: u64, p0: f64, gamma: f64) -> Configuration {
    let prep = Preparation { cells, seed, lloyd: 2, spv: None };
    let mut cfg = voronoi_model(&prep, 1.0, 1.0, 1.0, p0).unwrap();
    cfg.periodic_box.as_mut().unwrap().gamma = gamma;
    cfg
}

/// The circumcentre of (a, b, c) by the textbook determinant formula, in duals.
fn circumcentre(
    a: [&Dual2DVec64; 2],
    b: [Dual2DVec64; 2],
    c: [Dual2DVec64; 2],
) -> [Dual2DVec64; 2] {
    let d = (a[0] * (&b[1] - &c[1]) + &b[0] * (&c[1] - a[1]) + &c[0] * (a[1] - &b[1])) * 2.0;
    let (a2, b2, c2) =
        (a[0] * a[0] + a[1] * a[1], &b[0] * &b[0] + &b[1] * &b[1], &c[0] * &c[0] + &c[1] * &c[1]);
    let ux = (&a2 * (&b[1] - &c[1]) + &b2 * (&c[1] - a[1]) + &c2 * (a[1] - &b[1])) / &d;
    let uy = (&a2 * (&c[0] - &b[0]) + &b2 * (a[0] - &c[0]) + &c2 * (&b[0] - a[0])) / &d;
    [ux, uy]
}

/// The Voronoi cells' corners from a stencil (r, neighbours, gamma, eps), in absolute
/// coordinates, each neighbour through its image shift.
fn corners(q: &[Dual2DVec64], ring: &[Corner], b: &PeriodicBox) -> Vec<[Dual2DVec64; 2]> {
    let m = ring.len();
    let (gamma, s) = (&q[2 + 2 * m], q[3 + 2 * m].clone() + 1.0);
    let nb = |k: usize| {
        let c = ring[k % m];
        let (sx, sy) = (c.shift[0] as f64, c.shift[1] as f64);
        [
            (&q[2 + 2 * (k % m)] + gamma.clone() * (sy * b.ly) + sx * b.lx) * &s,
            (q[3 + 2 * (k % m)].clone() + sy * b.ly) * &s,
        ]
    };
    let r = [&q[0] * &s, &q[1] * &s];
    (0..m).map(|k| circumcentre([&r[0], &r[1]], nb(k), nb(k + 1))).collect()
}

/// The same cells' areas (family 0) and perimeters (family 1) written with num-dual.
fn dual_system(cfg: &Configuration, rings: &[Vec<Corner>]) -> System {
    let b = cfg.periodic_box.unwrap();
    let mut builder = System::builder(cfg.positions.clone(), 2);
    let le = builder.periodic_box(b);
    let stencils: Vec<Vec<usize>> = rings
        .iter()
        .enumerate()
        .map(|(i, ring)| {
            let mut st = vec![2 * i, 2 * i + 1];
            st.extend(ring.iter().flat_map(|c| [2 * c.v, 2 * c.v + 1]));
            st.extend([le.gamma_var, le.dilation_var]);
            st
        })
        .collect();
    let (ra, rp) = (rings.to_vec(), rings.to_vec());
    let c = 2f64.sqrt();
    let p0 = cfg.param("p0").unwrap();
    let area = move |a: usize, q: &[Dual2DVec64]| {
        let h = corners(q, &ra[a], &b);
        let m = h.len();
        let mut twice = Dual2DVec64::from_re(0.0);
        for k in 0..m {
            let (p, n) = (&h[k], &h[(k + 1) % m]);
            twice = twice + &p[0] * &n[1] - &n[0] * &p[1];
        }
        (twice * 0.5 - 1.0) * c
    };
    let perimeter = move |a: usize, q: &[Dual2DVec64]| {
        let h = corners(q, &rp[a], &b);
        let m = h.len();
        let mut per = Dual2DVec64::from_re(0.0);
        for k in 0..m {
            let (p, n) = (&h[k], &h[(k + 1) % m]);
            let (dx, dy) = (&n[0] - &p[0], &n[1] - &p[1]);
            per += (&dx * &dx + &dy * &dy).sqrt();
        }
        (per - p0) * c
    };
    builder
        .constraints(DynFnSet::new("area", stencils.clone(), area))
        .constraints(DynFnSet::new("perimeter", stencils, perimeter))
        .build()
        .unwrap()
}

#[test]
fn voronoi_cell_derivatives_agree_with_finite_differences_and_num_dual() {
    for gamma in [0.0, 0.13] {
        let mut cfg = model(30, 4, 3.7, gamma);
        let b = cfg.periodic_box.unwrap();
        // Some centres outside the box: the rings see them through their shifts.
        cfg.positions[0] += 2.0 * b.lx;
        cfg.positions[3] -= b.ly;
        let rings = neighbour_rings(&cfg.positions, &b).unwrap();
        let across = rings.iter().flatten().filter(|c| c.shift[1] != 0).count();
        assert!(across > 10, "cells across the sheared boundary: {across}");
        let system = system_of(&cfg, &b, &rings).unwrap();
        let fd = check_constraints(&system, &FdOptions::default()).unwrap();
        assert!(fd.worst_error() < 1e-7, "gamma {gamma}: {fd}");
        let dual = dual_system(&cfg, &rings);
        for s in 0..2 {
            for a in 0..rings.len() {
                let x = system.local_derivatives(s, a, Order::Hessian).unwrap();
                let y = dual.local_derivatives(s, a, Order::Hessian).unwrap();
                let scale = |v: &[f64]| v.iter().fold(1.0f64, |m, t| m.max(t.abs()));
                let (gs, hs) = (scale(&y.gradient), scale(&y.hessian));
                assert!((x.value - y.value).abs() < 1e-12 * gs, "set {s} cell {a} value");
                for (k, (u, v)) in x.gradient.iter().zip(&y.gradient).enumerate() {
                    assert!((u - v).abs() < 1e-12 * gs, "set {s} cell {a} gradient {k}: {u} {v}");
                }
                for (k, (u, v)) in x.hessian.iter().zip(&y.hessian).enumerate() {
                    assert!((u - v).abs() < 1e-12 * hs, "set {s} cell {a} Hessian {k}: {u} {v}");
                }
            }
        }
    }
}

#[test]
fn the_voronoi_cells_tile_the_box() {
    for (seed, gamma) in [(1, 0.0), (2, -0.21), (3, 0.4)] {
        let cfg = model(50, seed, 3.8, gamma);
        let b = cfg.periodic_box.unwrap();
        let rings = neighbour_rings(&cfg.positions, &b).unwrap();
        // Every Delaunay neighbour relation is mutual, with opposite shifts.
        for (i, ring) in rings.iter().enumerate() {
            for c in ring {
                let back = Corner { v: i, shift: [-c.shift[0], -c.shift[1]] };
                assert!(rings[c.v].contains(&back), "seed {seed}: {i} -> {} not mutual", c.v);
            }
        }
        let system = system_of(&cfg, &b, &rings).unwrap();
        let ev = system.evaluate(Order::Value).unwrap();
        let c = 2f64.sqrt();
        let total: f64 = ev.values()[..50].iter().map(|f| f / c + 1.0).sum();
        assert!((total - b.volume()).abs() < 1e-10 * b.volume(), "seed {seed}: {total}");
        // The constraint's area is the shoelace area of the drawn polygon.
        let polys = cell_polygons(&cfg.positions, &b, &rings);
        for (i, p) in polys.iter().enumerate() {
            let m = p.len();
            let a: f64 = (0..m)
                .map(|k| p[k][0] * p[(k + 1) % m][1] - p[(k + 1) % m][0] * p[k][1])
                .sum::<f64>()
                / 2.0;
            assert!((a - (ev.values()[i] / c + 1.0)).abs() < 1e-12, "seed {seed} cell {i}");
            assert!(a > 0.0);
        }
    }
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
fn the_shear_modulus_is_the_second_difference_of_the_relaxed_energy() {
    // A solid Voronoi model (p0 well below 3.81), minimised through its flips.
    let mut cfg = model(40, 6, 3.6, 0.0);
    let r = minimize_voronoi(&mut cfg, &MinimizeOptions::default()).unwrap();
    assert!(r.minimize.converged && r.minimize.max_force < 1e-12, "{r:?}");
    let b = cfg.periodic_box.unwrap();
    let rings = neighbour_rings(&cfg.positions, &b).unwrap();
    let mut sys = system_of(&cfg, &b, &rings).unwrap();
    let e0 = relaxed_energy(&mut sys);
    let x0 = sys.dofs();
    let a = analyze(&mut sys, &AnalysisOptions::default()).unwrap();
    let shear = a.shear.unwrap();
    assert!(shear.g > 0.0 && shear.relaxation > 1e-3 * shear.affine, "{shear:?}");
    let k = sys.shear_parameter().unwrap();
    let delta = 2e-4;
    let mut e = [0.0; 2];
    for (s, sign) in [1.0, -1.0].iter().enumerate() {
        sys.set_dofs(&x0).unwrap();
        sys.set_parameter(k, sign * delta);
        e[s] = relaxed_energy(&mut sys);
        // No flip on the way: the relaxed centres keep the rings the modulus was taken on.
        let sheared = PeriodicBox { gamma: sign * delta, ..b };
        assert_eq!(neighbour_rings(sys.coordinates(), &sheared).unwrap(), rings);
    }
    let g_fd = (e[0] - 2.0 * e0 + e[1]) / (delta * delta) / b.volume();
    let rel = (shear.g - g_fd).abs() / shear.g.abs();
    assert!(rel < 1e-4, "G = {}, second difference {g_fd}, relative {rel:e}", shear.g);
}

#[test]
fn minimisation_follows_the_flips_to_a_delaunay_minimum() {
    let mut cfg = model(60, 8, 3.6, 0.0);
    let before = neighbour_rings(&cfg.positions, &cfg.periodic_box.unwrap()).unwrap();
    let r = minimize_voronoi(&mut cfg, &MinimizeOptions::default()).unwrap();
    assert!(r.minimize.converged, "{r:?}");
    assert!(r.flips > 0, "random centres relax through flips: {r:?}");
    let b = cfg.periodic_box.unwrap();
    let after = neighbour_rings(&cfg.positions, &b).unwrap();
    assert_ne!(before, after);
    // The minimum is one of the system built on its own triangulation.
    let mut model = build_system(&cfg).unwrap();
    let ev = model.system.evaluate(Order::Gradient).unwrap();
    let g = ev.energy_gradient();
    assert!(
        g.iter().all(|x| x.abs() < 1e-12),
        "{:e}",
        g.iter().fold(0.0f64, |m, x| m.max(x.abs()))
    );
    let _ = &mut model;
}

/// The spread of the cells' areas.
fn area_spread(cfg: &Configuration) -> f64 {
    let b = cfg.periodic_box.unwrap();
    let rings = neighbour_rings(&cfg.positions, &b).unwrap();
    let polys = cell_polygons(&cfg.positions, &b, &rings);
    let areas: Vec<f64> = polys
        .iter()
        .map(|p| {
            let m = p.len();
            (0..m).map(|k| p[k][0] * p[(k + 1) % m][1] - p[(k + 1) % m][0] * p[k][1]).sum::<f64>()
                / 2.0
        })
        .collect();
    let mean = areas.iter().sum::<f64>() / areas.len() as f64;
    (areas.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / areas.len() as f64).sqrt()
}

#[test]
fn spv_steps_make_the_cells_more_uniform_and_are_reproducible() {
    let start = model(64, 2, 3.8, 0.0);
    let opts = SpvOptions { steps: 200, seed: 5, ..Default::default() };
    let mut a = start.clone();
    run_spv(&mut a, &opts, &mut |_| std::ops::ControlFlow::Continue(())).unwrap();
    let (s0, s1) = (area_spread(&start), area_spread(&a));
    assert!(s1 < 0.5 * s0, "area spread {s0} -> {s1}");
    let mut b = start.clone();
    run_spv(&mut b, &opts, &mut |_| std::ops::ControlFlow::Continue(())).unwrap();
    assert_eq!(a.positions, b.positions);
    let mut c = start;
    run_spv(&mut c, &SpvOptions { seed: 6, ..opts }, &mut |_| std::ops::ControlFlow::Continue(()))
        .unwrap();
    assert_ne!(a.positions, c.positions);
}

/// A user's Voronoi model, its cells the num-dual closures of [`dual_system`], kept on the
/// Delaunay rings of its centres through the minimiser's topology hook: a state whose rings are
/// no longer Delaunay (after FIRE steps, or at Newton's end) is re-tessellated.
struct Retessellated {
    cfg: Configuration,
    rings: Vec<Vec<Corner>>,
    flips: usize,
}

impl Topology for Retessellated {
    type Error = RigidityError;

    fn system(&mut self, _: Start) -> Result<System, RigidityError> {
        Ok(dual_system(&self.cfg, &self.rings))
    }

    fn coordinates(&self) -> &[f64] {
        &self.cfg.positions
    }

    fn set_coordinates(&mut self, x: &[f64]) {
        self.cfg.positions.copy_from_slice(x);
    }

    /// Any placement of the centres is a Voronoi tiling.
    fn validate(&self) -> Result<(), String> {
        Ok(())
    }

    fn mend(&mut self) -> Result<bool, RigidityError> {
        Ok(false)
    }

    fn change(&mut self, _: Offer) -> Result<bool, RigidityError> {
        let b = self.cfg.periodic_box.unwrap();
        if still_delaunay(&self.cfg.positions, &b, &self.rings) {
            return Ok(false);
        }
        let now = neighbour_rings(&self.cfg.positions, &b)
            .map_err(|e| RigidityError::Invalid(e.to_string()))?;
        let changed = now != self.rings;
        self.flips += usize::from(changed);
        self.rings = now;
        Ok(changed)
    }
}

#[test]
fn a_users_voronoi_model_minimised_through_the_topology_hook_reaches_a_voronoi_minimum() {
    let cfg = model(60, 8, 3.6, 0.0);
    let b = cfg.periodic_box.unwrap();
    let rings = neighbour_rings(&cfg.positions, &b).unwrap();
    let opts = MinimizeOptions::default();
    let go_on = &mut |_| std::ops::ControlFlow::Continue(());
    // On its first rings alone, the centres leave the rings' Delaunay region: a Voronoi edge
    // passes through length zero (no gradient), or FIRE ends short of a minimum, or the minimum
    // reached is one of the wrong energy, its centres having other Delaunay neighbours.
    let mut fixed = dual_system(&cfg, &rings);
    let short = MinimizeOptions { fire_steps: 20_000, ..opts };
    match minimize_observed(&mut fixed, &short, go_on) {
        Err(e) => assert!(matches!(e, RigidityError::NonFiniteOutput { .. }), "{e}"),
        Ok(r) => assert!(!r.converged || !still_delaunay(fixed.coordinates(), &b, &rings)),
    }
    // Through the hook, the rings follow the centres to a minimum of the Voronoi energy.
    let mut user = Retessellated { cfg, rings, flips: 0 };
    let r = minimize_topology(&mut user, &opts, go_on).unwrap();
    assert!(r.converged && r.max_force < 1e-12, "{r:?}");
    assert!(user.flips > 0);
    assert_eq!(neighbour_rings(&user.cfg.positions, &b).unwrap(), user.rings);
    // The built-in model, triangulating the centres afresh, agrees that it is a minimum.
    let built = build_system(&user.cfg).unwrap().system;
    let g = built.evaluate(Order::Gradient).unwrap().energy_gradient();
    let max = g.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(max < 1e-12, "max |F| of the built-in model at the minimum: {max:e}");
}

/// A model that takes every change offered at Newton's end, its rings kept: changes that undo
/// nothing, offered without end.
struct Restless(Retessellated);

impl Topology for Restless {
    type Error = RigidityError;

    fn system(&mut self, start: Start) -> Result<System, RigidityError> {
        self.0.system(start)
    }

    fn coordinates(&self) -> &[f64] {
        self.0.coordinates()
    }

    fn set_coordinates(&mut self, x: &[f64]) {
        self.0.set_coordinates(x);
    }

    fn validate(&self) -> Result<(), String> {
        Ok(())
    }

    fn mend(&mut self) -> Result<bool, RigidityError> {
        Ok(false)
    }

    fn change(&mut self, offer: Offer) -> Result<bool, RigidityError> {
        self.0.flips += usize::from(offer == Offer::Newton);
        Ok(offer == Offer::Newton)
    }
}

#[test]
fn changes_offered_without_end_exhaust_the_budgets_instead_of_hanging() {
    let cfg = model(30, 3, 3.6, 0.0);
    let rings = neighbour_rings(&cfg.positions, &cfg.periodic_box.unwrap()).unwrap();
    let opts = MinimizeOptions { fire_steps: 200, newton_steps: 4, ..Default::default() };
    let mut restless = Restless(Retessellated { cfg, rings, flips: 0 });
    let r = minimize_topology(&mut restless, &opts, &mut |_| std::ops::ControlFlow::Continue(()))
        .unwrap();
    // The budgets are checked before each run, so the last run may overshoot by one run's limit.
    let budgets = rigidity_core::relax::topology::RUN_BUDGETS;
    assert!(r.fire_steps <= (budgets + 1) * opts.fire_steps, "{r:?}");
    assert!(r.newton_steps <= (budgets + 1) * opts.newton_steps, "{r:?}");
    assert!(restless.0.flips > 1, "{} changes at Newton's end", restless.0.flips);
}
