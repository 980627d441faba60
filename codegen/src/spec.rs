//! The constraint as written: a function whose arguments are differentiated inputs (points,
//! scalars, one polygon) and `#[param]` parameters, and whose body is let-bindings and an
//! expression.

use syn::spanned::Spanned;
use syn::{Attribute, Expr, FnArg, Ident, ItemFn, Pat, ReturnType, Stmt, Type, Visibility};

/// A differentiated input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputKind {
    /// A 2-vector: two stencil slots.
    Point,
    /// One stencil slot.
    Scalar,
    /// A polygon's corners, known only at run time: 2 n stencil slots.
    Polygon,
}

/// A parameter (read at run time, not differentiated).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamKind {
    /// `f64`.
    Scalar,
    /// `Point` or `[f64; 2]`: a constant 2-vector.
    Vector,
    /// `Polygon`: one 2-vector per corner (`Vec<[f64; 2]>` at run time).
    Corners,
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
}

fn type_name(ty: &Type) -> Option<String> {
    match ty {
        Type::Path(p) => p.path.segments.last().map(|s| s.ident.to_string()),
        Type::Array(a) => match (&*a.elem, &a.len) {
            (Type::Path(p), Expr::Lit(l)) if p.path.is_ident("f64") => match &l.lit {
                syn::Lit::Int(i) if i.base10_digits() == "2" => Some("[f64; 2]".into()),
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
    let mut inputs = Vec::new();
    let mut params = Vec::new();
    let sig = &item.sig;
    if !sig.generics.params.is_empty() {
        errors
            .push(syn::Error::new(sig.generics.span(), "a constraint takes no generic parameters"));
    }
    match &sig.output {
        ReturnType::Type(_, ty) if type_name(ty).as_deref() == Some("f64") => {}
        other => errors.push(syn::Error::new(other.span(), "a constraint returns `f64`")),
    }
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
        let is_param = pt.attrs.iter().any(|a| a.path().is_ident("param"));
        if let Some(a) = pt.attrs.iter().find(|a| !a.path().is_ident("param")) {
            errors.push(syn::Error::new(a.span(), "the only argument attribute is `#[param]`"));
        }
        let tn = type_name(&pt.ty);
        if is_param {
            let kind = match tn.as_deref() {
                Some("f64") => ParamKind::Scalar,
                Some("Point") | Some("[f64; 2]") => ParamKind::Vector,
                Some("Polygon") => ParamKind::Corners,
                _ => {
                    errors.push(syn::Error::new(pt.ty.span(), "a parameter is `f64`, `Point` (or `[f64; 2]`), or `Polygon` (one 2-vector per corner)"));
                    continue;
                }
            };
            params.push(Param { name, kind });
        } else {
            let kind = match tn.as_deref() {
                Some("f64") => InputKind::Scalar,
                Some("Point") => InputKind::Point,
                Some("Polygon") => {
                    polygons += 1;
                    if polygons > 1 {
                        errors.push(syn::Error::new(
                            pt.ty.span(),
                            "a constraint reads at most one polygon",
                        ));
                    }
                    InputKind::Polygon
                }
                _ => {
                    errors.push(syn::Error::new(
                        pt.ty.span(),
                        "an input is `f64`, `Point` or `Polygon` (mark constants with `#[param]`)",
                    ));
                    continue;
                }
            };
            inputs.push(Input { name, kind });
        }
    }
    if polygons == 0 {
        for arg in &sig.inputs {
            if let FnArg::Typed(pt) = arg {
                let is_param = pt.attrs.iter().any(|a| a.path().is_ident("param"));
                if is_param && type_name(&pt.ty).as_deref() == Some("Polygon") {
                    errors.push(syn::Error::new(
                        pt.ty.span(),
                        "a per-corner parameter needs a polygon input, whose corners it follows",
                    ));
                }
            }
        }
    }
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
        return Err(errors);
    };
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
    })
}
