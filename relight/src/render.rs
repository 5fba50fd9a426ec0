//! The renderer (eq. 14 of the seed paper): a frame as the weighted sum of the selected lightmaps,
//! I(x) ≈ Σ_j μ_{k_j} · λ_{k_j}(x), reading nothing but the selected lightmaps' blocks.
//!
//! The sum is a sparse-matrix × sparse-vector product bound by memory bandwidth. The renderer works in the
//! file's pixel blocks, in parallel (rayon), with one in-cache accumulator per block; for each selected lightmap
//! it decodes the block's stored values on the fly (dense f32, dense f16, sparse with u8/u16 indices and f32/f16
//! values, quantized i8 × scale) in loops the compiler vectorises, built for the baseline and for AVX2 + FMA +
//! F16C and chosen at run time ([`Simd`]), so a default build runs on any x86-64 and uses what the CPU has.
//!
//! # Determinism and accumulation order
//! Terms are sorted by lightmap index (duplicates merged, weights summed) before rendering, and each pixel
//! belongs to exactly one block, so the output is bit-identical whatever the order of the terms, the order in
//! which blocks are processed, or the number of threads, for one instruction set ([`Simd`]; the AVX2 build fuses
//! each product with its sum, so its bits differ from the baseline build's, by at most twice
//! `iai_io::BlockSum::rounding_bound` · Σ|w·λ| per value). Against the exact sum, each output value v of n terms
//! obeys the classic bound of recursive summation,
//!
//! ```math
//! |v - \textstyle\sum_j w_j \lambda_j| \le \gamma_{n+2} \textstyle\sum_j |w_j \lambda_j|,
//! \qquad \gamma_m = \frac{m\,\varepsilon}{1 - m\,\varepsilon},\ \varepsilon = 2^{-24},
//! ```
//!
//! with λ_j the lightmap values as iai-io decodes them (`q · scale` for quantized blocks, whose weight and
//! scale the renderer multiplies first: one rounding more than plain recursive summation's γ_{n+1}); the tests
//! hold it for random terms, every encoding, both channel counts, masks and block sizes.
//!
//! # Non-finite values
//! NaN and ±∞ never reach an output without an error: weights are checked before rendering
//! ([`RenderError::NonFiniteWeight`]), and every output block is scanned while it is still in cache
//! ([`RenderError::NonFiniteLightmap`] names the lightmap and block holding the bad value, which only a corrupt
//! file can hold since writers reject non-finite values; [`RenderError::NonFiniteOutput`] names the pixel where
//! finite terms overflowed). Corrupt files are caught earlier by the checksums, which the renderer verifies once per
//! lightmap the first time it is selected ([`Verify::OnFirstUse`], the default).

use std::sync::atomic::{AtomicBool, Ordering};

use iai_io::{
    BlockEncoding, BlockSum, BlockView, Camera, EnvMap, IaiReader, Image, LmapReader, Mask,
    Metadata, Orientation,
};
use rayon::prelude::*;

pub use iai_io::{Prefetch, Simd};

use crate::Term;

/// Everything that can go wrong while rendering.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    /// A term names a lightmap the set does not have.
    #[error("term for lightmap {k} is out of range: the lightmap set has {count} lightmaps")]
    TermOutOfRange {
        /// The term's lightmap index.
        k: u32,
        /// M, the number of lightmaps.
        count: usize,
    },
    /// A term's weight (after merging duplicate terms) is NaN or infinite.
    #[error("the weight of lightmap {k} is not finite: {weight:?}")]
    NonFiniteWeight {
        /// The term's lightmap index.
        k: u32,
        /// The weight per channel.
        weight: [f32; 3],
    },
    /// An output buffer has the wrong size.
    #[error("output buffer holds {found} values, expected {expected}")]
    OutputLength {
        /// Values the renderer writes.
        expected: usize,
        /// Values the buffer holds.
        found: usize,
    },
    /// A selected lightmap's stored block holds NaN or ∞ (a corrupt file: writers reject such values).
    #[error("{}: lightmap {k} block {block} holds a non-finite value", file.display())]
    NonFiniteLightmap {
        /// The file.
        file: std::path::PathBuf,
        /// The lightmap.
        k: usize,
        /// The block.
        block: usize,
    },
    /// The sum of finite terms overflowed f32 at a pixel.
    #[error("pixel (x {x}, y {y}) channel {channel} overflowed to {value}")]
    NonFiniteOutput {
        /// Column, from the left.
        x: u32,
        /// Row, from the top.
        y: u32,
        /// Channel (0 = R).
        channel: usize,
        /// The value.
        value: f32,
    },
    /// The flat background colour is not finite.
    #[error("the background colour is not finite: {color:?}")]
    NonFiniteBackground {
        /// The colour.
        color: [f32; 3],
    },
    /// A selected lightmap failed its checksum or index verification.
    #[error("verifying lightmap {k}")]
    Verify {
        /// The lightmap.
        k: usize,
        /// What iai-io found.
        #[source]
        source: iai_io::Error,
    },
    /// An environment background needs the camera, which the file's metadata does not have.
    #[error(
        "{}: no `camera` metadata, needed to show the environment behind background pixels",
        file.display()
    )]
    NoCamera {
        /// The file.
        file: std::path::PathBuf,
    },
    /// The file's `camera` metadata, needed for an environment background, is malformed.
    #[error("the environment background needs the file's camera")]
    Camera {
        /// What iai-io found (it names the file).
        #[source]
        source: iai_io::Error,
    },
}

/// When the renderer verifies the checksums (and sparse indices) of the lightmaps it reads.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Verify {
    /// Each lightmap once, the first time a frame selects it, before reading it (the default). Costs one pass
    /// over that lightmap's stored bytes; later frames pay nothing for it.
    #[default]
    OnFirstUse,
    /// Never: for readers opened with `from_bytes`/`open`, which verified everything, or for benchmarks. Corrupt
    /// values then still cannot reach an output unnoticed if they are non-finite (see the module docs).
    Never,
}

/// Options of a [`Renderer`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RenderOptions {
    /// Checksum verification of the lightmaps read.
    pub verify: Verify,
    /// The instruction set of the block kernels (the widest the CPU has, by default). The AVX2 build fuses each
    /// product with its sum, so the output differs from the baseline's in the last bits, within twice
    /// `iai_io::BlockSum::rounding_bound` · Σ|w·λ| per value.
    pub simd: Simd,
    /// How the block kernels ask for the lightmaps' blocks ahead of summing them (timing only: every choice
    /// gives the same bits). The default, [`Prefetch::Head`], hints the first lines of each block.
    pub prefetch: Prefetch,
}

/// What is shown at pixels the lightmaps do not cover (background pixels: rays that miss the scene).
#[derive(Clone, Copy, Debug)]
pub enum Background<'e> {
    /// A flat linear RGB colour.
    Color([f32; 3]),
    /// The environment seen along each background pixel's camera ray, turned by `rotation` as the lighting is
    /// (the frame's lighting is L(ω) = L₀(R⁻¹ω), `rotation.to_map` = R⁻¹; see ARCHITECTURE.md, Conventions).
    Environment {
        /// The environment map.
        env: &'e EnvMap,
        /// World → rotated frame, e.g. `Orientation::rotation_z(α)` for frame t of a sequence.
        rotation: Orientation,
    },
}

impl Default for Background<'_> {
    /// Black.
    fn default() -> Self {
        Background::Color([0.0; 3])
    }
}

/// What one render reads, from the index alone (no payload is touched to compute it).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RenderCost {
    /// Distinct lightmaps read (terms after merging duplicates and dropping zero weights and all-zero lightmaps).
    pub lightmaps: usize,
    /// Non-zero blocks read.
    pub blocks: u64,
    /// Stored values read (pixels × channels).
    pub values: u64,
    /// Payload bytes of those blocks.
    pub payload_bytes: u64,
    /// Payload bytes rounded up to whole 64-byte cache lines (payloads are 64-byte aligned): what memory delivers.
    pub line_bytes: u64,
    /// Index-table bytes read (32 per block of each lightmap read).
    pub index_bytes: u64,
    /// Colour-frame bytes read (24 per pixel of each block with a colour-frame term, once per frame).
    pub frame_bytes: u64,
}

impl RenderCost {
    /// Bytes memory must deliver: cache lines of payload plus index entries and colour frames.
    pub fn bytes_read(&self) -> u64 {
        self.line_bytes + self.index_bytes + self.frame_bytes
    }
}

/// Renders frames from a lightmap set: I(x) = Σ over the terms of `weight[c] · lightmap_k(x, c)`.
///
/// The output is always RGB: colour lightmaps contribute `weight[c] · value[c]` to channel c, grey lightmaps
/// `weight[c] · value` (so grey transport under colour light gives colour).
/// [`render_into`](Renderer::render_into) is the hot path into a caller-owned buffer over the covered pixels;
/// [`render`](Renderer::render) adds the background pixels and returns an [`Image`].
///
/// # Examples
/// ```
/// use iai_io::{Basis, Channels, LmapHeader, LmapReader, LmapWriteOptions, LmapWriter};
/// use relight::{Background, Renderer, Term};
/// # let dir = tempfile::tempdir()?;
/// # let path = dir.path().join("scene.lmap");
/// // Four grey lightmaps over a 2×1 image: lightmap k is [k, 1].
/// let header = LmapHeader::new(Basis::Sh { order: 1 }, 2, 1, Channels::Mono, 256, vec![1.0; 4]);
/// let mut w = LmapWriter::create(&path, &header, &LmapWriteOptions::default())?;
/// for k in 0..4 {
///     w.write_block(k, 0, &[k as f32, 1.0])?;
/// }
/// w.finish()?;
///
/// let lmap = LmapReader::open(&path)?;
/// let renderer = Renderer::new(&lmap);
/// let terms = [Term { k: 1, weight: [1.0, 2.0, 3.0] }, Term { k: 3, weight: [0.5; 3] }];
/// let mut frame = vec![0.0; renderer.output_len()];
/// renderer.render_into(&terms, &mut frame)?;
/// assert_eq!(frame, [2.5, 3.5, 4.5, 1.5, 2.5, 3.5]);
/// let image = renderer.render(&terms, &Background::Color([0.0; 3]))?;
/// assert_eq!(image.pixel(1, 0), &[1.5, 2.5, 3.5]);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct Renderer<'a> {
    lmap: &'a LmapReader,
    options: RenderOptions,
    verified: Vec<AtomicBool>,
    /// Covered pixels before each row (height + 1 values).
    row_start: Vec<usize>,
}

impl std::fmt::Debug for Renderer<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Renderer")
            .field("lmap", &self.lmap)
            .field("options", &self.options)
            .field("instruction_set", &self.instruction_set())
            .finish_non_exhaustive()
    }
}

impl<'a> Renderer<'a> {
    /// A renderer over `lmap` with default options (checksums verified on first use).
    pub fn new(lmap: &'a LmapReader) -> Renderer<'a> {
        Renderer::with_options(lmap, RenderOptions::default())
    }

    /// A renderer over `lmap` with `options`.
    pub fn with_options(lmap: &'a LmapReader, options: RenderOptions) -> Renderer<'a> {
        let h = lmap.header();
        let row_start = row_starts(h.width, h.height, h.mask.as_ref());
        let verified = (0..lmap.lightmap_count()).map(|_| AtomicBool::new(false)).collect();
        Renderer { lmap, options, verified, row_start }
    }

    /// The instruction set the block kernels run with on this CPU: `"AVX-512F+AVX2+FMA+F16C"`, `"AVX2+FMA+F16C"`
    /// or `"baseline"`.
    pub fn instruction_set(&self) -> &'static str {
        self.options.simd.instruction_set()
    }

    /// The lightmap set.
    pub fn lightmaps(&self) -> &'a LmapReader {
        self.lmap
    }

    /// The number of values [`render_into`](Renderer::render_into) writes: covered pixels × 3.
    pub fn output_len(&self) -> usize {
        self.lmap.covered_pixels() * 3
    }

    /// Renders the covered pixels into `out` (`output_len()` values: covered pixels in row-major order, RGB
    /// interleaved), overwriting it. Only the blocks of the selected lightmaps are read.
    ///
    /// # Errors
    /// [`RenderError::OutputLength`], [`RenderError::TermOutOfRange`], [`RenderError::NonFiniteWeight`] before
    /// anything is read; [`RenderError::Verify`] for a corrupt lightmap (with [`Verify::OnFirstUse`]);
    /// [`RenderError::NonFiniteLightmap`] or [`RenderError::NonFiniteOutput`] if an output value is not finite.
    /// After an error the contents of `out` are unspecified.
    pub fn render_into(&self, terms: &[Term], out: &mut [f32]) -> Result<(), RenderError> {
        if out.len() != self.output_len() {
            return Err(RenderError::OutputLength {
                expected: self.output_len(),
                found: out.len(),
            });
        }
        let terms = self.prepare(terms)?;
        if self.options.verify == Verify::OnFirstUse {
            self.verify(&terms)?;
        }
        let weights: Vec<[f32; 3]> = terms.iter().map(|&(_, w)| w).collect();
        let bp = self.lmap.header().block_pixels as usize;
        let result = out.par_chunks_mut(3 * bp).enumerate().try_for_each_init(
            || {
                let sum = BlockSum::new(bp, self.options.simd).with_prefetch(self.options.prefetch);
                (sum, Vec::with_capacity(terms.len()))
            },
            |(sum, views), (b, chunk)| self.render_block(&terms, &weights, b, sum, views, chunk),
        );
        match result {
            Ok(()) => Ok(()),
            Err(b) => Err(self.diagnose(&terms, b, out)),
        }
    }

    /// Renders block `b` into `chunk` (its 3 · pixels values); `Err(b)` if a value is not finite.
    fn render_block<'v>(
        &'v self,
        terms: &[(usize, [f32; 3])],
        weights: &[[f32; 3]],
        b: usize,
        sum: &mut BlockSum,
        views: &mut Vec<BlockView<'v>>,
        chunk: &mut [f32],
    ) -> Result<(), usize> {
        views.clear();
        views.extend(terms.iter().map(|&(k, _)| self.lmap.block(k, b)));
        sum.sum_into(views, weights, chunk);
        // The scan runs while the block is in L1; it is vectorised and costs little next to the sum.
        if chunk.iter().all(|v| v.is_finite()) { Ok(()) } else { Err(b) }
    }

    /// Renders a frame with `background` at the pixels the lightmaps do not cover.
    ///
    /// # Errors
    /// As [`render_into`](Renderer::render_into) and [`compose_into`](Renderer::compose_into).
    pub fn render(
        &self,
        terms: &[Term],
        background: &Background<'_>,
    ) -> Result<Image, RenderError> {
        let mut covered = vec![0.0; self.output_len()];
        self.render_into(terms, &mut covered)?;
        self.layout().compose(&covered, background)
    }

    /// Fills `image` (the set's width × height, 3 channels) from covered-pixel values (as
    /// [`render_into`](Renderer::render_into) writes them) and `background` at the other pixels.
    ///
    /// # Errors
    /// As [`FrameLayout::compose_into`].
    pub fn compose_into(
        &self,
        covered: &[f32],
        background: &Background<'_>,
        image: &mut Image,
    ) -> Result<(), RenderError> {
        self.layout().compose_into(covered, background, image)
    }

    /// Where the covered pixels of this set lie in the frame.
    pub fn layout(&self) -> FrameLayout<'_> {
        let h = self.lmap.header();
        FrameLayout {
            file: self.lmap.path(),
            width: h.width,
            height: h.height,
            mask: h.mask.as_ref(),
            metadata: &h.metadata,
            row_start: std::borrow::Cow::Borrowed(&self.row_start),
        }
    }

    /// What rendering `terms` reads, from the index alone.
    ///
    /// # Errors
    /// As the term checks of [`render_into`](Renderer::render_into).
    pub fn cost(&self, terms: &[Term]) -> Result<RenderCost, RenderError> {
        let terms = self.prepare(terms)?;
        let (nb, c) = (self.lmap.block_count(), self.lmap.channels() as u64);
        let mut cost = RenderCost { lightmaps: terms.len(), ..RenderCost::default() };
        let mut framed = vec![false; nb];
        for &(k, _) in &terms {
            cost.index_bytes += (std::mem::size_of::<iai_io::BlockEntry>() * nb) as u64;
            for (b, framed) in framed.iter_mut().enumerate() {
                let e = self.lmap.entry(k, b);
                if e.encoding() != BlockEncoding::Zero {
                    cost.blocks += 1;
                    cost.values += e.nnz as u64 * c;
                    cost.payload_bytes += e.len as u64;
                    cost.line_bytes += (e.len as u64).next_multiple_of(64);
                    *framed |= e.encoding() == BlockEncoding::FramePlanes;
                }
            }
        }
        for (b, _) in framed.iter().enumerate().filter(|(_, f)| **f) {
            cost.frame_bytes += 24 * self.lmap.block_range(b).len() as u64;
        }
        Ok(cost)
    }

    /// Checks the terms and returns them sorted by lightmap, duplicates merged, without zero weights or all-zero
    /// lightmaps.
    fn prepare(&self, terms: &[Term]) -> Result<Vec<(usize, [f32; 3])>, RenderError> {
        let m = self.lmap.lightmap_count();
        for t in terms {
            if t.k as usize >= m {
                return Err(RenderError::TermOutOfRange { k: t.k, count: m });
            }
            if !t.weight.iter().all(|w| w.is_finite()) {
                return Err(RenderError::NonFiniteWeight { k: t.k, weight: t.weight });
            }
        }
        let mut sorted: Vec<Term> = terms.to_vec();
        sorted.sort_unstable_by_key(|t| (t.k, t.weight.map(f32::to_bits)));
        let mut out: Vec<(usize, [f32; 3])> = Vec::with_capacity(sorted.len());
        for t in sorted {
            match out.last_mut() {
                Some((k, w)) if *k == t.k as usize => {
                    for (w, t) in w.iter_mut().zip(t.weight) {
                        *w += t;
                    }
                }
                _ => out.push((t.k as usize, t.weight)),
            }
        }
        if let Some(&(k, weight)) = out.iter().find(|(_, w)| !w.iter().all(|v| v.is_finite())) {
            return Err(RenderError::NonFiniteWeight { k: k as u32, weight });
        }
        let coefficients = self.lmap.coefficients();
        out.retain(|&(k, w)| w != [0.0; 3] && !coefficients[k].is_zero());
        Ok(out)
    }

    /// Verifies the lightmaps among `terms` not verified yet.
    fn verify(&self, terms: &[(usize, [f32; 3])]) -> Result<(), RenderError> {
        let new: Vec<usize> = terms
            .iter()
            .map(|&(k, _)| k)
            .filter(|&k| !self.verified[k].load(Ordering::Relaxed))
            .collect();
        new.par_iter().try_for_each(|&k| {
            self.lmap.verify_lightmap(k).map_err(|source| RenderError::Verify { k, source })?;
            self.verified[k].store(true, Ordering::Relaxed);
            Ok(())
        })
    }

    /// The error for a non-finite value in output block `b` (fully written into `out`).
    fn diagnose(&self, terms: &[(usize, [f32; 3])], b: usize, out: &[f32]) -> RenderError {
        for &(k, _) in terms {
            if self.lmap.block(k, b).has_non_finite() {
                return RenderError::NonFiniteLightmap {
                    file: self.lmap.path().to_owned(),
                    k,
                    block: b,
                };
            }
        }
        let r = self.lmap.block_range(b);
        let values = &out[3 * r.start..3 * r.end];
        let i = values.iter().position(|v| !v.is_finite()).unwrap_or(0);
        let (x, y) = self.pixel_position(r.start + i / 3);
        RenderError::NonFiniteOutput { x, y, channel: i % 3, value: values[i] }
    }

    /// The (x, y) of covered pixel `p`.
    fn pixel_position(&self, p: usize) -> (u32, u32) {
        self.layout().position(p)
    }
}

/// Where the covered pixels of an `.iai` or `.lmap` lie in the full frame, and what the frame needs to show the
/// environment behind the others (the `camera` metadata): turns covered-pixel values (covered pixels × 3, RGB,
/// covered-pixel order, as renders and brute-force images are laid out) into a picture.
#[derive(Clone, Debug)]
pub struct FrameLayout<'a> {
    file: &'a std::path::Path,
    width: u32,
    height: u32,
    mask: Option<&'a Mask>,
    metadata: &'a Metadata,
    /// Covered pixels before each row (height + 1 values).
    row_start: std::borrow::Cow<'a, [usize]>,
}

impl<'a> FrameLayout<'a> {
    /// The layout of a frame `width × height` whose covered pixels are `mask` (all if `None`), with the camera
    /// (if any) in `metadata`; `file` names the source in errors.
    ///
    /// # Panics
    /// If the mask's size differs from `width × height`.
    pub fn new(
        file: &'a std::path::Path,
        width: u32,
        height: u32,
        mask: Option<&'a Mask>,
        metadata: &'a Metadata,
    ) -> FrameLayout<'a> {
        if let Some(m) = mask {
            assert_eq!((m.width(), m.height()), (width, height), "the mask covers the frame");
        }
        FrameLayout {
            file,
            width,
            height,
            mask,
            metadata,
            row_start: std::borrow::Cow::Owned(row_starts(width, height, mask)),
        }
    }

    /// The layout of an `.lmap`'s lightmaps.
    pub fn of_lmap(lmap: &'a LmapReader) -> FrameLayout<'a> {
        let h = lmap.header();
        FrameLayout::new(lmap.path(), h.width, h.height, h.mask.as_ref(), &h.metadata)
    }

    /// The layout of an `.iai`'s reference images.
    pub fn of_iai(iai: &'a IaiReader) -> FrameLayout<'a> {
        let h = iai.header();
        FrameLayout::new(iai.path(), h.width, h.height, h.mask.as_ref(), &h.metadata)
    }

    /// The number of covered pixels.
    pub fn covered_pixels(&self) -> usize {
        self.row_start.last().copied().unwrap_or(0)
    }

    /// A new frame from covered-pixel values and `background` (see [`compose_into`](FrameLayout::compose_into)).
    ///
    /// # Errors
    /// As [`compose_into`](FrameLayout::compose_into).
    pub fn compose(
        &self,
        covered: &[f32],
        background: &Background<'_>,
    ) -> Result<Image, RenderError> {
        let mut image = Image::from_fn(self.width, self.height, 3, |_, _, _| {});
        self.compose_into(covered, background, &mut image)?;
        Ok(image)
    }

    /// Fills `image` (width × height, 3 channels) from `covered` (covered pixels × 3) and `background` at the
    /// other pixels.
    ///
    /// # Errors
    /// [`RenderError::OutputLength`] if `covered` or `image` has the wrong size; [`RenderError::NoCamera`] or
    /// [`RenderError::Camera`] for an environment background without valid camera metadata (only if the frame
    /// has background pixels); [`RenderError::NonFiniteBackground`] for a non-finite flat colour;
    /// [`RenderError::NonFiniteOutput`] for a non-finite covered value.
    pub fn compose_into(
        &self,
        covered: &[f32],
        background: &Background<'_>,
        image: &mut Image,
    ) -> Result<(), RenderError> {
        let (w, ht) = (self.width, self.height);
        if covered.len() != 3 * self.covered_pixels() {
            return Err(RenderError::OutputLength {
                expected: 3 * self.covered_pixels(),
                found: covered.len(),
            });
        }
        let expected = w as usize * ht as usize * 3;
        if image.channels() != 3 || image.pixels().len() != expected {
            return Err(RenderError::OutputLength { expected, found: image.pixels().len() });
        }
        if let Some(i) = covered.iter().position(|v| !v.is_finite()) {
            let (x, y) = self.position(i / 3);
            return Err(RenderError::NonFiniteOutput { x, y, channel: i % 3, value: covered[i] });
        }
        let camera = match background {
            Background::Color(c) if !c.iter().all(|v| v.is_finite()) => {
                return Err(RenderError::NonFiniteBackground { color: *c });
            }
            Background::Color(_) => None,
            Background::Environment { .. } if self.mask.is_none() => None,
            Background::Environment { .. } => Some(
                Camera::from_metadata(self.metadata, self.file)
                    .map_err(|source| RenderError::Camera { source })?
                    .ok_or_else(|| RenderError::NoCamera { file: self.file.to_owned() })?,
            ),
        };
        let mask = self.mask;
        image.pixels_mut().par_chunks_mut(3 * w as usize).enumerate().for_each(|(y, row)| {
            let y = y as u32;
            let mut p = self.row_start[y as usize];
            for (x, px) in row.chunks_exact_mut(3).enumerate() {
                let x = x as u32;
                if mask.is_none_or(|m| m.is_covered(x, y)) {
                    px.copy_from_slice(&covered[3 * p..3 * p + 3]);
                    p += 1;
                } else {
                    let rgb = match (background, &camera) {
                        (Background::Environment { env, rotation }, Some(cam)) => {
                            env.radiance(rotation.to_map(cam.ray_direction(x, y, w, ht)))
                        }
                        (Background::Color(c), _) => *c,
                        (Background::Environment { .. }, None) => [0.0; 3],
                    };
                    px.copy_from_slice(&rgb);
                }
            }
        });
        Ok(())
    }

    /// The (x, y) of covered pixel `p`.
    fn position(&self, p: usize) -> (u32, u32) {
        let y = self.row_start.partition_point(|&s| s <= p).saturating_sub(1);
        let mut left = p - self.row_start[y];
        for x in 0..self.width {
            if self.mask.is_none_or(|m| m.is_covered(x, y as u32)) {
                if left == 0 {
                    return (x, y as u32);
                }
                left -= 1;
            }
        }
        (0, y as u32)
    }
}

/// Covered pixels before each row (height + 1 values).
fn row_starts(width: u32, height: u32, mask: Option<&Mask>) -> Vec<usize> {
    let mut row_start = Vec::with_capacity(height as usize + 1);
    row_start.push(0);
    let mut covered = 0;
    for y in 0..height {
        covered += match mask {
            Some(m) => (0..width).filter(|&x| m.is_covered(x, y)).count(),
            None => width as usize,
        };
        row_start.push(covered);
    }
    row_start
}

#[cfg(test)]
mod tests;
