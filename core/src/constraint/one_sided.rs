//! One-sided constraints: f_+ = max(f, 0).
//!
//! Contact models count a constraint only while it is violated: a pair of soft disks interacts
//! while they overlap, h = 1 - rho / sigma > 0, and not at all once apart, so the energy is
//! E = sum_a Theta(f_a) f_a^2 / 2. [`OneSided`] wraps any [`ConstraintSet`] and returns f_+ with
//! its derivatives where f > 0, and exactly zero (value, gradient and Hessian) where f <= 0.
//! E stays continuously differentiable; its Hessian jumps where a contact opens or closes, which
//! is the physics of contacts and what a minimiser must live with.

use crate::constraint::{ConstraintSet, Local};
use crate::error::LocalError;

/// The one-sided version f_+ = max(f, 0) of every constraint of a set.
#[derive(Debug, Clone)]
pub struct OneSided<S> {
    inner: S,
}

impl<S: ConstraintSet> OneSided<S> {
    /// Wrap a set.
    pub fn new(inner: S) -> Self {
        Self { inner }
    }

    /// The wrapped set.
    pub fn inner(&self) -> &S {
        &self.inner
    }
}

impl<S: ConstraintSet> ConstraintSet for OneSided<S> {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn len(&self) -> usize {
        self.inner.len()
    }
    #[inline]
    fn stencil(&self, a: usize) -> &[usize] {
        self.inner.stencil(a)
    }
    fn max_stencil(&self) -> usize {
        self.inner.max_stencil()
    }
    fn one_sided(&self) -> bool {
        true
    }
    #[inline]
    fn evaluate(&self, a: usize, q: &[f64], out: &mut Local<'_>) -> Result<(), LocalError> {
        self.inner.evaluate(a, q, out)?;
        if out.value <= 0.0 {
            out.value = 0.0;
            out.gradient.fill(0.0);
            out.hessian.fill(0.0);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constraint::dual::FnSet;
    use crate::constraint::{LocalBuffers, Order};

    #[test]
    fn clips_below_zero_and_passes_above() {
        // f = x0 - x1 (a gap closing when x0 > x1).
        let set = OneSided::new(FnSet::new("gap", vec![[0, 1]], |_a, [x, y]| x - y));
        let mut buf = LocalBuffers::default();
        buf.evaluate(&set, 0, &[2.0, 0.5], Order::Hessian).unwrap();
        assert_eq!((buf.value, buf.gradient.as_slice()), (1.5, [1.0, -1.0].as_slice()));
        buf.evaluate(&set, 0, &[0.5, 2.0], Order::Hessian).unwrap();
        assert_eq!(buf.value, 0.0);
        assert!(buf.gradient.iter().chain(&buf.hessian).all(|&g| g == 0.0));
    }
}
