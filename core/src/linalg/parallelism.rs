//! Results that do not depend on the number of threads.
//!
//! faer's dense kernels split their work by the parallelism they are given: with `Par::Rayon(n)`
//! a reduction is cut into n parts, and the parts are summed in an order set by n. With the
//! default n (the pool's thread count) a result therefore changes in its last bits with
//! `RAYON_NUM_THREADS`, and a basis chosen inside a degenerate eigenspace can change entirely.
//! With n fixed, the cut and so every bit of every result are the same on any pool: rayon runs
//! the n parts on however many threads it has.
//!
//! The crate's own parallel loops need nothing of the kind: each writes disjoint entries, each
//! entry summed in one fixed order (see [`crate::system::assembly`]).

use faer::Par;

/// Parts every parallel dense kernel is cut into.
pub const TASKS: usize = 8;

/// The fixed parallelism: `TASKS` parts, run on rayon's pool.
pub fn deterministic() -> Par {
    Par::rayon(TASKS)
}

/// Make faer's global parallelism [`deterministic`], so that every dense kernel gives the same
/// bits for any number of threads. The `rigidity` command calls this at start; a program using
/// the library calls it once before its first analysis for the same guarantee.
pub fn use_deterministic_parallelism() {
    faer::set_global_parallelism(deterministic());
}
