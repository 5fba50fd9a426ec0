//! Render time against bytes read and image error, on a synthetic 256×256 RGB scene with M = 6144 (isocube
//! N = 32), for dense f32, dense f16, sparse f16, quantized 8-bit and colour-frame fixed-point lightmaps
//! (`--precision frame`, issue 15), against brute force (eq. 3 from
//! the `.iai`) and spherical harmonics with the same number of terms, and the machine's streaming-read bandwidth,
//! all measured in the same run; plus lighting projection and selection per frame.
//!
//! Run: `cargo bench -p relight --bench render`. The run first writes the scene's `.iai` (f16, 2.4 GB) and
//! builds its lightmap sets with `relight::build_lightmaps` (about 6 GB more), in a temporary directory deleted at
//! the end; set `RELIGHT_BENCH_DIR=DIR` to keep them there and reuse them on the next run. It ends with Markdown
//! tables on stderr: median time and CPU time per frame, bytes read, the fraction of the streaming bandwidth
//! those bytes imply, and the image error (relative L2, eq. 16's square root) against brute force.
//! The machine is shared: compare rows of one run, not runs.
//!
//! The scene: an orthographic top view of a unit square of diffuse checkered ground with a hemispherical bump and
//! a floating spherical occluder, plus a white Phong lobe (exponent 20); transport
//! P(x, ω) = (albedo(x)/π · max(n·ω, 0) + 0.3 · max(r·ω, 0)²⁰) · V(x, ω), stored as f16 for the 6144 isocube
//! directions. The sparse and quantized sets drop the coefficients c_k of each pixel and channel with
//! |c_k| < T·‖c‖, T chosen so that 11 % of the pixel-lightmap entries survive (Ng et al. 2003 report 10–12 % at
//! 6×32×32). The lighting: a sky gradient plus a sun 10⁴ times brighter (a 512×256 lat-long map), area-sampled;
//! wavelet terms are the top M′ by |μ_k|·A_k, SH terms the top M′ of degree ≤ 19 (400 coefficients) by |μ_k|.

use std::collections::BTreeMap;
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput};
use glam::Vec3;
use iai_io::{
    Basis, Channels, Codec, DirectionSource, IaiHeader, IaiReader, IaiWriter, LmapReader,
    LmapWriteOptions, QuantScale, Quantization, SampleType, Sparsity,
};
use rayon::prelude::*;
use relight::metrics::relative_l2_error;
use relight::{
    BuildOptions, NoProgress, Prefetch, Priority, Projector, RenderOptions, Renderer, Sampling,
    Selector, Term, Verify, WaveletBasis, brute_force_env,
};

const WIDTH: u32 = 256;
const N: u32 = 32;
const M: usize = 6 * (N * N) as usize;
/// Pixels per block: `relight build`'s default. Blocks of 256 (Ng et al.'s, with one-byte indices) were measured
/// slower here: four times as many payloads to start per frame, and a four times larger index table.
const BLOCK: u32 = relight::DEFAULT_BLOCK_PIXELS;
/// The SH degree of the baseline: (19 + 1)² = 400 coefficients, the largest budget below M.
const SH_ORDER: u32 = 19;
/// Bump these when the scene or the lightmap sets change, so cached files are rebuilt.
const SCENE_VERSION: &str = "v2";
const DATA_VERSION: &str = "v3";
/// The version of the colour-frame set alone (added after the others, whose cached files stay valid).
const FRAME_VERSION: &str = "v1";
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
// The synthetic scene (shared with the codec experiment).

#[path = "support/scene.rs"]
mod scene;
use scene::{Scene, sky};

#[path = "support/plain.rs"]
mod plain;

// ---------------------------------------------------------------------------------------------------------------
// The files.

/// Writes the scene's `.iai` (f16, isocube N = 32), images computed in parallel batches.
fn write_iai(path: &Path, scene: &Scene) {
    let grid = isocube::Isocube::new(N).unwrap();
    let dirs: Vec<Vec3> = grid.texel_iter().map(|t| grid.texel_center(t).as_vec3()).collect();
    let header = IaiHeader::new(
        WIDTH,
        WIDTH,
        Channels::Rgb,
        SampleType::F16,
        DirectionSource::Isocube { n: N },
    );
    let mut w = IaiWriter::create(path, &header).unwrap();
    let per = header.samples_per_image();
    let mut batch = vec![0f32; 32 * per];
    for chunk in dirs.chunks(32) {
        batch[..chunk.len() * per]
            .par_chunks_mut(per)
            .zip(chunk)
            .for_each(|(img, &d)| scene.image(d, img));
        for img in batch[..chunk.len() * per].chunks_exact(per) {
            w.write_image(img).unwrap();
        }
    }
    w.finish().unwrap();
}

/// The relative threshold T that keeps `keep` of the pixel-lightmap entries: the quantile of
/// max over channels of |c_k| / ‖c‖ over every 61st pixel.
fn threshold_for(iai: &IaiReader, keep: f64) -> f64 {
    let basis = WaveletBasis::from_basis(Basis::IsoHaar { n: N }).unwrap();
    let p = iai.covered_pixels();
    let pixels: Vec<usize> = (0..p).step_by(61).collect();
    let mut ratios: Vec<f64> = pixels
        .par_iter()
        .flat_map_iter(|&px| {
            let mut tile = vec![0f32; 3 * M];
            iai.read_tile_into(px..px + 1, &mut tile).unwrap();
            let mut planes: Vec<Vec<f64>> = (0..3)
                .map(|c| tile[c * M..(c + 1) * M].iter().map(|&v| v as f64).collect())
                .collect();
            let norms: Vec<f64> = planes
                .iter_mut()
                .map(|v| {
                    basis.forward(v);
                    v.iter().map(|x| x * x).sum::<f64>().sqrt()
                })
                .collect();
            (0..M).map(move |k| {
                (0..3)
                    .map(|c| if norms[c] > 0.0 { planes[c][k].abs() / norms[c] } else { 0.0 })
                    .fold(0.0, f64::max)
            })
        })
        .collect();
    let at = ((1.0 - keep) * ratios.len() as f64) as usize;
    let (_, t, _) = ratios.select_nth_unstable_by(at, f64::total_cmp);
    *t
}

struct Set {
    name: &'static str,
    path: PathBuf,
}

/// Writes the `.iai` and builds the lightmap sets into `dir`, reusing those an earlier run of the same version
/// left there (every writer renames its file into place only when it is complete).
fn files(dir: &Path) -> (PathBuf, Vec<Set>, PathBuf) {
    let iai_path = dir.join(format!("scene-{SCENE_VERSION}.iai"));
    let name = |n: &str| dir.join(format!("{}-{DATA_VERSION}.lmap", n.replace(' ', "-")));
    let names = ["dense f32", "dense f16", "sparse f16", "quantized 8-bit"];
    let mut sets: Vec<Set> = names.iter().map(|&n| Set { name: n, path: name(n) }).collect();
    sets.push(Set {
        name: "colour frame",
        path: dir.join(format!("colour-frame-{DATA_VERSION}-{FRAME_VERSION}.lmap")),
    });
    let sh_path = name("sh");
    if iai_path.exists() {
        eprintln!("reusing {}", iai_path.display());
    } else {
        let t0 = Instant::now();
        eprintln!("writing {} …", iai_path.display());
        write_iai(&iai_path, &Scene::new(WIDTH));
        eprintln!("  {:.0} s", t0.elapsed().as_secs_f64());
    }
    // SAFETY: the benchmark owns these files and nothing modifies them while they are mapped.
    let iai = unsafe { IaiReader::open_mmap(&iai_path) }.unwrap();
    let threshold = std::sync::OnceLock::new();
    let threshold = || {
        *threshold.get_or_init(|| {
            let t = threshold_for(&iai, 0.11);
            eprintln!("  relative threshold for 11 % non-zeros: {t:.4e}");
            t
        })
    };
    let q8 = Codec::Quantized(Quantization { bits: 8, scale: QuantScale::PerBlock, seed: 1 });
    let o = |codec, sparsity| LmapWriteOptions { codec, sparsity, zero_threshold: 0.0 };
    let builds = [
        (o(Codec::F32, Sparsity::Dense), false, None),
        (o(Codec::F16, Sparsity::Dense), false, None),
        (o(Codec::F16, Sparsity::Auto), true, None),
        (o(q8, Sparsity::Auto), true, None),
        (o(Codec::F16, Sparsity::Dense), false, Some(relight::FRAME_GAMMA)),
    ];
    for (set, (write, sparse, colour_frame)) in sets.iter().zip(builds) {
        if set.path.exists() {
            eprintln!("reusing {}", set.path.display());
            continue;
        }
        let t = Instant::now();
        let threshold = if sparse { threshold() } else { 0.0 };
        let options = BuildOptions {
            write,
            threshold,
            block_pixels: BLOCK,
            colour_frame,
            ..BuildOptions::default()
        };
        let r = relight::build_lightmaps(&iai, &set.path, &options, &mut NoProgress).unwrap();
        eprintln!(
            "  {}: {:.1} MB in {:.0} s, {:.1} % entries dropped, blocks by encoding {:?}",
            set.name,
            r.summary.file_bytes as f64 / 1e6,
            t.elapsed().as_secs_f64(),
            100.0 * r.dropped_entries as f64 / r.entries as f64,
            r.summary.blocks_by_encoding
        );
    }
    if sh_path.exists() {
        eprintln!("reusing {}", sh_path.display());
    } else {
        let t = Instant::now();
        let options = BuildOptions {
            basis: Some(Basis::Sh { order: SH_ORDER }),
            block_pixels: BLOCK,
            ..BuildOptions::default()
        };
        let r = relight::build_lightmaps(&iai, &sh_path, &options, &mut NoProgress).unwrap();
        eprintln!(
            "  sh (degree {SH_ORDER}): {:.1} MB in {:.0} s",
            r.summary.file_bytes as f64 / 1e6,
            t.elapsed().as_secs_f64()
        );
    }
    (iai_path, sets, sh_path)
}

// ---------------------------------------------------------------------------------------------------------------
// Benchmarks.

/// Bytes of the buffer the bandwidth baseline streams: far beyond any cache of this machine.
const STREAM_BYTES: usize = 2 << 30;

fn bandwidth(c: &mut Criterion) {
    let buf = vec![1f32; STREAM_BYTES / 4];
    let mut g = c.benchmark_group("streaming read");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    g.throughput(Throughput::Bytes(STREAM_BYTES as u64));
    bench(&mut g, "sum 2 GiB f32, 1 thread", || {
        black_box(sum(black_box(&buf)));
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

/// The candidate kernel the renderer's were chosen against (a plain per-block loop), parallel over blocks like the
/// renderer.
fn reference_render(lmap: &LmapReader, terms: &[Term], out: &mut [f32]) {
    let bp = lmap.header().block_pixels as usize;
    out.par_chunks_mut(3 * bp).enumerate().for_each(|(b, acc)| {
        acc.fill(0.0);
        for t in terms {
            plain::add_plain(lmap.block(t.k as usize, b), t.weight, acc);
        }
    });
}

struct Row {
    case: String,
    what: String,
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
    let (iai_path, sets, sh_path) = files(&dir);
    let env = sky();
    let mut rows = Vec::new();
    let mut prefetch_rows = Vec::new();

    bandwidth(&mut c);

    // Brute force, the reference of every error.
    // SAFETY: as above.
    let iai = unsafe { IaiReader::open_mmap(&iai_path) }.unwrap();
    let brute = brute_force_env(&iai, &env, 0.0, Sampling::Area).unwrap();
    {
        let mut g = c.benchmark_group("brute force 256x256 rgb");
        g.sample_size(10)
            .measurement_time(Duration::from_secs(10))
            .warm_up_time(Duration::from_secs(1));
        let bytes = (iai.direction_count() * iai.covered_pixels() * 3 * 2) as u64;
        g.throughput(Throughput::Bytes(bytes));
        let case = "brute force eq. 3, f16 .iai".to_owned();
        bench(&mut g, &case, || {
            black_box(brute_force_env(&iai, &env, 0.0, Sampling::Area).unwrap());
        });
        rows.push(Row { case, what: "brute force (eq. 3)".into(), terms: M, bytes, error: 0.0 });
        g.finish();
    }

    // Lighting projection and selection per frame, on the wavelet grid.
    let first =
        LmapReader::open_with(&sets[0].path, &iai_io::ReadOptions::structure_only()).unwrap();
    {
        let mut g = c.benchmark_group("lighting per frame, isocube N=32");
        g.sample_size(20)
            .measurement_time(Duration::from_secs(2))
            .warm_up_time(Duration::from_millis(500));
        for sampling in [Sampling::Area, Sampling::Point] {
            let projector = Projector::for_lmap(first.header(), &env, sampling).unwrap();
            let mut lighting = projector.new_lighting();
            let mut selector = Selector::for_lmap(Priority::Area, &first);
            let mut terms = Vec::new();
            let mut t = 0.0;
            let case = format!("project ({sampling} sampling) + select 200");
            bench(&mut g, &case, || {
                t += 0.05;
                projector.project_into(t, &mut lighting).unwrap();
                selector.select_into(lighting.coefficients(), 200, &mut terms).unwrap();
                black_box(&terms);
            });
            rows.push(Row {
                case,
                what: format!("projection ({sampling}) + selection"),
                terms: 200,
                bytes: 0,
                error: f64::NAN,
            });
        }
        g.finish();
    }

    // The wavelet renders.
    let projector = Projector::for_lmap(first.header(), &env, Sampling::Area).unwrap();
    let mu = projector.project(0.0).unwrap();
    let mut selector = Selector::for_lmap(Priority::Area, &first);
    let term_sets: Vec<Vec<Term>> =
        TERM_COUNTS.iter().map(|&n| selector.select(mu.coefficients(), n).unwrap()).collect();
    drop(first);
    for set in &sets {
        // SAFETY: as above.
        let lmap = unsafe { LmapReader::open_mmap(&set.path) }.unwrap();
        let renderer = Renderer::with_options(
            &lmap,
            RenderOptions { verify: Verify::Never, ..RenderOptions::default() },
        );
        let mut out = vec![0f32; renderer.output_len()];
        let mut g = c.benchmark_group(format!("render 256x256 rgb, {}", set.name));
        g.sample_size(10)
            .measurement_time(Duration::from_secs(3))
            .warm_up_time(Duration::from_millis(500));
        for (terms, &n) in term_sets.iter().zip(&TERM_COUNTS) {
            let cost = renderer.cost(terms).unwrap();
            g.throughput(Throughput::Bytes(cost.bytes_read()));
            let case = format!("{}, M'={n}", set.name);
            bench(&mut g, &case, || renderer.render_into(black_box(terms), &mut out).unwrap());
            renderer.render_into(terms, &mut out).unwrap();
            let error = relative_l2_error(&out, &brute).unwrap();
            rows.push(Row {
                case,
                what: set.name.into(),
                terms: n,
                bytes: cost.bytes_read(),
                error,
            });
            if n == 200 {
                let case = format!("{}, M'={n}, plain loop", set.name);
                bench(&mut g, &case, || reference_render(&lmap, black_box(terms), &mut out));
                prefetch_rows.push((set.name, prefetch_side_by_side(&lmap, terms)));
            }
        }
        g.finish();
    }

    // Spherical harmonics with the same number of terms.
    {
        // SAFETY: as above.
        let lmap = unsafe { LmapReader::open_mmap(&sh_path) }.unwrap();
        let renderer = Renderer::with_options(
            &lmap,
            RenderOptions { verify: Verify::Never, ..RenderOptions::default() },
        );
        let projector = Projector::for_lmap(lmap.header(), &env, Sampling::Area).unwrap();
        let mu = projector.project(0.0).unwrap();
        let mut selector = Selector::for_lmap(Priority::Magnitude, &lmap);
        let mut out = vec![0f32; renderer.output_len()];
        let mut g = c.benchmark_group("render 256x256 rgb, SH");
        g.sample_size(10)
            .measurement_time(Duration::from_secs(3))
            .warm_up_time(Duration::from_millis(500));
        for &n in TERM_COUNTS.iter().filter(|&&n| n <= lmap.lightmap_count()) {
            let terms = selector.select(mu.coefficients(), n).unwrap();
            let cost = renderer.cost(&terms).unwrap();
            g.throughput(Throughput::Bytes(cost.bytes_read()));
            let case = format!("SH degree {SH_ORDER}, M'={n}");
            bench(&mut g, &case, || renderer.render_into(black_box(&terms), &mut out).unwrap());
            renderer.render_into(&terms, &mut out).unwrap();
            let error = relative_l2_error(&out, &brute).unwrap();
            rows.push(Row {
                case,
                what: "SH (dense f32)".into(),
                terms: n,
                bytes: cost.bytes_read(),
                error,
            });
        }
        g.finish();
    }
    c.final_summary();
    report(&rows);
    report_prefetch(&prefetch_rows);
    drop(temp);
}

/// Frames per strategy in [`prefetch_side_by_side`].
const PREFETCH_FRAMES: usize = 60;

/// The block kernels' [`Prefetch`] strategies on one set: frames rendered alternately with each (cold data: a
/// frame reads more than the last-level cache holds), checked to give the same bits; the median frame time
/// (seconds) of each, in the order of [`PREFETCHES`].
fn prefetch_side_by_side(lmap: &LmapReader, terms: &[Term]) -> [f64; 3] {
    let renderers = PREFETCHES.map(|prefetch| {
        let options = RenderOptions { verify: Verify::Never, prefetch, ..RenderOptions::default() };
        Renderer::with_options(lmap, options)
    });
    let mut expected = vec![0f32; renderers[0].output_len()];
    renderers[0].render_into(terms, &mut expected).unwrap();
    let mut out = expected.clone();
    let mut times = [(); 3].map(|_| Vec::with_capacity(PREFETCH_FRAMES));
    for _ in 0..PREFETCH_FRAMES {
        for ((r, t), prefetch) in renderers.iter().zip(&mut times).zip(PREFETCHES) {
            let start = Instant::now();
            r.render_into(black_box(terms), &mut out).unwrap();
            t.push(start.elapsed().as_secs_f64());
            assert!(
                out.iter().zip(&expected).all(|(a, b)| a.to_bits() == b.to_bits()),
                "{prefetch:?} changed the image"
            );
        }
    }
    times.map(|t| median(&t).unwrap_or(f64::NAN))
}

const PREFETCHES: [Prefetch; 3] = [Prefetch::Head, Prefetch::Whole, Prefetch::Off];

/// The table of [`prefetch_side_by_side`].
fn report_prefetch(rows: &[(&str, [f64; 3])]) {
    eprintln!();
    eprintln!(
        "The kernels' prefetch strategies side by side at M′ = 200 (`relight::Prefetch`; frames alternating \
         Head, Whole, Off, {PREFETCH_FRAMES} each, median; the same bits checked):"
    );
    eprintln!();
    eprintln!("| set | Head | Whole | Off | Whole ÷ Head | Off ÷ Head |");
    eprintln!("|---|---:|---:|---:|---:|---:|");
    for (name, [head, whole, off]) in rows {
        eprintln!(
            "| {name} | {} | {} | {} | {:.2} | {:.2} |",
            fmt_time(*head),
            fmt_time(*whole),
            fmt_time(*off),
            whole / head,
            off / head
        );
    }
}

fn report(rows: &[Row]) {
    let bw1 = medians("sum 2 GiB f32, 1 thread").map(|t| STREAM_BYTES as f64 / t.0);
    let bw2 = medians("sum 2 GiB f32, 2 threads").map(|t| STREAM_BYTES as f64 / t.0);
    let brute = medians("brute force eq. 3, f16 .iai").map(|t| t.0);
    eprintln!();
    eprintln!(
        "streaming read bandwidth: {:.1} GB/s (1 thread), {:.1} GB/s (2 threads)",
        bw1.unwrap_or(f64::NAN) / 1e9,
        bw2.unwrap_or(f64::NAN) / 1e9
    );
    eprintln!();
    eprintln!(
        "| method | M′ | time per frame | CPU per frame | speed-up vs brute force | bytes read | GB/s | % of 2-thread bandwidth | vs plain loop | image error |"
    );
    eprintln!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in rows {
        let Some((t, cpu)) = medians(&r.case) else { continue };
        let (gbs, pct) = if r.bytes > 0 {
            let gbs = r.bytes as f64 / t;
            (format!("{:.1}", gbs / 1e9), format!("{:.0} %", 100.0 * gbs / bw2.unwrap_or(f64::NAN)))
        } else {
            (String::new(), String::new())
        };
        let vs = medians(&format!("{}, plain loop", r.case))
            .map(|t0| format!("{:.2}×", t0.0 / t))
            .unwrap_or_default();
        let error = if r.error.is_nan() { String::new() } else { format!("{:.2e}", r.error) };
        eprintln!(
            "| {} | {} | {} | {} | {:.1}× | {} | {} | {} | {} | {} |",
            r.what,
            r.terms,
            fmt_time(t),
            fmt_time(cpu),
            brute.unwrap_or(f64::NAN) / t,
            if r.bytes > 0 { format!("{:.1} MB", r.bytes as f64 / 1e6) } else { String::new() },
            gbs,
            pct,
            vs,
            error
        );
    }
}

fn fmt_time(t: f64) -> String {
    if t >= 1.0 {
        format!("{t:.2} s")
    } else if t >= 1e-3 {
        format!("{:.2} ms", t * 1e3)
    } else {
        format!("{:.0} µs", t * 1e6)
    }
}
