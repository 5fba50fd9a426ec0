//! The measurements of a run as flat records (one per setting, method, selection, count and frame), the
//! queries the plots and tables make of them, and `results.csv`.

use std::fmt::Write as _;

use relight::{GridKind, Priority};
use report::Spread;

use super::method::{Method, scheme_label};

/// What a [`Sample`] measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Metric {
    /// Eq. 15 on the grid's own samples (Fig. 13, the paper's measure).
    LightingGrid,
    /// Eq. 15 on the common dense direction set (Fig. 13, the fair comparison).
    LightingDense,
    /// Eq. 16 against the dense control (Figs. 14, 15; brute force = the discretisation floor).
    Image,
    /// Eq. 16 with the environment sampled at texel centres (the paper's `Sampling::Point`).
    ImagePoint,
    /// The control's own squared error (eq. 16 form) estimated by triangulation from the brute-force images of
    /// the isocube and the cube map at the same N (key: [`Method::BruteForce`], that N, [`Choice::All`]).
    ControlByGrids,
    /// The same from one grid's brute-force images at N and 2N (key: that grid's method and N, [`Choice::All`]).
    ControlByResolution,
    /// The control-convergence check: eq. 16 of a small-image control at k·D directions against one at 16·D,
    /// k the sample's count (1 or 4; key: [`Method::BruteForce`], the main N, [`Choice::All`]).
    ControlConvergence,
    /// The same for the run's importance-sampled control (issue 19: its base partition standing in for D
    /// directions, refined as the run's is) against the uniform 16·D; the sample's count is its number of
    /// directions (key as [`Metric::ControlConvergence`]).
    ControlConvergenceImportance,
    /// Eq. 16 with the frame's bright texels relit as interpolated directional lights (`bright`): at count M
    /// (choice all) the rest by brute force, at the main count (area-weighted) the rest's top terms.
    ImageBright,
    /// Eq. 16 of plain area-weighted wavelets at the main count plus four terms per bright texel (as many images
    /// as [`Metric::ImageBright`] reads; keyed by the main count).
    ImageBrightPlain,
    /// The number of bright texels of a frame (count 0, choice all).
    BrightTexels,
    /// The bytes a method's frames need stored at a count, by the `.lmap` codec (lighting `""`, frame 0): the
    /// whole set for the wavelets (any lightmap may be selected), the first (l + 1)² lightmaps for SH, the first
    /// K' lightmaps and light vectors for PCA ([`crate::paper::pareto`]).
    StoredBytes,
}

impl Metric {
    /// Every metric (what `results.csv` can hold).
    pub(crate) const ALL: [Metric; 12] = [
        Metric::LightingGrid,
        Metric::LightingDense,
        Metric::Image,
        Metric::ImagePoint,
        Metric::ControlByGrids,
        Metric::ControlByResolution,
        Metric::ControlConvergence,
        Metric::ControlConvergenceImportance,
        Metric::ImageBright,
        Metric::ImageBrightPlain,
        Metric::BrightTexels,
        Metric::StoredBytes,
    ];

    /// The CSV name.
    pub(crate) fn label(self) -> &'static str {
        match self {
            Metric::LightingGrid => "eq15_grid",
            Metric::LightingDense => "eq15_dense",
            Metric::Image => "eq16_image",
            Metric::ImagePoint => "eq16_image_point_sampling",
            Metric::ControlByGrids => "control_error_grids",
            Metric::ControlByResolution => "control_error_resolutions",
            Metric::ControlConvergence => "control_convergence",
            Metric::ControlConvergenceImportance => "control_convergence_importance",
            Metric::ImageBright => "eq16_image_bright_interpolated",
            Metric::ImageBrightPlain => "eq16_image_plain_matched_reads",
            Metric::BrightTexels => "bright_texels",
            Metric::StoredBytes => "stored_bytes",
        }
    }
}

/// How a method chose its coefficients.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Choice {
    /// A wavelet selection scheme.
    Scheme(Priority),
    /// SH: every coefficient of degree < l (the counts are (l + 1)²).
    Degree,
    /// PCA: the first K' components (the exact rank-K' truncation; no lighting-dependent selection).
    Rank,
    /// Every coefficient (brute force, eq. 3).
    All,
}

impl Choice {
    /// The CSV name.
    pub(crate) fn label(self) -> &'static str {
        match self {
            Choice::Scheme(p) => scheme_label(p),
            Choice::Degree => "by degree",
            Choice::Rank => "by rank",
            Choice::All => "all",
        }
    }
}

/// What a measurement belongs to.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(crate) struct Key {
    /// The scene (`""` for lighting-only measurements).
    pub(crate) scene: String,
    /// The lighting.
    pub(crate) lighting: String,
    /// The method (brute-force samples carry their grid's method, IsoSW or CSW, with [`Choice::All`]).
    pub(crate) method: Method,
    /// The grid's N (the quadrature grid's for SH).
    pub(crate) n: u32,
    /// The selection.
    pub(crate) choice: Choice,
    /// The measure.
    pub(crate) metric: Metric,
}

/// The paper's own selection scheme, area-weighted |μ_k|·A_k.
pub(crate) const AREA: Choice = Choice::Scheme(Priority::Area);

impl Key {
    /// The key of one measured setting, method, grid N, choice and metric.
    pub(crate) fn new(
        scene: &str,
        lighting: &str,
        method: Method,
        n: u32,
        choice: Choice,
        metric: Metric,
    ) -> Key {
        Key { scene: scene.to_owned(), lighting: lighting.to_owned(), method, n, choice, metric }
    }

    /// The image error (eq. 16) of a setting, method, N and choice.
    pub(crate) fn image(
        scene: &str,
        lighting: &str,
        method: Method,
        n: u32,
        choice: Choice,
    ) -> Key {
        Key::new(scene, lighting, method, n, choice, Metric::Image)
    }
}

/// One measurement.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Sample {
    /// What it belongs to.
    pub(crate) key: Key,
    /// Coefficients used.
    pub(crate) count: usize,
    /// The frame of the sequence.
    pub(crate) frame: usize,
    /// The error.
    pub(crate) value: f64,
}

/// One timed configuration of the run-time experiment.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Timing {
    /// The scene.
    pub(crate) scene: String,
    /// The lighting.
    pub(crate) lighting: String,
    /// The method (brute force as [`Method::BruteForce`] with `grid` naming the grid).
    pub(crate) method: Method,
    /// The grid of the lightmaps (or of brute force's lights).
    pub(crate) grid: GridKind,
    /// The grid's N.
    pub(crate) n: u32,
    /// Coefficients (M for brute force).
    pub(crate) count: usize,
    /// Frames timed.
    pub(crate) frames: usize,
    /// Median milliseconds per frame, everything (projection, selection, render; sampling and eq. 3 for brute
    /// force).
    pub(crate) total_ms: f64,
    /// Median milliseconds of the render alone (eq. 14; eq. 3 for brute force).
    pub(crate) render_ms: f64,
}

/// Every measurement of a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Results {
    /// Error samples.
    pub(crate) samples: Vec<Sample>,
    /// Run-time measurements.
    pub(crate) timings: Vec<Timing>,
}

impl Results {
    /// The samples of `key`.
    pub(crate) fn of<'a>(&'a self, key: &'a Key) -> impl Iterator<Item = &'a Sample> + 'a {
        self.samples.iter().filter(move |s| &s.key == key)
    }

    /// The mean over frames at each count, ascending by count.
    pub(crate) fn curve(&self, key: &Key) -> Vec<(f64, f64)> {
        let mut counts: Vec<usize> = self.of(key).map(|s| s.count).collect();
        counts.sort_unstable();
        counts.dedup();
        counts.into_iter().filter_map(|c| self.mean(key, c).map(|m| (c as f64, m))).collect()
    }

    /// The mean over frames at `count`.
    pub(crate) fn mean(&self, key: &Key, count: usize) -> Option<f64> {
        self.spread(key, count).map(|s| s.mean)
    }

    /// The spread over frames at `count`.
    pub(crate) fn spread(&self, key: &Key, count: usize) -> Option<Spread> {
        let v: Vec<f64> = self.of(key).filter(|s| s.count == count).map(|s| s.value).collect();
        Spread::of(&v)
    }

    /// The frames measured for `scene` under the first placement sequence (0 if none).
    pub(crate) fn placement_frames(&self, scene: &str) -> usize {
        let seq = capture::PLACEMENT_SEQUENCES[0].0;
        let mut frames: Vec<usize> = self
            .samples
            .iter()
            .filter(|s| s.key.scene == scene && s.key.lighting == seq)
            .map(|s| s.frame)
            .collect();
        frames.sort_unstable();
        frames.dedup();
        frames.len()
    }

    /// (frame, value) at `count`, ascending by frame.
    pub(crate) fn per_frame(&self, key: &Key, count: usize) -> Vec<(f64, f64)> {
        let mut v: Vec<(f64, f64)> =
            self.of(key).filter(|s| s.count == count).map(|s| (s.frame as f64, s.value)).collect();
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        v
    }

    /// The brute-force floor (mean eq. 16 with every coefficient, M of them) of a setting and grid, if measured.
    pub(crate) fn floor(
        &self,
        scene: &str,
        lighting: &str,
        method: Method,
        n: u32,
        m: usize,
    ) -> Option<f64> {
        self.mean(&Key::image(scene, lighting, method, n, Choice::All), m)
    }

    /// `results.csv`: one row per sample (per frame), then one per aggregate (mean, std, min, max over the
    /// frames of each key and count, `frame` = `mean` etc.), then the timings.
    pub(crate) fn to_csv(&self) -> String {
        let mut out = String::from(
            "kind,scene,lighting,method,n,selection,metric,coefficients,frame,value\n",
        );
        let row = |out: &mut String, kind: &str, k: &Key, count: usize, frame: &str, v: f64| {
            let _ = writeln!(
                out,
                "{kind},{},{},{},{},{},{},{count},{frame},{v:e}",
                k.scene,
                k.lighting,
                k.method.label(),
                k.n,
                k.choice.label(),
                k.metric.label()
            );
        };
        for s in &self.samples {
            row(&mut out, "frame", &s.key, s.count, &s.frame.to_string(), s.value);
        }
        let mut keys: Vec<(&Key, usize)> = Vec::new();
        for s in &self.samples {
            if !keys.iter().any(|(k, c)| *k == &s.key && *c == s.count) {
                keys.push((&s.key, s.count));
            }
        }
        for (k, c) in keys {
            if let Some(sp) = self.spread(k, c) {
                row(&mut out, "aggregate", k, c, "mean", sp.mean);
                row(&mut out, "aggregate", k, c, "std", sp.std);
                row(&mut out, "aggregate", k, c, "min", sp.min);
                row(&mut out, "aggregate", k, c, "max", sp.max);
                row(&mut out, "aggregate", k, c, "frames", sp.count as f64);
            }
        }
        for t in &self.timings {
            for (what, ms) in [("total_ms", t.total_ms), ("render_ms", t.render_ms)] {
                let _ = writeln!(
                    out,
                    "timing,{},{},{},{},{},{what},{},median_of_{},{ms:e}",
                    t.scene,
                    t.lighting,
                    t.method.label(),
                    t.n,
                    t.grid,
                    t.count,
                    t.frames,
                );
            }
        }
        out
    }
}

impl Results {
    /// The error samples and timings of a `results.csv` written by [`Results::to_csv`] (its `frame` and
    /// `timing` rows; aggregates are derived from the samples), so that committed results can be re-tabulated
    /// and checked.
    ///
    /// # Errors
    /// A row that is not `kind,scene,lighting,method,n,selection,metric,coefficients,frame,value` with known
    /// labels, or a `timing` row that is not as [`Results::to_csv`] writes it.
    pub(crate) fn from_csv(text: &str) -> anyhow::Result<Results> {
        let methods = Method::ALL;
        let choices = [
            Choice::Scheme(Priority::Area),
            Choice::Scheme(Priority::Magnitude),
            Choice::Scheme(Priority::Transport),
            Choice::Degree,
            Choice::Rank,
            Choice::All,
        ];
        let metrics = Metric::ALL;
        let (mut samples, mut timings) = (Vec::new(), Vec::new());
        for (i, line) in text.lines().enumerate().skip(1) {
            let f: Vec<&str> = line.split(',').collect();
            let bad = || anyhow::anyhow!("results.csv line {}: {line:?}", i + 1);
            if f.len() != 10 {
                return Err(bad());
            }
            if f[0] == "timing" {
                let ms: f64 = f[9].parse().map_err(|_| bad())?;
                let timing = Timing {
                    scene: f[1].to_owned(),
                    lighting: f[2].to_owned(),
                    method: *methods.iter().find(|m| m.label() == f[3]).ok_or_else(bad)?,
                    grid: f[5].parse().map_err(|_| bad())?,
                    n: f[4].parse().map_err(|_| bad())?,
                    count: f[7].parse().map_err(|_| bad())?,
                    frames: f[8]
                        .strip_prefix("median_of_")
                        .and_then(|v| v.parse().ok())
                        .ok_or_else(bad)?,
                    total_ms: ms,
                    render_ms: ms,
                };
                // Each timing is two rows, its total and then its render time.
                match f[6] {
                    "total_ms" => timings.push(timing),
                    "render_ms" => match timings.last_mut() {
                        Some(t)
                            if (&t.scene, &t.lighting, t.method, t.grid, t.n, t.count)
                                == (
                                    &timing.scene,
                                    &timing.lighting,
                                    timing.method,
                                    timing.grid,
                                    timing.n,
                                    timing.count,
                                ) =>
                        {
                            t.render_ms = ms;
                        }
                        _ => return Err(bad()),
                    },
                    _ => return Err(bad()),
                }
                continue;
            }
            if f[0] != "frame" {
                continue;
            }
            let key = Key {
                scene: f[1].to_owned(),
                lighting: f[2].to_owned(),
                method: *methods.iter().find(|m| m.label() == f[3]).ok_or_else(bad)?,
                n: f[4].parse().map_err(|_| bad())?,
                choice: *choices.iter().find(|c| c.label() == f[5]).ok_or_else(bad)?,
                metric: *metrics.iter().find(|m| m.label() == f[6]).ok_or_else(bad)?,
            };
            samples.push(Sample {
                key,
                count: f[7].parse().map_err(|_| bad())?,
                frame: f[8].parse().map_err(|_| bad())?,
                value: f[9].parse().map_err(|_| bad())?,
            });
        }
        Ok(Results { samples, timings })
    }
}

/// The median of `values` (NaN if empty).
pub(crate) fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.sort_by(f64::total_cmp);
    let m = values.len() / 2;
    if values.len() % 2 == 1 { values[m] } else { 0.5 * (values[m - 1] + values[m]) }
}

/// The count at which a decreasing `curve` (count, error) first reaches `target`, interpolated linearly in
/// log(count) and log(error) between the measured points: `Ok(count)`, or `Err(true)` if even the first point is
/// below `target` (fewer than the smallest count suffice), `Err(false)` if no point reaches it.
pub(crate) fn count_for_error(curve: &[(f64, f64)], target: f64) -> Result<f64, bool> {
    let first = curve.first().ok_or(false)?;
    if first.1 <= target {
        return Err(true);
    }
    for w in curve.windows(2) {
        let ((c0, e0), (c1, e1)) = (w[0], w[1]);
        if e1 <= target {
            if e0 <= e1 || e1 <= 0.0 || target <= 0.0 {
                return Ok(c1);
            }
            let f = (e0.ln() - target.ln()) / (e0.ln() - e1.ln());
            return Ok((c0.ln() + f * (c1.ln() - c0.ln())).exp());
        }
    }
    Err(false)
}

#[cfg(test)]
mod tests {
    use super::count_for_error;

    /// On a power law e = c^−1 the log-log interpolation is exact, so the answer is known between the points.
    #[test]
    fn count_for_error_interpolates_in_log_log_and_says_when_it_cannot() {
        let curve: Vec<(f64, f64)> =
            [10.0, 20.0, 50.0, 100.0, 200.0, 1000.0].map(|c| (c, 1.0 / c)).to_vec();
        for target in [1.0 / 15.0, 1.0 / 37.0, 1.0 / 100.0, 1.0 / 420.0, 1.0 / 999.0] {
            let got = count_for_error(&curve, target).unwrap();
            assert!((got - 1.0 / target).abs() < 1e-9 * got, "{target}: {got}");
        }
        let close = |got: Result<f64, bool>, want: f64| {
            let got = got.unwrap();
            assert!((got - want).abs() < 1e-9 * want, "{got} against {want}");
        };
        // A measured point that meets the target exactly is the answer.
        close(count_for_error(&curve, 1.0 / 200.0), 200.0);
        // Even the smallest count suffices (printed "< 10"); no count reaches it ("> 1000").
        assert_eq!(count_for_error(&curve, 0.5), Err(true));
        assert_eq!(count_for_error(&curve, 1e-4), Err(false));
        assert_eq!(count_for_error(&[], 0.1), Err(false));
        // A rising step (noise) is passed over: the answer lies on the first segment that reaches the target,
        // here a power law of exponent −2 from (20, 0.3), so 20·√3 for 0.1.
        let bumpy = [(10.0, 0.2), (20.0, 0.3), (50.0, 0.3 * 0.16)];
        close(count_for_error(&bumpy, 0.1), 20.0 * 3f64.sqrt());
        // A curve that reaches 0 returns the count where it does.
        assert_eq!(count_for_error(&[(10.0, 0.2), (20.0, 0.0)], 0.1), Ok(20.0));
    }

    #[test]
    fn results_csv_reads_back_to_the_same_samples() {
        use super::{AREA, Choice, Key, Metric, Results, Sample};
        use crate::paper::method::Method;
        let key = |method, choice, metric| Key::new("teapot", "grace", method, 32, choice, metric);
        let samples = vec![
            Sample {
                key: key(Method::IsoSw, AREA, Metric::Image),
                count: 100,
                frame: 4,
                value: 1.2345678901234e-4,
            },
            Sample {
                key: key(Method::Csw, Choice::All, Metric::ImagePoint),
                count: 6144,
                frame: 0,
                value: 3.0,
            },
            Sample {
                key: key(Method::Sh, Choice::Degree, Metric::LightingDense),
                count: 25,
                frame: 8,
                value: 0.1,
            },
        ];
        let mut samples = samples;
        // Every metric reads back (a new one missing from the reader broke `cargo xtask publish` once).
        for (i, metric) in Metric::ALL.into_iter().enumerate() {
            let key = key(Method::BruteForce, Choice::All, metric);
            samples.push(Sample { key, count: 7 + i, frame: i, value: 0.5 + i as f64 });
        }
        // Timings read back too, each from its two rows.
        let timings = [
            (Method::Pca, relight::GridKind::Isocube),
            (Method::Cpca, relight::GridKind::Isocube),
            (Method::BruteForce, relight::GridKind::Cubemap),
        ]
        .into_iter()
        .enumerate()
        .map(|(i, (method, grid))| super::Timing {
            scene: "bunny".into(),
            lighting: "stpeter".into(),
            method,
            grid,
            n: 32,
            count: 10 + i,
            frames: 15,
            total_ms: 1.25 + i as f64,
            render_ms: 0.5,
        })
        .collect();
        let r = Results { samples, timings };
        assert_eq!(Results::from_csv(&r.to_csv()).unwrap(), r);
        let orphan = "header\ntiming,a,b,PCA,32,isocube,render_ms,10,median_of_3,1e0\n";
        assert!(Results::from_csv(orphan).is_err());
        assert!(
            Results::from_csv("header\nframe,a,b,NoSuchMethod,32,all,eq16_image,1,0,1e0\n")
                .is_err()
        );
    }

    #[test]
    fn counts_are_printed_with_the_curve_s_own_bounds() {
        use super::super::tables::fmt_count;
        assert_eq!(fmt_count(Ok(123.4), 25, 6144), "123");
        assert_eq!(fmt_count(Err(true), 25, 6144), "< 25");
        assert_eq!(fmt_count(Err(false), 25, 6144), "> 6144");
    }
}
