//! APReL-style measurement of query types (issue 20): pairs against best-of-3 queries on
//! APReL's synthetic task family — `N = 40` candidate trajectories with standard-normal 5-D
//! features, a softmax (Plackett–Luce) user with `β = 1` and a hidden unit `w_true` — over
//! independent seeds. Each query is chosen by information gain (pairs: exhaustive best pair;
//! best-of-3: greedy triple, `query::greedy_choice`), answered by the simulated user, and the
//! posterior (particles, M = 512) updated; the alignment `cos(E[w], w_true)` is recorded per
//! query. Prints the mean ± standard error per query and per option shown.
//!
//! Run: `cargo run --release -p consim-core --example query_types [seeds] [queries]`
//! (defaults 24 seeds, 20 queries).

#[path = "common/aprel.rs"]
mod aprel;

use aprel::{mean_se, Task, D, M, N};
use consim_core::query::{self, Acquisition, ChoiceKind};
use consim_core::rng::{Rng, StreamId};

/// The softmax user's pick among `opts` (indices into `feats`), β = 1.
fn pick(w: &[f32], feats: &[f32], opts: &[usize], rng: &mut Rng) -> usize {
    let s: Vec<f64> = opts
        .iter()
        .map(|&i| (0..D).map(|k| w[k] as f64 * feats[i * D + k] as f64).sum())
        .collect();
    let mx = s.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let e: Vec<f64> = s.iter().map(|v| (v - mx).exp()).collect();
    let mut u = rng.uniform() as f64 * e.iter().sum::<f64>();
    for (j, v) in e.iter().enumerate() {
        u -= v;
        if u <= 0.0 {
            return j;
        }
    }
    opts.len() - 1
}

/// Alignment after each of `queries` queries of `k` options (2 = pairs) for one seed.
fn run(seed: u64, k: usize, queries: usize) -> Vec<f64> {
    let mut arena = Vec::new();
    let (task, mut p) = Task::start(seed, &mut arena);
    let (feats, w, mut user) = (task.feats, task.w, task.user);
    let mut out = Vec::new();
    for _ in 0..queries {
        {
            let set = p.sample_set().unwrap();
            let mut chosen = vec![0usize; k];
            if k == 2 {
                let mut qr = Rng::stream(0, StreamId::QUERY);
                let c =
                    query::best_pair(&set, &feats, Acquisition::InformationGain, &mut qr).unwrap();
                chosen = vec![c.first, c.second];
            } else {
                query::greedy_choice(&set, &feats, ChoiceKind::BestOf, &mut chosen).unwrap();
            }
            let best = pick(&w, &feats, &chosen, &mut user);
            let opts: Vec<f32> = chosen
                .iter()
                .flat_map(|&i| feats[i * D..(i + 1) * D].to_vec())
                .collect();
            p.update_choice(&opts, &[best], None).unwrap();
            out.push(p.alignment(&w).unwrap() as f64);
        }
    }
    out
}

fn main() {
    let seeds: u64 = aprel::arg(1, 24);
    let queries: usize = aprel::arg(2, 20);
    let runs = |k| -> Vec<Vec<f64>> { (0..seeds).map(|s| run(1000 + s, k, queries)).collect() };
    let (pairs, triples) = (runs(2), runs(3));
    let at = |r: &[Vec<f64>], q: usize| mean_se(&r.iter().map(|v| v[q - 1]).collect::<Vec<_>>());
    println!("APReL task: N = {N}, d = {D}, softmax user beta = 1, M = {M}, {seeds} seeds");
    println!("\nper query: alignment cos(E[w], w_true), mean +- s.e.");
    println!("| queries | pairs | best-of-3 | difference (3 - 2) |");
    println!("|---|---|---|---|");
    for q in [1, 2, 3, 5, 8, 10, 15, 20]
        .into_iter()
        .filter(|&q| q <= queries)
    {
        let (a, sa) = at(&pairs, q);
        let (b, sb) = at(&triples, q);
        let diff: Vec<f64> = pairs
            .iter()
            .zip(&triples)
            .map(|(p, t)| t[q - 1] - p[q - 1])
            .collect();
        let (dm, ds) = mean_se(&diff);
        println!("| {q} | {a:.3} +- {sa:.3} | {b:.3} +- {sb:.3} | {dm:+.3} +- {ds:.3} |");
    }
    println!("\nper option shown (pairs show 2 per query, best-of-3 show 3)");
    println!("| options shown | pairs | best-of-3 | difference (3 - 2) |");
    println!("|---|---|---|---|");
    for o in [6, 12, 18, 24, 30]
        .into_iter()
        .filter(|&o| o / 2 <= queries)
    {
        let (a, sa) = at(&pairs, o / 2);
        let (b, sb) = at(&triples, o / 3);
        let diff: Vec<f64> = pairs
            .iter()
            .zip(&triples)
            .map(|(p, t)| t[o / 3 - 1] - p[o / 2 - 1])
            .collect();
        let (dm, ds) = mean_se(&diff);
        println!("| {o} | {a:.3} +- {sa:.3} | {b:.3} +- {sb:.3} | {dm:+.3} +- {ds:.3} |");
    }
    for target in [0.8, 0.9] {
        let first = |r: &[Vec<f64>]| {
            let hits: Vec<f64> = r
                .iter()
                .map(|v| {
                    v.iter()
                        .position(|&a| a >= target)
                        .map_or(queries as f64 + 1.0, |i| i as f64 + 1.0)
                })
                .collect();
            mean_se(&hits)
        };
        let (a, sa) = first(&pairs);
        let (b, sb) = first(&triples);
        println!(
            "\nqueries to reach alignment {target}: pairs {a:.2} +- {sa:.2}, best-of-3 {b:.2} +- {sb:.2} (runs not reaching it count {})",
            queries + 1
        );
    }
}
