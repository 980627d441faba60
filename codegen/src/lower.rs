//! From the written expression to scalar graphs: points become pairs of scalars, and every cyclic
//! sum becomes a *window* graph (its term, in the corners p[k + o] it reads) and one variable of the
//! *outer* graph (its value). Type errors (point where a scalar is expected, and so on) are found
//! here, with the span of the offending token.

use std::collections::HashMap;

use proc_macro2::Span;
use syn::spanned::Spanned;
use syn::{BinOp, Expr, Ident, Lit, UnOp};

use crate::graph::{Graph, Id};
use crate::spec::{InputKind, ParamKind, Returns, Spec};

/// What a graph variable stands for in the constraint's stencil.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Slot {
    /// Component `comp` of non-polygon input `input`.
    Fixed { input: usize, comp: usize },
    /// Component `comp` of corner k + `offset` of the sum's polygon (window graphs only).
    Corner { offset: i64, comp: usize },
    /// The value of sum `sum` (outer graph only).
    Sum(usize),
}

/// What a graph parameter reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ParamRef {
    Scalar(usize),
    Vector(usize, usize),
    Corner {
        param: usize,
        offset: i64,
        comp: usize,
    },
    /// The number of corners `n` of the sum's polygon (in the outer graph: of the one polygon).
    CornerCount,
}

/// One graph with the meaning of its variables and parameters.
#[derive(Debug, Default, Clone)]
pub struct Lowered {
    pub graph: Graph,
    pub vars: Vec<Slot>,
    pub params: Vec<ParamRef>,
    var_index: HashMap<Slot, usize>,
    param_index: HashMap<ParamRef, usize>,
}

impl Lowered {
    fn var(&mut self, slot: Slot) -> Id {
        let n = self.vars.len();
        let i = *self.var_index.entry(slot).or_insert(n);
        if i == n {
            self.vars.push(slot);
        }
        self.graph.var(i)
    }

    fn param(&mut self, p: ParamRef) -> Id {
        let n = self.params.len();
        let i = *self.param_index.entry(p).or_insert(n);
        if i == n {
            self.params.push(p);
        }
        self.graph.param(i)
    }

    /// Corner offsets read by this graph (variables and parameters), sorted.
    pub fn offsets(&self) -> Vec<i64> {
        let mut o: Vec<i64> = self
            .vars
            .iter()
            .filter_map(|s| if let Slot::Corner { offset, .. } = s { Some(*offset) } else { None })
            .chain(self.params.iter().filter_map(|p| {
                if let ParamRef::Corner { offset, .. } = p {
                    Some(*offset)
                } else {
                    None
                }
            }))
            .collect();
        o.sort();
        o.dedup();
        o
    }
}

/// The lowered constraint: the outer graph and one window graph per cyclic sum.
#[derive(Debug, Clone)]
pub struct Program {
    pub outer: Lowered,
    pub value: Id,
    pub sums: Vec<(Lowered, Id)>,
    /// The input index of each sum's polygon, whose corners its window reads.
    pub sum_polygon: Vec<usize>,
    /// For each parameter: the input index of the polygon a per-corner parameter follows.
    pub param_polygon: Vec<Option<usize>>,
}

/// A value of the language: a scalar, or a point (a vector of 2 or 3 components).
#[derive(Debug, Clone, Copy)]
enum Val {
    S(Id),
    V(Vector),
}

/// A point's components; `c[dim..]` is unused.
#[derive(Debug, Clone, Copy)]
struct Vector {
    c: [Id; 3],
    dim: usize,
}

impl Vector {
    fn new(c: &[Id]) -> Self {
        let mut v = Vector { c: [c[0]; 3], dim: c.len() };
        v.c[..c.len()].copy_from_slice(c);
        v
    }

    fn comps(&self) -> &[Id] {
        &self.c[..self.dim]
    }

    /// Componentwise `f`.
    fn map(self, mut f: impl FnMut(Id) -> Id) -> Self {
        let c: Vec<Id> = self.comps().iter().map(|&x| f(x)).collect();
        Vector::new(&c)
    }
}

/// "a 2D point", "a 3D point".
fn point_name(dim: usize) -> String {
    format!("a {dim}D point")
}

/// Which graph an expression is being lowered into.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Ctx {
    Outer,
    Window(usize),
}

struct Lowerer<'a> {
    spec: &'a Spec,
    /// The functions of the source a constraint may call.
    helpers: &'a [Spec],
    /// The helpers being inlined, outermost first (to refuse recursion).
    calls: Vec<String>,
    /// While a helper is inlined: the first of `locals` it can see (its arguments and lets).
    barrier: Option<usize>,
    outer: Lowered,
    sums: Vec<(Lowered, Id, Ident)>,
    /// Each sum's polygon, once its term indexes one, and the span of its `sum`.
    sum_polygon: Vec<(Option<usize>, Span)>,
    memo: HashMap<(Ctx, usize), Val>,
    /// Bindings of the blocks being lowered (`{ let a = ...; expr }`), innermost last.
    locals: Vec<(Ident, Ctx, Val)>,
}

const FUNCTIONS: &str = "sqrt, exp, ln, sin, cos, tan, acos, asin, atan2, hypot, abs, pos, min, max, powi, powf, dot, cross, norm, norm2, angle, vec2, vec3, sum";

/// Whether `name` is a function of the language (a source cannot define one of that name).
pub fn is_builtin(name: &str) -> bool {
    FUNCTIONS.split(", ").any(|f| f == name)
}

/// Named constants: `PI`, `TAU`, `E`, alone or as `std::f64::consts::PI` (also `core::` and
/// `f64::consts::`).
fn constant(path: &syn::Path) -> Option<f64> {
    let names: Vec<String> = path.segments.iter().map(|s| s.ident.to_string()).collect();
    let (last, prefix) = names.split_last()?;
    let prefixes: [&[&str]; 4] =
        [&[], &["std", "f64", "consts"], &["core", "f64", "consts"], &["f64", "consts"]];
    if !prefixes.iter().any(|p| p.iter().copied().eq(prefix.iter().map(String::as_str))) {
        return None;
    }
    match last.as_str() {
        "PI" => Some(std::f64::consts::PI),
        "TAU" => Some(std::f64::consts::TAU),
        "E" => Some(std::f64::consts::E),
        _ => None,
    }
}

fn err(span: Span, msg: impl std::fmt::Display) -> syn::Error {
    syn::Error::new(span, msg)
}

impl<'a> Lowerer<'a> {
    fn low(&mut self, ctx: Ctx) -> &mut Lowered {
        match ctx {
            Ctx::Outer => &mut self.outer,
            Ctx::Window(j) => &mut self.sums[j].0,
        }
    }

    fn g(&mut self, ctx: Ctx) -> &mut Graph {
        &mut self.low(ctx).graph
    }

    fn scalar(&self, v: Val, span: Span, what: &str) -> syn::Result<Id> {
        match v {
            Val::S(s) => Ok(s),
            Val::V(..) => {
                Err(err(span, format!("type mismatch: {what} expects a scalar, found a point")))
            }
        }
    }

    fn point(&self, v: Val, span: Span, what: &str) -> syn::Result<Vector> {
        match v {
            Val::V(p) => Ok(p),
            Val::S(_) => {
                Err(err(span, format!("type mismatch: {what} expects a point, found a scalar")))
            }
        }
    }

    /// A 2D point, for what only exists in the plane (`angle`).
    fn point2(&self, v: Val, arg: &Expr, what: &str) -> syn::Result<(Id, Id)> {
        let p = self.point_arg(v, arg, what)?;
        if p.dim != 2 {
            return Err(err(
                arg.span(),
                format!("type mismatch: {what} expects a 2D point, found {}", point_name(p.dim)),
            ));
        }
        Ok((p.c[0], p.c[1]))
    }

    /// Like [`point`](Self::point), naming a scalar parameter passed where a point belongs.
    fn point_arg(&self, v: Val, arg: &Expr, what: &str) -> syn::Result<Vector> {
        if let (Val::S(_), Expr::Path(p)) = (v, arg) {
            if let Some(id) = p.path.get_ident() {
                if self.spec.params.iter().any(|q| &q.name == id && q.kind == ParamKind::Scalar) {
                    return Err(err(
                        arg.span(),
                        format!("`{id}` is a parameter of type f64, used as a point by {what}"),
                    ));
                }
            }
        }
        self.point(v, arg.span(), what)
    }

    fn sum_index(&self, ctx: Ctx) -> Option<&Ident> {
        match ctx {
            Ctx::Window(j) => Some(&self.sums[j].2),
            Ctx::Outer => None,
        }
    }

    /// A name: a let-binding (latest before `scope`), an input or a parameter.
    fn name(&mut self, ctx: Ctx, ident: &Ident, scope: usize) -> syn::Result<Val> {
        let visible = &self.locals[self.barrier.unwrap_or(0)..];
        if self.barrier.is_some() {
            return match visible.iter().rev().find(|(n, _, _)| n == ident) {
                Some((_, _, v)) => Ok(*v),
                None => Err(err(
                    ident.span(),
                    format!(
                        "cannot find `{ident}` in the helper `{}`: not one of its arguments or let-bindings",
                        self.calls.last().map(String::as_str).unwrap_or_default()
                    ),
                )),
            };
        }
        if let Some((_, c, v)) = visible.iter().rev().find(|(n, _, _)| n == ident) {
            if *c == ctx {
                return Ok(*v);
            }
            let msg = match (c, ctx) {
                (Ctx::Window(_), Ctx::Outer) => {
                    format!("`{ident}` is bound inside a sum and cannot be used outside it")
                }
                (Ctx::Outer, _) => format!(
                    "`{ident}` is bound in a block outside this sum, and a sum's term cannot read it; bind it with a top-level `let` or inside the sum"
                ),
                _ => format!("`{ident}` is bound inside another sum and cannot be used in this one"),
            };
            return Err(err(ident.span(), msg));
        }
        if let Some(i) = self.spec.lets[..scope].iter().rposition(|(n, _)| n == ident) {
            if let Some(v) = self.memo.get(&(ctx, i)) {
                return Ok(*v);
            }
            let expr = self.spec.lets[i].1.clone();
            let v = self.expr(ctx, &expr, i)?;
            self.memo.insert((ctx, i), v);
            return Ok(v);
        }
        if self.sum_index(ctx) == Some(ident) {
            return Err(err(ident.span(), format!("the sum index `{ident}` can only index a polygon, as p[{ident}], p[{ident} + 1] or p[{ident} - 1]")));
        }
        if let Some(i) = self.spec.inputs.iter().position(|p| &p.name == ident) {
            let kind = self.spec.inputs[i].kind;
            let low = self.low(ctx);
            return match kind {
                InputKind::Scalar => Ok(Val::S(low.var(Slot::Fixed { input: i, comp: 0 }))),
                InputKind::Point | InputKind::Point3 => {
                    let d = kind.fixed_slots();
                    let c: Vec<Id> =
                        (0..d).map(|comp| low.var(Slot::Fixed { input: i, comp })).collect();
                    let p = Vector::new(&c);
                    Ok(Val::V(match self.spec.periodic.as_ref().and_then(|pb| pb.shift[i]) {
                        Some(sp) => {
                            let low = self.low(ctx);
                            let s: Vec<Id> =
                                (0..d).map(|comp| low.param(ParamRef::Vector(sp, comp))).collect();
                            self.image(ctx, p, &s)
                        }
                        None => p,
                    }))
                }
                InputKind::Polygon | InputKind::Polygon3 => Err(err(ident.span(), format!("the polygon `{ident}` must be indexed inside a sum, as sum(k, ... {ident}[k] ...)"))),
            };
        }
        if let Some(i) = self.spec.params.iter().position(|p| &p.name == ident) {
            let kind = self.spec.params[i].kind;
            let low = self.low(ctx);
            return match kind {
                ParamKind::Scalar => Ok(Val::S(low.param(ParamRef::Scalar(i)))),
                ParamKind::Vector | ParamKind::Vector3 => {
                    let d = kind.len(0);
                    let c: Vec<Id> = (0..d).map(|comp| low.param(ParamRef::Vector(i, comp))).collect();
                    Ok(Val::V(Vector::new(&c)))
                }
                ParamKind::Corners | ParamKind::Corners3 => Err(err(ident.span(), format!("the per-corner parameter `{ident}` must be indexed inside a sum, as {ident}[k]"))),
            };
        }
        if ident == "n" && !self.spec.polygons().is_empty() {
            if ctx == Ctx::Outer && self.spec.polygons().len() > 1 {
                return Err(err(ident.span(), "`n` is the corner count of a sum's polygon: with several polygons it is defined only inside a sum"));
            }
            return Ok(Val::S(self.low(ctx).param(ParamRef::CornerCount)));
        }
        if ident == "k" || ident == "i" || ident == "j" {
            return Err(err(ident.span(), format!("`{ident}` is not defined here; a sum index is only defined inside its sum(...)")));
        }
        Err(err(
            ident.span(),
            format!("cannot find `{ident}`: not an input, a parameter or a let-binding"),
        ))
    }

    /// The periodic image (1 + eps) (p + sx a1 + sy a2 [+ sz a3]) of a point `p` with shift `s`
    /// (module docs of [`crate::spec`]): a1 = (lx, 0, 0), a2 = (gamma ly, ly, 0), a3 = (0, 0, lz).
    fn image(&mut self, ctx: Ctx, p: Vector, s: &[Id]) -> Vector {
        let pb = self.spec.periodic.as_ref().expect("images are taken in a periodic box");
        let (gi, ei, lxi, lyi, lzi) = (pb.gamma, pb.eps, pb.lx, pb.ly, pb.lz);
        let low = self.low(ctx);
        let gamma = low.var(Slot::Fixed { input: gi, comp: 0 });
        let eps = low.var(Slot::Fixed { input: ei, comp: 0 });
        let (lx, ly) = (low.param(ParamRef::Scalar(lxi)), low.param(ParamRef::Scalar(lyi)));
        let lz = lzi.map(|i| low.param(ParamRef::Scalar(i)));
        let g = &mut low.graph;
        let one = g.c(1.0);
        let scale = g.add(one, eps);
        let sxlx = g.mul(s[0], lx);
        let syly = g.mul(s[1], ly);
        let tilt = g.mul(syly, gamma);
        let dx = g.add(sxlx, tilt);
        let x = g.add(p.c[0], dx);
        let y = g.add(p.c[1], syly);
        let mut c = vec![g.mul(scale, x), g.mul(scale, y)];
        if let (3, Some(lz)) = (p.dim, lz) {
            let szlz = g.mul(s[2], lz);
            let z = g.add(p.c[2], szlz);
            c.push(g.mul(scale, z));
        }
        Vector::new(&c)
    }

    /// A call of a helper function: its arguments are lowered here, its body with only its own
    /// arguments and lets in sight.
    fn inline(
        &mut self,
        ctx: Ctx,
        h: &'a Spec,
        args: &[&Expr],
        scope: usize,
        span: Span,
    ) -> syn::Result<Val> {
        let name = h.name.to_string();
        if !h.callable() {
            return Err(err(span, format!("`{name}` reads parameters or a polygon, so it is a constraint and cannot be called; a called function takes `f64`, `Point` and `Point3` arguments")));
        }
        if self.calls.contains(&name) || self.spec.name == name {
            return Err(err(
                span,
                format!("`{name}` calls itself: helper functions cannot be recursive"),
            ));
        }
        if args.len() != h.inputs.len() {
            return Err(err(
                span,
                format!("`{name}` takes {} arguments, found {}", h.inputs.len(), args.len()),
            ));
        }
        let mut vals = Vec::with_capacity(args.len());
        for (a, input) in args.iter().zip(&h.inputs) {
            let v = self.expr(ctx, a, scope)?;
            let ok = match (input.kind, v) {
                (InputKind::Scalar, Val::S(_)) => true,
                (k, Val::V(p)) => k.point_dim() == Some(p.dim),
                _ => false,
            };
            if !ok {
                let want = match input.kind {
                    InputKind::Scalar => "a scalar".to_string(),
                    k => point_name(k.fixed_slots()),
                };
                let found = match v {
                    Val::S(_) => "a scalar".to_string(),
                    Val::V(p) => point_name(p.dim),
                };
                return Err(err(
                    a.span(),
                    format!(
                        "type mismatch: argument `{}` of `{name}` is {want}, found {found}",
                        input.name
                    ),
                ));
            }
            vals.push(v);
        }
        let (depth, saved) = (self.locals.len(), self.barrier);
        self.barrier = Some(depth);
        self.calls.push(name.clone());
        for (input, v) in h.inputs.iter().zip(vals) {
            self.locals.push((input.name.clone(), ctx, v));
        }
        let result = (|| {
            for (n, e) in &h.lets {
                let v = self.expr(ctx, e, scope)?;
                self.locals.push((n.clone(), ctx, v));
            }
            self.expr(ctx, &h.body, scope)
        })();
        self.calls.pop();
        self.barrier = saved;
        self.locals.truncate(depth);
        let v = result?;
        let ok = match (h.returns, v) {
            (Returns::Scalar, Val::S(_)) => true,
            (Returns::Point, Val::V(p)) => p.dim == 2,
            (Returns::Point3, Val::V(p)) => p.dim == 3,
            _ => false,
        };
        if !ok {
            return Err(err(
                h.body.span(),
                format!("`{name}` does not return the type it declares"),
            ));
        }
        Ok(v)
    }

    /// `p[k + o]` inside a sum.
    fn index(&mut self, ctx: Ctx, base: &Expr, index: &Expr, span: Span) -> syn::Result<Val> {
        if self.barrier.is_some() {
            return Err(err(
                base.span(),
                "a helper function cannot index a polygon; pass it the corners",
            ));
        }
        let Expr::Path(bp) = base else {
            return Err(err(
                base.span(),
                "only a polygon input or a per-corner parameter can be indexed",
            ));
        };
        let Some(name) = bp.path.get_ident() else {
            return Err(err(
                base.span(),
                "only a polygon input or a per-corner parameter can be indexed",
            ));
        };
        let (Some(k), Ctx::Window(j)) = (self.sum_index(ctx).cloned(), ctx) else {
            return Err(err(
                index.span(),
                "sum index outside a sum: a polygon is indexed only inside sum(k, ...)",
            ));
        };
        let offset = parse_offset(index, &k)?;
        if let Some(i) = self.spec.inputs.iter().position(|p| &p.name == name) {
            let Some(d) = self.spec.inputs[i].kind.corner_dim() else {
                return Err(err(
                    base.span(),
                    format!("`{name}` is not a polygon and cannot be indexed"),
                ));
            };
            match self.sum_polygon[j].0 {
                Some(other) if other != i => {
                    return Err(err(
                        base.span(),
                        format!(
                            "a sum runs over the corners of one polygon, and this term indexes `{}` and `{name}`",
                            self.spec.inputs[other].name
                        ),
                    ))
                }
                _ => self.sum_polygon[j].0 = Some(i),
            }
            let low = self.low(ctx);
            let c: Vec<Id> = (0..d).map(|comp| low.var(Slot::Corner { offset, comp })).collect();
            let p = Vector::new(&c);
            return Ok(Val::V(match self.spec.periodic.as_ref().and_then(|pb| pb.shift[i]) {
                Some(sp) => {
                    let low = self.low(ctx);
                    let s: Vec<Id> = (0..d)
                        .map(|comp| low.param(ParamRef::Corner { param: sp, offset, comp }))
                        .collect();
                    self.image(ctx, p, &s)
                }
                None => p,
            }));
        }
        if let Some(i) = self.spec.params.iter().position(|p| &p.name == name) {
            let Some(d) = self.spec.params[i].kind.corner_dim() else {
                return Err(err(base.span(), format!("`{name}` is a parameter of one value, not one per corner (declare it `#[param] {name}: Polygon`)")));
            };
            let low = self.low(ctx);
            let c: Vec<Id> =
                (0..d).map(|comp| low.param(ParamRef::Corner { param: i, offset, comp })).collect();
            return Ok(Val::V(Vector::new(&c)));
        }
        let _ = span;
        Err(err(
            name.span(),
            format!("cannot find `{name}`: not a polygon input or a per-corner parameter"),
        ))
    }

    fn expr(&mut self, ctx: Ctx, e: &Expr, scope: usize) -> syn::Result<Val> {
        match e {
            Expr::Paren(p) => self.expr(ctx, &p.expr, scope),
            Expr::Group(g) => self.expr(ctx, &g.expr, scope),
            Expr::Lit(l) => match &l.lit {
                Lit::Float(f) => Ok(Val::S(self.g(ctx).c(f.base10_parse::<f64>()?))),
                Lit::Int(i) => Ok(Val::S(self.g(ctx).c(i.base10_parse::<f64>()?))),
                other => Err(err(other.span(), "expected a number")),
            },
            Expr::Path(p) => match p.path.get_ident() {
                Some(id) => match self.name(ctx, id, scope) {
                    Err(e) => constant(&p.path).map(|c| Val::S(self.g(ctx).c(c))).ok_or(e),
                    ok => ok,
                },
                None => match constant(&p.path) {
                    Some(c) => Ok(Val::S(self.g(ctx).c(c))),
                    None => Err(err(p.span(), "expected a name, or a constant PI, TAU or E (alone or as std::f64::consts::PI)")),
                },
            },
            Expr::Unary(u) => match u.op {
                UnOp::Neg(_) => match self.expr(ctx, &u.expr, scope)? {
                    Val::S(a) => Ok(Val::S(self.g(ctx).neg(a))),
                    Val::V(p) => {
                        let g = self.g(ctx);
                        Ok(Val::V(p.map(|x| g.neg(x))))
                    }
                },
                _ => Err(err(u.span(), "only unary minus is supported")),
            },
            Expr::Binary(b) => {
                let l = self.expr(ctx, &b.left, scope)?;
                let r = self.expr(ctx, &b.right, scope)?;
                self.binary(ctx, b.op, l, r)
            }
            Expr::Field(f) => {
                let v = self.expr(ctx, &f.base, scope)?;
                let p = self.point(v, f.base.span(), "a component access")?;
                let names = ["x", "y", "z"];
                match &f.member {
                    syn::Member::Named(n) => match names[..p.dim].iter().position(|c| n == c) {
                        Some(c) => Ok(Val::S(p.c[c])),
                        None => Err(err(n.span(), if p.dim == 2 {
                            "a 2D point has components `.x` and `.y`"
                        } else {
                            "a 3D point has components `.x`, `.y` and `.z`"
                        })),
                    },
                    m => Err(err(m.span(), "a point's components are named `.x`, `.y` (and `.z` in 3D)")),
                }
            }
            Expr::Index(ix) => self.index(ctx, &ix.expr, &ix.index, ix.span()),
            Expr::Block(b) => {
                let depth = self.locals.len();
                let n = b.block.stmts.len();
                let mut value = None;
                for (i, stmt) in b.block.stmts.iter().enumerate() {
                    match stmt {
                        syn::Stmt::Local(local) => {
                            let (syn::Pat::Ident(pi), Some(init)) = (&local.pat, &local.init) else {
                                return Err(err(local.span(), "expected `let name = expression;`"));
                            };
                            let v = self.expr(ctx, &init.expr, scope)?;
                            self.locals.push((pi.ident.clone(), ctx, v));
                        }
                        syn::Stmt::Expr(e, None) if i + 1 == n => value = Some(self.expr(ctx, e, scope)?),
                        other => return Err(err(other.span(), "a block holds `let` bindings followed by its value")),
                    }
                }
                self.locals.truncate(depth);
                value.ok_or_else(|| err(b.span(), "a block must end with its value (an expression without `;`)"))
            }
            Expr::Call(c) => {
                let Expr::Path(fp) = &*c.func else {
                    return Err(err(c.func.span(), "expected a function name"));
                };
                let Some(fname) = fp.path.get_ident() else {
                    return Err(err(fp.span(), format!("unknown function; the language has {FUNCTIONS}")));
                };
                let args: Vec<&Expr> = c.args.iter().collect();
                self.call(ctx, fname, &args, scope, c.span())
            }
            Expr::MethodCall(m) => {
                let mut args: Vec<&Expr> = vec![&m.receiver];
                args.extend(m.args.iter());
                self.call(ctx, &m.method, &args, scope, m.span())
            }
            other => Err(err(other.span(), "unsupported expression: the language has numbers, names, + - * /, function calls, .x/.y, p[k] and sum(k, ...)")),
        }
    }

    fn same_dim(&self, a: Vector, b: Vector, span: Span, what: &str) -> syn::Result<()> {
        if a.dim == b.dim {
            return Ok(());
        }
        Err(err(
            span,
            format!("type mismatch: {what} of {} and {}", point_name(a.dim), point_name(b.dim)),
        ))
    }

    fn binary(&mut self, ctx: Ctx, op: BinOp, l: Val, r: Val) -> syn::Result<Val> {
        let span = op.span();
        if let (Val::V(a), Val::V(b)) = (l, r) {
            if matches!(op, BinOp::Add(_) | BinOp::Sub(_)) {
                self.same_dim(a, b, span, "a sum or difference")?;
            }
        }
        let g = self.g(ctx);
        let zip = |g: &mut Graph, a: Vector, b: Vector, f: fn(&mut Graph, Id, Id) -> Id| {
            let c: Vec<Id> = a.comps().iter().zip(b.comps()).map(|(&x, &y)| f(g, x, y)).collect();
            Val::V(Vector::new(&c))
        };
        match (op, l, r) {
            (BinOp::Add(_), Val::S(a), Val::S(c)) => Ok(Val::S(g.add(a, c))),
            (BinOp::Add(_), Val::V(a), Val::V(b)) => Ok(zip(g, a, b, Graph::add)),
            (BinOp::Sub(_), Val::S(a), Val::S(c)) => Ok(Val::S(g.sub(a, c))),
            (BinOp::Sub(_), Val::V(a), Val::V(b)) => Ok(zip(g, a, b, Graph::sub)),
            (BinOp::Add(_) | BinOp::Sub(_), Val::V(..), Val::S(_))
            | (BinOp::Add(_) | BinOp::Sub(_), Val::S(_), Val::V(..)) => {
                Err(err(span, "type mismatch: cannot add or subtract a point and a scalar"))
            }
            (BinOp::Mul(_), Val::S(a), Val::S(c)) => Ok(Val::S(g.mul(a, c))),
            (BinOp::Mul(_), Val::S(s), Val::V(p)) | (BinOp::Mul(_), Val::V(p), Val::S(s)) => {
                Ok(Val::V(p.map(|x| g.mul(s, x))))
            }
            (BinOp::Mul(_), Val::V(..), Val::V(..)) => Err(err(
                span,
                "type mismatch: the product of two points is ambiguous; use dot(a, b) or cross(a, b)",
            )),
            (BinOp::Div(_), Val::S(a), Val::S(c)) => Ok(Val::S(g.div(a, c))),
            (BinOp::Div(_), Val::V(p), Val::S(s)) => Ok(Val::V(p.map(|x| g.div(x, s)))),
            (BinOp::Div(_), _, Val::V(..)) => {
                Err(err(span, "type mismatch: cannot divide by a point"))
            }
            _ => Err(err(span, "unsupported operator: the language has + - * / and unary -")),
        }
    }

    fn call(
        &mut self,
        ctx: Ctx,
        fname: &Ident,
        args: &[&Expr],
        scope: usize,
        span: Span,
    ) -> syn::Result<Val> {
        let name = fname.to_string();
        let arity = |n: usize| check_arity(&name, args.len(), n, span);
        if let Some(h) = self.helpers.iter().find(|h| h.name == *fname) {
            return self.inline(ctx, h, args, scope, span);
        }
        if name == "sum" {
            arity(2)?;
            return self.sum(ctx, fname, args, scope);
        }
        if name == "powi" {
            arity(2)?;
            let base = self.expr(ctx, args[0], scope)?;
            let b = self.scalar(base, args[0].span(), "powi")?;
            let n = int_literal(args[1]).ok_or_else(|| err(args[1].span(), "powi needs an integer literal exponent, as powi(x, 2); use powf for other exponents"))?;
            return Ok(Val::S(self.g(ctx).powi(b, n)));
        }
        let mut vals = Vec::with_capacity(args.len());
        for a in args {
            vals.push(self.expr(ctx, a, scope)?);
        }
        self.function(ctx, fname, args, &vals, span)
    }

    /// `sum(k, term)`: a window graph per component of the term (module docs).
    fn sum(&mut self, ctx: Ctx, fname: &Ident, args: &[&Expr], scope: usize) -> syn::Result<Val> {
        if self.barrier.is_some() {
            return Err(err(fname.span(), "a helper function cannot hold a sum"));
        }
        if ctx != Ctx::Outer {
            return Err(err(fname.span(), "sums cannot be nested"));
        }
        if self.spec.polygons().is_empty() {
            return Err(err(
                fname.span(),
                "sum(k, ...) runs over the corners of a polygon input, and this constraint has none",
            ));
        }
        let Expr::Path(ip) = args[0] else {
            return Err(err(
                args[0].span(),
                "the first argument of sum is the index name, as sum(k, ...)",
            ));
        };
        let Some(k) = ip.path.get_ident().cloned() else {
            return Err(err(
                args[0].span(),
                "the first argument of sum is the index name, as sum(k, ...)",
            ));
        };
        // A vector term is one sum per component, each its own window graph.
        let mut comps = Vec::with_capacity(3);
        let mut dim = 1;
        while comps.len() < dim {
            let j = self.sums.len();
            self.sums.push((Lowered::default(), 0, k.clone()));
            self.sum_polygon.push((None, fname.span()));
            self.sums[j].1 = match self.expr(Ctx::Window(j), args[1], scope)? {
                Val::S(t) => t,
                Val::V(p) => {
                    dim = p.dim;
                    p.c[comps.len()]
                }
            };
            comps.push(self.outer.var(Slot::Sum(j)));
        }
        Ok(if dim == 1 { Val::S(comps[0]) } else { Val::V(Vector::new(&comps)) })
    }

    /// A function of the language applied to its lowered arguments `vals`: the scalar ones here,
    /// those on points in [`Self::point_function`].
    fn function(
        &mut self,
        ctx: Ctx,
        fname: &Ident,
        args: &[&Expr],
        vals: &[Val],
        span: Span,
    ) -> syn::Result<Val> {
        let name = fname.to_string();
        let arity = |n: usize| check_arity(&name, args.len(), n, span);
        let s = |me: &Self, i: usize| me.scalar(vals[i], args[i].span(), &format!("`{name}`"));
        let unary = ["sqrt", "exp", "ln", "sin", "cos", "tan", "acos", "asin", "abs", "pos"];
        if unary.contains(&name.as_str()) {
            arity(1)?;
            let a = s(self, 0)?;
            let g = self.g(ctx);
            let r = match name.as_str() {
                "sqrt" => g.sqrt(a),
                "exp" => g.exp(a),
                "ln" => g.ln(a),
                "sin" => g.sin(a),
                "cos" => g.cos(a),
                "tan" => g.tan(a),
                "acos" => g.acos(a),
                "asin" => g.asin(a),
                "pos" => g.pos(a),
                _ => g.abs(a),
            };
            return Ok(Val::S(r));
        }
        match name.as_str() {
            "atan2" => {
                arity(2)?;
                let (y, x) = (s(self, 0)?, s(self, 1)?);
                Ok(Val::S(self.g(ctx).atan2(y, x)))
            }
            "min" | "max" => {
                // max(a, b) = b + pos(a - b), min(a, b) = a - pos(a - b): the derivative is the
                // active argument's (b's at a tie for max, a's for min).
                arity(2)?;
                let (a, b) = (s(self, 0)?, s(self, 1)?);
                let g = self.g(ctx);
                let d = g.sub(a, b);
                let p = g.pos(d);
                Ok(Val::S(if name == "max" { g.add(b, p) } else { g.sub(a, p) }))
            }
            _ => self.point_function(ctx, fname, args, vals, span),
        }
    }

    /// A function of the language on points (`angle`, `dot`, `cross`, `norm`, `norm2`) or making
    /// one (`vec2`, `vec3`), applied to its lowered arguments `vals`.
    fn point_function(
        &mut self,
        ctx: Ctx,
        fname: &Ident,
        args: &[&Expr],
        vals: &[Val],
        span: Span,
    ) -> syn::Result<Val> {
        let name = fname.to_string();
        let arity = |n: usize| check_arity(&name, args.len(), n, span);
        let s = |me: &Self, i: usize| me.scalar(vals[i], args[i].span(), &format!("`{name}`"));
        let p = |me: &Self, i: usize| me.point_arg(vals[i], args[i], &format!("`{name}`"));
        match name.as_str() {
            "angle" => {
                // The signed angle from a to b in (-pi, pi]: atan2(a x b, a . b), whose branch
                // cut is at antiparallel vectors, not at parallel ones.
                arity(2)?;
                let what = format!("`{name}`");
                let (ax, ay) = self.point2(vals[0], args[0], &what)?;
                let (bx, by) = self.point2(vals[1], args[1], &what)?;
                let g = self.g(ctx);
                let (u, v) = (g.mul(ax, by), g.mul(ay, bx));
                let cr = g.sub(u, v);
                let (u, v) = (g.mul(ax, bx), g.mul(ay, by));
                let dt = g.add(u, v);
                Ok(Val::S(g.atan2(cr, dt)))
            }
            "hypot" => {
                arity(2)?;
                let (x, y) = (s(self, 0)?, s(self, 1)?);
                let g = self.g(ctx);
                let (x2, y2) = (g.powi(x, 2), g.powi(y, 2));
                let n2 = g.add(x2, y2);
                Ok(Val::S(g.sqrt(n2)))
            }
            "powf" => {
                arity(2)?;
                let (x, c) = (s(self, 0)?, s(self, 1)?);
                let g = self.g(ctx);
                if g.is_varying(c) {
                    // x^y = exp(y ln x) when the exponent is differentiated too.
                    let l = g.ln(x);
                    let m = g.mul(c, l);
                    Ok(Val::S(g.exp(m)))
                } else {
                    Ok(Val::S(g.powf(x, c)))
                }
            }
            "dot" => {
                arity(2)?;
                let (a, b) = (p(self, 0)?, p(self, 1)?);
                self.same_dim(a, b, span, "`dot`")?;
                Ok(Val::S(dot(self.g(ctx), a.comps(), b.comps())))
            }
            "cross" => {
                arity(2)?;
                let (a, b) = (p(self, 0)?, p(self, 1)?);
                self.same_dim(a, b, span, "`cross`")?;
                let g = self.g(ctx);
                // 2D: the scalar a_x b_y - a_y b_x; 3D: the vector a x b.
                let mut c = |i: usize, j: usize| {
                    let (u, v) = (g.mul(a.c[i], b.c[j]), g.mul(a.c[j], b.c[i]));
                    g.sub(u, v)
                };
                if a.dim == 2 {
                    Ok(Val::S(c(0, 1)))
                } else {
                    let (x, y, z) = (c(1, 2), c(2, 0), c(0, 1));
                    Ok(Val::V(Vector::new(&[x, y, z])))
                }
            }
            "norm" | "norm2" => {
                arity(1)?;
                let a = p(self, 0)?;
                let g = self.g(ctx);
                let sq: Vec<Id> = a.comps().iter().map(|&x| g.powi(x, 2)).collect();
                let n2 = sq[1..].iter().fold(sq[0], |acc, &x| g.add(acc, x));
                Ok(Val::S(if name == "norm" { g.sqrt(n2) } else { n2 }))
            }
            "vec2" | "vec3" => {
                let d = if name == "vec2" { 2 } else { 3 };
                arity(d)?;
                let c = (0..d).map(|i| s(self, i)).collect::<syn::Result<Vec<Id>>>()?;
                Ok(Val::V(Vector::new(&c)))
            }
            _ => Err(err(
                fname.span(),
                format!("unknown function `{name}`; the language has {FUNCTIONS}"),
            )),
        }
    }
}

/// That a call of `name` has the `n` arguments it takes.
fn check_arity(name: &str, found: usize, n: usize, span: Span) -> syn::Result<()> {
    if found == n {
        return Ok(());
    }
    let plural = if n == 1 { "" } else { "s" };
    Err(err(span, format!("`{name}` takes {n} argument{plural}, found {found}")))
}

/// sum_i a_i b_i.
fn dot(g: &mut Graph, a: &[Id], b: &[Id]) -> Id {
    let mut acc = g.mul(a[0], b[0]);
    for (&x, &y) in a.iter().zip(b).skip(1) {
        let t = g.mul(x, y);
        acc = g.add(acc, t);
    }
    acc
}

fn int_literal(e: &Expr) -> Option<i32> {
    match e {
        Expr::Lit(l) => match &l.lit {
            Lit::Int(i) => i.base10_parse().ok(),
            _ => None,
        },
        Expr::Unary(u) if matches!(u.op, UnOp::Neg(_)) => int_literal(&u.expr).map(|n| -n),
        Expr::Paren(p) => int_literal(&p.expr),
        _ => None,
    }
}

/// `k`, `k + 1`, `k - 2`: the offset from the sum index.
fn parse_offset(e: &Expr, k: &Ident) -> syn::Result<i64> {
    let bad = || {
        err(
            e.span(),
            format!(
                "a polygon is indexed as [{k}], [{k} + n] or [{k} - n] with an integer literal n"
            ),
        )
    };
    match e {
        Expr::Path(p) if p.path.is_ident(k) => Ok(0),
        Expr::Path(p) => Err(err(
            p.span(),
            format!(
                "`{}` is not the index of the enclosing sum (`{k}`)",
                p.path.get_ident().map(|i| i.to_string()).unwrap_or_default()
            ),
        )),
        Expr::Binary(b) => {
            let Expr::Path(p) = &*b.left else { return Err(bad()) };
            if !p.path.is_ident(k) {
                return Err(bad());
            }
            let n = int_literal(&b.right).ok_or_else(bad)? as i64;
            match b.op {
                BinOp::Add(_) => Ok(n),
                BinOp::Sub(_) => Ok(-n),
                _ => Err(bad()),
            }
        }
        Expr::Paren(p) => parse_offset(&p.expr, k),
        _ => Err(bad()),
    }
}

/// Lower the whole constraint.
pub fn lower(spec: &Spec) -> syn::Result<Program> {
    lower_with(spec, &[])
}

/// Lower a constraint that may call the functions `helpers` (those of its source).
pub fn lower_with(spec: &Spec, helpers: &[Spec]) -> syn::Result<Program> {
    if spec.returns != Returns::Scalar {
        return Err(err(
            spec.name.span(),
            format!("`{}` returns a point, so it is a helper, not a constraint", spec.name),
        ));
    }
    let mut l = Lowerer {
        spec,
        helpers,
        calls: Vec::new(),
        barrier: None,
        outer: Lowered::default(),
        sums: Vec::new(),
        sum_polygon: Vec::new(),
        memo: HashMap::new(),
        locals: Vec::new(),
    };
    let body = spec.body.clone();
    let v = l.expr(Ctx::Outer, &body, spec.lets.len())?;
    let value = l.scalar(v, body.span(), "the constraint's value")?;
    let sum_polygon = l.sum_polygons()?;
    let param_polygon = l.param_polygons(&sum_polygon)?;
    Ok(Program {
        outer: l.outer,
        value,
        sums: l.sums.into_iter().map(|(lw, t, _)| (lw, t)).collect(),
        sum_polygon,
        param_polygon,
    })
}

impl Lowerer<'_> {
    /// Each sum's polygon: the one its term indexes, or the constraint's only polygon.
    fn sum_polygons(&self) -> syn::Result<Vec<usize>> {
        let polygons = self.spec.polygons();
        self.sum_polygon
            .iter()
            .map(|&(p, span)| match (p, &polygons[..]) {
                (Some(p), _) => Ok(p),
                (None, [only]) => Ok(*only),
                (None, _) => Err(err(span, "with several polygons a sum runs over the one its term indexes, and this term indexes none")),
            })
            .collect()
    }

    /// The polygon each per-corner parameter follows: the one of the sums that index it (a
    /// periodic shift: its own polygon's; with one polygon: that one).
    fn param_polygons(&self, sum_polygon: &[usize]) -> syn::Result<Vec<Option<usize>>> {
        let (spec, polygons) = (self.spec, self.spec.polygons());
        let mut of: Vec<Option<usize>> = vec![None; spec.params.len()];
        if let [only] = polygons[..] {
            for (i, p) in spec.params.iter().enumerate() {
                of[i] = p.kind.corner_dim().map(|_| only);
            }
        }
        if let Some(pb) = &spec.periodic {
            for (input, shift) in pb.shift.iter().enumerate() {
                if let (Some(sp), true) = (shift, spec.inputs[input].kind.is_polygon()) {
                    of[*sp] = Some(input);
                }
            }
        }
        for ((w, _, _), (&poly, &(_, span))) in
            self.sums.iter().zip(sum_polygon.iter().zip(&self.sum_polygon))
        {
            for r in &w.params {
                let ParamRef::Corner { param, .. } = *r else { continue };
                let name = &spec.params[param].name;
                match of[param] {
                    Some(p) if p != poly => return Err(err(span, format!("the per-corner parameter `{name}` follows one polygon, and is read in sums over `{}` and `{}`", spec.inputs[p].name, spec.inputs[poly].name))),
                    _ => of[param] = Some(poly),
                }
                let (d, pd) =
                    (spec.params[param].kind.corner_dim(), spec.inputs[poly].kind.corner_dim());
                if d != pd {
                    let want = if pd == Some(3) { "Polygon3" } else { "Polygon" };
                    return Err(err(name.span(), format!("the per-corner parameter `{name}` follows the corners of `{}`: declare it `{want}`", spec.inputs[poly].name)));
                }
            }
        }
        if let Some(p) = spec
            .params
            .iter()
            .zip(&of)
            .find_map(|(p, o)| (p.kind.corner_dim().is_some() && o.is_none()).then_some(p))
        {
            return Err(err(p.name.span(), format!("the per-corner parameter `{}` is read in no sum, so it follows no polygon: index it in a sum over its polygon", p.name)));
        }
        Ok(of)
    }
}
