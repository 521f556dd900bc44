//! Experiment runner of thesis chapter 6: scenarios × user discounts γ × methods ×
//! acquisition × segmentation mode × seeds, with CSV, markdown tables (means ± standard errors
//! over seeds, paired differences to whole trajectories with a within-noise verdict) and SVG
//! plots (figures 1.1, 5.3, 6.1, 6.2, 6.5, 6.6; the γ sweep). `scripts/results.sh` runs it for
//! every table and figure of docs/results.md.
//!
//! ```text
//! cargo run --release -p consim-core --example experiment -- [--quick] [--out DIR]
//!     [--seeds N] [--iterations N] [--samples N] [--candidates N] [--scenario NAME|all]
//!     [--queries candidates|synth] [--user-gamma G[,G...]] [--selective-pair joint|whole] [--model summing|grid|grid-gamma|grid-beta|known-gamma=G] [--model-queries grid|summing]
//!     [--model-samples N] [--exact-m N] [--teacher stochastic[:B]|oracle|mistake[:E]|skip:T|equal:T|myopic:G]
//!     [--jobs N] [--bits --seed S --acquisition ig|vr --segmentation joint|thesis]
//! ```
//! Full run: 5 scenarios × {ig, vr} × {joint, thesis} × 20 seeds × 40 iterations. `--quick`:
//! 5 scenarios × ig × joint × 4 seeds × 20 iterations. Results go to a temporary folder next
//! to `--out` (default `results/`) that is renamed to `--out` only when everything is written.
//! `--model grid|grid-gamma|grid-beta` gives the learners that user model
//! (`LearnerConfig::model`: γ and β, γ alone, β alone on the grid of `reward::misspecified`,
//! 512 grid particles); m and alignment are then its posterior's, the queries chosen under the
//! grid model (`LearnerConfig::model_queries`; `--model-queries summing`: by the summing
//! posterior, the same queries and answers as `--model summing`). `--model known-gamma=G`
//! (G one of the grid's discounts 0.9, 0.95, 0.98, 0.99, 1) is the oracle of the γ model:
//! the single cell (γ = G, β known), the likelihood of a myopic user of discount G
//! (`UserModel::KnownGamma`). `--model-samples N` sets the grid posterior's particles
//! (default 512); `--exact-m N` checks the grid posterior's m every 10 iterations against
//! its exact target by importance sampling with N draws (`exact.rs`; written to
//! `exact.csv`, nothing else changes). `--teacher` picks the simulated user from
//! B-Pref's teacher zoo (`active::Teacher`; default `stochastic:1`, the thesis' user); the
//! skip teacher's "can't tell" answers are counted in the CSV column `skipped`. `--bits` prints one run's curves in the machine-readable form of `consim_demo --bits`.
mod active;

use active::{Method, Model, Point, RunConfig, SelectivePair, Teacher, METHODS};
use consim_core::query::Acquisition;
use consim_core::scenario::Scenario;
use consim_core::segment::PairMode;
use consim_core::sim::World;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

const SCENARIOS: [Scenario; 5] = [
    Scenario::Overtaking,
    Scenario::FourLanes,
    Scenario::Merge,
    Scenario::Intersection,
    Scenario::Roundabout,
];

struct Args {
    quick: bool,
    out: PathBuf,
    seeds: usize,
    iterations: usize,
    samples: usize,
    candidates: usize,
    scenarios: Vec<Scenario>,
    bits: bool,
    synth: bool,
    seed: u64,
    acq: Vec<Acquisition>,
    modes: Vec<PairMode>,
    /// The simulated users' myopic discounts (one group of runs per value).
    user_gammas: Vec<f32>,
    selective_pair: SelectivePair,
    /// The user model of the reported posterior (`--model`).
    model: Model,
    /// A grid model's queries under the grid model (`--model-queries grid`, default) or by
    /// the summing posterior (`summing`).
    model_queries: bool,
    /// Particles of a grid model's posterior (`--model-samples`).
    model_samples: usize,
    /// Importance draws of the exact-m check (`--exact-m`, 0 = off).
    exact_samples: usize,
    /// The simulated user's teacher (`--teacher NAME[:param]`, [`Teacher`]).
    teacher: Teacher,
    /// Worker threads over the runs (the runs are independent; results do not depend on it).
    jobs: usize,
}

fn scenario_by_name(s: &str) -> Option<Scenario> {
    SCENARIOS.iter().copied().find(|c| c.name() == s)
}

fn acq_name(a: Acquisition) -> &'static str {
    match a {
        Acquisition::VolumeRemoval => "vr",
        _ => "ig",
    }
}
fn mode_name(m: PairMode) -> &'static str {
    match m {
        PairMode::ThesisRule => "thesis",
        _ => "joint",
    }
}

fn count(v: Option<String>, flag: &str, min: usize) -> Result<usize, String> {
    let v = v.ok_or(format!("{flag} needs a value"))?;
    let n: i64 = v
        .parse()
        .map_err(|_| format!("{flag}: not an integer: {v}"))?;
    if n < min as i64 {
        return Err(format!("{flag}: must be at least {min}, got {n}"));
    }
    Ok(n as usize)
}

fn parse() -> Result<Args, String> {
    let mut a = Args {
        quick: false,
        out: PathBuf::from("results"),
        seeds: 20,
        iterations: 80,
        samples: 256,
        candidates: 16,
        scenarios: SCENARIOS.to_vec(),
        bits: false,
        synth: false,
        seed: 0,
        acq: vec![Acquisition::InformationGain, Acquisition::VolumeRemoval],
        modes: vec![PairMode::Joint, PairMode::ThesisRule],
        user_gammas: vec![1.0],
        selective_pair: SelectivePair::JointInformation,
        model: Model::Summing,
        model_queries: true,
        model_samples: active::GRID_SAMPLES,
        exact_samples: 0,
        teacher: Teacher::default(),
        jobs: 1,
    };
    let mut it = std::env::args().skip(1);
    let (mut seeds, mut iters) = (None, None);
    while let Some(f) = it.next() {
        match f.as_str() {
            "--quick" => a.quick = true,
            "--bits" => a.bits = true,
            "--queries" => {
                let s = it.next().ok_or("--queries needs candidates or synth")?;
                a.synth = match s.as_str() {
                    "candidates" => false,
                    "synth" => true,
                    _ => return Err(format!("unknown query source '{s}' (candidates, synth)")),
                };
            }
            "--out" => a.out = PathBuf::from(it.next().ok_or("--out needs a folder")?),
            "--seeds" => seeds = Some(count(it.next(), "--seeds", 1)?),
            "--iterations" => iters = Some(count(it.next(), "--iterations", 1)?),
            "--samples" => a.samples = count(it.next(), "--samples", 2)?,
            "--candidates" => a.candidates = count(it.next(), "--candidates", 2)?,
            "--seed" => a.seed = count(it.next(), "--seed", 0)? as u64,
            "--scenario" => {
                let s = it.next().ok_or("--scenario needs a name")?;
                a.scenarios = if s == "all" {
                    SCENARIOS.to_vec()
                } else {
                    vec![scenario_by_name(&s).ok_or(format!(
                        "unknown scenario '{s}' (overtaking, four_lanes, merge, intersection, roundabout, all)"
                    ))?]
                };
            }
            "--acquisition" => {
                let s = it.next().ok_or("--acquisition needs ig or vr")?;
                a.acq = vec![match s.as_str() {
                    "ig" => Acquisition::InformationGain,
                    "vr" => Acquisition::VolumeRemoval,
                    _ => return Err(format!("unknown acquisition '{s}' (ig, vr)")),
                }];
            }
            "--segmentation" => {
                let s = it.next().ok_or("--segmentation needs joint or thesis")?;
                a.modes = vec![match s.as_str() {
                    "joint" => PairMode::Joint,
                    "thesis" => PairMode::ThesisRule,
                    _ => return Err(format!("unknown segmentation '{s}' (joint, thesis)")),
                }];
            }
            "--user-gamma" => {
                let v = it
                    .next()
                    .ok_or("--user-gamma needs values in (0, 1], comma-separated")?;
                a.user_gammas.clear();
                for x in v.split(',') {
                    let g: f32 = x
                        .parse()
                        .map_err(|_| format!("--user-gamma: not a number: {x}"))?;
                    if !(g > 0.0 && g <= 1.0) {
                        return Err(format!("--user-gamma: must be in (0, 1], got {x}"));
                    }
                    a.user_gammas.push(g);
                }
            }
            "--selective-pair" => {
                let s = it.next().ok_or("--selective-pair needs joint or whole")?;
                a.selective_pair = match s.as_str() {
                    "joint" => SelectivePair::JointInformation,
                    "whole" => SelectivePair::WholeInformation,
                    _ => return Err(format!("unknown selective pair '{s}' (joint, whole)")),
                };
            }
            "--model" => {
                let s = it.next().ok_or(
                    "--model needs summing, grid, grid-gamma, grid-beta or known-gamma=G",
                )?;
                a.model = match s.as_str() {
                    "summing" => Model::Summing,
                    "grid" => Model::GammaBeta,
                    "grid-gamma" => Model::Gamma,
                    "grid-beta" => Model::Beta,
                    _ => s
                        .strip_prefix("known-gamma=")
                        .and_then(|g| g.parse::<f32>().ok())
                        .and_then(Model::known_gamma)
                        .ok_or(format!(
                            "unknown model '{s}' (summing, grid, grid-gamma, grid-beta, \
                             known-gamma=G with G in 0.9, 0.95, 0.98, 0.99, 1)"
                        ))?,
                };
            }
            "--model-queries" => {
                let s = it.next().ok_or("--model-queries needs grid or summing")?;
                a.model_queries = match s.as_str() {
                    "grid" => true,
                    "summing" => false,
                    _ => return Err(format!("unknown query model '{s}' (grid, summing)")),
                };
            }
            "--teacher" => {
                let s = it.next().ok_or("--teacher needs NAME[:param]")?;
                let (t, gamma) = Teacher::parse(&s)?;
                a.teacher = t;
                if let Some(g) = gamma {
                    a.user_gammas = vec![g];
                }
            }
            "--model-samples" => a.model_samples = count(it.next(), "--model-samples", 2)?,
            "--exact-m" => a.exact_samples = count(it.next(), "--exact-m", 1)?,
            "--jobs" => a.jobs = count(it.next(), "--jobs", 1)?,
            "-h" | "--help" => return Err("usage: experiment [--quick] [--out DIR] [--seeds N] [--iterations N] [--samples N] [--candidates N] [--scenario NAME|all] [--acquisition ig|vr] [--segmentation joint|thesis] [--queries candidates|synth] [--user-gamma G[,G...]] [--selective-pair joint|whole] [--model summing|grid|grid-gamma|grid-beta|known-gamma=G] [--model-queries grid|summing] [--model-samples N] [--exact-m N] [--teacher stochastic[:B]|oracle|mistake[:E]|skip:T|equal:T|myopic:G] [--jobs N] [--bits --seed S]".into()),
            other => return Err(format!("unknown argument '{other}'")),
        }
    }
    if a.quick {
        a.seeds = 4;
        a.iterations = 20;
        a.acq.truncate(1);
        a.modes.truncate(1);
    }
    if let Some(s) = seeds {
        a.seeds = s;
    }
    if let Some(n) = iters {
        a.iterations = n;
    }
    Ok(a)
}

fn main() {
    match real_main() {
        Ok(()) => {}
        Err(e) => {
            eprintln!("experiment: error: {e}");
            std::process::exit(2);
        }
    }
}

/// A drawn query: states of A and B, NPC states, segment ends, chosen segment.
type Pair = (Vec<f32>, Vec<f32>, Vec<f32>, Vec<u32>, Option<usize>);

/// Results of one configuration (scenario, user γ, acquisition, mode) over seeds.
struct Group {
    scenario: Scenario,
    gamma: f32,
    acq: Acquisition,
    mode: PairMode,
    /// `[seed][method][iteration]`.
    curves: Vec<Vec<Vec<Point>>>,
    /// Per method: samples at the snapshot iterations of the first seed.
    snapshots: Vec<Vec<(usize, Vec<f32>)>>,
    /// First seed's first query of the selective method: states A, B, NPC of A, ends, chosen.
    pair: Option<Pair>,
}

/// One run's output: curves, and for the first seed the snapshots and the first pair.
struct RunOut {
    curves: Vec<Vec<Point>>,
    snapshots: Vec<Vec<(usize, Vec<f32>)>>,
    pair: Option<Pair>,
}

const SNAPS: [usize; 4] = [0, 5, 10, 20];

fn run_config(
    a: &Args,
    scenario: Scenario,
    gamma: f32,
    acq: Acquisition,
    mode: PairMode,
    seed: u64,
) -> RunConfig {
    RunConfig {
        scenario,
        seed,
        iterations: a.iterations,
        samples: a.samples,
        candidates: a.candidates,
        acquisition: acq,
        mode,
        synth: a.synth,
        user_gamma: gamma,
        selective_pair: a.selective_pair,
        model: a.model,
        model_queries: a.model_queries,
        model_samples: a.model_samples,
        exact_samples: a.exact_samples,
        teacher: a.teacher,
    }
}

fn real_main() -> Result<(), String> {
    let a = parse()?;
    if a.bits {
        let cfg = run_config(
            &a,
            a.scenarios[0],
            a.user_gammas[0],
            a.acq[0],
            a.modes[0],
            a.seed,
        );
        let curves = active::run(&cfg, |_| {})?;
        for it in 0..=a.iterations {
            for (m, c) in METHODS.iter().zip(&curves) {
                println!("{}", active::bits_line(it, *m, &c[it]));
            }
        }
        return Ok(());
    }
    // Output: a fresh temporary folder next to the target, renamed at the end.
    let parent = match a.out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = a
        .out
        .file_name()
        .ok_or("--out: not a folder name")?
        .to_string_lossy()
        .to_string();
    let tmp = parent.join(format!(".{name}.tmp-{}", std::process::id()));
    std::fs::create_dir_all(tmp.join("img")).map_err(|e| {
        format!(
            "cannot create output folder next to {}: {e}",
            a.out.display()
        )
    })?;
    let r = run_all(&a, &tmp);
    if let Err(e) = r {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    if a.out.exists() {
        std::fs::remove_dir_all(&a.out)
            .map_err(|e| format!("cannot replace {}: {e}", a.out.display()))?;
    }
    std::fs::rename(&tmp, &a.out).map_err(|e| {
        let _ = std::fs::remove_dir_all(&tmp);
        format!("cannot move results to {}: {e}", a.out.display())
    })?;
    eprintln!("results in {}", a.out.display());
    Ok(())
}

/// One run; records the snapshots and the first pair when `capture`.
fn run_one(cfg: &RunConfig, capture: bool) -> Result<RunOut, String> {
    let mut snapshots = vec![vec![]; 3];
    let mut pair = None;
    let curves = active::run(cfg, |s| {
        if !capture {
            return;
        }
        let k = METHODS.iter().position(|m| *m == s.method).unwrap_or(0);
        if SNAPS.contains(&s.iteration) {
            snapshots[k].push((s.iteration, s.samples.to_vec()));
        }
        if s.iteration == 1 && s.method == Method::Selective {
            pair = Some((
                s.a.states.as_flattened().to_vec(),
                s.b.states.as_flattened().to_vec(),
                s.a.npc.clone(),
                s.ends.to_vec(),
                s.chosen,
            ));
        }
    })?;
    Ok(RunOut {
        curves,
        snapshots,
        pair,
    })
}

fn run_all(a: &Args, dir: &Path) -> Result<(), String> {
    let start = Instant::now();
    let mut groups = Vec::new();
    for &scenario in &a.scenarios {
        for &gamma in &a.user_gammas {
            for &acq in &a.acq {
                for &mode in &a.modes {
                    groups.push(Group {
                        scenario,
                        gamma,
                        acq,
                        mode,
                        curves: vec![],
                        snapshots: vec![vec![]; 3],
                        pair: None,
                    });
                }
            }
        }
    }
    // Every (group, seed) is an independent run; `jobs` workers take them in order.
    let tasks: Vec<(usize, u64)> = (0..groups.len())
        .flat_map(|g| (a.seed..a.seed + a.seeds as u64).map(move |s| (g, s)))
        .collect();
    let results: Vec<Mutex<Option<Result<RunOut, String>>>> =
        tasks.iter().map(|_| Mutex::new(None)).collect();
    let (next, done) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let tty = std::io::stderr().is_terminal();
    std::thread::scope(|sc| {
        for _ in 0..a.jobs {
            sc.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(&(g, seed)) = tasks.get(i) else {
                    return;
                };
                let gr = &groups[g];
                let cfg = run_config(a, gr.scenario, gr.gamma, gr.acq, gr.mode, seed);
                let out = run_one(&cfg, seed == a.seed);
                let failed = out.is_err();
                if let Ok(mut r) = results[i].lock() {
                    *r = Some(out);
                }
                let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                let (total, el) = (tasks.len(), start.elapsed().as_secs_f64());
                if tty {
                    eprint!(
                        "\r[{:<30}] {d}/{total} runs, {el:.0} s elapsed, ~{:.0} s left   ",
                        "#".repeat(30 * d / total),
                        el / d as f64 * (total - d) as f64
                    );
                } else if d % (total / 10).max(1) == 0 || d == total {
                    eprintln!("{d}/{total} runs, {el:.0} s elapsed");
                }
                if failed {
                    next.store(tasks.len(), Ordering::Relaxed);
                }
            });
        }
    });
    if tty {
        eprintln!();
    }
    let outs: Vec<Option<Result<RunOut, String>>> = results
        .into_iter()
        .map(|r| r.into_inner().map_err(|_| "a worker panicked".to_string()))
        .collect::<Result<_, _>>()?;
    if let Some(Err(e)) = outs.iter().flatten().find(|r| r.is_err()) {
        return Err(e.clone());
    }
    for (&(g, _), out) in tasks.iter().zip(outs) {
        let out = out.ok_or("a run did not finish")??;
        let gr = &mut groups[g];
        if out.snapshots.iter().any(|s| !s.is_empty()) {
            gr.snapshots = out.snapshots;
        }
        if out.pair.is_some() {
            gr.pair = out.pair;
        }
        gr.curves.push(out.curves);
    }
    let wall = start.elapsed().as_secs_f64();
    write_csv(&groups, a, dir)?;
    write_summary(&groups, a, wall, dir)?;
    for &gamma in &a.user_gammas {
        let gs: Vec<&Group> = groups.iter().filter(|g| g.gamma == gamma).collect();
        write_compare(&gs, a, &dir.join(format!("compare_{}.md", user_tag(gamma))))?;
        write_table(&gs, a, &dir.join(format!("table_{}.md", user_tag(gamma))))?;
    }
    if a.user_gammas.len() > 1 {
        write_sweep(&groups, a, dir)?;
        plot_sweep(&groups, a, dir)?;
    }
    for g in &groups {
        plot_goodness(g, a, dir)?;
        if g.acq == a.acq[0] && g.mode == a.modes[0] {
            plot_scatter(g, a, dir)?;
            plot_pair(g, a, dir)?;
        }
    }
    Ok(())
}

/// `sum` for the summing user (γ = 1), else `g<γ>`.
fn user_tag(gamma: f32) -> String {
    if gamma >= 1.0 {
        "sum".into()
    } else {
        format!("g{gamma}")
    }
}

/// The user in words, for titles and captions.
fn user_words(gamma: f32) -> String {
    if gamma >= 1.0 {
        "summing user".into()
    } else {
        format!("myopic user γ = {gamma}")
    }
}

/// Query source (and for synthesis the selective pair) in words.
fn source_words(a: &Args) -> String {
    if a.synth {
        match a.selective_pair {
            SelectivePair::WholeInformation => {
                "synthesised queries, selective pair for whole ψ".into()
            }
            SelectivePair::JointInformation => "synthesised queries".into(),
        }
    } else {
        "candidate-set queries".into()
    }
}

fn seeds_words(a: &Args) -> String {
    format!("seeds {}..{}", a.seed, a.seed + a.seeds as u64 - 1)
}

fn tag(g: &Group, a: &Args) -> String {
    format!(
        "{}_{}_{}_{}_{}{}",
        g.scenario.name(),
        if a.synth { "synth" } else { "cand" },
        user_tag(g.gamma),
        acq_name(g.acq),
        mode_name(g.mode),
        if a.synth && a.selective_pair == SelectivePair::WholeInformation {
            "_selwhole"
        } else {
            ""
        }
    )
}

fn write_csv(groups: &[Group], a: &Args, dir: &Path) -> Result<(), String> {
    let mut s = String::from(
        "scenario,queries,user_gamma,acquisition,segmentation,selective_pair,seed,method,iteration,m,alignment,answers,teacher,skipped\n",
    );
    let pair = match a.selective_pair {
        SelectivePair::WholeInformation => "whole",
        SelectivePair::JointInformation => "joint",
    };
    let teacher = a.teacher.label();
    for g in groups {
        for (i, c) in g.curves.iter().enumerate() {
            let seed = a.seed + i as u64;
            for (k, m) in METHODS.iter().enumerate() {
                for (it, p) in c[k].iter().enumerate() {
                    let _ = writeln!(
                        s,
                        "{},{},{},{},{},{pair},{seed},{},{it},{},{},{},{teacher},{}",
                        g.scenario.name(),
                        if a.synth { "synth" } else { "candidates" },
                        g.gamma,
                        acq_name(g.acq),
                        mode_name(g.mode),
                        m.name(),
                        p.m,
                        p.align,
                        p.answers,
                        p.skipped
                    );
                }
            }
        }
    }
    std::fs::write(dir.join("curves.csv"), s).map_err(|e| format!("write curves.csv: {e}"))?;
    if a.exact_samples > 0 {
        write_exact(groups, a, dir)?;
    }
    Ok(())
}

/// `exact.csv` (`--exact-m`): per checked point the particles' m, the importance-sampling m
/// of the grid posterior's exact target and its effective sample size, and (a model with
/// several cells) those of the posterior that knows the user's γ on the same answers.
fn write_exact(groups: &[Group], a: &Args, dir: &Path) -> Result<(), String> {
    let mut s =
        String::from("scenario,user_gamma,seed,method,iteration,m,m_exact,ess,m_known,ess_known\n");
    for g in groups {
        for (i, c) in g.curves.iter().enumerate() {
            for (k, m) in METHODS.iter().enumerate() {
                for (it, p) in c[k].iter().enumerate() {
                    if let Some((e, known)) = p.exact {
                        let (km, ke) = known.map_or((String::new(), String::new()), |k| {
                            (k.m.to_string(), format!("{:.1}", k.ess))
                        });
                        let _ = writeln!(
                            s,
                            "{},{},{},{},{it},{},{},{:.1},{km},{ke}",
                            g.scenario.name(),
                            g.gamma,
                            a.seed + i as u64,
                            m.name(),
                            p.m,
                            e.m,
                            e.ess
                        );
                    }
                }
            }
        }
    }
    std::fs::write(dir.join("exact.csv"), s).map_err(|e| format!("write exact.csv: {e}"))
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0).max(1.0);
    (m, var.sqrt())
}

/// Mean and standard error of the mean.
fn mean_se(v: &[f64]) -> (f64, f64) {
    let (m, sd) = mean_sd(v);
    (m, sd / (v.len().max(1) as f64).sqrt())
}

/// Per seed: queries to m ≥ 0.9 of method `k` (unreached = N + 1).
fn queries(g: &Group, k: usize, n: usize) -> Vec<f64> {
    g.curves
        .iter()
        .map(|c| active::queries_to(&c[k], 0.9).map_or((n + 1) as f64, |i| i as f64))
        .collect()
}

/// Per seed: m of method `k` after `i` queries.
fn m_at(g: &Group, k: usize, i: usize) -> Vec<f64> {
    g.curves.iter().map(|c| f64::from(c[k][i].m)).collect()
}

fn pm(v: &[f64], digits: usize) -> String {
    let (m, se) = mean_se(v);
    format!("{m:.digits$} ± {se:.digits$}")
}

/// Budgets at which m is reported: 10, 20, 40, 80 up to the run's length.
fn budgets(n: usize) -> Vec<usize> {
    [10, 20, 40, 80].into_iter().filter(|&i| i <= n).collect()
}

fn header(a: &Args) -> String {
    format!(
        "{}, {}, {} iterations, {}{}",
        source_words(a),
        seeds_words(a),
        a.iterations,
        match a.model {
            Model::Summing => format!("{} particles", a.samples),
            m => format!(
                "m of the learner's grid user model {} ({} grid particles; queries {})",
                m.name(),
                a.model_samples,
                if a.model_queries {
                    "under the grid model".to_string()
                } else {
                    format!("by its {}-particle summing posterior", a.samples)
                }
            ),
        },
        if a.synth {
            String::new()
        } else {
            format!(", {} candidates", a.candidates)
        }
    )
}

fn write_summary(groups: &[Group], a: &Args, wall: f64, dir: &Path) -> Result<(), String> {
    let mut s = format!(
        "{}; users γ {:?}; wall time {wall:.1} s with {} jobs\n\n",
        header(a),
        a.user_gammas,
        a.jobs
    );
    let gs: Vec<&Group> = groups.iter().collect();
    s.push_str(&table(&gs, a, true));
    std::fs::write(dir.join("summary.md"), s).map_err(|e| format!("write summary.md: {e}"))
}

fn write_table(groups: &[&Group], a: &Args, path: &Path) -> Result<(), String> {
    std::fs::write(path, table(groups, a, false))
        .map_err(|e| format!("write {}: {e}", path.display()))
}

/// The per-method table: reached, queries and answers to m ≥ 0.9, m at the budgets, time.
fn table(groups: &[&Group], a: &Args, all_columns: bool) -> String {
    let b = budgets(a.iterations);
    let mut s = String::from("| scenario |");
    if all_columns {
        s.push_str(" user γ | acq | seg |");
    }
    s.push_str(" method | reached m≥0.9 | queries to m≥0.9 (mean ± s.e.; unreached = N+1) | answers at m≥0.9 (mean over reached) |");
    for i in &b {
        let _ = write!(s, " m@{i} |");
    }
    s.push_str(" ms/iteration |\n|---|");
    let cols = if all_columns { 3 } else { 0 } + 4 + b.len() + 1;
    s.push_str(&"---|".repeat(cols));
    s.push('\n');
    for g in groups {
        for (k, m) in METHODS.iter().enumerate() {
            let mut ans = vec![];
            for c in &g.curves {
                if let Some(i) = active::queries_to(&c[k], 0.9) {
                    ans.push(c[k][i].answers as f64);
                }
            }
            let _ = write!(s, "| {} |", g.scenario.name());
            if all_columns {
                let _ = write!(
                    s,
                    " {} | {} | {} |",
                    g.gamma,
                    acq_name(g.acq),
                    mode_name(g.mode)
                );
            }
            let _ = write!(
                s,
                " {} | {}/{} | {} | {} |",
                m.name(),
                ans.len(),
                g.curves.len(),
                pm(&queries(g, k, a.iterations), 1),
                if ans.is_empty() {
                    "–".to_string()
                } else {
                    format!("{:.1}", mean_sd(&ans).0)
                }
            );
            for &i in &b {
                let _ = write!(s, " {} |", pm(&m_at(g, k, i), 3));
            }
            let _ = writeln!(
                s,
                " {:.2} |",
                1e3 * g
                    .curves
                    .iter()
                    .map(|c| c[k].iter().map(|p| p.secs).sum::<f64>())
                    .sum::<f64>()
                    / (g.curves.len() * a.iterations).max(1) as f64
            );
        }
    }
    s
}

/// Paired difference `x − y` over seeds, with its verdict: a difference whose mean is within
/// two standard errors of 0 is "within noise".
fn diff(x: &[f64], y: &[f64], digits: usize, less: &str, more: &str) -> String {
    let d: Vec<f64> = x.iter().zip(y).map(|(p, q)| p - q).collect();
    let (m, se) = mean_se(&d);
    let verdict = if m.abs() < 2.0 * se || (m == 0.0 && se == 0.0) {
        "within noise"
    } else if m < 0.0 {
        less
    } else {
        more
    };
    format!("{m:+.digits$} ± {se:.digits$} ({verdict})")
}

/// Segment methods against whole trajectories, paired by seed (same seeds, same user stream).
fn write_compare(groups: &[&Group], a: &Args, path: &Path) -> Result<(), String> {
    let n = a.iterations;
    let mut s = format!(
        "| scenario | acq | seg | every − whole: queries to m≥0.9 | selective − whole: queries | every − whole: m@{n} | selective − whole: m@{n} |\n|---|---|---|---|---|---|---|\n"
    );
    for g in groups {
        let q: Vec<Vec<f64>> = (0..3).map(|k| queries(g, k, n)).collect();
        let m: Vec<Vec<f64>> = (0..3).map(|k| m_at(g, k, n)).collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} |",
            g.scenario.name(),
            acq_name(g.acq),
            mode_name(g.mode),
            diff(&q[1], &q[0], 1, "fewer", "more"),
            diff(&q[2], &q[0], 1, "fewer", "more"),
            diff(&m[1], &m[0], 3, "lower", "higher"),
            diff(&m[2], &m[0], 3, "lower", "higher"),
        );
    }
    std::fs::write(path, s).map_err(|e| format!("write {}: {e}", path.display()))
}

/// The γ sweep: per scenario, γ and method m@20, m@N and the paired change m@N − m@20.
fn write_sweep(groups: &[Group], a: &Args, dir: &Path) -> Result<(), String> {
    let n = a.iterations;
    let h = (n / 2).max(1);
    let mut s = format!("| scenario | user γ | method | queries to m≥0.9 | m@{h} | m@{n} | m@{n} − m@{h} |\n|---|---|---|---|---|---|---|\n");
    for g in groups
        .iter()
        .filter(|g| g.acq == a.acq[0] && g.mode == a.modes[0])
    {
        for (k, m) in METHODS.iter().enumerate() {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} |",
                g.scenario.name(),
                g.gamma,
                m.name(),
                pm(&queries(g, k, n), 1),
                pm(&m_at(g, k, h), 3),
                pm(&m_at(g, k, n), 3),
                diff(&m_at(g, k, n), &m_at(g, k, h), 3, "falls", "rises"),
            );
        }
    }
    std::fs::write(dir.join("sweep.md"), s).map_err(|e| format!("write sweep.md: {e}"))
}

const COLORS: [RGBColor; 3] = [
    RGBColor(200, 30, 30),
    RGBColor(30, 100, 200),
    RGBColor(20, 150, 60),
];

fn perr<E: std::fmt::Debug>(e: E) -> String {
    format!("plot: {e:?}")
}

fn plot_goodness(g: &Group, a: &Args, dir: &Path) -> Result<(), String> {
    let path = dir.join("img").join(format!("goodness_{}.svg", tag(g, a)));
    let root = SVGBackend::new(&path, (640, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(perr)?;
    let n = g.curves.first().map_or(0, |c| c[0].len());
    let mut ch = ChartBuilder::on(&root)
        .caption(
            format!(
                "{}: {}, {}, {} {}, {}",
                g.scenario.name(),
                source_words(a),
                user_words(g.gamma),
                acq_name(g.acq),
                mode_name(g.mode),
                seeds_words(a)
            ),
            ("sans-serif", 13),
        )
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(40)
        .build_cartesian_2d(0f32..(n.max(2) - 1) as f32, -0.5f32..1.0f32)
        .map_err(perr)?;
    ch.configure_mesh()
        .x_desc("queries")
        .y_desc("m")
        .draw()
        .map_err(perr)?;
    for (k, m) in METHODS.iter().enumerate() {
        let mut mean = vec![];
        let mut lo = vec![];
        let mut hi = vec![];
        for i in 0..n {
            let (mm, ss) = mean_se(&m_at(g, k, i));
            mean.push((i as f32, mm as f32));
            lo.push((i as f32, (mm - ss) as f32));
            hi.push((i as f32, (mm + ss) as f32));
        }
        let mut band = lo.clone();
        band.extend(hi.iter().rev());
        ch.draw_series(std::iter::once(Polygon::new(band, COLORS[k].mix(0.15))))
            .map_err(perr)?;
        ch.draw_series(LineSeries::new(mean, COLORS[k].stroke_width(2)))
            .map_err(perr)?
            .label(format!("{} (mean ± s.e.)", m.name()))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], COLORS[k]));
    }
    ch.configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .border_style(BLACK)
        .background_style(WHITE)
        .draw()
        .map_err(perr)?;
    root.present().map_err(perr)
}

/// Figures 6.1/6.5: posterior samples (speed and collision weights) of whole trajectories
/// (top) and every segment (bottom) after 0, 5, 10 and 20 queries, first seed.
fn plot_scatter(g: &Group, a: &Args, dir: &Path) -> Result<(), String> {
    let path = dir.join("img").join(format!("scatter_{}.svg", tag(g, a)));
    let snaps_n = g.snapshots[0].len().max(1);
    let root = SVGBackend::new(&path, (220 * snaps_n as u32, 490)).into_drawing_area();
    root.fill(&WHITE).map_err(perr)?;
    let root = root
        .titled(
            &format!(
                "{}: {}, {}, seed {} — posterior samples, × = w_true",
                g.scenario.name(),
                source_words(a),
                user_words(g.gamma),
                a.seed
            ),
            ("sans-serif", 13),
        )
        .map_err(perr)?;
    let rows = root.split_evenly((2, snaps_n));
    let methods = [0usize, 1usize];
    let (fx, fy) = (2usize, 4usize);
    for (r, &k) in methods.iter().enumerate() {
        for (c, (it, samples)) in g.snapshots[k].iter().enumerate() {
            let area = &rows[r * snaps_n + c];
            let mut ch = ChartBuilder::on(area)
                .caption(
                    format!("{} after {} queries", METHODS[k].name(), it),
                    ("sans-serif", 13),
                )
                .margin(5)
                .x_label_area_size(20)
                .y_label_area_size(25)
                .build_cartesian_2d(-1f32..1f32, -1f32..1f32)
                .map_err(perr)?;
            ch.configure_mesh()
                .x_desc("w_speed")
                .y_desc("w_collision")
                .x_labels(3)
                .y_labels(3)
                .draw()
                .map_err(perr)?;
            ch.draw_series(
                samples
                    .chunks_exact(5)
                    .map(|w| Circle::new((w[fx], w[fy]), 1, COLORS[k].mix(0.5).filled())),
            )
            .map_err(perr)?;
            ch.draw_series(std::iter::once(Cross::new(
                (
                    active::W_TRUE[fx] / norm(&active::W_TRUE),
                    active::W_TRUE[fy] / norm(&active::W_TRUE),
                ),
                5,
                BLACK.stroke_width(2),
            )))
            .map_err(perr)?;
        }
    }
    root.present().map_err(perr)
}

fn norm(w: &[f32]) -> f32 {
    w.iter().map(|x| x * x).sum::<f32>().sqrt()
}

const SEG_COLORS: [RGBColor; 8] = [
    RGBColor(228, 26, 28),
    RGBColor(55, 126, 184),
    RGBColor(77, 175, 74),
    RGBColor(152, 78, 163),
    RGBColor(255, 127, 0),
    RGBColor(166, 86, 40),
    RGBColor(247, 129, 191),
    RGBColor(80, 80, 80),
];

/// Figures 1.1/5.3: the first query pair of the selective method (first seed) on the road,
/// segments coloured, the asked segment thick; x and y drawn to the same scale.
fn plot_pair(g: &Group, a: &Args, dir: &Path) -> Result<(), String> {
    let Some((sa, sb, npc, ends, chosen)) = &g.pair else {
        return Ok(());
    };
    let path = dir.join("img").join(format!("pair_{}.svg", tag(g, a)));
    let all: Vec<f32> = sa
        .iter()
        .chain(sb.iter())
        .chain(npc.iter())
        .copied()
        .collect();
    let xs: Vec<f32> = all.chunks_exact(4).map(|s| s[0]).collect();
    let ys: Vec<f32> = all.chunks_exact(4).map(|s| s[1]).collect();
    let (x0, x1) = (
        xs.iter().cloned().fold(f32::MAX, f32::min) - 2.0,
        xs.iter().cloned().fold(f32::MIN, f32::max) + 2.0,
    );
    let (y0, y1) = (
        ys.iter().cloned().fold(f32::MAX, f32::min) - 3.0,
        ys.iter().cloned().fold(f32::MIN, f32::max) + 3.0,
    );
    // Equal scale: the plotting area (image less margins 2 × 10, y labels 40, x labels 30,
    // title) gets the data's aspect within [150, 600] px of height; the shorter data range is
    // widened around its centre to the common metres per pixel.
    let (width, lab_w, lab_h) = (820u32, 60u32, 50u32);
    let ph = ((width - lab_w) as f32 * (y1 - y0) / (x1 - x0)).clamp(150.0, 600.0);
    let root = SVGBackend::new(&path, (width, ph as u32 + lab_h + 40)).into_drawing_area();
    root.fill(&WHITE).map_err(perr)?;
    let cap = match chosen {
        Some(c) => format!(
            "{}: first query ({}, {}, seed {}), segments coloured, asked segment {c} thick",
            g.scenario.name(),
            source_words(a),
            user_words(g.gamma),
            a.seed
        ),
        None => format!(
            "{}: first query ({}, {}, seed {}), segments coloured",
            g.scenario.name(),
            source_words(a),
            user_words(g.gamma),
            a.seed
        ),
    };
    let area = root.titled(&cap, ("sans-serif", 13)).map_err(perr)?;
    let (aw, ah) = area.dim_in_pixel();
    let (pw, ph) = (
        aw.saturating_sub(lab_w).max(1) as f32,
        ah.saturating_sub(lab_h).max(1) as f32,
    );
    let mpp = ((x1 - x0) / pw).max((y1 - y0) / ph);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let (wx, wy) = (
        (cx - 0.5 * mpp * pw)..(cx + 0.5 * mpp * pw),
        (cy - 0.5 * mpp * ph)..(cy + 0.5 * mpp * ph),
    );
    let mut ch = ChartBuilder::on(&area)
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(40)
        .build_cartesian_2d(wx.clone(), wy.clone())
        .map_err(perr)?;
    ch.configure_mesh()
        .light_line_style(WHITE)
        .x_desc("x (m)")
        .y_desc("y (m)")
        .draw()
        .map_err(perr)?;
    // The road (figures 1.1, 5.3): borders solid, lane centres dashed, sampled every 0.5 m
    // and clipped to the plotted window.
    let world = World::new(&g.scenario.config()).map_err(|e| format!("world: {e:?}"))?;
    let road = world.road();
    for (paths, colour, dashed) in [
        (road.borders(), RGBColor(60, 60, 60), false),
        (road.lanes(), RGBColor(140, 140, 140), true),
    ] {
        for path in paths {
            let n = ((path.length() / 0.5) as usize).min(20_000);
            let mut run: Vec<(f32, f32)> = Vec::new();
            for i in 0..=n {
                let (p, _) = path.point_at(i as f32 * 0.5);
                let inside = wx.contains(&p[0]) && wy.contains(&p[1]);
                // Dashes: 3 m drawn, 3 m left out.
                let gap = dashed && (i / 6) % 2 == 1;
                if inside && !gap {
                    run.push((p[0], p[1]));
                } else if !run.is_empty() {
                    ch.draw_series(LineSeries::new(std::mem::take(&mut run), colour))
                        .map_err(perr)?;
                }
            }
            if !run.is_empty() {
                ch.draw_series(LineSeries::new(run, colour)).map_err(perr)?;
            }
        }
    }
    ch.draw_series(LineSeries::new(
        npc.chunks_exact(4).map(|s| (s[0], s[1])),
        RGBColor(170, 170, 170).stroke_width(3),
    ))
    .map_err(perr)?
    .label("NPC (with A)")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], RGBColor(170, 170, 170)));
    for (traj, width, marker) in [(sa, 2u32, "A"), (sb, 1u32, "B")] {
        let mut start = 0usize;
        for (k, &e) in ends.iter().enumerate() {
            let e = (e as usize).min(traj.len() / 4);
            let w = if *chosen == Some(k) { width + 3 } else { width };
            let pts: Vec<(f32, f32)> = traj[4 * start..4 * e]
                .chunks_exact(4)
                .map(|s| (s[0], s[1]))
                .collect();
            ch.draw_series(LineSeries::new(pts, SEG_COLORS[k % 8].stroke_width(w)))
                .map_err(perr)?;
            start = e.saturating_sub(1);
        }
        if traj.len() >= 4 {
            ch.draw_series(std::iter::once(Text::new(
                marker.to_string(),
                (traj[0], traj[1] + 0.8),
                ("sans-serif", 14),
            )))
            .map_err(perr)?;
        }
    }
    ch.configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE)
        .draw()
        .map_err(perr)?;
    root.present().map_err(perr)
}

/// The γ sweep (one panel per scenario): m after N queries against the user's discount γ, per
/// method, mean ± s.e. over seeds (first acquisition and segmentation mode).
fn plot_sweep(groups: &[Group], a: &Args, dir: &Path) -> Result<(), String> {
    let path = dir.join("img").join(format!(
        "sweep_{}.svg",
        if a.synth { "synth" } else { "cand" }
    ));
    let n = a.iterations;
    let cols = a.scenarios.len().min(3);
    let rows = a.scenarios.len().div_ceil(cols);
    let root =
        SVGBackend::new(&path, (330 * cols as u32, 60 + 270 * rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(perr)?;
    let root = root
        .titled(
            &format!(
                "m after {n} queries vs the user's discount γ: {}, {}",
                source_words(a),
                seeds_words(a)
            ),
            ("sans-serif", 14),
        )
        .map_err(perr)?;
    let panels = root.split_evenly((rows, cols));
    let (g0, g1) = a
        .user_gammas
        .iter()
        .fold((1.0f32, 0.0f32), |(lo, hi), &g| (lo.min(g), hi.max(g)));
    let span = (g1 - g0).max(0.01);
    for (sc, area) in a.scenarios.iter().zip(panels.iter()) {
        let gs: Vec<&Group> = groups
            .iter()
            .filter(|g| g.scenario == *sc && g.acq == a.acq[0] && g.mode == a.modes[0])
            .collect();
        let mut ch = ChartBuilder::on(area)
            .caption(sc.name(), ("sans-serif", 13))
            .margin(8)
            .x_label_area_size(28)
            .y_label_area_size(36)
            .build_cartesian_2d((g0 - 0.05 * span)..(g1 + 0.05 * span), 0.3f32..1.0f32)
            .map_err(perr)?;
        ch.configure_mesh()
            .x_desc("γ")
            .y_desc(format!("m@{n}"))
            .x_labels(6)
            .draw()
            .map_err(perr)?;
        for (k, m) in METHODS.iter().enumerate() {
            let pts: Vec<(f32, f32, f32)> = gs
                .iter()
                .map(|g| {
                    let (mm, se) = mean_se(&m_at(g, k, n));
                    (g.gamma, mm as f32, se as f32)
                })
                .collect();
            ch.draw_series(LineSeries::new(
                pts.iter().map(|p| (p.0, p.1)),
                COLORS[k].stroke_width(2),
            ))
            .map_err(perr)?
            .label(m.name())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], COLORS[k]));
            ch.draw_series(pts.iter().map(|p| {
                PathElement::new(
                    vec![(p.0, p.1 - p.2), (p.0, p.1 + p.2)],
                    COLORS[k].stroke_width(2),
                )
            }))
            .map_err(perr)?;
        }
        ch.configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .border_style(BLACK)
            .background_style(WHITE)
            .label_font(("sans-serif", 11))
            .draw()
            .map_err(perr)?;
    }
    root.present().map_err(perr)
}
