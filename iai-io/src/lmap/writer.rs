//! The `.lmap` writer: [`LmapWriter`] streams blocks tile-major into an atomic file, encodes them (threshold,
//! f16 rounding or dithered quantization, dense or sparse), records per-lightmap statistics and errors, and writes
//! the tables into the space reserved after the header at `finish`.

use std::path::Path;

use half::f16;
use half::slice::HalfFloatSliceExt;

use super::frame::{FrameCoding, f16_energy, frame_block};
use super::header::{
    BlockEncoding, BlockEntry, CoefficientRecord, LMAP_MAGIC, LMAP_VERSION, LmapFixed, LmapHeader,
    MAX_QUANT_STEP, layout, sparse_len,
};
use crate::atomic::AtomicFile;
use crate::block::frame_planes_len;
use crate::error::{Error, Part, Result};
use crate::wire::{self, FIXED_LEN, SplitMix64};

/// The value type of stored lightmap values.
#[derive(Clone, Debug, PartialEq)]
pub enum Codec {
    /// f32, lossless.
    F32,
    /// f16, rounded to nearest (relative error ≤ 2⁻¹¹ for normal values); values beyond ±65504 are an error.
    F16,
    /// Signed 6–8-bit values times a scale, stored sparse one byte per value, dithered. Lossy.
    Quantized(Quantization),
    /// Fixed point along each pixel's colour frame ([`LmapHeader::colour_frames`], required), one step per
    /// lightmap, within an error budget against f16 ([`FrameCoding`]); blocks that do not fit are dense f16.
    /// RGB only; values beyond ±65504 are an error, as for f16. Lossy.
    Frame(FrameCoding),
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

/// What the writer produced, returned by `finish`.
#[derive(Clone, Debug, PartialEq)]
pub struct LmapSummary {
    /// The file's size in bytes.
    pub file_bytes: u64,
    /// Blocks per encoding, indexed by `BlockEncoding` code.
    pub blocks_by_encoding: [u64; 7],
    /// Lightmaps stored as nothing.
    pub zero_lightmaps: usize,
    /// The largest per-lightmap `max_abs_error`.
    pub max_abs_error: f32,
    /// The largest per-lightmap `l2_error`.
    pub max_l2_error: f32,
}

/// Writes an `.lmap` file as a stream, atomically: blocks arrive tile-major (all M lightmaps of block 0, then of
/// block 1, …) and go straight to disk; only the index (32 bytes per block) and coefficient table (64 bytes per
/// lightmap) are kept in memory and written at `finish`, into space reserved after the header.
///
/// Dropping the writer before `finish` deletes the temporary file and leaves any previous file intact.
///
/// # Examples
/// ```
/// use iai_io::{Basis, BlockData, BlockSum, Channels, LmapHeader, LmapReader, LmapWriteOptions, LmapWriter, Simd};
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
/// let mut sum = BlockSum::new(2, Simd::Best);
/// let mut rgb = vec![0.0; 6];
/// sum.sum_into(&[lmap.block(1, 0)], &[[0.5, 0.0, 1.0]], &mut rgb);
/// assert_eq!(rgb, [0.0, 0.0, 0.0, 0.5, 0.0, 1.0]); // grey lightmaps lit by colour light give colour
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
    /// The frame codec's f16 rounding energy of each lightmap's blocks written so far.
    f16_seen: Vec<f64>,
    blocks_by_encoding: [u64; 7],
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
    decoded: Vec<f32>,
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
        if let Codec::Frame(f) = &options.codec {
            f.validate(path, m)?;
            if header.colour_frames.is_empty() {
                return Err(Error::argument(
                    path,
                    "the frame codec needs the header's colour frames (an RGB file)",
                ));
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
            header.basis.light_vector_len().unwrap_or(0),
            header.colour_frames.len() as u64,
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
            f16_seen: vec![0.0; m],
            blocks_by_encoding: [0; 7],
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
        if matches!(self.options.codec, Codec::F16 | Codec::Frame(_))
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
        // The frame codec's choice: Some((widths, nnz)) for a FramePlanes block, its bytes in `scratch.bytes`.
        let mut planes: Option<([u8; 3], usize)> = None;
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
            Codec::Frame(f) => {
                let fb = f16_energy(input);
                let seen = self.f16_seen[k] + fb;
                self.f16_seen[k] = seen;
                let budget = (1.0 + f.gamma) * f.f16_energy[k];
                // What the later blocks of the lightmap need at most: their own f16 error (the fallback).
                let reserve = (f.f16_energy[k] - seen).max(0.0);
                let spent = self.err_sq[k];
                let bp = input.len() / c;
                let range = self.header.block_range(b);
                let frames = &self.header.colour_frames[range];
                let decoded = &mut self.scratch.decoded;
                decoded.resize(input.len(), 0.0);
                let bytes = &mut self.scratch.bytes;
                let mut step = f.steps[k];
                // The lightmap's step, or (if the block would overdraw the budget) up to three halvings of it.
                for _ in 0..4 {
                    if step.is_nan() || step <= 0.0 || stored.iter().all(|&v| v == 0.0) {
                        break;
                    }
                    bytes.clear();
                    let Some((widths, nnz)) = frame_block(stored, frames, step, bytes, decoded)
                    else {
                        break;
                    };
                    if frame_planes_len(bp, widths) >= 2 * bp * c {
                        break;
                    }
                    let (e, _) = sum_sq_and_max(decoded, input, c);
                    if spent + e.iter().sum::<f64>() + reserve <= budget {
                        planes = Some((widths, nnz));
                        scale = step;
                        break;
                    }
                    step *= 0.5;
                }
                match planes {
                    Some(_) => stored.copy_from_slice(decoded),
                    None => {
                        scale = 0.0;
                        let half = &mut self.scratch.half;
                        half.resize(stored.len(), f16::ZERO);
                        half.convert_from_f32_slice(stored);
                        half.convert_to_f32_slice(stored);
                    }
                }
                (BlockEncoding::DenseF16, BlockEncoding::DenseF16)
            }
        };
        // Errors.
        let (err_sq, max_err) = sum_sq_and_max(stored, input, c);
        rec.max_abs_error = rec.max_abs_error.max(max_err);
        self.err_sq[k] += err_sq.iter().sum::<f64>();
        // A colour-frame block's pixels count by their integers (a product could round to 0).
        let nnz = match planes {
            Some((_, nnz)) => nnz,
            None => stored.chunks_exact(c).filter(|px| px.iter().any(|&v| v != 0.0)).count(),
        };
        rec.nnz += nnz as u64;
        let bp = input.len() / c;
        let encoding = if nnz == 0 {
            BlockEncoding::Zero
        } else if planes.is_some() {
            BlockEncoding::FramePlanes
        } else if matches!(self.options.codec, Codec::Frame(_)) {
            BlockEncoding::DenseF16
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
        // Serialise (a colour-frame block's planes are in `bytes` already).
        let bytes = &mut self.scratch.bytes;
        if encoding != BlockEncoding::FramePlanes {
            bytes.clear();
        }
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
            BlockEncoding::Zero | BlockEncoding::FramePlanes => {}
        }
        let stored_pixels = if encoding.is_sparse() { nnz } else { bp };
        let widths = planes.map_or([0; 3], |p| p.0);
        debug_assert_eq!(
            bytes.len(),
            if encoding == BlockEncoding::FramePlanes {
                frame_planes_len(bp, widths)
            } else if encoding.is_sparse() {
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
            reserved: u32::from_le_bytes([widths[0], widths[1], widths[2], 0]),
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
        if let Codec::Frame(f) = &self.options.codec
            && let Some(k) = (0..self.m).find(|&k| self.f16_seen[k] != f.f16_energy[k])
        {
            // The budget was shared out by the given energies: a file whose values differ is not written.
            return Err(Error::argument(
                self.file.path(),
                format!(
                    "lightmap {k}: f16 rounding energy {:e} of the values written, {:e} given (plan and write \
                     must see the same values)",
                    self.f16_seen[k], f.f16_energy[k]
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
pub(super) fn sum_sq_and_max(a: &[f32], b: &[f32], c: usize) -> ([f64; 3], f32) {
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

pub(super) fn qmax(bits: u8) -> f32 {
    ((1i32 << (bits - 1)) - 1) as f32
}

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
    let g = h.basis.light_vector_len().expect("validated header");
    let frames = h.colour_frames.len() as u64;
    let lay = layout(h.width, h.height, h.mask.is_some(), m, nb, meta.len() as u64, g, frames)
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
        flags: u32::from(frames > 0),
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
    let o = lay.vectors_offset as usize;
    for (dst, v) in out[o..o + lay.vectors_len as usize].chunks_exact_mut(4).zip(&h.light_vectors) {
        dst.copy_from_slice(&v.to_le_bytes());
    }
    let o = lay.frames_offset as usize;
    out[o..o + lay.frames_len as usize].copy_from_slice(bytemuck::cast_slice(&h.colour_frames));
    let crc = wire::header_crc(&out);
    out[wire::CRC_FIELD..wire::CRC_FIELD + 4].copy_from_slice(&crc.to_le_bytes());
    out
}

#[cfg(test)]
mod tests;
