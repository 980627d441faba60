//! Newton's method at a saddle: a point held between two pinned points by springs compressed to
//! two thirds of their rest length. On the line between the pins the energy has a saddle (the
//! gradient across the line is exactly zero there); the minima are the two buckled positions
//! y = +-sqrt(l0^2 - 1), where both springs are at rest. The damped step alone, which follows the
//! gradient, slides into the saddle; the curvature step leaves it.

use num_dual::DualNum;
use rigidity_core::dual::FnSet;
use rigidity_core::newton::{Newton, NewtonOptions, NewtonStatus};
use rigidity_core::System;

const L0: f64 = 1.5;

/// Pins at (-1, 0) and (1, 0), the free point at (x, 0).
fn buckling(x: f64) -> System {
    let springs = FnSet::new("spring", vec![[0, 1, 2, 3], [4, 5, 2, 3]], |_a, [xi, yi, xj, yj]| {
        let (dx, dy) = (xj - xi, yj - yi);
        (dx * dx + dy * dy).sqrt() - L0
    });
    System::builder(vec![-1.0, 0.0, x, 0.0, 1.0, 0.0], 2)
        .pin_point(0)
        .unwrap()
        .pin_point(2)
        .unwrap()
        .constraints(springs)
        .build()
        .unwrap()
}

fn run(negative_curvature: bool, dense_limit: usize) -> (Newton, Vec<f64>) {
    let mut sys = buckling(0.3);
    let opts = NewtonOptions { force_tol: 1e-13, negative_curvature, dense_limit, ..Default::default() };
    let mut newton = Newton::new(&sys, opts).unwrap();
    newton.run(&mut sys, 200).unwrap();
    (newton, sys.dofs())
}

#[test]
fn damped_step_alone_stops_at_the_saddle() {
    for dense_limit in [800, 0] {
        let (newton, x) = run(false, dense_limit);
        // The saddle: x = 0, y = 0, both springs compressed by 1/2, E = 2 (1/2)^2 / 2.
        assert_eq!(x[1], 0.0, "nothing moves the point off the line (dense limit {dense_limit})");
        assert!(x[0].abs() < 1e-12, "{x:?}");
        assert!((newton.energy - 0.25).abs() < 1e-12, "{}", newton.energy);
    }
}

#[test]
fn curvature_step_leaves_the_saddle_for_the_buckled_minimum() {
    let buckled = (L0 * L0 - 1.0).sqrt();
    for dense_limit in [800, 0] {
        let (newton, x) = run(true, dense_limit);
        assert_eq!(newton.status, NewtonStatus::Converged, "dense limit {dense_limit}: {newton:?}");
        assert!(x[0].abs() < 1e-12 && (x[1].abs() - buckled).abs() < 1e-12, "dense limit {dense_limit}: {x:?}");
        assert!(newton.energy < 1e-24, "{}", newton.energy);
        assert!(newton.iterations < 60, "{} steps", newton.iterations);
    }
}
