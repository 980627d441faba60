//! Test fixtures: small periodic spring networks with explicit image shifts.
#![allow(dead_code)]

use rigidity_core::constraint::spring::{triangulated_lattice, LeesEdwards, Spring};

/// A jittered periodic lattice (see [`triangulated_lattice`]).
pub struct Lattice {
    pub coords: Vec<f64>,
    pub springs: Vec<Spring>,
    pub lx: f64,
    pub ly: f64,
}

pub fn lattice(n: usize, jitter: f64, rest_length: f64, seed: u64) -> Lattice {
    let (coords, springs, side) = triangulated_lattice(n, jitter, rest_length, seed);
    Lattice { coords, springs, lx: side, ly: side }
}

/// Global variable indices of gamma and dilation for a system with `n_coords` coordinates.
pub fn lees_edwards(l: &Lattice) -> LeesEdwards {
    let n_coords = l.coords.len();
    LeesEdwards { lx: l.lx, ly: l.ly, lz: None, gamma_var: n_coords, dilation_var: n_coords + 1 }
}

/// Relative difference of two numbers against a scale.
pub fn rel(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / scale.max(f64::MIN_POSITIVE)
}
