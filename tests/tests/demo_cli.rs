//! The command line of `examples_c/consim_demo` (issue 14 item 7, issue 17 item 5): `--csv`
//! writes safely (exclusive temporary file in the target's folder, non-regular targets and
//! `""` refused before anything runs or prints), integer options are plain decimal digits,
//! `--seeds N` prints the means of N single-seed runs with one CSV per seed, `--help` shows
//! the defaults the program really uses and what `scripts/run.sh` overrides, and no progress
//! line goes to a stderr that is not a terminal.
use std::fs;
use std::os::unix::fs::{symlink, FileTypeExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(consim_tests::consim_demo())
        .args(args)
        .output()
        .expect("consim_demo runs")
}

/// A fresh scratch folder for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("consim_demo_{name}_{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Names in `dir` other than `keep`.
fn others(dir: &Path, keep: &[&str]) -> Vec<String> {
    fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| !keep.contains(&n.as_str()))
        .collect()
}

fn assert_refused(out: &Output, what: &str) {
    assert_eq!(out.status.code(), Some(2), "{what}: exit status");
    assert!(
        out.stdout.is_empty(),
        "{what}: printed results before refusing"
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.starts_with("consim_demo:"), "{what}: message {err}");
}

#[test]
fn csv_does_not_follow_a_symlink_planted_at_the_old_temporary_name() {
    let dir = scratch("symlink");
    let victim = dir.join("victim");
    fs::write(&victim, "precious\n").unwrap();
    let target = dir.join("m.csv");
    // The name the program used to write (predictable): a symlink to the victim.
    symlink(&victim, dir.join("m.csv.tmp")).unwrap();
    let out = run(&["--iterations", "2", "--csv", s(&target)]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(fs::read_to_string(&victim).unwrap(), "precious\n");
    assert!(fs::symlink_metadata(dir.join("m.csv.tmp"))
        .unwrap()
        .file_type()
        .is_symlink());
    let text = fs::read_to_string(&target).unwrap();
    assert_eq!(
        text.lines().count(),
        1 + 3 * 3,
        "header + 3 iterations × 3 methods"
    );
    assert!(fs::symlink_metadata(&target).unwrap().file_type().is_file());
    // No temporary file is left beside it.
    assert_eq!(
        others(&dir, &["victim", "m.csv", "m.csv.tmp"]),
        Vec::<String>::new()
    );
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn csv_refuses_fifo_device_directory_and_empty_name_before_any_output() {
    let dir = scratch("fifo");
    let fifo = dir.join("pipe.csv");
    let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success());
    // A FIFO target: refused at once (a program that ran first would block or print).
    let out = run(&["--iterations", "40", "--csv", s(&fifo)]);
    assert_refused(&out, "fifo");
    assert!(fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
    assert_refused(&run(&["--csv", "/dev/null"]), "character device");
    assert_refused(&run(&["--csv", s(&dir)]), "directory");
    assert_refused(&run(&["--csv", ""]), "empty name");
    let trailing = format!("{}/", s(&dir.join("new")));
    assert_refused(&run(&["--csv", &trailing]), "name ending in /");
    // With several seeds every target is checked first: a FIFO at seed 1's name stops
    // the run before seed 0 is written.
    let second = dir.join("m.seed1.csv");
    assert!(Command::new("mkfifo")
        .arg(&second)
        .status()
        .unwrap()
        .success());
    let out = run(&["--seeds", "2", "--csv", s(&dir.join("m.csv"))]);
    assert_refused(&out, "fifo at the second seed's name");
    assert_eq!(
        others(&dir, &["pipe.csv", "m.seed1.csv"]),
        Vec::<String>::new()
    );
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn integer_options_are_plain_decimal_digits() {
    for flag in [
        "--iterations",
        "--samples",
        "--candidates",
        "--seed",
        "--seeds",
    ] {
        for v in [
            " 5",
            "+5",
            "5x",
            "5 ",
            "-5",
            "",
            "0x5",
            "99999999999999999999",
            "100001",
        ] {
            assert_refused(&run(&[flag, v]), &format!("{flag} {v:?}"));
        }
    }
    for v in [" 0.9", "+0.9", "0.9x"] {
        assert_refused(&run(&["--user-gamma", v]), &format!("--user-gamma {v:?}"));
    }
    // The plain forms are accepted.
    let out = run(&["--iterations", "1", "--seed", "5", "--samples", "16"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The mean m per (iteration, method) of the `--seeds` table ("  it | m +/- se | ...").
fn means_table(stdout: &str) -> Vec<Vec<f64>> {
    stdout
        .lines()
        .filter(|l| l.contains("+/-") && l.contains(" | "))
        .map(|l| {
            l.split(" | ")
                .skip(1)
                .map(|c| c.split(" +/- ").next().unwrap().trim().parse().unwrap())
                .collect()
        })
        .collect()
}

/// m per (iteration, method) from a CSV of one seed.
fn csv_curves(path: &Path) -> Vec<Vec<f64>> {
    let text = fs::read_to_string(path).unwrap();
    let mut rows: Vec<Vec<f64>> = vec![];
    for l in text.lines().skip(1) {
        let f: Vec<&str> = l.split(',').collect();
        let it: usize = f[3].parse().unwrap();
        if rows.len() <= it {
            rows.push(vec![]);
        }
        rows[it].push(f[4].parse().unwrap());
    }
    rows
}

#[test]
fn seeds_print_the_means_of_single_seed_runs_and_one_csv_per_seed() {
    let dir = scratch("seeds");
    let iters = "3";
    let out = run(&[
        "--iterations",
        iters,
        "--seed",
        "4",
        "--seeds",
        "3",
        "--csv",
        s(&dir.join("m.csv")),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let means = means_table(&stdout);
    assert_eq!(means.len(), 4, "iterations 0..=3:\n{stdout}");
    let mut singles = vec![];
    for seed in 4..7 {
        let one = dir.join(format!("one{seed}.csv"));
        let o = run(&[
            "--iterations",
            iters,
            "--seed",
            &seed.to_string(),
            "--csv",
            s(&one),
        ]);
        assert!(o.status.success());
        // The CSV of seed s in the several-seed run is the single run's, byte for byte.
        let per_seed = dir.join(format!("m.seed{seed}.csv"));
        assert_eq!(
            fs::read(&per_seed).unwrap(),
            fs::read(&one).unwrap(),
            "seed {seed}"
        );
        singles.push(csv_curves(&one));
    }
    let mut moved = false;
    for (it, row) in means.iter().enumerate() {
        assert_eq!(row.len(), 3);
        for (k, &mean) in row.iter().enumerate() {
            let expect = singles.iter().map(|c| c[it][k]).sum::<f64>() / 3.0;
            assert!(
                (mean - expect).abs() <= 6e-5,
                "iteration {it} method {k}: printed {mean}, mean of single runs {expect}"
            );
            moved |= it > 0 && (mean - means[0][k]).abs() > 0.01;
        }
    }
    assert!(
        moved,
        "the curves do not move: the test would not see a wrong mean"
    );
    // The three single-seed runs differ, so the mean is not any one of them.
    assert_ne!(singles[0][3], singles[1][3]);
    assert_eq!(
        others(&dir, &["m.seed4.csv", "m.seed5.csv", "m.seed6.csv"])
            .iter()
            .filter(|n| !n.starts_with("one"))
            .count(),
        0,
        "no temporary file left"
    );
    fs::remove_dir_all(&dir).unwrap();
}

/// The value after `flag` in `line`'s `(default X)`.
fn help_default(help: &str, flag: &str) -> String {
    let i = help
        .find(&format!("  {flag} "))
        .unwrap_or_else(|| panic!("{flag} in help"));
    let rest = &help[i..];
    let d = rest.find("(default ").unwrap() + "(default ".len();
    rest[d..].split(')').next().unwrap().to_string()
}

#[test]
fn help_shows_the_defaults_used_and_what_run_sh_overrides() {
    let help = String::from_utf8(run(&["--help"]).stdout).unwrap();
    let plain = String::from_utf8(run(&[]).stdout).unwrap();
    let header = plain.lines().next().unwrap();
    for (flag, shown) in [
        ("--iterations", "iterations"),
        ("--samples", "samples"),
        ("--candidates", "candidates"),
    ] {
        let d = help_default(&help, flag);
        assert!(
            header.contains(&format!(", {d} {shown}")),
            "{flag}: help says {d}, the run says {header}"
        );
    }
    assert!(header.contains(&format!("seed {},", help_default(&help, "--seed"))));
    // The no-argument run prints one seed's table with one row per iteration 0..=6.
    let rows = plain.lines().filter(|l| l.contains('|')).count();
    assert_eq!(
        rows.to_string(),
        (help_default(&help, "--iterations")
            .parse::<usize>()
            .unwrap()
            + 2)
        .to_string(),
        "heading + one row per iteration"
    );
    // run.sh's arguments are the ones --help names.
    let run_sh = fs::read_to_string(consim_tests::workspace_root().join("scripts/run.sh")).unwrap();
    let exec = run_sh
        .lines()
        .skip_while(|l| !l.starts_with("exec examples_c/build/consim_demo"))
        .take_while(|l| !l.trim_end().ends_with("\"$@\""))
        .chain(run_sh.lines().filter(|l| l.trim_end().ends_with("\"$@\"")))
        .collect::<Vec<_>>()
        .join(" ");
    let args: Vec<&str> = exec
        .split_whitespace()
        .filter(|w| *w != "\\" && *w != "\"$@\"")
        .skip(2)
        .collect();
    let line = help.lines().last().unwrap().trim();
    assert_eq!(line, args.join(" "), "--help's run.sh line");
}

#[test]
fn no_progress_line_when_stderr_is_not_a_terminal() {
    let out = run(&["--iterations", "2"]);
    assert!(out.status.success());
    assert!(
        out.stderr.is_empty(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!String::from_utf8_lossy(&out.stdout).contains('\r'));
}

#[test]
fn progress_on_a_terminal_is_cleared_before_the_table() {
    // `script` (util-linux) runs the program on a pseudo-terminal; skip where it is missing.
    let demo = consim_tests::consim_demo();
    let Ok(out) = Command::new("script")
        .args(["-qec", &format!("{} --iterations 2", s(&demo)), "/dev/null"])
        .output()
    else {
        eprintln!("SKIP: no `script` to make a terminal");
        return;
    };
    let text = String::from_utf8_lossy(&out.stdout);
    let last = text
        .rfind("iteration 2/2")
        .expect("progress shown on a terminal");
    let clear = format!("\r{}\r", " ".repeat(79));
    let cleared = text.find(&clear).expect("progress line cleared");
    let table = text.find("consim_demo: scenario").expect("table printed");
    assert!(last < cleared && cleared < table, "{text:?}");
}
