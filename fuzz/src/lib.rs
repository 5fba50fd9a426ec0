//! The bodies of the iai-io fuzz targets, and the seeds they start from.
//!
//! Each `fuzz_targets/NAME.rs` is one line that calls the function `NAME` here, so the same body also runs as an
//! ordinary test: `tests/integration/fuzz_replay.rs` includes this file and replays every seed and every saved
//! finding (`testdata/fuzz/NAME/*`) through it.
//! A body panics only when it finds a bug: a reader that panics, accepts what it should reject, or loses data
//! in a round trip.
//!
//! The targets help the fuzzer past what random bytes cannot pass:
//! - `iai_file`, `lmap_file`: the first input byte holds flags; the rest is a file whose header checksum (and
//!   payload checksums) the body recomputes before reading, so mutations reach the semantic checks behind them.
//!   The seeds are valid files.
//! - `*_roundtrip`: the input chooses the parameters and contents of a valid file (through `arbitrary`), which is
//!   written, read back and compared, then damaged at fuzz-chosen bytes and read again.
//! - `light_list`: raw text, or a valid `.lp`/JSON list built from fuzz-chosen entries and parsed back.
//! - `picture`: a format preamble chosen by the first byte, then fuzz bytes, decoded under small allocation limits;
//!   decoded pictures also feed every environment-map layout that fits.

use std::path::{Path, PathBuf};

use arbitrary::{Result as AResult, Unstructured};
use iai_io::import::parse_light_list;
use iai_io::picture::{ExrPrecision, PngBits, PngOptions, decode_picture};
use iai_io::{
    Basis, BlockEncoding, Channels, Codec, DirectionSource, EnvLayout, EnvMap, Error, IaiHeader,
    IaiReader, IaiWriter, Image, Limits, LmapHeader, LmapReader, LmapWriteOptions, LmapWriter,
    Mask, Orientation, PictureOptions, QuantScale, Quantization, ReadOptions, Response,
    SamplePolicy, SampleType, Sparsity, f16, read_picture,
};

/// The targets, by name, as `fuzz_targets/` and `testdata/fuzz/` name them.
pub const TARGETS: [&str; 7] = [
    "iai_file",
    "iai_roundtrip",
    "lmap_file",
    "lmap_roundtrip",
    "light_list",
    "picture",
    "picture_roundtrip",
];

/// Runs target `name` on `data`; `false` if there is no such target.
pub fn run(name: &str, data: &[u8]) -> bool {
    match name {
        "iai_file" => iai_file(data),
        "iai_roundtrip" => iai_roundtrip(data),
        "lmap_file" => lmap_file(data),
        "lmap_roundtrip" => lmap_roundtrip(data),
        "light_list" => light_list(data),
        "picture" => picture(data),
        "picture_roundtrip" => picture_roundtrip(data),
        _ => return false,
    }
    true
}

// ------------------------------------------------------------------------------------------------------------
// Checksum fix-ups: applied to fuzz input, so that mutated fields are judged by the semantic checks.
// ------------------------------------------------------------------------------------------------------------

/// Flag bit: recompute payload checksums (image table of `.iai`, index entries of `.lmap`).
pub const FIX_PAYLOAD_CRC: u8 = 1;
/// Flag bit: recompute the header checksum (after the payload ones, since the tables lie under it).
pub const FIX_HEADER_CRC: u8 = 2;

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(at..at.checked_add(4)?)?.try_into().ok()?))
}

fn u64_at(b: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_le_bytes(b.get(at..at.checked_add(8)?)?.try_into().ok()?))
}

fn put_u32(b: &mut [u8], at: usize, v: u32) {
    b[at..at + 4].copy_from_slice(&v.to_le_bytes());
}

/// The byte offset of `data_offset` in the fixed header of `.iai` files.
pub const IAI_DATA_OFFSET_FIELD: usize = 96;
/// The byte offset of `data_offset` in the fixed header of `.lmap` files.
pub const LMAP_DATA_OFFSET_FIELD: usize = 104;

/// Recomputes the header checksum (bytes 124..128) over `[0, min(data_offset, len))`, the field taken as zero.
pub fn fix_header_crc(bytes: &mut [u8], data_offset_field: usize) {
    let Some(data_offset) = u64_at(bytes, data_offset_field) else { return };
    let end = usize::try_from(data_offset).unwrap_or(usize::MAX).min(bytes.len());
    if end < 128 {
        return;
    }
    put_u32(bytes, 124, 0);
    let crc = crc32fast::hash(&bytes[..end]);
    put_u32(bytes, 124, crc);
}

/// Recomputes the per-image checksum table of an `.iai` file from its (possibly damaged) fields, where they fit.
pub fn fix_iai_image_crcs(bytes: &mut [u8]) {
    let f = |at| u64_at(bytes, at);
    let (Some(p), Some(m), Some(table), Some(data), Some(stride)) =
        (f(48), f(40), f(88), f(96), f(104))
    else {
        return;
    };
    let channels = u64::from(u32_at(bytes, 24).unwrap_or(0));
    let size = if u32_at(bytes, 28) == Some(1) { 2 } else { 4 };
    let Some(image_bytes) = p.checked_mul(channels).and_then(|x| x.checked_mul(size)) else {
        return;
    };
    let len = bytes.len() as u64;
    for i in 0..m {
        let (Some(slot), Some(start)) =
            (table.checked_add(4 * i), stride.checked_mul(i).and_then(|o| o.checked_add(data)))
        else {
            return;
        };
        let Some(end) = start.checked_add(image_bytes) else { return };
        if slot.checked_add(4).is_none_or(|e| e > len) || end > len {
            return;
        }
        let crc = crc32fast::hash(&bytes[start as usize..end as usize]);
        put_u32(bytes, slot as usize, crc);
    }
}

/// Recomputes the checksum of every `.lmap` index entry whose payload lies inside the file.
pub fn fix_lmap_block_crcs(bytes: &mut [u8]) {
    let (Some(m), Some(nb), Some(index)) =
        (u64_at(bytes, 40), u64_at(bytes, 56), u64_at(bytes, 96))
    else {
        return;
    };
    let len = bytes.len() as u64;
    let Some(count) = m.checked_mul(nb) else { return };
    for i in 0..count {
        let Some(at) = i
            .checked_mul(32)
            .and_then(|o| o.checked_add(index))
            .filter(|&at| at <= len.saturating_sub(32))
        else {
            return;
        };
        let at = at as usize;
        let (Some(offset), Some(n)) = (u64_at(bytes, at), u32_at(bytes, at + 8)) else { return };
        if u32_at(bytes, at + 16) == Some(0) {
            continue;
        }
        if let Some(end) = offset.checked_add(u64::from(n)).filter(|&e| e <= len) {
            let crc = crc32fast::hash(&bytes[offset as usize..end as usize]);
            put_u32(bytes, at + 20, crc);
        }
    }
}

/// Splits off the flag byte and applies the checksum fix-ups it asks for.
fn prepare(data: &[u8], fix_payload: fn(&mut [u8]), data_offset_field: usize) -> Option<Vec<u8>> {
    let (&flags, rest) = data.split_first()?;
    let mut bytes = rest.to_vec();
    if flags & FIX_PAYLOAD_CRC != 0 {
        fix_payload(&mut bytes);
    }
    if flags & FIX_HEADER_CRC != 0 {
        fix_header_crc(&mut bytes, data_offset_field);
    }
    Some(bytes)
}

// ------------------------------------------------------------------------------------------------------------
// Scratch files for round trips.
// ------------------------------------------------------------------------------------------------------------

/// A fresh scratch directory, on tmpfs where there is one (fsync is free there), deleted when dropped.
fn scratch() -> tempfile::TempDir {
    let shm = Path::new("/dev/shm");
    let base = if shm.is_dir() { shm.to_path_buf() } else { std::env::temp_dir() };
    tempfile::Builder::new().prefix("iai-io-fuzz.").tempdir_in(base).expect("a scratch directory")
}

/// The names in a directory, sorted.
fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("scratch directory")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Floats equal as values, with all NaNs equal.
fn same(a: f32, b: f32) -> bool {
    a == b || (a.is_nan() && b.is_nan())
}

// ------------------------------------------------------------------------------------------------------------
// .iai
// ------------------------------------------------------------------------------------------------------------

/// Everything an opened `.iai` offers, checked against itself; returns the images as f32.
fn exercise_iai(r: &IaiReader) -> Vec<Vec<f32>> {
    let h = r.header();
    let (m, p, c) = (r.direction_count(), r.covered_pixels(), r.channels());
    assert_eq!(h.direction_count(), m);
    assert_eq!(h.covered_pixels(), p);
    assert_eq!(h.channels.count(), c);
    if let Some(mask) = &h.mask {
        assert_eq!(mask.covered_count(), p);
        assert_eq!(mask.covered_pixels().count(), p);
    }
    if let DirectionSource::Explicit(d) = &h.directions {
        assert_eq!(d.len(), m);
    }
    let images: Vec<Vec<f32>> = (0..m)
        .map(|i| {
            let mut out = vec![0.0; p * c];
            r.read_image_into(i, &mut out).expect("an image in range");
            assert_eq!(r.image(i).len(), p * c);
            out
        })
        .collect();
    // Tiles are the transposed images (the naive oracle), over the whole image and over a ragged sub-range.
    for range in [0..p, p / 3..p - p / 4] {
        let mut tile = vec![0.0; range.len() * c * m];
        r.read_tile_into(range.clone(), &mut tile).expect("a tile in range");
        for (q, px) in range.clone().enumerate() {
            for ch in 0..c {
                for (i, im) in images.iter().enumerate() {
                    assert!(same(tile[(q * c + ch) * m + i], im[px * c + ch]), "tile {range:?}");
                }
            }
        }
    }
    assert!(matches!(r.read_image_into(m, &mut vec![0.0; p * c]), Err(Error::Argument { .. })));
    assert!(matches!(
        r.read_tile_into(p..p + 1, &mut vec![0.0; c * m]),
        Err(Error::Argument { .. })
    ));
    assert!(matches!(r.verify_image(m), Err(Error::Argument { .. })));
    images
}

/// Reads `bytes` as an `.iai` through the structure-only and the full reader and checks that they agree.
/// Returns the images if the file is valid.
fn read_iai(bytes: &[u8]) -> Option<(IaiHeader, Vec<Vec<f32>>)> {
    let lazy = IaiReader::from_bytes_with(bytes, &ReadOptions::structure_only());
    let full = IaiReader::from_bytes(bytes);
    match (&lazy, &full) {
        (Err(a), Err(b)) => {
            assert_eq!(a.to_string(), b.to_string(), "both readers fail alike");
            None
        }
        (Err(a), Ok(_)) => panic!("the full reader accepts what the structure check rejects: {a}"),
        (Ok(r), _) => {
            let images = exercise_iai(r);
            let verified = (0..r.direction_count()).find_map(|i| r.verify_image(i).err());
            match (&verified, &full) {
                (None, Ok(f)) => {
                    assert_eq!(f.header(), r.header());
                    Some((r.header().clone(), images))
                }
                (Some(e), Err(f)) => {
                    assert_eq!(e.to_string(), f.to_string());
                    assert!(matches!(e, Error::Checksum { .. }), "{e}");
                    None
                }
                (v, f) => panic!("verify_image says {v:?}, from_bytes says {:?}", f.as_ref().err()),
            }
        }
    }
}

/// Writes an IAI with `IaiWriter`; `Err` if the writer rejects the input (then nothing is left behind).
fn write_iai(dir: &Path, header: &IaiHeader, images: &[Vec<f32>]) -> Result<Vec<u8>, Error> {
    let path = dir.join("x.iai");
    let before = entries(dir);
    let result = (|| {
        let mut w = IaiWriter::create(&path, header)?;
        for im in images {
            w.write_image(im)?;
        }
        w.finish()
    })();
    match result {
        Ok(()) => Ok(std::fs::read(&path).expect("the written file")),
        Err(e) => {
            assert!(matches!(e, Error::Argument { .. } | Error::BadSample { .. }), "{e}");
            assert_eq!(entries(dir), before, "a failed write leaves the directory as it was");
            Err(e)
        }
    }
}

/// Fuzz target `iai_file`: a flag byte, then an `.iai` file (checksums optionally recomputed).
///
/// Checks: no panic; the structure-only and the full reader agree (the full one fails exactly when an image
/// checksum fails); every image, tile and argument check of an opened file; a valid file re-written through
/// `IaiWriter` reads back to the same header and samples.
pub fn iai_file(data: &[u8]) {
    let Some(bytes) = prepare(data, fix_iai_image_crcs, IAI_DATA_OFFSET_FIELD) else { return };
    let Some((header, images)) = read_iai(&bytes) else { return };
    if images.iter().flatten().any(|v| !v.is_finite()) {
        return; // The format says samples are finite; the reader does not check, the writer refuses.
    }
    let dir = scratch();
    let again = write_iai(dir.path(), &header, &images).expect("a valid file re-writes");
    let (h2, im2) = read_iai(&again).expect("the re-written file reads");
    assert_eq!(h2, header);
    assert_eq!(im2, images);
}

fn arb_channels(u: &mut Unstructured<'_>) -> AResult<Channels> {
    Ok(if u.arbitrary()? { Channels::Rgb } else { Channels::Mono })
}

fn arb_mask(u: &mut Unstructured<'_>, w: u32, h: u32) -> AResult<Option<Mask>> {
    if !u.arbitrary::<bool>()? {
        return Ok(None);
    }
    let bits: Vec<bool> = (0..w * h).map(|_| u.arbitrary()).collect::<AResult<_>>()?;
    Ok(Some(Mask::from_bools(w, h, &bits)))
}

fn arb_metadata(u: &mut Unstructured<'_>) -> AResult<iai_io::Metadata> {
    let mut m = iai_io::Metadata::new();
    for _ in 0..u.int_in_range(0..=3)? {
        m.insert(u.arbitrary()?, u.arbitrary()?);
    }
    Ok(m)
}

/// A sample: mostly ordinary values, sometimes extreme or non-finite ones.
fn arb_sample(u: &mut Unstructured<'_>) -> AResult<f32> {
    Ok(match u.int_in_range(0..=15u8)? {
        0 => 0.0,
        1 => u.arbitrary()?, // any bit pattern, NaN and infinities included
        2 => *u.choose(&[f32::MAX, -f32::MAX, f32::MIN_POSITIVE, 65504.0, 65520.0, 1e-45, -0.0])?,
        _ => f32::from(u.int_in_range(-1000i16..=1000)?) / 64.0,
    })
}

fn arb_unit(u: &mut Unstructured<'_>) -> AResult<[f32; 3]> {
    let d: [f32; 3] = [u.arbitrary()?, u.arbitrary()?, u.arbitrary()?];
    let n = d.iter().map(|&c| f64::from(c) * f64::from(c)).sum::<f64>().sqrt();
    Ok(if n.is_finite() && n > 0.0 {
        d.map(|c| (f64::from(c) / n) as f32)
    } else {
        [0.0, 0.0, 1.0]
    })
}

fn arb_iai(u: &mut Unstructured<'_>) -> AResult<(IaiHeader, Vec<Vec<f32>>)> {
    let (w, h) = (u.int_in_range(1..=8)?, u.int_in_range(1..=8)?);
    let channels = arb_channels(u)?;
    let sample_type = if u.arbitrary()? { SampleType::F16 } else { SampleType::F32 };
    let directions = match u.int_in_range(0..=2u8)? {
        0 => DirectionSource::Isocube { n: u.int_in_range(1..=2)? },
        1 => DirectionSource::Cubemap { n: u.int_in_range(1..=2)? },
        _ => DirectionSource::Explicit(
            (0..u.int_in_range(1..=9)?).map(|_| arb_unit(u)).collect::<AResult<_>>()?,
        ),
    };
    let mut header = IaiHeader::new(w, h, channels, sample_type, directions);
    header.mask = arb_mask(u, w, h)?;
    header.metadata = arb_metadata(u)?;
    let m = header.direction_count();
    let n = header.samples_per_image();
    let images = (0..m).map(|_| (0..n).map(|_| arb_sample(u)).collect()).collect::<AResult<_>>()?;
    Ok((header, images))
}

/// Fuzz target `iai_roundtrip`: a valid IAI from fuzz-chosen parameters, written, read back, then damaged.
///
/// Checks: the writer rejects exactly the non-finite (and, for f16, out-of-range) samples and then leaves the
/// directory as it was; otherwise the file reads back to the same header and samples (f16: rounded to nearest),
/// through memory, `open` and the memory map; any change to one byte of an image's payload (checksums not
/// recomputed) is caught as that image's checksum error, any change before the payload as an error, and a
/// change in padding alters no sample.
pub fn iai_roundtrip(data: &[u8]) {
    let mut u = Unstructured::new(data);
    let Ok((header, images)) = arb_iai(&mut u) else { return };
    let dir = scratch();
    let bad = images
        .iter()
        .flatten()
        .any(|&v| !v.is_finite() || (header.sample_type == SampleType::F16 && v.abs() > 65504.0));
    let bytes = match write_iai(dir.path(), &header, &images) {
        Ok(bytes) => bytes,
        Err(e) => {
            assert!(bad || header.covered_pixels() == 0, "the writer rejected valid input: {e}");
            return;
        }
    };
    assert!(!bad, "the writer accepted a bad sample");
    let stored: Vec<Vec<f32>> = match header.sample_type {
        SampleType::F32 => images.clone(),
        SampleType::F16 => images
            .iter()
            .map(|im| im.iter().map(|&v| f16::from_f32(v).to_f32()).collect())
            .collect(),
    };
    let (h2, im2) = read_iai(&bytes).expect("a written file reads");
    assert_eq!(h2, header);
    assert_eq!(im2, stored);
    let path = dir.path().join("x.iai");
    let opened = IaiReader::open(&path).expect("open");
    // SAFETY: the file is private to this call and not modified while mapped.
    let mapped = unsafe { IaiReader::open_mmap(&path) }.expect("open_mmap");
    mapped.verify().expect("verify");
    assert_eq!(exercise_iai(&opened), stored);
    assert_eq!(exercise_iai(&mapped), stored);

    // Damage: one byte changed, checksums left alone.
    let Ok(at) = u.choose_index(bytes.len()) else { return };
    let Ok(xor) = u.int_in_range(1..=255u8) else { return };
    let mut damaged = bytes.clone();
    damaged[at] ^= xor;
    let data_offset = u64_at(&bytes, IAI_DATA_OFFSET_FIELD).unwrap_or(0) as usize;
    let stride = u64_at(&bytes, 104).unwrap_or(1).max(1) as usize;
    let image_bytes = header.samples_per_image() * header.sample_type.size();
    let result = IaiReader::from_bytes(&damaged);
    if at < data_offset {
        assert!(result.is_err(), "a changed header byte {at} went unnoticed");
    } else if (at - data_offset) % stride < image_bytes {
        let index = (at - data_offset) / stride;
        match result {
            Err(Error::Checksum { part: iai_io::Part::Image { index: i }, .. }) => {
                assert_eq!(i, index)
            }
            other => panic!("a changed byte of image {index} gave {other:?}"),
        }
    } else {
        let r = result.expect("changed padding is harmless");
        assert_eq!(exercise_iai(&r), stored, "padding changed a sample");
    }
}

// ------------------------------------------------------------------------------------------------------------
// .lmap
// ------------------------------------------------------------------------------------------------------------

/// Every block view of an opened `.lmap`: decoded, accumulated, verified. Returns the decoded lightmaps and
/// whether every block verified.
fn exercise_lmap(r: &LmapReader) -> (Vec<Vec<f32>>, bool) {
    let (m, nb, c, p) = (r.lightmap_count(), r.block_count(), r.channels(), r.covered_pixels());
    assert_eq!(r.coefficients().len(), m);
    assert_eq!(r.entries().len(), m * nb);
    assert_eq!(r.header().lightmap_count(), m);
    assert_eq!(r.header().block_count(), nb);
    let mut all_ok = true;
    let mut maps = Vec::with_capacity(m);
    for k in 0..m {
        let mut map = vec![0.0; p * c];
        let mut lightmap_ok = true;
        for b in 0..nb {
            let range = r.block_range(b);
            let view = r.block(k, b);
            assert_eq!(view.pixels(), range.len());
            assert_eq!(view.channels(), c);
            assert!(view.stored_pixels() <= view.pixels());
            let dense = view.to_dense();
            let mut acc = vec![0.0; dense.len()];
            view.accumulate_into([1.0; 3], &mut acc);
            let verified = r.verify_block(k, b);
            if verified.is_ok() {
                // With valid indices, accumulating with weight 1 into zeros is decoding.
                for (i, (&a, &d)) in acc.iter().zip(&dense).enumerate() {
                    assert!(
                        same(a, d),
                        "lightmap {k} block {b} value {i}: accumulated {a}, decoded {d}"
                    );
                }
            } else {
                lightmap_ok = false;
            }
            map[range.start * c..range.end * c].copy_from_slice(&dense);
        }
        assert_eq!(r.verify_lightmap(k).is_ok(), lightmap_ok);
        let mut out = vec![0.0; p * c];
        r.read_lightmap_into(k, &mut out).expect("a lightmap in range");
        assert!(out.iter().zip(&map).all(|(&a, &b)| same(a, b)), "read_lightmap_into of {k}");
        all_ok &= lightmap_ok;
        maps.push(map);
    }
    assert!(matches!(r.read_lightmap_into(m, &mut vec![0.0; p * c]), Err(Error::Argument { .. })));
    assert!(matches!(r.verify_block(m, 0), Err(Error::Argument { .. })));
    assert!(matches!(r.verify_block(0, nb), Err(Error::Argument { .. })));
    (maps, all_ok)
}

/// Reads `bytes` as an `.lmap` through the structure-only and the full reader and checks that they agree.
fn read_lmap(bytes: &[u8]) -> Option<(LmapHeader, Vec<Vec<f32>>)> {
    let lazy = LmapReader::from_bytes_with(bytes, &ReadOptions::structure_only());
    let full = LmapReader::from_bytes(bytes);
    match (&lazy, &full) {
        (Err(a), Err(b)) => {
            assert_eq!(a.to_string(), b.to_string(), "both readers fail alike");
            None
        }
        (Err(a), Ok(_)) => panic!("the full reader accepts what the structure check rejects: {a}"),
        (Ok(r), _) => {
            let (maps, all_ok) = exercise_lmap(r);
            assert_eq!(
                all_ok,
                full.is_ok(),
                "verify_block and from_bytes disagree: {:?}",
                full.err()
            );
            all_ok.then(|| (r.header().clone(), maps))
        }
    }
}

/// Writes lightmaps `maps[k][p · c + ch]`, block by block or tile by tile. `Err` is the writer's error; the
/// directory is then as it was.
fn write_lmap(
    dir: &Path,
    header: &LmapHeader,
    options: &LmapWriteOptions,
    maps: &[Vec<f32>],
    by_tile: bool,
) -> Result<(Vec<u8>, iai_io::LmapSummary), Error> {
    let path = dir.join(if by_tile { "t.lmap" } else { "b.lmap" });
    let before = entries(dir);
    let c = header.channels.count();
    let m = header.lightmap_count();
    let result = (|| {
        let mut w = LmapWriter::create(&path, header, options)?;
        for b in 0..header.block_count() {
            let r = header.block_range(b);
            if by_tile {
                let mut tile = vec![0.0; r.len() * c * m];
                for (k, map) in maps.iter().enumerate() {
                    for (s, &v) in map[r.start * c..r.end * c].iter().enumerate() {
                        tile[s * m + k] = v;
                    }
                }
                w.write_tile(b, &tile)?;
            } else {
                for (k, map) in maps.iter().enumerate() {
                    w.write_block(k, b, &map[r.start * c..r.end * c])?;
                }
            }
        }
        w.finish()
    })();
    match result {
        Ok(summary) => Ok((std::fs::read(&path).expect("the written file"), summary)),
        Err(e) => {
            assert_eq!(entries(dir), before, "a failed write leaves the directory as it was");
            Err(e)
        }
    }
}

/// Fuzz target `lmap_file`: a flag byte, then an `.lmap` file (checksums optionally recomputed).
///
/// Checks: no panic, including every block view of a structurally valid file whose payload is not verified
/// (`decode_into`, `accumulate_into`); the full reader fails exactly when some block fails `verify_block`;
/// accumulation equals decoding for verified blocks; a valid file re-written losslessly reads back equal.
pub fn lmap_file(data: &[u8]) {
    let Some(bytes) = prepare(data, fix_lmap_block_crcs, LMAP_DATA_OFFSET_FIELD) else { return };
    let Some((header, maps)) = read_lmap(&bytes) else { return };
    if maps.iter().flatten().any(|v| !v.is_finite()) {
        return; // The writer refuses non-finite values; the reader does not check payload values.
    }
    let dir = scratch();
    let (again, _) = write_lmap(dir.path(), &header, &LmapWriteOptions::default(), &maps, false)
        .expect("a valid file re-writes");
    let (h2, m2) = read_lmap(&again).expect("the re-written file reads");
    assert_eq!(h2, header);
    assert!(m2.iter().flatten().zip(maps.iter().flatten()).all(|(a, b)| a == b));
}

fn arb_lmap(u: &mut Unstructured<'_>) -> AResult<(LmapHeader, LmapWriteOptions, Vec<Vec<f32>>)> {
    let basis = match u.int_in_range(0..=2u8)? {
        0 => Basis::IsoHaar { n: *u.choose(&[1, 2])? },
        1 => Basis::CubeHaar { n: *u.choose(&[1, 2])? },
        _ => Basis::Sh { order: u.int_in_range(0..=3)? },
    };
    let m = basis.coefficient_count().unwrap_or(1) as usize;
    let (w, h) = (u.int_in_range(1..=24)?, u.int_in_range(1..=12)?);
    let block_pixels = match u.int_in_range(0..=3u8)? {
        0 => *u.choose(&[1, 2, 3, 64, 255, 256, 257, 288])?,
        _ => u.int_in_range(1..=300)?,
    };
    let angles: Vec<f32> =
        (0..m).map(|_| Ok(f32::from(u.arbitrary::<u16>()?) / 1000.0)).collect::<AResult<_>>()?;
    let mut header = LmapHeader::new(basis, w, h, arb_channels(u)?, block_pixels, angles);
    header.mask = arb_mask(u, w, h)?;
    header.metadata = arb_metadata(u)?;
    let n = header.covered_pixels() * header.channels.count();
    let density = u.int_in_range(0..=4u8)?;
    let maps: Vec<Vec<f32>> = (0..m)
        .map(|_| {
            (0..n)
                .map(|_| if u.int_in_range(0..=4u8)? < density { arb_sample(u) } else { Ok(0.0) })
                .collect()
        })
        .collect::<AResult<_>>()?;
    let codec = match u.int_in_range(0..=2u8)? {
        0 => Codec::F32,
        1 => Codec::F16,
        _ => {
            let bits = u.int_in_range(6..=8)?;
            let scale = if u.arbitrary()? {
                QuantScale::PerBlock
            } else {
                // The caller's max |value| per lightmap, sometimes too small (values beyond it are clamped).
                let shrink = *u.choose(&[1.0f32, 1.0, 0.5, 0.0])?;
                QuantScale::PerLightmap(
                    maps.iter()
                        .map(|m| m.iter().fold(0f32, |a, v| a.max(v.abs())) * shrink)
                        .collect(),
                )
            };
            Codec::Quantized(Quantization { bits, scale, seed: u.arbitrary()? })
        }
    };
    let sparsity = *u.choose(&[Sparsity::Dense, Sparsity::Sparse, Sparsity::Auto])?;
    let zero_threshold = *u.choose(&[0.0f32, 0.0, 0.01, 1.0])?;
    Ok((header, LmapWriteOptions { codec, sparsity, zero_threshold }, maps))
}

/// Fuzz target `lmap_roundtrip`: valid lightmaps from fuzz-chosen parameters (basis, size, mask, block size,
/// codec, sparsity, threshold, quantization), written block by block and tile by tile, read back.
///
/// Checks: both write paths give identical bytes; the writer rejects exactly non-finite values (f16: beyond
/// ±65504) and leaves the directory as it was; the file reads back through every reader; every decoded value is
/// within the error the writer recorded for its lightmap (exact for lossless codecs, f16 rounding for f16, at
/// most one quantization step for in-range quantized values); the records' nnz and zero flags match the data;
/// a changed payload byte is caught by its block's checksum.
pub fn lmap_roundtrip(data: &[u8]) {
    let mut u = Unstructured::new(data);
    let Ok((header, options, maps)) = arb_lmap(&mut u) else { return };
    let dir = scratch();
    let values = || maps.iter().flatten();
    let bad = values().any(|&v| !v.is_finite())
        || (options.codec == Codec::F16
            && values().any(|&v| v.abs() > 65504.0 && v.abs() > options.zero_threshold));
    let written = write_lmap(dir.path(), &header, &options, &maps, false);
    let tiled = write_lmap(dir.path(), &header, &options, &maps, true);
    let (bytes, summary) = match (written, tiled) {
        (Ok((a, s)), Ok((b, t))) => {
            assert!(a == b, "write_block and write_tile wrote different files");
            assert_eq!(s, t);
            (a, s)
        }
        (Err(a), Err(b)) => {
            if header.covered_pixels() == 0 {
                assert!(matches!(a, Error::Argument { .. }), "{a}");
                return;
            }
            assert!(bad, "the writer rejected valid values: {a}");
            assert!(matches!(a, Error::BadSample { .. }), "{a}");
            assert_eq!(a.to_string().replace("b.lmap", "t.lmap"), b.to_string());
            return;
        }
        (a, b) => panic!("write paths disagree: {:?} / {:?}", a.err(), b.err()),
    };
    assert!(!bad, "the writer accepted a bad value");
    let (h2, got) = read_lmap(&bytes).expect("a written file reads");
    assert_eq!(h2, header);
    let r = LmapReader::from_bytes(&bytes).expect("from_bytes");
    let path = dir.path().join("b.lmap");
    let opened = LmapReader::open(&path).expect("open");
    // SAFETY: the file is private to this call and not modified while mapped.
    let mapped = unsafe { LmapReader::open_mmap(&path) }.expect("open_mmap");
    mapped.verify().expect("verify");
    assert_eq!(exercise_lmap(&opened).0, got);
    assert_eq!(exercise_lmap(&mapped).0, got);
    assert_eq!(summary.file_bytes, bytes.len() as u64);
    assert_eq!(
        summary.blocks_by_encoding.iter().sum::<u64>(),
        (r.lightmap_count() * r.block_count()) as u64
    );
    let c = header.channels.count();
    let t = options.zero_threshold;
    for (k, (input, stored)) in maps.iter().zip(&got).enumerate() {
        let rec = r.coefficient(k);
        let mut max_err = 0f32;
        for (&v, &s) in input.iter().zip(stored) {
            let exact = if v.abs() <= t { 0.0 } else { v };
            match &options.codec {
                Codec::F32 => assert_eq!(s, exact, "lightmap {k}"),
                Codec::F16 => assert_eq!(s, f16::from_f32(exact).to_f32(), "lightmap {k}"),
                Codec::Quantized(_) => {}
            }
            max_err = max_err.max((s - v).abs());
        }
        assert!(
            max_err <= rec.max_abs_error,
            "lightmap {k}: measured error {max_err} above the recorded {}",
            rec.max_abs_error
        );
        let nnz = stored.chunks_exact(c).filter(|px| px.iter().any(|&v| v != 0.0)).count();
        assert_eq!(rec.nnz, nnz as u64, "lightmap {k} nnz");
        assert_eq!(rec.is_zero(), nnz == 0, "lightmap {k} zero flag");
        for b in 0..r.block_count() {
            let e = r.entry(k, b);
            if e.encoding() == BlockEncoding::QuantizedI8 {
                let range = r.block_range(b);
                for (&v, &s) in input[range.start * c..range.end * c]
                    .iter()
                    .zip(&stored[range.start * c..range.end * c])
                {
                    let bits = match &options.codec {
                        Codec::Quantized(q) => q.bits,
                        _ => 8,
                    };
                    let qmax = ((1 << (bits - 1)) - 1) as f32 * e.scale;
                    if v.abs() <= qmax && v.abs() > t {
                        assert!(
                            (s - v).abs() <= e.scale * 1.0001,
                            "quantized {v} as {s}, step {}",
                            e.scale
                        );
                    }
                }
            }
        }
    }
    // A changed byte inside some block's payload is caught by that block's checksum.
    let payloads: Vec<(usize, usize, u64, u32)> = (0..r.lightmap_count())
        .flat_map(|k| (0..r.block_count()).map(move |b| (k, b)))
        .filter_map(|(k, b)| {
            let e = r.entry(k, b);
            (e.len > 0).then_some((k, b, e.offset, e.len))
        })
        .collect();
    if let (Ok(i), Ok(xor)) = (u.choose_index(payloads.len()), u.int_in_range(1..=255u8)) {
        let (k, b, offset, len) = payloads[i];
        let Ok(j) = u.choose_index(len as usize) else { return };
        let mut damaged = bytes.clone();
        damaged[offset as usize + j] ^= xor;
        match LmapReader::from_bytes(&damaged) {
            Err(Error::Checksum { part: iai_io::Part::Block { lightmap, block }, .. }) => {
                assert_eq!((lightmap, block), (k, b));
            }
            other => panic!("a changed byte of lightmap {k} block {b} gave {other:?}"),
        }
    }
}

// ------------------------------------------------------------------------------------------------------------
// Light lists
// ------------------------------------------------------------------------------------------------------------

/// A JSON string literal.
fn json_string(s: &str) -> String {
    let mut out = String::from("\"");
    for ch in s.chars() {
        match ch {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn arb_direction(u: &mut Unstructured<'_>) -> AResult<[f64; 3]> {
    let mut d = [0f64; 3];
    for c in &mut d {
        *c = match u.int_in_range(0..=3u8)? {
            0 => f64::from(u.int_in_range(-1000i32..=1000)?) / 1000.0,
            1 => *u.choose(&[0.0, -0.0, 1e-300, -1e300, 5e-324, 0.1, 1.0 / 3.0])?,
            _ => {
                let x: f64 = u.arbitrary()?;
                if x.is_finite() && x.abs() < 1e150 { x } else { 0.5 }
            }
        };
    }
    if d.iter().all(|&c| c == 0.0) {
        d[2] = 1.0;
    }
    Ok(d)
}

/// Fuzz target `light_list`: flag byte 0 (even) parses the rest as text; odd builds a valid `.lp` or JSON list
/// from fuzz-chosen entries and parses it back.
///
/// Checks: no panic; a parsed list is non-empty with finite non-zero directions; built lists parse back to the
/// same file names and directions (`.lp` exactly, JSON to 1 ulp).
pub fn light_list(data: &[u8]) {
    let Some((&flags, rest)) = data.split_first() else { return };
    let file = Path::new("fuzz.lp");
    if flags & 1 == 0 {
        let text = String::from_utf8_lossy(rest);
        if let Ok(list) = parse_light_list(file, &text) {
            assert!(!list.is_empty());
            for e in &list {
                let d = e.direction;
                assert!(d.iter().all(|c| c.is_finite()) && d.iter().any(|&c| c != 0.0), "{d:?}");
            }
        }
        return;
    }
    let mut u = Unstructured::new(rest);
    let Ok(count) = u.int_in_range(1..=12usize) else { return };
    let mut lights = Vec::new();
    for _ in 0..count {
        let Ok(words) = u.int_in_range(1..=3u8) else { return };
        let mut name = Vec::new();
        for _ in 0..words {
            let Ok(word) = u.arbitrary::<String>() else { return };
            let word: String = word.chars().filter(|c| !c.is_whitespace()).collect();
            name.push(if word.is_empty() { "img.exr".to_string() } else { word });
        }
        let Ok(direction) = arb_direction(&mut u) else { return };
        lights.push((name.join(" "), direction));
    }
    let json = flags & 2 != 0;
    let text = if json {
        let items: Vec<String> = lights
            .iter()
            .map(|(f, d)| {
                format!(
                    "{{\"file\": {}, \"direction\": [{:?}, {:?}, {:?}]}}",
                    json_string(f),
                    d[0],
                    d[1],
                    d[2]
                )
            })
            .collect();
        let list = format!("[{}]", items.join(",\n "));
        if flags & 4 != 0 { format!("{{\"lights\": {list}}}") } else { list }
    } else {
        let mut t = format!("{}\n", lights.len());
        for (f, d) in &lights {
            t.push_str(&format!("{f} {:?} {:?} {:?}\n", d[0], d[1], d[2]));
        }
        t
    };
    let parsed = parse_light_list(file, &text).unwrap_or_else(|e| panic!("{e}\n{text}"));
    assert_eq!(parsed.len(), lights.len());
    for (p, (f, d)) in parsed.iter().zip(&lights) {
        assert_eq!(p.file, PathBuf::from(f), "{text}");
        for (a, b) in p.direction.iter().zip(d) {
            if json {
                // serde_json parses floats to within a few ulps unless its `float_roundtrip` feature is on
                // (measured as bit distance, so that subnormals count in ulps too).
                let ulps = (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs();
                assert!(a.signum() == b.signum() && ulps <= 8, "{a:e} vs {b:e}: {ulps} ulps");
            } else {
                assert_eq!(a, b, "{text}");
            }
        }
    }
}

// ------------------------------------------------------------------------------------------------------------
// Pictures and environment maps
// ------------------------------------------------------------------------------------------------------------

/// The decode limit of the picture targets: 16 MiB. Decoders must refuse to allocate beyond it, whatever the
/// file claims (the fuzz run's `-malloc_limit_mb` catches one that does not).
pub const PICTURE_LIMIT: u64 = 16 << 20;

/// Directions that stress every layout: axes, poles, seams, cube edges and corners, tiny and huge lengths.
fn probe_directions() -> Vec<[f64; 3]> {
    let mut dirs = vec![
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
        [-1.0, -0.0, 0.0],
        [-1.0, 1e-300, 0.0],
        [-1.0, -1e-300, 0.0],
        [1e-17, 0.0, 1.0],
        [0.0, 1e-17, -1.0],
        [1.0, 1.0, 0.0],
        [1.0, 1.0, 1.0],
        [-1.0, 1.0, -1.0],
        [1.0, 0.0, 1.0],
        [0.0, 0.0, 0.0],
        [f64::NAN, 0.0, 1.0],
        [f64::INFINITY, 0.0, 0.0],
        [1e-300, 2e-300, -1e-300],
        [1e300, -1e300, 3e299],
        [5e-324, 0.0, 0.0],
        [0.3, -0.4, 0.866],
    ];
    for i in 0..32 {
        let t = f64::from(i) * 0.7;
        dirs.push([t.cos() * (t * 0.3).sin(), t.sin() * (t * 0.3).sin(), (t * 0.3).cos()]);
    }
    dirs
}

/// Builds every environment map the picture's size allows and checks that lookups stay within the pixels'
/// range: bilinear interpolation is a convex combination, so every channel lies in [0, max sample].
fn check_envmaps(image: &Image) {
    if u64::from(image.width()) * u64::from(image.height()) > 1 << 16 {
        return;
    }
    let max = image.pixels().iter().fold(0f32, |a, &v| a.max(v));
    for layout in [
        EnvLayout::LatLong,
        EnvLayout::AngularProbe,
        EnvLayout::VerticalCross,
        EnvLayout::HorizontalCross,
    ] {
        let map = match EnvMap::from_image(image.clone(), layout, Orientation::rotation_z(0.3)) {
            Ok(m) => m,
            Err(e) => {
                assert!(matches!(e, Error::Unsupported { .. }), "{e}");
                continue;
            }
        };
        for d in probe_directions() {
            let rgb = map.radiance(d);
            for v in rgb {
                assert!(
                    v.is_finite() && v >= 0.0 && v <= max * (1.0 + 1e-6),
                    "{layout:?} {d:?}: {rgb:?} (max {max})"
                );
            }
        }
        for y in 0..map.height() {
            for x in 0..map.width() {
                if let Some(d) = map.pixel_direction(x, y) {
                    let n = d.iter().map(|c| c * c).sum::<f64>().sqrt();
                    assert!((n - 1.0).abs() < 1e-9, "{layout:?} pixel ({x}, {y}): {d:?}");
                }
            }
        }
    }
}

/// Format preambles the `picture` target puts before the fuzz bytes (index = flag byte % 8).
const PREAMBLES: [&[u8]; 8] = [
    b"",
    b"PF\n",
    b"Pf\n",
    b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n",
    b"\x76\x2f\x31\x01",
    b"\x89PNG\r\n\x1a\n",
    b"PF\n3 2\n-1.0\n",
    b"#?RGBE\n\n-Y 2 +X 4\n",
];

/// Fuzz target `picture`: a flag byte (preamble, bad-sample policies, PNG response), then picture bytes.
///
/// Checks: no panic, no allocation beyond the limit (with `-malloc_limit_mb`); decoders never report a caller
/// error (`Error::Argument`); a decoded picture is non-empty, its length matches, and every sample is finite and
/// non-negative under either policy; every environment-map layout that fits gives finite lookups within the
/// pixels' range.
pub fn picture(data: &[u8]) {
    let Some((&flags, rest)) = data.split_first() else { return };
    let mut bytes = PREAMBLES[usize::from(flags % 8)].to_vec();
    bytes.extend_from_slice(rest);
    let policy = |bit| if flags & bit != 0 { SamplePolicy::Clamp } else { SamplePolicy::Reject };
    let options = PictureOptions {
        response: if flags & 0x40 != 0 { Response::Linear } else { Response::Srgb },
        non_finite: policy(0x10),
        negative: policy(0x20),
        limits: Limits { max_alloc: PICTURE_LIMIT },
        ..PictureOptions::default()
    };
    match decode_picture(Path::new("fuzz"), &bytes, &options) {
        Ok(pic) => {
            let im = &pic.image;
            assert!(im.width() >= 1 && im.height() >= 1);
            assert!(matches!(im.channels(), 1 | 3 | 4));
            assert_eq!(
                im.pixels().len(),
                im.width() as usize * im.height() as usize * im.channels()
            );
            assert!(
                im.pixels().iter().all(|v| v.is_finite() && *v >= 0.0),
                "a bad sample got through"
            );
            check_envmaps(im);
        }
        Err(e) => assert!(!matches!(e, Error::Argument { .. }), "a decoder blamed the caller: {e}"),
    }
}

fn arb_image(u: &mut Unstructured<'_>) -> AResult<Image> {
    let (w, h) = match u.int_in_range(0..=3u8)? {
        // Shapes of every environment-map layout.
        0 => *u.choose(&[(8, 4), (6, 6), (6, 8), (8, 6), (2, 1), (1, 1), (3, 4), (4, 3)])?,
        _ => (u.int_in_range(1..=17)?, u.int_in_range(1..=9)?),
    };
    let channels = *u.choose(&[1usize, 3, 4])?;
    let range = *u.choose(&[1.0f32, 100.0, 60000.0, 1e30])?;
    let data = (0..w * h * channels as u32)
        .map(|_| Ok(f32::from(u.arbitrary::<u16>()?) / 65535.0 * range))
        .collect::<AResult<_>>()?;
    Ok(Image::from_pixels(w, h, channels, data).expect("a valid image"))
}

/// Fuzz target `picture_roundtrip`: a non-negative finite picture written as PFM, EXR (f32, f16), Radiance HDR or
/// PNG (8, 16 bits; linear, sRGB), then read back.
///
/// Checks: PFM and f32 EXR are exact; f16 EXR rounds to nearest (values beyond the f16 range are not written);
/// HDR keeps each pixel to RGBE's precision, 2⁻⁸ of its largest channel; PNG keeps clamped values to half a
/// quantization step in the stored (encoded) domain; channel counts follow each format's rules; every
/// environment-map layout that fits gives finite lookups within range.
pub fn picture_roundtrip(data: &[u8]) {
    let mut u = Unstructured::new(data);
    let Ok(image) = arb_image(&mut u) else { return };
    let Ok(format) = u.int_in_range(0..=6u8) else { return };
    let Ok(linear) = u.arbitrary::<bool>() else { return };
    let transfer = if linear { Response::Linear } else { Response::Srgb };
    let dir = scratch();
    let path = dir.path().join("x");
    let c = image.channels();
    let max = image.pixels().iter().fold(0f32, |a, &v| a.max(v));
    let result = match format {
        0 => image.write_pfm(&path),
        1 => image.write_exr(&path, ExrPrecision::F32),
        2 if max <= 65504.0 => image.write_exr(&path, ExrPrecision::F16),
        3 if max < 1e38 => image.write_hdr(&path),
        4 | 5 => image.write_png(
            &path,
            &PngOptions {
                bits: if format == 4 { PngBits::Eight } else { PngBits::Sixteen },
                exposure_ev: 0.0,
                transfer,
            },
        ),
        _ => return,
    };
    result.expect("a picture writes");
    let read =
        read_picture(&path, &PictureOptions::default()).expect("a written picture reads").image;
    assert_eq!((read.width(), read.height()), (image.width(), image.height()));
    let want_c = match format {
        0 if c == 1 => 1,
        0 | 3 => 3,
        _ => c,
    };
    assert_eq!(read.channels(), want_c, "format {format}");
    // PNG samples read back linearly are the stored codes over Q.
    let codes = (format >= 4).then(|| {
        let bytes = std::fs::read(&path).expect("written");
        let linear = PictureOptions { response: Response::Linear, ..PictureOptions::default() };
        decode_picture(&path, &bytes, &linear).expect("reads").image
    });
    let q = if format == 4 { 255.0 } else { 65535.0 };
    for y in 0..image.height() {
        for x in 0..image.width() {
            let (a, b) = (image.pixel(x, y), read.pixel(x, y));
            let peak = a[..c.min(3)].iter().fold(0f32, |m, &v| m.max(v));
            for (ch, &got) in b.iter().enumerate() {
                let want = if c == 1 { a[0] } else { a[ch] };
                match format {
                    0 | 1 => assert_eq!(got, want, "pixel ({x}, {y}) channel {ch}"),
                    2 => assert_eq!(got, f16::from_f32(want).to_f32()),
                    3 => {
                        assert!((got - want).abs() <= peak / 128.0 + 1e-30, "hdr {want} read {got}")
                    }
                    _ => {
                        assert!((0.0..=1.0).contains(&got), "png {got}");
                        let v = want.clamp(0.0, 1.0);
                        let encoded = if ch == 3 || linear { v } else { srgb_encode(v) };
                        let code = codes.as_ref().expect("a png").pixel(x, y)[ch];
                        assert!(
                            (code - encoded).abs() <= 0.5 / q + 1e-6,
                            "png {want} stored as {code}, expected {encoded}"
                        );
                    }
                }
            }
        }
    }
    check_envmaps(&read);
}

/// The sRGB transfer function (IEC 61966-2-1) of a linear value in [0, 1].
fn srgb_encode(v: f32) -> f32 {
    if v <= 0.003_130_8 { v * 12.92 } else { 1.055 * v.powf(1.0 / 2.4) - 0.055 }
}

// ------------------------------------------------------------------------------------------------------------
// Seeds
// ------------------------------------------------------------------------------------------------------------

/// Writes a picture to a path.
type Writer<'a> = dyn Fn(&Path) -> iai_io::Result<()> + 'a;

/// A deterministic byte stream (SplitMix64), for seeds.
fn pseudo_bytes(seed: u64, n: usize) -> Vec<u8> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            (z ^ (z >> 31)) as u8
        })
        .collect()
}

/// The seed inputs of target `name`: valid files behind their flag byte, or byte strings that drive the
/// `arbitrary` targets to varied parameters. Deterministic.
pub fn seeds(name: &str) -> Vec<Vec<u8>> {
    let flagged = |flags: u8, bytes: Vec<u8>| {
        let mut v = vec![flags];
        v.extend(bytes);
        v
    };
    let dir = scratch();
    match name {
        "iai_file" => (0..24)
            .filter_map(|s| {
                let data = pseudo_bytes(s, 600);
                let mut u = Unstructured::new(&data);
                let (header, images) = arb_iai(&mut u).ok()?;
                let images = images
                    .into_iter()
                    .map(|im| {
                        im.into_iter()
                            .map(|v| if v.is_finite() { v.clamp(-6e4, 6e4) } else { 1.0 })
                            .collect::<Vec<_>>()
                    })
                    .collect::<Vec<_>>();
                write_iai(dir.path(), &header, &images).ok().map(|b| flagged(3, b))
            })
            .collect(),
        "lmap_file" => (0..24)
            .filter_map(|s| {
                let data = pseudo_bytes(100 + s, 3000);
                let mut u = Unstructured::new(&data);
                let (header, options, maps) = arb_lmap(&mut u).ok()?;
                let maps = maps
                    .into_iter()
                    .map(|m| {
                        m.into_iter()
                            .map(|v| if v.is_finite() { v.clamp(-6e4, 6e4) } else { 1.0 })
                            .collect::<Vec<_>>()
                    })
                    .collect::<Vec<_>>();
                write_lmap(dir.path(), &header, &options, &maps, false)
                    .ok()
                    .map(|(b, _)| flagged(3, b))
            })
            .collect(),
        "iai_roundtrip" | "lmap_roundtrip" | "picture_roundtrip" => {
            (0..16).map(|s| pseudo_bytes(1000 + s, 256 << (s % 4))).collect()
        }
        "light_list" => vec![
            flagged(
                0,
                b"3\nimg_000.exr 0.1 0.2 0.97\nimg 001.png -0.5 0.5 0.70710678\n\nc.hdr 0 0 1\n"
                    .to_vec(),
            ),
            flagged(0, br#"[{"file": "a.exr", "direction": [0.0, 0.0, 1.0]}]"#.to_vec()),
            flagged(0, br#"{"lights": [{"file": "b.png", "direction": [1, 2, 3]}]}"#.to_vec()),
            flagged(1, pseudo_bytes(7, 200)),
            flagged(3, pseudo_bytes(8, 200)),
            flagged(7, pseudo_bytes(9, 200)),
        ],
        "picture" => {
            let mut out = Vec::new();
            for s in 0..6u64 {
                let data = pseudo_bytes(2000 + s, 800);
                let Ok(image) = arb_image(&mut Unstructured::new(&data)) else { continue };
                let path = dir.path().join("p");
                let writes: [&Writer<'_>; 4] = [
                    &|p| image.write_pfm(p),
                    &|p| image.write_exr(p, ExrPrecision::F16),
                    &|p| image.write_hdr(p),
                    &|p| image.write_png(p, &PngOptions::default()),
                ];
                for write in writes {
                    if write(&path).is_ok() {
                        // Flag 0: no preamble, reject bad samples; the file itself starts with its magic.
                        out.push(flagged(0, std::fs::read(&path).expect("written")));
                    }
                }
            }
            out
        }
        _ => Vec::new(),
    }
}
