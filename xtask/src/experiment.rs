//! What the experiments on the quick run's cached datasets (`cargo xtask dome`, `cargo xtask grids`) share:
//! their opening (the quick scale's capture configuration, its datasets found or captured).

use std::path::{Path, PathBuf};

use capture::{Bars, CaptureConfig, Datasets, Scale};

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
