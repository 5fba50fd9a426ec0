//! End-to-end tests of the `relight` command on a tiny synthetic scene (16×16 RGB, isocube and cube map
//! N = 4): every subcommand, snapshots of `--help` and `info`, and bad input (missing, corrupt and wrong files,
//! bad options), which must exit non-zero with a message naming the file and write nothing.

use std::path::Path;
use std::process::{Command, Output};

use expect_test::{ExpectFile, expect, expect_file};
use iai_io::{
    Channels, DirectionSource, EnvLayout, EnvMap, IaiHeader, IaiWriter, Image, Mask, Orientation,
    SampleType,
};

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

#[test]
fn every_selection_sampling_precision_and_output_format_works() {
    let dir = workspace();
    let d = dir.path();
    for precision in ["f32", "f16", "q8"] {
        let lmap = format!("{precision}.lmap");
        succeeds(
            d,
            &[
                "build",
                "scene.iai",
                "-o",
                &lmap,
                "--precision",
                precision,
                "--threshold",
                "0.01",
                "-q",
            ],
        );
        for select in ["area", "magnitude", "transport"] {
            for sampling in ["area", "point", "supersample:2"] {
                succeeds(
                    d,
                    &[
                        "render",
                        &lmap,
                        "--env",
                        "sky.exr",
                        "--select",
                        select,
                        "--sampling",
                        sampling,
                        "-o",
                        "x.exr",
                    ],
                );
            }
        }
    }
    for out in ["x.png", "x.hdr", "x.pfm"] {
        succeeds(d, &["render", "f16.lmap", "--env", "sky.exr", "--exposure", "-2", "-o", out]);
        assert!(d.join(out).exists(), "{out}");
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
    assert_eq!(read_rgb(&d.join("flat.exr")).pixel(0, 0), [0.1, 0.2, 0.3]);
    // Spherical harmonics of degree 3 (16 terms).
    succeeds(d, &["build", "scene.iai", "-o", "sh.lmap", "--basis", "sh:3", "-q"]);
    succeeds(d, &["render", "sh.lmap", "--env", "sky.exr", "--coeffs", "16", "-o", "sh.exr"]);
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
        &["isohaar, cubehaar or sh:ORDER"],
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
