//! APReL-style measurement of query types (issue 20): pairs against best-of-3 queries on
//! APReL's synthetic task family — `N = 40` candidate trajectories with standard-normal 5-D
//! features, a softmax (Plackett–Luce) user with `β = 1` and a hidden unit `w_true` — over
//! independent seeds. Each query is chosen by information gain (pairs: exhaustive best pair;
//! best-of-3: greedy triple, `query::greedy_choice`), answered by the simulated user, and the
//! posterior (particles, M = 512) updated; the alignment `cos(E[w], w_true)` is recorded per
//! query. Prints the mean ± standard error per query and per option shown, and the queries
//! and options shown to reach alignments 0.8 and 0.9, as the markdown tables of
//! docs/results.md "Query types" (with `--tables DIR` also written to `DIR/per-query.md`,
//! `per-option.md` and `to-alignment.md`, which `scripts/results.sh` run 10 splices).
//!
//! Run: `cargo run --release -p consim-core --example query_types [seeds] [queries]
//! [--tables DIR]` (defaults 24 seeds, 20 queries).

#[path = "common/aprel.rs"]
mod aprel;
#[path = "common/query_types.rs"]
mod query_types;

use aprel::{emit_table, mean_se, pm, D, M, N};
use query_types::{queries_to, run};
use std::fmt::Write as _;

fn main() {
    let seeds: u64 = aprel::arg(1, 24);
    let queries: usize = aprel::arg(2, 20);
    let runs = |k| -> Vec<Vec<f64>> { (0..seeds).map(|s| run(1000 + s, k, queries)).collect() };
    let (pairs, triples) = (runs(2), runs(3));
    let at = |r: &[Vec<f64>], q: usize| mean_se(&r.iter().map(|v| v[q - 1]).collect::<Vec<_>>());
    println!("APReL task: N = {N}, d = {D}, softmax user beta = 1, M = {M}, {seeds} seeds");
    println!("\nper query: alignment cos(E[w], w_true), mean ± s.e.");
    let mut s =
        String::from("| queries | pairs | best-of-3 | difference (3 − 2) |\n|---|---|---|---|\n");
    for q in [1, 2, 3, 5, 8, 10, 15, 20]
        .into_iter()
        .filter(|&q| q <= queries)
    {
        let diff: Vec<f64> = pairs
            .iter()
            .zip(&triples)
            .map(|(p, t)| t[q - 1] - p[q - 1])
            .collect();
        row(&mut s, q, at(&pairs, q), at(&triples, q), mean_se(&diff));
    }
    emit_table("per-query.md", &s);
    println!("\nper option shown (pairs show 2 per query, best-of-3 show 3)");
    let mut s = String::from(
        "| options shown | pairs | best-of-3 | difference (3 − 2) |\n|---|---|---|---|\n",
    );
    for o in [6, 12, 18, 24, 30]
        .into_iter()
        .filter(|&o| o / 2 <= queries)
    {
        let diff: Vec<f64> = pairs
            .iter()
            .zip(&triples)
            .map(|(p, t)| t[o / 3 - 1] - p[o / 2 - 1])
            .collect();
        row(
            &mut s,
            o,
            at(&pairs, o / 2),
            at(&triples, o / 3),
            mean_se(&diff),
        );
    }
    emit_table("per-option.md", &s);
    // Queries (and options shown) to reach an alignment, per seed.
    println!(
        "\nqueries and options shown to reach an alignment (unreached = {})",
        queries + 1
    );
    let mut s = String::from(
        "| alignment | queries: pairs | best-of-3 | difference | options: pairs | best-of-3 \
         | difference | never reached (pairs, best-of-3) |\n|---|---|---|---|---|---|---|---|\n",
    );
    for target in [0.8, 0.9] {
        let (hp, ht) = (queries_to(&pairs, target), queries_to(&triples, target));
        let (a, sa) = mean_se(&hp);
        let (b, sb) = mean_se(&ht);
        let dq: Vec<f64> = hp.iter().zip(&ht).map(|(p, t)| t - p).collect();
        let (dm, ds) = mean_se(&dq);
        let dopt: Vec<f64> = hp.iter().zip(&ht).map(|(p, t)| 3.0 * t - 2.0 * p).collect();
        let (om, os) = mean_se(&dopt);
        let never = |h: &[f64]| h.iter().filter(|&&x| x > queries as f64).count();
        let _ = writeln!(
            s,
            "| {target} | {} | {} | {} ({:.1} s.e.) | {} | {} | {} ({:.1} s.e.) | {}, {} |",
            pm(a, sa, 2, false),
            pm(b, sb, 2, false),
            pm(dm, ds, 2, true),
            (dm / ds).abs(),
            pm(2.0 * a, 2.0 * sa, 1, false),
            pm(3.0 * b, 3.0 * sb, 1, false),
            pm(om, os, 1, true),
            (om / os).abs(),
            never(&hp),
            never(&ht)
        );
    }
    emit_table("to-alignment.md", &s);
}

/// One row `| x | pairs | best-of-3 | difference |` of the per-query and per-option tables.
fn row(s: &mut String, x: usize, pairs: (f64, f64), triples: (f64, f64), diff: (f64, f64)) {
    let _ = writeln!(
        s,
        "| {x} | {} | {} | {} |",
        pm(pairs.0, pairs.1, 3, false),
        pm(triples.0, triples.1, 3, false),
        pm(diff.0, diff.1, 3, true)
    );
}
