//! Tests of the `.lmap` format as a whole (every encoding written and read back through every reader), and the
//! fixtures the writer's and the reader's own tests share.

use proptest::prelude::*;
use rand::RngExt;

use std::path::Path;

use super::writer::qmax;
use super::*;
use crate::testutil::{rng, scratch};
use crate::types::{Channels, Mask};
use crate::wire;
use half::f16;

/// Lightmaps as `[k][covered pixel][channel]`.
pub(super) type Maps = Vec<Vec<f32>>;

pub(super) fn write(
    path: &Path,
    header: &LmapHeader,
    options: &LmapWriteOptions,
    maps: &Maps,
) -> LmapSummary {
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
pub(super) fn random_maps(seed: u64, m: usize, p: usize, c: usize, density: f64) -> Maps {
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

pub(super) fn header(
    m_basis: Basis,
    w: u32,
    h: u32,
    c: Channels,
    bp: u32,
    mask: Option<Mask>,
) -> LmapHeader {
    let m = m_basis.coefficient_count().unwrap() as usize;
    let mut hd =
        LmapHeader::new(m_basis, w, h, c, bp, (0..m).map(|k| 0.01 * (k + 1) as f32).collect());
    hd.mask = mask;
    hd.metadata.insert("scene".into(), "test".into());
    let g = m_basis.light_vector_len().unwrap() as usize;
    hd.light_vectors = (0..m * g).map(|i| ((i * 37 % 101) as f32 - 50.0) / 64.0).collect();
    hd
}

/// Decodes every lightmap through blocks and through `read_lightmap_into`, checking they agree.
pub(super) fn decode_all(r: &LmapReader) -> Maps {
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
pub(super) fn check(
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
                // Checked per lightmap below.
                Codec::Frame(_) => {}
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
        if let Codec::Frame(f) = &options.codec {
            // The budget: L2 error ≤ √(1 + γ) × the lightmap's own f16 rounding error (to summation rounding).
            let f16_sq: f64 =
                map.iter().map(|&v| (f16::from_f32(v).to_f32() as f64 - v as f64).powi(2)).sum();
            prop_assert!(
                err_sq <= (1.0 + f.gamma) * f16_sq * (1.0 + 1e-9) + 1e-300,
                "k {k}: error energy {err_sq:e} above (1 + {}) × {f16_sq:e}",
                f.gamma
            );
        }
        // Norms of the input and counts of the stored.
        for ch in 0..c {
            let l2: f64 =
                map.iter().skip(ch).step_by(c).map(|&v| (v as f64).powi(2)).sum::<f64>().sqrt();
            prop_assert!((rec.l2[ch] as f64 - l2).abs() <= 1e-5 * l2.max(1.0));
        }
        let nnz = got.chunks_exact(c).filter(|p| p.iter().any(|&v| v != 0.0)).count();
        if !matches!(options.codec, Codec::Frame(_)) {
            // (Colour-frame blocks count integers, which the decoded values can only underflow.)
            prop_assert_eq!(rec.nnz, nnz as u64);
        }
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
            let want: Vec<f32> = (0..3 * view.pixels())
                .map(|i| w[i % 3] * dense[(i / 3) * c + if c == 3 { i % 3 } else { 0 }])
                .collect();
            let mut acc = vec![0.0; want.len()];
            crate::BlockSum::new(view.pixels().max(1), crate::Simd::Best).sum_into(
                &[view],
                &[w],
                &mut acc,
            );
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

pub(super) fn arb_codec() -> impl Strategy<Value = (u8, u8, u64)> {
    (0u8..4, 6u8..=8, any::<u64>())
}

pub(super) fn make_options(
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

/// RGB lightmaps with the colour-frame codec: a header with random frames, the plan's coding for `gamma`.
/// `aligned` turns each pixel's values mostly along its frame's e₁ (as real transport's colours are), so that
/// fixed point wins over f16.
pub(super) fn frame_setup(
    seed: u64,
    hd: &mut LmapHeader,
    maps: &mut Maps,
    gamma: f64,
    aligned: bool,
) -> LmapWriteOptions {
    let mut r = rng(seed ^ 0xF4A3);
    hd.colour_frames =
        (0..hd.covered_pixels()).map(|_| crate::block::random_frame_for_tests(&mut r)).collect();
    if aligned {
        for map in maps.iter_mut() {
            for (v, f) in map.chunks_exact_mut(3).zip(&hd.colour_frames) {
                let [e1, e2, n] = f.axes();
                let a = v[0] + v[1] + v[2];
                for c in 0..3 {
                    v[c] = a * e1[c] + 0.02 * v[1] * e2[c] + 0.001 * v[2] * n[c];
                }
            }
        }
    }
    let mut plan = FramePlan::new(hd.lightmap_count());
    for b in 0..hd.block_count() {
        let range = hd.block_range(b);
        for (k, map) in maps.iter().enumerate() {
            plan.add_block(
                k,
                &map[3 * range.start..3 * range.end],
                &hd.colour_frames[range.clone()],
            );
        }
    }
    LmapWriteOptions {
        codec: Codec::Frame(plan.coding(gamma)),
        sparsity: Sparsity::Auto,
        zero_threshold: 0.0,
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// The colour-frame codec round-trips through every reader within its budget (L2 error ≤ √(1 + γ) × f16's
    /// per lightmap), for lightmaps of every scale, sizes, masks and block sizes (short last blocks included).
    #[test]
    fn colour_frame_lightmaps_stay_within_their_budget(
        seed in any::<u64>(),
        w in 1u32..50,
        h in 1u32..12,
        bp in prop_oneof![1u32..100, 250u32..1100],
        masked in any::<bool>(),
        density in prop_oneof![Just(1.0), 0.0f64..1.0],
        gamma in prop_oneof![Just(0.5f64), 0.0f64..2.0],
        scale_spread in 0.0f32..20.0,
        aligned in any::<bool>(),
    ) {
        let (_d, path) = scratch("f.lmap");
        let mut r = rng(seed);
        let mask = masked.then(|| {
            let m = Mask::from_fn(w, h, |_, _| r.random_bool(0.7));
            if m.covered_count() == 0 { Mask::all(w, h) } else { m }
        });
        let mut hd = header(Basis::Sh { order: 2 }, w, h, Channels::Rgb, bp, mask);
        let mut maps = random_maps(seed, hd.lightmap_count(), hd.covered_pixels(), 3, density);
        // Lightmaps of very different scales, and pixels of very different scales within each.
        for (k, map) in maps.iter_mut().enumerate() {
            for (i, v) in map.iter_mut().enumerate() {
                *v *= 2f32.powf(-scale_spread * (((i / 3) * 7 + k) % 11) as f32 / 10.0);
            }
        }
        let options = frame_setup(seed, &mut hd, &mut maps, gamma, aligned);
        let summary = write(&path, &hd, &options, &maps);
        prop_assert_eq!(summary.file_bytes, std::fs::metadata(&path).unwrap().len());
        check(&path, &hd, &options, &maps)?;
    }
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
        basis in prop_oneof![
            Just(Basis::Sh { order: 2 }),
            Just(Basis::IsoHaar { n: 1 }),
            Just(Basis::CubeHaar { n: 2 }),
            Just(Basis::Pca { grid: PcaGrid::Isocube, n: 3, rank: 5 }),
            Just(Basis::Pca { grid: PcaGrid::Cubemap, n: 1, rank: 6 }),
            Just(Basis::OctaHaar { n: 4 }),
            Just(Basis::HealpixHaar { nside: 2 }),
        ],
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

pub(super) fn small_file() -> (LmapHeader, Maps, Vec<u8>) {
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

/// A PCA set (isocube n = 2, K = 3: G = 24 values per light vector) over a masked 9×3 RGB image.
pub(super) fn pca_file() -> (LmapHeader, Vec<u8>) {
    let (_d, path) = scratch("pca.lmap");
    let hd = header(
        Basis::Pca { grid: PcaGrid::Isocube, n: 2, rank: 3 },
        9,
        3,
        Channels::Rgb,
        8,
        Some(Mask::from_fn(9, 3, |x, _| x != 4)),
    );
    let maps = random_maps(7, 3, hd.covered_pixels(), 3, 0.6);
    write(&path, &hd, &LmapWriteOptions::default(), &maps);
    (hd, std::fs::read(&path).unwrap())
}

/// The PCA section: after the index table at the next multiple of 64, K·G f32 values, the payload after it;
/// other bases keep the layout they always had.
#[test]
fn pca_light_vectors_sit_between_the_index_and_the_payload() {
    let (hd, bytes) = pca_file();
    let (coeff, index, data) =
        (field_u64(&bytes, 88), field_u64(&bytes, 96), field_u64(&bytes, 104));
    assert_eq!(&bytes[28..36], &[3, 0, 0, 0, 2, 0, 0, 0]);
    assert_eq!(index, coeff + 64 * 3);
    let vectors = (index + 32 * 3 * hd.block_count() as u64).next_multiple_of(64);
    assert_eq!(data, (vectors + 4 * 3 * 24).next_multiple_of(64));
    let v = vectors as usize;
    assert_eq!(&bytes[v..v + 4], &hd.light_vectors[0].to_le_bytes());
    let r = LmapReader::from_bytes(&bytes).unwrap();
    assert_eq!(r.header(), &hd);
    assert_eq!(r.header().light_vectors.len(), 72);
    // The same set without vectors (SH, M = 1 … 4) has no such section.
    let sh = header(Basis::Sh { order: 0 }, 3, 1, Channels::Mono, 2, None);
    assert!(sh.light_vectors.is_empty());
}

/// The writer refuses PCA headers whose vectors do not fit the basis, are not finite, or whose rank is not in
/// 1..=6n², and vectors on a basis that has none.
#[test]
fn pca_headers_are_validated_by_the_writer() {
    let (_d, path) = scratch("bad.lmap");
    let good =
        header(Basis::Pca { grid: PcaGrid::Cubemap, n: 1, rank: 2 }, 4, 1, Channels::Mono, 4, None);
    let mut short = good.clone();
    short.light_vectors.pop();
    let mut nan = good.clone();
    nan.light_vectors[5] = f32::NAN;
    let mut rank = good.clone();
    rank.basis = Basis::Pca { grid: PcaGrid::Cubemap, n: 1, rank: 7 };
    let mut zero = good.clone();
    zero.basis = Basis::Pca { grid: PcaGrid::Cubemap, n: 0, rank: 2 };
    let mut extra = header(Basis::Sh { order: 0 }, 4, 1, Channels::Mono, 4, None);
    extra.light_vectors = vec![1.0];
    for (what, hd) in
        [("short", short), ("nan", nan), ("rank", rank), ("n = 0", zero), ("extra", extra)]
    {
        let err = LmapWriter::create(&path, &hd, &LmapWriteOptions::default()).err();
        assert!(matches!(err, Some(crate::Error::Argument { .. })), "{what}: {err:?}");
    }
    LmapWriter::create(&path, &good, &LmapWriteOptions::default()).unwrap();
}

/// The octahedral Haar basis is kind 5 with n as its parameter and M = n²; the writer refuses and the reader
/// rejects a resolution that is not a power of two.
#[test]
fn octahedral_haar_is_kind_5_with_m_n_squared() {
    let (_d, path) = scratch("octa.lmap");
    let hd = header(Basis::OctaHaar { n: 4 }, 5, 2, Channels::Mono, 4, None);
    assert_eq!(hd.lightmap_count(), 16);
    let maps = random_maps(3, 16, hd.covered_pixels(), 1, 0.5);
    write(&path, &hd, &LmapWriteOptions::default(), &maps);
    let mut bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[28..36], &[5, 0, 0, 0, 4, 0, 0, 0]);
    assert_eq!(field_u64(&bytes, 40), 16);
    assert_eq!(LmapReader::from_bytes(&bytes).unwrap().header(), &hd);
    let mut odd = hd.clone();
    odd.basis = Basis::OctaHaar { n: 3 };
    let err = LmapWriter::create(&path, &odd, &LmapWriteOptions::default()).err();
    assert!(matches!(err, Some(crate::Error::Argument { .. })), "{err:?}");
    patch(&mut bytes, 32, &3u32.to_le_bytes());
    assert!(LmapReader::from_bytes(&bytes).is_err());
}

/// The HEALPix Haar basis is kind 6 with Nside as its parameter and M = 12·Nside²; the writer refuses and the
/// reader rejects an Nside that is not a power of two.
#[test]
fn healpix_haar_is_kind_6_with_m_twelve_nside_squared() {
    let (_d, path) = scratch("healpix.lmap");
    let hd = header(Basis::HealpixHaar { nside: 2 }, 5, 2, Channels::Mono, 4, None);
    assert_eq!(hd.lightmap_count(), 48);
    let maps = random_maps(3, 48, hd.covered_pixels(), 1, 0.5);
    write(&path, &hd, &LmapWriteOptions::default(), &maps);
    let mut bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[28..36], &[6, 0, 0, 0, 2, 0, 0, 0]);
    assert_eq!(field_u64(&bytes, 40), 48);
    assert_eq!(LmapReader::from_bytes(&bytes).unwrap().header(), &hd);
    let mut odd = hd.clone();
    odd.basis = Basis::HealpixHaar { nside: 3 };
    let err = LmapWriter::create(&path, &odd, &LmapWriteOptions::default()).err();
    assert!(matches!(err, Some(crate::Error::Argument { .. })), "{err:?}");
    patch(&mut bytes, 32, &3u32.to_le_bytes());
    assert!(LmapReader::from_bytes(&bytes).is_err());
    let mut kind7 = std::fs::read(&path).unwrap();
    patch(&mut kind7, 28, &7u32.to_le_bytes());
    assert!(LmapReader::from_bytes(&kind7).is_err());
}

pub(super) fn field_u64(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().unwrap())
}

/// Rewrites bytes before the payload and fixes the header checksum.
pub(super) fn patch(bytes: &mut [u8], offset: usize, value: &[u8]) {
    bytes[offset..offset + value.len()].copy_from_slice(value);
    let end = (field_u64(bytes, 104) as usize).min(bytes.len());
    let crc = wire::header_crc(&bytes[..end]);
    bytes[124..128].copy_from_slice(&crc.to_le_bytes());
}

/// The frame codec's arguments are checked before anything is written, and a plan of other values than those
/// written fails `finish` (the budget would not hold): no file appears.
#[test]
fn bad_colour_frame_writes_are_errors_and_write_nothing() {
    let (_d, path) = scratch("w.lmap");
    let mut hd = header(Basis::Sh { order: 1 }, 8, 4, Channels::Rgb, 16, None);
    let mut maps = random_maps(1, 4, hd.covered_pixels(), 3, 1.0);
    let options = frame_setup(1, &mut hd, &mut maps, 0.5, true);
    let is_argument = |e: &crate::Error| matches!(e, crate::Error::Argument { .. });
    // No frames in the header, frames in a grey header, a frame that is not orthonormal.
    let mut no_frames = hd.clone();
    no_frames.colour_frames.clear();
    assert!(LmapWriter::create(&path, &no_frames, &options).is_err_and(|e| is_argument(&e)));
    let mut grey = header(Basis::Sh { order: 1 }, 8, 4, Channels::Mono, 16, None);
    grey.colour_frames = hd.colour_frames.clone();
    assert!(
        LmapWriter::create(&path, &grey, &LmapWriteOptions::default())
            .is_err_and(|e| is_argument(&e))
    );
    let mut skewed = hd.clone();
    skewed.colour_frames[3].n = skewed.colour_frames[3].e1;
    assert!(LmapWriter::create(&path, &skewed, &options).is_err_and(|e| is_argument(&e)));
    // Codings of the wrong length or with bad values.
    let Codec::Frame(good) = &options.codec else { unreachable!() };
    for bad in [
        FrameCoding { steps: vec![0.1; 3], ..good.clone() },
        FrameCoding { gamma: f64::NAN, ..good.clone() },
        FrameCoding { steps: vec![f32::INFINITY; 4], ..good.clone() },
        FrameCoding { f16_energy: vec![-1.0; 4], ..good.clone() },
    ] {
        let o = LmapWriteOptions { codec: Codec::Frame(bad), ..options.clone() };
        assert!(LmapWriter::create(&path, &hd, &o).is_err_and(|e| is_argument(&e)));
    }
    // Values other than the plan's: `finish` refuses, and nothing is left at the path.
    let mut w = LmapWriter::create(&path, &hd, &options).unwrap();
    for b in 0..hd.block_count() {
        let r = hd.block_range(b);
        for (k, map) in maps.iter().enumerate() {
            let v: Vec<f32> = map[3 * r.start..3 * r.end].iter().map(|x| x * 1.5).collect();
            w.write_block(k, b, &v).unwrap();
        }
    }
    assert!(w.finish().is_err_and(|e| is_argument(&e)));
    assert!(!path.exists());
}
