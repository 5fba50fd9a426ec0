//! The placement experiment's table and sentence: where each disc sequence's frames fall on the cube.

use report::{Cell, Table};

use super::super::config::{PaperConfig, SCENES};
use super::super::method::Method;
use super::super::samples::{AREA, Key, Results};

/// Where the disc of placement sequence `seq` is in frame `t` (turned by t · 22.5° about +z from longitude 0):
/// (latitude°, longitude°, its place on the cube: face centre, edge, corner or between).
pub(super) fn placement_of(seq: &str, t: f64) -> Option<(f64, f64, &'static str)> {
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
pub(super) fn placement_counts(cfg: &PaperConfig) -> (usize, usize) {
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
pub(super) fn placement_table(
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
