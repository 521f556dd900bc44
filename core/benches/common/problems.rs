//! Benchmark problems shared by `benches/lbfgs.rs` and `examples/lbfgs_timing.rs` (f32, as the
//! optimiser sees them; the scipy baseline `benches/scipy_lbfgs_baseline.py` uses the same).
#![allow(dead_code, clippy::needless_range_loop)]

use consim_core::optim::{Lbfgs, LbfgsConfig, Report};
use consim_core::rng::Rng;

/// Dimension of the benchmark problems.
pub const N: usize = 20;

/// Chained Rosenbrock `Σ_{i<n−1} 100 (x_{i+1} − x_i²)² + (1 − x_i)²` and its gradient.
pub fn rosenbrock(x: &[f32], g: &mut [f32]) -> consim_core::Result<f32> {
    let n = x.len();
    g.fill(0.0);
    let mut f = 0.0f32;
    for i in 0..n - 1 {
        let t = x[i + 1] - x[i] * x[i];
        let u = 1.0 - x[i];
        f += 100.0 * t * t + u * u;
        g[i] += -400.0 * x[i] * t - 2.0 * u;
        g[i + 1] += 200.0 * t;
    }
    Ok(f)
}

/// Standard start of the chained Rosenbrock: (−1.2, 1, −1.2, 1, …).
pub fn rosenbrock_start() -> [f32; N] {
    core::array::from_fn(|i| if i % 2 == 0 { -1.2 } else { 1.0 })
}

/// `½ (x − c)ᵀ A (x − c)`, `A = Qᵀ diag(λ) Q` with `λ` log-spaced in `[1, 1e4]` and `Q` a
/// product of two Householder reflections (seed 0); `c` uniform in `[−1, 1]`.
pub struct Quadratic {
    pub a: [[f32; N]; N],
    pub c: [f32; N],
}

impl Quadratic {
    pub fn new() -> Quadratic {
        let mut rng = Rng::from_seed(0);
        let mut q = [[0.0f64; N]; N];
        for i in 0..N {
            q[i][i] = 1.0;
        }
        for _ in 0..2 {
            let mut v = [0.0f64; N];
            v.iter_mut().for_each(|a| *a = rng.normal() as f64);
            let norm = v.iter().map(|a| a * a).sum::<f64>().sqrt();
            v.iter_mut().for_each(|a| *a /= norm);
            for j in 0..N {
                let d: f64 = (0..N).map(|i| v[i] * q[i][j]).sum();
                for i in 0..N {
                    q[i][j] -= 2.0 * v[i] * d;
                }
            }
        }
        let mut a = [[0.0f32; N]; N];
        for i in 0..N {
            for j in 0..N {
                a[i][j] = (0..N)
                    .map(|k| q[k][i] * 1e4f64.powf(k as f64 / (N - 1) as f64) * q[k][j])
                    .sum::<f64>() as f32;
            }
        }
        let c = core::array::from_fn(|_| rng.uniform_in(-1.0, 1.0));
        Quadratic { a, c }
    }

    pub fn eval(&self, x: &[f32], g: &mut [f32]) -> consim_core::Result<f32> {
        let mut d = [0.0f32; N];
        for i in 0..N {
            d[i] = x[i] - self.c[i];
        }
        let mut f = 0.0f32;
        for i in 0..N {
            g[i] = consim_core::math::kernel::dot(&self.a[i], &d);
            f += 0.5 * d[i] * g[i];
        }
        Ok(f)
    }
}

/// The configuration the benchmarks use: scipy's `pgtol = 1e-5`, `m = 10`.
pub fn config() -> LbfgsConfig {
    LbfgsConfig {
        max_iterations: 15_000,
        max_evaluations: 15_000,
        gradient_tolerance: 1e-5,
        ..LbfgsConfig::DEFAULT
    }
}

/// One Rosenbrock-20 solve from the standard start; returns the report and the point.
pub fn solve_rosenbrock(opt: &mut Lbfgs<N, 10>) -> (Report, [f32; N]) {
    let mut x = rosenbrock_start();
    let lo = [f32::NEG_INFINITY; N];
    let hi = [f32::INFINITY; N];
    let mut f = rosenbrock;
    let r = opt.minimize(&mut f, &mut x, &lo, &hi).unwrap();
    (r, x)
}

/// One quadratic solve from 0 in the box `[−10, 10]ⁿ` (inactive).
pub fn solve_quadratic(opt: &mut Lbfgs<N, 10>, q: &Quadratic) -> (Report, [f32; N]) {
    let mut x = [0.0f32; N];
    let mut f = |x: &[f32], g: &mut [f32]| q.eval(x, g);
    let r = opt
        .minimize(&mut f, &mut x, &[-10.0; N], &[10.0; N])
        .unwrap();
    (r, x)
}
