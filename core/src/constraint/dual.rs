//! The num-dual back-end: constraints written once, generically over the number type, and
//! differentiated exactly with dual numbers.
//!
//! Value in f64, gradient with first-order vector duals (`DualSVec64<N>`), Hessian with
//! second-order vector duals (`Dual2SVec64<N>`): fixed sizes, so nothing is allocated per
//! evaluation and every dual is `Copy` ([`FnSet`]). Where the stencils differ in length (cells
//! with different numbers of corners), [`DynFnSet`] takes one closure over dynamic-size duals
//! (`Dual2DVec64`), sized per constraint.

use nalgebra::{Const, Dyn, U1};
use num_dual::{Derivative, Dual2DVec64, Dual2SVec64, DualNum, DualSVec64};

use crate::constraint::{ConstraintSet, Local};
use crate::error::LocalError;

/// The number types a generic constraint is evaluated with: f64 and num-dual's duals over f64.
pub trait Scalar: DualNum<Primitive = f64> + Copy {}
impl<T: DualNum<Primitive = f64> + Copy> Scalar for T {}

/// A family of constraints of stencil size `N`, written once for any [`Scalar`].
///
/// ```
/// use rigidity_core::constraint::dual::{DualConstraint, DualSet, Scalar};
/// /// f = |x_j - x_i| - l0 for bars in the plane.
/// struct Bars { stencils: Vec<[usize; 4]>, l0: f64 }
/// impl DualConstraint<4> for Bars {
///     fn name(&self) -> &str { "bar" }
///     fn len(&self) -> usize { self.stencils.len() }
///     fn stencil(&self, a: usize) -> &[usize; 4] { &self.stencils[a] }
///     fn value<D: Scalar>(&self, _a: usize, q: [D; 4]) -> D {
///         let (dx, dy) = (q[2] - q[0], q[3] - q[1]);
///         (dx * dx + dy * dy).sqrt() - self.l0
///     }
/// }
/// let set = DualSet::new(Bars { stencils: vec![[0, 1, 2, 3]], l0: 1.0 });
/// # let _ = set;
/// ```
pub trait DualConstraint<const N: usize>: Send + Sync {
    /// A name for messages.
    fn name(&self) -> &str;
    /// Number of constraints.
    fn len(&self) -> usize;
    /// Whether there are none.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Global variables read by constraint `a`.
    fn stencil(&self, a: usize) -> &[usize; N];
    /// f_a at local values `q`.
    fn value<D: Scalar>(&self, a: usize, q: [D; N]) -> D;
}

/// Adapts a [`DualConstraint`] to the [`ConstraintSet`] the system consumes.
#[derive(Debug, Clone)]
pub struct DualSet<C, const N: usize>(pub C);

impl<C: DualConstraint<N>, const N: usize> DualSet<C, N> {
    /// Wrap a generic constraint family.
    pub fn new(c: C) -> Self {
        Self(c)
    }
}

#[inline]
fn lift<const N: usize>(q: &[f64]) -> Result<[f64; N], LocalError> {
    q.try_into().map_err(|_| {
        LocalError::singular(None, format!("stencil has {} values, expected {N}", q.len()))
    })
}

/// Write a second-order dual's value, gradient and Hessian into `out`.
#[inline]
pub fn write_dual2<const N: usize>(r: &Dual2SVec64<N>, out: &mut Local<'_>) {
    out.value = r.re;
    if out.wants_gradient() {
        let g = r.v1.unwrap_generic(U1, Const::<N>);
        out.gradient.copy_from_slice(g.as_slice());
    }
    if out.wants_hessian() {
        let h = r.v2.unwrap_generic(Const::<N>, Const::<N>);
        // nalgebra is column-major; the Hessian is symmetric, so either order is the same.
        out.hessian.copy_from_slice(h.as_slice());
    }
}

/// Second-order duals seeded with the unit directions: variable k carries e_k.
#[inline]
pub fn seed_dual2<const N: usize>(q: [f64; N]) -> [Dual2SVec64<N>; N] {
    core::array::from_fn(|k| {
        Dual2SVec64::new(
            q[k],
            Derivative::derivative_generic(U1, Const::<N>, k),
            Derivative::none(),
        )
    })
}

impl<C: DualConstraint<N>, const N: usize> ConstraintSet for DualSet<C, N> {
    fn name(&self) -> &str {
        self.0.name()
    }
    fn len(&self) -> usize {
        self.0.len()
    }
    fn stencil(&self, a: usize) -> &[usize] {
        self.0.stencil(a)
    }
    fn max_stencil(&self) -> usize {
        N
    }
    fn evaluate(&self, a: usize, q: &[f64], out: &mut Local<'_>) -> Result<(), LocalError> {
        let q: [f64; N] = lift(q)?;
        if out.wants_hessian() {
            let r = self.0.value(a, seed_dual2(q));
            write_dual2(&r, out);
        } else if out.wants_gradient() {
            let x: [DualSVec64<N>; N] = core::array::from_fn(|k| {
                DualSVec64::new(q[k], Derivative::derivative_generic(Const::<N>, U1, k))
            });
            let r = self.0.value(a, x);
            out.value = r.re;
            let g = r.eps.unwrap_generic(Const::<N>, U1);
            out.gradient.copy_from_slice(g.as_slice());
        } else {
            out.value = self.0.value(a, q);
        }
        Ok(())
    }
}

/// A constraint family from a closure over second-order duals: the shortest way to a new model.
///
/// The closure receives the constraint's index and its stencil values as `Dual2SVec64<N>` and
/// returns f_a; write it with the [`DualNum`] methods (`sqrt`, `exp`, `atan2`, ...) and f64
/// constants. Value, gradient and Hessian all come from one evaluation.
///
/// ```
/// use rigidity_core::constraint::dual::FnSet;
/// use num_dual::DualNum;
/// // f = (x1 - x0) - 1 on a line of three points, two bars.
/// let bars = FnSet::new("bar", vec![[0, 1], [1, 2]], |_a, [x0, x1]| (x1 - x0) - 1.0);
/// # let _ = bars;
/// ```
pub struct FnSet<F, const N: usize> {
    name: String,
    stencils: Vec<[usize; N]>,
    f: F,
}

impl<F, const N: usize> FnSet<F, N>
where
    F: Fn(usize, [Dual2SVec64<N>; N]) -> Dual2SVec64<N> + Send + Sync,
{
    /// Constraints `a = 0..stencils.len()`, constraint `a` reading `stencils[a]`.
    pub fn new(name: impl Into<String>, stencils: Vec<[usize; N]>, f: F) -> Self {
        Self { name: name.into(), stencils, f }
    }

    /// Constraints over points: constraint `a` reads the coordinates of the points `points[a]`
    /// in order, point p's being the variables `point_dim p .. point_dim (p + 1)` (the
    /// system's layout). An error unless `point_dim` times P is the closure's N.
    pub fn over_points<const P: usize>(
        name: impl Into<String>,
        point_dim: usize,
        points: Vec<[usize; P]>,
        f: F,
    ) -> crate::error::Result<Self> {
        let name = name.into();
        if point_dim * P != N {
            return Err(crate::error::RigidityError::Invalid(format!(
                "constraint family `{name}`: {P} points of {point_dim} coordinates are {} values, and the closure reads {N}",
                point_dim * P
            )));
        }
        let stencils = points
            .iter()
            .map(|ps| std::array::from_fn(|k| point_dim * ps[k / point_dim] + k % point_dim))
            .collect();
        Ok(Self { name, stencils, f })
    }
}

impl<F, const N: usize> ConstraintSet for FnSet<F, N>
where
    F: Fn(usize, [Dual2SVec64<N>; N]) -> Dual2SVec64<N> + Send + Sync,
{
    fn name(&self) -> &str {
        &self.name
    }
    fn len(&self) -> usize {
        self.stencils.len()
    }
    fn stencil(&self, a: usize) -> &[usize] {
        &self.stencils[a]
    }
    fn max_stencil(&self) -> usize {
        N
    }
    fn evaluate(&self, a: usize, q: &[f64], out: &mut Local<'_>) -> Result<(), LocalError> {
        let r = (self.f)(a, seed_dual2(lift(q)?));
        write_dual2(&r, out);
        Ok(())
    }
}

/// A constraint family from a closure over dynamic-size second-order duals: each constraint's
/// stencil has its own length, as cells with different numbers of corners need (one family,
/// where [`FnSet`] needs one per stencil size).
///
/// The closure receives the constraint's index and its stencil values as [`Dual2DVec64`] (the
/// derivatives sized to that stencil) and returns f_a. The duals are heap vectors, not `Copy`:
/// combine them by reference (`&a * &b`) or `clone()`. Each evaluation allocates; [`FnSet`] is
/// the faster choice where the stencils have one size.
///
/// ```
/// use rigidity_core::constraint::dual::DynFnSet;
/// use num_dual::Dual2DVec64;
/// // f = A - 1, the shoelace area of a polygon of any number of corners (x0, y0, x1, y1, ...).
/// let area = |_a: usize, q: &[Dual2DVec64]| {
///     let n = q.len() / 2;
///     let mut twice = Dual2DVec64::from_re(0.0);
///     for k in 0..n {
///         let (i, j) = (2 * k, 2 * ((k + 1) % n));
///         twice = twice + &q[i] * &q[j + 1] - &q[j] * &q[i + 1];
///     }
///     twice * 0.5 - 1.0
/// };
/// let cells = DynFnSet::new("area", vec![vec![0, 1, 2, 3, 4, 5], vec![2, 3, 6, 7, 8, 9, 4, 5]], area);
/// # let _ = cells;
/// ```
pub struct DynFnSet<F> {
    name: String,
    /// Every stencil, flat; constraint `a` reads `vars[offsets[a]..offsets[a + 1]]`.
    vars: Vec<usize>,
    offsets: Vec<usize>,
    max: usize,
    f: F,
}

impl<F> DynFnSet<F>
where
    F: Fn(usize, &[Dual2DVec64]) -> Dual2DVec64 + Send + Sync,
{
    /// Constraints over points: constraint `a` reads the coordinates of the points `points[a]`
    /// in order (a cell's corners), point p's being the variables `point_dim p .. point_dim (p +
    /// 1)`.
    pub fn over_points(
        name: impl Into<String>,
        point_dim: usize,
        points: Vec<Vec<usize>>,
        f: F,
    ) -> Self {
        let stencils = points
            .iter()
            .map(|ps| {
                ps.iter().flat_map(|&p| (0..point_dim).map(move |c| point_dim * p + c)).collect()
            })
            .collect();
        Self::new(name, stencils, f)
    }

    /// Constraints `a = 0..stencils.len()`, constraint `a` reading `stencils[a]`.
    pub fn new(name: impl Into<String>, stencils: Vec<Vec<usize>>, f: F) -> Self {
        let mut offsets = vec![0];
        let mut vars = Vec::new();
        for s in &stencils {
            vars.extend_from_slice(s);
            offsets.push(vars.len());
        }
        let max = stencils.iter().map(Vec::len).max().unwrap_or(0);
        Self { name: name.into(), vars, offsets, max, f }
    }
}

impl<F> ConstraintSet for DynFnSet<F>
where
    F: Fn(usize, &[Dual2DVec64]) -> Dual2DVec64 + Send + Sync,
{
    fn name(&self) -> &str {
        &self.name
    }
    fn len(&self) -> usize {
        self.offsets.len() - 1
    }
    fn stencil(&self, a: usize) -> &[usize] {
        &self.vars[self.offsets[a]..self.offsets[a + 1]]
    }
    fn max_stencil(&self) -> usize {
        self.max
    }
    fn evaluate(&self, a: usize, q: &[f64], out: &mut Local<'_>) -> Result<(), LocalError> {
        let n = q.len();
        let x: Vec<Dual2DVec64> =
            q.iter().enumerate().map(|(k, &v)| Dual2DVec64::from_re(v).derivative(n, k)).collect();
        let r = (self.f)(a, &x);
        out.value = r.re;
        if out.wants_gradient() {
            let g = r.v1.unwrap_generic(U1, Dyn(n));
            out.gradient.copy_from_slice(g.as_slice());
        }
        if out.wants_hessian() {
            // Column-major; the Hessian is symmetric, so either order is the same.
            let h = r.v2.unwrap_generic(Dyn(n), Dyn(n));
            out.hessian.copy_from_slice(h.as_slice());
        }
        Ok(())
    }
}
