//! Where a kernel's inputs sit in its stencil and its parameters in its parameter vector.
//!
//! Stencil: the inputs in declaration order, a `Point` 2 slots, a `Point3` 3, a scalar 1, the
//! polygon d per corner for corners of d = 2 (`Polygon`) or 3 (`Polygon3`) components (x, y [, z]
//! of corner 0, then corner 1, ...); the inputs after the polygon start d n slots later for n
//! corners. Parameters: declaration order, `f64` 1 value, `Point` 2, `Point3` 3, `Polygon` 2 per
//! corner, `Polygon3` 3 per corner, flat.

use rigidity_codegen::lower::{ParamRef, Slot};
use rigidity_codegen::spec::ParamKind;
use rigidity_codegen::tape::Tape;

/// The stencil and parameter layout of one kernel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) struct Layout {
    /// First slot of each input, not counting the polygon's corners.
    input_start: Vec<usize>,
    /// Whether each input comes after the polygon.
    after_polygon: Vec<bool>,
    /// First slot of the polygon.
    polygon: Option<usize>,
    /// Components of a corner (2 or 3; 2 without a polygon).
    pub corner_dim: usize,
    /// Slots of the inputs other than the polygon.
    pub fixed: usize,
    params: Vec<ParamKind>,
}

impl Layout {
    pub fn new(tape: &Tape) -> Self {
        let (mut start, mut after, mut polygon, mut fixed) = (Vec::new(), Vec::new(), None, 0);
        for (_, kind) in &tape.inputs {
            start.push(fixed);
            after.push(polygon.is_some());
            if kind.is_polygon() {
                polygon = Some(fixed);
            }
            fixed += kind.fixed_slots();
        }
        let params = tape.params.iter().map(|(_, k)| *k).collect();
        let corner_dim = tape.corner_dim().unwrap_or(2);
        Self { input_start: start, after_polygon: after, polygon, fixed, corner_dim, params }
    }

    /// The number of corners a stencil of `len` slots holds (`None` without a polygon), or why
    /// the length does not fit.
    pub fn corners(&self, len: usize) -> Result<Option<usize>, String> {
        let d = self.corner_dim;
        match self.polygon {
            None if len == self.fixed => Ok(None),
            None => Err(format!("the kernel reads exactly {}", self.fixed)),
            Some(_) if len >= self.fixed + 3 * d && (len - self.fixed) % d == 0 => {
                Ok(Some((len - self.fixed) / d))
            }
            Some(_) => Err(format!(
                "the kernel reads {} fixed slots and a polygon of at least 3 corners ({d} slots each)",
                self.fixed
            )),
        }
    }

    /// Parameter values per constraint for `nc` corners.
    pub fn param_len(&self, nc: usize) -> usize {
        self.params.iter().map(|k| k.len(nc)).sum()
    }

    /// Start of each parameter in the flat vector, for `nc` corners.
    pub fn param_starts(&self, nc: usize, out: &mut Vec<usize>) {
        out.clear();
        let mut at = 0;
        for k in &self.params {
            out.push(at);
            at += k.len(nc);
        }
    }

    /// The stencil slot of a variable that is not a sum's value, at corner `k` of `nc`.
    #[inline]
    pub fn slot(&self, s: Slot, k: usize, nc: usize) -> usize {
        match s {
            Slot::Fixed { input, comp } => {
                let corners = if self.after_polygon[input] { self.corner_dim * nc } else { 0 };
                self.input_start[input] + comp + corners
            }
            Slot::Corner { offset, comp } => {
                self.polygon.unwrap_or(0) + self.corner_dim * wrap(k, offset, nc) + comp
            }
            Slot::Sum(_) => usize::MAX,
        }
    }

    /// The index in a constraint's parameters of a parameter reference at corner `k` of `nc`,
    /// with `starts` from [`param_starts`](Self::param_starts); `None` for the corner count,
    /// which is not stored.
    #[inline]
    pub fn param(&self, p: ParamRef, starts: &[usize], k: usize, nc: usize) -> Option<usize> {
        match p {
            ParamRef::Scalar(i) => Some(starts[i]),
            ParamRef::Vector(i, c) => Some(starts[i] + c),
            ParamRef::Corner { param, offset, comp } => {
                Some(starts[param] + self.corner_dim * wrap(k, offset, nc) + comp)
            }
            ParamRef::CornerCount => None,
        }
    }

    /// The value of a parameter reference for one constraint, whose parameters are `params`.
    #[inline]
    pub fn param_value(&self, p: ParamRef, params: &[f64], starts: &[usize], nc: usize) -> f64 {
        self.param(p, starts, 0, nc).map_or(nc as f64, |i| params[i])
    }
}

/// (k + offset) mod nc.
#[inline]
pub(super) fn wrap(k: usize, offset: i64, nc: usize) -> usize {
    let m = k as i64 + offset;
    if (0..nc as i64).contains(&m) {
        m as usize
    } else {
        m.rem_euclid(nc.max(1) as i64) as usize
    }
}
