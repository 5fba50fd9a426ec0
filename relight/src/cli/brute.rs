//! `relight brute`: the reference relight by the direct sum over every light (eq. 3).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use clap::Args;
use iai_io::{Camera, EnvMap, IaiReader, Image, Orientation};
use relight::{Background, BruteGrid, BuildOptions, FrameLayout, Grid, Sampling};

use super::common::{
    BackgroundArg, EnvArgs, GridArgs, OutputPicture, Progress, ReadArgs, open_iai, open_lmap,
    parse_background, parse_sampling_arg,
};

/// Relight an `.iai` by the direct sum over all its lights, I = Σᵢ P(ωᵢ) L(ωᵢ) ΔΩᵢ (eq. 3): exact for the
/// grid, slow (it reads every reference image), the reference to judge `relight render` against.
///
/// The lighting is sampled on the grid `relight build` with the same --basis, --n, --max-angle-deg and
/// --reconstruct would use (or the grid and reconstruction of the lightmaps given by --like), so that brute
/// force is the exact reference of a full-coefficient render of those lightmaps: on the .iai's own grid the sum
/// is over its lights; otherwise each texel's L ΔΩ goes to the capture nearest it, or is spread over the
/// captures by the reconstruction's weights.
#[derive(Debug, Args)]
pub(crate) struct BruteArgs {
    /// The illumination adjustable image.
    iai: PathBuf,
    #[command(flatten)]
    env: EnvArgs,
    /// Turn the environment about the up axis (+z) by this many degrees.
    #[arg(long, default_value_t = 0.0, value_name = "DEG", allow_negative_numbers = true)]
    rotate: f64,
    /// How the environment is sampled on the grid: area, point or supersample:S.
    #[arg(long, value_parser = parse_sampling_arg, default_value = "area", value_name = "SAMPLING")]
    sampling: Sampling,
    /// Exposure in stops for PNG output.
    #[arg(long, default_value_t = 0.0, value_name = "EV", allow_negative_numbers = true)]
    exposure: f32,
    /// What pixels outside the scene show: env, black or R,G,B [default: env if the file has a camera, else
    /// black].
    #[arg(long, value_parser = parse_background, value_name = "BACKGROUND")]
    background: Option<BackgroundArg>,
    #[command(flatten)]
    grid: GridArgs,
    /// Sum on the grid and resampling these lightmaps were built with (instead of --basis, --n,
    /// --max-angle-deg, --reconstruct).
    #[arg(long, value_name = "SCENE.lmap", conflicts_with_all = ["basis", "n", "max_angle_deg"])]
    like: Option<PathBuf>,
    /// The picture to write: .exr, .png, .hdr or .pfm.
    #[arg(short, long, value_name = "OUT")]
    output: PathBuf,
    /// Do not verify the .iai's reference images (checksums and finite samples) before reading them. They are
    /// verified by default, one extra pass over the file, so that a damaged capture is an error, not an output.
    #[arg(long)]
    no_verify: bool,
    #[command(flatten)]
    read: ReadArgs,
}

pub(crate) fn run(a: &BruteArgs, progress: Progress) -> anyhow::Result<()> {
    let out = OutputPicture::new(&a.output)?;
    if !a.rotate.is_finite() {
        bail!("--rotate {} is not a finite number of degrees", a.rotate);
    }
    let iai = open_iai(&a.iai, a.read.read_buffer)?;
    if a.no_verify {
        iai.assume_verified();
    }
    let h = iai.header();
    let env_map = a.env.read()?;
    let on = match &a.like {
        Some(path) => {
            let lmap = open_lmap(path)?;
            BruteGrid::like_lmap(&iai, lmap.header())
                .with_context(|| format!("summing {} like {}", a.iai.display(), path.display()))?
        }
        None => {
            let own = Grid::from_direction_source(&h.directions);
            let (basis, quadrature, resample) = a.grid.build_options(own)?;
            let options = BuildOptions { basis, quadrature, resample, ..BuildOptions::default() };
            BruteGrid::for_build(h, &options)
                .with_context(|| format!("the grid of {}", a.iai.display()))?
        }
    };
    let bar = progress.bar(iai.direction_count() as u64, "summing");
    bar.set_message("reference images");
    let start = Instant::now();
    let (_, image) = frame(&iai, &a.iai, &env_map, a.rotate, a.sampling, &on, a.background)?;
    bar.finish_and_clear();
    let elapsed = start.elapsed();
    out.write(&image, a.exposure)?;
    eprintln!(
        "{}: the sum over all {} lights in {:.1} ms, lighting sampled on {}",
        a.output.display(),
        iai.direction_count(),
        elapsed.as_secs_f64() * 1e3,
        on.grid.name()
    );
    Ok(())
}

/// The frame `relight brute` writes, and its covered pixels' values: the sum over `iai` (at `path`) on `on` under
/// `env_map` turned by `rotate_deg` degrees about +z, the background pixels as `background` asks (resolved against
/// the `.iai`'s camera). `view` shows the same frame.
pub(crate) fn frame(
    iai: &IaiReader,
    path: &Path,
    env_map: &EnvMap,
    rotate_deg: f64,
    sampling: Sampling,
    on: &BruteGrid,
    background: Option<BackgroundArg>,
) -> anyhow::Result<(Vec<f32>, Image)> {
    let h = iai.header();
    let camera = Camera::from_metadata(&h.metadata, path)?;
    let rotation = rotate_deg.to_radians();
    let background = match (background, camera) {
        (Some(BackgroundArg::Color(c)), _) => Background::Color(c),
        (Some(BackgroundArg::Env), None) if h.mask.is_some() => bail!(
            "{}: --background env needs the camera, and the file has no `camera` metadata",
            path.display()
        ),
        (Some(BackgroundArg::Env), _) | (None, Some(_)) => {
            Background::Environment { env: env_map, rotation: Orientation::rotation_z(rotation) }
        }
        (None, None) => Background::Color([0.0; 3]),
    };
    let covered = relight::brute_force_env_on(iai, env_map, rotation, sampling, on)
        .with_context(|| format!("relighting {} by brute force", path.display()))?;
    let image = FrameLayout::of_iai(iai).compose(&covered, &background)?;
    Ok((covered, image))
}
