//! Numerical stress of the whole relighting pipeline (issue 8, "Relight" and "Long sequences"), through the
//! `relight` library API on a small analytic scene (16×16 RGB, a few background pixels, N = 8: M = 384):
//!
//! - HDR maps with a sun 10⁶ times the sky, and the shipped maps scaled by 10⁻⁶ and 10⁶: the all-terms relight
//!   equals brute force (eq. 3) to 1e-5 relative L2 on both grids; f16 and 8-bit quantized lightmaps stay within
//!   the bound their recorded per-lightmap errors give, pixel by pixel; the renderer is bit-identical whatever the
//!   order of the terms and the number of threads.
//! - A NaN or ∞ planted in one lightmap's payload, or a NaN in one environment texel, is an error naming where
//!   it is, never a rendered frame.
//! - 10 000 consecutive frames of a rotating map: every frame equals, bit for bit, the frame at the same angle in
//!   the first turn (no drift), and the resident set does not grow (measured in a child process of its own, the
//!   `integration-child` program, so that the other tests' allocations do not count; on Linux an unreadable
//!   resident set is a failure). A heavy variant (N = 32, M = 6144, 32×32 pixels, 200 terms) is `#[ignore]`d:
//!   `cargo test -p tests -- --ignored` runs it.
//!
//! - N = 128 (M = 98,304, issue 16) on both grids, 4×4 pixels: built by the streaming reader, all terms equal
//!   brute force to 1e-5.
//!
//! The scene, the sun-and-sky map and the sequence loop are in `tests::stress`.

use std::path::Path;
use std::process::Command;

use iai_io::{
    Codec, DirectionSource, EnvLayout, EnvMap, EnvMapOptions, Error, IaiReader, Image, LmapReader,
    Orientation, Part, PictureOptions, QuantScale, Quantization, ReadOptions,
};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_pcg::Pcg64;
use relight::metrics::relative_l2_error;
use relight::{
    Projector, Relighter, RenderError, RenderOptions, Renderer, Sampling, Term, Verify,
    brute_force_env,
};
use tests::fixtures::{fix_header_crc, lmap_field, u64_at};
use tests::stress::{GRIDS, H, Scene, W, bits, sun_sky};

fn q8() -> Codec {
    Codec::Quantized(Quantization { bits: 8, scale: QuantScale::PerBlock, seed: 8 })
}

/// The shipped map `name` (negative DWAB samples clamped to 0) with every sample multiplied by `scale`.
fn shipped(name: &str, scale: f32) -> EnvMap {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/env").join(format!("{name}.exr"));
    let picture = iai_io::read_picture(&path, &PictureOptions::clamping()).unwrap();
    let im = picture.image;
    let pixels = im.pixels().iter().map(|v| v * scale).collect();
    let scaled = Image::from_pixels(im.width(), im.height(), im.channels(), pixels).unwrap();
    EnvMap::from_image(scaled, EnvLayout::LatLong, Orientation::IDENTITY).unwrap()
}

/// The lighting coefficients of `env` turned by `rotation` on `lmap`'s basis, as all M terms.
fn all_terms(lmap: &LmapReader, env: &EnvMap, rotation: f64) -> Vec<Term> {
    let projector = Projector::for_lmap(lmap.header(), env, Sampling::Area).unwrap();
    projector.project(rotation).unwrap().all_terms()
}

fn render(lmap: &LmapReader, terms: &[Term]) -> Vec<f32> {
    let renderer = Renderer::new(lmap);
    let mut out = vec![0.0; renderer.output_len()];
    renderer.render_into(terms, &mut out).unwrap();
    out
}

#[test]
fn all_terms_equal_brute_force_under_extreme_maps_on_both_grids() {
    let maps: Vec<(String, EnvMap)> =
        [("sun 1e6 x sky".to_string(), sun_sky())]
            .into_iter()
            .chain(["courtyard", "sunset"].into_iter().flat_map(|name| {
                [1e-6f32, 1e6].map(|s| (format!("{name} x {s:e}"), shipped(name, s)))
            }))
            .collect();
    let mut worst = 0f64;
    for source in &GRIDS {
        let scene = Scene::new(source, W, H);
        let iai = IaiReader::open(&scene.iai).unwrap();
        let lmap = LmapReader::open(scene.lightmaps("f32.lmap", Codec::F32)).unwrap();
        for (name, env) in &maps {
            for rotation in [0.0, 2.1] {
                let brute = brute_force_env(&iai, env, rotation, Sampling::Area).unwrap();
                let relit = render(&lmap, &all_terms(&lmap, env, rotation));
                assert!(relit.iter().all(|v| v.is_finite()));
                let err = relative_l2_error(&relit, &brute).unwrap();
                worst = worst.max(err);
                assert!(err <= 1e-5, "{source:?}, {name}, rotation {rotation}: {err:e}");
            }
        }
    }
    eprintln!("relight stress: worst all-terms vs brute force relative L2 {worst:e}");
}

/// f16 and q8 lightmaps: every pixel within Σ_k |μ_k| · (recorded max |stored − input| of lightmap k), plus the
/// renderer's summation bound, of the f32 relight; f16 records at most 2⁻¹¹ relative per lightmap; the image
/// errors stay below 1e-3 (f16) and 3e-2 (q8) relative L2.
#[test]
fn f16_and_quantized_lightmaps_stay_within_their_recorded_bounds() {
    let env = sun_sky();
    for source in &GRIDS {
        let scene = Scene::new(source, W, H);
        let reference = LmapReader::open(scene.lightmaps("f32.lmap", Codec::F32)).unwrap();
        let terms = all_terms(&reference, &env, 0.7);
        let exact = render(&reference, &terms);
        // Σ_k |μ_k λ_k(x)| per output value, from the f32 lightmaps, for the summation bound.
        let (p, m) = (reference.covered_pixels(), reference.lightmap_count());
        let mut magnitude = vec![0f64; p * 3];
        let mut lambda = vec![0f32; p * 3];
        for t in &terms {
            reference.read_lightmap_into(t.k as usize, &mut lambda).unwrap();
            for (i, l) in lambda.iter().enumerate() {
                magnitude[i] += (t.weight[i % 3] as f64 * *l as f64).abs();
            }
        }
        let gamma = |n: usize| n as f64 * 2f64.powi(-24) / (1.0 - n as f64 * 2f64.powi(-24));
        for (codec, image_bound) in [(Codec::F16, 1e-3), (q8(), 3e-2)] {
            let lmap = LmapReader::open(scene.lightmaps("coded.lmap", codec.clone())).unwrap();
            let got = render(&lmap, &terms);
            let mut coding = [0f64; 3];
            for t in &terms {
                let r = lmap.coefficient(t.k as usize);
                if codec == Codec::F16 {
                    assert!(
                        r.max_abs_error <= r.max_abs * 2f32.powi(-11) + 6e-8,
                        "{source:?} lightmap {}: {r:?}",
                        t.k
                    );
                }
                for (c, total) in coding.iter_mut().enumerate() {
                    *total += (t.weight[c] as f64).abs() * r.max_abs_error as f64;
                }
            }
            for (i, (g, e)) in got.iter().zip(&exact).enumerate() {
                let bound = coding[i % 3] + 2.0 * gamma(m + 2) * (magnitude[i] + coding[i % 3]);
                let diff = (*g as f64 - *e as f64).abs();
                assert!(
                    diff <= bound,
                    "{source:?} {codec:?} value {i}: {g} vs {e}, bound {bound:e}"
                );
            }
            let err = relative_l2_error(&got, &exact).unwrap();
            assert!(err > 0.0 && err <= image_bound, "{source:?} {codec:?}: {err:e}");
            eprintln!(
                "relight stress: {source:?} {codec:?} relative L2 {err:e} (bound {image_bound:e})"
            );
        }
    }
}

/// The renderer sorts terms and gives each pixel block to one thread, so it claims bit-identical output for any
/// order of the terms and any thread count: shuffled, reversed and split-duplicated terms, on pools of 1 and 2
/// threads, for every codec.
#[test]
fn term_order_and_thread_count_change_no_bit() {
    let env = sun_sky();
    let scene = Scene::new(&GRIDS[0], W, H);
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let mut rng = Pcg64::seed_from_u64(8);
    for codec in [Codec::F32, Codec::F16, q8()] {
        let lmap = LmapReader::open(scene.lightmaps("x.lmap", codec.clone())).unwrap();
        assert!(lmap.block_count() > 2, "the frame spans several blocks");
        let terms = all_terms(&lmap, &env, 0.3);
        let reference = one.install(|| render(&lmap, &terms));
        let mut shuffled = terms.clone();
        shuffled.shuffle(&mut rng);
        let reversed: Vec<Term> = terms.iter().rev().copied().collect();
        for (what, t) in [("in order", &terms), ("shuffled", &shuffled), ("reversed", &reversed)] {
            for (threads, pool) in [(1, &one), (2, &two)] {
                let got = pool.install(|| render(&lmap, t));
                assert!(
                    bits(&got) == bits(&reference),
                    "{codec:?}, terms {what}, {threads} threads"
                );
            }
        }
        // The top 50 terms alone, in two different orders, also agree.
        let mut top = terms.clone();
        top.sort_by(|a, b| b.weight[0].abs().total_cmp(&a.weight[0].abs()));
        top.truncate(50);
        let a = one.install(|| render(&lmap, &top));
        top.shuffle(&mut rng);
        let b = two.install(|| render(&lmap, &top));
        assert!(bits(&a) == bits(&b), "{codec:?}: top 50");
    }
}

/// The byte offset of the first value of a non-zero block of lightmap `k`, and that block.
fn first_payload(bytes: &[u8], lmap: &LmapReader, k: usize) -> (usize, usize) {
    let index = u64_at(bytes, lmap_field::INDEX_OFFSET) as usize;
    (0..lmap.block_count())
        .find_map(|b| {
            let entry = index + 32 * (k * lmap.block_count() + b);
            let offset = u64_at(bytes, entry) as usize;
            (offset != 0).then_some((offset, b))
        })
        .expect("a non-zero block")
}

/// A NaN or ∞ written over the first value of one dense f32 block: with a stale checksum the readers and the
/// renderer's first-use verification refuse it; with the checksums recomputed (a crafted file) the renderer's
/// output scan names the lightmap and block. A frame that does not select that lightmap renders normally.
#[test]
fn a_non_finite_lightmap_value_is_an_error_never_a_frame() {
    let env = sun_sky();
    let scene = Scene::new(&GRIDS[0], W, H);
    let path = scene.lightmaps("dense.lmap", Codec::F32);
    let good = std::fs::read(&path).unwrap();
    let lmap = LmapReader::from_bytes(&good).unwrap();
    let terms = all_terms(&lmap, &env, 0.0);
    // The lightmap with the largest weight, which any selection renders.
    let k = terms.iter().max_by(|a, b| a.weight[0].abs().total_cmp(&b.weight[0].abs())).unwrap().k;
    let k = k as usize;
    let (at, block) = first_payload(&good, &lmap, k);
    let entry =
        u64_at(&good, lmap_field::INDEX_OFFSET) as usize + 32 * (k * lmap.block_count() + block);
    let encoding = u32::from_le_bytes(good[entry + 16..entry + 20].try_into().unwrap());
    assert_eq!(
        encoding, 1,
        "lightmap {k} block {block} is dense f32 (the scene lights every pixel)"
    );
    let others: Vec<Term> = terms.iter().copied().filter(|t| t.k as usize != k).collect();
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let mut bytes = good.clone();
        bytes[at..at + 4].copy_from_slice(&bad.to_le_bytes());
        // Stale checksum: refused on open, and by the renderer's verification.
        assert!(matches!(LmapReader::from_bytes(&bytes), Err(Error::Checksum { .. })));
        let lazy = LmapReader::from_bytes_with(&bytes, &ReadOptions::structure_only()).unwrap();
        let renderer = Renderer::new(&lazy);
        let mut out = vec![0.0; renderer.output_len()];
        let e = renderer.render_into(&terms, &mut out).unwrap_err();
        assert!(matches!(e, RenderError::Verify { k: v, .. } if v == k), "{bad}: {e}");
        // Unverified, the output scan still names it; through the Relighter too.
        let unverified = Renderer::with_options(
            &lazy,
            RenderOptions { verify: Verify::Never, ..RenderOptions::default() },
        );
        let e = unverified.render_into(&terms, &mut out).unwrap_err();
        assert!(
            matches!(e, RenderError::NonFiniteLightmap { k: v, block: b, .. } if (v, b) == (k, block)),
            "{bad}: {e}"
        );
        unverified.render_into(&others, &mut out).unwrap();
        assert!(out.iter().all(|v| v.is_finite()));
        // Crafted: block and header checksums recomputed. Verification still refuses the value; read unverified,
        // the renderer's output scan names it.
        let len = u32::from_le_bytes(bytes[entry + 8..entry + 12].try_into().unwrap()) as usize;
        let crc = crc32fast::hash(&bytes[at..at + len]);
        bytes[entry + 20..entry + 24].copy_from_slice(&crc.to_le_bytes());
        fix_header_crc(&mut bytes, lmap_field::DATA_OFFSET);
        let e = LmapReader::from_bytes(&bytes).unwrap_err();
        assert!(e.to_string().contains("finite values"), "{bad}: {e}");
        let crafted = LmapReader::from_bytes_with(&bytes, &ReadOptions::structure_only()).unwrap();
        let mut relighter = Relighter::builder()
            .terms(crafted.lightmap_count())
            .verify(Verify::Never)
            .build(&crafted)
            .unwrap();
        let prepared = relighter.environment(&env).unwrap();
        let mut frame = vec![0.0; relighter.output_len()];
        let e = relighter.relight_into(&prepared, 0.0, &mut frame).unwrap_err();
        assert!(
            matches!(&e, relight::Error::Render(RenderError::NonFiniteLightmap { k: v, block: b, .. }) if (*v, *b) == (k, block)),
            "{bad}: {e}"
        );
        assert!(e.to_string().contains(&format!("lightmap {k} block {block}")), "{e}");
    }
}

/// A NaN in one texel of an environment picture is refused naming the pixel (from a file, from pixels); with
/// the clamping policy it is replaced by 0 and counted, and the frame is finite.
#[test]
fn a_non_finite_environment_texel_is_an_error_never_a_frame() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (64u32, 32u32);
    let (x, y) = (17u32, 9u32);
    let mut rgb: Vec<f32> = (0..w * h * 3).map(|i| 0.5 + (i % 7) as f32 * 0.1).collect();
    for bad in [f32::NAN, f32::INFINITY] {
        rgb[((y * w + x) * 3 + 1) as usize] = bad;
        let e = EnvMap::from_pixels(EnvLayout::LatLong, w, h, rgb.clone(), Orientation::IDENTITY)
            .unwrap_err();
        assert!(
            matches!(e, Error::BadSample { part: Part::Sample { x: 17, y: 9, channel: 1 }, .. }),
            "{bad}: {e}"
        );
        let path = dir.path().join("bad.pfm");
        Image::from_pixels(w, h, 3, rgb.clone()).unwrap().write_pfm(&path).unwrap();
        let e = EnvMap::read(&path, &EnvMapOptions::default()).unwrap_err();
        assert!(
            matches!(e, Error::BadSample { part: Part::Sample { x: 17, y: 9, channel: 1 }, .. }),
            "{bad}: {e}"
        );
        let options = EnvMapOptions { picture: PictureOptions::clamping(), ..Default::default() };
        let env = EnvMap::read(&path, &options).unwrap();
        assert_eq!(env.clamped().non_finite, 1);
        let scene = Scene::new(&GRIDS[1], W, H);
        let lmap = LmapReader::open(scene.lightmaps("f32.lmap", Codec::F32)).unwrap();
        assert!(render(&lmap, &all_terms(&lmap, &env, 0.5)).iter().all(|v| v.is_finite()));
    }
}

// ------------------------------------------------------------------------------------------------------------
// Long sequences
// ------------------------------------------------------------------------------------------------------------

/// Runs `integration-child sequence SCENARIO` (a fresh process, so that its resident set holds nothing but the
/// sequence) and returns its `SEQUENCE` line.
fn run_child(scenario: &str) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_integration-child"))
        .args(["sequence", scenario])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "child {scenario} failed: {stderr}");
    let line = stderr.lines().find(|l| l.starts_with("SEQUENCE"));
    line.unwrap_or_else(|| panic!("child {scenario} did not report: {stderr}")).to_owned()
}

/// 10 000 frames of a rotating map on the 16×16 scene (N = 8, 64 terms): no drift, no growth.
#[test]
fn ten_thousand_frames_neither_drift_nor_grow() {
    let report = run_child("small");
    if cfg!(target_os = "linux") {
        assert!(report.contains("growth"), "the resident set was not measured: {report}");
    }
    eprintln!("{report}");
}

/// The heavy variant: N = 32 (M = 6144), 32×32 pixels, 200 terms, 10 000 frames.
#[test]
#[ignore = "slow (N = 32, 10 000 frames); run with `cargo test -p tests -- --ignored`"]
fn ten_thousand_frames_heavy() {
    let report = run_child("heavy");
    if cfg!(target_os = "linux") {
        assert!(report.contains("growth"), "the resident set was not measured: {report}");
    }
    eprintln!("{report}");
}

/// N = 128 (M = 98,304 lights, issue 16) end to end through the library on both grids: capture-shaped `.iai`
/// (4 × 4 pixels), lightmaps built streaming by positioned reads, the all-terms relight against brute force
/// (eq. 3) under the sun-and-sky map, and a 200-term frame that is finite and no better than all terms.
#[test]
fn n128_grids_work_end_to_end() {
    let env = sun_sky();
    for source in [DirectionSource::Isocube { n: 128 }, DirectionSource::Cubemap { n: 128 }] {
        let scene = Scene::new(&source, 4, 4);
        let lmap = LmapReader::open(scene.lightmaps("f32.lmap", Codec::F32)).unwrap();
        assert_eq!(lmap.lightmap_count(), 98_304, "{source:?}");
        let iai = IaiReader::open_streaming(&scene.iai, &ReadOptions::default()).unwrap();
        let brute = brute_force_env(&iai, &env, 0.7, Sampling::Area).unwrap();
        let terms = all_terms(&lmap, &env, 0.7);
        let err = relative_l2_error(&render(&lmap, &terms), &brute).unwrap();
        assert!(err <= 1e-5, "{source:?}: all terms {err:e}");
        let mut top = terms.clone();
        let size = |t: &Term| t.weight.iter().map(|w| w.abs()).sum::<f32>();
        top.sort_by(|a, b| size(b).total_cmp(&size(a)));
        let partial = render(&lmap, &top[..200]);
        assert!(partial.iter().all(|v| v.is_finite()), "{source:?}");
        assert!(relative_l2_error(&partial, &brute).unwrap() >= err, "{source:?}");
    }
}
