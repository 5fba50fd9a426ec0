//! Tests of the bright-source pieces: which texels are bright, the energy centroid, the bilinear texels.

use glam::DVec3;
use relight::{Grid, SphereGrid};

use super::*;
use crate::paper::samples::Sample;

#[test]
fn bright_texels_hold_the_stated_share() {
    let mut w = vec![[0.001; 3]; 1000];
    w[17] = [5.0, 5.0, 5.0];
    w[400] = [0.02, 0.02, 0.02];
    let total: f64 = w.iter().map(|&c| luminance(c)).sum();
    assert!(luminance(w[400]) < BRIGHT_SHARE * total);
    assert_eq!(bright_texels(&w), vec![17]);
    assert!(bright_texels(&[[0.0; 3]; 10]).is_empty(), "a black frame has none");
    // A uniform sky of fewer than 1/BRIGHT_SHARE texels is all bright; of more, none.
    assert_eq!(bright_texels(&[[1.0; 3]; 50]).len(), 50);
    assert!(bright_texels(&[[1.0; 3]; 500]).is_empty());
}

#[test]
fn the_centroid_follows_the_light_inside_its_texel() {
    for grid in [Grid::isocube(8).unwrap(), Grid::cubemap(8).unwrap()] {
        for index in [0, 37, 100, 255, 383] {
            // A uniform texel: the centroid (of its solid-angle mass) is inside it, near the image of its uv
            // centre (within a fifth of the texel's size: the mass centre and the uv centre differ on curved
            // texels).
            let size = (4.0 * std::f64::consts::PI / grid.texel_count() as f64).sqrt();
            let uniform = energy_centroid(&grid, index, &|_| [1.0; 3]);
            assert_eq!(grid.texel_index(uniform), index);
            let off = uniform.angle_between(grid.texel_center(index));
            assert!(off < 0.2 * size, "{grid:?} {index}: {off} of {size}");
            // A point-like light at a corner-side of the texel pulls the centroid towards it.
            let target = {
                let n = grid.n() as f64;
                let (face, col, row) = (index / 64, index % 8, (index / 8) % 8);
                grid.dir(
                    face as u8,
                    glam::DVec2::new((col as f64 + 0.8) / n, (row as f64 + 0.3) / n),
                )
            };
            let spot = energy_centroid(&grid, index, &|d: DVec3| {
                if d.angle_between(target) < 0.04 { [100.0; 3] } else { [0.0; 3] }
            });
            assert!(spot.angle_between(target) < 0.03, "{grid:?} {index}: {spot} vs {target}");
            assert_eq!(grid.texel_index(spot), index);
        }
        // A black texel falls back to its centre.
        assert_eq!(energy_centroid(&grid, 5, &|_| [0.0; 3]), grid.texel_center(5));
    }
}

#[test]
fn bilinear_texels_interpolate_between_centres() {
    for grid in [Grid::isocube(8).unwrap(), Grid::cubemap(8).unwrap()] {
        for index in 0..grid.texel_count() {
            // At a texel centre the weight is all on that texel.
            let at = bilinear_texels(&grid, grid.texel_center(index));
            let sum: f64 = at.iter().map(|t| t.1).sum();
            assert!((sum - 1.0).abs() < 1e-12);
            let own: f64 = at.iter().filter(|t| t.0 == index).map(|t| t.1).sum();
            assert!((own - 1.0).abs() < 1e-9, "{grid:?} texel {index}: {at:?}");
        }
        // Halfway between two centres of one face: half each.
        let n = grid.n() as f64;
        let mid = grid.dir(0, glam::DVec2::new(3.0 / n, 2.5 / n));
        let w = bilinear_texels(&grid, mid);
        let a = grid.texel_index(grid.dir(0, glam::DVec2::new(2.5 / n, 2.5 / n)));
        let b = grid.texel_index(grid.dir(0, glam::DVec2::new(3.5 / n, 2.5 / n)));
        for (t, expected) in [(a, 0.5), (b, 0.5)] {
            let got: f64 = w.iter().filter(|x| x.0 == t).map(|x| x.1).sum();
            assert!((got - expected).abs() < 1e-9, "{grid:?}: {w:?}");
        }
    }
}

/// Results where, in every setting at the main N, both grids have floor `floor`, bright floor `floor_bright`,
/// plain error 2·`plain`, bright error `bright` and matched plain error `plain` (every frame alike).
fn results(cfg: &PaperConfig, floor: f64, floor_bright: f64, plain: f64, bright: f64) -> Results {
    let m = cfg.coefficient_count();
    let count = main_count(cfg, m);
    let mut samples = Vec::new();
    for scene in SCENES {
        for seq in SEQUENCES {
            for method in [Method::IsoSw, Method::Csw] {
                let key = |choice, metric| Key::new(scene, seq, method, cfg.n, choice, metric);
                for frame in 0..3 {
                    for (k, count, value) in [
                        (key(Choice::All, Metric::Image), m, floor),
                        (key(Choice::All, Metric::ImageBright), m, floor_bright),
                        (key(Choice::All, Metric::BrightTexels), 0, 3.0),
                        (key(AREA, Metric::Image), count, 2.0 * plain),
                        (key(AREA, Metric::ImageBright), count, bright),
                        (key(AREA, Metric::ImageBrightPlain), count, plain),
                    ] {
                        samples.push(Sample { key: k, count, frame, value });
                    }
                }
            }
        }
    }
    Results { samples, timings: Vec::new() }
}

#[test]
fn the_bright_sentence_follows_the_data() {
    let cfg = PaperConfig::new(capture::Scale::Smoke, &crate::repo_root());
    let settings = SCENES.len() * SEQUENCES.len();
    let rows = 2 * settings;
    let good = bright_sentence(&cfg, &results(&cfg, 1e-3, 2e-4, 1e-3, 1e-4));
    assert!(good.contains(&format!("lowers the brute-force floor in {rows} of {rows}")), "{good}");
    assert!(good.contains("(floor over the new floor: 5.0–5.0×)"), "{good}");
    assert!(
        good.contains(&format!("in {rows} of {rows} (their error over its: 10–10×)")),
        "{good}"
    );
    assert!(good.contains(&format!("in {settings} of {settings} settings")), "{good}");
    let bad = bright_sentence(&cfg, &results(&cfg, 1e-3, 2e-3, 1e-3, 1.5e-3));
    assert!(bad.contains(&format!("lowers the brute-force floor in 0 of {rows}")), "{bad}");
    assert!(bad.contains(&format!("in 0 of {rows} (their error over its: 0.67–0.67×)")), "{bad}");
    assert!(bad.contains(&format!("in 0 of {settings} settings")), "{bad}");
    assert!(bad.contains("the smaller of the two factors is 0.67–0.67×"), "{bad}");
    // Better, but short of 2×.
    let short = bright_sentence(&cfg, &results(&cfg, 1e-3, 8e-4, 1e-3, 6e-4));
    assert!(
        short.contains(&format!("in {rows} of {rows} (their error over its: 1.7–1.7×)")),
        "{short}"
    );
    assert!(short.contains("the smaller of the two factors is 1.7–1.7×"), "{short}");
    assert!(bright_sentence(&cfg, &Results::default()).contains("not run"));
    let table = bright_table(&cfg, &results(&cfg, 1e-3, 2e-4, 1e-3, 1e-4)).to_string();
    assert!(table.contains("| isocube") && table.contains("| cube map"), "{table}");
}

/// The centroid reads the map in the projector's orientation: each bright texel's supersampled energy (the
/// map read through the sequence's orientation) matches its area-sampled weight from the projector.
#[test]
fn the_centroid_sees_the_projectors_lighting() {
    use relight::{LightingBasis, Projector, Sampling, Weighting};
    let map = capture::read_map(&crate::repo_root().join("data/env/studio.exr")).unwrap();
    let seq = capture::Sequence {
        name: "grace".into(),
        env: capture::EnvSpec::Shipped { name: "studio".into() },
        frames: 120,
        step_deg: 3.0,
    };
    let grid = Grid::isocube(32).unwrap();
    let basis = LightingBasis::Haar { grid, weighting: Weighting::Lighting };
    let projector = Projector::new(&basis, &map, Sampling::Area).unwrap();
    let mut lighting = projector.new_lighting();
    for t in [0, 17, 50] {
        projector.project_into(seq.angle_rad(t), &mut lighting).unwrap();
        let omega = grid.solid_angles();
        let weights: Vec<[f64; 3]> = lighting
            .radiance()
            .iter()
            .zip(&omega)
            .map(|(l, &w)| [l[0] * w, l[1] * w, l[2] * w])
            .collect();
        let bright = bright_texels(&weights);
        assert!(!bright.is_empty());
        let orientation = seq.orientation(t);
        for &i in &bright {
            let n = grid.n() as usize;
            let (face, col, row) = (i / (n * n), i % n, (i / n) % n);
            let s = 16;
            let mut sum = 0.0;
            for a in 0..s {
                for b in 0..s {
                    let uv = glam::DVec2::new(
                        (col as f64 + (a as f64 + 0.5) / s as f64) / n as f64,
                        (row as f64 + (b as f64 + 0.5) / s as f64) / n as f64,
                    );
                    let l = map.radiance(orientation.to_map(grid.dir(face as u8, uv).to_array()));
                    sum += luminance([f64::from(l[0]), f64::from(l[1]), f64::from(l[2])]);
                }
            }
            let supersampled = sum / (s * s) as f64 * omega[i];
            let area = luminance(weights[i]);
            assert!(
                (supersampled / area - 1.0).abs() < 0.25,
                "frame {t} texel {i}: supersampled {supersampled:e} vs area-sampled {area:e}"
            );
        }
    }
}
