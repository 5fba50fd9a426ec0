//! A dense, nearly uniform set of directions on the sphere (the spherical Fibonacci lattice), on which the
//! lighting approximations of different grids are compared at the same points (eq. 15 on a common set, in
//! [`metrics`](crate::metrics)).

use std::borrow::Cow;

use glam::DVec3;
use iai_io::EnvMap;
use rayon::prelude::*;

use crate::error::{Error, Result, check_finite_rgb};
use crate::grid::{Grid, SphereGrid};

/// `count` light directions of an RTI dome: the spherical Fibonacci lattice of the upper hemisphere, light i at
/// z = 1 − (i + ½)/count and azimuth i × the golden angle π(3 − √5) (evenly spread in solid angle, the lowest
/// light ½/count above the horizon), unit vectors in the world frame (z up).
///
/// ```
/// let dome = relight::dome_directions(49);
/// assert_eq!(dome.len(), 49);
/// assert!(dome.iter().all(|d| d[2] > 0.0));
/// ```
pub fn dome_directions(count: usize) -> Vec<[f32; 3]> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..count)
        .map(|i| {
            let z = 1.0 - (i as f64 + 0.5) / count as f64;
            let r = (1.0 - z * z).sqrt();
            let phi = golden * i as f64;
            [(r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32]
        })
        .collect()
}

/// A dense, nearly uniform set of directions (the spherical Fibonacci lattice) on which two grids' lighting
/// approximations are compared fairly: each grid's L̂ is evaluated at the same points (piecewise constant per
/// texel for Haar) and compared with the environment itself there.
///
/// Point j of n: z = 1 − (2j + 1)/n, φ = 2π·j·(1 − 1/ϕ) (the golden angle), ϕ the golden ratio; each point
/// represents the solid angle 4π/n.
#[derive(Clone, Debug, PartialEq)]
pub struct DenseSet {
    dirs: Vec<DVec3>,
    texels: Vec<(Grid, Vec<u32>)>,
}

impl DenseSet {
    /// The Fibonacci lattice of `count` directions.
    ///
    /// # Errors
    /// [`Error::Argument`] if `count` is 0.
    pub fn fibonacci(count: usize) -> Result<DenseSet> {
        if count == 0 {
            return Err(Error::argument("a dense set needs at least one direction"));
        }
        let golden_angle = std::f64::consts::TAU * (1.0 - 2.0 / (1.0 + 5f64.sqrt()));
        let n = count as f64;
        let dirs = (0..count)
            .map(|j| {
                let z = 1.0 - (2 * j + 1) as f64 / n;
                let r = ((1.0 - z) * (1.0 + z)).max(0.0).sqrt();
                let (s, c) = (golden_angle * j as f64).sin_cos();
                DVec3::new(r * c, r * s, z)
            })
            .collect();
        Ok(DenseSet { dirs, texels: Vec::new() })
    }

    /// Caches the texel of every direction on `grid`, so [`DenseSet::texels`] does not recompute it.
    pub fn with_grid(mut self, grid: &Grid) -> DenseSet {
        if !self.texels.iter().any(|(g, _)| g == grid) {
            let t = self.compute_texels(grid);
            self.texels.push((*grid, t));
        }
        self
    }

    /// The directions (unit vectors).
    pub fn dirs(&self) -> &[DVec3] {
        &self.dirs
    }

    /// The number of directions.
    pub fn len(&self) -> usize {
        self.dirs.len()
    }

    /// Always `false`.
    pub fn is_empty(&self) -> bool {
        self.dirs.is_empty()
    }

    /// The texel of `grid` containing each direction (cached by [`DenseSet::with_grid`], else computed).
    pub fn texels(&self, grid: &Grid) -> Cow<'_, [u32]> {
        match self.texels.iter().find(|(g, _)| g == grid) {
            Some((_, t)) => Cow::Borrowed(t),
            None => Cow::Owned(self.compute_texels(grid)),
        }
    }

    fn compute_texels(&self, grid: &Grid) -> Vec<u32> {
        self.dirs.par_iter().map(|&d| grid.texel_index(d) as u32).collect()
    }

    /// The environment's radiance at every direction, `env` rotated by `rotation` radians about +z
    /// (L(R_z(−α)ω), bilinear in the map), into `out`: the reference of [`lighting_error_dense`](crate::metrics::lighting_error_dense).
    ///
    /// # Errors
    /// [`Error::Argument`] for a wrong `out` length; [`Error::NonFinite`] for a non-finite radiance.
    pub fn sample_env(&self, env: &EnvMap, rotation: f64, out: &mut [[f64; 3]]) -> Result<()> {
        if out.len() != self.len() {
            return Err(Error::argument(format!(
                "{} slots for {} directions",
                out.len(),
                self.len()
            )));
        }
        let (s, c) = (-rotation).sin_cos();
        out.par_iter_mut().zip(&self.dirs).for_each(|(o, d)| {
            let r = [c * d.x - s * d.y, s * d.x + c * d.y, d.z];
            *o = env.radiance(r).map(f64::from);
        });
        check_finite_rgb(out, "environment radiance at dense direction")
    }
}

#[cfg(test)]
mod tests;
