//! Straight-line Rust from the graphs: value, gradient and (upper-triangle, symmetric-filled)
//! Hessian, each node computed once, constants folded, zero entries never written. (About 800
//! lines: the three emitters share one node numbering and are read together.)
//!
//! With cyclic sums S_j = sum_k g_j(window at k), the outer value F(S, x) is differentiated by the
//! chain rule: dF = sum_j F_{S_j} dS_j + F_x, and
//! d2F = sum_{j,l} F_{S_j S_l} dS_j dS_l^T + sum_j F_{S_j} d2S_j + (cross terms with x) + F_xx.
//! The d2S_j are accumulated corner by corner from each window's Hessian, weighted by F_{S_j}, so a
//! polygon of n corners costs O(n) window work beyond the dense outer-product blocks.
//!
//! Indexing: the generated code reads the stencil, the per-corner parameters and writes the output
//! buffers with unchecked indexing. Every index is below its bound by construction: slots are
//! below n = q.len() (fixed slots by the layout, corner slots because k + o is reduced mod the
//! corner count), per-corner parameters are indexed by a corner below their checked length, and
//! the output buffers' lengths n and n^2 are checked on entry. Bounds checks cost a quarter of the
//! time of a cell's derivatives.

use proc_macro2::{Ident, Literal, TokenStream};
use quote::{format_ident, quote};
use rigidity_codegen::derive::{depends_on, derivatives, Derivs};
use rigidity_codegen::graph::{Graph, Id, Op};
use rigidity_codegen::lower::{Lowered, ParamRef, Program, Slot};
use rigidity_codegen::spec::Spec;

/// Stack space for the sums' gradient buffers; larger stencils use the heap.
const STACK: usize = 64;

/// Load of outer-graph variable `i`: a sum's value, or a stencil slot.
fn outer_var(lay: &Layout, outer_vars: &[Slot], i: usize) -> TokenStream {
    match outer_vars[i] {
        Slot::Sum(j) => {
            let s = format_ident!("__s{}", j);
            quote!(#s)
        }
        slot => {
            let e = slot_expr(lay, slot, 0);
            quote!(unsafe { *q.get_unchecked(#e) })
        }
    }
}

/// Stores of the outer derivatives with respect to the fixed (non-sum) variables: the gradient
/// entries and the upper-triangle Hessian entries, constant zeros skipped. `assign`: see
/// [`hess_store`].
fn fixed_stores(
    oe: &Emitter<'_>,
    lay: &Layout,
    od: &Derivs,
    outer_vars: &[Slot],
    fixed_vars: &[usize],
    assign: bool,
) -> (TokenStream, TokenStream) {
    let g = oe.g;
    let mut grad = TokenStream::new();
    for &i in fixed_vars {
        let gi = od.grad[i];
        if g.constant(gi) == Some(0.0) {
            continue;
        }
        let s = slot_expr(lay, outer_vars[i], 0);
        let v = oe.get(gi);
        grad.extend(if assign {
            quote!(unsafe { *out.gradient.get_unchecked_mut(#s) = #v; })
        } else {
            quote!(unsafe { *out.gradient.get_unchecked_mut(#s) += #v; })
        });
    }
    let mut hess = TokenStream::new();
    for (ai, &i) in fixed_vars.iter().enumerate() {
        for &j in &fixed_vars[ai..] {
            let h = od.h(i, j);
            if g.constant(h) == Some(0.0) {
                continue;
            }
            let (si, sj) = (slot_expr(lay, outer_vars[i], 0), slot_expr(lay, outer_vars[j], 0));
            let hv = oe.get(h);
            hess.extend(hess_store(&si, &sj, &hv, i == j, assign));
        }
    }
    (grad, hess)
}

fn literal(x: f64) -> TokenStream {
    if x.is_finite() {
        let l = Literal::f64_suffixed(x);
        quote!(#l)
    } else if x.is_nan() {
        quote!(f64::NAN)
    } else if x > 0.0 {
        quote!(f64::INFINITY)
    } else {
        quote!(f64::NEG_INFINITY)
    }
}

/// Emits the nodes of one graph as `let` statements, once each.
struct Emitter<'a> {
    g: &'a Graph,
    prefix: String,
    done: Vec<bool>,
    var: &'a dyn Fn(usize) -> TokenStream,
    param: &'a dyn Fn(usize) -> TokenStream,
}

impl<'a> Emitter<'a> {
    fn new(
        g: &'a Graph,
        prefix: &str,
        var: &'a dyn Fn(usize) -> TokenStream,
        param: &'a dyn Fn(usize) -> TokenStream,
    ) -> Self {
        Self { g, prefix: prefix.to_string(), done: vec![false; g.nodes.len()], var, param }
    }

    fn name(&self, id: Id) -> Ident {
        format_ident!("{}{}", self.prefix, id)
    }

    /// A reference to node `id` (a literal for constants), emitting nothing.
    fn get(&self, id: Id) -> TokenStream {
        match self.g.constant(id) {
            Some(x) => literal(x),
            None => {
                let n = self.name(id);
                quote!(#n)
            }
        }
    }

    /// `let` statements for every node `roots` need that is not emitted yet.
    fn emit(&mut self, roots: &[Id]) -> TokenStream {
        let mut need = vec![false; self.g.nodes.len()];
        let mut stack: Vec<Id> = roots.to_vec();
        while let Some(id) = stack.pop() {
            if need[id] || self.done[id] || self.g.constant(id).is_some() {
                continue;
            }
            need[id] = true;
            stack.extend(self.g.nodes[id].operands());
        }
        let mut out = TokenStream::new();
        for id in 0..self.g.nodes.len() {
            if !need[id] {
                continue;
            }
            self.done[id] = true;
            let n = self.name(id);
            let e = match self.g.nodes[id] {
                Op::Const(_) => unreachable!("constants are inlined"),
                Op::Var(i) => (self.var)(i),
                Op::Param(i) => (self.param)(i),
                Op::Add(a, b) => {
                    let (a, b) = (self.get(a), self.get(b));
                    quote!(#a + #b)
                }
                Op::Sub(a, b) => {
                    let (a, b) = (self.get(a), self.get(b));
                    quote!(#a - #b)
                }
                Op::Mul(a, b) => {
                    let (a, b) = (self.get(a), self.get(b));
                    quote!(#a * #b)
                }
                Op::Neg(a) => {
                    let a = self.get(a);
                    quote!(-#a)
                }
                Op::Powi(a, k) => {
                    let a = self.get(a);
                    if k == 2 {
                        quote!(#a * #a)
                    } else {
                        quote!(#a.powi(#k))
                    }
                }
                Op::Powf(a, c) => {
                    let (a, c) = (self.get(a), self.get(c));
                    quote!(#a.powf(#c))
                }
                Op::Sqrt(a) => {
                    let a = self.get(a);
                    quote!(#a.sqrt())
                }
                Op::Exp(a) => {
                    let a = self.get(a);
                    quote!(#a.exp())
                }
                Op::Ln(a) => {
                    let a = self.get(a);
                    quote!(#a.ln())
                }
                Op::Sin(a) => {
                    let a = self.get(a);
                    quote!(#a.sin())
                }
                Op::Cos(a) => {
                    let a = self.get(a);
                    quote!(#a.cos())
                }
                Op::Tan(a) => {
                    let a = self.get(a);
                    quote!(#a.tan())
                }
                Op::Atan2(y, x) => {
                    let (y, x) = (self.get(y), self.get(x));
                    quote!(#y.atan2(#x))
                }
                Op::Abs(a) => {
                    let a = self.get(a);
                    quote!(#a.abs())
                }
                Op::Acos(a) => {
                    let a = self.get(a);
                    quote!(#a.acos())
                }
                Op::Asin(a) => {
                    let a = self.get(a);
                    quote!(#a.asin())
                }
                Op::Step(a) => {
                    let a = self.get(a);
                    quote!(if #a > 0.0 { 1.0f64 } else { 0.0f64 })
                }
                Op::Sign(a) => {
                    let a = self.get(a);
                    quote!(if #a > 0.0 { 1.0f64 } else if #a < 0.0 { -1.0f64 } else { 0.0f64 })
                }
                Op::Recip(a) => {
                    let a = self.get(a);
                    quote!(1.0f64 / #a)
                }
            };
            out.extend(quote!(let #n: f64 = #e;));
        }
        out
    }
}

/// Stencil layout: where each input's slots start.
struct Layout {
    /// Slot offset of each input (an expression: it may involve the corner counts).
    offset: Vec<TokenStream>,
    fixed: usize,
    /// Each polygon: its input index, its corners' components (2 or 3) and the name of its
    /// corner count (`__nc` for the only polygon, `__nc0`, `__nc1`, ... for several).
    polygons: Vec<(usize, usize, Ident)>,
    /// The polygon (its place among the polygons) of each sum.
    sum_polygon: Vec<usize>,
    /// The polygon (its place) of each per-corner parameter.
    param_polygon: Vec<Option<usize>>,
}

fn layout(spec: &Spec, prog: &Program) -> Layout {
    let inputs = spec.polygons();
    let count = |p: usize| {
        if inputs.len() == 1 {
            format_ident!("__nc")
        } else {
            format_ident!("__nc{}", p)
        }
    };
    let mut fixed = 0usize;
    let mut moved = TokenStream::new();
    let mut offset = Vec::new();
    let mut polygons = Vec::new();
    for (i, inp) in spec.inputs.iter().enumerate() {
        let base = fixed;
        offset.push(if moved.is_empty() { quote!(#base) } else { quote!((#base #moved)) });
        if let Some(d) = inp.kind.corner_dim() {
            let nc = count(polygons.len());
            let dl = proc_macro2::Literal::usize_unsuffixed(d);
            moved.extend(quote!(+ #dl * #nc));
            polygons.push((i, d, nc));
        }
        fixed += inp.kind.fixed_slots();
    }
    let place = |input: usize| inputs.iter().position(|&i| i == input).expect("a polygon input");
    Layout {
        offset,
        fixed,
        polygons,
        sum_polygon: prog.sum_polygon.iter().map(|&i| place(i)).collect(),
        param_polygon: prog.param_polygon.iter().map(|p| p.map(place)).collect(),
    }
}

impl Layout {
    /// The sums over polygon `p`.
    fn sums_over(&self, p: usize) -> Vec<usize> {
        (0..self.sum_polygon.len()).filter(|&j| self.sum_polygon[j] == p).collect()
    }

    /// The corner count of polygon `p`.
    fn count(&self, p: usize) -> &Ident {
        &self.polygons[p].2
    }
}

/// A parameter reference as an expression, in a graph over polygon `poly` (a sum's; `n` is its
/// corner count).
fn param_expr(spec: &Spec, lay: &Layout, p: ParamRef, poly: usize) -> TokenStream {
    match p {
        ParamRef::Scalar(i) => {
            let n = &spec.params[i].name;
            quote!(params.#n)
        }
        ParamRef::Vector(i, c) => {
            let n = &spec.params[i].name;
            quote!(params.#n[#c])
        }
        ParamRef::Corner { param, offset, comp } => {
            let n = &spec.params[param].name;
            let k = corner_ident(offset);
            quote!(unsafe { params.#n.get_unchecked(#k)[#comp] })
        }
        ParamRef::CornerCount => {
            let nc = lay.count(poly);
            quote!((#nc as f64))
        }
    }
}

fn corner_ident(offset: i64) -> Ident {
    if offset >= 0 {
        format_ident!("__k_p{}", offset as u64)
    } else {
        format_ident!("__k_m{}", (-offset) as u64)
    }
}

/// Slot index of a graph variable, as an expression (`usize`); a corner slot is one of polygon
/// `poly` (the sum's).
fn slot_expr(lay: &Layout, slot: Slot, poly: usize) -> TokenStream {
    match slot {
        Slot::Fixed { input, comp } => {
            let o = &lay.offset[input];
            quote!((#o + #comp))
        }
        Slot::Corner { offset, comp } => {
            let (input, d, _) = &lay.polygons[poly];
            let base = &lay.offset[*input];
            let k = corner_ident(offset);
            let d = proc_macro2::Literal::usize_unsuffixed(*d);
            quote!((#base + #d * #k + #comp))
        }
        Slot::Sum(_) => unreachable!("sum values are not stencil slots"),
    }
}

/// Write `h` (a node) into out.hessian at (a, b) and (b, a), or once on the diagonal. `assign`:
/// every entry is written once (a kernel without sums, whose variables have distinct slots), so
/// store rather than accumulate.
fn hess_store(
    a: &TokenStream,
    b: &TokenStream,
    h: &TokenStream,
    diagonal: bool,
    assign: bool,
) -> TokenStream {
    match (diagonal, assign) {
        (true, true) => quote!(unsafe { *out.hessian.get_unchecked_mut(#a * __n + #a) = #h; }),
        (true, false) => quote!(unsafe { *out.hessian.get_unchecked_mut(#a * __n + #a) += #h; }),
        (false, true) => quote!(unsafe {
            *out.hessian.get_unchecked_mut(#a * __n + #b) = #h;
            *out.hessian.get_unchecked_mut(#b * __n + #a) = #h;
        }),
        (false, false) => quote!(unsafe {
            *out.hessian.get_unchecked_mut(#a * __n + #b) += #h;
            *out.hessian.get_unchecked_mut(#b * __n + #a) += #h;
        }),
    }
}

/// The bodies a kernel's impl is made of.
pub struct Bodies {
    /// `LocalKernel::evaluate`'s.
    pub evaluate: TokenStream,
    /// `LocalKernel::value_gradient_lanes`'s, for a kernel without polygons ([`crate::lanes`]).
    pub lanes: Option<TokenStream>,
}

/// The bodies of `LocalKernel::evaluate` and, where the kernel has no polygons,
/// `LocalKernel::value_gradient_lanes`.
pub fn evaluate_body(spec: &Spec, prog: &mut Program) -> Bodies {
    let lay = layout(spec, prog);
    let outer_vars = prog.outer.vars.clone();
    let od = derivatives(&mut prog.outer.graph, prog.value, outer_vars.len());
    let sum_derivs: Vec<Derivs> = prog
        .sums
        .iter_mut()
        .map(|(w, t)| {
            let n = w.vars.len();
            derivatives(&mut w.graph, *t, n)
        })
        .collect();

    let outer_params = prog.outer.params.clone();
    let var_outer = |i: usize| outer_var(&lay, &outer_vars, i);
    let param_outer = |i: usize| param_expr(spec, &lay, outer_params[i], 0);
    let g = &prog.outer.graph;
    let mut oe = Emitter::new(g, "__o", &var_outer, &param_outer);

    let fixed_vars: Vec<usize> =
        (0..outer_vars.len()).filter(|&i| !matches!(outer_vars[i], Slot::Sum(_))).collect();
    let assign = prog.sums.is_empty();
    let sum_var = |j: usize| outer_vars.iter().position(|s| *s == Slot::Sum(j));

    let prelude = prelude(spec, &lay);

    // Sums whose outer weight F_{S_j} does not depend on any sum (F linear in the sums, as for a
    // cell's area or perimeter): one pass over the corners gives value, gradient and Hessian.
    let sum_vars: Vec<usize> =
        (0..outer_vars.len()).filter(|&i| matches!(outer_vars[i], Slot::Sum(_))).collect();
    let linear = !prog.sums.is_empty()
        && (0..prog.sums.len()).all(|j| {
            sum_var(j).is_some_and(|sv| {
                !depends_on(&prog.outer.graph, od.grad[sv], &|v| sum_vars.contains(&v))
            })
        });
    if linear {
        let evaluate = fused(spec, prog, &lay, &od, &sum_derivs, prelude, &outer_vars, &fixed_vars);
        return Bodies { evaluate, lanes: None };
    }

    let pass1 = sum_values(spec, prog, &lay);

    let value_code = oe.emit(&[prog.value]);
    let value = oe.get(prog.value);

    // Gradient and Hessian phases (outer).
    let grad_code = oe.emit(&od.grad);
    let hess_roots: Vec<Id> = od.hess.iter().flatten().copied().collect();
    let hess_code = oe.emit(&hess_roots);
    let (grad_store, hess_store_code) =
        fixed_stores(&oe, &lay, &od, &outer_vars, &fixed_vars, assign);

    // Pass 2: window gradients into dS_j, and window Hessians weighted by F_{S_j}.
    let SumChain { buffers, pass2, sum_grad, sum_hess } =
        sum_chain(spec, prog, &lay, &od, &sum_derivs, &oe, &outer_vars, &fixed_vars);
    let pass2 = corner_loops(prog, &lay, &pass2);

    let lanes = (prog.sums.is_empty() && lay.polygons.is_empty()).then(|| {
        let lets = quote!(#value_code #grad_code);
        crate::lanes::lanes(lets, &value, &grad_store, lay.fixed)
    });
    let lanes = lanes.flatten();
    let evaluate = quote! {
        #prelude
        #pass1
        #value_code
        out.value = #value;
        if out.wants_gradient() {
            let __hess = out.wants_hessian();
            if out.gradient.len() != __n || (__hess && out.hessian.len() != __n * __n) {
                return Err(::rigidity_core::LocalError::singular(None, "output buffers do not match the stencil"));
            }
            #grad_code
            #grad_store
            #buffers
            #pass2
            #sum_grad
            if __hess {
                #hess_code
                #hess_store_code
                #sum_hess
            }
        }
        Ok(())
    };
    Bodies { evaluate, lanes }
}

/// The stores of a window's Hessian, weighted by `__wt` (F_{S_j}), into the output: every
/// entry that is not the constant 0, at its corner's slots.
fn weighted_window_hessian(
    lay: &Layout,
    poly: usize,
    w: &Lowered,
    wd: &Derivs,
    we: &Emitter<'_>,
) -> TokenStream {
    let mut hstore = TokenStream::new();
    for a in 0..w.vars.len() {
        for b in a..w.vars.len() {
            let h = wd.hess[a][b - a];
            if w.graph.constant(h) == Some(0.0) {
                continue;
            }
            let (sa, sb) = (slot_expr(lay, w.vars[a], poly), slot_expr(lay, w.vars[b], poly));
            let hv = we.get(h);
            hstore.extend(hess_store(&sa, &sb, &quote!((__wt * #hv)), a == b, false));
        }
    }
    hstore
}

/// Pass 2 and the chain rule through the sums: per sum j the dS_j buffer, the corner loop's
/// body accumulating dS_j and the window Hessian weighted by F_{S_j}, F_{S_j} dS_j into the
/// gradient, and the outer second derivatives involving S_j.
struct SumChain {
    buffers: TokenStream,
    /// Each sum's part of the corner loop.
    pass2: Vec<TokenStream>,
    sum_grad: TokenStream,
    sum_hess: TokenStream,
}

#[allow(clippy::too_many_arguments)]
fn sum_chain(
    spec: &Spec,
    prog: &Program,
    lay: &Layout,
    od: &Derivs,
    sum_derivs: &[Derivs],
    oe: &Emitter<'_>,
    outer_vars: &[Slot],
    fixed_vars: &[usize],
) -> SumChain {
    let g = &prog.outer.graph;
    let sum_var = |j: usize| outer_vars.iter().position(|s| *s == Slot::Sum(j));
    let h_of = |i: usize, j: usize| od.h(i, j);
    let mut buffers = TokenStream::new();
    let mut pass2 = vec![TokenStream::new(); prog.sums.len()];
    let mut sum_grad = TokenStream::new();
    let mut sum_hess = TokenStream::new();
    for (j, ((w, _), wd)) in prog.sums.iter().zip(sum_derivs).enumerate() {
        let Some(sv) = sum_var(j) else { continue };
        let ds = format_ident!("__ds{}", j);
        let ds_stack = format_ident!("__ds{}_stack", j);
        let ds_heap = format_ident!("__ds{}_heap", j);
        buffers.extend(quote!(
            let mut #ds_stack = [0.0f64; #STACK];
            let mut #ds_heap: ::std::vec::Vec<f64> = ::std::vec::Vec::new();
            let #ds: &mut [f64] = if __n <= #STACK { &mut #ds_stack[..__n] } else { #ds_heap.resize(__n, 0.0); &mut #ds_heap[..] };
        ));
        let poly = lay.sum_polygon[j];
        let wv = window_var(lay, w, poly);
        let wp = |i: usize| param_expr(spec, lay, w.params[i], poly);
        let mut we = Emitter::new(&w.graph, &format!("__w{j}_"), &wv, &wp);
        let mut body = we.emit(&wd.grad);
        for (v, &gid) in wd.grad.iter().enumerate() {
            if w.graph.constant(gid) == Some(0.0) {
                continue;
            }
            let s = slot_expr(lay, w.vars[v], poly);
            let gv = we.get(gid);
            body.extend(quote!(unsafe { *#ds.get_unchecked_mut(#s) += #gv; }));
        }
        let roots: Vec<Id> = wd.hess.iter().flatten().copied().collect();
        let hbody = we.emit(&roots);
        let weight = oe.get(od.grad[sv]);
        let hstore = weighted_window_hessian(lay, poly, w, wd, &we);
        if g.constant(od.grad[sv]) != Some(0.0) {
            body.extend(quote!(if __hess { let __wt: f64 = #weight; #hbody #hstore }));
        }
        pass2[j] = quote!({ #body });

        // Gradient: F_{S_j} dS_j.
        if g.constant(od.grad[sv]) != Some(0.0) {
            sum_grad.extend(quote!(for __a in 0..__n { out.gradient[__a] += #weight * #ds[__a]; }));
        }
        // Hessian: cross terms with fixed variables and with other sums.
        for &i in fixed_vars {
            let h = h_of(i, sv);
            if g.constant(h) == Some(0.0) {
                continue;
            }
            let si = slot_expr(lay, outer_vars[i], 0);
            let hv = oe.get(h);
            sum_hess.extend(quote!(for __a in 0..__n {
                let __v = #hv * #ds[__a];
                out.hessian[__a * __n + #si] += __v;
                out.hessian[#si * __n + __a] += __v;
            }));
        }
        for l in j..prog.sums.len() {
            let Some(lv) = sum_var(l) else { continue };
            let h = h_of(sv, lv);
            if g.constant(h) == Some(0.0) {
                continue;
            }
            let hv = oe.get(h);
            let dl = format_ident!("__ds{}", l);
            sum_hess.extend(if l == j {
                quote!(for __a in 0..__n { let __v = #hv * #ds[__a]; if __v != 0.0 { for __b in 0..__n { out.hessian[__a * __n + __b] += __v * #ds[__b]; } } })
            } else {
                quote!(for __a in 0..__n { for __b in 0..__n { out.hessian[__a * __n + __b] += #hv * (#ds[__a] * #dl[__b] + #dl[__a] * #ds[__b]); } })
            });
        }
    }
    SumChain { buffers, pass2, sum_grad, sum_hess }
}

/// Checks on the stencil length and the per-corner parameters' lengths; `__n` is the stencil
/// length and, with one polygon, `__nc` its number of corners; with several, `__nc0`, `__nc1`, ...
/// are read from `params.corners`.
fn prelude(spec: &Spec, lay: &Layout) -> TokenStream {
    let fixed = lay.fixed;
    let name = spec.name.to_string();
    let mut prelude = TokenStream::new();
    prelude.extend(quote!(let __n = q.len();));
    match &lay.polygons[..] {
        [] => prelude.extend(quote!(
            if __n != #fixed {
                return Err(::rigidity_core::LocalError::singular(None, format!("constraint `{}` reads {} slots; the stencil has {}", #name, #fixed, __n)));
            }
        )),
        [(_, d, _)] => {
            let min = fixed + 3 * d;
            let dl = proc_macro2::Literal::usize_unsuffixed(*d);
            let message = format!("constraint `{{}}` reads {{}} fixed slots and a polygon of at least 3 corners ({d} slots each); the stencil has {{}}");
            prelude.extend(quote!(
                if __n < #min || (__n - #fixed) % #dl != 0 {
                    return Err(::rigidity_core::LocalError::singular(None, format!(#message, #name, #fixed, __n)));
                }
                let __nc = (__n - #fixed) / #dl;
            ));
        }
        polygons => {
            let counts: Vec<&Ident> = polygons.iter().map(|(_, _, nc)| nc).collect();
            let dims: Vec<Literal> =
                polygons.iter().map(|(_, d, _)| Literal::usize_unsuffixed(*d)).collect();
            let ps: Vec<usize> = (0..polygons.len()).collect();
            let message = "constraint `{}` reads {} fixed slots and polygons of {:?} corners (at least 3 each); the stencil has {}";
            prelude.extend(quote!(
                #(let #counts = params.corners[#ps];)*
                if #(#counts < 3 ||)* __n != #fixed #(+ #dims * #counts)* {
                    return Err(::rigidity_core::LocalError::singular(None, format!(#message, #name, #fixed, params.corners, __n)));
                }
            ));
        }
    }
    for (p, poly) in spec.params.iter().zip(&lay.param_polygon) {
        let Some(poly) = *poly else { continue };
        let (pn, nc) = (&p.name, lay.count(poly));
        let ps = pn.to_string();
        prelude.extend(quote!(
            if params.#pn.len() != #nc {
                return Err(::rigidity_core::LocalError::singular(None, format!(
                    "parameter `{}` has {} entries for a polygon of {} corners", #ps, params.#pn.len(), #nc)));
            }
        ));
    }
    prelude
}

/// Corner indices k + o (mod n) for every offset a window over polygon `p` reads, n its corner
/// count.
fn corner_indices(prog: &Program, lay: &Layout, p: usize) -> TokenStream {
    let nc = lay.count(p);
    let mut offsets: Vec<i64> =
        lay.sums_over(p).into_iter().flat_map(|j| prog.sums[j].0.offsets()).collect();
    offsets.sort();
    offsets.dedup();
    offsets
        .iter()
        .map(|&o| {
            let k = corner_ident(o);
            // The polygon has at least 3 corners, so offsets up to 2 wrap with one comparison.
            let m = o.unsigned_abs() as usize;
            if o == 0 {
                quote!(let #k = __k;)
            } else if o > 0 && m < 3 {
                quote!(let #k = if __k + #m >= #nc { __k + #m - #nc } else { __k + #m };)
            } else if o < 0 && m < 3 {
                quote!(let #k = if __k >= #m { __k - #m } else { __k + #nc - #m };)
            } else {
                quote!(let #k = ((__k as i64 + #o).rem_euclid(#nc as i64)) as usize;)
            }
        })
        .collect()
}

/// One loop over the corners of each polygon that sums run over, holding those sums' `parts`.
fn corner_loops(prog: &Program, lay: &Layout, parts: &[TokenStream]) -> TokenStream {
    let mut loops = TokenStream::new();
    for p in 0..lay.polygons.len() {
        let sums = lay.sums_over(p);
        if sums.is_empty() {
            continue;
        }
        let (nc, ci) = (lay.count(p), corner_indices(prog, lay, p));
        let body = sums.iter().map(|&j| &parts[j]);
        loops.extend(quote!(for __k in 0..#nc { #ci #(#body)* }));
    }
    loops
}

/// Pass 1: the sums' values `__s{j}`, each one loop over its polygon's corners.
fn sum_values(spec: &Spec, prog: &Program, lay: &Layout) -> TokenStream {
    let mut pass1 = TokenStream::new();
    for (j, (w, t)) in prog.sums.iter().enumerate() {
        let poly = lay.sum_polygon[j];
        let s = format_ident!("__s{}", j);
        let wv = window_var(lay, w, poly);
        let wp = |i: usize| param_expr(spec, lay, w.params[i], poly);
        let mut we = Emitter::new(&w.graph, &format!("__w{j}_"), &wv, &wp);
        let body = we.emit(&[*t]);
        let tv = we.get(*t);
        let (nc, ci) = (lay.count(poly), corner_indices(prog, lay, poly));
        pass1.extend(quote!(let mut #s = 0.0f64;));
        pass1.extend(quote!(for __k in 0..#nc { #ci #body #s += #tv; }));
    }

    pass1
}

/// One pass over the corners when F is linear in every sum: the weights F_{S_j} are known before
/// the loop, so each corner's window gradient and Hessian go straight into the output, weighted.
/// dS_j is kept only when a cross term F_{S_j x} needs it.
#[allow(clippy::too_many_arguments)]
fn fused(
    spec: &Spec,
    prog: &Program,
    lay: &Layout,
    od: &Derivs,
    sum_derivs: &[Derivs],
    prelude: TokenStream,
    outer_vars: &[Slot],
    fixed_vars: &[usize],
) -> TokenStream {
    let g = &prog.outer.graph;
    let outer_params = prog.outer.params.clone();
    let var_outer = |i: usize| outer_var(lay, outer_vars, i);
    let param_outer = |i: usize| param_expr(spec, lay, outer_params[i], 0);
    let mut oe = Emitter::new(g, "__o", &var_outer, &param_outer);
    let sum_var =
        |j: usize| outer_vars.iter().position(|s| *s == Slot::Sum(j)).expect("every sum is read");
    let h_of = |i: usize, j: usize| od.h(i, j);

    // The weights, before the loop (they read fixed variables and parameters only).
    let weights: Vec<Id> = (0..prog.sums.len()).map(|j| od.grad[sum_var(j)]).collect();
    let weight_code = oe.emit(&weights);
    let (mut buffers, mut sums_init) = (TokenStream::new(), TokenStream::new());
    let mut body = vec![TokenStream::new(); prog.sums.len()];
    let mut cross: Vec<TokenStream> = Vec::new();
    for (j, ((w, t), wd)) in prog.sums.iter().zip(sum_derivs).enumerate() {
        let sv = sum_var(j);
        // Fixed variables with a cross term F_{S_j x}: those need dS_j.
        let crossing: Vec<usize> =
            fixed_vars.iter().copied().filter(|&i| g.constant(h_of(i, sv)) != Some(0.0)).collect();
        let part = FusedSum { spec, lay, j, w, t: *t, wd, weight: oe.get(weights[j]) };
        let (buffer, init, b) = part.emit(!crossing.is_empty());
        buffers.extend(buffer);
        sums_init.extend(init);
        body[j] = b;
        let ds = format_ident!("__ds{}", j);
        for &i in &crossing {
            let si = slot_expr(lay, outer_vars[i], 0);
            let hv = oe.get(h_of(i, sv));
            cross.push(quote!((#hv, #si, &*#ds)));
        }
    }
    let corner_loops = corner_loops(prog, lay, &body);
    let value_code = oe.emit(&[prog.value]);
    let value = oe.get(prog.value);
    let grad_code = oe.emit(&od.grad);
    let hess_roots: Vec<Id> = od.hess.iter().flatten().copied().collect();
    let hess_code = oe.emit(&hess_roots);
    let (grad_store, hess_store_code) = fixed_stores(&oe, lay, od, outer_vars, fixed_vars, false);
    let mut cross_code = TokenStream::new();
    if !cross.is_empty() {
        // Each (weight, slot, dS) triple: H[a][slot] and H[slot][a] += weight dS[a].
        cross_code.extend(quote!(for (__h, __si, __d) in [#(#cross),*] {
            for __a in 0..__n {
                let __v = __h * __d[__a];
                out.hessian[__a * __n + __si] += __v;
                out.hessian[__si * __n + __a] += __v;
            }
        }));
    }
    quote! {
        #prelude
        let __grad = out.wants_gradient();
        let __hess = __grad && out.wants_hessian();
        if __grad && (out.gradient.len() != __n || (__hess && out.hessian.len() != __n * __n)) {
            return Err(::rigidity_core::LocalError::singular(None, "output buffers do not match the stencil"));
        }
        #weight_code
        #buffers
        #sums_init
        #corner_loops
        #value_code
        out.value = #value;
        if __grad {
            #grad_code
            #grad_store
            if __hess {
                #hess_code
                #hess_store_code
                #cross_code
            }
        }
        Ok(())
    }
}

/// Sum j's part of the fused pass: its term `t` over the corners with derivatives `wd`, written
/// straight into the output with the weight F_{S_j} (`weight`, computed before the loop).
struct FusedSum<'a> {
    spec: &'a Spec,
    lay: &'a Layout,
    j: usize,
    w: &'a Lowered,
    t: Id,
    wd: &'a Derivs,
    weight: TokenStream,
}

impl FusedSum<'_> {
    /// The dS_j buffer (where a cross term needs it: `keep_ds`), the running sum's declaration,
    /// and the per-corner body.
    fn emit(&self, keep_ds: bool) -> (TokenStream, TokenStream, TokenStream) {
        let (spec, lay, j, w, wd) = (self.spec, self.lay, self.j, self.w, self.wd);
        let s = format_ident!("__s{}", j);
        let init = quote!(let mut #s = 0.0f64;);
        let ds = format_ident!("__ds{}", j);
        let mut buffer = TokenStream::new();
        if keep_ds {
            let ds_stack = format_ident!("__ds{}_stack", j);
            let ds_heap = format_ident!("__ds{}_heap", j);
            buffer.extend(quote!(
                let mut #ds_stack = [0.0f64; #STACK];
                let mut #ds_heap: ::std::vec::Vec<f64> = ::std::vec::Vec::new();
                let #ds: &mut [f64] = if !__hess { &mut #ds_stack[..0] } else if __n <= #STACK { &mut #ds_stack[..__n] } else { #ds_heap.resize(__n, 0.0); &mut #ds_heap[..] };
            ));
        }
        let poly = lay.sum_polygon[j];
        let wv = window_var(lay, w, poly);
        let wp = |i: usize| param_expr(spec, lay, w.params[i], poly);
        let mut we = Emitter::new(&w.graph, &format!("__w{j}_"), &wv, &wp);
        let value = we.emit(&[self.t]);
        let tv = we.get(self.t);
        let grad = we.emit(&wd.grad);
        let weight = &self.weight;
        let mut gstore = TokenStream::new();
        let mut dsstore = TokenStream::new();
        for (v, &gid) in wd.grad.iter().enumerate() {
            if w.graph.constant(gid) == Some(0.0) {
                continue;
            }
            let sl = slot_expr(lay, w.vars[v], poly);
            let gv = we.get(gid);
            gstore.extend(quote!(unsafe { *out.gradient.get_unchecked_mut(#sl) += __wt * #gv; }));
            if keep_ds {
                dsstore.extend(quote!(unsafe { *#ds.get_unchecked_mut(#sl) += #gv; }));
            }
        }
        let roots: Vec<Id> = wd.hess.iter().flatten().copied().collect();
        let hess = we.emit(&roots);
        let hstore = weighted_window_hessian(lay, poly, w, wd, &we);
        let body = quote!({
            #value
            #s += #tv;
            if __grad {
                let __wt: f64 = #weight;
                #grad
                #gstore
                if __hess {
                    #dsstore
                    #hess
                    #hstore
                }
            }
        });
        (buffer, init, body)
    }
}

/// Variable loads of a window graph over polygon `poly`.
fn window_var<'a>(
    lay: &'a Layout,
    w: &'a Lowered,
    poly: usize,
) -> impl Fn(usize) -> TokenStream + 'a {
    move |i| {
        let s = slot_expr(lay, w.vars[i], poly);
        quote!(unsafe { *q.get_unchecked(#s) })
    }
}
