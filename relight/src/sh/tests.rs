//! Tests of the spherical harmonics: closed forms, orthonormality under exact quadrature, stability, rotations.

use std::f64::consts::PI;

use glam::{DMat3, DVec3};
use rand::RngExt;

use super::*;
use crate::testutil::rng;

/// Gauss–Legendre nodes and weights on [−1, 1] (Newton on the Legendre recurrence).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 0.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    (p0, p1) = (p1, p2);
                }
                let pn = if n == 0 { 1.0 } else { p1 };
                dp = n as f64 * (x * pn - p0) / (x * x - 1.0);
                let dx = pn / dp;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// A product quadrature exact for polynomials of degree ≤ 2·order on the sphere.
fn sphere_quadrature(order: usize) -> Vec<(DVec3, f64)> {
    let nz = order + 1;
    let nphi = 2 * order + 2;
    let mut out = Vec::new();
    for (z, wz) in gauss_legendre(nz) {
        let r = (1.0 - z * z).sqrt();
        for j in 0..nphi {
            let phi = 2.0 * PI * j as f64 / nphi as f64;
            out.push((DVec3::new(r * phi.cos(), r * phi.sin(), z), wz * 2.0 * PI / nphi as f64));
        }
    }
    out
}

fn project(sh: &ShBasis, q: &[(DVec3, f64)], f: impl Fn(DVec3) -> f64) -> Vec<f64> {
    let mut y = vec![0.0; sh.len()];
    let mut c = vec![0.0; sh.len()];
    for &(d, w) in q {
        sh.eval(d, &mut y);
        let v = f(d) * w;
        for (c, y) in c.iter_mut().zip(&y) {
            *c += v * y;
        }
    }
    c
}

#[test]
fn index_round_trips() {
    for l in 0..300u32 {
        for m in -(l as i32)..=l as i32 {
            let k = ShBasis::index(l, m);
            assert_eq!(ShBasis::degree_order(k), (l, m));
        }
    }
}

#[test]
fn low_degrees_match_closed_forms() {
    let sh = ShBasis::new(2).unwrap();
    let mut r = rng(1);
    let mut y = vec![0.0; 9];
    for _ in 0..100 {
        let d = DVec3::new(
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
        );
        sh.eval(d * 3.0, &mut y); // length does not matter
        let DVec3 { x, y: yy, z } = d.normalize();
        let c0 = 0.5 / PI.sqrt();
        let c1 = (3.0 / (4.0 * PI)).sqrt();
        let c2 = 0.5 * (15.0 / PI).sqrt();
        let want = [
            c0,
            c1 * yy,
            c1 * z,
            c1 * x,
            c2 * x * yy,
            c2 * yy * z,
            0.25 * (5.0 / PI).sqrt() * (3.0 * z * z - 1.0),
            c2 * x * z,
            0.25 * (15.0 / PI).sqrt() * (x * x - yy * yy),
        ];
        for k in 0..9 {
            assert!((y[k] - want[k]).abs() < 1e-14, "k {k}: {} vs {}", y[k], want[k]);
        }
    }
}

#[test]
fn orthonormal_under_exact_quadrature_to_order_20() {
    let order = 20;
    let sh = ShBasis::new(order).unwrap();
    let q = sphere_quadrature(order as usize);
    let k = sh.len();
    let mut rows = vec![0.0; q.len() * k];
    for (row, &(d, _)) in rows.chunks_exact_mut(k).zip(&q) {
        sh.eval(d, row);
    }
    for a in 0..k {
        for b in a..k {
            let dot: f64 = rows.chunks_exact(k).zip(&q).map(|(r, &(_, w))| r[a] * r[b] * w).sum();
            let want = if a == b { 1.0 } else { 0.0 };
            assert!((dot - want).abs() < 1e-12, "<{a}, {b}> = {dot}");
        }
    }
}

#[test]
fn orthonormal_at_order_60_on_sampled_pairs() {
    let order = 60;
    let sh = ShBasis::new(order).unwrap();
    let q = sphere_quadrature(order as usize);
    let k = sh.len();
    let mut rows = vec![0.0; q.len() * k];
    for (row, &(d, _)) in rows.chunks_exact_mut(k).zip(&q) {
        sh.eval(d, row);
    }
    let dot = |a: usize, b: usize| -> f64 {
        rows.chunks_exact(k).zip(&q).map(|(r, &(_, w))| r[a] * r[b] * w).sum()
    };
    for a in 0..k {
        assert!((dot(a, a) - 1.0).abs() < 1e-11, "‖Y_{a}‖² = {}", dot(a, a));
    }
    let mut r = rng(2);
    for _ in 0..3000 {
        let (a, b) = (r.random_range(0..k), r.random_range(0..k));
        if a != b {
            assert!(dot(a, b).abs() < 1e-11, "<{a}, {b}> = {}", dot(a, b));
        }
    }
}

#[test]
fn addition_theorem_holds_to_high_degree() {
    // Σₘ Y_lm(ω)² = (2l + 1)/(4π) for every direction: a check of every recurrence at once, poles included.
    let order = 400;
    let sh = ShBasis::new(order).unwrap();
    let mut y = vec![0.0; sh.len()];
    let mut r = rng(3);
    let mut dirs =
        vec![DVec3::Z, -DVec3::Z, DVec3::new(1e-9, 0.0, 1.0), DVec3::X, DVec3::new(0.3, -0.4, 0.0)];
    for _ in 0..20 {
        dirs.push(DVec3::new(
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
        ));
    }
    for d in dirs {
        sh.eval(d, &mut y);
        assert!(y.iter().all(|v| v.is_finite()));
        for l in 0..=order as usize {
            let s: f64 = y[l * l..(l + 1) * (l + 1)].iter().map(|v| v * v).sum();
            let want = (2 * l + 1) as f64 / (4.0 * PI);
            assert!((s - want).abs() < 1e-11 * want, "l {l} at {d}: {s} vs {want}");
        }
    }
}

#[test]
fn band_limited_functions_are_reproduced_exactly() {
    let sh = ShBasis::new(5).unwrap();
    let q = sphere_quadrature(8);
    let f =
        |d: DVec3| 1.0 + 2.0 * d.x - 0.5 * d.y * d.z + 3.0 * (d.x * d.x - d.y * d.y) + d.z.powi(3);
    let c = project(&sh, &q, f);
    // Degrees 4 and 5 are absent.
    for (k, v) in c.iter().enumerate().skip(16) {
        assert!(v.abs() < 1e-13, "coefficient {k} = {v}");
    }
    let mut r = rng(4);
    let mut scratch = Vec::new();
    for _ in 0..50 {
        let d = DVec3::new(
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
        )
        .normalize();
        let v = sh.eval_sum(&c, d, &mut scratch);
        assert!((v - f(d)).abs() < 1e-12, "{v} vs {}", f(d));
    }
}

fn random_band_limited(order: u32, seed: u64) -> Vec<f64> {
    let mut r = rng(seed);
    (0..(order as usize + 1).pow(2)).map(|_| r.random_range(-1.0..1.0)).collect()
}

#[test]
fn band_energy_is_rotation_invariant() {
    let order = 6;
    let sh = ShBasis::new(order).unwrap();
    let q = sphere_quadrature(order as usize + 1);
    let c = random_band_limited(order, 5);
    let before = band_energies(&c);
    let rot = DMat3::from_euler(glam::EulerRot::ZYZ, 0.7, 1.1, -2.3);
    let inv = rot.transpose();
    let rotated = project(&sh, &q, |d| sh.eval_sum(&c, inv * d, &mut Vec::new()));
    let after = band_energies(&rotated);
    for (l, (a, b)) in before.iter().zip(&after).enumerate() {
        assert!((a - b).abs() < 1e-11 * a.max(1.0), "band {l}: {a} vs {b}");
    }
    // The rotation is not trivial: coefficients changed.
    assert!(c.iter().zip(&rotated).any(|(a, b)| (a - b).abs() > 0.1));
}

#[test]
fn rotate_z_matches_reprojection() {
    let order = 7;
    let sh = ShBasis::new(order).unwrap();
    let q = sphere_quadrature(order as usize + 1);
    let c = random_band_limited(order, 6);
    let alpha: f64 = 0.83;
    let (s, co) = (-alpha).sin_cos();
    // f_α(ω) = f(R_z(−α) ω).
    let want = project(&sh, &q, |d| {
        let r = DVec3::new(co * d.x - s * d.y, s * d.x + co * d.y, d.z);
        sh.eval_sum(&c, r, &mut Vec::new())
    });
    let mut got = c.clone();
    rotate_z(&mut got, 1, alpha);
    for (k, (a, b)) in got.iter().zip(&want).enumerate() {
        assert!((a - b).abs() < 1e-12, "k {k}: {a} vs {b}");
    }
    // Three interleaved channels rotate independently.
    let mut rgb: Vec<f64> = c.iter().flat_map(|&v| [v, 2.0 * v, -v]).collect();
    rotate_z(&mut rgb, 3, alpha);
    for (k, g) in got.iter().enumerate() {
        assert!((rgb[3 * k] - g).abs() < 1e-15 && (rgb[3 * k + 1] - 2.0 * g).abs() < 1e-14);
    }
}

#[test]
fn order_limit_is_checked() {
    assert!(ShBasis::new(ShBasis::MAX_ORDER + 1).is_err());
    assert_eq!(ShBasis::new(0).unwrap().len(), 1);
}
