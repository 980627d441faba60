//! Test fixtures: small periodic spring networks with explicit image shifts.
#![allow(dead_code)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rigidity_core::spring::{LeesEdwards, Spring};

/// A jittered n x n square lattice in a periodic box of side n * spacing, with horizontal,
/// vertical and one diagonal bond per site; bonds across the boundary carry image shifts.
pub struct Lattice {
    pub coords: Vec<f64>,
    pub springs: Vec<Spring>,
    pub lx: f64,
    pub ly: f64,
}

pub fn lattice(n: usize, jitter: f64, rest_length: f64, seed: u64) -> Lattice {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let spacing = 1.0;
    let (lx, ly) = (n as f64 * spacing, n as f64 * spacing);
    let mut coords = Vec::with_capacity(2 * n * n);
    for iy in 0..n {
        for ix in 0..n {
            coords.push(ix as f64 * spacing + jitter * rng.random_range(-1.0..1.0));
            coords.push(iy as f64 * spacing + jitter * rng.random_range(-1.0..1.0));
        }
    }
    let id = |ix: usize, iy: usize| iy * n + ix;
    let mut springs = Vec::new();
    for iy in 0..n {
        for ix in 0..n {
            for (dx, dy) in [(1usize, 0usize), (0, 1), (1, 1)] {
                let (jx, jy) = (ix + dx, iy + dy);
                let shift = [(jx / n) as i32, (jy / n) as i32];
                let l0 = rest_length * rng.random_range(0.9..1.1);
                springs.push(Spring { i: id(ix, iy), j: id(jx % n, jy % n), shift, rest_length: l0 });
            }
        }
    }
    Lattice { coords, springs, lx, ly }
}

/// Global variable indices of gamma and dilation for a system with `n_coords` coordinates.
pub fn lees_edwards(l: &Lattice) -> LeesEdwards {
    let n_coords = l.coords.len();
    LeesEdwards { lx: l.lx, ly: l.ly, gamma_var: n_coords, dilation_var: n_coords + 1 }
}

/// Relative difference of two numbers against a scale.
pub fn rel(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / scale.max(f64::MIN_POSITIVE)
}
