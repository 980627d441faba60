//! Hand-written cell area and perimeter: the baseline the DSL's generated cell code is checked and
//! timed against. Same stencil and conventions as [`crate::model::constraints::CellArea`] and
//! [`crate::model::constraints::CellPerimeter`].
//!
//! With corners c_k = x_k + (sx_k lx + sy_k gamma ly, sy_k ly) and s = 1 + eps:
//! A = (s^2 / 2) sum_k c_k x c_{k+1}, P = s sum_k |c_{k+1} - c_k|. Derivatives are taken with
//! respect to the corners first; gamma enters through dc_k.x/dgamma = sy_k ly.

use rigidity_core::{ConstraintSet, Local, LocalError, Stencils};

/// Which cell constraint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellKind {
    /// f = c (A - target).
    Area,
    /// f = c (P - target).
    Perimeter,
}

/// Hand-written cell constraints.
#[derive(Debug, Clone)]
pub struct HandCells {
    kind: CellKind,
    stencils: Stencils,
    shifts: Vec<Vec<[f64; 2]>>,
    lx: f64,
    ly: f64,
    target: f64,
    c: f64,
}

impl HandCells {
    /// An empty set.
    pub fn new(kind: CellKind, lx: f64, ly: f64, target: f64, c: f64) -> Self {
        Self { kind, stencils: Stencils::new(), shifts: Vec::new(), lx, ly, target, c }
    }

    /// Add a cell: stencil (corner coordinates, gamma, eps) and its corners' image shifts.
    pub fn push(&mut self, stencil: &[usize], shifts: Vec<[f64; 2]>) {
        self.stencils.push(stencil);
        self.shifts.push(shifts);
    }
}

impl ConstraintSet for HandCells {
    fn name(&self) -> &str {
        match self.kind {
            CellKind::Area => "area",
            CellKind::Perimeter => "perimeter",
        }
    }
    fn len(&self) -> usize {
        self.shifts.len()
    }
    fn stencil(&self, a: usize) -> &[usize] {
        self.stencils.get(a)
    }

    fn evaluate(&self, a: usize, q: &[f64], out: &mut Local<'_>) -> Result<(), LocalError> {
        let sh = &self.shifts[a];
        let n = sh.len();
        if q.len() != 2 * n + 2 {
            return Err(LocalError::singular(None, "stencil does not match the shifts"));
        }
        if n > 32 {
            return Err(LocalError::singular(None, "more than 32 corners"));
        }
        let (gamma, s) = (q[2 * n], 1.0 + q[2 * n + 1]);
        let mut cell = Cell { n, sh, s, cx: [0.0; 32], cy: [0.0; 32] };
        for k in 0..n {
            cell.cx[k] = q[2 * k] + sh[k][0] * self.lx + sh[k][1] * gamma * self.ly;
            cell.cy[k] = q[2 * k + 1] + sh[k][1] * self.ly;
        }
        match self.kind {
            CellKind::Area => self.area(&cell, out),
            CellKind::Perimeter => self.perimeter(&cell, out),
        }
    }
}

/// One cell's corners c_k in the sheared box, with s = 1 + eps. Its stencil has len = 2 n + 2
/// slots: the corners, then gamma (slot 2 n) and eps (slot 2 n + 1).
struct Cell<'a> {
    n: usize,
    sh: &'a [[f64; 2]],
    s: f64,
    cx: [f64; 32],
    cy: [f64; 32],
}

impl Cell<'_> {
    /// Stencil length, and the gamma and eps slots.
    fn slots(&self) -> (usize, usize, usize) {
        (2 * self.n + 2, 2 * self.n, 2 * self.n + 1)
    }
}

impl HandCells {
    /// f = c (s^2 A - target) and its derivatives.
    fn area(&self, cell: &Cell<'_>, out: &mut Local<'_>) -> Result<(), LocalError> {
        let Cell { n, sh, s, cx, cy } = cell;
        let (n, s, ly, c) = (*n, *s, self.ly, self.c);
        let (len, gi, ei) = cell.slots();
        let mut twice = 0.0;
        for k in 0..n {
            let l = (k + 1) % n;
            twice += cx[k] * cy[l] - cy[k] * cx[l];
        }
        let a_c = 0.5 * twice;
        out.value = c * (s * s * a_c - self.target);
        if !out.wants_gradient() {
            return Ok(());
        }
        let w = c * s * s;
        let mut dgam = 0.0;
        for k in 0..n {
            let (p, l) = ((k + n - 1) % n, (k + 1) % n);
            let ax = 0.5 * (cy[l] - cy[p]);
            let ay = 0.5 * (cx[p] - cx[l]);
            out.gradient[2 * k] = w * ax;
            out.gradient[2 * k + 1] = w * ay;
            dgam += ax * sh[k][1] * ly;
        }
        out.gradient[gi] = w * dgam;
        out.gradient[ei] = 2.0 * c * s * a_c;
        if !out.wants_hessian() {
            return Ok(());
        }
        let h = &mut *out.hessian;
        let half = 0.5 * w;
        for k in 0..n {
            let l = (k + 1) % n;
            // d2(c_k x c_l)/dx_k dy_l = 1, d2/dy_k dx_l = -1.
            let (xk, yk, xl, yl) = (2 * k, 2 * k + 1, 2 * l, 2 * l + 1);
            h[xk * len + yl] += half;
            h[yl * len + xk] += half;
            h[yk * len + xl] -= half;
            h[xl * len + yk] -= half;
            // gamma through c.x: d2/dgamma dy_l = sy_k ly, d2/dgamma dy_k = -sy_l ly, and
            // d2/dgamma2 = 0 (c_k.x c_l.y is linear in each corner).
            let (gk, gl) = (sh[k][1] * ly, sh[l][1] * ly);
            h[gi * len + yl] += half * gk;
            h[yl * len + gi] += half * gk;
            h[gi * len + yk] -= half * gl;
            h[yk * len + gi] -= half * gl;
        }
        // gamma-gamma: c_k.x c_l.y - c_k.y c_l.x is linear in gamma (only the x components move
        // with it), so d2/dgamma2 = 0.
        // eps: d/deps of s^2 g = 2 s g; d2/deps2 = 2 g; d2/deps dq = 2 s dg/dq.
        for j in 0..ei {
            let v = 2.0 * out.gradient[j] / s;
            h[ei * len + j] = v;
            h[j * len + ei] = v;
        }
        h[ei * len + ei] = 2.0 * c * a_c;
        Ok(())
    }

    /// f = c (s P - target) and its derivatives.
    fn perimeter(&self, cell: &Cell<'_>, out: &mut Local<'_>) -> Result<(), LocalError> {
        let Cell { n, sh, s, cx, cy } = cell;
        let (n, s, ly, c) = (*n, *s, self.ly, self.c);
        let (len, gi, ei) = cell.slots();
        let mut per = 0.0;
        let (mut ex, mut ey, mut el) = ([0.0f64; 32], [0.0f64; 32], [0.0f64; 32]);
        for k in 0..n {
            let l = (k + 1) % n;
            ex[k] = cx[l] - cx[k];
            ey[k] = cy[l] - cy[k];
            el[k] = (ex[k] * ex[k] + ey[k] * ey[k]).sqrt();
            per += el[k];
        }
        out.value = c * (s * per - self.target);
        if !out.wants_gradient() {
            return Ok(());
        }
        let w = c * s;
        let mut dgam = 0.0;
        for k in 0..n {
            if el[k] == 0.0 {
                return Err(LocalError::singular(Some(2 * k), "zero-length cell edge"));
            }
            let l = (k + 1) % n;
            let (ux, uy) = (ex[k] / el[k], ey[k] / el[k]);
            out.gradient[2 * l] += w * ux;
            out.gradient[2 * l + 1] += w * uy;
            out.gradient[2 * k] -= w * ux;
            out.gradient[2 * k + 1] -= w * uy;
            dgam += ux * (sh[l][1] - sh[k][1]) * ly;
        }
        out.gradient[gi] = w * dgam;
        out.gradient[ei] = c * per;
        if !out.wants_hessian() {
            return Ok(());
        }
        let h = &mut *out.hessian;
        for k in 0..n {
            let l = (k + 1) % n;
            let (ux, uy) = (ex[k] / el[k], ey[k] / el[k]);
            // K = (I - u u^T) / |e| on the edge vector e = c_l - c_k.
            let kxx = w * (1.0 - ux * ux) / el[k];
            let kxy = w * (-ux * uy) / el[k];
            let kyy = w * (1.0 - uy * uy) / el[k];
            // Slots: e.x = x_l - x_k + dg gamma (dg = de.x/dgamma), e.y = y_l - y_k.
            let dg = (sh[l][1] - sh[k][1]) * ly;
            let sx = [(2 * l, 1.0), (2 * k, -1.0), (gi, dg)];
            let sy = [(2 * l + 1, 1.0), (2 * k + 1, -1.0)];
            for &(a, fa) in &sx {
                for &(b, fb) in &sx {
                    h[a * len + b] += kxx * fa * fb;
                }
                for &(b, fb) in &sy {
                    h[a * len + b] += kxy * fa * fb;
                    h[b * len + a] += kxy * fa * fb;
                }
            }
            for &(a, fa) in &sy {
                for &(b, fb) in &sy {
                    h[a * len + b] += kyy * fa * fb;
                }
            }
        }
        for j in 0..ei {
            let v = out.gradient[j] / s;
            h[ei * len + j] = v;
            h[j * len + ei] = v;
        }
        h[ei * len + ei] = 0.0;
        Ok(())
    }
}
