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

use super::lbfgs::{check_problem, AcceptedStep, Lbfgs, Objective, Report};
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
    config.validate()?;
    let n = x.len();
    if n > N {
        return Err(Error::CapacityExceeded);
    }
    let mut start = [0.0f32; N];
    match first_start {
        Some(s) => {
            if s.len() != n {
                return Err(Error::DimensionMismatch);
            }
            check_problem::<N>(s, lower, upper)?;
        }
        None => check_problem::<N>(&start[..n], lower, upper)?,
    }
    let random_starts = config.starts - u32::from(first_start.is_some());
    if random_starts > 0 && lower.iter().chain(upper).any(|b| !b.is_finite()) {
        return Err(Error::InvalidArgument);
    }

    let mut stream = rng.clone();
    let mut best_x = [0.0f32; N];
    let mut best: Option<(f32, u32, Report)> = None;
    let mut used = 0u32;
    let mut failed = 0u32;
    for k in 0..config.starts {
        let share = (config.total_evaluations - used) / (config.starts - k);
        match (k, first_start) {
            (0, Some(s)) => start[..n].copy_from_slice(s),
            _ => draw_start(&mut stream, lower, upper, &mut start[..n]),
        }
        let mut counted = Counted {
            inner: objective,
            evals: 0,
        };
        let run = lbfgs.run(&mut counted, &mut start[..n], lower, upper, share.max(1));
        used += counted.evals;
        match run {
            Ok(report) => {
                if best.is_none_or(|(v, _, _)| report.value < v) {
                    best = Some((report.value, k, report));
                    best_x[..n].copy_from_slice(&start[..n]);
                }
            }
            Err(Error::NonFinite) => failed += 1,
            Err(e) => return Err(e),
        }
    }
    let Some((value, best_start, best_run)) = best else {
        return Err(Error::NonFinite);
    };
    x.copy_from_slice(&best_x[..n]);
    *rng = stream;
    Ok(MultiStartReport {
        value,
        best_start,
        best_run,
        evaluations: used,
        failed_starts: failed,
    })
}
