//! Tests of the `.iai` format as a whole (headers and images written and read back through every reader), and the
//! fixtures the writer's and the reader's own tests share.

use proptest::prelude::*;
use rand::RngExt;

use std::path::Path;

use half::f16;

use super::*;
use crate::error::Error;
use crate::limits::ReadOptions;
use crate::testutil::{assert_close, rng, scratch, uniform};
use crate::types::{Channels, Mask, SampleType};
use crate::wire;

/// Writes `images` under `header` to `path`.
pub(super) fn write(path: &Path, header: &IaiHeader, images: &[Vec<f32>]) {
    let mut w = IaiWriter::create(path, header).unwrap();
    for im in images {
        w.write_image(im).unwrap();
    }
    w.finish().unwrap();
}

pub(super) fn fixture(seed: u64, sample_type: SampleType) -> (IaiHeader, Vec<Vec<f32>>) {
    let mut r = rng(seed);
    let dirs: Vec<[f32; 3]> = (0..7)
        .map(|i| {
            let t = i as f32 * 0.7;
            [t.cos() * 0.6, t.sin() * 0.6, 0.8]
        })
        .collect();
    let mut header =
        IaiHeader::new(5, 4, Channels::Rgb, sample_type, DirectionSource::Explicit(dirs));
    header.mask = Some(Mask::from_fn(5, 4, |x, y| (x + y) % 3 != 0));
    header.metadata.insert("scene".into(), "fixture".into());
    let n = header.samples_per_image();
    let images = (0..7).map(|_| uniform(&mut r, n, 0.0, 4.0)).collect();
    (header, images)
}

/// Streaming readers with buffers from the smallest to one larger than the file.
pub(super) fn streaming_readers(path: &Path) -> Vec<IaiReader> {
    [64, 100, 1000, 1 << 20]
        .into_iter()
        .map(|buffer_bytes| {
            IaiReader::open_streaming(path, &ReadOptions { buffer_bytes, ..ReadOptions::default() })
                .unwrap()
        })
        .collect()
}

/// Reads the same file through memory, bytes, mmap and streaming, checking each against the expected images.
#[track_caller]
fn check(path: &Path, header: &IaiHeader, images: &[Vec<f32>], eps: f32) {
    let bytes = std::fs::read(path).unwrap();
    // SAFETY: the test owns the file and does not modify it while mapped.
    #[allow(unsafe_code)]
    let mapped = unsafe { IaiReader::open_mmap(path) }.unwrap();
    let mut readers =
        vec![IaiReader::open(path).unwrap(), IaiReader::from_bytes(&bytes).unwrap(), mapped];
    readers.extend(streaming_readers(path));
    for reader in readers {
        assert_eq!(reader.header(), header);
        assert!(reader.is_verified() || !reader.is_streaming());
        reader.verify().unwrap();
        let mut out = vec![0.0; header.samples_per_image()];
        for (i, im) in images.iter().enumerate() {
            reader.read_image_into(i, &mut out).unwrap();
            assert_close(&out, im, eps);
            let c = header.channels.count();
            let p = header.covered_pixels();
            let mut part = vec![0.0; (p - 1) * c];
            reader.read_pixels_into(i, 1..p, &mut part).unwrap();
            assert_close(&part, &im[c..], eps);
        }
        let mut wrong = vec![0.0; 2];
        assert!(matches!(
            reader.read_pixels_into(0, 0..1, &mut wrong),
            Err(Error::Argument { .. })
        ));
    }
}

#[test]
fn round_trip_f32_and_f16_through_every_reader() {
    let (_d, path) = scratch("a.iai");
    let (header, images) = fixture(1, SampleType::F32);
    write(&path, &header, &images);
    check(&path, &header, &images, 0.0);

    let (header, images) = fixture(2, SampleType::F16);
    write(&path, &header, &images);
    let rounded: Vec<Vec<f32>> =
        images.iter().map(|im| im.iter().map(|&v| f16::from_f32(v).to_f32()).collect()).collect();
    check(&path, &header, &rounded, 0.0);
}

#[test]
fn tile_matches_naive_transpose() {
    let (_d, path) = scratch("t.iai");
    for st in [SampleType::F32, SampleType::F16] {
        let mut r = rng(3);
        let header = IaiHeader::new(9, 7, Channels::Rgb, st, DirectionSource::Cubemap { n: 2 });
        let m = header.direction_count();
        let images: Vec<Vec<f32>> =
            (0..m).map(|_| uniform(&mut r, header.samples_per_image(), -1.0, 1.0)).collect();
        write(&path, &header, &images);
        let mut readers = vec![IaiReader::open(&path).unwrap()];
        readers.extend(streaming_readers(&path));
        for (iai, range) in readers
            .iter()
            .flat_map(|iai| [0..63, 0..1, 5..17, 62..63, 10..10].into_iter().map(move |r| (iai, r)))
        {
            let mut out = vec![f32::NAN; range.len() * 3 * m];
            iai.read_tile_into(range.clone(), &mut out).unwrap();
            for (p, px) in range.clone().enumerate() {
                for c in 0..3 {
                    for (i, im) in images.iter().enumerate() {
                        let want = match st {
                            SampleType::F32 => im[px * 3 + c],
                            SampleType::F16 => f16::from_f32(im[px * 3 + c]).to_f32(),
                        };
                        assert_eq!(
                            out[(p * 3 + c) * m + i],
                            want,
                            "pixel {px} channel {c} direction {i}"
                        );
                    }
                }
            }
        }
        let mut out = vec![0.0; 3 * m];
        for iai in &readers {
            assert!(matches!(iai.read_tile_into(62..64, &mut out), Err(Error::Argument { .. })));
            assert!(matches!(iai.read_tile_into(0..2, &mut out), Err(Error::Argument { .. })));
        }
    }
}

fn arb_header() -> impl Strategy<Value = IaiHeader> {
    let dirs = prop_oneof![
        (1u32..4).prop_map(|n| DirectionSource::Isocube { n }),
        (1u32..4).prop_map(|n| DirectionSource::Cubemap { n }),
        prop::collection::vec((-1f32..1.0, -1f32..1.0, 0.1f32..1.0), 1..20).prop_map(|v| {
            DirectionSource::Explicit(
                v.into_iter()
                    .map(|(x, y, z)| {
                        let n = (x * x + y * y + z * z).sqrt();
                        [x / n, y / n, z / n]
                    })
                    .collect(),
            )
        }),
    ];
    (
        1u32..13,
        1u32..9,
        prop::bool::ANY,
        prop::bool::ANY,
        dirs,
        prop::option::of(any::<u64>()),
        prop::collection::btree_map("[a-z]{0,8}", "\\PC{0,12}", 0..4),
    )
        .prop_map(|(w, h, rgb, f16, directions, mask_seed, metadata)| {
            let mask = mask_seed.map(|s| {
                let mut r = rng(s);
                let mut m = Mask::from_fn(w, h, |_, _| r.random_bool(0.6));
                if m.covered_count() == 0 {
                    m = Mask::all(w, h);
                }
                m
            });
            IaiHeader {
                width: w,
                height: h,
                channels: if rgb { Channels::Rgb } else { Channels::Mono },
                sample_type: if f16 { SampleType::F16 } else { SampleType::F32 },
                directions,
                mask,
                metadata,
            }
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn header_round_trips(header in arb_header(), seed in any::<u64>()) {
        let (_d, path) = scratch("p.iai");
        let mut r = rng(seed);
        let images: Vec<Vec<f32>> = (0..header.direction_count())
            .map(|_| uniform(&mut r, header.samples_per_image(), 0.0, 100.0))
            .collect();
        write(&path, &header, &images);
        let bytes = std::fs::read(&path).unwrap();
        let reader = IaiReader::from_bytes(&bytes).unwrap();
        prop_assert_eq!(reader.header(), &header);
        let mut out = vec![0.0; header.samples_per_image()];
        for (i, im) in images.iter().enumerate() {
            reader.read_image_into(i, &mut out).unwrap();
            let want: Vec<f32> = match header.sample_type {
                SampleType::F32 => im.clone(),
                SampleType::F16 => im.iter().map(|&v| f16::from_f32(v).to_f32()).collect(),
            };
            prop_assert_eq!(&out, &want);
        }
    }
}

/// A small valid file's bytes.
pub(super) fn small_file() -> Vec<u8> {
    let (_d, path) = scratch("s.iai");
    let (header, images) = fixture(6, SampleType::F32);
    write(&path, &header, &images);
    std::fs::read(&path).unwrap()
}

/// Rewrites fixed-header bytes at `offset` and fixes the header checksum, so only the semantic check can fail.
pub(super) fn patch(bytes: &mut [u8], offset: usize, value: &[u8]) {
    bytes[offset..offset + value.len()].copy_from_slice(value);
    let data_offset = u64::from_le_bytes(bytes[96..104].try_into().unwrap()) as usize;
    let end = data_offset.min(bytes.len());
    let crc = wire::header_crc(&bytes[..end]);
    bytes[124..128].copy_from_slice(&crc.to_le_bytes());
}
