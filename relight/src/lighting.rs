//! Lighting projection (eq. 9): environment → grid radiance → basis coefficients μₖ, and back (reconstruction).

use std::fmt;
use std::str::FromStr;

use iai_io::{Basis, EnvMap, LmapHeader, Metadata, PcaGrid};
use rayon::prelude::*;

use crate::basis::WaveletBasis;
use crate::dense::DenseSet;
use crate::error::{Error, Result};
use crate::grid::{Grid, GridKind, SphereGrid};
use crate::sample::{GridSampler, Sampling};
use crate::sh::ShBasis;
use crate::terms::Term;

/// Where the quadrature weights ΔΩᵢ of eq. 3 go for a Haar basis; recorded in `.lmap` metadata under
/// [`Weighting::METADATA_KEY`].
///
/// Either way, with all M coefficients Σₖ λₖ μₖ = Σᵢ Pᵢ Lᵢ ΔΩᵢ exactly (the transform is orthonormal). On the
/// isocube ΔΩ is one constant and the two differ only by where it is multiplied; on the cube map it varies 4.9×
/// over a 32×32 face and changes which coefficients are large.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Weighting {
    /// The default, as Ng et al. 2003 ("we weight L by the normalization factors required by numerical
    /// cubature, then perform a fast wavelet transform"): μ = H(L·ΔΩ), lightmaps λ = H(P), the plain transport.
    #[default]
    Lighting,
    /// ΔΩ folded into the transport: λ = H(P·ΔΩ), μ = H(L), the unweighted lighting.
    Transport,
}

impl Weighting {
    /// The `.lmap` metadata key holding [`Weighting::as_str`].
    pub const METADATA_KEY: &'static str = "weighting";

    /// `lighting` or `transport`.
    pub fn as_str(self) -> &'static str {
        match self {
            Weighting::Lighting => "lighting",
            Weighting::Transport => "transport",
        }
    }

    /// The weighting recorded in `.lmap` metadata; [`Weighting::Lighting`] if the key is absent (files from
    /// other writers).
    ///
    /// # Errors
    /// [`Error::Argument`] for an unknown value.
    pub fn from_metadata(metadata: &Metadata) -> Result<Weighting> {
        metadata.get(Self::METADATA_KEY).map_or(Ok(Weighting::Lighting), |v| v.parse())
    }
}

impl fmt::Display for Weighting {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Weighting {
    type Err = Error;

    /// `lighting` or `transport`.
    fn from_str(s: &str) -> Result<Weighting> {
        match s {
            "lighting" => Ok(Weighting::Lighting),
            "transport" => Ok(Weighting::Transport),
            _ => Err(Error::argument(format!(
                "unknown weighting {s:?} (expected lighting or transport)"
            ))),
        }
    }
}

/// The `.lmap` metadata key naming the quadrature grid of SH lightmaps ([`Grid::name`], e.g. `isocube:32`).
pub const QUADRATURE_KEY: &str = "quadrature";

/// The basis lighting is projected on, with what the projection needs besides: the Haar grid and weighting, the
/// SH order and its quadrature grid, or the PCA grid, rank and weighting (the light vectors themselves are in
/// the `.lmap`: [`LightingTransform::for_lmap`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightingBasis {
    /// Haar wavelets on `grid` (IsoSW or CSW).
    Haar {
        /// The grid; N a power of two.
        grid: Grid,
        /// Where ΔΩ goes.
        weighting: Weighting,
    },
    /// Real SH of degrees 0..=order, projected with the quadrature of `quadrature`'s texels:
    /// μₖ = Σᵢ Lᵢ Yₖ(ωᵢ) ΔΩᵢ.
    Sh {
        /// The highest degree.
        order: u32,
        /// The grid whose texel centres and solid angles are the quadrature (the `.iai`'s grid).
        quadrature: Grid,
    },
    /// The K principal components of the transport on `grid` (`iai_io::Basis::Pca`): μₖ = Σᵢ vₖ,ᵢ Lᵢ ΔΩᵢ
    /// (ΔΩᵢ under [`Weighting::Lighting`], 1 under [`Weighting::Transport`]) with the light vectors vₖ of the
    /// `.lmap`.
    Pca {
        /// The grid the transport was factored on.
        grid: Grid,
        /// The number of components K.
        rank: u32,
        /// Where ΔΩ goes.
        weighting: Weighting,
    },
}

impl LightingBasis {
    /// The basis lightmaps in `header` were built for: the Haar grid and the weighting from the metadata, or SH
    /// with the quadrature grid from [`QUADRATURE_KEY`] (isocube N = 32 if absent).
    ///
    /// # Errors
    /// [`Error::Argument`] for unknown metadata values; [`Error::Resolution`] for a bad grid.
    pub fn from_lmap(header: &LmapHeader) -> Result<LightingBasis> {
        match header.basis {
            Basis::IsoHaar { n } => Ok(LightingBasis::Haar {
                grid: Grid::isocube(n)?,
                weighting: Weighting::from_metadata(&header.metadata)?,
            }),
            Basis::CubeHaar { n } => Ok(LightingBasis::Haar {
                grid: Grid::cubemap(n)?,
                weighting: Weighting::from_metadata(&header.metadata)?,
            }),
            Basis::OctaHaar { n } => Ok(LightingBasis::Haar {
                grid: Grid::octahedral(n)?,
                weighting: Weighting::from_metadata(&header.metadata)?,
            }),
            Basis::HealpixHaar { nside } => Ok(LightingBasis::Haar {
                grid: Grid::healpix(nside)?,
                weighting: Weighting::from_metadata(&header.metadata)?,
            }),
            Basis::Sh { order } => {
                let quadrature = match header.metadata.get(QUADRATURE_KEY) {
                    Some(name) => Grid::parse_name(name)?,
                    None => Grid::isocube(32)?,
                };
                Ok(LightingBasis::Sh { order, quadrature })
            }
            Basis::Pca { grid, n, rank } => Ok(LightingBasis::Pca {
                grid: Grid::new(
                    match grid {
                        PcaGrid::Isocube => GridKind::Isocube,
                        PcaGrid::Cubemap => GridKind::Cubemap,
                    },
                    n,
                )?,
                rank,
                weighting: Weighting::from_metadata(&header.metadata)?,
            }),
        }
    }

    /// The `.lmap` basis.
    ///
    /// # Errors
    /// [`Error::Unsupported`] for a PCA basis on the octahedral square or HEALPix, which `.lmap` files cannot
    /// name (no `.lmap` or build makes one).
    pub fn basis(&self) -> Result<Basis> {
        Ok(match *self {
            LightingBasis::Haar { grid, .. } => grid.basis(),
            LightingBasis::Sh { order, .. } => Basis::Sh { order },
            LightingBasis::Pca { grid, rank, .. } => Basis::Pca {
                grid: match grid {
                    Grid::Isocube(_) => PcaGrid::Isocube,
                    Grid::Cubemap(_) => PcaGrid::Cubemap,
                    Grid::Octahedral(_) | Grid::Healpix(_) => {
                        return Err(Error::Unsupported {
                            what: format!(
                                "PCA on {grid}: an .lmap names PCA on the isocube or the cube map"
                            ),
                        });
                    }
                },
                n: grid.n(),
                rank,
            },
        })
    }

    /// The grid the lighting is sampled on.
    pub fn grid(&self) -> Grid {
        match *self {
            LightingBasis::Haar { grid, .. }
            | LightingBasis::Sh { quadrature: grid, .. }
            | LightingBasis::Pca { grid, .. } => grid,
        }
    }

    /// The number of coefficients.
    pub fn coefficient_count(&self) -> usize {
        match *self {
            LightingBasis::Haar { grid, .. } => grid.texel_count(),
            LightingBasis::Sh { order, .. } => (order as usize + 1).pow(2),
            LightingBasis::Pca { rank, .. } => rank as usize,
        }
    }
}

/// The lighting of one frame: the sampled radiance Lᵢ on the grid and its coefficients μₖ. A reusable buffer:
/// [`Projector::project_into`] overwrites it without allocating.
#[derive(Clone, Debug, PartialEq)]
pub struct Lighting {
    basis: LightingBasis,
    rotation: f64,
    radiance: Vec<[f64; 3]>,
    coefficients: Vec<[f32; 3]>,
    planes: Vec<f64>,
}

impl Lighting {
    /// A zero lighting for `transform`'s basis.
    pub fn new(transform: &LightingTransform) -> Lighting {
        Lighting {
            basis: transform.basis,
            rotation: 0.0,
            radiance: vec![[0.0; 3]; transform.grid.texel_count()],
            coefficients: vec![[0.0; 3]; transform.len()],
            planes: Vec::new(),
        }
    }

    /// The basis.
    pub fn basis(&self) -> &LightingBasis {
        &self.basis
    }

    /// The environment's rotation about +z (radians) this lighting was projected at.
    pub fn rotation(&self) -> f64 {
        self.rotation
    }

    /// Lᵢ per texel of the grid (RGB, the map's radiance units, f64): the sampled, unweighted lighting.
    pub fn radiance(&self) -> &[[f64; 3]] {
        &self.radiance
    }

    /// μₖ per coefficient (RGB), computed in f64 and stored as f32.
    pub fn coefficients(&self) -> &[[f32; 3]] {
        &self.coefficients
    }

    /// The number of coefficients.
    pub fn len(&self) -> usize {
        self.coefficients.len()
    }

    /// Always `false`.
    pub fn is_empty(&self) -> bool {
        self.coefficients.is_empty()
    }

    /// Every coefficient as a term, k ascending (zero coefficients included): the exact relight.
    pub fn all_terms(&self) -> Vec<Term> {
        self.coefficients
            .iter()
            .enumerate()
            .map(|(k, &w)| Term { k: k as u32, weight: w })
            .collect()
    }
}

#[derive(Clone)]
enum Kind {
    Haar(WaveletBasis),
    Sh {
        sh: ShBasis,
        centers: Vec<glam::DVec3>,
        y: Option<Vec<f64>>,
    },
    /// The light vectors, K rows of M (row k = vₖ), each already multiplied by the weights wᵢ (ΔΩᵢ or 1).
    Pca {
        weighted: Vec<f64>,
    },
}

/// The largest SH matrix (texels × coefficients) kept in memory; larger ones are evaluated on the fly.
const MAX_SH_MATRIX: usize = 8 << 20;

/// The linear map between grid radiance and coefficients of one basis: forward (eq. 9) and reconstruction.
///
/// Haar, weighting [`Weighting::Lighting`]: μ = H(L·ΔΩ), L̂ = H⁻¹(μ̂)/ΔΩ; [`Weighting::Transport`]: μ = H(L),
/// L̂ = H⁻¹(μ̂). SH: μₖ = Σᵢ Lᵢ Yₖ(ωᵢ) ΔΩᵢ, L̂(ω) = Σₖ μ̂ₖ Yₖ(ω). PCA: μₖ = Σᵢ vₖ,ᵢ Lᵢ wᵢ,
/// L̂ᵢ = Σₖ μ̂ₖ vₖ,ᵢ / wᵢ (the lighting's projection on the light vectors' span), wᵢ = ΔΩᵢ or 1. All in f64.
#[derive(Clone)]
pub struct LightingTransform {
    basis: LightingBasis,
    grid: Grid,
    solid_angles: Vec<f64>,
    areas: Vec<f64>,
    kind: Kind,
}

impl fmt::Debug for LightingTransform {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("LightingTransform").field("basis", &self.basis).finish_non_exhaustive()
    }
}

impl LightingTransform {
    /// The transform of `basis`.
    ///
    /// # Errors
    /// [`Error::Resolution`] for a Haar grid whose N is not a power of two; [`Error::Argument`] for an SH order
    /// above [`ShBasis::MAX_ORDER`], and for PCA, whose light vectors only an `.lmap` holds (use
    /// [`LightingTransform::for_lmap`]).
    pub fn new(basis: &LightingBasis) -> Result<LightingTransform> {
        let grid = basis.grid();
        let (kind, solid_angles, areas) = match *basis {
            LightingBasis::Haar { grid, .. } => {
                let wb = WaveletBasis::new(grid)?;
                let (omega, areas) = (wb.solid_angles().to_vec(), wb.areas().to_vec());
                (Kind::Haar(wb), omega, areas)
            }
            LightingBasis::Sh { order, quadrature } => {
                let sh = ShBasis::new(order)?;
                let centers = quadrature.centers();
                let k = sh.len();
                let y = (centers.len().saturating_mul(k) <= MAX_SH_MATRIX).then(|| {
                    let mut y = vec![0.0; centers.len() * k];
                    y.par_chunks_mut(k).zip(&centers).for_each(|(row, &d)| sh.eval(d, row));
                    y
                });
                let areas = vec![4.0 * std::f64::consts::PI; k];
                (Kind::Sh { sh, centers, y }, quadrature.solid_angles(), areas)
            }
            LightingBasis::Pca { .. } => {
                return Err(Error::argument(
                    "the light vectors of a PCA basis are stored in its .lmap: use LightingTransform::for_lmap",
                ));
            }
        };
        Ok(LightingTransform { basis: *basis, grid, solid_angles, areas, kind })
    }

    /// The transform of the lightmaps described by `header` ([`LightingBasis::from_lmap`]), with a PCA
    /// basis's light vectors from the header.
    ///
    /// # Errors
    /// As [`LightingBasis::from_lmap`] and [`LightingTransform::new`]; [`Error::Argument`] if a PCA header's
    /// light vectors are not K × M values.
    pub fn for_lmap(header: &LmapHeader) -> Result<LightingTransform> {
        let basis = LightingBasis::from_lmap(header)?;
        let LightingBasis::Pca { grid, rank, weighting } = basis else {
            return LightingTransform::new(&basis);
        };
        let m = grid.texel_count();
        if header.light_vectors.len() != rank as usize * m {
            return Err(Error::argument(format!(
                "{} light-vector values for {rank} components of {m} texels",
                header.light_vectors.len()
            )));
        }
        let solid_angles = grid.solid_angles();
        let weighted = header
            .light_vectors
            .chunks_exact(m)
            .flat_map(|v| {
                v.iter().zip(&solid_angles).map(|(&v, w)| match weighting {
                    Weighting::Lighting => v as f64 * w,
                    Weighting::Transport => v as f64,
                })
            })
            .collect();
        let areas = vec![4.0 * std::f64::consts::PI; rank as usize];
        Ok(LightingTransform { basis, grid, solid_angles, areas, kind: Kind::Pca { weighted } })
    }

    /// A PCA transform cut to its first `rank` components: μₖ for k < `rank` as this transform computes them,
    /// at `rank` dot products of length M per channel instead of K. The lightmaps of a PCA set are ordered by
    /// falling singular value, so the first `rank` of them relit by these coefficients are the set's exact
    /// rank-`rank` truncation (what a `rank`-component build would approximate) and a frame pays only for it.
    ///
    /// # Errors
    /// [`Error::Argument`] if this is not a PCA transform or `rank` is 0 or above its K.
    pub fn truncated(&self, rank: usize) -> Result<LightingTransform> {
        let (LightingBasis::Pca { grid, rank: k, weighting }, Kind::Pca { weighted }) =
            (self.basis, &self.kind)
        else {
            return Err(Error::argument("only a PCA transform can be truncated"));
        };
        if rank == 0 || rank > k as usize {
            return Err(Error::argument(format!("a truncation to {rank} of {k} components")));
        }
        let m = grid.texel_count();
        Ok(LightingTransform {
            basis: LightingBasis::Pca { grid, rank: rank as u32, weighting },
            grid,
            solid_angles: self.solid_angles.clone(),
            areas: self.areas[..rank].to_vec(),
            kind: Kind::Pca { weighted: weighted[..rank * m].to_vec() },
        })
    }

    /// The basis.
    pub fn basis(&self) -> &LightingBasis {
        &self.basis
    }

    /// The grid lighting is sampled on.
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// The number of coefficients.
    pub fn len(&self) -> usize {
        self.areas.len()
    }

    /// Always `false`.
    pub fn is_empty(&self) -> bool {
        self.areas.is_empty()
    }

    /// The spherical area A_k of each basis function's support (eq. 12): Haar support areas, 4π for SH.
    pub fn areas(&self) -> &[f64] {
        &self.areas
    }

    /// ΔΩᵢ of each texel of the grid.
    pub fn solid_angles(&self) -> &[f64] {
        &self.solid_angles
    }

    /// The wavelet basis, for Haar.
    pub fn wavelet_basis(&self) -> Option<&WaveletBasis> {
        match &self.kind {
            Kind::Haar(b) => Some(b),
            _ => None,
        }
    }

    /// The SH basis, for SH.
    pub fn sh_basis(&self) -> Option<&ShBasis> {
        match &self.kind {
            Kind::Sh { sh, .. } => Some(sh),
            _ => None,
        }
    }

    /// Projects grid radiance `radiance` (one RGB value per texel) into `out` (eq. 9), in f64, storing μ as f32.
    ///
    /// # Errors
    /// [`Error::Argument`] if `radiance` or `out` does not fit this basis; [`Error::NonFinite`] naming the texel
    /// of a NaN or infinite radiance, or the coefficient that overflows f32.
    pub fn forward(&self, radiance: &[[f64; 3]], out: &mut Lighting) -> Result<()> {
        self.check_lighting(out)?;
        if radiance.len() != out.radiance.len() {
            return Err(Error::argument(format!(
                "{} radiance values for {} texels",
                radiance.len(),
                out.radiance.len()
            )));
        }
        out.radiance.copy_from_slice(radiance);
        self.forward_in_place(out)
    }

    fn check_lighting(&self, out: &Lighting) -> Result<()> {
        if out.basis != self.basis {
            return Err(Error::Mismatch {
                what: "lighting basis",
                expected: format!("{:?}", self.basis),
                found: format!("{:?}", out.basis),
            });
        }
        Ok(())
    }

    /// Transforms `out.radiance` into `out.coefficients`.
    fn forward_in_place(&self, out: &mut Lighting) -> Result<()> {
        if let Some((t, c, v)) = first_non_finite(&out.radiance) {
            return Err(Error::non_finite(format!("radiance of texel {t} channel {c}"), v));
        }
        let m = out.radiance.len();
        match &self.kind {
            Kind::Haar(wb) => {
                let weigh = matches!(
                    self.basis,
                    LightingBasis::Haar { weighting: Weighting::Lighting, .. }
                );
                out.planes.resize(3 * m, 0.0);
                for c in 0..3 {
                    let plane = &mut out.planes[c * m..(c + 1) * m];
                    for ((p, l), w) in plane.iter_mut().zip(&out.radiance).zip(&self.solid_angles) {
                        *p = if weigh { l[c] * w } else { l[c] };
                    }
                    wb.forward(plane);
                }
                for (k, mu) in out.coefficients.iter_mut().enumerate() {
                    *mu = std::array::from_fn(|c| out.planes[c * m + k] as f32);
                }
            }
            Kind::Sh { sh, centers, y } => {
                let kk = sh.len();
                out.planes.clear();
                out.planes.resize(3 * kk + kk, 0.0);
                let (acc, row) = out.planes.split_at_mut(3 * kk);
                for (i, (l, w)) in out.radiance.iter().zip(&self.solid_angles).enumerate() {
                    let yrow: &[f64] = match y {
                        Some(y) => &y[i * kk..(i + 1) * kk],
                        None => {
                            sh.eval(centers[i], row);
                            row
                        }
                    };
                    let lw = [l[0] * w, l[1] * w, l[2] * w];
                    for (a, &yk) in acc.chunks_exact_mut(3).zip(yrow) {
                        a[0] += lw[0] * yk;
                        a[1] += lw[1] * yk;
                        a[2] += lw[2] * yk;
                    }
                }
                for (mu, a) in out.coefficients.iter_mut().zip(acc.chunks_exact(3)) {
                    *mu = [a[0] as f32, a[1] as f32, a[2] as f32];
                }
            }
            Kind::Pca { weighted } => {
                let radiance = &out.radiance;
                out.coefficients.par_iter_mut().zip(weighted.par_chunks_exact(m)).for_each(
                    |(mu, v)| {
                        let mut acc = [0.0f64; 3];
                        for (l, &vw) in radiance.iter().zip(v) {
                            acc[0] += l[0] * vw;
                            acc[1] += l[1] * vw;
                            acc[2] += l[2] * vw;
                        }
                        *mu = acc.map(|a| a as f32);
                    },
                );
            }
        }
        if let Some((k, c, v)) = out.coefficients.iter().enumerate().find_map(|(k, mu)| {
            mu.iter().position(|v| !v.is_finite()).map(|c| (k, c, mu[c] as f64))
        }) {
            return Err(Error::non_finite(
                format!("lighting coefficient {k} channel {c} (overflows f32)"),
                v,
            ));
        }
        Ok(())
    }

    /// Reconstructs the radiance L̂ᵢ at every texel of the grid from `terms` (terms with the same k add), into
    /// `out` (one RGB value per texel). With every coefficient it returns the sampled radiance to rounding.
    ///
    /// # Errors
    /// [`Error::Argument`] for a wrong `out` length or a term's k out of range.
    pub fn reconstruct(&self, terms: &[Term], out: &mut [[f64; 3]]) -> Result<()> {
        let m = self.grid.texel_count();
        if out.len() != m {
            return Err(Error::argument(format!("{} radiance slots for {m} texels", out.len())));
        }
        self.check_terms(terms)?;
        match &self.kind {
            Kind::Haar(wb) => {
                let weigh = matches!(
                    self.basis,
                    LightingBasis::Haar { weighting: Weighting::Lighting, .. }
                );
                let mut planes = vec![0.0; 3 * m];
                for t in terms {
                    for c in 0..3 {
                        planes[c * m + t.k as usize] += t.weight[c] as f64;
                    }
                }
                for plane in planes.chunks_exact_mut(m) {
                    wb.inverse(plane);
                }
                for (i, o) in out.iter_mut().enumerate() {
                    let scale = if weigh { 1.0 / self.solid_angles[i] } else { 1.0 };
                    *o = std::array::from_fn(|c| planes[c * m + i] * scale);
                }
            }
            Kind::Sh { sh, centers, y } => {
                let kk = sh.len();
                out.par_iter_mut().enumerate().for_each_init(
                    || vec![0.0; kk],
                    |row, (i, o)| {
                        let yrow: &[f64] = match y {
                            Some(y) => &y[i * kk..(i + 1) * kk],
                            None => {
                                sh.eval(centers[i], row);
                                row
                            }
                        };
                        *o = sum_terms(terms, yrow);
                    },
                );
            }
            Kind::Pca { weighted } => {
                out.fill([0.0; 3]);
                for t in terms {
                    let v = &weighted[t.k as usize * m..][..m];
                    for ((o, &vw), w) in out.iter_mut().zip(v).zip(&self.solid_angles) {
                        // vw = vₖ[i]·wᵢ; the reconstruction needs vₖ[i]/wᵢ = vw/wᵢ².
                        let scale = match self.basis {
                            LightingBasis::Pca { weighting: Weighting::Lighting, .. } => {
                                vw / (w * w)
                            }
                            _ => vw,
                        };
                        for (o, &w) in o.iter_mut().zip(&t.weight) {
                            *o += w as f64 * scale;
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// Reconstructs L̂ at the directions of `dense` into `out`: piecewise constant per texel for Haar (the texel
    /// containing each direction), the SH series evaluated at each direction for SH.
    ///
    /// # Errors
    /// As [`LightingTransform::reconstruct`], with `out.len()` the number of dense directions.
    pub fn reconstruct_dense(
        &self,
        terms: &[Term],
        dense: &DenseSet,
        out: &mut [[f64; 3]],
    ) -> Result<()> {
        if out.len() != dense.len() {
            return Err(Error::argument(format!(
                "{} radiance slots for {} directions",
                out.len(),
                dense.len()
            )));
        }
        self.check_terms(terms)?;
        match &self.kind {
            Kind::Haar(_) | Kind::Pca { .. } => {
                let mut grid_values = vec![[0.0; 3]; self.grid.texel_count()];
                self.reconstruct(terms, &mut grid_values)?;
                let texels = dense.texels(&self.grid);
                for (o, &t) in out.iter_mut().zip(texels.iter()) {
                    *o = grid_values[t as usize];
                }
            }
            Kind::Sh { sh, .. } => {
                let kk = sh.len();
                out.par_iter_mut().zip(dense.dirs()).for_each_init(
                    || vec![0.0; kk],
                    |row, (o, &d)| {
                        sh.eval(d, row);
                        *o = sum_terms(terms, row);
                    },
                );
            }
        }
        Ok(())
    }

    fn check_terms(&self, terms: &[Term]) -> Result<()> {
        match terms.iter().find(|t| t.k as usize >= self.len()) {
            Some(t) => {
                Err(Error::argument(format!("term k = {} out of range 0..{}", t.k, self.len())))
            }
            None => Ok(()),
        }
    }
}

fn sum_terms(terms: &[Term], y: &[f64]) -> [f64; 3] {
    let mut acc = [0.0; 3];
    for t in terms {
        let yk = y[t.k as usize];
        for (a, w) in acc.iter_mut().zip(t.weight) {
            *a += w as f64 * yk;
        }
    }
    acc
}

fn first_non_finite(values: &[[f64; 3]]) -> Option<(usize, usize, f64)> {
    values
        .iter()
        .enumerate()
        .find_map(|(i, v)| v.iter().position(|x| !x.is_finite()).map(|c| (i, c, v[c])))
}

/// Samples an environment onto a grid and projects it on a basis, frame after frame: eq. 9 with everything
/// static precomputed. `Sync`: frames can be projected in parallel into separate [`Lighting`] buffers.
///
/// # Examples
/// ```
/// use iai_io::{EnvLayout, EnvMap, Orientation};
/// use relight::{Grid, LightingBasis, Projector, Sampling, Weighting};
/// let sky = EnvMap::from_fn(EnvLayout::LatLong, 128, 64, Orientation::IDENTITY, |d| {
///     let sun = if d[2] > 0.99 { 1e4 } else { 0.0 };
///     [1.0 + sun, 1.0 + sun, 1.2 + sun]
/// })?;
/// let basis = LightingBasis::Haar { grid: Grid::isocube(8)?, weighting: Weighting::Lighting };
/// let projector = Projector::new(&basis, &sky, Sampling::Area)?;
/// let mut lighting = projector.new_lighting();
/// for frame in 0..4 {
///     projector.project_into(frame as f64 * 0.1, &mut lighting)?; // no allocation per frame
/// }
/// assert_eq!(lighting.coefficients().len(), 384);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct Projector {
    sampler: GridSampler,
    transform: LightingTransform,
}

impl Projector {
    /// Prepares projecting `env` on `basis` with `sampling`.
    ///
    /// # Errors
    /// Those of [`LightingTransform::new`] and [`GridSampler::new`].
    pub fn new(basis: &LightingBasis, env: &EnvMap, sampling: Sampling) -> Result<Projector> {
        Projector::from_transform(LightingTransform::new(basis)?, env, sampling)
    }

    /// Prepares projecting `env` with `transform` (on its grid) with `sampling`.
    ///
    /// # Errors
    /// Those of [`GridSampler::new`].
    pub fn from_transform(
        transform: LightingTransform,
        env: &EnvMap,
        sampling: Sampling,
    ) -> Result<Projector> {
        let sampler = GridSampler::new(transform.grid(), env, sampling)?;
        Ok(Projector { sampler, transform })
    }

    /// A projector for the lightmaps described by `header` ([`LightingTransform::for_lmap`]; the only way to
    /// project on a PCA basis).
    ///
    /// # Errors
    /// Those of [`LightingTransform::for_lmap`] and [`Projector::from_transform`].
    pub fn for_lmap(header: &LmapHeader, env: &EnvMap, sampling: Sampling) -> Result<Projector> {
        Projector::from_transform(LightingTransform::for_lmap(header)?, env, sampling)
    }

    /// The transform (for reconstruction and areas).
    pub fn transform(&self) -> &LightingTransform {
        &self.transform
    }

    /// The sampler.
    pub fn sampler(&self) -> &GridSampler {
        &self.sampler
    }

    /// A buffer for [`Projector::project_into`].
    pub fn new_lighting(&self) -> Lighting {
        Lighting::new(&self.transform)
    }

    /// Projects the environment rotated by `rotation` radians about +z (ARCHITECTURE.md's convention) into
    /// `out`.
    ///
    /// # Errors
    /// [`Error::Mismatch`] if `out` is for another basis; [`Error::Argument`] for a non-finite rotation;
    /// [`Error::NonFinite`] as [`LightingTransform::forward`].
    pub fn project_into(&self, rotation: f64, out: &mut Lighting) -> Result<()> {
        self.transform.check_lighting(out)?;
        self.sampler.sample_into(rotation, &mut out.radiance)?;
        out.rotation = rotation;
        self.transform.forward_in_place(out)
    }

    /// [`Projector::project_into`] into a new buffer.
    ///
    /// # Errors
    /// As [`Projector::project_into`].
    pub fn project(&self, rotation: f64) -> Result<Lighting> {
        let mut out = self.new_lighting();
        self.project_into(rotation, &mut out)?;
        Ok(out)
    }
}

/// Projects `env`, rotated by `rotation` radians about +z, on `basis`: the one-shot form of [`Projector`].
///
/// # Errors
/// As [`Projector::new`] and [`Projector::project_into`].
///
/// # Examples
/// ```
/// use iai_io::{EnvLayout, EnvMap, Orientation};
/// use relight::{Grid, LightingBasis, Sampling, Weighting, project_lighting};
/// let sky = EnvMap::from_fn(EnvLayout::LatLong, 64, 32, Orientation::IDENTITY, |_| [2.0; 3])?;
/// let basis = LightingBasis::Haar { grid: Grid::cubemap(4)?, weighting: Weighting::Lighting };
/// let lighting = project_lighting(&basis, &sky, 0.0, Sampling::Area)?;
/// // The scaling coefficient of a face is the face's sum of L·ΔΩ over N: 2 · (4π/6) / 4.
/// let mu0 = lighting.coefficients()[0][0] as f64;
/// assert!((mu0 - 2.0 * (4.0 * std::f64::consts::PI / 6.0) / 4.0).abs() < 1e-5);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn project_lighting(
    basis: &LightingBasis,
    env: &EnvMap,
    rotation: f64,
    sampling: Sampling,
) -> Result<Lighting> {
    Projector::new(basis, env, sampling)?.project(rotation)
}

#[cfg(test)]
mod tests;
