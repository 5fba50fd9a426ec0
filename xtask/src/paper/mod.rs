//! `cargo xtask paper`: Section IV of the seed paper (Wan et al. 2011) reproduced for IsoSW and CSW, with SH as
//! the low-frequency baseline, plus the run time against error and the discretisation floor.
//!
//! [`run`] captures or reuses the datasets ([`crate::capture::ensure`]), builds or reuses the lightmap sets
//! ([`lightmaps`]), measures ([`experiments`]), draws the image figures ([`figures`]) and writes
//! `report.md`, the PNG plots, `results.csv` and `params.json` ([`write`]) into [`PaperConfig::out_dir`].
//! Every number in the report is computed in the run; the paper's own numbers appear only in a column
//! labelled "paper".
//!
//! The pieces: [`config`] (scales and parameters), [`lightmaps`] (the `.lmap` cache), [`samples`] (flat
//! measurement records, `results.csv`, curve queries), [`experiments`], [`figures`], [`write`].

pub mod config;
pub mod experiments;
pub mod figures;
pub mod lightmaps;
pub mod samples;
pub mod write;

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use iai_io::LmapReader;

pub use config::PaperConfig;
use experiments::{Controls, Sequence};
use figures::{FIGURES, FigureResult, Panels};
use lightmaps::{LmapFile, LmapKind, ensure_lmap};
use samples::Results;

use crate::capture::{self, Datasets, Progress};

/// The two sequences of Figs. 13–15.
pub const SEQUENCES: [&str; 2] = ["grace", "stpeter"];

/// The two scenes.
pub const SCENES: [&str; 2] = ["teapot", "bunny"];

/// The wall time of one stage of the run.
#[derive(Clone, Debug, PartialEq)]
pub struct StageTime {
    /// What ran.
    pub name: String,
    /// Wall seconds.
    pub seconds: f64,
}

/// What [`run`] produced.
#[derive(Clone, Debug)]
pub struct PaperOutcome {
    /// `report.md`.
    pub report: PathBuf,
    /// Every PNG plot.
    pub plots: Vec<PathBuf>,
    /// The image figures' montages.
    pub figures: Vec<PathBuf>,
    /// `results.csv`.
    pub csv: PathBuf,
    /// `params.json`.
    pub params: PathBuf,
    /// Every measurement.
    pub results: Results,
    /// The lightmap sets used.
    pub lmaps: Vec<LmapFile>,
    /// The image figures' errors.
    pub figure_results: Vec<FigureResult>,
    /// Wall time of each stage.
    pub stages: Vec<StageTime>,
    /// Wall seconds of the whole run.
    pub seconds: f64,
    /// Plot warnings (dropped points), one line per plot.
    pub warnings: Vec<String>,
}

struct Clock {
    start: Instant,
    stage: Instant,
    stages: Vec<StageTime>,
}

impl Clock {
    fn lap(&mut self, name: impl Into<String>) {
        let now = Instant::now();
        self.stages
            .push(StageTime { name: name.into(), seconds: (now - self.stage).as_secs_f64() });
        self.stage = now;
    }
}

/// Runs every experiment of `config` and writes the report. Progress bars go to stderr with
/// [`Progress::Bars`].
///
/// # Errors
/// Capture, build, read, render or write errors, each naming the file or stage.
pub fn run(config: &PaperConfig, progress: Progress) -> anyhow::Result<PaperOutcome> {
    let mut clock = Clock { start: Instant::now(), stage: Instant::now(), stages: Vec::new() };
    let mut capture_config = config.capture.clone();
    capture_config.fresh = config.fresh;
    let data = capture::ensure(&capture_config, progress)?;
    let captured = !data.stages.is_empty();
    clock.lap(if captured { "capture" } else { "capture (cached)" });

    let lmaps = build_all(config, &data, progress)?;
    let built: f64 = lmaps.iter().map(|l| l.seconds).sum();
    clock.lap(if built > 0.0 { "lightmaps" } else { "lightmaps (cached)" });

    let lightings = SEQUENCES
        .iter()
        .map(|name| data.lighting(name).with_context(|| format!("no lighting {name}")))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let sequences = lightings
        .iter()
        .map(|l| Ok(Sequence { data: l, map: l.load_map()? }))
        .collect::<anyhow::Result<Vec<_>>>()?;

    let mut panels: Vec<Panels> = FIGURES.iter().map(|&spec| Panels::new(spec)).collect();
    let mut results = Results::default();
    results.samples.extend(experiments::lighting_errors(config, &sequences)?);
    clock.lap("Fig. 13 lighting errors");

    for scene in SCENES {
        let control = data.control(scene).with_context(|| format!("no {scene} control"))?;
        let controls = sequences
            .iter()
            .map(|s| {
                let frames = PaperConfig::frames(s.data.frames(), config.frame_stride);
                Controls::load(control, s.name(), &frames)
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        for file in lmaps.iter().filter(|l| l.scene == scene) {
            let lmap = LmapReader::open(&file.path)
                .with_context(|| format!("reading {}", file.path.display()))?;
            let frames: usize = controls.iter().map(|c| c.frames.len()).sum();
            let name = format!("{scene} {}-n{}", file.kind.label(), file.n);
            let stage = progress.stage_with(&name, frames as u64, "frames", "lightmaps");
            let samples =
                experiments::image_errors(config, file, &lmap, &sequences, &controls, &stage)?;
            stage.finish();
            results.samples.extend(samples);
            clock.lap(format!("image errors {name}"));
            let method = experiments::method_of(file.kind);
            if file.n == config.n && method != crate::report::Method::Sh {
                let stage = progress.stage_with(
                    &format!("{name} point"),
                    frames as u64,
                    "frames",
                    "lightmaps",
                );
                let samples = experiments::image_errors_with(
                    config,
                    file,
                    &lmap,
                    &sequences,
                    &controls,
                    &stage,
                    experiments::ImageRun::PointSampling,
                )?;
                stage.finish();
                results.samples.extend(samples);
                clock.lap(format!("point-sampled image errors {name}"));
                for p in panels.iter_mut().filter(|p| p.spec.scene == scene) {
                    p.render(config, &data, method, &lmap)?;
                }
                clock.lap(format!("figure panels {name}"));
            }
            // Run times do not depend on the lighting (the same counts are read): timed under the first.
            results.timings.extend(experiments::time_lmap(config, file, &lmap, &sequences[0])?);
            drop(lmap);
            if !matches!(file.kind, LmapKind::Sh { .. }) {
                results.timings.push(experiments::time_brute(config, file, &sequences[0])?);
            }
            clock.lap(format!("timing {name}"));
        }
    }

    std::fs::create_dir_all(&config.out_dir)
        .with_context(|| format!("creating {}", config.out_dir.display()))?;
    let figure_dir = config.out_dir.join("figures");
    let figure_results =
        panels.into_iter().map(|p| p.finish(&figure_dir)).collect::<anyhow::Result<Vec<_>>>()?;
    clock.lap("image figures");

    let seconds = clock.start.elapsed().as_secs_f64();
    let mut outcome = PaperOutcome {
        report: config.out_dir.join("report.md"),
        plots: Vec::new(),
        figures: figure_results.iter().map(|f| f.montage.clone()).collect(),
        csv: config.out_dir.join("results.csv"),
        params: config.out_dir.join("params.json"),
        results,
        lmaps,
        figure_results,
        stages: clock.stages,
        seconds,
        warnings: Vec::new(),
    };
    write::write_all(config, &data, &mut outcome)?;
    Ok(outcome)
}

/// Every lightmap set: IsoHaar, CubeHaar and SH at N for both scenes, IsoHaar and CubeHaar at the fine N for
/// TEAPOT.
fn build_all(
    config: &PaperConfig,
    data: &Datasets,
    progress: Progress,
) -> anyhow::Result<Vec<LmapFile>> {
    let mut specs = Vec::new();
    for scene in SCENES {
        for kind in [LmapKind::IsoHaar, LmapKind::CubeHaar, LmapKind::Sh { order: config.sh_order }]
        {
            specs.push((scene, kind, config.n));
        }
    }
    let fine = capture::datasets::n64_scene();
    let fine_name = match fine {
        capture::SceneKind::Teapot { .. } => "teapot",
        _ => "bunny",
    };
    for kind in [LmapKind::IsoHaar, LmapKind::CubeHaar] {
        if data.iai(fine_name, kind.source_grid(), config.n_fine).is_some() {
            specs.push((fine_name, kind, config.n_fine));
        }
    }
    specs
        .into_iter()
        .map(|(scene, kind, n)| {
            ensure_lmap(data, &config.lmap_dir, scene, kind, n, config.fresh, progress)
        })
        .collect()
}
