//! The viewer's render thread: it owns the lightmap sets and environment maps, keeps the relighters and prepared
//! environments between frames, and answers one request at a time (the renderer itself is parallel), so the
//! server's async runtime never waits on a frame.

use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::panic::AssertUnwindSafe;
use std::sync::{Arc, mpsc};
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::ValueEnum;
use iai_io::{EnvMap, LmapReader};
use relight::{Environment, FrameTimings, Relighter, Sampling};

use super::SamplingArg;
use crate::cli::common::png_options;
use crate::cli::render::{SelectArg, check_terms, frame, relighter};

/// A panel's lightmap set and what its background pixels show (`render::resolve_background`).
pub(super) struct Panel {
    pub(super) lmap: LmapReader,
    pub(super) flat: Option<[f32; 3]>,
}

/// One frame asked for: indices into the command line's lists and `render`'s options.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct FrameRequest {
    pub(super) panel: usize,
    pub(super) env: usize,
    /// `render --rotate`.
    pub(super) rotate_deg: f64,
    pub(super) coeffs: usize,
    pub(super) select: SelectArg,
    pub(super) sampling: SamplingArg,
    /// `render --exposure`.
    pub(super) exposure: f32,
}

/// The largest rotation a request may ask for, in degrees (any finite angle renders, but a turn of 10⁹ degrees
/// is a broken client).
const MAX_ROTATION_DEG: f64 = 1e9;

impl FrameRequest {
    /// Parses the query of `/frame.png` against `panels` lightmap sets and `envs` maps: every key is known, every
    /// value parses and is in range. `rotate` (default 0), `coeffs`, `select`, `sampling` and `exposure` take the
    /// values of `relight render`'s options; `panel` and `env` are indices.
    pub(super) fn parse(
        query: &HashMap<String, String>,
        panels: usize,
        envs: usize,
    ) -> Result<FrameRequest, String> {
        const KEYS: [&str; 7] =
            ["panel", "env", "rotate", "coeffs", "select", "sampling", "exposure"];
        let mut unknown: Vec<&str> =
            query.keys().map(String::as_str).filter(|k| !KEYS.contains(k)).collect();
        if !unknown.is_empty() {
            unknown.sort_unstable();
            return Err(format!("unknown parameter(s) {unknown:?} (known: {KEYS:?})"));
        }
        fn get<'q>(query: &'q HashMap<String, String>, key: &str) -> Result<&'q str, String> {
            query.get(key).map(String::as_str).ok_or_else(|| format!("missing parameter {key}"))
        }
        fn number<T: std::str::FromStr>(q: &HashMap<String, String>, key: &str) -> Result<T, String>
        where
            T::Err: std::fmt::Display,
        {
            let v = get(q, key)?;
            v.parse::<T>().map_err(|e| format!("{key}={v:?}: {e}"))
        }
        fn index(q: &HashMap<String, String>, key: &str, count: usize) -> Result<usize, String> {
            let i: usize = number(q, key)?;
            if i >= count {
                return Err(format!("{key}={i}: there are {count} (0 to {})", count - 1));
            }
            Ok(i)
        }
        fn choice<T: ValueEnum>(q: &HashMap<String, String>, key: &str) -> Result<T, String> {
            let v = get(q, key)?;
            T::from_str(v, false).map_err(|_| {
                let names: Vec<String> = T::value_variants()
                    .iter()
                    .filter_map(|c| c.to_possible_value().map(|p| p.get_name().to_owned()))
                    .collect();
                format!("{key}={v:?}: expected one of {}", names.join(", "))
            })
        }
        let rotate_deg: f64 =
            if query.contains_key("rotate") { number(query, "rotate")? } else { 0.0 };
        if !rotate_deg.is_finite() || rotate_deg.abs() > MAX_ROTATION_DEG {
            return Err(format!(
                "rotate={rotate_deg}: expected a finite angle of at most 1e9 degrees"
            ));
        }
        let exposure: f32 = number(query, "exposure")?;
        if !exposure.is_finite() {
            return Err(format!("exposure={exposure}: expected a finite number of stops"));
        }
        Ok(FrameRequest {
            panel: index(query, "panel", panels)?,
            env: index(query, "env", envs)?,
            rotate_deg,
            coeffs: number(query, "coeffs")?,
            select: choice(query, "select")?,
            sampling: choice(query, "sampling")?,
            exposure,
        })
    }
}

/// A rendered frame.
pub(super) struct Frame {
    /// The PNG file `relight render -o frame.png` writes with the same options.
    pub(super) png: Vec<u8>,
    /// The terms used and the lightmaps there are.
    pub(super) terms: usize,
    pub(super) lightmaps: usize,
    pub(super) timings: FrameTimings,
    /// The PNG encoding's time.
    pub(super) encode: Duration,
    /// Fewer usable terms than asked for (`render::check_terms`).
    pub(super) note: Option<String>,
}

struct Job {
    request: FrameRequest,
    reply: tokio::sync::oneshot::Sender<Result<Frame, String>>,
}

/// The handle of the render thread.
pub(super) struct Frames {
    jobs: mpsc::Sender<Job>,
}

impl Frames {
    /// Starts the render thread over `panels` and `envs` and prepares every panel under every map at `first`'s
    /// settings (checking that each map can light each panel, and warming the caches) before returning.
    ///
    /// # Errors
    /// The first panel and map that cannot be prepared, or a thread that cannot start.
    pub(super) fn start(
        panels: Arc<[Panel]>,
        envs: Arc<[EnvMap]>,
        first: FrameRequest,
    ) -> anyhow::Result<Frames> {
        let (jobs, queue) = mpsc::channel::<Job>();
        let (ready, started) = mpsc::channel::<anyhow::Result<()>>();
        std::thread::Builder::new()
            .name("relight-view-frames".into())
            .spawn(move || {
                let mut cache = Cache::default();
                let prepared = (0..panels.len()).try_for_each(|panel| {
                    (0..envs.len()).try_for_each(|env| {
                        let r = FrameRequest { panel, env, ..first };
                        cache.prepare(&panels, &envs, &r).map(|_| ())
                    })
                });
                let failed = prepared.is_err();
                if ready.send(prepared).is_err() || failed {
                    return;
                }
                serve(&panels, &envs, cache, &queue);
            })
            .context("starting the render thread")?;
        started.recv().context("the render thread stopped while starting")??;
        Ok(Frames { jobs })
    }

    /// Renders `request` on the render thread.
    ///
    /// # Errors
    /// The frame's error, as text (`{:#}`).
    pub(super) async fn render(&self, request: FrameRequest) -> Result<Frame, String> {
        let (reply, answer) = tokio::sync::oneshot::channel();
        let stopped = || "the render thread has stopped".to_owned();
        self.jobs.send(Job { request, reply }).map_err(|_| stopped())?;
        answer.await.map_err(|_| stopped())?
    }
}

/// Answers jobs until the server drops its handle. A frame that panics is an error reply, and the caches are
/// dropped (a panic is a bug, so the relighters it touched are not trusted again).
fn serve<'a>(
    panels: &'a [Panel],
    envs: &'a [EnvMap],
    mut cache: Cache<'a>,
    queue: &mpsc::Receiver<Job>,
) {
    for job in queue {
        let result = std::panic::catch_unwind(AssertUnwindSafe(|| {
            cache.render(panels, envs, &job.request).map_err(|e| format!("{e:#}"))
        }));
        let result = match result {
            Ok(r) => r,
            Err(_) => {
                cache = Cache::default();
                Err("rendering the frame panicked (a bug: please report it)".to_owned())
            }
        };
        // The client may have gone away; the next job is served all the same.
        let _ = job.reply.send(result);
    }
}

/// Relighters are kept per (panel, M′, priority, sampling), prepared environments per (panel, map, sampling):
/// a drag changes only the rotation, so it pays only for projection, selection and the sum.
#[derive(Default)]
struct Cache<'a> {
    relighters: HashMap<(usize, usize, SelectArg, Sampling), Relighter<'a>>,
    environments: HashMap<(usize, usize, Sampling), Environment<'a>>,
}

/// Past this many relighters (each M′ moved to is one), the cache starts again.
const MAX_RELIGHTERS: usize = 64;

impl<'a> Cache<'a> {
    /// The relighter and prepared environment of `r`, made if missing.
    fn prepare(
        &mut self,
        panels: &'a [Panel],
        envs: &'a [EnvMap],
        r: &FrameRequest,
    ) -> anyhow::Result<(&mut Relighter<'a>, &Environment<'a>)> {
        let panel = &panels[r.panel];
        let sampling = Sampling::from(r.sampling);
        if self.relighters.len() >= MAX_RELIGHTERS {
            self.relighters.clear();
        }
        let relighter = match self.relighters.entry((r.panel, r.coeffs, r.select, sampling)) {
            Entry::Occupied(e) => e.into_mut(),
            Entry::Vacant(e) => e.insert(relighter(&panel.lmap, r.coeffs, r.select, sampling)?),
        };
        let env = match self.environments.entry((r.panel, r.env, sampling)) {
            Entry::Occupied(e) => e.into_mut(),
            Entry::Vacant(e) => {
                e.insert(relighter.environment(&envs[r.env]).with_context(|| {
                    format!(
                        "preparing environment map {} for {}",
                        r.env,
                        panel.lmap.path().display()
                    )
                })?)
            }
        };
        Ok((relighter, env))
    }

    /// Renders `r` as `relight render` does and encodes it as its PNG output.
    fn render(
        &mut self,
        panels: &'a [Panel],
        envs: &'a [EnvMap],
        r: &FrameRequest,
    ) -> anyhow::Result<Frame> {
        let panel = &panels[r.panel];
        let (relighter, env) = self.prepare(panels, envs, r)?;
        let (image, timings) = frame(relighter, env, r.rotate_deg, panel.flat)
            .with_context(|| format!("rendering {}", panel.lmap.path().display()))?;
        let note = check_terms(&panel.lmap, relighter, r.coeffs, r.select)?;
        let t = Instant::now();
        let png = image.encode_png(&png_options(r.exposure)).context("encoding the frame")?;
        Ok(Frame {
            png,
            terms: relighter.terms().len(),
            lightmaps: panel.lmap.lightmap_count(),
            timings,
            encode: t.elapsed(),
            note,
        })
    }
}
