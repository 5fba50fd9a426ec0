//! The fixed-point colour-frame encoding (`BlockEncoding::FramePlanes`): per-pixel colour frames, the bit layout
//! of a coordinate plane, and packing and unpacking of plane values. Shared by the writer, the reader's
//! verification, `BlockView::decode_into` and the kernels.
//!
//! A plane holds `plane_values(n)` signed integers q (the block's n pixels, then zeros up to a multiple of 64) at
//! one of the widths of [`PLANE_WIDTHS`], |q| ≤ 2^(w−1) − 1:
//! - 4 bits: groups of 64 values in 32 bytes; byte i of group g holds value 64g + i in its low nibble and value
//!   64g + 32 + i in its high nibble (two's complement);
//! - 8 bits: one i8 per value;
//! - 12 bits: first one i8 per value holding q >> 4 (arithmetic), then the low 4 bits (q & 15, unsigned) of every
//!   value as nibbles laid out like the 4-bit plane;
//! - 16 bits: one little-endian i16 per value.

/// The colour frame of one pixel: the orthonormal basis (e₁, e₂ = n × e₁, n) of colour space that a
/// `BlockEncoding::FramePlanes` block's coordinate planes 0, 1, 2 are along. Stored as e₁ then n, 6 × f32
/// (24 bytes). A valid frame is finite with |‖e₁‖ − 1|, |‖n‖ − 1| and |e₁ · n| at most [`FRAME_TOLERANCE`].
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct ColourFrame {
    /// The first axis (for the writer: the eigenvector of the largest eigenvalue of the pixel's Σ_ω P Pᵀ).
    pub e1: [f32; 3],
    /// The third axis (the eigenvector of the smallest eigenvalue).
    pub n: [f32; 3],
}

/// How far from orthonormal a stored [`ColourFrame`] may be (lengths and the dot product, in f32 arithmetic).
pub const FRAME_TOLERANCE: f32 = 1e-5;

impl ColourFrame {
    /// The three axes (e₁, e₂, n) with e₂ = n × e₁ computed in f32, the way every decoder computes it.
    #[inline(always)]
    pub fn axes(&self) -> [[f32; 3]; 3] {
        let [a, b] = [self.e1, self.n];
        let e2 = [b[1] * a[2] - b[2] * a[1], b[2] * a[0] - b[0] * a[2], b[0] * a[1] - b[1] * a[0]];
        [a, e2, b]
    }

    /// Whether the frame is finite and orthonormal to [`FRAME_TOLERANCE`].
    pub fn is_valid(&self) -> bool {
        let dot = |a: [f32; 3], b: [f32; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        self.e1.iter().chain(&self.n).all(|x| x.is_finite())
            && (dot(self.e1, self.e1).sqrt() - 1.0).abs() <= FRAME_TOLERANCE
            && (dot(self.n, self.n).sqrt() - 1.0).abs() <= FRAME_TOLERANCE
            && dot(self.e1, self.n).abs() <= FRAME_TOLERANCE
    }
}

/// The allowed widths of a `FramePlanes` coordinate plane, in bits.
pub const PLANE_WIDTHS: [u8; 5] = [0, 4, 8, 12, 16];

/// The largest `FramePlanes` step: f32::MAX / 2¹⁷ (exact), so that every decoded value, |q| ≤ 32768 along three
/// unit axes, is finite. Readers reject larger steps.
pub const MAX_FRAME_STEP: f32 = f32::MAX / 131072.0;

/// Values per plane of a `FramePlanes` block of `pixels` pixels: the pixels rounded up to a multiple of 64 (the
/// nibble groups), the padding values 0.
pub fn plane_values(pixels: usize) -> usize {
    pixels.next_multiple_of(64)
}

/// The payload length of a `FramePlanes` block of `pixels` pixels with plane widths `widths`.
pub fn frame_planes_len(pixels: usize, widths: [u8; 3]) -> usize {
    let n = plane_values(pixels);
    widths.iter().map(|&w| n * w as usize / 8).sum()
}

/// The payload bytes of one plane of width `w` bits for a block of `pixels` pixels.
pub fn plane_bytes(pixels: usize, w: u8) -> usize {
    plane_values(pixels) * w as usize / 8
}

/// The payload layout of a `FramePlanes` block: the byte range of each plane (empty for width 0).
pub(crate) fn plane_ranges(pixels: usize, widths: [u8; 3]) -> [std::ops::Range<usize>; 3] {
    let mut start = 0;
    widths.map(|w| {
        let r = start..start + plane_bytes(pixels, w);
        start = r.end;
        r
    })
}

/// Appends plane values `q` (a multiple of 64 of them, each |q| ≤ 2^(w−1) − 1) at width `w` (4, 8, 12 or 16).
pub(crate) fn pack_plane(q: &[i32], w: u8, out: &mut Vec<u8>) {
    debug_assert!(q.len().is_multiple_of(64));
    let nibbles = |out: &mut Vec<u8>| {
        for g in q.chunks_exact(64) {
            for i in 0..32 {
                out.push(((g[i] & 0xF) | ((g[32 + i] & 0xF) << 4)) as u8);
            }
        }
    };
    match w {
        4 => nibbles(out),
        8 => out.extend(q.iter().map(|&x| x as i8 as u8)),
        12 => {
            out.extend(q.iter().map(|&x| (x >> 4) as i8 as u8));
            nibbles(out);
        }
        16 => out.extend(q.iter().flat_map(|&x| (x as i16).to_le_bytes())),
        _ => {}
    }
}

/// Plane values of a strip, the unit the decoders work in: a 4-bit plane's strip is one half of a nibble group
/// (the kernels keep a colour-frame strip's three accumulators in 12 AVX registers).
pub(crate) const STRIP: usize = 32;

/// Where the bytes of strip `s` (a multiple of `STRIP`) of a plane of `values` values lie: (the first byte
/// of the i8/i16 part, the first nibble byte, whether the strip's nibbles are the high ones). The nibbles of
/// values s.. lie in bytes 32g + s % 32.. of the nibble part, low nibbles in the first half of group g.
#[inline(always)]
pub(crate) fn strip_bytes(w: u8, values: usize, s: usize) -> (usize, usize, bool) {
    let nibbles = (s / 64) * 32 + if w == 12 { values } else { 0 };
    (if w == 16 { 2 * s } else { s }, nibbles, s % 64 >= 32)
}

/// `N` bytes of `plane` from `at` (bounds-checked: a corrupt block panics nowhere, as `BlockView::new`
/// checked the plane lengths).
#[inline(always)]
pub(crate) fn bytes_at<const N: usize>(plane: &[u8], at: usize) -> &[u8; N] {
    plane[at..at + N].try_into().unwrap_or_else(|_| unreachable!("plane lengths are checked"))
}

/// Values `s..s + STRIP` of a plane of width `w` holding `values` values (`plane` its bytes, [`plane_bytes`]
/// long; `s` a multiple of `STRIP` below `values`), as f32: the one decoder of the layout above (the kernels'
/// baseline build and `BlockView::decode_into`; the kernels' AVX2 build does the same in vector lanes).
#[inline(always)]
pub(crate) fn strip_values(plane: &[u8], w: u8, values: usize, s: usize) -> [f32; STRIP] {
    let (at, nibbles, high) = strip_bytes(w, values, s);
    let nibble = |b: u8| if high { b >> 4 } else { b & 0xF };
    match w {
        4 => {
            let b = bytes_at::<STRIP>(plane, nibbles);
            std::array::from_fn(|i| (((nibble(b[i]) << 4) as i8) >> 4) as f32)
        }
        8 => {
            let b = bytes_at::<STRIP>(plane, at);
            std::array::from_fn(|i| b[i] as i8 as f32)
        }
        12 => {
            let (h, l) = (bytes_at::<STRIP>(plane, at), bytes_at::<STRIP>(plane, nibbles));
            std::array::from_fn(|i| (((h[i] as i8 as i32) << 4) | nibble(l[i]) as i32) as f32)
        }
        16 => {
            let b = bytes_at::<{ 2 * STRIP }>(plane, at);
            std::array::from_fn(|i| i16::from_le_bytes([b[2 * i], b[2 * i + 1]]) as f32)
        }
        _ => [0.0; STRIP],
    }
}

/// The integer value `i` of a plane (for verification): see [`strip_values`].
pub(crate) fn plane_value(plane: &[u8], w: u8, values: usize, i: usize) -> i32 {
    let (g, r) = (i / 64, i % 64);
    let nibble = |base: usize| {
        let b = plane[base + 32 * g + r % 32];
        if r < 32 { b & 0xF } else { b >> 4 }
    };
    match w {
        4 => ((nibble(0) << 4) as i8 >> 4) as i32,
        8 => plane[i] as i8 as i32,
        12 => ((plane[i] as i8 as i32) << 4) | nibble(values) as i32,
        16 => i16::from_le_bytes([plane[2 * i], plane[2 * i + 1]]) as i32,
        _ => 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn planes_round_trip_at_every_width() {
        for w in [4u8, 8, 12, 16] {
            let qmax = (1i32 << (w - 1)) - 1;
            let q: Vec<i32> = (0..128).map(|i| ((i * 37 + 11) % (2 * qmax + 1)) - qmax).collect();
            let mut bytes = Vec::new();
            pack_plane(&q, w, &mut bytes);
            assert_eq!(bytes.len(), plane_bytes(128, w));
            let out: Vec<f32> =
                (64..128).step_by(STRIP).flat_map(|s| strip_values(&bytes, w, 128, s)).collect();
            for (i, &x) in q.iter().enumerate() {
                assert_eq!(plane_value(&bytes, w, 128, i), x, "w {w} value {i}");
            }
            assert_eq!(out, q[64..].iter().map(|&x| x as f32).collect::<Vec<_>>(), "w {w}");
        }
    }

    #[test]
    fn frames_are_checked_orthonormal() {
        let f = ColourFrame { e1: [1.0, 0.0, 0.0], n: [0.0, 0.0, 1.0] };
        assert!(f.is_valid());
        assert_eq!(f.axes()[1], [0.0, 1.0, 0.0]);
        assert!(!ColourFrame { e1: [1.0, 0.0, 0.0], n: [0.0, 0.1, 1.0] }.is_valid());
        assert!(!ColourFrame { e1: [f32::NAN, 0.0, 0.0], n: [0.0, 0.0, 1.0] }.is_valid());
        assert!(!ColourFrame { e1: [1.01, 0.0, 0.0], n: [0.0, 0.0, 1.0] }.is_valid());
    }
}
