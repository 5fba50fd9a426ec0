//! The synthetic scene of the render benchmark (`benches/render.rs`) and of the codec experiment
//! (`examples/codec.rs`), included by both with `#[path]`: an orthographic top view of a unit square of diffuse
//! checkered ground with a hemispherical bump and a floating spherical occluder, plus a white Phong lobe
//! (exponent 20), P(x, ω) = (albedo(x)/π · max(n·ω, 0) + 0.3 · max(r·ω, 0)²⁰) · V(x, ω); and its lighting, a sky
//! gradient with a small sun 10⁴ times brighter.
// Each includer uses part of it.
#![allow(dead_code)]

use glam::{DVec3, Vec3};
use iai_io::{EnvLayout, EnvMap, Orientation};

/// A sphere that can block rays.
pub(crate) struct Sphere {
    pub(crate) center: Vec3,
    pub(crate) radius: f32,
}

impl Sphere {
    /// Whether the ray p + tω, t > 0, hits the sphere (p outside it or on its surface).
    pub(crate) fn blocks(&self, p: Vec3, w: Vec3) -> bool {
        let oc = p - self.center;
        let b = oc.dot(w);
        let c = oc.length_squared() - self.radius * self.radius;
        let disc = b * b - c;
        // Outside the sphere: the nearer intersection must lie ahead; inside it, every ray is blocked.
        disc > 0.0 && (c < -1e-5 || -b - disc.sqrt() > 1e-4 * self.radius)
    }
}

/// What a pixel sees: its surface point, normal, mirror direction of the view, albedo, and whether it lies on
/// the ground (which the bump can shadow).
pub(crate) struct Surface {
    pub(crate) p: Vec3,
    pub(crate) n: Vec3,
    pub(crate) r: Vec3,
    pub(crate) albedo: [f32; 3],
    pub(crate) ground: bool,
}

/// The scene at `width`×`width` pixels.
pub(crate) struct Scene {
    pub(crate) bump: Sphere,
    pub(crate) occluder: Sphere,
    pub(crate) surfaces: Vec<Surface>,
}

impl Scene {
    /// The scene seen at `width`×`width` pixels, row 0 at the top.
    pub(crate) fn new(width: u32) -> Scene {
        let bump = Sphere { center: Vec3::new(0.5, 0.5, 0.0), radius: 0.3 };
        let occluder = Sphere { center: Vec3::new(0.78, 0.28, 0.45), radius: 0.12 };
        let r2 = bump.radius * bump.radius;
        let surfaces = (0..width * width)
            .map(|i| {
                let (x, y) = (i % width, i / width);
                let u = (x as f32 + 0.5) / width as f32;
                let v = 1.0 - (y as f32 + 0.5) / width as f32;
                let d2 = (u - 0.5).powi(2) + (v - 0.5).powi(2);
                let checker = ((u * 8.0) as i32 + (v * 8.0) as i32) % 2 == 0;
                let (p, n, albedo, ground) = if d2 < r2 {
                    let p = Vec3::new(u, v, (r2 - d2).sqrt());
                    (p, (p - bump.center).normalize(), [0.7, 0.7, 0.65], false)
                } else {
                    let albedo = if checker { [0.8, 0.35, 0.2] } else { [0.25, 0.5, 0.8] };
                    (Vec3::new(u, v, 0.0), Vec3::Z, albedo, true)
                };
                Surface { p, n, r: (2.0 * n.z * n - Vec3::Z).normalize(), albedo, ground }
            })
            .collect();
        Scene { bump, occluder, surfaces }
    }

    /// The RGB transport P(x, ω) of surface `s` for light direction `w`.
    pub(crate) fn transport(&self, s: &Surface, w: Vec3) -> [f32; 3] {
        let cos = s.n.dot(w);
        let visible =
            cos > 0.0 && !(s.ground && self.bump.blocks(s.p, w)) && !self.occluder.blocks(s.p, w);
        let (diffuse, spec) = if visible {
            (cos / std::f32::consts::PI, 0.3 * s.r.dot(w).max(0.0).powi(20))
        } else {
            (0.0, 0.0)
        };
        s.albedo.map(|a| a * diffuse + spec)
    }

    /// Reference image of light direction `w`: every pixel's RGB transport.
    pub(crate) fn image(&self, w: Vec3, out: &mut [f32]) {
        for (s, px) in self.surfaces.iter().zip(out.chunks_exact_mut(3)) {
            px.copy_from_slice(&self.transport(s, w));
        }
    }
}

/// The lighting: a sky gradient and a small sun 10⁴ times brighter (512×256 lat-long).
pub(crate) fn sky() -> EnvMap {
    let sun = DVec3::new(0.4, -0.3, 0.87).normalize();
    EnvMap::from_fn(EnvLayout::LatLong, 512, 256, Orientation::IDENTITY, |d| {
        let d = DVec3::from_array(d);
        let up = d.z.max(0.0) as f32;
        let base = [0.3 + 0.5 * up, 0.4 + 0.5 * up, 0.6 + 0.6 * up];
        let s = if d.dot(sun) > 0.995 { 1e4 } else { 0.0 };
        [base[0] + s, base[1] + 0.9 * s, base[2] + 0.8 * s]
    })
    .expect("the sky")
}
