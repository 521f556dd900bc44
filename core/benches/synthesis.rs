//! Criterion benchmark of query synthesis (thesis section 5.4): time per synthesised query
//! with 5 control intervals, H = 148 (the scenario's horizon; `CONSIM_BENCH_H` overrides),
//! three L-BFGS starts within 300 objective evaluations, information gain over a prior
//! posterior of M = 100 and M = 1000 samples, overtaking scenario. The scipy L-BFGS-B
//! baseline with finite-difference gradients on the same objective is
//! `benches/scipy_synthesis_baseline.py`.

use consim_core::query::synthesis::{synthesize_for, QueryPair, SynthesisConfig, SynthesisWork};
use consim_core::reward::{Posterior, PosteriorConfig};
use consim_core::sim::{Scenario, World};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let h: u32 = std::env::var("CONSIM_BENCH_H")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(148);
    let mut world = World::new(&Scenario::Overtaking.config()).unwrap();
    world.reset(1);
    let mut cfg = SynthesisConfig::for_vehicle(&world.config().vehicle);
    cfg.horizon = h;
    cfg.starts = 3;
    cfg.evaluations = 300;
    let mut work_arena = vec![0.0f32; SynthesisWork::floats_needed(h as usize)];
    let mut out = Box::new(QueryPair::new());
    for m in [100usize, 1000] {
        let pc = PosteriorConfig::particles(5, m, 16);
        let mut arena = vec![0.0f32; pc.floats_needed()];
        let post = Posterior::new(pc, &mut arena, 7).unwrap();
        let mut work = SynthesisWork::new(&mut work_arena).unwrap();
        let r = synthesize_for(&world, &post, &cfg, &mut work, &mut out).unwrap();
        eprintln!(
            "M={m} H={h}: objective {:.4} nats, {} evaluations, best start {}",
            r.value, r.optimizer.evaluations, r.optimizer.best_start
        );
        c.bench_function(&format!("synthesis_ig_k5_h{h}_m{m}_3starts"), |b| {
            b.iter(|| {
                let mut work = SynthesisWork::new(&mut work_arena).unwrap();
                black_box(synthesize_for(&world, &post, &cfg, &mut work, &mut out).unwrap())
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
