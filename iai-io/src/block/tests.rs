//! Tests of block views, and of the kernels on one block against a naive oracle (several blocks: `kernel/tests.rs`).

use super::*;
use crate::testutil::{rng, uniform};

/// The naive weighted sum of one block: decode, then `out[3p + c] = 0 + w[c] · value(p, c or 0)`.
fn naive(view: &BlockView<'_>, w: [f32; 3]) -> Vec<f32> {
    let dense = view.to_dense();
    let c = view.channels();
    (0..3 * view.pixels())
        .map(|i| {
            let (p, ch) = (i / 3, i % 3);
            0.0 + w[ch] * dense[p * c + if c == 3 { ch } else { 0 }]
        })
        .collect()
}

#[track_caller]
fn check(view: BlockView<'_>) {
    let w = [0.5, -2.0, 3.0];
    let slow = naive(&view, w);
    for simd in [Simd::Best, Simd::Baseline] {
        let mut sum = BlockSum::new(view.pixels().max(1), simd);
        let mut fast = vec![f32::NAN; 3 * view.pixels()];
        sum.sum_into(&[view], &[w], &mut fast);
        if matches!(view.data(), BlockData::Quantized { .. }) {
            // The kernel folds the scale into the weight: (w · scale) · q rounds differently from w · (q · scale).
            for (a, b) in fast.iter().zip(&slow) {
                assert!((a - b).abs() <= 1e-6 * b.abs().max(1.0), "{a} vs {b}");
            }
        } else {
            assert_eq!(fast, slow, "{:?} {simd:?}", view.data());
        }
    }
}

#[test]
fn kernels_match_the_oracle_for_every_encoding_and_length() {
    for c in [1usize, 3] {
        for pixels in [0usize, 1, 15, 16, 17, 47, 48, 49, 200, 255, 256, 1000] {
            let mut r = rng(pixels as u64);
            let v = uniform(&mut r, pixels * c, -4.0, 4.0);
            let h: Vec<f16> = v.iter().map(|&x| f16::from_f32(x)).collect();
            check(BlockView::new(pixels, c, BlockData::DenseF32(&v)).unwrap());
            check(BlockView::new(pixels, c, BlockData::DenseF16(&h)).unwrap());
            check(BlockView::new(pixels, c, BlockData::Zero).unwrap());
            let idx16: Vec<u16> = (0..pixels as u16).filter(|i| i % 3 != 1).collect();
            let nnz = idx16.len();
            let idx8: Vec<u8> = idx16.iter().map(|&i| i as u8).collect();
            let q: Vec<i8> = (0..nnz * c).map(|i| (i % 255) as i8).collect();
            for index in [PixelIndex::U16(&idx16), PixelIndex::U8(&idx8)] {
                if matches!(index, PixelIndex::U8(_)) && pixels > 256 {
                    continue;
                }
                let vs = &v[..nnz * c];
                let hs = &h[..nnz * c];
                check(
                    BlockView::new(pixels, c, BlockData::SparseF32 { index, value: vs }).unwrap(),
                );
                check(
                    BlockView::new(pixels, c, BlockData::SparseF16 { index, value: hs }).unwrap(),
                );
                check(
                    BlockView::new(
                        pixels,
                        c,
                        BlockData::Quantized { index, value: &q, scale: 0.01 },
                    )
                    .unwrap(),
                );
            }
        }
    }
}

#[test]
fn views_check_their_lengths_and_indices() {
    let v = [1.0f32; 6];
    assert!(BlockView::new(2, 3, BlockData::DenseF32(&v)).is_some());
    assert!(BlockView::new(3, 3, BlockData::DenseF32(&v)).is_none());
    assert!(BlockView::new(6, 2, BlockData::DenseF32(&v)).is_none());
    let idx = [0u8, 5];
    assert!(
        BlockView::new(1, 3, BlockData::SparseF32 { index: PixelIndex::U8(&idx), value: &v })
            .is_none()
    );
    assert!(PixelIndex::U8(&[0, 2, 3]).is_valid(4));
    assert!(!PixelIndex::U8(&[0, 2, 2]).is_valid(4));
    assert!(!PixelIndex::U16(&[0, 4]).is_valid(4));
    assert!(PixelIndex::U16(&[]).is_valid(0));
}
