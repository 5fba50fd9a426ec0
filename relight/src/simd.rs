//! Run-time choice of the wide build of the library's own hot loops (a frame's area sampling): the library's one
//! use of `unsafe`.
//!
//! A loop is written once, as an `#[inline(always)]` body that the compiler vectorises; [`run`] runs it either
//! as compiled for the build's target (SSE2 on the default x86-64 target: 2 f64 lanes) or, on an x86-64 CPU that
//! has them, compiled again with AVX2 and FMA enabled (4 f64 lanes): the same source with the same operations in
//! the same order. Rust never fuses a multiply and an add or reassociates on its own, so both give the same bits
//! (tested where each loop is).
//!
//! Safety invariant: [`Isa::Avx2Fma`] is only made by [`Isa::resolve`], after `is_x86_feature_detected!` found
//! AVX2 and FMA on the running CPU, so calling the `#[target_feature(enable = "avx2,fma")]` function
//! [`with_avx2_fma`] is then sound. On other architectures the variant does not exist.

use crate::Simd;

/// An instruction set known to be available on the running CPU.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Isa {
    /// The target's baseline.
    Baseline,
    /// AVX2 and FMA, both detected on the running CPU.
    #[cfg(target_arch = "x86_64")]
    Avx2Fma,
}

impl Isa {
    /// The widest set `simd` allows that the running CPU has (the detection is cached by the standard library).
    pub(crate) fn resolve(simd: Simd) -> Isa {
        #[cfg(target_arch = "x86_64")]
        if simd == Simd::Best
            && std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
        {
            return Isa::Avx2Fma;
        }
        let _ = simd;
        Isa::Baseline
    }
}

/// Runs `body` compiled for `isa`.
///
/// `body` must be an `#[inline(always)]` closure whose callees are `#[inline(always)]` too, so that it is compiled
/// inside [`with_avx2_fma`] with that function's target features (otherwise it still runs correctly, only
/// compiled for the baseline).
#[inline(always)]
pub(crate) fn run<R>(isa: Isa, body: impl FnOnce() -> R) -> R {
    match isa {
        Isa::Baseline => body(),
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `Isa::Avx2Fma` is only made by `Isa::resolve`, after detecting AVX2 and FMA on this CPU (the
        // module's invariant), which is all `with_avx2_fma`'s target features require.
        #[allow(unsafe_code)]
        Isa::Avx2Fma => unsafe { with_avx2_fma(body) },
    }
}

/// `body()`, compiled with AVX2 and FMA enabled.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn with_avx2_fma<R>(body: impl FnOnce() -> R) -> R {
    body()
}
