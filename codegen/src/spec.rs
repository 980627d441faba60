//! The constraint as written: a function whose arguments are differentiated inputs (points,
//! scalars, polygons) and `#[param]` parameters, and whose body is let-bindings and an
//! expression. A function of a source may also be a *helper*, called by constraints: its
//! arguments are scalars and points, and it returns `f64`, `Point` or `Point3`.
//!
//! A periodic constraint ([`Spec::periodic`]) reads every point and corner as its image in a
//! sheared, dilated box: x -> (1 + eps) (x + sx a1 + sy a2), a1 = (lx, 0), a2 = (gamma ly, ly),
//! with the shift (sx, sy) a parameter of each point (and of each corner), the shear gamma and the
//! dilation eps two scalar inputs appended to the stencil, and lx, ly two parameters appended to
//! the parameters. In a 3D box x -> (1 + eps) (x + sx a1 + sy a2 + sz a3) with a1 = (lx, 0, 0),
//! a2 = (gamma ly, ly, 0), a3 = (0, 0, lz): the shear is x += gamma y, the shift (sx, sy, sz), and
//! lz a third parameter after lx and ly.

use syn::spanned::Spanned;
use syn::{Attribute, Expr, FnArg, Ident, ItemFn, Pat, ReturnType, Stmt, Type, Visibility};

/// A differentiated input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputKind {
    /// A 2-vector: two stencil slots.
    Point,
    /// A 3-vector: three stencil slots.
    Point3,
    /// One stencil slot.
    Scalar,
    /// A polygon's corners in the plane, known only at run time: 2 n stencil slots.
    Polygon,
    /// A polygon's corners in space (a face of a 3D tiling, a patch of a sheet): 3 n slots.
    Polygon3,
}

/// A parameter (read at run time, not differentiated).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamKind {
    /// `f64`.
    Scalar,
    /// `Point` or `[f64; 2]`: a constant 2-vector.
    Vector,
    /// `Point3` or `[f64; 3]`: a constant 3-vector.
    Vector3,
    /// `Polygon`: one 2-vector per corner (`Vec<[f64; 2]>` at run time).
    Corners,
    /// `Polygon3`: one 3-vector per corner (`Vec<[f64; 3]>` at run time).
    Corners3,
}

impl InputKind {
    /// Stencil slots of an input other than a polygon (a polygon's depend on its corners: 2 each).
    pub fn fixed_slots(self) -> usize {
        match self {
            InputKind::Point => 2,
            InputKind::Point3 => 3,
            InputKind::Scalar => 1,
            InputKind::Polygon | InputKind::Polygon3 => 0,
        }
    }

    /// Components of a polygon's corner (2 or 3), or `None` for a point or a scalar.
    pub fn corner_dim(self) -> Option<usize> {
        match self {
            InputKind::Polygon => Some(2),
            InputKind::Polygon3 => Some(3),
            _ => None,
        }
    }

    /// Whether the input is a polygon (of either dimension).
    pub fn is_polygon(self) -> bool {
        self.corner_dim().is_some()
    }

    /// Components of a point input (2 or 3), or `None` for a scalar or a polygon.
    pub fn point_dim(self) -> Option<usize> {
        match self {
            InputKind::Point => Some(2),
            InputKind::Point3 => Some(3),
            _ => None,
        }
    }
}

impl ParamKind {
    /// Values of the parameter for a polygon of `nc` corners.
    pub fn len(self, nc: usize) -> usize {
        match self {
            ParamKind::Scalar => 1,
            ParamKind::Vector => 2,
            ParamKind::Vector3 => 3,
            ParamKind::Corners => 2 * nc,
            ParamKind::Corners3 => 3 * nc,
        }
    }

    /// Components of a per-corner parameter's entry (2 or 3), or `None` for the others.
    pub fn corner_dim(self) -> Option<usize> {
        match self {
            ParamKind::Corners => Some(2),
            ParamKind::Corners3 => Some(3),
            _ => None,
        }
    }
}

#[derive(Debug, Clone)]
pub struct Input {
    pub name: Ident,
    pub kind: InputKind,
}

#[derive(Debug, Clone)]
pub struct Param {
    pub name: Ident,
    pub kind: ParamKind,
}

/// What a function returns: a constraint returns a scalar; a helper may return a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Returns {
    Scalar,
    Point,
    Point3,
}

/// Where the implicit inputs and parameters of a periodic constraint sit.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Periodic {
    /// Input index of the shear gamma.
    pub gamma: usize,
    /// Input index of the dilation eps.
    pub eps: usize,
    /// Parameter indices of the box sides lx and ly.
    pub lx: usize,
    pub ly: usize,
    /// Parameter index of the side lz of a 3D box.
    pub lz: Option<usize>,
    /// For each input: the parameter index of its image shift (points and polygons).
    pub shift: Vec<Option<usize>>,
}

/// The parsed constraint.
#[derive(Debug, Clone)]
pub struct Spec {
    pub vis: Visibility,
    pub name: Ident,
    pub attrs: Vec<Attribute>,
    pub inputs: Vec<Input>,
    pub params: Vec<Param>,
    pub lets: Vec<(Ident, Expr)>,
    pub body: Expr,
    pub returns: Returns,
    /// Set by [`Spec::periodic`].
    pub periodic: Option<Periodic>,
}

impl Spec {
    /// Whether the function's value is `pos(..)`, f_+ = max(f, 0) >= 0: a one-sided constraint
    /// (a cable that only pulls, a contact that only pushes), whose self stresses must be >= 0
    /// on it.
    pub fn one_sided(&self) -> bool {
        let mut e = &self.body;
        while let Expr::Paren(p) = e {
            e = &p.expr;
        }
        match e {
            Expr::Call(c) => matches!(&*c.func, Expr::Path(p) if p.path.is_ident("pos")),
            _ => false,
        }
    }

    /// Whether a constraint can call this function: no parameters and no polygon.
    pub fn callable(&self) -> bool {
        self.params.is_empty() && !self.inputs.iter().any(|i| i.kind.is_polygon())
    }

    /// The input indices of the polygons, in order.
    pub fn polygons(&self) -> Vec<usize> {
        (0..self.inputs.len()).filter(|&i| self.inputs[i].kind.is_polygon()).collect()
    }

    /// The constraint read in a periodic box (module docs): appends the inputs `gamma` and `eps`
    /// to the stencil, and to the parameters an image shift per point (a `Point` or `Point3`), one
    /// per corner for each polygon (a `Polygon` or `Polygon3`), then `lx`, `ly` and, in a 3D box,
    /// `lz`. The box has the dimension of the points the constraint reads (2 without points); a
    /// constraint reading points of both dimensions is an error.
    pub fn periodic(mut self) -> syn::Result<Spec> {
        let dim_of = |k: InputKind| k.point_dim().or(k.corner_dim());
        let first = self.inputs.iter().find_map(|i| dim_of(i.kind).map(|d| (d, &i.name)));
        let dim = first.map_or(2, |(d, _)| d);
        let other =
            self.inputs.iter().find_map(|i| dim_of(i.kind).filter(|&d| d != dim).map(|d| (d, i)));
        if let (Some((_, a)), Some((d, p))) = (first, other) {
            return Err(syn::Error::new(
                p.name.span(),
                format!(
                    "a periodic box has one dimension: `{a}` is {dim}D and `{}` is {d}D",
                    p.name,
                ),
            ));
        }
        let ident = |n: &str| Ident::new(n, proc_macro2::Span::call_site());
        let mut shift = Vec::with_capacity(self.inputs.len());
        for i in 0..self.inputs.len() {
            let input = &self.inputs[i];
            let kind = match input.kind {
                InputKind::Point => ParamKind::Vector,
                InputKind::Point3 => ParamKind::Vector3,
                InputKind::Polygon => ParamKind::Corners,
                InputKind::Polygon3 => ParamKind::Corners3,
                InputKind::Scalar => {
                    shift.push(None);
                    continue;
                }
            };
            let name = ident(&format!("__shift_{}", input.name));
            shift.push(Some(self.params.len()));
            self.params.push(Param { name, kind });
        }
        let (gamma, eps) = (self.inputs.len(), self.inputs.len() + 1);
        for n in ["__gamma", "__eps"] {
            self.inputs.push(Input { name: ident(n), kind: InputKind::Scalar });
        }
        let (lx, ly) = (self.params.len(), self.params.len() + 1);
        let lz = (dim == 3).then_some(self.params.len() + 2);
        let sides: &[&str] = if dim == 3 { &["__lx", "__ly", "__lz"] } else { &["__lx", "__ly"] };
        for n in sides {
            self.params.push(Param { name: ident(n), kind: ParamKind::Scalar });
        }
        self.periodic = Some(Periodic { gamma, eps, lx, ly, lz, shift });
        Ok(self)
    }
}

fn type_name(ty: &Type) -> Option<String> {
    match ty {
        Type::Path(p) => p.path.segments.last().map(|s| s.ident.to_string()),
        Type::Array(a) => match (&*a.elem, &a.len) {
            (Type::Path(p), Expr::Lit(l)) if p.path.is_ident("f64") => match &l.lit {
                syn::Lit::Int(i) if i.base10_digits() == "2" => Some("[f64; 2]".into()),
                syn::Lit::Int(i) if i.base10_digits() == "3" => Some("[f64; 3]".into()),
                _ => None,
            },
            _ => None,
        },
        _ => None,
    }
}

/// Read the function; every problem is returned with its span.
pub fn parse(item: ItemFn) -> Result<Spec, Vec<syn::Error>> {
    let mut errors = Vec::new();
    let sig = &item.sig;
    if !sig.generics.params.is_empty() {
        errors
            .push(syn::Error::new(sig.generics.span(), "a constraint takes no generic parameters"));
    }
    let returns = returns(sig, &mut errors);
    let (inputs, params, polygons) = arguments(sig, &mut errors);
    check_corner_params(sig, &inputs, &mut errors);
    let Some((lets, body)) = statements(&item, &mut errors) else {
        return Err(errors);
    };
    if returns != Returns::Scalar && (polygons > 0 || !params.is_empty()) {
        errors.push(syn::Error::new(
            sig.ident.span(),
            "a function returning a point is a helper: its arguments are `f64`, `Point` and `Point3`, without `#[param]` or a polygon",
        ));
    }
    if !errors.is_empty() {
        return Err(errors);
    }
    Ok(Spec {
        vis: item.vis.clone(),
        name: sig.ident.clone(),
        attrs: item.attrs.iter().filter(|a| a.path().is_ident("doc")).cloned().collect(),
        inputs,
        params,
        lets,
        body,
        returns,
        periodic: None,
    })
}

/// What the function returns.
fn returns(sig: &syn::Signature, errors: &mut Vec<syn::Error>) -> Returns {
    match &sig.output {
        ReturnType::Type(_, ty) => match type_name(ty).as_deref() {
            Some("f64") => Returns::Scalar,
            Some("Point") => Returns::Point,
            Some("Point3") => Returns::Point3,
            _ => {
                errors.push(syn::Error::new(
                    ty.span(),
                    "a constraint returns `f64` (a helper function may return `Point` or `Point3`)",
                ));
                Returns::Scalar
            }
        },
        other => {
            errors.push(syn::Error::new(other.span(), "a constraint returns `f64`"));
            Returns::Scalar
        }
    }
}

/// The differentiated inputs and the `#[param]` parameters, and how many polygons are among
/// the inputs.
fn arguments(
    sig: &syn::Signature,
    errors: &mut Vec<syn::Error>,
) -> (Vec<Input>, Vec<Param>, usize) {
    let mut inputs = Vec::new();
    let mut params = Vec::new();
    let mut polygons = 0;
    for arg in &sig.inputs {
        let FnArg::Typed(pt) = arg else {
            errors
                .push(syn::Error::new(arg.span(), "a constraint is a free function, not a method"));
            continue;
        };
        let Pat::Ident(pi) = &*pt.pat else {
            errors.push(syn::Error::new(pt.pat.span(), "expected a plain argument name"));
            continue;
        };
        let name = pi.ident.clone();
        if name.to_string().starts_with("__") {
            errors.push(syn::Error::new(
                name.span(),
                "names beginning with `__` are reserved for the compiler",
            ));
        }
        let is_param = pt.attrs.iter().any(|a| a.path().is_ident("param"));
        if let Some(a) = pt.attrs.iter().find(|a| !a.path().is_ident("param")) {
            errors.push(syn::Error::new(a.span(), "the only argument attribute is `#[param]`"));
        }
        let tn = type_name(&pt.ty);
        if is_param {
            let kind = match tn.as_deref() {
                Some("f64") => ParamKind::Scalar,
                Some("Point") | Some("[f64; 2]") => ParamKind::Vector,
                Some("Point3") | Some("[f64; 3]") => ParamKind::Vector3,
                Some("Polygon") => ParamKind::Corners,
                Some("Polygon3") => ParamKind::Corners3,
                _ => {
                    errors.push(syn::Error::new(pt.ty.span(), "a parameter is `f64`, `Point` (or `[f64; 2]`), `Point3` (or `[f64; 3]`), `Polygon` (one 2-vector per corner) or `Polygon3` (one 3-vector per corner)"));
                    continue;
                }
            };
            params.push(Param { name, kind });
        } else {
            let kind = match tn.as_deref() {
                Some("f64") => InputKind::Scalar,
                Some("Point") => InputKind::Point,
                Some("Point3") => InputKind::Point3,
                Some(t @ ("Polygon" | "Polygon3")) => {
                    polygons += 1;
                    if t == "Polygon" {
                        InputKind::Polygon
                    } else {
                        InputKind::Polygon3
                    }
                }
                _ => {
                    errors.push(syn::Error::new(
                        pt.ty.span(),
                        "an input is `f64`, `Point`, `Point3`, `Polygon` or `Polygon3` (mark constants with `#[param]`)",
                    ));
                    continue;
                }
            };
            inputs.push(Input { name, kind });
        }
    }
    if polygons > 1 {
        let names = inputs.iter().map(|i| &i.name).chain(params.iter().map(|p| &p.name));
        if let Some(n) = names.into_iter().find(|n| *n == "corners") {
            errors.push(syn::Error::new(
                n.span(),
                "`corners` is the parameter field holding the corner counts of a constraint with several polygons: rename this argument",
            ));
        }
    }
    (inputs, params, polygons)
}

/// A per-corner parameter needs a polygon input of its own dimension (with polygons of both
/// dimensions, the lowering checks the one the parameter follows).
fn check_corner_params(sig: &syn::Signature, inputs: &[Input], errors: &mut Vec<syn::Error>) {
    let mut dims: Vec<usize> = inputs.iter().filter_map(|i| i.kind.corner_dim()).collect();
    dims.dedup();
    let corner_dim = match dims[..] {
        [] => None,
        [d] => Some(d),
        _ => return,
    };
    for arg in &sig.inputs {
        let FnArg::Typed(pt) = arg else { continue };
        let is_param = pt.attrs.iter().any(|a| a.path().is_ident("param"));
        let dim = match type_name(&pt.ty).as_deref() {
            Some("Polygon") => 2,
            Some("Polygon3") => 3,
            _ => continue,
        };
        if !is_param {
            continue;
        }
        match corner_dim {
            None => errors.push(syn::Error::new(
                pt.ty.span(),
                "a per-corner parameter needs a polygon input, whose corners it follows",
            )),
            Some(d) if d != dim => errors.push(syn::Error::new(
                pt.ty.span(),
                format!(
                    "a per-corner parameter has the dimension of the polygon's corners: declare it `{}`",
                    if d == 2 { "Polygon" } else { "Polygon3" }
                ),
            )),
            _ => {}
        }
    }
}

/// The let-bindings and the final expression, or `None` without one.
fn statements(item: &ItemFn, errors: &mut Vec<syn::Error>) -> Option<(Vec<(Ident, Expr)>, Expr)> {
    let mut lets = Vec::new();
    let mut body = None;
    let n = item.block.stmts.len();
    for (i, stmt) in item.block.stmts.iter().enumerate() {
        match stmt {
            Stmt::Local(local) => {
                let Pat::Ident(pi) = &local.pat else {
                    let span = match &local.pat {
                        Pat::Type(t) => t.span(),
                        p => p.span(),
                    };
                    errors.push(syn::Error::new(span, "expected `let name = expression;`"));
                    continue;
                };
                match &local.init {
                    Some(init) if init.diverge.is_none() => {
                        lets.push((pi.ident.clone(), (*init.expr).clone()))
                    }
                    _ => errors
                        .push(syn::Error::new(local.span(), "expected `let name = expression;`")),
                }
            }
            Stmt::Expr(e, None) if i + 1 == n => body = Some(e.clone()),
            other => errors.push(syn::Error::new(
                other.span(),
                "expected `let` bindings followed by the constraint's value",
            )),
        }
    }
    let Some(body) = body else {
        errors.push(syn::Error::new(
            item.block.span(),
            "the body must end with the constraint's value (an expression without `;`)",
        ));
        return None;
    };
    Some((lets, body))
}
