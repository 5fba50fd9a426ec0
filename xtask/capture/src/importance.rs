//! Importance-sampled controls (issue 19): a nested equal-area partition of the sphere whose bright cells are
//! split into exact quarters, each leaf one direction weighted by its exact solid angle.
//!
//! **Base partition.** The isocube's texels at a base resolution N_c with 6N_c² ≈ D ([`base_resolution`]) are
//! exactly equal-area, 4π/(6N_c²) each, and a uniform subdivision of a face's parameter square gives
//! equal-area cells, so a cell's 2×2 children (at 2N_c) are exact quarters of it. The partition is turned by a
//! fixed, seeded rotation ([`partition_rotation`]) so that its cell boundaries line up with neither the isocube
//! nor the cube-map grids the control judges.
//!
//! **Refinement.** A leaf's energy share in frame t is `Y(∫_leaf L_t dω) / Σ_leaves Y(∫_leaf L_t dω)` (Y the
//! luminance, over the lit leaves). A leaf is split into its four children while its largest share over every
//! frame of every lighting the control serves is at least [`Importance::threshold`] times its share of the lit
//! solid angle (so a constant sky splits nothing), largest share first, down to [`Importance::max_level`] and
//! within [`Importance::budget`] extra directions. Each leaf is one direction: its parameter-square centre,
//! mapped to the sphere and turned by the rotation, with weight its exact solid angle 4π/(6N_c²)·4^−ℓ.
//!
//! **Lighting term.** `∫_leaf L_t dω / Ω_leaf` is the mean of the map over a k×k grid of parameter-square
//! midpoints of the leaf (k = ⌈√cell_samples⌉; equal-area in the parameter square, so the mean is a quadrature
//! of the leaf's integral); the transport is evaluated at the leaf's centre. **The horizon** is treated
//! exactly to first order: P is 0 below it (the ground) but not just above it, so a leaf across it takes the
//! map only over its samples above the horizon (the sum over k²) and is lit from their centroid. With
//! centre-lit whole-leaf means instead (the lattice's way) the horizon band was most of the remaining error:
//! over the run's 120 turns of the studio map it was 3.2e-3 against the uniform 16D control, clipped 1.3e-3,
//! and refined 2.6e-3 against 3.1e-4 (xtask/README.md). Leaves across the horizon are never split. So the control is `Σ_leaf P(ω_leaf) ∫_leaf L_t dω`, a quadrature
//! of `∫ P L_t dω` exact where P is constant over each leaf.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use anyhow::ensure;
use glam::{DMat3, DQuat, DVec2, DVec3, Vec3};
use iai_io::EnvMap;
use rayon::prelude::*;
use relight::Progress;
use serde_json::{Value, json};

use super::control::{ControlDirections, EnvSamples};
use super::env::{Lightings, Sequence, SplitMix64};

/// The seed of the base partition's rotation.
const ROTATION_SEED: u64 = 0x1550_C0BE_0019;

/// Leaves split per parallel batch of the refinement (the order of the splits within a batch does not matter:
/// each leaf's children are computed alone).
const SPLIT_BATCH: usize = 256;

/// How an importance-sampled control refines its base partition.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Importance {
    /// Extra directions allowed, as a fraction of the base partition's lit cells (1: at most twice the uniform
    /// control's transport cost).
    pub budget: f64,
    /// A leaf is split only where its energy share in some frame is at least this many times its share of the
    /// lit solid angle (> 1, so that a constant sky splits nothing).
    pub threshold: f64,
    /// The deepest level: a leaf at level ℓ is a 4^−ℓ part of its base cell.
    pub max_level: u32,
}

impl Importance {
    /// The run's refinement: up to twice the uniform cost, leaves at least 4× brighter than the mean, at most
    /// 4 levels (1/256 of a base cell).
    pub const DEFAULT: Importance = Importance { budget: 1.0, threshold: 4.0, max_level: 4 };

    /// Checks the parameters.
    ///
    /// # Errors
    /// A negative or non-finite budget, a threshold not above 1, or more than 10 levels.
    pub fn validate(&self) -> anyhow::Result<()> {
        ensure!(self.budget.is_finite() && self.budget >= 0.0, "budget {} is invalid", self.budget);
        ensure!(
            self.threshold.is_finite() && self.threshold > 1.0,
            "threshold {} must be above 1",
            self.threshold
        );
        ensure!(self.max_level <= 10, "at most 10 levels, not {}", self.max_level);
        Ok(())
    }

    /// The parameters as they enter a control's cache key.
    pub(crate) fn key(&self) -> Value {
        json!({
            "partition": "rotated-isocube",
            "rotation_seed": ROTATION_SEED,
            "budget": self.budget,
            "threshold": self.threshold,
            "max_level": self.max_level,
        })
    }
}

/// The base resolution N_c of a partition standing in for a D-direction lattice: 6N_c² ≈ D (nearest).
pub(crate) fn base_resolution(dense: usize) -> u32 {
    ((dense as f64 / 6.0).sqrt().round() as u32).max(1)
}

/// The fixed rotation of the base partition: a uniformly random rotation (Shoemake 1992) drawn from SplitMix64
/// seeded with a constant.
pub(crate) fn partition_rotation() -> DMat3 {
    let mut rng = SplitMix64(ROTATION_SEED);
    let (u1, u2, u3) = (rng.next_f64(), rng.next_f64(), rng.next_f64());
    let tau = std::f64::consts::TAU;
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let q = DQuat::from_xyzw(
        a * (tau * u2).sin(),
        a * (tau * u2).cos(),
        b * (tau * u3).sin(),
        b * (tau * u3).cos(),
    );
    DMat3::from_quat(q.normalize())
}

/// One cell of the nested partition: texel (i, j) of `face` at resolution N_c·2^level.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Leaf {
    pub(crate) face: u8,
    pub(crate) level: u8,
    pub(crate) i: u32,
    pub(crate) j: u32,
}

/// The partition's geometry: base resolution and rotation.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Partition {
    nc: u32,
    rotation: DMat3,
}

impl Partition {
    /// The rotated isocube partition at base resolution `nc`.
    pub(crate) fn new(nc: u32) -> Self {
        Self { nc: nc.max(1), rotation: partition_rotation() }
    }

    /// The base solid angle 4π/(6N_c²).
    pub(crate) fn base_solid_angle(&self) -> f64 {
        let n = f64::from(self.nc);
        4.0 * std::f64::consts::PI / (6.0 * n * n)
    }

    /// The base cells in texel order (face, row, column).
    pub(crate) fn base(&self) -> Vec<Leaf> {
        let n = self.nc;
        (0..6u8)
            .flat_map(|face| {
                (0..n).flat_map(move |j| (0..n).map(move |i| Leaf { face, level: 0, i, j }))
            })
            .collect()
    }

    /// The world direction of face coordinates `uv` on `face`.
    fn dir(&self, face: u8, uv: DVec2) -> DVec3 {
        // `Isocube::dir` does not depend on N.
        let cube = isocube::Isocube::new(1).expect("N = 1 is valid");
        (self.rotation * cube.dir(face, uv)).normalize()
    }

    /// The leaf's parameter square: its lower corner and side.
    fn square(&self, leaf: Leaf) -> (DVec2, f64) {
        let side = 1.0 / (f64::from(self.nc) * f64::from(1u32 << leaf.level));
        (DVec2::new(f64::from(leaf.i), f64::from(leaf.j)) * side, side)
    }

    /// The leaf's direction: its parameter-square centre on the sphere, turned.
    pub(crate) fn centre(&self, leaf: Leaf) -> DVec3 {
        let (lo, side) = self.square(leaf);
        self.dir(leaf.face, lo + DVec2::splat(0.5 * side))
    }

    /// The leaf's exact solid angle as a factor of the base cell's, 4^−ℓ (exact in f32).
    pub(crate) fn factor(leaf: Leaf) -> f32 {
        0.25f32.powi(i32::from(leaf.level))
    }

    /// The leaf's four children (exact quarters).
    pub(crate) fn children(leaf: Leaf) -> [Leaf; 4] {
        let (i, j, level) = (2 * leaf.i, 2 * leaf.j, leaf.level + 1);
        [(0, 0), (1, 0), (0, 1), (1, 1)].map(|(di, dj)| Leaf {
            face: leaf.face,
            level,
            i: i + di,
            j: j + dj,
        })
    }

    /// The leaf's lighting samples: the k×k parameter-square midpoints.
    fn samples(&self, leaf: Leaf, k: usize) -> Vec<DVec3> {
        let (lo, side) = self.square(leaf);
        let step = side / k as f64;
        (0..k)
            .flat_map(|b| (0..k).map(move |a| (a, b)))
            .map(|(a, b)| {
                self.dir(
                    leaf.face,
                    lo + DVec2::new((a as f64 + 0.5) * step, (b as f64 + 0.5) * step),
                )
            })
            .collect()
    }

    /// The leaf's direction: its centre if all its k×k samples are above the horizon, else the (normalised)
    /// centroid of those above it, nudged just above the horizon if needed; the centre if none is (a leaf
    /// wholly below, whose radiance is 0).
    pub(crate) fn direction(&self, leaf: Leaf, k: usize) -> DVec3 {
        let all = self.samples(leaf, k);
        let lit: Vec<DVec3> = all.iter().copied().filter(|s| s.z > 0.0).collect();
        if lit.is_empty() || lit.len() == all.len() {
            return self.centre(leaf);
        }
        let d = (lit.iter().copied().sum::<DVec3>() / lit.len() as f64).normalize();
        if d.as_vec3().z > 0.0 { d } else { DVec3::new(d.x, d.y, 1e-6).normalize() }
    }

    /// `∫_leaf L_t [z > 0] dω / Ω_leaf` for every frame into `out` (`frames × 3`): the sum over the leaf's k×k
    /// samples above the horizon over k² (the ground blocks the rest, P = 0 there).
    fn average(&self, leaf: Leaf, k: usize, lightings: &Lightings<'_>, out: &mut [f32]) {
        out.fill(0.0);
        let all = self.samples(leaf, k);
        let lit: Vec<DVec3> = all.iter().copied().filter(|s| s.z > 0.0).collect();
        if lit.is_empty() {
            return;
        }
        lightings.average(&lit, out);
        if lit.len() < all.len() {
            let keep = lit.len() as f64 / all.len() as f64;
            for x in out.iter_mut() {
                *x = (f64::from(*x) * keep) as f32;
            }
        }
    }

    /// Whether the whole leaf is above the horizon (its corners and edge midpoints; in practice its edges
    /// bend too little to dip below between them).
    fn above_horizon(&self, leaf: Leaf) -> bool {
        let (lo, side) = self.square(leaf);
        (0..3).all(|a| {
            (0..3).all(|b| {
                let uv = lo + DVec2::new(a as f64, b as f64) * (0.5 * side);
                self.dir(leaf.face, uv).z > 0.0
            })
        })
    }
}

/// A leaf's priority in the refinement heap: its largest energy share, ties broken by arena index (lower first).
#[derive(PartialEq)]
struct Candidate(f64, usize);

impl Eq for Candidate {}

impl Ord for Candidate {
    fn cmp(&self, other: &Self) -> Ordering {
        self.0.total_cmp(&other.0).then_with(|| other.1.cmp(&self.1))
    }
}

impl PartialOrd for Candidate {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// Luminance of an RGB triple (the workspace's weights).
fn luminance(rgb: &[f32]) -> f64 {
    relight::LUMINANCE.iter().zip(rgb).map(|(w, &c)| w * f64::from(c)).sum()
}

/// The samples per leaf side for `cell_samples` lighting samples per cell.
fn side_samples(cell_samples: usize) -> usize {
    (cell_samples.max(1) as f64).sqrt().ceil() as usize
}

/// The leaves of the partition standing in for a `dense`-direction lattice, refined by `importance` (`None`:
/// the base partition) under `lightings`, with their leaf-integrated radiance for every frame of `lightings`.
///
/// # Errors
/// Invalid parameters or no frames.
pub(crate) fn control_samples(
    dense: usize,
    importance: Option<&Importance>,
    lightings: &[(&EnvMap, &Sequence)],
    cell_samples: usize,
    progress: &mut dyn Progress,
) -> anyhow::Result<(ControlDirections, EnvSamples)> {
    let refine_radiance =
        |_: &Partition, _: &[Leaf], rgb| Ok((Lightings::new(lightings).frames(), rgb));
    control(dense, importance, lightings, cell_samples, progress, refine_radiance)
}

/// The control refined by `importance` under `refine_by` (every frame the run's control serves), lit by
/// `lightings` instead (the convergence check's frames): the run's directions with other radiance.
///
/// # Errors
/// Invalid parameters or no frames.
pub(crate) fn control_samples_lit_by(
    dense: usize,
    importance: Option<&Importance>,
    refine_by: &[(&EnvMap, &Sequence)],
    lightings: &[(&EnvMap, &Sequence)],
    cell_samples: usize,
    progress: &mut dyn Progress,
) -> anyhow::Result<(ControlDirections, EnvSamples)> {
    let lit = |partition: &Partition, leaves: &[Leaf], _| {
        let table = Lightings::new(lightings);
        let frames = table.frames();
        ensure!(frames > 0, "no frames to sample");
        let k = side_samples(cell_samples);
        let mut rgb = vec![0.0f32; leaves.len() * frames * 3];
        rgb.par_chunks_mut(frames * 3).zip(leaves).for_each(|(out, &leaf)| {
            partition.average(leaf, k, &table, out);
        });
        Ok((frames, rgb))
    };
    control(dense, importance, refine_by, cell_samples, progress, lit)
}

/// What both `control_samples*` share: the partition for `dense` refined by `importance` under `refine_by`, and
/// its leaves' weighted directions with the radiance `radiance(partition, leaves, refine_rgb)` returns as
/// (frames, `[leaf][frame][rgb]`), where `refine_rgb` is the leaves' radiance under `refine_by`.
fn control(
    dense: usize,
    importance: Option<&Importance>,
    refine_by: &[(&EnvMap, &Sequence)],
    cell_samples: usize,
    progress: &mut dyn Progress,
    radiance: impl FnOnce(&Partition, &[Leaf], Vec<f32>) -> anyhow::Result<(usize, Vec<f32>)>,
) -> anyhow::Result<(ControlDirections, EnvSamples)> {
    let partition = Partition::new(base_resolution(dense));
    let (leaves, rgb, refined) = refine(&partition, importance, refine_by, cell_samples, progress)?;
    let (frames, rgb) = radiance(&partition, &leaves, rgb)?;
    let env = EnvSamples::new(leaves.len(), frames, rgb)?;
    let k = side_samples(cell_samples);
    let dirs: Vec<Vec3> = leaves.iter().map(|&l| partition.direction(l, k).as_vec3()).collect();
    let factors = leaves.iter().map(|&l| Partition::factor(l)).collect();
    let directions =
        ControlDirections::weighted(dirs, factors, partition.base_solid_angle(), refined)?;
    Ok((directions, env))
}

/// The refined leaves in a deterministic order, their radiance `[leaf][frame][rgb]` and the number of base
/// cells split (see the module docs).
pub(crate) fn refine(
    partition: &Partition,
    importance: Option<&Importance>,
    lightings: &[(&EnvMap, &Sequence)],
    cell_samples: usize,
    progress: &mut dyn Progress,
) -> anyhow::Result<(Vec<Leaf>, Vec<f32>, usize)> {
    if let Some(i) = importance {
        i.validate()?;
    }
    let table = Lightings::new(lightings);
    let frames = table.frames();
    ensure!(frames > 0, "no frames to sample");
    let k = side_samples(cell_samples);
    let row = frames * 3;
    let base = partition.base();
    progress.start(base.len() as u64);
    // The arena of every leaf made (split ones drop their radiance) and its radiance.
    let mut arena: Vec<(Leaf, usize)> = base.iter().enumerate().map(|(b, &l)| (l, b)).collect();
    let mut radiance: Vec<Vec<f32>> = base
        .par_iter()
        .map(|&leaf| {
            let mut out = vec![0.0f32; row];
            partition.average(leaf, k, &table, &mut out);
            out
        })
        .collect();
    progress.advance(base.len() as u64);
    let mut split = vec![false; arena.len()];
    let mut refined_base = vec![false; base.len()];
    if let Some(importance) = importance {
        let lit: Vec<bool> =
            base.iter().map(|&l| partition.direction(l, k).as_vec3().z > 0.0).collect();
        let lit_cells = lit.iter().filter(|&&x| x).count().max(1) as f64;
        // Each frame's lit energy, in base-cell units.
        let mut energy = vec![0.0f64; frames];
        for (r, _) in radiance.iter().zip(&lit).filter(|x| *x.1) {
            for (t, e) in energy.iter_mut().enumerate() {
                *e += luminance(&r[t * 3..t * 3 + 3]);
            }
        }
        let share = |r: &[f32], factor: f64| -> f64 {
            (0..frames)
                .filter(|&t| energy[t] > 0.0)
                .map(|t| luminance(&r[t * 3..t * 3 + 3]) * factor / energy[t])
                .fold(0.0, f64::max)
        };
        let eligible = |leaf: Leaf, s: f64| {
            let factor = f64::from(Partition::factor(leaf));
            u32::from(leaf.level) < importance.max_level
                && s >= importance.threshold * factor / lit_cells
                && partition.above_horizon(leaf)
        };
        let mut heap = BinaryHeap::new();
        for (a, ((leaf, _), r)) in arena.iter().zip(&radiance).enumerate() {
            let s = share(r, 1.0);
            if lit[a] && eligible(*leaf, s) {
                heap.push(Candidate(s, a));
            }
        }
        let budget = (importance.budget * lit_cells).floor() as usize;
        let mut extra = 0usize;
        while !heap.is_empty() && extra + 3 <= budget {
            let mut batch = Vec::new();
            while batch.len() < SPLIT_BATCH && extra + 3 <= budget {
                let Some(Candidate(_, a)) = heap.pop() else { break };
                batch.push(a);
                extra += 3;
            }
            let children: Vec<[(Leaf, Vec<f32>); 4]> = batch
                .par_iter()
                .map(|&a| {
                    Partition::children(arena[a].0).map(|c| {
                        let mut out = vec![0.0f32; row];
                        partition.average(c, k, &table, &mut out);
                        (c, out)
                    })
                })
                .collect();
            for (&a, kids) in batch.iter().zip(children) {
                split[a] = true;
                radiance[a] = Vec::new();
                let root = arena[a].1;
                refined_base[root] = true;
                for (c, r) in kids {
                    let index = arena.len();
                    let lit = partition.direction(c, k).as_vec3().z > 0.0;
                    let s = share(&r, f64::from(Partition::factor(c)));
                    arena.push((c, root));
                    radiance.push(r);
                    split.push(false);
                    if lit && eligible(c, s) {
                        heap.push(Candidate(s, index));
                    }
                }
            }
        }
    }
    progress.finish();
    let mut leaves = Vec::with_capacity(arena.len());
    let mut rgb = Vec::with_capacity(arena.len() * row);
    for ((leaf, _), (r, &s)) in arena.iter().zip(radiance.iter().zip(&split)) {
        if !s {
            leaves.push(*leaf);
            rgb.extend_from_slice(r);
        }
    }
    Ok((leaves, rgb, refined_base.iter().filter(|&&x| x).count()))
}

#[cfg(test)]
mod tests;
