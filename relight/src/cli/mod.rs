//! The command line: the argument definitions (clap derive) and the dispatch to one module per subcommand;
//! what the subcommands share (opening files, reading environment maps, writing pictures, progress bars) is in
//! `common`, which no subcommand module reaches past.

mod brute;
mod build;
mod common;
mod import;
mod info;
mod render;
mod view;

use std::ffi::OsString;

use clap::{Parser, Subcommand};

use common::Progress;

/// Relight an illumination adjustable image (IAI) under HDR environment lighting with spherical wavelets on
/// the isocube (IsoSW) or the cube map (CSW), or with spherical harmonics.
///
/// A typical session: `relight import` (captured pictures) or a rendered `.iai`, then `relight build` once,
/// then `relight render` or `relight sequence` as often as you like, or `relight view` to turn the
/// environment by dragging in a web browser. `relight info` tells what a file holds.
#[derive(Debug, Parser)]
#[command(name = "relight", version, max_term_width = 100)]
pub(crate) struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Draw no progress bars.
    #[arg(long, short, global = true)]
    quiet: bool,
}

#[derive(Debug, Subcommand)]
enum Command {
    Import(import::ImportArgs),
    Build(build::BuildArgs),
    Render(render::RenderArgs),
    Sequence(render::SequenceArgs),
    Info(info::InfoArgs),
    Brute(brute::BruteArgs),
    Merge(build::MergeArgs),
    View(view::ViewArgs),
}

/// Runs the command line `args` (the program name first).
pub(crate) fn run(args: impl IntoIterator<Item = OsString>) -> anyhow::Result<()> {
    let cli = Cli::parse_from(args);
    let progress = if cli.quiet { Progress::Hidden } else { Progress::Bars };
    match cli.command {
        Command::Import(a) => import::run(&a, progress),
        Command::Build(a) => build::run(&a, progress),
        Command::Render(a) => render::run_render(&a),
        Command::Sequence(a) => render::run_sequence(&a, progress),
        Command::Info(a) => info::run(&a),
        Command::Brute(a) => brute::run(&a, progress),
        Command::Merge(a) => build::run_merge(&a),
        Command::View(a) => view::run(&a),
    }
}

#[cfg(test)]
mod tests;
