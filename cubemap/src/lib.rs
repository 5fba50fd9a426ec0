//! The cube-map spherical mapping: six gnomonic faces in GPU order, with exact per-texel solid angles.
//!
//! A direction is projected from the centre of the sphere onto the cube [−1, 1]³; each face is an N×N grid of texels.
//! This is the layout of GPU cube-map textures (OpenGL `GL_TEXTURE_CUBE_MAP_*`, Direct3D `TextureCube`), and the grid of the Haar-wavelet relighting of Ng, Ramamoorthi and Hanrahan (2003).
//! [`Cubemap`] holds N and maps directions to faces, face coordinates (u, v) and texels, and back: texel centres and corners, the inverse map [`Cubemap::dir`], neighbours across face seams, and the exact solid angle of every texel ([`Cubemap::texel_solid_angle`]).
//!
//! # Should I use this crate?
//!
//! Use `cubemap` to read or write GPU cube maps, or as a baseline.
//! Its texels are not equal in area: at N = 32 a texel at a face centre has 4.86 times the solid angle of a corner texel, a ratio that tends to 3√3 ≈ 5.196 as N grows.
//! When every texel should carry the same weight, use the companion `isocube` crate, whose texels all have solid angle 4π/(6N²) and whose API has the same shape.
//!
//! # Conventions
//!
//! Faces in the usual GPU order 0–5 = +X, −X, +Y, −Y, +Z, −Z.
//! For a direction (x, y, z) whose largest component in magnitude is `ma`, the face coordinates follow the OpenGL / Direct3D table, applied to the world axes as they are (no axis swap):
//!
//! | face | ma | sc | tc |
//! |------|----|----|----|
//! | 0 +X | x  | −z | −y |
//! | 1 −X | x  | +z | −y |
//! | 2 +Y | y  | +x | +z |
//! | 3 −Y | y  | +x | −z |
//! | 4 +Z | z  | +x | −y |
//! | 5 −Z | z  | −x | −y |
//!
//! ```math
//! u = \frac{1}{2}\left(\frac{s_c}{|m_a|} + 1\right), \qquad v = \frac{1}{2}\left(\frac{t_c}{|m_a|} + 1\right).
//! ```
//!
//! ```text
//!   The faces unfolded, seen from inside the cube (the GPU's view), v growing downwards:
//!
//!                 ┌──────┐
//!                 │  +Y  │
//!          ┌──────┼──────┼──────┬──────┐
//!          │  −X  │  +Z  │  +X  │  −Z  │     ·──► u
//!          └──────┼──────┼──────┴──────┘     │
//!                 │  −Y  │                   ▼ v
//!                 └──────┘
//! ```
//!
//! - **Texels** are the uniform N×N grid in (u, v): texel (i, j) = (⌊uN⌋, ⌊vN⌋), clamped to N − 1; index face·N² + j·N + i; centre at ((i + ½)/N, (j + ½)/N).
//! - **Ties on cube edges and corners**: the major axis is chosen with priority X, then Y, then Z: X if |x| ≥ |y| and |x| ≥ |z|, else Y if |y| ≥ |z|, else Z.
//!   So a direction on an edge between an X face and a Y or Z face goes to the X face, one between a Y and a Z face to the Y face, and the eight cube corners to the X faces.
//!   The major component is never zero there, so its sign picks the face without ambiguity.
//! - **Degenerate input.** [`Cubemap::texel`] and [`Cubemap::face_uv`] never panic: the zero vector and vectors with a NaN component give the direction +z (face 4, uv = (½, ½)); infinite components give the limit direction (each infinite component ±1, the finite ones 0).
//!   [`Cubemap::try_texel`] returns an error for all of these.
//!   The batch lookups [`Cubemap::texels`] and [`Cubemap::texels_f64`] follow the same contract element by element: `out[k]` is always a valid index (below 6N²), equal to the single lookup of `dirs[k]`, so the zero vector and NaN directions give the index of the +z centre texel; they never panic, overflow checks on or off.
//!   Lengths from 1e-308 to 1e308 are fine: the input is first scaled by an exact power of two.
//!
//! # Examples
//!
//! ```
//! use glam::DVec3;
//! use cubemap::{Cubemap, Texel};
//!
//! let cube = Cubemap::new(32)?;
//! let t = cube.texel(DVec3::new(0.2, 0.1, -1.0));
//! assert_eq!(t.face, 5); // −Z
//! assert_eq!(cube.try_texel(cube.texel_center(t))?, t);
//!
//! // Solid angles are exact and sum to 4π.
//! let total: f64 = cube.texel_iter().map(|t| cube.texel_solid_angle(t)).sum();
//! assert!((total - 4.0 * std::f64::consts::PI).abs() < 1e-12);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # Crate features
//!
//! - `serde`: `Serialize`/`Deserialize` for [`Texel`] and for [`Cubemap`] (as its N, validated when read).
#![forbid(unsafe_code)]

use glam::{DVec2, DVec3, Vec2, Vec3};
use std::fmt;

#[cfg(test)]
mod tests;

/// One texel: face 0–5 (+X, −X, +Y, −Y, +Z, −Z) and the column `i` (along u) and row `j` (along v), both in 0..N.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Texel {
    /// The face, in GPU order: 0 +X, 1 −X, 2 +Y, 3 −Y, 4 +Z, 5 −Z.
    pub face: u8,
    /// The column, along u, in 0..N.
    pub i: u32,
    /// The row, along v, in 0..N.
    pub j: u32,
}

/// What can go wrong with a cube map.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum Error {
    /// The resolution is zero or above [`Cubemap::MAX_N`].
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
        /// Number of directions given.
        dirs: usize,
        /// Number of output slots given.
        out: usize,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Error::Resolution { n, max } => {
                write!(f, "cube-map resolution {n} is out of range 1..={max}")
            }
            Error::Direction { dir: [x, y, z] } => {
                write!(f, "direction ({x}, {y}, {z}) is zero or not finite")
            }
            Error::LengthMismatch { dirs, out } => {
                write!(f, "{dirs} directions but {out} output slots")
            }
        }
    }
}

impl std::error::Error for Error {}

/// The cube map of resolution N: six gnomonic faces of N×N texels, in GPU face order.
///
/// A `Copy` value; construct it once with [`Cubemap::new`] and call its methods.
/// See the [crate docs](crate) for the conventions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "u32", into = "u32"))]
pub struct Cubemap {
    n: u32,
}

impl TryFrom<u32> for Cubemap {
    type Error = Error;
    fn try_from(n: u32) -> Result<Cubemap, Error> {
        Cubemap::new(n)
    }
}

impl From<Cubemap> for u32 {
    fn from(cube: Cubemap) -> u32 {
        cube.n
    }
}

/// The frame of each face as integer axis vectors (A, S, T), read off the (ma, sc, tc) table:
/// the point of face coordinates (sc, tc) is A + sc·S + tc·T.
const FRAMES: [[[i64; 3]; 3]; 6] = [
    [[1, 0, 0], [0, 0, -1], [0, -1, 0]],
    [[-1, 0, 0], [0, 0, 1], [0, -1, 0]],
    [[0, 1, 0], [1, 0, 0], [0, 0, 1]],
    [[0, -1, 0], [1, 0, 0], [0, 0, -1]],
    [[0, 0, 1], [1, 0, 0], [0, -1, 0]],
    [[0, 0, -1], [-1, 0, 0], [0, -1, 0]],
];

/// The batch loop: chunks of eight through the branch-free core (which the compiler vectorises), and any chunk with
/// a direction outside the core's range again one by one through the exact path.
macro_rules! batch {
    ($cube:expr, $dirs:expr, $out:expr, $core:ident, $cell:ident, $single:ident) => {{
        const CHUNK: usize = 8;
        let cube = $cube;
        let n = cube.n;
        let mut dirs = $dirs.chunks_exact(CHUNK);
        let mut out = $out.chunks_exact_mut(CHUNK);
        for (d, o) in (&mut dirs).zip(&mut out) {
            let mut ok = true;
            for k in 0..CHUNK {
                let (good, face, u, v) = $core(d[k].x, d[k].y, d[k].z);
                let (i, j) = (cube.$cell(u), cube.$cell(v));
                o[k] = (u32::from(face) * n + j) * n + i;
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

impl Cubemap {
    /// The largest supported resolution, 2¹⁴: 6·N² texel indices then still fit in a `u32`.
    pub const MAX_N: u32 = 1 << 14;

    /// The number of faces.
    pub const FACES: u8 = 6;

    /// The faces' names in index order.
    pub const FACE_NAMES: [&'static str; 6] = ["+X", "-X", "+Y", "-Y", "+Z", "-Z"];

    /// The cube map with N×N texels per face.
    ///
    /// # Errors
    ///
    /// [`Error::Resolution`] if `n` is 0 or above [`Cubemap::MAX_N`].
    ///
    /// # Examples
    ///
    /// ```
    /// let cube = cubemap::Cubemap::new(16)?;
    /// assert_eq!(cube.len(), 6 * 16 * 16);
    /// assert!(cubemap::Cubemap::new(0).is_err());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(n: u32) -> Result<Cubemap, Error> {
        if n == 0 || n > Self::MAX_N {
            return Err(Error::Resolution { n, max: Self::MAX_N });
        }
        Ok(Cubemap { n })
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

    /// Always `false`: a cube map has at least six texels.
    #[inline]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Whether `t` is a texel of this cube map (face < 6, i and j < N).
    #[inline]
    pub fn contains(&self, t: Texel) -> bool {
        t.face < Self::FACES && t.i < self.n && t.j < self.n
    }

    /// The index of `t`: face·N² + j·N + i.
    ///
    /// # Panics
    ///
    /// If `t` is not a texel of this cube map (see [`Cubemap::contains`]).
    #[inline]
    pub fn index(&self, t: Texel) -> usize {
        assert!(self.contains(t), "{t:?} is not a texel of a cube map with N = {}", self.n);
        let n = self.n as usize;
        (t.face as usize * n + t.j as usize) * n + t.i as usize
    }

    /// The texel with index `index`; the inverse of [`Cubemap::index`].
    ///
    /// # Panics
    ///
    /// If `index` ≥ [`Cubemap::len`]; see [`Cubemap::try_texel_at`].
    #[inline]
    pub fn texel_at(&self, index: usize) -> Texel {
        match self.try_texel_at(index) {
            Some(t) => t,
            None => panic!("texel index {index} is out of range 0..{}", self.len()),
        }
    }

    /// The texel with index `index`, or `None` if `index` ≥ [`Cubemap::len`].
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
    /// Never panics: see the crate docs' Conventions for ties, zero, NaN and infinite input.
    /// Always equal to (⌊uN⌋, ⌊vN⌋) of [`Cubemap::face_uv`], clamped to N − 1.
    ///
    /// See also [`Cubemap::try_texel`], [`Cubemap::texel_index`], [`Cubemap::texel_f32`].
    ///
    /// # Examples
    ///
    /// ```
    /// use glam::DVec3;
    /// let cube = cubemap::Cubemap::new(4)?;
    /// let t = cube.texel(DVec3::new(-1.0, 0.0, 0.0));
    /// assert_eq!((t.face, t.i, t.j), (1, 2, 2));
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

    /// The face and face coordinates (u, v) ∈ [0, 1]² of direction `dir` (any length).
    ///
    /// Independent of N. Degenerate input is handled as in [`Cubemap::texel`].
    ///
    /// # Examples
    ///
    /// ```
    /// use glam::{DVec2, DVec3};
    /// let cube = cubemap::Cubemap::new(1)?;
    /// // +X face: sc = −z, tc = −y.
    /// assert_eq!(cube.face_uv(DVec3::new(2.0, -1.0, 1.0)), (0, DVec2::new(0.25, 0.75)));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    #[inline]
    pub fn face_uv(&self, dir: DVec3) -> (u8, DVec2) {
        let (face, u, v) = forward_f64(dir);
        (face, DVec2::new(u, v))
    }

    /// The unit direction of face coordinates `uv` on `face`; the inverse of [`Cubemap::face_uv`].
    ///
    /// `uv` is clamped to [0, 1]² (a NaN coordinate counts as 0).
    ///
    /// # Panics
    ///
    /// If `face` ≥ 6.
    #[inline]
    pub fn dir(&self, face: u8, uv: DVec2) -> DVec3 {
        assert!(face < Self::FACES, "face {face} is out of range 0..6");
        let uv = uv.clamp(DVec2::ZERO, DVec2::ONE);
        inverse(face, 2.0 * uv.x - 1.0, 2.0 * uv.y - 1.0)
    }

    /// The unit direction of the centre of texel `t`, the image of ((i + ½)/N, (j + ½)/N).
    ///
    /// # Panics
    ///
    /// If `t` is not a texel of this cube map.
    #[inline]
    pub fn texel_center(&self, t: Texel) -> DVec3 {
        assert!(self.contains(t), "{t:?} is not a texel of a cube map with N = {}", self.n);
        let n = f64::from(self.n);
        inverse(t.face, (f64::from(2 * t.i + 1) - n) / n, (f64::from(2 * t.j + 1) - n) / n)
    }

    /// The unit directions of the four corners of texel `t`, counter-clockwise in (u, v):
    /// (i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1), each divided by N.
    ///
    /// Texel edges are great-circle arcs, so a texel is the spherical quadrilateral of its corners.
    ///
    /// # Panics
    ///
    /// If `t` is not a texel of this cube map.
    pub fn texel_corners(&self, t: Texel) -> [DVec3; 4] {
        assert!(self.contains(t), "{t:?} is not a texel of a cube map with N = {}", self.n);
        let (a0, a1, b0, b1) = self.edges(t);
        [
            inverse(t.face, a0, b0),
            inverse(t.face, a1, b0),
            inverse(t.face, a1, b1),
            inverse(t.face, a0, b1),
        ]
    }

    /// The exact solid angle of texel `t` in steradians.
    ///
    /// The texel is split along a diagonal into two planar triangles of the face plane at distance 1, and each triangle's solid angle is taken from the formula of Van Oosterom and Strackee (1983),
    /// ```math
    /// \tan\frac{\Omega}{2} = \frac{|\mathbf a \cdot (\mathbf b \times \mathbf c)|}{abc + (\mathbf a\cdot\mathbf b)c + (\mathbf a\cdot\mathbf c)b + (\mathbf b\cdot\mathbf c)a},
    /// ```
    /// whose terms are all positive here, with the triple product equal to the texel's area (2/N)² in the face plane.
    /// Unlike the usual difference of arctangents at the four corners, it suffers no cancellation: the result is within a few ulps for every N.
    ///
    /// # Panics
    ///
    /// If `t` is not a texel of this cube map.
    ///
    /// # Examples
    ///
    /// ```
    /// let cube = cubemap::Cubemap::new(1)?;
    /// let t = cube.texel_at(0);
    /// assert!((cube.texel_solid_angle(t) - 4.0 * std::f64::consts::PI / 6.0).abs() < 1e-15);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn texel_solid_angle(&self, t: Texel) -> f64 {
        assert!(self.contains(t), "{t:?} is not a texel of a cube map with N = {}", self.n);
        let (a0, a1, b0, b1) = self.edges(t);
        let side = 2.0 / f64::from(self.n);
        let area = side * side;
        let c = [
            DVec3::new(a0, b0, 1.0),
            DVec3::new(a1, b0, 1.0),
            DVec3::new(a1, b1, 1.0),
            DVec3::new(a0, b1, 1.0),
        ];
        let len = c.map(DVec3::length);
        let triangle = |p: usize, q: usize, r: usize| {
            let den = len[p] * len[q] * len[r]
                + c[p].dot(c[q]) * len[r]
                + c[p].dot(c[r]) * len[q]
                + c[q].dot(c[r]) * len[p];
            2.0 * area.atan2(den)
        };
        triangle(0, 1, 2) + triangle(0, 2, 3)
    }

    /// The four texels sharing an edge with `t`, across face seams too, in the order of the edges
    /// u = (i + 1)/N, u = i/N, v = (j + 1)/N, v = j/N of `t`.
    ///
    /// The relation is symmetric, and `t` shares two corners with each neighbour (corners 1, 2 across
    /// the first edge, 0, 3 across the second, 2, 3 across the third and 0, 1 across the fourth, in the
    /// order of [`Cubemap::texel_corners`]).
    ///
    /// # Panics
    ///
    /// If `t` is not a texel of this cube map.
    pub fn neighbours(&self, t: Texel) -> [Texel; 4] {
        assert!(self.contains(t), "{t:?} is not a texel of a cube map with N = {}", self.n);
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
    /// Computed like [`Cubemap::texel`], in f32: u and v agree with the f64 path to about 1e-7 (the worst over 1M random
    /// directions is 6.5e-8), so the texel differs only for directions that close to a texel edge.
    #[inline]
    pub fn texel_f32(&self, dir: Vec3) -> Texel {
        let (face, u, v) = forward_f32(dir);
        Texel { face, i: self.cell_f32(u), j: self.cell_f32(v) }
    }

    /// The index of the texel containing `dir`, computed in f32 (see [`Cubemap::texel_f32`]).
    #[inline]
    pub fn texel_index_f32(&self, dir: Vec3) -> usize {
        let (face, u, v) = forward_f32(dir);
        let n = self.n as usize;
        (face as usize * n + self.cell_f32(v) as usize) * n + self.cell_f32(u) as usize
    }

    /// The face and face coordinates of `dir`, computed in f32 (see [`Cubemap::face_uv`]).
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
    pub fn texels(&self, dirs: &[Vec3], out: &mut [u32]) -> Result<(), Error> {
        if dirs.len() != out.len() {
            return Err(Error::LengthMismatch { dirs: dirs.len(), out: out.len() });
        }
        batch!(self, dirs, out, core_f32, cell_f32, texel_index_f32);
        Ok(())
    }

    /// Texel indices of many directions at once, in f64: `out[k] = texel_index(dirs[k])`; never panics, as
    /// the f32 batch.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] if the slices differ in length; `out` is then untouched.
    pub fn texels_f64(&self, dirs: &[DVec3], out: &mut [u32]) -> Result<(), Error> {
        if dirs.len() != out.len() {
            return Err(Error::LengthMismatch { dirs: dirs.len(), out: out.len() });
        }
        batch!(self, dirs, out, core_f64, cell_f64, texel_index);
        Ok(())
    }

    /// Face coordinates (2u − 1, 2v − 1) of the edges of texel `t`: (a0, a1, b0, b1).
    fn edges(&self, t: Texel) -> (f64, f64, f64, f64) {
        let n = f64::from(self.n);
        let edge = |k: u32| (2.0 * f64::from(k) - n) / n;
        (edge(t.i), edge(t.i + 1), edge(t.j), edge(t.j + 1))
    }

    /// ⌊cN⌋ clamped to 0..=N − 1, for any c: NaN gives 0, so the result is always a valid cell.
    ///
    /// Computed without a float-to-integer conversion, whose saturating semantics the compiler does not vectorise:
    /// adding 2⁵² rounds x = cN to the nearest integer k in the low mantissa bits, and k − 1 is taken where k > x.
    /// The batch loops rely on the range: a chunk's discarded fast-path result (NaN for a zero direction) must not
    /// make the index arithmetic overflow.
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
/// `$core` is branch-free (so that the batch loops vectorise) and exact for vectors whose squared length lies in
/// [`$lo`, `$hi`]; it says whether that held. `$name` takes any vector: outside that range (tiny, huge, zero,
/// infinite, NaN) it falls back to `$slow`, which first scales the input exactly by a power of two so that its largest
/// component lies in [1, 4) (the reciprocal of a subnormal would overflow), and turns zero and NaN into +z and
/// infinite vectors into their limit direction. Scaling by a power of two changes no rounding.
macro_rules! forward {
    ($name:ident, $core:ident, $slow:ident, $f:ty, $vec:ty, $mant:expr, $emax:expr, $lo:expr, $hi:expr) => {
        #[inline(always)]
        fn $core(x: $f, y: $f, z: $f) -> (bool, u8, $f, $f) {
            let n2 = x * x + y * y + z * z;
            let ok = ($lo..=$hi).contains(&n2);
            let (ax, ay, az) = (x.abs(), y.abs(), z.abs());
            let xm = (ax >= ay) & (ax >= az);
            let ym = !xm & (ay >= az);
            let neg = if xm {
                x < 0.0
            } else if ym {
                y < 0.0
            } else {
                z < 0.0
            };
            let ma = if xm {
                ax
            } else if ym {
                ay
            } else {
                az
            };
            let sc = if xm {
                if neg { z } else { -z }
            } else if ym | !neg {
                x
            } else {
                -x
            };
            let tc = if ym { if neg { -z } else { z } } else { -y };
            let face = if xm {
                0
            } else if ym {
                2
            } else {
                4
            } + u8::from(neg);
            let half_inv = 0.5 / ma;
            (
                ok,
                face,
                (0.5 + sc * half_inv).max(0.0).min(1.0),
                (0.5 + tc * half_inv).max(0.0).min(1.0),
            )
        }

        #[inline(always)]
        fn $name(d: $vec) -> (u8, $f, $f) {
            match $core(d.x, d.y, d.z) {
                (true, face, u, v) => (face, u, v),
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
            (face, u, v)
        }
    };
}

forward!(forward_f64, core_f64, slow_f64, f64, DVec3, 52, 0x7ff_u64, 1e-300, 1e300);
forward!(forward_f32, core_f32, slow_f32, f32, Vec3, 23, 0xff_u32, 1e-30, 1e30);

/// The inverse map from face coordinates (a, b) = (2u − 1, 2v − 1) ∈ [−1, 1]² to a unit vector.
#[inline(always)]
fn inverse(face: u8, a: f64, b: f64) -> DVec3 {
    let [ax, s, t] = FRAMES[face as usize];
    let axis = |v: [i64; 3]| DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64);
    let p = axis(ax) + a * axis(s) + b * axis(t);
    p / (1.0 + a * a + b * b).sqrt()
}
