//! `relight view`: a local web server whose page shows relit frames, the environment turned by dragging.
//!
//! The files named on the command line are opened and checked before the server starts (an error there ends the
//! command, as for `render`); the page then chooses among them by index only, so no request names a path. Frames
//! are composed by `render`'s own functions (`render::frame`, `render::check_terms`) on one render thread of their
//! own (`frames`), which keeps a relighter and a prepared environment per (lightmap set, environment, sampling)
//! between requests; the async runtime only parses requests and passes bytes. With `--iai`, brute force and the
//! error heat maps of still frames are made on a second thread (`reference`), so they never hold up a drag. The
//! page (`view/index.html`, `view/view.js`, `view/view.css`) is compiled into the binary; nothing else is
//! served.

mod frames;
mod reference;

use std::collections::HashMap;
use std::io::Write;
use std::net::IpAddr;
use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, bail};
use axum::Router;
use axum::extract::{Query, State};
use axum::http::{HeaderMap, HeaderName, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use clap::{Args, ValueEnum};
use iai_io::EnvMap;
use relight::Sampling;

use super::common::{BackgroundArg, EnvArgs, EnvFormat, open_iai, open_lmap, parse_background};
use super::info::describe_basis;
use super::render::{SelectArg, resolve_background};
use frames::{FrameRequest, Frames, Panel};
use reference::{Kind, References};

/// Show relit frames in a web browser: drag to turn the environment about the up axis.
///
/// Starts a local web server and prints its URL (`http://127.0.0.1:PORT/`) on the first line of standard output;
/// open it in a browser, stop the server with Ctrl-C. The page shows one panel per lightmap set, side by side
/// (e.g. IsoSW | CSW | SH built from the same scene), each labelled with its basis and the time and terms of its
/// last frame; dragging on a frame turns the environment; controls set M′, the selection priority, the sampling,
/// the exposure and the environment (one of the --env maps). Every frame is the PNG `relight render -o
/// frame.png` writes with the same options and --rotate. The files are checked when the command starts; errors
/// later (a bad request, a frame that fails) are shown on the page and logged on stderr, and the server goes
/// on. The server reads only the files named here and serves only its own page: `/`, `/view.js`, `/view.css`,
/// `/api/scene` (the panels and maps, JSON) and `/frame.png` (query keys `panel` and `env`, indices into the
/// LMAP and --env lists, and `rotate`, `coeffs`, `select`, `sampling`, `exposure` as for `render`; the time and
/// terms in its `x-relight-*` headers); with --iai also `/brute.png` and `/error.png` (the same query).
#[derive(Debug, Args)]
pub(crate) struct ViewArgs {
    /// The lightmap sets (.lmap, from `relight build`), one panel each, left to right.
    #[arg(required = true, value_name = "LMAP")]
    lmaps: Vec<PathBuf>,
    /// An environment map the page offers (repeat for several; the page chooses among these only): OpenEXR
    /// (.exr), Radiance (.hdr), PFM or PNG, linear radiance. The first is shown first.
    #[arg(long = "env", required = true, value_name = "MAP")]
    envs: Vec<PathBuf>,
    /// The maps' layout [default: detected from each map's aspect ratio: 2:1 latlong, 1:1 probe, 4:3 or 3:4
    /// cross].
    #[arg(long, value_enum, value_name = "FORMAT")]
    env_format: Option<EnvFormat>,
    /// Reject negative samples in the maps instead of replacing them by 0.
    #[arg(long)]
    strict_env: bool,
    /// What pixels outside the scene show: env, black or R,G,B, as for `render` [default: env if the file has
    /// a camera, else black].
    #[arg(long, value_parser = parse_background, value_name = "BACKGROUND")]
    background: Option<BackgroundArg>,
    /// The term budget M′ the page starts with.
    #[arg(long, default_value_t = 100, value_name = "M'")]
    coeffs: usize,
    /// The selection priority the page starts with: area, magnitude or transport (as for `render`).
    #[arg(long, value_enum, default_value_t = SelectArg::Area)]
    select: SelectArg,
    /// The sampling the page starts with: area or point (as for `render`).
    #[arg(long, value_enum, default_value_t = SamplingArg::Area)]
    sampling: SamplingArg,
    /// The exposure in stops the page starts with.
    #[arg(long, default_value_t = 0.0, value_name = "EV", allow_negative_numbers = true)]
    exposure: f32,
    /// The address to listen on. The default is reachable from this machine only; the server has no
    /// authentication, so think twice before binding another.
    #[arg(long, default_value = "127.0.0.1", value_name = "ADDRESS")]
    bind: IpAddr,
    /// The port to listen on (0: any free port; the printed URL tells which).
    #[arg(long, default_value_t = 0)]
    port: u16,
    /// The .iai the lightmaps were built from: once for every panel, or once per panel in their order. The page
    /// then offers, for a still frame, brute force on each panel's grid (what `relight brute --like PANEL.lmap`
    /// writes) and a heat map of the panel's error against it, with the relative L2 error `render
    /// --compare-brute` prints. Brute force reads every reference image.
    #[arg(long, value_name = "SCENE.iai")]
    iai: Vec<PathBuf>,
}

/// The samplings the page offers (`render --sampling` also takes `supersample:S`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, ValueEnum)]
pub(crate) enum SamplingArg {
    Area,
    Point,
}

impl From<SamplingArg> for Sampling {
    fn from(s: SamplingArg) -> Sampling {
        match s {
            SamplingArg::Area => Sampling::Area,
            SamplingArg::Point => Sampling::Point,
        }
    }
}

/// The page, compiled into the binary: the only files the server sends.
const ASSETS: [(&str, &str, &str); 3] = [
    ("/", "text/html; charset=utf-8", include_str!("view/index.html")),
    ("/view.js", "text/javascript; charset=utf-8", include_str!("view/view.js")),
    ("/view.css", "text/css; charset=utf-8", include_str!("view/view.css")),
];

/// What the request handlers share.
struct Shared {
    /// The reply of `/api/scene`: the panels, the environments and the starting controls.
    scene: String,
    /// How many panels and environments there are (request indices are checked against them).
    panels: usize,
    envs: usize,
    /// The render thread.
    frames: Frames,
    /// The brute-force thread (`--iai`).
    references: Option<References>,
}

/// The short name of a basis on a panel: the paper's method names.
fn basis_label(basis: iai_io::Basis) -> &'static str {
    match basis {
        iai_io::Basis::IsoHaar { .. } => "IsoSW",
        iai_io::Basis::CubeHaar { .. } => "CSW",
        iai_io::Basis::OctaHaar { .. } => "OctaSW",
        iai_io::Basis::HealpixHaar { .. } => "HpxSW",
        iai_io::Basis::Sh { .. } => "SH",
        iai_io::Basis::Pca { .. } => "PCA",
    }
}

fn name_of(path: &std::path::Path) -> String {
    path.file_name().unwrap_or(path.as_os_str()).to_string_lossy().into_owned()
}

fn value_name(v: impl ValueEnum) -> String {
    v.to_possible_value().map(|v| v.get_name().to_owned()).unwrap_or_default()
}

pub(crate) fn run(a: &ViewArgs) -> anyhow::Result<()> {
    if !a.exposure.is_finite() {
        bail!("--exposure {} is not a finite number of stops", a.exposure);
    }
    let mut panels = Vec::with_capacity(a.lmaps.len());
    let mut described = Vec::with_capacity(a.lmaps.len());
    for (index, path) in a.lmaps.iter().enumerate() {
        let is_lmap = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("lmap"));
        if !is_lmap {
            bail!(
                "{}: not a lightmap set (expected a .lmap file from `relight build`)",
                path.display()
            );
        }
        let lmap = open_lmap(path)?;
        let flat = resolve_background(&lmap, a.background)?;
        let h = lmap.header();
        described.push(serde_json::json!({
            "index": index,
            "file": name_of(path),
            "label": basis_label(h.basis),
            "basis": describe_basis(h.basis),
            "lightmaps": lmap.lightmap_count(),
            "width": h.width,
            "height": h.height,
        }));
        panels.push(Panel { lmap, flat });
    }
    let mut envs = Vec::with_capacity(a.envs.len());
    for path in &a.envs {
        let args =
            EnvArgs { env: path.clone(), env_format: a.env_format, strict_env: a.strict_env };
        envs.push(args.read()?);
    }
    let first = FrameRequest {
        panel: 0,
        env: 0,
        rotate_deg: 0.0,
        coeffs: a.coeffs,
        select: a.select,
        sampling: a.sampling,
        exposure: a.exposure,
    };
    let (panel_count, env_count) = (panels.len(), envs.len());
    let (panels, envs): (Arc<[Panel]>, Arc<[EnvMap]>) = (panels.into(), envs.into());
    let references = match a.iai.len() {
        0 => None,
        n if n == 1 || n == panel_count => {
            let scenes = (0..panel_count)
                .map(|p| {
                    let path = &a.iai[p.min(n - 1)];
                    Ok((path.clone(), open_iai(path, iai_io::ReadOptions::DEFAULT_BUFFER_BYTES)?))
                })
                .collect::<anyhow::Result<Vec<_>>>()?;
            let panels = Arc::clone(&panels);
            Some(References::start(scenes, panels, Arc::clone(&envs), a.background)?)
        }
        n => bail!(
            "--iai is given {n} times for {panel_count} lightmap sets: give it once, or once per set"
        ),
    };
    // Every panel under every map is prepared (and so checked) before the server starts.
    let frames = Frames::start(panels, envs, first)?;
    let scene = serde_json::json!({
        "panels": described,
        "envs": a.envs.iter().enumerate().map(|(index, p)| serde_json::json!({
            "index": index,
            "file": name_of(p),
        })).collect::<Vec<_>>(),
        "defaults": {
            "coeffs": a.coeffs,
            "select": value_name(a.select),
            "sampling": value_name(a.sampling),
            "exposure": a.exposure,
        },
        "brute": references.is_some(),
    })
    .to_string();
    let shared =
        Arc::new(Shared { scene, panels: panel_count, envs: env_count, frames, references });

    let listener = std::net::TcpListener::bind((a.bind, a.port))
        .with_context(|| format!("listening on {}:{}", a.bind, a.port))?;
    listener.set_nonblocking(true).context("setting up the listening socket")?;
    let address = listener.local_addr().context("the listening socket's address")?;
    let url = match address {
        std::net::SocketAddr::V6(v6) => format!("http://[{}]:{}/", v6.ip(), v6.port()),
        std::net::SocketAddr::V4(v4) => format!("http://{v4}/"),
    };
    let mut stdout = std::io::stdout().lock();
    writeln!(stdout, "{url}").and_then(|()| stdout.flush()).context("writing the URL")?;
    drop(stdout);
    if !a.bind.is_loopback() {
        eprintln!(
            "warning: listening on {} is reachable from other machines; the server has no authentication",
            a.bind
        );
    }
    eprintln!(
        "relight view: {panel_count} panel(s), {env_count} environment map(s) at {url} (Ctrl-C stops the server)"
    );

    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_io()
        .build()
        .context("starting the server's runtime")?;
    runtime.block_on(async move {
        let listener = tokio::net::TcpListener::from_std(listener)
            .context("setting up the listening socket")?;
        let hosts = Arc::new(allowed_hosts(address));
        let app = router(shared).layer(axum::middleware::from_fn_with_state(hosts, check_host));
        axum::serve(listener, app).await.context("serving")
    })
}

/// The `Host` values a request may carry: on a loopback address, the address and `localhost` at the port (a
/// page of another site that rebinds its own name to 127.0.0.1 sends its own name, and is refused, so it cannot
/// read frames); on any other address, `None` (every name of the machine is legitimate there; that bind warns
/// that the server has no authentication).
fn allowed_hosts(address: std::net::SocketAddr) -> Option<Vec<String>> {
    if !address.ip().is_loopback() {
        return None;
    }
    let port = address.port();
    let own = match address {
        std::net::SocketAddr::V6(v6) => format!("[{}]:{port}", v6.ip()),
        std::net::SocketAddr::V4(v4) => v4.to_string(),
    };
    Some(vec![own, format!("localhost:{port}")])
}

/// Refuses (421 Misdirected Request) a request whose `Host` is not one of `allowed` ([`allowed_hosts`]).
async fn check_host(
    State(allowed): State<Arc<Option<Vec<String>>>>,
    request: axum::extract::Request,
    next: axum::middleware::Next,
) -> Response {
    if let Some(allowed) = allowed.as_ref() {
        let host = request.headers().get(header::HOST).and_then(|h| h.to_str().ok());
        if !host.is_some_and(|h| allowed.iter().any(|a| a.eq_ignore_ascii_case(h))) {
            return error_reply(
                StatusCode::MISDIRECTED_REQUEST,
                format!(
                    "Host {:?} is not this server (expected one of {allowed:?}): refused, so that pages of other \
                     sites cannot read frames",
                    host.unwrap_or("")
                ),
            );
        }
    }
    next.run(request).await
}

/// The routes: the page's three files, the scene description and the frames; everything else is 404.
fn router(shared: Arc<Shared>) -> Router {
    let mut router = Router::new();
    for (path, content_type, body) in ASSETS {
        router = router.route(path, get(move || async move { asset(content_type, body) }));
    }
    router
        .route("/api/scene", get(scene))
        .route("/frame.png", get(frame_png))
        .route("/brute.png", get(brute_png))
        .route("/error.png", get(error_png))
        .fallback(not_found)
        .with_state(shared)
}

/// The headers every reply carries: no sniffing of content types, and the page may load only its own files.
fn common_headers(content_type: &'static str) -> HeaderMap {
    let mut h = HeaderMap::new();
    h.insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
    h.insert(header::X_CONTENT_TYPE_OPTIONS, HeaderValue::from_static("nosniff"));
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    h.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static("default-src 'self'; img-src 'self' blob: data:"),
    );
    h
}

fn asset(content_type: &'static str, body: &'static str) -> Response {
    (common_headers(content_type), body).into_response()
}

async fn scene(State(shared): State<Arc<Shared>>) -> Response {
    (common_headers("application/json"), shared.scene.clone()).into_response()
}

/// A plain-text error reply, logged on stderr.
fn error_reply(status: StatusCode, message: String) -> Response {
    eprintln!("relight view: {}: {message}", status.as_u16());
    (status, common_headers("text/plain; charset=utf-8"), message).into_response()
}

async fn not_found(uri: axum::http::Uri) -> Response {
    error_reply(
        StatusCode::NOT_FOUND,
        format!("{}: not found (the viewer serves only its own page)", uri.path()),
    )
}

/// `/frame.png?panel=P&env=E&rotate=DEG&coeffs=M&select=S&sampling=S&exposure=EV`: the PNG frame, with its
/// statistics in `x-relight-*` headers.
async fn frame_png(
    State(shared): State<Arc<Shared>>,
    Query(query): Query<HashMap<String, String>>,
) -> Response {
    let request = match FrameRequest::parse(&query, shared.panels, shared.envs) {
        Ok(r) => r,
        Err(message) => return error_reply(StatusCode::BAD_REQUEST, message),
    };
    let frame = match shared.frames.render(request).await {
        Ok(frame) => frame,
        Err(message) => return error_reply(StatusCode::INTERNAL_SERVER_ERROR, message),
    };
    let mut headers = common_headers("image/png");
    let ms = |d: std::time::Duration| format!("{:.3}", d.as_secs_f64() * 1e3);
    let mut stat = |name: &'static str, value: String| {
        // Header values are visible ASCII; anything else in a note (a path) becomes '?'.
        let value: String =
            value.chars().map(|c| if c.is_ascii_graphic() || c == ' ' { c } else { '?' }).collect();
        if let Ok(v) = HeaderValue::from_str(&value) {
            headers.insert(HeaderName::from_static(name), v);
        }
    };
    stat("x-relight-terms", frame.terms.to_string());
    stat("x-relight-lightmaps", frame.lightmaps.to_string());
    stat("x-relight-frame-ms", ms(frame.timings.total()));
    stat("x-relight-projection-ms", ms(frame.timings.projection));
    stat("x-relight-selection-ms", ms(frame.timings.selection));
    stat("x-relight-render-ms", ms(frame.timings.render));
    stat("x-relight-encode-ms", ms(frame.encode));
    if let Some(note) = frame.note {
        stat("x-relight-note", note);
    }
    (StatusCode::OK, headers, frame.png).into_response()
}

/// `/brute.png?…` (the query of `/frame.png`): the brute-force frame of `relight brute --like PANEL.lmap`.
async fn brute_png(
    State(shared): State<Arc<Shared>>,
    Query(query): Query<HashMap<String, String>>,
) -> Response {
    reference_png(&shared, &query, Kind::Brute).await
}

/// `/error.png?…` (the query of `/frame.png`): the heat map of the frame's error against brute force, the relative
/// L2 error in `x-relight-error`.
async fn error_png(
    State(shared): State<Arc<Shared>>,
    Query(query): Query<HashMap<String, String>>,
) -> Response {
    reference_png(&shared, &query, Kind::Error).await
}

async fn reference_png(shared: &Shared, query: &HashMap<String, String>, kind: Kind) -> Response {
    let Some(references) = &shared.references else {
        return error_reply(
            StatusCode::NOT_FOUND,
            "brute force needs the scene's .iai: start relight view with --iai SCENE.iai"
                .to_owned(),
        );
    };
    let request = match FrameRequest::parse(query, shared.panels, shared.envs) {
        Ok(r) => r,
        Err(message) => return error_reply(StatusCode::BAD_REQUEST, message),
    };
    let reply = match references.answer(kind, request).await {
        Ok(reply) => reply,
        Err(message) => return error_reply(StatusCode::INTERNAL_SERVER_ERROR, message),
    };
    let mut headers = common_headers("image/png");
    let ms = format!("{:.3}", reply.brute.as_secs_f64() * 1e3);
    if let Ok(v) = HeaderValue::from_str(&ms) {
        headers.insert(HeaderName::from_static("x-relight-brute-ms"), v);
    }
    if let Some(error) = reply.error
        && let Ok(v) = HeaderValue::from_str(&format!("{error:.4e}"))
    {
        headers.insert(HeaderName::from_static("x-relight-error"), v);
    }
    (StatusCode::OK, headers, reply.png).into_response()
}
