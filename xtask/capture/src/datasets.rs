//! Every dataset the paper's experiments need, made once and cached by content: [`ensure`].
//!
//! A dataset is a folder under the output directory (default `target/paper/data/`) whose name ends in the
//! first 16 hex digits of the SHA-256 of its parameters ([`dataset_key`]): everything that changes its bytes
//! (scene and mesh file hash, material, camera, resolution, grid and N, environment map file hashes or synthetic
//! parameters, T, step, D, cell samples, and [`CAPTURE_VERSION`]). A folder that exists is complete (each is
//! built under a temporary name and renamed when done), so a second run reuses it unless `fresh` is set.
//!
//! | folder | contents |
//! |---|---|
//! | `env-<hash>/` | `sequences.json` (map, file, clamped samples and the angle of every frame of every lighting), `maps/<lighting>.exr` (the synthetic maps, f32), `previews/<lighting>.png`, `manifest.json` |
//! | `iai-<scene>-<grid>-n<N>-<W>px-<hash>/` | `<scene>.iai` (f32 RGB, coverage mask, metadata), `mask.png`, `reference.png` (one reference image), `manifest.json` |
//! | `control-<scene>-d<D>-<W>px-<hash>/` | `frames/<lighting>/<t:04>.exr` (f32 RGB, background 0), `mask.png`, `previews/<lighting>.png` (frame 0), `manifest.json` |
//! | `convergence-<scene>-<W>px-<hash>/` | `images.f32` (the control-convergence check's frames, [`convergence_controls`]), `manifest.json` |
//! | `datasets.json` | the index of the last run: every path above |
//!
//! Each `manifest.json` lists the parameters, the files with their sizes, the wall time of each stage with
//! shadow rays per second, the git revision, and the key.

mod config;
mod files;
mod index;
mod keys;
mod scenes;

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, bail, ensure as check};
use glam::Vec3;
use iai_io::picture::ExrPrecision;
use iai_io::{Channels, EnvMap, IaiHeader, IaiWriter, Image, Mask, SampleType};
use relight::{Grid, Progress, SphereGrid};
use serde_json::{Value, json};

use config::{CAPTURE_VERSION, PREVIEW_WIDTH};
pub use config::{CaptureConfig, ControlSpec, IaiSpec, PLACEMENT_SEQUENCES, Scale};
pub use files::git_revision;
use files::{
    Build, frame_file, full_image, is_complete, mean, read_mask, write_json, write_mask,
    write_preview_png,
};
pub use index::{ControlDataset, Datasets, IaiDataset, LightingData, StageReport};
pub(crate) use keys::material_json;
use keys::{
    control_name, control_params, convergence_name, convergence_params, env_params, iai_name,
    iai_params, lighting_keys,
};
use scenes::Scenes;

use crate::control::{ControlDirections, EnvSamples};
use crate::directions::{fibonacci_sphere, grid_label, texel_directions};
use crate::env::{self, Sequence};
use crate::hash::dataset_key;
use crate::importance::{self, Importance};
use crate::progress::Bars;
use crate::scene::{Material, Scene};
use crate::transport::Capture;

/// Makes (or reuses) every dataset of `config` and says where they are. Progress bars go to stderr if `bars` is
/// [`Bars::Shown`].
///
/// # Errors
/// Invalid configurations, unreadable inputs, and I/O errors, each with the file or stage in the message.
pub fn ensure(config: &CaptureConfig, bars: Bars) -> anyhow::Result<Datasets> {
    config.validate()?;
    let out = &config.out_dir;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let repo_root = config.data_dir.parent().unwrap_or(&config.data_dir).to_path_buf();
    let mut stages = Vec::new();
    let mut scenes = Scenes { loaded: Vec::new() };

    // Lightings: maps, sequences.json, previews.
    let light_keys = lighting_keys(config)?;
    let env_params = env_params(&light_keys, CAPTURE_VERSION);
    let env_key = dataset_key(&env_params);
    let env_dir = out.join(format!("env-{}", &env_key[..16]));
    let mut maps: Vec<Option<EnvMap>> = vec![None; config.lightings.len()];
    if config.fresh || !is_complete(&env_dir) {
        let start = Instant::now();
        let mut build = Build::start(out, format!("env-{}", &env_key[..16]), env_params, env_key)?;
        let mut entries = Vec::new();
        for (i, l) in config.lightings.iter().enumerate() {
            let loaded = l.env.load(&config.data_dir)?;
            if loaded.file.is_none() {
                let path = build.path(&format!("maps/{}.exr", l.name))?;
                let image = Image::from_pixels(
                    loaded.map.width(),
                    loaded.map.height(),
                    3,
                    loaded.map.pixels().to_vec(),
                )?;
                image.write_exr(&path, ExrPrecision::F32)?;
            }
            env::write_preview(
                &loaded.map,
                PREVIEW_WIDTH,
                &build.path(&format!("previews/{}.png", l.name))?,
            )?;
            let stats = env::map_stats(&loaded.map);
            entries.push(json!({
                "name": l.name,
                "map": l.env.name(),
                "map_file": match &loaded.file {
                    Some(f) => f.strip_prefix(&repo_root).unwrap_or(f).to_string_lossy().into_owned(),
                    None => format!("maps/{}.exr", l.name),
                },
                "map_key": l.env.key(&config.data_dir)?,
                "clamped_negative_samples": loaded.clamped.negative,
                "clamped_non_finite_samples": loaded.clamped.non_finite,
                "frames": l.frames,
                "step_deg": l.step_deg,
                "angles_deg": (0..l.frames).map(|t| t as f64 * l.step_deg).collect::<Vec<_>>(),
                "angles_rad": (0..l.frames).map(|t| l.angle_rad(t)).collect::<Vec<_>>(),
                "stats": {
                    "energy_luminance": stats.energy,
                    "upper_hemisphere_share": stats.upper_share,
                    "brightest_1pct_share": stats.top1_share,
                    "brightest_0.1pct_share": stats.top01_share,
                    "peak_luminance": stats.peak,
                    "median_luminance": stats.median,
                },
            }));
            maps[i] = Some(loaded.map);
        }
        let sequences = json!({
            "convention": "frame t reads the map with iai_io::Orientation::rotation_z(angles_rad[t]): \
                L_t(w) = L_0(R_z(-angle) w), a feature at longitude phi moves to phi + angle; \
                maps are read in their native (Blender lat-long, z up) orientation with negative and \
                non-finite samples clamped to 0 (EnvMapOptions { picture: PictureOptions::clamping() }); \
                map_file is relative to the repository root for shipped maps, to this folder for synthetic ones",
            "lightings": entries,
        });
        write_json(&build.path("sequences.json")?, &sequences)?;
        build.stage("environment maps", start.elapsed().as_secs_f64(), 0);
        stages.extend(build.finish("env", &repo_root, Value::Null)?);
    }
    let sequences: Value = serde_json::from_str(
        &std::fs::read_to_string(env_dir.join("sequences.json"))
            .with_context(|| format!("reading {}", env_dir.join("sequences.json").display()))?,
    )?;
    let mut lightings = Vec::new();
    for (i, l) in config.lightings.iter().enumerate() {
        let entry = &sequences["lightings"][i];
        check!(
            entry["name"] == l.name.as_str(),
            "{}: lighting {i} is not {}",
            env_dir.display(),
            l.name
        );
        let map_path = match l.env.shipped_path(&config.data_dir) {
            Some(p) => p,
            None => env_dir.join("maps").join(format!("{}.exr", l.name)),
        };
        lightings.push(LightingData {
            sequence: l.clone(),
            map_path,
            clamped_negative: entry["clamped_negative_samples"].as_u64().unwrap_or(0),
            clamped_non_finite: entry["clamped_non_finite_samples"].as_u64().unwrap_or(0),
            preview: env_dir.join("previews").join(format!("{}.png", l.name)),
        });
    }

    // IAIs.
    let mut iais = Vec::new();
    for spec in &config.iais {
        let si = scenes.get(&spec.scene, &config.data_dir)?;
        let scene = &scenes.loaded[si].1;
        let params = iai_params(config, spec, scene, CAPTURE_VERSION)?;
        let key = dataset_key(&params);
        let name = iai_name(config, spec, scene, &key);
        let scene_name = scene.name.clone();
        let dir = out.join(&name);
        let file = format!("{scene_name}.iai");
        let cached = !config.fresh && is_complete(&dir);
        if !cached {
            let scene = scenes.loaded[si].1.clone();
            let capture = scenes.capture(si, config.resolution)?;
            let build = Build::start(out, name, params, key)?;
            stages.extend(capture_iai(&scene, capture, spec.grid, build, &file, &repo_root, bars)?);
        }
        iais.push(IaiDataset {
            scene: scene_name,
            grid: spec.grid,
            path: dir.join(&file),
            dir,
            cached,
        });
    }

    // Controls.
    let mut controls = Vec::new();
    // Each (D, refinement) pair's directions and radiance are computed once and shared by the scenes.
    let mut env_samples: BTreeMap<(usize, String), (ControlDirections, EnvSamples)> =
        BTreeMap::new();
    for spec in &config.controls {
        let si = scenes.get(&spec.scene, &config.data_dir)?;
        let scene = &scenes.loaded[si].1;
        let params = control_params(config, spec, scene, &light_keys, CAPTURE_VERSION)?;
        let key = dataset_key(&params);
        let scene_name = scene.name.clone();
        let name = control_name(config, spec, scene, &key);
        let dir = out.join(&name);
        let cached = !config.fresh && is_complete(&dir);
        if !cached {
            let build = Build::start(out, name, params, key)?;
            let set_key = (spec.dense, format!("{:?}", spec.importance));
            let mut env_stage = None;
            if let std::collections::btree_map::Entry::Vacant(entry) =
                env_samples.entry(set_key.clone())
            {
                // Maps not loaded in this run (a cached env folder) are read from their files: the
                // shipped ones, and the synthetic ones as written (f32 EXR, lossless).
                for (map, l) in maps.iter_mut().zip(&lightings) {
                    if map.is_none() {
                        *map = Some(env::read_map(&l.map_path)?);
                    }
                }
                let start = Instant::now();
                let pairs: Vec<(&EnvMap, &Sequence)> = maps
                    .iter()
                    .zip(&config.lightings)
                    .map(|(m, l)| (m.as_ref().expect("loaded above"), l))
                    .collect();
                let set = match &spec.importance {
                    None => {
                        let dense = fibonacci_sphere(spec.dense);
                        let samples = env::cell_radiance(
                            &dense,
                            &pairs,
                            config.cell_samples,
                            &mut bars.stage("env cell averages", "dirs"),
                        )?;
                        (ControlDirections::uniform(&dense), samples)
                    }
                    Some(importance) => importance::control_samples(
                        spec.dense,
                        Some(importance),
                        &pairs,
                        config.cell_samples,
                        &mut bars.stage("importance-sampled leaves", "cells"),
                    )?,
                };
                let stage = match &spec.importance {
                    None => format!("env cell averages (D = {})", spec.dense),
                    Some(_) => format!(
                        "importance-sampled leaves ({} of {} base cells split, {} directions)",
                        set.0.refined(),
                        6 * importance::base_resolution(spec.dense).pow(2),
                        set.0.len()
                    ),
                };
                env_stage = Some((stage, start.elapsed().as_secs_f64()));
                entry.insert(set);
            }
            let (dense, samples) = &env_samples[&set_key];
            let scene_label = scenes.loaded[si].1.name.clone();
            let capture = scenes.capture(si, config.resolution)?;
            stages.extend(render_control_set(
                capture,
                &scene_label,
                dense,
                samples,
                &config.lightings,
                env_stage,
                build,
                &repo_root,
                bars,
            )?);
        }
        let mask = read_mask(&dir.join("mask.png"))?;
        let frames = config
            .lightings
            .iter()
            .map(|l| (0..l.frames).map(|t| dir.join(frame_file(&l.name, t))).collect())
            .collect();
        // Older manifests (uniform controls) have no "directions": D.
        let directions = files::read_manifest(&dir)
            .ok()
            .and_then(|m| m["details"]["directions"].as_u64())
            .map_or(spec.dense, |d| d as usize);
        controls.push(ControlDataset {
            scene: scene_name,
            dense: spec.dense,
            importance: spec.importance,
            directions,
            dir,
            mask,
            frames,
            lightings: config.lightings.iter().map(|l| l.name.clone()).collect(),
            cached,
        });
    }

    let datasets = Datasets {
        out_dir: out.clone(),
        resolution: config.resolution,
        env_dir,
        lightings,
        iais,
        controls,
        stages,
    };
    write_index(&datasets)?;
    Ok(datasets)
}

/// The `.iai` of one scene on one grid, streamed image by image.
fn capture_iai(
    scene: &Scene,
    capture: &Capture,
    grid: Grid,
    mut build: Build,
    file: &str,
    repo_root: &Path,
    bars: Bars,
) -> anyhow::Result<Vec<StageReport>> {
    let dirs = texel_directions(&grid);
    let label = grid_label(&grid);
    let mut header = IaiHeader::new(
        capture.width(),
        capture.height(),
        Channels::Rgb,
        SampleType::F32,
        grid.direction_source(),
    );
    let mask = Mask::from_bools(capture.width(), capture.height(), &capture.coverage_mask());
    check!(mask.covered_count() > 0, "{}: no pixel sees the scene", scene.name);
    header.mask = Some(mask.clone());
    let meta = &mut header.metadata;
    meta.insert("scene".into(), scene.name.clone());
    scene.camera.recorded().insert_into(meta);
    meta.insert(
        "units".into(),
        "radiance per unit-radiance directional light (1/sr): P = V f_r max(n.w, 0); \
         relight with sum_i P(w_i) L(w_i) dOmega_i, in the environment map's units"
            .into(),
    );
    meta.insert(
        "material".into(),
        json!({
            "object": material_json(&scene.material),
            "ground": material_json(&Material::Diffuse { albedo: scene.ground.albedo }),
        })
        .to_string(),
    );
    meta.insert(
        "direction_frame".into(),
        format!(
            "world, right-handed, z up; light i is the centre of texel i of the {} grid, N = {}",
            grid.kind(),
            grid.n()
        ),
    );
    meta.insert(
        "source".into(),
        format!(
            "isocube-relight `cargo xtask capture` (capture version {CAPTURE_VERSION}): ray cast with exact \
             visibility (watertight shadow rays, ground blocks lights at or below the horizon), {} triangles",
            scene.object.triangles.len()
        ),
    );
    meta.insert("capture_key".into(), build.key.clone());
    let path = build.path(file)?;
    let mut writer = IaiWriter::create(&path, &header)?;
    // A preview: the light closest to 45° elevation, 60° round from the camera's azimuth.
    let eye = scene.camera.eye() - scene.camera.target();
    let azimuth = eye.y.atan2(eye.x) + 60f32.to_radians();
    let preview_dir = glam::DVec3::new(
        f64::from(azimuth.cos()) * 0.5f64.sqrt(),
        f64::from(azimuth.sin()) * 0.5f64.sqrt(),
        0.5f64.sqrt(),
    );
    let preview_index = grid.texel_index(preview_dir);
    let mut preview = None;
    let stats = capture.capture_images(
        &dirs,
        &mut bars.stage(&format!("{} {label}", scene.name), "dirs"),
        |k, image| {
            if k == preview_index {
                preview = Some(image.to_vec());
            }
            writer.write_image(image).with_context(|| format!("writing reference image {k}"))
        },
    )?;
    let start = Instant::now();
    writer.finish().with_context(|| format!("finishing {}", path.display()))?;
    let finish = start.elapsed().as_secs_f64();
    build.stage(&format!("{} {label} capture", scene.name), stats.seconds, stats.rays);
    build.stage(&format!("{} {label} fsync+rename", scene.name), finish, 0);
    write_mask(&mask, &build.path("mask.png")?)?;
    if let Some(p) = preview {
        write_preview_png(&full_image(&mask, &p), mean(&p), &build.path("reference.png")?)?;
    }
    let details = json!({
        "covered_pixels": mask.covered_count(),
        "directions": dirs.len(),
        "preview_light": {"index": preview_index, "direction": dirs[preview_index].to_array()},
        "bytes_per_reference_image": mask.covered_count() * 12,
    });
    build.finish("iai", repo_root, details)
}

/// The control frames of one scene for every lighting, from one `render_controls` over all frames at once.
#[allow(clippy::too_many_arguments)]
fn render_control_set(
    capture: &Capture,
    scene_name: &str,
    dense: &ControlDirections,
    samples: &EnvSamples,
    lightings: &[Sequence],
    env_stage: Option<(String, f64)>,
    mut build: Build,
    repo_root: &Path,
    bars: Bars,
) -> anyhow::Result<Vec<StageReport>> {
    if let Some((stage, s)) = env_stage {
        build.stage(&stage, s, 0);
    }
    let (frames, stats) = capture.render_controls(
        dense,
        samples,
        &mut bars.stage(&format!("{scene_name} control"), "dirs"),
    )?;
    build.stage(
        &format!("{scene_name} control transport ({} directions)", dense.len()),
        stats.transport.seconds,
        stats.transport.rays,
    );
    build.stage(
        &format!("{scene_name} control GEMM ({} frames)", frames.frames()),
        stats.gemm_seconds,
        0,
    );
    let mask = Mask::from_bools(capture.width(), capture.height(), &capture.coverage_mask());
    let start = Instant::now();
    let total: usize = lightings.iter().map(|l| l.frames).sum();
    if total != frames.frames() {
        bail!("{} control frames for {total} lighting frames", frames.frames());
    }
    let mut bar = bars.stage(&format!("{scene_name} control EXR"), "frames");
    bar.start(total as u64);
    let mut offset = 0;
    let mut means = Vec::new();
    for l in lightings {
        for t in 0..l.frames {
            let values = frames.frame(offset + t);
            let image = full_image(&mask, values);
            image.write_exr(build.path(&frame_file(&l.name, t))?, ExrPrecision::F32)?;
            if t == 0 {
                let m = mean(values);
                means.push(json!({"lighting": l.name, "frame0_mean": m}));
                write_preview_png(&image, m, &build.path(&format!("previews/{}.png", l.name))?)?;
            }
            bar.advance(1);
        }
        offset += l.frames;
    }
    bar.finish();
    build.stage(&format!("{scene_name} control EXR writing"), start.elapsed().as_secs_f64(), 0);
    write_mask(&mask, &build.path("mask.png")?)?;
    let details = json!({
        "covered_pixels": mask.covered_count(),
        "lit_dense_directions": stats.transport.directions,
        "directions": dense.len(),
        "refined_cells": dense.refined(),
        "frames": total,
        "gemm_gflop": stats.gemm_flops / 1e9,
        "gemm_gflop_per_second": if stats.gemm_seconds > 0.0 { stats.gemm_flops / stats.gemm_seconds / 1e9 } else { 0.0 },
        "frame0_means": means,
    });
    build.finish("control", repo_root, details)
}

/// `datasets.json` in the output folder: every path of this run, relative to it.
fn write_index(d: &Datasets) -> anyhow::Result<()> {
    let rel = |p: &Path| p.strip_prefix(&d.out_dir).unwrap_or(p).to_string_lossy().into_owned();
    let index = json!({
        "capture_version": CAPTURE_VERSION,
        "resolution": d.resolution,
        "env": rel(&d.env_dir),
        "lightings": d.lightings.iter().map(|l| json!({
            "name": l.sequence.name,
            "map": l.sequence.env.name(),
            "map_path": l.map_path.to_string_lossy(),
            "frames": l.sequence.frames,
            "step_deg": l.sequence.step_deg,
            "clamped_negative_samples": l.clamped_negative,
            "preview": rel(&l.preview),
        })).collect::<Vec<_>>(),
        "iais": d.iais.iter().map(|i| json!({
            "scene": i.scene, "grid": i.grid.kind().to_string(), "n": i.grid.n(), "path": rel(&i.path),
        })).collect::<Vec<_>>(),
        "controls": d.controls.iter().map(|c| json!({
            "scene": c.scene, "dense": c.dense, "dir": rel(&c.dir), "mask": rel(&c.dir.join("mask.png")),
            "frames": "frames/<lighting>/<t:04>.exr",
        })).collect::<Vec<_>>(),
    });
    write_json(&d.out_dir.join("datasets.json"), &index)
}

#[cfg(test)]
mod tests;

/// One control of the convergence check: its frames (each covered pixels × 3) and its number of directions.
pub type ConvergenceControl = (Vec<Vec<f32>>, usize);

/// The control-convergence check's images (issues 14 and 19): `scene` at `resolution`² pixels, lit by
/// `lightings` (each a sequence whose frames are the ones to check), rendered once per control of `controls`
/// (D and refinement, as [`ControlSpec`] has them): the spherical-Fibonacci lattice of D directions, or the
/// partition refined as the run's is (by every frame of every lighting of `config`), each cell- or
/// leaf-averaged as the run's controls are. Returns the scene's name and, per control, the frames of every
/// lighting in order (covered pixels × 3, covered-pixel order) with the control's number of directions.
///
/// The images are cached like every dataset, in `convergence-<scene>-<W>px-<hash>/` under `config.out_dir`
/// (`images.f32`: every frame of every control, little-endian f32, in that order; its length, SHA-256 and the
/// controls' frame and direction counts in `manifest.json`, all checked on reading, as is every value's
/// finiteness), and remade when `config.fresh` is set or the cached folder does not verify.
///
/// # Errors
/// If the scene or a map cannot be loaded, a control fails, or the cache cannot be written.
pub fn convergence_controls(
    config: &CaptureConfig,
    scene: &crate::scene::SceneKind,
    resolution: u32,
    controls: &[(usize, Option<Importance>)],
    lightings: &[Sequence],
    bars: Bars,
) -> anyhow::Result<(String, Vec<ConvergenceControl>)> {
    let mut scenes = Scenes { loaded: Vec::new() };
    let si = scenes.get(scene, &config.data_dir)?;
    let label = scenes.loaded[si].1.name.clone();
    let params = convergence_params(
        config,
        scene,
        &scenes.loaded[si].1,
        resolution,
        controls,
        lightings,
        CAPTURE_VERSION,
    )?;
    let key = dataset_key(&params);
    let name = convergence_name(&scenes.loaded[si].1, resolution, &key);
    let dir = config.out_dir.join(&name);
    if !config.fresh && is_complete(&dir) {
        match files::read_convergence(&dir) {
            Ok(images) if images.len() == controls.len() => return Ok((label, images)),
            // A folder that does not verify is remade, never used.
            Ok(_) | Err(_) => {}
        }
    }
    let start = Instant::now();
    let load = |ls: &[Sequence]| {
        ls.iter()
            .map(|l| Ok(l.env.load(&config.data_dir)?.map))
            .collect::<anyhow::Result<Vec<EnvMap>>>()
    };
    let maps = load(lightings)?;
    let pairs: Vec<(&EnvMap, &Sequence)> = maps.iter().zip(lightings).collect();
    let all_maps =
        if controls.iter().any(|c| c.1.is_some()) { load(&config.lightings)? } else { Vec::new() };
    let all_pairs: Vec<(&EnvMap, &Sequence)> = all_maps.iter().zip(&config.lightings).collect();
    let capture = scenes.capture(si, resolution)?;
    let mut out = Vec::with_capacity(controls.len());
    for (d, importance) in controls {
        let (directions, samples) = match importance {
            None => {
                let dense = fibonacci_sphere(*d);
                let samples = env::cell_radiance(
                    &dense,
                    &pairs,
                    config.cell_samples,
                    &mut bars.stage(&format!("{label} convergence cells (D = {d})"), "dirs"),
                )?;
                (ControlDirections::uniform(&dense), samples)
            }
            Some(importance) => importance::control_samples_lit_by(
                *d,
                Some(importance),
                &all_pairs,
                &pairs,
                config.cell_samples,
                &mut bars.stage(&format!("{label} convergence leaves (D = {d})"), "cells"),
            )?,
        };
        let (frames, _) = capture.render_controls(
            &directions,
            &samples,
            &mut bars.stage(
                &format!("{label} convergence control ({} directions)", directions.len()),
                "dirs",
            ),
        )?;
        out.push((
            (0..frames.frames()).map(|t| frames.frame(t).to_vec()).collect(),
            directions.len(),
        ));
    }
    std::fs::create_dir_all(&config.out_dir)
        .with_context(|| format!("creating {}", config.out_dir.display()))?;
    let mut build = Build::start(&config.out_dir, name, params, key)?;
    let details = files::write_convergence(&build.path("images.f32")?, &out)?;
    build.stage("convergence controls", start.elapsed().as_secs_f64(), 0);
    let repo_root = config.data_dir.parent().unwrap_or(&config.data_dir);
    build.finish("convergence", repo_root, details)?;
    Ok((label, out))
}

/// Captures `scene` (as `config` sets it up: camera, material, `config.resolution`²) under the explicit light
/// `directions` (unit vectors, world frame; an RTI dome, a light stage) into a new `.iai` at `path`, whose
/// images are in direction order and whose coverage mask is the one of the run's other datasets. Not cached: a
/// few hundred directions take seconds. Returns the capture's wall seconds.
///
/// # Errors
/// If the scene cannot be loaded, covers no pixel, or the file cannot be written.
pub fn capture_explicit(
    config: &CaptureConfig,
    scene: &crate::SceneKind,
    directions: &[[f32; 3]],
    path: &Path,
    bars: Bars,
) -> anyhow::Result<f64> {
    let mut scenes = Scenes { loaded: Vec::new() };
    let si = scenes.get(scene, &config.data_dir)?;
    let loaded = scenes.loaded[si].1.clone();
    let capture = scenes.capture(si, config.resolution)?;
    let mut header = IaiHeader::new(
        capture.width(),
        capture.height(),
        Channels::Rgb,
        SampleType::F32,
        iai_io::DirectionSource::Explicit(directions.to_vec()),
    );
    let mask = Mask::from_bools(capture.width(), capture.height(), &capture.coverage_mask());
    check!(mask.covered_count() > 0, "{}: no pixel sees the scene", loaded.name);
    header.mask = Some(mask);
    let meta = &mut header.metadata;
    meta.insert("scene".into(), loaded.name.clone());
    loaded.camera.recorded().insert_into(meta);
    meta.insert(
        "direction_frame".into(),
        format!("world, right-handed, z up; {} explicit light directions", directions.len()),
    );
    meta.insert(
        "source".into(),
        format!("isocube-relight capture::capture_explicit (capture version {CAPTURE_VERSION})"),
    );
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("creating {}", parent.display()))?;
    }
    let mut writer = IaiWriter::create(path, &header)?;
    let dirs: Vec<Vec3> = directions.iter().map(|d| Vec3::from_array(*d).normalize()).collect();
    let stats = capture.capture_images(
        &dirs,
        &mut bars.stage(&format!("{} {} lights", loaded.name, dirs.len()), "dirs"),
        |k, image| {
            writer.write_image(image).with_context(|| format!("writing reference image {k}"))
        },
    )?;
    writer.finish().with_context(|| format!("finishing {}", path.display()))?;
    Ok(stats.seconds)
}
