//! # rigidity-core
//!
//! Exact first and second derivatives of constraint energies, and the sparse matrices of rigidity
//! theory built from them.
//!
//! A model is a list of scalar constraints f_a(x; p) over coordinates x and a few global
//! parameters p (the box shear gamma, a dilation), with energy E = sum_a f_a^2 / 2 (stiffnesses
//! folded into f_a). From each constraint's value, local gradient and local Hessian the
//! [`System`] assembles
//!
//! * the rigidity matrix R_an = df_a/dx_n (M x N_dof),
//! * the Gram term R^T R,
//! * the prestress matrix P = sum_a f_a d2f_a/dx dx,
//! * the Hessian H = R^T R + P,
//!
//! as faer sparse matrices, with the parameter blocks dE/dp, d2E/dp dx, d2E/dp dq beside them.
//!
//! Three back-ends produce the local derivatives behind one trait, [`ConstraintSet`]:
//! closures and generic functions over [`num_dual`]'s dual numbers ([`constraint::dual`]),
//! hand-written implementations ([`constraint::spring`]), and the constraint DSL of the
//! `rigidity-macros` crate. [`system::fd`] checks any of them against finite differences.
//!
//! ```
//! use rigidity_core::{constraint::dual::FnSet, System};
//! use num_dual::DualNum;
//! // Three points on a line, x0 pinned; two bars of rest length 1 (f = x_{i+1} - x_i - 1).
//! let bars = FnSet::new("bar", vec![[0, 1], [1, 2]], |_a, [xa, xb]| (xb - xa) - 1.0);
//! let system = System::builder(vec![0.0, 1.5, 2.0], 1)
//!     .pin_point(0)?
//!     .constraints(bars)
//!     .build()?;
//! let asm = system.assemble()?;
//! assert_eq!(asm.residuals, vec![0.5, -0.5]);
//! assert!((asm.energy - 0.25).abs() < 1e-15);
//! # Ok::<(), rigidity_core::RigidityError>(())
//! ```

pub mod analysis;
pub mod constraint;
pub mod error;
pub mod linalg;
pub mod random;
pub mod relax;
pub mod system;

pub use analysis::{analyze, Analysis, AnalysisOptions, Method};
pub use constraint::{ConstraintSet, Local, LocalBuffers, Order, Stencils};
pub use error::{LocalError, Result, RigidityError};
pub use system::assembly::{Assembly, Evaluation, ParameterBlocks};
pub use system::{Parameter, System, SystemBuilder};

pub use rigidity_macros::constraint;

// The generated code names `::rigidity_core`; this lets the crate use its own macro.
extern crate self as rigidity_core;

pub use faer;
pub use num_dual;
