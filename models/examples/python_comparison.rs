//! This side of the comparison with the Python tools (`bench/python/compare.sh` runs it): one
//! spring-network sample of the paper's size (N_cell = 500, 1000 vertices, 1500 springs, l0 = 0.60,
//! k_l = 2), timed stage by stage, and its inputs written as NPY for the Python side:
//!
//! * `start.npy` (the Voronoi start, 1000 x 2), `positions.npy` (minimised), `edges.npy`
//!   (1500 x 4: i, j, sx, sy), `box.npy` (lx, ly, gamma, k_l, l0), `hessian.npy` (2000 x 2000);
//! * on stdout, one JSON object of timings in seconds: the sample's generation, minimisation,
//!   dense analysis (the paper's method: every eigenvalue of H, R^T R, R R^T and P) and sparse
//!   analysis (the same N0, N_s, G, energetic case and second-order verdict, with the lowest 20
//!   eigenvalues of H and P instead of the whole spectra; the example stops if the two disagree);
//!   the dense eigh of H (with vectors; rigidity_core::linalg::eigen::eigh); the assembled Hessian by the hand-written, DSL and
//!   num-dual springs.
//!
//! `cargo run --release -p rigidity-models --example python_comparison -- OUTDIR`

use std::path::PathBuf;
use std::time::Instant;

use rigidity_core::analysis::{analyze, AnalysisOptions, Method};
use rigidity_core::constraint::dual::DualSet;
use rigidity_core::constraint::spring::{
    dsl_spring_set, DualSpring, HandSpringSet, LeesEdwards, Spring,
};
use rigidity_core::constraint::{ConstraintSet, Order};
use rigidity_core::System;
use rigidity_models::build_system;
use rigidity_models::format::npy::write_npy;
use rigidity_models::generate::{spring_network, Preparation, DEFAULT_LLOYD};
use rigidity_models::model::minimize::{minimize, MinimizeOptions};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn time(repeats: usize, mut f: impl FnMut()) -> f64 {
    median(
        (0..repeats)
            .map(|_| {
                let t = Instant::now();
                f();
                t.elapsed().as_secs_f64()
            })
            .collect(),
    )
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // As the `rigidity` command does: nearly singular factorisations and eigendecompositions run
    // several times faster without subnormal numbers.
    rigidity_core::linalg::subnormal::flush_subnormals_to_zero();
    rigidity_core::linalg::parallelism::use_deterministic_parallelism();
    let dir = PathBuf::from(std::env::args().nth(1).ok_or("usage: python_comparison OUTDIR")?);
    std::fs::create_dir_all(&dir)?;
    let (k_l, l0) = (2.0, 0.60);

    let t = Instant::now();
    let mut cfg = spring_network(
        &Preparation { cells: 500, seed: 1, lloyd: DEFAULT_LLOYD, spv: None },
        k_l,
        l0,
    )?;
    let generate = t.elapsed().as_secs_f64();
    let start = cfg.positions.clone();
    let mut model = build_system(&cfg)?;
    let t = Instant::now();
    let report = minimize(&mut model.system, &MinimizeOptions::default())?;
    let minimise = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let opts = AnalysisOptions { method: Method::Dense, ..Default::default() };
    let a = analyze(&mut model.system, &opts)?;
    let analyse = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let sparse_opts = AnalysisOptions { method: Method::Sparse, lowest: 20, ..Default::default() };
    let sp = analyze(&mut model.system, &sparse_opts)?;
    let analyse_sparse = t.elapsed().as_secs_f64();
    let (g_dense, g_sparse) =
        (a.shear.map(|s| s.g).unwrap_or(f64::NAN), sp.shear.map(|s| s.g).unwrap_or(f64::NAN));
    if sp.counts.numbers() != a.counts.numbers()
        || !((g_dense - g_sparse).abs() <= 1e-8 * g_dense.abs())
        || sp.second_order.verdict != a.second_order.verdict
    {
        return Err(format!(
            "the sparse and dense analyses disagree: N_s {} / {}, N0 {} / {}, G {g_sparse} / {g_dense}, verdict {:?} / {:?}",
            sp.counts.self_stress.count,
            a.counts.self_stress.count,
            sp.counts.rigidity.count,
            a.counts.rigidity.count,
            sp.second_order.verdict,
            a.second_order.verdict
        )
        .into());
    }
    cfg.positions = model.system.coordinates().to_vec();

    let n = cfg.n_points();
    let bx = cfg.periodic_box.ok_or("a spring network has a box")?;
    write_npy(&dir.join("start.npy"), &[n, 2], &start)?;
    write_npy(&dir.join("positions.npy"), &[n, 2], &cfg.positions)?;
    let edges: Vec<f64> = cfg
        .edges
        .iter()
        .flat_map(|e| [e.i as f64, e.j as f64, e.shift[0] as f64, e.shift[1] as f64])
        .collect();
    write_npy(&dir.join("edges.npy"), &[cfg.edges.len(), 4], &edges)?;
    write_npy(&dir.join("box.npy"), &[5], &[bx.lx, bx.ly, bx.gamma, k_l, l0])?;
    let h = model.system.assemble()?.hessian.to_dense();
    let nd = h.nrows();
    let rows: Vec<f64> =
        (0..nd).flat_map(|i| (0..nd).map(move |j| (i, j))).map(|(i, j)| h[(i, j)]).collect();
    write_npy(&dir.join("hessian.npy"), &[nd, nd], &rows)?;

    let eigh = time(3, || {
        rigidity_core::linalg::eigen::eigh(h.as_ref(), true, "H").expect("eigh");
    });

    // The same springs through each back-end, assembled at the minimised configuration.
    let springs: Vec<Spring> = cfg
        .edges
        .iter()
        .map(|e| Spring { i: e.i, j: e.j, shift: e.shift, rest_length: l0 })
        .collect();
    let le =
        LeesEdwards { lx: bx.lx, ly: bx.ly, lz: None, gamma_var: 2 * n, dilation_var: 2 * n + 1 };
    let assemble = |set: Box<dyn ConstraintSet>| -> Result<f64, Box<dyn std::error::Error>> {
        let mut b = System::builder(cfg.positions.clone(), 2);
        assert_eq!(b.periodic_box(bx), le);
        let system = b.boxed_constraints(set).build()?;
        Ok(time(21, || {
            let ev = system.evaluate(Order::Hessian).expect("evaluate");
            std::hint::black_box(ev.assemble());
        }))
    };
    let hand = assemble(Box::new(HandSpringSet::new(springs.clone(), le, k_l)))?;
    let dsl = assemble(Box::new(dsl_spring_set(&springs, le, k_l)))?;
    let dual = assemble(Box::new(DualSet::new(DualSpring::new(springs.clone(), le, k_l))))?;

    let out = serde_json::json!({
        "n_dof": nd,
        "n_springs": springs.len(),
        "sample": { "generate": generate, "minimise": minimise, "analyse": analyse, "analyse_sparse": analyse_sparse, "fire_steps": report.fire_steps, "newton_steps": report.newton_steps, "max_force": report.max_force, "shear_modulus": a.shear.map(|s| s.g) },
        "eigh_with_vectors": eigh,
        "hessian_assembly": { "hand-written": hand, "DSL": dsl, "num-dual": dual },
    });
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}
