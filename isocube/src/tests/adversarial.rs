//! Adversarial directions: the poles, the zone circles z = ±2/3, the seams, extreme lengths, non-finite input.
use super::angle;
use crate::{Error, Isocube, Texel};
use glam::{DVec2, DVec3, Vec3};

/// Checks that `d` maps to a valid texel and face uv, that the round trip returns to `d` within `tol` rad,
/// and that the f32 path agrees up to f32 rounding.
#[track_caller]
fn check(d: DVec3, tol: f64) {
    for n in [1, 2, 3, 32, 33] {
        let cube = Isocube::new(n).unwrap();
        let (face, uv) = cube.face_uv(d);
        assert!(face < 6 && uv.min_element() >= 0.0 && uv.max_element() <= 1.0, "{d}: {face} {uv}");
        let t = cube.texel(d);
        assert!(cube.contains(t));
        assert_eq!(cube.try_texel(d), Ok(t));
        let back = cube.dir(face, uv);
        assert!(angle(back, d) < tol, "{d}: off by {}", angle(back, d));
        let d32 = d.as_vec3();
        if d32.is_finite() && d32 != Vec3::ZERO {
            let (f32face, uv32) = cube.face_uv_f32(d32);
            assert!(angle(cube.dir(f32face, uv32.as_dvec2()), d32.as_dvec3()) < 1e-6, "{d}");
        }
    }
}

/// Offsets of `x` by −4..=4 ulps.
fn ulp_neighbours(x: f64) -> impl Iterator<Item = f64> {
    (-4i64..=4).map(move |k| f64::from_bits((x.to_bits() as i64 + k) as u64))
}

#[test]
fn the_poles_and_their_neighbourhood() {
    for z in [1.0, -1.0] {
        check(DVec3::new(0.0, 0.0, z), 1e-300);
        for e in -300..=-1 {
            let eps = 10f64.powi(e);
            for d in [
                DVec3::new(eps, 0.0, z),
                DVec3::new(0.0, -eps, z),
                DVec3::new(eps, eps, z),
                DVec3::new(-eps, 0.3 * eps, z),
            ] {
                check(d, 3e-16);
            }
        }
    }
    let cube = Isocube::new(1).unwrap();
    assert_eq!(cube.face_uv(DVec3::Z), (4, DVec2::splat(0.5)));
    assert_eq!(cube.face_uv(DVec3::NEG_Z), (5, DVec2::splat(0.5)));
    // The ring radius near the pole is right to its last bits (pbrt-v4's square mapping is off by 37 % at 1e-8 rad).
    for e in [-12, -10, -8, -6, -4] {
        let eps = 10f64.powi(e);
        let (_, uv) = cube.face_uv(DVec3::new(eps, 0.0, 1.0));
        let r_exact =
            eps * (3.0 / ((1.0 + eps * eps).sqrt() * ((1.0 + eps * eps).sqrt() + 1.0))).sqrt();
        let r = 2.0 * uv.x - 1.0;
        assert!((r - r_exact).abs() <= 2.3e-16, "{eps}: {r} vs {r_exact}");
        assert_eq!(uv.y, 0.5);
    }
}

#[test]
fn the_zone_circles() {
    let h = (5.0f64).sqrt() / 3.0;
    for k in 0..64 {
        let phi = f64::from(k) * std::f64::consts::TAU / 64.0 + 0.01;
        for sign in [1.0, -1.0] {
            for z in ulp_neighbours(sign * 2.0 / 3.0) {
                check(DVec3::new(h * phi.cos(), h * phi.sin(), z), 2e-15);
            }
            for dz in [1e-15, 1e-12, 1e-9] {
                check(DVec3::new(h * phi.cos(), h * phi.sin(), sign * (2.0 / 3.0 + dz)), 2e-15);
                check(DVec3::new(h * phi.cos(), h * phi.sin(), sign * (2.0 / 3.0 - dz)), 2e-15);
            }
        }
    }
    // Across the circle, uv moves continuously from the equatorial top edge to the cap's edge.
    let cube = Isocube::new(1).unwrap();
    let below = cube.face_uv(DVec3::new(h, 0.0, 2.0 / 3.0 - 1e-12));
    let above = cube.face_uv(DVec3::new(h, 0.0, 2.0 / 3.0 + 1e-12));
    assert_eq!((below.0, above.0), (0, 4));
    assert!((below.1 - DVec2::new(0.5, 1.0)).length() < 1e-11);
    assert!((above.1 - DVec2::new(1.0, 0.5)).length() < 1e-11);
}

#[test]
fn the_seams() {
    for k in 0..4 {
        let phi = std::f64::consts::FRAC_PI_4 * f64::from(2 * k + 1);
        for z in [-0.999f64, -0.9, -2.0 / 3.0, -0.5, 0.0, 1e-300, 0.3, 2.0 / 3.0, 0.8, 0.999999] {
            let h = (1.0 - z * z).sqrt();
            let (x, y) = (h * phi.cos(), h * phi.sin());
            // Exactly on the seam: |x| = |y|.
            check(
                DVec3::new(x.signum() * x.abs().max(y.abs()), y.signum() * x.abs().max(y.abs()), z),
                2e-15,
            );
            for xx in ulp_neighbours(x) {
                check(DVec3::new(xx, y, z), 2e-15);
            }
            for t in [1e-300, 1e-15, 1e-9] {
                check(DVec3::new(x + t, y, z), 2e-15);
                check(DVec3::new(x, y + t, z), 2e-15);
            }
        }
    }
    // The seam itself goes to the face it starts (u = 0), for every sign combination.
    let cube = Isocube::new(4).unwrap();
    for (d, face) in [((1.0, 1.0), 1), ((-1.0, 1.0), 2), ((-1.0, -1.0), 3), ((1.0, -1.0), 0)] {
        let (f, uv) = cube.face_uv(DVec3::new(d.0, d.1, 0.1));
        assert_eq!((f, uv.x), (face, 0.0));
        assert_eq!(cube.texel(DVec3::new(d.0, d.1, 0.1)).i, 0);
    }
}

#[test]
fn lengths_from_subnormal_to_huge_give_identical_results() {
    let dirs = [
        DVec3::new(0.3, -0.4, 0.8),
        DVec3::new(-0.7, 0.1, -0.2),
        DVec3::new(0.01, 0.02, -0.99),
        DVec3::new(1.0, 1.0, 0.0),
        DVec3::new(0.6, 0.0, 0.8),
    ];
    let cube = Isocube::new(16).unwrap();
    for d in dirs {
        let want = cube.face_uv(d);
        for k in -1000..=1000 {
            // A power-of-two scaling is exact, so the answer must not change by a single bit.
            assert_eq!(cube.face_uv(d * 2f64.powi(k)), want, "{d} * 2^{k}");
        }
        for s in [1e-300, 1e-200, 1e-20, 3.0, 1e20, 1e200, 1e300] {
            let (f, uv) = cube.face_uv(d * s);
            assert_eq!(f, want.0);
            assert!((uv - want.1).abs().max_element() < 1e-15);
        }
        check(d * 1e-300, 2e-15);
        check(d * 1e300, 2e-15);
    }
    // Subnormal and maximal components.
    assert_eq!(cube.face_uv(DVec3::new(5e-324, 0.0, 0.0)), (0, DVec2::splat(0.5)));
    assert_eq!(cube.face_uv(DVec3::new(0.0, -5e-324, 0.0)), (3, DVec2::splat(0.5)));
    assert_eq!(cube.face_uv(DVec3::new(f64::MAX, f64::MAX, 0.0)), (1, DVec2::new(0.0, 0.5)));
    check(DVec3::new(f64::MAX, -f64::MAX, f64::MAX), 2e-15);
    check(DVec3::new(1e-310, 3e-310, -2e-310), 1e-15);
    // The f32 path too.
    for k in -120..=120 {
        let d = Vec3::new(0.3, -0.4, 0.8) * 2f32.powi(k);
        assert_eq!(cube.face_uv_f32(d), cube.face_uv_f32(Vec3::new(0.3, -0.4, 0.8)), "2^{k}");
    }
}

#[test]
fn non_finite_and_zero_input_is_defined() {
    let cube = Isocube::new(8).unwrap();
    let pole = Texel { face: 4, i: 4, j: 4 };
    for d in [
        DVec3::ZERO,
        DVec3::new(-0.0, 0.0, -0.0),
        DVec3::NAN,
        DVec3::new(1.0, f64::NAN, 0.0),
        DVec3::new(f64::INFINITY, f64::NAN, 0.0),
    ] {
        assert_eq!(cube.texel(d), pole, "{d}");
        assert_eq!(cube.face_uv(d), (4, DVec2::splat(0.5)));
        assert_eq!(cube.texel_f32(d.as_vec3()), pole);
        assert_eq!(cube.texel_index(d), cube.index(pole));
        assert!(matches!(cube.try_texel(d), Err(Error::Direction { .. })));
    }
    // Infinite components give the limit direction.
    let limits = [
        (DVec3::new(f64::INFINITY, 1.0, 0.0), DVec3::X),
        (DVec3::new(f64::INFINITY, f64::INFINITY, 0.0), DVec3::new(1.0, 1.0, 0.0)),
        (DVec3::new(0.0, 0.0, f64::NEG_INFINITY), DVec3::NEG_Z),
        (DVec3::new(f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY), DVec3::new(1.0, -1.0, 1.0)),
    ];
    for (d, limit) in limits {
        assert_eq!(cube.face_uv(d), cube.face_uv(limit), "{d}");
        assert_eq!(cube.texel_f32(d.as_vec3()), cube.texel_f32(limit.as_vec3()));
        assert_eq!(cube.try_texel(d), Err(Error::Direction { dir: d.to_array() }));
    }
    assert_eq!(
        Error::Direction { dir: [0.0, 0.0, 0.0] }.to_string(),
        "direction (0, 0, 0) is zero or not finite"
    );
    // dir() clamps uv, NaN to 0, without panicking.
    assert_eq!(cube.dir(4, DVec2::new(-3.0, 7.0)), cube.dir(4, DVec2::new(0.0, 1.0)));
    assert_eq!(cube.dir(0, DVec2::new(f64::NAN, 0.5)), cube.dir(0, DVec2::new(0.0, 0.5)));
}

#[test]
fn cells_of_any_coordinate_are_valid() {
    for n in [1, 2, 3, 32, Isocube::MAX_N] {
        let cube = Isocube::new(n).unwrap();
        for (c, want) in [
            (f64::NAN, 0),
            (-f64::NAN, 0),
            (-0.0, 0),
            (-1e300, 0),
            (f64::NEG_INFINITY, 0),
            (0.0, 0),
            (0.5, n / 2),
            (1.0, n - 1),
            (1e300, n - 1),
            (f64::INFINITY, n - 1),
        ] {
            assert_eq!(cube.cell_f64(c), want, "cell_f64({c}) at n {n}");
            assert_eq!(cube.cell_f32(c as f32), want, "cell_f32({c}) at n {n}");
        }
    }
}

/// A chunk of the batch holding a degenerate direction is redone one by one; the discarded fast-path result (NaN
/// for zero, NaN and tiny vectors) must not overflow the index arithmetic (this test runs with overflow checks on).
#[test]
fn batch_lookups_with_degenerate_directions_in_a_chunk() {
    let degenerate = [
        DVec3::ZERO,
        DVec3::NAN,
        DVec3::new(1.0, f64::NAN, 0.0),
        DVec3::new(1e-30, 0.0, 0.0),
        DVec3::new(1e-40, -1e-41, 0.0),
        DVec3::new(1e30, 1e30, 0.0),
        DVec3::new(f64::INFINITY, 0.0, 1.0),
        DVec3::new(0.0, 0.0, f64::NEG_INFINITY),
    ];
    for n in [1, 3, 32, Isocube::MAX_N] {
        let cube = Isocube::new(n).unwrap();
        for &bad in &degenerate {
            for at in [0, 3, 7] {
                // Nine directions: one full chunk with `bad` at `at`, and one in the remainder.
                let mut dirs: Vec<DVec3> = (0..9)
                    .map(|k| DVec3::new(0.3 + 0.1 * k as f64, -0.7, 0.2 * k as f64 - 0.8))
                    .collect();
                dirs[at] = bad;
                dirs[8] = bad;
                let dirs32: Vec<Vec3> = dirs.iter().map(|d| d.as_vec3()).collect();
                let (mut out, mut out64) = (vec![0; 9], vec![0; 9]);
                cube.texels(&dirs32, &mut out).unwrap();
                cube.texels_f64(&dirs, &mut out64).unwrap();
                for k in 0..9 {
                    assert_eq!(
                        out[k] as usize,
                        cube.texel_index_f32(dirs32[k]),
                        "{bad} at {at}, n {n}"
                    );
                    assert_eq!(
                        out64[k] as usize,
                        cube.texel_index(dirs[k]),
                        "{bad} at {at}, n {n}"
                    );
                }
            }
        }
    }
}
