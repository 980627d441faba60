//! A new model in a few lines: a triangle of bars written as a closure over num-dual's duals,
//! its matrices assembled and its derivatives checked against finite differences.

use num_dual::{Dual2SVec64, DualNum};
use rigidity_core::{dual::FnSet, fd, System};

fn main() -> Result<(), rigidity_core::RigidityError> {
    // f = |x_j - x_i| - 1 for the three sides; point p sits at coords[2p], coords[2p + 1].
    let bar = |_a: usize, [xi, yi, xj, yj]: [Dual2SVec64<4>; 4]| {
        let (dx, dy) = (xj - xi, yj - yi);
        (dx * dx + dy * dy).sqrt() - 1.0
    };
    let bars = FnSet::new("bar", vec![[0, 1, 2, 3], [2, 3, 4, 5], [4, 5, 0, 1]], bar);
    let system = System::builder(vec![0.0, 0.0, 1.0, 0.0, 0.5, 0.9], 2).constraints(bars).build()?;

    let asm = system.assemble()?;
    println!("E = {:.6}, residuals f = {:?}", asm.energy, asm.residuals);
    println!("R ({} x {}):\n{:?}", asm.rigidity.nrows(), asm.rigidity.ncols(), asm.rigidity.to_dense());
    println!("largest |H - (Gram + P)| = {:e}", {
        let (h, g, p) = (asm.hessian.to_dense(), asm.gram.to_dense(), asm.prestress.to_dense());
        let d = &h - &(&g + &p);
        (0..6).flat_map(|i| (0..6).map(move |j| (i, j))).fold(0.0f64, |m, (i, j)| m.max(d[(i, j)].abs()))
    });

    let report = fd::check_constraints(&system, &Default::default())?;
    print!("finite differences: {report}");
    assert!(report.worst_error() < 1e-7);
    Ok(())
}
