//! Lightmap construction at the scale: a synthetic 256×256 RGB IAI on the isocube at N = 32 (M = 6144,
//! f16 samples, 2.4 GB; N = 64: M = 24,576, 9.7 GB), built into f16 lightmaps; prints the time and the process's
//! peak resident memory.
//!
//! `cargo run --release -p relight --example build_scale [SIZE] [N] [DIR] [--write-only | --mmap]` (defaults 256,
//! 32, a temporary directory; `--write-only` keeps `DIR/scale.iai` and stops, for measuring `relight build` on it;
//! `--mmap` reads it by memory map instead, for comparison).
//! The IAI is written one image at a time and read by positioned reads (`IaiReader::open_streaming`), so the
//! peak is the tile buffers (`BuildReport::tile_bytes` × `tiles_in_flight`), the writer's tables and the
//! reader's buffers, not the file; with `--mmap` the pages the build touches (all of them: verification reads
//! every image) count in the peak too.
#![allow(clippy::print_stdout)]

use std::time::Instant;

use glam::DVec3;
use iai_io::{
    Channels, Codec, IaiHeader, IaiReader, IaiWriter, LmapWriteOptions, ReadOptions, SampleType,
    Sparsity,
};
use rand::{RngExt, SeedableRng};
use relight::{BuildOptions, CountingProgress, Grid, SphereGrid, build_lightmaps};

fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            let line = s.lines().find(|l| l.starts_with("VmHWM:"))?.to_owned();
            line.split_whitespace().nth(1)?.parse::<f64>().ok()
        })
        .map_or(0.0, |kb| kb / 1024.0)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let write_only = std::env::args().any(|a| a == "--write-only");
    let mmap = std::env::args().any(|a| a == "--mmap");
    let mut args = std::env::args().skip(1).filter(|a| !a.starts_with("--"));
    let size: u32 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(256);
    let n: u32 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(32);
    let tmp = tempfile::tempdir()?;
    let dir = args.next().map(std::path::PathBuf::from).unwrap_or_else(|| tmp.path().to_path_buf());
    let grid = Grid::isocube(n)?;
    let iai_path = dir.join("scale.iai");
    let lmap_path = dir.join("scale.lmap");

    let start = Instant::now();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
    let p = (size * size) as usize;
    let normals: Vec<DVec3> = (0..p)
        .map(|_| {
            DVec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(0.3..1.0),
            )
            .normalize()
        })
        .collect();
    let albedo: Vec<[f32; 3]> = (0..p)
        .map(|_| {
            [rng.random_range(0.1..0.9), rng.random_range(0.1..0.9), rng.random_range(0.1..0.9)]
        })
        .collect();
    let header =
        IaiHeader::new(size, size, Channels::Rgb, SampleType::F16, grid.direction_source());
    let mut w = IaiWriter::create(&iai_path, &header)?;
    let mut image = vec![0.0f32; p * 3];
    for i in 0..grid.texel_count() {
        let d = grid.texel_center(i);
        for (q, (nrm, a)) in normals.iter().zip(&albedo).enumerate() {
            // Diffuse, an opaque ground below z = −0.2, and a shadow band from a wall in the −x half-space.
            let lit = d.z > -0.2 && !(d.x < -0.3 && q % 7 < 3);
            let cos = if lit { nrm.dot(d).max(0.0) as f32 } else { 0.0 };
            for c in 0..3 {
                image[q * 3 + c] = a[c] * cos * std::f32::consts::FRAC_1_PI;
            }
        }
        w.write_image(&image)?;
    }
    w.finish()?;
    let written = start.elapsed();
    drop((normals, albedo, image));
    println!(
        "wrote {} ({:.2} GB) in {:.1} s",
        iai_path.display(),
        std::fs::metadata(&iai_path)?.len() as f64 / 1e9,
        written.as_secs_f64()
    );

    if write_only {
        return Ok(());
    }
    let iai = if mmap {
        // SAFETY: nothing modifies the file while it is mapped.
        unsafe { IaiReader::open_mmap(&iai_path)? }
    } else {
        IaiReader::open_streaming(&iai_path, &ReadOptions::structure_only())?
    };
    let rss_loaded = peak_rss_mb();
    let options = BuildOptions {
        write: LmapWriteOptions {
            codec: Codec::F16,
            sparsity: Sparsity::Auto,
            zero_threshold: 0.0,
        },
        ..BuildOptions::default()
    };
    let start = Instant::now();
    let mut progress = CountingProgress::default();
    let report = build_lightmaps(&iai, &lmap_path, &options, &mut progress)?;
    let built = start.elapsed();
    println!(
        "built {} ({:.2} GB, {} zero lightmaps) in {:.1} s on {} threads: tile {:.1} MB × {} in flight",
        lmap_path.display(),
        report.summary.file_bytes as f64 / 1e9,
        report.summary.zero_lightmaps,
        built.as_secs_f64(),
        rayon::current_num_threads(),
        report.tile_bytes as f64 / 1e6,
        report.tiles_in_flight
    );
    println!(
        "peak RSS {:.0} MB (after opening the IAI: {rss_loaded:.0} MB); {:.0} covered pixels/s",
        peak_rss_mb(),
        p as f64 / built.as_secs_f64()
    );
    Ok(())
}
