//! APReL's check of issue 20 on its synthetic task family (`N = 40` candidates,
//! standard-normal 5-D features, softmax user β = 1): best-of-3 queries reach alignment 0.9
//! in fewer *queries* than pairs. 60 seeds (1000..1059), 30 queries each; the paired
//! per-seed difference of the queries needed (best-of-3 − pairs; a run that never reaches
//! 0.9 counts 31) measured −4.18 ± 1.02 (4.1 standard errors, docs/results.md "Query
//! types"); the test asserts a difference of at least 2 queries and at least 2 standard
//! errors — both with about 2 standard errors of room. Per option shown there is no such
//! gain (the table in docs/results.md), so nothing is asserted there.
#[path = "../../core/examples/common/aprel.rs"]
#[allow(dead_code)]
mod aprel;
#[path = "../../core/examples/common/query_types.rs"]
mod query_types;

use query_types::{queries_to, run};

#[test]
fn best_of_3_reaches_alignment_in_fewer_queries_than_pairs() {
    let (seeds, queries, target) = (1000..1060u64, 30, 0.9);
    let runs = |k| -> Vec<Vec<f64>> { seeds.clone().map(|s| run(s, k, queries)).collect() };
    let (pairs, triples) = (runs(2), runs(3));
    let (hp, ht) = (queries_to(&pairs, target), queries_to(&triples, target));
    let diff: Vec<f64> = hp.iter().zip(&ht).map(|(p, t)| t - p).collect();
    let (m, se) = aprel::mean_se(&diff);
    println!("queries to {target}: best-of-3 - pairs = {m:+.2} +- {se:.2}");
    assert!(m <= -2.0, "paired difference {m:+.2} +- {se:.2}");
    assert!(m / se <= -2.0, "paired difference {m:+.2} +- {se:.2}");
}
