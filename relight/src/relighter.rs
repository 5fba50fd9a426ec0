//! Dynamic lighting with lightmaps built once (Section III-D of the seed paper): per frame, the environment is
//! projected on the lightmaps' basis (eq. 9), the top M′ coefficients are selected (eqs. 12–13) and the frame
//! is rendered from their lightmaps (eq. 14).

use std::time::{Duration, Instant};

use iai_io::{EnvMap, Image, LmapReader, Orientation};

use crate::error::Result;
use crate::render::{Background, RenderOptions, Renderer, Verify};
use crate::{Lighting, LightingTransform, Priority, Projector, Sampling, Selector, Term};

/// Configures a [`Relighter`]: the term budget M′, the selection scheme, how the environment is sampled, and
/// checksum verification. Start from [`Relighter::builder`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RelighterBuilder {
    terms: usize,
    priority: Priority,
    sampling: Sampling,
    verify: Verify,
    skip_zero_lightmaps: bool,
}

impl Default for RelighterBuilder {
    /// 100 terms, area-weighted selection, area-averaged sampling, checksums verified on first use, all-zero
    /// lightmaps never selected.
    fn default() -> RelighterBuilder {
        RelighterBuilder {
            terms: 100,
            priority: Priority::Area,
            sampling: Sampling::Area,
            verify: Verify::OnFirstUse,
            skip_zero_lightmaps: true,
        }
    }
}

impl RelighterBuilder {
    /// The term budget M′ per frame (at most M are used; 0 renders black).
    pub fn terms(mut self, count: usize) -> RelighterBuilder {
        self.terms = count;
        self
    }

    /// The selection priority: |μ_k|·A_k (the paper's area-weighted scheme, the default), |μ_k|, or
    /// |μ_k|·‖λ_k‖ (transport-weighted, which never spends budget on an all-zero lightmap).
    pub fn select(mut self, priority: Priority) -> RelighterBuilder {
        self.priority = priority;
        self
    }

    /// How the environment is sampled on the grid: area-averaged (the default, no aliasing of a small sun) or
    /// at texel centres (what the paper does).
    pub fn sampling(mut self, sampling: Sampling) -> RelighterBuilder {
        self.sampling = sampling;
        self
    }

    /// Checksum verification of the lightmaps read (see [`Verify`]).
    pub fn verify(mut self, verify: Verify) -> RelighterBuilder {
        self.verify = verify;
        self
    }

    /// Whether the area and magnitude schemes skip lightmaps stored as all zero (default `true`: such a term
    /// adds nothing, so it would only waste budget). `false` reproduces the paper's budget accounting. The
    /// transport scheme always skips them.
    pub fn skip_zero_lightmaps(mut self, skip: bool) -> RelighterBuilder {
        self.skip_zero_lightmaps = skip;
        self
    }

    /// A relighter over `lmap`.
    ///
    /// # Errors
    /// [`Error::Argument`](crate::Error::Argument) or [`Error::Resolution`](crate::Error::Resolution) if the
    /// lightmaps' basis metadata is not understood ([`LightingTransform::for_lmap`]).
    pub fn build(self, lmap: &LmapReader) -> Result<Relighter<'_>> {
        let transform = LightingTransform::for_lmap(lmap.header())?;
        let lighting = Lighting::new(&transform);
        let mut selector = Selector::for_lmap(self.priority, lmap);
        if self.skip_zero_lightmaps {
            let zero: Vec<bool> = lmap.coefficients().iter().map(|r| r.is_zero()).collect();
            selector = selector.skipping(&zero);
        }
        let renderer = Renderer::with_options(
            lmap,
            RenderOptions { verify: self.verify, ..RenderOptions::default() },
        );
        Ok(Relighter {
            renderer,
            transform,
            sampling: self.sampling,
            count: self.terms,
            selector,
            lighting,
            terms: Vec::with_capacity(self.terms.min(lmap.lightmap_count())),
        })
    }
}

/// An environment map prepared for a [`Relighter`]'s grid: everything about sampling it that does not depend on
/// the rotation is computed once, so each frame of a sequence pays only for the lookups.
///
/// Made by [`Relighter::environment`].
#[derive(Debug)]
pub struct Environment<'e> {
    env: &'e EnvMap,
    projector: Projector,
}

impl<'e> Environment<'e> {
    /// The environment map.
    pub fn env_map(&self) -> &'e EnvMap {
        self.env
    }

    /// The projector (sampler and transform).
    pub fn projector(&self) -> &Projector {
        &self.projector
    }
}

/// Where the time of one frame went.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FrameTimings {
    /// Sampling the rotated environment on the grid and transforming it (eq. 9).
    pub projection: Duration,
    /// Choosing the top M′ coefficients (eqs. 12–13).
    pub selection: Duration,
    /// The weighted sum of the selected lightmaps (eq. 14).
    pub render: Duration,
}

impl FrameTimings {
    /// The whole frame.
    pub fn total(&self) -> Duration {
        self.projection + self.selection + self.render
    }
}

/// Relights a lightmap set under environment lighting, frame after frame, with the lightmaps built once.
///
/// Each frame projects the environment turned by its rotation (radians about +z, ARCHITECTURE.md's convention:
/// a feature at longitude φ moves to φ + rotation), selects the top M′ coefficients and renders them; the
/// buffers are reused, so a frame allocates only the renderer's small sorted copy of the terms.
///
/// # Examples
/// ```
/// use iai_io::{Channels, DirectionSource, EnvLayout, EnvMap, IaiHeader, IaiReader, IaiWriter, LmapReader, Orientation, SampleType};
/// use relight::{BuildOptions, NoProgress, Priority, Relighter, Sampling, build_lightmaps};
/// # let dir = tempfile::tempdir()?;
/// # let (iai_path, lmap_path) = (dir.path().join("s.iai"), dir.path().join("s.lmap"));
/// // A 2×1 grey scene under the 96 lights of the isocube N = 4.
/// let header = IaiHeader::new(2, 1, Channels::Mono, SampleType::F32, DirectionSource::Isocube { n: 4 });
/// let mut w = IaiWriter::create(&iai_path, &header)?;
/// for i in 0..96 {
///     w.write_image(&[1.0, (i % 5) as f32])?;
/// }
/// w.finish()?;
/// build_lightmaps(&IaiReader::open(&iai_path)?, &lmap_path, &BuildOptions::default(), &mut NoProgress)?;
///
/// let lmap = LmapReader::open(&lmap_path)?;
/// let mut relighter = Relighter::builder().terms(20).select(Priority::Area).sampling(Sampling::Area).build(&lmap)?;
/// let sky = EnvMap::from_fn(EnvLayout::LatLong, 64, 32, Orientation::IDENTITY, |d| [1.0, 1.0, 1.0 + d[2].max(0.0) as f32])?;
/// let sky = relighter.environment(&sky)?;
/// let mut frame = vec![0.0; relighter.output_len()];
/// for t in 0..3 {
///     let timings = relighter.relight_into(&sky, t as f64 * 0.1, &mut frame)?;
///     assert!(relighter.terms().len() <= 20 && timings.total() > std::time::Duration::ZERO);
/// }
/// // Pixel 0 sees every light at 1, so it is lit by the whole sky: ∫ L dω ≥ 4π.
/// assert!(frame[0] > 12.5);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct Relighter<'a> {
    renderer: Renderer<'a>,
    transform: LightingTransform,
    sampling: Sampling,
    count: usize,
    selector: Selector,
    lighting: Lighting,
    terms: Vec<Term>,
}

impl<'a> Relighter<'a> {
    /// The builder, with [`RelighterBuilder::default`]'s settings.
    pub fn builder() -> RelighterBuilder {
        RelighterBuilder::default()
    }

    /// Prepares `env` for this relighter's grid and sampling (see [`Environment`]).
    ///
    /// # Errors
    /// Those of [`Projector::from_transform`].
    pub fn environment<'e>(&self, env: &'e EnvMap) -> Result<Environment<'e>> {
        let projector = Projector::from_transform(self.transform.clone(), env, self.sampling)?;
        Ok(Environment { env, projector })
    }

    /// Renders one frame of `env` turned by `rotation` radians about +z into `out` (covered pixels × 3, RGB, as
    /// [`Renderer::render_into`] writes them).
    ///
    /// # Errors
    /// [`Error::Mismatch`](crate::Error::Mismatch) if `env` was prepared by a relighter of another basis;
    /// [`Error::Argument`](crate::Error::Argument) for a non-finite rotation; [`Error::Render`](crate::Error::Render)
    /// as [`Renderer::render_into`].
    pub fn relight_into(
        &mut self,
        env: &Environment<'_>,
        rotation: f64,
        out: &mut [f32],
    ) -> Result<FrameTimings> {
        let t0 = Instant::now();
        env.projector.project_into(rotation, &mut self.lighting)?;
        let t1 = Instant::now();
        self.selector.select_into(self.lighting.coefficients(), self.count, &mut self.terms)?;
        let t2 = Instant::now();
        self.renderer.render_into(&self.terms, out)?;
        let t3 = Instant::now();
        Ok(FrameTimings { projection: t1 - t0, selection: t2 - t1, render: t3 - t2 })
    }

    /// Renders one frame into a new picture: the covered pixels as [`relight_into`](Relighter::relight_into),
    /// the others showing the turned environment along their camera rays, or `flat` if given.
    ///
    /// # Errors
    /// As [`relight_into`](Relighter::relight_into) and [`FrameLayout::compose_into`](crate::FrameLayout::compose_into).
    pub fn relight(
        &mut self,
        env: &Environment<'_>,
        rotation: f64,
        flat: Option<[f32; 3]>,
    ) -> Result<(Image, FrameTimings)> {
        let mut covered = vec![0.0; self.output_len()];
        let timings = self.relight_into(env, rotation, &mut covered)?;
        let background = match flat {
            Some(c) => Background::Color(c),
            None => Background::Environment {
                env: env.env,
                rotation: Orientation::rotation_z(rotation),
            },
        };
        Ok((self.renderer.layout().compose(&covered, &background)?, timings))
    }

    /// The terms of the last frame, by lightmap index.
    pub fn terms(&self) -> &[Term] {
        &self.terms
    }

    /// The lighting (sampled radiance and coefficients) of the last frame.
    pub fn lighting(&self) -> &Lighting {
        &self.lighting
    }

    /// The renderer.
    pub fn renderer(&self) -> &Renderer<'a> {
        &self.renderer
    }

    /// The term budget M′.
    pub fn term_budget(&self) -> usize {
        self.count
    }

    /// The number of values [`relight_into`](Relighter::relight_into) writes: covered pixels × 3.
    pub fn output_len(&self) -> usize {
        self.renderer.output_len()
    }
}

#[cfg(test)]
mod tests;
