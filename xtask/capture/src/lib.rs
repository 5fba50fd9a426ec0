//! The xtask's scene capture: a ray caster that makes every dataset of the paper's experiments.
//!
//! What this crate owns: scenes (TEAPOT, BUNNY, any OBJ), the light transport `P(x, ω) = V · f_r · max(n·ω, 0)`
//! with exact visibility, the IAIs on the isocube and cube-map grids, the environment sequences and the dense
//! control images, all cached by content under `target/paper/data/`; and the progress bars of the xtask's long
//! stages. Its whole surface is [`ensure`] (make or reuse the datasets of a [`CaptureConfig`]) and the handles
//! of what it made ([`Datasets`]), plus `cargo xtask bench-capture` ([`bench`]) and the environment-map
//! statistics of `cargo xtask env-stats` ([`map_stats`]). It uses neither the report toolkit nor the paper.
//!
//! The modules, in data-flow order (all private):
//!
//! - `scene`: the scenes, built from `mesh` (OBJ via `tobj`) and `teapot` (Newell's Bézier patches,
//!   tessellated here), with a fixed `camera`.
//! - `transport`: `Capture` casts the camera rays once, then evaluates the reference image of any light
//!   direction; `Capture::capture_images` streams the images of a direction list to a sink in order.
//! - `visibility`: the exact per-direction shadow pass and the per-ray BVH oracle, both on the predicate of
//!   `watertight`.
//! - `directions`: the light directions, texel centres of a `relight::Grid` and the spherical Fibonacci lattice
//!   of the dense controls; `control`: the control accumulator `I(x, t) = Σ_d P(x, ω_d) L_t(ω_d) 4π/D`.
//! - `env`: environment maps (shipped and synthetic), rotating [`Sequence`]s, and the cell-averaged radiance of
//!   the dense directions that the controls integrate.
//! - `datasets`: `cargo xtask capture` as a library: [`ensure`] makes or reuses every dataset of a
//!   [`CaptureConfig`] (content-addressed folders with manifests, keys from `hash`) and returns their paths as
//!   [`Datasets`].
//! - `progress`: [`Bars`], the indicatif bars behind `relight::Progress`, which every long stage reports to.
//! - `bench`: `cargo xtask bench-capture`.
//!
//! # Conventions
//! World frame right-handed, z up, the ground at z = 0; radians; light directions are unit vectors pointing
//! *towards* the light. Images are `covered pixels × 3` f32 (RGB interleaved), row-major over the covered pixels.
//! Radiance is per unit radiance of the light per steradian, so relighting is `Σᵢ P(ωᵢ) L(ωᵢ) ΔΩᵢ`.
//! Grids are relight's [`relight::Grid`] (kind and N). Everything is deterministic: the same parameters give the
//! same bits, whatever the thread count.
//!
//! # Example
//! ```ignore
//! let config = CaptureConfig::new(Scale::Quick, &repo_root);
//! let data = capture::ensure(&config, Bars::Shown)?;   // captures what is missing, reuses the rest
//! let iai = data.iai("teapot", Grid::isocube(32)?).unwrap();
//! let reference: Vec<f32> = data.control("teapot").unwrap().load_frame("grace", 17)?;
//! ```

mod bench;
mod camera;
mod control;
mod datasets;
mod directions;
mod env;
mod hash;
mod importance;
mod mesh;
mod progress;
mod scene;
mod teapot;
mod transport;
mod visibility;
mod watertight;

#[cfg(test)]
mod test_support;

pub use bench::{BenchOptions, run as bench};
pub use datasets::{
    CaptureConfig, ControlDataset, ControlSpec, ConvergenceControl, Datasets, IaiDataset, IaiSpec,
    LightingData, PLACEMENT_SEQUENCES, Scale, StageReport, capture_explicit, convergence_controls,
    ensure, git_revision,
};
pub use directions::{DENSE_FULL, DENSE_QUICK, grid_label};
pub use env::{EnvSpec, MapStats, Sequence, map_stats, read_map};
pub use hash::dataset_key;
pub use importance::Importance;
pub use mesh::UpAxis;
pub use progress::{Bar, Bars};
pub use scene::SceneKind;
