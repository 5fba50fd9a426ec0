//! The judgement of issue 17: every method of the run on the Pareto fronts of error against measured frame time
//! and against stored bytes, and the best method per frame-time and byte budget, all computed from the run's
//! samples and timings (so `cargo xtask publish` can recompute the README's summary from `results.csv`).
//!
//! A point is one (setting, method, grid N, count): its frame time is the run-time experiment's median total
//! (projection, selection and render; grid sampling and eq. 3 for brute force), its bytes what a frame of that
//! configuration needs stored ([`Metric::StoredBytes`]), its error Fig. 14's mean over the frames (and the worst
//! frame) against the control.

use std::path::PathBuf;

use iai_io::LmapReader;
use relight::GridKind;
use report::{
    Cell, Plot, PlotGrid, Section, Series, SeriesStyle, Stroke, Table, Warnings, format_sig,
    pareto_front,
};

use super::config::{PaperConfig, SCENES, SEQUENCES, setting_name};
use super::lightmaps::LmapFile;
use super::method::Method;
use super::samples::{AREA, Choice, Key, Metric, Results, Sample};
use super::style::{series, style};

/// The frame-time budgets of the judgement, in milliseconds per frame (this machine's; the report names it).
pub(crate) const TIME_BUDGETS_MS: [f64; 6] = [1.0, 2.0, 5.0, 10.0, 20.0, 200.0];

/// The storage budgets of the judgement, in bytes (decimal megabytes).
pub(crate) const BYTE_BUDGETS: [f64; 5] = [4e6, 16e6, 64e6, 256e6, 1024e6];

/// Bytes of one coefficient record and of one block-index entry of an `.lmap` (iai-io/FORMAT.md): the sizes of
/// the types iai-io reads them into.
const RECORD_BYTES: u64 = std::mem::size_of::<iai_io::CoefficientRecord>() as u64;
const ENTRY_BYTES: u64 = std::mem::size_of::<iai_io::BlockEntry>() as u64;

/// The choice a method's timed frames make: area-weighted for the wavelets, by degree for SH, by rank for PCA and
/// CPCA, every light for brute force.
pub(crate) fn timed_choice(method: Method) -> Choice {
    match method {
        Method::IsoSw | Method::Csw => AREA,
        Method::Sh => Choice::Degree,
        Method::Pca | Method::Cpca => Choice::Rank,
        Method::BruteForce => Choice::All,
    }
}

/// Bytes lightmap `k` takes in `lmap`: its block payloads, its coefficient record and its index entries.
fn lightmap_bytes(lmap: &LmapReader, k: usize) -> u64 {
    let blocks = lmap.block_count();
    let payload: u64 = (0..blocks).map(|b| u64::from(lmap.entry(k, b).len)).sum();
    payload + RECORD_BYTES + ENTRY_BYTES * blocks as u64
}

/// [`Metric::StoredBytes`] of one lightmap set at each count its frames are timed at (and its own size): every
/// lightmap for the wavelets, whose selection may pick any of them; the first (l + 1)² for SH; the first K'
/// and their K'×M f32 light vectors for PCA (what a K'-component file holds besides its header).
pub(crate) fn stored_bytes(file: &LmapFile, lmap: &LmapReader, counts: &[usize]) -> Vec<Sample> {
    let m = lmap.lightmap_count();
    let texels = lmap.header().light_vectors.len().checked_div(m).unwrap_or(0) as u64;
    let prefix = |c: usize| -> u64 {
        (0..c.min(m)).map(|k| lightmap_bytes(lmap, k) + 4 * texels).sum::<u64>()
    };
    let all = prefix(m);
    let mut counts = counts.to_vec();
    counts.push(m);
    counts.sort_unstable();
    counts.dedup();
    counts
        .into_iter()
        .map(|count| {
            let value = (if file.method.is_wavelet() { all } else { prefix(count) }) as f64;
            let key = Key::new(
                &file.scene,
                "",
                file.method,
                file.n(),
                timed_choice(file.method),
                Metric::StoredBytes,
            );
            Sample { key, count, frame: 0, value }
        })
        .collect()
}

/// [`Metric::StoredBytes`] of brute force: the `.iai` it reads, `bytes` long, keyed by its grid's wavelet
/// method (as its floor is) and M.
pub(crate) fn brute_bytes(scene: &str, method: Method, n: u32, bytes: u64) -> Sample {
    let key = Key::new(scene, "", method, n, Choice::All, Metric::StoredBytes);
    Sample { key, count: 6 * (n as usize).pow(2), frame: 0, value: bytes as f64 }
}

/// One configuration on the fronts.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Point {
    /// The method (brute force as itself, with its grid's N).
    pub(crate) method: Method,
    /// The grid of the lightmaps or of brute force's lights.
    pub(crate) grid: GridKind,
    /// The grid's N.
    pub(crate) n: u32,
    /// Coefficients (lights for brute force).
    pub(crate) count: usize,
    /// Median milliseconds per frame.
    pub(crate) ms: f64,
    /// Stored bytes, if recorded.
    pub(crate) bytes: Option<f64>,
    /// Mean eq. 16 over the frames.
    pub(crate) mean: f64,
    /// Worst frame's eq. 16.
    pub(crate) worst: f64,
}

impl Point {
    /// `PCA 200`, `IsoSW 100`, `brute force cube map N = 64`: what the tables name.
    pub(crate) fn name(&self, cfg: &PaperConfig) -> String {
        let n = if self.n == cfg.n { String::new() } else { format!(", N = {}", self.n) };
        match self.method {
            Method::BruteForce => {
                format!("brute force {}{n}", Method::wavelets_on(self.grid).grid_name())
            }
            m => format!("{} {}{n}", m.label(), self.count),
        }
    }
}

/// Every timed configuration of one setting with its error (mean and worst frame) and stored bytes.
pub(crate) fn points(r: &Results, scene: &str, lighting: &str) -> Vec<Point> {
    let mut out = Vec::new();
    for t in r.timings.iter().filter(|t| t.scene == scene && t.lighting == lighting) {
        // Brute force's floor and bytes are keyed by its grid's wavelet method, as the floors are.
        let key_method = match t.method {
            Method::BruteForce => Method::wavelets_on(t.grid),
            m => m,
        };
        let choice = timed_choice(t.method);
        let Some(spread) = r.spread(&Key::image(scene, lighting, key_method, t.n, choice), t.count)
        else {
            continue;
        };
        let bytes_key = Key::new(scene, "", key_method, t.n, choice, Metric::StoredBytes);
        out.push(Point {
            method: t.method,
            grid: t.grid,
            n: t.n,
            count: t.count,
            ms: t.total_ms,
            bytes: r.mean(&bytes_key, t.count),
            mean: spread.mean,
            worst: spread.max,
        });
    }
    out
}

/// What a budget is spent on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Budget {
    /// Milliseconds per frame.
    Time,
    /// Stored bytes.
    Bytes,
}

impl Budget {
    /// A point's cost under this budget (`None`: not recorded).
    fn cost(self, p: &Point) -> Option<f64> {
        match self {
            Budget::Time => Some(p.ms),
            Budget::Bytes => p.bytes,
        }
    }

    /// The budgets of the judgement.
    fn values(self) -> &'static [f64] {
        match self {
            Budget::Time => &TIME_BUDGETS_MS,
            Budget::Bytes => &BYTE_BUDGETS,
        }
    }

    /// `≤ 5 ms`, `≤ 64 MB`.
    pub(crate) fn label(self, v: f64) -> String {
        match self {
            Budget::Time => format!("≤ {v} ms"),
            Budget::Bytes => format!("≤ {} MB", v / 1e6),
        }
    }
}

/// The best point within `limit` under `budget` (lowest mean error), and the best of IsoSW and CSW there.
pub(crate) fn best_within(
    points: &[Point],
    budget: Budget,
    limit: f64,
) -> (Option<&Point>, Option<&Point>) {
    let within = |p: &&Point| budget.cost(p).is_some_and(|c| c <= limit);
    let lowest = |a: &&Point, b: &&Point| a.mean.total_cmp(&b.mean);
    let best = points.iter().filter(within).min_by(lowest);
    let wavelet = points.iter().filter(within).filter(|p| p.method.is_wavelet()).min_by(lowest);
    (best, wavelet)
}

/// The best method per budget and setting: its error (mean, worst frame) and how many times lower the mean
/// and the worst frame are than the best of IsoSW and CSW within the same budget.
pub(crate) fn budget_table(cfg: &PaperConfig, r: &Results, budget: Budget) -> Table {
    let mut t = Table::new([
        "budget",
        "setting",
        "best",
        "its error",
        "its worst frame",
        "best of IsoSW and CSW",
        "its error",
        "IsoSW/CSW ÷ best (mean)",
        "(worst frame)",
    ]);
    for &limit in budget.values() {
        for scene in SCENES {
            for seq in SEQUENCES {
                let pts = points(r, scene, seq);
                let (best, wavelet) = best_within(&pts, budget, limit);
                let Some(best) = best else { continue };
                let (wname, werr, ratio, wratio) = match wavelet {
                    Some(w) => (
                        Cell::text(w.name(cfg)),
                        Cell::num(w.mean, 3),
                        Cell::num(w.mean / best.mean, 3),
                        Cell::num(w.worst / best.worst, 3),
                    ),
                    None => (Cell::text("none fits"), Cell::empty(), Cell::empty(), Cell::empty()),
                };
                t.row([
                    Cell::text(budget.label(limit)),
                    Cell::text(setting_name(scene, seq)),
                    Cell::text(best.name(cfg)),
                    Cell::num(best.mean, 3),
                    Cell::num(best.worst, 3),
                    wname,
                    werr,
                    ratio,
                    wratio,
                ]);
            }
        }
    }
    t
}

/// Per budget, which methods give the lowest error in how many settings, and where one reaches the issue's
/// goal (≥ 2× lower mean and worst-frame error than the best of IsoSW and CSW within the same budget).
pub(crate) fn budget_sentence(r: &Results, budget: Budget) -> String {
    let mut parts = Vec::new();
    let mut goal = (0, 0);
    for &limit in budget.values() {
        let mut winners: Vec<(&'static str, usize)> = Vec::new();
        let mut settings = 0;
        for scene in SCENES {
            for seq in SEQUENCES {
                let pts = points(r, scene, seq);
                let (Some(best), wavelet) = best_within(&pts, budget, limit) else { continue };
                settings += 1;
                match winners.iter_mut().find(|w| w.0 == best.method.label()) {
                    Some(w) => w.1 += 1,
                    None => winners.push((best.method.label(), 1)),
                }
                if let Some(w) = wavelet {
                    goal.1 += 1;
                    if w.mean >= 2.0 * best.mean && w.worst >= 2.0 * best.worst {
                        goal.0 += 1;
                    }
                }
            }
        }
        if settings == 0 {
            parts.push(format!("{}: nothing fits", budget.label(limit)));
            continue;
        }
        winners.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(b.0)));
        let who: Vec<String> = winners.iter().map(|(m, c)| format!("{m} in {c}")).collect();
        parts.push(format!("{}: {} of {settings}", budget.label(limit), who.join(", ")));
    }
    let what = match budget {
        Budget::Time => "frame time",
        Budget::Bytes => "stored bytes",
    };
    if goal.1 == 0 && parts.iter().all(|p| p.ends_with("nothing fits")) {
        return format!("No configuration's {what} was recorded in this run.");
    }
    format!(
        "Lowest mean error per {what} budget (settings won): {}. A method other than IsoSW and CSW has both mean and worst-frame error at least 2× below the best of IsoSW and CSW within the same budget in {} of {} (budget, setting) pairs where both fit.",
        parts.join("; "),
        goal.0,
        goal.1
    )
}

/// The README's summary: per budget, the best method of each setting with its mean error.
pub(crate) fn budget_markdown(cfg: &PaperConfig, r: &Results) -> String {
    let mut header = vec!["budget".to_owned()];
    header.extend(SCENES.iter().flat_map(|s| SEQUENCES.iter().map(move |q| setting_name(s, q))));
    let mut t = Table::new(header);
    for budget in [Budget::Time, Budget::Bytes] {
        for &limit in budget.values() {
            let mut row = vec![Cell::text(budget.label(limit))];
            let mut any = false;
            for scene in SCENES {
                for seq in SEQUENCES {
                    let pts = points(r, scene, seq);
                    row.push(match best_within(&pts, budget, limit).0 {
                        Some(b) => {
                            any = true;
                            Cell::text(format!("{} ({})", b.name(cfg), format_sig(b.mean, 3)))
                        }
                        None => Cell::text("—"),
                    });
                }
            }
            if any {
                t.row(row);
            }
        }
    }
    t.to_string()
}

/// `pareto_bytes.png`: error against stored bytes, one panel per setting, every method with its front.
///
/// # Errors
/// Plot or write errors.
pub(crate) fn write_bytes_plot(
    cfg: &PaperConfig,
    r: &Results,
) -> anyhow::Result<Option<(PathBuf, Warnings)>> {
    let mut grid = PlotGrid::new("Stored bytes against error (every method)", 2);
    grid.share_y = false;
    let mut any = false;
    for scene in SCENES {
        for seq in SEQUENCES {
            let pts = points(r, scene, seq);
            let mut plot =
                Plot::pareto(setting_name(scene, seq), "stored MB", "image error (eq. 16)");
            let with_bytes: Vec<(f64, f64)> =
                pts.iter().filter_map(|p| p.bytes.map(|b| (b / 1e6, p.mean))).collect();
            any |= !with_bytes.is_empty();
            plot.push(Series::new(
                "Pareto front",
                pareto_front(&with_bytes),
                SeriesStyle::reference([120, 120, 120]).with_stroke(Stroke::Solid),
            ));
            // One series per method, grid and N (brute force runs on both grids).
            let mut variants: Vec<(Method, GridKind, u32)> = Vec::new();
            for p in &pts {
                let v = (p.method, p.grid, p.n);
                if !variants.contains(&v) {
                    variants.push(v);
                }
            }
            for (method, grid, n) in variants {
                let mine: Vec<&Point> = pts
                    .iter()
                    .filter(|p| (p.method, p.grid, p.n) == (method, grid, n) && p.bytes.is_some())
                    .collect();
                if mine.is_empty() {
                    continue;
                }
                let xy: Vec<(f64, f64)> =
                    mine.iter().map(|p| (p.bytes.unwrap_or(f64::NAN) / 1e6, p.mean)).collect();
                let labels: Vec<String> = mine.iter().map(|p| p.count.to_string()).collect();
                let mut s = match method {
                    Method::BruteForce => {
                        let look = style(Method::BruteForce)
                            .with_color(style(Method::wavelets_on(mine[0].grid)).color);
                        Series::new(mine[0].name(cfg), xy, look)
                    }
                    m => series(m, xy),
                }
                .with_point_labels(labels);
                if n != cfg.n && method != Method::BruteForce {
                    s = s
                        .named(format!("{}, N = {n}", method.label()))
                        .with_style(style(method).hollow().with_stroke(Stroke::Dashed));
                }
                plot.push(s);
            }
            grid = grid.panel(plot);
        }
    }
    if !any {
        return Ok(None);
    }
    let path = cfg.out_dir.join("pareto_bytes.png");
    let warnings = grid.write_png(&path, 1400, 1000)?;
    Ok(Some((path, warnings)))
}

/// The report's section: how the points are measured, the plots, the best method per budget and its sentences.
pub(crate) fn section(cfg: &PaperConfig, r: &Results, plots: &[PathBuf]) -> Section {
    let mut s = Section::new("Every method at equal frame time and equal bytes")
        .paragraph(format!(
            "Which method gives the lowest error for a frame-time or a storage budget? Every timed configuration of every method: IsoSW and CSW (area-weighted selection, also at N = {1} for TEAPOT), SH by degree, PCA eigen-images of the isocube transport (one set of rank K = {0}, relit by its first K' components, which is the exact rank-K' truncation of that set; Ho, Wong & Leung 2005), clustered PCA (CPCA; Sloan, Hall, Hart & Snyder 2003: the covered pixels in C = {2} clusters by their transport, from a seeded k-means start and at most {3} reassignment round(s), each cluster with its own K = {4} components, one set of C·K = {5} components sorted by σ and relit by its first K', each lightmap zero outside its cluster) and brute force. Frame time is the median total of the run-time experiment above: projection, selection and render for every method, where a K'-term PCA, CPCA or SH frame projects only its K' coefficients (K' dot products of length M for PCA and CPCA) and brute force samples the grid and sums every light. Stored bytes are what a frame of the configuration needs on disk, from the `.lmap` block table: every lightmap of the set for the wavelets (their selection may pick any), the first K' lightmaps for SH, PCA and CPCA (and PCA's and CPCA's K'×M f32 light vectors), each lightmap with its 64-byte record and 32 bytes per block entry, and the `.iai` for brute force. The error is Fig. 14's mean eq. 16 over the measured frames against the control; the worst frame is the largest. Budgets are this machine's milliseconds (see the run-time section) and decimal megabytes; a cell names the configuration with the lowest mean error whose cost is within the budget.",
            cfg.pca_rank,
            cfg.n_fine,
            cfg.cpca.clusters,
            cfg.cpca.iterations,
            cfg.cpca.rank,
            cfg.cpca.components()
        ));
    if plots.iter().any(|p| p.ends_with("pareto_bytes.png")) {
        s = s.image("Stored bytes against error", "pareto_bytes.png");
    }
    s.subheading("Best per frame-time budget")
        .paragraph("The front against frame time is `pareto.png` above (with PCA and CPCA).")
        .table(&budget_table(cfg, r, Budget::Time))
        .paragraph(budget_sentence(r, Budget::Time))
        .subheading("Best per storage budget")
        .table(&budget_table(cfg, r, Budget::Bytes))
        .paragraph(budget_sentence(r, Budget::Bytes))
}

#[cfg(test)]
mod tests {
    use super::super::samples::Timing;
    use super::*;

    /// A run in which every setting has IsoSW at 10 and 100 terms and PCA at 10 and 100 components, with
    /// the given (ms, bytes, error) per (method, count); the worst frame is twice the mean (frames 0 and 1).
    fn results(cfg: &PaperConfig, points: &[(Method, usize, f64, f64, f64)]) -> Results {
        let mut r = Results::default();
        for scene in SCENES {
            for seq in SEQUENCES {
                for &(method, count, ms, bytes, error) in points {
                    let choice = timed_choice(method);
                    let key = Key::image(scene, seq, method, cfg.n, choice);
                    for (frame, value) in [(0, 0.5 * error), (1, 1.5 * error)] {
                        r.samples.push(Sample { key: key.clone(), count, frame, value });
                    }
                    let key = Key::new(scene, "", method, cfg.n, choice, Metric::StoredBytes);
                    r.samples.push(Sample { key, count, frame: 0, value: bytes });
                    r.timings.push(Timing {
                        scene: scene.into(),
                        lighting: seq.into(),
                        method,
                        grid: GridKind::Isocube,
                        n: cfg.n,
                        count,
                        frames: 3,
                        total_ms: ms,
                        render_ms: ms,
                    });
                }
            }
        }
        r
    }

    /// The best method per budget is the lowest error within it, read from the data: PCA wins the time
    /// budgets where it is 3× better and fits, IsoSW the byte budgets PCA's larger set does not fit; flipped,
    /// IsoSW wins everywhere it fits and the 2× goal is met nowhere.
    #[test]
    fn the_best_method_per_budget_follows_the_data() {
        let cfg = PaperConfig::new(capture::Scale::Smoke, &crate::repo_root());
        let settings = SCENES.len() * SEQUENCES.len();
        let r = results(
            &cfg,
            &[
                (Method::IsoSw, 10, 0.8, 200e6, 3e-3),
                (Method::IsoSw, 100, 1.8, 200e6, 3e-4),
                (Method::Pca, 10, 0.9, 2e6, 1e-3),
                (Method::Pca, 100, 1.9, 20e6, 1e-4),
            ],
        );
        let time = budget_sentence(&r, Budget::Time);
        // Within 1 ms PCA 10 (1e-3) beats IsoSW 10 (3e-3); within 2 ms PCA 100 beats IsoSW 100.
        assert!(time.contains(&format!("≤ 1 ms: PCA in {settings} of {settings}")), "{time}");
        assert!(time.contains(&format!("≤ 2 ms: PCA in {settings} of {settings}")), "{time}");
        let pairs = settings * TIME_BUDGETS_MS.len();
        assert!(time.contains(&format!("in {pairs} of {pairs} (budget, setting) pairs")), "{time}");
        let bytes = budget_sentence(&r, Budget::Bytes);
        // 4 MB holds only PCA 10; 16 MB too; 64 MB PCA 100; IsoSW's 200 MB set fits from 256 MB, still worse.
        assert!(bytes.contains(&format!("≤ 4 MB: PCA in {settings} of {settings}")), "{bytes}");
        assert!(
            bytes.contains(&format!("in {0} of {0} (budget, setting)", 2 * settings)),
            "{bytes}"
        );
        let table = budget_table(&cfg, &r, Budget::Time).to_string();
        assert!(table.contains("PCA 100") && table.contains("IsoSW 100"), "{table}");
        // IsoSW ÷ PCA at 2 ms: 3e-4 / 1e-4, for the mean and for the worst frame.
        assert!(table.contains(" 3.00 |"), "{table}");

        let flipped = results(
            &cfg,
            &[
                (Method::IsoSw, 10, 0.8, 200e6, 1e-3),
                (Method::IsoSw, 100, 1.8, 200e6, 1e-4),
                (Method::Pca, 10, 0.9, 2e6, 3e-3),
                (Method::Pca, 100, 1.9, 20e6, 3e-4),
            ],
        );
        let time = budget_sentence(&flipped, Budget::Time);
        assert!(time.contains(&format!("≤ 2 ms: IsoSW in {settings} of {settings}")), "{time}");
        assert!(time.contains(&format!("in 0 of {pairs}")), "{time}");
        let bytes = budget_sentence(&flipped, Budget::Bytes);
        assert!(bytes.contains(&format!("≤ 64 MB: PCA in {settings} of {settings}")), "{bytes}");
        assert!(bytes.contains(&format!("≤ 256 MB: IsoSW in {settings} of {settings}")), "{bytes}");
        let readme = budget_markdown(&cfg, &flipped);
        assert!(readme.contains("IsoSW 100 (0.000100)"), "{readme}");
        assert!(budget_sentence(&Results::default(), Budget::Time).contains("was recorded"));
    }

    /// A wavelet set's stored bytes are its whole set at every count; a prefix set's grow with the count by
    /// each lightmap's blocks, record and entries and, for PCA, its M light-vector values.
    #[test]
    fn stored_bytes_count_what_a_frame_needs() -> anyhow::Result<()> {
        use iai_io::{Channels, IaiHeader, IaiReader, IaiWriter, SampleType};
        use relight::{BuildOptions, Grid, NoProgress, SphereGrid, build_lightmaps};
        let dir = tempfile::tempdir()?;
        let grid = Grid::isocube(2)?;
        let iai_path = dir.path().join("s.iai");
        let header = IaiHeader::new(4, 4, Channels::Rgb, SampleType::F32, grid.direction_source());
        let mut w = IaiWriter::create(&iai_path, &header)?;
        for i in 0..grid.texel_count() {
            let image: Vec<f32> =
                (0..header.samples_per_image()).map(|j| ((i * 7 + j) % 5) as f32).collect();
            w.write_image(&image)?;
        }
        w.finish()?;
        let iai = IaiReader::open(&iai_path)?;
        for method in [Method::IsoSw, Method::Pca] {
            let cfg = PaperConfig {
                pca_rank: 8,
                ..PaperConfig::new(capture::Scale::Smoke, &std::env::temp_dir())
            };
            let basis = method.basis(2, &cfg).expect("a basis");
            let path = dir.path().join(format!("{}.lmap", method.label()));
            let options = BuildOptions { basis: Some(basis), ..BuildOptions::default() };
            build_lightmaps(&iai, &path, &options, &mut NoProgress)?;
            let lmap = LmapReader::open(&path)?;
            let file = LmapFile {
                scene: "teapot".into(),
                method,
                grid,
                basis,
                label: method.set_label(basis, &cfg),
                path: path.clone(),
                iai: iai_path.clone(),
                cached: false,
                seconds: 0.0,
                options,
            };
            let samples = stored_bytes(&file, &lmap, &[2, 4]);
            let at = |c: usize| samples.iter().find(|s| s.count == c).map(|s| s.value);
            let size = std::fs::metadata(&path)?.len() as f64;
            let m = lmap.lightmap_count();
            assert!(at(m).is_some_and(|b| b <= size && b > 0.5 * size), "{method:?} {samples:?}");
            if method == Method::IsoSw {
                assert_eq!(at(2), at(m), "{samples:?}");
            } else {
                let one = (lmap.covered_pixels() * 3 * 4) as f64
                    + 64.0
                    + 32.0 * lmap.block_count() as f64;
                let expected = 2.0 * (one + 4.0 * grid.texel_count() as f64);
                assert_eq!(at(2), Some(expected), "{samples:?}");
                assert_eq!(at(4), Some(2.0 * expected));
            }
        }
        Ok(())
    }
}
