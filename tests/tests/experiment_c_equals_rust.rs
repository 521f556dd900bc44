//! The C program `examples_c/consim_demo.c` (driving the loop through the C ABI) and the Rust
//! loop `core/examples/experiment/active.rs` (the Rust API) print the same curves, bit for
//! bit, for the same seed and configuration (issue 7: the C ABI adds nothing, loses nothing).
//!
//! Builds libconsim (release) and consim_demo with `make -C examples_c lib build/consim_demo`.
#[path = "../../core/examples/experiment/active.rs"]
mod active;

use consim_core::query::Acquisition;
use consim_core::scenario::Scenario;
use consim_core::segment::PairMode;
use std::path::PathBuf;
use std::process::Command;

/// The built consim_demo (shared by both tests: `consim_tests::consim_demo`).
fn demo() -> PathBuf {
    consim_tests::consim_demo()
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
    use Acquisition::{InformationGain as Ig, VolumeRemoval as Vr};
    use PairMode::{Joint, ThesisRule};
    // (scenario, seed, acquisition, segmentation, synthesised queries, iterations, samples,
    // user's myopic discount γ)
    let cases = [
        (
            Scenario::Overtaking,
            5u64,
            Ig,
            Joint,
            false,
            10usize,
            96usize,
            1.0f32,
        ),
        (Scenario::Roundabout, 2, Vr, ThesisRule, false, 10, 96, 1.0),
        (Scenario::Merge, 11, Ig, ThesisRule, false, 10, 96, 1.0),
        (Scenario::FourLanes, 3, Ig, Joint, false, 8, 96, 0.97),
        (Scenario::Overtaking, 7, Ig, Joint, true, 3, 64, 1.0),
        (Scenario::Overtaking, 8, Ig, Joint, true, 2, 64, 0.97),
        (Scenario::Intersection, 4, Vr, ThesisRule, true, 2, 64, 1.0),
    ];
    for (sc, seed, acq, mode, synth, iters, samples, gamma) in cases {
        let name = sc.name();
        let cfg = active::RunConfig {
            scenario: sc,
            seed,
            iterations: iters,
            samples,
            candidates: 8,
            acquisition: acq,
            mode,
            synth,
            user_gamma: gamma,
            selective_pair: active::SelectivePair::JointInformation,
            model: active::Model::Summing,
            model_queries: true,
            model_samples: active::GRID_SAMPLES,
            exact_samples: 0,
            teacher: active::Teacher::default(),
        };
        let acq_s = if acq == Vr { "vr" } else { "ig" };
        let mode_s = if mode == Joint { "joint" } else { "thesis" };
        let out = Command::new(&bin)
            .args(["--bits", "--scenario", name, "--seed", &seed.to_string()])
            .args([
                "--iterations",
                &iters.to_string(),
                "--samples",
                &samples.to_string(),
            ])
            .args([
                "--candidates",
                "8",
                "--acquisition",
                acq_s,
                "--segmentation",
                mode_s,
            ])
            .args(["--queries", if synth { "synth" } else { "candidates" }])
            .args(["--user-gamma", &format!("{gamma}")])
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
        assert_eq!(c.len(), 3 * (iters + 1), "{name}: iterations × 3 methods");
        assert_eq!(c, r, "{name} (synth {synth}): C and Rust curves differ");
        // The curves are not trivially equal: m moves.
        assert_ne!(
            c[0].split(' ').nth(2),
            c[3 * iters].split(' ').nth(2),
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
    let bad: [&[&str]; 9] = [
        &["--scenario", "highway"],
        &["--user-gamma", "0"],
        &["--user-gamma", "1.5"],
        &["--user-gamma", "nan"],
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
