//! Real spherical harmonics: the low-frequency baseline basis.
//!
//! Real, orthonormal over the sphere (∫ Yₖ Yₖ' dω = δₖₖ'), without the Condon–Shortley phase (so Y₁¹ ∝ +x),
//! degrees l = 0..=order, index k = l² + l + m with m ∈ [−l, l] (as `iai_io::Basis::Sh`):
//!
//! ```math
//! Y_l^m = \begin{cases}
//! \sqrt{2}\,\bar P_l^m(\cos\theta)\cos(m\varphi) & m > 0\\
//! \bar P_l^0(\cos\theta) & m = 0\\
//! \sqrt{2}\,\bar P_l^{|m|}(\cos\theta)\sin(|m|\varphi) & m < 0
//! \end{cases}
//! \qquad \bar P_l^m = \sqrt{\tfrac{2l+1}{4\pi}\tfrac{(l-m)!}{(l+m)!}}\,P_l^m .
//! ```
//!
//! The normalised Legendre functions P̄ come from the standard three-term recurrences on the normalised values
//! (no factorials, no unnormalised intermediate), and cos mφ, sin mφ from complex multiplication, so evaluation
//! is stable to high degree (the tests hold orthonormality to 1e-12 at order 40).

use glam::DVec3;

use crate::error::{Error, Result};

/// Real spherical harmonics up to degree `order`, with the recurrence coefficients precomputed.
///
/// # Examples
/// ```
/// use glam::DVec3;
/// use relight::ShBasis;
/// let sh = ShBasis::new(2)?;
/// assert_eq!(sh.len(), 9);
/// let mut y = vec![0.0; sh.len()];
/// sh.eval(DVec3::new(1.0, 0.0, 0.0), &mut y);
/// let c1 = (3.0 / (4.0 * std::f64::consts::PI)).sqrt();
/// assert!((y[ShBasis::index(1, 1)] - c1).abs() < 1e-15); // Y₁¹ = √(3/4π)·x
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct ShBasis {
    order: u32,
    /// Recurrence factors a(l, m), b(l, m) at index l² + l + m (m ≥ 0), and √((2m+1)/(2m)) at index m.
    a: Vec<f64>,
    b: Vec<f64>,
    diag: Vec<f64>,
}

impl ShBasis {
    /// The highest supported degree.
    pub const MAX_ORDER: u32 = 1023;

    /// The harmonics of degrees 0..=`order`, M = (order + 1)² functions.
    ///
    /// # Errors
    /// [`Error::Argument`] if `order > MAX_ORDER`.
    pub fn new(order: u32) -> Result<ShBasis> {
        if order > Self::MAX_ORDER {
            return Err(Error::argument(format!("SH order {order} above {}", Self::MAX_ORDER)));
        }
        let len = (order as usize + 1).pow(2);
        let (mut a, mut b) = (vec![0.0; len], vec![0.0; len]);
        for l in 2..=order as usize {
            for m in 0..=l - 2 {
                let (lf, mf) = (l as f64, m as f64);
                a[l * l + l + m] = ((4.0 * lf * lf - 1.0) / (lf * lf - mf * mf)).sqrt();
                b[l * l + l + m] =
                    (((lf - 1.0).powi(2) - mf * mf) / (4.0 * (lf - 1.0).powi(2) - 1.0)).sqrt();
            }
        }
        let diag = (0..=order as usize)
            .map(|m| if m == 0 { 0.0 } else { ((2 * m + 1) as f64 / (2 * m) as f64).sqrt() })
            .collect();
        Ok(ShBasis { order, a, b, diag })
    }

    /// The highest degree.
    pub fn order(&self) -> u32 {
        self.order
    }

    /// The number of functions M = (order + 1)².
    pub fn len(&self) -> usize {
        self.a.len()
    }

    /// Always `false`: degree 0 is always there.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The index k = l² + l + m of degree `l`, order `m` (|m| ≤ l).
    pub const fn index(l: u32, m: i32) -> usize {
        (l as i64 * l as i64 + l as i64 + m as i64) as usize
    }

    /// The degree and order (l, m) of index `k`.
    pub fn degree_order(k: usize) -> (u32, i32) {
        let l = (k as f64).sqrt() as usize;
        // Correct the float estimate, exact for every k that fits.
        let l = if (l + 1) * (l + 1) <= k {
            l + 1
        } else if l * l > k {
            l - 1
        } else {
            l
        };
        (l as u32, k as i32 - (l * l + l) as i32)
    }

    /// Evaluates every Yₖ at direction `dir` (any non-zero length; zero or non-finite gives +z) into `out`.
    ///
    /// # Panics
    /// If `out.len() != len()`.
    pub fn eval(&self, dir: DVec3, out: &mut [f64]) {
        assert_eq!(out.len(), self.len(), "one value per SH function");
        let d = dir.try_normalize().unwrap_or(DVec3::Z);
        let z = d.z;
        let s = d.x.hypot(d.y);
        let (cphi, sphi) = if s > 0.0 { (d.x / s, d.y / s) } else { (1.0, 0.0) };
        let order = self.order as usize;
        let mut pmm = 0.5 / std::f64::consts::PI.sqrt(); // P̄₀⁰ = 1/√(4π)
        let (mut cm, mut sm) = (1.0f64, 0.0f64); // cos mφ, sin mφ
        let sqrt2 = std::f64::consts::SQRT_2;
        for m in 0..=order {
            if m > 0 {
                pmm *= self.diag[m] * s;
                (cm, sm) = (cm * cphi - sm * sphi, sm * cphi + cm * sphi);
            }
            let mut put = |l: usize, p: f64| {
                let c = l * l + l;
                if m == 0 {
                    out[c] = p;
                } else {
                    out[c + m] = sqrt2 * p * cm;
                    out[c - m] = sqrt2 * p * sm;
                }
            };
            put(m, pmm);
            if m == order {
                break;
            }
            let mut p1 = ((2 * m + 3) as f64).sqrt() * z * pmm;
            put(m + 1, p1);
            let mut p0 = pmm;
            for l in m + 2..=order {
                let i = l * l + l + m;
                let p = self.a[i] * (z * p1 - self.b[i] * p0);
                put(l, p);
                (p0, p1) = (p1, p);
            }
        }
    }

    /// Σₖ cₖ Yₖ(dir) for coefficients `coeffs` (one value per function; missing trailing ones are 0), using
    /// `scratch` (resized to `len()`).
    pub fn eval_sum(&self, coeffs: &[f64], dir: DVec3, scratch: &mut Vec<f64>) -> f64 {
        scratch.resize(self.len(), 0.0);
        self.eval(dir, scratch);
        coeffs.iter().zip(scratch.iter()).map(|(c, y)| c * y).sum()
    }
}

/// Rotates SH coefficients about +z by `radians`, in place: if `coeffs` represent f, afterwards they represent
/// f_α(ω) = f(R_z(−α)ω) (a feature at longitude φ moves to φ + α, the convention of environment rotation).
/// Exact: a z-rotation mixes only the pairs (l, m), (l, −m).
///
/// `coeffs` holds `channels` interleaved values per function (`coeffs[k·channels + c]`).
///
/// # Panics
/// If `channels == 0` or `coeffs.len()` is not `channels · (order + 1)²` for some order.
pub fn rotate_z(coeffs: &mut [f64], channels: usize, radians: f64) {
    assert!(channels > 0 && coeffs.len().is_multiple_of(channels), "whole functions");
    let len = coeffs.len() / channels;
    let order = (len as f64).sqrt() as usize;
    assert_eq!((order) * (order), len, "a whole number of degrees");
    for l in 1..order {
        for m in 1..=l {
            let (s, c) = (m as f64 * radians).sin_cos();
            let (ip, im) = ((l * l + l + m) * channels, (l * l + l - m) * channels);
            for ch in 0..channels {
                let (cos_part, sin_part) = (coeffs[ip + ch], coeffs[im + ch]);
                coeffs[ip + ch] = cos_part * c - sin_part * s;
                coeffs[im + ch] = cos_part * s + sin_part * c;
            }
        }
    }
}

/// The energy Σₘ cₗₘ² of each degree l (a rotation invariant), for single-channel coefficients.
pub fn band_energies(coeffs: &[f64]) -> Vec<f64> {
    let mut out = Vec::new();
    let mut l = 0usize;
    while (l + 1) * (l + 1) <= coeffs.len() {
        out.push(coeffs[l * l..(l + 1) * (l + 1)].iter().map(|c| c * c).sum());
        l += 1;
    }
    out
}

#[cfg(test)]
mod tests;
