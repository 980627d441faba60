//! Value and gradient of several constraints at once, for a kernel without polygons.
//!
//! A constraint's straight-line code is one chain of dependent operations, and a square root or a
//! division at its head stalls everything after it: evaluated one by one, a spring's gradient
//! waits some 35 cycles per constraint on its `sqrt` and `1 / L`. [`lanes`] writes the same code
//! for `LANES` constraints side by side, statement by statement (each lane's temporaries, stencil,
//! parameters and output renamed apart), so that the independent chains overlap in the processor,
//! and neighbouring lanes' identical operations can share a vector instruction. Each lane computes
//! exactly what the one-by-one code computes, operation for operation: the results are the same to
//! the bit.

use proc_macro2::{Group, Ident, TokenStream, TokenTree};
use quote::{format_ident, quote};

/// Constraints evaluated together (`rigidity_core::constraint::dsl::LANES`).
pub const LANES: usize = 4;

/// The body of `value_gradient_lanes` from the one-by-one code's pieces: `lets` (the value's and
/// the gradient's `let` statements, in order), the value's expression and the gradient's stores
/// into `out.gradient`, for a stencil of `fixed` slots; `None` where `lets` holds anything but
/// `let` statements (the one-by-one code is then used). Every lane's stencil and gradient are
/// checked to have `fixed` entries first, as `evaluate` checks its own: the code reads and writes
/// them unchecked.
pub fn lanes(
    lets: TokenStream,
    value: &TokenStream,
    stores: &TokenStream,
    fixed: usize,
) -> Option<TokenStream> {
    let statements = split_statements(lets);
    if !statements
        .iter()
        .all(|s| matches!(s.clone().into_iter().next(), Some(TokenTree::Ident(i)) if i == "let"))
    {
        return None;
    }
    let mut body = TokenStream::new();
    for s in &statements {
        for l in 0..LANES {
            body.extend(rename(s.clone(), l));
        }
    }
    for l in 0..LANES {
        body.extend(rename(quote!(out.value = #value;), l));
    }
    for l in 0..LANES {
        body.extend(rename(stores.clone(), l));
    }
    let names = |stem: &'static str| (0..LANES).map(move |l| format_ident!("__{}{}", stem, l));
    let (ps, qs, outs) = (names("params"), names("q"), names("out"));
    let (lanes, q_checked, out_checked) = (0..LANES, names("q"), names("out"));
    Some(quote! {
        let [#(#ps),*] = params;
        let [#(#qs),*] = q;
        let [#(#outs),*] = out;
        #(
            if #q_checked.len() != #fixed || #out_checked.gradient.len() != #fixed {
                return Err((#lanes, ::rigidity_core::LocalError::singular(None, "a lane's stencil or gradient does not have the kernel's slots")));
            }
        )*
        #body
        Ok(())
    })
}

/// The statements of `ts`, each up to and including a `;` outside any group.
fn split_statements(ts: TokenStream) -> Vec<TokenStream> {
    let mut out = Vec::new();
    let mut current = TokenStream::new();
    for tt in ts {
        let end = matches!(&tt, TokenTree::Punct(p) if p.as_char() == ';');
        current.extend([tt]);
        if end {
            out.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        out.push(current);
    }
    out
}

/// Lane `l`'s copy of `ts`: the temporaries `__o..`, the stencil `q`, the parameters `params` and
/// the output `out` renamed to `__o.._l`, `__q{l}`, `__params{l}` and `__out{l}`; a name after a
/// `.` (a field or a method) is left alone.
fn rename(ts: TokenStream, l: usize) -> TokenStream {
    let mut out = TokenStream::new();
    let mut after_dot = false;
    for tt in ts {
        let renamed = match tt {
            TokenTree::Group(g) => {
                let mut group = Group::new(g.delimiter(), rename(g.stream(), l));
                group.set_span(g.span());
                TokenTree::Group(group)
            }
            TokenTree::Ident(i) if !after_dot => TokenTree::Ident(lane_name(&i, l).unwrap_or(i)),
            other => other,
        };
        after_dot = matches!(&renamed, TokenTree::Punct(p) if p.as_char() == '.');
        out.extend([renamed]);
    }
    out
}

/// The lane-`l` name of a name the lanes hold apart, if it is one.
fn lane_name(i: &Ident, l: usize) -> Option<Ident> {
    let s = i.to_string();
    let name = match s.as_str() {
        "q" | "params" | "out" => format!("__{s}{l}"),
        _ if s.starts_with("__o") && s[3..].bytes().all(|b| b.is_ascii_digit()) && s.len() > 3 => {
            format!("{s}_{l}")
        }
        _ => return None,
    };
    Some(Ident::new(&name, i.span()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_rename_their_names_and_leave_fields_and_methods() {
        let s =
            quote!(let __o3: f64 = params.q * unsafe { *q.get_unchecked(1usize) } + __o12.sqrt(););
        let got = rename(s, 2).to_string();
        let want = quote!(let __o3_2: f64 = __params2.q * unsafe { *__q2.get_unchecked(1usize) } + __o12_2.sqrt(););
        assert_eq!(got, want.to_string());
    }

    #[test]
    fn only_let_statements_are_interleaved() {
        let value = quote!(__o2);
        let stores = quote!(unsafe {
            *out.gradient.get_unchecked_mut(0usize) = __o2;
        });
        assert!(
            lanes(quote!(let __o2: f64 = 1.0; let __o3: f64 = __o2;), &value, &stores, 1).is_some()
        );
        assert!(lanes(quote!(let __o2: f64 = 1.0; out.value = 2.0;), &value, &stores, 1).is_none());
        // Four copies of each statement, in lane order, before the next statement's.
        let body = lanes(quote!(let __o2: f64 = 1.0; let __o3: f64 = __o2;), &value, &stores, 1)
            .unwrap()
            .to_string();
        let first =
            ["__o2_0", "__o2_1", "__o2_2", "__o2_3", "__o3_0"].map(|n| body.find(n).unwrap());
        assert!(first.windows(2).all(|w| w[0] < w[1]), "{body}");
    }
}
