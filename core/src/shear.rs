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

/// G without a dense eigendecomposition: b^T H^+ b by a sparse Cholesky factorisation.
///
/// When the only zero modes of H are motions fixed by holding the dofs `ground` (the two
/// translations of a periodic box are fixed by holding one point), H restricted to the other dofs
/// is positive definite, and since b = d2E/dgamma dx is orthogonal to those motions,
/// b^T H^+ b = b_r^T H_r^{-1} b_r: solve H x = b with x = 0 on `ground`, then b . x. A floppy or
/// unstable system (more zero modes, or a negative one) has no such factorisation: the error says
/// so, and the dense [`shear_modulus`] applies.
pub fn shear_modulus_sparse(asm: &Assembly, gamma: usize, volume: f64, ground: &[usize]) -> crate::Result<ShearModulus> {
    shear_modulus_grounded(asm, gamma, volume, ground, None).map(|(g, _)| g)
}

/// As [`shear_modulus_sparse`], and where the held H is not positive definite (a floppy system),
/// b^T (H + mu I)^{-1} b on the held dofs instead, mu = `regularisation` max_j |H_jj|: the
/// regularised relaxation, which the floppy modes (orthogonal to b) do not enter at first order.
/// Both factorisations share one symbolic analysis. Returns whether it regularised.
pub fn shear_modulus_sparse_regularised(asm: &Assembly, gamma: usize, volume: f64, ground: &[usize], regularisation: f64) -> crate::Result<(ShearModulus, bool)> {
    shear_modulus_grounded(asm, gamma, volume, ground, Some(regularisation))
}

fn shear_modulus_grounded(asm: &Assembly, gamma: usize, volume: f64, ground: &[usize], regularisation: Option<f64>) -> crate::Result<(ShearModulus, bool)> {
    use faer::sparse::{SparseColMat, Triplet};
    let h = &asm.hessian;
    let n = h.nrows();
    let mut index = vec![usize::MAX; n];
    let mut next = 0;
    for (d, slot) in index.iter_mut().enumerate() {
        if !ground.contains(&d) {
            *slot = next;
            next += 1;
        }
    }
    // The held H's lower triangle (all the factorisation reads).
    let (sym, vals) = h.parts();
    let mut triplets = Vec::with_capacity(vals.len() / 2 + n);
    for j in 0..n {
        for e in sym.col_ptr()[j]..sym.col_ptr()[j + 1] {
            let i = sym.row_idx()[e];
            if index[i] != usize::MAX && index[j] != usize::MAX && index[i] >= index[j] {
                triplets.push(Triplet::new(index[i], index[j], vals[e]));
            }
        }
    }
    let numerical = |what: &str| crate::RigidityError::Numerical { what: what.into() };
    let hr = SparseColMat::<usize, f64>::try_new_from_triplets(next, next, &triplets).map_err(|_| numerical("building the grounded Hessian"))?;
    drop(triplets);
    let mut chol = crate::cholesky::ShiftedCholesky::new(&hr, None)?;
    drop(hr);
    let (llt, regularised) = match (chol.factor(0.0), regularisation) {
        (Some(llt), _) => (llt, false),
        (None, Some(r)) => {
            let mu = r * crate::eigen::max_abs_diagonal(h);
            (chol.factor(-mu).ok_or_else(|| numerical("the Cholesky factorisation of the grounded, regularised Hessian (not positive definite: the system is unstable)"))?, true)
        }
        (None, None) => return Err(numerical("the Cholesky factorisation of the grounded Hessian (not positive definite: the system is floppy or unstable; use the dense shear modulus)")),
    };
    let b = &asm.parameters.d2e_dp_dx[gamma];
    let mut rhs = faer::Mat::zeros(next, 1);
    for d in 0..n {
        if index[d] != usize::MAX {
            rhs[(index[d], 0)] = b[d];
        }
    }
    let x = llt.solve(&rhs);
    let relax: f64 = (0..next).map(|r| rhs[(r, 0)] * x[(r, 0)]).sum();
    let affine = asm.parameters.second(gamma, gamma) / volume;
    Ok((ShearModulus { g: affine - relax / volume, affine, relaxation: relax / volume, modes: next }, regularised))
}
