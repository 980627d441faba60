//! Trivial (Euclidean) motions as vectors over the dofs.
//!
//! The model decides which apply: a periodic box allows the `dim` translations only; a free
//! framework allows translations and rotations (3 in 2D, 6 in 3D, fewer for degenerate point
//! sets). Pinned coordinates are not dofs and are dropped by `dof_of_coord`.

/// Uniform translations along each axis, over the dofs. `dof_of_coord[c]` is the dof of coordinate
/// c, or `None` if it is pinned. A translation that moves no dof is omitted.
pub fn translations(
    n_points: usize,
    dim: usize,
    dof_of_coord: &[Option<usize>],
    n_dof: usize,
) -> Vec<Vec<f64>> {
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

/// The Euclidean motions of a point set that keep the pinned coordinates fixed, over the dofs,
/// orthonormalised: translations and rotations about the centroid (3 in 2D, 6 in 3D for a free
/// set), restricted to the combinations that do not move a pinned coordinate, with the dependent
/// ones dropped (points on a line in 3D lose the rotation about the line).
///
/// `pinned[c]` says whether coordinate c is pinned; the dofs are the unpinned coordinates in order.
pub fn euclidean_motions(
    coords: &[f64],
    dim: usize,
    pinned: &[bool],
) -> crate::Result<Vec<Vec<f64>>> {
    let n = coords.len();
    let mut gens: Vec<Vec<f64>> =
        (0..dim).map(|a| (0..n).map(|c| if c % dim == a { 1.0 } else { 0.0 }).collect()).collect();
    gens.extend(rotations(coords, dim));
    let g = gens.len();
    // Combinations c with sum_k c_k gens_k vanishing on every pinned coordinate.
    let pinned_rows: Vec<usize> = (0..n).filter(|&c| pinned[c]).collect();
    let a = faer::Mat::from_fn(pinned_rows.len(), g, |i, k| gens[k][pinned_rows[i]]);
    let combos: Vec<Vec<f64>> = if pinned_rows.is_empty() {
        (0..g).map(|k| (0..g).map(|j| if j == k { 1.0 } else { 0.0 }).collect()).collect()
    } else {
        let ata = a.transpose() * &a;
        let e = crate::linalg::eigen::eigh(ata.as_ref(), true, "the pinned Euclidean motions")?;
        let scale = e.values.last().copied().unwrap_or(0.0).max(1.0);
        let v = e.vectors.unwrap();
        (0..g)
            .filter(|&k| e.values[k] < 1e-12 * scale)
            .map(|k| (0..g).map(|j| v[(j, k)]).collect())
            .collect()
    };
    let free: Vec<usize> = (0..n).filter(|&c| !pinned[c]).collect();
    let m = faer::Mat::from_fn(free.len(), combos.len(), |i, j| {
        (0..g).map(|k| combos[j][k] * gens[k][free[i]]).sum()
    });
    let basis = crate::linalg::eigen::orthonormal_basis(m.as_ref(), 1e-10)?;
    Ok((0..basis.ncols()).map(|j| crate::linalg::eigen::column(basis.as_ref(), j)).collect())
}
