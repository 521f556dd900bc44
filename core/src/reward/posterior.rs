//! The posterior over reward weights `w` (thesis section 5.3, eq. 5.4–5.7; multiple evidence
//! eq. 5.12), kept as `M` weighted samples in caller memory.
//!
//! Prior: uniform in the unit ball `‖w‖ ≤ 1` (section 5.3), or on the unit sphere `‖w‖ = 1`
//! (APReL's; [`PosteriorConfig::prior`], [`super::prior`]). Likelihood: `σ(I·β·w·ψ)` (eq. 5.7)
//! or the weak "about equal" model when `δ > 0` ([`super::likelihood`]).
//!
//! Two samplers ([`Sampler`]):
//! - [`Sampler::Particles`] (default): the `M` particles are reweighted by the likelihood of
//!   each answer, `ln π_m += Σ_k ln P(I_k | w_m)`. When the effective sample size
//!   `1/Σπ²` falls below `M/2` they are resampled (systematic resampling, in place) and then
//!   rejuvenated by a fixed number of Metropolis steps over all stored evidence, with a
//!   proposal `scale·L z` where `L Lᵀ` is the weighted particle covariance (plus a floor of
//!   `10⁻⁴·I`) computed before resampling (on the sphere the isotropic projected proposal
//!   with step `scale·√(tr Σ/d)`, [`Prior::isotropic_step`]).
//! - [`Sampler::Metropolis`] (the thesis' baseline, for A/B comparison): after every answer,
//!   one Metropolis chain (isotropic step, burn-in, thinning) is re-run over all evidence from
//!   the current posterior mean; its `M` thinned states become equally weighted samples.
//!
//! **Cost of one update** (`K` answers, `n` stored items after the update, `d` dimension,
//! `R` rejuvenation steps) — bounded by the configuration:
//! - particles: `K·M·(d+1)` multiply-adds and `K·M` log-sigmoids for the reweighting, plus,
//!   when resampling is triggered, `M·d²` for the covariance, `O(M·d)` for resampling and
//!   `R·M` Metropolis steps of `d² + n·(d+1)` multiply-adds and `n` log-sigmoids each;
//! - Metropolis: `(burn_in + M·thinning)` steps of `d² + n·(d+1)` multiply-adds and `n`
//!   log-sigmoids each.
//!
//! **Determinism**: one seed gives independent streams for the prior, the Metropolis
//! proposals, the resampling offsets and random queries; every step draws a fixed number of
//! numbers; all sums run in sample order. Same seed and answers ⇒ same bits.
//!
//! **Failure atomicity**: every check (dimensions, finite, non-zero and bounded ψ, allowed
//! answers, capacity) runs before anything is written; a failed call leaves the state and the
//! arena bit-identical.
//!
//! ```
//! use consim_core::reward::{Answer, Posterior, PosteriorConfig};
//! let cfg = PosteriorConfig::particles(2, 256, 16);
//! let mut arena = [0.0f32; 2048];
//! assert!(cfg.floats_needed() <= arena.len());
//! let mut post = Posterior::new(cfg, &mut arena, 7).unwrap();
//! post.update(&[1.0, 0.0], Answer::PreferA).unwrap();
//! let mut mean = [0.0f32; 2];
//! post.mean(&mut mean).unwrap();
//! assert!(mean[0] > 0.1);
//! ```

use super::answer::Answer;
use super::choice::Choice;
use super::evidence::{evidence_floats, EvidenceStore, EvidenceView};
use super::fold::QuadraticPrior;
use super::mcmc::{metropolis_step_with_prior, run_chain, ChainConfig, Proposal};
use super::metrics;
use super::prior::Prior;
use super::sample_set::SampleSet;
use super::{check_beta, check_psi, MAX_DELTA, MAX_DIM, MAX_EVIDENCE, MAX_SAMPLES};
use crate::math::exp::exp;
use crate::math::kernel::dot;
use crate::math::linalg::cholesky_jittered;
use crate::math::take_front;
use crate::rng::{Rng, StreamId};
use crate::{Error, Result};
use libm::{ceilf, sqrtf};

/// Largest number of rejuvenation steps per particle and update.
pub const MAX_REJUVENATION_STEPS: u32 = 10_000;
/// Largest burn-in of the baseline chain.
pub const MAX_BURN_IN: u32 = 1_000_000;
/// Largest thinning of the baseline chain.
pub const MAX_THINNING: u32 = 10_000;
/// Isotropic floor added to the particle covariance of the rejuvenation proposal (units of
/// `w²`): keeps the kernel able to move in every direction after a collapse.
pub const PROPOSAL_FLOOR: f32 = 1.0e-4;

/// Which sampler keeps the posterior (`repr(u32)`: a 4-byte tag, so the configuration has no
/// padding byte).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum Sampler {
    /// Weighted particles with resample-move (default; bounded, incremental).
    Particles,
    /// The thesis' Metropolis chain re-run over all evidence after each answer (baseline).
    Metropolis,
}

/// Configuration of a [`Posterior`]: sizes (which fix the footprint) and hyper-parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PosteriorConfig {
    /// Feature dimension `d` (length of `w`), `1..=MAX_DIM`.
    pub dim: usize,
    /// Number of samples `M`, `2..=MAX_SAMPLES`.
    pub samples: usize,
    /// Maximum number of stored answers (a `K`-segment answer uses `K`), `1..=MAX_EVIDENCE`.
    pub evidence_capacity: usize,
    /// Rationality `β` of eq. 5.7 (thesis: 1), `0 < β ≤ MAX_BETA`.
    pub beta: f32,
    /// Weak-preference margin `δ ≥ 0`; 0 = strict answers only (thesis default). With
    /// `δ > 0` every answer uses the weak model and "about equal" is allowed.
    pub delta: f32,
    /// Sampler.
    pub sampler: Sampler,
    /// Proposal standard deviation of the baseline chain (units of `w`; Bıyık et al.: 0.1),
    /// `0 < step ≤ 2`. Also the particle proposal if the covariance cannot be factored.
    pub step: f32,
    /// Metropolis steps per particle after each resampling (particles), `≤ 10 000`.
    pub rejuvenation_steps: u32,
    /// Multiplier of the particle-covariance proposal (default `2.38/√d`), `0 < s ≤ 10`.
    pub rejuvenation_scale: f32,
    /// Burn-in steps of the baseline chain, `≤ 10⁶`.
    pub burn_in: u32,
    /// Thinning of the baseline chain, `1..=10 000`.
    pub thinning: u32,
    /// The prior over `w`: unit ball (thesis, default) or unit sphere (APReL).
    pub prior: Prior,
}

impl PosteriorConfig {
    /// The default particle posterior: `β = 1`, strict answers, 10 rejuvenation steps with
    /// scale `2.38/√d`; chain settings as Bıyık et al. (step 0.1, burn-in 1000, thinning 50)
    /// for a later switch to the baseline.
    pub fn particles(dim: usize, samples: usize, evidence_capacity: usize) -> Self {
        PosteriorConfig {
            dim,
            samples,
            evidence_capacity,
            beta: 1.0,
            delta: 0.0,
            sampler: Sampler::Particles,
            step: 0.1,
            rejuvenation_steps: 10,
            rejuvenation_scale: 2.38 / sqrtf(dim.max(1) as f32),
            burn_in: 1000,
            thinning: 50,
            prior: Prior::UnitBall,
        }
    }

    /// The thesis' baseline: Metropolis re-run over all evidence, step 0.1, burn-in 1000,
    /// thinning 50 (Bıyık et al. 2019 defaults).
    pub fn metropolis(dim: usize, samples: usize, evidence_capacity: usize) -> Self {
        PosteriorConfig {
            sampler: Sampler::Metropolis,
            ..PosteriorConfig::particles(dim, samples, evidence_capacity)
        }
    }

    /// Checks every range documented on the fields.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for any value out of range (NaN included);
    /// [`Error::CapacityExceeded`] if the footprint overflows `usize`.
    pub fn validate(&self) -> Result<()> {
        let ok = (1..=MAX_DIM).contains(&self.dim)
            && (2..=MAX_SAMPLES).contains(&self.samples)
            && (1..=MAX_EVIDENCE).contains(&self.evidence_capacity)
            && self.delta >= 0.0
            && self.delta <= MAX_DELTA
            && self.step > 0.0
            && self.step <= 2.0
            && self.rejuvenation_steps <= MAX_REJUVENATION_STEPS
            && self.rejuvenation_scale > 0.0
            && self.rejuvenation_scale <= 10.0
            && self.burn_in <= MAX_BURN_IN
            && (1..=MAX_THINNING).contains(&self.thinning);
        if !ok {
            return Err(Error::InvalidArgument);
        }
        check_beta(self.beta)?;
        if Self::floats_for(self.dim, self.samples, self.evidence_capacity).is_none() {
            return Err(Error::CapacityExceeded);
        }
        Ok(())
    }

    /// Floats of arena for sizes `(dim, samples, evidence_capacity)`:
    /// `M·(d + 3) + C·(d + 1) + 2·d²` (samples, log-likelihoods, log-weights, weights;
    /// evidence; covariance and its factor). `None` on overflow.
    pub const fn floats_for(dim: usize, samples: usize, evidence_capacity: usize) -> Option<usize> {
        let per_sample = match dim.checked_add(3) {
            Some(v) => v,
            None => return None,
        };
        let a = match samples.checked_mul(per_sample) {
            Some(v) => v,
            None => return None,
        };
        let b = match evidence_floats(dim, evidence_capacity) {
            Some(v) => v,
            None => return None,
        };
        let c = match dim.checked_mul(dim) {
            Some(v) => match v.checked_mul(2) {
                Some(v) => v,
                None => return None,
            },
            None => return None,
        };
        match a.checked_add(b) {
            Some(ab) => ab.checked_add(c),
            None => None,
        }
    }

    /// Floats of arena this configuration needs ([`PosteriorConfig::floats_for`]); 0 if it
    /// overflows (such a configuration fails [`PosteriorConfig::validate`]).
    pub const fn floats_needed(&self) -> usize {
        match Self::floats_for(self.dim, self.samples, self.evidence_capacity) {
            Some(v) => v,
            None => 0,
        }
    }

    /// Bytes of arena this configuration needs (`4·floats_needed`).
    pub const fn bytes_needed(&self) -> usize {
        self.floats_needed().saturating_mul(4)
    }

    fn weak(&self) -> bool {
        self.delta > 0.0
    }

    /// Metropolis moves of one rejuvenation, `R·M` (at most `10⁴ · 65 536`, fits `u32`).
    pub const fn moves_per_resampling(&self) -> u32 {
        (self.rejuvenation_steps as usize).saturating_mul(self.samples) as u32
    }

    fn chain(&self) -> ChainConfig {
        ChainConfig {
            step: self.step,
            burn_in: self.burn_in,
            thinning: self.thinning,
        }
    }
}

/// The rejuvenation moves a resampling scheduled and that have not run yet
/// ([`Posterior::observe_many_with`], [`Posterior::rejuvenate`]). Made by
/// [`PendingWork::new`]; no padding byte (checked at compile time), so posteriors in caller
/// memory have reproducible bytes (issue 14, item 4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct PendingWork {
    /// Moves still to run (`≤ R·M`; 0 = nothing pending). The next one moves particle
    /// `(R·M − remaining) / R`.
    pub remaining: u32,
    /// Moves accepted so far in this rejuvenation (`≤ R·M − remaining`).
    pub accepted: u32,
    /// Whether the proposal is the particle-covariance factor kept in the arena (else the
    /// isotropic `step`).
    pub correlated: bool,
    /// Always zero: the three bytes that would otherwise be padding.
    pad: [u8; 3],
}

impl PendingWork {
    /// `remaining` moves still to run, `accepted` accepted so far, with the correlated
    /// proposal if `correlated`.
    pub const fn new(remaining: u32, accepted: u32, correlated: bool) -> PendingWork {
        PendingWork {
            remaining,
            accepted,
            correlated,
            pad: [0; 3],
        }
    }
}

/// The small scalar state of a [`Posterior`] (configuration, counters, random streams):
/// everything except the arena. `Clone`, so the C layer keeps it in its handle slot and
/// re-attaches the arena on every call ([`Posterior::attach`]).
#[derive(Clone, Debug, PartialEq)]
pub struct PosteriorState {
    cfg: PosteriorConfig,
    evidence_len: usize,
    answers: u32,
    resamples: u32,
    acceptance: f32,
    work: PendingWork,
    mcmc: Rng,
    resample: Rng,
    query: Rng,
}

// No padding byte in the state a posterior keeps in caller memory (issue 14, item 4): each
// size is the sum of its fields' sizes (on every target: the `usize` fields come first).
const _: () = assert!(
    size_of::<PosteriorConfig>()
        == 3 * size_of::<usize>()
            + 7 * size_of::<f32>()
            + size_of::<Sampler>()
            + size_of::<Prior>()
);
const _: () = assert!(size_of::<PendingWork>() == 2 * size_of::<u32>() + size_of::<bool>() + 3);
const _: () = assert!(
    size_of::<PosteriorState>()
        == size_of::<PosteriorConfig>()
            + size_of::<usize>()
            + 2 * size_of::<u32>()
            + size_of::<f32>()
            + size_of::<PendingWork>()
            + 3 * size_of::<Rng>()
);

impl PosteriorState {
    /// The configuration.
    pub fn config(&self) -> &PosteriorConfig {
        &self.cfg
    }

    /// Number of stored evidence items.
    pub fn evidence_len(&self) -> usize {
        self.evidence_len
    }

    /// Number of successful updates (a `K`-answer update counts once).
    pub fn updates(&self) -> u32 {
        self.answers
    }

    /// Number of resampling events so far (particles).
    pub fn resamples(&self) -> u32 {
        self.resamples
    }

    /// Acceptance rate of the last Metropolis run (rejuvenation or chain), 0 before any.
    pub fn acceptance(&self) -> f32 {
        self.acceptance
    }

    /// The rejuvenation still pending (for save and restore).
    pub fn pending_work(&self) -> PendingWork {
        self.work
    }

    /// The states of the MCMC, resampling and query streams (for save and restore).
    pub fn stream_states(&self) -> [[u8; 16]; 3] {
        [self.mcmc.state(), self.resample.state(), self.query.state()]
    }

    /// A state from saved parts (the inverse of the accessors above and
    /// [`PosteriorState::stream_states`]).
    ///
    /// # Errors
    /// As [`PosteriorConfig::validate`]; [`Error::CapacityExceeded`] if `evidence_len`
    /// exceeds the capacity; [`Error::InvalidArgument`] for an acceptance outside `[0, 1]`
    /// or pending work beyond one rejuvenation (`remaining + accepted > R·M`, or any with
    /// the Metropolis sampler).
    pub fn from_parts(
        cfg: PosteriorConfig,
        evidence_len: usize,
        updates: u32,
        resamples: u32,
        acceptance: f32,
        work: PendingWork,
        streams: [[u8; 16]; 3],
    ) -> Result<PosteriorState> {
        cfg.validate()?;
        if evidence_len > cfg.evidence_capacity {
            return Err(Error::CapacityExceeded);
        }
        if !(0.0..=1.0).contains(&acceptance) {
            return Err(Error::InvalidArgument);
        }
        let total = cfg.moves_per_resampling() as u64;
        let busy = work.remaining as u64 + work.accepted as u64;
        if busy > total || (work.remaining > 0 && cfg.sampler != Sampler::Particles) {
            return Err(Error::InvalidArgument);
        }
        let [m, r, q] = streams;
        Ok(PosteriorState {
            cfg,
            evidence_len,
            answers: updates,
            resamples,
            acceptance,
            work,
            mcmc: Rng::from_state(m),
            resample: Rng::from_state(r),
            query: Rng::from_state(q),
        })
    }
}

struct Parts<'b> {
    samples: &'b mut [f32],
    loglik: &'b mut [f32],
    logw: &'b mut [f32],
    weights: &'b mut [f32],
    psi: &'b mut [f32],
    codes: &'b mut [f32],
    cov: &'b mut [f32],
    chol: &'b mut [f32],
}

fn split<'b>(cfg: &PosteriorConfig, arena: &'b mut [f32]) -> Result<Parts<'b>> {
    let (d, m, c) = (cfg.dim, cfg.samples, cfg.evidence_capacity);
    let mut rest = arena;
    Ok(Parts {
        samples: take_front(&mut rest, m * d)?,
        loglik: take_front(&mut rest, m)?,
        logw: take_front(&mut rest, m)?,
        weights: take_front(&mut rest, m)?,
        psi: take_front(&mut rest, c * d)?,
        codes: take_front(&mut rest, c)?,
        cov: take_front(&mut rest, d * d)?,
        chol: take_front(&mut rest, d * d)?,
    })
}

/// Normalises log-weights (max becomes 0) and writes normalised weights; returns the ESS.
pub(crate) fn normalise(logw: &mut [f32], weights: &mut [f32]) -> f32 {
    let mut mx = f32::NEG_INFINITY;
    for &l in logw.iter() {
        if l > mx {
            mx = l;
        }
    }
    let mut s = 0.0f32;
    for (l, p) in logw.iter_mut().zip(weights.iter_mut()) {
        *l -= mx;
        *p = exp(*l);
        s += *p;
    }
    let inv = 1.0 / s;
    let mut s2 = 0.0f32;
    for p in weights.iter_mut() {
        *p *= inv;
        s2 += *p * *p;
    }
    1.0 / s2
}

/// Copies row `from` of a row-major `· × dim` array over row `to` (no-op if out of range).
fn copy_row(xs: &mut [f32], from: usize, to: usize, dim: usize) {
    let mut tmp = [0.0f32; MAX_DIM];
    let tmp = &mut tmp[..dim.min(MAX_DIM)];
    if let Some(src) = xs.get(from * dim..(from + 1) * dim) {
        for (t, &s) in tmp.iter_mut().zip(src) {
            *t = s;
        }
    } else {
        return;
    }
    if let Some(dst) = xs.get_mut(to * dim..(to + 1) * dim) {
        for (d, &t) in dst.iter_mut().zip(tmp.iter()) {
            *d = t;
        }
    }
}

/// Systematic resampling in place: particle `i` gets `N_i − N_{i−1}` copies with
/// `N_i = ⌈M·C_i − u₀⌉` (`C_i` the cumulative weight, `u₀ ~ U[0,1)`). Particles with at least
/// one copy keep their slot; empty slots are filled from particles with several copies. The
/// weight buffer is used for the counts and left at `1/M`. Cost `O(M·d)`, no scratch.
pub(crate) fn systematic_resample(
    samples: &mut [f32],
    loglik: &mut [f32],
    weights: &mut [f32],
    dim: usize,
    rng: &mut Rng,
) {
    let m = weights.len();
    let mf = m as f32;
    let u0 = rng.uniform();
    let mut cum = 0.0f32;
    let mut prev = 0.0f32;
    for (i, p) in weights.iter_mut().enumerate() {
        cum += *p;
        let n = if i + 1 == m {
            mf
        } else {
            // max/min rather than clamp: clamp asserts its bounds (a panic path).
            ceilf(mf * cum - u0).max(prev).min(mf)
        };
        *p = n - prev;
        prev = n;
    }
    let mut donor = 0usize;
    for i in 0..m {
        if weights[i] != 0.0 {
            continue;
        }
        while donor < m && weights[donor] < 2.0 {
            donor += 1;
        }
        if donor >= m {
            break;
        }
        copy_row(samples, donor, i, dim);
        let l = loglik.get(donor).copied().unwrap_or(0.0);
        if let Some(x) = loglik.get_mut(i) {
            *x = l;
        }
        weights[donor] -= 1.0;
        weights[i] = 1.0;
    }
    let inv = 1.0 / mf;
    weights.iter_mut().for_each(|p| *p = inv);
}

/// A posterior over reward weights in caller memory (see the module documentation).
#[derive(Debug)]
pub struct Posterior<'a> {
    st: PosteriorState,
    arena: &'a mut [f32],
}

impl<'a> Posterior<'a> {
    /// A new posterior over `arena` (at least [`PosteriorConfig::floats_needed`] floats):
    /// `M` samples drawn from the prior ([`PosteriorConfig::prior`]: uniformly in the unit
    /// ball, section 5.3, or on the unit sphere) with equal weights,
    /// empty evidence. `seed` determines every random stream.
    ///
    /// # Errors
    /// As [`PosteriorConfig::validate`]; [`Error::BufferTooSmall`] if the arena is too short.
    /// The arena is not touched on error.
    pub fn new(cfg: PosteriorConfig, arena: &'a mut [f32], seed: u64) -> Result<Self> {
        cfg.validate()?;
        if arena.len() < cfg.floats_needed() {
            return Err(Error::BufferTooSmall);
        }
        let st = PosteriorState {
            cfg,
            evidence_len: 0,
            answers: 0,
            resamples: 0,
            acceptance: 0.0,
            work: PendingWork::default(),
            mcmc: Rng::stream(seed, StreamId::MCMC),
            resample: Rng::stream(seed, StreamId::RESAMPLE),
            query: Rng::stream(seed, StreamId::QUERY),
        };
        let mut prior = Rng::stream(seed, StreamId::PRIOR);
        let p = split(&cfg, arena)?;
        for w in p.samples.chunks_exact_mut(cfg.dim.max(1)) {
            cfg.prior.draw(&mut prior, w)?;
        }
        p.loglik.iter_mut().for_each(|v| *v = 0.0);
        p.logw.iter_mut().for_each(|v| *v = 0.0);
        let inv = 1.0 / cfg.samples as f32;
        p.weights.iter_mut().for_each(|v| *v = inv);
        p.psi.iter_mut().for_each(|v| *v = 0.0);
        p.codes.iter_mut().for_each(|v| *v = 0.0);
        p.cov.iter_mut().for_each(|v| *v = 0.0);
        p.chol.iter_mut().for_each(|v| *v = 0.0);
        Ok(Posterior { st, arena })
    }

    /// Re-attaches an arena to a saved state (no re-initialisation): the arena must be the
    /// one the state was created with (or a bit-copy of it).
    ///
    /// # Errors
    /// As [`PosteriorConfig::validate`]; [`Error::BufferTooSmall`] if the arena is too short;
    /// [`Error::CapacityExceeded`] if the state's evidence count exceeds the capacity.
    pub fn attach(state: PosteriorState, arena: &'a mut [f32]) -> Result<Self> {
        state.cfg.validate()?;
        if arena.len() < state.cfg.floats_needed() {
            return Err(Error::BufferTooSmall);
        }
        if state.evidence_len > state.cfg.evidence_capacity {
            return Err(Error::CapacityExceeded);
        }
        Ok(Posterior { st: state, arena })
    }

    /// The scalar state (to save, or to keep in a C handle slot).
    pub fn state(&self) -> &PosteriorState {
        &self.st
    }

    /// Gives back the scalar state, releasing the arena borrow.
    pub fn into_state(self) -> PosteriorState {
        self.st
    }

    /// The configuration.
    pub fn config(&self) -> &PosteriorConfig {
        &self.st.cfg
    }

    /// The whole arena this posterior uses ([`PosteriorConfig::floats_needed`] floats), for
    /// save and restore.
    pub(crate) fn arena(&self) -> &[f32] {
        let n = self.st.cfg.floats_needed();
        self.arena.get(..n).unwrap_or(&[])
    }

    /// Overwrites arena float `i` with `value(i)` for every `i` and the state with `state`
    /// (restore; the caller has validated both against this posterior's configuration).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] unless `state` has this configuration; nothing changes
    /// then.
    pub(crate) fn overwrite(
        &mut self,
        state: PosteriorState,
        mut value: impl FnMut(usize) -> f32,
    ) -> Result<()> {
        let n = self.st.cfg.floats_needed();
        if state.cfg != self.st.cfg {
            return Err(Error::DimensionMismatch);
        }
        let dst = self.arena.get_mut(..n).ok_or(Error::BufferTooSmall)?;
        for (i, d) in dst.iter_mut().enumerate() {
            *d = value(i);
        }
        self.st = state;
        Ok(())
    }

    fn region(&self, start: usize, len: usize) -> &[f32] {
        self.arena.get(start..start + len).unwrap_or(&[])
    }

    /// The samples `w_m`, row-major `M × d`.
    pub fn samples(&self) -> &[f32] {
        let c = &self.st.cfg;
        self.region(0, c.samples * c.dim)
    }

    /// The log-likelihood `ln P(D | w_m)` of all stored evidence at each sample.
    pub fn log_likelihoods(&self) -> &[f32] {
        let c = &self.st.cfg;
        self.region(c.samples * c.dim, c.samples)
    }

    /// The normalised weights `π_m` (sum 1; all `1/M` after resampling or a chain run).
    pub fn weights(&self) -> &[f32] {
        let c = &self.st.cfg;
        self.region(c.samples * (c.dim + 2), c.samples)
    }

    /// The samples, weights, dimension and `β` as one validated [`SampleSet`] (the argument
    /// of the acquisition functions of [`crate::query`]).
    ///
    /// # Errors
    /// As [`SampleSet::new`] (only for a posterior whose arena was corrupted).
    pub fn sample_set(&self) -> Result<SampleSet<'_>> {
        let c = &self.st.cfg;
        SampleSet::new(self.samples(), self.weights(), c.dim, c.beta)
    }

    /// The stored evidence (read-only).
    pub fn evidence(&self) -> EvidenceView<'_> {
        let c = &self.st.cfg;
        let base = c.samples * (c.dim + 3);
        let n = self.st.evidence_len;
        let psis = self.region(base, n * c.dim);
        let codes = self.region(base + c.evidence_capacity * c.dim, n);
        // Lengths are consistent by construction; fall back to an empty view otherwise.
        EvidenceView::new(c.dim, psis, codes).unwrap_or(EvidenceView::empty(c.dim))
    }

    /// Updates the posterior with one answer to the query `ψ = Φ(τ_A) − Φ(τ_B)` (eq. 5.4,
    /// 5.7). Same as [`Posterior::update_many`] with `K = 1`.
    ///
    /// # Errors
    /// As [`Posterior::update_many`].
    pub fn update(&mut self, psi: &[f32], answer: Answer) -> Result<()> {
        self.update_many(psi, core::slice::from_ref(&answer))
    }

    /// Multiple-evidence update with the `K = answers.len()` answers of a segmented query
    /// (eq. 5.12: the likelihood is the product of the `K` segment likelihoods); `psis` holds
    /// `ψ_1..ψ_K` row-major (`K·d` floats). Equivalent in distribution to `K` single updates.
    ///
    /// # Errors
    /// Checked before anything changes (the posterior is then bit-identical):
    /// [`Error::InvalidArgument`] (`K = 0`, a zero ψ or one with norm above
    /// [`super::MAX_PSI_NORM`], "about equal" with `δ = 0`), [`Error::DimensionMismatch`]
    /// (`psis.len() ≠ K·d`), [`Error::NonFinite`] (NaN/±∞ in ψ), [`Error::CapacityExceeded`]
    /// (the `K` items do not fit in the evidence store).
    pub fn update_many(&mut self, psis: &[f32], answers: &[Answer]) -> Result<()> {
        self.update_many_with(psis, answers, None)
    }

    /// [`Posterior::update_many`] for a posterior with folded evidence `prior`
    /// ([`Posterior::fold_oldest`]): the rejuvenation moves target
    /// `exp(q(w)) Π P(I_i | w)` over the stored items. `None` is [`Posterior::update_many`].
    ///
    /// # Errors
    /// As [`Posterior::update_many`]; [`Error::InvalidArgument`] for a prior with the
    /// Metropolis sampler or of another dimension.
    pub fn update_many_with(
        &mut self,
        psis: &[f32],
        answers: &[Answer],
        prior: Option<&QuadraticPrior<'_>>,
    ) -> Result<()> {
        self.observe_many_with(psis, answers, prior)?;
        // Cannot fail: the prior was checked by `observe_many_with`.
        self.rejuvenate(u32::MAX, prior)?;
        Ok(())
    }

    /// The cheap half of [`Posterior::update_many_with`] (bounded, independent of the number
    /// of stored answers): stores the `K` answers and reweights the particles by them; when
    /// the effective sample size falls below `M/2` it also computes the rejuvenation proposal
    /// from the weighted cloud, resamples, and *schedules* the `R·M` Metropolis moves
    /// ([`Posterior::pending_rejuvenation`]) instead of running them. Run them with
    /// [`Posterior::rejuvenate`], in slices, when there is time.
    ///
    /// Between slices the posterior is valid and usable (mean, queries, save/restore): the
    /// weighted particles target the posterior of every stored answer, and a Metropolis move
    /// invariant for that target leaves it so (resample-move, Del Moral et al. 2006), whether
    /// a particle has had its moves yet or not. When a new answer arrives while moves are
    /// pending, it is reweighted in as usual and the pending moves then target the new
    /// posterior; if it triggers a new resampling, the moves still pending are dropped (the
    /// resampled cloud gets a fresh schedule of `R·M` moves). Run to completion without
    /// answers in between, `observe` + `rejuvenate` gives the bits of the one-shot update
    /// (same streams, same order). The Metropolis sampler re-runs its chain here (not
    /// budgeted).
    ///
    /// Cost: `K·M·(d+1)` multiply-adds and `K·M` log-sigmoids, plus, when resampling,
    /// `M·d²` (covariance), a `d × d` Cholesky and `O(M·d)` (resampling).
    ///
    /// # Errors
    /// As [`Posterior::update_many_with`]; nothing changes then.
    pub fn observe_many_with(
        &mut self,
        psis: &[f32],
        answers: &[Answer],
        prior: Option<&QuadraticPrior<'_>>,
    ) -> Result<()> {
        let cfg = self.st.cfg;
        if prior.is_some_and(|q| q.dim() != cfg.dim || cfg.sampler != Sampler::Particles) {
            return Err(Error::InvalidArgument);
        }
        let len = {
            let p = split(&cfg, self.arena)?;
            let mut store = EvidenceStore::attach(cfg.dim, self.st.evidence_len, p.psi, p.codes)?;
            store.push(psis, answers, cfg.weak())?;
            store.len()
        };
        self.absorb(len)
    }

    /// Updates the posterior with a K-way answer (best-of-K or a ranking, Plackett–Luce;
    /// [`super::choice`]): `features` holds the `K` options' `Φ_1..Φ_K` row-major (`K·d`
    /// floats, `2 ≤ K ≤ MAX_CHOICE`), `order` the ranked prefix, best first (one index for
    /// best-of-K, `K − 1` or `K` for a full ranking). A `K = 2` answer is exactly
    /// [`Posterior::update`] with `ψ = Φ_1 − Φ_2` (same bits). `prior` as in
    /// [`Posterior::update_many_with`].
    ///
    /// # Errors
    /// Checked before anything changes: as [`Choice::new`]; [`Error::InvalidArgument`] for
    /// `K > 2` on a posterior with the weak model (`δ > 0`, no "about equal" among `K`) or
    /// a bad `prior`; [`Error::CapacityExceeded`] if the `Σ_i (K − 1 − i)` rows do not fit
    /// in the evidence store.
    pub fn update_choice(
        &mut self,
        features: &[f32],
        order: &[usize],
        prior: Option<&QuadraticPrior<'_>>,
    ) -> Result<()> {
        let cfg = self.st.cfg;
        let choice = Choice::new(features, cfg.dim, order)?;
        let mut psi = [0.0f32; MAX_DIM];
        let psi = psi.get_mut(..cfg.dim).ok_or(Error::DimensionMismatch)?;
        if let Some(first) = choice.as_pair(psi) {
            let a = if first {
                Answer::PreferA
            } else {
                Answer::PreferB
            };
            return self.update_many_with(psi, &[a], prior);
        }
        if cfg.weak()
            || prior.is_some_and(|q| q.dim() != cfg.dim || cfg.sampler != Sampler::Particles)
        {
            return Err(Error::InvalidArgument);
        }
        let len = {
            let p = split(&cfg, self.arena)?;
            let mut store = EvidenceStore::attach(cfg.dim, self.st.evidence_len, p.psi, p.codes)?;
            store.push_choice(&choice)?;
            store.len()
        };
        self.absorb(len)?;
        // Cannot fail: the prior was checked above.
        self.rejuvenate(u32::MAX, prior)?;
        Ok(())
    }

    /// Updates the posterior with a demonstration (APReL's `Demonstration`): the user drove
    /// the trajectory with features `demo` (`d` floats) and preferred it to each of the
    /// `alternatives` (row-major, `n·d` floats, `1 ≤ n ≤ MAX_CHOICE − 1`) with its own
    /// rationality `beta_d`: `P(demo | w) = e^{β_D w·Φ_demo} / Σ_{j ∈ {demo} ∪ alts} e^{β_D w·Φ_j}`.
    /// Stored as the best-of-`(n + 1)` answer of [`Posterior::update_choice`] on the
    /// features scaled by `β_D/β` (so that the posterior's `β` gives `β_D`).
    ///
    /// # Errors
    /// Checked before anything changes: [`Error::DimensionMismatch`] (`demo.len() ≠ d`,
    /// `alternatives.len()` not a positive multiple of `d`), [`Error::CapacityExceeded`]
    /// (more than `MAX_CHOICE − 1` alternatives, or the rows do not fit),
    /// [`Error::InvalidArgument`] (`β_D` not in `(0, MAX_BETA]`, an alternative equal to the
    /// demonstration, a scaled difference above [`super::MAX_PSI_NORM`], the weak model with
    /// more than one alternative), [`Error::NonFinite`].
    pub fn update_demonstration(
        &mut self,
        demo: &[f32],
        alternatives: &[f32],
        beta_d: f32,
        prior: Option<&QuadraticPrior<'_>>,
    ) -> Result<()> {
        let cfg = self.st.cfg;
        let d = cfg.dim;
        check_beta(beta_d)?;
        if demo.len() != d || alternatives.is_empty() || alternatives.len() % d.max(1) != 0 {
            return Err(Error::DimensionMismatch);
        }
        let k = 1 + alternatives.len() / d.max(1);
        if k > super::MAX_CHOICE {
            return Err(Error::CapacityExceeded);
        }
        let mut f = [0.0f32; super::MAX_CHOICE * MAX_DIM];
        let f = f.get_mut(..k * d).ok_or(Error::CapacityExceeded)?;
        for (o, &v) in f.iter_mut().zip(demo.iter().chain(alternatives)) {
            *o = v;
        }
        super::choice::scale_demonstration(f, d, beta_d, cfg.beta)?;
        // A finite input may overflow when scaled: checked by `Choice::new`.
        self.update_choice(f, &[0], prior)
    }

    /// Takes in the items stored from `self.st.evidence_len` to `len` (validated and stored
    /// by the caller; one answer): reweights (eq. 5.4) by their likelihood and, when the
    /// effective sample size is low, resamples and schedules the rejuvenation moves
    /// ([`Posterior::rejuvenate`] runs them); or re-runs the chain.
    fn absorb(&mut self, len: usize) -> Result<()> {
        let cfg = self.st.cfg;
        let d = cfg.dim;
        let p = split(&cfg, self.arena)?;
        let old = self.st.evidence_len;
        let store = EvidenceStore::attach(d, len, p.psi, p.codes)?;
        let evidence = store.view();
        let new = EvidenceView::new(
            d,
            evidence.psis().get(old * d..).unwrap_or(&[]),
            evidence.codes().get(old..).unwrap_or(&[]),
        )?;
        // Nothing below can fail: all inputs are validated and stored.
        self.st.evidence_len = store.len();
        self.st.answers = self.st.answers.wrapping_add(1);
        match cfg.sampler {
            Sampler::Particles => {
                for ((w, ll), lw) in p
                    .samples
                    .chunks_exact(d.max(1))
                    .zip(p.loglik.iter_mut())
                    .zip(p.logw.iter_mut())
                {
                    let inc = new.log_likelihood(w, cfg.beta, cfg.delta);
                    *ll += inc;
                    *lw += inc;
                }
                let ess = normalise(p.logw, p.weights);
                if ess < 0.5 * cfg.samples as f32 {
                    self.st.resamples = self.st.resamples.wrapping_add(1);
                    // Proposal from the weighted cloud before resampling.
                    let chol_ok = metrics::covariance(p.samples, p.weights, d, p.cov).is_ok() && {
                        for (i, row) in p.cov.chunks_exact_mut(d.max(1)).enumerate() {
                            if let Some(v) = row.get_mut(i) {
                                *v += PROPOSAL_FLOOR;
                            }
                        }
                        cholesky_jittered(p.cov, d, 1.0e-6, 4, p.chol).is_ok()
                    };
                    systematic_resample(p.samples, p.loglik, p.weights, d, &mut self.st.resample);
                    p.logw.iter_mut().for_each(|v| *v = 0.0);
                    self.st.work = PendingWork::new(cfg.moves_per_resampling(), 0, chol_ok);
                    if self.st.work.remaining == 0 {
                        self.st.acceptance = 0.0;
                    }
                }
            }
            Sampler::Metropolis => {
                let mut start = [0.0f32; MAX_DIM];
                let start = &mut start[..d.min(MAX_DIM)];
                if metrics::weighted_mean(p.samples, p.weights, d, start).is_err() {
                    start.iter_mut().for_each(|v| *v = 0.0);
                }
                if let Ok(acc) = run_chain(
                    &cfg.chain(),
                    start,
                    &evidence,
                    cfg.prior,
                    cfg.beta,
                    cfg.delta,
                    &mut self.st.mcmc,
                    p.samples,
                    p.loglik,
                ) {
                    self.st.acceptance = acc;
                }
                p.logw.iter_mut().for_each(|v| *v = 0.0);
                let inv = 1.0 / cfg.samples as f32;
                p.weights.iter_mut().for_each(|v| *v = inv);
            }
        }
        Ok(())
    }

    /// Metropolis moves still scheduled by the last resampling ([`Posterior::observe_many_with`]);
    /// 0 when the rejuvenation is complete.
    pub fn pending_rejuvenation(&self) -> u32 {
        self.st.work.remaining
    }

    /// Runs at most `budget` of the pending rejuvenation moves (one Metropolis proposal each,
    /// over all stored evidence and the folded `prior` if any, in the order of the one-shot
    /// update: particle by particle, `R` moves each) and returns how many are still pending.
    /// Weights are not changed (the moves keep the target invariant). When the last move runs
    /// the acceptance rate of the whole rejuvenation is recorded.
    ///
    /// Cost per move: `d` normals, one uniform, `d²` multiply-adds, and, when the proposal is
    /// inside the unit ball, `n·(d+1)` multiply-adds and `n` log-sigmoids (`n` stored answers),
    /// plus `d²` for the folded prior (docs/data-sheet.md has instruction counts).
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for a prior of another dimension or with the Metropolis
    /// sampler; nothing changes then.
    pub fn rejuvenate(&mut self, budget: u32, prior: Option<&QuadraticPrior<'_>>) -> Result<u32> {
        let cfg = self.st.cfg;
        if prior.is_some_and(|q| q.dim() != cfg.dim || cfg.sampler != Sampler::Particles) {
            return Err(Error::InvalidArgument);
        }
        let total = cfg.moves_per_resampling();
        let mut work = self.st.work;
        if work.remaining == 0 || total == 0 || work.remaining > total {
            return Ok(0);
        }
        let d = cfg.dim;
        let p = split(&cfg, self.arena)?;
        let evidence = EvidenceView::new(
            d,
            p.psi.get(..self.st.evidence_len * d).unwrap_or(&[]),
            p.codes.get(..self.st.evidence_len).unwrap_or(&[]),
        )?;
        let prop = match (work.correlated, cfg.prior) {
            (false, _) => Proposal::Isotropic(cfg.step),
            (true, Prior::UnitBall) => Proposal::Correlated {
                factor: p.chol,
                scale: cfg.rejuvenation_scale,
            },
            (true, Prior::UnitSphere) => Proposal::Isotropic(Prior::isotropic_step(
                p.chol,
                d,
                cfg.rejuvenation_scale,
                cfg.step,
            )?),
        };
        let r = cfg.rejuvenation_steps;
        // Bounded by `budget` and by the `remaining ≤ R·M` moves.
        let run = budget.min(work.remaining);
        for _ in 0..run {
            let done = total.saturating_sub(work.remaining);
            let Some(i) = done.checked_div(r).map(|i| i as usize) else {
                break;
            };
            let (Some(w), Some(ll)) = (p.samples.get_mut(i * d..(i + 1) * d), p.loglik.get_mut(i))
            else {
                break;
            };
            let moved = metropolis_step_with_prior(
                w,
                ll,
                prop,
                &evidence,
                prior,
                cfg.prior,
                cfg.beta,
                cfg.delta,
                &mut self.st.mcmc,
            )
            .unwrap_or(false);
            work.accepted = work.accepted.saturating_add(moved as u32);
            work.remaining = work.remaining.saturating_sub(1);
        }
        if work.remaining == 0 {
            self.st.acceptance = (work.accepted as f64 / total as f64) as f32;
        }
        self.st.work = work;
        Ok(work.remaining)
    }

    /// Folds the `n` oldest stored answers into the quadratic log-prior `prior` (which the
    /// caller has made to include their Laplace approximation, [`super::fold`]): each
    /// particle's log-likelihood becomes `q(w_m) + Σ_{remaining} ln P(I_i | w_m)` and its
    /// weight is multiplied by the ratio of the new to the old value (importance reweighting
    /// to the new target); the `n` items leave the store.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for `n` above the stored count, the Metropolis sampler, or
    /// a prior of another dimension; nothing changes then.
    pub fn fold_oldest(&mut self, n: usize, prior: &QuadraticPrior<'_>) -> Result<()> {
        let cfg = self.st.cfg;
        let d = cfg.dim;
        let len = self.st.evidence_len;
        if n > len || cfg.sampler != Sampler::Particles || prior.dim() != d {
            return Err(Error::InvalidArgument);
        }
        let p = split(&cfg, self.arena)?;
        {
            let psis = p.psi.get(n * d..len * d).ok_or(Error::InvalidArgument)?;
            let codes = p.codes.get(n..len).ok_or(Error::InvalidArgument)?;
            let rest = EvidenceView::new(d, psis, codes)?;
            for ((w, ll), lw) in p
                .samples
                .chunks_exact(d.max(1))
                .zip(p.loglik.iter_mut())
                .zip(p.logw.iter_mut())
            {
                let new = rest.log_likelihood(w, cfg.beta, cfg.delta) + prior.log_value(w);
                *lw += new - *ll;
                *ll = new;
            }
        }
        let mut store = EvidenceStore::attach(d, len, p.psi, p.codes)?;
        store.drop_oldest(n)?;
        self.st.evidence_len = store.len();
        normalise(p.logw, p.weights);
        Ok(())
    }

    /// Posterior mean `E[w]` (weighted), written to `out` (`d` floats).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] unless `out.len() == d`.
    pub fn mean(&self, out: &mut [f32]) -> Result<()> {
        metrics::weighted_mean(self.samples(), self.weights(), self.st.cfg.dim, out)
    }

    /// Normalised posterior mean `E[w]/‖E[w]‖` (APReL's estimate of the reward direction),
    /// written to `out`; returns `‖E[w]‖` (0 and zeros if the mean is zero).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] unless `out.len() == d`.
    pub fn mean_direction(&self, out: &mut [f32]) -> Result<f32> {
        metrics::mean_direction(self.samples(), self.weights(), self.st.cfg.dim, out)
    }

    /// Posterior covariance (weighted, centred), row-major `d × d` into `out`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] unless `out.len() == d²`.
    pub fn covariance(&self, out: &mut [f32]) -> Result<()> {
        metrics::covariance(self.samples(), self.weights(), self.st.cfg.dim, out)
    }

    /// Effective sample size `1/Σ π_m²` of the current weights, in `[1, M]`.
    pub fn ess(&self) -> f32 {
        metrics::effective_sample_size(self.weights()).unwrap_or(0.0)
    }

    /// Goodness `m = E[w·w_true/(|w||w_true|)]` (eq. 6.1).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`], [`Error::NonFinite`], [`Error::InvalidArgument`]
    /// (`w_true` zero).
    pub fn goodness(&self, w_true: &[f32]) -> Result<f32> {
        metrics::goodness(self.samples(), self.weights(), self.st.cfg.dim, w_true)
    }

    /// Alignment `cos(E[w], w_true)`.
    ///
    /// # Errors
    /// As [`Posterior::goodness`].
    pub fn alignment(&self, w_true: &[f32]) -> Result<f32> {
        metrics::alignment(self.samples(), self.weights(), self.st.cfg.dim, w_true)
    }

    /// Posterior predictive probability `P(answer | ψ, D) = Σ_m π_m P(answer | w_m)` of an
    /// answer to a new query `ψ` (zero ψ allowed).
    ///
    /// # Errors
    /// As [`check_psi`] (zero allowed); [`Error::InvalidArgument`] for "about equal" under the
    /// strict model.
    pub fn predictive(&self, psi: &[f32], answer: Answer) -> Result<f32> {
        let c = &self.st.cfg;
        check_psi(psi, c.dim, true)?;
        if answer == Answer::AboutEqual && !c.weak() {
            return Err(Error::InvalidArgument);
        }
        let mut s = 0.0f32;
        for (w, &p) in self
            .samples()
            .chunks_exact(c.dim.max(1))
            .zip(self.weights())
        {
            s += p * super::likelihood::probability(answer, dot(w, psi), c.beta, c.delta);
        }
        Ok(s.clamp(0.0, 1.0))
    }

    /// The random stream reserved for random query choices (stream `QUERY` of the seed).
    pub fn query_rng(&mut self) -> &mut Rng {
        &mut self.st.query
    }
}

/// A posterior that owns its arena of `F` floats (heapless style, for Rust users who know the
/// sizes at compile time; `F ≥ cfg.floats_needed()`). The same code as [`Posterior`].
///
/// ```
/// use consim_core::reward::{Answer, PosteriorConfig, OwnedPosterior};
/// let cfg = PosteriorConfig::particles(2, 64, 8);
/// let mut post: OwnedPosterior<512> = OwnedPosterior::new(cfg, 1).unwrap();
/// post.with(|p| p.update(&[1.0, 0.0], Answer::PreferA)).unwrap().unwrap();
/// assert_eq!(post.state().evidence_len(), 1);
/// ```
#[derive(Clone, Debug)]
pub struct OwnedPosterior<const F: usize> {
    arena: [f32; F],
    state: PosteriorState,
}

impl<const F: usize> OwnedPosterior<F> {
    /// A new posterior (see [`Posterior::new`]).
    ///
    /// # Errors
    /// As [`Posterior::new`] ([`Error::BufferTooSmall`] if `F < cfg.floats_needed()`).
    pub fn new(cfg: PosteriorConfig, seed: u64) -> Result<Self> {
        let mut arena = [0.0f32; F];
        let state = Posterior::new(cfg, &mut arena, seed)?.into_state();
        Ok(OwnedPosterior { arena, state })
    }

    /// The scalar state.
    pub fn state(&self) -> &PosteriorState {
        &self.state
    }

    /// Runs `f` on the attached [`Posterior`] and keeps its new state (a failed call inside
    /// `f` changes nothing, so the state stays consistent whatever `f` returns).
    ///
    /// # Errors
    /// As [`Posterior::attach`] (cannot happen after a successful [`OwnedPosterior::new`]).
    pub fn with<R>(&mut self, f: impl FnOnce(&mut Posterior<'_>) -> R) -> Result<R> {
        let mut p = Posterior::attach(self.state.clone(), &mut self.arena)?;
        let r = f(&mut p);
        self.state = p.into_state();
        Ok(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn systematic_resampling_counts_are_floor_or_ceil_of_m_pi() {
        // Each particle appears ⌊Mπ⌋ or ⌈Mπ⌉ times (the defining property of systematic
        // resampling), slots with copies keep their particle, and nothing else appears.
        let m = 50;
        let mut r = Rng::from_seed(4);
        for trial in 0..50 {
            let mut w: Vec<f32> = (0..m)
                .map(|i| if i % 7 == trial % 7 { 0.0 } else { r.uniform() })
                .collect();
            let t: f32 = w.iter().sum();
            w.iter_mut().for_each(|p| *p /= t);
            let pi = w.clone();
            let mut samples: Vec<f32> = (0..m).map(|i| i as f32).collect();
            let mut ll: Vec<f32> = (0..m).map(|i| -(i as f32)).collect();
            systematic_resample(&mut samples, &mut ll, &mut w, 1, &mut r);
            let mut count = vec![0usize; m];
            for (&s, &l) in samples.iter().zip(&ll) {
                assert_eq!(l, -s, "log-likelihood travels with its sample");
                count[s as usize] += 1;
            }
            for i in 0..m {
                let e = m as f32 * pi[i];
                assert!(
                    (count[i] as f32) >= e.floor() - 1e-3 && (count[i] as f32) <= e.ceil() + 1e-3,
                    "particle {i}: {} copies for Mπ = {e}",
                    count[i]
                );
                if count[i] > 0 {
                    assert_eq!(samples[i], i as f32, "a surviving particle keeps its slot");
                }
            }
            assert!(w.iter().all(|&p| p == 1.0 / m as f32));
        }
    }

    fn bits(p: &Posterior<'_>) -> std::vec::Vec<u32> {
        p.arena().iter().map(|v| v.to_bits()).collect()
    }

    #[test]
    fn rejuvenation_in_random_slices_gives_the_one_shot_bits() {
        let cfg = PosteriorConfig::particles(3, 64, 64);
        let total = cfg.moves_per_resampling();
        assert_eq!(total, 640);
        let (mut a1, mut a2) = (
            std::vec![0.0f32; cfg.floats_needed()],
            std::vec![0.0f32; cfg.floats_needed()],
        );
        let mut one = Posterior::new(cfg, &mut a1, 9).unwrap();
        let mut sliced = Posterior::new(cfg, &mut a2, 9).unwrap();
        let mut r = Rng::from_seed(5);
        let mut resampled = 0;
        for _ in 0..40 {
            let psi: std::vec::Vec<f32> = (0..3).map(|_| r.uniform_in(-3.0, 3.0)).collect();
            let a = if r.uniform() < 0.5 {
                Answer::PreferA
            } else {
                Answer::PreferB
            };
            one.update(&psi, a).unwrap();
            sliced.observe_many_with(&psi, &[a], None).unwrap();
            let mut left = sliced.pending_rejuvenation();
            assert!(
                left == 0 || left == total,
                "a resampling schedules R·M moves"
            );
            resampled += (left > 0) as u32;
            for _ in 0..total {
                if left == 0 {
                    break;
                }
                let b = r.below(200);
                let now = sliced.rejuvenate(b, None).unwrap();
                assert_eq!(
                    now,
                    left.saturating_sub(b),
                    "a slice runs min(budget, pending)"
                );
                left = now;
            }
            assert_eq!(left, 0);
            assert_eq!(bits(&one), bits(&sliced));
            assert_eq!(one.state(), sliced.state());
        }
        assert!(resampled >= 3, "resampling exercised ({resampled})");
        // Nothing pending: a slice does nothing.
        let before = bits(&sliced);
        assert_eq!(sliced.rejuvenate(100, None).unwrap(), 0);
        assert_eq!(bits(&sliced), before);
    }

    #[test]
    fn footprint_of_reference_configuration() {
        let cfg = PosteriorConfig::particles(5, 512, 256);
        assert_eq!(cfg.floats_needed(), 512 * 8 + 256 * 6 + 50);
        assert!(cfg.bytes_needed() < 64 * 1024);
        assert_eq!(PosteriorConfig::floats_for(usize::MAX, 2, 2), None);
    }
}
