//! Unminimised starting configurations from periodic Voronoi tessellations.

pub mod voronoi;

use std::ops::ControlFlow;

use serde_json::{json, Map, Value};

use crate::error::ModelError;
use crate::format::config::{Configuration, Kind, PeriodicBox};
use crate::generate::voronoi::{random_tessellation, tessellate, Tessellation};
use crate::memory::{check_memory, GENERATE_BYTES_PER_CELL};
use crate::model::voronoi::spv::{run_spv, SpvOptions};

/// How a tessellation was prepared; recorded in every configuration made from it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Preparation {
    /// Number of cells.
    pub cells: usize,
    /// Seed of the random points (and of the SPV directors).
    pub seed: u64,
    /// Lloyd steps.
    pub lloyd: usize,
    /// SPV steps after the Lloyd steps, the paper's preparation (its seed is `seed`).
    pub spv: Option<SpvOptions>,
}

/// The energy the SPV preparation moves the centres with: k_a = k_p = 1, a0 = 1 and this p0
/// (cellGPU's `examples/voronoi.cpp`).
pub const SPV_P0: f64 = 3.8;

/// The documented default number of Lloyd steps.
pub const DEFAULT_LLOYD: usize = 5;

/// The documented default number of SPV steps of `--prepare spv` (a time of 1 at dt = 0.01).
pub const DEFAULT_SPV_STEPS: usize = 100;

fn metadata(prep: &Preparation) -> Map<String, Value> {
    let mut p = json!({ "generator": "periodic Voronoi tessellation", "cells": prep.cells, "seed": prep.seed, "lloyd_steps": prep.lloyd });
    if let Some(s) = prep.spv {
        p["spv"] = json!({ "steps": s.steps, "v0": s.v0, "dr": s.dr, "dt": s.dt, "mu": s.mu, "p0": SPV_P0 });
    }
    let mut m = Map::new();
    m.insert("preparation".into(), p);
    m
}

fn tessellation(prep: &Preparation) -> Result<Tessellation, ModelError> {
    if prep.cells < 4 {
        return Err(ModelError::Invalid(format!("--cells must be at least 4, got {}", prep.cells)));
    }
    check_memory(prep.cells, GENERATE_BYTES_PER_CELL, "generate")?;
    let t = random_tessellation(prep.cells, prep.seed, prep.lloyd)?;
    let Some(spv) = prep.spv else { return Ok(t) };
    let mut params = Map::new();
    for (k, v) in [("k_a", 1.0), ("k_p", 1.0), ("a0", 1.0), ("p0", SPV_P0)] {
        params.insert(k.into(), json!(v));
    }
    let mut cfg = Configuration {
        kind: Kind::Voronoi,
        periodic_box: Some(PeriodicBox { lx: t.side, ly: t.side, gamma: 0.0, lz: None }),
        dim: 2,
        positions: t.points,
        params,
        edges: Vec::new(),
        cells: Vec::new(),
        radii: Vec::new(),
        pinned: Vec::new(),
        model: None,
        metadata: Map::new(),
    };
    run_spv(&mut cfg, &SpvOptions { seed: prep.seed, ..spv }, &mut |_| ControlFlow::Continue(()))?;
    tessellate(&cfg.positions, t.side)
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
        periodic_box: Some(PeriodicBox { lx: t.side, ly: t.side, gamma: 0.0, lz: None }),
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
    cell_model(Kind::Vertex, prep, [k_a, k_p, a0, p0])
}

/// A Voronoi model: the tessellation's points as the cell centres, unminimised (its cells are the
/// Voronoi cells of the centres).
pub fn voronoi_model(
    prep: &Preparation,
    k_a: f64,
    k_p: f64,
    a0: f64,
    p0: f64,
) -> Result<Configuration, ModelError> {
    cell_model(Kind::Voronoi, prep, [k_a, k_p, a0, p0])
}

/// A vertex or Voronoi model with the parameters (k_a, k_p, a0, p0).
fn cell_model(kind: Kind, prep: &Preparation, p: [f64; 4]) -> Result<Configuration, ModelError> {
    let [k_a, k_p, a0, p0] = p;
    non_negative("p0", p0, "a perimeter")?;
    non_negative("a0", a0, "an area")?;
    non_negative("k_a", k_a, "a stiffness")?;
    non_negative("k_p", k_p, "a stiffness")?;
    let t = tessellation(prep)?;
    let mut params = Map::new();
    for (k, v) in [("k_a", k_a), ("k_p", k_p), ("a0", a0), ("p0", p0)] {
        params.insert(k.into(), json!(v));
    }
    let (positions, cells) =
        if kind == Kind::Voronoi { (t.points, Vec::new()) } else { (t.vertices, t.cells) };
    Ok(Configuration {
        kind,
        periodic_box: Some(PeriodicBox { lx: t.side, ly: t.side, gamma: 0.0, lz: None }),
        dim: 2,
        positions,
        params,
        edges: Vec::new(),
        cells,
        radii: Vec::new(),
        pinned: Vec::new(),
        model: None,
        metadata: metadata(prep),
    })
}
