//! The writer's side of the colour-frame codec ([`Codec::Frame`](super::Codec::Frame)): the per-lightmap steps
//! and error budgets ([`FrameCoding`]), the first pass that finds them ([`FramePlan`]), and the encoding of one
//! block along its pixels' frames.
//!
//! **The budget.** Lightmap k may have an L2 storage error of at most √(1 + γ) times its own f16 rounding
//! error: Σ (stored − input)² ≤ (1 + γ) F_k with F_k = Σ (f16(v) − v)² over its values. The writer shares the
//! budget out block by block in the order the blocks come: a block is stored in fixed point at the lightmap's
//! step Δ_k (or up to three halvings of it) only if the error spent so far, its own error and the f16 error F of
//! every later block still fit; otherwise it is stored dense f16, whose error F_b always fits. So the bound
//! holds for every lightmap whatever the step, as long as F_k is the energy of the values written (checked at
//! `finish`).
//!
//! **The step.** [`FramePlan`] histograms each lightmap's coordinates along the frames by binary exponent
//! (count and Σ x² per octave) and picks Δ_k, the largest step of a ladder 2^(1/8) apart whose modelled error
//! (a coordinate below Δ/2 is dropped and costs x², any other costs Δ²/12) is at most 85 % of the budget; the
//! other 15 % absorb the model's error, so few blocks fall back.

use std::path::Path;

use half::f16;

use crate::block::{BlockData, BlockView, ColourFrame, MAX_FRAME_STEP, pack_plane, plane_values};
use crate::error::{Error, Result};

/// The colour-frame codec's parameters: the error budget γ and, per lightmap, the step and the f16 rounding
/// energy the budget is relative to (from a [`FramePlan`] over the same values).
#[derive(Clone, Debug, PartialEq)]
pub struct FrameCoding {
    /// γ ≥ 0: each lightmap's storage error energy is at most (1 + γ) times its f16 rounding energy.
    pub gamma: f64,
    /// Δ_k for each of the M lightmaps, finite, in [0, [`MAX_FRAME_STEP`]]; 0 stores the lightmap dense f16.
    pub steps: Vec<f32>,
    /// F_k = Σ (f16(v) − v)² over each lightmap's values, summed block by block in block order (each block's
    /// sum in value order), as [`FramePlan`] sums it: the writer checks that the values it is handed have
    /// exactly these energies.
    pub f16_energy: Vec<f64>,
}

impl FrameCoding {
    pub(super) fn validate(&self, path: &Path, m: usize) -> Result<()> {
        let arg = |d: String| Err(Error::argument(path, d));
        if !(self.gamma.is_finite() && self.gamma >= 0.0) {
            return arg(format!("frame codec budget γ = {} is not a finite value ≥ 0", self.gamma));
        }
        if self.steps.len() != m || self.f16_energy.len() != m {
            return arg(format!(
                "{} steps and {} f16 energies for {m} lightmaps",
                self.steps.len(),
                self.f16_energy.len()
            ));
        }
        if let Some(k) =
            self.steps.iter().position(|s| !(s.is_finite() && *s >= 0.0 && *s <= MAX_FRAME_STEP))
        {
            return arg(format!(
                "step {} of lightmap {k} not in [0, {MAX_FRAME_STEP:e}]",
                self.steps[k]
            ));
        }
        if let Some(k) = self.f16_energy.iter().position(|e| !(e.is_finite() && *e >= 0.0)) {
            return arg(format!("f16 energy {} of lightmap {k}", self.f16_energy[k]));
        }
        Ok(())
    }
}

/// Octaves of the coordinate histograms: the f32 biased exponents.
const BINS: usize = 256;

/// The first pass of the colour-frame codec: fed every block of every lightmap (the values the writer will be
/// handed, blocks of a lightmap in order), it finds each lightmap's step ([`coding`](FramePlan::coding)).
/// Memory: 12 bytes × 256 per lightmap (3 MiB per 1024 lightmaps) and the energies.
#[derive(Clone, Debug)]
pub struct FramePlan {
    m: usize,
    counts: Vec<u32>,
    sums: Vec<f64>,
    values: Vec<u64>,
    f16_energy: Vec<f64>,
    tile: Vec<f32>,
}

impl FramePlan {
    /// A plan for `lightmaps` lightmaps.
    pub fn new(lightmaps: usize) -> FramePlan {
        FramePlan {
            m: lightmaps,
            counts: vec![0; lightmaps * BINS],
            sums: vec![0.0; lightmaps * BINS],
            values: vec![0; lightmaps],
            f16_energy: vec![0.0; lightmaps],
            tile: Vec::new(),
        }
    }

    /// Adds one block of lightmap `k`: its RGB values (`values[3p + c]`) and its pixels' frames.
    ///
    /// # Panics
    /// If `k` is out of range or `values.len() != 3 · frames.len()`.
    pub fn add_block(&mut self, k: usize, values: &[f32], frames: &[ColourFrame]) {
        assert_eq!(values.len(), 3 * frames.len(), "three values per frame");
        self.f16_energy[k] += f16_energy(values);
        self.values[k] += values.len() as u64;
        let counts = &mut self.counts[k * BINS..(k + 1) * BINS];
        let sums = &mut self.sums[k * BINS..(k + 1) * BINS];
        for (v, f) in values.chunks_exact(3).zip(frames) {
            for e in f.axes() {
                let x = e[0] as f64 * v[0] as f64
                    + e[1] as f64 * v[1] as f64
                    + e[2] as f64 * v[2] as f64;
                let bin = ((x as f32).to_bits() >> 23 & 0xFF) as usize;
                counts[bin] += 1;
                sums[bin] += x * x;
            }
        }
    }

    /// Adds all M lightmaps of one block from a tile laid out `[pixel][channel][k]` (`values[(3p + c) · M + k]`,
    /// the layout of `LmapWriter::write_tile`).
    ///
    /// # Panics
    /// If `values.len() != 3 · frames.len() · M`.
    pub fn add_tile(&mut self, values: &[f32], frames: &[ColourFrame]) {
        let q = 3 * frames.len();
        assert_eq!(values.len(), q * self.m, "3 · pixels · M values");
        let mut tile = std::mem::take(&mut self.tile);
        tile.resize(q, 0.0);
        for k in 0..self.m {
            for (d, row) in tile.iter_mut().zip(values.chunks_exact(self.m)) {
                *d = row[k];
            }
            self.add_block(k, &tile, frames);
        }
        self.tile = tile;
    }

    /// The coding for budget `gamma` (finite, ≥ 0): each lightmap's step (see the module docs) and energy.
    pub fn coding(&self, gamma: f64) -> FrameCoding {
        let steps = (0..self.m)
            .map(|k| {
                let f = self.f16_energy[k];
                let budget = 0.85 * (1.0 + gamma) * f;
                if budget.is_nan() || budget <= 0.0 {
                    return 0.0;
                }
                let counts = &self.counts[k * BINS..(k + 1) * BINS];
                let sums = &self.sums[k * BINS..(k + 1) * BINS];
                let model = |step: f64| -> f64 {
                    let half = step / 2.0;
                    let noise = step * step / 12.0;
                    (0..BINS)
                        .map(|e| {
                            let lo = if e == 0 { 0.0 } else { 2f64.powi(e as i32 - 127) };
                            let (n, s) = (counts[e] as f64, sums[e]);
                            if 2.0 * lo <= half || e == 0 {
                                s
                            } else if lo >= half {
                                n * noise
                            } else {
                                s.min(n * noise)
                            }
                        })
                        .sum()
                };
                let start = (12.0 * budget / self.values[k].max(1) as f64).sqrt();
                let step = (-40..=80)
                    .map(|i| start * 2f64.powf(-(i as f64) / 8.0))
                    .find(|&s| model(s) <= budget)
                    .unwrap_or(start * 2f64.powi(-11));
                (step as f32).min(MAX_FRAME_STEP)
            })
            .collect();
        FrameCoding { gamma, steps, f16_energy: self.f16_energy.clone() }
    }
}

/// Σ (f16(v) − v)² over `values` in order, in f64: a block's f16 rounding energy.
pub(super) fn f16_energy(values: &[f32]) -> f64 {
    values
        .iter()
        .map(|&v| {
            let d = f16::from_f32(v).to_f32() as f64 - v as f64;
            d * d
        })
        .sum()
}

/// Encodes RGB `values` of one block along `frames` at `step`: appends the planes to `bytes`, writes what a
/// reader decodes into `decoded`, and returns the plane widths and the pixels with a non-zero integer; `None`
/// when a plane would need more than 16 bits.
pub(super) fn frame_block(
    values: &[f32],
    frames: &[ColourFrame],
    step: f32,
    bytes: &mut Vec<u8>,
    decoded: &mut [f32],
) -> Option<([u8; 3], usize)> {
    let n = frames.len();
    let s = step as f64;
    let mut q = vec![[0i32; 3]; plane_values(n)];
    for ((q, v), f) in q.iter_mut().zip(values.chunks_exact(3)).zip(frames) {
        for (q, e) in q.iter_mut().zip(f.axes()) {
            let x =
                e[0] as f64 * v[0] as f64 + e[1] as f64 * v[1] as f64 + e[2] as f64 * v[2] as f64;
            let r = (x / s).round();
            if r.abs() > 32767.0 {
                return None;
            }
            *q = r as i32;
        }
    }
    let widths: [u8; 3] = std::array::from_fn(|j| {
        let max = q.iter().map(|p| p[j].unsigned_abs()).max().unwrap_or(0);
        match max {
            0 => 0,
            1..=7 => 4,
            8..=127 => 8,
            128..=2047 => 12,
            _ => 16,
        }
    });
    let start = bytes.len();
    let mut plane = vec![0i32; q.len()];
    for (j, &w) in widths.iter().enumerate() {
        if w > 0 {
            for (d, p) in plane.iter_mut().zip(&q) {
                *d = p[j];
            }
            pack_plane(&plane, w, bytes);
        }
    }
    let nnz = q[..n].iter().filter(|p| p.iter().any(|&x| x != 0)).count();
    let data = BlockData::FramePlanes { step, widths, planes: &bytes[start..], frames };
    let view = BlockView::new(n, 3, data).unwrap_or_else(|| unreachable!("a consistent block"));
    view.decode_into(decoded);
    Some((widths, nnz))
}
