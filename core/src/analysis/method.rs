//! How the spectra and null spaces are found: every eigenvalue by dense decompositions (the
//! paper's method), or the lowest ones and the null spaces by sparse factorisations.
//!
//! A dense analysis holds R (M x N_dof), the smaller Gram matrix with its eigenvectors, H and P
//! and one eigenvector matrix of H: about 8 (M N + 2 min(M, N)^2 + 5 N^2) bytes
//! ([`dense_bytes`]), and its time grows as N^3. [`Method::Auto`] takes the sparse path above
//! [`DENSE_LIMIT`] dofs or when the dense one would need more than half the machine's memory.

use crate::error::{Result, RigidityError};

/// The method of an analysis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Method {
    /// Every eigenvalue of H, R^T R, R R^T and P, as the paper.
    Dense,
    /// Sparse factorisations only: the zero counts, the lowest eigenvalues, G and the
    /// second-order test for at most one self stress.
    Sparse,
    /// Dense where it fits, sparse otherwise.
    #[default]
    Auto,
}

impl Method {
    /// The name used on the command line and in `rigidity-report/1`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Dense => "dense",
            Self::Sparse => "sparse",
            Self::Auto => "auto",
        }
    }

    /// The method to run for `n_dof` dofs and `n_constraints` constraints on a machine with
    /// `memory` bytes (`None`: unknown, not checked): `Dense` or `Sparse`. A dense analysis
    /// that cannot fit is refused with its size.
    pub fn resolve(self, n_dof: usize, n_constraints: usize, memory: Option<f64>) -> Result<Self> {
        let need = dense_bytes(n_dof, n_constraints);
        match self {
            Self::Sparse => Ok(Self::Sparse),
            Self::Dense => match memory {
                Some(total) if need > total => Err(RigidityError::Invalid(format!(
                    "the dense analysis of {n_dof} dofs and {n_constraints} constraints needs about {:.1} GB; this machine has {:.1} GB: use the sparse method",
                    need / 1e9,
                    total / 1e9
                ))),
                _ => Ok(Self::Dense),
            },
            Self::Auto => {
                let big = n_dof > DENSE_LIMIT || memory.is_some_and(|t| need > 0.5 * t);
                Ok(if big { Self::Sparse } else { Self::Dense })
            }
        }
    }
}

/// Above this many dofs [`Method::Auto`] analyses sparsely (a dense analysis of 6000 dofs takes
/// a few minutes and 2 GB on a 2-core machine).
pub const DENSE_LIMIT: usize = 6000;

/// The bytes a dense analysis of `n` dofs and `m` constraints holds at its peak: three M x N
/// matrices (R, the image of the eigenvectors, its QR), two of the smaller Gram's size, five of
/// N x N (H, R^T R, P and their eigenvectors), a kilobyte per constraint (its stencil, local
/// derivatives, the sparse assembly and the parsed input) and the process's own 16 MB. Fitted
/// to and above the peak resident sets of `bench/memory/dense_rss.sh` (docs/benchmarks.md). The
/// second-order forms, N_s of m x m for m nontrivial zero modes, are not known before the counts
/// and are bounded on their own (the dense analysis leaves the test undetermined above
/// 2^27 entries).
pub fn dense_bytes(n: usize, m: usize) -> f64 {
    let (n, m) = (n as f64, m as f64);
    8.0 * (3.0 * m * n + 2.0 * n.min(m).powi(2) + 5.0 * n * n) + 1024.0 * m + 16e6
}

/// This machine's memory in bytes (Linux: `MemTotal` of `/proc/meminfo`; elsewhere `None`).
pub fn machine_memory() -> Option<f64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let total_kb = info
        .lines()
        .find_map(|l| l.strip_prefix("MemTotal:"))
        .and_then(|r| r.trim().trim_end_matches("kB").trim().parse::<f64>().ok());
    total_kb.map(|kb| kb * 1024.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_switches_on_size_and_memory() {
        let small = Method::Auto.resolve(100, 150, Some(1e10)).unwrap();
        assert_eq!(small, Method::Dense);
        assert_eq!(Method::Auto.resolve(DENSE_LIMIT + 1, 10, None).unwrap(), Method::Sparse);
        // 4 dofs, 10^5 constraints: 3.2 MB of R and a kilobyte per constraint, far less than
        // the 8e10 bytes of R R^T.
        let bytes = dense_bytes(8, 100_000);
        assert!(bytes < 2e8, "{bytes}");
        assert_eq!(Method::Auto.resolve(2000, 3000, Some(1e8)).unwrap(), Method::Sparse);
        let refused = Method::Dense.resolve(2000, 3000, Some(1e8)).unwrap_err().to_string();
        assert!(refused.contains("2000 dofs and 3000 constraints"), "{refused}");
    }
}
