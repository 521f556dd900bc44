//! Nothing lost: kill -9 after five answers and restart on the journal — the sixth query
//! and the posterior equal an uninterrupted run's, bit for bit; a corrupt, truncated or
//! foreign journal line stops the start with its line number; an unwritable journal path
//! is a clear error at start; the export holds the weights and every answer.

mod common;
use common::*;
use serde_json::Value;
use std::path::Path;

const ARGS: [&str; 6] = [
    "--scenario",
    "overtaking",
    "--method",
    "selective",
    "--seed",
    "11",
];

fn answer_n(port: u16, n: usize) {
    for _ in 0..n {
        let st = state(port);
        let id = st["query"]["id"].as_u64().unwrap();
        let (code, v) = post_answer(port, id, &answers_for(&W_TRUE, &st));
        assert_eq!(code, 200, "{v}");
    }
}

fn refused(journal: &Path) -> String {
    match try_spawn(&ARGS, journal) {
        Ok(_) => panic!("started on a bad journal {}", journal.display()),
        Err((code, err)) => {
            assert_ne!(code, 0, "{err}");
            err
        }
    }
}

#[test]
fn kill_after_five_answers_resumes_bit_for_bit() {
    let dir = scratch("kill");
    // Uninterrupted: six queries, five answers.
    let whole = dir.join("whole.jsonl");
    let srv = spawn(&ARGS, &whole);
    answer_n(srv.port, 5);
    let reference = state(srv.port);
    drop(srv);
    // Interrupted: five answers, kill -9, restart.
    let j = dir.join("killed.jsonl");
    let mut srv = spawn(&ARGS, &j);
    answer_n(srv.port, 5);
    let pid = srv.child.id().to_string();
    let st = std::process::Command::new("kill")
        .args(["-9", &pid])
        .status()
        .unwrap();
    assert!(st.success());
    let _ = srv.child.wait();
    drop(srv);
    let srv = spawn(&ARGS, &j);
    let resumed = state(srv.port);
    assert_eq!(resumed["query"]["id"], reference["query"]["id"]);
    assert_eq!(resumed["query"], reference["query"], "sixth query differs");
    assert_eq!(
        resumed["posterior"], reference["posterior"],
        "posterior differs"
    );
    assert_eq!(resumed["answered"], 5);
    // Export: the weights and the five answers.
    let (code, ex) = request(srv.port, "GET", "/export", "");
    assert_eq!(code, 200);
    assert_eq!(ex["posterior"]["mean"], resumed["posterior"]["mean"]);
    let ev = ex["evidence"].as_array().unwrap();
    assert_eq!(ev.len(), 5);
    let journal_lines: Vec<Value> = std::fs::read_to_string(&j)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(ev, &journal_lines);
    for e in ev {
        assert_eq!(
            e["answers"].as_array().unwrap().len(),
            e["questions"].as_array().unwrap().len()
        );
        assert!(e["time_ms"].as_u64().unwrap() > 1_600_000_000_000);
    }
    // The resumed run goes on like the uninterrupted one.
    answer_n(srv.port, 1);
    let srv2 = spawn(&ARGS, &whole);
    answer_n(srv2.port, 1);
    assert_eq!(state(srv.port)["query"], state(srv2.port)["query"]);
}

#[test]
fn bad_journals_refuse_to_start_with_the_line_number() {
    let dir = scratch("bad_journal");
    let good = dir.join("good.jsonl");
    {
        let srv = spawn(&ARGS, &good);
        answer_n(srv.port, 3);
    }
    let text = std::fs::read_to_string(&good).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 4);
    let write = |name: &str, body: String| {
        let p = dir.join(name);
        std::fs::write(&p, body).unwrap();
        p
    };
    // Corrupt line 3.
    let mut l = lines.clone();
    let broken = l[2].replace("\"answers\"", "\"answers\"x");
    l[2] = &broken;
    let p = write("corrupt.jsonl", l.join("\n") + "\n");
    let err = refused(&p);
    assert!(err.contains("line 3") && err.contains("corrupt"), "{err}");
    assert_eq!(
        std::fs::read_to_string(&p).unwrap(),
        l.join("\n") + "\n",
        "journal changed"
    );
    // Truncated last line (a crash mid-write).
    let cut = &text[..text.len() - 20];
    let p = write("truncated.jsonl", cut.to_string());
    let err = refused(&p);
    assert!(err.contains("line 4") && err.contains("truncated"), "{err}");
    // A line whose query is not the one the learner asks (answers swapped between lines).
    let mut l = lines.clone();
    l.swap(2, 3);
    let err = refused(&write("order.jsonl", l.join("\n") + "\n"));
    assert!(err.contains("line 3"), "{err}");
    // A line for a different query (fingerprint changed).
    let mut v: Value = serde_json::from_str(lines[1]).unwrap();
    v["fingerprint"] = Value::String("0123456789abcdef".into());
    let other = v.to_string();
    let mut l = lines.clone();
    l[1] = &other;
    let err = refused(&write("fingerprint.jsonl", l.join("\n") + "\n"));
    assert!(err.contains("line 2") && err.contains("differs"), "{err}");
    // A journal of other settings.
    let err = match try_spawn(&["--method", "every", "--seed", "11"], &good) {
        Ok(_) => panic!("started on a journal of other settings"),
        Err((_, e)) => e,
    };
    assert!(
        err.contains("line 1") && err.contains("other settings"),
        "{err}"
    );
    // The good journal still resumes.
    let srv = spawn(&ARGS, &good);
    assert_eq!(state(srv.port)["answered"], 3);
}

#[test]
fn unwritable_journal_path_is_a_clear_error_at_start() {
    let dir = scratch("unwritable");
    let missing = dir.join("no-such-dir").join("j.jsonl");
    let err = refused(&missing);
    assert!(err.contains("cannot open for writing"), "{err}");
    let err = refused(&dir);
    assert!(err.contains("journal"), "{err}");
    assert!(!missing.exists());
}
