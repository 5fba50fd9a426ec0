//! The `relight` command: import captured data, build lightmaps, relight under HDR environment maps, render
//! sequences, inspect files, compute the brute-force reference, and view relit frames in a web browser. A thin
//! layer over the `relight` and `iai-io` libraries; `relight --help` and `relight <command> --help` describe
//! every option.
//!
//! The only `unsafe` code is the memory map of `.lmap` files (`cli::common::open_lmap`), which iai-io offers as an
//! `unsafe fn` because no library can stop another program from changing a mapped file; `.iai` files are read by
//! positioned reads (`cli::common::open_iai`), with bounded buffers.
#![deny(unsafe_code)]
// A command line prints its results.
#![allow(clippy::print_stdout)]

mod cli;

fn main() -> std::process::ExitCode {
    match cli::run(std::env::args_os()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
