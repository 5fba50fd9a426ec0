//! The `.lmap` reader: [`LmapReader`] validates a file's structure from bytes, a buffer read into memory or a
//! memory map (header, tables, every index entry against its encoding and the file, no overlapping payloads, the
//! coefficient records against the index), hands out zero-copy [`BlockView`]s, and verifies block checksums and
//! sparse indices on request.

use std::ops::Range;
use std::path::{Path, PathBuf};

use super::header::{
    Basis, BlockEncoding, BlockEntry, CoefficientRecord, LMAP_MAGIC, LMAP_VERSION, LmapFixed,
    LmapHeader, MAX_BLOCK_PIXELS, MAX_QUANT_STEP, layout, sparse_len,
};
use crate::block::{
    BlockData, BlockView, ColourFrame, MAX_FRAME_STEP, PLANE_WIDTHS, PixelIndex, frame_planes_len,
    plane_ranges, plane_value, plane_values,
};
use crate::error::{Error, Part, Result};
use crate::limits::ReadOptions;
use crate::storage::{AlignedBytes, Storage};
use crate::types::{Channels, Mask};
use crate::wire::{self, FIXED_LEN};
use half::f16;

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
            BlockEncoding::FramePlanes => BlockData::FramePlanes {
                step: e.scale,
                widths: e.plane_widths(),
                planes: bytes,
                frames: &self.header.colour_frames[self.header.block_range(b)],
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

    /// Verifies block `b` of lightmap `k`: its checksum; for sparse blocks that the pixel indices are strictly
    /// increasing and inside the block; that the stored values are finite and quantized ones in −127..=127 (no
    /// writer stores −128); and that the padding after the indices and after the payload (to the next multiple
    /// of 64) is zero. Touches only that block.
    ///
    /// # Errors
    /// `Error::Checksum` or `Error::Invalid` naming the lightmap and block; `Error::Argument` if out of range.
    pub fn verify_block(&self, k: usize, b: usize) -> Result<()> {
        self.verify_block_counting(k, b).map(|_| ())
    }

    /// As [`verify_block`](LmapReader::verify_block), returning the number of stored pixels with at least one
    /// non-zero value (what the record's `nnz` counts).
    fn verify_block_counting(&self, k: usize, b: usize) -> Result<u64> {
        if k >= self.m || b >= self.nb {
            return Err(Error::argument(
                &self.path,
                format!("block {b} of lightmap {k} out of range"),
            ));
        }
        let e = self.entry(k, b);
        if e.encoding() == BlockEncoding::Zero {
            return Ok(0);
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
        let bad = |expected: &str, found: String| {
            Error::invalid(&self.path, part.clone(), expected, found)
        };
        let (start, end) = (e.offset as usize, e.offset as usize + e.len as usize);
        let padded = end.next_multiple_of(64).min(self.storage.len());
        let index_bytes = view.index().map_or(0, |i| i.len() * self.iw);
        let index_padded = index_bytes.next_multiple_of(4).min(e.len as usize);
        if self.storage[start + index_bytes..start + index_padded].iter().any(|&x| x != 0)
            || self.storage[end..padded].iter().any(|&x| x != 0)
        {
            return Err(bad(
                "zero padding after the indices and after the payload",
                "non-zero bytes".into(),
            ));
        }
        // Scanned in place (no decoded copy): the first non-finite value, and the pixels with a non-zero one.
        let c = self.c;
        let scanned = match view.data() {
            BlockData::Zero => Ok(0),
            BlockData::DenseF32(v) | BlockData::SparseF32 { value: v, .. } => {
                scan_values(v, c, f32::is_finite, |x| x != 0.0)
            }
            BlockData::DenseF16(v) | BlockData::SparseF16 { value: v, .. } => {
                scan_values(v, c, f16::is_finite, |x| x.to_f32_const() != 0.0)
            }
            BlockData::Quantized { value, .. } => {
                if let Some(i) = value.iter().position(|&q| q == i8::MIN) {
                    return Err(bad(
                        "quantized values in −127..=127",
                        format!("−128 at value {i}"),
                    ));
                }
                scan_values(value, c, |_| true, |q| q != 0)
            }
            BlockData::FramePlanes { widths, planes, .. } => {
                return verify_planes(view.pixels(), widths, planes)
                    .map_err(|(expected, found)| bad(&expected, found));
            }
        };
        scanned.map_err(|(i, value)| bad("finite values", format!("{value} at stored value {i}")))
    }

    /// Verifies every block of lightmap `k` (see [`verify_block`](LmapReader::verify_block)); a renderer can call
    /// it once per lightmap when it first selects it.
    ///
    /// # Errors
    /// As [`verify_block`](LmapReader::verify_block).
    pub fn verify_lightmap(&self, k: usize) -> Result<()> {
        let mut nnz = 0;
        for b in 0..self.nb {
            nnz += self.verify_block_counting(k, b)?;
        }
        let recorded = self.coefficient(k).nnz;
        if nnz != recorded {
            return Err(Error::invalid(
                &self.path,
                Part::CoefficientTable { lightmap: Some(k) },
                format!("nnz {nnz}, the stored pixels with a non-zero value"),
                recorded,
            ));
        }
        Ok(())
    }

    /// Verifies every block of every lightmap.
    ///
    /// A memory-mapped reader drops the pages it has verified from the process's resident set every
    /// 256 lightmaps and at the end (see
    /// [`release_resident`](LmapReader::release_resident)), so verifying a file larger than memory keeps the
    /// resident set bounded.
    ///
    /// # Errors
    /// As [`verify_block`](LmapReader::verify_block), and `Error::Io` if the pages cannot be released.
    pub fn verify(&self) -> Result<()> {
        for k in 0..self.m {
            self.verify_lightmap(k)?;
            if (k + 1) % VERIFY_RELEASE_LIGHTMAPS == 0 {
                self.release_resident()?;
            }
        }
        self.release_resident()
    }

    /// Drops the pages of a memory-mapped reader from this process's resident set (`madvise(MADV_DONTNEED)`
    /// over the map, on Unix): they stay in the OS page cache, and a later read of any block faults them back
    /// in with the same bytes, so views borrowed from the reader stay valid. Call it between phases of work that
    /// touch different lightmaps to keep the resident set to what one phase reads: a map's pages otherwise stay
    /// resident (and counted in RSS) until it is dropped. Does nothing for a reader in memory.
    ///
    /// # Errors
    /// `Error::Io` if the kernel refuses the advice.
    pub fn release_resident(&self) -> Result<()> {
        self.storage.release_resident().map_err(|e| Error::io(&self.path, e))
    }

    /// Whether the reader is a memory map ([`open_mmap`](LmapReader::open_mmap)) rather than bytes in memory.
    pub fn is_mapped(&self) -> bool {
        self.storage.is_mapped()
    }
}

/// How many lightmaps [`LmapReader::verify`] verifies between releases of a memory map's resident pages.
const VERIFY_RELEASE_LIGHTMAPS: usize = 256;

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
    let basis =
        Basis::from_code(fx.basis_kind, fx.basis_param, fx.lightmap_count).ok_or_else(|| {
            bad(
                "basis 0 or 1 with a power-of-two n, 2, or 3 or 4 with n ≥ 1 and 1 ≤ M ≤ 6n²",
                format!(
                    "kind {} parameter {} with M = {}",
                    fx.basis_kind, fx.basis_param, fx.lightmap_count
                ),
            )
        })?;
    if basis.coefficient_count() != Some(fx.lightmap_count) {
        return Err(bad("the basis's coefficient count", fx.lightmap_count.to_string()));
    }
    if fx.has_mask > 1 || fx.flags > 1 {
        return Err(bad(
            "has_mask 0 or 1 and flags 0 or 1",
            format!("has_mask {}, flags {}", fx.has_mask, fx.flags),
        ));
    }
    let has_frames = fx.flags & 1 != 0;
    if has_frames && channels != Channels::Rgb {
        return Err(bad(
            "the colour-frame flag only in an RGB file",
            format!("flags {}", fx.flags),
        ));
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
        basis.light_vector_len().ok_or_else(|| wire::overflow(file, "light-vector size"))?,
        if has_frames { fx.covered_pixels } else { 0 },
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
    crate::registered::check_registered(file, &metadata)?;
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
    let meta_end = FIXED_LEN + fx.meta_len as usize;
    let mask_bytes = lay.mask_offset as usize..(lay.mask_offset + lay.mask_len) as usize;
    let tables = coeff_offset..lay.index_offset as usize + 32 * m * nb;
    let vectors = lay.vectors_offset as usize..(lay.vectors_offset + lay.vectors_len) as usize;
    let frames = lay.frames_offset as usize..(lay.frames_offset + lay.frames_len) as usize;
    wire::check_zero_padding(
        file,
        Part::FixedHeader,
        &bytes[..data_offset],
        &[0..meta_end, mask_bytes, tables, vectors.clone(), frames.clone()],
    )?;
    // Inside `[0, data_offset)` as well (covered by the header checksum), so bounded by the file.
    let colour_frames: Vec<ColourFrame> = bytes[frames]
        .chunks_exact(24)
        .map(|b| {
            let f =
                |i: usize| f32::from_le_bytes([b[4 * i], b[4 * i + 1], b[4 * i + 2], b[4 * i + 3]]);
            ColourFrame { e1: [f(0), f(1), f(2)], n: [f(3), f(4), f(5)] }
        })
        .collect();
    if let Some(p) = colour_frames.iter().position(|f| !f.is_valid()) {
        return Err(Error::invalid(
            file,
            Part::ColourFrames { pixel: Some(p) },
            format!("a finite frame, orthonormal to {:e}", crate::block::FRAME_TOLERANCE),
            format!("{:?}", colour_frames[p]),
        ));
    }
    // The section lies inside `[0, data_offset)`, which the file was checked to hold, so this allocates at most
    // what the file holds.
    let light_vectors: Vec<f32> = bytes[vectors]
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    if let Some(i) = light_vectors.iter().position(|v| !v.is_finite()) {
        let g = basis.light_vector_len().unwrap_or(1).max(1) as usize;
        return Err(Error::invalid(
            file,
            Part::LightVectors { vector: Some(i / g) },
            "finite values",
            format!("{} at texel {}", light_vectors[i], i % g),
        ));
    }
    let coeffs: &[CoefficientRecord] =
        bytemuck::cast_slice(&bytes[coeff_offset..coeff_offset + 64 * m]);
    let mut support_solid_angles = Vec::with_capacity(m);
    let finite_non_negative = |x: f32| x.is_finite() && x >= 0.0;
    for (k, r) in coeffs.iter().enumerate() {
        let record = |expected: &str| {
            Error::invalid(
                file,
                Part::CoefficientTable { lightmap: Some(k) },
                expected,
                format!("{r:?}"),
            )
        };
        if !finite_non_negative(r.support_solid_angle) || r.flags > 1 || r.reserved != [0; 2] {
            return Err(record("a finite A_k ≥ 0, flags ≤ 1 and zero reserved fields"));
        }
        if !(finite_non_negative(r.quant_scale) && r.quant_scale <= MAX_QUANT_STEP) {
            return Err(record("a quant_scale of 0 or in (0, f32::MAX / 128]"));
        }
        // The norms may overflow f32 (+∞) for values near f32::MAX; the maxima cannot.
        let norm = |x: f32| x >= 0.0;
        if !r.l2.iter().all(|&x| norm(x)) || r.l2[c..].iter().any(|&x| x != 0.0) {
            return Err(record(
                "l2 ≥ 0 (not NaN) per channel, 0 for channels the file does not have",
            ));
        }
        if !(finite_non_negative(r.max_abs)
            && finite_non_negative(r.max_abs_error)
            && norm(r.l2_error))
        {
            return Err(record("finite max_abs and max_abs_error ≥ 0, l2_error ≥ 0 (not NaN)"));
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
        light_vectors,
        colour_frames,
        metadata,
    };
    let index_offset = lay.index_offset as usize;
    let entries: &[BlockEntry] =
        bytemuck::cast_slice(&bytes[index_offset..index_offset + 32 * m * nb]);
    // Per lightmap: payload bytes, non-zero blocks and stored pixels, checked against its record below.
    let mut counts = vec![(0u64, 0u32, 0u64); m];
    // The end of the last payload, which fixes the canonical file length.
    let mut payload_end = lay.data_offset;
    for (i, e) in entries.iter().enumerate() {
        let (k, b) = (i / nb, i % nb);
        let part = Part::Block { lightmap: k, block: b };
        let bp = header.block_range(b).len();
        let invalid =
            |expected: String| Error::invalid(file, part.clone(), expected, format!("{e:?}"));
        let enc = BlockEncoding::from_code(e.encoding)
            .ok_or_else(|| invalid("an encoding code 0..=6".into()))?;
        let frame = enc == BlockEncoding::FramePlanes;
        if frame {
            let widths = e.plane_widths();
            if !has_frames {
                return Err(invalid(
                    "a colour-frame block only in a file with colour frames".into(),
                ));
            }
            if e.reserved >> 24 != 0
                || !widths.iter().all(|w| PLANE_WIDTHS.contains(w))
                || widths == [0; 3]
            {
                return Err(invalid(
                    "plane widths in {0, 4, 8, 12, 16}, not all 0, and a zero fourth byte".into(),
                ));
            }
            if !(e.scale > 0.0 && e.scale <= MAX_FRAME_STEP) {
                return Err(invalid(format!("a step in (0, {MAX_FRAME_STEP:e}]")));
            }
        } else if e.reserved != 0 {
            return Err(invalid("a zero reserved field".into()));
        }
        if enc == BlockEncoding::Zero {
            if (e.offset, e.len, e.nnz, e.crc) != (0, 0, 0, 0) || e.scale.to_bits() != 0 {
                return Err(invalid("an all-zero entry for a zero block".into()));
            }
            continue;
        }
        let n = e.nnz as usize;
        let want = if frame {
            if n != bp {
                return Err(invalid(format!("{bp} stored pixels in a dense block")));
            }
            frame_planes_len(bp, e.plane_widths())
        } else if enc.is_sparse() {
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
            // A per-lightmap step is every block's step.
            let q = coeffs[k].quant_scale;
            if q != 0.0 && e.scale.to_bits() != q.to_bits() {
                return Err(invalid(format!(
                    "the lightmap's quant_scale {q:e} as the block's step"
                )));
            }
        } else if !frame && e.scale.to_bits() != 0 {
            return Err(invalid("scale 0 for an unquantized block".into()));
        }
        payload_end = payload_end.max(e.offset + u64::from(e.len));
        let count = &mut counts[k];
        count.0 += u64::from(e.len);
        count.1 += 1;
        count.2 += u64::from(e.nnz);
    }
    check_no_overlap(file, entries, nb)?;
    // Nothing after the last payload but its padding to 64 bytes.
    let canonical_len = wire::align_up(payload_end, 64).unwrap_or(u64::MAX);
    if fx.file_len != canonical_len {
        return Err(bad(
            "the canonical file length align(end of the last payload, 64)",
            format!("{}, canonical {canonical_len}", fx.file_len),
        ));
    }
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

/// Scans stored values `v` (`c` per pixel): the number of pixels with a non-zero value, or the index and text
/// of the first value that is not finite.
fn scan_values<T: Copy + std::fmt::Display>(
    v: &[T],
    c: usize,
    finite: impl Fn(T) -> bool,
    nonzero: impl Fn(T) -> bool,
) -> std::result::Result<u64, (usize, String)> {
    if let Some(i) = v.iter().position(|&x| !finite(x)) {
        return Err((i, v[i].to_string()));
    }
    Ok(v.chunks_exact(c).filter(|p| p.iter().any(|&x| nonzero(x))).count() as u64)
}

/// Checks the planes of a `FramePlanes` block of `pixels` pixels: every value in ±(2^(w−1) − 1) (the most
/// negative code is never written), the padding values past the last pixel 0. Returns the pixels with a
/// non-zero value in some plane, or (expected, found) of the first fault.
fn verify_planes(
    pixels: usize,
    widths: [u8; 3],
    planes: &[u8],
) -> std::result::Result<u64, (String, String)> {
    let values = plane_values(pixels);
    let mut nonzero = vec![false; pixels];
    for (j, range) in plane_ranges(pixels, widths).into_iter().enumerate() {
        let w = widths[j];
        if w == 0 {
            continue;
        }
        let plane = &planes[range];
        let min = -(1i32 << (w - 1));
        for i in 0..values {
            let q = plane_value(plane, w, values, i);
            if q == min {
                return Err((
                    format!("{w}-bit values above {min}"),
                    format!("{q} at plane {j} value {i}"),
                ));
            }
            if i >= pixels && q != 0 {
                return Err(("zero padding values".into(), format!("{q} at plane {j} value {i}")));
            }
            if let Some(nz) = nonzero.get_mut(i)
                && q != 0
            {
                *nz = true;
            }
        }
    }
    Ok(nonzero.iter().filter(|&&x| x).count() as u64)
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
