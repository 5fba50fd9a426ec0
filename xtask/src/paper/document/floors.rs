//! The brute-force floors and the controls behind them: the convergence check, the triangulation estimates, the
//! floor rule and the sentences that compare floors across grids, resolutions and sampling.

use report::{Cell, Table, format_sig};

use super::super::config::{PaperConfig, SCENES, SEQUENCES, setting_name};
use super::super::method::Method;
use super::super::samples::{AREA, Choice, Key, Metric, Results};
use super::super::tables::{Convergence, control_error, control_estimates, convergence_means};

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

/// The brute-force floor at the main N averaged over only the frames measured at `n` (the fine N measures every
/// `fine_frame_stride`-th frame), so the two resolutions' floors compare on the same frames.
pub(super) fn coarse_floor_on_frames(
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
pub(super) fn convergence_table(cfg: &PaperConfig, r: &Results) -> Table {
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
        cfg.capture.controls.iter().find(|c| c.scene.name() == scene).map(|c| c.dense)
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
pub(super) fn triangulation_table(cfg: &PaperConfig, r: &Results) -> Table {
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
pub(super) fn floors(cfg: &PaperConfig, r: &Results, m: usize, metric: Metric) -> Vec<Floor> {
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
pub(super) struct Floor {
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
