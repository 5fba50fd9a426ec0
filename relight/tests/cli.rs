//! End-to-end tests of the `relight` command on a tiny synthetic scene (16×16 RGB, isocube and cube map
//! N = 4): every subcommand, snapshots of `--help` and `info`, and bad input (missing, corrupt and wrong files,
//! bad options), which must exit non-zero with a message naming the file and write nothing.

use std::path::Path;
use std::process::{Command, Output};

use expect_test::{ExpectFile, expect, expect_file};
use iai_io::{
    Basis, Channels, Codec, DirectionSource, EnvLayout, EnvMap, EnvMapOptions, IaiHeader,
    IaiReader, IaiWriter, Image, LmapReader, LmapWriteOptions, Mask, Orientation, PcaGrid,
    PictureOptions, QuantScale, Quantization, SamplePolicy, SampleType,
};
use relight::{BuildOptions, NoProgress, Priority, Relighter, Sampling, build_lightmaps};

/// The `relight` binary, which cargo builds for this package's integration tests.
fn relight_exe() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_relight"))
}

/// Runs `relight ARGS` in `dir`.
fn relight(dir: &Path, args: &[&str]) -> Output {
    Command::new(relight_exe()).args(args).current_dir(dir).output().expect("running relight")
}

#[track_caller]
fn succeeds(dir: &Path, args: &[&str]) -> String {
    let out = relight(dir, args);
    assert!(
        out.status.success(),
        "relight {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Runs a command that must fail: exit status non-zero, stderr holding every one of `needles`.
#[track_caller]
fn fails(dir: &Path, args: &[&str], needles: &[&str]) -> String {
    let out = relight(dir, args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "relight {args:?} should fail; stderr: {stderr}");
    for n in needles {
        assert!(stderr.contains(n), "relight {args:?}: {n:?} not in stderr: {stderr}");
    }
    stderr
}

const W: u32 = 16;
const H: u32 = 16;

/// The camera of the scene: looking down at the unit square from the front.
const CAMERA: &str =
    r#"{"model":"pinhole","eye":[0.5,-1.2,1.4],"target":[0.5,0.5,0],"up":[0,0,1],"vfov_deg":45}"#;

/// The transport of the scene's covered pixels towards `d`: a diffuse checkered ground with a bump and a
/// floating occluder, plus a glossy lobe; covered pixels × RGB.
fn transport(mask: &Mask, d: [f64; 3]) -> Vec<f32> {
    let mut out = Vec::new();
    for (x, y) in mask.covered_pixels() {
        let (u, v) = ((x as f64 + 0.5) / W as f64, (y as f64 + 0.5) / H as f64);
        let r2 = (u - 0.5).powi(2) + (v - 0.5).powi(2);
        let (p, n) = if r2 < 0.09 {
            let p = [u, v, (0.09 - r2).sqrt()];
            let n = [(p[0] - 0.5) / 0.3, (p[1] - 0.5) / 0.3, p[2] / 0.3];
            (p, n)
        } else {
            ([u, v, 0.0], [0.0, 0.0, 1.0])
        };
        let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let c = [0.8, 0.2, 0.5];
        let oc = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
        let b = dot(oc, d);
        let disc = b * b - (dot(oc, oc) - 0.15 * 0.15);
        let lit = dot(n, d) > 0.0 && !(disc > 0.0 && -b - disc.sqrt() > 0.0);
        let albedo = if (x / 4 + y / 4) % 2 == 0 { [0.8, 0.3, 0.2] } else { [0.2, 0.5, 0.9] };
        for a in albedo {
            out.push(if lit { (a * dot(n, d) / std::f64::consts::PI) as f32 } else { 0.0 });
        }
    }
    out
}

fn mask() -> Mask {
    // The top two rows see the sky: background pixels.
    Mask::from_fn(W, H, |_, y| y >= 2)
}

fn grid_dirs(source: &DirectionSource) -> Vec<[f64; 3]> {
    match *source {
        DirectionSource::Isocube { n } => {
            let g = isocube::Isocube::new(n).unwrap();
            g.texel_iter().map(|t| g.texel_center(t).to_array()).collect()
        }
        DirectionSource::Cubemap { n } => {
            let g = cubemap::Cubemap::new(n).unwrap();
            g.texel_iter().map(|t| g.texel_center(t).to_array()).collect()
        }
        DirectionSource::Explicit(ref d) => {
            d.iter().map(|v| [v[0] as f64, v[1] as f64, v[2] as f64]).collect()
        }
    }
}

/// Writes the scene's `.iai` on `source` to `path`.
fn write_iai(path: &Path, source: DirectionSource) {
    write_iai_with(path, source, Some(CAMERA));
}

/// Writes the scene's `.iai` with `camera` metadata, or none.
fn write_iai_with(path: &Path, source: DirectionSource, camera: Option<&str>) {
    let dirs = grid_dirs(&source);
    let mut header = IaiHeader::new(W, H, Channels::Rgb, SampleType::F32, source);
    header.mask = Some(mask());
    if let Some(c) = camera {
        header.metadata.insert("camera".into(), c.into());
    }
    header.metadata.insert("scene".into(), "cli test".into());
    let mut w = IaiWriter::create(path, &header).unwrap();
    for d in dirs {
        w.write_image(&transport(&mask(), d)).unwrap();
    }
    w.finish().unwrap();
}

/// A sky with a sun 10⁴ times brighter, as a lat-long EXR.
fn write_env(path: &Path) {
    let env = EnvMap::from_fn(EnvLayout::LatLong, 128, 64, Orientation::IDENTITY, |d| {
        let sun = [0.5, -0.4, 0.77];
        let cos = (d[0] * sun[0] + d[1] * sun[1] + d[2] * sun[2]) / 1.0f64.max(1e-9);
        let s = if cos > 0.99 { 1e4 } else { 0.0 };
        let sky = 0.2 + 0.8 * d[2].max(0.0);
        [(sky + s) as f32, (sky + 0.9 * s) as f32, (1.2 * sky + 0.8 * s) as f32]
    })
    .unwrap();
    let image = Image::from_pixels(128, 64, 3, env.pixels().to_vec()).unwrap();
    image.write_exr(path, iai_io::picture::ExrPrecision::F32).unwrap();
}

/// A folder with `scene.iai` (isocube N = 4), `cube.iai` (cube map N = 4) and `sky.exr`.
fn workspace() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    write_iai(&dir.path().join("scene.iai"), DirectionSource::Isocube { n: 4 });
    write_iai(&dir.path().join("cube.iai"), DirectionSource::Cubemap { n: 4 });
    write_env(&dir.path().join("sky.exr"));
    dir
}

/// Reads a rendered picture. Frames of few terms can hold small negative values (the ringing of a truncated
/// wavelet sum), which are replaced by 0 here.
fn read_rgb(path: &Path) -> Image {
    let options = iai_io::PictureOptions {
        negative: iai_io::SamplePolicy::Clamp,
        ..iai_io::PictureOptions::default()
    };
    iai_io::read_picture(path, &options).unwrap().image
}

fn relative_l2(a: &[f32], b: &[f32]) -> f64 {
    let num: f64 = a.iter().zip(b).map(|(x, y)| (*x as f64 - *y as f64).powi(2)).sum();
    let den: f64 = b.iter().map(|y| (*y as f64).powi(2)).sum();
    (num / den).sqrt()
}

#[test]
fn build_render_and_brute_agree_with_all_terms_on_both_grids() {
    let dir = workspace();
    let d = dir.path();
    for (iai, basis) in [("scene.iai", "isohaar"), ("cube.iai", "cubehaar")] {
        let lmap = format!("{basis}.lmap");
        succeeds(d, &["build", iai, "-o", &lmap, "--basis", basis, "--precision", "f32", "-q"]);
        succeeds(
            d,
            &[
                "render", &lmap, "--env", "sky.exr", "--coeffs", "96", "--rotate", "30", "-o",
                "all.exr",
            ],
        );
        succeeds(d, &["brute", iai, "--env", "sky.exr", "--rotate", "30", "-o", "brute.exr", "-q"]);
        let (all, brute) = (read_rgb(&d.join("all.exr")), read_rgb(&d.join("brute.exr")));
        let err = relative_l2(all.pixels(), brute.pixels());
        assert!(err < 1e-5, "{basis}: {err:e}");
        // The background rows show the turned sky, identically in both.
        assert_eq!(all.pixel(3, 0), brute.pixel(3, 0));
        assert!(all.pixel(3, 0)[2] > 0.0);
        // Fewer terms: a coarser, still finite and close frame.
        succeeds(
            d,
            &[
                "render", &lmap, "--env", "sky.exr", "--coeffs", "20", "--rotate", "30", "-o",
                "few.exr",
            ],
        );
        let few = read_rgb(&d.join("few.exr"));
        let err = relative_l2(few.pixels(), brute.pixels());
        assert!(err > 1e-6 && err < 0.5, "{basis}, 20 terms: {err:e}");
    }
}

/// `--precision frame` builds the library's colour-frame file (two passes), `info` names the encoding, and all
/// terms render as brute force to f16's accuracy; `merge` refuses the encoding.
#[test]
fn colour_frame_precision_builds_the_librarys_file_and_renders_within_f16s_error() {
    let dir = workspace();
    let d = dir.path();
    succeeds(d, &["build", "scene.iai", "-o", "frame.lmap", "--precision", "frame", "-q"]);
    let options =
        BuildOptions { colour_frame: Some(relight::FRAME_GAMMA), ..BuildOptions::default() };
    assert!(
        std::fs::read(d.join("frame.lmap")).unwrap() == library_build(d, "scene.iai", &options),
        "--precision frame: not the library's file"
    );
    let info = succeeds(d, &["info", "frame.lmap"]);
    assert!(info.contains("colour-frame fixed point"), "{info}");
    succeeds(d, &["render", "frame.lmap", "--env", "sky.exr", "--coeffs", "96", "-o", "all.exr"]);
    succeeds(d, &["brute", "scene.iai", "--env", "sky.exr", "-o", "brute.exr", "-q"]);
    let (all, brute) = (read_rgb(&d.join("all.exr")), read_rgb(&d.join("brute.exr")));
    let err = relative_l2(all.pixels(), brute.pixels());
    assert!(err < 2e-3, "{err:e}");
    fails(d, &["merge", "frame.lmap", "-o", "m.lmap", "--precision", "frame"], &["not supported"]);
}

/// The relative L2 error `render --compare-brute` printed on stderr, from its successful run `out`; failures
/// name `what`.
#[track_caller]
fn compare_brute_error(out: &Output, what: &str) -> f64 {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{what}: {stderr}");
    stderr
        .split("relative L2 error against brute force over ")
        .nth(1)
        .and_then(|s| s.split(": ").nth(1))
        .and_then(|s| s.split_whitespace().next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{what}: no error printed: {stderr}"))
}

/// The fine grids through the command: an `.iai` whose lights are a grid's texel centres (explicit directions)
/// builds with `--basis BASIS --n N`, renders with all M terms as brute force to rounding (by `--compare-brute`
/// and by `brute --like`), plays as a sequence, and `info` names the basis; an isocube `.iai` resamples onto the
/// grid as any explicit capture does, and an `--n` the grid does not have is refused.
#[test]
fn fine_grids_build_render_and_equal_brute_force_with_all_terms() {
    let octahedral = relight::Grid::octahedral(8).unwrap();
    let octahedral_info = "Haar wavelets on the octahedral square, N = 8 (M = 64)";
    check_fine_grid("octahaar", &octahedral, octahedral_info, "6");
    let healpix = relight::Grid::healpix(2).unwrap();
    let healpix_info = "Haar wavelets on the HEALPix base pixels, Nside = 2 (M = 48)";
    check_fine_grid("healpixhaar", &healpix, healpix_info, "3");
}

/// One grid of [`fine_grids_build_render_and_equal_brute_force_with_all_terms`]: `basis` is its `--basis` name,
/// `info` the line `relight info` prints for it and `bad_n` an `--n` it refuses; every message names `basis`.
fn check_fine_grid(basis: &str, grid: &relight::Grid, info: &str, bad_n: &str) {
    use relight::SphereGrid;
    let dir = workspace();
    let d = dir.path();
    write_iai(&d.join("grid.iai"), grid.direction_source());
    let (n, m) = (grid.n().to_string(), grid.texel_count().to_string());
    let build = ["build", "grid.iai", "--basis", basis, "--n", &n, "--precision", "f32"];
    succeeds(d, &[&build[..], &["-o", "grid.lmap", "-q"]].concat());
    let lmap = LmapReader::open(d.join("grid.lmap")).unwrap();
    assert_eq!(lmap.header().basis, grid.basis(), "{basis}");
    let out = relight(
        d,
        &["render", "grid.lmap", "--env", "sky.exr", "--coeffs", &m, "--rotate", "30"]
            .into_iter()
            .chain(["--compare-brute", "grid.iai", "-o", "all.exr"])
            .collect::<Vec<_>>(),
    );
    let error = compare_brute_error(&out, basis);
    assert!(error < 1e-5, "{basis}: {error}");
    succeeds(
        d,
        &["brute", "grid.iai", "--env", "sky.exr", "--rotate", "30", "--like", "grid.lmap"]
            .into_iter()
            .chain(["-o", "brute.exr", "-q"])
            .collect::<Vec<_>>(),
    );
    let (all, brute) = (read_rgb(&d.join("all.exr")), read_rgb(&d.join("brute.exr")));
    assert!(relative_l2(all.pixels(), brute.pixels()) < 1e-5, "{basis}");
    succeeds(
        d,
        &["brute", "grid.iai", "--env", "sky.exr", "--rotate", "30", "--basis", basis]
            .into_iter()
            .chain(["--n", &n, "-o", "by-n.exr", "-q"])
            .collect::<Vec<_>>(),
    );
    assert_eq!(read_rgb(&d.join("by-n.exr")).pixels(), brute.pixels(), "{basis}");
    let frames = ["sequence", "grid.lmap", "--env", "sky.exr", "--frames", "2", "--step-deg", "90"];
    succeeds(d, &[&frames[..], &["-o", "frames", "-q"]].concat());
    assert_eq!(std::fs::read_dir(d.join("frames")).unwrap().count(), 2, "{basis}");
    let printed = succeeds(d, &["info", "grid.lmap"]);
    assert!(printed.contains(info), "{basis}: {printed}");
    // Any .iai resamples onto the grid: the isocube scene's 96 lights onto its M texels.
    succeeds(d, &["build", "scene.iai", "--basis", basis, "--n", &n, "-o", "iso.lmap", "-q"]);
    let count = LmapReader::open(d.join("iso.lmap")).unwrap().lightmap_count();
    assert_eq!(count, grid.texel_count(), "{basis}");
    fails(d, &["build", "grid.iai", "--basis", basis, "--n", bad_n, "-o", "x.lmap"], &[bad_n]);
}

/// Reads an environment map file as the command does by default (negative samples clamped, layout from the
/// aspect ratio unless given).
fn read_env(path: &Path, layout: Option<EnvLayout>) -> EnvMap {
    let options = EnvMapOptions {
        layout,
        picture: PictureOptions { negative: SamplePolicy::Clamp, ..PictureOptions::default() },
        ..EnvMapOptions::default()
    };
    EnvMap::read(path, &options).unwrap()
}

/// The frame the library renders from `lmap` under `env` (not turned) with `terms`, `priority` and `sampling`, the
/// background showing the environment (the command's default for a file with a camera); negative values
/// replaced by 0 as [`read_rgb`] does.
fn library_frame(
    lmap: &Path,
    env: &EnvMap,
    terms: usize,
    priority: Priority,
    sampling: Sampling,
) -> Vec<f32> {
    let lmap = LmapReader::open(lmap).unwrap();
    let mut relighter =
        Relighter::builder().terms(terms).select(priority).sampling(sampling).build(&lmap).unwrap();
    let env = relighter.environment(env).unwrap();
    let (image, _) = relighter.relight(&env, 0.0, None).unwrap();
    image.pixels().iter().map(|v| v.max(0.0)).collect()
}

/// Asserts that a frame the command wrote equals the library's to rounding: every value within 1e-6 of the
/// frame's largest.
#[track_caller]
fn assert_same_frame(cli: &[f32], library: &[f32], what: &str) {
    assert_eq!(cli.len(), library.len(), "{what}");
    let scale = library.iter().fold(0f32, |m, v| m.max(v.abs()));
    assert!(scale > 0.0, "{what}: a black frame checks nothing");
    let worst = cli.iter().zip(library).map(|(a, b)| (a - b).abs()).fold(0f32, f32::max);
    assert!(
        worst <= 1e-6 * scale,
        "{what}: the command's frame is off by {worst:e} (largest {scale:e})"
    );
}

/// Asserts that frames which options must tell apart differ by more than `at_least` relative L2, pairwise.
#[track_caller]
fn assert_all_differ(frames: &[(String, Vec<f32>)], at_least: f64) {
    let mut least = f64::INFINITY;
    for (i, (a, fa)) in frames.iter().enumerate() {
        for (b, fb) in &frames[i + 1..] {
            let d = relative_l2(fa, fb);
            assert!(d > at_least, "{a} and {b} differ by only {d:e} relative L2");
            least = least.min(d);
        }
    }
    let names: Vec<&str> = frames.iter().map(|f| f.0.as_str()).collect();
    eprintln!("differ by at least {least:.3e} relative L2: {}", names.join(" | "));
}

/// The `.lmap` the library's `build_lightmaps` writes from `iai` with `options`, as bytes.
fn library_build(dir: &Path, iai: &str, options: &BuildOptions) -> Vec<u8> {
    let out = dir.join("library.lmap");
    let iai = IaiReader::open(dir.join(iai)).unwrap();
    build_lightmaps(&iai, &out, options, &mut NoProgress).unwrap();
    std::fs::read(out).unwrap()
}

/// The command's `--precision` values as the library's codecs.
fn codec(precision: &str) -> Codec {
    match precision {
        "f32" => Codec::F32,
        "f16" => Codec::F16,
        "q8" => Codec::Quantized(Quantization { bits: 8, scale: QuantScale::PerBlock, seed: 0 }),
        _ => unreachable!("{precision}"),
    }
}

/// Every `--precision` and `--threshold` builds the file the library builds with the same options, and every
/// `--select` × `--sampling` renders the frame the library's `Relighter` renders with the same options. The
/// budget (4 of 96 terms) is small enough for the three priorities to choose differently, and the sky's sun
/// (8° in radius) small enough for point, area and supersampled sampling to see it differently: those frames are
/// checked to differ, so an option wired to the wrong setting fails.
#[test]
fn every_selection_sampling_precision_and_threshold_renders_what_the_library_renders() {
    let dir = workspace();
    let d = dir.path();
    let env = read_env(&d.join("sky.exr"), None);
    let selections = [
        ("area", Priority::Area),
        ("magnitude", Priority::Magnitude),
        ("transport", Priority::Transport),
    ];
    let samplings = [
        ("area", Sampling::Area),
        ("point", Sampling::Point),
        ("supersample:2", Sampling::Supersample { per_side: 2 }),
    ];
    let mut by_precision = Vec::new();
    for precision in ["f32", "f16", "q8"] {
        let lmap = format!("{precision}.lmap");
        let args = ["build", "scene.iai", "-o", &lmap, "--precision", precision, "-q"];
        succeeds(d, &[&args[..], &["--threshold", "0.01"]].concat());
        let write = LmapWriteOptions { codec: codec(precision), ..LmapWriteOptions::default() };
        let options = BuildOptions { threshold: 0.01, write, ..BuildOptions::default() };
        assert!(
            std::fs::read(d.join(&lmap)).unwrap() == library_build(d, "scene.iai", &options),
            "--precision {precision} --threshold 0.01: not the library's file"
        );
        // frames[i][j]: selection i, sampling j.
        let mut frames = Vec::new();
        for (select, priority) in selections {
            let mut row = Vec::new();
            for (sampling, how) in samplings {
                let what = format!("{precision}, --select {select}, --sampling {sampling}");
                succeeds(
                    d,
                    &[
                        "render",
                        &lmap,
                        "--env",
                        "sky.exr",
                        "--coeffs",
                        "4",
                        "--select",
                        select,
                        "--sampling",
                        sampling,
                        "-o",
                        "x.exr",
                    ],
                );
                let cli = read_rgb(&d.join("x.exr")).pixels().to_vec();
                let library = library_frame(&d.join(&lmap), &env, 4, priority, how);
                assert_same_frame(&cli, &library, &what);
                row.push((what, library));
            }
            frames.push(row);
        }
        // The three priorities choose differently (area sampling), and so do the three samplings (area
        // priority); under point sampling magnitude and transport happen to agree on this scene.
        assert_all_differ(&frames.iter().map(|row| row[0].clone()).collect::<Vec<_>>(), 1e-2);
        assert_all_differ(&frames[0], 1e-2);
        by_precision.push((precision.to_owned(), frames[0][0].1.clone()));
        // Without a threshold: a different file and frame (the threshold dropped coefficients).
        succeeds(d, &[&args[..], &["--threshold", "0"]].concat());
        let exact = BuildOptions { threshold: 0.0, ..options };
        assert!(
            std::fs::read(d.join(&lmap)).unwrap() == library_build(d, "scene.iai", &exact),
            "--precision {precision} --threshold 0: not the library's file"
        );
        let full = library_frame(&d.join(&lmap), &env, 4, Priority::Area, Sampling::Area);
        by_precision.push((format!("{precision} without threshold"), full));
    }
    // f16 and q8 round the lightmaps (f16 to 2⁻¹¹ relative), and the threshold drops 1 % coefficients.
    assert_all_differ(&by_precision, 1e-5);
}

/// `--basis sh:ORDER` builds (ORDER + 1)² lightmaps, the library's file for the same order, and renders what the
/// library renders from it; a lower order gives a different file and frame.
#[test]
fn sh_order_builds_the_librarys_lightmaps_and_renders_the_librarys_frame() {
    let dir = workspace();
    let d = dir.path();
    let env = read_env(&d.join("sky.exr"), None);
    let mut frames = Vec::new();
    for order in [1u32, 3] {
        let lmap = format!("sh{order}.lmap");
        let basis = format!("sh:{order}");
        succeeds(d, &["build", "scene.iai", "-o", &lmap, "--basis", &basis, "-q"]);
        let write = LmapWriteOptions { codec: Codec::F16, ..LmapWriteOptions::default() };
        let options =
            BuildOptions { basis: Some(Basis::Sh { order }), write, ..BuildOptions::default() };
        assert!(
            std::fs::read(d.join(&lmap)).unwrap() == library_build(d, "scene.iai", &options),
            "--basis {basis}: not the library's file"
        );
        let count = ((order + 1) * (order + 1)) as usize;
        assert_eq!(LmapReader::open(d.join(&lmap)).unwrap().lightmap_count(), count);
        // All terms, and a budget smaller than the basis, where the selection chooses.
        for terms in [count, 3] {
            let coeffs = terms.to_string();
            let args = ["render", &lmap, "--env", "sky.exr", "--coeffs", &coeffs, "-o", "sh.exr"];
            succeeds(d, &args);
            let cli = read_rgb(&d.join("sh.exr")).pixels().to_vec();
            let library =
                library_frame(&d.join(&lmap), &env, terms, Priority::Area, Sampling::Area);
            assert_same_frame(&cli, &library, &format!("{basis}, {terms} terms"));
            frames.push((format!("{basis}, {terms} terms"), library));
        }
    }
    assert_all_differ(&frames, 1e-3);
}

/// The output formats hold the frame: PFM bit for bit as the EXR, Radiance HDR to its shared-exponent rounding,
/// PNG as 8-bit sRGB of the frame × 2^exposure; a flat `--background` fills the background pixels.
#[test]
fn every_output_format_holds_the_frame() {
    let dir = workspace();
    let d = dir.path();
    succeeds(d, &["build", "scene.iai", "-o", "f16.lmap", "-q"]);
    for out in ["x.exr", "x.png", "x.hdr", "x.pfm"] {
        succeeds(d, &["render", "f16.lmap", "--env", "sky.exr", "--exposure", "-2", "-o", out]);
    }
    let exr = read_rgb(&d.join("x.exr"));
    assert_eq!(read_rgb(&d.join("x.pfm")).pixels(), exr.pixels());
    let hdr = read_rgb(&d.join("x.hdr"));
    for (a, b) in hdr.pixels().chunks(3).zip(exr.pixels().chunks(3)) {
        let max = b.iter().copied().fold(0f32, f32::max);
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() <= max / 128.0, "hdr {x} vs exr {y}");
        }
    }
    let png = read_rgb(&d.join("x.png"));
    assert_eq!((png.width(), png.height()), (W, H));
    for (x, y) in png.pixels().iter().zip(exr.pixels()) {
        let want = (y / 4.0).clamp(0.0, 1.0);
        assert!((x - want).abs() <= 0.02, "png {x} vs exr {y} at -2 EV ({want})");
    }
    succeeds(
        d,
        &[
            "render",
            "f16.lmap",
            "--env",
            "sky.exr",
            "--background",
            "0.1,0.2,0.3",
            "-o",
            "flat.exr",
        ],
    );
    let flat = read_rgb(&d.join("flat.exr"));
    assert_eq!(flat.pixel(0, 0), [0.1, 0.2, 0.3]);
    // Covered pixels are the same frame as with the environment behind.
    assert_eq!(flat.pixel(5, 9), exr.pixel(5, 9));
}

// ------------------------------------------------------------------------------------------------------------
// Environment layouts, written by the published definitions (not by iai-io)
// ------------------------------------------------------------------------------------------------------------

fn unit(d: [f64; 3]) -> [f64; 3] {
    let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    d.map(|c| c / n)
}

/// The world direction of pixel (x, y)'s centre in a `size`² angular light probe, by Debevec's definition (Light
/// Probe Image Gallery): with the picture normalised to (u, v) ∈ [−1, 1]², v up, a direction (Dx, Dy, Dz) is at
/// (u, v) = (Dx, Dy)·r, r = acos(Dz)/(π·√(Dx² + Dy²)); so Dz = cos(πρ) and (Dx, Dy) ∥ (u, v), ρ = √(u² + v²) ≤ 1.
/// Debevec's axes in the world (z up): the view axis Dz = +x, up Dy = +z, right Dx = +y.
fn probe_direction(x: u32, y: u32, size: u32) -> Option<[f64; 3]> {
    let u = 2.0 * (x as f64 + 0.5) / size as f64 - 1.0;
    let v = 1.0 - 2.0 * (y as f64 + 0.5) / size as f64;
    let rho = (u * u + v * v).sqrt();
    if rho > 1.0 {
        return None;
    }
    let (s, c) = (std::f64::consts::PI * rho).sin_cos();
    let (dx, dy) = if rho > 0.0 { (u / rho * s, v / rho * s) } else { (0.0, 0.0) };
    Some([c, dx, dy])
}

/// The world direction of pixel (x, y)'s centre in a cross of `face`-pixel faces, in the layout HDRShop writes
/// (vertical: top; left, front, right; bottom; back upside down) and the common horizontal cross (top; left,
/// front, right, back; bottom). Every face is an unmirrored view from the cube's centre (its right = look × up);
/// the top and bottom faces join the front; front = +x, left = +y, up = +z.
fn cross_direction(x: u32, y: u32, face: u32, vertical: bool) -> Option<[f64; 3]> {
    let (front, back, left, right) =
        ([1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0]);
    let (up, down) = ([0.0, 0.0, 1.0], [0.0, 0.0, -1.0]);
    // (cell, the direction the face looks along, the direction its picture's up shows)
    let faces = [
        ((1, 0), up, back),
        ((0, 1), left, up),
        ((1, 1), front, up),
        ((2, 1), right, up),
        ((1, 2), down, front),
        if vertical { ((1, 3), back, down) } else { ((3, 1), back, up) },
    ];
    let (_, look, top) = faces.into_iter().find(|f| f.0 == (x / face, y / face))?;
    let side = [
        look[1] * top[2] - look[2] * top[1],
        look[2] * top[0] - look[0] * top[2],
        look[0] * top[1] - look[1] * top[0],
    ];
    let a = 2.0 * ((x % face) as f64 + 0.5) / face as f64 - 1.0;
    let b = 1.0 - 2.0 * ((y % face) as f64 + 0.5) / face as f64;
    Some(unit(std::array::from_fn(|i| look[i] + a * side[i] + b * top[i])))
}

/// A sky brighter towards +y, with a smooth sun of about 6° towards (0.5, −0.4, 0.77) (∫ sun ≈ 4 × ∫ sky) and a
/// weaker one of about 8° low in the +y half: the frame depends on where both are and which side is brighter.
fn sun_sky(d: [f64; 3]) -> [f32; 3] {
    let lobe = |towards: [f64; 3], width: f64| {
        let t = unit(towards);
        ((d[0] * t[0] + d[1] * t[1] + d[2] * t[2] - 1.0) / width).exp()
    };
    let s = 300.0 * lobe([0.5, -0.4, 0.77], 0.01);
    let low = 60.0 * lobe([-0.2, 0.95, 0.25], 0.02);
    let sky = (0.2 + 0.8 * d[2].max(0.0)) * (1.0 + 0.5 * d[1]);
    [
        (sky + s + low) as f32,
        (sky + 0.9 * s + 0.6 * low) as f32,
        (1.2 * sky + 0.8 * s + 0.3 * low) as f32,
    ]
}

/// A `w × h` picture of `sun_sky` at the pixel directions `dir` gives (0 where it gives none).
fn picture(w: u32, h: u32, dir: impl Fn(u32, u32) -> Option<[f64; 3]>) -> Image {
    Image::from_fn(w, h, 3, |x, y, px| {
        if let Some(d) = dir(x, y) {
            px.copy_from_slice(&sun_sky(d));
        }
    })
}

/// `--env-format probe` and `cross` (and their detection from the aspect ratio) light the scene as the lat-long
/// map of the same sky does, to the pictures' resolution, and give the library's frame for that layout; the
/// probe mirrored left to right (a wrong handedness) lights it visibly differently.
#[test]
fn probe_and_cross_maps_light_the_scene_as_the_lat_long_map_does() {
    let dir = workspace();
    let d = dir.path();
    succeeds(d, &["build", "scene.iai", "-o", "s.lmap", "--precision", "f32", "-q"]);
    let latlong =
        EnvMap::from_fn(EnvLayout::LatLong, 512, 256, Orientation::IDENTITY, sun_sky).unwrap();
    Image::from_pixels(512, 256, 3, latlong.pixels().to_vec())
        .unwrap()
        .write_exr(d.join("latlong.exr"), iai_io::picture::ExrPrecision::F32)
        .unwrap();
    let f = 96;
    let pictures = [
        ("probe.exr", picture(384, 384, |x, y| probe_direction(x, y, 384))),
        ("hcross.exr", picture(4 * f, 3 * f, |x, y| cross_direction(x, y, f, false))),
        ("vcross.exr", picture(3 * f, 4 * f, |x, y| cross_direction(x, y, f, true))),
    ];
    for (name, p) in &pictures {
        p.write_exr(d.join(name), iai_io::picture::ExrPrecision::F32).unwrap();
    }
    let mirrored = &pictures[0].1;
    Image::from_fn(384, 384, 3, |x, y, px| px.copy_from_slice(mirrored.pixel(383 - x, y)))
        .write_exr(d.join("mirrored.exr"), iai_io::picture::ExrPrecision::F32)
        .unwrap();
    let render = |env: &str, format: Option<&str>| {
        let mut args = vec!["render", "s.lmap", "--env", env, "--coeffs", "96", "-o", "x.exr"];
        args.extend(format.map(|f| ["--env-format", f]).into_iter().flatten());
        succeeds(d, &args);
        read_rgb(&d.join("x.exr")).pixels().to_vec()
    };
    let reference = render("latlong.exr", None);
    for (name, format, layout) in [
        ("probe.exr", Some("probe"), EnvLayout::AngularProbe),
        ("probe.exr", None, EnvLayout::AngularProbe),
        ("hcross.exr", Some("cross"), EnvLayout::HorizontalCross),
        ("vcross.exr", Some("cross"), EnvLayout::VerticalCross),
        ("vcross.exr", None, EnvLayout::VerticalCross),
    ] {
        let what = format!("{name} --env-format {format:?}");
        let cli = render(name, format);
        let env = read_env(&d.join(name), Some(layout));
        let library = library_frame(&d.join("s.lmap"), &env, 96, Priority::Area, Sampling::Area);
        assert_same_frame(&cli, &library, &what);
        let err = relative_l2(&cli, &reference);
        eprintln!("{what}: {err:.3e} relative L2 from the lat-long map's frame");
        assert!(err < 5e-3, "{what}: {err:e} relative L2 from the lat-long map's frame");
    }
    let err = relative_l2(&render("mirrored.exr", Some("probe")), &reference);
    eprintln!("the mirrored probe: {err:.3e} relative L2 from the lat-long map's frame");
    assert!(err > 0.1, "a mirrored probe lights the scene as the lat-long map does ({err:e})");
    // A format that does not fit the picture's size is an error naming the file.
    fails(
        d,
        &["render", "s.lmap", "--env", "latlong.exr", "--env-format", "probe", "-o", "a.exr"],
        &["latlong.exr"],
    );
    fails(
        d,
        &["render", "s.lmap", "--env", "probe.exr", "--env-format", "cross", "-o", "a.exr"],
        &["probe.exr"],
    );
    assert!(!d.join("a.exr").exists());
}

#[test]
fn a_sequence_writes_every_frame_and_nothing_else() {
    let dir = workspace();
    let d = dir.path();
    succeeds(d, &["build", "scene.iai", "-o", "s.lmap", "-q"]);
    let out = relight(
        d,
        &[
            "sequence",
            "s.lmap",
            "--env",
            "sky.exr",
            "--frames",
            "4",
            "--step-deg",
            "90",
            "-o",
            "frames",
            "-q",
        ],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("4 frames") && stderr.contains("projection") && stderr.contains("render"),
        "{stderr}"
    );
    let mut names: Vec<String> = std::fs::read_dir(d.join("frames"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["frame_0000.exr", "frame_0001.exr", "frame_0002.exr", "frame_0003.exr"]);
    // Frame 1 is the environment turned by 90°: the same as `render --rotate 90`.
    succeeds(d, &["render", "s.lmap", "--env", "sky.exr", "--rotate", "90", "-o", "r90.exr"]);
    assert_eq!(
        read_rgb(&d.join("frames/frame_0001.exr")).pixels(),
        read_rgb(&d.join("r90.exr")).pixels()
    );
}

#[test]
fn sequence_ranges_rendered_apart_add_up_to_the_whole() {
    let dir = workspace();
    let d = dir.path();
    succeeds(d, &["build", "scene.iai", "-o", "s.lmap", "-q"]);
    let sequence = |frames: &str, out: &str| {
        let args = [
            "sequence",
            "s.lmap",
            "--env",
            "sky.exr",
            "--frames",
            frames,
            "--step-deg",
            "40",
            "-o",
            out,
            "-q",
        ];
        let run = relight(d, &args);
        assert!(run.status.success(), "{frames}: {}", String::from_utf8_lossy(&run.stderr));
    };
    sequence("5", "whole");
    sequence("0..2", "parts");
    sequence("2..5", "parts");
    for t in 0..5 {
        let name = format!("frame_{t:04}.exr");
        let (whole, part) = (
            std::fs::read(d.join("whole").join(&name)).unwrap(),
            std::fs::read(d.join("parts").join(&name)).unwrap(),
        );
        assert!(whole == part, "{name} differs");
    }
    // A range names its frames by their number in the sequence; a backwards one is refused.
    sequence("3..4", "late");
    let names: Vec<String> = std::fs::read_dir(d.join("late"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["frame_0003.exr"]);
    let backwards = relight(
        d,
        &["sequence", "s.lmap", "--env", "sky.exr", "--frames", "4..2", "-o", "x", "-q"],
    );
    assert!(!backwards.status.success());
    assert!(String::from_utf8_lossy(&backwards.stderr).contains("runs backwards"));
}

#[test]
fn captured_pictures_import_and_resample_onto_the_grid() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let pictures = d.join("pictures");
    std::fs::create_dir(&pictures).unwrap();
    // 24 lights on a dome above the horizon, as RTI captures have them.
    let mut list = String::from("24\n");
    let full = Mask::all(W, H);
    for i in 0..24 {
        let (phi, z) = (i as f64 * 2.4, 0.2 + 0.75 * (i % 6) as f64 / 5.0);
        let s = (1.0 - z * z).sqrt();
        let dir = [s * phi.cos(), s * phi.sin(), z];
        let name = format!("light_{i:02}.pfm");
        Image::from_pixels(W, H, 3, transport(&full, dir))
            .unwrap()
            .write_pfm(pictures.join(&name))
            .unwrap();
        list.push_str(&format!("{name} {} {} {}\n", dir[0], dir[1], dir[2]));
    }
    std::fs::write(pictures.join("dome.lp"), list).unwrap();
    succeeds(d, &["import", "pictures", "-o", "dome.iai", "-q"]);
    let info = succeeds(d, &["info", "dome.iai"]);
    assert!(info.contains("explicit list of 24 (24 above the horizon"), "{info}");
    assert!(info.contains("texels left dark"), "{info}");
    succeeds(d, &["build", "dome.iai", "-o", "dome.lmap", "--n", "8", "-q"]);
    let info = succeeds(d, &["info", "dome.lmap"]);
    assert!(
        info.contains("resampling:  24 captured directions nearest onto isocube:8; "),
        "{info}"
    );
    assert!(info.contains("texels left dark (farther than "), "{info}");
    write_env(&d.join("sky.exr"));
    succeeds(d, &["render", "dome.lmap", "--env", "sky.exr", "-o", "dome.exr"]);
    // The capture covers every pixel: no background, so no camera is needed for `env`.
    succeeds(
        d,
        &["render", "dome.lmap", "--env", "sky.exr", "--background", "env", "-o", "bg.exr"],
    );
    // Brute force of explicit directions goes through the same default resampling (isocube N = 32).
    succeeds(d, &["brute", "dome.iai", "--env", "sky.exr", "-o", "b.exr"]);
    assert_eq!(
        read_rgb(&d.join("b.exr")).pixels().len(),
        read_rgb(&d.join("dome.exr")).pixels().len()
    );
}

#[test]
fn bad_input_exits_non_zero_names_the_file_and_writes_nothing() {
    let dir = workspace();
    let d = dir.path();
    succeeds(d, &["build", "scene.iai", "-o", "s.lmap", "-q"]);
    // Missing files.
    fails(d, &["render", "missing.lmap", "--env", "sky.exr", "-o", "a.exr"], &["missing.lmap"]);
    fails(d, &["render", "s.lmap", "--env", "missing.exr", "-o", "a.exr"], &["missing.exr"]);
    fails(d, &["build", "missing.iai", "-o", "a.lmap"], &["missing.iai"]);
    fails(d, &["info", "missing.iai"], &["missing.iai"]);
    // Wrong kind of file.
    fails(
        d,
        &["render", "scene.iai", "--env", "sky.exr", "-o", "a.exr"],
        &["scene.iai", "not a .lmap"],
    );
    fails(d, &["build", "s.lmap", "-o", "a.lmap"], &["s.lmap", "not a .iai"]);
    fails(d, &["info", "sky.exr"], &["sky.exr", "neither an .iai nor an .lmap"]);
    // Corrupt files: truncated, and a flipped header byte.
    let bytes = std::fs::read(d.join("s.lmap")).unwrap();
    std::fs::write(d.join("short.lmap"), &bytes[..bytes.len() / 2]).unwrap();
    fails(d, &["render", "short.lmap", "--env", "sky.exr", "-o", "a.exr"], &["short.lmap"]);
    let mut flipped = bytes.clone();
    flipped[20] ^= 0x40;
    std::fs::write(d.join("flipped.lmap"), &flipped).unwrap();
    fails(d, &["render", "flipped.lmap", "--env", "sky.exr", "-o", "a.exr"], &["flipped.lmap"]);
    fails(d, &["info", "flipped.lmap"], &["flipped.lmap"]);
    // A corrupt payload: caught by the checksum of the selected lightmap.
    let mut payload = bytes.clone();
    let n = payload.len();
    for b in &mut payload[n - 4096..n - 64] {
        *b ^= 0x5a;
    }
    std::fs::write(d.join("payload.lmap"), &payload).unwrap();
    fails(
        d,
        &["render", "payload.lmap", "--env", "sky.exr", "--coeffs", "96", "-o", "a.exr"],
        &["payload.lmap", "checksum"],
    );
    fails(d, &["info", "--verify", "payload.lmap"], &["payload.lmap", "checksum"]);
    // Wrong basis and bad options.
    fails(
        d,
        &["build", "scene.iai", "-o", "a.lmap", "--basis", "wavelets"],
        &["isohaar, cubehaar, octahaar, healpixhaar, sh:ORDER, pca:K (K ≥ 1) or cpca:C:K"],
    );
    fails(
        d,
        &["build", "scene.iai", "-o", "a.lmap", "--basis", "isohaar", "--n", "3"],
        &["a.lmap"],
    );
    fails(
        d,
        &["render", "s.lmap", "--env", "sky.exr", "--select", "best", "-o", "a.exr"],
        &["best"],
    );
    fails(
        d,
        &["render", "s.lmap", "--env", "sky.exr", "--sampling", "fine", "-o", "a.exr"],
        &["fine"],
    );
    fails(
        d,
        &["render", "s.lmap", "--env", "sky.exr", "-o", "a.jpg"],
        &["a.jpg", "unknown picture format"],
    );
    fails(d, &["render", "s.lmap", "--env", "sky.exr", "-o", "nowhere/a.exr"], &["nowhere"]);
    fails(
        d,
        &["render", "s.lmap", "--env", "sky.exr", "--background", "pink", "-o", "a.exr"],
        &["pink"],
    );
    // Background pixels but no camera: black by default, `env` refused.
    write_iai_with(&d.join("blind.iai"), DirectionSource::Isocube { n: 4 }, None);
    succeeds(d, &["build", "blind.iai", "-o", "blind.lmap", "-q"]);
    succeeds(d, &["render", "blind.lmap", "--env", "sky.exr", "-o", "blind.exr"]);
    assert_eq!(read_rgb(&d.join("blind.exr")).pixel(0, 0), [0.0; 3]);
    fails(
        d,
        &["render", "blind.lmap", "--env", "sky.exr", "--background", "env", "-o", "a.exr"],
        &["blind.lmap", "camera"],
    );
    fails(
        d,
        &["brute", "blind.iai", "--env", "sky.exr", "--background", "env", "-o", "a.exr"],
        &["blind.iai", "camera"],
    );
    // An environment map holding NaN.
    Image::from_pixels(4, 2, 3, vec![f32::NAN; 24]).unwrap().write_pfm(d.join("nan.pfm")).unwrap();
    fails(d, &["render", "s.lmap", "--env", "nan.pfm", "-o", "a.exr"], &["nan.pfm"]);
    fails(d, &["brute", "scene.iai", "--env", "nan.pfm", "-o", "a.exr"], &["nan.pfm"]);
    for out in ["a.exr", "a.lmap", "a.jpg"] {
        assert!(!d.join(out).exists(), "{out} was written");
    }
    // A failed command leaves an existing output as it was.
    std::fs::write(d.join("keep.exr"), b"previous").unwrap();
    fails(d, &["render", "s.lmap", "--env", "nan.pfm", "-o", "keep.exr"], &["nan.pfm"]);
    assert_eq!(std::fs::read(d.join("keep.exr")).unwrap(), b"previous");
    std::fs::write(d.join("keep.lmap"), b"previous").unwrap();
    fails(
        d,
        &["build", "scene.iai", "-o", "keep.lmap", "--basis", "isohaar", "--n", "3"],
        &["keep.lmap"],
    );
    assert_eq!(std::fs::read(d.join("keep.lmap")).unwrap(), b"previous");
}

#[track_caller]
fn check_help(args: &[&str], snapshot: ExpectFile) {
    let dir = tempfile::tempdir().unwrap();
    snapshot.assert_eq(&succeeds(dir.path(), args));
}

#[test]
fn help_of_every_command() {
    check_help(&["--help"], expect_file!["snapshots/help.txt"]);
    check_help(&["import", "--help"], expect_file!["snapshots/help-import.txt"]);
    check_help(&["build", "--help"], expect_file!["snapshots/help-build.txt"]);
    check_help(&["render", "--help"], expect_file!["snapshots/help-render.txt"]);
    check_help(&["sequence", "--help"], expect_file!["snapshots/help-sequence.txt"]);
    check_help(&["info", "--help"], expect_file!["snapshots/help-info.txt"]);
    check_help(&["brute", "--help"], expect_file!["snapshots/help-brute.txt"]);
    check_help(&["merge", "--help"], expect_file!["snapshots/help-merge.txt"]);
    check_help(&["view", "--help"], expect_file!["snapshots/help-view.txt"]);
}

#[test]
fn info_reports_what_a_file_holds() {
    let dir = workspace();
    let d = dir.path();
    expect![[r#"
        scene.iai: illumination adjustable image (.iai), 258.8 kB (258752 bytes)
        image:       16 x 16 pixels, RGB, f32 samples
        covered:     224 of 256 pixels (32 background)
        directions:  isocube grid, N = 4 (M = 96)
        metadata:    camera = {"model":"pinhole","eye":[0.5,-1.2,1.4],"target":[0.5,0.5,0],"up":[0,0,1],"vfov_deg":45}
                     scene = cli test
    "#]].assert_eq(&succeeds(d, &["info", "scene.iai"]));
    succeeds(
        d,
        &[
            "build",
            "scene.iai",
            "-o",
            "s.lmap",
            "--threshold",
            "0.05",
            "--block-pixels",
            "64",
            "-q",
        ],
    );
    expect![[r#"
        s.lmap: lightmap set (.lmap), 55.4 kB (55360 bytes)
        basis:       Haar wavelets on the isocube, N = 4 (M = 96 lightmaps)
        image:       16 x 16 pixels, RGB
        covered:     224 of 256 pixels (32 background)
        blocks:      4 of 64 pixels (u8 sparse indices)
        lightmaps:   79 stored, 17 all zero (not stored); 20.72 % of lightmap pixels non-zero
        encodings:   384 blocks: 169 zero, 33 dense f16, 182 sparse f16
        payload:     30.2 kB (30232 bytes)
        storage error: largest |stored − exact| 2.413e-4 (largest value 9.788e-1), largest per-lightmap L2 error 2.840e-3
        metadata:    camera = {"model":"pinhole","eye":[0.5,-1.2,1.4],"target":[0.5,0.5,0],"up":[0,0,1],"vfov_deg":45}
                     scene = cli test
                     source = relight 0.1.0 build_lightmaps
                     threshold = 0.05
                     weighting = lighting
    "#]].assert_eq(&succeeds(d, &["info", "s.lmap"]));
    let verified = succeeds(d, &["info", "--verify", "s.lmap"]);
    assert!(verified.contains("checksums:   all"), "{verified}");
}

/// A reference image damaged on disk (one flipped payload byte, or a NaN under a valid checksum) is an error in
/// every command that reads the payload, naming the file and the image, and no output is written; `--no-verify`
/// is the explicit way past it.
#[test]
fn damaged_reference_images_are_errors_in_every_reader_path() {
    let dir = workspace();
    let d = dir.path();
    // An explicit-direction capture too, which `build` resamples onto the grid.
    let explicit: Vec<[f32; 3]> = grid_dirs(&DirectionSource::Isocube { n: 4 })
        .iter()
        .step_by(3)
        .map(|v| [v[0] as f32, v[1] as f32, v[2] as f32])
        .collect();
    write_iai(&d.join("captured.iai"), DirectionSource::Explicit(explicit));
    for name in ["scene.iai", "captured.iai"] {
        let mut bytes = std::fs::read(d.join(name)).unwrap();
        let data_offset = u64::from_le_bytes(bytes[96..104].try_into().unwrap()) as usize;
        bytes[data_offset + 5] ^= 0x10;
        let damaged = format!("damaged-{name}");
        std::fs::write(d.join(&damaged), &bytes).unwrap();
        let needles = [damaged.as_str(), "reference image 0", "checksum"];
        fails(d, &["build", &damaged, "-o", "a.lmap", "-q"], &needles);
        fails(d, &["brute", &damaged, "--env", "sky.exr", "-o", "a.exr", "-q"], &needles);
        fails(d, &["info", "--verify", &damaged], &needles);
        assert!(
            !d.join("a.lmap").exists() && !d.join("a.exr").exists(),
            "{damaged}: output written"
        );
        // The explicit opt-out.
        succeeds(d, &["build", &damaged, "-o", "unverified.lmap", "-q", "--no-verify"]);
        succeeds(d, &["brute", &damaged, "--env", "sky.exr", "-o", "a.exr", "-q", "--no-verify"]);
        std::fs::remove_file(d.join("a.exr")).unwrap();
    }
    // A NaN sample with a checksum that matches it: written by a writer that skips the finiteness check.
    let reader = IaiReader::open(d.join("scene.iai")).unwrap();
    let path = d.join("nan.iai");
    let mut bytes = std::fs::read(d.join("scene.iai")).unwrap();
    let data_offset = u64::from_le_bytes(bytes[96..104].try_into().unwrap()) as usize;
    let stride = u64::from_le_bytes(bytes[104..112].try_into().unwrap()) as usize;
    let image_bytes = 4 * reader.header().samples_per_image();
    let (index, pixel, channel) = (7usize, 5usize, 2usize);
    let at = data_offset + index * stride + 4 * (3 * pixel + channel);
    let start = data_offset + index * stride;
    let old_crc = crc32fast::hash(&bytes[start..start + image_bytes]).to_le_bytes();
    bytes[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    let new_crc = crc32fast::hash(&bytes[start..start + image_bytes]).to_le_bytes();
    let table = bytes[..data_offset].windows(4).position(|w| w == old_crc).unwrap();
    bytes[table..table + 4].copy_from_slice(&new_crc);
    // The header checksum covers the table: recompute it as FORMAT.md says (CRC-32 of the header with its own
    // field zeroed, bytes 124..128).
    bytes[124..128].fill(0);
    let header_crc = crc32fast::hash(&bytes[..data_offset]).to_le_bytes();
    bytes[124..128].copy_from_slice(&header_crc);
    std::fs::write(&path, &bytes).unwrap();
    succeeds(d, &["info", "nan.iai"]);
    let needles = ["nan.iai", "reference image 7", "covered pixel 5 channel 2"];
    fails(d, &["info", "--verify", "nan.iai"], &needles);
    fails(d, &["build", "nan.iai", "-o", "a.lmap", "-q"], &needles);
    fails(d, &["brute", "nan.iai", "--env", "sky.exr", "-o", "a.exr", "-q"], &needles);
}

/// Options that would do nothing are refused, and a selection that is empty under real light is an error.
#[test]
fn options_that_do_nothing_and_empty_selections_are_errors() {
    let dir = workspace();
    let d = dir.path();
    fails(
        d,
        &["build", "scene.iai", "-o", "a.lmap", "--basis", "sh:2", "--weighting", "transport"],
        &["weighting transport", "Haar"],
    );
    assert!(!d.join("a.lmap").exists());
    // Lightmaps whose every basis area A_k is 0: `--select area` gives every term priority 0.
    let m = 96;
    let mut header =
        iai_io::LmapHeader::new(Basis::IsoHaar { n: 4 }, W, H, Channels::Rgb, 256, vec![0.0; m]);
    header.mask = Some(mask());
    let p = header.covered_pixels();
    let path = d.join("no-area.lmap");
    let mut w = iai_io::LmapWriter::create(&path, &header, &LmapWriteOptions::default()).unwrap();
    for b in 0..header.block_count() {
        let r = header.block_range(b);
        let values: Vec<f32> = (0..3 * r.len()).map(|i| 0.01 * (1 + i % 7) as f32).collect();
        for k in 0..m {
            w.write_block(k, b, &values).unwrap();
        }
    }
    w.finish().unwrap();
    assert!(p > 0);
    fails(
        d,
        &["render", "no-area.lmap", "--env", "sky.exr", "-o", "a.exr"],
        &["no-area.lmap", "selection is empty", "every basis area A_k"],
    );
    assert!(!d.join("a.exr").exists());
    succeeds(
        d,
        &["render", "no-area.lmap", "--env", "sky.exr", "--select", "magnitude", "-o", "a.exr"],
    );
    // More terms than the file has: said on stderr.
    succeeds(d, &["build", "scene.iai", "-o", "s.lmap", "-q"]);
    let out =
        relight(d, &["render", "s.lmap", "--env", "sky.exr", "--coeffs", "500", "-o", "b.exr"]);
    assert!(out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("of the 500 terms asked for are usable"), "{stderr}");
}

/// `relight brute` sums on the grid the lightmaps were built on (`--n`, `--basis`, or `--like` the `.lmap`), so a
/// full-coefficient render of lightmaps built with `--n 8` matches it; `render --compare-brute` says so.
#[test]
fn brute_force_matches_any_build() {
    let dir = workspace();
    let d = dir.path();
    let explicit: Vec<[f32; 3]> = grid_dirs(&DirectionSource::Isocube { n: 4 })
        .iter()
        .step_by(2)
        .map(|v| [v[0] as f32, v[1] as f32, v[2] as f32])
        .collect();
    write_iai(&d.join("captured.iai"), DirectionSource::Explicit(explicit));
    succeeds(
        d,
        &["build", "captured.iai", "--n", "8", "--precision", "f32", "-o", "c8.lmap", "-q"],
    );
    let out = relight(
        d,
        &[
            "render",
            "c8.lmap",
            "--env",
            "sky.exr",
            "--coeffs",
            "384",
            "--compare-brute",
            "captured.iai",
            "-o",
            "frame.exr",
        ],
    );
    let error = compare_brute_error(&out, "captured.iai");
    assert!(error < 1e-5, "{error}");
    succeeds(
        d,
        &["brute", "captured.iai", "--env", "sky.exr", "--like", "c8.lmap", "-o", "like.exr"],
    );
    succeeds(d, &["brute", "captured.iai", "--env", "sky.exr", "--n", "8", "-o", "n8.exr"]);
    succeeds(d, &["brute", "captured.iai", "--env", "sky.exr", "-o", "default.exr"]);
    let (like, n8, default) = (
        read_rgb(&d.join("like.exr")),
        read_rgb(&d.join("n8.exr")),
        read_rgb(&d.join("default.exr")),
    );
    assert_eq!(like.pixels(), n8.pixels());
    assert!(relative_l2(n8.pixels(), default.pixels()) > 1e-3);
    assert!(relative_l2(n8.pixels(), read_rgb(&d.join("frame.exr")).pixels()) < 1e-5);
    fails(
        d,
        &[
            "brute",
            "captured.iai",
            "--env",
            "sky.exr",
            "--like",
            "c8.lmap",
            "--n",
            "4",
            "-o",
            "x.exr",
        ],
        &["--like", "--n"],
    );
}

/// `--read-buffer` caps the buffers the `.iai` is streamed through: 64 bytes (far below the file's size) builds
/// the `.lmap` the default and the library's in-memory build write, byte for byte, and brute force writes the same
/// picture; a byte count that is not one is refused.
#[test]
fn any_read_buffer_builds_and_relights_the_same_bytes() {
    let dir = workspace();
    let d = dir.path();
    assert!(std::fs::metadata(d.join("scene.iai")).unwrap().len() > 64 * 1000);
    succeeds(d, &["build", "scene.iai", "-o", "default.lmap", "-q"]);
    succeeds(d, &["build", "scene.iai", "-o", "small.lmap", "--read-buffer", "64", "-q"]);
    let default = std::fs::read(d.join("default.lmap")).unwrap();
    assert!(default == std::fs::read(d.join("small.lmap")).unwrap(), "--read-buffer 64 differs");
    let write = LmapWriteOptions {
        codec: Codec::F16,
        sparsity: iai_io::Sparsity::Auto,
        zero_threshold: 0.0,
    };
    let options = BuildOptions { write, ..BuildOptions::default() };
    assert!(library_build(d, "scene.iai", &options) == default, "the in-memory build differs");
    for (buffer, out) in [("1M", "a.exr"), ("100", "b.exr")] {
        succeeds(
            d,
            &["brute", "scene.iai", "--env", "sky.exr", "--read-buffer", buffer, "-o", out],
        );
    }
    assert!(std::fs::read(d.join("a.exr")).unwrap() == std::fs::read(d.join("b.exr")).unwrap());
    for bad in ["0", "1T", "1.5M", "K"] {
        fails(d, &["build", "scene.iai", "-o", "x.lmap", "--read-buffer", bad], &["byte count"]);
    }
    assert!(!d.join("x.lmap").exists());
}

/// `relight build --shard I/3` in three processes at once, then `relight merge` (shards in any order), writes the
/// file one `relight build` writes, byte for byte; a missing shard is an error that writes nothing.
#[test]
fn three_shards_built_in_parallel_merge_into_the_one_machine_build() {
    let dir = workspace();
    let d = dir.path();
    succeeds(
        d,
        &[
            "build",
            "scene.iai",
            "-o",
            "whole.lmap",
            "--precision",
            "q8",
            "--block-pixels",
            "40",
            "-q",
        ],
    );
    let children: Vec<_> = (0..3)
        .map(|i| {
            Command::new(relight_exe())
                .args(["build", "scene.iai", "--block-pixels", "40", "-q"])
                .args(["--shard", &format!("{i}/3"), "-o", &format!("part{i}.lmap")])
                .current_dir(d)
                .spawn()
                .expect("spawning relight build --shard")
        })
        .collect();
    for mut child in children {
        assert!(child.wait().unwrap().success());
    }
    let info = succeeds(d, &["info", "part1.lmap"]);
    assert!(info.contains("shard"), "{info}");
    succeeds(
        d,
        &[
            "merge",
            "part2.lmap",
            "part0.lmap",
            "part1.lmap",
            "--precision",
            "q8",
            "-o",
            "merged.lmap",
        ],
    );
    let whole = std::fs::read(d.join("whole.lmap")).unwrap();
    assert!(whole == std::fs::read(d.join("merged.lmap")).unwrap(), "the merged file differs");
    fails(d, &["merge", "part0.lmap", "part2.lmap", "-o", "bad.lmap"], &["shards", "exactly once"]);
    fails(d, &["merge", "whole.lmap", "-o", "bad.lmap"], &["whole.lmap", "not a shard"]);
    assert!(!d.join("bad.lmap").exists());
}

/// `--basis pca:K`: with K = M (the exact path) the render of every component (the default for a PCA set)
/// equals brute force on both grids; with K < M (the randomized path) the file is the library's and the frame
/// the library's (transport priority, the default for PCA); `info` names the basis and the singular values.
#[test]
fn pca_builds_the_librarys_lightmaps_and_renders_all_components_as_brute_force() {
    let dir = workspace();
    let d = dir.path();
    let env = read_env(&d.join("sky.exr"), None);
    for iai in ["scene.iai", "cube.iai"] {
        succeeds(
            d,
            &["build", iai, "-o", "full.lmap", "--basis", "pca:96", "--precision", "f32", "-q"],
        );
        succeeds(
            d,
            &["render", "full.lmap", "--env", "sky.exr", "--rotate", "30", "-o", "all.exr"],
        );
        succeeds(
            d,
            &[
                "brute",
                iai,
                "--env",
                "sky.exr",
                "--like",
                "full.lmap",
                "--rotate",
                "30",
                "-o",
                "b.exr",
            ],
        );
        let (all, brute) = (read_rgb(&d.join("all.exr")), read_rgb(&d.join("b.exr")));
        let err = relative_l2(all.pixels(), brute.pixels());
        assert!(err < 1e-5, "{iai}: {err:e}");

        succeeds(d, &["build", iai, "-o", "pca8.lmap", "--basis", "pca:8", "-q"]);
        let own = IaiReader::open(d.join(iai)).unwrap().header().directions.clone();
        let grid = match own {
            DirectionSource::Cubemap { .. } => PcaGrid::Cubemap,
            _ => PcaGrid::Isocube,
        };
        let write = LmapWriteOptions { codec: Codec::F16, ..LmapWriteOptions::default() };
        let basis = Basis::Pca { grid, n: 4, rank: 8 };
        let options = BuildOptions { basis: Some(basis), write, ..BuildOptions::default() };
        assert!(
            std::fs::read(d.join("pca8.lmap")).unwrap() == library_build(d, iai, &options),
            "{iai}: pca:8 is not the library's file"
        );
        succeeds(d, &["render", "pca8.lmap", "--env", "sky.exr", "-o", "pca8.exr"]);
        let cli = read_rgb(&d.join("pca8.exr")).pixels().to_vec();
        let library =
            library_frame(&d.join("pca8.lmap"), &env, 8, Priority::Transport, Sampling::Area);
        assert_same_frame(&cli, &library, &format!("{iai}, pca:8"));
        let info = succeeds(d, &["info", "pca8.lmap"]);
        assert!(info.contains("principal components (eigen-images) on the"), "{info}");
        assert!(info.contains("N = 4: 8 of 96 (M = 8 lightmaps)"), "{info}");
        assert!(info.contains("components:  singular values σ_0 = "), "{info}");
    }
    fails(d, &["build", "scene.iai", "-o", "bad.lmap", "--basis", "pca:0"], &["pca:K (K ≥ 1)"]);
    fails(d, &["build", "scene.iai", "-o", "bad.lmap", "--basis", "pca:97"], &["PCA rank 97"]);
    assert!(!d.join("bad.lmap").exists());
}

/// `--basis cpca:C:K`: with K at least the transport's rows every cluster is exact, so the render of every
/// component equals brute force; cpca:1:K is pca:K byte for byte; `info` names the clusters; bad C and K exit
/// non-zero and write nothing.
#[test]
fn cpca_renders_all_components_as_brute_force_and_one_cluster_is_pca() {
    let dir = workspace();
    let d = dir.path();
    let env = read_env(&d.join("sky.exr"), None);
    // A 2 × 2 crop of the scene: 12 rows, so 12 components per cluster hold each cluster exactly.
    let small = {
        let iai = IaiReader::open(d.join("scene.iai")).unwrap();
        let (w, h) = (2u32, 2u32);
        let mut header =
            IaiHeader::new(w, h, Channels::Rgb, SampleType::F32, iai.header().directions.clone());
        header.metadata.insert("scene".into(), "cpca crop".into());
        let mut out = IaiWriter::create(d.join("small.iai"), &header).unwrap();
        for i in 0..iai.direction_count() {
            let image: Vec<f32> =
                (0..w * h * 3).map(|j| ((i * 7 + j as usize * 13) % 17) as f32 * 0.1).collect();
            out.write_image(&image).unwrap();
        }
        out.finish().unwrap();
        "small.iai"
    };
    succeeds(
        d,
        &["build", small, "-o", "s.lmap", "--basis", "cpca:3:12", "--precision", "f32", "-q"],
    );
    succeeds(d, &["render", "s.lmap", "--env", "sky.exr", "--rotate", "30", "-o", "all.exr"]);
    succeeds(
        d,
        &["brute", small, "--env", "sky.exr", "--like", "s.lmap", "--rotate", "30", "-o", "b.exr"],
    );
    let (all, brute) = (read_rgb(&d.join("all.exr")), read_rgb(&d.join("b.exr")));
    let err = relative_l2(all.pixels(), brute.pixels());
    assert!(err < 1e-5, "cpca:3:12: {err:e}");
    // The scene: the file is the library's, and fewer terms than components render the transport priority's
    // subset as the library does.
    succeeds(d, &["build", "scene.iai", "-o", "c.lmap", "--basis", "cpca:2:48", "-q"]);
    let write = LmapWriteOptions { codec: Codec::F16, ..LmapWriteOptions::default() };
    let basis = Basis::Pca { grid: PcaGrid::Isocube, n: 4, rank: 48 };
    let pca = relight::PcaOptions { clusters: 2, ..relight::PcaOptions::default() };
    let options = BuildOptions { basis: Some(basis), write, pca, ..BuildOptions::default() };
    assert!(
        std::fs::read(d.join("c.lmap")).unwrap() == library_build(d, "scene.iai", &options),
        "cpca:2:48 is not the library's file"
    );
    let info = succeeds(d, &["info", "c.lmap"]);
    assert!(info.contains("N = 4: 96 of 96 (M = 96 lightmaps)"), "{info}");
    assert!(info.contains("clusters:    2 (clustered PCA"), "{info}");
    // Fewer terms than components: the transport priority's subset, as the library renders it.
    succeeds(d, &["render", "c.lmap", "--env", "sky.exr", "--coeffs", "10", "-o", "c10.exr"]);
    let cli = read_rgb(&d.join("c10.exr")).pixels().to_vec();
    let library = library_frame(&d.join("c.lmap"), &env, 10, Priority::Transport, Sampling::Area);
    assert_same_frame(&cli, &library, "cpca:2:48, 10 terms");

    succeeds(d, &["build", "scene.iai", "-o", "one.lmap", "--basis", "cpca:1:8", "-q"]);
    succeeds(d, &["build", "scene.iai", "-o", "pca8.lmap", "--basis", "pca:8", "-q"]);
    assert!(
        std::fs::read(d.join("one.lmap")).unwrap() == std::fs::read(d.join("pca8.lmap")).unwrap(),
        "cpca:1:8 is not pca:8"
    );
    for (basis, message) in [
        ("cpca:0:4", "cpca:C:K with C ≥ 1"),
        ("cpca:2:0", "cpca:C:K with C ≥ 1"),
        ("cpca:2", "cpca:C:K"),
        ("cpca:4:25", "4 clusters × 25 components"),
        ("cpca:100000:1", "100000 clusters not in"),
    ] {
        fails(d, &["build", "scene.iai", "-o", "bad.lmap", "--basis", basis], &[message]);
        assert!(!d.join("bad.lmap").exists(), "{basis}");
    }
}

/// `relight build --reconstruct` interpolates (rbf) or fits (hsh, ptm) each pixel's reflectance between
/// explicit directions; the `.lmap` records the mode and `relight brute --like` sums the same reconstruction, so
/// a render with every coefficient matches it. Bad modes and too few captures are errors, not panics.
#[test]
fn brute_force_matches_an_interpolating_build() {
    let dir = workspace();
    let d = dir.path();
    let dome: Vec<[f32; 3]> = grid_dirs(&DirectionSource::Isocube { n: 4 })
        .iter()
        .filter(|v| v[2] > 0.05)
        .map(|v| [v[0] as f32, v[1] as f32, v[2] as f32])
        .collect();
    let lights = dome.len();
    write_iai(&d.join("dome.iai"), DirectionSource::Explicit(dome));
    let mut frames = Vec::new();
    for mode in ["rbf", "hsh:2", "ptm", "nearest"] {
        succeeds(
            d,
            &[
                "build",
                "dome.iai",
                "--n",
                "8",
                "--reconstruct",
                mode,
                "--precision",
                "f32",
                "-o",
                "d.lmap",
                "-q",
            ],
        );
        let lmap = iai_io::LmapReader::open(d.join("d.lmap")).unwrap();
        let recorded = lmap.header().metadata.get("reconstruct").cloned();
        assert_eq!(recorded.as_deref(), (mode != "nearest").then_some(mode), "{mode}");
        succeeds(
            d,
            &[
                "render", "d.lmap", "--env", "sky.exr", "--coeffs", "384", "--rotate", "40", "-o",
                "all.exr",
            ],
        );
        succeeds(
            d,
            &[
                "brute", "dome.iai", "--env", "sky.exr", "--like", "d.lmap", "--rotate", "40",
                "-o", "b.exr",
            ],
        );
        succeeds(
            d,
            &[
                "brute",
                "dome.iai",
                "--env",
                "sky.exr",
                "--n",
                "8",
                "--reconstruct",
                mode,
                "--rotate",
                "40",
                "-o",
                "own.exr",
            ],
        );
        let (all, brute) = (read_rgb(&d.join("all.exr")), read_rgb(&d.join("b.exr")));
        let err = relative_l2(all.pixels(), brute.pixels());
        assert!(err < 1e-5, "{mode}: {err:e}");
        assert_eq!(brute.pixels(), read_rgb(&d.join("own.exr")).pixels(), "{mode}");
        frames.push((mode.to_owned(), brute.pixels().to_vec()));
    }
    assert_all_differ(&frames, 1e-4);
    fails(d, &["build", "dome.iai", "--reconstruct", "hsh:9", "-o", "x.lmap"], &["hsh:9", "8"]);
    fails(d, &["build", "dome.iai", "--reconstruct", "cubic", "-o", "x.lmap"], &["cubic"]);
    fails(
        d,
        &["build", "dome.iai", "--reconstruct", "hsh:8", "-o", "x.lmap"],
        &["81 functions", &format!("{lights} captures are too few")],
    );
    assert!(!d.join("x.lmap").exists());
}
