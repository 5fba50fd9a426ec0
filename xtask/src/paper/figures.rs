//! The image figures (Figs. 1, 16, 17, 18): the control, CSW and IsoSW at 49, 60, 100 and 200 coefficients,
//! each with its eq. 16 error, and the false-colour error images, saved as PNG and EXR panels and a montage.

use std::path::Path;

use anyhow::Context;
use capture::Datasets;
use iai_io::{EnvMap, Image, LmapReader};
use relight::metrics::image_error;
use relight::{Background, Priority, Relighter};
use report::{Colormap, ErrorImage, ErrorScale, ImageFigure, ToneMap};

use super::config::{FIGURE_COUNTS, PaperConfig};
use super::method::Method;

/// One image figure of the paper.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct FigureSpec {
    /// File stem (`fig16`).
    pub(crate) name: &'static str,
    /// What the paper's figure shows.
    pub(crate) title: &'static str,
    /// The scene.
    pub(crate) scene: &'static str,
    /// The lighting.
    pub(crate) lighting: &'static str,
}

/// The four image figures.
pub(crate) const FIGURES: [FigureSpec; 4] = [
    FigureSpec {
        name: "fig1",
        title: "Fig. 1: BUNNY under an area light from above (zenith disc)",
        scene: "bunny",
        lighting: "zenith-disc",
    },
    FigureSpec {
        name: "fig16",
        title: "Fig. 16: TEAPOT under GRACE (studio stand-in), frame 0",
        scene: "teapot",
        lighting: "grace",
    },
    FigureSpec {
        name: "fig17",
        title: "Fig. 17: BUNNY under ST. PETER (courtyard stand-in), frame 0",
        scene: "bunny",
        lighting: "stpeter",
    },
    FigureSpec {
        name: "fig18",
        title: "Fig. 18: TEAPOT under a strong area light at a cube-face centre (the cube map's largest texels: CSW's worst case; every placement is measured below)",
        scene: "teapot",
        lighting: "face-disc",
    },
];

/// What one figure measured: (method, count, eq. 16 error) per panel.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct FigureResult {
    /// The figure.
    pub(crate) spec: FigureSpec,
    /// The montage PNG.
    pub(crate) montage: std::path::PathBuf,
    /// (method, coefficients, eq. 16 error).
    pub(crate) errors: Vec<(Method, usize, f64)>,
}

/// The rendered panels of one figure, collected while each lightmap set is open.
#[derive(Debug)]
pub(crate) struct Panels {
    /// The figure.
    pub(crate) spec: FigureSpec,
    control: Option<Image>,
    dense: usize,
    panels: Vec<(Method, usize, Image, f64)>,
}

impl Panels {
    /// No panels yet.
    pub(crate) fn new(spec: FigureSpec) -> Panels {
        Panels { spec, control: None, dense: 0, panels: Vec::new() }
    }

    /// Renders this figure's panels of `method` from `lmap` (the scene's set at the main N): the lighting's
    /// frame 0 at each of [`FIGURE_COUNTS`] below M, area-weighted, with its eq. 16 error.
    ///
    /// # Errors
    /// Missing datasets, read or render errors.
    pub(crate) fn render(
        &mut self,
        cfg: &PaperConfig,
        data: &Datasets,
        method: Method,
        lmap: &LmapReader,
    ) -> anyhow::Result<()> {
        let spec = self.spec;
        let lighting = data
            .lighting(spec.lighting)
            .with_context(|| format!("no lighting {}", spec.lighting))?;
        let map: EnvMap = lighting.load_map()?;
        let angle = lighting.angle_rad(0);
        let control_set =
            data.control(spec.scene).with_context(|| format!("no {} control", spec.scene))?;
        let control = control_set.load_frame(spec.lighting, 0)?;
        self.dense = control_set.dense;
        let black = Background::Color([0.0; 3]);
        let builder = Relighter::builder()
            .select(Priority::Area)
            .sampling(cfg.sampling)
            .skip_zero_lightmaps(cfg.skip_zero_lightmaps);
        let env = builder.build(lmap)?.environment(&map)?;
        for &count in FIGURE_COUNTS.iter().filter(|&&c| c < lmap.lightmap_count()) {
            let mut relighter = builder.terms(count).build(lmap)?;
            let mut covered = vec![0.0; relighter.output_len()];
            relighter.relight_into(&env, angle, &mut covered)?;
            lmap.release_resident()?;
            let error = image_error(&covered, &control)?;
            let layout = relighter.renderer().layout();
            if self.control.is_none() {
                self.control = Some(layout.compose(&control, &black)?);
            }
            self.panels.push((method, count, layout.compose(&covered, &black)?, error));
        }
        Ok(())
    }

    /// Writes the figure into `dir`: the control, CSW's row, IsoSW's row, and their error images on one
    /// false-colour scale (the 99th percentile of all of them).
    ///
    /// # Errors
    /// If nothing was rendered, or writing fails.
    pub(crate) fn finish(self, dir: &Path) -> anyhow::Result<FigureResult> {
        let spec = self.spec;
        let control_image = self.control.context("no figure counts below M")?;
        let panels = self.panels;
        let error_images = panels
            .iter()
            .map(|(_, _, img, _)| ErrorImage::relative(img, &control_image))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let refs: Vec<&ErrorImage> = error_images.iter().collect();
        let scale = ErrorScale::from_percentile(&refs, 0.99, Colormap::Viridis);
        let columns = 1 + FIGURE_COUNTS.len();
        let mut fig = ImageFigure::new(dir, spec.name, columns, ToneMap::auto(&control_image))
            .title(spec.title)
            .error_scale(scale);
        let dense = format!("{} lights", self.dense);
        fig.hdr("control", &control_image, &["control", &dense])?;
        let mut errors = Vec::new();
        for method in [Method::Csw, Method::IsoSw] {
            if method == Method::IsoSw {
                fig.blank();
            }
            for (m, count, img, error) in panels.iter().filter(|p| p.0 == method) {
                let key = format!("{}_{count}", m.label().to_lowercase());
                fig.hdr(
                    &key,
                    img,
                    &[
                        &format!("{}, {count} coefficients", m.label()),
                        &format!("eq. 16 error {error:.2e}"),
                    ],
                )?;
                errors.push((*m, *count, *error));
            }
        }
        for method in [Method::Csw, Method::IsoSw] {
            fig.blank();
            for ((m, count, _, _), err) in
                panels.iter().zip(&error_images).filter(|p| p.0.0 == method)
            {
                let key = format!("{}_{count}_err", m.label().to_lowercase());
                fig.error(&key, err, &[&format!("|{} − control|, {count}", m.label())])?;
            }
        }
        let files = fig.finish()?;
        Ok(FigureResult { spec, montage: files.montage, errors })
    }
}
