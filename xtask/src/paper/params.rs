//! `params.json`: every parameter of a run with the machine and the git revision, and the facts both it and
//! `report.md` state (the command, the CPU, the date).

use anyhow::Context;
use capture::{Datasets, Scale, grid_label};
use serde_json::json;

use super::config::{FIGURE_COUNTS, PARETO_COUNTS, PaperConfig};
use super::lightmaps::LmapFile;
use super::outcome::PaperOutcome;

/// The CPU model from `/proc/cpuinfo` (`unknown` elsewhere).
pub(crate) fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|v| v.trim().to_owned())
        })
        .unwrap_or_else(|| "unknown".into())
}

/// The system's load averages over the last 1, 5 and 15 minutes (`/proc/loadavg`), `None` where unreadable:
/// how busy the shared machine was while a run timed its frames.
pub(crate) fn load_average() -> Option<[f64; 3]> {
    let text = std::fs::read_to_string("/proc/loadavg").ok()?;
    let mut values = text.split_whitespace().map(|v| v.parse::<f64>().ok());
    Some([values.next()??, values.next()??, values.next()??])
}

/// The load sentence of a report: `load average over the last 15 minutes at the end: 1.3 (2 logical CPUs)`.
pub(crate) fn load_text() -> String {
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    match load_average() {
        Some([_, _, fifteen]) => {
            format!(
                "load average over the last 15 minutes at the end: {fifteen:.1} ({cpus} logical CPUs)"
            )
        }
        None => "load average unknown".to_owned(),
    }
}

/// The process's peak resident set so far in bytes (`VmHWM` of `/proc/self/status`), `None` where unreadable.
/// Pages of memory-mapped files the run touched count in it.
pub(crate) fn peak_resident_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

/// The bytes on disk of the datasets and lightmap sets a run used: what a run at its scale needs free.
///
/// # Errors
/// If a dataset folder cannot be listed or a set's size read.
pub(crate) fn disk_bytes(data: &Datasets, lmaps: &[LmapFile]) -> anyhow::Result<u64> {
    let mut bytes = data.disk_bytes()?;
    for l in lmaps {
        bytes += std::fs::metadata(&l.path)
            .with_context(|| format!("reading {}", l.path.display()))?
            .len();
    }
    Ok(bytes)
}

/// The resources sentence of a report: `peak resident memory 1.23 GB; the datasets and lightmaps it used take
/// 45.6 GB of disk`.
pub(crate) fn resources_text(o: &PaperOutcome) -> String {
    let gb = |b: u64| b as f64 / 1e9;
    let rss = o.peak_resident_bytes.map_or_else(
        || "peak resident memory unknown".to_owned(),
        |b| format!("peak resident memory {:.2} GB", gb(b)),
    );
    format!("{rss}; the datasets and lightmaps it used take {:.1} GB of disk", gb(o.disk_bytes))
}

/// The current UTC date and time, `YYYY-MM-DD HH:MM UTC`.
pub(crate) fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil from days (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let mo = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(mo <= 2);
    format!("{y:04}-{mo:02}-{d:02} {:02}:{:02} UTC", rem / 3600, rem % 3600 / 60)
}

/// The name of a scale in `params.json`, the command line and `docs/results/<name>`.
pub(crate) fn scale_name(s: Scale) -> &'static str {
    match s {
        Scale::Quick => "quick",
        Scale::Full => "full",
        Scale::Smoke => "smoke",
    }
}

pub(crate) fn params_json(
    cfg: &PaperConfig,
    data: &Datasets,
    o: &PaperOutcome,
) -> anyhow::Result<serde_json::Value> {
    Ok(json!({
        "command": command(cfg),
        "scale": scale_name(cfg.scale),
        "date": utc_now(),
        "git_revision": o.git_revision,
        "machine": { "cpu": cpu_model(), "threads": rayon::current_num_threads(), "logical_cpus": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1), "load_average_1_5_15_min_at_end": load_average(), "peak_resident_bytes": o.peak_resident_bytes },
        "disk_bytes": o.disk_bytes,
        "capture": {
            "resolution": cfg.capture.resolution,
            "cell_samples": cfg.capture.cell_samples,
            "iais": data.iais.iter().map(|i| json!({"scene": i.scene, "grid": grid_label(&i.grid), "path": i.path, "cached": i.cached})).collect::<Vec<_>>(),
            "controls": data.controls.iter().map(|c| json!({"scene": c.scene, "dense": c.dense, "dir": c.dir, "cached": c.cached})).collect::<Vec<_>>(),
            "lightings": data.lightings.iter().map(|l| json!({"name": l.name(), "map": l.sequence.env.name(), "file": l.map_path, "frames": l.frames(), "step_deg": l.sequence.step_deg, "clamped_negative": l.clamped_negative})).collect::<Vec<_>>(),
            "materials": "see each IAI's manifest.json",
        },
        "lightmaps": o.lmaps.iter().map(|l| json!({"scene": l.scene, "basis": l.label, "n": l.n(), "path": l.path, "iai": l.iai, "cached": l.cached, "build_seconds": l.seconds, "options": format!("{:?}", l.options)})).collect::<Vec<_>>(),
        "experiments": {
            "n": cfg.n, "n_fine": cfg.n_fine, "sh_order": cfg.sh_order,
            "counts": cfg.counts, "sh_counts": cfg.sh_counts(),
            "pareto_counts": PARETO_COUNTS, "figure_counts": FIGURE_COUNTS,
            "image_frame_stride": cfg.frame_stride, "lighting_frame_stride": cfg.lighting_frame_stride,
            "timing_frames": cfg.timing_frames, "brute_timing_frames": cfg.brute_timing_frames,
            "dense_lighting_directions": cfg.dense_lighting,
            "sampling": format!("{:?}", cfg.sampling),
            "skip_zero_lightmaps": cfg.skip_zero_lightmaps,
            "selection_default": "area-weighted |mu_k| A_k (the paper's)",
        },
        "stages": o.stages.iter().map(|s| json!({"name": s.name, "seconds": s.seconds})).collect::<Vec<_>>(),
        "wall_seconds": o.seconds,
    }))
}

pub(crate) fn command(cfg: &PaperConfig) -> String {
    format!(
        "cargo xtask paper --{}{}",
        scale_name(cfg.scale),
        if cfg.fresh { " --fresh" } else { "" }
    )
}
