//! Tests of the PCA factorisation on matrices of known spectrum: the exact path finds the singular values and
//! the tail-energy law ‖T − T_K‖_F² = Σ_{k≥K} σ_k²; the randomized path comes within a stated factor of it on a
//! decaying spectrum; both are independent of the thread count.

use proptest::prelude::*;
use rand::RngExt;

use super::*;
use crate::testutil::{DenseTiles, rng};

/// Orthonormal columns (R × n) from a seeded random matrix, in f64.
fn random_orthonormal(seed: u64, rows: usize, n: usize) -> Mat<f64> {
    let mut r = rng(seed);
    let a = Mat::<f64>::from_fn(rows, n, |_, _| r.random_range(-1.0..1.0));
    a.qr().compute_thin_Q()
}

/// T = U diag(σ) Vᵀ with random orthonormal U (R × n) and V (M × n).
fn with_spectrum(seed: u64, rows: usize, m: usize, sigma: &[f64], tile_rows: usize) -> DenseTiles {
    let n = sigma.len();
    let u = random_orthonormal(seed, rows, n);
    let v = random_orthonormal(seed ^ 0x5555, m, n);
    let us = Mat::<f64>::from_fn(rows, n, |i, j| u[(i, j)] * sigma[j]);
    let mut t = Mat::<f64>::zeros(rows, m);
    matmul(t.as_mut(), Accum::Replace, us.as_ref(), v.transpose(), 1.0, Par::Seq);
    let values = (0..rows * m).map(|x| t[(x / m, x % m)] as f32).collect();
    DenseTiles { values, rows, m, tile_rows }
}

/// ‖T − T V Vᵀ‖_F² for the factor's K light vectors, in f64.
fn residual(t: &DenseTiles, f: &Factor) -> f64 {
    let (m, k) = (t.m, f.vectors.len() / t.m);
    let mut total = 0.0;
    for row in t.values.chunks_exact(m) {
        let mut r: Vec<f64> = row.iter().map(|&x| x as f64).collect();
        for v in f.vectors.chunks_exact(m).take(k) {
            let c: f64 = row.iter().zip(v).map(|(&x, &y)| x as f64 * y).sum();
            r.iter_mut().zip(v).for_each(|(r, &y)| *r -= c * y);
        }
        total += r.iter().map(|x| x * x).sum::<f64>();
    }
    total
}

fn run(t: &DenseTiles, rank: usize, options: &PcaOptions) -> Factor {
    factor(t, rank, options, &mut |_| {}).unwrap()
}

#[test]
fn exact_path_finds_the_spectrum_and_the_tail_energy_law_holds() {
    let sigma: Vec<f64> = (0..24).map(|k| 10.0 * 0.8f64.powi(k)).collect();
    let t = with_spectrum(1, 90, 24, &sigma, 16);
    let total: f64 = sigma.iter().map(|s| s * s).sum();
    // Oversampling 24 ≥ M − K: always the exact path.
    let options = PcaOptions { oversampling: 24, ..PcaOptions::default() };
    for rank in [1, 3, 10, 24] {
        let f = run(&t, rank, &options);
        assert!(f.report.exact && f.report.passes == 1);
        assert!((f.report.energy - total).abs() <= 1e-5 * total);
        for (got, want) in f.report.singular_values.iter().zip(&sigma) {
            assert!((got - want).abs() <= 1e-5 * sigma[0], "σ {got} against {want}");
        }
        // ‖T − T_K‖_F² = Σ_{k ≥ K} σ_k² (f32 storage of T: to 1e-6 of the energy).
        let tail: f64 = sigma[rank..].iter().map(|s| s * s).sum();
        let r = residual(&t, &f);
        assert!((r - tail).abs() <= 1e-6 * total, "rank {rank}: residual {r:e}, tail {tail:e}");
        // Orthonormal light vectors.
        for a in f.vectors.chunks_exact(24) {
            for b in f.vectors.chunks_exact(24) {
                let d: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
                let want = if std::ptr::eq(a, b) { 1.0 } else { 0.0 };
                assert!((d - want).abs() < 1e-9);
            }
        }
    }
}

#[test]
fn bad_ranks_are_errors() {
    let t = with_spectrum(2, 10, 6, &[1.0, 0.5], 4);
    for rank in [0, 7] {
        assert!(matches!(
            factor(&t, rank, &PcaOptions::default(), &mut |_| {}),
            Err(Error::Argument { .. })
        ));
    }
}

#[test]
fn the_factorisation_does_not_depend_on_the_thread_count() {
    let sigma: Vec<f64> = (0..60).map(|k| 0.9f64.powi(k)).collect();
    let t = with_spectrum(3, 200, 150, &sigma, 17);
    let options = PcaOptions { seed: 9, ..PcaOptions::default() };
    let results: Vec<(Vec<f64>, Vec<f64>)> = [1, 2, 3]
        .iter()
        .map(|&n| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
            let f = pool.install(|| run(&t, 8, &options));
            assert!(!f.report.exact);
            assert_eq!(f.report.passes, options.power_iterations + 2);
            (f.vectors, f.report.singular_values)
        })
        .collect();
    assert!(results.iter().all(|r| r == &results[0]));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    /// On a geometrically decaying spectrum (ratio 0.85), the randomized path with p = 10 and q = 1 or 2 leaves a
    /// residual within 2 % of the optimum Σ_{k≥K} σ_k² (HMT 2011, Thm. 10.7, bounds the expected excess by a
    /// factor that, with q power iterations, decays as (σ_{K+1}/σ_K)^{2q}); its σ_k are within 1 % of the true
    /// ones.
    #[test]
    fn randomized_path_is_near_the_optimal_truncation(
        seed in any::<u64>(),
        rank in 2usize..12,
        q in 1usize..=2,
    ) {
        let sigma: Vec<f64> = (0..80).map(|k| 0.85f64.powi(k)).collect();
        let t = with_spectrum(seed, 160, 120, &sigma, 32);
        let options = PcaOptions { seed, power_iterations: q, ..PcaOptions::default() };
        let f = run(&t, rank, &options);
        prop_assert!(!f.report.exact);
        let tail: f64 = sigma[rank..].iter().map(|s| s * s).sum();
        let r = residual(&t, &f);
        prop_assert!(r <= 1.02 * tail + 1e-9, "residual {r:e}, optimum {tail:e}");
        prop_assert!(r >= tail * (1.0 - 1e-4), "residual {r:e} below the optimum {tail:e}");
        for (got, want) in f.report.singular_values.iter().zip(&sigma) {
            prop_assert!((got - want).abs() <= 0.01 * want, "σ {got} against {want}");
        }
    }
}
