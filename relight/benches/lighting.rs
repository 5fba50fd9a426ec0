//! Lighting projection and selection per frame (the budget of dynamic lighting: ≤ 1 ms for projection +
//! selection), N = 32 on both grids, a 1024×512 HDR lat-long map, against a copy of the map's pixels measured
//! in the same run.
//!
//! Run with `cargo bench -p relight --bench lighting`. After criterion, the run prints a table of *paired*
//! timings: each variant and the copy are timed alternately (fastest of 15 rounds of 20 frames each), so bursts
//! of load on shared cores hit both alike. Every frame uses a new rotation, as a sequence does.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, criterion_group};
use iai_io::{EnvLayout, EnvMap, Orientation};
use relight::{
    Grid, GridKind, Lighting, LightingBasis, Priority, Projector, Sampling, Selector, Weighting,
};

const N: u32 = 32;
const TERMS: usize = 200;

/// A 1024×512 HDR sky: a smooth gradient of 0.01–1 and a sun of 1e6 (radius 0.5°).
fn sky() -> EnvMap {
    let sun = glam::DVec3::new(0.4, -0.2, 0.85).normalize();
    EnvMap::from_fn(EnvLayout::LatLong, 1024, 512, Orientation::IDENTITY, |d| {
        let d = glam::DVec3::from_array(d);
        let sky = 0.01 + 0.99 * (0.5 + 0.5 * d.z).powi(3);
        let s = if d.angle_between(sun) < 0.5f64.to_radians() { 1e6 } else { 0.0 };
        [(sky + s) as f32, (0.9 * sky + s) as f32, (1.2 * sky + s) as f32]
    })
    .expect("sky")
}

struct Variant {
    name: String,
    projector: Projector,
    selector: Selector,
    lighting: Lighting,
    terms: Vec<relight::Term>,
    select: bool,
}

impl Variant {
    fn frame(&mut self, rotation: f64) {
        self.projector.project_into(rotation, &mut self.lighting).expect("project");
        if self.select {
            self.selector
                .select_into(self.lighting.coefficients(), TERMS, &mut self.terms)
                .expect("select");
        }
        black_box(&self.terms);
        black_box(self.lighting.coefficients());
    }
}

fn variants(env: &EnvMap) -> Vec<Variant> {
    let mut v = Vec::new();
    for kind in GridKind::ALL {
        let basis = LightingBasis::Haar {
            grid: Grid::new(kind, N).expect("grid"),
            weighting: Weighting::Lighting,
        };
        for (sampling, select) in [
            (Sampling::Area, true),
            (Sampling::Area, false),
            (Sampling::Point, true),
            (Sampling::Supersample { per_side: 4 }, true),
        ] {
            let start = Instant::now();
            let projector = Projector::new(&basis, env, sampling).expect("projector");
            let setup = start.elapsed();
            let selector =
                Selector::new(Priority::Area, projector.transform().areas()).expect("selector");
            let lighting = projector.new_lighting();
            let what = if select { format!("+select{TERMS}") } else { String::new() };
            eprintln!("setup {kind} {sampling}: {:.1} ms", setup.as_secs_f64() * 1e3);
            v.push(Variant {
                name: format!("{kind}/{sampling}{what}"),
                projector,
                selector,
                lighting,
                terms: Vec::new(),
                select,
            });
        }
    }
    v
}

fn lighting(c: &mut Criterion) {
    let env = sky();
    let mut group = c.benchmark_group("frame");
    group
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_millis(500))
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
    let mut copy = env.pixels().to_vec();
    println!(
        "\nPaired timings (fastest of 15 rounds of 20 frames, alternating with a copy of the map's 6.3 MB):\n"
    );
    println!(
        "| variant | wall ms per frame | CPU ms per frame | copy wall ms | wall ratio to copy |"
    );
    println!("|---|---:|---:|---:|---:|");
    for mut v in variants(&env) {
        let (mut tv, mut tc) = ((f64::INFINITY, 0.0), f64::INFINITY);
        for _ in 0..3 {
            let t = fastest(20, |i| v.frame(i as f64 * 0.05 + 0.01));
            if t.0 < tv.0 {
                tv = t;
            }
            tc = tc.min(fastest(20, |_| copy.copy_from_slice(black_box(env.pixels()))).0);
        }
        println!(
            "| {} | {:.3} | {:.3} | {:.3} | {:.2} |",
            v.name,
            tv.0 * 1e3,
            tv.1 * 1e3,
            tc * 1e3,
            tv.0 / tc
        );
    }
}

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    if std::env::args().any(|a| a == "--bench") {
        paired();
    }
}
