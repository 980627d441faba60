//! A compile error with the line and column of the offending token in the source string.

use std::fmt;

/// One compile error.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CompileError {
    /// What is wrong, as the `#[constraint]` macro says it.
    pub message: String,
    /// 1-based line in the source.
    pub line: usize,
    /// 1-based column (in characters) in that line.
    pub column: usize,
}

impl CompileError {
    /// Every error `e` holds (a `syn::Error` may combine several), each at its span's start.
    pub fn from_syn(e: syn::Error) -> Vec<Self> {
        e.into_iter()
            .map(|e| {
                let start = e.span().start();
                Self { message: e.to_string(), line: start.line, column: start.column + 1 }
            })
            .collect()
    }
}

impl fmt::Display for CompileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}, column {}: {}", self.line, self.column, self.message)
    }
}

impl std::error::Error for CompileError {}
