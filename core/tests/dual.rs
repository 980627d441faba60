//! Closure constraint sets over num-dual duals (`constraint::dual`): polygons of any size in one
//! family, and families over points.

use num_dual::{Dual2DVec64, Dual2SVec64, DualNum};
use rigidity_core::constraint::dual::{DynFnSet, FnSet};
use rigidity_core::system::fd::{check_constraints, FdOptions};
use rigidity_core::{ConstraintSet, System};

/// Twice the shoelace area of the polygon (x0, y0, x1, y1, ...), for any number type.
fn twice_area_dyn(q: &[Dual2DVec64]) -> Dual2DVec64 {
    let n = q.len() / 2;
    let mut s = Dual2DVec64::from_re(0.0);
    for k in 0..n {
        let (i, j) = (2 * k, 2 * ((k + 1) % n));
        s = s + &q[i] * &q[j + 1] - &q[j] * &q[i + 1];
    }
    s
}

/// Cells of 3, 4, 5 and 6 corners on one family: derivatives against finite differences,
/// and the 4-corner cell against the fixed-size closure set to rounding.
#[test]
fn polygons_of_any_size_in_one_family() {
    // Corners of a hexagon, a pentagon, a square and a triangle, sharing no points.
    let mut coords = Vec::new();
    let mut stencils = Vec::new();
    for (c, corners) in [6usize, 5, 4, 3].iter().enumerate() {
        let first = coords.len();
        for k in 0..*corners {
            let t = std::f64::consts::TAU * k as f64 / *corners as f64 + 0.1 * c as f64;
            coords.extend([3.0 * c as f64 + t.cos() * 1.1, t.sin() * (0.9 + 0.05 * k as f64)]);
        }
        stencils.push((first..coords.len()).collect::<Vec<_>>());
    }
    let square = stencils[2].clone();
    let cells = DynFnSet::new("area", stencils, |_a, q| twice_area_dyn(q) * 0.5 - 1.0);
    assert_eq!((cells.len(), cells.max_stencil(), cells.stencil(3).len()), (4, 12, 6));
    let fixed: [usize; 8] = square.clone().try_into().unwrap();
    let four = FnSet::new("area4", vec![fixed], |_a, q: [Dual2SVec64<8>; 8]| {
        let mut s = Dual2SVec64::<8>::from_re(0.0);
        for k in 0..4 {
            let (i, j) = (2 * k, 2 * ((k + 1) % 4));
            s += q[i] * q[j + 1] - q[j] * q[i + 1];
        }
        s * 0.5 - 1.0
    });
    let system = System::builder(coords.clone(), 2)
        .constraints(cells)
        .constraints(four)
        .trivial_motions(Vec::new())
        .build()
        .unwrap();
    let fd = check_constraints(&system, &FdOptions::default()).unwrap();
    assert!(fd.checked == 5 && fd.worst_error() < 1e-7, "{fd}");
    let ev = system.evaluate(rigidity_core::Order::Hessian).unwrap();
    // Row 2 (the square in the dynamic family) and row 4 (the same square, fixed size).
    assert!((ev.values()[2] - ev.values()[4]).abs() < 1e-15);
    let (g2, g4) = (ev.local_gradient(2), ev.local_gradient(4));
    assert!(g2.iter().zip(g4).all(|(a, b)| (a - b).abs() < 1e-15));
    let (h2, h4) = (ev.local_hessian(2), ev.local_hessian(4));
    assert_eq!(h2.len(), 64);
    assert!(h2.iter().zip(h4).all(|(a, b)| (a - b).abs() < 1e-15));
    // The exact area of the regular-ish hexagon: twice the area is the shoelace sum.
    let hex = &coords[..12];
    let shoelace: f64 = (0..6)
        .map(|k| hex[2 * k] * hex[(2 * k + 3) % 12] - hex[(2 * k + 2) % 12] * hex[2 * k + 1])
        .sum();
    assert!((ev.values()[0] - (0.5 * shoelace - 1.0)).abs() < 1e-14);
}

#[test]
fn families_over_points_read_the_points_coordinates() {
    let bar = |_a: usize, q: [Dual2SVec64<6>; 6]| {
        let d: Vec<_> = (0..3).map(|k| q[3 + k] - q[k]).collect();
        (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() - 1.0
    };
    let bars = FnSet::over_points("bar", 3, vec![[2, 0], [1, 3]], bar).unwrap();
    assert_eq!(bars.stencil(0), [6, 7, 8, 0, 1, 2]);
    assert_eq!(bars.stencil(1), [3, 4, 5, 9, 10, 11]);
    // Two points of 2 coordinates are 4 values, not the closure's 6.
    let e = FnSet::over_points("bar", 2, vec![[0, 1]], bar).err().unwrap().to_string();
    assert!(e.contains("2 points of 2 coordinates are 4 values, and the closure reads 6"), "{e}");
    let cells = DynFnSet::over_points("area", 2, vec![vec![0, 1, 2], vec![3, 1, 0, 4]], |_a, q| {
        twice_area_dyn(q)
    });
    assert_eq!(cells.stencil(0), [0, 1, 2, 3, 4, 5]);
    assert_eq!(cells.stencil(1), [6, 7, 2, 3, 0, 1, 8, 9]);
}
