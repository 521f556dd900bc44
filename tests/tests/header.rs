//! The committed C header must equal what cbindgen generates from the ffi crate now.
//! Regenerate with `scripts/gen-header.sh` (sets CONSIM_BLESS=1).

use consim_tests::workspace_root;

fn generate() -> String {
    let root = workspace_root();
    let ffi = root.join("ffi");
    let config =
        cbindgen::Config::from_file(ffi.join("cbindgen.toml")).expect("cbindgen.toml parses");
    let mut out = Vec::new();
    cbindgen::Builder::new()
        .with_crate(&ffi)
        .with_config(config)
        .generate()
        .expect("cbindgen generates the header")
        .write(&mut out);
    String::from_utf8(out).expect("header is UTF-8")
}

#[test]
fn committed_header_matches_generated() {
    let generated = generate();
    let path = workspace_root().join("include").join("consim.h");
    if std::env::var_os("CONSIM_BLESS").is_some() {
        std::fs::write(&path, &generated).expect("write include/consim.h");
        return;
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "include/consim.h is out of date with the ffi crate: run scripts/gen-header.sh and commit"
    );
}

#[test]
fn header_version_macros_match_cargo() {
    let header = std::fs::read_to_string(workspace_root().join("include/consim.h")).unwrap();
    let pkg = env!("CARGO_PKG_VERSION");
    let mut parts = pkg.split('.');
    for name in ["MAJOR", "MINOR", "PATCH"] {
        let want = parts.next().unwrap();
        let line = format!("#define CONSIM_VERSION_{name} {want}");
        assert!(header.contains(&line), "header lacks `{line}`");
    }
    let abi = format!(
        "#define CONSIM_ABI_VERSION {}",
        consim::version::CONSIM_ABI_VERSION
    );
    assert!(header.contains(&abi));
}

/// The exported function declarations of the header: (line index, name). C++ helpers of the
/// footprint macros (`constexpr` functions) and preprocessor lines are not exports.
fn declarations(lines: &[&str]) -> Vec<(usize, String)> {
    let mut found = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let t = line.trim_start();
        let is_decl = t.contains("consim_")
            && t.contains('(')
            && !t.starts_with('*')
            && !t.starts_with("/*")
            && !t.starts_with("#")
            && !t.starts_with("//")
            && !t.starts_with("constexpr");
        if !is_decl {
            continue;
        }
        // Find the function name: the identifier right before the first '('.
        let before = &t[..t.find('(').unwrap()];
        let name = before
            .rsplit(|c: char| !(c.is_alphanumeric() || c == '_'))
            .next()
            .unwrap();
        if name.starts_with("consim_") {
            found.push((i, name.to_string()));
        }
    }
    found
}

#[test]
fn every_exported_function_is_documented_and_named_by_the_scheme() {
    let header = std::fs::read_to_string(workspace_root().join("include/consim.h")).unwrap();
    let lines: Vec<&str> = header.lines().collect();
    let decls = declarations(&lines);
    for (i, name) in &decls {
        assert!(
            name.split('_').count() >= 3
                || name == "consim_version"
                || name == "consim_abi_version",
            "{name} does not follow consim_<object>_<verb>"
        );
        // The line above the declaration (skipping the CONSIM_MUST_USE line) closes a doc comment.
        let mut j = *i;
        while j > 0 && lines[j - 1].trim() == "CONSIM_MUST_USE" {
            j -= 1;
        }
        assert!(
            j > 0 && lines[j - 1].trim_end().ends_with("*/"),
            "{name} has no doc comment"
        );
    }
    assert!(decls.len() >= 10, "found only {} functions", decls.len());
}

/// Issue 18: every function that returns a value (a status, a size, a static string) carries
/// CONSIM_MUST_USE (cbindgen's `[fn] prefix`), on its own line above or in front of the
/// declaration; a function returning nothing must not (C++17 warns on `[[nodiscard]] void`).
#[test]
fn every_function_returning_a_value_is_must_use() {
    let header = std::fs::read_to_string(workspace_root().join("include/consim.h")).unwrap();
    let lines: Vec<&str> = header.lines().collect();
    let decls = declarations(&lines);
    let mut statuses = 0;
    for (i, name) in &decls {
        let line = lines[*i].trim_start();
        let marked = line.starts_with("CONSIM_MUST_USE ")
            || (*i > 0 && lines[*i - 1].trim() == "CONSIM_MUST_USE");
        let returns_nothing = line
            .trim_start_matches("CONSIM_MUST_USE ")
            .starts_with("void consim_");
        assert!(
            marked != returns_nothing,
            "{name}: CONSIM_MUST_USE {} but it returns {}",
            if marked { "present" } else { "missing" },
            if returns_nothing {
                "nothing"
            } else {
                "a value"
            }
        );
        statuses += usize::from(line.contains("consim_status_t consim_"));
    }
    assert!(
        statuses >= 10,
        "found only {statuses} status-returning functions"
    );
}

/// The doc comment of every function declared in the header, by function name.
fn function_docs(header: &str) -> std::collections::HashMap<String, String> {
    let mut docs = std::collections::HashMap::new();
    let mut rest = header;
    while let Some(start) = rest.find("/**") {
        let Some(len) = rest[start..].find("*/") else {
            break;
        };
        let doc = &rest[start..start + len];
        let after = &rest[start + len + 2..];
        // The declaration that follows: up to its first '(' (a function) or ';' / '#'.
        let decl_end = after.find(['(', ';', '#', '{']).unwrap_or(after.len());
        if after[decl_end..].starts_with('(') {
            let name = after[..decl_end]
                .split_whitespace()
                .last()
                .unwrap_or("")
                .trim_start_matches('*');
            if name.starts_with("consim_") {
                docs.insert(name.to_string(), doc.to_string());
            }
        }
        rest = after;
    }
    docs
}

/// Whether the comment of `function` lists `status`, itself or through the functions its
/// errors paragraph refers to ("Errors: as `consim_x`, plus ...", "those of `consim_x`").
fn listed(
    docs: &std::collections::HashMap<String, String>,
    function: &str,
    status: &str,
    depth: usize,
) -> bool {
    let Some(doc) = docs.get(function) else {
        return false;
    };
    let errors = doc.find("Errors").map_or("", |i| &doc[i..]);
    let errors = errors.split("# Safety").next().unwrap_or("");
    if errors.contains(status) || doc.contains(status) {
        return true;
    }
    depth < 4
        && errors
            .split('`')
            .skip(1)
            .step_by(2)
            .filter(|r| r.starts_with("consim_") && *r != function)
            .any(|r| listed(docs, r, status, depth + 1))
}

/// Issue 14 item 6: every status that `docs/robustness.md` (generated by
/// `tests/tests/robustness.rs` from the calls it makes) records for an entry point is listed
/// in that function's comment in `include/consim.h`.
#[test]
fn header_comments_list_every_status_the_robustness_table_observes() {
    let root = workspace_root();
    let header = std::fs::read_to_string(root.join("include/consim.h")).unwrap();
    let table = std::fs::read_to_string(root.join("docs/robustness.md")).unwrap();
    let docs = function_docs(&header);
    assert!(
        docs.len() > 50,
        "parsed only {} function comments",
        docs.len()
    );
    let mut rows = 0;
    let mut missing = vec![];
    for line in table.lines().filter(|l| l.starts_with("| `consim_")) {
        let cells: Vec<&str> = line
            .split('|')
            .map(|c| c.trim().trim_matches('`'))
            .collect();
        let (function, status) = (cells[1], cells[3]);
        assert!(status.starts_with("CONSIM_STATUS_"), "{line}");
        rows += 1;
        assert!(
            docs.contains_key(function),
            "{function}: no comment in the header"
        );
        if !listed(&docs, function, status, 0) {
            missing.push(format!("{function}: {status} ({})", cells[2]));
        }
    }
    assert!(rows >= 60, "read only {rows} rows of docs/robustness.md");
    missing.sort();
    missing.dedup();
    assert!(
        missing.is_empty(),
        "statuses observed but not in the header comment:\n{}",
        missing.join("\n")
    );
}
