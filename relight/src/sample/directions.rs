//! Point and supersampled sampling: weighted sample directions per texel (on the grid refined S×S times), looked
//! up in any map, and the same lookups precomputed for a lat-long map, where a rotation about z only shifts the
//! column coordinate.

use std::f64::consts::{PI, TAU};

use glam::DVec3;
use iai_io::{EnvLayout, EnvMap};
use rayon::prelude::*;

use super::huge::HugeBuffer;
use super::rotation::z_rotation;
use crate::error::{Error, Result};
use crate::grid::{Grid, SphereGrid};

/// Point and supersampled lookups in a lat-long map with every fetch coordinate precomputed: a rotation about
/// z only shifts the column coordinate. Reproduces `EnvMap::radiance` (bilinear between pixel centres, wrapping
/// across the seam, blending towards the row mean between the first or last row's centres and the pole).
#[derive(Clone)]
pub(super) struct LatLongBilinear {
    w: usize,
    beta: f64,
    /// The map's rows with a row of the north pole's value above and of the south pole's below.
    padded: HugeBuffer<[f32; 3]>,
    /// Per sample: the column coordinate u·w − ½ at zero rotation, and the two padded rows and the weight
    /// of the second.
    x_base: Vec<f64>,
    rows: Vec<(u32, u32, f64)>,
    weights: Vec<f64>,
    per_texel: usize,
}

impl LatLongBilinear {
    pub(super) fn new(dirs: &Directions, env: &EnvMap) -> Option<LatLongBilinear> {
        if env.layout() != EnvLayout::LatLong {
            return None;
        }
        let beta = z_rotation(env)?;
        let (w, h) = (env.width() as usize, env.height() as usize);
        let px = env.pixels();
        let row_mean = |y: usize| -> [f32; 3] {
            let mut sum = [0f64; 3];
            for x in 0..w {
                for c in 0..3 {
                    sum[c] += px[(y * w + x) * 3 + c] as f64;
                }
            }
            sum.map(|s| (s / w as f64) as f32)
        };
        let mut padded = HugeBuffer::zeroed(w * (h + 2));
        let (north, rest) = padded.split_at_mut(w);
        let (rows, south) = rest.split_at_mut(w * h);
        north.fill(row_mean(0));
        rows.iter_mut().zip(px.chunks_exact(3)).for_each(|(o, p)| *o = [p[0], p[1], p[2]]);
        south.fill(row_mean(h - 1));
        let (wf, hf) = (w as f64, h as f64);
        let mut x_base = Vec::with_capacity(dirs.dirs.len());
        let mut rows = Vec::with_capacity(dirs.dirs.len());
        for d in &dirs.dirs {
            let d = d.normalize();
            let u = 0.5 - d.y.atan2(d.x) / TAU;
            let u = u - u.floor();
            x_base.push(u * wf - 0.5);
            let y = d.z.clamp(-1.0, 1.0).acos() / PI * hf - 0.5;
            rows.push(if y < 0.0 {
                (1, 0, (-y / 0.5).min(1.0))
            } else if y > hf - 1.0 {
                (h as u32, h as u32 + 1, ((y - (hf - 1.0)) / 0.5).min(1.0))
            } else {
                let y0 = y.floor();
                let ya = y0 as usize;
                (ya as u32 + 1, (ya + 1).min(h - 1) as u32 + 1, y - y0)
            });
        }
        Some(LatLongBilinear {
            w,
            beta,
            padded,
            x_base,
            rows,
            weights: dirs.weights.clone(),
            per_texel: dirs.per_texel,
        })
    }

    pub(super) fn sample(&self, rotation: f64, out: &mut [[f64; 3]]) {
        let (w, wf) = (self.w, self.w as f64);
        let turns = (rotation + self.beta) / TAU;
        let shift = (turns - turns.floor()) * wf;
        let lerp = |a: [f32; 3], b: [f32; 3], t: f64| -> [f32; 3] {
            std::array::from_fn(|c| (a[c] as f64 + (b[c] as f64 - a[c] as f64) * t) as f32)
        };
        let pt = self.per_texel;
        out.par_chunks_mut(64).enumerate().for_each(|(chunk, out)| {
            for (o, t) in out.iter_mut().zip(chunk * 64..) {
                let mut acc = [0.0; 3];
                for s in t * pt..(t + 1) * pt {
                    let x = self.x_base[s] + shift;
                    // ⌊x⌋ without a call to floor (a library call on baseline x86-64): x ≥ −½, and `as`
                    // truncates towards zero.
                    let xa = x as i64 - i64::from(x < 0.0);
                    let fx = x - xa as f64;
                    let xa = if xa < 0 {
                        xa + w as i64
                    } else if xa >= w as i64 {
                        xa - w as i64
                    } else {
                        xa
                    };
                    let xa = (xa as usize).min(w - 1);
                    let xb = if xa + 1 == w { 0 } else { xa + 1 };
                    let (ra, rb, ty) = self.rows[s];
                    let (ra, rb) = (ra as usize * w, rb as usize * w);
                    let top = lerp(self.padded[ra + xa], self.padded[ra + xb], fx);
                    let bottom = lerp(self.padded[rb + xa], self.padded[rb + xb], fx);
                    let l = lerp(top, bottom, ty);
                    let wgt = self.weights[s];
                    for c in 0..3 {
                        acc[c] += wgt * l[c] as f64;
                    }
                }
                *o = acc;
            }
        });
    }
}

/// Weighted sample directions, `per_texel` consecutive samples per texel.
#[derive(Clone)]
pub(super) struct Directions {
    dirs: Vec<DVec3>,
    weights: Vec<f64>,
    per_texel: usize,
}

impl Directions {
    pub(super) fn new(grid: &Grid, per_side: u32) -> Result<Directions> {
        let s = per_side as usize;
        if !(1..=64).contains(&per_side) {
            return Err(Error::argument(format!(
                "supersampling {per_side} per side not in 1..=64"
            )));
        }
        let fine = grid.refined(per_side)?;
        let n = grid.n() as usize;
        let fine_n = n * s;
        let m = grid.texel_count();
        let mut dirs = Vec::with_capacity(m * s * s);
        let mut weights = Vec::with_capacity(m * s * s);
        for t in 0..m {
            let (face, rest) = (t / (n * n), t % (n * n));
            let (i, j) = (rest % n, rest / n);
            let start = weights.len();
            for b in 0..s {
                for a in 0..s {
                    let fi = (face * fine_n + j * s + b) * fine_n + i * s + a;
                    dirs.push(fine.texel_center(fi));
                    weights.push(if s == 1 { 1.0 } else { fine.texel_solid_angle(fi) });
                }
            }
            let total: f64 = weights[start..].iter().sum();
            weights[start..].iter_mut().for_each(|w| *w /= total);
        }
        Ok(Directions { dirs, weights, per_texel: s * s })
    }

    pub(super) fn sample(
        &self,
        out: &mut [[f64; 3]],
        radiance: &(impl Fn(DVec3) -> [f64; 3] + Sync),
    ) {
        let pt = self.per_texel;
        out.par_chunks_mut(64).enumerate().for_each(|(chunk, out)| {
            for (o, t) in out.iter_mut().zip(chunk * 64..) {
                let mut acc = [0.0; 3];
                for s in t * pt..(t + 1) * pt {
                    let l = radiance(self.dirs[s]);
                    let w = self.weights[s];
                    for c in 0..3 {
                        acc[c] += w * l[c];
                    }
                }
                *o = acc;
            }
        });
    }
}
