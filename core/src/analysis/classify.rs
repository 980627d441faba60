//! The energetic-rigidity cases of the companion paper, and energetic rigidity itself.
//!
//! * `1`: unstressed, every |f_a| below the unstressed tolerance;
//! * `2A`: prestressed, but the prestress vanishing: max |lambda(P)| / max lambda(R^T R) below a
//!   stated relative threshold (the approach to the transition);
//! * `2B`: prestressed with P positive semi-definite;
//! * `2C`: prestressed with P having a negative eigenvalue.
//!
//! Energetic rigidity is established at quadratic order when H is positive definite on the
//! nontrivial modes (its zero modes are exactly the trivial motions and it has no negative
//! eigenvalue), and at quartic order when the system is unstressed and second-order rigid: then the
//! energy along each Hessian zero mode u grows as eps^4, which is measured: the exponent fitted to
//! E(x + eps u) - E(x) over a few eps.

/// The energetic case.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EnergeticCase {
    /// Unstressed.
    One,
    /// Prestressed, prestress vanishing.
    TwoA,
    /// Prestressed, P positive semi-definite.
    TwoB,
    /// Prestressed, P indefinite or negative.
    TwoC,
}

impl EnergeticCase {
    /// The name used in `rigidity-report/1`.
    pub fn as_str(self) -> &'static str {
        match self {
            EnergeticCase::One => "1",
            EnergeticCase::TwoA => "2A",
            EnergeticCase::TwoB => "2B",
            EnergeticCase::TwoC => "2C",
        }
    }
}

/// Inputs of the classification, with the thresholds used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaseInputs {
    /// max_a |f_a|.
    pub max_residual: f64,
    /// Below this max |f_a| the system is unstressed.
    pub unstressed_tol: f64,
    /// max |lambda(P)| / max lambda(R^T R).
    pub prestress_ratio: f64,
    /// Below this ratio the prestress is vanishing (case 2A).
    pub vanishing_ratio: f64,
    /// Smallest eigenvalue of P.
    pub prestress_min: f64,
    /// Eigenvalue zero tolerance.
    pub zero_tol: f64,
}

/// The case from its inputs.
pub fn energetic_case(c: &CaseInputs) -> EnergeticCase {
    if c.max_residual <= c.unstressed_tol {
        EnergeticCase::One
    } else if c.prestress_ratio < c.vanishing_ratio {
        EnergeticCase::TwoA
    } else if c.prestress_min >= -c.zero_tol {
        EnergeticCase::TwoB
    } else {
        EnergeticCase::TwoC
    }
}

/// At which order energetic rigidity was established.
#[derive(Debug, Clone, PartialEq)]
pub enum EnergeticRigidity {
    /// H positive definite on the nontrivial modes.
    Quadratic,
    /// Unstressed and second-order rigid; the smallest fitted exponent of the energy along the
    /// Hessian's nontrivial zero modes (4 expected).
    Quartic { exponent: f64, modes: usize },
    /// Neither.
    NotEstablished { reason: String },
}

impl EnergeticRigidity {
    /// A short name: `quadratic`, `quartic`, `not-established`.
    pub fn as_str(&self) -> &'static str {
        match self {
            EnergeticRigidity::Quadratic => "quadratic",
            EnergeticRigidity::Quartic { .. } => "quartic",
            EnergeticRigidity::NotEstablished { .. } => "not-established",
        }
    }
}

/// Least-squares slope of log(y) against log(x).
pub fn log_log_slope(x: &[f64], y: &[f64]) -> f64 {
    let pts: Vec<(f64, f64)> = x
        .iter()
        .zip(y)
        .filter(|(a, b)| **a > 0.0 && **b > 0.0)
        .map(|(a, b)| (a.ln(), b.ln()))
        .collect();
    let n = pts.len() as f64;
    if pts.len() < 2 {
        return f64::NAN;
    }
    let (mx, my) =
        (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}
