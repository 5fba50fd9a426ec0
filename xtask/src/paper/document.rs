//! `report.md`: the headline, one section per figure with its table, the selection schemes, run times, the image
//! figures, where this run agrees and disagrees with the paper, and the parameters.

use std::fmt::Write as _;

use capture::Datasets;
use relight::Priority;
use report::{Cell, Report, Section, Table, format_sig};

use super::config::{PAPER_TABLE, PaperConfig, SCENES, SEQUENCES, setting_name};
use super::figures::FigureResult;
use super::method::{Method, scheme_label};
use super::outcome::PaperOutcome;
use super::params::{command, cpu_model, load_text, resources_text, utc_now};
use super::samples::{AREA, Choice, Key, Metric, Results};
use super::tables::control_error;
use super::tables::{headline_table, headline_table_for, spread_cells};

mod floors;
mod placement;

use floors::{
    coarse_floor_on_frames, convergence_sentence, convergence_table, fine_floor_sentence,
    floor_rule_sentence, floor_sentence, point_sampling_sentence, triangulation_table,
};
use placement::{placement_sentence, placement_table};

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
        "Written by `{}` on {} at git revision `{}`, on {} with {threads} threads; the whole run took {:.1} s wall ({}). Every number below was computed in this run; the columns labelled \"paper\" are the seed paper's (Wan et al. 2011, Section IV) for comparison.",
        command(cfg), utc_now(), o.git_revision, cpu_model(), o.seconds, resources_text(o)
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
                "Median wall time per frame of the `Relighter` (projection of the rotated environment, selection, render) over {} frames spread over each lighting sequence (each timed after an untimed run of the same frame, rendered from memory: from a copy of the set holding the lightmaps the timed frames read, block for block, selected by the full set's selector), and of brute force (grid sampling + eq. 3 over every light, `relight::brute_force_into`) over {} frame(s); the error of each point is Fig. 14's mean for that setting and count, and its time was measured under the same lighting (the projection, the selection and which lightmaps a frame reads depend on it). Machine: {}, {threads} threads, {}, {}; other jobs may share the cores, so only ratios within this run are meaningful. TEAPOT is also shown at N = {} (hollow markers). {}",
                cfg.timing_frames, cfg.brute_timing_frames, cpu_model(), utc_now(), load_text(), cfg.n_fine,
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
            Cell::text(&l.label),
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
                iai_io::Codec::Frame(f) => {
                    format!("colour-frame fixed-point storage (γ = {})", f.gamma)
                }
            };
            format!("{weighting}, {threshold}, {codec}, blocks of {} pixels", o.block_pixels)
        })
        .collect();
    texts.sort();
    texts.dedup();
    if texts.is_empty() { "no lightmap sets".to_owned() } else { texts.join("; ") }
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

#[cfg(test)]
mod tests;
