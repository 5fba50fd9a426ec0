//! Bright sources as interpolated directional lights (issue 17): under a sun or compact studio lights the
//! grid's own discretisation is most of the error, because brute force snaps each texel's light to the
//! texel's centre. Here the few texels holding at least [`BRIGHT_SHARE`] of a frame's energy are taken out of
//! the lighting and each is relit as one directional light of its energy at its energy centroid, with the
//! reference image there interpolated bilinearly between the four nearest texel centres of its face (Masselus
//! et al., EGSR 2004: interpolate reflectance functions between sampled directions). The rest is relit as
//! before: by every term (brute force, the floor) or by the top M′ wavelet terms of the rest's lighting.
//!
//! Per bright texel i of a frame: the weight w_i = L̄_i ΔΩ_i (RGB, the area-sampled radiance the brute force
//! uses), the centroid ω̄_i = normalise(Σ_s Y(L(ω_s)) ΔΩ_s ω_s) over a [`CENTROID_SAMPLES`]² grid of
//! sub-texel points (ΔΩ_s the exact sub-texel solid angle on the cube map, equal on the isocube), and the
//! image w_i · P̃(ω̄_i), P̃ = Σ_j b_j P_j over the four texel centres around ω̄_i's face coordinates (clamped
//! to the face, so within half a texel of a face edge it is linear or nearest). The cost of a frame: the M′
//! lightmaps plus four reference images per bright texel, which the report states beside the error and
//! compares with plain wavelets at M′ + 4·(bright texels) terms.

use anyhow::Context;
use glam::{DVec2, DVec3};
use iai_io::{IaiReader, LmapReader};
use relight::metrics::image_error;
use relight::{
    Grid, LUMINANCE, Lighting, LightingBasis, LightingTransform, Progress, Projector, Renderer,
    SphereGrid,
};

use std::fmt::Write as _;

use report::{Cell, Spread, Table, format_sig};

use super::config::{PaperConfig, SCENES, SEQUENCES, setting_name};
use super::experiments::{BruteImages, Controls, DecodedLighting, area_selector, render_released};
use super::lightmaps::LmapFile;
use super::method::Method;
use super::samples::{AREA, Choice, Key, Metric, Results, Sample};

/// A texel is bright when it holds at least this share of its frame's energy (Rec. 709 luminance × ΔΩ).
pub(crate) const BRIGHT_SHARE: f64 = 0.01;

/// Sub-texel points per side for a bright texel's energy centroid.
pub(crate) const CENTROID_SAMPLES: usize = 8;

/// The count at which the bright sources are compared with plain wavelets: 200, or the largest measured count
/// below it when M is smaller.
pub(crate) fn main_count(cfg: &PaperConfig, m: usize) -> usize {
    cfg.counts_below(m).into_iter().filter(|&c| c <= 200).max().unwrap_or(1)
}

/// Rec. 709 luminance ([`relight::LUMINANCE`], the selection priorities' weights).
fn luminance(c: [f64; 3]) -> f64 {
    LUMINANCE[0] * c[0] + LUMINANCE[1] * c[1] + LUMINANCE[2] * c[2]
}

/// The texels holding at least [`BRIGHT_SHARE`] of the energy of the quadrature weights `weights`
/// (L̄ ΔΩ per texel), ascending.
pub(crate) fn bright_texels(weights: &[[f64; 3]]) -> Vec<usize> {
    let total: f64 = weights.iter().map(|&w| luminance(w).max(0.0)).sum();
    if total <= 0.0 {
        return Vec::new();
    }
    (0..weights.len()).filter(|&i| luminance(weights[i]) >= BRIGHT_SHARE * total).collect()
}

/// The energy centroid of texel `index` of `grid` under the radiance `radiance(ω)` (world directions), from a
/// [`CENTROID_SAMPLES`]² grid of sub-texel points weighted by their solid angle; the texel centre if the
/// texel is black.
pub(crate) fn energy_centroid(
    grid: &Grid,
    index: usize,
    radiance: &dyn Fn(DVec3) -> [f64; 3],
) -> DVec3 {
    let n = grid.n() as usize;
    let (face, col, row) = (index / (n * n), index % n, (index / n) % n);
    let s = CENTROID_SAMPLES;
    let mut sum = DVec3::ZERO;
    for a in 0..s {
        for b in 0..s {
            let uv = DVec2::new(
                (col as f64 + (a as f64 + 0.5) / s as f64) / n as f64,
                (row as f64 + (b as f64 + 0.5) / s as f64) / n as f64,
            );
            let dir = grid.dir(face as u8, uv);
            // Solid angle per unit uv: constant on the equal-area grids; (1 + x² + y²)^(−3/2) on
            // the cube map's face plane x, y ∈ [−1, 1] (the same for every face).
            let jacobian = match grid.kind() {
                relight::GridKind::Isocube
                | relight::GridKind::Octahedral
                | relight::GridKind::Healpix => 1.0,
                relight::GridKind::Cubemap => {
                    let (x, y) = (2.0 * uv.x - 1.0, 2.0 * uv.y - 1.0);
                    (1.0 + x * x + y * y).powf(-1.5)
                }
            };
            sum += dir * (luminance(radiance(dir)).max(0.0) * jacobian);
        }
    }
    if sum.length_squared() > 0.0 { sum.normalize() } else { grid.texel_center(index) }
}

/// The four texels around `dir` on its face and their bilinear weights (summing to 1): face coordinates
/// clamped to the span of the face's texel centres.
pub(crate) fn bilinear_texels(grid: &Grid, dir: DVec3) -> [(usize, f64); 4] {
    let n = grid.n() as usize;
    let (face, uv) = grid.face_uv(dir);
    let last = (n - 1) as f64;
    let (x, y) =
        ((uv.x * n as f64 - 0.5).clamp(0.0, last), (uv.y * n as f64 - 0.5).clamp(0.0, last));
    let (c0, r0) = (
        (x.floor() as usize).min(n.saturating_sub(2)),
        (y.floor() as usize).min(n.saturating_sub(2)),
    );
    let (fx, fy) = (x - c0 as f64, y - r0 as f64);
    let index = |c: usize, r: usize| {
        let centre = DVec2::new((c as f64 + 0.5) / n as f64, (r as f64 + 0.5) / n as f64);
        grid.texel_index(grid.dir(face, centre))
    };
    let (c1, r1) = ((c0 + 1).min(n - 1), (r0 + 1).min(n - 1));
    [
        (index(c0, r0), (1.0 - fx) * (1.0 - fy)),
        (index(c1, r0), fx * (1.0 - fy)),
        (index(c0, r1), (1.0 - fx) * fy),
        (index(c1, r1), fx * fy),
    ]
}

/// Adds `scale[c] · image` (covered pixels × 3 or × 1) into `out` (covered pixels × 3), in f64.
fn add_scaled(out: &mut [f64], image: &[f32], channels: usize, scale: [f64; 3]) {
    for (p, px) in out.chunks_exact_mut(3).enumerate() {
        for (c, v) in px.iter_mut().enumerate() {
            let stored = if channels == 1 { 0 } else { c };
            *v += scale[c] * f64::from(image[p * channels + stored]);
        }
    }
}

/// The bright-source experiment for one Haar set under its sequences, on the frames its floor was measured
/// (`brute`, from `image_errors`): per frame [`Metric::ImageBright`] at count M (brute force of the rest +
/// bright texels interpolated, against the floor's plain brute force) and at the report's main count M′
/// (the rest's top M′ area-weighted wavelet terms + bright texels), [`Metric::ImageBrightPlain`] at M′ (plain
/// wavelets at M′ + 4·B terms, B the frame's bright texels: the same number of images read) and
/// [`Metric::BrightTexels`] (B; count 0).
///
/// # Errors
/// Read, projection or render errors.
#[allow(clippy::too_many_arguments)]
pub(crate) fn bright_errors(
    cfg: &PaperConfig,
    file: &LmapFile,
    lmap: &LmapReader,
    sequences: &[DecodedLighting<'_>],
    controls: &[Controls],
    brute: &BruteImages,
    progress: &mut dyn Progress,
) -> anyhow::Result<Vec<Sample>> {
    // Streamed (verified on open, images read one at a time): the experiment reads a few images per frame.
    let iai = IaiReader::open_streaming(&file.iai, &iai_io::ReadOptions::default())
        .with_context(|| format!("reading {}", file.iai.display()))?;
    let grid = file.grid;
    let channels = iai.channels();
    let covered = iai.covered_pixels();
    let m = lmap.lightmap_count();
    let count = main_count(cfg, m);
    let transform = LightingTransform::new(&LightingBasis::from_lmap(lmap.header())?)?;
    let solid_angles = grid.solid_angles();
    let renderer = Renderer::new(lmap);
    // The selector depends only on the set: one for every frame.
    let mut selector = area_selector(cfg, lmap);
    let mut image = vec![0.0f32; covered * channels];
    let mut rendered = vec![0.0f32; renderer.output_len()];
    let mut out = Vec::new();
    progress.start(brute.len() as u64);
    for seq in sequences {
        let Some(ctrl) = controls.iter().find(|c| c.lighting == seq.name()) else { continue };
        let projector = Projector::for_lmap(lmap.header(), &seq.map, cfg.sampling)?;
        let mut lighting = projector.new_lighting();
        let mut rest = Lighting::new(&transform);
        for (_, t, floor_image) in brute.iter().filter(|b| b.0 == seq.name()) {
            let Some(control) = ctrl.frames.iter().find(|f| f.0 == *t).map(|f| &f.1) else {
                continue;
            };
            projector.project_into(seq.data.angle_rad(*t), &mut lighting)?;
            let weights: Vec<[f64; 3]> = lighting
                .radiance()
                .iter()
                .zip(&solid_angles)
                .map(|(l, &w)| [l[0] * w, l[1] * w, l[2] * w])
                .collect();
            let bright = bright_texels(&weights);
            let orientation = seq.data.sequence.orientation(*t);
            let radiance = |d: DVec3| {
                let l = seq.map.radiance(orientation.to_map(d.to_array()));
                [f64::from(l[0]), f64::from(l[1]), f64::from(l[2])]
            };
            // The bright part: −w_i P_i (what brute force gave the texel) and + w_i P̃(ω̄_i).
            let mut correction = vec![0.0f64; covered * 3];
            let mut bright_part = vec![0.0f64; covered * 3];
            for &i in &bright {
                let w = weights[i];
                iai.read_image_into(i, &mut image)?;
                add_scaled(&mut correction, &image, channels, [-w[0], -w[1], -w[2]]);
                let centroid = energy_centroid(&grid, i, &radiance);
                for (j, b) in bilinear_texels(&grid, centroid) {
                    if b == 0.0 {
                        continue;
                    }
                    iai.read_image_into(j, &mut image)?;
                    add_scaled(&mut bright_part, &image, channels, [w[0] * b, w[1] * b, w[2] * b]);
                }
            }
            let floor_bright: Vec<f32> = floor_image
                .iter()
                .zip(correction.iter().zip(&bright_part))
                .map(|(&f, (&c, &b))| (f64::from(f) + c + b) as f32)
                .collect();
            let key = |choice, metric| {
                Key::new(&file.scene, seq.name(), file.method, file.n(), choice, metric)
            };
            out.push(Sample {
                key: key(Choice::All, Metric::ImageBright),
                count: m,
                frame: *t,
                value: image_error(&floor_bright, control)?,
            });
            out.push(Sample {
                key: key(Choice::All, Metric::BrightTexels),
                count: 0,
                frame: *t,
                value: bright.len() as f64,
            });
            // The rest by its top M′ wavelet terms, plus the bright part.
            let mut rest_radiance = lighting.radiance().to_vec();
            for &i in &bright {
                rest_radiance[i] = [0.0; 3];
            }
            transform.forward(&rest_radiance, &mut rest)?;
            let terms = selector.select(rest.coefficients(), count)?;
            render_released(&renderer, lmap, &terms, &mut rendered)?;
            let with_bright: Vec<f32> = rendered
                .iter()
                .zip(&bright_part)
                .map(|(&r, &b)| (f64::from(r) + b) as f32)
                .collect();
            out.push(Sample {
                key: key(AREA, Metric::ImageBright),
                count,
                frame: *t,
                value: image_error(&with_bright, control)?,
            });
            // Plain wavelets reading as many images: M′ + 4 B lightmaps.
            let plain = selector.select(lighting.coefficients(), count + 4 * bright.len())?;
            render_released(&renderer, lmap, &plain, &mut rendered)?;
            out.push(Sample {
                key: key(AREA, Metric::ImageBrightPlain),
                count,
                frame: *t,
                value: image_error(&rendered, control)?,
            });
            progress.advance(1);
        }
    }
    progress.finish();
    Ok(out)
}

/// One setting × grid × N of the bright-source experiment, means over the frames measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct BrightRow {
    pub(crate) scene: &'static str,
    pub(crate) seq: &'static str,
    pub(crate) method: Method,
    pub(crate) n: u32,
    /// Bright texels per frame.
    pub(crate) texels: f64,
    /// The brute-force floor and the floor with the bright texels interpolated.
    pub(crate) floor: f64,
    pub(crate) floor_bright: f64,
    /// At the main count: plain area-weighted wavelets, the rest's wavelets + the bright texels, and plain
    /// wavelets reading as many images (mean and worst frame of each).
    pub(crate) plain: Spread,
    pub(crate) bright: Spread,
    pub(crate) matched: Spread,
}

/// The experiment's rows from the run, for every setting, Haar method and N it measured.
pub(crate) fn bright_rows(cfg: &PaperConfig, r: &Results) -> Vec<BrightRow> {
    let mut rows = Vec::new();
    for scene in SCENES {
        for seq in SEQUENCES {
            for n in [cfg.n, cfg.n_fine] {
                for method in [Method::IsoSw, Method::Csw] {
                    let m = 6 * (n as usize).pow(2);
                    let count = main_count(cfg, m);
                    let key = |choice, metric| Key::new(scene, seq, method, n, choice, metric);
                    let (
                        Some(texels),
                        Some(floor),
                        Some(floor_bright),
                        Some(plain),
                        Some(bright),
                        Some(matched),
                    ) = (
                        r.mean(&key(Choice::All, Metric::BrightTexels), 0),
                        r.floor(scene, seq, method, n, m),
                        r.mean(&key(Choice::All, Metric::ImageBright), m),
                        r.spread(&key(AREA, Metric::Image), count),
                        r.spread(&key(AREA, Metric::ImageBright), count),
                        r.spread(&key(AREA, Metric::ImageBrightPlain), count),
                    )
                    else {
                        continue;
                    };
                    rows.push(BrightRow {
                        scene,
                        seq,
                        method,
                        n,
                        texels,
                        floor,
                        floor_bright,
                        plain,
                        bright,
                        matched,
                    });
                }
            }
        }
    }
    rows
}

/// The report's table of the bright-source experiment.
pub(crate) fn bright_table(cfg: &PaperConfig, r: &Results) -> Table {
    let count = main_count(cfg, cfg.coefficient_count());
    let mut t = Table::new([
        "setting".to_owned(),
        "grid".to_owned(),
        "N".to_owned(),
        "bright texels per frame".to_owned(),
        "brute-force floor".to_owned(),
        "floor, bright interpolated".to_owned(),
        "floor ratio".to_owned(),
        format!("area-weighted at {count}"),
        format!("rest at {count} + bright"),
        format!("plain at {count} + 4 per bright texel"),
        "matched plain / bright (mean)".to_owned(),
        "(worst frame)".to_owned(),
    ]);
    for row in bright_rows(cfg, r) {
        t.row([
            Cell::text(setting_name(row.scene, row.seq)),
            Cell::text(row.method.grid_name()),
            Cell::int(i64::from(row.n)),
            Cell::num(row.texels, 3),
            Cell::num(row.floor, 3),
            Cell::num(row.floor_bright, 3),
            Cell::num(row.floor / row.floor_bright, 2),
            Cell::num(row.plain.mean, 3),
            Cell::num(row.bright.mean, 3),
            Cell::num(row.matched.mean, 3),
            Cell::num(row.matched.mean / row.bright.mean, 2),
            Cell::num(row.matched.max / row.bright.max, 2),
        ]);
    }
    t
}

/// What the bright-source experiment shows, computed from the run: where interpolating the bright texels
/// lowers the floor and the error at the main count, against plain wavelets reading as many images, and
/// whether it reaches 2× lower mean and worst-frame error than the better of IsoSW and CSW at equal reads.
pub(crate) fn bright_sentence(cfg: &PaperConfig, r: &Results) -> String {
    let rows = bright_rows(cfg, r);
    if rows.is_empty() {
        return "The bright-source experiment was not run.".to_owned();
    }
    let count = main_count(cfg, cfg.coefficient_count());
    let range = |v: &[f64]| {
        let (lo, hi) =
            v.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &x| (lo.min(x), hi.max(x)));
        format!("{}–{}×", format_sig(lo, 2), format_sig(hi, 2))
    };
    let floors: Vec<f64> = rows.iter().map(|x| x.floor / x.floor_bright).collect();
    let lower_floor = floors.iter().filter(|&&x| x > 1.0).count();
    let gains: Vec<f64> = rows.iter().map(|x| x.matched.mean / x.bright.mean).collect();
    let better = gains.iter().filter(|&&x| x > 1.0).count();
    let mut text = format!(
        "Relighting the texels that hold at least {}% of a frame's energy as directional lights at their energy centroids, interpolated between texel centres, lowers the brute-force floor in {lower_floor} of {} grid settings (floor over the new floor: {}); at {count} terms of the rest plus the bright texels, the mean error is lower than plain area-weighted wavelets reading as many images (M′ + 4 per bright texel) in {better} of {} (their error over its: {}).",
        format_sig(100.0 * BRIGHT_SHARE, 2),
        rows.len(),
        range(&floors),
        rows.len(),
        range(&gains),
    );
    // The goal: ≥ 2× lower mean and worst-frame error than the better of IsoSW and CSW at equal reads, per
    // setting and N (both grids' bright variants count as "ours").
    let (mut settings, mut reached) = (0, 0);
    let mut shortfall: Vec<f64> = Vec::new();
    for scene in SCENES {
        for seq in SEQUENCES {
            for n in [cfg.n, cfg.n_fine] {
                let set: Vec<&BrightRow> =
                    rows.iter().filter(|x| x.scene == scene && x.seq == seq && x.n == n).collect();
                if set.len() < 2 {
                    continue;
                }
                settings += 1;
                let best_plain_mean =
                    set.iter().map(|x| x.matched.mean).fold(f64::INFINITY, f64::min);
                let best_plain_max =
                    set.iter().map(|x| x.matched.max).fold(f64::INFINITY, f64::min);
                let ours_mean = set.iter().map(|x| x.bright.mean).fold(f64::INFINITY, f64::min);
                let ours_max = set.iter().map(|x| x.bright.max).fold(f64::INFINITY, f64::min);
                let factor = (best_plain_mean / ours_mean).min(best_plain_max / ours_max);
                if factor >= 2.0 {
                    reached += 1;
                } else {
                    shortfall.push(factor);
                }
            }
        }
    }
    if settings > 0 {
        write!(
            text,
            " Against the better of IsoSW and CSW reading as many images, the better bright variant is at least 2× lower in both mean and worst-frame error in {reached} of {settings} settings (scene, lighting and N)"
        )
        .expect("writing to a String");
        if shortfall.is_empty() {
            text.push('.');
        } else {
            write!(
                text,
                "; where it is not, the smaller of the two factors is {}.",
                range(&shortfall)
            )
            .expect("writing to a String");
        }
    }
    text
}

#[cfg(test)]
mod tests;
