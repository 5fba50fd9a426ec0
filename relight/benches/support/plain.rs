//! The candidate the block kernels were chosen against (`iai_io::BlockSum`): a plain per-block loop that decodes
//! and adds `weight · value` straight into the output block, one term after another (iai-io's reference kernel
//! until the two were made one). Colour blocks only. Bench code: the library has one kernel per encoding.

use half::slice::HalfFloatSliceExt;
use iai_io::{BlockData, BlockView, PixelIndex};

/// Values per dense chunk: a multiple of 3 and of the SIMD width.
const LANES: usize = 48;

/// `acc[3p + c] += w[c] · value(p, c)` for a colour block (`acc.len() == 3 · pixels`).
pub(crate) fn add_plain(view: BlockView<'_>, w: [f32; 3], acc: &mut [f32]) {
    assert_eq!(view.channels(), 3, "colour blocks only");
    assert_eq!(acc.len(), 3 * view.pixels());
    match view.data() {
        BlockData::Zero => {}
        BlockData::DenseF32(v) => dense(w, v, acc),
        BlockData::DenseF16(v) => {
            let mut buf = [0f32; 8 * LANES];
            for (a, x) in acc.chunks_mut(buf.len()).zip(v.chunks(buf.len())) {
                let b = &mut buf[..x.len()];
                x.convert_to_f32_slice(b);
                dense(w, b, a);
            }
        }
        BlockData::SparseF32 { index, value } => sparse(index, w, value, acc, |x| x),
        BlockData::SparseF16 { index, value } => {
            // Converted 32 pixels at a time, as iai-io's former reference kernel did.
            const PIX: usize = 32;
            let mut buf = [0f32; PIX * 3];
            for start in (0..index.len()).step_by(PIX) {
                let end = (start + PIX).min(index.len());
                let b = &mut buf[..(end - start) * 3];
                value[start * 3..end * 3].convert_to_f32_slice(b);
                let sub = match index {
                    PixelIndex::U8(i) => PixelIndex::U8(&i[start..end]),
                    PixelIndex::U16(i) => PixelIndex::U16(&i[start..end]),
                };
                sparse(sub, w, b, acc, |x| x);
            }
        }
        BlockData::Quantized { index, value, scale } => {
            let ws = w.map(|w| w * scale);
            sparse(index, ws, value, acc, |q| q as f32)
        }
        // The plain loop for colour-frame blocks: decode to RGB, then add.
        BlockData::FramePlanes { .. } => {
            let d = view.to_dense();
            dense(w, &d, acc);
        }
    }
}

/// The same loop as the kernels' `dense_rgb` (iai-io/src/block/kernel.rs), deliberately: for dense f32 blocks the two
/// candidates differ only in what surrounds it (the accumulators, the prefetch), which is what the benchmark measures.
fn dense(w: [f32; 3], v: &[f32], acc: &mut [f32]) {
    let wp: [f32; LANES] = std::array::from_fn(|i| w[i % 3]);
    let mut ac = acc.chunks_exact_mut(LANES);
    let mut vc = v.chunks_exact(LANES);
    for (a, x) in (&mut ac).zip(&mut vc) {
        for i in 0..LANES {
            a[i] += wp[i] * x[i];
        }
    }
    for (i, (a, x)) in ac.into_remainder().iter_mut().zip(vc.remainder()).enumerate() {
        *a += w[i % 3] * x;
    }
}

fn sparse<T: Copy>(
    index: PixelIndex<'_>,
    w: [f32; 3],
    value: &[T],
    acc: &mut [f32],
    f: impl Fn(T) -> f32,
) {
    let mut add = |i: usize, x: &[T]| {
        if let Some(a) = acc.get_mut(3 * i..3 * i + 3) {
            for c in 0..3 {
                a[c] += w[c] * f(x[c]);
            }
        }
    };
    match index {
        PixelIndex::U8(ix) => {
            ix.iter().zip(value.chunks_exact(3)).for_each(|(&i, x)| add(i.into(), x))
        }
        PixelIndex::U16(ix) => {
            ix.iter().zip(value.chunks_exact(3)).for_each(|(&i, x)| add(i.into(), x))
        }
    }
}
