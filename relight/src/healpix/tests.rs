//! Tests of the HEALPix grid: agreement with cdshealpix's nested hash, texel round trips, the direction round
//! trip, equal area.

use std::f64::consts::PI;

use proptest::prelude::*;
use rand::RngExt;

use super::*;
use crate::testutil::rng;

/// A uniform random unit direction.
fn random_dir(r: &mut rand_pcg::Pcg64) -> DVec3 {
    let z: f64 = r.random_range(-1.0..1.0);
    let phi: f64 = r.random_range(0.0..2.0 * PI);
    let rho = (1.0 - z * z).sqrt();
    DVec3::new(rho * phi.cos(), rho * phi.sin(), z)
}

/// Every texel of Nside = 1, 2, 4, 8, 16 and 64 round-trips texel → centre → texel, and its centre is cdshealpix's
/// centre of the nested cell.
#[test]
fn every_texel_centre_maps_back_to_its_texel_and_is_the_cells_centre() {
    for nside in [1, 2, 4, 8, 16, 64] {
        let h = Healpix::new(nside).unwrap();
        let layer = nested::get(h.depth());
        for t in 0..h.len() {
            let c = h.texel_center(t);
            assert!(
                (c.length() - 1.0).abs() < 1e-15,
                "Nside {nside} texel {t}: |c| = {}",
                c.length()
            );
            assert_eq!(h.texel_index(c), t, "Nside {nside} texel {t}");
            let (lon, lat) = layer.center(h.nested_hash(t));
            let want = DVec3::new(lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin());
            assert!((c - want).length() < 1e-13, "Nside {nside} texel {t}: {c} vs {want}");
            assert_eq!(h.texel_of_nested(h.nested_hash(t)), t);
        }
    }
}

/// Every texel of Nside = 3, 5 and 6 (a grid, not nested) round-trips texel → centre → texel.
#[test]
fn every_texel_centre_maps_back_on_other_resolutions() {
    for nside in [3, 5, 6] {
        let h = Healpix::new(nside).unwrap();
        for t in 0..h.len() {
            assert_eq!(h.texel_index(h.texel_center(t)), t, "Nside {nside} texel {t}");
        }
    }
}

/// The texel of a direction is cdshealpix's nested hash at depth log₂ Nside, de-interleaved: column = the even
/// bits (the south→east axis, dx), row = the odd bits (south→west, dy). Also the (u, v) are its (dx, dy).
#[test]
fn texel_index_is_the_nested_hash_de_interleaved() {
    let mut r = rng(17);
    for nside in [1, 2, 8, 256] {
        let h = Healpix::new(nside).unwrap();
        let layer = nested::get(h.depth());
        for _ in 0..2000 {
            let d = random_dir(&mut r);
            let (lon, lat) = lon_lat(d);
            let (hash, dx, dy) = layer.hash_with_dxdy(lon, lat);
            let t = h.texel_index(d);
            assert_eq!(h.nested_hash(t), hash, "Nside {nside} {d}");
            let (face, uv) = h.face_uv(d);
            let side = nside as f64;
            let local = (t % (nside * nside) as usize) as u32;
            assert_eq!(face as usize, t / (nside * nside) as usize);
            let want = DVec2::new(
                ((local % nside) as f64 + dx) / side,
                ((local / nside) as f64 + dy) / side,
            );
            assert!((uv - want).length() < 1e-12, "{uv} vs {want}");
        }
    }
}

/// The layout: the poles are the corners of the polar base pixels (u = v = 1 on 0–3, u = v = 0 on 8–11),
/// base pixel 4 is centred on +x with its east corner (u = 1, v = 0) at longitude 45° and its south vertex at
/// z = −2/3, and zero and NaN map to +z.
#[test]
fn the_poles_are_polar_corners() {
    let h = Healpix::new(4).unwrap();
    for face in 0..4 {
        assert!((h.dir(face, DVec2::ONE) - DVec3::Z).length() < 1e-15);
        assert!((h.dir(face + 8, DVec2::ZERO) + DVec3::Z).length() < 1e-15);
    }
    assert!((h.dir(4, DVec2::splat(0.5)) - DVec3::X).length() < 1e-15);
    let east = DVec3::new(1.0, 1.0, 0.0).normalize();
    assert!((h.dir(4, DVec2::X) - east).length() < 1e-15, "{}", h.dir(4, DVec2::X));
    assert!((h.dir(4, DVec2::ZERO).z + 2.0 / 3.0).abs() < 1e-15, "the south vertex is at z = −2/3");
    assert_eq!(h.face_uv(DVec3::ZERO), h.face_uv(DVec3::Z));
    assert_eq!(h.face_uv(DVec3::NAN), h.face_uv(DVec3::Z));
    assert!(Healpix::new(0).is_err() && Healpix::new(3).is_ok());
    assert!(
        Healpix::new(MAX_HEALPIX_NSIDE).is_ok() && Healpix::new(2 * MAX_HEALPIX_NSIDE).is_err()
    );
}

/// |∂ω/∂u × ∂ω/∂v| on `face` by central differences of step `h`.
fn jacobian(grid: &Healpix, face: u8, uv: DVec2, h: f64) -> f64 {
    let du = grid.dir(face, uv + DVec2::X * h) - grid.dir(face, uv - DVec2::X * h);
    let dv = grid.dir(face, uv + DVec2::Y * h) - grid.dir(face, uv - DVec2::Y * h);
    du.cross(dv).length() / (4.0 * h * h)
}

/// The map's area element is 4π/12 per unit of (u, v) on every base pixel, so the midpoint rule on 8 × 8 points
/// per texel of Nside = 4 gives every texel 4π/(12·Nside²).
#[test]
fn every_texel_has_solid_angle_four_pi_over_m_by_quadrature() {
    let grid = Healpix::new(4).unwrap();
    let (s, q) = (4usize, 8usize);
    let want = grid.texel_solid_angle();
    for t in 0..grid.len() {
        let face = (t / (s * s)) as u8;
        let (i, j) = ((t % s) as f64, (t % (s * s) / s) as f64);
        let mut total = 0.0;
        for b in 0..q {
            for a in 0..q {
                let uv = DVec2::new(
                    (i + (a as f64 + 0.5) / q as f64) / s as f64,
                    (j + (b as f64 + 0.5) / q as f64) / s as f64,
                );
                total += jacobian(&grid, face, uv, 1e-6) / (q * q * s * s) as f64;
            }
        }
        assert!((total / want - 1.0).abs() < 1e-5, "texel {t}: {total} vs {want}");
    }
}

/// Uniform random directions fall into the texels of Nside = 2 (48 texels) in equal numbers: each count within
/// 5σ of the binomial mean, and the χ² statistic of the counts within the range of 47 degrees of freedom.
#[test]
fn uniform_directions_fill_the_texels_equally() {
    let h = Healpix::new(2).unwrap();
    let draws = 192_000;
    let mut r = rng(18);
    let mut counts = vec![0u32; h.len()];
    for _ in 0..draws {
        counts[h.texel_index(random_dir(&mut r))] += 1;
    }
    let mean = draws as f64 / h.len() as f64;
    let sigma = (mean * (1.0 - 1.0 / h.len() as f64)).sqrt();
    let chi2: f64 = counts.iter().map(|&c| (c as f64 - mean).powi(2) / mean).sum();
    for (t, &c) in counts.iter().enumerate() {
        assert!((c as f64 - mean).abs() < 5.0 * sigma, "texel {t}: {c} vs {mean}");
    }
    assert!((15.0..95.0).contains(&chi2), "χ² = {chi2}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// direction → (face, u, v) → direction is the identity (to 1e-13).
    #[test]
    fn direction_round_trips_through_the_faces(
        x in -1.0f64..1.0, y in -1.0f64..1.0, z in -1.0f64..1.0, scale in 1e-3f64..1e3,
    ) {
        let d = DVec3::new(x, y, z);
        prop_assume!(d.length() > 1e-3);
        let h = Healpix::new(16).unwrap();
        let (face, uv) = h.face_uv(d * scale);
        prop_assert!((0.0..=1.0).contains(&uv.x) && (0.0..=1.0).contains(&uv.y), "{uv}");
        let back = h.dir(face, uv);
        prop_assert!((back - d.normalize()).length() < 1e-13, "{d} → {face} {uv} → {back}");
    }

    /// (face, u, v) → direction → (face, u, v) is the identity inside a base pixel.
    #[test]
    fn faces_round_trip_through_the_sphere(face in 0u8..12, u in 1e-6f64..1.0 - 1e-6, v in 1e-6f64..1.0 - 1e-6) {
        let h = Healpix::new(16).unwrap();
        let uv = DVec2::new(u, v);
        let (f, back) = h.face_uv(h.dir(face, uv));
        prop_assert_eq!(f, face);
        prop_assert!((back - uv).length() < 1e-9, "{uv} → {back}");
    }
}

/// Directions on the grid's seams and poles (the axes, the circles z = ±2/3, the meridians of the base pixels'
/// corners, points 1e-12 from the poles) round-trip through the faces; just off the seams (longitudes nudged by
/// 10⁻³, where no texel boundary is within rounding) they fall in cdshealpix's nested cells. On a seam itself the
/// two may differ by rounding, a tie between two texels.
#[test]
fn seams_and_poles_round_trip_and_agree_with_cdshealpix_beside_them() {
    let h = Healpix::new(8).unwrap();
    let layer = nested::get(3);
    for nudge in [0.0, 1e-3] {
        let mut dirs = vec![DVec3::X, -DVec3::X, DVec3::Y, -DVec3::Y, DVec3::Z, -DVec3::Z];
        for k in 0..16 {
            let phi = k as f64 * PI / 8.0 + nudge;
            for z in [2.0 / 3.0, -2.0 / 3.0, 0.0, 1.0 - 1e-12, -1.0 + 1e-12, 0.9, -0.3] {
                let rho = (1.0f64 - z * z).sqrt();
                dirs.push(DVec3::new(rho * phi.cos(), rho * phi.sin(), z));
            }
        }
        for d in dirs.into_iter().skip(if nudge > 0.0 { 6 } else { 0 }) {
            let (face, uv) = h.face_uv(d);
            assert!((h.dir(face, uv) - d.normalize()).length() < 1e-12, "{d}");
            if nudge > 0.0 {
                let (lon, lat) = lon_lat(d);
                assert_eq!(h.nested_hash(h.texel_index(d)), layer.hash(lon, lat), "{d}");
            }
        }
    }
}
