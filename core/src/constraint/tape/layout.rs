//! Where a kernel's inputs sit in its stencil and its parameters in its parameter vector.
//!
//! Stencil: the inputs in declaration order, a `Point` 2 slots, a `Point3` 3, a scalar 1, a
//! polygon d per corner for corners of d = 2 (`Polygon`) or 3 (`Polygon3`) components (x, y [, z]
//! of corner 0, then corner 1, ...); an input after polygons of n_1, n_2, ... corners starts
//! d_1 n_1 + d_2 n_2 + ... slots later. Parameters: declaration order, `f64` 1 value, `Point` 2,
//! `Point3` 3, `Polygon` 2 per corner of the polygon it follows, `Polygon3` 3 per corner, flat.
//!
//! Corner counts are given per polygon, in the order of the polygon inputs (`nc[p]` for the
//! p-th polygon); a sum's corner slots are those of its polygon, and its corner count `n` is that
//! polygon's.

use rigidity_codegen::lower::{ParamRef, Slot};
use rigidity_codegen::spec::ParamKind;
use rigidity_codegen::tape::Tape;

/// The stencil and parameter layout of one kernel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) struct Layout {
    /// First slot of each input, not counting the polygons' corners.
    input_start: Vec<usize>,
    /// How many polygons come before each input (its start moves by their corners' slots).
    before: Vec<usize>,
    /// Each polygon's input index and corner components (2 or 3).
    polygons: Vec<(usize, usize)>,
    /// Slots of the inputs other than the polygons.
    pub fixed: usize,
    params: Vec<ParamKind>,
    /// The polygon (its place among the polygons) each parameter follows, per-corner ones only.
    param_polygon: Vec<Option<usize>>,
    /// The polygon of each sum.
    sum_polygon: Vec<usize>,
    /// Every (polygon, corner offset) a sum's term reads a corner variable at, each once, in the
    /// order of the sums.
    pub var_keys: Vec<(usize, i64)>,
    /// Every (per-corner parameter, corner offset) a sum's term reads, each once.
    pub param_keys: Vec<(usize, i64)>,
}

impl Layout {
    pub fn new(tape: &Tape) -> Self {
        let (mut start, mut before, mut polygons, mut fixed) =
            (Vec::new(), Vec::new(), Vec::new(), 0);
        for (i, (_, kind)) in tape.inputs.iter().enumerate() {
            start.push(fixed);
            before.push(polygons.len());
            if let Some(d) = kind.corner_dim() {
                polygons.push((i, d));
            }
            fixed += kind.fixed_slots();
        }
        let place =
            |input: usize| polygons.iter().position(|&(i, _)| i == input).expect("a polygon");
        let params = tape.params.iter().map(|(_, k)| *k).collect();
        let param_polygon = tape.param_polygon.iter().map(|p| p.map(place)).collect();
        let sum_polygon: Vec<usize> = tape.sum_polygon.iter().map(|&i| place(i)).collect();
        let (mut var_keys, mut param_keys) = (Vec::new(), Vec::new());
        for (w, &p) in tape.sums.iter().zip(&sum_polygon) {
            for v in &w.vars {
                if let Slot::Corner { offset, .. } = *v {
                    if !var_keys.contains(&(p, offset)) {
                        var_keys.push((p, offset));
                    }
                }
            }
            for r in &w.params {
                if let ParamRef::Corner { param, offset, .. } = *r {
                    if !param_keys.contains(&(param, offset)) {
                        param_keys.push((param, offset));
                    }
                }
            }
        }
        Self {
            input_start: start,
            before,
            polygons,
            fixed,
            params,
            param_polygon,
            sum_polygon,
            var_keys,
            param_keys,
        }
    }

    /// The number of polygon inputs.
    pub fn polygon_count(&self) -> usize {
        self.polygons.len()
    }

    /// The polygon (its place among the polygons) whose corners sum `j` reads.
    #[inline]
    pub fn sum_polygon(&self, j: usize) -> usize {
        self.sum_polygon[j]
    }

    /// The polygon (its place among the polygons) per-corner parameter `i` follows.
    #[inline]
    pub fn param_polygon(&self, i: usize) -> Option<usize> {
        self.param_polygon[i]
    }

    /// Components of polygon `p`'s corners.
    #[inline]
    pub fn corner_dim(&self, p: usize) -> usize {
        self.polygons[p].1
    }

    /// The number of corners a stencil of `len` slots holds when the kernel reads one polygon
    /// (`None` without a polygon), or why the length does not fit. With several polygons the
    /// counts cannot be read off the length: see [`check_corners`](Self::check_corners).
    pub fn corners(&self, len: usize) -> Result<Option<usize>, String> {
        match self.polygons[..] {
            [] if len == self.fixed => Ok(None),
            [] => Err(format!("the kernel reads exactly {}", self.fixed)),
            [(_, d)] if len >= self.fixed + 3 * d && (len - self.fixed) % d == 0 => {
                Ok(Some((len - self.fixed) / d))
            }
            [(_, d)] => Err(format!(
                "the kernel reads {} fixed slots and a polygon of at least 3 corners ({d} slots each)",
                self.fixed
            )),
            _ => Err(format!(
                "the kernel reads {} polygons, whose corner counts must be given",
                self.polygons.len()
            )),
        }
    }

    /// That `nc` gives one count of at least 3 per polygon and a stencil of `len` slots holds
    /// exactly those corners.
    pub fn check_corners(&self, len: usize, nc: &[usize]) -> Result<(), String> {
        if nc.len() != self.polygons.len() {
            return Err(format!(
                "{} corner counts given, and the kernel reads {} polygons",
                nc.len(),
                self.polygons.len()
            ));
        }
        if let Some(p) = nc.iter().position(|&c| c < 3) {
            return Err(format!("polygon {p} has {} corners, fewer than 3", nc[p]));
        }
        let want = self.stencil_len(nc);
        if len != want {
            return Err(format!(
                "the kernel reads {} fixed slots and polygons of {nc:?} corners: {want} slots",
                self.fixed
            ));
        }
        Ok(())
    }

    /// The stencil length for polygons of `nc` corners.
    pub fn stencil_len(&self, nc: &[usize]) -> usize {
        self.fixed + self.polygons.iter().zip(nc).map(|(&(_, d), &c)| d * c).sum::<usize>()
    }

    /// The corners of the parameter `i`'s polygon (0 for a parameter of one value).
    #[inline]
    fn param_corners(&self, i: usize, nc: &[usize]) -> usize {
        self.param_polygon[i].map_or(0, |p| nc[p])
    }

    /// Parameter values per constraint for polygons of `nc` corners.
    pub fn param_len(&self, nc: &[usize]) -> usize {
        (0..self.params.len()).map(|i| self.params[i].len(self.param_corners(i, nc))).sum()
    }

    /// Start of each parameter in the flat vector, for polygons of `nc` corners.
    pub fn param_starts(&self, nc: &[usize], out: &mut Vec<usize>) {
        out.clear();
        let mut at = 0;
        for (i, k) in self.params.iter().enumerate() {
            out.push(at);
            at += k.len(self.param_corners(i, nc));
        }
    }

    /// The first slot of every input for polygons of `nc` corners.
    pub fn input_starts(&self, nc: &[usize]) -> Vec<usize> {
        (0..self.input_start.len()).map(|i| self.start(i, nc)).collect()
    }

    /// The first slot of input `input` for polygons of `nc` corners.
    #[inline(always)]
    fn start(&self, input: usize, nc: &[usize]) -> usize {
        let moved: usize =
            self.polygons[..self.before[input]].iter().zip(nc).map(|(&(_, d), &c)| d * c).sum();
        self.input_start[input] + moved
    }

    /// The stencil slot of a variable that is not a sum's value, at corner `k` of polygon
    /// `poly` (the sum's; ignored for a fixed slot), for polygons of `nc` corners.
    #[inline(always)]
    pub fn slot(&self, s: Slot, poly: usize, k: usize, nc: &[usize]) -> usize {
        match s {
            Slot::Fixed { input, comp } => self.start(input, nc) + comp,
            Slot::Corner { offset, comp } => {
                let (input, d) = self.polygons[poly];
                self.start(input, nc) + d * wrap(k, offset, nc[poly]) + comp
            }
            Slot::Sum(_) => usize::MAX,
        }
    }

    /// The index in a constraint's parameters of a parameter reference at corner `k` of its
    /// polygon, with `starts` from [`param_starts`](Self::param_starts); `None` for the corner
    /// count, which is not stored.
    #[inline(always)]
    pub fn param(&self, p: ParamRef, starts: &[usize], k: usize, nc: &[usize]) -> Option<usize> {
        match p {
            ParamRef::Scalar(i) => Some(starts[i]),
            ParamRef::Vector(i, c) => Some(starts[i] + c),
            ParamRef::Corner { param, offset, comp } => {
                let poly = self.param_polygon[param].expect("a per-corner parameter's polygon");
                let d = self.polygons[poly].1;
                Some(starts[param] + d * wrap(k, offset, nc[poly]) + comp)
            }
            ParamRef::CornerCount => None,
        }
    }

    /// The value of a parameter reference for one constraint, whose parameters are `params`,
    /// in a graph over polygon `poly` (a sum's, or the only one): `n` is its corner count.
    #[inline(always)]
    pub fn param_value(
        &self,
        p: ParamRef,
        params: &[f64],
        starts: &[usize],
        poly: usize,
        nc: &[usize],
    ) -> f64 {
        self.param(p, starts, 0, nc)
            .map_or_else(|| nc.get(poly).map_or(0.0, |&c| c as f64), |i| params[i])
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
