//! The lightmap sets of the experiments, built once per capture and cached under `target/paper/lmap/`.
//!
//! A set is named `<scene>-<basis>-<key>.lmap`, the key being the first 16 hex digits of the SHA-256 of the
//! IAI's dataset folder name (itself content-addressed), the build options and the `relight` version, so a new
//! capture or a new build option makes a new file and a re-run reuses the old one unless `fresh`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use iai_io::{Basis, IaiReader};
use relight::{BuildOptions, build_lightmaps};
use serde_json::json;

use crate::capture::datasets::dataset_key;
use crate::capture::progress::Stage;
use crate::capture::{Datasets, Grid, IaiDataset, Progress};

/// The lightmap bases of the experiments.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LmapKind {
    /// Haar on the isocube (IsoSW), at the IAI's N.
    IsoHaar,
    /// Haar on the cube map (CSW), at the IAI's N.
    CubeHaar,
    /// Spherical harmonics up to a degree, on the isocube IAI's quadrature.
    Sh {
        /// The highest degree.
        order: u32,
    },
}

impl LmapKind {
    /// `isohaar`, `cubehaar`, `sh19`.
    pub fn label(self) -> String {
        match self {
            LmapKind::IsoHaar => "isohaar".into(),
            LmapKind::CubeHaar => "cubehaar".into(),
            LmapKind::Sh { order } => format!("sh{order}"),
        }
    }

    /// The capture grid the set is built from.
    pub fn source_grid(self) -> Grid {
        match self {
            LmapKind::CubeHaar => Grid::Cubemap,
            LmapKind::IsoHaar | LmapKind::Sh { .. } => Grid::Isocube,
        }
    }

    fn basis(self, n: u32) -> Basis {
        match self {
            LmapKind::IsoHaar => Basis::IsoHaar { n },
            LmapKind::CubeHaar => Basis::CubeHaar { n },
            LmapKind::Sh { order } => Basis::Sh { order },
        }
    }
}

/// One lightmap set on disk.
#[derive(Clone, Debug, PartialEq)]
pub struct LmapFile {
    /// The scene.
    pub scene: String,
    /// The basis.
    pub kind: LmapKind,
    /// The capture grid's N.
    pub n: u32,
    /// The `.lmap` file.
    pub path: PathBuf,
    /// The `.iai` it was built from.
    pub iai: PathBuf,
    /// Whether it was reused.
    pub cached: bool,
    /// Build wall seconds (0 if cached).
    pub seconds: f64,
}

/// A relight [`Progress`](relight::Progress) drawing on a capture progress bar.
struct StageProgress(Stage);

impl relight::Progress for StageProgress {
    fn advance(&mut self, done: u64) {
        self.0.advance(done, done);
    }

    fn finish(&mut self) {
        self.0.finish();
    }
}

/// The cached path of a set built from `iai` with `options`.
pub fn lmap_path(dir: &Path, iai: &IaiDataset, kind: LmapKind, options: &BuildOptions) -> PathBuf {
    let folder = iai.dir.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default();
    let params = json!({
        "iai_dataset": folder,
        "options": format!("{options:?}"),
        "relight": env!("CARGO_PKG_VERSION"),
    });
    let key = dataset_key(&params);
    dir.join(format!("{}-{}-n{}-{}.lmap", iai.scene, kind.label(), iai.grid.n, &key[..16]))
}

/// Makes (or reuses) the set of `kind` for `scene` at resolution `n`.
///
/// # Errors
/// If the IAI is missing from `data`, or reading or building fails.
pub fn ensure_lmap(
    data: &Datasets,
    dir: &Path,
    scene: &str,
    kind: LmapKind,
    n: u32,
    fresh: bool,
    progress: Progress,
) -> anyhow::Result<LmapFile> {
    let iai = data
        .iai(scene, kind.source_grid(), n)
        .with_context(|| format!("no {scene} IAI on the {} N = {n}", kind.source_grid().name()))?;
    let options = BuildOptions { basis: Some(kind.basis(n)), ..BuildOptions::default() };
    let path = lmap_path(dir, iai, kind, &options);
    let mut file = LmapFile {
        scene: scene.to_owned(),
        kind,
        n,
        path: path.clone(),
        iai: iai.path.clone(),
        cached: true,
        seconds: 0.0,
    };
    if path.exists() && !fresh {
        return Ok(file);
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let start = Instant::now();
    let reader =
        IaiReader::open(&iai.path).with_context(|| format!("reading {}", iai.path.display()))?;
    let name = format!("lmap {scene} {}-n{n}", kind.label());
    let stage = progress.stage_with(&name, reader.covered_pixels() as u64, "pixels", "pixels");
    build_lightmaps(&reader, &path, &options, &mut StageProgress(stage))
        .with_context(|| format!("building {}", path.display()))?;
    file.cached = false;
    file.seconds = start.elapsed().as_secs_f64();
    Ok(file)
}
