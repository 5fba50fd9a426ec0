//! `relight build`: an `.iai` → an `.lmap` (Haar wavelets on the isocube or the cube map, or SH).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::{Args, ValueEnum};
use iai_io::{Codec, LmapWriteOptions, QuantScale, Quantization, Sparsity};
use relight::{BuildOptions, DEFAULT_BLOCK_PIXELS, Grid, PcaOptions, Shard, Weighting};

use super::common::{GridArgs, Progress, ReadArgs, check_folder, open_iai, open_lmap};

/// Build the lightmaps of an `.iai` once; `relight render` and `relight sequence` then relight from them.
///
/// Each covered pixel's transport over the M light directions is transformed (Haar on each of the six faces of
/// the grid, or projected on SH) and coefficient k goes into lightmap k; or the whole transport is factored into
/// its K principal components (pca:K: lightmap k is the eigen-image σ_k·u_k, and its light vector v_k is stored
/// beside it), or per cluster of pixels (cpca:C:K: C·K eigen-images, each zero outside its cluster, in order of
/// falling σ). An `.iai` already on the basis's grid is
/// used as is; one with explicit directions (a light stage, an RTI dome) or on another grid is resampled onto the
/// grid by nearest direction (or by --reconstruct rbf, hsh:ORDER or ptm, interpolating each pixel's reflectance
/// between the captures), leaving dark the texels farther than --max-angle-deg from every capture.
#[derive(Debug, Args)]
pub(crate) struct BuildArgs {
    /// The illumination adjustable image.
    iai: PathBuf,
    /// The `.lmap` to write (replaced atomically when complete).
    #[arg(short, long, value_name = "SCENE.lmap")]
    output: PathBuf,
    #[command(flatten)]
    grid: GridArgs,
    /// Drop the transport coefficients c_k of a pixel and channel with |c_k| < T·‖c‖₂ (Ng et al.'s non-linear
    /// approximation: smaller, faster, less exact lightmaps). 0 keeps everything.
    #[arg(long, default_value_t = 0.0, value_name = "T")]
    threshold: f64,
    /// Storage of the lightmap values: f32 (lossless), f16 (half the size; relative error ≤ 2⁻¹¹ per value),
    /// q8 (dithered 8-bit integers × a per-block step, stored sparse: the smallest and fastest) or frame (RGB:
    /// fixed point along each pixel's colour frame at one step per lightmap, each lightmap's L2 error ≤ √1.5 ×
    /// its f16 rounding error; about a third of the bytes f32 reads per frame; the build computes every tile
    /// twice).
    #[arg(long, value_enum, default_value_t = Precision::F16)]
    precision: Precision,
    /// Where the texel solid angles ΔΩ go: into the lighting (Ng et al.'s practice) or into the transport.
    #[arg(long, value_enum, default_value_t = WeightingArg::Lighting)]
    weighting: WeightingArg,
    /// Covered pixels per block, 1..=65536 (≤ 256 gives one-byte sparse indices).
    #[arg(long, default_value_t = DEFAULT_BLOCK_PIXELS, value_name = "PIXELS")]
    block_pixels: u32,
    /// Power iterations q of PCA's randomized range finder (q + 2 passes over the .iai; more is more exact for
    /// a slowly decaying spectrum). Unused when K + 10 ≥ M, where the exact eigendecomposition is used.
    #[arg(long, default_value_t = PcaOptions::default().power_iterations, value_name = "Q")]
    pca_power_iterations: usize,
    /// Do not verify the .iai's reference images (checksums and finite samples) before reading them. They are
    /// verified by default, one extra pass over the file, so that a damaged capture is an error, not an output.
    #[arg(long)]
    no_verify: bool,
    /// Build only shard I of K (0 ≤ I < K): the lightmaps of one range of pixel blocks, stored losslessly (f32;
    /// --precision applies at `relight merge`), for `relight merge` to assemble into the file one build writes.
    #[arg(long, value_parser = parse_shard, value_name = "I/K")]
    shard: Option<Shard>,
    #[command(flatten)]
    read: ReadArgs,
}

/// Merge the K shards of a build (`relight build --shard I/K`, one per I, any order) into one `.lmap`: the file
/// `relight build` writes without --shard and with the same --precision, byte for byte.
///
/// Run the shards anywhere the .iai is (each reads only its blocks' pixels): e.g. `parallel relight build
/// scene.iai --shard {}/4 -o part{}.lmap -q ::: 0 1 2 3`, or a Slurm job array whose task I runs `relight build
/// scene.iai --shard $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT -o part$SLURM_ARRAY_TASK_ID.lmap -q`; then
/// `relight merge part*.lmap -o scene.lmap`.
#[derive(Debug, Args)]
pub(crate) struct MergeArgs {
    /// The shards, in any order.
    #[arg(required = true, value_name = "PART.lmap")]
    parts: Vec<PathBuf>,
    /// The `.lmap` to write (replaced atomically when complete).
    #[arg(short, long, value_name = "SCENE.lmap")]
    output: PathBuf,
    /// Storage of the lightmap values, as `relight build --precision`.
    #[arg(long, value_enum, default_value_t = Precision::F16)]
    precision: Precision,
}

/// The `--precision` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum Precision {
    F32,
    F16,
    Q8,
    Frame,
}

/// The `--weighting` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum WeightingArg {
    Lighting,
    Transport,
}

pub(crate) fn run(a: &BuildArgs, progress: Progress) -> anyhow::Result<()> {
    check_folder(&a.output)?;
    let iai = open_iai(&a.iai, a.read.read_buffer)?;
    if a.no_verify {
        iai.assume_verified();
    }
    let own = Grid::from_direction_source(&iai.header().directions);
    let (basis, quadrature, resample) = a.grid.build_options(own)?;
    let options = BuildOptions {
        basis,
        weighting: match a.weighting {
            WeightingArg::Lighting => Weighting::Lighting,
            WeightingArg::Transport => Weighting::Transport,
        },
        quadrature,
        threshold: a.threshold,
        write: write_options(a.precision),
        colour_frame: (a.precision == Precision::Frame).then_some(relight::FRAME_GAMMA),
        block_pixels: a.block_pixels,
        resample,
        pca: PcaOptions {
            power_iterations: a.pca_power_iterations,
            clusters: a.grid.clusters(),
            ..PcaOptions::default()
        },
    };
    let start = Instant::now();
    let mut bar = Bar(progress.bar(iai.covered_pixels() as u64, "building"));
    bar.0.set_message("pixels");
    let report = match a.shard {
        None => relight::build_lightmaps(&iai, &a.output, &options, &mut bar),
        Some(shard) => relight::build_shard(&iai, &a.output, &options, shard, &mut bar),
    }
    .with_context(|| format!("building {} from {}", a.output.display(), a.iai.display()))?;
    bar.0.finish_and_clear();
    let s = &report.summary;
    eprintln!(
        "{}: {} lightmaps ({:?}) over {} covered pixels in {:.1} s, {:.1} MB",
        a.output.display(),
        report.lightmaps,
        report.basis,
        report.covered_pixels,
        start.elapsed().as_secs_f64(),
        s.file_bytes as f64 / 1e6
    );
    eprintln!(
        "  {} all-zero lightmaps (not stored); threshold dropped {} of {} entries ({:.2} %); largest storage \
         error {:.3e}",
        s.zero_lightmaps,
        report.dropped_entries,
        report.entries,
        100.0 * report.dropped_entries as f64 / report.entries.max(1) as f64,
        s.max_abs_error
    );
    if let Some(shard) = a.shard {
        let blocks = shard.blocks(report.blocks);
        eprintln!(
            "  shard {shard}: blocks {}..{} of {}, stored as f32 for `relight merge`",
            blocks.start, blocks.end, report.blocks
        );
    }
    if let Some(p) = &report.pca {
        let kept: f64 = p.singular_values.iter().map(|s| s * s).sum();
        eprintln!(
            "  PCA ({}, {} passes over the .iai and one for the lightmaps): σ_0 = {:.4e}, σ_{} = {:.4e}; the \
             components hold {:.4} % of the transport's energy ‖T‖²",
            if p.exact { "exact eigendecomposition of TᵀT" } else { "randomized range finder" },
            p.passes,
            p.singular_values.first().copied().unwrap_or(0.0),
            p.singular_values.len().saturating_sub(1),
            p.singular_values.last().copied().unwrap_or(0.0),
            100.0 * kept / p.energy.max(f64::MIN_POSITIVE)
        );
    }
    if let Some(c) = &report.cpca {
        eprintln!(
            "  clustered PCA: {} clusters of {:?} pixels after {} reassignments; residual energy {:.4e} after the \
             first fit, {:.4e} at the end",
            c.pixels.len(),
            c.pixels,
            c.iterations,
            c.objective.first().copied().unwrap_or(0.0),
            c.objective.last().copied().unwrap_or(0.0)
        );
    }
    if let Some(r) = &report.resample {
        eprintln!(
            "  resampled {} captures onto {} texels: {} texels dark (farther than {:.1}° from every capture), \
             {} captures unused, median capture spacing {:.1}°",
            r.captures,
            r.texels,
            r.dark_texels,
            r.max_angle.to_degrees(),
            r.unused_captures,
            r.median_spacing.to_degrees()
        );
        if r.reconstruct != relight::Reconstruction::Nearest {
            eprintln!(
                "  reconstructed each pixel's reflectance at the texel centres by {} (dark texels are 0{})",
                r.reconstruct,
                if r.reconstruct.is_hemispherical() {
                    ", and so is every texel below the horizon"
                } else {
                    ""
                }
            );
        }
    }
    Ok(())
}

/// `relight::Progress` over an indicatif bar.
struct Bar(indicatif::ProgressBar);

impl relight::Progress for Bar {
    fn start(&mut self, total: u64) {
        self.0.set_length(total);
    }

    fn advance(&mut self, done: u64) {
        self.0.inc(done);
    }

    fn finish(&mut self) {
        self.0.finish_and_clear();
    }
}

/// The writer options of a `--precision` (`frame`: f16, replaced by the build's colour-frame coding).
fn write_options(precision: Precision) -> LmapWriteOptions {
    let codec = match precision {
        Precision::F32 => Codec::F32,
        Precision::F16 | Precision::Frame => Codec::F16,
        Precision::Q8 => {
            Codec::Quantized(Quantization { bits: 8, scale: QuantScale::PerBlock, seed: 0 })
        }
    };
    LmapWriteOptions { codec, sparsity: Sparsity::Auto, zero_threshold: 0.0 }
}

fn parse_shard(s: &str) -> Result<Shard, String> {
    Shard::parse(s).map_err(|e| e.to_string())
}

pub(crate) fn run_merge(a: &MergeArgs) -> anyhow::Result<()> {
    check_folder(&a.output)?;
    if a.precision == Precision::Frame {
        anyhow::bail!(
            "--precision frame is not supported by merge (its first pass needs every tile): build in one process"
        );
    }
    let start = Instant::now();
    let parts = a.parts.iter().map(|p| open_lmap(p)).collect::<anyhow::Result<Vec<_>>>()?;
    let refs: Vec<&iai_io::LmapReader> = parts.iter().collect();
    let s = relight::merge_shards(&refs, &a.output, &write_options(a.precision))
        .with_context(|| format!("merging {} shards into {}", parts.len(), a.output.display()))?;
    eprintln!(
        "{}: {} shards merged in {:.1} s, {:.1} MB",
        a.output.display(),
        parts.len(),
        start.elapsed().as_secs_f64(),
        s.file_bytes as f64 / 1e6
    );
    Ok(())
}
