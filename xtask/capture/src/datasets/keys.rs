//! Cache keys: the parameters of each dataset as JSON, their SHA-256, and the folder names.

use std::path::Path;

use glam::Vec3;
use relight::SphereGrid;
use serde_json::{Value, json};

use super::config::{CaptureConfig, ControlSpec, IaiSpec, PREVIEW_WIDTH};
use crate::directions::grid_label;
use crate::env::Sequence;
use crate::hash::file_sha256;
use crate::importance::Importance;
use crate::mesh::UpAxis;
use crate::scene::{Material, Scene, SceneKind};

pub(crate) fn vec3(v: Vec3) -> Value {
    json!([v.x, v.y, v.z])
}

/// A material as JSON (the `.iai` metadata and the cache keys).
pub(crate) fn material_json(m: &Material) -> Value {
    match *m {
        Material::Diffuse { albedo } => {
            json!({"model": "lambert", "albedo": vec3(albedo), "f_r": "albedo/pi"})
        }
        Material::Glossy { albedo, specular, exponent } => json!({
            "model": "lambert + normalised blinn-phong",
            "albedo": vec3(albedo),
            "specular": vec3(specular),
            "exponent": exponent,
            "f_r": "albedo/pi + specular (s + 8)/(8 pi) max(n.h, 0)^s, h = normalize(to_light + to_eye)",
        }),
    }
}

/// Everything about a scene that changes captured bytes: kind, mesh file hash, triangles, materials, ground,
/// camera.
pub(crate) fn scene_key(kind: &SceneKind, scene: &Scene, data_dir: &Path) -> anyhow::Result<Value> {
    let (kind_json, file) = match kind {
        SceneKind::Teapot { tessellation } => (
            json!({"kind": "teapot", "tessellation": tessellation}),
            data_dir.join("mesh/teapot.bpt"),
        ),
        SceneKind::Bunny => (json!({"kind": "bunny", "up": "y"}), data_dir.join("mesh/bunny.obj")),
        SceneKind::Obj { path, up } => (
            json!({"kind": "obj", "up": match up { UpAxis::Y => "y", UpAxis::Z => "z" }}),
            path.clone(),
        ),
    };
    Ok(json!({
        "name": scene.name,
        "source": kind_json,
        "mesh_sha256": file_sha256(&file)?,
        "triangles": scene.object.triangles.len(),
        "material": material_json(&scene.material),
        "ground": {"half_size": scene.ground.half_size, "albedo": vec3(scene.ground.albedo)},
        "camera": serde_json::from_str::<Value>(&scene.camera.recorded().to_json())?,
    }))
}

pub(crate) fn lighting_keys(config: &CaptureConfig) -> anyhow::Result<Vec<Value>> {
    config.lightings.iter().map(|l| l.key(&config.data_dir)).collect()
}

pub(crate) fn env_params(light_keys: &[Value], version: u32) -> Value {
    json!({
        "kind": "env",
        "capture_version": version,
        "lightings": light_keys,
        "preview_width": PREVIEW_WIDTH,
    })
}

pub(crate) fn iai_params(
    config: &CaptureConfig,
    spec: &IaiSpec,
    scene: &Scene,
    version: u32,
) -> anyhow::Result<Value> {
    Ok(json!({
        "kind": "iai",
        "capture_version": version,
        "scene": scene_key(&spec.scene, scene, &config.data_dir)?,
        "width": config.resolution,
        "height": config.resolution,
        "grid": spec.grid.kind().to_string(),
        "n": spec.grid.n(),
        "directions": "texel centres in texel order",
        "sample_type": "f32",
    }))
}

pub(crate) fn iai_name(config: &CaptureConfig, spec: &IaiSpec, scene: &Scene, key: &str) -> String {
    format!("iai-{}-{}-{}px-{}", scene.name, grid_label(&spec.grid), config.resolution, &key[..16])
}

pub(crate) fn control_params(
    config: &CaptureConfig,
    spec: &ControlSpec,
    scene: &Scene,
    light_keys: &[Value],
    version: u32,
) -> anyhow::Result<Value> {
    let mut params = json!({
        "kind": "control",
        "capture_version": version,
        "scene": scene_key(&spec.scene, scene, &config.data_dir)?,
        "width": config.resolution,
        "height": config.resolution,
        "dense": spec.dense,
        "dense_lattice": "spherical fibonacci",
        "cell_samples": config.cell_samples,
        "lightings": light_keys,
        "background": 0,
    });
    // Only importance-sampled controls carry the key, so a uniform control's key is what it always was.
    if let Some(importance) = &spec.importance {
        params["importance"] = importance.key();
    }
    Ok(params)
}

pub(crate) fn control_name(
    config: &CaptureConfig,
    spec: &ControlSpec,
    scene: &Scene,
    key: &str,
) -> String {
    let lattice = if spec.importance.is_some() { "is" } else { "" };
    format!(
        "control-{}-d{}{lattice}-{}px-{}",
        scene.name,
        spec.dense,
        config.resolution,
        &key[..16]
    )
}

/// The parameters of the control-convergence images of `scene` (`kind`) at `resolution`² pixels for `controls`
/// (D and refinement) lit by `lightings` (the run's lightings refine the importance-sampled ones).
pub(crate) fn convergence_params(
    config: &CaptureConfig,
    kind: &SceneKind,
    scene: &Scene,
    resolution: u32,
    controls: &[(usize, Option<Importance>)],
    lightings: &[Sequence],
    version: u32,
) -> anyhow::Result<Value> {
    let refined_by =
        if controls.iter().any(|c| c.1.is_some()) { lighting_keys(config)? } else { Vec::new() };
    let lightings: Vec<Value> =
        lightings.iter().map(|l| l.key(&config.data_dir)).collect::<anyhow::Result<_>>()?;
    Ok(json!({
        "kind": "convergence",
        "capture_version": version,
        "scene": scene_key(kind, scene, &config.data_dir)?,
        "width": resolution,
        "height": resolution,
        "controls": controls.iter().map(|(d, importance)| json!({
            "dense": d,
            "dense_lattice": "spherical fibonacci",
            "importance": importance.as_ref().map(Importance::key),
        })).collect::<Vec<_>>(),
        "cell_samples": config.cell_samples,
        "lightings": lightings,
        "refined_by": refined_by,
        "background": 0,
    }))
}

pub(crate) fn convergence_name(scene: &Scene, resolution: u32, key: &str) -> String {
    format!("convergence-{}-{resolution}px-{}", scene.name, &key[..16])
}
