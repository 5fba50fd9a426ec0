//! Which lightmap encoding reaches dense f16's accuracy with at most a third of dense f32's bytes? An experiment
//! for issue 15: the render benchmark's scene (`benches/render.rs`, here at WIDTH × WIDTH, default 128), isocube
//! N = 32 (M = 6144), transport rounded to f16 like the benchmark's `.iai`, lightmaps computed in memory (f32
//! input, as `relight::build_lightmaps` hands them to the writer), the benchmark's sky + sun lighting, terms the
//! top M′ by |μ_k|·A_k. Each candidate encoding is simulated block by block (B = 1024 pixels, the default), the
//! selected lightmaps decoded and summed in f64; the image error is ‖Î − I‖/‖I‖ against the all-terms sum of the
//! f32 input lightmaps (eq. 3 on the f16 transport, to f32 rounding of the lightmaps). "Bytes read" is what a
//! render at M′ must touch: the selected lightmaps' payloads plus, for the colour-basis encodings, the per-pixel
//! basis read once per frame; "file" is every lightmap's payloads plus that basis.
//!
//! A second table times a prototype kernel for the fixed-point pixel-frame encoding (the first GAMMA) against
//! the same loops for dense f32 and f16 and against `relight::Renderer`'s own dense kernels on the same selected
//! lightmaps, over four copies of the image per frame (the benchmark's bytes at WIDTH = 128), in turns, with the
//! streaming read bandwidth of the render benchmark. `CODEC_TIMING_ONLY=1` skips the first table.
//!
//! `cargo run --release -p relight --example codec [WIDTH] [GAMMA ...]`; GAMMA (default 0.5) is the extra
//! error-energy budget of the budgeted encodings, as a fraction of each block's (or lightmap's) own f16 rounding
//! energy F: a block (or, for "step per lightmap" and `budget sparse f16`, a whole lightmap) is stored in the
//! cheapest form whose error energy is ≤ (1 + GAMMA)·F, so its L2 error is never more than √(1 + GAMMA) times
//! f16's. Nothing in the choice knows the scene: it is made per block from the
//! block's values and the per-pixel colour basis the writer derives from the transport itself.
//!
//! Encodings:
//! - `dense f32`, `dense f16`: the existing DenseF32 / DenseF16 blocks (Zero for all-zero blocks);
//! - `12-bit RGB`: per block and channel a fixed-point step max|v|/2047, 1.5 bytes a value;
//! - `budget sparse f16`: per lightmap, the smallest pixels dropped while their energy stays ≤ GAMMA·F of the
//!   lightmap, each block then DenseF16 or SparseF16, whichever is smaller (existing encodings only);
//! - `colour basis`: per pixel an orthonormal colour basis (e₁, e₂, n) from the eigenvectors of Σ_ω P Pᵀ
//!   (e₁ the largest, n the smallest), stored once per file as e₁ and n in f32 (24 bytes a pixel); each block
//!   stores coordinates along e₁, e₂ and is the cheapest within budget of: rank 1 (a₁ f16, 2 bytes a pixel),
//!   rank 2 with a₂ as i8 at a per-block step (3), rank 2 in f16 (4), or full RGB f16 (6, the fallback that
//!   keeps it general).
//! - `fixed point`: the block's values rotated into a colour frame — RGB itself, the eigenvectors of the
//!   block's own Σ v vᵀ (a 3 × 3 f32 frame in each payload, "block PCA"), or the per-pixel frame above ("pixel
//!   PCA", 24 bytes a pixel once per file and once per frame) — and each of the three coordinate planes stored
//!   as signed integers q at one step Δ (value = Σ_j q_j Δ e_j), each plane at the fewest bits that hold its
//!   largest |q| (0 bits when every q is 0; "4-bit widths" rounds that up to 0, 4, 8, 12 or 16, which a SIMD
//!   kernel unpacks with shifts), 16 bytes of header a block (Δ, widths). "Step per block": Δ from the block's
//!   own budget; "step per lightmap": one Δ for the whole lightmap from the lightmap's budget (1 + γ)·F_k, the
//!   uniform step that minimises the bits for that L2 error, so that low-energy blocks get few bits or none.
//!   Δ starts at √(12 (1 + γ) F / values) and shrinks by 10 % until the measured error fits; a block needing
//!   more than 16 bits, or no smaller than dense f16, is stored dense f16.
//!
//! The budgets bound each lightmap's (or block's) L2 storage error by √(1 + γ) times its own f16 rounding
//! error, so for any lighting the image error stays near that factor times f16's (the storage errors of
//! different lightmaps are nearly independent); the bound is on the L2 norm over the lightmap, as the image error is,
//! not per pixel: with one step per lightmap, dark pixels get a larger relative error than f16 gives them.
#![allow(clippy::print_stdout)]

use glam::{DVec3, Vec3};
use half::f16;
use rayon::prelude::*;
use relight::{Grid, LightingBasis, Priority, Projector, Sampling, Selector, Term, Weighting};

const N: u32 = 32;
const M: usize = 6 * (N * N) as usize;
const BLOCK: usize = relight::DEFAULT_BLOCK_PIXELS as usize;
const TERM_COUNTS: [usize; 6] = [25, 50, 100, 200, 400, 6144];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let width: u32 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(128);
    let gammas: Vec<f64> = args.map(|s| s.parse()).collect::<Result<_, _>>()?;
    let gammas = if gammas.is_empty() { vec![0.5] } else { gammas };
    let t0 = std::time::Instant::now();
    let scene = Scene::new(width);
    let p = scene.surfaces.len();
    let iso = isocube::Isocube::new(N)?;
    let dirs: Vec<Vec3> = iso.texel_iter().map(|t| iso.texel_center(t).as_vec3()).collect();
    let grid = Grid::isocube(N)?;
    let basis = relight::WaveletBasis::new(grid)?;

    // Lightmaps, lm[k·3P + 3p + c], and each pixel's colour second moment Σ_ω P Pᵀ.
    let mut lm = vec![0f32; M * p * 3];
    let mut frames = vec![[[0f32; 3]; 2]; p];
    for chunk0 in (0..p).step_by(1024) {
        let chunk = chunk0..(chunk0 + 1024).min(p);
        let tiles: Vec<(Vec<f32>, [[f32; 3]; 2])> = chunk
            .clone()
            .into_par_iter()
            .map(|px| {
                let s = &scene.surfaces[px];
                let mut planes = vec![0f64; 3 * M];
                let mut moment = [[0f64; 3]; 3];
                for (t, &w) in dirs.iter().enumerate() {
                    let v = scene.transport(s, w).map(|x| f16::from_f32(x).to_f32() as f64);
                    for c in 0..3 {
                        planes[c * M + t] = v[c];
                        for d in 0..3 {
                            moment[c][d] += v[c] * v[d];
                        }
                    }
                }
                for c in 0..3 {
                    basis.forward(&mut planes[c * M..(c + 1) * M]);
                }
                let mut tile = vec![0f32; 3 * M];
                for k in 0..M {
                    for c in 0..3 {
                        tile[k * 3 + c] = planes[c * M + k] as f32;
                    }
                }
                (tile, colour_frame(moment))
            })
            .collect();
        for (px, (tile, frame)) in chunk.zip(tiles) {
            frames[px] = frame;
            for k in 0..M {
                lm[k * 3 * p + 3 * px..][..3].copy_from_slice(&tile[k * 3..k * 3 + 3]);
            }
        }
    }
    eprintln!("lightmaps of {width}² in {:.1} s", t0.elapsed().as_secs_f64());

    let lighting_basis = LightingBasis::Haar { grid, weighting: Weighting::Lighting };
    let projector = Projector::new(&lighting_basis, &sky(), Sampling::Area)?;
    let lighting = projector.project(0.0)?;
    let mut selector = Selector::new(Priority::Area, projector.transform().areas())?;
    let term_sets: Vec<Vec<Term>> = TERM_COUNTS
        .iter()
        .map(|&n| selector.select(lighting.coefficients(), n))
        .collect::<Result<_, _>>()?;
    let reference = relight_sum(&lighting.all_terms(), p, |k| &lm[k * 3 * p..(k + 1) * 3 * p]);

    let mut encodings = vec![Encoding::F32, Encoding::F16, Encoding::Q12];
    for &g in &gammas {
        encodings.push(Encoding::BudgetSparse(g));
        encodings.push(Encoding::Colour(g));
        for frame in [Frame::Rgb, Frame::Block, Frame::Pixel] {
            for nibbles in [false, true] {
                encodings.push(Encoding::Fixed { gamma: g, frame, nibbles });
                encodings.push(Encoding::FixedLightmap { gamma: g, frame, nibbles });
            }
        }
    }
    let f32_bytes: Vec<u64> = term_sets
        .iter()
        .map(|terms| {
            terms
                .iter()
                .map(|t| encode(Encoding::F32, &lm, t.k as usize, p, &frames).1.total())
                .sum()
        })
        .collect();
    println!(
        "| encoding | M′ | bytes read | of dense f32's | image error | file MB | blocks by form 0 / 1 / 2 / 3 / 4 |"
    );
    println!("|---|---:|---:|---:|---:|---:|---|");
    // CODEC_TIMING_ONLY=1 skips the table (for working on the prototype kernel).
    if std::env::var_os("CODEC_TIMING_ONLY").is_some() {
        encodings.clear();
    }
    for enc in encodings {
        // Every lightmap once: the file size, the block mix, and the decoded selected lightmaps.
        let needed: std::collections::BTreeSet<usize> =
            term_sets.iter().flatten().map(|t| t.k as usize).collect();
        let coded: Vec<(Option<Vec<f32>>, Cost)> = (0..M)
            .into_par_iter()
            .map(|k| {
                let (dec, cost) = encode(enc, &lm, k, p, &frames);
                (needed.contains(&k).then_some(dec), cost)
            })
            .collect();
        let frame_bytes = match enc {
            Encoding::Colour(_)
            | Encoding::Fixed { frame: Frame::Pixel, .. }
            | Encoding::FixedLightmap { frame: Frame::Pixel, .. } => 24 * p as u64,
            _ => 0,
        };
        let file: u64 = coded.iter().map(|c| c.1.total()).sum::<u64>() + frame_bytes;
        let mut mix = [0u64; 5];
        for (_, c) in &coded {
            for (m, b) in mix.iter_mut().zip(c.blocks) {
                *m += b;
            }
        }
        for ((terms, n), f32_bytes) in term_sets.iter().zip(TERM_COUNTS).zip(&f32_bytes) {
            let image = relight_sum(terms, p, |k| coded[k].0.as_deref().expect("selected"));
            let bytes: u64 =
                terms.iter().map(|t| coded[t.k as usize].1.total()).sum::<u64>() + frame_bytes;
            let error = rel_l2(&image, &reference);
            println!(
                "| {} | {n} | {:.2} MB | {:.1} % | {error:.2e} | {:.1} | {} |",
                enc.name(),
                bytes as f64 / 1e6,
                100.0 * bytes as f64 / *f32_bytes as f64,
                file as f64 / 1e6,
                mix.map(|m| m.to_string()).join(" / ")
            );
        }
    }
    // The prototype kernel and the renderer's own kernels, timed in turns (one frame of each in every round) so
    // that other work on the machine slows them alike.
    let fixed = Encoding::FixedLightmap { gamma: gammas[0], frame: Frame::Pixel, nibbles: true };
    let bandwidth = streaming_bandwidth();
    println!(
        "\nKernels, {COPIES} copies of the {width}² image per frame ({} pixels, the benchmark's bytes), 2 threads, \
         timed in turns ({ROUNDS} rounds, medians); streaming read bandwidth {:.1} GB/s (2 GiB sum, every thread)\n",
        COPIES * p,
        bandwidth / 1e9
    );
    println!(
        "| kernel | encoding | M′ | time per frame | CPU per frame | bytes read | GB/s | of streaming | image error |"
    );
    println!("|---|---|---:|---:|---:|---:|---:|---:|---:|");
    let timed = &term_sets[..TERM_COUNTS.len() - 1];
    let needed: std::collections::BTreeSet<usize> =
        timed.iter().flatten().map(|t| t.k as usize).collect();
    type Copies = Vec<std::collections::BTreeMap<usize, Vec<Packed>>>;
    let prototypes: Vec<(Encoding, Copies)> = [Encoding::F32, Encoding::F16, fixed]
        .into_iter()
        .map(|enc| {
            let packed: std::collections::BTreeMap<usize, Vec<Packed>> = needed
                .par_iter()
                .map(|&k| {
                    let v = &lm[k * 3 * p..(k + 1) * 3 * p];
                    let step = match enc {
                        Encoding::FixedLightmap { .. } => encode(enc, &lm, k, p, &frames).1.step,
                        _ => 0.0,
                    };
                    (k, pack(enc, v, &frames, step))
                })
                .collect();
            (enc, vec![packed; COPIES])
        })
        .collect();
    // The renderer's own kernels on the same selected lightmaps (the others zero), COPIES copies stacked.
    let dir = tempfile::tempdir()?;
    let areas: Vec<f32> = projector.transform().areas().iter().map(|&a| a as f32).collect();
    let blocks_per_copy = p.div_ceil(BLOCK);
    let mut sets = Vec::new();
    for (codec, name) in [(iai_io::Codec::F32, "dense f32"), (iai_io::Codec::F16, "dense f16")] {
        let path = dir.path().join(format!("{name}.lmap"));
        let header = iai_io::LmapHeader::new(
            iai_io::Basis::IsoHaar { n: N },
            width,
            width * COPIES as u32,
            iai_io::Channels::Rgb,
            BLOCK as u32,
            areas.clone(),
        );
        let options = iai_io::LmapWriteOptions {
            codec,
            sparsity: iai_io::Sparsity::Dense,
            zero_threshold: 0.0,
        };
        let mut writer = iai_io::LmapWriter::create(&path, &header, &options)?;
        let zeros = vec![0f32; 3 * BLOCK];
        for gb in 0..COPIES * blocks_per_copy {
            let b = gb % blocks_per_copy;
            let len = 3 * BLOCK.min(p - b * BLOCK);
            for k in 0..M {
                let values = if needed.contains(&k) {
                    &lm[k * 3 * p + 3 * BLOCK * b..][..len]
                } else {
                    &zeros[..len]
                };
                writer.write_block(k, gb, values)?;
            }
        }
        writer.finish()?;
        sets.push((name, iai_io::LmapReader::open(&path)?));
    }
    let renderers: Vec<(&str, relight::Renderer<'_>)> = sets
        .iter()
        .map(|(name, lmap)| {
            let options =
                relight::RenderOptions { verify: relight::Verify::Never, ..Default::default() };
            (*name, relight::Renderer::with_options(lmap, options))
        })
        .collect();
    for (terms, n) in timed.iter().zip(TERM_COUNTS) {
        let weights: Vec<[f32; 3]> = terms.iter().map(|t| t.weight).collect();
        let kernels = prototypes.len() + renderers.len();
        let mut outs = vec![vec![0f32; 3 * p * COPIES]; kernels];
        let mut times = vec![(Vec::new(), Vec::new()); kernels];
        for _ in 0..ROUNDS {
            for (i, out) in outs.iter_mut().enumerate() {
                let c0 = cpu_seconds();
                let t0 = std::time::Instant::now();
                if let Some((_, copies)) = prototypes.get(i) {
                    let sets: Vec<Vec<&Vec<Packed>>> = copies
                        .iter()
                        .map(|m| terms.iter().map(|t| &m[&(t.k as usize)]).collect())
                        .collect();
                    render_prototype(&sets, &weights, &frames, out);
                } else {
                    renderers[i - prototypes.len()].1.render_into(terms, out)?;
                }
                times[i].0.push(t0.elapsed().as_secs_f64());
                times[i].1.push(cpu_seconds() - c0);
            }
        }
        for (i, out) in outs.iter().enumerate() {
            let (kernel, name, bytes) = match prototypes.get(i) {
                Some((enc, copies)) => {
                    let frame_bytes =
                        if matches!(enc, Encoding::FixedLightmap { .. }) { 24 * p } else { 0 };
                    let payload: usize = terms
                        .iter()
                        .map(|t| {
                            copies[0][&(t.k as usize)].iter().map(Packed::bytes).sum::<usize>()
                        })
                        .sum();
                    ("prototype", enc.name(), (COPIES * (frame_bytes + payload)) as f64)
                }
                None => {
                    let (name, r) = &renderers[i - prototypes.len()];
                    ("relight::Renderer", name.to_string(), r.cost(terms)?.bytes_read() as f64)
                }
            };
            let t = median(&times[i].0);
            let cpu = median(&times[i].1);
            let image: Vec<f64> = out[..3 * p].iter().map(|&x| x as f64).collect();
            println!(
                "| {kernel} | {name} | {n} | {:.2} ms | {:.2} ms | {:.1} MB | {:.1} | {:.0} % | {:.2e} |",
                t * 1e3,
                cpu * 1e3,
                bytes / 1e6,
                bytes / t / 1e9,
                100.0 * bytes / t / bandwidth,
                rel_l2(&image, &reference)
            );
        }
    }
    eprintln!("total {:.1} s", t0.elapsed().as_secs_f64());
    Ok(())
}

#[derive(Clone, Copy, Debug)]
enum Encoding {
    F32,
    F16,
    Q12,
    BudgetSparse(f64),
    Colour(f64),
    /// Fixed point at one step per block from the budget γ, planes along a colour frame, widths any of 0..=16
    /// bits (`nibbles` false) or multiples of 4.
    Fixed {
        gamma: f64,
        frame: Frame,
        nibbles: bool,
    },
    /// Fixed point at one step for the whole lightmap from its budget (1 + γ)·F_k.
    FixedLightmap {
        gamma: f64,
        frame: Frame,
        nibbles: bool,
    },
}

/// The colour frame the fixed-point planes are taken along.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Frame {
    /// R, G, B.
    Rgb,
    /// The eigenvectors of the block's own Σ v vᵀ (3 × 3 f32 in the payload).
    Block,
    /// The per-pixel frame (e₁, e₂, n) of the file (24 bytes a pixel, read once per frame).
    Pixel,
}

impl Encoding {
    fn name(self) -> String {
        match self {
            Encoding::F32 => "dense f32".into(),
            Encoding::F16 => "dense f16".into(),
            Encoding::Q12 => "12-bit RGB per block".into(),
            Encoding::BudgetSparse(g) => format!("budget sparse f16, γ = {g}"),
            Encoding::Colour(g) => format!("colour basis, γ = {g}"),
            Encoding::Fixed { gamma, frame, nibbles }
            | Encoding::FixedLightmap { gamma, frame, nibbles } => format!(
                "fixed point, step per {}, {} frame, {} widths, γ = {gamma}",
                if matches!(self, Encoding::Fixed { .. }) { "block" } else { "lightmap" },
                match frame {
                    Frame::Rgb => "RGB",
                    Frame::Block => "block PCA",
                    Frame::Pixel => "pixel PCA",
                },
                if nibbles { "4-bit" } else { "any" }
            ),
        }
    }
}

/// Payload bytes of one lightmap and its blocks by form: 0 zero; 1, 2, 3 the colour-basis forms (rank 1, rank 2
/// with i8, rank 2 in f16) or the fixed-point blocks with 1, 2 or 3 planes of non-zero width, or sparse f16;
/// 4 dense (f32 or f16, or the f16 fallback).
#[derive(Clone, Copy, Debug, Default)]
struct Cost {
    bytes: u64,
    blocks: [u64; 5],
    /// The fixed-point step Δ of a lightmap-step encoding (f32-rounded).
    step: f64,
}

impl Cost {
    fn total(&self) -> u64 {
        self.bytes
    }
    fn add(&mut self, form: usize, bytes: usize) {
        self.blocks[form] += 1;
        // Payloads start 64-byte aligned.
        self.bytes += bytes.div_ceil(64) as u64 * 64;
    }
}

fn r16(v: f64) -> f64 {
    f16::from_f64(v).to_f64()
}

/// Lightmap k (3P f32 values) encoded with `enc`: the decoded values and the cost.
fn encode(
    enc: Encoding,
    lm: &[f32],
    k: usize,
    p: usize,
    frames: &[[[f32; 3]; 2]],
) -> (Vec<f32>, Cost) {
    let v = &lm[k * 3 * p..(k + 1) * 3 * p];
    let mut out = vec![0f32; 3 * p];
    let mut cost = Cost::default();
    if let Encoding::FixedLightmap { gamma, frame, nibbles } = enc {
        let f16_energy: f64 = v.iter().map(|&x| (r16(x as f64) - x as f64).powi(2)).sum();
        let budget = (1.0 + gamma) * f16_energy;
        let mut step = (12.0 * budget / (3.0 * p as f64)).sqrt();
        for _ in 0..40 {
            let mut total = 0.0;
            let mut c2 = Cost::default();
            for b0 in (0..p).step_by(BLOCK) {
                let n = BLOCK.min(p - b0);
                let vb = &v[3 * b0..3 * (b0 + n)];
                let ob = &mut out[3 * b0..3 * (b0 + n)];
                if budget <= 0.0 || vb.iter().all(|&x| x == 0.0) {
                    ob.copy_from_slice(vb);
                    if vb.iter().all(|&x| x == 0.0) {
                        c2.add(0, 0)
                    } else {
                        c2.add(4, 12 * n)
                    }
                    continue;
                }
                let (widths, dec, _) =
                    quantize_block(vb, &frames[b0..b0 + n], step, frame, nibbles);
                let header = 16 + if frame == Frame::Block { 36 } else { 0 };
                let bytes = header + (n * widths.iter().sum::<u32>() as usize).div_ceil(8);
                let form = widths.iter().filter(|&&w| w > 0).count();
                if widths.iter().any(|&w| w > 16) || bytes >= 6 * n {
                    for (o, &x) in ob.iter_mut().zip(vb) {
                        *o = r16(x as f64) as f32;
                    }
                    c2.add(4, 6 * n);
                } else {
                    for (o, d) in ob.iter_mut().zip(dec) {
                        *o = d as f32;
                    }
                    c2.add(if form == 0 { 0 } else { form }, if form == 0 { 0 } else { bytes });
                }
                total +=
                    ob.iter().zip(vb).map(|(&d, &x)| (d as f64 - x as f64).powi(2)).sum::<f64>();
            }
            cost = c2;
            cost.step = step as f32 as f64;
            if total <= budget {
                break;
            }
            step *= 0.9;
        }
        return (out, cost);
    }
    // For the per-lightmap budget: which pixels drop.
    let mut dropped = vec![false; p];
    if let Encoding::BudgetSparse(g) = enc {
        let f16_energy: f64 = v.iter().map(|&x| (r16(x as f64) - x as f64).powi(2)).sum();
        let mut order: Vec<(f64, usize)> = (0..p)
            .map(|i| ((0..3).map(|c| (v[3 * i + c] as f64).powi(2)).sum::<f64>(), i))
            .collect();
        order.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut acc = 0.0;
        for (e, i) in order {
            if e == 0.0 {
                dropped[i] = true;
                continue;
            }
            // Dropping a pixel removes its rounding error too: count the net change.
            let rounding: f64 =
                (0..3).map(|c| (r16(v[3 * i + c] as f64) - v[3 * i + c] as f64).powi(2)).sum();
            if acc + e - rounding > g * f16_energy {
                break;
            }
            acc += e - rounding;
            dropped[i] = true;
        }
    }
    for b0 in (0..p).step_by(BLOCK) {
        let n = BLOCK.min(p - b0);
        let vb = &v[3 * b0..3 * (b0 + n)];
        let ob = &mut out[3 * b0..3 * (b0 + n)];
        if vb.iter().all(|&x| x == 0.0) {
            cost.add(0, 0);
            continue;
        }
        match enc {
            Encoding::FixedLightmap { .. } => unreachable!("handled above"),
            Encoding::F32 => {
                ob.copy_from_slice(vb);
                cost.add(4, 12 * n);
            }
            Encoding::F16 => {
                for (o, &x) in ob.iter_mut().zip(vb) {
                    *o = r16(x as f64) as f32;
                }
                cost.add(4, 6 * n);
            }
            Encoding::Q12 => {
                for c in 0..3 {
                    let max = (0..n).map(|j| vb[3 * j + c].abs()).fold(0f32, f32::max) as f64;
                    let step = max / 2047.0;
                    for j in 0..n {
                        let x = vb[3 * j + c] as f64;
                        ob[3 * j + c] =
                            if step > 0.0 { ((x / step).round() * step) as f32 } else { 0.0 };
                    }
                }
                cost.add(4, 9 * n / 2 + 12);
            }
            Encoding::BudgetSparse(_) => {
                let kept: Vec<usize> = (0..n).filter(|&j| !dropped[b0 + j]).collect();
                for &j in &kept {
                    for c in 0..3 {
                        ob[3 * j + c] = r16(vb[3 * j + c] as f64) as f32;
                    }
                }
                let sparse = (2 * kept.len()).div_ceil(4) * 4 + 6 * kept.len();
                if kept.is_empty() {
                    cost.add(0, 0);
                } else if sparse < 6 * n {
                    cost.add(3, sparse);
                } else {
                    // Dense f16 stores the dropped pixels as well.
                    for (o, &x) in ob.iter_mut().zip(vb) {
                        *o = r16(x as f64) as f32;
                    }
                    cost.add(4, 6 * n);
                }
            }
            Encoding::Fixed { gamma, frame, nibbles } => {
                let rgb: Vec<f64> = vb.iter().map(|&x| r16(x as f64)).collect();
                let f16_energy: f64 =
                    rgb.iter().zip(vb).map(|(d, &x)| (d - x as f64).powi(2)).sum();
                let (form, bytes, dec) =
                    fixed_block(vb, &frames[b0..b0 + n], gamma, frame, nibbles, f16_energy)
                        .unwrap_or((4, 6 * n, rgb));
                for (o, d) in ob.iter_mut().zip(dec) {
                    *o = d as f32;
                }
                cost.add(form, bytes);
            }
            Encoding::Colour(g) => {
                let frames = &frames[b0..b0 + n];
                let err = |dec: &[f64]| -> f64 {
                    dec.iter().zip(vb).map(|(d, &x)| (d - x as f64).powi(2)).sum()
                };
                let rgb: Vec<f64> = vb.iter().map(|&x| r16(x as f64)).collect();
                let budget = (1.0 + g) * err(&rgb);
                // Coordinates along e₁, e₂ (e₂ = n × e₁), in f64 from the f32 frame.
                let (e1s, e2s): (Vec<DVec3>, Vec<DVec3>) = frames
                    .iter()
                    .map(|f| {
                        let e1 = DVec3::from_array(f[0].map(f64::from));
                        let nn = DVec3::from_array(f[1].map(f64::from));
                        (e1, nn.cross(e1))
                    })
                    .unzip();
                let a: Vec<(f64, f64)> = (0..n)
                    .map(|j| {
                        let x = DVec3::new(
                            vb[3 * j] as f64,
                            vb[3 * j + 1] as f64,
                            vb[3 * j + 2] as f64,
                        );
                        (e1s[j].dot(x), e2s[j].dot(x))
                    })
                    .collect();
                let decode = |coord: &dyn Fn(usize) -> (f64, f64)| -> Vec<f64> {
                    (0..n)
                        .flat_map(|j| {
                            let (a1, a2) = coord(j);
                            (e1s[j] * a1 + e2s[j] * a2).to_array()
                        })
                        .collect()
                };
                let rank1 = decode(&|j| (r16(a[j].0), 0.0));
                let max2 = a.iter().map(|x| x.1.abs()).fold(0.0, f64::max);
                let step = (max2 / 127.0) as f32 as f64;
                let rank2_i8 = decode(&|j| {
                    (r16(a[j].0), if step > 0.0 { (a[j].1 / step).round() * step } else { 0.0 })
                });
                let rank2 = decode(&|j| (r16(a[j].0), r16(a[j].1)));
                let candidates = [(1, 2 * n, rank1), (2, 3 * n + 4, rank2_i8), (3, 4 * n, rank2)];
                let (form, bytes, dec) =
                    candidates.into_iter().find(|c| err(&c.2) <= budget).unwrap_or((4, 6 * n, rgb));
                for (o, d) in ob.iter_mut().zip(dec) {
                    *o = d as f32;
                }
                cost.add(form, bytes);
            }
        }
    }
    (out, cost)
}

/// The axes of each pixel of a block: the frame's orthonormal (e₁, e₂, n).
fn block_axes(vb: &[f32], pixel_frames: &[[[f32; 3]; 2]], frame: Frame) -> Vec<[DVec3; 3]> {
    let n = vb.len() / 3;
    match frame {
        Frame::Rgb => vec![[DVec3::X, DVec3::Y, DVec3::Z]; n],
        Frame::Block => {
            let mut m = [[0f64; 3]; 3];
            for x in vb.chunks_exact(3) {
                for c in 0..3 {
                    for d in 0..3 {
                        m[c][d] += x[c] as f64 * x[d] as f64;
                    }
                }
            }
            let [e1, nn] = colour_frame(m);
            let e1 = DVec3::from_array(e1.map(f64::from));
            let nn = DVec3::from_array(nn.map(f64::from));
            vec![[e1, nn.cross(e1), nn]; n]
        }
        Frame::Pixel => pixel_frames
            .iter()
            .map(|f| {
                let e1 = DVec3::from_array(f[0].map(f64::from));
                let nn = DVec3::from_array(f[1].map(f64::from));
                [e1, nn.cross(e1), nn]
            })
            .collect(),
    }
}

/// A block quantized at `step` along `frame`: the plane widths and the decoded values.
fn quantize_block(
    vb: &[f32],
    pixel_frames: &[[[f32; 3]; 2]],
    step: f64,
    frame: Frame,
    nibbles: bool,
) -> ([u32; 3], Vec<f64>, Vec<[i32; 3]>) {
    let n = vb.len() / 3;
    let axes = block_axes(vb, pixel_frames, frame);
    let s = step as f32 as f64;
    let px = |j: usize| DVec3::new(vb[3 * j] as f64, vb[3 * j + 1] as f64, vb[3 * j + 2] as f64);
    let q: Vec<[f64; 3]> = (0..n).map(|j| axes[j].map(|e| (e.dot(px(j)) / s).round())).collect();
    let mut widths = [0u32; 3];
    for (p, w) in widths.iter_mut().enumerate() {
        let qmax = q.iter().map(|a| a[p].abs()).fold(0.0, f64::max);
        if qmax > 0.0 {
            let mut bits = (qmax + 1.0).log2().ceil() as u32 + 1;
            if nibbles {
                bits = bits.div_ceil(4) * 4;
            }
            *w = bits;
        }
    }
    let dec = (0..n)
        .flat_map(|j| {
            let mut x = DVec3::ZERO;
            for p in 0..3 {
                x += axes[j][p] * (q[j][p] * s);
            }
            x.to_array()
        })
        .collect();
    (widths, dec, q.iter().map(|a| a.map(|x| x as i32)).collect())
}

/// A block in fixed point along `frame` at the step the budget (1 + γ)·F allows: (form, bytes, decoded), form
/// 1..=3 the number of planes with non-zero width; None when dense f16 is as small or the budget is 0.
fn fixed_block(
    vb: &[f32],
    pixel_frames: &[[[f32; 3]; 2]],
    gamma: f64,
    frame: Frame,
    nibbles: bool,
    f16_energy: f64,
) -> Option<(usize, usize, Vec<f64>)> {
    let n = vb.len() / 3;
    let budget = (1.0 + gamma) * f16_energy;
    if budget <= 0.0 {
        return None;
    }
    let px = |j: usize| DVec3::new(vb[3 * j] as f64, vb[3 * j + 1] as f64, vb[3 * j + 2] as f64);
    // Orthonormal axes per pixel (f32-rounded like a stored frame, then used exactly in f64).
    let axes: Vec<[DVec3; 3]> = match frame {
        Frame::Rgb => vec![[DVec3::X, DVec3::Y, DVec3::Z]; n],
        Frame::Block => {
            let mut m = [[0f64; 3]; 3];
            for j in 0..n {
                let x = px(j).to_array();
                for c in 0..3 {
                    for d in 0..3 {
                        m[c][d] += x[c] * x[d];
                    }
                }
            }
            let [e1, nn] = colour_frame(m);
            let e1 = DVec3::from_array(e1.map(f64::from));
            let nn = DVec3::from_array(nn.map(f64::from));
            vec![[e1, nn.cross(e1), nn]; n]
        }
        Frame::Pixel => pixel_frames
            .iter()
            .map(|f| {
                let e1 = DVec3::from_array(f[0].map(f64::from));
                let nn = DVec3::from_array(f[1].map(f64::from));
                [e1, nn.cross(e1), nn]
            })
            .collect(),
    };
    let coords: Vec<[f64; 3]> = (0..n).map(|j| axes[j].map(|e| e.dot(px(j)))).collect();
    let mut step = (12.0 * budget / (3.0 * n as f64)).sqrt();
    for _ in 0..20 {
        let s = step as f32 as f64;
        let mut widths = [0u32; 3];
        for (p, w) in widths.iter_mut().enumerate() {
            let qmax = coords.iter().map(|a| (a[p] / s).round().abs()).fold(0.0, f64::max);
            if qmax > 0.0 {
                // Signed: |q| ≤ 2^(w−1) − 1.
                let mut bits = (qmax + 1.0).log2().ceil() as u32 + 1;
                if nibbles {
                    bits = bits.div_ceil(4) * 4;
                }
                *w = bits;
            }
        }
        if widths.iter().any(|&w| w > 16) {
            return None;
        }
        let dec: Vec<f64> = (0..n)
            .flat_map(|j| {
                let mut x = DVec3::ZERO;
                for p in 0..3 {
                    x += axes[j][p] * ((coords[j][p] / s).round() * s);
                }
                x.to_array()
            })
            .collect();
        let err: f64 = dec.iter().zip(vb).map(|(d, &x)| (d - x as f64).powi(2)).sum();
        if err <= budget {
            let header = 16 + if frame == Frame::Block { 36 } else { 0 };
            let bytes = header + (n * widths.iter().sum::<u32>() as usize).div_ceil(8);
            if bytes >= 6 * n {
                return None;
            }
            let form = widths.iter().filter(|&&w| w > 0).count();
            return Some((form, bytes, dec));
        }
        step *= 0.9;
    }
    None
}

/// The colour frame of a pixel from its second moment S = Σ_ω P Pᵀ: (e₁, n), the unit eigenvectors of the
/// largest and the smallest eigenvalue (Jacobi), as f32.
fn colour_frame(s: [[f64; 3]; 3]) -> [[f32; 3]; 2] {
    let mut a = s;
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0f64]];
    for _ in 0..50 {
        let off = a[0][1].abs() + a[0][2].abs() + a[1][2].abs();
        if off <= 1e-300 + 1e-15 * (a[0][0].abs() + a[1][1].abs() + a[2][2].abs()) {
            break;
        }
        for (pi, qi) in [(0, 1), (0, 2), (1, 2)] {
            if a[pi][qi] == 0.0 {
                continue;
            }
            let theta = (a[qi][qi] - a[pi][pi]) / (2.0 * a[pi][qi]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let sn = t * c;
            // A ← Jᵀ A J, V ← V J.
            for row in &mut a {
                let (arp, arq) = (row[pi], row[qi]);
                row[pi] = c * arp - sn * arq;
                row[qi] = sn * arp + c * arq;
            }
            let (ap, aq) = (a[pi], a[qi]);
            for col in 0..3 {
                a[pi][col] = c * ap[col] - sn * aq[col];
                a[qi][col] = sn * ap[col] + c * aq[col];
            }
            for row in &mut v {
                let (vp, vq) = (row[pi], row[qi]);
                row[pi] = c * vp - sn * vq;
                row[qi] = sn * vp + c * vq;
            }
        }
    }
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| a[j][j].total_cmp(&a[i][i]));
    let col = |i: usize| DVec3::new(v[0][i], v[1][i], v[2][i]).normalize();
    let e1 = col(order[0]);
    let n = col(order[2]);
    // Make n exactly orthogonal to e₁ in f64 before rounding.
    let n = (n - e1 * e1.dot(n)).normalize();
    [e1.to_array().map(|x| x as f32), n.to_array().map(|x| x as f32)]
}

/// Σ_terms μ_k · lightmap_k in f64 (3P values).
fn relight_sum<'a>(
    terms: &[Term],
    p: usize,
    lightmap: impl Fn(usize) -> &'a [f32] + Sync,
) -> Vec<f64> {
    let mut out = vec![0f64; 3 * p];
    out.par_chunks_mut(3 * 1024).enumerate().for_each(|(b, acc)| {
        for t in terms {
            let l = &lightmap(t.k as usize)[3 * 1024 * b..][..acc.len()];
            for (j, (o, &x)) in acc.iter_mut().zip(l).enumerate() {
                *o += t.weight[j % 3] as f64 * x as f64;
            }
        }
    });
    out
}

fn rel_l2(a: &[f64], b: &[f64]) -> f64 {
    let num: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    let den: f64 = b.iter().map(|y| y * y).sum();
    (num / den).sqrt()
}

// -----------------------------------------------------------------------------------------------------------
// The render benchmark's scene, at any width.

#[path = "../benches/support/scene.rs"]
mod scene;
use scene::{Scene, sky};

// -----------------------------------------------------------------------------------------------------------
// A prototype render kernel for the fixed-point pixel-frame encoding, timed against the same loops for dense
// f32 and f16 and against the streaming bandwidth, on `COPIES` copies of the image (distinct memory, so that a
// frame reads as many bytes as the benchmark's 256² at COPIES = 4). Plain loops, compiled for AVX2 + FMA when
// the CPU has them (else the baseline), like `render/kernel.rs`; a first cut, not a tuned kernel.

/// Copies of the image in the timed frames.
const COPIES: usize = 4;
/// Timed frames of each kernel and M′.
const ROUNDS: usize = 15;
/// Pixels decoded per step of a block: the accumulators (3 lighting channels × 3 planes) stay in L1.
const SUB: usize = 256;

/// One block as the prototype stores it.
#[derive(Clone)]
enum Packed {
    Zero,
    /// Interleaved RGB f16 (the fallback, or the whole dense f16 set).
    F16(Vec<f16>),
    /// Interleaved RGB f32 (the dense f32 set).
    F32(Vec<f32>),
    /// Fixed-point planes along the pixel frame: value = Σ_j q_j · step · e_j.
    Planes {
        step: f32,
        widths: [u8; 3],
        offsets: [usize; 3],
        data: Vec<u8>,
    },
}

/// Nibbles of 64 values in 32 bytes: byte i holds value i (low nibble) and value 32 + i (high nibble).
fn push_nibbles(q: impl Fn(usize) -> i32, n: usize, out: &mut Vec<u8>) {
    for g in (0..n).step_by(64) {
        for i in 0..32 {
            out.push(((q(g + i) & 0xF) | ((q(g + 32 + i) & 0xF) << 4)) as u8);
        }
    }
}

/// A lightmap's blocks for the prototype, in `enc` (dense f32, dense f16, or fixed point in the pixel frame
/// with 4-bit widths at the lightmap's step `step`).
fn pack(enc: Encoding, v: &[f32], frames: &[[[f32; 3]; 2]], step: f64) -> Vec<Packed> {
    let p = v.len() / 3;
    (0..p)
        .step_by(BLOCK)
        .map(|b0| {
            let n = BLOCK.min(p - b0);
            assert!(n.is_multiple_of(SUB), "the prototype needs whole sub-blocks");
            let vb = &v[3 * b0..3 * (b0 + n)];
            if vb.iter().all(|&x| x == 0.0) {
                return Packed::Zero;
            }
            let f16s = || Packed::F16(vb.iter().map(|&x| f16::from_f32(x)).collect());
            match enc {
                Encoding::F32 => Packed::F32(vb.to_vec()),
                Encoding::FixedLightmap { .. } => {
                    let (widths, _, q) =
                        quantize_block(vb, &frames[b0..b0 + n], step, Frame::Pixel, true);
                    let bytes = 16 + (n * widths.iter().sum::<u32>() as usize).div_ceil(8);
                    if widths.iter().any(|&w| w > 16) || bytes >= 6 * n {
                        return f16s();
                    }
                    if widths == [0; 3] {
                        return Packed::Zero;
                    }
                    let mut data = Vec::new();
                    let mut offsets = [0; 3];
                    for j in 0..3 {
                        offsets[j] = data.len();
                        let qj = |i: usize| q[i][j];
                        match widths[j] {
                            0 => {}
                            4 => push_nibbles(qj, n, &mut data),
                            8 => data.extend((0..n).map(|i| qj(i) as i8 as u8)),
                            12 => {
                                data.extend((0..n).map(|i| (qj(i) >> 4) as i8 as u8));
                                push_nibbles(qj, n, &mut data);
                            }
                            _ => data.extend((0..n).flat_map(|i| (qj(i) as i16).to_le_bytes())),
                        }
                    }
                    Packed::Planes {
                        step: step as f32,
                        widths: widths.map(|w| w as u8),
                        offsets,
                        data,
                    }
                }
                _ => f16s(),
            }
        })
        .collect()
}

impl Packed {
    fn bytes(&self) -> usize {
        match self {
            Packed::Zero => 0,
            Packed::F16(v) => 2 * v.len(),
            Packed::F32(v) => 4 * v.len(),
            Packed::Planes { data, .. } => 16 + data.len(),
        }
    }
}

/// Decodes values `s0..s0 + SUB` of a plane of width `w` (n values) into `stage`.
#[inline(always)]
fn decode_plane(data: &[u8], w: u8, n: usize, s0: usize, stage: &mut [f32; SUB]) {
    match w {
        4 => {
            let src = &data[s0 / 2..][..SUB / 2];
            for (g, (src, dst)) in src.chunks_exact(32).zip(stage.chunks_exact_mut(64)).enumerate()
            {
                let _ = g;
                let (lo, hi) = dst.split_at_mut(32);
                for ((&b, l), h) in src.iter().zip(lo).zip(hi) {
                    *l = (((b << 4) as i8) >> 4) as f32;
                    *h = ((b as i8) >> 4) as f32;
                }
            }
        }
        8 => {
            for (d, &b) in stage.iter_mut().zip(&data[s0..s0 + SUB]) {
                *d = b as i8 as f32;
            }
        }
        12 => {
            let high = &data[s0..s0 + SUB];
            let nib = &data[n + s0 / 2..][..SUB / 2];
            for ((src, dst), high) in
                nib.chunks_exact(32).zip(stage.chunks_exact_mut(64)).zip(high.chunks_exact(64))
            {
                let (lo, hi) = dst.split_at_mut(32);
                let (hl, hh) = high.split_at(32);
                for (i, &b) in src.iter().enumerate() {
                    lo[i] = ((((hl[i] as i8) as i32) << 4) | (b & 0xF) as i32) as f32;
                    hi[i] = ((((hh[i] as i8) as i32) << 4) | (b >> 4) as i32) as f32;
                }
            }
        }
        _ => {
            for (d, b) in stage.iter_mut().zip(data[2 * s0..2 * (s0 + SUB)].chunks_exact(2)) {
                *d = i16::from_le_bytes([b[0], b[1]]) as f32;
            }
        }
    }
}

/// One frame: `out` (3 values a pixel, every copy) = Σ_t weight_t · lightmap_t, lightmap t of copy r being
/// `sets[r][t]`, with the pixel frames `frames` (one image's).
fn render_prototype(
    sets: &[Vec<&Vec<Packed>>],
    weights: &[[f32; 3]],
    frames: &[[[f32; 3]; 2]],
    out: &mut [f32],
) {
    let blocks_per_copy = frames.len().div_ceil(BLOCK);
    #[cfg(target_arch = "x86_64")]
    let wide =
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma");
    out.par_chunks_mut(3 * BLOCK).enumerate().for_each(|(gb, ob)| {
        #[cfg(target_arch = "x86_64")]
        if wide {
            // SAFETY: AVX2 and FMA were detected on this CPU.
            unsafe { render_block_avx2(sets, weights, frames, blocks_per_copy, gb, ob) };
            return;
        }
        render_block(sets, weights, frames, blocks_per_copy, gb, ob);
    });
}

/// [`render_block`] compiled for AVX2 + FMA (the renderer's wide build; no contraction, so the same bits).
///
/// # Safety
/// The CPU must have AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn render_block_avx2(
    sets: &[Vec<&Vec<Packed>>],
    weights: &[[f32; 3]],
    frames: &[[[f32; 3]; 2]],
    blocks_per_copy: usize,
    gb: usize,
    ob: &mut [f32],
) {
    render_block(sets, weights, frames, blocks_per_copy, gb, ob);
}

/// Output block `gb` (of every copy's blocks in order) of [`render_prototype`].
#[inline(always)]
fn render_block(
    sets: &[Vec<&Vec<Packed>>],
    weights: &[[f32; 3]],
    frames: &[[[f32; 3]; 2]],
    blocks_per_copy: usize,
    gb: usize,
    ob: &mut [f32],
) {
    let (r, b) = (gb / blocks_per_copy, gb % blocks_per_copy);
    let n = ob.len() / 3;
    // Accumulators for the whole block (each payload is read once, front to back), decoded SUB values at a time.
    let mut acc = vec![0f32; 9 * n];
    let mut rgb = vec![0f32; 3 * n];
    let mut stage = [0f32; SUB];
    let mut stage3 = [0f32; 3 * SUB];
    for (lm, w) in sets[r].iter().zip(weights) {
        match &lm[b] {
            Packed::Zero => {}
            Packed::F32(v) => {
                for (a, x) in rgb.chunks_exact_mut(3).zip(v.chunks_exact(3)) {
                    a[0] += w[0] * x[0];
                    a[1] += w[1] * x[1];
                    a[2] += w[2] * x[2];
                }
            }
            Packed::F16(v) => {
                use half::slice::HalfFloatSliceExt;
                for (rgb, v) in rgb.chunks_exact_mut(3 * SUB).zip(v.chunks_exact(3 * SUB)) {
                    v.convert_to_f32_slice(&mut stage3);
                    for (a, x) in rgb.chunks_exact_mut(3).zip(stage3.chunks_exact(3)) {
                        a[0] += w[0] * x[0];
                        a[1] += w[1] * x[1];
                        a[2] += w[2] * x[2];
                    }
                }
            }
            Packed::Planes { step, widths, offsets, data } => {
                let (w0, w1, w2) = (w[0] * step, w[1] * step, w[2] * step);
                for j in 0..3 {
                    if widths[j] == 0 {
                        continue;
                    }
                    let [x0, x1, x2] = acc
                        .get_disjoint_mut([
                            j * n..(j + 1) * n,
                            (3 + j) * n..(4 + j) * n,
                            (6 + j) * n..(7 + j) * n,
                        ])
                        .expect("distinct");
                    for s0 in (0..n).step_by(SUB) {
                        decode_plane(&data[offsets[j]..], widths[j], n, s0, &mut stage);
                        for (((x0, x1), x2), &x) in x0[s0..s0 + SUB]
                            .iter_mut()
                            .zip(&mut x1[s0..s0 + SUB])
                            .zip(&mut x2[s0..s0 + SUB])
                            .zip(&stage)
                        {
                            *x0 += w0 * x;
                            *x1 += w1 * x;
                            *x2 += w2 * x;
                        }
                    }
                }
            }
        }
    }
    // The pixel frame, once per frame: out_c = Σ_j e_j[c] · acc[c][j] + rgb_c.
    for i in 0..n {
        let f = &frames[b * BLOCK + i];
        let e1 = Vec3::from_array(f[0]);
        let nn = Vec3::from_array(f[1]);
        let e = [e1, nn.cross(e1), nn];
        for c in 0..3 {
            ob[3 * i + c] = e[0][c] * acc[(3 * c) * n + i]
                + e[1][c] * acc[(3 * c + 1) * n + i]
                + e[2][c] * acc[(3 * c + 2) * n + i]
                + rgb[3 * i + c];
        }
    }
}

/// The median of `v` (the upper one of an even count).
fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Median wall seconds and median CPU seconds (summed over the process's threads) of `f` over `runs` calls.
fn time_median(runs: usize, mut f: impl FnMut()) -> (f64, f64) {
    let (mut wall, mut cpu): (Vec<f64>, Vec<f64>) = (0..runs)
        .map(|_| {
            let c0 = cpu_seconds();
            let t0 = std::time::Instant::now();
            f();
            (t0.elapsed().as_secs_f64(), cpu_seconds() - c0)
        })
        .unzip();
    wall.sort_by(f64::total_cmp);
    cpu.sort_by(f64::total_cmp);
    (wall[runs / 2], cpu[runs / 2])
}

/// CPU time of this process so far, summed over its threads (from the scheduler; 0 where unavailable).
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

/// The streaming read bandwidth with every thread (bytes per second): the render benchmark's 2 GiB sum.
fn streaming_bandwidth() -> f64 {
    let buf = vec![1f32; (2usize << 30) / 4];
    let sum = |v: &[f32]| -> f32 {
        let mut acc = [0f32; 16];
        let mut chunks = v.chunks_exact(16);
        for c in &mut chunks {
            for i in 0..16 {
                acc[i] += c[i];
            }
        }
        acc.iter().sum::<f32>() + chunks.remainder().iter().sum::<f32>()
    };
    let (t, _) = time_median(7, || {
        let s: f32 = buf.par_chunks(1 << 20).map(sum).sum();
        std::hint::black_box(s);
    });
    (2usize << 30) as f64 / t
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// A seeded lightmap of `blocks` blocks, block b's values of magnitude `scales[b]` (0: a zero block), and
    /// random orthonormal per-pixel frames.
    fn lightmap(seed: u64, scales: &[f32]) -> (Vec<f32>, Vec<[[f32; 3]; 2]>) {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let p = scales.len() * BLOCK;
        let unit = |rng: &mut rand_pcg::Pcg64| {
            DVec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            )
            .normalize()
        };
        let frames: Vec<[[f32; 3]; 2]> = (0..p)
            .map(|_| {
                let e1 = unit(&mut rng);
                let n = unit(&mut rng);
                let n = (n - e1 * e1.dot(n)).normalize();
                [e1.to_array().map(|x| x as f32), n.to_array().map(|x| x as f32)]
            })
            .collect();
        // Mostly along e₁, less along e₂, little along n (like a transport near a colour plane), smooth across
        // the block plus noise, so that the three coordinate planes need different widths.
        let v = (0..p)
            .flat_map(|j| {
                let s = scales[j / BLOCK] as f64;
                let e1 = DVec3::from_array(frames[j][0].map(f64::from));
                let n = DVec3::from_array(frames[j][1].map(f64::from));
                let mut c = || (j as f64 * 0.01).sin() + 0.3 * rng.random_range(-1.0..1.0);
                let x = (e1 * c() + n.cross(e1) * (0.05 * c()) + n * (0.001 * c())) * s;
                x.to_array().map(|x| x as f32)
            })
            .collect();
        (v, frames)
    }

    fn energy(a: &[f32], b: &[f32]) -> f64 {
        a.iter().zip(b).map(|(&x, &y)| (x as f64 - y as f64).powi(2)).sum()
    }

    #[test]
    fn budgeted_encodings_stay_within_their_stated_error() {
        let (v, frames) = lightmap(7, &[1.0, 0.0, 1e-3, 30.0]);
        let f16_energy: f64 = v.iter().map(|&x| (r16(x as f64) - x as f64).powi(2)).sum();
        assert!(f16_energy > 0.0);
        let p = v.len() / 3;
        for gamma in [0.5, 1.0] {
            for frame in [Frame::Rgb, Frame::Block, Frame::Pixel] {
                for nibbles in [false, true] {
                    for enc in [
                        Encoding::FixedLightmap { gamma, frame, nibbles },
                        Encoding::Fixed { gamma, frame, nibbles },
                        Encoding::BudgetSparse(gamma),
                        Encoding::Colour(gamma),
                    ] {
                        let (dec, cost) = encode(enc, &v, 0, p, &frames);
                        let e = energy(&dec, &v);
                        // The decoded values are f32: allow their rounding on top of the budget.
                        let bound = (1.0 + gamma) * f16_energy * (1.0 + 1e-6) + 1e-12;
                        assert!(e <= bound, "{}: error energy {e:e} > {bound:e}", enc.name());
                        assert!(cost.blocks[0] >= 1, "{}: the zero block", enc.name());
                        assert!(
                            cost.bytes < 6 * p as u64 + 64 * 4,
                            "{}: {} bytes",
                            enc.name(),
                            cost.bytes
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn prototype_kernel_decodes_what_the_simulation_decodes() {
        // Blocks of very different magnitudes, so that one step per lightmap gives every plane width.
        let (v, frames) = lightmap(11, &[1e-4, 3e-3, 0.05, 1.0, 20.0, 0.0]);
        let p = v.len() / 3;
        let enc = Encoding::FixedLightmap { gamma: 0.5, frame: Frame::Pixel, nibbles: true };
        let (dec, cost) = encode(enc, &v, 0, p, &frames);
        let packed = pack(enc, &v, &frames, cost.step);
        let mut widths = std::collections::BTreeSet::new();
        for b in &packed {
            if let Packed::Planes { widths: w, .. } = b {
                widths.extend(w.iter().copied());
            }
        }
        for w in [4, 8, 12, 16] {
            assert!(widths.contains(&w), "width {w} not exercised: {widths:?}");
        }
        let weights = [[1.0f32, 1.0, 1.0], [0.5, -2.0, 3.0]];
        let sets = vec![vec![&packed, &packed]];
        let mut out = vec![0f32; 3 * p];
        render_prototype(&sets, &weights, &frames, &mut out);
        let scale = [1.5f32, -1.0, 4.0];
        for (i, (&o, &d)) in out.iter().zip(&dec).enumerate() {
            let want = scale[i % 3] * d;
            // f32 frame arithmetic against the simulation's f64, relative to the pixel's magnitude.
            let px = &dec[i / 3 * 3..][..3];
            let norm = px.iter().map(|x| x * x).sum::<f32>().sqrt();
            assert!((o - want).abs() <= 1e-5 * 4.0 * norm, "value {i}: {o} against {want}");
        }
    }
}
