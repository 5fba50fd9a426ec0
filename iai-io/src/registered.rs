//! The registered metadata keys (FORMAT.md, "Registered metadata keys"): keys whose values this format defines.
//! A reader checks them when it opens a file (except `camera`, whose JSON is checked where it is used,
//! `Camera::from_metadata`); keys not listed are free text and ignored.

use std::path::Path;

use crate::error::{Error, Result};
use crate::types::Metadata;

/// The keys with a defined value, the grammar of each as FORMAT.md states it.
pub const REGISTERED_KEYS: [(&str, &str); 10] = [
    ("weighting", "`lighting` or `transport`"),
    (
        "quadrature",
        "`isocube:N`, `cubemap:N`, `octahedral:N` or `healpix:N`, N a decimal integer ≥ 1",
    ),
    ("threshold", "a decimal number, finite and ≥ 0"),
    ("resample_captures", "a decimal integer ≥ 0"),
    ("resample_dark_texels", "a decimal integer ≥ 0"),
    ("resample_max_angle_deg", "a decimal number in [0, 180]"),
    ("reconstruct", "`nearest`, `rbf`, `ptm` or `hsh:ORDER`, ORDER a decimal integer in 0..=8"),
    ("camera", "a JSON object (see \"The `camera` key\"), checked where the camera is used"),
    ("shard", "`I/K`, decimal integers with 0 ≤ I < K"),
    ("clusters", "a decimal integer ≥ 2"),
];

/// Checks every registered key of `metadata`; the error names the file, the key and the grammar.
pub(crate) fn check_registered(file: &Path, metadata: &Metadata) -> Result<()> {
    for (key, value) in metadata {
        let ok = match key.as_str() {
            "weighting" => matches!(value.as_str(), "lighting" | "transport"),
            "quadrature" => value.split_once(':').is_some_and(|(kind, n)| {
                matches!(kind, "isocube" | "cubemap" | "octahedral" | "healpix")
                    && decimal(n).is_some_and(|n| n >= 1)
            }),
            "threshold" => number(value).is_some_and(|t| t >= 0.0),
            "resample_captures" | "resample_dark_texels" => decimal(value).is_some(),
            "clusters" => decimal(value).is_some_and(|c| c >= 2),
            "resample_max_angle_deg" => number(value).is_some_and(|a| (0.0..=180.0).contains(&a)),
            "reconstruct" => match value.strip_prefix("hsh:") {
                Some(order) => decimal(order).is_some_and(|o| o <= 8),
                None => matches!(value.as_str(), "nearest" | "rbf" | "ptm"),
            },
            "shard" => value
                .split_once('/')
                .and_then(|(i, k)| Some((decimal(i)?, decimal(k)?)))
                .is_some_and(|(i, k)| i < k),
            _ => true,
        };
        if !ok {
            let grammar = REGISTERED_KEYS.iter().find(|(k, _)| k == key).map_or("", |(_, g)| g);
            return Err(Error::MetadataValue {
                file: file.to_path_buf(),
                key: key.clone(),
                reason: format!("{value:?} is not {grammar}"),
            });
        }
    }
    Ok(())
}

/// A plain decimal integer (ASCII digits only, no sign, fits u64).
fn decimal(s: &str) -> Option<u64> {
    (!s.is_empty() && s.bytes().all(|b| b.is_ascii_digit())).then(|| s.parse().ok()).flatten()
}

/// A finite decimal number as Rust's `f64::from_str` reads it (no `inf`/`nan`).
fn number(s: &str) -> Option<f64> {
    s.parse::<f64>().ok().filter(|x| x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(pairs: &[(&str, &str)]) -> Result<()> {
        let m: Metadata = pairs.iter().map(|&(k, v)| (k.to_owned(), v.to_owned())).collect();
        check_registered(Path::new("f.lmap"), &m)
    }

    #[test]
    fn registered_values_are_checked_and_other_keys_ignored() {
        check(&[
            ("weighting", "transport"),
            ("quadrature", "cubemap:8"),
            ("threshold", "0.25"),
            ("resample_captures", "40"),
            ("resample_dark_texels", "0"),
            ("resample_max_angle_deg", "21.5000"),
            ("reconstruct", "hsh:3"),
            ("scene", "anything"),
            ("camera", "not checked at open"),
            ("shard", "2/3"),
            ("clusters", "8"),
        ])
        .unwrap();
        check(&[("quadrature", "healpix:8")]).unwrap();
        for (key, value) in [
            ("weighting", "Lighting"),
            ("weighting", ""),
            ("quadrature", "isocube"),
            ("quadrature", "isocube:0"),
            ("quadrature", "hpx:8"),
            ("quadrature", "isocube:-8"),
            ("threshold", "-1"),
            ("threshold", "NaN"),
            ("threshold", "inf"),
            ("resample_captures", "+3"),
            ("resample_captures", "3.0"),
            ("resample_dark_texels", "-1"),
            ("resample_max_angle_deg", "181"),
            ("resample_max_angle_deg", "x"),
            ("reconstruct", "RBF"),
            ("reconstruct", "hsh:9"),
            ("reconstruct", "hsh:"),
            ("reconstruct", "hsh:+2"),
            ("reconstruct", "cubic"),
            ("shard", "3/3"),
            ("shard", "1"),
            ("shard", "-1/3"),
            ("shard", "0/0"),
            ("clusters", "1"),
            ("clusters", "+8"),
            ("clusters", "eight"),
        ] {
            let err = check(&[(key, value)]).unwrap_err();
            assert!(
                matches!(&err, Error::MetadataValue { key: k, .. } if k == key),
                "{key}={value}: {err}"
            );
            assert!(err.to_string().contains("f.lmap"), "{err}");
        }
    }
}
