//! Importance-sampled control directions (issue 19): the spherical-Fibonacci cells that carry a large share of
//! some frame's energy are split into smaller cells, so the control is dense where the lighting is bright and
//! compact (studio lights, a sun) and stays at the lattice's density elsewhere.
//!
//! # The quadrature
//! The uniform control is `Σ_d P(ω_d) L̄_t(ω_d) Ω` over the D lattice directions, each standing for its cell,
//! the spherical cap of solid angle Ω = 4π/D around it (`env` averages the radiance over that cap). Refining
//! cell d into S_d sub-cells replaces its one term by `Σ_j P(ω_dj) L̄_t(ω_dj) Ω/S_d`: the sub-directions ω_dj
//! are a golden-angle spiral over the cell's cap at the centres of S_d equal-area rings (ring j holds the
//! fraction [j, j + 1)/S_d of the cap's area), and `L̄_t(ω_dj)` is the radiance averaged over a cap of
//! solid angle Ω/S_d around ω_dj. Every cell keeps its exact solid angle Ω in total, so the quadrature weights
//! still sum to 4π, a constant environment integrates exactly as before, and a refined cell converges to the
//! cell's own integral of P·L as S_d grows.
//!
//! # Which cells, how finely
//! The share of cell d in frame t is `Y(L̄_t(ω_d)) / Σ_d' Y(L̄_t(ω_d'))` (Y the Rec. 709 luminance of the
//! base cell averages, lit cells only: every cell has the same Ω). A cell is a candidate when its largest share
//! over all frames is at least [`Importance::threshold`] times the mean lit cell's (1 / lit cells). Each
//! frame's eq. 16 error from a bright cell scales as its share times the sub-cells' size, so the squared
//! error summed over cells is about `Σ_d w_d² / S_d` (w_d the largest share): for a fixed number of extra
//! directions it is smallest with `S_d − 1 ∝ w_d`. The extra directions are `budget × lit cells`, allocated in
//! proportion to w_d, rounded down, capped at [`Importance::max_split`] and redistributed among the uncapped
//! cells until nothing changes. So the control's transport and GEMM cost at most `1 + budget` times the uniform
//! control's, whatever the lighting; a lighting with no bright compact part (a constant sky) refines nothing
//! and gives the uniform control's bits.

use glam::Vec3;

use iai_io::EnvMap;
use relight::Progress;

use super::control::{Cell, ControlDirections, EnvSamples};
use super::env::{Sequence, cell_radiance_of, spiral_in_cap};

/// How a control refines the bright cells of its lightings (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Importance {
    /// Extra directions as a multiple of the lattice's lit (z > 0) directions: the control costs at most
    /// `1 + budget` times the uniform one. Finite and ≥ 0.
    pub budget: f64,
    /// A cell is refined only if, in some frame, its energy share is at least `threshold` times the mean lit
    /// cell's. Finite and ≥ 1.
    pub threshold: f64,
    /// At most this many sub-directions per cell (≥ 2).
    pub max_split: usize,
}

impl Importance {
    /// The preset of the quick and full runs: as many extra directions as lit ones (at most twice the uniform
    /// control's cost), cells at least 4× the mean share, at most 64 sub-directions (8× finer across).
    pub const DEFAULT: Importance = Importance { budget: 1.0, threshold: 4.0, max_split: 64 };

    /// Checks the fields' ranges.
    ///
    /// # Errors
    /// A field out of range.
    pub fn validate(&self) -> anyhow::Result<()> {
        anyhow::ensure!(
            self.budget.is_finite() && self.budget >= 0.0,
            "importance budget {} must be finite and ≥ 0",
            self.budget
        );
        anyhow::ensure!(
            self.threshold.is_finite() && self.threshold >= 1.0,
            "importance threshold {} must be finite and ≥ 1",
            self.threshold
        );
        anyhow::ensure!(self.max_split >= 2, "max_split {} must be at least 2", self.max_split);
        Ok(())
    }

    /// The parameters as a dataset key's JSON.
    pub(crate) fn key(&self) -> serde_json::Value {
        serde_json::json!({
            "budget": self.budget,
            "threshold": self.threshold,
            "max_split": self.max_split,
            "share": "rec709 luminance of the cell averages, largest over frames",
            "sub_directions": "golden-angle spiral at equal-area ring centres of the cell's cap",
        })
    }
}

/// The sub-cell counts S_d of every lattice cell (1: not refined) for the lit base cell averages `samples`
/// (`[d][t][rgb]`, one row per lattice direction; rows of unlit directions are 0), by the rule of the module
/// docs.
pub(crate) fn split_counts(
    dense: &[Vec3],
    samples: &EnvSamples,
    importance: &Importance,
) -> Vec<usize> {
    let d_count = dense.len();
    let frames = samples.frames();
    let lit: Vec<usize> = (0..d_count).filter(|&d| dense[d].z > 0.0).collect();
    let mut splits = vec![1usize; d_count];
    if lit.is_empty() || importance.budget <= 0.0 {
        return splits;
    }
    let luminance = |d: usize, t: usize| {
        let l = samples.get(d, t);
        0.2126 * f64::from(l[0]) + 0.7152 * f64::from(l[1]) + 0.0722 * f64::from(l[2])
    };
    // Each frame's energy over the lit cells (equal solid angles, so luminance sums).
    let mut energy = vec![0.0f64; frames];
    for &d in &lit {
        for (t, e) in energy.iter_mut().enumerate() {
            *e += luminance(d, t);
        }
    }
    let cutoff = importance.threshold / lit.len() as f64;
    let mut weights: Vec<(usize, f64)> = Vec::new();
    for &d in &lit {
        let share = (0..frames)
            .filter(|&t| energy[t] > 0.0)
            .map(|t| luminance(d, t) / energy[t])
            .fold(0.0f64, f64::max);
        if share >= cutoff {
            weights.push((d, share));
        }
    }
    // Water-filling: extra directions ∝ share, rounded down, capped; the capped cells' excess goes to the rest.
    let mut remaining = (importance.budget * lit.len() as f64).floor();
    let cap = (importance.max_split - 1) as f64;
    let mut open = weights;
    while remaining >= 1.0 && !open.is_empty() {
        let total: f64 = open.iter().map(|w| w.1).sum();
        if total <= 0.0 {
            break;
        }
        let mut spent = 0.0;
        let mut next = Vec::with_capacity(open.len());
        for &(d, w) in &open {
            let have = (splits[d] - 1) as f64;
            let extra = (remaining * w / total).floor().min(cap - have);
            splits[d] += extra as usize;
            spent += extra;
            if ((splits[d] - 1) as f64) < cap {
                next.push((d, w));
            }
        }
        if spent < 1.0 {
            break;
        }
        remaining -= spent;
        open = next;
    }
    splits
}

/// The control directions of `dense` with cell d split into `splits[d]` sub-cells (see the module docs); the
/// sub-cells' seeds continue after the lattice's (D, D + 1, …), so every cell's pattern is distinct.
pub(crate) fn refine(dense: &[Vec3], splits: &[usize]) -> ControlDirections {
    let uniform = ControlDirections::uniform(dense);
    let omega = uniform.base_solid_angle();
    let mut cells = Vec::with_capacity(splits.iter().sum());
    let mut seed = dense.len() as u64;
    let mut refined = 0;
    for (cell, &s) in uniform.cells().iter().zip(splits) {
        if s <= 1 {
            cells.push(*cell);
            continue;
        }
        refined += 1;
        let sub = omega / s as f64;
        for dir in spiral_in_cap(cell.dir.as_dvec3(), cell.seed, omega, s) {
            cells.push(Cell { dir: dir.as_vec3().normalize(), solid_angle: sub, seed });
            seed += 1;
        }
    }
    ControlDirections::from_cells(cells, omega, refined)
}

/// The control directions and their cell-averaged radiance: the uniform lattice `dense` with the radiance
/// `base` (`env::cell_radiance` of it) when `importance` is `None`, otherwise its bright cells (by `base`'s
/// shares) split by [`split_counts`] and [`refine`] — see [`refined_samples`].
///
/// # Errors
/// A bad `importance`, or mismatched shapes.
pub(crate) fn control_samples(
    dense: &[Vec3],
    base: &EnvSamples,
    importance: Option<&Importance>,
    lightings: &[(&EnvMap, &Sequence)],
    cell_samples: usize,
    progress: &mut dyn Progress,
) -> anyhow::Result<(ControlDirections, EnvSamples)> {
    anyhow::ensure!(base.directions() == dense.len(), "base radiance of another lattice");
    let Some(importance) = importance else {
        return Ok((ControlDirections::uniform(dense), base.clone()));
    };
    importance.validate()?;
    let splits = split_counts(dense, base, importance);
    refined_samples(dense, &splits, base, lightings, cell_samples, progress)
}

/// The lattice `dense` with cell d split into `splits[d]` sub-cells ([`refine`]) and its radiance: the
/// sub-cells' averaged over their own caps (`cell_samples` each) under `lightings`, every other row copied from
/// `base` (`env::cell_radiance` of `dense` under the same `lightings`). The splits may come from other frames
/// than `lightings` (the convergence check lights a run's refinement with a few of its frames).
///
/// # Errors
/// Mismatched shapes.
pub(crate) fn refined_samples(
    dense: &[Vec3],
    splits: &[usize],
    base: &EnvSamples,
    lightings: &[(&EnvMap, &Sequence)],
    cell_samples: usize,
    progress: &mut dyn Progress,
) -> anyhow::Result<(ControlDirections, EnvSamples)> {
    anyhow::ensure!(
        base.directions() == dense.len() && splits.len() == dense.len(),
        "base radiance or splits of another lattice"
    );
    let directions = refine(dense, splits);
    let lattice = dense.len() as u64;
    let sub: Vec<Cell> = directions.cells().iter().filter(|c| c.seed >= lattice).copied().collect();
    let frames = base.frames();
    let mut rgb = Vec::with_capacity(directions.len() * frames * 3);
    let sub_samples = if sub.is_empty() {
        None
    } else {
        let s = cell_radiance_of(&sub, lightings, cell_samples, progress)?;
        anyhow::ensure!(s.frames() == frames, "frames differ from the base radiance's");
        Some(s)
    };
    let mut next = 0;
    for cell in directions.cells() {
        if cell.seed < lattice {
            rgb.extend_from_slice(base.row(cell.seed as usize));
        } else if let Some(s) = &sub_samples {
            rgb.extend_from_slice(s.row(next));
            next += 1;
        }
    }
    let samples = EnvSamples::new(directions.len(), frames, rgb)?;
    Ok((directions, samples))
}

#[cfg(test)]
mod tests;
