//! `cargo xtask bench-frame`: every number issue 15 asks of a frame in one run and one report — the lighting work
//! against the render at N = 32 and 64 with the setup of a new map (`relight` bench `lighting`), the render of
//! every stored encoding against the streaming bandwidth with its image error (bench `render`, the
//! compressed-form table), and the decoding kernels of the portable build (run-time dispatch) against a build
//! for the running CPU (bench `render_kernels`, built twice).
//!
//! Each bench prints its own closing table; this runs them one after the other on the same machine, keeps their
//! output verbatim, and adds the one comparison no single bench can make: the portable kernels' time over the
//! native build's, kernel by kernel, the minimum over `--rounds` alternating runs of each binary (robust to the
//! bursts of a shared machine). The native build goes to its own target folder (`target/bench-native`), so the
//! workspace's default build stays portable.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, bail};

/// Arguments of `cargo xtask bench-frame`.
#[derive(Clone, Debug, clap::Args)]
pub(crate) struct BenchArgs {
    /// Alternating runs of the portable and the native kernel benchmark.
    #[arg(long, default_value_t = 3)]
    pub(crate) rounds: usize,
    /// Skip the render benchmark (it writes a 2.4 GB `.iai` and about 6 GB of lightmaps the first time, kept in
    /// `OUT/render-data` for the next run, and runs criterion's measurements: the longest part).
    #[arg(long)]
    pub(crate) skip_render: bool,
    /// Output directory (default: `<repo>/target/bench-frame`); the report is `OUT/report.md`.
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
}

/// Runs the benches and writes the report; returns its path.
///
/// # Errors
/// If a bench fails to build or run, or its output has no closing table.
pub(crate) fn run(root: &Path, args: &BenchArgs) -> anyhow::Result<PathBuf> {
    let out = args.out.clone().unwrap_or_else(|| root.join("target").join("bench-frame"));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let start = Instant::now();
    let mut raw = String::new();
    let native_dir = root.join("target").join("bench-native");
    let mut portable_runs = Vec::new();
    let mut native_runs = Vec::new();
    for round in 0..args.rounds.max(1) {
        eprintln!(
            "round {} of {}: render_kernels, portable and native",
            round + 1,
            args.rounds.max(1)
        );
        let p = bench(root, "render_kernels", &[], None)?;
        let n = bench(
            root,
            "render_kernels",
            &[("RUSTFLAGS", "-C target-cpu=native")],
            Some(&native_dir),
        )?;
        let _ = writeln!(
            raw,
            "\n### render_kernels, portable build, round {}\n\n```\n{}\n```",
            round + 1,
            p.trim()
        );
        let _ = writeln!(
            raw,
            "\n### render_kernels, native build, round {}\n\n```\n{}\n```",
            round + 1,
            n.trim()
        );
        portable_runs.push(kernel_rows(&p)?);
        native_runs.push(kernel_rows(&n)?);
    }
    eprintln!("lighting");
    let lighting = bench(root, "lighting", &[], None)?;
    let _ = writeln!(raw, "\n### lighting\n\n```\n{}\n```", lighting.trim());
    let render = if args.skip_render {
        None
    } else {
        eprintln!("render (criterion measurements; data in {})", out.join("render-data").display());
        std::fs::create_dir_all(out.join("render-data"))?;
        let data = out.join("render-data");
        let text =
            bench_full(root, "render", &[("RELIGHT_BENCH_DIR", data.to_str().unwrap_or("."))])?;
        let _ = writeln!(raw, "\n### render\n\n```\n{}\n```", text.trim());
        Some(text)
    };
    let mut report = String::new();
    let _ =
        writeln!(report, "# A frame's budget: lighting, render, encodings and builds in one run\n");
    let _ = writeln!(
        report,
        "`cargo xtask bench-frame{}{}`, {} on {} ({} threads), {:.0} s in all. Raw output of every bench below; \
         compare rows of this run, not runs.\n",
        if args.skip_render { " --skip-render" } else { "" },
        if args.rounds == 3 { String::new() } else { format!(" --rounds {}", args.rounds) },
        crate::paper::params::utc_now(),
        crate::paper::params::cpu_model(),
        std::thread::available_parallelism().map_or(0, usize::from),
        start.elapsed().as_secs_f64()
    );
    let _ = writeln!(report, "## Lighting work against the render, and setup\n");
    for line in lighting.lines().filter(|l| l.contains("area sampling: lighting work")) {
        let _ = writeln!(report, "- {}", line.trim());
    }
    if let Some(render) = &render {
        let _ = writeln!(
            report,
            "\n## Every encoding: time, bytes, share of the streaming bandwidth, image error\n"
        );
        for line in render.lines().filter(|l| l.starts_with('|') || l.starts_with("streaming read"))
        {
            let _ = writeln!(report, "{line}");
        }
    }
    let _ = writeln!(report, "\n## Portable build (run-time dispatch) against a native build\n");
    let _ = writeln!(
        report,
        "ns per stored value, minimum over {} rounds of each binary; native: `RUSTFLAGS=\"-C target-cpu=native\"`.\n",
        args.rounds.max(1)
    );
    report.push_str(&portable_table(&portable_runs, &native_runs));
    let _ = writeln!(report, "\n## Raw output\n{raw}");
    let path = out.join("report.md");
    iai_io::write_atomic(&path, report.as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(path)
}

/// `cargo bench -p relight --bench NAME -- zzz-nomatch` (criterion's own measurements skipped; the bench's
/// closing table still runs), its stdout and stderr.
fn bench(
    root: &Path,
    name: &str,
    env: &[(&str, &str)],
    target: Option<&Path>,
) -> anyhow::Result<String> {
    let mut c = cargo(root, name, env, target);
    c.args(["--", "zzz-nomatch"]);
    output(c, name)
}

/// `cargo bench -p relight --bench NAME` with criterion's measurements, its stdout and stderr.
fn bench_full(root: &Path, name: &str, env: &[(&str, &str)]) -> anyhow::Result<String> {
    output(cargo(root, name, env, None), name)
}

fn cargo(root: &Path, name: &str, env: &[(&str, &str)], target: Option<&Path>) -> Command {
    let mut c = Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()));
    c.current_dir(root).args(["bench", "-q", "-p", "relight", "--bench", name]);
    for (k, v) in env {
        c.env(k, v);
    }
    if let Some(t) = target {
        c.env("CARGO_TARGET_DIR", t);
    }
    c
}

fn output(mut c: Command, name: &str) -> anyhow::Result<String> {
    let out = c.output().with_context(|| format!("running the {name} bench"))?;
    let text =
        format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    if !out.status.success() {
        bail!("the {name} bench failed ({}):\n{text}", out.status);
    }
    Ok(text)
}

/// The rows of `render_kernels`' closing table: (set, baseline ns/value, best ns/value).
fn kernel_rows(text: &str) -> anyhow::Result<Vec<(String, f64, f64)>> {
    let rows: Vec<(String, f64, f64)> = text
        .lines()
        .skip_while(|l| !l.starts_with("| set | values |"))
        .skip(2)
        .map_while(|l| {
            let cells: Vec<&str> = l.trim().trim_matches('|').split('|').map(str::trim).collect();
            Some((
                cells.first()?.to_string(),
                cells.get(2)?.parse().ok()?,
                cells.get(3)?.parse().ok()?,
            ))
        })
        .collect();
    if rows.is_empty() {
        bail!("no kernel table in the render_kernels output:\n{text}");
    }
    Ok(rows)
}

/// The side-by-side table: per kernel, the minimum over rounds of the portable build's baseline and best, the
/// native build's best (both of its choices compile to the same code), and portable best ÷ native.
fn portable_table(
    portable: &[Vec<(String, f64, f64)>],
    native: &[Vec<(String, f64, f64)>],
) -> String {
    let min_of =
        |runs: &[Vec<(String, f64, f64)>], set: &str, pick: fn(&(String, f64, f64)) -> f64| {
            runs.iter().flatten().filter(|r| r.0 == set).map(pick).fold(f64::INFINITY, f64::min)
        };
    let mut s = String::from(
        "| kernel | portable, baseline | portable, best | native | portable best ÷ native |\n|---|---:|---:|---:|---:|\n",
    );
    let mut ratios = Vec::new();
    for (set, _, _) in portable.first().map(Vec::as_slice).unwrap_or_default() {
        let base = min_of(portable, set, |r| r.1);
        let best = min_of(portable, set, |r| r.2);
        let nat = min_of(native, set, |r| r.2);
        ratios.push(best / nat);
        let _ = writeln!(s, "| {set} | {base:.3} | {best:.3} | {nat:.3} | {:.2} |", best / nat);
    }
    let (lo, hi) =
        ratios.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &r| (a.min(r), b.max(r)));
    let within = ratios.iter().filter(|&&r| r <= 1.10).count();
    let _ = writeln!(
        s,
        "\nPortable best ÷ native: {lo:.2}–{hi:.2} over {} kernels; within 10 % (≤ 1.10, issue 15's goal) for {within} of them.",
        ratios.len()
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    const OUTPUT: &str = "noise\n| set | values | renderer, baseline ns/value | renderer, best ns/value | baseline ÷ best | BlockSum ns/value | plain loop ns/value | plain ÷ BlockSum |\n|---|---:|---:|---:|---:|---:|---:|---:|\n| dense f32 rgb | 294912 | 0.150 | 0.130 | 1.15× | 0.1 | 0.1 | 1.0× |\n| dense f16 rgb | 294912 | 0.280 | 0.160 | 1.75× |  |  |  |\n\nafter";

    #[test]
    fn kernel_rows_read_the_closing_table() {
        let rows = kernel_rows(OUTPUT).unwrap();
        assert_eq!(
            rows,
            vec![("dense f32 rgb".into(), 0.150, 0.130), ("dense f16 rgb".into(), 0.280, 0.160)]
        );
        assert!(kernel_rows("no table here").is_err());
    }

    #[test]
    fn the_table_takes_minima_over_rounds_and_counts_the_goal() {
        let p1 = kernel_rows(OUTPUT).unwrap();
        let mut p2 = p1.clone();
        p2[1].2 = 0.150;
        let native =
            vec![vec![("dense f32 rgb".into(), 0.1, 0.100), ("dense f16 rgb".into(), 0.2, 0.140)]];
        let t = portable_table(&[p1, p2], &native);
        assert!(t.contains("| dense f32 rgb | 0.150 | 0.130 | 0.100 | 1.30 |"), "{t}");
        assert!(t.contains("| dense f16 rgb | 0.280 | 0.150 | 0.140 | 1.07 |"), "{t}");
        assert!(
            t.contains(
                "1.07–1.30 over 2 kernels; within 10 % (≤ 1.10, issue 15's goal) for 1 of them"
            ),
            "{t}"
        );
    }
}
