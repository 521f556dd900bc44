//! Reward-inference benchmarks (issue 4): time per answer update and per candidate-set query
//! choice at d = 5, M = 100 and M = 1000, N = 40 candidates (780 pairs), next to the APReL
//! anchor measured on this machine kind (DESIGN.md section 6: ≈ 6 s CPU per mutual-information
//! query choice at M = 100, ≈ 64 s at M = 1000; 0.2 s per belief update at 1 answer, 3.5 s at
//! 20 answers; ≈ 10× at M = 1000).
//!
//! Run: `cargo bench -p consim-core --bench reward` (add `-- --quick` for a short run).

use consim_core::query::{self, Acquisition};
use consim_core::reward::{
    Answer, Posterior, PosteriorConfig, PosteriorState, SimulatedUser, UserConfig,
};
use consim_core::rng::{Rng, StreamId};
use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use std::hint::black_box;

const D: usize = 5;
const N: usize = 40;
const W_TRUE: [f32; D] = [0.164, -0.098, 0.872, -0.436, -0.115];

fn candidates() -> Vec<f32> {
    let mut r = Rng::stream(2024, StreamId(60));
    (0..N * D).map(|_| r.normal()).collect()
}

/// A posterior after `answers` answers of a noisy user to random candidate pairs.
fn posterior_after(cfg: PosteriorConfig, answers: usize) -> (PosteriorState, Vec<f32>) {
    let feats = candidates();
    let mut arena = vec![0.0f32; cfg.floats_needed()];
    let mut p = Posterior::new(cfg, &mut arena, 1).unwrap();
    let mut user = SimulatedUser::new(&W_TRUE, UserConfig::noisy(1.0), 2).unwrap();
    let mut r = Rng::stream(3, StreamId(61));
    for _ in 0..answers {
        let i = r.below(N as u32) as usize;
        let j = (i + 1 + r.below(N as u32 - 1) as usize) % N;
        let psi: Vec<f32> = (0..D)
            .map(|k| feats[i * D + k] - feats[j * D + k])
            .collect();
        let a = user.answer(&psi).unwrap();
        p.update(&psi, a).unwrap();
    }
    (p.into_state(), arena)
}

fn bench(c: &mut Criterion) {
    let feats = candidates();
    for m in [100usize, 1000] {
        let mut g = c.benchmark_group(format!("reward d=5 M={m}"));
        let cfg = PosteriorConfig::particles(D, m, 256);
        let (st, arena) = posterior_after(cfg, 20);
        // A typical 21st answer (the reweighting alone, or with resample-move when the ESS
        // drops below M/2).
        let psi: Vec<f32> = (0..D)
            .map(|k| feats[3 * D + k] - feats[17 * D + k])
            .collect();
        g.bench_function("particles: update at 20 answers (typical)", |b| {
            b.iter_batched(
                || (st.clone(), arena.clone()),
                |(s, mut a)| {
                    let mut p = Posterior::attach(s, &mut a).unwrap();
                    p.update(black_box(&psi), Answer::PreferA).unwrap();
                    p.ess()
                },
                BatchSize::SmallInput,
            )
        });
        // Worst case: an answer against the current mean collapses the weights, forcing
        // systematic resampling and rejuvenation over all 21 answers.
        let mut mean = [0.0f32; D];
        Posterior::attach(st.clone(), &mut arena.clone())
            .unwrap()
            .mean_direction(&mut mean)
            .unwrap();
        let against: Vec<f32> = mean.iter().map(|x| -8.0 * x).collect();
        g.bench_function("particles: update at 20 answers (resample-move)", |b| {
            b.iter_batched(
                || (st.clone(), arena.clone()),
                |(s, mut a)| {
                    let mut p = Posterior::attach(s, &mut a).unwrap();
                    p.update(black_box(&against), Answer::PreferA).unwrap();
                    assert!(p.state().resamples() > st.resamples());
                    p.ess()
                },
                BatchSize::SmallInput,
            )
        });
        // The thesis baseline: Metropolis re-run over all answers (Bıyık defaults: burn-in
        // 1000, thinning 50), like APReL's full restart.
        let mcfg = PosteriorConfig::metropolis(D, m, 256);
        let (mst, marena) = posterior_after(mcfg, 20);
        g.bench_function(
            "metropolis (burn 1000, thin 50): update at 20 answers",
            |b| {
                b.iter_batched(
                    || (mst.clone(), marena.clone()),
                    |(s, mut a)| {
                        let mut p = Posterior::attach(s, &mut a).unwrap();
                        p.update(black_box(&psi), Answer::PreferA).unwrap();
                        p.state().acceptance()
                    },
                    BatchSize::SmallInput,
                )
            },
        );
        let mut a = arena.clone();
        let p = Posterior::attach(st.clone(), &mut a).unwrap();
        let mut rng = Rng::stream(4, StreamId::QUERY);
        g.bench_function("best pair of N=40 (780 pairs), information gain", |b| {
            b.iter(|| {
                query::best_pair(
                    &view(p.samples(), p.weights(), D, 1.0),
                    black_box(&feats),
                    Acquisition::InformationGain,
                    &mut rng,
                )
                .unwrap()
            })
        });
        g.bench_function("best pair of N=40 (780 pairs), volume removal", |b| {
            b.iter(|| {
                query::best_pair(
                    &view(p.samples(), p.weights(), D, 1.0),
                    black_box(&feats),
                    Acquisition::VolumeRemoval,
                    &mut rng,
                )
                .unwrap()
            })
        });
        let psis: Vec<f32> = feats[..8 * D]
            .iter()
            .zip(&feats[8 * D..16 * D])
            .map(|(a, b)| a - b)
            .collect();
        g.bench_function("joint information of K=8 segments (256 patterns)", |b| {
            b.iter(|| {
                query::joint_information(&view(p.samples(), p.weights(), D, 1.0), black_box(&psis))
                    .unwrap()
            })
        });
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);

/// The validated posterior view of `(samples, weights, dim, beta)` (panics on bad input).
fn view<'a>(s: &'a [f32], w: &'a [f32], d: usize, beta: f32) -> consim_core::reward::SampleSet<'a> {
    consim_core::reward::SampleSet::new(s, w, d, beta).unwrap()
}
