//! Tests of brute-force relighting against an independent naive loop.

use iai_io::{Channels, DirectionSource, IaiReader, ReadOptions};
use rand::RngExt;

use super::*;
use crate::testutil::{Scene, hdr_env, poke_sample, rng, scratch, write_iai};

#[test]
fn brute_force_matches_a_naive_loop() {
    for (channels, masked) in [(Channels::Rgb, true), (Channels::Mono, false)] {
        let (_dir, path) = scratch("s.iai");
        let scene = Scene { channels, masked, ..Scene::new(DirectionSource::Cubemap { n: 4 }) };
        write_iai(&path, &scene, 7);
        let iai = IaiReader::open(&path).unwrap();
        let mut r = rng(8);
        let weights: Vec<[f64; 3]> = (0..96)
            .map(|_| {
                [r.random_range(0.0..1e3), r.random_range(0.0..1.0), r.random_range(0.0..1e-3)]
            })
            .collect();
        let got = brute_force(&iai, &weights).unwrap();
        let (p, c) = (iai.covered_pixels(), iai.channels());
        let mut image = vec![0.0f32; p * c];
        let mut want = vec![0.0f64; p * 3];
        for (i, w) in weights.iter().enumerate() {
            iai.read_image_into(i, &mut image).unwrap();
            for q in 0..p {
                for ch in 0..3 {
                    want[q * 3 + ch] += image[q * c + if c == 1 { 0 } else { ch }] as f64 * w[ch];
                }
            }
        }
        let want: Vec<f32> = want.iter().map(|&v| v as f32).collect();
        assert_eq!(got, want, "{channels:?}");
    }
}

#[test]
fn brute_force_env_integrates_the_quadrature() {
    let (_dir, path) = scratch("s.iai");
    write_iai(&path, &Scene::new(DirectionSource::Isocube { n: 4 }), 9);
    let iai = IaiReader::open(&path).unwrap();
    let env = hdr_env(128, [0.0, 0.3, 1.0], 0.1);
    let grid = Grid::isocube(4).unwrap();
    let radiance = GridSampler::new(grid, &env, Sampling::Area).unwrap().sample(0.5).unwrap();
    let want = brute_force(&iai, &quadrature_weights(&grid, &radiance).unwrap()).unwrap();
    assert_eq!(brute_force_env(&iai, &env, 0.5, Sampling::Area).unwrap(), want);
    assert!(want.iter().any(|&v| v > 1.0));
}

#[test]
fn nan_in_an_iai_is_an_error() {
    let (_dir, path) = scratch("s.iai");
    write_iai(&path, &Scene::new(DirectionSource::Isocube { n: 2 }), 10);
    let mut bytes = std::fs::read(&path).unwrap();
    poke_sample(&mut bytes, 5, f32::NAN);
    let iai = IaiReader::from_bytes_with(&bytes, &ReadOptions::structure_only()).unwrap();
    // Verification, before anything is summed, names the image.
    let err = brute_force(&iai, &vec![[0.0; 3]; 24]).unwrap_err();
    match &err {
        Error::File(e) => assert!(e.to_string().contains("reference image 5"), "{e}"),
        other => panic!("{other:?}"),
    }
    // Past it (taken as verified), the sum's own scan still names the image.
    iai.assume_verified();
    let err = brute_force(&iai, &vec![[0.0; 3]; 24]).unwrap_err();
    match err {
        Error::NonFinite { what, .. } => assert!(what.contains("reference image 5"), "{what}"),
        other => panic!("{other:?}"),
    }
    assert!(brute_force(&iai, &[]).is_err());
}

#[test]
fn explicit_directions_take_their_texels_weights() {
    // One light at the zenith with the default maximum angle (π for one capture): every texel is lit by it,
    // so a pixel of transport P under it sees P · ∫ L dω.
    let (_dir, path) = scratch("s.iai");
    let explicit =
        Scene { masked: false, ..Scene::new(DirectionSource::Explicit(vec![[0.0, 0.0, 1.0]])) };
    write_iai(&path, &explicit, 11);
    let iai = IaiReader::open(&path).unwrap();
    let env = hdr_env(64, [0.0, 0.0, 1.0], 0.1);
    let got = brute_force_env(&iai, &env, 0.0, Sampling::Area).unwrap();
    let grid = Grid::isocube(32).unwrap();
    let radiance = GridSampler::new(grid, &env, Sampling::Area).unwrap().sample(0.0).unwrap();
    let weights = quadrature_weights(&grid, &radiance).unwrap();
    let total: [f64; 3] = std::array::from_fn(|c| weights.iter().map(|w| w[c]).sum());
    let want = brute_force(&iai, &[total]).unwrap();
    assert_eq!(got, want);
}

/// Brute force on the grid a set of lightmaps was built on (from the build options or read back from the
/// `.lmap`) is their full-coefficient relight, for explicit directions resampled onto several grids; on another
/// grid it is not.
#[test]
fn brute_force_on_the_lightmaps_grid_is_their_full_coefficient_relight() {
    use crate::{BuildOptions, NoProgress, Relighter, build_lightmaps};
    use iai_io::{Basis, LmapReader};
    let (dir, path) = scratch("dome.iai");
    // 40 lights on the upper hemisphere (a Fibonacci spiral), as an RTI dome has.
    let dome = crate::dome_directions(40);
    write_iai(&path, &Scene::new(DirectionSource::Explicit(dome)), 12);
    let iai = IaiReader::open(&path).unwrap();
    let env = hdr_env(128, [0.3, 0.2, 0.9], 0.2);
    let rotation = 0.4;
    let lmap_path = dir.path().join("dome.lmap");
    let haar = |basis, max_angle: Option<f64>| BuildOptions {
        basis: Some(basis),
        resample: ResampleOptions {
            max_angle: max_angle.map(f64::to_radians),
            ..ResampleOptions::default()
        },
        ..BuildOptions::default()
    };
    let cases = [
        haar(Basis::IsoHaar { n: 8 }, None),
        haar(Basis::CubeHaar { n: 4 }, None),
        haar(Basis::IsoHaar { n: 8 }, Some(20.0)),
        BuildOptions {
            basis: Some(Basis::Sh { order: 3 }),
            quadrature: Some(Grid::isocube(8).unwrap()),
            ..BuildOptions::default()
        },
    ];
    for options in &cases {
        build_lightmaps(&iai, &lmap_path, options, &mut NoProgress).unwrap();
        let lmap = LmapReader::open(&lmap_path).unwrap();
        let like = BruteGrid::like_lmap(&iai, lmap.header()).unwrap();
        assert_eq!(like, BruteGrid::for_build(iai.header(), options).unwrap(), "{options:?}");
        if matches!(options.basis, Some(Basis::Sh { .. })) {
            continue; // SH of degree 3 is a projection, not the sum over the grid
        }
        let brute = brute_force_env_on(&iai, &env, rotation, Sampling::Area, &like).unwrap();
        let mut relighter = Relighter::builder().terms(lmap.lightmap_count()).build(&lmap).unwrap();
        let environment = relighter.environment(&env).unwrap();
        let mut frame = vec![0.0; relighter.output_len()];
        relighter.relight_into(&environment, rotation, &mut frame).unwrap();
        let error = crate::metrics::relative_l2_error(&frame, &brute).unwrap();
        assert!(error < 1e-5, "{options:?}: {error}");
        // The default grid (isocube N = 32) is another sum.
        let default = brute_force_env(&iai, &env, rotation, Sampling::Area).unwrap();
        let off = crate::metrics::relative_l2_error(&frame, &default).unwrap();
        assert!(off > 1e-3, "{options:?}: {off}");
    }
    // Lightmaps of another image are refused.
    let (_d2, other) = scratch("other.iai");
    write_iai(
        &other,
        &Scene { masked: false, ..Scene::new(DirectionSource::Isocube { n: 2 }) },
        13,
    );
    let other = IaiReader::open(&other).unwrap();
    let lmap = LmapReader::open(&lmap_path).unwrap();
    assert!(matches!(BruteGrid::like_lmap(&other, lmap.header()), Err(Error::Argument { .. })));
}
