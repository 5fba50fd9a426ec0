//! Clustered PCA against PCA and Haar on the isocube, on one captured `.iai`: build time, file size and the
//! image error (eq. 16, `relight::metrics::image_error`) against brute force on the same grid (eq. 3) at equal
//! terms per frame, one frame under one environment map.
//!
//! `cargo run --release -p relight --example cpca -- SCENE.iai MAP.exr C K [TERMS …]` (default TERMS = 50 100
//! 200 400). It builds `cpca:C:K` (C·K components) and `pca:C·K` once each and relights both with the first
//! TERMS components in stored order (falling σ: [`relight::LightingTransform::truncated`]'s subset, all
//! lighting coefficients exact), and the Haar lightmaps of the `.iai`'s own grid with the top TERMS
//! coefficients (area priority, the paper's scheme). Lightmaps are f32 (`BuildOptions::default()`, lossless)
//! and written to a temporary folder.
#![allow(clippy::print_stdout)]

use std::time::Instant;

use iai_io::{Basis, LmapReader};
use relight::{
    BuildOptions, NoProgress, PcaOptions, Priority, Projector, Relighter, Sampling, SphereGrid,
    build_lightmaps, metrics,
};

mod common;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let usage = "usage: cpca SCENE.iai MAP.exr C K [TERMS ...]";
    let iai_path = args.next().ok_or(usage)?;
    let env_path = args.next().ok_or(usage)?;
    let clusters: u32 = args.next().ok_or(usage)?.parse()?;
    let k: u32 = args.next().ok_or(usage)?.parse()?;
    let mut budgets: Vec<usize> = args.map(|s| s.parse()).collect::<Result<_, _>>()?;
    if budgets.is_empty() {
        budgets = vec![50, 100, 200, 400];
    }
    let total = clusters * k;
    budgets.retain(|&t| t <= total as usize);
    let inputs = common::open(&iai_path, &env_path)?;
    let (iai, env, grid) = (&inputs.iai, &inputs.env, inputs.grid);
    let mut brute = common::Brute::default();
    let mut error = |lmap: &LmapReader, terms: usize, priority: Priority| -> relight::Result<f64> {
        let mut r = Relighter::builder().terms(terms).select(priority).build(lmap)?;
        let mut out = vec![0.0; r.output_len()];
        let env_prepared = r.environment(env)?;
        if matches!(lmap.header().basis, Basis::Pca { .. }) {
            // The first `terms` components in stored order, projected alone, as the report's rank choice.
            let transform = env_prepared.projector().transform().truncated(terms)?;
            let projector = Projector::from_transform(transform, env, Sampling::Area)?;
            let lighting = projector.project(0.0)?;
            r.renderer().render_into(&lighting.all_terms()[..terms], &mut out)?;
        } else {
            r.relight_into(&env_prepared, 0.0, &mut out)?;
        }
        metrics::image_error(&out, brute.frame(&inputs, lmap)?)
    };
    let pca_grid = common::pca_grid(grid)?;
    for (name, rank, clusters) in
        [(format!("cpca:{clusters}:{k}"), k, clusters as usize), (format!("pca:{total}"), total, 1)]
    {
        let basis = Basis::Pca { grid: pca_grid, n: grid.n(), rank };
        let path = inputs.dir.path().join(format!("{clusters}x{rank}.lmap"));
        let t = Instant::now();
        let pca = PcaOptions { clusters, ..PcaOptions::default() };
        let options = BuildOptions { basis: Some(basis), pca, ..BuildOptions::default() };
        let report = build_lightmaps(iai, &path, &options, &mut NoProgress)?;
        let seconds = t.elapsed().as_secs_f64();
        if let Some(c) = &report.cpca {
            println!(
                "<!-- {name}: cluster sizes {:?}, {} reassignments, objective {:?} -->",
                c.pixels, c.iterations, c.objective
            );
        }
        let lmap = LmapReader::open(&path)?;
        for &terms in &budgets {
            let e = error(&lmap, terms, Priority::Transport)?;
            println!(
                "| {name} | {seconds:.1} | {:.1} | {terms} | {e:.3e} |",
                report.summary.file_bytes as f64 / 1e6
            );
        }
    }
    common::haar_rows(&inputs, &budgets, &mut error)
}
