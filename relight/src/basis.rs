//! The spherical Haar wavelet basis: `haar2d` on each face of a grid (six, or the octahedral square's one), with
//! the spherical area of every basis function.

use haar2d::{Haar2d, Kind, Sample, Support};
use iai_io::Basis;

use crate::error::{Error, Result};
use crate::grid::{Grid, SphereGrid};

/// The Haar basis of a grid (IsoSW on the isocube, CSW on the cube map, and on the octahedral square's one face):
/// the nonstandard 2D Haar transform of `haar2d` on each face, coefficient index k = face·N² + row·N + column in the Mallat layout of each face
/// (haar2d's x = column = the mappings' i, y = row = j).
///
/// Holds, computed once, each texel's solid angle ΔΩᵢ and each basis function's spherical area
///
/// ```math
/// A_k = \sum_{i \in \operatorname{supp} \psi_k} \Delta\Omega_i \quad \text{(eq. 12)},
/// ```
///
/// summed in f64 by quadtree (pairwise) so the scaling function's area is the face's solid angle to a few ulps,
/// and the areas of each level's supports add up to 4π.
/// Levels count from the coarsest (haar2d's convention): level j has supports of side N >> j, `None` is the
/// scaling function.
///
/// The transform is orthonormal over texels, so with lighting weighted by ΔΩ (see
/// [`Weighting`](crate::Weighting)) the full dot product Σₖ λₖ μₖ is the quadrature Σᵢ Pᵢ Lᵢ ΔΩᵢ exactly.
///
/// # Examples
/// ```
/// use relight::{Grid, WaveletBasis};
/// let basis = WaveletBasis::new(Grid::cubemap(8)?)?;
/// assert_eq!(basis.len(), 384);
/// let k = 2 * 64 + 0; // the scaling function of face 2
/// assert_eq!((basis.face(k), basis.level(k)), (2, None));
/// assert!((basis.area(k) - 4.0 * std::f64::consts::PI / 6.0).abs() < 1e-12);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct WaveletBasis {
    grid: Grid,
    haar: Haar2d,
    solid_angles: Vec<f64>,
    areas: Vec<f64>,
}

impl WaveletBasis {
    /// The Haar basis on `grid`.
    ///
    /// # Errors
    /// [`Error::Resolution`] unless N is a power of two.
    pub fn new(grid: Grid) -> Result<WaveletBasis> {
        let n = grid.n();
        let haar = Haar2d::new(n as usize)
            .map_err(|_| Error::Resolution { n, reason: "the Haar basis needs a power of two" })?;
        let solid_angles = grid.solid_angles();
        let areas = support_areas(&haar, &solid_angles);
        Ok(WaveletBasis { grid, haar, solid_angles, areas })
    }

    /// The basis an `.lmap` of Haar basis `basis` uses.
    ///
    /// # Errors
    /// [`Error::Unsupported`] for SH and PCA; otherwise as [`WaveletBasis::new`].
    pub fn from_basis(basis: Basis) -> Result<WaveletBasis> {
        let grid = match basis {
            Basis::IsoHaar { n } => Grid::isocube(n)?,
            Basis::CubeHaar { n } => Grid::cubemap(n)?,
            Basis::OctaHaar { n } => Grid::octahedral(n)?,
            Basis::HealpixHaar { nside } => Grid::healpix(nside)?,
            Basis::Sh { .. } => {
                return Err(Error::Unsupported { what: "SH is not a wavelet basis".into() });
            }
            Basis::Pca { .. } => {
                return Err(Error::Unsupported { what: "PCA is not a wavelet basis".into() });
            }
        };
        WaveletBasis::new(grid)
    }

    /// The grid.
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// The `.lmap` name of this basis.
    pub fn basis(&self) -> Basis {
        self.grid.basis()
    }

    /// The per-face transform.
    pub fn haar(&self) -> Haar2d {
        self.haar
    }

    /// N.
    pub fn n(&self) -> usize {
        self.haar.n()
    }

    /// The number of coefficients M = F·N² (F faces).
    pub fn len(&self) -> usize {
        self.areas.len()
    }

    /// Always `false`: a basis has at least one function.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The face (0..F) of coefficient `k`.
    ///
    /// # Panics
    /// If `k >= len()`.
    pub fn face(&self, k: usize) -> u8 {
        assert!(k < self.len(), "coefficient {k} out of range 0..{}", self.len());
        (k / self.haar.face_len()) as u8
    }

    /// The level of coefficient `k` (0 = coarsest detail, log₂N − 1 = finest), `None` for a face's scaling
    /// function.
    ///
    /// # Panics
    /// If `k >= len()`.
    pub fn level(&self, k: usize) -> Option<u32> {
        self.haar.level(self.local(k))
    }

    /// The kind of coefficient `k` (scaling or detail orientation).
    ///
    /// # Panics
    /// If `k >= len()`.
    pub fn kind(&self, k: usize) -> Kind {
        self.haar.kind(self.local(k))
    }

    /// The texels of coefficient `k`'s face where its basis function is non-zero (columns `x`, rows `y`).
    ///
    /// # Panics
    /// If `k >= len()`.
    pub fn support(&self, k: usize) -> Support {
        self.haar.support(self.local(k))
    }

    /// The texel indices (grid numbering) of coefficient `k`'s support.
    ///
    /// # Panics
    /// If `k >= len()`.
    pub fn support_texels(&self, k: usize) -> impl Iterator<Item = usize> + use<> {
        let n = self.n();
        let base = self.face(k) as usize * n * n;
        self.support(k).texels().map(move |(x, y)| base + y * n + x)
    }

    /// The spherical area A_k of coefficient `k`'s support in steradians.
    ///
    /// # Panics
    /// If `k >= len()`.
    pub fn area(&self, k: usize) -> f64 {
        self.areas[k]
    }

    /// A_k for every k.
    pub fn areas(&self) -> &[f64] {
        &self.areas
    }

    /// ΔΩᵢ for every texel i.
    pub fn solid_angles(&self) -> &[f64] {
        &self.solid_angles
    }

    /// The value of basis function `k` at texel `texel` (grid numbering): ±1/S or 0, S the support's side.
    /// The matrix form of the transform, for oracles.
    ///
    /// # Panics
    /// If `k` or `texel` is out of range.
    pub fn value(&self, k: usize, texel: usize) -> f64 {
        let n = self.n();
        assert!(texel < self.len(), "texel {texel} out of range 0..{}", self.len());
        if texel / (n * n) != self.face(k) as usize {
            return 0.0;
        }
        let local = texel % (n * n);
        self.haar.basis_value(self.local(k), local % n, local / n)
    }

    /// Transforms M texel values (grid order) into M coefficients in place: F faces of `haar2d`'s forward
    /// transform.
    ///
    /// # Panics
    /// If `values.len()` is not a multiple of M (several M-vectors back to back are transformed one by one).
    pub fn forward<T: Sample>(&self, values: &mut [T]) {
        assert!(
            values.len().is_multiple_of(self.len()),
            "{} values for M = {}",
            values.len(),
            self.len()
        );
        self.haar.forward_batch(values);
    }

    /// The inverse of [`WaveletBasis::forward`].
    ///
    /// # Panics
    /// As [`WaveletBasis::forward`].
    pub fn inverse<T: Sample>(&self, values: &mut [T]) {
        assert!(
            values.len().is_multiple_of(self.len()),
            "{} values for M = {}",
            values.len(),
            self.len()
        );
        self.haar.inverse_batch(values);
    }

    fn local(&self, k: usize) -> usize {
        assert!(k < self.len(), "coefficient {k} out of range 0..{}", self.len());
        k % self.haar.face_len()
    }
}

/// A_k for every coefficient: a quadtree of block sums per face (pairwise summation), read off per support.
fn support_areas(haar: &Haar2d, solid_angles: &[f64]) -> Vec<f64> {
    let n = haar.n();
    let face_len = n * n;
    let mut areas = vec![0.0; solid_angles.len()];
    for (omega, area) in solid_angles.chunks_exact(face_len).zip(areas.chunks_exact_mut(face_len)) {
        // pyramid[s] holds block sums for blocks of side s (s = 1, 2, 4, …, n), row-major, (n/s)² entries.
        let mut pyramid: Vec<Vec<f64>> = vec![omega.to_vec()];
        let mut side = 1;
        while side < n {
            let prev = pyramid.last().expect("non-empty pyramid");
            let m = n / side;
            let h = m / 2;
            let mut next = vec![0.0; h * h];
            for y in 0..h {
                for x in 0..h {
                    let a = prev[2 * y * m + 2 * x] + prev[2 * y * m + 2 * x + 1];
                    let b = prev[(2 * y + 1) * m + 2 * x] + prev[(2 * y + 1) * m + 2 * x + 1];
                    next[y * h + x] = a + b;
                }
            }
            pyramid.push(next);
            side *= 2;
        }
        for (k, a) in area.iter_mut().enumerate() {
            let s = haar.support(k);
            let level = s.size.trailing_zeros() as usize;
            let m = n / s.size;
            *a = pyramid[level][(s.y / s.size) * m + s.x / s.size];
        }
    }
    areas
}

#[cfg(test)]
mod tests;
