//! A new model as a closure over num-dual's dual numbers: a triangle of bars, its matrices
//! assembled, its derivatives checked against finite differences, and the analysis's verdict.
//! The README shows this file's code.

use num_dual::{Dual2SVec64, DualNum};
use rigidity_core::analysis::{analyze, AnalysisOptions};
use rigidity_core::constraint::dual::FnSet;
use rigidity_core::system::fd;
use rigidity_core::System;

fn main() -> Result<(), rigidity_core::RigidityError> {
    // Bars f = |x_j - x_i| - 1 on a unit triangle's sides; point p at coords[2p], coords[2p + 1].
    let coords = vec![0.0, 0.0, 1.0, 0.0, 0.5, 0.75f64.sqrt()];
    let bar = |_a: usize, [xi, yi, xj, yj]: [Dual2SVec64<4>; 4]| {
        let (dx, dy) = (xj - xi, yj - yi);
        (dx * dx + dy * dy).sqrt() - 1.0
    };
    // Each bar by its two points (2 coordinates each): [0, 1] reads coords 0..4.
    let bars = FnSet::over_points("bar", 2, vec![[0, 1], [1, 2], [2, 0]], bar)?;
    // The trivial motions (2 translations, 1 rotation) are inferred from the free boundary.
    let mut system = System::builder(coords, 2).constraints(bars).build()?;

    let asm = system.assemble()?; // R, R^T R, P and H as faer sparse matrices
    println!("R is {} x {}, E = {:.1e}", asm.rigidity.nrows(), asm.rigidity.ncols(), asm.energy);
    let fd = fd::check_constraints(&system, &Default::default())?; // against finite differences
    assert!(fd.worst_error() < 1e-7, "{fd}");

    let a = analyze(&mut system, &AnalysisOptions::default())?;
    let verdict = a.second_order.verdict.as_str();
    let (n0, ns) = (a.counts.rigidity.count, a.counts.self_stress.count);
    println!("N0 = {n0}, N_s = {ns}, {verdict}, case {}", a.case.as_str());
    assert_eq!((n0, ns, verdict), (3, 0, "first-order-rigid"));
    Ok(())
}
