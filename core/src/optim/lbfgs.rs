//! Projected (box-constrained) L-BFGS with a fixed history length.
//!
//! The thesis (section 5.4, after Sadigh et al.) synthesises a query by maximising the
//! acquisition over the controls of two trajectories with L-BFGS under control limits. This is
//! that optimiser, written for `no_std` from Nocedal & Wright, *Numerical Optimization*
//! (2nd ed.), Algorithm 7.4 (two-loop recursion), Bertsekas (1982) for the active set and the
//! projected arc, and Moré & Thuente (1994) for the line search (module `line_search`).
//!
//! # Method (one iteration)
//! 1. **Projected gradient.** With bounds `l ≤ x ≤ u`, component `i` is *active* when
//!    `l_i = u_i`, or `x_i` lies within the band `2⁻²⁰·max(1, |l_i|)` of `l_i` and `g_i > 0`,
//!    or within `2⁻²⁰·max(1, |u_i|)` of `u_i` and `g_i < 0` (a fixed-width ε-active set in
//!    the manner of Bertsekas): a component creeping towards its bound, every step capped
//!    where the ray meets it, would otherwise stay free and stall the run. Active components
//!    off their bound are first moved onto it — one evaluation, kept if `f` does not increase
//!    (else the pass uses the exact active set, `x_i` on the bound) — and trial points keep
//!    active components exactly on their bounds, so every stop has them there. The projected
//!    gradient `pg` is `g` with the active components zeroed. Stop when `‖pg‖_∞ ≤`
//!    [`LbfgsConfig::gradient_tolerance`] (the first-order KKT conditions).
//! 2. **Direction.** The two-loop recursion on the *free* components only (stored pairs
//!    `s, y` restricted to the free set, pairs with `sᵀy ≤ ε·yᵀy` there skipped, initial
//!    scaling `γ = sᵀy / yᵀy` of the newest used pair); active components of `d` are zero,
//!    and so are components that would leave the box at once. If `gᵀd` is not negative, or no
//!    pair is usable, `d = −pg` (steepest descent) with first step `min(1, 1/‖d‖₂)`.
//! 3. **Step.** Let `α_b` be the largest step for which `x + α d` stays in the box. If the
//!    first trial (1, or the steepest-descent step) is `≤ α_b`, a Moré–Thuente search for the
//!    strong Wolfe conditions (`c₁`, `c₂` from the config) runs on `[0, α_b]`; reaching `α_b`
//!    with sufficient decrease is accepted (a bound becomes active). Otherwise a backtracking
//!    Armijo search runs on the *projected arc* `x(α) = P(x + α d)`, accepting
//!    `f(x(α)) ≤ f(x) + c₁ gᵀ(x(α) − x)` with `gᵀ(x(α) − x) < 0`, and shortening by
//!    safeguarded quadratic interpolation (factor in `[0.1, 0.5]`). Each search has at most
//!    [`LbfgsConfig::max_line_search_trials`] evaluations. If the quasi-Newton search fails,
//!    the memory is cleared and steepest descent is tried once; if that fails too the run
//!    ends with [`Termination::LineSearchFailed`].
//! 4. **Update.** The pair `s = x⁺ − x, y = g⁺ − g` is stored only if `sᵀy > ε·yᵀy`
//!    (ε = `f32::EPSILON`, as L-BFGS-B), which keeps the inverse Hessian approximation
//!    positive definite also after Armijo-only steps. Stop when the decrease
//!    `f − f⁺ ≤` [`LbfgsConfig::value_tolerance`]` · max(|f|, |f⁺|, 1)` (scipy's `factr`
//!    test), except after a step that stopped at a bound or while an active component is off
//!    its bound.
//!
//! # Guarantees
//! - **Feasible**: every evaluated point lies in the box (the start is projected into it).
//! - **Bounded**: at most `max_iterations` iterations and never more than `max_evaluations`
//!   objective evaluations; each line search at most `max_line_search_trials` evaluations.
//! - **f32 resolution**: progress is judged on `f32` values, so decreases below about
//!   `6e-8·|f|` are invisible; a run then stops with [`ConvergenceReason::ValueDecrease`]
//!   (also with `value_tolerance = 0`). With a large constant offset in `f`, expect `x` to be
//!   accurate to about `√(2·ulp(f)/λ)` along a direction of curvature `λ`.
//! - **Best point**: the returned point is the best (lowest finite value) point evaluated,
//!   never worse than the (projected) start.
//! - **Non-finite values**: a NaN or infinite value or gradient at the start is an error
//!   ([`Error::NonFinite`]); at a trial point it is a failed trial (the step is shortened:
//!   halved towards the best step in the Moré–Thuente search, divided by ten on the arc).
//! - **Deterministic**: no randomness; sums in index order; same inputs, same bits.
//! - **No allocation**: all storage is in the [`Lbfgs`] value, `(2M + 7)·N + 4M` floats.
//!
//! # Maximising
//! To maximise `J`, minimise `−J`: return `-J(x)` and write `−∇J(x)` into `grad`; the
//! reported [`Report::value`] is then `−J` at the best point.
//!
//! ```
//! use consim_core::optim::{Lbfgs, LbfgsConfig, Termination};
//! // Minimise (x0 − 2)² + 10 (x1 + 1)² over the box [0, 1] × [−5, 5].
//! let mut opt = Lbfgs::<4, 5>::new(LbfgsConfig::default()).unwrap();
//! let mut f = |x: &[f32], g: &mut [f32]| {
//!     g[0] = 2.0 * (x[0] - 2.0);
//!     g[1] = 20.0 * (x[1] + 1.0);
//!     Ok((x[0] - 2.0) * (x[0] - 2.0) + 10.0 * (x[1] + 1.0) * (x[1] + 1.0))
//! };
//! let mut x = [0.5f32, 3.0];
//! let report = opt.minimize(&mut f, &mut x, &[0.0, -5.0], &[1.0, 5.0]).unwrap();
//! assert!(matches!(report.termination, Termination::Converged(_)));
//! assert_eq!(x[0], 1.0); // on the bound
//! assert!((x[1] + 1.0).abs() < 1e-4);
//! ```

use super::line_search::{MoreThuente, Next};
use crate::math::kernel::dot;
use crate::{Error, Result};

/// A function to minimise with its gradient: `f: ℝⁿ → ℝ`, `n = x.len()`.
///
/// Implemented for every closure `FnMut(&[f32], &mut [f32]) -> Result<f32>`.
pub trait Objective {
    /// Returns `f(x)` and writes `∇f(x)` into `grad` (`grad.len() == x.len()`, every element
    /// must be written). An `Err` aborts the optimisation and is passed to the caller (the
    /// caller's point is left unchanged). Non-finite values are allowed (see the module doc).
    fn eval(&mut self, x: &[f32], grad: &mut [f32]) -> Result<f32>;

    /// Called once after each accepted iteration with the new iterate; the default does
    /// nothing. For logging and for tests that check the step conditions.
    fn on_step(&mut self, _step: &AcceptedStep<'_>) {}
}

impl<F: FnMut(&[f32], &mut [f32]) -> Result<f32>> Objective for F {
    fn eval(&mut self, x: &[f32], grad: &mut [f32]) -> Result<f32> {
        self(x, grad)
    }
}

/// Which condition an accepted step satisfies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum StepKind {
    /// Sufficient decrease and strong curvature (strong Wolfe): `f⁺ ≤ f + c₁ α gᵀd` and
    /// `|g⁺ᵀd| ≤ c₂ |gᵀd|`, with `x⁺ = x + α d`.
    StrongWolfe,
    /// Sufficient decrease at the largest step that stays in the box (a bound became active),
    /// with the slope `g⁺ᵀd` still at most `c₁ gᵀd`.
    MaxStep,
    /// Sufficient decrease only: `f⁺ ≤ f + c₁ gᵀ(x⁺ − x)` (projected arc, or the best point of
    /// a Moré–Thuente search that stalled or ran out of trials).
    Armijo,
}

/// What [`Objective::on_step`] sees after an accepted iteration.
#[derive(Clone, Copy, Debug)]
pub struct AcceptedStep<'a> {
    /// Iteration number, from 1.
    pub iteration: u32,
    /// The new iterate `x⁺`.
    pub x: &'a [f32],
    /// `f(x⁺)`.
    pub value: f32,
    /// `∇f(x⁺)`.
    pub gradient: &'a [f32],
    /// Step length `α` along the search direction.
    pub step_length: f32,
    /// The condition the step satisfies.
    pub kind: StepKind,
    /// Objective evaluations so far, including the one of `x⁺`.
    pub evaluations: u32,
}

/// Why a run stopped with a converged point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ConvergenceReason {
    /// `‖pg‖_∞ ≤ gradient_tolerance` (first-order KKT conditions for the box).
    ProjectedGradient,
    /// The last decrease was at most `value_tolerance · max(|f|, |f⁺|, 1)`.
    ValueDecrease,
}

/// How a run ended. In every case the best point is written back and reported.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Termination {
    /// A convergence test passed.
    Converged(ConvergenceReason),
    /// `max_iterations` iterations were done.
    IterationCap,
    /// `max_evaluations` (or the run's evaluation budget) was used up.
    EvaluationCap,
    /// Neither the quasi-Newton nor the steepest-descent line search found a decrease.
    LineSearchFailed,
}

/// Result of [`Lbfgs::minimize`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Report {
    /// How the run ended.
    pub termination: Termination,
    /// Lowest finite value evaluated, at the point written back to `x`.
    pub value: f32,
    /// Accepted iterations.
    pub iterations: u32,
    /// Objective evaluations, including the start (never above the cap).
    pub evaluations: u32,
    /// `‖pg‖_∞` at the last accepted iterate.
    pub projected_gradient: f32,
}

/// Limits and tolerances of [`Lbfgs`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LbfgsConfig {
    /// Maximum accepted iterations (≥ 1).
    pub max_iterations: u32,
    /// Maximum objective evaluations including the start (≥ 1); never exceeded.
    pub max_evaluations: u32,
    /// Maximum evaluations in one line search (≥ 1).
    pub max_line_search_trials: u32,
    /// Stop when `‖pg‖_∞` is at most this (≥ 0; units of `f` per unit of `x`).
    pub gradient_tolerance: f32,
    /// Stop when the relative decrease is at most this (≥ 0; 0 stops only on no decrease).
    pub value_tolerance: f32,
    /// Sufficient-decrease constant `c₁`, `0 < c₁ < c₂`.
    pub armijo: f32,
    /// Curvature constant `c₂` of the strong Wolfe conditions, `c₁ < c₂ < 1`.
    pub curvature: f32,
}

impl LbfgsConfig {
    /// Defaults: 200 iterations, 1000 evaluations, 20 trials per line search,
    /// `‖pg‖_∞ ≤ 1e-5` (scipy's `pgtol`), relative decrease `1e-7`, `c₁ = 1e-4`, `c₂ = 0.9`
    /// (Nocedal & Wright's values for quasi-Newton methods).
    pub const DEFAULT: LbfgsConfig = LbfgsConfig {
        max_iterations: 200,
        max_evaluations: 1000,
        max_line_search_trials: 20,
        gradient_tolerance: 1e-5,
        value_tolerance: 1e-7,
        armijo: 1e-4,
        curvature: 0.9,
    };

    /// Checks every field's range.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for a zero cap, a negative or non-finite tolerance, or
    /// constants outside `0 < c₁ < c₂ < 1`.
    pub fn validate(&self) -> Result<()> {
        let tol_ok = |t: f32| t.is_finite() && t >= 0.0;
        if self.max_iterations == 0
            || self.max_evaluations == 0
            || self.max_line_search_trials == 0
            || !tol_ok(self.gradient_tolerance)
            || !tol_ok(self.value_tolerance)
            || !(self.armijo > 0.0 && self.armijo < self.curvature && self.curvature < 1.0)
        {
            return Err(Error::InvalidArgument);
        }
        Ok(())
    }
}

impl Default for LbfgsConfig {
    fn default() -> Self {
        LbfgsConfig::DEFAULT
    }
}

/// Projected L-BFGS workspace for up to `N` variables with history length `M` (see the module
/// doc). All storage is inline: `Lbfgs<64, 8>` is about 6 KiB. The work arrays are scratch:
/// a call's result depends only on its arguments and the config.
#[derive(Clone, Debug)]
pub struct Lbfgs<const N: usize, const M: usize> {
    config: LbfgsConfig,
    s: [[f32; N]; M],
    y: [[f32; N]; M],
    rho: [f32; M],
    alpha: [f32; M],
    /// `sᵀy` and `yᵀy` of each stored pair over all components.
    sy: [f32; M],
    yy: [f32; M],
    x: [f32; N],
    g: [f32; N],
    d: [f32; N],
    xt: [f32; N],
    gt: [f32; N],
    gb: [f32; N],
    best: [f32; N],
    free: [bool; N],
}

/// Outcome of one line search.
enum Search {
    /// The point is in `xt`/`gt`.
    Accepted {
        f: f32,
        alpha: f32,
        kind: StepKind,
    },
    Failed,
    CapHit,
}

impl<const N: usize, const M: usize> Lbfgs<N, M> {
    /// An all-zero workspace (its limits too, so not usable before [`Lbfgs::reset`]), to be
    /// placed in caller memory (e.g. the synthesis workspace of the C ABI, so that its
    /// `(2M + 7)·N` floats are not on a microcontroller's stack). All zero bits, so writing
    /// it is a memset, not a copy of a constant kept in flash.
    pub const BLANK: Self = Lbfgs {
        config: LbfgsConfig {
            max_iterations: 0,
            max_evaluations: 0,
            max_line_search_trials: 0,
            gradient_tolerance: 0.0,
            value_tolerance: 0.0,
            armijo: 0.0,
            curvature: 0.0,
        },
        s: [[0.0; N]; M],
        y: [[0.0; N]; M],
        rho: [0.0; M],
        alpha: [0.0; M],
        sy: [0.0; M],
        yy: [0.0; M],
        x: [0.0; N],
        g: [0.0; N],
        d: [0.0; N],
        xt: [0.0; N],
        gt: [0.0; N],
        gb: [0.0; N],
        best: [0.0; N],
        free: [false; N],
    };

    /// Makes this workspace equal to `Lbfgs::new(config)` in place (every array zeroed).
    ///
    /// # Errors
    /// As [`Lbfgs::new`]; the workspace is unchanged on error.
    pub fn reset(&mut self, config: LbfgsConfig) -> Result<()> {
        config.validate()?;
        if N == 0 || M == 0 {
            return Err(Error::InvalidArgument);
        }
        self.config = config;
        for v in [&mut self.s, &mut self.y] {
            v.iter_mut().for_each(|r| r.fill(0.0));
        }
        for v in [&mut self.rho, &mut self.alpha, &mut self.sy, &mut self.yy] {
            v.fill(0.0);
        }
        for v in [
            &mut self.x,
            &mut self.g,
            &mut self.d,
            &mut self.xt,
            &mut self.gt,
            &mut self.gb,
            &mut self.best,
        ] {
            v.fill(0.0);
        }
        self.free.fill(false);
        Ok(())
    }

    /// A workspace with the given limits.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] if `config` is invalid ([`LbfgsConfig::validate`]) or
    /// `N == 0` or `M == 0`.
    pub fn new(config: LbfgsConfig) -> Result<Self> {
        config.validate()?;
        if N == 0 || M == 0 {
            return Err(Error::InvalidArgument);
        }
        Ok(Lbfgs {
            config,
            ..Self::BLANK
        })
    }

    /// The limits and tolerances in use.
    pub fn config(&self) -> &LbfgsConfig {
        &self.config
    }

    /// Minimises `objective` over the box `lower ≤ x ≤ upper`, starting from `x` (projected
    /// into the box), and writes the best point found into `x`.
    ///
    /// Bounds may be infinite (`lower[i] = −∞`, `upper[i] = +∞`); `lower[i] == upper[i]`
    /// fixes variable `i`.
    ///
    /// # Errors
    /// Checked before any evaluation, leaving `x` unchanged:
    /// - [`Error::InvalidArgument`]: `x` is empty, or some `lower[i] > upper[i]`, or
    ///   `lower[i] = +∞`, or `upper[i] = −∞` (empty box);
    /// - [`Error::CapacityExceeded`]: `x.len() > N`;
    /// - [`Error::DimensionMismatch`]: `lower` or `upper` has another length than `x`;
    /// - [`Error::NonFinite`]: `x` contains NaN or ±∞, or a bound is NaN.
    ///
    /// During the run, leaving `x` unchanged: [`Error::NonFinite`] if the value or gradient at
    /// the (projected) start is not finite; any error the objective returns.
    pub fn minimize<O: Objective + ?Sized>(
        &mut self,
        objective: &mut O,
        x: &mut [f32],
        lower: &[f32],
        upper: &[f32],
    ) -> Result<Report> {
        let cap = self.config.max_evaluations;
        self.run(objective, x, lower, upper, cap)
    }

    /// [`Lbfgs::minimize`] with the evaluation cap lowered to `min(cap, max_evaluations)`
    /// (`cap ≥ 1`); used by [`super::multistart`].
    pub(crate) fn run<O: Objective + ?Sized>(
        &mut self,
        objective: &mut O,
        x: &mut [f32],
        lower: &[f32],
        upper: &[f32],
        cap: u32,
    ) -> Result<Report> {
        check_problem::<N>(x, lower, upper)?;
        if cap == 0 {
            return Err(Error::InvalidArgument);
        }
        let n = x.len();
        let cfg = self.config;
        let Lbfgs {
            s,
            y,
            rho,
            alpha,
            sy,
            yy,
            x: xw,
            g,
            d,
            xt,
            gt,
            gb,
            best,
            free,
            ..
        } = self;
        // Views of length n (n ≤ N was checked; `get_mut` keeps this free of panics).
        let (Some(xw), Some(g), Some(d), Some(xt), Some(gt), Some(gb), Some(best), Some(free)) = (
            xw.get_mut(..n),
            g.get_mut(..n),
            d.get_mut(..n),
            xt.get_mut(..n),
            gt.get_mut(..n),
            gb.get_mut(..n),
            best.get_mut(..n),
            free.get_mut(..n),
        ) else {
            return Err(Error::CapacityExceeded);
        };
        let mut w = Work {
            x: xw,
            g,
            d,
            xt,
            gt,
            gb,
            best,
            free,
            lo: lower,
            hi: upper,
            cfg,
            evals: 0,
            cap: cap.min(cfg.max_evaluations),
            best_f: 0.0,
        };
        let mut mem = Memory {
            s,
            y,
            rho,
            alpha,
            sy,
            yy,
            head: 0,
            count: 0,
        };
        w.solve(objective, &mut mem, x)
    }
}

/// The `n`-long views of the work arrays, the box, the counters and the best value of one run.
struct Work<'a> {
    x: &'a mut [f32],
    g: &'a mut [f32],
    d: &'a mut [f32],
    xt: &'a mut [f32],
    gt: &'a mut [f32],
    gb: &'a mut [f32],
    best: &'a mut [f32],
    free: &'a mut [bool],
    lo: &'a [f32],
    hi: &'a [f32],
    cfg: LbfgsConfig,
    evals: u32,
    cap: u32,
    best_f: f32,
}

/// The stored correction pairs: a ring of `count` pairs, the newest in slot `head − 1`.
struct Memory<'a, const N: usize, const M: usize> {
    s: &'a mut [[f32; N]; M],
    y: &'a mut [[f32; N]; M],
    rho: &'a mut [f32; M],
    alpha: &'a mut [f32; M],
    sy: &'a mut [f32; M],
    yy: &'a mut [f32; M],
    head: usize,
    count: usize,
}

impl Work<'_> {
    /// The iteration of the module doc; writes the best point into `out` on success.
    fn solve<O: Objective + ?Sized, const N: usize, const M: usize>(
        &mut self,
        objective: &mut O,
        mem: &mut Memory<'_, N, M>,
        out: &mut [f32],
    ) -> Result<Report> {
        let cfg = self.cfg;
        for (((xi, &si), &l), &h) in self.x.iter_mut().zip(out.iter()).zip(self.lo).zip(self.hi) {
            *xi = project(si, l, h);
        }
        let mut f = objective.eval(self.x, self.g)?;
        if !f.is_finite() || !all_finite(self.g) {
            return Err(Error::NonFinite);
        }
        self.evals = 1;
        self.best_f = f;
        copy(self.best, self.x);

        let mut iterations = 0u32;
        let mut pg_norm;
        let termination;
        // Bounded: at most max_iterations + 1 passes (the last only runs the tests).
        let mut pass = 0u32;
        loop {
            pg_norm = free_set(self.x, self.g, self.lo, self.hi, self.free, true);
            if self.active_off_bound() {
                // Move the ε-active components onto their bounds first (one evaluation); if
                // that does not decrease f, this pass uses the exact active set instead. So a
                // convergence stop always has its active components exactly on their bounds.
                if self.evals >= self.cap {
                    termination = Termination::EvaluationCap;
                    break;
                }
                match self.trial(objective, 0.0)? {
                    Some(f_snap) if f_snap <= f => {
                        copy(self.x, self.xt);
                        copy(self.g, self.gt);
                        f = f_snap;
                        pg_norm = free_set(self.x, self.g, self.lo, self.hi, self.free, true);
                    }
                    _ => {
                        pg_norm = free_set(self.x, self.g, self.lo, self.hi, self.free, false);
                    }
                }
            }
            if pg_norm <= cfg.gradient_tolerance {
                termination = Termination::Converged(ConvergenceReason::ProjectedGradient);
                break;
            }
            if pass >= cfg.max_iterations {
                termination = Termination::IterationCap;
                break;
            }
            pass += 1;
            if self.evals >= self.cap {
                termination = Termination::EvaluationCap;
                break;
            }
            let mut outcome = Search::Failed;
            // Attempt 0: quasi-Newton (when pairs are stored); attempt 1: steepest descent.
            for attempt in 0..2 {
                let mut used = 0;
                if attempt == 0 && mem.count > 0 {
                    used = mem.two_loop(self.g, self.free, self.d);
                }
                if used == 0 {
                    self.steepest();
                }
                let mut alpha_break = feasible_direction(self.x, self.lo, self.hi, self.d);
                let mut dg = dot(self.g, self.d);
                if (dg.is_nan() || dg >= 0.0) && used > 0 {
                    // Not a descent direction after all (rounding): use steepest descent.
                    used = 0;
                    self.steepest();
                    alpha_break = feasible_direction(self.x, self.lo, self.hi, self.d);
                    dg = dot(self.g, self.d);
                }
                if dg.is_nan() || dg >= 0.0 {
                    outcome = Search::Failed;
                    break;
                }
                let alpha0 = if used == 0 {
                    let norm = libm::sqrtf(dot(self.d, self.d));
                    if norm > 1.0 {
                        1.0 / norm
                    } else {
                        1.0
                    }
                } else {
                    1.0
                };
                outcome = if alpha0 <= alpha_break {
                    self.more_thuente(objective, f, dg, alpha0, alpha_break)?
                } else {
                    self.projected_arc(objective, f, dg, alpha0)?
                };
                match outcome {
                    // Quasi-Newton search failed: clear the memory, retry with steepest descent.
                    Search::Failed if used > 0 => mem.count = 0,
                    _ => break,
                }
            }
            match outcome {
                Search::CapHit => {
                    termination = Termination::EvaluationCap;
                    break;
                }
                Search::Failed => {
                    termination = Termination::LineSearchFailed;
                    break;
                }
                Search::Accepted {
                    f: f_new,
                    alpha,
                    kind,
                } => {
                    // s into d and y into gb (both scratch now), then keep the pair only if
                    // it has enough positive curvature.
                    for ((((di, yi), &xt), &x), (&gt, &g)) in self
                        .d
                        .iter_mut()
                        .zip(self.gb.iter_mut())
                        .zip(self.xt.iter())
                        .zip(self.x.iter())
                        .zip(self.gt.iter().zip(self.g.iter()))
                    {
                        *di = xt - x;
                        *yi = gt - g;
                    }
                    mem.push(self.d, self.gb);
                    let decrease = f - f_new;
                    let scale = f.abs().max(f_new.abs()).max(1.0);
                    copy(self.x, self.xt);
                    copy(self.g, self.gt);
                    f = f_new;
                    iterations += 1;
                    objective.on_step(&AcceptedStep {
                        iteration: iterations,
                        x: self.x,
                        value: f,
                        gradient: self.g,
                        step_length: alpha,
                        kind,
                        evaluations: self.evals,
                    });
                    // A step that stopped at a bound changed the active set: progress may go
                    // on, so the decrease test is skipped for it.
                    // Nor does it stop while an ε-active component is off its bound (the next
                    // pass moves it there).
                    if kind != StepKind::MaxStep && decrease <= cfg.value_tolerance * scale {
                        pg_norm = free_set(self.x, self.g, self.lo, self.hi, self.free, true);
                        if !self.active_off_bound() {
                            termination =
                                Termination::Converged(if pg_norm <= cfg.gradient_tolerance {
                                    ConvergenceReason::ProjectedGradient
                                } else {
                                    ConvergenceReason::ValueDecrease
                                });
                            break;
                        }
                    }
                }
            }
        }
        copy(out, self.best);
        Ok(Report {
            termination,
            value: self.best_f,
            iterations,
            evaluations: self.evals,
            projected_gradient: pg_norm,
        })
    }

    /// `d = −pg`: steepest descent on the free components.
    fn steepest(&mut self) {
        for ((di, &gi), &fr) in self.d.iter_mut().zip(self.g.iter()).zip(self.free.iter()) {
            *di = if fr { -gi } else { 0.0 };
        }
    }

    /// `xt = P(x + α d)` on the free components, every component whose breakpoint `α` has
    /// reached exactly on its bound ([`step_component`]); active components exactly on the
    /// bound their gradient pushes against ([`active_bound`]).
    fn set_trial_point(&mut self, alpha: f32) {
        for ((((xt, &fr), &g), (&x, &d)), (&l, &h)) in self
            .xt
            .iter_mut()
            .zip(self.free.iter())
            .zip(self.g.iter())
            .zip(self.x.iter().zip(self.d.iter()))
            .zip(self.lo.iter().zip(self.hi))
        {
            *xt = if fr {
                step_component(x, d, alpha, l, h)
            } else {
                active_bound(g, l, h)
            };
        }
    }

    /// Whether an active component is not exactly on its bound (it lies in the ε band).
    fn active_off_bound(&self) -> bool {
        self.free
            .iter()
            .zip(self.g.iter())
            .zip(self.x.iter().zip(self.lo.iter().zip(self.hi)))
            .any(|((&fr, &g), (&x, (&l, &h)))| !fr && x != active_bound(g, l, h))
    }

    /// Evaluates the trial `xt = P(x + α d)` into `xt`/`gt`; returns the value if it and the
    /// gradient are finite (and records a new best point), `None` otherwise.
    fn trial<O: Objective + ?Sized>(
        &mut self,
        objective: &mut O,
        alpha: f32,
    ) -> Result<Option<f32>> {
        self.set_trial_point(alpha);
        let f = objective.eval(self.xt, self.gt)?;
        self.evals += 1;
        if !f.is_finite() || !all_finite(self.gt) {
            return Ok(None);
        }
        if f < self.best_f {
            self.best_f = f;
            copy(self.best, self.xt);
        }
        Ok(Some(f))
    }

    /// Moré–Thuente search on the ray `x + α d`, `α ∈ (0, alpha_max]`.
    fn more_thuente<O: Objective + ?Sized>(
        &mut self,
        objective: &mut O,
        f0: f32,
        dg: f32,
        alpha0: f32,
        alpha_max: f32,
    ) -> Result<Search> {
        let c1 = self.cfg.armijo;
        let stpmax = alpha_max.min(STEP_MAX);
        let mut stp = alpha0.min(stpmax);
        let mut mt = MoreThuente::new(f0, dg, stp, c1, self.cfg.curvature, 0.0, stpmax);
        for _ in 0..self.cfg.max_line_search_trials {
            if self.evals >= self.cap {
                return Ok(Search::CapHit);
            }
            let Some(f) = self.trial(objective, stp)? else {
                match mt.reject(stp) {
                    Next::Evaluate(next) => {
                        stp = next;
                        continue;
                    }
                    _ => break,
                }
            };
            let slope = dot(self.gt, self.d);
            let (next, moved) = mt.feed(stp, f, slope);
            if moved {
                copy(self.gb, self.gt);
            }
            match next {
                Next::Converged => {
                    return Ok(Search::Accepted {
                        f,
                        alpha: stp,
                        kind: StepKind::StrongWolfe,
                    })
                }
                Next::AtMaxStep => {
                    return Ok(Search::Accepted {
                        f,
                        alpha: stp,
                        kind: StepKind::MaxStep,
                    })
                }
                Next::Evaluate(s) => stp = s,
                Next::Stalled => break,
            }
        }
        // Stalled or out of trials: accept the best step if it decreases enough. Its point is
        // recomputed bit-identically and its gradient was kept in `gb`.
        let (stx, fx) = mt.best();
        if stx > 0.0 && fx <= mt.armijo_threshold(stx) && fx < f0 {
            self.set_trial_point(stx);
            copy(self.gt, self.gb);
            return Ok(Search::Accepted {
                f: fx,
                alpha: stx,
                kind: StepKind::Armijo,
            });
        }
        Ok(Search::Failed)
    }

    /// Backtracking Armijo search on the projected arc `P(x + α d)` from `alpha0`.
    fn projected_arc<O: Objective + ?Sized>(
        &mut self,
        objective: &mut O,
        f0: f32,
        dg: f32,
        alpha0: f32,
    ) -> Result<Search> {
        let c1 = self.cfg.armijo;
        let mut alpha = alpha0;
        for _ in 0..self.cfg.max_line_search_trials {
            if self.evals >= self.cap {
                return Ok(Search::CapHit);
            }
            match self.trial(objective, alpha)? {
                None => alpha *= 0.1,
                Some(f) => {
                    let mut gs = 0.0f32;
                    for ((&g, &xt), &x) in self.g.iter().zip(self.xt.iter()).zip(self.x.iter()) {
                        gs += g * (xt - x);
                    }
                    if gs < 0.0 && f <= f0 + c1 * gs {
                        return Ok(Search::Accepted {
                            f,
                            alpha,
                            kind: StepKind::Armijo,
                        });
                    }
                    // Minimiser of the quadratic through φ(0), φ'(0) = gᵀd and φ(α).
                    let denom = 2.0 * (f - f0 - dg * alpha);
                    let q = -dg * alpha * alpha / denom;
                    alpha = if q.is_finite() && denom > 0.0 {
                        q.max(0.1 * alpha).min(0.5 * alpha)
                    } else {
                        0.5 * alpha
                    };
                }
            }
            if alpha.is_nan() || alpha <= 0.0 {
                break;
            }
        }
        Ok(Search::Failed)
    }
}

impl<const N: usize, const M: usize> Memory<'_, N, M> {
    /// Stores the pair `(s, y)` if `sᵀy > ε·yᵀy` (finite), overwriting the oldest when full.
    fn push(&mut self, s: &[f32], y: &[f32]) {
        let sy = dot(s, y);
        let yy = dot(y, y);
        if !(sy > f32::EPSILON * yy && yy > 0.0 && sy.is_finite() && yy.is_finite()) {
            return;
        }
        let h = self.head % M;
        let (Some(slot_s), Some(slot_y), Some(slot_sy), Some(slot_yy)) = (
            self.s.get_mut(h),
            self.y.get_mut(h),
            self.sy.get_mut(h),
            self.yy.get_mut(h),
        ) else {
            return;
        };
        copy(slot_s, s);
        copy(slot_y, y);
        *slot_sy = sy;
        *slot_yy = yy;
        self.head = (h + 1) % M;
        self.count = (self.count + 1).min(M);
    }

    /// Two-loop recursion (Nocedal & Wright Algorithm 7.4) restricted to the free components:
    /// writes `d = −H g` and returns the number of pairs used (0: `d` is not set).
    ///
    /// The work vector is zero on the active components throughout, so `sᵀq` and `yᵀr` over
    /// all components equal the free-set sums (fixed-order [`dot`]); only `sᵀy` and `yᵀy`
    /// need the mask, and when every component is free the stored full values are used.
    fn two_loop(&mut self, g: &[f32], free: &[bool], d: &mut [f32]) -> usize {
        let n = g.len().min(d.len()).min(N);
        let all_free = free.iter().all(|&f| f);
        for ((di, &gi), &fr) in d.iter_mut().zip(g).zip(free) {
            *di = if fr { gi } else { 0.0 };
        }
        let count = self.count.min(M);
        let mut used = 0usize;
        let mut gamma = 1.0f32;
        for k in 0..count {
            let j = (self.head + M - 1 - k) % M; // newest first
            let (Some(sj), Some(yj)) = (self.s[j].get(..n), self.y[j].get(..n)) else {
                return 0;
            };
            let (sy, yy) = if all_free {
                (self.sy[j], self.yy[j])
            } else {
                (dot_free(sj, yj, free), dot_free(yj, yj, free))
            };
            if !(sy > f32::EPSILON * yy && yy > 0.0) {
                self.rho[j] = 0.0;
                continue;
            }
            self.rho[j] = 1.0 / sy;
            if used == 0 {
                gamma = sy / yy;
            }
            let a = self.rho[j] * dot(sj, d);
            self.alpha[j] = a;
            for ((di, &yi), &fr) in d.iter_mut().zip(yj).zip(free) {
                if fr {
                    *di -= a * yi;
                }
            }
            used += 1;
        }
        if used == 0 {
            return 0;
        }
        for v in d.iter_mut() {
            *v *= gamma;
        }
        for k in (0..count).rev() {
            let j = (self.head + M - 1 - k) % M; // oldest first
            if self.rho[j] == 0.0 {
                continue;
            }
            let (Some(sj), Some(yj)) = (self.s[j].get(..n), self.y[j].get(..n)) else {
                return 0;
            };
            let c = self.alpha[j] - self.rho[j] * dot(yj, d);
            for ((di, &si), &fr) in d.iter_mut().zip(sj).zip(free) {
                if fr {
                    *di += c * si;
                }
            }
        }
        for v in d.iter_mut() {
            *v = -*v;
        }
        used
    }
}

/// Largest step the Moré–Thuente search may take on an unbounded ray.
const STEP_MAX: f32 = 1e10;

/// Checks a problem's sizes, start and bounds (see [`Lbfgs::minimize`] for the errors).
pub(crate) fn check_problem<const N: usize>(x: &[f32], lower: &[f32], upper: &[f32]) -> Result<()> {
    if x.is_empty() {
        return Err(Error::InvalidArgument);
    }
    if x.len() > N {
        return Err(Error::CapacityExceeded);
    }
    if lower.len() != x.len() || upper.len() != x.len() {
        return Err(Error::DimensionMismatch);
    }
    if !all_finite(x) || lower.iter().chain(upper).any(|b| b.is_nan()) {
        return Err(Error::NonFinite);
    }
    for (&l, &u) in lower.iter().zip(upper) {
        if l > u || l == f32::INFINITY || u == f32::NEG_INFINITY {
            return Err(Error::InvalidArgument);
        }
    }
    Ok(())
}

/// `P(v)` onto `[lo, hi]` (never panics; `lo ≤ hi` is checked beforehand).
#[inline]
fn project(v: f32, lo: f32, hi: f32) -> f32 {
    v.max(lo).min(hi)
}

/// One component of `P(x + α d)`: exactly the bound once `α` reaches the component's
/// breakpoint `(bound − x)/d` (computed as in [`feasible_direction`]), else the projected
/// step (`x + α_b·d` may round to an ulp inside the bound for the blocking component).
#[inline]
fn step_component(x: f32, d: f32, alpha: f32, lo: f32, hi: f32) -> f32 {
    if d < 0.0 && alpha >= (lo - x) / d {
        lo
    } else if d > 0.0 && alpha >= (hi - x) / d {
        hi
    } else {
        project(x + alpha * d, lo, hi)
    }
}

fn all_finite(v: &[f32]) -> bool {
    v.iter().all(|a| a.is_finite())
}

/// `dst ← src` over the common length (no length-mismatch panic).
#[inline]
pub(crate) fn copy(dst: &mut [f32], src: &[f32]) {
    for (d, s) in dst.iter_mut().zip(src) {
        *d = *s;
    }
}

/// `Σ_{i free} a_i b_i` in index order.
fn dot_free(a: &[f32], b: &[f32], free: &[bool]) -> f32 {
    let mut s = 0.0f32;
    for ((x, y), &fr) in a.iter().zip(b).zip(free) {
        if fr {
            s += x * y;
        }
    }
    s
}

/// Half-width of the ε-active band at a bound `b`: `2⁻²⁰·max(1, |b|)` (a fixed-width
/// ε-active set in the manner of Bertsekas 1982, whose ε shrinks with the iterate).
#[inline]
fn active_band(b: f32) -> f32 {
    const EPS: f32 = 1.0 / 1_048_576.0;
    EPS * b.abs().max(1.0)
}

/// Whether `x` is within the ε-active band of its lower / upper bound (`false` for an
/// infinite bound).
#[inline]
fn near_bounds(x: f32, lo: f32, hi: f32) -> (bool, bool) {
    (
        lo.is_finite() && x - lo <= active_band(lo),
        hi.is_finite() && hi - x <= active_band(hi),
    )
}

/// Marks the free components (see the module doc; with `band`, the ε-active set, else only
/// components exactly on a bound) and returns `‖pg‖_∞`.
fn free_set(x: &[f32], g: &[f32], lo: &[f32], hi: &[f32], free: &mut [bool], band: bool) -> f32 {
    let mut norm = 0.0f32;
    for ((((&xi, &gi), &l), &h), fr) in x.iter().zip(g).zip(lo).zip(hi).zip(free.iter_mut()) {
        let (near_lo, near_hi) = if band {
            near_bounds(xi, l, h)
        } else {
            (xi <= l, xi >= h)
        };
        // Fixed (lo == hi), or at (within the band of) a bound with the gradient pushing
        // outwards.
        let active = l >= h || (near_lo && gi > 0.0) || (near_hi && gi < 0.0);
        *fr = !active;
        if !active {
            norm = norm.max(gi.abs());
        }
    }
    norm
}

/// The bound an active component belongs on: the one its gradient pushes against (the lower
/// for `g > 0`, the upper for `g < 0`; `lo` for a fixed component, `lo == hi`).
#[inline]
fn active_bound(g: f32, lo: f32, hi: f32) -> f32 {
    if lo >= hi || g > 0.0 {
        lo
    } else {
        hi
    }
}

/// Zeroes components of `d` that leave the box at once and returns the largest `α` with
/// `x + α d` in the box (`+∞` if unbounded).
fn feasible_direction(x: &[f32], lo: &[f32], hi: &[f32], d: &mut [f32]) -> f32 {
    let mut amax = f32::INFINITY;
    for (((&xi, &l), &h), di) in x.iter().zip(lo).zip(hi).zip(d.iter_mut()) {
        if (*di < 0.0 && xi <= l) || (*di > 0.0 && xi >= h) {
            *di = 0.0;
        }
        let t = if *di < 0.0 {
            (l - xi) / *di
        } else if *di > 0.0 {
            (h - xi) / *di
        } else {
            f32::INFINITY
        };
        if t < amax {
            amax = t;
        }
    }
    amax
}

#[cfg(test)]
mod tests {
    use super::super::test_problems::{rosenbrock, Quadratic, Recorder};
    use super::*;

    type Opt = Lbfgs<64, 8>;

    fn cfg(max_iterations: u32, max_evaluations: u32, gtol: f32) -> LbfgsConfig {
        LbfgsConfig {
            max_iterations,
            max_evaluations,
            gradient_tolerance: gtol,
            value_tolerance: 0.0,
            ..LbfgsConfig::DEFAULT
        }
    }

    fn unbounded(n: usize) -> (Vec<f32>, Vec<f32>) {
        (vec![f32::NEG_INFINITY; n], vec![f32::INFINITY; n])
    }

    fn max_dev_from_one(x: &[f32]) -> f32 {
        x.iter().map(|v| (v - 1.0).abs()).fold(0.0, f32::max)
    }

    /// Checks, from the recorded evaluations only, that every accepted step satisfies the
    /// condition it claims, and returns how many steps were strong Wolfe.
    fn check_steps<O: Objective>(rec: &Recorder<O>, x0: &[f32], c1: f32, c2: f32) -> usize {
        let first = &rec.evals[0];
        assert_eq!(first.x, x0);
        let (mut xk, mut fk, mut gk) = (first.x.clone(), first.f, first.g.clone());
        let mut wolfe = 0;
        for (x1, f1, g1, kind, evals) in &rec.steps {
            // The reported iterate is one of the recorded evaluations, with its value and
            // gradient.
            let e = rec.evals[..*evals as usize]
                .iter()
                .rev()
                .find(|e| &e.x == x1)
                .expect("accepted point was evaluated");
            assert_eq!((e.f, &e.g), (*f1, g1));
            let s: Vec<f64> = x1.iter().zip(&xk).map(|(a, b)| (*a - *b) as f64).collect();
            let gs0: f64 = s.iter().zip(&gk).map(|(a, b)| a * *b as f64).sum();
            let gs1: f64 = s.iter().zip(g1).map(|(a, b)| a * *b as f64).sum();
            assert!(gs0 < 0.0, "step is not a descent step");
            let slack = 1e-6 * (fk as f64).abs().max(1e-30);
            assert!(
                (*f1 as f64) <= fk as f64 + c1 as f64 * gs0 + slack,
                "Armijo fails: {f1} > {fk} + {c1}·{gs0}"
            );
            match kind {
                StepKind::StrongWolfe => {
                    assert!(
                        gs1.abs() <= c2 as f64 * gs0.abs() * (1.0 + 1e-4),
                        "curvature fails: {gs1} vs {gs0}"
                    );
                    wolfe += 1;
                }
                StepKind::MaxStep => assert!(gs1 <= c1 as f64 * gs0 * (1.0 - 1e-4) + 1e-12),
                StepKind::Armijo => {}
            }
            (xk, fk, gk) = (x1.clone(), *f1, g1.clone());
        }
        wolfe
    }

    #[test]
    fn rosenbrock_2d_from_standard_start() {
        let mut opt = Opt::new(cfg(500, 2000, 1e-4)).unwrap();
        let mut rec = Recorder::new(rosenbrock);
        let x0 = [-1.2f32, 1.0];
        let mut x = x0;
        let (lo, hi) = unbounded(2);
        let r = opt.minimize(&mut rec, &mut x, &lo, &hi).unwrap();
        assert!(matches!(r.termination, Termination::Converged(_)), "{r:?}");
        assert!(max_dev_from_one(&x) < 1e-3, "{x:?} {r:?}");
        assert!(r.value < 1e-7, "{r:?}");
        assert_eq!(r.evaluations as usize, rec.evals.len());
        assert_eq!(r.iterations as usize, rec.steps.len());
        // The textbook counts are ~35 iterations; allow generous slack.
        assert!(r.iterations < 100, "{r:?}");
        let wolfe = check_steps(&rec, &x0, 1e-4, 0.9);
        assert!(
            wolfe + 2 >= rec.steps.len(),
            "{wolfe} of {}",
            rec.steps.len()
        );
    }

    #[test]
    fn rosenbrock_higher_dimensions() {
        for n in [4usize, 10, 20, 40] {
            let mut opt = Opt::new(cfg(2000, 5000, 1e-4)).unwrap();
            // Standard start of the chained Rosenbrock: (−1.2, 1, −1.2, 1, ...).
            let x0: Vec<f32> = (0..n)
                .map(|i| if i % 2 == 0 { -1.2 } else { 1.0 })
                .collect();
            let mut x = x0.clone();
            let (lo, hi) = unbounded(n);
            let mut rec = Recorder::new(rosenbrock);
            let r = opt.minimize(&mut rec, &mut x, &lo, &hi).unwrap();
            assert!(max_dev_from_one(&x) < 2e-3, "n={n} {r:?} {x:?}");
            assert!(r.value < 1e-6, "n={n} {r:?}");
            check_steps(&rec, &x0, 1e-4, 0.9);
        }
    }

    /// The case `random_box_qp` found (its committed regression seed): the minimiser has a
    /// component on a lower bound, which the iterates approach geometrically. Before the
    /// ε-active set that component stayed free an ulp inside its bound, every step was
    /// capped at a vanishing `α_b`, and the run stopped on the value test at f = 2.6098 with
    /// free gradients of 6 and 9. Now it lands on the bound and converges.
    #[test]
    fn a_component_creeping_onto_its_bound_becomes_active() {
        let mut q = Quadratic::rotated(4, 10f64.powf(2.825_389_562_901_728_7), 917);
        q.c.iter_mut().for_each(|c| *c *= 2.876_060_921_196_454);
        let lo = [-1.373_375_7f32, -0.190_086_9, 0.0, f32::NEG_INFINITY];
        let hi = [-1.373_375_7f32, f32::INFINITY, f32::INFINITY, 0.853_288_7];
        let mut x: Vec<f32> = lo
            .iter()
            .zip(&hi)
            .map(|(&l, &h)| 0.3f32.max(l).min(h))
            .collect();
        let mut opt = Lbfgs::<16, 5>::new(cfg(1000, 88, 1e-5)).unwrap();
        let r = opt.minimize(&mut q.clone(), &mut x, &lo, &hi).unwrap();
        assert_eq!(
            r.termination,
            Termination::Converged(ConvergenceReason::ProjectedGradient),
            "{r:?}"
        );
        assert_eq!(x[1], lo[1], "the bound component sits exactly on its bound");
        let g = q.gradient64(&x.iter().map(|&v| f64::from(v)).collect::<Vec<_>>());
        assert!(
            g[1] > 0.0 && g[2].abs() < 1e-4 && g[3].abs() < 1e-4,
            "{g:?}"
        );
        assert!(r.value < 2.49, "{r:?}");
    }

    /// The reviewer's two cases for the ε band: a box narrower than the band (the bound is
    /// chosen by the gradient, not by distance) and a start inside the band (moved onto the
    /// bound before the stop, not reported converged off it).
    #[test]
    fn the_band_picks_the_gradient_side_and_stops_only_on_the_bound() {
        struct F;
        impl Objective for F {
            fn eval(&mut self, x: &[f32], g: &mut [f32]) -> Result<f32> {
                g[0] = 1.0;
                g[1] = 2.0 * (x[1] - 1.0);
                Ok(x[0] + (x[1] - 1.0) * (x[1] - 1.0))
            }
        }
        let mut x = [0.8e-7f32, 0.0];
        let r = Opt::new(cfg(100, 100, 1e-6))
            .unwrap()
            .minimize(&mut F, &mut x, &[0.0, -5.0], &[1e-7, 5.0])
            .unwrap();
        assert!(matches!(r.termination, Termination::Converged(_)), "{r:?}");
        assert_eq!(x[0], 0.0, "{x:?}");
        assert!((x[1] - 1.0).abs() < 1e-3, "{x:?}");

        struct G;
        impl Objective for G {
            fn eval(&mut self, x: &[f32], g: &mut [f32]) -> Result<f32> {
                g[0] = 2.0 * (x[0] + 1.0);
                Ok((x[0] + 1.0) * (x[0] + 1.0))
            }
        }
        let mut x = [5e-7f32];
        let r = Opt::new(cfg(100, 100, 1e-6))
            .unwrap()
            .minimize(&mut G, &mut x, &[0.0], &[f32::INFINITY])
            .unwrap();
        assert_eq!(
            r.termination,
            Termination::Converged(ConvergenceReason::ProjectedGradient),
            "{r:?}"
        );
        assert_eq!(x[0], 0.0);
        assert_eq!(r.value, 1.0);
        assert_eq!(r.evaluations, 2, "one snap evaluation");
    }

    #[test]
    fn ill_conditioned_quadratic() {
        for seed in 0..3 {
            let q = Quadratic::rotated(20, 1e4, seed);
            let mut opt = Opt::new(cfg(1000, 3000, 1e-4)).unwrap();
            let mut rec = Recorder::new(q.clone());
            let x0 = vec![0.0f32; 20];
            let mut x = x0.clone();
            let (lo, hi) = unbounded(20);
            let r = opt.minimize(&mut rec, &mut x, &lo, &hi).unwrap();
            assert!(matches!(r.termination, Termination::Converged(_)), "{r:?}");
            // Closed-form minimiser c: ‖x − c‖ ≤ ‖∇f‖/λ_min = 1e-4·√n at the tolerance.
            let err = x
                .iter()
                .zip(&q.c)
                .map(|(a, b)| (*a as f64 - b).abs())
                .fold(0.0, f64::max);
            assert!(err < 2e-3, "seed {seed}: err {err} {r:?}");
            let wolfe = check_steps(&rec, &x0, 1e-4, 0.9);
            assert!(
                wolfe * 10 >= rec.steps.len() * 9,
                "{wolfe} of {}",
                rec.steps.len()
            );
            // Steepest descent with exact steps would need about cond·ln(f₀/f) ≈ 2e5 steps;
            // the tail below f ≈ 1e-8 fights the f32 grid (one ulp of x moves ∇f by ~6e-4).
            assert!(r.iterations < 700, "{r:?}");
        }
    }

    #[test]
    fn one_dimensional_bound_gives_zero_projected_gradient() {
        // min (x − 2)² on [−1, 1]: x = 1, projected gradient 0.
        let mut opt = Opt::new(cfg(50, 100, 1e-6)).unwrap();
        let mut f = |x: &[f32], g: &mut [f32]| {
            g[0] = 2.0 * (x[0] - 2.0);
            Ok((x[0] - 2.0) * (x[0] - 2.0))
        };
        let mut x = [-0.5f32];
        let r = opt.minimize(&mut f, &mut x, &[-1.0], &[1.0]).unwrap();
        assert_eq!(x, [1.0]);
        assert_eq!(
            r.termination,
            Termination::Converged(ConvergenceReason::ProjectedGradient)
        );
        assert_eq!(r.projected_gradient, 0.0);
        assert_eq!(r.value, 1.0);
    }

    /// Independent reference for a box-constrained strictly convex QP: cyclic coordinate
    /// descent in f64 (each coordinate minimised exactly, then clipped), run to convergence.
    fn coordinate_descent(q: &Quadratic, lo: &[f32], hi: &[f32]) -> Vec<f64> {
        let n = q.n;
        let mut x = vec![0.0f64; n];
        for i in 0..n {
            x[i] = 0.0f64.max(lo[i] as f64).min(hi[i] as f64);
        }
        for _ in 0..20000 {
            for i in 0..n {
                let g: f64 = (0..n).map(|j| q.a[i * n + j] * (x[j] - q.c[j])).sum();
                let xi = x[i] - g / q.a[i * n + i];
                x[i] = xi.max(lo[i] as f64).min(hi[i] as f64);
            }
        }
        x
    }

    #[test]
    fn active_bounds_diagonal_matches_projected_closed_form() {
        // Separable quadratic: the box minimiser is the clipped unconstrained one.
        let n = 12;
        let mut q = Quadratic::rotated(n, 1.0, 9);
        for i in 0..n {
            for j in 0..n {
                q.a[i * n + j] = if i == j { 1.0 + 10.0 * i as f64 } else { 0.0 };
            }
            q.c[i] = -3.0 + 0.5 * i as f64; // from −3 to 2.5
        }
        let lo = vec![-1.0f32; n];
        let hi = vec![1.0f32; n];
        let mut opt = Opt::new(cfg(200, 1000, 1e-5)).unwrap();
        let mut x = vec![0.3f32; n];
        let r = opt.minimize(&mut q.clone(), &mut x, &lo, &hi).unwrap();
        assert!(matches!(r.termination, Termination::Converged(_)), "{r:?}");
        // Active components land exactly on their bound; free ones are limited by the f32
        // resolution of f (≈ 50 here, ulp 4e-6: √(2·ulp/a_ii) ≈ 4e-4).
        let mut closed = vec![0.0f64; n];
        for i in 0..n {
            closed[i] = q.c[i].clamp(-1.0, 1.0);
            if q.c[i].abs() > 1.0 {
                assert_eq!(x[i] as f64, closed[i], "i={i}");
            } else {
                assert!(
                    (x[i] as f64 - closed[i]).abs() < 1e-3,
                    "i={i}: {} vs {}",
                    x[i],
                    closed[i]
                );
            }
        }
        let want = q.value64(&closed);
        assert!(
            (r.value as f64 - want).abs() <= 1e-6 * want,
            "{} vs {want}",
            r.value
        );
        // Bounds reached exactly, not approximately.
        assert_eq!(x[0], -1.0);
        assert_eq!(x[n - 1], 1.0);
    }

    #[test]
    fn active_bounds_rotated_satisfy_kkt_and_match_reference() {
        let mut kinds_seen = std::collections::BTreeSet::new();
        for seed in 0..4 {
            let n = 8;
            let mut q = Quadratic::rotated(n, 100.0, 100 + seed);
            q.c.iter_mut().for_each(|c| *c *= 3.0); // many components outside the box
            let lo: Vec<f32> = (0..n)
                .map(|i| if i % 3 == 0 { -0.5 } else { -1.0 })
                .collect();
            let hi: Vec<f32> = (0..n).map(|i| if i % 2 == 0 { 0.5 } else { 1.0 }).collect();
            let mut opt = Opt::new(cfg(500, 2000, 1e-5)).unwrap();
            let x0 = vec![0.0f32; n];
            let mut x = x0.clone();
            let mut rec = Recorder::new(q.clone());
            let r = opt.minimize(&mut rec, &mut x, &lo, &hi).unwrap();
            assert!(matches!(r.termination, Termination::Converged(_)), "{r:?}");
            // Every evaluated point is feasible; every step satisfies its claimed condition.
            for e in &rec.evals {
                assert!(e
                    .x
                    .iter()
                    .zip(&lo)
                    .zip(&hi)
                    .all(|((v, l), h)| v >= l && v <= h));
            }
            check_steps(&rec, &x0, 1e-4, 0.9);
            for s in &rec.steps {
                kinds_seen.insert(format!("{:?}", s.3));
            }
            let x64: Vec<f64> = x.iter().map(|&v| v as f64).collect();
            let g = q.gradient64(&x64);
            let mut active = 0;
            for i in 0..n {
                assert!(x[i] >= lo[i] && x[i] <= hi[i]);
                if x[i] == lo[i] {
                    assert!(g[i] >= -1e-4, "KKT at lower bound {i}: {}", g[i]);
                    active += 1;
                } else if x[i] == hi[i] {
                    assert!(g[i] <= 1e-4, "KKT at upper bound {i}: {}", g[i]);
                    active += 1;
                } else {
                    assert!(g[i].abs() <= 1e-3, "KKT interior {i}: {}", g[i]);
                }
            }
            assert!(
                active >= 1 && active < n,
                "seed {seed}: mixed active set wanted, {active} active"
            );
            let reference = coordinate_descent(&q, &lo, &hi);
            for i in 0..n {
                assert!(
                    (x64[i] - reference[i]).abs() < 1e-3,
                    "seed {seed} i={i}: {} vs {}",
                    x64[i],
                    reference[i]
                );
            }
            assert!(q.value64(&x64) <= q.value64(&reference) + 1e-6);
        }
        // Both searches (ray with Moré–Thuente, projected arc) were exercised.
        assert!(
            kinds_seen.contains("StrongWolfe") && kinds_seen.contains("Armijo"),
            "{kinds_seen:?}"
        );
    }

    #[test]
    fn start_at_kkt_point_stops_at_once() {
        // Box [−2, 0] × [4, 5], start at the corner (0, 4): ∇f(0, 4) = (−2, 800), so x₀ sits
        // on its upper bound with g₀ < 0 and x₁ on its lower bound with g₁ > 0 — a KKT point
        // (f = 100·16 + 1 = 1601).
        let mut opt = Opt::new(LbfgsConfig::DEFAULT).unwrap();
        let mut rec = Recorder::new(rosenbrock);
        let mut x = [0.0f32, 4.0];
        let r = opt
            .minimize(&mut rec, &mut x, &[-2.0, 4.0], &[0.0, 5.0])
            .unwrap();
        assert_eq!(
            r.termination,
            Termination::Converged(ConvergenceReason::ProjectedGradient)
        );
        assert_eq!(
            (r.evaluations, r.iterations, r.projected_gradient),
            (1, 0, 0.0)
        );
        assert_eq!(x, [0.0, 4.0]);
        assert_eq!(r.value, 1601.0);
    }

    #[test]
    fn rosenbrock_with_bound_excluding_optimum() {
        // Box x ∈ [−2, 0.5] × [−2, 2]: the minimiser of the 2-D Rosenbrock is on x₀ = 0.5,
        // where f(0.5, y) is minimal at y = 0.25 (closed form: y = x₀²).
        let mut opt = Opt::new(cfg(500, 2000, 1e-5)).unwrap();
        let mut x = [-1.2f32, 1.0];
        let r = opt
            .minimize(&mut rosenbrock, &mut x, &[-2.0, -2.0], &[0.5, 2.0])
            .unwrap();
        assert!(matches!(r.termination, Termination::Converged(_)), "{r:?}");
        assert_eq!(x[0], 0.5);
        assert!((x[1] - 0.25).abs() < 1e-4, "{x:?}");
        assert!((r.value - 0.25).abs() < 1e-5);
    }

    #[test]
    fn rosenbrock_box_many_active_bounds_kkt() {
        // Chained Rosenbrock-10 on a box that cuts off (1, …, 1): x₀ ≤ 0.6 and every other
        // coordinate ≤ 0.6; the KKT conditions are checked, not a guessed active set.
        let n = 10;
        let lo = vec![-2.0f32; n];
        let hi: Vec<f32> = (0..n).map(|i| if i % 2 == 0 { 0.6 } else { 2.0 }).collect();
        let mut opt = Opt::new(cfg(2000, 5000, 1e-4)).unwrap();
        let mut x: Vec<f32> = (0..n)
            .map(|i| if i % 2 == 0 { -1.2 } else { 1.0 })
            .collect();
        let r = opt.minimize(&mut rosenbrock, &mut x, &lo, &hi).unwrap();
        assert!(matches!(r.termination, Termination::Converged(_)), "{r:?}");
        // KKT from an f64 gradient at the result.
        let x64: Vec<f64> = x.iter().map(|&v| v as f64).collect();
        let mut g = vec![0.0f64; n];
        for i in 0..n - 1 {
            let t = x64[i + 1] - x64[i] * x64[i];
            g[i] += -400.0 * x64[i] * t - 2.0 * (1.0 - x64[i]);
            g[i + 1] += 200.0 * t;
        }
        let mut active = 0;
        for i in 0..n {
            if x[i] == lo[i] {
                assert!(g[i] >= -1e-2, "{i}: {}", g[i]);
                active += 1;
            } else if x[i] == hi[i] {
                assert!(g[i] <= 1e-2, "{i}: {}", g[i]);
                active += 1;
            } else {
                assert!(g[i].abs() <= 1e-2, "{i}: {} at {x:?}", g[i]);
            }
        }
        assert!(active >= 1, "{active} active at {x:?}");
    }

    #[test]
    fn fixed_variable_and_projected_start() {
        // lo == hi fixes x₁; the start (5, 5) is projected into the box.
        let mut opt = Opt::new(cfg(100, 500, 1e-5)).unwrap();
        let mut rec = Recorder::new(rosenbrock);
        let mut x = [5.0f32, 5.0];
        let r = opt
            .minimize(&mut rec, &mut x, &[-3.0, 0.64], &[3.0, 0.64])
            .unwrap();
        assert_eq!(rec.evals[0].x, vec![3.0, 0.64]);
        assert!(rec.evals.iter().all(|e| e.x[1] == 0.64));
        // min over x₀ of 100(0.64 − x₀²)² + (1 − x₀)²: grid reference.
        let best_grid = (0..=600_000)
            .map(|k| -3.0 + 6.0 * k as f64 / 600_000.0)
            .map(|a: f64| 100.0 * (0.64 - a * a).powi(2) + (1.0 - a).powi(2))
            .fold(f64::INFINITY, f64::min);
        assert!(
            (r.value as f64 - best_grid).abs() < 1e-5,
            "{r:?} vs {best_grid}"
        );
    }

    #[test]
    fn evaluation_cap_is_never_exceeded() {
        for cap in 1..=40u32 {
            let mut opt = Opt::new(cfg(1000, cap, 1e-6)).unwrap();
            let mut rec = Recorder::new(rosenbrock);
            let mut x = [-1.2f32, 1.0];
            let r = opt
                .minimize(&mut rec, &mut x, &[-5.0, -5.0], &[5.0, 5.0])
                .unwrap();
            assert!(
                rec.evals.len() as u32 <= cap,
                "cap {cap}: {}",
                rec.evals.len()
            );
            assert_eq!(r.evaluations as usize, rec.evals.len());
            assert_eq!(r.termination, Termination::EvaluationCap, "cap {cap}");
            // The returned point is the best evaluated one.
            let best = rec.evals.iter().map(|e| e.f).fold(f32::INFINITY, f32::min);
            assert_eq!(r.value, best);
            let at = rec.evals.iter().find(|e| e.f == best).unwrap();
            assert_eq!(x.to_vec(), at.x);
        }
    }

    #[test]
    fn iteration_cap_is_respected() {
        for cap in [1u32, 2, 5, 10] {
            let mut opt = Opt::new(cfg(cap, 10_000, 1e-6)).unwrap();
            let mut rec = Recorder::new(rosenbrock);
            let mut x = [-1.2f32, 1.0];
            let (lo, hi) = unbounded(2);
            let r = opt.minimize(&mut rec, &mut x, &lo, &hi).unwrap();
            assert_eq!(r.iterations, cap);
            assert_eq!(rec.steps.len() as u32, cap);
            assert_eq!(r.termination, Termination::IterationCap);
        }
    }

    #[test]
    fn line_search_trial_cap_is_respected() {
        // With one trial per search, every iteration uses at most 2 evaluations (quasi-Newton
        // try plus one steepest-descent retry).
        let config = LbfgsConfig {
            max_line_search_trials: 1,
            ..cfg(50, 10_000, 1e-6)
        };
        let mut opt = Opt::new(config).unwrap();
        let mut rec = Recorder::new(rosenbrock);
        let mut x = [-1.2f32, 1.0];
        let (lo, hi) = unbounded(2);
        let r = opt.minimize(&mut rec, &mut x, &lo, &hi).unwrap();
        assert!(r.evaluations <= 1 + 2 * (r.iterations + 1), "{r:?}");
    }

    #[test]
    fn non_finite_trials_are_shortened_not_fatal() {
        // Pseudo-Huber f = √(1 + (x−1)²) − 1 is NaN for x > 1.2; from x = −20 the slope is
        // ≈ −1 for a long way, the search extrapolates into the NaN region, must back off
        // and still reach the minimiser 1.
        let mut opt = Opt::new(cfg(100, 500, 1e-5)).unwrap();
        let mut nan_seen = 0;
        let mut f = |x: &[f32], g: &mut [f32]| {
            let t = x[0] as f64 - 1.0;
            if x[0] > 1.2 {
                nan_seen += 1;
                g[0] = f32::NAN;
                return Ok(f32::NAN);
            }
            let r = (1.0 + t * t).sqrt();
            g[0] = (t / r) as f32;
            Ok((r - 1.0) as f32)
        };
        let mut x = [-20.0f32];
        let r = opt
            .minimize(&mut f, &mut x, &[f32::NEG_INFINITY], &[f32::INFINITY])
            .unwrap();
        assert!(matches!(r.termination, Termination::Converged(_)), "{r:?}");
        assert!((x[0] - 1.0).abs() < 1e-4, "{x:?} {r:?}");
        assert!(nan_seen > 0, "the test must exercise the NaN path");
    }

    #[test]
    fn line_search_failure_is_reported_with_best_point() {
        // A "gradient" that points uphill: no decrease along −g, the search fails.
        let mut opt = Opt::new(cfg(10, 1000, 1e-6)).unwrap();
        let mut f = |x: &[f32], g: &mut [f32]| {
            g[0] = -2.0 * x[0];
            Ok(x[0] * x[0])
        };
        let mut x = [1.0f32];
        let r = opt
            .minimize(&mut f, &mut x, &[f32::NEG_INFINITY], &[f32::INFINITY])
            .unwrap();
        assert_eq!(r.termination, Termination::LineSearchFailed);
        assert_eq!(x, [1.0]);
        assert_eq!(r.value, 1.0);
        assert_eq!(
            r.evaluations,
            1 + LbfgsConfig::DEFAULT.max_line_search_trials
        );
    }

    #[test]
    fn bad_input_is_rejected_and_nothing_changes() {
        let mut opt = Opt::new(LbfgsConfig::DEFAULT).unwrap();
        let mut calls = 0;
        let mut f = |x: &[f32], g: &mut [f32]| {
            calls += 1;
            rosenbrock(x, g)
        };
        let inf = f32::INFINITY;
        type Case<'a> = (&'a [f32], &'a [f32], &'a [f32], Error);
        let cases: [Case<'_>; 10] = [
            (
                &[f32::NAN, 1.0],
                &[-2.0, -2.0],
                &[2.0, 2.0],
                Error::NonFinite,
            ),
            (&[inf, 1.0], &[-2.0, -2.0], &[2.0, 2.0], Error::NonFinite),
            (
                &[0.0, 1.0],
                &[-2.0, f32::NAN],
                &[2.0, 2.0],
                Error::NonFinite,
            ),
            (
                &[0.0, 1.0],
                &[-2.0, 3.0],
                &[2.0, 2.0],
                Error::InvalidArgument,
            ),
            (
                &[0.0, 1.0],
                &[inf, -2.0],
                &[inf, 2.0],
                Error::InvalidArgument,
            ),
            (
                &[0.0, 1.0],
                &[-2.0, -inf],
                &[2.0, -inf],
                Error::InvalidArgument,
            ),
            (&[], &[], &[], Error::InvalidArgument),
            (&[0.0, 1.0], &[-2.0], &[2.0, 2.0], Error::DimensionMismatch),
            (
                &[0.0, 1.0],
                &[-2.0, -2.0],
                &[2.0, 2.0, 2.0],
                Error::DimensionMismatch,
            ),
            (&[0.0; 65], &[-1.0; 65], &[1.0; 65], Error::CapacityExceeded),
        ];
        for (x0, lo, hi, want) in cases {
            let mut x = x0.to_vec();
            let before: Vec<u32> = x.iter().map(|v| v.to_bits()).collect();
            assert_eq!(
                opt.minimize(&mut f, &mut x, lo, hi),
                Err(want),
                "{x0:?} {lo:?} {hi:?}"
            );
            assert_eq!(x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), before);
        }
        assert_eq!(calls, 0);
        // NaN at the start point: an error after one evaluation, x unchanged.
        let mut g = |_: &[f32], g: &mut [f32]| {
            g.fill(0.0);
            Ok(f32::NAN)
        };
        let mut x = [0.25f32, 0.5];
        assert_eq!(
            opt.minimize(&mut g, &mut x, &[-1.0; 2], &[1.0; 2]),
            Err(Error::NonFinite)
        );
        assert_eq!(x, [0.25, 0.5]);
        // An objective error mid-run is passed on, x unchanged.
        let mut k = 0;
        let mut h = |x: &[f32], g: &mut [f32]| {
            k += 1;
            if k == 3 {
                return Err(Error::Empty);
            }
            rosenbrock(x, g)
        };
        let mut x = [-1.2f32, 1.0];
        assert_eq!(
            opt.minimize(&mut h, &mut x, &[-5.0; 2], &[5.0; 2]),
            Err(Error::Empty)
        );
        assert_eq!(x, [-1.2, 1.0]);
    }

    #[test]
    fn bad_configs_are_rejected() {
        let d = LbfgsConfig::DEFAULT;
        for bad in [
            LbfgsConfig {
                max_iterations: 0,
                ..d
            },
            LbfgsConfig {
                max_evaluations: 0,
                ..d
            },
            LbfgsConfig {
                max_line_search_trials: 0,
                ..d
            },
            LbfgsConfig {
                gradient_tolerance: -1.0,
                ..d
            },
            LbfgsConfig {
                gradient_tolerance: f32::NAN,
                ..d
            },
            LbfgsConfig {
                value_tolerance: f32::INFINITY,
                ..d
            },
            LbfgsConfig { armijo: 0.0, ..d },
            LbfgsConfig { armijo: 0.95, ..d },
            LbfgsConfig {
                curvature: 1.0,
                ..d
            },
        ] {
            assert_eq!(bad.validate(), Err(Error::InvalidArgument), "{bad:?}");
            assert!(Opt::new(bad).is_err());
        }
        assert!(Lbfgs::<0, 4>::new(d).is_err());
        assert!(Lbfgs::<4, 0>::new(d).is_err());
        assert_eq!(*Opt::new(d).unwrap().config(), d);
    }

    #[test]
    fn deterministic_and_independent_of_workspace_history() {
        let q = Quadratic::rotated(16, 1e3, 5);
        let run = |opt: &mut Opt| {
            let mut x = vec![0.5f32; 16];
            let r = opt
                .minimize(&mut q.clone(), &mut x, &[-2.0; 16], &[2.0; 16])
                .unwrap();
            (r, x.iter().map(|v| v.to_bits()).collect::<Vec<_>>())
        };
        let mut a = Opt::new(cfg(300, 1000, 1e-5)).unwrap();
        let first = run(&mut a);
        // Dirty the workspace with another problem, then repeat on it and on a fresh one.
        let mut x = [-1.2f32, 1.0];
        a.minimize(&mut rosenbrock, &mut x, &[-5.0; 2], &[5.0; 2])
            .unwrap();
        assert_eq!(run(&mut a), first);
        assert_eq!(run(&mut Opt::new(cfg(300, 1000, 1e-5)).unwrap()), first);
    }

    #[test]
    fn maximising_by_negation() {
        // max −(x−0.3)² − 2(y+0.2)²: minimise the negation; the value is −max.
        let mut opt = Opt::new(cfg(100, 500, 1e-6)).unwrap();
        let mut neg = |x: &[f32], g: &mut [f32]| {
            let j = -(x[0] - 0.3) * (x[0] - 0.3) - 2.0 * (x[1] + 0.2) * (x[1] + 0.2);
            g[0] = 2.0 * (x[0] - 0.3);
            g[1] = 4.0 * (x[1] + 0.2);
            Ok(-j)
        };
        let mut x = [1.0f32, 1.0];
        let r = opt
            .minimize(&mut neg, &mut x, &[-1.0; 2], &[1.0; 2])
            .unwrap();
        assert!(
            (x[0] - 0.3).abs() < 1e-5 && (x[1] + 0.2).abs() < 1e-5,
            "{x:?}"
        );
        assert!(r.value.abs() < 1e-9);
    }
}

#[cfg(test)]
mod props {
    use super::super::test_problems::{Quadratic, Recorder};
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

        /// Random box-constrained strictly convex QPs: the result is feasible, never worse
        /// than the start, satisfies the KKT conditions, and matches the value of an f64
        /// projected-gradient reference; the evaluation cap holds.
        #[test]
        fn random_box_qp(
            n in 1usize..10,
            seed in 0u64..1000,
            log_cond in 0.0f64..3.0,
            scale in 0.5f64..4.0,
            bounds in proptest::collection::vec((-2.0f32..0.0, 0.0f32..2.0, 0u8..4), 10),
            cap in 5u32..400,
        ) {
            let mut q = Quadratic::rotated(n, 10f64.powf(log_cond), seed);
            q.c.iter_mut().for_each(|c| *c *= scale);
            // Kind 0: both bounds, 1: no lower, 2: no upper, 3: fixed at the lower bound.
            let lo: Vec<f32> = bounds[..n]
                .iter()
                .map(|&(l, _, k)| if k == 1 { f32::NEG_INFINITY } else { l })
                .collect();
            let hi: Vec<f32> = bounds[..n]
                .iter()
                .map(|&(l, h, k)| match k { 2 => f32::INFINITY, 3 => l, _ => h })
                .collect();
            let x0: Vec<f32> = lo.iter().zip(&hi).map(|(&l, &h)| 0.3f32.max(l).min(h)).collect();
            let config = LbfgsConfig {
                max_evaluations: cap,
                max_iterations: 1000,
                gradient_tolerance: 1e-5,
                value_tolerance: 0.0,
                ..LbfgsConfig::DEFAULT
            };
            let mut opt = Lbfgs::<16, 5>::new(config).unwrap();
            let mut rec = Recorder::new(q.clone());
            let mut x = x0.clone();
            let r = opt.minimize(&mut rec, &mut x, &lo, &hi).unwrap();
            prop_assert!(rec.evals.len() as u32 <= cap);
            prop_assert!(rec
                .evals
                .iter()
                .all(|e| e.x.iter().zip(&lo).zip(&hi).all(|((v, l), h)| v >= l && v <= h)));
            prop_assert!(r.value <= rec.evals[0].f);
            if matches!(r.termination, Termination::Converged(_)) {
                let x64: Vec<f64> = x.iter().map(|&v| v as f64).collect();
                let g = q.gradient64(&x64);
                // Decreases below f32 resolution are invisible: a step 1/λ_max along the
                // free gradient would gain ‖g‖²/(2λ_max), so at a stop ‖g‖ is at most about
                // √(8 ε |f| λ_max) (ε = 2⁻²³); margin 30.
                let lmax = 10f64.powf(log_cond);
                let f_at = q.value64(&x64).abs().max(1e-6);
                let gscale = 1e-5 + 30.0 * (8.0 * f32::EPSILON as f64 * f_at * lmax).sqrt();
                for i in 0..n {
                    if x[i] > lo[i] && x[i] < hi[i] {
                        prop_assert!(g[i].abs() <= gscale, "interior {i}: {} > {gscale}", g[i]);
                    } else if x[i] == lo[i] && lo[i] < hi[i] {
                        prop_assert!(g[i] >= -gscale);
                    } else if x[i] == hi[i] && lo[i] < hi[i] {
                        prop_assert!(g[i] <= gscale);
                    }
                }
                // Reference: projected gradient descent with step 1/λ_max in f64.
                let mut z: Vec<f64> = x0.iter().map(|&v| v as f64).collect();
                for _ in 0..20_000 {
                    let gz = q.gradient64(&z);
                    for i in 0..n {
                        z[i] = (z[i] - gz[i] / lmax).max(lo[i] as f64).min(hi[i] as f64);
                    }
                }
                let (fx, fz) = (q.value64(&x64), q.value64(&z));
                prop_assert!(fx <= fz + 1e-4 * (1.0 + fz.abs()), "{fx} vs reference {fz}");
            }
        }
    }
}
