//! Environment maps: HDR radiance as a function of direction, with bilinear lookup in the map's own layout.
//!
//! # Orientation
//! Every layout has a *native frame*; an [`Orientation`] rotates world directions into it (identity by default).
//! In the native frame, z is up and the centre of every layout looks along +x:
//! - [`EnvLayout::LatLong`] (equirectangular, 2:1): Blender/Cycles' convention, which the shipped `data/env`
//!   maps use. Column coordinate u = 0.5 − atan2(y, x)/(2π) (mod 1), row coordinate v = acos(z)/π with v = 0 at
//!   the top: row 0 is the zenith, the centre column (u = ½) looks along +x, u = ¼ along +y, u = ¾ along −y.
//! - [`EnvLayout::AngularProbe`] (Debevec's angular map, 1:1): the image centre is +x (towards the camera that
//!   photographed the mirror ball), image right is +y, image up is +z; with local (dx, dy, dz) = (y, z, x),
//!   r = acos(dz)/(2π·√(dx² + dy²)), u = ½ + dx·r, v_from_top = ½ − dy·r; the rim is −x. Probes photographed
//!   with other conventions need an explicit orientation.
//! - [`EnvLayout::HorizontalCross`] (4:3) and [`EnvLayout::VerticalCross`] (3:4): six square faces seen from the
//!   cube's centre. The middle row shows left (+y), front (+x), right (−y) and, in the horizontal cross, back
//!   (−x), all upright (+z up); top (+z) sits above front and bottom (−z) below it; in the vertical cross back
//!   sits below bottom, upside down (continuing the vertical strip).
//!
//! # Lookup
//! [`EnvMap::radiance`] interpolates bilinearly between pixel centres in the native layout. Lat-long lookups wrap
//! across the φ seam and, between the first (last) row's centres and the pole, blend towards the mean of that
//! row, so the value is continuous and single-valued at the poles. Cross lookups take neighbours across face
//! edges from the adjacent face (interpolated there), so they are continuous across edges; at the eight cube
//! corners, where three faces meet, the missing fourth neighbour is approximated. Probe lookups clamp at the image
//! edge; the probe's rim (−x in the native frame) is a singular circle with little angular resolution.

use std::f64::consts::PI;
use std::path::Path;

use crate::error::{Error, Result};
use crate::picture::{Image, PictureOptions, SampleReport, read_picture};

/// The pixel layout of an environment map.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum EnvLayout {
    /// Equirectangular (latitude-longitude), width = 2 · height.
    LatLong,
    /// Debevec's angular light-probe map, square.
    AngularProbe,
    /// Vertical cross cube map, 3 faces wide and 4 high.
    VerticalCross,
    /// Horizontal cross cube map, 4 faces wide and 3 high.
    HorizontalCross,
}

impl EnvLayout {
    /// The layout implied by the aspect ratio: 2:1 lat-long, 1:1 angular probe, 3:4 vertical cross, 4:3
    /// horizontal cross.
    pub fn detect(width: u32, height: u32) -> Option<EnvLayout> {
        let (w, h) = (width as u64, height as u64);
        if w == 2 * h {
            Some(EnvLayout::LatLong)
        } else if w == h {
            Some(EnvLayout::AngularProbe)
        } else if 4 * w == 3 * h && w % 3 == 0 {
            Some(EnvLayout::VerticalCross)
        } else if 3 * w == 4 * h && w % 4 == 0 {
            Some(EnvLayout::HorizontalCross)
        } else {
            None
        }
    }
}

/// A rotation from world directions to a map's native frame (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Orientation {
    /// Rows of the world → map rotation matrix.
    world_to_map: [[f64; 3]; 3],
}

impl Default for Orientation {
    fn default() -> Orientation {
        Orientation::IDENTITY
    }
}

impl Orientation {
    /// The native frame is the world frame (z up; lat-long maps in Blender's convention).
    pub const IDENTITY: Orientation =
        Orientation { world_to_map: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] };

    /// The map turned about the world z axis by `radians`: a feature at native longitude φ appears at world
    /// longitude φ + `radians`.
    pub fn rotation_z(radians: f64) -> Orientation {
        let (s, c) = radians.sin_cos();
        Orientation { world_to_map: [[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]] }
    }

    /// A world → map rotation given by its matrix rows; `None` unless it is a rotation (orthonormal, determinant
    /// +1, to 1e-6). Row i is the world vector that becomes native axis i.
    ///
    /// Maps in other conventions: a different φ = 0 is a turn about z ([`rotation_z`](Orientation::rotation_z));
    /// a map whose up axis differs needs the matching rotation here; a mirrored convention (u increasing with φ
    /// instead of decreasing) is not a rotation: flip the picture's columns before building the map.
    pub fn from_world_to_map(rows: [[f64; 3]; 3]) -> Option<Orientation> {
        let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        for i in 0..3 {
            for j in 0..3 {
                let want = if i == j { 1.0 } else { 0.0 };
                if (dot(rows[i], rows[j]) - want).abs() > 1e-6 {
                    return None;
                }
            }
        }
        let [a, b, c] = rows;
        let det = dot(
            a,
            [b[1] * c[2] - b[2] * c[1], b[2] * c[0] - b[0] * c[2], b[0] * c[1] - b[1] * c[0]],
        );
        ((det - 1.0).abs() <= 1e-6).then_some(Orientation { world_to_map: rows })
    }

    /// The matrix rows.
    pub fn world_to_map_matrix(&self) -> [[f64; 3]; 3] {
        self.world_to_map
    }

    /// A world direction in the native frame.
    pub fn to_map(&self, d: [f64; 3]) -> [f64; 3] {
        let m = &self.world_to_map;
        std::array::from_fn(|i| m[i][0] * d[0] + m[i][1] * d[1] + m[i][2] * d[2])
    }

    /// A native-frame direction in the world frame.
    pub fn to_world(&self, d: [f64; 3]) -> [f64; 3] {
        let m = &self.world_to_map;
        std::array::from_fn(|i| m[0][i] * d[0] + m[1][i] * d[1] + m[2][i] * d[2])
    }
}

/// How [`EnvMap::read`] interprets a file.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct EnvMapOptions {
    /// The layout; `None` detects it from the aspect ratio ([`EnvLayout::detect`]).
    pub layout: Option<EnvLayout>,
    /// World → native frame.
    pub orientation: Orientation,
    /// Decoding and bad-sample policies (negative samples: reject by default; the shipped DWAB maps need `Clamp`).
    pub picture: PictureOptions,
}

/// One cube face in a cross: its axes (forward, right, down) in the native frame and its cell in the cross.
#[derive(Clone, Copy)]
struct Face {
    fwd: [f64; 3],
    right: [f64; 3],
    down: [f64; 3],
    cell: (u32, u32),
}

const X: [f64; 3] = [1.0, 0.0, 0.0];
const Y: [f64; 3] = [0.0, 1.0, 0.0];
const Z: [f64; 3] = [0.0, 0.0, 1.0];
const NX: [f64; 3] = [-1.0, 0.0, 0.0];
const NY: [f64; 3] = [0.0, -1.0, 0.0];
const NZ: [f64; 3] = [0.0, 0.0, -1.0];

fn cross_faces(layout: EnvLayout) -> [Face; 6] {
    let back = if layout == EnvLayout::HorizontalCross {
        Face { fwd: NX, right: Y, down: NZ, cell: (3, 1) }
    } else {
        Face { fwd: NX, right: NY, down: Z, cell: (1, 3) }
    };
    [
        Face { fwd: X, right: NY, down: NZ, cell: (1, 1) },
        Face { fwd: NY, right: NX, down: NZ, cell: (2, 1) },
        Face { fwd: Y, right: X, down: NZ, cell: (0, 1) },
        Face { fwd: Z, right: NY, down: X, cell: (1, 0) },
        Face { fwd: NZ, right: NY, down: NX, cell: (1, 2) },
        back,
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn normalize(d: [f64; 3]) -> Option<[f64; 3]> {
    let n = dot(d, d).sqrt();
    (n.is_finite() && n > 0.0).then(|| d.map(|c| c / n))
}

/// `d` scaled by a power of two (exact) so that squaring its components can neither overflow nor underflow:
/// unchanged when its largest component lies in [2⁻⁵⁰⁰, 2⁵⁰⁰], else brought into [1, 2). `None` for the zero vector
/// and for non-finite components. Normalise the result, never `d` itself.
pub(crate) fn prescale(d: [f64; 3]) -> Option<[f64; 3]> {
    if !d.iter().all(|c| c.is_finite()) {
        return None;
    }
    let m = d.iter().fold(0f64, |a, c| a.max(c.abs()));
    if m == 0.0 {
        return None;
    }
    const LO: f64 = 3.054936363499605e-151; // 2⁻⁵⁰⁰
    const HI: f64 = 3.273390607896142e150; // 2⁵⁰⁰
    if (LO..=HI).contains(&m) {
        return Some(d);
    }
    // 2^(−e) for m = 2^e · f, f ∈ [1, 2); split in two factors so that neither over- nor underflows.
    let e = m.log2().floor() as i32;
    let half = |k: i32| 2f64.powi(k);
    let (a, b) = (-e / 2, -e - (-e / 2));
    Some(d.map(|c| c * half(a) * half(b)))
}

/// The unit vector along `d` for any finite non-zero `d`, whatever its length (see [`prescale`]).
pub(crate) fn unit(d: [f64; 3]) -> Option<[f64; 3]> {
    normalize(prescale(d)?)
}

/// An environment map: radiance (linear RGB, the file's units) as a function of world direction.
///
/// # Examples
/// ```
/// use iai_io::{EnvLayout, EnvMap, Orientation};
/// // A synthetic sky: bright towards +z, dark below the horizon.
/// let sky = EnvMap::from_fn(EnvLayout::LatLong, 64, 32, Orientation::IDENTITY, |d| {
///     let v = d[2].max(0.0) as f32;
///     [v, v, v]
/// })?;
/// let zenith = sky.radiance([0.0, 0.0, 1.0]);
/// assert!((zenith[0] - 1.0).abs() < 0.01);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, PartialEq)]
pub struct EnvMap {
    layout: EnvLayout,
    orientation: Orientation,
    width: u32,
    height: u32,
    face: u32,
    rgb: Vec<f32>,
    poles: [[f32; 3]; 2],
    report: SampleReport,
}

impl EnvMap {
    /// Reads an environment map from any picture [`read_picture`] reads.
    ///
    /// # Errors
    /// Those of [`read_picture`], and `Error::Unsupported` if the layout cannot be detected or does not fit the
    /// size.
    pub fn read(path: impl AsRef<Path>, options: &EnvMapOptions) -> Result<EnvMap> {
        let path = path.as_ref();
        let picture = read_picture(path, &options.picture)?;
        let (w, h) = (picture.image.width(), picture.image.height());
        let layout = options.layout.or_else(|| EnvLayout::detect(w, h)).ok_or_else(|| {
            Error::Unsupported {
                file: path.into(),
                what: format!(
                    "environment map layout of a {w}x{h} picture (expected 2:1, 1:1, 3:4 or 4:3)"
                ),
            }
        })?;
        let mut map = EnvMap::build(path, picture.image, layout, options.orientation)?;
        map.report = picture.report;
        Ok(map)
    }

    /// An environment map from a picture in `layout`. Grey pictures are replicated to RGB; alpha is dropped.
    ///
    /// # Errors
    /// `Error::Unsupported` if the size does not fit the layout; `Error::BadSample` (naming the pixel) for a
    /// NaN, ∞ or negative sample.
    pub fn from_image(image: Image, layout: EnvLayout, orientation: Orientation) -> Result<EnvMap> {
        let file = Path::new("<image>");
        let mut image = image;
        crate::picture::check_samples(file, &mut image, &PictureOptions::default())?;
        EnvMap::build(file, image, layout, orientation)
    }

    /// An environment map from RGB pixels (`width × height × 3`, row 0 at the top) in `layout`.
    ///
    /// # Errors
    /// `Error::Argument` if `rgb.len()` does not match; otherwise as [`from_image`](EnvMap::from_image).
    pub fn from_pixels(
        layout: EnvLayout,
        width: u32,
        height: u32,
        rgb: Vec<f32>,
        orientation: Orientation,
    ) -> Result<EnvMap> {
        EnvMap::from_image(Image::from_pixels(width, height, 3, rgb)?, layout, orientation)
    }

    /// An environment map whose pixel centres take `radiance(world direction)` (a unit vector); pixels outside
    /// the layout's disc or faces are 0.
    ///
    /// # Errors
    /// As [`from_image`](EnvMap::from_image).
    pub fn from_fn(
        layout: EnvLayout,
        width: u32,
        height: u32,
        orientation: Orientation,
        radiance: impl Fn([f64; 3]) -> [f32; 3],
    ) -> Result<EnvMap> {
        let file = Path::new("<function>");
        let face = check_size(file, layout, width, height)?;
        let geometry = EnvMap {
            layout,
            orientation,
            width,
            height,
            face,
            rgb: Vec::new(),
            poles: [[0.0; 3]; 2],
            report: SampleReport::default(),
        };
        let mut image = Image::from_fn(width, height, 3, |x, y, px| {
            if let Some(d) = geometry.pixel_direction(x, y) {
                px.copy_from_slice(&radiance(d));
            }
        });
        crate::picture::check_samples(file, &mut image, &PictureOptions::default())?;
        EnvMap::build(file, image, layout, orientation)
    }

    fn build(
        file: &Path,
        image: Image,
        layout: EnvLayout,
        orientation: Orientation,
    ) -> Result<EnvMap> {
        let (width, height) = (image.width(), image.height());
        let face = check_size(file, layout, width, height)?;
        let c = image.channels();
        let rgb: Vec<f32> = if c == 3 {
            image.into_pixels()
        } else {
            image
                .pixels()
                .chunks_exact(c)
                .flat_map(|p| if c == 1 { [p[0]; 3] } else { [p[0], p[1], p[2]] })
                .collect()
        };
        let mut map = EnvMap {
            layout,
            orientation,
            width,
            height,
            face,
            rgb,
            poles: [[0.0; 3]; 2],
            report: SampleReport::default(),
        };
        if layout == EnvLayout::LatLong {
            for (pole, y) in [(0, 0), (1, height - 1)] {
                let mut sum = [0f64; 3];
                for x in 0..width {
                    let p = map.texel(x, y);
                    for c in 0..3 {
                        sum[c] += p[c] as f64;
                    }
                }
                map.poles[pole] = sum.map(|s| (s / width as f64) as f32);
            }
        }
        Ok(map)
    }

    /// The layout.
    pub fn layout(&self) -> EnvLayout {
        self.layout
    }

    /// The orientation (world → native frame).
    pub fn orientation(&self) -> Orientation {
        self.orientation
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The RGB pixels, row-major from the top.
    pub fn pixels(&self) -> &[f32] {
        &self.rgb
    }

    /// Samples that were clamped to 0 while reading (with `SamplePolicy::Clamp`).
    pub fn clamped(&self) -> SampleReport {
        self.report
    }

    fn texel(&self, x: u32, y: u32) -> [f32; 3] {
        let i = (y as usize * self.width as usize + x as usize) * 3;
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// The world direction of pixel `(x, y)`'s centre; `None` for pixels outside the probe's disc or the cross's
    /// faces (or outside the image).
    pub fn pixel_direction(&self, x: u32, y: u32) -> Option<[f64; 3]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let u = (x as f64 + 0.5) / self.width as f64;
        let v = (y as f64 + 0.5) / self.height as f64;
        let d = match self.layout {
            EnvLayout::LatLong => {
                let phi = (0.5 - u) * 2.0 * PI;
                let theta = v * PI;
                [theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()]
            }
            EnvLayout::AngularProbe => {
                let (a, b) = (2.0 * u - 1.0, 1.0 - 2.0 * v);
                let rho = (a * a + b * b).sqrt();
                if rho > 1.0 {
                    return None;
                }
                let angle = PI * rho;
                let s = if rho > 0.0 { angle.sin() / rho } else { PI };
                // Local (dx, dy, dz) = (y, z, x).
                [angle.cos(), a * s, b * s]
            }
            EnvLayout::VerticalCross | EnvLayout::HorizontalCross => {
                let f = self.face;
                let (cx, cy) = (x / f, y / f);
                let face = cross_faces(self.layout).into_iter().find(|fc| fc.cell == (cx, cy))?;
                let s = ((x % f) as f64 + 0.5) / f as f64 * 2.0 - 1.0;
                let t = ((y % f) as f64 + 0.5) / f as f64 * 2.0 - 1.0;
                normalize(std::array::from_fn(|i| {
                    face.fwd[i] + s * face.right[i] + t * face.down[i]
                }))?
            }
        };
        Some(self.orientation.to_world(d))
    }

    /// The radiance arriving from world direction `dir` (any finite non-zero length, 5e-324 to 1.8e308: it is
    /// first scaled by an exact power of two), bilinearly interpolated. A zero or non-finite `dir` gives 0.
    pub fn radiance(&self, dir: [f64; 3]) -> [f32; 3] {
        let Some(d) = prescale(dir).and_then(|d| normalize(self.orientation.to_map(d))) else {
            return [0.0; 3];
        };
        match self.layout {
            EnvLayout::LatLong => self.lat_long(d),
            EnvLayout::AngularProbe => self.probe(d),
            EnvLayout::VerticalCross | EnvLayout::HorizontalCross => self.cross(d),
        }
    }

    fn lat_long(&self, d: [f64; 3]) -> [f32; 3] {
        let (w, h) = (self.width as f64, self.height as f64);
        let u = 0.5 - d[1].atan2(d[0]) / (2.0 * PI);
        let u = u - u.floor();
        let v = d[2].clamp(-1.0, 1.0).acos() / PI;
        let x = u * w - 0.5;
        let y = v * h - 0.5;
        let x0 = x.floor();
        let fx = x - x0;
        let wrap = |i: f64| (i.rem_euclid(w)) as u32;
        let (xa, xb) = (wrap(x0), wrap(x0 + 1.0));
        let row = |r: u32| lerp3(self.texel(xa, r), self.texel(xb, r), fx);
        if y < 0.0 {
            // Between the first row's centres and the zenith: blend towards the row mean.
            lerp3(row(0), self.poles[0], (-y / 0.5).min(1.0))
        } else if y > h - 1.0 {
            lerp3(row(self.height - 1), self.poles[1], ((y - (h - 1.0)) / 0.5).min(1.0))
        } else {
            let y0 = y.floor();
            let ya = y0 as u32;
            let yb = (ya + 1).min(self.height - 1);
            lerp3(row(ya), row(yb), y - y0)
        }
    }

    fn probe(&self, d: [f64; 3]) -> [f32; 3] {
        let (dx, dy, dz) = (d[1], d[2], d[0]);
        let s = (dx * dx + dy * dy).sqrt();
        let r =
            if s > 1e-12 { dz.clamp(-1.0, 1.0).acos() / (2.0 * PI * s) } else { 1.0 / (2.0 * PI) };
        let u = 0.5 + dx * r;
        let v = 0.5 - dy * r;
        self.bilinear_clamped(u * self.width as f64 - 0.5, v * self.height as f64 - 0.5)
    }

    fn bilinear_clamped(&self, x: f64, y: f64) -> [f32; 3] {
        let cx = |i: f64| i.clamp(0.0, self.width as f64 - 1.0) as u32;
        let cy = |i: f64| i.clamp(0.0, self.height as f64 - 1.0) as u32;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let top = lerp3(self.texel(cx(x0), cy(y0)), self.texel(cx(x0 + 1.0), cy(y0)), fx);
        let bottom =
            lerp3(self.texel(cx(x0), cy(y0 + 1.0)), self.texel(cx(x0 + 1.0), cy(y0 + 1.0)), fx);
        lerp3(top, bottom, fy)
    }

    /// The face of a native direction and its face coordinates (s, t) in [−1, 1].
    fn face_of(&self, d: [f64; 3]) -> (Face, f64, f64) {
        let faces = cross_faces(self.layout);
        let face = faces
            .into_iter()
            .max_by(|a, b| dot(d, a.fwd).total_cmp(&dot(d, b.fwd)))
            .unwrap_or(faces[0]);
        let f = dot(d, face.fwd);
        (face, dot(d, face.right) / f, dot(d, face.down) / f)
    }

    fn face_texel(&self, face: &Face, i: i64, j: i64) -> [f32; 3] {
        let n = self.face as i64;
        if (0..n).contains(&i) && (0..n).contains(&j) {
            return self
                .texel(face.cell.0 * self.face + i as u32, face.cell.1 * self.face + j as u32);
        }
        // Outside the face: the texel centre's direction, interpolated on the adjacent face (clamped to it).
        let s = (i as f64 + 0.5) / n as f64 * 2.0 - 1.0;
        let t = (j as f64 + 0.5) / n as f64 * 2.0 - 1.0;
        let d: [f64; 3] =
            std::array::from_fn(|k| face.fwd[k] + s * face.right[k] + t * face.down[k]);
        let (g, s, t) = self.face_of(d);
        let clamp = |c: f64| c.clamp(0.0, n as f64 - 1.0);
        let (x, y) =
            (clamp((s + 1.0) / 2.0 * n as f64 - 0.5), clamp((t + 1.0) / 2.0 * n as f64 - 0.5));
        let (x0, y0) = (x.floor(), y.floor());
        let at = |i: f64, j: f64| {
            let (i, j) = (clamp(i) as u32, clamp(j) as u32);
            self.texel(g.cell.0 * self.face + i, g.cell.1 * self.face + j)
        };
        let top = lerp3(at(x0, y0), at(x0 + 1.0, y0), x - x0);
        let bottom = lerp3(at(x0, y0 + 1.0), at(x0 + 1.0, y0 + 1.0), x - x0);
        lerp3(top, bottom, y - y0)
    }

    fn cross(&self, d: [f64; 3]) -> [f32; 3] {
        let (face, s, t) = self.face_of(d);
        let n = self.face as f64;
        let x = (s + 1.0) / 2.0 * n - 0.5;
        let y = (t + 1.0) / 2.0 * n - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (i, j) = (x0 as i64, y0 as i64);
        let top = lerp3(self.face_texel(&face, i, j), self.face_texel(&face, i + 1, j), fx);
        let bottom =
            lerp3(self.face_texel(&face, i, j + 1), self.face_texel(&face, i + 1, j + 1), fx);
        lerp3(top, bottom, fy)
    }
}

impl std::fmt::Debug for EnvMap {
    /// A summary; the pixels are not printed.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EnvMap")
            .field("layout", &self.layout)
            .field("width", &self.width)
            .field("height", &self.height)
            .field("orientation", &self.orientation)
            .field("clamped", &self.report)
            .finish_non_exhaustive()
    }
}

fn lerp3(a: [f32; 3], b: [f32; 3], t: f64) -> [f32; 3] {
    std::array::from_fn(|c| (a[c] as f64 + (b[c] as f64 - a[c] as f64) * t) as f32)
}

/// Checks that a picture's size fits `layout`; returns the cross face size (0 for other layouts).
fn check_size(file: &Path, layout: EnvLayout, width: u32, height: u32) -> Result<u32> {
    let (w, h) = (width as u64, height as u64);
    let ok = match layout {
        EnvLayout::LatLong => w == 2 * h && h >= 1,
        EnvLayout::AngularProbe => w == h && w >= 1,
        EnvLayout::VerticalCross => 4 * w == 3 * h && w % 3 == 0 && w >= 3,
        EnvLayout::HorizontalCross => 3 * w == 4 * h && w % 4 == 0 && w >= 4,
    };
    if !ok {
        return Err(Error::Unsupported {
            file: file.into(),
            what: format!("a {width}x{height} picture as {layout:?}"),
        });
    }
    Ok(match layout {
        EnvLayout::VerticalCross => width / 3,
        EnvLayout::HorizontalCross => width / 4,
        _ => 0,
    })
}

#[cfg(test)]
mod tests;
