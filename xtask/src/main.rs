//! `cargo xtask`: the project's automation — the paper's experiments, scene capture, benchmarks and fuzzing.
//!
//! Run `cargo xtask --help` for the commands. The work lives in three parts, each with its own narrow surface:
//! the ray caster (the `capture` crate, `xtask/capture`), the report toolkit (the `report` crate,
//! `xtask/report`) and the paper's experiments ([`paper`], which uses both; [`dome`], the sparse-light-set
//! experiment, and [`grids`], the equal-area-grids experiment, too, sharing [`experiment`]); [`fuzz`] drives
//! cargo-fuzz. This file is only the command line.
#![allow(clippy::print_stdout)]

mod bench;
mod dome;
mod experiment;
mod fuzz;
mod grids;
mod paper;
mod publish;

use std::path::PathBuf;
use std::time::Instant;

use capture::{Bars, BenchOptions, CaptureConfig, DENSE_FULL, DENSE_QUICK, Scale, UpAxis};
use clap::{Parser, Subcommand};
use paper::PaperConfig;
use relight::SphereGrid;

/// The repository root (the parent of this crate's directory), found from `CARGO_MANIFEST_DIR`.
fn repo_root() -> PathBuf {
    let manifest = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    manifest.parent().unwrap_or(manifest).to_path_buf()
}

/// Project automation for the isocube relighting workspace.
#[derive(Parser)]
#[command(name = "cargo xtask", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Reproduce the seed paper's experiments and write `target/paper/report.md`.
    Paper {
        /// The quick scale (the default): 128² images, N = 32 (and 64 for TEAPOT), T = 120 frames.
        #[arg(long, conflicts_with_all = ["full", "smoke"])]
        quick: bool,
        /// The paper's scale (256² images, controls at D = 81,920, every frame) instead of the quick default.
        #[arg(long, conflicts_with = "smoke")]
        full: bool,
        /// A tiny pipeline check: 16² images, N = 4 and 8, 3 frames (what the smoke test runs).
        #[arg(long)]
        smoke: bool,
        /// Rebuild the captures and lightmaps even if cached ones exist.
        #[arg(long)]
        fresh: bool,
        /// Output directory (default: `<repo>/target/paper`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Hide the progress bars.
        #[arg(long)]
        quiet: bool,
    },
    /// Capture every dataset of the experiments (IAIs, lighting sequences, control images) into
    /// `target/paper/data/`, reusing what an earlier run with the same parameters made.
    Capture {
        /// 128² images, controls at D = 81,920, T = 120 (the default).
        #[arg(long, conflicts_with_all = ["full", "smoke"])]
        quick: bool,
        /// The paper's scale: 256² images, controls at D = 81,920.
        #[arg(long, conflicts_with = "smoke")]
        full: bool,
        /// A tiny pipeline check: 16² images, N = 4 and 8, D = 2048, 3 frames.
        #[arg(long)]
        smoke: bool,
        /// Rebuild every dataset even if a cached one exists.
        #[arg(long)]
        fresh: bool,
        /// Output directory (default: `<repo>/target/paper/data`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Capture a user OBJ mesh (diffuse, on the ground) instead of TEAPOT and BUNNY.
        #[arg(long)]
        mesh: Option<PathBuf>,
        /// The up axis of `--mesh`.
        #[arg(long, value_enum, default_value_t = UpAxis::Y, requires = "mesh")]
        up: UpAxis,
        /// Hide the progress bars.
        #[arg(long)]
        quiet: bool,
    },
    /// The dome experiment (issue 18): TEAPOT and BUNNY under 49- and 100-light upper-hemisphere domes,
    /// reconstructed by each `relight build --reconstruct` mode, relit under the shipped maps and compared with the
    /// dense control and the full IAI; writes `target/dome/report.md`. Reuses the quick run's cached datasets.
    Dome(experiment::ExperimentArgs),
    /// The equal-area-grids experiment (issue 17): Haar lightmaps of TEAPOT and BUNNY on the isocube, the cube map
    /// and the octahedral square, error against the dense control versus median frame time at shared budgets M′;
    /// writes `target/grids/report.md`. Reuses the quick run's cached datasets and caches its own captures.
    Grids(experiment::ExperimentArgs),
    /// Radiance statistics of the shipped environment maps (energy above the horizon, compactness).
    EnvStats,
    /// Benchmark the scene capture: shadow rays/s (fast pass vs per-ray obvhs) and stage wall times.
    BenchCapture {
        /// Only 128² and the quick dense set (a smoke run).
        #[arg(long)]
        quick: bool,
        /// Frames of the control stage.
        #[arg(long, default_value_t = 24)]
        frames: usize,
        /// Show progress bars on stderr.
        #[arg(long)]
        progress: bool,
    },
    /// Run the cargo-fuzz targets of `fuzz/` (stable, no sanitizer) for N seconds each and print a table.
    Fuzz(fuzz::FuzzArgs),
    /// Commit a quick run of `paper` into `docs/results/quick/` and rewrite the README's results block from it.
    Publish(publish::PublishArgs),
    /// Issue 15's frame benchmarks in one run: lighting work against the render at N = 32 and 64 with setup
    /// times, every encoding's time, bytes and error, and the portable kernels against a native build; writes
    /// `target/bench-frame/report.md`.
    BenchFrame(bench::BenchArgs),
}

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn run() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Paper { quick: _, full, smoke, fresh, out, quiet } => {
            let scale = if full {
                Scale::Full
            } else if smoke {
                Scale::Smoke
            } else {
                Scale::Quick
            };
            paper(scale, fresh, out, quiet)?;
        }
        Command::Capture { quick: _, full, smoke, fresh, out, mesh, up, quiet } => {
            let scale = if full {
                Scale::Full
            } else if smoke {
                Scale::Smoke
            } else {
                Scale::Quick
            };
            capture(scale, fresh, out, mesh, up, quiet)?;
        }
        Command::Dome(args) => dome::run(&repo_root(), &args)?,
        Command::Grids(args) => grids::run(&repo_root(), &args)?,
        Command::EnvStats => env_stats()?,
        Command::BenchCapture { quick, frames, progress } => {
            let mut options = BenchOptions {
                frames,
                bars: if progress { Bars::Shown } else { Bars::Hidden },
                ..BenchOptions::default()
            };
            if quick {
                options.sizes = vec![128];
                options.dense = vec![DENSE_QUICK];
            } else {
                options.dense = vec![DENSE_QUICK, DENSE_FULL];
            }
            capture::bench(&repo_root().join("data"), &options)?;
        }
        Command::Fuzz(args) => fuzz::run(&repo_root(), &args)?,
        Command::Publish(args) => publish::run(&repo_root(), &args)?,
        Command::BenchFrame(args) => {
            let path = bench::run(&repo_root(), &args)?;
            println!("wrote {}", path.display());
        }
    }
    Ok(())
}

fn capture(
    scale: Scale,
    fresh: bool,
    out: Option<PathBuf>,
    mesh: Option<PathBuf>,
    up: UpAxis,
    quiet: bool,
) -> anyhow::Result<()> {
    let start = Instant::now();
    let root = repo_root();
    let mut config = CaptureConfig::new(scale, &root);
    config.fresh = fresh;
    if let Some(out) = out {
        config.out_dir = out;
    }
    if let Some(path) = mesh {
        let n = config.iais.first().map_or(32, |s| s.grid.n());
        let dense = config.controls.last().map_or(DENSE_QUICK, |c| c.dense);
        config = config.with_mesh(path, up, n, dense)?;
    }
    let bars = if quiet { Bars::Hidden } else { Bars::Shown };
    let datasets = capture::ensure(&config, bars)?;
    println!("# cargo xtask capture ({scale:?}), {} threads\n", rayon::current_num_threads());
    println!("| stage | seconds | M shadow rays/s |");
    println!("|---|---|---|");
    for s in &datasets.stages {
        let rate =
            if s.rays > 0 { format!("{:.1}", s.rays as f64 / s.seconds / 1e6) } else { "".into() };
        println!("| {} | {:.2} | {rate} |", s.name, s.seconds);
    }
    println!();
    for i in &datasets.iais {
        let state = if i.cached { "cached" } else { "captured" };
        println!(
            "iai {} {}: {} ({state})",
            i.scene,
            capture::grid_label(&i.grid),
            i.path.display()
        );
    }
    for c in &datasets.controls {
        let state = if c.cached { "cached" } else { "rendered" };
        let frames: usize = c.frames.iter().map(Vec::len).sum();
        println!(
            "controls {} (D = {}, {frames} frames): {} ({state})",
            c.scene,
            c.dense,
            c.dir.display()
        );
    }
    for l in &datasets.lightings {
        println!(
            "lighting {}: {} × {} frames, {}° a frame, {} negative samples clamped; preview {}",
            l.name(),
            l.sequence.env.name(),
            l.frames(),
            l.sequence.step_deg,
            l.clamped_negative,
            l.preview.display()
        );
    }
    println!("\nindex: {}", datasets.out_dir.join("datasets.json").display());
    println!("wall time: {:.1} s", start.elapsed().as_secs_f64());
    Ok(())
}

fn paper(scale: Scale, fresh: bool, out: Option<PathBuf>, quiet: bool) -> anyhow::Result<()> {
    let root = repo_root();
    let mut config = PaperConfig::new(scale, &root);
    config.fresh = fresh;
    if let Some(out) = out {
        config = config.with_out_dir(&out);
    }
    let bars = if quiet { Bars::Hidden } else { Bars::Shown };
    let outcome = paper::run(&config, bars)?;
    println!("# cargo xtask paper ({scale:?}), {} threads\n", rayon::current_num_threads());
    println!("| stage | seconds |");
    println!("|---|---|");
    for s in &outcome.stages {
        println!("| {} | {:.1} |", s.name, s.seconds);
    }
    println!();
    println!("{}", paper::headline_table(&config, &outcome.results));
    for w in &outcome.warnings {
        println!("warning: {w}");
    }
    println!("report: {}", outcome.report.display());
    println!("wall time: {:.1} s", outcome.seconds);
    Ok(())
}

fn env_stats() -> anyhow::Result<()> {
    let dir = repo_root().join("data").join("env");
    println!(
        "| map | negative samples clamped | ∫Y dω | share above horizon | share in brightest 1 % of sphere | in brightest 0.1 % | peak Y | median Y |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for name in ["courtyard", "forest", "studio", "sunset"] {
        let map = capture::read_map(&dir.join(format!("{name}.exr")))?;
        let s = capture::map_stats(&map);
        println!(
            "| {name} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.1} | {:.4} |",
            map.clamped().negative,
            s.energy,
            s.upper_share,
            s.top1_share,
            s.top01_share,
            s.peak,
            s.median
        );
    }
    Ok(())
}
