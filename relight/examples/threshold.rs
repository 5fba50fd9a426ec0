//! The effect of the transport threshold (Ng et al.'s non-linear approximation of the transport) on size and
//! error: builds lightmaps of a synthetic scene at several thresholds and prints a table.
//!
//! `cargo run --release -p relight --example threshold [N]` (default N = 16 on both grids, a 64×64 RGB IAI).
//! The scene: per pixel a random normal, albedo and glossy lobe, clamped-cosine shading with hard shadows from
//! a random occluder pattern, and an opaque ground (nothing from below z = −0.3). The error is ‖Î − I‖/‖I‖ against
//! brute force (eq. 3) under an HDR sky with a sun, with all coefficients and with 200 (area priority).
#![allow(clippy::print_stdout)]

use glam::DVec3;
use iai_io::{
    Channels, Codec, EnvLayout, EnvMap, IaiHeader, IaiReader, IaiWriter, LmapReader,
    LmapWriteOptions, Orientation, QuantScale, Quantization, SampleType, Sparsity,
};
use rand::{RngExt, SeedableRng};
use relight::{
    BuildOptions, Grid, GridKind, NoProgress, Priority, Projector, Sampling, Selector, SphereGrid,
    Term, Weighting, brute_force_env, build_lightmaps,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: u32 = std::env::args().nth(1).map(|s| s.parse()).transpose()?.unwrap_or(16);
    let dir = tempfile::tempdir()?;
    let sun = DVec3::new(0.4, -0.3, 0.8).normalize();
    let sky = EnvMap::from_fn(EnvLayout::LatLong, 1024, 512, Orientation::IDENTITY, |d| {
        let d = DVec3::from_array(d);
        let s = 0.05 + (0.5 + 0.5 * d.z).powi(2);
        let sun_part = if d.angle_between(sun) < 0.02 { 2e4 } else { 0.0 };
        [(s + sun_part) as f32, (s * 0.95 + sun_part) as f32, (s * 1.1 + sun_part) as f32]
    })?;
    let mut codec_rows = Vec::new();
    println!(
        "| grid | threshold | non-zero entries kept | file MB | error, all terms | error, 200 terms |"
    );
    println!("|---|---:|---:|---:|---:|---:|");
    for kind in GridKind::ALL {
        let grid = Grid::new(kind, n)?;
        let iai_path = dir.path().join(format!("{kind}.iai"));
        write_scene(&iai_path, &grid)?;
        let iai = IaiReader::open(&iai_path)?;
        let brute: Vec<f64> =
            brute_force_env(&iai, &sky, 0.0, Sampling::Area)?.iter().map(|&v| v as f64).collect();
        for threshold in [0.0, 1e-4, 1e-3, 3e-3, 1e-2, 3e-2, 0.1] {
            let path = dir.path().join("t.lmap");
            let report = build_lightmaps(
                &iai,
                &path,
                &BuildOptions { threshold, ..BuildOptions::default() },
                &mut NoProgress,
            )?;
            let lmap = LmapReader::open(&path)?;
            let lighting =
                Projector::for_lmap(lmap.header(), &sky, Sampling::Area)?.project(0.0)?;
            let mut selector = Selector::for_lmap(Priority::Area, &lmap);
            let some = selector.select(lighting.coefficients(), 200)?;
            let kept = 1.0 - report.dropped_entries as f64 / report.nonzero_entries as f64;
            let e_all = rel_l2(&relight_naive(&lmap, &lighting.all_terms())?, &brute);
            let e_200 = rel_l2(&relight_naive(&lmap, &some)?, &brute);
            println!(
                "| {grid} | {threshold} | {:.1} % | {:.2} | {e_all:.2e} | {e_200:.2e} |",
                100.0 * kept,
                report.summary.file_bytes as f64 / 1e6
            );
        }
        let q8 = Codec::Quantized(Quantization { bits: 8, scale: QuantScale::PerBlock, seed: 1 });
        for (codec, name) in [(Codec::F32, "f32"), (Codec::F16, "f16"), (q8, "q8 per block")] {
            for weighting in [Weighting::Lighting, Weighting::Transport] {
                let path = dir.path().join("c.lmap");
                let write = LmapWriteOptions {
                    codec: codec.clone(),
                    sparsity: Sparsity::Auto,
                    zero_threshold: 0.0,
                };
                let options = BuildOptions { write, weighting, ..BuildOptions::default() };
                let report = build_lightmaps(&iai, &path, &options, &mut NoProgress)?;
                let lmap = LmapReader::open(&path)?;
                let lighting =
                    Projector::for_lmap(lmap.header(), &sky, Sampling::Area)?.project(0.0)?;
                let e = rel_l2(&relight_naive(&lmap, &lighting.all_terms())?, &brute);
                codec_rows.push(format!(
                    "| {grid} | {name} | {weighting} | {:.2} | {e:.2e} |",
                    report.summary.file_bytes as f64 / 1e6
                ));
            }
        }
    }
    println!("\n| grid | codec | weighting | file MB | error, all terms |");
    println!("|---|---|---|---:|---:|");
    for row in codec_rows {
        println!("{row}");
    }
    Ok(())
}

fn write_scene(path: &std::path::Path, grid: &Grid) -> Result<(), Box<dyn std::error::Error>> {
    let (w, h) = (64u32, 64u32);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
    let header = IaiHeader::new(w, h, Channels::Rgb, SampleType::F32, grid.direction_source());
    let pixels: Vec<(DVec3, [f64; 3], DVec3, f64, DVec3)> = (0..w * h)
        .map(|_| {
            let n = DVec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(0.2..1.0),
            )
            .normalize();
            let albedo = [
                rng.random_range(0.1..0.9),
                rng.random_range(0.1..0.9),
                rng.random_range(0.1..0.9),
            ];
            let lobe = DVec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(0.0..1.0),
            )
            .normalize();
            let occluder = DVec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(0.0..1.0),
            )
            .normalize();
            (n, albedo, lobe, rng.random_range(0.0..2.0), occluder)
        })
        .collect();
    let mut writer = IaiWriter::create(path, &header)?;
    let mut image = vec![0.0f32; (w * h * 3) as usize];
    for i in 0..grid.texel_count() {
        let d = grid.texel_center(i);
        for (p, (n, albedo, lobe, gloss, occluder)) in pixels.iter().enumerate() {
            // Shadowed inside a 25° cone around the occluder direction, and by the ground.
            let lit = d.z > -0.3 && d.angle_between(*occluder) > 25f64.to_radians();
            let spec = gloss * lobe.dot(d).max(0.0).powi(30);
            for c in 0..3 {
                let v = if lit {
                    albedo[c] / std::f64::consts::PI * n.dot(d).max(0.0) + spec
                } else {
                    0.0
                };
                image[p * 3 + c] = v as f32;
            }
        }
        writer.write_image(&image)?;
    }
    writer.finish()?;
    Ok(())
}

/// Σ weight · lightmap over `terms`, reading each lightmap whole, summed in f64 (covered pixels × 3).
fn relight_naive(
    lmap: &LmapReader,
    terms: &[Term],
) -> Result<Vec<f64>, Box<dyn std::error::Error>> {
    let p = lmap.covered_pixels();
    let c = lmap.channels();
    let mut out = vec![0.0; p * 3];
    let mut lm = vec![0.0f32; p * c];
    for t in terms {
        lmap.read_lightmap_into(t.k as usize, &mut lm)?;
        for q in 0..p {
            for ch in 0..3 {
                out[q * 3 + ch] +=
                    t.weight[ch] as f64 * lm[q * c + if c == 1 { 0 } else { ch }] as f64;
            }
        }
    }
    Ok(out)
}

fn rel_l2(a: &[f64], b: &[f64]) -> f64 {
    let num: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    let den: f64 = b.iter().map(|y| y * y).sum();
    (num / den).sqrt()
}
