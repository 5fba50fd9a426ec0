//! What a `cargo xtask paper` run produced: the files, the measurements, the lightmap sets, the stage times.

use std::path::PathBuf;

use capture::StageReport;

use super::figures::FigureResult;
use super::lightmaps::LmapFile;
use super::samples::Results;

/// What a run of the experiments produced.
#[derive(Clone, Debug)]
pub(crate) struct PaperOutcome {
    /// `report.md`.
    pub(crate) report: PathBuf,
    /// Every PNG plot.
    pub(crate) plots: Vec<PathBuf>,
    /// `results.csv`.
    pub(crate) csv: PathBuf,
    /// `params.json`.
    pub(crate) params: PathBuf,
    /// Every measurement.
    pub(crate) results: Results,
    /// The lightmap sets used.
    pub(crate) lmaps: Vec<LmapFile>,
    /// The image figures: their montages and errors.
    pub(crate) figure_results: Vec<FigureResult>,
    /// Wall time of each stage (no shadow rays: `rays` is 0).
    pub(crate) stages: Vec<StageReport>,
    /// The git revision the run was started at (`-dirty` with uncommitted changes), read when it started: the
    /// code that produced its numbers, even if the checkout moves while it runs.
    pub(crate) git_revision: String,
    /// Wall seconds of the whole run.
    pub(crate) seconds: f64,
    /// The process's peak resident set at the end of the experiments ([`super::params::peak_resident_bytes`]).
    pub(crate) peak_resident_bytes: Option<u64>,
    /// The bytes on disk of the datasets and lightmap sets the run used.
    pub(crate) disk_bytes: u64,
    /// Plot warnings (dropped points), one line per plot.
    pub(crate) warnings: Vec<String>,
}
