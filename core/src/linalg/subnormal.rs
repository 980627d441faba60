//! Flushing subnormal numbers to zero, for the sparse factorisations of nearly singular matrices.
//!
//! A Cholesky or LDL^T factorisation of A - sigma I with sigma just below an eigenvalue of A (the
//! checks that no eigenvalue was missed, the shift search of an indefinite prestress matrix, a
//! Newton step damped by 1e-11 of the Hessian's scale) produces entries below 2.2e-308 in its
//! updates. The processor handles such subnormal numbers in microcode, tens of times slower than
//! normal ones. On a 10^6-vertex network's prestress matrix the factorisation of P - sigma I just
//! below its lowest eigenvalue is 3x faster without subnormals, and the whole search for P's
//! lowest eigenvalue 1.9x (docs/benchmarks.md).
//!
//! [`flush_subnormals_to_zero`] sets the processor's flush-to-zero and denormals-are-zero modes
//! (the FTZ and DAZ bits of MXCSR on x86-64; nothing elsewhere) on the calling thread and on every
//! thread of rayon's current pool, where the factorisations run. A result or operand below
//! 2.2e-308 then counts as zero: nothing this crate computes is near that scale (energies,
//! forces and eigenvalues are compared at 1e-20 and above), so only the time changes. The
//! `rigidity` binary calls it first thing; a program using the library calls it once to have
//! the same speed.

/// Set flush-to-zero and denormals-are-zero on this thread and on every thread of rayon's
/// current pool (see the module docs). Returns whether the modes are supported (x86-64).
pub fn flush_subnormals_to_zero() -> bool {
    let supported = set_on_this_thread();
    rayon::broadcast(|_| {
        set_on_this_thread();
    });
    supported
}

/// Whether subnormal results are flushed to zero on this thread.
pub fn subnormals_flushed() -> bool {
    let tiny = std::hint::black_box(f64::MIN_POSITIVE);
    std::hint::black_box(tiny * 0.5) == 0.0
}

#[cfg(target_arch = "x86_64")]
fn set_on_this_thread() -> bool {
    /// MXCSR bit 15, flush to zero (subnormal results), and bit 6, denormals are zero (operands).
    const FTZ_DAZ: u32 = 0x8040;
    let mut csr: u32 = 0;
    // SAFETY: stmxcsr and ldmxcsr read and write the SSE control register of this thread, through
    // a pointer to a local u32; changing the rounding of subnormals is the only effect.
    unsafe {
        std::arch::asm!("stmxcsr [{}]", in(reg) &mut csr, options(nostack, preserves_flags));
        csr |= FTZ_DAZ;
        std::arch::asm!("ldmxcsr [{}]", in(reg) &csr, options(nostack, preserves_flags));
    }
    true
}

#[cfg(not(target_arch = "x86_64"))]
fn set_on_this_thread() -> bool {
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subnormal_products_become_zero_on_every_pool_thread() {
        // Runs on its own test thread; the pool's threads keep the mode, which changes nothing
        // else this crate's tests compute.
        if !flush_subnormals_to_zero() {
            return;
        }
        assert!(subnormals_flushed());
        let flushed = rayon::broadcast(|_| subnormals_flushed());
        assert!(flushed.iter().all(|&f| f), "{flushed:?}");
    }
}
