//! Criterion benchmarks of the projected L-BFGS: chained Rosenbrock-20 from the standard start
//! and a 20-dimensional quadratic with condition number 1e4 (one full solve per iteration).
//! The scipy L-BFGS-B baseline on the same Rosenbrock is `benches/scipy_lbfgs_baseline.py`.

use consim_core::optim::Lbfgs;
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

#[path = "common/problems.rs"]
mod problems;
use problems::*;

fn bench(c: &mut Criterion) {
    let mut opt = Lbfgs::<N, 10>::new(config()).unwrap();
    let (r, x) = solve_rosenbrock(&mut opt);
    let dev = x.iter().map(|v| (v - 1.0).abs()).fold(0.0f32, f32::max);
    eprintln!("rosenbrock-20: {r:?}, max |x-1| = {dev:e}");
    c.bench_function("lbfgs_rosenbrock20", |b| {
        b.iter(|| black_box(solve_rosenbrock(&mut opt)))
    });

    let q = Quadratic::new();
    let (r, x) = solve_quadratic(&mut opt, &q);
    let err = x
        .iter()
        .zip(&q.c)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    eprintln!("quadratic-20 (cond 1e4): {r:?}, max |x-c| = {err:e}");
    c.bench_function("lbfgs_quadratic20_cond1e4", |b| {
        b.iter(|| black_box(solve_quadratic(&mut opt, &q)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
