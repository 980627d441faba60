//! A new model in the constraint language: a braced square of bars, from the constraint to the
//! analysis's verdict, with its derivatives checked against finite differences. The README shows
//! this file's code.

use rigidity_core::analysis::{analyze, AnalysisOptions};
use rigidity_core::constraint::dsl::KernelSet;
use rigidity_core::{constraint, System};

/// A bar of length l: f = |x_j - x_i| - l.
#[constraint]
pub fn bar(xi: Point, xj: Point, #[param] l: f64) -> f64 {
    norm(xj - xi) - l
}

fn main() -> Result<(), rigidity_core::RigidityError> {
    // A braced unit square: four sides and two diagonals; point p at coords[2p], coords[2p + 1].
    let coords = vec![0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0];
    let mut bars = KernelSet::<Bar>::new();
    for (i, j) in [(0, 1), (1, 2), (2, 3), (3, 0), (0, 2), (1, 3)] {
        let l = if (i + j) % 2 == 0 { 2f64.sqrt() } else { 1.0 };
        bars.push_points(&[i, j], BarParams { l })?; // points i and j (their 2D coordinates)
    }
    // The trivial motions (2 translations, 1 rotation) are inferred from the free boundary.
    let mut system = System::builder(coords, 2).constraints(bars).build()?;
    let a = analyze(&mut system, &AnalysisOptions::default())?;
    let verdict = a.second_order.verdict.as_str();
    let (n0, ns) = (a.counts.rigidity.count, a.counts.self_stress.count);
    println!("N0 = {n0}, N_s = {ns}, {verdict}, case {}", a.case.as_str());
    assert_eq!((n0, ns, verdict), (3, 1, "first-order-rigid"));

    let fd = rigidity_core::system::fd::check_constraints(&system, &Default::default())?;
    assert!(fd.worst_error() < 1e-7, "{fd}");
    Ok(())
}
