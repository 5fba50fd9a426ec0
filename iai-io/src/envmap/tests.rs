//! Tests of environment maps.

use proptest::prelude::*;
use rand::RngExt;

use super::*;
use crate::error::Part;
use crate::testutil::{rng, uniform};

fn shipped(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/env").join(format!("{name}.exr"))
}

fn luminance(p: [f32; 3]) -> f32 {
    0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]
}

/// The shipped DWAB maps decode as `data/env/SOURCE.md` measured them with the C++ decoder: the same negative
/// sample counts and peaks, and the brightest pixels where the table says, in Blender's lat-long convention.
#[test]
fn shipped_dwab_maps_decode_in_blender_orientation() {
    let options = EnvMapOptions { picture: PictureOptions::clamping(), ..Default::default() };
    // (name, negative samples, max L, u and elevation in degrees of the brightest pixel)
    for (name, negatives, max_l, u, el) in [
        ("courtyard", 1818, 52.882, 0.934f64, 14.6f64),
        ("forest", 784, 953.92, 0.599, 19.9),
        ("studio", 3, 110.92, 0.693, 7.6),
        ("sunset", 5, 2090.3, 0.600, 3.3),
    ] {
        let map = EnvMap::read(shipped(name), &options).unwrap();
        assert_eq!((map.layout(), map.width(), map.height()), (EnvLayout::LatLong, 1024, 512));
        assert_eq!(map.clamped().negative, negatives, "{name}");
        assert_eq!(map.clamped().non_finite, 0);
        let (best, at) = map
            .pixels()
            .chunks_exact(3)
            .enumerate()
            .map(|(i, p)| (luminance([p[0], p[1], p[2]]), i))
            .fold((0f32, 0), |a, b| if b.0 > a.0 { b } else { a });
        assert!((best - max_l).abs() < 1e-3 * max_l, "{name}: max L {best}");
        let d = map.pixel_direction((at % 1024) as u32, (at / 1024) as u32).unwrap();
        let phi = (0.5 - u) * 2.0 * PI;
        let el = el.to_radians();
        let want = [el.cos() * phi.cos(), el.cos() * phi.sin(), el.sin()];
        assert!(
            dot(d, want) > (0.6f64).to_radians().cos(),
            "{name}: brightest at {d:?}, expected {want:?}"
        );
        // The lookup at that direction sees the peak.
        assert!(luminance(map.radiance(d)) > 0.5 * best, "{name}");
    }
    // The sun of sunset.exr lies at atan2(y, x) = −36°, just above the horizon.
    let sunset = EnvMap::read(shipped("sunset"), &options).unwrap();
    let sun = [(-36f64).to_radians().cos(), (-36f64).to_radians().sin(), 0.058];
    assert!(luminance(sunset.radiance(sun)) > 500.0);
    // Without the clamp option the first negative sample is rejected with its position.
    let err = EnvMap::read(shipped("studio"), &EnvMapOptions::default()).unwrap_err();
    assert!(matches!(err, Error::BadSample { part: Part::Sample { .. }, .. }), "{err}");
}

/// A smooth, positive radiance function.
fn smooth(d: [f64; 3]) -> [f32; 3] {
    let v = 1.0 + 0.5 * d[0] + 0.3 * d[1] * d[1] - 0.2 * d[2] + 0.25 * d[0] * d[2];
    [v as f32, (2.0 * v) as f32, (0.5 + d[1] * 0.4 + 0.5) as f32]
}

fn maps_of(f: fn([f64; 3]) -> [f32; 3], orientation: Orientation) -> Vec<EnvMap> {
    [
        (EnvLayout::LatLong, 256, 128),
        (EnvLayout::AngularProbe, 256, 256),
        (EnvLayout::VerticalCross, 192, 256),
        (EnvLayout::HorizontalCross, 256, 192),
    ]
    .into_iter()
    .map(|(l, w, h)| EnvMap::from_fn(l, w, h, orientation, f).unwrap())
    .collect()
}

fn unit(x: f64, y: f64, z: f64) -> [f64; 3] {
    normalize([x, y, z]).unwrap_or([0.0, 0.0, 1.0])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Every layout reproduces a smooth function everywhere (poles, seam, face edges and corners included), to
    /// the bilinear error; the probe away from its singular rim.
    #[test]
    fn every_layout_reproduces_a_smooth_function(x in -1.0..1.0f64, y in -1.0..1.0f64, z in -1.0..1.0f64, snap in 0u8..6) {
        // Half of the cases are snapped onto the hard places: poles, the φ seam, cube edges and corners.
        let d = match snap {
            0 => unit(x * 1e-7, y * 1e-7, z.signum()),
            1 => unit(-1.0, y * 1e-6, z),
            2 => unit(x.signum(), y.signum(), z),
            3 => unit(x.signum(), y.signum(), z.signum()),
            _ => unit(x, y, z),
        };
        let maps = MAPS.with(|m| m.clone());
        for map in &maps {
            if map.layout() == EnvLayout::AngularProbe && d[0] < -0.9 {
                continue;
            }
            let got = map.radiance(d);
            let want = smooth(d);
            // At the 8 cube corners three faces meet and the fourth texel of the footprint is approximated; snap 2
            // (a cube edge, |x| = |y|) comes within 1e-4 of a corner when |z| ≈ |x| (a saved regression).
            let corner = (snap == 2 || snap == 3) && matches!(map.layout(), EnvLayout::VerticalCross | EnvLayout::HorizontalCross);
            let eps = if corner { 5e-3 } else { 2e-3 };
            for c in 0..3 {
                prop_assert!((got[c] - want[c]).abs() < eps, "{:?} at {d:?}: {got:?} vs {want:?}", map.layout());
            }
        }
    }
}

thread_local! {
    static MAPS: Vec<EnvMap> = maps_of(smooth, Orientation::IDENTITY);
}

fn random_map(layout: EnvLayout, w: u32, h: u32, seed: u64) -> EnvMap {
    let mut r = rng(seed);
    let image =
        Image::from_pixels(w, h, 3, uniform(&mut r, (w * h * 3) as usize, 0.0, 10.0)).unwrap();
    EnvMap::from_image(image, layout, Orientation::IDENTITY).unwrap()
}

#[test]
fn pixel_centres_return_their_texel() {
    for (layout, w, h) in [
        (EnvLayout::LatLong, 64, 32),
        (EnvLayout::AngularProbe, 40, 40),
        (EnvLayout::VerticalCross, 24, 32),
        (EnvLayout::HorizontalCross, 32, 24),
    ] {
        let map = random_map(layout, w, h, 1);
        for y in 0..h {
            for x in 0..w {
                if let Some(d) = map.pixel_direction(x, y) {
                    let got = map.radiance(d);
                    let want = map.texel(x, y);
                    for c in 0..3 {
                        assert!(
                            (got[c] - want[c]).abs() < 1e-4,
                            "{layout:?} ({x}, {y}): {got:?} vs {want:?}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn lat_long_is_continuous_across_the_seam_and_single_valued_at_the_poles() {
    let map = random_map(EnvLayout::LatLong, 64, 32, 2);
    let mut r = rng(3);
    for _ in 0..1000 {
        let theta: f64 = r.random_range(0.0..PI);
        let e = 1e-9;
        let a =
            map.radiance([theta.sin() * (PI - e).cos(), theta.sin() * (PI - e).sin(), theta.cos()]);
        let b = map.radiance([
            theta.sin() * (-PI + e).cos(),
            theta.sin() * (-PI + e).sin(),
            theta.cos(),
        ]);
        for c in 0..3 {
            assert!((a[c] - b[c]).abs() < 1e-4, "seam at θ {theta}: {a:?} vs {b:?}");
        }
        // Near a pole every longitude gives the pole's value.
        let phi: f64 = r.random_range(-PI..PI);
        for (z, pole) in [(1.0, 0), (-1.0, 1)] {
            let got = map.radiance([1e-9 * phi.cos(), 1e-9 * phi.sin(), z]);
            for (g, p) in got.iter().zip(&map.poles[pole]) {
                assert!((g - p).abs() < 1e-4);
            }
        }
    }
    // Pole value = the first row's mean.
    let mean: f32 = (0..64).map(|x| map.texel(x, 0)[1]).sum::<f32>() / 64.0;
    assert!((map.radiance([0.0, 0.0, 1.0])[1] - mean).abs() < 1e-4);
}

#[test]
fn default_lat_long_orientation_is_blenders() {
    // A map lit in one column: the centre column looks along +x, a quarter along +y, three quarters along −y.
    for (column, dir) in [
        (32u32, [1.0, 0.0, 0.0]),
        (16, [0.0, 1.0, 0.0]),
        (48, [0.0, -1.0, 0.0]),
        (0, [-1.0, 0.0, 0.0]),
    ] {
        let image = Image::from_fn(64, 32, 1, |x, _, p| {
            p[0] = if x == column || (x + 1) % 64 == column { 1.0 } else { 0.0 }
        });
        let map = EnvMap::from_image(image, EnvLayout::LatLong, Orientation::IDENTITY).unwrap();
        let col = map.radiance(dir);
        assert_eq!(col, [1.0; 3], "column {column}");
        assert_eq!(map.radiance(dir.map(|c: f64| -c)), [0.0; 3]);
    }
    // Row 0 is the zenith.
    let image = Image::from_fn(64, 32, 1, |_, y, p| p[0] = if y == 0 { 5.0 } else { 0.0 });
    let map = EnvMap::from_image(image, EnvLayout::LatLong, Orientation::IDENTITY).unwrap();
    assert_eq!(map.radiance([0.0, 0.0, 1.0]), [5.0; 3]);
    assert_eq!(map.radiance([0.0, 0.0, -1.0]), [0.0; 3]);
}

#[test]
fn orientation_rotates_lookups() {
    let plain = random_map(EnvLayout::HorizontalCross, 32, 24, 4);
    let angle = 0.7;
    let turned = EnvMap { orientation: Orientation::rotation_z(angle), ..plain.clone() };
    let mut r = rng(5);
    for _ in 0..500 {
        let d =
            unit(r.random_range(-1.0..1.0), r.random_range(-1.0..1.0), r.random_range(-1.0..1.0));
        let (s, c) = f64::sin_cos(angle);
        let rotated = [c * d[0] - s * d[1], s * d[0] + c * d[1], d[2]];
        let (a, b) = (plain.radiance(d), turned.radiance(rotated));
        for k in 0..3 {
            assert!((a[k] - b[k]).abs() < 1e-4);
        }
    }
    assert!(
        Orientation::from_world_to_map([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]])
            .is_none(),
        "a reflection"
    );
    assert!(
        Orientation::from_world_to_map([[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
            .is_none()
    );
    let m = Orientation::rotation_z(0.3).world_to_map_matrix();
    assert!(Orientation::from_world_to_map(m).is_some());
}

#[test]
fn layouts_and_bad_pictures() {
    assert_eq!(EnvLayout::detect(200, 100), Some(EnvLayout::LatLong));
    assert_eq!(EnvLayout::detect(64, 64), Some(EnvLayout::AngularProbe));
    assert_eq!(EnvLayout::detect(96, 128), Some(EnvLayout::VerticalCross));
    assert_eq!(EnvLayout::detect(128, 96), Some(EnvLayout::HorizontalCross));
    assert_eq!(EnvLayout::detect(100, 30), None);
    let image = Image::from_fn(10, 10, 3, |_, _, _| {});
    assert!(matches!(
        EnvMap::from_image(image, EnvLayout::LatLong, Orientation::IDENTITY),
        Err(Error::Unsupported { .. })
    ));
    let image =
        Image::from_fn(8, 4, 3, |x, y, p| p[2] = if (x, y) == (5, 2) { f32::NAN } else { 1.0 });
    let err = EnvMap::from_image(image, EnvLayout::LatLong, Orientation::IDENTITY).unwrap_err();
    assert!(
        matches!(err, Error::BadSample { part: Part::Sample { x: 5, y: 2, channel: 2 }, .. }),
        "{err}"
    );
    // Grey maps are replicated to RGB; zero directions give 0.
    let map = EnvMap::from_image(
        Image::from_fn(8, 4, 1, |_, _, p| p[0] = 2.0),
        EnvLayout::LatLong,
        Orientation::IDENTITY,
    )
    .unwrap();
    assert_eq!(map.radiance([0.3, 0.1, 0.2]), [2.0; 3]);
    assert_eq!(map.radiance([0.0; 3]), [0.0; 3]);
    assert_eq!(map.radiance([f64::NAN, 0.0, 1.0]), [0.0; 3]);
}

#[test]
fn a_cross_picture_on_disk_reads_with_a_detected_layout() {
    let (_d, path) = crate::testutil::scratch("cross.exr");
    let map =
        EnvMap::from_fn(EnvLayout::VerticalCross, 48, 64, Orientation::IDENTITY, smooth).unwrap();
    Image::from_pixels(48, 64, 3, map.pixels().to_vec())
        .unwrap()
        .write_exr(&path, crate::picture::ExrPrecision::F32)
        .unwrap();
    let back = EnvMap::read(&path, &EnvMapOptions::default()).unwrap();
    assert_eq!(back.layout(), EnvLayout::VerticalCross);
    assert_eq!(back, map);
}

#[test]
fn a_radiance_hdr_lat_long_reads_like_its_pixels() {
    let (_d, path) = crate::testutil::scratch("sky.hdr");
    let map = EnvMap::from_fn(EnvLayout::LatLong, 64, 32, Orientation::IDENTITY, smooth).unwrap();
    Image::from_pixels(64, 32, 3, map.pixels().to_vec()).unwrap().write_hdr(&path).unwrap();
    let back = EnvMap::read(&path, &EnvMapOptions::default()).unwrap();
    assert_eq!(back.layout(), EnvLayout::LatLong);
    // RGBE shares one exponent per pixel: the step is at most the pixel's largest channel / 128.
    for (pa, pb) in back.pixels().chunks(3).zip(map.pixels().chunks(3)) {
        let max = pb.iter().copied().fold(0f32, f32::max);
        for (a, b) in pa.iter().zip(pb) {
            assert!((a - b).abs() <= max / 128.0, "{a} vs {b}");
        }
    }
}

/// Lookups do not depend on the direction's length, from subnormal to near f64::MAX, in every
/// orientation (the rotation runs after the exact power-of-two scaling, so it cannot overflow either).
#[test]
fn lookups_at_any_length_equal_the_unit_lookup() {
    let f = |d: [f64; 3]| [1.0 + d[0] as f32, 1.0 + d[1] as f32, 2.0 + d[2] as f32];
    for orientation in [Orientation::IDENTITY, Orientation::rotation_z(0.7)] {
        let map = EnvMap::from_fn(EnvLayout::LatLong, 32, 16, orientation, f).unwrap();
        for d in [[0.5f64, -0.5, 0.7], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]] {
            let unit = map.radiance(d);
            for s in [2f64.powi(-1020), 1e-300, 1e-170, 1e170, 1e300, 2f64.powi(1023)] {
                let got = map.radiance(d.map(|c| c * s));
                assert!(got.iter().all(|v| v.is_finite()), "{d:?} × {s:e}: {got:?}");
                for (g, u) in got.iter().zip(unit) {
                    assert!((g - u).abs() <= 1e-5 * u.abs(), "{d:?} × {s:e}: {got:?} vs {unit:?}");
                }
            }
        }
        // The smallest subnormal along an axis is that axis.
        assert_eq!(map.radiance([0.0, 0.0, -5e-324]), map.radiance([0.0, 0.0, -1.0]));
        assert_eq!(map.radiance([0.0; 3]), [0.0; 3]);
        assert_eq!(map.radiance([f64::NAN, 0.0, 1.0]), [0.0; 3]);
        assert_eq!(map.radiance([f64::INFINITY, 0.0, 1.0]), [0.0; 3]);
    }
}
