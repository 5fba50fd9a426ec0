//! Tests of per-frame relighting, and the numerical stress tests of the whole pipeline: with all M terms the
//! wavelet relight reproduces brute force (eq. 3) under an HDR environment spanning 10⁶, on both grids and with
//! either weighting; the added error of f16 and quantized lightmaps stays within its stated bound.

use std::path::{Path, PathBuf};

use glam::DVec3;
use iai_io::{
    Channels, Codec, DirectionSource, EnvLayout, EnvMap, IaiHeader, IaiReader, IaiWriter,
    LmapReader, LmapWriteOptions, Mask, Orientation, QuantScale, Quantization, SampleType,
    Sparsity,
};

use super::*;
use crate::metrics::relative_l2_error;
use crate::{BuildOptions, NoProgress, Weighting, brute_force_env, build_lightmaps};

const W: u32 = 12;
const H: u32 = 9;

/// A small RGB scene on a grid: a checkered ground with a hemispherical bump and a floating occluder, diffuse
/// plus a white Phong lobe, with a few background pixels and camera metadata.
fn scene(dir: &Path, directions: DirectionSource) -> PathBuf {
    let dirs: Vec<DVec3> = match directions {
        DirectionSource::Isocube { n } => {
            let g = isocube::Isocube::new(n).unwrap();
            g.texel_iter().map(|t| g.texel_center(t)).collect()
        }
        DirectionSource::Cubemap { n } => {
            let g = cubemap::Cubemap::new(n).unwrap();
            g.texel_iter().map(|t| g.texel_center(t)).collect()
        }
        DirectionSource::Explicit(ref d) => {
            d.iter().map(|v| DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64)).collect()
        }
    };
    let mut header = IaiHeader::new(W, H, Channels::Rgb, SampleType::F32, directions.clone());
    let mask = Mask::from_fn(W, H, |x, y| !(x < 2 && y < 2));
    header.mask = Some(mask.clone());
    header.metadata.insert(
        "camera".into(),
        r#"{"model":"pinhole","eye":[0.5,-2,2],"target":[0.5,0.5,0],"up":[0,0,1],"vfov_deg":40}"#
            .into(),
    );
    let kind = match directions {
        DirectionSource::Isocube { .. } => "iso",
        DirectionSource::Cubemap { .. } => "cube",
        DirectionSource::Explicit(_) => "explicit",
    };
    let path = dir.join(format!("scene-{kind}-{}.iai", dirs.len()));
    let mut w = IaiWriter::create(&path, &header).unwrap();
    let pixels: Vec<(DVec3, DVec3, [f64; 3])> = mask
        .covered_pixels()
        .map(|(x, y)| {
            let (u, v) = ((x as f64 + 0.5) / W as f64, (y as f64 + 0.5) / H as f64);
            let d2 = (u - 0.5).powi(2) + (v - 0.5).powi(2);
            let albedo = if (x + y) % 2 == 0 { [0.8, 0.3, 0.2] } else { [0.2, 0.5, 0.9] };
            if d2 < 0.09 {
                let p = DVec3::new(u, v, (0.09 - d2).sqrt());
                (p, (p - DVec3::new(0.5, 0.5, 0.0)).normalize(), [0.7, 0.7, 0.6])
            } else {
                (DVec3::new(u, v, 0.0), DVec3::Z, albedo)
            }
        })
        .collect();
    let occluder = (DVec3::new(0.8, 0.2, 0.5), 0.15);
    for &d in &dirs {
        let mut image = Vec::with_capacity(pixels.len() * 3);
        for &(p, n, albedo) in &pixels {
            let oc = p - occluder.0;
            let b = oc.dot(d);
            let disc = b * b - (oc.length_squared() - occluder.1 * occluder.1);
            let shadow = disc > 0.0 && -b - disc.sqrt() > 0.0;
            let cos = n.dot(d);
            let lit = cos > 0.0 && !shadow;
            let r = 2.0 * n.z * n - DVec3::Z;
            let spec = if lit { 0.3 * r.dot(d).max(0.0).powi(20) } else { 0.0 };
            for a in albedo {
                let v = if lit { a * cos / std::f64::consts::PI + spec } else { 0.0 };
                image.push(v as f32);
            }
        }
        w.write_image(&image).unwrap();
    }
    w.finish().unwrap();
    path
}

/// A sky from 10⁻² to 1 plus a sun of 10⁴: a dynamic range of 10⁶ in one map.
fn hdr_sky() -> EnvMap {
    let sun = DVec3::new(0.5, -0.3, 0.8).normalize();
    EnvMap::from_fn(EnvLayout::LatLong, 256, 128, Orientation::IDENTITY, |d| {
        let d = DVec3::from_array(d);
        let sky = 1e-2 + (1.0 - 1e-2) * d.z.max(0.0).powi(2);
        let s = if d.dot(sun) > 0.998 { 1e4 } else { 0.0 };
        [(sky + s) as f32, (0.8 * sky + 0.9 * s) as f32, (0.6 * sky + 0.8 * s) as f32]
    })
    .unwrap()
}

fn build(iai: &Path, options: &BuildOptions) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene.lmap");
    build_lightmaps(&IaiReader::open(iai).unwrap(), &path, options, &mut NoProgress).unwrap();
    (dir, path)
}

/// The all-terms relight of `lmap` under `env` at `rotation`.
fn relight_all(lmap: &LmapReader, env: &EnvMap, rotation: f64) -> Vec<f32> {
    let mut r = Relighter::builder().terms(lmap.lightmap_count()).build(lmap).unwrap();
    let env = r.environment(env).unwrap();
    let mut out = vec![0.0; r.output_len()];
    r.relight_into(&env, rotation, &mut out).unwrap();
    out
}

#[test]
fn all_terms_reproduce_brute_force_for_a_dynamic_range_of_a_million_on_both_grids() {
    let dir = tempfile::tempdir().unwrap();
    let env = hdr_sky();
    for source in [DirectionSource::Isocube { n: 8 }, DirectionSource::Cubemap { n: 8 }] {
        let iai_path = scene(dir.path(), source.clone());
        let iai = IaiReader::open(&iai_path).unwrap();
        for weighting in [Weighting::Lighting, Weighting::Transport] {
            let (_d, lmap_path) =
                build(&iai_path, &BuildOptions { weighting, ..Default::default() });
            let lmap = LmapReader::open(&lmap_path).unwrap();
            for rotation in [0.0, 1.3] {
                let brute = brute_force_env(&iai, &env, rotation, Sampling::Area).unwrap();
                let wavelet = relight_all(&lmap, &env, rotation);
                let err = relative_l2_error(&wavelet, &brute).unwrap();
                assert!(err <= 1e-5, "{source:?} {weighting:?} rotation {rotation}: {err:e}");
            }
        }
    }
}

/// The same on the octahedral square (S = 16, M = 256): its `.iai` holds the texel centres as explicit
/// directions, the build resamples them onto the square (the identity), and brute force sums over them.
#[test]
fn all_terms_reproduce_brute_force_on_the_octahedral_square() {
    all_terms_reproduce_brute_force_on(crate::Grid::octahedral(16).unwrap(), 256);
}

/// The same on HEALPix (Nside = 4, M = 192), whose `.iai` also holds its texel centres as explicit directions.
#[test]
fn all_terms_reproduce_brute_force_on_healpix() {
    all_terms_reproduce_brute_force_on(crate::Grid::healpix(4).unwrap(), 192);
}

#[track_caller]
fn all_terms_reproduce_brute_force_on(grid: crate::Grid, m: usize) {
    let dir = tempfile::tempdir().unwrap();
    let env = hdr_sky();
    let iai_path = scene(dir.path(), crate::SphereGrid::direction_source(&grid));
    let iai = IaiReader::open(&iai_path).unwrap();
    for weighting in [Weighting::Lighting, Weighting::Transport] {
        let basis = Some(crate::SphereGrid::basis(&grid));
        let (_d, lmap_path) =
            build(&iai_path, &BuildOptions { basis, weighting, ..Default::default() });
        let lmap = LmapReader::open(&lmap_path).unwrap();
        assert_eq!(lmap.lightmap_count(), m);
        let on = crate::BruteGrid::like_lmap(&iai, lmap.header()).unwrap();
        assert_eq!(on.grid, grid);
        for rotation in [0.0, 1.3] {
            let brute =
                crate::brute_force_env_on(&iai, &env, rotation, Sampling::Area, &on).unwrap();
            let wavelet = relight_all(&lmap, &env, rotation);
            let err = relative_l2_error(&wavelet, &brute).unwrap();
            assert!(err <= 1e-5, "{grid} {weighting:?} rotation {rotation}: {err:e}");
        }
    }
}

/// The relative L2 error that f16 and 8-bit quantized lightmaps add to the all-terms f32 relight, measured on
/// the isocube scene under the HDR sky. Bounds: f16 rounds each value to 2⁻¹¹ relative (errors partly cancel
/// in the sum); the dithered 8-bit code has a step of max|v|/127 per block.
#[test]
fn f16_and_quantized_lightmaps_add_a_bounded_error() {
    let dir = tempfile::tempdir().unwrap();
    let env = hdr_sky();
    let iai_path = scene(dir.path(), DirectionSource::Isocube { n: 8 });
    let (_d, f32_path) = build(&iai_path, &BuildOptions::default());
    let reference = relight_all(&LmapReader::open(&f32_path).unwrap(), &env, 0.4);
    let q8 = Codec::Quantized(Quantization { bits: 8, scale: QuantScale::PerBlock, seed: 1 });
    for (codec, bound) in [(Codec::F16, 1e-3), (q8, 3e-2)] {
        let write = LmapWriteOptions {
            codec: codec.clone(),
            sparsity: Sparsity::Auto,
            zero_threshold: 0.0,
        };
        let (_d, path) = build(&iai_path, &BuildOptions { write, ..Default::default() });
        let got = relight_all(&LmapReader::open(&path).unwrap(), &env, 0.4);
        let err = relative_l2_error(&got, &reference).unwrap();
        assert!(err > 0.0 && err <= bound, "{codec:?}: {err:e} > {bound:e}");
    }
}

#[test]
fn frames_select_the_top_terms_of_their_own_rotation() {
    let dir = tempfile::tempdir().unwrap();
    let env = hdr_sky();
    let iai_path = scene(dir.path(), DirectionSource::Isocube { n: 8 });
    let (_d, lmap_path) = build(&iai_path, &BuildOptions::default());
    let lmap = LmapReader::open(&lmap_path).unwrap();
    for priority in Priority::ALL {
        let mut r = Relighter::builder().terms(30).select(priority).build(&lmap).unwrap();
        let prepared = r.environment(&env).unwrap();
        let projector = Projector::for_lmap(lmap.header(), &env, Sampling::Area).unwrap();
        let mut selector = Selector::for_lmap(priority, &lmap);
        let mut out = vec![0.0; r.output_len()];
        for rotation in [0.0, 0.7, 2.0] {
            r.relight_into(&prepared, rotation, &mut out).unwrap();
            let lighting = projector.project(rotation).unwrap();
            let mut want = selector.select(lighting.coefficients(), 30).unwrap();
            want.retain(|t| !lmap.coefficient(t.k as usize).is_zero());
            // Skipping zero lightmaps only ever replaces useless terms by others.
            let got: Vec<u32> = r.terms().iter().map(|t| t.k).collect();
            assert!(want.iter().all(|t| got.contains(&t.k)), "{priority:?} {rotation}");
            assert!(r.terms().len() <= 30);
            assert_eq!(r.lighting().rotation(), rotation);
            // The frame is the render of exactly those terms.
            let mut direct = vec![0.0; r.output_len()];
            r.renderer().render_into(r.terms(), &mut direct).unwrap();
            assert_eq!(out, direct);
        }
    }
}

#[test]
fn more_terms_never_increase_the_error_much_and_all_terms_are_exact() {
    let dir = tempfile::tempdir().unwrap();
    let env = hdr_sky();
    let iai_path = scene(dir.path(), DirectionSource::Isocube { n: 8 });
    let iai = IaiReader::open(&iai_path).unwrap();
    let (_d, lmap_path) = build(&iai_path, &BuildOptions::default());
    let lmap = LmapReader::open(&lmap_path).unwrap();
    let brute = brute_force_env(&iai, &env, 0.0, Sampling::Area).unwrap();
    let mut errors = Vec::new();
    for terms in [4, 16, 64, 384] {
        let mut r = Relighter::builder().terms(terms).build(&lmap).unwrap();
        let prepared = r.environment(&env).unwrap();
        let mut out = vec![0.0; r.output_len()];
        r.relight_into(&prepared, 0.0, &mut out).unwrap();
        errors.push(relative_l2_error(&out, &brute).unwrap());
    }
    assert!(errors[0] > errors[3] && errors[3] <= 1e-5, "{errors:?}");
    assert!(errors[2] < errors[0], "{errors:?}");
}

#[test]
fn relight_shows_the_turned_environment_behind_the_scene() {
    let dir = tempfile::tempdir().unwrap();
    let env = hdr_sky();
    let iai_path = scene(dir.path(), DirectionSource::Isocube { n: 4 });
    let (_d, lmap_path) = build(&iai_path, &BuildOptions::default());
    let lmap = LmapReader::open(&lmap_path).unwrap();
    let mut r = Relighter::builder().terms(10).build(&lmap).unwrap();
    let prepared = r.environment(&env).unwrap();
    let (image, _) = r.relight(&prepared, 0.9, None).unwrap();
    let camera =
        iai_io::Camera::from_metadata(&lmap.header().metadata, lmap.path()).unwrap().unwrap();
    let d = camera.ray_direction(0, 0, W, H);
    assert_eq!(image.pixel(0, 0), env.radiance(Orientation::rotation_z(0.9).to_map(d)));
    let (flat, _) = r.relight(&prepared, 0.9, Some([0.5; 3])).unwrap();
    assert_eq!(flat.pixel(1, 1), [0.5; 3]);
    // The covered pixels are the frame of relight_into.
    let mut covered = vec![0.0; r.output_len()];
    r.relight_into(&prepared, 0.9, &mut covered).unwrap();
    assert_eq!(flat.pixel(2, 0), &covered[..3]);
}

#[test]
fn environments_of_another_basis_and_bad_rotations_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let env = hdr_sky();
    let iso = scene(dir.path(), DirectionSource::Isocube { n: 4 });
    let cube = scene(dir.path(), DirectionSource::Cubemap { n: 4 });
    let (_a, iso_lmap) = build(&iso, &BuildOptions::default());
    let (_b, cube_lmap) = build(&cube, &BuildOptions::default());
    let (iso_lmap, cube_lmap) =
        (LmapReader::open(&iso_lmap).unwrap(), LmapReader::open(&cube_lmap).unwrap());
    let mut r = Relighter::builder().build(&iso_lmap).unwrap();
    let other = Relighter::builder().build(&cube_lmap).unwrap();
    let wrong = other.environment(&env).unwrap();
    let mut out = vec![0.0; r.output_len()];
    let e = r.relight_into(&wrong, 0.0, &mut out);
    assert!(matches!(e, Err(crate::Error::Mismatch { .. })), "{e:?}");
    let right = r.environment(&env).unwrap();
    assert!(matches!(
        r.relight_into(&right, f64::NAN, &mut out),
        Err(crate::Error::Argument { .. })
    ));
    let mut short = vec![0.0; 3];
    assert!(matches!(
        r.relight_into(&right, 0.0, &mut short),
        Err(crate::Error::Render(RenderError::OutputLength { .. }))
    ));
    // An environment map cannot hold a NaN in the first place.
    assert!(
        EnvMap::from_pixels(
            EnvLayout::LatLong,
            2,
            1,
            vec![1.0, f32::NAN, 1.0, 1.0, 1.0, 1.0],
            Orientation::IDENTITY
        )
        .is_err()
    );
}

use crate::RenderError;
