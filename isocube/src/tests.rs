//! Unit and property tests of the isocube mapping.
//!
//! `laws`: round trips, texels, neighbours, f32 against f64; `oracle`: against a naive transcription of eqs. 5–8;
//! `adversarial`: poles, seams, zone circles, extreme lengths, non-finite input; `area`: equal area, two ways;
//! `kernels`: the batch kernels (portable and AVX2 + FMA) against the single lookups, to the bit.
mod adversarial;
mod area;
mod kernels;
mod laws;
mod oracle;
mod poly;

use glam::DVec3;

/// The angle between two directions of any length, accurate for tiny angles.
pub(crate) fn angle(a: DVec3, b: DVec3) -> f64 {
    let (a, b) = (a / a.abs().max_element(), b / b.abs().max_element());
    a.cross(b).length().atan2(a.dot(b))
}

/// Whether `c` ∈ [0, 1] lies within `eps` of a multiple of 1/n.
pub(crate) fn near_grid_line(c: f64, n: u32, eps: f64) -> bool {
    let x = c * f64::from(n);
    (x - x.round()).abs() < eps * f64::from(n)
}
