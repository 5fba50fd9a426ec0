//! A frame's lighting work — sampling the rotated map onto the grid, the Haar transform and the selection of
//! 200 terms — against the render it feeds, and the setup a new map costs, on a 2048×1024 HDR lat-long map for
//! the isocube and the cube map at N = 32 and 64, all measured in one run.
//!
//! Run with `cargo bench -p relight --bench lighting`. After criterion, the run prints (stdout) a Markdown table
//! of *paired* timings: each variant, a copy of the map's pixels and the render of 200 dense lightmaps on a
//! 256×256 RGB image are timed alternately (fastest of 15 rounds each, three times), so bursts of load on the
//! shared cores hit all alike; then the ratio of the lighting work to the render, and the setup time
//! (`Projector::new`, median of three). Every frame uses a new rotation, as a sequence does. For area sampling
//! it states the frame's prefix lookups (`GridSampler::area_cost`) and their floor: one 64-byte cache line each,
//! moved at the rate the copy of the map moves bytes (read + write), and that floor's share of the frame.
//!
//! The render: M′ = 200 lightmaps of 256×256 RGB stored dense (f16 and f32), from a synthetic set written to a
//! temporary directory (an isocube N = 8 Haar set, 384 lightmaps, every value non-zero); a frame's render cost
//! depends on M′, the image and the encoding, not on N, so it stands for the render at every grid size.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, criterion_group};
use iai_io::{
    Basis, Channels, Codec, EnvLayout, EnvMap, LmapHeader, LmapReader, LmapWriteOptions,
    LmapWriter, Orientation, Sparsity,
};
use relight::{
    Grid, GridKind, Lighting, LightingBasis, Priority, Projector, RenderOptions, Renderer,
    Sampling, Selector, SphereGrid, Term, Verify, Weighting,
};

const TERMS: usize = 200;
const MAP_WIDTH: u32 = 2048;
const IMAGE: u32 = 256;

/// A 2048×1024 HDR sky: a smooth gradient of 0.01–1 and a sun of 1e6 (radius 0.5°).
fn sky() -> EnvMap {
    let sun = glam::DVec3::new(0.4, -0.2, 0.85).normalize();
    EnvMap::from_fn(EnvLayout::LatLong, MAP_WIDTH, MAP_WIDTH / 2, Orientation::IDENTITY, |d| {
        let d = glam::DVec3::from_array(d);
        let sky = 0.01 + 0.99 * (0.5 + 0.5 * d.z).powi(3);
        let s = if d.angle_between(sun) < 0.5f64.to_radians() { 1e6 } else { 0.0 };
        [(sky + s) as f32, (0.9 * sky + s) as f32, (1.2 * sky + s) as f32]
    })
    .expect("sky")
}

struct Variant {
    name: String,
    grid: Grid,
    sampling: Sampling,
    /// Median of three `Projector::new` calls, seconds.
    setup: f64,
    projector: Projector,
    selector: Selector,
    lighting: Lighting,
    terms: Vec<Term>,
}

impl Variant {
    fn frame(&mut self, rotation: f64) {
        self.projector.project_into(rotation, &mut self.lighting).expect("project");
        self.selector
            .select_into(self.lighting.coefficients(), TERMS, &mut self.terms)
            .expect("select");
        black_box(&self.terms);
    }
}

fn variants(env: &EnvMap) -> Vec<Variant> {
    let mut v = Vec::new();
    for n in [32, 64] {
        for kind in GridKind::ALL {
            let grid = Grid::new(kind, n).expect("grid");
            let basis = LightingBasis::Haar { grid, weighting: Weighting::Lighting };
            for sampling in [Sampling::Area, Sampling::Point] {
                let mut setups = Vec::new();
                let mut projector = None;
                for _ in 0..3 {
                    let start = Instant::now();
                    projector = Some(Projector::new(&basis, env, sampling).expect("projector"));
                    setups.push(start.elapsed().as_secs_f64());
                }
                setups.sort_by(f64::total_cmp);
                let projector = projector.expect("built");
                let selector =
                    Selector::new(Priority::Area, projector.transform().areas()).expect("selector");
                let lighting = projector.new_lighting();
                v.push(Variant {
                    name: format!("{grid}/{sampling}+select{TERMS}"),
                    grid,
                    sampling,
                    setup: setups[1],
                    projector,
                    selector,
                    lighting,
                    terms: Vec::new(),
                });
            }
        }
    }
    v
}

/// A synthetic 256×256 RGB lightmap set (isocube N = 8 Haar basis, 384 lightmaps, smooth non-zero values),
/// stored dense with `codec`.
fn write_lightmaps(path: &std::path::Path, codec: Codec) -> LmapReader {
    let basis = Basis::IsoHaar { n: 8 };
    let m = 6 * 8 * 8;
    let header = LmapHeader::new(
        basis,
        IMAGE,
        IMAGE,
        Channels::Rgb,
        relight::DEFAULT_BLOCK_PIXELS,
        vec![(4.0 * std::f64::consts::PI / 384.0) as f32; m],
    );
    let options = LmapWriteOptions { codec, sparsity: Sparsity::Dense, zero_threshold: 0.0 };
    let mut w = LmapWriter::create(path, &header, &options).expect("create");
    for b in 0..header.block_count() {
        let range = header.block_range(b);
        for k in 0..m {
            let values: Vec<f32> = range
                .clone()
                .flat_map(|p| {
                    let (x, y) = ((p % IMAGE as usize) as f32, (p / IMAGE as usize) as f32);
                    let v =
                        0.5 + 0.4 * (0.013 * x * (k % 7 + 1) as f32 + 0.007 * y * k as f32).sin();
                    [v, 0.9 * v, 1.1 * v]
                })
                .collect();
            w.write_block(k, b, &values).expect("block");
        }
    }
    w.finish().expect("finish");
    LmapReader::open(path).expect("open")
}

fn lighting(c: &mut Criterion) {
    let env = sky();
    let mut group = c.benchmark_group("frame");
    group
        .measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(300))
        .sample_size(20);
    let mut copy = env.pixels().to_vec();
    group.bench_function("copy-env-pixels", |b| {
        b.iter(|| copy.copy_from_slice(black_box(env.pixels())))
    });
    for mut v in variants(&env) {
        let mut t = 0u64;
        group.bench_function(BenchmarkId::from_parameter(&v.name), |b| {
            b.iter(|| {
                t += 1;
                v.frame(t as f64 * 0.05);
            })
        });
    }
    group.finish();
}

criterion_group!(benches, lighting);

/// CPU time of all the process's threads so far, in seconds (from `/proc/self/task/*/schedstat`, Linux), so
/// time spent waiting for a shared core does not count; 0 where unavailable.
fn cpu_seconds() -> f64 {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else { return 0.0 };
    tasks
        .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("schedstat")).ok())
        .filter_map(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .sum::<f64>()
        * 1e-9
}

/// The fastest of 15 rounds of `frames` calls: (wall, CPU) seconds per call, from the round of least wall time.
fn fastest(frames: usize, mut f: impl FnMut(usize)) -> (f64, f64) {
    (0..15)
        .map(|round| {
            let (start, cpu) = (Instant::now(), cpu_seconds());
            for i in 0..frames {
                f(round * frames + i);
            }
            let n = frames as f64;
            (start.elapsed().as_secs_f64() / n, (cpu_seconds() - cpu) / n)
        })
        .fold((f64::INFINITY, 0.0), |a, b| if b.0 < a.0 { b } else { a })
}

#[allow(clippy::print_stdout)]
fn paired() {
    let env = sky();
    let dir = tempfile::tempdir().expect("tempdir");
    let sets: Vec<(&str, LmapReader)> = [("dense f16", Codec::F16), ("dense f32", Codec::F32)]
        .into_iter()
        .map(|(name, codec)| {
            (name, write_lightmaps(&dir.path().join(format!("{name}.lmap")), codec))
        })
        .collect();
    let renderers: Vec<(&str, Renderer<'_>)> = sets
        .iter()
        .map(|(name, lmap)| {
            let options = RenderOptions { verify: Verify::Never, ..RenderOptions::default() };
            (*name, Renderer::with_options(lmap, options))
        })
        .collect();
    let terms: Vec<Term> = (0..TERMS as u32)
        .map(|k| Term { k, weight: [0.5 + 0.001 * k as f32, 0.4, -0.3] })
        .collect();
    let mut image = vec![0f32; renderers[0].1.output_len()];
    let mut copy = env.pixels().to_vec();
    let map_mb = env.pixels().len() as f64 * 4.0 / 1e6;
    println!(
        "\nPaired timings, 2 threads (fastest of 15 rounds, best of 3, alternating with a copy of the map's \
         {map_mb:.1} MB and with the render of {TERMS} lightmaps on {IMAGE}×{IMAGE} RGB):\n"
    );
    let mut rows = Vec::new();
    for mut v in variants(&env) {
        let (mut tv, mut tc) = ((f64::INFINITY, 0.0), f64::INFINITY);
        let mut tr = vec![f64::INFINITY; renderers.len()];
        for _ in 0..3 {
            let t = fastest(20, |i| v.frame(i as f64 * 0.05 + 0.01));
            if t.0 < tv.0 {
                tv = t;
            }
            tc = tc.min(fastest(10, |_| copy.copy_from_slice(black_box(env.pixels()))).0);
            for ((_, r), best) in renderers.iter().zip(&mut tr) {
                *best =
                    best.min(fastest(5, |_| r.render_into(&terms, &mut image).expect("render")).0);
            }
        }
        let cost = v.projector.sampler().area_cost();
        rows.push((v.name.clone(), v.grid, v.sampling, v.setup, tv, tc, tr, cost));
    }
    let render_names: Vec<&str> = renderers.iter().map(|r| r.0).collect();
    println!(
        "| variant | setup ms | lighting wall ms per frame | CPU ms per frame | copy of the map ms | lookups per \
         frame | table MB | lookup floor ms | floor ÷ frame | {} |",
        render_names
            .iter()
            .map(|n| format!("render {n} ms | lighting ÷ render {n}"))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    println!(
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|{}",
        "---:|---:|".repeat(render_names.len())
    );
    for (name, _, _, setup, tv, tc, tr, cost) in &rows {
        let renders: Vec<String> =
            tr.iter().map(|r| format!("{:.3} | {:.1} %", r * 1e3, 100.0 * tv.0 / r)).collect();
        // The floor: one 64-byte line per lookup, at the rate the copy moves bytes (read + write).
        let (lookups, table, floor) = match cost {
            Some(c) => {
                let floor = c.lookups as f64 * 64.0 / (2.0 * map_mb * 1e6 / tc);
                (c.lookups.to_string(), format!("{:.1}", c.table_bytes as f64 / 1e6), Some(floor))
            }
            None => (String::new(), String::new(), None),
        };
        println!(
            "| {name} | {:.1} | {:.3} | {:.3} | {:.3} | {lookups} | {table} | {} | {} | {} |",
            setup * 1e3,
            tv.0 * 1e3,
            tv.1 * 1e3,
            tc * 1e3,
            floor.map(|f| format!("{:.3}", f * 1e3)).unwrap_or_default(),
            floor.map(|f| format!("{:.0} %", 100.0 * f / tv.0)).unwrap_or_default(),
            renders.join(" | ")
        );
    }
    let goal = |n: u32| {
        rows.iter()
            .filter(|r| r.1.n() == n && r.1.kind() == GridKind::Isocube && r.2 == Sampling::Area)
            .map(|r| (r.4.0, r.6.iter().copied().fold(f64::INFINITY, f64::min), r.3))
            .next()
    };
    println!();
    for n in [32, 64] {
        if let Some((frame, render, setup)) = goal(n) {
            println!(
                "isocube N = {n}, area sampling: lighting work {:.3} ms = {:.1} % of the fastest render \
                 ({:.3} ms; goal ≤ 10 %), setup {:.1} ms (goal ≤ 100 ms)",
                frame * 1e3,
                100.0 * frame / render,
                render * 1e3,
                setup * 1e3
            );
        }
    }
}

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    if std::env::args().any(|a| a == "--bench") {
        paired();
    }
}
