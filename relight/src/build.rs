//! Lightmap construction (the seed paper's Figs. 10–11): `.iai` → `.lmap`.
//!
//! For every covered pixel and channel, gather its M values (one per light direction), weight them by ΔΩ if the
//! transport carries the quadrature weights, transform them (Haar on six faces, or SH projection), optionally
//! drop small entries, and scatter coefficient k into lightmap k — streamed in pixel tiles (one `.lmap` block
//! each) with bounded memory, parallel over tiles, written in order.

use std::ops::Range;
use std::path::Path;

use iai_io::{
    Basis, Codec, DirectionSource, IaiReader, LmapHeader, LmapSummary, LmapWriteOptions,
    LmapWriter, PcaGrid, Sparsity,
};
use ndarray::{ArrayView2, ArrayViewMut2};
use rayon::prelude::*;

use crate::basis::WaveletBasis;
use crate::cpca::{self, CpcaReport};
use crate::error::{Error, Result};
use crate::grid::{Grid, SphereGrid};
use crate::lighting::{QUADRATURE_KEY, Weighting};
use crate::pca::{self, PcaOptions, PcaReport, TileSource};
use crate::progress::Progress;
use crate::resample::{ResampleOptions, ResampleReport, Resampling};
use crate::sh::ShBasis;

/// The `.lmap` metadata key naming the program that wrote the file (`relight <version> build_lightmaps`).
pub const SOURCE_KEY: &str = "source";
/// The metadata key keeping the `.iai`'s own `source`, if it had one.
pub const IAI_SOURCE_KEY: &str = "iai_source";
/// The metadata key of the relative drop threshold ([`BuildOptions::threshold`]).
pub const THRESHOLD_KEY: &str = "threshold";
/// The metadata key of a clustered-PCA set's number of clusters C ≥ 2 ([`PcaOptions::clusters`]; absent for
/// plain PCA).
pub const CLUSTERS_KEY: &str = "clusters";

/// The default pixels per block (and per tile): 1024 covered pixels, so an RGB accumulator (12 KB) stays in L1
/// and each tile reads runs of at least a page per reference image.
pub const DEFAULT_BLOCK_PIXELS: u32 = 1024;

/// How [`build_lightmaps`] builds a lightmap set.
#[derive(Clone, Debug, PartialEq)]
pub struct BuildOptions {
    /// The basis. `None`: Haar on the IAI's own grid (IsoHaar for an isocube IAI, CubeHaar for a cube-map IAI),
    /// `IsoHaar { n: 32 }` for explicit directions. An IAI on another grid (or with explicit directions) is
    /// resampled onto the basis's grid by nearest direction ([`Resampling`]).
    pub basis: Option<Basis>,
    /// Where ΔΩ goes (Haar and PCA; SH lightmaps always carry it: λₖ = Σᵢ Pᵢ Yₖ(ωᵢ) ΔΩᵢ).
    pub weighting: Weighting,
    /// The quadrature grid of SH lightmaps. `None`: the IAI's grid, or the isocube N = 32 for explicit
    /// directions.
    pub quadrature: Option<Grid>,
    /// Ng et al.'s non-linear approximation of the transport: in each pixel's and channel's coefficient vector
    /// c, entries with |cₖ| < threshold · ‖c‖₂ become 0. 0 (the default) keeps everything; the result is exact.
    pub threshold: f64,
    /// Codec (f32, f16, quantized), sparsity and the writer's own zero threshold (absolute, applied after this
    /// one), passed to `iai_io::LmapWriter`.
    pub write: LmapWriteOptions,
    /// Covered pixels per `.lmap` block, 1..=65536 ([`DEFAULT_BLOCK_PIXELS`]).
    pub block_pixels: u32,
    /// How explicit directions are resampled.
    pub resample: ResampleOptions,
    /// How a PCA basis's transport is factored.
    pub pca: PcaOptions,
    /// `Some(γ)`: store the lightmaps in fixed point along each pixel's colour frame (`iai_io::Codec::Frame`,
    /// RGB only), each lightmap's L2 error at most √(1 + γ) times its f16 rounding error; `write.codec` is then
    /// ignored. The frames (eigenvectors of each pixel's Σ_k λ_k λ_kᵀ, which for Haar is Σ_ω P Pᵀ) and the
    /// steps are found in a first pass over the tiles, so the build computes every tile twice. [`FRAME_GAMMA`]
    /// is the value of the experiment that chose the encoding.
    pub colour_frame: Option<f64>,
}

/// The default error budget γ of the colour-frame encoding ([`BuildOptions::colour_frame`]): each lightmap's
/// L2 storage error ≤ √1.5 ≈ 1.22 times its f16 rounding error.
pub const FRAME_GAMMA: f64 = 0.5;

impl Default for BuildOptions {
    fn default() -> BuildOptions {
        BuildOptions {
            basis: None,
            weighting: Weighting::Lighting,
            quadrature: None,
            threshold: 0.0,
            write: LmapWriteOptions::default(),
            block_pixels: DEFAULT_BLOCK_PIXELS,
            resample: ResampleOptions::default(),
            pca: PcaOptions::default(),
            colour_frame: None,
        }
    }
}

impl BuildOptions {
    /// The basis and the grid [`build_lightmaps`] uses for an `.iai` whose lights are `directions`: the grid the
    /// transport is sampled on (the Haar grid, or the SH quadrature grid). The `.iai` is resampled onto it unless
    /// it is its own grid.
    ///
    /// # Errors
    /// [`Error::Resolution`] for a grid size the mapping does not support.
    pub fn basis_and_grid(&self, directions: &DirectionSource) -> Result<(Basis, Grid)> {
        let source_grid = Grid::from_direction_source(directions);
        let basis = self.basis.unwrap_or(match source_grid {
            Some(g) => g.basis(),
            None => Basis::IsoHaar { n: 32 },
        });
        let grid = match basis {
            Basis::IsoHaar { n } | Basis::Pca { grid: PcaGrid::Isocube, n, .. } => {
                Grid::isocube(n)?
            }
            Basis::CubeHaar { n } | Basis::Pca { grid: PcaGrid::Cubemap, n, .. } => {
                Grid::cubemap(n)?
            }
            Basis::OctaHaar { n } => Grid::octahedral(n)?,
            Basis::HealpixHaar { nside } => Grid::healpix(nside)?,
            Basis::Sh { .. } => match (self.quadrature, source_grid) {
                (Some(g), _) | (None, Some(g)) => g,
                (None, None) => Grid::isocube(32)?,
            },
        };
        Ok((basis, grid))
    }
}

/// What [`build_lightmaps`] produced.
#[derive(Clone, Debug, PartialEq)]
pub struct BuildReport {
    /// The basis of the lightmaps.
    pub basis: Basis,
    /// The grid the transport was sampled on (the Haar grid or the SH quadrature grid).
    pub grid: Grid,
    /// The weighting, for Haar bases.
    pub weighting: Option<Weighting>,
    /// The number of lightmaps M.
    pub lightmaps: usize,
    /// Covered pixels.
    pub covered_pixels: usize,
    /// Blocks (tiles).
    pub blocks: usize,
    /// Entries (pixel × channel × coefficient) set to zero by [`BuildOptions::threshold`] that were not zero.
    pub dropped_entries: u64,
    /// All entries, P × C × M.
    pub entries: u64,
    /// Entries that were not zero before the threshold (so `dropped_entries / nonzero_entries` is the share
    /// the threshold removed).
    pub nonzero_entries: u64,
    /// What resampling did, if the IAI was not on the basis's grid.
    pub resample: Option<ResampleReport>,
    /// What the writer reports (file size, blocks per encoding, zero lightmaps, encoding errors).
    pub summary: LmapSummary,
    /// Bytes of one tile's buffers.
    pub tile_bytes: u64,
    /// Tiles held at once (2 × threads: one wave being written while the next is computed), so the buffers'
    /// peak is `tile_bytes × tiles_in_flight`.
    pub tiles_in_flight: usize,
    /// The factorisation, for a PCA basis (of a clustered one: the C·K components' σ in stored order, the
    /// energy summed over the clusters, and every pass the clustering made).
    pub pca: Option<PcaReport>,
    /// The clustering, for a clustered PCA basis ([`PcaOptions::clusters`] > 1).
    pub cpca: Option<CpcaReport>,
}

enum Transform {
    Haar {
        basis: WaveletBasis,
        weighting: Weighting,
    },
    /// Lightmaps = T · YW for an M × K matrix YW (f32, M rows of K): SH (Yᵢₖ·ΔΩᵢ) and PCA (vₖ,ᵢ, ×ΔΩᵢ under
    /// [`Weighting::Transport`]).
    Matrix {
        k: usize,
        yw: Vec<f32>,
    },
    /// Clustered PCA: a pixel of cluster c gets T·YW_c (M × K_c, f32) in lightmaps `columns[c]` of `k`, zero in
    /// the others.
    Clustered {
        k: usize,
        labels: Vec<u32>,
        yw: Vec<Vec<f32>>,
        columns: Vec<Vec<usize>>,
    },
}

/// Reads the transport on the grid, tile by tile: one `.lmap` block of covered pixels, all channels, every grid
/// texel (resampled if the `.iai` is not on the grid).
struct Tiles<'a> {
    iai: &'a IaiReader,
    resampling: Option<Resampling>,
    block_pixels: usize,
    covered: usize,
    /// Grid directions M.
    m: usize,
    /// Source directions.
    m_src: usize,
    channels: usize,
}

struct Context<'a> {
    tiles: &'a Tiles<'a>,
    transform: Transform,
    threshold: f64,
}

#[derive(Default)]
struct Slot {
    stage: Vec<f32>,
    input: Vec<f32>,
    output: Vec<f32>,
    scratch: Vec<f64>,
    pixels: usize,
    dropped: u64,
    nonzero: u64,
}

impl Tiles<'_> {
    fn block_count(&self) -> usize {
        self.covered.div_ceil(self.block_pixels)
    }

    /// The covered pixels of block `b`.
    fn block_range(&self, b: usize) -> Range<usize> {
        (b * self.block_pixels).min(self.covered)..((b + 1) * self.block_pixels).min(self.covered)
    }

    /// Reads block `b`'s transport on the grid into `input` ([pixel][channel][texel]), through `stage` if it
    /// is resampled.
    fn read_into(&self, b: usize, stage: &mut Vec<f32>, input: &mut Vec<f32>) -> Result<()> {
        let range = self.block_range(b);
        let rows = range.len() * self.channels;
        let (m, m_src) = (self.m, self.m_src);
        match &self.resampling {
            None => {
                input.resize(rows * m, 0.0);
                self.iai.read_tile_into(range.clone(), input)?;
                self.check_finite(input, &range)
            }
            Some(r) => {
                stage.resize(rows * m_src, 0.0);
                self.iai.read_tile_into(range.clone(), stage)?;
                self.check_finite(stage, &range)?;
                input.resize(rows * m, 0.0);
                r.apply(stage, input);
                Ok(())
            }
        }
    }

    /// Names the first non-finite sample of a tile laid out [pixel][channel][source direction].
    fn check_finite(&self, tile: &[f32], range: &Range<usize>) -> Result<()> {
        match tile.iter().position(|v| !v.is_finite()) {
            None => Ok(()),
            Some(j) => {
                let row = j / self.m_src;
                Err(Error::non_finite(
                    format!(
                        "{}: reference image {}, covered pixel {}, channel {}",
                        self.iai.path().display(),
                        j % self.m_src,
                        range.start + row / self.channels,
                        row % self.channels
                    ),
                    tile[j] as f64,
                ))
            }
        }
    }
}

/// The weighted transport's tiles for the PCA factorisation: columns × ΔΩ under [`Weighting::Transport`].
struct PcaTiles<'a> {
    tiles: &'a Tiles<'a>,
    weights: Option<Vec<f64>>,
}

impl TileSource for PcaTiles<'_> {
    fn columns(&self) -> usize {
        self.tiles.m
    }

    fn tiles(&self) -> usize {
        self.tiles.block_count()
    }

    fn first_row(&self, t: usize) -> usize {
        self.tiles.block_range(t).start * self.tiles.channels
    }

    fn read(&self, t: usize, buf: &mut Vec<f32>) -> Result<usize> {
        let mut stage = Vec::new();
        self.tiles.read_into(t, &mut stage, buf)?;
        if let Some(w) = &self.weights {
            for row in buf.chunks_exact_mut(self.tiles.m) {
                row.iter_mut().zip(w).for_each(|(v, w)| *v = (*v as f64 * w) as f32);
            }
        }
        Ok(self.tiles.block_range(t).len() * self.tiles.channels)
    }
}

impl Context<'_> {
    fn compute(&self, b: usize, slot: &mut Slot) -> Result<()> {
        let tiles = self.tiles;
        let range = tiles.block_range(b);
        let rows = range.len() * tiles.channels;
        slot.pixels = range.len();
        slot.dropped = 0;
        slot.nonzero = 0;
        let m = tiles.m;
        tiles.read_into(b, &mut slot.stage, &mut slot.input)?;
        match &self.transform {
            Transform::Haar { basis, weighting } => {
                slot.scratch.resize(m, 0.0);
                let omega = basis.solid_angles();
                for row in slot.input.chunks_exact_mut(m) {
                    let s = &mut slot.scratch;
                    match weighting {
                        Weighting::Lighting => {
                            s.iter_mut().zip(row.iter()).for_each(|(s, &v)| *s = v as f64)
                        }
                        Weighting::Transport => s
                            .iter_mut()
                            .zip(row.iter().zip(omega))
                            .for_each(|(s, (&v, w))| *s = v as f64 * w),
                    }
                    basis.forward(s.as_mut_slice());
                    let (d, nz) = drop_small(s, self.threshold);
                    slot.dropped += d;
                    slot.nonzero += nz;
                    row.iter_mut().zip(s.iter()).for_each(|(r, &v)| *r = v as f32);
                }
            }
            Transform::Matrix { k, yw } => {
                slot.output.resize(rows * k, 0.0);
                let a = ArrayView2::from_shape((rows, m), &slot.input[..]).expect("tile shape");
                let y = ArrayView2::from_shape((m, *k), &yw[..]).expect("matrix shape");
                let mut c = ArrayViewMut2::from_shape((rows, *k), &mut slot.output[..])
                    .expect("output shape");
                ndarray::linalg::general_mat_mul(1.0, &a, &y, 0.0, &mut c);
                self.drop_in_output(slot, *k);
            }
            Transform::Clustered { k, labels, yw, columns } => {
                slot.output.clear();
                slot.output.resize(rows * k, 0.0);
                let channels = tiles.channels;
                for (c, (yw, columns)) in yw.iter().zip(columns).enumerate() {
                    let kc = columns.len();
                    let mine: Vec<usize> = (0..rows)
                        .filter(|&r| labels[range.start + r / channels] as usize == c)
                        .collect();
                    if mine.is_empty() || kc == 0 {
                        continue;
                    }
                    slot.stage.clear();
                    for &r in &mine {
                        slot.stage.extend_from_slice(&slot.input[r * m..(r + 1) * m]);
                    }
                    let a = ArrayView2::from_shape((mine.len(), m), &slot.stage[..])
                        .expect("tile shape");
                    let y = ArrayView2::from_shape((m, kc), &yw[..]).expect("matrix shape");
                    let mut out = ndarray::Array2::<f32>::zeros((mine.len(), kc));
                    ndarray::linalg::general_mat_mul(1.0, &a, &y, 0.0, &mut out);
                    for (i, &r) in mine.iter().enumerate() {
                        for (j, &col) in columns.iter().enumerate() {
                            slot.output[r * k + col] = out[(i, j)];
                        }
                    }
                }
                self.drop_in_output(slot, *k);
            }
        }
        let values = slot.values(&self.transform);
        if let Some(j) = values.iter().position(|v| !v.is_finite()) {
            let k = values.len() / rows;
            return Err(Error::non_finite(
                format!(
                    "{}: coefficient {} of covered pixel {} channel {} (overflows f32)",
                    tiles.iai.path().display(),
                    j % k,
                    range.start + j / k / tiles.channels,
                    j / k % tiles.channels
                ),
                values[j] as f64,
            ));
        }
        Ok(())
    }
}

impl Context<'_> {
    /// Counts the non-zero entries of a matrix transform's output (rows of `k`) and applies the threshold.
    fn drop_in_output(&self, slot: &mut Slot, k: usize) {
        if self.threshold == 0.0 {
            slot.nonzero = slot.output.iter().filter(|v| **v != 0.0).count() as u64;
        } else {
            slot.scratch.resize(k, 0.0);
            for row in slot.output.chunks_exact_mut(k) {
                let s = &mut slot.scratch;
                s.iter_mut().zip(row.iter()).for_each(|(s, &v)| *s = v as f64);
                let (d, nz) = drop_small(s, self.threshold);
                slot.dropped += d;
                slot.nonzero += nz;
                row.iter_mut().zip(s.iter()).for_each(|(r, &v)| *r = v as f32);
            }
        }
    }
}

impl Slot {
    fn values(&self, transform: &Transform) -> &[f32] {
        match transform {
            Transform::Haar { .. } => &self.input,
            Transform::Matrix { .. } | Transform::Clustered { .. } => &self.output,
        }
    }
}

/// Zeroes entries with |v| < threshold·‖v‖₂; returns (entries zeroed, entries non-zero before).
fn drop_small(v: &mut [f64], threshold: f64) -> (u64, u64) {
    if threshold <= 0.0 {
        return (0, v.iter().filter(|x| **x != 0.0).count() as u64);
    }
    let cutoff = threshold * v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let (mut dropped, mut nonzero) = (0, 0);
    for x in v.iter_mut() {
        if *x != 0.0 {
            nonzero += 1;
            if x.abs() < cutoff {
                *x = 0.0;
                dropped += 1;
            }
        }
    }
    (dropped, nonzero)
}

/// Builds the lightmaps of `iai` into a new `.lmap` at `path` (written atomically by `iai-io`: nothing appears
/// under `path` unless the whole build succeeds).
///
/// Lightmap k of a Haar basis holds, per covered pixel and channel, coefficient k of the pixel's transport on
/// the grid (×ΔΩ under [`Weighting::Transport`]); of SH, Σᵢ Pᵢ Yₖ(ωᵢ) ΔΩᵢ. All-zero lightmaps (e.g. light from
/// under an opaque ground) are stored as nothing and flagged in the coefficient records.
///
/// Haar transforms run in f64 per M-vector and round once to f32; SH uses an f32 matrix product (ndarray).
/// Tiles are computed in parallel on the current rayon pool, a wave of one tile per thread while the previous
/// wave is written, so the output is byte-identical for any thread count and the tile buffers take at most
/// [`BuildReport::tile_bytes`] × 2 × threads (a 256×256 RGB IAI at M = 6144 with 1024-pixel blocks: 75.5 MB per
/// tile, 302 MB on two threads; at M = 24,576: 302 MB per tile), plus `iai-io`'s writer tables (32 bytes per
/// block and lightmap) and the reader's: none beyond its buffer for an [`IaiReader::open_streaming`] reader (the
/// out-of-core path: each tile is M positioned reads of `block_pixels × channels` samples, 6 KB for the default
/// 1024 RGB f16 pixels), the whole file for [`IaiReader::open`], and the touched pages (all of them, after
/// verification) for a memory map. The output is byte-identical whichever reader and buffer size.
///
/// The `.lmap` metadata is the `.iai`'s (camera and all), with `source` (its old value moved to
/// `iai_source`), `weighting` (Haar), `quadrature` (SH), `threshold` and, for resampled IAIs, `resample*`.
///
/// # Errors
/// [`Error::Argument`] for a negative or non-finite threshold, or a weighting other than
/// [`Weighting::Lighting`] with an SH basis; [`Error::Resolution`] for a Haar grid whose N is
/// not a power of two; [`Error::NonFinite`] naming the reference image, pixel and channel of a NaN or infinite
/// sample; file errors of `iai-io` (including f16 overflow of a lightmap value, and a reference image that fails
/// verification: the payload is verified once per reader before anything is written, [`IaiReader::verify_once`]).
///
/// # Examples
/// ```
/// use iai_io::{Channels, DirectionSource, IaiHeader, IaiReader, IaiWriter, LmapReader, SampleType};
/// use relight::{BuildOptions, NoProgress, build_lightmaps};
/// # let dir = tempfile::tempdir()?;
/// # let (iai_path, lmap_path) = (dir.path().join("s.iai"), dir.path().join("s.lmap"));
/// let header = IaiHeader::new(4, 2, Channels::Rgb, SampleType::F32, DirectionSource::Isocube { n: 2 });
/// let mut w = IaiWriter::create(&iai_path, &header)?;
/// for i in 0..24 {
///     w.write_image(&vec![i as f32 * 0.1; 4 * 2 * 3])?; // 8 pixels × RGB under light i
/// }
/// w.finish()?;
/// let iai = IaiReader::open(&iai_path)?;
/// let report = build_lightmaps(&iai, &lmap_path, &BuildOptions::default(), &mut NoProgress)?;
/// assert_eq!(report.lightmaps, 24);
/// let lmap = LmapReader::open(&lmap_path)?;
/// assert_eq!(lmap.header().metadata["weighting"], "lighting");
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn build_lightmaps(
    iai: &IaiReader,
    path: impl AsRef<Path>,
    options: &BuildOptions,
    progress: &mut dyn Progress,
) -> Result<BuildReport> {
    build_blocks(iai, path.as_ref(), options, None, progress)
}

/// Builds shard `shard` of the lightmaps [`build_lightmaps`] builds with `options`: a valid `.lmap` with the same
/// header plus the `shard` metadata key (`I/K`), whose blocks [`Shard::blocks`] hold the lightmaps' values
/// losslessly (f32, the values `build_lightmaps` hands its writer) and whose other blocks are zero. The K shards,
/// built anywhere in any order, merge ([`merge_shards`]) into the file `build_lightmaps` writes, byte for byte;
/// `options.write` is applied by the merge, not here. Each shard reads only its blocks' tiles of the `.iai` (after
/// verifying it, [`IaiReader::verify_once`]).
///
/// # Errors
/// As [`build_lightmaps`].
pub fn build_shard(
    iai: &IaiReader,
    path: impl AsRef<Path>,
    options: &BuildOptions,
    shard: Shard,
    progress: &mut dyn Progress,
) -> Result<BuildReport> {
    build_blocks(iai, path.as_ref(), options, Some(shard), progress)
}

/// One of K parts of a lightmap build, by ranges of `.lmap` pixel blocks: shard I of K holds blocks
/// ⌊I·B/K⌋..⌊(I+1)·B/K⌋ of B (so the K ranges cover every block once, in order; a shard may be empty when K > B).
/// Written `I/K` (0 ≤ I < K), the value of the `shard` metadata key of a shard's `.lmap`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Shard {
    /// I, in 0..count.
    pub index: usize,
    /// K ≥ 1.
    pub count: usize,
}

impl Shard {
    /// The `.lmap` metadata key of a shard (registered in `iai_io::REGISTERED_KEYS`).
    pub const METADATA_KEY: &'static str = "shard";

    /// Shard `index` of `count`.
    ///
    /// # Errors
    /// [`Error::Argument`] unless `index < count`.
    pub fn new(index: usize, count: usize) -> Result<Shard> {
        if index >= count {
            return Err(Error::argument(format!(
                "shard {index}/{count}: the index must be below the count"
            )));
        }
        Ok(Shard { index, count })
    }

    /// Parses `I/K`.
    ///
    /// # Errors
    /// [`Error::Argument`] for anything else, or I ≥ K.
    pub fn parse(s: &str) -> Result<Shard> {
        let bad = || Error::argument(format!("shard {s:?} is not I/K with 0 ≤ I < K"));
        let (i, k) = s.split_once('/').ok_or_else(bad)?;
        let digits =
            |t: &str| t.bytes().all(|b| b.is_ascii_digit()).then(|| t.parse().ok()).flatten();
        Shard::new(digits(i).ok_or_else(bad)?, digits(k).ok_or_else(bad)?)
    }

    /// The blocks of `blocks` this shard holds.
    pub fn blocks(&self, blocks: usize) -> Range<usize> {
        let at = |i: usize| (i as u128 * blocks as u128 / self.count as u128) as usize;
        at(self.index)..at(self.index + 1)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// Merges the K shards of one build ([`build_shard`], any order) into a new `.lmap` at `path`, encoded with
/// `write`: the file [`build_lightmaps`] writes with those write options, byte for byte. Each shard is verified
/// (checksums) before it is read; blocks are decoded from the shard that holds them and handed to the writer in
/// the order a one-machine build does, so the coefficient records' sums run in the same order. Memory-mapped
/// shards have their pages released as they are verified and after each block they hand over
/// ([`LmapReader::release_resident`](iai_io::LmapReader::release_resident)), so the resident set is one block of
/// every lightmap, not the shards.
///
/// # Errors
/// [`Error::Argument`] if the shards are not the K distinct parts of one build (a missing, repeated or foreign
/// `shard` key, differing headers or metadata, a lossy block); file errors of `iai-io`.
pub fn merge_shards(
    shards: &[&iai_io::LmapReader],
    path: impl AsRef<Path>,
    write: &LmapWriteOptions,
) -> Result<LmapSummary> {
    let mut parts: Vec<(Shard, &iai_io::LmapReader)> = Vec::with_capacity(shards.len());
    for lmap in shards {
        let name = lmap.path().display();
        let value = lmap.header().metadata.get(Shard::METADATA_KEY).ok_or_else(|| {
            Error::argument(format!(
                "{name}: not a shard (no `{}` metadata key)",
                Shard::METADATA_KEY
            ))
        })?;
        parts.push((Shard::parse(value)?, lmap));
    }
    parts.sort_by_key(|(s, _)| s.index);
    let count = parts.first().map_or(0, |(s, _)| s.count);
    if count != parts.len()
        || parts.iter().enumerate().any(|(i, (s, _))| *s != Shard { index: i, count })
    {
        let found: Vec<String> = parts.iter().map(|(s, _)| s.to_string()).collect();
        return Err(Error::argument(format!(
            "shards {found:?}: expected every shard 0/K..K-1/K of one build exactly once"
        )));
    }
    let strip = |lmap: &iai_io::LmapReader| {
        let mut h = lmap.header().clone();
        h.metadata.remove(Shard::METADATA_KEY);
        h
    };
    let header = strip(parts[0].1);
    for (s, lmap) in &parts {
        if strip(lmap) != header {
            return Err(Error::argument(format!(
                "{}: shard {s} has another header or metadata than {}",
                lmap.path().display(),
                parts[0].1.path().display()
            )));
        }
        lmap.verify()?;
    }
    let (m, nb, c) = (header.lightmap_count(), header.block_count(), header.channels.count());
    let mut writer = LmapWriter::create(path, &header, write)?;
    let mut values = Vec::new();
    for (s, lmap) in &parts {
        for b in s.blocks(nb) {
            values.resize(header.block_range(b).len() * c, 0.0);
            for k in 0..m {
                use iai_io::BlockEncoding::{DenseF32, SparseF32, Zero};
                if !matches!(lmap.entry(k, b).encoding(), Zero | DenseF32 | SparseF32) {
                    return Err(Error::argument(format!(
                        "{}: block {b} of lightmap {k} is not stored losslessly (f32), as a shard's are",
                        lmap.path().display()
                    )));
                }
                lmap.block(k, b).decode_into(&mut values);
                writer.write_block(k, b, &values)?;
            }
            // A memory-mapped shard keeps what it read resident until released: one block of every lightmap
            // at a time, not the shard.
            lmap.release_resident()?;
        }
    }
    Ok(writer.finish()?)
}

fn build_blocks(
    iai: &IaiReader,
    path: &Path,
    options: &BuildOptions,
    shard: Option<Shard>,
    progress: &mut dyn Progress,
) -> Result<BuildReport> {
    if !(options.threshold.is_finite() && options.threshold >= 0.0) {
        return Err(Error::argument(format!("threshold {} is not ≥ 0", options.threshold)));
    }
    if let Some(g) = options.colour_frame {
        if !(g.is_finite() && g >= 0.0) {
            return Err(Error::argument(format!("colour-frame budget γ = {g} is not ≥ 0")));
        }
        if iai.channels() != 3 {
            return Err(Error::argument(
                "the colour-frame encoding needs an RGB .iai (it stores colour coordinates)"
                    .to_owned(),
            ));
        }
        if shard.is_some() {
            return Err(Error::argument(
                "sharded builds of the colour-frame encoding are not supported: build it in one process"
                    .to_owned(),
            ));
        }
    }
    // A damaged reference image must not become a lightmap file whose own checksums are fresh and valid.
    iai.verify_once()?;
    let source_grid = Grid::from_direction_source(&iai.header().directions);
    let (basis, grid) = options.basis_and_grid(&iai.header().directions)?;
    let resampling = if source_grid == Some(grid) {
        None
    } else {
        Some(Resampling::for_iai(iai, &grid, &options.resample)?)
    };
    let m = grid.texel_count();
    let src = iai.header();
    let tiles = Tiles {
        iai,
        resampling,
        block_pixels: options.block_pixels.max(1) as usize,
        covered: src.covered_pixels(),
        m,
        m_src: iai.direction_count(),
        channels: iai.channels(),
    };
    let mut pca_vectors = Vec::new();
    let mut pca_report = None;
    let mut cpca_report = None;
    let mut basis = basis;
    let (transform, areas, weighting) = match basis {
        Basis::Sh { order } => {
            if options.weighting != Weighting::Lighting {
                // SH lightmaps integrate ΔΩ in the projection Σᵢ Pᵢ Yₖ(ωᵢ) ΔΩᵢ: there is no other choice to record.
                return Err(Error::argument(format!(
                    "weighting {} applies to Haar bases only; SH lightmaps always carry ΔΩ in the projection",
                    options.weighting.as_str()
                )));
            }
            let sh = ShBasis::new(order)?;
            let k = sh.len();
            let omega = grid.solid_angles();
            let mut yw = vec![0.0f32; m * k];
            yw.par_chunks_mut(k).enumerate().for_each_init(
                || vec![0.0; k],
                |row64, (i, row)| {
                    sh.eval(grid.texel_center(i), row64);
                    for (r, y) in row.iter_mut().zip(row64.iter()) {
                        *r = (y * omega[i]) as f32;
                    }
                },
            );
            (Transform::Matrix { k, yw }, vec![(4.0 * std::f64::consts::PI) as f32; k], None)
        }
        Basis::Pca { grid: pca_grid, n: pca_n, rank } => {
            if shard.is_some() {
                // Each shard would repeat the whole factorisation; not supported yet.
                return Err(Error::argument(
                    "sharded builds of a PCA basis are not supported: build it in one process"
                        .to_owned(),
                ));
            }
            let k = rank as usize;
            if k == 0 || k > m {
                return Err(Error::argument(format!(
                    "PCA rank {k} not in 1..={m} (the grid's texels)"
                )));
            }
            if options.block_pixels == 0 || options.block_pixels > iai_io::MAX_BLOCK_PIXELS {
                return Err(Error::argument(format!(
                    "block_pixels {} not in 1..=65536",
                    options.block_pixels
                )));
            }
            let omega = grid.solid_angles();
            let weights = (options.weighting == Weighting::Transport).then(|| omega.clone());
            let source = PcaTiles { tiles: &tiles, weights };
            // Light vector entry i as the lightmaps' matrix holds it: v_k[i]·ΔΩᵢ under Transport.
            let weight =
                |i: usize| if options.weighting == Weighting::Transport { omega[i] } else { 1.0 };
            let clusters = options.pca.clusters;
            let transform = if clusters == 1 {
                let passes = pca::passes(k, m, &options.pca);
                progress.start(tiles.covered as u64 * (passes as u64 + 1));
                let mut advance = |rows: usize| progress.advance((rows / tiles.channels) as u64);
                let factor = pca::factor(&source, k, &options.pca, &mut advance)?;
                // Lightmap k = T_w v_k: the weights go into the matrix.
                let mut yw = vec![0.0f32; m * k];
                for (j, v) in factor.vectors.chunks_exact(m).enumerate() {
                    for (i, &x) in v.iter().enumerate() {
                        yw[i * k + j] = (x * weight(i)) as f32;
                    }
                }
                pca_vectors = factor.vectors.iter().map(|&v| v as f32).collect();
                pca_report = Some(factor.report);
                Transform::Matrix { k, yw }
            } else {
                if clusters == 0 || clusters > tiles.covered {
                    return Err(Error::argument(format!(
                        "clustered PCA: {clusters} clusters not in 1..={} (the covered pixels)",
                        tiles.covered
                    )));
                }
                if clusters.checked_mul(k).is_none_or(|ck| ck > m) {
                    return Err(Error::argument(format!(
                        "clustered PCA: {clusters} clusters × {k} components above the {m} a PCA set of the \
                         grid holds"
                    )));
                }
                let passes = cpca::max_passes(k, m, &options.pca);
                progress.start(tiles.covered as u64 * (passes as u64 + 1));
                let mut advance = |rows: usize| progress.advance((rows / tiles.channels) as u64);
                let found = cpca::cluster(
                    &source,
                    tiles.channels,
                    tiles.covered,
                    clusters,
                    k,
                    &options.pca,
                    &mut advance,
                )?;
                // Every cluster's components in one order of falling σ (ties: cluster, then component), so a
                // set's first K′ lightmaps are the K′ that keep most of the transport's energy.
                let mut order: Vec<(usize, usize)> =
                    (0..clusters).flat_map(|c| (0..k).map(move |j| (c, j))).collect();
                let sigma = |&(c, j): &(usize, usize)| found.factors[c].report.singular_values[j];
                order.sort_by(|a, b| sigma(b).total_cmp(&sigma(a)).then(a.cmp(b)));
                let mut columns = vec![Vec::with_capacity(k); clusters];
                let mut yw: Vec<Vec<f32>> = vec![Vec::with_capacity(m * k); clusters];
                let mut singular_values = Vec::with_capacity(order.len());
                for (col, &(c, j)) in order.iter().enumerate() {
                    columns[c].push(col);
                    singular_values.push(sigma(&(c, j)));
                    let v = &found.factors[c].vectors[j * m..(j + 1) * m];
                    pca_vectors.extend(v.iter().map(|&x| x as f32));
                }
                // YW_c is M × K row-major, its columns in the order of `columns[c]` (falling σ within c).
                for (c, cols) in columns.iter().enumerate() {
                    let comps: Vec<usize> = cols.iter().map(|&col| order[col].1).collect();
                    for i in 0..m {
                        for &j in &comps {
                            yw[c].push((found.factors[c].vectors[j * m + i] * weight(i)) as f32);
                        }
                    }
                }
                pca_report = Some(PcaReport {
                    singular_values,
                    energy: found.factors.iter().map(|f| f.report.energy).sum(),
                    exact: found.factors.iter().all(|f| f.report.exact),
                    passes: found.passes,
                });
                cpca_report = Some(found.report);
                basis = Basis::Pca { grid: pca_grid, n: pca_n, rank: (clusters * k) as u32 };
                Transform::Clustered { k: clusters * k, labels: found.labels, yw, columns }
            };
            let lightmaps = pca_vectors.len() / m;
            (
                transform,
                vec![(4.0 * std::f64::consts::PI) as f32; lightmaps],
                Some(options.weighting),
            )
        }
        _ => {
            let wb = WaveletBasis::new(grid)?;
            let areas = wb.areas().iter().map(|&a| a as f32).collect();
            (
                Transform::Haar { basis: wb, weighting: options.weighting },
                areas,
                Some(options.weighting),
            )
        }
    };
    let mut header =
        LmapHeader::new(basis, src.width, src.height, src.channels, options.block_pixels, areas);
    header.light_vectors = pca_vectors;
    header.mask = src.mask.clone();
    header.metadata = src.metadata.clone();
    if let Some(s) = header.metadata.remove(SOURCE_KEY) {
        header.metadata.insert(IAI_SOURCE_KEY.into(), s);
    }
    header.metadata.insert(
        SOURCE_KEY.into(),
        format!("relight {} build_lightmaps", env!("CARGO_PKG_VERSION")),
    );
    match weighting {
        Some(w) => header.metadata.insert(Weighting::METADATA_KEY.into(), w.as_str().into()),
        None => header.metadata.insert(QUADRATURE_KEY.into(), grid.name()),
    };
    header.metadata.insert(THRESHOLD_KEY.into(), format!("{}", options.threshold));
    if cpca_report.is_some() {
        header.metadata.insert(CLUSTERS_KEY.into(), options.pca.clusters.to_string());
    }
    if let Some(r) = &tiles.resampling {
        header.metadata.extend(r.metadata());
    }
    // A shard stores the values the writer is handed losslessly, for the merge to encode.
    let lossless =
        LmapWriteOptions { codec: Codec::F32, sparsity: Sparsity::Auto, zero_threshold: 0.0 };
    let write = match shard {
        Some(s) => {
            header.metadata.insert(Shard::METADATA_KEY.into(), s.to_string());
            &lossless
        }
        None => &options.write,
    };
    let lightmaps = header.lightmap_count();
    let ctx = Context { tiles: &tiles, transform, threshold: options.threshold };
    let wave = rayon::current_num_threads().max(1);
    let nb = header.block_count();
    let rows = options.block_pixels as u64 * tiles.channels as u64;
    let tile_bytes = rows
        * 4
        * (m as u64
            + if tiles.resampling.is_some() { tiles.m_src as u64 } else { 0 }
            // Clustered PCA gathers each cluster's rows of the tile.
            + if matches!(ctx.transform, Transform::Clustered { .. }) { m as u64 } else { 0 }
            + if matches!(ctx.transform, Transform::Haar { .. }) { 0 } else { lightmaps as u64 })
        + 8 * m.max(lightmaps) as u64;
    let todo = shard.map_or(0..nb, |s| s.blocks(nb));
    let pixels: usize = todo.clone().map(|b| header.block_range(b).len()).sum();
    let passes = if options.colour_frame.is_some() { 2 } else { 1 };
    // A PCA build started its progress with the factorisation's passes, this write pass included.
    if pca_report.is_none() {
        progress.start(passes * pixels as u64);
    }
    let mut frame_write;
    let write = match options.colour_frame {
        Some(gamma) => {
            // The first pass: each pixel's colour frame and each lightmap's step.
            let mut plan = iai_io::FramePlan::new(lightmaps);
            let mut frames = Vec::with_capacity(header.covered_pixels());
            each_tile(&ctx, todo.clone(), wave, |slot, _| {
                let first = frames.len();
                let values = slot.values(&ctx.transform);
                frames.extend(
                    values.chunks_exact(3 * lightmaps).map(|px| colour_frame(px, lightmaps)),
                );
                plan.add_tile(values, &frames[first..]);
                progress.advance(slot.pixels as u64);
                Ok(())
            })?;
            header.colour_frames = frames;
            frame_write = write.clone();
            frame_write.codec = Codec::Frame(plan.coding(gamma));
            &frame_write
        }
        None => write,
    };
    let mut writer = LmapWriter::create(path, &header, write)?;
    // The blocks of other shards are zero.
    let zero_blocks = |writer: &mut LmapWriter, blocks: Range<usize>| -> Result<()> {
        let mut zeros = Vec::new();
        for b in blocks {
            zeros.resize(header.block_range(b).len() * ctx.tiles.channels, 0.0);
            for k in 0..lightmaps {
                writer.write_block(k, b, &zeros)?;
            }
        }
        Ok(())
    };
    zero_blocks(&mut writer, 0..todo.start)?;
    let (mut dropped, mut nonzero) = (0u64, 0u64);
    each_tile(&ctx, todo.clone(), wave, |slot, b| {
        writer.write_tile(b, slot.values(&ctx.transform))?;
        progress.advance(slot.pixels as u64);
        dropped += slot.dropped;
        nonzero += slot.nonzero;
        Ok(())
    })?;
    zero_blocks(&mut writer, todo.end..nb)?;
    let summary = writer.finish()?;
    progress.finish();
    let entries = (header.covered_pixels() * tiles.channels) as u64 * lightmaps as u64;
    Ok(BuildReport {
        basis,
        grid,
        weighting,
        lightmaps,
        covered_pixels: header.covered_pixels(),
        blocks: nb,
        dropped_entries: dropped,
        entries,
        nonzero_entries: nonzero,
        resample: tiles.resampling.as_ref().map(|r| *r.report()),
        summary,
        tile_bytes,
        tiles_in_flight: 2 * wave,
        pca: pca_report,
        cpca: cpca_report,
    })
}

/// Computes the tiles of `blocks` in waves of `wave` (one per thread) and hands each to `consume` in block
/// order, the next wave computed while the current one is consumed.
fn each_tile(
    ctx: &Context<'_>,
    blocks: Range<usize>,
    wave: usize,
    mut consume: impl FnMut(&Slot, usize) -> Result<()> + Send,
) -> Result<()> {
    let compute = |blocks: Range<usize>, slots: &mut [Slot]| -> Result<()> {
        let results: Vec<Result<()>> = slots[..blocks.len()]
            .par_iter_mut()
            .zip(blocks.into_par_iter())
            .map(|(slot, b)| ctx.compute(b, slot))
            .collect();
        results.into_iter().collect()
    };
    let end = blocks.end;
    let mut current: Vec<Slot> = (0..wave).map(|_| Slot::default()).collect();
    let mut next: Vec<Slot> = (0..wave).map(|_| Slot::default()).collect();
    let mut blocks = blocks.start..(blocks.start + wave).min(end);
    compute(blocks.clone(), &mut current)?;
    while !blocks.is_empty() {
        let following = blocks.end..(blocks.end + wave).min(end);
        let (consumed, computed) = rayon::join(
            || -> Result<()> {
                for (slot, b) in current.iter().zip(blocks.clone()) {
                    consume(slot, b)?;
                }
                Ok(())
            },
            || compute(following.clone(), &mut next),
        );
        consumed?;
        computed?;
        std::mem::swap(&mut current, &mut next);
        blocks = following;
    }
    Ok(())
}

/// The colour frame of one pixel from its lightmap values `px` (`px[c · m + k]`, RGB): (e₁, n), the unit
/// eigenvectors of the largest and the smallest eigenvalue of S = Σ_k λ_k λ_kᵀ (Jacobi in f64), n made
/// orthogonal to e₁ before rounding to f32. A pixel whose S is zero gets the RGB axes.
pub(crate) fn colour_frame(px: &[f32], m: usize) -> iai_io::ColourFrame {
    let mut a = [[0f64; 3]; 3];
    for c in 0..3 {
        for d in c..3 {
            let s: f64 = px[c * m..(c + 1) * m]
                .iter()
                .zip(&px[d * m..(d + 1) * m])
                .map(|(&x, &y)| x as f64 * y as f64)
                .sum();
            a[c][d] = s;
            a[d][c] = s;
        }
    }
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0f64]];
    for _ in 0..50 {
        let off = a[0][1].abs() + a[0][2].abs() + a[1][2].abs();
        if off <= 1e-300 + 1e-15 * (a[0][0].abs() + a[1][1].abs() + a[2][2].abs()) {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = if theta == 0.0 {
                1.0
            } else {
                theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt())
            };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let sn = t * c;
            // A ← Jᵀ A J, V ← V J.
            for row in &mut a {
                let (ap, aq) = (row[p], row[q]);
                row[p] = c * ap - sn * aq;
                row[q] = sn * ap + c * aq;
            }
            let (ap, aq) = (a[p], a[q]);
            for col in 0..3 {
                a[p][col] = c * ap[col] - sn * aq[col];
                a[q][col] = sn * ap[col] + c * aq[col];
            }
            for row in &mut v {
                let (vp, vq) = (row[p], row[q]);
                row[p] = c * vp - sn * vq;
                row[q] = sn * vp + c * vq;
            }
        }
    }
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| a[j][j].total_cmp(&a[i][i]));
    let col = |i: usize| glam::DVec3::new(v[0][i], v[1][i], v[2][i]).normalize_or(glam::DVec3::X);
    let e1 = col(order[0]);
    let n = col(order[2]);
    let n = (n - e1 * e1.dot(n)).normalize_or(e1.any_orthonormal_vector());
    iai_io::ColourFrame { e1: e1.to_array().map(|x| x as f32), n: n.to_array().map(|x| x as f32) }
}

#[cfg(test)]
mod tests;
