//! `cargo xtask publish`: commits a run of `cargo xtask paper` into the repository. It copies `report.md`,
//! `results.csv`, `params.json` (with the machine's absolute paths made relative to the repository) and every
//! PNG the report shows from the run's folder into `docs/results/<scale>/`, and rewrites the marked results block
//! of the top-level `README.md` from the copied results: the README quotes the committed run and nothing else,
//! and a test (`readme_quotes_the_committed_results`) fails when the two differ.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};

use crate::paper::{budget_markdown, headline_markdown};

/// The first line of the README's generated block.
pub(crate) const BEGIN: &str =
    "<!-- results:quick:begin (written by `cargo xtask publish`: edit nothing in here) -->";
/// The last line of the README's generated block.
pub(crate) const END: &str = "<!-- results:quick:end -->";

/// The committed quick run, relative to the repository.
pub(crate) const QUICK_DIR: &str = "docs/results/quick";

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
/// If the run's files are missing or unreadable, its scale is not `quick`, or a file cannot be written.
pub(crate) fn run(root: &Path, args: &PublishArgs) -> anyhow::Result<()> {
    let from = args.from.clone().unwrap_or_else(|| root.join("target/paper"));
    let read = |name: &str| {
        let p = from.join(name);
        std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))
    };
    let (report, csv, params) = (read("report.md")?, read("results.csv")?, read("params.json")?);
    let parsed: serde_json::Value = serde_json::from_str(&params).context("params.json")?;
    if parsed["scale"] != "quick" {
        bail!("{}: only a quick run is published (scale {})", from.display(), parsed["scale"]);
    }
    let to = root.join(QUICK_DIR);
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
    let block = readme_block(&csv, &parsed)?;
    let updated = replace_block(&readme, &block)
        .with_context(|| format!("README.md has no `{BEGIN}` … `{END}` block"))?;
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

/// The README's results block from a run's `results.csv` and `params.json`: where it comes from, the
/// headline table and the best method per frame-time and byte budget, recomputed from the CSV.
pub(crate) fn readme_block(csv: &str, params: &serde_json::Value) -> anyhow::Result<String> {
    let table = headline_markdown(csv)?;
    let budgets = budget_markdown(csv)?;
    let text = |v: &serde_json::Value| v.as_str().unwrap_or("?").to_owned();
    Ok(format!(
        "{BEGIN}\nThe headline table of the committed quick run ([{QUICK_DIR}/report.md]({QUICK_DIR}/report.md), which has every plot and the discussion; `results.csv` and `params.json` beside it): run {} at git `{}` on {} with {} threads. The \"paper\" columns are the seed paper's.\n\n{}\n\nThe method with the lowest mean image error (eq. 16) within each frame-time budget (median ms per frame on that machine: projection, selection and render) and each storage budget (bytes a frame needs stored), per setting, with that error (the report's section \"Every method at equal frame time and equal bytes\"; — where nothing fits or nothing was recorded):\n\n{}\n{END}",
        text(&params["date"]),
        text(&params["git_revision"]),
        text(&params["machine"]["cpu"]),
        params["machine"]["threads"],
        table.trim_end(),
        budgets.trim_end()
    ))
}

/// Where the block between [`BEGIN`] and [`END`] (inclusive) lies in `readme`, if it has one.
fn block_range(readme: &str) -> Option<std::ops::Range<usize>> {
    let start = readme.find(BEGIN)?;
    let end = readme[start..].find(END)? + start + END.len();
    Some(start..end)
}

/// `readme` with its block between [`BEGIN`] and [`END`] (inclusive) replaced by `block`; `None` without one.
pub(crate) fn replace_block(readme: &str, block: &str) -> Option<String> {
    let r = block_range(readme)?;
    Some(format!("{}{block}{}", &readme[..r.start], &readme[r.end..]))
}

/// The block of `readme` between [`BEGIN`] and [`END`] (inclusive), if any.
#[cfg(test)]
fn current_block(readme: &str) -> Option<&str> {
    block_range(readme).map(|r| &readme[r])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The README's block is exactly what `publish` writes from the committed run: its headline table is
    /// recomputed from `docs/results/quick/results.csv`, so a number typed into the README, or a CSV changed
    /// without re-publishing, fails here.
    #[test]
    fn readme_quotes_the_committed_results() {
        let root = crate::repo_root();
        let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
        let block = current_block(&readme).expect("README.md has the results block");
        let dir = root.join(QUICK_DIR);
        let csv = std::fs::read_to_string(dir.join("results.csv")).unwrap();
        let params: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("params.json")).unwrap())
                .unwrap();
        assert_eq!(block, readme_block(&csv, &params).unwrap());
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
        let readme = format!("a\n{BEGIN}\nold\n{END}\nb\n");
        assert_eq!(replace_block(&readme, "new").unwrap(), "a\nnew\nb\n");
        assert!(replace_block("no block", "new").is_none());
        let report = "![x](fig13.png) ![y](figures/fig1.png) [z](https://e.com/a.png) ![w](../up.png) ![v](fig13.png)";
        assert_eq!(report_images(report), ["fig13.png", "figures/fig1.png"]);
        let params = r#"{"path": "/repo/target/paper/a.lmap", "root": "/repo"}"#;
        assert_eq!(
            relative_paths(params, Path::new("/repo")),
            r#"{"path": "target/paper/a.lmap", "root": "."}"#
        );
    }
}
