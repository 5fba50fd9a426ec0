//! Area sampling of a lat-long map: the box integral of the map over each texel's region, by prefix sums along
//! the map's rows; see [`LatLongArea`].

use std::f64::consts::{PI, TAU};

use glam::DVec3;
use iai_io::{EnvLayout, EnvMap};
use rayon::prelude::*;

use super::huge::HugeBuffer;
use super::rotation::{rotate_z, z_rotation};
use crate::grid::{Grid, GridKind, SphereGrid};

/// The box integral of a lat-long map over each texel, with texel regions resolved below a pixel.
///
/// In the map's native frame at zero total rotation, each pixel row is cut into *bands* at the grid's boundaries
/// of constant latitude (and, on the cube map, at the latitudes where its boundaries run along a row), and each
/// band into [`sub_bands`] sub-bands of equal height. Along a sub-band's centre line the texel changes where a
/// face coordinate crosses a texel edge, found between pixel edges by linear interpolation of the continuous face
/// coordinates (and by bisection where the face changes), which cuts the sub-band into *runs* of one texel with
/// fractional end columns. A boundary that crosses a sub-band within one pixel column is so placed exactly to
/// second order (the pixel is a box: only the cut's area matters); one that runs nearly along the row is placed
/// within half a sub-band. Consecutive bands with the same runs (all of the isocube's equatorial zone, whose
/// boundaries are meridians and circles of latitude) are merged into one *table*, the solid-angle-weighted sum
/// of their rows' prefix sums, so such a texel costs one run per frame.
///
/// A total rotation γ (the frame's plus the map's own about z) makes world column X read native column X + s,
/// s = frac(γ/2π)·w: a run's integral is F(x₁ + s) − F(x₀ + s), F the periodic prefix integral of its table's
/// box function, and consecutive runs of a band share their end. A frame walks the bands in two fixed chunks,
/// each into its own accumulator, added in order (results do not depend on the thread count). Each texel's value
/// is its integral divided by its region's solid angle Ω̃ᵢ, so a constant map is exact, and Σᵢ LᵢΩ̃ᵢ is the
/// map's total power for every rotation.
#[derive(Clone)]
pub(super) struct LatLongArea {
    w: usize,
    beta: f64,
    /// Prefix tables of `w + 1` RGB sums each, table j's entry x at `tables[j·(w + 1) + x]`: a single band's
    /// row prefix (the band's solid angle per column as its weight), or a merged sum of weighted rows.
    tables: HugeBuffer<[f64; 3]>,
    /// The bands (merged where their runs agree), in order: each a table, a weight and a range of `runs`.
    bands: Vec<Band>,
    /// The runs of every band, left to right from column 0: each its texel and its end column x₁ = `column` +
    /// `frac` (`frac` ∈ [0, 1)); a run starts where the previous one ends, and the last ends at column w.
    runs: Vec<RunEnd>,
    /// Fixed split of `bands` into the work items of a frame, so sums do not depend on the thread count.
    chunks: [std::ops::Range<usize>; FRAME_CHUNKS],
    /// 1/Ω̃ᵢ, the reciprocal of the solid angle of texel i's region (0 for a texel without one).
    pub(super) inv_area: Vec<f64>,
    /// Texels without a region (maps much coarser than the grid), point-sampled at their centres.
    pub(super) point_texels: Vec<(u32, DVec3)>,
    /// The second chunk's accumulator, kept between frames (one texel's RGB per entry).
    other: Accumulator,
}

/// A frame's second accumulator, reused by the next frame when no other thread is sampling with the same
/// sampler (then that frame allocates its own). Cloning gives an empty one.
#[derive(Default)]
struct Accumulator(std::sync::Mutex<Vec<[f64; 3]>>);

impl Clone for Accumulator {
    fn clone(&self) -> Accumulator {
        Accumulator::default()
    }
}

/// How many runs ahead a band's walk prefetches its table entries: the lookups of a band are a run apart
/// (several columns, hundreds of bytes) in tables far larger than the L2 cache, so without it each waits for
/// its line.
const PREFETCH_RUNS: usize = 8;

/// Sub-bands per band: a boundary running nearly along a row is placed within half a sub-band. The isocube's
/// boundaries are circles of latitude (cut exactly), meridians (the equatorial zone) or steep curves (the caps'
/// radial lines), so one suffices; the cube map's are great circles, shallow over much of every face.
fn sub_bands(kind: GridKind) -> usize {
    match kind {
        GridKind::Isocube => 1,
        GridKind::Cubemap | GridKind::Octahedral | GridKind::Healpix => 4,
    }
}

/// A band of the frame's work: its table starts at `tables[base]`, its runs are `runs[runs]`, each weighted by
/// `weight`.
#[derive(Clone)]
struct Band {
    base: usize,
    weight: f64,
    runs: std::ops::Range<usize>,
}

/// The texel of a run and the column where it ends (see [`LatLongArea::runs`]).
#[derive(Clone, Copy)]
struct RunEnd {
    texel: u32,
    column: u32,
    frac: f64,
}

/// Work items of a frame: two, one per core of the machines the project targets; each sums into its own
/// accumulator, added in order.
const FRAME_CHUNKS: usize = 2;

/// The polar angles of the grid's texel boundaries that are circles of constant latitude, which a band must not
/// straddle. On the isocube: the equatorial rows z = −2/3 + 4j/(3N), and in the caps the ring edges (a cap
/// boundary line s = s₀ is the circle z = ±(1 − s₀²/3) where |t| ≤ |s₀|), s₀ = 2i/N − 1. The cube map's
/// boundaries are great circles, none of constant latitude: its cuts are the latitudes where one touches a
/// circle of latitude (its extreme latitude), so that no band holds a boundary's flat top in its middle.
fn latitude_boundaries(grid: &Grid) -> Vec<f64> {
    match grid.kind() {
        GridKind::Isocube => {
            let n = grid.n() as f64;
            let mut z: Vec<f64> =
                (0..=grid.n()).map(|j| -2.0 / 3.0 + 4.0 * j as f64 / (3.0 * n)).collect();
            for i in 0..=grid.n() {
                let r = 2.0 * i as f64 / n - 1.0;
                let cap = 1.0 - r * r / 3.0;
                z.extend([cap, -cap]);
            }
            let mut theta: Vec<f64> = z.into_iter().map(|z| z.clamp(-1.0, 1.0).acos()).collect();
            theta.sort_by(f64::total_cmp);
            theta.dedup();
            theta
        }
        // No texel edge of the octahedral square or of HEALPix is a circle of latitude (the square's are curves
        // of constant u or v, HEALPix's run diagonally across its rings), so their bands need no cuts: every
        // boundary is placed where it crosses a sub-band's centre line, as on the cube map.
        GridKind::Octahedral | GridKind::Healpix => Vec::new(),
        GridKind::Cubemap => {
            // The extreme latitudes of the gnomonic boundary lines c = 2j/N − 1: on the equatorial faces
            // z = c·x (polar angle π/2 ∓ atan|c|, at the face's centre meridian), on the caps x = c·z
            // (polar angle atan|c| and π − atan|c|).
            let n = grid.n() as f64;
            let mut theta: Vec<f64> = Vec::new();
            for j in 0..=grid.n() {
                let a = (2.0 * j as f64 / n - 1.0).abs().atan();
                theta.extend([a, PI - a, PI / 2.0 - a, PI / 2.0 + a]);
            }
            theta.sort_by(f64::total_cmp);
            theta.dedup();
            theta
        }
    }
}

/// The N of the six-face grid with about as many texels as `grid` (its own N on the isocube and the cube map):
/// what the map reduction's pixels-per-texel target is stated for.
fn six_face_n(grid: &Grid) -> u32 {
    let texels = grid.texel_count() as f64;
    ((texels / 6.0).sqrt().ceil() as u32).max(1)
}

/// (2π/w)(cos t0 − cos t1) without cancellation: the solid angle of one column of the band [t0, t1].
fn band_omega(w: usize, t0: f64, t1: f64) -> f64 {
    TAU / w as f64 * 2.0 * ((t0 + t1) / 2.0).sin() * ((t1 - t0) / 2.0).sin()
}

/// The map reduced for area integration on a grid of resolution `n`: while it has at least twice the
/// 32·N columns that put 8 pixels across a texel, 2×2 blocks are averaged with solid-angle weights, so every
/// block keeps its power exactly (a sun stays as bright, placed within 1/8 texel). Returns (width, height,
/// RGB pixels, borrowed when the map needs no reduction).
fn reduce(env: &EnvMap, n: u32) -> (usize, usize, std::borrow::Cow<'_, [f32]>) {
    let (mut w, mut h) = (env.width() as usize, env.height() as usize);
    let mut px = std::borrow::Cow::Borrowed(env.pixels());
    let target = 32 * n as usize;
    while w >= 2 * target && w.is_multiple_of(2) && h.is_multiple_of(2) {
        let (w2, h2) = (w / 2, h / 2);
        let weight = |y: usize| {
            let (t0, t1) = (PI * y as f64 / h as f64, PI * (y + 1) as f64 / h as f64);
            ((t0 + t1) / 2.0).sin() * ((t1 - t0) / 2.0).sin()
        };
        let mut out = vec![0.0f32; w2 * h2 * 3];
        for y in 0..h2 {
            let (wa, wb) = (weight(2 * y), weight(2 * y + 1));
            for x in 0..w2 {
                for c in 0..3 {
                    let at = |yy: usize, xx: usize| px[(yy * w + xx) * 3 + c] as f64;
                    let top = at(2 * y, 2 * x) + at(2 * y, 2 * x + 1);
                    let bottom = at(2 * y + 1, 2 * x) + at(2 * y + 1, 2 * x + 1);
                    out[(y * w2 + x) * 3 + c] =
                        ((wa * top + wb * bottom) / (2.0 * (wa + wb))) as f32;
                }
            }
        }
        (w, h, px) = (w2, h2, std::borrow::Cow::Owned(out));
    }
    (w, h, px)
}

/// A point of a band's centre line on the grid: its face, its chart and face coordinates scaled to texels
/// (u·N, v·N).
#[derive(Clone, Copy)]
struct FacePoint {
    face: u8,
    /// A region over which (u, v) is continuous in the direction, so that texel edges between two points of one
    /// chart are found by interpolation: the face itself, except on the octahedral square, whose lower
    /// hemisphere folds out into the four corners of its one face (a circle of latitude below the equator jumps
    /// between corners where it crosses x = 0 or y = 0): there each quadrant of that hemisphere is a chart.
    chart: u8,
    u: f64,
    v: f64,
}

/// The chart of direction `d` on a face of `kind` (see [`FacePoint::chart`]).
fn chart(kind: GridKind, face: u8, d: DVec3) -> u8 {
    match kind {
        GridKind::Octahedral if d.z < 0.0 => 1 + u8::from(d.x < 0.0) + 2 * u8::from(d.y < 0.0),
        _ => face,
    }
}

/// The runs (texel, x₀, x₁) of one band's centre line, built left to right.
struct RunBuilder {
    runs: Vec<(u32, f64, f64)>,
    texel: u32,
    start: f64,
}

impl RunBuilder {
    /// The texel becomes `texel` at column `at` (a no-op if it already is).
    fn change(&mut self, texel: u32, at: f64) {
        if texel != self.texel {
            let at = at.max(self.start);
            if at > self.start {
                self.runs.push((self.texel, self.start, at));
            }
            (self.texel, self.start) = (texel, at);
        }
    }
}

/// The texels of one grid along the centre line (polar angle θ) of a band of a map `w` columns wide.
struct CentreLine<'a> {
    grid: &'a Grid,
    n: u32,
    w: f64,
    sin_theta: f64,
    cos_theta: f64,
}

impl CentreLine<'_> {
    fn point_at(&self, (sp, cp): (f64, f64)) -> FacePoint {
        let d = DVec3::new(self.sin_theta * cp, self.sin_theta * sp, self.cos_theta);
        let (face, uv) = self.grid.face_uv(d);
        let n = f64::from(self.n);
        FacePoint { face, chart: chart(self.grid.kind(), face, d), u: uv.x * n, v: uv.y * n }
    }

    /// The point at native column `x` (φ = (½ − x/w)·2π, the lat-long convention).
    fn point(&self, x: f64) -> FacePoint {
        self.point_at(((0.5 - x / self.w) * TAU).sin_cos())
    }

    /// ⌊c⌋ clamped to the face's cells.
    fn cell(&self, c: f64) -> u32 {
        // `as` truncates towards zero (= ⌊c⌋ for c ≥ 0) and maps NaN and negatives to 0, with no call to floor
        // (a library call on baseline x86-64).
        (c as u32).min(self.n - 1)
    }

    fn texel(&self, p: FacePoint) -> u32 {
        (u32::from(p.face) * self.n + self.cell(p.v)) * self.n + self.cell(p.u)
    }

    /// Adds the texel changes between columns `xa` (point `a`) and `xb` (point `b`) to `runs`.
    fn segment(
        &self,
        (xa, a): (f64, FacePoint),
        (xb, b): (f64, FacePoint),
        depth: u32,
        runs: &mut RunBuilder,
    ) {
        if a.chart != b.chart {
            if depth >= 4 || xb - xa < 1e-9 {
                return runs.change(self.texel(b), 0.5 * (xa + xb));
            }
            // Bisect for the seam (of faces or charts), to 2⁻⁴⁰ of the interval (so that a seam along a meridian is found at the same
            // column, to 1e-12 pixel, in every band, and their bands merge).
            let (mut lo, mut hi) = ((xa, a), (xb, b));
            for _ in 0..40 {
                let mid = 0.5 * (lo.0 + hi.0);
                let p = self.point(mid);
                if p.chart == a.chart {
                    lo = (mid, p);
                } else {
                    hi = (mid, p);
                }
            }
            self.segment((xa, a), lo, depth + 1, runs);
            runs.change(self.texel(hi.1), 0.5 * (lo.0 + hi.0));
            return self.segment(hi, (xb, b), depth + 1, runs);
        }
        // Crossings of texel edges in u and v, by linear interpolation of the face coordinates (on the stack
        // unless a pixel spans more than 16 texel edges, as on a map much coarser than the grid).
        let cells = [(a.u, b.u), (a.v, b.v)].map(|(ca, cb)| (ca, cb, self.cell(ca), self.cell(cb)));
        let count: usize = cells.iter().map(|c| c.2.abs_diff(c.3) as usize).sum();
        if count == 0 {
            return;
        }
        let (mut small, mut large) = ([0.0f64; 16], Vec::new());
        let ts: &mut [f64] = if count <= small.len() {
            &mut small[..count]
        } else {
            large.resize(count, 0.0);
            &mut large
        };
        let mut next = 0;
        for (ca, cb, ia, ib) in cells {
            for m in ia.min(ib) + 1..=ia.max(ib) {
                ts[next] = ((f64::from(m) - ca) / (cb - ca)).clamp(0.0, 1.0);
                next += 1;
            }
        }
        ts.sort_by(f64::total_cmp);
        for (i, &t) in ts.iter().enumerate() {
            let texel = match ts.get(i + 1) {
                // Between two crossings: the texel at the interpolated midpoint.
                Some(&next) => {
                    let m = 0.5 * (t + next);
                    let p = FacePoint {
                        face: a.face,
                        chart: a.chart,
                        u: a.u + m * (b.u - a.u),
                        v: a.v + m * (b.v - a.v),
                    };
                    self.texel(p)
                }
                None => self.texel(b),
            };
            runs.change(texel, xa + t * (xb - xa));
        }
    }

    /// The runs of the whole line, from column 0 to `w`, given sin φ, cos φ at every pixel edge.
    fn runs(&self, edges: &[(f64, f64)]) -> Vec<(u32, f64, f64)> {
        let mut a = self.point_at(edges[0]);
        let mut runs = RunBuilder { runs: Vec::new(), texel: self.texel(a), start: 0.0 };
        for (x, &edge) in edges.iter().enumerate().skip(1) {
            let b = self.point_at(edge);
            self.segment(((x - 1) as f64, a), (x as f64, b), 0, &mut runs);
            a = b;
        }
        let (texel, start) = (runs.texel, runs.start);
        runs.runs.push((texel, start, self.w));
        runs.runs
    }
}

/// Whether two bands' runs are the same texels with ends within `tolerance` pixels of each other.
fn close_runs(a: &[(u32, f64, f64)], b: &[(u32, f64, f64)], tolerance: f64) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(p, q)| p.0 == q.0 && (p.2 - q.2).abs() <= tolerance)
}

/// Consecutive bands merged into one table (see [`LatLongArea::new`]).
struct Group {
    /// The map rows with their summed solid angle per column.
    rows: Vec<(usize, f64)>,
    /// The first band, whose texels the group's runs are.
    first: usize,
    /// Σ of the bands' solid angles per column.
    omega: f64,
    /// Per run, Σ of the bands' solid angle per column times the run's end column.
    end_sums: Vec<f64>,
}

/// Bands with the same texels are merged where every run end agrees to this many pixels.
const MERGE_TOLERANCE: f64 = 1e-9;

impl LatLongArea {
    /// `None` if the map is not lat-long or its orientation is not a rotation about z.
    pub(super) fn new(grid: &Grid, env: &EnvMap) -> Option<LatLongArea> {
        if env.layout() != EnvLayout::LatLong {
            return None;
        }
        let beta = z_rotation(env)?;
        let (w, h, pixels) = reduce(env, six_face_n(grid));
        // Bands: the map's rows, cut at the grid's boundaries of constant latitude, each in sub_bands parts.
        let cuts = latitude_boundaries(grid);
        let row_height = PI / h as f64;
        let mut bands: Vec<(usize, f64, f64)> = Vec::new();
        for y in 0..h {
            let (r0, r1) = (PI * y as f64 / h as f64, PI * (y + 1) as f64 / h as f64);
            let mut edges = vec![r0];
            edges.extend(cuts.iter().copied().filter(|&c| c > r0 && c < r1));
            edges.push(r1);
            for e in edges.windows(2) {
                let parts = ((e[1] - e[0]) / row_height * sub_bands(grid.kind()) as f64)
                    .ceil()
                    .max(1.0) as usize;
                for p in 0..parts {
                    let t = |q: usize| e[0] + (e[1] - e[0]) * q as f64 / parts as f64;
                    bands.push((y, t(p), t(p + 1)));
                }
            }
        }
        let edges: Vec<(f64, f64)> =
            (0..=w).map(|x| ((0.5 - x as f64 / w as f64) * TAU).sin_cos()).collect();
        let band_runs: Vec<Vec<(u32, f64, f64)>> = bands
            .par_iter()
            .map(|&(_, t0, t1)| {
                let (sin_theta, cos_theta) = (0.5 * (t0 + t1)).sin_cos();
                let line = CentreLine { grid, n: grid.n(), w: w as f64, sin_theta, cos_theta };
                line.runs(&edges)
            })
            .collect();
        // Groups of consecutive bands with the same texels whose run ends agree to MERGE_TOLERANCE: the rows with
        // their solid angle per column, the first band, and the solid-angle-weighted sums of the run ends.
        let mut groups: Vec<Group> = Vec::new();
        for (b, &(y, t0, t1)) in bands.iter().enumerate() {
            let omega = band_omega(w, t0, t1);
            let runs = &band_runs[b];
            match groups.last_mut() {
                Some(g) if close_runs(&band_runs[g.first], runs, MERGE_TOLERANCE) => {
                    match g.rows.last_mut() {
                        Some((ly, lo)) if *ly == y => *lo += omega,
                        _ => g.rows.push((y, omega)),
                    }
                    g.omega += omega;
                    for (sum, r) in g.end_sums.iter_mut().zip(runs) {
                        *sum += omega * r.2;
                    }
                }
                _ => groups.push(Group {
                    rows: vec![(y, omega)],
                    first: b,
                    omega,
                    end_sums: runs.iter().map(|r| omega * r.2).collect(),
                }),
            }
        }
        // Tables: one per single-row group's row (shared), one per merged group.
        let stride = w + 1;
        let row_prefix = |y: usize, weight: f64, out: &mut [[f64; 3]]| {
            let mut acc = [0.0f64; 3];
            for x in 0..w {
                for c in 0..3 {
                    acc[c] += f64::from(pixels[(y * w + x) * 3 + c]);
                    out[x + 1][c] += weight * acc[c];
                }
            }
        };
        // Which rows (with weights) each table sums, in table order; filled in parallel below.
        let mut specs: Vec<&[(usize, f64)]> = Vec::new();
        let unit: Vec<[(usize, f64); 1]> = (0..h).map(|y| [(y, 1.0)]).collect();
        let mut row_table: Vec<Option<usize>> = vec![None; h];
        let mut frame_bands = Vec::with_capacity(groups.len());
        let mut runs: Vec<RunEnd> = Vec::new();
        let mut area = vec![0.0f64; grid.texel_count()];
        for g in &groups {
            let (total, rows) = (g.omega, &g.rows);
            let (table, weight) = match rows[..] {
                [(y, omega)] => {
                    let table = *row_table[y].get_or_insert_with(|| {
                        specs.push(&unit[y]);
                        specs.len() - 1
                    });
                    (table, omega)
                }
                _ => {
                    specs.push(rows);
                    (specs.len() - 1, 1.0)
                }
            };
            let base = table * stride;
            let start = runs.len();
            let mut x0 = 0.0;
            for (&(t, _, _), &sum) in band_runs[g.first].iter().zip(&g.end_sums) {
                // The last run ends at w exactly.
                let x1 = if runs.len() + 1 - start == band_runs[g.first].len() {
                    w as f64
                } else {
                    (sum / total).clamp(x0, w as f64)
                };
                area[t as usize] += total * (x1 - x0);
                let column = (x1 as u32).min(w as u32);
                runs.push(RunEnd {
                    texel: t,
                    column,
                    frac: (x1 - f64::from(column)).clamp(0.0, 1.0),
                });
                x0 = x1;
            }
            frame_bands.push(Band { base, weight, runs: start..runs.len() });
        }
        let mut tables = HugeBuffer::zeroed(specs.len() * stride);
        tables.par_chunks_mut(stride).zip(&specs).for_each(|(table, rows)| {
            for &(y, omega) in rows.iter() {
                row_prefix(y, omega, table);
            }
        });
        // Split the bands into chunks of about equal run counts.
        let chunks = std::array::from_fn(|c| {
            let at = |c: usize| {
                frame_bands.partition_point(|b| b.runs.start < runs.len() * c / FRAME_CHUNKS)
            };
            at(c)..if c + 1 == FRAME_CHUNKS { frame_bands.len() } else { at(c + 1) }
        });
        let mut inv_area = vec![0.0; area.len()];
        let mut point_texels = Vec::new();
        for (t, &a) in area.iter().enumerate() {
            if a > 0.0 {
                inv_area[t] = 1.0 / a;
            } else {
                point_texels.push((t as u32, grid.texel_center(t)));
            }
        }
        Some(LatLongArea {
            w,
            beta,
            tables,
            bands: frame_bands,
            runs,
            chunks,
            inv_area,
            point_texels,
            other: Accumulator::default(),
        })
    }

    pub(super) fn cost(&self) -> super::AreaCost {
        super::AreaCost {
            lookups: self.runs.len() + self.bands.len(),
            bands: self.bands.len(),
            table_bytes: std::mem::size_of_val(&self.tables[..]),
        }
    }

    /// The texels' radiance at `rotation` into `out`; `env` is the map, needed (and `Some`) only when some texels
    /// hold no pixel and are point-sampled.
    pub(super) fn sample(&self, env: Option<&EnvMap>, rotation: f64, out: &mut [[f64; 3]]) {
        let w = self.w;
        let wf = w as f64;
        let turns = (rotation + self.beta) / TAU;
        let mut s = (turns - turns.floor()) * wf;
        if s >= wf {
            s -= wf;
        }
        let k = (s as usize).min(w - 1);
        let f = s - k as f64;
        let tables = &self.tables[..];
        // The periodic prefix integral of `band`'s table at native column `column + frac + s` (< 2w since
        // column + frac ≤ w and s < w, so that after one wrap the entry is below w).
        let integral = |band: &Band, column: usize, frac: f64| -> [f64; 3] {
            let (mut i, mut r) = (column + k, frac + f);
            if r >= 1.0 {
                (i, r) = (i + 1, r - 1.0);
            }
            let wrap = i >= w;
            if wrap {
                i -= w;
            }
            let (p, q) = (tables[band.base + i], tables[band.base + i + 1]);
            let total = if wrap { tables[band.base + w] } else { [0.0; 3] };
            std::array::from_fn(|c| p[c] + r * (q[c] - p[c]) + total[c])
        };
        let chunk = |bands: &[Band], acc: &mut [[f64; 3]]| {
            for band in bands {
                let mut a = integral(band, 0, 0.0);
                let runs = &self.runs[band.runs.clone()];
                for (j, end) in runs.iter().enumerate() {
                    if let Some(ahead) = runs.get(j + PREFETCH_RUNS) {
                        let i = ahead.column as usize + k;
                        let i = if i >= w { i - w } else { i };
                        iai_io::prefetch_line(&tables[band.base + i]);
                    }
                    let b = integral(band, end.column as usize, end.frac);
                    let o = &mut acc[end.texel as usize];
                    for c in 0..3 {
                        o[c] += band.weight * (b[c] - a[c]);
                    }
                    a = b;
                }
            }
        };
        let mut kept = self.other.0.try_lock().ok();
        let mut own = Vec::new();
        let other = kept.as_deref_mut().unwrap_or(&mut own);
        other.clear();
        other.resize(out.len(), [0.0; 3]);
        out.fill([0.0; 3]);
        let [first, second] = &self.chunks;
        rayon::join(
            || chunk(&self.bands[first.clone()], out),
            || chunk(&self.bands[second.clone()], other),
        );
        for ((o, p), &inv) in out.iter_mut().zip(other.iter()).zip(&self.inv_area) {
            *o = std::array::from_fn(|c| (o[c] + p[c]) * inv);
        }
        debug_assert!(env.is_some() || self.point_texels.is_empty(), "point texels need the map");
        let (sr, cr) = (-rotation).sin_cos();
        if let Some(env) = env {
            for &(t, d) in &self.point_texels {
                let r = rotate_z(d, sr, cr);
                out[t as usize] = env.radiance(r.to_array()).map(f64::from);
            }
        }
    }
}

#[cfg(test)]
impl LatLongArea {
    /// The number of runs of each texel, i.e. the prefix lookups a frame spends on it.
    pub(super) fn runs_per_texel(&self) -> Vec<u32> {
        let mut count = vec![0u32; self.inv_area.len()];
        for e in &self.runs {
            count[e.texel as usize] += 1;
        }
        count
    }
}
