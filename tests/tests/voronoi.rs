//! The paper's first two examples at small size (N_cell = 64): periodic Voronoi spring networks
//! and vertex models on each side of their transitions, minimised with FIRE and Newton.

use rigidity_core::analysis::classify::EnergeticCase;
use rigidity_core::analysis::second_order::Verdict;
use rigidity_core::analysis::{analyze, Analysis, AnalysisOptions};
use rigidity_models::generate::{spring_network, vertex_model, Preparation};
use rigidity_models::model::minimize::{minimize, minimize_vertex, MinimizeOptions};
use rigidity_models::{build_system, Configuration, Kind};

const CELLS: usize = 64;

fn analyse(cfg: &Configuration) -> Analysis {
    let mut model = build_system(cfg).unwrap();
    let opts = AnalysisOptions::default();
    let a = analyze(&mut model.system, &opts).unwrap();
    assert!(a.counts.maxwell_calladine());
    assert!(
        a.counts.rigidity.clear && a.counts.self_stress.clear && a.hessian.zeros.clear,
        "counts without a clear gap"
    );
    a
}

fn minimised(cfg: Configuration) -> Configuration {
    minimised_with(cfg, &MinimizeOptions::default())
}

/// Minimised to the paper's force cutoff, 1e-12.
fn minimised_with(mut cfg: Configuration, opts: &MinimizeOptions) -> Configuration {
    let opts = *opts;
    if cfg.kind == Kind::Vertex {
        let r = minimize_vertex(&mut cfg, &opts, &Default::default()).unwrap();
        assert!(r.minimize.max_force < 1e-12, "vertex model not minimised: {r:?}");
    } else {
        let mut model = build_system(&cfg).unwrap();
        let r = minimize(&mut model.system, &opts).unwrap();
        assert!(r.max_force < 1e-12, "not minimised: {r:?}");
        cfg.positions = model.system.coordinates().to_vec();
    }
    cfg
}

#[test]
fn voronoi_tessellations_have_the_counts_and_one_self_stress() {
    for seed in 0..3 {
        let cfg =
            spring_network(&Preparation { cells: CELLS, seed, lloyd: 5, spv: None }, 2.0, 0.6)
                .unwrap();
        assert_eq!((cfg.n_points(), cfg.edges.len()), (2 * CELLS, 3 * CELLS));
        let v = vertex_model(
            &Preparation { cells: CELLS, seed, lloyd: 5, spv: None },
            1.0,
            1.0,
            1.0,
            3.8,
        )
        .unwrap();
        assert_eq!(v.cells.len(), CELLS);
        rigidity_models::model::vertex::validate(&v).unwrap();
        // Maxwell-Cremona: a raw Voronoi network has exactly one self stress (the bond tensions
        // are the dual Delaunay edge lengths).
        let a = analyse(&cfg);
        assert_eq!(a.counts.self_stress.count, 1, "seed {seed}");
        assert_eq!(a.counts.rigidity.count, CELLS + 1);
    }
}

#[test]
fn spring_networks_rigid_and_floppy() {
    for seed in 1..=3 {
        let prep = Preparation { cells: CELLS, seed, lloyd: 5, spv: None };
        let n = 2 * CELLS;
        let rigid = analyse(&minimised(spring_network(&prep, 2.0, 0.55).unwrap()));
        assert_eq!(rigid.counts.rigidity.count, n / 2 + 1, "seed {seed}");
        assert_eq!(rigid.counts.self_stress.count, 1);
        assert_eq!(rigid.hessian.zeros.count, 2);
        assert!(rigid.shear.unwrap().g > 1e-3);
        assert_eq!(rigid.self_stress_positive, Some(true));
        assert_eq!(rigid.second_order.verdict, Verdict::PrestressStable);
        assert_eq!(rigid.case, EnergeticCase::TwoB);

        let floppy = analyse(&minimised(spring_network(&prep, 2.0, 0.70).unwrap()));
        assert_eq!(floppy.counts.rigidity.count, n / 2, "seed {seed}");
        assert_eq!(floppy.counts.self_stress.count, 0);
        assert!(floppy.shear.unwrap().g.abs() < 1e-10, "G = {}", floppy.shear.unwrap().g);
        assert!(floppy.energy < 1e-20);
        assert_eq!(floppy.case, EnergeticCase::One);
    }
}

#[test]
fn vertex_models_rigid_and_floppy() {
    for seed in [2u64, 3, 4] {
        let prep = Preparation { cells: CELLS, seed, lloyd: 5, spv: None };
        let rigid = analyse(&minimised(vertex_model(&prep, 1.0, 1.0, 1.0, 3.6).unwrap()));
        assert_eq!(rigid.counts.rigidity.count, 2 * CELLS + 2, "seed {seed}");
        assert_eq!(rigid.counts.self_stress.count, 2);
        assert_eq!(rigid.hessian.zeros.count, 2);
        assert!(rigid.shear.unwrap().g > 1e-3);
        assert!(rigid.prestress.negative > 0);
        assert_eq!(rigid.case, EnergeticCase::TwoC);
        assert!(rigid.second_order.verdict.is_rigid());
        // The area self stress gives a vanishing form and is dropped.
        assert_eq!(rigid.second_order.n_forms.unwrap(), 1);

        // p0 = 4.1, not 4.0: a four-sided cell with A = 1 and P = 4 is a unit square, the
        // isoperimetric bound of quadrilaterals, where the area and perimeter gradients are
        // parallel and the cell adds a state of self stress of its own (seen at seed 3, whose
        // minimum has two such squares: N_s = 3). Above 4 a quadrilateral meets both targets
        // without that degeneracy.
        let floppy = analyse(&minimised(vertex_model(&prep, 1.0, 1.0, 1.0, 4.1).unwrap()));
        assert_eq!(floppy.counts.rigidity.count, 2 * CELLS + 1, "seed {seed}");
        assert_eq!(floppy.counts.self_stress.count, 1);
        // The one self stress is the area stress (1, 0, ..., 1, 0): equal on every area row.
        let s = &floppy.bases.as_ref().unwrap().self_stresses;
        let first = s[(0, 0)];
        for r in 0..CELLS {
            assert!((s[(r, 0)] - first).abs() < 1e-8, "area row {r}");
            assert!(s[(CELLS + r, 0)].abs() < 1e-8, "perimeter row {r}");
        }
        assert!(floppy.shear.unwrap().g.abs() < 1e-10);
    }
}

#[test]
fn vertex_model_without_area_terms_floppy() {
    for seed in 1..=3 {
        let prep = Preparation { cells: CELLS, seed, lloyd: 5, spv: None };
        let floppy = analyse(&minimised(vertex_model(&prep, 0.0, 1.0, 1.0, 4.0).unwrap()));
        assert_eq!(floppy.counts.rigidity.count, 3 * CELLS, "seed {seed}");
        assert_eq!(floppy.counts.self_stress.count, 0);
        assert!(floppy.shear.unwrap().g.abs() < 1e-10);
        assert_eq!(floppy.case, EnergeticCase::One);
    }
}

#[test]
fn vertex_model_without_area_terms_rigid() {
    for seed in 1..=2 {
        let prep = Preparation { cells: CELLS, seed, lloyd: 5, spv: None };
        let rigid = analyse(&minimised(vertex_model(&prep, 0.0, 1.0, 1.0, 3.5).unwrap()));
        assert_eq!(rigid.counts.self_stress.count, 1);
        assert_eq!(rigid.counts.rigidity.count, 3 * CELLS + 1);
        assert_eq!(rigid.prestress.negative, 0);
        assert_eq!(rigid.case, EnergeticCase::TwoB);
        assert!(rigid.shear.unwrap().g > 1e-3);
    }
}

#[test]
fn bad_vertex_models_are_named() {
    let base =
        vertex_model(&Preparation { cells: 16, seed: 1, lloyd: 2, spv: None }, 1.0, 1.0, 1.0, 3.8)
            .unwrap();
    // Reversed corner order: not counterclockwise.
    let mut c = base.clone();
    c.cells[3].reverse();
    let e = build_system(&c).unwrap_err().to_string();
    assert!(e.contains("cell 3 is not counterclockwise"), "{e}");
    // A wrong shift on one corner: the tiling does not close.
    let mut c = base.clone();
    c.cells[5][0].shift[0] += 1;
    let e = build_system(&c).unwrap_err().to_string();
    assert!(e.contains("cell 5") || e.contains("do not close") || e.contains("not simple"), "{e}");
    // A corner dropped: its vertex has degree 2.
    let mut c = base.clone();
    let v = c.cells[2].remove(0).v;
    let e = build_system(&c).unwrap_err().to_string();
    assert!(e.contains(&format!("vertex {v} has degree 2")) || e.contains("do not close"), "{e}");
    // Two corners swapped: a bow tie.
    let mut c = base.clone();
    c.cells[7].swap(0, 1);
    let e = build_system(&c).unwrap_err().to_string();
    assert!(e.contains("cell 7"), "{e}");
}

/// Above p0* some cells cannot reach their preferred perimeter at their area, leaving a
/// floppy (G = 0) tissue with E > 0. The report must flag it and say which constraints are stressed.
#[test]
fn locally_stressed_floppy_states_are_reported() {
    let cells = 100;
    // FIRE alone to 1e-12: in a stressed floppy state Newton's Hessian has ~200 zero modes and
    // converges slowly.
    let fire = MinimizeOptions { newton_steps: 0, ..Default::default() };
    let cfg = minimised_with(
        vertex_model(&Preparation { cells, seed: 2, lloyd: 5, spv: None }, 1.0, 1.0, 1.0, 3.9)
            .unwrap(),
        &fire,
    );
    let a = analyse(&cfg);
    assert!(a.shear.unwrap().g.abs() < 1e-10);
    assert!(a.energy > 1e-6);
    let stressed = rigidity_models::format::report::stressed_floppy(&a).expect("flagged");
    // Rows 0..cells are areas, cells..2 cells perimeters: one cell misses its perimeter.
    let perimeters: Vec<usize> =
        stressed.iter().copied().filter(|&r| r >= cells).map(|r| r - cells).collect();
    assert_eq!(perimeters.len(), 1, "{perimeters:?}");
    assert!(rigidity_models::format::report::flags(&a)
        .iter()
        .any(|f| f.contains("locally stressed floppy")));
}
