//! A global allocator that backs large allocations with transparent huge pages.
//!
//! A 10^6-vertex analysis allocates a few dozen blocks of 0.1-2 GB (the Krylov bases, the
//! factors' values, the assembled matrices) and many temporaries of 16-64 MB. glibc serves
//! every block above 32 MiB with a fresh mapping and returns it to the kernel when it is freed,
//! so with the kernel's 4 KiB pages each such block costs one page fault per 4 KiB the first
//! time it is written. Linux's transparent huge pages (2 MiB) cut that 512-fold, but where the
//! kernel is set to `madvise` (a common default) a process gets them only for memory it has
//! asked for with `madvise(MADV_HUGEPAGE)`.
//!
//! [`HugePages`] passes every allocation to the system allocator unchanged. The whole 2 MiB pages
//! inside a block of at least [`HUGE_FROM`] bytes are then advised `MADV_HUGEPAGE`; the advice is
//! a hint, and a kernel that has huge pages off (or a platform other than Linux) ignores it. The
//! bytes a program sees are the same either way: only how they are mapped changes.
//!
//! The `rigidity` binary installs it:
//!
//! ```ignore
//! #[global_allocator]
//! static ALLOCATOR: rigidity_models::huge_pages::HugePages = rigidity_models::huge_pages::HugePages;
//! ```

use std::alloc::{GlobalAlloc, Layout, System};

/// The size of a huge page on x86-64 and most aarch64 kernels: 2 MiB.
pub const HUGE_PAGE: usize = 2 << 20;

/// Allocations of at least this many bytes (32 MiB, glibc's largest threshold for serving a
/// block from its own mapping) are advised. Smaller blocks come from the heap, where freed
/// memory is reused without new page faults.
pub const HUGE_FROM: usize = 32 << 20;

/// The global allocator described in the module docs.
#[derive(Debug, Clone, Copy, Default)]
pub struct HugePages;

#[cfg(target_os = "linux")]
fn advise(ptr: *mut u8, size: usize) {
    const MADV_HUGEPAGE: std::ffi::c_int = 14;
    unsafe extern "C" {
        fn madvise(
            addr: *mut std::ffi::c_void,
            len: usize,
            advice: std::ffi::c_int,
        ) -> std::ffi::c_int;
    }
    // The whole huge pages inside [ptr, ptr + size). The result is ignored: a refused hint leaves
    // ordinary pages, which are correct too.
    let start = (ptr as usize).div_ceil(HUGE_PAGE) * HUGE_PAGE;
    let end = (ptr as usize + size) / HUGE_PAGE * HUGE_PAGE;
    if end > start {
        // SAFETY: the range lies inside a block just allocated for us; MADV_HUGEPAGE changes how
        // the range is backed, never its contents.
        unsafe {
            madvise(start as *mut std::ffi::c_void, end - start, MADV_HUGEPAGE);
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn advise(_ptr: *mut u8, _size: usize) {}

// SAFETY: every call is passed to `System` unchanged; the advice only changes how pages of a
// block System handed out are backed.
unsafe impl GlobalAlloc for HugePages {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's layout, as GlobalAlloc::alloc's contract gives it.
        let ptr = unsafe { System.alloc(layout) };
        if !ptr.is_null() && layout.size() >= HUGE_FROM {
            advise(ptr, layout.size());
        }
        ptr
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as `alloc`. A fresh mapping is zero without being touched, and the advice
        // applies to the pages the first writes fault in.
        let ptr = unsafe { System.alloc_zeroed(layout) };
        if !ptr.is_null() && layout.size() >= HUGE_FROM {
            advise(ptr, layout.size());
        }
        ptr
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from System with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: as GlobalAlloc::realloc's contract gives it. A large block grows by moving its
        // mapping (mremap), which keeps the advice; the new tail is advised too.
        let new = unsafe { System.realloc(ptr, layout, new_size) };
        if !new.is_null() && new_size >= HUGE_FROM {
            advise(new, new_size);
        }
        new
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_keep_their_contents_across_the_huge_threshold() {
        // Grow a block from below the threshold to above it and back down, through realloc.
        let a = HugePages;
        let small = Layout::from_size_align(4096, 8).unwrap();
        unsafe {
            let p = a.alloc(small);
            assert!(!p.is_null());
            for i in 0..4096 {
                *p.add(i) = (i % 251) as u8;
            }
            let big = a.realloc(p, small, HUGE_FROM + 12345);
            assert!(!big.is_null());
            for i in 0..4096 {
                assert_eq!(*big.add(i), (i % 251) as u8, "byte {i} after growing");
            }
            *big.add(HUGE_FROM + 12344) = 7;
            let back = a.realloc(big, Layout::from_size_align(HUGE_FROM + 12345, 8).unwrap(), 1000);
            assert!(!back.is_null());
            for i in 0..1000 {
                assert_eq!(*back.add(i), (i % 251) as u8, "byte {i} after shrinking");
            }
            a.dealloc(back, Layout::from_size_align(1000, 8).unwrap());
            let z = a.alloc_zeroed(Layout::from_size_align(HUGE_FROM, 64).unwrap());
            assert!(!z.is_null());
            assert!(
                (0..HUGE_FROM).step_by(4093).all(|i| *z.add(i) == 0),
                "a zeroed large block is zero"
            );
            a.dealloc(z, Layout::from_size_align(HUGE_FROM, 64).unwrap());
        }
    }
}
