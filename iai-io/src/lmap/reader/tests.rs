//! Tests of the `.lmap` reader: truncation, damage of every part, bad sparse indices, overlapping payloads and
//! inconsistent records are errors naming what is wrong, never panics; lazy reading touches only what it reads.

use rand::RngExt;

use super::super::tests::{Maps, field_u64, header, patch, pca_file, small_file, write};
use super::*;
use crate::lmap::{Codec, LmapWriteOptions, QuantScale, Quantization, Sparsity};
use crate::testutil::{rng, scratch};

#[test]
fn every_truncation_is_an_error() {
    let (_, _, bytes) = small_file();
    for len in 0..bytes.len() {
        let err = LmapReader::from_bytes(&bytes[..len]).unwrap_err();
        assert!(
            matches!(err, Error::Truncated { .. } | Error::Magic { .. } | Error::Checksum { .. }),
            "{len}: {err}"
        );
    }
}

#[test]
fn damaged_files_name_what_is_wrong() {
    let (hd, _, good) = small_file();
    let nb = hd.block_count();
    let index_offset = field_u64(&good, 96) as usize;
    let entry_at = |k: usize, b: usize| index_offset + 32 * (k * nb + b);
    let nonzero = (0..6 * nb)
        .find(|&i| {
            bytemuck::pod_read_unaligned::<BlockEntry>(&good[entry_at(i / nb, i % nb)..][..32]).len
                > 0
        })
        .unwrap();
    let (k, b) = (nonzero / nb, nonzero % nb);
    let e: BlockEntry = bytemuck::pod_read_unaligned(&good[entry_at(k, b)..][..32]);

    let mut x = good.clone();
    x[1] = b'X';
    assert!(matches!(LmapReader::from_bytes(&x), Err(Error::Magic { .. })));
    let mut x = good.clone();
    x[12..16].copy_from_slice(&7u32.to_le_bytes());
    assert!(matches!(LmapReader::from_bytes(&x), Err(Error::Version { found: 7, .. })));

    // A corrupted block: named by lightmap and block, on open or on explicit verification.
    let mut x = good.clone();
    x[e.offset as usize] ^= 0x10;
    let err = LmapReader::from_bytes(&x).unwrap_err();
    assert!(
        matches!(err, Error::Checksum { part: Part::Block { lightmap, block }, .. } if (lightmap, block) == (k, b)),
        "{err}"
    );
    assert!(
        err.to_string().contains(&format!("lightmap {k} block {b}: checksum mismatch")),
        "{err}"
    );
    let lazy = LmapReader::from_bytes_with(&x, &ReadOptions::structure_only()).unwrap();
    assert!(lazy.verify_block(k, b).is_err());
    assert!(lazy.verify_lightmap(k).is_err());

    // Index offsets outside the file, misaligned, or lengths that disagree with the encoding.
    for (field, value) in [
        (0usize, (good.len() as u64).to_le_bytes().to_vec()),
        (0, (e.offset + 4).to_le_bytes().to_vec()),
        (8, (e.len + 4).to_le_bytes().to_vec()),
        (16, 9u32.to_le_bytes().to_vec()),
        (12, 0u32.to_le_bytes().to_vec()),
    ] {
        let mut x = good.clone();
        patch(&mut x, entry_at(k, b) + field, &value);
        let err = LmapReader::from_bytes(&x).unwrap_err();
        assert!(
            matches!(&err, Error::Invalid { part: Part::Block { lightmap, block }, .. } if (*lightmap, *block) == (k, b)),
            "field {field}: {err}"
        );
    }
    // Overflowing sizes and inconsistent counts.
    for (at, value) in [(40usize, u64::MAX), (48, 1 << 40), (56, 1 << 40), (72, 1 << 62)] {
        let mut x = good.clone();
        patch(&mut x, at, &value.to_le_bytes());
        assert!(LmapReader::from_bytes(&x).is_err(), "field {at}");
    }
    // A mask that disagrees with the pixel count.
    let mut x = good.clone();
    let mask_offset = field_u64(&x, 80) as usize;
    let v = x[mask_offset] ^ 1;
    patch(&mut x, mask_offset, &[v]);
    assert!(matches!(LmapReader::from_bytes(&x), Err(Error::Invalid { part: Part::Mask, .. })));
    // A non-finite A_k.
    let mut x = good.clone();
    let coeff_offset = field_u64(&x, 88) as usize;
    patch(&mut x, coeff_offset + 64 * 2, &f32::NAN.to_le_bytes());
    assert!(matches!(
        LmapReader::from_bytes(&x),
        Err(Error::Invalid { part: Part::CoefficientTable { lightmap: Some(2) }, .. })
    ));
}

/// A PCA file: every truncation is an error; a NaN light vector (re-sealed), padding after the vectors, a rank
/// beyond 6n², a zero n and a bit flip in the vectors (caught by the header checksum) are rejected, naming the
/// part.
#[test]
fn damaged_pca_files_are_rejected() {
    let (_, good) = pca_file();
    LmapReader::from_bytes(&good).unwrap();
    for len in (0..good.len()).step_by(7) {
        assert!(LmapReader::from_bytes(&good[..len]).is_err(), "{len}");
    }
    let data = field_u64(&good, 104) as usize;
    let vectors = data - (4 * 3 * 24usize).next_multiple_of(64);
    let mut x = good.clone();
    patch(&mut x, vectors + 4 * 30, &f32::NAN.to_le_bytes());
    let err = LmapReader::from_bytes(&x).unwrap_err();
    assert!(
        matches!(err, Error::Invalid { part: Part::LightVectors { vector: Some(1) }, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("light vector 1"), "{err}");
    let mut x = good.clone();
    patch(&mut x, vectors + 4 * 72, &[1]);
    rejected(&x, "padding");
    let mut x = good.clone();
    x[vectors + 8] ^= 4;
    assert!(matches!(LmapReader::from_bytes(&x), Err(Error::Checksum { .. })));
    for (at, value) in [(32usize, 0u32), (28, 5)] {
        let mut x = good.clone();
        patch(&mut x, at, &value.to_le_bytes());
        rejected(&x, "basis");
    }
    // Rank 25 > 6·2² (the counts and layout then disagree too, but the basis is what is named).
    let mut x = good.clone();
    patch(&mut x, 40, &25u64.to_le_bytes());
    rejected(&x, "basis");
}

#[test]
fn bad_sparse_indices_are_found_by_verify_and_never_panic() {
    let (_d, path) = scratch("i.lmap");
    let hd = header(Basis::Sh { order: 0 }, 64, 1, Channels::Mono, 64, None);
    let maps = vec![(0..64).map(|i| if i % 9 == 0 { 1.0 } else { 0.0 }).collect::<Vec<f32>>()];
    write(
        &path,
        &hd,
        &LmapWriteOptions { sparsity: Sparsity::Sparse, ..Default::default() },
        &maps,
    );
    let mut x = std::fs::read(&path).unwrap();
    let r = LmapReader::from_bytes(&x).unwrap();
    let e = *r.entry(0, 0);
    drop(r);
    // Index 0 → 200 (outside the 64-pixel block), with a matching checksum.
    x[e.offset as usize + 1] = 200;
    let crc = wire::crc(&x[e.offset as usize..][..e.len as usize]);
    let index_offset = field_u64(&x, 96) as usize;
    patch(&mut x, index_offset + 20, &crc.to_le_bytes());
    let err = LmapReader::from_bytes(&x).unwrap_err();
    assert!(
        matches!(err, Error::Invalid { part: Part::Block { lightmap: 0, block: 0 }, .. }),
        "{err}"
    );
    let lazy = LmapReader::from_bytes_with(&x, &ReadOptions::structure_only()).unwrap();
    let view = lazy.block(0, 0);
    let mut acc = vec![0.0; 3 * view.pixels()];
    crate::BlockSum::new(view.pixels(), crate::Simd::Best).sum_into(
        &[view],
        &[[1.0, 0.0, 0.0]],
        &mut acc,
    );
    assert_eq!(acc.iter().sum::<f32>(), 7.0, "the out-of-block index lands nowhere in the output");
    let _ = lazy.block(0, 0).to_dense();
}

#[test]
fn random_damage_never_panics() {
    let (_, _, good) = small_file();
    let mut r = rng(11);
    for _ in 0..2000 {
        let mut x = good.clone();
        for _ in 0..r.random_range(1..4) {
            let i = r.random_range(0..x.len());
            x[i] = r.random();
        }
        if r.random_bool(0.7) {
            let i = r.random_range(0..field_u64(&good, 104) as usize - 4);
            let v = x[i..i + 4].to_vec();
            patch(&mut x, i, &v);
        }
        if let Ok(l) = LmapReader::from_bytes_with(&x, &ReadOptions::structure_only()) {
            for k in 0..l.lightmap_count() {
                let _ = l.verify_lightmap(k);
                for b in 0..l.block_count() {
                    let v = l.block(k, b);
                    let mut acc = vec![0.0; 3 * v.pixels()];
                    crate::BlockSum::new(v.pixels().max(1), crate::Simd::Best).sum_into(
                        &[v],
                        &[[1.0; 3]],
                        &mut acc,
                    );
                }
            }
        }
    }
}

/// The renderer's access pattern: 200 of 6144 lightmaps. Reading them touches only their blocks: every other
/// payload byte is overwritten with garbage, and the 200 still verify and decode exactly.
#[test]
fn reading_200_of_6144_lightmaps_touches_only_their_blocks() {
    let (_d, path) = scratch("big.lmap");
    let hd = header(Basis::IsoHaar { n: 32 }, 32, 24, Channels::Rgb, 256, None);
    let (m, nb) = (hd.lightmap_count(), hd.block_count());
    assert_eq!((m, nb), (6144, 3));
    let p = hd.covered_pixels();
    let mut r = rng(200);
    let maps: Maps = (0..m)
        .map(|_| {
            let mut v = vec![0.0; p * 3];
            for _ in 0..r.random_range(0..40) {
                let i = r.random_range(0..p);
                v[3 * i..3 * i + 3].copy_from_slice(&[1.0, -2.0, 0.5]);
            }
            v
        })
        .collect();
    write(&path, &hd, &LmapWriteOptions { codec: Codec::F16, ..Default::default() }, &maps);
    let good = LmapReader::open(&path).unwrap();
    let mut selected: Vec<usize> = (0..m).collect();
    for i in 0..200 {
        let j = r.random_range(i..m);
        selected.swap(i, j);
    }
    selected.truncate(200);
    let chosen: std::collections::HashSet<usize> = selected.iter().copied().collect();

    // Through the index: the selected lightmaps' blocks and nothing else.
    let mut bytes = std::fs::read(&path).unwrap();
    let data_offset = field_u64(&bytes, 104) as usize;
    let mut keep = vec![false; bytes.len()];
    let mut touched = 0usize;
    for &k in &selected {
        for b in 0..nb {
            let e = good.entry(k, b);
            // A payload with its zero padding up to the next multiple of 64, which verification checks.
            let end = ((e.offset + e.len as u64) as usize).next_multiple_of(64);
            keep[e.offset as usize..end].fill(e.len > 0);
            touched += e.len as usize;
        }
    }
    let payload = bytes.len() - data_offset;
    assert!(touched * 20 < payload, "200 lightmaps are {touched} of {payload} payload bytes");
    for (byte, keep) in bytes.iter_mut().zip(&keep).skip(data_offset) {
        if !keep {
            *byte = 0xA5;
        }
    }
    std::fs::write(&path, &bytes).unwrap();
    // SAFETY: the test owns the file and does not modify it while mapped.
    #[allow(unsafe_code)]
    let mapped = unsafe { LmapReader::open_mmap(&path) }.unwrap();
    let in_memory = LmapReader::from_bytes_with(&bytes, &ReadOptions::structure_only()).unwrap();
    for reader in [&mapped, &in_memory] {
        for &k in &selected {
            reader.verify_lightmap(k).unwrap();
            let mut out = vec![0.0; p * 3];
            reader.read_lightmap_into(k, &mut out).unwrap();
            assert_eq!(out, maps[k], "lightmap {k}");
        }
        // The garbage is really there: an unselected non-zero lightmap fails verification.
        let other =
            (0..m).find(|k| !chosen.contains(k) && !good.coefficient(*k).is_zero()).unwrap();
        assert!(reader.verify_lightmap(other).is_err());
    }
    assert!(LmapReader::open(&path).is_err(), "full verification sees the damage");
}

/// Two index entries sharing payload bytes are refused, whether the entries are in the writer's order or not.
#[test]
fn overlapping_index_entries_are_rejected() {
    let (hd, _, good) = small_file();
    let nb = hd.block_count();
    let index_offset = field_u64(&good, 96) as usize;
    let entry = |b: &[u8], i: usize| -> BlockEntry {
        bytemuck::pod_read_unaligned(&b[index_offset + 32 * i..][..32])
    };
    let nonzero: Vec<usize> = (0..6 * nb).filter(|&i| entry(&good, i).len > 0).collect();
    assert!(nonzero.len() >= 3);
    // One entry's offset moved onto another's payload (its length stays consistent with its encoding), later
    // onto earlier, earlier onto later, and out of the writer's order.
    for (src, dst) in [(nonzero[0], nonzero[1]), (nonzero[2], nonzero[0]), (nonzero[1], nonzero[2])]
    {
        let mut x = good.clone();
        let (s, d) = (entry(&x, src), entry(&x, dst));
        let mut moved = d;
        moved.offset = s.offset;
        patch(&mut x, index_offset + 32 * dst, bytemuck::bytes_of(&moved));
        let e = LmapReader::from_bytes_with(&x, &ReadOptions::structure_only()).unwrap_err();
        assert!(matches!(e, Error::Invalid { part: Part::Block { .. }, .. }), "{src} {dst}: {e}");
        assert!(e.to_string().contains("after the end"), "{e}");
    }
}

/// A coefficient record whose counters disagree with the index is refused, naming the lightmap.
#[test]
fn coefficient_counters_are_checked_against_the_index() {
    let (hd, _, good) = small_file();
    let nb = hd.block_count();
    let coeff_offset = field_u64(&good, 88) as usize;
    let index_offset = field_u64(&good, 96) as usize;
    let k = (0..6)
        .find(|&k| {
            (0..nb).any(|b| {
                bytemuck::pod_read_unaligned::<BlockEntry>(
                    &good[index_offset + 32 * (k * nb + b)..][..32],
                )
                .len > 0
            })
        })
        .unwrap();
    let r: CoefficientRecord = bytemuck::pod_read_unaligned(&good[coeff_offset + 64 * k..][..64]);
    let damaged = [
        CoefficientRecord { stored_bytes: r.stored_bytes + 1, ..r },
        CoefficientRecord { nonzero_blocks: r.nonzero_blocks - 1, ..r },
        CoefficientRecord { nnz: 0, ..r },
        CoefficientRecord { nnz: 1 << 40, ..r },
        CoefficientRecord { flags: 1, ..r },
    ];
    for (n, d) in damaged.iter().enumerate() {
        let mut x = good.clone();
        patch(&mut x, coeff_offset + 64 * k, bytemuck::bytes_of(d));
        let e = LmapReader::from_bytes_with(&x, &ReadOptions::structure_only()).unwrap_err();
        assert!(
            matches!(e, Error::Invalid { part: Part::CoefficientTable { lightmap: Some(l) }, .. } if l == k),
            "case {n}: {e}"
        );
    }
}

/// A file written with `options` over a 9×3 colour image (CubeHaar n = 1, blocks of 8), its header and bytes.
fn strict_fixture(
    channels: Channels,
    options: &LmapWriteOptions,
    metadata: &[(&str, &str)],
) -> (LmapHeader, Vec<u8>) {
    let (_d, path) = scratch("strict.lmap");
    let mut hd = header(Basis::CubeHaar { n: 1 }, 9, 3, channels, 8, None);
    hd.metadata = metadata.iter().map(|&(k, v)| (k.to_owned(), v.to_owned())).collect();
    let maps = super::super::tests::random_maps(9, 6, hd.covered_pixels(), channels.count(), 0.6);
    write(&path, &hd, options, &maps);
    (hd, std::fs::read(&path).unwrap())
}

/// The first non-zero index entry: (its byte position, the entry).
fn first_payload(bytes: &[u8]) -> (usize, BlockEntry) {
    let index_offset = field_u64(bytes, 96) as usize;
    let data_offset = field_u64(bytes, 104) as usize;
    (index_offset..data_offset)
        .step_by(32)
        .map(|at| (at, bytemuck::pod_read_unaligned::<BlockEntry>(&bytes[at..at + 32])))
        .find(|(_, e)| e.len > 0)
        .unwrap()
}

/// Rewrites payload bytes at `at` and re-seals the block's checksum in entry `entry_at` (and the header's).
fn patch_payload(bytes: &mut [u8], entry_at: usize, at: usize, value: &[u8]) {
    bytes[at..at + value.len()].copy_from_slice(value);
    let e: BlockEntry = bytemuck::pod_read_unaligned(&bytes[entry_at..entry_at + 32]);
    let crc = wire::crc(&bytes[e.offset as usize..(e.offset + e.len as u64) as usize]);
    patch(bytes, entry_at + 20, &crc.to_le_bytes());
}

#[track_caller]
fn rejected(bytes: &[u8], needle: &str) {
    match LmapReader::from_bytes(bytes) {
        Ok(_) => panic!("accepted; expected {needle:?}"),
        Err(e) => assert!(e.to_string().contains(needle), "{e}; expected {needle:?}"),
    }
}

/// Every rule of FORMAT.md's "Strict reading" section: a file breaking one (with its checksums re-sealed, so
/// only the rule can catch it) is rejected, naming the rule; the untouched file reads.
#[test]
fn strict_rules_reject_what_the_format_forbids() {
    let lossless = LmapWriteOptions::default();
    let (_, good) = strict_fixture(Channels::Rgb, &lossless, &[("a", "1"), ("b", "2")]);
    LmapReader::from_bytes(&good).unwrap();
    // Metadata: 2 entries "a" → "1", "b" → "2" at 128; unsorted and duplicate keys, same length.
    assert_eq!(&good[128..137], &[2, 1, b'a', 1, b'1', 1, b'b', 1, b'2']);
    let mut x = good.clone();
    patch(&mut x, 129, &[1, b'b', 1, b'2', 1, b'a', 1, b'1']);
    rejected(&x, "canonical encoding");
    let mut x = good.clone();
    patch(&mut x, 133, &[1, b'a']);
    rejected(&x, "canonical encoding");
    // Padding between sections: the byte after the metadata.
    let mut x = good.clone();
    patch(&mut x, 137, &[1]);
    rejected(&x, "zero padding between sections");
    // Coefficient records (record 0 at coeff_offset).
    let rec = field_u64(&good, 88) as usize;
    let f = |v: f32| v.to_le_bytes();
    for (field, value, needle) in [
        (4, f(f32::NAN), "quant_scale"),
        (4, f(-1.0), "quant_scale"),
        (8, f(f32::NAN), "l2 ≥ 0"),
        (12, f(-1.0), "l2 ≥ 0"),
        (20, f(-1.0), "finite max_abs"),
        (24, f(f32::INFINITY), "finite max_abs"),
        (28, f(f32::NAN), "l2_error ≥ 0"),
    ] {
        let mut x = good.clone();
        patch(&mut x, rec + field, &value);
        rejected(&x, needle);
    }
    // A file longer than the canonical align(end of the last payload, 64), zeros and all.
    let mut x = good.clone();
    x.extend_from_slice(&[0; 64]);
    let len = x.len() as u64;
    patch(&mut x, 112, &len.to_le_bytes());
    rejected(&x, "canonical file length");
    // nnz must be exact, not only ≤ the stored pixels.
    let (entry_at, e) = first_payload(&good);
    let k = (entry_at - field_u64(&good, 96) as usize) / 32 / 4; // NB = 4 blocks of 8 for 27 pixels
    let nnz_at = rec + 64 * k + 32;
    let nnz = field_u64(&good, nnz_at);
    let mut x = good.clone();
    patch(&mut x, nnz_at, &(nnz - 1).to_le_bytes());
    rejected(&x, "nnz");
    // A NaN stored under a valid block checksum, and non-zero payload padding.
    let mut x = good.clone();
    let values = e.offset as usize + e.len as usize - 4;
    patch_payload(&mut x, entry_at, values, &f(f32::NAN));
    rejected(&x, "finite values");
    let end = (e.offset + e.len as u64) as usize;
    if !end.is_multiple_of(64) {
        let mut x = good.clone();
        x[end] = 1;
        rejected(&x, "zero padding after");
    }
    // A grey file's unused l2 channels must be 0.
    let (_, grey) = strict_fixture(Channels::Mono, &lossless, &[]);
    let rec = field_u64(&grey, 88) as usize;
    let mut x = grey.clone();
    patch(&mut x, rec + 12, &f(1.0));
    rejected(&x, "channels the file does not have");
    // Quantized: −128 is never written; a per-lightmap step is every block's step.
    let per_block = LmapWriteOptions {
        codec: Codec::Quantized(Quantization { bits: 8, scale: QuantScale::PerBlock, seed: 3 }),
        ..LmapWriteOptions::default()
    };
    let (_, q) = strict_fixture(Channels::Rgb, &per_block, &[]);
    LmapReader::from_bytes(&q).unwrap();
    let (entry_at, e) = first_payload(&q);
    let mut x = q.clone();
    patch_payload(&mut x, entry_at, (e.offset + e.len as u64) as usize - 1, &[0x80]);
    rejected(&x, "−127..=127");
    let per_lightmap = LmapWriteOptions {
        codec: Codec::Quantized(Quantization {
            bits: 8,
            scale: QuantScale::PerLightmap(vec![4.0; 6]),
            seed: 3,
        }),
        ..LmapWriteOptions::default()
    };
    let (_, q) = strict_fixture(Channels::Rgb, &per_lightmap, &[]);
    LmapReader::from_bytes(&q).unwrap();
    let (entry_at, e) = first_payload(&q);
    let mut x = q.clone();
    patch(&mut x, entry_at + 24, &f(e.scale * 2.0));
    rejected(&x, "quant_scale");
}

/// A colour-frame file of smooth lightmaps (so that most blocks are fixed point): the bytes and the frames'
/// section offset.
fn frame_file() -> (Vec<u8>, usize) {
    let (_d, path) = scratch("frame.lmap");
    let mut hd = header(Basis::CubeHaar { n: 1 }, 64, 4, Channels::Rgb, 128, None);
    let p = hd.covered_pixels();
    let mut maps: Maps = (0..6)
        .map(|k| (0..3 * p).map(|i| ((i * (k + 3)) as f32 * 0.01).sin() * (k + 1) as f32).collect())
        .collect();
    let options = super::super::tests::frame_setup(3, &mut hd, &mut maps, 0.5, true);
    let s = write(&path, &hd, &options, &maps);
    assert!(s.blocks_by_encoding[BlockEncoding::FramePlanes as usize] > 0, "{s:?}");
    let bytes = std::fs::read(&path).unwrap();
    // The section ends 64-aligned before the data; it starts there minus 24 P rounded down to 64.
    let data = field_u64(&bytes, 104) as usize;
    let frames = (data - 24 * p) / 64 * 64;
    assert_eq!(
        &bytes[frames..frames + 12],
        bytemuck::cast_slice::<f32, u8>(&hd.colour_frames[0].e1)
    );
    (bytes, frames)
}

/// Bad colour-frame input: a truncated or unflagged section, a frame that is not orthonormal or not finite, a
/// bad width, a non-finite or too large step, a padding value that is not zero, a colour-frame block in a file
/// without frames: each a typed error naming the part, with the checksums re-sealed.
#[test]
fn bad_colour_frame_files_are_rejected() {
    let (good, frames) = frame_file();
    LmapReader::from_bytes(&good).unwrap();
    let mut x = good.clone();
    patch(&mut x, frames + 4, &0.5f32.to_le_bytes());
    rejected(&x, "colour frame of covered pixel 0");
    let mut x = good.clone();
    patch(&mut x, frames + 24 + 12, &f32::NAN.to_le_bytes());
    rejected(&x, "colour frame of covered pixel 1");
    // Truncated: the header's length and checksum cover the section.
    for len in [frames + 10, frames + 24 * 3] {
        assert!(LmapReader::from_bytes(&good[..len]).is_err());
    }
    // The flag cleared: the section would be padding, and the blocks have no frames.
    let mut x = good.clone();
    patch(&mut x, 120, &0u32.to_le_bytes());
    assert!(matches!(LmapReader::from_bytes(&x), Err(Error::Invalid { .. })));
    let mut x = good.clone();
    patch(&mut x, 120, &2u32.to_le_bytes());
    rejected(&x, "flags 0 or 1");
    // Entries: widths, step.
    let index_offset = field_u64(&good, 96) as usize;
    let data = field_u64(&good, 104) as usize;
    let (at, e) = (index_offset..data)
        .step_by(32)
        .map(|at| (at, bytemuck::pod_read_unaligned::<BlockEntry>(&good[at..at + 32])))
        .find(|(_, e)| e.encoding() == BlockEncoding::FramePlanes)
        .unwrap();
    let w = e.plane_widths();
    for bad in [[w[0], w[1], w[2], 1], [5, w[1], w[2], 0], [0, 0, 0, 0]] {
        let mut x = good.clone();
        patch(&mut x, at + 28, &bad);
        rejected(&x, "plane widths");
    }
    for step in [f32::NAN, f32::INFINITY, 0.0, -1.0, f32::MAX] {
        let mut x = good.clone();
        patch(&mut x, at + 24, &step.to_le_bytes());
        rejected(&x, "a step in");
    }
    // The most negative code of a width (never written) in the first plane: a payload fault of the block.
    let w0 = w.iter().copied().find(|&w| w > 0).unwrap();
    let first = e.offset as usize;
    let mut x = good.clone();
    let code: Vec<u8> = match w0 {
        4 => vec![0x08],
        8 => vec![0x80],
        12 => vec![0x80],
        _ => vec![0x00, 0x80],
    };
    patch_payload(&mut x, at, first, &code);
    let err = LmapReader::from_bytes(&x).unwrap_err();
    assert!(matches!(err, Error::Invalid { part: Part::Block { .. }, .. }), "{err}");
    // Structure only: it opens, the block fails verification, and decoding never panics.
    let lazy = LmapReader::from_bytes_with(&x, &ReadOptions::structure_only()).unwrap();
    assert!(lazy.verify().is_err());
    let mut out = vec![0f32; lazy.covered_pixels() * 3];
    lazy.read_lightmap_into(0, &mut out).unwrap();
}

/// The resident kilobytes of this process's mappings of `path` (the `Rss:` lines of its `/proc/self/smaps`
/// entries), so other tests' memory does not count.
#[cfg(target_os = "linux")]
fn mapped_resident_kb(path: &std::path::Path) -> u64 {
    let smaps = std::fs::read_to_string("/proc/self/smaps").unwrap();
    let name = path.to_str().unwrap();
    let mut inside = false;
    let mut kb = 0;
    for line in smaps.lines() {
        // A mapping's header line starts with its address range ("7f…-7f… r--s …"); its fields follow.
        if line.split_whitespace().next().is_some_and(|w| w.contains('-') && !w.ends_with(':')) {
            inside = line.ends_with(name);
        } else if inside && let Some(v) = line.strip_prefix("Rss:") {
            kb += v.trim().trim_end_matches("kB").trim().parse::<u64>().unwrap();
        }
    }
    kb
}

/// A memory map read end to end is resident; `release_resident` drops it from the resident set, views borrowed
/// before the release read the same values after it, and `verify` leaves the map released.
#[cfg(target_os = "linux")]
#[test]
fn release_resident_drops_a_mapped_files_pages_and_keeps_its_bytes() {
    let (_d, path) = scratch("resident.lmap");
    let hd = header(Basis::IsoHaar { n: 8 }, 64, 64, Channels::Rgb, 1024, None);
    let p = hd.covered_pixels();
    let mut r = rng(9);
    let maps: Maps = (0..hd.lightmap_count())
        .map(|_| (0..p * 3).map(|_| r.random_range(-1.0f32..1.0)).collect())
        .collect();
    write(&path, &hd, &LmapWriteOptions { codec: Codec::F32, ..Default::default() }, &maps);
    let file_kb = std::fs::metadata(&path).unwrap().len() / 1024;
    // SAFETY: the test owns the file and does not modify it while mapped.
    #[allow(unsafe_code)]
    let mapped = unsafe { LmapReader::open_mmap(&path) }.unwrap();
    assert!(mapped.is_mapped());
    let view = mapped.block(3, 1);
    let mut before = vec![0.0; view.pixels() * 3];
    view.decode_into(&mut before);
    let mut out = vec![0.0; p * 3];
    for (k, map) in maps.iter().enumerate() {
        mapped.read_lightmap_into(k, &mut out).unwrap();
        assert_eq!(&out, map);
    }
    let resident = mapped_resident_kb(&path);
    assert!(resident * 10 > file_kb * 9, "{resident} of {file_kb} kB resident after reading all");
    mapped.release_resident().unwrap();
    let released = mapped_resident_kb(&path);
    assert!(released * 20 < file_kb, "{released} of {file_kb} kB resident after the release");
    let mut after = vec![0.0; before.len()];
    view.decode_into(&mut after);
    assert_eq!(before, after);
    mapped.verify().unwrap();
    let verified = mapped_resident_kb(&path);
    assert!(verified * 20 < file_kb, "{verified} of {file_kb} kB resident after verify");
    // In memory, releasing is a no-op.
    let in_memory = LmapReader::open(&path).unwrap();
    assert!(!in_memory.is_mapped());
    in_memory.release_resident().unwrap();
    in_memory.read_lightmap_into(5, &mut out).unwrap();
    assert_eq!(out, maps[5]);
}
