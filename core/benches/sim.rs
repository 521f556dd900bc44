//! ConSim speed (issue 3): raw kinematic steps, world steps with the NPC (IDM + collision),
//! expert episodes, and reward features per trajectory (H = 148).
//!
//! Anchors measured on this machine kind (research/pilco-sim-anchors.md section 7):
//! highway-env 1.12 env step ≈ 227 steps/s (2 lanes, 1 NPC, 10 Hz), raw `Vehicle.step`
//! 60–330 k calls/s. `core/benches/highway_env_anchor.py` measures them again beside this
//! benchmark; the ratios are printed at the end from criterion's means.
//! Run: `cargo bench -p consim-core --bench sim`.

use consim_core::features::Features;
use consim_core::scenario::Scenario;
use consim_core::sim::vehicle::{self, VehicleParams};
use consim_core::sim::{Action, Expert, ExpertStyle, State, Step, Trajectory, World};
use criterion::{criterion_group, Criterion, Throughput};
use std::hint::black_box;
use std::time::Instant;

fn vehicle_step(c: &mut Criterion) {
    let p = VehicleParams::DEFAULT;
    let mut g = c.benchmark_group("vehicle");
    g.throughput(Throughput::Elements(1000));
    g.bench_function("step_x1000", |b| {
        b.iter(|| {
            let mut s = State::new(0.0, 0.0, 0.0, 10.0);
            let u = black_box(Action::new(0.05, 0.2));
            for _ in 0..1000 {
                s = vehicle::step(&p, &s, &u);
            }
            black_box(s)
        })
    });
    g.finish();
}

fn world_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("world");
    g.throughput(Throughput::Elements(148));
    for s in [Scenario::Overtaking, Scenario::Roundabout] {
        let mut w = World::new(&s.config()).unwrap();
        g.bench_function(format!("{}_episode_148_steps", s.name()), |b| {
            b.iter(|| {
                w.reset(1);
                let u = black_box(Action::new(0.0, 0.5));
                for _ in 0..148 {
                    if w.step(&u).is_err() {
                        break;
                    }
                }
                black_box(w.ego().x)
            })
        });
        let mut w = World::new(&s.config()).unwrap();
        let style = ExpertStyle::default_for(s);
        g.bench_function(format!("{}_expert_episode_148_steps", s.name()), |b| {
            let mut t: Trajectory<[Step; 148]> = Trajectory::new();
            b.iter(|| {
                w.reset(3);
                let mut e = Expert::new(&style, 3).unwrap();
                black_box(t.record_expert(&mut w, &mut e).unwrap())
            })
        });
    }
    g.finish();
}

fn features(c: &mut Criterion) {
    let mut g = c.benchmark_group("features");
    g.throughput(Throughput::Elements(148));
    for s in Scenario::ALL {
        let cfg = s.config();
        let mut w = World::new(&cfg).unwrap();
        let mut e = Expert::new(&ExpertStyle::default_for(s), 5).unwrap();
        let mut t: Trajectory<[Step; 148]> = Trajectory::new();
        t.record_expert(&mut w, &mut e).unwrap();
        let f = Features::new(&cfg).unwrap();
        g.bench_function(format!("{}_phi_sum_148", s.name()), |b| {
            b.iter(|| black_box(f.sum(black_box(t.steps()), 0, 148).unwrap()))
        });
    }
    g.finish();
}

/// A plain timing of the two headline rates for the ratio summary (median of 5 runs).
fn rate(mut f: impl FnMut() -> usize) -> f64 {
    let mut rates = Vec::new();
    for _ in 0..5 {
        let t0 = Instant::now();
        let mut n = 0usize;
        while t0.elapsed().as_secs_f64() < 0.2 {
            n += f();
        }
        rates.push(n as f64 / t0.elapsed().as_secs_f64());
    }
    rates.sort_by(|a, b| a.total_cmp(b));
    rates[2]
}

fn summary() {
    let p = VehicleParams::DEFAULT;
    let raw = rate(|| {
        let mut s = State::new(0.0, 0.0, 0.0, 10.0);
        let u = black_box(Action::new(0.05, 0.2));
        for _ in 0..10_000 {
            s = vehicle::step(&p, &s, &u);
        }
        black_box(s);
        10_000
    });
    let mut w = World::new(&Scenario::Overtaking.config()).unwrap();
    let env = rate(|| {
        w.reset(1);
        let mut obs = [0.0f32; 6];
        let u = black_box(Action::new(0.0, 0.5));
        let mut n = 0;
        for _ in 0..148 {
            if w.step_observe(&u, &mut obs).is_err() {
                break;
            }
            n += 1;
        }
        black_box(obs);
        n
    });
    let f = Features::new(&Scenario::Roundabout.config()).unwrap();
    let mut wr = World::new(&Scenario::Roundabout.config()).unwrap();
    let mut e = Expert::new(&ExpertStyle::default_for(Scenario::Roundabout), 1).unwrap();
    let mut t: Trajectory<[Step; 148]> = Trajectory::new();
    t.record_expert(&mut wr, &mut e).unwrap();
    let feat = rate(|| {
        black_box(f.sum(black_box(t.steps()), 0, 148).unwrap());
        1
    });
    let hw_env = std::env::var("HIGHWAY_ENV_STEPS_PER_S")
        .ok()
        .and_then(|v| v.parse::<f64>().ok())
        .unwrap_or(227.0);
    let hw_raw = std::env::var("HIGHWAY_ENV_VEHICLE_STEPS_PER_S")
        .ok()
        .and_then(|v| v.parse::<f64>().ok())
        .unwrap_or(330_000.0);
    println!("\n== ConSim vs highway-env (anchor values unless HIGHWAY_ENV_* are set) ==");
    println!("raw kinematic step:      {raw:>14.0} /s   highway-env Vehicle.step {hw_raw:>10.0} /s   ratio {:>8.0}x", raw / hw_raw);
    println!("env step (NPC+obs):      {env:>14.0} /s   highway-env env.step     {hw_env:>10.0} /s   ratio {:>8.0}x", env / hw_env);
    println!(
        "features Φ (H=148):      {feat:>14.0} trajectories/s ({:.1} ns per step)",
        1e9 / (feat * 148.0)
    );
}

criterion_group!(benches, vehicle_step, world_step, features);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    summary();
}
