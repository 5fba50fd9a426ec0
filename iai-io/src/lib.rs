//! File formats for illumination adjustable images (`.iai`) and lightmaps (`.lmap`), captured-data import, and HDR
//! picture input/output.
//!
//! All file input and output of the isocube-relight project lives here, so the engine (`relight`) is pure
//! computation.
//!
//! - [`IaiWriter`] / [`IaiReader`]: an IAI, M reference images of one scene under M directional lights, written as a
//!   stream and read in memory, by memory map or streamed by positioned reads with bounded buffers
//!   ([`IaiReader::open_streaming`]), by image, pixel range or tile of pixels across all directions.
//! - [`LmapWriter`] / [`LmapReader`]: M lightmaps in pixel blocks, with an index so a renderer touches only the
//!   blocks of the lightmaps it selects, through zero-copy [`BlockView`]s.
//! - [`Camera`]: the `camera` metadata key (a pinhole camera as JSON), validated on reading, and the ray each
//!   pixel looks along ([`PinholeFrame::ray_direction`], the one statement of the pixel convention).
//! - [`import`]: a folder of per-light photographs plus an RTI `.lp` or JSON light list → `.iai`.
//! - [`Image`], [`read_picture`], [`EnvMap`]: EXR (any compression the `exr` crate reads, including DWAB),
//!   Radiance `.hdr`, PNG, PFM; environment maps in lat-long, angular light-probe and cross cube-map layouts.
//! - [`write_atomic`]: the atomic write behind every writer here, for whole files of other formats (reports, tables).
//!
//! The byte layouts are specified in `FORMAT.md` beside this crate's manifest.
//!
//! # Conventions
//! - World frame: right-handed, z up; longitude φ = atan2(y, x); polar angle θ from +z; radians.
//! - Pictures: row 0 at the top, x to the right, channels interleaved, linear radiance in f32.
//! - Cameras: pixel (x, y) of a W × H image looks through ((x + ½)/W, (y + ½)/H) of the image plane, row 0 at
//!   the top, spanning the vertical field of view and the aspect ratio W/H ([`PinholeFrame`]).
//! - Covered pixels: pixels where the coverage mask is set, numbered in row-major order; all per-pixel data in
//!   `.iai`/`.lmap` is indexed by this covered-pixel index.
//! - Files: little-endian, 64-byte-aligned payloads, CRC-32 (IEEE) checksums, written atomically (temporary
//!   file in the same directory, fsync, rename). Readers never panic on file contents and never allocate more
//!   than the file holds (plus `Limits` for decoded pictures).
//!
//! # Examples
//! Each entry point has a runnable example: [`IaiWriter`] (write an IAI, read a tile back), [`LmapWriter`] (write
//! lightmaps, accumulate a block), [`read_picture`] and [`EnvMap`]. A renderer's inner loop looks like this:
//!
//! ```no_run
//! # fn main() -> Result<(), iai_io::Error> {
//! // SAFETY: nothing modifies the file while it is mapped.
//! let lmap = unsafe { iai_io::LmapReader::open_mmap("scene.lmap")? };
//! let selected: Vec<(usize, [f32; 3])> = vec![(0, [1.0; 3]), (17, [0.2, 0.3, 0.1])]; // (k, μ_k per channel)
//! for &(k, _) in &selected {
//!     lmap.verify_lightmap(k)?; // once per newly selected lightmap, off the hot path
//! }
//! let weights: Vec<[f32; 3]> = selected.iter().map(|&(_, mu)| mu).collect();
//! let mut sum = iai_io::BlockSum::new(lmap.header().block_pixels as usize, iai_io::Simd::Best);
//! let mut frame = vec![0.0; lmap.covered_pixels() * 3]; // RGB
//! let mut blocks = Vec::new();
//! for b in 0..lmap.block_count() {
//!     let r = lmap.block_range(b);
//!     blocks.clear();
//!     blocks.extend(selected.iter().map(|&(k, _)| lmap.block(k, b)));
//!     sum.sum_into(&blocks, &weights, &mut frame[3 * r.start..3 * r.end]);
//! }
//! # Ok(()) }
//! ```
//!
//! # Safety
//! The `unsafe` code is the memory map behind [`IaiReader::open_mmap`] and [`LmapReader::open_mmap`] (see their
//! `# Safety` sections) and, inside [`BlockSum`], the calls of the kernels compiled for AVX2 + FMA + F16C and of the
//! F16C conversion, each made only after the running CPU was found to have those features. Every other path is
//! safe and validates everything.
//!
//! # Crate features
//! None.

#![deny(unsafe_code)]

/// The README's examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;

mod atomic;
mod block;
mod camera;
pub mod envmap;
mod error;
mod iai;
pub mod import;
mod limits;
mod lmap;
#[allow(unsafe_code)]
mod mmap;
pub mod picture;
mod registered;
mod storage;
#[cfg(test)]
mod testutil;
mod types;
mod wire;

pub use atomic::write_atomic;
pub use block::{
    BlockData, BlockSum, BlockView, ColourFrame, FRAME_TOLERANCE, MAX_FRAME_STEP, PLANE_WIDTHS,
    PREFETCH_HEAD_BYTES, PixelIndex, Prefetch, Simd, frame_planes_len, plane_bytes, plane_values,
    prefetch_line,
};
pub use camera::{Camera, CameraError, CameraFloat, Pinhole, PinholeFrame};
pub use envmap::{EnvLayout, EnvMap, EnvMapOptions, Orientation};
pub use error::{Error, Part, Result};
pub use iai::{
    DirectionSource, IAI_MAGIC, IAI_VERSION, IaiHeader, IaiReader, IaiWriter, ImageView,
};
pub use limits::{Limits, ReadOptions};
pub use lmap::{
    Basis, BlockEncoding, BlockEntry, Codec, CoefficientRecord, FrameCoding, FramePlan, LMAP_MAGIC,
    LMAP_VERSION, LmapHeader, LmapReader, LmapSummary, LmapWriteOptions, LmapWriter,
    MAX_BLOCK_PIXELS, MAX_QUANT_STEP, PcaGrid, QuantScale, Quantization, Sparsity,
};
pub use picture::{
    Image, Picture, PictureOptions, Response, SamplePolicy, SampleReport, read_picture,
};
pub use registered::REGISTERED_KEYS;
pub use types::{Channels, Mask, Metadata, SampleType};

/// Re-export of the `f16` type used in views.
pub use half::f16;
