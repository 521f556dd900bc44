//! A small HTTP/1.1 server side: one request per connection (`Connection: close`), bounded
//! request line, header count, header bytes and body, read and write timeouts. Enough for
//! one person's browser on 127.0.0.1; malformed input gets a 4xx and the connection closed.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

/// Largest request head (request line and headers, bytes).
pub const MAX_HEAD: usize = 16 * 1024;
/// Largest number of header lines.
pub const MAX_HEADERS: usize = 64;
/// Largest request body (bytes).
pub const MAX_BODY: usize = 64 * 1024;
/// Read and write timeout of a connection: the whole request must arrive within it (a slow
/// client cannot hold the serial server longer).
pub const TIMEOUT: Duration = Duration::from_secs(5);

/// Reads into `buf` before `deadline`.
fn read_by(s: &mut TcpStream, buf: &mut [u8], deadline: Instant) -> Result<usize, Response> {
    let left = deadline.saturating_duration_since(Instant::now());
    if left.is_zero() || s.set_read_timeout(Some(left)).is_err() {
        return Err(Response::error(408, "request timed out"));
    }
    s.read(buf)
        .map_err(|_| Response::error(408, "request timed out"))
}

/// A parsed request.
#[derive(Debug)]
pub struct Request {
    /// `GET`, `POST`, ...
    pub method: String,
    /// The path without the query string.
    pub path: String,
    /// The body.
    pub body: Vec<u8>,
    /// The `Host` header, if any.
    pub host: Option<String>,
    /// The `Content-Type` header (lower case, parameters dropped), if any.
    pub content_type: Option<String>,
}

/// A response.
pub struct Response {
    /// Status code.
    pub status: u16,
    /// `Content-Type`.
    pub content_type: &'static str,
    /// Body.
    pub body: Vec<u8>,
}

impl Response {
    /// A JSON response.
    pub fn json(status: u16, v: &serde_json::Value) -> Response {
        Response {
            status,
            content_type: "application/json",
            body: v.to_string().into_bytes(),
        }
    }

    /// A JSON error `{"error": message}`.
    pub fn error(status: u16, message: &str) -> Response {
        Response::json(status, &serde_json::json!({ "error": message }))
    }
}

fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        204 => "No Content",
        400 => "Bad Request",
        404 => "Not Found",
        405 => "Method Not Allowed",
        408 => "Request Timeout",
        409 => "Conflict",
        411 => "Length Required",
        403 => "Forbidden",
        413 => "Payload Too Large",
        415 => "Unsupported Media Type",
        422 => "Unprocessable Entity",
        431 => "Request Header Fields Too Large",
        500 => "Internal Server Error",
        501 => "Not Implemented",
        _ => "Status",
    }
}

/// Reads one request from `s`, or the error response to send.
pub fn read_request(s: &mut TcpStream) -> Result<Request, Response> {
    let deadline = Instant::now() + TIMEOUT;
    let mut head = Vec::with_capacity(1024);
    let mut buf = [0u8; 4096];
    let end = loop {
        if let Some(p) = head.windows(4).position(|w| w == b"\r\n\r\n") {
            break p;
        }
        if head.len() > MAX_HEAD {
            return Err(Response::error(431, "request head too large"));
        }
        match read_by(s, &mut buf, deadline)? {
            0 => return Err(Response::error(400, "connection closed mid-request")),
            n => head.extend_from_slice(buf.get(..n).unwrap_or(&[])),
        }
    };
    let rest = head.split_off(end + 4);
    let text = std::str::from_utf8(head.get(..end).unwrap_or(&[]))
        .map_err(|_| Response::error(400, "request head is not UTF-8"))?;
    let mut lines = text.split("\r\n");
    let first = lines.next().unwrap_or("");
    let parts: Vec<&str> = first.split(' ').collect();
    let [method, target, version] = parts.as_slice() else {
        return Err(Response::error(400, "malformed request line"));
    };
    if !version.starts_with("HTTP/1.") || method.is_empty() || !target.starts_with('/') {
        return Err(Response::error(400, "malformed request line"));
    }
    let mut length: Option<usize> = None;
    let (mut host, mut content_type) = (None, None);
    for (i, line) in lines.enumerate() {
        if i >= MAX_HEADERS {
            return Err(Response::error(431, "too many header lines"));
        }
        let (name, value) = line
            .split_once(':')
            .ok_or_else(|| Response::error(400, "malformed header line"))?;
        let (name, value) = (name.trim().to_ascii_lowercase(), value.trim());
        if name == "content-length" {
            let n: usize = value
                .parse()
                .map_err(|_| Response::error(400, "bad Content-Length"))?;
            if length.is_some_and(|l| l != n) {
                return Err(Response::error(400, "conflicting Content-Length"));
            }
            length = Some(n);
        } else if name == "host" {
            host = Some(value.to_ascii_lowercase());
        } else if name == "content-type" {
            let base = value.split(';').next().unwrap_or("");
            content_type = Some(base.trim().to_ascii_lowercase());
        } else if name == "transfer-encoding" {
            return Err(Response::error(501, "Transfer-Encoding is not supported"));
        }
    }
    let length = length.unwrap_or(0);
    if length > MAX_BODY {
        return Err(Response::error(413, "request body too large"));
    }
    let mut body = rest;
    if body.len() > length {
        return Err(Response::error(400, "more bytes than Content-Length"));
    }
    while body.len() < length {
        let want = (length - body.len()).min(buf.len());
        match read_by(s, buf.get_mut(..want).unwrap_or(&mut []), deadline)? {
            0 => return Err(Response::error(400, "body shorter than Content-Length")),
            n => body.extend_from_slice(buf.get(..n).unwrap_or(&[])),
        }
    }
    let path = target.split('?').next().unwrap_or("").to_string();
    Ok(Request {
        method: method.to_string(),
        path,
        body,
        host,
        content_type,
    })
}

/// Writes `r` to `s` (errors ignored: the client went away).
pub fn write_response(s: &mut TcpStream, r: &Response) {
    let head = format!(
        "HTTP/1.1 {} {}\r\nContent-Type: {}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n",
        r.status,
        reason(r.status),
        r.content_type,
        r.body.len()
    );
    let _ = s
        .write_all(head.as_bytes())
        .and_then(|()| s.write_all(&r.body))
        .and_then(|()| s.flush());
}
