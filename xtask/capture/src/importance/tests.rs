//! Tests of the importance-sampled controls: exact weights, the constant sky, the refinement rule, and
//! convergence towards a much denser uniform control.

use relight::NoProgress;

use super::*;
use crate::directions::fibonacci_sphere;
use crate::env::{EnvSpec, cell_radiance};
use crate::test_support::{data_dir, teapot};
use crate::transport::Capture;

const FOUR_PI: f64 = 4.0 * std::f64::consts::PI;

#[test]
fn leaves_partition_the_sphere_with_exact_weights() {
    let map = EnvSpec::LatitudeDisc { latitude_deg: 35.0 }.load(&data_dir()).unwrap().map;
    let seq = Sequence {
        name: "turn".into(),
        env: EnvSpec::LatitudeDisc { latitude_deg: 35.0 },
        frames: 3,
        step_deg: 40.0,
    };
    let (dirs, samples) =
        control_samples(600, Some(&Importance::DEFAULT), &[(&map, &seq)], 4, &mut NoProgress)
            .unwrap();
    assert!(dirs.refined() > 0, "the disc refines something");
    assert_eq!(samples.frames(), 3);
    let total: f64 = (0..dirs.len()).map(|d| dirs.solid_angle(d)).sum();
    assert!((total / FOUR_PI - 1.0).abs() < 1e-12, "weights sum to 4π: {total}");
    assert!(dirs.directions().iter().all(|d| (d.length() - 1.0).abs() < 1e-6));
}

#[test]
fn the_rotation_is_a_rotation() {
    let r = partition_rotation();
    assert!((r.determinant() - 1.0).abs() < 1e-12);
    assert!((r * r.transpose() - DMat3::IDENTITY).abs().to_cols_array().iter().all(|&x| x < 1e-12));
}

/// A constant sky splits nothing: the importance-sampled control is the unrefined base partition's, bit for bit.
#[test]
fn a_constant_sky_gives_the_base_partition() {
    let env = EnvSpec::Constant { rgb: [1.0, 0.5, 0.25] };
    let map = env.load(&data_dir()).unwrap().map;
    let still = Sequence::still(env);
    let l = [(&map, &still)];
    let (a, sa) = control_samples(600, Some(&Importance::DEFAULT), &l, 4, &mut NoProgress).unwrap();
    let (b, sb) = control_samples(600, None, &l, 4, &mut NoProgress).unwrap();
    assert_eq!(a.refined(), 0);
    assert_eq!((&a, &sa), (&b, &sb));
    let capture = Capture::new(&teapot(4), 10, 10).unwrap();
    let (fa, _) = capture.render_controls(&a, &sa, &mut NoProgress).unwrap();
    let (fb, _) = capture.render_controls(&b, &sb, &mut NoProgress).unwrap();
    assert_eq!(fa, fb, "bit for bit");
}

/// Refinement stays within its budget and levels, splits only cells brighter than the threshold, and a zero
/// budget splits nothing.
#[test]
fn refinement_follows_the_budget_levels_and_threshold() {
    let env = EnvSpec::LatitudeDisc { latitude_deg: 35.0 };
    let map = env.load(&data_dir()).unwrap().map;
    let seq = Sequence { name: "turn".into(), env, frames: 4, step_deg: 90.0 };
    let l = [(&map, &seq)];
    let partition = Partition::new(base_resolution(2000));
    let lit = partition
        .base()
        .iter()
        .filter(|&&c| partition.direction(c, side_samples(4)).as_vec3().z > 0.0)
        .count();
    for importance in [
        Importance::DEFAULT,
        Importance { budget: 0.1, ..Importance::DEFAULT },
        Importance { max_level: 1, ..Importance::DEFAULT },
    ] {
        let (leaves, rgb, refined) =
            refine(&partition, Some(&importance), &l, 4, &mut NoProgress).unwrap();
        assert_eq!(rgb.len(), leaves.len() * 4 * 3);
        let extra = leaves.len() - partition.base().len();
        assert!(extra > 0 && refined > 0, "{importance:?}: the disc refines something");
        assert!(extra as f64 <= importance.budget * lit as f64, "{importance:?}: {extra} extra");
        assert!(leaves.iter().all(|c| u32::from(c.level) <= importance.max_level));
        // Every refined leaf lies near the disc's circle of latitude (5° radius, base cells ~11° across).
        let disc_z = 35f64.to_radians().sin();
        for c in leaves.iter().filter(|c| c.level > 0) {
            let z = partition.centre(*c).z;
            assert!((z.asin() - disc_z.asin()).abs() < 16f64.to_radians(), "{c:?} at z = {z}");
        }
    }
    let none = Importance { budget: 0.0, ..Importance::DEFAULT };
    let (leaves, _, refined) = refine(&partition, Some(&none), &l, 4, &mut NoProgress).unwrap();
    assert_eq!((leaves, refined), (partition.base(), 0));
}

/// The accumulator applies each direction's own solid angle: a refined control equals the direct f64 sum
/// Σ P(ω_leaf) L_leaf Ω_leaf.
#[test]
fn the_accumulator_weights_each_leaf_by_its_solid_angle() {
    let env = EnvSpec::LatitudeDisc { latitude_deg: 35.0 };
    let map = env.load(&data_dir()).unwrap().map;
    let still = Sequence::still(env);
    let (dirs, samples) =
        control_samples(400, Some(&Importance::DEFAULT), &[(&map, &still)], 4, &mut NoProgress)
            .unwrap();
    assert!(dirs.refined() > 0);
    let capture = Capture::new(&teapot(4), 12, 12).unwrap();
    let (frames, _) = capture.render_controls(&dirs, &samples, &mut NoProgress).unwrap();
    let n = capture.image_len();
    let mut direct = vec![0.0f64; n];
    for (k, &dir) in dirs.directions().iter().enumerate() {
        if dir.z <= 0.0 {
            continue;
        }
        let p = capture.transport(dir, crate::transport::VisibilityMethod::PerDirection);
        let l = samples.get(k, 0);
        for (i, &pi) in p.iter().enumerate() {
            direct[i] += f64::from(pi) * f64::from(l[i % 3]) * dirs.solid_angle(k);
        }
    }
    let scale = direct.iter().fold(0.0f64, |m, &x| m.max(x));
    assert!(scale > 0.0);
    for (i, &x) in frames.frame(0).iter().enumerate() {
        assert!(
            (f64::from(x) - direct[i]).abs() < 1e-5 * scale,
            "value {i}: {x} against {}",
            direct[i]
        );
    }
}

/// Relative squared error Σ (a − b)² / Σ b² over every frame (eq. 16's form).
fn relative_squared(a: &[f32], b: &[f32]) -> f64 {
    let num: f64 = a.iter().zip(b).map(|(&x, &y)| (f64::from(x) - f64::from(y)).powi(2)).sum();
    let den: f64 = b.iter().map(|&y| f64::from(y).powi(2)).sum();
    num / den
}

/// The uniform control over the D-direction spherical Fibonacci lattice, cell-averaged as the run's are.
fn uniform(
    capture: &Capture,
    d: usize,
    lightings: &[(&EnvMap, &Sequence)],
    cell: usize,
) -> Vec<f32> {
    let dense = fibonacci_sphere(d);
    let env = cell_radiance(&dense, lightings, cell, &mut NoProgress).unwrap();
    let (frames, _) = capture
        .render_controls(&ControlDirections::uniform(&dense), &env, &mut NoProgress)
        .unwrap();
    frames.as_slice().to_vec()
}

/// The partition control standing in for D directions (`None`: the base partition), with its lit direction
/// count over the base's.
fn partitioned(
    capture: &Capture,
    d: usize,
    importance: Option<&Importance>,
    lightings: &[(&EnvMap, &Sequence)],
    cell: usize,
) -> (Vec<f32>, f64) {
    let (dirs, env) = control_samples(d, importance, lightings, cell, &mut NoProgress).unwrap();
    let (frames, stats) = capture.render_controls(&dirs, &env, &mut NoProgress).unwrap();
    let base = Partition::new(base_resolution(d));
    let lit_base = base
        .base()
        .iter()
        .filter(|&&l| base.direction(l, side_samples(cell)).as_vec3().z > 0.0)
        .count();
    (frames.as_slice().to_vec(), stats.transport.directions as f64 / lit_base as f64)
}

/// Measures the controls at a small size against a uniform control 16× denser, still, over 4 turns and over
/// the run's 120 turns (prints the table of xtask/README.md; run by hand with `MEASURE_SIZE=16 MEASURE_D=2048
/// cargo test -p capture --lib importance::tests::measure -- --ignored --nocapture`; `MEASURE_BUDGET` sets
/// the extra directions as a fraction of the lit base cells, 1 by default).
#[test]
#[ignore = "a measurement, about a minute"]
fn measure() {
    let size: u32 = std::env::var("MEASURE_SIZE").ok().and_then(|s| s.parse().ok()).unwrap_or(16);
    let d: usize = std::env::var("MEASURE_D").ok().and_then(|s| s.parse().ok()).unwrap_or(2048);
    let budget: f64 =
        std::env::var("MEASURE_BUDGET").ok().and_then(|s| s.parse().ok()).unwrap_or(1.0);
    let importance = Importance { budget, ..Importance::DEFAULT };
    let capture = Capture::new(&teapot(8), size, size).unwrap();
    for env in [EnvSpec::shipped("studio"), EnvSpec::shipped("courtyard")] {
        let map = env.load(&data_dir()).unwrap().map;
        for (frames, step) in [(1, 0.0), (4, 90.0), (120, 3.0)] {
            let seq = Sequence { name: "s".into(), env: env.clone(), frames, step_deg: step };
            let l = [(&map, &seq)];
            let reference = uniform(&capture, 16 * d, &l, 32);
            let start = std::time::Instant::now();
            let u = relative_squared(&uniform(&capture, d, &l, 32), &reference);
            let uniform_seconds = start.elapsed().as_secs_f64();
            let u4 = relative_squared(&uniform(&capture, 4 * d, &l, 32), &reference);
            let mut line =
                format!("{} frames {frames}: uniform D {u:.3e}, 4D {u4:.3e}", env.name());
            let (b, _) = partitioned(&capture, d, None, &l, 32);
            let b = relative_squared(&b, &reference);
            let start = std::time::Instant::now();
            let (i, cost) = partitioned(&capture, d, Some(&importance), &l, 32);
            let e = relative_squared(&i, &reference);
            let importance_seconds = start.elapsed().as_secs_f64();
            line.push_str(&format!(
                "; base partition {b:.3e}, importance-sampled {e:.3e} ({cost:.2}× the lit directions, \
                 {importance_seconds:.2} s against the uniform D's {uniform_seconds:.2} s)"
            ));
            eprintln!("{line}");
        }
    }
}

/// The convergence law the report relies on, with stated bounds: the importance-sampled control standing in
/// for D = 1,024 directions (at most 2× their transport cost) against a uniform control 16× denser, eq. 16 over
/// every frame, is at least 4× closer than the uniform D control under compact bright lights (the studio map,
/// GRACE's stand-in, still and over the run's 120 turns of 3°; a 10° disc 2,500× the sky, still) and at least
/// 2× closer under the courtyard (ST. PETER's) over the 120 turns.
#[test]
fn importance_sampling_converges_towards_a_much_denser_uniform_control() {
    let capture = Capture::new(&teapot(4), 16, 16).unwrap();
    let d = 1024;
    for (env, frames, bound) in [
        (EnvSpec::shipped("studio"), 1, 0.25),
        (EnvSpec::shipped("studio"), 120, 0.25),
        (EnvSpec::LatitudeDisc { latitude_deg: 35.0 }, 1, 0.25),
        (EnvSpec::shipped("courtyard"), 120, 0.5),
    ] {
        let map = env.load(&data_dir()).unwrap().map;
        let seq = Sequence { name: "s".into(), env: env.clone(), frames, step_deg: 3.0 };
        let l = [(&map, &seq)];
        let reference = uniform(&capture, 16 * d, &l, 32);
        let e_uniform = relative_squared(&uniform(&capture, d, &l, 32), &reference);
        let (is, cost) = partitioned(&capture, d, Some(&Importance::DEFAULT), &l, 32);
        let e_importance = relative_squared(&is, &reference);
        eprintln!(
            "{} ({frames} frames): uniform D {e_uniform:.3e}, importance-sampled {e_importance:.3e} at {cost:.2}× the lit directions",
            env.name()
        );
        assert!(cost <= 2.0 + 1e-9, "cost {cost}");
        assert!(e_importance <= bound * e_uniform, "{}: {e_importance} vs {e_uniform}", env.name());
    }
}

/// Times the refinement at the run's D = 81,920 under both paper maps over 120 turns each (prints; run by hand
/// with `cargo test -p capture --lib importance::tests::time_the_run_refinement -- --ignored --nocapture`).
#[test]
#[ignore = "a measurement"]
fn time_the_run_refinement() {
    let maps: Vec<(EnvMap, Sequence)> = ["studio", "courtyard"]
        .into_iter()
        .map(|name| {
            let env = EnvSpec::shipped(name);
            let map = env.load(&data_dir()).unwrap().map;
            (map, Sequence { name: name.into(), env, frames: 120, step_deg: 3.0 })
        })
        .collect();
    let l: Vec<(&EnvMap, &Sequence)> = maps.iter().map(|(m, s)| (m, s)).collect();
    let dense = crate::directions::DENSE_FULL;
    let start = std::time::Instant::now();
    let (dirs, _) =
        control_samples(dense, Some(&Importance::DEFAULT), &l, 32, &mut NoProgress).unwrap();
    let refined = start.elapsed().as_secs_f64();
    let start = std::time::Instant::now();
    let _ = cell_radiance(&fibonacci_sphere(dense), &l, 32, &mut NoProgress).unwrap();
    let uniform = start.elapsed().as_secs_f64();
    let lit = dirs.directions().iter().filter(|d| d.z > 0.0).count();
    eprintln!(
        "D = {dense}: {} directions ({lit} lit, {} base cells split) in {refined:.1} s; the uniform cell averages {uniform:.1} s",
        dirs.len(),
        dirs.refined()
    );
}
