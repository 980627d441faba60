//! The periodic box: a 2D or 3D cell with Lees-Edwards shear, and the two global parameters
//! that deform it.
//!
//! The 2D box is spanned by a1 = (lx, 0) and a2 = (gamma ly, ly); the image of point j shifted
//! by (s1, s2) cells sits at x_j + s1 a1 + s2 a2. The 3D box adds a3 = (0, 0, lz), with
//! a1 = (lx, 0, 0) and a2 = (gamma ly, ly, 0): the shear acts in the xy plane. Two global
//! parameters act on every periodic constraint: the simple shear gamma (x += gamma y across the
//! box, entering through a2) and the dilation eps (every length scaled by 1 + eps), whose
//! derivatives give the shear modulus G (Eq. 1) and the pressure p = -(dE/deps) / (d V). The
//! volume V = lx ly (lx ly lz in 3D) does not change with gamma.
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
    /// Side along z of a 3D box; `None` for a 2D box.
    pub lz: Option<f64>,
}

impl PeriodicBox {
    /// V = lx ly, or lx ly lz in 3D.
    pub fn volume(&self) -> f64 {
        self.lx * self.ly * self.lz.unwrap_or(1.0)
    }

    /// The box's dimension, 2 or 3.
    pub fn dim(&self) -> usize {
        if self.lz.is_some() {
            3
        } else {
            2
        }
    }

    /// The image shift s1 a1 + s2 a2 (in the xy plane).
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
    /// Box side along z of a 3D box.
    pub lz: Option<f64>,
    /// Global variable index of the shear gamma.
    pub gamma_var: usize,
    /// Global variable index of the dilation eps.
    pub dilation_var: usize,
}

impl LeesEdwards {
    /// The box's dimension, 2 or 3.
    pub fn dim(&self) -> usize {
        if self.lz.is_some() {
            3
        } else {
            2
        }
    }

    /// A square 2D box of side `side` whose shear and dilation are the global variables `first`
    /// and `first + 1` (the parameters declared right after the coordinates).
    pub fn square(side: f64, first: usize) -> Self {
        Self { lx: side, ly: side, lz: None, gamma_var: first, dilation_var: first + 1 }
    }
}
