//! `cargo xtask grids`: other equal-area grids (issue 17). Haar lightmaps of TEAPOT and BUNNY on every grid of
//! [`SETTINGS`] (the isocube and the cube map from the quick run's cached captures, the equal-area octahedral
//! square and HEALPix from new captures at their texel centres), relit by the `Relighter` (area-weighted
//! selection) at each budget M′ of [`BUDGETS`] under the shipped maps, compared (eq. 16) with the quick run's
//! importance-sampled dense control and timed (median frame time: projection, selection and render). Every grid
//! is run twice: with the run's `Sampling::Area` (the exact area integral, on every grid) and with 8 × 8
//! supersampling on every grid, so that a finding holds for two integrators, not one.
//!
//! It reuses the quick run's cached datasets (`target/paper/data`) and caches its own captures and lightmaps in
//! the output folder (`data/`, `lmap/`), so a second run only measures. Writes `target/grids/report.md`,
//! `target/grids/grids.png` and `target/grids/results.csv`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use iai_io::{IaiReader, LmapReader};
use relight::metrics::image_error;
use relight::{
    AREA_FALLBACK_PER_SIDE, BuildOptions, Grid, GridKind, GridSampler, NoProgress, Priority,
    Relighter, Sampling, SphereGrid, brute_force, build_lightmaps, quadrature_weights,
};
use report::{Axis, Plot, PlotGrid, Report, Section, Series, SeriesStyle, Table};
use serde_json::json;

use crate::experiment::{self, ExperimentArgs, QuickData};

/// One grid of the experiment: its kind, its resolution N (texels per face side) and the scenes measured on it.
/// A new grid joins the experiment by one line here (its captures are made at its texel centres).
pub(crate) const SETTINGS: [(GridKind, u32, &[&str]); 8] = [
    (GridKind::Isocube, 32, &["teapot", "bunny"]),
    (GridKind::Cubemap, 32, &["teapot", "bunny"]),
    (GridKind::Octahedral, 64, &["teapot", "bunny"]),
    (GridKind::Healpix, 16, &["teapot", "bunny"]),
    (GridKind::Isocube, 64, &["teapot"]),
    (GridKind::Cubemap, 64, &["teapot"]),
    (GridKind::Octahedral, 128, &["teapot"]),
    (GridKind::Healpix, 32, &["teapot"]),
];

/// The shared term budgets M′ of every grid.
pub(crate) const BUDGETS: [usize; 6] = [10, 25, 50, 100, 200, 400];

/// The shipped-map lightings relit (sequences of the quick run, whose control frames are cached).
const LIGHTINGS: [&str; 2] = ["grace", "stpeter"];

/// The frames (turns) measured of each lighting: every 8th of 120 at 3° a frame, 0° to 336°.
const FRAME_STRIDE: usize = 8;

/// The scenes.
const SCENES: [&str; 2] = ["teapot", "bunny"];

/// The frames of the brute-force floor: every `FLOOR_STRIDE`-th frame of the measured ones.
const FLOOR_STRIDE: usize = 4;

/// Frame-time budgets of the sentences, in milliseconds.
const TIME_BUDGETS_MS: [f64; 6] = [1.0, 2.0, 5.0, 10.0, 20.0, 50.0];

/// Whether the grid's texels all have the same solid angle (every grid but the cube map).
pub(crate) fn is_equal_area(kind: GridKind) -> bool {
    kind != GridKind::Cubemap
}

/// The settings of [`SETTINGS`] in words: `isocube N = 32 (M = 6,144; TEAPOT, BUNNY), …`.
fn settings_text() -> String {
    SETTINGS
        .iter()
        .map(|&(kind, n, scenes)| {
            let m = Grid::new(kind, n).map_or(0, |g| g.texel_count());
            let scenes: Vec<String> = scenes.iter().map(|s| s.to_uppercase()).collect();
            format!("{kind} N = {n} (M = {m}; {})", scenes.join(", "))
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The two samplings compared: the run's default and supersampling on every grid.
fn samplings() -> [Sampling; 2] {
    [Sampling::Area, Sampling::Supersample { per_side: AREA_FALLBACK_PER_SIDE }]
}

/// A short label of a sampling for tables and plots.
pub(crate) fn sampling_label(s: Sampling) -> String {
    match s {
        Sampling::Area => "area (default)".into(),
        Sampling::Supersample { per_side } => format!("supersample {per_side}×{per_side}"),
        Sampling::Point => "point".into(),
    }
}

/// The label of a grid setting: `isocube N = 32 (M = 6144)`.
fn grid_label(grid: &Grid) -> String {
    format!("{} N = {} (M = {})", grid.kind(), grid.n(), grid.texel_count())
}

/// One measured point: a scene, a grid, a sampling and a budget M′.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Point {
    pub(crate) scene: String,
    pub(crate) grid: Grid,
    pub(crate) sampling: Sampling,
    pub(crate) count: usize,
    /// Mean eq. 16 error against the dense control over the frames.
    pub(crate) error: f64,
    /// Median frame time (projection + selection + render), milliseconds.
    pub(crate) median_ms: f64,
}

/// What the experiment measured.
#[derive(Clone, Debug, PartialEq, Default)]
pub(crate) struct Outcome {
    pub(crate) points: Vec<Point>,
    /// Per scene and grid, the mean eq. 16 error of brute force over every light of the capture (the
    /// full-coefficient relight, the grid's floor) against the control, with `Sampling::Area`.
    pub(crate) floors: Vec<(String, Grid, f64)>,
    /// Frames per point.
    pub(crate) frames: usize,
}

/// Runs the experiment on the quick run's datasets, writing the report to `--out` (default: `target/grids`).
pub(crate) fn run(repo_root: &Path, args: &ExperimentArgs) -> anyhow::Result<()> {
    let start = Instant::now();
    let out = &args.out_dir(repo_root, "grids");
    let quiet = args.quiet;
    let QuickData { config, datasets, bars } =
        experiment::open_quick(repo_root, args.data.clone(), quiet, |_| {})?;
    let (mut capture_seconds, mut build_seconds) = (0.0, 0.0);
    let mut outcome = Outcome::default();
    for scene_name in SCENES {
        let spec = config
            .iais
            .iter()
            .find(|s| s.scene.name() == scene_name)
            .with_context(|| format!("no {scene_name} IAI spec"))?
            .clone();
        let control = datasets.control(scene_name).context("no control set")?;
        let mut lightings = Vec::new();
        for name in LIGHTINGS {
            let data = datasets.lighting(name).with_context(|| format!("no lighting {name}"))?;
            let frames: Vec<(usize, Vec<f32>)> = (0..data.frames())
                .step_by(FRAME_STRIDE)
                .map(|t| Ok((t, control.load_frame(name, t)?)))
                .collect::<anyhow::Result<_>>()?;
            lightings.push((data, data.load_map()?, frames));
        }
        for (kind, n, scenes) in SETTINGS {
            if !scenes.contains(&scene_name) {
                continue;
            }
            let grid = Grid::new(kind, n)?;
            // The quick run's capture on this grid if it has one, else one at the grid's texel centres.
            let iai_path = match datasets.iai(scene_name, grid) {
                Some(d) => d.path.clone(),
                None => {
                    let path =
                        out.join("data").join(format!("{scene_name}-{}-n{n}.iai", grid.kind()));
                    let key = json!({
                        "scene": format!("{:?}", spec.scene),
                        "resolution": config.resolution,
                        "grid": grid.name(),
                        "directions": "texel centres in texel order",
                    })
                    .to_string();
                    if !cached(&path, &key) {
                        let dirs: Vec<[f32; 3]> =
                            grid.centers().iter().map(|d| d.as_vec3().to_array()).collect();
                        capture_seconds +=
                            capture::capture_explicit(&config, &spec.scene, &dirs, &path, bars)?;
                        write_key(&path, &key)?;
                    }
                    path
                }
            };
            let lmap_path =
                out.join("lmap").join(format!("{scene_name}-{}-n{n}.lmap", kind.basis_name()));
            let iai_bytes = std::fs::metadata(&iai_path)
                .with_context(|| format!("reading {}", iai_path.display()))?
                .len();
            let key = json!({ "iai": iai_path, "iai_bytes": iai_bytes, "basis": kind.basis_name(), "n": n })
                .to_string();
            if !cached(&lmap_path, &key) {
                let t0 = Instant::now();
                let iai = IaiReader::open(&iai_path)
                    .with_context(|| format!("opening {}", iai_path.display()))?;
                std::fs::create_dir_all(out.join("lmap"))?;
                let options = BuildOptions { basis: Some(grid.basis()), ..BuildOptions::default() };
                build_lightmaps(&iai, &lmap_path, &options, &mut NoProgress)?;
                write_key(&lmap_path, &key)?;
                build_seconds += t0.elapsed().as_secs_f64();
            }
            let floor = brute_floor(grid, &iai_path, &lightings)?;
            outcome.floors.push((scene_name.to_owned(), grid, floor));
            let lmap = LmapReader::open(&lmap_path)
                .with_context(|| format!("opening {}", lmap_path.display()))?;
            for sampling in samplings() {
                let points = measure(scene_name, grid, sampling, &lmap, &lightings)?;
                outcome.frames = lightings.iter().map(|l| l.2.len()).sum();
                outcome.points.extend(points);
            }
            if !quiet {
                eprintln!("{scene_name} {}: measured", grid_label(&grid));
            }
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    write_report(&outcome, out, seconds, capture_seconds, build_seconds)?;
    println!("{}", table(&outcome));
    println!("{}", floor_table(&outcome));
    for s in sentences(&outcome) {
        println!("{s}");
    }
    println!("report: {}", out.join("report.md").display());
    println!(
        "wall time: {seconds:.1} s (captures {capture_seconds:.1} s, lightmaps {build_seconds:.1} s)"
    );
    Ok(())
}

/// Whether `path` exists with the cache key `key` beside it.
fn cached(path: &Path, key: &str) -> bool {
    path.exists() && std::fs::read_to_string(key_path(path)).is_ok_and(|k| k == key)
}

/// The cache key's file beside `path`.
fn key_path(path: &Path) -> PathBuf {
    let mut p = path.as_os_str().to_owned();
    p.push(".key");
    PathBuf::from(p)
}

fn write_key(path: &Path, key: &str) -> anyhow::Result<()> {
    iai_io::write_atomic(key_path(path), key.as_bytes())?;
    Ok(())
}

/// One lighting sequence of the run: its definition, its map and its measured (frame, control image) pairs.
type Lit<'a> = (&'a capture::LightingData, iai_io::EnvMap, Vec<(usize, Vec<f32>)>);

/// The mean eq. 16 error against the control of brute force (eq. 3 over every light of the capture at
/// `iai_path`, on `grid`'s quadrature with `Sampling::Area`) over every [`FLOOR_STRIDE`]-th measured frame.
fn brute_floor(grid: Grid, iai_path: &Path, lightings: &[Lit<'_>]) -> anyhow::Result<f64> {
    let iai = IaiReader::open_streaming(iai_path, &iai_io::ReadOptions::default())
        .with_context(|| format!("reading {}", iai_path.display()))?;
    let (mut sum, mut frames) = (0.0, 0usize);
    for (data, map, controls) in lightings {
        let sampler = GridSampler::new(grid, map, Sampling::Area)?;
        for (t, control) in controls.iter().step_by(FLOOR_STRIDE) {
            let weights = quadrature_weights(&grid, &sampler.sample(data.angle_rad(*t))?)?;
            sum += image_error(&brute_force(&iai, &weights)?, control)?;
            frames += 1;
        }
    }
    Ok(sum / frames.max(1) as f64)
}

/// The error and the median frame time of one lightmap set at every budget of [`BUDGETS`] below its M, over the
/// measured frames of `lightings` (each with its map and its (frame, control image) pairs). Each budget's frames
/// follow one warm-up frame.
fn measure(
    scene: &str,
    grid: Grid,
    sampling: Sampling,
    lmap: &LmapReader,
    lightings: &[Lit<'_>],
) -> anyhow::Result<Vec<Point>> {
    let builder =
        Relighter::builder().select(Priority::Area).sampling(sampling).skip_zero_lightmaps(true);
    let envs = lightings
        .iter()
        .map(|(_, map, _)| builder.build(lmap)?.environment(map))
        .collect::<relight::Result<Vec<_>>>()?;
    let mut out = Vec::new();
    for count in BUDGETS.into_iter().filter(|&c| c < lmap.lightmap_count()) {
        let mut relighter = builder.terms(count).build(lmap)?;
        let mut frame = vec![0.0f32; relighter.output_len()];
        let (mut times, mut error, mut frames) = (Vec::new(), 0.0, 0usize);
        for ((data, _, controls), env) in lightings.iter().zip(&envs) {
            if let Some((t, _)) = controls.first() {
                relighter.relight_into(env, data.angle_rad(*t), &mut frame)?;
            }
            for (t, control) in controls {
                let timings = relighter.relight_into(env, data.angle_rad(*t), &mut frame)?;
                times.push(timings.total().as_secs_f64() * 1e3);
                error += image_error(&frame, control)?;
                frames += 1;
            }
        }
        out.push(Point {
            scene: scene.to_owned(),
            grid,
            sampling,
            count,
            error: error / frames.max(1) as f64,
            median_ms: median(&mut times),
        });
    }
    Ok(out)
}

/// The median of `values` (NaN if empty).
fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.sort_by(f64::total_cmp);
    let m = values.len() / 2;
    if values.len() % 2 == 1 { values[m] } else { 0.5 * (values[m - 1] + values[m]) }
}

/// The grids measured for `scene`, in [`SETTINGS`] order.
fn grids_of(o: &Outcome, scene: &str) -> Vec<Grid> {
    let mut grids: Vec<Grid> = Vec::new();
    for p in o.points.iter().filter(|p| p.scene == scene) {
        if !grids.contains(&p.grid) {
            grids.push(p.grid);
        }
    }
    grids
}

/// The results table: one row per scene, grid and budget M′, the error and median frame time under each sampling.
fn table(o: &Outcome) -> Table {
    let mut headers = vec!["scene".to_owned(), "grid".to_owned(), "M′".to_owned()];
    for s in samplings() {
        headers.push(format!("error, {}", sampling_label(s)));
        headers.push(format!("ms, {}", sampling_label(s)));
    }
    let mut t = Table::new(headers);
    for scene in SCENES {
        for grid in grids_of(o, scene) {
            for count in BUDGETS {
                let at = |s: Sampling| {
                    o.points.iter().find(|p| {
                        p.scene == scene && p.grid == grid && p.sampling == s && p.count == count
                    })
                };
                if samplings().iter().all(|&s| at(s).is_none()) {
                    continue;
                }
                let mut row = vec![
                    report::Cell::text(scene),
                    report::Cell::text(grid_label(&grid)),
                    report::Cell::int(count as i64),
                ];
                for s in samplings() {
                    match at(s) {
                        Some(p) => {
                            row.push(report::Cell::num(p.error, 3));
                            row.push(report::Cell::num(p.median_ms, 3));
                        }
                        None => row.extend([report::Cell::empty(), report::Cell::empty()]),
                    }
                }
                t.row(row);
            }
        }
    }
    t
}

/// The floors: per scene and grid, brute force of every light against the control.
fn floor_table(o: &Outcome) -> Table {
    let mut t = Table::new(["scene", "grid", "brute force (every light), error"]);
    for (scene, grid, floor) in &o.floors {
        t.row([
            report::Cell::text(scene),
            report::Cell::text(grid_label(grid)),
            report::Cell::num(*floor, 3),
        ]);
    }
    t
}

/// How the brute-force floors of the grids compare, per scene: the largest ratio of a grid's floor to the
/// isocube's at the same scene, and which grids of the run put texel centres on the horizon (counted).
pub(crate) fn floor_sentence(o: &Outcome) -> String {
    let mut parts = Vec::new();
    for scene in SCENES {
        let Some(iso) = o
            .floors
            .iter()
            .filter(|(s, g, _)| s == scene && g.kind() == GridKind::Isocube)
            .min_by_key(|(_, g, _)| g.n())
        else {
            continue;
        };
        for (_, g, f) in
            o.floors.iter().filter(|(s, g, _)| s == scene && g.kind() != GridKind::Isocube)
        {
            parts.push(format!(
                "{scene} {}: {} × the isocube N = {}'s",
                grid_label(g),
                report::format_sig(f / iso.2, 3),
                iso.1.n()
            ));
        }
    }
    // Which grids put texel centres on the horizon (z = 0), where the scenes' ground plane blocks the light of a
    // texel that is half sky: counted on the grids of the run.
    let mut on: Vec<String> = Vec::new();
    let mut off: Vec<String> = Vec::new();
    let mut seen: Vec<Grid> = Vec::new();
    for (_, g, _) in &o.floors {
        if seen.contains(g) {
            continue;
        }
        seen.push(*g);
        match centres_on_horizon(g) {
            0 => off.push(grid_label(g)),
            c => on.push(format!("{} ({c} of {})", grid_label(g), g.texel_count())),
        }
    }
    let horizon = match (on.is_empty(), off.is_empty()) {
        (true, _) => " No grid of the run has texel centres on the horizon.".to_owned(),
        (false, true) => {
            format!(" Every grid of the run has texel centres on the horizon: {}.", on.join(", "))
        }
        (false, false) => format!(
            " Texel centres on the horizon (z = 0, where the scenes' ground plane blocks the light of a texel that is \
             half sky, a first-order quadrature error): {}; none on {}.",
            on.join(", "),
            off.join(", ")
        ),
    };
    format!(
        "Brute-force floors (every light of the capture) relative to the isocube's: {}.{horizon}",
        parts.join("; ")
    )
}

/// The texel centres of `grid` on the horizon z = 0 (to 1e-9).
pub(crate) fn centres_on_horizon(grid: &Grid) -> usize {
    grid.centers().iter().filter(|c| c.normalize().z.abs() < 1e-9).count()
}

/// The point of lowest error among `points` whose median frame time is within `budget_ms`.
fn best_within<'a>(points: &[&'a Point], budget_ms: f64) -> Option<&'a Point> {
    points
        .iter()
        .copied()
        .filter(|p| p.median_ms <= budget_ms)
        .min_by(|a, b| a.error.total_cmp(&b.error))
}

/// The sentences the data supports, per scene and sampling: which grid reaches the lowest error within each
/// frame-time budget of [`TIME_BUDGETS_MS`], and whether each equal-area grid kind beats the cube map at equal
/// time (for each cube-map point, whether some point of that kind is at most as slow and has a lower error).
pub(crate) fn sentences(o: &Outcome) -> Vec<String> {
    let mut out = Vec::new();
    for scene in SCENES {
        for sampling in samplings() {
            let points: Vec<&Point> =
                o.points.iter().filter(|p| p.scene == scene && p.sampling == sampling).collect();
            if points.is_empty() {
                continue;
            }
            let mut best = Vec::new();
            for budget in TIME_BUDGETS_MS {
                if let Some(p) = best_within(&points, budget) {
                    best.push(format!(
                        "within {budget} ms {} at M′ = {} (error {})",
                        grid_label(&p.grid),
                        p.count,
                        report::format_sig(p.error, 3)
                    ));
                }
            }
            let mut text = format!("{scene}, {} sampling: lowest error ", sampling_label(sampling));
            text += &if best.is_empty() {
                "at no budget (no point is as fast as the smallest)".to_owned()
            } else {
                best.join("; ")
            };
            text += ".";
            let cube: Vec<&Point> =
                points.iter().copied().filter(|p| p.grid.kind() == GridKind::Cubemap).collect();
            let mut kinds: Vec<GridKind> = Vec::new();
            for p in &points {
                if is_equal_area(p.grid.kind()) && !kinds.contains(&p.grid.kind()) {
                    kinds.push(p.grid.kind());
                }
            }
            for kind in kinds {
                let equal: Vec<&Point> =
                    points.iter().copied().filter(|p| p.grid.kind() == kind).collect();
                let beaten = cube
                    .iter()
                    .filter(|c| best_within(&equal, c.median_ms).is_some_and(|e| e.error < c.error))
                    .count();
                text += &format!(
                    " The {kind} grid {} the cube map at equal time: at {beaten} of its {} points a configuration on it \
                     at most as slow has a lower error.",
                    if cube.is_empty() {
                        "cannot be compared with"
                    } else if beaten == cube.len() {
                        "beats"
                    } else if beaten * 2 > cube.len() {
                        "mostly beats"
                    } else if beaten > 0 {
                        "mostly does not beat"
                    } else {
                        "does not beat"
                    },
                    cube.len()
                );
            }
            out.push(text);
        }
    }
    out
}

fn write_report(
    o: &Outcome,
    out: &Path,
    seconds: f64,
    capture_seconds: f64,
    build_seconds: f64,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut grid =
        PlotGrid::new("Haar on equal-area grids and the cube map: error against frame time", 2);
    for scene in SCENES {
        let grids = grids_of(o, scene);
        for sampling in samplings() {
            let mut p = Plot::new(format!("{scene}, {}", sampling_label(sampling)))
                .x_axis(Axis::log("median frame time (ms)"))
                .y_axis(Axis::log("relative squared error vs control (eq. 16)"));
            for (k, g) in grids.iter().enumerate() {
                let points: Vec<(f64, f64)> = o
                    .points
                    .iter()
                    .filter(|p| p.scene == scene && p.sampling == sampling && p.grid == *g)
                    .map(|p| (p.median_ms, p.error))
                    .collect();
                p.push(Series::new(grid_label(g), points, SeriesStyle::palette(k)));
            }
            grid = grid.panel(p);
        }
    }
    grid.write_png(out.join("grids.png"), 1200, 1000)?;
    let mut csv = String::from("scene,grid,n,texels,sampling,count,error,median_ms,frames\n");
    for p in &o.points {
        csv += &format!(
            "{},{},{},{},{},{},{:.6e},{:.4},{}\n",
            p.scene,
            p.grid.kind(),
            p.grid.n(),
            p.grid.texel_count(),
            sampling_label(p.sampling),
            p.count,
            p.error,
            p.median_ms,
            o.frames
        );
    }
    iai_io::write_atomic(out.join("results.csv"), csv.as_bytes())?;
    let mut report = Report::new(
        "Other equal-area grids: Haar on the octahedral square and HEALPix against the isocube and the cube map",
    );
    report.paragraph(format!(
        "Issue 17 asks whether equal area is what matters. TEAPOT and BUNNY (128², the quick run's scenes) with \
         Haar lightmaps on each grid: the isocube and the cube map (the quick run's captures, N = 32, and for \
         TEAPOT N = 64), the equal-area octahedral square (Clarberg 2008) and HEALPix (Górski et al. 2005, \
         nested), both captured at their texel centres; the settings: {}. Each set is relit by the engine's \
         `Relighter` (area-weighted selection, zero lightmaps skipped) at M′ = {} terms under the shipped maps {} \
         at {} turns each ({}° apart), compared with the quick run's importance-sampled dense control by eq. 16 \
         (the relative squared image error, the mean over the frames) and timed: the median frame time \
         (projection, selection and render) over the same frames after one warm-up frame. Texel counts differ, \
         so compare the curves, not the counts.",
        settings_text(),
        BUDGETS.map(|c| c.to_string()).join(", "),
        LIGHTINGS.join(" and "),
        o.frames / LIGHTINGS.len().max(1),
        FRAME_STRIDE * 3,
    ));
    report.paragraph(format!(
        "Sampling: the engine's default `Sampling::Area` integrates the map over each texel's region on every \
         grid (boundaries of constant latitude exactly, the others where they cross each sub-band of a map row). \
         Every grid is also run with {s}×{s} supersampling (the right-hand panels and columns), the same \
         sampling on every grid by another integrator, so a finding that holds under both does not depend on \
         how the lighting is integrated.",
        s = AREA_FALLBACK_PER_SIDE
    ));
    let mut findings = Section::new("Findings");
    for s in sentences(o) {
        findings = findings.paragraph(s);
    }
    findings = findings.paragraph(floor_sentence(o));
    report.push(findings);
    report.push(
        Section::new("Results")
            .image("error against median frame time, one curve per grid", "grids.png")
            .table(&table(o))
            .paragraph(format!(
                "The floor of each grid: brute force (eq. 3 over every light of the capture, equal to the \
                 full-coefficient relight) against the control, `Sampling::Area`, over every {FLOOR_STRIDE}th \
                 measured frame."
            ))
            .table(&floor_table(o)),
    );
    report.push(Section::new("Run").paragraph(format!(
        "`cargo xtask grids`: {seconds:.1} s wall on {} threads ({capture_seconds:.1} s capturing, \
         {build_seconds:.1} s building lightmaps; 0 when cached). The data: `results.csv`. The errors are \
         deterministic; the frame times are medians on a 2-core machine shared with other jobs, measured one \
         grid after another, and moved by up to about 3× between runs of this command (e.g. the octahedral \
         square S = 64 at M′ = 10: 13.6 ms in one run, 4.7 ms in the next), so the curves' vertical order is \
         the result and their horizontal positions, and the time-budget sentences, are indicative.",
        rayon::current_num_threads()
    )));
    report.write(out.join("report.md"))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points on the isocube, the cube map and the octahedral square at the same times, with the octahedral
    /// square's errors scaled by `octa_factor` relative to the cube map's.
    fn outcome(octa_factor: f64) -> Outcome {
        let mut points = Vec::new();
        for (grid, factor, ms) in [
            (Grid::isocube(32).unwrap(), 1.5, 1.0),
            (Grid::cubemap(32).unwrap(), 1.0, 1.0),
            (Grid::octahedral(64).unwrap(), octa_factor, 1.0),
        ] {
            for (i, count) in BUDGETS.into_iter().enumerate() {
                for sampling in samplings() {
                    points.push(Point {
                        scene: "teapot".into(),
                        grid,
                        sampling,
                        count,
                        error: factor * 0.1 / (i + 1) as f64,
                        median_ms: ms * (i + 1) as f64,
                    });
                }
            }
        }
        Outcome { points, floors: vec![], frames: 1 }
    }

    #[test]
    fn the_sentences_follow_the_data() {
        let octa = sentences(&outcome(0.5));
        assert_eq!(octa.len(), 2);
        assert!(octa[0].contains("within 1 ms octahedral"), "{}", octa[0]);
        assert!(
            octa[0].contains("The octahedral grid beats the cube map")
                && octa[0].contains("at 6 of its 6"),
            "{}",
            octa[0]
        );
        assert!(octa[0].contains("The isocube grid does not beat the cube map"), "{}", octa[0]);
        let cube = sentences(&outcome(2.0));
        assert!(cube[0].contains("within 1 ms cubemap"), "{}", cube[0]);
        assert!(
            cube[0].contains("The octahedral grid does not beat")
                && cube[0].contains("at 0 of its 6"),
            "{}",
            cube[0]
        );
    }

    /// The octahedral square's equator (the horizon of the scenes' ground plane) runs along its inner diamond
    /// through texel centres: 2S of the S² lights sit exactly on the horizon, where the ground blocks them, though
    /// half of each texel is sky. The isocube's and the cube map's equators are texel boundaries.
    #[test]
    fn the_floor_sentence_follows_the_floors_and_the_grids() {
        let floors = |kinds: &[(Grid, f64)]| Outcome {
            points: Vec::new(),
            floors: kinds.iter().map(|&(g, f)| ("teapot".to_owned(), g, f)).collect(),
            frames: 1,
        };
        let (iso, octa) = (Grid::isocube(32).unwrap(), Grid::octahedral(64).unwrap());
        let with = floor_sentence(&floors(&[(iso, 1e-4), (octa, 1e-2)]));
        assert!(with.contains("100 × the isocube N = 32's"), "{with}");
        assert!(with.contains("octahedral N = 64 (M = 4096) (128 of 4096)"), "{with}");
        assert!(with.contains("none on isocube N = 32"), "{with}");
        let without = floor_sentence(&floors(&[(iso, 1e-4), (Grid::cubemap(32).unwrap(), 5e-5)]));
        assert!(
            without.contains("0.500 × the isocube") && without.contains("No grid of the run"),
            "{without}"
        );
    }

    #[test]
    fn the_octahedral_horizon_runs_through_texel_centres() {
        assert_eq!(centres_on_horizon(&Grid::octahedral(64).unwrap()), 128);
        assert_eq!(centres_on_horizon(&Grid::healpix(16).unwrap()), 64);
        assert_eq!(centres_on_horizon(&Grid::isocube(32).unwrap()), 0);
        assert_eq!(centres_on_horizon(&Grid::cubemap(32).unwrap()), 0);
    }

    #[test]
    fn every_setting_is_a_grid() {
        for (kind, n, scenes) in SETTINGS {
            assert!(Grid::new(kind, n).is_ok() && !scenes.is_empty());
            assert!(scenes.iter().all(|s| SCENES.contains(s)));
        }
    }
}
