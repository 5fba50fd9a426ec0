//! Tests of the octahedral square: texel round trips, the direction round trip, equal area.

use std::f64::consts::PI;

use proptest::prelude::*;
use rand::RngExt;

use super::*;
use crate::testutil::rng;

#[track_caller]
fn check_close(a: DVec3, b: DVec3, eps: f64) {
    assert!((a - b).length() <= eps, "{a} vs {b}: {:e}", (a - b).length());
}

/// Every texel of S = 1..=8 (and 16, 64) round-trips texel → centre → texel.
#[test]
fn every_texel_centre_maps_back_to_its_texel() {
    for n in (1..=8).chain([16, 64]) {
        let o = Octahedral::new(n).unwrap();
        for t in 0..o.len() {
            let c = o.texel_center(t);
            assert!((c.length() - 1.0).abs() < 1e-15, "S {n} texel {t}: |c| = {}", c.length());
            assert_eq!(o.texel_index(c), t, "S {n} texel {t}");
        }
    }
}

/// The layout of the square: its centre is +z, its corners −z, the midpoints of its edges the four horizontal
/// axes, and zero and NaN map to +z.
#[test]
fn the_square_centre_is_up_and_the_corners_are_down() {
    let o = Octahedral::new(4).unwrap();
    check_close(o.dir(DVec2::splat(0.5)), DVec3::Z, 1e-15);
    for corner in [DVec2::ZERO, DVec2::X, DVec2::Y, DVec2::ONE] {
        check_close(o.dir(corner), -DVec3::Z, 1e-15);
    }
    check_close(o.dir(DVec2::new(1.0, 0.5)), DVec3::X, 1e-15);
    check_close(o.dir(DVec2::new(0.0, 0.5)), -DVec3::X, 1e-15);
    check_close(o.dir(DVec2::new(0.5, 1.0)), DVec3::Y, 1e-15);
    check_close(o.dir(DVec2::new(0.5, 0.0)), -DVec3::Y, 1e-15);
    assert_eq!(o.face_uv(DVec3::ZERO), DVec2::splat(0.5));
    assert_eq!(o.face_uv(DVec3::NAN), DVec2::splat(0.5));
    assert_eq!(o.texel_index(DVec3::Z), 2 * 4 + 2);
    assert!(Octahedral::new(0).is_err() && Octahedral::new(MAX_OCTAHEDRAL_N + 1).is_err());
}

/// |∂ω/∂u × ∂ω/∂v| by central differences of step `h`.
fn jacobian(uv: DVec2, h: f64) -> f64 {
    let du = square_to_sphere(uv + DVec2::X * h) - square_to_sphere(uv - DVec2::X * h);
    let dv = square_to_sphere(uv + DVec2::Y * h) - square_to_sphere(uv - DVec2::Y * h);
    du.cross(dv).length() / (4.0 * h * h)
}

/// The map's area element is 4π everywhere off its creases (the axes a = 0, b = 0 and the diamond's edges), so
/// the integral over any texel, a midpoint rule on 16 × 16 points per texel of S = 8 (none on a crease), is
/// 4π/S² for every texel.
#[test]
fn every_texel_has_solid_angle_four_pi_over_m_by_quadrature() {
    let s = 8;
    let q = 16;
    let want = 4.0 * PI / (s * s) as f64;
    for t in 0..s * s {
        let (i, j) = ((t % s) as f64, (t / s) as f64);
        let mut total = 0.0;
        for b in 0..q {
            for a in 0..q {
                // Midpoints nudged off the creases, which pass through sub-cell corners.
                let uv = DVec2::new(
                    (i + (a as f64 + 0.5 + 0.013) / q as f64) / s as f64,
                    (j + (b as f64 + 0.5 - 0.007) / q as f64) / s as f64,
                );
                total += jacobian(uv, 1e-6) / (q * q * s * s) as f64;
            }
        }
        assert!((total / want - 1.0).abs() < 1e-6, "texel {t}: {total} vs {want}");
    }
}

/// Uniform random directions fall into the texels of S = 8 in equal numbers: each count is within 5σ of the
/// binomial mean, and the χ² statistic of the 64 counts is within the range of 63 degrees of freedom.
#[test]
fn uniform_directions_fill_the_texels_equally() {
    let o = Octahedral::new(8).unwrap();
    let draws = 256_000;
    let mut r = rng(17);
    let mut counts = vec![0u32; o.len()];
    for _ in 0..draws {
        let z: f64 = r.random_range(-1.0..1.0);
        let phi: f64 = r.random_range(0.0..2.0 * PI);
        let rho = (1.0 - z * z).sqrt();
        counts[o.texel_index(DVec3::new(rho * phi.cos(), rho * phi.sin(), z))] += 1;
    }
    let mean = draws as f64 / o.len() as f64;
    let sigma = (mean * (1.0 - 1.0 / o.len() as f64)).sqrt();
    let chi2: f64 = counts.iter().map(|&c| (c as f64 - mean).powi(2) / mean).sum();
    for (t, &c) in counts.iter().enumerate() {
        assert!((c as f64 - mean).abs() < 5.0 * sigma, "texel {t}: {c} vs {mean}");
    }
    assert!((25.0..120.0).contains(&chi2), "χ² = {chi2}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// direction → (u, v) → direction is the identity (to 1e-14), on both hemispheres and every octant.
    #[test]
    fn direction_round_trips_through_the_square(
        x in -1.0f64..1.0, y in -1.0f64..1.0, z in -1.0f64..1.0, scale in 1e-3f64..1e3,
    ) {
        let d = DVec3::new(x, y, z);
        prop_assume!(d.length() > 1e-3);
        let o = Octahedral::new(16).unwrap();
        let uv = o.face_uv(d * scale);
        prop_assert!((0.0..=1.0).contains(&uv.x) && (0.0..=1.0).contains(&uv.y), "{uv}");
        let back = o.dir(uv);
        prop_assert!((back - d.normalize()).length() < 1e-14, "{d} → {uv} → {back}");
    }

    /// (u, v) → direction → (u, v) is the identity inside the square (the edges are folded onto each other).
    #[test]
    fn square_round_trips_through_the_sphere(u in 1e-6f64..1.0 - 1e-6, v in 1e-6f64..1.0 - 1e-6) {
        let o = Octahedral::new(16).unwrap();
        let uv = DVec2::new(u, v);
        let back = o.face_uv(o.dir(uv));
        prop_assert!((back - uv).length() < 1e-12, "{uv} → {back}");
    }

    /// The area element is 4π at random points off the creases.
    #[test]
    fn the_area_element_is_four_pi(u in 0.0f64..1.0, v in 0.0f64..1.0) {
        let (a, b) = (2.0 * u - 1.0, 2.0 * v - 1.0);
        let h = 1e-6;
        prop_assume!(a.abs() > 1e-4 && b.abs() > 1e-4 && (a.abs() + b.abs() - 1.0).abs() > 1e-4);
        prop_assume!(u > 1e-4 && u < 1.0 - 1e-4 && v > 1e-4 && v < 1.0 - 1e-4);
        let j = jacobian(DVec2::new(u, v), h);
        prop_assert!((j / (4.0 * PI) - 1.0).abs() < 1e-5, "({u}, {v}): {j}");
    }
}
