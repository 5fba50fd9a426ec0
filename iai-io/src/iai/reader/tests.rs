//! Tests of the `.iai` reader: truncation and damage of every part are errors naming what is wrong, never
//! panics.

use std::path::Path;

use rand::RngExt;

use super::super::tests::{patch, small_file};
use super::*;
use crate::testutil::rng;

#[test]
fn every_truncation_is_an_error() {
    let bytes = small_file();
    for len in 0..bytes.len() {
        let err = IaiReader::from_bytes(&bytes[..len]).unwrap_err();
        assert!(
            matches!(err, Error::Truncated { .. } | Error::Magic { .. } | Error::Checksum { .. }),
            "length {len}: {err}"
        );
    }
    let mut longer = bytes.clone();
    longer.push(0);
    assert!(matches!(IaiReader::from_bytes(&longer), Err(Error::Invalid { part: Part::File, .. })));
}

#[test]
fn damaged_files_name_what_is_wrong() {
    let good = small_file();
    let data_offset = u64::from_le_bytes(good[96..104].try_into().unwrap()) as usize;
    let stride = u64::from_le_bytes(good[104..112].try_into().unwrap()) as usize;

    let mut b = good.clone();
    b[0] = b'X';
    assert!(matches!(IaiReader::from_bytes(&b), Err(Error::Magic { .. })));

    let mut b = good.clone();
    b[12] = 2;
    let e = IaiReader::from_bytes(&b).unwrap_err();
    assert!(matches!(e, Error::Version { expected: 1, found: 2, .. }), "{e}");
    assert!(e.to_string().contains("unsupported format version 2 (expected 1)"), "{e}");

    let mut b = good.clone();
    b[8] = 0x0A;
    assert!(matches!(
        IaiReader::from_bytes(&b),
        Err(Error::Invalid { part: Part::FixedHeader, .. })
    ));

    // A flipped payload byte in image 3: named by the checksum error, found by `verify`, not by structure.
    let mut b = good.clone();
    b[data_offset + 3 * stride + 5] ^= 0x40;
    let e = IaiReader::from_bytes(&b).unwrap_err();
    assert!(matches!(e, Error::Checksum { part: Part::Image { index: 3 }, .. }), "{e}");
    assert!(e.to_string().contains("<memory>: reference image 3: checksum mismatch"), "{e}");
    let lazy = IaiReader::from_bytes_with(&b, &ReadOptions::structure_only()).unwrap();
    assert!(lazy.verify_image(2).is_ok());
    assert!(lazy.verify_image(3).is_err());

    // A flipped header byte.
    let mut b = good.clone();
    b[130] ^= 1;
    assert!(matches!(
        IaiReader::from_bytes(&b),
        Err(Error::Checksum { part: Part::FixedHeader, .. })
    ));

    // Mask count ≠ stored pixels: claim one pixel fewer (the layout then disagrees too), or keep the count and
    // clear a mask bit.
    let mut b = good.clone();
    let mask_offset = u64::from_le_bytes(b[72..80].try_into().unwrap()) as usize;
    let first_set = (0..8).find(|i| b[mask_offset] & (1 << i) != 0).unwrap();
    let byte = b[mask_offset] & !(1 << first_set);
    patch(&mut b, mask_offset, &[byte]);
    let e = IaiReader::from_bytes(&b).unwrap_err();
    assert!(matches!(e, Error::Invalid { part: Part::Mask, .. }), "{e}");

    // Sizes that overflow: a huge image with a huge pixel count.
    let mut b = good.clone();
    patch(&mut b, 16, &u32::MAX.to_le_bytes());
    patch(&mut b, 20, &u32::MAX.to_le_bytes());
    patch(&mut b, 48, &(u64::MAX / 2).to_le_bytes());
    assert!(IaiReader::from_bytes(&b).is_err());
    let mut b = good.clone();
    patch(&mut b, 40, &u64::MAX.to_le_bytes());
    assert!(IaiReader::from_bytes(&b).is_err());

    // A lying metadata length (would read past the file; nothing is allocated for it).
    let mut b = good.clone();
    patch(&mut b, 64, &(1u64 << 60).to_le_bytes());
    assert!(IaiReader::from_bytes(&b).is_err());

    // Bad enums.
    for (offset, value) in [(24, 2u32), (28, 7), (32, 9), (56, 3)] {
        let mut b = good.clone();
        patch(&mut b, offset, &value.to_le_bytes());
        let e = IaiReader::from_bytes(&b).unwrap_err();
        assert!(matches!(e, Error::Invalid { .. }), "offset {offset}: {e}");
    }

    // Garbage metadata with a consistent header.
    let mut b = good.clone();
    let meta_len = u64::from_le_bytes(b[64..72].try_into().unwrap()) as usize;
    let junk = vec![0xFF; meta_len];
    patch(&mut b, 128, &junk);
    assert!(matches!(IaiReader::from_bytes(&b), Err(Error::Invalid { part: Part::Metadata, .. })));

    // A non-unit explicit direction.
    let mut b = good.clone();
    let dir_offset = u64::from_le_bytes(b[80..88].try_into().unwrap()) as usize;
    patch(&mut b, dir_offset, &2f32.to_le_bytes());
    assert!(matches!(
        IaiReader::from_bytes(&b),
        Err(Error::Invalid { part: Part::Directions, .. })
    ));
}

#[test]
fn random_damage_never_panics() {
    let good = small_file();
    let mut r = rng(7);
    for _ in 0..2000 {
        let mut b = good.clone();
        for _ in 0..r.random_range(1..4) {
            let i = r.random_range(0..b.len());
            b[i] = r.random();
        }
        if r.random_bool(0.5) {
            let i = r.random_range(0..b.len().min(600));
            let v = b[i..i + 4].to_vec();
            patch(&mut b, i.min(120), &v);
        }
        let _ = IaiReader::from_bytes(&b);
    }
}

/// A NaN or ∞ sample under a valid checksum (a writer with a bug) fails verification, naming the image, the pixel
/// and the channel; `verify_once` verifies once, and `assume_verified` is the explicit way past it.
#[test]
fn non_finite_samples_under_valid_checksums_fail_verification() {
    let good = small_file();
    let reader = IaiReader::from_bytes(&good).unwrap();
    let (index, pixel, channel) = (3, 2, 1);
    let at = reader.data_offset + index * reader.stride + 4 * (3 * pixel + channel);
    let old_crc = reader.checksums[index].to_le_bytes();
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let mut bytes = good.clone();
        bytes[at..at + 4].copy_from_slice(&bad.to_le_bytes());
        let image = &bytes[reader.data_offset + index * reader.stride..][..reader.image_bytes];
        let crc = wire::crc(image).to_le_bytes();
        // The checksum table sits in the header; re-seal it so that only the finiteness check can fail.
        let table = bytes[..reader.data_offset].windows(4).position(|w| w == old_crc).unwrap();
        patch(&mut bytes, table, &crc);
        let unverified =
            IaiReader::from_bytes_with(&bytes, &ReadOptions::structure_only()).unwrap();
        assert!(!unverified.is_verified());
        let err = unverified.verify_once().unwrap_err();
        let text = err.to_string();
        assert!(
            matches!(err, Error::Invalid { part: Part::Image { index: 3 }, .. }),
            "{bad}: {text}"
        );
        assert!(text.contains("covered pixel 2 channel 1"), "{text}");
        assert!(matches!(IaiReader::from_bytes(&bytes), Err(Error::Invalid { .. })));
        let (_dir, path) = crate::testutil::scratch("n.iai");
        assert_eq!(streaming_result(&path, &bytes), Err(text.clone()));
        unverified.assume_verified();
        unverified.verify_once().unwrap();
        // `verify` itself still checks.
        assert!(unverified.verify().is_err());
    }
    let fine = IaiReader::from_bytes_with(&good, &ReadOptions::structure_only()).unwrap();
    fine.verify_once().unwrap();
    assert!(fine.is_verified());
}

/// FORMAT.md's strict rules for `.iai`: non-canonical metadata and non-zero padding between header sections are
/// rejected on open; non-zero padding after an image fails its verification.
#[test]
fn non_canonical_metadata_and_non_zero_padding_are_rejected() {
    let good = small_file();
    let reader = IaiReader::from_bytes(&good).unwrap();
    let meta_len = u64::from_le_bytes(good[64..72].try_into().unwrap()) as usize;
    assert_eq!(&good[128..130], &[1, 5], "one entry, a 5-byte key");
    // An over-long varint for the entry count: 0x81 0x00 is 1 too, one byte longer.
    let mut meta = vec![0x81, 0x00];
    meta.extend_from_slice(&good[129..128 + meta_len]);
    assert!(matches!(
        wire::decode_metadata(Path::new("m"), &meta),
        Err(Error::Invalid { part: Part::Metadata, .. })
    ));
    // Padding after the metadata (the mask starts 8-aligned after it).
    let gap = 128 + meta_len;
    assert!(!gap.is_multiple_of(8), "the fixture leaves a gap after the metadata");
    let mut x = good.clone();
    patch(&mut x, gap, &[7]);
    let err = IaiReader::from_bytes(&x).unwrap_err();
    assert!(err.to_string().contains("zero padding between sections"), "{err}");
    // Padding after image 2, up to the stride.
    assert!(reader.image_bytes < reader.stride, "the fixture pads its images");
    let mut x = good.clone();
    x[reader.data_offset + 2 * reader.stride + reader.image_bytes] = 1;
    let unverified = IaiReader::from_bytes_with(&x, &ReadOptions::structure_only()).unwrap();
    let err = unverified.verify().unwrap_err();
    assert!(matches!(err, Error::Invalid { part: Part::Image { index: 2 }, .. }), "{err}");
}

#[test]
fn duplicate_and_unsorted_metadata_keys_are_rejected() {
    let ok = |pairs: &[(&str, &str)]| {
        let m: crate::types::Metadata =
            pairs.iter().map(|&(k, v)| (k.to_owned(), v.to_owned())).collect();
        wire::encode_metadata(&m)
    };
    let bytes = ok(&[("a", "1"), ("b", "2")]);
    assert_eq!(wire::decode_metadata(Path::new("m"), &bytes).unwrap().len(), 2);
    for bad in
        [vec![2, 1, b'b', 1, b'2', 1, b'a', 1, b'1'], vec![2, 1, b'a', 1, b'1', 1, b'a', 1, b'2']]
    {
        let err = wire::decode_metadata(Path::new("m"), &bad).unwrap_err();
        assert!(err.to_string().contains("canonical encoding"), "{err}");
    }
}

/// The error of opening `bytes` through a streaming reader with a small buffer, with the file's path written as
/// `from_bytes` writes it.
fn streaming_result(path: &Path, bytes: &[u8]) -> std::result::Result<(), String> {
    std::fs::write(path, bytes).unwrap();
    let options = ReadOptions { buffer_bytes: 128, ..ReadOptions::default() };
    IaiReader::open_streaming(path, &options)
        .map(|_| ())
        .map_err(|e| e.to_string().replace(&path.display().to_string(), "<memory>"))
}

/// A streaming reader, which reads only the header on open and the payload in pieces, finds what `from_bytes`
/// finds, with the same error, for every truncation and for random damage: corrupted input is never laundered.
#[test]
fn streaming_finds_the_same_errors_as_from_bytes() {
    let (_dir, path) = crate::testutil::scratch("s.iai");
    let good = small_file();
    let same = |bytes: &[u8], what: &str| {
        let want = IaiReader::from_bytes(bytes).map(|_| ()).map_err(|e| e.to_string());
        assert_eq!(streaming_result(&path, bytes), want, "{what}");
    };
    same(&good, "the good file");
    for len in (0..good.len()).step_by(7).chain([good.len() - 1]) {
        same(&good[..len], &format!("length {len}"));
    }
    let mut r = rng(8);
    for case in 0..300 {
        let mut b = good.clone();
        for _ in 0..r.random_range(1..4) {
            let i = r.random_range(0..b.len());
            b[i] = r.random();
        }
        same(&b, &format!("damage case {case}"));
    }
}

/// A file truncated after a streaming reader opened it: reads and verification are errors naming the image.
#[test]
fn streaming_reads_of_a_file_truncated_after_opening_are_errors() {
    let (_dir, path) = crate::testutil::scratch("t.iai");
    let good = small_file();
    std::fs::write(&path, &good).unwrap();
    let reader = IaiReader::open_streaming(&path, &ReadOptions::structure_only()).unwrap();
    let last = reader.direction_count() - 1;
    std::fs::write(&path, &good[..good.len() - reader.stride]).unwrap();
    let err = reader.verify().unwrap_err();
    assert!(
        matches!(err, Error::Truncated { part: Part::Image { index }, .. } if index == last),
        "{err}"
    );
    let mut out = vec![0.0; reader.samples];
    assert!(matches!(reader.read_image_into(last, &mut out), Err(Error::Truncated { .. })));
    reader.read_image_into(0, &mut out).unwrap();
}
