//! The C program `examples_c/consim_demo.c` (driving the loop through the C ABI) and the Rust
//! loop `core/examples/experiment/active.rs` (the Rust API) print the same curves, bit for
//! bit, for the same seed and configuration (issue 7: the C ABI adds nothing, loses nothing).
//!
//! Builds libconsim (release) and consim_demo with `make -C examples_c lib build/consim_demo`.
#[path = "../../core/examples/experiment/active.rs"]
mod active;

use consim_core::query::Acquisition;
use consim_core::segment::PairMode;
use consim_core::sim::Scenario;
use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn demo() -> PathBuf {
    let st = Command::new("make")
        .args(["-s", "-C", "examples_c", "lib", "build/consim_demo"])
        .current_dir(root())
        .status()
        .expect("make runs");
    assert!(st.success(), "building consim_demo failed");
    root().join("examples_c/build/consim_demo")
}

fn rust_lines(cfg: &active::RunConfig) -> Vec<String> {
    let curves = active::run(cfg, |_| {}).expect("rust loop runs");
    let mut out = vec![];
    for it in 0..=cfg.iterations {
        for (m, c) in active::METHODS.iter().zip(&curves) {
            out.push(active::bits_line(it, *m, &c[it]));
        }
    }
    out
}

#[test]
fn c_program_equals_rust_loop_bit_for_bit() {
    let bin = demo();
    let cases = [
        (
            Scenario::Overtaking,
            "overtaking",
            5u64,
            Acquisition::InformationGain,
            "ig",
            PairMode::Joint,
            "joint",
        ),
        (
            Scenario::Roundabout,
            "roundabout",
            2u64,
            Acquisition::VolumeRemoval,
            "vr",
            PairMode::ThesisRule,
            "thesis",
        ),
        (
            Scenario::Merge,
            "merge",
            11u64,
            Acquisition::InformationGain,
            "ig",
            PairMode::ThesisRule,
            "thesis",
        ),
    ];
    for (sc, name, seed, acq, acq_s, mode, mode_s) in cases {
        let cfg = active::RunConfig {
            scenario: sc,
            seed,
            iterations: 10,
            samples: 96,
            candidates: 8,
            acquisition: acq,
            mode,
            synth: false,
        };
        let out = Command::new(&bin)
            .args([
                "--bits",
                "--scenario",
                name,
                "--seed",
                &seed.to_string(),
                "--iterations",
                "10",
            ])
            .args([
                "--samples",
                "96",
                "--candidates",
                "8",
                "--acquisition",
                acq_s,
                "--segmentation",
                mode_s,
            ])
            .output()
            .expect("consim_demo runs");
        assert!(
            out.status.success(),
            "consim_demo failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let c: Vec<String> = String::from_utf8_lossy(&out.stdout)
            .lines()
            .map(str::to_string)
            .collect();
        let r = rust_lines(&cfg);
        assert_eq!(c.len(), 33, "{name}: 11 iterations × 3 methods");
        assert_eq!(c, r, "{name}: C and Rust curves differ");
        // The curves are not trivially equal: m moves.
        assert_ne!(
            c[0].split(' ').nth(2),
            c[30].split(' ').nth(2),
            "{name}: m did not change"
        );
    }
}

#[test]
fn c_program_rejects_bad_input_without_partial_files() {
    let bin = demo();
    let dir = std::env::temp_dir().join(format!("consim_demo_bad_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let missing = dir.join("no/such/folder/out.csv");
    let bad: [&[&str]; 6] = [
        &["--scenario", "highway"],
        &["--iterations", "-3"],
        &["--samples", "abc"],
        &["--candidates"],
        &["--acquisition", "random"],
        &["--csv", missing.to_str().unwrap()],
    ];
    for args in bad {
        let out = Command::new(&bin).args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("consim_demo:"), "{args:?}: message {err}");
        assert!(out.stdout.is_empty(), "{args:?}: printed results");
    }
    assert!(!missing.exists());
    // A good run writes the CSV (and no temporary file remains).
    let csv = dir.join("ok.csv");
    let out = Command::new(&bin)
        .args(["--iterations", "2", "--csv", csv.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 1 + 3 * 3);
    assert!(!dir.join("ok.csv.tmp").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
