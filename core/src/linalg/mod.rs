//! Linear algebra on the system's matrices.
//!
//! * [`eigen`]: dense symmetric eigendecompositions (values only or with vectors), spectra by a
//!   two-stage reduction and a root-free QL iteration where two run side by side, orthonormal
//!   bases, and the sparse-times-dense products the analysis needs;
//! * [`sparse`]: R R^T from R, and a symmetric matrix's spectral scale by power iteration;
//! * [`cholesky`]: sparse Cholesky factorisations of A - sigma I at any number of shifts, sharing
//!   one symbolic analysis;
//! * [`ldlt`]: sparse LDL^T factorisations of A - sigma I inside the spectrum, whose inertia counts
//!   the eigenvalues below sigma (Sylvester);
//! * [`partial`]: the lowest eigenpairs of a large sparse symmetric matrix by shift-and-invert
//!   block Lanczos or subspace iteration, with inertia checks (one file each, with the choice of
//!   shift, the block kernels, and Newton's direction of negative curvature beside them), and the
//!   null space of a matrix whose spectrum is known by inverse iteration;
//! * [`zeros`]: counting zero eigenvalues with the gap on both sides of the tolerance;
//! * [`subnormal`]: flushing subnormal numbers to zero inside the factorisations;
//! * [`parallelism`]: a parallelism for faer's kernels whose results do not depend on the
//!   number of threads.

pub mod cholesky;
pub mod eigen;
pub mod ldlt;
pub mod parallelism;
pub mod partial;
pub mod sparse;
pub mod subnormal;
pub mod zeros;
