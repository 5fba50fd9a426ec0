//! Tests of the reconstructions between captured directions: RBF interpolates, the fits reproduce their span,
//! nearest is a 0/1 map, and bad input is a typed error.

use glam::DVec3;

use super::*;
use crate::grid::{Grid, SphereGrid};
use crate::resample::{ResampleOptions, Resampling};

/// `count` directions of a spherical Fibonacci lattice on the upper hemisphere (z in (0, 1]).
fn dome(count: usize) -> Vec<[f32; 3]> {
    crate::dome_directions(count)
}

fn options(reconstruct: Reconstruction) -> ResampleOptions {
    ResampleOptions { max_angle: Some(std::f64::consts::PI), reconstruct }
}

fn unit(d: [f32; 3]) -> DVec3 {
    DVec3::new(d[0] as f64, d[1] as f64, d[2] as f64).normalize()
}

#[test]
fn names_parse_back_and_bad_names_are_errors() {
    for mode in [
        Reconstruction::Nearest,
        Reconstruction::Rbf,
        Reconstruction::Ptm,
        Reconstruction::Hsh { order: 0 },
        Reconstruction::Hsh { order: Reconstruction::MAX_HSH_ORDER },
    ] {
        assert_eq!(Reconstruction::parse(&mode.name()).unwrap(), mode);
    }
    assert_eq!(Reconstruction::parse("HSH:2").unwrap(), Reconstruction::Hsh { order: 2 });
    for bad in ["hsh:9", "hsh:", "hsh:-1", "hsh:+1", "hsh", "cubic", ""] {
        assert!(matches!(Reconstruction::parse(bad), Err(Error::Argument { .. })), "{bad}");
    }
    let mut meta = iai_io::Metadata::new();
    assert_eq!(Reconstruction::from_metadata(&meta).unwrap(), Reconstruction::Nearest);
    meta.insert(Reconstruction::METADATA_KEY.into(), "rbf".into());
    assert_eq!(Reconstruction::from_metadata(&meta).unwrap(), Reconstruction::Rbf);
}

#[test]
fn rbf_interpolates_exactly_at_the_captures() {
    // Captures at texel centres of the upper hemisphere: the texel of capture j takes exactly capture j.
    let grid = Grid::isocube(4).unwrap();
    let texels: Vec<usize> =
        (0..grid.texel_count()).filter(|&t| grid.texel_center(t).z > 0.1).step_by(2).collect();
    let caps: Vec<[f32; 3]> =
        texels.iter().map(|&t| grid.texel_center(t).as_vec3().to_array()).collect();
    let r = Resampling::new(&grid, &caps, &options(Reconstruction::Rbf)).unwrap();
    assert_eq!(r.reconstruction(), Reconstruction::Rbf);
    for (j, &t) in texels.iter().enumerate() {
        for i in 0..caps.len() {
            let expected = if i == j { 1.0 } else { 0.0 };
            let w = r.weight(t, i);
            assert!((w - expected).abs() < 1e-6, "texel {t} capture {i}: {w}");
        }
    }
    // Between the captures it is smooth, not a copy of one of them.
    let between =
        (0..grid.texel_count()).find(|t| grid.texel_center(*t).z > 0.1 && !texels.contains(t));
    let t = between.unwrap();
    let nonzero = (0..caps.len()).filter(|&i| r.weight(t, i).abs() > 1e-3).count();
    assert!(nonzero > 1, "texel {t} takes {nonzero} captures");
}

#[test]
fn fits_reproduce_a_function_in_their_span() {
    let grid = Grid::isocube(4).unwrap();
    let caps = dome(49);
    for mode in
        [Reconstruction::Hsh { order: 2 }, Reconstruction::Hsh { order: 4 }, Reconstruction::Ptm]
    {
        let k = mode.functions().unwrap();
        let basis = FitBasis::new(mode).unwrap();
        let coeffs: Vec<f64> = (0..k).map(|i| ((i * 7 + 3) % 11) as f64 / 5.0 - 1.0).collect();
        let f = |d: DVec3| {
            let mut h = vec![0.0; k];
            basis.eval(d, &mut h);
            h.iter().zip(&coeffs).map(|(a, b)| a * b).sum::<f64>()
        };
        let values: Vec<f64> = caps.iter().map(|&d| f(unit(d))).collect();
        let r = Resampling::new(&grid, &caps, &options(mode)).unwrap();
        for t in 0..grid.texel_count() {
            let c = grid.texel_center(t);
            let got: f64 = values.iter().enumerate().map(|(j, v)| r.weight(t, j) * v).sum();
            let expected = if c.z >= 0.0 { f(c) } else { 0.0 };
            assert!((got - expected).abs() < 1e-8, "{mode} texel {t}: {got} vs {expected}");
        }
        assert_eq!(
            r.report().dark_texels,
            (0..grid.texel_count()).filter(|&t| grid.texel_center(t).z < 0.0).count()
        );
    }
}

#[test]
fn nearest_is_the_nearest_resampling_as_before() {
    let grid = Grid::cubemap(4).unwrap();
    let caps = dome(30);
    let a = Resampling::new(&grid, &caps, &ResampleOptions::default()).unwrap();
    let b = Resampling::nearest(&grid, &caps, &ResampleOptions::default()).unwrap();
    assert_eq!(a, b);
    assert!(a.metadata().iter().all(|(k, _)| k != Reconstruction::METADATA_KEY));
    for t in 0..grid.texel_count() {
        let row: Vec<f64> = (0..caps.len()).map(|j| a.weight(t, j)).collect();
        match a.source(t) {
            Some(j) => {
                assert!(row.iter().enumerate().all(|(i, &w)| w == f64::from(u8::from(i == j))))
            }
            None => assert!(row.iter().all(|&w| w == 0.0)),
        }
    }
}

#[test]
fn capture_weights_are_the_transposed_map() {
    let grid = Grid::isocube(4).unwrap();
    let caps = dome(20);
    for mode in [Reconstruction::Nearest, Reconstruction::Rbf, Reconstruction::Hsh { order: 2 }] {
        let r =
            Resampling::new(&grid, &caps, &ResampleOptions { max_angle: None, reconstruct: mode })
                .unwrap();
        let m = grid.texel_count();
        let texel_w: Vec<[f64; 3]> = (0..m).map(|t| [t as f64, 1.0, (t % 5) as f64]).collect();
        let p: Vec<f32> = (0..caps.len()).map(|j| (j as f32 * 0.37).sin() + 1.0).collect();
        let mut grid_values = vec![0.0f32; m];
        r.apply(&p, &mut grid_values);
        let v = r.capture_weights(&texel_w);
        for c in 0..3 {
            let lhs: f64 = p.iter().zip(&v).map(|(&p, v)| p as f64 * v[c]).sum();
            let rhs: f64 = grid_values.iter().zip(&texel_w).map(|(&g, w)| g as f64 * w[c]).sum();
            assert!(
                (lhs - rhs).abs() <= 1e-5 * rhs.abs().max(1.0),
                "{mode} channel {c}: {lhs} vs {rhs}"
            );
        }
    }
}

#[test]
fn bad_captures_are_typed_errors() {
    let grid = Grid::isocube(2).unwrap();
    let few = dome(10);
    let err = Resampling::new(&grid, &few, &options(Reconstruction::Hsh { order: 3 })).unwrap_err();
    assert!(matches!(&err, Error::Argument { detail } if detail.contains("too few")), "{err}");
    assert!(Resampling::new(&grid, &few[..5], &options(Reconstruction::Ptm)).is_err());
    // A capture below the horizon for a hemispherical fit.
    let mut low = dome(30);
    low.push([0.0, 0.6, -0.8]);
    let err = Resampling::new(&grid, &low, &options(Reconstruction::Hsh { order: 1 })).unwrap_err();
    assert!(err.to_string().contains("below the horizon"), "{err}");
    // Captures on one ring cannot determine the degree-2 harmonics' dependence on elevation.
    let ring: Vec<[f32; 3]> = (0..40)
        .map(|i| {
            let a = i as f32 * std::f32::consts::TAU / 40.0;
            [0.8 * a.cos(), 0.8 * a.sin(), 0.6]
        })
        .collect();
    let err =
        Resampling::new(&grid, &ring, &options(Reconstruction::Hsh { order: 2 })).unwrap_err();
    assert!(err.to_string().contains("singular"), "{err}");
    // A repeated capture makes the RBF system singular.
    let mut twice = dome(10);
    twice.push(twice[3]);
    let err = Resampling::new(&grid, &twice, &options(Reconstruction::Rbf)).unwrap_err();
    assert!(err.to_string().contains("singular"), "{err}");
    // Writing a resampled .iai is nearest only.
    assert!(Reconstruction::Rbf.functions().is_none());
}
