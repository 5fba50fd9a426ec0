//! The truncated SVD of an IAI's transport, streamed by pixel tiles: the factorisation behind PCA lightmaps.
//!
//! T is the R × M transport (R = covered pixels × channels rows, M grid texels, after resampling and
//! weighting). We want its top K right singular vectors v_k and singular values σ_k, without ever holding T.
//!
//! **Exact path** (K + p ≥ M): G = TᵀT = Σ_tiles T_tᵀ T_t in f64 (one pass), the symmetric eigendecomposition
//! G = V Λ Vᵀ, σ_k = √λ_k. Memory M² f64; flops 2·R·M² per pass.
//!
//! **Randomized path** (Halko, Martinsson & Tropp 2011, Algs. 4.4 and 5.1, applied to the row space): with
//! l = K + p columns and a seeded uniform random M × l start G, Q₀ = orth(G); pass j computes, tile by tile,
//! Z_t = T_t Q_j, Y += T_tᵀ Z_t and C += Z_tᵀ Z_t, then Q_{j+1} = orth(Y) (Householder QR). After q + 1 passes Q
//! spans (TᵀT)^{q+1} G, the row space of HMT's B = QᵀT with q power iterations; one more pass gives
//! C = Qᵀ TᵀT Q, whose eigendecomposition C = W Λ Wᵀ is the Rayleigh–Ritz step: v_k = Q w_k, σ_k = √λ_k.
//! Since T·QQᵀ is the best approximation of T with rows in span(Q), the error ‖T − T V_K V_Kᵀ‖ is at most
//! HMT's. q + 2 passes over the file, each 4·R·M·l flops (two f32 matrix products per tile) plus 2·R·l² (the
//! f64 Gram matrix) and an M·l² QR; memory O(l·M) f64 plus the tiles of one wave.
//!
//! Both paths are deterministic: per-tile products are sequential (`faer::Par::Seq`) and their sums are taken in
//! tile order, so the result does not depend on the thread count (faer picks SIMD kernels by CPU at run time,
//! so another CPU may round differently).

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef, Par, Side};
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;

use crate::error::{Error, Result};

/// How [`build_lightmaps`](crate::build_lightmaps) factors the transport for a PCA basis (see
/// `relight/src/pca.rs` for the algorithm).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PcaOptions {
    /// Extra columns p of the randomized range finder (l = K + p); 10 by default. When K + p ≥ M the exact
    /// eigendecomposition of TᵀT is used instead.
    pub oversampling: usize,
    /// Power iterations q of the randomized range finder (q + 2 passes over the `.iai`); 2 by default.
    pub power_iterations: usize,
    /// The seed of the random start matrix (and of a clustered build's k-means initialisation).
    pub seed: u64,
    /// Clustered PCA (`relight/src/cpca.rs`): the number of clusters C ≥ 1 the covered pixels are split into by
    /// their transport, each with its own K components (so C·K lightmaps, each zero outside its cluster). 1 (the
    /// default) is plain PCA, bit for bit.
    pub clusters: usize,
    /// Clustered PCA: the most reassignments of pixels to clusters (each one pass over the `.iai` plus a refit);
    /// 3 by default.
    pub cluster_iterations: usize,
}

impl Default for PcaOptions {
    fn default() -> PcaOptions {
        PcaOptions {
            oversampling: 10,
            power_iterations: 2,
            seed: 0,
            clusters: 1,
            cluster_iterations: 3,
        }
    }
}

/// What the factorisation found.
#[derive(Clone, Debug, PartialEq)]
pub struct PcaReport {
    /// σ_k of the K components, decreasing (of the weighted transport, in its units).
    pub singular_values: Vec<f64>,
    /// ‖T‖_F², the transport's energy Σ over all entries of T² (so the relative truncation error of the exact
    /// path is (‖T‖_F² − Σ_k σ_k²) / ‖T‖_F²).
    pub energy: f64,
    /// Whether the exact path (the eigendecomposition of TᵀT) was taken.
    pub exact: bool,
    /// Passes over the `.iai` the factorisation read (the lightmaps themselves take one more).
    pub passes: usize,
}

/// Row tiles of a matrix with M columns, read one at a time.
pub(crate) trait TileSource: Sync {
    /// The number of columns M.
    fn columns(&self) -> usize;
    /// The number of tiles.
    fn tiles(&self) -> usize;
    /// The index of tile `t`'s first row in the whole matrix.
    fn first_row(&self, t: usize) -> usize;
    /// Reads tile `t` row-major (rows × M) into `buf` (resized), returning its number of rows.
    fn read(&self, t: usize, buf: &mut Vec<f32>) -> Result<usize>;
}

/// The factorisation: K light vectors (row-major K × M, row k = v_k, f64) and the report.
pub(crate) struct Factor {
    pub(crate) vectors: Vec<f64>,
    pub(crate) report: PcaReport,
}

/// Which cluster each row of a [`TileSource`] belongs to: `of(row)` (the row's index in the whole matrix) is in
/// 0..`count`.
pub(crate) struct RowClusters<'a> {
    /// The number of clusters C ≥ 1.
    pub(crate) count: usize,
    /// The cluster of a row.
    pub(crate) of: &'a (dyn Fn(usize) -> usize + Sync),
}

/// The passes over the tiles [`factor`] makes: 1 on the exact path, q + 2 on the randomized one.
pub(crate) fn passes(rank: usize, m: usize, options: &PcaOptions) -> usize {
    if rank.saturating_add(options.oversampling) >= m { 1 } else { options.power_iterations + 2 }
}

/// Factors `src` into its top `rank` components; `advance(rows)` is called once per tile read.
pub(crate) fn factor(
    src: &dyn TileSource,
    rank: usize,
    options: &PcaOptions,
    advance: &mut dyn FnMut(usize),
) -> Result<Factor> {
    let one = RowClusters { count: 1, of: &|_| 0 };
    let mut factors = factor_clusters(src, &one, rank, options, advance)?;
    Ok(factors.pop().expect("one cluster"))
}

/// Factors the rows of each cluster of `clusters` separately into its top `rank` components, all clusters in
/// the same passes over `src` (so the flops are those of one factorisation of `src`): factor c is the
/// factorisation of the matrix of cluster c's rows, as [`factor`] would compute it from those rows alone (the
/// same start matrix for every cluster, the same sums in tile order). A cluster without rows gets zero vectors
/// and singular values. One cluster is [`factor`] exactly.
pub(crate) fn factor_clusters(
    src: &dyn TileSource,
    clusters: &RowClusters<'_>,
    rank: usize,
    options: &PcaOptions,
    advance: &mut dyn FnMut(usize),
) -> Result<Vec<Factor>> {
    let m = src.columns();
    if rank == 0 || rank > m {
        return Err(Error::argument(format!("PCA rank {rank} not in 1..={m} (the grid's texels)")));
    }
    if passes(rank, m, options) == 1 {
        exact(src, clusters, rank, advance)
    } else {
        randomized(src, clusters, rank, options, advance)
    }
}

/// Runs `work(tile, rows, first_row)` on every tile (a wave of one tile per thread at a time) and folds the
/// results in tile order.
pub(crate) fn each_tile<T: Send>(
    src: &dyn TileSource,
    work: &(dyn Fn(&[f32], usize, usize) -> T + Sync),
    fold: &mut dyn FnMut(T),
    advance: &mut dyn FnMut(usize),
) -> Result<()> {
    let wave = rayon::current_num_threads().max(1);
    let tiles = src.tiles();
    let mut start = 0;
    while start < tiles {
        let end = (start + wave).min(tiles);
        let results: Vec<Result<(T, usize)>> = (start..end)
            .into_par_iter()
            .map_init(Vec::new, |buf, t| {
                let rows = src.read(t, buf)?;
                Ok((work(&buf[..rows * src.columns()], rows, src.first_row(t)), rows))
            })
            .collect();
        for r in results {
            let (value, rows) = r?;
            fold(value);
            advance(rows);
        }
        start = end;
    }
    Ok(())
}

/// Runs `src`'s tiles through [`each_tile`] and `work` per cluster present in a tile (its rows gathered in
/// order, rows × M row-major; the tile itself when there is one cluster), folding per cluster in tile order.
pub(crate) fn each_cluster_tile<T: Send>(
    src: &dyn TileSource,
    clusters: &RowClusters<'_>,
    work: &(dyn Fn(usize, &[f32], usize) -> T + Sync),
    fold: &mut dyn FnMut(usize, T),
    advance: &mut dyn FnMut(usize),
) -> Result<()> {
    let m = src.columns();
    let per_tile = |tile: &[f32], rows: usize, first: usize| -> Vec<(usize, T)> {
        if clusters.count == 1 {
            return vec![(0, work(0, tile, rows))];
        }
        let mut gathered: Vec<Vec<f32>> = vec![Vec::new(); clusters.count];
        for (i, row) in tile.chunks_exact(m).take(rows).enumerate() {
            gathered[(clusters.of)(first + i)].extend_from_slice(row);
        }
        gathered
            .iter()
            .enumerate()
            .filter(|(_, g)| !g.is_empty())
            .map(|(c, g)| (c, work(c, g, g.len() / m)))
            .collect()
    };
    each_tile(
        src,
        &per_tile,
        &mut |results| results.into_iter().for_each(|(c, value)| fold(c, value)),
        advance,
    )
}

/// The Gram matrix AᵀA (`cols` × `cols`, f64) of the `rows` × `cols` matrix A with entries `a(i, j)` (widened
/// to f64 before the product, which is sequential so its sums have a fixed order).
fn gram(rows: usize, cols: usize, a: impl Fn(usize, usize) -> f64) -> Mat<f64> {
    let a = Mat::<f64>::from_fn(rows, cols, a);
    let mut g = Mat::<f64>::zeros(cols, cols);
    matmul(g.as_mut(), Accum::Replace, a.transpose(), a.as_ref(), 1.0, Par::Seq);
    g
}

fn exact(
    src: &dyn TileSource,
    clusters: &RowClusters<'_>,
    rank: usize,
    advance: &mut dyn FnMut(usize),
) -> Result<Vec<Factor>> {
    let m = src.columns();
    let mut grams: Vec<Mat<f64>> = (0..clusters.count).map(|_| Mat::<f64>::zeros(m, m)).collect();
    let work = |_: usize, tile: &[f32], rows: usize| gram(rows, m, |i, j| tile[i * m + j] as f64);
    each_cluster_tile(src, clusters, &work, &mut |c, g| grams[c] += g, advance)?;
    grams
        .iter()
        .map(|gram| {
            let mut energy = 0.0;
            for j in 0..m {
                energy += gram[(j, j)];
            }
            let (vectors, singular_values) = top_eigenvectors(gram.as_ref(), None, rank)?;
            Ok(Factor {
                vectors,
                report: PcaReport { singular_values, energy, exact: true, passes: 1 },
            })
        })
        .collect()
}

/// The per-cluster state of the randomized range finder: Q, and the sums of one pass.
struct Sketch {
    q: Mat<f64>,
    y: Mat<f64>,
    c: Mat<f64>,
    energy: f64,
    rows: usize,
}

fn randomized(
    src: &dyn TileSource,
    clusters: &RowClusters<'_>,
    rank: usize,
    options: &PcaOptions,
    advance: &mut dyn FnMut(usize),
) -> Result<Vec<Factor>> {
    let m = src.columns();
    let l = (rank + options.oversampling).min(m);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(options.seed);
    // Column-major fill in a fixed order: the start matrix depends only on the seed and the shape.
    let mut start = Mat::<f64>::zeros(m, l);
    for j in 0..l {
        for i in 0..m {
            start[(i, j)] = rng.random_range(-1.0..1.0);
        }
    }
    let q0 = orthonormal(start.as_ref())?;
    let mut sketches: Vec<Sketch> = (0..clusters.count)
        .map(|_| Sketch {
            q: q0.clone(),
            y: Mat::zeros(m, l),
            c: Mat::zeros(l, l),
            energy: 0.0,
            rows: 0,
        })
        .collect();
    let passes = options.power_iterations + 2;
    for pass in 0..passes {
        let q32: Vec<Mat<f32>> =
            sketches.iter().map(|s| Mat::<f32>::from_fn(m, l, |i, j| s.q[(i, j)] as f32)).collect();
        let last = pass + 1 == passes;
        let work = |cluster: usize, tile: &[f32], rows: usize| {
            let t = MatRef::from_row_major_slice(tile, rows, m);
            let mut z = Mat::<f32>::zeros(rows, l);
            matmul(z.as_mut(), Accum::Replace, t, q32[cluster].as_ref(), 1.0, Par::Seq);
            let c = gram(rows, l, |i, j| z[(i, j)] as f64);
            let y = (!last).then(|| {
                let mut y = Mat::<f32>::zeros(m, l);
                matmul(y.as_mut(), Accum::Replace, t.transpose(), z.as_ref(), 1.0, Par::Seq);
                y
            });
            let e = if pass == 0 { tile.iter().map(|&v| v as f64 * v as f64).sum() } else { 0.0 };
            (y, c, e, rows)
        };
        for s in &mut sketches {
            s.y = Mat::zeros(m, l);
            s.c = Mat::zeros(l, l);
        }
        each_cluster_tile(
            src,
            clusters,
            &work,
            &mut |cluster, (yt, ct, e, rows): (Option<Mat<f32>>, Mat<f64>, f64, usize)| {
                let s = &mut sketches[cluster];
                if let Some(yt) = yt {
                    s.y += Mat::<f64>::from_fn(m, l, |i, j| yt[(i, j)] as f64);
                }
                s.c += ct;
                s.energy += e;
                if pass == 0 {
                    s.rows += rows;
                }
            },
            advance,
        )?;
        if last {
            return sketches
                .iter()
                .map(|s| {
                    let report = |singular_values| PcaReport {
                        singular_values,
                        energy: s.energy,
                        exact: false,
                        passes,
                    };
                    if s.rows == 0 {
                        return Ok(Factor {
                            vectors: vec![0.0; rank * m],
                            report: report(vec![0.0; rank]),
                        });
                    }
                    let (vectors, singular_values) =
                        top_eigenvectors(s.c.as_ref(), Some(s.q.as_ref()), rank)?;
                    Ok(Factor { vectors, report: report(singular_values) })
                })
                .collect();
        }
        for s in sketches.iter_mut().filter(|s| s.rows > 0) {
            s.q = orthonormal(s.y.as_ref())?;
        }
    }
    unreachable!("at least two passes")
}

/// The thin Q of a QR decomposition; an error if the input is not finite.
fn orthonormal(y: MatRef<'_, f64>) -> Result<Mat<f64>> {
    check_finite(y, "the range finder's sample")?;
    Ok(y.qr().compute_thin_Q())
}

fn check_finite(a: MatRef<'_, f64>, what: &str) -> Result<()> {
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            let v = a[(i, j)];
            if !v.is_finite() {
                return Err(Error::non_finite(format!("{what} at ({i}, {j})"), v));
            }
        }
    }
    Ok(())
}

/// The `rank` largest eigenpairs of the symmetric `a`, as vectors (rotated by `basis` if given: v = basis·w)
/// laid out K × M row-major, and √max(λ, 0), decreasing. Each vector's sign is fixed so that its largest
/// |entry| is positive, so the output does not depend on the eigensolver's sign choice.
fn top_eigenvectors(
    a: MatRef<'_, f64>,
    basis: Option<MatRef<'_, f64>>,
    rank: usize,
) -> Result<(Vec<f64>, Vec<f64>)> {
    check_finite(a, "the Gram matrix")?;
    let evd = a
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| Error::argument(format!("the eigendecomposition did not converge: {e:?}")))?;
    let (u, s) = (evd.U(), evd.S());
    let n = a.nrows();
    let full = match basis {
        Some(b) => {
            let mut v = Mat::<f64>::zeros(b.nrows(), n);
            matmul(v.as_mut(), Accum::Replace, b, u, 1.0, Par::Seq);
            v
        }
        None => u.to_owned(),
    };
    let m = full.nrows();
    let mut vectors = Vec::with_capacity(rank * m);
    let mut values = Vec::with_capacity(rank);
    for k in 0..rank {
        // Eigenvalues come in nondecreasing order.
        let j = n - 1 - k;
        let mut col: Vec<f64> = (0..m).map(|i| full[(i, j)]).collect();
        let peak = col.iter().copied().fold(0.0f64, |p, v| if v.abs() > p.abs() { v } else { p });
        if peak < 0.0 {
            col.iter_mut().for_each(|v| *v = -*v);
        }
        vectors.extend_from_slice(&col);
        values.push(s[j].max(0.0).sqrt());
    }
    Ok((vectors, values))
}

#[cfg(test)]
mod tests;
