//! The minimiser takes vertex models to the limit of double precision, including the samples near
//! p0* where an undamped Newton polish stops short (the force falls to ~1e-9 and no step lowers
//! the energy by more than its rounding).

use rigidity_models::generate::{vertex_model, Preparation, DEFAULT_LLOYD};
use rigidity_models::model::minimize::{minimize_vertex, MinimizeOptions, T1Options};
use rigidity_models::model::vertex::validate;

fn minimised(seed: u64, p0: f64) -> (f64, f64, usize) {
    let mut cfg = vertex_model(
        &Preparation { cells: 100, seed, lloyd: DEFAULT_LLOYD, spv: None },
        1.0,
        1.0,
        1.0,
        p0,
    )
    .unwrap();
    let r = minimize_vertex(&mut cfg, &MinimizeOptions::default(), &T1Options::default()).unwrap();
    validate(&cfg).unwrap();
    // The reported force is the configuration's own.
    let model = rigidity_models::build_system(&cfg).unwrap();
    let (_, g) = model.system.energy_gradient().unwrap();
    let f = g.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    assert_eq!(f, r.minimize.max_force, "report and configuration disagree");
    assert!(r.minimize.converged);
    (f, r.minimize.energy, r.minimize.newton_steps)
}

#[test]
fn rigid_vertex_model_near_the_transition_reaches_double_precision() {
    // An undamped Newton polish stalls here at max force 8.3e-10 after 4 steps.
    let (f, e, steps) = minimised(2, 3.77);
    assert!(f <= 1e-13, "max force {f}");
    assert!(e > 0.1, "a rigid sample has energy {e}");
    assert!(steps <= 10, "{steps} Newton steps");
}

#[test]
fn floppy_vertex_model_with_a_frustrated_cell_reaches_double_precision() {
    // p0 = 3.90 > p0*, but one four-sided cell cannot reach p0 (a quadrilateral of area a^2 has
    // perimeter at least 4a). The other 99 cells are floppy and take up the area the square gives
    // away equally (the areas sum to the box's 100), so
    // E = min over a of (a^2 - 1)^2 (1 + 1/99) + (4a - p0)^2.
    let (f, e, _) = minimised(2, 3.90);
    assert!(f <= 1e-13, "max force {f}");
    let energy = |a: f64| (a * a - 1.0).powi(2) * (1.0 + 1.0 / 99.0) + (4.0 * a - 3.9).powi(2);
    let (mut lo, mut hi) = (0.9, 1.1);
    for _ in 0..200 {
        let (m1, m2) = (lo + (hi - lo) / 3.0, hi - (hi - lo) / 3.0);
        if energy(m1) < energy(m2) {
            hi = m2;
        } else {
            lo = m1;
        }
    }
    let exact = energy(0.5 * (lo + hi));
    assert!((e - exact).abs() < 1e-12, "energy {e}, one frustrated square {exact}");
}

#[test]
fn newton_polishes_after_fire_runs_out_of_steps() {
    // One Newton step cannot finish from a handover at 1e-3, and 100 FIRE steps cannot reach
    // the cutoff from there either: the minimiser must still end with a Newton polish from FIRE's
    // last point (it used to return FIRE's point unpolished whenever FIRE ran out of steps), and
    // its report must describe the configuration it returns.
    let mut cfg = vertex_model(
        &Preparation { cells: 64, seed: 3, lloyd: DEFAULT_LLOYD, spv: None },
        1.0,
        1.0,
        1.0,
        3.70,
    )
    .unwrap();
    let opts =
        MinimizeOptions { fire_steps: 100, newton_steps: 1, handover: 1e-3, ..Default::default() };
    let r = minimize_vertex(&mut cfg, &opts, &T1Options::default()).unwrap().minimize;
    validate(&cfg).unwrap();
    let model = rigidity_models::build_system(&cfg).unwrap();
    let (_, g) = model.system.energy_gradient().unwrap();
    let f = g.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    assert_eq!(f, r.max_force, "report and configuration disagree");
    assert!(r.newton_steps >= 2, "{} Newton steps: no polish after FIRE ran out", r.newton_steps);
    assert!(
        r.max_force < r.fire_force,
        "the polish did not lower FIRE's force {:.3e} (now {:.3e})",
        r.fire_force,
        r.max_force
    );
}

#[test]
fn a_tiling_met_again_refuses_the_transitions_that_cycled() {
    // At N_cell = 500, p0 = 3.87, seed 6, four neighbouring cells cycle when T1s are taken
    // greedily: a T1 that lowers E, a neighbour folding, the unfolding flip, the next T1, and back
    // to the same tiling and the same energy. A restart at a tiling met before refuses the T1s
    // taken from it last time, and the minimisation reaches double precision.
    let mut cfg = vertex_model(
        &Preparation { cells: 500, seed: 6, lloyd: DEFAULT_LLOYD, spv: None },
        1.0,
        1.0,
        1.0,
        3.87,
    )
    .unwrap();
    let r = minimize_vertex(&mut cfg, &MinimizeOptions::default(), &T1Options::default()).unwrap();
    validate(&cfg).unwrap();
    assert!(r.minimize.converged, "{r:?}");
    assert!(r.minimize.max_force < 1e-12, "{r:?}");
    assert!(
        r.revisits > 0,
        "no tiling was met twice: the case no longer exercises the rule ({r:?})"
    );
}

#[test]
fn rounds_of_fire_and_newton_go_on_while_the_budget_lasts() {
    // Budgets far too small for one pass: 100 FIRE steps per run, 1 Newton step per polish. One
    // fallback (FIRE to the handover, one Newton step, FIRE alone, one polish: 2 Newton steps)
    // does not converge; the minimiser goes on with rounds of FIRE alone and a polish while the
    // total FIRE budget (four runs, 400 steps) lasts, and here that reaches the tolerance.
    let mut cfg = vertex_model(
        &Preparation { cells: 64, seed: 3, lloyd: DEFAULT_LLOYD, spv: None },
        1.0,
        1.0,
        1.0,
        3.70,
    )
    .unwrap();
    let opts =
        MinimizeOptions { fire_steps: 100, newton_steps: 1, handover: 1e-3, ..Default::default() };
    let r = minimize_vertex(&mut cfg, &opts, &T1Options::default()).unwrap();
    validate(&cfg).unwrap();
    assert!(r.minimize.newton_steps >= 3, "{r:?}");
    assert!(r.minimize.fire_steps <= 400, "{r:?}");
    assert!(r.minimize.converged && r.minimize.max_force < 1e-12, "{r:?}");
    let model = rigidity_models::build_system(&cfg).unwrap();
    let (_, g) = model.system.energy_gradient().unwrap();
    let f = g.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    assert_eq!(f, r.minimize.max_force, "report and configuration disagree");
}

#[test]
fn fold_no_transition_undoes_restarts_fire_from_the_last_valid_tiling() {
    // k_a = 0, 20 Lloyd steps, N_cell = 100, p0 = 3.85, seed 4: FIRE's inertia carries a vertex
    // of a four-sided cell across the opposite edge (a bow tie, which no area term resists) and
    // no T1 of the cell's edges unfolds it. FIRE restarts at rest from the last valid
    // configuration and reaches the floppy minimum (E = 0).
    let mut cfg = vertex_model(
        &Preparation { cells: 100, seed: 4, lloyd: 20, spv: None },
        0.0,
        1.0,
        1.0,
        3.85,
    )
    .unwrap();
    let r = minimize_vertex(&mut cfg, &MinimizeOptions::default(), &T1Options::default()).unwrap();
    validate(&cfg).unwrap();
    assert!(r.minimize.converged && r.minimize.max_force < 1e-12, "{r:?}");
    assert!(r.minimize.energy < 1e-20, "{r:?}");
}
