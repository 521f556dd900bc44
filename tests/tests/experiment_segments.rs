//! Issue 7 check: on overtaking, over 20 fixed seeds, preferences over segments reach
//! m ≥ 0.9 (eq. 6.1) in fewer queries than preferences over whole trajectories, and the
//! selective method asks exactly one answer per query. Loop: core/examples/experiment/active.rs
//! (candidate-set queries, information gain, joint segmentation, 256 particles, 16
//! candidates, 80 iterations; a run that never reaches 0.9 counts as 81 queries).
//!
//! Stated margins (measured 2026-12-15, docs/results.md): every-segment needs on average at
//! least 10 queries fewer than whole trajectories (measured 51 vs 81); the selective method
//! needs fewer on average (measured 78.5 vs 81 on seeds 0..19, 79.2 vs 80.7 on the seeds
//! 1000..1019 used here: a small gain, within noise, reported as such in docs/results.md).
#[path = "../../core/examples/experiment/active.rs"]
mod active;

use consim_core::query::Acquisition;
use consim_core::segment::PairMode;
use consim_core::sim::Scenario;

const SEEDS: u64 = 20;
const ITERS: usize = 80;

#[test]
fn segments_reach_goodness_in_fewer_queries_on_overtaking() {
    let mut q = [0.0f64; 3];
    for seed in 0..SEEDS {
        let cfg = active::RunConfig {
            scenario: Scenario::Overtaking,
            seed: 1000 + seed,
            iterations: ITERS,
            samples: 256,
            candidates: 16,
            acquisition: Acquisition::InformationGain,
            mode: PairMode::Joint,
            synth: false,
        };
        let curves = active::run(&cfg, |_| {}).expect("loop runs");
        for k in 0..3 {
            q[k] += active::queries_to(&curves[k], 0.9).unwrap_or(ITERS + 1) as f64 / SEEDS as f64;
            // Answers: whole and selective exactly one per query, every-segment at least one.
            for (it, p) in curves[k].iter().enumerate() {
                match active::METHODS[k] {
                    active::Method::Every => assert!(p.answers >= it),
                    _ => assert_eq!(p.answers, it, "one answer per query"),
                }
            }
        }
    }
    eprintln!(
        "mean queries to m >= 0.9: whole {:.1}, every {:.1}, selective {:.1}",
        q[0], q[1], q[2]
    );
    assert!(
        q[1] <= q[0] - 10.0,
        "every-segment {:.1} not 10 queries below whole {:.1}",
        q[1],
        q[0]
    );
    assert!(
        q[2] < q[0],
        "selective {:.1} not below whole {:.1}",
        q[2],
        q[0]
    );
}
