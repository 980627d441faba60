//! Zero modes and self stresses from the smaller Gram matrix: the null space on the larger side is
//! the complement of the image of the smaller side's eigenvectors. Checked on both shapes of R
//! against what holds exactly: R Z = 0, R^T S = 0, orthonormal columns, and the counts of generic
//! frameworks (Laman: a generic complete graph on n points in the plane has rank 2n - 3).

use num_dual::DualNum;
use rigidity_core::analysis::modes::modes;
use rigidity_core::constraint::dual::FnSet;
use rigidity_core::faer::Mat;
use rigidity_core::random::SplitMix64;
use rigidity_core::system::motions::euclidean_motions;
use rigidity_core::System;

/// Bars f = |x_j - x_i| - 1 on `edges` between the points `coords` in the plane.
fn framework(coords: Vec<f64>, edges: &[(usize, usize)]) -> System {
    let stencils: Vec<[usize; 4]> =
        edges.iter().map(|&(i, j)| [2 * i, 2 * i + 1, 2 * j, 2 * j + 1]).collect();
    let bars = FnSet::new("bar", stencils, |_a, [xi, yi, xj, yj]| {
        let (dx, dy) = (xj - xi, yj - yi);
        (dx * dx + dy * dy).sqrt() - 1.0
    });
    let motions = euclidean_motions(&coords, 2, &vec![false; coords.len()]).unwrap();
    System::builder(coords, 2).constraints(bars).trivial_motions(motions).build().unwrap()
}

fn random_points(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = SplitMix64::new(seed);
    (0..2 * n).map(|_| rng.uniform()).collect()
}

fn complete_graph(n: usize) -> Vec<(usize, usize)> {
    (0..n).flat_map(|i| (i + 1..n).map(move |j| (i, j))).collect()
}

/// Largest entry of |A|.
fn max_abs(a: &Mat<f64>) -> f64 {
    (0..a.nrows())
        .flat_map(|i| (0..a.ncols()).map(move |j| (i, j)))
        .fold(0.0f64, |m, (i, j)| m.max(a[(i, j)].abs()))
}

/// Largest entry of |Q^T Q - I|.
fn orthonormality_error(q: &Mat<f64>) -> f64 {
    let g = q.transpose() * q;
    max_abs(&(g - Mat::<f64>::identity(q.ncols(), q.ncols())))
}

#[test]
fn more_bars_than_dofs_self_stresses_are_the_complement_of_the_range() {
    // K_12: 24 dofs, 66 bars, rank 21: N0 = 3 (the Euclidean motions), N_s = 66 - 21 = 45.
    let sys = framework(random_points(12, 3), &complete_graph(12));
    let asm = sys.assemble().unwrap();
    let (c, m, gram) = modes(&asm, sys.trivial_motions(), 1e-10, 1e3, |_, _| true).unwrap();
    assert_eq!((c.rigidity.count, c.self_stress.count, c.trivial), (3, 45, 3));
    assert_eq!(gram.len(), 24);
    assert!(c.maxwell_calladine());
    assert_eq!(m.nontrivial.ncols(), 0);
    let s = &m.self_stresses;
    assert_eq!((s.nrows(), s.ncols()), (66, 45));
    assert!(orthonormality_error(s) < 1e-12, "{}", orthonormality_error(s));
    // R^T S = 0: every column is an equilibrium of bar tensions.
    let r = asm.rigidity.to_dense();
    let rts = r.transpose() * s;
    assert!(max_abs(&rts) < 1e-12, "{}", max_abs(&rts));
}

#[test]
fn the_self_stress_basis_is_formed_only_when_asked_for() {
    let sys = framework(random_points(8, 5), &complete_graph(8));
    let asm = sys.assemble().unwrap();
    let (c, m, _) = modes(&asm, sys.trivial_motions(), 1e-10, 1e3, |_, _| false).unwrap();
    assert_eq!((c.self_stress.count, m.self_stresses.ncols()), (28 - 13, 0));
}

#[test]
fn fewer_bars_than_dofs_zero_modes_are_the_complement_of_the_row_space() {
    // A path of 10 points: 20 dofs, 9 bars, rank 9: N0 = 11 (3 trivial, 8 hinges), N_s = 0.
    let edges: Vec<(usize, usize)> = (0..9).map(|i| (i, i + 1)).collect();
    let sys = framework(random_points(10, 7), &edges);
    let asm = sys.assemble().unwrap();
    let (c, m, gram) = modes(&asm, sys.trivial_motions(), 1e-10, 1e3, |_, _| true).unwrap();
    assert_eq!((c.rigidity.count, c.self_stress.count, c.trivial), (11, 0, 3));
    assert_eq!(gram.len(), 20);
    assert!(gram.iter().filter(|l| **l == 0.0).count() >= 11);
    let z = &m.zero_modes;
    assert_eq!((z.nrows(), z.ncols()), (20, 11));
    assert!(orthonormality_error(z) < 1e-12);
    let rz = asm.rigidity.to_dense() * z;
    assert!(max_abs(&rz) < 1e-12, "{}", max_abs(&rz));
    assert_eq!(m.nontrivial.ncols(), 8);
    // The nontrivial modes are orthogonal to the trivial motions.
    let tz = m.trivial_basis.transpose() * &m.nontrivial;
    assert!(max_abs(&tz) < 1e-10, "{}", max_abs(&tz));
}

#[test]
fn a_stressed_framework_with_fewer_bars_than_dofs_has_its_stress() {
    // Two triangles sharing an edge, plus a floppy pendant bar: a generic braced quadrilateral
    // with one extra bar closing it (K_4: 6 bars on 4 points, 1 stress) and a pendant point
    // (2 more dofs, 1 bar): 10 dofs, 7 bars, N0 = 3 + 1, N_s = 1.
    let mut edges = complete_graph(4);
    edges.push((3, 4));
    let sys = framework(random_points(5, 11), &edges);
    let asm = sys.assemble().unwrap();
    let (c, m, _) = modes(&asm, sys.trivial_motions(), 1e-10, 1e3, |_, _| true).unwrap();
    assert_eq!((c.rigidity.count, c.self_stress.count), (4, 1));
    let s = &m.self_stresses;
    // The stress lives on K_4 and not on the pendant bar.
    assert!(s[(6, 0)].abs() < 1e-12);
    let rts = asm.rigidity.to_dense().transpose() * s;
    assert!(max_abs(&rts) < 1e-12);
}
