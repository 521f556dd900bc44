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
#[path = "common/query_types.rs"]
mod query_types;

use aprel::{mean_se, D, M, N};
use query_types::{queries_to, run};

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
    // Queries (and options shown) to reach an alignment, per seed.
    for target in [0.8, 0.9] {
        let (hp, ht) = (queries_to(&pairs, target), queries_to(&triples, target));
        let (a, sa) = mean_se(&hp);
        let (b, sb) = mean_se(&ht);
        let dq: Vec<f64> = hp.iter().zip(&ht).map(|(p, t)| t - p).collect();
        let (dm, ds) = mean_se(&dq);
        let dopt: Vec<f64> = hp.iter().zip(&ht).map(|(p, t)| 3.0 * t - 2.0 * p).collect();
        let (om, os) = mean_se(&dopt);
        let never = |h: &[f64]| h.iter().filter(|&&x| x > queries as f64).count();
        println!(
            "\nalignment {target}: queries pairs {a:.2} +- {sa:.2}, best-of-3 {b:.2} +- {sb:.2}, paired difference (3 - 2) {dm:+.2} +- {ds:.2} ({:.1} s.e.); options shown pairs {:.1} +- {:.1}, best-of-3 {:.1} +- {:.1}, paired difference {om:+.1} +- {os:.1} ({:.1} s.e.); runs never reaching it (count {}): pairs {}, best-of-3 {}",
            dm / ds,
            2.0 * a,
            2.0 * sa,
            3.0 * b,
            3.0 * sb,
            om / os,
            queries + 1,
            never(&hp),
            never(&ht)
        );
    }
}
