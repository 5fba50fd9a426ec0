//! Sampling an environment map onto a grid: the radiance Lᵢ of every texel, point-sampled or area-averaged, for
//! any rotation of the environment about +z.
//!
//! Three samplers behind one [`GridSampler`]: `directions` (point and supersampled lookups, with a precomputed
//! fast path for lat-long maps), `area` (the exact box integral of a lat-long map over each texel) and the
//! shared `rotation` helpers.

mod area;
mod directions;
mod huge;
mod rotation;

use std::fmt;
use std::str::FromStr;

use glam::DVec3;
use iai_io::EnvMap;

use crate::error::{Error, Result};
use crate::grid::{Grid, SphereGrid};
use area::LatLongArea;
use directions::{Directions, LatLongBilinear};
use rotation::rotate_z;

/// How the radiance Lᵢ of texel i is taken from the environment.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Sampling {
    /// The environment at the texel centre (bilinear in the map), as the seed paper does. Aliases small bright
    /// features: a sun between texel centres is missed, one on a centre counts as the whole texel.
    Point,
    /// The average over S×S sub-texels: the centres of the grid refined S times (each texel is exactly the union
    /// of its sub-texels, in both mappings), each weighted by its exact solid angle (all equal on the isocube).
    /// Works for every map layout and for analytic lighting.
    Supersample {
        /// Sub-texels per side, 1..=64 (1 is [`Sampling::Point`]).
        per_side: u32,
    },
    /// The default: the average of the environment over each texel. For lat-long maps whose orientation is a
    /// rotation about z (every map read with default options), the map, as a box function per pixel, is
    /// integrated over each texel's region by prefix sums along rows, and divided by the region's solid angle.
    /// Regions are resolved below a pixel: boundaries of constant latitude exactly; others where they cross the
    /// centre line of each band (a row, cut at those latitudes, in 1 sub-band on the isocube and 4 on the other
    /// grids, the cube map's boundaries running nearly along rows over much of each face) — exact to second order where a
    /// boundary crosses a sub-band within one pixel, within half a sub-band elsewhere. No aliasing (a sun smaller
    /// than a texel counts with its true power, and the map's total power is kept for every rotation), a constant
    /// map is exact, and a rotation about z is a shift along the rows: a frame costs one prefix lookup per run of
    /// one texel along a band, and bands with the same runs (the isocube's whole equatorial zone, between
    /// meridians and circles of latitude) are merged first, so such a texel costs one lookup. Maps with more than
    /// 64·N columns are first reduced by 2×2 averaging with solid-angle weights (power kept exactly) to between
    /// 32·N and 64·N columns, at least 8 pixels across a texel (N of the six-face grid with as many texels, on
    /// the octahedral square and HEALPix). A texel without a pixel (maps much coarser than the grid) is
    /// point-sampled. Every grid is integrated this way; other layouts, other orientations and analytic
    /// lighting use `Supersample { per_side: AREA_FALLBACK_PER_SIDE }`, so `Area` works for every map.
    #[default]
    Area,
}

/// The supersampling rate [`Sampling::Area`] falls back to where it cannot integrate exactly.
pub const AREA_FALLBACK_PER_SIDE: u32 = 8;

impl fmt::Display for Sampling {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Sampling::Point => f.write_str("point"),
            Sampling::Supersample { per_side } => write!(f, "supersample:{per_side}"),
            Sampling::Area => f.write_str("area"),
        }
    }
}

impl FromStr for Sampling {
    type Err = Error;

    /// `point`, `area` or `supersample:S`.
    fn from_str(s: &str) -> Result<Sampling> {
        match s.to_ascii_lowercase().as_str() {
            "point" => Ok(Sampling::Point),
            "area" => Ok(Sampling::Area),
            other => match other.strip_prefix("supersample:").map(str::parse::<u32>) {
                Some(Ok(per_side)) if (1..=64).contains(&per_side) => {
                    Ok(Sampling::Supersample { per_side })
                }
                _ => Err(Error::argument(format!(
                    "unknown sampling {s:?} (expected point, area or supersample:1..=64)"
                ))),
            },
        }
    }
}

/// Samples one environment map onto one grid, for any rotation of the environment about +z.
///
/// Everything static is precomputed by [`GridSampler::new`] (sample directions, their map coordinates, prefix
/// sums of the map's rows), so a frame of a sequence costs only the lookups.
///
/// Rotation convention (ARCHITECTURE.md): rotation α turns the map about +z, a feature at longitude φ moves to
/// φ + α, L_α(ω) = L(R_z(−α) ω), as `iai_io::Orientation::rotation_z(α)` and the capture's controls.
///
/// # Examples
/// ```
/// use relight::{Grid, GridSampler, Sampling};
/// use iai_io::{EnvLayout, EnvMap, Orientation};
/// let sky = EnvMap::from_fn(EnvLayout::LatLong, 64, 32, Orientation::IDENTITY, |d| [1.0, 0.5, d[2].max(0.0) as f32])?;
/// let sampler = GridSampler::new(Grid::isocube(4)?, &sky, Sampling::Area)?;
/// let radiance = sampler.sample(0.3)?; // 96 texels, rotated by 0.3 rad
/// assert!(radiance.iter().all(|l| (l[0] - 1.0).abs() < 1e-12 && (l[1] - 0.5).abs() < 1e-12));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone)]
pub struct GridSampler {
    grid: Grid,
    sampling: Sampling,
    method: Method,
}

impl fmt::Debug for GridSampler {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("GridSampler")
            .field("grid", &self.grid)
            .field("sampling", &self.sampling)
            .field("keeps_map", &self.env().is_some())
            .field("exact_area", &self.is_exact_area())
            .finish()
    }
}

/// How a sampler samples, with what it keeps of the map: the lat-long tables hold what they need of it (copied
/// and arranged once at setup), so only the generic lookups, and the area tables of a map too coarse for some
/// texels (point-sampled), keep the map itself.
#[derive(Clone)]
enum Method {
    Directions(Directions, EnvMap),
    Bilinear(Box<LatLongBilinear>),
    LatLong(Box<LatLongArea>, Option<EnvMap>),
}

impl GridSampler {
    /// Prepares sampling `env` onto `grid` with `sampling` (what the sampler needs of the map is copied: its
    /// tables for lat-long maps, else the map).
    ///
    /// # Errors
    /// [`Error::Argument`] for a supersampling rate outside 1..=64; [`Error::Resolution`] if the refined grid
    /// exceeds the mappings' limit.
    pub fn new(grid: Grid, env: &EnvMap, sampling: Sampling) -> Result<GridSampler> {
        let directions = |per_side: u32| -> Result<Method> {
            let dirs = Directions::new(&grid, per_side)?;
            Ok(match LatLongBilinear::new(&dirs, env) {
                Some(table) => Method::Bilinear(Box::new(table)),
                None => Method::Directions(dirs, env.clone()),
            })
        };
        let method = match sampling {
            Sampling::Point => directions(1)?,
            Sampling::Supersample { per_side } => directions(per_side)?,
            Sampling::Area => match LatLongArea::new(&grid, env) {
                Some(table) => {
                    let keep = (!table.point_texels.is_empty()).then(|| env.clone());
                    Method::LatLong(Box::new(table), keep)
                }
                None => directions(AREA_FALLBACK_PER_SIDE)?,
            },
        };
        Ok(GridSampler { grid, sampling, method })
    }

    /// The grid.
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// The sampling mode asked for.
    pub fn sampling(&self) -> Sampling {
        self.sampling
    }

    /// The environment map, where the sampler keeps it: for the generic lookups (maps other than lat-long,
    /// orientations other than a turn about z, supersampling without the lat-long table) and for area sampling of
    /// a map so coarse that some texels hold no pixel. `None` where its tables hold all it needs (a 2048×1024 RGB
    /// f32 map is 25 MB, whose copy was a fifth of a new map's setup).
    pub fn env(&self) -> Option<&EnvMap> {
        match &self.method {
            Method::Directions(_, env) => Some(env),
            Method::LatLong(_, env) => env.as_ref(),
            Method::Bilinear(_) => None,
        }
    }

    /// Whether the exact lat-long area integration is in use (see [`Sampling::Area`]).
    pub fn is_exact_area(&self) -> bool {
        matches!(self.method, Method::LatLong(..))
    }

    /// What a frame of the exact lat-long area integration touches (`None` for the other methods): its cost
    /// model, for benchmarks and capacity planning.
    pub fn area_cost(&self) -> Option<AreaCost> {
        match &self.method {
            Method::LatLong(table, _) => Some(table.cost()),
            _ => None,
        }
    }

    /// The radiance Lᵢ of every texel (RGB, the map's units, f64) for the environment rotated by `rotation`
    /// radians about +z, into `out` (one entry per texel).
    ///
    /// # Errors
    /// [`Error::Argument`] if `out.len()` is not the texel count or `rotation` is not finite;
    /// [`Error::NonFinite`] naming the texel if a value is not finite (impossible for maps `iai-io` accepts, but
    /// checked).
    pub fn sample_into(&self, rotation: f64, out: &mut [[f64; 3]]) -> Result<()> {
        check_out(&self.grid, rotation, out)?;
        match &self.method {
            Method::LatLong(table, env) => table.sample(env.as_ref(), rotation, out),
            Method::Bilinear(table) => table.sample(rotation, out),
            Method::Directions(dirs, env) => {
                let (s, c) = (-rotation).sin_cos();
                dirs.sample(out, &|d| env.radiance(rotate_z(d, s, c).to_array()).map(f64::from));
            }
        }
        check_finite(out)
    }

    /// [`GridSampler::sample_into`] into a new vector.
    ///
    /// # Errors
    /// As [`GridSampler::sample_into`].
    pub fn sample(&self, rotation: f64) -> Result<Vec<[f64; 3]>> {
        let mut out = vec![[0.0; 3]; self.grid.texel_count()];
        self.sample_into(rotation, &mut out)?;
        Ok(out)
    }
}

/// The per-frame work of [`Sampling::Area`] on a lat-long map (see [`GridSampler::area_cost`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AreaCost {
    /// Prefix lookups per frame: one per run plus one per band; each reads two consecutive RGB f64 entries
    /// (48 bytes) of its table and adds three products into a texel's accumulator.
    pub lookups: usize,
    /// Bands (merged) a frame walks.
    pub bands: usize,
    /// Bytes of the prefix tables (RGB f64 per column and table): what a frame's lookups are spread over.
    pub table_bytes: usize,
}

/// Samples analytic lighting `radiance(unit world direction) → RGB` onto `grid`: what [`GridSampler`] does for
/// a map. [`Sampling::Area`] means `Supersample { per_side: AREA_FALLBACK_PER_SIDE }` here. Rotate inside the
/// closure if needed.
///
/// # Errors
/// [`Error::Argument`] for a wrong `out` length or a bad supersampling rate; [`Error::NonFinite`] naming the
/// texel whose average is NaN or infinite.
///
/// # Examples
/// ```
/// use relight::{Grid, Sampling, SphereGrid, sample_fn};
/// let grid = Grid::cubemap(4)?;
/// let mut radiance = vec![[0.0; 3]; grid.texel_count()];
/// sample_fn(&grid, Sampling::Point, |d| [d.z.max(0.0); 3], &mut radiance)?;
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn sample_fn(
    grid: &Grid,
    sampling: Sampling,
    radiance: impl Fn(DVec3) -> [f64; 3] + Sync,
    out: &mut [[f64; 3]],
) -> Result<()> {
    check_out(grid, 0.0, out)?;
    let per_side = match sampling {
        Sampling::Point => 1,
        Sampling::Supersample { per_side } => per_side,
        Sampling::Area => AREA_FALLBACK_PER_SIDE,
    };
    Directions::new(grid, per_side)?.sample(out, &radiance);
    check_finite(out)
}

fn check_out(grid: &Grid, rotation: f64, out: &[[f64; 3]]) -> Result<()> {
    if out.len() != grid.texel_count() {
        return Err(Error::argument(format!(
            "{} radiance slots for {} texels",
            out.len(),
            grid.texel_count()
        )));
    }
    if !rotation.is_finite() {
        return Err(Error::argument(format!("rotation {rotation}")));
    }
    Ok(())
}

fn check_finite(out: &[[f64; 3]]) -> Result<()> {
    match out.iter().enumerate().find(|(_, l)| !l.iter().all(|v| v.is_finite())) {
        None => Ok(()),
        Some((t, l)) => {
            let (c, v) = l.iter().enumerate().find(|(_, v)| !v.is_finite()).expect("found");
            Err(Error::non_finite(format!("radiance of texel {t} channel {c}"), *v))
        }
    }
}

#[cfg(test)]
mod tests;
