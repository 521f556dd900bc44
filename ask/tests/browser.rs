//! The page in a real headless browser (Debian's `chromium` driven by `chromedriver` over the
//! W3C WebDriver HTTP API, a small client below): loads the page, checks that both
//! trajectories and every segment are drawn (SVG elements counted against the served query),
//! answers ten every-segment queries for the hidden `W_TRUE` — five by clicking, five by
//! keys — and checks that the posterior mean moved towards `W_TRUE` (cosine up); then the
//! selective page (only the asked segment highlighted) and the whole page with "about
//! equal" (`--delta`), answered by keys. Saves a screenshot under the target directory.
//!
//! Skipped with a loud message when chromium or chromedriver is missing, unless
//! `CONSIM_REQUIRE_BROWSER` is set (scripts/test.sh sets it after scripts/setup.sh).

mod common;
use common::*;
use serde_json::{json, Value};
use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const ELEMENT: &str = "element-6066-11e4-a52e-4f735466cecf";

fn on_path(name: &str) -> Option<std::path::PathBuf> {
    std::env::var_os("PATH").and_then(|p| {
        std::env::split_paths(&p)
            .map(|d| d.join(name))
            .find(|f| f.is_file())
    })
}

fn http(port: u16, method: &str, path: &str, body: &Value) -> Value {
    let body = if method == "GET" {
        String::new()
    } else {
        body.to_string()
    };
    let mut s = TcpStream::connect(("127.0.0.1", port)).expect("connect chromedriver");
    s.set_read_timeout(Some(Duration::from_secs(120))).unwrap();
    let req = format!(
        "{method} {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    );
    s.write_all(req.as_bytes()).unwrap();
    // chromedriver keeps the connection open: read the head, then Content-Length bytes.
    let mut resp = Vec::new();
    let mut buf = [0u8; 65536];
    let head_end = loop {
        if let Some(p) = resp.windows(4).position(|w| w == b"\r\n\r\n") {
            break p + 4;
        }
        let n = s.read(&mut buf).expect("chromedriver response");
        assert!(n > 0, "chromedriver closed the connection");
        resp.extend_from_slice(&buf[..n]);
    };
    let head = String::from_utf8_lossy(&resp[..head_end]).to_ascii_lowercase();
    let length: usize = head
        .lines()
        .find_map(|l| l.strip_prefix("content-length:"))
        .map(|v| v.trim().parse().expect("Content-Length"))
        .expect("chromedriver response without Content-Length");
    while resp.len() < head_end + length {
        let n = s.read(&mut buf).expect("chromedriver body");
        assert!(n > 0, "chromedriver closed the connection mid-body");
        resp.extend_from_slice(&buf[..n]);
    }
    let body = String::from_utf8_lossy(&resp[head_end..head_end + length]).to_string();
    let v: Value = serde_json::from_str(&body).unwrap_or_else(|e| panic!("{e}: {body}"));
    assert!(
        v["value"]["error"].is_null(),
        "WebDriver {method} {path}: {}",
        v["value"]
    );
    v["value"].clone()
}

struct Driver {
    child: Child,
    port: u16,
    session: String,
}

impl Drop for Driver {
    fn drop(&mut self) {
        if !self.session.is_empty() {
            let s = format!("/session/{}", self.session);
            let _ = std::panic::catch_unwind(|| http(self.port, "DELETE", &s, &json!({})));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Driver {
    fn start(chromium: &std::path::Path, chromedriver: &std::path::Path) -> Driver {
        let port = TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let child = Command::new(chromedriver)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("spawn chromedriver");
        let mut d = Driver {
            child,
            port,
            session: String::new(),
        };
        let t0 = Instant::now();
        while TcpStream::connect(("127.0.0.1", port)).is_err() {
            assert!(
                t0.elapsed() < Duration::from_secs(30),
                "chromedriver did not start"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
        let profile = scratch("browser-profile");
        let caps = json!({"capabilities": {"alwaysMatch": {
            "browserName": "chrome",
            "goog:chromeOptions": {
                "binary": chromium.to_str().unwrap(),
                "args": ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                         "--no-first-run", "--disable-background-networking",
                         "--disable-component-update", "--disable-sync",
                         "--window-size=1100,1000",
                         format!("--user-data-dir={}", profile.display())]
            }
        }}});
        let v = http(port, "POST", "/session", &caps);
        d.session = v["sessionId"].as_str().expect("session id").to_string();
        d
    }

    fn cmd(&self, method: &str, path: &str, body: Value) -> Value {
        http(
            self.port,
            method,
            &format!("/session/{}{path}", self.session),
            &body,
        )
    }

    fn js(&self, script: &str) -> Value {
        self.cmd(
            "POST",
            "/execute/sync",
            json!({"script": script, "args": []}),
        )
    }

    fn click(&self, css: &str) {
        let e = self.cmd(
            "POST",
            "/element",
            json!({"using": "css selector", "value": css}),
        );
        let id = e[ELEMENT].as_str().expect("element id").to_string();
        self.cmd("POST", &format!("/element/{id}/click"), json!({}));
    }

    fn key(&self, k: &str) {
        self.cmd(
            "POST",
            "/actions",
            json!({"actions": [{"type": "key", "id": "keyboard", "actions": [
                {"type": "keyDown", "value": k}, {"type": "keyUp", "value": k}]}]}),
        );
    }

    fn wait_query(&self, id: u64) {
        let t0 = Instant::now();
        loop {
            let shown = self.js("return document.body.dataset.query || ''");
            if shown.as_str() == Some(id.to_string().as_str()) {
                return;
            }
            assert!(
                t0.elapsed() < Duration::from_secs(60),
                "page never showed query {id} (shows {shown})"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

fn decode_base64(s: &str) -> Vec<u8> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        _ => 63,
    };
    let bytes: Vec<u8> = s
        .bytes()
        .filter(|c| *c != b'=' && !c.is_ascii_whitespace())
        .collect();
    let mut out = Vec::with_capacity(bytes.len() * 3 / 4);
    for chunk in bytes.chunks(4) {
        let mut n = 0u32;
        for (i, c) in chunk.iter().enumerate() {
            n |= u32::from(val(*c)) << (18 - 6 * i);
        }
        out.extend(n.to_be_bytes()[1..chunk.len()].iter());
    }
    out
}

/// Checks the drawn SVG against the served query.
fn check_drawing(d: &Driver, st: &Value) {
    let q = &st["query"];
    let n_a = q["a"].as_array().unwrap().len();
    let n_b = q["b"].as_array().unwrap().len();
    let segs = q["segments"].as_array().unwrap();
    let counts = d.js(
        "const s = document.getElementById('scene');
         const pts = e => e ? e.getAttribute('points').trim().split(/\\s+/).length : 0;
         return {traj: s.querySelectorAll('polyline.traj').length,
                 a: pts(s.querySelector('polyline.traj-a')), b: pts(s.querySelector('polyline.traj-b')),
                 segments: s.querySelectorAll('g.segment').length,
                 labels: Array.from(s.querySelectorAll('g.segment text')).map(t => t.textContent),
                 asked: s.querySelectorAll('g.segment.asked').length,
                 faint: s.querySelectorAll('g.segment.faint').length,
                 borders: s.querySelectorAll('polyline.border').length,
                 lanes: s.querySelectorAll('polyline.lane').length, edges: s.querySelectorAll('polyline.lane-edge').length,
                 cars: s.querySelectorAll('#cars rect').length,
                 id: window.consim.state.query.id}",
    );
    assert_eq!(counts["traj"], 2, "{counts}");
    assert_eq!(counts["a"].as_u64().unwrap() as usize, n_a, "{counts}");
    assert_eq!(counts["b"].as_u64().unwrap() as usize, n_b, "{counts}");
    assert_eq!(
        counts["segments"].as_u64().unwrap() as usize,
        segs.len(),
        "{counts}"
    );
    let labels: Vec<String> = (1..=segs.len()).map(|k| k.to_string()).collect();
    assert_eq!(counts["labels"], json!(labels), "{counts}");
    assert_eq!(
        counts["borders"].as_u64().unwrap() as usize,
        st["road"]["borders"].as_array().unwrap().len()
    );
    assert_eq!(
        counts["lanes"].as_u64().unwrap() as usize,
        st["road"]["lanes"].as_array().unwrap().len()
    );
    assert_eq!(
        counts["edges"].as_u64().unwrap() as usize,
        2 * st["road"]["lanes"].as_array().unwrap().len()
    );
    assert_eq!(counts["cars"], 3);
    assert_eq!(counts["id"], q["id"]);
    let asked = q["questions"].as_array().unwrap().len();
    assert_eq!(
        counts["asked"].as_u64().unwrap() as usize,
        asked.min(segs.len()),
        "{counts}"
    );
    if q["ask"] == "segment" {
        assert_eq!(
            counts["faint"].as_u64().unwrap() as usize,
            segs.len() - 1,
            "{counts}"
        );
    } else {
        assert_eq!(counts["faint"], 0, "{counts}");
    }
}

#[test]
fn a_person_answers_ten_queries_in_chromium() {
    let (Some(chromium), Some(chromedriver)) = (on_path("chromium"), on_path("chromedriver"))
    else {
        if std::env::var_os("CONSIM_REQUIRE_BROWSER").is_some() {
            panic!("CONSIM_REQUIRE_BROWSER is set but chromium or chromedriver is missing (scripts/setup.sh installs them)");
        }
        // Written to the process's stderr directly, so the test harness does not capture it.
        let _ = writeln!(
            std::io::stderr(),
            "\n\n!!!!! SKIPPED: the browser test needs chromium and chromedriver (apt-get install chromium chromium-driver, or scripts/setup.sh) !!!!!\n\n"
        );
        return;
    };
    let dir = scratch("browser");
    let srv = spawn(
        &[
            "--scenario",
            "overtaking",
            "--method",
            "every",
            "--seed",
            "2",
        ],
        &dir.join("every.jsonl"),
    );
    let d = Driver::start(&chromium, &chromedriver);
    d.cmd(
        "POST",
        "/url",
        json!({"url": format!("http://127.0.0.1:{}/", srv.port)}),
    );
    d.wait_query(1);
    let prior = state(srv.port);
    let cos0 = cosine(&f32s(&prior["posterior"]["mean"]), &W_TRUE);
    // Play/pause moves the cars.
    let where_a = "return document.getElementById('car-a').getAttribute('transform')";
    let t0 = d.js(where_a);
    d.click("#play");
    std::thread::sleep(Duration::from_millis(600));
    d.click("#play");
    let t1 = d.js(where_a);
    assert_ne!(t0, t1, "the replay did not move car A");
    let mut given = 0u64;
    for i in 0..10 {
        let st = state(srv.port);
        check_drawing(&d, &st);
        let id = st["query"]["id"].as_u64().unwrap();
        let ans = answers_for(&W_TRUE, &st);
        if i < 5 {
            for (j, a) in ans.iter().enumerate() {
                d.click(&format!("#q-{j}-{}", if *a == 1 { "a" } else { "b" }));
            }
            d.click("#submit");
        } else {
            for a in &ans {
                d.key(if *a == 1 { "a" } else { "b" });
            }
            d.key("\u{E007}");
        }
        given += ans.len() as u64;
        let after = state(srv.port);
        let next = after["query"]["id"].as_u64().unwrap();
        assert!(next > id, "query {id} was not answered");
        d.wait_query(next);
        assert_eq!(after["posterior"]["answers"].as_u64(), Some(given));
    }
    let st = state(srv.port);
    let page = d.js("return window.consim.state.posterior.mean");
    assert_eq!(page, st["posterior"]["mean"], "the page shows another mean");
    let shown = d.js("return document.getElementById('count').textContent");
    assert_eq!(shown, json!(given.to_string()));
    let bars = d.js("return document.querySelectorAll('#bars .bar').length");
    assert_eq!(bars, 5);
    let cos10 = cosine(&f32s(&st["posterior"]["mean"]), &W_TRUE);
    eprintln!("cos(mean, w_true): prior {cos0:.3}, after 10 queries ({given} answers) {cos10:.3}");
    assert!(
        cos10 > cos0 + 0.3 && cos10 > 0.6,
        "mean did not move towards w_true: {cos0} -> {cos10}"
    );
    let journal = std::fs::read_to_string(dir.join("every.jsonl")).unwrap();
    assert_eq!(journal.lines().count(), 11, "header + ten answers");
    d.js("window.scrollTo(0, 0); return 0");
    let png = decode_base64(d.cmd("GET", "/screenshot", json!({})).as_str().unwrap());
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let shot = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("consim-ask-browser.png");
    std::fs::write(&shot, &png).unwrap();
    eprintln!("screenshot: {}", shot.display());

    // Selective: only the asked segment is highlighted; answered by a key.
    let sel = spawn(
        &["--method", "selective", "--seed", "2"],
        &dir.join("selective.jsonl"),
    );
    d.cmd(
        "POST",
        "/url",
        json!({"url": format!("http://127.0.0.1:{}/", sel.port)}),
    );
    d.wait_query(1);
    let st = state(sel.port);
    check_drawing(&d, &st);
    let ans = answers_for(&W_TRUE, &st);
    d.key(if ans[0] == 1 { "a" } else { "b" });
    let next = state(sel.port);
    assert_eq!(next["posterior"]["answers"], 1);
    d.wait_query(next["query"]["id"].as_u64().unwrap());

    // Whole pair with "about equal": the button exists, the key E answers 0.
    let whole = spawn(
        &["--method", "whole", "--seed", "2", "--delta", "0.5"],
        &dir.join("whole.jsonl"),
    );
    d.cmd(
        "POST",
        "/url",
        json!({"url": format!("http://127.0.0.1:{}/", whole.port)}),
    );
    d.wait_query(1);
    check_drawing(&d, &state(whole.port));
    let buttons =
        d.js("return Array.from(document.querySelectorAll('#controls button')).map(b => b.id)");
    assert_eq!(buttons, json!(["ans-a", "ans-b", "ans-e"]));
    d.key("e");
    let next = state(whole.port);
    assert_eq!(next["posterior"]["answers"], 1);
    d.wait_query(next["query"]["id"].as_u64().unwrap());
    let line = std::fs::read_to_string(dir.join("whole.jsonl")).unwrap();
    let entry: Value = serde_json::from_str(line.lines().nth(1).unwrap()).unwrap();
    assert_eq!(entry["answers"], json!([0]));
}
