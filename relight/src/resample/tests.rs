//! Tests of nearest-direction resampling.

use iai_io::{DirectionSource, IaiReader, LmapReader};

use super::*;
use crate::build::{BuildOptions, build_lightmaps};
use crate::progress::NoProgress;
use crate::testutil::{Scene, scratch, write_iai};

fn centres(grid: &Grid) -> Vec<[f32; 3]> {
    grid.centers().iter().map(|c| c.as_vec3().to_array()).collect()
}

#[test]
fn a_grid_given_as_explicit_directions_maps_to_itself() {
    for grid in [Grid::isocube(4).unwrap(), Grid::cubemap(4).unwrap(), Grid::isocube(3).unwrap()] {
        let r = Resampling::nearest(&grid, &centres(&grid), &ResampleOptions::default()).unwrap();
        for t in 0..grid.texel_count() {
            assert_eq!(r.source(t), Some(t), "{grid}");
        }
        let rep = r.report();
        assert_eq!(
            (rep.dark_texels, rep.unused_captures, rep.captures),
            (0, 0, grid.texel_count())
        );
        assert!(rep.largest_distance < 1e-6);
    }
}

#[test]
fn resampled_explicit_iai_reproduces_the_grid_iai() {
    let grid = Grid::cubemap(4).unwrap();
    let (dir, grid_path) = scratch("grid.iai");
    let explicit_path = dir.path().join("explicit.iai");
    write_iai(&grid_path, &Scene::new(grid.direction_source()), 21);
    write_iai(&explicit_path, &Scene::new(DirectionSource::Explicit(centres(&grid))), 21);
    let (gi, ei) = (IaiReader::open(&grid_path).unwrap(), IaiReader::open(&explicit_path).unwrap());
    // The two files hold the same images (the synthetic transport is a function of direction).
    let out = dir.path().join("resampled.iai");
    let report = resample_iai(&ei, &grid, &ResampleOptions::default(), &out).unwrap();
    assert_eq!(report.dark_texels, 0);
    let ri = IaiReader::open(&out).unwrap();
    assert_eq!(ri.header().directions, grid.direction_source());
    assert_eq!(ri.header().metadata["resample_dark_texels"], "0");
    let mut a = vec![0.0; gi.header().samples_per_image()];
    let mut b = a.clone();
    for i in 0..gi.direction_count() {
        gi.read_image_into(i, &mut a).unwrap();
        ri.read_image_into(i, &mut b).unwrap();
        // The explicit file's directions are the centres rounded to f32: the glossy lobe feels it.
        let max =
            a.iter().zip(&b).map(|(x, y)| (x - y).abs() / x.abs().max(1.0)).fold(0.0, f32::max);
        assert!(max < 1e-5, "image {i}: {max}");
    }
    // Lightmaps built straight from the explicit IAI equal those of the resampled one.
    let (l1, l2) = (dir.path().join("a.lmap"), dir.path().join("b.lmap"));
    let opts = BuildOptions { basis: Some(grid.basis()), ..BuildOptions::default() };
    let rep = build_lightmaps(&ei, &l1, &opts, &mut NoProgress).unwrap();
    assert_eq!(rep.resample.unwrap().dark_texels, 0);
    build_lightmaps(&ri, &l2, &opts, &mut NoProgress).unwrap();
    let (r1, r2) = (LmapReader::open(&l1).unwrap(), LmapReader::open(&l2).unwrap());
    let mut x = vec![0.0; r1.covered_pixels() * 3];
    let mut y = x.clone();
    for k in 0..r1.lightmap_count() {
        r1.read_lightmap_into(k, &mut x).unwrap();
        r2.read_lightmap_into(k, &mut y).unwrap();
        assert_eq!(x, y, "lightmap {k}");
    }
    assert_eq!(r1.header().metadata["resample_captures"], "96");
}

#[test]
fn a_hemisphere_dome_leaves_the_lower_hemisphere_dark() {
    // 40 lights on rings at elevations 15°, 35°, 55°, 75° (the RTI practice).
    let mut lights = Vec::new();
    for (ring, count) in [(15.0f64, 14), (35.0, 12), (55.0, 9), (75.0, 5)] {
        for j in 0..count {
            let (el, az) = (ring.to_radians(), j as f64 / count as f64 * std::f64::consts::TAU);
            lights.push([
                (el.cos() * az.cos()) as f32,
                (el.cos() * az.sin()) as f32,
                el.sin() as f32,
            ]);
        }
    }
    let grid = Grid::isocube(8).unwrap();
    let r = Resampling::nearest(&grid, &lights, &ResampleOptions::default()).unwrap();
    let rep = *r.report();
    assert_eq!(rep.captures, 40);
    assert!(rep.max_angle > rep.median_spacing && rep.max_angle < 1.0, "{rep:?}");
    for t in 0..grid.texel_count() {
        let z = grid.texel_center(t).z;
        if z < -0.4 {
            assert_eq!(r.source(t), None, "texel {t} at z {z} is lit");
        }
        if z > 0.3 {
            assert!(r.source(t).is_some(), "texel {t} at z {z} is dark");
        }
    }
    assert!(rep.dark_texels > grid.texel_count() / 3);
    let all = Resampling::nearest(
        &grid,
        &lights,
        &ResampleOptions { max_angle: Some(std::f64::consts::PI), ..ResampleOptions::default() },
    )
    .unwrap();
    assert_eq!(all.report().dark_texels, 0);
    // Rows expand with dark texels zero.
    let captured: Vec<f32> = (0..80).map(|v| v as f32 + 1.0).collect();
    let mut out = vec![-1.0; 2 * grid.texel_count()];
    r.apply(&captured, &mut out);
    for (t, v) in out[grid.texel_count()..].iter().enumerate() {
        assert_eq!(*v, r.source(t).map_or(0.0, |s| 41.0 + s as f32));
    }
}

#[test]
fn one_light_lights_everything_and_bad_lists_fail() {
    let grid = Grid::cubemap(2).unwrap();
    let r = Resampling::nearest(&grid, &[[0.0, 0.0, 1.0]], &ResampleOptions::default()).unwrap();
    assert_eq!(r.report().dark_texels, 0);
    assert!((0..24).all(|t| r.source(t) == Some(0)));
    assert!(Resampling::nearest(&grid, &[], &ResampleOptions::default()).is_err());
    assert!(Resampling::nearest(&grid, &[[0.0; 3]], &ResampleOptions::default()).is_err());
    assert!(
        Resampling::nearest(&grid, &[[f32::NAN, 0.0, 1.0]], &ResampleOptions::default()).is_err()
    );
    assert!(
        Resampling::nearest(
            &grid,
            &[[0.0, 0.0, 1.0]],
            &ResampleOptions { max_angle: Some(0.0), ..ResampleOptions::default() }
        )
        .is_err()
    );
}
