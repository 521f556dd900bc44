//! The Metropolis sampler of the thesis (section 5.4: "the samples are obtained using
//! Metropolis Markov chain methods"): a random-walk kernel inside the unit ball `‖w‖ ≤ 1`
//! targeting `p(w | D) ∝ 1_{‖w‖≤1} Π_i P(I_i | w)` (eq. 5.4, 5.7, 5.12) — or on the unit
//! sphere, its proposals projected onto `‖w‖ = 1` ([`Prior`]) — and the baseline
//! sampler that re-runs one chain over all evidence after every answer (Bıyık et al. 2019:
//! step 0.1, burn-in 1000, thinning 50; APReL: burn-in 200, thinning 20).
//!
//! Determinism: every step draws exactly `dim` normals and one uniform, whether or not the
//! proposal leaves the support, so the stream stays aligned regardless of acceptance.

use super::evidence::EvidenceView;
use super::prior::Prior;
use super::MAX_DIM;
use crate::math::log::log;
use crate::rng::Rng;
use crate::{Error, Result};

/// The proposal of the random-walk kernel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Proposal<'a> {
    /// `w' = w + step·z`, `z ~ N(0, I)` (the thesis / Bıyık kernel; `step` in units of `w`).
    Isotropic(f32),
    /// `w' = w + scale·L z` with `L` a lower-triangular `dim × dim` factor (row-major) of a
    /// proposal covariance (the particle sampler uses the posterior's covariance).
    Correlated {
        /// Lower-triangular factor, `dim²` floats.
        factor: &'a [f32],
        /// Multiplier of `L z`.
        scale: f32,
    },
}

/// One Metropolis step from `w` (with cached log-likelihood `ll = ln P(D | w)`), in place.
/// Proposals outside the unit ball are rejected (prior 0). Returns whether it moved.
///
/// Cost: `dim` normals, one uniform, `dim²` multiply-adds, and one evaluation of
/// [`EvidenceView::log_likelihood`] if the proposal is inside the ball.
///
/// # Errors
/// [`Error::InvalidArgument`] if `w.len()` is 0 or above [`MAX_DIM`] or differs from the
/// evidence dimension, or a correlated factor is not `dim²` long. Nothing is drawn then.
pub fn metropolis_step(
    w: &mut [f32],
    ll: &mut f32,
    proposal: Proposal<'_>,
    evidence: &EvidenceView<'_>,
    beta: f32,
    delta: f32,
    rng: &mut Rng,
) -> Result<bool> {
    metropolis_step_with_prior(
        w,
        ll,
        proposal,
        evidence,
        None,
        Prior::UnitBall,
        beta,
        delta,
        rng,
    )
}

/// [`metropolis_step`] for the target `1_S(w) exp(q(w)) Π_i P(I_i | w)` with an extra
/// quadratic log-prior `q` ([`super::fold::QuadraticPrior`], the folded evidence of a
/// posterior past its capacity) and the support `S` of `support` (ball: proposals outside
/// rejected; sphere: proposals projected onto it, [`Prior::admit`]); `ll` is then
/// `ln P(D | w) + q(w)`. `None` and [`Prior::UnitBall`] are [`metropolis_step`] exactly.
///
/// # Errors
/// As [`metropolis_step`], plus [`Error::InvalidArgument`] if the prior's dimension differs.
#[allow(clippy::too_many_arguments)]
pub fn metropolis_step_with_prior(
    w: &mut [f32],
    ll: &mut f32,
    proposal: Proposal<'_>,
    evidence: &EvidenceView<'_>,
    prior: Option<&super::fold::QuadraticPrior<'_>>,
    support: Prior,
    beta: f32,
    delta: f32,
    rng: &mut Rng,
) -> Result<bool> {
    let d = w.len();
    if prior.is_some_and(|q| q.dim() != d) {
        return Err(Error::InvalidArgument);
    }
    if d == 0 || d > MAX_DIM || d != evidence.dim() {
        return Err(Error::InvalidArgument);
    }
    if let Proposal::Correlated { factor, .. } = proposal {
        if factor.len() != d * d {
            return Err(Error::InvalidArgument);
        }
    }
    let mut z = [0.0f32; MAX_DIM];
    for v in z.iter_mut().take(d) {
        *v = rng.normal();
    }
    let u = rng.uniform_open0();
    let mut wp = [0.0f32; MAX_DIM];
    let wp = &mut wp[..d];
    let z = &z[..d];
    match proposal {
        Proposal::Isotropic(step) => {
            for ((p, &wj), &zj) in wp.iter_mut().zip(w.iter()).zip(z) {
                *p = wj + step * zj;
            }
        }
        Proposal::Correlated { factor, scale } => {
            for (i, ((p, &wi), row)) in wp
                .iter_mut()
                .zip(w.iter())
                .zip(factor.chunks_exact(d))
                .enumerate()
            {
                let mut s = 0.0f32;
                for (&l, &zk) in row.iter().zip(z).take(i + 1) {
                    s += l * zk;
                }
                *p = wi + scale * s;
            }
        }
    }
    if !support.admit(wp) {
        return Ok(false);
    }
    let wp = &*wp;
    let mut llp = evidence.log_likelihood(wp, beta, delta);
    if let Some(q) = prior {
        llp += q.log_value(wp);
    }
    if log(u) < llp - *ll {
        for (x, &y) in w.iter_mut().zip(wp) {
            *x = y;
        }
        *ll = llp;
        Ok(true)
    } else {
        Ok(false)
    }
}

/// Settings of the baseline chain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChainConfig {
    /// Proposal standard deviation (units of `w`); Bıyık et al. use 0.1.
    pub step: f32,
    /// Steps discarded before the first sample.
    pub burn_in: u32,
    /// Steps between kept samples (≥ 1; 1 keeps every step).
    pub thinning: u32,
}

impl ChainConfig {
    /// Checks `0 < step ≤ 2`, `thinning ≥ 1`.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] otherwise.
    pub fn validate(&self) -> Result<()> {
        if !(self.step > 0.0 && self.step <= 2.0) || self.thinning == 0 {
            return Err(Error::InvalidArgument);
        }
        Ok(())
    }

    /// Number of Metropolis steps for `samples` outputs: `burn_in + samples·thinning`
    /// (saturating).
    pub const fn steps(&self, samples: usize) -> u64 {
        (self.burn_in as u64).saturating_add((samples as u64).saturating_mul(self.thinning as u64))
    }
}

/// Runs one Metropolis chain over all `evidence` from `start` and writes `M = loglik.len()`
/// samples (row-major into `samples`, `M·dim` floats) and their log-likelihoods, on the
/// support of `support` ([`metropolis_step_with_prior`]). The start is moved into the support
/// ([`Prior::start`]: on the ball a start outside is pulled onto radius `1 − 10⁻⁶`). Returns
/// the acceptance rate.
///
/// This is the thesis' sampler, re-run after every answer: cost
/// `(burn_in + M·thinning)·(dim² + len·(dim + 1))` multiply-adds plus as many log-sigmoids
/// per evidence item — bounded by the configuration.
///
/// # Errors
/// [`Error::InvalidArgument`] (bad config, `dim` out of range, empty output),
/// [`Error::DimensionMismatch`] (lengths), [`Error::NonFinite`] (start not finite). Nothing is
/// written or drawn on error.
#[allow(clippy::too_many_arguments)]
pub fn run_chain(
    cfg: &ChainConfig,
    start: &[f32],
    evidence: &EvidenceView<'_>,
    support: Prior,
    beta: f32,
    delta: f32,
    rng: &mut Rng,
    samples: &mut [f32],
    loglik: &mut [f32],
) -> Result<f32> {
    cfg.validate()?;
    let d = start.len();
    if d == 0 || d > MAX_DIM || d != evidence.dim() || loglik.is_empty() {
        return Err(Error::InvalidArgument);
    }
    if loglik.len().checked_mul(d) != Some(samples.len()) {
        return Err(Error::DimensionMismatch);
    }
    crate::error::ensure_finite(start)?;
    let mut w = [0.0f32; MAX_DIM];
    for (x, &y) in w.iter_mut().zip(start) {
        *x = y;
    }
    let w = &mut w[..d];
    support.start(w);
    let mut ll = evidence.log_likelihood(w, beta, delta);
    let prop = Proposal::Isotropic(cfg.step);
    let mut accepted = 0u64;
    for _ in 0..cfg.burn_in {
        accepted += metropolis_step_with_prior(
            w, &mut ll, prop, evidence, None, support, beta, delta, rng,
        )? as u64;
    }
    for (out, l) in samples.chunks_exact_mut(d.max(1)).zip(loglik.iter_mut()) {
        for _ in 0..cfg.thinning {
            accepted += metropolis_step_with_prior(
                w, &mut ll, prop, evidence, None, support, beta, delta, rng,
            )? as u64;
        }
        for (o, &x) in out.iter_mut().zip(w.iter()) {
            *o = x;
        }
        *l = ll;
    }
    let total = cfg.steps(loglik.len());
    Ok(if total > 0 {
        (accepted as f64 / total as f64) as f32
    } else {
        0.0
    })
}
