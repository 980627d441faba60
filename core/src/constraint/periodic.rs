//! The periodic box: a 2D cell with Lees-Edwards shear, and the two global parameters that
//! deform it.
//!
//! The box is spanned by a1 = (lx, 0) and a2 = (gamma ly, ly); the image of point j shifted by
//! (s1, s2) cells sits at x_j + s1 a1 + s2 a2. Two global parameters act on every periodic
//! constraint: the simple shear gamma (x += gamma y across the box, entering through a2) and
//! the dilation eps (every length scaled by 1 + eps), whose derivatives give the shear modulus
//! G (Eq. 1) and the pressure p = -(dE/deps) / (d V). The volume V = lx ly does not change
//! with gamma.
//!
//! [`SystemBuilder::periodic_box`](crate::SystemBuilder::periodic_box) declares both
//! parameters, so that the analysis finds them by their role rather than by a name, and returns
//! the [`LeesEdwards`] handle the periodic constraints (springs, cells, contacts) are built on.

/// A periodic box with Lees-Edwards shear.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodicBox {
    /// Side along x.
    pub lx: f64,
    /// Side along y.
    pub ly: f64,
    /// Simple-shear strain.
    pub gamma: f64,
}

impl PeriodicBox {
    /// V = lx ly.
    pub fn volume(&self) -> f64 {
        self.lx * self.ly
    }

    /// The image shift s1 a1 + s2 a2.
    pub fn shift(&self, sx: i32, sy: i32) -> [f64; 2] {
        [sx as f64 * self.lx + sy as f64 * self.gamma * self.ly, sy as f64 * self.ly]
    }
}

/// The box as periodic constraints see it: its sides and the global variable indices of the
/// shear gamma and the dilation eps, to be placed in each constraint's stencil.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeesEdwards {
    /// Box side along x.
    pub lx: f64,
    /// Box side along y.
    pub ly: f64,
    /// Global variable index of the shear gamma.
    pub gamma_var: usize,
    /// Global variable index of the dilation eps.
    pub dilation_var: usize,
}
