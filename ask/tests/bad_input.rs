//! Bad input over a real socket: malformed HTTP, oversize bodies, answers for a query that
//! is not current, wrong lengths and codes, replayed and concurrent duplicate submissions.
//! Each gets a clear 4xx (or, for a repeat of an applied answer, an acknowledgement), the
//! learner and the journal are unchanged (state, journal bytes), and the server keeps
//! serving.

mod common;
use common::*;
use std::path::Path;

fn snapshot(port: u16, journal: &Path) -> (String, Vec<u8>) {
    let s = state(port);
    (
        format!("{}|{}|{}", s["query"], s["posterior"], s["answered"]),
        std::fs::read(journal).unwrap(),
    )
}

#[test]
fn malformed_requests_and_answers_get_4xx_and_change_nothing() {
    let dir = scratch("bad_input");
    let j = dir.join("j.jsonl");
    let srv = spawn(&["--method", "every", "--seed", "3"], &j);
    let p = srv.port;
    let before = snapshot(p, &j);
    let st = state(p);
    let id = st["query"]["id"].as_u64().unwrap();
    let k = st["query"]["questions"].as_array().unwrap().len();
    assert!(k >= 2, "every-segment query with {k} questions");
    let good = answers_for(&W_TRUE, &st);
    let big = format!(
        "POST /api/answer HTTP/1.1\r\nContent-Length: {}\r\n\r\n",
        1 << 20
    );
    let many_headers = format!("GET / HTTP/1.1\r\n{}\r\n", "X-A: b\r\n".repeat(100));
    let long_head = format!("GET /{} HTTP/1.1\r\n\r\n", "a".repeat(40_000));
    let raw_cases: Vec<(&str, Vec<u8>, u16)> = vec![
        ("garbage", b"hello\r\n\r\n".to_vec(), 400),
        ("no version", b"GET /\r\n\r\n".to_vec(), 400),
        ("bad version", b"GET / FTP/1.0\r\n\r\n".to_vec(), 400),
        (
            "bad header",
            b"GET / HTTP/1.1\r\nnocolon\r\n\r\n".to_vec(),
            400,
        ),
        (
            "bad length",
            b"POST /api/answer HTTP/1.1\r\nContent-Length: x\r\n\r\n".to_vec(),
            400,
        ),
        (
            "two lengths",
            b"POST /api/answer HTTP/1.1\r\nContent-Length: 2\r\nContent-Length: 3\r\n\r\n{}"
                .to_vec(),
            400,
        ),
        (
            "chunked",
            b"POST /api/answer HTTP/1.1\r\nTransfer-Encoding: chunked\r\n\r\n0\r\n\r\n".to_vec(),
            501,
        ),
        (
            "short body",
            b"POST /api/answer HTTP/1.1\r\nContent-Length: 50\r\n\r\n{\"query\":".to_vec(),
            400,
        ),
        ("oversize body", big.into_bytes(), 413),
        ("too many headers", many_headers.into_bytes(), 431),
        ("head too long", long_head.into_bytes(), 431),
        ("closed at once", b"GET / HT".to_vec(), 400),
        ("not UTF-8", b"GET /\xff HTTP/1.1\r\n\r\n".to_vec(), 400),
    ];
    for (name, bytes, want) in raw_cases {
        let (code, body) = raw(p, &bytes);
        assert_eq!(code, want, "{name}: {body}");
        assert!(body.contains("error"), "{name}: {body}");
        assert_eq!(snapshot(p, &j), before, "{name} changed something");
    }
    let wrong_len: Vec<i32> = good.iter().take(k - 1).copied().collect();
    let too_many: Vec<i32> = good.iter().chain(&[1]).copied().collect();
    let mut bad_code = good.clone();
    bad_code[0] = 2;
    let mut equal = good.clone();
    equal[0] = 0;
    let body_cases: Vec<(&str, &str, &str, String, u16)> = vec![
        ("not JSON", "POST", "/api/answer", "{nope".into(), 400),
        (
            "no id",
            "POST",
            "/api/answer",
            r#"{"answers":[1]}"#.into(),
            400,
        ),
        (
            "answers not array",
            "POST",
            "/api/answer",
            format!(r#"{{"query":{id},"answers":1}}"#),
            422,
        ),
        (
            "too few",
            "POST",
            "/api/answer",
            serde_json::json!({"query": id, "answers": wrong_len}).to_string(),
            422,
        ),
        (
            "too many",
            "POST",
            "/api/answer",
            serde_json::json!({"query": id, "answers": too_many}).to_string(),
            422,
        ),
        (
            "code 2",
            "POST",
            "/api/answer",
            serde_json::json!({"query": id, "answers": bad_code}).to_string(),
            422,
        ),
        (
            "about equal without delta",
            "POST",
            "/api/answer",
            serde_json::json!({"query": id, "answers": equal}).to_string(),
            422,
        ),
        (
            "future query",
            "POST",
            "/api/answer",
            serde_json::json!({"query": id + 1, "answers": good}).to_string(),
            409,
        ),
        (
            "past query never asked",
            "POST",
            "/api/answer",
            serde_json::json!({"query": 0, "answers": good}).to_string(),
            409,
        ),
        ("unknown path", "GET", "/nothing", String::new(), 404),
        ("GET answer", "GET", "/api/answer", String::new(), 405),
        ("POST state", "POST", "/api/state", "{}".into(), 405),
    ];
    for (name, m, path, body, want) in body_cases {
        let (code, v) = request(p, m, path, &body);
        assert_eq!(code, want, "{name}: {v}");
        assert!(v["error"].is_string(), "{name}: {v}");
        assert_eq!(snapshot(p, &j), before, "{name} changed something");
    }
    let good_body = serde_json::json!({"query": id, "answers": good}).to_string();
    let headers_cases: Vec<(&str, String, u16)> = vec![
        (
            "text/plain answer (a cross-site form or fetch)",
            format!("POST /api/answer HTTP/1.1\r\nHost: 127.0.0.1:{p}\r\nContent-Type: text/plain\r\nContent-Length: {}\r\n\r\n{good_body}", good_body.len()),
            415,
        ),
        (
            "answer without a content type",
            format!("POST /api/answer HTTP/1.1\r\nContent-Length: {}\r\n\r\n{good_body}", good_body.len()),
            415,
        ),
        (
            "foreign host (DNS rebinding)",
            format!("POST /api/answer HTTP/1.1\r\nHost: evil.example:{p}\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{good_body}", good_body.len()),
            403,
        ),
        (
            "foreign host reading the state",
            "GET /api/state HTTP/1.1\r\nHost: evil.example\r\n\r\n".to_string(),
            403,
        ),
    ];
    for (name, req, want) in headers_cases {
        let (code, body) = raw(p, req.as_bytes());
        assert_eq!(code, want, "{name}: {body}");
        assert_eq!(snapshot(p, &j), before, "{name} changed something");
    }
    let (code, _) = raw(
        p,
        format!("GET / HTTP/1.1\r\nHost: localhost:{p}\r\n\r\n").as_bytes(),
    );
    assert_eq!(code, 200, "localhost is this tool");
    // The server still serves the page and takes a good answer.
    let (code, page) = raw(p, b"GET / HTTP/1.1\r\n\r\n");
    assert_eq!(code, 200);
    assert!(page.contains("<svg id=\"scene\""));
    let (code, v) = post_answer(p, id, &good);
    assert_eq!(code, 200, "{v}");
    assert_eq!(v["applied"], true);
    assert_eq!(v["posterior"]["answers"].as_u64().unwrap() as usize, k);
    // A repeat of the applied answer is acknowledged, not applied again.
    let after = snapshot(p, &j);
    let (code, v) = post_answer(p, id, &good);
    assert_eq!(
        (code, &v["duplicate"], &v["applied"]),
        (200, &serde_json::json!(true), &serde_json::json!(false))
    );
    assert_eq!(snapshot(p, &j), after, "a duplicate changed something");
    // The same query answered differently is refused.
    let mut other = good.clone();
    other[0] = -other[0];
    let (code, v) = post_answer(p, id, &other);
    assert_eq!(code, 409, "{v}");
    assert_eq!(snapshot(p, &j), after);
    let lines = std::fs::read_to_string(&j).unwrap().lines().count();
    assert_eq!(lines, 2, "header + one answer");
}

#[test]
fn concurrent_duplicate_submissions_are_applied_exactly_once() {
    let dir = scratch("concurrent");
    let j = dir.join("j.jsonl");
    let srv = spawn(&["--method", "whole", "--seed", "5"], &j);
    let p = srv.port;
    for round in 0..3 {
        let st = state(p);
        let id = st["query"]["id"].as_u64().unwrap();
        let good = answers_for(&W_TRUE, &st);
        let threads: Vec<_> = (0..8)
            .map(|_| {
                let good = good.clone();
                std::thread::spawn(move || post_answer(p, id, &good))
            })
            .collect();
        let results: Vec<(u16, serde_json::Value)> =
            threads.into_iter().map(|t| t.join().unwrap()).collect();
        let applied = results
            .iter()
            .filter(|(c, v)| *c == 200 && v["applied"] == true)
            .count();
        let dups = results
            .iter()
            .filter(|(c, v)| *c == 200 && v["duplicate"] == true)
            .count();
        assert_eq!((applied, dups), (1, 7), "round {round}: {results:?}");
        let after = state(p);
        assert_eq!(after["posterior"]["answers"].as_u64(), Some(round + 1));
    }
    let text = std::fs::read_to_string(&j).unwrap();
    let ids: Vec<u64> = text
        .lines()
        .skip(1)
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["query"]
                .as_u64()
                .unwrap()
        })
        .collect();
    let mut dedup = ids.clone();
    dedup.dedup();
    assert_eq!((ids.len(), dedup), (3, ids));
}

#[test]
fn a_silent_client_times_out_and_the_server_keeps_serving() {
    let dir = scratch("silent");
    let srv = spawn(&["--method", "whole", "--seed", "4"], &dir.join("j.jsonl"));
    let p = srv.port;
    // A client that connects and sends half a head, then a byte now and then.
    let mut silent = std::net::TcpStream::connect(("127.0.0.1", p)).unwrap();
    std::io::Write::write_all(&mut silent, b"GET / HTTP/1.1\r\n").unwrap();
    let t0 = std::time::Instant::now();
    let mut drip = silent.try_clone().unwrap();
    std::thread::spawn(move || {
        for _ in 0..40 {
            std::thread::sleep(std::time::Duration::from_secs(1));
            if std::io::Write::write_all(&mut drip, b"X").is_err() {
                break;
            }
        }
    });
    let other = std::thread::spawn(move || state(p));
    let st = other.join().unwrap();
    assert_eq!(st["query"]["id"], 1);
    let waited = t0.elapsed();
    assert!(waited < std::time::Duration::from_secs(15), "{waited:?}");
    let mut resp = String::new();
    silent
        .set_read_timeout(Some(std::time::Duration::from_secs(30)))
        .unwrap();
    let _ = std::io::Read::read_to_string(&mut silent, &mut resp);
    assert!(resp.starts_with("HTTP/1.1 408"), "{resp}");
}
