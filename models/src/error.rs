//! Errors of the models and the command line: each names the file, key or item at fault.

use rigidity_core::RigidityError;
use thiserror::Error;

/// What can go wrong reading, building or analysing a model.
#[derive(Debug, Error)]
pub enum ModelError {
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io { path: String, message: String },
    /// The text is not JSON.
    #[error("malformed JSON at line {line}, column {column}: {message}")]
    Json { line: usize, column: usize, message: String },
    /// A key is missing, mistyped or out of range.
    #[error("key `{key}`: {message}")]
    Key { key: String, message: String },
    /// The model is not valid (a cell that is not simple, a vertex of the wrong degree).
    #[error("{0}")]
    Invalid(String),
    /// The engine reported an error.
    #[error(transparent)]
    Core(RigidityError),
    /// The observer of a long computation asked it to stop (Ctrl-C in Python); the state it had
    /// reached is kept.
    #[error("interrupted: the state reached so far is kept")]
    Interrupted,
}

impl From<RigidityError> for ModelError {
    /// The engine's error, its interruption kept as [`ModelError::Interrupted`].
    fn from(e: RigidityError) -> Self {
        match e {
            RigidityError::Interrupted => Self::Interrupted,
            e => Self::Core(e),
        }
    }
}
