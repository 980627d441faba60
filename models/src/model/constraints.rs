//! The built-in constraints of the paper's models, in the constraint DSL.
//!
//! Periodic images follow docs/FORMAT.md: a point x_v seen through image shift (sx, sy) sits at
//! x_v + (sx lx + sy gamma ly, sy ly); every length is then scaled by (1 + eps), the affine dilation
//! whose derivative gives the pressure. gamma and eps are stencil variables, so the shear and
//! dilation blocks come out of the same generated code as the Hessian.

use rigidity_core::constraint;

/// A cell's area A by the shoelace sum over its counterclockwise corners, as the constraint
/// f = c (A - a0) (c = sqrt(k_a)). Stencil: the corners' (x, y), then gamma, then eps.
#[constraint]
pub fn cell_area(
    p: Polygon,
    gamma: f64,
    eps: f64,
    #[param] shifts: Polygon,
    #[param] lx: f64,
    #[param] ly: f64,
    #[param] a0: f64,
    #[param] c: f64,
) -> f64 {
    let s = 1.0 + eps;
    let twice = sum(k, {
        let a = p[k] + vec2(shifts[k].x * lx + shifts[k].y * gamma * ly, shifts[k].y * ly);
        let b = p[k + 1]
            + vec2(shifts[k + 1].x * lx + shifts[k + 1].y * gamma * ly, shifts[k + 1].y * ly);
        cross(a, b)
    });
    c * (0.5 * twice * s * s - a0)
}

/// A cell's perimeter P, as the constraint f = c (P - p0) (c = sqrt(k_p)). Stencil as
/// [`CellArea`].
#[constraint]
pub fn cell_perimeter(
    p: Polygon,
    gamma: f64,
    eps: f64,
    #[param] shifts: Polygon,
    #[param] lx: f64,
    #[param] ly: f64,
    #[param] p0: f64,
    #[param] c: f64,
) -> f64 {
    let per = sum(k, {
        let dsx = shifts[k + 1].x - shifts[k].x;
        let dsy = shifts[k + 1].y - shifts[k].y;
        norm(p[k + 1] - p[k] + vec2(dsx * lx + dsy * gamma * ly, dsy * ly))
    });
    c * (per * (1.0 + eps) - p0)
}

/// The shape index P / sqrt(A) - s0 of a cell: an outer expression of two sums. Stencil as
/// [`CellArea`].
#[constraint]
pub fn cell_shape_index(
    p: Polygon,
    gamma: f64,
    eps: f64,
    #[param] shifts: Polygon,
    #[param] lx: f64,
    #[param] ly: f64,
    #[param] s0: f64,
) -> f64 {
    let twice = sum(k, {
        let a = p[k] + vec2(shifts[k].x * lx + shifts[k].y * gamma * ly, shifts[k].y * ly);
        let b = p[k + 1]
            + vec2(shifts[k + 1].x * lx + shifts[k + 1].y * gamma * ly, shifts[k + 1].y * ly);
        cross(a, b)
    });
    let per = sum(k, {
        let dsx = shifts[k + 1].x - shifts[k].x;
        let dsy = shifts[k + 1].y - shifts[k].y;
        norm(p[k + 1] - p[k] + vec2(dsx * lx + dsy * gamma * ly, dsy * ly))
    });
    per / sqrt(0.5 * twice) - s0
}

/// The overlap of two disks, f = c (1 - rho / sigma) with rho their centre distance through the
/// image `shift` and sigma = r_i + r_j (c = sqrt(k)). Stencil (x_i, y_i, x_j, y_j, gamma, eps).
#[constraint]
pub fn disk_overlap(
    xi: Point,
    xj: Point,
    gamma: f64,
    eps: f64,
    #[param] shift: Point,
    #[param] lx: f64,
    #[param] ly: f64,
    #[param] sigma: f64,
    #[param] c: f64,
) -> f64 {
    let d = (xj - xi + vec2(shift.x * lx + shift.y * gamma * ly, shift.y * ly)) * (1.0 + eps);
    c * (1.0 - norm(d) / sigma)
}

/// The area A of the Voronoi cell of centre r, as the constraint f = c (A - a0) (c = sqrt(2 k_a)).
/// The neighbours nb go round r counterclockwise, each seen through its image shift; the cell's
/// corner k is the circumcentre h_k of (r, nb[k], nb[k + 1]), which relative to r is
/// h = (w_y |u|^2 - u_y |w|^2, u_x |w|^2 - w_x |u|^2) / (2 u x w) for u = nb[k] - r and
/// w = nb[k + 1] - r (the solution of 2 h.u = |u|^2, 2 h.w = |w|^2), and A = sum h_k x h_(k+1) / 2.
/// Stencil: r, the neighbours, gamma, eps.
#[constraint]
pub fn voronoi_area(
    r: Point,
    nb: Polygon,
    gamma: f64,
    eps: f64,
    #[param] shifts: Polygon,
    #[param] lx: f64,
    #[param] ly: f64,
    #[param] a0: f64,
    #[param] c: f64,
) -> f64 {
    let twice = sum(k, {
        let u = nb[k] + vec2(shifts[k].x * lx + shifts[k].y * gamma * ly, shifts[k].y * ly) - r;
        let w = nb[k + 1]
            + vec2(shifts[k + 1].x * lx + shifts[k + 1].y * gamma * ly, shifts[k + 1].y * ly)
            - r;
        let z = nb[k + 2]
            + vec2(shifts[k + 2].x * lx + shifts[k + 2].y * gamma * ly, shifts[k + 2].y * ly)
            - r;
        let h1 = vec2(w.y * norm2(u) - u.y * norm2(w), u.x * norm2(w) - w.x * norm2(u))
            / (2.0 * cross(u, w));
        let h2 = vec2(z.y * norm2(w) - w.y * norm2(z), w.x * norm2(z) - z.x * norm2(w))
            / (2.0 * cross(w, z));
        cross(h1, h2)
    });
    let s = 1.0 + eps;
    c * (0.5 * twice * s * s - a0)
}

/// The perimeter P of the Voronoi cell of centre r, as the constraint f = c (P - p0)
/// (c = sqrt(2 k_p)), the sum of |h_(k+1) - h_k| over the corners of [`VoronoiArea`]. Stencil as
/// [`VoronoiArea`].
#[constraint]
pub fn voronoi_perimeter(
    r: Point,
    nb: Polygon,
    gamma: f64,
    eps: f64,
    #[param] shifts: Polygon,
    #[param] lx: f64,
    #[param] ly: f64,
    #[param] p0: f64,
    #[param] c: f64,
) -> f64 {
    let per = sum(k, {
        let u = nb[k] + vec2(shifts[k].x * lx + shifts[k].y * gamma * ly, shifts[k].y * ly) - r;
        let w = nb[k + 1]
            + vec2(shifts[k + 1].x * lx + shifts[k + 1].y * gamma * ly, shifts[k + 1].y * ly)
            - r;
        let z = nb[k + 2]
            + vec2(shifts[k + 2].x * lx + shifts[k + 2].y * gamma * ly, shifts[k + 2].y * ly)
            - r;
        let h1 = vec2(w.y * norm2(u) - u.y * norm2(w), u.x * norm2(w) - w.x * norm2(u))
            / (2.0 * cross(u, w));
        let h2 = vec2(z.y * norm2(w) - w.y * norm2(z), w.x * norm2(z) - z.x * norm2(w))
            / (2.0 * cross(w, z));
        norm(h2 - h1)
    });
    c * (per * (1.0 + eps) - p0)
}
