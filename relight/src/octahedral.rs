//! The equal-area octahedral square (Clarberg 2008, "Fast Equal-Area Mapping of the (Hemi)Sphere using SIMD";
//! pbrt-v4's `EqualAreaSquareToSphere`/`EqualAreaSphereToSquare`): the whole sphere on one S×S face, without
//! seams inside it, every texel exactly 4π/S².
//!
//! With a = 2u − 1, b = 2v − 1 on the square [0, 1]², the upper hemisphere is the diamond |a| + |b| ≤ 1 and the
//! lower the four corners (folded over the diamond's edges, as the octahedron's lower faces unfold):
//!
//! ```math
//! r = 1 - \bigl|1 - |a| - |b|\bigr|, \quad
//! \varphi = \frac{\pi}{4}\Bigl(\frac{|b| - |a|}{r} + 1\Bigr), \quad
//! \omega = \Bigl(\operatorname{sgn}(a) \cos\varphi \, r\sqrt{2 - r^2},\;
//!   \operatorname{sgn}(b) \sin\varphi \, r\sqrt{2 - r^2},\;
//!   \operatorname{sgn}(1 - |a| - |b|)\,(1 - r^2)\Bigr).
//! ```
//!
//! Along a ring of constant r the map is linear in φ, and 1 − |z| = r² makes the area between rings linear in
//! r², so the Jacobian is the constant 4π per unit of (u, v): texel (i, j) = [i/S, (i + 1)/S) × [j/S, (j + 1)/S)
//! has solid angle 4π/S² (tested by exact quadrature of the Jacobian and by Monte Carlo).
//!
//! Computed in f64 with the exact `atan2` (pbrt uses a polynomial in f32); the inverse uses the cancellation-free
//! 1 − |z| = (x² + y²)/(1 + |z|).

use std::f64::consts::{FRAC_2_PI, FRAC_PI_4, PI};

use glam::{DVec2, DVec3};

use crate::error::{Error, Result};

/// The largest S: M = S² stays far below the texel indices' `u32` range, as the mapping crates' 2¹⁴.
pub const MAX_OCTAHEDRAL_N: u32 = 1 << 14;

/// The equal-area octahedral square of S×S texels; texel index = row·S + column, the column along u and the row
/// along v, centres at ((i + ½)/S, (j + ½)/S).
///
/// # Examples
/// ```
/// use relight::Octahedral;
/// let o = Octahedral::new(8)?;
/// assert_eq!(o.len(), 64);
/// let t = o.texel_index(glam::DVec3::new(0.3, -0.2, 0.9));
/// assert!(o.texel_center(t).dot(glam::DVec3::new(0.3, -0.2, 0.9).normalize()) > 0.9);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Octahedral {
    n: u32,
}

impl Octahedral {
    /// The square of `n`×`n` texels.
    ///
    /// # Errors
    /// [`Error::Resolution`] if `n` is 0 or above [`MAX_OCTAHEDRAL_N`].
    pub fn new(n: u32) -> Result<Octahedral> {
        if !(1..=MAX_OCTAHEDRAL_N).contains(&n) {
            return Err(Error::Resolution { n, reason: "the mappings support 1..=16384" });
        }
        Ok(Octahedral { n })
    }

    /// S, texels along each side.
    pub fn n(&self) -> u32 {
        self.n
    }

    /// The number of texels S².
    pub fn len(&self) -> usize {
        self.n as usize * self.n as usize
    }

    /// Always `false`: S ≥ 1.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The solid angle of every texel, 4π/S² steradians.
    pub fn texel_solid_angle(&self) -> f64 {
        4.0 * PI / self.len() as f64
    }

    /// The square coordinates (u, v) ∈ [0, 1]² of `dir` (any length; zero and NaN map to +z, the centre).
    pub fn face_uv(&self, dir: DVec3) -> DVec2 {
        sphere_to_square(dir)
    }

    /// The unit direction of `uv` (clamped to [0, 1]²).
    pub fn dir(&self, uv: DVec2) -> DVec3 {
        square_to_sphere(uv.clamp(DVec2::ZERO, DVec2::ONE))
    }

    /// The index of the texel containing `dir`: (⌊uS⌋, ⌊vS⌋) clamped to 0..S.
    pub fn texel_index(&self, dir: DVec3) -> usize {
        let uv = self.face_uv(dir);
        let n = self.n as f64;
        let last = self.n - 1;
        let i = ((uv.x * n) as u32).min(last) as usize;
        let j = ((uv.y * n) as u32).min(last) as usize;
        j * self.n as usize + i
    }

    /// The unit direction of texel `index`'s centre.
    ///
    /// # Panics
    /// If `index >= len()`.
    pub fn texel_center(&self, index: usize) -> DVec3 {
        assert!(index < self.len(), "texel {index} out of range 0..{}", self.len());
        let s = self.n as usize;
        let n = self.n as f64;
        self.dir(DVec2::new(((index % s) as f64 + 0.5) / n, ((index / s) as f64 + 0.5) / n))
    }
}

/// Clarberg's inverse map: the square coordinates of a direction.
fn sphere_to_square(dir: DVec3) -> DVec2 {
    let d = dir.try_normalize().unwrap_or(DVec3::Z);
    let (x, y, z) = (d.x.abs(), d.y.abs(), d.z.abs());
    // r = √(1 − |z|) without cancellation near the poles.
    let r = ((x * x + y * y) / (1.0 + z)).sqrt();
    let (a, b) = (x.max(y), x.min(y));
    // The angle within the octant as a fraction of a quarter turn, measured from the nearer axis.
    let mut phi = if a == 0.0 { 0.0 } else { b.atan2(a) * FRAC_2_PI };
    if x < y {
        phi = 1.0 - phi;
    }
    let mut v = phi * r;
    let mut u = r - v;
    if d.z < 0.0 {
        (u, v) = (1.0 - v, 1.0 - u);
    }
    let u = u.copysign(d.x);
    let v = v.copysign(d.y);
    DVec2::new(0.5 * (u + 1.0), 0.5 * (v + 1.0))
}

/// Clarberg's forward map: the direction of square coordinates in [0, 1]².
fn square_to_sphere(uv: DVec2) -> DVec3 {
    let (a, b) = (2.0 * uv.x - 1.0, 2.0 * uv.y - 1.0);
    let (ap, bp) = (a.abs(), b.abs());
    let signed_distance = 1.0 - (ap + bp);
    let r = 1.0 - signed_distance.abs();
    let phi = if r == 0.0 { 1.0 } else { (bp - ap) / r + 1.0 } * FRAC_PI_4;
    let z = (1.0 - r * r).copysign(signed_distance);
    let (sin, cos) = phi.sin_cos();
    let s = r * (2.0 - r * r).max(0.0).sqrt();
    DVec3::new(cos.copysign(a) * s, sin.copysign(b) * s, z).normalize()
}

#[cfg(test)]
mod tests;
