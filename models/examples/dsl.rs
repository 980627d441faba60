//! The README's DSL constraints, compiled, evaluated on a hexagon and checked against finite
//! differences.

use rigidity_core::dsl::KernelSet;
use rigidity_core::fd::{check_constraints, FdOptions};
use rigidity_core::{constraint, System};

/// A cell's area over corners known only at run time: a cyclic sum.
#[constraint]
pub fn area(p: Polygon, #[param] a0: f64) -> f64 {
    0.5 * sum(k, cross(p[k], p[k + 1])) - a0
}

/// The perimeter.
#[constraint]
pub fn perimeter(p: Polygon, #[param] p0: f64) -> f64 {
    sum(k, norm(p[k + 1] - p[k])) - p0
}

/// The shape index: an outer expression of two sums.
#[constraint]
pub fn shape_index(p: Polygon, #[param] s0: f64) -> f64 {
    sum(k, norm(p[k + 1] - p[k])) / sqrt(0.5 * sum(k, cross(p[k], p[k + 1]))) - s0
}

/// Soft disks: h = 1 - rho / (r_i + r_j), as f = sqrt(k) h.
#[constraint]
pub fn overlap(xi: Point, xj: Point, #[param] sigma: f64, #[param] c: f64) -> f64 {
    c * (1.0 - norm(xj - xi) / sigma)
}

fn main() -> Result<(), rigidity_core::RigidityError> {
    // A regular hexagon of unit side.
    let coords: Vec<f64> = (0..6).flat_map(|k| {
        let t = std::f64::consts::TAU * k as f64 / 6.0;
        [t.cos(), t.sin()]
    }).collect();
    let cell: Vec<usize> = (0..12).collect();
    let mut a = KernelSet::<Area>::new();
    a.push(&cell, AreaParams { a0: 0.0 })?;
    let mut p = KernelSet::<Perimeter>::new();
    p.push(&cell, PerimeterParams { p0: 0.0 })?;
    let mut s = KernelSet::<ShapeIndex>::new();
    s.push(&cell, ShapeIndexParams { s0: 0.0 })?;
    let mut o = KernelSet::<Overlap>::new();
    o.push(&[0, 1, 6, 7], OverlapParams { sigma: 2.5, c: 1.0 })?;
    let system = System::builder(coords, 2).constraints(a).constraints(p).constraints(s).constraints(o).build()?;
    let f = system.residuals()?;
    println!("area {:.6} (3 sqrt 3 / 2 = {:.6})", f[0], 1.5 * 3f64.sqrt());
    println!("perimeter {:.6}, shape index {:.6} (hexagon: {:.6})", f[1], f[2], 6.0 / (1.5 * 3f64.sqrt()).sqrt());
    println!("overlap of opposite corners with sigma 2.5: {:.6}", f[3]);
    let report = check_constraints(&system, &FdOptions::default())?;
    print!("finite differences: {report}");
    assert!(report.worst_error() < 1e-7);
    Ok(())
}
