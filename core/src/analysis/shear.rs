//! Shear modulus (paper Eq. 1, with the square) and pressure.
//!
//! G = (1/V) (d2E/dgamma2 - sum_{lambda_l != 0} (b . u_l)^2 / lambda_l), b = d2E/dgamma dx,
//! with (lambda_l, u_l) the eigenpairs of H. The sum is the relaxation of the dofs under the imposed
//! strain, b^T H^+ b. Pressure p = -dE/dV under an affine dilation of box and positions: with every
//! bond vector scaled by (1 + eps), V = V0 (1 + eps)^D and p = -(dE/deps) / (D V0).

use faer::linalg::solvers::Solve;
use faer::{Mat, MatRef};

use crate::linalg::eigen::Eigen;
use crate::system::assembly::Assembly;

/// G and its parts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShearModulus {
    /// G.
    pub g: f64,
    /// (1/V) d2E/dgamma2 at fixed positions: the shear moves the periodic images only, so this
    /// is not the affine modulus, in which every point moves with the shear.
    pub affine: f64,
    /// The relaxation (1/V) b^T H^+ b (subtracted).
    pub relaxation: f64,
    /// Number of Hessian modes in the sum (|lambda| >= the zero tolerance).
    pub modes: usize,
}

/// G from the Hessian eigenpairs. `gamma` is the parameter index of the shear.
pub fn shear_modulus(
    asm: &Assembly,
    h: &Eigen,
    gamma: usize,
    volume: f64,
    zero_tol: f64,
) -> ShearModulus {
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

/// G by Eq. 1 through one dense solve, for a Hessian `h` whose null space is spanned by the
/// orthonormal columns of `t` (the trivial motions): then H + T T^T is nonsingular,
/// H^+ = (H + T T^T)^-1 - T T^T, and b^T H^+ b = b^T (H + T T^T)^-1 b - |T^T b|^2. An LU
/// factorisation with partial pivoting (for an H that is not positive definite) costs a fraction of the
/// eigendecomposition with vectors that [`shear_modulus`] needs. `None` if the solve is not
/// finite.
pub fn shear_modulus_by_solve(
    asm: &Assembly,
    h: MatRef<'_, f64>,
    t: MatRef<'_, f64>,
    gamma: usize,
    volume: f64,
) -> Option<ShearModulus> {
    let n = h.nrows();
    let b = &asm.parameters.d2e_dp_dx[gamma];
    let a = h + t * t.transpose();
    let rhs = Mat::from_fn(n, 1, |i, _| b[i]);
    let x = a.partial_piv_lu().solve(&rhs);
    let bx: f64 = (0..n).map(|i| b[i] * x[(i, 0)]).sum();
    let bt: f64 =
        (0..t.ncols()).map(|j| (0..n).map(|i| b[i] * t[(i, j)]).sum::<f64>().powi(2)).sum();
    let relax = bx - bt;
    if !relax.is_finite() {
        return None;
    }
    let affine = asm.parameters.second(gamma, gamma) / volume;
    let modes = n - t.ncols();
    Some(ShearModulus { g: affine - relax / volume, affine, relaxation: relax / volume, modes })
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
pub fn shear_modulus_sparse(
    asm: &Assembly,
    gamma: usize,
    volume: f64,
    ground: &[usize],
) -> crate::Result<ShearModulus> {
    shear_modulus_grounded(asm, gamma, volume, ground, None, None, false).map(|(g, _)| g)
}

/// As [`shear_modulus_sparse`], and where the held H is not positive definite (a floppy system),
/// b^T (H + mu I)^{-1} b on the held dofs instead, mu = `regularisation` max_j |H_jj|: the
/// regularised relaxation, which the floppy modes (orthogonal to b) do not enter at first order.
/// Both factorisations share one symbolic analysis, and `reuse` (a factorisation of a matrix on
/// H's pattern, such as H's own or P's) lends its own. With `floppy` (H is known to have more zero
/// eigenvalues than the held dofs remove) the plain factorisation, which would fail, is not tried.
/// Returns whether it regularised.
pub fn shear_modulus_sparse_regularised(
    asm: &Assembly,
    gamma: usize,
    volume: f64,
    ground: &[usize],
    regularisation: f64,
    reuse: Option<crate::linalg::cholesky::ShiftedCholesky>,
    floppy: bool,
) -> crate::Result<(ShearModulus, bool)> {
    shear_modulus_grounded(asm, gamma, volume, ground, Some(regularisation), reuse, floppy)
}

/// H with the `ground` dofs held, on H's own pattern: their rows and columns zero and their
/// diagonal entries `scale`, so that the held matrix is the free block beside a multiple of the
/// identity, and solving with it solves the free block while the held dofs stay zero.
fn held_hessian(
    h: &faer::sparse::SparseColMat<usize, f64>,
    held: &[bool],
    scale: f64,
) -> faer::sparse::SparseColMat<usize, f64> {
    let mut out = h.clone();
    let (col_ptr, row_idx) = (h.symbolic().col_ptr(), h.symbolic().row_idx());
    let values = out.val_mut();
    for j in 0..h.ncols() {
        for e in col_ptr[j]..col_ptr[j + 1] {
            let i = row_idx[e];
            if held[i] || held[j] {
                values[e] = if i == j { scale } else { 0.0 };
            }
        }
    }
    out
}

fn shear_modulus_grounded(
    asm: &Assembly,
    gamma: usize,
    volume: f64,
    ground: &[usize],
    regularisation: Option<f64>,
    reuse: Option<crate::linalg::cholesky::ShiftedCholesky>,
    floppy: bool,
) -> crate::Result<(ShearModulus, bool)> {
    let h = &asm.hessian;
    let n = h.nrows();
    let mut held = vec![false; n];
    for &d in ground {
        if d < n {
            held[d] = true;
        }
    }
    let numerical = |what: &str| crate::RigidityError::Numerical { what: what.into() };
    let scale = crate::linalg::eigen::max_abs_diagonal(h);
    // The held H keeps H's pattern, so a factorisation of a matrix on that pattern lends its
    // ordering and symbolic analysis.
    let mut chol = crate::linalg::cholesky::ShiftedCholesky::new(
        &held_hessian(h, &held, scale.max(f64::MIN_POSITIVE)),
        reuse,
    )?;
    let plain = if floppy && regularisation.is_some() { None } else { chol.factor(0.0) };
    let (llt, regularised) = match (plain, regularisation) {
        (Some(llt), _) => (llt, false),
        (None, Some(r)) => {
            let mu = r * scale;
            (chol.factor(-mu).ok_or_else(|| numerical("the Cholesky factorisation of the grounded, regularised Hessian (not positive definite: the system is unstable)"))?, true)
        }
        (None, None) => return Err(numerical("the Cholesky factorisation of the grounded Hessian (not positive definite: the system is floppy or unstable; use the dense shear modulus)")),
    };
    drop(chol);
    let b = &asm.parameters.d2e_dp_dx[gamma];
    let rhs = faer::Mat::from_fn(n, 1, |d, _| if held[d] { 0.0 } else { b[d] });
    let x = llt.solve(&rhs);
    let relax: f64 = (0..n).filter(|&d| !held[d]).map(|d| rhs[(d, 0)] * x[(d, 0)]).sum();
    let affine = asm.parameters.second(gamma, gamma) / volume;
    let modes = n - held.iter().filter(|&&h| h).count();
    Ok((
        ShearModulus { g: affine - relax / volume, affine, relaxation: relax / volume, modes },
        regularised,
    ))
}
