//! Bar frameworks (kind `framework`): f = |x_j - x_i| - L, E = sum f^2 / 2, in 2D or 3D with a free
//! boundary, or in a periodic 2D box; pinned points are not degrees of freedom.

use rigidity_core::constraint::spring::{dsl_spring_set, Spring};
use rigidity_core::system::motions::{euclidean_motions, translations};
use rigidity_core::{ConstraintSet, Local, LocalError, System};

use crate::error::ModelError;
use crate::format::config::{Configuration, Kind};

/// Bars in `dim` dimensions with a free boundary: f = |x_j - x_i| - L.
///
/// With d = x_j - x_i, l = |d| and n = d / l: df/dx_j = n = -df/dx_i, and the Hessian blocks are
/// +-K with K = (I - n n^T) / l.
#[derive(Debug, Clone)]
pub struct BarSet {
    dim: usize,
    stencils: Vec<Vec<usize>>,
    lengths: Vec<f64>,
}

impl BarSet {
    /// Bars between points `(i, j)` (coordinates `dim p..dim (p + 1)`), rest lengths `lengths`.
    pub fn new(dim: usize, bars: &[(usize, usize)], lengths: Vec<f64>) -> Self {
        let stencils = bars
            .iter()
            .map(|&(i, j)| {
                (0..dim).map(|a| dim * i + a).chain((0..dim).map(|a| dim * j + a)).collect()
            })
            .collect();
        Self { dim, stencils, lengths }
    }
}

impl ConstraintSet for BarSet {
    fn name(&self) -> &str {
        "bar"
    }
    fn len(&self) -> usize {
        self.stencils.len()
    }
    fn stencil(&self, a: usize) -> &[usize] {
        &self.stencils[a]
    }
    fn max_stencil(&self) -> usize {
        2 * self.dim
    }
    fn evaluate(&self, a: usize, q: &[f64], out: &mut Local<'_>) -> Result<(), LocalError> {
        let d = self.dim;
        let mut dv = [0.0; 3];
        for k in 0..d {
            dv[k] = q[d + k] - q[k];
        }
        let l = dv[..d].iter().map(|x| x * x).sum::<f64>().sqrt();
        out.value = l - self.lengths[a];
        if !out.wants_gradient() {
            return Ok(());
        }
        if l == 0.0 {
            return Err(LocalError::singular(
                Some(d),
                "zero-length bar: the derivative of |d| does not exist",
            ));
        }
        let n: Vec<f64> = dv[..d].iter().map(|x| x / l).collect();
        for k in 0..d {
            out.gradient[k] = -n[k];
            out.gradient[d + k] = n[k];
        }
        if out.wants_hessian() {
            let w = 2 * d;
            for r in 0..d {
                for c in 0..d {
                    let kk = ((r == c) as u8 as f64 - n[r] * n[c]) / l;
                    out.hessian[r * w + c] = kk;
                    out.hessian[(d + r) * w + d + c] = kk;
                    out.hessian[r * w + d + c] = -kk;
                    out.hessian[(d + r) * w + c] = -kk;
                }
            }
        }
        Ok(())
    }
}

/// The system of a `framework` configuration, with its trivial motions.
pub fn framework_system(cfg: &Configuration) -> Result<System, ModelError> {
    assert_eq!(cfg.kind, Kind::Framework);
    let dim = cfg.dim;
    let n = cfg.n_points();
    let lengths = match cfg.param_array("lengths")? {
        Some(l) => l,
        None => cfg
            .edges
            .iter()
            .map(|e| {
                let s =
                    cfg.periodic_box.map(|b| b.shift(e.shift[0], e.shift[1])).unwrap_or([0.0, 0.0]);
                (0..dim)
                    .map(|a| {
                        cfg.positions[dim * e.j + a] + if a < 2 { s[a] } else { 0.0 }
                            - cfg.positions[dim * e.i + a]
                    })
                    .map(|x| x * x)
                    .sum::<f64>()
                    .sqrt()
            })
            .collect(),
    };
    let mut pinned = vec![false; cfg.positions.len()];
    for &p in &cfg.pinned {
        for a in 0..dim {
            pinned[dim * p + a] = true;
        }
    }
    let mut b = System::builder(cfg.positions.clone(), dim);
    for &p in &cfg.pinned {
        b = b.pin_point(p)?;
    }
    let motions = match cfg.periodic_box {
        None => {
            let bars: Vec<(usize, usize)> = cfg.edges.iter().map(|e| (e.i, e.j)).collect();
            b = b.constraints(BarSet::new(dim, &bars, lengths));
            euclidean_motions(&cfg.positions, dim, &pinned)?
        }
        Some(bx) => {
            let lattice = b.periodic_box(bx);
            let springs: Vec<Spring> = cfg
                .edges
                .iter()
                .zip(&lengths)
                .map(|(e, &l)| Spring { i: e.i, j: e.j, shift: e.shift, rest_length: l })
                .collect();
            // k_l = 1/2 makes f = |d| - L.
            b = b.constraints(dsl_spring_set(&springs, lattice, 0.5));
            let mut dof = vec![None; pinned.len()];
            let mut k = 0;
            for (c, &p) in pinned.iter().enumerate() {
                if !p {
                    dof[c] = Some(k);
                    k += 1;
                }
            }
            if cfg.pinned.is_empty() {
                translations(n, dim, &dof, k)
            } else {
                Vec::new()
            }
        }
    };
    Ok(b.trivial_motions(motions).build()?)
}
