//! What the targets share: the checksum fix-ups applied to fuzz input (so that mutated fields reach the semantic
//! checks), scratch directories, fuzz-chosen header parts and samples, and the seeds' byte streams.

use std::path::Path;

use arbitrary::{Result as AResult, Unstructured};
use iai_io::{Channels, Mask};

/// Flag bit: recompute payload checksums (image table of `.iai`, index entries of `.lmap`).
pub(crate) const FIX_PAYLOAD_CRC: u8 = 1;
/// Flag bit: recompute the header checksum (after the payload ones, since the tables lie under it).
pub(crate) const FIX_HEADER_CRC: u8 = 2;

pub(crate) fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(at..at.checked_add(4)?)?.try_into().ok()?))
}

pub(crate) fn u64_at(b: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_le_bytes(b.get(at..at.checked_add(8)?)?.try_into().ok()?))
}

pub(crate) fn put_u32(b: &mut [u8], at: usize, v: u32) {
    b[at..at + 4].copy_from_slice(&v.to_le_bytes());
}

/// Recomputes the header checksum (bytes 124..128) over `[0, min(data_offset, len))`, the field taken as zero.
pub(crate) fn fix_header_crc(bytes: &mut [u8], data_offset_field: usize) {
    let Some(data_offset) = u64_at(bytes, data_offset_field) else { return };
    let end = usize::try_from(data_offset).unwrap_or(usize::MAX).min(bytes.len());
    if end < 128 {
        return;
    }
    put_u32(bytes, 124, 0);
    let crc = crc32fast::hash(&bytes[..end]);
    put_u32(bytes, 124, crc);
}

/// Splits off the flag byte and applies the checksum fix-ups it asks for.
pub(crate) fn prepare(
    data: &[u8],
    fix_payload: fn(&mut [u8]),
    data_offset_field: usize,
) -> Option<Vec<u8>> {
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

/// A fresh scratch directory, on tmpfs where there is one (fsync is free there), deleted when dropped.
pub(crate) fn scratch() -> tempfile::TempDir {
    let shm = Path::new("/dev/shm");
    let base = if shm.is_dir() { shm.to_path_buf() } else { std::env::temp_dir() };
    tempfile::Builder::new().prefix("iai-io-fuzz.").tempdir_in(base).expect("a scratch directory")
}

/// The names in a directory, sorted.
pub(crate) fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("scratch directory")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Floats equal as values, with all NaNs equal.
pub(crate) fn same(a: f32, b: f32) -> bool {
    a == b || (a.is_nan() && b.is_nan())
}

pub(crate) fn arb_channels(u: &mut Unstructured<'_>) -> AResult<Channels> {
    Ok(if u.arbitrary()? { Channels::Rgb } else { Channels::Mono })
}

pub(crate) fn arb_mask(u: &mut Unstructured<'_>, w: u32, h: u32) -> AResult<Option<Mask>> {
    if !u.arbitrary::<bool>()? {
        return Ok(None);
    }
    let bits: Vec<bool> = (0..w * h).map(|_| u.arbitrary()).collect::<AResult<_>>()?;
    Ok(Some(Mask::from_bools(w, h, &bits)))
}

pub(crate) fn arb_metadata(u: &mut Unstructured<'_>) -> AResult<iai_io::Metadata> {
    let mut m = iai_io::Metadata::new();
    for _ in 0..u.int_in_range(0..=3)? {
        // Sometimes a registered key (`reconstruct`, `resample_max_angle_deg`, …), so that the readers' grammar
        // checks meet fuzzed values, and sometimes a value of its grammar.
        let key: String = if u.ratio(1u8, 4)? {
            u.choose(&iai_io::REGISTERED_KEYS)?.0.to_owned()
        } else {
            u.arbitrary()?
        };
        let value: String = if u.ratio(1u8, 4)? {
            (*u.choose(&[
                "nearest", "rbf", "ptm", "hsh:0", "hsh:8", "hsh:9", "1.5000", "3", "lighting",
            ])?)
            .to_owned()
        } else {
            u.arbitrary()?
        };
        m.insert(key, value);
    }
    Ok(m)
}

/// A sample: mostly ordinary values, sometimes extreme or non-finite ones.
pub(crate) fn arb_sample(u: &mut Unstructured<'_>) -> AResult<f32> {
    Ok(match u.int_in_range(0..=15u8)? {
        0 => 0.0,
        1 => u.arbitrary()?, // any bit pattern, NaN and infinities included
        2 => *u.choose(&[f32::MAX, -f32::MAX, f32::MIN_POSITIVE, 65504.0, 65520.0, 1e-45, -0.0])?,
        _ => f32::from(u.int_in_range(-1000i16..=1000)?) / 64.0,
    })
}

/// A deterministic byte stream (SplitMix64), for seeds.
pub(crate) fn pseudo_bytes(seed: u64, n: usize) -> Vec<u8> {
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

/// A seed: the flag byte, then `bytes`.
pub(crate) fn flagged(flags: u8, bytes: Vec<u8>) -> Vec<u8> {
    let mut v = vec![flags];
    v.extend(bytes);
    v
}
