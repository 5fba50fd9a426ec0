//! The render kernels on hot data, one thread: time per stored value for every encoding and channel count,
//! against the candidate they were chosen over (a plain per-block loop, `support/plain.rs`) in the same run.
//!
//! Run: `cargo bench -p relight --bench render_kernels`. Each set is 64×64 pixels (16 blocks of 256) × 24
//! lightmaps, small enough to stay in L2, so the numbers measure computation, not memory. The colour-frame sets
//! (`--precision frame`'s encoding, RGB only) are one with three coordinate planes and one of rank 1.
//!
//! The renderer is measured with both instruction sets of its kernels ([`Simd::Best`], the run-time choice, and
//! [`Simd::Baseline`], SSE2 on x86-64); the run ends with a Markdown table on stderr of the two side by side
//! (median of interleaved calls, ns per stored value), their ratio, and — the comparison that chose the kernels —
//! `iai_io::BlockSum` (the kernels alone, with `Simd::Best`) against the plain loop over the same blocks, both called
//! block by block without the renderer around them (colour sets: the plain loop writes grey for grey blocks).
//! Everything runs on one pool thread.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use iai_io::{
    Basis, BlockSum, Channels, Codec, ColourFrame, FramePlan, LmapHeader, LmapReader,
    LmapWriteOptions, LmapWriter, QuantScale, Quantization, Sparsity,
};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use relight::{RenderOptions, Renderer, Simd, Term, Verify};

#[path = "support/plain.rs"]
mod plain;

/// Interleaved calls per instruction set for the closing table.
const SIDE_BY_SIDE_CALLS: usize = 101;

const W: u32 = 64;
const M: usize = 24;

/// A random orthonormal colour frame.
fn random_frame(rng: &mut Pcg64) -> ColourFrame {
    let mut unit = || {
        let a: [f64; 3] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        let l = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt().max(1e-3);
        a.map(|x| x / l)
    };
    let (e1, t) = (unit(), unit());
    let d = e1[0] * t[0] + e1[1] * t[1] + e1[2] * t[2];
    let n: [f64; 3] = std::array::from_fn(|i| t[i] - d * e1[i]);
    let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    ColourFrame { e1: e1.map(|x| x as f32), n: n.map(|x| (x / l) as f32) }
}

/// One set of M lightmaps. With `frame = Some(spread)` it is a colour-frame set (RGB only): each pixel's
/// values are `a · e₁ + spread[0] · b · e₂ + spread[1] · c · n` along its frame (a, b, c uniform in [−1, 1]),
/// stored with `Codec::Frame` at γ = 0.5 (the options' codec is replaced).
fn set(
    dir: &std::path::Path,
    name: &str,
    channels: Channels,
    options: &LmapWriteOptions,
    density: f64,
    frame: Option<[f32; 2]>,
) -> LmapReader {
    let mut header = LmapHeader::new(Basis::IsoHaar { n: 2 }, W, W, channels, 256, vec![1.0; M]);
    let c = channels.count();
    let mut rng = Pcg64::seed_from_u64(1);
    if frame.is_some() {
        header.colour_frames =
            (0..header.covered_pixels()).map(|_| random_frame(&mut rng)).collect();
    }
    let values: Vec<Vec<f32>> = (0..M)
        .map(|_| {
            let mut v = vec![0f32; header.covered_pixels() * c];
            for (p, px) in v.chunks_exact_mut(c).enumerate() {
                if let Some(spread) = frame {
                    let [e1, e2, n] = header.colour_frames[p].axes();
                    let [a, b, d]: [f32; 3] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
                    for (ch, x) in px.iter_mut().enumerate() {
                        *x = a * e1[ch] + spread[0] * b * e2[ch] + spread[1] * d * n[ch];
                    }
                } else if rng.random_bool(density) {
                    px.iter_mut().for_each(|x| *x = rng.random_range(-1.0f32..1.0));
                }
            }
            v
        })
        .collect();
    let mut options = options.clone();
    if frame.is_some() {
        let mut plan = FramePlan::new(M);
        for b in 0..header.block_count() {
            let r = header.block_range(b);
            for (k, v) in values.iter().enumerate() {
                plan.add_block(k, &v[r.start * c..r.end * c], &header.colour_frames[r.clone()]);
            }
        }
        options.codec = Codec::Frame(plan.coding(0.5));
    }
    let path = dir.join(format!("{name}.lmap"));
    let mut w = LmapWriter::create(&path, &header, &options).unwrap();
    for b in 0..header.block_count() {
        let r = header.block_range(b);
        for (k, v) in values.iter().enumerate() {
            w.write_block(k, b, &v[r.start * c..r.end * c]).unwrap();
        }
    }
    w.finish().unwrap();
    LmapReader::open(&path).unwrap()
}

fn kernels(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let o = |codec, sparsity| LmapWriteOptions { codec, sparsity, zero_threshold: 0.0 };
    let q = || Codec::Quantized(Quantization { bits: 8, scale: QuantScale::PerBlock, seed: 1 });
    // The colour-frame sets (RGB only): three planes (the writer picks 16, 12 and 8 bits here) and rank 1
    // (values along e₁ only: planes 1 and 2 are empty), the two ends of what `--precision frame` stores.
    let cases = [
        ("dense f32", o(Codec::F32, Sparsity::Dense), 1.0, None),
        ("dense f16", o(Codec::F16, Sparsity::Dense), 1.0, None),
        ("sparse f32 30%", o(Codec::F32, Sparsity::Sparse), 0.3, None),
        ("sparse f16 30%", o(Codec::F16, Sparsity::Sparse), 0.3, None),
        ("sparse f16 90%", o(Codec::F16, Sparsity::Sparse), 0.9, None),
        ("quantized 30%", o(q(), Sparsity::Auto), 0.3, None),
        ("quantized 90%", o(q(), Sparsity::Auto), 0.9, None),
        ("colour frame", o(Codec::F16, Sparsity::Auto), 1.0, Some([0.05, 0.005])),
        ("colour frame rank 1", o(Codec::F16, Sparsity::Auto), 1.0, Some([0.0, 0.0])),
    ];
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let terms: Vec<Term> = (0..M as u32).map(|k| Term { k, weight: [0.5, -0.25, 2.0] }).collect();
    let mut table = Vec::new();
    let mut isa = "";
    for channels in [Channels::Rgb, Channels::Mono] {
        for (name, options, density, frame) in &cases {
            if frame.is_some() && channels != Channels::Rgb {
                continue;
            }
            let name = format!("{name} {}", if channels == Channels::Rgb { "rgb" } else { "grey" });
            let lmap =
                set(dir.path(), &name.replace(' ', "_"), channels, options, *density, *frame);
            let options =
                |simd| RenderOptions { verify: Verify::Never, simd, ..RenderOptions::default() };
            let renderer = Renderer::with_options(&lmap, options(Simd::Best));
            let baseline = Renderer::with_options(&lmap, options(Simd::Baseline));
            isa = renderer.instruction_set();
            let values: u64 =
                lmap.entries().iter().map(|e| e.nnz as u64).sum::<u64>() * channels.count() as u64;
            let mut g = c.benchmark_group(format!("kernel {name}"));
            g.sample_size(20)
                .measurement_time(Duration::from_secs(1))
                .warm_up_time(Duration::from_millis(300));
            g.throughput(Throughput::Elements(values));
            let mut out = vec![0f32; renderer.output_len()];
            // The loops run on the pool's one thread (`install` around `iter`): a hand-off to the pool per call
            // would cost more than these small renders.
            g.bench_function("relight Renderer", |b| {
                pool.install(|| {
                    b.iter(|| renderer.render_into(black_box(&terms), &mut out).unwrap())
                })
            });
            g.bench_function("relight Renderer, baseline SIMD", |b| {
                pool.install(|| {
                    b.iter(|| baseline.render_into(black_box(&terms), &mut out).unwrap())
                })
            });
            // The kernels alone and the plain candidate over the same blocks, block by block (colour only: for
            // grey blocks the plain loop writes grey).
            let bp = 256;
            let weights: Vec<[f32; 3]> = terms.iter().map(|t| t.weight).collect();
            let mut sum = BlockSum::new(bp, Simd::Best);
            let mut views = Vec::with_capacity(terms.len());
            let mut kernel = |out: &mut [f32]| {
                for (blk, acc) in out.chunks_mut(3 * bp).enumerate() {
                    views.clear();
                    views.extend(terms.iter().map(|t| lmap.block(t.k as usize, blk)));
                    sum.sum_into(black_box(&views), &weights, acc);
                }
            };
            let candidate = |out: &mut [f32]| {
                for (blk, acc) in out.chunks_mut(3 * bp).enumerate() {
                    acc.fill(0.0);
                    for t in &terms {
                        plain::add_plain(lmap.block(t.k as usize, blk), black_box(t.weight), acc);
                    }
                }
            };
            let rgb = channels == Channels::Rgb;
            if rgb {
                g.bench_function("iai-io BlockSum", |b| b.iter(|| kernel(&mut out)));
                g.bench_function("plain loop", |b| b.iter(|| candidate(&mut out)));
            }
            let (mut best_t, mut base_t, mut kernel_t, mut plain_t) =
                (Vec::new(), Vec::new(), Vec::new(), Vec::new());
            pool.install(|| {
                for _ in 0..SIDE_BY_SIDE_CALLS {
                    for (r, t) in [(&renderer, &mut best_t), (&baseline, &mut base_t)] {
                        let start = Instant::now();
                        r.render_into(black_box(&terms), &mut out).unwrap();
                        t.push(start.elapsed().as_secs_f64());
                    }
                    if rgb {
                        let start = Instant::now();
                        kernel(&mut out);
                        kernel_t.push(start.elapsed().as_secs_f64());
                        let start = Instant::now();
                        candidate(&mut out);
                        plain_t.push(start.elapsed().as_secs_f64());
                    }
                }
            });
            let direct =
                (!kernel_t.is_empty()).then(|| (median(&mut kernel_t), median(&mut plain_t)));
            table.push((name.clone(), values, median(&mut base_t), median(&mut best_t), direct));
            g.finish();
        }
    }
    eprintln!();
    eprintln!("kernels: {isa} (Simd::Best) against the baseline build, one thread, hot data");
    eprintln!(
        "| set | values | renderer, baseline ns/value | renderer, best ns/value | baseline ÷ best | BlockSum ns/value | plain loop ns/value | plain ÷ BlockSum |"
    );
    eprintln!("|---|---:|---:|---:|---:|---:|---:|---:|");
    for (name, values, base, best, direct) in table {
        let per = |t: f64| 1e9 * t / values as f64;
        let direct = direct
            .map(|(k, p)| format!("{:.3} | {:.3} | {:.2}×", per(k), per(p), p / k))
            .unwrap_or_else(|| " | | ".into());
        eprintln!(
            "| {name} | {values} | {:.3} | {:.3} | {:.2}× | {direct} |",
            per(base),
            per(best),
            base / best
        );
    }
}

fn median(t: &mut [f64]) -> f64 {
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

criterion_group!(benches, kernels);
criterion_main!(benches);
