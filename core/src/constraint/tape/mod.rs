//! The run-time back-end of the constraint language: a constraint written as source text,
//! compiled when the program runs into a [`Tape`] (the graph of its value, gradient and Hessian,
//! differentiated symbolically by `rigidity-codegen`, the compiler `#[constraint]` uses) and run by
//! a register machine.
//!
//! ```
//! use rigidity_core::constraint::tape::{Kernel, TapeSet};
//! use rigidity_core::System;
//!
//! let kernel = Kernel::compile_one(
//!     "fn bar(xi: Point, xj: Point, #[param] l0: f64) -> f64 { norm(xj - xi) - l0 }",
//! )?;
//! let mut bars = TapeSet::new(kernel);
//! bars.push(&[0, 1, 2, 3], &[1.0])?; // stencil (x_i, y_i, x_j, y_j), then the parameters
//! let system = System::builder(vec![0.0, 0.0, 2.0, 0.0], 2).constraints(bars).build()?;
//! assert_eq!(system.evaluate(rigidity_core::Order::Value)?.values(), &[1.0]);
//! # Ok::<(), rigidity_core::RigidityError>(())
//! ```
//!
//! The same derivatives as the compiled kernel of the same source, to rounding: both back-ends
//! run the same differentiated graph. Evaluation is batched: for a kernel of fixed stencil the
//! machine runs each instruction over a block of [`LANES`] constraints at once (registers of one
//! value per constraint, side by side), for a kernel over a polygon it runs each sum's term over
//! the corners of [`CELL_LANES`] cells at once and the outer expression over those cells, then
//! combines the sums by the chain rule
//! (dF = sum_j F_{S_j} dS_j + F_x, d2F = sum_j F_{S_j} d2S_j + sum_{j,l} F_{S_j S_l} dS_j dS_l^T
//! plus F_xx and the cross terms) as the compiled kernel does.
//!
//! Layouts are those of the compiled kernels: the stencil lists the inputs in declaration order
//! (a `Point` 2 slots, a `Point3` 3, a scalar 1, a polygon 2 per corner, 3 for a `Polygon3`);
//! the parameters of one constraint are a flat vector in declaration order (`f64` 1 value,
//! `Point` 2, `Point3` 3, `Polygon` 2 per corner of the polygon it follows, `Polygon3` 3 per
//! corner). A kernel compiled periodic ([`Options`]) reads two more stencil slots, gamma and
//! eps, and after its own parameters an image shift per point (2 values, 3 in a 3D box), per
//! polygon corner (the same), then lx and ly, and lz in a 3D box. A constraint reading one
//! polygon has as many corners as its stencil leaves; one reading several is pushed with its
//! polygons' corner counts ([`TapeSet::push_with_corners`]).

mod eval;
mod exec;
mod layout;

pub use eval::CELL_LANES;

use std::sync::Arc;

pub use rigidity_codegen::spec::{InputKind, ParamKind};
pub use rigidity_codegen::tape::Tape;
pub use rigidity_codegen::{CompileError, Options};

use crate::constraint::{BlockError, ConstraintSet, Local, Order, Stencils};
use crate::error::{LocalError, Result, RigidityError};
use layout::Layout;

/// Constraints per register block of a kernel of fixed stencil: of 16, 32, 64, 128 and 256
/// lanes, 64 was the fastest on the spring Hessian (1.19x faster than 32, 1.29x than 16 or 128).
pub const LANES: usize = 64;

/// One compiled constraint function.
#[derive(Debug, Clone)]
pub struct Kernel {
    tape: Arc<Tape>,
    layout: Arc<Layout>,
}

impl Kernel {
    /// Compile every constraint of `source` (helper functions are inlined where they are called).
    pub fn compile(source: &str) -> Result<Vec<Kernel>> {
        Self::compile_with(source, Options::default())
    }

    /// [`compile`](Self::compile) with options: `periodic` reads every point as its image in the
    /// sheared, dilated box, with the stencil and parameters extended as
    /// [`rigidity_codegen::spec::Spec::periodic`] states.
    pub fn compile_with(source: &str, options: Options) -> Result<Vec<Kernel>> {
        let tapes = rigidity_codegen::compile_with(source, options)
            .map_err(|errors| RigidityError::Compile { errors })?;
        Ok(tapes.into_iter().map(Kernel::from_tape).collect())
    }

    /// Compile a source holding exactly one function.
    pub fn compile_one(source: &str) -> Result<Kernel> {
        let mut k = Self::compile(source)?;
        if k.len() != 1 {
            return Err(RigidityError::Invalid(format!(
                "the constraint source defines {} functions ({}); expected one",
                k.len(),
                k.iter().map(|k| k.name().to_string()).collect::<Vec<_>>().join(", ")
            )));
        }
        Ok(k.remove(0))
    }

    /// A kernel from a compiled tape.
    pub fn from_tape(tape: Tape) -> Self {
        let layout = Arc::new(Layout::new(&tape));
        Self { tape: Arc::new(tape), layout }
    }

    /// The function's name.
    pub fn name(&self) -> &str {
        &self.tape.name
    }

    /// The compiled program.
    pub fn tape(&self) -> &Tape {
        &self.tape
    }

    /// The stencil length for polygons of `corners` corners, one count per polygon input in
    /// order (empty without a polygon).
    pub fn stencil_len(&self, corners: &[usize]) -> usize {
        self.layout.stencil_len(corners)
    }

    /// The number of parameter values of one constraint with polygons of `corners` corners.
    pub fn param_len(&self, corners: &[usize]) -> usize {
        self.layout.param_len(corners)
    }

    /// The number of polygon inputs.
    pub fn polygons(&self) -> usize {
        self.layout.polygon_count()
    }
}

/// Constraints of one compiled kernel: a stencil and a flat parameter vector each.
#[derive(Debug, Clone)]
pub struct TapeSet {
    kernel: Kernel,
    name: String,
    stencils: Stencils,
    params: Vec<f64>,
    /// Constraint a's parameters are params[param_at[a]..param_at[a + 1]].
    param_at: Vec<usize>,
    /// With several polygons, constraint a's corner counts: corners[a P..(a + 1) P] for P
    /// polygons (empty otherwise: one polygon's count is read off the stencil).
    corners: Vec<usize>,
}

impl TapeSet {
    /// An empty set named after the kernel.
    pub fn new(kernel: Kernel) -> Self {
        let name = kernel.name().to_string();
        Self::named(kernel, name)
    }

    /// An empty set with a name for messages.
    pub fn named(kernel: Kernel, name: impl Into<String>) -> Self {
        Self {
            kernel,
            name: name.into(),
            stencils: Stencils::new(),
            params: Vec::new(),
            param_at: vec![0],
            corners: Vec::new(),
        }
    }

    /// The kernel.
    pub fn kernel(&self) -> &Kernel {
        &self.kernel
    }

    /// Add a constraint reading `stencil` with parameters `params` (flat, in declaration order);
    /// checks both lengths and that every parameter is finite. A kernel over several polygons
    /// takes [`push_with_corners`](Self::push_with_corners).
    pub fn push(&mut self, stencil: &[usize], params: &[f64]) -> Result<usize> {
        let nc = self
            .kernel
            .layout
            .corners(stencil.len())
            .map_err(|reason| self.bad(stencil, reason))?;
        self.push_checked(stencil, nc.as_slice(), params)
    }

    /// Add a constraint over polygons of `corners` corners (one count per polygon input, in
    /// order; the stencil holds exactly their corners and the fixed slots).
    pub fn push_with_corners(
        &mut self,
        stencil: &[usize],
        corners: &[usize],
        params: &[f64],
    ) -> Result<usize> {
        self.kernel
            .layout
            .check_corners(stencil.len(), corners)
            .map_err(|r| self.bad(stencil, r))?;
        self.push_checked(stencil, corners, params)
    }

    fn bad(&self, stencil: &[usize], reason: String) -> RigidityError {
        RigidityError::BadStencil {
            set: self.name.clone(),
            constraint: self.len(),
            len: stencil.len(),
            reason,
        }
    }

    fn push_checked(&mut self, stencil: &[usize], nc: &[usize], params: &[f64]) -> Result<usize> {
        let a = self.len();
        let want = self.kernel.layout.param_len(nc);
        if params.len() != want {
            return Err(RigidityError::Invalid(format!(
                "constraint {}[{a}]: {} parameter values, the kernel `{}` reads {want} ({})",
                self.name,
                params.len(),
                self.kernel.name(),
                self.param_names()
            )));
        }
        if let Some((i, x)) = params.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(RigidityError::Invalid(format!(
                "constraint {}[{a}]: parameter value {i} is not finite: {x}",
                self.name
            )));
        }
        self.params.extend_from_slice(params);
        self.param_at.push(self.params.len());
        if self.kernel.layout.polygon_count() > 1 {
            self.corners.extend_from_slice(nc);
        }
        Ok(self.stencils.push(stencil))
    }

    /// The corner counts of constraints a0..a0 + count with several polygons, back to back
    /// (empty with one polygon or none).
    fn corners_in(&self, a0: usize, count: usize) -> &[usize] {
        match self.kernel.layout.polygon_count() {
            0 | 1 => &[],
            p => &self.corners[a0 * p..(a0 + count) * p],
        }
    }

    /// The corner counts of constraint `a`'s polygons (one polygon: `one`, read off its stencil).
    fn corners_of<'s>(&'s self, a: usize, one: &'s [usize]) -> &'s [usize] {
        match self.kernel.layout.polygon_count() {
            0 | 1 => one,
            p => &self.corners[a * p..(a + 1) * p],
        }
    }

    /// Parameters of constraint `a`.
    pub fn params(&self, a: usize) -> &[f64] {
        &self.params[self.param_at[a]..self.param_at[a + 1]]
    }

    fn param_names(&self) -> String {
        let t = self.kernel.tape();
        if t.params.is_empty() {
            return "no parameters".into();
        }
        t.params.iter().map(|(n, k)| format!("{n}: {k:?}")).collect::<Vec<_>>().join(", ")
    }
}

impl ConstraintSet for TapeSet {
    fn name(&self) -> &str {
        &self.name
    }
    fn len(&self) -> usize {
        self.param_at.len() - 1
    }
    fn stencil(&self, a: usize) -> &[usize] {
        self.stencils.get(a)
    }
    fn max_stencil(&self) -> usize {
        self.stencils.max_len()
    }
    fn one_sided(&self) -> bool {
        self.kernel.tape().one_sided
    }
    fn evaluate(
        &self,
        a: usize,
        q: &[f64],
        out: &mut Local<'_>,
    ) -> core::result::Result<(), LocalError> {
        let lay = &self.kernel.layout;
        let one = match lay.polygon_count() {
            1 => lay.corners(q.len()).map_err(|r| {
                LocalError::singular(
                    None,
                    format!("constraint `{}`: {r}; the stencil has {}", self.name, q.len()),
                )
            })?,
            _ => None,
        };
        let one = one.as_slice();
        let nc = self.corners_of(a, one);
        if lay.polygon_count() > 0 && lay.stencil_len(nc) != q.len() {
            return Err(LocalError::singular(
                None,
                format!(
                    "constraint `{}`: the stencil has {} values, not {}",
                    self.name,
                    q.len(),
                    lay.stencil_len(nc)
                ),
            ));
        }
        let order = out.order();
        let mut scratch = eval::Scratch::default();
        let mut value = [0.0];
        if lay.polygon_count() == 0 {
            let p = self.params(a);
            eval::fixed(
                &self.kernel,
                order,
                1,
                &mut scratch,
                |_, s| q[s],
                |_, i| p[i],
                &mut value,
                out.gradient,
                out.hessian,
            );
        } else {
            let cells = eval::Cells {
                q,
                q_at: &[0, q.len()],
                p: &self.params,
                p_at: &self.param_at[a..a + 2],
                corners: nc,
            };
            eval::polygons(
                &self.kernel,
                order,
                &cells,
                &mut scratch,
                &mut value,
                out.gradient,
                out.hessian,
            );
        }
        out.value = value[0];
        Ok(())
    }

    fn evaluate_block(
        &self,
        a0: usize,
        vars: &[f64],
        order: Order,
        values: &mut [f64],
        gradients: &mut [f64],
        hessians: &mut [f64],
    ) -> core::result::Result<(), (usize, BlockError)> {
        eval::block(self, a0, vars, order, values, gradients, hessians)
    }
}
