//! Render time against bytes read and error, on a synthetic 256×256 RGB scene with M = 6144 (isocube N = 32),
//! for dense f32, dense f16, sparse f16 and quantized 8-bit lightmaps, against the machine's streaming-read
//! bandwidth measured in the same run.
//!
//! Run: `cargo bench -p relight --bench render`. The run first writes the four lightmap sets (about 7.7 GB, in a
//! temporary directory deleted at the end; set `RELIGHT_BENCH_DIR=DIR` to keep them there and reuse them on the
//! next run). It ends with a Markdown table on stderr: median time per frame, bytes read, the fraction of the
//! streaming bandwidth those bytes imply, and the image error against the dense f32 render with all M terms.
//! The machine is shared: read ratios between rows of one run, not absolute times.
//!
//! The scene: an orthographic top view of a unit square of diffuse checkered ground with a hemispherical bump and
//! a floating spherical occluder, plus a white Phong lobe (exponent 20); transport
//! P(x, ω) = (albedo(x)/π · max(n·ω, 0) + 0.3 · max(r·ω, 0)²⁰) · V(x, ω). Each pixel's 6144 values are
//! transformed with haar2d on the 6 isocube faces; the sparse and quantized sets drop coefficients below a
//! threshold chosen so that 11 % of them survive (Ng et al. 2003 report 10–12 % at 6×32×32).
//! The lighting: a sky gradient plus a sun 10⁴ times brighter, projected at texel centres (× ΔΩ = 4π/M) and
//! transformed; terms are the top M′ by |μ_k|·A_k (luminance of |μ_k|).

use std::collections::BTreeMap;
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput};
use glam::{DVec3, Vec3};
use iai_io::{
    Basis, Channels, Codec, LmapHeader, LmapReader, LmapWriteOptions, LmapWriter, QuantScale,
    Quantization, Sparsity,
};
use rayon::prelude::*;
use relight::{RenderOptions, Renderer, Term, Verify};

const WIDTH: u32 = 256;
const N: u32 = 32;
const M: usize = 6 * (N * N) as usize;
const BLOCK: u32 = 256;
/// Bump this when the scene or the encodings change, so cached sets are rebuilt.
const DATA_VERSION: &str = "v1";
const TERM_COUNTS: [usize; 6] = [25, 50, 100, 200, 400, 6144];

/// Per-call wall times and per-batch CPU times per call, recorded inside the criterion loops (seconds), by case.
static TIMES: Mutex<BTreeMap<String, Samples>> = Mutex::new(BTreeMap::new());

/// Wall times per call, and CPU times per call (one per batch).
type Samples = (Vec<f64>, Vec<f64>);

fn median(v: &[f64]) -> Option<f64> {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied()
}

/// The median wall time per call and the median CPU time per call of `case`.
fn medians(case: &str) -> Option<(f64, f64)> {
    let times = TIMES.lock().unwrap();
    let (wall, cpu) = times.get(case)?;
    Some((median(wall)?, median(cpu)?))
}

/// CPU time of this process so far, summed over its threads (nanoseconds on a CPU, from the scheduler).
fn cpu_seconds() -> f64 {
    let mut ns = 0u64;
    if let Ok(tasks) = std::fs::read_dir("/proc/self/task") {
        for t in tasks.flatten() {
            if let Ok(s) = std::fs::read_to_string(t.path().join("schedstat")) {
                ns += s.split_whitespace().next().and_then(|x| x.parse::<u64>().ok()).unwrap_or(0);
            }
        }
    }
    ns as f64 * 1e-9
}

/// Runs `f` under criterion and records each call's wall time and each batch's CPU time per call for the
/// report. On a shared machine the wall time includes waiting for a core; the CPU time does not.
fn bench(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    case: &str,
    mut f: impl FnMut(),
) {
    g.bench_function(case, |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            let mut walls = Vec::with_capacity(iters as usize);
            let cpu0 = cpu_seconds();
            for _ in 0..iters {
                let t = Instant::now();
                f();
                let d = t.elapsed();
                walls.push(d.as_secs_f64());
                total += d;
            }
            let cpu = (cpu_seconds() - cpu0) / iters as f64;
            let mut times = TIMES.lock().unwrap();
            let e = times.entry(case.to_owned()).or_default();
            e.0.extend(walls);
            e.1.push(cpu);
            total
        })
    });
}

// ---------------------------------------------------------------------------------------------------------------
// The synthetic scene.

struct Sphere {
    center: Vec3,
    radius: f32,
}

impl Sphere {
    /// Whether the ray p + tω, t > 0, hits the sphere (p outside it or on its surface).
    fn blocks(&self, p: Vec3, w: Vec3) -> bool {
        let oc = p - self.center;
        let b = oc.dot(w);
        let c = oc.length_squared() - self.radius * self.radius;
        let disc = b * b - c;
        // Outside the sphere: the nearer intersection must lie ahead; inside it, every ray is blocked.
        disc > 0.0 && (c < -1e-5 || -b - disc.sqrt() > 1e-4 * self.radius)
    }
}

struct Scene {
    dirs: Vec<Vec3>,
    bump: Sphere,
    occluder: Sphere,
}

impl Scene {
    fn new() -> Scene {
        let grid = isocube::Isocube::new(N).unwrap();
        let dirs = grid.texel_iter().map(|t| grid.texel_center(t).as_vec3()).collect();
        Scene {
            dirs,
            bump: Sphere { center: Vec3::new(0.5, 0.5, 0.0), radius: 0.3 },
            occluder: Sphere { center: Vec3::new(0.78, 0.28, 0.45), radius: 0.12 },
        }
    }

    /// The surface point, normal and albedo seen by pixel (x, y).
    fn surface(&self, x: u32, y: u32) -> (Vec3, Vec3, [f32; 3]) {
        let u = (x as f32 + 0.5) / WIDTH as f32;
        let v = 1.0 - (y as f32 + 0.5) / WIDTH as f32;
        let d2 = (u - 0.5).powi(2) + (v - 0.5).powi(2);
        let r2 = self.bump.radius * self.bump.radius;
        let checker = ((u * 8.0) as i32 + (v * 8.0) as i32) % 2 == 0;
        let albedo = if checker { [0.8, 0.35, 0.2] } else { [0.25, 0.5, 0.8] };
        if d2 < r2 {
            let p = Vec3::new(u, v, (r2 - d2).sqrt());
            (p, (p - self.bump.center).normalize(), [0.7, 0.7, 0.65])
        } else {
            (Vec3::new(u, v, 0.0), Vec3::Z, albedo)
        }
    }

    /// The pixel's transport over all M directions: `out[c][i]`, the diffuse part per channel plus the lobe.
    fn transport(&self, x: u32, y: u32, out: &mut [Vec<f32>; 3]) {
        let (p, n, albedo) = self.surface(x, y);
        let on_ground = n == Vec3::Z;
        let r = (2.0 * n.z * n - Vec3::Z).normalize(); // mirror of the view direction +z
        for (i, &w) in self.dirs.iter().enumerate() {
            let cos = n.dot(w);
            let visible =
                cos > 0.0 && !(on_ground && self.bump.blocks(p, w)) && !self.occluder.blocks(p, w);
            let (diffuse, spec) = if visible {
                (cos / std::f32::consts::PI, 0.3 * r.dot(w).max(0.0).powi(20))
            } else {
                (0.0, 0.0)
            };
            for c in 0..3 {
                out[c][i] = albedo[c] * diffuse + spec;
            }
        }
    }
}

/// The lighting: a sky gradient and a small sun 10⁴ times brighter, RGB.
fn sky(d: DVec3) -> [f32; 3] {
    let sun = DVec3::new(0.4, -0.3, 0.87).normalize();
    let up = d.z.max(0.0) as f32;
    let base = [0.3 + 0.5 * up, 0.4 + 0.5 * up, 0.6 + 0.6 * up];
    let s = if d.dot(sun) > 0.995 { 1e4 } else { 0.0 };
    [base[0] + s, base[1] + 0.9 * s, base[2] + 0.8 * s]
}

/// Lighting coefficients μ (RGB) on the isocube grid: point samples × ΔΩ, Haar per face.
fn lighting() -> Vec<[f32; 3]> {
    let grid = isocube::Isocube::new(N).unwrap();
    let d_omega = (4.0 * std::f64::consts::PI / M as f64) as f32;
    let haar = haar2d::Haar2d::new(N as usize).unwrap();
    let mut planes = [vec![0f32; M], vec![0f32; M], vec![0f32; M]];
    for (i, t) in grid.texel_iter().enumerate() {
        let l = sky(grid.texel_center(t));
        for c in 0..3 {
            planes[c][i] = l[c] * d_omega;
        }
    }
    for p in &mut planes {
        haar.forward_batch(p);
    }
    (0..M).map(|k| [planes[0][k], planes[1][k], planes[2][k]]).collect()
}

/// The top `count` terms by area-weighted priority |μ_k|·A_k (isocube: A_k = texels of the support × ΔΩ).
fn select(mu: &[[f32; 3]], count: usize) -> Vec<Term> {
    let haar = haar2d::Haar2d::new(N as usize).unwrap();
    let face = (N * N) as usize;
    let mut order: Vec<(f32, usize)> = mu
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let lum = 0.2126 * m[0].abs() + 0.7152 * m[1].abs() + 0.0722 * m[2].abs();
            (lum * haar.support(k % face).texel_count() as f32, k)
        })
        .collect();
    order.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    order.iter().take(count).map(|&(_, k)| Term { k: k as u32, weight: mu[k] }).collect()
}

// ---------------------------------------------------------------------------------------------------------------
// The lightmap sets.

struct Encoding {
    name: &'static str,
    options: LmapWriteOptions,
}

fn encodings(threshold: f32) -> Vec<Encoding> {
    let o = |codec, sparsity, zero_threshold| LmapWriteOptions { codec, sparsity, zero_threshold };
    vec![
        Encoding { name: "dense f32", options: o(Codec::F32, Sparsity::Dense, 0.0) },
        Encoding { name: "dense f16", options: o(Codec::F16, Sparsity::Dense, 0.0) },
        Encoding { name: "sparse f16", options: o(Codec::F16, Sparsity::Auto, threshold) },
        Encoding {
            name: "quantized 8-bit",
            options: o(
                Codec::Quantized(Quantization { bits: 8, scale: QuantScale::PerBlock, seed: 1 }),
                Sparsity::Auto,
                threshold,
            ),
        },
    ]
}

/// One pixel's coefficients `[c][k]`: the transport transformed per face.
fn coefficients(scene: &Scene, haar: &haar2d::Haar2d, x: u32, y: u32, out: &mut [Vec<f32>; 3]) {
    scene.transport(x, y, out);
    for plane in out.iter_mut() {
        haar.forward_batch(plane);
    }
}

/// The threshold that keeps `keep` of the coefficients (max over channels), from every 61st pixel.
fn threshold_for(scene: &Scene, keep: f64) -> f32 {
    let haar = haar2d::Haar2d::new(N as usize).unwrap();
    let pixels: Vec<u32> = (0..WIDTH * WIDTH).step_by(61).collect();
    let mut mags: Vec<f32> = pixels
        .par_iter()
        .flat_map_iter(|&i| {
            let mut out = [vec![0f32; M], vec![0f32; M], vec![0f32; M]];
            coefficients(scene, &haar, i % WIDTH, i / WIDTH, &mut out);
            (0..M).map(move |k| out[0][k].abs().max(out[1][k].abs()).max(out[2][k].abs()))
        })
        .collect();
    let at = ((1.0 - keep) * mags.len() as f64) as usize;
    let (_, t, _) = mags.select_nth_unstable_by(at, f32::total_cmp);
    *t
}

/// Writes the four sets into `dir` (or reuses them if a previous run of this version wrote them).
fn lightmap_sets(dir: &Path) -> Vec<(&'static str, PathBuf)> {
    let scene = Scene::new();
    let marker = dir.join(format!("complete-{DATA_VERSION}"));
    let threshold = if marker.exists() {
        std::fs::read_to_string(&marker).unwrap().trim().parse().unwrap()
    } else {
        threshold_for(&scene, 0.11)
    };
    let encs = encodings(threshold);
    let paths: Vec<(&'static str, PathBuf)> = encs
        .iter()
        .map(|e| (e.name, dir.join(format!("{}-{DATA_VERSION}.lmap", e.name.replace(' ', "-")))))
        .collect();
    if marker.exists() {
        eprintln!("reusing the lightmap sets in {} (threshold {threshold:e})", dir.display());
        return paths;
    }
    eprintln!("writing the lightmap sets to {} (threshold {threshold:e}) …", dir.display());
    let t0 = Instant::now();
    let solid = (4.0 * std::f64::consts::PI / M as f64) as f32;
    let haar = haar2d::Haar2d::new(N as usize).unwrap();
    let supports: Vec<f32> =
        (0..M).map(|k| haar.support(k % (N * N) as usize).texel_count() as f32 * solid).collect();
    let header =
        LmapHeader::new(Basis::IsoHaar { n: N }, WIDTH, WIDTH, Channels::Rgb, BLOCK, supports);
    let mut writers: Vec<LmapWriter> = encs
        .iter()
        .zip(&paths)
        .map(|(e, (_, p))| LmapWriter::create(p, &header, &e.options).unwrap())
        .collect();
    let mut tile = vec![0f32; BLOCK as usize * 3 * M];
    for b in 0..header.block_count() {
        let r = header.block_range(b);
        tile[..r.len() * 3 * M].par_chunks_mut(3 * M).enumerate().for_each_init(
            || [vec![0f32; M], vec![0f32; M], vec![0f32; M]],
            |planes, (j, px)| {
                let i = (r.start + j) as u32;
                coefficients(&scene, &haar, i % WIDTH, i / WIDTH, planes);
                for c in 0..3 {
                    px[c * M..(c + 1) * M].copy_from_slice(&planes[c]);
                }
            },
        );
        let tile = &tile[..r.len() * 3 * M];
        writers.par_iter_mut().for_each(|w| w.write_tile(b, tile).unwrap());
    }
    for (w, (name, _)) in writers.into_iter().zip(&paths) {
        let s = w.finish().unwrap();
        eprintln!(
            "  {name}: {:.1} MB, blocks by encoding {:?}",
            s.file_bytes as f64 / 1e6,
            s.blocks_by_encoding
        );
    }
    std::fs::write(&marker, threshold.to_string()).unwrap();
    eprintln!("  written in {:.0} s", t0.elapsed().as_secs_f64());
    paths
}

// ---------------------------------------------------------------------------------------------------------------
// Benchmarks.

/// Bytes of the buffer the bandwidth baseline streams: far beyond any cache of this machine.
const STREAM_BYTES: usize = 2 << 30;

fn bandwidth(c: &mut Criterion, buf: &[f32]) {
    let mut g = c.benchmark_group("streaming read");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    g.throughput(Throughput::Bytes(STREAM_BYTES as u64));
    bench(&mut g, "sum 2 GiB f32, 1 thread", || {
        black_box(sum(black_box(buf)));
    });
    bench(&mut g, "sum 2 GiB f32, 2 threads", || {
        let s: f32 = buf.par_chunks(1 << 20).map(sum).sum();
        black_box(s);
    });
    g.finish();
}

/// A sum with 16 independent accumulators, so it is bound by memory, not by the latency of the adds.
fn sum(v: &[f32]) -> f32 {
    let mut acc = [0f32; 16];
    let mut chunks = v.chunks_exact(16);
    for c in &mut chunks {
        for i in 0..16 {
            acc[i] += c[i];
        }
    }
    acc.iter().sum::<f32>() + chunks.remainder().iter().sum::<f32>()
}

/// iai-io's reference kernel in the loop of its crate docs, parallel over blocks like the renderer.
fn reference_render(lmap: &LmapReader, terms: &[Term], out: &mut [f32]) {
    let bp = lmap.header().block_pixels as usize;
    out.par_chunks_mut(3 * bp).enumerate().for_each(|(b, acc)| {
        acc.fill(0.0);
        for t in terms {
            lmap.block(t.k as usize, b).accumulate_into(t.weight, acc);
        }
    });
}

fn relative_l2(a: &[f32], reference: &[f32]) -> f64 {
    let (mut num, mut den) = (0f64, 0f64);
    for (&x, &r) in a.iter().zip(reference) {
        num += (x as f64 - r as f64).powi(2);
        den += (r as f64).powi(2);
    }
    (num / den).sqrt()
}

struct Row {
    case: String,
    encoding: &'static str,
    terms: usize,
    bytes: u64,
    error: f64,
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    let keep = std::env::var_os("RELIGHT_BENCH_DIR").map(PathBuf::from);
    let temp = tempfile::tempdir().unwrap();
    let dir = keep.clone().unwrap_or_else(|| temp.path().to_owned());
    std::fs::create_dir_all(&dir).unwrap();
    let sets = lightmap_sets(&dir);

    let stream = vec![1f32; STREAM_BYTES / 4];
    bandwidth(&mut c, &stream);
    drop(stream);

    let mu = lighting();
    let term_sets: Vec<Vec<Term>> = TERM_COUNTS.iter().map(|&n| select(&mu, n)).collect();
    let mut rows = Vec::new();
    let mut reference_all: Option<Vec<f32>> = None;
    for (name, path) in &sets {
        // SAFETY: the benchmark owns these files and nothing modifies them while they are mapped.
        let lmap = unsafe { LmapReader::open_mmap(path) }.unwrap();
        let renderer = Renderer::with_options(&lmap, RenderOptions { verify: Verify::Never });
        let mut out = vec![0f32; renderer.output_len()];
        if reference_all.is_none() {
            // The first set is dense f32: its render with all M terms is the reference of every error.
            renderer.render_into(&term_sets[TERM_COUNTS.len() - 1], &mut out).unwrap();
            reference_all = Some(out.clone());
        }
        let reference = reference_all.as_ref().unwrap();
        let mut g = c.benchmark_group(format!("render 256x256 rgb, {name}"));
        g.sample_size(10)
            .measurement_time(Duration::from_secs(3))
            .warm_up_time(Duration::from_millis(500));
        for (terms, &n) in term_sets.iter().zip(&TERM_COUNTS) {
            let cost = renderer.cost(terms).unwrap();
            g.throughput(Throughput::Bytes(cost.bytes_read()));
            let case = format!("{name}, M'={n}");
            bench(&mut g, &case, || renderer.render_into(black_box(terms), &mut out).unwrap());
            renderer.render_into(terms, &mut out).unwrap();
            rows.push(Row {
                case,
                encoding: name,
                terms: n,
                bytes: cost.bytes_read(),
                error: relative_l2(&out, reference),
            });
            if n == 200 {
                let case = format!("{name}, M'={n}, iai-io accumulate_into");
                bench(&mut g, &case, || reference_render(&lmap, black_box(terms), &mut out));
            }
        }
        g.finish();
    }
    c.final_summary();

    // The report.
    let bw1 = medians("sum 2 GiB f32, 1 thread").map(|t| STREAM_BYTES as f64 / t.0);
    let bw2 = medians("sum 2 GiB f32, 2 threads").map(|t| STREAM_BYTES as f64 / t.0);
    eprintln!();
    eprintln!(
        "streaming read bandwidth: {:.1} GB/s (1 thread), {:.1} GB/s (2 threads)",
        bw1.unwrap_or(f64::NAN) / 1e9,
        bw2.unwrap_or(f64::NAN) / 1e9
    );
    eprintln!();
    eprintln!(
        "| lightmaps | M′ | time per frame | CPU per frame | bytes read | GB/s | % of 2-thread bandwidth | vs iai-io kernel | image error |"
    );
    eprintln!("|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in &rows {
        let Some((t, cpu)) = medians(&r.case) else { continue };
        let gbs = r.bytes as f64 / t;
        let vs = medians(&format!("{}, iai-io accumulate_into", r.case))
            .map(|t0| format!("{:.2}× faster", t0.0 / t))
            .unwrap_or_default();
        eprintln!(
            "| {} | {} | {:.2} ms | {:.2} ms | {:.1} MB | {:.1} | {:.0} % | {} | {:.2e} |",
            r.encoding,
            r.terms,
            t * 1e3,
            cpu * 1e3,
            r.bytes as f64 / 1e6,
            gbs / 1e9,
            100.0 * gbs / bw2.unwrap_or(f64::NAN),
            vs,
            r.error
        );
    }
    drop(temp);
}
