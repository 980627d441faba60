//! The benches' test system: a disordered, stretched triangular spring network of n x n points
//! (2 n^2 dofs) in a periodic square box, with shear and dilation parameters.

use rigidity_core::constraint::spring::{triangulated_lattice, HandSpringSet, LeesEdwards};
use rigidity_core::System;

pub fn network(n: usize) -> System {
    let (coords, springs, side) = triangulated_lattice(n, 0.2, 0.9, 1);
    let le = LeesEdwards::square(side, coords.len());
    System::builder(coords, 2)
        .parameter("gamma", 0.0)
        .parameter("dilation", 0.0)
        .constraints(HandSpringSet::new(springs, le, 2.0))
        .build()
        .unwrap()
}
