//! The `strict_file` target: a valid `.iai` or `.lmap` broken in exactly one way that FORMAT.md's "Strict
//! reading" forbids (a non-zero padding byte, a longer `file_len`, a bad coefficient-record field, a non-finite
//! stored value, a quantized −128, a wrong `nnz`), with every checksum re-sealed so that only the rule can catch
//! it: the full reader must reject it. Where the padding is, is computed here from the header fields alone, not
//! by the reader under test.
//!
//! Input: byte 0 chooses the format (bit 0: `.lmap`) and the rule (the other bits); bytes 1..3 a position and
//! byte 3 a value, both reduced to what the rule can use; the rest is the file. Inputs whose file is not valid
//! to begin with (after re-sealing) are skipped.

use iai_io::{BlockEncoding, IaiReader, LmapReader, ReadOptions};

use super::common::{fix_header_crc, u32_at, u64_at};
use super::iai::{IAI_DATA_OFFSET_FIELD, fix_iai_image_crcs};
use super::lmap::{LMAP_DATA_OFFSET_FIELD, fix_lmap_block_crcs};

/// The rules a mutation breaks.
const RULES: u8 = 6;

/// Body of the `strict_file` target.
pub fn strict_file(data: &[u8]) {
    let [select, p0, p1, value, ref file @ ..] = *data else { return };
    let position = usize::from(u16::from_le_bytes([p0, p1]));
    let lmap = select & 1 == 1;
    let rule = (select >> 1) % RULES;
    let mut bytes = file.to_vec();
    seal(&mut bytes, lmap);
    // The base must be valid as it is.
    if lmap {
        if LmapReader::from_bytes(&bytes).is_err() {
            return;
        }
    } else if IaiReader::from_bytes(&bytes).is_err() {
        return;
    }
    let broke = if lmap {
        break_lmap(&mut bytes, rule, position, value)
    } else {
        break_iai(&mut bytes, rule, position, value)
    };
    let Some(rule_name) = broke else { return };
    seal(&mut bytes, lmap);
    let accepted = if lmap {
        LmapReader::from_bytes(&bytes).is_ok()
    } else {
        IaiReader::from_bytes(&bytes).is_ok()
    };
    assert!(!accepted, "a file breaking the rule {rule_name:?} was accepted");
    // Read for its structure only, it may open, but verification must still catch the payload rules.
    if lmap && let Ok(r) = LmapReader::from_bytes_with(&bytes, &ReadOptions::structure_only()) {
        assert!(r.verify().is_err(), "{rule_name:?}: verification missed it");
    }
    if !lmap && let Ok(r) = IaiReader::from_bytes_with(&bytes, &ReadOptions::structure_only()) {
        assert!(r.verify().is_err(), "{rule_name:?}: verification missed it");
    }
}

/// Re-computes every payload checksum, then the header's.
fn seal(bytes: &mut [u8], lmap: bool) {
    if lmap {
        fix_lmap_block_crcs(bytes);
        fix_header_crc(bytes, LMAP_DATA_OFFSET_FIELD);
    } else {
        fix_iai_image_crcs(bytes);
        fix_header_crc(bytes, IAI_DATA_OFFSET_FIELD);
    }
}

/// The bytes of `[0, end)` outside `assigned`.
fn gaps(end: usize, mut assigned: Vec<(usize, usize)>) -> Vec<usize> {
    assigned.sort_unstable();
    let mut out = Vec::new();
    let mut at = 0;
    for (s, e) in assigned.into_iter().chain(std::iter::once((end, end))) {
        out.extend(at..s.min(end).max(at));
        at = at.max(e);
    }
    out
}

/// Appends 64·(1 + value mod 4) zero bytes and records the longer length in `file_len` (offset 112).
fn lengthen(bytes: &mut Vec<u8>, value: u8) -> Option<&'static str> {
    bytes.extend(std::iter::repeat_n(0, 64 * (1 + usize::from(value % 4))));
    let len = bytes.len() as u64;
    bytes[112..120].copy_from_slice(&len.to_le_bytes());
    Some("file_len is canonical")
}

fn break_iai(bytes: &mut Vec<u8>, rule: u8, position: usize, value: u8) -> Option<&'static str> {
    let f = |at| u64_at(bytes, at).map(|v| v as usize);
    let (m, p, meta, mask, dirs, table, data, stride) =
        (f(40)?, f(48)?, f(64)?, f(72)?, f(80)?, f(88)?, f(96)?, f(104)?);
    let channels = u32_at(bytes, 24)? as usize;
    let size = if u32_at(bytes, 28)? == 1 { 2 } else { 4 };
    let (w, h) = (u32_at(bytes, 16)? as usize, u32_at(bytes, 20)? as usize);
    let image_bytes = p * channels * size;
    match rule {
        0 => {
            let mut assigned = vec![(0, 128 + meta), (table, table + 4 * m)];
            if u32_at(bytes, 56)? == 1 {
                assigned.push((mask, mask + (w * h).div_ceil(8)));
            }
            if u32_at(bytes, 32)? == 2 {
                assigned.push((dirs, dirs + 12 * m));
            }
            let mut padding = gaps(data, assigned);
            padding.extend(
                (0..m).flat_map(|i| data + i * stride + image_bytes..data + (i + 1) * stride),
            );
            let at = *padding.get(position % padding.len().max(1))?;
            bytes[at] = value.max(1);
            Some("padding is zero")
        }
        1 => lengthen(bytes, value),
        _ => {
            // A non-finite sample in image position mod M.
            let i = position % m;
            let s = usize::from(value) % (p * channels);
            let at = data + i * stride + s * size;
            let bad: &[u8] = match (size, value % 3) {
                (4, 0) => &f32::NAN.to_le_bytes(),
                (4, 1) => &f32::INFINITY.to_le_bytes(),
                (4, _) => &f32::NEG_INFINITY.to_le_bytes(),
                (_, 0) => &[0x00, 0x7e],
                (_, 1) => &[0x00, 0x7c],
                _ => &[0x00, 0xfc],
            };
            bytes[at..at + size].copy_from_slice(bad);
            Some("samples are finite")
        }
    }
}

fn break_lmap(bytes: &mut Vec<u8>, rule: u8, position: usize, value: u8) -> Option<&'static str> {
    let r = LmapReader::from_bytes(bytes).ok()?;
    let (m, nb, c) = (r.lightmap_count(), r.block_count(), r.channels());
    let f = |at| u64_at(bytes, at).map(|v| v as usize);
    let (meta, mask, coeff, index, data) = (f(72)?, f(80)?, f(88)?, f(96)?, f(104)?);
    let (w, h) = (u32_at(bytes, 16)? as usize, u32_at(bytes, 20)? as usize);
    let iw = u32_at(bytes, 64)? as usize;
    let entries: Vec<(usize, usize, iai_io::BlockEntry)> =
        (0..m * nb).map(|i| (i / nb, i % nb, *r.entry(i / nb, i % nb))).collect();
    // A PCA file's light vectors (M·G f32 from the first multiple of 64 after the index) are data, not padding.
    let vectors_len = 4 * m * r.header().basis.light_vector_len()? as usize;
    // A colour-frame file's frames (24·P bytes from the next multiple of 64) are data too.
    let frames_len = 24 * r.header().colour_frames.len();
    drop(r);
    match rule {
        0 => {
            let vectors = (index + 32 * m * nb).next_multiple_of(64);
            let mut assigned = vec![
                (0, 128 + meta),
                (coeff, index + 32 * m * nb),
                (vectors, vectors + vectors_len),
            ];
            if frames_len > 0 {
                let frames = (vectors + vectors_len).next_multiple_of(64);
                assigned.push((frames, frames + frames_len));
            }
            if u32_at(bytes, 68)? == 1 {
                assigned.push((mask, mask + (w * h).div_ceil(8)));
            }
            let mut padding = gaps(data, assigned);
            for (_, _, e) in entries.iter().filter(|(_, _, e)| e.len > 0) {
                let (start, end) = (e.offset as usize, e.offset as usize + e.len as usize);
                padding.extend(end..end.next_multiple_of(64).min(bytes.len()));
                if sparse(e.encoding()) {
                    let n = e.nnz as usize * iw;
                    padding.extend(start + n..start + n.next_multiple_of(4));
                }
            }
            let at = *padding.get(position % padding.len().max(1))?;
            bytes[at] = value.max(1);
            Some("padding is zero")
        }
        1 => lengthen(bytes, value),
        2 => {
            // A coefficient-record field out of its range.
            let k = position % m;
            let at = coeff + 64 * k;
            let (field, bad) = match value % 8 {
                0 => (4, f32::NAN),
                1 => (4, -1.0),
                2 => (8 + 4 * (usize::from(value >> 3) % c), f32::NAN),
                3 => (8 + 4 * (usize::from(value >> 3) % c), -2.0),
                4 => (20, f32::INFINITY),
                5 => (24, -1.0),
                6 => (28, f32::NAN),
                _ if c == 1 => (12, 1.0),
                _ => (20, f32::NAN),
            };
            bytes[at + field..at + field + 4].copy_from_slice(&bad.to_le_bytes());
            Some("coefficient records are in range")
        }
        3 => {
            // A non-finite stored f32/f16 value.
            let stored: Vec<_> = entries
                .iter()
                .filter(|(_, _, e)| e.len > 0 && e.encoding() != BlockEncoding::QuantizedI8)
                .collect();
            let (_, _, e) = stored.get(position % stored.len().max(1))?;
            let enc = e.encoding();
            let values = e.offset as usize
                + if sparse(enc) { (e.nnz as usize * iw).next_multiple_of(4) } else { 0 };
            let size = value_size(enc);
            let count = (e.offset as usize + e.len as usize - values) / size;
            let at = values + size * (usize::from(value) % count.max(1));
            if size == 4 {
                bytes[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
            } else {
                bytes[at..at + 2].copy_from_slice(&[0x00, 0x7c]);
            }
            Some("stored values are finite")
        }
        4 => {
            // A quantized −128.
            let quantized: Vec<_> = entries
                .iter()
                .filter(|(_, _, e)| e.encoding() == BlockEncoding::QuantizedI8)
                .collect();
            let (_, _, e) = quantized.get(position % quantized.len().max(1))?;
            let values = e.offset as usize + (e.nnz as usize * iw).next_multiple_of(4);
            let count = e.offset as usize + e.len as usize - values;
            bytes[values + usize::from(value) % count.max(1)] = 0x80;
            Some("quantized values are in −127..=127")
        }
        _ => {
            // A record nnz that is not the count of non-zero stored pixels.
            let k = position % m;
            let at = coeff + 64 * k + 32;
            let nnz = u64_at(bytes, at)?;
            let wrong = if value.is_multiple_of(2) && nnz > 1 { nnz - 1 } else { nnz + 1 };
            bytes[at..at + 8].copy_from_slice(&wrong.to_le_bytes());
            Some("nnz is exact")
        }
    }
}

/// Whether blocks of `enc` store pixel indices (FORMAT.md, "Block payloads").
fn sparse(enc: BlockEncoding) -> bool {
    matches!(enc, BlockEncoding::SparseF32 | BlockEncoding::SparseF16 | BlockEncoding::QuantizedI8)
}

/// Bytes per stored value of `enc`.
fn value_size(enc: BlockEncoding) -> usize {
    match enc {
        BlockEncoding::DenseF32 | BlockEncoding::SparseF32 => 4,
        BlockEncoding::DenseF16 | BlockEncoding::SparseF16 => 2,
        _ => 1,
    }
}

/// The seeds: each valid `.iai` and `.lmap` seed of the file targets under every rule.
pub(crate) fn seeds() -> Vec<Vec<u8>> {
    let files = super::iai::file_seeds().into_iter().map(|s| (false, s));
    let lmaps = super::lmap::file_seeds().into_iter().chain(super::lmap::quantized_seeds());
    let files = files.chain(lmaps.map(|s| (true, s)));
    files
        .enumerate()
        .flat_map(|(i, (lmap, seed))| {
            (0..RULES).map(move |rule| {
                let mut v =
                    vec![(rule << 1) | u8::from(lmap), (i * 37) as u8, rule, (i * 11) as u8];
                v.extend_from_slice(&seed[1..]);
                v
            })
        })
        .collect()
}
