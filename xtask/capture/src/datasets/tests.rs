//! Tests of the datasets: eq. 3 on captured files, controls, rotation, determinism, cache keys, metadata.

use std::collections::BTreeMap;
use std::path::Path;

use glam::Vec3;
use iai_io::{DirectionSource, IaiReader};
use rand::RngExt;
use relight::{GridKind, NoProgress};

use super::config::STPETER_MAP;
use super::files::list_files;
use super::scenes::Scenes;
use super::*;
use crate::control::ControlDirections;
use crate::directions::DENSE_QUICK;
use crate::env::{EnvSpec, cell_radiance};
use crate::hash::file_sha256;
use crate::mesh::UpAxis;
use crate::scene::{CLAY, GROUND_ALBEDO, SceneKind};
use crate::test_support::{grid, repo_root, rng};

const TINY_TEAPOT: SceneKind = SceneKind::Teapot { tessellation: 4 };

/// A tiny configuration: the teapot at 12², both grids at N = 4, a turning face disc and a constant still.
fn tiny(out: &Path) -> CaptureConfig {
    CaptureConfig {
        data_dir: repo_root().join("data"),
        out_dir: out.to_path_buf(),
        resolution: 12,
        iais: GridKind::ALL.map(|k| IaiSpec { scene: TINY_TEAPOT, grid: grid(k, 4) }).to_vec(),
        controls: vec![ControlSpec { scene: TINY_TEAPOT, dense: 1000, importance: None }],
        lightings: vec![
            Sequence { name: "turn".into(), env: EnvSpec::FaceDisc, frames: 3, step_deg: 40.0 },
            Sequence::still(EnvSpec::Constant { rgb: [1.0, 1.0, 1.0] }),
        ],
        cell_samples: 4,
        fresh: false,
    }
}

/// The bunny at 20², both grids at N = 32, a control at D = 20,480 under a constant unit environment.
fn constant_bunny(out: &Path) -> CaptureConfig {
    CaptureConfig {
        resolution: 20,
        iais: GridKind::ALL
            .map(|k| IaiSpec { scene: SceneKind::Bunny, grid: grid(k, 32) })
            .to_vec(),
        controls: vec![ControlSpec {
            scene: SceneKind::Bunny,
            dense: DENSE_QUICK,
            importance: None,
        }],
        lightings: vec![Sequence::still(EnvSpec::Constant { rgb: [1.0, 1.0, 1.0] })],
        ..tiny(out)
    }
}

/// Eq. 3 under a constant unit environment from a captured `.iai`: I(x) = Σᵢ P(x, ωᵢ) ΔΩᵢ per value.
fn eq3_constant(path: &Path, grid: Grid) -> Vec<f64> {
    let iai = IaiReader::open(path).unwrap();
    let weights = grid.solid_angles();
    let mut image = vec![0.0f32; iai.header().samples_per_image()];
    let mut sum = vec![0.0f64; image.len()];
    for (i, w) in weights.iter().enumerate() {
        iai.read_image_into(i, &mut image).unwrap();
        for (s, &p) in sum.iter_mut().zip(&image) {
            *s += f64::from(p) * w;
        }
    }
    sum
}

/// Eq. 3 of a captured `.iai` (read back with `IaiReader`) under a constant unit environment is the
/// ambient-occlusion-weighted integral ρ · (1/π) ∫ V max(n·ω, 0) dω. The Monte Carlo estimate shares only the
/// camera hits and the BVH: cosine-weighted directions, the per-ray oracle, ρ · V per sample. Both grids, with
/// their own quadrature weights (equal on the isocube, exact per texel on the cube map).
#[test]
fn eq3_of_a_captured_iai_matches_monte_carlo_ambient_occlusion() {
    let dir = tempfile::tempdir().unwrap();
    let config = CaptureConfig { controls: vec![], ..constant_bunny(dir.path()) };
    let datasets = ensure(&config, Bars::Hidden).unwrap();
    let scene = Scene::load(&SceneKind::Bunny, &config.data_dir).unwrap();
    let capture = Capture::new(&scene, 20, 20).unwrap();
    let Material::Diffuse { albedo: clay } = CLAY else { unreachable!() };
    let mut r = rng(21);
    let samples = 2000;
    let mc: Vec<(f64, f64, Vec3)> = capture
        .samples()
        .iter()
        .map(|s| {
            let albedo = if s.on_ground { GROUND_ALBEDO } else { clay };
            let (t, b) = s.shading_normal.any_orthonormal_pair();
            let mut visible = 0u32;
            for _ in 0..samples {
                let (u1, u2): (f32, f32) = (r.random(), r.random());
                let (rad, phi) = (u1.sqrt(), std::f32::consts::TAU * u2);
                let w = (t * (rad * phi.cos())
                    + b * (rad * phi.sin())
                    + s.shading_normal * (1.0 - u1).max(0.0).sqrt())
                .normalize();
                let lit = w.z > 0.0
                    && s.geometric_normal.dot(w) > 0.0
                    && !capture.oracle().occluded(s.shadow_origin, w);
                visible += u32::from(lit);
            }
            let v = f64::from(visible) / f64::from(samples);
            let sigma = (v * (1.0 - v) / f64::from(samples)).sqrt().max(1.0 / f64::from(samples));
            (v, sigma, albedo)
        })
        .collect();
    for kind in GridKind::ALL {
        let grid = grid(kind, 32);
        let iai = datasets.iai("bunny", grid).unwrap();
        let sum = eq3_constant(&iai.path, grid);
        let (mut total_grid, mut total_mc) = (0.0, 0.0);
        for (k, &(v, sigma, albedo)) in mc.iter().enumerate() {
            for c in 0..3 {
                let expected = f64::from(albedo[c]) * v;
                let got = sum[3 * k + c];
                // Monte Carlo noise (5σ) plus the grid's quadrature error on this pixel.
                let tolerance = f64::from(albedo[c]) * (5.0 * sigma + 0.02);
                assert!(
                    (got - expected).abs() <= tolerance,
                    "{grid:?} pixel {k} channel {c}: eq. 3 {got} vs MC {expected} ± {tolerance}"
                );
                total_grid += got;
                total_mc += expected;
            }
        }
        let ratio = total_grid / total_mc;
        assert!((ratio - 1.0).abs() < 0.005, "{grid:?}: image sums {total_grid} vs {total_mc}");
    }
}

/// The control of a constant environment (D = 20,480 cell-averaged directions) agrees with the eq. 3 sum over
/// each N = 32 grid to < 1 % over the image, and pixel by pixel within the grids' quadrature error.
#[test]
fn control_of_a_constant_environment_matches_the_grid_sum() {
    let dir = tempfile::tempdir().unwrap();
    let datasets = ensure(&constant_bunny(dir.path()), Bars::Hidden).unwrap();
    let control = datasets.control("bunny").unwrap();
    let frame = control.load_frame("constant", 0).unwrap();
    for kind in GridKind::ALL {
        let grid = grid(kind, 32);
        let sum = eq3_constant(&datasets.iai("bunny", grid).unwrap().path, grid);
        assert_eq!(sum.len(), frame.len());
        let total_grid: f64 = sum.iter().sum();
        let total_control: f64 = frame.iter().map(|&v| f64::from(v)).sum();
        let relative = (total_control / total_grid - 1.0).abs();
        assert!(relative < 0.01, "{grid:?}: control {total_control} vs grid {total_grid}");
        let scale = total_grid / sum.len() as f64;
        let worst = sum
            .iter()
            .zip(&frame)
            .map(|(&g, &c)| (g - f64::from(c)).abs() / scale)
            .fold(0.0, f64::max);
        assert!(worst < 0.05, "{grid:?}: worst pixel differs by {worst} of the mean");
    }
}

/// Frame t of a turning sequence is the control of the map turned by α_t: render the rotated map
/// (`LightingData::load_frame_map`, the orientation inside the map) as a still and compare.
#[test]
fn rotated_sequence_frames_equal_the_rotated_maps_control() {
    let dir = tempfile::tempdir().unwrap();
    let config = tiny(dir.path());
    let datasets = ensure(&config, Bars::Hidden).unwrap();
    let lighting = datasets.lighting("turn").unwrap();
    let t = 2;
    let map = lighting.load_frame_map(t).unwrap();
    let from_loaded = lighting.frame_map(&lighting.load_map().unwrap(), t).unwrap();
    assert_eq!(from_loaded.pixels(), map.pixels());
    assert_eq!(from_loaded.orientation(), map.orientation());
    let dense = fibonacci_sphere(1000);
    let still = Sequence::still(EnvSpec::FaceDisc);
    let env =
        cell_radiance(&dense, &[(&map, &still)], config.cell_samples, &mut NoProgress).unwrap();
    let scene = Scene::load(&TINY_TEAPOT, &config.data_dir).unwrap();
    let capture = Capture::new(&scene, 12, 12).unwrap();
    let (direct, _) = capture
        .render_controls(&ControlDirections::uniform(&dense), &env, &mut NoProgress)
        .unwrap();
    let control = datasets.control("teapot").unwrap();
    let stored = control.load_frame("turn", t).unwrap();
    let scale = direct.frame(0).iter().fold(0.0f32, |m, &v| m.max(v));
    assert!(scale > 0.0);
    for (k, (&a, &b)) in direct.frame(0).iter().zip(&stored).enumerate() {
        assert!((a - b).abs() <= 1e-5 * scale, "value {k}: {a} vs {b}");
    }
    // And the frames do differ: the disc moved.
    let first = control.load_frame("turn", 0).unwrap();
    assert!(first.iter().zip(&stored).any(|(a, b)| (a - b).abs() > 1e-3 * scale));
}

fn file_hashes(root: &Path) -> BTreeMap<String, String> {
    let mut files = Vec::new();
    list_files(root, root, &mut files).unwrap();
    files
        .into_iter()
        .filter(|(p, _)| !p.ends_with("manifest.json") && p != "datasets.json")
        .map(|(p, _)| {
            let hash = file_sha256(&root.join(&p)).unwrap();
            (p, hash)
        })
        .collect()
}

/// Same parameters, same bytes: two runs (the second on one thread) write identical files.
#[test]
fn captures_are_deterministic() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    ensure(&tiny(a.path()), Bars::Hidden).unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    pool.install(|| ensure(&tiny(b.path()), Bars::Hidden)).unwrap();
    let (ha, hb) = (file_hashes(a.path()), file_hashes(b.path()));
    assert!(ha.keys().any(|p| p.ends_with(".iai")) && ha.keys().any(|p| p.ends_with(".exr")));
    assert_eq!(ha, hb);
}

/// A second run reuses every dataset; `fresh` rebuilds them with the same bytes.
#[test]
fn the_cache_is_reused_and_fresh_rebuilds() {
    let dir = tempfile::tempdir().unwrap();
    let config = tiny(dir.path());
    let first = ensure(&config, Bars::Hidden).unwrap();
    assert!(first.iais.iter().all(|i| !i.cached) && !first.stages.is_empty());
    let hashes = file_hashes(dir.path());
    let second = ensure(&config, Bars::Hidden).unwrap();
    assert!(second.iais.iter().all(|i| i.cached) && second.controls.iter().all(|c| c.cached));
    assert!(second.stages.is_empty(), "{:?}", second.stages);
    assert_eq!(
        second.iais,
        first.iais.iter().map(|i| IaiDataset { cached: true, ..i.clone() }).collect::<Vec<_>>()
    );
    // A control rebuilt against the cached env folder (maps read back from their files) is the same.
    std::fs::remove_dir_all(&second.controls[0].dir).unwrap();
    let third = ensure(&config, Bars::Hidden).unwrap();
    assert!(!third.controls[0].cached && third.iais.iter().all(|i| i.cached));
    assert_eq!(file_hashes(dir.path()), hashes);
    let fresh = ensure(&CaptureConfig { fresh: true, ..config }, Bars::Hidden).unwrap();
    assert!(fresh.iais.iter().all(|i| !i.cached) && fresh.controls.iter().all(|c| !c.cached));
    assert_eq!(file_hashes(dir.path()), hashes);
    // No temporary folders are left.
    assert!(
        std::fs::read_dir(dir.path()).unwrap().all(|e| !e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .starts_with('.'))
    );
}

/// The cache key changes when any parameter that changes bytes changes, and not otherwise; each dataset's key
/// depends only on its own parameters.
#[test]
fn cache_keys_change_with_every_parameter_and_only_then() {
    let dir = tempfile::tempdir().unwrap();
    let base = tiny(dir.path());
    let names = dataset_names(&base).unwrap();
    assert_eq!(names.len(), 4);
    let env = 0;
    // Not parameters: output folder, fresh.
    let other =
        CaptureConfig { out_dir: dir.path().join("elsewhere"), fresh: true, ..base.clone() };
    assert_eq!(dataset_names(&other).unwrap(), names);
    assert_eq!(dataset_names(&base).unwrap(), names, "stable");

    let changed = |config: &CaptureConfig| -> Vec<bool> {
        let new = dataset_names(config).unwrap();
        assert_eq!(new.len(), names.len());
        new.iter().zip(&names).map(|(a, b)| a != b).collect()
    };
    let all_but_env = vec![false, true, true, true];
    let lighting_only = vec![true, false, false, true];
    let mut c = base.clone();
    c.resolution = 13;
    assert_eq!(changed(&c), all_but_env, "resolution");
    let teapot5 = SceneKind::Teapot { tessellation: 5 };
    let mut c = base.clone();
    c.iais.iter_mut().for_each(|s| s.scene = teapot5.clone());
    c.controls[0].scene = teapot5;
    assert_eq!(changed(&c), all_but_env, "tessellation");
    let mut c = base.clone();
    c.iais[0].grid = grid(GridKind::Isocube, 5);
    assert_eq!(changed(&c), vec![false, true, false, false], "N");
    let mut c = base.clone();
    c.iais[1].grid = grid(GridKind::Isocube, 8);
    assert_eq!(changed(&c), vec![false, false, true, false], "grid");
    let mut c = base.clone();
    c.controls[0].dense = 1001;
    assert_eq!(changed(&c), vec![false, false, false, true], "D");
    let mut c = base.clone();
    c.cell_samples = 5;
    assert_eq!(changed(&c), vec![false, false, false, true], "cell samples");
    let mut c = base.clone();
    c.lightings[0].frames = 4;
    assert_eq!(changed(&c), lighting_only, "T");
    let mut c = base.clone();
    c.lightings[0].step_deg = 41.0;
    assert_eq!(changed(&c), lighting_only, "step");
    let mut c = base.clone();
    c.lightings[0].env = EnvSpec::ZenithDisc;
    assert_eq!(changed(&c), lighting_only, "map");
    let mut c = base.clone();
    c.lightings[1].env = EnvSpec::Constant { rgb: [1.0, 1.0, 0.5] };
    assert_eq!(changed(&c), lighting_only, "constant map");
    let mut c = base.clone();
    c.lightings[0].env = EnvSpec::shipped("studio");
    assert_eq!(changed(&c), lighting_only, "shipped map");
    // The code version changes everything.
    let bumped = dataset_names_with(&base, CAPTURE_VERSION + 1).unwrap();
    assert!(bumped.iter().zip(&names).all(|(a, b)| a != b));
    // A user mesh: its file's content is part of the key.
    let obj = dir.path().join("tri.obj");
    let write_obj = |z: f32| {
        std::fs::write(
            &obj,
            format!("v 0 0 0\nv 1 0 0\nv 0 1 {z}\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n"),
        )
        .unwrap();
    };
    write_obj(0.0);
    let mesh = base.clone().with_mesh(obj.clone(), UpAxis::Z, 4, 1000).unwrap();
    let before = dataset_names(&mesh).unwrap();
    assert_eq!(dataset_names(&mesh).unwrap(), before);
    write_obj(0.5);
    let after = dataset_names(&mesh).unwrap();
    assert_eq!(after[env], before[env]);
    assert!((1..4).all(|i| after[i] != before[i]), "{before:?} {after:?}");
}

/// The `.iai` carries the mask of the capture, the grid, and the `camera` metadata, from which a reader
/// reconstructs every pixel's ray (`iai_io::Camera`; non-square images are checked in `camera/tests.rs`);
/// image i is lit from texel centre i.
#[test]
fn iais_carry_camera_mask_and_metadata() {
    let dir = tempfile::tempdir().unwrap();
    let config = tiny(dir.path());
    let datasets = ensure(&config, Bars::Hidden).unwrap();
    let scene = Scene::load(&TINY_TEAPOT, &config.data_dir).unwrap();
    let capture = Capture::new(&scene, 12, 12).unwrap();
    let control = datasets.control("teapot").unwrap();
    for kind in GridKind::ALL {
        let grid = grid(kind, 4);
        let dataset = datasets.iai("teapot", grid).unwrap();
        let iai = IaiReader::open(&dataset.path).unwrap();
        let header = iai.header();
        assert_eq!(header.directions, grid.direction_source());
        assert!(matches!(
            header.directions,
            DirectionSource::Isocube { n: 4 } | DirectionSource::Cubemap { n: 4 }
        ));
        let mask = header.mask.clone().unwrap();
        assert_eq!(mask, Mask::from_bools(12, 12, &capture.coverage_mask()));
        assert_eq!(mask, control.mask, "the control's mask is the IAI's");
        assert_eq!(header.sample_type, SampleType::F32);
        for key in ["scene", "camera", "units", "material", "source", "direction_frame"] {
            assert!(header.metadata.contains_key(key), "metadata {key}");
        }
        assert_eq!(header.metadata["scene"], "teapot");
        let material: Value = serde_json::from_str(&header.metadata["material"]).unwrap();
        assert_eq!(material["object"]["exponent"], 200.0);
        // The camera as the renderer reads it back: the capture's rays, to f32 rounding.
        assert_eq!(header.metadata["camera"], scene.camera.recorded().to_json());
        let camera =
            iai_io::Camera::from_metadata(&header.metadata, &dataset.path).unwrap().unwrap();
        for y in 0..12 {
            for x in 0..12 {
                let ray = glam::DVec3::from_array(camera.ray_direction(x, y, 12, 12));
                let expected = scene.camera.ray_direction(x, y, 12, 12).as_dvec3();
                assert!((ray - expected).length() < 1e-6, "pixel ({x}, {y})");
            }
        }
        let dirs = texel_directions(&grid);
        let mut image = vec![0.0; iai.header().samples_per_image()];
        for i in [0, 17, 50, 80, 95] {
            iai.read_image_into(i, &mut image).unwrap();
            assert_eq!(
                image,
                capture.transport(dirs[i], crate::transport::VisibilityMethod::PerDirection)
            );
        }
    }
}

/// The smoke scale makes every kind of dataset and the lookups find them.
#[test]
fn the_smoke_scale_makes_everything_the_experiments_look_up() {
    let dir = tempfile::tempdir().unwrap();
    let mut config = CaptureConfig::new(Scale::Smoke, &repo_root());
    config.out_dir = dir.path().to_path_buf();
    let d = ensure(&config, Bars::Hidden).unwrap();
    for (scene, n) in [("teapot", 4), ("bunny", 4), ("teapot", 8)] {
        for kind in GridKind::ALL {
            assert!(d.iai(scene, grid(kind, n)).unwrap().path.is_file(), "{scene} {kind:?} {n}");
        }
    }
    assert!(d.iai("bunny", grid(GridKind::Isocube, 8)).is_none());
    for scene in ["teapot", "bunny"] {
        let c = d.control(scene).unwrap();
        for l in &d.lightings {
            for t in 0..l.frames() {
                assert!(c.frame_path(l.name(), t).unwrap().is_file());
            }
            assert!(l.preview.is_file() && l.map_path.is_file());
        }
        assert_eq!(c.load_frame("grace", 2).unwrap().len(), 3 * c.mask.covered_count());
    }
    let stpeter = d.lighting("stpeter").unwrap();
    assert_eq!(stpeter.sequence.env, EnvSpec::shipped(STPETER_MAP));
    assert!(stpeter.clamped_negative > 1000);
    assert!((stpeter.angle_rad(2) - 60f64.to_radians()).abs() < 1e-15);
    let index: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("datasets.json")).unwrap())
            .unwrap();
    assert_eq!(index["iais"].as_array().unwrap().len(), 6);
    let sequences: Value =
        serde_json::from_str(&std::fs::read_to_string(d.env_dir.join("sequences.json")).unwrap())
            .unwrap();
    assert_eq!(sequences["lightings"][1]["angles_deg"][2], 60.0);
}

/// Two synthetic lightings of the same kind keep their own map files; bad names are errors.
#[test]
fn each_lighting_keeps_its_own_map_and_bad_configs_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let mut config = tiny(dir.path());
    config.iais.clear();
    config.lightings = vec![
        Sequence {
            name: "a".into(),
            env: EnvSpec::Constant { rgb: [1.0, 1.0, 1.0] },
            frames: 1,
            step_deg: 0.0,
        },
        Sequence {
            name: "b".into(),
            env: EnvSpec::Constant { rgb: [2.0, 2.0, 2.0] },
            frames: 1,
            step_deg: 0.0,
        },
    ];
    let d = ensure(&config, Bars::Hidden).unwrap();
    for (name, value) in [("a", 1.0), ("b", 2.0)] {
        let map = d.lighting(name).unwrap().load_map().unwrap();
        assert!(map.pixels().iter().all(|&v| v == value), "{name}");
        let frame = d.control("teapot").unwrap().load_frame(name, 0).unwrap();
        let mean = frame.iter().map(|&v| f64::from(v)).sum::<f64>() / frame.len() as f64;
        assert!(mean > 0.0);
    }
    let a = d.control("teapot").unwrap().load_frame("a", 0).unwrap();
    let b = d.control("teapot").unwrap().load_frame("b", 0).unwrap();
    assert!(a.iter().zip(&b).all(|(x, y)| (2.0 * x - y).abs() <= 1e-5 * y.abs().max(1e-6)));
    let bad = |f: &dyn Fn(&mut CaptureConfig)| {
        let mut c = tiny(dir.path());
        f(&mut c);
        assert!(ensure(&c, Bars::Hidden).is_err());
    };
    bad(&|c| c.lightings[1].name = "turn".into());
    bad(&|c| c.lightings[0].name = "../x".into());
    bad(&|c| c.lightings[0].env = EnvSpec::shipped("../mesh/bunny"));
    bad(&|c| c.lightings[0].env = EnvSpec::shipped("missing"));
    bad(&|c| c.lightings[0].frames = 0);
    bad(&|c| c.resolution = 0);
    bad(&|c| c.controls[0].dense = 1);
    // N = 0 is not a grid at all.
    assert!(tiny(dir.path()).with_mesh("m.obj".into(), UpAxis::Y, 0, 1000).is_err());
}

/// The folder names (with their keys) of every dataset of `config`, in the order env, IAIs, controls,
/// without building anything.
///
/// # Errors
/// If an input file cannot be read (its hash is part of the key).
fn dataset_names(config: &CaptureConfig) -> anyhow::Result<Vec<String>> {
    dataset_names_with(config, CAPTURE_VERSION)
}

fn dataset_names_with(config: &CaptureConfig, version: u32) -> anyhow::Result<Vec<String>> {
    let light_keys = lighting_keys(config)?;
    let mut names = vec![format!("env-{}", &dataset_key(&env_params(&light_keys, version))[..16])];
    let mut scenes = Scenes { loaded: Vec::new() };
    for spec in &config.iais {
        let si = scenes.get(&spec.scene, &config.data_dir)?;
        let scene = &scenes.loaded[si].1;
        let key = dataset_key(&iai_params(config, spec, scene, version)?);
        names.push(iai_name(config, spec, scene, &key));
    }
    for spec in &config.controls {
        let si = scenes.get(&spec.scene, &config.data_dir)?;
        let scene = &scenes.loaded[si].1;
        let key = dataset_key(&control_params(config, spec, scene, &light_keys, version)?);
        names.push(control_name(config, spec, scene, &key));
    }
    Ok(names)
}

/// An importance-sampled control is its own dataset (its refinement in the key and the name), made through
/// the same path: its manifest records more directions than D, and it is reused from the cache.
#[test]
fn importance_sampled_controls_are_datasets_of_their_own() {
    let dir = tempfile::tempdir().unwrap();
    let uniform = CaptureConfig { iais: vec![], ..tiny(dir.path()) };
    let mut refined = uniform.clone();
    refined.controls[0].importance = Some(crate::importance::Importance::DEFAULT);
    let names = |c: &CaptureConfig| dataset_names(c).unwrap();
    assert_ne!(names(&uniform), names(&refined));
    let made = ensure(&refined, Bars::Hidden).unwrap();
    let control = made.control("teapot").unwrap();
    assert!(control.directions > control.dense, "{} directions", control.directions);
    assert!(control.dir.file_name().unwrap().to_str().unwrap().contains("d1000is-"));
    let again = ensure(&refined, Bars::Hidden).unwrap();
    assert!(again.control("teapot").unwrap().cached);
    assert_eq!(again.control("teapot").unwrap().directions, control.directions);
}

#[test]
fn convergence_images_are_cached_verified_and_remade_when_corrupt() {
    let dir = tempfile::tempdir().unwrap();
    let config = tiny(dir.path());
    let controls = [(200, None), (800, None)];
    let lightings = &config.lightings[..1];
    let run = |config: &CaptureConfig| {
        convergence_controls(config, &TINY_TEAPOT, 8, &controls, lightings, Bars::Hidden).unwrap()
    };
    let (scene, first) = run(&config);
    assert_eq!(first.len(), 2);
    assert_eq!(first[1].1, 800);
    let folder = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.file_name().unwrap().to_string_lossy().starts_with("convergence-"))
        .expect("a cached convergence folder");
    let images = folder.join("images.f32");
    // A second run reads the cache (the same values), and a corrupted cache is remade, never used.
    let stamp = std::fs::metadata(&images).unwrap().modified().unwrap();
    assert_eq!(run(&config), (scene.clone(), first.clone()));
    assert_eq!(std::fs::metadata(&images).unwrap().modified().unwrap(), stamp);
    let mut bytes = std::fs::read(&images).unwrap();
    bytes[5] ^= 0x40;
    std::fs::write(&images, &bytes).unwrap();
    assert!(files::read_convergence(&folder).is_err());
    assert_eq!(run(&config), (scene.clone(), first.clone()));
    std::fs::write(&images, &bytes[..bytes.len() - 4]).unwrap();
    assert!(files::read_convergence(&folder).is_err());
    assert_eq!(run(&config), (scene, first.clone()));
    // A non-finite value is refused even with a matching hash.
    let mut bad = first.clone();
    bad[0].0[0][0] = f32::NAN;
    let other = dir.path().join("nan");
    std::fs::create_dir_all(&other).unwrap();
    let details = files::write_convergence(&other.join("images.f32"), &bad).unwrap();
    files::write_json(&other.join("manifest.json"), &serde_json::json!({"details": details}))
        .unwrap();
    assert!(files::read_convergence(&other).unwrap_err().to_string().contains("non-finite"));
}
