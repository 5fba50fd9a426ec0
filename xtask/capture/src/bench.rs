//! `cargo xtask bench-capture`: shadow-ray throughput and the wall time of each capture stage.
//!
//! Everything is measured in one run, side by side, because the machine's cores are shared: the per-ray
//! obvhs baselines run on the same rays as the fast pass, right before it.
#![allow(clippy::print_stdout)]

use std::path::Path;
use std::time::Instant;

use anyhow::Context;
use glam::Vec3;
use rayon::prelude::*;

use super::control::{ControlDirections, EnvSamples};
use super::directions::{DENSE_FULL, DENSE_QUICK, fibonacci_sphere};
use super::progress::Bars;
use super::scene::{Scene, SceneKind, TEAPOT_TESSELLATION};
use super::transport::{Capture, Scratch};

/// What to benchmark.
#[derive(Clone, Debug)]
pub struct BenchOptions {
    /// Image sizes (square) for the stage timings.
    pub sizes: Vec<u32>,
    /// Dense direction counts for the control stage.
    pub dense: Vec<usize>,
    /// Frames of the control stage.
    pub frames: usize,
    /// Light directions of the ray-throughput test.
    pub throughput_directions: usize,
    /// Progress bars on stderr or none.
    pub bars: Bars,
}

impl Default for BenchOptions {
    fn default() -> Self {
        Self {
            sizes: vec![128, 256],
            dense: vec![DENSE_QUICK, DENSE_FULL],
            frames: 24,
            throughput_directions: 256,
            bars: Bars::Hidden,
        }
    }
}

/// Runs the benchmark and prints its tables (markdown) to stdout.
pub fn run(data_dir: &Path, options: &BenchOptions) -> anyhow::Result<()> {
    let threads = rayon::current_num_threads();
    println!("# bench-capture\n");
    println!("threads (all cores): {threads}; date: {}\n", today());
    let bunny = Scene::load(&SceneKind::Bunny, data_dir)?;
    let teapot = Scene::load(&SceneKind::Teapot { tessellation: TEAPOT_TESSELLATION }, data_dir)?;
    throughput(&bunny, 128, options)?;
    println!();
    println!(
        "## Stage wall times (one IAI = 6144 Fibonacci directions standing in for a grid; control T = {})\n",
        options.frames
    );
    println!(
        "| scene | size | covered px | triangles | setup s | IAI s | IAI M rays/s | dense D | control transport s | M rays/s | GEMM s | GEMM GFLOP/s |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for scene in [&bunny, &teapot] {
        for &size in &options.sizes {
            stages(scene, size, options)?;
        }
    }
    Ok(())
}

fn today() -> String {
    std::process::Command::new("date")
        .arg("+%Y-%m-%d")
        .output()
        .ok()
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map_or_else(|| "unknown".into(), |s| s.trim().to_owned())
}

/// Shadow rays per second on one scene: fast pass vs per-ray obvhs, one thread and all cores.
fn throughput(scene: &Scene, size: u32, options: &BenchOptions) -> anyhow::Result<()> {
    let capture = Capture::new(scene, size, size)?;
    let dirs: Vec<Vec3> = fibonacci_sphere(2 * options.throughput_directions)
        .into_iter()
        .filter(|d| d.z > 0.0)
        .collect();
    let rays: Vec<Vec<Vec3>> = dirs.iter().map(|&d| capture.shadow_ray_origins(d)).collect();
    let total: usize = rays.iter().map(Vec::len).sum();
    println!(
        "## Shadow rays/s, {} at {size}² ({} covered px, {} triangles), {} directions above the horizon, {total} rays\n",
        scene.name,
        capture.covered_pixels().len(),
        scene.object.triangles.len(),
        dirs.len()
    );
    println!("| method | threads | seconds | M rays/s | × per-ray obvhs (Möller), same threads |");
    println!("|---|---|---|---|---|");
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().context("a 1-thread pool")?;
    let mut reference: Vec<Vec<bool>> = Vec::new();
    let mut mismatches = 0usize;
    for (pool_threads, pool) in [(1, Some(&one)), (rayon::current_num_threads(), None)] {
        let run = |f: &(dyn Fn() -> Vec<Vec<bool>> + Sync)| match pool {
            Some(p) => p.install(f),
            None => f(),
        };
        let time = |f: &(dyn Fn() -> Vec<Vec<bool>> + Sync)| {
            let start = Instant::now();
            let out = run(f);
            (start.elapsed().as_secs_f64(), out)
        };
        let (moller_s, _) = time(&|| {
            dirs.par_iter()
                .zip(&rays)
                .map(|(&d, os)| {
                    os.iter().map(|&o| capture.oracle().occluded_moller(o, d)).collect()
                })
                .collect()
        });
        let (oracle_s, oracle) = time(&|| {
            dirs.par_iter()
                .zip(&rays)
                .map(|(&d, os)| os.iter().map(|&o| capture.oracle().occluded(o, d)).collect())
                .collect()
        });
        let (fast_s, fast) = time(&|| {
            dirs.par_iter()
                .zip(&rays)
                .map_init(Scratch::default, |s, (&d, os)| capture.occluded_per_direction(d, os, s))
                .collect()
        });
        mismatches +=
            fast.iter().flatten().zip(oracle.iter().flatten()).filter(|(a, b)| a != b).count();
        if reference.is_empty() {
            reference = fast;
        }
        let m = total as f64 / 1e6;
        for (name, s) in [
            ("per-ray obvhs, Möller–Trumbore (baseline)", moller_s),
            ("per-ray obvhs, exact watertight predicate (oracle)", oracle_s),
            ("exact per-direction pass (fast)", fast_s),
        ] {
            println!("| {name} | {pool_threads} | {s:.3} | {:.2} | {:.1} |", m / s, moller_s / s);
        }
    }
    println!("\nfast pass vs oracle: {mismatches} of {} ray answers differ", 2 * total);
    Ok(())
}

/// The stages of one scene at one size.
fn stages(scene: &Scene, size: u32, options: &BenchOptions) -> anyhow::Result<()> {
    let start = Instant::now();
    let capture = Capture::new(scene, size, size)?;
    let setup = start.elapsed().as_secs_f64();
    let dirs = fibonacci_sphere(6144);
    let mut checksum = 0.0f64;
    let iai = capture.capture_images(&dirs, &mut options.bars.stage("iai", "dirs"), |_, img| {
        checksum += img.iter().map(|&x| f64::from(x)).sum::<f64>();
        Ok(())
    })?;
    for &d in &options.dense {
        let dense = fibonacci_sphere(d);
        let env = synthetic_env(&dense, options.frames)?;
        let (frames, stats) = capture.render_controls(
            &ControlDirections::uniform(&dense),
            &env,
            &mut options.bars.stage("control", "dirs"),
        )?;
        std::hint::black_box(frames.as_slice().first());
        println!(
            "| {} | {size}² | {} | {} | {setup:.2} | {:.2} | {:.1} | {d} | {:.2} | {:.1} | {:.2} | {:.1} |",
            scene.name,
            capture.covered_pixels().len(),
            scene.object.triangles.len(),
            iai.seconds,
            iai.rays as f64 / iai.seconds / 1e6,
            stats.transport.seconds,
            stats.transport.rays as f64 / stats.transport.seconds / 1e6,
            stats.gemm_seconds,
            stats.gemm_flops / stats.gemm_seconds / 1e9,
        );
    }
    std::hint::black_box(checksum);
    Ok(())
}

/// A sky with a sun circling the zenith, one position a frame (a stand-in for a rotating HDR map).
pub(crate) fn synthetic_env(dirs: &[Vec3], frames: usize) -> anyhow::Result<EnvSamples> {
    EnvSamples::from_fn(dirs, frames, |d, t| {
        let phi = std::f32::consts::TAU * t as f32 / frames as f32;
        let sun = Vec3::new(phi.cos() * 0.6, phi.sin() * 0.6, 0.8).normalize();
        let sky = Vec3::new(0.3, 0.45, 0.8) * d.z.max(0.0) + Vec3::splat(0.05);
        sky + Vec3::new(20.0, 18.0, 15.0) * d.dot(sun).max(0.0).powi(64)
    })
}
