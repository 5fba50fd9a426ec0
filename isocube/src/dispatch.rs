//! Run-time choice of the batch kernels: the one place where the crate uses `unsafe`.
//!
//! The batch loops ([`Isocube::texels`](crate::Isocube::texels), [`Isocube::texels_f64`](crate::Isocube::texels_f64),
//! [`Isocube::texel_centers`](crate::Isocube::texel_centers)) are written once, as branch-free chunk loops that the
//! compiler vectorises. [`dispatch`] runs such a loop either as compiled for the build's target (SSE2 only on the
//! default x86-64 target: 2 f64 or 4 f32 lanes) or, on an x86-64 CPU that has them, compiled again with AVX2 and FMA
//! enabled (4 f64 or 8 f32 lanes), the same source with the same operations in the same order: Rust never fuses a
//! multiply and an add on its own, so both give the same bits.
//!
//! Safety invariant: a [`Kernel`] whose `wide` flag is set is only ever made by [`Kernel::avx2_fma`], after
//! `is_x86_feature_detected!` has found both AVX2 and FMA on the running CPU, so calling the
//! `#[target_feature(enable = "avx2,fma")]` function [`with_avx2_fma`] is then sound.
//! On other architectures the flag cannot be set at all.

/// Which compiled form of the batch loops to run: the portable one, or (on x86-64 CPUs with AVX2 and FMA) the wide one.
///
/// The batch lookups without a kernel argument ([`Isocube::texels`](crate::Isocube::texels),
/// [`Isocube::texels_f64`](crate::Isocube::texels_f64), [`Isocube::texel_centers`](crate::Isocube::texel_centers)) use
/// [`Kernel::best`]. Both kernels give bit-identical results; choosing one is for benchmarks and tests.
/// A `Kernel` for the wide form can only be obtained on a CPU that supports it.
///
/// # Examples
///
/// ```
/// use isocube::Kernel;
/// let best = Kernel::best();
/// assert!(best == Kernel::portable() || Some(best) == Kernel::avx2_fma());
/// println!("batch lookups use the {} kernel", best.name());
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Kernel {
    /// Set only by [`Kernel::avx2_fma`], after detecting AVX2 and FMA (the module's safety invariant).
    wide: bool,
}

impl Kernel {
    /// The loops as compiled for the build's target (SSE2 on the default x86-64 target); runs on any CPU the
    /// binary runs on.
    #[inline]
    pub const fn portable() -> Kernel {
        Kernel { wide: false }
    }

    /// The loops compiled with AVX2 and FMA enabled, if the running CPU is an x86-64 with both; `None` otherwise.
    #[inline]
    pub fn avx2_fma() -> Option<Kernel> {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            return Some(Kernel { wide: true });
        }
        None
    }

    /// The widest kernel the running CPU supports: [`Kernel::avx2_fma`] if available, else [`Kernel::portable`].
    ///
    /// The detection is cached by the standard library, so calling this per batch costs a few loads.
    #[inline]
    pub fn best() -> Kernel {
        Kernel::avx2_fma().unwrap_or(Kernel::portable())
    }

    /// A short name for reports: `"portable"` or `"avx2+fma"`.
    #[inline]
    pub fn name(self) -> &'static str {
        if self.wide { "avx2+fma" } else { "portable" }
    }
}

impl Default for Kernel {
    /// [`Kernel::best`].
    fn default() -> Kernel {
        Kernel::best()
    }
}

/// Runs `body` compiled for `kernel`; its argument says whether that is the wide kernel (a constant after inlining,
/// for loops that are best written differently for 2 and for 4 lanes).
///
/// `body` must be an `#[inline(always)]` closure whose callees are `#[inline(always)]` too, so that it is compiled
/// inside [`with_avx2_fma`] with that function's target features (otherwise it would still run correctly, only
/// compiled for the baseline target).
#[inline(always)]
pub(crate) fn dispatch<R>(kernel: Kernel, body: impl FnOnce(bool) -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if kernel.wide {
        // SAFETY: `kernel.wide` is only set by `Kernel::avx2_fma`, after `is_x86_feature_detected!` found AVX2 and
        // FMA on this CPU (the module's invariant), which is all that `with_avx2_fma`'s target features require.
        #[allow(unsafe_code)]
        return unsafe { with_avx2_fma(body) };
    }
    let _ = kernel;
    body(false)
}

/// `body()`, compiled with AVX2 and FMA enabled (4 f64 or 8 f32 lanes for the vectorised chunk loops).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn with_avx2_fma<R>(body: impl FnOnce(bool) -> R) -> R {
    body(true)
}
