//! `cargo xtask dome`: sparse light sets, interpolated (issue 18). TEAPOT and BUNNY captured under RTI-dome
//! layouts of 49 and 100 lights on the upper hemisphere, each pixel's reflectance reconstructed on the isocube
//! N = 32 by every [`Reconstruction`] mode, relit under the shipped maps at several turns by brute force (the
//! exact full-coefficient relight of the lightmaps `relight build --reconstruct MODE` writes), and compared
//! (eq. 16) with the dense control and with brute force of the full 6,144-light IAI.
//!
//! It reuses the quick run's cached datasets (`target/paper/data`, the isocube N = 32 IAIs and the D = 81,920
//! controls) and captures only the dome IAIs (a few hundred reference images). Writes `target/dome/report.md`,
//! `target/dome/dome.png` and `target/dome/results.json`.

use std::path::Path;
use std::time::Instant;

use anyhow::Context;
use capture::CaptureConfig;
use iai_io::IaiReader;
use relight::metrics::image_error;
use relight::{
    Grid, GridSampler, Reconstruction, ResampleOptions, Resampling, Sampling, brute_force,
    quadrature_weights,
};
use report::{Axis, HLine, Plot, PlotGrid, Report, Section, Series, SeriesStyle, Table};
use serde_json::json;

use crate::experiment::{self, ExperimentArgs, QuickData};

/// The dome layouts: light counts on the upper hemisphere.
pub(crate) const LAYOUTS: [usize; 2] = [49, 100];

/// The reconstructions compared, nearest (today's default) first.
pub(crate) const MODES: [Reconstruction; 6] = [
    Reconstruction::Nearest,
    Reconstruction::Rbf,
    Reconstruction::Ptm,
    Reconstruction::Hsh { order: 2 },
    Reconstruction::Hsh { order: 3 },
    Reconstruction::Hsh { order: 4 },
];

/// The shipped-map lightings relit (sequences of the quick run, whose control frames are cached).
const LIGHTINGS: [&str; 2] = ["grace", "stpeter"];

/// The frames (turns) measured of each lighting: every 15th of 120 at 3° a frame, 0° to 315°.
const FRAME_STRIDE: usize = 15;

/// The scenes.
const SCENES: [&str; 2] = ["teapot", "bunny"];

/// The grid the reconstructions are sampled on (the `relight build` default for explicit directions).
fn grid() -> Grid {
    Grid::isocube(32).expect("a preset resolution")
}

/// `count` lights of an RTI dome: [`relight::dome_directions`], the spherical Fibonacci lattice of the upper
/// hemisphere.
pub(crate) fn dome_layout(count: usize) -> Vec<[f32; 3]> {
    relight::dome_directions(count)
}

/// One measured case: a scene, a layout and a mode, over every measured frame.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Case {
    pub(crate) scene: String,
    pub(crate) lights: usize,
    pub(crate) mode: Reconstruction,
    /// Mean eq. 16 error against the dense control over the frames.
    pub(crate) vs_control: f64,
    /// Mean eq. 16 error against brute force of the full 6,144-light IAI.
    pub(crate) vs_full: f64,
}

/// What the experiment measured.
#[derive(Clone, Debug, PartialEq, Default)]
pub(crate) struct Outcome {
    pub(crate) cases: Vec<Case>,
    /// Per scene, the full IAI's mean eq. 16 error against the control (its floor).
    pub(crate) full_floor: Vec<(String, f64)>,
    /// Frames per case.
    pub(crate) frames: usize,
}

/// Runs the experiment on the quick run's datasets, writing the report to `--out` (default: `target/dome`).
pub(crate) fn run(repo_root: &Path, args: &ExperimentArgs) -> anyhow::Result<()> {
    let start = Instant::now();
    let out = &args.out_dir(repo_root, "dome");
    // Only the isocube N = 32 IAIs (the controls and lightings as the quick run has them, so their cache keys
    // match).
    let keep = |config: &mut CaptureConfig| config.iais.retain(|s| s.grid == grid());
    let QuickData { config, datasets, bars } =
        experiment::open_quick(repo_root, args.data.clone(), args.quiet, keep)?;
    let grid = grid();
    let mut outcome = Outcome::default();
    let mut capture_seconds = 0.0;
    for scene_name in SCENES {
        let spec = config
            .iais
            .iter()
            .find(|s| s.scene.name() == scene_name)
            .with_context(|| format!("no {scene_name} IAI spec"))?
            .clone();
        let full_path = &datasets.iai(scene_name, grid).context("no full IAI")?.path;
        let full = IaiReader::open(full_path)
            .with_context(|| format!("opening {}", full_path.display()))?;
        let control = datasets.control(scene_name).context("no control set")?;
        let mut domes = Vec::new();
        for lights in LAYOUTS {
            let path = out.join("data").join(format!("{scene_name}-dome{lights}.iai"));
            capture_seconds +=
                capture::capture_explicit(&config, &spec.scene, &dome_layout(lights), &path, bars)?;
            let iai =
                IaiReader::open(&path).with_context(|| format!("opening {}", path.display()))?;
            let maps: Vec<Resampling> = MODES
                .iter()
                .map(|&reconstruct| {
                    Resampling::for_iai(
                        &iai,
                        &grid,
                        &ResampleOptions { max_angle: None, reconstruct },
                    )
                })
                .collect::<relight::Result<_>>()?;
            domes.push((lights, iai, maps));
        }
        let mut sums = vec![[0.0f64; 2]; LAYOUTS.len() * MODES.len()];
        let (mut floor, mut frames) = (0.0, 0usize);
        for lighting in LIGHTINGS {
            let data =
                datasets.lighting(lighting).with_context(|| format!("no lighting {lighting}"))?;
            let map = data.load_map()?;
            let sampler = GridSampler::new(grid, &map, Sampling::Area)?;
            for t in (0..data.frames()).step_by(FRAME_STRIDE) {
                let reference = control.load_frame(lighting, t)?;
                let texel_weights = quadrature_weights(&grid, &sampler.sample(data.angle_rad(t))?)?;
                let full_image = brute_force(&full, &texel_weights)?;
                floor += image_error(&full_image, &reference)?;
                for (l, (_, iai, maps)) in domes.iter().enumerate() {
                    for (k, r) in maps.iter().enumerate() {
                        let image = brute_force(iai, &r.capture_weights(&texel_weights))?;
                        let s = &mut sums[l * MODES.len() + k];
                        s[0] += image_error(&image, &reference)?;
                        s[1] += image_error(&image, &full_image)?;
                    }
                }
                frames += 1;
            }
        }
        let n = frames.max(1) as f64;
        outcome.frames = frames;
        outcome.full_floor.push((scene_name.to_owned(), floor / n));
        for (l, &lights) in LAYOUTS.iter().enumerate() {
            for (k, &mode) in MODES.iter().enumerate() {
                let s = sums[l * MODES.len() + k];
                outcome.cases.push(Case {
                    scene: scene_name.to_owned(),
                    lights,
                    mode,
                    vs_control: s[0] / n,
                    vs_full: s[1] / n,
                });
            }
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    write_report(&outcome, out, seconds, capture_seconds)?;
    println!("{}", table(&outcome));
    println!("{}", recommendation(&outcome).1);
    println!("report: {}", out.join("report.md").display());
    println!("wall time: {seconds:.1} s (dome captures {capture_seconds:.1} s)");
    Ok(())
}

/// The results table: one row per scene and layout, the mean eq. 16 error of each mode against the control
/// and (in parentheses) against the full IAI's brute force.
fn table(o: &Outcome) -> Table {
    let mut headers = vec!["scene".to_owned(), "lights".to_owned()];
    headers.extend(MODES.iter().map(|m| m.name()));
    headers.push("full IAI (6,144 lights)".into());
    let mut t = Table::new(headers);
    for scene in SCENES {
        let floor = o.full_floor.iter().find(|(s, _)| s == scene).map_or(f64::NAN, |f| f.1);
        for lights in LAYOUTS {
            let mut row = vec![report::Cell::text(scene), report::Cell::int(lights as i64)];
            for mode in MODES {
                let cell = o
                    .cases
                    .iter()
                    .find(|c| c.scene == scene && c.lights == lights && c.mode == mode)
                    .map_or(report::Cell::empty(), |c| {
                        report::Cell::numeric(format!(
                            "{} ({})",
                            report::format_sig(c.vs_control, 3),
                            report::format_sig(c.vs_full, 3)
                        ))
                    });
                row.push(cell);
            }
            row.push(report::Cell::num(floor, 3));
            t.row(row);
        }
    }
    t
}

/// The geometric mean over every (scene, layout) case of `mode`'s error against the control divided by
/// nearest's.
fn mean_ratio(o: &Outcome, mode: Reconstruction) -> f64 {
    let mut logs = Vec::new();
    for c in o.cases.iter().filter(|c| c.mode == mode) {
        if let Some(n) = o.cases.iter().find(|n| {
            n.mode == Reconstruction::Nearest && n.scene == c.scene && n.lights == c.lights
        }) {
            logs.push((c.vs_control / n.vs_control).ln());
        }
    }
    if logs.is_empty() { f64::NAN } else { (logs.iter().sum::<f64>() / logs.len() as f64).exp() }
}

/// How `mode` fares against nearest: the geometric-mean error ratio and the cases it is better in, of all.
fn against_nearest(o: &Outcome, mode: Reconstruction) -> (f64, usize, usize) {
    let cases: Vec<&Case> = o.cases.iter().filter(|c| c.mode == mode).collect();
    let wins = cases
        .iter()
        .filter(|c| {
            o.cases.iter().any(|n| {
                n.mode == Reconstruction::Nearest
                    && n.scene == c.scene
                    && n.lights == c.lights
                    && c.vs_control < n.vs_control
            })
        })
        .count();
    (mean_ratio(o, mode), wins, cases.len())
}

/// The default the data supports, and the sentences saying why. The default must work for every explicit-direction
/// capture, light stages with lights below the horizon included, so only modes that are not hemispherical
/// (nearest, rbf) can be it: the one with the smallest geometric-mean error ratio to nearest (against the control,
/// over every scene and layout) if it beats nearest in every case, else nearest. The best mode of all is named
/// for domes.
pub(crate) fn recommendation(o: &Outcome) -> (Reconstruction, String) {
    let ratios: Vec<(Reconstruction, f64)> = MODES
        .iter()
        .skip(1)
        .map(|&m| (m, mean_ratio(o, m)))
        .filter(|(_, r)| r.is_finite())
        .collect();
    let Some(&(best, _)) = ratios.iter().min_by(|a, b| a.1.total_cmp(&b.1)) else {
        return (
            Reconstruction::Nearest,
            "No interpolating mode was measured: nearest stays the default.".into(),
        );
    };
    let (ratio, wins, cases) = against_nearest(o, best);
    let mut text = format!(
        "Against the dense control, {best} has the lowest error: on average (geometric mean over {cases} scene × \
         layout cases) {ratio:.2} × nearest's, and lower than nearest's in {wins} of the {cases} cases."
    );
    let general = ratios
        .iter()
        .filter(|(m, _)| !m.is_hemispherical())
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|&(m, _)| m);
    if best.is_hemispherical() {
        text += &format!(
            " For captures on the upper hemisphere (an RTI dome) use `--reconstruct {best}`; it models the upper \
             hemisphere only (a light stage's lights below the horizon are an error for it), so it cannot be the \
             default of every explicit-direction capture."
        );
    }
    let default = match general {
        Some(m) => {
            let (r, w, n) = against_nearest(o, m);
            if r < 1.0 && w == n {
                text += &format!(
                    " Of the modes that take any capture, {m} is {r:.2} × nearest's error and lower in all {n} \
                     cases, so {m} should be the default."
                );
                m
            } else {
                text += &format!(
                    " Of the modes that take any capture, {m} is {r:.2} × nearest's error but lower in only {w} of \
                     the {n} cases, so nearest stays the default."
                );
                Reconstruction::Nearest
            }
        }
        None => Reconstruction::Nearest,
    };
    (default, text)
}

fn write_report(o: &Outcome, out: &Path, seconds: f64, capture_seconds: f64) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let panels: Vec<Plot> = SCENES
        .iter()
        .map(|&scene| {
            let mut p = Plot::new(scene)
                .x_axis(Axis::linear("dome lights"))
                .y_axis(Axis::log("relative squared error vs control (eq. 16)"));
            for (k, mode) in MODES.iter().enumerate() {
                let points: Vec<(f64, f64)> = o
                    .cases
                    .iter()
                    .filter(|c| c.scene == scene && c.mode == *mode)
                    .map(|c| (c.lights as f64, c.vs_control))
                    .collect();
                p.push(Series::new(mode.name(), points, SeriesStyle::palette(k)));
            }
            if let Some((_, f)) = o.full_floor.iter().find(|(s, _)| s == scene) {
                p = p.hline(HLine::new("full IAI, 6,144 lights", *f));
            }
            p
        })
        .collect();
    let grid = PlotGrid {
        title: "Dome reconstructions".into(),
        columns: 2,
        panels,
        shared_legend: true,
        ..PlotGrid::default()
    };
    grid.write_png(out.join("dome.png"), 1200, 520)?;
    let (default, why) = recommendation(o);
    let mut report = Report::new("Sparse light sets, interpolated: the dome experiment");
    report.paragraph(format!(
        "TEAPOT and BUNNY (128², the quick run's scenes) captured under {} lights of an upper-hemisphere dome \
         (spherical Fibonacci lattice), each pixel's reflectance reconstructed on the isocube N = 32 by each \
         mode of `relight build --reconstruct`, relit by brute force (equal to a full-coefficient render of \
         those lightmaps) under the shipped maps {} at {} turns each ({}° apart), and compared with the dense \
         control (D = 81,920) by eq. 16, the relative squared image error. In parentheses: the error against \
         brute force of the full 6,144-light IAI. Texels farther than 1.5 × the median light spacing from every \
         light, and for ptm and hsh texels below the horizon, are 0 (no light measured).",
        LAYOUTS.map(|l| l.to_string()).join(" and "),
        LIGHTINGS.join(" and "),
        o.frames / LIGHTINGS.len().max(1),
        FRAME_STRIDE * 3,
    ));
    report.push(Section::new("Results").table(&table(o)).image("errors per mode", "dome.png"));
    report.push(Section::new("Default").paragraph(why).paragraph(format!(
        "The default of `relight build` is `--reconstruct {}`.",
        Reconstruction::default()
    )));
    report.push(Section::new("Run").paragraph(format!(
        "`cargo xtask dome`: {seconds:.1} s wall on {} threads ({capture_seconds:.1} s capturing the dome IAIs); the \
         suggested default from these numbers is {default}.",
        rayon::current_num_threads()
    )));
    report.write(out.join("report.md"))?;
    let results = json!({
        "frames_per_case": o.frames,
        "full_floor": o.full_floor.iter().map(|(s, f)| json!({"scene": s, "vs_control": f})).collect::<Vec<_>>(),
        "cases": o.cases.iter().map(|c| json!({
            "scene": c.scene, "lights": c.lights, "mode": c.mode.name(),
            "vs_control": c.vs_control, "vs_full": c.vs_full,
        })).collect::<Vec<_>>(),
        "default": default.name(),
        "seconds": seconds,
    });
    iai_io::write_atomic(
        out.join("results.json"),
        (serde_json::to_string_pretty(&results)? + "\n").as_bytes(),
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(errors: &[(Reconstruction, f64)]) -> Outcome {
        let mut cases = Vec::new();
        for scene in SCENES {
            for lights in LAYOUTS {
                for &(mode, e) in errors {
                    cases.push(Case {
                        scene: scene.into(),
                        lights,
                        mode,
                        vs_control: e,
                        vs_full: e,
                    });
                }
            }
        }
        Outcome { cases, full_floor: vec![], frames: 1 }
    }

    #[test]
    fn the_recommendation_follows_the_data() {
        let rbf_wins = outcome(&[
            (Reconstruction::Nearest, 0.02),
            (Reconstruction::Rbf, 0.01),
            (Reconstruction::Ptm, 0.05),
        ]);
        let (mode, text) = recommendation(&rbf_wins);
        assert_eq!(mode, Reconstruction::Rbf);
        assert!(text.contains("rbf should be the default") && text.contains("0.50 ×"), "{text}");
        let nearest_wins = outcome(&[
            (Reconstruction::Nearest, 0.01),
            (Reconstruction::Rbf, 0.02),
            (Reconstruction::Ptm, 0.05),
        ]);
        let (mode, text) = recommendation(&nearest_wins);
        assert_eq!(mode, Reconstruction::Nearest);
        assert!(text.contains("nearest stays the default") && text.contains("2.00 ×"), "{text}");
        let hsh_wins = outcome(&[
            (Reconstruction::Nearest, 0.02),
            (Reconstruction::Rbf, 0.03),
            (Reconstruction::Hsh { order: 4 }, 0.01),
        ]);
        let (mode, text) = recommendation(&hsh_wins);
        assert_eq!(mode, Reconstruction::Nearest);
        assert!(
            text.contains("use `--reconstruct hsh:4`") && text.contains("nearest stays"),
            "{text}"
        );
    }

    #[test]
    fn the_dome_is_the_upper_hemisphere() {
        for n in LAYOUTS {
            let d = dome_layout(n);
            assert_eq!(d.len(), n);
            assert!(d.iter().all(|v| v[2] > 0.0 && (glam::Vec3::from_array(*v).length() - 1.0).abs() < 1e-6));
        }
    }
}
