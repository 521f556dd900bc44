//! Issue 7 check: on overtaking, over 20 fixed seeds, preferences over segments reach
//! m ≥ 0.9 (eq. 6.1) in fewer queries than preferences over whole trajectories, and the
//! selective method asks exactly one answer per query. Loop: core/examples/experiment/active.rs
//! (information gain, joint segmentation, 256 particles; a run that never reaches 0.9 counts
//! as N + 1 queries).
//!
//! Two checks, because the two segment methods help for different reasons (docs/results.md):
//! - synthesised queries (thesis section 5.4, the main program's default) and the B-Pref
//!   *myopic* user (γ = 0.99 per step), whose judgement of a long trajectory under-weights its
//!   early steps — the temporal credit-assignment problem segmentation is meant to solve
//!   (thesis section 5.5): both segment methods need fewer queries than whole trajectories.
//!   40 seeds (0..19, the seeds of docs/results.md, and 1000..1019), 40 queries. Stated
//!   margins: on average every segment ≥ 8 queries fewer than whole, and both segment methods
//!   end higher, m after 40 queries ≥ 0.05 above whole. Measured (f32 kernels): whole 36.1,
//!   every 20.7, selective 35.0 queries to m ≥ 0.9; m@40 whole 0.745, every 0.925, selective
//!   0.888. The selective method's gain in queries to m ≥ 0.9 (1.1 here, 2.2 with libm's
//!   functions before, whose bits gave other random draws) is within the spread over seeds, so
//!   it is not asserted; its m@40 margin (0.14) is.
//! - candidate-set queries and a user who judges the summed features exactly as the learner
//!   models (eq. 5.7), seeds 1000..1019, 80 queries: every segment ≥ 10 queries fewer than
//!   whole (measured 48.2 vs 79.8); the
//!   selective method is not asserted there, as it measures no better than whole
//!   (79.9 vs 79.8, within the spread).
#[path = "../../core/examples/experiment/active.rs"]
mod active;

use consim_core::query::Acquisition;
use consim_core::scenario::Scenario;
use consim_core::segment::PairMode;

const SEEDS: u64 = 20;
const ITERS: usize = 80;
const SYNTH_ITERS: usize = 40;

/// Per method: mean queries to m ≥ 0.9 and mean final m over `seeds`, checking the answer
/// counts.
fn mean_queries(
    seeds: &[u64],
    synth: bool,
    user_gamma: f32,
    iterations: usize,
) -> ([f64; 3], [f64; 3]) {
    let (mut q, mut last) = ([0.0f64; 3], [0.0f64; 3]);
    let n = seeds.len() as f64;
    for &seed in seeds {
        let cfg = active::RunConfig {
            scenario: Scenario::Overtaking,
            seed,
            iterations,
            samples: 256,
            candidates: 16,
            acquisition: Acquisition::InformationGain,
            mode: PairMode::Joint,
            synth,
            user_gamma,
            selective_pair: active::SelectivePair::JointInformation,
            model: active::Model::Summing,
            model_queries: true,
            model_samples: active::GRID_SAMPLES,
            exact_samples: 0,
            teacher: active::Teacher::default(),
        };
        let curves = active::run(&cfg, |_| {}).expect("loop runs");
        for k in 0..3 {
            let first = active::queries_to(&curves[k], 0.9).unwrap_or(iterations + 1);
            q[k] += first as f64 / n;
            last[k] += f64::from(curves[k][iterations].m) / n;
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
        "synth {synth}, user gamma {user_gamma}: mean queries to m >= 0.9: whole {:.1}, \
         every {:.1}, selective {:.1}; final m {:.3} {:.3} {:.3}",
        q[0], q[1], q[2], last[0], last[1], last[2]
    );
    (q, last)
}

#[test]
fn both_segment_methods_need_fewer_synthesised_queries_for_a_myopic_user() {
    let seeds: Vec<u64> = (0..SEEDS).chain(1000..1000 + SEEDS).collect();
    let (q, last) = mean_queries(&seeds, true, 0.99, SYNTH_ITERS);
    assert!(
        q[1] <= q[0] - 8.0,
        "every-segment {:.1} not 8 queries below whole {:.1}",
        q[1],
        q[0]
    );
    for k in 1..3 {
        assert!(
            last[k] >= last[0] + 0.05,
            "{}: m@{SYNTH_ITERS} {:.3} not 0.05 above whole {:.3}",
            active::METHODS[k].name(),
            last[k],
            last[0]
        );
    }
}

#[test]
fn every_segment_reaches_goodness_in_fewer_queries_with_candidate_queries() {
    let seeds: Vec<u64> = (1000..1000 + SEEDS).collect();
    let (q, _) = mean_queries(&seeds, false, 1.0, ITERS);
    assert!(
        q[1] <= q[0] - 10.0,
        "every-segment {:.1} not 10 queries below whole {:.1}",
        q[1],
        q[0]
    );
}

/// The thesis' selective method (`SelectivePair::WholeInformation`, thesis section 5.4) runs
/// beside the segment-aware one: whole and every segment do not depend on the switch (bit
/// for bit), the selective method does (its pair is synthesised for another objective), and
/// it still asks one answer per query.
#[test]
fn selective_pair_switch_changes_only_the_selective_method() {
    let run = |pair| {
        let cfg = active::RunConfig {
            scenario: Scenario::Overtaking,
            seed: 3,
            iterations: 4,
            samples: 64,
            candidates: 16,
            acquisition: Acquisition::InformationGain,
            mode: PairMode::Joint,
            synth: true,
            user_gamma: 1.0,
            selective_pair: pair,
            model: active::Model::Summing,
            model_queries: true,
            model_samples: active::GRID_SAMPLES,
            exact_samples: 0,
            teacher: active::Teacher::default(),
        };
        active::run(&cfg, |_| {}).expect("loop runs")
    };
    let joint = run(active::SelectivePair::JointInformation);
    let whole = run(active::SelectivePair::WholeInformation);
    let bits = |c: &[active::Point]| -> Vec<(u32, u32, usize)> {
        c.iter()
            .map(|p| (p.m.to_bits(), p.align.to_bits(), p.answers))
            .collect()
    };
    for k in 0..2 {
        assert_eq!(bits(&joint[k]), bits(&whole[k]), "{:?}", active::METHODS[k]);
    }
    assert_ne!(
        bits(&joint[2]),
        bits(&whole[2]),
        "selective pair switch had no effect"
    );
    for (it, p) in whole[2].iter().enumerate() {
        assert_eq!(p.answers, it, "one answer per query");
    }
}
