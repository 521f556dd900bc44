//! APReL-style measurement of batch query selection (issue 20): on APReL's synthetic task
//! family — `N = 40` candidate trajectories with standard-normal 5-D features, a softmax user
//! with `β = 1` and a hidden unit `w_true` — a learner that asks `b` pair queries per stop
//! chooses them (1) one at a time with the posterior updated in between (the sequential
//! reference, exhaustive best pair by information gain), (2) greedily by the joint
//! information of the batch (`query::batch_pairs`), (3) by the DPP greedy MAP
//! (`query::dpp_pairs`, APReL's settings γ = 1, automatic bandwidth, pool 64). The posterior
//! (particles, M = 512) is updated with the batch's answers after each stop; the alignment
//! `cos(E[w], w_true)` is recorded per query (after each stop). Prints the mean ± standard
//! error over seeds and the paired difference DPP − greedy, as the markdown table of
//! docs/results.md "Batch queries" (with `--tables DIR` also written to `DIR/batch.md`, which
//! `scripts/results.sh` run 10 splices).
//!
//! Run: `cargo run --release -p consim-core --example batch_types [seeds] [stops] [b]
//! [--tables DIR]` (defaults 24 seeds, 6 stops, b = 5).

#[path = "common/aprel.rs"]
mod aprel;

use aprel::{emit_table, mean_se, pm, Task, D, M, N};
use consim_core::query::{self, Acquisition, DppConfig};
use consim_core::reward::Answer;
use consim_core::rng::{Rng, StreamId};
use std::fmt::Write as _;
const ALL_PAIRS: usize = N * (N - 1) / 2;

#[derive(Clone, Copy, PartialEq)]
enum Mode {
    Sequential,
    Greedy,
    Dpp,
}

/// The softmax user's answer to "i or j?" (β = 1): `PreferA` = i.
fn answer(w: &[f32], feats: &[f32], i: usize, j: usize, rng: &mut Rng) -> Answer {
    let u: f64 = (0..D)
        .map(|k| w[k] as f64 * (feats[i * D + k] - feats[j * D + k]) as f64)
        .sum();
    if (rng.uniform() as f64) < 1.0 / (1.0 + (-u).exp()) {
        Answer::PreferA
    } else {
        Answer::PreferB
    }
}

/// Alignment after each stop (`stops` values; each stop asks `b` queries) for one seed.
fn run(seed: u64, mode: Mode, stops: usize, b: usize) -> Vec<f64> {
    let mut arena = Vec::new();
    let (task, mut p) = Task::start(seed, &mut arena);
    let (feats, w, mut user) = (task.feats, task.w, task.user);
    let mut out = Vec::new();
    let psi = |i: usize, j: usize| -> Vec<f32> {
        (0..D)
            .map(|k| feats[i * D + k] - feats[j * D + k])
            .collect()
    };
    for _ in 0..stops {
        let (mut first, mut second) = (vec![0usize; b], vec![0usize; b]);
        match mode {
            Mode::Sequential => {
                for _ in 0..b {
                    let set = p.sample_set().unwrap();
                    let mut qr = Rng::stream(0, StreamId::QUERY);
                    let c = query::best_pair(&set, &feats, Acquisition::InformationGain, &mut qr)
                        .unwrap();
                    let a = answer(&w, &feats, c.first, c.second, &mut user);
                    p.update(&psi(c.first, c.second), a).unwrap();
                }
            }
            Mode::Greedy | Mode::Dpp => {
                {
                    let set = p.sample_set().unwrap();
                    if mode == Mode::Greedy {
                        query::batch_pairs(&set, &feats, ALL_PAIRS, &mut first, &mut second)
                            .unwrap();
                    } else {
                        let dpp = DppConfig::aprel();
                        query::dpp_pairs(&set, &feats, ALL_PAIRS, &dpp, &mut first, &mut second)
                            .unwrap();
                    }
                }
                let mut psis = Vec::new();
                let mut answers = Vec::new();
                for (&i, &j) in first.iter().zip(&second) {
                    answers.push(answer(&w, &feats, i, j, &mut user));
                    psis.extend(psi(i, j));
                }
                p.update_many(&psis, &answers).unwrap();
            }
        }
        out.push(p.alignment(&w).unwrap() as f64);
    }
    out
}

fn main() {
    let seeds: u64 = aprel::arg(1, 24);
    let stops: usize = aprel::arg(2, 6);
    let b: usize = aprel::arg(3, 5);
    let t0 = std::time::Instant::now();
    let runs = |m| -> Vec<Vec<f64>> { (0..seeds).map(|s| run(2000 + s, m, stops, b)).collect() };
    let (seq, greedy, dpp) = (runs(Mode::Sequential), runs(Mode::Greedy), runs(Mode::Dpp));
    println!(
        "APReL task: N = {N}, d = {D}, softmax user beta = 1, M = {M}, batch b = {b}, {seeds} seeds ({:.1} s)",
        t0.elapsed().as_secs_f64()
    );
    println!("\nalignment cos(E[w], w_true) after each stop, mean ± s.e.");
    let mut t = String::from(
        "| queries | sequential (b = 1) | greedy batch | DPP batch | DPP − greedy (paired) |\n\
         |---|---|---|---|---|\n",
    );
    for s in 0..stops {
        let at = |r: &[Vec<f64>]| mean_se(&r.iter().map(|v| v[s]).collect::<Vec<_>>());
        let ((a, sa), (g, sg), (d, sd)) = (at(&seq), at(&greedy), at(&dpp));
        let diff: Vec<f64> = dpp.iter().zip(&greedy).map(|(x, y)| x[s] - y[s]).collect();
        let (dm, ds) = mean_se(&diff);
        let _ = writeln!(
            t,
            "| {} | {} | {} | {} | {} |",
            (s + 1) * b,
            pm(a, sa, 3, false),
            pm(g, sg, 3, false),
            pm(d, sd, 3, false),
            pm(dm, ds, 3, true)
        );
    }
    emit_table("batch.md", &t);
}
