//! The Isocube equal-area spherical mapping (Wan, Wong and Leung 2007).
//!
//! The sphere is cut by the circles z = ±2/3 into an equatorial zone and two polar caps.
//! The zone is split into four faces of 90° in longitude, and each of the six faces, caps included, is an N×N grid of texels of **exactly** equal solid angle 4π/(6N²).
//! Any N ≥ 1 works, odd N included (then the centre texel of each cap is centred on its pole).
//!
//! [`Isocube`] holds N and maps directions to faces, face coordinates (u, v) and texels, and back: texel centres and corners, the inverse map [`Isocube::dir`], and the four neighbours of a texel across face seams.
//! Everything is computed in f64 to within a few ulps; [`Isocube::texel_index`] skips building a [`Texel`], and an f32 fast path ([`Isocube::texel_index_f32`], and the batch [`Isocube::texels`]) serves hot loops.
//! The batches [`Isocube::texels`], [`Isocube::texels_f64`] and [`Isocube::texel_centers`] (texel index → centre) are vectorised, and pick at run time the widest [`Kernel`] the CPU supports (AVX2 + FMA on most x86-64 CPUs since 2013, else the portable build), with the same bits either way: a default build runs on any x86-64 and on other architectures.
//!
//! # Should I use this crate?
//!
//! Use `isocube` when every cell of a spherical grid must carry the same weight: wavelets or histograms over directions, sampling environment lighting, Monte Carlo estimators that want equal-probability cells.
//! Use the companion `cubemap` crate instead when you must match GPU cube-map textures: its texels are gnomonic (straight lines stay straight), but at N = 32 a face-centre texel has 4.86 times the solid angle of a corner texel.
//! HEALPix (`cdshealpix`) is also equal-area, with 12 base pixels and a diamond-shaped grid; the isocube keeps the familiar six square faces with a row-major layout.
//!
//! The isocube is the rHEALPix projection turned by 45° in longitude (PROJ `+proj=rhealpix +lon_0=45`), and an iso-latitude pixelisation: the texels lie on 2N rings of constant z, evenly spaced within each ring.
//! Its texels are equal in area but not in shape: cap texels next to a cap corner reach an aspect ratio of about 2.4, and where a cap corner meets two equatorial faces the cap texel has a corner angle of about 178°.
//! Cap texels are therefore not four-corner spherical polygons (their edges are not great circles), which matters to anyone who computes their areas from corners.
//!
//! # Conventions
//!
//! Right-handed frame, **z up**, longitude φ = atan2(y, x), angles in radians.
//! Directions need not be unit length: anything from 1e-308 to 1e308 works (lengths outside [1e-150, 1e150] are first scaled exactly by a power of two, which changes no bit of the result).
//!
//! ```text
//!                       north cap: face 4 (z > 2/3), seen from above
//!                               t = +1 edge: top of face 1
//!                     (−1,1) ┌───────────────────┐ (1,1)   φ = π/4
//!                            │         ▲ t (v)   │
//!     s = −1 edge:           │         │         │   s = +1 edge:
//!     top of face 2          │  pole → ●───► s (u)   top of face 0
//!                            │                   │
//!                    (−1,−1) └───────────────────┘ (1,−1)  φ = −π/4
//!                               t = −1 edge: top of face 3
//!
//!   φ = −π/4      π/4          3π/4         5π/4         7π/4
//!     ┌────────────┬────────────┬────────────┬────────────┐ z = +2/3
//!     │   face 0   │   face 1   │   face 2   │   face 3   │      ▲ v (z)
//!     │   φ = 0    │   φ = π/2  │   φ = π    │  φ = 3π/2  │      │
//!     │            │            │            │            │      └──► u (φ)
//!     └────────────┴────────────┴────────────┴────────────┘ z = −2/3
//!
//!     south cap: face 5 (z < −2/3), with the same (s, t) axes as face 4 (s along +x, t along +y),
//!     its edges s = +1, t = +1, s = −1, t = −1 on the bottoms of faces 0, 1, 2, 3.
//! ```
//!
//! - **Equatorial faces 0–3** (|z| ≤ 2/3), face f centred at φ = f·π/2 (eqs. 5–6):
//!   ```math
//!   u = \frac{\varphi - (f\pi/2 - \pi/4)}{\pi/2} \in [0, 1), \qquad v = \frac{z + 2/3}{4/3} \in [0, 1].
//!   ```
//!   The seam φ = fπ/2 + π/4 belongs to face f + 1 (where u = 0), and points with |z| = 2/3 exactly belong to the equatorial zone.
//! - **Caps**: face 4 is the north cap z > 2/3, face 5 the south cap z < −2/3.
//!   With cap coordinates (s, t) = (2u − 1, 2v − 1) ∈ [−1, 1]² and ring radius r = max(|s|, |t|) (eq. 8),
//!   ```math
//!   z = \pm\left(1 - \frac{r^2}{3}\right),
//!   ```
//!   and φ is linear along each ring edge (eq. 7), the edge midpoints (1, 0), (0, 1), (−1, 0), (0, −1) sitting at φ = 0, π/2, π, 3π/2:
//!   on the edge |t| ≤ s, φ = (π/4)·t/s; on |s| ≤ t, φ = π/2 − (π/4)·s/t; and so on around the ring.
//!   The same formula holds for both caps; (s, t) is aligned with (x, y) on both.
//! - **Texels** are the uniform N×N grid in (u, v): texel (i, j) = (⌊uN⌋, ⌊vN⌋), clamped to N − 1.
//!   Its index is face·N² + j·N + i, and its centre is the image of ((i + ½)/N, (j + ½)/N).
//! - **Ties.** A direction exactly on a seam φ = fπ/2 + π/4 goes to the face it starts (u = 0), one exactly on |z| = 2/3 to the equatorial face; on the circles |z| = 2/3 the test is made on the f64 value of z/|d|, so a direction within an ulp of the circle may land on either side, where both answers agree to rounding.
//! - **Degenerate input.** [`Isocube::texel`] and [`Isocube::face_uv`] never panic: the zero vector and any vector with a NaN component give the north pole (face 4, uv = (½, ½)); a vector with infinite components gives the limit direction (each infinite component becomes ±1, the finite ones 0).
//!   [`Isocube::try_texel`] returns an error for all of these.
//!   The batch lookups [`Isocube::texels`] and [`Isocube::texels_f64`] follow the same contract element by element: `out[k]` is always a valid index (below 6N²), equal to the single lookup of `dirs[k]`, so the zero vector and NaN directions give the index of the north-pole texel; they never panic, overflow checks on or off.
//!
//! Both directions of the map are numerically careful: going forward, 1 − |z| is computed as (x² + y²)/(1 + |z|) (never by cancellation) and the longitude comes from a ratio of the horizontal components; going back, sin θ is √(τ(2 − τ)) with τ = r²/3, and the quarter-turn rotations between faces are exact.
//! Round trips are accurate to about 1e-15 rad everywhere, including at the poles, on the circles z = ±2/3 and on the seams.
//!
//! # Examples
//!
//! ```
//! use glam::DVec3;
//! use isocube::{Isocube, Texel};
//!
//! let cube = Isocube::new(32)?;
//! assert_eq!(cube.len(), 6 * 32 * 32);
//!
//! // The north pole lies on the corner of four cap texels (N is even); the tie goes to texel (16, 16).
//! let t = cube.texel(DVec3::Z);
//! assert_eq!(t, Texel { face: 4, i: 16, j: 16 });
//!
//! // Texel centres map back to their texels, and every texel has the same solid angle.
//! let c = cube.texel_center(t);
//! assert_eq!(cube.try_texel(c)?, t);
//! assert!((cube.texel_solid_angle() - 4.0 * std::f64::consts::PI / 6144.0).abs() < 1e-18);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # Crate features
//!
//! - `serde`: `Serialize`/`Deserialize` for [`Texel`] and for [`Isocube`] (as its N, validated when read).
//!
//! # Reference
//!
//! L. Wan, T.-T. Wong and C.-S. Leung, "Isocube: Exploiting the Cubemap Hardware", IEEE TVCG 13(4), 2007; the mapping is their eqs. 5–8.
// `unsafe` is denied everywhere but in `dispatch`, which calls the AVX2 + FMA build of the batch loops on CPUs that have
// them (one call site, its invariant documented there).
#![deny(unsafe_code)]

use glam::{DVec2, DVec3, Vec2, Vec3};
use std::fmt;

mod dispatch;
mod poly;
#[cfg(test)]
mod tests;

pub use dispatch::Kernel;
use dispatch::dispatch;
use poly::{atan_quarter_f32, atan_quarter_f64, sincos_quarter};

/// z of the two circles that bound the equatorial zone: |z| ≤ 2/3 is equatorial, above it the caps.
pub const ZONE_Z: f64 = 2.0 / 3.0;

/// One texel: face 0–5 and the column `i` (along u) and row `j` (along v), both in 0..N.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Texel {
    /// The face: 0–3 equatorial (centred at φ = 0, π/2, π, 3π/2), 4 the north cap, 5 the south cap.
    pub face: u8,
    /// The column, along u, in 0..N.
    pub i: u32,
    /// The row, along v, in 0..N.
    pub j: u32,
}

/// What can go wrong with an isocube.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum Error {
    /// The resolution is zero or above [`Isocube::MAX_N`].
    Resolution {
        /// The resolution asked for.
        n: u32,
        /// The largest resolution allowed.
        max: u32,
    },
    /// The direction is the zero vector or has a NaN or infinite component.
    Direction {
        /// The offending direction.
        dir: [f64; 3],
    },
    /// A batch call got input and output slices of different lengths.
    LengthMismatch {
        /// Number of inputs given (directions, or texel indices for [`Isocube::texel_centers`]).
        dirs: usize,
        /// Number of output slots given.
        out: usize,
    },
    /// A texel index given to [`Isocube::texel_centers`] is not below [`Isocube::len`].
    Index {
        /// The first offending index.
        index: u32,
        /// The number of texels, 6·N².
        len: usize,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Error::Resolution { n, max } => {
                write!(f, "isocube resolution {n} is out of range 1..={max}")
            }
            Error::Direction { dir: [x, y, z] } => {
                write!(f, "direction ({x}, {y}, {z}) is zero or not finite")
            }
            Error::LengthMismatch { dirs, out } => {
                write!(f, "{dirs} inputs but {out} output slots")
            }
            Error::Index { index, len } => {
                write!(f, "texel index {index} is out of range 0..{len}")
            }
        }
    }
}

impl std::error::Error for Error {}

/// The isocube of resolution N: six faces of N×N texels, each of solid angle 4π/(6N²).
///
/// A `Copy` value; construct it once with [`Isocube::new`] and call its methods.
/// See the [crate docs](crate) for the mapping and its conventions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "u32", into = "u32"))]
pub struct Isocube {
    n: u32,
}

impl TryFrom<u32> for Isocube {
    type Error = Error;
    fn try_from(n: u32) -> Result<Isocube, Error> {
        Isocube::new(n)
    }
}

impl From<Isocube> for u32 {
    fn from(cube: Isocube) -> u32 {
        cube.n
    }
}

/// The local frame of each face as integer axis vectors (A, S, T): a texel centre (i, j) sits at
/// N·A + (2i + 1 − N)·S + (2j + 1 − N)·T on the cube [−N, N]³ that the isocube is topologically.
/// S points along u and T along v; the equatorial S is the eastward direction at the face centre.
const FRAMES: [[[i64; 3]; 3]; 6] = [
    [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
    [[0, 1, 0], [-1, 0, 0], [0, 0, 1]],
    [[-1, 0, 0], [0, -1, 0], [0, 0, 1]],
    [[0, -1, 0], [1, 0, 0], [0, 0, 1]],
    [[0, 0, 1], [1, 0, 0], [0, 1, 0]],
    [[0, 0, -1], [1, 0, 0], [0, 1, 0]],
];

/// The batch loop: chunks of eight through the branch-free core (which the compiler vectorises), and any chunk with
/// a direction outside the core's range again one by one through the exact path.
macro_rules! batch {
    ($cube:expr, $dirs:expr, $out:expr, $core:ident, $cell:ident, $single:ident, $soa:expr) => {{
        const CHUNK: usize = 8;
        let cube = $cube;
        let n = cube.n;
        let mut dirs = $dirs.chunks_exact(CHUNK);
        let mut out = $out.chunks_exact_mut(CHUNK);
        for (d, o) in (&mut dirs).zip(&mut out) {
            let mut ok = true;
            // With `$soa`, the components apart first, so that the loop below reads contiguous lanes: the compiler
            // then vectorises it for AVX2 too (it does not with reads of stride 3). Which form is faster depends on
            // the lanes and the type, so the caller chooses.
            let (x, y, z): ([_; CHUNK], [_; CHUNK], [_; CHUNK]) = if $soa {
                (
                    std::array::from_fn(|k| d[k].x),
                    std::array::from_fn(|k| d[k].y),
                    std::array::from_fn(|k| d[k].z),
                )
            } else {
                Default::default()
            };
            for k in 0..CHUNK {
                let (good, face, u, v) =
                    if $soa { $core(x[k], y[k], z[k]) } else { $core(d[k].x, d[k].y, d[k].z) };
                let (i, j) = (cube.$cell(u), cube.$cell(v));
                o[k] = (face as u32 * n + j) * n + i;
                ok &= good;
            }
            if !ok {
                for k in 0..CHUNK {
                    o[k] = cube.$single(d[k]) as u32;
                }
            }
        }
        for (o, &d) in out.into_remainder().iter_mut().zip(dirs.remainder()) {
            *o = cube.$single(d) as u32;
        }
    }};
}

impl Isocube {
    /// The largest supported resolution, 2¹⁴: 6·N² texel indices then still fit in a `u32`.
    pub const MAX_N: u32 = 1 << 14;

    /// The number of faces.
    pub const FACES: u8 = 6;

    /// The isocube with N×N texels per face.
    ///
    /// # Errors
    ///
    /// [`Error::Resolution`] if `n` is 0 or above [`Isocube::MAX_N`].
    ///
    /// # Examples
    ///
    /// ```
    /// let cube = isocube::Isocube::new(5)?;
    /// assert_eq!(cube.n(), 5);
    /// assert!(isocube::Isocube::new(0).is_err());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(n: u32) -> Result<Isocube, Error> {
        if n == 0 || n > Self::MAX_N {
            return Err(Error::Resolution { n, max: Self::MAX_N });
        }
        Ok(Isocube { n })
    }

    /// N, the number of texels along each side of a face.
    #[inline]
    pub fn n(&self) -> u32 {
        self.n
    }

    /// The number of texels, 6·N².
    #[inline]
    pub fn len(&self) -> usize {
        6 * self.n as usize * self.n as usize
    }

    /// Always `false`: an isocube has at least six texels.
    #[inline]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Whether `t` is a texel of this isocube (face < 6, i and j < N).
    #[inline]
    pub fn contains(&self, t: Texel) -> bool {
        t.face < Self::FACES && t.i < self.n && t.j < self.n
    }

    /// The index of `t`: face·N² + j·N + i.
    ///
    /// # Panics
    ///
    /// If `t` is not a texel of this isocube (see [`Isocube::contains`]).
    #[inline]
    pub fn index(&self, t: Texel) -> usize {
        assert!(self.contains(t), "{t:?} is not a texel of an isocube with N = {}", self.n);
        let n = self.n as usize;
        (t.face as usize * n + t.j as usize) * n + t.i as usize
    }

    /// The texel with index `index`; the inverse of [`Isocube::index`].
    ///
    /// # Panics
    ///
    /// If `index` ≥ [`Isocube::len`]; see [`Isocube::try_texel_at`].
    #[inline]
    pub fn texel_at(&self, index: usize) -> Texel {
        match self.try_texel_at(index) {
            Some(t) => t,
            None => panic!("texel index {index} is out of range 0..{}", self.len()),
        }
    }

    /// The texel with index `index`, or `None` if `index` ≥ [`Isocube::len`].
    #[inline]
    pub fn try_texel_at(&self, index: usize) -> Option<Texel> {
        if index >= self.len() {
            return None;
        }
        let n = self.n as usize;
        let (face, rest) = (index / (n * n), index % (n * n));
        Some(Texel { face: face as u8, i: (rest % n) as u32, j: (rest / n) as u32 })
    }

    /// All texels in index order.
    pub fn texel_iter(&self) -> impl ExactSizeIterator<Item = Texel> + use<> {
        let cube = *self;
        (0..self.len()).map(move |k| cube.texel_at(k))
    }

    /// The texel containing direction `dir` (any length).
    ///
    /// Never panics: the zero vector and vectors with a NaN component give the texel of the north pole, infinite components their limit direction (see the crate docs' Conventions).
    /// Always equal to (⌊uN⌋, ⌊vN⌋) of [`Isocube::face_uv`], clamped to N − 1.
    ///
    /// See also [`Isocube::try_texel`], [`Isocube::texel_index`], [`Isocube::texel_f32`].
    ///
    /// # Examples
    ///
    /// ```
    /// use glam::DVec3;
    /// let cube = isocube::Isocube::new(4)?;
    /// let t = cube.texel(DVec3::new(1.0, 0.0, 0.0));
    /// assert_eq!((t.face, t.i, t.j), (0, 2, 2));
    /// assert_eq!(cube.texel(DVec3::new(1e-300, 0.0, 0.0)), t); // length does not matter
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    #[inline]
    pub fn texel(&self, dir: DVec3) -> Texel {
        let (face, u, v) = forward_f64(dir);
        Texel { face, i: self.cell_f64(u), j: self.cell_f64(v) }
    }

    /// The index of the texel containing `dir`: `self.index(self.texel(dir))`, computed directly.
    #[inline]
    pub fn texel_index(&self, dir: DVec3) -> usize {
        let (face, u, v) = forward_f64(dir);
        let n = self.n as usize;
        (face as usize * n + self.cell_f64(v) as usize) * n + self.cell_f64(u) as usize
    }

    /// The texel containing `dir`, or an error for the zero vector and non-finite vectors.
    ///
    /// # Errors
    ///
    /// [`Error::Direction`] if `dir` is zero or has a NaN or infinite component.
    #[inline]
    pub fn try_texel(&self, dir: DVec3) -> Result<Texel, Error> {
        if !dir.is_finite() || dir == DVec3::ZERO {
            return Err(Error::Direction { dir: dir.to_array() });
        }
        Ok(self.texel(dir))
    }

    /// The face and face coordinates (u, v) ∈ [0, 1]² of direction `dir` (any length); eqs. 5–8 of the paper.
    ///
    /// Independent of N. Degenerate input is handled as in [`Isocube::texel`].
    ///
    /// # Examples
    ///
    /// ```
    /// use glam::{DVec2, DVec3};
    /// let cube = isocube::Isocube::new(1)?;
    /// // On the seam φ = π/4, which belongs to face 1, at its left edge u = 0.
    /// let (face, uv) = cube.face_uv(DVec3::new(1.0, 1.0, 0.0));
    /// assert_eq!((face, uv), (1, DVec2::new(0.0, 0.5)));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    #[inline]
    pub fn face_uv(&self, dir: DVec3) -> (u8, DVec2) {
        let (face, u, v) = forward_f64(dir);
        (face, DVec2::new(u, v))
    }

    /// The unit direction of face coordinates `uv` on `face`; the inverse of [`Isocube::face_uv`].
    ///
    /// `uv` is clamped to [0, 1]² (a NaN coordinate counts as 0).
    /// The result has unit length to within 2 ulps.
    ///
    /// # Panics
    ///
    /// If `face` ≥ 6.
    ///
    /// # Examples
    ///
    /// ```
    /// use glam::{DVec2, DVec3};
    /// let cube = isocube::Isocube::new(8)?;
    /// assert_eq!(cube.dir(4, DVec2::splat(0.5)), DVec3::Z);
    /// let d = cube.dir(2, DVec2::new(0.5, 1.0)); // top middle of face 2: φ = π, z = 2/3
    /// assert!((d - DVec3::new(-(5.0f64.sqrt()) / 3.0, 0.0, 2.0 / 3.0)).length() < 1e-15);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    #[inline]
    pub fn dir(&self, face: u8, uv: DVec2) -> DVec3 {
        assert!(face < Self::FACES, "face {face} is out of range 0..6");
        let uv = uv.clamp(DVec2::ZERO, DVec2::ONE);
        inverse(u64::from(face), 2.0 * uv.x - 1.0, 2.0 * uv.y - 1.0)
    }

    /// The unit direction of the centre of texel `t`, the image of ((i + ½)/N, (j + ½)/N).
    ///
    /// # Panics
    ///
    /// If `t` is not a texel of this isocube.
    #[inline]
    pub fn texel_center(&self, t: Texel) -> DVec3 {
        assert!(self.contains(t), "{t:?} is not a texel of an isocube with N = {}", self.n);
        let n = f64::from(self.n);
        let a = (f64::from(2 * t.i + 1) - n) / n;
        let b = (f64::from(2 * t.j + 1) - n) / n;
        inverse(u64::from(t.face), a, b)
    }

    /// The unit directions of the four corners of texel `t`, counter-clockwise in (u, v):
    /// (i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1), each divided by N.
    ///
    /// Corners are not enough to describe a texel: edges within the caps are not great circles.
    ///
    /// # Panics
    ///
    /// If `t` is not a texel of this isocube.
    pub fn texel_corners(&self, t: Texel) -> [DVec3; 4] {
        assert!(self.contains(t), "{t:?} is not a texel of an isocube with N = {}", self.n);
        let n = f64::from(self.n);
        let edge = |k: u32| (2.0 * f64::from(k) - n) / n;
        let (a0, a1, b0, b1) = (edge(t.i), edge(t.i + 1), edge(t.j), edge(t.j + 1));
        let face = u64::from(t.face);
        [inverse(face, a0, b0), inverse(face, a1, b0), inverse(face, a1, b1), inverse(face, a0, b1)]
    }

    /// The solid angle of every texel, 4π/(6N²) steradians.
    #[inline]
    pub fn texel_solid_angle(&self) -> f64 {
        let n = f64::from(self.n);
        (2.0 * std::f64::consts::PI / 3.0) / (n * n)
    }

    /// The four texels sharing an edge with `t`, across face seams too, in the order of the edges
    /// u = (i + 1)/N, u = i/N, v = (j + 1)/N, v = j/N of `t`.
    ///
    /// The relation is symmetric, and `t` shares two corners with each neighbour (corners 1, 2 across
    /// the first edge, 0, 3 across the second, 2, 3 across the third and 0, 1 across the fourth, in the
    /// order of [`Isocube::texel_corners`]).
    /// At the eight points where a cap corner meets two equatorial faces, three texels are pairwise neighbours.
    ///
    /// # Panics
    ///
    /// If `t` is not a texel of this isocube.
    pub fn neighbours(&self, t: Texel) -> [Texel; 4] {
        assert!(self.contains(t), "{t:?} is not a texel of an isocube with N = {}", self.n);
        [(1, 0), (-1, 0), (0, 1), (0, -1)].map(|(di, dj)| self.step(t, di, dj))
    }

    /// The texel one step (di, dj) from `t`, folding over the edge of the face (exact integer geometry on the cube [−N, N]³).
    fn step(&self, t: Texel, di: i64, dj: i64) -> Texel {
        let n = i64::from(self.n);
        let (i, j) = (i64::from(t.i) + di, i64::from(t.j) + dj);
        if (0..n).contains(&i) && (0..n).contains(&j) {
            return Texel { face: t.face, i: i as u32, j: j as u32 };
        }
        let [a, s, tt] = FRAMES[t.face as usize];
        let (ci, cj) = (2 * i64::from(t.i) + 1 - n, 2 * i64::from(t.j) + 1 - n);
        let step: [i64; 3] = std::array::from_fn(|k| s[k] * di + tt[k] * dj);
        // At the edge the centre is N − 1 along the step; across the edge it is N along the step and N − 1 along A.
        let p: [i64; 3] = std::array::from_fn(|k| {
            (n - 1) * a[k] + n * step[k] + ci * s[k] * dj.abs() + cj * tt[k] * di.abs()
        });
        let g = FRAMES.iter().position(|f| f[0] == step).expect("every axis is the A of one face");
        let dot = |x: [i64; 3], y: [i64; 3]| x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
        let [_, sg, tg] = FRAMES[g];
        Texel {
            face: g as u8,
            i: ((dot(p, sg) + n - 1) / 2) as u32,
            j: ((dot(p, tg) + n - 1) / 2) as u32,
        }
    }

    /// The texel containing `dir`, computed in f32: the fast path for hot loops.
    ///
    /// Computed like [`Isocube::texel`], in f32 with a shorter atan polynomial: u and v agree with the f64 path to about 1e-7
    /// (the worst over the benchmark's 1M random directions is 9.5e-8), so the texel differs only for directions that
    /// close to a texel edge, and is then a neighbour (see the crate's README).
    /// Degenerate input is handled as in [`Isocube::texel`].
    #[inline]
    pub fn texel_f32(&self, dir: Vec3) -> Texel {
        let (face, u, v) = forward_f32(dir);
        Texel { face, i: self.cell_f32(u), j: self.cell_f32(v) }
    }

    /// The index of the texel containing `dir`, computed in f32 (see [`Isocube::texel_f32`]).
    #[inline]
    pub fn texel_index_f32(&self, dir: Vec3) -> usize {
        let (face, u, v) = forward_f32(dir);
        let n = self.n as usize;
        (face as usize * n + self.cell_f32(v) as usize) * n + self.cell_f32(u) as usize
    }

    /// The face and face coordinates of `dir`, computed in f32 (see [`Isocube::face_uv`]).
    #[inline]
    pub fn face_uv_f32(&self, dir: Vec3) -> (u8, Vec2) {
        let (face, u, v) = forward_f32(dir);
        (face, Vec2::new(u, v))
    }

    /// Texel indices of many directions at once, computed in f32: `out[k] = texel_index_f32(dirs[k])`.
    ///
    /// Never panics on any direction: zero, NaN, tiny, huge and infinite ones give what the single lookup gives
    /// (see the crate docs' degenerate input).
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] if the slices differ in length; `out` is then untouched.
    ///
    /// # Examples
    ///
    /// ```
    /// use glam::Vec3;
    /// let cube = isocube::Isocube::new(32)?;
    /// let dirs = [Vec3::X, Vec3::NEG_Z, Vec3::new(0.3, -2.0, 0.5)];
    /// let mut out = [0u32; 3];
    /// cube.texels(&dirs, &mut out)?;
    /// assert_eq!(out[1] as usize, cube.index(cube.texel(glam::DVec3::NEG_Z)));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn texels(&self, dirs: &[Vec3], out: &mut [u32]) -> Result<(), Error> {
        self.texels_with(Kernel::best(), dirs, out)
    }

    /// [`Isocube::texels`] run by a chosen [`Kernel`]; every kernel gives the same bits.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] if the slices differ in length; `out` is then untouched.
    pub fn texels_with(&self, kernel: Kernel, dirs: &[Vec3], out: &mut [u32]) -> Result<(), Error> {
        if dirs.len() != out.len() {
            return Err(Error::LengthMismatch { dirs: dirs.len(), out: out.len() });
        }
        let cube = *self;
        dispatch(
            kernel,
            #[inline(always)]
            move |wide| batch!(cube, dirs, out, core_f32, cell_f32, texel_index_f32, wide),
        );
        Ok(())
    }

    /// Texel indices of many directions at once, in f64: `out[k] = texel_index(dirs[k])`; never panics, as
    /// the f32 batch.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] if the slices differ in length; `out` is then untouched.
    pub fn texels_f64(&self, dirs: &[DVec3], out: &mut [u32]) -> Result<(), Error> {
        self.texels_f64_with(Kernel::best(), dirs, out)
    }

    /// [`Isocube::texels_f64`] run by a chosen [`Kernel`]; every kernel gives the same bits.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] if the slices differ in length; `out` is then untouched.
    pub fn texels_f64_with(
        &self,
        kernel: Kernel,
        dirs: &[DVec3],
        out: &mut [u32],
    ) -> Result<(), Error> {
        if dirs.len() != out.len() {
            return Err(Error::LengthMismatch { dirs: dirs.len(), out: out.len() });
        }
        let cube = *self;
        dispatch(
            kernel,
            #[inline(always)]
            move |_| batch!(cube, dirs, out, core_f64, cell_f64, texel_index, true),
        );
        Ok(())
    }

    /// The unit directions of the centres of many texels, given by index: `out[k]` =
    /// `texel_center(texel_at(indices[k]))`, to the bit.
    ///
    /// The inverse of [`Isocube::texels_f64`] for the centres (the indices are those it writes), branch-free and
    /// vectorised like the forward batches.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] if the slices differ in length, [`Error::Index`] if an index is not below
    /// [`Isocube::len`]; `out` is then untouched.
    ///
    /// # Examples
    ///
    /// ```
    /// use glam::DVec3;
    /// let cube = isocube::Isocube::new(32)?;
    /// let mut centres = [DVec3::ZERO; 2];
    /// cube.texel_centers(&[0, 6143], &mut centres)?;
    /// assert_eq!(centres[1], cube.texel_center(cube.texel_at(6143)));
    /// assert!(cube.texel_centers(&[6144, 0], &mut centres).is_err());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn texel_centers(&self, indices: &[u32], out: &mut [DVec3]) -> Result<(), Error> {
        self.texel_centers_with(Kernel::best(), indices, out)
    }

    /// [`Isocube::texel_centers`] run by a chosen [`Kernel`]; every kernel gives the same bits.
    ///
    /// # Errors
    ///
    /// As [`Isocube::texel_centers`].
    pub fn texel_centers_with(
        &self,
        kernel: Kernel,
        indices: &[u32],
        out: &mut [DVec3],
    ) -> Result<(), Error> {
        if indices.len() != out.len() {
            return Err(Error::LengthMismatch { dirs: indices.len(), out: out.len() });
        }
        let len = self.len();
        if let Some(&index) = indices.iter().find(|&&k| k as usize >= len) {
            return Err(Error::Index { index, len });
        }
        let grid = IndexGrid::new(self.n);
        dispatch(
            kernel,
            #[inline(always)]
            move |wide| {
                if wide { grid.centers::<4>(indices, out) } else { grid.centers::<8>(indices, out) }
            },
        );
        Ok(())
    }

    /// ⌊cN⌋ clamped to 0..=N − 1, for any c: NaN gives 0, so the result is always a valid cell.
    ///
    /// Computed without a float-to-integer conversion, whose saturating semantics the compiler does not vectorise:
    /// adding 2⁵² rounds x = cN to the nearest integer k in the low mantissa bits, and k − 1 is taken where k > x.
    /// The batch loops rely on the range: a chunk's discarded fast-path result (NaN for a zero or tiny direction) must
    /// not make the index arithmetic overflow.
    #[inline(always)]
    fn cell_f64(&self, c: f64) -> u32 {
        const MAGIC: f64 = 4_503_599_627_370_496.0; // 2⁵²
        let x = clamp_cell(c * f64::from(self.n), f64::from(self.n - 1));
        let t = x + MAGIC;
        let k = (t.to_bits() - MAGIC.to_bits()) as u32;
        k - u32::from(t - MAGIC > x)
    }

    /// ⌊cN⌋ clamped to 0..=N − 1 in f32 (NaN gives 0), as [`Self::cell_f64`] with 2²³.
    #[inline(always)]
    fn cell_f32(&self, c: f32) -> u32 {
        const MAGIC: f32 = 8_388_608.0; // 2²³
        let x = clamp_cell(c * self.n as f32, (self.n - 1) as f32);
        let t = x + MAGIC;
        let k = t.to_bits() - MAGIC.to_bits();
        k - u32::from(t - MAGIC > x)
    }
}

/// N and its reciprocals in f64, to split texel indices into (face, i, j) without integer division (which does not
/// vectorise).
#[derive(Clone, Copy)]
struct IndexGrid {
    n: f64,
    n2: f64,
    inv_n: f64,
    inv_n2: f64,
}

impl IndexGrid {
    fn new(n: u32) -> IndexGrid {
        let n = f64::from(n);
        IndexGrid { n, n2: n * n, inv_n: 1.0 / n, inv_n2: 1.0 / (n * n) }
    }

    /// `out[k]` = the centre of texel `indices[k]`, in chunks of `CHUNK` (the lanes apart, then interleaved into `out`,
    /// so that the loop reads and writes contiguous lanes). `CHUNK` is one or two vectors of lanes: more lanes per
    /// chunk run out of registers (the constants of the polynomials are then reloaded).
    #[inline(always)]
    fn centers<const CHUNK: usize>(&self, indices: &[u32], out: &mut [DVec3]) {
        let mut ks = indices.chunks_exact(CHUNK);
        let mut os = out.chunks_exact_mut(CHUNK);
        for (k, o) in (&mut ks).zip(&mut os) {
            let (mut x, mut y, mut z) = ([0.0; CHUNK], [0.0; CHUNK], [0.0; CHUNK]);
            for l in 0..CHUNK {
                let c = self.center(k[l]);
                (x[l], y[l], z[l]) = (c.x, c.y, c.z);
            }
            for l in 0..CHUNK {
                o[l] = DVec3::new(x[l], y[l], z[l]);
            }
        }
        for (o, &k) in os.into_remainder().iter_mut().zip(ks.remainder()) {
            *o = self.center(k);
        }
    }

    /// The centre of the texel of index `k` < 6N², as [`Isocube::texel_center`] computes it, to the bit.
    ///
    /// ⌊k/N²⌋ is taken as ⌊(k + ½)·fl(1/N²)⌋: the product (below 6) is within 2 ulps of (k + ½)/N², whose distance
    /// to the nearest integer is at least ½/N², more than 10⁶ times that error for N ≤ 2¹⁴; ⌊r/N⌋ for the rest
    /// r < N² likewise (at least ½/N from an integer, within 2 ulps of a number below N). Every other step
    /// (k − face·N², 2i + 1 − N) is exact in f64, so a and b are the very quotients `texel_center` divides.
    #[inline(always)]
    fn center(&self, k: u32) -> DVec3 {
        let k = f64::from(k);
        let face = floor_small((k + 0.5) * self.inv_n2);
        let rest = k - face * self.n2;
        let j = floor_small((rest + 0.5) * self.inv_n);
        let i = rest - j * self.n;
        let a = (2.0 * i + 1.0 - self.n) / self.n;
        let b = (2.0 * j + 1.0 - self.n) / self.n;
        // `face` is an integer in 0..6, so adding 2⁵² puts it in the low mantissa bits exactly.
        let face = (face + MAGIC_F64).to_bits() - MAGIC_F64.to_bits();
        inverse(face, a, b)
    }
}

/// 2⁵²: adding it to a non-negative f64 below 2⁵¹ rounds it to an integer held in the low mantissa bits.
const MAGIC_F64: f64 = 4_503_599_627_370_496.0;

/// ⌊x⌋ for 0 ≤ x < 2⁵¹, branch-free and without a conversion to integers (SSE2 has no vector `floor`).
#[inline(always)]
fn floor_small(x: f64) -> f64 {
    let r = (x + MAGIC_F64) - MAGIC_F64;
    if r > x { r - 1.0 } else { r }
}

/// `x` clamped to [0, `hi`], with NaN (and −0) giving +0: two selects, which compile to one `max` and one `min`
/// instruction each (x86's `maxps` returns its second operand when either is NaN), unlike `clamp` (NaN stays NaN)
/// or `f32::max` (IEEE maxNum, a compare and a blend more).
#[inline(always)]
fn clamp_cell<F: PartialOrd + Copy + Default>(x: F, hi: F) -> F {
    let x = if x > F::default() { x } else { F::default() };
    if x < hi { x } else { hi }
}

/// The forward map (face, u, v); one body for f64 and f32.
///
/// `$core` is branch-free and exact for vectors whose squared length lies in [`$lo`, `$hi`], where no intermediate
/// can overflow or underflow harmfully; it says whether that held. `$name` takes any vector: outside that range
/// (tiny, huge, zero, infinite, NaN) it falls back to `$slow`, which first scales the input exactly by a power of two
/// so that its largest component lies in [1, 4), and turns zero and NaN into +z and infinite vectors into their limit
/// direction. Scaling by a power of two changes no rounding, so both paths agree to the bit.
macro_rules! forward {
    ($name:ident, $core:ident, $slow:ident, $f:ty, $u:ty, $vec:ty, $atan:ident, $mant:expr, $emax:expr, $lo:expr, $hi:expr) => {
        #[inline(always)]
        fn $core(x: $f, y: $f, z: $f) -> (bool, $u, $f, $f) {
            // The quarter of longitude: face f covers φ ∈ [fπ/2 − π/4, fπ/2 + π/4), seams to the face they start.
            let (ax, ay, az) = (x.abs(), y.abs(), z.abs());
            let (xpos, ypos) = (x > 0.0, y > 0.0);
            let xdom = (ax > ay) | ((ax == ay) & (xpos != ypos));
            // Local horizontal frame of the quarter: xl ≥ |yl|, φ_local = atan(yl/xl). Quarters 2 and 3 are
            // quarters 0 and 1 turned by π, which `sign` does (the pole, x = y = 0, lands in quarter 1).
            let sign = <$f>::copysign(1.0, if xdom { x } else { y });
            let xl = if xdom { ax } else { ay };
            let yl = sign * if xdom { y } else { -x };
            let quarter: $u = if xdom { 0 } else { 1 } + if sign < 0.0 { 2 } else { 0 };
            let w = $atan(yl, xl); // (4/π)·φ_local ∈ [−1, 1]

            let rho2 = x * x + y * y;
            let n2 = rho2 + z * z;
            let n = n2.sqrt();
            let zn = z / n;
            let cap = zn.abs() > (2.0 / 3.0);
            // Ring radius r = √(3(1 − |z|)), with 1 − |z| = ρ²/(n(n + |z|)) free of cancellation (eq. 8).
            let r = (3.0 * rho2 / (n * (n + az))).sqrt().min(1.0);
            let (sl, tl) = (sign * r, sign * r * w);
            let (s, t) = if xdom { (sl, tl) } else { (-tl, sl) };
            let ok = ($lo..=$hi).contains(&n2);
            let face = if cap { if z > 0.0 { 4 } else { 5 } } else { quarter };
            let u = 0.5 + 0.5 * if cap { s } else { w };
            let v = if cap { 0.5 + 0.5 * t } else { 0.5 + 0.75 * zn };
            (ok, face, u, v)
        }

        #[inline(always)]
        fn $name(d: $vec) -> (u8, $f, $f) {
            match $core(d.x, d.y, d.z) {
                (true, face, u, v) => (face as u8, u, v),
                _ => $slow(d),
            }
        }

        #[cold]
        #[inline(never)]
        fn $slow(d: $vec) -> (u8, $f, $f) {
            let m = d.x.abs().max(d.y.abs()).max(d.z.abs());
            let e = ((m.to_bits() >> $mant) & $emax).clamp(1, $emax - 2);
            let scale = <$f>::from_bits(($emax - 1 - e) << $mant);
            let (mut x, mut y, mut z) = (d.x * scale, d.y * scale, d.z * scale);
            if m == <$f>::INFINITY {
                let limit = |c: $f| if c.is_infinite() { c.signum() } else { 0.0 };
                (x, y, z) = (limit(x), limit(y), limit(z));
            }
            if m == 0.0 || d.is_nan() {
                (x, y, z) = (0.0, 0.0, 1.0);
            }
            let (_, face, u, v) = $core(x, y, z);
            (face as u8, u, v)
        }
    };
}

forward!(
    forward_f64,
    core_f64,
    slow_f64,
    f64,
    u64,
    DVec3,
    atan_quarter_f64,
    52,
    0x7ff_u64,
    1e-300,
    1e300
);
forward!(
    forward_f32,
    core_f32,
    slow_f32,
    f32,
    u32,
    Vec3,
    atan_quarter_f32,
    23,
    0xff_u32,
    1e-30,
    1e30
);

/// The inverse map from face coordinates (a, b) = (2u − 1, 2v − 1) ∈ [−1, 1]² of `face` (0..6) to a unit vector.
///
/// The face and the quarters are `u64`, as wide as the f64 lanes, so that vectorised code selects on them without
/// packing and unpacking bytes.
#[inline(always)]
fn inverse(face: u64, a: f64, b: f64) -> DVec3 {
    // Both the equatorial and the cap formulas, then selects: no jumps, for random texels.
    let cap = face >= 4;
    // Equatorial: z linear in b, the local longitude linear in a.
    let z_eq = 2.0 * b / 3.0;
    // Cap: which edge of its ring (a, b) lies on, with the same tie rule as the forward map.
    let (aa, ab) = (a.abs(), b.abs());
    let (apos, bpos) = (a > 0.0, b > 0.0);
    let adom = (aa > ab) | ((aa == ab) & (apos != bpos));
    // The ring radius max(|a|, |b|) is selected on its own condition, not on `adom`: `along / r` with both operands
    // selected on one condition would be split by LLVM into a division in each arm, which vectorised code runs both of.
    let r = if aa > ab { aa } else { ab };
    let (along, ring_quarter): (f64, u64) = if adom {
        if apos { (b, 0) } else { (-b, 2) }
    } else if bpos {
        (-a, 1)
    } else {
        (a, 3)
    };
    let tau = r * r / 3.0; // 1 − |z|
    let z_cap = if face == 4 { 1.0 - tau } else { tau - 1.0 };

    // Each condition is branched on once, all its values together: a second branch on it after heavy code would let
    // LLVM's jump threading duplicate that code into both arms.
    let (quarter, w, z, sin2_theta) = if cap {
        (ring_quarter, along / r.max(f64::MIN_POSITIVE), z_cap, tau * (2.0 - tau))
    } else {
        (face, a, z_eq, (1.0 - z_eq) * (1.0 + z_eq))
    };
    let sin_theta = sin2_theta.sqrt();
    let (sin_l, cos_l) = sincos_quarter(w);
    let (xl, yl) = (sin_theta * cos_l, sin_theta * sin_l);
    // Quarters 1, 2, 3 are quarter 0 turned by π/2, π, 3π/2 (selects rather than a jump, for random texels).
    let sign = if quarter >= 2 { -1.0 } else { 1.0 };
    let (x, y) = if quarter & 1 == 1 { (-yl, xl) } else { (xl, yl) };
    let (x, y) = (sign * x, sign * y);
    DVec3::new(x, y, z)
}
