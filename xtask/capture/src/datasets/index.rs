//! What a run made and where: the handles the experiments use, [`Datasets`] and one per dataset.

use std::path::{Path, PathBuf};

use anyhow::{Context, ensure as check};
use iai_io::{EnvMap, EnvMapOptions, Mask, PictureOptions};
use relight::Grid;

use crate::env::{self, Sequence};

/// One captured IAI.
#[derive(Clone, Debug, PartialEq)]
pub struct IaiDataset {
    /// The scene's name (`teapot`, `bunny`, the OBJ's stem).
    pub scene: String,
    /// The grid (mapping and N).
    pub grid: Grid,
    /// The `.iai` file.
    pub path: PathBuf,
    /// Its dataset folder (with `manifest.json`).
    pub dir: PathBuf,
    /// Whether it was reused from an earlier run.
    pub cached: bool,
}

/// One lighting as the experiments need it: which map, read how, turned by how much in each frame.
#[derive(Clone, Debug, PartialEq)]
pub struct LightingData {
    /// The definition (name, map, T, step).
    pub sequence: Sequence,
    /// The map file: `data/env/<name>.exr`, or the synthetic map written as f32 EXR in the env folder.
    pub map_path: PathBuf,
    /// Negative samples clamped to 0 when the map was read.
    pub clamped_negative: u64,
    /// Non-finite samples clamped to 0 when the map was read.
    pub clamped_non_finite: u64,
    /// The lat-long preview picture.
    pub preview: PathBuf,
}

impl LightingData {
    /// The lighting's name.
    pub fn name(&self) -> &str {
        &self.sequence.name
    }

    /// Number of frames T.
    pub fn frames(&self) -> usize {
        self.sequence.frames
    }

    /// The rotation of frame `t` about +z in radians.
    pub fn angle_rad(&self, t: usize) -> f64 {
        self.sequence.angle_rad(t)
    }

    /// Reads the map exactly as the capture did (identity orientation, negatives clamped to 0).
    ///
    /// # Errors
    /// If the file cannot be read.
    pub fn load_map(&self) -> anyhow::Result<EnvMap> {
        env::read_map(&self.map_path)
    }

    /// The orientation of frame `t`, `Orientation::rotation_z(α_t)`: read the map with it to get `L_t`.
    pub fn orientation(&self, t: usize) -> iai_io::Orientation {
        self.sequence.orientation(t)
    }

    /// The map of frame `t` from an already loaded map ([`LightingData::load_map`]) without decoding the file
    /// again: the same pixels with the orientation of frame `t`.
    ///
    /// # Errors
    /// If `map` is not a lat-long map in world orientation.
    pub fn frame_map(&self, map: &EnvMap, t: usize) -> anyhow::Result<EnvMap> {
        check!(
            map.layout() == iai_io::EnvLayout::LatLong
                && map.orientation() == iai_io::Orientation::IDENTITY,
            "frame_map needs the map as load_map returns it"
        );
        Ok(EnvMap::from_pixels(
            iai_io::EnvLayout::LatLong,
            map.width(),
            map.height(),
            map.pixels().to_vec(),
            self.orientation(t),
        )?)
    }

    /// Reads the map of frame `t`: the map turned by α_t (`Orientation::rotation_z(α_t)`), so that
    /// `radiance(ω)` is `L_t(ω)`.
    ///
    /// # Errors
    /// If the file cannot be read.
    pub fn load_frame_map(&self, t: usize) -> anyhow::Result<EnvMap> {
        let options = EnvMapOptions {
            orientation: self.sequence.orientation(t),
            picture: PictureOptions::clamping(),
            ..EnvMapOptions::default()
        };
        EnvMap::read(&self.map_path, &options)
            .with_context(|| format!("reading {}", self.map_path.display()))
    }
}

/// The control images of one scene.
#[derive(Clone, Debug, PartialEq)]
pub struct ControlDataset {
    /// The scene's name.
    pub scene: String,
    /// Number of dense directions D (of the uniform lattice, or that the refined partition's base stands in for).
    pub dense: usize,
    /// How the base partition was refined (`None`: the uniform spherical-Fibonacci lattice).
    pub importance: Option<crate::importance::Importance>,
    /// The control's number of directions (D for a uniform control), from its manifest.
    pub directions: usize,
    /// The dataset folder.
    pub dir: PathBuf,
    /// The coverage mask (the same as the scene's `.iai` masks at this resolution).
    pub mask: Mask,
    /// `frames[l][t]`: the EXR of frame t of lighting l (in the order of [`Datasets::lightings`]).
    pub frames: Vec<Vec<PathBuf>>,
    /// The lighting names, in the same order.
    pub lightings: Vec<String>,
    /// Whether it was reused from an earlier run.
    pub cached: bool,
}

impl ControlDataset {
    /// The EXR of frame `t` of the lighting named `lighting`.
    pub fn frame_path(&self, lighting: &str, t: usize) -> Option<&Path> {
        let l = self.lightings.iter().position(|n| n == lighting)?;
        self.frames[l].get(t).map(PathBuf::as_path)
    }

    /// The covered pixels of a control frame, `covered pixels × 3` f32 in covered-pixel order (the layout of
    /// the `.iai` reference images and of relit images).
    ///
    /// # Errors
    /// If the frame does not exist or its file cannot be read.
    pub fn load_frame(&self, lighting: &str, t: usize) -> anyhow::Result<Vec<f32>> {
        let path = self
            .frame_path(lighting, t)
            .with_context(|| format!("no control frame {t} of lighting {lighting}"))?;
        let picture = iai_io::read_picture(path, &PictureOptions::default())
            .with_context(|| format!("reading {}", path.display()))?;
        let image = picture.image;
        check!(
            image.width() == self.mask.width()
                && image.height() == self.mask.height()
                && image.channels() == 3,
            "{}: expected a {}×{} RGB picture",
            path.display(),
            self.mask.width(),
            self.mask.height()
        );
        Ok(self.mask.covered_pixels().flat_map(|(x, y)| image.pixel(x, y).to_vec()).collect())
    }
}

/// The wall time of one stage of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct StageReport {
    /// What ran (`teapot isocube-n32`, `teapot control`, …).
    pub name: String,
    /// Wall seconds.
    pub seconds: f64,
    /// Shadow rays cast (0 for stages without rays).
    pub rays: u64,
}

/// Where everything is: what [`ensure`] returns.
#[derive(Clone, Debug, PartialEq)]
pub struct Datasets {
    /// The output directory.
    pub out_dir: PathBuf,
    /// Image width = height in pixels.
    pub resolution: u32,
    /// The environment folder (sequences.json, synthetic maps, previews).
    pub env_dir: PathBuf,
    /// The lightings, in the configuration's order.
    pub lightings: Vec<LightingData>,
    /// The IAIs.
    pub iais: Vec<IaiDataset>,
    /// The control sets, one per scene.
    pub controls: Vec<ControlDataset>,
    /// The stages that ran in this call (empty if everything was cached).
    pub stages: Vec<StageReport>,
}

impl Datasets {
    /// The IAI of `scene` on `grid`.
    pub fn iai(&self, scene: &str, grid: Grid) -> Option<&IaiDataset> {
        self.iais.iter().find(|d| d.scene == scene && d.grid == grid)
    }

    /// The control set of `scene`.
    pub fn control(&self, scene: &str) -> Option<&ControlDataset> {
        self.controls.iter().find(|c| c.scene == scene)
    }

    /// The lighting named `name`.
    pub fn lighting(&self, name: &str) -> Option<&LightingData> {
        self.lightings.iter().find(|l| l.sequence.name == name)
    }

    /// The bytes on disk of these datasets' folders (the environment's, each IAI's and each control's; other
    /// datasets cached in the same output directory are not counted).
    ///
    /// # Errors
    /// If a folder cannot be listed.
    pub fn disk_bytes(&self) -> anyhow::Result<u64> {
        let dirs = std::iter::once(&self.env_dir)
            .chain(self.iais.iter().map(|i| &i.dir))
            .chain(self.controls.iter().map(|c| &c.dir));
        let mut files = Vec::new();
        for dir in dirs {
            super::files::list_files(dir, dir, &mut files)?;
        }
        Ok(files.iter().map(|(_, bytes)| bytes).sum())
    }
}
