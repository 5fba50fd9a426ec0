//! The report's PNG plots: Fig. 13 (lighting error), Fig. 14 and the selection schemes (image error), Fig. 15
//! (per frame), run time against error, and TEAPOT's floors at both resolutions.

use std::path::PathBuf;

use relight::Priority;
use report::{Axis, HLine, Plot, PlotGrid, Series, SeriesStyle, Stroke, Warnings, pareto_front};

use super::config::{PaperConfig, SCENES, SEQUENCES, setting_name};
use super::method::{Method, scheme_label};
use super::samples::{AREA, Choice, Key, Metric, Results};
use super::style::{series, series_with, style};

fn floor_line(label: String, y: f64, method: Method) -> HLine {
    HLine::new(label, y).with_style(
        SeriesStyle::reference(style(method).color).with_stroke(if method == Method::Csw {
            Stroke::Dotted
        } else {
            Stroke::Dashed
        }),
    )
}

fn note(warnings: &mut Vec<String>, name: &str, w: &Warnings) {
    if !w.is_empty() {
        warnings.push(format!("{name}: {w}"));
    }
}

/// Draws every plot of `r` into `cfg.out_dir` and returns their paths and the plots' warnings (one line per plot).
///
/// # Errors
/// Plot or write errors.
pub(crate) fn write_plots(
    cfg: &PaperConfig,
    r: &Results,
) -> anyhow::Result<(Vec<PathBuf>, Vec<String>)> {
    let out = &cfg.out_dir;
    let m = cfg.coefficient_count();
    let mut plots = Vec::new();
    let mut warnings = Vec::new();
    let (w, h) = (1400, 1000);

    // Fig. 13.
    let mut fig13 = PlotGrid::new(
        "Fig. 13: lighting error (eq. 15) against coefficients, mean over each sequence",
        2,
    );
    for seq in SEQUENCES {
        for metric in [Metric::LightingGrid, Metric::LightingDense] {
            let title = match metric {
                Metric::LightingGrid => format!("{seq}: on each grid's samples (the paper's)"),
                _ => format!("{seq}: on the common dense set ({} directions)", cfg.dense_lighting),
            };
            let mut plot = Plot::error_vs_coefficients(title, "relative squared error (eq. 15)");
            for (method, choice) in [
                (Method::IsoSw, AREA),
                (Method::Csw, AREA),
                (Method::IsoSw, Choice::Scheme(Priority::Magnitude)),
                (Method::Csw, Choice::Scheme(Priority::Magnitude)),
                (Method::Sh, Choice::Degree),
            ] {
                let key = Key::new("", seq, method, cfg.n, choice, metric);
                let pts: Vec<(f64, f64)> = r
                    .curve(&key)
                    .into_iter()
                    .filter(|p| method == Method::Sh || (p.0 as usize) < m)
                    .collect();
                let series = match choice {
                    Choice::Scheme(s) => series_with(method, s, pts),
                    _ => series(method, pts),
                };
                let series = if let Choice::Scheme(Priority::Magnitude) = choice {
                    series.named(format!("{}, magnitude", method.label()))
                } else {
                    series
                };
                plot.push(series);
            }
            if metric == Metric::LightingDense {
                for method in [Method::IsoSw, Method::Csw] {
                    let key = Key::new("", seq, method, cfg.n, AREA, metric);
                    if let Some(f) = r.mean(&key, m) {
                        plot = plot.hline(floor_line(
                            format!("{} all {m} (grid floor)", method.label()),
                            f,
                            method,
                        ));
                    }
                }
            }
            fig13 = fig13.panel(plot);
        }
    }
    let path = out.join("fig13.png");
    note(&mut warnings, "fig13", &fig13.write_png(&path, w, h)?);
    plots.push(path);

    // Fig. 14 and the selection schemes.
    let mut fig14 = PlotGrid::new(
        "Fig. 14: image error (eq. 16) against coefficients, mean over each sequence",
        2,
    );
    let mut selection = PlotGrid::new(
        "Selection schemes: image error (eq. 16), area-weighted (paper) vs magnitude vs transport-weighted",
        2,
    );
    for scene in SCENES {
        for seq in SEQUENCES {
            let title = setting_name(scene, seq);
            let mut plot = Plot::error_vs_coefficients(&title, "relative squared error (eq. 16)");
            let mut sel = Plot::error_vs_coefficients(&title, "relative squared error (eq. 16)");
            for method in [Method::IsoSw, Method::Csw] {
                plot.push(series(method, r.curve(&Key::image(scene, seq, method, cfg.n, AREA))));
                for s in Priority::ALL {
                    let series = series_with(
                        method,
                        s,
                        r.curve(&Key::image(scene, seq, method, cfg.n, Choice::Scheme(s))),
                    )
                    .named(format!("{}, {}", method.label(), scheme_label(s)));
                    sel.push(series);
                }
            }
            plot.push(series(
                Method::Sh,
                r.curve(&Key::image(scene, seq, Method::Sh, cfg.n, Choice::Degree)),
            ));
            for method in [Method::Pca, Method::Cpca] {
                let curve = r.curve(&Key::image(scene, seq, method, cfg.n, Choice::Rank));
                if !curve.is_empty() {
                    plot.push(series(method, curve));
                }
            }
            for method in [Method::IsoSw, Method::Csw] {
                if let Some(f) = r.floor(scene, seq, method, cfg.n, m) {
                    let label = format!("brute force {} N = {} (floor)", method.label(), cfg.n);
                    plot = plot.hline(floor_line(label.clone(), f, method));
                    sel = sel.hline(floor_line(label, f, method));
                }
            }
            fig14 = fig14.panel(plot);
            selection = selection.panel(sel);
        }
    }
    let path = out.join("fig14.png");
    note(&mut warnings, "fig14", &fig14.write_png(&path, w, h)?);
    plots.push(path);
    let path = out.join("selection.png");
    note(&mut warnings, "selection", &selection.write_png(&path, w, h)?);
    plots.push(path);

    // Fig. 15.
    let per_frame_count = cfg.per_frame_count();
    let sh_count = cfg.sh_counts().into_iter().filter(|&c| c <= per_frame_count).max().unwrap_or(1);
    let mut fig15 = PlotGrid::new(
        format!(
            "Fig. 15: per-frame image error (eq. 16) at {per_frame_count} coefficients (SH {sh_count})"
        ),
        2,
    );
    for scene in SCENES {
        for seq in SEQUENCES {
            let mut plot =
                Plot::per_frame(setting_name(scene, seq), "relative squared error (eq. 16)")
                    // Log y: SH's error is two orders above the wavelets' under GRACE.
                    .y_axis(Axis::log("relative squared error (eq. 16)"));
            for (method, choice, count) in [
                (Method::IsoSw, AREA, per_frame_count),
                (Method::Csw, AREA, per_frame_count),
                (Method::Sh, Choice::Degree, sh_count),
            ] {
                plot.push(series(
                    method,
                    r.per_frame(&Key::image(scene, seq, method, cfg.n, choice), count),
                ));
            }
            for method in [Method::IsoSw, Method::Csw] {
                let pts = r.per_frame(&Key::image(scene, seq, method, cfg.n, Choice::All), m);
                if !pts.is_empty() {
                    let style =
                        SeriesStyle::reference(style(method).color).with_stroke(Stroke::Dotted);
                    plot.push(Series::new(
                        format!("brute force {} (floor)", method.label()),
                        pts,
                        style,
                    ));
                }
            }
            fig15 = fig15.panel(plot);
        }
    }
    let path = out.join("fig15.png");
    note(&mut warnings, "fig15", &fig15.write_png(&path, w, h)?);
    plots.push(path);

    // Run time against error.
    let mut pareto = PlotGrid::new(
        format!(
            "Run time against error ({} threads; each panel timed under its own lighting)",
            rayon::current_num_threads()
        ),
        2,
    );
    pareto.share_y = false;
    for scene in SCENES {
        for seq in SEQUENCES {
            let mut plot = Plot::pareto(
                setting_name(scene, seq),
                "median time per frame (ms)",
                "image error (eq. 16)",
            );
            let mut all = Vec::new();
            let mut variants = vec![
                (Method::IsoSw, cfg.n),
                (Method::Csw, cfg.n),
                (Method::Sh, cfg.n),
                (Method::Pca, cfg.n),
                (Method::Cpca, cfg.n),
            ];
            if r.timings.iter().any(|t| t.scene == scene && t.n == cfg.n_fine) {
                variants.push((Method::IsoSw, cfg.n_fine));
                variants.push((Method::Csw, cfg.n_fine));
            }
            let mut scatters = Vec::new();
            for (method, n) in variants {
                let key = Key::image(scene, seq, method, n, super::pareto::timed_choice(method));
                let mut pts = Vec::new();
                let mut labels = Vec::new();
                for t in r.timings.iter().filter(|t| {
                    t.scene == scene && t.lighting == seq && t.method == method && t.n == n
                }) {
                    if let Some(e) = r.mean(&key, t.count) {
                        pts.push((t.total_ms, e));
                        labels.push(t.count.to_string());
                    }
                }
                if pts.is_empty() {
                    continue;
                }
                all.extend(pts.iter().copied());
                let mut s = series(method, pts).with_point_labels(labels);
                if n != cfg.n {
                    s = s
                        .named(format!("{}, N = {n}", method.label()))
                        .with_style(style(method).hollow().with_stroke(Stroke::Dashed));
                }
                scatters.push(s);
            }
            for grid_method in [Method::IsoSw, Method::Csw] {
                for n in [cfg.n, cfg.n_fine] {
                    let Some(grid) = grid_method.grid_kind() else { continue };
                    let mm = 6 * (n as usize).pow(2);
                    let t = r.timings.iter().find(|t| {
                        t.scene == scene
                            && t.lighting == seq
                            && t.method == Method::BruteForce
                            && t.grid == grid
                            && t.n == n
                    });
                    if let (Some(t), Some(f)) = (t, r.floor(scene, seq, grid_method, n, mm)) {
                        all.push((t.total_ms, f));
                        let mut style =
                            style(Method::BruteForce).with_color(style(grid_method).color);
                        if n != cfg.n {
                            style = style.hollow();
                        }
                        scatters.push(
                            Series::new(
                                format!("brute force {grid}, N = {n}"),
                                [(t.total_ms, f)],
                                style,
                            )
                            .with_point_labels([mm.to_string()]),
                        );
                    }
                }
            }
            plot.push(Series::new(
                "Pareto front",
                pareto_front(&all),
                SeriesStyle::reference([120, 120, 120]).with_stroke(Stroke::Solid),
            ));
            for s in scatters {
                plot.push(s);
            }
            pareto = pareto.panel(plot);
        }
    }
    let path = out.join("pareto.png");
    note(&mut warnings, "pareto", &pareto.write_png(&path, w, h)?);
    plots.push(path);

    // The floor at N and the fine N (TEAPOT): the curves at both resolutions.
    let mut fine = PlotGrid::new(
        format!("Discretisation floor: TEAPOT at N = {} and N = {}", cfg.n, cfg.n_fine),
        2,
    );
    let mut any_fine = false;
    for seq in SEQUENCES {
        let mut plot = Plot::error_vs_coefficients(
            setting_name("teapot", seq),
            "relative squared error (eq. 16)",
        );
        for (method, n) in [
            (Method::IsoSw, cfg.n),
            (Method::Csw, cfg.n),
            (Method::IsoSw, cfg.n_fine),
            (Method::Csw, cfg.n_fine),
        ] {
            let pts = r.curve(&Key::image("teapot", seq, method, n, AREA));
            if pts.is_empty() {
                continue;
            }
            any_fine |= n == cfg.n_fine;
            let mm = 6 * (n as usize).pow(2);
            let mut s = series(method, pts).named(format!("{}, N = {n}", method.label()));
            if n != cfg.n {
                s = s.with_style(style(method).hollow().with_stroke(Stroke::Dashed));
            }
            plot.push(s);
            if let Some(f) = r.floor("teapot", seq, method, n, mm) {
                plot =
                    plot.hline(floor_line(format!("floor {} N = {n}", method.label()), f, method));
            }
        }
        fine = fine.panel(plot);
    }
    if any_fine {
        let path = out.join("floor_n64.png");
        note(&mut warnings, "floor_n64", &fine.write_png(&path, w, 600)?);
        plots.push(path);
    }
    if let Some((path, w)) = super::pareto::write_bytes_plot(cfg, r)? {
        note(&mut warnings, "pareto_bytes", &w);
        plots.push(path);
    }
    Ok((plots, warnings))
}
