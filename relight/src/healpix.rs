//! The HEALPix grid in the nested scheme (Górski et al. 2005, "HEALPix: a framework for high-resolution
//! discretization and fast analysis of data distributed on the sphere"): 12 base pixels (the faces), each a
//! quadtree of Nside × Nside equal-area cells, every cell exactly 4π/(12·Nside²).
//!
//! The projection is written here, in f64 (it is short, and the `cdshealpix` crate that implements it, with the
//! same plane and offsets, brings a dozen dependencies with it); the tests check it against `cdshealpix`'s nested
//! hash, in-cell offsets and cell centres (a dev-dependency).
//!
//! The HEALPix projection maps the sphere onto twelve squares of the plane (the base pixels, rotated 45°): a
//! cylindrical equal-area projection in the equatorial zone |z| ≤ 2/3 and Collignon's projection in the polar caps,
//! both equal-area, so the cells of a uniform subdivision of each square have equal solid angles:
//!
//! ```math
//! \text{equator: } (x, y) = \Bigl(\tfrac{4}{\pi}\varphi,\; \tfrac{3}{2} z\Bigr), \qquad
//! \text{caps: } \sigma = \sqrt{3(1 - |z|)},\;
//! (x, y) = \Bigl(x_c + (\tfrac{4}{\pi}\varphi - x_c)\,\sigma,\; \operatorname{sgn}(z)(2 - \sigma)\Bigr).
//! ```
//!
//! Face coordinates: on base pixel f, the offsets (dx, dy) ∈ [0, 1]² from the cell's south vertex (cdshealpix's), dx
//! along the south→east edge and dy along the south→west edge, are this grid's (u, v). The nested index inside a
//! base pixel interleaves the bits of (i, j) = (⌊u·Nside⌋, ⌊v·Nside⌋), i in the even bits and j in the odd ones;
//! texel index = f·Nside² + j·Nside + i (column i along u, the south-east axis; row j along v, the south-west axis),
//! the same texels as the nested index, in row-major order per face, which the per-face Haar transform needs.

use std::f64::consts::{FRAC_2_PI, FRAC_PI_4, PI};

#[cfg(test)]
use cdshealpix::nested;
use glam::{DVec2, DVec3};

use crate::error::{Error, Result};

/// The largest Nside: M = 12·Nside² = 12·2²⁶ stays far below the texel indices' `u32` range.
pub const MAX_HEALPIX_NSIDE: u32 = 1 << 13;

/// The number of HEALPix base pixels, the faces.
pub const HEALPIX_FACES: usize = 12;

/// The HEALPix grid of 12 base pixels of Nside × Nside cells.
///
/// Any Nside in 1..=[`MAX_HEALPIX_NSIDE`] makes a grid (the projection subdivides every base pixel uniformly, so
/// supersampling can refine by any factor); the nested scheme, and the Haar basis on the faces, need a power of
/// two.
///
/// Base pixel order as in HEALPix: 0–3 the north polar ones (from longitude 0 eastwards), 4–7 the equatorial
/// ones, 8–11 the south polar ones. Texel index `face·Nside² + row·Nside + column`, column along u (the cell's
/// south→east axis), row along v (south→west), centres at ((column + ½)/Nside, (row + ½)/Nside).
///
/// # Examples
/// ```
/// use relight::Healpix;
/// let h = Healpix::new(4)?;
/// assert_eq!(h.len(), 192);
/// let d = glam::DVec3::new(0.3, -0.2, 0.9);
/// assert!(h.texel_center(h.texel_index(d)).dot(d.normalize()) > 0.9);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Healpix {
    nside: u32,
}

impl Healpix {
    /// The grid of `nside` × `nside` cells per base pixel.
    ///
    /// # Errors
    /// [`Error::Resolution`] if `nside` is 0 or above [`MAX_HEALPIX_NSIDE`].
    pub fn new(nside: u32) -> Result<Healpix> {
        if !(1..=MAX_HEALPIX_NSIDE).contains(&nside) {
            return Err(Error::Resolution { n: nside, reason: "HEALPix supports Nside 1..=8192" });
        }
        Ok(Healpix { nside })
    }

    /// Nside, cells along each edge of a base pixel.
    pub fn n(&self) -> u32 {
        self.nside
    }

    /// The HEALPix depth log₂ Nside, for a power-of-two Nside.
    #[cfg(test)]
    fn depth(&self) -> u8 {
        debug_assert!(self.nside.is_power_of_two());
        self.nside.trailing_zeros() as u8
    }

    /// The number of texels 12·Nside².
    pub fn len(&self) -> usize {
        HEALPIX_FACES * self.nside as usize * self.nside as usize
    }

    /// Always `false`: Nside ≥ 1.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The solid angle of every texel, 4π/(12·Nside²) steradians.
    pub fn texel_solid_angle(&self) -> f64 {
        4.0 * PI / self.len() as f64
    }

    /// The base pixel (0..12) of `dir` (any length; zero and NaN map to +z) and its coordinates (u, v) ∈ [0, 1]²
    /// on it: the nested hash of depth 0 with its (dx, dy) offsets, as cdshealpix's `hash_with_dxdy`.
    pub fn face_uv(&self, dir: DVec3) -> (u8, DVec2) {
        sphere_to_faces(dir)
    }

    /// The unit direction of `uv` (clamped to [0, 1]²) on base pixel `face`: the point (x_c + u − v,
    /// y_c + u + v − 1) of the HEALPix projection plane, around the base pixel's centre (x_c, y_c), unprojected
    /// (as cdshealpix's `sph_coo` at depth 0).
    ///
    /// # Panics
    /// If `face >= 12`.
    pub fn dir(&self, face: u8, uv: DVec2) -> DVec3 {
        assert!((face as usize) < HEALPIX_FACES, "face {face} of HEALPix's 12");
        faces_to_sphere(face, uv.clamp(DVec2::ZERO, DVec2::ONE))
    }

    /// The index of the texel containing `dir`: face·Nside² + ⌊vN⌋·Nside + ⌊uN⌋, clamped to the face.
    pub fn texel_index(&self, dir: DVec3) -> usize {
        let (face, uv) = self.face_uv(dir);
        let n = self.nside as f64;
        let last = self.nside - 1;
        let i = ((uv.x * n) as u32).min(last) as usize;
        let j = ((uv.y * n) as u32).min(last) as usize;
        let side = self.nside as usize;
        (face as usize * side + j) * side + i
    }

    /// The unit direction of texel `index`'s centre.
    ///
    /// # Panics
    /// If `index >= len()`.
    pub fn texel_center(&self, index: usize) -> DVec3 {
        assert!(index < self.len(), "texel {index} out of range 0..{}", self.len());
        let side = self.nside as usize;
        let n = self.nside as f64;
        let local = index % (side * side);
        let uv = DVec2::new(((local % side) as f64 + 0.5) / n, ((local / side) as f64 + 0.5) / n);
        self.dir((index / (side * side)) as u8, uv)
    }

    /// The nested HEALPix hash of texel `index` (the inverse of `texel_of_nested`), for a power-of-two Nside: the
    /// face's bits above the interleaved (column, row) bits, the column in the even bits.
    #[cfg(test)]
    fn nested_hash(&self, index: usize) -> u64 {
        assert!(index < self.len(), "texel {index} out of range 0..{}", self.len());
        let side = self.nside as usize;
        let local = index % (side * side);
        let face = (index / (side * side)) as u64;
        (face << (2 * self.depth())) | spread(local % side) | (spread(local / side) << 1)
    }

    /// The texel index of nested HEALPix hash `hash` at this power-of-two Nside.
    #[cfg(test)]
    fn texel_of_nested(&self, hash: u64) -> usize {
        assert!((hash as usize) < self.len(), "hash {hash} out of range 0..{}", self.len());
        let side = self.nside as usize;
        let cell = hash & ((1u64 << (2 * self.depth())) - 1);
        let face = (hash >> (2 * self.depth())) as usize;
        (face * side + gather(cell >> 1)) * side + gather(cell)
    }
}

/// The centre (x_c, y_c) of base pixel `face` in the projection plane x ∈ [0, 8), y ∈ [−2, 2].
fn face_centre(face: u8) -> (f64, f64) {
    let q = (face % 4) as f64;
    match face / 4 {
        0 => (2.0 * q + 1.0, 1.0),
        1 => (2.0 * q, 0.0),
        _ => (2.0 * q + 1.0, -1.0),
    }
}

/// The HEALPix projection (Górski et al. 2005, eqs. 4 and 5, in the plane of Calabretta and Roukema 2007):
/// `dir` → base pixel and (u, v) = ((x − x_c) + (y − y_c) + 1, (y − y_c) − (x − x_c) + 1)/2.
fn sphere_to_faces(dir: DVec3) -> (u8, DVec2) {
    let d = dir.try_normalize().unwrap_or(DVec3::Z);
    let phi = d.y.atan2(d.x);
    // x = 4φ/π in [0, 8).
    let mut x = phi * (4.0 / PI);
    if x < 0.0 {
        x += 8.0;
    }
    if x >= 8.0 {
        x = 0.0;
    }
    let (face, y) = if d.z.abs() > 2.0 / 3.0 {
        // The polar caps (Collignon): σ = √(3(1 − |z|)), 1 − |z| = (x² + y²)/(1 + |z|) without cancellation.
        let sigma = (3.0 * (d.x * d.x + d.y * d.y) / (1.0 + d.z.abs())).sqrt();
        let q = ((phi.rem_euclid(2.0 * PI) * FRAC_2_PI) as u8).min(3);
        let xc = 2.0 * q as f64 + 1.0;
        x = xc + (x - xc) * sigma;
        if d.z > 0.0 { (q, 2.0 - sigma) } else { (8 + q, sigma - 2.0) }
    } else {
        // The equatorial zone (cylindrical equal-area): y = 3z/2; the base pixel from the rotated lattice.
        let y = 1.5 * d.z;
        let i1 = ((x + y + 1.0) * 0.5).floor();
        let i2 = ((y - x + 1.0) * 0.5).floor();
        let row = (i1 + i2).clamp(-1.0, 1.0);
        // The column of the centre: even on the equatorial row, odd on the others, the nearest to i1 − i2.
        let mut cx = i1 - i2;
        if (cx.rem_euclid(2.0) == 0.0) != (row == 0.0) {
            cx = if x >= cx { cx + 1.0 } else { cx - 1.0 };
        }
        let q = (cx.rem_euclid(8.0) as u8 / 2) % 4;
        let face = match row as i8 {
            1 => q,
            0 => 4 + q,
            _ => 8 + q,
        };
        // x relative to the unwrapped centre column.
        x += face_centre(face).0 - cx;
        (face, y)
    };
    let (xc, yc) = face_centre(face);
    let (dx, dy) = (x - xc, y - yc);
    let uv = DVec2::new(0.5 * (dx + dy + 1.0), 0.5 * (dy - dx + 1.0));
    (face, uv.clamp(DVec2::ZERO, DVec2::ONE))
}

/// The inverse projection: (u, v) on base pixel `face` → the unit direction.
fn faces_to_sphere(face: u8, uv: DVec2) -> DVec3 {
    let (xc, yc) = face_centre(face);
    let x = xc + (uv.x - uv.y);
    let y = (yc + (uv.x + uv.y - 1.0)).clamp(-2.0, 2.0);
    let (z, rho, phi) = if y.abs() > 1.0 {
        // In a polar cap, inside the triangle of its base pixel: |x − x_c| ≤ σ = 2 − |y|.
        let sigma = 2.0 - y.abs();
        let one_minus = sigma * sigma / 3.0;
        let phi = if sigma == 0.0 { xc } else { xc + (x - xc) / sigma } * FRAC_PI_4;
        ((1.0 - one_minus).copysign(y), (one_minus * (2.0 - one_minus)).sqrt(), phi)
    } else {
        let z = y * (2.0 / 3.0);
        (z, (1.0 - z * z).sqrt(), x * FRAC_PI_4)
    };
    let (sin, cos) = phi.sin_cos();
    DVec3::new(rho * cos, rho * sin, z).normalize()
}

/// cdshealpix's longitude in [0, 2π) and latitude in [−π/2, π/2] of `dir`; zero and NaN are +z.
#[cfg(test)]
fn lon_lat(dir: DVec3) -> (f64, f64) {
    let d = dir.try_normalize().unwrap_or(DVec3::Z);
    let lon = d.y.atan2(d.x);
    let lon = if lon < 0.0 { lon + 2.0 * PI } else { lon };
    // 2π when −lon is below half an ulp of 2π: the same meridian.
    let lon = if lon >= 2.0 * PI { 0.0 } else { lon };
    (lon, d.z.atan2(d.x.hypot(d.y)))
}

/// The bits of `v` moved to the even bit positions.
#[cfg(test)]
fn spread(v: usize) -> u64 {
    (0..32).filter(|b| v >> b & 1 == 1).map(|b| 1u64 << (2 * b)).sum()
}

/// The even bits of `h` packed together (the inverse of `spread`).
#[cfg(test)]
fn gather(h: u64) -> usize {
    (0..32).filter(|b| h >> (2 * b) & 1 == 1).map(|b| 1usize << b).sum()
}

#[cfg(test)]
mod tests;
