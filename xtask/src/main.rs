//! `cargo xtask`: the project's automation — scene capture and the paper's experiments.
//!
//! Run `cargo xtask --help` for the commands.
#![allow(clippy::print_stdout)]

use std::path::PathBuf;
use std::time::Instant;

use clap::{Parser, Subcommand, ValueEnum};
use xtask::capture::bench::{self, BenchOptions};
use xtask::capture::mesh::UpAxis;
use xtask::capture::{CaptureConfig, DENSE_FULL, DENSE_QUICK, Progress, Scale};
use xtask::paper::PaperConfig;

/// Project automation for the isocube relighting workspace.
#[derive(Parser)]
#[command(name = "cargo xtask", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// The up axis of a user mesh.
#[derive(Clone, Copy, ValueEnum)]
enum Up {
    /// +Y up (the OBJ convention of most tools).
    Y,
    /// +Z up.
    Z,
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
        /// 128² images, controls at D = 20,480 (81,920 for the N = 64 scene), T = 120 (the default).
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
        #[arg(long, value_enum, default_value_t = Up::Y, requires = "mesh")]
        up: Up,
        /// Hide the progress bars.
        #[arg(long)]
        quiet: bool,
    },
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
    Fuzz(xtask::fuzz::FuzzArgs),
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
        Command::EnvStats => env_stats()?,
        Command::BenchCapture { quick, frames, progress } => {
            let mut options = BenchOptions {
                frames,
                progress: if progress { Progress::Bars } else { Progress::Hidden },
                ..BenchOptions::default()
            };
            if quick {
                options.sizes = vec![128];
                options.dense = vec![DENSE_QUICK];
            } else {
                options.dense = vec![DENSE_QUICK, DENSE_FULL];
            }
            bench::run(&xtask::repo_root().join("data"), &options)?;
        }
        Command::Fuzz(args) => xtask::fuzz::run(&xtask::repo_root(), &args)?,
    }
    Ok(())
}

fn capture(
    scale: Scale,
    fresh: bool,
    out: Option<PathBuf>,
    mesh: Option<PathBuf>,
    up: Up,
    quiet: bool,
) -> anyhow::Result<()> {
    let start = Instant::now();
    let root = xtask::repo_root();
    let mut config = CaptureConfig::new(scale, &root);
    config.fresh = fresh;
    if let Some(out) = out {
        config.out_dir = out;
    }
    if let Some(path) = mesh {
        let up = match up {
            Up::Y => UpAxis::Y,
            Up::Z => UpAxis::Z,
        };
        let n = config.iais.first().map_or(32, |s| s.grid.n);
        let dense = config.controls.last().map_or(DENSE_QUICK, |c| c.dense);
        config = config.with_mesh(path, up, n, dense);
    }
    let progress = if quiet { Progress::Hidden } else { Progress::Bars };
    let datasets = xtask::capture::ensure(&config, progress)?;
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
        println!("iai {} {}: {} ({state})", i.scene, i.grid.label(), i.path.display());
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
    let root = xtask::repo_root();
    let mut config = PaperConfig::new(scale, &root);
    config.fresh = fresh;
    if let Some(out) = out {
        config = config.with_out_dir(&out);
    }
    let progress = if quiet { Progress::Hidden } else { Progress::Bars };
    let outcome = xtask::paper::run(&config, progress)?;
    println!("# cargo xtask paper ({scale:?}), {} threads\n", rayon::current_num_threads());
    println!("| stage | seconds |");
    println!("|---|---|");
    for s in &outcome.stages {
        println!("| {} | {:.1} |", s.name, s.seconds);
    }
    println!();
    println!("{}", xtask::paper::write::headline_table(&config, &outcome.results));
    for w in &outcome.warnings {
        println!("warning: {w}");
    }
    println!("report: {}", outcome.report.display());
    println!("wall time: {:.1} s", outcome.seconds);
    Ok(())
}

fn env_stats() -> anyhow::Result<()> {
    let dir = xtask::repo_root().join("data").join("env");
    println!(
        "| map | negative samples clamped | ∫Y dω | share above horizon | share in brightest 1 % of sphere | in brightest 0.1 % | peak Y | median Y |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for name in ["courtyard", "forest", "studio", "sunset"] {
        let map = xtask::capture::env::read_map(&dir.join(format!("{name}.exr")))?;
        let s = xtask::capture::env::map_stats(&map);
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
