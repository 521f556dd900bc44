//! Calibration of folding K-way choice stages (issue 20; `consim_core::reward::fold`): a
//! learner whose evidence store is smaller than its best-of-3 answers folds the oldest
//! choice stages into the quadratic (Laplace) log-prior; here it is compared, answer for
//! answer, with a learner of the same seed that keeps every stage, both against the exact
//! posterior of all the answers (a grid over the unit ball in f64, Plackett–Luce
//! likelihood), in 2-D and 3-D over 12 seeds: the error of the goodness m (eq. 6.1) and of
//! the mean, and the signed error of m (a fold that over- or under-states the learner's
//! confidence shows up there). Prints the table of docs/results.md "The learner's K-way
//! queries" (and writes it to the file `CONSIM_TABLE_OUT` names, if set: `scripts/results.sh`
//! run 10 splices it).

#![allow(clippy::needless_range_loop)]

mod reward_common;
use consim_core::features::TrajectoryView;
use consim_core::learn::{Learner, LearnerConfig, Method};
use consim_core::reward::PosteriorConfig;
use consim_core::segment::{Criterion, SegmentConfig};
use reward_common::*;

/// Best-of-3 answers per seed (2 stored rows each: 160 rows through a 24-row store).
const ANSWERS: usize = 80;
/// Seeds (100..100 + SEEDS); `CONSIM_FOLD_SEEDS` lowers it (at least 2) for the quick check
/// of `scripts/results.sh --quick`.
const SEEDS: u64 = 12;
const K: usize = 3;

/// The seeds to run: `SEEDS`, or `CONSIM_FOLD_SEEDS` clamped to 2..=SEEDS.
fn seeds() -> u64 {
    std::env::var("CONSIM_FOLD_SEEDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .map_or(SEEDS, |n: u64| n.clamp(2, SEEDS))
}

fn config(d: usize, capacity: usize) -> LearnerConfig {
    let mut c =
        LearnerConfig::experiment(Method::Whole, SegmentConfig::new(Criterion::none()), 0.1, d);
    c.posterior = PosteriorConfig::particles(d, 512, capacity);
    c.synthesis.horizon = 0;
    c.max_steps = 1;
    c.max_candidates = 4;
    c.seed = 17;
    c
}

/// What one learner ends with: goodness m against `w_true`, mean, answers folded.
struct End {
    m: f64,
    mean: Vec<f64>,
    folded: u32,
}

/// A learner of `capacity` rows fed `evidence` (one-step options whose features are the
/// totals Φ) through `answer_choice`.
fn learn(d: usize, capacity: usize, evidence: &[(Vec<f32>, Vec<usize>, f64)], w: &[f32]) -> End {
    let cfg = config(d, capacity);
    let mut rows = vec![[0.0f32; 4]; cfg.rows_needed()];
    let mut words = vec![0u32; Learner::words_for(&cfg)];
    let mut l = Learner::new(cfg, &mut rows, &mut words).unwrap();
    let states = [[0.0f32, 0.0, 0.0, 1.0]];
    let actions = [0.0f32; 2];
    for (f, order, _) in evidence {
        let views: Vec<TrajectoryView<'_>> = f
            .chunks(d)
            .map(|phi| TrajectoryView::from_features(&states, &actions, phi, d).unwrap())
            .collect();
        l.answer_choice(&views, order).unwrap();
    }
    let mut mean = vec![0.0f32; d];
    l.mean(&mut mean).unwrap();
    End {
        m: l.goodness(w).unwrap() as f64,
        mean: mean.iter().map(|&v| v as f64).collect(),
        folded: l.state().folded(),
    }
}

/// Goodness m and mean of the grid posterior `(points, probs)`.
fn exact(d: usize, points: &[f64], probs: &[f64], w: &[f32]) -> (f64, Vec<f64>) {
    let nt = w.iter().map(|v| (*v as f64).powi(2)).sum::<f64>().sqrt();
    let (mut m, mut mean) = (0.0f64, vec![0.0f64; d]);
    for (p, x) in probs.iter().zip(points.chunks(d)) {
        for (o, v) in mean.iter_mut().zip(x) {
            *o += p * v;
        }
        let nx = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        if nx > 0.0 {
            m += p * x.iter().zip(w).map(|(a, &b)| a * b as f64).sum::<f64>() / (nx * nt);
        }
    }
    (m, mean)
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Mean and standard error.
fn mse(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

/// Per seed: (|m − exact| fold, keep; |E[w] − exact| fold, keep; m − exact fold, keep).
fn calibrate(d: usize, cells: usize, w: &[f32]) -> Vec<[f64; 6]> {
    (0..seeds())
        .map(|seed| {
            let ev = k_way_evidence(w, K, ANSWERS, false, 1.0, 100 + seed);
            let (points, probs) = grid(d, cells, &ev);
            let (em, emean) = exact(d, &points, &probs, w);
            let fold = learn(d, 24, &ev, w);
            let keep = learn(d, ANSWERS * (K - 1), &ev, w);
            assert!(
                fold.folded >= (ANSWERS * (K - 1) - 24) as u32,
                "{}",
                fold.folded
            );
            assert_eq!(keep.folded, 0);
            [
                (fold.m - em).abs(),
                (keep.m - em).abs(),
                dist(&fold.mean, &emean),
                dist(&keep.mean, &emean),
                fold.m - em,
                keep.m - em,
            ]
        })
        .collect()
}

/// Appends the table row of `label` to `table` and returns its eight mean ± s.e. pairs.
fn report(table: &mut String, label: &str, rows: &[[f64; 6]]) -> [(f64, f64); 8] {
    let col = |i: usize| rows.iter().map(|r| r[i]).collect::<Vec<_>>();
    let diff = |i: usize, j: usize| rows.iter().map(|r| r[i] - r[j]).collect::<Vec<_>>();
    let out = [
        mse(&col(0)),
        mse(&col(1)),
        mse(&diff(0, 1)),
        mse(&col(2)),
        mse(&col(3)),
        mse(&diff(2, 3)),
        mse(&col(4)),
        mse(&col(5)),
    ];
    let f = |(m, s): (f64, f64)| format!("{m:.4} ± {s:.4}").replace('-', "−");
    let row = format!(
        "| {label} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
        f(out[0]),
        f(out[1]),
        f(out[2]),
        f(out[3]),
        f(out[4]),
        f(out[5]),
        f(out[6]),
        f(out[7])
    );
    print!("{row}");
    *table += &row;
    out
}

#[test]
fn folding_best_of_3_stages_costs_little_against_the_exact_posterior() {
    let mut table = String::from(
        "| d | \\|m − exact\\| fold | keep | paired | \\|E[w] − exact\\| fold | keep | paired | \
         m − exact fold | keep |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    print!("{table}");
    for (d, cells, w) in [(2, 200, vec![0.6f32, -0.8]), (3, 60, vec![0.5, -0.6, 0.3])] {
        let rows = calibrate(d, cells, &w);
        let r = report(&mut table, &format!("{d}-D"), &rows);
        // Stated margins (docs/results.md): the fold's mean errors stay within 0.02 in m and
        // 0.06 in E[w] of the exact posterior, and within 0.015 / 0.04 of keeping every
        // stage (paired by seed).
        assert!(r[0].0 < 0.02, "{d}-D |m − exact| {:?}", r[0]);
        assert!(r[2].0 < 0.015, "{d}-D paired m {:?}", r[2]);
        assert!(r[3].0 < 0.06, "{d}-D |E[w] − exact| {:?}", r[3]);
        assert!(r[5].0 < 0.04, "{d}-D paired E[w] {:?}", r[5]);
    }
    // The markdown table for `scripts/results.sh` run 10, written after the assertions hold.
    if let Ok(f) = std::env::var("CONSIM_TABLE_OUT") {
        std::fs::write(&f, &table).unwrap_or_else(|e| panic!("write {f}: {e}"));
    }
}
