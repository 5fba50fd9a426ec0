//! Pictures: an f32 [`Image`] type, reading EXR, Radiance HDR, PNG and PFM, writing EXR, PNG, PFM and HDR.

use std::io::Cursor;
use std::path::Path;

use crate::atomic::AtomicFile;
use crate::error::{Error, Part, Result};
use crate::limits::Limits;

/// A picture in linear f32: `width × height` pixels of 1, 3 or 4 channels (Y; RGB; RGBA), row 0 at the top,
/// channels interleaved (`pixels()[(y · width + x) · channels + c]`).
#[derive(Clone, PartialEq)]
pub struct Image {
    width: u32,
    height: u32,
    channels: usize,
    data: Vec<f32>,
}

impl Image {
    /// An image from its pixels.
    ///
    /// # Errors
    /// `Error::Argument` if `channels` is not 1, 3 or 4, the size is empty, or `data.len() != width · height ·
    /// channels`.
    pub fn from_pixels(width: u32, height: u32, channels: usize, data: Vec<f32>) -> Result<Image> {
        if !matches!(channels, 1 | 3 | 4) || width == 0 || height == 0 {
            return Err(Error::argument(
                "<image>",
                format!("{width}x{height} with {channels} channels"),
            ));
        }
        if data.len() != width as usize * height as usize * channels {
            return Err(Error::argument(
                "<image>",
                format!("{} values for {width}x{height}x{channels}", data.len()),
            ));
        }
        Ok(Image { width, height, channels, data })
    }

    /// An image whose pixel `(x, y)` is filled by `f(x, y, &mut pixel)`.
    ///
    /// # Panics
    /// If `channels` is not 1, 3 or 4, or the size is empty.
    pub fn from_fn(
        width: u32,
        height: u32,
        channels: usize,
        mut f: impl FnMut(u32, u32, &mut [f32]),
    ) -> Image {
        assert!(
            matches!(channels, 1 | 3 | 4) && width > 0 && height > 0,
            "1, 3 or 4 channels, non-empty"
        );
        let mut data = vec![0.0; width as usize * height as usize * channels];
        for (i, px) in data.chunks_exact_mut(channels).enumerate() {
            f((i % width as usize) as u32, (i / width as usize) as u32, px);
        }
        Image { width, height, channels, data }
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Channels per pixel: 1, 3 or 4.
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// All samples.
    pub fn pixels(&self) -> &[f32] {
        &self.data
    }

    /// All samples, mutable.
    pub fn pixels_mut(&mut self) -> &mut [f32] {
        &mut self.data
    }

    /// The samples, consuming the image.
    pub fn into_pixels(self) -> Vec<f32> {
        self.data
    }

    /// The channels of pixel `(x, y)`.
    ///
    /// # Panics
    /// If `(x, y)` is outside the image.
    pub fn pixel(&self, x: u32, y: u32) -> &[f32] {
        assert!(
            x < self.width && y < self.height,
            "pixel ({x}, {y}) outside {}x{}",
            self.width,
            self.height
        );
        let i = (y as usize * self.width as usize + x as usize) * self.channels;
        &self.data[i..i + self.channels]
    }

    /// Writes an OpenEXR file (ZIP-compressed, lossless for the chosen precision), atomically. Channels are named
    /// `Y`, or `R`, `G`, `B` (and `A`).
    ///
    /// At [`ExrPrecision::F16`] values round to nearest; a finite value beyond the f16 range (|v| > 65504) is an
    /// error rather than a stored ±∞ (scale the image, or write F32). Nothing is written then.
    ///
    /// # Errors
    /// `Error::BadSample { Sample { x, y, channel } }` naming the first value beyond the f16 range at F16
    /// precision; `Error::Exr`, `Error::Io`.
    pub fn write_exr(&self, path: impl AsRef<Path>, precision: ExrPrecision) -> Result<()> {
        use exr::prelude as ex;
        use exr::prelude::{AnyChannel, FlatSamples, f16};
        let path = path.as_ref();
        if precision == ExrPrecision::F16
            && let Some(i) = self.data.iter().position(|v| v.abs() > f16::MAX.to_f32())
        {
            let (px, channel) = (i / self.channels, i % self.channels);
            let w = self.width as usize;
            return Err(Error::BadSample {
                file: path.into(),
                part: Part::Sample {
                    x: (px % w) as u32,
                    y: (px / w) as u32,
                    channel: channel as u32,
                },
                value: self.data[i],
                reason: "beyond the f16 range (±65504)",
            });
        }
        let names: &[&str] = match self.channels {
            1 => &["Y"],
            3 => &["R", "G", "B"],
            _ => &["R", "G", "B", "A"],
        };
        let list: ex::SmallVec<[AnyChannel<FlatSamples>; 4]> = names
            .iter()
            .enumerate()
            .map(|(c, name)| {
                let plane = self.data.iter().skip(c).step_by(self.channels).copied();
                let samples = match precision {
                    ExrPrecision::F16 => FlatSamples::F16(plane.map(f16::from_f32).collect()),
                    ExrPrecision::F32 => FlatSamples::F32(plane.collect()),
                };
                AnyChannel::new(*name, samples)
            })
            .collect();
        let layer = ex::Layer::new(
            (self.width as usize, self.height as usize),
            ex::LayerAttributes::default(),
            ex::Encoding {
                compression: ex::Compression::ZIP16,
                blocks: ex::Blocks::ScanLines,
                line_order: ex::LineOrder::Increasing,
            },
            ex::AnyChannels::sort(list),
        );
        let mut file = AtomicFile::create(path)?;
        use exr::prelude::WritableImage;
        ex::Image::from_layer(layer)
            .write()
            .to_buffered(file.writer()?)
            .map_err(|source| Error::Exr { file: path.into(), source })?;
        file.commit()
    }

    /// Writes a PNG, atomically: each colour sample v becomes `transfer(clamp(v · 2^exposure_ev, 0, 1))`
    /// quantized to 8 or 16 bits (round to nearest); alpha is stored linearly without exposure. The file holds
    /// the bytes [`encode_png`](Image::encode_png) returns.
    ///
    /// # Errors
    /// `Error::Image`, `Error::Io`.
    pub fn write_png(&self, path: impl AsRef<Path>, options: &PngOptions) -> Result<()> {
        use std::io::Write;
        let path = path.as_ref();
        let bytes = self.png_bytes(options, path)?;
        let mut file = AtomicFile::create(path)?;
        file.writer()?.write_all(&bytes).map_err(|e| Error::io(path, e))?;
        file.commit()
    }

    /// The PNG file [`write_png`](Image::write_png) writes, in memory (for a picture sent rather than stored).
    ///
    /// # Errors
    /// `Error::Image` (naming the file `(in memory)`).
    pub fn encode_png(&self, options: &PngOptions) -> Result<Vec<u8>> {
        self.png_bytes(options, Path::new("(in memory)"))
    }

    /// The PNG encoding of both, errors naming `file`.
    fn png_bytes(&self, options: &PngOptions, file: &Path) -> Result<Vec<u8>> {
        use image::ImageEncoder;
        let gain = (options.exposure_ev as f64).exp2() as f32;
        let c = self.channels;
        let encode = |i: usize, v: f32| -> f32 {
            if c == 4 && i % 4 == 3 {
                return v.clamp(0.0, 1.0);
            }
            let v = (v * gain).clamp(0.0, 1.0);
            match options.transfer {
                Response::Linear => v,
                Response::Srgb => srgb_encode(v),
            }
        };
        let (bytes, color) = match options.bits {
            PngBits::Eight => (
                self.data
                    .iter()
                    .enumerate()
                    .map(|(i, &v)| (encode(i, v) * 255.0).round() as u8)
                    .collect::<Vec<u8>>(),
                [
                    image::ExtendedColorType::L8,
                    image::ExtendedColorType::Rgb8,
                    image::ExtendedColorType::Rgba8,
                ],
            ),
            PngBits::Sixteen => (
                self.data
                    .iter()
                    .enumerate()
                    .flat_map(|(i, &v)| ((encode(i, v) * 65535.0).round() as u16).to_ne_bytes())
                    .collect(),
                [
                    image::ExtendedColorType::L16,
                    image::ExtendedColorType::Rgb16,
                    image::ExtendedColorType::Rgba16,
                ],
            ),
        };
        let color = color[match c {
            1 => 0,
            3 => 1,
            _ => 2,
        }];
        let mut png = Vec::new();
        image::codecs::png::PngEncoder::new(&mut png)
            .write_image(&bytes, self.width, self.height, color)
            .map_err(|source| Error::Image { file: file.into(), source })?;
        Ok(png)
    }

    /// Writes a little-endian PFM (`Pf` for 1 channel, `PF` for 3; 4 channels are written as RGB), atomically.
    ///
    /// # Errors
    /// `Error::Io`.
    pub fn write_pfm(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let out_c = if self.channels == 1 { 1 } else { 3 };
        let mut bytes = format!(
            "{}\n{} {}\n-1.0\n",
            if out_c == 1 { "Pf" } else { "PF" },
            self.width,
            self.height
        )
        .into_bytes();
        for y in (0..self.height).rev() {
            for x in 0..self.width {
                for &v in &self.pixel(x, y)[..out_c] {
                    bytes.extend_from_slice(&v.to_le_bytes());
                }
            }
        }
        let mut file = AtomicFile::create(path)?;
        file.write_all(&bytes)?;
        file.commit()
    }

    /// Writes a Radiance `.hdr` (RGBE; one channel is replicated, alpha dropped), atomically.
    ///
    /// # Errors
    /// `Error::Image`, `Error::Io`.
    pub fn write_hdr(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let rgb: Vec<image::Rgb<f32>> = self
            .data
            .chunks_exact(self.channels)
            .map(|p| {
                if self.channels == 1 {
                    image::Rgb([p[0]; 3])
                } else {
                    image::Rgb([p[0], p[1], p[2]])
                }
            })
            .collect();
        let mut file = AtomicFile::create(path)?;
        image::codecs::hdr::HdrEncoder::new(file.writer()?)
            .encode(&rgb, self.width as usize, self.height as usize)
            .map_err(|source| Error::Image { file: path.into(), source })?;
        file.commit()
    }
}

impl std::fmt::Debug for Image {
    /// A summary; the pixels are not printed.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Image")
            .field("width", &self.width)
            .field("height", &self.height)
            .field("channels", &self.channels)
            .finish_non_exhaustive()
    }
}

/// The sample precision of a written EXR.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExrPrecision {
    /// 16-bit half floats.
    F16,
    /// 32-bit floats.
    F32,
}

/// Bits per sample of a written PNG.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PngBits {
    /// 8 bits.
    Eight,
    /// 16 bits.
    Sixteen,
}

/// The transfer function between stored integer samples and linear values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Response {
    /// Stored values are linear.
    Linear,
    /// Stored values use the sRGB transfer function (IEC 61966-2-1).
    Srgb,
}

/// How a written PNG maps linear values to samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PngOptions {
    /// 8 or 16 bits.
    pub bits: PngBits,
    /// Exposure in stops: values are multiplied by 2^exposure_ev before clamping to [0, 1].
    pub exposure_ev: f32,
    /// The transfer function applied after exposure.
    pub transfer: Response,
}

impl Default for PngOptions {
    /// 8-bit sRGB at exposure 0.
    fn default() -> PngOptions {
        PngOptions { bits: PngBits::Eight, exposure_ev: 0.0, transfer: Response::Srgb }
    }
}

/// What to do with a bad sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SamplePolicy {
    /// Fail with `Error::BadSample` naming the pixel.
    Reject,
    /// Replace it by 0 and count it in the `SampleReport`.
    Clamp,
}

/// How pictures are decoded and checked.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PictureOptions {
    /// The transfer function of PNG samples (EXR, HDR and PFM are linear). Default: sRGB.
    pub response: Response,
    /// NaN and ±∞ samples. Default: reject.
    pub non_finite: SamplePolicy,
    /// Negative samples. Default: reject. (DWAB-compressed maps often hold a few small negatives from DCT
    /// ringing; use `Clamp` for them.)
    pub negative: SamplePolicy,
    /// Allocation caps for decoding.
    pub limits: Limits,
    /// The most pixels a picture may declare per byte of its file, checked from the header before anything is
    /// decoded (a floor of [`PictureOptions::MIN_PIXEL_BUDGET`] pixels applies to tiny files). Decoding allocates
    /// at most about 32 bytes per pixel, so this bounds memory by the file's size: a lying header over a few
    /// bytes cannot make the decoder allocate gigabytes. Default 4096 (a 2048×1024 constant-colour picture from
    /// this crate's writers holds 15–140 pixels per byte, zlib's best case about 1000, the shipped DWAB maps 1–6);
    /// raise it (up to `u64::MAX`, no bound) for extremely compressible files.
    pub max_pixels_per_byte: u64,
}

impl Default for PictureOptions {
    fn default() -> PictureOptions {
        PictureOptions {
            response: Response::Srgb,
            non_finite: SamplePolicy::Reject,
            negative: SamplePolicy::Reject,
            limits: Limits::default(),
            max_pixels_per_byte: PictureOptions::DEFAULT_PIXELS_PER_BYTE,
        }
    }
}

impl PictureOptions {
    /// The default of [`PictureOptions::max_pixels_per_byte`].
    pub const DEFAULT_PIXELS_PER_BYTE: u64 = 4096;

    /// Pictures of up to this many pixels (256 × 256) pass the pixels-per-byte check whatever their file size.
    pub const MIN_PIXEL_BUDGET: u64 = 1 << 16;

    /// The most pixels a file of `file_bytes` bytes may declare under these options.
    pub fn pixel_budget(&self, file_bytes: u64) -> u64 {
        file_bytes.saturating_mul(self.max_pixels_per_byte).max(Self::MIN_PIXEL_BUDGET)
    }

    /// `Error::Limit` if `w × h` pixels exceed the budget of a `file_bytes`-byte file; the error counts bytes of
    /// decoded RGBA f32 (16 per pixel).
    fn check_pixels(
        &self,
        file: &Path,
        format: &str,
        w: u64,
        h: u64,
        file_bytes: u64,
    ) -> Result<()> {
        let pixels = w.saturating_mul(h);
        let budget = self.pixel_budget(file_bytes);
        if pixels > budget {
            return Err(Error::Limit {
                file: file.into(),
                what: format!(
                    "decoding a {w}x{h} {format} from a {file_bytes}-byte file (at most {} pixels per byte of \
                     file, PictureOptions::max_pixels_per_byte)",
                    self.max_pixels_per_byte
                ),
                needed: pixels.saturating_mul(16),
                limit: budget.saturating_mul(16),
            });
        }
        Ok(())
    }

    /// Clamp-and-count for both non-finite and negative samples.
    pub fn clamping() -> PictureOptions {
        PictureOptions {
            non_finite: SamplePolicy::Clamp,
            negative: SamplePolicy::Clamp,
            ..PictureOptions::default()
        }
    }
}

/// How many samples were replaced by 0 under `SamplePolicy::Clamp`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SampleReport {
    /// NaN or ±∞ samples replaced.
    pub non_finite: u64,
    /// Negative samples replaced.
    pub negative: u64,
}

/// A decoded picture and what was clamped in it.
#[derive(Clone, Debug, PartialEq)]
pub struct Picture {
    /// The pixels.
    pub image: Image,
    /// Samples replaced by 0.
    pub report: SampleReport,
}

/// The picture formats this crate reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Exr,
    Hdr,
    Png,
    Pfm,
}

fn sniff(bytes: &[u8]) -> Option<Format> {
    if bytes.starts_with(&[0x76, 0x2f, 0x31, 0x01]) {
        Some(Format::Exr)
    } else if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        Some(Format::Png)
    } else if bytes.starts_with(b"#?") {
        Some(Format::Hdr)
    } else if bytes.starts_with(b"PF") || bytes.starts_with(b"Pf") {
        Some(Format::Pfm)
    } else {
        None
    }
}

/// Reads a picture, recognising the format by its content: OpenEXR (first layer; channels R, G, B [, A] or Y;
/// any compression the `exr` crate reads, including DWAA/DWAB), Radiance HDR, PNG (8 or 16 bits, grey, RGB or RGB
/// with alpha; grey+alpha drops alpha; samples decoded with `options.response`), PFM.
///
/// # Errors
/// `Error::Io`; `Error::Unsupported` for other formats or channel sets; `Error::Limit`; `Error::Exr`,
/// `Error::Image`, `Error::Invalid` for damaged files; `Error::BadSample` (naming the pixel) for NaN, ∞ or
/// negative samples under `SamplePolicy::Reject`.
///
/// # Examples
/// ```
/// use iai_io::{Image, PictureOptions, read_picture};
/// # let dir = tempfile::tempdir()?;
/// let path = dir.path().join("x.pfm");
/// Image::from_pixels(2, 1, 3, vec![0.5, 1.0, 2.0, 0.0, 0.0, 8.0])?.write_pfm(&path)?;
/// let picture = read_picture(&path, &PictureOptions::default())?;
/// assert_eq!(picture.image.pixel(1, 0), &[0.0, 0.0, 8.0]);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn read_picture(path: impl AsRef<Path>, options: &PictureOptions) -> Result<Picture> {
    let path = path.as_ref();
    let len = std::fs::metadata(path).map_err(|e| Error::io(path, e))?.len();
    if len > options.limits.max_alloc {
        return Err(Error::Limit {
            file: path.into(),
            what: "reading the picture".into(),
            needed: len,
            limit: options.limits.max_alloc,
        });
    }
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    decode_picture(path, &bytes, options)
}

/// Decodes a picture held in memory; `file` names it in errors. See [`read_picture`].
///
/// # Errors
/// As [`read_picture`].
pub fn decode_picture(file: &Path, bytes: &[u8], options: &PictureOptions) -> Result<Picture> {
    let mut image = match sniff(bytes) {
        Some(Format::Exr) => decode_exr(file, bytes, options)?,
        Some(Format::Hdr) => decode_image_crate(file, bytes, image::ImageFormat::Hdr, options)?,
        Some(Format::Png) => decode_image_crate(file, bytes, image::ImageFormat::Png, options)?,
        Some(Format::Pfm) => decode_pfm(file, bytes)?,
        None => {
            return Err(Error::Unsupported {
                file: file.into(),
                what: "picture format (expected OpenEXR, Radiance HDR, PNG or PFM)".into(),
            });
        }
    };
    let report = check_samples(file, &mut image, options)?;
    Ok(Picture { image, report })
}

/// Applies the sample policies.
pub(crate) fn check_samples(
    file: &Path,
    image: &mut Image,
    options: &PictureOptions,
) -> Result<SampleReport> {
    let mut report = SampleReport::default();
    let (w, c) = (image.width as usize, image.channels);
    for (i, v) in image.data.iter_mut().enumerate() {
        let (reason, policy, count) = if !v.is_finite() {
            ("not finite", options.non_finite, &mut report.non_finite)
        } else if *v < 0.0 {
            ("negative radiance", options.negative, &mut report.negative)
        } else {
            continue;
        };
        match policy {
            SamplePolicy::Clamp => {
                *v = 0.0;
                *count += 1;
            }
            SamplePolicy::Reject => {
                let px = i / c;
                return Err(Error::BadSample {
                    file: file.into(),
                    part: Part::Sample {
                        x: (px % w) as u32,
                        y: (px / w) as u32,
                        channel: (i % c) as u32,
                    },
                    value: *v,
                    reason,
                });
            }
        }
    }
    Ok(report)
}

fn decode_exr(file: &Path, bytes: &[u8], options: &PictureOptions) -> Result<Image> {
    let limits = &options.limits;
    use exr::prelude::traits::*;
    let exr_err = |source| Error::Exr { file: file.into(), source };
    let meta =
        exr::prelude::MetaData::read_from_buffered(Cursor::new(bytes), false).map_err(exr_err)?;
    let Some(header) = meta.headers.first() else {
        return Err(Error::invalid(file, Part::File, "at least one EXR header", "none"));
    };
    let (w, h) = (header.layer_size.0 as u64, header.layer_size.1 as u64);
    options.check_pixels(file, "EXR", w, h, bytes.len() as u64)?;
    let needed =
        w.saturating_mul(h).saturating_mul(header.channels.list.len() as u64).saturating_mul(8);
    if needed > limits.max_alloc {
        return Err(Error::Limit {
            file: file.into(),
            what: format!("decoding a {w}x{h} EXR"),
            needed,
            limit: limits.max_alloc,
        });
    }
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(exr_err)?;
    let layer = image.layer_data;
    let (w, h) = (layer.size.0, layer.size.1);
    let list = &layer.channel_data.list;
    let find = |want: &str| {
        list.iter().position(|ch| {
            let name = ch.name.to_string();
            name.rsplit('.').next().is_some_and(|n| n.eq_ignore_ascii_case(want))
        })
    };
    let picked: Vec<usize> = match (find("R"), find("G"), find("B"), find("A"), find("Y")) {
        (Some(r), Some(g), Some(b), a, _) => {
            [Some(r), Some(g), Some(b), a].into_iter().flatten().collect()
        }
        (_, _, _, _, Some(y)) => vec![y],
        _ if list.len() == 1 => vec![0],
        _ => {
            let names: Vec<String> = list.iter().map(|c| c.name.to_string()).collect();
            return Err(Error::Unsupported {
                file: file.into(),
                what: format!("EXR channels {names:?} (expected R, G, B [, A] or Y)"),
            });
        }
    };
    let c = picked.len();
    if w == 0 || h == 0 {
        return Err(Error::invalid(file, Part::File, "a non-empty EXR", format!("{w}x{h}")));
    }
    let mut data = vec![0f32; w * h * c];
    for (ci, &li) in picked.iter().enumerate() {
        let samples = &list[li].sample_data;
        if samples.len() != w * h {
            return Err(Error::Unsupported {
                file: file.into(),
                what: "subsampled EXR channels".into(),
            });
        }
        for (i, v) in samples.values_as_f32().enumerate() {
            data[i * c + ci] = v;
        }
    }
    Image::from_pixels(w as u32, h as u32, c, data).map_err(|_| {
        Error::invalid(
            file,
            Part::File,
            "an EXR of at most 2^32 - 1 pixels per side",
            format!("{w}x{h}"),
        )
    })
}

fn decode_image_crate(
    file: &Path,
    bytes: &[u8],
    format: image::ImageFormat,
    options: &PictureOptions,
) -> Result<Image> {
    use image::DynamicImage as D;
    let err = |source| Error::Image { file: file.into(), source };
    // The header alone first: refuse a size the file cannot plausibly hold before the decoder allocates for it.
    let (w, h) = image::ImageReader::with_format(Cursor::new(bytes), format)
        .into_dimensions()
        .map_err(err)?;
    let name = if format == image::ImageFormat::Png { "PNG" } else { "Radiance HDR" };
    options.check_pixels(file, name, w.into(), h.into(), bytes.len() as u64)?;
    let mut reader = image::ImageReader::with_format(Cursor::new(bytes), format);
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(options.limits.max_alloc);
    reader.limits(limits);
    let decoded = reader.decode().map_err(err)?;
    let (w, h) = (decoded.width(), decoded.height());
    let lut8: Vec<f32> =
        (0..256).map(|i| decode_response(i as f32 / 255.0, options.response)).collect();
    let lut16 = || -> Vec<f32> {
        (0..65536).map(|i| decode_response(i as f32 / 65535.0, options.response)).collect()
    };
    // Alpha is linear coverage, not radiance: it skips the response.
    let conv8 = |v: &[u8], c: usize, alpha: bool| -> Vec<f32> {
        v.iter()
            .enumerate()
            .map(
                |(i, &s)| if alpha && i % c == c - 1 { s as f32 / 255.0 } else { lut8[s as usize] },
            )
            .collect()
    };
    let conv16 = |v: &[u16], c: usize, alpha: bool| -> Vec<f32> {
        let lut = lut16();
        v.iter()
            .enumerate()
            .map(
                |(i, &s)| {
                    if alpha && i % c == c - 1 { s as f32 / 65535.0 } else { lut[s as usize] }
                },
            )
            .collect()
    };
    let drop_alpha = |v: Vec<f32>| v.chunks_exact(2).map(|p| p[0]).collect::<Vec<f32>>();
    let (c, data) = match decoded {
        D::ImageLuma8(b) => (1, conv8(b.as_raw(), 1, false)),
        D::ImageLumaA8(b) => (1, drop_alpha(conv8(b.as_raw(), 2, true))),
        D::ImageRgb8(b) => (3, conv8(b.as_raw(), 3, false)),
        D::ImageRgba8(b) => (4, conv8(b.as_raw(), 4, true)),
        D::ImageLuma16(b) => (1, conv16(b.as_raw(), 1, false)),
        D::ImageLumaA16(b) => (1, drop_alpha(conv16(b.as_raw(), 2, true))),
        D::ImageRgb16(b) => (3, conv16(b.as_raw(), 3, false)),
        D::ImageRgba16(b) => (4, conv16(b.as_raw(), 4, true)),
        D::ImageRgb32F(b) => (3, b.into_raw()),
        D::ImageRgba32F(b) => (4, b.into_raw()),
        other => (3, other.to_rgb32f().into_raw()),
    };
    Image::from_pixels(w, h, c, data)
        .map_err(|_| Error::invalid(file, Part::File, "a non-empty picture", format!("{w}x{h}")))
}

fn decode_pfm(file: &Path, bytes: &[u8]) -> Result<Image> {
    let bad = |expected: &str, found: String| Error::invalid(file, Part::File, expected, found);
    let c = match &bytes[..2] {
        b"PF" => 3,
        _ => 1,
    };
    // Three whitespace-separated tokens follow the magic, then exactly one whitespace byte.
    let mut pos = 2;
    let mut tokens = Vec::new();
    while tokens.len() < 3 {
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() && pos - start < 64 {
            pos += 1;
        }
        if start == pos || pos >= bytes.len() {
            return Err(bad(
                "a PFM header `PF|Pf width height scale`",
                "a truncated header".into(),
            ));
        }
        tokens.push(String::from_utf8_lossy(&bytes[start..pos]).into_owned());
    }
    pos += 1;
    let w: u32 = tokens[0].parse().map_err(|_| bad("a PFM width", tokens[0].clone()))?;
    let h: u32 = tokens[1].parse().map_err(|_| bad("a PFM height", tokens[1].clone()))?;
    let scale: f32 = tokens[2].parse().map_err(|_| bad("a PFM scale", tokens[2].clone()))?;
    if w == 0 || h == 0 || scale == 0.0 || !scale.is_finite() {
        return Err(bad(
            "a non-empty size and a non-zero scale",
            format!("{w}x{h}, scale {scale}"),
        ));
    }
    let needed =
        (w as u64).saturating_mul(h as u64).saturating_mul(c as u64 * 4).saturating_add(pos as u64);
    if (bytes.len() as u64) < needed {
        return Err(Error::Truncated {
            file: file.into(),
            part: Part::File,
            needed,
            available: bytes.len() as u64,
        });
    }
    let little = scale < 0.0;
    let raw = &bytes[pos..needed as usize];
    let row = w as usize * c;
    let mut data = vec![0f32; row * h as usize];
    for (y, src) in raw.chunks_exact(row * 4).enumerate() {
        let dst = &mut data[(h as usize - 1 - y) * row..][..row];
        for (d, s) in dst.iter_mut().zip(src.chunks_exact(4)) {
            let b = [s[0], s[1], s[2], s[3]];
            *d = if little { f32::from_le_bytes(b) } else { f32::from_be_bytes(b) };
        }
    }
    Image::from_pixels(w, h, c, data)
}

/// Linear value of a stored sample in [0, 1].
fn decode_response(v: f32, response: Response) -> f32 {
    match response {
        Response::Linear => v,
        Response::Srgb => {
            if v <= 0.04045 {
                v / 12.92
            } else {
                ((v + 0.055) / 1.055).powf(2.4)
            }
        }
    }
}

/// The sRGB transfer function of a linear value in [0, 1].
fn srgb_encode(v: f32) -> f32 {
    if v <= 0.003_130_8 { v * 12.92 } else { 1.055 * v.powf(1.0 / 2.4) - 0.055 }
}

#[cfg(test)]
mod tests;
