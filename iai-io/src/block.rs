//! Zero-copy views of `.lmap` pixel blocks, their decoding, and (in `kernel`) the weighted-sum kernels the
//! renderer runs on them.

use half::f16;
use half::slice::HalfFloatSliceExt;

mod kernel;
mod planes;
pub use kernel::{BlockSum, PREFETCH_HEAD_BYTES, Prefetch, Simd, prefetch_line};
pub use planes::{
    ColourFrame, FRAME_TOLERANCE, MAX_FRAME_STEP, PLANE_WIDTHS, frame_planes_len, plane_bytes,
    plane_values,
};
pub(crate) use planes::{pack_plane, plane_ranges, plane_value};

/// The in-block pixel indices of a sparse block: strictly increasing, each `< pixels`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PixelIndex<'a> {
    /// One byte per stored pixel (blocks of at most 256 pixels).
    U8(&'a [u8]),
    /// Two bytes per stored pixel (blocks of 257..=65536 pixels).
    U16(&'a [u16]),
}

impl PixelIndex<'_> {
    /// The number of stored pixels.
    pub fn len(&self) -> usize {
        match self {
            PixelIndex::U8(i) => i.len(),
            PixelIndex::U16(i) => i.len(),
        }
    }

    /// Whether no pixel is stored.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The `j`-th stored pixel's in-block index.
    ///
    /// # Panics
    /// If `j >= len()`.
    pub fn get(&self, j: usize) -> usize {
        match self {
            PixelIndex::U8(i) => i[j] as usize,
            PixelIndex::U16(i) => i[j] as usize,
        }
    }

    /// Whether the indices are strictly increasing and below `pixels`.
    pub fn is_valid(&self, pixels: usize) -> bool {
        fn check<I: Copy + Into<usize>>(idx: &[I], pixels: usize) -> bool {
            let mut next = 0usize;
            for &i in idx {
                let i: usize = i.into();
                if i < next || i >= pixels {
                    return false;
                }
                next = i + 1;
            }
            true
        }
        match self {
            PixelIndex::U8(i) => check(i, pixels),
            PixelIndex::U16(i) => check(i, pixels),
        }
    }
}

/// The stored values of one block of one lightmap, borrowed from the file.
///
/// Values are interleaved by channel per pixel (`value[j · channels + c]`); sparse variants store only the
/// pixels listed in `index` (in-block indices, 0 = the block's first covered pixel).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BlockData<'a> {
    /// Every value is zero; nothing is stored.
    Zero,
    /// `pixels · channels` f32 values.
    DenseF32(&'a [f32]),
    /// `pixels · channels` f16 values.
    DenseF16(&'a [f16]),
    /// Stored pixels and their f32 values (`index.len() · channels`).
    SparseF32 {
        /// In-block pixel indices.
        index: PixelIndex<'a>,
        /// Values, interleaved by channel.
        value: &'a [f32],
    },
    /// Stored pixels and their f16 values.
    SparseF16 {
        /// In-block pixel indices.
        index: PixelIndex<'a>,
        /// Values, interleaved by channel.
        value: &'a [f16],
    },
    /// Stored pixels and their quantized values: the value is `q as f32 · scale`.
    Quantized {
        /// In-block pixel indices.
        index: PixelIndex<'a>,
        /// Quantized values `q`, interleaved by channel, with |q| ≤ 2^(bits−1) − 1.
        value: &'a [i8],
        /// The quantization step (per block or per lightmap, as written).
        scale: f32,
    },
    /// Fixed point along each pixel's colour frame (RGB only): pixel p's value is
    /// `step · Σ_j q_j(p) · axes(frames[p])[j]`, q_j(p) value p of plane j.
    FramePlanes {
        /// The step Δ (finite, > 0 in a valid file).
        step: f32,
        /// The widths of planes 0, 1, 2 in bits, each in [`PLANE_WIDTHS`].
        widths: [u8; 3],
        /// The payload: the non-empty planes one after the other ([`frame_planes_len`] bytes).
        planes: &'a [u8],
        /// The colour frames of the block's pixels, one per pixel.
        frames: &'a [ColourFrame],
    },
}

/// A zero-copy view of one pixel block of one lightmap: `pixels` covered pixels × `channels`.
///
/// Obtained from `LmapReader::block`; the renderer's hot loop sums views with [`BlockSum`] (or its own kernel on
/// [`data`](BlockView::data)).
/// A view never panics on corrupt data: sparse indices outside the block are skipped (run `verify_*` on the reader
/// to detect them).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlockView<'a> {
    pixels: usize,
    channels: usize,
    data: BlockData<'a>,
}

impl<'a> BlockView<'a> {
    /// A view of `data` for a block of `pixels` pixels × `channels` (1 or 3); `None` if the value counts do not
    /// match (dense: `pixels · channels`; sparse: `index.len() · channels`, at most `pixels` stored pixels).
    pub fn new(pixels: usize, channels: usize, data: BlockData<'a>) -> Option<BlockView<'a>> {
        if channels != 1 && channels != 3 {
            return None;
        }
        let ok = match &data {
            BlockData::Zero => true,
            BlockData::DenseF32(v) => v.len() == pixels * channels,
            BlockData::DenseF16(v) => v.len() == pixels * channels,
            BlockData::SparseF32 { index, value } => {
                index.len() <= pixels && value.len() == index.len() * channels
            }
            BlockData::SparseF16 { index, value } => {
                index.len() <= pixels && value.len() == index.len() * channels
            }
            BlockData::Quantized { index, value, .. } => {
                index.len() <= pixels && value.len() == index.len() * channels
            }
            BlockData::FramePlanes { widths, planes, frames, .. } => {
                channels == 3
                    && widths.iter().all(|w| PLANE_WIDTHS.contains(w))
                    && planes.len() == frame_planes_len(pixels, *widths)
                    && frames.len() == pixels
            }
        };
        ok.then_some(BlockView { pixels, channels, data })
    }

    /// The number of pixels in the block.
    pub fn pixels(&self) -> usize {
        self.pixels
    }

    /// Channels per pixel: 1 or 3.
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// The stored data.
    pub fn data(&self) -> BlockData<'a> {
        self.data
    }

    /// Whether the block stores nothing (all zero).
    pub fn is_zero(&self) -> bool {
        matches!(self.data, BlockData::Zero)
    }

    /// The number of stored pixels (dense blocks: all of them).
    pub fn stored_pixels(&self) -> usize {
        match &self.data {
            BlockData::Zero => 0,
            BlockData::DenseF32(_) | BlockData::DenseF16(_) | BlockData::FramePlanes { .. } => {
                self.pixels
            }
            BlockData::SparseF32 { index, .. }
            | BlockData::SparseF16 { index, .. }
            | BlockData::Quantized { index, .. } => index.len(),
        }
    }

    /// The sparse pixel indices, if the block is sparse.
    pub fn index(&self) -> Option<PixelIndex<'a>> {
        match self.data {
            BlockData::SparseF32 { index, .. }
            | BlockData::SparseF16 { index, .. }
            | BlockData::Quantized { index, .. } => Some(index),
            _ => None,
        }
    }

    /// Decodes the block to dense f32 values, `out[p · channels + c]`.
    ///
    /// # Panics
    /// If `out.len() != pixels · channels`.
    pub fn decode_into(&self, out: &mut [f32]) {
        assert_eq!(out.len(), self.pixels * self.channels, "output length is pixels × channels");
        let c = self.channels;
        match self.data {
            BlockData::Zero => out.fill(0.0),
            BlockData::DenseF32(v) => out.copy_from_slice(v),
            BlockData::DenseF16(v) => v.convert_to_f32_slice(out),
            BlockData::SparseF32 { index, value } => {
                out.fill(0.0);
                for_each_stored(index, |j, i| {
                    if let Some(o) = out.get_mut(i * c..i * c + c) {
                        o.copy_from_slice(&value[j * c..j * c + c]);
                    }
                });
            }
            BlockData::SparseF16 { index, value } => {
                out.fill(0.0);
                for_each_stored(index, |j, i| {
                    if let Some(o) = out.get_mut(i * c..i * c + c) {
                        value[j * c..j * c + c].convert_to_f32_slice(o);
                    }
                });
            }
            BlockData::Quantized { index, value, scale } => {
                out.fill(0.0);
                for_each_stored(index, |j, i| {
                    if let Some(o) = out.get_mut(i * c..i * c + c) {
                        for (o, &q) in o.iter_mut().zip(&value[j * c..j * c + c]) {
                            *o = q as f32 * scale;
                        }
                    }
                });
            }
            BlockData::FramePlanes { step, widths, planes, frames } => {
                // value_c = Σ_j (step · q_j) · e_j[c], planes in order: what the kernels compute per term.
                out.fill(0.0);
                let values = plane_values(self.pixels);
                for (j, range) in plane_ranges(self.pixels, widths).into_iter().enumerate() {
                    if range.is_empty() {
                        continue;
                    }
                    let plane = &planes[range];
                    for g in (0..values).step_by(planes::STRIP) {
                        let q = planes::strip_values(plane, widths[j], values, g);
                        for (i, &x) in q.iter().enumerate().take(self.pixels.saturating_sub(g)) {
                            let e = frames[g + i].axes()[j];
                            let o = &mut out[3 * (g + i)..3 * (g + i) + 3];
                            let s = step * x;
                            for c in 0..3 {
                                o[c] += s * e[c];
                            }
                        }
                    }
                }
            }
        }
    }

    /// The block decoded to a new dense vector (see [`decode_into`](BlockView::decode_into)).
    pub fn to_dense(&self) -> Vec<f32> {
        let mut out = vec![0.0; self.pixels * self.channels];
        self.decode_into(&mut out);
        out
    }

    /// Whether any stored value is NaN or infinite (quantized and fixed-point values never are).
    pub fn has_non_finite(&self) -> bool {
        match self.data {
            BlockData::Zero | BlockData::Quantized { .. } | BlockData::FramePlanes { .. } => false,
            BlockData::DenseF32(v) | BlockData::SparseF32 { value: v, .. } => {
                v.iter().any(|x| !x.is_finite())
            }
            BlockData::DenseF16(v) | BlockData::SparseF16 { value: v, .. } => {
                v.iter().any(|x: &f16| !x.is_finite())
            }
        }
    }
}

/// Calls `f(j, i)` for the j-th stored pixel with in-block index i.
fn for_each_stored(index: PixelIndex<'_>, mut f: impl FnMut(usize, usize)) {
    match index {
        PixelIndex::U8(ix) => ix.iter().enumerate().for_each(|(j, &i)| f(j, i as usize)),
        PixelIndex::U16(ix) => ix.iter().enumerate().for_each(|(j, &i)| f(j, i as usize)),
    }
}

/// A random orthonormal colour frame, for the tests of other modules.
#[cfg(test)]
pub(crate) fn random_frame_for_tests(r: &mut rand_pcg::Pcg64) -> ColourFrame {
    kernel::random_frame_for_tests(r)
}

#[cfg(test)]
mod tests;
