//! The hand-written Lees-Edwards spring: the accuracy and speed baseline for the other back-ends.
//!
//! A spring joins point i to the periodic image of point j. With box sides (lx, ly), shear gamma,
//! integer image shift (sx, sy) and dilation eps (all lengths scaled by 1 + eps), the bond vector is
//!
//! d = (1 + eps) u,   u = x_j - x_i + (sx lx + sy gamma ly, sy ly),
//!
//! and the constraint is f = c (|d| - l0) with c = sqrt(2 k_l), so that f^2/2 = k_l (L - l0)^2.
//! Stencil: (x_i, y_i, x_j, y_j, gamma, eps). Units: lengths in the box's units, f in
//! sqrt(energy).
//!
//! Derivatives: u is linear in (x_i, y_i, x_j, y_j, gamma) with constant Jacobian columns J_k, so with
//! l = |u| and n = u / l,
//!
//! dl/dq_k = n . J_k,   d2l/dq_k dq_l = (J_k . J_l - (n . J_k)(n . J_l)) / l,
//!
//! df/dq_k = c (1 + eps) dl/dq_k, df/deps = c l, d2f/dq_k dq_l = c (1 + eps) d2l/dq_k dq_l,
//! d2f/deps dq_k = c dl/dq_k, d2f/deps2 = 0.

pub use crate::constraint::periodic::LeesEdwards;
use crate::constraint::{ConstraintSet, Local};
use crate::error::LocalError;

/// One spring of a periodic 2D network.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spring {
    /// First point.
    pub i: usize,
    /// Second point (its image `shift` is meant).
    pub j: usize,
    /// Image shift (sx, sy), integers.
    pub shift: [i32; 2],
    /// Rest length l0.
    pub rest_length: f64,
}

/// Hand-written springs with f = sqrt(2 k_l) (|d| - l0); see the module documentation.
#[derive(Debug, Clone)]
pub struct HandSpringSet {
    springs: Vec<Spring>,
    stencils: Vec<[usize; 6]>,
    lattice: LeesEdwards,
    c: f64,
}

impl HandSpringSet {
    /// Springs between points whose coordinates are variables (2p, 2p + 1), stiffness k_l.
    pub fn new(springs: Vec<Spring>, lattice: LeesEdwards, k_l: f64) -> Self {
        let stencils = springs
            .iter()
            .map(|s| {
                [
                    2 * s.i,
                    2 * s.i + 1,
                    2 * s.j,
                    2 * s.j + 1,
                    lattice.gamma_var,
                    lattice.dilation_var,
                ]
            })
            .collect();
        Self { springs, stencils, lattice, c: (2.0 * k_l).sqrt() }
    }

    /// The springs.
    pub fn springs(&self) -> &[Spring] {
        &self.springs
    }
}

impl ConstraintSet for HandSpringSet {
    fn name(&self) -> &str {
        "spring"
    }
    fn len(&self) -> usize {
        self.springs.len()
    }
    fn stencil(&self, a: usize) -> &[usize] {
        &self.stencils[a]
    }
    fn max_stencil(&self) -> usize {
        6
    }

    #[inline]
    fn evaluate(&self, a: usize, q: &[f64], out: &mut Local<'_>) -> Result<(), LocalError> {
        let sp = &self.springs[a];
        let (sx, sy) = (sp.shift[0] as f64, sp.shift[1] as f64);
        let (lx, ly) = (self.lattice.lx, self.lattice.ly);
        let (gamma, eps) = (q[4], q[5]);
        let s = 1.0 + eps;
        let ux = q[2] - q[0] + sx * lx + sy * gamma * ly;
        let uy = q[3] - q[1] + sy * ly;
        let l = (ux * ux + uy * uy).sqrt();
        let c = self.c;
        out.value = c * (s * l - sp.rest_length);
        if !out.wants_gradient() {
            return Ok(());
        }
        if l == 0.0 {
            return Err(LocalError::singular(
                Some(2),
                "zero-length bond: the derivative of |d| does not exist",
            ));
        }
        let (nx, ny) = (ux / l, uy / l);
        // J_k as (x, y) pairs for q_0..q_4; dl/dq_k = n . J_k.
        let jx = [-1.0, 0.0, 1.0, 0.0, sy * ly];
        let jy = [0.0, -1.0, 0.0, 1.0, 0.0];
        let mut dl = [0.0; 5];
        for k in 0..5 {
            dl[k] = nx * jx[k] + ny * jy[k];
            out.gradient[k] = c * s * dl[k];
        }
        out.gradient[5] = c * l;
        if !out.wants_hessian() {
            return Ok(());
        }
        let h = &mut *out.hessian;
        let inv_l = 1.0 / l;
        for k in 0..5 {
            for m in k..5 {
                let v = c * s * (jx[k] * jx[m] + jy[k] * jy[m] - dl[k] * dl[m]) * inv_l;
                h[k * 6 + m] = v;
                h[m * 6 + k] = v;
            }
            h[k * 6 + 5] = c * dl[k];
            h[5 * 6 + k] = c * dl[k];
        }
        h[35] = 0.0;
        Ok(())
    }
}

/// The same spring through num-dual: the generic form the hand-written one is checked and timed
/// against.
#[derive(Debug, Clone)]
pub struct DualSpring {
    springs: Vec<Spring>,
    stencils: Vec<[usize; 6]>,
    lattice: LeesEdwards,
    c: f64,
}

impl DualSpring {
    /// As [`HandSpringSet::new`].
    pub fn new(springs: Vec<Spring>, lattice: LeesEdwards, k_l: f64) -> Self {
        let h = HandSpringSet::new(springs, lattice, k_l);
        Self { springs: h.springs, stencils: h.stencils, lattice, c: h.c }
    }
}

impl crate::constraint::dual::DualConstraint<6> for DualSpring {
    fn name(&self) -> &str {
        "spring"
    }
    fn len(&self) -> usize {
        self.springs.len()
    }
    fn stencil(&self, a: usize) -> &[usize; 6] {
        &self.stencils[a]
    }
    #[inline]
    fn value<D: crate::constraint::dual::Scalar>(&self, a: usize, q: [D; 6]) -> D {
        let sp = &self.springs[a];
        let (sx, sy) = (sp.shift[0] as f64, sp.shift[1] as f64);
        let (lx, ly) = (self.lattice.lx, self.lattice.ly);
        let ux = q[2] - q[0] + q[4] * (sy * ly) + sx * lx;
        let uy = q[3] - q[1] + sy * ly;
        let l = (ux.powi(2) + uy.powi(2)).sqrt();
        (l * (q[5] + 1.0) - sp.rest_length) * self.c
    }
}

/// A periodic test network: an n x n square lattice of unit spacing with one diagonal per square
/// (6 bonds per point, 3n^2 springs), points displaced by up to `jitter` along each axis and rest
/// lengths `rest_length * (1 +- 10%)`, all from `seed`. Bonds across the boundary carry their image
/// shifts. Returns (coordinates, springs, box side).
pub fn triangulated_lattice(
    n: usize,
    jitter: f64,
    rest_length: f64,
    seed: u64,
) -> (Vec<f64>, Vec<Spring>, f64) {
    let mut rng = crate::random::SplitMix64::new(seed);
    let mut uniform = move || 2.0 * rng.uniform() - 1.0;
    let mut coords = Vec::with_capacity(2 * n * n);
    for iy in 0..n {
        for ix in 0..n {
            coords.push(ix as f64 + jitter * uniform());
            coords.push(iy as f64 + jitter * uniform());
        }
    }
    let id = |ix: usize, iy: usize| iy * n + ix;
    let mut springs = Vec::with_capacity(3 * n * n);
    for iy in 0..n {
        for ix in 0..n {
            for (dx, dy) in [(1usize, 0usize), (0, 1), (1, 1)] {
                let (jx, jy) = (ix + dx, iy + dy);
                springs.push(Spring {
                    i: id(ix, iy),
                    j: id(jx % n, jy % n),
                    shift: [(jx / n) as i32, (jy / n) as i32],
                    rest_length: rest_length * (1.0 + 0.1 * uniform()),
                });
            }
        }
    }
    (coords, springs, n as f64)
}

/// The same spring in the constraint DSL. Stencil (x_i, y_i, x_j, y_j, gamma, eps).
#[crate::constraint]
pub fn dsl_spring(
    xi: Point,
    xj: Point,
    gamma: f64,
    eps: f64,
    #[param] shift: Point,
    #[param] lx: f64,
    #[param] ly: f64,
    #[param] l0: f64,
    #[param] c: f64,
) -> f64 {
    let d = (xj - xi + vec2(shift.x * lx + shift.y * gamma * ly, shift.y * ly)) * (1.0 + eps);
    c * (norm(d) - l0)
}

/// Springs through the DSL kernel: a [`crate::constraint::dsl::KernelSet`] of [`DslSpring`].
pub fn dsl_spring_set(
    springs: &[Spring],
    lattice: LeesEdwards,
    k_l: f64,
) -> crate::constraint::dsl::KernelSet<DslSpring> {
    let mut set = crate::constraint::dsl::KernelSet::named("spring");
    let c = (2.0 * k_l).sqrt();
    for s in springs {
        let stencil =
            [2 * s.i, 2 * s.i + 1, 2 * s.j, 2 * s.j + 1, lattice.gamma_var, lattice.dilation_var];
        let params = DslSpringParams {
            shift: [s.shift[0] as f64, s.shift[1] as f64],
            lx: lattice.lx,
            ly: lattice.ly,
            l0: s.rest_length,
            c,
        };
        set.push(&stencil, params).expect("a spring stencil has 6 slots");
    }
    set
}
