//! `relight view` end to end on a tiny synthetic scene (16×16 RGB, isocube and cube map N = 4, SH of degree 3):
//! the server over HTTP (frames equal `relight render`'s PNG after decoding, bad requests are 4xx with a message
//! and the server goes on, paths outside its page are refused), start-up errors, and the page in a real headless
//! Chromium (drag → the frame changes and equals `relight render` at the rotation the page reports); with
//! `--iai`, brute force equals `relight brute --like` and the error `render --compare-brute` prints.

mod cdp;
mod http;

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use iai_io::{Channels, DirectionSource, EnvLayout, EnvMap, IaiHeader, IaiWriter, Image, Mask};
use serde_json::Value;

fn relight_exe() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_relight"))
}

#[track_caller]
fn succeeds(dir: &Path, args: &[&str]) -> Output {
    let out = Command::new(relight_exe()).args(args).current_dir(dir).output().unwrap();
    assert!(out.status.success(), "relight {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    out
}

const W: u32 = 16;
const H: u32 = 16;
const CAMERA: &str =
    r#"{"model":"pinhole","eye":[0.5,-1.2,1.4],"target":[0.5,0.5,0],"up":[0,0,1],"vfov_deg":45}"#;

/// The top two rows see the sky: background pixels, which show the turned environment.
fn mask() -> Mask {
    Mask::from_fn(W, H, |_, y| y >= 2)
}

/// A diffuse checkered ground with a bump: covered pixels × RGB towards `d`.
fn transport(d: [f64; 3]) -> Vec<f32> {
    let mut out = Vec::new();
    for (x, y) in mask().covered_pixels() {
        let (u, v) = ((x as f64 + 0.5) / W as f64, (y as f64 + 0.5) / H as f64);
        let r2 = (u - 0.5).powi(2) + (v - 0.5).powi(2);
        let n = if r2 < 0.09 {
            let z = (0.09 - r2).sqrt();
            [(u - 0.5) / 0.3, (v - 0.5) / 0.3, z / 0.3]
        } else {
            [0.0, 0.0, 1.0]
        };
        let cos = (n[0] * d[0] + n[1] * d[1] + n[2] * d[2]).max(0.0);
        let albedo = if (x / 4 + y / 4) % 2 == 0 { [0.8, 0.3, 0.2] } else { [0.2, 0.5, 0.9] };
        out.extend(albedo.map(|a| (a * cos / std::f64::consts::PI) as f32));
    }
    out
}

fn write_iai(path: &Path, source: DirectionSource) {
    let dirs: Vec<[f64; 3]> = match source {
        DirectionSource::Isocube { n } => {
            let g = isocube::Isocube::new(n).unwrap();
            g.texel_iter().map(|t| g.texel_center(t).to_array()).collect()
        }
        DirectionSource::Cubemap { n } => {
            let g = cubemap::Cubemap::new(n).unwrap();
            g.texel_iter().map(|t| g.texel_center(t).to_array()).collect()
        }
        DirectionSource::Explicit(_) => unreachable!("the scenes are on grids"),
    };
    let mut header = IaiHeader::new(W, H, Channels::Rgb, iai_io::SampleType::F32, source);
    header.mask = Some(mask());
    header.metadata.insert("camera".into(), CAMERA.into());
    let mut w = IaiWriter::create(path, &header).unwrap();
    for d in dirs {
        w.write_image(&transport(d)).unwrap();
    }
    w.finish().unwrap();
}

/// A sky with a sun at longitude `sun_lon` (radians), as a lat-long EXR.
fn write_env(path: &Path, sun_lon: f64) {
    let sun = [0.6 * sun_lon.cos(), 0.6 * sun_lon.sin(), 0.8];
    let env = EnvMap::from_fn(EnvLayout::LatLong, 128, 64, iai_io::Orientation::IDENTITY, |d| {
        let cos = d[0] * sun[0] + d[1] * sun[1] + d[2] * sun[2];
        let s = if cos > 0.97 { 300.0 } else { 0.0 };
        let sky = 0.2 + 0.8 * d[2].max(0.0);
        [(sky + s) as f32, (sky + 0.9 * s) as f32, (1.2 * sky + 0.7 * s) as f32]
    })
    .unwrap();
    let image = Image::from_pixels(128, 64, 3, env.pixels().to_vec()).unwrap();
    image.write_exr(path, iai_io::picture::ExrPrecision::F32).unwrap();
}

/// The panels of the scene: IsoSW, CSW, SH, and an IsoSW file whose first lightmap's payload is damaged (it
/// opens, and fails only when a frame reads it).
const LMAPS: [&str; 4] = ["iso.lmap", "cube.lmap", "sh.lmap", "damaged.lmap"];
const ENVS: [&str; 2] = ["sky.exr", "dusk.exr"];
/// The `.iai` each panel was built from.
const IAIS: [&str; 4] = ["scene.iai", "cube.iai", "scene.iai", "scene.iai"];

/// A folder with the scene's lightmap sets and two environment maps.
fn workspace() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_iai(&d.join("scene.iai"), DirectionSource::Isocube { n: 4 });
    write_iai(&d.join("cube.iai"), DirectionSource::Cubemap { n: 4 });
    write_env(&d.join("sky.exr"), 0.3);
    write_env(&d.join("dusk.exr"), 2.5);
    succeeds(d, &["build", "scene.iai", "-o", "iso.lmap", "-q"]);
    succeeds(d, &["build", "cube.iai", "-o", "cube.lmap", "-q"]);
    succeeds(d, &["build", "scene.iai", "-o", "sh.lmap", "--basis", "sh:3", "-q"]);
    let mut bytes = std::fs::read(d.join("iso.lmap")).unwrap();
    let entry = *iai_io::LmapReader::from_bytes(&bytes).unwrap().entry(0, 0);
    bytes[entry.offset as usize + entry.len as usize / 2] ^= 0x40;
    std::fs::write(d.join("damaged.lmap"), bytes).unwrap();
    dir
}

/// A running `relight view`, stopped when dropped.
struct Server {
    child: Child,
    /// `127.0.0.1:PORT`.
    addr: String,
    url: String,
    /// Where its stderr goes.
    log: PathBuf,
}

impl Server {
    /// What the server has logged on stderr so far.
    fn log(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap()
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Starts `relight view ARGS` in `dir` and reads the URL it prints; its stderr goes to a log file in `dir`.
fn serve(dir: &Path, args: &[&str]) -> Server {
    static SERVERS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = SERVERS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let log = dir.join(format!("relight-view-{n}.log"));
    let mut child = Command::new(relight_exe())
        .arg("view")
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
    let url = line.trim().to_owned();
    let Some(addr) = url.strip_prefix("http://").and_then(|u| u.strip_suffix('/')) else {
        let _ = child.kill();
        let _ = child.wait();
        panic!(
            "relight view printed {line:?}, not its URL: {}",
            std::fs::read_to_string(&log).unwrap()
        );
    };
    Server { addr: addr.to_owned(), url: url.clone(), child, log }
}

fn serve_scene(dir: &Path) -> Server {
    let mut args: Vec<&str> = LMAPS.to_vec();
    for e in ENVS {
        args.extend(["--env", e]);
    }
    for i in IAIS {
        args.extend(["--iai", i]);
    }
    serve(dir, &args)
}

/// `relight view ARGS` must exit non-zero within the deadline, its stderr holding every one of `needles`.
#[track_caller]
fn fails_to_start(dir: &Path, args: &[&str], needles: &[&str]) {
    let mut child = Command::new(relight_exe())
        .arg("view")
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(30);
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("relight view {args:?} is still running: it should have refused to start");
        }
        std::thread::park_timeout(Duration::from_millis(20));
    };
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!status.success(), "relight view {args:?} should fail");
    assert!(out.stdout.is_empty(), "relight view {args:?} printed a URL");
    for n in needles {
        assert!(stderr.contains(n), "relight view {args:?}: {n:?} not in {stderr}");
    }
}

/// One frame's settings, as the page sends them and as `relight render` takes them.
#[derive(Clone, Copy, Debug)]
struct Settings<'a> {
    panel: usize,
    env: usize,
    rotate: &'a str,
    coeffs: usize,
    select: &'a str,
    sampling: &'a str,
    exposure: &'a str,
}

impl Settings<'_> {
    fn query(&self) -> String {
        format!(
            "/frame.png?panel={}&env={}&rotate={}&coeffs={}&select={}&sampling={}&exposure={}",
            self.panel,
            self.env,
            self.rotate,
            self.coeffs,
            self.select,
            self.sampling,
            self.exposure
        )
    }

    /// The settings of a frame URL the page requested.
    fn from_url(url: &str) -> Settings<'_> {
        let query =
            url.strip_prefix("/frame.png?").unwrap_or_else(|| panic!("not a frame URL: {url}"));
        let value = |key: &str| {
            query
                .split('&')
                .find_map(|kv| kv.strip_prefix(key).and_then(|v| v.strip_prefix('=')))
                .unwrap_or_else(|| panic!("{url}: no {key}"))
        };
        Settings {
            panel: value("panel").parse().unwrap(),
            env: value("env").parse().unwrap(),
            rotate: value("rotate"),
            coeffs: value("coeffs").parse().unwrap(),
            select: value("select"),
            sampling: value("sampling"),
            exposure: value("exposure"),
        }
    }
}

/// Decodes a PNG to 8-bit RGB.
fn decode(png: &[u8]) -> image::RgbImage {
    image::load_from_memory_with_format(png, image::ImageFormat::Png)
        .expect("a PNG frame")
        .to_rgb8()
}

/// The `relight render` arguments of `s`'s panel, map, rotation, count, priority and sampling, then `extra`.
fn render_args(s: &Settings<'_>, extra: &[&str]) -> Vec<String> {
    let coeffs = s.coeffs.to_string();
    let common = [
        "render",
        LMAPS[s.panel],
        "--env",
        ENVS[s.env],
        "--rotate",
        s.rotate,
        "--coeffs",
        &coeffs,
        "--select",
        s.select,
        "--sampling",
        s.sampling,
    ];
    common.iter().chain(extra).map(|a| (*a).to_owned()).collect()
}

/// `relight render` of `s` to a PNG, as bytes.
fn render_png(dir: &Path, s: &Settings<'_>) -> Vec<u8> {
    let out = dir.join("render.png");
    let args = render_args(s, &["--exposure", s.exposure, "-o", out.to_str().unwrap()]);
    succeeds(dir, &args.iter().map(String::as_str).collect::<Vec<_>>());
    std::fs::read(out).unwrap()
}

/// A frame the viewer sent equals `relight render`'s PNG of the same settings, decoded pixel for pixel (and,
/// since both come from one encoder, byte for byte).
#[track_caller]
fn assert_render_equals(dir: &Path, s: &Settings<'_>, png: &[u8]) {
    let want = render_png(dir, s);
    let (got, expected) = (decode(png), decode(&want));
    assert_eq!(got.dimensions(), (W, H), "{s:?}");
    assert!(got == expected, "{s:?}: the viewer's frame is not `relight render`'s");
    assert!(png == want.as_slice(), "{s:?}: the same pixels in other PNG bytes");
}

#[track_caller]
fn frame(server: &Server, s: &Settings<'_>) -> Vec<u8> {
    let reply = http::get(&server.addr, &s.query());
    assert_eq!(reply.status, 200, "{s:?}: {}", reply.text());
    assert_eq!(reply.header("content-type"), Some("image/png"));
    let terms: usize = reply.header("x-relight-terms").expect("terms used").parse().unwrap();
    assert!(terms > 0 && terms <= s.coeffs, "{s:?}: {terms} terms");
    let ms: f64 = reply.header("x-relight-frame-ms").expect("frame time").parse().unwrap();
    assert!(ms > 0.0, "{s:?}: frame time {ms}");
    reply.body
}

const BASE: Settings<'static> = Settings {
    panel: 0,
    env: 0,
    rotate: "0",
    coeffs: 100,
    select: "area",
    sampling: "area",
    exposure: "0",
};

#[test]
fn frames_over_http_equal_relight_render() {
    let dir = workspace();
    let d = dir.path();
    let server = serve_scene(d);
    let page = http::get(&server.addr, "/");
    assert_eq!(page.status, 200);
    assert!(page.text().contains("/view.js"), "{}", page.text());
    assert_eq!(http::get(&server.addr, "/view.js").status, 200);
    assert_eq!(http::get(&server.addr, "/view.css").status, 200);
    let scene: Value = serde_json::from_slice(&http::get(&server.addr, "/api/scene").body).unwrap();
    let labels: Vec<&str> =
        scene["panels"].as_array().unwrap().iter().map(|p| p["label"].as_str().unwrap()).collect();
    assert_eq!(labels, ["IsoSW", "CSW", "SH", "IsoSW"]);
    assert_eq!(scene["envs"][1]["file"], "dusk.exr");

    let mut cases = Vec::new();
    for panel in 0..3 {
        cases.push(Settings { panel, ..BASE });
        cases.push(Settings {
            panel,
            env: 1,
            rotate: "-37.5",
            coeffs: 12,
            select: "magnitude",
            sampling: "point",
            exposure: "1.5",
        });
    }
    cases.push(Settings { rotate: "123.4", select: "transport", exposure: "-0.75", ..BASE });
    // Back to the first settings after others: the cached relighter gives the first frame again.
    cases.push(BASE);
    let mut pngs = Vec::new();
    for s in &cases {
        let png = frame(&server, s);
        assert_render_equals(d, s, &png);
        pngs.push(png);
    }
    assert!(pngs[0] != pngs[1] && pngs[0] != pngs[6], "the settings change the frame");
    assert!(pngs[0] == pngs[7], "the same settings give the same frame");
}

/// `relight brute IAI --like LMAP` of `s`'s environment, rotation, sampling and exposure, to a PNG.
fn brute_png(dir: &Path, s: &Settings<'_>) -> Vec<u8> {
    let out = dir.join("brute.png");
    let args = [
        "brute",
        IAIS[s.panel],
        "--like",
        LMAPS[s.panel],
        "--env",
        ENVS[s.env],
        "--rotate",
        s.rotate,
        "--sampling",
        s.sampling,
        "--exposure",
        s.exposure,
        "-q",
        "-o",
        out.to_str().unwrap(),
    ];
    succeeds(dir, &args);
    std::fs::read(out).unwrap()
}

/// The relative L2 error `relight render --compare-brute IAI` prints for `s`.
fn compare_brute(dir: &Path, s: &Settings<'_>) -> String {
    let args = render_args(s, &["--compare-brute", IAIS[s.panel], "-o", "compared.exr"]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let stderr = String::from_utf8(succeeds(dir, &args).stderr).unwrap();
    let line = stderr.lines().find(|l| l.contains("against brute force")).expect(&stderr);
    line.rsplit(": ").next().unwrap().trim().to_owned()
}

#[test]
fn brute_force_and_its_error_over_http_are_relight_brute_and_compare_brute() {
    let dir = workspace();
    let d = dir.path();
    let server = serve_scene(d);
    for s in [
        Settings { rotate: "30", coeffs: 12, exposure: "0.5", ..BASE },
        Settings { panel: 1, rotate: "200", coeffs: 6, select: "transport", ..BASE },
        Settings { panel: 2, env: 1, rotate: "-75.5", coeffs: 9, sampling: "point", ..BASE },
        Settings { coeffs: 96, ..BASE },
    ] {
        let brute = http::get(&server.addr, &s.query().replace("/frame.png", "/brute.png"));
        assert_eq!(brute.status, 200, "{s:?}: {}", brute.text());
        let want = brute_png(d, &s);
        assert!(decode(&brute.body) == decode(&want), "{s:?}: not `relight brute --like`'s frame");
        assert!(brute.body == want, "{s:?}: the same pixels in other PNG bytes");
        let heat = http::get(&server.addr, &s.query().replace("/frame.png", "/error.png"));
        assert_eq!(heat.status, 200, "{s:?}: {}", heat.text());
        assert_eq!(decode(&heat.body).dimensions(), (W, H));
        let error = heat.header("x-relight-error").expect("the error");
        assert_eq!(error, compare_brute(d, &s), "{s:?}");
        let e: f64 = error.parse().unwrap();
        // All 96 terms differ from brute force by the lightmaps' f16 rounding only.
        if s.coeffs == 96 {
            assert!(e < 1e-3, "all terms: {e}");
        } else {
            assert!(e > 1e-3, "{} terms: {e}", s.coeffs);
        }
    }
    // Without --iai there is no brute force, and the frames are served all the same.
    let frames_only = serve(d, &["iso.lmap", "--env", "sky.exr"]);
    let reply = http::get(&frames_only.addr, &BASE.query().replace("/frame.png", "/brute.png"));
    assert_eq!(reply.status, 404);
    assert!(reply.text().contains("--iai"), "{}", reply.text());
    assert_eq!(http::get(&frames_only.addr, &BASE.query()).status, 200);
}

#[test]
fn bad_requests_and_failing_frames_are_errors_and_the_server_goes_on() {
    let dir = workspace();
    let d = dir.path();
    let server = serve_scene(d);
    let good = BASE.query();
    let bad = [
        ("/frame.png?panel=9&env=0&coeffs=5&select=area&sampling=area&exposure=0", "panel=9"),
        ("/frame.png?panel=0&env=2&coeffs=5&select=area&sampling=area&exposure=0", "env=2"),
        (
            "/frame.png?panel=0&env=0&rotate=abc&coeffs=5&select=area&sampling=area&exposure=0",
            "rotate",
        ),
        (
            "/frame.png?panel=0&env=0&rotate=NaN&coeffs=5&select=area&sampling=area&exposure=0",
            "rotate",
        ),
        ("/frame.png?panel=0&env=0&coeffs=-1&select=area&sampling=area&exposure=0", "coeffs"),
        ("/frame.png?panel=0&env=0&coeffs=5&select=best&sampling=area&exposure=0", "magnitude"),
        (
            "/frame.png?panel=0&env=0&coeffs=5&select=area&sampling=supersample:4&exposure=0",
            "point",
        ),
        ("/frame.png?panel=0&env=0&coeffs=5&select=area&sampling=area&exposure=inf", "exposure"),
        (
            "/frame.png?panel=0&env=0&coeffs=5&select=area&sampling=area",
            "missing parameter exposure",
        ),
        (
            "/frame.png?panel=0&env=0&coeffs=5&select=area&sampling=area&exposure=0&env_path=/etc/passwd",
            "unknown parameter",
        ),
        ("/frame.png?panel=0&env=%ZZ", ""),
    ];
    for (target, needle) in bad {
        let reply = http::get(&server.addr, target);
        assert_eq!(reply.status, 400, "{target}: {}", reply.text());
        assert!(reply.text().contains(needle), "{target}: {needle:?} not in {:?}", reply.text());
        // The server goes on.
        assert_eq!(http::get(&server.addr, &good).status, 200, "after {target}");
    }
    // A frame that fails (a damaged lightmap, found when the frame reads it) is a 500 naming the file, as often
    // as it is asked for, and the other panels still render.
    for _ in 0..2 {
        let reply = http::get(&server.addr, &Settings { panel: 3, ..BASE }.query());
        assert_eq!(reply.status, 500, "{}", reply.text());
        assert!(reply.text().contains("damaged.lmap"), "{}", reply.text());
        let png = frame(&server, &BASE);
        assert_render_equals(d, &BASE, &png);
    }
    assert_eq!(http::request(&server.addr, "POST", &good).status, 405);
    // Each error is logged on stderr with its status.
    let log = server.log();
    for needle in
        ["400: panel=9", "400: unknown parameter", "500: rendering damaged.lmap", "checksum"]
    {
        assert!(log.contains(needle), "{needle:?} not in the log: {log}");
    }
}

#[test]
fn paths_outside_the_page_are_refused() {
    let dir = workspace();
    let d = dir.path();
    std::fs::write(d.join("secret.txt"), "the secret").unwrap();
    let server = serve_scene(d);
    for target in [
        "/../Cargo.toml",
        "/%2e%2e/Cargo.toml",
        "/%2e%2e%2fCargo.toml",
        "/..%2f..%2fCargo.toml",
        "/view.js/../../Cargo.toml",
        "/./secret.txt",
        "/secret.txt",
        "/iso.lmap",
        "/sky.exr",
        "//etc/passwd",
        "/frame.png/../secret.txt",
        "/api/../secret.txt",
        "/index.html",
    ] {
        let reply = http::get(&server.addr, target);
        assert!((400..500).contains(&reply.status), "{target}: {} {}", reply.status, reply.text());
        let text = reply.text();
        assert!(!text.contains("[package]") && !text.contains("the secret"), "{target}: {text}");
    }
    assert_eq!(http::get(&server.addr, "/").status, 200, "the page is still served");
}

/// DNS rebinding: a page of another site whose name resolves to 127.0.0.1 sends its own name as `Host`; the
/// server answers only its own address and `localhost` at its port.
#[test]
fn requests_for_other_hosts_are_refused() {
    let dir = workspace();
    let server = serve_scene(dir.path());
    let port = server.addr.rsplit(':').next().unwrap().to_owned();
    for host in ["evil.example", &format!("evil.example:{port}"), "127.0.0.1:1", ""] {
        for target in ["/", "/api/scene", "/frame.png?panel=0&env=0"] {
            let reply = http::request_as(&server.addr, host, "GET", target);
            assert_eq!(reply.status, 421, "Host {host:?} {target}: {}", reply.text());
            assert!(!reply.text().contains("panels"), "{host:?} {target}");
        }
    }
    for host in [server.addr.clone(), format!("localhost:{port}"), format!("LOCALHOST:{port}")] {
        assert_eq!(http::request_as(&server.addr, &host, "GET", "/").status, 200, "{host}");
    }
}

#[test]
fn bad_files_on_the_command_line_stop_the_command_at_start() {
    let dir = workspace();
    let d = dir.path();
    std::fs::write(d.join("junk.lmap"), b"not a lightmap set").unwrap();
    std::fs::write(d.join("junk.exr"), b"not a picture").unwrap();
    fails_to_start(d, &["missing.lmap", "--env", "sky.exr"], &["missing.lmap"]);
    fails_to_start(d, &["scene.iai", "--env", "sky.exr"], &["scene.iai", "not a lightmap set"]);
    fails_to_start(d, &["iso.lmap", "junk.lmap", "--env", "sky.exr"], &["junk.lmap"]);
    fails_to_start(d, &["iso.lmap", "--env", "sky.exr", "--env", "junk.exr"], &["junk.exr"]);
    fails_to_start(d, &["iso.lmap", "--env", "missing.exr"], &["missing.exr"]);
    fails_to_start(d, &["iso.lmap"], &["--env"]);
    fails_to_start(d, &["iso.lmap", "--env", "sky.exr", "--bind", "example.org"], &["--bind"]);
    fails_to_start(d, &["iso.lmap", "--env", "sky.exr", "--iai", "missing.iai"], &["missing.iai"]);
    let twice = [
        "iso.lmap",
        "sh.lmap",
        "cube.lmap",
        "--env",
        "sky.exr",
        "--iai",
        "scene.iai",
        "--iai",
        "cube.iai",
    ];
    fails_to_start(d, &twice, &["--iai is given 2 times for 3"]);
    // An .iai of another scene (other pixels) than the lightmaps'.
    let other = IaiHeader::new(
        4,
        4,
        Channels::Rgb,
        iai_io::SampleType::F32,
        DirectionSource::Isocube { n: 2 },
    );
    let mut w = IaiWriter::create(d.join("other.iai"), &other).unwrap();
    for _ in 0..24 {
        w.write_image(&[0.5; 48]).unwrap();
    }
    w.finish().unwrap();
    fails_to_start(
        d,
        &["iso.lmap", "--env", "sky.exr", "--iai", "other.iai"],
        &["other.iai", "iso.lmap"],
    );
}

/// What the page reports, for failure messages.
const STATUS: &str = "JSON.stringify({state: window.relightView && window.relightView.state, \
     panels: window.relightView && window.relightView.status(), \
     error: document.getElementById('error').textContent})";

/// The page settled: every panel's last request answered, the good panels (0 to 2) showing it; the damaged
/// one showing it or its error (it fails only when a frame selects its damaged lightmap).
fn settled() -> String {
    "window.relightView !== undefined && window.relightView.loaded() && \
     window.relightView.status().every((p, i) => !p.inflight && (p.status === 'ok' && p.shown === p.requested \
     || i === 3 && p.status === 'error'))"
        .to_owned()
}

/// The PNG bytes panel `i` displays, read back from the page (the blob its image shows).
fn displayed_png(browser: &mut cdp::Browser, i: usize) -> Vec<u8> {
    use base64::Engine;
    let b64 = browser.eval(&format!("window.relightView.frameBytes({i})"));
    base64::engine::general_purpose::STANDARD.decode(b64.as_str().unwrap()).unwrap()
}

/// The frame URL panel `i` displays.
fn shown_url(browser: &mut cdp::Browser, i: usize) -> String {
    browser.eval(&format!("window.relightView.status()[{i}].shown")).as_str().unwrap().to_owned()
}

/// Writes a line that the test harness does not capture.
fn say(line: &str) {
    let _ = writeln!(std::io::stderr(), "{line}");
}

#[test]
fn the_page_in_a_real_browser_turns_the_environment_when_dragged() {
    let Some(chromium) = cdp::find_chromium() else {
        say(
            "SKIPPED: no chromium (set RELIGHT_TEST_CHROMIUM or put chromium on PATH to run the browser test)",
        );
        return;
    };
    let dir = workspace();
    let d = dir.path();
    let server = serve_scene(d);
    let mut browser = cdp::Browser::start(&chromium, 1400, 900);
    browser.navigate(&server.url);
    browser.wait_for(&settled(), STATUS, "the first frames");
    let labels = browser.eval(
        "Array.from(document.querySelectorAll('.panel .label')).map(e => e.textContent).join(' | ')",
    );
    assert_eq!(labels, "IsoSW | CSW | SH | IsoSW");
    // The damaged panel shows its error on the page (its first frame uses every lightmap); the others their
    // statistics.
    let status = browser.eval("window.relightView.status()[3].status");
    assert_eq!(status, "error");
    let error = browser.eval("document.querySelectorAll('.panel-error')[3].textContent");
    assert!(error.as_str().unwrap().contains("damaged.lmap"), "{error}");
    let stats = browser.eval("document.querySelectorAll('.panel .stats')[0].textContent");
    assert!(stats.as_str().unwrap().contains("terms"), "{stats}");
    let before: Vec<Vec<u8>> = (0..3).map(|i| displayed_png(&mut browser, i)).collect();
    for (i, png) in before.iter().enumerate() {
        let url = shown_url(&mut browser, i);
        let s = Settings::from_url(&url);
        assert_eq!(s.rotate, "0", "{url}");
        assert_render_equals(d, &s, png);
    }

    // A drag of 80 pixels to the right on the first frame, in real mouse events.
    let rect = browser.eval(
        "(() => { const r = document.querySelector('img.frame').getBoundingClientRect(); \
         return [r.left + r.width / 2, r.top + r.height / 2]; })()",
    );
    let (x, y) = (rect[0].as_f64().unwrap(), rect[1].as_f64().unwrap());
    browser.mouse("mouseMoved", x, y, false);
    browser.mouse("mousePressed", x, y, true);
    for step in 1..=8 {
        browser.mouse("mouseMoved", x + 10.0 * step as f64, y, true);
    }
    browser.mouse("mouseReleased", x + 80.0, y, false);
    // Half a degree per pixel.
    browser.wait_for(
        "window.relightView.state.rotate === 40",
        STATUS,
        "the rotation after the drag",
    );
    browser.wait_for(
        &format!("{} && window.relightView.status()[0].shown.includes('rotate=40&')", settled()),
        STATUS,
        "the frames after the drag",
    );
    for (i, old) in before.iter().enumerate() {
        let png = displayed_png(&mut browser, i);
        assert!(&png != old, "panel {i}: the drag did not change the frame");
        let url = shown_url(&mut browser, i);
        let s = Settings::from_url(&url);
        assert_eq!(s.rotate, "40", "{url}");
        assert_render_equals(d, &s, &png);
    }

    // A control: M′ = 7 by the number field, the selection by its menu.
    browser.eval(
        "(() => { const c = document.getElementById('coeffs-number'); c.value = '7'; \
         c.dispatchEvent(new Event('change')); const s = document.getElementById('select'); \
         s.value = 'transport'; s.dispatchEvent(new Event('change')); return true; })()",
    );
    browser.wait_for(
        &format!(
            "{} && window.relightView.status()[2].shown.includes('coeffs=7&select=transport')",
            settled()
        ),
        STATUS,
        "the frames after the controls",
    );
    for i in 0..3 {
        let png = displayed_png(&mut browser, i);
        let url = shown_url(&mut browser, i);
        let s = Settings::from_url(&url);
        assert_eq!((s.coeffs, s.select, s.rotate), (7, "transport", "40"), "{url}");
        assert_render_equals(d, &s, &png);
    }

    // Brute force of the still frame, by a real click on the button: each good panel shows the reference and
    // the error `render --compare-brute` prints.
    let button = browser.eval(
        "(() => { const r = document.getElementById('brute').getBoundingClientRect(); \
         return [r.left + r.width / 2, r.top + r.height / 2]; })()",
    );
    let (bx, by) = (button[0].as_f64().unwrap(), button[1].as_f64().unwrap());
    browser.mouse("mouseMoved", bx, by, false);
    browser.mouse("mousePressed", bx, by, true);
    browser.mouse("mouseReleased", bx, by, false);
    browser.wait_for(
        "window.relightView.status().slice(0, 3).every(p => p.reference === 'ok')",
        STATUS,
        "brute force and the error heat maps",
    );
    for i in 0..3 {
        let url = shown_url(&mut browser, i);
        let s = Settings::from_url(&url);
        let shown = browser.eval(&format!("window.relightView.status()[{i}].referenceText"));
        let error = compare_brute(d, &s);
        assert!(shown.as_str().unwrap().contains(&error), "panel {i}: {shown} lacks {error}");
    }
    // Any change hides them: they belong to one frame.
    browser.eval(
        "(() => { const s = document.getElementById('sampling'); s.value = 'point'; \
         s.dispatchEvent(new Event('change')); return true; })()",
    );
    let hidden = browser.eval("window.relightView.status().every(p => p.reference === 'none')");
    assert_eq!(hidden, true);
    drop(server);
}

/// The centre of the element `selector` in the page, in CSS pixels.
fn centre(browser: &mut cdp::Browser, selector: &str) -> (f64, f64) {
    let c = browser.eval(&format!(
        "(() => {{ const r = document.querySelector('{selector}').getBoundingClientRect(); \
         return [r.left + r.width / 2, r.top + r.height / 2]; }})()"
    ));
    (c[0].as_f64().unwrap(), c[1].as_f64().unwrap())
}

/// Writes the README's screenshot: `RELIGHT_VIEW_SCREENSHOT="A.lmap B.lmap --env MAP …"` are the arguments of
/// `relight view`, `RELIGHT_VIEW_SCREENSHOT_OUT` the PNG to write (default `docs/view.png` at the workspace root).
/// With `--iai`, the shot shows brute force and the error heat maps too.
#[test]
#[ignore = "writes the README's screenshot; run with RELIGHT_VIEW_SCREENSHOT=\"A.lmap … --env MAP\" and --ignored"]
fn screenshot() {
    let args = std::env::var("RELIGHT_VIEW_SCREENSHOT").expect("RELIGHT_VIEW_SCREENSHOT");
    let out = std::env::var_os("RELIGHT_VIEW_SCREENSHOT_OUT")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/view.png"));
    let chromium = cdp::find_chromium().expect("no chromium");
    let args: Vec<&str> = args.split_whitespace().collect();
    let brute = args.contains(&"--iai");
    let server = serve(Path::new("."), &args);
    let mut browser = cdp::Browser::start(&chromium, 1280, if brute { 840 } else { 624 });
    browser.navigate(&server.url);
    let ready = "window.relightView !== undefined && window.relightView.loaded() && \
         window.relightView.status().every(p => !p.inflight && p.status === 'ok' && p.shown === p.requested)";
    browser.wait_for(ready, STATUS, "the first frames");
    let (x, y) = centre(&mut browser, "img.frame");
    browser.mouse("mousePressed", x, y, true);
    browser.mouse("mouseMoved", x + 60.0, y, true);
    browser.mouse("mouseReleased", x + 60.0, y, false);
    browser.wait_for(
        &format!("{ready} && window.relightView.status()[0].shown.includes('rotate=30&')"),
        STATUS,
        "the frames after the drag",
    );
    if brute {
        let (x, y) = centre(&mut browser, "#brute");
        browser.mouse("mousePressed", x, y, true);
        browser.mouse("mouseReleased", x, y, false);
        browser.wait_for_within(
            "window.relightView.status().every(p => p.reference === 'ok')",
            STATUS,
            "brute force",
            Duration::from_secs(600),
        );
    }
    let png = browser.screenshot();
    iai_io::write_atomic(&out, &png).unwrap();
    say(&format!("wrote {} ({} bytes)", out.display(), png.len()));
}
