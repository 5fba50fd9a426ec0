//! Tests of the `.lmap` format.

use proptest::prelude::*;
use rand::RngExt;

use super::*;
use crate::testutil::{dir_entries, hex_dump, rng, scratch};

/// Lightmaps as `[k][covered pixel][channel]`.
type Maps = Vec<Vec<f32>>;

fn write(path: &Path, header: &LmapHeader, options: &LmapWriteOptions, maps: &Maps) -> LmapSummary {
    let mut w = LmapWriter::create(path, header, options).unwrap();
    let c = header.channels.count();
    for b in 0..header.block_count() {
        let r = header.block_range(b);
        for (k, map) in maps.iter().enumerate() {
            w.write_block(k, b, &map[r.start * c..r.end * c]).unwrap();
        }
    }
    w.finish().unwrap()
}

/// Random lightmaps where each pixel is non-zero with probability `density`, and a few lightmaps are all zero.
fn random_maps(seed: u64, m: usize, p: usize, c: usize, density: f64) -> Maps {
    let mut r = rng(seed);
    (0..m)
        .map(|k| {
            let zero = k % 5 == 3;
            let mut v = vec![0.0; p * c];
            for px in v.chunks_exact_mut(c) {
                if !zero && r.random_bool(density) {
                    for x in px.iter_mut() {
                        *x = r.random_range(-3.0f32..3.0);
                    }
                }
            }
            v
        })
        .collect()
}

fn header(m_basis: Basis, w: u32, h: u32, c: Channels, bp: u32, mask: Option<Mask>) -> LmapHeader {
    let m = m_basis.coefficient_count().unwrap() as usize;
    let mut hd =
        LmapHeader::new(m_basis, w, h, c, bp, (0..m).map(|k| 0.01 * (k + 1) as f32).collect());
    hd.mask = mask;
    hd.metadata.insert("scene".into(), "test".into());
    hd
}

/// Decodes every lightmap through blocks and through `read_lightmap_into`, checking they agree.
fn decode_all(r: &LmapReader) -> Maps {
    let n = r.covered_pixels() * r.channels();
    (0..r.lightmap_count())
        .map(|k| {
            let mut out = vec![f32::NAN; n];
            r.read_lightmap_into(k, &mut out).unwrap();
            out
        })
        .collect()
}

/// Checks a written file against its input under `options`, through all readers.
fn check(
    path: &Path,
    header: &LmapHeader,
    options: &LmapWriteOptions,
    maps: &Maps,
) -> Result<(), TestCaseError> {
    let bytes = std::fs::read(path).unwrap();
    // SAFETY: the test owns the file and does not modify it while mapped.
    #[allow(unsafe_code)]
    let mapped = unsafe { LmapReader::open_mmap(path) }.unwrap();
    mapped.verify().unwrap();
    let readers =
        [LmapReader::from_bytes(&bytes).unwrap(), LmapReader::open(path).unwrap(), mapped];
    let first = decode_all(&readers[0]);
    for r in &readers {
        prop_assert_eq!(r.header(), header);
        prop_assert_eq!(&decode_all(r), &first);
    }
    let r = &readers[0];
    let c = header.channels.count();
    let t = options.zero_threshold;
    for (k, (map, got)) in maps.iter().zip(&first).enumerate() {
        let rec = r.coefficient(k);
        prop_assert_eq!(rec.support_solid_angle, header.support_solid_angles[k]);
        let mut max_err = 0f32;
        let mut err_sq = 0f64;
        for (&v, &g) in map.iter().zip(got) {
            let want_exact = if v.abs() <= t { 0.0 } else { v };
            match &options.codec {
                Codec::F32 => prop_assert_eq!(g, want_exact),
                Codec::F16 => prop_assert_eq!(g, f16::from_f32(want_exact).to_f32()),
                Codec::Quantized(q) => {
                    let step = match &q.scale {
                        QuantScale::PerBlock => f32::INFINITY,
                        QuantScale::PerLightmap(a) => a[k] / qmax(q.bits),
                    };
                    if step.is_finite() {
                        prop_assert!(
                            (g - want_exact).abs() <= step * 1.0001 + 1e-6,
                            "k {k}: {g} vs {v}, step {step}"
                        );
                    }
                }
            }
            max_err = max_err.max((g - v).abs());
            err_sq += ((g - v) as f64).powi(2);
        }
        // Recorded errors are the errors of what was stored.
        prop_assert!(
            (rec.max_abs_error - max_err).abs() <= 1e-6 * max_err.max(1.0),
            "k {k}: {} vs {max_err}",
            rec.max_abs_error
        );
        prop_assert!((rec.l2_error as f64 - err_sq.sqrt()).abs() <= 1e-5 * err_sq.sqrt().max(1.0));
        // Norms of the input and counts of the stored.
        for ch in 0..c {
            let l2: f64 =
                map.iter().skip(ch).step_by(c).map(|&v| (v as f64).powi(2)).sum::<f64>().sqrt();
            prop_assert!((rec.l2[ch] as f64 - l2).abs() <= 1e-5 * l2.max(1.0));
        }
        let nnz = got.chunks_exact(c).filter(|p| p.iter().any(|&v| v != 0.0)).count();
        prop_assert_eq!(rec.nnz, nnz as u64);
        prop_assert_eq!(rec.is_zero(), nnz == 0);
        let max_abs = map.iter().fold(0f32, |a, v| a.max(v.abs()));
        prop_assert_eq!(rec.max_abs, max_abs);
        // Per block: the view's accumulate equals the weighted decode, and the view matches the entry.
        for b in 0..r.block_count() {
            let view = r.block(k, b);
            let e = r.entry(k, b);
            prop_assert_eq!(view.is_zero(), e.encoding() == BlockEncoding::Zero);
            let dense = view.to_dense();
            let range = r.block_range(b);
            prop_assert_eq!(&dense[..], &got[range.start * c..range.end * c]);
            if e.encoding() == BlockEncoding::QuantizedI8 {
                prop_assert!(e.scale > 0.0);
                for (&g, &v) in dense.iter().zip(&map[range.start * c..range.end * c]) {
                    let v = if v.abs() <= t { 0.0 } else { v };
                    prop_assert!(
                        (g - v).abs() <= e.scale * 1.0001,
                        "k {k} block {b}: {g} vs {v}, step {}",
                        e.scale
                    );
                }
            }
            let w = [0.75f32, -1.5, 2.0];
            let mut acc: Vec<f32> = (0..dense.len()).map(|i| i as f32 * 0.1).collect();
            let mut want = acc.clone();
            for (i, (a, d)) in want.iter_mut().zip(&dense).enumerate() {
                *a += w[i % c] * d;
            }
            view.accumulate_into(w, &mut acc);
            for (a, b2) in acc.iter().zip(&want) {
                prop_assert!(
                    (a - b2).abs() <= 1e-5 * b2.abs().max(1.0),
                    "k {k} block {b}: {a} vs {b2}"
                );
            }
        }
    }
    Ok(())
}

fn arb_codec() -> impl Strategy<Value = (u8, u8, u64)> {
    (0u8..4, 6u8..=8, any::<u64>())
}

fn make_options(
    kind: u8,
    bits: u8,
    seed: u64,
    sparsity: Sparsity,
    threshold: f32,
    maps: &Maps,
) -> LmapWriteOptions {
    let codec = match kind {
        0 => Codec::F32,
        1 => Codec::F16,
        2 => Codec::Quantized(Quantization { bits, scale: QuantScale::PerBlock, seed }),
        _ => Codec::Quantized(Quantization {
            bits,
            scale: QuantScale::PerLightmap(
                maps.iter().map(|m| m.iter().fold(0f32, |a, v| a.max(v.abs()))).collect(),
            ),
            seed,
        }),
    };
    LmapWriteOptions { codec, sparsity, zero_threshold: threshold }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Every encoding round-trips (exactly, to f16 rounding, or within one quantization step), with random
    /// sparsity, sizes, masks, block sizes (u8 and u16 indices) and thresholds.
    #[test]
    fn lightmaps_round_trip(
        seed in any::<u64>(),
        w in 1u32..40,
        h in 1u32..12,
        rgb in any::<bool>(),
        big_blocks in any::<bool>(),
        bp in 1u32..100,
        masked in any::<bool>(),
        density in prop_oneof![Just(0.0), Just(1.0), 0.0f64..1.0],
        codec in arb_codec(),
        sparsity in prop_oneof![Just(Sparsity::Dense), Just(Sparsity::Sparse), Just(Sparsity::Auto)],
        threshold in prop_oneof![Just(0.0f32), 0.0f32..1.0],
        basis in prop_oneof![Just(Basis::Sh { order: 2 }), Just(Basis::IsoHaar { n: 1 }), Just(Basis::CubeHaar { n: 2 })],
    ) {
        let (_d, path) = scratch("p.lmap");
        let mut r = rng(seed);
        let mask = masked.then(|| {
            let m = Mask::from_fn(w, h, |_, _| r.random_bool(0.7));
            if m.covered_count() == 0 { Mask::all(w, h) } else { m }
        });
        let c = if rgb { Channels::Rgb } else { Channels::Mono };
        let bp = if big_blocks { 257 + bp * 3 } else { bp };
        let hd = header(basis, w, h, c, bp, mask);
        let maps = random_maps(seed, hd.lightmap_count(), hd.covered_pixels(), c.count(), density);
        let options = make_options(codec.0, codec.1, codec.2, sparsity, threshold, &maps);
        let summary = write(&path, &hd, &options, &maps);
        prop_assert_eq!(summary.file_bytes, std::fs::metadata(&path).unwrap().len());
        check(&path, &hd, &options, &maps)?;
    }
}

#[test]
fn write_tile_equals_write_block() {
    let (_d, path) = scratch("a.lmap");
    let (_d2, path2) = scratch("b.lmap");
    let hd = header(Basis::IsoHaar { n: 4 }, 30, 20, Channels::Rgb, 256, None);
    let m = hd.lightmap_count();
    let maps = random_maps(9, m, hd.covered_pixels(), 3, 0.3);
    let options = make_options(2, 7, 42, Sparsity::Auto, 0.0, &maps);
    write(&path, &hd, &options, &maps);
    let mut w = LmapWriter::create(&path2, &hd, &options).unwrap();
    for b in 0..hd.block_count() {
        let r = hd.block_range(b);
        let mut tile = vec![0.0; r.len() * 3 * m];
        for (k, map) in maps.iter().enumerate() {
            for (q, v) in map[r.start * 3..r.end * 3].iter().enumerate() {
                tile[q * m + k] = *v;
            }
        }
        w.write_tile(b, &tile).unwrap();
    }
    w.finish().unwrap();
    assert_eq!(
        std::fs::read(&path).unwrap(),
        std::fs::read(&path2).unwrap(),
        "same bytes, same seed"
    );
}

#[test]
fn quantized_dither_is_unbiased_and_seeded() {
    let (_d, path) = scratch("q.lmap");
    let hd = header(Basis::Sh { order: 0 }, 4096, 1, Channels::Mono, 4096, None);
    let maps = vec![vec![0.3f32; 4096]];
    let mut max = maps.clone();
    max[0][0] = 1.0;
    let options = make_options(3, 6, 1, Sparsity::Auto, 0.0, &max);
    write(&path, &hd, &options, &max);
    let r = LmapReader::open(&path).unwrap();
    let got = decode_all(&r);
    let mean: f64 = got[0][1..].iter().map(|&v| v as f64).sum::<f64>() / 4095.0;
    // Step 1/31: plain rounding would give 9/31 = 0.2903; dithering averages to 0.3.
    assert!((mean - 0.3).abs() < 0.002, "mean {mean}");
    let _ = maps;
    let first = std::fs::read(&path).unwrap();
    write(&path, &hd, &options, &max);
    assert_eq!(std::fs::read(&path).unwrap(), first);
}

#[test]
fn golden_header_bytes() {
    let (_d, path) = scratch("g.lmap");
    let mut hd = LmapHeader::new(Basis::Sh { order: 0 }, 3, 1, Channels::Mono, 2, vec![12.5]);
    hd.metadata.insert("k".into(), "v".into());
    write(&path, &hd, &LmapWriteOptions::default(), &vec![vec![1.0, 0.0, 0.0]]);
    let bytes = std::fs::read(&path).unwrap();
    expect_test::expect![[r#"
        0000: 89 4c 4d 50 0d 0a 1a 0a 0d 0c 0b 0a 01 00 00 00
        0010: 03 00 00 00 01 00 00 00 01 00 00 00 02 00 00 00
        0020: 00 00 00 00 02 00 00 00 01 00 00 00 00 00 00 00
        0030: 03 00 00 00 00 00 00 00 02 00 00 00 00 00 00 00
        0040: 01 00 00 00 00 00 00 00 05 00 00 00 00 00 00 00
        0050: 00 00 00 00 00 00 00 00 c0 00 00 00 00 00 00 00
        0060: 00 01 00 00 00 00 00 00 40 01 00 00 00 00 00 00
        0070: 80 01 00 00 00 00 00 00 00 00 00 00 b9 df 6d a9
        0080: 01 01 6b 01 76 00 00 00 00 00 00 00 00 00 00 00
        0090: 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00
        00a0: 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00
        00b0: 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00
        00c0: 00 00 48 41 00 00 00 00 00 00 80 3f 00 00 00 00
        00d0: 00 00 00 00 00 00 80 3f 00 00 00 00 00 00 00 00
        00e0: 01 00 00 00 00 00 00 00 08 00 00 00 00 00 00 00
        00f0: 01 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00
        0100: 40 01 00 00 00 00 00 00 08 00 00 00 02 00 00 00
        0110: 01 00 00 00 e6 e4 e3 58 00 00 00 00 00 00 00 00
        0120: 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00
        0130: 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00
        0140: 00 00 80 3f 00 00 00 00 00 00 00 00 00 00 00 00
        0150: 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00
        0160: 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00
        0170: 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00
    "#]]
    .assert_eq(&hex_dump(&bytes));
}

#[test]
fn drop_without_finish_keeps_the_old_file_and_leaves_no_temp() {
    let (dir, path) = scratch("keep.lmap");
    let hd = header(Basis::CubeHaar { n: 2 }, 10, 10, Channels::Mono, 16, None);
    let maps = random_maps(3, 24, 100, 1, 0.5);
    write(&path, &hd, &LmapWriteOptions::default(), &maps);
    let before = std::fs::read(&path).unwrap();
    {
        let mut w = LmapWriter::create(&path, &hd, &LmapWriteOptions::default()).unwrap();
        for (k, map) in maps.iter().enumerate() {
            w.write_block(k, 0, &map[..16]).unwrap();
        }
    }
    assert_eq!(std::fs::read(&path).unwrap(), before);
    assert_eq!(dir_entries(dir.path()), ["keep.lmap"]);
    let mut w = LmapWriter::create(&path, &hd, &LmapWriteOptions::default()).unwrap();
    w.write_block(0, 0, &maps[0][..16]).unwrap();
    assert!(matches!(w.finish(), Err(Error::Argument { .. })));
    assert_eq!(std::fs::read(&path).unwrap(), before);
    assert_eq!(dir_entries(dir.path()), ["keep.lmap"]);
}

#[test]
fn writer_rejects_bad_arguments() {
    let (_d, path) = scratch("bad.lmap");
    let hd = header(Basis::CubeHaar { n: 1 }, 10, 1, Channels::Mono, 4, None);
    let mut w = LmapWriter::create(
        &path,
        &hd,
        &LmapWriteOptions { codec: Codec::F16, ..Default::default() },
    )
    .unwrap();
    assert!(matches!(w.write_block(1, 0, &[0.0; 4]), Err(Error::Argument { .. })), "out of order");
    assert!(matches!(w.write_block(0, 0, &[0.0; 3]), Err(Error::Argument { .. })), "length");
    assert!(matches!(
        w.write_block(0, 0, &[0.0, f32::INFINITY, 0.0, 0.0]),
        Err(Error::BadSample { .. })
    ));
    assert!(matches!(
        w.write_block(0, 0, &[0.0, 1e9, 0.0, 0.0]),
        Err(Error::BadSample { part: Part::Block { lightmap: 0, block: 0 }, .. })
    ));
    w.write_block(0, 0, &[1.0; 4]).unwrap();
    assert_eq!(w.next_block(), (0, 1));

    let mut bad = hd.clone();
    bad.support_solid_angles.pop();
    assert!(LmapWriter::create(&path, &bad, &LmapWriteOptions::default()).is_err());
    let mut bad = hd.clone();
    bad.block_pixels = 0;
    assert!(LmapWriter::create(&path, &bad, &LmapWriteOptions::default()).is_err());
    let mut bad = hd.clone();
    bad.basis = Basis::IsoHaar { n: 3 };
    bad.support_solid_angles = vec![1.0; 54];
    assert!(LmapWriter::create(&path, &bad, &LmapWriteOptions::default()).is_err());
    let q = |bits, scale| LmapWriteOptions {
        codec: Codec::Quantized(Quantization { bits, scale, seed: 0 }),
        ..Default::default()
    };
    assert!(LmapWriter::create(&path, &hd, &q(5, QuantScale::PerBlock)).is_err());
    assert!(LmapWriter::create(&path, &hd, &q(8, QuantScale::PerLightmap(vec![1.0; 5]))).is_err());
    assert!(LmapWriter::create(&path, &hd, &q(8, QuantScale::PerLightmap(vec![-1.0; 6]))).is_err());
}

fn small_file() -> (LmapHeader, Maps, Vec<u8>) {
    let (_d, path) = scratch("s.lmap");
    let hd = header(
        Basis::CubeHaar { n: 1 },
        9,
        3,
        Channels::Rgb,
        8,
        Some(Mask::from_fn(9, 3, |x, _| x != 4)),
    );
    let maps = random_maps(5, 6, hd.covered_pixels(), 3, 0.4);
    write(&path, &hd, &LmapWriteOptions::default(), &maps);
    let bytes = std::fs::read(&path).unwrap();
    (hd, maps, bytes)
}

fn field_u64(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().unwrap())
}

/// Rewrites bytes before the payload and fixes the header checksum.
fn patch(bytes: &mut [u8], offset: usize, value: &[u8]) {
    bytes[offset..offset + value.len()].copy_from_slice(value);
    let end = (field_u64(bytes, 104) as usize).min(bytes.len());
    let crc = wire::header_crc(&bytes[..end]);
    bytes[124..128].copy_from_slice(&crc.to_le_bytes());
}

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
    let mut acc = vec![0.0; 64];
    lazy.block(0, 0).accumulate_into([1.0; 3], &mut acc);
    assert_eq!(acc.iter().sum::<f32>(), 7.0, "the out-of-block index is skipped");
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
                    let mut acc = vec![0.0; v.pixels() * v.channels()];
                    v.accumulate_into([1.0; 3], &mut acc);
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
            keep[e.offset as usize..(e.offset + e.len as u64) as usize].fill(e.len > 0);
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

/// Blocks whose maximum is at or near f32::MAX: the step is capped, every stored value is finite and within the
/// recorded error, and the reader refuses a step whose −128 would decode to −∞.
#[test]
fn quantized_steps_near_f32_max_stay_finite() {
    let (_d, path) = scratch("q.lmap");
    let hd = header(Basis::Sh { order: 0 }, 4, 1, Channels::Mono, 4, None);
    for top in [f32::MAX, f32::MAX.next_down(), -f32::MAX, 127.0 * MAX_QUANT_STEP] {
        let maps = vec![vec![top, 1.0, -top / 3.0, 0.0]];
        for kind in [2, 3] {
            let options = make_options(kind, 8, 7, Sparsity::Auto, 0.0, &maps);
            write(&path, &hd, &options, &maps);
            let r = LmapReader::open(&path).unwrap();
            let got = decode_all(&r);
            let err = r.coefficient(0).max_abs_error;
            assert!(err.is_finite(), "{top:e}, codec {kind}: recorded error {err}");
            for (g, v) in got[0].iter().zip(&maps[0]) {
                assert!(g.is_finite(), "{top:e}, codec {kind}: {v:e} decodes to {g}");
                assert!(
                    ((g - v).abs()) <= err,
                    "{top:e}, codec {kind}: {v:e} → {g:e}, error {err:e}"
                );
            }
        }
    }
    // A crafted step just above the cap.
    let maps = vec![vec![1.0, 0.5, -1.0, 0.0]];
    write(&path, &hd, &make_options(2, 8, 7, Sparsity::Auto, 0.0, &maps), &maps);
    let mut bytes = std::fs::read(&path).unwrap();
    let index_offset = field_u64(&bytes, 96) as usize;
    patch(&mut bytes, index_offset + 24, &MAX_QUANT_STEP.next_up().to_le_bytes());
    let e = LmapReader::from_bytes(&bytes).unwrap_err();
    assert!(matches!(e, Error::Invalid { part: Part::Block { lightmap: 0, block: 0 }, .. }), "{e}");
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
