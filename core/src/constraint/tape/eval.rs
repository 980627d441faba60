//! Evaluation of a tape: a kernel of fixed stencil over lanes of constraints, a kernel over a
//! polygon one constraint at a time with its sums' terms over lanes of corners, and the chain
//! rule that combines a polygon kernel's sums.

use rigidity_codegen::lower::{ParamRef, Slot};
use rigidity_codegen::tape::Block;

use super::exec::{lanes_of, run, Load};
use super::{Kernel, TapeSet, LANES};
use crate::constraint::{check_finite, first_non_finite, BlockError, ConstraintSet, Order};

/// Buffers reused across the constraints of a block.
#[derive(Debug, Default)]
pub(super) struct Scratch {
    outer: Vec<f64>,
    sums: Vec<Vec<f64>>,
    values: Vec<f64>,
    weights: Vec<f64>,
    ds: Vec<Vec<f64>>,
    starts: Vec<usize>,
    corners: Vec<usize>,
    lane_at: Vec<Vec<usize>>,
    q: Vec<f64>,
    q_at: Vec<usize>,
    /// Everything that depends on a cell's corner counts, one plan per counts met.
    plans: Vec<Plan>,
    /// The plan of each cell of the chunk.
    plan_of: Vec<usize>,
    /// Per (polygon, corner offset) a term reads (the layout's `var_keys`): the index in the
    /// cells' stencil values of component 0 of corner (k + offset) mod nc, per corner lane.
    var_at: Vec<Vec<usize>>,
    /// Per (per-corner parameter, corner offset) a term reads (the layout's `param_keys`): the
    /// index in the parameters of its component 0 at corner (k + offset) mod nc, per corner lane.
    param_at: Vec<Vec<usize>>,
}

/// Cells of a polygon kernel per register block (their corners are the lanes of the sums): 32
/// was 1.08x faster than 16 on the hexagonal cells' gradient and Hessian, 64 no faster than 32
/// (`cargo bench -p rigidity-models --bench cells -- "run-time tape"`).
pub const CELL_LANES: usize = 32;

/// The code an evaluation to `order` runs.
fn code(b: &Block, order: Order) -> &[rigidity_codegen::tape::Instr] {
    let end = match order {
        Order::Value => b.value_end,
        Order::Gradient => b.gradient_end,
        Order::Hessian => b.code.len(),
    };
    &b.code[..end]
}

/// A kernel of fixed stencil (n slots) over `lanes` constraints: `gather(l, s)` is slot s of
/// lane l's stencil, `param(l, i)` its parameter value i. Writes `values[l]`, and, as `order`
/// asks, the gradients (n per lane) and Hessians (n * n per lane), zeroed first.
#[allow(clippy::too_many_arguments)]
pub(super) fn fixed(
    k: &Kernel,
    order: Order,
    lanes: usize,
    s: &mut Scratch,
    gather: impl Fn(usize, usize) -> f64,
    param: impl Fn(usize, usize) -> f64,
    values: &mut [f64],
    grads: &mut [f64],
    hess: &mut [f64],
) {
    let (b, lay) = (&k.tape.outer, &*k.layout);
    let n = lay.fixed;
    lay.param_starts(&[], &mut s.starts);
    let starts = &s.starts;
    s.outer.resize(b.code.len() * lanes, 0.0);
    run(code(b, order), &mut s.outer, lanes, |ld, dst| match ld {
        Load::Var(i) => {
            let slot = lay.slot(b.vars[i], 0, 0, &[]);
            for (l, d) in dst.iter_mut().enumerate() {
                *d = gather(l, slot);
            }
        }
        Load::Param(i) => match lay.param(b.params[i], starts, 0, &[]) {
            Some(at) => {
                for (l, d) in dst.iter_mut().enumerate() {
                    *d = param(l, at);
                }
            }
            None => dst.fill(0.0),
        },
    });
    let regs = &s.outer;
    values[..lanes].copy_from_slice(lanes_of(regs, b.value, lanes));
    // Each variable of a kernel without a polygon is its own stencil slot, so every entry is
    // written once: stored, not accumulated.
    if order >= Order::Gradient {
        let g = &mut grads[..lanes * n];
        g.fill(0.0);
        for &(v, r) in &b.gradient {
            let slot = lay.slot(b.vars[v], 0, 0, &[]);
            for (gl, &x) in g.chunks_exact_mut(n).zip(lanes_of(regs, r, lanes)) {
                gl[slot] = x;
            }
        }
    }
    if order >= Order::Hessian {
        let nn = n * n;
        let h = &mut hess[..lanes * nn];
        h.fill(0.0);
        for &(i, j, r) in &b.hessian {
            let (ij, ji) = (
                lay.slot(b.vars[i], 0, 0, &[]) * n + lay.slot(b.vars[j], 0, 0, &[]),
                lay.slot(b.vars[j], 0, 0, &[]) * n + lay.slot(b.vars[i], 0, 0, &[]),
            );
            for (hl, &x) in h.chunks_exact_mut(nn).zip(lanes_of(regs, r, lanes)) {
                hl[ij] = x;
                hl[ji] = x;
            }
        }
    }
}

/// Cells of a polygon kernel evaluated together: cell c reads stencil values
/// `q[q_at[c]..q_at[c + 1]]` and parameters `p[p_at[c]..p_at[c + 1]]`; with several polygons its
/// corner counts are `corners[c P..(c + 1) P]` (with one they are read off the stencil).
pub(super) struct Cells<'a> {
    pub q: &'a [f64],
    pub q_at: &'a [usize],
    pub p: &'a [f64],
    pub p_at: &'a [usize],
    pub corners: &'a [usize],
}

/// Corner indices (k + offset) mod nc for k = 0..nc, without a division per corner.
fn wrapped(offset: i64, nc: usize) -> impl Iterator<Item = usize> {
    let start = super::layout::wrap(0, offset, nc);
    (start..nc).chain(0..start)
}

/// The lane table of (polygon or parameter `i`, corner offset `o`): `tables[t]` for `keys[t]`.
fn find<'t>(keys: &[(usize, i64)], tables: &'t [Vec<usize>], i: usize, o: i64) -> &'t [usize] {
    &tables[keys.iter().position(|&key| key == (i, o)).expect("every offset has a table")]
}

/// The index of the plan for corner counts `nc`, built the first time the counts are met.
fn plan_index(k: &Kernel, plans: &mut Vec<Plan>, nc: &[usize], n: usize) -> usize {
    // Compared element by element: inlined, where slice equality calls memcmp.
    match plans.iter().position(|p| p.corners.iter().eq(nc)) {
        Some(p) => p,
        None => {
            plans.push(Plan::new(k, nc, n));
            plans.len() - 1
        }
    }
}

/// The lane tables of a chunk of cells: each cell's plan and corner counts;
/// per polygon each cell's first corner lane; and for every (polygon, corner offset) and every
/// (per-corner parameter, corner offset) a term reads, where it sits per corner lane: the cell's
/// plan's table moved to where the cell's stencil values and parameters start.
fn lane_tables(k: &Kernel, cells: &Cells<'_>, s: &mut Scratch) {
    let lay = &*k.layout;
    let np = lay.polygon_count();
    let ncells = cells.q_at.len() - 1;
    s.corners.clear();
    if np == 1 {
        let d = lay.corner_dim(0);
        s.corners.extend((0..ncells).map(|c| (cells.q_at[c + 1] - cells.q_at[c] - lay.fixed) / d));
    } else {
        s.corners.extend_from_slice(&cells.corners[..ncells * np]);
    }
    s.plan_of.clear();
    for c in 0..ncells {
        let n = cells.q_at[c + 1] - cells.q_at[c];
        let p = plan_index(k, &mut s.plans, &s.corners[c * np..(c + 1) * np], n);
        s.plan_of.push(p);
    }
    let plans = |c: usize| &s.plans[s.plan_of[c]];
    s.lane_at.resize(np, Vec::new());
    for (p, at) in s.lane_at.iter_mut().enumerate() {
        at.clear();
        at.push(0);
        for c in 0..ncells {
            at.push(at[c] + plans(c).corners[p]);
        }
    }
    let (nv, npar) = (plans(0).var_tables.len(), plans(0).param_tables.len());
    s.var_at.resize(nv, Vec::new());
    for (t, at) in s.var_at.iter_mut().enumerate() {
        at.clear();
        for c in 0..ncells {
            at.extend(plans(c).var_tables[t].iter().map(|&r| cells.q_at[c] + r));
        }
    }
    s.param_at.resize(npar, Vec::new());
    for (t, at) in s.param_at.iter_mut().enumerate() {
        at.clear();
        for c in 0..ncells {
            at.extend(plans(c).param_tables[t].iter().map(|&r| cells.p_at[c] + r));
        }
    }
}

/// A kernel over polygons, for several cells at once. Each sum's term S_j = sum_k g_j(corner k)
/// runs over lanes that are the corners of its polygon in all the cells side by side; the outer
/// F(S, x) over lanes that are the cells. Then, per cell and as `order` asks,
/// dF = sum_j F_{S_j} dS_j + F_x and d2F = sum_j F_{S_j} d2S_j + sum_{j,l} F_{S_j S_l} dS_j dS_l^T
/// plus F_xx and the cross terms F_{S_j x}. Writes `values[c]`, and the gradients (n_c each) and
/// Hessians (n_c^2 each) back to back, zeroed first.
pub(super) fn polygons(
    k: &Kernel,
    order: Order,
    cells: &Cells<'_>,
    s: &mut Scratch,
    values: &mut [f64],
    gradients: &mut [f64],
    hessians: &mut [f64],
) {
    let (t, lay) = (&*k.tape, &*k.layout);
    let ncells = cells.q_at.len() - 1;
    lane_tables(k, cells, s);
    let (plans, plan_of) = (&s.plans, &s.plan_of);
    let nc = |c: usize| &plans[plan_of[c]].corners[..];
    let ps = |c: usize| &plans[plan_of[c]].pstarts[..];
    let qc = |c: usize| &cells.q[cells.q_at[c]..cells.q_at[c + 1]];
    let pc = |c: usize| &cells.p[cells.p_at[c]..cells.p_at[c + 1]];
    let (var_at, param_at) = (&s.var_at, &s.param_at);
    let (var_keys, param_keys) = (&lay.var_keys, &lay.param_keys);

    s.sums.resize(t.sums.len(), Vec::new());
    s.values.clear();
    for (j, (w, regs)) in t.sums.iter().zip(&mut s.sums).enumerate() {
        let p = lay.sum_polygon(j);
        let lane_at = &s.lane_at[p];
        let lanes = lane_at[ncells];
        regs.resize(w.code.len() * lanes, 0.0);
        run(code(w, order), regs, lanes, |ld, dst| match ld {
            Load::Var(i) => match w.vars[i] {
                Slot::Corner { offset, comp } => {
                    for (d, &at) in dst.iter_mut().zip(find(var_keys, var_at, p, offset)) {
                        *d = cells.q[at + comp];
                    }
                }
                slot => {
                    for c in 0..ncells {
                        let at = plans[plan_of[c]].slot(slot);
                        dst[lane_at[c]..lane_at[c + 1]].fill(qc(c)[at]);
                    }
                }
            },
            Load::Param(i) => match w.params[i] {
                ParamRef::Corner { param, offset, comp } => {
                    for (d, &at) in dst.iter_mut().zip(find(param_keys, param_at, param, offset)) {
                        *d = cells.p[at + comp];
                    }
                }
                r => {
                    for c in 0..ncells {
                        dst[lane_at[c]..lane_at[c + 1]].fill(lay.param_value(
                            r,
                            pc(c),
                            ps(c),
                            p,
                            nc(c),
                        ));
                    }
                }
            },
        });
        let v = lanes_of(regs, w.value, lanes);
        for c in 0..ncells {
            s.values.push(v[lane_at[c]..lane_at[c + 1]].iter().fold(0.0, |a, &x| a + x));
        }
    }
    let o = &t.outer;
    s.outer.resize(o.code.len() * ncells, 0.0);
    let sum_values = &s.values;
    run(code(o, order), &mut s.outer, ncells, |ld, dst| {
        for (c, d) in dst.iter_mut().enumerate() {
            *d = match ld {
                Load::Var(i) => match o.vars[i] {
                    Slot::Sum(j) => sum_values[j * ncells + c],
                    slot => qc(c)[plans[plan_of[c]].slot(slot)],
                },
                Load::Param(i) => lay.param_value(o.params[i], pc(c), ps(c), 0, nc(c)),
            }
        }
    });
    values[..ncells].copy_from_slice(lanes_of(&s.outer, o.value, ncells));
    if order < Order::Gradient {
        return;
    }
    let (mut grest, mut hrest) = (gradients, hessians);
    for c in 0..ncells {
        let n = cells.q_at[c + 1] - cells.q_at[c];
        let (g, gr) = core::mem::take(&mut grest).split_at_mut(n);
        grest = gr;
        g.fill(0.0);
        let h = if order >= Order::Hessian {
            let (h, hr) = core::mem::take(&mut hrest).split_at_mut(n * n);
            hrest = hr;
            h.fill(0.0);
            Some(h)
        } else {
            None
        };
        cell_derivatives(k, &Cell { c, n, ncells }, s, g, h);
    }
}

/// Where one cell's numbers sit in the registers.
struct Cell {
    /// Index among the cells evaluated together (its outer lane).
    c: usize,
    /// Stencil length.
    n: usize,
    /// Cells evaluated together (outer lanes).
    ncells: usize,
}

/// The registers of sum `j`'s term and where `cell`'s corners sit in each: register r's corner
/// lanes are `regs[r * lanes + first..][..corners]`, as `(regs, lanes, first, corners)`.
fn corner_lanes<'r>(
    s: &'r Scratch,
    lay: &super::layout::Layout,
    j: usize,
    cell: &Cell,
) -> (&'r [f64], usize, usize, usize) {
    let at = &s.lane_at[lay.sum_polygon(j)];
    (&s.sums[j], at[cell.ncells], at[cell.c], at[cell.c + 1] - at[cell.c])
}

/// The chain rule for one cell, from the registers of its sums' terms and of the outer
/// expression.
fn cell_derivatives(
    k: &Kernel,
    cell: &Cell,
    s: &mut Scratch,
    gradient: &mut [f64],
    hessian: Option<&mut [f64]>,
) {
    let (t, lay) = (&*k.tape, &*k.layout);
    let (o, n) = (&t.outer, cell.n);
    let plan = &s.plans[s.plan_of[cell.c]];
    let outer = |r: u32| s.outer[r as usize * cell.ncells + cell.c];
    // F_x into the gradient; F_{S_j} are the sums' weights.
    let mut weights = core::mem::take(&mut s.weights);
    weights.clear();
    weights.resize(t.sums.len(), 0.0);
    for &(v, r) in &o.gradient {
        match o.vars[v] {
            Slot::Sum(j) => weights[j] = outer(r),
            slot => gradient[plan.slot(slot)] += outer(r),
        }
    }
    // dS_j as well, for the outer second derivatives that involve a sum, in the same pass.
    let with_ds = hessian.is_some();
    let mut dss = core::mem::take(&mut s.ds);
    dss.resize(t.sums.len(), Vec::new());
    for (j, ((w, &wt), (idx, ds))) in
        t.sums.iter().zip(&weights).zip(plan.gradient.iter().zip(&mut dss)).enumerate()
    {
        ds.clear();
        if with_ds {
            ds.resize(n, 0.0);
        }
        let (regs, lanes, first, ncj) = corner_lanes(s, lay, j, cell);
        let ds = &mut ds[..];
        for ((&(_, r), at), &fixed) in
            w.gradient.iter().zip(idx.chunks_exact(ncj)).zip(&plan.gradient_fixed[j])
        {
            let x = &regs[r as usize * lanes + first..][..ncj];
            if fixed {
                // One slot at every corner: summed over the corners, written once.
                let total = sum(x);
                gradient[at[0]] += wt * total;
                if with_ds {
                    ds[at[0]] += total;
                }
            } else if with_ds {
                // The gradient and dS_j in one pass.
                for (&i, &x) in at.iter().zip(x) {
                    gradient[i] += wt * x;
                    ds[i] += x;
                }
            } else {
                scatter(gradient, at, x, wt);
            }
        }
    }
    if let Some(hessian) = hessian {
        outer_second(k, cell, &s.outer, &dss, plan, hessian);
        for (j, ((w, &wt), (upper, lower))) in
            t.sums.iter().zip(&weights).zip(&plan.hessian).enumerate()
        {
            let (regs, lanes, first, ncj) = corner_lanes(s, lay, j, cell);
            for ((&(a, b, r), (up, lo)), &fixed) in w
                .hessian
                .iter()
                .zip(upper.chunks_exact(ncj).zip(lower.chunks_exact(ncj)))
                .zip(&plan.hessian_fixed[j])
            {
                let x = &regs[r as usize * lanes + first..][..ncj];
                if fixed {
                    let total = wt * sum(x);
                    hessian[up[0]] += total;
                    if a != b {
                        hessian[lo[0]] += total;
                    }
                } else if a == b {
                    scatter(hessian, up, x, wt);
                } else {
                    // Both triangles in one pass.
                    for ((&u, &l), &x) in up.iter().zip(lo).zip(x) {
                        hessian[u] += wt * x;
                        hessian[l] += wt * x;
                    }
                }
            }
        }
    }
    (s.weights, s.ds) = (weights, dss);
}

/// The outer expression's second derivatives into a cell's Hessian: F_{S_j S_l} dS_j dS_l^T,
/// the cross terms F_{S_j x} and F_xx.
fn outer_second(
    k: &Kernel,
    cell: &Cell,
    outer_regs: &[f64],
    ds: &[Vec<f64>],
    plan: &Plan,
    hessian: &mut [f64],
) {
    let (o, n) = (&k.tape.outer, cell.n);
    for &(a, b, r) in &o.hessian {
        let h = outer_regs[r as usize * cell.ncells + cell.c];
        match (o.vars[a], o.vars[b]) {
            (Slot::Sum(j), Slot::Sum(l)) => {
                let (dj, dl) = (&ds[j], &ds[l]);
                for (x, row) in hessian.chunks_exact_mut(n).enumerate() {
                    let (hj, hl) = (h * dj[x], h * dl[x]);
                    if j == l {
                        for (e, &d) in row.iter_mut().zip(dj) {
                            *e += hj * d;
                        }
                    } else {
                        for ((e, &a), &b) in row.iter_mut().zip(dl).zip(dj) {
                            *e += hj * a + hl * b;
                        }
                    }
                }
            }
            (Slot::Sum(j), fixed) | (fixed, Slot::Sum(j)) => {
                let si = plan.slot(fixed);
                for (x, &d) in ds[j].iter().enumerate() {
                    hessian[x * n + si] += h * d;
                    hessian[si * n + x] += h * d;
                }
            }
            (si, sj) => {
                let (si, sj) = (plan.slot(si), plan.slot(sj));
                hessian[si * n + sj] += h;
                if a != b {
                    hessian[sj * n + si] += h;
                }
            }
        }
    }
}

/// The sum of `xs`, over four partial sums so that the additions do not wait on each other.
#[inline(always)]
fn sum(xs: &[f64]) -> f64 {
    let mut part = [0.0; 4];
    let chunks = xs.chunks_exact(4);
    let tail = chunks.remainder().iter().fold(0.0, |a, &x| a + x);
    for c in chunks {
        for (p, &x) in part.iter_mut().zip(c) {
            *p += x;
        }
    }
    (part[0] + part[1]) + (part[2] + part[3]) + tail
}

/// `out[i] += w x` for each planned index i of `at` and value x of `xs`.
#[inline(always)]
fn scatter(out: &mut [f64], at: &[usize], xs: &[f64], w: f64) {
    for (&i, &x) in at.iter().zip(xs) {
        out[i] += w * x;
    }
}

/// What depends on a cell's corner counts: its parameters' starts; where its terms read, per
/// corner and relative to the cell's stencil values and parameters (`var_tables[t]` for the
/// (polygon, offset) `Layout::var_keys[t]`, `param_tables[t]` for the (parameter, offset)
/// `Layout::param_keys[t]`, component 0: d ((k + offset) mod nc) past the polygon's or parameter's start);
/// and where the chain rule writes: for every sum, its gradient
/// entries' stencil slots at each corner of its polygon (`gradient[j][e * nc + k]`), and its
/// Hessian entries' flat indices a * n + b and b * n + a at each corner (`hessian[j]`, same
/// layout). An entry whose variables are all fixed slots writes to one place at every corner; it
/// is flagged (`gradient_fixed[j][e]`, `hessian_fixed[j][e]`) so that its corners are summed
/// first and written once. Cells of the same counts share a plan, so it is built once per counts
/// a block meets.
#[derive(Debug)]
struct Plan {
    corners: Vec<usize>,
    /// The first stencil slot of each input.
    starts: Vec<usize>,
    pstarts: Vec<usize>,
    var_tables: Vec<Vec<usize>>,
    param_tables: Vec<Vec<usize>>,
    gradient: Vec<Vec<usize>>,
    hessian: Vec<(Vec<usize>, Vec<usize>)>,
    gradient_fixed: Vec<Vec<bool>>,
    hessian_fixed: Vec<Vec<bool>>,
}

impl Plan {
    /// The stencil slot of a fixed slot (not a corner's, not a sum's value).
    #[inline(always)]
    fn slot(&self, s: Slot) -> usize {
        match s {
            Slot::Fixed { input, comp } => self.starts[input] + comp,
            _ => unreachable!("a fixed slot"),
        }
    }

    fn new(k: &Kernel, nc: &[usize], n: usize) -> Self {
        let (t, lay) = (&*k.tape, &*k.layout);
        // The stencil slot of variable v of a sum over polygon p at each corner.
        let slots = |var: Slot, p: usize| -> Vec<usize> {
            match var {
                Slot::Corner { offset, comp } => {
                    let base = lay.slot(Slot::Corner { offset: 0, comp }, p, 0, nc);
                    wrapped(offset, nc[p]).map(|kk| base + lay.corner_dim(p) * kk).collect()
                }
                slot => vec![lay.slot(slot, p, 0, nc); nc[p]],
            }
        };
        let mut pstarts = Vec::new();
        lay.param_starts(nc, &mut pstarts);
        let var_tables = lay
            .var_keys
            .iter()
            .map(|&(p, o)| slots(Slot::Corner { offset: o, comp: 0 }, p))
            .collect();
        let param_tables = lay
            .param_keys
            .iter()
            .map(|&(i, o)| {
                let p = lay.param_polygon(i).expect("a per-corner parameter's polygon");
                let d = lay.corner_dim(p);
                wrapped(o, nc[p]).map(|kk| pstarts[i] + d * kk).collect()
            })
            .collect();
        let mut plan = Plan {
            corners: nc.to_vec(),
            starts: lay.input_starts(nc),
            pstarts,
            var_tables,
            param_tables,
            gradient: Vec::new(),
            hessian: Vec::new(),
            gradient_fixed: Vec::new(),
            hessian_fixed: Vec::new(),
        };
        for (j, w) in t.sums.iter().enumerate() {
            let p = lay.sum_polygon(j);
            let table: Vec<Vec<usize>> = w.vars.iter().map(|&v| slots(v, p)).collect();
            let fixed = |v: usize| !matches!(w.vars[v], Slot::Corner { .. });
            plan.gradient.push(w.gradient.iter().flat_map(|&(v, _)| table[v].clone()).collect());
            plan.gradient_fixed.push(w.gradient.iter().map(|&(v, _)| fixed(v)).collect());
            plan.hessian_fixed
                .push(w.hessian.iter().map(|&(a, b, _)| fixed(a) && fixed(b)).collect());
            let (mut up, mut lo) = (Vec::new(), Vec::new());
            for &(a, b, _) in &w.hessian {
                for (&sa, &sb) in table[a].iter().zip(&table[b]) {
                    up.push(sa * n + sb);
                    lo.push(sb * n + sa);
                }
            }
            plan.hessian.push((up, lo));
        }
        plan
    }
}

/// [`ConstraintSet::evaluate_block`] for a tape set.
pub(super) fn block(
    set: &TapeSet,
    a0: usize,
    vars: &[f64],
    order: Order,
    values: &mut [f64],
    gradients: &mut [f64],
    hessians: &mut [f64],
) -> Result<(), (usize, BlockError)> {
    let k = &set.kernel;
    let mut s = Scratch::default();
    let m = values.len();
    if !k.tape.has_polygon() {
        let n = k.layout.fixed;
        let (ng, nh) = match order {
            Order::Value => (0, 0),
            Order::Gradient => (n, 0),
            Order::Hessian => (n, n * n),
        };
        // Stencils and parameters of one length each: constraint a's at a * n and a * np.
        let (stencils, np) = (set.stencils.flat(), k.layout.param_len(&[]));
        for c0 in (0..m).step_by(LANES) {
            let lanes = LANES.min(m - c0);
            let (g, h) = (
                &mut gradients[c0 * ng..(c0 + lanes) * ng],
                &mut hessians[c0 * nh..(c0 + lanes) * nh],
            );
            let (st, p) = (&stencils[(a0 + c0) * n..], &set.params[(a0 + c0) * np..]);
            fixed(
                k,
                order,
                lanes,
                &mut s,
                |l, slot| vars[st[l * n + slot]],
                |l, i| p[l * np + i],
                &mut values[c0..c0 + lanes],
                g,
                h,
            );
            let v = &values[c0..c0 + lanes];
            if check_finite(0.0, v, &[], 1).and(check_finite(0.0, g, h, 1)).is_err() {
                first_non_finite(set, a0 + c0, order, v, g, h)?;
            }
        }
        return Ok(());
    }
    // Chunks of cells: their stencil values gathered back to back, then evaluated together.
    let (mut goff, mut hoff) = (0, 0);
    for c0 in (0..m).step_by(CELL_LANES) {
        let count = CELL_LANES.min(m - c0);
        let mut q = core::mem::take(&mut s.q);
        let mut q_at = core::mem::take(&mut s.q_at);
        q.clear();
        q_at.clear();
        q_at.push(0);
        let (mut ng, mut nh) = (0, 0);
        for a in a0 + c0..a0 + c0 + count {
            let st = set.stencil(a);
            q.extend(st.iter().map(|&v| vars[v]));
            q_at.push(q.len());
            ng += st.len();
            nh += st.len() * st.len();
        }
        let (ng, nh) = match order {
            Order::Value => (0, 0),
            Order::Gradient => (ng, 0),
            Order::Hessian => (ng, nh),
        };
        let cells = Cells {
            q: &q,
            q_at: &q_at,
            p: &set.params,
            p_at: &set.param_at[a0 + c0..=a0 + c0 + count],
            corners: set.corners_in(a0 + c0, count),
        };
        let (v, g, h) = (
            &mut values[c0..c0 + count],
            &mut gradients[goff..goff + ng],
            &mut hessians[hoff..hoff + nh],
        );
        polygons(k, order, &cells, &mut s, v, g, h);
        if check_finite(0.0, v, &[], 1).and(check_finite(0.0, g, h, 1)).is_err() {
            first_non_finite(set, a0 + c0, order, v, g, h)?;
        }
        (goff, hoff) = (goff + ng, hoff + nh);
        (s.q, s.q_at) = (q, q_at);
    }
    Ok(())
}
