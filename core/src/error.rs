//! Errors. Every variant names the offending item: the constraint set, the constraint's index in
//! it, and where it matters the variable, so that a user can find it in their own model.

use thiserror::Error;

/// A failure reported by one constraint's local evaluation, before the system adds the names.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{reason}")]
pub struct LocalError {
    /// Position in the constraint's stencil of the variable at fault, if one is.
    pub local_var: Option<usize>,
    /// What went wrong, in words.
    pub reason: String,
}

impl LocalError {
    /// A derivative that does not exist at this point (a zero-length bond, coincident disks).
    pub fn singular(local_var: Option<usize>, reason: impl Into<String>) -> Self {
        Self { local_var, reason: reason.into() }
    }
}

/// Everything that can go wrong when a [`System`](crate::System) is built or evaluated.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RigidityError {
    /// A stencil names a variable that the system does not have.
    #[error("constraint {set}[{constraint}]: stencil entry {slot} is variable {var}, but the system has only {n_vars} variables")]
    StencilOutOfRange { set: String, constraint: usize, slot: usize, var: usize, n_vars: usize },

    /// A constraint's stencil has a length the set does not support.
    #[error("constraint {set}[{constraint}]: stencil has {len} variables, {reason}")]
    BadStencil { set: String, constraint: usize, len: usize, reason: String },

    /// A coordinate or parameter is NaN or infinite.
    #[error("variable {var} ({label}) is not finite: {value}")]
    NonFiniteVariable { var: usize, label: String, value: f64 },

    /// A constraint's derivative does not exist here, e.g. a bond of zero length.
    #[error("constraint {set}[{constraint}]{at}: {reason}", at = at_var(*var, label))]
    Singular { set: String, constraint: usize, var: Option<usize>, label: String, reason: String },

    /// A constraint produced NaN or infinity.
    #[error("constraint {set}[{constraint}] produced a non-finite {what} ({value}){at}", at = at_var(*var, label))]
    NonFiniteOutput {
        set: String,
        constraint: usize,
        what: &'static str,
        value: f64,
        var: Option<usize>,
        label: String,
    },

    /// A decomposition failed to converge.
    #[error("{what} did not converge")]
    Numerical { what: String },

    /// A constraint source does not compile.
    #[error("the constraint source does not compile: {}", errors.iter().map(|e| e.to_string()).collect::<Vec<_>>().join("; "))]
    Compile { errors: Vec<rigidity_codegen::CompileError> },

    /// Input data (a model description, a vector) has the wrong size or content.
    #[error("{0}")]
    Invalid(String),

    /// The observer of a long computation asked it to stop; the state reached is kept.
    #[error("interrupted: the state reached so far is kept")]
    Interrupted,
}

impl RigidityError {
    /// A decomposition of `what` that did not converge ([`RigidityError::Numerical`]).
    pub fn numerical(what: impl Into<String>) -> Self {
        Self::Numerical { what: what.into() }
    }
}

fn at_var(var: Option<usize>, label: &str) -> String {
    match var {
        Some(v) => format!(" at variable {v} ({label})"),
        None => String::new(),
    }
}

/// Shorthand for results in this crate.
pub type Result<T, E = RigidityError> = core::result::Result<T, E>;
