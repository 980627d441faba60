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
