//! Environment lighting of the experiments: the shipped HDR maps, the two synthetic area lights, rotating
//! sequences, and the cell-averaged radiance of the dense control directions.
//!
//! # Maps
//! - Shipped (`data/env/*.exr`, CC0, 1024×512 lat-long, DWAB): read with `iai_io::EnvMap` in Blender's
//!   orientation; the few negative samples left by the lossy compression are clamped to 0 and counted
//!   ([`LoadedMap::clamped`]).
//! - [`EnvSpec::ZenithDisc`] (Fig. 1, "an area light source from above"): a disc of angular radius
//!   [`DISC_RADIUS_DEG`] (10° across) centred on the zenith +z, radiance [`DISC_RADIANCE`], over a uniform dim
//!   sky [`SKY_RADIANCE`] on the whole sphere.
//! - [`EnvSpec::FaceDisc`] (Fig. 18, "a strong area light at a cube-face centre"): the same disc centred on
//!   +x, the centre of cube-map face 0 (+X) on the horizon, where cube-map texels are largest (4.9× a corner
//!   texel at N = 32) and the cube map samples most sparsely. The lower half of the disc is below the horizon:
//!   the ground blocks it for the scenes, but it still counts in the lighting approximation error.
//! - [`EnvSpec::LatitudeDisc`]: the same disc centred at a given latitude on the meridian φ = 0; the
//!   placement sequences turn it about +z to sweep every longitude at that latitude.
//! - [`EnvSpec::Constant`]: uniform radiance (tests, sanity checks).
//!
//! Synthetic maps are lat-long [`SYNTHETIC_WIDTH`] × width/2 pictures made with `EnvMap::from_fn` (each pixel
//! centre inside the disc takes the disc radiance), so they go through the same bilinear lookup as the shipped
//! maps; the capture also writes them as lossless f32 EXR so that other programs read the very same map.
//!
//! # Sequences
//! Frame t of a [`Sequence`] turns its map about +z by α_t = t · step (ARCHITECTURE.md, Conventions):
//! `L_t(ω) = L_0(R_z(−α_t) ω)`, i.e. the map read with `iai_io::Orientation::rotation_z(α_t)`
//! ([`Sequence::orientation`]). A still map is a sequence of one frame.
//!
//! # Cell-averaged radiance of the dense directions
//! A control image is the quadrature `Σ_d P(ω_d) L̄_t(ω_d) 4π/D` over the D spherical-Fibonacci directions.
//! A point sample `L_t(ω_d)` would alias a sun of a few map pixels against the ~1.4° (D = 20,480) lattice: the
//! sun's energy would depend on how close it happens to pass to a lattice point, and jump from frame to
//! frame. Instead `L̄_t(ω_d)` is the mean of the map over the spherical cap of solid angle 4π/D (the cell's
//! area) around ω_d, estimated with [`DEFAULT_CELL_SAMPLES`] fixed stratified, jittered directions
//! ([`cell_pattern`]): equal-area rings in the cap, a golden-angle spiral with a per-direction random
//! rotation (SplitMix64, seed = the direction index). The pattern is the same for every frame and turns with
//! it (`L̄_t(ω_d) = mean_j L_0(R_z(−α_t) s_dj)`), so a frame of a sequence equals the still of its rotated
//! map (to rounding: for lat-long maps a turn about +z is a shift in u, which the lookup exploits). The caps tile the sphere up to their overlap and gaps, so the energy of a small sun is
//! kept within a few percent whatever its position. Directions at or below the horizon get 0: the ground
//! blocks them, so their radiance never enters a control.

use std::path::{Path, PathBuf};

use anyhow::Context;
use glam::{DVec3, Vec3};
use iai_io::{EnvLayout, EnvMap, EnvMapOptions, Orientation, PictureOptions, SampleReport};
use rayon::prelude::*;
use relight::Progress;

use super::control::EnvSamples;
use super::hash::file_sha256;

/// Angular radius of the synthetic discs in degrees (10° across).
pub(crate) const DISC_RADIUS_DEG: f64 = 5.0;

/// Radiance of the synthetic discs (white).
pub(crate) const DISC_RADIANCE: [f32; 3] = [100.0, 100.0, 100.0];

/// Radiance of the synthetic maps' dim sky (uniform over the whole sphere, slightly blue).
pub(crate) const SKY_RADIANCE: [f32; 3] = [0.04, 0.05, 0.08];

/// Width of the synthetic lat-long maps in pixels (height = width / 2): 0.35° pixels, 28 across the disc.
pub(crate) const SYNTHETIC_WIDTH: u32 = 1024;

/// Samples per dense direction for the cell average (see the module docs).
pub(crate) const DEFAULT_CELL_SAMPLES: usize = 32;

/// The direction of the Fig. 18 disc: +x, the centre of cube-map face +X, on the horizon.
pub(crate) const FACE_DISC_DIRECTION: [f64; 3] = [1.0, 0.0, 0.0];

/// Which environment map.
#[derive(Clone, Debug, PartialEq)]
pub enum EnvSpec {
    /// `data/env/<name>.exr`.
    Shipped {
        /// The file stem: `courtyard`, `forest`, `studio` or `sunset`.
        name: String,
    },
    /// The Fig. 1 disc at the zenith over a dim sky.
    ZenithDisc,
    /// The Fig. 18 disc at the centre of cube-map face +X (on the horizon) over a dim sky.
    FaceDisc,
    /// The same disc centred at latitude `latitude_deg` on the meridian φ = 0 (the +x half of the xz plane);
    /// turned about +z by a sequence, it sweeps every longitude at that latitude (the fair-placement test of
    /// Fig. 18: cube-face centres, edges and corners and the positions between).
    LatitudeDisc {
        /// Degrees above the horizon, in (−90, 90).
        latitude_deg: f64,
    },
    /// Uniform radiance.
    Constant {
        /// Linear RGB radiance.
        rgb: [f32; 3],
    },
}

/// A map ready to sample, and where it came from.
#[derive(Clone, Debug)]
pub(crate) struct LoadedMap {
    /// The map in world orientation (identity: Blender's lat-long convention, z up).
    pub(crate) map: EnvMap,
    /// Samples clamped to 0 while reading (negative DWAB ringing; 0 for synthetic maps).
    pub(crate) clamped: SampleReport,
    /// The file it was read from (`None` for synthetic maps until written).
    pub(crate) file: Option<PathBuf>,
}

impl EnvSpec {
    /// A shipped map by name.
    pub fn shipped(name: &str) -> Self {
        EnvSpec::Shipped { name: name.to_owned() }
    }

    /// A short name: the shipped map's stem, `zenith-disc`, `face-disc`, `constant`.
    pub fn name(&self) -> String {
        match self {
            EnvSpec::Shipped { name } => name.clone(),
            EnvSpec::ZenithDisc => "zenith-disc".into(),
            EnvSpec::FaceDisc => "face-disc".into(),
            EnvSpec::LatitudeDisc { latitude_deg } => format!("disc-lat{latitude_deg}"),
            EnvSpec::Constant { .. } => "constant".into(),
        }
    }

    /// The shipped file, if any.
    pub(crate) fn shipped_path(&self, data_dir: &Path) -> Option<PathBuf> {
        match self {
            EnvSpec::Shipped { name } => Some(data_dir.join("env").join(format!("{name}.exr"))),
            _ => None,
        }
    }

    /// Everything that determines the map's samples, for cache keys: the shipped file's SHA-256, or the
    /// synthetic parameters.
    pub(crate) fn key(&self, data_dir: &Path) -> anyhow::Result<serde_json::Value> {
        Ok(match self {
            EnvSpec::Shipped { name } => {
                let path = self.shipped_path(data_dir).unwrap_or_default();
                serde_json::json!({
                    "kind": "shipped",
                    "name": name,
                    "sha256": file_sha256(&path)?,
                    "negative_samples": "clamped to 0",
                    "orientation": "blender lat-long, z up",
                })
            }
            EnvSpec::ZenithDisc | EnvSpec::FaceDisc | EnvSpec::LatitudeDisc { .. } => {
                serde_json::json!({
                    "kind": "synthetic",
                    "name": self.name(),
                    "center": self.disc_center().map(|c| c.to_array()),
                    "radius_deg": DISC_RADIUS_DEG,
                    "disc_radiance": DISC_RADIANCE,
                    "sky_radiance": SKY_RADIANCE,
                    "width": SYNTHETIC_WIDTH,
                })
            }
            EnvSpec::Constant { rgb } => serde_json::json!({"kind": "constant", "rgb": rgb}),
        })
    }

    /// The centre of a synthetic disc.
    pub(crate) fn disc_center(&self) -> Option<DVec3> {
        match self {
            EnvSpec::ZenithDisc => Some(DVec3::Z),
            EnvSpec::FaceDisc => Some(DVec3::from_array(FACE_DISC_DIRECTION)),
            EnvSpec::LatitudeDisc { latitude_deg } => {
                let (s, c) = latitude_deg.to_radians().sin_cos();
                Some(DVec3::new(c, 0.0, s))
            }
            _ => None,
        }
    }

    /// Reads or builds the map.
    ///
    /// # Errors
    /// If a shipped file cannot be read.
    pub(crate) fn load(&self, data_dir: &Path) -> anyhow::Result<LoadedMap> {
        match self {
            EnvSpec::Shipped { .. } => {
                let path = self.shipped_path(data_dir).unwrap_or_default();
                let map = read_map(&path)?;
                Ok(LoadedMap { clamped: map.clamped(), map, file: Some(path) })
            }
            EnvSpec::ZenithDisc | EnvSpec::FaceDisc | EnvSpec::LatitudeDisc { .. } => {
                let center = self.disc_center().unwrap_or(DVec3::Z);
                let cos_radius = DISC_RADIUS_DEG.to_radians().cos();
                let map = EnvMap::from_fn(
                    EnvLayout::LatLong,
                    SYNTHETIC_WIDTH,
                    SYNTHETIC_WIDTH / 2,
                    Orientation::IDENTITY,
                    |d| {
                        if DVec3::from_array(d).dot(center) >= cos_radius {
                            DISC_RADIANCE
                        } else {
                            SKY_RADIANCE
                        }
                    },
                )?;
                Ok(LoadedMap { map, clamped: SampleReport::default(), file: None })
            }
            EnvSpec::Constant { rgb } => {
                let rgb = *rgb;
                let map =
                    EnvMap::from_fn(EnvLayout::LatLong, 8, 4, Orientation::IDENTITY, |_| rgb)?;
                Ok(LoadedMap { map, clamped: SampleReport::default(), file: None })
            }
        }
    }
}

/// Reads an environment map the way the capture does: layout from the aspect ratio, identity orientation,
/// negative and non-finite samples clamped to 0 and counted.
///
/// # Errors
/// If the file cannot be read or decoded.
pub fn read_map(path: &Path) -> anyhow::Result<EnvMap> {
    let options = EnvMapOptions { picture: PictureOptions::clamping(), ..EnvMapOptions::default() };
    EnvMap::read(path, &options).with_context(|| format!("reading {}", path.display()))
}

/// A lighting of the experiments: a map turned about +z by `step_deg` per frame for `frames` frames.
#[derive(Clone, Debug, PartialEq)]
pub struct Sequence {
    /// A short name (`grace`, `stpeter`, `zenith-disc`, …), used in file names.
    pub name: String,
    /// The map.
    pub env: EnvSpec,
    /// Number of frames T ≥ 1.
    pub frames: usize,
    /// Rotation per frame in degrees.
    pub step_deg: f64,
}

impl Sequence {
    /// A still: one frame of `env`, unrotated, named after the map.
    pub fn still(env: EnvSpec) -> Self {
        Self { name: env.name(), env, frames: 1, step_deg: 0.0 }
    }

    /// The rotation of frame `t` in radians, α_t = (t · step_deg)·π/180.
    pub fn angle_rad(&self, t: usize) -> f64 {
        (t as f64 * self.step_deg).to_radians()
    }

    /// The rotation of frame `t` as a map orientation: read the map with it to get `L_t`.
    pub fn orientation(&self, t: usize) -> Orientation {
        Orientation::rotation_z(self.angle_rad(t))
    }

    /// The parameters that determine the frames' radiance, for cache keys.
    pub(crate) fn key(&self, data_dir: &Path) -> anyhow::Result<serde_json::Value> {
        Ok(serde_json::json!({
            "name": self.name,
            "map": self.env.key(data_dir)?,
            "frames": self.frames,
            "step_deg": self.step_deg,
        }))
    }
}

/// The fixed cell pattern of dense direction `index` (unit `dir`): `samples` unit directions spread evenly over
/// the cap of solid angle `cell_solid_angle` around it (see the module docs).
pub(crate) fn cell_pattern(
    dir: DVec3,
    index: usize,
    cell_solid_angle: f64,
    samples: usize,
) -> Vec<DVec3> {
    let dir = dir.normalize();
    let (t, b) = dir.any_orthonormal_pair();
    // The cap of solid angle Ω has 1 − cos α = Ω/2π.
    let one_minus_cos = (cell_solid_angle / std::f64::consts::TAU).min(2.0);
    let mut rng = SplitMix64(index as u64);
    let offset = rng.next_f64() * std::f64::consts::TAU;
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..samples)
        .map(|j| {
            // Stratified in area: ring j holds the fraction [j, j + 1)/S of the cap.
            let u = (j as f64 + rng.next_f64()) / samples as f64;
            let cos = 1.0 - u * one_minus_cos;
            let sin = (1.0 - cos * cos).max(0.0).sqrt();
            let psi = offset + j as f64 * golden;
            (dir * cos + (t * psi.cos() + b * psi.sin()) * sin).normalize()
        })
        .collect()
}

/// SplitMix64 (Steele, Lea, Flood 2014): a tiny seeded generator for the fixed cell jitter.
pub(crate) struct SplitMix64(pub(crate) u64);

impl SplitMix64 {
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1) with 53 random bits.
    pub(crate) fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The cell-averaged radiance `L̄_t(ω_d)` of every dense direction for every frame of every lighting, frames
/// of the lightings concatenated in order (lighting 0's frames first): the `[d][t][rgb]` input of
/// `Capture::render_controls`. Directions with z ≤ 0 get 0: the ground blocks them (see the module docs).
///
/// # Errors
/// If there are no frames.
pub(crate) fn cell_radiance(
    dense: &[Vec3],
    lightings: &[(&EnvMap, &Sequence)],
    cell_samples: usize,
    progress: &mut dyn Progress,
) -> anyhow::Result<EnvSamples> {
    let frames: usize = lightings.iter().map(|(_, seq)| seq.frames).sum();
    anyhow::ensure!(frames > 0, "no frames to sample");
    let cell = 4.0 * std::f64::consts::PI / dense.len().max(1) as f64;
    let samples = cell_samples.max(1);
    let tables: Vec<Option<LatLongTable<'_>>> =
        lightings.iter().map(|(map, _)| LatLongTable::new(map)).collect();
    let mut rgb = vec![0.0f32; dense.len() * frames * 3];
    progress.start(dense.len() as u64);
    // Directions in batches (each in parallel) so that progress is reported as it goes; every direction is
    // computed alone, so the batching does not change a bit.
    const BATCH: usize = 1024;
    for (b, batch) in rgb.chunks_mut(BATCH * frames * 3).enumerate() {
        batch.par_chunks_mut(frames * 3).enumerate().with_min_len(16).for_each(|(i, out)| {
            let d = b * BATCH + i;
            let dir = dense[d].as_dvec3();
            if dir.z <= 0.0 {
                return;
            }
            cell_average(dir, d, cell, samples, lightings, &tables, out);
        });
        progress.advance((batch.len() / (frames * 3)) as u64);
    }
    progress.finish();
    EnvSamples::new(dense.len(), frames, rgb)
}

/// The cell average of dense direction `d` (unit `dir`) for every frame of every lighting, into `out`
/// (`frames × 3`, lighting 0's frames first).
fn cell_average(
    dir: DVec3,
    d: usize,
    cell: f64,
    samples: usize,
    lightings: &[(&EnvMap, &Sequence)],
    tables: &[Option<LatLongTable<'_>>],
    out: &mut [f32],
) {
    let pattern = cell_pattern(dir, d, cell, samples);
    pattern_average(&pattern, lightings, tables, out);
}

/// Lookups of the lightings of a control, for averaging the radiance over any set of sample directions
/// (the importance-sampled controls' leaves, `importance`).
pub(crate) struct Lightings<'a> {
    lightings: &'a [(&'a EnvMap, &'a Sequence)],
    tables: Vec<Option<LatLongTable<'a>>>,
    frames: usize,
}

impl<'a> Lightings<'a> {
    /// Prepares `lightings` (their frames concatenated in order, lighting 0's first).
    pub(crate) fn new(lightings: &'a [(&'a EnvMap, &'a Sequence)]) -> Self {
        let tables = lightings.iter().map(|(map, _)| LatLongTable::new(map)).collect();
        let frames = lightings.iter().map(|(_, seq)| seq.frames).sum();
        Self { lightings, tables, frames }
    }

    /// Total number of frames.
    pub(crate) fn frames(&self) -> usize {
        self.frames
    }

    /// The mean radiance over the unit directions `pattern` in every frame, into `out` (`frames × 3`).
    pub(crate) fn average(&self, pattern: &[DVec3], out: &mut [f32]) {
        pattern_average(pattern, self.lightings, &self.tables, out);
    }
}

/// The mean of the lightings' radiance over the unit directions `pattern` for every frame of every lighting,
/// into `out` (`frames × 3`, lighting 0's frames first).
fn pattern_average(
    pattern: &[DVec3],
    lightings: &[(&EnvMap, &Sequence)],
    tables: &[Option<LatLongTable<'_>>],
    out: &mut [f32],
) {
    let samples = pattern.len();
    let mut positions = Vec::with_capacity(samples);
    let mut t0 = 0;
    for ((map, seq), table) in lightings.iter().zip(tables) {
        let out = &mut out[t0 * 3..(t0 + seq.frames) * 3];
        t0 += seq.frames;
        match table {
            Some(table) => {
                positions.clear();
                positions.extend(pattern.iter().map(|s| table.position(*s)));
                for (t, px) in out.chunks_exact_mut(3).enumerate() {
                    let shift = seq.angle_rad(t) / std::f64::consts::TAU;
                    let mut sum = [0.0f64; 3];
                    for p in &positions {
                        let l = table.lookup(p, shift);
                        for c in 0..3 {
                            sum[c] += f64::from(l[c]);
                        }
                    }
                    for c in 0..3 {
                        px[c] = (sum[c] / samples as f64) as f32;
                    }
                }
            }
            None => {
                for (t, px) in out.chunks_exact_mut(3).enumerate() {
                    let orientation = seq.orientation(t);
                    let mut sum = [0.0f64; 3];
                    for s in pattern {
                        let l = map.radiance(orientation.to_map(s.to_array()));
                        for c in 0..3 {
                            sum[c] += f64::from(l[c]);
                        }
                    }
                    for c in 0..3 {
                        px[c] = (sum[c] / samples as f64) as f32;
                    }
                }
            }
        }
    }
}

/// Bilinear lookups of a lat-long map in world orientation, turned about +z: the same arithmetic as
/// `EnvMap::radiance` (bilinear between pixel centres, wrapping in longitude, blending towards the row mean
/// beyond the first and last row centres), with each sample's row weights and longitude computed once and
/// only the longitude shifted per frame. A turn by α about +z shifts u by α/2π, so frame t of a sequence
/// costs no trigonometry. Agrees with `EnvMap::radiance` of the turned map to rounding (tests).
struct LatLongTable<'a> {
    width: u32,
    height: u32,
    pixels: &'a [f32],
    poles: [[f32; 3]; 2],
}

/// A sample direction prepared for [`LatLongTable::lookup`].
struct LatLongPosition {
    /// u of the unturned direction, in [0, 1).
    u: f64,
    /// The rows to blend and how: (row a, row b or a pole, weight of b).
    rows: (u32, RowB, f64),
}

#[derive(Clone, Copy)]
enum RowB {
    Row(u32),
    Pole(usize),
}

impl<'a> LatLongTable<'a> {
    fn new(map: &'a EnvMap) -> Option<Self> {
        if map.layout() != EnvLayout::LatLong || map.orientation() != Orientation::IDENTITY {
            return None;
        }
        let (width, height) = (map.width(), map.height());
        let pixels = map.pixels();
        let mut poles = [[0.0f32; 3]; 2];
        for (pole, y) in [(0, 0), (1, height - 1)] {
            let mut sum = [0f64; 3];
            for x in 0..width as usize {
                let i = (y as usize * width as usize + x) * 3;
                for c in 0..3 {
                    sum[c] += pixels[i + c] as f64;
                }
            }
            poles[pole] = sum.map(|s| (s / width as f64) as f32);
        }
        Some(Self { width, height, pixels, poles })
    }

    fn position(&self, d: DVec3) -> LatLongPosition {
        let d = d.normalize();
        let u = 0.5 - d.y.atan2(d.x) / std::f64::consts::TAU;
        let u = u - u.floor();
        let v = d.z.clamp(-1.0, 1.0).acos() / std::f64::consts::PI;
        let h = self.height as f64;
        let y = v * h - 0.5;
        let rows = if y < 0.0 {
            (0, RowB::Pole(0), (-y / 0.5).min(1.0))
        } else if y > h - 1.0 {
            (self.height - 1, RowB::Pole(1), ((y - (h - 1.0)) / 0.5).min(1.0))
        } else {
            let y0 = y.floor();
            let ya = y0 as u32;
            (ya, RowB::Row((ya + 1).min(self.height - 1)), y - y0)
        };
        LatLongPosition { u, rows }
    }

    #[inline]
    fn texel(&self, x: u32, y: u32) -> [f32; 3] {
        let i = (y as usize * self.width as usize + x as usize) * 3;
        [self.pixels[i], self.pixels[i + 1], self.pixels[i + 2]]
    }

    /// The radiance at `p` turned by `shift` turns (α/2π) about +z.
    #[inline]
    fn lookup(&self, p: &LatLongPosition, shift: f64) -> [f32; 3] {
        let w = self.width as f64;
        let u = p.u + shift;
        let u = u - u.floor();
        let x = u * w - 0.5;
        let x0 = x.floor();
        let fx = x - x0;
        let wrap = |i: f64| i.rem_euclid(w) as u32;
        let (xa, xb) = (wrap(x0), wrap(x0 + 1.0));
        let row = |r: u32| lerp3(self.texel(xa, r), self.texel(xb, r), fx);
        let (ya, b, fy) = p.rows;
        let second = match b {
            RowB::Row(yb) => row(yb),
            RowB::Pole(k) => self.poles[k],
        };
        lerp3(row(ya), second, fy)
    }
}

fn lerp3(a: [f32; 3], b: [f32; 3], t: f64) -> [f32; 3] {
    std::array::from_fn(|c| (a[c] as f64 + (b[c] as f64 - a[c] as f64) * t) as f32)
}

/// Radiance statistics of a map (luminance Y = 0.2126 R + 0.7152 G + 0.0722 B), weighted by solid angle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MapStats {
    /// ∫ Y dω over the sphere.
    pub energy: f64,
    /// The share of the energy above the horizon (what the scenes can see).
    pub upper_share: f64,
    /// The share of the energy in the brightest 1 % of the sphere's solid angle (compactness).
    pub top1_share: f64,
    /// The share of the energy in the brightest 0.1 % of the sphere's solid angle.
    pub top01_share: f64,
    /// The brightest pixel's Y.
    pub peak: f64,
    /// The median pixel Y (unweighted).
    pub median: f64,
}

/// [`MapStats`] of a lat-long map, from its pixels.
pub fn map_stats(map: &EnvMap) -> MapStats {
    let (w, h) = (map.width() as usize, map.height() as usize);
    let px = map.pixels();
    let mut cells: Vec<(f64, f64, bool)> = Vec::with_capacity(w * h); // (Y, solid angle, upper)
    for y in 0..h {
        let (t0, t1) = (
            std::f64::consts::PI * y as f64 / h as f64,
            std::f64::consts::PI * (y + 1) as f64 / h as f64,
        );
        let omega = std::f64::consts::TAU / w as f64 * (t0.cos() - t1.cos());
        let upper = (t0 + t1) / 2.0 < std::f64::consts::FRAC_PI_2;
        for x in 0..w {
            let p = &px[(y * w + x) * 3..(y * w + x) * 3 + 3];
            let lum =
                0.2126 * f64::from(p[0]) + 0.7152 * f64::from(p[1]) + 0.0722 * f64::from(p[2]);
            cells.push((lum, omega, upper));
        }
    }
    let energy: f64 = cells.iter().map(|c| c.0 * c.1).sum();
    let upper: f64 = cells.iter().filter(|c| c.2).map(|c| c.0 * c.1).sum();
    let mut lums: Vec<f64> = cells.iter().map(|c| c.0).collect();
    lums.sort_by(f64::total_cmp);
    let median = lums[lums.len() / 2];
    let peak = lums.last().copied().unwrap_or(0.0);
    cells.sort_by(|a, b| b.0.total_cmp(&a.0));
    let share = |fraction: f64| {
        let budget = fraction * 4.0 * std::f64::consts::PI;
        let (mut area, mut e) = (0.0, 0.0);
        for c in &cells {
            if area >= budget {
                break;
            }
            area += c.1;
            e += c.0 * c.1;
        }
        e / energy.max(f64::MIN_POSITIVE)
    };
    MapStats {
        energy,
        upper_share: upper / energy.max(f64::MIN_POSITIVE),
        top1_share: share(0.01),
        top01_share: share(0.001),
        peak,
        median,
    }
}

/// A small lat-long preview picture of `map` (2:1, `width` wide), each pixel the mean of 4×4 lookups,
/// exposed so that the solid-angle mean luminance maps to 0.18 (so bright lights clip).
pub(crate) fn write_preview(map: &EnvMap, width: u32, path: &Path) -> anyhow::Result<()> {
    let height = (width / 2).max(1);
    let image = iai_io::Image::from_fn(width, height, 3, |x, y, px| {
        let mut sum = [0.0f64; 3];
        for sy in 0..4 {
            for sx in 0..4 {
                let u = (f64::from(x) + (f64::from(sx) + 0.5) / 4.0) / f64::from(width);
                let v = (f64::from(y) + (f64::from(sy) + 0.5) / 4.0) / f64::from(height);
                let (phi, theta) = ((0.5 - u) * std::f64::consts::TAU, v * std::f64::consts::PI);
                let d = [theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()];
                let l = map.radiance(d);
                for c in 0..3 {
                    sum[c] += f64::from(l[c]) / 16.0;
                }
            }
        }
        for c in 0..3 {
            px[c] = sum[c] as f32;
        }
    });
    let mean = map_stats(map).energy / (4.0 * std::f64::consts::PI);
    let exposure_ev = if mean > 0.0 { (0.18 / mean).log2() as f32 } else { 0.0 };
    image
        .write_png(path, &iai_io::picture::PngOptions { exposure_ev, ..Default::default() })
        .with_context(|| format!("writing {}", path.display()))
}

#[cfg(test)]
mod tests;
