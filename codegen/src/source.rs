//! The language from a string: a source holds one or several constraint functions, written as
//! for `#[constraint]` (the attribute itself is optional), and compiles to one [`Tape`] per
//! constraint. Any function of the source whose arguments are `f64`, `Point` and `Point3` can be
//! called by the others (it is inlined); a function returning `Point` or `Point3` is such a
//! helper only.

use syn::spanned::Spanned;

use crate::error::CompileError;
use crate::spec::{parse, Returns, Spec};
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
        if crate::lower::is_builtin(&name) {
            errors.extend(CompileError::from_syn(syn::Error::new(
                s.name.span(),
                format!("`{name}` is a function of the language; give the function another name"),
            )));
        }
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

/// How a source is compiled.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Options {
    /// Read every point in a periodic box ([`Spec::periodic`]).
    pub periodic: bool,
}

/// Compile every constraint of `source` to a tape: parse, lower, differentiate, order.
pub fn compile(source: &str) -> Result<Vec<Tape>, Vec<CompileError>> {
    compile_with(source, Options::default())
}

/// [`compile`] with options.
pub fn compile_with(source: &str, options: Options) -> Result<Vec<Tape>, Vec<CompileError>> {
    let specs = parse_source(source)?;
    let mut tapes = Vec::with_capacity(specs.len());
    let mut errors = Vec::new();
    for spec in specs.iter().filter(|s| s.returns == Returns::Scalar) {
        let spec = if options.periodic {
            match spec.clone().periodic() {
                Ok(s) => s,
                Err(e) => {
                    errors.extend(CompileError::from_syn(e));
                    continue;
                }
            }
        } else {
            spec.clone()
        };
        match crate::lower::lower_with(&spec, &specs) {
            Ok(prog) => tapes.push(Tape::new(&spec, prog)),
            Err(e) => errors.extend(CompileError::from_syn(e)),
        }
    }
    if errors.is_empty() && tapes.is_empty() {
        errors.push(CompileError {
            message: "the source holds only helper functions (returning points); a constraint returns `f64`".into(),
            line: 1,
            column: 1,
        });
    }
    if errors.is_empty() {
        Ok(tapes)
    } else {
        Err(errors)
    }
}
