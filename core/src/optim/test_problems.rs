//! Test objectives shared by the optimiser's unit tests (std, test builds only).

use super::lbfgs::{AcceptedStep, Objective, StepKind};
use crate::rng::Rng;
use crate::Result;

/// Chained Rosenbrock `Σ_{i<n−1} 100 (x_{i+1} − x_i²)² + (1 − x_i)²`, minimum 0 at (1,…,1).
/// Computed in f64 and rounded, so the test measures the optimiser, not f32 cancellation.
pub fn rosenbrock(x: &[f32], g: &mut [f32]) -> Result<f32> {
    let n = x.len();
    let mut gd = vec![0.0f64; n];
    let mut f = 0.0f64;
    for i in 0..n.saturating_sub(1) {
        let (a, b) = (x[i] as f64, x[i + 1] as f64);
        let t = b - a * a;
        f += 100.0 * t * t + (1.0 - a) * (1.0 - a);
        gd[i] += -400.0 * a * t - 2.0 * (1.0 - a);
        gd[i + 1] += 200.0 * t;
    }
    for (gi, v) in g.iter_mut().zip(&gd) {
        *gi = *v as f32;
    }
    Ok(f as f32)
}

/// `½ (x − c)ᵀ A (x − c)` with a dense symmetric positive definite `A` (f64 inside).
#[derive(Clone, Debug)]
pub struct Quadratic {
    pub n: usize,
    pub a: Vec<f64>,
    pub c: Vec<f64>,
}

impl Quadratic {
    /// `A = Qᵀ diag(λ) Q` with `λ` log-spaced in `[1, cond]` and `Q` a product of two
    /// Householder reflections from `seed`; `c` uniform in `[−1, 1]`.
    pub fn rotated(n: usize, cond: f64, seed: u64) -> Quadratic {
        let mut rng = Rng::from_seed(seed);
        let mut q = vec![0.0f64; n * n];
        for i in 0..n {
            q[i * n + i] = 1.0;
        }
        for _ in 0..2 {
            let mut v: Vec<f64> = (0..n).map(|_| box_muller(&mut rng)).collect();
            let norm = v.iter().map(|a| a * a).sum::<f64>().sqrt();
            v.iter_mut().for_each(|a| *a /= norm);
            // q ← (I − 2 v vᵀ) q
            for j in 0..n {
                let dotv: f64 = (0..n).map(|i| v[i] * q[i * n + j]).sum();
                for i in 0..n {
                    q[i * n + j] -= 2.0 * v[i] * dotv;
                }
            }
        }
        let lam: Vec<f64> = (0..n)
            .map(|k| {
                if n == 1 {
                    1.0
                } else {
                    cond.powf(k as f64 / (n - 1) as f64)
                }
            })
            .collect();
        let mut a = vec![0.0f64; n * n];
        for i in 0..n {
            for j in 0..n {
                a[i * n + j] = (0..n).map(|k| q[k * n + i] * lam[k] * q[k * n + j]).sum();
            }
        }
        let c = (0..n).map(|_| rng.uniform_in(-1.0, 1.0) as f64).collect();
        Quadratic { n, a, c }
    }

    /// Gradient `A (x − c)` in f64.
    pub fn gradient64(&self, x: &[f64]) -> Vec<f64> {
        let n = self.n;
        (0..n)
            .map(|i| (0..n).map(|j| self.a[i * n + j] * (x[j] - self.c[j])).sum())
            .collect()
    }

    /// Value in f64.
    pub fn value64(&self, x: &[f64]) -> f64 {
        let g = self.gradient64(x);
        0.5 * (0..self.n).map(|i| (x[i] - self.c[i]) * g[i]).sum::<f64>()
    }
}

impl Objective for Quadratic {
    fn eval(&mut self, x: &[f32], grad: &mut [f32]) -> Result<f32> {
        let x64: Vec<f64> = x.iter().map(|&v| v as f64).collect();
        for (g, v) in grad.iter_mut().zip(self.gradient64(&x64)) {
            *g = v as f32;
        }
        Ok(self.value64(&x64) as f32)
    }
}

/// One recorded evaluation.
#[derive(Clone, Debug)]
pub struct Eval {
    pub x: Vec<f32>,
    pub f: f32,
    pub g: Vec<f32>,
}

/// One recorded accepted step: point, value, gradient, kind, evaluations so far.
pub type Step = (Vec<f32>, f32, Vec<f32>, StepKind, u32);

/// Wraps an objective and records every evaluation and every accepted step.
pub struct Recorder<O> {
    pub inner: O,
    pub evals: Vec<Eval>,
    pub steps: Vec<Step>,
}

impl<O: Objective> Recorder<O> {
    pub fn new(inner: O) -> Self {
        Recorder {
            inner,
            evals: Vec::new(),
            steps: Vec::new(),
        }
    }
}

impl<O: Objective> Objective for Recorder<O> {
    fn eval(&mut self, x: &[f32], grad: &mut [f32]) -> Result<f32> {
        let f = self.inner.eval(x, grad)?;
        self.evals.push(Eval {
            x: x.to_vec(),
            f,
            g: grad.to_vec(),
        });
        Ok(f)
    }
    fn on_step(&mut self, s: &AcceptedStep<'_>) {
        self.steps.push((
            s.x.to_vec(),
            s.value,
            s.gradient.to_vec(),
            s.kind,
            s.evaluations,
        ));
    }
}

/// A standard normal by the Box–Muller transform in libm's f32 functions: the test problems
/// keep their values whatever sampler the library's [`Rng::normal`] uses (the regression
/// cases of the optimiser tests are problems drawn this way).
fn box_muller(rng: &mut Rng) -> f64 {
    let u1 = rng.uniform_open0();
    let u2 = rng.uniform();
    f64::from(libm::sqrtf(-2.0 * libm::logf(u1)) * libm::cosf(core::f32::consts::TAU * u2))
}
