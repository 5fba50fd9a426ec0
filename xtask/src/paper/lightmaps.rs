//! The lightmap sets of the experiments, built once per capture and cached under `target/paper/lmap/`.
//!
//! A set is named `<scene>-<label>-n<N>-<key>.lmap` (the label [`Method::set_label`]), the key being the first 16 hex digits of the SHA-256 of the
//! IAI's dataset folder name (itself content-addressed), the build options and the `relight` version, so a new
//! capture or a new build option makes a new file and a re-run reuses the old one unless `fresh`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use capture::{Bars, Datasets, IaiDataset, dataset_key};
use iai_io::{Basis, IaiReader, LmapReader};
use relight::{BuildOptions, Grid, SphereGrid, build_lightmaps};
use serde_json::json;

use super::config::PaperConfig;
use super::method::Method;

/// One lightmap set on disk.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct LmapFile {
    /// The scene.
    pub(crate) scene: String,
    /// The method the set serves (IsoSW, CSW, SH or PCA).
    pub(crate) method: Method,
    /// The grid of the IAI it was built from (the quadrature grid for SH).
    pub(crate) grid: Grid,
    /// The basis it was built with ([`Method::basis`]).
    pub(crate) basis: Basis,
    /// Its name in file, stage and report names ([`Method::set_label`]): `isohaar`, `pca400`, `cpca8x50`.
    pub(crate) label: String,
    /// The `.lmap` file.
    pub(crate) path: PathBuf,
    /// The `.iai` it was built from.
    pub(crate) iai: PathBuf,
    /// Whether it was reused.
    pub(crate) cached: bool,
    /// Build wall seconds (0 if cached).
    pub(crate) seconds: f64,
    /// The options it was built with (part of its cache key).
    pub(crate) options: BuildOptions,
}

impl LmapFile {
    /// The grid's N.
    pub(crate) fn n(&self) -> u32 {
        self.grid.n()
    }
}

/// The cached path of a set named `label` (its [`Method::set_label`]) built from `iai` with `options`.
fn lmap_path(dir: &Path, iai: &IaiDataset, label: &str, options: &BuildOptions) -> PathBuf {
    let folder = iai.dir.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default();
    let params = json!({
        "iai_dataset": folder,
        "options": format!("{options:?}"),
        "relight": env!("CARGO_PKG_VERSION"),
    });
    let key = dataset_key(&params);
    dir.join(format!("{}-{label}-n{}-{}.lmap", iai.scene, iai.grid.n(), &key[..16]))
}

/// Makes (or reuses) the set of `method` for `scene` from its IAI at resolution `n` (SH up to the configured
/// degree, PCA of the configured rank), in the configuration's lightmap folder (rebuilt if it says `fresh`).
///
/// # Errors
/// If the method has no lightmaps, the IAI is missing from `data`, or reading or building fails.
pub(crate) fn ensure_lmap(
    cfg: &PaperConfig,
    data: &Datasets,
    scene: &str,
    method: Method,
    n: u32,
    bars: Bars,
) -> anyhow::Result<LmapFile> {
    let (dir, fresh) = (&cfg.lmap_dir, cfg.fresh);
    let basis = method.basis(n, cfg);
    let (Some(kind), Some(basis)) = (method.grid_kind(), basis) else {
        anyhow::bail!("{} has no lightmaps", method.label());
    };
    let grid = Grid::new(kind, n)?;
    let iai =
        data.iai(scene, grid).with_context(|| format!("no {scene} IAI on the {kind} N = {n}"))?;
    let mut options = BuildOptions { basis: Some(basis), ..BuildOptions::default() };
    if method == Method::Cpca {
        options.pca.clusters = cfg.cpca.clusters as usize;
        options.pca.cluster_iterations = cfg.cpca.iterations as usize;
    }
    let label = method.set_label(basis, cfg);
    let path = lmap_path(dir, iai, &label, &options);
    let mut file = LmapFile {
        scene: scene.to_owned(),
        method,
        grid,
        basis,
        label: label.clone(),
        path: path.clone(),
        iai: iai.path.clone(),
        cached: true,
        seconds: 0.0,
        options: options.clone(),
    };
    if path.exists() && !fresh {
        return Ok(file);
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let start = Instant::now();
    // Streamed by positioned reads (verified on open): memory is the build's tiles, not the file, so the full
    // scale's 13.6 GB N = 64 captures build too; the `.lmap` is byte-identical to an in-memory read's.
    let reader = IaiReader::open_streaming(&iai.path, &iai_io::ReadOptions::default())
        .with_context(|| format!("reading {}", iai.path.display()))?;
    let mut bar = bars.stage(&format!("lmap {scene} {label}-n{n}"), "pixels");
    build_lightmaps(&reader, &path, &options, &mut bar)
        .with_context(|| format!("building {}", path.display()))?;
    file.cached = false;
    file.seconds = start.elapsed().as_secs_f64();
    Ok(file)
}

/// Opens a cached set for the experiments: memory-mapped, so a set larger than memory is read page by page, and
/// verified in full (every block's checksum and values, as [`LmapReader::open`] does, releasing the pages it
/// verified as it goes). The experiments release the map's pages between frames
/// ([`LmapReader::release_resident`]), so the run's resident set is bounded by what a frame reads, not by the set.
///
/// # Errors
/// If the file cannot be mapped or fails verification.
pub(crate) fn open_verified(path: &Path) -> anyhow::Result<LmapReader> {
    let options = iai_io::ReadOptions::default();
    // SAFETY: the cache's sets are written by `LmapWriter` (a new file renamed over the old, which leaves a live
    // map of the old one intact) and nothing modifies them in place while the run maps them.
    #[allow(unsafe_code)]
    let lmap = unsafe { LmapReader::open_mmap_with(path, &options) };
    lmap.with_context(|| format!("reading {}", path.display()))
}
