//! `report.md`: the headline, one section per figure with its table, the selection schemes, run times, the image
//! figures, where this run agrees and disagrees with the paper, and the parameters.

use std::fmt::Write as _;

use capture::Datasets;
use relight::Priority;
use report::{Cell, Report, Section, Table, format_sig};

use super::config::{PAPER_TABLE, PaperConfig, SCENES, SEQUENCES, setting_name};
use super::figures::FigureResult;
use super::method::{Method, basis_label, scheme_label};
use super::outcome::PaperOutcome;
use super::params::{command, cpu_model, utc_now};
use super::samples::{AREA, Choice, Key, Metric, Results};
use super::tables::{Convergence, control_error, control_estimates, convergence_means};
use super::tables::{headline_table, headline_table_for, spread_cells};

/// The report of a run.
///
/// # Errors
/// None at present (the signature leaves room for sections that read files).
pub(crate) fn report_text(
    cfg: &PaperConfig,
    data: &Datasets,
    o: &PaperOutcome,
) -> anyhow::Result<Report> {
    let r = &o.results;
    let m = cfg.coefficient_count();
    let m_fine = 6 * (cfg.n_fine as usize).pow(2);
    let threads = rayon::current_num_threads();
    let mut report = Report::new(
        "Isocube spherical wavelets for image-based relighting: the paper's experiments",
    );
    report.paragraph(format!(
        "Written by `{}` on {} at git revision `{}`, on {} with {threads} threads; the whole run took {:.1} s wall. Every number below was computed in this run; the columns labelled \"paper\" are the seed paper's (Wan et al. 2011, Section IV) for comparison.",
        command(cfg), utc_now(), o.git_revision, cpu_model(), o.seconds
    ));

    // Headline.
    let table = headline_table(cfg, r);
    let mut fewer = 0;
    let mut compared = 0;
    for (scene, seq, _, _) in PAPER_TABLE {
        for count in [100usize, 200] {
            let (Some(c), Some(i)) = (
                r.mean(&Key::image(scene, seq, Method::Csw, cfg.n, AREA), count),
                r.mean(&Key::image(scene, seq, Method::IsoSw, cfg.n, AREA), count),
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
                "Mean eq. 16 image error over the measured frames (every {} frame(s) of each {}-frame sequence), area-weighted selection on both grids (N = {}, M = {m}). The IsoSW count is interpolated linearly in log–log between the measured counts of its curve. A floor marked (control-limited) is below 10× the control's largest estimated error (see Discretisation floors): the control, not the grid, limits it.",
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
            let k = |method, choice| Key::new("", seq, method, cfg.n, choice, metric);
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
        "setting".to_owned(),
        "grid".into(),
        "N".into(),
        "brute-force floor (eq. 16)".into(),
        "area-weighted at 100".into(),
        "at 200".into(),
        "at 1000".into(),
        "floor / error at 200".into(),
        "control's error (largest estimate)".into(),
        "floor ≥ 10× control's error".into(),
        format!("N = {} floor on the same frames", cfg.n),
    ]);
    for scene in SCENES {
        for seq in SEQUENCES {
            let control = control_error(cfg, r, scene, seq);
            for (method, grid) in [Method::IsoSw, Method::Csw].map(|m| (m, m.grid_name())) {
                for (n, mm) in [(cfg.n, m), (cfg.n_fine, m_fine)] {
                    let Some(f) = r.floor(scene, seq, method, n, mm) else { continue };
                    let key = Key::image(scene, seq, method, n, AREA);
                    let at = |c| r.mean(&key, c).map_or(Cell::empty(), |v| Cell::num(v, 3));
                    let ratio = r.mean(&key, 200).map_or(Cell::empty(), |e| Cell::num(f / e, 2));
                    let same_frames = if n == cfg.n {
                        Cell::empty()
                    } else {
                        coarse_floor_on_frames(cfg, r, scene, seq, method, n)
                            .map_or(Cell::empty(), |v| Cell::num(v, 3))
                    };
                    floors.row([
                        Cell::text(setting_name(scene, seq)),
                        Cell::text(grid),
                        Cell::int(n as i64),
                        Cell::num(f, 3),
                        at(100),
                        at(200),
                        at(1000),
                        ratio,
                        control.map_or(Cell::empty(), |c| Cell::num(c, 2)),
                        Cell::text(match control {
                            Some(c) if f >= 10.0 * c => "yes",
                            Some(_) => "no: the control limits it",
                            None => "not checked",
                        }),
                        same_frames,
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
            .table(&floors)
            .paragraph(floor_rule_sentence(cfg, r))
            .subheading("Is the control accurate enough? (triangulation)")
            .paragraph("Every floor and image error is measured against the dense control C. With the brute-force images A and B of two grids, if the three errors are independent, e(A, C) + e(B, C) − e(A, B) = 2c², c² the control's own squared error in eq. 16's form (relative to Σ C²). The pairs: the isocube and the cube map at the same N, and one grid at N and 2N (TEAPOT), on the frames both measured; mean over those frames. A value near zero or negative means the pair cannot resolve the control's error (or the grids' errors are correlated). A brute-force value counts as a grid's floor only where the control's error is at most a tenth of it.")
            .table(&triangulation_table(cfg, r))
            .subheading("Does the control converge?")
            .paragraph(format!(
                "Each scene's control rendered again at {0}×{0} pixels with its D directions, 4D and 16D (spherical Fibonacci lattices, cell-averaged as the run's controls are), and, where the run's control is importance-sampled (a rotated isocube partition with its bright cells split into exact quarters, refined by every frame of the run), that control too, lit by {1} frames of each sequence spread over it: eq. 16 of each against the uniform 16D one, mean over those frames. The run's control's column (importance-sampled where there is one, else D) is one of the estimates the floor rule above uses.",
                super::experiments::CONVERGENCE_RESOLUTION.min(cfg.capture.resolution),
                super::experiments::CONVERGENCE_FRAMES
            ))
            .table(&convergence_table(cfg, r))
            .paragraph(convergence_sentence(cfg, r)),
    );

    // Selection schemes.
    let (tsel, paper_wins, sel_total) = selection_table(cfg, r);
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
    let per_frame_count = cfg.per_frame_count();
    let sh_count = cfg.sh_counts().into_iter().filter(|&c| c <= per_frame_count).max().unwrap_or(1);
    let t15 = fig15_table(cfg, r, per_frame_count, sh_count);
    report.push(
        Section::new(format!("Fig. 15: per-frame image error at {per_frame_count} coefficients"))
            .paragraph(format!("Eq. 16 for every measured frame (every {} frame(s) of the sequence; SH at {sh_count} coefficients); dotted: each grid's brute-force floor in that frame. The paper's claim is that IsoSW's quality is more even over time: compare the std and max/min columns.", cfg.frame_stride))
            .image("Fig. 15", "fig15.png")
            .table(&t15),
    );

    // Pareto.
    let mut tt = Table::new([
        "scene",
        "lighting",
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
            Cell::text(t.lighting.clone()),
            Cell::text(t.method.label()),
            Cell::text(t.grid.to_string()),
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
                "Median wall time per frame of the `Relighter` (projection of the rotated environment, selection, render) over {} frames spread over each lighting sequence after a warm-up frame, and of brute force (grid sampling + eq. 3 over every light, `relight::brute_force_into`) over {} frame(s); the error of each point is Fig. 14's mean for that setting and count, and its time was measured under the same lighting (the projection, the selection and which lightmaps a frame reads depend on it). Machine: {}, {threads} threads, {}; other jobs may share the cores, so only ratios within this run are meaningful. TEAPOT is also shown at N = {} (hollow markers). {}",
                cfg.timing_frames, cfg.brute_timing_frames, cpu_model(), utc_now(), cfg.n_fine,
                fine_floor_sentence(cfg, r)
            ))
            .image("Pareto", "pareto.png")
            .table(&tt)
            .paragraph(lighting_work_sentence(cfg, r)),
    );
    report.push(super::pareto::section(cfg, r, &o.plots));
    report.push(
        Section::new("Bright sources as interpolated directional lights")
            .paragraph(format!(
                "Under compact bright lights the grid's own discretisation is most of the error: brute force gives each texel's light to the texel's centre. Here each texel holding at least {}% of a frame's energy is taken out of the lighting and relit as one directional light of its energy at its energy centroid ({}² sub-texel points), with the reference image there interpolated bilinearly between the four nearest texel centres of its face (Masselus et al. 2004). The rest is relit by every term (the floor) or by its top {} area-weighted wavelet terms. Such a frame reads four reference images per bright texel besides its lightmaps, so it is also compared with plain wavelets reading as many images (the main count + 4 per bright texel). Eq. 16 against the control, mean over the frames of each floor (worst frame for the last column).",
                format_sig(100.0 * super::bright::BRIGHT_SHARE, 2),
                super::bright::CENTROID_SAMPLES,
                super::bright::main_count(cfg, cfg.coefficient_count()),
            ))
            .table(&super::bright::bright_table(cfg, r))
            .paragraph(super::bright::bright_sentence(cfg, r)),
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

    // The area light's placement.
    let mut placement = Section::new("Where the area light is: Fig. 18 made fair").paragraph(format!(
        "Fig. 18 puts the disc at a cube-face centre, where the cube map's texels are largest: CSW's worst case. Here the same disc (10° across, over the dim sky) is swept through {} longitudes 22.5° apart at the equator and at the latitude of the cube's corners, atan(1/√2): face centres, cube edges and cube corners and the positions between. Eq. 16 with area-weighted selection at the main N against the dense control; the ratio is CSW's error over IsoSW's (above 1: IsoSW better).",
        r.placement_frames(SCENES[0])
    ));
    for scene in SCENES {
        let (table, _) = placement_table(cfg, r, scene);
        placement = placement.subheading(&scene.to_uppercase()).table(&table);
    }
    placement = placement.paragraph(placement_sentence(cfg, r));
    report.push(placement);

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
        format!("lightmaps: Haar (IsoHaar, CubeHaar) and SH up to degree {} ({} coefficients, isocube N = {} quadrature); {}", cfg.sh_order, (cfg.sh_order + 1).pow(2), cfg.n, build_options_text(&o.lmaps)),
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
            Cell::text(basis_label(l.basis)),
            Cell::int(i64::from(l.n())),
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

fn discussion(cfg: &PaperConfig, r: &Results, m: usize, figures: &[FigureResult]) -> Section {
    let mut items = Vec::new();
    for scene in SCENES {
        for seq in SEQUENCES {
            let name = setting_name(scene, seq);
            let iso = r.mean(&Key::image(scene, seq, Method::IsoSw, cfg.n, AREA), 100);
            let csw = r.mean(&Key::image(scene, seq, Method::Csw, cfg.n, AREA), 100);
            let fi = r.floor(scene, seq, Method::IsoSw, cfg.n, m);
            let fc = r.floor(scene, seq, Method::Csw, cfg.n, m);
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
        floor_sentence(cfg, r, m),
        "Weighting and priority (the configuration, not a finding): both grids' sets are built with the same options (see Parameters) and ranked by |μ_k|·A_k with each basis function's true spherical area A_k, so CSW's coefficients and priorities already carry the cube map's unequal texel solid angles.".to_owned(),
        format!(
            "Sampling (the configuration): the environment is sampled with `{}`; the paper samples texel centres, which the point-sampled rows measure. The stand-in maps (studio, courtyard) are not the paper's light probes.",
            cfg.sampling
        ),
    ];
    if let Some(sentence) = point_sampling_sentence(cfg, r, m) {
        items.push(sentence);
    }
    items.push(format!(
        "Placement of the area light (Fig. 18's disc at 32 positions): {}",
        placement_sentence(cfg, r)
    ));
    let count = cfg.per_frame_count();
    let mut even = 0;
    let mut settings = 0;
    for scene in SCENES {
        for seq in SEQUENCES {
            let spread = |method| r.spread(&Key::image(scene, seq, method, cfg.n, AREA), count);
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

/// The selection-scheme table (each scheme's error at 100 and 200 coefficients per setting and grid, and the best
/// at 100), with the number of (setting, grid) pairs where the paper's area-weighted scheme is the best and the
/// number of pairs measured.
pub(super) fn selection_table(cfg: &PaperConfig, r: &Results) -> (Table, usize, usize) {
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
                let v = |s, c| r.mean(&Key::image(scene, seq, method, cfg.n, Choice::Scheme(s)), c);
                let at100: Vec<Option<f64>> = Priority::ALL.iter().map(|&s| v(s, 100)).collect();
                let best = Priority::ALL
                    .iter()
                    .zip(&at100)
                    .filter_map(|(s, e)| e.map(|e| (s, e)))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .map(|(s, _)| *s);
                if let Some(b) = best {
                    sel_total += 1;
                    if b == Priority::Area {
                        paper_wins += 1;
                    }
                }
                let mut row =
                    vec![Cell::text(setting_name(scene, seq)), Cell::text(method.label())];
                row.extend(at100.iter().map(|e| e.map_or(Cell::empty(), |e| Cell::num(e, 3))));
                row.extend(
                    Priority::ALL
                        .iter()
                        .map(|&s| v(s, 200).map_or(Cell::empty(), |e| Cell::num(e, 3))),
                );
                row.push(Cell::text(best.map_or("", scheme_label)));
                tsel.row(row);
            }
        }
    }
    (tsel, paper_wins, sel_total)
}

/// Fig. 15's statistics: per setting and method, the mean, std, min, max and max/min over the measured frames at
/// `per_frame_count` coefficients (SH at `sh_count`).
pub(super) fn fig15_table(
    cfg: &PaperConfig,
    r: &Results,
    per_frame_count: usize,
    sh_count: usize,
) -> Table {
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
                    r.spread(&Key::image(scene, seq, method, cfg.n, choice), count),
                ));
                t15.row(row);
            }
        }
    }
    t15
}

/// What the lightmap sets were built with, read from the options of each (every distinct set of options, so a
/// run that mixes them says so).
fn build_options_text(lmaps: &[super::lightmaps::LmapFile]) -> String {
    let mut texts: Vec<String> = lmaps
        .iter()
        .map(|l| {
            let o = &l.options;
            let weighting = match o.weighting {
                relight::Weighting::Lighting => "ΔΩ on the lighting (Ng et al.'s weighting)",
                relight::Weighting::Transport => "ΔΩ on the transport",
            };
            let threshold = if o.threshold == 0.0 {
                "no transport threshold".to_owned()
            } else {
                format!("transport threshold {}", o.threshold)
            };
            let codec = match &o.write.codec {
                iai_io::Codec::F32 => "f32 storage".to_owned(),
                iai_io::Codec::F16 => "f16 storage".to_owned(),
                iai_io::Codec::Quantized(q) => format!("{}-bit quantized storage", q.bits),
            };
            format!("{weighting}, {threshold}, {codec}, blocks of {} pixels", o.block_pixels)
        })
        .collect();
    texts.sort();
    texts.dedup();
    if texts.is_empty() { "no lightmap sets".to_owned() } else { texts.join("; ") }
}

/// Where the disc of placement sequence `seq` is in frame `t` (turned by t · 22.5° about +z from longitude 0):
/// (latitude°, longitude°, its place on the cube: face centre, edge, corner or between).
fn placement_of(seq: &str, t: f64) -> Option<(f64, f64, &'static str)> {
    let (_, latitude) = capture::PLACEMENT_SEQUENCES.iter().find(|(name, _)| *name == seq)?;
    let longitude = t * 22.5;
    let (sl, cl) = latitude.to_radians().sin_cos();
    let (sp, cp) = longitude.to_radians().sin_cos();
    let mut a = [(cl * cp).abs(), (cl * sp).abs(), sl.abs()];
    a.sort_by(|x, y| y.total_cmp(x));
    let place = if a[1] < 1e-9 {
        "cube-face centre"
    } else if (a[0] - a[2]).abs() < 1e-9 {
        "cube corner"
    } else if (a[0] - a[1]).abs() < 1e-9 && a[2] < 1e-9 {
        "cube edge"
    } else {
        "between"
    };
    Some((*latitude, longitude.rem_euclid(360.0), place))
}

/// The two coefficient counts the placement table shows: 100 and 200, or at small scales the two largest
/// measured counts below M.
fn placement_counts(cfg: &PaperConfig) -> (usize, usize) {
    let counts = cfg.counts_below(cfg.coefficient_count());
    if counts.contains(&100) && counts.contains(&200) {
        return (100, 200);
    }
    match counts[..] {
        [.., a, b] => (a, b),
        [a] => (a, a),
        [] => (1, 1),
    }
}

/// One scene's placements: per position the two methods' eq. 16 at the first of [`placement_counts`] and the
/// ratio at both; returns the table and the (place, ratio at the first count) pairs.
fn placement_table(
    cfg: &PaperConfig,
    r: &Results,
    scene: &str,
) -> (Table, Vec<(&'static str, f64)>) {
    let (c1, c2) = placement_counts(cfg);
    let mut t = Table::new([
        "latitude".to_owned(),
        "longitude".into(),
        "place".into(),
        format!("CSW at {c1}"),
        format!("IsoSW at {c1}"),
        format!("CSW ÷ IsoSW at {c1}"),
        format!("CSW ÷ IsoSW at {c2}"),
    ]);
    let mut ratios = Vec::new();
    for (seq, _) in capture::PLACEMENT_SEQUENCES {
        let key = |method| Key::image(scene, seq, method, cfg.n, AREA);
        let (csw, iso) = (r.per_frame(&key(Method::Csw), c1), r.per_frame(&key(Method::IsoSw), c1));
        let (csw2, iso2) =
            (r.per_frame(&key(Method::Csw), c2), r.per_frame(&key(Method::IsoSw), c2));
        for (&(frame, c), &(_, i)) in csw.iter().zip(&iso) {
            let Some((lat, lon, place)) = placement_of(seq, frame) else { continue };
            let at2 = csw2
                .iter()
                .zip(&iso2)
                .find(|(a, _)| a.0 == frame)
                .map_or(Cell::empty(), |(a, b)| Cell::num(a.1 / b.1, 2));
            ratios.push((place, c / i));
            t.row([
                Cell::num(lat, 3),
                Cell::num(lon, 3),
                Cell::text(place),
                Cell::num(c, 3),
                Cell::num(i, 3),
                Cell::num(c / i, 2),
                at2,
            ]);
        }
    }
    (t, ratios)
}

/// The placements' verdict per scene: mean, min and max of CSW ÷ IsoSW at the first placement count, the face-centre
/// value (Fig. 18's position) and how many positions favour each method, from the run.
pub(super) fn placement_sentence(cfg: &PaperConfig, r: &Results) -> String {
    let mut parts = Vec::new();
    for scene in SCENES {
        let (_, ratios) = placement_table(cfg, r, scene);
        if ratios.is_empty() {
            continue;
        }
        let v: Vec<f64> = ratios.iter().map(|x| x.1).collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let (min, max) = v.iter().fold((f64::INFINITY, 0.0f64), |a, &x| (a.0.min(x), a.1.max(x)));
        let iso_better = v.iter().filter(|&&x| x > 1.0).count();
        let centre: Vec<f64> =
            ratios.iter().filter(|x| x.0 == "cube-face centre").map(|x| x.1).collect();
        let centre = if centre.is_empty() {
            String::new()
        } else {
            format!(
                "; at the cube-face centres, Fig. 18's position, {:.2}–{:.2}×",
                centre.iter().copied().fold(f64::INFINITY, f64::min),
                centre.iter().copied().fold(0.0, f64::max)
            )
        };
        parts.push(format!(
            "{}: CSW's error at {} coefficients is {mean:.2}× IsoSW's on average over {} positions (min {min:.2}×, max {max:.2}×; IsoSW better at {iso_better}){centre}",
            scene.to_uppercase(),
            placement_counts(cfg).0,
            v.len()
        ));
    }
    if parts.is_empty() {
        return "The placement sequences were not measured in this run.".to_owned();
    }
    format!("{}.", parts.join(". "))
}

/// Whether TEAPOT's brute-force floors are lower at the fine N than at the main N on the fine N's frames, per
/// grid and lighting, from the run.
pub(super) fn fine_floor_sentence(cfg: &PaperConfig, r: &Results) -> String {
    let (mut lower, mut total) = (0, 0);
    for seq in SEQUENCES {
        for method in [Method::IsoSw, Method::Csw] {
            let fine = r.floor("teapot", seq, method, cfg.n_fine, 6 * (cfg.n_fine as usize).pow(2));
            let coarse = coarse_floor_on_frames(cfg, r, "teapot", seq, method, cfg.n_fine);
            if let (Some(f), Some(c)) = (fine, coarse) {
                total += 1;
                if f < c {
                    lower += 1;
                }
            }
        }
    }
    if total == 0 {
        return String::new();
    }
    format!(
        "Its brute-force floor at N = {} is below the N = {} floor on the same frames in {lower} of {total} (grid, lighting) pairs.",
        cfg.n_fine, cfg.n
    )
}

/// The lighting work in a frame (its time less its render: projection of the rotated map and selection) on
/// each grid at the smallest timed count, median over scenes and lightings, at each N: a frame-time comparison
/// of the grids includes it, and this implementation's area sampler costs more on the cube map (its
/// great-circle boundaries need 4 sub-bands per map row; the isocube's equatorial zone is one lookup per texel).
pub(super) fn lighting_work_sentence(cfg: &PaperConfig, r: &Results) -> String {
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (!v.is_empty()).then(|| v[v.len() / 2])
    };
    let mut parts = Vec::new();
    for n in [cfg.n, cfg.n_fine] {
        let work = |method: Method| {
            let timed: Vec<_> =
                r.timings.iter().filter(|t| t.method == method && t.n == n).collect();
            let count = timed.iter().map(|t| t.count).min()?;
            median(
                timed
                    .iter()
                    .filter(|t| t.count == count)
                    .map(|t| t.total_ms - t.render_ms)
                    .collect(),
            )
            .map(|ms| (count, ms))
        };
        let (Some((count, iso)), Some((_, cube))) = (work(Method::IsoSw), work(Method::Csw)) else {
            continue;
        };
        let verdict = if cube > 1.2 * iso {
            format!("CSW's frames carry {:.2} ms more of it than IsoSW's", cube - iso)
        } else if iso > 1.2 * cube {
            format!("IsoSW's frames carry {:.2} ms more of it than CSW's", iso - cube)
        } else {
            "the grids' lighting work is within 1.2× of each other".to_owned()
        };
        parts.push(format!(
            "at N = {n} and {count} coefficients, isocube {iso:.2} ms and cube map {cube:.2} ms: {verdict}"
        ));
    }
    if parts.is_empty() {
        return "No frame was timed on both grids in this run.".to_owned();
    }
    format!(
        "The lighting work in a frame (its time less its render: sampling the rotated map onto the grid, the Haar transform and the selection; median over scenes and lightings): {}. Part of any difference in frame time between the grids is this sampling, not the wavelets: the area sampler integrates the isocube's equatorial zone with one prefix lookup per texel, while the cube map's great-circle boundaries need 4 sub-bands per map row (`cargo bench -p relight --bench lighting`).",
        parts.join("; ")
    )
}

/// The brute-force floor at the main N averaged over only the frames measured at `n` (the fine N measures every
/// `fine_frame_stride`-th frame), so the two resolutions' floors compare on the same frames.
fn coarse_floor_on_frames(
    cfg: &PaperConfig,
    r: &Results,
    scene: &str,
    seq: &str,
    method: Method,
    n: u32,
) -> Option<f64> {
    let key = |n| Key::new(scene, seq, method, n, Choice::All, Metric::Image);
    let frames: Vec<f64> =
        r.per_frame(&key(n), 6 * (n as usize).pow(2)).iter().map(|p| p.0).collect();
    let coarse = r.per_frame(&key(cfg.n), cfg.coefficient_count());
    let v: Vec<f64> = coarse.iter().filter(|p| frames.contains(&p.0)).map(|p| p.1).collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// One row per setting: the convergence check's eq. 16 of the D, 4D and importance-sampled controls against
/// the uniform 16D.
fn convergence_table(cfg: &PaperConfig, r: &Results) -> Table {
    let means = convergence_means(cfg, r);
    // The importance-sampled columns only where the run's controls are importance-sampled.
    let with_importance = means.iter().any(|c| c.importance.is_some());
    let mut header = vec!["setting", "D against 16D", "4D against 16D", "ratio"];
    if with_importance {
        header.extend([
            "importance-sampled against 16D",
            "its directions / D",
            "D's error / its error",
        ]);
    }
    let mut t = Table::new(header);
    let dense = |scene: &str| {
        cfg.capture
            .controls
            .iter()
            .find(|c| match c.scene {
                capture::SceneKind::Teapot { .. } => scene == "teapot",
                capture::SceneKind::Bunny => scene == "bunny",
                capture::SceneKind::Obj { .. } => false,
            })
            .map(|c| c.dense)
    };
    for c in means {
        let (is, cost, gain) = match (c.importance, dense(c.scene)) {
            (Some((v, n)), Some(d)) => {
                (Cell::num(v, 2), Cell::num(n as f64 / d as f64, 2), Cell::num(c.d / v, 2))
            }
            (Some((v, _)), None) => (Cell::num(v, 2), Cell::empty(), Cell::num(c.d / v, 2)),
            _ => (Cell::empty(), Cell::empty(), Cell::empty()),
        };
        let mut row = vec![
            Cell::text(setting_name(c.scene, c.seq)),
            Cell::num(c.d, 2),
            Cell::num(c.d4, 2),
            Cell::num(c.d / c.d4, 2),
        ];
        if with_importance {
            row.extend([is, cost, gain]);
        }
        t.row(row);
    }
    t
}

/// Whether the controls converge (4D closer to 16D than D is) and how the D control's distance to 16D compares
/// with the floors at the main N, from the run.
pub(super) fn convergence_sentence(cfg: &PaperConfig, r: &Results) -> String {
    let means = convergence_means(cfg, r);
    if means.is_empty() {
        return "The convergence check was not run.".to_owned();
    }
    let converge = means.iter().filter(|m| m.d4 < m.d).count();
    let (mut pass, mut floors) = (0, 0);
    for c in &means {
        let run = c.importance.map_or(c.d, |i| i.0);
        for method in [Method::IsoSw, Method::Csw] {
            if let Some(f) = r.floor(c.scene, c.seq, method, cfg.n, cfg.coefficient_count()) {
                floors += 1;
                if f >= 10.0 * run {
                    pass += 1;
                }
            }
        }
    }
    let importance: Vec<&Convergence> = means.iter().filter(|m| m.importance.is_some()).collect();
    let mut text = format!(
        "The 4D control is closer to the 16D one than the D control is in {converge} of {} settings",
        means.len()
    );
    if !importance.is_empty() {
        let better = importance.iter().filter(|m| m.importance.is_some_and(|i| i.0 < m.d)).count();
        text.push_str(&format!(
            "; the run's importance-sampled control is closer to it than the uniform D control is in {better} of {}",
            importance.len()
        ));
    }
    text.push_str(&format!(
        "; {pass} of {floors} floors at N = {} are at least 10× the run's control's distance to 16D.",
        cfg.n
    ));
    text
}

/// One row per setting: its triangulation estimates.
fn triangulation_table(cfg: &PaperConfig, r: &Results) -> Table {
    let mut t = Table::new(["setting", "pair", "control's squared error c² (eq. 16 form)"]);
    for scene in SCENES {
        for seq in SEQUENCES {
            for (pair, v) in control_estimates(cfg, r, scene, seq) {
                t.row([Cell::text(setting_name(scene, seq)), Cell::text(pair), Cell::num(v, 2)]);
            }
        }
    }
    t
}

/// Which brute-force values pass the floor rule (the control's largest estimated error at most a tenth of the
/// value), from the run.
pub(super) fn floor_rule_sentence(cfg: &PaperConfig, r: &Results) -> String {
    let (mut pass, mut fail, mut unchecked) = (Vec::new(), Vec::new(), 0);
    for scene in SCENES {
        for seq in SEQUENCES {
            let control = control_error(cfg, r, scene, seq);
            for (method, grid) in [Method::IsoSw, Method::Csw].map(|m| (m, m.grid_name())) {
                for n in [cfg.n, cfg.n_fine] {
                    let Some(f) = r.floor(scene, seq, method, n, 6 * (n as usize).pow(2)) else {
                        continue;
                    };
                    let name = format!("{} {grid} N = {n}", setting_name(scene, seq));
                    match control {
                        Some(c) if f >= 10.0 * c => pass.push(name),
                        Some(_) => fail.push(name),
                        None => unchecked += 1,
                    }
                }
            }
        }
    }
    let total = pass.len() + fail.len() + unchecked;
    if total == 0 {
        return "No brute-force floor was measured in this run.".to_owned();
    }
    let mut text = format!(
        "By the control-error estimates below (triangulation and convergence; the largest counts), {} of {total} brute-force values are at least 10× the control's estimated error and so are the grid's floor",
        pass.len()
    );
    if !fail.is_empty() {
        text.push_str(&format!(
            "; for {} ({}) the control's own error is more than a tenth of the value, so the control, not the grid, limits what it shows",
            fail.len(),
            fail.join(", ")
        ));
    }
    if unchecked > 0 {
        text.push_str(&format!("; {unchecked} could not be checked (no pair of grids)"));
    }
    text.push('.');
    text
}

/// The brute-force floors (every coefficient) of each setting under `metric`: (setting, isocube, cube map).
fn floors(cfg: &PaperConfig, r: &Results, m: usize, metric: Metric) -> Vec<Floor> {
    let mut out = Vec::new();
    for scene in SCENES {
        for seq in SEQUENCES {
            let f = |method| r.mean(&Key::new(scene, seq, method, cfg.n, Choice::All, metric), m);
            if let (Some(iso), Some(cube)) = (f(Method::IsoSw), f(Method::Csw)) {
                out.push(Floor { scene, seq, name: setting_name(scene, seq), iso, cube });
            }
        }
    }
    out
}

/// A setting's brute-force floors on both grids.
struct Floor {
    scene: &'static str,
    seq: &'static str,
    /// The setting's display name.
    name: String,
    iso: f64,
    cube: f64,
}

impl Floor {
    /// The same setting's floors in `other` (another metric's).
    fn matching<'a>(&self, other: &'a [Floor]) -> Option<&'a Floor> {
        other.iter().find(|o| (o.scene, o.seq) == (self.scene, self.seq))
    }
}

/// How far apart the two grids' area-sampled floors are, and where a floor is close to the error at 100
/// coefficients: every number from the run.
pub(super) fn floor_sentence(cfg: &PaperConfig, r: &Results, m: usize) -> String {
    let f = floors(cfg, r, m, Metric::Image);
    let Some((worst, ratio)) = f
        .iter()
        .map(|x| (&x.name, x.iso.max(x.cube) / x.iso.min(x.cube)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
    else {
        return "Floors: no brute-force floor was measured in this run.".to_owned();
    };
    let near: Vec<&str> = f
        .iter()
        .filter(|x| {
            let at = |method| r.mean(&Key::image(x.scene, x.seq, method, cfg.n, AREA), 100);
            at(Method::IsoSw).is_some_and(|e| x.iso > 0.5 * e)
                || at(Method::Csw).is_some_and(|e| x.cube > 0.5 * e)
        })
        .map(|x| x.name.as_str())
        .collect();
    let spread = if ratio < 1.25 {
        format!("the two grids' floors are within {ratio:.2}× of each other in every setting")
    } else {
        format!("the two grids' floors differ by up to {ratio:.2}× ({worst})")
    };
    let limited = if near.is_empty() {
        "no setting has a floor above half of its error at 100 coefficients, so truncation dominates everywhere"
            .to_owned()
    } else {
        format!(
            "where a floor is above half of the error at 100 coefficients ({}), both methods are limited by how each grid discretises the light",
            near.join(", ")
        )
    };
    format!(
        "Floors (area sampling): {spread}; {limited}. The paper's plots have no floor to compare with."
    )
}

/// Point against area sampling of the floors: which grid's point-sampled floor is higher in which setting, and by
/// how much area sampling lowers each grid's floor.
pub(super) fn point_sampling_sentence(cfg: &PaperConfig, r: &Results, m: usize) -> Option<String> {
    let point = floors(cfg, r, m, Metric::ImagePoint);
    let area = floors(cfg, r, m, Metric::Image);
    if point.is_empty() {
        return None;
    }
    let list: Vec<String> = point
        .iter()
        .filter_map(|p| {
            let a = p.matching(&area)?;
            Some(format!(
                "{}: floors isocube {} / cube map {} (area sampling {} / {})",
                p.name,
                format_sig(p.iso, 3),
                format_sig(p.cube, 3),
                format_sig(a.iso, 3),
                format_sig(a.cube, 3)
            ))
        })
        .collect();
    let higher = |cube: bool| -> Vec<&str> {
        point.iter().filter(|p| (p.cube > p.iso) == cube).map(|p| p.name.as_str()).collect()
    };
    let (cube_higher, iso_higher) = (higher(true), higher(false));
    let order = match (cube_higher.is_empty(), iso_higher.is_empty()) {
        (false, true) => {
            "the cube map's point-sampled floor is the higher one in every setting".to_owned()
        }
        (true, false) => {
            "the isocube's point-sampled floor is the higher one in every setting".to_owned()
        }
        _ => format!(
            "the cube map's point-sampled floor is the higher one in {} and the isocube's in {}",
            cube_higher.join(", "),
            iso_higher.join(", ")
        ),
    };
    // Point ÷ area floor per grid over the settings.
    let gain = |grid: usize| -> Option<(f64, f64)> {
        let ratios: Vec<f64> = point
            .iter()
            .filter_map(|p| {
                let a = p.matching(&area)?;
                Some(if grid == 0 { p.iso / a.iso } else { p.cube / a.cube })
            })
            .collect();
        let lo = ratios.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = ratios.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (!ratios.is_empty()).then_some((lo, hi))
    };
    let effect = |name: &str, g: Option<(f64, f64)>| match g {
        Some((lo, hi)) if lo > 1.0 => format!("lowers the {name}'s floor {lo:.2}–{hi:.2}×"),
        Some((lo, hi)) if hi < 1.0 => {
            format!("raises the {name}'s floor (point ÷ area {lo:.2}–{hi:.2})")
        }
        Some((lo, hi)) => {
            format!("changes the {name}'s floor by a factor {lo:.2}–{hi:.2} either way")
        }
        None => String::new(),
    };
    Some(format!(
        "Point sampling (the paper's): {}. So {}; area sampling {} and {}.",
        list.join("; "),
        order,
        effect("isocube", gain(0)),
        effect("cube map", gain(1))
    ))
}

#[cfg(test)]
mod tests {
    use super::super::samples::Sample;
    use super::*;

    /// Results holding, for every setting, the floors (all coefficients) under both metrics and the error at
    /// 100 coefficients, from the given values (isocube, cube map).
    fn results(
        cfg: &PaperConfig,
        m: usize,
        area: (f64, f64),
        point: (f64, f64),
        at100: f64,
    ) -> Results {
        let mut samples = Vec::new();
        for scene in SCENES {
            for seq in SEQUENCES {
                for (method, a, p) in
                    [(Method::IsoSw, area.0, point.0), (Method::Csw, area.1, point.1)]
                {
                    let key = |choice, metric| Key::new(scene, seq, method, cfg.n, choice, metric);
                    samples.push(Sample {
                        key: key(Choice::All, Metric::Image),
                        count: m,
                        frame: 0,
                        value: a,
                    });
                    samples.push(Sample {
                        key: key(Choice::All, Metric::ImagePoint),
                        count: m,
                        frame: 0,
                        value: p,
                    });
                    samples.push(Sample {
                        key: key(AREA, Metric::Image),
                        count: 100,
                        frame: 0,
                        value: at100,
                    });
                }
            }
        }
        Results { samples, timings: Vec::new() }
    }

    /// Adds, for every setting, a control-error estimate of `metric` (keyed as the run keys it: brute force at
    /// the main N) of each (count, value).
    fn push_control_estimates(
        cfg: &PaperConfig,
        r: &mut Results,
        metric: Metric,
        values: &[(usize, f64)],
    ) {
        for scene in SCENES {
            for seq in SEQUENCES {
                for &(count, value) in values {
                    let key = Key::new(scene, seq, Method::BruteForce, cfg.n, Choice::All, metric);
                    r.samples.push(Sample { key, count, frame: 0, value });
                }
            }
        }
    }

    /// The cells of the markdown rows whose first two cells are `setting` and `method`.
    fn row(table: &Table, setting: &str, method: &str) -> Vec<String> {
        table
            .to_string()
            .lines()
            .map(|l| {
                l.trim()
                    .trim_matches('|')
                    .split('|')
                    .map(|c| c.trim().to_owned())
                    .collect::<Vec<_>>()
            })
            .find(|c| c.len() > 2 && c[0] == setting && c[1] == method)
            .unwrap_or_else(|| panic!("no row {setting} / {method}"))
    }

    /// Each scheme's error read back, the best named, and the paper's scheme counted as winning exactly where its
    /// error is the lowest; then the data flipped.
    #[test]
    fn selection_table_names_the_best_scheme_from_the_data() {
        let cfg = PaperConfig::new(capture::Scale::Smoke, &crate::repo_root());
        let build = |area: f64, magnitude: f64, transport: f64| {
            let mut samples = Vec::new();
            for scene in SCENES {
                for seq in SEQUENCES {
                    for method in [Method::IsoSw, Method::Csw] {
                        for (p, e) in [
                            (Priority::Area, area),
                            (Priority::Magnitude, magnitude),
                            (Priority::Transport, transport),
                        ] {
                            let key = Key::image(scene, seq, method, cfg.n, Choice::Scheme(p));
                            for (count, v) in [(100, e), (200, e / 2.0)] {
                                samples.push(Sample {
                                    key: key.clone(),
                                    count,
                                    frame: 0,
                                    value: v,
                                });
                            }
                        }
                    }
                }
            }
            Results { samples, timings: Vec::new() }
        };
        let (table, wins, total) = selection_table(&cfg, &build(0.01, 0.02, 0.005));
        assert_eq!((wins, total), (0, 8));
        let teapot = row(&table, &setting_name("teapot", "grace"), "IsoSW");
        assert_eq!(
            &teapot[2..9],
            ["0.0100", "0.0200", "0.00500", "0.00500", "0.0100", "0.00250", "transport-weighted"]
        );
        let (table, wins, total) = selection_table(&cfg, &build(0.001, 0.02, 0.005));
        assert_eq!((wins, total), (8, 8));
        assert_eq!(row(&table, &setting_name("bunny", "stpeter"), "CSW")[8], "area-weighted");
    }

    /// Fig. 15's statistics over known per-frame errors: mean, std, min, max and max/min.
    #[test]
    fn fig15_table_holds_the_spread_over_frames() {
        let cfg = PaperConfig::new(capture::Scale::Smoke, &crate::repo_root());
        let mut samples = Vec::new();
        let frames = [1.0, 2.0, 3.0, 6.0];
        for scene in SCENES {
            for seq in SEQUENCES {
                for (method, choice, count) in [
                    (Method::IsoSw, AREA, 100),
                    (Method::Csw, AREA, 100),
                    (Method::Sh, Choice::Degree, 81),
                ] {
                    let key = Key::image(scene, seq, method, cfg.n, choice);
                    for (frame, &v) in frames.iter().enumerate() {
                        let value = if method == Method::Csw { 2.0 * v } else { v };
                        samples.push(Sample { key: key.clone(), count, frame, value });
                    }
                }
            }
        }
        let r = Results { samples, timings: Vec::new() };
        let table = fig15_table(&cfg, &r, 100, 81);
        let iso = row(&table, &setting_name("teapot", "grace"), "IsoSW");
        let csw = row(&table, &setting_name("teapot", "grace"), "CSW");
        assert_eq!(iso[2], "3.00", "{iso:?}");
        assert_eq!(
            (iso[4].as_str(), iso[5].as_str(), iso[6].as_str()),
            ("1.00", "6.00", "6.00"),
            "{iso:?}"
        );
        assert_eq!(csw[2], "6.00", "{csw:?}");
        assert_eq!(csw[6], "6.00", "max/min does not scale: {csw:?}");
        // The standard deviation over the frames (population: √(14/4) = 1.87), two digits.
        assert_eq!(iso[3], "1.9", "{iso:?}");
    }

    #[test]
    fn floor_and_sampling_sentences_follow_the_data() {
        let cfg = PaperConfig::new(capture::Scale::Smoke, &crate::repo_root());
        let m = cfg.coefficient_count();
        // Floors close together and far below the error; the cube map's point floor higher; area lowers both.
        let r = results(&cfg, m, (0.010, 0.011), (0.02, 0.05), 0.1);
        let floor = floor_sentence(&cfg, &r, m);
        assert!(floor.contains("within 1.10×"), "{floor}");
        assert!(floor.contains("truncation dominates everywhere"), "{floor}");
        let point = point_sampling_sentence(&cfg, &r, m).unwrap();
        assert!(
            point.contains("the cube map's point-sampled floor is the higher one in every setting"),
            "{point}"
        );
        assert!(point.contains("lowers the isocube's floor 2.00–2.00×"), "{point}");
        assert!(point.contains("lowers the cube map's floor 4.55–4.55×"), "{point}");
        // Flipped: floors far apart and near the error; the isocube's point floor higher; area raises them.
        let r = results(&cfg, m, (0.08, 0.02), (0.05, 0.01), 0.1);
        let floor = floor_sentence(&cfg, &r, m);
        assert!(floor.contains("differ by up to 4.00×"), "{floor}");
        assert!(floor.contains("both methods are limited"), "{floor}");
        let point = point_sampling_sentence(&cfg, &r, m).unwrap();
        assert!(
            point.contains("the isocube's point-sampled floor is the higher one in every setting"),
            "{point}"
        );
        assert!(point.contains("raises the isocube's floor"), "{point}");
        // No floors measured: said so, and no point-sampling sentence.
        let empty = Results::default();
        assert!(floor_sentence(&cfg, &empty, m).contains("no brute-force floor"));
        assert!(point_sampling_sentence(&cfg, &empty, m).is_none());
    }

    #[test]
    fn the_floor_rule_follows_the_control_estimates() {
        let cfg = PaperConfig::new(capture::Scale::Smoke, &crate::repo_root());
        let m = cfg.coefficient_count();
        let with_control = |c2: f64| {
            let mut r = results(&cfg, m, (0.010, 0.011), (0.02, 0.05), 0.1);
            push_control_estimates(&cfg, &mut r, Metric::ControlByGrids, &[(m, c2)]);
            r
        };
        let settings = SCENES.len() * SEQUENCES.len();
        // A control 20× below every floor: all pass.
        let pass = floor_rule_sentence(&cfg, &with_control(0.0005));
        assert!(pass.contains(&format!(", {0} of {0} brute-force values", 2 * settings)), "{pass}");
        assert!(!pass.contains("limits"), "{pass}");
        // A control at half the floors: none pass, and the sentence says the control limits them.
        let fail = floor_rule_sentence(&cfg, &with_control(0.005));
        assert!(fail.contains(&format!(", 0 of {} brute-force values", 2 * settings)), "{fail}");
        assert!(fail.contains("the control, not the grid, limits"), "{fail}");
        // No estimate: unchecked, and the table is empty.
        let none = floor_rule_sentence(&cfg, &results(&cfg, m, (0.01, 0.01), (0.02, 0.02), 0.1));
        assert!(none.contains("could not be checked"), "{none}");
        assert!(
            triangulation_table(&cfg, &with_control(0.0005))
                .to_string()
                .contains("isocube vs cube map")
        );
    }

    #[test]
    fn placements_are_named_by_the_cube_and_their_sentence_follows_the_data() {
        let (equator, corner) =
            (capture::PLACEMENT_SEQUENCES[0].0, capture::PLACEMENT_SEQUENCES[1].0);
        assert_eq!(placement_of(equator, 0.0).map(|p| p.2), Some("cube-face centre"));
        assert_eq!(placement_of(equator, 2.0).map(|p| p.2), Some("cube edge"));
        assert_eq!(placement_of(equator, 1.0).map(|p| p.2), Some("between"));
        assert_eq!(placement_of(corner, 2.0).map(|p| p.2), Some("cube corner"));
        assert_eq!(placement_of(corner, 0.0).map(|p| p.2), Some("between"));
        assert_eq!(placement_of(equator, 4.0).map(|p| p.1), Some(90.0));
        assert!(placement_of("grace", 0.0).is_none());

        let cfg = PaperConfig::new(capture::Scale::Smoke, &crate::repo_root());
        // CSW's error twice IsoSW's at the face centre (frame 0 at the equator), half of it elsewhere.
        let results = |centre: f64, elsewhere: f64| {
            let mut samples = Vec::new();
            for scene in SCENES {
                for (seq, _) in capture::PLACEMENT_SEQUENCES {
                    for frame in 0..4 {
                        let ratio = if seq == equator && frame == 0 { centre } else { elsewhere };
                        for (method, value) in [(Method::Csw, 0.01 * ratio), (Method::IsoSw, 0.01)]
                        {
                            for count in [placement_counts(&cfg).0, placement_counts(&cfg).1] {
                                let key = Key::image(scene, seq, method, cfg.n, AREA);
                                samples.push(Sample { key, count, frame, value });
                            }
                        }
                    }
                }
            }
            Results { samples, timings: Vec::new() }
        };
        let text = placement_sentence(&cfg, &results(2.0, 0.5));
        assert!(
            text.contains("over 8 positions (min 0.50×, max 2.00×; IsoSW better at 1)"),
            "{text}"
        );
        assert!(
            text.contains("at the cube-face centres, Fig. 18's position, 2.00–2.00×"),
            "{text}"
        );
        let flipped = placement_sentence(&cfg, &results(0.5, 3.0));
        assert!(flipped.contains("IsoSW better at 7"), "{flipped}");
        assert!(flipped.contains("Fig. 18's position, 0.50–0.50×"), "{flipped}");
        assert!(placement_sentence(&cfg, &Results::default()).contains("not measured"));
    }

    #[test]
    fn the_lighting_work_sentence_follows_the_timings() {
        use super::super::samples::Timing;
        let cfg = PaperConfig::new(capture::Scale::Smoke, &crate::repo_root());
        let timings = |iso: f64, cube: f64| {
            let mut t = Vec::new();
            for (method, grid, work) in [
                (Method::IsoSw, relight::GridKind::Isocube, iso),
                (Method::Csw, relight::GridKind::Cubemap, cube),
            ] {
                for count in [10, 100] {
                    t.push(Timing {
                        scene: "teapot".into(),
                        lighting: "grace".into(),
                        method,
                        grid,
                        n: cfg.n,
                        count,
                        frames: 3,
                        total_ms: 5.0 + work + count as f64 * 0.01,
                        render_ms: 5.0 + count as f64 * 0.01,
                    });
                }
            }
            Results { samples: Vec::new(), timings: t }
        };
        let csw = lighting_work_sentence(&cfg, &timings(0.5, 1.5));
        assert!(csw.contains("isocube 0.50 ms and cube map 1.50 ms"), "{csw}");
        assert!(csw.contains("CSW's frames carry 1.00 ms more"), "{csw}");
        let iso = lighting_work_sentence(&cfg, &timings(2.0, 1.0));
        assert!(iso.contains("IsoSW's frames carry 1.00 ms more"), "{iso}");
        let even = lighting_work_sentence(&cfg, &timings(1.0, 1.1));
        assert!(even.contains("within 1.2×"), "{even}");
        assert!(lighting_work_sentence(&cfg, &Results::default()).contains("No frame was timed"));
    }

    #[test]
    fn the_convergence_sentence_follows_the_data() {
        let cfg = PaperConfig::new(capture::Scale::Smoke, &crate::repo_root());
        let m = cfg.coefficient_count();
        let with = |d: f64, d4: f64| {
            let mut r = results(&cfg, m, (0.010, 0.011), (0.02, 0.05), 0.1);
            push_control_estimates(&cfg, &mut r, Metric::ControlConvergence, &[(1, d), (4, d4)]);
            r
        };
        let settings = SCENES.len() * SEQUENCES.len();
        let good = convergence_sentence(&cfg, &with(0.0005, 0.0001));
        assert!(good.contains(&format!("in {settings} of {settings} settings")), "{good}");
        assert!(good.contains(&format!("{0} of {0} floors", 2 * settings)), "{good}");
        let bad = convergence_sentence(&cfg, &with(0.002, 0.003));
        assert!(bad.contains(&format!("in 0 of {settings} settings")), "{bad}");
        assert!(bad.contains(&format!("0 of {} floors", 2 * settings)), "{bad}");
        // The D estimate joins the floor rule's estimates.
        assert!(
            floor_rule_sentence(&cfg, &with(0.002, 0.003))
                .contains("the control, not the grid, limits")
        );
        assert!(convergence_sentence(&cfg, &Results::default()).contains("not run"));
        let table = convergence_table(&cfg, &with(0.0005, 0.0001)).to_string();
        assert!(table.contains(&format_sig(0.0005 / 0.0001, 2)), "{table}");
    }

    #[test]
    fn the_fine_floor_sentence_compares_the_same_frames() {
        let cfg = PaperConfig::new(capture::Scale::Smoke, &crate::repo_root());
        let with = |fine: f64| {
            let mut samples = Vec::new();
            for seq in SEQUENCES {
                for method in [Method::IsoSw, Method::Csw] {
                    for (n, frame, value) in
                        [(cfg.n, 0, 0.01), (cfg.n, 1, 1.0), (cfg.n_fine, 0, fine)]
                    {
                        let key = Key::new("teapot", seq, method, n, Choice::All, Metric::Image);
                        samples.push(Sample { key, count: 6 * (n as usize).pow(2), frame, value });
                    }
                }
            }
            Results { samples, timings: Vec::new() }
        };
        let pairs = 2 * SEQUENCES.len();
        // Below the main N's frame-0 floor (0.01), though above its mean over all frames it would be below too.
        assert!(
            fine_floor_sentence(&cfg, &with(0.005)).contains(&format!("in {pairs} of {pairs}"))
        );
        // Above frame 0's floor: not lower, although below the mean over every frame (0.505).
        assert!(fine_floor_sentence(&cfg, &with(0.02)).contains(&format!("in 0 of {pairs}")));
        assert!(fine_floor_sentence(&cfg, &Results::default()).is_empty());
    }
}
