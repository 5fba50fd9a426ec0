//! Image-based relighting with spherical wavelets on the isocube (IsoSW) and the cube map (CSW).
//!
//! The engine of the project: lightmap construction, lighting projection, coefficient selection, the renderer,
//! the spherical-harmonics and brute-force baselines, and error metrics. It does no file I/O of its own: formats
//! live in `iai-io`.
#![forbid(unsafe_code)]

pub mod render;
mod terms;

pub use render::{Background, Camera, RenderCost, RenderError, RenderOptions, Renderer, Verify};
pub use terms::Term;
