//! Counting zero eigenvalues with a reported gap.
//!
//! An eigenvalue is zero when |lambda| is below a tolerance (1e-10 by default, the paper's
//! Appendix C). A count is only as good as the gap between the largest eigenvalue counted as zero
//! and the smallest counted as nonzero, so every count reports both and their ratio, and whether
//! the ratio is at least the one asked for.

/// A count of zero eigenvalues, with the values on both sides of the threshold.
#[derive(Debug, Clone, PartialEq)]
pub struct ZeroCount {
    /// Eigenvalues with |lambda| < tolerance.
    pub count: usize,
    /// The threshold used.
    pub tolerance: f64,
    /// Largest |lambda| counted as zero.
    pub largest_zero: Option<f64>,
    /// Smallest |lambda| counted as nonzero.
    pub smallest_nonzero: Option<f64>,
    /// smallest_nonzero / largest_zero (infinite if the largest zero is exactly 0; `None` if one
    /// side is empty).
    pub gap: Option<f64>,
    /// Whether the gap is at least the required ratio (a side that is empty counts as clear).
    pub clear: bool,
    /// Counted by inertia (`analysis::modes::count_zeros_by_inertia`): `largest_zero` and
    /// `smallest_nonzero` are then bounds (every zero lies below the first, every other
    /// eigenvalue at or above the second) and `gap` is the ratio of the bounds, a lower bound on
    /// the gap.
    pub bracketed: bool,
}

/// Count |lambda| < `tolerance` in `values`; the gap is clear when it is at least `clear_ratio`.
pub fn count_zeros(values: &[f64], tolerance: f64, clear_ratio: f64) -> ZeroCount {
    let mut largest_zero: Option<f64> = None;
    let mut smallest_nonzero: Option<f64> = None;
    let mut count = 0;
    for &v in values {
        let a = v.abs();
        if a < tolerance {
            count += 1;
            largest_zero = Some(largest_zero.map_or(a, |m| m.max(a)));
        } else {
            smallest_nonzero = Some(smallest_nonzero.map_or(a, |m| m.min(a)));
        }
    }
    let gap = match (largest_zero, smallest_nonzero) {
        (Some(z), Some(nz)) => Some(if z > 0.0 { nz / z } else { f64::INFINITY }),
        _ => None,
    };
    ZeroCount {
        count,
        tolerance,
        largest_zero,
        smallest_nonzero,
        gap,
        clear: gap.is_none_or(|g| g >= clear_ratio),
        bracketed: false,
    }
}
