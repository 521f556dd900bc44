//! Shared by the integration tests: spawn the real binary, talk HTTP over a real socket,
//! answer like a scripted person.
#![allow(dead_code)]

use serde_json::Value;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// A running `consim-ask`, killed when dropped.
pub struct Server {
    pub child: Child,
    pub port: u16,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Starts the binary with `args` and `--journal journal --port 0`; returns it once it has
/// printed its URL, or its exit output if it refused to start.
pub fn try_spawn(args: &[&str], journal: &Path) -> Result<Server, (i32, String)> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_consim-ask"))
        .args(args)
        .arg("--journal")
        .arg(journal)
        .args(["--port", "0"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn consim-ask");
    let mut out = BufReader::new(child.stdout.take().expect("stdout"));
    let mut line = String::new();
    let _ = out.read_line(&mut line);
    if let Some(rest) = line.split("http://127.0.0.1:").nth(1) {
        let port = rest.split('/').next().unwrap().parse().unwrap();
        return Ok(Server { child, port });
    }
    let status = child.wait().expect("wait");
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    Err((status.code().unwrap_or(-1), err))
}

pub fn spawn(args: &[&str], journal: &Path) -> Server {
    match try_spawn(args, journal) {
        Ok(s) => s,
        Err((code, err)) => panic!("consim-ask refused to start ({code}): {err}"),
    }
}

/// Sends raw bytes, returns the status code and the body.
pub fn raw(port: u16, bytes: &[u8]) -> (u16, String) {
    let mut s = TcpStream::connect(("127.0.0.1", port)).expect("connect");
    s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    let _ = s.write_all(bytes);
    let _ = s.shutdown(std::net::Shutdown::Write);
    let mut resp = Vec::new();
    let _ = s.read_to_end(&mut resp);
    let text = String::from_utf8_lossy(&resp).to_string();
    let status = text
        .split(' ')
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let body = text.split("\r\n\r\n").nth(1).unwrap_or("").to_string();
    (status, body)
}

pub fn request(port: u16, method: &str, path: &str, body: &str) -> (u16, Value) {
    let req = format!(
        "{method} {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    );
    let (status, text) = raw(port, req.as_bytes());
    let v = serde_json::from_str(&text).unwrap_or(Value::Null);
    (status, v)
}

pub fn state(port: u16) -> Value {
    let (s, v) = request(port, "GET", "/api/state", "");
    assert_eq!(s, 200, "{v}");
    v
}

pub fn post_answer(port: u16, query: u64, answers: &[i32]) -> (u16, Value) {
    let body = serde_json::json!({"query": query, "answers": answers}).to_string();
    request(port, "POST", "/api/answer", &body)
}

pub fn f32s(v: &Value) -> Vec<f32> {
    v.as_array()
        .expect("array")
        .iter()
        .flat_map(|x| match x {
            Value::Array(r) => r.iter().map(|y| y.as_f64().unwrap() as f32).collect(),
            _ => vec![x.as_f64().unwrap() as f32],
        })
        .collect()
}

/// The scripted person: prefers the side with the larger `w·ψ` (A on ties).
pub fn scripted(w: &[f32], psi: &[f32]) -> i32 {
    let z: f32 = w.iter().zip(psi).map(|(a, b)| a * b).sum();
    if z >= 0.0 {
        1
    } else {
        -1
    }
}

/// The scripted answers to the open query of `state`.
pub fn answers_for(w: &[f32], state: &Value) -> Vec<i32> {
    state["query"]["questions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|q| scripted(w, &f32s(&q["psi"])))
        .collect()
}

pub fn cosine(a: &[f32], b: &[f32]) -> f32 {
    let dot: f32 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    let n = |v: &[f32]| v.iter().map(|x| x * x).sum::<f32>().sqrt();
    dot / (n(a) * n(b))
}

/// A fresh scratch directory under the target dir.
pub fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("consim-ask")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The hidden weights of the scripted person (border, lane, speed, heading, collision).
pub const W_TRUE: [f32; 5] = [-0.4, 0.6, -0.65, 0.15, -0.15];
