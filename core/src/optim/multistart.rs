//! Multi-start L-BFGS within one total evaluation budget.
//!
//! The acquisition surfaces of query synthesis (thesis section 5.4) are non-convex; Sadigh et
//! al. ran one random start, the research notes (section 4.1) recommend several seeded starts
//! keeping the best. [`multistart`] runs [`Lbfgs`] from `S` starts — an optional caller-given
//! first start, then points drawn uniformly in the box from a caller's [`Rng`] stream — and
//! returns the best point over all runs.
//!
//! **Budget.** Start `k` (of `S`) may use `⌊R_k / (S − k)⌋` evaluations, where `R_k` is what
//! is left of the total, and at most the optimiser's own `max_evaluations`: evaluations a run
//! does not need roll over to the later starts, and the total is never exceeded.
//!
//! **Never worse than the best start**: every run evaluates its start and returns its best
//! evaluated point, and the overall best is the minimum over runs, so the result is at most
//! the value of every start that could be evaluated.

use super::lbfgs::{check_problem, copy, AcceptedStep, Lbfgs, Objective, Report};
use crate::rng::Rng;
use crate::{Error, Result};

/// Number of starts and total budget of [`multistart`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MultiStartConfig {
    /// Number of starts `S ≥ 1`, including the caller-given first start if there is one.
    pub starts: u32,
    /// Total objective evaluations over all starts, `≥ S`.
    pub total_evaluations: u32,
}

impl MultiStartConfig {
    /// Checks `starts ≥ 1` and `total_evaluations ≥ starts`.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] otherwise.
    pub fn validate(&self) -> Result<()> {
        if self.starts == 0 || self.total_evaluations < self.starts {
            return Err(Error::InvalidArgument);
        }
        Ok(())
    }
}

/// Result of [`multistart`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MultiStartReport {
    /// Lowest value found (at the point written to `x`).
    pub value: f32,
    /// Index of the start whose run found it (0 is the caller-given start, if any).
    pub best_start: u32,
    /// That run's report.
    pub best_run: Report,
    /// Evaluations over all runs (`≤ total_evaluations`).
    pub evaluations: u32,
    /// Starts whose value or gradient was not finite (skipped).
    pub failed_starts: u32,
}

/// Counts evaluations of the wrapped objective (also when a run ends in an error).
struct Counted<'a, O: ?Sized> {
    inner: &'a mut O,
    evals: u32,
}

impl<O: Objective + ?Sized> Objective for Counted<'_, O> {
    fn eval(&mut self, x: &[f32], grad: &mut [f32]) -> Result<f32> {
        self.evals += 1;
        self.inner.eval(x, grad)
    }
    fn on_step(&mut self, step: &AcceptedStep<'_>) {
        self.inner.on_step(step)
    }
}

/// Draws start `k`'s point uniformly in the finite box `[lower, upper]` (one
/// [`Rng::uniform_in`] per coordinate, in index order). This is how [`multistart`] draws its
/// random starts, exposed so callers can reproduce them.
pub fn draw_start(rng: &mut Rng, lower: &[f32], upper: &[f32], out: &mut [f32]) {
    for ((o, &l), &u) in out.iter_mut().zip(lower).zip(upper) {
        *o = rng.uniform_in(l, u);
    }
}

/// Minimises `objective` over the box from `config.starts` starts and writes the best point
/// into `x` (whose input content is ignored; its length is the dimension).
///
/// Start 0 is `first_start` if given; the others are drawn by [`draw_start`] from a copy of
/// `rng`, which is written back only on success (`rng` advances by `n` uniforms per drawn
/// start). Runs share the `lbfgs` workspace and its config (the per-run evaluation cap is the
/// smaller of its `max_evaluations` and the budget share of the module doc). Deterministic.
///
/// # Errors
/// Checked before any evaluation, changing nothing:
/// - [`Error::InvalidArgument`]: invalid `config`; `x` empty; an inverted or empty box; a
///   random start is needed but a bound is infinite;
/// - [`Error::CapacityExceeded`]: `x.len() > N`;
/// - [`Error::DimensionMismatch`]: `lower`, `upper` or `first_start` of another length;
/// - [`Error::NonFinite`]: a NaN bound or a non-finite `first_start`.
///
/// During the runs: a start whose value or gradient is not finite is skipped (counted in
/// [`MultiStartReport::failed_starts`]); if every start fails, [`Error::NonFinite`]; any other
/// error of the objective is returned at once. `x` and `rng` are unchanged on every error.
#[allow(clippy::too_many_arguments)]
pub fn multistart<O: Objective + ?Sized, const N: usize, const M: usize>(
    lbfgs: &mut Lbfgs<N, M>,
    objective: &mut O,
    rng: &mut Rng,
    config: &MultiStartConfig,
    first_start: Option<&[f32]>,
    lower: &[f32],
    upper: &[f32],
    x: &mut [f32],
) -> Result<MultiStartReport> {
    let mut start_buf = [0.0f32; N];
    let mut best_buf = [0.0f32; N];
    multistart_in(
        lbfgs,
        objective,
        rng,
        config,
        first_start,
        lower,
        upper,
        x,
        [&mut start_buf, &mut best_buf],
    )
}

/// [`multistart()`] with its two vectors of `N` floats (the current start and the best
/// point) in caller storage `buffers` instead of on the stack (a large `N` on a 4 KB stack:
/// the K-way synthesis), each at least `x.len()` floats; their content after the call is
/// scratch. Same results, bit for bit.
///
/// # Errors
/// As [`multistart()`]; [`Error::CapacityExceeded`] also for a buffer shorter than `x`.
#[allow(clippy::too_many_arguments)]
#[inline(always)] // multistart()'s frame as before the split (M4F stack budget)
pub fn multistart_in<O: Objective + ?Sized, const N: usize, const M: usize>(
    lbfgs: &mut Lbfgs<N, M>,
    objective: &mut O,
    rng: &mut Rng,
    config: &MultiStartConfig,
    first_start: Option<&[f32]>,
    lower: &[f32],
    upper: &[f32],
    x: &mut [f32],
    [start_buf, best_buf]: [&mut [f32]; 2],
) -> Result<MultiStartReport> {
    config.validate()?;
    let n = x.len();
    if n > N {
        return Err(Error::CapacityExceeded);
    }
    let (Some(start), Some(best_x)) = (start_buf.get_mut(..n), best_buf.get_mut(..n)) else {
        return Err(Error::CapacityExceeded);
    };
    match first_start {
        Some(s) => {
            if s.len() != n {
                return Err(Error::DimensionMismatch);
            }
            check_problem::<N>(s, lower, upper)?;
        }
        None => check_problem::<N>(start, lower, upper)?,
    }
    let random_starts = config.starts - u32::from(first_start.is_some());
    if random_starts > 0 && lower.iter().chain(upper).any(|b| !b.is_finite()) {
        return Err(Error::InvalidArgument);
    }

    let mut stream = rng.clone();
    let mut best: Option<(f32, u32, Report)> = None;
    let mut used = 0u32;
    let mut failed = 0u32;
    // Bounded by `starts`; each run by its evaluation share.
    for k in 0..config.starts {
        let share = (config.total_evaluations - used) / (config.starts - k);
        match (k, first_start) {
            (0, Some(s)) => copy(start, s),
            _ => draw_start(&mut stream, lower, upper, start),
        }
        let mut counted = Counted {
            inner: objective,
            evals: 0,
        };
        let run = lbfgs.run(&mut counted, start, lower, upper, share.max(1));
        used += counted.evals;
        match run {
            Ok(report) => {
                if best.is_none_or(|(v, _, _)| report.value < v) {
                    best = Some((report.value, k, report));
                    copy(best_x, start);
                }
            }
            Err(Error::NonFinite) => failed += 1,
            Err(e) => return Err(e),
        }
    }
    let Some((value, best_start, best_run)) = best else {
        return Err(Error::NonFinite);
    };
    copy(x, best_x);
    *rng = stream;
    Ok(MultiStartReport {
        value,
        best_start,
        best_run,
        evaluations: used,
        failed_starts: failed,
    })
}

#[cfg(test)]
mod tests {
    use super::super::lbfgs::{LbfgsConfig, Termination};
    use super::super::test_problems::{rosenbrock, Recorder};
    use super::*;
    use crate::rng::StreamId;

    type Opt = Lbfgs<16, 6>;

    /// A multimodal 2-D function: `Σ (x_i² / 10 − cos(3 x_i))`, global minimum −2 at 0, many
    /// local minima near multiples of 2π/3.
    fn bumpy(x: &[f32], g: &mut [f32]) -> Result<f32> {
        let mut f = 0.0f64;
        for (gi, &xi) in g.iter_mut().zip(x) {
            let xi = xi as f64;
            f += xi * xi / 10.0 - (3.0 * xi).cos();
            *gi = (xi / 5.0 + 3.0 * (3.0 * xi).sin()) as f32;
        }
        Ok(f as f32)
    }

    fn opt() -> Opt {
        Opt::new(LbfgsConfig {
            max_evaluations: 60,
            ..LbfgsConfig::DEFAULT
        })
        .unwrap()
    }

    #[test]
    fn never_worse_than_any_start_and_equals_best_single_run() {
        let (lo, hi) = ([-6.0f32; 2], [6.0f32; 2]);
        for seed in 0..10u64 {
            let config = MultiStartConfig {
                starts: 5,
                total_evaluations: 150,
            };
            let mut rng = Rng::stream(seed, StreamId::QUERY);
            let rng0 = rng.clone();
            let mut rec = Recorder::new(bumpy);
            let mut x = [0.0f32; 2];
            let r = multistart(
                &mut opt(),
                &mut rec,
                &mut rng,
                &config,
                None,
                &lo,
                &hi,
                &mut x,
            )
            .unwrap();
            assert!(r.evaluations <= 150 && r.evaluations as usize == rec.evals.len());
            // Reproduce the starts and the runs independently, one by one.
            let mut stream = rng0.clone();
            let mut used = 0u32;
            let mut best_single = f32::INFINITY;
            for k in 0..5u32 {
                let mut s = [0.0f32; 2];
                draw_start(&mut stream, &lo, &hi, &mut s);
                let mut g = [0.0f32; 2];
                let f_start = bumpy(&s, &mut g).unwrap();
                assert!(
                    r.value <= f_start,
                    "seed {seed}: {} > start {k} value {f_start}",
                    r.value
                );
                let share = (150 - used) / (5 - k);
                let cfg = LbfgsConfig {
                    max_evaluations: share.min(60),
                    ..LbfgsConfig::DEFAULT
                };
                let rep = Opt::new(cfg)
                    .unwrap()
                    .minimize(&mut bumpy, &mut s, &lo, &hi)
                    .unwrap();
                used += rep.evaluations;
                best_single = best_single.min(rep.value);
            }
            assert_eq!(r.value, best_single);
            assert_eq!(used, r.evaluations);
            // The point written back has that value.
            let mut g = [0.0f32; 2];
            assert_eq!(bumpy(&x, &mut g).unwrap(), r.value);
            // rng advanced by exactly 5 starts × 2 uniforms.
            assert_eq!(rng, stream);
        }
    }

    #[test]
    fn more_starts_find_the_global_minimum_of_a_grid() {
        // Independent reference: the global minimum over a fine grid (−2 at the origin).
        let grid_min = (0..=24_000)
            .map(|k| -3.0 + 6.0 * k as f64 / 24_000.0)
            .map(|a: f64| a * a / 10.0 - (3.0 * a).cos())
            .fold(f64::INFINITY, f64::min)
            * 2.0;
        // The global basin |x_i| < π/3 is about 12 % of the box [−3, 3]².
        let (lo, hi) = ([-3.0f32; 2], [3.0f32; 2]);
        let (mut hits1, mut hits48) = (0, 0);
        for seed in 0..20u64 {
            for (starts, hits) in [(1u32, &mut hits1), (48, &mut hits48)] {
                let config = MultiStartConfig {
                    starts,
                    total_evaluations: 40 * starts,
                };
                let mut rng = Rng::stream(seed, StreamId::QUERY);
                let mut x = [0.0f32; 2];
                let mut f = bumpy;
                let r = multistart(
                    &mut opt(),
                    &mut f,
                    &mut rng,
                    &config,
                    None,
                    &lo,
                    &hi,
                    &mut x,
                )
                .unwrap();
                assert!(r.value as f64 >= grid_min - 1e-5);
                if (r.value as f64 - grid_min).abs() < 1e-4 {
                    *hits += 1;
                }
            }
        }
        assert!(hits48 >= 19, "48 starts: {hits48}/20");
        assert!(hits48 > hits1 + 5, "{hits48} vs {hits1}");
    }

    #[test]
    fn total_budget_is_never_exceeded() {
        let (lo, hi) = ([-2.0f32; 4], [2.0f32; 4]);
        for total in [3u32, 4, 7, 20, 61, 200] {
            let config = MultiStartConfig {
                starts: 3,
                total_evaluations: total,
            };
            let mut rng = Rng::from_seed(total as u64);
            let mut rec = Recorder::new(rosenbrock);
            let mut x = [0.0f32; 4];
            let mut o = Opt::new(LbfgsConfig::DEFAULT).unwrap();
            let r =
                multistart(&mut o, &mut rec, &mut rng, &config, None, &lo, &hi, &mut x).unwrap();
            assert!(
                rec.evals.len() as u32 <= total,
                "total {total}: {}",
                rec.evals.len()
            );
            assert_eq!(r.evaluations as usize, rec.evals.len());
            if total < 20 {
                assert_eq!(r.best_run.termination, Termination::EvaluationCap);
            }
        }
    }

    #[test]
    fn first_start_is_used_and_determinism() {
        let (lo, hi) = ([-2.0f32; 2], [2.0f32; 2]);
        let config = MultiStartConfig {
            starts: 3,
            total_evaluations: 300,
        };
        let run = |first: Option<&[f32]>| {
            let mut rng = Rng::from_seed(11);
            let mut rec = Recorder::new(rosenbrock);
            let mut x = [0.0f32; 2];
            let r = multistart(
                &mut opt(),
                &mut rec,
                &mut rng,
                &config,
                first,
                &lo,
                &hi,
                &mut x,
            )
            .unwrap();
            (r, x, rec.evals[0].x.clone(), rng)
        };
        let (r, x, first_eval, rng) = run(Some(&[0.9, 0.8]));
        assert_eq!(first_eval, vec![0.9, 0.8]);
        // Only two random starts were drawn.
        let mut want = Rng::from_seed(11);
        let mut s = [0.0f32; 2];
        draw_start(&mut want, &lo, &hi, &mut s);
        draw_start(&mut want, &lo, &hi, &mut s);
        assert_eq!(rng, want);
        assert!(
            (x[0] - 1.0).abs() < 1e-2 && (x[1] - 1.0).abs() < 2e-2,
            "{x:?} {r:?}"
        );
        assert_eq!(run(Some(&[0.9, 0.8])).0, r);
        assert_eq!(
            run(Some(&[0.9, 0.8])).1.map(f32::to_bits),
            x.map(f32::to_bits)
        );
        // With a first start, infinite bounds are fine for one start.
        let mut rng = Rng::from_seed(1);
        let one = MultiStartConfig {
            starts: 1,
            total_evaluations: 100,
        };
        let mut x = [0.0f32; 2];
        let mut f = rosenbrock;
        let inf = [f32::INFINITY; 2];
        let ninf = [f32::NEG_INFINITY; 2];
        assert!(multistart(
            &mut opt(),
            &mut f,
            &mut rng,
            &one,
            Some(&[0.5, 0.5]),
            &ninf,
            &inf,
            &mut x
        )
        .is_ok());
        assert_eq!(rng, Rng::from_seed(1));
    }

    #[test]
    fn failed_starts_are_skipped() {
        // NaN for x₀ < 0: random starts there fail at once; the others still run.
        let (lo, hi) = ([-1.0f32; 2], [1.0f32; 2]);
        let mut f = |x: &[f32], g: &mut [f32]| {
            if x[0] < 0.0 {
                g.fill(0.0);
                return Ok(f32::NAN);
            }
            rosenbrock(x, g)
        };
        let config = MultiStartConfig {
            starts: 8,
            total_evaluations: 400,
        };
        let mut rng = Rng::from_seed(4);
        let mut x = [0.0f32; 2];
        let r = multistart(
            &mut opt(),
            &mut f,
            &mut rng,
            &config,
            None,
            &lo,
            &hi,
            &mut x,
        )
        .unwrap();
        assert!(r.failed_starts > 0 && r.failed_starts < 8, "{r:?}");
        assert!(x[0] >= 0.0);
        // All starts failing is an error, nothing changed.
        let mut nan = |_: &[f32], g: &mut [f32]| {
            g.fill(0.0);
            Ok(f32::NAN)
        };
        let mut rng = Rng::from_seed(4);
        let mut x = [7.0f32; 2];
        assert_eq!(
            multistart(
                &mut opt(),
                &mut nan,
                &mut rng,
                &config,
                None,
                &lo,
                &hi,
                &mut x
            ),
            Err(Error::NonFinite)
        );
        assert_eq!((x, rng), ([7.0; 2], Rng::from_seed(4)));
    }

    #[test]
    fn bad_input_is_rejected_and_nothing_changes() {
        let mut calls = 0;
        let mut f = |x: &[f32], g: &mut [f32]| {
            calls += 1;
            rosenbrock(x, g)
        };
        let ok = MultiStartConfig {
            starts: 2,
            total_evaluations: 10,
        };
        let (lo, hi) = ([-1.0f32; 2], [1.0f32; 2]);
        let inf = [f32::INFINITY; 2];
        let bad_configs = [
            MultiStartConfig {
                starts: 0,
                total_evaluations: 10,
            },
            MultiStartConfig {
                starts: 3,
                total_evaluations: 2,
            },
            MultiStartConfig {
                starts: 1,
                total_evaluations: 0,
            },
        ];
        for c in bad_configs {
            assert_eq!(c.validate(), Err(Error::InvalidArgument));
        }
        let mut o = opt();
        type Case<'a> = (
            MultiStartConfig,
            Option<&'a [f32]>,
            &'a [f32],
            &'a [f32],
            usize,
            Error,
        );
        let cases: [Case<'_>; 9] = [
            (bad_configs[0], None, &lo, &hi, 2, Error::InvalidArgument),
            (bad_configs[1], None, &lo, &hi, 2, Error::InvalidArgument),
            (bad_configs[2], None, &lo, &hi, 2, Error::InvalidArgument),
            (ok, None, &lo, &inf, 2, Error::InvalidArgument),
            (
                ok,
                None,
                &[1.0, 1.0],
                &[-1.0, 1.0],
                2,
                Error::InvalidArgument,
            ),
            (ok, Some(&[f32::NAN, 0.0]), &lo, &hi, 2, Error::NonFinite),
            (ok, Some(&[0.0]), &lo, &hi, 2, Error::DimensionMismatch),
            (ok, None, &lo, &hi, 0, Error::InvalidArgument),
            (
                ok,
                None,
                &[-1.0; 17],
                &[1.0; 17],
                17,
                Error::CapacityExceeded,
            ),
        ];
        for (c, first, l, h, n, want) in cases {
            let mut rng = Rng::from_seed(3);
            let mut x = vec![5.0f32; n];
            assert_eq!(
                multistart(&mut o, &mut f, &mut rng, &c, first, l, h, &mut x),
                Err(want),
                "{c:?} {first:?}"
            );
            assert_eq!(x, vec![5.0f32; n]);
            assert_eq!(rng, Rng::from_seed(3));
        }
        assert_eq!(calls, 0);
    }
}
