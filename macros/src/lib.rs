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
//! The language, its parser, lowering and symbolic differentiation are the crate
//! `rigidity-codegen` (its documentation lists the language); this crate is its compile-time
//! back-end, which emits Rust.
//!
//! The macro generates a unit struct named after the function in UpperCamelCase (`spring` ->
//! `Spring`), a parameter struct (`SpringParams`, one public field per `#[param]`), and an impl of
//! `rigidity_core::constraint::dsl::LocalKernel`; `rigidity_core::constraint::dsl::KernelSet` makes
//! a constraint set of it. The impl's `SOURCE` is the function's text, so the run-time back-end
//! (`rigidity_core::constraint::tape`) can compile the same constraint. To read the generated code,
//! run `cargo expand` on the crate that uses the macro, or see the snapshots under
//! `macros/src/snapshots/`.

mod emit;
mod expand;
mod lanes;

use proc_macro::TokenStream;

/// Differentiate a constraint at compile time. See the crate documentation.
#[proc_macro_attribute]
pub fn constraint(attr: TokenStream, item: TokenStream) -> TokenStream {
    expand::expand(attr.into(), item.into()).into()
}
