//! Trivial (Euclidean) motions as vectors over the dofs.
//!
//! The model decides which apply: a periodic box allows the `dim` translations only; a free
//! framework allows translations and rotations (3 in 2D, 6 in 3D, fewer for degenerate point
//! sets). Pinned coordinates are not dofs and are dropped by `dof_of_coord`.

/// Uniform translations along each axis, over the dofs. `dof_of_coord[c]` is the dof of coordinate
/// c, or `None` if it is pinned. A translation that moves no dof is omitted.
pub fn translations(n_points: usize, dim: usize, dof_of_coord: &[Option<usize>], n_dof: usize) -> Vec<Vec<f64>> {
    let mut out = Vec::new();
    for axis in 0..dim {
        let mut v = vec![0.0; n_dof];
        let mut any = false;
        for p in 0..n_points {
            if let Some(d) = dof_of_coord[p * dim + axis] {
                v[d] = 1.0;
                any = true;
            }
        }
        if any {
            out.push(v);
        }
    }
    out
}

/// Infinitesimal rotations about the centroid: one in 2D (about z), three in 3D (about x, y, z).
/// Only meaningful for a free framework (no pinned points); the caller orthonormalises and drops
/// dependent ones (collinear points).
pub fn rotations(coords: &[f64], dim: usize) -> Vec<Vec<f64>> {
    let n = coords.len() / dim;
    let mut centroid = vec![0.0; dim];
    for p in 0..n {
        for a in 0..dim {
            centroid[a] += coords[p * dim + a] / n as f64;
        }
    }
    let axes: &[(usize, usize)] = match dim {
        2 => &[(0, 1)],
        3 => &[(1, 2), (2, 0), (0, 1)],
        _ => &[],
    };
    axes.iter()
        .map(|&(a, b)| {
            let mut v = vec![0.0; coords.len()];
            for p in 0..n {
                let ra = coords[p * dim + a] - centroid[a];
                let rb = coords[p * dim + b] - centroid[b];
                v[p * dim + a] = -rb;
                v[p * dim + b] = ra;
            }
            v
        })
        .collect()
}
