//! Issue 7 check: on overtaking, over 20 fixed seeds, preferences over segments reach
//! m ≥ 0.9 (eq. 6.1) in fewer queries than preferences over whole trajectories, and the
//! selective method asks exactly one answer per query. Loop: core/examples/experiment/active.rs
//! (information gain, joint segmentation, 256 particles; a run that never reaches 0.9 counts
//! as N + 1 queries). Seeds 1000..1019 (docs/results.md reports seeds 0..19).
//!
//! Two checks, because the two segment methods help for different reasons (docs/results.md):
//! - synthesised queries (thesis section 5.4, the main program's default) and the B-Pref
//!   *myopic* user (γ = 0.99 per step), whose judgement of a long trajectory under-weights its
//!   early steps — the temporal credit-assignment problem segmentation is meant to solve
//!   (thesis section 5.5): both segment methods need fewer queries than whole trajectories.
//!   Stated margins: every segment ≥ 8 queries fewer, selective ≥ 3 queries fewer (measured on
//!   seeds 0..19: whole 38.7, every 21.7, selective 32.2 of 41).
//! - candidate-set queries and a user who judges the summed features exactly as the learner
//!   models (eq. 5.7): every segment ≥ 10 queries fewer than whole (measured 51 vs 81); the
//!   selective method is not asserted there, as it measures no better than whole
//!   (78.5 vs 81.0, within the spread).
#[path = "../../core/examples/experiment/active.rs"]
mod active;

use consim_core::query::Acquisition;
use consim_core::segment::PairMode;
use consim_core::sim::Scenario;

const SEEDS: u64 = 20;
const ITERS: usize = 80;
const SYNTH_ITERS: usize = 40;

/// Mean queries to m ≥ 0.9 per method over seeds 1000..1019, checking the answer counts.
fn mean_queries(synth: bool, user_gamma: f32, iterations: usize) -> [f64; 3] {
    let mut q = [0.0f64; 3];
    for seed in 0..SEEDS {
        let cfg = active::RunConfig {
            scenario: Scenario::Overtaking,
            seed: 1000 + seed,
            iterations,
            samples: 256,
            candidates: 16,
            acquisition: Acquisition::InformationGain,
            mode: PairMode::Joint,
            synth,
            user_gamma,
        };
        let curves = active::run(&cfg, |_| {}).expect("loop runs");
        for k in 0..3 {
            let n = active::queries_to(&curves[k], 0.9).unwrap_or(iterations + 1);
            q[k] += n as f64 / SEEDS as f64;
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
        "synth {synth}, user gamma {user_gamma}: mean queries to m >= 0.9: whole {:.1}, every {:.1}, selective {:.1}",
        q[0], q[1], q[2]
    );
    q
}

#[test]
fn both_segment_methods_need_fewer_synthesised_queries_for_a_myopic_user() {
    let q = mean_queries(true, 0.99, SYNTH_ITERS);
    assert!(
        q[1] <= q[0] - 8.0,
        "every-segment {:.1} not 8 queries below whole {:.1}",
        q[1],
        q[0]
    );
    assert!(
        q[2] <= q[0] - 3.0,
        "selective {:.1} not 3 queries below whole {:.1}",
        q[2],
        q[0]
    );
}

#[test]
fn every_segment_reaches_goodness_in_fewer_queries_with_candidate_queries() {
    let q = mean_queries(false, 1.0, ITERS);
    assert!(
        q[1] <= q[0] - 10.0,
        "every-segment {:.1} not 10 queries below whole {:.1}",
        q[1],
        q[0]
    );
}
