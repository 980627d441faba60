//! Linear algebra on the system's matrices.
//!
//! * [`eigen`]: dense symmetric eigendecompositions (values only or with vectors), orthonormal
//!   bases, and the sparse-times-dense products the analysis needs;
//! * [`cholesky`]: sparse Cholesky factorisations of A - sigma I at any number of shifts, sharing
//!   one symbolic analysis;
//! * [`ldlt`]: sparse LDL^T factorisations of A - sigma I inside the spectrum, whose inertia counts
//!   the eigenvalues below sigma (Sylvester);
//! * [`partial`]: the lowest eigenpairs of a large sparse symmetric matrix by shift-and-invert
//!   block Lanczos or subspace iteration, with inertia checks;
//! * [`subnormal`]: flushing subnormal numbers to zero inside the factorisations;
//! * [`parallelism`]: a parallelism for faer's kernels whose results do not depend on the
//!   number of threads.

pub mod cholesky;
pub mod eigen;
pub mod ldlt;
pub mod parallelism;
pub mod partial;
pub mod subnormal;
