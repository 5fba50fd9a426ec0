//! Tests of the report's computed tables and sentences: each flips its data and checks the text follows.

use super::super::samples::Sample;
use super::placement::{placement_counts, placement_of};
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
            for (method, a, p) in [(Method::IsoSw, area.0, point.0), (Method::Csw, area.1, point.1)]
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
            l.trim().trim_matches('|').split('|').map(|c| c.trim().to_owned()).collect::<Vec<_>>()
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
                            samples.push(Sample { key: key.clone(), count, frame: 0, value: v });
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
    let (equator, corner) = (capture::PLACEMENT_SEQUENCES[0].0, capture::PLACEMENT_SEQUENCES[1].0);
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
                    for (method, value) in [(Method::Csw, 0.01 * ratio), (Method::IsoSw, 0.01)] {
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
    assert!(text.contains("over 8 positions (min 0.50×, max 2.00×; IsoSW better at 1)"), "{text}");
    assert!(text.contains("at the cube-face centres, Fig. 18's position, 2.00–2.00×"), "{text}");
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
                for (n, frame, value) in [(cfg.n, 0, 0.01), (cfg.n, 1, 1.0), (cfg.n_fine, 0, fine)]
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
    assert!(fine_floor_sentence(&cfg, &with(0.005)).contains(&format!("in {pairs} of {pairs}")));
    // Above frame 0's floor: not lower, although below the mean over every frame (0.505).
    assert!(fine_floor_sentence(&cfg, &with(0.02)).contains(&format!("in 0 of {pairs}")));
    assert!(fine_floor_sentence(&cfg, &Results::default()).is_empty());
}
