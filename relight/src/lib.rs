//! Image-based relighting with spherical wavelets on the isocube (IsoSW) and the cube map (CSW).
//!
//! The engine of the project: lightmap construction, lighting projection, coefficient selection, the renderer,
//! the spherical-harmonics and brute-force baselines, and error metrics. It does no file I/O of its own: formats
//! live in `iai-io`, whose readers and writers it drives.
//!
//! The mathematics (Wan, Leung, Lam, Mak and Wong, "Isocube-based spherical wavelet for image-based
//! relighting", IET Computer Vision 2011; Ng, Ramamoorthi and Hanrahan, "All-frequency shadows using non-linear
//! wavelet lighting approximation", SIGGRAPH 2003):
//!
//! ```math
//! I(x) = \sum_{i=1}^{M} P(x, \omega_i)\, L(\omega_i)\, \Delta\Omega_i \quad\text{(eq. 3)}
//!      = \sum_{k=1}^{M} \lambda_k(x)\, \mu_k \quad\text{(eq. 11)}
//!      \approx \sum_{j=1}^{M'} \lambda_{\pi_j}(x)\, \mu_{\pi_j} \quad\text{(eq. 14)}
//! ```
//!
//! - [`Grid`] / [`SphereGrid`]: the isocube or the cube map of resolution N, M = 6N² texels, or the equal-area
//!   octahedral square ([`Octahedral`], Clarberg 2008), M = N² texels on one face; ΔΩᵢ per texel.
//! - [`WaveletBasis`]: Haar on each face, coefficient k's face, level, support and spherical area A_k.
//! - [`GridSampler`], [`Projector`], [`project_lighting`]: an environment map sampled on the grid (point or
//!   area-averaged, [`Sampling`]) for any rotation about +z, projected to coefficients μₖ (eq. 9), with ΔΩ on
//!   the lighting or on the transport ([`Weighting`]); [`LightingTransform`] reconstructs L̂ from terms.
//! - [`Selector`], [`select_top`]: the top M′ coefficients by [`Priority`] (area, magnitude, transport) as
//!   [`Term`]s, the hand-off to the renderer.
//! - [`ShBasis`]: real spherical harmonics, the low-frequency baseline, relit by the same renderer.
//! - [`build_lightmaps`]: `.iai` → `.lmap` (Haar, SH or PCA eigen-images, [`PcaOptions`]), streamed and
//!   parallel; [`Resampling`] puts explicit-direction captures on a grid, by nearest direction or by
//!   interpolating each pixel's reflectance ([`Reconstruction`]: RBF, HSH, PTM).
//! - PCA ([`LightingBasis::Pca`]): the transport's truncated SVD T ≈ Σₖ σₖ uₖ vₖᵀ; lightmap k is σₖuₖ, the
//!   light vector vₖ is stored in the `.lmap`, and μₖ = vₖᵀ(L ∘ ΔΩ) exactly, so a frame's only error is the
//!   transport's truncation; [`LightingTransform::truncated`] projects on the first K′ only (the exact rank-K′
//!   truncation of the set, at K′ dot products).
//! - Clustered PCA ([`PcaOptions::clusters`], Sloan et al. 2003): pixels clustered by transport, K components per
//!   cluster, stored as a PCA set of C·K components (each zero outside its cluster) in order of falling σ, so
//!   the renderer, the lighting and the truncation are PCA's ([`CpcaReport`]).
//! - [`brute_force`]: eq. 3 straight from the `.iai`, the reference.
//! - [`metrics`]: eq. 15 (on the grid and on a common dense direction set), eq. 16 and the H1 image error.
//!
//! # Should I use this crate?
//!
//! Use it to relight an IAI under environment maps fast, or to compare spherical bases for it. The isocube's
//! equal-area texels make A_k depend only on a coefficient's level; the cube map is the CSW baseline of Ng et
//! al.; SH is the low-frequency baseline. The mappings alone are in `isocube` and `cubemap`, the per-face Haar
//! basis in `haar2d`, the file formats in `iai-io`.
//!
//! # Conventions
//!
//! - World frame right-handed, z up; directions are `glam::DVec3`; angles in radians.
//! - Texel and coefficient index k = face·N² + row·N + column (column = u = haar2d's x, row = v = haar2d's y),
//!   Mallat layout per face; haar2d levels count from the coarsest.
//! - Radiance in the environment map's units; reference images hold radiance under a unit-radiance directional
//!   light; quadrature I = Σᵢ Pᵢ Lᵢ ΔΩᵢ with the exact ΔΩᵢ of the grid.
//! - Environment rotation α (sequences): a feature at longitude φ moves to φ + α, L_α(ω) = L(R_z(−α)ω), as
//!   `iai_io::Orientation::rotation_z(α)`.
//! - Precision: lighting is sampled and transformed in f64 and μ stored as f32; Haar lightmaps are computed in
//!   f64 per M-vector and stored as the `.lmap` codec says; errors are computed in f64.
//! - Images produced here (brute force) are covered pixels × 3 (RGB), covered-pixel order, f32.
//! - RGB priorities use the Rec. 709 luminance of |μ| ([`LUMINANCE`]).
//!
//! # Examples
//!
//! Build lightmaps, project a rotating sky, select 20 terms and relight by a naive sum:
//!
//! ```
//! use iai_io::{Channels, DirectionSource, EnvLayout, EnvMap, IaiHeader, IaiReader, IaiWriter, LmapReader, Orientation, SampleType};
//! use relight::{BuildOptions, NoProgress, Priority, Projector, Sampling, Selector, build_lightmaps};
//! # let dir = tempfile::tempdir()?;
//! # let (iai_path, lmap_path) = (dir.path().join("s.iai"), dir.path().join("s.lmap"));
//! let header = IaiHeader::new(2, 2, Channels::Mono, SampleType::F32, DirectionSource::Isocube { n: 4 });
//! let mut w = IaiWriter::create(&iai_path, &header)?;
//! for i in 0..96 {
//!     w.write_image(&[1.0, (i % 7) as f32, 0.5, (i % 3) as f32])?;
//! }
//! w.finish()?;
//! let iai = IaiReader::open(&iai_path)?;
//! build_lightmaps(&iai, &lmap_path, &BuildOptions::default(), &mut NoProgress)?;
//!
//! let lmap = LmapReader::open(&lmap_path)?;
//! let sky = EnvMap::from_fn(EnvLayout::LatLong, 64, 32, Orientation::IDENTITY, |d| [1.0 + d[0].max(0.0) as f32 * 10.0; 3])?;
//! let projector = Projector::for_lmap(lmap.header(), &sky, Sampling::Area)?;
//! let mut selector = Selector::for_lmap(Priority::Area, &lmap);
//! let lighting = projector.project(0.5)?;
//! let terms = selector.select(lighting.coefficients(), 20)?;
//! assert_eq!(terms.len(), 20);
//! let mut frame = vec![0.0f32; lmap.covered_pixels() * 3];
//! let mut lightmap = vec![0.0f32; lmap.covered_pixels()];
//! for t in &terms {
//!     lmap.read_lightmap_into(t.k as usize, &mut lightmap)?;
//!     for (p, v) in lightmap.iter().enumerate() {
//!         for c in 0..3 { frame[p * 3 + c] += t.weight[c] * v; }
//!     }
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # Crate features
//! - `cli` (default): the `relight` command and the dependencies only it uses (clap, anyhow, indicatif,
//!   tempfile). The library needs none of them: depend on `relight` with `default-features = false`.
// No `unsafe` in the library: the SIMD kernels, the cache hint and the memory maps are iai-io's, the command's
// maps in src/cli/ belong to the binary.
#![forbid(unsafe_code)]

mod basis;
mod brute;
mod build;
mod cpca;
mod dense;
mod error;
mod grid;
pub mod healpix;
mod lighting;
pub mod metrics;
pub mod octahedral;
mod pca;
mod progress;
mod reconstruct;
mod relighter;
pub mod render;
mod resample;
mod sample;
mod select;
pub mod sh;
mod terms;
#[cfg(test)]
mod testutil;

pub use basis::WaveletBasis;
pub use brute::{
    BruteGrid, brute_force, brute_force_env, brute_force_env_on, brute_force_into,
    quadrature_weights,
};
pub use build::{
    BuildOptions, BuildReport, CLUSTERS_KEY, DEFAULT_BLOCK_PIXELS, FRAME_GAMMA, IAI_SOURCE_KEY,
    SOURCE_KEY, Shard, THRESHOLD_KEY, build_lightmaps, build_shard, merge_shards,
};
pub use cpca::CpcaReport;
pub use dense::{DenseSet, dome_directions};
pub use error::{Error, Result};
pub use grid::{Grid, GridKind, SphereGrid};
pub use healpix::Healpix;
pub use lighting::{
    Lighting, LightingBasis, LightingTransform, Projector, QUADRATURE_KEY, Weighting,
    project_lighting,
};
pub use octahedral::Octahedral;
pub use pca::{PcaOptions, PcaReport};
pub use progress::{CountingProgress, NoProgress, Progress};
pub use reconstruct::{MAX_INTERPOLATED_CAPTURES, RBF_WIDTH_FACTOR, Reconstruction};
pub use relighter::{Environment, FrameTimings, Relighter, RelighterBuilder};
pub use render::{
    Background, FrameLayout, Prefetch, RenderCost, RenderError, RenderOptions, Renderer, Simd,
    Verify,
};
pub use resample::{
    AUTO_MAX_ANGLE_FACTOR, RESAMPLE_MAX_ANGLE_KEY, ResampleOptions, ResampleReport, Resampling,
    format_max_angle, resample_iai,
};
pub use sample::{AREA_FALLBACK_PER_SIDE, AreaCost, GridSampler, Sampling, sample_fn};
pub use select::{LUMINANCE, Priority, Selector, TermOrder, select_top};
pub use sh::ShBasis;
pub use terms::Term;
