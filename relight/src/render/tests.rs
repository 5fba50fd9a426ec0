//! Tests of the renderer against an f64 oracle built on iai-io's own decoder, for every encoding, channel count,
//! block size and mask; determinism under reordering; non-finite values; backgrounds; the camera.

use std::path::{Path, PathBuf};

use iai_io::{
    Basis, Channels, Codec, EnvLayout, EnvMap, LmapHeader, LmapReader, LmapWriteOptions,
    LmapWriter, Mask, Orientation, QuantScale, Quantization, ReadOptions, Sparsity,
};
use proptest::prelude::*;
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

use super::*;

/// A lightmap set on disk and the values it was written from (`values[k][p · C + c]`).
struct Set {
    _dir: tempfile::TempDir,
    path: PathBuf,
}

/// The codecs under test: (name, options).
fn codecs() -> Vec<(&'static str, LmapWriteOptions)> {
    let q = |scale| Codec::Quantized(Quantization { bits: 8, scale, seed: 7 });
    let o = |codec, sparsity| LmapWriteOptions { codec, sparsity, zero_threshold: 0.0 };
    vec![
        ("dense f32", o(Codec::F32, Sparsity::Dense)),
        ("dense f16", o(Codec::F16, Sparsity::Dense)),
        ("sparse f32", o(Codec::F32, Sparsity::Sparse)),
        ("sparse f16", o(Codec::F16, Sparsity::Sparse)),
        ("auto f16", o(Codec::F16, Sparsity::Auto)),
        ("quantized per block", o(q(QuantScale::PerBlock), Sparsity::Auto)),
    ]
}

fn write_set(header: &LmapHeader, options: &LmapWriteOptions, values: &[Vec<f32>]) -> Set {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("set.lmap");
    let c = header.channels.count();
    let mut w = LmapWriter::create(&path, header, options).unwrap();
    for b in 0..header.block_count() {
        let r = header.block_range(b);
        for (k, v) in values.iter().enumerate() {
            w.write_block(k, b, &v[r.start * c..r.end * c]).unwrap();
        }
    }
    w.finish().unwrap();
    Set { _dir: dir, path }
}

/// Random lightmaps: per lightmap a density (some all zero) and values spanning six decades.
fn random_values(rng: &mut Pcg64, m: usize, p: usize, c: usize) -> Vec<Vec<f32>> {
    (0..m)
        .map(|_| {
            let density = [0.0, 0.05, 0.3, 1.0][rng.random_range(0..4)];
            let scale = 10f32.powf(rng.random_range(-3.0..3.0));
            let mut v = vec![0.0; p * c];
            for px in v.chunks_exact_mut(c) {
                if rng.random_bool(density) {
                    for x in px.iter_mut() {
                        *x = rng.random_range(-1.0f32..1.0) * scale;
                    }
                }
            }
            v
        })
        .collect()
}

fn random_terms(rng: &mut Pcg64, m: usize, n: usize, grey: bool) -> Vec<Term> {
    (0..n)
        .map(|_| {
            let w = rng.random_range(-10.0f32..10.0);
            let weight = if grey {
                [w; 3]
            } else {
                [w, rng.random_range(-10.0f32..10.0), rng.random_range(0.0f32..1.0)]
            };
            Term { k: rng.random_range(0..m as u32), weight }
        })
        .collect()
}

/// The exact sum of the terms over the lightmaps as iai-io decodes them (f64), and Σ|w·λ| per value.
fn oracle(lmap: &LmapReader, terms: &[Term]) -> (Vec<f64>, Vec<f64>) {
    let (p, c) = (lmap.covered_pixels(), lmap.channels());
    let mut exact = vec![0.0; 3 * p];
    let mut abs = vec![0.0; 3 * p];
    let mut lm = vec![0.0f32; p * c];
    for t in terms {
        lmap.read_lightmap_into(t.k as usize, &mut lm).unwrap();
        for px in 0..p {
            for ch in 0..3 {
                let v = lm[px * c + if c == 3 { ch } else { 0 }] as f64 * t.weight[ch] as f64;
                exact[3 * px + ch] += v;
                abs[3 * px + ch] += v.abs();
            }
        }
    }
    (exact, abs)
}

/// γ_m = m·ε / (1 − m·ε) with ε = 2⁻²⁴.
fn gamma(m: usize) -> f64 {
    let u = m as f64 * f32::EPSILON as f64 / 2.0;
    u / (1.0 - u)
}

/// Checks that the two instruction sets' renders are within twice `BlockSum::rounding_bound` of each other
/// (its products' magnitudes Σ|w'·x| are within a few ε of the oracle's Σ|w·λ|: one more term covers them).
#[track_caller]
fn check_instruction_sets(
    lmap: &LmapReader,
    terms: &[Term],
    best: &[f32],
    baseline: &[f32],
    what: &str,
) {
    let (_, abs) = oracle(lmap, terms);
    let bound = 2.0 * iai_io::BlockSum::rounding_bound(terms.len() + 1);
    for (i, ((&a, &b), &m)) in best.iter().zip(baseline).zip(&abs).enumerate() {
        let d = (a as f64 - b as f64).abs();
        assert!(
            d <= bound * m + 1e-30,
            "{what}, value {i}: {a} vs baseline {b}, {d} > 2γ·Σ|wλ| = {}",
            bound * m
        );
    }
}

#[track_caller]
fn check_against_oracle(lmap: &LmapReader, terms: &[Term], got: &[f32]) {
    let (exact, abs) = oracle(lmap, terms);
    let bound = gamma(terms.len() + 2);
    for (i, ((&g, &e), &a)) in got.iter().zip(&exact).zip(&abs).enumerate() {
        let err = (g as f64 - e).abs();
        // The tiny absolute slack covers f32 underflow of products far below every value in these tests.
        assert!(
            err <= bound * a + 1e-30,
            "value {i}: got {g}, exact {e}, error {err} > γ·Σ|wλ| = {}",
            bound * a
        );
    }
}

fn render(lmap: &LmapReader, terms: &[Term]) -> Vec<f32> {
    render_with(lmap, terms, Simd::Best)
}

fn render_with(lmap: &LmapReader, terms: &[Term], simd: Simd) -> Vec<f32> {
    let r = Renderer::with_options(lmap, RenderOptions { simd, ..RenderOptions::default() });
    let mut out = vec![f32::NAN; r.output_len()];
    r.render_into(terms, &mut out).unwrap();
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// The law: the renderer computes Σ w·λ over the stored lightmaps, for every encoding, grey and colour
    /// lightmaps, u8 and u16 indices, short last blocks and masks, within the summation bound; shuffling the
    /// terms changes no bit, and neither does the kernels' instruction set (the AVX2 build against the
    /// baseline one, on CPUs that have AVX2).
    #[test]
    fn matches_the_exact_sum_for_every_encoding(
        seed in any::<u64>(),
        codec in 0usize..6,
        rgb in any::<bool>(),
        block_pixels in prop::sample::select(vec![1u32, 7, 64, 256, 300, 1000]),
        width in 1u32..40,
        height in 1u32..20,
        masked in any::<bool>(),
        order in 0u32..4,
        n_terms in 0usize..40,
    ) {
        let mut rng = Pcg64::seed_from_u64(seed);
        let mask = masked.then(|| Mask::from_fn(width, height, |x, y| (x * 7 + y * 3) % 5 != 0 || (x, y) == (0, 0)));
        let channels = if rgb { Channels::Rgb } else { Channels::Mono };
        let basis = Basis::Sh { order };
        let m = basis.coefficient_count().unwrap() as usize;
        let mut header = LmapHeader::new(basis, width, height, channels, block_pixels, vec![1.0; m]);
        header.mask = mask;
        let values = random_values(&mut rng, m, header.covered_pixels(), channels.count());
        let (_, options) = &codecs()[codec];
        let set = write_set(&header, options, &values);
        let lmap = LmapReader::open(&set.path).unwrap();
        let grey = rng.random_bool(0.3);
        let mut terms = random_terms(&mut rng, m, n_terms, grey);
        let got = render(&lmap, &terms);
        check_against_oracle(&lmap, &terms, &got);
        terms.shuffle(&mut rng);
        let shuffled = render(&lmap, &terms);
        prop_assert!(got.iter().zip(&shuffled).all(|(a, b)| a.to_bits() == b.to_bits()));
        let baseline = render_with(&lmap, &terms, Simd::Baseline);
        check_against_oracle(&lmap, &terms, &baseline);
        check_instruction_sets(&lmap, &terms, &got, &baseline, "proptest case");
    }
}

/// A 64×48 colour set with blocks of 256 pixels in every encoding, for the fixed-case tests.
fn fixed_set(options: &LmapWriteOptions, channels: Channels, seed: u64) -> (Set, usize) {
    let mut rng = Pcg64::seed_from_u64(seed);
    let basis = Basis::IsoHaar { n: 2 };
    let m = 24;
    let header = LmapHeader::new(basis, 64, 48, channels, 256, vec![0.5; m]);
    let values = random_values(&mut rng, m, header.covered_pixels(), channels.count());
    (write_set(&header, options, &values), m)
}

#[test]
fn every_encoding_renders_within_the_rounding_bound_with_either_instruction_set() {
    // Blocks of 256 (u8 indices) and 1000 (u16 indices, several HALF_CHUNKs of f16), colour and grey.
    for (name, options) in codecs() {
        for channels in [Channels::Rgb, Channels::Mono] {
            for block_pixels in [256, 1000] {
                let mut rng = Pcg64::seed_from_u64(11);
                let m = 24;
                let header = LmapHeader::new(
                    Basis::IsoHaar { n: 2 },
                    64,
                    48,
                    channels,
                    block_pixels,
                    vec![0.5; m],
                );
                let values = random_values(&mut rng, m, header.covered_pixels(), channels.count());
                let set = write_set(&header, &options, &values);
                let lmap = LmapReader::open(&set.path).unwrap();
                let grey = rng.random_bool(0.5);
                let terms = random_terms(&mut rng, m, 24, grey);
                let best = render_with(&lmap, &terms, Simd::Best);
                let baseline = render_with(&lmap, &terms, Simd::Baseline);
                check_against_oracle(&lmap, &terms, &baseline);
                check_against_oracle(&lmap, &terms, &best);
                check_instruction_sets(
                    &lmap,
                    &terms,
                    &best,
                    &baseline,
                    &format!("{name}, {channels:?}, blocks of {block_pixels}"),
                );
            }
        }
    }
}

#[test]
fn block_order_and_thread_count_change_no_bit() {
    for (name, options) in codecs() {
        let (set, m) = fixed_set(&options, Channels::Rgb, 3);
        let lmap = LmapReader::open(&set.path).unwrap();
        let mut rng = Pcg64::seed_from_u64(4);
        let terms = random_terms(&mut rng, m, 30, false);
        let r = Renderer::new(&lmap);
        let parallel = render(&lmap, &terms);
        check_against_oracle(&lmap, &terms, &parallel);

        // Blocks in reverse order through one accumulator.
        let prepared = r.prepare(&terms).unwrap();
        let bp = lmap.header().block_pixels as usize;
        let mut reversed = vec![0.0; r.output_len()];
        let weights: Vec<[f32; 3]> = prepared.iter().map(|&(_, w)| w).collect();
        let mut sum = BlockSum::new(bp, Simd::Best);
        let mut views = Vec::new();
        let chunks: Vec<&mut [f32]> = reversed.chunks_mut(3 * bp).collect();
        for (b, chunk) in chunks.into_iter().enumerate().rev() {
            r.render_block(&prepared, &weights, b, &mut sum, &mut views, chunk).unwrap();
        }
        assert!(parallel.iter().zip(&reversed).all(|(a, b)| a.to_bits() == b.to_bits()), "{name}");

        // One thread.
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let single = pool.install(|| render(&lmap, &terms));
        assert!(parallel.iter().zip(&single).all(|(a, b)| a.to_bits() == b.to_bits()), "{name}");
    }
}

#[test]
fn sparse_blocks_that_store_every_pixel_take_the_dense_kernels() {
    let q = Codec::Quantized(Quantization { bits: 8, scale: QuantScale::PerBlock, seed: 3 });
    for channels in [Channels::Rgb, Channels::Mono] {
        for codec in [Codec::F32, Codec::F16, q.clone()] {
            let options =
                LmapWriteOptions { codec, sparsity: Sparsity::Sparse, zero_threshold: 0.0 };
            let header =
                LmapHeader::new(Basis::Sh { order: 1 }, 40, 20, channels, 256, vec![1.0; 4]);
            let c = channels.count();
            // Every value far from zero, so every pixel is stored, also after quantization.
            let values: Vec<Vec<f32>> = (0..4)
                .map(|k| (0..800 * c).map(|i| 1.0 + ((i * 7 + k) % 13) as f32).collect())
                .collect();
            let set = write_set(&header, &options, &values);
            let lmap = LmapReader::open(&set.path).unwrap();
            for k in 0..4 {
                for b in 0..lmap.block_count() {
                    let e = lmap.entry(k, b);
                    assert!(e.encoding().ne(&iai_io::BlockEncoding::Zero));
                    assert_eq!(e.nnz as usize, lmap.block_range(b).len());
                    assert!(lmap.block(k, b).index().is_some(), "stored sparse");
                }
            }
            let terms: Vec<Term> =
                (0..4).map(|k| Term { k, weight: [0.5 + k as f32, -1.0, 0.25] }).collect();
            check_against_oracle(&lmap, &terms, &render(&lmap, &terms));
        }
    }
}

#[test]
fn grey_lightmaps_lit_by_colour_light_give_colour() {
    for (name, options) in codecs() {
        let (set, _) = fixed_set(&options, Channels::Mono, 5);
        let lmap = LmapReader::open(&set.path).unwrap();
        let k = (0..24).find(|&k| !lmap.coefficient(k).is_zero()).unwrap();
        let terms = [Term { k: k as u32, weight: [1.0, 2.0, -0.5] }];
        let got = render(&lmap, &terms);
        let mut lm = vec![0.0; lmap.covered_pixels()];
        lmap.read_lightmap_into(k, &mut lm).unwrap();
        for (px, &v) in got.chunks_exact(3).zip(&lm) {
            assert_eq!(px, [v, 2.0 * v, -0.5 * v], "{name}");
        }
    }
}

#[test]
fn empty_and_zero_terms_render_black() {
    let (set, m) = fixed_set(&codecs()[0].1, Channels::Rgb, 6);
    let lmap = LmapReader::open(&set.path).unwrap();
    assert!(render(&lmap, &[]).iter().all(|&v| v == 0.0));
    let zeros: Vec<Term> = (0..m as u32).map(|k| Term { k, weight: [0.0; 3] }).collect();
    assert!(render(&lmap, &zeros).iter().all(|&v| v == 0.0));
    assert_eq!(Renderer::new(&lmap).cost(&zeros).unwrap(), RenderCost::default());
}

#[test]
fn duplicate_terms_add_their_weights() {
    let (set, m) = fixed_set(&codecs()[2].1, Channels::Rgb, 8);
    let lmap = LmapReader::open(&set.path).unwrap();
    let k = (0..m as u32).find(|&k| !lmap.coefficient(k as usize).is_zero()).unwrap();
    let split = [Term { k, weight: [0.5, 1.0, 2.0] }, Term { k, weight: [0.5, 1.0, 2.0] }];
    let whole = [Term { k, weight: [1.0, 2.0, 4.0] }];
    assert_eq!(render(&lmap, &split), render(&lmap, &whole));
}

#[test]
fn bad_terms_and_buffers_are_errors_before_anything_is_read() {
    let (set, m) = fixed_set(&codecs()[0].1, Channels::Rgb, 9);
    let lmap = LmapReader::open(&set.path).unwrap();
    let r = Renderer::new(&lmap);
    let mut out = vec![0.0; r.output_len()];
    let check = |terms: &[Term], out: &mut [f32]| r.render_into(terms, out).unwrap_err();
    assert!(matches!(
        check(&[Term { k: m as u32, weight: [1.0; 3] }], &mut out),
        RenderError::TermOutOfRange { k, count } if k == m as u32 && count == m
    ));
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        assert!(matches!(
            check(&[Term { k: 1, weight: [1.0, bad, 1.0] }], &mut out),
            RenderError::NonFiniteWeight { k: 1, .. }
        ));
    }
    // Finite weights whose merged sum overflows.
    let big = [Term { k: 2, weight: [f32::MAX; 3] }, Term { k: 2, weight: [f32::MAX; 3] }];
    assert!(matches!(check(&big, &mut out), RenderError::NonFiniteWeight { k: 2, .. }));
    let mut short = vec![0.0; 5];
    let e = check(&[], &mut short);
    assert!(matches!(e, RenderError::OutputLength { found: 5, .. }), "{e}");
    assert_eq!(e.to_string(), format!("output buffer holds 5 values, expected {}", r.output_len()));
}

/// Overwrites the first stored value of block `b` of lightmap `k` in the file's bytes.
fn poison(bytes: &mut [u8], lmap: &LmapReader, k: usize, b: usize, value: &[u8]) {
    let e = lmap.entry(k, b);
    let n = e.nnz as usize;
    let iw = if lmap.header().block_pixels <= 256 { 1 } else { 2 };
    let start = e.offset as usize
        + match e.encoding() {
            iai_io::BlockEncoding::SparseF32 | iai_io::BlockEncoding::SparseF16 => {
                (n * iw).next_multiple_of(4)
            }
            _ => 0,
        };
    bytes[start..start + value.len()].copy_from_slice(value);
}

#[test]
fn non_finite_lightmap_values_are_caught_by_checksums_or_named_by_the_output_scan() {
    let nan32 = f32::NAN.to_le_bytes();
    let inf16 = 0x7c00u16.to_le_bytes();
    let nan16 = 0x7e00u16.to_le_bytes();
    let cases: [(usize, &[u8]); 4] = [(0, &nan32), (1, &inf16), (2, &nan32), (3, &nan16)];
    for (codec, bad) in cases {
        let (name, options) = &codecs()[codec];
        let (set, m) = fixed_set(options, Channels::Rgb, 10);
        let clean = LmapReader::open(&set.path).unwrap();
        let k =
            (0..m).find(|&k| clean.entry(k, 1).encoding() != iai_io::BlockEncoding::Zero).unwrap();
        let mut bytes = std::fs::read(&set.path).unwrap();
        poison(&mut bytes, &clean, k, 1, bad);
        let lmap = LmapReader::from_bytes_with(&bytes, &ReadOptions::structure_only()).unwrap();
        let terms = [Term { k: k as u32, weight: [1.0; 3] }];
        let mut out = vec![0.0; 3 * lmap.covered_pixels()];

        let e = Renderer::new(&lmap).render_into(&terms, &mut out).unwrap_err();
        assert!(matches!(e, RenderError::Verify { k: kk, .. } if kk == k), "{name}: {e}");
        let e = Renderer::with_options(
            &lmap,
            RenderOptions { verify: Verify::Never, ..RenderOptions::default() },
        )
        .render_into(&terms, &mut out)
        .unwrap_err();
        assert!(
            matches!(e, RenderError::NonFiniteLightmap { k: kk, block: 1, .. } if kk == k),
            "{name}: {e}"
        );
        assert_eq!(
            e.to_string(),
            format!("<memory>: lightmap {k} block 1 holds a non-finite value")
        );
    }
}

#[test]
fn overflow_of_finite_terms_names_the_pixel() {
    let mask = Mask::from_fn(5, 4, |x, y| (x + y) % 2 == 0);
    let mut header = LmapHeader::new(Basis::Sh { order: 1 }, 5, 4, Channels::Rgb, 3, vec![1.0; 4]);
    header.mask = Some(mask.clone());
    let p = header.covered_pixels();
    let mut values = vec![vec![1.0f32; 3 * p]; 4];
    // Covered pixel 6, channel 2 holds a huge value in two lightmaps.
    values[0][3 * 6 + 2] = 3e38;
    values[1][3 * 6 + 2] = 3e38;
    let set = write_set(&header, &LmapWriteOptions::default(), &values);
    let lmap = LmapReader::open(&set.path).unwrap();
    let terms = [Term { k: 0, weight: [1.0; 3] }, Term { k: 1, weight: [1.0; 3] }];
    let mut out = vec![0.0; 3 * p];
    let e = Renderer::new(&lmap).render_into(&terms, &mut out).unwrap_err();
    let (x, y) = mask.covered_pixels().nth(6).unwrap();
    assert!(
        matches!(e, RenderError::NonFiniteOutput { x: ex, y: ey, channel: 2, value } if (ex, ey) == (x, y) && value == f32::INFINITY),
        "{e}"
    );
}

#[test]
fn lightmaps_are_verified_once() {
    let (set, m) = fixed_set(&codecs()[3].1, Channels::Rgb, 11);
    let lmap = unsafe_free_mmap_substitute(&set.path);
    let r = Renderer::new(&lmap);
    let terms = [Term { k: 3, weight: [1.0; 3] }, Term { k: 5, weight: [1.0; 3] }];
    let mut out = vec![0.0; r.output_len()];
    r.render_into(&terms, &mut out).unwrap();
    let verified: Vec<usize> = (0..m).filter(|&k| r.verified[k].load(Ordering::Relaxed)).collect();
    let expected: Vec<usize> =
        [3, 5].into_iter().filter(|&k| !lmap.coefficient(k).is_zero()).collect();
    assert_eq!(verified, expected);
}

/// A reader that, like a memory map, has not verified its payloads.
fn unsafe_free_mmap_substitute(path: &Path) -> LmapReader {
    LmapReader::open_with(path, &ReadOptions::structure_only()).unwrap()
}

#[test]
fn cost_counts_the_selected_blocks_only() {
    let (set, m) = fixed_set(&codecs()[3].1, Channels::Rgb, 12);
    let lmap = LmapReader::open(&set.path).unwrap();
    let r = Renderer::new(&lmap);
    let ks: Vec<usize> = (0..m).filter(|&k| !lmap.coefficient(k).is_zero()).take(3).collect();
    let terms: Vec<Term> = ks.iter().map(|&k| Term { k: k as u32, weight: [1.0; 3] }).collect();
    let cost = r.cost(&terms).unwrap();
    let nb = lmap.block_count();
    let payload: u64 = ks.iter().map(|&k| lmap.coefficient(k).stored_bytes).sum();
    let blocks: u64 = ks.iter().map(|&k| lmap.coefficient(k).nonzero_blocks as u64).sum();
    assert_eq!(cost.lightmaps, 3);
    assert_eq!(cost.payload_bytes, payload);
    assert_eq!(cost.blocks, blocks);
    assert_eq!(cost.index_bytes, 3 * 32 * nb as u64);
    assert!(cost.line_bytes >= payload && cost.line_bytes.is_multiple_of(64));
    assert_eq!(cost.bytes_read(), cost.line_bytes + cost.index_bytes);
}

fn camera() -> Camera {
    Camera::Pinhole(
        iai_io::Pinhole::new([4.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0], 60.0).unwrap(),
    )
}

fn background_set(camera: Option<&str>) -> (Set, Mask) {
    let mask = Mask::from_fn(8, 6, |x, y| (2..6).contains(&x) && (1..5).contains(&y));
    let mut header = LmapHeader::new(Basis::Sh { order: 0 }, 8, 6, Channels::Rgb, 256, vec![1.0]);
    header.mask = Some(mask.clone());
    if let Some(c) = camera {
        header.metadata.insert("camera".into(), c.into());
    }
    let p = header.covered_pixels();
    let values = vec![(0..3 * p).map(|i| i as f32).collect::<Vec<f32>>()];
    (write_set(&header, &LmapWriteOptions::default(), &values), mask)
}

#[test]
fn background_pixels_show_a_flat_colour_or_the_rotated_environment() {
    let (set, mask) = background_set(Some(&camera().to_json()));
    let lmap = LmapReader::open(&set.path).unwrap();
    let r = Renderer::new(&lmap);
    let terms = [Term { k: 0, weight: [1.0, 2.0, 3.0] }];
    let image = r.render(&terms, &Background::Color([0.25, 0.5, 0.75])).unwrap();
    let mut p = 0;
    for y in 0..6 {
        for x in 0..8 {
            let want = if mask.is_covered(x, y) {
                p += 1;
                [(3 * p - 3) as f32, 2.0 * (3 * p - 2) as f32, 3.0 * (3 * p - 1) as f32]
            } else {
                [0.25, 0.5, 0.75]
            };
            assert_eq!(image.pixel(x, y), want, "({x}, {y})");
        }
    }

    // A sky whose radiance encodes the direction: the background shows it along each camera ray, turned.
    let env = EnvMap::from_fn(EnvLayout::LatLong, 256, 128, Orientation::IDENTITY, |d| {
        [(d[0] + 1.0) as f32, (d[1] + 1.0) as f32, (d[2] + 1.0) as f32]
    })
    .unwrap();
    let camera = camera();
    let rotation = Orientation::rotation_z(0.7);
    let image = r.render(&terms, &Background::Environment { env: &env, rotation }).unwrap();
    for (x, y) in [(0, 0), (7, 5), (1, 3), (6, 0)] {
        let d = camera.ray_direction(x, y, 8, 6);
        assert_eq!(image.pixel(x, y), env.radiance(rotation.to_map(d)));
        // Turning the map by α turns the sky: what was at direction R_z(−α)·d now shows along d.
        let turned = rotation.to_map(d);
        let px = image.pixel(x, y);
        for c in 0..3 {
            assert!((px[c] as f64 - (turned[c] + 1.0)).abs() < 0.02, "({x}, {y}) {c}");
        }
    }
}

#[test]
fn environment_backgrounds_need_a_valid_camera() {
    let env =
        EnvMap::from_fn(EnvLayout::LatLong, 16, 8, Orientation::IDENTITY, |_| [1.0; 3]).unwrap();
    let bg = Background::Environment { env: &env, rotation: Orientation::IDENTITY };
    let terms = [Term { k: 0, weight: [1.0; 3] }];

    let (set, _) = background_set(None);
    let lmap = LmapReader::open(&set.path).unwrap();
    let e = Renderer::new(&lmap).render(&terms, &bg).unwrap_err();
    assert!(matches!(e, RenderError::NoCamera { .. }), "{e}");
    assert!(e.to_string().ends_with("set.lmap: no `camera` metadata, needed to show the environment behind background pixels"), "{e}");
    // A flat colour needs no camera; a non-finite one is an error.
    assert!(Renderer::new(&lmap).render(&terms, &Background::Color([1.0; 3])).is_ok());
    let e = Renderer::new(&lmap).render(&terms, &Background::Color([f32::NAN; 3])).unwrap_err();
    assert!(matches!(e, RenderError::NonFiniteBackground { .. }), "{e}");

    // A bad camera is an error naming the file, whatever is wrong with it (iai-io's camera tests cover each).
    for (json, reason) in [
        (r#"{"model":"fisheye"}"#, r#"unsupported: camera model "fisheye""#),
        (r#"{"eye":[0,0,0],"target":[0,0,0],"up":[0,0,1],"vfov_deg":40}"#, "eye and target"),
    ] {
        let (set, _) = background_set(Some(json));
        let lmap = LmapReader::open(&set.path).unwrap();
        let e = Renderer::new(&lmap).render(&terms, &bg).unwrap_err();
        assert!(matches!(e, RenderError::Camera { .. }), "{e}");
        assert_eq!(e.to_string(), "the environment background needs the file's camera");
        let source = std::error::Error::source(&e).unwrap().to_string();
        assert!(source.contains("set.lmap: ") && source.contains(reason), "{source}");
    }
}
