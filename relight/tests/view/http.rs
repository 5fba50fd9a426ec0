//! A minimal HTTP/1.1 GET over a socket, byte for byte what the caller writes: the path tests must send paths
//! (`/../Cargo.toml`) that a client library would normalise or refuse before sending.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::Duration;

/// A reply: status code, headers (names lowercase) and body.
pub(crate) struct Reply {
    pub(crate) status: u16,
    pub(crate) headers: Vec<(String, String)>,
    pub(crate) body: Vec<u8>,
}

impl Reply {
    /// The first header called `name` (lowercase).
    pub(crate) fn header(&self, name: &str) -> Option<&str> {
        self.headers.iter().find(|(n, _)| n == name).map(|(_, v)| v.as_str())
    }

    /// The body as text.
    pub(crate) fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }
}

/// Sends `METHOD TARGET HTTP/1.1` to `addr` (`127.0.0.1:PORT`) with `Connection: close` and reads the whole
/// reply (the server sends a Content-Length; the connection's end ends the body).
pub(crate) fn request(addr: &str, method: &str, target: &str) -> Reply {
    request_as(addr, addr, method, target)
}

/// [`request`] with `host` as the `Host` header.
pub(crate) fn request_as(addr: &str, host: &str, method: &str, target: &str) -> Reply {
    let mut s = TcpStream::connect(addr).expect("connecting to the viewer");
    s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    write!(s, "{method} {target} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n").unwrap();
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).expect("reading the viewer's reply");
    let end = raw.windows(4).position(|w| w == b"\r\n\r\n").expect("a reply without a header end");
    let head = String::from_utf8(raw[..end].to_vec()).expect("reply headers are ASCII");
    let mut lines = head.split("\r\n");
    let status_line = lines.next().unwrap();
    let status = status_line.split(' ').nth(1).and_then(|c| c.parse().ok()).expect(status_line);
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(n, v)| (n.trim().to_ascii_lowercase(), v.trim().to_owned()))
        .collect();
    let body = raw[end + 4..].to_vec();
    if let Some(len) = headers.iter().find(|(n, _)| n == "content-length") {
        assert_eq!(len.1.parse::<usize>().unwrap(), body.len(), "{method} {target}: a short body");
    }
    Reply { status, headers, body }
}

/// `GET target`.
pub(crate) fn get(addr: &str, target: &str) -> Reply {
    request(addr, "GET", target)
}
