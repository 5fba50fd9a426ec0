//! `relight info`: what an `.iai` or `.lmap` file holds.

use std::fmt::Write as _;
use std::io::Read as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::Args;
use iai_io::{Basis, BlockEncoding, DirectionSource, IAI_MAGIC, LMAP_MAGIC, Metadata};
use relight::{Grid, ResampleOptions, Resampling};

use super::common::{open_iai, open_lmap};

/// Show what an `.iai` (illumination adjustable image) or `.lmap` (lightmap set) file holds.
///
/// Reads the headers and tables only, unless --verify is given.
#[derive(Debug, Args)]
pub(crate) struct InfoArgs {
    /// The file.
    file: PathBuf,
    /// Also verify every checksum (reads the whole file).
    #[arg(long)]
    verify: bool,
}

pub(crate) fn run(a: &InfoArgs) -> anyhow::Result<()> {
    print!("{}", describe(&a.file, a.verify)?);
    Ok(())
}

/// The report `relight info` prints.
pub(crate) fn describe(path: &Path, verify: bool) -> anyhow::Result<String> {
    let mut magic = [0u8; 8];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut magic))
        .with_context(|| format!("reading {}", path.display()))?;
    let size =
        std::fs::metadata(path).with_context(|| format!("reading {}", path.display()))?.len();
    if magic == IAI_MAGIC {
        describe_iai(path, size, verify)
    } else if magic == LMAP_MAGIC {
        describe_lmap(path, size, verify)
    } else {
        bail!("{}: neither an .iai nor an .lmap file (magic bytes {magic:02x?})", path.display())
    }
}

fn describe_iai(path: &Path, size: u64, verify: bool) -> anyhow::Result<String> {
    let iai = open_iai(path, iai_io::ReadOptions::DEFAULT_BUFFER_BYTES)?;
    if verify {
        iai.verify().with_context(|| format!("verifying {}", path.display()))?;
    }
    let h = iai.header();
    let mut s = String::new();
    let _ =
        writeln!(s, "{}: illumination adjustable image (.iai), {}", path.display(), bytes(size));
    let _ = writeln!(
        s,
        "image:       {} x {} pixels, {}, {} samples",
        h.width,
        h.height,
        channels(h.channels.count()),
        match h.sample_type {
            iai_io::SampleType::F32 => "f32",
            iai_io::SampleType::F16 => "f16",
        }
    );
    let _ = writeln!(s, "covered:     {}", covered(h.covered_pixels(), h.width, h.height));
    match &h.directions {
        DirectionSource::Isocube { n } => {
            let _ = writeln!(s, "directions:  isocube grid, N = {n} (M = {})", 6 * n * n);
        }
        DirectionSource::Cubemap { n } => {
            let _ = writeln!(s, "directions:  cube-map grid, N = {n} (M = {})", 6 * n * n);
        }
        DirectionSource::Explicit(d) => {
            let upper = d.iter().filter(|v| v[2] > 0.0).count();
            let _ = writeln!(
                s,
                "directions:  explicit list of {} ({} above the horizon z > 0, {} at or below)",
                d.len(),
                upper,
                d.len() - upper
            );
            // What `relight build` does with them by default.
            let grid = Grid::isocube(32)?;
            let r = *Resampling::for_iai(&iai, &grid, &ResampleOptions::default())
                .with_context(|| format!("resampling {}", path.display()))?
                .report();
            let _ = writeln!(
                s,
                "resampling:  onto the isocube N = 32 (relight build's default): {} of {} texels left dark \
                 (farther than {:.1}° from every capture), {} captures unused, median capture spacing {:.1}°, \
                 farthest lit texel {:.1}° from its capture",
                r.dark_texels,
                r.texels,
                r.max_angle.to_degrees(),
                r.unused_captures,
                r.median_spacing.to_degrees(),
                r.largest_distance.to_degrees()
            );
        }
    }
    if verify {
        let _ = writeln!(s, "checksums:   all {} reference images verified", iai.direction_count());
    }
    write_metadata(&mut s, &h.metadata);
    Ok(s)
}

/// A lightmap basis in words (`info`, and the panels of `view`).
pub(crate) fn describe_basis(basis: Basis) -> String {
    match basis {
        Basis::IsoHaar { n } => format!("Haar wavelets on the isocube, N = {n}"),
        Basis::CubeHaar { n } => format!("Haar wavelets on the cube map, N = {n}"),
        Basis::HealpixHaar { nside } => format!(
            "Haar wavelets on the HEALPix base pixels, Nside = {nside} (M = {})",
            12 * nside as u64 * nside as u64
        ),
        Basis::OctaHaar { n } => {
            format!("Haar wavelets on the octahedral square, N = {n} (M = {})", n as u64 * n as u64)
        }
        Basis::Sh { order } => format!("real spherical harmonics up to degree {order}"),
        Basis::Pca { grid, n, rank } => format!(
            "principal components (eigen-images) on the {} grid, N = {n}: {rank} of {}",
            match grid {
                iai_io::PcaGrid::Isocube => "isocube",
                iai_io::PcaGrid::Cubemap => "cube-map",
            },
            6 * n as u64 * n as u64
        ),
    }
}

fn describe_lmap(path: &Path, size: u64, verify: bool) -> anyhow::Result<String> {
    let lmap = open_lmap(path)?;
    if verify {
        lmap.verify().with_context(|| format!("verifying {}", path.display()))?;
    }
    let h = lmap.header();
    let m = lmap.lightmap_count();
    let mut s = String::new();
    let _ = writeln!(s, "{}: lightmap set (.lmap), {}", path.display(), bytes(size));
    let basis = describe_basis(h.basis);
    let _ = writeln!(s, "basis:       {basis} (M = {m} lightmaps)");
    if let Basis::Pca { .. } = h.basis {
        // ‖λ_k‖ = σ_k: the records' per-channel norms.
        let sigma: Vec<f64> = lmap
            .coefficients()
            .iter()
            .map(|r| r.l2.iter().map(|&x| x as f64 * x as f64).sum::<f64>().sqrt())
            .collect();
        let _ = writeln!(
            s,
            "components:  singular values σ_0 = {:.4e}, σ_{} = {:.4e}; light vectors {}",
            sigma.first().copied().unwrap_or(0.0),
            m.saturating_sub(1),
            sigma.last().copied().unwrap_or(0.0),
            bytes(4 * h.light_vectors.len() as u64)
        );
        if let Some(c) = h.metadata.get(relight::CLUSTERS_KEY) {
            let _ = writeln!(
                s,
                "clusters:    {c} (clustered PCA: each component is one cluster's, zero elsewhere)"
            );
        }
    }
    let _ = writeln!(
        s,
        "image:       {} x {} pixels, {}",
        h.width,
        h.height,
        channels(h.channels.count())
    );
    let p = h.covered_pixels();
    let _ = writeln!(s, "covered:     {}", covered(p, h.width, h.height));
    let _ = writeln!(
        s,
        "blocks:      {} of {} pixels ({} sparse indices)",
        lmap.block_count(),
        h.block_pixels,
        if h.block_pixels <= 256 { "u8" } else { "u16" }
    );
    let records = lmap.coefficients();
    let zero = records.iter().filter(|r| r.is_zero()).count();
    let nnz: u64 = records.iter().map(|r| r.nnz).sum();
    let stored: u64 = records.iter().map(|r| r.stored_bytes).sum();
    let _ = writeln!(
        s,
        "lightmaps:   {} stored, {zero} all zero (not stored); {:.2} % of lightmap pixels non-zero",
        m - zero,
        100.0 * nnz as f64 / (m as f64 * p as f64)
    );
    let mut by = [0u64; 7];
    for e in lmap.entries() {
        by[e.encoding() as usize] += 1;
    }
    let names = [
        "zero",
        "dense f32",
        "dense f16",
        "sparse f32",
        "sparse f16",
        "quantized 8-bit",
        "colour-frame fixed point",
    ];
    let list: Vec<String> = BlockEncoding::ALL
        .iter()
        .filter(|e| by[**e as usize] > 0)
        .map(|e| format!("{} {}", by[*e as usize], names[*e as usize]))
        .collect();
    let _ = writeln!(s, "encodings:   {} blocks: {}", lmap.entries().len(), list.join(", "));
    let _ = writeln!(s, "payload:     {}", bytes(stored));
    let max_err = records.iter().map(|r| r.max_abs_error).fold(0f32, f32::max);
    let max_l2 = records.iter().map(|r| r.l2_error).fold(0f32, f32::max);
    let max_abs = records.iter().map(|r| r.max_abs).fold(0f32, f32::max);
    if max_err > 0.0 {
        let _ = writeln!(
            s,
            "storage error: largest |stored − exact| {max_err:.3e} (largest value {max_abs:.3e}), \
             largest per-lightmap L2 error {max_l2:.3e}"
        );
    } else {
        let _ = writeln!(s, "storage error: none (lossless)");
    }
    let meta = &h.metadata;
    if let (Some(dark), Some(captures)) =
        (meta.get("resample_dark_texels"), meta.get("resample_captures"))
    {
        let _ = writeln!(
            s,
            "resampling:  {captures} captured directions {}; {dark} texels left dark (farther than {}° from \
             every capture)",
            meta.get("resample").map(String::as_str).unwrap_or("resampled"),
            meta.get(relight::RESAMPLE_MAX_ANGLE_KEY).map(String::as_str).unwrap_or("?")
        );
    }
    if verify {
        let _ = writeln!(s, "checksums:   all {} blocks verified", lmap.entries().len());
    }
    write_metadata(&mut s, &h.metadata);
    Ok(s)
}

fn write_metadata(s: &mut String, metadata: &Metadata) {
    if metadata.is_empty() {
        let _ = writeln!(s, "metadata:    none");
        return;
    }
    for (i, (k, v)) in metadata.iter().enumerate() {
        let _ = writeln!(s, "{}{k} = {v}", if i == 0 { "metadata:    " } else { "             " });
    }
}

fn channels(c: usize) -> &'static str {
    if c == 3 { "RGB" } else { "grey" }
}

fn covered(p: usize, w: u32, h: u32) -> String {
    let all = w as usize * h as usize;
    if p == all {
        format!("all {all} pixels")
    } else {
        format!("{p} of {all} pixels ({} background)", all - p)
    }
}

fn bytes(n: u64) -> String {
    let (v, unit) = match n {
        0..1_000 => return format!("{n} bytes"),
        1_000..1_000_000 => (n as f64 / 1e3, "kB"),
        1_000_000..1_000_000_000 => (n as f64 / 1e6, "MB"),
        _ => (n as f64 / 1e9, "GB"),
    };
    format!("{v:.1} {unit} ({n} bytes)")
}
