//! # rigidity-macros
//!
//! `#[constraint]`: a constraint written as a small function, differentiated symbolically at
//! compile time into straight-line Rust for its value, gradient and Hessian.
//!
//! ```text
//! use rigidity_core::constraint;
//!
//! /// A Lees-Edwards spring: f = c (|d| - l0), d = (1 + eps) (xj - xi + (sx lx + sy gamma ly, sy ly)).
//! #[constraint]
//! fn spring(xi: Point, xj: Point, gamma: f64, eps: f64,
//!           #[param] shift: Point, #[param] lx: f64, #[param] ly: f64, #[param] l0: f64, #[param] c: f64) -> f64 {
//!     let d = (xj - xi + vec2(shift.x * lx + shift.y * gamma * ly, shift.y * ly)) * (1.0 + eps);
//!     c * (norm(d) - l0)
//! }
//! ```
//!
//! The language: numbers; `+ - * /` and unary `-` on scalars and points (point times scalar,
//! point over scalar); `.x`, `.y`; `sqrt exp ln sin cos tan abs`, `atan2(y, x)`, `hypot(x, y)`,
//! `powi(x, n)` with an integer literal `n`, `powf(x, y)`; on points `dot`, `cross` (the 2D scalar
//! cross product), `norm`, `norm2`, `vec2(x, y)`; method syntax `x.sqrt()` as well; `let` bindings;
//! and cyclic sums over one polygon input, `sum(k, term)`, whose term reads corners `p[k]`,
//! `p[k + 1]`, `p[k - 1]` (any integer offset, wrapping around) and per-corner parameters the same
//! way. An outer expression of several sums (the shape index P / sqrt(A) - p0) is differentiated by
//! the chain rule through the sums.
//!
//! Inputs (differentiated): `Point` (2 stencil slots), `f64` (1), `Polygon` (2 per corner, the
//! number of corners known at run time; at most one). Parameters, `#[param]`: `f64`, `Point` (or
//! `[f64; 2]`), `Polygon` (one 2-vector per corner). `abs` has derivative sign(x), taken as 0 at 0.
//!
//! The macro generates a unit struct named after the function in UpperCamelCase (`spring` ->
//! `Spring`), a parameter struct (`SpringParams`, one public field per `#[param]`), and an impl of
//! `rigidity_core::constraint::dsl::LocalKernel`; `rigidity_core::constraint::dsl::KernelSet` makes a constraint set of it.
//! To read the generated code, run `cargo expand` on the crate that uses the macro, or see the
//! snapshots under `macros/src/snapshots/`.

mod codegen;
mod emit;
mod graph;
mod lower;
mod spec;

use proc_macro::TokenStream;

/// Differentiate a constraint at compile time. See the crate documentation.
#[proc_macro_attribute]
pub fn constraint(attr: TokenStream, item: TokenStream) -> TokenStream {
    codegen::expand(attr.into(), item.into()).into()
}
