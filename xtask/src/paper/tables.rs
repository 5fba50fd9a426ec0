//! The headline tables: the coefficients IsoSW needs for CSW's image error at 100 and 200 coefficients, beside the
//! paper's numbers and both grids' floors (printed by `cargo xtask paper` and heading `report.md`).

use report::{Cell, Spread, Table};

use super::config::{PAPER_TABLE, PaperConfig, SCENES, SEQUENCES, setting_name};
use super::method::Method;
use super::samples::{AREA, Choice, Key, Metric, Results, count_for_error};

/// A count from [`count_for_error`] on a curve measured from `min` to `max` coefficients.
pub(crate) fn fmt_count(v: Result<f64, bool>, min: usize, max: usize) -> String {
    match v {
        Ok(c) => format!("{c:.0}"),
        Err(true) => format!("< {min}"),
        Err(false) => format!("> {max}"),
    }
}

/// The headline table: CSW's error at 100 and 200 coefficients and the IsoSW count for the same error.
pub(crate) fn headline_table(cfg: &PaperConfig, r: &Results) -> Table {
    headline_table_for(cfg, r, Metric::Image)
}

/// [`headline_table`] for the image errors of `metric` ([`Metric::Image`] or [`Metric::ImagePoint`]), with the
/// brute-force floors of both grids.
pub(crate) fn headline_table_for(cfg: &PaperConfig, r: &Results, metric: Metric) -> Table {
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
        let csw = Key::new(scene, seq, Method::Csw, cfg.n, AREA, metric);
        let iso_key = Key::new(scene, seq, Method::IsoSw, cfg.n, AREA, metric);
        let iso = r.curve(&iso_key);
        let (min, max) =
            (iso.first().map_or(0, |p| p.0 as usize), iso.last().map_or(0, |p| p.0 as usize));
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
                    row.push(Cell::numeric(fmt_count(count_for_error(&iso, e), min, max)));
                }
                None => row.extend([Cell::empty(), Cell::empty(), Cell::empty()]),
            }
            row.push(Cell::int(paper as i64));
        }
        // A floor below 10× the control's estimated error is the control's, not the grid's: marked.
        let control = control_error(cfg, r, scene, seq);
        for method in [Method::Csw, Method::IsoSw] {
            let key = Key::new(scene, seq, method, cfg.n, Choice::All, metric);
            row.push(r.mean(&key, m).map_or(Cell::empty(), |v| match control {
                Some(c) if v < 10.0 * c => {
                    Cell::numeric(format!("{} (control-limited)", report::format_sig(v, 3)))
                }
                _ => Cell::num(v, 3),
            }));
        }
        table.row(row);
    }
    table
}

/// The estimates of a setting's control error: the convergence check's D against 16D, and the triangulation
/// pairs' c² (which estimate, mean over the frames).
pub(crate) fn control_estimates(
    cfg: &PaperConfig,
    r: &Results,
    scene: &str,
    seq: &str,
) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    // The run's control: importance-sampled where the check rendered one, else the uniform D lattice.
    let importance = Key::new(
        scene,
        seq,
        Method::BruteForce,
        cfg.n,
        Choice::All,
        Metric::ControlConvergenceImportance,
    );
    let convergence =
        Key::new(scene, seq, Method::BruteForce, cfg.n, Choice::All, Metric::ControlConvergence);
    if let Some(directions) = r.of(&importance).next().map(|s| s.count) {
        if let Some(v) = r.mean(&importance, directions) {
            out.push((
                format!(
                    "importance-sampled ({directions} directions) against uniform 16D at the convergence check's size"
                ),
                v,
            ));
        }
    } else if let Some(v) = r.mean(&convergence, 1) {
        out.push(("D against 16D at the convergence check's size".to_owned(), v));
    }
    for n in [cfg.n, cfg.n_fine] {
        let m = 6 * (n as usize).pow(2);
        let grids =
            Key::new(scene, seq, Method::BruteForce, n, Choice::All, Metric::ControlByGrids);
        if let Some(v) = r.mean(&grids, m) {
            out.push((format!("isocube vs cube map at N = {n}"), v));
        }
        for (method, grid) in [Method::IsoSw, Method::Csw].map(|m| (m, m.grid_name())) {
            let res = Key::new(scene, seq, method, n, Choice::All, Metric::ControlByResolution);
            if let Some(v) = r.mean(&res, m) {
                out.push((format!("{grid} at N = {n} vs {}", 2 * n), v));
            }
        }
    }
    out
}

/// One setting's convergence check: eq. 16 against the uniform 16D control.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Convergence {
    pub(crate) scene: &'static str,
    pub(crate) seq: &'static str,
    /// The uniform D control's.
    pub(crate) d: f64,
    /// The uniform 4D control's.
    pub(crate) d4: f64,
    /// The run's importance-sampled control's, with its number of directions (if the run has one).
    pub(crate) importance: Option<(f64, usize)>,
}

/// The convergence check's means per setting, for the settings it measured.
pub(crate) fn convergence_means(cfg: &PaperConfig, r: &Results) -> Vec<Convergence> {
    let mut out = Vec::new();
    for scene in SCENES {
        for seq in SEQUENCES {
            let key = |metric| Key::new(scene, seq, Method::BruteForce, cfg.n, Choice::All, metric);
            let uniform = key(Metric::ControlConvergence);
            let is = key(Metric::ControlConvergenceImportance);
            let importance =
                r.of(&is).next().map(|s| s.count).and_then(|n| r.mean(&is, n).map(|v| (v, n)));
            if let (Some(d), Some(d4)) = (r.mean(&uniform, 1), r.mean(&uniform, 4)) {
                out.push(Convergence { scene, seq, d, d4, importance });
            }
        }
    }
    out
}

/// The largest estimate of a setting's control error (the conservative one), if any.
pub(crate) fn control_error(cfg: &PaperConfig, r: &Results, scene: &str, seq: &str) -> Option<f64> {
    control_estimates(cfg, r, scene, seq).into_iter().map(|e| e.1).reduce(f64::max)
}

pub(crate) fn spread_cells(s: Option<Spread>) -> Vec<Cell> {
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

#[cfg(test)]
mod tests {
    use super::super::samples::Sample;
    use super::*;

    /// The cells of the markdown row whose first cell is `name`.
    fn row(table: &Table, name: &str) -> Vec<String> {
        let text = table.to_string();
        let line =
            text.lines().find(|l| l.trim_start_matches('|').trim().starts_with(name)).unwrap();
        line.trim().trim_matches('|').split('|').map(|c| c.trim().to_owned()).collect()
    }

    /// On synthetic results with known answers: CSW's error at 100 and 200, IsoSW's own, the IsoSW count for
    /// CSW's error (IsoSW's curve a power law e = 1/c, so the answer is 1/e), the paper's numbers and the floors;
    /// a CSW error below IsoSW's whole curve gives "> max", one above it "< min".
    #[test]
    fn headline_table_reads_the_results() {
        let cfg = PaperConfig::new(capture::Scale::Smoke, &crate::repo_root());
        let m = 6144; // counts 100 and 200 must be below M for their columns to be filled
        let cfg = PaperConfig { n: 32, ..cfg };
        assert_eq!(cfg.coefficient_count(), m);
        let mut samples = Vec::new();
        let mut push = |key: Key, count: usize, value: f64| {
            samples.push(Sample { key, count, frame: 0, value })
        };
        let counts = [25usize, 50, 100, 200, 400, 1000];
        for (scene, seq, _, _) in PAPER_TABLE {
            let key = |method, choice| Key::new(scene, seq, method, 32, choice, Metric::Image);
            for &c in &counts {
                push(key(Method::IsoSw, AREA), c, 1.0 / c as f64);
            }
            // CSW: at 100 the error IsoSW reaches with 250 coefficients; at 200 one below IsoSW's curve, except
            // for BUNNY / GRACE, where it is above IsoSW's first point.
            push(key(Method::Csw, AREA), 100, 1.0 / 250.0);
            let at200 = if (scene, seq) == ("bunny", "grace") { 0.5 } else { 1e-4 };
            push(key(Method::Csw, AREA), 200, at200);
            push(key(Method::Csw, Choice::All), m, 2e-3);
            push(key(Method::IsoSw, Choice::All), m, 1e-3);
        }
        let r = Results { samples, timings: Vec::new() };
        let table = headline_table(&cfg, &r);
        let teapot = row(&table, &setting_name("teapot", "grace"));
        assert_eq!(teapot[1], "0.00400", "{teapot:?}");
        assert_eq!(teapot[2], "0.0100", "{teapot:?}");
        assert_eq!(teapot[3], "250", "{teapot:?}");
        assert_eq!(teapot[4], "70", "{teapot:?}");
        assert_eq!(teapot[7], "> 1000", "{teapot:?}");
        assert_eq!(teapot[8], "150", "{teapot:?}");
        assert_eq!((teapot[9].as_str(), teapot[10].as_str()), ("0.00200", "0.00100"), "{teapot:?}");
        let bunny = row(&table, &setting_name("bunny", "grace"));
        assert_eq!(bunny[7], "< 25", "{bunny:?}");
    }

    /// A floor below 10× its setting's largest control-error estimate is marked in the headline table.
    #[test]
    fn control_limited_floors_are_marked() {
        use super::super::samples::Sample;
        let cfg = PaperConfig::new(capture::Scale::Smoke, &crate::repo_root());
        let m = cfg.coefficient_count();
        let with = |c2: f64| {
            let mut samples = Vec::new();
            for (scene, seq, _, _) in PAPER_TABLE {
                for method in [Method::Csw, Method::IsoSw] {
                    let key = Key::new(scene, seq, method, cfg.n, Choice::All, Metric::Image);
                    samples.push(Sample { key, count: m, frame: 0, value: 0.01 });
                }
                let key = Key::new(
                    scene,
                    seq,
                    Method::BruteForce,
                    cfg.n,
                    Choice::All,
                    Metric::ControlByGrids,
                );
                samples.push(Sample { key, count: m, frame: 0, value: c2 });
            }
            Results { samples, timings: Vec::new() }
        };
        assert!(!headline_table(&cfg, &with(0.0005)).to_string().contains("control-limited"));
        assert!(
            headline_table(&cfg, &with(0.005)).to_string().contains("0.0100 (control-limited)")
        );
    }
}
