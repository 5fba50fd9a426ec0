//! What a `cargo xtask paper` run does: the scale, the coefficient counts, the frames and where files go.

use std::path::{Path, PathBuf};

use capture::{CaptureConfig, Scale};
use relight::Sampling;

/// The two sequences of Figs. 13–15.
pub(crate) const SEQUENCES: [&str; 2] = ["grace", "stpeter"];

/// The two scenes.
pub(crate) const SCENES: [&str; 2] = ["teapot", "bunny"];

/// A setting's display name: `TEAPOT / GRACE (studio)`.
pub(crate) fn setting_name(scene: &str, lighting: &str) -> String {
    let stand_in = match lighting {
        "grace" => "GRACE (studio)",
        "stpeter" => "ST. PETER (courtyard)",
        other => other,
    };
    format!("{} / {stand_in}", scene.to_uppercase())
}

/// The coefficient counts of Figs. 13 and 14: 10, 20, …, 200, then 400 and 1000.
pub(crate) const PAPER_COUNTS: [usize; 22] = [
    10, 20, 30, 40, 50, 60, 70, 80, 90, 100, 110, 120, 130, 140, 150, 160, 170, 180, 190, 200, 400,
    1000,
];

/// The coefficient counts of the image figures (Figs. 1, 16–18).
pub(crate) const FIGURE_COUNTS: [usize; 4] = [49, 60, 100, 200];

/// The counts of the run-time experiment (a subset of [`PAPER_COUNTS`], so each point's error is Fig. 14's).
pub(crate) const PARETO_COUNTS: [usize; 6] = [10, 50, 100, 200, 400, 1000];

/// The paper's table (Section IV): coefficients IsoSW needs for CSW's error at 100 and at 200 coefficients,
/// for TEAPOT/GRACE, TEAPOT/ST. PETER, BUNNY/GRACE, BUNNY/ST. PETER.
pub(crate) const PAPER_TABLE: [(&str, &str, usize, usize); 4] = [
    ("teapot", "grace", 70, 150),
    ("teapot", "stpeter", 80, 180),
    ("bunny", "grace", 75, 190),
    ("bunny", "stpeter", 75, 180),
];

/// The clustered-PCA set of a run: C clusters of K components, at most `iterations` reassignments.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct CpcaConfig {
    /// The clusters C.
    pub(crate) clusters: u32,
    /// The components K of each cluster.
    pub(crate) rank: u32,
    /// The most reassignment rounds after the k-means start (`relight::PcaOptions::cluster_iterations`).
    pub(crate) iterations: u32,
}

impl CpcaConfig {
    /// The set's components C·K (its lightmaps).
    pub(crate) fn components(self) -> u32 {
        self.clusters * self.rank
    }
}

/// One `cargo xtask paper` run.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct PaperConfig {
    /// The preset scale.
    pub(crate) scale: Scale,
    /// The datasets to capture or reuse.
    pub(crate) capture: CaptureConfig,
    /// The report folder (`target/paper`): `report.md`, plots, `results.csv`, `params.json`, `figures/`.
    pub(crate) out_dir: PathBuf,
    /// The lightmap cache (`target/paper/lmap`).
    pub(crate) lmap_dir: PathBuf,
    /// Rebuild captures and lightmaps even if cached ones exist.
    pub(crate) fresh: bool,
    /// The main grid resolution N (32; M = 6N² = 6144).
    pub(crate) n: u32,
    /// The finer grid of the discretisation-floor experiment (64), TEAPOT only.
    pub(crate) n_fine: u32,
    /// The highest SH degree (19: 400 coefficients); SH is built on the isocube quadrature of resolution `n`.
    pub(crate) sh_order: u32,
    /// The rank K of the PCA set (the isocube at N): its first K' ≤ K components are relit at every count up
    /// to K, so one factorisation serves every budget.
    pub(crate) pca_rank: u32,
    /// Clustered PCA (Sloan et al. 2003, `relight build --basis cpca:C:K`) of the isocube at N: the clusters C,
    /// the components K per cluster and the most reassignments of pixels between clusters (after the k-means
    /// start). One set of C·K components sorted by σ serves every count up to C·K, as for PCA.
    pub(crate) cpca: CpcaConfig,
    /// Coefficient counts of Figs. 13 and 14 (those below M are used; M itself is the brute-force point).
    pub(crate) counts: Vec<usize>,
    /// Image errors (Figs. 14, 15) are measured on frames 0, stride, 2·stride, … of each sequence.
    pub(crate) frame_stride: usize,
    /// Image errors of the fine-N sets use frames 0, stride, … (a multiple of `frame_stride`).
    pub(crate) fine_frame_stride: usize,
    /// Lighting errors (Fig. 13) are measured on frames 0, stride, … of each sequence.
    pub(crate) lighting_frame_stride: usize,
    /// Frames timed per method and count (median), spread evenly over the sequence.
    pub(crate) timing_frames: usize,
    /// Frames timed for brute force (median).
    pub(crate) brute_timing_frames: usize,
    /// Directions of the common dense set of eq. 15 (spherical Fibonacci).
    pub(crate) dense_lighting: usize,
    /// How the environment is sampled on the grid.
    pub(crate) sampling: Sampling,
    /// Whether the area and magnitude schemes skip all-zero lightmaps (the `Relighter` default).
    pub(crate) skip_zero_lightmaps: bool,
}

impl PaperConfig {
    /// The preset of `scale` for the repository at `repo_root`, writing into `<repo>/target/paper`.
    pub(crate) fn new(scale: Scale, repo_root: &Path) -> PaperConfig {
        let out_dir = repo_root.join("target").join("paper");
        let capture = CaptureConfig::new(scale, repo_root);
        let (n, n_fine, sh_order, frame_stride, fine_frame_stride, lighting_frame_stride) =
            match scale {
                Scale::Quick => (32, 64, 19, 4, 8, 2),
                Scale::Full => (32, 64, 19, 1, 1, 1),
                Scale::Smoke => (4, 8, 3, 1, 1, 1),
            };
        let (timing_frames, dense) = match scale {
            Scale::Quick => (15, 20_480),
            Scale::Full => (31, 81_920),
            Scale::Smoke => (2, 2048),
        };
        PaperConfig {
            scale,
            capture,
            lmap_dir: out_dir.join("lmap"),
            out_dir,
            fresh: false,
            n,
            n_fine,
            sh_order,
            // The largest wavelet budget of the run-time experiment below 1000; a build's cost grows with K.
            pca_rank: if scale == Scale::Smoke { 24 } else { 400 },
            // As many components as the PCA set (so their largest counts match), in 8 clusters; one
            // reassignment round, since the k-means start leaves little for more to gain (relight/README.md,
            // "Clustered PCA") and each round is another pass over the `.iai`.
            cpca: match scale {
                Scale::Smoke => CpcaConfig { clusters: 2, rank: 12, iterations: 1 },
                Scale::Quick | Scale::Full => CpcaConfig { clusters: 8, rank: 50, iterations: 1 },
            },
            counts: PAPER_COUNTS.to_vec(),
            frame_stride,
            fine_frame_stride,
            lighting_frame_stride,
            timing_frames,
            brute_timing_frames: if scale == Scale::Smoke { 1 } else { 3 },
            dense_lighting: dense,
            sampling: Sampling::Area,
            skip_zero_lightmaps: true,
        }
    }

    /// Everything under `dir` instead of `target/paper` (captures in `dir/data`, lightmaps in `dir/lmap`).
    pub(crate) fn with_out_dir(mut self, dir: &Path) -> PaperConfig {
        self.out_dir = dir.to_path_buf();
        self.lmap_dir = dir.join("lmap");
        self.capture.out_dir = dir.join("data");
        self
    }

    /// M = 6N² of the main grid.
    pub(crate) fn coefficient_count(&self) -> usize {
        6 * (self.n as usize).pow(2)
    }

    /// The counts of Figs. 13–14 that are below `m`.
    pub(crate) fn counts_below(&self, m: usize) -> Vec<usize> {
        self.counts.iter().copied().filter(|&c| c < m).collect()
    }

    /// The PCA counts of a rank-`k` set: the counts of Figs. 13–14 below `k`, then `k` itself.
    pub(crate) fn pca_counts(&self, k: usize) -> Vec<usize> {
        let mut counts = self.counts_below(k);
        counts.push(k);
        counts
    }

    /// SH coefficient counts (l + 1)² for l = 0..=order.
    pub(crate) fn sh_counts(&self) -> Vec<usize> {
        (0..=self.sh_order as usize).map(|l| (l + 1) * (l + 1)).collect()
    }

    /// The frames of a `t`-frame sequence measured with `stride`.
    pub(crate) fn frames(t: usize, stride: usize) -> Vec<usize> {
        (0..t).step_by(stride.max(1)).collect()
    }

    /// The count of Fig. 15: 100, or the largest measured count below it.
    pub(crate) fn per_frame_count(&self) -> usize {
        let m = self.coefficient_count();
        self.counts_below(m).into_iter().filter(|&c| c <= 100).max().unwrap_or(1)
    }

    /// `count` frames spread evenly over a `t`-frame sequence.
    pub(crate) fn spread_frames(t: usize, count: usize) -> Vec<usize> {
        let count = count.clamp(1, t.max(1));
        (0..count).map(|i| i * t / count).collect()
    }
}
