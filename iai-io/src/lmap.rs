//! The `.lmap` format: M lightmaps (one per wavelet or SH coefficient), stored as pixel blocks with an index table.
//!
//! Write with [`LmapWriter`] block row by block row (all lightmaps of block 0, then block 1, …); read with
//! [`LmapReader`], whose [`block`](LmapReader::block) returns a zero-copy [`BlockView`] for the renderer's hot
//! loop. The byte layout is in `FORMAT.md`.

use std::ops::Range;
use std::path::{Path, PathBuf};

use half::f16;
use half::slice::HalfFloatSliceExt;

use crate::atomic::AtomicFile;
use crate::block::{BlockData, BlockView, PixelIndex};
use crate::error::{Error, Part, Result};
use crate::limits::ReadOptions;
use crate::storage::{AlignedBytes, Storage};
use crate::types::{Channels, Mask, Metadata};
use crate::wire::{self, FIXED_LEN, SplitMix64};

/// The magic bytes of an `.lmap` file: `\x89LMP\r\n\x1a\n`.
pub const LMAP_MAGIC: [u8; 8] = *b"\x89LMP\r\n\x1a\n";

/// The `.lmap` format version this crate writes and reads.
pub const LMAP_VERSION: u32 = 1;

/// The largest block size: in-block indices are at most 16 bits.
pub const MAX_BLOCK_PIXELS: u32 = 65536;

/// The basis whose coefficients the lightmaps belong to, which fixes M and the meaning of index k.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Basis {
    /// Haar wavelets on the six faces of the isocube map of resolution n (M = 6n²); k = face·n² + row·n + column
    /// in the Mallat layout of each face.
    IsoHaar {
        /// Texels per face edge, a power of two ≥ 1.
        n: u32,
    },
    /// Haar wavelets on the six faces of the cube map of resolution n (M = 6n²), same indexing.
    CubeHaar {
        /// Texels per face edge, a power of two ≥ 1.
        n: u32,
    },
    /// Real spherical harmonics of degree l = 0..=order (M = (order + 1)²), k = l² + l + m.
    Sh {
        /// The highest degree.
        order: u32,
    },
}

impl Basis {
    /// The number of coefficients M, or `None` on overflow.
    pub fn coefficient_count(&self) -> Option<u64> {
        match *self {
            Basis::IsoHaar { n } | Basis::CubeHaar { n } => {
                (n as u64).checked_mul(n as u64)?.checked_mul(6)
            }
            Basis::Sh { order } => (order as u64 + 1).checked_mul(order as u64 + 1),
        }
    }

    fn code(&self) -> (u32, u32) {
        match *self {
            Basis::IsoHaar { n } => (0, n),
            Basis::CubeHaar { n } => (1, n),
            Basis::Sh { order } => (2, order),
        }
    }

    fn from_code(kind: u32, param: u32) -> Option<Basis> {
        match kind {
            0 if param.is_power_of_two() => Some(Basis::IsoHaar { n: param }),
            1 if param.is_power_of_two() => Some(Basis::CubeHaar { n: param }),
            2 => Some(Basis::Sh { order: param }),
            _ => None,
        }
    }
}

/// Everything about a lightmap set except the lightmaps.
#[derive(Clone, Debug, PartialEq)]
pub struct LmapHeader {
    /// The basis, which fixes M.
    pub basis: Basis,
    /// Image width in pixels, ≥ 1.
    pub width: u32,
    /// Image height in pixels, ≥ 1.
    pub height: u32,
    /// Channels per pixel.
    pub channels: Channels,
    /// Which pixels are stored; `None` stores all.
    pub mask: Option<Mask>,
    /// Covered pixels per block, 1..=65536 (the last block may be shorter). Blocks of ≤ 256 pixels use one-byte
    /// sparse indices. Typical: 256–4096, so a block's accumulator stays in L1/L2.
    pub block_pixels: u32,
    /// The support solid angle A_k of each basis function in steradians, M values (selection priority
    /// |μ_k|·A_k). Use 4π for global functions such as SH.
    pub support_solid_angles: Vec<f32>,
    /// Free-form metadata.
    pub metadata: Metadata,
}

impl LmapHeader {
    /// A header without mask or metadata.
    pub fn new(
        basis: Basis,
        width: u32,
        height: u32,
        channels: Channels,
        block_pixels: u32,
        support_solid_angles: Vec<f32>,
    ) -> LmapHeader {
        LmapHeader {
            basis,
            width,
            height,
            channels,
            mask: None,
            block_pixels,
            support_solid_angles,
            metadata: Metadata::new(),
        }
    }

    /// The number of lightmaps M (= `support_solid_angles.len()` in a valid header).
    pub fn lightmap_count(&self) -> usize {
        self.support_solid_angles.len()
    }

    /// The number of stored (covered) pixels P.
    pub fn covered_pixels(&self) -> usize {
        match &self.mask {
            Some(m) => m.covered_count(),
            None => self.width as usize * self.height as usize,
        }
    }

    /// The number of pixel blocks, ⌈P / block_pixels⌉.
    pub fn block_count(&self) -> usize {
        self.covered_pixels().div_ceil(self.block_pixels.max(1) as usize)
    }

    /// The covered-pixel indices of block `b`.
    pub fn block_range(&self, b: usize) -> Range<usize> {
        let bp = self.block_pixels as usize;
        let p = self.covered_pixels();
        (b * bp).min(p)..((b + 1) * bp).min(p)
    }

    fn validate(&self, file: &Path) -> Result<()> {
        let arg = |d: String| Err(Error::argument(file, d));
        if self.width == 0 || self.height == 0 {
            return arg(format!("image size {}x{} is empty", self.width, self.height));
        }
        if let Some(m) = &self.mask
            && (m.width(), m.height()) != (self.width, self.height)
        {
            return arg(format!(
                "mask is {}x{}, image {}x{}",
                m.width(),
                m.height(),
                self.width,
                self.height
            ));
        }
        if self.covered_pixels() == 0 {
            return arg("the mask covers no pixel".into());
        }
        if self.block_pixels == 0 || self.block_pixels > MAX_BLOCK_PIXELS {
            return arg(format!("block_pixels {} not in 1..=65536", self.block_pixels));
        }
        match self.basis {
            Basis::IsoHaar { n } | Basis::CubeHaar { n } if !n.is_power_of_two() => {
                return arg(format!("Haar resolution {n} is not a power of two"));
            }
            _ => {}
        }
        if self.basis.coefficient_count() != Some(self.support_solid_angles.len() as u64) {
            return arg(format!(
                "{} support solid angles for {:?}, which has {:?} coefficients",
                self.support_solid_angles.len(),
                self.basis,
                self.basis.coefficient_count()
            ));
        }
        if let Some(k) = self.support_solid_angles.iter().position(|a| !a.is_finite() || *a < 0.0) {
            return arg(format!(
                "support solid angle of lightmap {k} is {}",
                self.support_solid_angles[k]
            ));
        }
        Ok(())
    }

    fn index_bytes(&self) -> usize {
        if self.block_pixels <= 256 { 1 } else { 2 }
    }
}

/// The value type of stored lightmap values.
#[derive(Clone, Debug, PartialEq)]
pub enum Codec {
    /// f32, lossless.
    F32,
    /// f16, rounded to nearest (relative error ≤ 2⁻¹¹ for normal values); values beyond ±65504 are an error.
    F16,
    /// Signed 6–8-bit values times a scale, stored sparse one byte per value, dithered. Lossy.
    Quantized(Quantization),
}

/// Options of the quantized codec.
#[derive(Clone, Debug, PartialEq)]
pub struct Quantization {
    /// Bits per value, 6..=8: values q are integers with |q| ≤ 2^(bits−1) − 1, stored one byte each.
    pub bits: u8,
    /// Where the quantization step comes from.
    pub scale: QuantScale,
    /// Seed of the dither: the same seed gives the same file. Each (lightmap, block) draws from its own stream,
    /// so output does not depend on anything but the values.
    pub seed: u64,
}

/// The quantization step of the quantized codec.
#[derive(Clone, Debug, PartialEq)]
pub enum QuantScale {
    /// step = (max |value| in the block) / qmax, stored in the block's index entry.
    PerBlock,
    /// step = `max_abs[k]` / qmax for lightmap k, with `max_abs` supplied by the caller (M finite values ≥ 0,
    /// e.g. from a first pass over the data), since blocks arrive before a lightmap is complete. Values beyond
    /// `max_abs[k]` are clamped, and the error is recorded.
    PerLightmap(Vec<f32>),
}

/// Dense or sparse block layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sparsity {
    /// Always dense (unless all zero). Ignored by the quantized codec, which is always sparse.
    Dense,
    /// Always sparse (unless all zero).
    Sparse,
    /// Per block, whichever is smaller (ties: dense).
    Auto,
}

/// How `LmapWriter` encodes blocks. All-zero blocks are always stored as nothing.
#[derive(Clone, Debug, PartialEq)]
pub struct LmapWriteOptions {
    /// The value type.
    pub codec: Codec,
    /// Dense or sparse layout.
    pub sparsity: Sparsity,
    /// Values with |v| ≤ `zero_threshold` are stored as zero (0 = exact). The error is recorded.
    pub zero_threshold: f32,
}

impl Default for LmapWriteOptions {
    /// Lossless: f32, automatic sparsity, no threshold.
    fn default() -> LmapWriteOptions {
        LmapWriteOptions { codec: Codec::F32, sparsity: Sparsity::Auto, zero_threshold: 0.0 }
    }
}

/// How one block is stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum BlockEncoding {
    /// Nothing stored: all zero.
    Zero = 0,
    /// Dense f32.
    DenseF32 = 1,
    /// Dense f16.
    DenseF16 = 2,
    /// Sparse indices + f32 values.
    SparseF32 = 3,
    /// Sparse indices + f16 values.
    SparseF16 = 4,
    /// Sparse indices + i8 quantized values and a scale.
    QuantizedI8 = 5,
}

impl BlockEncoding {
    /// Every encoding, in code order.
    pub const ALL: [BlockEncoding; 6] = [
        BlockEncoding::Zero,
        BlockEncoding::DenseF32,
        BlockEncoding::DenseF16,
        BlockEncoding::SparseF32,
        BlockEncoding::SparseF16,
        BlockEncoding::QuantizedI8,
    ];

    /// The encoding of a stored code.
    pub fn from_code(code: u32) -> Option<BlockEncoding> {
        BlockEncoding::ALL.get(code as usize).copied()
    }

    fn value_size(self) -> usize {
        match self {
            BlockEncoding::Zero | BlockEncoding::QuantizedI8 => 1,
            BlockEncoding::DenseF32 | BlockEncoding::SparseF32 => 4,
            BlockEncoding::DenseF16 | BlockEncoding::SparseF16 => 2,
        }
    }

    fn is_sparse(self) -> bool {
        matches!(
            self,
            BlockEncoding::SparseF32 | BlockEncoding::SparseF16 | BlockEncoding::QuantizedI8
        )
    }
}

/// One entry of the block index table (32 bytes, little-endian): where block b of lightmap k is and how.
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct BlockEntry {
    /// Absolute byte offset of the payload, a multiple of 64; 0 for a zero block.
    pub offset: u64,
    /// Payload length in bytes; 0 for a zero block.
    pub len: u32,
    /// Stored pixels: the block's pixel count for dense blocks, the index count for sparse ones, 0 for zero.
    pub nnz: u32,
    /// The `BlockEncoding` code.
    pub encoding: u32,
    /// CRC-32 (IEEE) of the payload bytes; 0 for a zero block.
    pub crc: u32,
    /// The quantization step for `QuantizedI8`, else 0.
    pub scale: f32,
    /// Zero.
    pub reserved: u32,
}

impl BlockEntry {
    /// The entry's encoding (valid in any entry of an opened file).
    pub fn encoding(&self) -> BlockEncoding {
        BlockEncoding::from_code(self.encoding).unwrap_or(BlockEncoding::Zero)
    }
}

/// Per-lightmap metadata (64 bytes, little-endian), readable without touching any payload.
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct CoefficientRecord {
    /// The basis function's support solid angle A_k in steradians (supplied by the writer's caller).
    pub support_solid_angle: f32,
    /// The per-lightmap quantization step (`QuantScale::PerLightmap`), else 0.
    pub quant_scale: f32,
    /// The L2 norm √(Σ_p v²) of the lightmap's input values per channel (unused channels 0).
    pub l2: [f32; 3],
    /// The largest |value| of the input.
    pub max_abs: f32,
    /// The largest |stored − input| over the lightmap (0 for lossless storage).
    pub max_abs_error: f32,
    /// √(Σ (stored − input)²) over all pixels and channels.
    pub l2_error: f32,
    /// Stored pixels with at least one non-zero stored channel.
    pub nnz: u64,
    /// Payload bytes of the lightmap's blocks (excluding alignment padding).
    pub stored_bytes: u64,
    /// Blocks that are not `Zero`.
    pub nonzero_blocks: u32,
    /// Bit 0: every block is zero (the lightmap is stored as nothing). Other bits zero.
    pub flags: u32,
    /// Zero.
    pub reserved: [u32; 2],
}

impl CoefficientRecord {
    /// Whether the lightmap is all zero (stored as nothing).
    pub fn is_zero(&self) -> bool {
        self.flags & 1 != 0
    }
}

/// What the writer produced, returned by `finish`.
#[derive(Clone, Debug, PartialEq)]
pub struct LmapSummary {
    /// The file's size in bytes.
    pub file_bytes: u64,
    /// Blocks per encoding, indexed by `BlockEncoding` code.
    pub blocks_by_encoding: [u64; 6],
    /// Lightmaps stored as nothing.
    pub zero_lightmaps: usize,
    /// The largest per-lightmap `max_abs_error`.
    pub max_abs_error: f32,
    /// The largest per-lightmap `l2_error`.
    pub max_l2_error: f32,
}

/// The fixed 128-byte header (see FORMAT.md).
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct LmapFixed {
    magic: [u8; 8],
    endian: u32,
    version: u32,
    width: u32,
    height: u32,
    channels: u32,
    basis_kind: u32,
    basis_param: u32,
    block_pixels: u32,
    lightmap_count: u64,
    covered_pixels: u64,
    block_count: u64,
    index_bytes: u32,
    has_mask: u32,
    meta_len: u64,
    mask_offset: u64,
    coeff_offset: u64,
    index_offset: u64,
    data_offset: u64,
    file_len: u64,
    reserved: u32,
    header_crc: u32,
}

const _: () = assert!(std::mem::size_of::<LmapFixed>() == FIXED_LEN);
const _: () = assert!(std::mem::size_of::<BlockEntry>() == 32);
const _: () = assert!(std::mem::size_of::<CoefficientRecord>() == 64);

#[derive(Clone, Copy, Debug)]
struct Layout {
    mask_offset: u64,
    mask_len: u64,
    coeff_offset: u64,
    index_offset: u64,
    data_offset: u64,
}

fn layout(
    width: u32,
    height: u32,
    has_mask: bool,
    m: u64,
    nb: u64,
    meta_len: u64,
) -> Option<Layout> {
    let mut pos = (FIXED_LEN as u64).checked_add(meta_len)?;
    let (mut mask_offset, mut mask_len) = (0, 0);
    if has_mask {
        pos = wire::align_up(pos, 8)?;
        mask_offset = pos;
        mask_len = (width as u64 * height as u64).div_ceil(8);
        pos = pos.checked_add(mask_len)?;
    }
    let coeff_offset = wire::align_up(pos, 64)?;
    let index_offset = coeff_offset.checked_add(m.checked_mul(64)?)?;
    let data_offset =
        wire::align_up(index_offset.checked_add(m.checked_mul(nb)?.checked_mul(32)?)?, 64)?;
    Some(Layout { mask_offset, mask_len, coeff_offset, index_offset, data_offset })
}

/// Payload length of a sparse block.
fn sparse_len(nnz: usize, index_bytes: usize, channels: usize, value_size: usize) -> usize {
    (nnz * index_bytes).next_multiple_of(4) + nnz * channels * value_size
}

/// Writes an `.lmap` file as a stream, atomically: blocks arrive tile-major (all M lightmaps of block 0, then of
/// block 1, …) and go straight to disk; only the index (32 bytes per block) and coefficient table (64 bytes per
/// lightmap) are kept in memory and written at `finish`, into space reserved after the header.
///
/// Dropping the writer before `finish` deletes the temporary file and leaves any previous file intact.
///
/// # Examples
/// ```
/// use iai_io::{Basis, BlockData, Channels, LmapHeader, LmapReader, LmapWriteOptions, LmapWriter};
/// # let dir = tempfile::tempdir()?;
/// let path = dir.path().join("scene.lmap");
/// let header = LmapHeader::new(Basis::Sh { order: 1 }, 3, 1, Channels::Mono, 2, vec![4.0 * std::f32::consts::PI; 4]);
/// let mut w = LmapWriter::create(&path, &header, &LmapWriteOptions::default())?;
/// for b in 0..header.block_count() {
///     let pixels = header.block_range(b).len();
///     for k in 0..header.lightmap_count() {
///         let values: Vec<f32> = (0..pixels).map(|p| if k == 1 { (b * 2 + p) as f32 } else { 0.0 }).collect();
///         w.write_block(k, b, &values)?;
///     }
/// }
/// w.finish()?;
///
/// let lmap = LmapReader::open(&path)?;
/// assert!(lmap.coefficient(0).is_zero());
/// let mut acc = vec![0.0; 2];
/// lmap.block(1, 0).accumulate_into([0.5, 0.0, 0.0], &mut acc);
/// assert_eq!(acc, [0.0, 0.5]);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct LmapWriter {
    file: AtomicFile,
    header: LmapHeader,
    options: LmapWriteOptions,
    m: usize,
    nb: usize,
    c: usize,
    iw: usize,
    prefix_len: u64,
    pos: u64,
    next: (usize, usize),
    index: Vec<BlockEntry>,
    coeffs: Vec<CoefficientRecord>,
    l2_sq: Vec<[f64; 3]>,
    err_sq: Vec<f64>,
    blocks_by_encoding: [u64; 6],
    scratch: Scratch,
}

#[derive(Default)]
struct Scratch {
    input: Vec<f32>,
    stored: Vec<f32>,
    quant: Vec<i8>,
    bytes: Vec<u8>,
    half: Vec<f16>,
    tile: Vec<f32>,
}

impl LmapWriter {
    /// Starts writing `header` to `path` (through a temporary file in the same directory).
    ///
    /// # Errors
    /// `Error::Argument` for an inconsistent header (empty size, mask mismatch, `block_pixels` outside 1..=65536,
    /// a Haar resolution that is not a power of two, `support_solid_angles.len()` ≠ M, negative or non-finite
    /// A_k) or options (bits outside 6..=8, a `PerLightmap` scale list of the wrong length or with negative or
    /// non-finite values, a negative threshold); `Error::Io`.
    pub fn create(
        path: impl AsRef<Path>,
        header: &LmapHeader,
        options: &LmapWriteOptions,
    ) -> Result<LmapWriter> {
        let path = path.as_ref();
        header.validate(path)?;
        let m = header.lightmap_count();
        if !(options.zero_threshold >= 0.0 && options.zero_threshold.is_finite()) {
            return Err(Error::argument(
                path,
                format!("zero threshold {}", options.zero_threshold),
            ));
        }
        let mut coeffs = vec![bytemuck::Zeroable::zeroed(); m];
        if let Codec::Quantized(q) = &options.codec {
            if !(6..=8).contains(&q.bits) {
                return Err(Error::argument(
                    path,
                    format!("quantization bits {} not in 6..=8", q.bits),
                ));
            }
            if let QuantScale::PerLightmap(max_abs) = &q.scale {
                if max_abs.len() != m {
                    return Err(Error::argument(
                        path,
                        format!("{} per-lightmap scales for {m} lightmaps", max_abs.len()),
                    ));
                }
                if let Some(k) = max_abs.iter().position(|a| !a.is_finite() || *a < 0.0) {
                    return Err(Error::argument(
                        path,
                        format!("per-lightmap max |value| {} of lightmap {k}", max_abs[k]),
                    ));
                }
                let qmax = qmax(q.bits);
                for (r, a) in coeffs.iter_mut().zip(max_abs) {
                    let r: &mut CoefficientRecord = r;
                    r.quant_scale = quant_step(*a, qmax);
                }
            }
        }
        for (r, a) in coeffs.iter_mut().zip(&header.support_solid_angles) {
            r.support_solid_angle = *a;
        }
        let nb = header.block_count();
        let meta = wire::encode_metadata(&header.metadata);
        let lay = layout(
            header.width,
            header.height,
            header.mask.is_some(),
            m as u64,
            nb as u64,
            meta.len() as u64,
        )
        .ok_or_else(|| Error::argument(path, "the index size overflows 64 bits"))?;
        let mut w = LmapWriter {
            file: AtomicFile::create(path)?,
            header: header.clone(),
            options: options.clone(),
            m,
            nb,
            c: header.channels.count(),
            iw: header.index_bytes(),
            prefix_len: lay.data_offset,
            pos: lay.data_offset,
            next: (0, 0),
            index: vec![bytemuck::Zeroable::zeroed(); m * nb],
            coeffs,
            l2_sq: vec![[0.0; 3]; m],
            err_sq: vec![0.0; m],
            blocks_by_encoding: [0; 6],
            scratch: Scratch::default(),
        };
        // Reserve the prefix; it is rewritten with the real tables at finish.
        let zeros = vec![0u8; 1 << 16];
        let mut left = lay.data_offset;
        while left > 0 {
            let n = left.min(zeros.len() as u64) as usize;
            w.file.write_all(&zeros[..n])?;
            left -= n as u64;
        }
        Ok(w)
    }

    /// The header being written.
    pub fn header(&self) -> &LmapHeader {
        &self.header
    }

    /// The (block, lightmap) the writer expects next.
    pub fn next_block(&self) -> (usize, usize) {
        self.next
    }

    /// Writes block `b` of lightmap `k`: the lightmap's values at the block's covered pixels
    /// ([`LmapHeader::block_range`]), channels interleaved (`values[p · channels + c]`).
    ///
    /// Calls must come in tile-major order: `(b, k)` = (0, 0), (0, 1), …, (0, M−1), (1, 0), …
    ///
    /// # Errors
    /// `Error::Argument` for an out-of-order call or a wrong length; `Error::BadSample` for a non-finite value
    /// (or, with the f16 codec, one beyond ±65504); `Error::Io`.
    pub fn write_block(&mut self, k: usize, b: usize, values: &[f32]) -> Result<()> {
        if (b, k) != self.next || b >= self.nb {
            return Err(Error::argument(
                self.file.path(),
                format!(
                    "block {b} of lightmap {k} written out of order (expected block {} of lightmap {})",
                    self.next.0, self.next.1
                ),
            ));
        }
        let bp = self.header.block_range(b).len();
        if values.len() != bp * self.c {
            return Err(Error::argument(
                self.file.path(),
                format!(
                    "block {b} of lightmap {k} has {} values, expected {}",
                    values.len(),
                    bp * self.c
                ),
            ));
        }
        let mut input = std::mem::take(&mut self.scratch.input);
        input.clear();
        input.extend_from_slice(values);
        let r = self.encode_and_write(k, b, &input);
        self.scratch.input = input;
        r?;
        self.next = if k + 1 == self.m { (b + 1, 0) } else { (b, k + 1) };
        Ok(())
    }

    /// Writes all M lightmaps of block `b` from a tile laid out `[pixel][channel][k]`
    /// (`values[(p · channels + c) · M + k]`), the layout of `IaiReader::read_tile_into` and of a per-pixel
    /// transform's output. Equivalent to `write_block(k, b, …)` for k = 0..M.
    ///
    /// # Errors
    /// As [`write_block`](LmapWriter::write_block); `b` must be the next block and no lightmap of it written yet.
    pub fn write_tile(&mut self, b: usize, values: &[f32]) -> Result<()> {
        let bp = self.header.block_range(b.min(self.nb)).len();
        let q = bp * self.c;
        if self.next != (b, 0) || b >= self.nb || values.len() != q * self.m {
            return Err(Error::argument(
                self.file.path(),
                format!(
                    "tile for block {b} with {} values (expected block {} and {} values)",
                    values.len(),
                    self.next.0,
                    q * self.m
                ),
            ));
        }
        const KS: usize = 16;
        let mut tile = std::mem::take(&mut self.scratch.tile);
        tile.resize(q * KS, 0.0);
        let m = self.m;
        let mut result = Ok(());
        'outer: for k0 in (0..m).step_by(KS) {
            let nk = KS.min(m - k0);
            for (s, row) in values.chunks_exact(m).enumerate() {
                for (d, &v) in row[k0..k0 + nk].iter().enumerate() {
                    tile[d * q + s] = v;
                }
            }
            for d in 0..nk {
                if let Err(e) = self.write_block(k0 + d, b, &tile[d * q..(d + 1) * q]) {
                    result = Err(e);
                    break 'outer;
                }
            }
        }
        self.scratch.tile = tile;
        result
    }

    fn encode_and_write(&mut self, k: usize, b: usize, input: &[f32]) -> Result<()> {
        let c = self.c;
        let path = self.file.path().to_path_buf();
        let bad = |v: f32, reason| Error::BadSample {
            file: path.clone(),
            part: Part::Block { lightmap: k, block: b },
            value: v,
            reason,
        };
        if let Some(i) = input.iter().position(|v| !v.is_finite()) {
            return Err(bad(input[i], "not finite"));
        }
        if matches!(self.options.codec, Codec::F16)
            && let Some(i) = input.iter().position(|v| v.abs() > f16::MAX.to_f32())
        {
            return Err(bad(input[i], "beyond the f16 range"));
        }
        // Statistics of the input.
        let rec = &mut self.coeffs[k];
        let (l2, max_abs) = sum_sq_and_max(input, input, c);
        rec.max_abs = rec.max_abs.max(max_abs);
        for (total, part) in self.l2_sq[k].iter_mut().zip(l2) {
            *total += part;
        }
        // The stored values, after threshold and value coding.
        let t = self.options.zero_threshold;
        let stored = &mut self.scratch.stored;
        stored.clear();
        stored.extend(input.iter().map(|&v| if v.abs() <= t { 0.0 } else { v }));
        let quant = &mut self.scratch.quant;
        let mut scale = 0.0f32;
        let (dense_enc, sparse_enc) = match &self.options.codec {
            Codec::F32 => (BlockEncoding::DenseF32, BlockEncoding::SparseF32),
            Codec::F16 => {
                let half = &mut self.scratch.half;
                half.resize(stored.len(), f16::ZERO);
                half.convert_from_f32_slice(stored);
                half.convert_to_f32_slice(stored);
                (BlockEncoding::DenseF16, BlockEncoding::SparseF16)
            }
            Codec::Quantized(q) => {
                let qm = qmax(q.bits);
                scale = match &q.scale {
                    QuantScale::PerBlock => {
                        quant_step(stored.iter().fold(0f32, |a, v| a.max(v.abs())), qm)
                    }
                    QuantScale::PerLightmap(_) => rec.quant_scale,
                };
                quant.clear();
                let mut rng = SplitMix64(
                    q.seed
                        ^ (k as u64).wrapping_mul(0xD1B5_4A32_D192_ED03)
                        ^ (b as u64).wrapping_mul(0xA24B_AED4_963E_E407),
                );
                for v in stored.iter_mut() {
                    let qv = if scale > 0.0 && *v != 0.0 {
                        (*v / scale + rng.next_f32()).floor().clamp(-qm, qm)
                    } else {
                        0.0
                    };
                    quant.push(qv as i8);
                    *v = qv * scale;
                }
                (BlockEncoding::QuantizedI8, BlockEncoding::QuantizedI8)
            }
        };
        // Errors.
        let (err_sq, max_err) = sum_sq_and_max(stored, input, c);
        rec.max_abs_error = rec.max_abs_error.max(max_err);
        self.err_sq[k] += err_sq.iter().sum::<f64>();
        let nnz = stored.chunks_exact(c).filter(|px| px.iter().any(|&v| v != 0.0)).count();
        rec.nnz += nnz as u64;
        let bp = input.len() / c;
        let encoding = if nnz == 0 {
            BlockEncoding::Zero
        } else if dense_enc == BlockEncoding::QuantizedI8 {
            sparse_enc
        } else {
            let vs = dense_enc.value_size();
            match self.options.sparsity {
                Sparsity::Dense => dense_enc,
                Sparsity::Sparse => sparse_enc,
                Sparsity::Auto if sparse_len(nnz, self.iw, c, vs) < bp * c * vs => sparse_enc,
                Sparsity::Auto => dense_enc,
            }
        };
        self.blocks_by_encoding[encoding as usize] += 1;
        let entry = &mut self.index[k * self.nb + b];
        if encoding == BlockEncoding::Zero {
            return Ok(());
        }
        // Serialise.
        let bytes = &mut self.scratch.bytes;
        bytes.clear();
        if encoding.is_sparse() {
            for (i, px) in stored.chunks_exact(c).enumerate() {
                if px.iter().any(|&v| v != 0.0) {
                    if self.iw == 1 {
                        bytes.push(i as u8);
                    } else {
                        bytes.extend_from_slice(&(i as u16).to_le_bytes());
                    }
                }
            }
            bytes.resize(bytes.len().next_multiple_of(4), 0);
        }
        let nonzero = |px: &[f32]| px.iter().any(|&v| v != 0.0);
        let half = &self.scratch.half;
        match encoding {
            BlockEncoding::DenseF32 => bytes.extend_from_slice(bytemuck::cast_slice(stored)),
            BlockEncoding::DenseF16 => bytes.extend_from_slice(bytemuck::cast_slice(half)),
            BlockEncoding::SparseF32 => {
                for px in stored.chunks_exact(c).filter(|px| nonzero(px)) {
                    bytes.extend_from_slice(bytemuck::cast_slice(px));
                }
            }
            BlockEncoding::SparseF16 => {
                for (px, h) in stored.chunks_exact(c).zip(half.chunks_exact(c)) {
                    if nonzero(px) {
                        bytes.extend_from_slice(bytemuck::cast_slice(h));
                    }
                }
            }
            BlockEncoding::QuantizedI8 => {
                for (px, q) in stored.chunks_exact(c).zip(quant.chunks_exact(c)) {
                    if nonzero(px) {
                        bytes.extend_from_slice(bytemuck::cast_slice(q));
                    }
                }
            }
            BlockEncoding::Zero => {}
        }
        let stored_pixels = if encoding.is_sparse() { nnz } else { bp };
        debug_assert_eq!(
            bytes.len(),
            if encoding.is_sparse() {
                sparse_len(nnz, self.iw, c, encoding.value_size())
            } else {
                bp * c * encoding.value_size()
            }
        );
        let offset = self.pos.next_multiple_of(64);
        let pad = (offset - self.pos) as usize;
        self.file.write_all(&[0u8; 64][..pad])?;
        self.file.write_all(bytes)?;
        self.pos = offset + bytes.len() as u64;
        *entry = BlockEntry {
            offset,
            len: bytes.len() as u32,
            nnz: stored_pixels as u32,
            encoding: encoding as u32,
            crc: wire::crc(bytes),
            scale,
            reserved: 0,
        };
        rec.stored_bytes += bytes.len() as u64;
        rec.nonzero_blocks += 1;
        Ok(())
    }

    /// Completes the file: writes the coefficient and index tables and the header checksum, fsyncs and renames.
    ///
    /// # Errors
    /// `Error::Argument` if blocks are missing (the temporary file is deleted); `Error::Io`.
    pub fn finish(mut self) -> Result<LmapSummary> {
        if self.next != (self.nb, 0) {
            return Err(Error::argument(
                self.file.path(),
                format!(
                    "unfinished: next expected block {} of lightmap {} of {} blocks",
                    self.next.0, self.next.1, self.nb
                ),
            ));
        }
        let file_len = self.pos.next_multiple_of(64);
        let pad = (file_len - self.pos) as usize;
        self.file.write_all(&[0u8; 64][..pad])?;
        let mut zero_lightmaps = 0;
        let (mut max_abs_error, mut max_l2_error) = (0f32, 0f32);
        for (k, r) in self.coeffs.iter_mut().enumerate() {
            r.l2 = self.l2_sq[k].map(|s| s.sqrt() as f32);
            r.l2_error = self.err_sq[k].sqrt() as f32;
            if r.nonzero_blocks == 0 {
                r.flags |= 1;
                zero_lightmaps += 1;
            }
            max_abs_error = max_abs_error.max(r.max_abs_error);
            max_l2_error = max_l2_error.max(r.l2_error);
        }
        let prefix = encode_prefix(&self.header, &self.coeffs, &self.index, file_len);
        debug_assert_eq!(prefix.len() as u64, self.prefix_len);
        self.file.write_at(0, &prefix)?;
        self.file.commit()?;
        Ok(LmapSummary {
            file_bytes: file_len,
            blocks_by_encoding: self.blocks_by_encoding,
            zero_lightmaps,
            max_abs_error,
            max_l2_error,
        })
    }
}

/// Σ (a − b)² per channel and max |a − b| of interleaved finite values; with `a` and `b` the same slice, the
/// statistics of `a` itself (Σ a², max |a|).
///
/// Lane-wise accumulators (f64 sums, integer maxima of the bit patterns, which order like the values for finite
/// non-negative floats) let the compiler vectorise; the last chunk starts at a multiple of 48, hence of the
/// channel count.
fn sum_sq_and_max(a: &[f32], b: &[f32], c: usize) -> ([f64; 3], f32) {
    const L: usize = 48;
    let same = std::ptr::eq(a, b);
    let diff = |x: f32, y: f32| if same { x } else { x - y };
    let mut sum = [0f64; L];
    let mut max = [0u32; L];
    let (mut ca, mut cb) = (a.chunks_exact(L), b.chunks_exact(L));
    for (x, y) in (&mut ca).zip(&mut cb) {
        for i in 0..L {
            let d = diff(x[i], y[i]);
            sum[i] += d as f64 * d as f64;
            max[i] = max[i].max(d.to_bits() & 0x7fff_ffff);
        }
    }
    let mut total = [0f64; 3];
    let mut m = 0u32;
    for i in 0..L {
        total[i % c] += sum[i];
        m = m.max(max[i]);
    }
    for (i, (&x, &y)) in ca.remainder().iter().zip(cb.remainder()).enumerate() {
        let d = diff(x, y);
        total[i % c] += d as f64 * d as f64;
        m = m.max(d.to_bits() & 0x7fff_ffff);
    }
    (total, f32::from_bits(m))
}

fn qmax(bits: u8) -> f32 {
    ((1i32 << (bits - 1)) - 1) as f32
}

/// The largest quantization step: f32::MAX / 128 (exact), so that every stored byte, −128 included, decodes to
/// a finite value. Readers reject larger steps.
pub const MAX_QUANT_STEP: f32 = f32::MAX / 128.0;

/// The quantization step for values up to `max_abs` with |q| ≤ `qm`: max_abs / qm, capped at [`MAX_QUANT_STEP`]
/// (values above 127 · `MAX_QUANT_STEP` then clamp, and the error is recorded).
fn quant_step(max_abs: f32, qm: f32) -> f32 {
    (max_abs / qm).min(MAX_QUANT_STEP)
}

fn encode_prefix(
    h: &LmapHeader,
    coeffs: &[CoefficientRecord],
    index: &[BlockEntry],
    file_len: u64,
) -> Vec<u8> {
    let meta = wire::encode_metadata(&h.metadata);
    let m = h.lightmap_count() as u64;
    let nb = h.block_count() as u64;
    let lay = layout(h.width, h.height, h.mask.is_some(), m, nb, meta.len() as u64)
        .expect("validated header");
    let (basis_kind, basis_param) = h.basis.code();
    let fixed = LmapFixed {
        magic: LMAP_MAGIC,
        endian: wire::ENDIAN_MARKER,
        version: LMAP_VERSION,
        width: h.width,
        height: h.height,
        channels: h.channels.count() as u32,
        basis_kind,
        basis_param,
        block_pixels: h.block_pixels,
        lightmap_count: m,
        covered_pixels: h.covered_pixels() as u64,
        block_count: nb,
        index_bytes: h.index_bytes() as u32,
        has_mask: h.mask.is_some() as u32,
        meta_len: meta.len() as u64,
        mask_offset: lay.mask_offset,
        coeff_offset: lay.coeff_offset,
        index_offset: lay.index_offset,
        data_offset: lay.data_offset,
        file_len,
        reserved: 0,
        header_crc: 0,
    };
    let mut out = vec![0u8; lay.data_offset as usize];
    out[..FIXED_LEN].copy_from_slice(bytemuck::bytes_of(&fixed));
    out[FIXED_LEN..FIXED_LEN + meta.len()].copy_from_slice(&meta);
    if let Some(mask) = &h.mask {
        let o = lay.mask_offset as usize;
        out[o..o + mask.as_bytes().len()].copy_from_slice(mask.as_bytes());
    }
    let o = lay.coeff_offset as usize;
    out[o..o + coeffs.len() * 64].copy_from_slice(bytemuck::cast_slice(coeffs));
    let o = lay.index_offset as usize;
    out[o..o + index.len() * 32].copy_from_slice(bytemuck::cast_slice(index));
    let crc = wire::header_crc(&out);
    out[wire::CRC_FIELD..wire::CRC_FIELD + 4].copy_from_slice(&crc.to_le_bytes());
    out
}

/// A validated `.lmap` file, in memory or memory-mapped. `Sync`: render blocks in parallel from one reader.
pub struct LmapReader {
    storage: Storage,
    path: PathBuf,
    header: LmapHeader,
    m: usize,
    nb: usize,
    c: usize,
    iw: usize,
    coeff_offset: usize,
    index_offset: usize,
}

impl std::fmt::Debug for LmapReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LmapReader")
            .field("path", &self.path)
            .field("basis", &self.header.basis)
            .finish_non_exhaustive()
    }
}

impl LmapReader {
    /// Reads a whole `.lmap` file into memory and validates everything, including every block's checksum and
    /// sparse indices.
    ///
    /// # Errors
    /// `Error::Io`, `Error::Limit`, and the format errors of [`from_bytes`](LmapReader::from_bytes).
    pub fn open(path: impl AsRef<Path>) -> Result<LmapReader> {
        LmapReader::open_with(path, &ReadOptions::default())
    }

    /// As [`open`](LmapReader::open), with explicit options.
    ///
    /// # Errors
    /// As [`open`](LmapReader::open).
    pub fn open_with(path: impl AsRef<Path>, options: &ReadOptions) -> Result<LmapReader> {
        let path = path.as_ref();
        let bytes = AlignedBytes::read_file(path, &options.limits)?;
        LmapReader::from_storage(Storage::Owned(bytes), path.to_path_buf(), options)
    }

    /// Validates and copies an in-memory `.lmap` file (into a 64-byte-aligned buffer), checking everything.
    ///
    /// # Errors
    /// `Error::Magic`, `Error::Version`, `Error::Truncated`, `Error::Checksum` (header, or a block named by
    /// lightmap and block), `Error::Invalid` (inconsistent fields, index entries outside the file or with sizes
    /// that disagree with their encoding, sparse indices out of order, bad metadata).
    pub fn from_bytes(bytes: &[u8]) -> Result<LmapReader> {
        LmapReader::from_bytes_with(bytes, &ReadOptions::default())
    }

    /// As [`from_bytes`](LmapReader::from_bytes), with explicit options.
    ///
    /// # Errors
    /// As [`from_bytes`](LmapReader::from_bytes).
    pub fn from_bytes_with(bytes: &[u8], options: &ReadOptions) -> Result<LmapReader> {
        LmapReader::from_storage(
            Storage::Owned(AlignedBytes::copy_from(bytes)),
            PathBuf::from("<memory>"),
            options,
        )
    }

    pub(crate) fn from_storage(
        storage: Storage,
        path: PathBuf,
        options: &ReadOptions,
    ) -> Result<LmapReader> {
        let r = parse(storage, path)?;
        if options.verify_payload {
            r.verify()?;
        }
        Ok(r)
    }

    /// The header (with A_k copied from the coefficient table).
    pub fn header(&self) -> &LmapHeader {
        &self.header
    }

    /// The file's path (`<memory>` for `from_bytes`).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The number of lightmaps M.
    pub fn lightmap_count(&self) -> usize {
        self.m
    }

    /// The number of pixel blocks.
    pub fn block_count(&self) -> usize {
        self.nb
    }

    /// Channels per pixel, 1 or 3.
    pub fn channels(&self) -> usize {
        self.c
    }

    /// The number of stored (covered) pixels P.
    pub fn covered_pixels(&self) -> usize {
        self.header.covered_pixels()
    }

    /// The covered-pixel indices of block `b` (see [`LmapHeader::block_range`]).
    pub fn block_range(&self, b: usize) -> Range<usize> {
        self.header.block_range(b)
    }

    /// All per-lightmap records, zero-copy from the file (no payload is touched).
    pub fn coefficients(&self) -> &[CoefficientRecord] {
        bytemuck::cast_slice(&self.storage[self.coeff_offset..self.coeff_offset + self.m * 64])
    }

    /// The record of lightmap `k`.
    ///
    /// # Panics
    /// If `k >= M`.
    pub fn coefficient(&self, k: usize) -> &CoefficientRecord {
        &self.coefficients()[k]
    }

    /// All index entries, `entries()[k · block_count + b]`.
    pub fn entries(&self) -> &[BlockEntry] {
        bytemuck::cast_slice(
            &self.storage[self.index_offset..self.index_offset + self.m * self.nb * 32],
        )
    }

    /// The index entry of block `b` of lightmap `k`.
    ///
    /// # Panics
    /// If `k >= M` or `b >= block_count`.
    pub fn entry(&self, k: usize, b: usize) -> &BlockEntry {
        assert!(b < self.nb, "block {b} out of range 0..{}", self.nb);
        &self.entries()[k * self.nb + b]
    }

    /// A zero-copy view of block `b` of lightmap `k`: the hot path. Touches only the block's own bytes.
    /// Checksums are not verified here (see [`verify_block`](LmapReader::verify_block)).
    ///
    /// # Panics
    /// If `k >= M` or `b >= block_count`.
    pub fn block(&self, k: usize, b: usize) -> BlockView<'_> {
        let e = *self.entry(k, b);
        let pixels = self.header.block_range(b).len();
        let c = self.c;
        let enc = e.encoding();
        if enc == BlockEncoding::Zero {
            return BlockView::new(pixels, c, BlockData::Zero).unwrap_or_else(|| unreachable!());
        }
        let bytes = &self.storage[e.offset as usize..e.offset as usize + e.len as usize];
        let n = e.nnz as usize;
        let split = (n * self.iw).next_multiple_of(4);
        let index = || {
            if self.iw == 1 {
                PixelIndex::U8(&bytes[..n])
            } else {
                PixelIndex::U16(bytemuck::cast_slice(&bytes[..2 * n]))
            }
        };
        // The casts cannot fail: the parser checked every entry's offset alignment and length.
        let data = match enc {
            BlockEncoding::Zero => BlockData::Zero,
            BlockEncoding::DenseF32 => BlockData::DenseF32(bytemuck::cast_slice(bytes)),
            BlockEncoding::DenseF16 => BlockData::DenseF16(bytemuck::cast_slice(bytes)),
            BlockEncoding::SparseF32 => BlockData::SparseF32 {
                index: index(),
                value: bytemuck::cast_slice(&bytes[split..]),
            },
            BlockEncoding::SparseF16 => BlockData::SparseF16 {
                index: index(),
                value: bytemuck::cast_slice(&bytes[split..]),
            },
            BlockEncoding::QuantizedI8 => BlockData::Quantized {
                index: index(),
                value: bytemuck::cast_slice(&bytes[split..]),
                scale: e.scale,
            },
        };
        BlockView::new(pixels, c, data).unwrap_or_else(|| unreachable!("validated entry"))
    }

    /// Decodes lightmap `k` to dense f32, `out[p · channels + c]` over all P covered pixels.
    ///
    /// # Errors
    /// `Error::Argument` if `k >= M` or `out.len() != P · channels`.
    pub fn read_lightmap_into(&self, k: usize, out: &mut [f32]) -> Result<()> {
        if k >= self.m || out.len() != self.covered_pixels() * self.c {
            return Err(Error::argument(
                &self.path,
                format!(
                    "lightmap {k} of {} into {} values (expected {})",
                    self.m,
                    out.len(),
                    self.covered_pixels() * self.c
                ),
            ));
        }
        for b in 0..self.nb {
            let r = self.block_range(b);
            self.block(k, b).decode_into(&mut out[r.start * self.c..r.end * self.c]);
        }
        Ok(())
    }

    /// Verifies block `b` of lightmap `k`: its checksum, and for sparse blocks that the pixel indices are strictly
    /// increasing and inside the block. Touches only that block.
    ///
    /// # Errors
    /// `Error::Checksum` or `Error::Invalid` naming the lightmap and block; `Error::Argument` if out of range.
    pub fn verify_block(&self, k: usize, b: usize) -> Result<()> {
        if k >= self.m || b >= self.nb {
            return Err(Error::argument(
                &self.path,
                format!("block {b} of lightmap {k} out of range"),
            ));
        }
        let e = self.entry(k, b);
        if e.encoding() == BlockEncoding::Zero {
            return Ok(());
        }
        let part = Part::Block { lightmap: k, block: b };
        let found = wire::crc(&self.storage[e.offset as usize..e.offset as usize + e.len as usize]);
        if found != e.crc {
            return Err(Error::Checksum { file: self.path.clone(), part, expected: e.crc, found });
        }
        let view = self.block(k, b);
        if let Some(index) = view.index()
            && !index.is_valid(view.pixels())
        {
            return Err(Error::invalid(
                &self.path,
                part,
                format!("strictly increasing pixel indices below {}", view.pixels()),
                "indices out of order or range",
            ));
        }
        Ok(())
    }

    /// Verifies every block of lightmap `k` (see [`verify_block`](LmapReader::verify_block)); a renderer can call
    /// it once per lightmap when it first selects it.
    ///
    /// # Errors
    /// As [`verify_block`](LmapReader::verify_block).
    pub fn verify_lightmap(&self, k: usize) -> Result<()> {
        (0..self.nb).try_for_each(|b| self.verify_block(k, b))
    }

    /// Verifies every block of every lightmap.
    ///
    /// # Errors
    /// As [`verify_block`](LmapReader::verify_block).
    pub fn verify(&self) -> Result<()> {
        (0..self.m).try_for_each(|k| self.verify_lightmap(k))
    }
}

fn parse(storage: Storage, path: PathBuf) -> Result<LmapReader> {
    let bytes: &[u8] = &storage;
    let file = path.as_path();
    wire::check_preamble(file, bytes, &LMAP_MAGIC, ".lmap", LMAP_VERSION)?;
    let fx: LmapFixed = bytemuck::pod_read_unaligned(&bytes[..FIXED_LEN]);
    let bad = |what: &str, found: String| Error::invalid(file, Part::FixedHeader, what, found);
    if fx.width == 0 || fx.height == 0 {
        return Err(bad("a non-empty image size", format!("{}x{}", fx.width, fx.height)));
    }
    let channels = Channels::try_from_count(fx.channels as usize)
        .ok_or_else(|| bad("channels 1 or 3", fx.channels.to_string()))?;
    let basis = Basis::from_code(fx.basis_kind, fx.basis_param).ok_or_else(|| {
        bad(
            "basis 0 or 1 with a power-of-two n, or 2",
            format!("kind {} parameter {}", fx.basis_kind, fx.basis_param),
        )
    })?;
    if basis.coefficient_count() != Some(fx.lightmap_count) {
        return Err(bad("the basis's coefficient count", fx.lightmap_count.to_string()));
    }
    if fx.has_mask > 1 || fx.reserved != 0 {
        return Err(bad("has_mask 0 or 1 and a zero reserved field", fx.has_mask.to_string()));
    }
    let all = fx.width as u64 * fx.height as u64;
    if fx.covered_pixels == 0
        || fx.covered_pixels > all
        || (fx.has_mask == 0 && fx.covered_pixels != all)
    {
        return Err(bad(
            "covered pixels in 1..=width·height (= width·height without a mask)",
            fx.covered_pixels.to_string(),
        ));
    }
    if fx.block_pixels == 0 || fx.block_pixels > MAX_BLOCK_PIXELS {
        return Err(bad("block pixels in 1..=65536", fx.block_pixels.to_string()));
    }
    if fx.block_count != fx.covered_pixels.div_ceil(fx.block_pixels as u64) {
        return Err(bad("block count ⌈covered pixels / block pixels⌉", fx.block_count.to_string()));
    }
    let iw = if fx.block_pixels <= 256 { 1 } else { 2 };
    if fx.index_bytes != iw {
        return Err(bad(&format!("index bytes {iw}"), fx.index_bytes.to_string()));
    }
    let lay = layout(
        fx.width,
        fx.height,
        fx.has_mask == 1,
        fx.lightmap_count,
        fx.block_count,
        fx.meta_len,
    )
    .ok_or_else(|| wire::overflow(file, "index size"))?;
    let stored = (fx.mask_offset, fx.coeff_offset, fx.index_offset, fx.data_offset);
    let canonical = (lay.mask_offset, lay.coeff_offset, lay.index_offset, lay.data_offset);
    if stored != canonical {
        return Err(bad(
            "section offsets (mask, coefficients, index, data) of the canonical layout",
            format!("{stored:?}, canonical {canonical:?}"),
        ));
    }
    let len = bytes.len() as u64;
    if len < lay.data_offset {
        return Err(Error::Truncated {
            file: path.clone(),
            part: Part::IndexTable,
            needed: lay.data_offset,
            available: len,
        });
    }
    let data_offset = wire::to_usize(file, Part::FixedHeader, "a data offset", lay.data_offset)?;
    wire::check_header_crc(file, bytes, data_offset, fx.header_crc)?;
    if !fx.file_len.is_multiple_of(64) || fx.file_len < lay.data_offset {
        return Err(bad(
            "a file length that is a multiple of 64, past the tables",
            fx.file_len.to_string(),
        ));
    }
    if len != fx.file_len {
        return if len < fx.file_len {
            Err(Error::Truncated {
                file: path.clone(),
                part: Part::File,
                needed: fx.file_len,
                available: len,
            })
        } else {
            Err(Error::invalid(
                file,
                Part::File,
                format!("{} bytes", fx.file_len),
                format!("{len} bytes"),
            ))
        };
    }
    let metadata =
        wire::decode_metadata(file, &bytes[FIXED_LEN..FIXED_LEN + fx.meta_len as usize])?;
    let mask = if fx.has_mask == 1 {
        let o = lay.mask_offset as usize;
        let mask = Mask::from_packed(fx.width, fx.height, &bytes[o..o + lay.mask_len as usize])
            .ok_or_else(|| {
                Error::invalid(
                    file,
                    Part::Mask,
                    "zero padding bits after the last pixel",
                    "set bits",
                )
            })?;
        if mask.covered_count() as u64 != fx.covered_pixels {
            return Err(Error::invalid(
                file,
                Part::Mask,
                format!("{} covered pixels (the header's count)", fx.covered_pixels),
                mask.covered_count(),
            ));
        }
        Some(mask)
    } else {
        None
    };
    let m = fx.lightmap_count as usize;
    let nb = fx.block_count as usize;
    let c = channels.count();
    let coeff_offset = lay.coeff_offset as usize;
    let coeffs: &[CoefficientRecord] =
        bytemuck::cast_slice(&bytes[coeff_offset..coeff_offset + 64 * m]);
    let mut support_solid_angles = Vec::with_capacity(m);
    for (k, r) in coeffs.iter().enumerate() {
        if !(r.support_solid_angle.is_finite() && r.support_solid_angle >= 0.0)
            || r.flags > 1
            || r.reserved != [0; 2]
        {
            return Err(Error::invalid(
                file,
                Part::CoefficientTable { lightmap: Some(k) },
                "a finite A_k ≥ 0, flags ≤ 1 and zero reserved fields",
                format!("A_k {} flags {}", r.support_solid_angle, r.flags),
            ));
        }
        support_solid_angles.push(r.support_solid_angle);
    }
    let header = LmapHeader {
        basis,
        width: fx.width,
        height: fx.height,
        channels,
        mask,
        block_pixels: fx.block_pixels,
        support_solid_angles,
        metadata,
    };
    let index_offset = lay.index_offset as usize;
    let entries: &[BlockEntry] =
        bytemuck::cast_slice(&bytes[index_offset..index_offset + 32 * m * nb]);
    // Per lightmap: payload bytes, non-zero blocks and stored pixels, checked against its record below.
    let mut counts = vec![(0u64, 0u32, 0u64); m];
    for (i, e) in entries.iter().enumerate() {
        let (k, b) = (i / nb, i % nb);
        let part = Part::Block { lightmap: k, block: b };
        let bp = header.block_range(b).len();
        let invalid =
            |expected: String| Error::invalid(file, part.clone(), expected, format!("{e:?}"));
        let enc = BlockEncoding::from_code(e.encoding)
            .ok_or_else(|| invalid("an encoding code 0..=5".into()))?;
        if e.reserved != 0 {
            return Err(invalid("a zero reserved field".into()));
        }
        if enc == BlockEncoding::Zero {
            if (e.offset, e.len, e.nnz, e.crc) != (0, 0, 0, 0) || e.scale.to_bits() != 0 {
                return Err(invalid("an all-zero entry for a zero block".into()));
            }
            continue;
        }
        let n = e.nnz as usize;
        let want = if enc.is_sparse() {
            if n == 0 || n > bp {
                return Err(invalid(format!("1..={bp} stored pixels")));
            }
            sparse_len(n, iw as usize, c, enc.value_size())
        } else {
            if n != bp {
                return Err(invalid(format!("{bp} stored pixels in a dense block")));
            }
            bp * c * enc.value_size()
        };
        if e.len as usize != want {
            return Err(invalid(format!("a payload of {want} bytes")));
        }
        let end = e.offset.checked_add(e.len as u64);
        if e.offset % 64 != 0 || e.offset < lay.data_offset || end.is_none_or(|end| end > len) {
            return Err(invalid(format!(
                "a 64-aligned payload inside the data section {}..{len}",
                lay.data_offset
            )));
        }
        if enc == BlockEncoding::QuantizedI8 {
            if !(e.scale > 0.0 && e.scale <= MAX_QUANT_STEP) {
                return Err(invalid(format!("a quantization step in (0, {MAX_QUANT_STEP:e}]")));
            }
        } else if e.scale.to_bits() != 0 {
            return Err(invalid("scale 0 for an unquantized block".into()));
        }
        let count = &mut counts[k];
        count.0 += u64::from(e.len);
        count.1 += 1;
        count.2 += u64::from(e.nnz);
    }
    check_no_overlap(file, entries, nb)?;
    for (k, (r, &(bytes, blocks, stored))) in coeffs.iter().zip(&counts).enumerate() {
        let zero = blocks == 0;
        if r.stored_bytes != bytes
            || r.nonzero_blocks != blocks
            || r.is_zero() != zero
            || r.nnz > stored
            || (r.nnz == 0) != zero
        {
            return Err(Error::invalid(
                file,
                Part::CoefficientTable { lightmap: Some(k) },
                format!(
                    "the index's counts: {bytes} stored bytes, {blocks} non-zero blocks, at most {stored} \
                     non-zero pixels (none if and only if every block is zero)"
                ),
                format!(
                    "{} stored bytes, {} non-zero blocks, {} non-zero pixels, flags {}",
                    r.stored_bytes, r.nonzero_blocks, r.nnz, r.flags
                ),
            ));
        }
    }
    Ok(LmapReader { coeff_offset, index_offset, storage, path, header, m, nb, c, iw: iw as usize })
}

/// Rejects index entries whose payloads overlap (`Invalid { Block }` naming the later entry in file order).
///
/// The writer streams payloads in tile-major order (all lightmaps of block 0, then block 1, …), so the common case
/// is one pass in that order; otherwise the non-zero entries are sorted by offset (16 bytes per entry, half the
/// index's own size, so bounded by the file).
fn check_no_overlap(file: &Path, entries: &[BlockEntry], nb: usize) -> Result<()> {
    let overlap = |(i, a): (usize, &BlockEntry), (j, b): (usize, &BlockEntry)| {
        Error::invalid(
            file,
            Part::Block { lightmap: j / nb, block: j % nb },
            format!(
                "a payload after the end {} of lightmap {} block {}",
                a.offset + u64::from(a.len),
                i / nb,
                i % nb
            ),
            format!("offset {}", b.offset),
        )
    };
    let m = entries.len() / nb.max(1);
    let tile_major = (0..nb).flat_map(|b| (0..m).map(move |k| k * nb + b));
    let mut prev: Option<(usize, &BlockEntry)> = None;
    let mut sorted = true;
    for (j, e) in tile_major.map(|j| (j, &entries[j])).filter(|(_, e)| e.len > 0) {
        if let Some((i, p)) = prev {
            if e.offset < p.offset {
                sorted = false;
                break;
            }
            if e.offset < p.offset + u64::from(p.len) {
                return Err(overlap((i, p), (j, e)));
            }
        }
        prev = Some((j, e));
    }
    if sorted {
        return Ok(());
    }
    let mut order: Vec<(u64, usize)> =
        entries.iter().enumerate().filter(|(_, e)| e.len > 0).map(|(j, e)| (e.offset, j)).collect();
    order.sort_unstable();
    for w in order.windows(2) {
        let ((_, i), (_, j)) = (w[0], w[1]);
        let (a, b) = (&entries[i], &entries[j]);
        if b.offset < a.offset + u64::from(a.len) {
            return Err(overlap((i, a), (j, b)));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;
