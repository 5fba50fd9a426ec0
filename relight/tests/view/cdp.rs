//! Headless Chromium driven over the Chrome DevTools Protocol (CDP): the browser is started with a temporary
//! profile and `--remote-debugging-port=0`, the port it chose is read from `DevToolsActivePort` in the profile,
//! and commands are JSON messages on its WebSocket (tungstenite), one page session attached in flat mode.
//! Every wait polls with a deadline; nothing sleeps to synchronise.

use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{Value, json};
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

/// How long one CDP command may take, and how long the browser may take to start.
const TIMEOUT: Duration = Duration::from_secs(60);

/// The browser to test with: `RELIGHT_TEST_CHROMIUM`, else `chromium` or `chromium-browser` on `PATH`.
pub(crate) fn find_chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("RELIGHT_TEST_CHROMIUM").filter(|p| !p.is_empty()) {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .flat_map(|dir| ["chromium", "chromium-browser"].map(|name| dir.join(name)))
        .find(|p| p.is_file())
}

/// Whether this process runs as root, where Chromium's sandbox refuses to start (Linux: `/proc/self/status`).
fn is_root() -> bool {
    std::fs::read_to_string("/proc/self/status")
        .map(|s| {
            s.lines().any(|l| l.starts_with("Uid:") && l.split_whitespace().nth(1) == Some("0"))
        })
        .unwrap_or(false)
}

/// A running headless browser with one page attached.
pub(crate) struct Browser {
    child: Child,
    socket: WebSocket<MaybeTlsStream<TcpStream>>,
    session: String,
    next_id: u64,
    _profile: tempfile::TempDir,
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Browser {
    /// Starts `exe` headless with a `width × height` window and attaches to a new blank page.
    pub(crate) fn start(exe: &Path, width: u32, height: u32) -> Browser {
        let profile = tempfile::tempdir().unwrap();
        let mut command = Command::new(exe);
        command.args([
            "--headless=new",
            "--disable-gpu",
            "--no-first-run",
            "--no-default-browser-check",
            "--disable-extensions",
            "--disable-background-networking",
            "--disable-sync",
            "--disable-dev-shm-usage",
            "--mute-audio",
            "--hide-scrollbars",
            "--remote-debugging-port=0",
            "--remote-allow-origins=*",
        ]);
        if is_root() {
            command.arg("--no-sandbox");
        }
        command
            .arg(format!("--user-data-dir={}", profile.path().display()))
            .arg(format!("--window-size={width},{height}"))
            .arg("about:blank")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null());
        let mut child =
            command.spawn().unwrap_or_else(|e| panic!("starting {}: {e}", exe.display()));
        // The browser writes its port and the browser target's path once it listens.
        let port_file = profile.path().join("DevToolsActivePort");
        let deadline = Instant::now() + TIMEOUT;
        let ws_url = loop {
            if let Ok(text) = std::fs::read_to_string(&port_file) {
                let mut lines = text.lines();
                if let (Some(port), Some(path)) = (lines.next(), lines.next()) {
                    break format!("ws://127.0.0.1:{port}{path}");
                }
            }
            if let Ok(Some(status)) = child.try_wait() {
                panic!("{} exited at start: {status}", exe.display());
            }
            assert!(
                Instant::now() < deadline,
                "{} did not start within {TIMEOUT:?}",
                exe.display()
            );
            std::thread::yield_now();
            std::thread::park_timeout(Duration::from_millis(20));
        };
        let (socket, _) = tungstenite::connect(&ws_url).unwrap_or_else(|e| {
            let _ = child.kill();
            panic!("connecting to {ws_url}: {e}")
        });
        if let MaybeTlsStream::Plain(s) = socket.get_ref() {
            s.set_read_timeout(Some(Duration::from_millis(250))).unwrap();
        }
        let mut browser =
            Browser { child, socket, session: String::new(), next_id: 0, _profile: profile };
        let target = browser.call_browser("Target.createTarget", json!({ "url": "about:blank" }));
        let target_id = target["targetId"].as_str().expect("a target id").to_owned();
        let attached = browser.call_browser(
            "Target.attachToTarget",
            json!({ "targetId": target_id, "flatten": true }),
        );
        browser.session = attached["sessionId"].as_str().expect("a session id").to_owned();
        browser.call(
            "Emulation.setDeviceMetricsOverride",
            json!({ "width": width, "height": height, "deviceScaleFactor": 1, "mobile": false }),
        );
        browser
    }

    /// Sends `method` to the page and returns its result.
    pub(crate) fn call(&mut self, method: &str, params: Value) -> Value {
        let session = self.session.clone();
        self.send(method, params, Some(&session))
    }

    fn call_browser(&mut self, method: &str, params: Value) -> Value {
        self.send(method, params, None)
    }

    fn send(&mut self, method: &str, params: Value, session: Option<&str>) -> Value {
        self.next_id += 1;
        let id = self.next_id;
        let mut message = json!({ "id": id, "method": method, "params": params });
        if let Some(s) = session {
            message["sessionId"] = json!(s);
        }
        self.socket.send(Message::text(message.to_string())).expect("sending a CDP command");
        let deadline = Instant::now() + TIMEOUT;
        loop {
            assert!(Instant::now() < deadline, "{method}: no answer within {TIMEOUT:?}");
            let text = match self.socket.read() {
                Ok(Message::Text(t)) => t,
                Ok(_) => continue,
                Err(tungstenite::Error::Io(e))
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    continue;
                }
                Err(e) => panic!("{method}: reading from the browser: {e}"),
            };
            let reply: Value = serde_json::from_str(&text).expect("CDP sends JSON");
            // Events (no id) and other replies are not ours.
            if reply["id"].as_u64() != Some(id) {
                continue;
            }
            if let Some(error) = reply.get("error") {
                panic!("{method}: {error}");
            }
            return reply["result"].clone();
        }
    }

    /// Evaluates `expression` in the page (awaiting a promise) and returns its value.
    pub(crate) fn eval(&mut self, expression: &str) -> Value {
        let r = self.call(
            "Runtime.evaluate",
            json!({ "expression": expression, "returnByValue": true, "awaitPromise": true }),
        );
        if let Some(e) = r.get("exceptionDetails") {
            panic!("{expression}: {e}");
        }
        r["result"]["value"].clone()
    }

    /// Polls `expression` until it is `true`, failing with `what` (and the last `report` value) at the deadline.
    #[track_caller]
    pub(crate) fn wait_for(&mut self, expression: &str, report: &str, what: &str) {
        self.wait_for_within(expression, report, what, TIMEOUT);
    }

    /// [`wait_for`](Browser::wait_for) with another deadline.
    #[track_caller]
    pub(crate) fn wait_for_within(
        &mut self,
        expression: &str,
        report: &str,
        what: &str,
        timeout: Duration,
    ) {
        let deadline = Instant::now() + timeout;
        loop {
            if self.eval(expression) == json!(true) {
                return;
            }
            if Instant::now() >= deadline {
                let state = self.eval(report);
                panic!("{what}: not within {timeout:?}; the page reports {state}");
            }
            std::thread::park_timeout(Duration::from_millis(20));
        }
    }

    /// Loads `url` in the page.
    pub(crate) fn navigate(&mut self, url: &str) {
        self.call("Page.navigate", json!({ "url": url }));
    }

    /// A real mouse event at (x, y) CSS pixels: `type` mouseMoved, mousePressed or mouseReleased, with the left
    /// button held if `held`.
    pub(crate) fn mouse(&mut self, kind: &str, x: f64, y: f64, held: bool) {
        let mut params =
            json!({ "type": kind, "x": x, "y": y, "buttons": if held { 1 } else { 0 } });
        if kind != "mouseMoved" {
            params["button"] = json!("left");
            params["clickCount"] = json!(1);
        } else if held {
            params["button"] = json!("left");
        }
        self.call("Input.dispatchMouseEvent", params);
    }

    /// A PNG screenshot of the page.
    pub(crate) fn screenshot(&mut self) -> Vec<u8> {
        use base64::Engine;
        let shot = self.call("Page.captureScreenshot", json!({ "format": "png" }));
        let data = shot["data"].as_str().expect("screenshot data");
        base64::engine::general_purpose::STANDARD.decode(data).expect("base64 screenshot")
    }
}
