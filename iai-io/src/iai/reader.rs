//! The `.iai` reader: [`IaiReader`] validates a file's structure from bytes, a buffer read into memory, a
//! memory map, or the header alone of a file it then reads by positioned reads (streaming, with bounded buffers),
//! and reads reference images whole, in pixel ranges, or as transposed tiles of pixels across all directions;
//! image checksums are verified on open or on request.

use std::fs::File;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use half::f16;
use half::slice::HalfFloatSliceExt;

use super::header::{
    DirectionSource, IAI_MAGIC, IAI_VERSION, IaiFixed, IaiHeader, is_unit, layout,
};
use crate::error::{Error, Part, Result};
use crate::limits::ReadOptions;
use crate::storage::{AlignedBytes, Storage, read_exact_at};
use crate::types::{Channels, Mask, SampleType};
use crate::wire::{self, FIXED_LEN};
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

/// Where a reader's payload is.
enum Source {
    /// The whole file: read into memory, copied from a caller's slice, or memory-mapped.
    Bytes(Storage),
    /// The open file, read by positioned reads in pieces of at most `buffer` bytes
    /// ([`IaiReader::open_streaming`]).
    File {
        /// The file, read without a shared cursor, so threads read it at once.
        file: File,
        /// [`ReadOptions::buffer_bytes`], at least 64.
        buffer: usize,
    },
}

/// A validated `.iai` file: in memory, memory-mapped, or streamed from the file by positioned reads. `Sync`: share
/// it across threads to read tiles in parallel.
pub struct IaiReader {
    source: Source,
    path: PathBuf,
    header: IaiHeader,
    m: usize,
    samples: usize,
    data_offset: usize,
    stride: usize,
    image_bytes: usize,
    checksums: Vec<u32>,
    /// Whether every image passed [`IaiReader::verify`] (or the caller took the payload as it is with
    /// [`IaiReader::assume_verified`]).
    verified: AtomicBool,
}

impl std::fmt::Debug for IaiReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("IaiReader")
            .field("path", &self.path)
            .field("streaming", &self.is_streaming())
            .field("header", &self.header)
            .finish()
    }
}

/// Reference images read at once into a tile's staging buffer by a streaming reader: one f32 cache line of each
/// output row is then written at a time.
const TILE_GROUP: usize = 16;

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

    /// Opens an `.iai` file for streaming: reads and validates its structure (everything before the payload, as
    /// [`from_bytes`](IaiReader::from_bytes) does, against the file's real length), then reads the payload on
    /// demand by positioned reads (`pread`) in pieces of at most [`ReadOptions::buffer_bytes`]. Memory is then
    /// bounded by the header, that buffer (per call in flight) and the caller's own buffers, whatever the file's
    /// size: nothing is mapped, and the pages the system caches are not the process's. With
    /// `options.verify_payload` every image is verified on open, one sequential pass in pieces of the buffer's size;
    /// otherwise on request ([`verify_once`](IaiReader::verify_once), which every consumer of a whole payload calls).
    ///
    /// Every read gives the same values as the other readers; [`image`](IaiReader::image), the zero-copy view, is
    /// not available (use [`read_image_into`](IaiReader::read_image_into),
    /// [`read_pixels_into`](IaiReader::read_pixels_into) or [`read_tile_into`](IaiReader::read_tile_into)).
    /// The file must not change while the reader is open (as for any reader of a file; this crate's writers replace
    /// files by rename): a file truncated meanwhile gives `Error::Truncated`, one rewritten in place fails
    /// verification or gives the new bytes, never undefined behaviour.
    ///
    /// # Errors
    /// `Error::Io`, `Error::Limit` (a header section larger than `Limits::max_alloc`), and the format errors of
    /// [`from_bytes`](IaiReader::from_bytes), the same for the same file.
    ///
    /// # Examples
    /// ```
    /// use iai_io::{Channels, DirectionSource, IaiHeader, IaiReader, IaiWriter, ReadOptions, SampleType};
    /// # let dir = tempfile::tempdir()?;
    /// # let path = dir.path().join("s.iai");
    /// let header = IaiHeader::new(4, 2, Channels::Mono, SampleType::F16, DirectionSource::Isocube { n: 1 });
    /// let mut w = IaiWriter::create(&path, &header)?;
    /// for i in 0..6 {
    ///     w.write_image(&[i as f32; 8])?;
    /// }
    /// w.finish()?;
    /// let options = ReadOptions { buffer_bytes: 64, ..ReadOptions::default() }; // verifies on open
    /// let iai = IaiReader::open_streaming(&path, &options)?;
    /// let mut tile = vec![0.0; 2 * 6];
    /// iai.read_tile_into(3..5, &mut tile)?; // pixels 3 and 4 under the six lights
    /// assert_eq!(tile[..6], [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn open_streaming(path: impl AsRef<Path>, options: &ReadOptions) -> Result<IaiReader> {
        let path = path.as_ref();
        let file = File::open(path).map_err(|e| Error::io(path, e))?;
        let len = file.metadata().map_err(|e| Error::io(path, e))?.len();
        // The fixed header first (or the whole file if shorter), then everything before the payload.
        let mut head = vec![0u8; len.min(FIXED_LEN as u64) as usize];
        read_exact_at(&file, &mut head, 0).map_err(|e| Error::io(path, e))?;
        let mut parsed = parse(&head, len, path)?;
        if let Parsed::NeedsPrefix(needed) = parsed {
            if needed > options.limits.max_alloc {
                return Err(Error::Limit {
                    file: path.to_path_buf(),
                    what: "reading the header sections".into(),
                    needed,
                    limit: options.limits.max_alloc,
                });
            }
            // `parse` checked that the file holds `needed` bytes.
            head = vec![0u8; wire::to_usize(path, Part::FixedHeader, "a data offset", needed)?];
            read_exact_at(&file, &mut head, 0).map_err(|e| Error::io(path, e))?;
            parsed = parse(&head, len, path)?;
        }
        let reader = IaiReader::assemble(
            Source::File { file, buffer: options.buffer_bytes.max(64) },
            path.to_path_buf(),
            parsed,
            len,
        )?;
        if options.verify_payload {
            reader.verify()?;
        }
        Ok(reader)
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
        let len = storage.len() as u64;
        let parsed = parse(&storage, len, &path)?;
        let reader = IaiReader::assemble(Source::Bytes(storage), path, parsed, len)?;
        if options.verify_payload {
            reader.verify()?;
        }
        Ok(reader)
    }

    /// The reader of a parsed structure.
    fn assemble(source: Source, path: PathBuf, parsed: Parsed, len: u64) -> Result<IaiReader> {
        let s = match parsed {
            Parsed::Complete(s) => s,
            // Only when the bytes parsed were shorter than the file: a file that grew between two reads.
            Parsed::NeedsPrefix(needed) => {
                return Err(Error::Truncated {
                    file: path,
                    part: Part::FixedHeader,
                    needed,
                    available: len,
                });
            }
        };
        Ok(IaiReader {
            source,
            path,
            header: s.header,
            m: s.m,
            samples: s.samples,
            data_offset: s.data_offset,
            stride: s.stride,
            image_bytes: s.image_bytes,
            checksums: s.checksums,
            verified: AtomicBool::new(false),
        })
    }

    /// The header.
    pub fn header(&self) -> &IaiHeader {
        &self.header
    }

    /// The file's path (`<memory>` for `from_bytes`).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether the payload is read from the file on demand ([`open_streaming`](IaiReader::open_streaming)) rather
    /// than held in memory or mapped.
    pub fn is_streaming(&self) -> bool {
        matches!(self.source, Source::File { .. })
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
    /// If `index >= direction_count()`, or if the reader streams ([`is_streaming`](IaiReader::is_streaming)):
    /// its bytes are not in memory; [`read_pixels_into`](IaiReader::read_pixels_into) reads any reader.
    pub fn image(&self, index: usize) -> ImageView<'_> {
        assert!(index < self.m, "reference image {index} out of range 0..{}", self.m);
        let Source::Bytes(storage) = &self.source else {
            panic!("{}: a streaming reader has no zero-copy image views", self.path.display());
        };
        let start = self.data_offset + index * self.stride;
        let bytes = &storage[start..start + self.image_bytes];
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
    /// `Error::Argument` if `index >= M` or `out` has the wrong length; for a streaming reader, `Error::Io` or
    /// `Error::Truncated` if reading fails.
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
        self.read_samples(index, 0..self.samples, out, &mut Vec::new())
    }

    /// Copies covered pixels `pixels` of reference image `index` into `out` as f32 (`pixels.len()` · channels
    /// values, interleaved): a part of [`read_image_into`](IaiReader::read_image_into), one run of the file.
    ///
    /// # Errors
    /// `Error::Argument` if `index >= M`, `pixels` is not inside `0..P` or `out` has the wrong length; for a
    /// streaming reader, `Error::Io` or `Error::Truncated` if reading fails.
    pub fn read_pixels_into(
        &self,
        index: usize,
        pixels: Range<usize>,
        out: &mut [f32],
    ) -> Result<()> {
        let c = self.channels();
        let p = self.covered_pixels();
        if index >= self.m
            || pixels.start > pixels.end
            || pixels.end > p
            || out.len() != pixels.len() * c
        {
            return Err(Error::argument(
                &self.path,
                format!(
                    "pixels {pixels:?} of image {index} ({p} covered pixels of {} images) into {} values",
                    self.m,
                    out.len()
                ),
            ));
        }
        self.read_samples(index, pixels.start * c..pixels.end * c, out, &mut Vec::new())
    }

    /// Samples `samples` of image `index` as f32 into `out` (of the same length, arguments checked by the caller);
    /// a streaming reader reads them in pieces of at most its buffer, f16 through `staging`.
    fn read_samples(
        &self,
        index: usize,
        samples: Range<usize>,
        out: &mut [f32],
        staging: &mut Vec<f16>,
    ) -> Result<()> {
        let (file, buffer) = match &self.source {
            Source::Bytes(_) => {
                self.image(index).copy_to_f32(samples, out);
                return Ok(());
            }
            Source::File { file, buffer } => (file, *buffer),
        };
        let base = (self.data_offset + index * self.stride) as u64;
        match self.header.sample_type {
            SampleType::F32 => {
                // Straight into the caller's buffer: the samples are little-endian f32, as in memory.
                let per = buffer / 4;
                for (j, piece) in out.chunks_mut(per).enumerate() {
                    let offset = base + 4 * (samples.start + j * per) as u64;
                    self.read_at(file, index, bytemuck::cast_slice_mut(piece), offset)?;
                }
            }
            SampleType::F16 => {
                let per = buffer / 2;
                staging.resize(per.min(out.len()), f16::ZERO);
                for (j, piece) in out.chunks_mut(per).enumerate() {
                    let offset = base + 2 * (samples.start + j * per) as u64;
                    let raw = &mut staging[..piece.len()];
                    self.read_at(file, index, bytemuck::cast_slice_mut(raw), offset)?;
                    raw.convert_to_f32_slice(piece);
                }
            }
        }
        Ok(())
    }

    /// One positioned read of the file, for image `index`; a file that ends first was truncated after it was
    /// opened.
    fn read_at(&self, file: &File, index: usize, buf: &mut [u8], offset: u64) -> Result<()> {
        read_exact_at(file, buf, offset).map_err(|e| {
            if e.kind() == std::io::ErrorKind::UnexpectedEof {
                Error::Truncated {
                    file: self.path.clone(),
                    part: Part::Image { index },
                    needed: offset + buf.len() as u64,
                    available: file.metadata().map_or(0, |m| m.len()),
                }
            } else {
                Error::io(&self.path, e)
            }
        })
    }

    /// Reads a tile of covered pixels across all M directions, transposed so each (pixel, channel) is one
    /// contiguous M-vector: `out[(p · channels + c) · M + i]` = pixel `pixels.start + p`, channel `c`,
    /// direction `i`. f16 samples are converted to f32.
    ///
    /// The tile touches `M` runs of `pixels.len() · channels` samples, one per reference image (the payload is
    /// image-major); choose tiles of at least a page per run (≥ 1024 pixels for f32 RGB, 2048 for f16) when
    /// reading from a memory map. A streaming reader makes one positioned read per run (more if a run exceeds its
    /// buffer), [`TILE_GROUP`] images at a time into a staging buffer of at most `buffer_bytes` f32, then
    /// transposes it into `out`.
    ///
    /// # Errors
    /// `Error::Argument` if `pixels` is not inside `0..P` or `out.len() != pixels.len() · channels · M`; for a
    /// streaming reader, `Error::Io` or `Error::Truncated` if reading fails.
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
        if let Source::File { buffer, .. } = self.source {
            // Runs of `piece` samples of `group` images at a time, staged as f32 in at most `buffer` bytes.
            let piece = (buffer / 4).clamp(1, q.max(1));
            let group = (buffer / (4 * piece)).clamp(1, TILE_GROUP);
            let mut runs = vec![0f32; group.min(m) * piece.min(q)];
            let mut staging = Vec::new();
            for a in (0..q).step_by(piece) {
                let np = piece.min(q - a);
                let src = samples.start + a..samples.start + a + np;
                for i0 in (0..m).step_by(group) {
                    let ng = group.min(m - i0);
                    for (g, run) in runs.chunks_exact_mut(np).take(ng).enumerate() {
                        self.read_samples(i0 + g, src.clone(), run, &mut staging)?;
                    }
                    for (s, row) in out[a * m..(a + np) * m].chunks_exact_mut(m).enumerate() {
                        for (g, v) in row[i0..i0 + ng].iter_mut().enumerate() {
                            *v = runs[g * np + s];
                        }
                    }
                }
            }
            return Ok(());
        }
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

    /// Verifies reference image `index`: its checksum, that the padding after it (up to the stride) is zero, then
    /// that every sample is finite (FORMAT.md: samples are finite; a writer with a bug can store NaN under a valid
    /// checksum). A streaming reader reads the image once, in pieces of at most its buffer, and reports the same
    /// errors in the same order.
    ///
    /// # Errors
    /// `Error::Checksum` naming the image; `Error::Invalid` naming the image, pixel and channel of the first
    /// non-finite sample; `Error::Argument` if `index >= M`; for a streaming reader, `Error::Io` or
    /// `Error::Truncated` if reading fails.
    pub fn verify_image(&self, index: usize) -> Result<()> {
        if index >= self.m {
            return Err(Error::argument(&self.path, format!("image {index} of {}", self.m)));
        }
        let start = self.data_offset + index * self.stride;
        let sample_type = self.header.sample_type;
        let (found, padded, bad) = match &self.source {
            Source::Bytes(storage) => {
                let bytes = &storage[start..start + self.image_bytes];
                let padded =
                    storage[start + self.image_bytes..start + self.stride].iter().all(|&b| b == 0);
                (wire::crc(bytes), padded, first_non_finite(sample_type, bytes, 0))
            }
            Source::File { file, buffer } => {
                // Pieces of a multiple of 64 bytes, so samples never straddle two, in a 4-aligned buffer.
                let per = buffer / 64 * 64;
                let mut words = vec![0u32; per.min(self.stride).div_ceil(4)];
                let buf: &mut [u8] = bytemuck::cast_slice_mut(&mut words);
                let mut crc = crc32fast::Hasher::new();
                let mut bad = None;
                for a in (0..self.image_bytes).step_by(per) {
                    let piece = &mut buf[..per.min(self.image_bytes - a)];
                    self.read_at(file, index, piece, (start + a) as u64)?;
                    crc.update(piece);
                    if bad.is_none() {
                        bad = first_non_finite(sample_type, piece, a / sample_type.size());
                    }
                }
                let padding = &mut buf[..self.stride - self.image_bytes];
                self.read_at(file, index, padding, (start + self.image_bytes) as u64)?;
                (crc.finalize(), padding.iter().all(|&b| b == 0), bad)
            }
        };
        let expected = self.checksums[index];
        if found != expected {
            return Err(Error::Checksum {
                file: self.path.clone(),
                part: Part::Image { index },
                expected,
                found,
            });
        }
        if !padded {
            return Err(Error::invalid(
                &self.path,
                Part::Image { index },
                "zero padding up to the image stride",
                "non-zero bytes",
            ));
        }
        if let Some((i, value)) = bad {
            let c = self.channels();
            return Err(Error::invalid(
                &self.path,
                Part::Image { index },
                "finite samples",
                format!("{value} at covered pixel {} channel {}", i / c, i % c),
            ));
        }
        Ok(())
    }

    /// Verifies every reference image (checksum and finiteness, as [`verify_image`](IaiReader::verify_image));
    /// reads the whole payload once. After it succeeds, [`is_verified`](IaiReader::is_verified) is true.
    ///
    /// # Errors
    /// The first error of `verify_image`, naming the image.
    pub fn verify(&self) -> Result<()> {
        (0..self.m).try_for_each(|i| self.verify_image(i))?;
        self.verified.store(true, Ordering::Relaxed);
        Ok(())
    }

    /// Verifies every reference image unless that was done already (by opening with `verify_payload`, an earlier
    /// `verify`, or [`assume_verified`](IaiReader::assume_verified)). Every function of this workspace that consumes
    /// a whole payload (building lightmaps, brute force, resampling) calls it first, so a damaged file is an error
    /// there, never laundered into a valid-looking output.
    ///
    /// # Errors
    /// As [`verify`](IaiReader::verify).
    pub fn verify_once(&self) -> Result<()> {
        if self.is_verified() { Ok(()) } else { self.verify() }
    }

    /// Whether the payload was verified (or declared so with [`assume_verified`](IaiReader::assume_verified)).
    pub fn is_verified(&self) -> bool {
        self.verified.load(Ordering::Relaxed)
    }

    /// Takes the payload as it is: later [`verify_once`](IaiReader::verify_once) calls do nothing. The explicit
    /// opt-out (`relight build --no-verify`) for callers that checked the file another way; damaged samples then
    /// reach the outputs.
    pub fn assume_verified(&self) {
        self.verified.store(true, Ordering::Relaxed);
    }
}

/// The first non-finite sample of `bytes` (whole samples of `sample_type`, 2-aligned for f16 and 4-aligned for
/// f32), as its index plus `first` and its value written out.
fn first_non_finite(
    sample_type: SampleType,
    bytes: &[u8],
    first: usize,
) -> Option<(usize, String)> {
    match sample_type {
        SampleType::F32 => {
            let v: &[f32] = bytemuck::cast_slice(bytes);
            v.iter().position(|x| !x.is_finite()).map(|i| (first + i, v[i].to_string()))
        }
        SampleType::F16 => {
            let v: &[f16] = bytemuck::cast_slice(bytes);
            v.iter().position(|x| !x.is_finite()).map(|i| (first + i, v[i].to_string()))
        }
    }
}

/// What [`parse`] found.
enum Parsed {
    /// The whole structure.
    Complete(Structure),
    /// The bytes given hold only the first part of a file whose structure needs its first `.0` bytes (which the
    /// file has).
    NeedsPrefix(u64),
}

/// The validated structure of an `.iai`.
struct Structure {
    header: IaiHeader,
    m: usize,
    samples: usize,
    data_offset: usize,
    stride: usize,
    image_bytes: usize,
    checksums: Vec<u32>,
}

/// Validates the structure of an `.iai` file of `len` bytes from `bytes`, the whole file or its first part (at
/// least the fixed header, or the whole file if shorter); with too short a part, after checking everything the
/// fixed header and `len` alone decide, asks for the prefix the rest needs.
fn parse(bytes: &[u8], len: u64, file: &Path) -> Result<Parsed> {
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
    if len < lay.data_offset {
        return Err(Error::Truncated {
            file: file.to_path_buf(),
            part: Part::FixedHeader,
            needed: lay.data_offset,
            available: len,
        });
    }
    if (bytes.len() as u64) < lay.data_offset {
        return Ok(Parsed::NeedsPrefix(lay.data_offset));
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
                file: file.to_path_buf(),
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
    crate::registered::check_registered(file, &meta)?;
    let section = |offset: u64, len: u64| offset as usize..(offset + len) as usize;
    wire::check_zero_padding(
        file,
        Part::FixedHeader,
        &bytes[..data_offset],
        &[
            0..FIXED_LEN + lay.meta_len as usize,
            section(lay.mask_offset, lay.mask_len),
            section(lay.directions_offset, lay.directions_len),
            section(lay.checksums_offset, 4 * fx.direction_count),
        ],
    )?;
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
    Ok(Parsed::Complete(Structure {
        header,
        m,
        samples,
        data_offset,
        stride: lay.image_stride as usize,
        image_bytes: lay.image_bytes as usize,
        checksums,
    }))
}

#[cfg(test)]
mod tests;
