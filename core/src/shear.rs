//! Shear modulus (paper Eq. 1, with the square) and pressure.
//!
//! G = (1/V) (d2E/dgamma2 - sum_{lambda_l != 0} (b . u_l)^2 / lambda_l), b = d2E/dgamma dx,
//! with (lambda_l, u_l) the eigenpairs of H. The sum is the relaxation of the dofs under the imposed
//! strain, b^T H^+ b. Pressure p = -dE/dV under an affine dilation of box and positions: with every
//! bond vector scaled by (1 + eps), V = V0 (1 + eps)^D and p = -(dE/deps) / (D V0).

use crate::assembly::Assembly;
use crate::eigen::Eigen;

/// G and its parts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShearModulus {
    /// G.
    pub g: f64,
    /// The affine part (1/V) d2E/dgamma2.
    pub affine: f64,
    /// The relaxation (1/V) b^T H^+ b (subtracted).
    pub relaxation: f64,
    /// Number of Hessian modes in the sum (|lambda| >= the zero tolerance).
    pub modes: usize,
}

/// G from the Hessian eigenpairs. `gamma` is the parameter index of the shear.
pub fn shear_modulus(asm: &Assembly, h: &Eigen, gamma: usize, volume: f64, zero_tol: f64) -> ShearModulus {
    let b = &asm.parameters.d2e_dp_dx[gamma];
    let u = h.vectors.as_ref().expect("shear_modulus needs Hessian eigenvectors");
    let mut relax = 0.0;
    let mut modes = 0;
    for (l, &lambda) in h.values.iter().enumerate() {
        if lambda.abs() < zero_tol {
            continue;
        }
        let bu: f64 = (0..u.nrows()).map(|i| b[i] * u[(i, l)]).sum();
        relax += bu * bu / lambda;
        modes += 1;
    }
    let affine = asm.parameters.second(gamma, gamma) / volume;
    ShearModulus { g: affine - relax / volume, affine, relaxation: relax / volume, modes }
}

/// p = -(dE/deps) / (D V0) for the dilation parameter `dilation` in `dim` dimensions.
pub fn pressure(asm: &Assembly, dilation: usize, volume: f64, dim: usize) -> f64 {
    -asm.parameters.de_dp[dilation] / (dim as f64 * volume)
}
