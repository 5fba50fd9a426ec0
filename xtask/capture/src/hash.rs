//! Content hashes for the cache keys: the SHA-256 of a file, and of a dataset's parameters as JSON.

use std::io::Read;
use std::path::Path;

use anyhow::Context;
use serde_json::Value;
use sha2::{Digest, Sha256};

/// The SHA-256 of a file, as lowercase hex.
///
/// # Errors
/// If the file cannot be read.
pub(crate) fn file_sha256(path: &Path) -> anyhow::Result<String> {
    let mut file =
        std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
    let mut hasher = Sha256::new();
    let mut buffer = vec![0u8; 1 << 20];
    loop {
        let n = file.read(&mut buffer).with_context(|| format!("reading {}", path.display()))?;
        if n == 0 {
            break;
        }
        hasher.update(&buffer[..n]);
    }
    Ok(hex(&hasher.finalize()))
}

/// The cache key of a dataset: the SHA-256 (hex) of its parameters as compact JSON (serde_json sorts object
/// keys, so equal parameters give equal text).
pub fn dataset_key(params: &Value) -> String {
    hex(&Sha256::digest(params.to_string().as_bytes()))
}

/// The SHA-256 of `bytes`, as lowercase hex.
pub(crate) fn bytes_sha256(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}
