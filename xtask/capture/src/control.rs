//! Dense control images: many frames of environment lighting, summed over a dense direction set without
//! ever storing the dense IAI.
//!
//! For frames t = 0..T with environment radiance `L[d][t]` (RGB) at the D dense directions ω_d,
//! ```math
//! I(x, t) = \sum_{d=0}^{D-1} P(x, \omega_d)\, L_t(\omega_d)\, \frac{4\pi}{D},
//! ```
//! which, per colour channel, is the matrix product (pixels × D) · (D × T). An importance-sampled control
//! (`importance`) has each direction's own solid angle Ω_d in place of 4π/D: Ω_d = Ω·4^−ℓ, Ω its base cell's,
//! ℓ its refinement level, applied as the GEMM's scale Ω times an exact power-of-two factor on the radiance (so
//! an unrefined direction set gives the bits it would give with one weight).
//!
//! **Blocking.** The transport is evaluated for a *block* of B light directions over all covered pixels
//! (each direction one exact per-direction visibility pass, in parallel), and the block's (pixels × B)
//! matrix is multiplied into the (pixels × T) accumulator of every channel at once (GEMM through ndarray,
//! i.e. `matrixmultiply`'s AVX2/FMA kernels, in parallel over pixel chunks). Only one block of the dense
//! IAI (pixels × B × 3 floats) exists at a time. Blocks run over directions rather than pixel tiles because
//! the visibility pass projects and bins every triangle once per direction: per pixel tile it would repeat
//! that fixed cost for every tile. Directions at or below the horizon are skipped: the ground blocks
//! them, so their P is exactly zero.
//!
//! Determinism: every output element is a fixed sequence of f32 operations (blocks in order, fixed chunks),
//! so the result does not depend on thread scheduling.

use anyhow::ensure;
use glam::Vec3;
use ndarray::linalg::general_mat_mul;
use ndarray::{ArrayView2, ArrayViewMut2, ShapeBuilder};
use rayon::prelude::*;
use relight::Progress;

use super::transport::{CHANNELS, Capture, Scratch, StageStats, VisibilityMethod};

/// Light directions per block (the GEMM's inner dimension).
pub(crate) const BLOCK_DIRECTIONS: usize = 128;

/// Pixels per GEMM task.
const PIXEL_CHUNK: usize = 512;

/// Environment radiance at the dense directions for T frames: `L[d][t][rgb]`, f32.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct EnvSamples {
    directions: usize,
    frames: usize,
    rgb: Vec<f32>,
}

impl EnvSamples {
    /// Wraps `rgb` laid out `[direction][frame][channel]`.
    pub(crate) fn new(directions: usize, frames: usize, rgb: Vec<f32>) -> anyhow::Result<Self> {
        ensure!(frames > 0, "no frames");
        ensure!(
            directions.checked_mul(frames).and_then(|n| n.checked_mul(CHANNELS)) == Some(rgb.len()),
            "{} samples do not make {directions} directions × {frames} frames × 3",
            rgb.len()
        );
        ensure!(rgb.iter().all(|x| x.is_finite()), "environment radiance must be finite");
        Ok(Self { directions, frames, rgb })
    }

    /// Evaluates `radiance(direction, frame)` at every direction and frame.
    pub(crate) fn from_fn(
        dirs: &[Vec3],
        frames: usize,
        mut radiance: impl FnMut(Vec3, usize) -> Vec3,
    ) -> anyhow::Result<Self> {
        let mut rgb = Vec::with_capacity(dirs.len() * frames * CHANNELS);
        for &d in dirs {
            for t in 0..frames {
                rgb.extend_from_slice(&radiance(d, t).to_array());
            }
        }
        Self::new(dirs.len(), frames, rgb)
    }

    /// Number of frames T.
    #[cfg(test)]
    pub(crate) fn frames(&self) -> usize {
        self.frames
    }

    /// The radiance of direction `d` in frame `t`.
    #[cfg(test)]
    pub(crate) fn get(&self, d: usize, t: usize) -> Vec3 {
        let k = (d * self.frames + t) * CHANNELS;
        Vec3::from_slice(&self.rgb[k..k + 3])
    }
}

/// The weighted directions of a control: unit directions towards the light, each standing for Ω·f_d steradians
/// (Ω the GEMM's scale, f_d an exact per-direction factor, 1 on a uniform lattice).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ControlDirections {
    dirs: Vec<Vec3>,
    factors: Vec<f32>,
    base_solid_angle: f64,
    refined: usize,
}

impl ControlDirections {
    /// The uniform control over `dense`: every direction stands for 4π/D.
    pub(crate) fn uniform(dense: &[Vec3]) -> Self {
        Self {
            dirs: dense.to_vec(),
            factors: vec![1.0; dense.len()],
            base_solid_angle: 4.0 * std::f64::consts::PI / dense.len().max(1) as f64,
            refined: 0,
        }
    }

    /// Directions `dirs` standing for `base_solid_angle · factors[d]` steradians each, `refined` base cells split.
    pub(crate) fn weighted(
        dirs: Vec<Vec3>,
        factors: Vec<f32>,
        base_solid_angle: f64,
        refined: usize,
    ) -> anyhow::Result<Self> {
        ensure!(
            dirs.len() == factors.len(),
            "{} factors for {} directions",
            factors.len(),
            dirs.len()
        );
        ensure!(
            factors.iter().all(|f| f.is_finite() && *f > 0.0) && base_solid_angle > 0.0,
            "solid angles must be positive"
        );
        Ok(Self { dirs, factors, base_solid_angle, refined })
    }

    /// The directions in order.
    pub(crate) fn directions(&self) -> &[Vec3] {
        &self.dirs
    }

    /// The solid angle of direction `d`, steradians.
    #[cfg(test)]
    pub(crate) fn solid_angle(&self, d: usize) -> f64 {
        self.base_solid_angle * f64::from(self.factors[d])
    }

    /// Number of base cells split into finer ones (0 for a uniform lattice).
    pub(crate) fn refined(&self) -> usize {
        self.refined
    }

    /// Number of directions.
    pub(crate) fn len(&self) -> usize {
        self.dirs.len()
    }
}

/// T control images: `frames × covered pixels × 3` f32, laid out `[frame][pixel][channel]`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ControlFrames {
    covered: usize,
    frames: usize,
    rgb: Vec<f32>,
}

impl ControlFrames {
    /// Number of frames.
    pub(crate) fn frames(&self) -> usize {
        self.frames
    }

    /// Frame `t`: covered pixels × 3, in the order of `Capture::covered_pixels`.
    pub(crate) fn frame(&self, t: usize) -> &[f32] {
        let n = self.covered * CHANNELS;
        &self.rgb[t * n..(t + 1) * n]
    }

    /// All frames, `[frame][pixel][channel]`.
    pub(crate) fn as_slice(&self) -> &[f32] {
        &self.rgb
    }
}

/// Timing of a control render.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct ControlStats {
    /// The transport stage (visibility and shading of all dense directions).
    pub(crate) transport: StageStats,
    /// Seconds spent in the GEMM accumulation.
    pub(crate) gemm_seconds: f64,
    /// Floating-point operations of the GEMM (2 per multiply–add).
    pub(crate) gemm_flops: f64,
}

impl Capture {
    /// The control images `I(x, t)` for the weighted directions `directions` (uniform: each standing for 4π/D
    /// steradians) lit by `env` (see the module docs).
    pub(crate) fn render_controls(
        &self,
        directions: &ControlDirections,
        env: &EnvSamples,
        progress: &mut dyn Progress,
    ) -> anyhow::Result<(ControlFrames, ControlStats)> {
        let dense = directions.directions();
        ensure!(
            env.directions == dense.len(),
            "{} env directions for {} dense directions",
            env.directions,
            dense.len()
        );
        ensure!(!dense.is_empty(), "no dense directions");
        let frames = env.frames;
        let covered = self.covered_pixels().len();
        let weight = directions.base_solid_angle as f32;
        let factors = &directions.factors;
        let lit: Vec<usize> = (0..dense.len()).filter(|&d| dense[d].z > 0.0).collect();

        let start = std::time::Instant::now();
        progress.start(lit.len() as u64);
        let mut rays = 0;
        let mut stats = ControlStats::default();
        let mut acc = vec![0.0f32; covered * frames * CHANNELS]; // [pixel][frame][channel]
        let image = self.image_len();
        let mut block = vec![0.0f32; BLOCK_DIRECTIONS * image]; // [direction][pixel][channel]
        let mut lights = vec![0.0f32; CHANNELS * BLOCK_DIRECTIONS * frames]; // [channel][direction][frame]
        let mut gemm = std::time::Duration::ZERO;
        for ds in lit.chunks(BLOCK_DIRECTIONS) {
            let b = ds.len();
            rays += block[..b * image]
                .par_chunks_mut(image.max(1))
                .zip(ds)
                .map_init(Scratch::default, |scratch, (img, &d)| {
                    self.transport_into(dense[d], VisibilityMethod::PerDirection, img, scratch).rays
                })
                .sum::<u64>();
            for (k, &d) in ds.iter().enumerate() {
                for t in 0..frames {
                    for c in 0..CHANNELS {
                        lights[(c * b + k) * frames + t] =
                            env.rgb[(d * frames + t) * CHANNELS + c] * factors[d];
                    }
                }
            }
            let start = std::time::Instant::now();
            let block = &block[..b * image];
            let lights = &lights[..CHANNELS * b * frames];
            acc.par_chunks_mut(PIXEL_CHUNK * frames * CHANNELS).enumerate().for_each(
                |(chunk, out)| {
                    let rows = out.len() / (frames * CHANNELS);
                    let p0 = chunk * PIXEL_CHUNK;
                    for c in 0..CHANNELS {
                        // A(i, k) = block[k][p0 + i][c]; L(k, t) = lights[c][k][t]; C(i, t) = out[i][t][c].
                        let a = ArrayView2::from_shape(
                            (rows, b).strides((CHANNELS, image)),
                            &block[p0 * CHANNELS + c..],
                        )
                        .expect("block view in bounds");
                        let l = ArrayView2::from_shape(
                            (b, frames),
                            &lights[c * b * frames..(c + 1) * b * frames],
                        )
                        .expect("light view in bounds");
                        let mut o = ArrayViewMut2::from_shape(
                            (rows, frames).strides((frames * CHANNELS, CHANNELS)),
                            &mut out[c..],
                        )
                        .expect("accumulator view in bounds");
                        general_mat_mul(weight, &a, &l, 1.0, &mut o);
                    }
                },
            );
            gemm += start.elapsed();
            stats.gemm_flops += 2.0 * (covered * b * frames * CHANNELS) as f64;
            progress.advance(b as u64);
        }
        progress.finish();
        stats.transport = StageStats {
            directions: lit.len() as u64,
            rays,
            seconds: start.elapsed().as_secs_f64() - gemm.as_secs_f64(),
        };
        stats.gemm_seconds = gemm.as_secs_f64();

        let mut rgb = vec![0.0f32; acc.len()];
        for p in 0..covered {
            for t in 0..frames {
                let src = (p * frames + t) * CHANNELS;
                let dst = (t * covered + p) * CHANNELS;
                rgb[dst..dst + CHANNELS].copy_from_slice(&acc[src..src + CHANNELS]);
            }
        }
        Ok((ControlFrames { covered, frames, rgb }, stats))
    }
}

#[cfg(test)]
mod tests;
