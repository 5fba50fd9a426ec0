//! Unit and property tests of the cube-map mapping.
use crate::{Cubemap, Error, Texel};
use glam::{DVec2, DVec3, Vec3};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use std::f64::consts::PI;

/// The angle between two directions of any length, accurate for tiny angles.
fn angle(a: DVec3, b: DVec3) -> f64 {
    let (a, b) = (a / a.abs().max_element(), b / b.abs().max_element());
    a.cross(b).length().atan2(a.dot(b))
}

/// The (sc, tc, ma) table of the crate docs, literally.
fn naive_face_uv(d: DVec3) -> (u8, DVec2) {
    let (ax, ay, az) = (d.x.abs(), d.y.abs(), d.z.abs());
    let (face, sc, tc, ma) = if ax >= ay && ax >= az {
        if d.x > 0.0 { (0, -d.z, -d.y, d.x) } else { (1, d.z, -d.y, d.x) }
    } else if ay >= az {
        if d.y > 0.0 { (2, d.x, d.z, d.y) } else { (3, d.x, -d.z, d.y) }
    } else if d.z > 0.0 {
        (4, d.x, -d.y, d.z)
    } else {
        (5, -d.x, -d.y, d.z)
    };
    (face, DVec2::new((sc / ma.abs() + 1.0) / 2.0, (tc / ma.abs() + 1.0) / 2.0))
}

/// The classic solid angle of a texel: signed sum over its corners of atan(ab/√(a² + b² + 1)).
fn corner_formula(cube: &Cubemap, t: Texel) -> f64 {
    let n = f64::from(cube.n());
    let e = |k: u32| 2.0 * f64::from(k) / n - 1.0;
    let f = |a: f64, b: f64| (a * b).atan2((a * a + b * b + 1.0).sqrt());
    let (a0, a1, b0, b1) = (e(t.i), e(t.i + 1), e(t.j), e(t.j + 1));
    f(a1, b1) - f(a0, b1) - f(a1, b0) + f(a0, b0)
}

fn near_grid_line(c: f64, n: u32, eps: f64) -> bool {
    let x = c * f64::from(n);
    (x - x.round()).abs() < eps * f64::from(n)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(20_000))]

    #[test]
    fn face_uv_inverts_dir(face in 0u8..6, u in 0.0..=1.0f64, v in 0.0..=1.0f64) {
        let cube = Cubemap::new(1).unwrap();
        let uv = DVec2::new(u, v);
        let d = cube.dir(face, uv);
        prop_assert!((d.length() - 1.0).abs() < 4.5e-16);
        let (f, back) = cube.face_uv(d);
        if uv.min_element() > 1e-9 && uv.max_element() < 1.0 - 1e-9 {
            prop_assert_eq!(f, face);
            prop_assert!((back - uv).abs().max_element() < 1e-12);
        }
        prop_assert!(angle(cube.dir(f, back), d) < 1e-15);
    }

    #[test]
    fn texel_of_dir_is_texel_of_uv(n in 1u32..=1024, face in 0u8..6, u in 0.0..=1.0f64, v in 0.0..=1.0f64) {
        prop_assume!(!near_grid_line(u, n, 1e-10) && !near_grid_line(v, n, 1e-10));
        let cube = Cubemap::new(n).unwrap();
        let want = Texel { face, i: ((u * f64::from(n)) as u32).min(n - 1), j: ((v * f64::from(n)) as u32).min(n - 1) };
        let d = cube.dir(face, DVec2::new(u, v));
        prop_assert_eq!(cube.texel(d), want);
        prop_assert_eq!(cube.texel_index(d), cube.index(want));
    }

    #[test]
    fn face_uv_matches_the_table(x in -1.0..1.0f64, y in -1.0..1.0f64, z in -1.0..1.0f64, e in -300i32..300) {
        let d = DVec3::new(x, y, z);
        prop_assume!(d.length() > 1e-3);
        let cube = Cubemap::new(5).unwrap();
        let (face, uv) = cube.face_uv(d * 10f64.powi(e));
        let (nf, nuv) = naive_face_uv(d);
        prop_assert_eq!(face, nf);
        prop_assert!((uv - nuv).abs().max_element() < 1e-15, "{d}: {uv} vs {nuv}");
        prop_assert!(angle(cube.dir(face, uv), d) < 1e-15);
        let t = cube.texel(d);
        prop_assert_eq!((t.face, t.i, t.j), (face, ((uv.x * 5.0) as u32).min(4), ((uv.y * 5.0) as u32).min(4)));
    }

    #[test]
    fn f32_path_agrees_with_f64(x in -1.0..1.0f32, y in -1.0..1.0f32, z in -1.0..1.0f32) {
        let d = Vec3::new(x, y, z);
        prop_assume!(d.length() > 1e-3);
        let cube = Cubemap::new(64).unwrap();
        let (f64face, uv64) = cube.face_uv(d.as_dvec3());
        let (f32face, uv32) = cube.face_uv_f32(d);
        if f32face == f64face {
            prop_assert!((uv32.as_dvec2() - uv64).abs().max_element() < 2e-7);
        }
        prop_assert_eq!(cube.texel_index_f32(d), cube.index(cube.texel_f32(d)));
    }
}

#[test]
fn every_texel_centre_maps_back_for_n_up_to_64() {
    for n in 1..=64 {
        let cube = Cubemap::new(n).unwrap();
        for (k, t) in cube.texel_iter().enumerate() {
            assert_eq!((cube.index(t), cube.texel_at(k)), (k, t));
            let c = cube.texel_center(t);
            assert!((c.length() - 1.0).abs() < 4.5e-16);
            assert_eq!(cube.texel(c), t, "n = {n}");
            assert_eq!(cube.texel_index(c), k);
            assert_eq!(cube.texel_f32(c.as_vec3()), t);
        }
        assert_eq!(cube.try_texel_at(cube.len()), None);
    }
}

#[test]
fn neighbours_are_symmetric_and_share_corner_pairs() {
    const EDGE: [[usize; 2]; 4] = [[1, 2], [0, 3], [2, 3], [0, 1]];
    for n in 1..=64 {
        let cube = Cubemap::new(n).unwrap();
        for t in cube.texel_iter() {
            let corners = cube.texel_corners(t);
            for (k, &nb) in cube.neighbours(t).iter().enumerate() {
                assert!(cube.contains(nb) && nb != t);
                let back = cube.neighbours(nb);
                let kb = back
                    .iter()
                    .position(|&x| x == t)
                    .unwrap_or_else(|| panic!("n = {n}: {t:?} -> {nb:?} -> {back:?}"));
                let mine = EDGE[k].map(|c| corners[c]);
                let theirs = EDGE[kb].map(|c| cube.texel_corners(nb)[c]);
                let same = angle(mine[0], theirs[0]).max(angle(mine[1], theirs[1]));
                let swapped = angle(mine[0], theirs[1]).max(angle(mine[1], theirs[0]));
                assert!(same.min(swapped) < 1e-15, "n = {n}: {t:?} / {nb:?}");
            }
        }
    }
}

#[test]
fn solid_angles_are_exact_and_sum_to_four_pi() {
    for n in 1..=64 {
        let cube = Cubemap::new(n).unwrap();
        let mut total = 0.0;
        for t in cube.texel_iter() {
            let a = cube.texel_solid_angle(t);
            let oracle = corner_formula(&cube, t);
            // The corner formula itself loses up to ~1e-12 (relative) to cancellation; its absolute error stays at a few ulps of 1.
            assert!((a - oracle).abs() < 2e-15, "n = {n}, {t:?}: {a} vs {oracle}");
            total += a;
        }
        assert!((total - 4.0 * PI).abs() < 1e-12, "n = {n}: {}", total - 4.0 * PI);
    }
    // Large N, where the corner formula loses digits to cancellation: a face still sums to 4π/6.
    let cube = Cubemap::new(1000).unwrap();
    let face: f64 = (0..1000 * 1000).map(|k| cube.texel_solid_angle(cube.texel_at(k))).sum();
    assert!((face - 4.0 * PI / 6.0).abs() < 1e-12, "{}", face - 4.0 * PI / 6.0);
}

#[test]
fn solid_angles_match_60_digit_values_to_two_ulps() {
    // (N, i, j, Ω) from the corner formula evaluated with mpmath at 60 digits, rounded to f64.
    let golden = [
        (1, 0, 0, 2.0943951023931957),
        (61, 1, 0, 0.00022092945365661257),
        (32, 16, 16, 0.0038910604023202323),
        (32, 0, 0, 0.0008006706076412789),
        (32, 5, 27, 0.0014377033268236942),
        (1000, 0, 0, 7.71341928616122e-07),
        (1000, 500, 500, 3.999984000074666e-06),
        (16384, 0, 0, 2.868079900812018e-09),
        (16384, 8192, 8192, 1.4901160971803055e-08),
        (16384, 3, 9000, 5.233438450744309e-09),
    ];
    for (n, i, j, want) in golden {
        let cube = Cubemap::new(n).unwrap();
        for face in 0..6 {
            let got = cube.texel_solid_angle(Texel { face, i, j });
            assert!(
                (got - want).abs() <= 2.0 * f64::EPSILON * want,
                "N = {n} ({i}, {j}): {got} vs {want}"
            );
        }
    }
}

#[test]
fn largest_over_smallest_texel_at_n_32_is_4_86() {
    let ratio = |n: u32| {
        let cube = Cubemap::new(n).unwrap();
        let areas: Vec<f64> = cube.texel_iter().map(|t| cube.texel_solid_angle(t)).collect();
        let (lo, hi) =
            areas.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &a| (lo.min(a), hi.max(a)));
        // The extremes are the face-centre and face-corner texels.
        let close = |a: f64, b: f64| (a - b).abs() < 1e-14 * a;
        assert!(close(lo, cube.texel_solid_angle(Texel { face: 0, i: 0, j: 0 })));
        assert!(close(hi, cube.texel_solid_angle(Texel { face: 0, i: n / 2, j: n / 2 })));
        hi / lo
    };
    let r32 = ratio(32);
    eprintln!("cube map N = 32: largest/smallest texel solid angle = {r32:.6}");
    assert!((r32 - 4.85975).abs() < 1e-5, "{r32}");
    // The ratio grows towards 3√3 only as N grows.
    let limit = 3.0 * 3f64.sqrt();
    let (r8, r128, r1024) = (ratio(8), ratio(128), ratio(1024));
    assert!(r8 < r32 && r32 < r128 && r128 < r1024 && r1024 < limit);
    assert!(limit - r1024 < 0.02, "{r1024}");
}

#[test]
fn monte_carlo_counts_follow_the_solid_angles() {
    // N = 8, 7.68M uniform directions (rejection from the cube, seeded): each texel's count is binomial with
    // p = Ω/4π. Every standardised count |z| < 5 and χ² below mean + 6σ (383 dof) fail for correct solid angles with
    // probability below 3e-4 and 1e-6.
    let cube = Cubemap::new(8).unwrap();
    let samples = 384 * 20_000;
    let mut rng = Pcg64::seed_from_u64(0xc0be);
    let mut counts = vec![0u64; cube.len()];
    let mut drawn = 0;
    while drawn < samples {
        let d = DVec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if !(1e-12..=1.0).contains(&d.length_squared()) {
            continue;
        }
        counts[cube.texel_index(d)] += 1;
        drawn += 1;
    }
    let (mut chi2, mut z_max) = (0.0, 0.0f64);
    for (k, &c) in counts.iter().enumerate() {
        let p = cube.texel_solid_angle(cube.texel_at(k)) / (4.0 * PI);
        let e = p * samples as f64;
        chi2 += (c as f64 - e).powi(2) / e;
        z_max = z_max.max((c as f64 - e).abs() / (e * (1.0 - p)).sqrt());
    }
    eprintln!("cube map Monte Carlo, N = 8: max |z| = {z_max:.2}, chi2 = {chi2:.1} (383 dof)");
    assert!(z_max < 5.0 && chi2 < 383.0 + 6.0 * (2.0 * 383.0f64).sqrt(), "{z_max} {chi2}");
}

#[test]
fn ties_on_edges_and_corners_follow_the_documented_priority() {
    let cube = Cubemap::new(4).unwrap();
    let face = |x: f64, y: f64, z: f64| cube.face_uv(DVec3::new(x, y, z)).0;
    assert_eq!(face(1.0, 1.0, 0.0), 0);
    assert_eq!(face(-1.0, 1.0, 0.5), 1);
    assert_eq!(face(0.5, -1.0, -1.0), 3);
    assert_eq!(face(0.2, 1.0, 1.0), 2);
    assert_eq!(face(1.0, -1.0, 1.0), 0);
    assert_eq!(face(-1.0, -1.0, -1.0), 1);
    assert_eq!(face(0.0, 0.0, -1.0), 5);
    // On an edge the coordinates are exactly 0 or 1.
    assert_eq!(cube.face_uv(DVec3::new(3.0, 3.0, 0.0)), (0, DVec2::new(0.5, 0.0)));
}

#[test]
fn adversarial_input_is_defined() {
    let cube = Cubemap::new(8).unwrap();
    let up = Texel { face: 4, i: 4, j: 4 };
    for d in [
        DVec3::ZERO,
        DVec3::NAN,
        DVec3::new(f64::NAN, 1.0, 0.0),
        DVec3::new(f64::INFINITY, f64::NAN, 1.0),
    ] {
        assert_eq!(cube.texel(d), up);
        assert_eq!(cube.face_uv(d), (4, DVec2::splat(0.5)));
        assert_eq!(cube.texel_f32(d.as_vec3()), up);
        assert!(matches!(cube.try_texel(d), Err(Error::Direction { .. })));
    }
    assert_eq!(cube.face_uv(DVec3::new(f64::INFINITY, 1.0, -3.0)), cube.face_uv(DVec3::X));
    assert_eq!(
        cube.face_uv(DVec3::new(f64::INFINITY, 0.0, f64::NEG_INFINITY)),
        cube.face_uv(DVec3::new(1.0, 0.0, -1.0))
    );
    let d = DVec3::new(0.3, -0.5, 0.2);
    for k in -1000..=1000 {
        assert_eq!(cube.face_uv(d * 2f64.powi(k)), cube.face_uv(d), "2^{k}");
    }
    assert_eq!(cube.face_uv(DVec3::new(5e-324, 0.0, 0.0)), (0, DVec2::splat(0.5)));
    assert_eq!(cube.face_uv(DVec3::new(f64::MAX, 0.0, f64::MAX)).0, 0);
    assert!(
        (cube.face_uv(DVec3::new(1e-320, 1e-321, 0.0)).1 - DVec2::new(0.5, 0.45))
            .abs()
            .max_element()
            < 1e-3
    );
    assert_eq!(Cubemap::new(0), Err(Error::Resolution { n: 0, max: Cubemap::MAX_N }));
    let mut out = [0u32; 1];
    assert_eq!(cube.texels(&[], &mut out), Err(Error::LengthMismatch { dirs: 0, out: 1 }));
    cube.texels(&[Vec3::NEG_Y], &mut out).unwrap();
    assert_eq!(out[0] as usize, cube.texel_index(DVec3::NEG_Y));
    cube.texels_f64(&[DVec3::Y], &mut out).unwrap();
    assert_eq!(out[0] as usize, cube.texel_index(DVec3::Y));
}

#[test]
fn cells_of_any_coordinate_are_valid() {
    for n in [1, 2, 3, 32, Cubemap::MAX_N] {
        let cube = Cubemap::new(n).unwrap();
        for (c, want) in [
            (f64::NAN, 0),
            (-f64::NAN, 0),
            (-0.0, 0),
            (f64::NEG_INFINITY, 0),
            (0.5, n / 2),
            (1.0, n - 1),
            (f64::INFINITY, n - 1),
        ] {
            assert_eq!(cube.cell_f64(c), want, "cell_f64({c}) at n {n}");
            assert_eq!(cube.cell_f32(c as f32), want, "cell_f32({c}) at n {n}");
        }
    }
}

/// A chunk of the batch holding a degenerate direction is redone one by one; the discarded fast-path result (NaN
/// for the zero vector) must not overflow the index arithmetic (this test runs with overflow checks on).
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
    for n in [1, 3, 32, Cubemap::MAX_N] {
        let cube = Cubemap::new(n).unwrap();
        for &bad in &degenerate {
            for at in [0, 3, 7] {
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
