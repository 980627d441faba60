//! Unminimised starting configurations from periodic Voronoi tessellations.

pub mod voronoi;

use serde_json::{json, Map, Value};

use crate::error::ModelError;
use crate::format::config::{Configuration, Kind, PeriodicBox};
use crate::generate::voronoi::{random_tessellation, Tessellation};

/// How a tessellation was prepared; recorded in every configuration made from it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Preparation {
    /// Number of cells.
    pub cells: usize,
    /// Seed of the random points.
    pub seed: u64,
    /// Lloyd steps.
    pub lloyd: usize,
}

/// The documented default number of Lloyd steps.
pub const DEFAULT_LLOYD: usize = 5;

fn metadata(prep: &Preparation) -> Map<String, Value> {
    let mut m = Map::new();
    m.insert(
        "preparation".into(),
        json!({ "generator": "periodic Voronoi tessellation", "cells": prep.cells, "seed": prep.seed, "lloyd_steps": prep.lloyd }),
    );
    m
}

fn tessellation(prep: &Preparation) -> Result<Tessellation, ModelError> {
    if prep.cells < 4 {
        return Err(ModelError::Invalid(format!("--cells must be at least 4, got {}", prep.cells)));
    }
    check_memory(prep.cells, GENERATE_BYTES_PER_CELL, "generate")?;
    random_tessellation(prep.cells, prep.seed, prep.lloyd)
}

/// Bytes per cell that generating a network takes at most (0.74 GB for the 5 x 10^5 cells of a
/// 10^6-vertex network, docs/benchmarks.md).
pub const GENERATE_BYTES_PER_CELL: f64 = 2e3;

/// Bytes per cell that generating, minimising and analysing a network take at most (7.6 GB for
/// 5 x 10^5 cells).
pub const PIPELINE_BYTES_PER_CELL: f64 = 16e3;

/// Refuse a size whose work (`bytes_per_cell` each, for `what`) would not fit in this machine's
/// memory (Linux: `MemTotal` of `/proc/meminfo`; elsewhere nothing is checked), before any
/// allocation.
pub fn check_memory(cells: usize, bytes_per_cell: f64, what: &str) -> Result<(), ModelError> {
    let Some(total) = rigidity_core::analysis::method::machine_memory() else { return Ok(()) };
    let need = bytes_per_cell * cells as f64;
    if need > total {
        return Err(ModelError::Invalid(format!(
            "{cells} cells would need about {:.0} GB to {what}; this machine has {:.0} GB",
            need / 1e9,
            total / 1e9
        )));
    }
    Ok(())
}

/// A model parameter `name` must be a finite number that is not negative (`what` it is).
fn non_negative(name: &str, x: f64, what: &str) -> Result<f64, ModelError> {
    if !(x.is_finite() && x >= 0.0) {
        return Err(ModelError::Invalid(format!(
            "{name} must be a finite number, not negative ({what}), got {x}"
        )));
    }
    Ok(x)
}

/// A spring network on the Voronoi edges (2 N_cell vertices, 3 N_cell springs), unminimised.
pub fn spring_network(prep: &Preparation, k_l: f64, l0: f64) -> Result<Configuration, ModelError> {
    non_negative("l0", l0, "a rest length")?;
    non_negative("k_l", k_l, "a stiffness")?;
    let t = tessellation(prep)?;
    let mut params = Map::new();
    params.insert("k_l".into(), json!(k_l));
    params.insert("l0".into(), json!(l0));
    Ok(Configuration {
        kind: Kind::Spring,
        periodic_box: Some(PeriodicBox { lx: t.side, ly: t.side, gamma: 0.0 }),
        dim: 2,
        positions: t.vertices,
        params,
        edges: t.edges,
        cells: Vec::new(),
        radii: Vec::new(),
        pinned: Vec::new(),
        model: None,
        metadata: metadata(prep),
    })
}

/// A vertex model on the Voronoi cells, unminimised.
pub fn vertex_model(
    prep: &Preparation,
    k_a: f64,
    k_p: f64,
    a0: f64,
    p0: f64,
) -> Result<Configuration, ModelError> {
    non_negative("p0", p0, "a perimeter")?;
    non_negative("a0", a0, "an area")?;
    non_negative("k_a", k_a, "a stiffness")?;
    non_negative("k_p", k_p, "a stiffness")?;
    let t = tessellation(prep)?;
    let mut params = Map::new();
    for (k, v) in [("k_a", k_a), ("k_p", k_p), ("a0", a0), ("p0", p0)] {
        params.insert(k.into(), json!(v));
    }
    Ok(Configuration {
        kind: Kind::Vertex,
        periodic_box: Some(PeriodicBox { lx: t.side, ly: t.side, gamma: 0.0 }),
        dim: 2,
        positions: t.vertices,
        params,
        edges: Vec::new(),
        cells: t.cells,
        radii: Vec::new(),
        pinned: Vec::new(),
        model: None,
        metadata: metadata(prep),
    })
}
