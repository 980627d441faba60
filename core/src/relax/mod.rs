//! Energy minimisation: FIRE ([`fire`]) far from a minimum, Newton's method with the exact
//! Hessian ([`newton`]) near it, both state machines whose caller owns the loop; the schedule
//! that runs them on one system ([`schedule`]), and the schedule for a model whose topology
//! changes as it relaxes, through the hook a model implements ([`topology`]).

pub mod fire;
pub mod newton;
pub mod schedule;
pub mod topology;
