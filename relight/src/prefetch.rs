//! A cache hint for loops whose next addresses are known but which no hardware prefetcher predicts (the area
//! sampler's prefix lookups, a run's worth of columns apart in tables of tens of MB). This module holds the
//! library's only `unsafe`.

/// Asks the CPU to bring the cache line holding `*at` towards its L1 cache. A hint with no effect on memory or
/// results: it neither reads the value nor faults, whatever the address (here always a live reference). A no-op
/// off x86-64.
#[inline(always)]
pub(crate) fn prefetch<T>(at: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: `_mm_prefetch` needs SSE, which every x86-64 CPU has (it is in the target's baseline); a prefetch
    // reads nothing architecturally and cannot fault, and the pointer comes from a reference.
    #[allow(unsafe_code)]
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
            std::ptr::from_ref(at).cast::<i8>(),
        );
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = at;
}
