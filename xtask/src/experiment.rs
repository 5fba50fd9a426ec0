//! What the experiments on the quick run's cached datasets (`cargo xtask dome`, `cargo xtask grids`) share:
//! their command-line arguments and their opening (the quick scale's capture configuration, its datasets found or
//! captured).

use std::path::{Path, PathBuf};

use capture::{Bars, CaptureConfig, Datasets, Scale};

/// The command-line arguments of an experiment on the quick run's cached datasets.
#[derive(clap::Args)]
pub(crate) struct ExperimentArgs {
    /// The quick run's dataset folder (default: `<repo>/target/paper/data`; missing datasets are captured).
    #[arg(long)]
    pub(crate) data: Option<PathBuf>,
    /// Output directory (default: `<repo>/target/` and the command's name: `target/dome`, `target/grids`).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Hide the progress bars.
    #[arg(long)]
    pub(crate) quiet: bool,
}

impl ExperimentArgs {
    /// The output directory: `--out`, or `<repo_root>/target/<command>`.
    pub(crate) fn out_dir(&self, repo_root: &Path, command: &str) -> PathBuf {
        self.out.clone().unwrap_or_else(|| repo_root.join("target").join(command))
    }
}

/// The quick run's datasets as an experiment opens them.
pub(crate) struct QuickData {
    /// The quick scale's capture configuration (its `out_dir` the `--data` folder, its IAIs those kept).
    pub(crate) config: CaptureConfig,
    /// The datasets of `config`, found in the cache or captured.
    pub(crate) datasets: Datasets,
    /// The progress bars: hidden with `--quiet`.
    pub(crate) bars: Bars,
}

/// Opens the quick run's datasets in `data` (default: `<repo_root>/target/paper/data`), capturing any that are
/// missing; `keep` narrows the configuration first (e.g. to the IAIs the experiment reads).
pub(crate) fn open_quick(
    repo_root: &Path,
    data: Option<PathBuf>,
    quiet: bool,
    keep: impl FnOnce(&mut CaptureConfig),
) -> anyhow::Result<QuickData> {
    let bars = if quiet { Bars::Hidden } else { Bars::Shown };
    let mut config = CaptureConfig::new(Scale::Quick, repo_root);
    if let Some(d) = data {
        config.out_dir = d;
    }
    keep(&mut config);
    let datasets = capture::ensure(&config, bars)?;
    Ok(QuickData { config, datasets, bars })
}
