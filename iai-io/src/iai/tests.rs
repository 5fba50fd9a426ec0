//! Tests of the `.iai` format.

use proptest::prelude::*;

use super::*;
use crate::testutil::{assert_close, dir_entries, hex_dump, rng, scratch, uniform};

/// Writes `images` under `header` to `path`.
fn write(path: &Path, header: &IaiHeader, images: &[Vec<f32>]) {
    let mut w = IaiWriter::create(path, header).unwrap();
    for im in images {
        w.write_image(im).unwrap();
    }
    w.finish().unwrap();
}

fn fixture(seed: u64, sample_type: SampleType) -> (IaiHeader, Vec<Vec<f32>>) {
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

/// Reads the same file through memory, bytes and mmap, checking each against the expected images.
#[track_caller]
fn check(path: &Path, header: &IaiHeader, images: &[Vec<f32>], eps: f32) {
    let bytes = std::fs::read(path).unwrap();
    // SAFETY: the test owns the file and does not modify it while mapped.
    #[allow(unsafe_code)]
    let mapped = unsafe { IaiReader::open_mmap(path) }.unwrap();
    for reader in [IaiReader::open(path).unwrap(), IaiReader::from_bytes(&bytes).unwrap(), mapped] {
        assert_eq!(reader.header(), header);
        reader.verify().unwrap();
        let mut out = vec![0.0; header.samples_per_image()];
        for (i, im) in images.iter().enumerate() {
            reader.read_image_into(i, &mut out).unwrap();
            assert_close(&out, im, eps);
        }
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
        let iai = IaiReader::open(&path).unwrap();
        for range in [0..63, 0..1, 5..17, 62..63, 10..10] {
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
        assert!(matches!(iai.read_tile_into(62..64, &mut out), Err(Error::Argument { .. })));
        assert!(matches!(iai.read_tile_into(0..2, &mut out), Err(Error::Argument { .. })));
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

use rand::RngExt;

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

/// The header bytes of a tiny file, locked: a change here is a format change (bump `IAI_VERSION`).
#[test]
fn golden_header_bytes() {
    let (_d, path) = scratch("g.iai");
    let mut header =
        IaiHeader::new(2, 1, Channels::Mono, SampleType::F32, DirectionSource::Isocube { n: 1 });
    header.metadata.insert("scene".into(), "golden".into());
    let images: Vec<Vec<f32>> = (0..6).map(|i| vec![i as f32, 0.5]).collect();
    write(&path, &header, &images);
    let bytes = std::fs::read(&path).unwrap();
    let data_offset = u64::from_le_bytes(bytes[96..104].try_into().unwrap()) as usize;
    // Everything before the payload: fixed header, metadata, checksum table.
    expect_test::expect![[r#"
        0000: 89 49 41 49 0d 0a 1a 0a 0d 0c 0b 0a 01 00 00 00
        0010: 02 00 00 00 01 00 00 00 01 00 00 00 00 00 00 00
        0020: 00 00 00 00 01 00 00 00 06 00 00 00 00 00 00 00
        0030: 02 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00
        0040: 0e 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00
        0050: 00 00 00 00 00 00 00 00 90 00 00 00 00 00 00 00
        0060: c0 00 00 00 00 00 00 00 40 00 00 00 00 00 00 00
        0070: 40 02 00 00 00 00 00 00 00 00 00 00 8a 4e ab 37
        0080: 01 05 73 63 65 6e 65 06 67 6f 6c 64 65 6e 00 00
        0090: 54 f2 44 d3 db c9 85 ee 1d aa b7 8b 71 a0 ef 84
        00a0: c5 be 07 95 f3 bb ab 92 00 00 00 00 00 00 00 00
        00b0: 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00
    "#]]
    .assert_eq(&hex_dump(&bytes[..data_offset]));
}

#[test]
fn drop_without_finish_keeps_the_old_file_and_leaves_no_temp() {
    let (dir, path) = scratch("keep.iai");
    let (header, images) = fixture(4, SampleType::F32);
    write(&path, &header, &images);
    let before = std::fs::read(&path).unwrap();
    {
        let mut w = IaiWriter::create(&path, &header).unwrap();
        w.write_image(&images[0]).unwrap();
        w.write_image(&images[1]).unwrap();
        // Dropped mid-way, as on an error or a panic.
    }
    assert_eq!(std::fs::read(&path).unwrap(), before);
    assert_eq!(dir_entries(dir.path()), ["keep.iai"]);
    // A panic while writing behaves the same.
    let r = std::panic::catch_unwind(|| {
        let mut w = IaiWriter::create(&path, &header).unwrap();
        w.write_image(&images[0]).unwrap();
        panic!("capture crashed");
    });
    assert!(r.is_err());
    assert_eq!(std::fs::read(&path).unwrap(), before);
    assert_eq!(dir_entries(dir.path()), ["keep.iai"]);
    // A crashed writer's temporary file (here: flushed by hand) is refused by its magic.
    let mut w = IaiWriter::create(&path, &header).unwrap();
    for im in &images {
        w.write_image(im).unwrap();
    }
    std::io::Write::flush(w.file.writer()).unwrap();
    let temp = dir_entries(dir.path()).into_iter().find(|n| n.ends_with(".tmp")).unwrap();
    let bytes = std::fs::read(dir.path().join(temp)).unwrap();
    assert!(bytes.len() > 128);
    let e = IaiReader::from_bytes_with(&bytes, &ReadOptions::structure_only()).unwrap_err();
    assert!(matches!(e, Error::Magic { .. }), "{e}");
    w.finish().unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), before, "the same images give the same file");
    // finish() with missing images fails and also keeps the old file.
    let mut w = IaiWriter::create(&path, &header).unwrap();
    w.write_image(&images[0]).unwrap();
    assert!(matches!(w.finish(), Err(Error::Argument { .. })));
    assert_eq!(std::fs::read(&path).unwrap(), before);
    assert_eq!(dir_entries(dir.path()), ["keep.iai"]);
}

#[test]
fn writer_rejects_bad_arguments() {
    let (_d, path) = scratch("bad.iai");
    let (header, images) = fixture(5, SampleType::F16);
    let mut w = IaiWriter::create(&path, &header).unwrap();
    assert!(matches!(w.write_image(&images[0][1..]), Err(Error::Argument { .. })));
    let mut nan = images[0].clone();
    nan[4] = f32::NAN;
    assert!(matches!(
        w.write_image(&nan),
        Err(Error::BadSample { part: Part::Image { index: 0 }, .. })
    ));
    let mut big = images[0].clone();
    big[0] = 1e6;
    assert!(matches!(w.write_image(&big), Err(Error::BadSample { .. })));
    for im in &images {
        w.write_image(im).unwrap();
    }
    assert!(matches!(w.write_image(&images[0]), Err(Error::Argument { .. })));
    w.finish().unwrap();

    let mut h = header.clone();
    h.directions = DirectionSource::Explicit(vec![[1.0, 1.0, 0.0]]);
    assert!(matches!(IaiWriter::create(&path, &h), Err(Error::Argument { .. })));
    h.directions = DirectionSource::Isocube { n: 0 };
    assert!(matches!(IaiWriter::create(&path, &h), Err(Error::Argument { .. })));
    h.directions = DirectionSource::Isocube { n: 1 };
    h.mask = Some(Mask::from_fn(5, 4, |_, _| false));
    assert!(matches!(IaiWriter::create(&path, &h), Err(Error::Argument { .. })));
    h.mask = Some(Mask::all(4, 4));
    assert!(matches!(IaiWriter::create(&path, &h), Err(Error::Argument { .. })));
}

/// A small valid file's bytes.
fn small_file() -> Vec<u8> {
    let (_d, path) = scratch("s.iai");
    let (header, images) = fixture(6, SampleType::F32);
    write(&path, &header, &images);
    std::fs::read(&path).unwrap()
}

/// Rewrites fixed-header bytes at `offset` and fixes the header checksum, so only the semantic check can fail.
fn patch(bytes: &mut [u8], offset: usize, value: &[u8]) {
    bytes[offset..offset + value.len()].copy_from_slice(value);
    let data_offset = u64::from_le_bytes(bytes[96..104].try_into().unwrap()) as usize;
    let end = data_offset.min(bytes.len());
    let crc = wire::header_crc(&bytes[..end]);
    bytes[124..128].copy_from_slice(&crc.to_le_bytes());
}

#[test]
fn every_truncation_is_an_error() {
    let bytes = small_file();
    for len in 0..bytes.len() {
        let err = IaiReader::from_bytes(&bytes[..len]).unwrap_err();
        assert!(
            matches!(err, Error::Truncated { .. } | Error::Magic { .. } | Error::Checksum { .. }),
            "length {len}: {err}"
        );
    }
    let mut longer = bytes.clone();
    longer.push(0);
    assert!(matches!(IaiReader::from_bytes(&longer), Err(Error::Invalid { part: Part::File, .. })));
}

#[test]
fn damaged_files_name_what_is_wrong() {
    let good = small_file();
    let data_offset = u64::from_le_bytes(good[96..104].try_into().unwrap()) as usize;
    let stride = u64::from_le_bytes(good[104..112].try_into().unwrap()) as usize;

    let mut b = good.clone();
    b[0] = b'X';
    assert!(matches!(IaiReader::from_bytes(&b), Err(Error::Magic { .. })));

    let mut b = good.clone();
    b[12] = 2;
    let e = IaiReader::from_bytes(&b).unwrap_err();
    assert!(matches!(e, Error::Version { expected: 1, found: 2, .. }), "{e}");
    assert!(e.to_string().contains("unsupported format version 2 (expected 1)"), "{e}");

    let mut b = good.clone();
    b[8] = 0x0A;
    assert!(matches!(
        IaiReader::from_bytes(&b),
        Err(Error::Invalid { part: Part::FixedHeader, .. })
    ));

    // A flipped payload byte in image 3: named by the checksum error, found by `verify`, not by structure.
    let mut b = good.clone();
    b[data_offset + 3 * stride + 5] ^= 0x40;
    let e = IaiReader::from_bytes(&b).unwrap_err();
    assert!(matches!(e, Error::Checksum { part: Part::Image { index: 3 }, .. }), "{e}");
    assert!(e.to_string().contains("<memory>: reference image 3: checksum mismatch"), "{e}");
    let lazy = IaiReader::from_bytes_with(&b, &ReadOptions::structure_only()).unwrap();
    assert!(lazy.verify_image(2).is_ok());
    assert!(lazy.verify_image(3).is_err());

    // A flipped header byte.
    let mut b = good.clone();
    b[130] ^= 1;
    assert!(matches!(
        IaiReader::from_bytes(&b),
        Err(Error::Checksum { part: Part::FixedHeader, .. })
    ));

    // Mask count ≠ stored pixels: claim one pixel fewer (the layout then disagrees too), or keep the count and
    // clear a mask bit.
    let mut b = good.clone();
    let mask_offset = u64::from_le_bytes(b[72..80].try_into().unwrap()) as usize;
    let first_set = (0..8).find(|i| b[mask_offset] & (1 << i) != 0).unwrap();
    let byte = b[mask_offset] & !(1 << first_set);
    patch(&mut b, mask_offset, &[byte]);
    let e = IaiReader::from_bytes(&b).unwrap_err();
    assert!(matches!(e, Error::Invalid { part: Part::Mask, .. }), "{e}");

    // Sizes that overflow: a huge image with a huge pixel count.
    let mut b = good.clone();
    patch(&mut b, 16, &u32::MAX.to_le_bytes());
    patch(&mut b, 20, &u32::MAX.to_le_bytes());
    patch(&mut b, 48, &(u64::MAX / 2).to_le_bytes());
    assert!(IaiReader::from_bytes(&b).is_err());
    let mut b = good.clone();
    patch(&mut b, 40, &u64::MAX.to_le_bytes());
    assert!(IaiReader::from_bytes(&b).is_err());

    // A lying metadata length (would read past the file; nothing is allocated for it).
    let mut b = good.clone();
    patch(&mut b, 64, &(1u64 << 60).to_le_bytes());
    assert!(IaiReader::from_bytes(&b).is_err());

    // Bad enums.
    for (offset, value) in [(24, 2u32), (28, 7), (32, 9), (56, 3)] {
        let mut b = good.clone();
        patch(&mut b, offset, &value.to_le_bytes());
        let e = IaiReader::from_bytes(&b).unwrap_err();
        assert!(matches!(e, Error::Invalid { .. }), "offset {offset}: {e}");
    }

    // Garbage metadata with a consistent header.
    let mut b = good.clone();
    let meta_len = u64::from_le_bytes(b[64..72].try_into().unwrap()) as usize;
    let junk = vec![0xFF; meta_len];
    patch(&mut b, 128, &junk);
    assert!(matches!(IaiReader::from_bytes(&b), Err(Error::Invalid { part: Part::Metadata, .. })));

    // A non-unit explicit direction.
    let mut b = good.clone();
    let dir_offset = u64::from_le_bytes(b[80..88].try_into().unwrap()) as usize;
    patch(&mut b, dir_offset, &2f32.to_le_bytes());
    assert!(matches!(
        IaiReader::from_bytes(&b),
        Err(Error::Invalid { part: Part::Directions, .. })
    ));
}

#[test]
fn random_damage_never_panics() {
    let good = small_file();
    let mut r = rng(7);
    for _ in 0..2000 {
        let mut b = good.clone();
        for _ in 0..r.random_range(1..4) {
            let i = r.random_range(0..b.len());
            b[i] = r.random();
        }
        if r.random_bool(0.5) {
            let i = r.random_range(0..b.len().min(600));
            let v = b[i..i + 4].to_vec();
            patch(&mut b, i.min(120), &v);
        }
        let _ = IaiReader::from_bytes(&b);
    }
}
