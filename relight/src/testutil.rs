//! Helpers shared by the unit tests: seeded randomness, synthetic IAIs and HDR environments, naive oracles.

use std::path::{Path, PathBuf};

use iai_io::{
    Channels, DirectionSource, EnvLayout, EnvMap, IaiHeader, IaiWriter, LmapReader, Mask,
    Orientation, SampleType,
};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

use crate::pca::TileSource;
use crate::terms::Term;

/// A dense row-major R × M matrix (R = `rows`, M = `m`) served in tiles of `tile_rows` rows: the PCA and
/// clustered-PCA tests' transport.
pub(crate) struct DenseTiles {
    pub values: Vec<f32>,
    pub rows: usize,
    pub m: usize,
    pub tile_rows: usize,
}

impl TileSource for DenseTiles {
    fn columns(&self) -> usize {
        self.m
    }

    fn tiles(&self) -> usize {
        self.rows.div_ceil(self.tile_rows)
    }

    fn first_row(&self, t: usize) -> usize {
        t * self.tile_rows
    }

    fn read(&self, t: usize, buf: &mut Vec<f32>) -> crate::Result<usize> {
        let r = t * self.tile_rows..((t + 1) * self.tile_rows).min(self.rows);
        buf.clear();
        buf.extend_from_slice(&self.values[r.start * self.m..r.end * self.m]);
        Ok(r.len())
    }
}

/// A seeded generator.
pub(crate) fn rng(seed: u64) -> Pcg64 {
    Pcg64::seed_from_u64(seed)
}

/// A scratch directory and a path in it.
pub(crate) fn scratch(name: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join(name);
    (dir, path)
}

/// A synthetic scene description for [`write_iai`].
pub(crate) struct Scene {
    pub width: u32,
    pub height: u32,
    pub channels: Channels,
    pub sample_type: SampleType,
    pub directions: DirectionSource,
    pub masked: bool,
}

impl Scene {
    pub(crate) fn new(directions: DirectionSource) -> Scene {
        Scene {
            width: 6,
            height: 5,
            channels: Channels::Rgb,
            sample_type: SampleType::F32,
            directions,
            masked: true,
        }
    }

    pub(crate) fn mask(&self) -> Option<Mask> {
        self.masked.then(|| Mask::from_fn(self.width, self.height, |x, y| (x + 2 * y) % 5 != 0))
    }
}

/// The unit direction of each light of a direction source.
pub(crate) fn light_dirs(source: &DirectionSource) -> Vec<glam::DVec3> {
    use crate::grid::{Grid, SphereGrid};
    match source {
        DirectionSource::Explicit(d) => {
            d.iter().map(|v| glam::DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64)).collect()
        }
        other => {
            let g = Grid::from_direction_source(other).expect("grid");
            (0..g.texel_count()).map(|t| g.texel_center(t)).collect()
        }
    }
}

/// Writes a synthetic IAI: every pixel has a random normal and albedo, is lit as a clamped cosine with a random
/// glossy lobe, a random shadow pattern, and sees nothing from below z < −0.3 (an opaque ground), so some
/// lightmaps are all zero. Values are positive with a spread of a few orders of magnitude.
pub(crate) fn write_iai(path: &Path, scene: &Scene, seed: u64) -> IaiHeader {
    let mut r = rng(seed);
    let mut header = IaiHeader::new(
        scene.width,
        scene.height,
        scene.channels,
        scene.sample_type,
        scene.directions.clone(),
    );
    header.mask = scene.mask();
    header.metadata.insert("scene".into(), "synthetic".into());
    header.metadata.insert("camera".into(), "{\"model\":\"pinhole\"}".into());
    header.metadata.insert("source".into(), "testutil".into());
    let p = header.covered_pixels();
    let c = scene.channels.count();
    let pixels: Vec<(glam::DVec3, [f64; 3], glam::DVec3, f64, u64)> = (0..p)
        .map(|_| {
            let n = glam::DVec3::new(
                r.random_range(-1.0..1.0),
                r.random_range(-1.0..1.0),
                r.random_range(0.2..1.0),
            )
            .normalize();
            let albedo =
                [r.random_range(0.05..1.0), r.random_range(0.05..1.0), r.random_range(0.05..1.0)];
            let lobe = glam::DVec3::new(
                r.random_range(-1.0..1.0),
                r.random_range(-1.0..1.0),
                r.random_range(-0.2..1.0),
            )
            .normalize();
            (n, albedo, lobe, r.random_range(0.0..20.0), r.random::<u64>())
        })
        .collect();
    let mut w = IaiWriter::create(path, &header).expect("create iai");
    for (i, d) in light_dirs(&scene.directions).into_iter().enumerate() {
        let mut image = vec![0.0f32; p * c];
        for (q, (n, albedo, lobe, gloss, shadow)) in pixels.iter().enumerate() {
            let lit = d.z >= -0.3 && (shadow.wrapping_mul(i as u64 + 1) >> 61) != 0;
            let cos = n.dot(d).max(0.0);
            let spec = gloss * lobe.dot(d).max(0.0).powi(20);
            for ch in 0..c {
                let v = if lit { albedo[ch] / std::f64::consts::PI * cos + spec } else { 0.0 };
                image[q * c + ch] = v as f32;
            }
        }
        w.write_image(&image).expect("write image");
    }
    w.finish().expect("finish iai");
    header
}

/// An HDR lat-long environment spanning more than 1e6: a smooth sky of 0.01–1 and a sun of 1e6 in a disc of
/// radius `sun_radius` radians around `sun`.
pub(crate) fn hdr_env(width: u32, sun: [f64; 3], sun_radius: f64) -> EnvMap {
    let s = glam::DVec3::from_array(sun).normalize();
    EnvMap::from_fn(EnvLayout::LatLong, width, width / 2, Orientation::IDENTITY, |d| {
        let d = glam::DVec3::from_array(d);
        let sky = 0.01 + 0.99 * (0.5 + 0.5 * d.z).powi(3) * (0.7 + 0.3 * d.x.abs());
        let sun_part = if d.angle_between(s) < sun_radius { 1e6 } else { 0.0 };
        [(sky + sun_part) as f32, (sky * 0.9 + sun_part) as f32, (sky * 1.2 + sun_part) as f32]
    })
    .expect("environment")
}

/// Σ over terms of weight · lightmap, read lightmap by lightmap and summed in f64: covered pixels × 3.
pub(crate) fn naive_relight(lmap: &LmapReader, terms: &[Term]) -> Vec<f64> {
    let (p, c) = (lmap.covered_pixels(), lmap.channels());
    let mut out = vec![0.0f64; p * 3];
    let mut lm = vec![0.0f32; p * c];
    for t in terms {
        lmap.read_lightmap_into(t.k as usize, &mut lm).expect("read lightmap");
        for q in 0..p {
            for ch in 0..3 {
                let v = lm[q * c + if c == 1 { 0 } else { ch }] as f64;
                out[q * 3 + ch] += t.weight[ch] as f64 * v;
            }
        }
    }
    out
}

/// ‖a − b‖ / ‖b‖ in f64.
pub(crate) fn rel_l2(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let num: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    let den: f64 = b.iter().map(|y| y * y).sum();
    (num / den).sqrt()
}

/// Overwrites the first f32 sample of reference image `index` of an f32 `.iai` held in `bytes` (checksums are
/// then stale: read it with `ReadOptions::structure_only()`).
pub(crate) fn poke_sample(bytes: &mut [u8], index: usize, value: f32) {
    let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().unwrap()) as usize;
    let (data_offset, stride) = (u64_at(96), u64_at(104));
    let at = data_offset + index * stride;
    bytes[at..at + 4].copy_from_slice(&value.to_le_bytes());
}
