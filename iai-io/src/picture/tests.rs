//! Tests of picture input and output.

use super::*;
use crate::testutil::{assert_close, dir_entries, rng, scratch, uniform};

fn image(seed: u64, w: u32, h: u32, c: usize, lo: f32, hi: f32) -> Image {
    let mut r = rng(seed);
    Image::from_pixels(w, h, c, uniform(&mut r, (w * h) as usize * c, lo, hi)).unwrap()
}

#[test]
fn exr_round_trips_at_both_precisions() {
    let (dir, path) = scratch("a.exr");
    for c in [1, 3, 4] {
        let im = image(c as u64, 13, 7, c, 0.0, 1000.0);
        im.write_exr(&path, ExrPrecision::F32).unwrap();
        let back = read_picture(&path, &PictureOptions::default()).unwrap();
        assert_eq!(back.image, im);
        im.write_exr(&path, ExrPrecision::F16).unwrap();
        let back = read_picture(&path, &PictureOptions::default()).unwrap().image;
        let want: Vec<f32> = im.pixels().iter().map(|&v| f16::from_f32(v).to_f32()).collect();
        assert_eq!(back.pixels(), &want[..]);
    }
    assert_eq!(dir_entries(dir.path()), ["a.exr"]);
}

use half::f16;

#[test]
fn png_round_trips_with_exposure_and_transfer() {
    let (_d, path) = scratch("a.png");
    for (bits, scale) in [(PngBits::Eight, 255.0), (PngBits::Sixteen, 65535.0)] {
        for transfer in [Response::Linear, Response::Srgb] {
            for c in [1, 3, 4] {
                let im = image(7, 9, 5, c, 0.0, 0.25);
                let options = PngOptions { bits, exposure_ev: 2.0, transfer };
                im.write_png(&path, &options).unwrap();
                let read = PictureOptions { response: transfer, ..Default::default() };
                let back = read_picture(&path, &read).unwrap().image;
                assert_eq!(back.channels(), c);
                // Colour values come back ×4 (2 EV); alpha is stored as is.
                let want: Vec<f32> = im
                    .pixels()
                    .iter()
                    .enumerate()
                    .map(|(i, &v)| if c == 4 && i % 4 == 3 { v } else { (v * 4.0).min(1.0) })
                    .collect();
                // Half a quantization step of the encoded value, times the decoding slope (sRGB: ≤ 2.4 / 1.055).
                let slope = if transfer == Response::Srgb { 2.4 / 1.055 } else { 1.0 };
                assert_close(back.pixels(), &want, 0.5 * slope / scale + 1e-6);
            }
        }
    }
}

#[test]
fn encoded_png_is_the_written_file() {
    let (_d, path) = scratch("a.png");
    for bits in [PngBits::Eight, PngBits::Sixteen] {
        for c in [1, 3, 4] {
            let im = image(8, 6, 5, c, -0.5, 3.0);
            let options = PngOptions { bits, exposure_ev: -1.5, transfer: Response::Srgb };
            im.write_png(&path, &options).unwrap();
            assert_eq!(im.encode_png(&options).unwrap(), std::fs::read(&path).unwrap());
        }
    }
}

#[test]
fn pfm_and_hdr_round_trip() {
    let (_d, path) = scratch("a.pfm");
    for c in [1, 3] {
        let im = image(8, 6, 4, c, -5.0, 5.0);
        im.write_pfm(&path).unwrap();
        let back = read_picture(&path, &PictureOptions::clamping()).unwrap();
        let want: Vec<f32> = im.pixels().iter().map(|&v| v.max(0.0)).collect();
        assert_eq!(back.image.pixels(), &want[..]);
        assert_eq!(back.report.negative, im.pixels().iter().filter(|v| **v < 0.0).count() as u64);
    }
    // A big-endian PFM, bottom row first.
    let mut bytes = b"Pf\n2 2\n1.0\n".to_vec();
    for v in [1f32, 2.0, 3.0, 4.0] {
        bytes.extend_from_slice(&v.to_be_bytes());
    }
    std::fs::write(&path, &bytes).unwrap();
    assert_eq!(
        read_picture(&path, &PictureOptions::default()).unwrap().image.pixels(),
        &[3.0, 4.0, 1.0, 2.0]
    );

    let (_d, path) = scratch("a.hdr");
    let im = image(9, 8, 3, 3, 0.01, 300.0);
    im.write_hdr(&path).unwrap();
    let back = read_picture(&path, &PictureOptions::default()).unwrap().image;
    for (pa, pb) in back.pixels().chunks(3).zip(im.pixels().chunks(3)) {
        // RGBE shares one exponent per pixel: the step is at most the pixel's largest channel / 128.
        let max = pb.iter().copied().fold(0f32, f32::max);
        for (a, b) in pa.iter().zip(pb) {
            assert!((a - b).abs() <= max / 128.0, "{a} vs {b}");
        }
    }
}

#[test]
fn bad_samples_are_rejected_with_their_position_or_clamped_and_counted() {
    let (_d, path) = scratch("bad.exr");
    let mut im = image(10, 5, 4, 3, 0.0, 1.0);
    im.pixels_mut()[(2 * 5 + 3) * 3 + 1] = f32::NAN;
    im.pixels_mut()[(3 * 5 + 1) * 3] = -0.5;
    im.pixels_mut()[7] = f32::INFINITY;
    for write in [0, 1] {
        if write == 0 {
            im.write_exr(&path, ExrPrecision::F32).unwrap();
        } else {
            im.write_pfm(&path).unwrap();
        }
        let err = read_picture(
            &path,
            &PictureOptions { non_finite: SamplePolicy::Clamp, ..Default::default() },
        )
        .unwrap_err();
        assert!(
            matches!(err, Error::BadSample { part: Part::Sample { x: 1, y: 3, channel: 0 }, value, .. } if value == -0.5),
            "{err}"
        );
        assert!(
            err.to_string()
                .contains("pixel (x 1, y 3) channel 0: bad sample -0.5 (negative radiance)"),
            "{err}"
        );
        let err = read_picture(
            &path,
            &PictureOptions { negative: SamplePolicy::Clamp, ..Default::default() },
        )
        .unwrap_err();
        assert!(
            matches!(err, Error::BadSample { part: Part::Sample { x: 2, y: 0, channel: 1 }, .. }),
            "{err}"
        );
        let ok = read_picture(&path, &PictureOptions::clamping()).unwrap();
        assert_eq!(ok.report, SampleReport { non_finite: 2, negative: 1 });
        assert!(ok.image.pixels().iter().all(|v| v.is_finite() && *v >= 0.0));
    }
}

#[test]
fn damaged_and_foreign_pictures_are_errors_not_panics() {
    let (dir, path) = scratch("x");
    let mut files = Vec::new();
    let im = image(11, 16, 8, 3, 0.0, 2.0);
    for (name, kind) in [("a.exr", 0), ("a.png", 1), ("a.pfm", 2), ("a.hdr", 3)] {
        let p = dir.path().join(name);
        match kind {
            0 => im.write_exr(&p, ExrPrecision::F16).unwrap(),
            1 => im.write_png(&p, &PngOptions::default()).unwrap(),
            2 => im.write_pfm(&p).unwrap(),
            _ => im.write_hdr(&p).unwrap(),
        }
        files.push(std::fs::read(&p).unwrap());
    }
    let options = PictureOptions::clamping();
    for bytes in &files {
        for len in (0..bytes.len()).step_by(7) {
            let _ = decode_picture(&path, &bytes[..len], &options);
        }
        let mut r = rng(12);
        for _ in 0..200 {
            let mut b = bytes.clone();
            let i = rand::RngExt::random_range(&mut r, 0..b.len());
            b[i] ^= 0xFF;
            let _ = decode_picture(&path, &b, &options);
        }
    }
    assert!(matches!(
        decode_picture(&path, b"GIF89a....", &options),
        Err(Error::Unsupported { .. })
    ));
    assert!(matches!(
        decode_picture(&path, &files[2][..20], &options),
        Err(Error::Truncated { .. })
    ));
    assert!(matches!(
        decode_picture(&path, b"PF\n0 3\n-1\n", &options),
        Err(Error::Invalid { .. })
    ));
    assert!(matches!(
        decode_picture(&path, b"PF\n2 x\n-1\n", &options),
        Err(Error::Invalid { .. })
    ));
    // A picture whose decoded size exceeds the limit.
    let tiny = PictureOptions { limits: Limits { max_alloc: 100 }, ..options };
    for bytes in &files[..2] {
        assert!(matches!(
            decode_picture(&path, bytes, &tiny),
            Err(Error::Limit { .. }) | Err(Error::Image { .. })
        ));
    }
    assert!(matches!(
        read_picture(dir.path().join("missing.exr"), &options),
        Err(Error::Io { .. })
    ));
}

/// At f16 precision a finite value beyond ±65504 is an error naming the sample, and nothing is written; 65504
/// itself is stored.
#[test]
fn f16_exr_refuses_values_beyond_the_f16_range() {
    let (dir, path) = scratch("sun.exr");
    let ok = Image::from_pixels(2, 1, 1, vec![65504.0, 1.0]).unwrap();
    ok.write_exr(&path, ExrPrecision::F16).unwrap();
    assert_eq!(read_picture(&path, &PictureOptions::default()).unwrap().image, ok);
    std::fs::remove_file(&path).unwrap();
    for (i, v) in [(0, 1e6f32), (5, -65505.0), (11, f32::MAX)] {
        let mut data = vec![0.5f32; 12];
        data[i] = v;
        let im = Image::from_pixels(2, 2, 3, data).unwrap();
        let e = im.write_exr(&path, ExrPrecision::F16).unwrap_err();
        let (x, y, channel) = ((i / 3 % 2) as u32, (i / 6) as u32, (i % 3) as u32);
        assert!(
            matches!(e, Error::BadSample { part: Part::Sample { x: ex, y: ey, channel: ec }, value, .. }
                if (ex, ey, ec) == (x, y, channel) && value == v),
            "{v} at {i}: {e}"
        );
        assert!(e.to_string().contains("f16"), "{e}");
        assert!(dir_entries(dir.path()).is_empty(), "{v}: something was written");
        im.write_exr(&path, ExrPrecision::F32).unwrap();
        std::fs::remove_file(&path).unwrap();
    }
}

/// A header declaring more pixels than its file could plausibly hold is refused before decoding, in every
/// format; a constant-colour 2048×1024 picture (the most compressible kind) from each writer reads with the
/// default options.
#[test]
fn declared_sizes_are_bounded_by_the_file() {
    let (_dir, path) = scratch("c");
    let im = Image::from_fn(2048, 1024, 3, |_, _, px| px.fill(0.5));
    type Writer<'a> = &'a dyn Fn(&Path) -> Result<()>;
    let writers: [Writer<'_>; 5] = [
        &|p| im.write_png(p, &PngOptions::default()),
        &|p| im.write_png(p, &PngOptions { bits: PngBits::Sixteen, ..Default::default() }),
        &|p| im.write_exr(p, ExrPrecision::F16),
        &|p| im.write_hdr(p),
        &|p| im.write_pfm(p),
    ];
    for (i, write) in writers.iter().enumerate() {
        write(&path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let options = PictureOptions { response: Response::Linear, ..Default::default() };
        let back = decode_picture(&path, &bytes, &options).unwrap();
        assert_eq!((back.image.width(), back.image.height()), (2048, 1024), "writer {i}");
        // At one pixel per byte the compressed formats are refused, by `Limit`, before decoding.
        let strict = PictureOptions { max_pixels_per_byte: 1, ..options };
        match decode_picture(&path, &bytes, &strict) {
            Err(Error::Limit { needed, limit, .. }) => {
                let budget = (bytes.len() as u64).max(PictureOptions::MIN_PIXEL_BUDGET);
                assert_eq!((needed, limit), (2048 * 1024 * 16, budget * 16), "writer {i}")
            }
            Ok(_) => assert!(bytes.len() >= 2048 * 1024, "writer {i}: {} bytes", bytes.len()),
            Err(e) => panic!("writer {i}: {e}"),
        }
    }
    // Lying headers: a PNG IHDR and a Radiance header over a few bytes.
    let mut chunk = b"IHDR".to_vec();
    chunk.extend_from_slice(&60000u32.to_be_bytes());
    chunk.extend_from_slice(&60000u32.to_be_bytes());
    chunk.extend_from_slice(&[8, 2, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend_from_slice(&13u32.to_be_bytes());
    png.extend_from_slice(&chunk);
    png.extend_from_slice(&crc32fast::hash(&chunk).to_be_bytes());
    let idat = b"IDAT\x78\x9c\x03\x00";
    png.extend_from_slice(&4u32.to_be_bytes());
    png.extend_from_slice(idat);
    png.extend_from_slice(&crc32fast::hash(idat).to_be_bytes());
    let hdr = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 20000 +X 20000\n".to_vec();
    for bytes in [png, hdr] {
        let e = decode_picture(&path, &bytes, &PictureOptions::default()).unwrap_err();
        assert!(matches!(e, Error::Limit { .. }), "{e}");
        assert!(e.to_string().contains("max_pixels_per_byte"), "{e}");
    }
}
