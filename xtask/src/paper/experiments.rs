//! The measurements: lighting errors (Fig. 13), image errors against the controls (Figs. 14, 15, the selection
//! schemes and the brute-force floor), and run times (the Pareto plot).

use std::time::Instant;

use anyhow::Context;
use capture::{ControlDataset, LightingData};
use iai_io::{EnvMap, IaiReader, LmapReader};
use ndarray::{Array2, s};
use rayon::prelude::*;
use relight::metrics::{image_error, lighting_error, lighting_error_dense};
use relight::{
    DenseSet, Grid, LightingBasis, Priority, Progress, Projector, Renderer, Selector, SphereGrid,
    Term, TermOrder, Weighting, brute_force_into, quadrature_weights,
};

use super::config::{PARETO_COUNTS, PaperConfig};
use super::lightmaps::LmapFile;
use super::method::Method;
use super::samples::{AREA, Choice, Key, Metric, Sample, Timing, median};

/// A lighting sequence with its map decoded once.
pub(crate) struct DecodedLighting<'a> {
    /// The definition.
    pub(crate) data: &'a LightingData,
    /// The map (identity orientation; frames are rotations of it).
    pub(crate) map: EnvMap,
}

impl DecodedLighting<'_> {
    /// The name (`grace`, `stpeter`, …).
    pub(crate) fn name(&self) -> &str {
        self.data.name()
    }
}

/// Fig. 13: eq. 15 for IsoSW and CSW (area-weighted and magnitude selection) and SH, on each grid's samples and
/// on the dense set, for every count of the configuration (and M, whose dense error is the grid's floor), over
/// the lighting frames of each sequence. Lighting only: no scene is involved.
///
/// # Errors
/// Projection or metric errors (non-finite radiance).
pub(crate) fn lighting_errors(
    cfg: &PaperConfig,
    sequences: &[DecodedLighting<'_>],
) -> anyhow::Result<Vec<Sample>> {
    let n = cfg.n;
    let dense = DenseSet::fibonacci(cfg.dense_lighting)?;
    let mut out = Vec::new();
    for method in Method::LIGHTMAPS {
        let Some(basis) = method.lighting_basis(n, cfg.sh_order)? else { continue };
        let dense = dense.clone().with_grid(&basis.grid());
        let m = basis.coefficient_count();
        for seq in sequences {
            let projector = Projector::new(&basis, &seq.map, cfg.sampling)?;
            let transform = projector.transform();
            let frames = PaperConfig::frames(seq.data.frames(), cfg.lighting_frame_stride);
            let schemes: Vec<Choice> = if method == Method::Sh {
                vec![Choice::Degree]
            } else {
                vec![AREA, Choice::Scheme(Priority::Magnitude)]
            };
            let mut counts = match method {
                Method::Sh => cfg.sh_counts(),
                _ => cfg.counts_below(m),
            };
            counts.push(m);
            counts.dedup();
            let centers = basis.grid().centers();
            let per_frame: Vec<anyhow::Result<Vec<Sample>>> = frames
                .par_iter()
                .map(|&t| {
                    let angle = seq.data.angle_rad(t);
                    let lighting = projector.project(angle)?;
                    let mut reference = vec![[0.0; 3]; dense.len()];
                    dense.sample_env(&seq.map, angle, &mut reference)?;
                    let mut samples = Vec::new();
                    let key = |choice, metric| Key::new("", seq.name(), method, n, choice, metric);
                    if let Some(sh) = transform.sh_basis() {
                        // One pass per point for every count: the SH series' partial sums by degree.
                        let mu = lighting.coefficients();
                        let on_grid = sh_errors(sh, mu, &counts, &centers, lighting.radiance());
                        let on_dense = sh_errors(sh, mu, &counts, dense.dirs(), &reference);
                        for ((&c, g), d) in counts.iter().zip(on_grid).zip(on_dense) {
                            let (grid_key, dense_key) = (
                                key(Choice::Degree, Metric::LightingGrid),
                                key(Choice::Degree, Metric::LightingDense),
                            );
                            samples.push(Sample { key: grid_key, count: c, frame: t, value: g });
                            samples.push(Sample { key: dense_key, count: c, frame: t, value: d });
                        }
                        return Ok(samples);
                    }
                    for &choice in &schemes {
                        let Choice::Scheme(priority) = choice else { continue };
                        let mut selector = Selector::new(priority, transform.areas())?
                            .with_order(TermOrder::Priority);
                        let terms = selector.select(lighting.coefficients(), m)?;
                        for &c in &counts {
                            let terms = &terms[..c.min(terms.len())];
                            let grid_error = lighting_error(transform, &lighting, terms)?;
                            samples.push(Sample {
                                key: key(choice, Metric::LightingGrid),
                                count: c,
                                frame: t,
                                value: grid_error,
                            });
                            let dense_error =
                                lighting_error_dense(transform, terms, &dense, &reference)?;
                            samples.push(Sample {
                                key: key(choice, Metric::LightingDense),
                                count: c,
                                frame: t,
                                value: dense_error,
                            });
                        }
                    }
                    Ok(samples)
                })
                .collect();
            for s in per_frame {
                out.extend(s?);
            }
        }
    }
    Ok(out)
}

/// Eq. 15 of the SH series truncated at each of the ascending `counts` (prefixes of k = l² + l + m), at the
/// directions `points` against `reference`: the same sums as [`lighting_error`] of the prefix terms, with each
/// point's basis evaluated once for all counts.
pub(crate) fn sh_errors(
    sh: &relight::ShBasis,
    mu: &[[f32; 3]],
    counts: &[usize],
    points: &[glam::DVec3],
    reference: &[[f64; 3]],
) -> Vec<f64> {
    let mut y = vec![0.0; sh.len()];
    let mut num = vec![0.0; counts.len()];
    let mut den = 0.0;
    for (&d, r) in points.iter().zip(reference) {
        sh.eval(d, &mut y);
        let mut acc = [0.0f64; 3];
        let mut done = 0;
        for (ci, &c) in counts.iter().enumerate() {
            for k in done..c.min(mu.len()) {
                for (a, w) in acc.iter_mut().zip(mu[k]) {
                    *a += f64::from(w) * y[k];
                }
            }
            done = done.max(c.min(mu.len()));
            num[ci] += (0..3).map(|ch| (acc[ch] - r[ch]).powi(2)).sum::<f64>();
        }
        den += r.iter().map(|v| v * v).sum::<f64>();
    }
    num.into_iter().map(|v| if den > 0.0 { v / den } else { 0.0 }).collect()
}

/// The control frames of one scene under one sequence, loaded once (covered pixels × 3).
pub(crate) struct Controls {
    /// The lighting.
    pub(crate) lighting: String,
    /// (frame, image).
    pub(crate) frames: Vec<(usize, Vec<f32>)>,
}

impl Controls {
    /// Loads `frames` of `lighting` from `control`.
    ///
    /// # Errors
    /// If a frame is missing or unreadable.
    pub(crate) fn load(
        control: &ControlDataset,
        lighting: &str,
        frames: &[usize],
    ) -> anyhow::Result<Self> {
        let frames = frames
            .iter()
            .map(|&t| Ok((t, control.load_frame(lighting, t)?)))
            .collect::<anyhow::Result<Vec<_>>>()?;
        Ok(Controls { lighting: lighting.to_owned(), frames })
    }
}

/// Which variant of the image-error experiment [`image_errors`] runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ImageRun {
    /// The configured sampling, every scheme (area-weighted only at the fine N), [`Metric::Image`].
    Main,
    /// The paper's point sampling at texel centres, area-weighted only, [`Metric::ImagePoint`].
    PointSampling,
}

/// Brute-force images of one lightmap set, kept for the triangulation of the control's error: (lighting, frame,
/// covered pixels × 3).
pub(crate) type BruteImages = Vec<(String, usize, Vec<f32>)>;

/// The most terms [`render_released`] renders between releases of a memory map's pages.
///
/// A mapped set's pages stay resident until released, and a read fault maps more than the page it reads: the
/// kernel's fault-around maps the 64 KiB around it, and a file in large page-cache folios (ext4 on recent Linux)
/// maps the whole folio, up to 2 MiB (measured: 1.1 MB a touch on average on this project's machine). With the
/// default 1,024-pixel blocks stored tile-major, a lightmap's blocks (6 KB each at 256²) lie in different
/// folios, so a term makes tens of MB resident: 16 terms bound that to under a GB.
pub(crate) const RELEASE_TERMS: usize = 16;

/// [`Renderer::render_into`] of `terms` into `out` in pieces of at most [`RELEASE_TERMS`] terms, summed in order
/// into `out`, with `lmap`'s pages released after each piece (for an in-memory reader the release is a no-op).
/// Up to [`RELEASE_TERMS`] terms the image is `render_into`'s bit for bit; beyond, the pieces' images are added
/// in f32.
///
/// # Errors
/// Render errors, or a map's pages that cannot be released.
pub(crate) fn render_released(
    renderer: &Renderer<'_>,
    lmap: &LmapReader,
    terms: &[Term],
    out: &mut [f32],
) -> anyhow::Result<()> {
    let mut pieces = terms.chunks(RELEASE_TERMS);
    renderer.render_into(pieces.next().unwrap_or(&[]), out)?;
    lmap.release_resident()?;
    let mut piece_image = Vec::new();
    for piece in pieces {
        piece_image.resize(out.len(), 0.0);
        renderer.render_into(piece, &mut piece_image)?;
        out.iter_mut().zip(&piece_image).for_each(|(o, p)| *o += p);
        lmap.release_resident()?;
    }
    Ok(())
}

/// Figs. 14 and 15, the selection schemes and the floor: eq. 16 of one lightmap set against the controls, at
/// every count (rendered incrementally: the top M′ of a priority list is a prefix of the top M″), for every
/// scheme (all three at the main N, area-weighted at the fine N and with point sampling; SH by degree), and brute
/// force (every coefficient, one GEMM over all lightmaps and frames) for the Haar sets, whose images are returned
/// too (for [`triangulate`]; empty for SH and point sampling). Reports frames done to `progress`.
///
/// # Errors
/// Render, read or metric errors.
pub(crate) fn image_errors(
    cfg: &PaperConfig,
    file: &LmapFile,
    lmap: &LmapReader,
    sequences: &[DecodedLighting<'_>],
    controls: &[Controls],
    run: ImageRun,
    progress: &mut dyn Progress,
) -> anyhow::Result<(Vec<Sample>, BruteImages)> {
    let (sampling, metric) = match run {
        ImageRun::Main => (cfg.sampling, Metric::Image),
        ImageRun::PointSampling => (relight::Sampling::Point, Metric::ImagePoint),
    };
    let method = file.method;
    let m = lmap.lightmap_count();
    let renderer = Renderer::new(lmap);
    let len = renderer.output_len();
    let zero: Vec<bool> = lmap.coefficients().iter().map(|r| r.is_zero()).collect();
    let fine = file.n() != cfg.n;
    let schemes: Vec<Choice> = match method {
        Method::Sh => vec![Choice::Degree],
        Method::Pca | Method::Cpca => vec![Choice::Rank],
        _ if !fine && run == ImageRun::Main => {
            Priority::ALL.iter().map(|&p| Choice::Scheme(p)).collect()
        }
        _ => vec![AREA],
    };
    let counts = match method {
        Method::Sh => cfg.sh_counts(),
        Method::Pca | Method::Cpca => cfg.pca_counts(m),
        _ => cfg.counts_below(m),
    };
    // The frames measured per sequence: every control frame at the main N, every `fine_frame_stride`-th at the
    // fine N.
    let measured = |ctrl: &Controls| -> Vec<usize> {
        (0..ctrl.frames.len())
            .filter(|&i| !fine || ctrl.frames[i].0.is_multiple_of(cfg.fine_frame_stride.max(1)))
            .collect()
    };
    let total: usize = sequences
        .iter()
        .filter_map(|seq| controls.iter().find(|c| c.lighting == seq.name()))
        .map(|c| measured(c).len())
        .sum();
    progress.start(total as u64);
    let max_count = counts.last().copied().unwrap_or(0);
    let mut out = Vec::new();
    let mut brute_images = BruteImages::new();
    let (mut accum, mut delta) = (vec![0.0f32; len], vec![0.0f32; len]);
    for seq in sequences {
        let Some(ctrl) = controls.iter().find(|c| c.lighting == seq.name()) else { continue };
        let projector = Projector::for_lmap(lmap.header(), &seq.map, sampling)?;
        let mut lighting = projector.new_lighting();
        let mut all_coefficients = Vec::new();
        let frames: Vec<&(usize, Vec<f32>)> =
            measured(ctrl).into_iter().map(|i| &ctrl.frames[i]).collect();
        for (t, control) in frames.iter().map(|f| (&f.0, &f.1)) {
            projector.project_into(seq.data.angle_rad(*t), &mut lighting)?;
            if method.is_wavelet() {
                all_coefficients.push(lighting.coefficients().to_vec());
            }
            for &choice in &schemes {
                let terms: Vec<Term> = match choice {
                    Choice::Scheme(priority) => {
                        let mut selector =
                            Selector::for_lmap(priority, lmap).with_order(TermOrder::Priority);
                        if cfg.skip_zero_lightmaps {
                            selector = selector.skipping(&zero);
                        }
                        selector.select(lighting.coefficients(), max_count)?
                    }
                    _ => lighting.all_terms(),
                };
                accum.fill(0.0);
                let mut done = 0;
                for &c in &counts {
                    let end = c.min(terms.len());
                    if end > done {
                        render_released(&renderer, lmap, &terms[done..end], &mut delta)?;
                        accum.iter_mut().zip(&delta).for_each(|(a, d)| *a += d);
                        done = end;
                    }
                    let key = Key::new(&file.scene, seq.name(), method, file.n(), choice, metric);
                    let value = image_error(&accum, control)?;
                    out.push(Sample { key, count: c, frame: *t, value });
                }
            }
            progress.advance(1);
        }
        if method.is_wavelet() {
            let images = full_renders(lmap, &all_coefficients)?;
            for ((t, control), image) in frames.iter().map(|f| (&f.0, &f.1)).zip(images) {
                let key = Key::new(&file.scene, seq.name(), method, file.n(), Choice::All, metric);
                out.push(Sample { key, count: m, frame: *t, value: image_error(&image, control)? });
                if run == ImageRun::Main {
                    brute_images.push((seq.name().to_owned(), *t, image));
                }
            }
        }
    }
    progress.finish();
    Ok((out, brute_images))
}

/// Image side of the control-convergence check, in pixels (at most the run's).
pub(crate) const CONVERGENCE_RESOLUTION: u32 = 32;

/// Frames of each lighting sequence in the control-convergence check (spread evenly over the sequence).
pub(crate) const CONVERGENCE_FRAMES: usize = 4;

/// The control-convergence check (issues 14 and 19): each scene's uniform control at D directions (the run's
/// D), 4D and 16D, and the run's importance-sampled control if it has one, at [`CONVERGENCE_RESOLUTION`]²
/// pixels, lit by [`CONVERGENCE_FRAMES`] frames of each lighting sequence; eq. 16 of the D and 4D controls
/// against the 16D one ([`Metric::ControlConvergence`], count 1 and 4) and of the importance-sampled one
/// ([`Metric::ControlConvergenceImportance`], count its number of directions).
///
/// # Errors
/// Capture errors.
pub(crate) fn control_convergence(
    cfg: &PaperConfig,
    bars: capture::Bars,
) -> anyhow::Result<Vec<Sample>> {
    let resolution = CONVERGENCE_RESOLUTION.min(cfg.capture.resolution);
    // Each sequence thinned to its checked frames: frame j of the thinned one is frame j·stride of the run's.
    let mut seqs = Vec::new();
    for name in super::config::SEQUENCES {
        let Some(l) = cfg.capture.lightings.iter().find(|l| l.name == name) else { continue };
        let frames = CONVERGENCE_FRAMES.min(l.frames).max(1);
        let stride = (l.frames / frames).max(1);
        seqs.push((
            stride,
            capture::Sequence {
                name: l.name.clone(),
                env: l.env.clone(),
                frames,
                step_deg: l.step_deg * stride as f64,
            },
        ));
    }
    let sequences: Vec<capture::Sequence> = seqs.iter().map(|s| s.1.clone()).collect();
    let mut out = Vec::new();
    for spec in &cfg.capture.controls {
        let mut controls =
            vec![(spec.dense, None), (4 * spec.dense, None), (16 * spec.dense, None)];
        if let Some(importance) = spec.importance {
            controls.push((spec.dense, Some(importance)));
        }
        let (scene, images) = capture::convergence_controls(
            &cfg.capture,
            &spec.scene,
            resolution,
            &controls,
            &sequences,
            bars,
        )?;
        let reference = &images[2].0;
        let mut sets = vec![
            (Metric::ControlConvergence, 1, &images[0].0),
            (Metric::ControlConvergence, 4, &images[1].0),
        ];
        if let Some((set, directions)) = images.get(3) {
            sets.push((Metric::ControlConvergenceImportance, *directions, set));
        }
        for (metric, k, set) in sets {
            let mut index = 0;
            for (stride, seq) in &seqs {
                for j in 0..seq.frames {
                    let key =
                        Key::new(&scene, &seq.name, Method::BruteForce, cfg.n, Choice::All, metric);
                    let value = image_error(&set[index], &reference[index])?;
                    out.push(Sample { key, count: k, frame: j * stride, value });
                    index += 1;
                }
            }
        }
    }
    Ok(out)
}

/// The control's own squared error c² in eq. 16's form (relative to Σ C²), estimated by triangulation from
/// the brute-force images `a` and `b` of two grids and the control `c`: if the three errors are independent,
/// e(A, C) + e(B, C) − e(A, B) = 2c². Negative or near-zero values mean the grids' errors are correlated or the
/// control's error is below what the pair can resolve.
///
/// # Errors
/// Different lengths or non-finite values.
pub(crate) fn control_error(a: &[f32], b: &[f32], c: &[f32]) -> anyhow::Result<f64> {
    let (e_ac, e_bc) = (image_error(a, c)?, image_error(b, c)?);
    let den: f64 = c.iter().map(|&v| f64::from(v).powi(2)).sum();
    let num: f64 = a.iter().zip(b).map(|(&x, &y)| (f64::from(x) - f64::from(y)).powi(2)).sum();
    let e_ab = if den > 0.0 { num / den } else { 0.0 };
    Ok(0.5 * (e_ac + e_bc - e_ab))
}

/// The triangulation check of the controls (issue 19) for one scene: per lighting frame measured by both sets
/// of a pair, [`control_error`] of the isocube and cube-map sets at the same N ([`Metric::ControlByGrids`]) and
/// of one grid's sets at N and 2N ([`Metric::ControlByResolution`], keyed by the coarser N). `sets` holds each
/// Haar set's (method, N, brute-force images).
///
/// # Errors
/// Mismatched images.
pub(crate) fn triangulate(
    scene: &str,
    sets: &[(Method, u32, BruteImages)],
    controls: &[Controls],
) -> anyhow::Result<Vec<Sample>> {
    let find = |method: Method, n: u32| sets.iter().find(|s| (s.0, s.1) == (method, n));
    let mut out = Vec::new();
    let mut pair = |a: &BruteImages, b: &BruteImages, key: &dyn Fn(&str) -> Key, count: usize| {
        for (lighting, t, ia) in a {
            let Some((_, _, ib)) = b.iter().find(|(l, u, _)| (l, u) == (lighting, t)) else {
                continue;
            };
            let Some(ctrl) = controls.iter().find(|c| &c.lighting == lighting) else { continue };
            let Some((_, control)) = ctrl.frames.iter().find(|(u, _)| u == t) else { continue };
            let value = control_error(ia, ib, control)?;
            out.push(Sample { key: key(lighting), count, frame: *t, value });
        }
        anyhow::Ok(())
    };
    for &(method, n, ref images) in sets {
        let count = 6 * (n as usize).pow(2);
        if let (Method::IsoSw, Some((_, _, cube))) = (method, find(Method::Csw, n)) {
            let key = |l: &str| {
                Key::new(scene, l, Method::BruteForce, n, Choice::All, Metric::ControlByGrids)
            };
            pair(images, cube, &key, count)?;
        }
        if let Some((_, _, fine)) = find(method, 2 * n) {
            let key =
                |l: &str| Key::new(scene, l, method, n, Choice::All, Metric::ControlByResolution);
            pair(images, fine, &key, count)?;
        }
    }
    Ok(out)
}

/// Σₖ λₖ μₖ(t) over every lightmap k for every frame t at once (= brute force, eq. 3, by the exactness of the
/// full-coefficient relight): per block of lightmaps and channel, one f64 GEMM (frames × lightmaps) ·
/// (lightmaps × pixels). Returns covered pixels × 3 per frame. A memory-mapped `lmap`'s pages are released after
/// each block of lightmaps.
///
/// # Errors
/// If a lightmap cannot be read or a map's pages released.
pub(crate) fn full_renders(
    lmap: &LmapReader,
    coefficients: &[Vec<[f32; 3]>],
) -> anyhow::Result<Vec<Vec<f32>>> {
    const BLOCK: usize = 128;
    let (m, p, ch) = (lmap.lightmap_count(), lmap.covered_pixels(), lmap.channels());
    let frames = coefficients.len();
    let mut acc: Vec<Array2<f64>> = (0..3).map(|_| Array2::zeros((frames, p))).collect();
    let mut buf = vec![0.0f32; p * ch];
    let mut lambda = Array2::<f64>::zeros((BLOCK, p * ch));
    for k0 in (0..m).step_by(BLOCK) {
        let b = BLOCK.min(m - k0);
        for j in 0..b {
            lmap.read_lightmap_into(k0 + j, &mut buf)?;
            lambda.row_mut(j).iter_mut().zip(&buf).for_each(|(d, &v)| *d = f64::from(v));
        }
        for (c, acc) in acc.iter_mut().enumerate() {
            let stored = if ch == 1 { 0 } else { c };
            let lam = lambda.slice(s![..b, stored..;ch]);
            let mu =
                Array2::from_shape_fn((frames, b), |(t, j)| f64::from(coefficients[t][k0 + j][c]));
            ndarray::linalg::general_mat_mul(1.0, &mu, &lam, 1.0, acc);
        }
        // Every lightmap is read once: a memory map's pages are released block by block, so the resident set
        // stays at one block of lightmaps whatever the set's size.
        lmap.release_resident()?;
    }
    Ok((0..frames).map(|t| (0..p * 3).map(|i| acc[i % 3][[t, i / 3]] as f32).collect()).collect())
}

/// How many timed frames share one [`timing_copy`] of a Haar set.
pub(crate) const TIMING_GROUP: usize = 4;

/// The run-time experiment for one lightmap set under one sequence: the median time per frame of the
/// `Relighter`'s steps (projection, selection, render) at each count of [`PARETO_COUNTS`] below M, over
/// `timing_frames` frames spread over the sequence, each timed after an untimed run of the same frame; SH by
/// degree prefix at the SH counts nearest to them, projecting only that prefix's degrees; PCA at each of those
/// counts K' ≤ K by its first K' components, projected by the truncated transform (K' dot products of length M:
/// a frame pays for what a K'-component set would do).
///
/// Frames are rendered from memory, as a viewer holding the set would, but from a copy of the set that holds only
/// the lightmaps read by the frames of one group of [`TIMING_GROUP`] ([`timing_copy`]: their blocks byte for
/// byte, every other lightmap zero), so that the run's resident set is those lightmaps rather than the whole
/// set (the frames of a whole sequence at M′ = 1,000 read most of an N = 64 set). The Haar frames select with the
/// full set's selector (its priorities and its zero-lightmap mask), so they select the same terms and render the
/// same blocks as from the set itself.
///
/// # Errors
/// Relighter, read or write errors.
pub(crate) fn time_lmap(
    cfg: &PaperConfig,
    file: &LmapFile,
    lmap: &LmapReader,
    seq: &DecodedLighting<'_>,
) -> anyhow::Result<Vec<Timing>> {
    let method = file.method;
    let m = lmap.lightmap_count();
    let frames = PaperConfig::spread_frames(seq.data.frames(), cfg.timing_frames);
    let mut out = Vec::new();
    let counts: Vec<usize> = match method {
        Method::Sh => {
            let sh = cfg.sh_counts();
            let mut v: Vec<usize> = PARETO_COUNTS
                .iter()
                .filter_map(|&c| sh.iter().copied().filter(|&s| s <= c).max())
                .collect();
            v.dedup();
            v
        }
        Method::Pca | Method::Cpca => PARETO_COUNTS.iter().copied().filter(|&c| c <= m).collect(),
        _ => PARETO_COUNTS.iter().copied().filter(|&c| c < m).collect(),
    };
    let max_count = counts.iter().copied().max().unwrap_or(0);
    // The environment's sampling tables depend only on the grid: prepared once for every count.
    let projector = Projector::for_lmap(lmap.header(), &seq.map, cfg.sampling)?;
    // Made from the full set, so a copy's zero lightmaps are not skipped for being zero there.
    let mut selector = area_selector(cfg, lmap);
    let haar = !(method == Method::Sh || method.is_pca());
    // SH and PCA frames read the first `max_count` lightmaps whatever the lighting: one copy for every frame.
    let groups: Vec<&[usize]> =
        if haar { frames.chunks(TIMING_GROUP).collect() } else { vec![&frames[..]] };
    let copy_path = cfg.lmap_dir.join(format!(".timing-{}.lmap", std::process::id()));
    let mut times: Vec<(Vec<f64>, Vec<f64>)> = vec![(Vec::new(), Vec::new()); counts.len()];
    let mut frame = Vec::new();
    let (mut lighting, mut terms) = (projector.new_lighting(), Vec::new());
    for group in groups {
        // What the group's frames read: the top `max_count` terms of each (the top M′ of every smaller count
        // are among them), or the first `max_count` lightmaps for SH and PCA.
        let mut keep = vec![false; m];
        if haar {
            for &t in group {
                projector.project_into(seq.data.angle_rad(t), &mut lighting)?;
                selector.select_into(lighting.coefficients(), max_count, &mut terms)?;
                terms.iter().for_each(|term| keep[term.k as usize] = true);
            }
        } else {
            keep.iter_mut().take(max_count).for_each(|k| *k = true);
        }
        let copy = timing_copy(lmap, &keep, &file.options.write, &copy_path)?;
        let renderer = Renderer::new(&copy);
        frame.resize(renderer.output_len(), 0.0);
        for (&count, (totals, renders)) in counts.iter().zip(&mut times) {
            if haar {
                for &t in group {
                    time_twice(totals, renders, || {
                        let t0 = Instant::now();
                        projector.project_into(seq.data.angle_rad(t), &mut lighting)?;
                        selector.select_into(lighting.coefficients(), count, &mut terms)?;
                        let t1 = Instant::now();
                        renderer.render_into(&terms, &mut frame)?;
                        Ok((t0, t1, Instant::now()))
                    })?;
                }
            } else {
                // A frame of K' terms projects only those: PCA by its first K' light vectors, SH up to the
                // degree l with (l + 1)² = K' (the same first coefficients as the set's full degree, on its
                // quadrature).
                let transform = match *projector.transform().basis() {
                    LightingBasis::Sh { quadrature, .. } => {
                        let order = (count as f64).sqrt().round() as u32 - 1;
                        relight::LightingTransform::new(&LightingBasis::Sh { order, quadrature })?
                    }
                    _ => projector.transform().truncated(count)?,
                };
                let projector = Projector::from_transform(transform, &seq.map, cfg.sampling)?;
                let mut lighting = projector.new_lighting();
                for &t in group {
                    time_twice(totals, renders, || {
                        let t0 = Instant::now();
                        projector.project_into(seq.data.angle_rad(t), &mut lighting)?;
                        let terms = &lighting.all_terms()[..count];
                        let t1 = Instant::now();
                        renderer.render_into(terms, &mut frame)?;
                        Ok((t0, t1, Instant::now()))
                    })?;
                }
            }
        }
    }
    for (count, (mut totals, mut renders)) in counts.into_iter().zip(times) {
        out.push(Timing {
            scene: file.scene.clone(),
            lighting: seq.name().to_owned(),
            method,
            grid: file.grid.kind(),
            n: file.n(),
            count,
            frames: totals.len(),
            total_ms: median(&mut totals),
            render_ms: median(&mut renders),
        });
    }
    Ok(out)
}

/// Runs one timed frame twice and records the second run (the first makes its data resident): `frame` returns
/// its start, the end of its projection and selection, and the end of its render; the total and render
/// milliseconds go into `totals` and `renders`.
fn time_twice(
    totals: &mut Vec<f64>,
    renders: &mut Vec<f64>,
    mut frame: impl FnMut() -> anyhow::Result<(Instant, Instant, Instant)>,
) -> anyhow::Result<()> {
    frame()?;
    let (t0, t1, t2) = frame()?;
    totals.push((t2 - t0).as_secs_f64() * 1e3);
    renders.push((t2 - t1).as_secs_f64() * 1e3);
    Ok(())
}

/// The `Relighter`'s selector for the run's settings (as `RelighterBuilder::build` makes it): area priority over
/// `lmap`'s coefficients, skipping its all-zero lightmaps when the run does.
pub(crate) fn area_selector(cfg: &PaperConfig, lmap: &LmapReader) -> Selector {
    let selector = Selector::for_lmap(Priority::Area, lmap);
    if !cfg.skip_zero_lightmaps {
        return selector;
    }
    let zero: Vec<bool> = lmap.coefficients().iter().map(|r| r.is_zero()).collect();
    selector.skipping(&zero)
}

/// A copy of `lmap` in memory that holds the lightmaps marked in `keep` and zeros for every other: the same
/// header (bases, areas, metadata, light vectors), the kept lightmaps' blocks decoded and written again with the
/// set's own write options `write` (lossless for the f32 and f16 codecs, which re-encode their own values to
/// the same bytes; quantized sets are refused), through a file at `path` that is removed once read. `lmap`'s
/// pages are released block by block.
///
/// # Errors
/// A quantized set, read, write or verification errors.
pub(crate) fn timing_copy(
    lmap: &LmapReader,
    keep: &[bool],
    write: &iai_io::LmapWriteOptions,
    path: &std::path::Path,
) -> anyhow::Result<LmapReader> {
    anyhow::ensure!(
        matches!(write.codec, iai_io::Codec::F32 | iai_io::Codec::F16),
        "a timing copy re-encodes blocks, which only the f32 and f16 codecs do losslessly"
    );
    let (m, c) = (lmap.lightmap_count(), lmap.channels());
    let mut writer = iai_io::LmapWriter::create(path, lmap.header(), write)?;
    let mut values = Vec::new();
    for b in 0..lmap.block_count() {
        values.resize(lmap.block_range(b).len() * c, 0.0);
        for (k, &kept) in keep.iter().enumerate().take(m) {
            if kept {
                lmap.block(k, b).decode_into(&mut values);
            } else {
                values.fill(0.0);
            }
            writer.write_block(k, b, &values)?;
        }
        lmap.release_resident()?;
    }
    writer.finish()?;
    let copy = LmapReader::open(path).with_context(|| format!("reading {}", path.display()));
    std::fs::remove_file(path).with_context(|| format!("removing {}", path.display()))?;
    copy
}

/// Brute force (eq. 3 over every light of the IAI's grid, [`relight::brute_force_into`]) timed over
/// `brute_timing_frames` frames: median total (grid sampling + eq. 3) and eq. 3 alone.
///
/// The `.iai` is read as `relight brute` reads it, by positioned reads in bounded buffers
/// (`IaiReader::open_streaming`), so memory stays bounded at any scale; the file has just been verified and
/// captured, so its pages are normally in the page cache and a frame times the sum, not the disk.
///
/// # Errors
/// If the IAI cannot be read or relit.
pub(crate) fn time_brute(
    cfg: &PaperConfig,
    file: &LmapFile,
    seq: &DecodedLighting<'_>,
) -> anyhow::Result<Timing> {
    let iai = IaiReader::open_streaming(&file.iai, &iai_io::ReadOptions::default())
        .with_context(|| format!("reading {}", file.iai.display()))?;
    let grid = Grid::from_direction_source(&iai.header().directions)
        .context("the IAI is not on a grid")?;
    let basis = LightingBasis::Haar { grid, weighting: Weighting::Lighting };
    let projector = Projector::new(&basis, &seq.map, cfg.sampling)?;
    let sampler = projector.sampler();
    let mut radiance = vec![[0.0; 3]; grid.texel_count()];
    let mut out = vec![0.0f32; iai.covered_pixels() * 3];
    let frames = PaperConfig::spread_frames(seq.data.frames(), cfg.brute_timing_frames);
    let (mut totals, mut renders) = (Vec::new(), Vec::new());
    for &t in &frames {
        let t0 = Instant::now();
        sampler.sample_into(seq.data.angle_rad(t), &mut radiance)?;
        let weights = quadrature_weights(&grid, &radiance)?;
        let t1 = Instant::now();
        brute_force_into(&iai, &weights, &mut out)?;
        let t2 = Instant::now();
        totals.push((t2 - t0).as_secs_f64() * 1e3);
        renders.push((t2 - t1).as_secs_f64() * 1e3);
    }
    Ok(Timing {
        scene: file.scene.clone(),
        lighting: seq.name().to_owned(),
        method: Method::BruteForce,
        grid: file.grid.kind(),
        n: file.n(),
        count: grid.texel_count(),
        frames: totals.len(),
        total_ms: median(&mut totals),
        render_ms: median(&mut renders),
    })
}

#[cfg(test)]
mod tests {
    use iai_io::{Channels, IaiHeader, IaiWriter, SampleType};
    use relight::{
        BuildOptions, Grid, Lighting, LightingBasis, LightingTransform, NoProgress, Weighting,
        build_lightmaps, quadrature_weights,
    };

    use super::*;

    /// The floor's own f64 GEMM equals eq. 3 (`relight::brute_force_into`) over the same lights, for colour and
    /// grey transport, both grids and both weightings: the full-coefficient relight is exact.
    /// The run-time experiment's copy holds the kept lightmaps block for block (the same payload bytes, for the
    /// f32 and f16 codecs and sparse and dense blocks), zeros elsewhere, and renders the kept terms to the same
    /// image bit for bit; a quantized set is refused.
    #[test]
    fn timing_copies_keep_their_lightmaps_byte_for_byte() {
        let dir = tempfile::tempdir().unwrap();
        let grid = Grid::isocube(2).unwrap();
        let header =
            IaiHeader::new(40, 30, Channels::Rgb, SampleType::F32, grid.direction_source());
        let iai_path = dir.path().join("s.iai");
        let mut w = IaiWriter::create(&iai_path, &header).unwrap();
        for i in 0..grid.texel_count() {
            // Face 0's lights see every pixel, the others a few: the set has dense and sparse blocks.
            let image: Vec<f32> = (0..header.samples_per_image())
                .map(|j| {
                    if i < 4 {
                        1.0 + ((i * 31 + j) % 11) as f32
                    } else if (i + j) % 37 == 0 {
                        1.0
                    } else {
                        0.0
                    }
                })
                .collect();
            w.write_image(&image).unwrap();
        }
        w.finish().unwrap();
        let iai = IaiReader::open(&iai_path).unwrap();
        for codec in [iai_io::Codec::F32, iai_io::Codec::F16] {
            let lmap_path = dir.path().join("s.lmap");
            let write = iai_io::LmapWriteOptions { codec: codec.clone(), ..Default::default() };
            let options =
                BuildOptions { write: write.clone(), block_pixels: 256, ..BuildOptions::default() };
            build_lightmaps(&iai, &lmap_path, &options, &mut NoProgress).unwrap();
            let lmap = LmapReader::open(&lmap_path).unwrap();
            let m = lmap.lightmap_count();
            let keep: Vec<bool> = (0..m).map(|k| k % 3 != 1).collect();
            let copy = timing_copy(&lmap, &keep, &write, &dir.path().join("c.lmap")).unwrap();
            assert!(!dir.path().join("c.lmap").exists(), "the copy's file is removed");
            let mut encodings = std::collections::HashSet::new();
            for (k, &kept) in keep.iter().enumerate() {
                for b in 0..lmap.block_count() {
                    let (a, c) = (lmap.entry(k, b), copy.entry(k, b));
                    if kept {
                        encodings.insert(a.encoding());
                        assert_eq!((a.encoding(), a.len, a.crc), (c.encoding(), c.len, c.crc));
                    } else {
                        assert_eq!(c.encoding(), iai_io::BlockEncoding::Zero);
                    }
                }
            }
            assert!(encodings.len() >= 2, "{codec:?}: {encodings:?}");
            let terms: Vec<Term> = (0..m)
                .filter(|&k| keep[k])
                .map(|k| Term { k: k as u32, weight: [1.0, -0.5, 0.25] })
                .collect();
            let (mut from_set, mut from_copy) =
                (vec![0.0; 3 * lmap.covered_pixels()], vec![0.0; 3 * lmap.covered_pixels()]);
            Renderer::new(&lmap).render_into(&terms, &mut from_set).unwrap();
            Renderer::new(&copy).render_into(&terms, &mut from_copy).unwrap();
            assert!(from_set.iter().zip(&from_copy).all(|(a, b)| a.to_bits() == b.to_bits()));
            assert!(from_set.iter().any(|&v| v != 0.0));
        }
        let lmap = LmapReader::open(dir.path().join("s.lmap")).unwrap();
        let quantized = iai_io::LmapWriteOptions {
            codec: iai_io::Codec::Quantized(iai_io::Quantization {
                bits: 8,
                scale: iai_io::QuantScale::PerBlock,
                seed: 1,
            }),
            ..Default::default()
        };
        let keep = vec![true; lmap.lightmap_count()];
        assert!(timing_copy(&lmap, &keep, &quantized, &dir.path().join("q.lmap")).is_err());
    }

    #[test]
    fn full_renders_equal_brute_force() {
        let dir = tempfile::tempdir().unwrap();
        let mut seed = 7u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 40) as f64 / (1u64 << 24) as f64
        };
        for (grid, channels, weighting) in [
            (Grid::isocube(2).unwrap(), Channels::Rgb, Weighting::Lighting),
            (Grid::cubemap(2).unwrap(), Channels::Mono, Weighting::Lighting),
            (Grid::cubemap(2).unwrap(), Channels::Rgb, Weighting::Transport),
        ] {
            let iai_path = dir.path().join("s.iai");
            let header = IaiHeader::new(5, 3, channels, SampleType::F32, grid.direction_source());
            let samples = header.samples_per_image();
            let mut w = IaiWriter::create(&iai_path, &header).unwrap();
            for _ in 0..grid.texel_count() {
                let image: Vec<f32> = (0..samples).map(|_| next() as f32).collect();
                w.write_image(&image).unwrap();
            }
            w.finish().unwrap();
            let iai = IaiReader::open(&iai_path).unwrap();
            let lmap_path = dir.path().join("s.lmap");
            let options = BuildOptions { weighting, ..BuildOptions::default() };
            build_lightmaps(&iai, &lmap_path, &options, &mut NoProgress).unwrap();
            let lmap = LmapReader::open(&lmap_path).unwrap();
            let transform =
                LightingTransform::new(&LightingBasis::from_lmap(lmap.header()).unwrap()).unwrap();
            let (mut coefficients, mut brute) = (Vec::new(), Vec::new());
            for _ in 0..3 {
                // An HDR lighting: radiance spanning four decades.
                let radiance: Vec<[f64; 3]> = (0..grid.texel_count())
                    .map(|_| [10f64.powf(4.0 * next()), next(), 0.01 * next()])
                    .collect();
                let mut lighting = Lighting::new(&transform);
                transform.forward(&radiance, &mut lighting).unwrap();
                coefficients.push(lighting.coefficients().to_vec());
                let mut out = vec![0.0; iai.covered_pixels() * 3];
                relight::brute_force_into(
                    &iai,
                    &quadrature_weights(&grid, &radiance).unwrap(),
                    &mut out,
                )
                .unwrap();
                brute.push(out);
            }
            let full = full_renders(&lmap, &coefficients).unwrap();
            assert_eq!(full.len(), 3);
            for (f, b) in full.iter().zip(&brute) {
                let error = relight::metrics::relative_l2_error(f, b).unwrap();
                // μ is stored as f32: the relight is exact to f32 rounding of the coefficients.
                assert!(error < 1e-6, "{grid:?} {channels:?} {weighting:?}: {error}");
            }
        }
    }

    /// The triangulation recovers a known control error: truth T, control C = T + c, grids A = T + a and
    /// B = T + b with independent seeded noise of known sizes; c² ≈ Σc²/ΣC² to the noise's sampling error.
    #[test]
    fn control_error_recovers_a_known_control_error() {
        // A seeded xorshift64* stream of uniforms in [0, 1).
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut uniform = move || {
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 40) as f32 / (1u64 << 24) as f32
        };
        let len = 200_000;
        let truth: Vec<f32> = (0..len).map(|i| 1.0 + (i as f32 * 0.001).sin() * 0.5).collect();
        let mut noisy = |sigma: f32| -> Vec<f32> {
            truth.iter().map(|&t| t + sigma * (uniform() - 0.5) * 3.46).collect()
        };
        let (c, a, b) = (noisy(0.01), noisy(0.03), noisy(0.02));
        let norm: f64 = c.iter().map(|&v| f64::from(v).powi(2)).sum();
        let expected: f64 =
            c.iter().zip(&truth).map(|(&x, &t)| (f64::from(x) - f64::from(t)).powi(2)).sum::<f64>()
                / norm;
        let estimate = control_error(&a, &b, &c).unwrap();
        assert!((estimate / expected - 1.0).abs() < 0.05, "{estimate:e} vs {expected:e}");
        // A perfect control and two grids with errors: zero to the noise's sampling error.
        let perfect = control_error(&a, &b, &truth).unwrap();
        assert!(perfect.abs() < 0.05 * expected, "{perfect:e}");
        // The pairs: isocube against cube map at N, a grid at N against 2N, on the frames both measured.
        let image = |v: f32| vec![v; 6];
        let control =
            Controls { lighting: "grace".into(), frames: vec![(0, image(1.0)), (2, image(1.0))] };
        let set = |v: f32, frames: &[usize]| -> BruteImages {
            frames.iter().map(|&t| ("grace".to_owned(), t, image(v))).collect()
        };
        let sets = vec![
            (Method::IsoSw, 4, set(1.1, &[0, 2])),
            (Method::Csw, 4, set(0.9, &[0, 2])),
            (Method::IsoSw, 8, set(1.05, &[2])),
        ];
        let samples = triangulate("teapot", &sets, &[control]).unwrap();
        let of = |metric| samples.iter().filter(|s| s.key.metric == metric).collect::<Vec<_>>();
        let grids = of(Metric::ControlByGrids);
        assert_eq!(grids.len(), 2);
        // e(A,C) = e(B,C) = 0.01, e(A,B) = 0.04: c² = (0.01 + 0.01 − 0.04)/2 = −0.01 (correlated grids).
        assert!((grids[0].value + 0.01).abs() < 1e-6, "{}", grids[0].value);
        let res = of(Metric::ControlByResolution);
        assert_eq!(res.len(), 1, "only frame 2 is in both");
        assert_eq!((res[0].key.method, res[0].key.n, res[0].frame), (Method::IsoSw, 4, 2));
    }
}
