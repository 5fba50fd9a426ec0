//! Tests of the control accumulator and of eq. 3 against an independent Monte Carlo integral.

use glam::Vec3;
use rand::RngExt;

use relight::NoProgress;

use super::*;
use crate::directions::fibonacci_sphere;
use crate::scene::{CLAY, GROUND_ALBEDO, Material};
use crate::test_support::{bunny, rng, teapot};

/// The blocked GEMM accumulation equals a direct f64 sum of P · L · 4π/D.
#[test]
fn accumulator_matches_the_direct_sum() {
    let capture = Capture::new(&teapot(6), 24, 24).unwrap();
    let dense = fibonacci_sphere(700); // 350 lit: three blocks, the last one partial
    let mut r = rng(5);
    let env =
        EnvSamples::from_fn(&dense, 3, |_, _| Vec3::new(r.random(), r.random(), r.random()) * 4.0)
            .unwrap();
    let (frames, stats) = capture
        .render_controls(&ControlDirections::uniform(&dense), &env, &mut NoProgress)
        .unwrap();
    assert_eq!(stats.transport.directions, 350);
    let n = capture.image_len();
    let mut direct = vec![0.0f64; 3 * n];
    for (d, &dir) in dense.iter().enumerate() {
        let p = capture.transport(dir, VisibilityMethod::PerDirection);
        for t in 0..3 {
            let l = env.get(d, t);
            for (k, &pk) in p.iter().enumerate() {
                direct[t * n + k] +=
                    f64::from(pk) * f64::from(l[k % 3]) * 4.0 * std::f64::consts::PI / 700.0;
            }
        }
    }
    let scale = direct.iter().fold(0.0f64, |m, &x| m.max(x));
    for t in 0..3 {
        for (k, &x) in frames.frame(t).iter().enumerate() {
            assert!((f64::from(x) - direct[t * n + k]).abs() < 1e-5 * scale, "frame {t} value {k}");
        }
    }
}

#[test]
fn bad_env_shapes_are_errors() {
    assert!(EnvSamples::new(2, 3, vec![0.0; 17]).is_err());
    assert!(EnvSamples::new(2, 0, vec![]).is_err());
    assert!(EnvSamples::new(1, 1, vec![f32::NAN, 0.0, 0.0]).is_err());
    let capture = Capture::new(&teapot(4), 8, 8).unwrap();
    let env = EnvSamples::new(2, 1, vec![1.0; 6]).unwrap();
    assert!(
        capture
            .render_controls(
                &ControlDirections::uniform(&fibonacci_sphere(3)),
                &env,
                &mut NoProgress
            )
            .is_err()
    );
}

/// Eq. 3 over a Fibonacci set under a constant unit environment is the ambient-occlusion-weighted
/// integral ρ/π ∫ V max(n·ω, 0) dω. Compare with a Monte Carlo estimate that shares only the camera hits
/// and the BVH: cosine-weighted directions, the oracle's shadow rays, and ρ · V per sample.
#[test]
fn constant_environment_matches_monte_carlo_ambient_occlusion() {
    let capture = Capture::new(&bunny(), 20, 20).unwrap();
    let dense = fibonacci_sphere(20_480);
    let env = EnvSamples::from_fn(&dense, 1, |_, _| Vec3::ONE).unwrap();
    let (frames, _) = capture
        .render_controls(&ControlDirections::uniform(&dense), &env, &mut NoProgress)
        .unwrap();
    let image = frames.frame(0);
    let Material::Diffuse { albedo: clay } = CLAY else { unreachable!() };
    let mut r = rng(6);
    let samples = 1500;
    let (mut sum_fib, mut sum_mc, mut worst) = (0.0f64, 0.0f64, 0.0f64);
    for (k, s) in capture.samples().iter().enumerate() {
        let albedo = if s.on_ground { GROUND_ALBEDO } else { clay };
        let (t, b) = s.shading_normal.any_orthonormal_pair();
        let mut visible = 0u32;
        for _ in 0..samples {
            // Cosine-weighted about the shading normal (Malley): pdf = cos/π, so the estimator is ρ · V.
            let (u1, u2): (f32, f32) = (r.random(), r.random());
            let (rad, phi) = (u1.sqrt(), std::f32::consts::TAU * u2);
            let w = (t * (rad * phi.cos())
                + b * (rad * phi.sin())
                + s.shading_normal * (1.0 - u1).max(0.0).sqrt())
            .normalize();
            let lit = w.z > 0.0
                && s.geometric_normal.dot(w) > 0.0
                && !capture.oracle().occluded(s.shadow_origin, w);
            visible += u32::from(lit);
        }
        let v = f64::from(visible) / f64::from(samples);
        let sigma = (v * (1.0 - v) / f64::from(samples)).sqrt().max(1.0 / f64::from(samples));
        for c in 0..3 {
            let mc = f64::from(albedo[c]) * v;
            let fib = f64::from(image[3 * k + c]);
            // Monte Carlo noise (5σ) plus the lattice's quadrature error.
            let tolerance = f64::from(albedo[c]) * (5.0 * sigma + 0.01);
            assert!(
                (fib - mc).abs() <= tolerance,
                "pixel {k} channel {c}: eq. 3 {fib} vs MC {mc} ± {tolerance}"
            );
            worst = worst.max((fib - mc).abs() / f64::from(albedo[c]));
            sum_fib += fib;
            sum_mc += mc;
        }
    }
    // Averaged over the image the noise cancels: agreement to a fraction of a percent.
    assert!(
        (sum_fib / sum_mc - 1.0).abs() < 0.003,
        "image means {sum_fib} vs {sum_mc} (worst pixel {worst})"
    );
}

#[test]
fn fibonacci_lattice_is_uniform() {
    let d = fibonacci_sphere(20_480);
    assert!(d.iter().all(|v| (v.length() - 1.0).abs() < 1e-6));
    assert_eq!(d.iter().filter(|v| v.z > 0.0).count(), 10_240, "an exact half above the horizon");
    let mean = d.iter().copied().sum::<Vec3>() / d.len() as f32;
    assert!(mean.length() < 1e-3, "{mean}");
    // Any cap holds its share of points: D (1 − cos θ)/2, up to a few points on its rim.
    let mut r = rng(7);
    for _ in 0..50 {
        let axis = crate::test_support::random_unit(&mut r);
        let cos = r.random_range(-0.9f32..0.9);
        let inside = d.iter().filter(|v| v.dot(axis) > cos).count() as f32;
        let expected = d.len() as f32 * (1.0 - cos) / 2.0;
        assert!(
            (inside - expected).abs() < 3.0 * expected.sqrt().max(10.0),
            "cap {axis} {cos}: {inside} vs {expected}"
        );
    }
}
