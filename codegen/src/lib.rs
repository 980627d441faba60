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
//! `+ - * /` and unary `-` on scalars and points (point times scalar, point over scalar); points
//! of 2 components (`Point`, `vec2(x, y)`, `.x`, `.y`) and of 3 (`Point3`, `vec3(x, y, z)`,
//! `.z` as well); `sqrt exp ln sin cos tan acos asin abs`, `atan2(y, x)`, `hypot(x, y)`,
//! `powi(x, n)` with an integer literal `n`, `powf(x, y)`; `pos(x)` = max(x, 0), `min(x, y)`,
//! `max(x, y)`, whose derivative is the active argument's (0 for `pos` at 0, as for a slack
//! cable); on points of either dimension `dot`, `norm`, `norm2`, and `cross` (of 2D points the
//! scalar a_x b_y - a_y b_x, of 3D points the vector a x b); on 2D points `angle(a, b)` (the
//! signed angle from a to b in (-pi, pi], whose branch cut is at antiparallel vectors); method
//! syntax `x.sqrt()` as well; `let` bindings; calls of the other functions of the same source
//! whose arguments are `f64`, `Point` and `Point3` (inlined; a function returning a point is such
//! a helper only);
//! and cyclic sums over a polygon input, `sum(k, term)`, whose term reads corners `p[k]`,
//! `p[k + 1]`, `p[k - 1]` (any integer offset, wrapping around) and per-corner parameters the same
//! way, and is a scalar or a point (a sum of vectors is one sum per component, as the vector area
//! `sum(k, cross(p[k], p[k + 1]))` of a `Polygon3`); `n` is the number of corners of the sum's
//! polygon. A constraint may read several polygons (two faces of a hinge, two neighbouring
//! cells): each sum runs over the one polygon its term indexes, `n` exists only inside a sum, and
//! a per-corner parameter follows the polygon it is indexed with. An outer expression of several
//! sums (the shape index P / sqrt(A) - p0) is differentiated by the chain rule through the sums.
//!
//! Inputs (differentiated): `Point` (2 stencil slots), `Point3` (3), `f64` (1), `Polygon` (2 per
//! corner, the number of corners known at run time) or `Polygon3` (3 per corner). With several
//! polygons, the compiled kernel's parameters carry their corner counts (`corners: [usize; P]`)
//! and the tape is given them (`rigidity_core::constraint::tape::TapeSet::push_with_corners`).
//! Parameters, `#[param]`: `f64`, `Point` (or `[f64; 2]`), `Point3` (or `[f64; 3]`),
//! `Polygon` (one 2-vector per corner), `Polygon3` (one 3-vector per corner, following a
//! `Polygon3` input). `abs` has derivative sign(x), taken as 0 at 0. Compiled with [`Options::periodic`], a
//! constraint reads its points and corners as images in a sheared, dilated box, 2D or 3D by the
//! points' dimension ([`spec::Spec::periodic`]).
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
pub use source::{compile, compile_with, Options};
