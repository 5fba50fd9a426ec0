//! Resampling an IAI captured under arbitrary light directions (light stages, RTI domes) onto a grid: by default
//! each texel takes the capture nearest its centre (the capture whose Voronoi cell contains the centre), the
//! light-stage practice; or each pixel's reflectance is interpolated (RBF) or fitted (HSH, PTM) between the
//! captures and sampled at the texel centres ([`Reconstruction`]). Texels farther than a maximum angle from every
//! capture stay dark (zero: no light measured) and are counted.

use std::path::Path;

use glam::DVec3;
use iai_io::{DirectionSource, IaiHeader, IaiReader, IaiWriter};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::grid::{Grid, SphereGrid};
use crate::reconstruct::{Reconstruction, linear_map};

/// The automatic maximum angle is this many times the median angle between a capture and its nearest neighbour.
pub const AUTO_MAX_ANGLE_FACTOR: f64 = 1.5;

/// At most this many captures are used to estimate the median nearest-neighbour angle (evenly strided).
const SPACING_SAMPLE: usize = 2048;

/// The `.lmap` metadata key holding the resampling's maximum angle in degrees, as [`format_max_angle`] writes it.
pub const RESAMPLE_MAX_ANGLE_KEY: &str = "resample_max_angle_deg";

/// The maximum angle (radians) as recorded under [`RESAMPLE_MAX_ANGLE_KEY`]: degrees with 4 decimals.
pub fn format_max_angle(max_angle: f64) -> String {
    format!("{:.4}", max_angle.to_degrees())
}

/// Options of [`Resampling::new`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ResampleOptions {
    /// Texels whose centre is farther than this angle (radians) from every capture stay dark (zero transport).
    /// `None`: [`AUTO_MAX_ANGLE_FACTOR`] × the median angle from a capture to its nearest other capture (π for
    /// a single capture), so a hemisphere dome leaves the lower hemisphere dark but no texel between its lights.
    pub max_angle: Option<f64>,
    /// How the reflectance between captures is reconstructed (nearest by default).
    pub reconstruct: Reconstruction,
}

/// What resampling did; copied into `.lmap` metadata by lightmap construction so `relight info` can show it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResampleReport {
    /// The number of captured directions.
    pub captures: usize,
    /// The number of grid texels M.
    pub texels: usize,
    /// Texels farther than `max_angle` from every capture (left dark).
    pub dark_texels: usize,
    /// Captures no texel took (e.g. several captures inside one texel).
    pub unused_captures: usize,
    /// The maximum angle used (radians).
    pub max_angle: f64,
    /// The median angle from a capture to its nearest other capture (radians; π for one capture).
    pub median_spacing: f64,
    /// The largest angle from a lit texel's centre to its capture (radians).
    pub largest_distance: f64,
    /// The reconstruction between captures.
    pub reconstruct: Reconstruction,
}

/// A map from grid texels to captured directions, and what it left dark: the nearest capture of each texel, and
/// for an interpolating [`Reconstruction`] the linear map W (texels × captures) applied to every pixel's values.
///
/// # Examples
/// ```
/// use relight::{Grid, ResampleOptions, Resampling, SphereGrid};
/// let grid = Grid::isocube(4)?;
/// // Two lights: zenith and 30° above the horizon towards +x.
/// let lights = [[0.0, 0.0, 1.0], [0.866, 0.0, 0.5]];
/// let r = Resampling::nearest(&grid, &lights, &ResampleOptions { max_angle: Some(0.6), ..Default::default() })?;
/// assert!(r.report().dark_texels > 0);
/// assert_eq!(r.source(grid.texel_index(glam::DVec3::Z)), Some(0));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Resampling {
    grid: Grid,
    captures: usize,
    source: Vec<u32>,
    /// W, row-major (texels × captures, f64) and transposed in f32 (captures × texels) for the tile product;
    /// `None` for nearest.
    map: Option<(Vec<f64>, Vec<f32>)>,
    report: ResampleReport,
}

const DARK: u32 = u32::MAX;

fn angle(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b))
}

impl Resampling {
    /// The resampling of captures at `directions` (unit vectors, world frame) onto `grid` with
    /// `options.reconstruct`: [`Resampling::nearest`], plus for another reconstruction its map W (texels farther
    /// than the maximum angle, and for HSH and PTM texels below the horizon, are zero rows).
    ///
    /// # Errors
    /// As [`Resampling::nearest`]; [`Error::Argument`] for captures that cannot determine the reconstruction
    /// (fewer than a fit's functions, more than [`MAX_INTERPOLATED_CAPTURES`](crate::MAX_INTERPOLATED_CAPTURES),
    /// below the horizon for HSH or PTM, or a singular system).
    pub fn new(
        grid: &Grid,
        directions: &[[f32; 3]],
        options: &ResampleOptions,
    ) -> Result<Resampling> {
        let mut r = Resampling::nearest(grid, directions, options)?;
        let mode = options.reconstruct;
        if mode == Reconstruction::Nearest {
            return Ok(r);
        }
        let captures: Vec<DVec3> = directions
            .iter()
            .map(|d| DVec3::new(d[0] as f64, d[1] as f64, d[2] as f64).normalize())
            .collect();
        let targets = grid.centers();
        let lit: Vec<bool> = (0..grid.texel_count())
            .map(|t| r.source[t] != DARK && !(mode.is_hemispherical() && targets[t].z < 0.0))
            .collect();
        let w = linear_map(mode, &captures, &targets, &lit, r.report.median_spacing)?;
        if let Some(i) = w.iter().position(|v| !v.is_finite()) {
            return Err(Error::non_finite(format!("{mode} map entry {i}"), w[i]));
        }
        let (m, mc) = (grid.texel_count(), captures.len());
        let mut wt = vec![0.0f32; m * mc];
        for (t, row) in w.chunks_exact(mc).enumerate() {
            for (j, &v) in row.iter().enumerate() {
                wt[j * m + t] = v as f32;
            }
        }
        let dark = lit.iter().filter(|l| !**l).count();
        r.report.dark_texels = dark;
        r.report.reconstruct = mode;
        r.map = Some((w, wt));
        Ok(r)
    }

    /// Maps every texel of `grid` to the capture in `directions` (unit vectors, world frame) nearest its centre:
    /// largest dot product, ties to the smaller capture index. O(M · captures), parallel. Ignores
    /// `options.reconstruct` ([`Resampling::new`] honours it).
    ///
    /// # Errors
    /// [`Error::Argument`] for an empty, zero or non-finite direction list, or a maximum angle that is not in
    /// (0, π].
    pub fn nearest(
        grid: &Grid,
        directions: &[[f32; 3]],
        options: &ResampleOptions,
    ) -> Result<Resampling> {
        if directions.is_empty() || directions.len() >= DARK as usize {
            return Err(Error::argument(format!("{} capture directions", directions.len())));
        }
        let mut dirs = Vec::with_capacity(directions.len());
        for (j, d) in directions.iter().enumerate() {
            let v = DVec3::new(d[0] as f64, d[1] as f64, d[2] as f64);
            dirs.push(v.try_normalize().ok_or_else(|| {
                Error::argument(format!("capture direction {j} {d:?} is zero or not finite"))
            })?);
        }
        let median_spacing = median_spacing(&dirs);
        let max_angle = match options.max_angle {
            Some(a) if a > 0.0 && a <= std::f64::consts::PI => a,
            Some(a) => return Err(Error::argument(format!("maximum angle {a} rad not in (0, π]"))),
            None => (AUTO_MAX_ANGLE_FACTOR * median_spacing).min(std::f64::consts::PI),
        };
        let nearest: Vec<(u32, f64)> = (0..grid.texel_count())
            .into_par_iter()
            .map(|t| {
                let c = grid.texel_center(t);
                let (mut best, mut best_dot) = (0usize, f64::NEG_INFINITY);
                for (j, d) in dirs.iter().enumerate() {
                    let dot = c.dot(*d);
                    if dot > best_dot {
                        (best, best_dot) = (j, dot);
                    }
                }
                (best as u32, angle(c, dirs[best]))
            })
            .collect();
        let mut used = vec![false; dirs.len()];
        let (mut dark, mut largest) = (0, 0.0f64);
        let source = nearest
            .iter()
            .map(|&(j, a)| {
                if a > max_angle {
                    dark += 1;
                    DARK
                } else {
                    used[j as usize] = true;
                    largest = largest.max(a);
                    j
                }
            })
            .collect();
        let report = ResampleReport {
            captures: dirs.len(),
            texels: grid.texel_count(),
            dark_texels: dark,
            unused_captures: used.iter().filter(|u| !**u).count(),
            max_angle,
            median_spacing,
            largest_distance: largest,
            reconstruct: Reconstruction::Nearest,
        };
        Ok(Resampling { grid: *grid, captures: dirs.len(), source, map: None, report })
    }

    /// The resampling of `iai`'s directions onto `grid`: explicit directions, or the texel centres of the grid
    /// the IAI was captured on (a grid IAI resampled onto another grid).
    ///
    /// # Errors
    /// As [`Resampling::new`].
    pub fn for_iai(iai: &IaiReader, grid: &Grid, options: &ResampleOptions) -> Result<Resampling> {
        let dirs: Vec<[f32; 3]> = match &iai.header().directions {
            DirectionSource::Explicit(d) => d.clone(),
            other => {
                let g = Grid::from_direction_source(other).ok_or_else(|| Error::Unsupported {
                    what: format!("direction source {other:?}"),
                })?;
                g.centers().iter().map(|c| c.as_vec3().to_array()).collect()
            }
        };
        Resampling::new(grid, &dirs, options)
    }

    /// The grid.
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// The number of captured directions.
    pub fn captures(&self) -> usize {
        self.captures
    }

    /// The capture nearest texel `texel`'s centre (the one it takes under nearest reconstruction), `None` if
    /// the texel is farther than the maximum angle from every capture.
    ///
    /// # Panics
    /// If `texel` is out of range.
    pub fn source(&self, texel: usize) -> Option<usize> {
        let s = self.source[texel];
        (s != DARK).then_some(s as usize)
    }

    /// What resampling did.
    pub fn report(&self) -> &ResampleReport {
        &self.report
    }

    /// The reconstruction.
    pub fn reconstruction(&self) -> Reconstruction {
        self.report.reconstruct
    }

    /// Entry (texel, capture) of the map W from captured values to grid values: 0 or 1 under nearest.
    ///
    /// # Panics
    /// If `texel` or `capture` is out of range.
    pub fn weight(&self, texel: usize, capture: usize) -> f64 {
        assert!(capture < self.captures, "capture {capture} of {}", self.captures);
        match &self.map {
            Some((w, _)) => w[texel * self.captures + capture],
            None => f64::from(u8::from(self.source[texel] == capture as u32)),
        }
    }

    /// Expands rows of captured values (`captured`: rows of `captures()` values, one per capture) into rows of
    /// grid values (`out`: rows of M values, dark texels 0): out = captured · Wᵀ, a copy under nearest, an f32
    /// matrix product (ndarray) otherwise.
    ///
    /// # Panics
    /// If the lengths do not describe the same number of rows.
    pub fn apply(&self, captured: &[f32], out: &mut [f32]) {
        let (mc, m) = (self.captures, self.source.len());
        assert!(
            captured.len().is_multiple_of(mc) && out.len() == captured.len() / mc * m,
            "rows of {mc} captured values into rows of {m}"
        );
        if let Some((_, wt)) = &self.map {
            let rows = captured.len() / mc;
            let a = ndarray::ArrayView2::from_shape((rows, mc), captured).expect("tile shape");
            let w = ndarray::ArrayView2::from_shape((mc, m), &wt[..]).expect("map shape");
            let mut c = ndarray::ArrayViewMut2::from_shape((rows, m), out).expect("output shape");
            ndarray::linalg::general_mat_mul(1.0, &a, &w, 0.0, &mut c);
            return;
        }
        for (row_in, row_out) in captured.chunks_exact(mc).zip(out.chunks_exact_mut(m)) {
            for (o, &s) in row_out.iter_mut().zip(&self.source) {
                *o = if s == DARK { 0.0 } else { row_in[s as usize] };
            }
        }
    }

    /// Per-capture weights of per-texel weights: vⱼ = Σₜ Wₜⱼ wₜ (RGB), so Σⱼ Pⱼ vⱼ = Σₜ (W P)ₜ wₜ. Brute force
    /// uses it with wₜ = Lₜ ΔΩₜ to sum the reconstruction's relit image straight from the captures. Summed in
    /// f64 in texel order.
    ///
    /// # Panics
    /// If `texel_weights.len()` is not the texel count.
    pub fn capture_weights(&self, texel_weights: &[[f64; 3]]) -> Vec<[f64; 3]> {
        assert_eq!(texel_weights.len(), self.source.len(), "one weight per texel");
        let mut weights = vec![[0.0; 3]; self.captures];
        match &self.map {
            None => {
                for (t, w) in texel_weights.iter().enumerate() {
                    if let Some(j) = self.source(t) {
                        for c in 0..3 {
                            weights[j][c] += w[c];
                        }
                    }
                }
            }
            Some((map, _)) => {
                for (row, w) in map.chunks_exact(self.captures).zip(texel_weights) {
                    for (v, &x) in weights.iter_mut().zip(row) {
                        for c in 0..3 {
                            v[c] += x * w[c];
                        }
                    }
                }
            }
        }
        weights
    }

    /// The metadata entries lightmap construction records (`resample`, `resample_captures`,
    /// `resample_dark_texels`, `resample_max_angle_deg`, and `reconstruct` unless it is nearest, so files of
    /// nearest resampling are as before).
    pub fn metadata(&self) -> Vec<(String, String)> {
        let r = &self.report;
        let mut entries = vec![
            ("resample".into(), format!("{} onto {}", r.reconstruct, self.grid.name())),
            ("resample_captures".into(), r.captures.to_string()),
            ("resample_dark_texels".into(), r.dark_texels.to_string()),
            (RESAMPLE_MAX_ANGLE_KEY.into(), format_max_angle(r.max_angle)),
        ];
        if r.reconstruct != Reconstruction::Nearest {
            entries.push((Reconstruction::METADATA_KEY.into(), r.reconstruct.name()));
        }
        entries
    }
}

/// The median angle from a capture to its nearest other capture over an even stride of at most
/// `SPACING_SAMPLE` captures; π for a single capture.
fn median_spacing(dirs: &[DVec3]) -> f64 {
    if dirs.len() < 2 {
        return std::f64::consts::PI;
    }
    let stride = dirs.len().div_ceil(SPACING_SAMPLE);
    let sample: Vec<usize> = (0..dirs.len()).step_by(stride).collect();
    let mut nn: Vec<f64> = sample
        .par_iter()
        .map(|&i| {
            let (mut best, mut best_dot) = (usize::MAX, f64::NEG_INFINITY);
            for (j, d) in dirs.iter().enumerate() {
                let dot = dirs[i].dot(*d);
                if j != i && dot > best_dot {
                    (best, best_dot) = (j, dot);
                }
            }
            angle(dirs[i], dirs[best])
        })
        .collect();
    nn.sort_by(f64::total_cmp);
    nn[nn.len() / 2]
}

/// Writes `iai` resampled onto `grid` as a new grid `.iai` at `path` (atomically, through `iai-io`): reference
/// image i is the capture texel i takes, or zeros for a dark texel. Metadata is copied, plus the entries of
/// [`Resampling::metadata`].
///
/// # Errors
/// As [`Resampling::for_iai`]; [`Error::Unsupported`] for a reconstruction other than nearest (resample while
/// building lightmaps instead); file errors of `iai-io`, among them a payload that fails verification (checked
/// once per reader, [`IaiReader::verify_once`]).
pub fn resample_iai(
    iai: &IaiReader,
    grid: &Grid,
    options: &ResampleOptions,
    path: impl AsRef<Path>,
) -> Result<ResampleReport> {
    if options.reconstruct != Reconstruction::Nearest {
        return Err(Error::Unsupported {
            what: format!(
                "writing a {} resampled .iai (build lightmaps with it instead)",
                options.reconstruct
            ),
        });
    }
    iai.verify_once()?;
    let resampling = Resampling::for_iai(iai, grid, options)?;
    let src = iai.header();
    let mut header = IaiHeader { directions: grid.direction_source(), ..src.clone() };
    header.metadata.extend(resampling.metadata());
    let mut writer = IaiWriter::create(path, &header)?;
    let samples = src.samples_per_image();
    let (mut image, zeros) = (vec![0.0f32; samples], vec![0.0f32; samples]);
    for t in 0..grid.texel_count() {
        match resampling.source(t) {
            Some(j) => {
                iai.read_image_into(j, &mut image)?;
                writer.write_image(&image)?;
            }
            None => writer.write_image(&zeros)?,
        }
    }
    writer.finish()?;
    Ok(resampling.report)
}

#[cfg(test)]
mod tests;
