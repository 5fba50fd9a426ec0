//! The viewer's brute-force thread (`relight view --iai`): for a still frame, the reference `relight brute
//! --like` computes on each panel's grid, and an error heat map of the panel's frame against it. Brute force reads
//! every reference image, so it runs on a thread of its own and never holds up the frames of a drag.

use std::collections::HashMap;
use std::panic::AssertUnwindSafe;
use std::path::PathBuf;
use std::sync::{Arc, mpsc};
use std::time::{Duration, Instant};

use anyhow::Context;
use iai_io::picture::{PngOptions, Response};
use iai_io::{EnvMap, IaiReader};
use relight::{Background, BruteGrid, FrameLayout, Sampling};

use super::frames::{FrameRequest, Panel};
use crate::cli::brute;
use crate::cli::common::{BackgroundArg, png_options};
use crate::cli::render::relighter;

/// What is asked of the thread.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Kind {
    /// The brute-force frame, as `relight brute --like PANEL.lmap` writes it to PNG.
    Brute,
    /// The heat map of the panel's frame against it.
    Error,
}

/// A picture the thread made.
pub(super) struct Reply {
    pub(super) png: Vec<u8>,
    /// The frame's relative L2 error against brute force (covered pixels), as `render --compare-brute` prints it.
    pub(super) error: Option<f64>,
    /// The brute-force sum's time (zero when it was cached).
    pub(super) brute: Duration,
}

struct Job {
    kind: Kind,
    request: FrameRequest,
    reply: tokio::sync::oneshot::Sender<Result<Reply, String>>,
}

/// The handle of the brute-force thread.
pub(super) struct References {
    jobs: mpsc::Sender<Job>,
}

/// The heat map's scale: per-pixel errors from 10^LOG_MIN (black) to 1 (yellow) of the reference's RMS.
const LOG_MIN: f64 = -4.0;

/// How many brute-force frames are kept.
const KEEP: usize = 8;

impl References {
    /// Checks that `scenes[p]` (a path and its reader) is the scene of panel p (the grid its lightmaps were built
    /// on, `BruteGrid::like_lmap`), then starts the thread.
    ///
    /// # Errors
    /// A scene that does not match its panel, or a thread that cannot start.
    pub(super) fn start(
        scenes: Vec<(PathBuf, IaiReader)>,
        panels: Arc<[Panel]>,
        envs: Arc<[EnvMap]>,
        background: Option<BackgroundArg>,
    ) -> anyhow::Result<References> {
        let grids = panels
            .iter()
            .zip(&scenes)
            .map(|(p, (path, iai))| {
                BruteGrid::like_lmap(iai, p.lmap.header()).with_context(|| {
                    format!("--iai {} for {}", path.display(), p.lmap.path().display())
                })
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        let (jobs, queue) = mpsc::channel::<Job>();
        std::thread::Builder::new()
            .name("relight-view-brute".into())
            .spawn(move || {
                let scene = Scene { scenes, grids, panels, envs, background };
                let mut kept = HashMap::new();
                for job in queue {
                    let result = std::panic::catch_unwind(AssertUnwindSafe(|| {
                        scene
                            .answer(job.kind, &job.request, &mut kept)
                            .map_err(|e| format!("{e:#}"))
                    }))
                    .unwrap_or_else(|_| {
                        Err("brute force panicked (a bug: please report it)".to_owned())
                    });
                    let _ = job.reply.send(result);
                }
            })
            .context("starting the brute-force thread")?;
        Ok(References { jobs })
    }

    /// Answers `kind` for `request` on the thread.
    ///
    /// # Errors
    /// The error, as text (`{:#}`).
    pub(super) async fn answer(&self, kind: Kind, request: FrameRequest) -> Result<Reply, String> {
        let (reply, answer) = tokio::sync::oneshot::channel();
        let stopped = || "the brute-force thread has stopped".to_owned();
        self.jobs.send(Job { kind, request, reply }).map_err(|_| stopped())?;
        answer.await.map_err(|_| stopped())?
    }
}

/// What the thread owns.
struct Scene {
    /// Per panel, its `.iai` and path.
    scenes: Vec<(PathBuf, IaiReader)>,
    /// Per panel, the grid its lightmaps were built on.
    grids: Vec<BruteGrid>,
    panels: Arc<[Panel]>,
    envs: Arc<[EnvMap]>,
    background: Option<BackgroundArg>,
}

/// A kept brute-force frame: its covered pixels and the picture.
type Kept = HashMap<(usize, usize, u64, Sampling), (Vec<f32>, iai_io::Image)>;

impl Scene {
    fn answer(&self, kind: Kind, r: &FrameRequest, kept: &mut Kept) -> anyhow::Result<Reply> {
        let sampling = Sampling::from(r.sampling);
        let key = (r.panel, r.env, r.rotate_deg.to_bits(), sampling);
        let mut brute = Duration::ZERO;
        if !kept.contains_key(&key) {
            if kept.len() >= KEEP {
                kept.clear();
            }
            let t = Instant::now();
            let (path, iai) = &self.scenes[r.panel];
            let frame = brute::frame(
                iai,
                path,
                &self.envs[r.env],
                r.rotate_deg,
                sampling,
                &self.grids[r.panel],
                self.background,
            )?;
            brute = t.elapsed();
            kept.insert(key, frame);
        }
        let (reference, image) = &kept[&key];
        match kind {
            Kind::Brute => Ok(Reply {
                png: image.encode_png(&png_options(r.exposure)).context("encoding the frame")?,
                error: None,
                brute,
            }),
            Kind::Error => {
                let (png, error) = self.heat_map(r, reference)?;
                Ok(Reply { png, error: Some(error), brute })
            }
        }
    }

    /// The panel's frame of `r` against `reference` (covered pixels): the heat map of ‖e_p‖ / RMS of the
    /// reference, log scale, as an 8-bit PNG (linear: the colours are the map's), and the relative L2 error.
    fn heat_map(&self, r: &FrameRequest, reference: &[f32]) -> anyhow::Result<(Vec<u8>, f64)> {
        let panel = &self.panels[r.panel];
        let sampling = Sampling::from(r.sampling);
        let mut relighter = relighter(&panel.lmap, r.coeffs, r.select, sampling)?;
        let env = relighter
            .environment(&self.envs[r.env])
            .with_context(|| format!("preparing environment map {}", r.env))?;
        let mut covered = vec![0.0; relighter.output_len()];
        relighter
            .relight_into(&env, r.rotate_deg.to_radians(), &mut covered)
            .with_context(|| format!("rendering {}", panel.lmap.path().display()))?;
        let error = relight::metrics::relative_l2_error(&covered, reference)?;
        let pixels = reference.len() / 3;
        let energy: f64 = reference.iter().map(|&v| f64::from(v) * f64::from(v)).sum();
        let rms = (energy / pixels.max(1) as f64).sqrt();
        let mut colours = Vec::with_capacity(reference.len());
        for (a, b) in covered.chunks_exact(3).zip(reference.chunks_exact(3)) {
            let e: f64 =
                a.iter().zip(b).map(|(x, y)| (f64::from(*x) - f64::from(*y)).powi(2)).sum();
            let relative = if rms > 0.0 { e.sqrt() / rms } else { 0.0 };
            let t = ((relative.max(1e-30).log10() - LOG_MIN) / -LOG_MIN).clamp(0.0, 1.0);
            colours.extend(heat(t));
        }
        let background = Background::Color([0.25; 3]);
        let image = FrameLayout::of_lmap(&panel.lmap).compose(&colours, &background)?;
        let options = PngOptions { transfer: Response::Linear, ..PngOptions::default() };
        Ok((image.encode_png(&options).context("encoding the heat map")?, error))
    }
}

/// A black–red–yellow ramp at t ∈ [0, 1].
fn heat(t: f64) -> [f32; 3] {
    const STOPS: [[f64; 3]; 4] =
        [[0.0, 0.0, 0.0], [0.55, 0.05, 0.35], [0.95, 0.35, 0.05], [1.0, 0.95, 0.3]];
    let x = t * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    [0, 1, 2].map(|c| (a[c] + (b[c] - a[c]) * f) as f32)
}
