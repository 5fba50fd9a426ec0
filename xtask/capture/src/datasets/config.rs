//! What `cargo xtask capture` makes: the [`CaptureConfig`] of a run, its preset [`Scale`]s, and the constants that
//! enter every cache key.

use std::path::{Path, PathBuf};

use anyhow::{Context, ensure as check};
use relight::{Grid, GridKind};

use crate::directions::DENSE_FULL;
use crate::env::{DEFAULT_CELL_SAMPLES, EnvSpec, Sequence};
use crate::importance::Importance;
use crate::mesh::UpAxis;
use crate::scene::{SceneKind, TEAPOT_TESSELLATION};

/// Bumped whenever the capture code changes the bytes it writes for the same parameters; part of every key.
pub(crate) const CAPTURE_VERSION: u32 = 1;

/// The paper's sequence length and step (T = 120 frames, 3° a frame: one full turn at 360°).
pub(crate) const PAPER_FRAMES: usize = 120;

/// The paper's rotation per frame in degrees.
pub(crate) const PAPER_STEP_DEG: f64 = 3.0;

/// The shipped map standing in for the paper's GRACE (compact bright lights): `studio`.
pub(crate) const GRACE_MAP: &str = "studio";

/// The shipped map standing in for the paper's ST. PETER (broad lighting): `courtyard`.
pub(crate) const STPETER_MAP: &str = "courtyard";

/// Width of the lat-long previews of the maps (part of the environment folder's key).
pub(crate) const PREVIEW_WIDTH: u32 = 256;

/// The placement sequences of the area light (the fair test of Fig. 18): the disc at the equator and at the
/// latitude of the cube's corners, atan(1/√2), each turned through 16 longitudes 22.5° apart. Together they put
/// it on cube-face centres (equator, φ = 0° mod 90°), cube edges (equator, φ = 45° mod 90°), cube corners (corner
/// latitude, φ = 45° mod 90°) and 26 positions between.
pub const PLACEMENT_SEQUENCES: [(&str, f64); 2] =
    [("place-equator", 0.0), ("place-corner", 35.264_389_682_754_654)];

/// Frames and step of the placement sequences.
pub(crate) const PLACEMENT_FRAMES: usize = 16;
pub(crate) const PLACEMENT_STEP_DEG: f64 = 22.5;

/// The refinement of the run's controls (`None` would be the uniform spherical-Fibonacci lattice): the nested,
/// importance-sampled partition, measured closer to a 16× denser uniform control than the uniform lattice of the
/// same D at small sizes (xtask/README.md) and in every run by the convergence check. It costs about twice the
/// uniform control's capture time, once (controls are cached).
pub(crate) const RUN_IMPORTANCE: Option<Importance> = Some(Importance::DEFAULT);

/// One IAI to capture.
#[derive(Clone, Debug, PartialEq)]
pub struct IaiSpec {
    /// The scene.
    pub scene: SceneKind,
    /// The light-direction grid (mapping and N).
    pub grid: Grid,
}

/// The control images of one scene: every frame of every lighting of the configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct ControlSpec {
    /// The scene.
    pub scene: SceneKind,
    /// Number of spherical-Fibonacci directions D (or, refined, the directions its base partition stands in for).
    pub dense: usize,
    /// Whether and how a rotated isocube partition's bright cells are refined (`None`: the uniform lattice).
    pub importance: Option<Importance>,
}

/// What [`ensure`] makes.
#[derive(Clone, Debug, PartialEq)]
pub struct CaptureConfig {
    /// The repository's `data/` (meshes, environment maps).
    pub data_dir: PathBuf,
    /// Where the dataset folders go.
    pub out_dir: PathBuf,
    /// Image width and height in pixels.
    pub resolution: u32,
    /// The IAIs.
    pub iais: Vec<IaiSpec>,
    /// The control sets.
    pub controls: Vec<ControlSpec>,
    /// The lightings: sequences and stills (a still is a one-frame sequence).
    pub lightings: Vec<Sequence>,
    /// Samples per dense direction for the cell-averaged radiance.
    pub cell_samples: usize,
    /// Rebuild every dataset even if it exists.
    pub fresh: bool,
}

/// The preset scales.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scale {
    /// 128², controls at D = 20,480 (81,920 for the N = 64 scene), T = 120: `cargo xtask capture --quick`.
    Quick,
    /// 256², D = 81,920, T = 120: the paper's scale.
    Full,
    /// 16², N = 4 and 8, D = 2048, T = 3: the pipeline smoke test.
    Smoke,
}

/// The scene captured at N = 64 as well as N = 32: TEAPOT, whose glossy lobe makes its transport vary fastest
/// with the light direction, so its discretisation floor at N = 32 is the largest of the two scenes.
pub(crate) fn n64_scene() -> SceneKind {
    SceneKind::Teapot { tessellation: TEAPOT_TESSELLATION }
}

impl CaptureConfig {
    /// The default output directory: `<repo>/target/paper/data`.
    pub fn default_out_dir(repo_root: &Path) -> PathBuf {
        repo_root.join("target").join("paper").join("data")
    }

    /// The configuration of a preset scale for the repository at `repo_root` (output in
    /// [`CaptureConfig::default_out_dir`]).
    pub fn new(scale: Scale, repo_root: &Path) -> Self {
        let teapot = n64_scene();
        let scenes = [teapot.clone(), SceneKind::Bunny];
        // The preset resolutions (4, 8, 32, 64) are valid for both mappings.
        let grids = |n: u32| GridKind::ALL.map(|k| Grid::new(k, n).expect("a preset resolution"));
        let sequences = |frames: usize, step_deg: f64, placement_frames: usize| {
            let placements = PLACEMENT_SEQUENCES.map(|(name, latitude_deg)| Sequence {
                name: name.into(),
                env: EnvSpec::LatitudeDisc { latitude_deg },
                frames: placement_frames,
                step_deg: PLACEMENT_STEP_DEG,
            });
            let mut all = vec![
                Sequence {
                    name: "grace".into(),
                    env: EnvSpec::shipped(GRACE_MAP),
                    frames,
                    step_deg,
                },
                Sequence {
                    name: "stpeter".into(),
                    env: EnvSpec::shipped(STPETER_MAP),
                    frames,
                    step_deg,
                },
                Sequence::still(EnvSpec::ZenithDisc),
                Sequence::still(EnvSpec::FaceDisc),
            ];
            all.extend(placements);
            all
        };
        let (resolution, n, n_fine, dense, dense_fine, lightings, cell_samples) = match scale {
            // Both controls at the paper's 81,920: the N = 64 grid has 24,576 directions (more than 20,480),
            // and the report's triangulation check found BUNNY's 20,480-direction control error at about a
            // third of its N = 32 floors.
            Scale::Quick => (
                128,
                32,
                64,
                DENSE_FULL,
                DENSE_FULL,
                sequences(PAPER_FRAMES, PAPER_STEP_DEG, PLACEMENT_FRAMES),
                DEFAULT_CELL_SAMPLES,
            ),
            Scale::Full => (
                256,
                32,
                64,
                DENSE_FULL,
                DENSE_FULL,
                sequences(PAPER_FRAMES, PAPER_STEP_DEG, PLACEMENT_FRAMES),
                DEFAULT_CELL_SAMPLES,
            ),
            Scale::Smoke => (16, 4, 8, 2048, 2048, sequences(3, 30.0, 3), 4),
        };
        let teapot =
            if scale == Scale::Smoke { SceneKind::Teapot { tessellation: 4 } } else { teapot };
        let scenes =
            if scale == Scale::Smoke { [teapot.clone(), SceneKind::Bunny] } else { scenes };
        let mut iais: Vec<IaiSpec> = scenes
            .iter()
            .flat_map(|s| grids(n).map(|grid| IaiSpec { scene: s.clone(), grid }))
            .collect();
        iais.extend(grids(n_fine).map(|grid| IaiSpec { scene: teapot.clone(), grid }));
        let controls = vec![
            ControlSpec { scene: teapot, dense: dense_fine, importance: RUN_IMPORTANCE },
            ControlSpec { scene: SceneKind::Bunny, dense, importance: RUN_IMPORTANCE },
        ];
        Self {
            data_dir: repo_root.join("data"),
            out_dir: Self::default_out_dir(repo_root),
            resolution,
            iais,
            controls,
            lightings,
            cell_samples,
            fresh: false,
        }
    }

    /// The same datasets for a user mesh instead of TEAPOT and BUNNY: IAIs on both grids at `n`, one control set
    /// of `dense` directions.
    ///
    /// # Errors
    /// If `n` is not a resolution of the mappings.
    pub fn with_mesh(
        mut self,
        path: PathBuf,
        up: UpAxis,
        n: u32,
        dense: usize,
    ) -> anyhow::Result<Self> {
        let scene = SceneKind::Obj { path, up };
        self.iais = GridKind::ALL
            .iter()
            .map(|&k| Ok(IaiSpec { scene: scene.clone(), grid: Grid::new(k, n)? }))
            .collect::<anyhow::Result<_>>()?;
        self.controls = vec![ControlSpec { scene, dense, importance: RUN_IMPORTANCE }];
        Ok(self)
    }

    pub(crate) fn validate(&self) -> anyhow::Result<()> {
        check!(
            (1..=4096).contains(&self.resolution),
            "resolution {} out of 1..=4096",
            self.resolution
        );
        check!(self.cell_samples >= 1, "cell samples must be at least 1");
        let mut names = std::collections::BTreeSet::new();
        for l in &self.lightings {
            check!(l.frames >= 1, "lighting {} has no frames", l.name);
            check!(l.step_deg.is_finite(), "lighting {} has a non-finite step", l.name);
            check!(
                !l.name.is_empty()
                    && l.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_'),
                "lighting name {:?} must be ASCII letters, digits, - or _",
                l.name
            );
            check!(names.insert(l.name.clone()), "lighting name {} used twice", l.name);
            if let EnvSpec::Shipped { name } = &l.env {
                check!(
                    !name.is_empty()
                        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_'),
                    "shipped map name {name:?} must be a file stem in data/env"
                );
            }
        }
        for c in &self.controls {
            check!(c.dense >= 2, "control of {:?}: D = {} is too small", c.scene, c.dense);
            if let Some(i) = &c.importance {
                i.validate().with_context(|| format!("control of {:?}", c.scene))?;
            }
            check!(!self.lightings.is_empty(), "controls need at least one lighting");
        }
        Ok(())
    }
}
