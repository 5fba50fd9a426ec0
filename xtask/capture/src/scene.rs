//! The scenes: an object mesh with a material, standing on a finite diffuse ground plane, seen by a fixed camera.
//!
//! | scene | object | material | camera |
//! |---|---|---|---|
//! | TEAPOT | `data/mesh/teapot.bpt`, 12×12 quads per patch by default (9,120 triangles) | terracotta glossy: albedo (0.55, 0.20, 0.08), Blinn–Phong specular 0.25 grey, exponent 200 | azimuth −65°, elevation 25°, vertical fov 35° |
//! | BUNNY | `data/mesh/bunny.obj`, +Y up converted to z up | diffuse clay (0.80, 0.74, 0.62) | azimuth −140° (the bunny faces −x), elevation 20°, vertical fov 35° |
//! | `--mesh PATH` | any OBJ through `tobj`, `--up` y (default) or z | diffuse clay, as BUNNY | as BUNNY |
//!
//! Every object is moved to stand on the ground (lowest point at z = 0, centred on the z axis).
//! The ground is the square `|x|, |y| ≤ 3·r` at z = 0 (r = the object's bounding radius), diffuse grey 0.5.
//! The camera looks at the centre of the object's bounding box from a distance at which its bounding
//! sphere fills 90 % of the vertical field of view; the far edge of the ground is in view, so the sky above
//! it is uncovered.
//!
//! **The ground as an occluder.** For lights above the horizon (ω_z > 0) a ray leaving any point at z ≥ 0
//! never meets the plane z = 0 again, so the ground casts no shadow on the object, finite or not.
//! For lights at or below the horizon (ω_z ≤ 0) the ground's underside blocks them: the plane is treated
//! as extending to the horizon, so a finite ground cannot let grazing light from below reach the object.
//! Both facts together make V(x, ω) = \[ω_z > 0\] · (no object triangle in the way).

use std::path::Path;

use anyhow::Context;
use glam::Vec3;

use super::camera::Camera;
use super::mesh::{Mesh, UpAxis};
use super::teapot::BezierPatches;

/// A surface material. Radiance under a unit-radiance directional light from ω is `f_r · max(n·ω, 0)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Material {
    /// Lambertian: `f_r = albedo / π`.
    Diffuse {
        /// RGB reflectance in [0, 1].
        albedo: Vec3,
    },
    /// Lambertian plus a normalised Blinn–Phong lobe:
    /// `f_r = albedo/π + specular · (s + 8)/(8π) · max(n·h, 0)^s`, `h = normalize(ω + ω_o)`.
    ///
    /// The lobe's width in light directions is about `2/√s` radians (σ); at s = 200 that is 8°, about three
    /// times the 2.6° spacing of the 6144-direction grids, so a highlight is sampled by several lights and
    /// does not alias as the environment rotates (Beckmann/GGX roughness ≈ √(2/(s + 2)) ≈ 0.1).
    Glossy {
        /// Diffuse RGB reflectance.
        albedo: Vec3,
        /// Specular RGB reflectance (albedo + specular ≤ 1 per channel).
        specular: Vec3,
        /// Blinn–Phong exponent s.
        exponent: f32,
    },
}

impl Material {
    /// The BRDF times the cosine, `f_r(ω_o, ω) · max(n·ω, 0)`, for unit `n`, `to_light` and `to_eye`.
    #[inline]
    pub(crate) fn reflect(&self, n: Vec3, to_light: Vec3, to_eye: Vec3) -> Vec3 {
        let cos = n.dot(to_light);
        if cos <= 0.0 {
            return Vec3::ZERO;
        }
        match *self {
            Material::Diffuse { albedo } => albedo * (cos * std::f32::consts::FRAC_1_PI),
            Material::Glossy { albedo, specular, exponent } => {
                let h = (to_light + to_eye).normalize_or_zero();
                let nh = n.dot(h).max(0.0);
                let lobe = (exponent + 8.0) / (8.0 * std::f32::consts::PI) * nh.powf(exponent);
                (albedo * std::f32::consts::FRAC_1_PI + specular * lobe) * cos
            }
        }
    }
}

/// The finite ground square at z = 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Ground {
    /// Half the side of the square `|x|, |y| ≤ half_size`.
    pub(crate) half_size: f32,
    /// Diffuse RGB reflectance.
    pub(crate) albedo: Vec3,
}

/// One scene: object, its material, the ground, the camera.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Scene {
    /// A short name (`teapot`, `bunny`, or the OBJ's file stem).
    pub(crate) name: String,
    /// The object, standing on the ground.
    pub(crate) object: Mesh,
    /// The object's material.
    pub(crate) material: Material,
    /// The ground plane.
    pub(crate) ground: Ground,
    /// The fixed camera.
    pub(crate) camera: Camera,
}

/// Which scene to build.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SceneKind {
    /// The glossy Utah teapot with `tessellation × tessellation` quads per patch.
    Teapot {
        /// Quads per patch side.
        tessellation: u32,
    },
    /// The diffuse Stanford bunny.
    Bunny,
    /// A user OBJ mesh, diffuse.
    Obj {
        /// The file.
        path: std::path::PathBuf,
        /// Its up axis.
        up: UpAxis,
    },
}

impl SceneKind {
    /// The scene's name, as datasets are looked up by it: `teapot`, `bunny`, or a user mesh's file stem (`mesh`
    /// without one).
    pub fn name(&self) -> String {
        match self {
            SceneKind::Teapot { .. } => "teapot".into(),
            SceneKind::Bunny => "bunny".into(),
            SceneKind::Obj { path, .. } => {
                path.file_stem().map_or("mesh".into(), |s| s.to_string_lossy().into_owned())
            }
        }
    }
}

/// The teapot's default tessellation (quads per patch side): 12 gives 9,120 triangles, 48 segments around
/// the body (smooth silhouettes at 256²; shading normals are analytic). The per-direction shadow pass costs
/// time per triangle, so finer is slower.
pub(crate) const TEAPOT_TESSELLATION: u32 = 12;

/// The teapot's material (see the module table).
pub(crate) const TEAPOT_MATERIAL: Material = Material::Glossy {
    albedo: Vec3::new(0.55, 0.20, 0.08),
    specular: Vec3::splat(0.25),
    exponent: 200.0,
};

/// The bunny's (and user meshes') material.
pub(crate) const CLAY: Material = Material::Diffuse { albedo: Vec3::new(0.80, 0.74, 0.62) };

/// The ground's albedo.
pub(crate) const GROUND_ALBEDO: Vec3 = Vec3::splat(0.5);

impl Scene {
    /// Builds a scene, reading meshes from `data_dir` (the repository's `data/`).
    pub(crate) fn load(kind: &SceneKind, data_dir: &Path) -> anyhow::Result<Self> {
        match kind {
            SceneKind::Teapot { tessellation } => {
                let path = data_dir.join("mesh/teapot.bpt");
                let text = std::fs::read_to_string(&path)
                    .with_context(|| format!("reading {}", path.display()))?;
                let mesh = BezierPatches::parse(&text)
                    .with_context(|| format!("parsing {}", path.display()))?
                    .tessellate(*tessellation)?;
                Self::standing(
                    &kind.name(),
                    mesh,
                    TEAPOT_MATERIAL,
                    -65f32.to_radians(),
                    25f32.to_radians(),
                )
            }
            SceneKind::Bunny => {
                let mesh = Mesh::from_obj(&data_dir.join("mesh/bunny.obj"), UpAxis::Y)?;
                Self::standing(&kind.name(), mesh, CLAY, -140f32.to_radians(), 20f32.to_radians())
            }
            SceneKind::Obj { path, up } => {
                let mesh = Mesh::from_obj(path, *up)?;
                Self::standing(&kind.name(), mesh, CLAY, -140f32.to_radians(), 20f32.to_radians())
            }
        }
    }

    /// Puts `mesh` on the ground and frames it from `azimuth`, `elevation` (radians) with a 35° field of view.
    ///
    /// # Errors
    /// If the mesh gives no camera (a bounding radius of zero, or not finite).
    pub(crate) fn standing(
        name: &str,
        mut mesh: Mesh,
        material: Material,
        azimuth: f32,
        elevation: f32,
    ) -> anyhow::Result<Self> {
        mesh.place_on_ground();
        let (lo, hi) = mesh.bounds();
        let center = (lo + hi) / 2.0;
        let radius = ((hi - lo) / 2.0).length();
        let camera = Camera::framing(center, radius, azimuth, elevation, 35.0, 0.9)
            .with_context(|| format!("{name}: framing the camera (bounding radius {radius})"))?;
        let ground = Ground { half_size: 3.0 * radius, albedo: GROUND_ALBEDO };
        Ok(Self { name: name.to_owned(), object: mesh, material, ground, camera })
    }

    /// The radius of the object's bounding sphere (about the centre of its bounding box).
    pub(crate) fn object_radius(&self) -> f32 {
        let (lo, hi) = self.object.bounds();
        ((hi - lo) / 2.0).length()
    }
}
