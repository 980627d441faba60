//! `#[constraint]`: parse, lower and differentiate (rigidity-codegen), emit Rust. Errors become `compile_error!` with the
//! span of the offending token; nothing here panics on user input.

use proc_macro2::TokenStream;
use quote::{format_ident, quote};
use syn::ItemFn;

use rigidity_codegen::spec::{parse, InputKind, ParamKind, Spec};

/// `foo_bar` -> `FooBar`.
fn camel(name: &str) -> String {
    name.split('_')
        .filter(|s| !s.is_empty())
        .map(|s| {
            let mut c = s.chars();
            match c.next() {
                Some(f) => f.to_uppercase().collect::<String>() + c.as_str(),
                None => String::new(),
            }
        })
        .collect()
}

fn errors(errs: Vec<syn::Error>) -> TokenStream {
    errs.into_iter().map(|e| e.to_compile_error()).collect()
}

/// Expand `#[constraint] fn name(...) -> f64 { ... }`.
pub fn expand(attr: TokenStream, item: TokenStream) -> TokenStream {
    if !attr.is_empty() {
        return syn::Error::new_spanned(attr, "`#[constraint]` takes no arguments")
            .to_compile_error();
    }
    let source = item.to_string();
    let item: ItemFn = match syn::parse2(item) {
        Ok(i) => i,
        Err(e) => return e.to_compile_error(),
    };
    let spec = match parse(item) {
        Ok(s) => s,
        Err(errs) => return errors(errs),
    };
    let mut prog = match rigidity_codegen::lower::lower(&spec) {
        Ok(p) => p,
        Err(e) => return e.to_compile_error(),
    };
    let bodies = crate::emit::evaluate_body(&spec, &mut prog);
    kernel(&spec, bodies, &source)
}

fn kernel(spec: &Spec, bodies: crate::emit::Bodies, source: &str) -> TokenStream {
    let body = bodies.evaluate;
    let lanes = bodies.lanes.map(|b| {
        quote! {
            const HAS_LANES: bool = true;

            #[inline]
            #[allow(unused_variables, unused_mut, unused_unsafe, clippy::all)]
            fn value_gradient_lanes(
                params: [&Self::Params; ::rigidity_core::constraint::dsl::LANES],
                q: [&[f64]; ::rigidity_core::constraint::dsl::LANES],
                out: &mut [::rigidity_core::constraint::dsl::LaneOut<'_>; ::rigidity_core::constraint::dsl::LANES],
            ) -> ::core::result::Result<(), (usize, ::rigidity_core::LocalError)> {
                #b
            }
        }
    });
    let vis = &spec.vis;
    let attrs = &spec.attrs;
    let name = spec.name.to_string();
    let ty = format_ident!("{}", camel(&name));
    let params_ty = format_ident!("{}Params", camel(&name));
    let polygons = spec.polygons().len();
    let corner_counts = (polygons > 1).then(|| {
        quote!(
            #[doc = "The corner count of each polygon input, in order (the stencil holds exactly their corners)."]
            pub corners: [usize; #polygons]
        )
    });
    let corners_fn = (polygons > 1).then(|| {
        quote!(
            fn corners(params: &Self::Params) -> &[usize] {
                &params.corners
            }
        )
    });
    let fields: Vec<TokenStream> = corner_counts
        .into_iter()
        .chain(spec.params.iter().map(|p| {
            let n = &p.name;
            match p.kind {
                ParamKind::Scalar => quote!(pub #n: f64),
                ParamKind::Vector => quote!(pub #n: [f64; 2]),
                ParamKind::Vector3 => quote!(pub #n: [f64; 3]),
                ParamKind::Corners => quote!(pub #n: ::std::vec::Vec<[f64; 2]>),
                ParamKind::Corners3 => quote!(pub #n: ::std::vec::Vec<[f64; 3]>),
            }
        }))
        .collect();
    let polygon = polygons > 0;
    let fixed: usize = spec.inputs.iter().map(|i| i.kind.fixed_slots()).sum();
    let fixed_slots = if polygon { quote!(None) } else { quote!(Some(#fixed)) };
    let one_sided = spec.one_sided();
    let input_kinds: Vec<TokenStream> = spec
        .inputs
        .iter()
        .map(|i| match i.kind {
            InputKind::Point => quote!(::rigidity_core::constraint::dsl::Input::Point(2)),
            InputKind::Point3 => quote!(::rigidity_core::constraint::dsl::Input::Point(3)),
            InputKind::Scalar => quote!(::rigidity_core::constraint::dsl::Input::Scalar),
            InputKind::Polygon => quote!(::rigidity_core::constraint::dsl::Input::Polygon(2)),
            InputKind::Polygon3 => quote!(::rigidity_core::constraint::dsl::Input::Polygon(3)),
        })
        .collect();
    let layout: Vec<String> = spec
        .inputs
        .iter()
        .map(|i| {
            format!(
                "`{}`: {}",
                i.name,
                match i.kind {
                    InputKind::Point => "point (2 slots)",
                    InputKind::Point3 => "point (3 slots)",
                    InputKind::Scalar => "scalar (1 slot)",
                    InputKind::Polygon => "polygon (2 slots per corner)",
                    InputKind::Polygon3 => "polygon (3 slots per corner)",
                }
            )
        })
        .collect();
    let layout_doc = format!("Stencil layout, in order: {}.", layout.join(", "));
    let params_doc = format!("Parameters of [`{ty}`] (read at run time, not differentiated).");
    quote! {
        #(#attrs)*
        #[doc = ""]
        #[doc = #layout_doc]
        #[doc = ""]
        #[doc = "Generated by `#[constraint]`: value, gradient and Hessian in straight-line code."]
        #[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
        #vis struct #ty;

        #[doc = #params_doc]
        #[derive(Debug, Clone, Default, PartialEq)]
        #vis struct #params_ty {
            #(#fields,)*
        }

        impl ::rigidity_core::constraint::dsl::LocalKernel for #ty {
            type Params = #params_ty;
            const NAME: &'static str = #name;
            const SOURCE: &'static str = #source;
            const FIXED_SLOTS: ::core::option::Option<usize> = #fixed_slots;
            const INPUTS: &'static [::rigidity_core::constraint::dsl::Input] = &[#(#input_kinds),*];
            const ONE_SIDED: bool = #one_sided;
            #corners_fn

            #[inline]
            #[allow(unused_variables, unused_mut, unused_unsafe, clippy::all)]
            fn evaluate(
                params: &Self::Params,
                q: &[f64],
                out: &mut ::rigidity_core::Local<'_>,
            ) -> ::core::result::Result<(), ::rigidity_core::LocalError> {
                #body
            }
            #lanes
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The expansion, formatted, for snapshots: what a user reads with `cargo expand`.
    pub(crate) fn pretty(attr: TokenStream, item: TokenStream) -> String {
        let file: syn::File = syn::parse2(expand(attr, item)).expect("the expansion parses");
        prettyplease::unparse(&file)
    }

    #[test]
    fn spring_expansion() {
        let item = quote! {
            /// A Lees-Edwards spring.
            pub fn spring(xi: Point, xj: Point, gamma: f64, eps: f64,
                          #[param] shift: Point, #[param] lx: f64, #[param] ly: f64, #[param] l0: f64, #[param] c: f64) -> f64 {
                let d = (xj - xi + vec2(shift.x * lx + shift.y * gamma * ly, shift.y * ly)) * (1.0 + eps);
                c * (norm(d) - l0)
            }
        };
        insta::assert_snapshot!(pretty(TokenStream::new(), item));
    }

    #[test]
    fn cell_area_expansion() {
        let item = quote! {
            pub fn cell_area(p: Polygon, gamma: f64, eps: f64, #[param] shifts: Polygon, #[param] lx: f64, #[param] ly: f64, #[param] a0: f64, #[param] c: f64) -> f64 {
                let s = 1.0 + eps;
                let twice = sum(k, {
                    let a = p[k] + vec2(shifts[k].x * lx + shifts[k].y * gamma * ly, shifts[k].y * ly);
                    let b = p[k + 1] + vec2(shifts[k + 1].x * lx + shifts[k + 1].y * gamma * ly, shifts[k + 1].y * ly);
                    cross(a, b)
                });
                c * (0.5 * twice * s * s - a0)
            }
        };
        insta::assert_snapshot!(pretty(TokenStream::new(), item));
    }

    #[test]
    fn shape_index_expansion() {
        let item = quote! {
            pub fn shape_index(p: Polygon, #[param] s0: f64) -> f64 {
                let twice = sum(k, cross(p[k], p[k + 1]));
                let per = sum(k, norm(p[k + 1] - p[k]));
                per / sqrt(0.5 * twice) - s0
            }
        };
        insta::assert_snapshot!(pretty(TokenStream::new(), item));
    }

    #[test]
    fn area_expansion() {
        let item = quote! {
            /// A cell's area: the shoelace sum over its corners.
            pub fn area(p: Polygon, #[param] a0: f64) -> f64 {
                sum(k, cross(p[k], p[k + 1])) * 0.5 - a0
            }
        };
        insta::assert_snapshot!(pretty(TokenStream::new(), item));
    }
}
