//! Energy minimisation: FIRE ([`fire`]) far from a minimum, Newton's method with the exact
//! Hessian ([`newton`]) near it. Both are state machines whose caller owns the loop, so a model
//! can check its own validity (a vertex model's T1 transitions) between steps.

pub mod fire;
pub mod newton;
