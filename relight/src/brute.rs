//! Brute-force relighting, eq. 3 straight from an `.iai`: I(x) = Σᵢ P(x, ωᵢ) L(ωᵢ) ΔΩᵢ over all M lights.
//! The reference the wavelet renderer is checked against.

use iai_io::{EnvMap, IaiHeader, IaiReader, LmapHeader};
use rayon::prelude::*;

use crate::build::BuildOptions;
use crate::error::{Error, Result};
use crate::grid::{Grid, SphereGrid};
use crate::lighting::LightingBasis;
use crate::reconstruct::Reconstruction;
use crate::resample::{RESAMPLE_MAX_ANGLE_KEY, ResampleOptions, Resampling, format_max_angle};
use crate::sample::{GridSampler, Sampling};

/// Covered pixels per parallel work item (the f64 accumulator of a chunk stays in L2).
const CHUNK_PIXELS: usize = 2048;

/// The quadrature weights wᵢ = Lᵢ·ΔΩᵢ of grid radiance `radiance` (one RGB value per texel).
///
/// # Errors
/// [`Error::Argument`] if `radiance.len()` is not the texel count.
pub fn quadrature_weights(grid: &Grid, radiance: &[[f64; 3]]) -> Result<Vec<[f64; 3]>> {
    if radiance.len() != grid.texel_count() {
        return Err(Error::argument(format!(
            "{} radiance values for {} texels",
            radiance.len(),
            grid.texel_count()
        )));
    }
    Ok(radiance
        .iter()
        .zip(grid.solid_angles())
        .map(|(l, w)| [l[0] * w, l[1] * w, l[2] * w])
        .collect())
}

/// Relights `iai` by eq. 3 with per-direction weights `weights` (wᵢ = Lᵢ ΔΩᵢ, RGB, one per reference image)
/// into `out`: covered pixels × 3 (RGB) in covered-pixel order, accumulated in f64 in direction order and
/// rounded once to f32. A grey IAI lights every colour channel from its one channel.
///
/// Streams every reference image once per chunk of 2048 covered pixels, chunks in parallel (rayon): one read of
/// a run of 2048 · channels samples per image and chunk ([`IaiReader::read_pixels_into`], a positioned read for a
/// streaming reader), so memory is the output, an f64 accumulator and one run per thread, whatever M. The result
/// does not depend on the thread count or on how the reader reads.
///
/// # Errors
/// [`Error::Argument`] for wrong lengths; [`Error::NonFinite`] naming the reference image, pixel and channel of
/// a NaN or infinite sample (an `.iai` opened without payload checks can hold one), or the pixel whose sum
/// overflows f32; [`Error::File`] if the payload fails verification (checked once per reader,
/// [`IaiReader::verify_once`]).
pub fn brute_force_into(iai: &IaiReader, weights: &[[f64; 3]], out: &mut [f32]) -> Result<()> {
    let (m, p, ch) = (iai.direction_count(), iai.covered_pixels(), iai.channels());
    if weights.len() != m || out.len() != p * 3 {
        return Err(Error::argument(format!(
            "{} weights and {} outputs for {m} directions and {p} covered pixels × 3",
            weights.len(),
            out.len()
        )));
    }
    if let Some((i, w)) = weights.iter().enumerate().find(|(_, w)| !w.iter().all(|v| v.is_finite()))
    {
        return Err(Error::non_finite(format!("quadrature weight of direction {i}"), w[0]));
    }
    iai.verify_once()?;
    let results: Vec<Result<()>> = out
        .par_chunks_mut(CHUNK_PIXELS * 3)
        .enumerate()
        .map(|(chunk, out)| {
            let start = chunk * CHUNK_PIXELS;
            let len = out.len() / 3;
            let mut acc = vec![0.0f64; len * 3];
            let mut buf = vec![0.0f32; len * ch];
            for (i, w) in weights.iter().enumerate() {
                iai.read_pixels_into(i, start..start + len, &mut buf)?;
                if ch == 1 {
                    for (a, &v) in acc.chunks_exact_mut(3).zip(&buf) {
                        let v = v as f64;
                        a[0] += v * w[0];
                        a[1] += v * w[1];
                        a[2] += v * w[2];
                    }
                } else {
                    for (a, v) in acc.chunks_exact_mut(3).zip(buf.chunks_exact(3)) {
                        a[0] += v[0] as f64 * w[0];
                        a[1] += v[1] as f64 * w[1];
                        a[2] += v[2] as f64 * w[2];
                    }
                }
            }
            for (o, &a) in out.iter_mut().zip(&acc) {
                *o = a as f32;
            }
            if let Some(j) = out.iter().position(|v| !v.is_finite()) {
                return Err(locate_non_finite(iai, start, len).unwrap_or_else(|| {
                    Error::non_finite(
                        format!(
                            "relit covered pixel {} channel {} (overflows f32)",
                            start + j / 3,
                            j % 3
                        ),
                        acc[j],
                    )
                }));
            }
            Ok(())
        })
        .collect();
    results.into_iter().collect()
}

/// The first non-finite sample of covered pixels `start..start + len` over all reference images.
pub(crate) fn locate_non_finite(iai: &IaiReader, start: usize, len: usize) -> Option<Error> {
    let ch = iai.channels();
    let mut buf = vec![0.0f32; len * ch];
    for i in 0..iai.direction_count() {
        if let Err(e) = iai.read_pixels_into(i, start..start + len, &mut buf) {
            return Some(e.into());
        }
        if let Some(j) = buf.iter().position(|v| !v.is_finite()) {
            return Some(Error::non_finite(
                format!(
                    "{}: reference image {i}, covered pixel {}, channel {}",
                    iai.path().display(),
                    start + j / ch,
                    j % ch
                ),
                buf[j] as f64,
            ));
        }
    }
    None
}

/// [`brute_force_into`] into a new vector (covered pixels × 3).
///
/// # Errors
/// As [`brute_force_into`].
pub fn brute_force(iai: &IaiReader, weights: &[[f64; 3]]) -> Result<Vec<f32>> {
    let mut out = vec![0.0; iai.covered_pixels() * 3];
    brute_force_into(iai, weights, &mut out)?;
    Ok(out)
}

/// Relights `iai` under `env` rotated by `rotation` radians about +z by eq. 3.
///
/// A grid `.iai`: the environment is sampled on the IAI's own grid with `sampling` and weighted by ΔΩ (the
/// quadrature of ARCHITECTURE.md). An explicit-direction `.iai` (light stage, RTI dome): the environment is
/// sampled on the isocube N = 32 and each texel's Lᵢ ΔΩᵢ goes to the capture nearest it (the
/// [`Resampling::for_iai`] with default options that lightmap construction uses), so brute force equals the
/// full-coefficient relight of lightmaps built with default options; dark texels contribute nothing. For lightmaps
/// built with other options, [`brute_force_env_on`] with [`BruteGrid::for_build`] or [`BruteGrid::like_lmap`].
///
/// # Errors
/// As [`GridSampler::new`], [`Resampling::for_iai`] and [`brute_force_into`].
///
/// # Examples
/// ```
/// use iai_io::{Channels, DirectionSource, EnvLayout, EnvMap, IaiHeader, IaiReader, IaiWriter, Orientation, SampleType};
/// # let dir = tempfile::tempdir()?;
/// # let path = dir.path().join("one.iai");
/// let header = IaiHeader::new(1, 1, Channels::Mono, SampleType::F32, DirectionSource::Isocube { n: 1 });
/// let mut w = IaiWriter::create(&path, &header)?;
/// for _ in 0..6 { w.write_image(&[1.0])?; } // a pixel that sees every light fully
/// w.finish()?;
/// let iai = IaiReader::open(&path)?;
/// let sky = EnvMap::from_fn(EnvLayout::LatLong, 32, 16, Orientation::IDENTITY, |_| [1.0; 3])?;
/// let image = relight::brute_force_env(&iai, &sky, 0.0, relight::Sampling::Area)?;
/// assert!((image[0] as f64 - 4.0 * std::f64::consts::PI).abs() < 1e-5); // ∫ 1 dω
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn brute_force_env(
    iai: &IaiReader,
    env: &EnvMap,
    rotation: f64,
    sampling: Sampling,
) -> Result<Vec<f32>> {
    let on = BruteGrid::for_build(iai.header(), &BuildOptions::default())?;
    brute_force_env_on(iai, env, rotation, sampling, &on)
}

/// The grid brute force samples the lighting on, and how an `.iai` not on that grid is resampled onto it: what
/// lightmap construction used, so that brute force is the exact reference of a full-coefficient relight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BruteGrid {
    /// The grid: the Haar grid or the SH quadrature grid.
    pub grid: Grid,
    /// The resampling of captures not on `grid` (maximum angle and reconstruction).
    pub resample: ResampleOptions,
}

impl BruteGrid {
    /// What [`build_lightmaps`](crate::build_lightmaps) with `options` uses for an `.iai` with `header`.
    ///
    /// # Errors
    /// As [`BuildOptions::basis_and_grid`].
    pub fn for_build(header: &IaiHeader, options: &BuildOptions) -> Result<BruteGrid> {
        let (_, grid) = options.basis_and_grid(&header.directions)?;
        Ok(BruteGrid { grid, resample: options.resample })
    }

    /// What the lightmaps described by `lmap` were built with from `iai`: their grid (from the basis, or the
    /// SH `quadrature` key), the resampling's maximum angle (the `resample_max_angle_deg` key; the
    /// automatic angle if the recorded value is the automatic one, so no rounding of the record enters) and its
    /// reconstruction (the `reconstruct` key; nearest if absent, as in files written before it existed).
    ///
    /// # Errors
    /// [`Error::Argument`] if the image sizes, masks or channel counts differ, or a recorded angle does not parse; as
    /// [`LightingBasis::from_lmap`], [`Reconstruction::parse`] and [`Resampling::for_iai`].
    pub fn like_lmap(iai: &IaiReader, lmap: &LmapHeader) -> Result<BruteGrid> {
        let h = iai.header();
        if (h.width, h.height, h.channels) != (lmap.width, lmap.height, lmap.channels)
            || h.mask != lmap.mask
        {
            return Err(Error::argument(format!(
                "the lightmaps are {}x{} with {} channel(s) and {} covered pixels, the .iai {}x{} with {} and {}",
                lmap.width,
                lmap.height,
                lmap.channels.count(),
                lmap.covered_pixels(),
                h.width,
                h.height,
                h.channels.count(),
                h.covered_pixels()
            )));
        }
        let grid = LightingBasis::from_lmap(lmap)?.grid();
        // The maximum angle's automatic value does not depend on the reconstruction.
        let max_angle = match lmap.metadata.get(RESAMPLE_MAX_ANGLE_KEY) {
            None => None,
            Some(recorded) => {
                let auto = Resampling::for_iai(iai, &grid, &ResampleOptions::default())?;
                if format_max_angle(auto.report().max_angle) == *recorded {
                    None
                } else {
                    let deg: f64 =
                        recorded.parse().ok().filter(|d: &f64| d.is_finite()).ok_or_else(|| {
                            Error::argument(format!(
                                "{RESAMPLE_MAX_ANGLE_KEY} = {recorded:?} is not an angle"
                            ))
                        })?;
                    Some(deg.to_radians())
                }
            }
        };
        let reconstruct = Reconstruction::from_metadata(&lmap.metadata)?;
        Ok(BruteGrid { grid, resample: ResampleOptions { max_angle, reconstruct } })
    }
}

/// Relights `iai` by eq. 3 under `env` turned by `rotation` about +z, with the lighting sampled on `on.grid`: on
/// the `.iai`'s own grid the sum is over its lights; otherwise each texel's Lᵢ ΔΩᵢ goes to the capture (or grid
/// texel) nearest it by [`Resampling::for_iai`] with `on.resample`, or under an interpolating reconstruction W
/// capture j gets Σₜ Wₜⱼ Lₜ ΔΩₜ ([`Resampling::capture_weights`]); dark texels contribute nothing. With
/// [`BruteGrid::for_build`] or [`BruteGrid::like_lmap`] this equals the full-coefficient relight of those
/// lightmaps.
///
/// # Errors
/// As [`GridSampler::new`], [`Resampling::for_iai`] and [`brute_force_into`].
pub fn brute_force_env_on(
    iai: &IaiReader,
    env: &EnvMap,
    rotation: f64,
    sampling: Sampling,
    on: &BruteGrid,
) -> Result<Vec<f32>> {
    let grid = on.grid;
    let radiance = GridSampler::new(grid, env, sampling)?.sample(rotation)?;
    let texel_weights = quadrature_weights(&grid, &radiance)?;
    if Grid::from_direction_source(&iai.header().directions) == Some(grid) {
        return brute_force(iai, &texel_weights);
    }
    let resampling = Resampling::for_iai(iai, &grid, &on.resample)?;
    brute_force(iai, &resampling.capture_weights(&texel_weights))
}

#[cfg(test)]
mod tests;
