//! T1 transitions of a vertex model: a short edge between cells A and B is replaced by an edge,
//! perpendicular to it through its midpoint, between the two cells C and D at its ends.
//!
//! Edge u -> v is counterclockwise in A (A to its left) and v -> u in B; C is u's third cell, D is
//! v's. After the transition u touches A, C, D and v touches B, C, D: A loses v, B loses u, C gains v
//! before u, D gains u before v. Every corner keeps the image shift that unwraps it in its cell,
//! so the tiling stays consistent in the sheared periodic box.

use crate::error::ModelError;
use crate::format::config::{Configuration, Corner};

/// Unwrapped position of a corner.
fn unwrapped(cfg: &Configuration, c: Corner) -> (f64, f64) {
    let b = cfg.periodic_box.expect("vertex models have a box");
    let s = b.shift(c.shift[0], c.shift[1]);
    (cfg.positions[2 * c.v] + s[0], cfg.positions[2 * c.v + 1] + s[1])
}

/// The edges of the tiling with their lengths: (cell A, corner index of u in A, length).
pub fn edge_lengths(cfg: &Configuration) -> Vec<(usize, usize, f64)> {
    let mut out = Vec::new();
    for (a, cell) in cfg.cells.iter().enumerate() {
        let m = cell.len();
        for k in 0..m {
            let (p, q) = (unwrapped(cfg, cell[k]), unwrapped(cfg, cell[(k + 1) % m]));
            // Each edge is seen from both cells; keep the copy with u < v (or the first of a
            // self-image pair).
            if cell[k].v < cell[(k + 1) % m].v || (cell[k].v == cell[(k + 1) % m].v && k == 0) {
                out.push((a, k, ((q.0 - p.0).powi(2) + (q.1 - p.1).powi(2)).sqrt()));
            }
        }
    }
    out
}

/// Perform the T1 transition on the edge from corner `k` of cell `a` to the next corner; the new
/// edge has length `new_length`. Returns `Ok(false)` when the transition is not possible (a cell
/// on the edge has only three sides, or the four cells are not distinct).
pub fn t1(
    cfg: &mut Configuration,
    a: usize,
    k: usize,
    new_length: f64,
) -> Result<bool, ModelError> {
    let m = cfg.cells[a].len();
    let (cu, cv) = (cfg.cells[a][k], cfg.cells[a][(k + 1) % m]);
    let (u, v) = (cu.v, cv.v);
    let d = [cv.shift[0] - cu.shift[0], cv.shift[1] - cu.shift[1]];
    // B: the cell with v -> u and the opposite relative shift.
    let find = |cells: &Vec<Vec<Corner>>,
                from: usize,
                to: usize,
                rel: [i32; 2],
                skip: usize|
     -> Option<(usize, usize)> {
        cells.iter().enumerate().filter(|(i, _)| *i != skip).find_map(|(i, c)| {
            let n = c.len();
            (0..n)
                .find(|&j| {
                    let (x, y) = (c[j], c[(j + 1) % n]);
                    x.v == from
                        && y.v == to
                        && [y.shift[0] - x.shift[0], y.shift[1] - x.shift[1]] == rel
                })
                .map(|j| (i, j))
        })
    };
    let Some((b, _)) = find(&cfg.cells, v, u, [-d[0], -d[1]], a) else {
        return Err(ModelError::Invalid(format!(
            "edge {u}-{v} of cell {a} has no neighbouring cell"
        )));
    };
    let third = |vert: usize| {
        cfg.cells
            .iter()
            .enumerate()
            .find(|(i, c)| *i != a && *i != b && c.iter().any(|x| x.v == vert))
            .map(|(i, _)| i)
    };
    let (Some(c), Some(dd)) = (third(u), third(v)) else { return Ok(false) };
    if c == dd || cfg.cells[a].len() <= 3 || cfg.cells[b].len() <= 3 {
        return Ok(false);
    }
    // New positions in A's frame.
    let (xu, xv) = (unwrapped(cfg, cu), unwrapped(cfg, cv));
    let mid = ((xu.0 + xv.0) / 2.0, (xu.1 + xv.1) / 2.0);
    let (ex, ey) = (xv.0 - xu.0, xv.1 - xu.1);
    let len = (ex * ex + ey * ey).sqrt();
    if len == 0.0 {
        return Err(ModelError::Invalid(format!("edge {u}-{v} has zero length")));
    }
    // Rotate counterclockwise: towards A.
    let (nx, ny) = (-ey / len, ex / len);
    let h = new_length / 2.0;
    let bx = cfg.periodic_box.expect("vertex models have a box");
    let su = bx.shift(cu.shift[0], cu.shift[1]);
    let sv = bx.shift(cv.shift[0], cv.shift[1]);
    cfg.positions[2 * u] = mid.0 + h * nx - su[0];
    cfg.positions[2 * u + 1] = mid.1 + h * ny - su[1];
    cfg.positions[2 * v] = mid.0 - h * nx - sv[0];
    cfg.positions[2 * v + 1] = mid.1 - h * ny - sv[1];
    // A loses v, B loses u.
    let ia = cfg.cells[a].iter().position(|x| x.v == v).expect("v is in A");
    cfg.cells[a].remove(ia);
    let ib = cfg.cells[b].iter().position(|x| x.v == u).expect("u is in B");
    cfg.cells[b].remove(ib);
    // C gains v before u; D gains u before v, each with the shift of its own frame.
    let jc = cfg.cells[c].iter().position(|x| x.v == u).expect("u is in C");
    let off_c = [cfg.cells[c][jc].shift[0] - cu.shift[0], cfg.cells[c][jc].shift[1] - cu.shift[1]];
    cfg.cells[c].insert(jc, Corner { v, shift: [cv.shift[0] + off_c[0], cv.shift[1] + off_c[1]] });
    let jd = cfg.cells[dd].iter().position(|x| x.v == v).expect("v is in D");
    let off_d =
        [cfg.cells[dd][jd].shift[0] - cv.shift[0], cfg.cells[dd][jd].shift[1] - cv.shift[1]];
    cfg.cells[dd]
        .insert(jd, Corner { v: u, shift: [cu.shift[0] + off_d[0], cu.shift[1] + off_d[1]] });
    Ok(true)
}
