//! The language from a string: a source holds one or several constraint functions, written as
//! for `#[constraint]` (the attribute itself is optional), and compiles to one
//! [`Tape`] per function.

use syn::spanned::Spanned;

use crate::error::CompileError;
use crate::spec::{parse, Spec};
use crate::tape::Tape;

/// Read every function of `source`. Errors carry the line and column of the offending token.
pub fn parse_source(source: &str) -> Result<Vec<Spec>, Vec<CompileError>> {
    let file: syn::File = syn::parse_str(source).map_err(CompileError::from_syn)?;
    let mut specs = Vec::new();
    let mut errors = Vec::new();
    for item in file.items {
        match item {
            syn::Item::Fn(f) => {
                if let Some(a) = f
                    .attrs
                    .iter()
                    .find(|a| !a.path().is_ident("doc") && !a.path().is_ident("constraint"))
                {
                    errors.extend(CompileError::from_syn(syn::Error::new(
                        a.span(),
                        "a constraint function takes no attribute but its doc comment and `#[constraint]`",
                    )));
                    continue;
                }
                match parse(f) {
                    Ok(s) => specs.push(s),
                    Err(es) => errors.extend(es.into_iter().flat_map(CompileError::from_syn)),
                }
            }
            other => errors.extend(CompileError::from_syn(syn::Error::new(
                other.span(),
                "a constraint source holds functions only (`fn name(...) -> f64 { ... }`)",
            ))),
        }
    }
    if specs.is_empty() && errors.is_empty() {
        errors.push(CompileError {
            message: "the source holds no constraint function".into(),
            line: 1,
            column: 1,
        });
    }
    let mut names: Vec<String> = Vec::new();
    for s in &specs {
        let name = s.name.to_string();
        if names.contains(&name) {
            errors.extend(CompileError::from_syn(syn::Error::new(
                s.name.span(),
                format!("the constraint `{name}` is defined twice"),
            )));
        }
        names.push(name);
    }
    if errors.is_empty() {
        Ok(specs)
    } else {
        Err(errors)
    }
}

/// Compile every function of `source` to a tape: parse, lower, differentiate, order.
pub fn compile(source: &str) -> Result<Vec<Tape>, Vec<CompileError>> {
    let specs = parse_source(source)?;
    let mut tapes = Vec::with_capacity(specs.len());
    let mut errors = Vec::new();
    for spec in &specs {
        match crate::lower::lower(spec) {
            Ok(prog) => tapes.push(Tape::new(spec, prog)),
            Err(e) => errors.extend(CompileError::from_syn(e)),
        }
    }
    if errors.is_empty() {
        Ok(tapes)
    } else {
        Err(errors)
    }
}
