//! The numbering of variables, dofs and rows, and where each row's local derivatives sit in an
//! evaluation's flat buffers.
//!
//! Global variables are the coordinates (`0..n_coords`) then the parameters
//! (`n_coords..n_coords + n_params`); the unpinned coordinates are the dofs `0..n_dof`, in the
//! same order. Rows are the constraints of every set, set after set. Row r's local gradient
//! occupies `grad_offset[r]..grad_offset[r + 1]` and its row-major local Hessian
//! `hess_offset[r]..hess_offset[r + 1]`.

use crate::constraint::ConstraintSet;

/// Variables, dofs and rows of a system, numbered.
#[derive(Debug, Clone)]
pub(crate) struct Layout {
    n_coords: usize,
    n_params: usize,
    dof_of_var: Vec<Option<usize>>,
    var_of_dof: Vec<usize>,
    row_offset: Vec<usize>,
    /// Start of row r's local gradient (length M + 1).
    pub grad_offset: Vec<usize>,
    /// Start of row r's local Hessian (length M + 1).
    pub hess_offset: Vec<usize>,
}

impl Layout {
    /// The numbering for coordinates pinned as `pinned`, `n_params` parameters and `sets`.
    pub fn new(pinned: &[bool], n_params: usize, sets: &[Box<dyn ConstraintSet>]) -> Self {
        let n_coords = pinned.len();
        let mut dof_of_var = vec![None; n_coords + n_params];
        let mut var_of_dof = Vec::new();
        for (c, &pin) in pinned.iter().enumerate() {
            if !pin {
                dof_of_var[c] = Some(var_of_dof.len());
                var_of_dof.push(c);
            }
        }
        let mut row_offset = vec![0];
        let (mut grad_offset, mut hess_offset) = (vec![0], vec![0]);
        for set in sets {
            row_offset.push(row_offset.last().unwrap() + set.len());
            for a in 0..set.len() {
                let n = set.stencil(a).len();
                grad_offset.push(grad_offset.last().unwrap() + n);
                hess_offset.push(hess_offset.last().unwrap() + n * n);
            }
        }
        Self { n_coords, n_params, dof_of_var, var_of_dof, row_offset, grad_offset, hess_offset }
    }

    pub fn n_dof(&self) -> usize {
        self.var_of_dof.len()
    }

    pub fn n_constraints(&self) -> usize {
        *self.row_offset.last().unwrap()
    }

    pub fn dof_of_var(&self, var: usize) -> Option<usize> {
        self.dof_of_var.get(var).copied().flatten()
    }

    pub fn var_of_dof(&self) -> &[usize] {
        &self.var_of_dof
    }

    pub fn param_of_var(&self, var: usize) -> Option<usize> {
        var.checked_sub(self.n_coords).filter(|&k| k < self.n_params)
    }

    pub fn row(&self, s: usize, a: usize) -> usize {
        self.row_offset[s] + a
    }

    pub fn locate_row(&self, r: usize) -> (usize, usize) {
        let s = self.row_offset.partition_point(|&o| o <= r) - 1;
        (s, r - self.row_offset[s])
    }
}
