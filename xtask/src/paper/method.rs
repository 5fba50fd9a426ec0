//! The methods the paper compares, and the one place that says what each is built on: the `.lmap` basis
//! (`iai_io::Basis`), the lighting basis (`relight::LightingBasis`), the capture grid (`relight::GridKind`) and,
//! for the wavelets, the selection schemes (`relight::Priority`) with the names the report and `results.csv` give
//! them.

use iai_io::Basis;
use relight::{Grid, GridKind, LightingBasis, Priority, Weighting};

use super::config::PaperConfig;

/// A relighting method of the comparison.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Method {
    /// Isocube spherical wavelets (the seed paper): Haar on the isocube.
    IsoSw,
    /// Cube-map spherical wavelets (Ng et al. 2003): Haar on the cube map.
    Csw,
    /// Spherical harmonics, the low-frequency baseline, on the isocube's quadrature.
    Sh,
    /// PCA eigen-images of the isocube transport (Ho, Wong & Leung 2005): one set at the largest rank K, relit
    /// by its first K' ≤ K components, the exact rank-K' truncation.
    Pca,
    /// Clustered PCA of the isocube transport (Sloan, Hall, Hart & Snyder 2003): the pixels in C clusters of K
    /// components each, one set of C·K components sorted by σ, relit by its first K' like PCA.
    Cpca,
    /// Brute force, eq. 3 over every light of a grid.
    BruteForce,
}

impl Method {
    /// Every method, in the order of `results.csv`'s labels.
    pub(crate) const ALL: [Method; 6] =
        [Method::IsoSw, Method::Csw, Method::Sh, Method::Pca, Method::Cpca, Method::BruteForce];

    /// The methods with lightmaps, in the order their sets are built and measured.
    pub(crate) const LIGHTMAPS: [Method; 3] = [Method::IsoSw, Method::Csw, Method::Sh];

    /// The name in legends, tables and `results.csv`: `IsoSW`, `CSW`, `SH`, `PCA`, `CPCA`, `brute force`.
    pub(crate) fn label(self) -> &'static str {
        match self {
            Method::IsoSw => "IsoSW",
            Method::Csw => "CSW",
            Method::Sh => "SH",
            Method::Pca => "PCA",
            Method::Cpca => "CPCA",
            Method::BruteForce => "brute force",
        }
    }

    /// Whether the method's set holds every light of its grid (Haar: IsoSW, CSW), so its all-terms relight is
    /// brute force (the grid's floor) and its frames select terms by a priority.
    pub(crate) fn is_wavelet(self) -> bool {
        matches!(self, Method::IsoSw | Method::Csw)
    }

    /// Whether the method's set is eigen-images relit by its first K' components (PCA, CPCA): its frames project
    /// only those K' light vectors, and its stored bytes grow with K'.
    pub(crate) fn is_pca(self) -> bool {
        matches!(self, Method::Pca | Method::Cpca)
    }

    /// The wavelet method on a grid of the paper: IsoSW on the isocube, CSW on the cube map.
    ///
    /// # Panics
    /// For the octahedral square and HEALPix, which the paper's experiments (over `GridKind::ALL`) do not use.
    pub(crate) fn wavelets_on(kind: GridKind) -> Method {
        match kind {
            GridKind::Isocube => Method::IsoSw,
            GridKind::Cubemap => Method::Csw,
            GridKind::Octahedral | GridKind::Healpix => {
                panic!("the paper has no method on the octahedral square or HEALPix")
            }
        }
    }

    /// The grid the method's lightmaps are built from (the IAI's grid): the isocube for IsoSW, SH (SH
    /// integrates on the isocube's equal-area quadrature), PCA and CPCA, the cube map for CSW; `None` for brute
    /// force, which runs on either.
    pub(crate) fn grid_kind(self) -> Option<GridKind> {
        match self {
            Method::IsoSw | Method::Sh | Method::Pca | Method::Cpca => Some(GridKind::Isocube),
            Method::Csw => Some(GridKind::Cubemap),
            Method::BruteForce => None,
        }
    }

    /// The report's name of the method's grid: `isocube` or `cube map` (brute force: `either grid`).
    pub(crate) fn grid_name(self) -> &'static str {
        match self.grid_kind() {
            Some(GridKind::Isocube) => "isocube",
            Some(GridKind::Cubemap) => "cube map",
            Some(GridKind::Octahedral) => "octahedral square",
            Some(GridKind::Healpix) => "HEALPix grid",
            None => "either grid",
        }
    }

    /// The basis the method's set is built with at grid resolution `n` (SH up to the configured degree, PCA of
    /// the configured rank; CPCA as a PCA basis of the configured K per cluster, whose file's header then says
    /// C·K with the clusters in `relight::PcaOptions::clusters`); `None` for brute force, which has no
    /// lightmaps.
    pub(crate) fn basis(self, n: u32, cfg: &PaperConfig) -> Option<Basis> {
        let pca = |rank| Some(Basis::Pca { grid: iai_io::PcaGrid::Isocube, n, rank });
        match self {
            Method::IsoSw => Some(Basis::IsoHaar { n }),
            Method::Csw => Some(Basis::CubeHaar { n }),
            Method::Sh => Some(Basis::Sh { order: cfg.sh_order }),
            Method::Pca => pca(cfg.pca_rank),
            Method::Cpca => pca(cfg.cpca.rank),
            Method::BruteForce => None,
        }
    }

    /// The name of the method's set in file names, stage names and the report: [`basis_label`], except that a
    /// clustered-PCA set (a PCA basis) is `cpca<C>x<K>`.
    pub(crate) fn set_label(self, basis: Basis, cfg: &PaperConfig) -> String {
        match self {
            Method::Cpca => format!("cpca{}x{}", cfg.cpca.clusters, cfg.cpca.rank),
            _ => basis_label(basis),
        }
    }

    /// The lighting basis of the method at grid resolution `n`: Haar on its grid with ΔΩ on the lighting (Ng et
    /// al.'s weighting, which its lightmaps use too), SH up to degree `sh_order` on the isocube's quadrature;
    /// `None` for brute force, PCA and CPCA (whose light vectors only their `.lmap` holds).
    ///
    /// # Errors
    /// If `n` is not a resolution of the mappings.
    pub(crate) fn lighting_basis(
        self,
        n: u32,
        sh_order: u32,
    ) -> relight::Result<Option<LightingBasis>> {
        let Some(kind) = self.grid_kind().filter(|_| !self.is_pca()) else { return Ok(None) };
        let grid = Grid::new(kind, n)?;
        Ok(Some(match self {
            Method::Sh => LightingBasis::Sh { order: sh_order, quadrature: grid },
            _ => LightingBasis::Haar { grid, weighting: Weighting::Lighting },
        }))
    }
}

/// A basis as lightmap file names and the report name it: `isohaar`, `cubehaar`, `sh19`.
pub(crate) fn basis_label(basis: Basis) -> String {
    match basis {
        Basis::IsoHaar { .. } => GridKind::Isocube.basis_name().to_owned(),
        Basis::CubeHaar { .. } => GridKind::Cubemap.basis_name().to_owned(),
        Basis::OctaHaar { .. } => GridKind::Octahedral.basis_name().to_owned(),
        Basis::HealpixHaar { .. } => GridKind::Healpix.basis_name().to_owned(),
        Basis::Sh { order } => format!("sh{order}"),
        Basis::Pca { rank, .. } => format!("pca{rank}"),
    }
}

/// A selection scheme as the report and `results.csv` name it: `area-weighted` (the paper's), `magnitude`,
/// `transport-weighted`.
pub(crate) fn scheme_label(priority: Priority) -> &'static str {
    match priority {
        Priority::Area => "area-weighted",
        Priority::Magnitude => "magnitude",
        Priority::Transport => "transport-weighted",
    }
}
