//! The periodic Delaunay triangulation of points in a Lees-Edwards box (spade), the dual of the
//! Voronoi tessellations that every model starts from and the topology of the Voronoi model.
//!
//! The box is spanned by a1 = (lx, 0) and a2 = (gamma ly, ly); a point's fractional coordinates
//! (s1, s2) solve x = s1 a1 + s2 a2, so s2 = y / ly and s1 = (x - gamma y) / lx. The points,
//! wrapped into the cell 0 <= s1, s2 < 1, are triangulated with their images whose fractional
//! coordinates lie within a band of the cell. A triangle with a vertex in the cell is a triangle of
//! the periodic triangulation when its circumdisk, empty of the triangulated points, lies inside
//! the band: every periodic image inside the disk was then triangulated. A disk of radius r spans
//! r sqrt(1 + gamma^2) / lx in s1 and r / ly in s2 (the norms of the gradients of s1 and s2).

use spade::{DelaunayTriangulation, HasPosition, Point2, Triangulation};

use crate::error::ModelError;
use crate::format::config::PeriodicBox;

#[derive(Debug, Clone, Copy)]
struct Site {
    pos: Point2<f64>,
    id: usize,
    image: [i32; 2],
}

impl HasPosition for Site {
    type Scalar = f64;
    fn position(&self) -> Point2<f64> {
        self.pos
    }
}

/// A triangle of the periodic triangulation: its points and image shifts, the first point the one
/// of smallest index (and of smallest shift among its images), in the central image, and the
/// corners counterclockwise.
pub type Triangle = [(usize, [i32; 2]); 3];

/// The fractional coordinates (s1, s2) of (x, y) in the box.
pub fn fractional(b: &PeriodicBox, x: f64, y: f64) -> (f64, f64) {
    ((x - b.gamma * y) / b.lx, y / b.ly)
}

/// The points wrapped into the box's cell, and for each the lattice shift k with
/// wrapped = x - k1 a1 - k2 a2.
pub fn wrap_into(b: &PeriodicBox, points: &[f64]) -> (Vec<f64>, Vec<[i32; 2]>) {
    let mut wrapped = Vec::with_capacity(points.len());
    let mut shifts = Vec::with_capacity(points.len() / 2);
    for p in points.chunks_exact(2) {
        let (s1, s2) = fractional(b, p[0], p[1]);
        let k = [s1.floor() as i32, s2.floor() as i32];
        let s = b.shift(k[0], k[1]);
        let (mut x, mut y) = (p[0] - s[0], p[1] - s[1]);
        // Rounding can leave a point a hair outside the cell; the next shift brings it in.
        let mut k = k;
        let (t1, t2) = fractional(b, x, y);
        if t1 >= 1.0 || t2 >= 1.0 {
            let extra = [i32::from(t1 >= 1.0), i32::from(t2 >= 1.0)];
            let e = b.shift(extra[0], extra[1]);
            (x, y) = (x - e[0], y - e[1]);
            k = [k[0] + extra[0], k[1] + extra[1]];
        }
        wrapped.extend([x, y]);
        shifts.push(k);
    }
    (wrapped, shifts)
}

/// The circumcentre of a triangle; None if it is degenerate (collinear).
pub fn circumcentre(a: (f64, f64), b: (f64, f64), c: (f64, f64)) -> Option<(f64, f64)> {
    let d = 2.0 * (a.0 * (b.1 - c.1) + b.0 * (c.1 - a.1) + c.0 * (a.1 - b.1));
    if d.abs() < 1e-14 {
        return None;
    }
    let (a2, b2, c2) = (a.0 * a.0 + a.1 * a.1, b.0 * b.0 + b.1 * b.1, c.0 * c.0 + c.1 * c.1);
    let ux = (a2 * (b.1 - c.1) + b2 * (c.1 - a.1) + c2 * (a.1 - b.1)) / d;
    let uy = (a2 * (c.0 - b.0) + b2 * (a.0 - c.0) + c2 * (b.0 - a.0)) / d;
    Some((ux, uy))
}

/// The triangles of the periodic Delaunay triangulation of `points` (flat, wrapped into the
/// cell, see [`wrap_into`]), each once and sorted, from the points and their images within
/// `margin` (a length, across the cell's sides) of the cell; None if a triangle's circumdisk
/// leaves the band (unless the band is every image, a margin of a cell or more, or not positive).
pub fn periodic_triangles(
    points: &[f64],
    b: &PeriodicBox,
    margin: f64,
) -> Result<Option<Vec<Triangle>>, ModelError> {
    let n = points.len() / 2;
    let slant = b.gamma.hypot(1.0);
    let (m1, m2) = (margin * slant / b.lx, margin / b.ly);
    let all = !(margin > 0.0) || m1 >= 1.0 || m2 >= 1.0;
    let (m1, m2) = if all { (1.0, 1.0) } else { (m1, m2) };
    let inside = |s1: f64, s2: f64| s1 >= -m1 && s1 < 1.0 + m1 && s2 >= -m2 && s2 < 1.0 + m2;
    let mut sites = Vec::with_capacity(
        n + ((4.0 * (m1 + m2) + 4.0 * m1 * m2) * n as f64).min(8.0 * n as f64) as usize + 64,
    );
    for iy in -1..=1 {
        for ix in -1..=1 {
            let s = b.shift(ix, iy);
            for i in 0..n {
                let (x, y) = (points[2 * i] + s[0], points[2 * i + 1] + s[1]);
                let (s1, s2) = fractional(b, points[2 * i], points[2 * i + 1]);
                if all || inside(s1 + ix as f64, s2 + iy as f64) {
                    sites.push(Site { pos: Point2::new(x, y), id: i, image: [ix, iy] });
                }
            }
        }
    }
    let tri: DelaunayTriangulation<Site> = DelaunayTriangulation::bulk_load(sites)
        .map_err(|e| ModelError::Invalid(format!("Delaunay triangulation failed: {e:?}")))?;
    let mut triangles: Vec<Triangle> = Vec::with_capacity(2 * n);
    for face in tri.inner_faces() {
        let v = face.vertices();
        let mut s = [*v[0].data(), *v[1].data(), *v[2].data()];
        // Counterclockwise.
        let cross = (s[1].pos.x - s[0].pos.x) * (s[2].pos.y - s[0].pos.y)
            - (s[1].pos.y - s[0].pos.y) * (s[2].pos.x - s[0].pos.x);
        if cross < 0.0 {
            s.swap(1, 2);
        }
        // Each periodic triangle once: the translate whose first vertex (smallest point index,
        // then smallest shift; translation keeps that order) is in the central image.
        let r = (0..3).min_by_key(|&k| (s[k].id, s[k].image)).expect("three vertices");
        if s[r].image != [0, 0] {
            continue;
        }
        if !all && !circumdisk_inside(b, [s[0].pos, s[1].pos, s[2].pos], m1, m2)? {
            return Ok(None);
        }
        let t = [s[r], s[(r + 1) % 3], s[(r + 2) % 3]];
        let rel = |x: &Site| [x.image[0] - t[0].image[0], x.image[1] - t[0].image[1]];
        triangles.push([(t[0].id, [0, 0]), (t[1].id, rel(&t[1])), (t[2].id, rel(&t[2]))]);
    }
    if triangles.len() != 2 * n {
        if !all {
            return Ok(None);
        }
        return Err(ModelError::Invalid(format!(
            "the periodic Delaunay triangulation has {} triangles, expected 2 N_cell = {} (too few points, or four or more on one circle, which have no unique triangulation)",
            triangles.len(),
            2 * n
        )));
    }
    // An order that does not depend on the triangulation's internal one.
    triangles.sort_unstable();
    Ok(Some(triangles))
}

/// Whether the circumdisk of triangle `p` lies in the band (m1, m2) around the cell.
fn circumdisk_inside(
    b: &PeriodicBox,
    p: [Point2<f64>; 3],
    m1: f64,
    m2: f64,
) -> Result<bool, ModelError> {
    let Some((ux, uy)) = circumcentre((p[0].x, p[0].y), (p[1].x, p[1].y), (p[2].x, p[2].y)) else {
        return Err(ModelError::Invalid("a degenerate (collinear) Delaunay triangle".into()));
    };
    // A little slack for the rounding of the centre and radius.
    let radius = (ux - p[0].x).hypot(uy - p[0].y) * (1.0 + 1e-9) + 1e-9 * b.lx.max(b.ly);
    let (c1, c2) = fractional(b, ux, uy);
    let (e1, e2) = (radius * b.gamma.hypot(1.0) / b.lx, radius / b.ly);
    Ok(c1 - e1 >= -m1 && c1 + e1 <= 1.0 + m1 && c2 - e2 >= -m2 && c2 + e2 <= 1.0 + m2)
}

/// The periodic Delaunay triangulation of `points` (flat, wrapped into the cell), the band
/// starting at `margin` and doubling until every triangle is certain.
pub fn triangulate(
    points: &[f64],
    b: &PeriodicBox,
    margin: f64,
) -> Result<Vec<Triangle>, ModelError> {
    let n = points.len() / 2;
    if n < 4 {
        return Err(ModelError::Invalid(format!(
            "a periodic triangulation needs at least 4 points, got {n}"
        )));
    }
    let whole = b.lx.max(b.ly) * b.gamma.hypot(1.0);
    let mut margin = if margin > 0.0 { margin.min(whole) } else { whole };
    loop {
        if let Some(t) = periodic_triangles(points, b, margin)? {
            return Ok(t);
        }
        margin = (2.0 * margin).min(whole);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn a_sheared_box_triangulates_like_its_unsheared_twin_moved_by_the_shear() {
        // Shearing a box by an integer number of cells (gamma ly = lx) maps its lattice onto
        // itself: the periodic triangulation of the same points is the same set of triangles.
        let (lx, ly) = (8.0, 8.0);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let points: Vec<f64> = (0..128).map(|_| rng.random_range(0.0..8.0)).collect();
        let square = PeriodicBox { lx, ly, gamma: 0.0, lz: None };
        let t0 = triangulate(&points, &square, 3.0).unwrap();
        let every = periodic_triangles(&points, &square, 0.0).unwrap().unwrap();
        assert_eq!(t0, every);
        let sheared = PeriodicBox { lx, ly, gamma: 1.0, lz: None };
        let (w, k) = wrap_into(&sheared, &points);
        let t1 = triangulate(&w, &sheared, 3.0).unwrap();
        assert_eq!(t1.len(), t0.len());
        // The same triangles up to the relabelling of images: compare their point triples.
        let triples = |t: &[Triangle]| {
            let mut v: Vec<[usize; 3]> = t.iter().map(|x| [x[0].0, x[1].0, x[2].0]).collect();
            v.sort_unstable();
            v
        };
        assert_eq!(triples(&t1), triples(&t0));
        assert!(k.iter().all(|s| s[1] == 0));
    }

    #[test]
    fn a_too_narrow_band_is_seen() {
        let b = PeriodicBox { lx: 20.0, ly: 20.0, gamma: 0.1, lz: None };
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let points: Vec<f64> = (0..800).map(|_| rng.random_range(0.0..18.0)).collect();
        let (w, _) = wrap_into(&b, &points);
        assert!(periodic_triangles(&w, &b, 0.1).unwrap().is_none());
        assert_eq!(
            periodic_triangles(&w, &b, 8.0).unwrap().unwrap(),
            periodic_triangles(&w, &b, 0.0).unwrap().unwrap()
        );
    }
}
