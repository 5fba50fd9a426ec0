//! Clustered PCA (Sloan, Hall, Hart & Snyder, "Clustered principal components for precomputed radiance
//! transfer", SIGGRAPH 2003): the covered pixels are split into C clusters by their transport, and each
//! cluster's rows of T get their own K principal components.
//!
//! **Objective.** With P_c the projection on cluster c's K light vectors, the clustering minimises
//! E = Σ_p Σ_rows of p ‖x − x·P_c(p)‖² over the assignment c(p) of every covered pixel (all its channels
//! together, since a lightmap's pixel is one cluster's) and the vectors. Like `pca:K` the components are
//! **uncentred** (no per-cluster mean): the transport is non-negative and its mean direction is what the first
//! component captures anyway, a mean would need one more lightmap per cluster *and* channel (its light vector
//! would differ per channel), and an uncentred rank-(K + 1) subspace contains every centred rank-K model
//! (mean + K directions), so the mean costs at most one component of K.
//!
//! **Algorithm.** Initialisation: a global PCA of rank min(K, 8) ([`crate::pca`]), each pixel's channels
//! projected on it and the concatenated coefficients normalised to unit length (uncentred subspaces do not
//! care about a pixel's brightness, only its transport's direction), then seeded k-means++ and Lloyd iterations
//! on those features (cheap: P × 3·8 values in memory). Then Sloan et al.'s iteration: fit each cluster's K
//! components ([`crate::pca::factor_clusters`], one pass set for all clusters), reassign every pixel to the
//! cluster whose components reconstruct it with least error (the largest captured energy Σ_k (x·v_{c,k})²;
//! one pass, C·K dot products of length M per row), and repeat until no pixel moves or
//! [`PcaOptions::cluster_iterations`] reassignments ran; the last assignment is always refitted. With the exact
//! factorisation neither step can raise E (the reassignment picks each pixel's best cluster for the fixed
//! vectors, the refit the best vectors for the fixed clusters: the Eckart–Young theorem per cluster); the
//! randomized one is within its own tolerance of that. The k-means start matters because CPCA alone is a local
//! descent: started from a partition by transport direction it converges in a few reassignments.
//!
//! Everything is seeded ([`PcaOptions::seed`]) and sequential where it sums, so the clusters do not depend on
//! the thread count; memory is the tiles of one wave, the P × 3·8 features, one label per pixel and the
//! clusters' sketches (C × M × (K + p) f64).

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef, Par};
use rand::{RngExt, SeedableRng};

use crate::error::Result;
use crate::pca::{self, Factor, PcaOptions, RowClusters, TileSource};

/// The rank of the global PCA whose coefficients the k-means initialisation clusters.
const INIT_RANK: usize = 8;

/// The most Lloyd iterations of the k-means initialisation.
const LLOYD_ITERATIONS: usize = 30;

/// What the clustering of a clustered-PCA build found.
#[derive(Clone, Debug, PartialEq)]
pub struct CpcaReport {
    /// Covered pixels per cluster (C values; a cluster may end up empty, its components then are zero).
    pub pixels: Vec<usize>,
    /// The reassignments run, at most [`PcaOptions::cluster_iterations`] (fewer when no pixel moved).
    pub iterations: usize,
    /// The objective E = Σ ‖x − x·P_c‖² over every row (the weighted transport's units squared) after each step:
    /// the first fit, then per iteration the reassignment and the refit that follows it.
    pub objective: Vec<f64>,
}

/// The clusters and their factorisations.
pub(crate) struct Clustered {
    /// The cluster of every covered pixel.
    pub(crate) labels: Vec<u32>,
    /// Cluster c's K light vectors and report.
    pub(crate) factors: Vec<Factor>,
    pub(crate) report: CpcaReport,
    /// The passes over the tiles made.
    pub(crate) passes: usize,
}

/// The passes [`cluster`] makes at most (the last reassignment's refit included).
pub(crate) fn max_passes(rank: usize, m: usize, options: &PcaOptions) -> usize {
    let fit = pca::passes(rank, m, options);
    pca::passes(rank.min(INIT_RANK), m, options) + 1 + fit + options.cluster_iterations * (1 + fit)
}

/// Clusters the `pixels` covered pixels of `src` (rows pixel·channels + channel) into `clusters` clusters of
/// `rank` components each (the algorithm of the module docs); `advance(rows)` is called once per tile read.
/// The caller checks 1 ≤ `clusters` ≤ `pixels` and 1 ≤ `rank` ≤ M.
pub(crate) fn cluster(
    src: &dyn TileSource,
    channels: usize,
    pixels: usize,
    clusters: usize,
    rank: usize,
    options: &PcaOptions,
    advance: &mut dyn FnMut(usize),
) -> Result<Clustered> {
    let m = src.columns();
    let init_rank = rank.min(INIT_RANK).min(m);
    let global = pca::factor(src, init_rank, options, advance)?;
    let mut passes = global.report.passes;
    let features = features(src, channels, pixels, &global.vectors, init_rank, advance)?;
    passes += 1;
    let mut labels = kmeans(&features, channels * init_rank, clusters, options.seed);
    let mut objective = Vec::new();
    let mut iterations = 0;
    let fit = |labels: &[u32], passes: &mut usize, advance: &mut dyn FnMut(usize)| {
        let of = |row: usize| labels[row / channels] as usize;
        let factors = pca::factor_clusters(
            src,
            &RowClusters { count: clusters, of: &of },
            rank,
            options,
            advance,
        )?;
        *passes += pca::passes(rank, m, options);
        Ok::<_, crate::Error>(factors)
    };
    let mut factors = fit(&labels, &mut passes, advance)?;
    objective.push(fitted_objective(&factors));
    while iterations < options.cluster_iterations {
        iterations += 1;
        let (next, e) = assign(src, channels, pixels, &factors, rank, advance)?;
        passes += 1;
        objective.push(e);
        if next == labels {
            break;
        }
        labels = next;
        factors = fit(&labels, &mut passes, advance)?;
        objective.push(fitted_objective(&factors));
    }
    let mut counts = vec![0; clusters];
    labels.iter().for_each(|&c| counts[c as usize] += 1);
    Ok(Clustered {
        labels,
        factors,
        report: CpcaReport { pixels: counts, iterations, objective },
        passes,
    })
}

/// E of fitted clusters: Σ_c (‖T_c‖_F² − Σ_k σ_{c,k}²).
fn fitted_objective(factors: &[Factor]) -> f64 {
    factors
        .iter()
        .map(|f| f.report.energy - f.report.singular_values.iter().map(|s| s * s).sum::<f64>())
        .map(|e| e.max(0.0))
        .sum()
}

/// Each pixel's channels projected on the `rank` rows of `vectors` (K × M), concatenated (channels·rank
/// values) and normalised to unit length (zero stays zero): P × channels·rank, row-major.
fn features(
    src: &dyn TileSource,
    channels: usize,
    pixels: usize,
    vectors: &[f64],
    rank: usize,
    advance: &mut dyn FnMut(usize),
) -> Result<Vec<f32>> {
    let m = src.columns();
    let d = channels * rank;
    let v = Mat::<f32>::from_fn(m, rank, |i, k| vectors[k * m + i] as f32);
    let mut out = vec![0.0f32; pixels * d];
    let work = |tile: &[f32], rows: usize, first: usize| {
        let z = project(tile, rows, m, v.as_ref());
        (first, z)
    };
    pca::each_tile(
        src,
        &work,
        &mut |(first, z): (usize, Mat<f32>)| {
            for i in 0..z.nrows() {
                let (p, c) = ((first + i) / channels, (first + i) % channels);
                for k in 0..rank {
                    out[p * d + c * rank + k] = z[(i, k)];
                }
            }
        },
        advance,
    )?;
    for f in out.chunks_exact_mut(d) {
        let norm = f.iter().map(|&x| x as f64 * x as f64).sum::<f64>().sqrt();
        if norm > 0.0 {
            f.iter_mut().for_each(|x| *x = (*x as f64 / norm) as f32);
        }
    }
    Ok(out)
}

/// rows × M (row-major) times M × K: rows × K, f32, sequential.
fn project(tile: &[f32], rows: usize, m: usize, v: MatRef<'_, f32>) -> Mat<f32> {
    let t = MatRef::from_row_major_slice(tile, rows, m);
    let mut z = Mat::<f32>::zeros(rows, v.ncols());
    matmul(z.as_mut(), Accum::Replace, t, v, 1.0, Par::Seq);
    z
}

/// Seeded k-means++ (Arthur & Vassilvitskii 2007) and Lloyd iterations on `features` (P rows of `d`), in the
/// pixels' order: the labels.
fn kmeans(features: &[f32], d: usize, clusters: usize, seed: u64) -> Vec<u32> {
    let p = features.len() / d;
    let row = |i: usize| &features[i * d..(i + 1) * d];
    let dist = |a: &[f32], b: &[f64]| -> f64 {
        a.iter().zip(b).map(|(&x, &y)| (x as f64 - y) * (x as f64 - y)).sum()
    };
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed ^ 0xC1A5_7E25);
    let mut centres: Vec<Vec<f64>> = Vec::with_capacity(clusters);
    centres.push(row(rng.random_range(0..p)).iter().map(|&x| x as f64).collect());
    let mut nearest: Vec<f64> = (0..p).map(|i| dist(row(i), &centres[0])).collect();
    while centres.len() < clusters {
        let total: f64 = nearest.iter().sum();
        // D² sampling; when every pixel sits on a centre, the first pixel not yet chosen as one.
        let pick = if total > 0.0 {
            let mut u = rng.random_range(0.0..total);
            nearest
                .iter()
                .position(|&w| {
                    u -= w;
                    u < 0.0 && w > 0.0
                })
                .unwrap_or_else(|| {
                    nearest.iter().rposition(|&w| w > 0.0).expect("a positive weight")
                })
        } else {
            centres.len() % p
        };
        let c: Vec<f64> = row(pick).iter().map(|&x| x as f64).collect();
        for (i, n) in nearest.iter_mut().enumerate() {
            *n = n.min(dist(row(i), &c));
        }
        centres.push(c);
    }
    let mut labels = vec![u32::MAX; p];
    for _ in 0..LLOYD_ITERATIONS {
        let mut changed = false;
        for (i, label) in labels.iter_mut().enumerate() {
            let mut best = (f64::INFINITY, 0);
            for (c, centre) in centres.iter().enumerate() {
                let e = dist(row(i), centre);
                if e < best.0 {
                    best = (e, c);
                }
            }
            changed |= *label != best.1 as u32;
            *label = best.1 as u32;
        }
        if !changed {
            break;
        }
        let mut sums = vec![vec![0.0f64; d]; clusters];
        let mut counts = vec![0usize; clusters];
        for (i, &l) in labels.iter().enumerate() {
            counts[l as usize] += 1;
            sums[l as usize].iter_mut().zip(row(i)).for_each(|(s, &x)| *s += x as f64);
        }
        for ((centre, sum), &n) in centres.iter_mut().zip(sums).zip(&counts) {
            // An empty cluster keeps its centre.
            if n > 0 {
                *centre = sum.into_iter().map(|s| s / n as f64).collect();
            }
        }
    }
    labels
}

/// Reassigns every pixel to the cluster capturing most of its energy, Σ over its rows and the cluster's K
/// components of (x·v_{c,k})² (ties: the lowest c): the labels and the objective E they reach with `factors`.
fn assign(
    src: &dyn TileSource,
    channels: usize,
    pixels: usize,
    factors: &[Factor],
    rank: usize,
    advance: &mut dyn FnMut(usize),
) -> Result<(Vec<u32>, f64)> {
    let m = src.columns();
    let clusters = factors.len();
    let ck = clusters * rank;
    let v = Mat::<f32>::from_fn(m, ck, |i, j| factors[j / rank].vectors[(j % rank) * m + i] as f32);
    // Per pixel: ‖x‖² and the captured energy per cluster, in f64.
    let mut energy = vec![0.0f64; pixels];
    let mut captured = vec![0.0f64; pixels * clusters];
    let work = |tile: &[f32], rows: usize, first: usize| {
        let z = project(tile, rows, m, v.as_ref());
        let norms: Vec<f64> = tile
            .chunks_exact(m)
            .take(rows)
            .map(|r| r.iter().map(|&x| x as f64 * x as f64).sum())
            .collect();
        (first, z, norms)
    };
    pca::each_tile(
        src,
        &work,
        &mut |(first, z, norms): (usize, Mat<f32>, Vec<f64>)| {
            for (i, n) in norms.into_iter().enumerate() {
                let p = (first + i) / channels;
                energy[p] += n;
                for c in 0..clusters {
                    let e: f64 =
                        (0..rank).map(|k| z[(i, c * rank + k)] as f64).map(|x| x * x).sum();
                    captured[p * clusters + c] += e;
                }
            }
        },
        advance,
    )?;
    let mut objective = 0.0;
    let labels = (0..pixels)
        .map(|p| {
            let row = &captured[p * clusters..(p + 1) * clusters];
            let (mut best, mut c) = (row[0], 0);
            for (j, &e) in row.iter().enumerate().skip(1) {
                if e > best {
                    (best, c) = (e, j);
                }
            }
            objective += (energy[p] - best).max(0.0);
            c as u32
        })
        .collect();
    Ok((labels, objective))
}

#[cfg(test)]
mod tests;
