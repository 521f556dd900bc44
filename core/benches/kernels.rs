//! The core's f32 kernels against libm on the same inputs, in one run (issue 15, item 4):
//! `exp` / `log1p` / `log` over a slice of 1000 values (the information gain's loop length
//! at M = 1000), `sincos` over 1000 headings, and 1000 standard normals (the polar method
//! with the core's `log` against the former Box–Muller draw with libm's `logf` and `cosf`,
//! fed by the same generator).
//!
//! Run: `cargo bench -p consim-core --bench kernels` (`scripts/bench-kernels.sh` runs it with
//! the synthesis and candidate-set comparisons; figures in docs/bench-kernels.md).

use consim_core::math::{exp, log, trig};
use consim_core::rng::Rng;
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

const N: usize = 1000;

fn inputs(lo: f32, hi: f32) -> Vec<f32> {
    let mut r = Rng::from_seed(1);
    (0..N).map(|_| r.uniform_in(lo, hi)).collect()
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("kernels");
    // e^{-|z|} of the information gain: arguments in [-20, 0].
    let xs = inputs(-20.0, 0.0);
    let mut buf = xs.clone();
    g.bench_function("exp x1000: libm expf", |b| {
        b.iter(|| {
            buf.copy_from_slice(&xs);
            buf.iter_mut().for_each(|v| *v = libm::expf(*v));
            black_box(&buf);
        })
    });
    g.bench_function("exp x1000: core exp_slice", |b| {
        b.iter(|| {
            buf.copy_from_slice(&xs);
            exp::exp_slice(&mut buf);
            black_box(&buf);
        })
    });
    // ln(1 + e) with e in (0, 1].
    let es = inputs(0.0, 1.0);
    g.bench_function("log1p x1000: libm log1pf", |b| {
        b.iter(|| {
            buf.copy_from_slice(&es);
            buf.iter_mut().for_each(|v| *v = libm::log1pf(*v));
            black_box(&buf);
        })
    });
    g.bench_function("log1p x1000: core log1p_slice", |b| {
        b.iter(|| {
            buf.copy_from_slice(&es);
            log::log1p_slice(&mut buf);
            black_box(&buf);
        })
    });
    let ps = inputs(1.0e-6, 1.0);
    g.bench_function("log x1000: libm logf", |b| {
        b.iter(|| black_box(ps.iter().map(|&x| libm::logf(x)).sum::<f32>()))
    });
    g.bench_function("log x1000: core log", |b| {
        b.iter(|| black_box(ps.iter().map(|&x| log::log(x)).sum::<f32>()))
    });
    let hs = inputs(-7.0, 7.0);
    g.bench_function("sincos x1000: libm sincosf", |b| {
        b.iter(|| {
            black_box(
                hs.iter()
                    .map(|&x| {
                        let (s, c) = libm::sincosf(x);
                        s + c
                    })
                    .sum::<f32>(),
            )
        })
    });
    g.bench_function("sincos x1000: core sincos", |b| {
        b.iter(|| {
            black_box(
                hs.iter()
                    .map(|&x| {
                        let (s, c) = trig::sincos(x);
                        s + c
                    })
                    .sum::<f32>(),
            )
        })
    });
    let mut rng = Rng::from_seed(2);
    g.bench_function("normal x1000: Box-Muller, libm logf + cosf", |b| {
        b.iter(|| {
            let mut s = 0.0f32;
            for _ in 0..N {
                let u1 = rng.uniform_open0();
                let u2 = rng.uniform();
                s += libm::sqrtf(-2.0 * libm::logf(u1)) * libm::cosf(core::f32::consts::TAU * u2);
            }
            black_box(s)
        })
    });
    g.bench_function("normal x1000: core Rng::normal (polar, f32)", |b| {
        b.iter(|| {
            let mut s = 0.0f32;
            for _ in 0..N {
                s += rng.normal();
            }
            black_box(s)
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
