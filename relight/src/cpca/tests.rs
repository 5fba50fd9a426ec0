//! Tests of the clustering: it is deterministic and independent of the thread count, recovers clusters that
//! lie in distinct subspaces, its objective never rises on the exact path, and one cluster's factorisation is
//! the plain one of its rows.

use proptest::prelude::*;
use rand::RngExt;

use super::*;
use crate::testutil::{DenseTiles, rng};

/// Pixel p (of `pixels`, `channels` rows each) of group p % `groups` is a positive random combination of `dim`
/// random vectors (entries in [−1, 1), so the groups' subspaces are far apart) of its group, plus `noise`.
fn subspaces(
    seed: u64,
    pixels: usize,
    channels: usize,
    m: usize,
    groups: usize,
    dim: usize,
    noise: f64,
) -> DenseTiles {
    let mut r = rng(seed);
    let bases: Vec<Vec<f64>> =
        (0..groups * dim).map(|_| (0..m).map(|_| r.random_range(-1.0..1.0)).collect()).collect();
    let mut values = Vec::with_capacity(pixels * channels * m);
    for p in 0..pixels {
        let g = p % groups;
        for _ in 0..channels {
            let w: Vec<f64> = (0..dim).map(|_| r.random_range(0.1..1.0)).collect();
            #[allow(clippy::needless_range_loop)] // i indexes every basis vector.
            for i in 0..m {
                let x: f64 = w.iter().zip(&bases[g * dim..]).map(|(w, b)| w * b[i]).sum();
                values.push((x + noise * r.random_range(-1.0..1.0)) as f32);
            }
        }
    }
    DenseTiles { values, rows: pixels * channels, m, tile_rows: 5 }
}

fn run(
    src: &DenseTiles,
    channels: usize,
    clusters: usize,
    rank: usize,
    options: &PcaOptions,
) -> Clustered {
    cluster(src, channels, src.rows / channels, clusters, rank, options, &mut |_| {}).unwrap()
}

#[test]
fn clusters_in_distinct_subspaces_are_found_exactly() {
    let src = subspaces(3, 60, 3, 40, 3, 2, 0.0);
    let options = PcaOptions::default();
    let found = run(&src, 3, 3, 2, &options);
    // Every group is one cluster, and rank 2 per cluster reconstructs it to rounding.
    for g in 0..3 {
        let label = found.labels[g];
        assert!((g..60).step_by(3).all(|p| found.labels[p] == label), "{:?}", found.labels);
    }
    assert_eq!(found.report.pixels.iter().filter(|&&n| n == 20).count(), 3);
    let energy: f64 = found.factors.iter().map(|f| f.report.energy).sum();
    let last = *found.report.objective.last().unwrap();
    assert!(last <= 1e-6 * energy, "objective {last:e} of {energy:e}");
}

#[test]
fn clustering_is_deterministic_across_thread_counts() {
    let src = subspaces(5, 45, 3, 30, 4, 3, 0.05);
    let options = PcaOptions { power_iterations: 1, ..PcaOptions::default() };
    let mut results = Vec::new();
    for threads in [1, 2, 3] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let found = pool.install(|| run(&src, 3, 4, 4, &options));
        let vectors: Vec<Vec<f64>> = found.factors.iter().map(|f| f.vectors.clone()).collect();
        results.push((found.labels, vectors, found.report));
    }
    assert!(results.iter().all(|r| r == &results[0]), "the clusters depend on the thread count");
}

#[test]
fn one_cluster_of_factor_clusters_is_the_factorisation_of_its_rows() {
    let src = subspaces(7, 30, 1, 24, 2, 3, 0.1);
    let labels: Vec<u32> = (0..30).map(|p| (p * 7 % 3 == 0) as u32).collect();
    let of = |row: usize| labels[row] as usize;
    let options = PcaOptions { power_iterations: 1, ..PcaOptions::default() };
    for rank in [3, 20] {
        let both = pca::factor_clusters(
            &src,
            &RowClusters { count: 2, of: &of },
            rank,
            &options,
            &mut |_| {},
        )
        .unwrap();
        for (c, f) in both.iter().enumerate() {
            let rows: Vec<usize> = (0..30).filter(|&p| labels[p] as usize == c).collect();
            let values =
                rows.iter().flat_map(|&p| src.values[p * 24..(p + 1) * 24].to_vec()).collect();
            // The same rows, tiled otherwise: the f32 sums differ by rounding only.
            let alone = DenseTiles { values, rows: rows.len(), m: 24, tile_rows: 5 };
            let g = pca::factor(&alone, rank, &options, &mut |_| {}).unwrap();
            for (a, b) in f.report.singular_values.iter().zip(&g.report.singular_values) {
                assert!(
                    (a - b).abs() <= 1e-5 * g.report.singular_values[0],
                    "rank {rank} cluster {c}: {:?} {:?}",
                    f.report.singular_values,
                    g.report.singular_values
                );
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]

    /// On the exact path neither the reassignment nor the refit raises the objective.
    #[test]
    fn the_objective_never_rises_on_the_exact_path(
        seed in 0u64..1000,
        pixels in 8usize..40,
        channels in prop::sample::select(vec![1usize, 3]),
        m in 4usize..11,
        clusters in 2usize..5,
        rank in 1usize..4,
    ) {
        let src = subspaces(seed, pixels, channels, m, 3, 2, 0.2);
        let options = PcaOptions { cluster_iterations: 6, ..PcaOptions::default() };
        let found = run(&src, channels, clusters, rank, &options);
        let energy: f64 = found.factors.iter().map(|f| f.report.energy).sum();
        prop_assert!(found.factors.iter().all(|f| f.report.exact));
        for w in found.report.objective.windows(2) {
            prop_assert!(w[1] <= w[0] + 1e-6 * energy, "{:?}", found.report.objective);
        }
        prop_assert_eq!(found.report.pixels.iter().sum::<usize>(), pixels);
    }
}
