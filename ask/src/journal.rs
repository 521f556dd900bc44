//! The answer journal: JSON Lines, one line per answered query, appended and fsync'd before
//! the page is shown the next query, so a kill loses at most the answer being typed.
//!
//! Line 1 is the header `{"consim_ask":1,"scenario":…,"method":…,"seed":…,"delta":…}`;
//! each further line is an [`Entry`]: `{"query":id,"fingerprint":"hex16","ask":…,
//! "segments":[[start,end],…],"questions":[{"segment":k,"start":s,"end":e,"psi":[…]}],
//! "answers":[+1|-1|0,…],"a":[…],"b":[…],"time_ms":…}` (`a`, `b`: the trajectories' post-step
//! states, so the journal alone shows what was asked). On start an existing journal is
//! replayed line by line; a line that does not parse (corrupt, or truncated by a crash) or
//! that answers another query than the learner asks stops the start with its line number.

use crate::session::{Query, Settings};
use consim_core::learn::{Ask, Method};
use consim_core::reward::Answer;
use consim_core::scenario::Scenario;
use serde_json::{json, Value};
use std::fs::{File, OpenOptions};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

/// Format version of the header.
pub const VERSION: u64 = 1;
/// Largest journal file read on start (bytes).
pub const MAX_BYTES: u64 = 1 << 30;

/// One answered query, as replayed.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// Query id.
    pub query: u64,
    /// Fingerprint of the query ([`crate::session::fnv1a`]).
    pub fingerprint: u64,
    /// The answers, in question order.
    pub answers: Vec<Answer>,
    /// The whole line (for the export).
    pub line: Value,
}

/// Name of an ask.
pub fn ask_name(a: Ask) -> &'static str {
    match a {
        Ask::Whole => "whole",
        Ask::Every => "every",
        Ask::Segment(_) => "segment",
    }
}

/// The header line of `s`.
pub fn header(s: &Settings) -> Value {
    json!({
        "consim_ask": VERSION,
        "scenario": s.scenario.name(),
        "method": s.method.name(),
        "seed": s.seed,
        "delta": s.delta,
    })
}

/// The scenario named `name`.
pub fn scenario_named(name: &str) -> Option<Scenario> {
    Scenario::ALL.into_iter().find(|s| s.name() == name)
}

/// The method named `name`.
pub fn method_named(name: &str) -> Option<Method> {
    Method::ALL.into_iter().find(|m| m.name() == name)
}

/// The journal line of `answers` to `q` at `time_ms` (ms since the Unix epoch).
pub fn entry_line(q: &Query, answers: &[Answer], time_ms: u128) -> Value {
    let questions: Vec<Value> = q
        .questions
        .iter()
        .map(|(s, psi)| json!({"segment": s.index, "start": s.start, "end": s.end, "psi": psi}))
        .collect();
    let segments: Vec<Value> = q.segments.iter().map(|s| json!([s.start, s.end])).collect();
    json!({
        "query": q.id,
        "fingerprint": format!("{:016x}", q.fingerprint),
        "ask": ask_name(q.ask),
        "segments": segments,
        "questions": questions,
        "answers": answers.iter().map(|a| a.code()).collect::<Vec<_>>(),
        "a": q.a,
        "b": q.b,
        "time_ms": time_ms as u64,
    })
}

/// The answers of a JSON array of codes.
///
/// # Errors
/// A message for a non-array or a code other than +1, −1, 0.
pub fn answers_of(v: &Value) -> Result<Vec<Answer>, String> {
    let arr = v.as_array().ok_or("answers must be an array")?;
    arr.iter()
        .map(|c| {
            c.as_i64()
                .and_then(|c| i32::try_from(c).ok())
                .and_then(|c| Answer::from_code(c).ok())
                .ok_or_else(|| format!("answer {c} is not 1, -1 or 0"))
        })
        .collect()
}

fn parse_entry(line: &str) -> Result<Entry, String> {
    let v: Value = serde_json::from_str(line).map_err(|e| format!("not JSON ({e})"))?;
    let query = v["query"].as_u64().ok_or("no query id")?;
    let fingerprint = v["fingerprint"]
        .as_str()
        .and_then(|s| u64::from_str_radix(s, 16).ok())
        .ok_or("no fingerprint")?;
    let answers = answers_of(&v["answers"])?;
    Ok(Entry {
        query,
        fingerprint,
        answers,
        line: v,
    })
}

/// An open journal: the file, appended to.
pub struct Journal {
    file: File,
    path: PathBuf,
}

/// What an existing journal holds.
pub struct Replay {
    /// The entries with their line numbers (1-based).
    pub entries: Vec<(usize, Entry)>,
}

impl Journal {
    /// Opens (creates) the journal at `path` for `s`: an existing non-empty file must start
    /// with the header of `s` and every line must parse; an empty or new file gets the
    /// header (fsync'd).
    ///
    /// # Errors
    /// A message for an unwritable path, a header of other settings, or a corrupt or
    /// truncated line (with its number).
    pub fn open(path: &Path, s: &Settings) -> Result<(Journal, Replay), String> {
        let shown = path.display();
        let mut file = OpenOptions::new()
            .read(true)
            .append(true)
            .create(true)
            .open(path)
            .map_err(|e| format!("journal {shown}: cannot open for writing: {e}"))?;
        let len = file
            .metadata()
            .map_err(|e| format!("journal {shown}: {e}"))?
            .len();
        if len > MAX_BYTES {
            return Err(format!("journal {shown}: larger than {MAX_BYTES} bytes"));
        }
        let mut text = String::new();
        file.read_to_string(&mut text)
            .map_err(|e| format!("journal {shown}: not readable as UTF-8 text: {e}"))?;
        let mut j = Journal {
            file,
            path: path.to_path_buf(),
        };
        let mut entries = Vec::new();
        if text.is_empty() {
            j.append(&header(s))?;
            // A new file: make its directory entry durable too.
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                File::open(dir)
                    .and_then(|d| d.sync_all())
                    .map_err(|e| format!("journal {shown}: cannot sync its directory: {e}"))?;
            }
            return Ok((j, Replay { entries }));
        }
        if !text.ends_with('\n') {
            let n = text.lines().count();
            return Err(format!(
                "journal {shown}: line {n} is truncated (no end of line); refusing to start over it"
            ));
        }
        for (i, line) in text.lines().enumerate() {
            let n = i + 1;
            if n == 1 {
                let h: Value = serde_json::from_str(line)
                    .map_err(|e| format!("journal {shown}: line 1 is not a header ({e})"))?;
                if h != header(s) {
                    return Err(format!(
                        "journal {shown}: line 1 records other settings ({h}); start with those or another journal"
                    ));
                }
                continue;
            }
            let e = parse_entry(line)
                .map_err(|e| format!("journal {shown}: line {n} is corrupt: {e}"))?;
            entries.push((n, e));
        }
        Ok((j, Replay { entries }))
    }

    /// Appends `v` as one line and fsyncs; on failure the file is cut back to its length
    /// before.
    ///
    /// # Errors
    /// A message if the write or the fsync fails.
    pub fn append(&mut self, v: &Value) -> Result<(), String> {
        let shown = self.path.display();
        let before = self
            .file
            .metadata()
            .map_err(|e| format!("journal {shown}: {e}"))?
            .len();
        let mut line = v.to_string();
        line.push('\n');
        let r = self
            .file
            .write_all(line.as_bytes())
            .and_then(|()| self.file.sync_data());
        if let Err(e) = r {
            // Best effort: the answer is refused either way.
            let _ = self.file.set_len(before);
            return Err(format!("journal {shown}: write failed: {e}"));
        }
        Ok(())
    }

    /// The path.
    pub fn path(&self) -> &Path {
        &self.path
    }
}
