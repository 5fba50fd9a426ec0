//! The measurements of a run as flat records (one per setting, method, selection, count and frame), the
//! queries the plots and tables make of them, and `results.csv`.

use std::fmt::Write as _;

use crate::report::{Method, Selection, Spread};

/// What a [`Sample`] measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Metric {
    /// Eq. 15 on the grid's own samples (Fig. 13, the paper's measure).
    LightingGrid,
    /// Eq. 15 on the common dense direction set (Fig. 13, the fair comparison).
    LightingDense,
    /// Eq. 16 against the dense control (Figs. 14, 15; brute force = the discretisation floor).
    Image,
    /// Eq. 16 with the environment sampled at texel centres (the paper's `Sampling::Point`).
    ImagePoint,
}

impl Metric {
    /// The CSV name.
    pub fn label(self) -> &'static str {
        match self {
            Metric::LightingGrid => "eq15_grid",
            Metric::LightingDense => "eq15_dense",
            Metric::Image => "eq16_image",
            Metric::ImagePoint => "eq16_image_point_sampling",
        }
    }
}

/// How a method chose its coefficients.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Choice {
    /// A wavelet selection scheme.
    Scheme(Selection),
    /// SH: every coefficient of degree < l (the counts are (l + 1)²).
    Degree,
    /// Every coefficient (brute force, eq. 3).
    All,
}

impl Choice {
    /// The CSV name.
    pub fn label(self) -> &'static str {
        match self {
            Choice::Scheme(s) => s.label(),
            Choice::Degree => "by degree",
            Choice::All => "all",
        }
    }
}

/// What a measurement belongs to.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Key {
    /// The scene (`""` for lighting-only measurements).
    pub scene: String,
    /// The lighting.
    pub lighting: String,
    /// The method (brute-force samples carry their grid's method, IsoSW or CSW, with [`Choice::All`]).
    pub method: Method,
    /// The grid's N (the quadrature grid's for SH).
    pub n: u32,
    /// The selection.
    pub choice: Choice,
    /// The measure.
    pub metric: Metric,
}

/// One measurement.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// What it belongs to.
    pub key: Key,
    /// Coefficients used.
    pub count: usize,
    /// The frame of the sequence.
    pub frame: usize,
    /// The error.
    pub value: f64,
}

/// One timed configuration of the run-time experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct Timing {
    /// The scene.
    pub scene: String,
    /// The lighting.
    pub lighting: String,
    /// The method (brute force as [`Method::BruteForce`] with `grid` naming the grid).
    pub method: Method,
    /// `isocube` or `cubemap`.
    pub grid: &'static str,
    /// The grid's N.
    pub n: u32,
    /// Coefficients (M for brute force).
    pub count: usize,
    /// Frames timed.
    pub frames: usize,
    /// Median milliseconds per frame, everything (projection, selection, render; sampling and eq. 3 for brute
    /// force).
    pub total_ms: f64,
    /// Median milliseconds of the render alone (eq. 14; eq. 3 for brute force).
    pub render_ms: f64,
}

/// Every measurement of a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Results {
    /// Error samples.
    pub samples: Vec<Sample>,
    /// Run-time measurements.
    pub timings: Vec<Timing>,
}

impl Results {
    /// The samples of `key`.
    pub fn of<'a>(&'a self, key: &'a Key) -> impl Iterator<Item = &'a Sample> + 'a {
        self.samples.iter().filter(move |s| &s.key == key)
    }

    /// The mean over frames at each count, ascending by count.
    pub fn curve(&self, key: &Key) -> Vec<(f64, f64)> {
        let mut counts: Vec<usize> = self.of(key).map(|s| s.count).collect();
        counts.sort_unstable();
        counts.dedup();
        counts.into_iter().filter_map(|c| self.mean(key, c).map(|m| (c as f64, m))).collect()
    }

    /// The mean over frames at `count`.
    pub fn mean(&self, key: &Key, count: usize) -> Option<f64> {
        self.spread(key, count).map(|s| s.mean)
    }

    /// The spread over frames at `count`.
    pub fn spread(&self, key: &Key, count: usize) -> Option<Spread> {
        let v: Vec<f64> = self.of(key).filter(|s| s.count == count).map(|s| s.value).collect();
        Spread::of(&v)
    }

    /// (frame, value) at `count`, ascending by frame.
    pub fn per_frame(&self, key: &Key, count: usize) -> Vec<(f64, f64)> {
        let mut v: Vec<(f64, f64)> =
            self.of(key).filter(|s| s.count == count).map(|s| (s.frame as f64, s.value)).collect();
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        v
    }

    /// `results.csv`: one row per sample (per frame), then one per aggregate (mean, std, min, max over the
    /// frames of each key and count, `frame` = `mean` etc.), then the timings.
    pub fn to_csv(&self) -> String {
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

/// The median of `values` (NaN if empty).
pub fn median(values: &mut [f64]) -> f64 {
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
pub fn count_for_error(curve: &[(f64, f64)], target: f64) -> Result<f64, bool> {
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
