//! Writing a run's outputs: the PNG plots, `results.csv`, `params.json` and `report.md`.

use serde_json::json;
use std::fmt::Write as _;

use super::config::{PAPER_TABLE, PARETO_COUNTS, PaperConfig};
use super::samples::{Choice, Key, Metric, Results, count_for_error};
use super::{PaperOutcome, SCENES, SEQUENCES};
use crate::capture::{self, Datasets, Scale};
use crate::report::{
    Axis, Cell, HLine, Method, Plot, PlotGrid, Report, Section, Selection, Series, SeriesStyle,
    Spread, Stroke, Table, Warnings, format_sig, pareto_front, write_atomic,
};

/// A setting's display name: `TEAPOT / grace`.
pub fn setting_name(scene: &str, lighting: &str) -> String {
    let stand_in = match lighting {
        "grace" => "GRACE (studio)",
        "stpeter" => "ST. PETER (courtyard)",
        other => other,
    };
    format!("{} / {stand_in}", scene.to_uppercase())
}

fn image_key(scene: &str, lighting: &str, method: Method, n: u32, choice: Choice) -> Key {
    metric_key(scene, lighting, method, n, choice, Metric::Image)
}

fn metric_key(
    scene: &str,
    lighting: &str,
    method: Method,
    n: u32,
    choice: Choice,
    metric: Metric,
) -> Key {
    Key { scene: scene.to_owned(), lighting: lighting.to_owned(), method, n, choice, metric }
}

const AREA: Choice = Choice::Scheme(Selection::AreaWeighted);

/// The brute-force floor (mean eq. 16 of every coefficient) of a setting and grid, if measured.
fn floor(
    r: &Results,
    scene: &str,
    lighting: &str,
    method: Method,
    n: u32,
    m: usize,
) -> Option<f64> {
    r.mean(&image_key(scene, lighting, method, n, Choice::All), m)
}

/// The count of Fig. 15: 100, or the largest measured count below it.
pub fn per_frame_count(cfg: &PaperConfig) -> usize {
    let m = cfg.coefficient_count();
    cfg.counts_below(m).into_iter().filter(|&c| c <= 100).max().unwrap_or(1)
}

fn floor_line(label: String, y: f64, method: Method) -> HLine {
    HLine::new(label, y).with_style(
        SeriesStyle::reference(method.style().color).with_stroke(if method == Method::Csw {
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

/// Writes every output of the run and fills `outcome.plots` and `outcome.warnings`.
///
/// # Errors
/// Plot or write errors.
pub fn write_all(
    cfg: &PaperConfig,
    data: &Datasets,
    outcome: &mut PaperOutcome,
) -> anyhow::Result<()> {
    let out = cfg.out_dir.clone();
    let r = &outcome.results;
    let m = cfg.coefficient_count();
    let m_fine = 6 * (cfg.n_fine as usize).pow(2);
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
                (Method::IsoSw, Choice::Scheme(Selection::Magnitude)),
                (Method::Csw, Choice::Scheme(Selection::Magnitude)),
                (Method::Sh, Choice::Degree),
            ] {
                let key = Key {
                    scene: String::new(),
                    lighting: seq.into(),
                    method,
                    n: cfg.n,
                    choice,
                    metric,
                };
                let pts: Vec<(f64, f64)> = r
                    .curve(&key)
                    .into_iter()
                    .filter(|p| method == Method::Sh || (p.0 as usize) < m)
                    .collect();
                let series = match choice {
                    Choice::Scheme(s) => Series::method_with(method, s, pts),
                    _ => Series::method(method, pts),
                };
                let series = if let Choice::Scheme(Selection::Magnitude) = choice {
                    series.named(format!("{}, magnitude", method.label()))
                } else {
                    series
                };
                plot.push(series);
            }
            if metric == Metric::LightingDense {
                for method in [Method::IsoSw, Method::Csw] {
                    let key = Key {
                        scene: String::new(),
                        lighting: seq.into(),
                        method,
                        n: cfg.n,
                        choice: AREA,
                        metric,
                    };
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
                plot.push(Series::method(
                    method,
                    r.curve(&image_key(scene, seq, method, cfg.n, AREA)),
                ));
                for s in Selection::ALL {
                    let series = Series::method_with(
                        method,
                        s,
                        r.curve(&image_key(scene, seq, method, cfg.n, Choice::Scheme(s))),
                    )
                    .named(format!("{}, {}", method.label(), s.label()));
                    sel.push(series);
                }
            }
            plot.push(Series::method(
                Method::Sh,
                r.curve(&image_key(scene, seq, Method::Sh, cfg.n, Choice::Degree)),
            ));
            for method in [Method::IsoSw, Method::Csw] {
                if let Some(f) = floor(r, scene, seq, method, cfg.n, m) {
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
    let per_frame_count = per_frame_count(cfg);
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
                plot.push(Series::method(
                    method,
                    r.per_frame(&image_key(scene, seq, method, cfg.n, choice), count),
                ));
            }
            for method in [Method::IsoSw, Method::Csw] {
                let pts = r.per_frame(&image_key(scene, seq, method, cfg.n, Choice::All), m);
                if !pts.is_empty() {
                    let style =
                        SeriesStyle::reference(method.style().color).with_stroke(Stroke::Dotted);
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
            "Run time against error ({} threads; times measured under GRACE)",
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
            let mut variants =
                vec![(Method::IsoSw, cfg.n), (Method::Csw, cfg.n), (Method::Sh, cfg.n)];
            if r.timings.iter().any(|t| t.scene == scene && t.n == cfg.n_fine) {
                variants.push((Method::IsoSw, cfg.n_fine));
                variants.push((Method::Csw, cfg.n_fine));
            }
            let mut series = Vec::new();
            for (method, n) in variants {
                let choice = if method == Method::Sh { Choice::Degree } else { AREA };
                let key = image_key(scene, seq, method, n, choice);
                let mut pts = Vec::new();
                let mut labels = Vec::new();
                for t in
                    r.timings.iter().filter(|t| t.scene == scene && t.method == method && t.n == n)
                {
                    if let Some(e) = r.mean(&key, t.count) {
                        pts.push((t.total_ms, e));
                        labels.push(t.count.to_string());
                    }
                }
                all.extend(pts.iter().copied());
                let mut s = Series::method(method, pts).with_point_labels(labels);
                if n != cfg.n {
                    s = s
                        .named(format!("{}, N = {n}", method.label()))
                        .with_style(method.style().hollow().with_stroke(Stroke::Dashed));
                }
                series.push(s);
            }
            for grid_method in [Method::IsoSw, Method::Csw] {
                for n in [cfg.n, cfg.n_fine] {
                    let grid = if grid_method == Method::IsoSw { "isocube" } else { "cubemap" };
                    let mm = 6 * (n as usize).pow(2);
                    let t = r.timings.iter().find(|t| {
                        t.scene == scene
                            && t.method == Method::BruteForce
                            && t.grid == grid
                            && t.n == n
                    });
                    if let (Some(t), Some(f)) = (t, floor(r, scene, seq, grid_method, n, mm)) {
                        all.push((t.total_ms, f));
                        let mut style =
                            Method::BruteForce.style().with_color(grid_method.style().color);
                        if n != cfg.n {
                            style = style.hollow();
                        }
                        series.push(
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
            for s in series {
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
            let pts = r.curve(&image_key("teapot", seq, method, n, AREA));
            if pts.is_empty() {
                continue;
            }
            any_fine |= n == cfg.n_fine;
            let mm = 6 * (n as usize).pow(2);
            let mut s = Series::method(method, pts).named(format!("{}, N = {n}", method.label()));
            if n != cfg.n {
                s = s.with_style(method.style().hollow().with_stroke(Stroke::Dashed));
            }
            plot.push(s);
            if let Some(f) = floor(r, "teapot", seq, method, n, mm) {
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

    write_atomic(&outcome.csv, r.to_csv().as_bytes())?;
    let params = params_json(cfg, data, outcome)?;
    write_atomic(&outcome.params, serde_json::to_string_pretty(&params)?.as_bytes())?;
    outcome.plots = plots;
    outcome.warnings = warnings;
    let report = report_text(cfg, data, outcome, m, m_fine)?;
    report.write(&outcome.report)?;
    Ok(())
}

/// The CPU model from `/proc/cpuinfo` (`unknown` elsewhere).
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|v| v.trim().to_owned())
        })
        .unwrap_or_else(|| "unknown".into())
}

/// The current UTC date and time, `YYYY-MM-DD HH:MM UTC`.
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil from days (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let mo = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(mo <= 2);
    format!("{y:04}-{mo:02}-{d:02} {:02}:{:02} UTC", rem / 3600, rem % 3600 / 60)
}

fn scale_name(s: Scale) -> &'static str {
    match s {
        Scale::Quick => "quick",
        Scale::Full => "full",
        Scale::Smoke => "smoke",
    }
}

fn params_json(
    cfg: &PaperConfig,
    data: &Datasets,
    o: &PaperOutcome,
) -> anyhow::Result<serde_json::Value> {
    let repo = cfg.capture.data_dir.parent().unwrap_or(&cfg.capture.data_dir);
    Ok(json!({
        "command": command(cfg),
        "scale": scale_name(cfg.scale),
        "date": utc_now(),
        "git_revision": capture::datasets::git_revision(repo),
        "machine": { "cpu": cpu_model(), "threads": rayon::current_num_threads(), "logical_cpus": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1) },
        "capture": {
            "resolution": cfg.capture.resolution,
            "cell_samples": cfg.capture.cell_samples,
            "iais": data.iais.iter().map(|i| json!({"scene": i.scene, "grid": i.grid.label(), "path": i.path, "cached": i.cached})).collect::<Vec<_>>(),
            "controls": data.controls.iter().map(|c| json!({"scene": c.scene, "dense": c.dense, "dir": c.dir, "cached": c.cached})).collect::<Vec<_>>(),
            "lightings": data.lightings.iter().map(|l| json!({"name": l.name(), "map": l.sequence.env.name(), "file": l.map_path, "frames": l.frames(), "step_deg": l.sequence.step_deg, "clamped_negative": l.clamped_negative})).collect::<Vec<_>>(),
            "materials": "see each IAI's manifest.json",
        },
        "lightmaps": o.lmaps.iter().map(|l| json!({"scene": l.scene, "basis": l.kind.label(), "n": l.n, "path": l.path, "iai": l.iai, "cached": l.cached, "build_seconds": l.seconds, "options": "relight::BuildOptions::default() with the basis set: Weighting::Lighting, threshold 0, f32 codec"})).collect::<Vec<_>>(),
        "experiments": {
            "n": cfg.n, "n_fine": cfg.n_fine, "sh_order": cfg.sh_order,
            "counts": cfg.counts, "sh_counts": cfg.sh_counts(),
            "pareto_counts": PARETO_COUNTS, "figure_counts": super::config::FIGURE_COUNTS,
            "image_frame_stride": cfg.frame_stride, "lighting_frame_stride": cfg.lighting_frame_stride,
            "timing_frames": cfg.timing_frames, "brute_timing_frames": cfg.brute_timing_frames,
            "dense_lighting_directions": cfg.dense_lighting,
            "sampling": format!("{:?}", cfg.sampling),
            "skip_zero_lightmaps": cfg.skip_zero_lightmaps,
            "selection_default": "area-weighted |mu_k| A_k (the paper's)",
        },
        "stages": o.stages.iter().map(|s| json!({"name": s.name, "seconds": s.seconds})).collect::<Vec<_>>(),
        "wall_seconds": o.seconds,
    }))
}

fn command(cfg: &PaperConfig) -> String {
    format!(
        "cargo xtask paper --{}{}",
        scale_name(cfg.scale),
        if cfg.fresh { " --fresh" } else { "" }
    )
}

fn fmt_count(v: Result<f64, bool>, max: usize) -> String {
    match v {
        Ok(c) => format!("{c:.0}"),
        Err(true) => "< 10".into(),
        Err(false) => format!("> {max}"),
    }
}

/// The headline table: CSW's error at 100 and 200 coefficients and the IsoSW count for the same error.
pub fn headline_table(cfg: &PaperConfig, r: &Results) -> Table {
    headline_table_for(cfg, r, Metric::Image)
}

/// [`headline_table`] for the image errors of `metric` ([`Metric::Image`] or [`Metric::ImagePoint`]), with the
/// brute-force floors of both grids.
pub fn headline_table_for(cfg: &PaperConfig, r: &Results, metric: Metric) -> Table {
    let m = cfg.coefficient_count();
    let mut table = Table::new([
        "setting",
        "CSW error at 100",
        "IsoSW error at 100",
        "IsoSW coefficients for CSW's error at 100",
        "paper",
        "CSW error at 200",
        "IsoSW error at 200",
        "IsoSW coefficients for CSW's error at 200",
        "paper",
        "floor CSW",
        "floor IsoSW",
    ]);
    for (scene, seq, p100, p200) in PAPER_TABLE {
        let csw = metric_key(scene, seq, Method::Csw, cfg.n, AREA, metric);
        let iso_key = metric_key(scene, seq, Method::IsoSw, cfg.n, AREA, metric);
        let iso = r.curve(&iso_key);
        let max = iso.last().map_or(0, |p| p.0 as usize);
        let mut row = vec![Cell::text(setting_name(scene, seq))];
        for (count, paper) in [(100usize, p100), (200, p200)] {
            if count >= m {
                row.extend([
                    Cell::text("n/a"),
                    Cell::text("n/a"),
                    Cell::text("n/a"),
                    Cell::int(paper as i64),
                ]);
                continue;
            }
            match r.mean(&csw, count) {
                Some(e) => {
                    row.push(Cell::num(e, 3));
                    row.push(r.mean(&iso_key, count).map_or(Cell::empty(), |v| Cell::num(v, 3)));
                    row.push(Cell::numeric(fmt_count(count_for_error(&iso, e), max)));
                }
                None => row.extend([Cell::empty(), Cell::empty(), Cell::empty()]),
            }
            row.push(Cell::int(paper as i64));
        }
        for method in [Method::Csw, Method::IsoSw] {
            let key = metric_key(scene, seq, method, cfg.n, Choice::All, metric);
            row.push(r.mean(&key, m).map_or(Cell::empty(), |v| Cell::num(v, 3)));
        }
        table.row(row);
    }
    table
}

fn spread_cells(s: Option<Spread>) -> Vec<Cell> {
    match s {
        Some(s) => vec![
            Cell::num(s.mean, 3),
            Cell::num(s.std, 2),
            Cell::num(s.min, 3),
            Cell::num(s.max, 3),
            Cell::num(s.max_over_min(), 3),
        ],
        None => vec![Cell::empty(); 5],
    }
}

fn report_text(
    cfg: &PaperConfig,
    data: &Datasets,
    o: &PaperOutcome,
    m: usize,
    m_fine: usize,
) -> anyhow::Result<Report> {
    let r = &o.results;
    let repo = cfg.capture.data_dir.parent().unwrap_or(&cfg.capture.data_dir);
    let threads = rayon::current_num_threads();
    let mut report = Report::new(
        "Isocube spherical wavelets for image-based relighting: the paper's experiments",
    );
    report.paragraph(format!(
        "Written by `{}` on {} at git revision `{}`, on {} with {threads} threads; the whole run took {:.1} s wall. Every number below was computed in this run; the columns labelled \"paper\" are the seed paper's (Wan et al. 2011, Section IV) for comparison.",
        command(cfg), utc_now(), capture::datasets::git_revision(repo), cpu_model(), o.seconds
    ));

    // Headline.
    let table = headline_table(cfg, r);
    let mut fewer = 0;
    let mut compared = 0;
    for (scene, seq, _, _) in PAPER_TABLE {
        for count in [100usize, 200] {
            let (Some(c), Some(i)) = (
                r.mean(&image_key(scene, seq, Method::Csw, cfg.n, AREA), count),
                r.mean(&image_key(scene, seq, Method::IsoSw, cfg.n, AREA), count),
            ) else {
                continue;
            };
            compared += 1;
            if i < c {
                fewer += 1;
            }
        }
    }
    report.push(
        Section::new("Headline: coefficients IsoSW needs for CSW's image error")
            .paragraph(format!(
                "Mean eq. 16 image error over the measured frames (every {} frame(s) of each {}-frame sequence), area-weighted selection on both grids (N = {}, M = {m}). The IsoSW count is interpolated linearly in log–log between the measured counts of its curve.",
                cfg.frame_stride, data.lightings.first().map_or(0, |l| l.frames()), cfg.n
            ))
            .table(&table)
            .paragraph(format!(
                "IsoSW's error is below CSW's at the same count in {fewer} of {compared} (setting, count) pairs of the table."
            ))
            .subheading("The same with the paper's point sampling")
            .paragraph("The environment sampled at texel centres (`Sampling::Point`, what the paper does) instead of integrated over each texel; the floors are those of brute force with point-sampled lighting. This tests how much of the paper's gap comes from sampling.")
            .table(&headline_table_for(cfg, r, Metric::ImagePoint)),
    );

    // Fig. 13.
    let mut t13 = Table::new([
        "sequence",
        "measure",
        "IsoSW at 100",
        "CSW at 100",
        "SH at 100",
        "IsoSW at 200",
        "CSW at 200",
        "IsoSW all M (floor)",
        "CSW all M (floor)",
    ]);
    for seq in SEQUENCES {
        for metric in [Metric::LightingGrid, Metric::LightingDense] {
            let k = |method, choice| Key {
                scene: String::new(),
                lighting: seq.into(),
                method,
                n: cfg.n,
                choice,
                metric,
            };
            let v = |method, choice, c| {
                r.mean(&k(method, choice), c).map_or(Cell::empty(), |v| Cell::num(v, 3))
            };
            t13.row([
                Cell::text(seq),
                Cell::text(if metric == Metric::LightingGrid { "own grid" } else { "dense set" }),
                v(Method::IsoSw, AREA, 100),
                v(Method::Csw, AREA, 100),
                v(Method::Sh, Choice::Degree, 100),
                v(Method::IsoSw, AREA, 200),
                v(Method::Csw, AREA, 200),
                v(Method::IsoSw, AREA, m),
                v(Method::Csw, AREA, m),
            ]);
        }
    }
    report.push(
        Section::new("Fig. 13: lighting approximation error")
            .paragraph(format!(
                "Eq. 15 (relative squared error of the reconstructed radiance) averaged over every {} frame(s) of each sequence, against the coefficient count; on each grid's own samples (what the paper plots — the two grids are compared on different samples) and on a common spherical-Fibonacci set of {} directions (a fair comparison; with all M coefficients this is each grid's own discretisation error). Environment sampled with `Sampling::{:?}`; dashed: magnitude selection.",
                cfg.lighting_frame_stride, cfg.dense_lighting, cfg.sampling
            ))
            .image("Fig. 13", "fig13.png")
            .table(&t13),
    );

    // Fig. 14 + floors.
    let mut floors = Table::new([
        "setting",
        "grid",
        "N",
        "brute-force floor (eq. 16)",
        "area-weighted at 100",
        "at 200",
        "at 1000",
        "floor / error at 200",
    ]);
    for scene in SCENES {
        for seq in SEQUENCES {
            for (method, grid) in [(Method::IsoSw, "isocube"), (Method::Csw, "cube map")] {
                for (n, mm) in [(cfg.n, m), (cfg.n_fine, m_fine)] {
                    let Some(f) = floor(r, scene, seq, method, n, mm) else { continue };
                    let key = image_key(scene, seq, method, n, AREA);
                    let at = |c| r.mean(&key, c).map_or(Cell::empty(), |v| Cell::num(v, 3));
                    let ratio = r.mean(&key, 200).map_or(Cell::empty(), |e| Cell::num(f / e, 2));
                    floors.row([
                        Cell::text(setting_name(scene, seq)),
                        Cell::text(grid),
                        Cell::int(n as i64),
                        Cell::num(f, 3),
                        at(100),
                        at(200),
                        at(1000),
                        ratio,
                    ]);
                }
            }
        }
    }
    report.push(
        Section::new("Fig. 14: image error against coefficients")
            .paragraph("Eq. 16 (relative squared image error against the dense control) averaged over the measured frames, for the four settings; SH at its own counts (l + 1)². Horizontal lines: brute force (eq. 3 over every light of the grid, computed here as the full-coefficient relight, which equals it to rounding) against the control — the grid's discretisation floor, which no selection on that grid can beat.")
            .image("Fig. 14", "fig14.png")
            .subheading("Discretisation floors")
            .table(&floors),
    );

    // Selection schemes.
    let mut tsel = Table::new([
        "setting",
        "method",
        "area-weighted (paper) at 100",
        "magnitude at 100",
        "transport-weighted at 100",
        "area at 200",
        "magnitude at 200",
        "transport at 200",
        "best at 100",
    ]);
    let mut paper_wins = 0;
    let mut sel_total = 0;
    for scene in SCENES {
        for seq in SEQUENCES {
            for method in [Method::IsoSw, Method::Csw] {
                let v = |s, c| r.mean(&image_key(scene, seq, method, cfg.n, Choice::Scheme(s)), c);
                let at100: Vec<Option<f64>> = Selection::ALL.iter().map(|&s| v(s, 100)).collect();
                let best = Selection::ALL
                    .iter()
                    .zip(&at100)
                    .filter_map(|(s, e)| e.map(|e| (s, e)))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .map(|(s, _)| *s);
                if let Some(b) = best {
                    sel_total += 1;
                    if b == Selection::AreaWeighted {
                        paper_wins += 1;
                    }
                }
                let mut row =
                    vec![Cell::text(setting_name(scene, seq)), Cell::text(method.label())];
                row.extend(at100.iter().map(|e| e.map_or(Cell::empty(), |e| Cell::num(e, 3))));
                row.extend(
                    Selection::ALL
                        .iter()
                        .map(|&s| v(s, 200).map_or(Cell::empty(), |e| Cell::num(e, 3))),
                );
                row.push(Cell::text(best.map_or("", |b| b.label())));
                tsel.row(row);
            }
        }
    }
    report.push(
        Section::new("Selection schemes")
            .paragraph(format!(
                "The paper's area-weighted priority |μ_k|·A_k against the largest |μ_k| and the transport-weighted |μ_k|·‖λ_k‖ (which knows how much each lightmap contributes to the image). All-zero lightmaps are {} by the area and magnitude schemes.",
                if cfg.skip_zero_lightmaps { "skipped (the `Relighter` default, so no budget is spent on a lightmap that adds nothing)" } else { "not skipped (the paper's budget accounting)" }
            ))
            .image("Selection schemes", "selection.png")
            .table(&tsel)
            .paragraph(format!(
                "The paper's area-weighted scheme gives the lowest error at 100 coefficients in {paper_wins} of {sel_total} (setting, grid) pairs{}.",
                if paper_wins < sel_total { "; elsewhere another scheme beats the paper's own choice" } else { "" }
            )),
    );

    // Fig. 15.
    let per_frame_count = per_frame_count(cfg);
    let sh_count = cfg.sh_counts().into_iter().filter(|&c| c <= per_frame_count).max().unwrap_or(1);
    let mut t15 = Table::new(["setting", "method", "mean", "std", "min", "max", "max/min"]);
    for scene in SCENES {
        for seq in SEQUENCES {
            for (method, choice, count) in [
                (Method::IsoSw, AREA, per_frame_count),
                (Method::Csw, AREA, per_frame_count),
                (Method::Sh, Choice::Degree, sh_count),
            ] {
                let mut row =
                    vec![Cell::text(setting_name(scene, seq)), Cell::text(method.label())];
                row.extend(spread_cells(
                    r.spread(&image_key(scene, seq, method, cfg.n, choice), count),
                ));
                t15.row(row);
            }
        }
    }
    report.push(
        Section::new(format!("Fig. 15: per-frame image error at {per_frame_count} coefficients"))
            .paragraph(format!("Eq. 16 for every measured frame (every {} frame(s) of the sequence; SH at {sh_count} coefficients); dotted: each grid's brute-force floor in that frame. The paper's claim is that IsoSW's quality is more even over time: compare the std and max/min columns.", cfg.frame_stride))
            .image("Fig. 15", "fig15.png")
            .table(&t15),
    );

    // Pareto.
    let mut tt = Table::new([
        "scene",
        "method",
        "grid",
        "N",
        "coefficients",
        "median ms per frame (all)",
        "median ms render only",
        "frames timed",
    ]);
    for t in &r.timings {
        tt.row([
            Cell::text(t.scene.to_uppercase()),
            Cell::text(t.method.label()),
            Cell::text(t.grid),
            Cell::int(t.n as i64),
            Cell::int(t.count as i64),
            Cell::num(t.total_ms, 3),
            Cell::num(t.render_ms, 3),
            Cell::int(t.frames as i64),
        ]);
    }
    report.push(
        Section::new("Run time against error")
            .paragraph(format!(
                "Median wall time per frame of the `Relighter` (projection of the rotated environment, selection, render) over {} frames spread over GRACE after a warm-up frame, and of brute force (grid sampling + eq. 3 over every light, `relight::brute_force_into`) over {} frame(s); the error of each point is Fig. 14's mean for that setting and count. Run time does not depend on the lighting (the same number of lightmaps is read), so both sequences share the GRACE timings. Machine: {}, {threads} threads, {}; other jobs may share the cores, so only ratios within this run are meaningful. TEAPOT is also shown at N = {} (hollow markers): its brute-force floor moves down while the relight cost stays a function of M′.",
                cfg.timing_frames, cfg.brute_timing_frames, cpu_model(), utc_now(), cfg.n_fine
            ))
            .image("Pareto", "pareto.png")
            .table(&tt),
    );
    if o.plots.iter().any(|p| p.ends_with("floor_n64.png")) {
        report.push(
            Section::new(format!("The floor at N = {} and N = {}", cfg.n, cfg.n_fine))
                .paragraph("TEAPOT's error curves and brute-force floors on both grids at both resolutions (area-weighted selection).")
                .image("Floor", "floor_n64.png"),
        );
    }

    // Image figures.
    let mut figs = Section::new("Image figures (Figs. 1, 16, 17, 18)").paragraph(
        "Control (the dense set), CSW (top) and IsoSW (bottom) at 49, 60, 100 and 200 coefficients with their eq. 16 errors, and the false-colour per-pixel error |approximation − control| / mean control (one scale per figure). Every panel is also saved as PNG and EXR in `figures/`.",
    );
    for f in &o.figure_results {
        let rel = f
            .montage
            .strip_prefix(&cfg.out_dir)
            .unwrap_or(&f.montage)
            .to_string_lossy()
            .into_owned();
        let mut line = String::new();
        for (method, count, e) in &f.errors {
            let _ = write!(line, "{} {count}: {}; ", method.label(), format_sig(*e, 3));
        }
        figs = figs
            .subheading(f.spec.title)
            .image(f.spec.title, &rel)
            .paragraph(format!("Eq. 16: {}", line.trim_end_matches("; ")));
    }
    report.push(figs);

    // Honest discussion.
    report.push(discussion(cfg, r, m, &o.figure_results));

    // Parameters and scale.
    let mut stages = Table::new(["stage", "seconds"]);
    for s in &o.stages {
        stages.row([Cell::text(&s.name), Cell::num(s.seconds, 3)]);
    }
    let lightings: Vec<String> = data
        .lightings
        .iter()
        .map(|l| {
            format!(
                "{}: map `{}`, {} frame(s) of {}°, {} negative samples clamped",
                l.name(),
                l.sequence.env.name(),
                l.frames(),
                l.sequence.step_deg,
                l.clamped_negative
            )
        })
        .collect();
    let mut items = vec![
        format!("images {0}×{0} px; IAIs on the isocube and the cube map at N = {1} (M = {m}) for TEAPOT and BUNNY, and at N = {2} (M = {m_fine}) for TEAPOT", cfg.capture.resolution, cfg.n, cfg.n_fine),
        format!("controls: {}", data.controls.iter().map(|c| format!("{} from {} cell-averaged directions", c.scene, c.dense)).collect::<Vec<_>>().join(", ")),
        format!("lightmaps: Haar (IsoHaar, CubeHaar) and SH up to degree {} ({} coefficients, isocube N = {} quadrature); ΔΩ on the lighting (Ng et al.'s weighting), no transport threshold, f32 storage", cfg.sh_order, (cfg.sh_order + 1).pow(2), cfg.n),
        format!("environment sampling on the grid: `Sampling::{:?}` (the paper samples texel centres, `Sampling::Point`)", cfg.sampling),
        format!("counts: {:?}; SH counts {:?}", cfg.counts, cfg.sh_counts()),
        format!("image errors on every {} frame(s), lighting errors on every {} frame(s)", cfg.frame_stride, cfg.lighting_frame_stride),
        "materials, camera and mesh hashes: each dataset's `manifest.json` (paths in `params.json`)".into(),
    ];
    items.extend(lightings);
    let mut sets = Table::new(["scene", "basis", "N", "file MB", "build seconds"]);
    for l in &o.lmaps {
        let mb = std::fs::metadata(&l.path).map_or(f64::NAN, |m| m.len() as f64 / 1e6);
        let build = if l.cached { Cell::text("cached") } else { Cell::num(l.seconds, 3) };
        sets.row([
            Cell::text(&l.scene),
            Cell::text(l.kind.label()),
            Cell::int(i64::from(l.n)),
            Cell::num(mb, 3),
            build,
        ]);
    }
    report.push(
        Section::new("Parameters and reproduction")
            .paragraph(format!("All parameters are in `params.json`, every measurement (per frame and aggregated) in `results.csv`. Reproduce with `{}` at the revision above; `--fresh` rebuilds the cached captures and lightmaps.", command(cfg)))
            .bullets(items)
            .subheading("Lightmap sets (f32, sparse blocks where smaller)")
            .table(&sets)
            .subheading("Wall time per stage")
            .table(&stages),
    );
    if !o.warnings.is_empty() {
        report.push(Section::new("Plot warnings").bullets(&o.warnings));
    }
    Ok(report)
}

fn discussion(
    cfg: &PaperConfig,
    r: &Results,
    m: usize,
    figures: &[super::figures::FigureResult],
) -> Section {
    let mut items = Vec::new();
    for scene in SCENES {
        for seq in SEQUENCES {
            let name = setting_name(scene, seq);
            let iso = r.mean(&image_key(scene, seq, Method::IsoSw, cfg.n, AREA), 100);
            let csw = r.mean(&image_key(scene, seq, Method::Csw, cfg.n, AREA), 100);
            let fi = floor(r, scene, seq, Method::IsoSw, cfg.n, m);
            let fc = floor(r, scene, seq, Method::Csw, cfg.n, m);
            let (Some(iso), Some(csw)) = (iso, csw) else { continue };
            let mut text = if iso < csw {
                format!(
                    "{name}: IsoSW is better at 100 coefficients ({} vs CSW {}, {:.0} % lower).",
                    format_sig(iso, 3),
                    format_sig(csw, 3),
                    100.0 * (1.0 - iso / csw)
                )
            } else {
                format!(
                    "{name}: IsoSW is **not** better at 100 coefficients ({} vs CSW {}).",
                    format_sig(iso, 3),
                    format_sig(csw, 3)
                )
            };
            if let (Some(fi), Some(fc)) = (fi, fc) {
                let near = |e: f64, f: f64| f > 0.5 * e;
                if near(iso, fi) || near(csw, fc) {
                    let _ = write!(
                        text,
                        " The brute-force floors (isocube {}, cube map {}) are more than half of these errors, so the comparison is dominated by each grid's discretisation of the lighting and transport, not by the wavelet truncation.",
                        format_sig(fi, 3),
                        format_sig(fc, 3)
                    );
                } else {
                    let _ = write!(
                        text,
                        " The floors (isocube {}, cube map {}) are well below, so truncation dominates.",
                        format_sig(fi, 3),
                        format_sig(fc, 3)
                    );
                }
                if iso >= csw && fi > fc {
                    text.push_str(" The isocube's own floor is the higher one here, so at this N IsoSW cannot win once truncation stops mattering.");
                }
            }
            items.push(text);
        }
    }
    let reasons = [
        "Floors: where the brute-force floor is close to the error at 100–200 coefficients (compact bright sources, as in the GRACE stand-in), both methods are limited by how each grid discretises the light, and the grids' floors differ by little; the paper's plots have no floor to compare with.",
        "ΔΩ weighting: with ΔΩ on the lighting (Ng et al.'s weighting, used for both grids), CSW's coefficients already carry the cube map's unequal texel solid angles, and its area-weighted priority |μ_k|·A_k uses the true spherical areas, which removes much of the bias the paper attributes to the cube map.",
        "Sampling: we integrate the environment over each texel (`Sampling::Area`); the paper samples texel centres, where a small light on a large face-centre texel of the cube map aliases — the error IsoSW's equal areas avoid. Our stand-in maps (studio, courtyard) are not the paper's light probes.",
    ];
    let mut point = Vec::new();
    for scene in SCENES {
        for seq in SEQUENCES {
            let f = |method, metric| {
                r.mean(&metric_key(scene, seq, method, cfg.n, Choice::All, metric), m)
            };
            if let (Some(pi), Some(pc), Some(ai), Some(ac)) = (
                f(Method::IsoSw, Metric::ImagePoint),
                f(Method::Csw, Metric::ImagePoint),
                f(Method::IsoSw, Metric::Image),
                f(Method::Csw, Metric::Image),
            ) {
                point.push(format!(
                    "{}: floors isocube {} / cube map {} (area sampling {} / {})",
                    setting_name(scene, seq),
                    format_sig(pi, 3),
                    format_sig(pc, 3),
                    format_sig(ai, 3),
                    format_sig(ac, 3)
                ));
            }
        }
    }
    if !point.is_empty() {
        items.push(format!(
            "Point sampling (the paper's): the brute-force floors become {}. Where compact bright lights dominate (GRACE stand-in) the cube map's point-sampled floor is the higher one and IsoSW needs far fewer coefficients (see the second headline table); under broad lighting the order can flip. Area sampling removes most of that aliasing for both grids.",
            point.join("; ")
        ));
    }
    let count = per_frame_count(cfg);
    let mut even = 0;
    let mut settings = 0;
    for scene in SCENES {
        for seq in SEQUENCES {
            let spread = |method| r.spread(&image_key(scene, seq, method, cfg.n, AREA), count);
            if let (Some(i), Some(c)) = (spread(Method::IsoSw), spread(Method::Csw)) {
                settings += 1;
                if i.max_over_min() < c.max_over_min() {
                    even += 1;
                }
            }
        }
    }
    let mut stills = Vec::new();
    for f in figures {
        let at = |method| f.errors.iter().filter(|e| e.0 == method).map(|e| e.2).next_back();
        if let (Some(i), Some(c)) = (at(Method::IsoSw), at(Method::Csw)) {
            stills.push(format!(
                "{}: IsoSW {} vs CSW {} at the largest figure count ({:.1}×)",
                f.spec.name,
                format_sig(i, 3),
                format_sig(c, 3),
                c / i
            ));
        }
    }
    items.push(format!(
        "Evenness over time (Fig. 15): IsoSW's max/min over the frames is smaller than CSW's in {even} of {settings} settings. Image figures: {}.",
        stills.join("; ")
    ));
    Section::new("Where we agree and disagree with the paper")
        .bullets(items)
        .paragraph("Likely reasons for the differences:")
        .bullets(reasons)
}
