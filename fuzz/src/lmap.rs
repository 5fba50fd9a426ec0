//! The `.lmap` targets: `lmap_file` (a flag byte, then a file whose checksums the body may recompute) and
//! `lmap_roundtrip` (valid lightmaps from fuzz-chosen parameters, written both ways, read back, then damaged),
//! and their seeds.

use std::path::Path;

use arbitrary::{Result as AResult, Unstructured};
use iai_io::{
    Basis, BlockEncoding, BlockSum, Channels, Codec, ColourFrame, Error, FramePlan, LmapHeader,
    LmapReader, LmapWriteOptions, LmapWriter, PcaGrid, QuantScale, Quantization, ReadOptions, Simd,
    Sparsity, f16,
};

use super::common::{
    arb_channels, arb_mask, arb_metadata, arb_sample, entries, flagged, prepare, pseudo_bytes,
    put_u32, same, scratch, u32_at, u64_at,
};

/// The byte offset of `data_offset` in the fixed header of `.lmap` files.
pub(crate) const LMAP_DATA_OFFSET_FIELD: usize = 104;

/// Recomputes the checksum of every `.lmap` index entry whose payload lies inside the file.
pub(crate) fn fix_lmap_block_crcs(bytes: &mut [u8]) {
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
    let mut sum = BlockSum::new(r.header().block_pixels as usize, Simd::Best);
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
            // The renderer's kernels on the unverified block (they must not panic), weight 1 in every channel.
            let mut rgb = vec![0.0; 3 * view.pixels()];
            sum.sum_into(&[view], &[[1.0; 3]], &mut rgb);
            let verified = r.verify_block(k, b);
            if verified.is_ok() {
                // With valid indices, summing one block with weight 1 is decoding (grey blocks in all three).
                for (i, &a) in rgb.iter().enumerate() {
                    let d = dense[(i / 3) * c + if c == 3 { i % 3 } else { 0 }];
                    assert!(
                        same(a, 0.0 + d),
                        "lightmap {k} block {b} value {i}: summed {a}, decoded {d}"
                    );
                }
            } else {
                lightmap_ok = false;
            }
            map[range.start * c..range.end * c].copy_from_slice(&dense);
        }
        // Whole-lightmap verification also counts `nnz` over the decoded blocks, so it can fail where every
        // block verifies; it never passes where a block does not.
        let whole = r.verify_lightmap(k).is_ok();
        assert!(
            !whole || lightmap_ok,
            "verify_lightmap passes over a failing block of lightmap {k}"
        );
        lightmap_ok = whole;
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
            let (maps, blocks_ok) = exercise_lmap(r);
            // Whole lightmaps are verified too: `nnz` is checked against the decoded blocks.
            let all_ok = blocks_ok && r.verify().is_ok();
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
/// (`decode_into`, the kernels of `BlockSum`); the full reader fails exactly when some block fails `verify_block`;
/// accumulation equals decoding for verified blocks; a valid file re-written losslessly reads back equal.
pub fn lmap_file(data: &[u8]) {
    let Some(bytes) = prepare(data, fix_lmap_block_crcs, LMAP_DATA_OFFSET_FIELD) else { return };
    let Some((header, maps)) = read_lmap(&bytes) else { return };
    if maps.iter().flatten().any(|v| !v.is_finite()) {
        return; // The writer refuses non-finite values (verification refuses them too).
    }
    let dir = scratch();
    let (again, _) = write_lmap(dir.path(), &header, &LmapWriteOptions::default(), &maps, false)
        .expect("a valid file re-writes");
    let (h2, m2) = read_lmap(&again).expect("the re-written file reads");
    assert_eq!(h2, header);
    assert!(m2.iter().flatten().zip(maps.iter().flatten()).all(|(a, b)| a == b));
}

fn arb_lmap(u: &mut Unstructured<'_>) -> AResult<(LmapHeader, LmapWriteOptions, Vec<Vec<f32>>)> {
    let basis = match u.int_in_range(0..=5u8)? {
        0 => Basis::IsoHaar { n: *u.choose(&[1, 2])? },
        4 => Basis::OctaHaar { n: *u.choose(&[1, 2, 4])? },
        5 => Basis::HealpixHaar { nside: *u.choose(&[1, 2])? },
        1 => Basis::CubeHaar { n: *u.choose(&[1, 2])? },
        2 => Basis::Sh { order: u.int_in_range(0..=3)? },
        _ => {
            let grid = *u.choose(&[PcaGrid::Isocube, PcaGrid::Cubemap])?;
            let n = *u.choose(&[1, 2, 3])?;
            Basis::Pca { grid, n, rank: u.int_in_range(1..=8.min(6 * n * n))? }
        }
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
    // A PCA basis's light vectors: finite values (the section the reader checks for NaN and ±∞).
    let g = basis.light_vector_len().unwrap_or(0) as usize;
    header.light_vectors = (0..m * g)
        .map(|_| Ok(f32::from(u.arbitrary::<i16>()?) / 4096.0))
        .collect::<AResult<_>>()?;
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
    let codec = match u.int_in_range(0..=3u8)? {
        0 => Codec::F32,
        1 => Codec::F16,
        // The colour-frame codec (RGB only): fuzz-chosen orthonormal frames, the plan's steps over the maps.
        3 if header.channels == Channels::Rgb => {
            header.colour_frames =
                (0..header.covered_pixels()).map(|_| arb_frame(u)).collect::<AResult<_>>()?;
            let mut plan = FramePlan::new(m);
            for b in 0..header.block_count() {
                let r = header.block_range(b);
                for (k, map) in maps.iter().enumerate() {
                    plan.add_block(
                        k,
                        &map[3 * r.start..3 * r.end],
                        &header.colour_frames[r.clone()],
                    );
                }
            }
            Codec::Frame(plan.coding(*u.choose(&[0.0, 0.5, 2.0])?))
        }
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

/// An orthonormal colour frame from a fuzz-chosen unit quaternion (its rotation's first and third columns).
fn arb_frame(u: &mut Unstructured<'_>) -> AResult<ColourFrame> {
    let q: [f64; 4] = std::array::from_fn(|_| 0.0);
    let mut q = q;
    for x in &mut q {
        *x = f64::from(u.arbitrary::<i16>()?) + 0.5;
    }
    let l = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    let [w, x, y, z] = q.map(|v| v / l);
    let e1 = [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + w * z), 2.0 * (x * z - w * y)];
    let n = [2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)];
    Ok(ColourFrame { e1: e1.map(|v| v as f32), n: n.map(|v| v as f32) })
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
        || (matches!(options.codec, Codec::F16 | Codec::Frame(_))
            && values().any(|&v| v.abs() > 65504.0 && v.abs() > options.zero_threshold));
    let written = write_lmap(dir.path(), &header, &options, &maps, false);
    let tiled = write_lmap(dir.path(), &header, &options, &maps, true);
    let (bytes, summary) = match (written, tiled) {
        (Ok((a, s)), Ok((b, t))) => {
            assert!(a == b, "write_block and write_tile wrote different files");
            assert_eq!(s, t);
            (a, s)
        }
        // A fuzz-chosen metadata key may be a registered one with a value outside its grammar.
        (Err(Error::MetadataValue { .. }), Err(Error::MetadataValue { .. })) => return,
        (Err(a), Err(b)) => {
            if header.covered_pixels() == 0 {
                assert!(matches!(a, Error::Argument { .. }), "{a}");
                return;
            }
            assert!(bad, "the writer rejected valid values: {a}");
            // The frame codec's plan has a non-finite energy for non-finite values, refused at `create`.
            let frame = matches!(options.codec, Codec::Frame(_));
            assert!(
                matches!(a, Error::BadSample { .. })
                    || (frame && matches!(a, Error::Argument { .. })),
                "{a}"
            );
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
                Codec::Quantized(_) | Codec::Frame(_) => {}
            }
            max_err = max_err.max((s - v).abs());
        }
        assert!(
            max_err <= rec.max_abs_error,
            "lightmap {k}: measured error {max_err} above the recorded {}",
            rec.max_abs_error
        );
        let nnz = stored.chunks_exact(c).filter(|px| px.iter().any(|&v| v != 0.0)).count();
        if let Codec::Frame(f) = &options.codec {
            // Colour-frame pixels count by their integers, whose products may underflow; and the budget holds.
            assert!(rec.nnz >= nnz as u64, "lightmap {k} nnz");
            let err: f64 =
                input.iter().zip(stored).map(|(&v, &s)| (s as f64 - v as f64).powi(2)).sum();
            let f16: f64 =
                input.iter().map(|&v| (f16::from_f32(v).to_f32() as f64 - v as f64).powi(2)).sum();
            assert!(err <= (1.0 + f.gamma) * f16 * (1.0 + 1e-9) + 1e-300, "lightmap {k} budget");
        } else {
            assert_eq!(rec.nnz, nnz as u64, "lightmap {k} nnz");
            assert_eq!(rec.is_zero(), nnz == 0, "lightmap {k} zero flag");
        }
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

/// The seeds of `lmap_file`: valid files from the writer behind flag byte 3 (recompute both checksums).
pub(crate) fn file_seeds() -> Vec<Vec<u8>> {
    let dir = scratch();
    (0..24)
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
            write_lmap(dir.path(), &header, &options, &maps, false).ok().map(|(b, _)| flagged(3, b))
        })
        .collect()
}

/// Two small valid quantized files (per-block and per-lightmap steps) behind their flag byte: seeds for the
/// rules only quantized blocks have.
pub(crate) fn quantized_seeds() -> Vec<Vec<u8>> {
    let dir = scratch();
    let header =
        LmapHeader::new(Basis::CubeHaar { n: 1 }, 9, 3, iai_io::Channels::Rgb, 8, vec![0.5; 6]);
    let n = header.covered_pixels() * 3;
    let maps: Vec<Vec<f32>> =
        (0..6).map(|k| (0..n).map(|i| ((i * 7 + k * 3) % 11) as f32 - 5.0).collect()).collect();
    [QuantScale::PerBlock, QuantScale::PerLightmap(vec![5.0; 6])]
        .into_iter()
        .filter_map(|scale| {
            let options = LmapWriteOptions {
                codec: Codec::Quantized(Quantization { bits: 8, scale, seed: 1 }),
                sparsity: Sparsity::Auto,
                zero_threshold: 0.0,
            };
            write_lmap(dir.path(), &header, &options, &maps, false).ok().map(|(b, _)| flagged(3, b))
        })
        .collect()
}
