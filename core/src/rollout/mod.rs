//! Particle rollouts through the BNN dynamics model: thesis Algorithm 2 ("Predict agent's
//! trajectory roll-outs", section 4.3.2, after HMD18) with fixed random numbers (PEGASUS).
//!
//! All random numbers are drawn once by [`Rollout::redraw`] and kept for every later
//! [`Rollout::run`] (so a policy optimiser sees a deterministic function of θ):
//! - per particle `k` a dropout mask of the dynamics net (`z_w^{(k)}`) and of the policy net
//!   (`z_θ^{(k)}`);
//! - per step and particle the output noise of the heteroscedastic head (`ε_t^{(k)}`) and the
//!   resampling normals (`z_t^{(k)}`, plus `z_0` for the initial particles).
//!
//! One step `t → t+1`, for every particle: `u = π(x; z_θ)`,
//! `y = x + mean_out + std_out ⊙ (μ̃(x̃, ũ; z_w) + σ̃ ⊙ ε)`; then the particles' mean and
//! covariance are fitted (centred two-pass, divisor `K − 1`) and the particles are resampled
//! as `x = μ + L z` with `L` the Cholesky factor of `Σ` (the thesis prints `Σ z`, which has
//! covariance `Σ³`; [`linalg::cholesky_jittered`] adds a jitter floor, then fails clearly).
//!
//! **Whitened resampling normals (moment matching exact at finite K).** A raw sample of `K`
//! normals has sample mean ≠ 0 and sample covariance ≠ I, so `μ + L z` would only match the
//! fitted moments in expectation. [`Rollout::redraw`] therefore whitens every step's `K × D`
//! block once: `z ← L_z⁻¹ (z − z̄)` with `L_z` the Cholesky factor of the block's sample
//! covariance. Each block then has sample mean exactly 0 and sample covariance exactly I, and
//! the resampled particles have sample mean `μ` and sample covariance `Σ` (to rounding), at
//! every step. This needs `K ≥ D + 1`. (The prob_mbrl anchor standardises each column only,
//! which matches the diagonal but not the correlations.)

pub mod policy;
pub mod tape;

pub use policy::Policy;
pub use tape::{Tape, TapeConfig};

use crate::bnn::mlp::{self, MlpShape};
use crate::bnn::model::{
    bounded_log_std, carve, copy_into, normalise_into, row, row_mut, Bnn, BnnConfig,
};
use crate::error::ensure_finite;
use crate::math::linalg;
use crate::rng::{Rng, StreamId};
use crate::{Error, Result};
use libm::expf;

/// Most particles `K` of a rollout.
pub const MAX_PARTICLES: usize = 1 << 16;
/// Longest horizon `H` of a rollout (steps).
pub const MAX_HORIZON: usize = 1 << 16;

/// Sizes and numerical settings of a [`Rollout`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RolloutConfig {
    /// Number of particles `K` (`D + 1 ..= MAX_PARTICLES`; the anchors use 100).
    pub particles: usize,
    /// Horizon `H` in steps (`1..=MAX_HORIZON`).
    pub horizon: usize,
    /// Shape of the dynamics network: `(D + U) → … → 2D` (a [`BnnConfig::shape`]).
    pub dynamics: MlpShape,
    /// Shape of the policy network: `D → … → U`.
    pub policy: MlpShape,
    /// Dropout rate of the fixed dynamics masks (normally the model's `dropout`).
    pub dynamics_dropout: f32,
    /// Dropout rate of the fixed policy masks (0 for a deterministic policy; anchors 0.1).
    pub policy_dropout: f32,
    /// First jitter added to the diagonal of a covariance that does not factor
    /// (units of the state squared), multiplied by 10 on each retry.
    pub jitter: f32,
    /// Retries with growing jitter before [`Error::NotPositiveDefinite`].
    pub jitter_tries: u32,
}

impl RolloutConfig {
    /// A rollout of `particles × horizon` through `model` with `policy`, policy dropout 0.1,
    /// jitter 1e-6 with 6 retries.
    pub const fn new(
        model: &BnnConfig,
        policy: MlpShape,
        particles: usize,
        horizon: usize,
    ) -> Self {
        RolloutConfig {
            particles,
            horizon,
            dynamics: model.shape(),
            policy,
            dynamics_dropout: model.dropout,
            policy_dropout: 0.1,
            jitter: 1e-6,
            jitter_tries: 6,
        }
    }

    /// State dimension `D` (the policy's inputs).
    pub const fn state_dim(&self) -> usize {
        self.policy.n_in
    }

    /// Action dimension `U` (the policy's outputs).
    pub const fn action_dim(&self) -> usize {
        self.policy.n_out
    }

    /// Floats of the rollout arena (saturating): fixed masks `K·(h_w + h_θ)`, output noise
    /// `H·K·D`, resampling normals `(H+1)·K·D`, outputs (means `(H+1)·D`, covariances
    /// `(H+1)·D²`, particles `(H+1)·K·D`) and per-step scratch.
    pub const fn floats_needed(&self) -> usize {
        let (k, h, d, u) = (
            self.particles,
            self.horizon,
            self.state_dim(),
            self.action_dim(),
        );
        let kd = k.saturating_mul(d);
        let h1 = h.saturating_add(1);
        let parts = [
            k.saturating_mul(self.dynamics.hidden_total() + self.policy.hidden_total()),
            h.saturating_mul(kd),
            h1.saturating_mul(kd),
            h1.saturating_mul(d),
            h1.saturating_mul(d * d),
            h1.saturating_mul(kd),
            k.saturating_mul(d + u + self.dynamics.act_total() + self.policy.act_total() + u + d),
            2 * d * d,
            // The run's working copies of means, covariances and particles (atomic runs).
            h1.saturating_mul(d),
            h1.saturating_mul(d * d),
            h1.saturating_mul(kd),
        ];
        let mut s = 0usize;
        let mut i = 0;
        while i < parts.len() {
            s = s.saturating_add(parts[i]);
            i += 1;
        }
        s
    }

    /// # Errors
    /// [`Error::InvalidArgument`] for `K ≤ D`, `H == 0`, dropout rates outside `[0, 1)`, a
    /// jitter that is not finite and positive; [`Error::CapacityExceeded`] for `K` or `H`
    /// beyond [`MAX_PARTICLES`]/[`MAX_HORIZON`] or a state dimension above
    /// [`crate::bnn::model::MAX_STATE`]; [`Error::DimensionMismatch`] unless the dynamics
    /// shape is `(D + U) → … → 2D`; the shapes' own errors.
    pub fn validate(&self) -> Result<()> {
        self.dynamics.validate()?;
        self.policy.validate()?;
        let (d, u) = (self.state_dim(), self.action_dim());
        if self.particles > MAX_PARTICLES
            || self.horizon > MAX_HORIZON
            || d > crate::bnn::model::MAX_STATE
        {
            return Err(Error::CapacityExceeded);
        }
        if self.dynamics.n_in != d + u || self.dynamics.n_out != 2 * d {
            return Err(Error::DimensionMismatch);
        }
        if self.particles <= d
            || self.horizon == 0
            || !(0.0..1.0).contains(&self.dynamics_dropout)
            || !(0.0..1.0).contains(&self.policy_dropout)
            || !(self.jitter.is_finite() && self.jitter > 0.0)
        {
            return Err(Error::InvalidArgument);
        }
        Ok(())
    }
}

/// The scalar state of a [`Rollout`]: configuration and flags.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RolloutState {
    cfg: RolloutConfig,
    drawn: bool,
    valid: bool,
    jitter_used: f32,
    runs: u32,
}

impl RolloutState {
    /// State for `cfg` (no random numbers drawn yet).
    ///
    /// # Errors
    /// [`RolloutConfig::validate`]'s errors.
    pub fn new(cfg: RolloutConfig) -> Result<RolloutState> {
        cfg.validate()?;
        Ok(RolloutState {
            cfg,
            drawn: false,
            valid: false,
            jitter_used: 0.0,
            runs: 0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &RolloutConfig {
        &self.cfg
    }
}

struct Parts<'b> {
    dyn_masks: &'b mut [f32],
    pol_masks: &'b mut [f32],
    z_out: &'b mut [f32],
    z_x: &'b mut [f32],
    means: &'b mut [f32],
    covs: &'b mut [f32],
    particles: &'b mut [f32],
    inp: &'b mut [f32],
    dyn_acts: &'b mut [f32],
    pol_acts: &'b mut [f32],
    u: &'b mut [f32],
    y: &'b mut [f32],
    chol: &'b mut [f32],
    cov: &'b mut [f32],
    work_means: &'b mut [f32],
    work_covs: &'b mut [f32],
    work_particles: &'b mut [f32],
}

/// A particle rollout (Algorithm 2) over a caller arena: fixed random numbers, and the
/// outputs of the last successful [`Rollout::run`].
#[derive(Debug)]
pub struct Rollout<'a> {
    st: &'a mut RolloutState,
    arena: &'a mut [f32],
}

impl<'a> Rollout<'a> {
    /// A rollout over `arena` with its fixed random numbers drawn from `seed` (stream
    /// `ROLLOUT`, see [`Rollout::redraw`]).
    ///
    /// # Errors
    /// [`Error::BufferTooSmall`] if `arena.len() < floats_needed()`.
    pub fn init(
        state: &'a mut RolloutState,
        arena: &'a mut [f32],
        seed: u64,
    ) -> Result<Rollout<'a>> {
        let mut r = Rollout::attach(state, arena)?;
        r.redraw(seed)?;
        Ok(r)
    }

    /// Re-attaches an arena initialised before (nothing is changed).
    ///
    /// # Errors
    /// [`Error::BufferTooSmall`] if `arena.len() < floats_needed()`.
    pub fn attach(state: &'a mut RolloutState, arena: &'a mut [f32]) -> Result<Rollout<'a>> {
        state.cfg.validate()?;
        if arena.len() < state.cfg.floats_needed() {
            return Err(Error::BufferTooSmall);
        }
        Ok(Rollout { st: state, arena })
    }

    /// The configuration.
    pub fn config(&self) -> &RolloutConfig {
        &self.st.cfg
    }

    fn parts(&mut self) -> Result<Parts<'_>> {
        let c = self.st.cfg;
        let (k, h, d, u) = (c.particles, c.horizon, c.state_dim(), c.action_dim());
        let (dyn_masks, r) = carve(self.arena, k * c.dynamics.hidden_total())?;
        let (pol_masks, r) = carve(r, k * c.policy.hidden_total())?;
        let (z_out, r) = carve(r, h * k * d)?;
        let (z_x, r) = carve(r, (h + 1) * k * d)?;
        let (means, r) = carve(r, (h + 1) * d)?;
        let (covs, r) = carve(r, (h + 1) * d * d)?;
        let (particles, r) = carve(r, (h + 1) * k * d)?;
        let (inp, r) = carve(r, k * (d + u))?;
        let (dyn_acts, r) = carve(r, k * c.dynamics.act_total())?;
        let (pol_acts, r) = carve(r, k * c.policy.act_total())?;
        let (uu, r) = carve(r, k * u)?;
        let (y, r) = carve(r, k * d)?;
        let (chol, r) = carve(r, d * d)?;
        let (cov, r) = carve(r, d * d)?;
        let (work_means, r) = carve(r, (h + 1) * d)?;
        let (work_covs, r) = carve(r, (h + 1) * d * d)?;
        let (work_particles, _) = carve(r, (h + 1) * k * d)?;
        Ok(Parts {
            dyn_masks,
            pol_masks,
            z_out,
            z_x,
            means,
            covs,
            particles,
            inp,
            dyn_acts,
            pol_acts,
            u: uu,
            y,
            chol,
            cov,
            work_means,
            work_covs,
            work_particles,
        })
    }

    /// Zeroes everything after the committed outputs: the per-step scratch and the run's
    /// working copies. Between calls this tail is all zero, so a failed call that used it
    /// leaves the arena bit-identical to before.
    fn clear_work(&mut self) {
        let c = self.st.cfg;
        let start = self.out_offsets().2 + (c.horizon + 1) * c.particles * c.state_dim();
        let end = c.floats_needed();
        if let Some(tail) = self.arena.get_mut(start..end) {
            tail.fill(0.0);
        }
    }

    /// Draws all fixed random numbers (PEGASUS) from `Rng::stream(seed, ROLLOUT)`, in this
    /// order: dynamics masks, policy masks, output noise, resampling normals; then whitens
    /// each step's resampling block (module docs). Invalidates earlier outputs.
    ///
    /// # Errors
    /// [`Error::NotPositiveDefinite`] if a block of normals cannot be whitened even with the
    /// configured jitter ladder (for `K > D` only when `K − 1 ≈ D` and the draw is nearly
    /// degenerate, which the ladder normally absorbs); the rollout is then marked as not drawn.
    pub fn redraw(&mut self, seed: u64) -> Result<()> {
        self.st.valid = false;
        self.st.drawn = false;
        let r = self.draw(seed);
        self.clear_work();
        r?;
        self.st.drawn = true;
        Ok(())
    }

    fn draw(&mut self, seed: u64) -> Result<()> {
        let c = self.st.cfg;
        let (k, d) = (c.particles, c.state_dim());
        let mut rng = Rng::stream(seed, StreamId::ROLLOUT);
        let p = self.parts()?;
        mlp::draw_masks(&mut rng, c.dynamics_dropout, p.dyn_masks)?;
        mlp::draw_masks(&mut rng, c.policy_dropout, p.pol_masks)?;
        rng.fill_normal(p.z_out);
        rng.fill_normal(p.z_x);
        for block in p.z_x.chunks_exact_mut((k * d).max(1)) {
            fit_moments(block, k, d, p.y, p.cov);
            // K = D + 1 normals span D dimensions but can be ill-conditioned in f32: the
            // same jitter ladder as the run's fits (no jitter first, so the usual bits).
            linalg::cholesky_jittered(p.cov, d, c.jitter, c.jitter_tries, p.chol)?;
            for zk in block.chunks_exact_mut(d.max(1)) {
                for (v, m) in zk.iter_mut().zip(p.y.iter()) {
                    *v -= m;
                }
                linalg::solve_lower(p.chol, d, zk)?;
            }
        }
        Ok(())
    }

    /// Runs Algorithm 2 from `x_0 ~ N(x0_mean, x0_cov)` (particles `x0_mean + L₀ z₀`, with the
    /// whitened `z₀`, so they have exactly these moments) for `H` steps of `model` under
    /// `policy`, with the fixed random numbers. Afterwards [`Rollout::means`],
    /// [`Rollout::covariances`] and [`Rollout::particles`] hold steps `0..=H`.
    ///
    /// Only the arena of the rollout is written; the model is read only. Work: `H·K` policy
    /// and dynamics forwards plus `H` `D×D` Cholesky factorisations.
    ///
    /// # Errors
    /// Checked before anything is written (the rollout is then unchanged):
    /// [`Error::Empty`] if no random numbers are drawn; [`Error::DimensionMismatch`] if the
    /// model's or the policy's shape differs from the configuration, or for wrong lengths of
    /// `x0_mean` (`D`) / `x0_cov` (`D²`, row-major); [`Error::NonFinite`] for NaN/∞ in them;
    /// [`Error::NotPositiveDefinite`] if `x0_cov` does not factor even with the jitter floor.
    /// During the run: [`Error::NotPositiveDefinite`] if a fitted covariance does not factor
    /// with the largest jitter, [`Error::NonFinite`] if a particle becomes non-finite; the
    /// outputs are then invalid (getters return [`Error::Empty`]) while the fixed random
    /// numbers are kept.
    pub fn run(
        &mut self,
        model: &Bnn,
        policy: &Policy,
        x0_mean: &[f32],
        x0_cov: &[f32],
    ) -> Result<()> {
        self.run_inner(model, policy, None, x0_mean, x0_cov, None)
    }

    /// [`Rollout::run`], with the policy's inputs scaled by `scale` if given, and every
    /// step's buffers written to `tape` (slot `t mod segment`) if given. The run goes into the
    /// working copies, which are committed only on success: a failed run leaves the outputs of
    /// the last successful one (and the whole arena) as they were.
    fn run_inner(
        &mut self,
        model: &Bnn,
        policy: &Policy,
        scale: Option<&InputScale>,
        x0_mean: &[f32],
        x0_cov: &[f32],
        mut tape: Option<&mut Tape>,
    ) -> Result<()> {
        let r = self.run_into_work(model, policy, scale, x0_mean, x0_cov, tape.as_deref_mut());
        if r.is_ok() {
            let p = self.parts()?;
            copy_into(p.means, p.work_means);
            copy_into(p.covs, p.work_covs);
            copy_into(p.particles, p.work_particles);
        }
        self.clear_work();
        self.st.jitter_used = r?;
        self.st.valid = true;
        self.st.runs = self.st.runs.wrapping_add(1);
        if let Some(tp) = tape {
            tp.mark(self.st.runs);
        }
        Ok(())
    }

    /// [`Rollout::run_inner`] into the working copies; gives the largest jitter used.
    fn run_into_work(
        &mut self,
        model: &Bnn,
        policy: &Policy,
        scale: Option<&InputScale>,
        x0_mean: &[f32],
        x0_cov: &[f32],
        mut tape: Option<&mut Tape>,
    ) -> Result<f32> {
        let c = self.st.cfg;
        let (k, h, d) = (c.particles, c.horizon, c.state_dim());
        if let Some(sc) = scale {
            sc.validate(d)?;
        }
        if let Some(tp) = tape.as_deref() {
            tp.check_for(&c)?;
        }
        if !self.st.drawn {
            return Err(Error::Empty);
        }
        let mcfg = model.config();
        if mcfg.shape() != c.dynamics || *policy.shape() != c.policy {
            return Err(Error::DimensionMismatch);
        }
        if x0_mean.len() != d || x0_cov.len() != d * d {
            return Err(Error::DimensionMismatch);
        }
        ensure_finite(x0_mean)?;
        ensure_finite(x0_cov)?;
        let p = self.parts()?;
        let mut jitter_used =
            linalg::cholesky_jittered(x0_cov, d, c.jitter, c.jitter_tries, p.chol)?;
        let (means, covs, particles) = (p.work_means, p.work_covs, p.work_particles);
        let (kd, dd) = (k * d, d * d);
        let short = Error::BufferTooSmall;
        copy_into(row_mut(means, 0, d), x0_mean);
        let c0 = row_mut(covs, 0, dd);
        copy_into(c0, x0_cov);
        add_diagonal(c0, d, jitter_used);
        resample(
            p.chol,
            x0_mean,
            row(p.z_x, 0, kd),
            d,
            row_mut(particles, 0, kd),
        )?;
        if let Some(tp) = tape.as_deref_mut() {
            tp.unmark();
            copy_into(tp.chol_mut(0), p.chol);
        }
        for t in 0..h {
            let (done, rest) = particles.split_at_mut_checked((t + 1) * kd).ok_or(short)?;
            let x = row(done, t, kd);
            let x_next = row_mut(rest, 0, kd);
            let noise = StepNoise {
                pol_masks: p.pol_masks,
                dyn_masks: p.dyn_masks,
                eps: row(p.z_out, t, kd),
            };
            let (mu, cov) = (row_mut(means, t + 1, d), row_mut(covs, t + 1, dd));
            let z = row(p.z_x, t + 1, kd);
            let j = match tape.as_deref_mut() {
                Some(tp) => {
                    let bufs = tp.slot(t)?;
                    let y = propagate(&c, model, policy, scale, x, &noise, bufs)?;
                    let j = fit_and_resample(&c, y, mu, cov, p.chol, z, x_next)?;
                    copy_into(tp.chol_mut(t + 1), p.chol);
                    j
                }
                None => {
                    let bufs = StepBuffers {
                        s: None,
                        pol_acts: &mut *p.pol_acts,
                        u: &mut *p.u,
                        inp: &mut *p.inp,
                        dyn_acts: &mut *p.dyn_acts,
                        y: &mut *p.y,
                    };
                    let y = propagate(&c, model, policy, scale, x, &noise, bufs)?;
                    fit_and_resample(&c, y, mu, cov, p.chol, z, x_next)?
                }
            };
            if j > jitter_used {
                jitter_used = j;
            }
        }
        Ok(jitter_used)
    }

    fn output(&self, off: usize, len: usize) -> Result<&[f32]> {
        if !self.st.valid {
            return Err(Error::Empty);
        }
        self.arena.get(off..off + len).ok_or(Error::Empty)
    }

    fn out_offsets(&self) -> (usize, usize, usize) {
        let c = self.st.cfg;
        let (k, h, d) = (c.particles, c.horizon, c.state_dim());
        let means =
            k * (c.dynamics.hidden_total() + c.policy.hidden_total()) + h * k * d + (h + 1) * k * d;
        let covs = means + (h + 1) * d;
        let parts = covs + (h + 1) * d * d;
        (means, covs, parts)
    }

    /// Means `μ_t` of steps `t = 0..=H`, `(H+1) × D` (state units).
    ///
    /// # Errors
    /// [`Error::Empty`] unless the last [`Rollout::run`] succeeded.
    pub fn means(&self) -> Result<&[f32]> {
        let d = self.st.cfg.state_dim();
        self.output(self.out_offsets().0, (self.st.cfg.horizon + 1) * d)
    }

    /// Covariances `Σ_t` of steps `0..=H`, `(H+1) × D × D` row-major (state units²),
    /// including any jitter that was added (they are the exact sample covariances of the
    /// resampled particles).
    ///
    /// # Errors
    /// As [`Rollout::means`].
    pub fn covariances(&self) -> Result<&[f32]> {
        let d = self.st.cfg.state_dim();
        self.output(self.out_offsets().1, (self.st.cfg.horizon + 1) * d * d)
    }

    /// The resampled particles `x_t^{(k)}` of steps `0..=H`, `(H+1) × K × D`.
    ///
    /// # Errors
    /// As [`Rollout::means`].
    pub fn particles(&self) -> Result<&[f32]> {
        let c = self.st.cfg;
        self.output(
            self.out_offsets().2,
            (c.horizon + 1) * c.particles * c.state_dim(),
        )
    }

    /// Largest jitter added to a covariance diagonal in the last successful run (0 if none).
    pub fn jitter_used(&self) -> f32 {
        self.st.jitter_used
    }
}

/// Per-step buffers of [`propagate`] (each `K ×` the named width): the normalised policy
/// inputs `s` (`D`, only with an [`InputScale`]), the policy's activations, the actions
/// (`U`), the dynamics inputs (`D + U`), the dynamics activations and the particles before
/// resampling `y` (`D`).
pub(crate) struct StepBuffers<'b> {
    pub(crate) s: Option<&'b mut [f32]>,
    pub(crate) pol_acts: &'b mut [f32],
    pub(crate) u: &'b mut [f32],
    pub(crate) inp: &'b mut [f32],
    pub(crate) dyn_acts: &'b mut [f32],
    pub(crate) y: &'b mut [f32],
}

/// The fixed random numbers one step reads: both nets' masks and the step's output noise.
pub(crate) struct StepNoise<'b> {
    pub(crate) pol_masks: &'b [f32],
    pub(crate) dyn_masks: &'b [f32],
    pub(crate) eps: &'b [f32],
}

/// The per-particle part of one step of Algorithm 2 (all `K` particles `x`, `K × D`):
/// `u = π((x − m)/s; z_θ)` (the scaling only with `scale`), `y = x + mean_out + std_out ⊙
/// (μ̃ + σ̃ ⊙ ε)` from the dynamics net on the normalised `[x, u]`. Sizes are validated by
/// the callers. Returns `y`.
///
/// # Errors
/// [`Error::NonFinite`] if a `y` is not finite; the nets' size errors.
pub(crate) fn propagate<'b>(
    c: &RolloutConfig,
    model: &Bnn,
    policy: &Policy,
    scale: Option<&InputScale>,
    x: &[f32],
    noise: &StepNoise,
    b: StepBuffers<'b>,
) -> Result<&'b [f32]> {
    let (k, d, ud) = (c.particles, c.state_dim(), c.action_dim());
    let mcfg = model.config();
    let (lo, hi) = (mcfg.log_std_min, mcfg.log_std_max);
    let (in_mean, in_std, out_mean, out_std) = model.normalisation();
    match (scale, b.s) {
        (Some(sc), Some(s)) => {
            for (sr, xr) in s.chunks_exact_mut(d.max(1)).zip(x.chunks_exact(d.max(1))) {
                for ((o, v), (m, sd)) in sr.iter_mut().zip(xr).zip(sc.mean.iter().zip(sc.std)) {
                    *o = (v - m) / sd;
                }
            }
            policy.act(s, k, Some(noise.pol_masks), b.pol_acts, b.u)?;
        }
        _ => policy.act(x, k, Some(noise.pol_masks), b.pol_acts, b.u)?,
    }
    for j in 0..k {
        let inp = row_mut(b.inp, j, d + ud);
        normalise_into(row(x, j, d), row(b.u, j, ud), in_mean, in_std, inp);
    }
    mlp::forward(
        &c.dynamics,
        model.params(),
        b.inp,
        k,
        Some(noise.dyn_masks),
        b.dyn_acts,
    )?;
    let raw = mlp::output(&c.dynamics, b.dyn_acts, k);
    for j in 0..k {
        let (r_mu, r_s) = row(raw, j, 2 * d).split_at_checked(d).unwrap_or((&[], &[]));
        let head = r_mu.iter().zip(r_s).zip(row(noise.eps, j, d));
        let norm = out_mean.iter().zip(out_std);
        let xy = row(x, j, d).iter().zip(row_mut(b.y, j, d));
        for ((((m, s), e), (om, os)), (xv, yv)) in head.zip(norm).zip(xy) {
            let (ls, _) = bounded_log_std(*s, lo, hi);
            let delta = om + os * (m + expf(ls) * e);
            *yv = xv + delta;
        }
    }
    ensure_finite(b.y)?;
    Ok(b.y)
}

/// Fits `mu`, `cov` to the `K × D` particles `y` (jitter included in `cov`), factors `cov`
/// into `chol` and resamples `x_next = μ + L z`; returns the jitter added.
///
/// # Errors
/// [`Error::NotPositiveDefinite`] if the covariance does not factor with the largest jitter.
pub(crate) fn fit_and_resample(
    c: &RolloutConfig,
    y: &[f32],
    mu: &mut [f32],
    cov: &mut [f32],
    chol: &mut [f32],
    z: &[f32],
    x_next: &mut [f32],
) -> Result<f32> {
    let (k, d) = (c.particles, c.state_dim());
    fit_moments(y, k, d, mu, cov);
    let j = linalg::cholesky_jittered(cov, d, c.jitter, c.jitter_tries, chol)?;
    add_diagonal(cov, d, j);
    resample(chol, mu, z, d, x_next)?;
    Ok(j)
}

/// The scaling of the policy's inputs, `s = (x − mean) / std` per state dimension (state
/// units), so that a policy sees inputs of order one whatever the units (positions of
/// hundreds of metres, headings of tenths of a radian).
#[derive(Clone, Copy, Debug)]
pub struct InputScale<'s> {
    /// Offsets, `D` values.
    pub mean: &'s [f32],
    /// Scales, `D` positive values.
    pub std: &'s [f32],
}

impl InputScale<'_> {
    /// # Errors
    /// [`Error::DimensionMismatch`] unless both have `d` entries; [`Error::NonFinite`] for
    /// NaN/∞; [`Error::InvalidArgument`] for a scale `≤ 0`.
    pub fn validate(&self, d: usize) -> Result<()> {
        if self.mean.len() != d || self.std.len() != d {
            return Err(Error::DimensionMismatch);
        }
        ensure_finite(self.mean)?;
        ensure_finite(self.std)?;
        if self.std.iter().any(|s| *s <= 0.0) {
            return Err(Error::InvalidArgument);
        }
        Ok(())
    }
}

/// Mean (`mean`, `d`) and centred two-pass sample covariance (`cov`, `d × d`, divisor
/// `k − 1`) of the `k × d` rows of `x`; sums in row order. Entries beyond the slices'
/// lengths are skipped (read as 0), so short slices give garbage but never a panic.
pub fn fit_moments(x: &[f32], k: usize, d: usize, mean: &mut [f32], cov: &mut [f32]) {
    let rows = || x.chunks_exact(d.max(1)).take(k);
    let at = |s: &[f32], i: usize| s.get(i).copied().unwrap_or(0.0);
    let inv_k = 1.0 / k as f32;
    for (i, m) in mean.iter_mut().enumerate().take(d) {
        let mut s = 0.0f32;
        for xr in rows() {
            s += at(xr, i);
        }
        *m = s * inv_k;
    }
    let inv = 1.0 / (k as f32 - 1.0);
    for i in 0..d {
        for j in 0..=i {
            let (mi, mj) = (at(mean, i), at(mean, j));
            let mut s = 0.0f32;
            for xr in rows() {
                s += (at(xr, i) - mi) * (at(xr, j) - mj);
            }
            for idx in [i * d + j, j * d + i] {
                if let Some(c) = cov.get_mut(idx) {
                    *c = s * inv;
                }
            }
        }
    }
}

/// `Σ_ii += j` for the `d × d` row-major `cov`.
fn add_diagonal(cov: &mut [f32], d: usize, j: f32) {
    for (i, row) in cov.chunks_exact_mut(d.max(1)).take(d).enumerate() {
        if let Some(v) = row.get_mut(i) {
            *v += j;
        }
    }
}

/// `out_k = μ + L z_k` for the `k` rows of `z`.
fn resample(l: &[f32], mu: &[f32], z: &[f32], d: usize, out: &mut [f32]) -> Result<()> {
    for (zk, ok) in z.chunks_exact(d.max(1)).zip(out.chunks_exact_mut(d.max(1))) {
        linalg::lower_mul(l, d, zk, ok)?;
        for (o, m) in ok.iter_mut().zip(mu) {
            *o += m;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bnn::model::BnnState;

    fn policy_params(shape: &MlpShape, seed: u64) -> Vec<f32> {
        let mut p = vec![0.0; shape.param_count()];
        mlp::init_params(shape, &mut Rng::from_seed(seed), &mut p).unwrap();
        p
    }

    /// Sample mean and covariance in f64 (independent of `fit_moments`).
    fn moments64(x: &[f32], k: usize, d: usize) -> (Vec<f64>, Vec<f64>) {
        let mut m = vec![0.0f64; d];
        for r in 0..k {
            for i in 0..d {
                m[i] += x[r * d + i] as f64 / k as f64;
            }
        }
        let mut c = vec![0.0f64; d * d];
        for r in 0..k {
            for i in 0..d {
                for j in 0..d {
                    c[i * d + j] += (x[r * d + i] as f64 - m[i]) * (x[r * d + j] as f64 - m[j])
                        / (k as f64 - 1.0);
                }
            }
        }
        (m, c)
    }

    struct Setup {
        mcfg: BnnConfig,
        pshape: MlpShape,
        pparams: Vec<f32>,
    }

    fn nonlinear_setup() -> Setup {
        let mut mcfg = BnnConfig::with_hidden(5, 2, 24, 2);
        mcfg.batch = 8;
        mcfg.max_samples = 8;
        let pshape = MlpShape::new(5, &[16, 16], 2);
        Setup {
            mcfg,
            pparams: policy_params(&pshape, 3),
            pshape,
        }
    }

    const X0: [f32; 5] = [0.0, 1.0, 0.2, -0.1, 3.0];

    fn x0_cov() -> Vec<f32> {
        let mut c = vec![0.0; 25];
        for i in 0..5 {
            c[i * 5 + i] = 0.04 * (i + 1) as f32;
        }
        c[1] = 0.01;
        c[5] = 0.01;
        c
    }

    #[test]
    fn resampled_particles_have_exactly_the_fitted_moments() {
        let s = nonlinear_setup();
        let mut mst = BnnState::new(s.mcfg, 1).unwrap();
        let mut marena = vec![0.0; s.mcfg.floats_needed()];
        let model = Bnn::init(&mut mst, &mut marena).unwrap();
        let (lo, hi) = ([-1.0, -0.5], [1.0, 0.5]);
        let policy = Policy::new(s.pshape, &s.pparams, &lo, &hi).unwrap();
        let cfg = RolloutConfig::new(&s.mcfg, s.pshape, 12, 8);
        let mut st = RolloutState::new(cfg).unwrap();
        let mut arena = vec![0.0; cfg.floats_needed()];
        let mut ro = Rollout::init(&mut st, &mut arena, 5).unwrap();
        assert_eq!(ro.means(), Err(Error::Empty));
        ro.run(&model, &policy, &X0, &x0_cov()).unwrap();
        let (k, d) = (12, 5);
        let (means, covs, parts) = (
            ro.means().unwrap(),
            ro.covariances().unwrap(),
            ro.particles().unwrap(),
        );
        let mut moved = 0.0f64;
        for t in 0..=8 {
            let (m, c) = moments64(&parts[t * k * d..(t + 1) * k * d], k, d);
            for i in 0..d {
                let want = means[t * d + i] as f64;
                assert!(
                    (m[i] - want).abs() <= 1e-5 * (1.0 + want.abs()),
                    "t={t} mean {i}: {} vs {want}",
                    m[i]
                );
                moved += (want - X0[i] as f64).abs();
            }
            for i in 0..d * d {
                let want = covs[t * d * d + i] as f64;
                assert!(
                    (c[i] - want).abs() <= 1e-4 * (1e-3 + want.abs()) + 1e-7,
                    "t={t} cov {i}: {} vs {want}",
                    c[i]
                );
            }
        }
        // The particles really moved (the test is not vacuous).
        assert!(moved > 0.1);
        // Step 0 reproduces the given initial distribution.
        assert_eq!(&means[..5], &X0);
    }

    /// A linear model `δx = A x + B u + c` (no hidden layer, negligible output noise) and a
    /// constant policy: the particle moments must follow `μ' = Mμ + Bu + c`, `Σ' = MΣMᵀ`,
    /// `M = I + A`, computed here in f64.
    #[test]
    fn linear_dynamics_match_closed_form_gaussian_propagation() {
        let (d, u) = (3usize, 1usize);
        let mut mcfg = BnnConfig::with_hidden(d, u, 8, 0);
        mcfg.log_std_min = -30.0;
        mcfg.batch = 4;
        mcfg.max_samples = 4;
        let mut mst = BnnState::new(mcfg, 1).unwrap();
        let mut marena = vec![0.0; mcfg.floats_needed()];
        let mut model = Bnn::init(&mut mst, &mut marena).unwrap();
        let a = [[-0.05f32, 0.1, 0.0], [0.0, -0.02, 0.08], [0.03, 0.0, -0.1]];
        let b = [0.1f32, 0.0, 0.05];
        let c = [0.01f32, -0.02, 0.0];
        let shape = mcfg.shape();
        let mut p = vec![0.0f32; shape.param_count()];
        // Weights are input-major: p[i * n_out + j] maps input i to output j.
        let n_out = 2 * d;
        for j in 0..d {
            for i in 0..d {
                p[i * n_out + j] = a[j][i];
            }
            p[d * n_out + j] = b[j];
            p[(d + u) * n_out + j] = c[j];
            p[(d + u) * n_out + d + j] = -100.0; // log-std → lower bound
        }
        model
            .load(&p, &[0.0; 4], &[1.0; 4], &[0.0; 3], &[1.0; 3])
            .unwrap();
        let pshape = MlpShape::new(d, &[4], 1);
        let pp = vec![0.0f32; pshape.param_count()]; // tanh(0) = 0 → u = mid = 0.5
        let policy = Policy::new(pshape, &pp, &[0.0], &[1.0]).unwrap();
        let mut cfg = RolloutConfig::new(&mcfg, pshape, 16, 20);
        cfg.policy_dropout = 0.0;
        let mut st = RolloutState::new(cfg).unwrap();
        let mut arena = vec![0.0; cfg.floats_needed()];
        let mut ro = Rollout::init(&mut st, &mut arena, 9).unwrap();
        let m0 = [1.0f32, -0.5, 2.0];
        let s0 = [0.5f32, 0.1, 0.0, 0.1, 0.3, -0.05, 0.0, -0.05, 0.2];
        ro.run(&model, &policy, &m0, &s0).unwrap();
        let mut mu: Vec<f64> = m0.iter().map(|v| *v as f64).collect();
        let mut sig: Vec<f64> = s0.iter().map(|v| *v as f64).collect();
        let mm: Vec<f64> = (0..9)
            .map(|k| (a[k / 3][k % 3] as f64) + if k / 3 == k % 3 { 1.0 } else { 0.0 })
            .collect();
        let (means, covs) = (ro.means().unwrap(), ro.covariances().unwrap());
        for t in 1..=20 {
            let mut nmu = vec![0.0f64; 3];
            for i in 0..3 {
                nmu[i] = (0..3).map(|j| mm[i * 3 + j] * mu[j]).sum::<f64>()
                    + 0.5 * b[i] as f64
                    + c[i] as f64;
            }
            let mut nsig = vec![0.0f64; 9];
            for i in 0..3 {
                for j in 0..3 {
                    for p in 0..3 {
                        for q in 0..3 {
                            nsig[i * 3 + j] += mm[i * 3 + p] * sig[p * 3 + q] * mm[j * 3 + q];
                        }
                    }
                }
            }
            mu = nmu;
            sig = nsig;
            for i in 0..3 {
                let got = means[t * 3 + i] as f64;
                assert!(
                    (got - mu[i]).abs() < 1e-4 * (1.0 + mu[i].abs()),
                    "t={t} μ{i} {got} vs {}",
                    mu[i]
                );
            }
            for i in 0..9 {
                let got = covs[t * 9 + i] as f64;
                assert!(
                    (got - sig[i]).abs() < 2e-4 * (0.1 + sig[i].abs()),
                    "t={t} Σ{i} {got} vs {}",
                    sig[i]
                );
            }
        }
    }

    /// With output noise σ (normalised units = state units here) the closed form is
    /// `Σ' = MΣMᵀ + σ²I`; the output noise is not whitened, so this holds up to sampling
    /// error (checked with many particles).
    #[test]
    fn linear_dynamics_with_noise_match_in_distribution() {
        let (d, u) = (2usize, 1usize);
        let mut mcfg = BnnConfig::with_hidden(d, u, 8, 0);
        mcfg.batch = 4;
        mcfg.max_samples = 4;
        let mut mst = BnnState::new(mcfg, 1).unwrap();
        let mut marena = vec![0.0; mcfg.floats_needed()];
        let mut model = Bnn::init(&mut mst, &mut marena).unwrap();
        let shape = mcfg.shape();
        let mut p = vec![0.0f32; shape.param_count()];
        let n_out = 2 * d;
        let a = [[0.0f32, 0.1], [-0.1, 0.0]];
        for j in 0..d {
            for i in 0..d {
                p[i * n_out + j] = a[j][i];
            }
        }
        // Raw log-std s with bounded(s) = ln 0.1.
        let target = libm::logf(0.1);
        let (mut s_lo, mut s_hi) = (-20.0f32, 1.0f32);
        for _ in 0..60 {
            let mid = 0.5 * (s_lo + s_hi);
            if bounded_log_std(mid, mcfg.log_std_min, mcfg.log_std_max).0 < target {
                s_lo = mid;
            } else {
                s_hi = mid;
            }
        }
        let sigma = libm::expf(bounded_log_std(s_lo, mcfg.log_std_min, mcfg.log_std_max).0) as f64;
        for j in 0..d {
            p[(d + u) * n_out + d + j] = s_lo;
        }
        model
            .load(&p, &[0.0; 3], &[1.0; 3], &[0.0; 2], &[1.0; 2])
            .unwrap();
        let pshape = MlpShape::new(d, &[], 1);
        let pp = vec![0.0f32; pshape.param_count()];
        let policy = Policy::new(pshape, &pp, &[-1.0], &[1.0]).unwrap();
        let h = 5;
        let cfg = RolloutConfig::new(&mcfg, pshape, 4000, h);
        let mut st = RolloutState::new(cfg).unwrap();
        let mut arena = vec![0.0; cfg.floats_needed()];
        let mut ro = Rollout::init(&mut st, &mut arena, 2).unwrap();
        ro.run(&model, &policy, &[0.0, 0.0], &[0.01, 0.0, 0.0, 0.01])
            .unwrap();
        let covs = ro.covariances().unwrap();
        let mm = [1.0f64, 0.1, -0.1, 1.0];
        let mut sig = [0.01f64, 0.0, 0.0, 0.01];
        for t in 1..=h {
            let mut n = [0.0f64; 4];
            for i in 0..2 {
                for j in 0..2 {
                    for p in 0..2 {
                        for q in 0..2 {
                            n[i * 2 + j] += mm[i * 2 + p] * sig[p * 2 + q] * mm[j * 2 + q];
                        }
                    }
                }
                n[i * 2 + i] += sigma * sigma;
            }
            sig = n;
            for i in [0usize, 3] {
                let got = covs[t * 4 + i] as f64;
                assert!(
                    (got - sig[i]).abs() < 0.08 * sig[i],
                    "t={t} Σ{i} {got} vs {}",
                    sig[i]
                );
            }
            // Without the noise term the variance would be far smaller: the check can fail.
            assert!(sig[0] > 1.5 * 0.01);
        }
    }

    #[test]
    fn same_seed_same_bits_and_bad_input_leaves_the_rollout_unchanged() {
        let s = nonlinear_setup();
        let mut mst = BnnState::new(s.mcfg, 1).unwrap();
        let mut marena = vec![0.0; s.mcfg.floats_needed()];
        let model = Bnn::init(&mut mst, &mut marena).unwrap();
        let (lo, hi) = ([-1.0, -0.5], [1.0, 0.5]);
        let policy = Policy::new(s.pshape, &s.pparams, &lo, &hi).unwrap();
        let cfg = RolloutConfig::new(&s.mcfg, s.pshape, 10, 6);
        let run = |seed: u64| {
            let mut st = RolloutState::new(cfg).unwrap();
            let mut arena = vec![0.0; cfg.floats_needed()];
            let mut ro = Rollout::init(&mut st, &mut arena, seed).unwrap();
            ro.run(&model, &policy, &X0, &x0_cov()).unwrap();
            ro.particles()
                .unwrap()
                .iter()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(run(4), run(4));
        assert_ne!(run(4), run(5));

        let mut st = RolloutState::new(cfg).unwrap();
        let mut arena = vec![0.0; cfg.floats_needed()];
        let mut ro = Rollout::init(&mut st, &mut arena, 4).unwrap();
        ro.run(&model, &policy, &X0, &x0_cov()).unwrap();
        let before: Vec<u32> = ro.arena.iter().map(|v| v.to_bits()).collect();
        let st_before = *ro.st;
        let mut broken = x0_cov();
        broken[0] = -1.0;
        assert_eq!(
            ro.run(&model, &policy, &X0, &broken),
            Err(Error::NotPositiveDefinite)
        );
        let mut nan = X0;
        nan[2] = f32::NAN;
        assert_eq!(
            ro.run(&model, &policy, &nan, &x0_cov()),
            Err(Error::NonFinite)
        );
        assert_eq!(
            ro.run(&model, &policy, &X0[..4], &x0_cov()),
            Err(Error::DimensionMismatch)
        );
        let other = MlpShape::new(5, &[8], 2);
        let op = vec![0.0; other.param_count()];
        let wrong = Policy::new(other, &op, &lo, &hi).unwrap();
        assert_eq!(
            ro.run(&model, &wrong, &X0, &x0_cov()),
            Err(Error::DimensionMismatch)
        );
        let after: Vec<u32> = ro.arena.iter().map(|v| v.to_bits()).collect();
        assert_eq!(before, after);
        assert_eq!(st_before, *ro.st);
        assert!(ro.means().is_ok());

        // Capacities and shapes.
        let mut c = cfg;
        c.particles = MAX_PARTICLES + 1;
        assert_eq!(RolloutState::new(c).err(), Some(Error::CapacityExceeded));
        c.particles = 5; // K ≤ D: cannot whiten
        assert_eq!(RolloutState::new(c).err(), Some(Error::InvalidArgument));
        let mut st = RolloutState::new(cfg).unwrap();
        let mut short = vec![0.0; cfg.floats_needed() - 1];
        assert_eq!(
            Rollout::init(&mut st, &mut short, 1).err(),
            Some(Error::BufferTooSmall)
        );
        assert_eq!(
            Policy::new(s.pshape, &s.pparams, &hi, &lo).err(),
            Some(Error::InvalidArgument)
        );
    }

    #[test]
    fn whitened_normals_have_zero_mean_and_identity_covariance() {
        let s = nonlinear_setup();
        let cfg = RolloutConfig::new(&s.mcfg, s.pshape, 7, 3);
        let mut st = RolloutState::new(cfg).unwrap();
        let mut arena = vec![0.0; cfg.floats_needed()];
        let mut ro = Rollout::init(&mut st, &mut arena, 11).unwrap();
        let p = ro.parts().unwrap();
        for block in p.z_x.chunks_exact(7 * 5) {
            let (m, c) = moments64(block, 7, 5);
            for i in 0..5 {
                assert!(m[i].abs() < 1e-5);
                for j in 0..5 {
                    let want = if i == j { 1.0 } else { 0.0 };
                    assert!(
                        (c[i * 5 + j] - want).abs() < 1e-4,
                        "{i},{j} {}",
                        c[i * 5 + j]
                    );
                }
            }
        }
    }
}
