//! Dataset folders on disk: atomic builds with manifests (and the git revision they record), masks, pictures.

use std::path::{Path, PathBuf};

use anyhow::Context;
use iai_io::picture::PngOptions;
use iai_io::{Image, Mask, PictureOptions, Response};
use serde_json::{Value, json};

use super::config::CAPTURE_VERSION;
use super::index::StageReport;

/// A dataset folder being built: files go to a temporary folder that is renamed when complete.
pub(crate) struct Build {
    tmp: PathBuf,
    dir: PathBuf,
    name: String,
    params: Value,
    pub(crate) key: String,
    stages: Vec<StageReport>,
}

impl Build {
    pub(crate) fn start(
        out_dir: &Path,
        name: String,
        params: Value,
        key: String,
    ) -> anyhow::Result<Self> {
        let dir = out_dir.join(&name);
        let tmp = out_dir.join(format!(".tmp-{name}-{}", std::process::id()));
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).with_context(|| format!("removing {}", tmp.display()))?;
        }
        std::fs::create_dir_all(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        Ok(Self { tmp, dir, name, params, key, stages: Vec::new() })
    }

    pub(crate) fn path(&self, relative: &str) -> anyhow::Result<PathBuf> {
        let p = self.tmp.join(relative);
        if let Some(parent) = p.parent() {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("creating {}", parent.display()))?;
        }
        Ok(p)
    }

    pub(crate) fn stage(&mut self, name: &str, seconds: f64, rays: u64) {
        self.stages.push(StageReport { name: name.to_owned(), seconds, rays });
    }

    /// Writes the manifest and moves the folder into place; returns the stages.
    pub(crate) fn finish(
        self,
        kind: &str,
        repo_root: &Path,
        extra: Value,
    ) -> anyhow::Result<Vec<StageReport>> {
        let mut files = Vec::new();
        list_files(&self.tmp, &self.tmp, &mut files)?;
        let stages: Vec<Value> = self
            .stages
            .iter()
            .map(|s| {
                json!({
                    "stage": s.name,
                    "seconds": s.seconds,
                    "shadow_rays": s.rays,
                    "shadow_rays_per_second": if s.seconds > 0.0 { s.rays as f64 / s.seconds } else { 0.0 },
                })
            })
            .collect();
        let manifest = json!({
            "dataset": self.name,
            "kind": kind,
            "key_sha256": self.key,
            "capture_version": CAPTURE_VERSION,
            "params": self.params,
            "files": files.iter().map(|(p, b)| json!({"path": p, "bytes": b})).collect::<Vec<_>>(),
            "timings": stages,
            "threads": rayon::current_num_threads(),
            "git_revision": git_revision(repo_root),
            "created_unix_seconds": std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs()),
            "details": extra,
        });
        write_json(&self.tmp.join("manifest.json"), &manifest)?;
        if self.dir.exists() {
            std::fs::remove_dir_all(&self.dir)
                .with_context(|| format!("removing the old {}", self.dir.display()))?;
        }
        std::fs::rename(&self.tmp, &self.dir)
            .with_context(|| format!("moving {} into place", self.dir.display()))?;
        Ok(self.stages)
    }
}

pub(crate) fn list_files(
    root: &Path,
    dir: &Path,
    out: &mut Vec<(String, u64)>,
) -> anyhow::Result<()> {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .with_context(|| format!("listing {}", dir.display()))?
        .collect::<Result<_, _>>()?;
    entries.sort_by_key(|e| e.file_name());
    for e in entries {
        let path = e.path();
        if e.file_type()?.is_dir() {
            list_files(root, &path, out)?;
        } else {
            let rel = path.strip_prefix(root).unwrap_or(&path).to_string_lossy().replace('\\', "/");
            out.push((rel, e.metadata()?.len()));
        }
    }
    Ok(())
}

/// Writes `value` as pretty JSON with a final newline, atomically.
pub(crate) fn write_json(path: &Path, value: &Value) -> anyhow::Result<()> {
    let text = serde_json::to_string_pretty(value)? + "\n";
    iai_io::write_atomic(path, text.as_bytes())
        .with_context(|| format!("writing {}", path.display()))
}

/// The `manifest.json` of a complete dataset folder.
///
/// # Errors
/// A missing or unparsable manifest.
pub(crate) fn read_manifest(dir: &Path) -> anyhow::Result<serde_json::Value> {
    let path = dir.join("manifest.json");
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))
}

pub(crate) fn is_complete(dir: &Path) -> bool {
    dir.join("manifest.json").is_file()
}

/// Writes a coverage mask as an 8-bit grey PNG (255 = covered).
pub(crate) fn write_mask(mask: &Mask, path: &Path) -> anyhow::Result<()> {
    let image = Image::from_fn(mask.width(), mask.height(), 1, |x, y, px| {
        px[0] = if mask.is_covered(x, y) { 1.0 } else { 0.0 };
    });
    image
        .write_png(path, &PngOptions { transfer: Response::Linear, ..PngOptions::default() })
        .with_context(|| format!("writing {}", path.display()))
}

/// Reads a mask written by the capture (`mask.png`).
///
/// # Errors
/// If the file cannot be read.
pub(crate) fn read_mask(path: &Path) -> anyhow::Result<Mask> {
    let options = PictureOptions { response: Response::Linear, ..PictureOptions::default() };
    let picture = iai_io::read_picture(path, &options)
        .with_context(|| format!("reading {}", path.display()))?;
    let image = picture.image;
    Ok(Mask::from_fn(image.width(), image.height(), |x, y| image.pixel(x, y)[0] > 0.5))
}

/// A full image from covered-pixel values (`covered × 3`), background 0.
pub(crate) fn full_image(mask: &Mask, covered: &[f32]) -> Image {
    let mut image = Image::from_fn(mask.width(), mask.height(), 3, |_, _, _| {});
    let w = mask.width() as usize;
    for (k, (x, y)) in mask.covered_pixels().enumerate() {
        let i = (y as usize * w + x as usize) * 3;
        image.pixels_mut()[i..i + 3].copy_from_slice(&covered[3 * k..3 * k + 3]);
    }
    image
}

/// A PNG preview of a linear image, exposed so that its mean over the covered pixels maps to 0.18.
pub(crate) fn write_preview_png(
    image: &Image,
    covered_mean: f64,
    path: &Path,
) -> anyhow::Result<()> {
    let exposure_ev = if covered_mean > 0.0 { (0.18 / covered_mean).log2() as f32 } else { 0.0 };
    image
        .write_png(path, &PngOptions { exposure_ev, ..PngOptions::default() })
        .with_context(|| format!("writing {}", path.display()))
}

pub(crate) fn mean(values: &[f32]) -> f64 {
    values.iter().map(|&v| f64::from(v)).sum::<f64>() / values.len().max(1) as f64
}

pub(crate) fn frame_file(lighting: &str, t: usize) -> String {
    format!("frames/{lighting}/{t:04}.exr")
}

/// The git revision of the repository (with `-dirty` if the work tree has changes), or `unknown`.
pub fn git_revision(repo_root: &Path) -> String {
    let git = |args: &[&str]| {
        std::process::Command::new("git")
            .arg("-C")
            .arg(repo_root)
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned())
    };
    match git(&["rev-parse", "HEAD"]) {
        Some(rev) => {
            let dirty = git(&["status", "--porcelain"]).is_some_and(|s| !s.is_empty());
            if dirty { format!("{rev}-dirty") } else { rev }
        }
        None => "unknown".into(),
    }
}

/// Writes the convergence check's images (per control, its frames of covered pixels × 3) to `path` as
/// little-endian f32, frame after frame, control after control; returns the manifest details that
/// [`read_convergence`] checks them against (counts, byte length, SHA-256).
pub(crate) fn write_convergence(
    path: &Path,
    images: &[crate::datasets::ConvergenceControl],
) -> anyhow::Result<Value> {
    let mut bytes = Vec::new();
    let mut controls = Vec::new();
    for (frames, directions) in images {
        let values = frames.first().map_or(0, Vec::len);
        anyhow::ensure!(frames.iter().all(|f| f.len() == values), "frames of unequal size");
        frames.iter().flatten().for_each(|v| bytes.extend_from_slice(&v.to_le_bytes()));
        controls.push(
            json!({"directions": directions, "frames": frames.len(), "values_per_frame": values}),
        );
    }
    iai_io::write_atomic(path, &bytes).with_context(|| format!("writing {}", path.display()))?;
    Ok(json!({
        "images": "images.f32",
        "bytes": bytes.len(),
        "sha256": crate::hash::bytes_sha256(&bytes),
        "controls": controls,
    }))
}

/// Reads the images [`write_convergence`] wrote in the complete folder `dir`, checked against its manifest:
/// the byte length (before anything is allocated from it), the SHA-256, and every value finite.
///
/// # Errors
/// A missing or inconsistent manifest, a file of another length or hash, or a non-finite value.
pub(crate) fn read_convergence(
    dir: &Path,
) -> anyhow::Result<Vec<crate::datasets::ConvergenceControl>> {
    let manifest = read_manifest(dir)?;
    let details = &manifest["details"];
    let path = dir.join("images.f32");
    let bad = || format!("{}: manifest does not describe its images", dir.display());
    let mut layout = Vec::new();
    let mut expected = 0u64;
    for c in details["controls"].as_array().with_context(bad)? {
        let count = |k: &str| c[k].as_u64().with_context(bad);
        let (directions, frames, values) =
            (count("directions")?, count("frames")?, count("values_per_frame")?);
        let bytes = frames.checked_mul(values).and_then(|v| v.checked_mul(4)).with_context(bad)?;
        expected = expected.checked_add(bytes).with_context(bad)?;
        layout.push((directions as usize, frames as usize, values as usize));
    }
    let length =
        std::fs::metadata(&path).with_context(|| format!("reading {}", path.display()))?.len();
    anyhow::ensure!(
        length == expected && details["bytes"].as_u64() == Some(expected),
        "{}: {length} bytes, the manifest says {expected}",
        path.display()
    );
    let bytes = std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
    anyhow::ensure!(
        details["sha256"].as_str() == Some(crate::hash::bytes_sha256(&bytes).as_str()),
        "{}: SHA-256 does not match its manifest",
        path.display()
    );
    let mut values = bytes.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]));
    let mut out = Vec::with_capacity(layout.len());
    for (directions, frames, count) in layout {
        let frames: Vec<Vec<f32>> =
            (0..frames).map(|_| values.by_ref().take(count).collect()).collect();
        anyhow::ensure!(
            frames.iter().flatten().all(|v| v.is_finite()),
            "{}: a non-finite value",
            path.display()
        );
        out.push((frames, directions));
    }
    Ok(out)
}
