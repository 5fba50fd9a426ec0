//! `cargo xtask paper`: Section IV of the seed paper (Wan et al. 2011) reproduced for IsoSW and CSW, with SH as
//! the low-frequency baseline, plus the run time against error and the discretisation floor.
//!
//! What this module owns: the experiments — which datasets and lightmap sets they need, what they measure, and
//! every number, plot and sentence of `target/paper/`. It uses the capture (`capture::ensure`, for the datasets)
//! and the report toolkit (`report`, for every plot, figure and table); neither knows anything of it. Its surface
//! is [`run`], [`PaperConfig`] and [`headline_table`].
//!
//! The modules, each using only those above it in this list:
//! - `config`: scales, counts, frame strides, the settings; `method`: the compared methods and the one mapping to
//!   their `.lmap` bases, grids and scheme names; `style`: each method's look on every plot.
//! - `samples`: flat measurement records (`Key` → value per count and frame), the curve queries, `results.csv`.
//! - `lightmaps`: the IsoHaar, CubeHaar and SH `.lmap` sets, built by `relight::build_lightmaps` and cached.
//! - `experiments`: the measurements (Fig. 13 lighting errors, image errors against the controls, run times);
//!   `figures`: the image figures (Figs. 1, 16–18).
//! - `outcome`: what a run produced; `tables`: the headline tables; `plots`: the PNG plots; `params`:
//!   `params.json`; `document`: `report.md`.
//!
//! [`run`] captures or reuses the datasets, builds or reuses the lightmap sets, measures, draws the figures and
//! writes `report.md`, the PNG plots, `results.csv` and `params.json` into [`PaperConfig::out_dir`]. Every number
//! in the report is computed in the run; the paper's own numbers appear only in columns labelled "paper".

mod bright;
mod config;
mod document;
mod experiments;
mod figures;
mod lightmaps;
mod method;
mod outcome;
pub(crate) mod params;
mod pareto;
mod plots;
mod samples;
mod style;
mod tables;

use std::time::Instant;

use anyhow::Context;
use capture::{Bars, Datasets, StageReport};
use relight::SphereGrid;

pub(crate) use config::PaperConfig;

/// The headline table (markdown) recomputed from the `results.csv` of a run at `scale`: what the README quotes.
///
/// # Errors
/// A malformed `results.csv`.
pub(crate) fn headline_markdown(scale: capture::Scale, csv: &str) -> anyhow::Result<String> {
    let results = samples::Results::from_csv(csv)?;
    let cfg = PaperConfig::new(scale, &crate::repo_root());
    Ok(tables::headline_table(&cfg, &results).to_string())
}
/// The best method per frame-time and byte budget (markdown) recomputed from the `results.csv` of a run at
/// `scale`: what the README quotes beside the headline.
///
/// # Errors
/// A malformed `results.csv`.
pub(crate) fn budget_markdown(scale: capture::Scale, csv: &str) -> anyhow::Result<String> {
    let results = samples::Results::from_csv(csv)?;
    let cfg = PaperConfig::new(scale, &crate::repo_root());
    Ok(pareto::budget_markdown(&cfg, &results))
}
use config::{SCENES, SEQUENCES};
use experiments::{Controls, DecodedLighting, ImageRun};
use figures::{FIGURES, Panels};
use lightmaps::{LmapFile, ensure_lmap};
use method::Method;
pub(crate) use outcome::PaperOutcome;
use samples::Results;
pub(crate) use tables::headline_table;

struct Clock {
    start: Instant,
    stage: Instant,
    stages: Vec<StageReport>,
}

impl Clock {
    fn lap(&mut self, name: impl Into<String>) {
        let now = Instant::now();
        let seconds = (now - self.stage).as_secs_f64();
        self.stages.push(StageReport { name: name.into(), seconds, rays: 0 });
        self.stage = now;
    }
}

/// Runs every experiment of `config` and writes the report. Progress bars go to stderr with [`Bars::Shown`].
///
/// # Errors
/// Capture, build, read, render or write errors, each naming the file or stage.
pub(crate) fn run(config: &PaperConfig, bars: Bars) -> anyhow::Result<PaperOutcome> {
    let mut clock = Clock { start: Instant::now(), stage: Instant::now(), stages: Vec::new() };
    let repo = config.capture.data_dir.parent().unwrap_or(&config.capture.data_dir);
    let git_revision = capture::git_revision(repo);
    let mut capture_config = config.capture.clone();
    capture_config.fresh = config.fresh;
    let data = capture::ensure(&capture_config, bars)?;
    let captured = !data.stages.is_empty();
    clock.lap(if captured { "capture" } else { "capture (cached)" });

    let lmaps = build_all(config, &data, bars)?;
    let built: f64 = lmaps.iter().map(|l| l.seconds).sum();
    clock.lap(if built > 0.0 { "lightmaps" } else { "lightmaps (cached)" });

    let lightings = SEQUENCES
        .iter()
        .map(|name| data.lighting(name).with_context(|| format!("no lighting {name}")))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let sequences = lightings
        .iter()
        .map(|l| Ok(DecodedLighting { data: l, map: l.load_map()? }))
        .collect::<anyhow::Result<Vec<_>>>()?;

    // The area light's placement sequences (the fair test of Fig. 18), measured at the main N only.
    let placement_lightings = capture::PLACEMENT_SEQUENCES
        .iter()
        .map(|(name, _)| data.lighting(name).with_context(|| format!("no lighting {name}")))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let placements = placement_lightings
        .iter()
        .map(|l| Ok(DecodedLighting { data: l, map: l.load_map()? }))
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
        let placement_controls = placements
            .iter()
            .map(|s| Controls::load(control, s.name(), &(0..s.data.frames()).collect::<Vec<_>>()))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let mut brute_sets = Vec::new();
        for file in lmaps.iter().filter(|l| l.scene == scene) {
            let lmap = lightmaps::open_verified(&file.path)?;
            let name = format!("{scene} {}-n{}", file.label, file.n());
            let mut bar = bars.stage(&name, "frames");
            let main = ImageRun::Main;
            let (samples, brute_images) = experiments::image_errors(
                config, file, &lmap, &sequences, &controls, main, &mut bar,
            )?;
            results.samples.extend(samples);
            clock.lap(format!("image errors {name}"));
            if !brute_images.is_empty() {
                let mut bar = bars.stage(&format!("{name} bright sources"), "frames");
                results.samples.extend(bright::bright_errors(
                    config,
                    file,
                    &lmap,
                    &sequences,
                    &controls,
                    &brute_images,
                    &mut bar,
                )?);
                clock.lap(format!("bright sources {name}"));
                brute_sets.push((file.method, file.n(), brute_images));
            }
            if file.n() == config.n && file.method.is_wavelet() {
                let mut bar = bars.stage(&format!("{name} point"), "frames");
                let (samples, _) = experiments::image_errors(
                    config,
                    file,
                    &lmap,
                    &sequences,
                    &controls,
                    ImageRun::PointSampling,
                    &mut bar,
                )?;
                results.samples.extend(samples);
                clock.lap(format!("point-sampled image errors {name}"));
                let mut bar = bars.stage(&format!("{name} placements"), "frames");
                let (samples, _) = experiments::image_errors(
                    config,
                    file,
                    &lmap,
                    &placements,
                    &placement_controls,
                    ImageRun::Main,
                    &mut bar,
                )?;
                results.samples.extend(samples);
                clock.lap(format!("placement image errors {name}"));
                for p in panels.iter_mut().filter(|p| p.spec.scene == scene) {
                    p.render(config, &data, file.method, &lmap)?;
                }
                clock.lap(format!("figure panels {name}"));
            }
            // Timed under each lighting: a frame's projection, selection and what the selection reads depend on
            // it, so each Pareto panel pairs its errors with its own lighting's times.
            for seq in &sequences {
                results.timings.extend(experiments::time_lmap(config, file, &lmap, seq)?);
            }
            let mut timed: Vec<usize> = (results.timings.iter())
                .filter(|t| (&t.scene, t.method, t.n) == (&file.scene, file.method, file.n()))
                .map(|t| t.count)
                .collect();
            timed.sort_unstable();
            timed.dedup();
            results.samples.extend(pareto::stored_bytes(file, &lmap, &timed));
            drop(lmap);
            if file.method.is_wavelet() {
                for seq in &sequences {
                    results.timings.push(experiments::time_brute(config, file, seq)?);
                }
                let bytes = std::fs::metadata(&file.iai)
                    .with_context(|| format!("reading {}", file.iai.display()))?
                    .len();
                results.samples.push(pareto::brute_bytes(
                    &file.scene,
                    file.method,
                    file.n(),
                    bytes,
                ));
            }
            clock.lap(format!("timing {name}"));
        }
        results.samples.extend(experiments::triangulate(scene, &brute_sets, &controls)?);
    }

    results.samples.extend(experiments::control_convergence(config, bars)?);
    clock.lap("control convergence");

    std::fs::create_dir_all(&config.out_dir)
        .with_context(|| format!("creating {}", config.out_dir.display()))?;
    let figure_dir = config.out_dir.join("figures");
    let figure_results =
        panels.into_iter().map(|p| p.finish(&figure_dir)).collect::<anyhow::Result<Vec<_>>>()?;
    clock.lap("image figures");

    let seconds = clock.start.elapsed().as_secs_f64();
    let disk_bytes = params::disk_bytes(&data, &lmaps)?;
    let mut outcome = PaperOutcome {
        report: config.out_dir.join("report.md"),
        plots: Vec::new(),
        csv: config.out_dir.join("results.csv"),
        params: config.out_dir.join("params.json"),
        results,
        lmaps,
        figure_results,
        stages: clock.stages,
        git_revision,
        seconds,
        peak_resident_bytes: params::peak_resident_bytes(),
        disk_bytes,
        warnings: Vec::new(),
    };
    write_all(config, &data, &mut outcome)?;
    Ok(outcome)
}

/// Writes every output of the run (plots, `results.csv`, `params.json`, `report.md`) and fills
/// `outcome.plots` and `outcome.warnings`.
fn write_all(
    config: &PaperConfig,
    data: &Datasets,
    outcome: &mut PaperOutcome,
) -> anyhow::Result<()> {
    let (plots, warnings) = plots::write_plots(config, &outcome.results)?;
    iai_io::write_atomic(&outcome.csv, outcome.results.to_csv().as_bytes())
        .with_context(|| format!("writing {}", outcome.csv.display()))?;
    let params = params::params_json(config, data, outcome)?;
    iai_io::write_atomic(&outcome.params, serde_json::to_string_pretty(&params)?.as_bytes())
        .with_context(|| format!("writing {}", outcome.params.display()))?;
    outcome.plots = plots;
    outcome.warnings = warnings;
    document::report_text(config, data, outcome)?.write(&outcome.report)?;
    Ok(())
}

/// Every lightmap set: IsoHaar, CubeHaar, SH, PCA (isocube, rank [`PaperConfig::pca_rank`]) and CPCA
/// ([`PaperConfig::cpca`]) at N for both
/// scenes, IsoHaar and CubeHaar at the fine N for the scene captured there (TEAPOT).
fn build_all(config: &PaperConfig, data: &Datasets, bars: Bars) -> anyhow::Result<Vec<LmapFile>> {
    let mut specs = Vec::new();
    for scene in SCENES {
        for method in Method::LIGHTMAPS {
            specs.push((scene.to_owned(), method, config.n));
        }
        specs.push((scene.to_owned(), Method::Pca, config.n));
        specs.push((scene.to_owned(), Method::Cpca, config.n));
    }
    for iai in data.iais.iter().filter(|i| i.grid.n() == config.n_fine) {
        specs.push((iai.scene.clone(), Method::wavelets_on(iai.grid.kind()), config.n_fine));
    }
    specs
        .into_iter()
        .map(|(scene, method, n)| ensure_lmap(config, data, &scene, method, n, bars))
        .collect()
}

#[cfg(test)]
mod tests;
