//! `relight render` (one frame) and `relight sequence` (the environment turning about the up axis).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use iai_io::{Camera, Image, LmapReader, Orientation};
use relight::{Background, BruteGrid, FrameLayout, FrameTimings, Priority, Relighter, Sampling};

use super::common::{
    BackgroundArg, EnvArgs, OutputPicture, Progress, open_iai, open_lmap, parse_background,
    parse_sampling_arg,
};

/// The options `render` and `sequence` share.
#[derive(Debug, Args)]
pub(crate) struct FrameArgs {
    #[command(flatten)]
    env: EnvArgs,
    /// The term budget M′: how many lighting coefficients (and so lightmaps) each frame uses [default: 100;
    /// every component of a PCA set].
    #[arg(long, value_name = "M'")]
    coeffs: Option<usize>,
    /// The selection priority: area (|μ_k|·A_k, the paper's area-weighted scheme), magnitude (|μ_k|) or
    /// transport (|μ_k|·‖λ_k‖) [default: area; transport for a PCA set, whose A_k are all 4π].
    #[arg(long, value_enum, value_name = "SELECT")]
    select: Option<SelectArg>,
    /// How the environment is sampled on the grid: area (the average over each texel: no aliasing of a small
    /// sun), point (at texel centres, as the paper does) or supersample:S (S×S samples per texel).
    #[arg(long, value_parser = parse_sampling_arg, default_value = "area", value_name = "SAMPLING")]
    sampling: Sampling,
    /// Exposure in stops for PNG output (values × 2^EV before the sRGB curve); EXR, HDR and PFM keep radiance.
    #[arg(long, default_value_t = 0.0, value_name = "EV", allow_negative_numbers = true)]
    exposure: f32,
    /// What pixels outside the scene show: env (the environment along the camera ray, needs the camera in the
    /// file's metadata), black, or a linear colour R,G,B [default: env if the file has a camera, else black].
    #[arg(long, value_parser = parse_background, value_name = "BACKGROUND")]
    background: Option<BackgroundArg>,
}

/// The `--select` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, ValueEnum)]
pub(crate) enum SelectArg {
    Area,
    Magnitude,
    Transport,
}

impl From<SelectArg> for Priority {
    fn from(s: SelectArg) -> Priority {
        match s {
            SelectArg::Area => Priority::Area,
            SelectArg::Magnitude => Priority::Magnitude,
            SelectArg::Transport => Priority::Transport,
        }
    }
}

/// Relight a lightmap set under an environment map: one frame.
///
/// The environment is projected on the lightmaps' basis, the M′ most important coefficients are kept, and the
/// frame is the sum of their lightmaps weighted by the coefficients (eq. 14). Only the selected lightmaps are
/// read from the file.
#[derive(Debug, Args)]
pub(crate) struct RenderArgs {
    /// The lightmap set (from `relight build`).
    lmap: PathBuf,
    #[command(flatten)]
    frame: FrameArgs,
    /// Turn the environment about the up axis (+z) by this many degrees: a feature at longitude φ moves to
    /// φ + DEG.
    #[arg(long, default_value_t = 0.0, value_name = "DEG", allow_negative_numbers = true)]
    rotate: f64,
    /// The picture to write: .exr (f32), .png (8-bit sRGB, see --exposure), .hdr or .pfm.
    #[arg(short, long, value_name = "OUT")]
    output: PathBuf,
    /// Also relight this .iai (the one the lightmaps were built from) by brute force on the lightmaps' grid
    /// (`relight brute --like`) and print the frame's relative L2 error against it (covered pixels).
    #[arg(long, value_name = "SCENE.iai")]
    compare_brute: Option<PathBuf>,
}

/// Render a sequence of frames with the environment turning about the up axis, the lightmaps read once.
///
/// Frame t turns the environment by START + t·STEP degrees. Each frame projects, selects and renders anew (the
/// selection follows the lighting); timings per stage are printed at the end. Frames are written as
/// DIR/frame_0000.exr (or .png), …; all of them appear in DIR only when the whole sequence is complete.
#[derive(Debug, Args)]
pub(crate) struct SequenceArgs {
    /// The lightmap set (from `relight build`).
    lmap: PathBuf,
    #[command(flatten)]
    frame: FrameArgs,
    /// The frames: a count N (frames 0 to N − 1) or a range A..B (frames A to B − 1 of the same sequence, named
    /// by their number, so ranges rendered apart — by other processes or machines — add up to the whole).
    #[arg(long, default_value = "120", value_name = "N|A..B", value_parser = parse_frames)]
    frames: std::ops::Range<usize>,
    /// Degrees the environment turns from one frame to the next.
    #[arg(long, default_value_t = 3.0, value_name = "DEG", allow_negative_numbers = true)]
    step_deg: f64,
    /// The rotation of frame 0, in degrees.
    #[arg(long, default_value_t = 0.0, value_name = "DEG", allow_negative_numbers = true)]
    start_deg: f64,
    /// The picture format of the frames.
    #[arg(long, value_enum, default_value_t = FrameFormat::Exr)]
    format: FrameFormat,
    /// The folder to write the frames into (created if missing; its parent must exist).
    #[arg(short, long, value_name = "DIR")]
    output: PathBuf,
}

/// `--frames`: `N` is `0..N`, `A..B` itself (A ≤ B).
fn parse_frames(s: &str) -> Result<std::ops::Range<usize>, String> {
    let number = |v: &str| v.trim().parse::<usize>().map_err(|e| format!("{v:?}: {e}"));
    match s.split_once("..") {
        None => Ok(0..number(s)?),
        Some((a, b)) => {
            let (a, b) = (number(a)?, number(b)?);
            if a > b {
                return Err(format!("the range {a}..{b} runs backwards"));
            }
            Ok(a..b)
        }
    }
}

/// The `--format` values of `sequence`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum FrameFormat {
    Exr,
    Png,
    Hdr,
    Pfm,
}

impl FrameFormat {
    fn extension(self) -> &'static str {
        match self {
            FrameFormat::Exr => "exr",
            FrameFormat::Png => "png",
            FrameFormat::Hdr => "hdr",
            FrameFormat::Pfm => "pfm",
        }
    }
}

/// What background pixels show, resolved against the file's metadata: `None` is the environment along the
/// camera rays, `Some(c)` a flat colour.
pub(crate) fn resolve_background(
    lmap: &LmapReader,
    arg: Option<BackgroundArg>,
) -> anyhow::Result<Option<[f32; 3]>> {
    let h = lmap.header();
    let camera = Camera::from_metadata(&h.metadata, lmap.path())?;
    Ok(match arg {
        Some(BackgroundArg::Color(c)) => Some(c),
        Some(BackgroundArg::Env) if camera.is_none() && h.mask.is_some() => bail!(
            "{}: --background env needs the camera, and the file has no `camera` metadata",
            lmap.path().display()
        ),
        Some(BackgroundArg::Env) => None,
        None if camera.is_some() => None,
        None => Some([0.0; 3]),
    })
}

impl FrameArgs {
    /// `--coeffs`, or its default for `lmap`.
    fn coeffs(&self, lmap: &LmapReader) -> usize {
        let pca = matches!(lmap.header().basis, iai_io::Basis::Pca { .. });
        self.coeffs.unwrap_or(if pca { lmap.lightmap_count() } else { 100 })
    }

    /// `--select`, or its default for `lmap`.
    fn select(&self, lmap: &LmapReader) -> SelectArg {
        let pca = matches!(lmap.header().basis, iai_io::Basis::Pca { .. });
        self.select.unwrap_or(if pca { SelectArg::Transport } else { SelectArg::Area })
    }
}

/// The relighter of `render`, `sequence` and `view`: M′ = `coeffs` terms chosen by `select`, the environment
/// sampled by `sampling`.
pub(crate) fn relighter(
    lmap: &LmapReader,
    coeffs: usize,
    select: SelectArg,
    sampling: Sampling,
) -> anyhow::Result<Relighter<'_>> {
    Relighter::builder()
        .terms(coeffs)
        .select(select.into())
        .sampling(sampling)
        .build(lmap)
        .with_context(|| format!("preparing {}", lmap.path().display()))
}

/// One frame as `render` and `view` compose it: the environment turned by `rotate_deg` degrees about +z, the
/// background pixels `flat` or the environment ([`resolve_background`]).
pub(crate) fn frame(
    relighter: &mut Relighter<'_>,
    env: &relight::Environment<'_>,
    rotate_deg: f64,
    flat: Option<[f32; 3]>,
) -> relight::Result<(Image, FrameTimings)> {
    relighter.relight(env, rotate_deg.to_radians(), flat)
}

/// After the first frame: an empty selection under a lighting that is not black is an error (a file whose every
/// A_k is 0 selects nothing by area, and its black frame would look like a result); fewer usable terms than the
/// `coeffs` asked for is the note returned (`render` prints it on stderr, `view` on the page).
pub(crate) fn check_terms(
    lmap: &LmapReader,
    relighter: &Relighter<'_>,
    coeffs: usize,
    select: SelectArg,
) -> anyhow::Result<Option<String>> {
    let used = relighter.terms().len();
    let lit = relighter.lighting().coefficients().iter().any(|c| c.iter().any(|&v| v != 0.0));
    if used == 0 && lit && coeffs > 0 {
        let no_area = lmap.header().support_solid_angles.iter().all(|&a| a == 0.0);
        bail!(
            "{}: the selection is empty under a lighting that is not black{}",
            lmap.path().display(),
            if no_area && select == SelectArg::Area {
                " (every basis area A_k in the file is 0, so --select area gives every term priority 0)"
            } else {
                " (every lightmap the lighting reaches is all zero)"
            }
        );
    }
    Ok((used < coeffs).then(|| {
        format!(
            "{}: {used} of the {coeffs} terms asked for are usable (the others have zero lighting, priority or \
             lightmap)",
            lmap.path().display(),
        )
    }))
}

/// [`check_terms`] with the note on stderr.
fn check_terms_noted(
    lmap: &LmapReader,
    relighter: &Relighter<'_>,
    a: &FrameArgs,
) -> anyhow::Result<()> {
    if let Some(note) = check_terms(lmap, relighter, a.coeffs(lmap), a.select(lmap))? {
        eprintln!("{note}");
    }
    Ok(())
}

pub(crate) fn run_render(a: &RenderArgs) -> anyhow::Result<()> {
    let out = OutputPicture::new(&a.output)?;
    if !a.rotate.is_finite() {
        bail!("--rotate {} is not a finite number of degrees", a.rotate);
    }
    let lmap = open_lmap(&a.lmap)?;
    let flat = resolve_background(&lmap, a.frame.background)?;
    let env_map = a.frame.env.read()?;
    let mut relighter =
        relighter(&lmap, a.frame.coeffs(&lmap), a.frame.select(&lmap), a.frame.sampling)?;
    let t0 = Instant::now();
    let env = relighter
        .environment(&env_map)
        .with_context(|| format!("preparing the environment map {}", a.frame.env.env.display()))?;
    let prepare = t0.elapsed();
    let rotation = a.rotate.to_radians();
    let (image, timings) = frame(&mut relighter, &env, a.rotate, flat)
        .with_context(|| format!("rendering {}", a.lmap.display()))?;
    check_terms_noted(&lmap, &relighter, &a.frame)?;
    let compared = match &a.compare_brute {
        Some(path) => {
            Some(compare_brute(path, &lmap, &env_map, rotation, &mut relighter, &env, a)?)
        }
        None => None,
    };
    let cost = relighter.renderer().cost(relighter.terms())?;
    out.write(&image, a.frame.exposure)?;
    eprintln!(
        "{}: {} terms of {} ({}), read {:.1} MB of lightmaps; sampler setup {:.1} ms, projection {:.2} ms, \
         selection {:.2} ms, render {:.2} ms",
        a.output.display(),
        relighter.terms().len(),
        lmap.lightmap_count(),
        a.frame
            .select(&lmap)
            .to_possible_value()
            .map(|v| v.get_name().to_owned())
            .unwrap_or_default(),
        cost.bytes_read() as f64 / 1e6,
        ms(prepare),
        ms(timings.projection),
        ms(timings.selection),
        ms(timings.render)
    );
    if let (Some(error), Some(path)) = (compared, &a.compare_brute) {
        eprintln!(
            "  relative L2 error against brute force over {} (covered pixels): {error:.4e}",
            path.display()
        );
    }
    Ok(())
}

/// The frame's relative L2 error (covered pixels) against brute force over the `.iai` at `path` on the
/// lightmaps' grid.
fn compare_brute(
    path: &Path,
    lmap: &LmapReader,
    env_map: &iai_io::EnvMap,
    rotation: f64,
    relighter: &mut Relighter<'_>,
    env: &relight::Environment<'_>,
    a: &RenderArgs,
) -> anyhow::Result<f64> {
    let iai = open_iai(path, iai_io::ReadOptions::DEFAULT_BUFFER_BYTES)?;
    let on = BruteGrid::like_lmap(&iai, lmap.header())
        .with_context(|| format!("comparing {} with {}", lmap.path().display(), path.display()))?;
    let reference = relight::brute_force_env_on(&iai, env_map, rotation, a.frame.sampling, &on)
        .with_context(|| format!("relighting {} by brute force", path.display()))?;
    let mut covered = vec![0.0; relighter.output_len()];
    relighter.relight_into(env, rotation, &mut covered)?;
    Ok(relight::metrics::relative_l2_error(&covered, &reference)?)
}

pub(crate) fn run_sequence(a: &SequenceArgs, progress: Progress) -> anyhow::Result<()> {
    if !(a.step_deg.is_finite() && a.start_deg.is_finite()) {
        bail!("--step-deg and --start-deg must be finite");
    }
    let parent = a.output.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !parent.is_dir() {
        bail!("{}: the folder {} does not exist", a.output.display(), parent.display());
    }
    let lmap = open_lmap(&a.lmap)?;
    let flat = resolve_background(&lmap, a.frame.background)?;
    let env_map = a.frame.env.read()?;
    let mut relighter =
        relighter(&lmap, a.frame.coeffs(&lmap), a.frame.select(&lmap), a.frame.sampling)?;
    let env = relighter
        .environment(&env_map)
        .with_context(|| format!("preparing the environment map {}", a.frame.env.env.display()))?;
    std::fs::create_dir_all(&a.output)
        .with_context(|| format!("creating {}", a.output.display()))?;
    // Frames go to a temporary folder inside DIR and are moved into place once all are written.
    let scratch = tempfile::Builder::new()
        .prefix(".relight-sequence-")
        .tempdir_in(&a.output)
        .with_context(|| format!("creating a temporary folder in {}", a.output.display()))?;
    let ext = a.format.extension();
    let name = |t: usize| format!("frame_{t:04}.{ext}");
    let frames = a.frames.clone();
    let bar = progress.bar(frames.len() as u64, "frames");
    let layout = FrameLayout::of_lmap(&lmap);
    let mut covered = vec![0.0; relighter.output_len()];
    let (w, h) = (lmap.header().width, lmap.header().height);
    let mut image = Image::from_fn(w, h, 3, |_, _, _| {});
    let mut stats = Vec::with_capacity(frames.len());
    let start = Instant::now();
    for t in frames.clone() {
        let rotation = (a.start_deg + t as f64 * a.step_deg).to_radians();
        let timings = relighter
            .relight_into(&env, rotation, &mut covered)
            .with_context(|| format!("rendering frame {t} of {}", a.lmap.display()))?;
        if t == frames.start {
            check_terms_noted(&lmap, &relighter, &a.frame)?;
        }
        let t_write = Instant::now();
        let background = match flat {
            Some(c) => Background::Color(c),
            None => Background::Environment {
                env: &env_map,
                rotation: Orientation::rotation_z(rotation),
            },
        };
        layout.compose_into(&covered, &background, &mut image)?;
        let path = scratch.path().join(name(t));
        OutputPicture::new(&path)?.write(&image, a.frame.exposure)?;
        stats.push((timings, t_write.elapsed()));
        bar.inc(1);
    }
    bar.finish_and_clear();
    for t in frames.clone() {
        let (from, to) = (scratch.path().join(name(t)), a.output.join(name(t)));
        std::fs::rename(&from, &to)
            .with_context(|| format!("moving {} to {}", from.display(), to.display()))?;
    }
    let total = start.elapsed();
    eprintln!(
        "{}: {} frames ({} terms each, {}) in {:.2} s, {:.1} frames/s including writing",
        a.output.display(),
        frames.len(),
        relighter.term_budget(),
        ext,
        total.as_secs_f64(),
        frames.len() as f64 / total.as_secs_f64().max(1e-9)
    );
    print_timings(&stats);
    Ok(())
}

/// Median and maximum of each stage over the frames.
fn print_timings(stats: &[(FrameTimings, Duration)]) {
    if stats.is_empty() {
        return;
    }
    let stage = |name: &str, f: &dyn Fn(&(FrameTimings, Duration)) -> Duration| {
        let mut v: Vec<Duration> = stats.iter().map(f).collect();
        v.sort();
        eprintln!(
            "  {name:<11} median {:>8.2} ms   max {:>8.2} ms",
            ms(v[v.len() / 2]),
            ms(v[v.len() - 1])
        );
    };
    stage("projection", &|s| s.0.projection);
    stage("selection", &|s| s.0.selection);
    stage("render", &|s| s.0.render);
    stage("frame", &|s| s.0.total());
    stage("writing", &|s| s.1);
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}
