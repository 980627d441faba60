//! The one trait every derivative back-end implements.
//!
//! A constraint set is a family of scalar constraints f_a(q), a = 0..len, of one kind (all the
//! springs of a network, all the cell perimeters of a tissue). Constraint `a` reads a short list of
//! global variables, its *stencil* q = (x_{s_0}, x_{s_1}, ...): coordinates, and global parameters
//! such as the box shear gamma. Given the values of its stencil, it returns f_a, the local gradient
//! df_a/dq_k and the local Hessian d2f_a/dq_k dq_l. The [`System`](crate::System) scatters these
//! into the global sparse matrices. Nothing downstream knows how the derivatives were obtained.

use crate::error::LocalError;

/// How many derivatives an evaluation must produce.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Order {
    /// f only.
    Value,
    /// f and df/dq.
    Gradient,
    /// f, df/dq and d2f/dq dq.
    Hessian,
}

/// The local result of one constraint, written by [`ConstraintSet::evaluate`]: value, gradient
/// and (row-major, full, symmetric) Hessian over its stencil.
///
/// The slices point into the caller's buffers and arrive zeroed, sized for the stencil; a set
/// writes what [`order`](Self::order) asks for and may skip the rest.
#[derive(Debug)]
pub struct Local<'a> {
    order: Order,
    /// f_a.
    pub value: f64,
    /// df_a/dq_k: length n for [`Order::Gradient`] and above, else empty.
    pub gradient: &'a mut [f64],
    /// d2f_a/dq_k dq_l at `k * n + l`: length n*n for [`Order::Hessian`], else empty.
    pub hessian: &'a mut [f64],
}

impl<'a> Local<'a> {
    /// A view over zeroed buffers. `gradient` must be empty or of length n, `hessian` empty or n*n.
    pub fn new(order: Order, gradient: &'a mut [f64], hessian: &'a mut [f64]) -> Self {
        Self { order, value: 0.0, gradient, hessian }
    }

    /// The derivatives this evaluation must produce.
    #[inline]
    pub fn order(&self) -> Order {
        self.order
    }

    /// Whether the gradient is requested.
    #[inline]
    pub fn wants_gradient(&self) -> bool {
        self.order >= Order::Gradient
    }

    /// Whether the Hessian is requested.
    #[inline]
    pub fn wants_hessian(&self) -> bool {
        self.order >= Order::Hessian
    }
}

/// Owned buffers for evaluating one constraint at a time (finite differences, examples, tests).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LocalBuffers {
    /// f_a of the last evaluation.
    pub value: f64,
    /// df_a/dq of the last evaluation.
    pub gradient: Vec<f64>,
    /// d2f_a/dq dq of the last evaluation, row-major.
    pub hessian: Vec<f64>,
}

impl LocalBuffers {
    /// Evaluate constraint `a` of `set` at local values `q`.
    pub fn evaluate<C: ConstraintSet + ?Sized>(
        &mut self,
        set: &C,
        a: usize,
        q: &[f64],
        order: Order,
    ) -> Result<(), LocalError> {
        let n = q.len();
        let ng = if order >= Order::Gradient { n } else { 0 };
        let nh = if order >= Order::Hessian { n * n } else { 0 };
        self.gradient.clear();
        self.gradient.resize(ng, 0.0);
        self.hessian.clear();
        self.hessian.resize(nh, 0.0);
        let mut local = Local::new(order, &mut self.gradient, &mut self.hessian);
        set.evaluate(a, q, &mut local)?;
        self.value = local.value;
        Ok(())
    }
}

/// A family of constraints of one kind, each reading its own stencil.
///
/// Implementations must be pure: the same stencil values give the same bits. The value, gradient
/// and Hessian are with respect to the stencil variables in stencil order; a variable may appear
/// twice in a stencil (a bond to its own periodic image) and the system sums the contributions.
///
/// The system calls [`evaluate`](Self::evaluate) in monomorphised loops, one virtual call per set,
/// never per scalar.
pub trait ConstraintSet: Send + Sync {
    /// A name for messages: `"spring"`, `"area"`.
    fn name(&self) -> &str;

    /// Number of constraints in the set.
    fn len(&self) -> usize;

    /// Whether the set is empty.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Global variable indices read by constraint `a`.
    fn stencil(&self, a: usize) -> &[usize];

    /// Largest stencil (for buffer sizes).
    fn max_stencil(&self) -> usize {
        (0..self.len()).map(|a| self.stencil(a).len()).max().unwrap_or(0)
    }

    /// Value and derivatives of constraint `a` at local values `q` (gathered in stencil order).
    /// `out` arrives zeroed and sized for `q.len()`; write what [`out.order()`](Local::order)
    /// asks for.
    fn evaluate(&self, a: usize, q: &[f64], out: &mut Local<'_>) -> Result<(), LocalError>;
}

/// Stencils stored flat: constraint `a` reads `vars[offsets[a]..offsets[a + 1]]`.
///
/// A helper for implementations of [`ConstraintSet`] with stencils of varying length (cells).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Stencils {
    offsets: Vec<usize>,
    vars: Vec<usize>,
}

impl Stencils {
    /// No stencils yet.
    pub fn new() -> Self {
        Self { offsets: vec![0], vars: Vec::new() }
    }

    /// Append one stencil and return its index.
    pub fn push(&mut self, vars: &[usize]) -> usize {
        if self.offsets.is_empty() {
            self.offsets.push(0);
        }
        self.vars.extend_from_slice(vars);
        self.offsets.push(self.vars.len());
        self.offsets.len() - 2
    }

    /// Number of stencils.
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Stencil `a`.
    #[inline]
    pub fn get(&self, a: usize) -> &[usize] {
        &self.vars[self.offsets[a]..self.offsets[a + 1]]
    }

    /// Longest stencil.
    pub fn max_len(&self) -> usize {
        self.offsets.windows(2).map(|w| w[1] - w[0]).max().unwrap_or(0)
    }
}

impl<const N: usize> FromIterator<[usize; N]> for Stencils {
    fn from_iter<I: IntoIterator<Item = [usize; N]>>(iter: I) -> Self {
        let mut s = Stencils::new();
        for st in iter {
            s.push(&st);
        }
        s
    }
}

impl ConstraintSet for Box<dyn ConstraintSet> {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn len(&self) -> usize {
        (**self).len()
    }
    fn stencil(&self, a: usize) -> &[usize] {
        (**self).stencil(a)
    }
    fn max_stencil(&self) -> usize {
        (**self).max_stencil()
    }
    fn evaluate(&self, a: usize, q: &[f64], out: &mut Local<'_>) -> Result<(), LocalError> {
        (**self).evaluate(a, q, out)
    }
}

/// Why one constraint of a block failed.
#[derive(Debug, Clone, PartialEq)]
pub enum BlockError {
    /// The set reported an error.
    Local(LocalError),
    /// The set returned NaN or infinity in its `what` ("value", "gradient", "Hessian"), at
    /// stencil slot `slot` where the entry has one.
    NonFinite { what: &'static str, value: f64, slot: Option<usize> },
}

/// Evaluation of a run of constraints in one monomorphised loop.
///
/// Implemented for every [`ConstraintSet`]; the [`System`](crate::System) stores its sets as
/// `dyn BatchEvaluate`, so it makes one virtual call per block of constraints, not per constraint.
pub trait BatchEvaluate: ConstraintSet {
    /// Evaluate constraints `a0..a0 + values.len()`, reading global variable values `vars`, writing
    /// values, and local gradients and Hessians back to back (each stencil's n and n*n entries).
    /// On failure returns the index of the failing constraint.
    fn evaluate_block(
        &self,
        a0: usize,
        vars: &[f64],
        order: Order,
        values: &mut [f64],
        gradients: &mut [f64],
        hessians: &mut [f64],
    ) -> Result<(), (usize, BlockError)>;
}

impl<T: ConstraintSet> BatchEvaluate for T {
    fn evaluate_block(
        &self,
        a0: usize,
        vars: &[f64],
        order: Order,
        values: &mut [f64],
        mut gradients: &mut [f64],
        mut hessians: &mut [f64],
    ) -> Result<(), (usize, BlockError)> {
        let mut q = Vec::with_capacity(16);
        for (i, value) in values.iter_mut().enumerate() {
            let a = a0 + i;
            let st = self.stencil(a);
            let n = st.len();
            q.clear();
            q.extend(st.iter().map(|&v| vars[v]));
            let ng = if order >= Order::Gradient { n } else { 0 };
            let nh = if order >= Order::Hessian { n * n } else { 0 };
            let (g, g_rest) = core::mem::take(&mut gradients).split_at_mut(ng);
            let (h, h_rest) = core::mem::take(&mut hessians).split_at_mut(nh);
            gradients = g_rest;
            hessians = h_rest;
            // Local::new promises zeroed buffers; the caller's may hold an earlier evaluation.
            g.fill(0.0);
            h.fill(0.0);
            let mut local = Local::new(order, g, h);
            self.evaluate(a, &q, &mut local).map_err(|e| (a, BlockError::Local(e)))?;
            let f = local.value;
            if !f.is_finite() {
                return Err((a, BlockError::NonFinite { what: "value", value: f, slot: None }));
            }
            if let Some((k, &value)) =
                local.gradient.iter().enumerate().find(|(_, x)| !x.is_finite())
            {
                return Err((a, BlockError::NonFinite { what: "gradient", value, slot: Some(k) }));
            }
            if let Some((k, &value)) =
                local.hessian.iter().enumerate().find(|(_, x)| !x.is_finite())
            {
                return Err((
                    a,
                    BlockError::NonFinite { what: "Hessian", value, slot: Some(k / n) },
                ));
            }
            *value = f;
        }
        Ok(())
    }
}
