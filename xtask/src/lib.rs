//! The project's automation as a library, so that `cargo xtask` stays a thin command line over it:
//! scene capture ([`capture`]), the paper's experiments ([`paper`]), the report toolkit ([`report`]) and fuzzing ([`fuzz`]).

pub mod capture;
pub mod fuzz;
pub mod paper;
pub mod report;

/// The repository root (the parent of this crate's directory), found from `CARGO_MANIFEST_DIR`.
pub fn repo_root() -> std::path::PathBuf {
    let manifest = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    manifest.parent().unwrap_or(manifest).to_path_buf()
}
