//! Benchmarks of the BNN dynamics model and the particle rollout (Algorithm 2) at the anchor
//! sizes of `pilco-sim-anchors.md` section 4/5 (K = 100, H = 148, dynamics 7-200-200-(2·5),
//! policy 5-200-200-2, f32, one thread), plus an embedded configuration (7-32-32-10, K = 32).
//!
//! Run: `cargo bench -p consim-core --bench bnn` (add `RUSTFLAGS="-C target-cpu=native"` for
//! AVX-512/AVX2 code; the bits do not change, as no sum is re-associated).
//! Compare with `core/benches/pytorch_baseline.py` run on the same machine.

use consim_core::bnn::mlp::{self, MlpShape};
use consim_core::bnn::{Bnn, BnnConfig, BnnState, Dataset, DatasetLayout};
use consim_core::rng::Rng;
use consim_core::rollout::{Policy, Rollout, RolloutConfig, RolloutState};
use criterion::{criterion_group, Criterion};
use std::hint::black_box;
use std::time::Duration;

const D: usize = 5;
const U: usize = 2;

fn filled_dataset(buf: &mut [f32], layout: DatasetLayout) -> Dataset<'_> {
    let mut ds = Dataset::new(layout, buf).unwrap();
    let mut r = Rng::from_seed(3);
    for _ in 0..layout.capacity {
        let mut x = [0.0f32; D];
        let mut u = [0.0f32; U];
        r.fill_normal(&mut x);
        r.fill_normal(&mut u);
        let xn = [
            x[0] + 0.1 * x[4],
            x[1] + 0.1 * x[2],
            x[2],
            x[3],
            x[4] + 0.1 * u[0],
        ];
        ds.push_transition(&x, &u, &xn).unwrap();
    }
    ds
}

/// CPU time of this thread in ns (Linux `/proc/thread-self/schedstat`), insensitive to other
/// processes sharing the core; `None` elsewhere.
fn thread_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

/// Prints min and median wall time and median thread CPU time of `reps` runs of `f` (stderr),
/// and a `BENCH name median min` line (stdout).
fn report(name: &str, reps: usize, mut f: impl FnMut()) {
    // `CONSIM_BNN_REPS=n` overrides the repetitions (e.g. 1 under callgrind).
    let reps = std::env::var("CONSIM_BNN_REPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(reps);
    f();
    let (mut wall, mut cpu) = (Vec::new(), Vec::new());
    for _ in 0..reps {
        let (t0, c0) = (std::time::Instant::now(), thread_cpu_ns());
        f();
        wall.push(t0.elapsed().as_secs_f64() * 1e3);
        if let (Some(a), Some(b)) = (c0, thread_cpu_ns()) {
            cpu.push((b - a) as f64 * 1e-6);
        }
    }
    wall.sort_by(|a, b| a.total_cmp(b));
    cpu.sort_by(|a, b| a.total_cmp(b));
    let med = |v: &[f64]| v.get(v.len() / 2).copied().unwrap_or(f64::NAN);
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    eprintln!(
        "{name}: wall min {:.3} ms, median {:.3} ms; thread CPU median {:.3} ms, min {:.3} ms ({} reps; loadavg {})",
        wall[0],
        med(&wall),
        med(&cpu),
        cpu.first().copied().unwrap_or(f64::NAN),
        reps,
        load.trim()
    );
    // Machine-readable line for scripts/bench-bnn.sh: name, wall median and min, thread CPU
    // median and min (ms; the CPU times are coarse for runs of a few ms).
    println!(
        "BENCH {} {:.3} {:.3} {:.3} {:.3}",
        name.replace(' ', "_"),
        med(&wall),
        wall[0],
        med(&cpu),
        cpu.first().copied().unwrap_or(f64::NAN)
    );
}

fn rollout_bench(c: Option<&mut Criterion>, name: &str, width: usize, k: usize, h: usize) {
    let mcfg = BnnConfig {
        batch: 100,
        max_samples: 32,
        ..BnnConfig::with_hidden(D, U, width, 2)
    };
    let mut mst = BnnState::new(mcfg, 1).unwrap();
    let mut marena = vec![0.0f32; mcfg.floats_needed()];
    let mut model = Bnn::init(&mut mst, &mut marena).unwrap();
    // Target std 0.05 (normalised deltas of a trained model are small), so that the
    // untrained net's rollout stays bounded; pytorch_baseline.py does the same.
    let params = model.params().to_vec();
    let (n_in, out_std) = (D + U, [0.05f32; D]);
    model
        .load(
            &params,
            &vec![0.0; n_in],
            &vec![1.0; n_in],
            &[0.0; D],
            &out_std,
        )
        .unwrap();
    let pshape = MlpShape::new(D, &[width, width], U);
    let mut pp = vec![0.0f32; pshape.param_count()];
    mlp::init_params(&pshape, &mut Rng::from_seed(2), &mut pp).unwrap();
    for v in pp.iter_mut() {
        *v *= 0.1;
    }
    let (lo, hi) = ([-5.0f32, -0.8], [5.0f32, 0.8]);
    let policy = Policy::new(pshape, &pp, &lo, &hi).unwrap();
    let cfg = RolloutConfig::new(&mcfg, pshape, k, h);
    let mut st = RolloutState::new(cfg).unwrap();
    let mut arena = vec![0.0f32; cfg.floats_needed()];
    let mut ro = Rollout::init(&mut st, &mut arena, 4).unwrap();
    let m0 = [0.0f32, 0.0, 1.0, 0.0, 0.5];
    let mut s0 = [0.0f32; D * D];
    for i in 0..D {
        s0[i * D + i] = 0.01;
    }
    eprintln!(
        "{name}: model arena {} B ({} params), rollout arena {} B",
        4 * mcfg.floats_needed(),
        mcfg.shape().param_count(),
        4 * cfg.floats_needed()
    );
    report(&format!("{name} rollout_forward_K{k}_H{h}"), 15, || {
        ro.run(&model, &policy, &m0, &s0).unwrap();
    });
    let means = ro.means().unwrap();
    eprintln!(
        "{name}: mean x_H {:?}, jitter used {}",
        &means[h * D..],
        ro.jitter_used()
    );
    let Some(c) = c else { return };
    let mut g = c.benchmark_group(name);
    g.sample_size(10).measurement_time(Duration::from_secs(4));
    g.bench_function(format!("rollout_forward_K{k}_H{h}"), |b| {
        b.iter(|| {
            ro.run(&model, &policy, black_box(&m0), black_box(&s0))
                .unwrap();
            black_box(ro.means().unwrap()[h * D]);
        })
    });
    g.finish();
}

fn train_bench(c: Option<&mut Criterion>, name: &str, width: usize, batch: usize) {
    let mcfg = BnnConfig {
        batch,
        max_samples: 32,
        ..BnnConfig::with_hidden(D, U, width, 2)
    };
    let layout = DatasetLayout {
        state_dim: D,
        action_dim: U,
        capacity: 1000,
    };
    let mut buf = vec![0.0f32; layout.floats_needed()];
    let ds = filled_dataset(&mut buf, layout);
    let mut mst = BnnState::new(mcfg, 1).unwrap();
    let mut marena = vec![0.0f32; mcfg.floats_needed()];
    let mut model = Bnn::init(&mut mst, &mut marena).unwrap();
    report(&format!("{name} train_step_batch{batch}"), 30, || {
        model.train(&ds, 1).unwrap();
    });
    let Some(c) = c else { return };
    let mut g = c.benchmark_group(name);
    g.sample_size(20).measurement_time(Duration::from_secs(3));
    // One call = refit normalisation (1000 rows) + one Adam step on `batch` rows.
    g.bench_function(format!("train_step_batch{batch}"), |b| {
        b.iter(|| black_box(model.train(&ds, 1).unwrap()))
    });
    g.bench_function("train_100_steps", |b| {
        b.iter(|| black_box(model.train(&ds, 100).unwrap()))
    });
    let mut r = Rng::from_seed(5);
    let (mut m, mut v) = ([0.0f32; D], [0.0f32; D]);
    g.bench_function("predict_1_sample", |b| {
        b.iter(|| {
            model
                .predict(black_box(&[0.1; D]), &[0.0; U], 1, &mut r, &mut m, &mut v)
                .unwrap();
            black_box(m[0])
        })
    });
    g.bench_function("predict_32_samples", |b| {
        b.iter(|| {
            model
                .predict(black_box(&[0.1; D]), &[0.0; U], 32, &mut r, &mut m, &mut v)
                .unwrap();
            black_box(m[0])
        })
    });
    g.finish();
}

/// The GEMM part alone: 2H forwards of K rows through the two 200×200 nets.
fn mlp_only() {
    let (k, h) = (100usize, 148usize);
    let dynamics = MlpShape::new(D + U, &[200, 200], 2 * D);
    let policy = MlpShape::new(D, &[200, 200], U);
    let mut r = Rng::from_seed(1);
    let mut pd = vec![0.0f32; dynamics.param_count()];
    let mut pp = vec![0.0f32; policy.param_count()];
    mlp::init_params(&dynamics, &mut r, &mut pd).unwrap();
    mlp::init_params(&policy, &mut r, &mut pp).unwrap();
    let mut xd = vec![0.0f32; k * (D + U)];
    let mut xp = vec![0.0f32; k * D];
    r.fill_normal(&mut xd);
    r.fill_normal(&mut xp);
    let mut md = vec![0.0f32; k * dynamics.hidden_total()];
    let mut mp = vec![0.0f32; k * policy.hidden_total()];
    mlp::draw_masks(&mut r, 0.1, &mut md).unwrap();
    mlp::draw_masks(&mut r, 0.1, &mut mp).unwrap();
    let mut ad = vec![0.0f32; k * dynamics.act_total()];
    let mut ap = vec![0.0f32; k * policy.act_total()];
    let mut run = || {
        for _ in 0..h {
            mlp::forward(&policy, &pp, &xp, k, Some(&mp), &mut ap).unwrap();
            mlp::forward(&dynamics, &pd, &xd, k, Some(&md), &mut ad).unwrap();
        }
        black_box(ad[0]);
    };
    report("mlp_only 2H forwards K100 H148", 10, &mut run);
}

fn anchor(c: &mut Criterion) {
    mlp_only();
    rollout_bench(Some(&mut *c), "anchor_200x200", 200, 100, 148);
    train_bench(Some(c), "anchor_200x200", 200, 100);
}

fn embedded(c: &mut Criterion) {
    rollout_bench(Some(&mut *c), "embedded_32x32", 32, 32, 25);
    train_bench(Some(c), "embedded_32x32", 32, 32);
}

criterion_group!(benches, anchor, embedded);

/// `CONSIM_BNN_QUICK=1`: only the min/median lines of the anchor size (used by
/// `scripts/bench-bnn.sh`), no criterion groups.
fn main() {
    if std::env::var_os("CONSIM_BNN_QUICK").is_some() {
        mlp_only();
        rollout_bench(None, "anchor_200x200", 200, 100, 148);
        train_bench(None, "anchor_200x200", 200, 100);
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
