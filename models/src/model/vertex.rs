//! Vertex models (kind `vertex`): E = sum_cells k_a (A - a0)^2 + k_p (P - p0)^2, as the constraints
//! f = sqrt(2 k_a) (A - a0) and f = sqrt(2 k_p) (P - p0) (k_a = 0 drops the area constraints), in a
//! periodic box with Lees-Edwards shear.

use std::collections::HashMap;

use rigidity_core::constraint::dsl::KernelSet;
use rigidity_core::system::motions::translations;
use rigidity_core::System;

use crate::error::ModelError;
use crate::format::config::{Configuration, Corner};
use crate::model::constraints::{CellArea, CellAreaParams, CellPerimeter, CellPerimeterParams};

/// Unwrapped corners of a cell.
pub fn corners(cfg: &Configuration, cell: &[Corner]) -> Vec<(f64, f64)> {
    let b = cfg.periodic_box.expect("vertex models have a box");
    cell.iter()
        .map(|c| {
            let s = b.shift(c.shift[0], c.shift[1]);
            (cfg.positions[2 * c.v] + s[0], cfg.positions[2 * c.v + 1] + s[1])
        })
        .collect()
}

fn segments_cross(p: (f64, f64), q: (f64, f64), r: (f64, f64), s: (f64, f64)) -> bool {
    let o = |a: (f64, f64), b: (f64, f64), c: (f64, f64)| {
        (b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0)
    };
    let (d1, d2, d3, d4) = (o(r, s, p), o(r, s, q), o(p, q, r), o(p, q, s));
    (d1 > 0.0) != (d2 > 0.0)
        && (d3 > 0.0) != (d4 > 0.0)
        && d1 != 0.0
        && d2 != 0.0
        && d3 != 0.0
        && d4 != 0.0
}

/// The first cell that is not a simple counterclockwise polygon, if any (the geometric part of
/// [`validate`]).
pub fn first_bad_cell(cfg: &Configuration) -> Option<(usize, String)> {
    for (ci, cell) in cfg.cells.iter().enumerate() {
        let pts = corners(cfg, cell);
        let m = pts.len();
        let area: f64 = (0..m)
            .map(|k| pts[k].0 * pts[(k + 1) % m].1 - pts[(k + 1) % m].0 * pts[k].1)
            .sum::<f64>()
            / 2.0;
        if area <= 0.0 {
            return Some((
                ci,
                format!("cell {ci} is not counterclockwise (signed area {area:.6e})"),
            ));
        }
        for a in 0..m {
            for b in a + 2..m {
                if a == 0 && b == m - 1 {
                    continue;
                }
                if segments_cross(pts[a], pts[(a + 1) % m], pts[b], pts[(b + 1) % m]) {
                    return Some((
                        ci,
                        format!("cell {ci} is not simple: its edges {a} and {b} cross"),
                    ));
                }
            }
        }
    }
    None
}

/// Check the tessellation: every cell a simple counterclockwise polygon, every edge shared by two
/// cells with consistent shifts, every vertex of degree 3.
pub fn validate(cfg: &Configuration) -> Result<(), ModelError> {
    if let Some((_, msg)) = first_bad_cell(cfg) {
        return Err(ModelError::Invalid(msg));
    }
    validate_topology(cfg)
}

/// The combinatorial part of [`validate`]: every edge shared by two cells with consistent shifts,
/// every vertex of degree 3.
pub fn validate_topology(cfg: &Configuration) -> Result<(), ModelError> {
    let n = cfg.n_points();
    let mut degree = vec![0usize; n];
    let mut directed: HashMap<(usize, usize, [i32; 2]), usize> = HashMap::new();
    for (ci, cell) in cfg.cells.iter().enumerate() {
        let m = cell.len();
        for k in 0..m {
            let (u, v) = (cell[k], cell[(k + 1) % m]);
            degree[u.v] += 1;
            let d = [v.shift[0] - u.shift[0], v.shift[1] - u.shift[1]];
            if let Some(other) = directed.insert((u.v, v.v, d), ci) {
                return Err(ModelError::Invalid(format!(
                    "the edge from vertex {} to vertex {} (shift {:?}) appears in cells {other} and {ci} in the same direction",
                    u.v, v.v, d
                )));
            }
        }
    }
    for (&(u, v, d), &ci) in &directed {
        if !directed.contains_key(&(v, u, [-d[0], -d[1]])) {
            return Err(ModelError::Invalid(format!(
                "the edge from vertex {u} to vertex {v} (shift {d:?}) of cell {ci} has no neighbouring cell across it: the shifts do not close the tiling"
            )));
        }
    }
    if let Some((v, &d)) = degree.iter().enumerate().find(|(_, d)| **d != 3) {
        return Err(ModelError::Invalid(format!("vertex {v} has degree {d}, expected 3")));
    }
    Ok(())
}

/// The system of a `vertex` configuration: parameters `gamma` and `dilation`, two translations.
/// Every cell must be a simple counterclockwise polygon (what a minimisation keeps).
pub fn vertex_system(cfg: &Configuration) -> Result<System, ModelError> {
    validate(cfg)?;
    build(cfg)
}

/// The system of a `vertex` configuration for its analysis, with a warning for the first cell that
/// is not a simple counterclockwise polygon. Such a cell (a bow-tie, with k_a = 0 at its
/// preferred perimeter) can be a minimum of the model's energy, and R, P and H are defined there:
/// the area and perimeter are the polygon's signed area and the length of its boundary whatever
/// its shape. The tiling must still close (every edge shared, every vertex of degree 3).
pub fn vertex_system_with_warnings(
    cfg: &Configuration,
) -> Result<(System, Vec<String>), ModelError> {
    // Where the tiling does not close and a cell is bad too (a reversed cell breaks the edge
    // directions), the cell is the cause to name.
    if let Err(e) = validate_topology(cfg) {
        return Err(first_bad_cell(cfg).map(|(_, msg)| ModelError::Invalid(msg)).unwrap_or(e));
    }
    let warnings = first_bad_cell(cfg)
        .map(|(_, msg)| format!("{msg}; analysed as given"))
        .into_iter()
        .collect();
    Ok((build(cfg)?, warnings))
}

fn build(cfg: &Configuration) -> Result<System, ModelError> {
    let b = cfg.periodic_box.expect("validated");
    let (k_a, k_p, a0, p0) =
        (cfg.param("k_a")?, cfg.param("k_p")?, cfg.param("a0")?, cfg.param("p0")?);
    for (k, v) in [("params.k_a", k_a), ("params.k_p", k_p)] {
        if v < 0.0 {
            return Err(ModelError::Key {
                key: k.into(),
                message: format!("stiffness must be non-negative, found {v}"),
            });
        }
    }
    let n = cfg.n_points();
    let mut builder = System::builder(cfg.positions.clone(), 2);
    let lattice = builder.periodic_box(b);
    let (gv, ev) = (lattice.gamma_var, lattice.dilation_var);
    let mut area = KernelSet::<CellArea>::named("area");
    let mut per = KernelSet::<CellPerimeter>::named("perimeter");
    for cell in &cfg.cells {
        let mut st: Vec<usize> = cell.iter().flat_map(|c| [2 * c.v, 2 * c.v + 1]).collect();
        st.extend([gv, ev]);
        let shifts: Vec<[f64; 2]> =
            cell.iter().map(|c| [c.shift[0] as f64, c.shift[1] as f64]).collect();
        if k_a > 0.0 {
            area.push(
                &st,
                CellAreaParams {
                    shifts: shifts.clone(),
                    lx: b.lx,
                    ly: b.ly,
                    a0,
                    c: (2.0 * k_a).sqrt(),
                },
            )?;
        }
        per.push(
            &st,
            CellPerimeterParams { shifts, lx: b.lx, ly: b.ly, p0, c: (2.0 * k_p).sqrt() },
        )?;
    }
    let dof: Vec<Option<usize>> = (0..2 * n).map(Some).collect();
    if k_a > 0.0 {
        builder = builder.constraints(area);
    }
    Ok(builder.constraints(per).trivial_motions(translations(n, 2, &dof, 2 * n)).build()?)
}
