//! The `.iai` format: an illumination adjustable image, one reference image per light direction.
//!
//! Write with [`IaiWriter`] one reference image at a time; read with [`IaiReader`] (in memory, from bytes, or by
//! memory map), by whole image or by tile of covered pixels across all directions. The byte layout is in
//! `FORMAT.md`.

use std::ops::Range;
use std::path::{Path, PathBuf};

use half::f16;
use half::slice::HalfFloatSliceExt;

use crate::atomic::AtomicFile;
use crate::error::{Error, Part, Result};
use crate::limits::ReadOptions;
use crate::storage::{AlignedBytes, Storage};
use crate::types::{Channels, Mask, Metadata, SampleType};
use crate::wire::{self, FIXED_LEN};

/// The magic bytes of an `.iai` file: `\x89IAI\r\n\x1a\n`.
pub const IAI_MAGIC: [u8; 8] = *b"\x89IAI\r\n\x1a\n";

/// The `.iai` format version this crate writes and reads.
pub const IAI_VERSION: u32 = 1;

/// Where the M light directions of an IAI come from, and so their order.
#[derive(Clone, Debug, PartialEq)]
pub enum DirectionSource {
    /// The texel centres of the isocube map of resolution `n` (M = 6n²), in the `isocube` crate's texel order
    /// (index = face·n² + row·n + column).
    Isocube {
        /// Texels per face edge, ≥ 1.
        n: u32,
    },
    /// The texel centres of the cube map of resolution `n` (M = 6n²), in the `cubemap` crate's texel order.
    Cubemap {
        /// Texels per face edge, ≥ 1.
        n: u32,
    },
    /// An explicit list of unit vectors in the world frame (z up), e.g. from a light stage; M = the list length.
    Explicit(Vec<[f32; 3]>),
}

impl DirectionSource {
    /// The number of directions M, or `None` if it overflows `u64`.
    pub fn count(&self) -> Option<u64> {
        match self {
            DirectionSource::Isocube { n } | DirectionSource::Cubemap { n } => {
                (*n as u64).checked_mul(*n as u64)?.checked_mul(6)
            }
            DirectionSource::Explicit(v) => Some(v.len() as u64),
        }
    }

    fn code(&self) -> (u32, u32) {
        match self {
            DirectionSource::Isocube { n } => (0, *n),
            DirectionSource::Cubemap { n } => (1, *n),
            DirectionSource::Explicit(_) => (2, 0),
        }
    }
}

/// Everything about an IAI except its reference images.
#[derive(Clone, Debug, PartialEq)]
pub struct IaiHeader {
    /// Image width in pixels, ≥ 1.
    pub width: u32,
    /// Image height in pixels, ≥ 1.
    pub height: u32,
    /// Channels per pixel.
    pub channels: Channels,
    /// How samples are stored. Readers always return f32.
    pub sample_type: SampleType,
    /// The light directions, in the order the reference images are written.
    pub directions: DirectionSource,
    /// Which pixels are stored; `None` stores all `width · height` pixels.
    pub mask: Option<Mask>,
    /// Free-form metadata (scene, camera, units).
    pub metadata: Metadata,
}

impl IaiHeader {
    /// A header storing every pixel, with no metadata.
    pub fn new(
        width: u32,
        height: u32,
        channels: Channels,
        sample_type: SampleType,
        directions: DirectionSource,
    ) -> IaiHeader {
        IaiHeader {
            width,
            height,
            channels,
            sample_type,
            directions,
            mask: None,
            metadata: Metadata::new(),
        }
    }

    /// The number of directions (reference images) M.
    ///
    /// # Panics
    /// If M overflows `usize` (a header that `IaiWriter::create` rejects).
    pub fn direction_count(&self) -> usize {
        self.directions
            .count()
            .and_then(|m| usize::try_from(m).ok())
            .expect("direction count fits in usize")
    }

    /// The number of stored (covered) pixels P.
    pub fn covered_pixels(&self) -> usize {
        match &self.mask {
            Some(m) => m.covered_count(),
            None => self.width as usize * self.height as usize,
        }
    }

    /// Samples per reference image: P · channels.
    pub fn samples_per_image(&self) -> usize {
        self.covered_pixels() * self.channels.count()
    }

    /// Checks the header for writing; `file` names the destination in errors.
    fn validate(&self, file: &Path) -> Result<()> {
        let arg = |d: String| Err(Error::argument(file, d));
        if self.width == 0 || self.height == 0 {
            return arg(format!("image size {}x{} is empty", self.width, self.height));
        }
        if let Some(m) = &self.mask
            && (m.width(), m.height()) != (self.width, self.height)
        {
            return arg(format!(
                "mask is {}x{}, image is {}x{}",
                m.width(),
                m.height(),
                self.width,
                self.height
            ));
        }
        if self.covered_pixels() == 0 {
            return arg("the mask covers no pixel".into());
        }
        match &self.directions {
            DirectionSource::Isocube { n } | DirectionSource::Cubemap { n } if *n == 0 => {
                return arg("grid resolution n is 0".into());
            }
            DirectionSource::Explicit(v) => {
                if v.is_empty() {
                    return arg("the explicit direction list is empty".into());
                }
                for (i, d) in v.iter().enumerate() {
                    if !is_unit(d) {
                        return arg(format!("direction {i} {d:?} is not a finite unit vector"));
                    }
                }
            }
            _ => {}
        }
        layout_for(self, wire::encode_metadata(&self.metadata).len() as u64)
            .ok_or_else(|| Error::argument(file, "the file size overflows 64 bits"))?;
        Ok(())
    }
}

/// Whether `d` is finite with |‖d‖ − 1| ≤ 1e-4.
fn is_unit(d: &[f32; 3]) -> bool {
    let n2 = d.iter().map(|&c| c as f64 * c as f64).sum::<f64>();
    n2.is_finite() && (n2.sqrt() - 1.0).abs() <= 1e-4
}

/// The fixed 128-byte header (see FORMAT.md).
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct IaiFixed {
    magic: [u8; 8],
    endian: u32,
    version: u32,
    width: u32,
    height: u32,
    channels: u32,
    sample_type: u32,
    direction_kind: u32,
    direction_n: u32,
    direction_count: u64,
    covered_pixels: u64,
    has_mask: u32,
    reserved0: u32,
    meta_len: u64,
    mask_offset: u64,
    directions_offset: u64,
    checksums_offset: u64,
    data_offset: u64,
    image_stride: u64,
    file_len: u64,
    reserved1: u32,
    header_crc: u32,
}

const _: () = assert!(std::mem::size_of::<IaiFixed>() == FIXED_LEN);

/// The canonical placement of every section, computed from the header fields.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Layout {
    meta_len: u64,
    mask_offset: u64,
    mask_len: u64,
    directions_offset: u64,
    directions_len: u64,
    checksums_offset: u64,
    data_offset: u64,
    image_bytes: u64,
    image_stride: u64,
    file_len: u64,
}

// The fields of the fixed header that fix the layout; a struct would only rename them.
#[allow(clippy::too_many_arguments)]
fn layout(
    width: u32,
    height: u32,
    channels: u64,
    sample_size: u64,
    m: u64,
    p: u64,
    has_mask: bool,
    explicit: bool,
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
    let (mut directions_offset, mut directions_len) = (0, 0);
    if explicit {
        pos = wire::align_up(pos, 8)?;
        directions_offset = pos;
        directions_len = m.checked_mul(12)?;
        pos = pos.checked_add(directions_len)?;
    }
    pos = wire::align_up(pos, 8)?;
    let checksums_offset = pos;
    pos = pos.checked_add(m.checked_mul(4)?)?;
    let data_offset = wire::align_up(pos, 64)?;
    let image_bytes = p.checked_mul(channels)?.checked_mul(sample_size)?;
    let image_stride = wire::align_up(image_bytes, 64)?;
    let file_len = data_offset.checked_add(m.checked_mul(image_stride)?)?;
    Some(Layout {
        meta_len,
        mask_offset,
        mask_len,
        directions_offset,
        directions_len,
        checksums_offset,
        data_offset,
        image_bytes,
        image_stride,
        file_len,
    })
}

fn layout_for(h: &IaiHeader, meta_len: u64) -> Option<Layout> {
    layout(
        h.width,
        h.height,
        h.channels.count() as u64,
        h.sample_type.size() as u64,
        h.directions.count()?,
        h.covered_pixels() as u64,
        h.mask.is_some(),
        matches!(h.directions, DirectionSource::Explicit(_)),
        meta_len,
    )
}

/// Encodes the bytes before the payload (fixed header, metadata, mask, directions, checksum table).
fn encode_prefix(h: &IaiHeader, checksums: &[u32]) -> Vec<u8> {
    let meta = wire::encode_metadata(&h.metadata);
    let lay = layout_for(h, meta.len() as u64).expect("validated header");
    let (kind, n) = h.directions.code();
    let fixed = IaiFixed {
        magic: IAI_MAGIC,
        endian: wire::ENDIAN_MARKER,
        version: IAI_VERSION,
        width: h.width,
        height: h.height,
        channels: h.channels.count() as u32,
        sample_type: h.sample_type.code(),
        direction_kind: kind,
        direction_n: n,
        direction_count: h.directions.count().expect("validated header"),
        covered_pixels: h.covered_pixels() as u64,
        has_mask: h.mask.is_some() as u32,
        reserved0: 0,
        meta_len: lay.meta_len,
        mask_offset: lay.mask_offset,
        directions_offset: lay.directions_offset,
        checksums_offset: lay.checksums_offset,
        data_offset: lay.data_offset,
        image_stride: lay.image_stride,
        file_len: lay.file_len,
        reserved1: 0,
        header_crc: 0,
    };
    let mut out = vec![0u8; lay.data_offset as usize];
    out[..FIXED_LEN].copy_from_slice(bytemuck::bytes_of(&fixed));
    out[FIXED_LEN..FIXED_LEN + meta.len()].copy_from_slice(&meta);
    if let Some(mask) = &h.mask {
        let o = lay.mask_offset as usize;
        out[o..o + mask.as_bytes().len()].copy_from_slice(mask.as_bytes());
    }
    if let DirectionSource::Explicit(dirs) = &h.directions {
        let o = lay.directions_offset as usize;
        out[o..o + dirs.len() * 12].copy_from_slice(bytemuck::cast_slice(dirs));
    }
    let o = lay.checksums_offset as usize;
    out[o..o + checksums.len() * 4].copy_from_slice(bytemuck::cast_slice(checksums));
    let crc = wire::header_crc(&out);
    out[wire::CRC_FIELD..wire::CRC_FIELD + 4].copy_from_slice(&crc.to_le_bytes());
    out
}

/// Writes an `.iai` file as a stream, one reference image at a time, atomically.
///
/// The file appears under its final name only when [`finish`](IaiWriter::finish) succeeds; dropping the writer
/// earlier (an error, a panic, a cancelled capture) deletes the temporary file and leaves any previous file at
/// that path untouched. Memory use is one reference image's encoding buffer plus the header.
///
/// # Examples
/// ```
/// use iai_io::{Channels, DirectionSource, IaiHeader, IaiReader, IaiWriter, SampleType};
/// # let dir = tempfile::tempdir()?;
/// let path = dir.path().join("scene.iai");
/// let header = IaiHeader::new(4, 2, Channels::Rgb, SampleType::F32, DirectionSource::Isocube { n: 1 });
/// let mut writer = IaiWriter::create(&path, &header)?;
/// for i in 0..header.direction_count() {
///     let image = vec![i as f32; header.samples_per_image()];
///     writer.write_image(&image)?;
/// }
/// writer.finish()?;
///
/// let iai = IaiReader::open(&path)?;
/// let mut tile = vec![0.0; 2 * 3 * 6]; // 2 pixels × 3 channels × 6 directions
/// iai.read_tile_into(0..2, &mut tile)?;
/// assert_eq!(&tile[..6], &[0.0, 1.0, 2.0, 3.0, 4.0, 5.0]); // pixel 0, red, all directions
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct IaiWriter {
    file: AtomicFile,
    header: IaiHeader,
    checksums: Vec<u32>,
    samples: usize,
    padding: usize,
    scratch: Vec<f16>,
}

impl IaiWriter {
    /// Starts writing `header` to `path` (through a temporary file in the same directory).
    ///
    /// # Errors
    /// `Error::Argument` if the header is inconsistent (empty size, mask size mismatch, no covered pixel, a zero
    /// grid resolution, an empty or non-unit explicit direction list); `Error::Io` if the temporary file cannot be
    /// created.
    pub fn create(path: impl AsRef<Path>, header: &IaiHeader) -> Result<IaiWriter> {
        let path = path.as_ref();
        header.validate(path)?;
        let m = header.direction_count();
        let mut file = AtomicFile::create(path)?;
        // A provisional header with a zero magic: a temporary file left by a crashed writer is refused as
        // `Magic` by every reader (as the `.lmap` writer's reserved zeros are); `finish` writes the real one.
        let mut prefix = encode_prefix(header, &vec![0; m]);
        prefix[..IAI_MAGIC.len()].fill(0);
        file.write_all(&prefix)?;
        let samples = header.samples_per_image();
        let bytes = samples * header.sample_type.size();
        Ok(IaiWriter {
            file,
            header: header.clone(),
            checksums: Vec::with_capacity(m),
            samples,
            padding: bytes.next_multiple_of(64) - bytes,
            scratch: Vec::new(),
        })
    }

    /// The header being written.
    pub fn header(&self) -> &IaiHeader {
        &self.header
    }

    /// How many reference images have been written so far.
    pub fn images_written(&self) -> usize {
        self.checksums.len()
    }

    /// Writes the next reference image (direction index [`images_written`](IaiWriter::images_written)):
    /// the values of the covered pixels in covered-pixel order, channels interleaved, radiance under a
    /// unit-radiance light from that direction. f16 files round to nearest.
    ///
    /// # Errors
    /// `Error::Argument` if `values.len()` is not P · channels or all M images were written;
    /// `Error::BadSample` for a NaN or infinite value, or one beyond the f16 range in an f16 file;
    /// `Error::Io` on a write failure.
    pub fn write_image(&mut self, values: &[f32]) -> Result<()> {
        let index = self.checksums.len();
        let path = self.file.path().to_path_buf();
        if index == self.header.direction_count() {
            return Err(Error::argument(
                &path,
                format!("all {index} reference images are already written"),
            ));
        }
        if values.len() != self.samples {
            return Err(Error::argument(
                &path,
                format!(
                    "reference image {index} has {} values, expected {} (covered pixels × channels)",
                    values.len(),
                    self.samples
                ),
            ));
        }
        let bad = |v: f32, reason| Error::BadSample {
            file: path.clone(),
            part: Part::Image { index },
            value: v,
            reason,
        };
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(bad(values[i], "not finite"));
        }
        let mut hasher = crc32fast::Hasher::new();
        match self.header.sample_type {
            SampleType::F32 => {
                let bytes: &[u8] = bytemuck::cast_slice(values);
                hasher.update(bytes);
                self.file.write_all(bytes)?;
            }
            SampleType::F16 => {
                if let Some(i) = values.iter().position(|v| v.abs() > f16::MAX.to_f32()) {
                    return Err(bad(values[i], "beyond the f16 range"));
                }
                self.scratch.resize(values.len(), f16::ZERO);
                self.scratch.convert_from_f32_slice(values);
                let bytes: &[u8] = bytemuck::cast_slice(&self.scratch);
                hasher.update(bytes);
                self.file.write_all(bytes)?;
            }
        }
        self.file.write_all(&[0u8; 64][..self.padding])?;
        self.checksums.push(hasher.finalize());
        Ok(())
    }

    /// Completes the file: writes the checksum table and the header checksum, fsyncs and renames it into place.
    ///
    /// # Errors
    /// `Error::Argument` if fewer than M images were written (the temporary file is deleted); `Error::Io`.
    pub fn finish(mut self) -> Result<()> {
        let m = self.header.direction_count();
        if self.checksums.len() != m {
            return Err(Error::argument(
                self.file.path(),
                format!("only {} of {m} reference images were written", self.checksums.len()),
            ));
        }
        let prefix = encode_prefix(&self.header, &self.checksums);
        self.file.write_at(0, &prefix)?;
        self.file.commit()
    }
}

/// A borrowed view of one stored reference image: P · channels samples in covered-pixel order.
#[derive(Clone, Copy, Debug)]
pub enum ImageView<'a> {
    /// f32 samples.
    F32(&'a [f32]),
    /// f16 samples.
    F16(&'a [f16]),
}

impl ImageView<'_> {
    /// The number of samples.
    pub fn len(&self) -> usize {
        match self {
            ImageView::F32(v) => v.len(),
            ImageView::F16(v) => v.len(),
        }
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Converts samples `range` to f32 into `out`.
    ///
    /// # Panics
    /// If `range` is out of bounds or `out.len() != range.len()`.
    pub fn copy_to_f32(&self, range: Range<usize>, out: &mut [f32]) {
        match self {
            ImageView::F32(v) => out.copy_from_slice(&v[range]),
            ImageView::F16(v) => v[range].convert_to_f32_slice(out),
        }
    }
}

/// A validated `.iai` file, in memory or memory-mapped. `Sync`: share it across threads to read tiles in parallel.
pub struct IaiReader {
    storage: Storage,
    path: PathBuf,
    header: IaiHeader,
    m: usize,
    samples: usize,
    data_offset: usize,
    stride: usize,
    image_bytes: usize,
    checksums: Vec<u32>,
}

impl std::fmt::Debug for IaiReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("IaiReader").field("path", &self.path).field("header", &self.header).finish()
    }
}

impl IaiReader {
    /// Reads a whole `.iai` file into memory and validates everything, including every image's checksum.
    ///
    /// # Errors
    /// `Error::Io`, `Error::Limit` (file larger than `Limits::max_alloc`), and the format errors of
    /// [`from_bytes`](IaiReader::from_bytes).
    pub fn open(path: impl AsRef<Path>) -> Result<IaiReader> {
        IaiReader::open_with(path, &ReadOptions::default())
    }

    /// As [`open`](IaiReader::open), with explicit options.
    ///
    /// # Errors
    /// As [`open`](IaiReader::open).
    pub fn open_with(path: impl AsRef<Path>, options: &ReadOptions) -> Result<IaiReader> {
        let path = path.as_ref();
        let bytes = AlignedBytes::read_file(path, &options.limits)?;
        IaiReader::from_storage(Storage::Owned(bytes), path.to_path_buf(), options)
    }

    /// Validates and copies an in-memory `.iai` file (into a 64-byte-aligned buffer), checking everything.
    ///
    /// # Errors
    /// `Error::Magic` (not an `.iai`), `Error::Version` (another format version), `Error::Truncated`,
    /// `Error::Checksum` (header or an image, naming it), `Error::Invalid` (inconsistent fields: mask count ≠
    /// stored pixels, offsets off the canonical layout, overflowing sizes, non-unit directions, bad metadata).
    pub fn from_bytes(bytes: &[u8]) -> Result<IaiReader> {
        IaiReader::from_bytes_with(bytes, &ReadOptions::default())
    }

    /// As [`from_bytes`](IaiReader::from_bytes), with explicit options.
    ///
    /// # Errors
    /// As [`from_bytes`](IaiReader::from_bytes).
    pub fn from_bytes_with(bytes: &[u8], options: &ReadOptions) -> Result<IaiReader> {
        IaiReader::from_storage(
            Storage::Owned(AlignedBytes::copy_from(bytes)),
            PathBuf::from("<memory>"),
            options,
        )
    }

    pub(crate) fn from_storage(
        storage: Storage,
        path: PathBuf,
        options: &ReadOptions,
    ) -> Result<IaiReader> {
        let reader = parse(storage, path)?;
        if options.verify_payload {
            reader.verify()?;
        }
        Ok(reader)
    }

    /// The header.
    pub fn header(&self) -> &IaiHeader {
        &self.header
    }

    /// The file's path (`<memory>` for `from_bytes`).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The number of directions (reference images) M.
    pub fn direction_count(&self) -> usize {
        self.m
    }

    /// The number of stored (covered) pixels P.
    pub fn covered_pixels(&self) -> usize {
        self.samples / self.header.channels.count()
    }

    /// The channel count, 1 or 3.
    pub fn channels(&self) -> usize {
        self.header.channels.count()
    }

    /// Zero-copy view of reference image `index` (direction order), straight from the file's bytes.
    ///
    /// # Panics
    /// If `index >= direction_count()`.
    pub fn image(&self, index: usize) -> ImageView<'_> {
        assert!(index < self.m, "reference image {index} out of range 0..{}", self.m);
        let start = self.data_offset + index * self.stride;
        let bytes = &self.storage[start..start + self.image_bytes];
        // Casts cannot fail: the payload is 64-aligned in a 64-aligned buffer or a page-aligned map, and the
        // length is a multiple of the sample size.
        match self.header.sample_type {
            SampleType::F32 => ImageView::F32(bytemuck::cast_slice(bytes)),
            SampleType::F16 => ImageView::F16(bytemuck::cast_slice(bytes)),
        }
    }

    /// Copies reference image `index` into `out` as f32 (P · channels values, covered-pixel order, interleaved).
    ///
    /// # Errors
    /// `Error::Argument` if `index >= M` or `out` has the wrong length.
    pub fn read_image_into(&self, index: usize, out: &mut [f32]) -> Result<()> {
        if index >= self.m || out.len() != self.samples {
            return Err(Error::argument(
                &self.path,
                format!(
                    "image {index} of {} into {} values (expected {})",
                    self.m,
                    out.len(),
                    self.samples
                ),
            ));
        }
        self.image(index).copy_to_f32(0..self.samples, out);
        Ok(())
    }

    /// Reads a tile of covered pixels across all M directions, transposed so each (pixel, channel) is one
    /// contiguous M-vector: `out[(p · channels + c) · M + i]` = pixel `pixels.start + p`, channel `c`,
    /// direction `i`. f16 samples are converted to f32.
    ///
    /// The tile touches `M` runs of `pixels.len() · channels` samples, one per reference image; choose tiles of at
    /// least a page per run (≥ 1024 pixels for f32 RGB) when reading from a memory map.
    ///
    /// # Errors
    /// `Error::Argument` if `pixels` is not inside `0..P` or `out.len() != pixels.len() · channels · M`.
    pub fn read_tile_into(&self, pixels: Range<usize>, out: &mut [f32]) -> Result<()> {
        let c = self.channels();
        let p = self.covered_pixels();
        if pixels.start > pixels.end || pixels.end > p || out.len() != pixels.len() * c * self.m {
            return Err(Error::argument(
                &self.path,
                format!(
                    "tile {pixels:?} of {p} covered pixels into {} values (expected {})",
                    out.len(),
                    pixels.len() * c * self.m
                ),
            ));
        }
        let samples = pixels.start * c..pixels.end * c;
        let q = samples.len();
        let m = self.m;
        // Blocks of ROWS consecutive samples: for each direction, read the block's run (one cache line of f32) and
        // write it down a column of the ROWS output rows, which stay in L1 until they are complete.
        const ROWS: usize = 16;
        let mut run = [0f32; ROWS];
        for s0 in (0..q).step_by(ROWS) {
            let ns = ROWS.min(q - s0);
            let src = samples.start + s0..samples.start + s0 + ns;
            let rows = &mut out[s0 * m..(s0 + ns) * m];
            for i in 0..m {
                self.image(i).copy_to_f32(src.clone(), &mut run[..ns]);
                for (r, &v) in run[..ns].iter().enumerate() {
                    rows[r * m + i] = v;
                }
            }
        }
        Ok(())
    }

    /// Verifies the checksum of reference image `index`.
    ///
    /// # Errors
    /// `Error::Checksum` naming the image; `Error::Argument` if `index >= M`.
    pub fn verify_image(&self, index: usize) -> Result<()> {
        if index >= self.m {
            return Err(Error::argument(&self.path, format!("image {index} of {}", self.m)));
        }
        let start = self.data_offset + index * self.stride;
        let found = wire::crc(&self.storage[start..start + self.image_bytes]);
        let expected = self.checksums[index];
        if found != expected {
            return Err(Error::Checksum {
                file: self.path.clone(),
                part: Part::Image { index },
                expected,
                found,
            });
        }
        Ok(())
    }

    /// Verifies every reference image's checksum (reads the whole payload once).
    ///
    /// # Errors
    /// The first `Error::Checksum`, naming the image.
    pub fn verify(&self) -> Result<()> {
        (0..self.m).try_for_each(|i| self.verify_image(i))
    }
}

/// Validates the structure of an `.iai` file.
fn parse(storage: Storage, path: PathBuf) -> Result<IaiReader> {
    let bytes: &[u8] = &storage;
    let file = path.as_path();
    wire::check_preamble(file, bytes, &IAI_MAGIC, ".iai", IAI_VERSION)?;
    let fx: IaiFixed = bytemuck::pod_read_unaligned(&bytes[..FIXED_LEN]);
    let bad = |what: &str, found: String| Error::invalid(file, Part::FixedHeader, what, found);
    if fx.width == 0 || fx.height == 0 {
        return Err(bad("a non-empty image size", format!("{}x{}", fx.width, fx.height)));
    }
    let channels = Channels::try_from_count(fx.channels as usize)
        .ok_or_else(|| bad("channels 1 or 3", fx.channels.to_string()))?;
    let sample_type = SampleType::from_code(fx.sample_type)
        .ok_or_else(|| bad("sample type 0 (f32) or 1 (f16)", fx.sample_type.to_string()))?;
    let explicit = match fx.direction_kind {
        0 | 1 => {
            let m = (fx.direction_n as u64).pow(2).checked_mul(6);
            if fx.direction_n == 0 || m != Some(fx.direction_count) {
                return Err(bad(
                    "a grid resolution n ≥ 1 and direction count 6n²",
                    format!("n {} and count {}", fx.direction_n, fx.direction_count),
                ));
            }
            false
        }
        2 => {
            if fx.direction_n != 0 || fx.direction_count == 0 {
                return Err(bad(
                    "n = 0 and at least one explicit direction",
                    format!("n {} and count {}", fx.direction_n, fx.direction_count),
                ));
            }
            true
        }
        k => return Err(bad("direction kind 0, 1 or 2", k.to_string())),
    };
    if fx.has_mask > 1 || fx.reserved0 != 0 || fx.reserved1 != 0 {
        return Err(bad("has_mask 0 or 1 and zero reserved fields", format!("{}", fx.has_mask)));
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
    let lay = layout(
        fx.width,
        fx.height,
        fx.channels as u64,
        sample_type.size() as u64,
        fx.direction_count,
        fx.covered_pixels,
        fx.has_mask == 1,
        explicit,
        fx.meta_len,
    )
    .ok_or_else(|| wire::overflow(file, "file size"))?;
    let stored = (
        fx.mask_offset,
        fx.directions_offset,
        fx.checksums_offset,
        fx.data_offset,
        fx.image_stride,
        fx.file_len,
    );
    let canonical = (
        lay.mask_offset,
        lay.directions_offset,
        lay.checksums_offset,
        lay.data_offset,
        lay.image_stride,
        lay.file_len,
    );
    if stored != canonical {
        return Err(bad(
            "section offsets (mask, directions, checksums, data, stride, file length) of the canonical layout",
            format!("{stored:?}, canonical {canonical:?}"),
        ));
    }
    let len = bytes.len() as u64;
    if len < lay.data_offset {
        return Err(Error::Truncated {
            file: path.clone(),
            part: Part::FixedHeader,
            needed: lay.data_offset,
            available: len,
        });
    }
    let data_offset = wire::to_usize(file, Part::FixedHeader, "a data offset", lay.data_offset)?;
    wire::check_header_crc(file, bytes, data_offset, fx.header_crc)?;
    if len != lay.file_len {
        // Find the first image that does not fit, to name it.
        let index = if len < lay.file_len {
            ((len - lay.data_offset) / lay.image_stride.max(1)) as usize
        } else {
            0
        };
        return if len < lay.file_len {
            Err(Error::Truncated {
                file: path.clone(),
                part: Part::Image { index },
                needed: lay.file_len,
                available: len,
            })
        } else {
            Err(Error::invalid(
                file,
                Part::File,
                format!("{} bytes", lay.file_len),
                format!("{len} bytes"),
            ))
        };
    }
    // From here on, every section lies inside the file (the canonical layout ends at file_len = len).
    let meta = wire::decode_metadata(file, &bytes[FIXED_LEN..FIXED_LEN + lay.meta_len as usize])?;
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
    let m = wire::to_usize(file, Part::FixedHeader, "a direction count", fx.direction_count)?;
    let directions = match fx.direction_kind {
        0 => DirectionSource::Isocube { n: fx.direction_n },
        1 => DirectionSource::Cubemap { n: fx.direction_n },
        _ => {
            let o = lay.directions_offset as usize;
            let raw = &bytes[o..o + lay.directions_len as usize];
            let dirs: Vec<[f32; 3]> =
                raw.chunks_exact(12).map(bytemuck::pod_read_unaligned::<[f32; 3]>).collect();
            if let Some(i) = dirs.iter().position(|d| !is_unit(d)) {
                return Err(Error::invalid(
                    file,
                    Part::Directions,
                    format!("direction {i} a finite unit vector"),
                    format!("{:?}", dirs[i]),
                ));
            }
            DirectionSource::Explicit(dirs)
        }
    };
    let o = lay.checksums_offset as usize;
    let checksums: Vec<u32> =
        bytes[o..o + 4 * m].chunks_exact(4).map(bytemuck::pod_read_unaligned).collect();
    let header = IaiHeader {
        width: fx.width,
        height: fx.height,
        channels,
        sample_type,
        directions,
        mask,
        metadata: meta,
    };
    let samples = header.samples_per_image();
    Ok(IaiReader {
        data_offset,
        stride: lay.image_stride as usize,
        image_bytes: lay.image_bytes as usize,
        storage,
        path,
        header,
        m,
        samples,
        checksums,
    })
}

#[cfg(test)]
mod tests;
