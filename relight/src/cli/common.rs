//! What the subcommands share: progress bars, opening `.lmap` files by memory map and `.iai` files for streaming,
//! the environment map and background options, the sampling option, and output pictures.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use iai_io::picture::{ExrPrecision, PngOptions};
use iai_io::{
    Basis, EnvLayout, EnvMap, Image, LmapReader, PcaGrid, PictureOptions, ReadOptions, SamplePolicy,
};
use relight::{Grid, Reconstruction, ResampleOptions, Sampling, SphereGrid};

/// Whether long work draws progress bars on stderr.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Progress {
    Hidden,
    Bars,
}

impl Progress {
    /// A bar over `total` steps of `what`, or a hidden one.
    pub(crate) fn bar(self, total: u64, what: &str) -> indicatif::ProgressBar {
        match self {
            Progress::Hidden => indicatif::ProgressBar::hidden(),
            Progress::Bars => {
                let bar = indicatif::ProgressBar::new(total);
                bar.set_style(
                    indicatif::ProgressStyle::with_template(
                        "{prefix:>12} [{elapsed_precise}] {wide_bar} {pos}/{len} {msg} (eta {eta})",
                    )
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                );
                bar.set_prefix(what.to_owned());
                bar
            }
        }
    }
}

/// Opens an `.lmap` by memory map: rendering then reads only the selected lightmaps' blocks. Their checksums are
/// verified the first time a frame selects them (`relight::Verify::OnFirstUse`).
#[allow(unsafe_code)]
pub(crate) fn open_lmap(path: &Path) -> anyhow::Result<LmapReader> {
    // SAFETY: the file must not change while mapped. iai-io's writers never modify a file in place (they write a
    // new file and rename it over the old one, which leaves this map intact); editing a lightmap file in place
    // with another program while this command runs is not supported.
    unsafe { LmapReader::open_mmap(path) }.with_context(|| format!("opening {}", path.display()))
}

/// Opens an `.iai` for streaming by positioned reads into buffers of at most `buffer_bytes` (structure validated;
/// image checksums on request, `verify_once` before any whole-payload use). Nothing is mapped, so the process's
/// memory stays bounded by those buffers and the caller's tiles, whatever the file's size.
pub(crate) fn open_iai(path: &Path, buffer_bytes: usize) -> anyhow::Result<iai_io::IaiReader> {
    let options = ReadOptions { buffer_bytes, ..ReadOptions::structure_only() };
    iai_io::IaiReader::open_streaming(path, &options)
        .with_context(|| format!("opening {}", path.display()))
}

/// How `relight build` and `relight brute` read the `.iai`.
#[derive(Clone, Debug, Args)]
pub(crate) struct ReadArgs {
    /// The largest buffer, per thread, the .iai is read into (positioned reads; K, M, G: powers of 1024). Memory
    /// is bounded by it and the tiles, not by the file's size; the outputs are the same for any value.
    #[arg(long, default_value = "1M", value_parser = parse_bytes, value_name = "BYTES")]
    pub(crate) read_buffer: usize,
}

/// Parses a byte count with an optional K, M or G suffix (powers of 1024).
pub(crate) fn parse_bytes(s: &str) -> Result<usize, String> {
    let t = s.trim();
    let (digits, shift) = match t.char_indices().last() {
        Some((i, 'K' | 'k')) => (&t[..i], 10),
        Some((i, 'M' | 'm')) => (&t[..i], 20),
        Some((i, 'G' | 'g')) => (&t[..i], 30),
        _ => (t, 0),
    };
    digits
        .parse::<usize>()
        .ok()
        .and_then(|n| n.checked_mul(1 << shift))
        .filter(|&n| n > 0)
        .ok_or_else(|| format!("{s:?} is not a positive byte count such as 65536, 64K, 1M or 2G"))
}

/// The layout of an environment map file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum EnvFormat {
    /// Equirectangular (latitude-longitude), 2:1, Blender's orientation.
    Latlong,
    /// Debevec's angular light probe, 1:1.
    Probe,
    /// Cube-map cross, horizontal (4:3) or vertical (3:4).
    Cross,
}

/// The environment map options every lighting command shares.
#[derive(Clone, Debug, Args)]
pub(crate) struct EnvArgs {
    /// The environment map: OpenEXR (.exr), Radiance (.hdr), PFM or PNG, linear radiance.
    #[arg(long, value_name = "MAP")]
    pub(crate) env: PathBuf,
    /// The map's layout [default: detected from the aspect ratio: 2:1 latlong, 1:1 probe, 4:3 or 3:4 cross].
    #[arg(long, value_enum, value_name = "FORMAT")]
    pub(crate) env_format: Option<EnvFormat>,
    /// Reject negative samples instead of replacing them by 0 (compressed maps often hold a few small negative
    /// values from DCT ringing). NaN and infinite samples are always an error.
    #[arg(long)]
    pub(crate) strict_env: bool,
}

impl EnvArgs {
    /// Reads the environment map, reporting replaced samples on stderr.
    pub(crate) fn read(&self) -> anyhow::Result<EnvMap> {
        let path = &self.env;
        let context = || format!("reading the environment map {}", path.display());
        let options = PictureOptions {
            non_finite: SamplePolicy::Reject,
            negative: if self.strict_env { SamplePolicy::Reject } else { SamplePolicy::Clamp },
            ..PictureOptions::default()
        };
        let picture = iai_io::read_picture(path, &options).with_context(context)?;
        let (w, h) = (picture.image.width(), picture.image.height());
        let layout = match self.env_format {
            None => EnvLayout::detect(w, h).with_context(|| {
                format!(
                    "{}: cannot tell the layout of a {w}x{h} map from its aspect ratio (expected 2:1, 1:1, 4:3 \
                     or 3:4); give --env-format",
                    path.display()
                )
            })?,
            Some(EnvFormat::Latlong) => EnvLayout::LatLong,
            Some(EnvFormat::Probe) => EnvLayout::AngularProbe,
            Some(EnvFormat::Cross) if w * 4 == h * 3 => EnvLayout::VerticalCross,
            Some(EnvFormat::Cross) => EnvLayout::HorizontalCross,
        };
        let env = EnvMap::from_image(picture.image, layout, iai_io::Orientation::IDENTITY)
            .with_context(context)?;
        if picture.report.negative > 0 {
            eprintln!(
                "note: {}: {} negative samples replaced by 0 (use --strict-env to reject them)",
                path.display(),
                picture.report.negative
            );
        }
        Ok(env)
    }
}

/// What background pixels (rays that miss the scene) show.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum BackgroundArg {
    /// The environment along the camera ray (needs camera metadata).
    Env,
    /// A flat linear RGB colour.
    Color([f32; 3]),
}

/// Parses `env`, `black` or `R,G,B`.
pub(crate) fn parse_background(s: &str) -> Result<BackgroundArg, String> {
    match s {
        "env" => Ok(BackgroundArg::Env),
        "black" => Ok(BackgroundArg::Color([0.0; 3])),
        _ => {
            let v: Vec<f32> = s
                .split(',')
                .map(|x| x.trim().parse::<f32>())
                .collect::<Result<_, _>>()
                .map_err(|_| format!("expected env, black or R,G,B, found {s:?}"))?;
            match v[..] {
                [r, g, b] if v.iter().all(|x| x.is_finite()) => Ok(BackgroundArg::Color([r, g, b])),
                _ => Err(format!("expected env, black or three finite numbers R,G,B, found {s:?}")),
            }
        }
    }
}

/// A picture file to write, its format chosen by the extension.
#[derive(Clone, Debug)]
pub(crate) struct OutputPicture {
    pub(crate) path: PathBuf,
    kind: PictureKind,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum PictureKind {
    Exr,
    Png,
    Hdr,
    Pfm,
}

impl OutputPicture {
    /// Checks the extension (.exr, .png, .hdr, .pfm) and that the folder exists, before any work is done.
    pub(crate) fn new(path: &Path) -> anyhow::Result<OutputPicture> {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        let kind = match ext.as_deref() {
            Some("exr") => PictureKind::Exr,
            Some("png") => PictureKind::Png,
            Some("hdr") => PictureKind::Hdr,
            Some("pfm") => PictureKind::Pfm,
            _ => bail!("{}: unknown picture format (use .exr, .png, .hdr or .pfm)", path.display()),
        };
        check_folder(path)?;
        Ok(OutputPicture { path: path.to_owned(), kind })
    }

    /// Writes `image` atomically (a temporary file renamed into place), PNG at `exposure_ev` stops.
    pub(crate) fn write(&self, image: &Image, exposure_ev: f32) -> anyhow::Result<()> {
        write_picture(&self.path, self.kind, image, exposure_ev)
    }
}

fn write_picture(
    path: &Path,
    kind: PictureKind,
    image: &Image,
    exposure_ev: f32,
) -> anyhow::Result<()> {
    let r = match kind {
        PictureKind::Exr => image.write_exr(path, ExrPrecision::F32),
        PictureKind::Png => image.write_png(path, &png_options(exposure_ev)),
        PictureKind::Hdr => image.write_hdr(path),
        PictureKind::Pfm => image.write_pfm(path),
    };
    r.with_context(|| format!("writing {}", path.display()))
}

/// How PNG frames are written (`render`, `sequence`) and sent (`view`): 8-bit sRGB at `exposure_ev` stops.
pub(crate) fn png_options(exposure_ev: f32) -> PngOptions {
    PngOptions { exposure_ev, ..PngOptions::default() }
}

/// Fails unless the folder `path` would be written into exists.
pub(crate) fn check_folder(path: &Path) -> anyhow::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        bail!("{}: the folder {} does not exist", path.display(), dir.display());
    }
    Ok(())
}

/// Parses a `--sampling` value: `area`, `point` or `supersample:S`.
pub(crate) fn parse_sampling_arg(s: &str) -> Result<Sampling, String> {
    s.parse::<Sampling>().map_err(|e| e.to_string())
}

/// The grid options `build` and `brute` share: the basis, its grid size and the resampling of captures.
#[derive(Debug, Args)]
pub(crate) struct GridArgs {
    /// The basis: `isohaar` (Haar wavelets on the equal-area isocube), `cubehaar` (on the cube map), `octahaar`
    /// (on the equal-area octahedral square, one N×N face, M = N²; captures are resampled onto it),
    /// `healpixhaar` (on the 12 base pixels of the equal-area nested HEALPix grid, Nside = N, M = 12N²; captures
    /// are resampled onto it), `sh:ORDER`
    /// (real spherical harmonics of degree 0..=ORDER), `pca:K` (the K principal components, or eigen-images, of
    /// the transport on the .iai's grid kind; the isocube for explicit directions) or `cpca:C:K` (clustered PCA:
    /// the pixels split into C clusters by their transport, K components each, stored as C·K ≤ 6N² components)
    /// [default: Haar on the .iai's own grid; isohaar for explicit directions].
    #[arg(long, value_parser = parse_basis, value_name = "BASIS")]
    basis: Option<BasisArg>,
    /// Texels per face edge N of the Haar grid (M = 6N², N² for octahaar, 12N² for healpixhaar, a power of two) or
    /// of the PCA grid (any N ≥ 1)
    /// [default: the .iai's N; 32 for explicit directions]. For SH, the quadrature grid of explicit-direction
    /// captures.
    #[arg(long, value_name = "N")]
    n: Option<u32>,
    /// Resampling of explicit directions: texels farther than this from every capture stay dark [default: 1.5 ×
    /// the median spacing of the captures].
    #[arg(long, value_name = "DEGREES")]
    max_angle_deg: Option<f64>,
    /// Reconstruction of each pixel's reflectance between explicit directions before it is sampled on the grid:
    /// `nearest` (each texel takes the nearest capture), `rbf` (Gaussian radial basis functions interpolating
    /// the captures, width the captures' median spacing), `hsh:ORDER` (a least-squares fit of hemispherical
    /// harmonics of degrees 0..=ORDER, ORDER ≤ 8, needing (ORDER+1)² captures) or `ptm` (a least-squares
    /// biquadratic polynomial texture map, 6 captures or more). Texels with no light measured are 0: farther than
    /// --max-angle-deg from every capture, and below the horizon for hsh and ptm.
    #[arg(long, value_parser = parse_reconstruct, value_name = "MODE", default_value = "nearest")]
    reconstruct: Reconstruction,
}

fn parse_reconstruct(s: &str) -> Result<Reconstruction, String> {
    Reconstruction::parse(s).map_err(|e| e.to_string())
}

impl GridArgs {
    /// The basis, the SH quadrature grid and the resampling these options ask for, for an `.iai` on the grid
    /// `own` (`None`: explicit directions), as `relight::BuildOptions` takes them.
    pub(crate) fn build_options(
        &self,
        own: Option<Grid>,
    ) -> anyhow::Result<(Option<Basis>, Option<Grid>, ResampleOptions)> {
        let n = self.n.or(own.map(|g| SphereGrid::n(&g))).unwrap_or(32);
        let basis = match self.basis {
            None if self.n.is_none() => None,
            None => Some(match own {
                Some(Grid::Cubemap(_)) => Basis::CubeHaar { n },
                _ => Basis::IsoHaar { n },
            }),
            Some(BasisArg::IsoHaar) => Some(Basis::IsoHaar { n }),
            Some(BasisArg::CubeHaar) => Some(Basis::CubeHaar { n }),
            Some(BasisArg::OctaHaar) => Some(Basis::OctaHaar { n }),
            Some(BasisArg::HealpixHaar) => Some(Basis::HealpixHaar { nside: n }),
            Some(BasisArg::Sh(order)) => Some(Basis::Sh { order }),
            Some(BasisArg::Pca(rank) | BasisArg::Cpca(_, rank)) => Some(Basis::Pca {
                grid: match own {
                    Some(Grid::Cubemap(_)) => PcaGrid::Cubemap,
                    _ => PcaGrid::Isocube,
                },
                n,
                rank,
            }),
        };
        let quadrature = match (self.basis, own) {
            (Some(BasisArg::Sh(_)), None) => {
                Some(Grid::isocube(n).context("the SH quadrature grid")?)
            }
            _ => None,
        };
        let resample = ResampleOptions {
            max_angle: self.max_angle_deg.map(f64::to_radians),
            reconstruct: self.reconstruct,
        };
        Ok((basis, quadrature, resample))
    }

    /// The clusters C of a `cpca:C:K` basis; 1 for every other.
    pub(crate) fn clusters(&self) -> usize {
        match self.basis {
            Some(BasisArg::Cpca(clusters, _)) => clusters as usize,
            _ => 1,
        }
    }
}

/// The `--basis` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum BasisArg {
    IsoHaar,
    CubeHaar,
    OctaHaar,
    HealpixHaar,
    Sh(u32),
    Pca(u32),
    /// C clusters of K components.
    Cpca(u32, u32),
}

fn parse_basis(s: &str) -> Result<BasisArg, String> {
    match s.to_ascii_lowercase().as_str() {
        "isohaar" => Ok(BasisArg::IsoHaar),
        "cubehaar" => Ok(BasisArg::CubeHaar),
        "octahaar" => Ok(BasisArg::OctaHaar),
        "healpixhaar" => Ok(BasisArg::HealpixHaar),
        other => match (
            other.strip_prefix("sh:").map(str::parse::<u32>),
            other.strip_prefix("pca:").map(str::parse::<u32>),
            other.strip_prefix("cpca:").and_then(|ck| ck.split_once(':')),
        ) {
            (Some(Ok(order)), _, _) => Ok(BasisArg::Sh(order)),
            (_, Some(Ok(rank)), _) if rank >= 1 => Ok(BasisArg::Pca(rank)),
            (_, _, Some((c, k))) => match (c.parse::<u32>(), k.parse::<u32>()) {
                (Ok(c), Ok(k)) if c >= 1 && k >= 1 => Ok(BasisArg::Cpca(c, k)),
                _ => Err(format!(
                    "expected cpca:C:K with C ≥ 1 clusters and K ≥ 1 components, found {s:?}"
                )),
            },
            _ => Err(format!(
                "expected isohaar, cubehaar, octahaar, healpixhaar, sh:ORDER, pca:K (K ≥ 1) or cpca:C:K (C, K ≥ 1), found {s:?}"
            )),
        },
    }
}
