//! The query-type loop of APReL's synthetic task family (issue 20), shared by the
//! `query_types` example and `tests/tests/experiment_query_types.rs`: queries chosen by
//! information gain (pairs: exhaustive best pair, `query::best_pair`; best-of-K: greedy
//! K-tuple, `query::greedy_choice`), answered by the softmax user, the posterior updated by
//! `Posterior::update_choice`, the alignment `cos(E[w], w_true)` recorded after each query.

use crate::aprel::{Task, D};
use consim_core::query::{self, Acquisition, ChoiceKind};
use consim_core::rng::{Rng, StreamId};

/// The softmax user's pick among `opts` (indices into `feats`), β = 1.
pub fn pick(w: &[f32], feats: &[f32], opts: &[usize], rng: &mut Rng) -> usize {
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
pub fn run(seed: u64, k: usize, queries: usize) -> Vec<f64> {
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

/// Per run, the number of queries after which the alignment first reaches `target`; a run
/// that never reaches it counts one more than its length.
pub fn queries_to(runs: &[Vec<f64>], target: f64) -> Vec<f64> {
    runs.iter()
        .map(|v| {
            v.iter()
                .position(|&a| a >= target)
                .map_or(v.len() as f64 + 1.0, |i| i as f64 + 1.0)
        })
        .collect()
}
