//! Times the projected L-BFGS on chained Rosenbrock-20 from the standard start and prints one
//! line that `benches/scipy_lbfgs_baseline.py` puts next to scipy's L-BFGS-B:
//! `rust evaluations=<n> iterations=<k> value=<f> max_dev=<|x−1|∞> seconds_per_solve=<t>`.
//!
//! Run with `cargo run --release -p consim-core --example lbfgs_timing`.

use consim_core::optim::Lbfgs;
use std::hint::black_box;
use std::time::Instant;

#[path = "../benches/common/problems.rs"]
mod problems;
use problems::*;

fn main() {
    let mut opt = Lbfgs::<N, 10>::new(config()).unwrap();
    let (r, x) = solve_rosenbrock(&mut opt);
    let dev = x.iter().map(|v| (v - 1.0).abs()).fold(0.0f32, f32::max);
    // Repeat for at least 0.5 s and report the median of 15 batches.
    let t0 = Instant::now();
    let mut reps = 0u32;
    while t0.elapsed().as_secs_f64() < 0.05 {
        black_box(solve_rosenbrock(&mut opt));
        reps += 1;
    }
    let mut batches: Vec<f64> = (0..15)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..reps {
                black_box(solve_rosenbrock(&mut opt));
            }
            t.elapsed().as_secs_f64() / reps as f64
        })
        .collect();
    batches.sort_by(f64::total_cmp);
    println!(
        "rust evaluations={} iterations={} value={:e} max_dev={:e} termination={:?} seconds_per_solve={:e}",
        r.evaluations, r.iterations, r.value, dev, r.termination, batches[7]
    );
}
