//! `cargo xtask publish`: commits a run of `cargo xtask paper` into the repository. It copies `report.md`,
//! `results.csv`, `params.json` (with the machine's absolute paths made relative to the repository) and every
//! PNG the report shows from the run's folder into `docs/results/<scale>/` (`quick` or `full`), and rewrites the
//! marked results block of that scale in the top-level `README.md` from the copied results: the README quotes the
//! committed runs and nothing else, and a test (`readme_quotes_the_committed_results`) fails when they differ.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use capture::Scale;

use crate::paper::params::scale_name;
use crate::paper::{budget_markdown, headline_markdown};

/// The scales a run can be published at (named in files by [`scale_name`]).
pub(crate) const PUBLISHED: [Scale; 2] = [Scale::Quick, Scale::Full];

/// The first line of the README's generated block of the run named `scale` (`quick` or `full`).
pub(crate) fn begin_marker(scale: &str) -> String {
    format!(
        "<!-- results:{scale}:begin (written by `cargo xtask publish`: edit nothing in here) -->"
    )
}

/// The last line of the README's generated block of the run named `scale`.
pub(crate) fn end_marker(scale: &str) -> String {
    format!("<!-- results:{scale}:end -->")
}

/// The committed run named `scale`, relative to the repository: `docs/results/<scale>`.
pub(crate) fn results_dir(scale: &str) -> String {
    format!("docs/results/{scale}")
}

/// Arguments of `cargo xtask publish`.
#[derive(Clone, Debug, clap::Args)]
pub(crate) struct PublishArgs {
    /// The folder of the run to publish (default: `<repo>/target/paper`).
    #[arg(long)]
    pub(crate) from: Option<PathBuf>,
}

/// Runs `cargo xtask publish`.
///
/// # Errors
/// If the run's files are missing or unreadable, its scale is neither `quick` nor `full`, or a file cannot be
/// written.
pub(crate) fn run(root: &Path, args: &PublishArgs) -> anyhow::Result<()> {
    let from = args.from.clone().unwrap_or_else(|| root.join("target/paper"));
    let read = |name: &str| {
        let p = from.join(name);
        std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))
    };
    let (report, csv, params) = (read("report.md")?, read("results.csv")?, read("params.json")?);
    let parsed: serde_json::Value = serde_json::from_str(&params).context("params.json")?;
    let Some(&scale) = PUBLISHED.iter().find(|&&s| parsed["scale"] == scale_name(s)) else {
        bail!(
            "{}: only a quick or full run is published (scale {})",
            from.display(),
            parsed["scale"]
        );
    };
    let name = scale_name(scale);
    let to = root.join(results_dir(name));
    std::fs::create_dir_all(&to).with_context(|| format!("creating {}", to.display()))?;
    let write = |name: &str, text: &str| {
        iai_io::write_atomic(to.join(name), text.as_bytes())
            .with_context(|| format!("writing {}", to.join(name).display()))
    };
    write("report.md", &relative_paths(&report, root))?;
    write("results.csv", &csv)?;
    write("params.json", &relative_paths(&params, root))?;
    for image in report_images(&report) {
        let (src, dst) = (from.join(&image), to.join(&image));
        if let Some(parent) = dst.parent() {
            std::fs::create_dir_all(parent)?;
        }
        std::fs::copy(&src, &dst).with_context(|| format!("copying {}", src.display()))?;
    }
    let readme_path = root.join("README.md");
    let readme = std::fs::read_to_string(&readme_path).context("reading README.md")?;
    let block = readme_block(scale, &csv, &parsed)?;
    let updated = replace_block(&readme, name, &block).with_context(|| {
        format!("README.md has no `{}` … `{}` block", begin_marker(name), end_marker(name))
    })?;
    iai_io::write_atomic(&readme_path, updated.as_bytes()).context("writing README.md")?;
    eprintln!("published {} into {} and README.md", from.display(), to.display());
    Ok(())
}

/// `params.json` with every occurrence of the repository's absolute path (and the trailing separator) removed,
/// so the committed file names files relative to the repository.
fn relative_paths(params: &str, root: &Path) -> String {
    let root = root.to_string_lossy();
    params.replace(&format!("{root}/"), "").replace(root.as_ref(), ".")
}

/// The PNG files `report.md` shows (`![…](path.png)`), relative to the report.
fn report_images(report: &str) -> Vec<String> {
    let mut out: Vec<String> = report
        .split("](")
        .skip(1)
        .filter_map(|rest| rest.split(')').next())
        .filter(|p| {
            p.ends_with(".png") && !p.contains("://") && !p.starts_with('/') && !p.contains("..")
        })
        .map(str::to_owned)
        .collect();
    out.sort();
    out.dedup();
    out
}

/// The README's results block of a run at `scale` from its `results.csv` and `params.json`: where it comes from,
/// the headline table and the best method per frame-time and byte budget, recomputed from the CSV.
pub(crate) fn readme_block(
    scale: Scale,
    csv: &str,
    params: &serde_json::Value,
) -> anyhow::Result<String> {
    let name = scale_name(scale);
    let dir = results_dir(name);
    let table = headline_markdown(scale, csv)?;
    let budgets = budget_markdown(scale, csv)?;
    let text = |v: &serde_json::Value| v.as_str().unwrap_or("?").to_owned();
    Ok(format!(
        "{}\nThe headline table of the committed {name} run ([{dir}/report.md]({dir}/report.md), which has every plot and the discussion; `results.csv` and `params.json` beside it): run {} at git `{}` on {} with {} threads. The \"paper\" columns are the seed paper's.\n\n{}\n\nThe method with the lowest mean image error (eq. 16) within each frame-time budget (median ms per frame on that machine: projection, selection and render) and each storage budget (bytes a frame needs stored), per setting, with that error (the report's section \"Every method at equal frame time and equal bytes\"; — where nothing fits or nothing was recorded):\n\n{}\n{}",
        begin_marker(name),
        text(&params["date"]),
        text(&params["git_revision"]),
        text(&params["machine"]["cpu"]),
        params["machine"]["threads"],
        table.trim_end(),
        budgets.trim_end(),
        end_marker(name),
    ))
}

/// Where the block of the run named `scale` lies in `readme` (its markers included), if it has one.
fn block_range(readme: &str, scale: &str) -> Option<std::ops::Range<usize>> {
    let (begin, end) = (begin_marker(scale), end_marker(scale));
    let start = readme.find(&begin)?;
    let end = readme[start..].find(&end)? + start + end.len();
    Some(start..end)
}

/// `readme` with the block of the run named `scale` (markers included) replaced by `block`; `None` without one.
pub(crate) fn replace_block(readme: &str, scale: &str, block: &str) -> Option<String> {
    let r = block_range(readme, scale)?;
    Some(format!("{}{block}{}", &readme[..r.start], &readme[r.end..]))
}

/// The block of the run named `scale` in `readme` (markers included), if any.
#[cfg(test)]
fn current_block<'a>(readme: &'a str, scale: &str) -> Option<&'a str> {
    block_range(readme, scale).map(|r| &readme[r])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each README block is exactly what `publish` writes from the committed run: its headline table is
    /// recomputed from `docs/results/<scale>/results.csv`, so a number typed into the README, or a CSV changed
    /// without re-publishing, fails here. The quick run is always committed; a full run's block is there exactly
    /// when its folder is.
    #[test]
    fn readme_quotes_the_committed_results() {
        let root = crate::repo_root();
        let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
        for scale in PUBLISHED {
            let name = scale_name(scale);
            let dir = root.join(results_dir(name));
            let block = current_block(&readme, name);
            if name != "quick" && !dir.join("results.csv").is_file() {
                assert!(block.is_none(), "README.md quotes a {name} run that is not committed");
                continue;
            }
            let block = block.unwrap_or_else(|| panic!("README.md has the {name} results block"));
            check_committed(&root, &dir, block, scale);
        }
    }

    /// The committed run in `dir` is what `block` quotes, shows only committed images and names no folder of
    /// the machine that ran it.
    fn check_committed(root: &Path, dir: &Path, block: &str, scale: Scale) {
        let csv = std::fs::read_to_string(dir.join("results.csv")).unwrap();
        let params: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("params.json")).unwrap())
                .unwrap();
        assert_eq!(block, readme_block(scale, &csv, &params).unwrap());
        // The committed report shows only files that are committed beside it.
        let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
        for image in report_images(&report) {
            assert!(dir.join(&image).is_file(), "{image} is shown by the report but not committed");
        }
        // And nothing committed names the folders of the machine that ran it.
        for name in ["params.json", "report.md"] {
            let text = std::fs::read_to_string(dir.join(name)).unwrap();
            assert!(!text.contains(&*root.to_string_lossy()), "absolute paths in {name}");
        }
    }

    #[test]
    fn blocks_are_replaced_and_images_found() {
        let (begin, end) = (begin_marker("quick"), end_marker("quick"));
        let full = format!("{}\nfull\n{}", begin_marker("full"), end_marker("full"));
        let readme = format!("a\n{begin}\nold\n{end}\n{full}\nb\n");
        assert_eq!(replace_block(&readme, "quick", "new").unwrap(), format!("a\nnew\n{full}\nb\n"));
        assert_eq!(
            replace_block(&readme, "full", "new").unwrap(),
            format!("a\n{begin}\nold\n{end}\nnew\nb\n")
        );
        assert!(replace_block("no block", "quick", "new").is_none());
        let report = "![x](fig13.png) ![y](figures/fig1.png) [z](https://e.com/a.png) ![w](../up.png) ![v](fig13.png)";
        assert_eq!(report_images(report), ["fig13.png", "figures/fig1.png"]);
        let params = r#"{"path": "/repo/target/paper/a.lmap", "root": "/repo"}"#;
        assert_eq!(
            relative_paths(params, Path::new("/repo")),
            r#"{"path": "target/paper/a.lmap", "root": "."}"#
        );
    }
}
