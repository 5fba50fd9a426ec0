//! Tests of environment sampling: exactness on constants, agreement between modes, the rotation convention.

use std::f64::consts::{PI, TAU};

use iai_io::{EnvLayout, EnvMap, Orientation};

use super::*;
use crate::grid::GridKind;

fn modes() -> [Sampling; 4] {
    [
        Sampling::Point,
        Sampling::Supersample { per_side: 3 },
        Sampling::Area,
        Sampling::Supersample { per_side: 1 },
    ]
}

fn smooth(d: [f64; 3]) -> [f32; 3] {
    let v = 1.0 + 0.5 * d[0] + 0.25 * d[1] * d[2] + 0.3 * d[2] * d[2];
    [v as f32, (2.0 * v) as f32, (0.5 + d[0] * d[0]) as f32]
}

#[test]
fn constant_environment_is_exact_in_every_mode() {
    for layout in [EnvLayout::LatLong, EnvLayout::VerticalCross, EnvLayout::HorizontalCross] {
        let (w, h) = match layout {
            EnvLayout::LatLong => (64, 32),
            EnvLayout::VerticalCross => (48, 64),
            _ => (64, 48),
        };
        let env =
            EnvMap::from_fn(layout, w, h, Orientation::IDENTITY, |_| [3.0, 0.5, 7.0]).unwrap();
        for kind in GridKind::EVERY {
            // N = 16 is finer than the 64×32 map: some texels hold no pixel centre and are point-sampled.
            for n in [2, 5, 16] {
                let grid = Grid::new(kind, n).unwrap();
                for mode in modes() {
                    let s = GridSampler::new(grid, &env, mode).unwrap();
                    assert_eq!(
                        s.is_exact_area(),
                        mode == Sampling::Area && layout == EnvLayout::LatLong
                    );
                    for l in s.sample(0.4).unwrap() {
                        assert!(
                            (l[0] - 3.0).abs() < 1e-12
                                && (l[1] - 0.5).abs() < 1e-12
                                && (l[2] - 7.0).abs() < 1e-12,
                            "{layout:?} {grid} {mode}: {l:?}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn area_agrees_with_fine_supersampling_on_a_smooth_map() {
    let env = EnvMap::from_fn(EnvLayout::LatLong, 512, 256, Orientation::IDENTITY, smooth).unwrap();
    // Grids of 256–768 texels: the map is reduced to about 8 pixels across a texel, so much larger texels
    // (the octahedral square at S = 8 has 64) see a coarser map, whose box integral is further from the
    // supersampled point values (1.1e-3 there).
    for (kind, n) in [
        (GridKind::Isocube, 8),
        (GridKind::Cubemap, 8),
        (GridKind::Octahedral, 16),
        (GridKind::Healpix, 8),
    ] {
        let grid = Grid::new(kind, n).unwrap();
        let area = GridSampler::new(grid, &env, Sampling::Area).unwrap();
        assert!(area.is_exact_area());
        let fine = GridSampler::new(grid, &env, Sampling::Supersample { per_side: 16 }).unwrap();
        for rot in [0.0, 0.37, -2.0] {
            let (a, f) = (area.sample(rot).unwrap(), fine.sample(rot).unwrap());
            for (t, (x, y)) in a.iter().zip(&f).enumerate() {
                for c in 0..3 {
                    assert!(
                        (x[c] - y[c]).abs() < 5e-4 * y[c].abs(),
                        "{grid} texel {t} c {c}: {} vs {}",
                        x[c],
                        y[c]
                    );
                }
            }
        }
    }
}

#[test]
fn area_sampling_keeps_a_small_sun_that_point_sampling_can_miss() {
    // A sun of 1° radius, far from texel centres; 2048×1024 pixels of 0.18°.
    let sun = glam::DVec3::new(0.3, 0.55, 0.78).normalize();
    let radius = 1f64.to_radians();
    let env = EnvMap::from_fn(EnvLayout::LatLong, 2048, 1024, Orientation::IDENTITY, |d| {
        let hit = glam::DVec3::from_array(d).angle_between(sun) < radius;
        [if hit { 1e6 } else { 0.0 }; 3]
    })
    .unwrap();
    // The power of the pixelised sun: each pixel of row y has solid angle (2π/w)(cos θ_y − cos θ_y+1).
    let (w, h) = (2048usize, 1024usize);
    let power: f64 = (0..h)
        .map(|y| {
            let row: f64 =
                env.pixels()[y * w * 3..(y + 1) * w * 3].iter().step_by(3).map(|&v| v as f64).sum();
            let (t0, t1) = (PI * y as f64 / h as f64, PI * (y + 1) as f64 / h as f64);
            row * TAU / w as f64 * (t0.cos() - t1.cos())
        })
        .sum();
    assert!((power / (1e6 * TAU * (1.0 - radius.cos())) - 1.0).abs() < 0.1);
    for kind in GridKind::EVERY {
        let grid = Grid::new(kind, 16).unwrap();
        let omega = grid.solid_angles();
        let energy = |s: Sampling| -> f64 {
            let l = GridSampler::new(grid, &env, s).unwrap().sample(0.0).unwrap();
            l.iter().zip(&omega).map(|(l, w)| l[0] * w).sum()
        };
        let area = energy(Sampling::Area);
        assert!((area / power - 1.0).abs() < 0.01, "{grid}: area keeps {area} of {power}");
        let point = energy(Sampling::Point);
        assert!(
            point < 0.5 * power || point > 2.0 * power,
            "{grid}: point sampling happened to be right"
        );
    }
}

#[test]
fn rotation_moves_features_east() {
    // A bright spot at φ = 0 on the equator; rotated by α = π/2 it must appear at φ = π/2 (+y).
    let env = EnvMap::from_fn(EnvLayout::LatLong, 256, 128, Orientation::IDENTITY, |d| {
        let hit = glam::DVec3::from_array(d).angle_between(glam::DVec3::X) < 0.2;
        [if hit { 100.0 } else { 1.0 }; 3]
    })
    .unwrap();
    for kind in GridKind::EVERY {
        let grid = Grid::new(kind, 8).unwrap();
        for mode in modes() {
            let s = GridSampler::new(grid, &env, mode).unwrap();
            let l = s.sample(PI / 2.0).unwrap();
            let brightest = (0..l.len()).max_by(|&a, &b| l[a][0].total_cmp(&l[b][0])).unwrap();
            let c = grid.texel_center(brightest);
            assert!(c.angle_between(glam::DVec3::Y) < 0.3, "{grid} {mode}: brightest at {c}");
        }
    }
}

#[test]
fn rotation_by_one_pixel_is_a_column_shift() {
    let (w, h) = (64u32, 32u32);
    let env = EnvMap::from_fn(EnvLayout::LatLong, w, h, Orientation::IDENTITY, |d| {
        let v = 1.0 + (3.0 * d[0]).sin() + d[1] * d[2] * 4.0 + d[2];
        [v as f32 + 6.0, 1.0, (d[0] * d[0]) as f32]
    })
    .unwrap();
    // World column x reads native column x + 1: the shifted picture, sampled unrotated.
    let px = env.pixels();
    let mut shifted = vec![0.0f32; px.len()];
    for y in 0..h as usize {
        for x in 0..w as usize {
            let from = (y * w as usize + (x + 1) % w as usize) * 3;
            shifted[(y * w as usize + x) * 3..][..3].copy_from_slice(&px[from..from + 3]);
        }
    }
    let env2 =
        EnvMap::from_pixels(EnvLayout::LatLong, w, h, shifted, Orientation::IDENTITY).unwrap();
    for kind in GridKind::EVERY {
        let grid = Grid::new(kind, 4).unwrap();
        let a =
            GridSampler::new(grid, &env, Sampling::Area).unwrap().sample(TAU / w as f64).unwrap();
        let b = GridSampler::new(grid, &env2, Sampling::Area).unwrap().sample(0.0).unwrap();
        for (x, y) in a.iter().zip(&b) {
            for c in 0..3 {
                assert!((x[c] - y[c]).abs() < 1e-12 * y[c].abs().max(1.0), "{x:?} vs {y:?}");
            }
        }
    }
}

#[test]
fn map_orientation_about_z_composes_with_rotation() {
    let beta = 0.9;
    let a = EnvMap::from_fn(EnvLayout::LatLong, 128, 64, Orientation::IDENTITY, smooth).unwrap();
    let b = EnvMap::from_pixels(
        EnvLayout::LatLong,
        128,
        64,
        a.pixels().to_vec(),
        Orientation::rotation_z(beta),
    )
    .unwrap();
    let grid = Grid::cubemap(4).unwrap();
    for mode in modes() {
        let sa = GridSampler::new(grid, &a, mode).unwrap().sample(0.3 + beta).unwrap();
        let sb = GridSampler::new(grid, &b, mode).unwrap().sample(0.3).unwrap();
        for (x, y) in sa.iter().zip(&sb) {
            for c in 0..3 {
                assert!((x[c] - y[c]).abs() < 1e-6 * y[c].abs().max(1.0), "{mode}: {x:?} vs {y:?}");
            }
        }
    }
}

#[test]
fn area_and_point_agree_with_env_lookups_under_rotation() {
    let env = EnvMap::from_fn(EnvLayout::LatLong, 256, 128, Orientation::IDENTITY, smooth).unwrap();
    let grid = Grid::isocube(4).unwrap();
    let alpha = 1.3;
    let point = GridSampler::new(grid, &env, Sampling::Point).unwrap().sample(alpha).unwrap();
    for (t, l) in point.iter().enumerate() {
        let c = grid.texel_center(t);
        let (s, co) = (-alpha).sin_cos();
        let want = env.radiance([co * c.x - s * c.y, s * c.x + co * c.y, c.z]);
        for ch in 0..3 {
            // The fast path shifts precomputed map coordinates instead of rotating the direction.
            assert!(
                (l[ch] - want[ch] as f64).abs() <= 1e-6 * l[ch].abs().max(1.0),
                "{l:?} vs {want:?}"
            );
        }
    }
}

#[test]
fn analytic_lighting_and_errors() {
    let grid = Grid::isocube(4).unwrap();
    let mut out = vec![[0.0; 3]; grid.texel_count()];
    sample_fn(&grid, Sampling::Area, |d| [d.z, 1.0, 2.0], &mut out).unwrap();
    // The mean of z over a texel; north-cap texels average z > 2/3.
    assert!(out[4 * 16..5 * 16].iter().all(|l| l[0] > 2.0 / 3.0 && (l[1] - 1.0).abs() < 1e-14));
    let err = sample_fn(
        &grid,
        Sampling::Point,
        |d| [if d.z > 0.9 { f64::NAN } else { 0.0 }; 3],
        &mut out,
    );
    assert!(matches!(err, Err(Error::NonFinite { .. })), "{err:?}");
    assert!(sample_fn(&grid, Sampling::Point, |_| [0.0; 3], &mut out[1..]).is_err());
    assert!(
        sample_fn(&grid, Sampling::Supersample { per_side: 0 }, |_| [0.0; 3], &mut out).is_err()
    );
    let env =
        EnvMap::from_fn(EnvLayout::LatLong, 8, 4, Orientation::IDENTITY, |_| [1.0; 3]).unwrap();
    let s = GridSampler::new(grid, &env, Sampling::Area).unwrap();
    assert!(s.sample_into(f64::NAN, &mut out).is_err());
}

#[test]
fn sampling_names_parse() {
    for s in [Sampling::Point, Sampling::Area, Sampling::Supersample { per_side: 4 }] {
        assert_eq!(s.to_string().parse::<Sampling>().unwrap(), s);
    }
    assert!("supersample:0".parse::<Sampling>().is_err());
    assert!("bilinear".parse::<Sampling>().is_err());
    assert_eq!(Sampling::default(), Sampling::Area);
}

#[test]
fn area_regions_match_texel_solid_angles() {
    let env =
        EnvMap::from_fn(EnvLayout::LatLong, 1024, 512, Orientation::IDENTITY, smooth).unwrap();
    for kind in GridKind::EVERY {
        for n in [4, 8, 32] {
            let grid = Grid::new(kind, n).unwrap();
            let sampler = GridSampler::new(grid, &env, Sampling::Area).unwrap();
            let Method::LatLong(table, _) = &sampler.method else { panic!("not exact") };
            let omega = grid.solid_angles();
            let errors: Vec<f64> = (0..grid.texel_count())
                .map(|t| (1.0 / table.inv_area[t] / omega[t] - 1.0).abs())
                .collect();
            let worst = errors.iter().copied().fold(0.0, f64::max);
            let mean = errors.iter().sum::<f64>() / errors.len() as f64;
            // Measured (1024×512, N = 4, 8, 32): isocube mean 5e-7–1.6e-5, worst 2.9e-5–1.0e-4 (its boundaries
            // are circles of latitude, meridians and steep curves); cube map (4 sub-bands per row) mean
            // 4.3e-4–5.7e-4, worst 1.4e-3–5.4e-3 (shallow great circles, placed within ⅛ pixel); octahedral
            // square mean 2.8e-5–8.9e-5, worst 8.6e-5–1.8e-4; HEALPix mean 5.1e-5–2.6e-4, worst 1.1e-4–9.5e-4.
            let (worst_bound, mean_bound) = match kind {
                GridKind::Isocube => (5e-4, 5e-5),
                GridKind::Cubemap => (1e-2, 1e-3),
                GridKind::Octahedral => (1e-3, 3e-4),
                GridKind::Healpix => (3e-3, 1e-3),
            };
            assert!(
                worst < worst_bound && mean < mean_bound,
                "{grid}: region/texel area − 1: worst {worst:e}, mean {mean:e}"
            );
            assert!(table.point_texels.is_empty());
            // Its tables hold all it needs of the map: the map is not kept.
            assert!(sampler.env().is_none(), "{grid}");
        }
    }
}

#[test]
fn area_sampling_does_not_depend_on_the_thread_count() {
    let env = EnvMap::from_fn(EnvLayout::LatLong, 256, 128, Orientation::IDENTITY, smooth).unwrap();
    for kind in GridKind::EVERY {
        let s = GridSampler::new(Grid::new(kind, 8).unwrap(), &env, Sampling::Area).unwrap();
        let runs: Vec<Vec<[f64; 3]>> = [1, 2, 3]
            .iter()
            .map(|&n| {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
                pool.install(|| s.sample(0.77).unwrap())
            })
            .collect();
        assert!(runs.iter().all(|r| r == &runs[0]), "{kind}");
    }
}

/// The power of a lat-long map as a box function: Σ over pixels of value × solid angle, per channel.
fn map_power(env: &EnvMap) -> [f64; 3] {
    let (w, h) = (env.width() as usize, env.height() as usize);
    let mut power = [0.0; 3];
    for y in 0..h {
        let (t0, t1) = (PI * y as f64 / h as f64, PI * (y + 1) as f64 / h as f64);
        let omega = TAU / w as f64 * (t0.cos() - t1.cos());
        for x in 0..w {
            for (c, p) in power.iter_mut().enumerate() {
                *p += f64::from(env.pixels()[(y * w + x) * 3 + c]) * omega;
            }
        }
    }
    power
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 24, ..Default::default() })]

    /// For any map, grid and rotation: area sampling keeps the map's power (Σᵢ Lᵢ Ω̃ᵢ, Ω̃ᵢ the region's solid
    /// angle) to rounding (the f32 rounding of a reduced map's pixels: ≤ 2⁻²⁴ relative), and a non-negative map
    /// gives non-negative texels.
    #[test]
    fn area_sampling_keeps_power_and_sign(
        seed in 0u64..1 << 32,
        rotation in -10.0f64..10.0,
        n in 1u32..12,
        cube in proptest::bool::ANY,
        half in 4u32..100,
    ) {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let (w, h) = (2 * half, half);
        let pixels: Vec<f32> = (0..w * h * 3)
            .map(|_| if rng.random_range(0.0..1.0) < 0.01 { 1e5 } else { rng.random_range(0.0f32..2.0) })
            .collect();
        let env = EnvMap::from_pixels(EnvLayout::LatLong, w, h, pixels, Orientation::IDENTITY).unwrap();
        let grid = Grid::new(if cube { GridKind::Cubemap } else { GridKind::Isocube }, n).unwrap();
        let sampler = GridSampler::new(grid, &env, Sampling::Area).unwrap();
        let Method::LatLong(table, _) = &sampler.method else { panic!("not exact") };
        let radiance = sampler.sample(rotation).unwrap();
        let mut power = [0.0f64; 3];
        for (t, l) in radiance.iter().enumerate() {
            proptest::prop_assert!(l.iter().all(|&v| v >= 0.0), "texel {t}: {l:?}");
            if table.inv_area[t] > 0.0 {
                for c in 0..3 {
                    power[c] += l[c] / table.inv_area[t];
                }
            }
        }
        proptest::prop_assume!(table.point_texels.is_empty());
        let expected = map_power(&env);
        for c in 0..3 {
            proptest::prop_assert!(
                (power[c] - expected[c]).abs() <= 1e-7 * expected[c],
                "channel {c}: {} vs {}", power[c], expected[c]
            );
        }
    }
}

#[test]
fn isocube_equatorial_texels_cost_one_lookup_per_frame() {
    // Its equatorial boundaries are meridians and circles of latitude, so the bands of a texel row merge.
    let env =
        EnvMap::from_fn(EnvLayout::LatLong, 1024, 512, Orientation::IDENTITY, smooth).unwrap();
    for n in [8, 32] {
        let sampler = GridSampler::new(Grid::isocube(n).unwrap(), &env, Sampling::Area).unwrap();
        let Method::LatLong(table, _) = &sampler.method else { panic!("not exact") };
        let runs = table.runs_per_texel();
        let equator = 4 * (n * n) as usize;
        assert!(runs[..equator].iter().all(|&r| r == 1), "N = {n}: {:?}", &runs[..8]);
        // A cap texel: one run per band through it (about its height in pixel rows, 8 at 32·N columns).
        let cap_mean = runs[equator..].iter().sum::<u32>() as f64 / (2 * n * n) as f64;
        assert!(cap_mean < 16.0, "N = {n}: {cap_mean} runs per cap texel");
    }
}

#[test]
fn a_map_much_coarser_than_the_grid_keeps_its_power() {
    // 16×8 pixels against N = 128: a pixel spans about 32 texel edges along a row, beyond the stack buffer of
    // crossings.
    let env = EnvMap::from_fn(EnvLayout::LatLong, 16, 8, Orientation::IDENTITY, smooth).unwrap();
    for kind in GridKind::EVERY {
        let grid = Grid::new(kind, 128).unwrap();
        let sampler = GridSampler::new(grid, &env, Sampling::Area).unwrap();
        let Method::LatLong(table, _) = &sampler.method else { panic!("not exact") };
        // Texels without a pixel are point-sampled from the map, which the sampler then keeps.
        assert_eq!(sampler.env().is_some(), !table.point_texels.is_empty(), "{kind}");
        let radiance = sampler.sample(0.3).unwrap();
        let mut power = [0.0f64; 3];
        for (l, &inv) in radiance.iter().zip(&table.inv_area) {
            assert!(l.iter().all(|&v| v > 0.0), "{l:?}");
            if inv > 0.0 {
                power.iter_mut().zip(l).for_each(|(p, v)| *p += v / inv);
            }
        }
        let expected = map_power(&env);
        for c in 0..3 {
            assert!(
                (power[c] / expected[c] - 1.0).abs() < 1e-12,
                "{kind} channel {c}: {power:?} vs {expected:?}"
            );
        }
    }
}

#[test]
fn frames_do_not_depend_on_earlier_frames_or_concurrent_ones() {
    // The area sampler keeps its second accumulator between frames and lends it to one thread at a time:
    // a frame must be the same whatever ran before it, and frames sampled concurrently from one sampler the
    // same as one by one.
    let env = EnvMap::from_fn(EnvLayout::LatLong, 128, 64, Orientation::IDENTITY, smooth).unwrap();
    for kind in GridKind::EVERY {
        let sampler = GridSampler::new(Grid::new(kind, 8).unwrap(), &env, Sampling::Area).unwrap();
        assert!(sampler.is_exact_area(), "{kind}");
        let rotations = [0.3, 1.7, -2.2, 0.3, 5.0, 1.7];
        let one_by_one: Vec<Vec<[f64; 3]>> =
            rotations.iter().map(|&r| sampler.sample(r).unwrap()).collect();
        assert_eq!(one_by_one[0], one_by_one[3], "{kind}: the same rotation after other frames");
        assert_eq!(one_by_one[1], one_by_one[5], "{kind}");
        let copy = sampler.clone();
        let together: Vec<Vec<[f64; 3]>> = std::thread::scope(|s| {
            let handles: Vec<_> = rotations
                .iter()
                .map(|&r| {
                    let sampler = &sampler;
                    s.spawn(move || {
                        let mut last = Vec::new();
                        for _ in 0..4 {
                            last = sampler.sample(r).unwrap();
                        }
                        last
                    })
                })
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect()
        });
        assert_eq!(together, one_by_one, "{kind}: concurrent frames");
        assert_eq!(copy.sample(5.0).unwrap(), one_by_one[4], "{kind}: a clone");
    }
}
