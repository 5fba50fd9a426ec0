//! Tests of the block kernels over several blocks: the instruction-set choice, both sets within the stated
//! rounding bound of an exact oracle and of each other (also under cancellation), the fixed summation order, and
//! corrupt indices.

use rand::RngExt;

use super::*;
use crate::block::PLANE_WIDTHS;
use crate::testutil::{rng, uniform};

#[test]
fn the_best_instruction_set_is_the_widest_the_cpu_has() {
    assert_eq!(Isa::resolve(Simd::Baseline), Isa::Baseline);
    #[cfg(target_arch = "x86_64")]
    {
        let wide = std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
            && std::arch::is_x86_feature_detected!("f16c");
        let expected = match (wide, std::arch::is_x86_feature_detected!("avx512f")) {
            (true, true) => Isa::Avx512,
            (true, false) => Isa::Avx2,
            (false, _) => Isa::Baseline,
        };
        assert_eq!(Isa::resolve(Simd::Best), expected);
        assert_eq!(BlockSum::new(256, Simd::Best).instruction_set(), expected.name());
        assert_eq!(Simd::Best.instruction_set(), expected.name());
    }
}

/// Owned storage of one block in every encoding, for `pixels` pixels of `c` channels with the given stored pixels.
struct Stored {
    dense: Vec<f32>,
    half: Vec<f16>,
    index8: Vec<u8>,
    index16: Vec<u16>,
    sparse: Vec<f32>,
    sparse_half: Vec<f16>,
    quantized: Vec<i8>,
    frames: Vec<ColourFrame>,
    widths: [u8; 3],
    planes: Vec<u8>,
}

/// A random orthonormal colour frame (rounded to f32).
pub(crate) fn random_frame(r: &mut rand_pcg::Pcg64) -> ColourFrame {
    let v = |r: &mut rand_pcg::Pcg64| {
        let a: [f64; 3] = std::array::from_fn(|_| r.random_range(-1.0..1.0));
        let l = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt().max(1e-3);
        a.map(|x| x / l)
    };
    let e1 = v(r);
    let t = v(r);
    let d = e1[0] * t[0] + e1[1] * t[1] + e1[2] * t[2];
    let n: [f64; 3] = std::array::from_fn(|i| t[i] - d * e1[i]);
    let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    ColourFrame { e1: e1.map(|x| x as f32), n: n.map(|x| (x / l) as f32) }
}

impl Stored {
    fn random(r: &mut rand_pcg::Pcg64, pixels: usize, c: usize, density: f64) -> Stored {
        let index16: Vec<u16> =
            (0..pixels as u16).filter(|_| r.random_bool(density)).collect::<Vec<_>>();
        Stored::with_index(r, pixels, c, index16)
    }

    /// Random values with the given stored pixels (strictly increasing, below `pixels`).
    fn with_index(r: &mut rand_pcg::Pcg64, pixels: usize, c: usize, index16: Vec<u16>) -> Stored {
        let index8 = index16.iter().map(|&i| i as u8).collect();
        let dense = uniform(r, pixels * c, -8.0, 8.0);
        let sparse = uniform(r, index16.len() * c, -8.0, 8.0);
        let widths: [u8; 3] = std::array::from_fn(|_| PLANE_WIDTHS[r.random_range(0..5)]);
        let mut planes = Vec::new();
        let values = crate::block::plane_values(pixels);
        for &w in &widths {
            if w > 0 {
                let qmax = (1i32 << (w - 1)) - 1;
                let q: Vec<i32> = (0..values)
                    .map(|i| if i < pixels { r.random_range(-qmax..=qmax) } else { 0 })
                    .collect();
                crate::block::pack_plane(&q, w, &mut planes);
            }
        }
        Stored {
            // One pixel block's frames, the same in every lightmap (as in a file).
            frames: (0..pixels).map(|i| random_frame(&mut rng(i as u64))).collect(),
            widths,
            planes,
            half: dense.iter().map(|&x| f16::from_f32(x)).collect(),
            sparse_half: sparse.iter().map(|&x| f16::from_f32(x)).collect(),
            quantized: (0..index16.len() * c).map(|_| r.random_range(-127i8..=127)).collect(),
            dense,
            index8,
            index16,
            sparse,
        }
    }

    /// The block in encoding `e` (0..7; 6, the colour-frame planes, RGB only).
    fn view(&self, pixels: usize, c: usize, e: usize) -> BlockView<'_> {
        let index = if pixels <= 256 {
            PixelIndex::U8(&self.index8)
        } else {
            PixelIndex::U16(&self.index16)
        };
        let data = match e {
            0 => BlockData::Zero,
            1 => BlockData::DenseF32(&self.dense),
            2 => BlockData::DenseF16(&self.half),
            3 => BlockData::SparseF32 { index, value: &self.sparse },
            4 => BlockData::SparseF16 { index, value: &self.sparse_half },
            5 => BlockData::Quantized { index, value: &self.quantized, scale: 0.03 },
            _ => BlockData::FramePlanes {
                step: 1.5e-3,
                widths: self.widths,
                planes: &self.planes,
                frames: &self.frames,
            },
        };
        BlockView::new(pixels, c, data).unwrap()
    }
}

/// The exact products π_k of every output value `3p + c` (see [`BlockSum::rounding_bound`]), in f64: exact for
/// the two-factor products, within 2⁻⁵³ relative for the colour frames' three factors.
fn exact_products(views: &[BlockView<'_>], weights: &[[f32; 3]], pixels: usize) -> Vec<Vec<f64>> {
    let mut out = vec![Vec::new(); 3 * pixels];
    for (v, w) in views.iter().zip(weights) {
        let c = v.channels();
        // Stored pixel j of in-block index i: `at[i] = Some(j)`.
        let stored = |index: PixelIndex<'_>| {
            let mut at = vec![None; pixels];
            for j in 0..index.len() {
                at[index.get(j)] = Some(j);
            }
            at
        };
        let mut push = |p: usize, f: &dyn Fn(usize, usize) -> f64| {
            for ch in 0..3 {
                out[3 * p + ch].push(f(ch, if c == 3 { ch } else { 0 }));
            }
        };
        match v.data() {
            BlockData::Zero => {}
            BlockData::DenseF32(x) => {
                (0..pixels).for_each(|p| push(p, &|ch, cc| w[ch] as f64 * x[p * c + cc] as f64))
            }
            BlockData::DenseF16(x) => {
                (0..pixels).for_each(|p| push(p, &|ch, cc| w[ch] as f64 * x[p * c + cc].to_f64()))
            }
            BlockData::SparseF32 { index, value } => {
                for (p, j) in stored(index).into_iter().enumerate() {
                    if let Some(j) = j {
                        push(p, &|ch, cc| w[ch] as f64 * value[j * c + cc] as f64);
                    }
                }
            }
            BlockData::SparseF16 { index, value } => {
                for (p, j) in stored(index).into_iter().enumerate() {
                    if let Some(j) = j {
                        push(p, &|ch, cc| w[ch] as f64 * value[j * c + cc].to_f64());
                    }
                }
            }
            BlockData::Quantized { index, value, scale } => {
                for (p, j) in stored(index).into_iter().enumerate() {
                    if let Some(j) = j {
                        push(p, &|ch, cc| (w[ch] * scale) as f64 * value[j * c + cc] as f64);
                    }
                }
            }
            BlockData::FramePlanes { step, widths, planes, frames } => {
                let values = plane_values(pixels);
                for (j, range) in plane_ranges(pixels, widths).into_iter().enumerate() {
                    if range.is_empty() {
                        continue;
                    }
                    for (p, frame) in frames.iter().enumerate().take(pixels) {
                        let q = crate::block::planes::plane_value(
                            &planes[range.clone()],
                            widths[j],
                            values,
                            p,
                        );
                        let a = frame.axes()[j];
                        for ch in 0..3 {
                            out[3 * p + ch].push(a[ch] as f64 * (w[ch] * step) as f64 * q as f64);
                        }
                    }
                }
            }
        }
    }
    out
}

/// Checks the bound of [`BlockSum::rounding_bound`]: each of `best` and `baseline` within γ·Σ|π| of the exact
/// sum, and the two within 2γ·Σ|π| of each other. Returns how many values differ between them and the largest
/// difference as a fraction of its bound.
#[track_caller]
fn check_bound(
    views: &[BlockView<'_>],
    weights: &[[f32; 3]],
    pixels: usize,
    best: &[f32],
    baseline: &[f32],
    what: &str,
) -> (usize, f64) {
    let gamma = BlockSum::rounding_bound(views.len());
    let (mut differ, mut worst) = (0, 0f64);
    for (i, products) in exact_products(views, weights, pixels).iter().enumerate() {
        let exact: f64 = products.iter().sum();
        let magnitude: f64 = products.iter().map(|x| x.abs()).sum();
        // The oracle's own f64 rounding, and f32 underflow (2⁻¹⁵⁰ per rounding).
        let slack = 1e-13 * magnitude + (views.len() + 5) as f64 * 2f64.powi(-150);
        let bound = gamma * magnitude + slack;
        for (name, got) in [("best", best[i]), ("baseline", baseline[i])] {
            let err = (got as f64 - exact).abs();
            assert!(
                err <= bound,
                "{what}, value {i}, {name}: {got} vs exact {exact}, error {err} > γ·Σ|π| = {bound}"
            );
        }
        let d = (best[i] as f64 - baseline[i] as f64).abs();
        assert!(
            d <= 2.0 * bound,
            "{what}, value {i}: {} vs {}, {d} > 2γ·Σ|π|",
            best[i],
            baseline[i]
        );
        if best[i].to_bits() != baseline[i].to_bits() {
            differ += 1;
            worst = worst.max(d / (2.0 * bound));
        }
    }
    (differ, worst)
}

/// The baseline's sum of `views` and the fused one (the same bits from every fused build this CPU has: the
/// AVX2 and AVX-512 builds do the same fused operations in the same order), each checked to give the same bits
/// again with reused accumulators; `None` for the fused sum where the CPU has no fused build.
fn sums(
    views: &[BlockView<'_>],
    weights: &[[f32; 3]],
    pixels: usize,
) -> (Vec<f32>, Option<Vec<f32>>) {
    let mut outs = Isa::available().into_iter().map(|isa| {
        let mut sum = BlockSum::with_isa(pixels.next_power_of_two(), isa);
        let mut out = vec![f32::NAN; 3 * pixels];
        sum.sum_into(views, weights, &mut out);
        let mut again = vec![0.0; 3 * pixels];
        sum.sum_into(views, weights, &mut again);
        assert!(out.iter().zip(&again).all(|(a, b)| a.to_bits() == b.to_bits()), "{isa:?} again");
        // How the blocks ahead are asked for changes only timing.
        assert_eq!(sum.prefetch(), Prefetch::Head, "the default");
        for prefetch in [Prefetch::Whole, Prefetch::Off] {
            let mut sum =
                BlockSum::with_isa(pixels.next_power_of_two(), isa).with_prefetch(prefetch);
            sum.sum_into(views, weights, &mut again);
            assert!(
                out.iter().zip(&again).all(|(a, b)| a.to_bits() == b.to_bits()),
                "{isa:?}, {prefetch:?}: other bits"
            );
        }
        (isa, out)
    });
    let (_, baseline) = outs.next().unwrap_or_else(|| unreachable!("the baseline is always there"));
    let mut fused: Option<Vec<f32>> = None;
    for (isa, out) in outs {
        if let Some(f) = &fused {
            assert!(
                f.iter().zip(&out).all(|(a, b)| a.to_bits() == b.to_bits()),
                "{isa:?}: other bits"
            );
        }
        fused = Some(out);
    }
    (baseline, fused)
}

#[test]
fn sums_of_mixed_encodings_are_within_the_rounding_bound_of_an_exact_oracle_with_either_instruction_set()
 {
    for pixels in [1usize, 47, 200, 256, 1000, 2049] {
        for c in [1usize, 3] {
            let mut r = rng((pixels * 10 + c) as u64);
            let stored: Vec<Stored> = (0..20)
                .map(|_| {
                    let density = [0.05, 0.3, 0.9, 1.0][r.random_range(0..4)];
                    Stored::random(&mut r, pixels, c, density)
                })
                .collect();
            let views: Vec<BlockView<'_>> = stored
                .iter()
                .map(|s| s.view(pixels, c, r.random_range(0..if c == 3 { 7 } else { 6 })))
                .collect();
            let weights: Vec<[f32; 3]> = (0..views.len())
                .map(|_| std::array::from_fn(|_| r.random_range(-2.0..2.0)))
                .collect();
            let (baseline, fused) = sums(&views, &weights, pixels);
            check_bound(
                &views,
                &weights,
                pixels,
                fused.as_ref().unwrap_or(&baseline),
                &baseline,
                &format!("{pixels} px, {c} ch"),
            );
        }
    }
}

/// The adversarial case of the bound: per encoding, 150 terms (over two batches of colour-frame terms) with
/// weights of both signs over six decades, and a last dense term that cancels their sum to within one f32
/// rounding, so the result is tiny against Σ|π| and the roundings are all there is. Both builds stay within the
/// bound, and the fused build does differ from the baseline (it fuses every encoding).
#[test]
fn the_two_instruction_sets_agree_within_the_bound_under_cancellation() {
    for pixels in [256usize, 1000] {
        for e in 1..7 {
            let mut r = rng((pixels * 7 + e) as u64);
            let density = if (3..6).contains(&e) { 0.6 } else { 1.0 };
            let stored: Vec<Stored> =
                (0..150).map(|_| Stored::random(&mut r, pixels, 3, density)).collect();
            let mut views: Vec<BlockView<'_>> =
                stored.iter().map(|s| s.view(pixels, 3, e)).collect();
            let mut weights: Vec<[f32; 3]> = (0..views.len())
                .map(|_| {
                    std::array::from_fn(|_| {
                        let sign = if r.random_bool(0.5) { 1.0 } else { -1.0 };
                        sign * 10f32.powf(r.random_range(-3.0..3.0))
                    })
                })
                .collect();
            let cancel: Vec<f32> = exact_products(&views, &weights, pixels)
                .iter()
                .map(|p| -(p.iter().sum::<f64>() as f32))
                .collect();
            views.push(BlockView::new(pixels, 3, BlockData::DenseF32(&cancel)).unwrap());
            weights.push([1.0; 3]);
            let (baseline, fused) = sums(&views, &weights, pixels);
            let (differ, worst) = check_bound(
                &views,
                &weights,
                pixels,
                fused.as_ref().unwrap_or(&baseline),
                &baseline,
                &format!("encoding {e}, {pixels} px"),
            );
            eprintln!(
                "encoding {e}, {pixels} px: {differ} values differ, at most {worst:.2e} of the bound"
            );
            if fused.is_some() {
                assert!(
                    differ > 0,
                    "encoding {e}, {pixels} px: the fused build gave the baseline's bits"
                );
            }
        }
    }
}

/// The sparse scatters (encodings 3, 4, 5; colour and grey; u8 and u16 indices) at the edges of their loops:
/// the first and last pixel of the block, the payload's last pixel (which the fused build reads padded, never
/// past the payload), every count of stored pixels around the fused build's groups (eight colour pixels, four grey ones), nnz = 1, n − 1 and
/// n; each alone and three at once over the same pixels, within the bound of the oracle and of the baseline.
#[test]
fn sparse_scatters_are_within_the_bound_at_the_edges_of_their_loops() {
    for pixels in [256usize, 1000] {
        let n = pixels as u16;
        let mut sets: Vec<Vec<u16>> =
            vec![vec![0], vec![n - 1], vec![0, n - 1], (0..n - 1).collect(), (1..n).collect()];
        sets.push((0..n).collect());
        for k in 1..=17 {
            sets.push((0..k).collect());
            sets.push((n - k..n).collect());
            sets.push((0..k).map(|i| i * (n / k)).collect());
        }
        for c in [1usize, 3] {
            for e in 3..6 {
                for (s, index) in sets.iter().enumerate() {
                    let mut r = rng((pixels * 1000 + s * 10 + c * 7 + e) as u64);
                    let stored: Vec<Stored> = (0..3)
                        .map(|_| Stored::with_index(&mut r, pixels, c, index.clone()))
                        .collect();
                    let views: Vec<BlockView<'_>> =
                        stored.iter().map(|s| s.view(pixels, c, e)).collect();
                    let weights: Vec<[f32; 3]> = (0..views.len())
                        .map(|_| std::array::from_fn(|_| r.random_range(-2.0..2.0)))
                        .collect();
                    for terms in [1, 3] {
                        let (views, weights) = (&views[..terms], &weights[..terms]);
                        let (baseline, fused) = sums(views, weights, pixels);
                        check_bound(
                            views,
                            weights,
                            pixels,
                            fused.as_ref().unwrap_or(&baseline),
                            &baseline,
                            &format!("encoding {e}, {c} ch, {pixels} px, set {s}, {terms} terms"),
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn an_empty_term_list_writes_zeros() {
    let mut sum = BlockSum::new(16, Simd::Best);
    let mut out = vec![f32::NAN; 12];
    sum.sum_into(&[], &[], &mut out);
    assert!(out.iter().all(|&x| x.to_bits() == 0));
}

#[test]
fn corrupt_sparse_indices_never_panic_nor_reach_the_output_of_later_blocks() {
    // Indices beyond the block (and unsorted) as an unverified file may hold them.
    let value = [1.0f32; 12];
    let bad8 = [3u8, 250, 2, 255];
    let bad16 = [60000u16, 1, 65535, 0];
    let q = [1i8; 12];
    let mut sum = BlockSum::new(300, Simd::Best);
    for index in [PixelIndex::U8(&bad8), PixelIndex::U16(&bad16)] {
        for data in [
            BlockData::SparseF32 { index, value: &value },
            BlockData::Quantized { index, value: &q, scale: 1.0 },
        ] {
            let view = BlockView::new(4, 3, data).unwrap();
            let mut out = vec![0.0; 12];
            sum.sum_into(&[view], &[[1.0; 3]], &mut out);
            // A clean block after it sums to exactly zero: the stray writes were cleared or are never read.
            let zero = [0.0f32; 12];
            let clean = BlockView::new(4, 3, BlockData::DenseF32(&zero)).unwrap();
            sum.sum_into(&[clean], &[[1.0; 3]], &mut out);
            assert!(out.iter().all(|&x| x == 0.0), "{out:?}");
        }
    }
}

#[test]
#[should_panic(expected = "blocks of one shape")]
fn blocks_of_different_shapes_are_refused() {
    let a = [1.0f32; 6];
    let views = [
        BlockView::new(2, 3, BlockData::DenseF32(&a)).unwrap(),
        BlockView::new(6, 1, BlockData::DenseF32(&a)).unwrap(),
    ];
    BlockSum::new(8, Simd::Best).sum_into(&views, &[[1.0; 3]; 2], &mut [0.0; 6]);
}

#[test]
fn colour_frame_strips_decode_every_width_like_the_plane_layout() {
    let values = 192;
    let mut r = rng(15);
    for w in [4u8, 8, 12, 16] {
        let qmax = (1i32 << (w - 1)) - 1;
        let q: Vec<i32> = (0..values).map(|_| r.random_range(-qmax..=qmax)).collect();
        let mut plane = Vec::new();
        crate::block::pack_plane(&q, w, &mut plane);
        for s in (0..values).step_by(STRIP) {
            let got = strip_values(&plane, w, values, s);
            let want: [f32; STRIP] = std::array::from_fn(|i| q[s + i] as f32);
            assert_eq!(got, want, "width {w}, strip {s}");
        }
    }
}

/// Many colour-frame terms (several batches of `frame_terms`) sum to the bits of the term-by-term definition:
/// per accumulator 3c + j, `Σ_t (w_t[c] · step_t) · q_tj(p)` in term order from 0 (product and sum rounded
/// apart in the baseline build, fused in the AVX2 build), then the rotation of `finish_into`.
#[test]
fn colour_frame_sums_over_several_batches_have_the_bits_of_the_term_by_term_sum() {
    for pixels in [1usize, 100, 300, 1024] {
        let mut r = rng(pixels as u64 + 150);
        let terms = 2 * FRAME_BATCH + 7;
        let stored: Vec<Stored> =
            (0..terms).map(|_| Stored::random(&mut r, pixels, 3, 1.0)).collect();
        let views: Vec<BlockView<'_>> = stored.iter().map(|s| s.view(pixels, 3, 6)).collect();
        let weights: Vec<[f32; 3]> =
            (0..terms).map(|_| std::array::from_fn(|_| r.random_range(-2.0..2.0))).collect();
        let values = plane_values(pixels);
        let want = |fuse: bool| {
            let mut want = vec![0f32; 3 * pixels];
            for p in 0..pixels {
                let mut f = [0f32; 9];
                for (v, w) in views.iter().zip(&weights) {
                    let BlockData::FramePlanes { step, widths, planes, .. } = v.data() else {
                        unreachable!()
                    };
                    for (j, range) in plane_ranges(pixels, widths).into_iter().enumerate() {
                        if !range.is_empty() {
                            let q = crate::block::planes::plane_value(
                                &planes[range],
                                widths[j],
                                values,
                                p,
                            );
                            for c in 0..3 {
                                let a = f[3 * c + j];
                                f[3 * c + j] = if fuse {
                                    (w[c] * step).mul_add(q as f32, a)
                                } else {
                                    a + w[c] * step * q as f32
                                };
                            }
                        }
                    }
                }
                let [e1, e2, n] = stored[0].frames[p].axes();
                for c in 0..3 {
                    want[3 * p + c] =
                        0.0 + (e1[c] * f[3 * c] + e2[c] * f[3 * c + 1] + n[c] * f[3 * c + 2]);
                }
            }
            want
        };
        for isa in Isa::available() {
            let want = want(isa != Isa::Baseline);
            let mut out = vec![f32::NAN; 3 * pixels];
            BlockSum::with_isa(1024, isa).sum_into(&views, &weights, &mut out);
            assert!(
                out.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits()),
                "{pixels} px, {isa:?}"
            );
        }
    }
}
