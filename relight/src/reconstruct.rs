//! How a pixel's reflectance between its captured light directions is reconstructed when explicit-direction
//! captures (an RTI dome, a light stage) are resampled onto a grid ([`Resampling`](crate::Resampling)).
//!
//! - [`Reconstruction::Nearest`]: each texel takes the capture nearest its centre, so the reflectance is
//!   piecewise constant over the captures' Voronoi cells (the light-stage practice, and the default).
//! - [`Reconstruction::Rbf`]: Gaussian radial basis functions centred on the captures, interpolating them
//!   exactly: with Φₜⱼ = φ(‖cₜ − ωⱼ‖) at texel centres cₜ and Kᵢⱼ = φ(‖ωᵢ − ωⱼ‖) between captures,
//!   ```math
//!   \hat P(c_t) = \sum_j (\Phi K^{-1})_{tj}\, P(\omega_j), \qquad \varphi(d) = e^{-d^2 / (2\sigma^2)}
//!   ```
//!   where d is the chord between unit vectors and σ = [`RBF_WIDTH_FACTOR`] × the chord of the median
//!   nearest-neighbour angle of the captures (φ restricted from ℝ³, so K is positive definite).
//! - [`Reconstruction::Hsh`]: a least-squares fit of hemispherical harmonics of degrees 0..=ORDER ((ORDER + 1)²
//!   functions; Gautron, Křivánek, Pattanaik and Bouatouch, "A novel hemispherical basis for accurate and
//!   efficient rendering", EGSR 2004): the real spherical harmonics at the direction whose polar angle θ̃
//!   has cos θ̃ = 2 cos θ − 1, the upper hemisphere stretched over the sphere.
//! - [`Reconstruction::Ptm`]: a least-squares fit of Malzbender's biquadratic polynomial texture map in the
//!   light's (x, y): a₀x² + a₁y² + a₂xy + a₃x + a₄y + a₅ (Malzbender, Gelb and Wolters, SIGGRAPH 2001).
//!
//! Least squares: with Bⱼₖ the basis at the captures and Hₜₖ at the texel centres, P̂ = H (BᵀB)⁻¹ Bᵀ P.
//! Every mode is a fixed linear map W (texels × captures), the same for every pixel, computed once in f64.
//!
//! **Texels with no light measured are zero**, in every mode: texels farther than the resampling's maximum
//! angle from every capture, and for HSH and PTM (which model the upper hemisphere only) texels whose centre is
//! below the horizon (z < 0). Values are reflectance samples P(x, cₜ) at the texel centres, in the units of the
//! reference images; lightmap construction weights them by ΔΩₜ as it does for any grid.

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par, Side};
use glam::DVec3;
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::sh::ShBasis;

/// The RBF kernel's width σ in units of the captures' median nearest-neighbour chord.
pub const RBF_WIDTH_FACTOR: f64 = 1.0;

/// The largest number of captures an interpolating reconstruction takes (its map holds texels × captures f64
/// values, and it solves a captures × captures system).
pub const MAX_INTERPOLATED_CAPTURES: usize = 4096;

/// Eigenvalues below this fraction of the largest make a system singular (a typed error, not a noisy map).
const MIN_RCOND: f64 = 1e-12;

/// How the reflectance between captured directions is reconstructed; see the [module docs](self).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Reconstruction {
    /// The nearest capture (piecewise constant over Voronoi cells).
    #[default]
    Nearest,
    /// Gaussian RBF interpolation of the captures.
    Rbf,
    /// A least-squares fit of hemispherical harmonics of degrees 0..=`order`.
    Hsh {
        /// The highest degree, 0..=[`Reconstruction::MAX_HSH_ORDER`].
        order: u32,
    },
    /// A least-squares fit of the biquadratic PTM (6 functions).
    Ptm,
}

impl Reconstruction {
    /// The `.lmap` and `.iai` metadata key recording a reconstruction other than nearest (absent: nearest).
    pub const METADATA_KEY: &'static str = "reconstruct";

    /// The highest HSH degree (81 functions).
    pub const MAX_HSH_ORDER: u32 = 8;

    /// Parses `nearest`, `rbf`, `ptm` or `hsh:ORDER` (the form [`Reconstruction::name`] writes).
    ///
    /// # Errors
    /// [`Error::Argument`] for anything else, or an order above [`Reconstruction::MAX_HSH_ORDER`].
    pub fn parse(s: &str) -> Result<Reconstruction> {
        let lower = s.to_ascii_lowercase();
        match lower.as_str() {
            "nearest" => return Ok(Reconstruction::Nearest),
            "rbf" => return Ok(Reconstruction::Rbf),
            "ptm" => return Ok(Reconstruction::Ptm),
            _ => {}
        }
        let order = lower
            .strip_prefix("hsh:")
            .filter(|o| !o.is_empty() && o.bytes().all(|b| b.is_ascii_digit()))
            .and_then(|o| o.parse::<u32>().ok())
            .ok_or_else(|| {
                Error::argument(format!(
                    "reconstruction {s:?} is not nearest, rbf, ptm or hsh:ORDER"
                ))
            })?;
        if order > Self::MAX_HSH_ORDER {
            return Err(Error::argument(format!(
                "HSH order {order} above {}",
                Self::MAX_HSH_ORDER
            )));
        }
        Ok(Reconstruction::Hsh { order })
    }

    /// The reconstruction recorded in `metadata` under [`Reconstruction::METADATA_KEY`]; nearest if absent (files
    /// written before the key existed).
    ///
    /// # Errors
    /// As [`Reconstruction::parse`].
    pub fn from_metadata(metadata: &iai_io::Metadata) -> Result<Reconstruction> {
        metadata.get(Self::METADATA_KEY).map_or(Ok(Reconstruction::Nearest), |v| Self::parse(v))
    }

    /// `nearest`, `rbf`, `ptm` or `hsh:ORDER`.
    pub fn name(&self) -> String {
        match self {
            Reconstruction::Nearest => "nearest".into(),
            Reconstruction::Rbf => "rbf".into(),
            Reconstruction::Hsh { order } => format!("hsh:{order}"),
            Reconstruction::Ptm => "ptm".into(),
        }
    }

    /// Whether the mode models the upper hemisphere only (texels below the horizon are zero).
    pub fn is_hemispherical(&self) -> bool {
        matches!(self, Reconstruction::Hsh { .. } | Reconstruction::Ptm)
    }

    /// The number of basis functions of a least-squares mode (HSH, PTM), `None` otherwise.
    pub fn functions(&self) -> Option<usize> {
        match self {
            Reconstruction::Hsh { order } => Some((*order as usize + 1).pow(2)),
            Reconstruction::Ptm => Some(6),
            _ => None,
        }
    }
}

impl std::fmt::Display for Reconstruction {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.name())
    }
}

/// The map W (row-major, `targets.len()` rows of `captures.len()`) of an interpolating or fitting `mode` from
/// values at `captures` (unit vectors) to values at `targets` (unit vectors); rows of targets with `lit[t]`
/// false stay zero. `spacing` is the captures' median nearest-neighbour angle (radians).
///
/// # Errors
/// [`Error::Argument`] for nearest (not a dense map), more than [`MAX_INTERPOLATED_CAPTURES`] captures, fewer
/// captures than a fit's functions, a capture below the horizon for a hemispherical mode, or a singular system
/// (e.g. captures on one ring for a fit with more functions than the ring determines).
pub(crate) fn linear_map(
    mode: Reconstruction,
    captures: &[DVec3],
    targets: &[DVec3],
    lit: &[bool],
    spacing: f64,
) -> Result<Vec<f64>> {
    let mc = captures.len();
    if mc > MAX_INTERPOLATED_CAPTURES {
        return Err(Error::argument(format!(
            "{mc} captures: {mode} reconstruction takes at most {MAX_INTERPOLATED_CAPTURES}"
        )));
    }
    if mode.is_hemispherical()
        && let Some(j) = captures.iter().position(|d| d.z < -1e-6)
    {
        return Err(Error::argument(format!(
            "capture {j} {:?} is below the horizon: {mode} models the upper hemisphere only",
            captures[j].to_array()
        )));
    }
    match mode {
        Reconstruction::Nearest => {
            Err(Error::argument("nearest reconstruction is not a dense map".to_owned()))
        }
        Reconstruction::Rbf => {
            let chord = 2.0 * (spacing / 2.0).sin();
            let sigma = RBF_WIDTH_FACTOR * chord.max(1e-6);
            let phi =
                |a: DVec3, b: DVec3| (-(a - b).length_squared() / (2.0 * sigma * sigma)).exp();
            let k = Mat::<f64>::from_fn(mc, mc, |i, j| phi(captures[i], captures[j]));
            let kinv = inverse_spd(k, "the RBF system (captures × captures)")?;
            // W = Φ K⁻¹, row t = Σᵢ φ(cₜ, ωᵢ) K⁻¹ᵢⱼ.
            let rows: Vec<Vec<f64>> = targets
                .par_iter()
                .zip(lit)
                .map(|(&c, &lit)| {
                    let mut row = vec![0.0; mc];
                    if lit {
                        for i in 0..mc {
                            let f = phi(c, captures[i]);
                            if f > 0.0 {
                                for (r, j) in row.iter_mut().zip(0..mc) {
                                    *r += f * kinv[(i, j)];
                                }
                            }
                        }
                    }
                    row
                })
                .collect();
            Ok(rows.concat())
        }
        Reconstruction::Hsh { .. } | Reconstruction::Ptm => {
            let kf = mode.functions().expect("a fit");
            if mc < kf {
                return Err(Error::argument(format!(
                    "{mode} fits {kf} functions: {mc} captures are too few"
                )));
            }
            let basis = FitBasis::new(mode)?;
            let b = Mat::<f64>::from_fn(mc, kf, |_, _| 0.0);
            let mut b = b;
            let mut row = vec![0.0; kf];
            for (j, &d) in captures.iter().enumerate() {
                basis.eval(d, &mut row);
                for (k, v) in row.iter().enumerate() {
                    b[(j, k)] = *v;
                }
            }
            let mut gram = Mat::<f64>::zeros(kf, kf);
            matmul(gram.as_mut(), Accum::Replace, b.transpose(), b.as_ref(), 1.0, Par::Seq);
            let ginv = inverse_spd(gram, &format!("the {mode} normal equations"))?;
            // P̂ = H (BᵀB)⁻¹ Bᵀ P: the fit's map from captures to coefficients, then H per texel.
            let mut fit = Mat::<f64>::zeros(kf, mc);
            matmul(fit.as_mut(), Accum::Replace, ginv.as_ref(), b.transpose(), 1.0, Par::Seq);
            let rows: Vec<Vec<f64>> = targets
                .par_iter()
                .zip(lit)
                .map(|(&c, &lit)| {
                    let mut out = vec![0.0; mc];
                    if lit && c.z >= 0.0 {
                        let mut h = vec![0.0; kf];
                        basis.eval(c, &mut h);
                        for (k, hk) in h.iter().enumerate() {
                            for (o, j) in out.iter_mut().zip(0..mc) {
                                *o += hk * fit[(k, j)];
                            }
                        }
                    }
                    out
                })
                .collect();
            Ok(rows.concat())
        }
    }
}

/// The inverse of a symmetric positive-definite matrix by its eigendecomposition, refusing a singular one.
fn inverse_spd(a: Mat<f64>, what: &str) -> Result<Mat<f64>> {
    if !(0..a.nrows()).all(|i| (0..a.ncols()).all(|j| a[(i, j)].is_finite())) {
        return Err(Error::non_finite(what.to_owned(), f64::NAN));
    }
    let evd = a
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| Error::argument(format!("{what}: the eigendecomposition failed: {e:?}")))?;
    let (u, s) = (evd.U(), evd.S());
    let n = a.nrows();
    let largest = (0..n).map(|i| s[i].abs()).fold(0.0, f64::max);
    let smallest = (0..n).map(|i| s[i]).fold(f64::INFINITY, f64::min);
    if smallest.is_nan() || smallest <= MIN_RCOND * largest {
        return Err(Error::argument(format!(
            "{what} is singular (eigenvalues {smallest:.3e} to {largest:.3e}): the captures do not determine it"
        )));
    }
    let mut scaled = u.to_owned();
    for j in 0..n {
        let inv = 1.0 / s[j];
        for i in 0..n {
            scaled[(i, j)] *= inv;
        }
    }
    let mut out = Mat::<f64>::zeros(n, n);
    matmul(out.as_mut(), Accum::Replace, scaled.as_ref(), u.transpose(), 1.0, Par::Seq);
    Ok(out)
}

/// The functions of a least-squares reconstruction.
enum FitBasis {
    Hsh(ShBasis),
    Ptm,
}

impl FitBasis {
    fn new(mode: Reconstruction) -> Result<FitBasis> {
        match mode {
            Reconstruction::Hsh { order } => Ok(FitBasis::Hsh(ShBasis::new(order)?)),
            _ => Ok(FitBasis::Ptm),
        }
    }

    /// The functions at unit direction `d` (z ≥ 0; slightly negative z is taken as the horizon).
    fn eval(&self, d: DVec3, out: &mut [f64]) {
        match self {
            FitBasis::Hsh(sh) => {
                let z = d.z.clamp(0.0, 1.0);
                let c = 2.0 * z - 1.0;
                let s = (1.0 - c * c).max(0.0).sqrt();
                let rho = d.x.hypot(d.y);
                let (cp, sp) = if rho > 0.0 { (d.x / rho, d.y / rho) } else { (1.0, 0.0) };
                sh.eval(DVec3::new(s * cp, s * sp, c), out);
            }
            FitBasis::Ptm => {
                let (x, y) = (d.x, d.y);
                out.copy_from_slice(&[x * x, y * y, x * y, x, y, 1.0]);
            }
        }
    }
}

#[cfg(test)]
mod tests;
