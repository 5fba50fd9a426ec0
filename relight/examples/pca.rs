//! PCA eigen-image lightmaps against Haar on the isocube, on one captured `.iai`: build time and the image
//! error (eq. 16, `relight::metrics::image_error`) against brute force on the same grid (eq. 3), one frame under
//! one environment map.
//!
//! `cargo run --release -p relight --example pca -- SCENE.iai MAP.exr [K …]` (default K = 50 100 200). For each
//! K it builds `pca:K` (all K terms per frame, transport priority) and reads the error; it builds the Haar
//! lightmaps of the `.iai`'s own grid once and reads the error at M′ = K coefficients (area priority, the
//! paper's scheme). Lightmaps are f32 (`BuildOptions::default()`, lossless) and written to a temporary folder.
#![allow(clippy::print_stdout)]

use std::time::Instant;

use iai_io::{
    Basis, EnvLayout, EnvMap, IaiReader, LmapReader, Orientation, PcaGrid, PictureOptions,
    SamplePolicy,
};
use relight::{
    BruteGrid, BuildOptions, Grid, NoProgress, Priority, Relighter, Sampling, SphereGrid,
    brute_force_env_on, build_lightmaps, metrics,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let usage = "usage: pca SCENE.iai MAP.exr [K ...]";
    let iai_path = args.next().ok_or(usage)?;
    let env_path = args.next().ok_or(usage)?;
    let mut ks: Vec<u32> = args.map(|s| s.parse()).collect::<Result<_, _>>()?;
    if ks.is_empty() {
        ks = vec![50, 100, 200];
    }
    // As `relight render` reads maps: DCT ringing's few negative samples become 0.
    let options = PictureOptions { negative: SamplePolicy::Clamp, ..PictureOptions::default() };
    let picture = iai_io::read_picture(&env_path, &options)?;
    let env = EnvMap::from_image(picture.image, EnvLayout::LatLong, Orientation::IDENTITY)?;
    let iai = IaiReader::open(&iai_path)?;
    let grid = Grid::from_direction_source(&iai.header().directions).ok_or("a grid .iai")?;
    let dir = tempfile::tempdir()?;
    println!(
        "{iai_path}: {} covered pixels, {grid} (M = {}), under {env_path}",
        iai.covered_pixels(),
        grid.texel_count()
    );
    println!("| basis | build s | file MB | terms per frame | eq. 16 error |");
    println!("|---|---:|---:|---:|---:|");
    let mut brute: Option<Vec<f32>> = None;
    let mut error = |lmap: &LmapReader, terms: usize, priority: Priority| -> relight::Result<f64> {
        if brute.is_none() {
            let on = BruteGrid::like_lmap(&iai, lmap.header())?;
            brute = Some(brute_force_env_on(&iai, &env, 0.0, Sampling::Area, &on)?);
        }
        let mut r = Relighter::builder().terms(terms).select(priority).build(lmap)?;
        let prepared = r.environment(&env)?;
        let mut out = vec![0.0; r.output_len()];
        r.relight_into(&prepared, 0.0, &mut out)?;
        metrics::image_error(&out, brute.as_deref().unwrap_or_default())
    };
    for &k in &ks {
        let pca_grid = match grid {
            Grid::Isocube(_) => PcaGrid::Isocube,
            Grid::Cubemap(_) => PcaGrid::Cubemap,
            Grid::Octahedral(_) | Grid::Healpix(_) => {
                return Err("PCA on the octahedral square or HEALPix has no .lmap basis".into());
            }
        };
        let basis = Basis::Pca { grid: pca_grid, n: grid.n(), rank: k };
        let path = dir.path().join(format!("pca{k}.lmap"));
        let t = Instant::now();
        let options = BuildOptions { basis: Some(basis), ..BuildOptions::default() };
        let report = build_lightmaps(&iai, &path, &options, &mut NoProgress)?;
        let seconds = t.elapsed().as_secs_f64();
        let lmap = LmapReader::open(&path)?;
        let e = error(&lmap, k as usize, Priority::Transport)?;
        println!(
            "| pca:{k} | {seconds:.1} | {:.1} | {k} | {e:.3e} |",
            report.summary.file_bytes as f64 / 1e6
        );
    }
    let path = dir.path().join("haar.lmap");
    let t = Instant::now();
    let report = build_lightmaps(&iai, &path, &BuildOptions::default(), &mut NoProgress)?;
    let seconds = t.elapsed().as_secs_f64();
    let lmap = LmapReader::open(&path)?;
    for &k in &ks {
        let e = error(&lmap, k as usize, Priority::Area)?;
        println!(
            "| {} | {seconds:.1} | {:.1} | {k} | {e:.3e} |",
            grid.kind().basis_name(),
            report.summary.file_bytes as f64 / 1e6
        );
    }
    Ok(())
}
