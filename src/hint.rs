//! CPU hints shared by the readers and the geometry.

/// Asks the CPU to bring the cache line at `p` into L1 (a hint only).
#[inline(always)]
pub(crate) fn prefetch(p: *const u8) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: `_mm_prefetch` is a hint that never faults and never reads into
    // the program, whatever the address (the caller's pointer may lie past
    // the end of the mapping); SSE is part of the x86_64 baseline.
    unsafe {
        core::arch::x86_64::_mm_prefetch::<{ core::arch::x86_64::_MM_HINT_T0 }>(p.cast::<i8>())
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}
