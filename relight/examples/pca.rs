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

use iai_io::{Basis, LmapReader};
use relight::{
    BuildOptions, NoProgress, Priority, Relighter, SphereGrid, build_lightmaps, metrics,
};

mod common;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let usage = "usage: pca SCENE.iai MAP.exr [K ...]";
    let iai_path = args.next().ok_or(usage)?;
    let env_path = args.next().ok_or(usage)?;
    let mut ks: Vec<u32> = args.map(|s| s.parse()).collect::<Result<_, _>>()?;
    if ks.is_empty() {
        ks = vec![50, 100, 200];
    }
    let inputs = common::open(&iai_path, &env_path)?;
    let (iai, grid) = (&inputs.iai, inputs.grid);
    let mut brute = common::Brute::default();
    let mut error = |lmap: &LmapReader, terms: usize, priority: Priority| -> relight::Result<f64> {
        let mut r = Relighter::builder().terms(terms).select(priority).build(lmap)?;
        let prepared = r.environment(&inputs.env)?;
        let mut out = vec![0.0; r.output_len()];
        r.relight_into(&prepared, 0.0, &mut out)?;
        metrics::image_error(&out, brute.frame(&inputs, lmap)?)
    };
    for &k in &ks {
        let basis = Basis::Pca { grid: common::pca_grid(grid)?, n: grid.n(), rank: k };
        let path = inputs.dir.path().join(format!("pca{k}.lmap"));
        let t = Instant::now();
        let options = BuildOptions { basis: Some(basis), ..BuildOptions::default() };
        let report = build_lightmaps(iai, &path, &options, &mut NoProgress)?;
        let seconds = t.elapsed().as_secs_f64();
        let lmap = LmapReader::open(&path)?;
        let e = error(&lmap, k as usize, Priority::Transport)?;
        println!(
            "| pca:{k} | {seconds:.1} | {:.1} | {k} | {e:.3e} |",
            report.summary.file_bytes as f64 / 1e6
        );
    }
    let budgets: Vec<usize> = ks.iter().map(|&k| k as usize).collect();
    common::haar_rows(&inputs, &budgets, &mut error)
}
