//! Unminimised starting configurations from periodic Voronoi tessellations.

use serde_json::{json, Map, Value};

use crate::config::{Configuration, Kind, PeriodicBox};
use crate::error::ModelError;
use crate::voronoi::{random_tessellation, Tessellation};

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
    random_tessellation(prep.cells, prep.seed, prep.lloyd)
}

/// A spring network on the Voronoi edges (2 N_cell vertices, 3 N_cell springs), unminimised.
pub fn spring_network(prep: &Preparation, k_l: f64, l0: f64) -> Result<Configuration, ModelError> {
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
        metadata: metadata(prep),
    })
}
