//! The sparsity pattern shared by R, R^T R, P and H, and where each entry's local
//! contributions sit in an evaluation's buffers.
//!
//! R has one entry per (constraint, dof of its stencil); H = R^T R + P one per pair of dofs that
//! share a stencil. Each entry keeps the list of its contributions in row order, so that every
//! assembled value is the same sum in the same order for any number of threads.

use rayon::prelude::*;

use super::layout::Layout;
use crate::constraint::ConstraintSet;

/// Largest stencil the assembly supports (local indices are packed in 8 bits).
pub const MAX_STENCIL: usize = 256;

/// Below this many items a loop runs on the calling thread. Handing a job to rayon's pool from
/// outside it puts the caller to sleep until the pool is done, two context switches that cost
/// more than a small system's whole evaluation: for a 1500-spring network, 3 such hand-overs per
/// gradient made a FIRE step several times slower than its arithmetic.
const SEQUENTIAL_BELOW: usize = 1 << 15;

/// Whether a loop over `len` items is worth running on the pool.
pub(crate) fn parallel(len: usize) -> bool {
    len >= SEQUENTIAL_BELOW
}

#[inline]
fn pack(r: usize, k: usize, l: usize) -> u64 {
    ((r as u64) << 16) | ((k as u64) << 8) | l as u64
}

#[inline]
fn unpack(c: u64) -> (usize, usize, usize) {
    ((c >> 16) as usize, ((c >> 8) & 0xff) as usize, (c & 0xff) as usize)
}

/// Sparsity patterns of R and H, and where each entry's contributions live in an
/// [`Evaluation`]'s buffers.
#[derive(Debug, Clone)]
pub(crate) struct Pattern {
    pub r_col_ptr: Vec<usize>,
    pub r_row_idx: Vec<usize>,
    r_contrib_ptr: Vec<usize>,
    r_contrib: Vec<usize>,
    /// When every entry of R has exactly one contribution (no stencil names a dof twice) and the
    /// indices fit in 32 bits: entry e's contribution slot and row, side by side. R^T y, once
    /// per FIRE step, then reads 8 bytes of index per entry instead of 32.
    r_single: Option<Vec<[u32; 2]>>,
    /// With `r_single`: every entry's (contribution slot, column, row), in slot order, for R^T y
    /// as one pass over the constraints' gradients (see [`Self::r_transpose_times_local`]).
    r_scatter: Option<Vec<[u32; 3]>>,
    pub h_col_ptr: Vec<usize>,
    pub h_row_idx: Vec<usize>,
    h_contrib_ptr: Vec<usize>,
    h_contrib: Vec<u64>,
    /// (row, stencil slot, parameter) for every stencil entry that is a parameter, in row order.
    pub param_slots: Vec<(usize, usize, usize)>,
}

impl Pattern {
    pub(crate) fn build(layout: &Layout, sets: &[Box<dyn ConstraintSet>]) -> Self {
        let n = layout.n_dof();
        // Each row's dof slots: (slot, dof).
        let rows: Vec<(usize, usize)> = sets
            .iter()
            .enumerate()
            .flat_map(|(s, set)| (0..set.len()).map(move |a| (s, a)))
            .collect();
        let dof_slots = |r: usize| {
            let (s, a) = rows[r];
            sets[s]
                .stencil(a)
                .iter()
                .enumerate()
                .filter_map(|(k, &v)| layout.dof_of_var(v).map(|d| (k, d)))
        };
        let m = rows.len();

        // R: column counts, then fill in row order (rows within a column come out sorted).
        let mut r_count = vec![0usize; n + 1];
        let mut h_count = vec![0usize; n + 1];
        let mut param_slots = Vec::new();
        for r in 0..m {
            let k = dof_slots(r).count();
            for (_, d) in dof_slots(r) {
                r_count[d + 1] += 1;
                h_count[d + 1] += k;
            }
            let (s, a) = rows[r];
            for (slot, &v) in sets[s].stencil(a).iter().enumerate() {
                if let Some(p) = layout.param_of_var(v) {
                    param_slots.push((r, slot, p));
                }
            }
        }
        for d in 0..n {
            r_count[d + 1] += r_count[d];
            h_count[d + 1] += h_count[d];
        }
        let mut r_entries = vec![(0usize, 0usize); r_count[n]];
        let mut h_entries = vec![(0usize, 0u64); h_count[n]];
        let mut r_next = r_count.clone();
        let mut h_next = h_count.clone();
        for r in 0..m {
            let g0 = layout.grad_offset[r];
            for (l, dl) in dof_slots(r) {
                r_entries[r_next[dl]] = (r, g0 + l);
                r_next[dl] += 1;
                for (k, dk) in dof_slots(r) {
                    h_entries[h_next[dl]] = (dk, pack(r, k, l));
                    h_next[dl] += 1;
                }
            }
        }
        // H: sort each column by row, stably (contributions stay in row order), in parallel.
        {
            let mut cols: Vec<&mut [(usize, u64)]> = Vec::with_capacity(n);
            let mut rest = &mut h_entries[..];
            for d in 0..n {
                let (c, r) = core::mem::take(&mut rest).split_at_mut(h_count[d + 1] - h_count[d]);
                cols.push(c);
                rest = r;
            }
            cols.into_par_iter().with_min_len(256).for_each(|c| c.sort_by_key(|e| e.0));
        }
        let (r_col_ptr, r_row_idx, r_contrib_ptr, r_contrib) = compress(n, &r_count, &r_entries);
        let (h_col_ptr, h_row_idx, h_contrib_ptr, h_contrib) = compress(n, &h_count, &h_entries);
        let fits = |x: usize| u32::try_from(x).is_ok();
        let single = r_contrib.len() == r_row_idx.len()
            && r_contrib.iter().all(|&c| fits(c))
            && r_row_idx.iter().all(|&r| fits(r));
        let r_single: Option<Vec<[u32; 2]>> = single.then(|| {
            r_contrib.iter().zip(&r_row_idx).map(|(&c, &r)| [c as u32, r as u32]).collect()
        });
        let r_scatter = r_single.as_ref().filter(|_| fits(n)).map(|single| {
            let mut out: Vec<[u32; 3]> = (0..n)
                .flat_map(|j| (r_col_ptr[j]..r_col_ptr[j + 1]).map(move |e| (j, e)))
                .map(|(j, e)| [single[e][0], j as u32, single[e][1]])
                .collect();
            out.sort_unstable_by_key(|e| e[0]);
            out
        });
        Self {
            r_col_ptr,
            r_row_idx,
            r_contrib_ptr,
            r_contrib,
            r_single,
            r_scatter,
            h_col_ptr,
            h_row_idx,
            h_contrib_ptr,
            h_contrib,
            param_slots,
        }
    }

    /// Gram values sum g_k g_l, and weighted second derivatives sum w_r d2f_r, in the H pattern.
    pub(crate) fn gram_and_weighted(
        &self,
        layout: &Layout,
        gradients: &[f64],
        hessians: &[f64],
        w: &[f64],
    ) -> (Vec<f64>, Vec<f64>) {
        let nnz = self.h_row_idx.len();
        let mut gram = vec![0.0; nnz];
        let mut weighted = vec![0.0; nnz];
        let with_gram = !gradients.is_empty();
        let entry = |(e, (g, p)): (usize, (&mut f64, &mut f64))| {
            let (mut sg, mut sp) = (0.0, 0.0);
            for &c in &self.h_contrib[self.h_contrib_ptr[e]..self.h_contrib_ptr[e + 1]] {
                let (r, k, l) = unpack(c);
                let g0 = layout.grad_offset[r];
                let nr = layout.grad_offset[r + 1] - g0;
                if with_gram {
                    sg += gradients[g0 + k] * gradients[g0 + l];
                }
                sp += w[r] * hessians[layout.hess_offset[r] + k * nr + l];
            }
            *g = sg;
            *p = sp;
        };
        if parallel(nnz) {
            gram.par_iter_mut()
                .zip(weighted.par_iter_mut())
                .enumerate()
                .with_min_len(4096)
                .for_each(entry);
        } else {
            gram.iter_mut().zip(weighted.iter_mut()).enumerate().for_each(entry);
        }
        (gram, weighted)
    }

    /// Values of R in its pattern, from the local gradients.
    pub(crate) fn rigidity_values(&self, gradients: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.r_row_idx.len()];
        let entry = |(e, v): (usize, &mut f64)| *v = self.rigidity_entry(e, gradients);
        if parallel(out.len()) {
            out.par_iter_mut().enumerate().with_min_len(4096).for_each(entry);
        } else {
            out.iter_mut().enumerate().for_each(entry);
        }
        out
    }

    /// Entry e of R: the sum of its contributions from the local gradients, in stencil order.
    #[inline]
    fn rigidity_entry(&self, e: usize, gradients: &[f64]) -> f64 {
        self.r_contrib[self.r_contrib_ptr[e]..self.r_contrib_ptr[e + 1]]
            .iter()
            .map(|&c| gradients[c])
            .sum()
    }

    /// R^T y into `out`, with R given by the local gradients it is assembled from: entry e of R
    /// is the sum of its contributions, exactly as [`Self::rigidity_values`] forms it.
    /// The same sums in the same order as forming R and then [`Self::r_transpose_times`] (the
    /// same bits), in parallel over the columns, without R's values.
    pub(crate) fn r_transpose_times_local(&self, gradients: &[f64], y: &[f64], out: &mut [f64]) {
        match &self.r_scatter {
            Some(scatter) if !parallel(self.r_row_idx.len()) => {
                // One pass in slot order: each out[j] receives its terms in row order, starting
                // from -0.0, as the column sums add them, so the bits are theirs; 2x faster than
                // the column sums on a 1500-spring network (6.4 against 12-16 us), whose dofs are
                // in about three springs each.
                out.fill(-0.0);
                for &[c, j, r] in scatter {
                    out[j as usize] += gradients[c as usize] * y[r as usize];
                }
            }
            _ => self.r_transpose_by_columns(gradients, y, out),
        }
    }

    /// [`Self::r_transpose_times_local`] as one sum per column of R (on the pool for a large R).
    pub(crate) fn r_transpose_by_columns(&self, gradients: &[f64], y: &[f64], out: &mut [f64]) {
        let column = |(j, o): (usize, &mut f64)| {
            let entries = self.r_col_ptr[j]..self.r_col_ptr[j + 1];
            *o = match &self.r_single {
                // An entry with one contribution is that contribution: the same sums.
                Some(single) => single[entries]
                    .iter()
                    .map(|&[c, r]| gradients[c as usize] * y[r as usize])
                    .sum(),
                None => {
                    entries.map(|e| self.rigidity_entry(e, gradients) * y[self.r_row_idx[e]]).sum()
                }
            };
        };
        if parallel(self.r_row_idx.len()) {
            out.par_iter_mut().enumerate().with_min_len(4096).for_each(column);
        } else {
            out.iter_mut().enumerate().for_each(column);
        }
    }

    /// R^T y, with R given by its values in this pattern.
    pub(crate) fn r_transpose_times(&self, r_vals: &[f64], y: &[f64]) -> Vec<f64> {
        let n = self.r_col_ptr.len() - 1;
        let column = |j: usize| -> f64 {
            (self.r_col_ptr[j]..self.r_col_ptr[j + 1])
                .map(|e| r_vals[e] * y[self.r_row_idx[e]])
                .sum()
        };
        if parallel(r_vals.len()) {
            (0..n).into_par_iter().with_min_len(4096).map(column).collect()
        } else {
            (0..n).map(column).collect()
        }
    }
}

/// Merge entries with equal (column, row) into one pattern entry with a list of contributions.
fn compress<C: Copy>(
    n: usize,
    count: &[usize],
    entries: &[(usize, C)],
) -> (Vec<usize>, Vec<usize>, Vec<usize>, Vec<C>) {
    let mut col_ptr = Vec::with_capacity(n + 1);
    let mut row_idx = Vec::with_capacity(entries.len());
    let mut contrib_ptr = Vec::with_capacity(entries.len() + 1);
    let mut contrib = Vec::with_capacity(entries.len());
    col_ptr.push(0);
    contrib_ptr.push(0);
    for d in 0..n {
        let col = &entries[count[d]..count[d + 1]];
        let mut i = 0;
        while i < col.len() {
            let row = col[i].0;
            while i < col.len() && col[i].0 == row {
                contrib.push(col[i].1);
                i += 1;
            }
            row_idx.push(row);
            contrib_ptr.push(contrib.len());
        }
        col_ptr.push(row_idx.len());
    }
    (col_ptr, row_idx, contrib_ptr, contrib)
}
