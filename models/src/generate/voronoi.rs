//! Periodic Voronoi tessellations (Appendix C): N_cell random points in a periodic square of side
//! sqrt(N_cell), a few Lloyd steps to make the cells more uniform, then the tessellation, from the
//! periodic Delaunay triangulation of the points ([`crate::delaunay`]).
//!
//! The result has 2 N_cell vertices of degree 3, 3 N_cell edges and N_cell cells, every image
//! shift explicit: a Voronoi vertex is the circumcentre of one Delaunay triangle (up to lattice
//! translation), stored wrapped into the box; a cell's corners are its triangles in counterclockwise
//! order with the shift that unwraps each next to the cell's point.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::delaunay::{circumcentre, periodic_triangles, Triangle};
use crate::error::ModelError;
use crate::format::config::{Corner, Edge, PeriodicBox};

/// A periodic Voronoi tessellation of a square box of side `side`.
#[derive(Debug, Clone)]
pub struct Tessellation {
    /// Box side.
    pub side: f64,
    /// The generating points, flat (x0, y0, x1, y1, ...), in [0, side).
    pub points: Vec<f64>,
    /// Voronoi vertices, flat, wrapped into [0, side).
    pub vertices: Vec<f64>,
    /// Voronoi edges with image shifts.
    pub edges: Vec<Edge>,
    /// Cells (one per point), corners counterclockwise.
    pub cells: Vec<Vec<Corner>>,
}

fn wrap(x: f64, side: f64) -> (f64, i32) {
    let k = (x / side).floor();
    (x - k * side, k as i32)
}

/// The images of the points taken into the triangulation first: those within this many mean
/// spacings of the box (the spacing is 1). The largest empty disk among n uniform random points
/// of unit density has a radius of about sqrt(ln n / pi), 2.0 at n = 5 x 10^5, so a triangle at
/// the box's edge reaches at most some 4 spacings beyond it; the margin doubles if one reaches
/// further.
const MARGIN: f64 = 6.0;

/// Tessellate the periodic point set `points` (flat) in a square of side `side`.
///
/// The points are triangulated with their images within a margin of the box, not all eight
/// images: a triangle with a vertex in the box is a triangle of the periodic Delaunay
/// triangulation when its circumdisk, empty of the triangulated points, lies inside the margin
/// (every periodic image inside it was triangulated). Each is checked; where one is not, the
/// margin doubles, up to the full eight images.
pub fn tessellate(points: &[f64], side: f64) -> Result<Tessellation, ModelError> {
    tessellate_from(points, side, MARGIN)
}

/// [`tessellate`] with the first margin given (in units of the mean spacing; `side` or more, or
/// not positive: all eight images at once, with no check, as a baseline).
pub fn tessellate_from(points: &[f64], side: f64, margin: f64) -> Result<Tessellation, ModelError> {
    let n = points.len() / 2;
    if n < 4 {
        return Err(ModelError::Invalid(format!(
            "a periodic tessellation needs at least 4 cells, got {n}"
        )));
    }
    // (A margin that is not positive could not grow: all eight images.)
    let mut margin = if margin > 0.0 { margin.min(side) } else { side };
    loop {
        let square = PeriodicBox { lx: side, ly: side, gamma: 0.0, lz: None };
        if let Some(triangles) = periodic_triangles(points, &square, margin)? {
            return tessellation_of(points, side, triangles);
        }
        margin = (2.0 * margin).min(side);
    }
}

/// The tessellation dual to the periodic triangulation `triangles` of `points`.
fn tessellation_of(
    points: &[f64],
    side: f64,
    triangles: Vec<Triangle>,
) -> Result<Tessellation, ModelError> {
    let n = points.len() / 2;
    // Circumcentres, wrapped; remember the wrap.
    let p = |i: usize, s: [i32; 2]| {
        (points[2 * i] + s[0] as f64 * side, points[2 * i + 1] + s[1] as f64 * side)
    };
    let mut vertices = Vec::with_capacity(4 * n);
    let mut wraps = Vec::with_capacity(2 * n);
    for t in &triangles {
        let Some((ux, uy)) = circumcentre(p(t[0].0, t[0].1), p(t[1].0, t[1].1), p(t[2].0, t[2].1))
        else {
            return Err(ModelError::Invalid("a degenerate (collinear) Delaunay triangle".into()));
        };
        let (wx, kx) = wrap(ux, side);
        let (wy, ky) = wrap(uy, side);
        vertices.push(wx);
        vertices.push(wy);
        wraps.push([kx, ky]);
    }
    // Number the Voronoi vertices along a Hilbert curve through the box, so that neighbours are
    // near in memory: evaluation and assembly read each spring's ends from nearby entries (at
    // 2 x 10^5 vertices a FIRE step took a third less time than in the Delaunay faces' order).
    let mut order: Vec<usize> = (0..triangles.len()).collect();
    let keys: Vec<u64> = (0..triangles.len())
        .map(|t| hilbert_index(vertices[2 * t], vertices[2 * t + 1], side))
        .collect();
    order.sort_by_key(|&t| keys[t]);
    let triangles: Vec<_> = order.iter().map(|&t| triangles[t]).collect();
    let vertices: Vec<f64> =
        order.iter().flat_map(|&t| [vertices[2 * t], vertices[2 * t + 1]]).collect();
    let wraps: Vec<[i32; 2]> = order.iter().map(|&t| wraps[t]).collect();
    // Cells: the triangles around each point, unwrapped next to it, sorted by angle.
    let mut around: Vec<Vec<(f64, Corner)>> = vec![Vec::new(); n];
    for (ti, t) in triangles.iter().enumerate() {
        for &(i, s) in t {
            // Seen from point i in its central image, the circumcentre is X_T + (w_T - s) side.
            let shift = [wraps[ti][0] - s[0], wraps[ti][1] - s[1]];
            let cx = vertices[2 * ti] + shift[0] as f64 * side - points[2 * i];
            let cy = vertices[2 * ti + 1] + shift[1] as f64 * side - points[2 * i + 1];
            around[i].push((cy.atan2(cx), Corner { v: ti, shift }));
        }
    }
    let mut cells = Vec::with_capacity(n);
    for mut a in around {
        a.sort_by(|x, y| x.0.total_cmp(&y.0));
        cells.push(a.into_iter().map(|(_, c)| c).collect::<Vec<_>>());
    }
    let edges = cell_edges(&cells);
    if edges.len() != 3 * n {
        return Err(ModelError::Invalid(format!(
            "the tessellation has {} edges, expected 3 N_cell = {}",
            edges.len(),
            3 * n
        )));
    }
    Ok(Tessellation { side, points: points.to_vec(), vertices, edges, cells })
}

/// Position along a Hilbert curve through the square [0, side)^2 on a grid of unit spacing (the
/// mean spacing of the tessellation's points): points close along the curve are close in the
/// plane.
fn hilbert_index(x: f64, y: f64, side: f64) -> u64 {
    let n: u64 = (side.max(1.0).ceil() as u64).next_power_of_two();
    let cell = |c: f64| ((c / side * n as f64) as u64).min(n - 1);
    let (mut x, mut y) = (cell(x), cell(y));
    let mut d = 0;
    let mut s = n / 2;
    while s > 0 {
        let rx = u64::from(x & s > 0);
        let ry = u64::from(y & s > 0);
        d += s * s * ((3 * rx) ^ ry);
        // Rotate the quadrant so the curve inside it runs the standard way.
        if ry == 0 {
            if rx == 1 {
                x = n - 1 - x;
                y = n - 1 - y;
            }
            core::mem::swap(&mut x, &mut y);
        }
        s /= 2;
    }
    d
}

/// The edges of a cell complex: every pair of consecutive corners, each edge once, as
/// `[u, v, s_v - s_u]` with u <= v, sorted by (u, v, shift) so that consecutive springs read
/// neighbouring vertices.
pub fn cell_edges(cells: &[Vec<Corner>]) -> Vec<Edge> {
    let mut keys: Vec<(usize, usize, [i32; 2])> =
        Vec::with_capacity(cells.iter().map(Vec::len).sum());
    for cell in cells {
        let m = cell.len();
        for k in 0..m {
            let (a, b) = (cell[k], cell[(k + 1) % m]);
            let d = [b.shift[0] - a.shift[0], b.shift[1] - a.shift[1]];
            let back = [-d[0], -d[1]];
            keys.push(match a.v.cmp(&b.v) {
                std::cmp::Ordering::Less => (a.v, b.v, d),
                std::cmp::Ordering::Greater => (b.v, a.v, back),
                std::cmp::Ordering::Equal => (a.v, a.v, d.max(back)),
            });
        }
    }
    keys.sort_unstable();
    keys.dedup();
    keys.into_iter().map(|(i, j, shift)| Edge { i, j, shift }).collect()
}

/// Centroid of each cell (for Lloyd steps), unwrapped next to the cell's point, then wrapped.
fn centroids(t: &Tessellation) -> Vec<f64> {
    let side = t.side;
    let mut out = Vec::with_capacity(t.points.len());
    for cell in &t.cells {
        let pts: Vec<(f64, f64)> = cell
            .iter()
            .map(|c| {
                (
                    t.vertices[2 * c.v] + c.shift[0] as f64 * side,
                    t.vertices[2 * c.v + 1] + c.shift[1] as f64 * side,
                )
            })
            .collect();
        let (mut a, mut cx, mut cy) = (0.0, 0.0, 0.0);
        for k in 0..pts.len() {
            let (p, q) = (pts[k], pts[(k + 1) % pts.len()]);
            let cr = p.0 * q.1 - q.0 * p.1;
            a += cr;
            cx += (p.0 + q.0) * cr;
            cy += (p.1 + q.1) * cr;
        }
        out.push(wrap(cx / (3.0 * a), side).0);
        out.push(wrap(cy / (3.0 * a), side).0);
    }
    out
}

/// N_cell uniform random points in a periodic square of side sqrt(N_cell), `lloyd` Lloyd steps
/// (each point moved to its cell's centroid), then the tessellation. Reproducible from `seed`.
pub fn random_tessellation(
    n_cells: usize,
    seed: u64,
    lloyd: usize,
) -> Result<Tessellation, ModelError> {
    let side = (n_cells as f64).sqrt();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut points: Vec<f64> = (0..2 * n_cells).map(|_| rng.random_range(0.0..side)).collect();
    let mut t = tessellate(&points, side)?;
    for _ in 0..lloyd {
        points = centroids(&t);
        t = tessellate(&points, side)?;
    }
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hilbert_curve_visits_every_grid_cell_once_stepping_to_a_neighbour() {
        for side in [1.0f64, 5.0, 8.0, 13.7] {
            let n = (side.ceil() as u64).next_power_of_two();
            let mut at: Vec<Option<(u64, u64)>> = vec![None; (n * n) as usize];
            for ix in 0..n {
                for iy in 0..n {
                    // The centre of grid cell (ix, iy) in box units.
                    let (x, y) =
                        ((ix as f64 + 0.5) * side / n as f64, (iy as f64 + 0.5) * side / n as f64);
                    let d = hilbert_index(x, y, side) as usize;
                    assert!(at[d].replace((ix, iy)).is_none(), "side {side}: index {d} twice");
                }
            }
            for w in at.windows(2) {
                let ((x0, y0), (x1, y1)) = (w[0].unwrap(), w[1].unwrap());
                assert_eq!(
                    x0.abs_diff(x1) + y0.abs_diff(y1),
                    1,
                    "side {side}: a jump from {:?} to {:?}",
                    w[0],
                    w[1]
                );
            }
        }
    }

    /// Every field of two tessellations, bit for bit.
    fn assert_same(a: &Tessellation, b: &Tessellation, what: &str) {
        assert_eq!(a.points, b.points, "{what}: points");
        assert_eq!(a.vertices, b.vertices, "{what}: vertices");
        assert_eq!(
            a.edges.iter().map(|e| (e.i, e.j, e.shift)).collect::<Vec<_>>(),
            b.edges.iter().map(|e| (e.i, e.j, e.shift)).collect::<Vec<_>>(),
            "{what}: edges"
        );
        let corners = |t: &Tessellation| {
            t.cells
                .iter()
                .map(|c| c.iter().map(|k| (k.v, k.shift)).collect::<Vec<_>>())
                .collect::<Vec<_>>()
        };
        assert_eq!(corners(a), corners(b), "{what}: cells");
    }

    #[test]
    fn the_images_near_the_box_give_the_tessellation_of_all_eight_images() {
        // Random points (the largest holes) and after Lloyd steps, from 4 cells (where the margin
        // is the whole box) to 3000; and a first margin of a quarter spacing, which every
        // triangle at the box's edge leaves, so that the margin has to grow.
        for (cells, seed) in [(4usize, 1u64), (9, 2), (40, 3), (500, 4), (3000, 5)] {
            let side = (cells as f64).sqrt();
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut points: Vec<f64> =
                (0..2 * cells).map(|_| rng.random_range(0.0..side)).collect();
            for step in 0..3 {
                let every = tessellate_from(&points, side, side).unwrap();
                assert_same(
                    &tessellate(&points, side).unwrap(),
                    &every,
                    &format!("{cells} cells, step {step}"),
                );
                assert_same(
                    &tessellate_from(&points, side, 0.25).unwrap(),
                    &every,
                    &format!("{cells} cells, step {step}, margin 0.25"),
                );
                assert_same(
                    &tessellate_from(&points, side, 0.0).unwrap(),
                    &every,
                    &format!("{cells} cells, step {step}, margin 0"),
                );
                points = centroids(&every);
            }
        }
    }

    #[test]
    fn a_too_narrow_margin_is_seen() {
        // At a margin of a tenth of a spacing some triangle with a vertex in the box reaches out
        // of it: the check refuses the triangulation instead of returning a wrong one.
        let side = 20.0;
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let points: Vec<f64> = (0..800).map(|_| rng.random_range(0.0..side)).collect();
        let square = PeriodicBox { lx: side, ly: side, gamma: 0.0, lz: None };
        assert!(periodic_triangles(&points, &square, 0.1).unwrap().is_none());
        assert_eq!(
            periodic_triangles(&points, &square, 8.0).unwrap().unwrap(),
            periodic_triangles(&points, &square, side).unwrap().unwrap()
        );
    }

    #[test]
    fn springs_join_vertices_numbered_close_together() {
        // Along the curve, a vertex's neighbours are a few places away in the numbering; in the
        // Delaunay faces' order they were hundreds apart at this size.
        let t = random_tessellation(4000, 3, 2).unwrap();
        let mut gaps: Vec<usize> = t.edges.iter().map(|e| e.i.abs_diff(e.j)).collect();
        gaps.sort_unstable();
        assert!(gaps[gaps.len() / 2] <= 16, "median index gap {}", gaps[gaps.len() / 2]);
        assert!(t
            .edges
            .windows(2)
            .all(|w| (w[0].i, w[0].j, w[0].shift) < (w[1].i, w[1].j, w[1].shift)));
    }
}
