//! The Voronoi model (kind `voronoi`, the self-propelled Voronoi model of Bi et al., PRX 2016, at
//! zero motility): the degrees of freedom are the cell centres r_i, each cell is the Voronoi cell
//! of its centre in the periodic Lees-Edwards box, and the energy is the vertex model's,
//! E = sum_i k_a (A_i - a0)^2 + k_p (P_i - p0)^2, as the constraints f = sqrt(2 k_a) (A_i - a0)
//! and f = sqrt(2 k_p) (P_i - p0) (k_a = 0 drops the areas).
//!
//! A cell's corners are the circumcentres of the Delaunay triangles at its centre, so A_i and P_i
//! are functions of r_i and of its Delaunay neighbours r_j (seen through their image shifts):
//! [`VoronoiArea`] and [`VoronoiPerimeter`] in the constraint language, with exact derivatives,
//! including those in the shear gamma and the dilation eps. The neighbours are not stored: they
//! are the periodic Delaunay triangulation of the centres, found each time the system is built
//! (a flip, when four centres become cocircular, changes the neighbours; the energy is continuous
//! there, the edge between the two flipping corners having length zero).

pub mod relax;
pub mod spv;

use rigidity_core::constraint::dsl::KernelSet;
use rigidity_core::system::motions::translations;
use rigidity_core::System;

use crate::delaunay::{triangulate, wrap_into, Triangle};
use crate::error::ModelError;
use crate::format::config::{Configuration, Corner, PeriodicBox};
use crate::model::constraints::{
    VoronoiArea, VoronoiAreaParams, VoronoiPerimeter, VoronoiPerimeterParams,
};

/// The band of images triangulated first, in mean spacings (it doubles where a triangle reaches
/// beyond it; at unit density the largest circumradius of a relaxed Voronoi model is below one).
const MARGIN: f64 = 2.0;

/// The Delaunay neighbours of every centre (flat positions, any image), counterclockwise, each
/// with the image shift that puts it next to the centre's stored position.
pub fn neighbour_rings(positions: &[f64], b: &PeriodicBox) -> Result<Vec<Vec<Corner>>, ModelError> {
    let n = positions.len() / 2;
    let (wrapped, k) = wrap_into(b, positions);
    let spacing = (b.volume() / n as f64).sqrt();
    let triangles = triangulate(&wrapped, b, MARGIN * spacing)?;
    rings_of(&triangles, &k, n)
}

/// Whether `rings` are still the Delaunay neighbours of the centres: every triangle (r_i, n_k,
/// n_(k+1)) of a ring counterclockwise, and every edge (r_i, n_k) locally Delaunay, n_(k+1)
/// not inside the circumcircle of (r_i, n_(k-1), n_k) (a triangulation whose edges are all
/// locally Delaunay is the Delaunay triangulation). 6 N in-circle tests, far cheaper than
/// triangulating again; centres exactly on one circle pass.
pub fn still_delaunay(positions: &[f64], b: &PeriodicBox, rings: &[Vec<Corner>]) -> bool {
    rings.iter().enumerate().all(|(i, ring)| {
        let m = ring.len();
        let rel = |c: &Corner| {
            let s = b.shift(c.shift[0], c.shift[1]);
            let x = positions[2 * c.v] + s[0] - positions[2 * i];
            let y = positions[2 * c.v + 1] + s[1] - positions[2 * i + 1];
            (x, y, x * x + y * y)
        };
        let p: Vec<(f64, f64, f64)> = ring.iter().map(rel).collect();
        (0..m).all(|k| {
            let (a, c, d) = (p[(k + m - 1) % m], p[k], p[(k + 1) % m]);
            // With r_i at the origin: orientation of (0, a, c), and the in-circle determinant of
            // (0, a, c) against d.
            let orient = a.0 * c.1 - a.1 * c.0;
            let incircle = a.0 * (c.1 * d.2 - c.2 * d.1) - a.1 * (c.0 * d.2 - c.2 * d.0)
                + a.2 * (c.0 * d.1 - c.1 * d.0);
            orient > 0.0 && incircle <= 0.0
        })
    })
}

/// The rings around each point of a periodic triangulation of the wrapped points, with shifts
/// converted to the stored points (stored x_j = wrapped w_j + k_j in lattice units).
fn rings_of(
    triangles: &[Triangle],
    k: &[[i32; 2]],
    n: usize,
) -> Result<Vec<Vec<Corner>>, ModelError> {
    // Around corner a of a counterclockwise triangle (a, b, c), b is followed by c.
    let mut links: Vec<Vec<(Corner, Corner)>> = vec![Vec::with_capacity(6); n];
    for t in triangles {
        for a in 0..3 {
            let (i, si) = t[a];
            let seen = |(j, sj): (usize, [i32; 2])| Corner {
                v: j,
                shift: [sj[0] - si[0] - k[j][0] + k[i][0], sj[1] - si[1] - k[j][1] + k[i][1]],
            };
            links[i].push((seen(t[(a + 1) % 3]), seen(t[(a + 2) % 3])));
        }
    }
    links.into_iter().enumerate().map(|(i, l)| chain(i, l)).collect()
}

/// The ring of one centre from its links (neighbour, next neighbour).
fn chain(i: usize, links: Vec<(Corner, Corner)>) -> Result<Vec<Corner>, ModelError> {
    let broken = || {
        ModelError::Invalid(format!(
            "the Delaunay neighbours of centre {i} do not close into one ring (centres coincide or the box is too small)"
        ))
    };
    let first = links.first().ok_or_else(broken)?.0;
    let mut ring = vec![first];
    let mut at = first;
    while ring.len() <= links.len() {
        let next = links.iter().find(|l| same(l.0, at)).ok_or_else(broken)?.1;
        if same(next, first) {
            break;
        }
        ring.push(next);
        at = next;
    }
    if ring.len() != links.len() || ring.len() < 3 {
        return Err(broken());
    }
    // Start at the smallest neighbour, so that equal neighbourhoods compare equal.
    let first = (0..ring.len()).min_by_key(|&k| (ring[k].v, ring[k].shift)).expect("not empty");
    ring.rotate_left(first);
    Ok(ring)
}

fn same(a: Corner, b: Corner) -> bool {
    a.v == b.v && a.shift == b.shift
}

/// The model's parameters (k_a, k_p, a0, p0), validated.
fn params(cfg: &Configuration) -> Result<[f64; 4], ModelError> {
    let p = [cfg.param("k_a")?, cfg.param("k_p")?, cfg.param("a0")?, cfg.param("p0")?];
    for (k, v) in [("params.k_a", p[0]), ("params.k_p", p[1])] {
        if v < 0.0 {
            return Err(ModelError::Key {
                key: k.into(),
                message: format!("stiffness must be non-negative, found {v}"),
            });
        }
    }
    Ok(p)
}

/// The system of a `voronoi` configuration: parameters `gamma` and `dilation`, two translations.
pub fn voronoi_system(cfg: &Configuration) -> Result<System, ModelError> {
    let b = cfg.periodic_box.ok_or_else(|| ModelError::Key {
        key: "box".into(),
        message: "a Voronoi model needs a periodic box".into(),
    })?;
    let rings = neighbour_rings(&cfg.positions, &b)?;
    system_of(cfg, &b, &rings)
}

/// The system of the centres of `cfg` with the given neighbour rings.
pub fn system_of(
    cfg: &Configuration,
    b: &PeriodicBox,
    rings: &[Vec<Corner>],
) -> Result<System, ModelError> {
    let [k_a, k_p, a0, p0] = params(cfg)?;
    let n = cfg.n_points();
    let mut builder = System::builder(cfg.positions.clone(), 2);
    let lattice = builder.periodic_box(*b);
    let (gv, ev) = (lattice.gamma_var, lattice.dilation_var);
    let mut area = KernelSet::<VoronoiArea>::named("area");
    let mut per = KernelSet::<VoronoiPerimeter>::named("perimeter");
    for (i, ring) in rings.iter().enumerate() {
        let mut st = vec![2 * i, 2 * i + 1];
        st.extend(ring.iter().flat_map(|c| [2 * c.v, 2 * c.v + 1]));
        st.extend([gv, ev]);
        let shifts: Vec<[f64; 2]> =
            ring.iter().map(|c| [c.shift[0] as f64, c.shift[1] as f64]).collect();
        let (lx, ly) = (b.lx, b.ly);
        if k_a > 0.0 {
            let c = (2.0 * k_a).sqrt();
            area.push(&st, VoronoiAreaParams { shifts: shifts.clone(), lx, ly, a0, c })?;
        }
        let c = (2.0 * k_p).sqrt();
        per.push(&st, VoronoiPerimeterParams { shifts, lx, ly, p0, c })?;
    }
    if k_a > 0.0 {
        builder = builder.constraints(area);
    }
    let dof: Vec<Option<usize>> = (0..2 * n).map(Some).collect();
    Ok(builder.constraints(per).trivial_motions(translations(n, 2, &dof, 2 * n)).build()?)
}

/// The Voronoi cells of the centres as polygons of their corners (unwrapped next to each centre),
/// for pictures and checks.
pub fn cell_polygons(
    positions: &[f64],
    b: &PeriodicBox,
    rings: &[Vec<Corner>],
) -> Vec<Vec<[f64; 2]>> {
    let at = |c: &Corner| {
        let s = b.shift(c.shift[0], c.shift[1]);
        [positions[2 * c.v] + s[0], positions[2 * c.v + 1] + s[1]]
    };
    rings
        .iter()
        .enumerate()
        .map(|(i, ring)| {
            let r = [positions[2 * i], positions[2 * i + 1]];
            let m = ring.len();
            (0..m)
                .map(|k| {
                    let (p, q) = (at(&ring[k]), at(&ring[(k + 1) % m]));
                    let h = crate::delaunay::circumcentre((r[0], r[1]), (p[0], p[1]), (q[0], q[1]))
                        .unwrap_or((r[0], r[1]));
                    [h.0, h.1]
                })
                .collect()
        })
        .collect()
}
