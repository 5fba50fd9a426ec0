//! The block kernels: one output block's weighted sum over the selected lightmaps, one kernel per stored encoding.
//! This is the workspace's only implementation of them; the renderer (`relight::Renderer`) calls them through
//! [`BlockSum`].
//!
//! They were chosen by `cargo bench -p relight --bench render_kernels`, which times them against a plain
//! per-block loop (decode-and-add straight into the output, the earlier reference kernel) on the same blocks;
//! `docs/results/render_kernels.md` has the measurements.
//!
//! An output block has three accumulators, each laid out for the loops that write it, so that every inner loop is
//! either contiguous (and vectorised by the compiler) or a scatter of whole SIMD registers:
//! - dense colour lightmaps add into `rgb`, interleaved like the stored values (`rgb[3p + c]`);
//! - dense grey lightmaps lit by colour light add into three `planes` (`planes[c · B + p]`);
//! - sparse lightmaps scatter into `sparse`, one RGBx quadruple per pixel (the fourth lane is scratch), indexed
//!   by the stored in-block index. The array is as long as the index type can reach (256 for u8 indices, 65536
//!   for u16), so the index bound is proven by the type and no check is paid per value, and a corrupt index can
//!   never write outside it.
//!
//! `finish_into` adds them up in that fixed order, so the result depends only on the file, the sorted terms and
//! the instruction set.
//!
//! # Instruction sets
//! The kernels are written once, as plain loops, and compiled three times: for the target's baseline (SSE2 on
//! x86-64) and, on x86-64, for AVX2 + FMA + F16C and for AVX-512F + AVX2 + FMA + F16C, chosen at run time
//! ([`Simd`], [`Isa::resolve`]). The AVX-512 build is the AVX2 build with 16-lane colour-frame strips and dense
//! f16 colour values (`frame_strip_avx512`, `dense_rgb_f16_avx512`) and its plain loops compiled for AVX-512F;
//! it does the same fused operations in the same order as the AVX2 build, so it gives the AVX2 build's bits
//! (tested). Every function of the
//! summing path is `#[inline(always)]`, so the whole path is compiled inside [`sum_terms_avx2`] with the wide
//! instructions, except the baseline's staged sparse scatters, which are `#[inline(never)]`. Every loop is element-wise (no reduction is split across lanes) and
//! does the same products and sums in the same order in both builds; the one difference is that the AVX2 build
//! fuses each product with the sum it feeds (`w · x + a` rounded once, [`HalfToF32::mul_add`], `vfmadd`), where
//! the baseline rounds the product and then the sum (Rust never contracts `a * b + c` by itself, and a software
//! `mul_add` would be slow there). So the two builds agree to the bound [`BlockSum::rounding_bound`] states, not
//! bit for bit; the tests check that bound on every encoding, on data with cancellation. Some AVX2 paths are
//! written with intrinsics, since the compiler does not find them by itself: the colour-frame strips and the
//! application of the frames (`frame_strip_avx2`, `frame_finish_avx2`: the strips' accumulators in registers, the
//! planes unpacked in the vector lanes, the interleaved frames in lanes), dense f16 colour values converted and
//! added without a staging pass (`dense_rgb_f16_avx2`), and sparse values of every encoding (f32, f16,
//! 8-bit; colour and grey) decoded, weighted and added per stored pixel in one 4-lane pass (`scatter_avx2`: a
//! colour pixel's three values as one vector load, convert and `vfmadd` into its RGBx accumulator entry, eight
//! pixels per bound check; grey values four per vector load, each broadcast from its lane; the baseline stages
//! them). This module holds the crate's only `unsafe`: the call of the AVX2 build, after the features were
//! detected, the intrinsics' loads and stores, and the cache hint [`prefetch_line`].

use half::f16;
use half::slice::HalfFloatSliceExt;

use super::planes::{STRIP, bytes_at, plane_ranges, plane_values, strip_bytes, strip_values};
use super::{BlockData, BlockView, ColourFrame, PixelIndex};

/// Values per dense chunk: a multiple of 3 (channels) and of 16 (f32 lanes of the widest SIMD register), so the
/// weight pattern `[w0, w1, w2, w0, …]` lines up with every chunk.
const LANES: usize = 48;

/// f16 values converted per step of the dense f16 kernels: a multiple of `LANES` that stays in L1.
const HALF_CHUNK: usize = 16 * LANES;

/// Colour-frame terms per batch of [`BlockAccumulator::frame_terms`] (a stack array).
const FRAME_BATCH: usize = 64;

/// One colour-frame term's plane j, for [`BlockAccumulator::frame_terms`].
#[derive(Clone, Copy)]
struct FrameTerm<'a> {
    /// weight · step for the three channels, each repeated over 8 lanes (so the AVX2 strip multiplies by
    /// memory operands instead of broadcasting the weights into registers).
    w: [[f32; 8]; 3],
    /// The plane's width: 4, 8, 12 or 16.
    width: u8,
    /// The plane's bytes ([`plane_bytes`](super::plane_bytes) long).
    plane: &'a [u8],
}

impl FrameTerm<'_> {
    const EMPTY: FrameTerm<'static> = FrameTerm { w: [[0.0; 8]; 3], width: 0, plane: &[] };
}

/// Stored pixels of a sparse block decoded per step.
const CHUNK: usize = 256;

/// Values of the staging array: three per pixel of a chunk, plus one pad value (and at least `HALF_CHUNK`).
const STAGING: usize = 3 * CHUNK + 4;
const _: () = assert!(STAGING >= HALF_CHUNK);

type Staging = [f32; STAGING];

/// Which instruction set a [`BlockSum`] runs its kernels with, chosen when it is made.
///
/// Both do the same products and sums in the same order; the AVX2 build fuses each product with its sum (one
/// rounding instead of two), so their results differ in the last bits, by at most the bound
/// [`BlockSum::rounding_bound`] states. Each is deterministic: the same blocks, weights and instruction set give
/// the same bits.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Simd {
    /// The widest set the running CPU has: on x86-64 CPUs with AVX2 + FMA + F16C (detected at run time), those,
    /// with AVX-512F too where the CPU has it (the same results: see [`BlockSum::rounding_bound`]); else the
    /// baseline. The default.
    #[default]
    Best,
    /// The target's baseline (SSE2 on x86-64) whatever the CPU has: for comparisons and tests.
    Baseline,
}

/// How a [`BlockSum`] asks for the stored blocks it is about to add, two terms before it adds them.
///
/// A call reads each term's block as a short stream of its own (6 KiB for 1,024 dense f16 RGB pixels), one term
/// after another, so the CPU's hardware prefetchers meet a new stream every few KiB and miss until they have
/// recognised it. The choice changes only timing, never results. Compared side by side on cold data, frame by
/// frame, by `cargo bench -p relight --bench render` (its prefetch table; docs/results/render.md).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Prefetch {
    /// A cache hint (x86-64: `prefetcht0`) for each 64-byte line of the first [`PREFETCH_HEAD_BYTES`] bytes of
    /// each stored slice of the block (values, and the index of a sparse block), which the hardware prefetchers
    /// then continue. Off x86-64, one load per such line. The default.
    #[default]
    Head,
    /// One load per 64-byte line of the whole block (the kernels' only way until 2026-12-18). On the AMD EPYC
    /// measured, dense frames took 1.22–1.38× as long as with [`Head`](Prefetch::Head) (likely because a load
    /// that misses cannot retire before its line arrives, and a burst of them stalls the sums behind it, while
    /// a hint retires without waiting).
    Whole,
    /// No request: the hardware prefetchers alone.
    Off,
}

/// The bytes of each stored slice that [`Prefetch::Head`] asks for: eight 64-byte lines.
pub const PREFETCH_HEAD_BYTES: usize = 512;

/// An instruction set that is known to be available: only [`Isa::resolve`] makes one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Isa {
    /// The target's baseline.
    Baseline,
    /// AVX2, FMA and F16C, all detected on the running CPU.
    #[cfg(target_arch = "x86_64")]
    Avx2,
    /// AVX-512F as well as AVX2, FMA and F16C, all detected on the running CPU.
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

impl Isa {
    /// The instruction set `simd` asks for, as far as the running CPU has it.
    fn resolve(simd: Simd) -> Isa {
        match simd {
            Simd::Baseline => Isa::Baseline,
            #[cfg(target_arch = "x86_64")]
            Simd::Best
                if std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
                    && std::arch::is_x86_feature_detected!("f16c") =>
            {
                if std::arch::is_x86_feature_detected!("avx512f") { Isa::Avx512 } else { Isa::Avx2 }
            }
            Simd::Best => Isa::Baseline,
        }
    }

    /// Every instruction set the running CPU has, the baseline first (for tests).
    #[cfg(test)]
    fn available() -> Vec<Isa> {
        let mut isas = vec![Isa::Baseline];
        #[cfg(target_arch = "x86_64")]
        match Isa::resolve(Simd::Best) {
            Isa::Avx512 => isas.extend([Isa::Avx2, Isa::Avx512]),
            Isa::Avx2 => isas.push(Isa::Avx2),
            Isa::Baseline => {}
        }
        isas
    }

    /// A short name: `"AVX-512F+AVX2+FMA+F16C"`, `"AVX2+FMA+F16C"` or `"baseline"`.
    fn name(self) -> &'static str {
        match self {
            Isa::Baseline => "baseline",
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => "AVX2+FMA+F16C",
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => "AVX-512F+AVX2+FMA+F16C",
        }
    }

    /// Sums one output block with this instruction set: see [`sum_terms`].
    fn sum_terms(
        self,
        acc: &mut BlockAccumulator,
        prefetch: Prefetch,
        views: &[BlockView<'_>],
        weights: &[[f32; 3]],
        channels: usize,
        out: &mut [f32],
    ) {
        match self {
            Isa::Baseline => sum_terms(Portable, acc, prefetch, views, weights, channels, out),
            #[cfg(target_arch = "x86_64")]
            #[allow(unsafe_code)]
            // SAFETY: `Isa::Avx2` is only made by `resolve`, after detecting AVX2, FMA and F16C on this CPU,
            // which is all `sum_terms_avx2` requires.
            Isa::Avx2 => unsafe { sum_terms_avx2(acc, prefetch, views, weights, channels, out) },
            #[cfg(target_arch = "x86_64")]
            #[allow(unsafe_code)]
            // SAFETY: `Isa::Avx512` is only made by `resolve`, after detecting AVX-512F, AVX2, FMA and F16C on
            // this CPU, which is all `sum_terms_avx512` requires.
            Isa::Avx512 => unsafe {
                sum_terms_avx512(acc, prefetch, views, weights, channels, out)
            },
        }
    }
}

/// The weighted sum of blocks of one pixel block over several lightmaps, with reusable accumulators: the
/// renderer's inner kernel.
///
/// For blocks `blocks[j]` of `pixels` pixels (all of one block of one lightmap set, so of one shape) and colour
/// weights `weights[j]`, [`sum_into`](BlockSum::sum_into) writes `out[3p + c] = Σ_j weights[j][c] · value_j(p, c')`
/// with `c' = c` for colour blocks and `c' = 0` for grey ones (grey lightmaps lit by colour light give colour).
/// The sum is a fixed sequence of f32 operations for given blocks, weights and instruction set: dense terms in
/// order, then grey, then sparse, each group in term order; so the bits do not depend on threads, and the two
/// instruction sets differ only by fused multiply-adds ([`rounding_bound`](BlockSum::rounding_bound)).
///
/// Colour-frame blocks ([`BlockData::FramePlanes`]) add into nine per-pixel accumulators (3 lighting channels × 3
/// planes), turned into RGB through the pixel's frame once per call; the blocks of one call must have the same
/// frames (those of one pixel block of one file, as `LmapReader::block` gives them).
///
/// Corrupt data never makes it panic or write outside its buffers: a sparse index beyond the block (the reader's
/// `verify_*` detects those) lands in scratch entries no output reads.
///
/// ```
/// use iai_io::{BlockData, BlockSum, BlockView, Simd};
///
/// let a = [1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0]; // 2 pixels, RGB
/// let b = [10.0f32, 20.0]; // 2 pixels, grey
/// let blocks = [
///     BlockView::new(2, 3, BlockData::DenseF32(&a)).unwrap(),
///     BlockView::new(2, 1, BlockData::DenseF32(&b)).unwrap(),
/// ];
/// let mut sum = BlockSum::new(256, Simd::Best);
/// let mut out = [0.0f32; 6];
/// sum.sum_into(&blocks[..1], &[[1.0, 0.5, 2.0]], &mut out);
/// assert_eq!(out, [1.0, 1.0, 6.0, 4.0, 2.5, 12.0]);
/// sum.sum_into(&blocks[1..], &[[0.5, 1.0, 0.0]], &mut out);
/// assert_eq!(out, [5.0, 10.0, 0.0, 10.0, 20.0, 0.0]);
/// ```
pub struct BlockSum {
    isa: Isa,
    prefetch: Prefetch,
    acc: BlockAccumulator,
}

impl std::fmt::Debug for BlockSum {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BlockSum")
            .field("isa", &self.isa)
            .field("prefetch", &self.prefetch)
            .field("block_pixels", &self.acc.block_pixels)
            .finish_non_exhaustive()
    }
}

impl BlockSum {
    /// Accumulators for blocks of at most `block_pixels` pixels (clamped to 1..=65536, the format's range), with
    /// the instruction set `simd` resolves to on this CPU. Its memory is 24 bytes per pixel plus 4 KiB (blocks of
    /// at most 256 pixels) or 1 MiB (larger ones), allocated zeroed.
    pub fn new(block_pixels: usize, simd: Simd) -> BlockSum {
        BlockSum {
            isa: Isa::resolve(simd),
            prefetch: Prefetch::default(),
            acc: BlockAccumulator::new(block_pixels.clamp(1, 65536)),
        }
    }

    /// The same accumulators, asking for the blocks ahead as `prefetch` says (timing only: the results are
    /// the same bits with every choice).
    pub fn with_prefetch(self, prefetch: Prefetch) -> BlockSum {
        BlockSum { prefetch, ..self }
    }

    /// How this sum asks for the blocks ahead.
    pub fn prefetch(&self) -> Prefetch {
        self.prefetch
    }

    /// Accumulators as [`new`](BlockSum::new) makes them, with a given available instruction set (for tests).
    #[cfg(test)]
    fn with_isa(block_pixels: usize, isa: Isa) -> BlockSum {
        BlockSum { isa, ..BlockSum::new(block_pixels, Simd::Baseline) }
    }

    /// The instruction set the kernels run with: `"AVX-512F+AVX2+FMA+F16C"`, `"AVX2+FMA+F16C"` or `"baseline"`.
    pub fn instruction_set(&self) -> &'static str {
        self.isa.name()
    }

    /// γ_{n+5} = (n + 5)·ε / (1 − (n + 5)·ε), ε = 2⁻²⁴ (f32's unit roundoff), for a call of n blocks: each
    /// output value of [`sum_into`](BlockSum::sum_into), with either instruction set, is within
    /// `rounding_bound(n) · Σ_k |π_k|` of the exact sum Σ_k π_k of its products, so the two instruction sets are
    /// within twice that of each other, whatever the cancellation.
    ///
    /// The products π_k of output value (p, c) are exact real numbers: `w'_k[c] · x_k(p, c')` for a dense,
    /// sparse or quantized block, with x the stored value (exact in f32: f16 and integer codes convert exactly)
    /// and w' the weight as the kernel applies it (`weights[k]`, or `weights[k] · scale` rounded to f32 for
    /// 8-bit blocks); and for a colour-frame block its three products `a_j[c] · (w_k[c] · step) · q_kj(p)`,
    /// j = 0, 1, 2, with a_j the pixel's axes e₁, e₂, n of [`ColourFrame::axes`] (f32) and `w_k[c] · step`
    /// rounded to f32. Derivation: each product reaches the output through at most n + 5 roundings in the
    /// baseline build — its own product, at most n sums in its accumulator, and the fixed order of `finish_into`
    /// (for a colour-frame term: the product by its axis, two sums of the rotation, and the sum into the output;
    /// for the others at most three sums into the output) — each a factor (1 + δ), |δ| ≤ ε, and the AVX2 build
    /// only removes roundings (a fused multiply-add rounds `w · x + a` once), so the standard bound of a
    /// recursive sum, |Σ̂ − Σ π_k| ≤ γ_m Σ |π_k| with m the most roundings of a product, holds for both builds.
    /// Values in f32's subnormal range add an absolute error of at most 2⁻¹⁵⁰ per rounding.
    pub fn rounding_bound(blocks: usize) -> f64 {
        let m = (blocks + 5) as f64 * f64::from(f32::EPSILON) / 2.0;
        m / (1.0 - m)
    }

    /// Writes into `out` (3 values per pixel, RGB interleaved, overwritten) the sum over j of
    /// `weights[j] · blocks[j]`; see the type's docs.
    ///
    /// # Panics
    /// If `blocks` and `weights` differ in length, the blocks differ in pixels or channels, a block has more
    /// pixels than [`new`](BlockSum::new) allowed, or `out.len()` is not 3 × the blocks' pixels.
    pub fn sum_into(&mut self, blocks: &[BlockView<'_>], weights: &[[f32; 3]], out: &mut [f32]) {
        assert_eq!(blocks.len(), weights.len(), "one weight per block");
        let (pixels, channels) =
            blocks.first().map_or((out.len() / 3, 3), |v| (v.pixels(), v.channels()));
        assert!(
            blocks.iter().all(|v| v.pixels() == pixels && v.channels() == channels),
            "blocks of one shape"
        );
        assert!(pixels <= self.acc.block_pixels, "block larger than the accumulators");
        assert_eq!(out.len(), 3 * pixels, "output length is 3 × pixels");
        self.isa.sum_terms(&mut self.acc, self.prefetch, blocks, weights, channels, out);
    }
}

impl Simd {
    /// The instruction set this choice resolves to on the running CPU: `"AVX-512F+AVX2+FMA+F16C"`,
    /// `"AVX2+FMA+F16C"` or `"baseline"` (what a [`BlockSum`] made with it runs).
    pub fn instruction_set(self) -> &'static str {
        Isa::resolve(self).name()
    }
}

/// [`sum_terms`] compiled for AVX2 + FMA + F16C. Callers must have detected the three features.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,f16c")]
fn sum_terms_avx2(
    acc: &mut BlockAccumulator,
    prefetch: Prefetch,
    views: &[BlockView<'_>],
    weights: &[[f32; 3]],
    channels: usize,
    out: &mut [f32],
) {
    sum_terms(F16c(()), acc, prefetch, views, weights, channels, out)
}

/// [`sum_terms`] compiled for AVX-512F + AVX2 + FMA + F16C, with the 16-lane colour-frame strips and dense f16
/// values ([`Avx512`]). Callers must have detected the four features.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma,f16c")]
fn sum_terms_avx512(
    acc: &mut BlockAccumulator,
    prefetch: Prefetch,
    views: &[BlockView<'_>],
    weights: &[[f32; 3]],
    channels: usize,
    out: &mut [f32],
) {
    sum_terms(Avx512(()), acc, prefetch, views, weights, channels, out)
}

/// How a build of the kernels turns f16 values into f32 (exactly: every f16 is an f32).
///
/// It also runs the colour-frame strips ([`frame_strip`](HalfToF32::frame_strip)), whose register accumulators
/// the compiler does not keep in registers by itself.
trait HalfToF32: Copy {
    /// `dst[i] = src[i]` as f32, for `i < src.len()` (`dst` is at least as long).
    fn convert(self, src: &[f16], dst: &mut [f32]);

    /// `a · b + c`: the baseline rounds the product and then the sum; the AVX2 build fuses them (one rounding,
    /// `vfmadd`), which is what bounds the difference of the two builds ([`Simd`]).
    fn mul_add(self, a: f32, b: f32, c: f32) -> f32;

    /// `acc[i] += w[i mod 3] · v[i]` over interleaved RGB f16 values (`acc.len() == v.len()`): here converted
    /// in L1-sized pieces into `buf` (at least `HALF_CHUNK` long), then [`dense_rgb`].
    #[inline(always)]
    fn dense_rgb_f16(self, w: [f32; 3], v: &[f16], acc: &mut [f32], buf: &mut [f32]) {
        for (a, x) in acc.chunks_mut(HALF_CHUNK).zip(v.chunks(HALF_CHUNK)) {
            let b = &mut buf[..x.len()];
            self.convert(x, b);
            dense_rgb(self, w, b, a);
        }
    }

    /// Whether sparse blocks take [`scatter`](HalfToF32::scatter) (each stored pixel's values decoded, weighted
    /// and added in one 4-lane pass) instead of the staging array (decoded, and for colour weighted, in a
    /// contiguous pass, then added).
    const FUSED_SCATTER: bool = false;

    /// A sparse block's values straight from the file: `sparse[index[j]][c] += w[c] · x(j, c')` with
    /// [`mul_add`](HalfToF32::mul_add), c' = c for `channels` = 3 and 0 for 1, x the stored value (for 8-bit
    /// blocks the code, `w` holding `weight · scale`). Here a plain loop.
    #[inline(always)]
    fn scatter(
        self,
        index: PixelIndex<'_>,
        values: Values<'_>,
        channels: usize,
        w: [f32; 3],
        sparse: &mut Vec<[f32; 4]>,
    ) {
        match values {
            Values::F32(v) => scatter_with(self, index, v, channels, w, sparse, |x| x),
            Values::F16(v) => scatter_with(self, index, v, channels, w, sparse, f16::to_f32),
            Values::I8(q) => scatter_with(self, index, q, channels, w, sparse, |q| q as f32),
        }
    }

    /// `out[3i + c] += e₁[c] · F(3c, i) + e₂[c] · F(3c + 1, i) + n[c] · F(3c + 2, i)` for every pixel i of
    /// `out`, with `frames[i]`'s axes and F(r, i) = `f[r · stride + i]`: the colour-frame sums turned into RGB.
    #[inline(always)]
    fn frame_finish(self, out: &mut [f32], frames: &[ColourFrame], f: &[f32], stride: usize) {
        frame_finish_from(0, out, frames, f, stride);
    }

    /// `acc[c][i] += t.w[c] · q_t(s + i)` for each term t of `terms` in order, c = 0, 1, 2 and i < `STRIP`,
    /// with q_t the values of `t.plane` ([`strip_values`]; `values` per plane, `s` a multiple of `STRIP`
    /// below it): a product then a sum per value, so every build gives the same bits.
    #[inline(always)]
    fn frame_strip(
        self,
        terms: &[FrameTerm<'_>],
        values: usize,
        s: usize,
        acc: &mut [[f32; STRIP]; 3],
    ) {
        for t in terms {
            let q = strip_values(t.plane, t.width, values, s);
            for (a, w) in acc.iter_mut().zip(&t.w) {
                for (a, &x) in a.iter_mut().zip(&q) {
                    *a += w[0] * x;
                }
            }
        }
    }
}

/// The baseline build's conversion: the `half` crate's slice conversion, which detects F16C itself.
#[derive(Clone, Copy)]
struct Portable;

impl HalfToF32 for Portable {
    #[inline(always)]
    fn convert(self, src: &[f16], dst: &mut [f32]) {
        src.convert_to_f32_slice(&mut dst[..src.len()]);
    }

    #[inline(always)]
    fn mul_add(self, a: f32, b: f32, c: f32) -> f32 {
        a * b + c
    }
}

/// The AVX2 build's conversion: `vcvtph2ps` inline, eight values per instruction. The field is private, so a
/// value exists only inside [`sum_terms_avx2`], whose callers detected F16C.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
struct F16c(());

#[cfg(target_arch = "x86_64")]
impl HalfToF32 for F16c {
    #[inline(always)]
    fn convert(self, src: &[f16], dst: &mut [f32]) {
        #[allow(unsafe_code)]
        // SAFETY: an `F16c` exists only where F16C was detected (see the type).
        unsafe {
            f16c_to_f32(src, dst)
        }
    }

    #[inline(always)]
    fn mul_add(self, a: f32, b: f32, c: f32) -> f32 {
        // Inlined into `sum_terms_avx2`, whose FMA feature makes this one `vfmadd` (vectorised with its loop),
        // not the software `fmaf` a baseline build would call.
        a.mul_add(b, c)
    }

    #[inline(always)]
    fn dense_rgb_f16(self, w: [f32; 3], v: &[f16], acc: &mut [f32], _: &mut [f32]) {
        #[allow(unsafe_code)]
        // SAFETY: an `F16c` exists only where AVX2, FMA and F16C were detected (see the type).
        unsafe {
            dense_rgb_f16_avx2(w, v, acc)
        }
    }

    const FUSED_SCATTER: bool = true;

    #[inline(always)]
    fn scatter(
        self,
        index: PixelIndex<'_>,
        values: Values<'_>,
        channels: usize,
        w: [f32; 3],
        sparse: &mut Vec<[f32; 4]>,
    ) {
        #[allow(unsafe_code)]
        // SAFETY: an `F16c` exists only where AVX2, FMA and F16C were detected (see the type).
        unsafe {
            match index {
                PixelIndex::U8(i) => scatter_avx2(i, values, channels, w, reach::<256>(sparse)),
                PixelIndex::U16(i) => scatter_avx2(i, values, channels, w, reach::<65536>(sparse)),
            }
        }
    }

    #[inline(always)]
    fn frame_finish(self, out: &mut [f32], frames: &[ColourFrame], f: &[f32], stride: usize) {
        #[allow(unsafe_code)]
        // SAFETY: an `F16c` exists only where AVX2, FMA and F16C were detected (see the type).
        unsafe {
            frame_finish_avx2(out, frames, f, stride)
        }
    }

    #[inline(always)]
    fn frame_strip(
        self,
        terms: &[FrameTerm<'_>],
        values: usize,
        s: usize,
        acc: &mut [[f32; STRIP]; 3],
    ) {
        #[allow(unsafe_code)]
        // SAFETY: an `F16c` exists only where AVX2, FMA and F16C were detected (see the type).
        unsafe {
            frame_strip_avx2(terms, values, s, acc)
        }
    }
}

/// The AVX-512 build: [`F16c`]'s kernels, except the colour-frame strips and dense f16 colour values, which take
/// 16 lanes (`frame_strip_avx512`, `dense_rgb_f16_avx512`); the same fused operations in the same order, so the
/// same bits as the AVX2 build. The field is private, so a value exists only inside [`sum_terms_avx512`], whose
/// callers detected AVX-512F, AVX2, FMA and F16C.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
struct Avx512(());

#[cfg(target_arch = "x86_64")]
impl Avx512 {
    /// The AVX2 build's kernels, whose features this CPU has too.
    #[inline(always)]
    fn avx2(self) -> F16c {
        F16c(())
    }
}

#[cfg(target_arch = "x86_64")]
impl HalfToF32 for Avx512 {
    #[inline(always)]
    fn convert(self, src: &[f16], dst: &mut [f32]) {
        self.avx2().convert(src, dst)
    }

    #[inline(always)]
    fn mul_add(self, a: f32, b: f32, c: f32) -> f32 {
        a.mul_add(b, c)
    }

    #[inline(always)]
    fn dense_rgb_f16(self, w: [f32; 3], v: &[f16], acc: &mut [f32], _: &mut [f32]) {
        #[allow(unsafe_code)]
        // SAFETY: an `Avx512` exists only where AVX-512F, AVX2, FMA and F16C were detected (see the type).
        unsafe {
            dense_rgb_f16_avx512(w, v, acc)
        }
    }

    const FUSED_SCATTER: bool = true;

    #[inline(always)]
    fn scatter(
        self,
        index: PixelIndex<'_>,
        values: Values<'_>,
        channels: usize,
        w: [f32; 3],
        sparse: &mut Vec<[f32; 4]>,
    ) {
        self.avx2().scatter(index, values, channels, w, sparse)
    }

    #[inline(always)]
    fn frame_finish(self, out: &mut [f32], frames: &[ColourFrame], f: &[f32], stride: usize) {
        self.avx2().frame_finish(out, frames, f, stride)
    }

    #[inline(always)]
    fn frame_strip(
        self,
        terms: &[FrameTerm<'_>],
        values: usize,
        s: usize,
        acc: &mut [[f32; STRIP]; 3],
    ) {
        #[allow(unsafe_code)]
        // SAFETY: an `Avx512` exists only where AVX-512F, AVX2, FMA and F16C were detected (see the type).
        unsafe {
            frame_strip_avx512(terms, values, s, acc)
        }
    }
}

/// [`HalfToF32::frame_finish`] from pixel `first` on, as a plain loop.
#[inline(always)]
fn frame_finish_from(
    first: usize,
    out: &mut [f32],
    frames: &[ColourFrame],
    f: &[f32],
    stride: usize,
) {
    for (i, (o, frame)) in out.chunks_exact_mut(3).zip(frames).enumerate().skip(first) {
        let [e1, e2, n] = frame.axes();
        for c in 0..3 {
            let a = |j: usize| f[(3 * c + j) * stride + i];
            o[c] += e1[c] * a(0) + e2[c] * a(1) + n[c] * a(2);
        }
    }
}

/// [`HalfToF32::frame_finish`] with AVX2, eight pixels at a time: the frames gathered into lanes (e₂ = n × e₁
/// computed as [`ColourFrame::axes`] does), the three sums of each channel in the plain loop's order, then added
/// to the interleaved output one value at a time; the last pixels by the plain loop.
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,f16c")]
#[allow(unsafe_code)]
unsafe fn frame_finish_avx2(out: &mut [f32], frames: &[ColourFrame], f: &[f32], stride: usize) {
    use std::arch::x86_64::*;
    let pixels = (out.len() / 3).min(frames.len());
    let full = pixels / 8 * 8;
    let flat: &[f32] = bytemuck::cast_slice(&frames[..full]);
    let lanes = _mm256_setr_epi32(0, 6, 12, 18, 24, 30, 36, 42);
    let (mul, add, sub) = (_mm256_mul_ps, _mm256_add_ps, _mm256_sub_ps);
    for i in (0..full).step_by(8) {
        let fr: &[f32; 48] = flat[6 * i..6 * i + 48].try_into().unwrap_or_else(|_| unreachable!());
        // SAFETY: lane l reads fr[6l + k] with l < 8 and k < 6, inside `fr`'s 48 values.
        let g = |k: usize| unsafe { _mm256_i32gather_ps::<4>(fr.as_ptr().add(k), lanes) };
        let (e1, n) = ([g(0), g(1), g(2)], [g(3), g(4), g(5)]);
        let e2 = [
            sub(mul(n[1], e1[2]), mul(n[2], e1[1])),
            sub(mul(n[2], e1[0]), mul(n[0], e1[2])),
            sub(mul(n[0], e1[1]), mul(n[1], e1[0])),
        ];
        let mut x = [[0f32; 8]; 3];
        for (c, x) in x.iter_mut().enumerate() {
            let a = |j: usize| {
                let r: &[f32; 8] = f[(3 * c + j) * stride + i..][..8]
                    .try_into()
                    .unwrap_or_else(|_| unreachable!());
                // SAFETY: `r` holds 8 f32; unaligned load.
                unsafe { _mm256_loadu_ps(r.as_ptr()) }
            };
            let v = add(add(mul(e1[c], a(0)), mul(e2[c], a(1))), mul(n[c], a(2)));
            // SAFETY: `x` holds 8 f32; unaligned store.
            unsafe { _mm256_storeu_ps(x.as_mut_ptr(), v) };
        }
        for (k, o) in out[3 * i..3 * i + 24].chunks_exact_mut(3).enumerate() {
            for c in 0..3 {
                o[c] += x[c][k];
            }
        }
    }
    frame_finish_from(full, out, frames, f, stride);
}

/// [`HalfToF32::frame_strip`] with AVX2: the twelve accumulator vectors stay in registers over all the terms;
/// each term's 32 values are unpacked in the vector lanes (sign or zero extension, nibble shifts), then
/// multiplied and added in one rounding (`vfmadd`; the baseline rounds the product and the sum, see [`Simd`]).
/// Each term also prefetches its bytes 64 values on, which no hardware prefetcher predicts across the batch's
/// planes.
///
/// # Safety
/// The CPU must have AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,f16c")]
#[allow(unsafe_code)]
unsafe fn frame_strip_avx2(
    terms: &[FrameTerm<'_>],
    values: usize,
    s: usize,
    acc: &mut [[f32; STRIP]; 3],
) {
    use std::arch::x86_64::*;
    const _: () = assert!(STRIP == 32);
    /// `K` bytes of `b` from `at` in the low lanes of a vector (K = 8 or 16).
    #[inline(always)]
    fn load<const N: usize, const K: usize>(b: &[u8; N], at: usize) -> __m128i {
        let part: &[u8; K] = b[at..at + K].try_into().unwrap_or_else(|_| unreachable!());
        // SAFETY: `part` is K readable bytes; both loads take unaligned pointers and read K bytes.
        unsafe {
            if K == 8 {
                _mm_loadl_epi64(part.as_ptr().cast::<__m128i>())
            } else {
                _mm_loadu_si128(part.as_ptr().cast::<__m128i>())
            }
        }
    }
    let (_, nibbles, high) = strip_bytes(4, values, s);
    // A nibble goes to the top of each 32-bit lane, then down with the sign (4-bit) or without (the low part of
    // a 12-bit value).
    let up = _mm_cvtsi32_si128(if high { 24 } else { 28 });
    let mut a = [_mm256_setzero_ps(); 12];
    for (c, row) in acc.iter().enumerate() {
        for k in 0..4 {
            // SAFETY: `row` holds 32 f32, so the 8 from 8k on are in it; unaligned load.
            a[4 * c + k] = unsafe { _mm256_loadu_ps(row.as_ptr().add(8 * k)) };
        }
    }
    for t in terms {
        let ahead =
            |at: usize| _mm_prefetch::<_MM_HINT_T0>(t.plane.as_ptr().wrapping_add(at).cast::<i8>());
        let mut q = [_mm256_setzero_si256(); 4];
        match t.width {
            4 => {
                ahead(nibbles + 32);
                let b = bytes_at::<32>(t.plane, nibbles);
                for (k, q) in q.iter_mut().enumerate() {
                    let x = _mm256_cvtepu8_epi32(load::<32, 8>(b, 8 * k));
                    *q = _mm256_srai_epi32::<28>(_mm256_sll_epi32(x, up));
                }
            }
            8 => {
                ahead(s + 64);
                let b = bytes_at::<32>(t.plane, s);
                for (k, q) in q.iter_mut().enumerate() {
                    *q = _mm256_cvtepi8_epi32(load::<32, 8>(b, 8 * k));
                }
            }
            12 => {
                ahead(s + 64);
                ahead(values + nibbles + 32);
                let h = bytes_at::<32>(t.plane, s);
                let l = bytes_at::<32>(t.plane, values + nibbles);
                for (k, q) in q.iter_mut().enumerate() {
                    let hi = _mm256_slli_epi32::<4>(_mm256_cvtepi8_epi32(load::<32, 8>(h, 8 * k)));
                    let lo = _mm256_cvtepu8_epi32(load::<32, 8>(l, 8 * k));
                    *q = _mm256_or_si256(hi, _mm256_srli_epi32::<28>(_mm256_sll_epi32(lo, up)));
                }
            }
            16 => {
                ahead(2 * s + 128);
                let b = bytes_at::<64>(t.plane, 2 * s);
                for (k, q) in q.iter_mut().enumerate() {
                    *q = _mm256_cvtepi16_epi32(load::<64, 16>(b, 16 * k));
                }
            }
            _ => continue,
        }
        let q = q.map(|q| _mm256_cvtepi32_ps(q));
        for c in 0..3 {
            // SAFETY: `t.w[c]` holds 8 f32; unaligned load.
            let w = unsafe { _mm256_loadu_ps(t.w[c].as_ptr()) };
            for k in 0..4 {
                a[4 * c + k] = _mm256_fmadd_ps(w, q[k], a[4 * c + k]);
            }
        }
    }
    for (c, row) in acc.iter_mut().enumerate() {
        for k in 0..4 {
            // SAFETY: as for the loads.
            unsafe { _mm256_storeu_ps(row.as_mut_ptr().add(8 * k), a[4 * c + k]) };
        }
    }
}

/// `dst[i] = src[i]` as f32 with F16C; the tail of fewer than 8 values in software (`f16::to_f32_const`).
///
/// # Safety
/// The CPU must have AVX and F16C.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,f16c")]
#[allow(unsafe_code)]
unsafe fn f16c_to_f32(src: &[f16], dst: &mut [f32]) {
    use std::arch::x86_64::{__m128i, _mm_loadu_si128, _mm256_cvtph_ps, _mm256_storeu_ps};
    let dst = &mut dst[..src.len()];
    let mut s8 = src.chunks_exact(8);
    let mut d8 = dst.chunks_exact_mut(8);
    for (s, d) in (&mut s8).zip(&mut d8) {
        // SAFETY: `s` holds 8 f16 (16 bytes) and `d` 8 f32 (32 bytes); both intrinsics take unaligned pointers.
        unsafe {
            let v = _mm_loadu_si128(s.as_ptr().cast::<__m128i>());
            _mm256_storeu_ps(d.as_mut_ptr(), _mm256_cvtph_ps(v));
        }
    }
    for (s, d) in s8.remainder().iter().zip(d8.into_remainder()) {
        *d = s.to_f32_const();
    }
}

/// [`HalfToF32::frame_strip`] with AVX-512F: [`frame_strip_avx2`] in 16 lanes, so six accumulator vectors and
/// two unpacked vectors per term instead of twelve and four; the same fused operations in the same order.
///
/// # Safety
/// The CPU must have AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma,f16c")]
#[allow(unsafe_code)]
unsafe fn frame_strip_avx512(
    terms: &[FrameTerm<'_>],
    values: usize,
    s: usize,
    acc: &mut [[f32; STRIP]; 3],
) {
    use std::arch::x86_64::*;
    const _: () = assert!(STRIP == 32);
    /// 16 bytes of `b` from `at`.
    #[inline(always)]
    fn load16<const N: usize>(b: &[u8; N], at: usize) -> __m128i {
        let part: &[u8; 16] = b[at..at + 16].try_into().unwrap_or_else(|_| unreachable!());
        // SAFETY: `part` is 16 readable bytes; the load takes an unaligned pointer.
        unsafe { _mm_loadu_si128(part.as_ptr().cast::<__m128i>()) }
    }
    /// 32 bytes of `b` from `at`.
    #[inline(always)]
    fn load32<const N: usize>(b: &[u8; N], at: usize) -> __m256i {
        let part: &[u8; 32] = b[at..at + 32].try_into().unwrap_or_else(|_| unreachable!());
        // SAFETY: `part` is 32 readable bytes; the load takes an unaligned pointer.
        unsafe { _mm256_loadu_si256(part.as_ptr().cast::<__m256i>()) }
    }
    let (_, nibbles, high) = strip_bytes(4, values, s);
    let up = _mm_cvtsi32_si128(if high { 24 } else { 28 });
    let mut a = [_mm512_setzero_ps(); 6];
    for (c, row) in acc.iter().enumerate() {
        for k in 0..2 {
            // SAFETY: `row` holds 32 f32, so the 16 from 16k on are in it; unaligned load.
            a[2 * c + k] = unsafe { _mm512_loadu_ps(row.as_ptr().add(16 * k)) };
        }
    }
    for t in terms {
        let ahead =
            |at: usize| _mm_prefetch::<_MM_HINT_T0>(t.plane.as_ptr().wrapping_add(at).cast::<i8>());
        let mut q = [_mm512_setzero_si512(); 2];
        match t.width {
            4 => {
                ahead(nibbles + 32);
                let b = bytes_at::<32>(t.plane, nibbles);
                for (k, q) in q.iter_mut().enumerate() {
                    let x = _mm512_cvtepu8_epi32(load16(b, 16 * k));
                    *q = _mm512_srai_epi32::<28>(_mm512_sll_epi32(x, up));
                }
            }
            8 => {
                ahead(s + 64);
                let b = bytes_at::<32>(t.plane, s);
                for (k, q) in q.iter_mut().enumerate() {
                    *q = _mm512_cvtepi8_epi32(load16(b, 16 * k));
                }
            }
            12 => {
                ahead(s + 64);
                ahead(values + nibbles + 32);
                let h = bytes_at::<32>(t.plane, s);
                let l = bytes_at::<32>(t.plane, values + nibbles);
                for (k, q) in q.iter_mut().enumerate() {
                    let hi = _mm512_slli_epi32::<4>(_mm512_cvtepi8_epi32(load16(h, 16 * k)));
                    let lo = _mm512_cvtepu8_epi32(load16(l, 16 * k));
                    *q = _mm512_or_si512(hi, _mm512_srli_epi32::<28>(_mm512_sll_epi32(lo, up)));
                }
            }
            16 => {
                ahead(2 * s + 128);
                let b = bytes_at::<64>(t.plane, 2 * s);
                for (k, q) in q.iter_mut().enumerate() {
                    *q = _mm512_cvtepi16_epi32(load32(b, 32 * k));
                }
            }
            _ => continue,
        }
        let q = q.map(|q| _mm512_cvtepi32_ps(q));
        for c in 0..3 {
            let w = _mm512_set1_ps(t.w[c][0]);
            for k in 0..2 {
                a[2 * c + k] = _mm512_fmadd_ps(w, q[k], a[2 * c + k]);
            }
        }
    }
    for (c, row) in acc.iter_mut().enumerate() {
        for k in 0..2 {
            // SAFETY: as for the loads.
            unsafe { _mm512_storeu_ps(row.as_mut_ptr().add(16 * k), a[2 * c + k]) };
        }
    }
}

/// [`HalfToF32::dense_rgb_f16`] with AVX-512F: 48 values (three 16-lane vectors, whose weight patterns repeat)
/// per step, converted (`vcvtph2ps`) and added in one fused multiply-add each; the last values (fewer than 48)
/// by [`dense_rgb_f16_avx2`]. The same fused operation per value, so the same bits.
///
/// # Safety
/// The CPU must have AVX-512F, FMA and F16C.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma,f16c")]
#[allow(unsafe_code)]
unsafe fn dense_rgb_f16_avx512(w: [f32; 3], v: &[f16], acc: &mut [f32]) {
    use std::arch::x86_64::*;
    let acc = &mut acc[..v.len()];
    let wp: [f32; 48] = std::array::from_fn(|i| w[i % 3]);
    // SAFETY: `wp` holds 48 f32, so the 16 from 16k on (k < 3) are in it; unaligned loads.
    let wv = [0, 1, 2].map(|k| unsafe { _mm512_loadu_ps(wp.as_ptr().add(16 * k)) });
    let mut vc = v.chunks_exact(48);
    let mut ac = acc.chunks_exact_mut(48);
    for (x, a) in (&mut vc).zip(&mut ac) {
        let x: &[f16; 48] = x.try_into().unwrap_or_else(|_| unreachable!());
        let a: &mut [f32; 48] = a.try_into().unwrap_or_else(|_| unreachable!());
        for (k, &wv) in wv.iter().enumerate() {
            // SAFETY: `x` holds 48 f16 and `a` 48 f32, so the 16 from 16k on (k < 3) are in them; all three
            // intrinsics take unaligned pointers.
            unsafe {
                let h = _mm256_loadu_si256(x.as_ptr().add(16 * k).cast::<__m256i>());
                let s = _mm512_loadu_ps(a.as_ptr().add(16 * k));
                _mm512_storeu_ps(
                    a.as_mut_ptr().add(16 * k),
                    _mm512_fmadd_ps(wv, _mm512_cvtph_ps(h), s),
                );
            }
        }
    }
    // The remainders start at a multiple of 48, hence of 3.
    // SAFETY: this CPU has AVX2, FMA and F16C (the caller's contract).
    unsafe { dense_rgb_f16_avx2(w, vc.remainder(), ac.into_remainder()) }
}

/// [`HalfToF32::dense_rgb_f16`] with AVX2: 24 values (three vectors, whose weight patterns repeat) per step, each
/// vector converted (`vcvtph2ps`) and added to the accumulator in one fused multiply-add, with no staging array;
/// the last values (fewer than 24) one at a time, also fused.
///
/// # Safety
/// The CPU must have AVX, FMA and F16C.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,f16c")]
#[allow(unsafe_code)]
unsafe fn dense_rgb_f16_avx2(w: [f32; 3], v: &[f16], acc: &mut [f32]) {
    use std::arch::x86_64::*;
    let acc = &mut acc[..v.len()];
    let wp: [f32; 24] = std::array::from_fn(|i| w[i % 3]);
    // SAFETY: `wp` holds 24 f32, so the 8 from 8k on (k < 3) are in it; unaligned loads.
    let wv = [0, 1, 2].map(|k| unsafe { _mm256_loadu_ps(wp.as_ptr().add(8 * k)) });
    let mut vc = v.chunks_exact(24);
    let mut ac = acc.chunks_exact_mut(24);
    for (x, a) in (&mut vc).zip(&mut ac) {
        let x: &[f16; 24] = x.try_into().unwrap_or_else(|_| unreachable!());
        let a: &mut [f32; 24] = a.try_into().unwrap_or_else(|_| unreachable!());
        for (k, &wv) in wv.iter().enumerate() {
            // SAFETY: `x` holds 24 f16 and `a` 24 f32, so the 8 from 8k on (k < 3) are in them; all three
            // intrinsics take unaligned pointers.
            unsafe {
                let h = _mm_loadu_si128(x.as_ptr().add(8 * k).cast::<__m128i>());
                let s = _mm256_loadu_ps(a.as_ptr().add(8 * k));
                _mm256_storeu_ps(
                    a.as_mut_ptr().add(8 * k),
                    _mm256_fmadd_ps(wv, _mm256_cvtph_ps(h), s),
                );
            }
        }
    }
    // The remainders start at a multiple of 24, hence of 3.
    for (i, (a, x)) in ac.into_remainder().iter_mut().zip(vc.remainder()).enumerate() {
        *a = w[i % 3].mul_add(x.to_f32_const(), *a);
    }
}

/// [`HalfToF32::scatter`] with AVX2: [`scatter_rgb_avx2`] or [`scatter_grey_avx2`] with the loads of the
/// encoding — four values at a time as one vector (f32: 16 bytes; f16: 8 bytes and `vcvtph2ps`; 8-bit codes:
/// 4 bytes, `vpmovsxbd` and `vcvtdq2ps`, exact), or one value broadcast to four lanes.
///
/// # Safety
/// The CPU must have AVX2, FMA and F16C.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,f16c")]
#[allow(unsafe_code)]
unsafe fn scatter_avx2<const N: usize, I: Copy + Into<usize>>(
    index: &[I],
    values: Values<'_>,
    channels: usize,
    w: [f32; 3],
    acc: &mut [[f32; 4]; N],
) {
    use std::arch::x86_64::*;
    // SAFETY (every closure): the loads read the 16, 8 or 4 bytes of the array they are given through unaligned
    // pointers; this CPU has AVX2, FMA and F16C (the caller's contract; the closures are inlined here).
    let f32x4 = |x: &[f32; 4]| unsafe { _mm_loadu_ps(x.as_ptr()) };
    let f16x4 =
        |x: &[f16; 4]| unsafe { _mm_cvtph_ps(_mm_loadl_epi64(x.as_ptr().cast::<__m128i>())) };
    let i8x4 = |x: &[i8; 4]| {
        let bytes: [u8; 4] = bytemuck::cast(*x);
        _mm_cvtepi32_ps(_mm_cvtepi8_epi32(_mm_cvtsi32_si128(i32::from_le_bytes(bytes))))
    };
    // SAFETY: as above.
    unsafe {
        match (values, channels) {
            (Values::F32(v), 3) => scatter_rgb_avx2(index, v, w, acc, 0.0, f32x4),
            (Values::F16(v), 3) => scatter_rgb_avx2(index, v, w, acc, f16::ZERO, f16x4),
            (Values::I8(q), 3) => scatter_rgb_avx2(index, q, w, acc, 0, i8x4),
            (Values::F32(v), _) => scatter_grey_avx2(index, v, w, acc, f32x4, |x| _mm_set1_ps(x)),
            (Values::F16(v), _) => {
                scatter_grey_avx2(index, v, w, acc, f16x4, |x| _mm_set1_ps(x.to_f32_const()))
            }
            (Values::I8(q), _) => {
                scatter_grey_avx2(index, q, w, acc, i8x4, |q| _mm_set1_ps(q as f32))
            }
        }
    }
}

/// Colour values straight from the file, one 4-lane fused multiply-add per stored pixel:
/// `acc[index[j]] += (w, 0) · load(v[3j..3j + 4])`, the fourth value (the next pixel's first) landing, times 0,
/// in the scratch lane. The pixels go eight at a time (one bound check per eight; as fast as four within the
/// noise, `docs/results/render_kernels.md`), the last pixel reads its three
/// values padded with `zero`, so no read leaves `v`. Each value sees the one fused operation of the plain loop
/// compiled with FMA, whatever the grouping, so the bits do not depend on it.
///
/// # Safety
/// The CPU must have AVX and FMA (and whatever `load` needs, inlined here).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,f16c")]
#[allow(unsafe_code)]
#[inline]
unsafe fn scatter_rgb_avx2<const N: usize, I: Copy + Into<usize>, T: Copy>(
    index: &[I],
    v: &[T],
    w: [f32; 3],
    acc: &mut [[f32; 4]; N],
    zero: T,
    load: impl Fn(&[T; 4]) -> std::arch::x86_64::__m128,
) {
    use std::arch::x86_64::*;
    let w4 = _mm_setr_ps(w[0], w[1], w[2], 0.0);
    let add = |a: &mut [f32; 4], x: __m128| {
        // SAFETY: `a` is 4 f32; the load and the store take unaligned pointers.
        unsafe { _mm_storeu_ps(a.as_mut_ptr(), _mm_fmadd_ps(w4, x, _mm_loadu_ps(a.as_ptr()))) }
    };
    #[inline(always)]
    fn four<T>(x: &[T]) -> &[T; 4] {
        x.try_into().unwrap_or_else(|_| unreachable!())
    }
    let n = index.len().min(v.len() / 3);
    let Some(last) = n.checked_sub(1) else { return };
    // Pixel j < last reads v[3j..3j + 4], inside v since 3j + 4 ≤ 3n. Group g (pixels 8g..8g + 8, all below
    // `last`) reads v[24g..24g + 25], inside v since 24g + 25 ≤ 3 · last + 1.
    let groups = last / 8;
    for (ix, x) in index[..8 * groups].chunks_exact(8).zip(v.windows(25).step_by(24)) {
        let x: &[T; 25] = x.try_into().unwrap_or_else(|_| unreachable!());
        for k in 0..8 {
            add(&mut acc[ix[k].into()], load(four(&x[3 * k..3 * k + 4])));
        }
    }
    let rest = &v[24 * groups..];
    for (&i, x) in index[8 * groups..last].iter().zip(rest.windows(4).step_by(3)) {
        add(&mut acc[i.into()], load(four(x)));
    }
    let x = &v[3 * last..3 * last + 3];
    add(&mut acc[index[last].into()], load(&[x[0], x[1], x[2], zero]));
}

/// Grey values straight from the file, one 4-lane fused multiply-add per stored pixel:
/// `acc[index[j]] += (w, 0) · (x_j, x_j, x_j, x_j)`. The pixels go four at a time: their four values loaded as
/// one vector (`load4`) and each broadcast from its lane; the last fewer than four one at a time (`load1`).
/// The same one fused operation per value whatever the grouping, so the bits do not depend on it.
///
/// # Safety
/// The CPU must have AVX and FMA (and whatever the loads need, inlined here).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,f16c")]
#[allow(unsafe_code)]
#[inline]
unsafe fn scatter_grey_avx2<const N: usize, I: Copy + Into<usize>, T: Copy>(
    index: &[I],
    v: &[T],
    w: [f32; 3],
    acc: &mut [[f32; 4]; N],
    load4: impl Fn(&[T; 4]) -> std::arch::x86_64::__m128,
    load1: impl Fn(T) -> std::arch::x86_64::__m128,
) {
    use std::arch::x86_64::*;
    let w4 = _mm_setr_ps(w[0], w[1], w[2], 0.0);
    let add = |a: &mut [f32; 4], x: __m128| {
        // SAFETY: `a` is 4 f32; the load and the store take unaligned pointers.
        unsafe { _mm_storeu_ps(a.as_mut_ptr(), _mm_fmadd_ps(w4, x, _mm_loadu_ps(a.as_ptr()))) }
    };
    let n = index.len().min(v.len());
    let (index, v) = (&index[..n], &v[..n]);
    let mut ic = index.chunks_exact(4);
    let mut vc = v.chunks_exact(4);
    for (ix, x) in (&mut ic).zip(&mut vc) {
        let x = load4(x.try_into().unwrap_or_else(|_| unreachable!()));
        add(&mut acc[ix[0].into()], _mm_permute_ps::<0x00>(x));
        add(&mut acc[ix[1].into()], _mm_permute_ps::<0x55>(x));
        add(&mut acc[ix[2].into()], _mm_permute_ps::<0xaa>(x));
        add(&mut acc[ix[3].into()], _mm_permute_ps::<0xff>(x));
    }
    for (&i, &x) in ic.remainder().iter().zip(vc.remainder()) {
        add(&mut acc[i.into()], load1(x));
    }
}

/// Writes into `out` (3 · pixels values) the sum over j of `weights[j] · views[j]` (`views[j]` is term j's block,
/// of `channels` channels), through `acc`.
///
/// The selected lightmaps' payloads of one block lie scattered over the file, each in pages of its own, so
/// reading them one after the other waits on memory for each. Asking for the payload `AHEAD` terms on
/// ([`ask_ahead`], as `prefetch` says) puts its first misses in flight while the current payload is summed.
#[inline(always)]
fn sum_terms<H: HalfToF32>(
    half: H,
    acc: &mut BlockAccumulator,
    prefetch: Prefetch,
    views: &[BlockView<'_>],
    weights: &[[f32; 3]],
    channels: usize,
    out: &mut [f32],
) {
    const AHEAD: usize = 2;
    acc.begin(out.len() / 3);
    out.fill(0.0);
    let mut sink = 0u32;
    for v in views.iter().take(AHEAD) {
        sink ^= ask_ahead(v.data(), prefetch);
    }
    // The colour frames of the block's pixels, if a term is stored along them (every such block of one pixel
    // block has the same frames).
    let mut frames: &[ColourFrame] = &[];
    for (j, (&w, v)) in weights.iter().zip(views).enumerate() {
        if let Some(next) = views.get(j + AHEAD) {
            sink ^= ask_ahead(next.data(), prefetch);
        }
        if let BlockData::FramePlanes { frames: f, .. } = v.data() {
            frames = f;
        }
        acc.add(half, v.data(), channels, w, out);
    }
    std::hint::black_box(sink);
    if acc.used.frame {
        acc.frame_terms(half, views, weights);
    }
    acc.finish_into(half, out, frames);
}

/// A sparse block's stored values, for [`HalfToF32::scatter`].
#[derive(Clone, Copy)]
enum Values<'a> {
    F32(&'a [f32]),
    F16(&'a [f16]),
    /// 8-bit codes.
    I8(&'a [i8]),
}

/// Which accumulators hold something.
#[derive(Clone, Copy, Debug, Default)]
struct Used {
    planes: bool,
    sparse: bool,
    frame: bool,
}

/// The accumulators of one output block, reused from block to block by one worker.
struct BlockAccumulator {
    /// The file's block size B (the last block may be shorter).
    block_pixels: usize,
    /// Pixels of the current block.
    pixels: usize,
    planes: Vec<f32>,
    sparse: Vec<[f32; 4]>,
    /// One chunk of a sparse block's values decoded to f32, with a pad value so each pixel's three values can be
    /// read as one 4-lane vector.
    staging: Box<Staging>,
    /// Fixed-point colour-frame terms: nine planes, `frame[(3c + j) · frame_stride + p]` = Σ_terms weight[c] ·
    /// step · q_j(p), turned into RGB through each pixel's frame once per block in `finish_into`.
    frame: Vec<f32>,
    /// [`plane_values`] of the block size: the length of each of the nine planes.
    frame_stride: usize,
    used: Used,
}

impl BlockAccumulator {
    /// Accumulators for blocks of at most `block_pixels` pixels (1..=65536).
    fn new(block_pixels: usize) -> BlockAccumulator {
        let reach = if block_pixels <= 256 { 256 } else { 65536 };
        let frame_stride = plane_values(block_pixels);
        BlockAccumulator {
            // Zero-initialised, so it costs nothing until a file with colour frames is summed.
            frame: vec![0.0; 9 * frame_stride],
            frame_stride,
            block_pixels,
            pixels: 0,
            planes: vec![0.0; 3 * block_pixels],
            // Zero-initialised, so a large one costs nothing until touched.
            sparse: vec![[0.0; 4]; reach],
            staging: Box::new([0.0; STAGING]),
            used: Used::default(),
        }
    }

    /// Starts a block of `pixels` pixels. The accumulators are zero.
    #[inline(always)]
    fn begin(&mut self, pixels: usize) {
        debug_assert!(pixels <= self.block_pixels);
        self.pixels = pixels;
        self.used = Used::default();
    }

    /// Adds `weight[c] · value` of one stored block with `channels` channels (1 or 3) of the current block.
    ///
    /// Grey lightmaps add `weight[c] · value` to every output channel c, colour ones to channel c only. The
    /// block's shape was validated by `BlockView::new` (dense lengths are `pixels · channels`, sparse value
    /// counts `index.len() · channels`).
    #[inline(always)]
    fn add<H: HalfToF32>(
        &mut self,
        half: H,
        data: BlockData<'_>,
        channels: usize,
        weight: [f32; 3],
        rgb: &mut [f32],
    ) {
        let p = self.pixels;
        match data {
            BlockData::Zero => {}
            BlockData::DenseF32(v) => self.dense_f32(half, v, channels, weight, rgb),
            BlockData::DenseF16(v) => self.dense_f16(half, v, channels, weight, rgb),
            // A sparse block that stores every pixel has the index 0..n (it is strictly increasing and below n),
            // so it takes the contiguous dense kernels.
            BlockData::SparseF32 { index, value } if index.len() == p => {
                self.dense_f32(half, value, channels, weight, rgb)
            }
            BlockData::SparseF16 { index, value } if index.len() == p => {
                self.dense_f16(half, value, channels, weight, rgb)
            }
            BlockData::Quantized { index, value, scale } if index.len() == p => {
                let w = [weight[0] * scale, weight[1] * scale, weight[2] * scale];
                if channels == 3 {
                    dense_rgb_i8(half, w, value, rgb);
                } else {
                    self.used.planes = true;
                    dense_grey_i8(half, w, value, &mut self.planes, self.block_pixels);
                }
            }
            // The wide builds decode, weight and add each stored pixel in one 4-lane pass, without staging.
            BlockData::SparseF32 { index, value } if H::FUSED_SCATTER => {
                self.used.sparse = true;
                half.scatter(index, Values::F32(value), channels, weight, &mut self.sparse);
            }
            BlockData::SparseF16 { index, value } if H::FUSED_SCATTER => {
                self.used.sparse = true;
                half.scatter(index, Values::F16(value), channels, weight, &mut self.sparse);
            }
            BlockData::Quantized { index, value, scale } if H::FUSED_SCATTER => {
                self.used.sparse = true;
                let w = [weight[0] * scale, weight[1] * scale, weight[2] * scale];
                half.scatter(index, Values::I8(value), channels, w, &mut self.sparse);
            }
            // Colour f32 values need no decoding: they are weighted and added in one pass, without staging.
            BlockData::SparseF32 { index, value } if channels == 3 => {
                self.used.sparse = true;
                match index {
                    PixelIndex::U8(i) => {
                        scatter_rgb_f32(i, weight, value, reach::<256>(&mut self.sparse))
                    }
                    PixelIndex::U16(i) => {
                        scatter_rgb_f32(i, weight, value, reach::<65536>(&mut self.sparse))
                    }
                }
            }
            BlockData::SparseF32 { index, value } => {
                self.used.sparse = true;
                self.sparse(index, value, channels, weight, |v, d, wp| weighted(v, d, wp, |x| x));
            }
            BlockData::SparseF16 { index, value } => {
                self.used.sparse = true;
                self.sparse(index, value, channels, weight, |v, d, wp| {
                    half.convert(v, d);
                    if let Some(wp) = wp {
                        for (d, wp) in d.chunks_mut(LANES).map(|d| (d, wp)) {
                            for (d, w) in d.iter_mut().zip(wp) {
                                *d *= w;
                            }
                        }
                    }
                });
            }
            BlockData::Quantized { index, value, scale } => {
                self.used.sparse = true;
                let w = [weight[0] * scale, weight[1] * scale, weight[2] * scale];
                self.sparse(index, value, channels, w, |v, d, wp| weighted(v, d, wp, |q| q as f32));
            }
            // Summed after the other terms, all colour-frame terms at once (`frame_terms`).
            BlockData::FramePlanes { .. } => self.used.frame = true,
        }
    }

    /// Sums every colour-frame term of the call (`w` = weight · step) into the nine accumulator planes: plane
    /// by plane j, strip by strip of `STRIP` values, batch by batch of up to `FRAME_BATCH` terms, the strip's
    /// three accumulators (3c + j, c = 0, 1, 2; 3 × `STRIP` f32, in registers) take every term of the batch in
    /// order: unpack the strip's integers of the term's plane j (one loop per width, [`strip_values`]) and add
    /// `w[c] · q`. Each accumulator value sees the same products in the same (term) order as a term-by-term
    /// pass would give it, so the sums do not depend on the strips or batches; only the memory traffic does: a
    /// term-by-term pass reads and writes the whole block's accumulators (36 KiB at 1024 pixels) once per term,
    /// this pass once per batch.
    #[inline(always)]
    fn frame_terms<H: HalfToF32>(
        &mut self,
        half: H,
        views: &[BlockView<'_>],
        weights: &[[f32; 3]],
    ) {
        let pixels = self.pixels;
        let values = plane_values(pixels);
        let stride = self.frame_stride;
        for j in 0..3 {
            let mut batch = [FrameTerm::EMPTY; FRAME_BATCH];
            let mut terms = weights.iter().zip(views).filter_map(|(&w, v)| match v.data() {
                BlockData::FramePlanes { step, widths, planes, .. } if widths[j] != 0 => {
                    let range = plane_ranges(pixels, widths)[j].clone();
                    Some(FrameTerm {
                        w: [w[0] * step, w[1] * step, w[2] * step].map(|w| [w; 8]),
                        width: widths[j],
                        plane: &planes[range],
                    })
                }
                _ => None,
            });
            let mut first = true;
            loop {
                let mut n = 0;
                for (b, t) in batch.iter_mut().zip(&mut terms) {
                    *b = t;
                    n += 1;
                }
                if n == 0 && !first {
                    break;
                }
                let [r0, r1, r2] = self
                    .frame
                    .get_disjoint_mut([
                        j * stride..j * stride + values,
                        (3 + j) * stride..(3 + j) * stride + values,
                        (6 + j) * stride..(6 + j) * stride + values,
                    ])
                    .unwrap_or_else(|_| unreachable!("disjoint planes inside the accumulator"));
                for (s, ((r0, r1), r2)) in r0
                    .chunks_exact_mut(STRIP)
                    .zip(r1.chunks_exact_mut(STRIP))
                    .zip(r2.chunks_exact_mut(STRIP))
                    .enumerate()
                {
                    let s = s * STRIP;
                    let strip = |r: &[f32]| -> [f32; STRIP] {
                        if first {
                            [0.0; STRIP]
                        } else {
                            r.try_into().unwrap_or_else(|_| unreachable!())
                        }
                    };
                    let mut a = [strip(r0), strip(r1), strip(r2)];
                    half.frame_strip(&batch[..n], values, s, &mut a);
                    r0.copy_from_slice(&a[0]);
                    r1.copy_from_slice(&a[1]);
                    r2.copy_from_slice(&a[2]);
                }
                first = false;
                if n < FRAME_BATCH {
                    break;
                }
            }
        }
    }

    /// Adds a dense f32 block (`pixels · channels` values).
    #[inline(always)]
    fn dense_f32<H: HalfToF32>(
        &mut self,
        half: H,
        v: &[f32],
        channels: usize,
        weight: [f32; 3],
        rgb: &mut [f32],
    ) {
        if channels == 3 {
            dense_rgb(half, weight, v, rgb);
        } else {
            self.used.planes = true;
            dense_grey(half, weight, v, &mut self.planes, self.block_pixels, 0);
        }
    }

    /// Adds a dense f16 block (`pixels · channels` values), converted in L1-sized pieces into the staging array
    /// (not a fresh stack buffer, which would be zeroed on every call).
    #[inline(always)]
    fn dense_f16<H: HalfToF32>(
        &mut self,
        half: H,
        v: &[f16],
        channels: usize,
        weight: [f32; 3],
        rgb: &mut [f32],
    ) {
        let buf = &mut self.staging[..HALF_CHUNK];
        if channels == 3 {
            half.dense_rgb_f16(weight, v, rgb, buf);
        } else {
            self.used.planes = true;
            for (i, x) in v.chunks(HALF_CHUNK).enumerate() {
                let b = &mut buf[..x.len()];
                half.convert(x, b);
                dense_grey(half, weight, b, &mut self.planes, self.block_pixels, i * HALF_CHUNK);
            }
        }
    }

    /// A sparse block in the baseline build: per chunk of up to `CHUNK` stored pixels, `decode` the values into
    /// the staging array (a contiguous, vectorised pass), then scatter them into the RGBx accumulator.
    ///
    /// For colour values `decode` also multiplies by the weight pattern it is given (`w[i mod 3]` for value i; the
    /// chunk starts at a pixel boundary), so the scatter is a plain 4-lane add. Grey values get no pattern: they
    /// are decoded as they are and the scatter multiplies each by the three weights.
    #[inline(always)]
    fn sparse<T>(
        &mut self,
        index: PixelIndex<'_>,
        value: &[T],
        channels: usize,
        w: [f32; 3],
        decode: impl Fn(&[T], &mut [f32], Option<&[f32; LANES]>),
    ) {
        let wp: [f32; LANES] = std::array::from_fn(|i| w[i % 3]);
        let wp = (channels == 3).then_some(&wp);
        let w4 = [w[0], w[1], w[2], 0.0];
        let n = index.len();
        for start in (0..n).step_by(CHUNK) {
            let end = (start + CHUNK).min(n);
            let values = &value[start * channels..end * channels];
            decode(values, &mut self.staging[..values.len()], wp);
            let staging = &*self.staging;
            match (index, channels) {
                (PixelIndex::U8(i), 3) => {
                    scatter_rgb(&i[start..end], staging, reach::<256>(&mut self.sparse))
                }
                (PixelIndex::U8(i), _) => {
                    scatter_grey(&i[start..end], w4, staging, reach::<256>(&mut self.sparse))
                }
                (PixelIndex::U16(i), 3) => {
                    scatter_rgb(&i[start..end], staging, reach::<65536>(&mut self.sparse))
                }
                (PixelIndex::U16(i), _) => {
                    scatter_grey(&i[start..end], w4, staging, reach::<65536>(&mut self.sparse))
                }
            }
        }
    }

    /// Writes the block's RGB sums into `out` (`pixels · 3` values, `out[3p + c]`) and zeroes the accumulators.
    ///
    /// Per value: ((dense colour + dense grey) + sparse) + colour frame, each added only if something was
    /// accumulated into it; the colour-frame sum of channel c at pixel p is
    /// `e₁[c] · F(3c) + e₂[c] · F(3c + 1) + n[c] · F(3c + 2)` with `frames[p]`'s axes.
    #[inline(always)]
    fn finish_into<H: HalfToF32>(&mut self, half: H, out: &mut [f32], frames: &[ColourFrame]) {
        let p = self.pixels;
        debug_assert_eq!(out.len(), 3 * p);
        let used = self.used;
        if used.planes {
            let bp = self.block_pixels;
            let (r, rest) = self.planes.split_at(bp);
            let (g, b) = rest.split_at(bp);
            for (((o, r), g), b) in out.chunks_exact_mut(3).zip(r).zip(g).zip(b) {
                o[0] += r;
                o[1] += g;
                o[2] += b;
            }
            self.planes.fill(0.0);
        }
        if used.sparse {
            for (o, s) in out.chunks_exact_mut(3).zip(&self.sparse) {
                o[0] += s[0];
                o[1] += s[1];
                o[2] += s[2];
            }
            // Stored indices are below B in a valid file; a corrupt one may have written anywhere the index type
            // reaches, which no block ever reads, so only the first B entries need clearing.
            self.sparse[..self.block_pixels].fill([0.0; 4]);
        }
        if used.frame {
            half.frame_finish(out, frames, &self.frame, self.frame_stride);
            // No zeroing: `frame_terms` overwrites the block's values of every plane.
        }
        self.used = Used::default();
    }
}

/// `acc[i] += w[i mod 3] · v[i]` over interleaved RGB values (`acc.len() == v.len()`, a multiple of 3), with
/// `half`'s [`mul_add`](HalfToF32::mul_add).
#[inline(always)]
fn dense_rgb<H: HalfToF32>(half: H, w: [f32; 3], v: &[f32], acc: &mut [f32]) {
    let wp: [f32; LANES] = std::array::from_fn(|i| w[i % 3]);
    let mut ac = acc.chunks_exact_mut(LANES);
    let mut vc = v.chunks_exact(LANES);
    for (a, x) in (&mut ac).zip(&mut vc) {
        for i in 0..LANES {
            a[i] = half.mul_add(wp[i], x[i], a[i]);
        }
    }
    // The remainders start at a multiple of LANES, hence of 3.
    for (i, (a, &x)) in ac.into_remainder().iter_mut().zip(vc.remainder()).enumerate() {
        *a = half.mul_add(w[i % 3], x, *a);
    }
}

/// `d[i] = wp[i mod LANES] · f(v[i])`, or `f(v[i])` without a pattern: decoding into the staging array.
#[inline(always)]
fn weighted<T: Copy>(v: &[T], d: &mut [f32], wp: Option<&[f32; LANES]>, f: impl Fn(T) -> f32) {
    match wp {
        Some(wp) => {
            let mut dc = d.chunks_exact_mut(LANES);
            let mut vc = v.chunks_exact(LANES);
            for (d, v) in (&mut dc).zip(&mut vc) {
                for i in 0..LANES {
                    d[i] = wp[i] * f(v[i]);
                }
            }
            for ((d, &v), w) in dc.into_remainder().iter_mut().zip(vc.remainder()).zip(wp) {
                *d = w * f(v);
            }
        }
        None => {
            for (d, &v) in d.iter_mut().zip(v) {
                *d = f(v);
            }
        }
    }
}

/// `acc[i] += w[i mod 3] · q[i]` over interleaved quantized RGB values (`w` holds `weight · scale`), with
/// `half`'s [`mul_add`](HalfToF32::mul_add).
#[inline(always)]
fn dense_rgb_i8<H: HalfToF32>(half: H, w: [f32; 3], q: &[i8], acc: &mut [f32]) {
    let wp: [f32; LANES] = std::array::from_fn(|i| w[i % 3]);
    let mut ac = acc.chunks_exact_mut(LANES);
    let mut qc = q.chunks_exact(LANES);
    for (a, x) in (&mut ac).zip(&mut qc) {
        for i in 0..LANES {
            a[i] = half.mul_add(wp[i], x[i] as f32, a[i]);
        }
    }
    for (i, (a, &x)) in ac.into_remainder().iter_mut().zip(qc.remainder()).enumerate() {
        *a = half.mul_add(w[i % 3], x as f32, *a);
    }
}

/// `planes[c · stride + p] += w[c] · q[p]`: quantized grey values lit by colour light, with `half`'s
/// [`mul_add`](HalfToF32::mul_add).
#[inline(always)]
fn dense_grey_i8<H: HalfToF32>(half: H, w: [f32; 3], q: &[i8], planes: &mut [f32], stride: usize) {
    let (r, rest) = planes.split_at_mut(stride);
    let (g, b) = rest.split_at_mut(stride);
    for (((r, g), b), &x) in r.iter_mut().zip(g.iter_mut()).zip(b.iter_mut()).zip(q) {
        let x = x as f32;
        *r = half.mul_add(w[0], x, *r);
        *g = half.mul_add(w[1], x, *g);
        *b = half.mul_add(w[2], x, *b);
    }
}

/// `planes[c · stride + first + p] += w[c] · v[p]`: grey values lit by colour light, with `half`'s
/// [`mul_add`](HalfToF32::mul_add).
#[inline(always)]
fn dense_grey<H: HalfToF32>(
    half: H,
    w: [f32; 3],
    v: &[f32],
    planes: &mut [f32],
    stride: usize,
    first: usize,
) {
    let (r, rest) = planes.split_at_mut(stride);
    let (g, b) = rest.split_at_mut(stride);
    let n = v.len();
    let (r, g, b) = (&mut r[first..first + n], &mut g[first..first + n], &mut b[first..first + n]);
    for (((r, g), b), &x) in r.iter_mut().zip(g.iter_mut()).zip(b.iter_mut()).zip(v) {
        *r = half.mul_add(w[0], x, *r);
        *g = half.mul_add(w[1], x, *g);
        *b = half.mul_add(w[2], x, *b);
    }
}

/// `sparse[index[j]][c] += w[c] · f(v[channels · j + c'])` (c' = c for colour, 0 for grey) with `half`'s
/// [`mul_add`](HalfToF32::mul_add): the plain loop of [`HalfToF32::scatter`].
#[inline(always)]
fn scatter_with<H: HalfToF32, T: Copy>(
    half: H,
    index: PixelIndex<'_>,
    v: &[T],
    channels: usize,
    w: [f32; 3],
    sparse: &mut Vec<[f32; 4]>,
    f: impl Fn(T) -> f32,
) {
    #[inline(always)]
    fn go<H: HalfToF32, T: Copy, const N: usize, I: Copy + Into<usize>>(
        half: H,
        index: &[I],
        v: &[T],
        channels: usize,
        w: [f32; 3],
        acc: &mut [[f32; 4]; N],
        f: impl Fn(T) -> f32,
    ) {
        for (&i, x) in index.iter().zip(v.chunks_exact(channels)) {
            let a = &mut acc[i.into()];
            for c in 0..3 {
                a[c] = half.mul_add(w[c], f(x[if channels == 3 { c } else { 0 }]), a[c]);
            }
        }
    }
    match index {
        PixelIndex::U8(i) => go(half, i, v, channels, w, reach::<256>(sparse), f),
        PixelIndex::U16(i) => go(half, i, v, channels, w, reach::<65536>(sparse), f),
    }
}

/// The sparse accumulator as far as an index of the type reaches (`N` = 256 for u8 indices, 65536 for u16).
#[inline(always)]
fn reach<const N: usize>(sparse: &mut Vec<[f32; 4]>) -> &mut [[f32; 4]; N] {
    if sparse.len() < N {
        // Files with u16 indices have blocks of more than 256 pixels, for which `new` allocates 65536 entries;
        // this only guards that invariant.
        sparse.resize(N, [0.0; 4]);
    }
    (&mut sparse[..N]).try_into().unwrap_or_else(|_| unreachable!("N entries"))
}

/// Weighted colour values: `acc[index[j]] += (s[3j], s[3j+1], s[3j+2], s[3j+3])`. The fourth lane (the next
/// pixel's first value, or the pad) only ever lands in the scratch lane.
// The baseline's (the wide builds fuse the decoding into the scatter, `scatter_avx2`). Not inlined: an AVX2
// build of this staged scatter measured 10-13 per cent slower (`cargo bench -p relight --bench render_kernels`,
// Intel Xeon).
#[inline(never)]
fn scatter_rgb<const N: usize, I: Copy + Into<usize>>(
    index: &[I],
    s: &Staging,
    acc: &mut [[f32; 4]; N],
) {
    // At most CHUNK pixels, which lets the compiler drop the bound checks of the 4-value reads.
    let index = &index[..index.len().min(CHUNK)];
    for (j, &i) in index.iter().enumerate() {
        let x: &[f32; 4] = s[3 * j..3 * j + 4].try_into().unwrap_or_else(|_| unreachable!());
        let a = &mut acc[i.into()];
        for c in 0..4 {
            a[c] += x[c];
        }
    }
}

/// Colour f32 values straight from the file: `acc[index[j]][c] += w[c] · v[3j + c]` (the same products and sums
/// as weighting into the staging array first, so the same bits).
#[inline(never)]
fn scatter_rgb_f32<const N: usize, I: Copy + Into<usize>>(
    index: &[I],
    w: [f32; 3],
    v: &[f32],
    acc: &mut [[f32; 4]; N],
) {
    for (&i, x) in index.iter().zip(v.chunks_exact(3)) {
        let a = &mut acc[i.into()];
        a[0] += w[0] * x[0];
        a[1] += w[1] * x[1];
        a[2] += w[2] * x[2];
    }
}

/// Grey values lit by colour light: `acc[index[j]] += w · s[j]`.
// The baseline's (the wide builds fuse the decoding into the scatter, `scatter_avx2`). Not inlined: an AVX2
// build of this staged scatter measured 10-13 per cent slower (`cargo bench -p relight --bench render_kernels`,
// Intel Xeon).
#[inline(never)]
fn scatter_grey<const N: usize, I: Copy + Into<usize>>(
    index: &[I],
    w: [f32; 4],
    s: &Staging,
    acc: &mut [[f32; 4]; N],
) {
    for (&i, &x) in index.iter().zip(s.iter()) {
        let a = &mut acc[i.into()];
        for c in 0..4 {
            a[c] += w[c] * x;
        }
    }
}

/// Asks for a stored block's bytes (indices and values) as `prefetch` says, so that they are on their way into
/// the cache before the kernel needs them. Returns what the loads of [`Prefetch::Whole`] (and of
/// [`Prefetch::Head`] off x86-64) read, folded, only to keep them.
#[inline(always)]
fn ask_ahead(data: BlockData<'_>, prefetch: Prefetch) -> u32 {
    #[inline(always)]
    fn lines<T: Copy>(s: &[T], prefetch: Prefetch, bits: impl Fn(T) -> u32) -> u32 {
        let size = std::mem::size_of::<T>();
        let step = (64 / size).max(1);
        match prefetch {
            Prefetch::Off => 0,
            Prefetch::Whole => s.iter().step_by(step).fold(0, |a, &x| a ^ bits(x)),
            Prefetch::Head => {
                let head = &s[..s.len().min(PREFETCH_HEAD_BYTES / size)];
                #[cfg(target_arch = "x86_64")]
                {
                    head.iter().step_by(step).for_each(prefetch_line);
                    0
                }
                #[cfg(not(target_arch = "x86_64"))]
                head.iter().step_by(step).fold(0, |a, &x| a ^ bits(x))
            }
        }
    }
    let index = |i: PixelIndex<'_>| match i {
        PixelIndex::U8(i) => lines(i, prefetch, u32::from),
        PixelIndex::U16(i) => lines(i, prefetch, u32::from),
    };
    match data {
        BlockData::Zero => 0,
        BlockData::DenseF32(v) => lines(v, prefetch, f32::to_bits),
        BlockData::DenseF16(v) => lines(v, prefetch, |x| x.to_bits().into()),
        BlockData::SparseF32 { index: i, value } => index(i) ^ lines(value, prefetch, f32::to_bits),
        BlockData::SparseF16 { index: i, value } => {
            index(i) ^ lines(value, prefetch, |x| x.to_bits().into())
        }
        BlockData::Quantized { index: i, value, .. } => {
            index(i) ^ lines(value, prefetch, |x| x as u8 as u32)
        }
        // Colour-frame payloads are prefetched strip by strip by `frame_terms`, which reads them pixel-major.
        BlockData::FramePlanes { .. } => 0,
    }
}

/// Asks the CPU to bring the cache line holding `*at` towards its L1 cache (x86-64: `prefetcht0`): a hint with no
/// effect on memory or results, for loops whose next addresses are known but which no hardware prefetcher
/// predicts (the kernels' blocks ahead, [`Prefetch::Head`]; relight's area sampler, whose prefix lookups land a
/// run's worth of columns apart in tables of tens of MB). A no-op off x86-64. The workspace's one cache hint.
#[inline(always)]
pub fn prefetch_line<T>(at: &T) {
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

#[cfg(test)]
pub(crate) use tests::random_frame as random_frame_for_tests;

#[cfg(test)]
mod tests;
