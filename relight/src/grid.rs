//! The spherical grids the lighting is sampled on: the isocube, the cube map, the octahedral square and HEALPix
//! behind one trait and one value.

use std::fmt;
use std::str::FromStr;

use cubemap::Cubemap;
use glam::{DVec2, DVec3};
use iai_io::{Basis, DirectionSource, PcaGrid};
use isocube::Isocube;

use crate::error::{Error, Result};
use crate::healpix::Healpix;
use crate::octahedral::Octahedral;

/// A spherical grid of F faces of N×N texels (F = 6 on the isocube and the cube map, 1 on the octahedral square,
/// 12 on HEALPix):
/// what lighting projection, lightmap construction and the error metrics need of a mapping.
///
/// Implemented for [`Isocube`], [`Cubemap`], [`Octahedral`], [`Healpix`] and [`Grid`] (the runtime choice of them). Texel index
/// `face·N² + row·N + column` with the column along u (`i`) and the row along v (`j`), as in the mapping crates;
/// the wavelet coefficient k of the same number lives on the same face (see [`WaveletBasis`](crate::WaveletBasis)).
pub trait SphereGrid {
    /// N, texels along each side of a face.
    fn n(&self) -> u32;

    /// The number of faces F: 6 unless a grid says otherwise.
    fn face_count(&self) -> usize {
        6
    }

    /// The number of texels M = F·N².
    fn texel_count(&self) -> usize {
        self.face_count() * self.n() as usize * self.n() as usize
    }

    /// The index of the texel containing `dir` (any length; zero and NaN map to +z as in the mapping crates).
    fn texel_index(&self, dir: DVec3) -> usize;

    /// The unit direction of texel `index`'s centre, the image of ((i + ½)/N, (j + ½)/N).
    ///
    /// # Panics
    /// If `index >= texel_count()`.
    fn texel_center(&self, index: usize) -> DVec3;

    /// The solid angle ΔΩ of texel `index` in steradians (exact: 4π/(6N²) on the isocube, 4π/N² on the octahedral
    /// square, 4π/(12N²) on HEALPix, two Van Oosterom–Strackee triangles on the cube map).
    ///
    /// # Panics
    /// If `index >= texel_count()`.
    fn texel_solid_angle(&self, index: usize) -> f64;

    /// The face (0..F) of `dir` and its face coordinates (u, v) ∈ [0, 1]², continuous across texels: texel
    /// (column, row) = (⌊uN⌋, ⌊vN⌋) clamped to 0..N (the mapping crates' `face_uv`). Zero and NaN map to +z.
    fn face_uv(&self, dir: DVec3) -> (u8, DVec2);

    /// The unit direction of face coordinates `uv` ∈ [0, 1]² on `face` (0..F): any point of a texel, for
    /// supersampling. `uv` is clamped.
    ///
    /// # Panics
    /// If `face >= F`.
    fn dir(&self, face: u8, uv: DVec2) -> DVec3;

    /// Which mapping this is.
    fn kind(&self) -> GridKind;

    /// The Haar basis on this grid as `.lmap` files name it (`IsoHaar { n }`, `CubeHaar { n }`, `OctaHaar { n }`
    /// or `HealpixHaar { nside }`).
    fn basis(&self) -> Basis {
        match self.kind() {
            GridKind::Isocube => Basis::IsoHaar { n: self.n() },
            GridKind::Cubemap => Basis::CubeHaar { n: self.n() },
            GridKind::Octahedral => Basis::OctaHaar { n: self.n() },
            GridKind::Healpix => Basis::HealpixHaar { nside: self.n() },
        }
    }

    /// The light directions of an `.iai` captured on this grid (`Isocube { n }` or `Cubemap { n }`; on the
    /// octahedral square and HEALPix, which `.iai` files do not name, their texel centres as `Explicit` directions
    /// in texel order, which lightmap construction resamples onto the grid by nearest capture, the identity).
    fn direction_source(&self) -> DirectionSource {
        match self.kind() {
            GridKind::Isocube => DirectionSource::Isocube { n: self.n() },
            GridKind::Cubemap => DirectionSource::Cubemap { n: self.n() },
            GridKind::Octahedral | GridKind::Healpix => DirectionSource::Explicit(
                (0..self.texel_count())
                    .map(|t| self.texel_center(t).as_vec3().to_array())
                    .collect(),
            ),
        }
    }
}

impl SphereGrid for Isocube {
    fn n(&self) -> u32 {
        Isocube::n(self)
    }

    fn texel_index(&self, dir: DVec3) -> usize {
        Isocube::texel_index(self, dir)
    }

    fn texel_center(&self, index: usize) -> DVec3 {
        Isocube::texel_center(self, self.texel_at(index))
    }

    fn texel_solid_angle(&self, index: usize) -> f64 {
        assert!(index < self.len(), "texel {index} out of range 0..{}", self.len());
        Isocube::texel_solid_angle(self)
    }

    fn face_uv(&self, dir: DVec3) -> (u8, DVec2) {
        Isocube::face_uv(self, dir)
    }

    fn dir(&self, face: u8, uv: DVec2) -> DVec3 {
        Isocube::dir(self, face, uv)
    }

    fn kind(&self) -> GridKind {
        GridKind::Isocube
    }
}

impl SphereGrid for Octahedral {
    fn n(&self) -> u32 {
        Octahedral::n(self)
    }

    fn face_count(&self) -> usize {
        1
    }

    fn texel_index(&self, dir: DVec3) -> usize {
        Octahedral::texel_index(self, dir)
    }

    fn texel_center(&self, index: usize) -> DVec3 {
        Octahedral::texel_center(self, index)
    }

    fn texel_solid_angle(&self, index: usize) -> f64 {
        assert!(index < self.len(), "texel {index} out of range 0..{}", self.len());
        Octahedral::texel_solid_angle(self)
    }

    fn face_uv(&self, dir: DVec3) -> (u8, DVec2) {
        (0, Octahedral::face_uv(self, dir))
    }

    fn dir(&self, face: u8, uv: DVec2) -> DVec3 {
        assert!(face == 0, "face {face} of the octahedral square's one");
        Octahedral::dir(self, uv)
    }

    fn kind(&self) -> GridKind {
        GridKind::Octahedral
    }
}

impl SphereGrid for Healpix {
    fn n(&self) -> u32 {
        Healpix::n(self)
    }

    fn face_count(&self) -> usize {
        crate::healpix::HEALPIX_FACES
    }

    fn texel_index(&self, dir: DVec3) -> usize {
        Healpix::texel_index(self, dir)
    }

    fn texel_center(&self, index: usize) -> DVec3 {
        Healpix::texel_center(self, index)
    }

    fn texel_solid_angle(&self, index: usize) -> f64 {
        assert!(index < self.len(), "texel {index} out of range 0..{}", self.len());
        Healpix::texel_solid_angle(self)
    }

    fn face_uv(&self, dir: DVec3) -> (u8, DVec2) {
        Healpix::face_uv(self, dir)
    }

    fn dir(&self, face: u8, uv: DVec2) -> DVec3 {
        Healpix::dir(self, face, uv)
    }

    fn kind(&self) -> GridKind {
        GridKind::Healpix
    }
}

impl SphereGrid for Cubemap {
    fn n(&self) -> u32 {
        Cubemap::n(self)
    }

    fn texel_index(&self, dir: DVec3) -> usize {
        Cubemap::texel_index(self, dir)
    }

    fn texel_center(&self, index: usize) -> DVec3 {
        Cubemap::texel_center(self, self.texel_at(index))
    }

    fn texel_solid_angle(&self, index: usize) -> f64 {
        Cubemap::texel_solid_angle(self, self.texel_at(index))
    }

    fn face_uv(&self, dir: DVec3) -> (u8, DVec2) {
        Cubemap::face_uv(self, dir)
    }

    fn dir(&self, face: u8, uv: DVec2) -> DVec3 {
        Cubemap::dir(self, face, uv)
    }

    fn kind(&self) -> GridKind {
        GridKind::Cubemap
    }
}

/// Which spherical mapping a grid uses; parses the command-line names.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GridKind {
    /// The equal-area isocube (IsoSW, the seed paper's basis).
    Isocube,
    /// The GPU cube map (CSW, Ng et al. 2003).
    Cubemap,
    /// The equal-area octahedral square (Clarberg 2008), one face (see [`Octahedral`]).
    Octahedral,
    /// The equal-area HEALPix grid (Górski et al. 2005), nested: 12 faces of Nside × Nside (see [`Healpix`]).
    Healpix,
}

impl GridKind {
    /// The two six-face grids of the paper, isocube first: what its experiments capture and compare.
    pub const ALL: [GridKind; 2] = [GridKind::Isocube, GridKind::Cubemap];

    /// Every kind: [`GridKind::ALL`] and then the octahedral square and HEALPix.
    pub const EVERY: [GridKind; 4] =
        [GridKind::Isocube, GridKind::Cubemap, GridKind::Octahedral, GridKind::Healpix];

    /// The command-line name of the Haar basis on this grid: `isohaar`, `cubehaar`, `octahaar` or
    /// `healpixhaar`.
    pub fn basis_name(self) -> &'static str {
        match self {
            GridKind::Isocube => "isohaar",
            GridKind::Cubemap => "cubehaar",
            GridKind::Octahedral => "octahaar",
            GridKind::Healpix => "healpixhaar",
        }
    }
}

impl fmt::Display for GridKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            GridKind::Isocube => "isocube",
            GridKind::Cubemap => "cubemap",
            GridKind::Octahedral => "octahedral",
            GridKind::Healpix => "healpix",
        })
    }
}

impl FromStr for GridKind {
    type Err = Error;

    /// Accepts `isohaar`, `isocube`, `iso`; `cubehaar`, `cubemap`, `cube`; `octahaar`, `octahedral`, `octa`; and
    /// `healpixhaar`, `healpix`, `hpx` (ASCII case-insensitive).
    fn from_str(s: &str) -> Result<GridKind> {
        match s.to_ascii_lowercase().as_str() {
            "isohaar" | "isocube" | "iso" => Ok(GridKind::Isocube),
            "cubehaar" | "cubemap" | "cube" => Ok(GridKind::Cubemap),
            "octahaar" | "octahedral" | "octa" => Ok(GridKind::Octahedral),
            "healpixhaar" | "healpix" | "hpx" => Ok(GridKind::Healpix),
            _ => Err(Error::argument(format!(
                "unknown grid {s:?} (expected isohaar, cubehaar, octahaar or healpixhaar)"
            ))),
        }
    }
}

/// A spherical grid chosen at run time: an isocube, a cube map, an octahedral square or a HEALPix grid of
/// resolution N.
///
/// A `Copy` value; all of the crate's functions take it. It implements [`SphereGrid`] by delegating to the
/// mapping crates.
///
/// # Examples
/// ```
/// use relight::{Grid, GridKind, SphereGrid};
/// let grid = Grid::new(GridKind::Cubemap, 32)?;
/// assert_eq!(grid.texel_count(), 6144);
/// let total: f64 = (0..grid.texel_count()).map(|t| grid.texel_solid_angle(t)).sum();
/// assert!((total - 4.0 * std::f64::consts::PI).abs() < 1e-12);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Grid {
    /// The isocube of resolution N.
    Isocube(Isocube),
    /// The cube map of resolution N.
    Cubemap(Cubemap),
    /// The octahedral square of N×N texels.
    Octahedral(Octahedral),
    /// HEALPix with Nside = N.
    Healpix(Healpix),
}

impl Grid {
    /// The grid of `kind` with N×N texels per face.
    ///
    /// # Errors
    /// [`Error::Resolution`] if `n` is 0 or above 2¹⁴ (the mapping crates' limit; 2¹³ on HEALPix).
    pub fn new(kind: GridKind, n: u32) -> Result<Grid> {
        let bad = || Error::Resolution { n, reason: "the mappings support 1..=16384" };
        Ok(match kind {
            GridKind::Isocube => Grid::Isocube(Isocube::new(n).map_err(|_| bad())?),
            GridKind::Cubemap => Grid::Cubemap(Cubemap::new(n).map_err(|_| bad())?),
            GridKind::Octahedral => Grid::Octahedral(Octahedral::new(n)?),
            GridKind::Healpix => Grid::Healpix(Healpix::new(n)?),
        })
    }

    /// The isocube of resolution `n`.
    ///
    /// # Errors
    /// As [`Grid::new`].
    pub fn isocube(n: u32) -> Result<Grid> {
        Grid::new(GridKind::Isocube, n)
    }

    /// The cube map of resolution `n`.
    ///
    /// # Errors
    /// As [`Grid::new`].
    pub fn cubemap(n: u32) -> Result<Grid> {
        Grid::new(GridKind::Cubemap, n)
    }

    /// The octahedral square of `n`×`n` texels.
    ///
    /// # Errors
    /// As [`Grid::new`].
    pub fn octahedral(n: u32) -> Result<Grid> {
        Grid::new(GridKind::Octahedral, n)
    }

    /// HEALPix with Nside = `nside`.
    ///
    /// # Errors
    /// As [`Grid::new`].
    pub fn healpix(nside: u32) -> Result<Grid> {
        Grid::new(GridKind::Healpix, nside)
    }

    /// The grid of a Haar or PCA basis (`IsoHaar`/`CubeHaar`/`OctaHaar`/`HealpixHaar`, `Pca`); `None` for SH.
    pub fn from_basis(basis: Basis) -> Option<Grid> {
        match basis {
            Basis::IsoHaar { n } | Basis::Pca { grid: PcaGrid::Isocube, n, .. } => {
                Grid::isocube(n).ok()
            }
            Basis::CubeHaar { n } | Basis::Pca { grid: PcaGrid::Cubemap, n, .. } => {
                Grid::cubemap(n).ok()
            }
            Basis::OctaHaar { n } => Grid::octahedral(n).ok(),
            Basis::HealpixHaar { nside } => Grid::healpix(nside).ok(),
            Basis::Sh { .. } => None,
        }
    }

    /// The grid an `.iai` was captured on; `None` for explicit directions (also those of an octahedral square's
    /// centres or HEALPix's: see [`SphereGrid::direction_source`]).
    pub fn from_direction_source(source: &DirectionSource) -> Option<Grid> {
        match *source {
            DirectionSource::Isocube { n } => Grid::isocube(n).ok(),
            DirectionSource::Cubemap { n } => Grid::cubemap(n).ok(),
            DirectionSource::Explicit(_) => None,
        }
    }

    /// The same grid at `factor` times the resolution: each texel of `self` is exactly the union of
    /// `factor × factor` texels of the result (every mapping subdivides (u, v) uniformly).
    ///
    /// # Errors
    /// [`Error::Resolution`] if `n · factor` is 0 or above 2¹⁴.
    pub fn refined(&self, factor: u32) -> Result<Grid> {
        let n = self.n().checked_mul(factor).unwrap_or(0);
        Grid::new(self.kind(), n)
    }

    /// The solid angle of every texel, in index order (4π in total to rounding).
    pub fn solid_angles(&self) -> Vec<f64> {
        match self {
            Grid::Isocube(c) => vec![c.texel_solid_angle(); c.len()],
            Grid::Cubemap(c) => c.texel_iter().map(|t| c.texel_solid_angle(t)).collect(),
            Grid::Octahedral(c) => vec![c.texel_solid_angle(); c.len()],
            Grid::Healpix(c) => vec![c.texel_solid_angle(); c.len()],
        }
    }

    /// The centre of every texel, in index order.
    pub fn centers(&self) -> Vec<DVec3> {
        (0..self.texel_count()).map(|t| self.texel_center(t)).collect()
    }

    /// A short name such as `isocube:32`, `cubemap:8`, `octahedral:64` or `healpix:16`, as written in `.lmap`
    /// metadata.
    pub fn name(&self) -> String {
        format!("{}:{}", self.kind(), self.n())
    }

    /// Parses [`Grid::name`]'s format (`isocube:32`, `cubehaar:8`, any [`GridKind`] name).
    ///
    /// # Errors
    /// [`Error::Argument`] for another format; [`Error::Resolution`] for a bad N.
    pub fn parse_name(s: &str) -> Result<Grid> {
        let (kind, n) = s
            .split_once(':')
            .ok_or_else(|| Error::argument(format!("grid {s:?} is not KIND:N")))?;
        let n: u32 =
            n.trim().parse().map_err(|_| Error::argument(format!("grid resolution in {s:?}")))?;
        Grid::new(kind.trim().parse()?, n)
    }
}

impl SphereGrid for Grid {
    fn n(&self) -> u32 {
        match self {
            Grid::Isocube(c) => c.n(),
            Grid::Cubemap(c) => c.n(),
            Grid::Octahedral(c) => c.n(),
            Grid::Healpix(c) => c.n(),
        }
    }

    fn face_count(&self) -> usize {
        match self {
            Grid::Isocube(_) | Grid::Cubemap(_) => 6,
            Grid::Octahedral(_) => 1,
            Grid::Healpix(_) => crate::healpix::HEALPIX_FACES,
        }
    }

    fn texel_index(&self, dir: DVec3) -> usize {
        match self {
            Grid::Isocube(c) => c.texel_index(dir),
            Grid::Cubemap(c) => c.texel_index(dir),
            Grid::Octahedral(c) => c.texel_index(dir),
            Grid::Healpix(c) => c.texel_index(dir),
        }
    }

    fn texel_center(&self, index: usize) -> DVec3 {
        match self {
            Grid::Isocube(c) => SphereGrid::texel_center(c, index),
            Grid::Cubemap(c) => SphereGrid::texel_center(c, index),
            Grid::Octahedral(c) => SphereGrid::texel_center(c, index),
            Grid::Healpix(c) => SphereGrid::texel_center(c, index),
        }
    }

    fn texel_solid_angle(&self, index: usize) -> f64 {
        match self {
            Grid::Isocube(c) => SphereGrid::texel_solid_angle(c, index),
            Grid::Cubemap(c) => SphereGrid::texel_solid_angle(c, index),
            Grid::Octahedral(c) => SphereGrid::texel_solid_angle(c, index),
            Grid::Healpix(c) => SphereGrid::texel_solid_angle(c, index),
        }
    }

    fn face_uv(&self, dir: DVec3) -> (u8, DVec2) {
        match self {
            Grid::Isocube(c) => c.face_uv(dir),
            Grid::Cubemap(c) => c.face_uv(dir),
            Grid::Octahedral(c) => SphereGrid::face_uv(c, dir),
            Grid::Healpix(c) => c.face_uv(dir),
        }
    }

    fn dir(&self, face: u8, uv: DVec2) -> DVec3 {
        match self {
            Grid::Isocube(c) => c.dir(face, uv),
            Grid::Cubemap(c) => c.dir(face, uv),
            Grid::Octahedral(c) => SphereGrid::dir(c, face, uv),
            Grid::Healpix(c) => c.dir(face, uv),
        }
    }

    fn kind(&self) -> GridKind {
        match self {
            Grid::Isocube(_) => GridKind::Isocube,
            Grid::Cubemap(_) => GridKind::Cubemap,
            Grid::Octahedral(_) => GridKind::Octahedral,
            Grid::Healpix(_) => GridKind::Healpix,
        }
    }
}

impl fmt::Display for Grid {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.name())
    }
}
