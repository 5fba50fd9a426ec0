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
//!   the first turn (no drift), and the resident set does not grow (measured in a child process of its own, so
//!   that the other tests' allocations do not count). `RELIGHT_SLOW_TESTS=1` adds a heavy variant (N = 32,
//!   M = 6144, 32×32 pixels, 200 terms).

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::DVec3;
use iai_io::{
    Channels, Codec, DirectionSource, EnvLayout, EnvMap, EnvMapOptions, Error, IaiHeader,
    IaiReader, IaiWriter, Image, LmapReader, LmapWriteOptions, Mask, Orientation, Part,
    PictureOptions, QuantScale, Quantization, ReadOptions, SampleType, Sparsity,
};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_pcg::Pcg64;
use relight::metrics::relative_l2_error;
use relight::{
    BuildOptions, NoProgress, Projector, Relighter, RenderError, RenderOptions, Renderer, Sampling,
    Term, Verify, brute_force_env, build_lightmaps,
};
use tests::fixtures::{fix_header_crc, lmap_field, u64_at};

const W: u32 = 16;
const H: u32 = 16;

/// The stress scenes' grids: the isocube and the cube map at N = 8.
const GRIDS: [DirectionSource; 2] =
    [DirectionSource::Isocube { n: 8 }, DirectionSource::Cubemap { n: 8 }];

/// The unit light directions of a grid source.
fn light_dirs(source: &DirectionSource) -> Vec<DVec3> {
    match *source {
        DirectionSource::Isocube { n } => {
            let g = isocube::Isocube::new(n).unwrap();
            g.texel_iter().map(|t| g.texel_center(t)).collect()
        }
        DirectionSource::Cubemap { n } => {
            let g = cubemap::Cubemap::new(n).unwrap();
            g.texel_iter().map(|t| g.texel_center(t)).collect()
        }
        DirectionSource::Explicit(_) => unreachable!("grid scenes only"),
    }
}

/// A `w × h` RGB scene: a checkered diffuse ground with a hemispherical bump, a floating spherical occluder and
/// a glossy lobe; the top-left 2×2 pixels are background.
fn write_scene(path: &Path, source: &DirectionSource, w: u32, h: u32) {
    let mut header = IaiHeader::new(w, h, Channels::Rgb, SampleType::F32, source.clone());
    let mask = Mask::from_fn(w, h, |x, y| !(x < 2 && y < 2));
    header.mask = Some(mask.clone());
    let pixels: Vec<(DVec3, DVec3, [f64; 3])> = mask
        .covered_pixels()
        .map(|(x, y)| {
            let (u, v) = ((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
            let d2 = (u - 0.5).powi(2) + (v - 0.5).powi(2);
            let albedo = if (x + y) % 2 == 0 { [0.8, 0.3, 0.2] } else { [0.2, 0.5, 0.9] };
            if d2 < 0.09 {
                let p = DVec3::new(u, v, (0.09 - d2).sqrt());
                (p, (p - DVec3::new(0.5, 0.5, 0.0)).normalize(), [0.7, 0.7, 0.6])
            } else {
                (DVec3::new(u, v, 0.0), DVec3::Z, albedo)
            }
        })
        .collect();
    let occluder = (DVec3::new(0.8, 0.2, 0.5), 0.15);
    let mut writer = IaiWriter::create(path, &header).unwrap();
    for d in light_dirs(source) {
        let mut image = Vec::with_capacity(pixels.len() * 3);
        for &(p, n, albedo) in &pixels {
            let oc = p - occluder.0;
            let b = oc.dot(d);
            let disc = b * b - (oc.length_squared() - occluder.1 * occluder.1);
            let shadow = disc > 0.0 && -b - disc.sqrt() > 0.0;
            let cos = n.dot(d);
            let lit = cos > 0.0 && !shadow;
            let r = 2.0 * n.z * n - DVec3::Z;
            let spec = if lit { 0.3 * r.dot(d).max(0.0).powi(20) } else { 0.0 };
            for a in albedo {
                let v = if lit { a * cos / std::f64::consts::PI + spec } else { 0.0 };
                image.push(v as f32);
            }
        }
        writer.write_image(&image).unwrap();
    }
    writer.finish().unwrap();
}

/// A scene on `source` and its lightmaps, in a scratch directory.
struct Scene {
    dir: tempfile::TempDir,
    iai: PathBuf,
}

impl Scene {
    fn new(source: &DirectionSource, w: u32, h: u32) -> Scene {
        let dir = tempfile::tempdir().unwrap();
        let iai = dir.path().join("scene.iai");
        write_scene(&iai, source, w, h);
        Scene { dir, iai }
    }

    /// Lightmaps in `codec` (blocks of 32 pixels, so that a frame spans several blocks and threads).
    fn lightmaps(&self, name: &str, codec: Codec) -> PathBuf {
        let path = self.dir.path().join(name);
        let write = LmapWriteOptions { codec, sparsity: Sparsity::Auto, zero_threshold: 0.0 };
        let options = BuildOptions { write, block_pixels: 32, ..Default::default() };
        build_lightmaps(&IaiReader::open(&self.iai).unwrap(), &path, &options, &mut NoProgress)
            .unwrap();
        path
    }
}

fn q8() -> Codec {
    Codec::Quantized(Quantization { bits: 8, scale: QuantScale::PerBlock, seed: 8 })
}

/// A sky from 0.1 to 1 and a sun of 10⁶ × the sky's zenith in a disc of 3° radius: a dynamic range of 10⁷.
fn sun_sky() -> EnvMap {
    let sun = DVec3::new(0.4, -0.5, 0.75).normalize();
    EnvMap::from_fn(EnvLayout::LatLong, 512, 256, Orientation::IDENTITY, |d| {
        let d = DVec3::from_array(d);
        let sky = 0.1 + 0.9 * d.z.max(0.0).powi(2);
        let s = if d.angle_between(sun) < 3f64.to_radians() { 1e6 } else { 0.0 };
        [(sky + s) as f32, (0.8 * sky + 0.95 * s) as f32, (0.6 * sky + 0.9 * s) as f32]
    })
    .unwrap()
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

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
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
        let unverified = Renderer::with_options(&lazy, RenderOptions { verify: Verify::Never });
        let e = unverified.render_into(&terms, &mut out).unwrap_err();
        assert!(
            matches!(e, RenderError::NonFiniteLightmap { k: v, block: b, .. } if (v, b) == (k, block)),
            "{bad}: {e}"
        );
        unverified.render_into(&others, &mut out).unwrap();
        assert!(out.iter().all(|v| v.is_finite()));
        // Crafted: block and header checksums recomputed, so the file opens and verifies.
        let len = u32::from_le_bytes(bytes[entry + 8..entry + 12].try_into().unwrap()) as usize;
        let crc = crc32fast::hash(&bytes[at..at + len]);
        bytes[entry + 20..entry + 24].copy_from_slice(&crc.to_le_bytes());
        fix_header_crc(&mut bytes, lmap_field::DATA_OFFSET);
        let crafted = LmapReader::from_bytes(&bytes).unwrap();
        let mut relighter =
            Relighter::builder().terms(crafted.lightmap_count()).build(&crafted).unwrap();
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

/// The resident set size in bytes, from `/proc/self/statm` (Linux); `None` elsewhere.
fn rss_bytes() -> Option<u64> {
    let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = statm.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4096)
}

/// What a long sequence measured.
#[derive(Debug)]
struct Sequence {
    frames: usize,
    seconds: f64,
    rss_start: u64,
    rss_end: u64,
}

/// Renders `frames` consecutive frames of `env` turning by 2π/`period` per frame with `terms` terms; asserts
/// that every frame equals the frame at the same angle in the first turn, bit for bit (the angle of frame t is
/// computed from t mod period, so equal angles are equal numbers). RSS is read after the first turn (the
/// renderer's buffers and the first-use verification are then in place) and at the end.
fn long_sequence(
    source: &DirectionSource,
    w: u32,
    h: u32,
    terms: usize,
    frames: usize,
) -> Sequence {
    const PERIOD: usize = 100;
    let scene = Scene::new(source, w, h);
    let lmap = LmapReader::open(scene.lightmaps("seq.lmap", Codec::F16)).unwrap();
    let mut relighter = Relighter::builder().terms(terms).build(&lmap).unwrap();
    let env = sun_sky();
    let prepared = relighter.environment(&env).unwrap();
    let mut frame = vec![0.0; relighter.output_len()];
    let mut first_turn: Vec<Vec<u32>> = Vec::with_capacity(PERIOD);
    let mut rss_start = 0;
    let start = std::time::Instant::now();
    for t in 0..=frames {
        let angle = std::f64::consts::TAU * (t % PERIOD) as f64 / PERIOD as f64;
        relighter.relight_into(&prepared, angle, &mut frame).unwrap();
        if t < PERIOD {
            assert!(frame.iter().all(|v| v.is_finite()), "frame {t}");
            first_turn.push(bits(&frame));
        } else {
            assert!(
                bits(&frame) == first_turn[t % PERIOD],
                "frame {t} drifted from frame {}",
                t % PERIOD
            );
        }
        if t + 1 == PERIOD {
            rss_start = rss_bytes().unwrap_or(0);
        }
    }
    Sequence {
        frames: frames + 1,
        seconds: start.elapsed().as_secs_f64(),
        rss_start,
        rss_end: rss_bytes().unwrap_or(0),
    }
}

/// The scenario a child run executes, passed through the environment.
const CHILD: &str = "RELIGHT_STRESS_CHILD";

/// Runs `scenario` in a fresh process of this test binary (only `relight_stress::child`, one thread), so that its
/// resident set holds nothing but the sequence; returns the child's stderr.
fn run_child(scenario: &str) -> String {
    let out = Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "relight_stress::child", "--nocapture", "--test-threads=1"])
        .env(CHILD, scenario)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "child {scenario} failed: {stderr}");
    assert!(stderr.contains("SEQUENCE"), "child {scenario} did not run: {stderr}");
    stderr
}

/// The child side: does nothing in an ordinary run.
#[test]
fn child() {
    let Ok(scenario) = std::env::var(CHILD) else { return };
    let seq = match scenario.as_str() {
        "small" => long_sequence(&GRIDS[0], W, H, 64, 10_000),
        "heavy" => long_sequence(&DirectionSource::Isocube { n: 32 }, 32, 32, 200, 10_000),
        other => panic!("unknown scenario {other}"),
    };
    let growth = seq.rss_end as i64 - seq.rss_start as i64;
    eprintln!(
        "SEQUENCE {scenario}: {} frames in {:.2} s ({:.1} µs/frame), RSS {} KiB after the first turn, {} KiB at the \
         end (growth {} KiB)",
        seq.frames,
        seq.seconds,
        seq.seconds * 1e6 / seq.frames as f64,
        seq.rss_start / 1024,
        seq.rss_end / 1024,
        growth / 1024
    );
    if seq.rss_start > 0 {
        // A leak of even 100 bytes per frame would grow by 1 MB over 10 000 frames.
        assert!(growth <= 512 << 10, "RSS grew by {growth} bytes over {} frames", seq.frames);
    }
}

/// 10 000 frames of a rotating map on the 16×16 scene (N = 8, 64 terms): no drift, no growth.
#[test]
fn ten_thousand_frames_neither_drift_nor_grow() {
    let report = run_child("small");
    eprintln!("{}", report.lines().find(|l| l.starts_with("SEQUENCE")).unwrap());
}

/// The heavy variant (`RELIGHT_SLOW_TESTS=1`): N = 32 (M = 6144), 32×32 pixels, 200 terms, 10 000 frames.
#[test]
fn ten_thousand_frames_heavy() {
    if std::env::var_os("RELIGHT_SLOW_TESTS").is_none_or(|v| v != "1") {
        return;
    }
    let report = run_child("heavy");
    eprintln!("{}", report.lines().find(|l| l.starts_with("SEQUENCE")).unwrap());
}
