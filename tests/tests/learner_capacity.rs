//! Past the evidence capacity (issue 13): a learner whose store holds 64 answers runs 1000
//! answers by folding old answers into a quadratic (Laplace) log-prior
//! (`consim_core::reward::fold`), in bounded memory, and its posterior stays close to the
//! exact posterior of all 1000 answers (a grid over the unit ball, f64) — about as close as
//! a learner whose store holds all 1000.
//!
//! Prints the figures reported in docs/learner-capacity.md.

use consim_core::features::TrajectoryView;
use consim_core::learn::{Learner, LearnerConfig, Method};
use consim_core::query::Acquisition;
use consim_core::reward::{Answer, PosteriorConfig};
use consim_core::rng::{Rng, StreamId};
use consim_core::segment::{Criterion, SegmentConfig};

const D: usize = 3;
const W_TRUE: [f32; D] = [0.5, -0.6, 0.3];
const ANSWERS: usize = 1000;

fn config(capacity: usize, samples: usize) -> LearnerConfig {
    let mut c =
        LearnerConfig::experiment(Method::Whole, SegmentConfig::new(Criterion::none()), 0.1, D);
    c.posterior = PosteriorConfig::particles(D, samples, capacity);
    c.acquisition = Acquisition::InformationGain;
    c.synthesis.horizon = 0;
    c.max_steps = 1;
    c.max_candidates = 6;
    c.seed = 21;
    c
}

struct Run {
    mean: [f32; D],
    m: f32,
    history: Vec<([f32; D], f32)>,
    folded: u32,
}

/// 1000 queries from 6 one-step candidates with standard-normal-ish features (uniform in
/// [−1, 1]), answered by a noisy-rational user (β = 1) with `W_TRUE`.
fn run(cfg: LearnerConfig) -> Run {
    let mut rows = vec![[0.0f32; 4]; cfg.rows_needed()];
    let mut words = vec![0u32; Learner::words_for(&cfg)];
    let mut l = Learner::new(cfg, &mut rows, &mut words).unwrap();
    let mut cand_rng = Rng::stream(5, StreamId::USER_DEFINED);
    let mut user = Rng::stream(6, StreamId::USER);
    let mut history = vec![];
    let states = [[0.0f32, 0.0, 0.0, 1.0]];
    let actions = [0.0f32; 2];
    for _ in 0..ANSWERS {
        let feats: Vec<[f32; D]> = (0..6)
            .map(|_| [0; D].map(|_| cand_rng.uniform_in(-1.0, 1.0)))
            .collect();
        let views: Vec<TrajectoryView<'_>> = feats
            .iter()
            .map(|f| TrajectoryView::from_features(&states, &actions, f, D).unwrap())
            .collect();
        l.next_query_from_candidates(&views).unwrap();
        let q = l.question(0).unwrap();
        let mut psi = [0.0f32; D];
        psi.copy_from_slice(q.psi);
        let z: f32 = psi.iter().zip(W_TRUE).map(|(a, b)| a * b).sum();
        let p = 1.0 / (1.0 + (-z).exp());
        let a = if user.uniform() < p {
            Answer::PreferA
        } else {
            Answer::PreferB
        };
        l.answer(&[a]).unwrap();
        history.push((psi, a.sign()));
    }
    let mut mean = [0.0f32; D];
    l.mean(&mut mean).unwrap();
    Run {
        mean,
        m: l.goodness(&W_TRUE).unwrap(),
        history,
        folded: l.state().folded(),
    }
}

/// The exact posterior of `history` (uniform prior on the unit ball, σ likelihood, β = 1) on
/// a grid of spacing 2/(n−1) in f64: its mean and goodness m.
fn exact(history: &[([f32; D], f32)], n: usize) -> ([f64; D], f64) {
    let step = 2.0 / (n - 1) as f64;
    let mut logp = vec![];
    let mut pts = vec![];
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let w = [
                    -1.0 + i as f64 * step,
                    -1.0 + j as f64 * step,
                    -1.0 + k as f64 * step,
                ];
                if w.iter().map(|v| v * v).sum::<f64>() > 1.0 {
                    continue;
                }
                let mut l = 0.0f64;
                for (psi, s) in history {
                    let z: f64 =
                        psi.iter().zip(&w).map(|(a, b)| *a as f64 * b).sum::<f64>() * *s as f64;
                    l -= if z > 0.0 {
                        (-z).exp().ln_1p()
                    } else {
                        -z + z.exp().ln_1p()
                    };
                }
                logp.push(l);
                pts.push(w);
            }
        }
    }
    let mx = logp.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let (mut z, mut mean, mut m) = (0.0, [0.0f64; D], 0.0);
    let nt = W_TRUE
        .iter()
        .map(|v| (*v as f64).powi(2))
        .sum::<f64>()
        .sqrt();
    for (l, w) in logp.iter().zip(&pts) {
        let p = (l - mx).exp();
        z += p;
        for (o, v) in mean.iter_mut().zip(w) {
            *o += p * v;
        }
        let nw = w.iter().map(|v| v * v).sum::<f64>().sqrt();
        if nw > 0.0 {
            m += p * w.iter().zip(W_TRUE).map(|(a, b)| a * b as f64).sum::<f64>() / (nw * nt);
        }
    }
    (mean.map(|v| v / z), m / z)
}

fn dist(a: &[f32; D], b: &[f64; D]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (*x as f64 - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[test]
fn thousand_answers_past_a_64_answer_store_stay_close_to_the_exact_posterior() {
    let folded = run(config(64, 256));
    assert!(folded.folded >= ANSWERS as u32 - 64, "folds happened");
    let full = run(config(ANSWERS, 256));
    assert_eq!(full.folded, 0);
    let (em, eg) = exact(&folded.history, 61);
    let (fm, fg) = exact(&full.history, 61);
    let d_fold = dist(&folded.mean, &em);
    let d_full = dist(&full.mean, &fm);
    let n_exact = em.iter().map(|v| v * v).sum::<f64>().sqrt();
    println!(
        "capacity 64, 1000 answers: |E[w] − exact| = {d_fold:.4} (|exact E[w]| = {n_exact:.3}), \
         |m − exact m| = {:.4} (m = {:.4}, exact {:.4}); all stored: {d_full:.4}, {:.4}",
        (folded.m as f64 - eg).abs(),
        folded.m,
        eg,
        (full.m as f64 - fg).abs()
    );
    // Stated distances (docs/learner-capacity.md): within 0.05 in E[w] and 0.01 in m.
    assert!(d_fold < 0.05, "mean distance {d_fold}");
    assert!(
        (folded.m as f64 - eg).abs() < 0.01,
        "goodness {} vs {eg}",
        folded.m
    );
}
