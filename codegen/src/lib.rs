//! # rigidity-codegen
//!
//! The compiler of the constraint language, shared by its two back-ends: the `#[constraint]`
//! proc-macro (crate `rigidity-macros`), which emits straight-line Rust at compile time, and the
//! run-time back-end (`rigidity_core::constraint::tape`), which runs a [`tape::Tape`] compiled from
//! a source string.
//!
//! ```text
//! /// A Lees-Edwards spring: f = c (|d| - l0), d = (1 + eps) (xj - xi + (sx lx + sy gamma ly, sy ly)).
//! fn spring(xi: Point, xj: Point, gamma: f64, eps: f64,
//!           #[param] shift: Point, #[param] lx: f64, #[param] ly: f64, #[param] l0: f64, #[param] c: f64) -> f64 {
//!     let d = (xj - xi + vec2(shift.x * lx + shift.y * gamma * ly, shift.y * ly)) * (1.0 + eps);
//!     c * (norm(d) - l0)
//! }
//! ```
//!
//! The language: numbers and the constants `PI`, `TAU`, `E` (also as `std::f64::consts::PI`);
//! `+ - * /` and unary `-` on scalars and points (point times scalar, point over scalar); `.x`,
//! `.y`; `sqrt exp ln sin cos tan acos asin abs`, `atan2(y, x)`, `hypot(x, y)`, `powi(x, n)` with
//! an integer literal `n`, `powf(x, y)`; `pos(x)` = max(x, 0), `min(x, y)`, `max(x, y)`, whose
//! derivative is the active argument's (0 for `pos` at 0, as for a slack cable); on points `dot`,
//! `cross` (the 2D scalar cross product), `norm`, `norm2`, `angle(a, b)` (the signed angle from a
//! to b in (-pi, pi], whose branch cut is at antiparallel vectors), `vec2(x, y)`; method syntax
//! `x.sqrt()` as well; `let` bindings;
//! and cyclic sums over one polygon input, `sum(k, term)`, whose term reads corners `p[k]`,
//! `p[k + 1]`, `p[k - 1]` (any integer offset, wrapping around) and per-corner parameters the same
//! way. An outer expression of several sums (the shape index P / sqrt(A) - p0) is differentiated by
//! the chain rule through the sums.
//!
//! Inputs (differentiated): `Point` (2 stencil slots), `f64` (1), `Polygon` (2 per corner, the
//! number of corners known at run time; at most one). Parameters, `#[param]`: `f64`, `Point` (or
//! `[f64; 2]`), `Polygon` (one 2-vector per corner). `abs` has derivative sign(x), taken as 0 at 0.
//!
//! The stages: [`spec`] reads a function (from tokens or from a string, [`source`]); [`lower`]
//! turns it into scalar [`graph`]s, one for the outer expression and one per cyclic sum;
//! [`derive`](mod@derive) differentiates a graph symbolically, twice; [`tape`] orders the nodes a value, a
//! gradient and a Hessian need into a program for the run-time back-end.

pub mod derive;
pub mod error;
pub mod graph;
pub mod lower;
pub mod source;
pub mod spec;
pub mod tape;

pub use error::CompileError;
pub use source::compile;
