//! From the written expression to scalar graphs: points become pairs of scalars, and every cyclic
//! sum becomes a *window* graph (its term, in the corners p[k + o] it reads) and one variable of the
//! *outer* graph (its value). Type errors (point where a scalar is expected, and so on) are found
//! here, with the span of the offending token.

use std::collections::HashMap;

use proc_macro2::Span;
use syn::spanned::Spanned;
use syn::{BinOp, Expr, Ident, Lit, UnOp};

use crate::graph::{Graph, Id};
use crate::spec::{InputKind, ParamKind, Spec};

/// What a graph variable stands for in the constraint's stencil.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Slot {
    /// Component `comp` of non-polygon input `input`.
    Fixed { input: usize, comp: usize },
    /// Component `comp` of polygon corner k + `offset` (window graphs only).
    Corner { offset: i64, comp: usize },
    /// The value of sum `sum` (outer graph only).
    Sum(usize),
}

/// What a graph parameter reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ParamRef {
    Scalar(usize),
    Vector(usize, usize),
    Corner { param: usize, offset: i64, comp: usize },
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
}

#[derive(Debug, Clone, Copy)]
enum Val {
    S(Id),
    V(Id, Id),
}

/// Which graph an expression is being lowered into.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Ctx {
    Outer,
    Window(usize),
}

struct Lowerer<'a> {
    spec: &'a Spec,
    outer: Lowered,
    sums: Vec<(Lowered, Id, Ident)>,
    memo: HashMap<(Ctx, usize), Val>,
    /// Bindings of the blocks being lowered (`{ let a = ...; expr }`), innermost last.
    locals: Vec<(Ident, Ctx, Val)>,
}

const FUNCTIONS: &str = "sqrt, exp, ln, sin, cos, tan, acos, asin, atan2, hypot, abs, pos, min, max, powi, powf, dot, cross, norm, norm2, angle, vec2, sum";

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

    fn point(&self, v: Val, span: Span, what: &str) -> syn::Result<(Id, Id)> {
        match v {
            Val::V(x, y) => Ok((x, y)),
            Val::S(_) => {
                Err(err(span, format!("type mismatch: {what} expects a point, found a scalar")))
            }
        }
    }

    /// Like [`point`](Self::point), naming a scalar parameter passed where a point belongs.
    fn point_arg(&self, v: Val, arg: &Expr, what: &str) -> syn::Result<(Id, Id)> {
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
        if let Some((_, c, v)) = self.locals.iter().rev().find(|(n, _, _)| n == ident) {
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
                InputKind::Point => {
                    let x = low.var(Slot::Fixed { input: i, comp: 0 });
                    let y = low.var(Slot::Fixed { input: i, comp: 1 });
                    Ok(Val::V(x, y))
                }
                InputKind::Polygon => Err(err(ident.span(), format!("the polygon `{ident}` must be indexed inside a sum, as sum(k, ... {ident}[k] ...)"))),
            };
        }
        if let Some(i) = self.spec.params.iter().position(|p| &p.name == ident) {
            let kind = self.spec.params[i].kind;
            let low = self.low(ctx);
            return match kind {
                ParamKind::Scalar => Ok(Val::S(low.param(ParamRef::Scalar(i)))),
                ParamKind::Vector => {
                    let x = low.param(ParamRef::Vector(i, 0));
                    let y = low.param(ParamRef::Vector(i, 1));
                    Ok(Val::V(x, y))
                }
                ParamKind::Corners => Err(err(ident.span(), format!("the per-corner parameter `{ident}` must be indexed inside a sum, as {ident}[k]"))),
            };
        }
        if ident == "k" || ident == "i" || ident == "j" {
            return Err(err(ident.span(), format!("`{ident}` is not defined here; a sum index is only defined inside its sum(...)")));
        }
        Err(err(
            ident.span(),
            format!("cannot find `{ident}`: not an input, a parameter or a let-binding"),
        ))
    }

    /// `p[k + o]` inside a sum.
    fn index(&mut self, ctx: Ctx, base: &Expr, index: &Expr, span: Span) -> syn::Result<Val> {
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
        let Some(k) = self.sum_index(ctx).cloned() else {
            return Err(err(
                index.span(),
                "sum index outside a sum: a polygon is indexed only inside sum(k, ...)",
            ));
        };
        let offset = parse_offset(index, &k)?;
        if let Some(i) = self.spec.inputs.iter().position(|p| &p.name == name) {
            if self.spec.inputs[i].kind != InputKind::Polygon {
                return Err(err(
                    base.span(),
                    format!("`{name}` is not a polygon and cannot be indexed"),
                ));
            }
            let low = self.low(ctx);
            let x = low.var(Slot::Corner { offset, comp: 0 });
            let y = low.var(Slot::Corner { offset, comp: 1 });
            return Ok(Val::V(x, y));
        }
        if let Some(i) = self.spec.params.iter().position(|p| &p.name == name) {
            if self.spec.params[i].kind != ParamKind::Corners {
                return Err(err(base.span(), format!("`{name}` is a parameter of one value, not one per corner (declare it `#[param] {name}: Polygon`)")));
            }
            let low = self.low(ctx);
            let x = low.param(ParamRef::Corner { param: i, offset, comp: 0 });
            let y = low.param(ParamRef::Corner { param: i, offset, comp: 1 });
            return Ok(Val::V(x, y));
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
                    Val::V(x, y) => {
                        let g = self.g(ctx);
                        Ok(Val::V(g.neg(x), g.neg(y)))
                    }
                },
                _ => Err(err(u.span(), "only unary minus is supported")),
            },
            Expr::Binary(b) => {
                let l = self.expr(ctx, &b.left, scope)?;
                let r = self.expr(ctx, &b.right, scope)?;
                let g = self.g(ctx);
                let span = b.op.span();
                match (b.op, l, r) {
                    (BinOp::Add(_), Val::S(a), Val::S(c)) => Ok(Val::S(g.add(a, c))),
                    (BinOp::Add(_), Val::V(a, b2), Val::V(c, d)) => Ok(Val::V(g.add(a, c), g.add(b2, d))),
                    (BinOp::Sub(_), Val::S(a), Val::S(c)) => Ok(Val::S(g.sub(a, c))),
                    (BinOp::Sub(_), Val::V(a, b2), Val::V(c, d)) => Ok(Val::V(g.sub(a, c), g.sub(b2, d))),
                    (BinOp::Add(_) | BinOp::Sub(_), Val::V(..), Val::S(_)) | (BinOp::Add(_) | BinOp::Sub(_), Val::S(_), Val::V(..)) => {
                        Err(err(span, "type mismatch: cannot add or subtract a point and a scalar"))
                    }
                    (BinOp::Mul(_), Val::S(a), Val::S(c)) => Ok(Val::S(g.mul(a, c))),
                    (BinOp::Mul(_), Val::S(s), Val::V(x, y)) | (BinOp::Mul(_), Val::V(x, y), Val::S(s)) => Ok(Val::V(g.mul(s, x), g.mul(s, y))),
                    (BinOp::Mul(_), Val::V(..), Val::V(..)) => Err(err(span, "type mismatch: the product of two points is ambiguous; use dot(a, b) or cross(a, b)")),
                    (BinOp::Div(_), Val::S(a), Val::S(c)) => Ok(Val::S(g.div(a, c))),
                    (BinOp::Div(_), Val::V(x, y), Val::S(s)) => Ok(Val::V(g.div(x, s), g.div(y, s))),
                    (BinOp::Div(_), _, Val::V(..)) => Err(err(span, "type mismatch: cannot divide by a point")),
                    _ => Err(err(span, "unsupported operator: the language has + - * / and unary -")),
                }
            }
            Expr::Field(f) => {
                let v = self.expr(ctx, &f.base, scope)?;
                let (x, y) = self.point(v, f.base.span(), "a component access")?;
                match &f.member {
                    syn::Member::Named(n) if n == "x" => Ok(Val::S(x)),
                    syn::Member::Named(n) if n == "y" => Ok(Val::S(y)),
                    m => Err(err(m.span(), "a point has components `.x` and `.y`")),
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

    fn call(
        &mut self,
        ctx: Ctx,
        fname: &Ident,
        args: &[&Expr],
        scope: usize,
        span: Span,
    ) -> syn::Result<Val> {
        let name = fname.to_string();
        let arity = |n: usize| -> syn::Result<()> {
            if args.len() == n {
                Ok(())
            } else {
                Err(err(
                    span,
                    format!(
                        "`{name}` takes {n} argument{}, found {}",
                        if n == 1 { "" } else { "s" },
                        args.len()
                    ),
                ))
            }
        };
        if name == "sum" {
            arity(2)?;
            if ctx != Ctx::Outer {
                return Err(err(fname.span(), "sums cannot be nested"));
            }
            if !self.spec.inputs.iter().any(|i| i.kind == InputKind::Polygon) {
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
            let j = self.sums.len();
            self.sums.push((Lowered::default(), 0, k));
            let v = self.expr(Ctx::Window(j), args[1], scope)?;
            let term = self.scalar(v, args[1].span(), "a sum's term")?;
            self.sums[j].1 = term;
            return Ok(Val::S(self.outer.var(Slot::Sum(j))));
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
        let s = |me: &Self, i: usize| me.scalar(vals[i], args[i].span(), &format!("`{name}`"));
        let p = |me: &Self, i: usize| me.point_arg(vals[i], args[i], &format!("`{name}`"));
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
            "angle" => {
                // The signed angle from a to b in (-pi, pi]: atan2(a x b, a . b), whose branch
                // cut is at antiparallel vectors, not at parallel ones.
                arity(2)?;
                let ((ax, ay), (bx, by)) = (p(self, 0)?, p(self, 1)?);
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
                let ((ax, ay), (bx, by)) = (p(self, 0)?, p(self, 1)?);
                let g = self.g(ctx);
                let (u, v) = (g.mul(ax, bx), g.mul(ay, by));
                Ok(Val::S(g.add(u, v)))
            }
            "cross" => {
                arity(2)?;
                let ((ax, ay), (bx, by)) = (p(self, 0)?, p(self, 1)?);
                let g = self.g(ctx);
                let (u, v) = (g.mul(ax, by), g.mul(ay, bx));
                Ok(Val::S(g.sub(u, v)))
            }
            "norm" | "norm2" => {
                arity(1)?;
                let (x, y) = p(self, 0)?;
                let g = self.g(ctx);
                let (x2, y2) = (g.powi(x, 2), g.powi(y, 2));
                let n2 = g.add(x2, y2);
                Ok(Val::S(if name == "norm" { g.sqrt(n2) } else { n2 }))
            }
            "vec2" => {
                arity(2)?;
                let (x, y) = (s(self, 0)?, s(self, 1)?);
                Ok(Val::V(x, y))
            }
            _ => Err(err(
                fname.span(),
                format!("unknown function `{name}`; the language has {FUNCTIONS}"),
            )),
        }
    }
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
    let mut l = Lowerer {
        spec,
        outer: Lowered::default(),
        sums: Vec::new(),
        memo: HashMap::new(),
        locals: Vec::new(),
    };
    let body = spec.body.clone();
    let v = l.expr(Ctx::Outer, &body, spec.lets.len())?;
    let value = l.scalar(v, body.span(), "the constraint's value")?;
    Ok(Program {
        outer: l.outer,
        value,
        sums: l.sums.into_iter().map(|(lw, t, _)| (lw, t)).collect(),
    })
}
