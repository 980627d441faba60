//! The witness's localisation (participation ratio, points holding half the weight) against its
//! exact values on modes whose spread is known: one point, every point evenly, two points.

use crate::common;

use rigidity_core::analysis::Localisation;
use rigidity_core::constraint::spring::HandSpringSet;
use rigidity_core::system::PeriodicBox;
use rigidity_core::System;

fn lattice_system() -> System {
    let l = common::lattice(4, 0.1, 1.0, 3);
    let mut b = System::builder(l.coords.clone(), 2);
    let le = b.periodic_box(PeriodicBox { lx: l.lx, ly: l.ly, gamma: 0.0, lz: None });
    b.constraints(HandSpringSet::new(l.springs.clone(), le, 2.0)).build().unwrap()
}

#[test]
fn the_participation_ratio_is_one_over_n_on_one_point_and_one_when_even() {
    let sys = lattice_system();
    let (n, d) = (sys.n_points(), sys.n_dof());
    let mut one = vec![0.0; d];
    one[7] = 3.0;
    let l = Localisation::of(&sys, &one).unwrap();
    assert!((l.participation_ratio - 1.0 / n as f64).abs() < 1e-15);
    assert_eq!(l.points_holding_half, 1);
    let even: Vec<f64> = (0..d).map(|k| if k % 2 == 0 { 0.6 } else { -0.8 }).collect();
    let l = Localisation::of(&sys, &even).unwrap();
    assert!((l.participation_ratio - 1.0).abs() < 1e-14);
    assert_eq!(l.points_holding_half, n.div_ceil(2));
    // Two points, weights 1 and 3: PR = 16 / (n 10); the heavier holds half.
    let mut two = vec![0.0; d];
    (two[0], two[3]) = (1.0, 3f64.sqrt());
    let l = Localisation::of(&sys, &two).unwrap();
    assert!((l.participation_ratio - 16.0 / (10.0 * n as f64)).abs() < 1e-15);
    assert_eq!(l.points_holding_half, 1);
}
