//! What the `pca` and `cpca` examples share: opening the scene and the map as `relight render` reads them, the
//! table's head, brute force on a lightmap's grid (computed once), the PCA grid of the scene's grid and the Haar
//! rows.

use std::time::Instant;

use iai_io::{
    EnvLayout, EnvMap, IaiReader, LmapReader, Orientation, PcaGrid, PictureOptions, SamplePolicy,
};
use relight::{
    BruteGrid, BuildOptions, Grid, NoProgress, Priority, Sampling, SphereGrid, brute_force_env_on,
    build_lightmaps,
};

/// An example's inputs: the `.iai`, the environment map, the `.iai`'s grid and a temporary folder for the
/// lightmaps.
pub(crate) struct Inputs {
    pub(crate) iai: IaiReader,
    pub(crate) env: EnvMap,
    pub(crate) grid: Grid,
    pub(crate) dir: tempfile::TempDir,
}

/// Opens `iai_path` and `env_path` (a lat-long map, negative samples clamped as `relight render` reads maps:
/// DCT ringing's few negative samples become 0) and prints the scene line and the table's head.
pub(crate) fn open(iai_path: &str, env_path: &str) -> Result<Inputs, Box<dyn std::error::Error>> {
    let options = PictureOptions { negative: SamplePolicy::Clamp, ..PictureOptions::default() };
    let picture = iai_io::read_picture(env_path, &options)?;
    let env = EnvMap::from_image(picture.image, EnvLayout::LatLong, Orientation::IDENTITY)?;
    let iai = IaiReader::open(iai_path)?;
    let grid = Grid::from_direction_source(&iai.header().directions).ok_or("a grid .iai")?;
    let dir = tempfile::tempdir()?;
    println!(
        "{iai_path}: {} covered pixels, {grid} (M = {}), under {env_path}",
        iai.covered_pixels(),
        grid.texel_count()
    );
    println!("| basis | build s | file MB | terms per frame | eq. 16 error |");
    println!("|---|---:|---:|---:|---:|");
    Ok(Inputs { iai, env, grid, dir })
}

/// Brute force (eq. 3, `Sampling::Area`) of the scene under the map, not turned, on the grid of the first
/// lightmap asked for, computed on first use.
#[derive(Default)]
pub(crate) struct Brute(Option<Vec<f32>>);

impl Brute {
    /// The brute-force frame on `lmap`'s grid (the first call's).
    pub(crate) fn frame(&mut self, inputs: &Inputs, lmap: &LmapReader) -> relight::Result<&[f32]> {
        if self.0.is_none() {
            let on = BruteGrid::like_lmap(&inputs.iai, lmap.header())?;
            self.0 = Some(brute_force_env_on(&inputs.iai, &inputs.env, 0.0, Sampling::Area, &on)?);
        }
        Ok(self.0.as_deref().unwrap_or_default())
    }
}

/// The `.lmap` PCA grid of `grid`: PCA lightmaps are stored on the isocube or the cube map only.
pub(crate) fn pca_grid(grid: Grid) -> Result<PcaGrid, Box<dyn std::error::Error>> {
    match grid {
        Grid::Isocube(_) => Ok(PcaGrid::Isocube),
        Grid::Cubemap(_) => Ok(PcaGrid::Cubemap),
        Grid::Octahedral(_) | Grid::Healpix(_) => {
            Err("PCA on the octahedral square or HEALPix has no .lmap basis".into())
        }
    }
}

/// Builds the Haar lightmaps of the `.iai`'s own grid once and prints a row per budget M′ of `budgets`, the
/// error read by `error` with area priority (the paper's scheme).
pub(crate) fn haar_rows(
    inputs: &Inputs,
    budgets: &[usize],
    error: &mut dyn FnMut(&LmapReader, usize, Priority) -> relight::Result<f64>,
) -> Result<(), Box<dyn std::error::Error>> {
    let path = inputs.dir.path().join("haar.lmap");
    let t = Instant::now();
    let report = build_lightmaps(&inputs.iai, &path, &BuildOptions::default(), &mut NoProgress)?;
    let seconds = t.elapsed().as_secs_f64();
    let lmap = LmapReader::open(&path)?;
    for &terms in budgets {
        let e = error(&lmap, terms, Priority::Area)?;
        println!(
            "| {} | {seconds:.1} | {:.1} | {terms} | {e:.3e} |",
            inputs.grid.kind().basis_name(),
            report.summary.file_bytes as f64 / 1e6
        );
    }
    Ok(())
}
