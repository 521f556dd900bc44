//! Benchmark of query synthesis (thesis section 5.4): time per synthesised query with 5
//! control intervals, H = 148 (the scenario's horizon; `CONSIM_BENCH_H` overrides), L-BFGS
//! with the default budget (three starts within 150 objective evaluations; one start with
//! its 50-evaluation share), information gain over a prior posterior of M = 100 and
//! M = 1000 samples, overtaking scenario. The scipy L-BFGS-B baseline with finite-difference
//! gradients on the same objective is `benches/scipy_synthesis_baseline.py`; both run side by
//! side in `scripts/bench-synthesis.sh`.
//!
//! Two modes:
//! - default: criterion (`cargo bench -p consim-core --bench synthesis`), three starts;
//! - `CONSIM_BENCH_QUERIES=N`: no criterion; for each M and for one and three starts, `N`
//!   timed queries after one warm-up, printing one line
//!   `rust M=<m> starts=<s> median_ms=<..> min_ms=<..> per_eval_us=<..> evals=<..>
//!   objective=<..>` each (per-evaluation time = median / evaluations used).

use consim_core::query::synthesis::{synthesize_for, QueryPair, SynthesisConfig, SynthesisWork};
use consim_core::reward::{Posterior, PosteriorConfig};
use consim_core::scenario::Scenario;
use consim_core::sim::World;
use criterion::{criterion_group, Criterion};
use std::hint::black_box;
use std::time::Instant;

/// The benchmark's world, posterior of `m` samples and configuration with `starts` starts.
struct Setup {
    world: World,
    cfg: SynthesisConfig,
    h: u32,
}

fn setup(starts: u32) -> Setup {
    let h: u32 = std::env::var("CONSIM_BENCH_H")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(148);
    let mut world = World::new(&Scenario::Overtaking.config()).unwrap();
    world.reset(1);
    let mut cfg = SynthesisConfig::for_vehicle(&world.config().vehicle);
    cfg.horizon = h;
    // The default budget per start (150 evaluations for 3 starts).
    cfg.evaluations = cfg.evaluations / cfg.starts * starts;
    cfg.starts = starts;
    Setup { world, cfg, h }
}

fn posterior_arena(m: usize) -> (PosteriorConfig, Vec<f32>) {
    let pc = PosteriorConfig::particles(5, m, 16);
    let arena = vec![0.0f32; pc.floats_needed()];
    (pc, arena)
}

fn quick(queries: usize) {
    for m in [100usize, 1000] {
        for starts in [1u32, 3] {
            let s = setup(starts);
            let (pc, mut arena) = posterior_arena(m);
            let post = Posterior::new(pc, &mut arena, 7).unwrap();
            let mut work_arena = vec![0.0f32; SynthesisWork::floats_needed(s.h as usize)];
            let mut out = Box::new(QueryPair::new());
            let mut run = || {
                let mut work = SynthesisWork::new(&mut work_arena).unwrap();
                synthesize_for(&s.world, &post, &s.cfg, &mut work, &mut out).unwrap()
            };
            let r = run();
            let mut ms: Vec<f64> = (0..queries.max(1))
                .map(|_| {
                    let t = Instant::now();
                    black_box(run());
                    t.elapsed().as_secs_f64() * 1e3
                })
                .collect();
            ms.sort_by(f64::total_cmp);
            let median = ms[ms.len() / 2];
            println!(
                "rust M={m} starts={starts} median_ms={median:.3} min_ms={:.3} per_eval_us={:.1} \
                 evals={} objective={:.5}",
                ms[0],
                median * 1e3 / f64::from(r.optimizer.evaluations.max(1)),
                r.optimizer.evaluations,
                r.value
            );
        }
    }
}

fn bench(c: &mut Criterion) {
    let s = setup(3);
    let mut work_arena = vec![0.0f32; SynthesisWork::floats_needed(s.h as usize)];
    let mut out = Box::new(QueryPair::new());
    for m in [100usize, 1000] {
        let (pc, mut arena) = posterior_arena(m);
        let post = Posterior::new(pc, &mut arena, 7).unwrap();
        let mut work = SynthesisWork::new(&mut work_arena).unwrap();
        let r = synthesize_for(&s.world, &post, &s.cfg, &mut work, &mut out).unwrap();
        eprintln!(
            "M={m} H={}: objective {:.4} nats, {} evaluations, best start {}",
            s.h, r.value, r.optimizer.evaluations, r.optimizer.best_start
        );
        c.bench_function(&format!("synthesis_ig_k5_h{}_m{m}_3starts", s.h), |b| {
            b.iter(|| {
                let mut work = SynthesisWork::new(&mut work_arena).unwrap();
                black_box(synthesize_for(&s.world, &post, &s.cfg, &mut work, &mut out).unwrap())
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}

fn main() {
    if let Some(n) = std::env::var("CONSIM_BENCH_QUERIES")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    {
        quick(n);
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
