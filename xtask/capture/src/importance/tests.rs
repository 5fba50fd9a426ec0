//! Tests of the importance-sampled controls: the allocation rule, exact solid angles, the weighting of the
//! accumulator, and convergence towards a much denser uniform control.

use glam::Vec3;
use rand::RngExt;
use relight::NoProgress;

use super::*;
use crate::directions::fibonacci_sphere;
use crate::env::{EnvSpec, cell_radiance};
use crate::test_support::{data_dir, rng, teapot};
use crate::transport::{Capture, VisibilityMethod};

const FOUR_PI: f64 = 4.0 * std::f64::consts::PI;

/// A base radiance table of `dense` with one frame: `bright` cells (by index) at `level`, the rest at 1.
fn samples_with(dense: &[Vec3], bright: &[(usize, f32)]) -> EnvSamples {
    EnvSamples::from_fn(dense, 1, |d, _| {
        let k = dense.iter().position(|&x| x == d).unwrap();
        let level = bright.iter().find(|b| b.0 == k).map_or(1.0, |b| b.1);
        if d.z > 0.0 { Vec3::splat(level) } else { Vec3::ZERO }
    })
    .unwrap()
}

#[test]
fn a_constant_sky_refines_nothing_and_keeps_the_uniform_bits() {
    let dense = fibonacci_sphere(600);
    let base = samples_with(&dense, &[]);
    let splits = split_counts(&dense, &base, &Importance::DEFAULT);
    assert!(splits.iter().all(|&s| s == 1), "a constant sky has no bright cell");
    let env = EnvSpec::Constant { rgb: [1.0; 3] };
    let map = env.load(&data_dir()).unwrap().map;
    let still = Sequence::still(env);
    let (dirs, samples) = control_samples(
        &dense,
        &base,
        Some(&Importance::DEFAULT),
        &[(&map, &still)],
        8,
        &mut NoProgress,
    )
    .unwrap();
    assert_eq!(dirs, ControlDirections::uniform(&dense));
    assert_eq!(samples, base);
    let capture = Capture::new(&teapot(4), 10, 10).unwrap();
    let (a, _) = capture.render_controls(&dirs, &samples, &mut NoProgress).unwrap();
    let (b, _) = capture
        .render_controls(&ControlDirections::uniform(&dense), &base, &mut NoProgress)
        .unwrap();
    assert_eq!(a, b, "bit for bit");
}

#[test]
fn splits_follow_the_shares_within_the_budget_and_the_cap() {
    let dense = fibonacci_sphere(2000);
    let lit: Vec<usize> = (0..dense.len()).filter(|&d| dense[d].z > 0.0).collect();
    let mut r = rng(31);
    let mut bright: Vec<(usize, f32)> = Vec::new();
    for _ in 0..40 {
        let d = lit[r.random_range(0..lit.len())];
        if !bright.iter().any(|b| b.0 == d) {
            bright.push((d, r.random_range(2.0f32..400.0)));
        }
    }
    let base = samples_with(&dense, &bright);
    for importance in [
        Importance::DEFAULT,
        Importance { budget: 0.1, threshold: 2.0, max_split: 8 },
        Importance { budget: 3.0, threshold: 50.0, max_split: 200 },
    ] {
        let splits = split_counts(&dense, &base, &importance);
        let extra: usize = splits.iter().map(|s| s - 1).sum();
        assert!(extra as f64 <= importance.budget * lit.len() as f64, "{importance:?}: {extra}");
        assert!(extra > 0, "{importance:?}: something is refined");
        assert!(splits.iter().all(|&s| s <= importance.max_split));
        let energy: f64 = lit.iter().map(|&d| f64::from(base.get(d, 0).x)).sum();
        for (d, &s) in splits.iter().enumerate() {
            let share = f64::from(base.get(d, 0).x) / energy;
            if share < importance.threshold / lit.len() as f64 {
                assert_eq!(s, 1, "{importance:?}: cell {d} is below the threshold");
            }
        }
        // Brighter cells get at least as many sub-directions.
        let mut by_level: Vec<(f32, usize)> = bright.iter().map(|&(d, l)| (l, splits[d])).collect();
        by_level.sort_by(|a, b| a.0.total_cmp(&b.0));
        assert!(by_level.windows(2).all(|w| w[0].1 <= w[1].1), "{importance:?}: {by_level:?}");
    }
    let none = Importance { budget: 0.0, ..Importance::DEFAULT };
    assert!(split_counts(&dense, &base, &none).iter().all(|&s| s == 1));
}

#[test]
fn refined_cells_keep_their_solid_angle_and_stay_in_their_cap() {
    let dense = fibonacci_sphere(1000);
    let mut r = rng(32);
    let splits: Vec<usize> = (0..dense.len()).map(|_| r.random_range(1..12)).collect();
    let dirs = refine(&dense, &splits);
    assert_eq!(dirs.len(), splits.iter().sum::<usize>());
    assert_eq!(dirs.refined(), splits.iter().filter(|&&s| s > 1).count());
    let total: f64 = dirs.cells().iter().map(|c| c.solid_angle).sum();
    assert!((total / FOUR_PI - 1.0).abs() < 1e-12, "weights sum to 4π: {total}");
    let omega = FOUR_PI / dense.len() as f64;
    let cos_alpha = 1.0 - omega / std::f64::consts::TAU;
    let mut seeds: Vec<u64> = dirs.cells().iter().map(|c| c.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    assert_eq!(seeds.len(), dirs.len(), "every cell has its own pattern");
    let mut k = 0;
    for (d, &s) in splits.iter().enumerate() {
        let cells = &dirs.cells()[k..k + s];
        k += s;
        for c in cells {
            assert!((c.dir.length() - 1.0).abs() < 1e-6);
            assert!(f64::from(c.dir.dot(dense[d])) >= cos_alpha - 1e-6, "cell {d}: inside its cap");
            assert!((c.solid_angle * s as f64 / omega - 1.0).abs() < 1e-12);
        }
        if s == 1 {
            assert_eq!(cells[0].dir, dense[d], "an unrefined cell keeps its direction");
        }
    }
}

/// The accumulator applies each direction's own solid angle: an importance-sampled control equals the direct
/// f64 sum Σ_c P(ω_c) L_c Ω_c over its cells.
#[test]
fn the_accumulator_weights_each_cell_by_its_solid_angle() {
    let capture = Capture::new(&teapot(4), 12, 12).unwrap();
    let dense = fibonacci_sphere(400);
    let mut r = rng(33);
    let splits: Vec<usize> = (0..dense.len()).map(|_| r.random_range(1..6)).collect();
    let dirs = refine(&dense, &splits);
    let dv = dirs.directions();
    let env =
        EnvSamples::from_fn(&dv, 2, |_, _| Vec3::new(r.random(), r.random(), r.random()) * 3.0)
            .unwrap();
    let (frames, _) = capture.render_controls(&dirs, &env, &mut NoProgress).unwrap();
    let n = capture.image_len();
    let mut direct = vec![0.0f64; 2 * n];
    for (k, c) in dirs.cells().iter().enumerate() {
        if c.dir.z <= 0.0 {
            continue;
        }
        let p = capture.transport(c.dir, VisibilityMethod::PerDirection);
        for t in 0..2 {
            let l = env.get(k, t);
            for (i, &pi) in p.iter().enumerate() {
                direct[t * n + i] += f64::from(pi) * f64::from(l[i % 3]) * c.solid_angle;
            }
        }
    }
    let scale = direct.iter().fold(0.0f64, |m, &x| m.max(x));
    assert!(scale > 0.0);
    for t in 0..2 {
        for (i, &x) in frames.frame(t).iter().enumerate() {
            assert!((f64::from(x) - direct[t * n + i]).abs() < 1e-5 * scale, "frame {t} value {i}");
        }
    }
}

/// Relative squared error Σ (a − b)² / Σ b² (eq. 16's form).
fn relative_squared(a: &[f32], b: &[f32]) -> f64 {
    let num: f64 = a.iter().zip(b).map(|(&x, &y)| (f64::from(x) - f64::from(y)).powi(2)).sum();
    let den: f64 = b.iter().map(|&y| f64::from(y).powi(2)).sum();
    num / den
}

/// The convergence law the report relies on, with a stated bound: under a compact bright disc (10° across,
/// 2,500× the sky), the importance-sampled control over D = 2,048 lattice directions (at most 2× their cost)
/// is at least 4× closer (eq. 16) to a uniform control 16× denser than the uniform D control is, and within
/// 1e-4 of it.
#[test]
fn importance_sampling_converges_towards_a_much_denser_uniform_control() {
    let capture = Capture::new(&teapot(4), 16, 16).unwrap();
    let env = EnvSpec::LatitudeDisc { latitude_deg: 35.0 };
    let map = env.load(&data_dir()).unwrap().map;
    let still = Sequence::still(env);
    let lightings = [(&map, &still)];
    let control = |d: usize, importance: Option<&Importance>| {
        let dense = fibonacci_sphere(d);
        let base = cell_radiance(&dense, &lightings, 32, &mut NoProgress).unwrap();
        let (dirs, samples) =
            control_samples(&dense, &base, importance, &lightings, 32, &mut NoProgress).unwrap();
        let lit_base = dense.iter().filter(|v| v.z > 0.0).count();
        let lit = dirs.directions().iter().filter(|v| v.z > 0.0).count();
        let (frames, _) = capture.render_controls(&dirs, &samples, &mut NoProgress).unwrap();
        (frames.frame(0).to_vec(), lit as f64 / lit_base as f64)
    };
    let (reference, _) = control(16 * 2048, None);
    let (uniform, _) = control(2048, None);
    let (importance, cost) = control(2048, Some(&Importance::DEFAULT));
    let e_uniform = relative_squared(&uniform, &reference);
    let e_importance = relative_squared(&importance, &reference);
    eprintln!(
        "uniform {e_uniform:.3e}, importance {e_importance:.3e} at {cost:.2}× the directions"
    );
    assert!(cost <= 2.0 + 1e-9, "cost {cost}");
    assert!(e_importance <= 0.25 * e_uniform, "{e_importance} vs {e_uniform}");
    assert!(e_importance <= 1e-4, "{e_importance}");
}
