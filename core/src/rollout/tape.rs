//! The policy gradient by backpropagation through time (thesis section 4.4 and Algorithm 3:
//! "Compute gradient estimate ∇_θ J(θ)"; HMD18's Deep-PILCO with fixed random numbers): a
//! hand-written adjoint of the whole particle rollout of Algorithm 2 — policy, BNN with its
//! fixed dropout masks and output noise, moment matching, Cholesky factorisation and the
//! resampling `x = μ + L z` — into the policy's parameters.
//!
//! The cost is any differentiable function `J(μ_0, Σ_0, …, μ_H, Σ_H)` of the fitted moments
//! (the imitation cost eq. 4.9 is one, [`crate::imitation`]); the caller passes
//! `∂J/∂μ_t` and `∂J/∂Σ_t` and [`Rollout::backward`] returns `∂J/∂θ`.
//!
//! **Adjoint of one step** `t → t + 1` (`x̄` the gradient w.r.t. the resampled particles
//! `x_{t+1}`, `z` the whitened normals, `y` the particles before resampling):
//! - resampling `x_k = μ + L z_k`: `μ̄ += Σ_k x̄_k`, `L̄ = lower(Σ_k x̄_k z_kᵀ)`;
//! - Cholesky `Σ = L Lᵀ` (Murray 2016): `Σ̄ += sym(L⁻ᵀ Φ(Lᵀ L̄) L⁻¹)`, `Φ` = lower triangle
//!   with the diagonal halved, `sym(G) = (G + Gᵀ)/2`;
//! - moments `μ = Σ y_k / K`, `Σ = Σ (y_k − μ)(y_k − μ)ᵀ/(K − 1)` (+ a constant jitter):
//!   `ȳ_k = μ̄/K + 2 Σ̄ (y_k − μ)/(K − 1)` (Σ̄ symmetric);
//! - the dynamics head `y = x + m_out + s_out ⊙ (μ̃ + e^{log σ̃} ⊙ ε)`, the dynamics net
//!   (inputs only: its weights are fixed, [`mlp::backward_input`]), the input
//!   normalisation, the tanh squashing and the policy net ([`Policy::backward`], which adds
//!   `∂J/∂θ`), back to `x̄_t`.
//!
//! The initial particles `x_0 = μ_0 + L_0 z_0` do not depend on θ.
//!
//! **Tape and checkpointing.** The rollout's own outputs keep the particles `x_t` of every
//! step; the tape keeps every step's Cholesky factor and the activations of `segment`
//! steps (slot `t mod segment`). The backward pass walks the segments from the last to the
//! first; the last segment's activations are still on the tape after the forward pass, each
//! earlier segment is recomputed from its stored particles first (the same bits, so the
//! gradient does not depend on `segment`). `segment = H` stores everything and recomputes
//! nothing; `segment = 1` stores one step and recomputes `H − 1` steps (about one more
//! forward pass) — a small device trades time for memory.

use super::{propagate, InputScale, Policy, Rollout, RolloutConfig, StepBuffers, StepNoise};
use crate::bnn::mlp;
use crate::bnn::model::{bounded_log_std, carve, row, row_mut, Bnn};
use crate::error::ensure_finite;
use crate::math::linalg;
use crate::{Error, Result};
use libm::expf;

/// Sizes of a [`Tape`]: the rollout it serves and the steps of activations it keeps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TapeConfig {
    /// The rollout configuration.
    pub rollout: RolloutConfig,
    /// Steps of activations kept, `1..=H` (module docs: checkpointing).
    pub segment: usize,
}

impl TapeConfig {
    /// A tape for `rollout` keeping `segment` steps.
    pub const fn new(rollout: RolloutConfig, segment: usize) -> TapeConfig {
        TapeConfig { rollout, segment }
    }

    /// Floats of one step's slot: `K × (D + a_π + U + (D + U) + a_f + D)` (policy inputs,
    /// policy activations, actions, dynamics inputs, dynamics activations, particles before
    /// resampling; `a` = activation floats per row, `MlpShape::act_total`).
    pub const fn step_floats(&self) -> usize {
        let c = &self.rollout;
        let (d, u) = (c.state_dim(), c.action_dim());
        let w = d + c.policy.act_total() + u + (d + u) + c.dynamics.act_total() + d;
        c.particles.saturating_mul(w)
    }

    const fn mlp_scratch(&self) -> usize {
        let c = &self.rollout;
        let a = mlp::backward_scratch(&c.dynamics, c.particles);
        let b = mlp::backward_scratch(&c.policy, c.particles);
        if a > b {
            a
        } else {
            b
        }
    }

    const fn scratch_floats(&self) -> usize {
        let c = &self.rollout;
        let (k, d, u) = (c.particles, c.state_dim(), c.action_dim());
        // x̄, ȳ, ∂raw_f (2D), ∂inp (D+U), ū (U), ∂raw_π (U), ∂s (D); μ̄ (D), L̄, Σ̄, two D²;
        // both nets' packed transposed weights.
        k.saturating_mul(d + d + 2 * d + (d + u) + u + u + d)
            .saturating_add(d + 4 * d * d)
            .saturating_add(self.mlp_scratch())
            .saturating_add(mlp::packed_floats(&c.dynamics))
            .saturating_add(mlp::packed_floats(&c.policy))
    }

    /// Floats of the tape arena (saturating): `segment` slots of [`TapeConfig::step_floats`],
    /// the Cholesky factors `(H + 1) × D²`, and the backward pass's scratch
    /// (`K × (6D + 3U)` + `D + 4D²` + two `K × widest layer` buffers + both nets' weights
    /// packed for the input gradients, [`mlp::packed_floats`]).
    pub const fn floats_needed(&self) -> usize {
        let c = &self.rollout;
        let d = c.state_dim();
        self.segment
            .saturating_mul(self.step_floats())
            .saturating_add(c.horizon.saturating_add(1).saturating_mul(d * d))
            .saturating_add(self.scratch_floats())
    }

    /// # Errors
    /// [`RolloutConfig::validate`]'s errors; [`Error::InvalidArgument`] unless
    /// `1 ≤ segment ≤ H`.
    pub fn validate(&self) -> Result<()> {
        self.rollout.validate()?;
        if self.segment == 0 || self.segment > self.rollout.horizon {
            return Err(Error::InvalidArgument);
        }
        Ok(())
    }
}

/// The scalar state of a [`Tape`]: its configuration and which rollout run it records.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TapeState {
    cfg: TapeConfig,
    run: Option<u32>,
}

impl TapeState {
    /// State for `cfg` (records nothing yet).
    ///
    /// # Errors
    /// [`TapeConfig::validate`]'s errors.
    pub fn new(cfg: TapeConfig) -> Result<TapeState> {
        cfg.validate()?;
        Ok(TapeState { cfg, run: None })
    }

    /// The configuration.
    pub fn config(&self) -> &TapeConfig {
        &self.cfg
    }
}

/// The record of one taped rollout ([`Rollout::run_taped`]) over a caller arena of
/// [`TapeConfig::floats_needed`] floats.
#[derive(Debug)]
pub struct Tape<'a> {
    st: &'a mut TapeState,
    arena: &'a mut [f32],
}

struct Scratch<'b> {
    xbar: &'b mut [f32],
    ybar: &'b mut [f32],
    d_raw_f: &'b mut [f32],
    d_inp: &'b mut [f32],
    ubar: &'b mut [f32],
    d_raw_p: &'b mut [f32],
    d_s: &'b mut [f32],
    mbar: &'b mut [f32],
    lbar: &'b mut [f32],
    sbar: &'b mut [f32],
    w1: &'b mut [f32],
    w2: &'b mut [f32],
    mlp: &'b mut [f32],
    pack_f: &'b mut [f32],
    pack_p: &'b mut [f32],
}

impl<'a> Tape<'a> {
    /// A tape over `arena` (its contents are irrelevant until a taped run).
    ///
    /// # Errors
    /// [`TapeConfig::validate`]'s errors; [`Error::BufferTooSmall`] if
    /// `arena.len() < floats_needed()`.
    pub fn attach(state: &'a mut TapeState, arena: &'a mut [f32]) -> Result<Tape<'a>> {
        state.cfg.validate()?;
        if arena.len() < state.cfg.floats_needed() {
            return Err(Error::BufferTooSmall);
        }
        Ok(Tape { st: state, arena })
    }

    /// The configuration.
    pub fn config(&self) -> &TapeConfig {
        &self.st.cfg
    }

    pub(super) fn check_for(&self, c: &RolloutConfig) -> Result<()> {
        if self.st.cfg.rollout != *c {
            return Err(Error::DimensionMismatch);
        }
        Ok(())
    }

    pub(super) fn unmark(&mut self) {
        self.st.run = None;
    }

    pub(super) fn mark(&mut self, run: u32) {
        self.st.run = Some(run);
    }

    /// The buffers of step `t` (slot `t mod segment`).
    pub(super) fn slot(&mut self, t: usize) -> Result<StepBuffers<'_>> {
        let cfg = self.st.cfg;
        slot_in(&cfg, self.arena, t)
    }

    fn chol_offset(&self) -> usize {
        self.st.cfg.segment * self.st.cfg.step_floats()
    }

    /// The Cholesky factor of step `t`'s covariance.
    pub(super) fn chol_mut(&mut self, t: usize) -> &mut [f32] {
        let d = self.st.cfg.rollout.state_dim();
        let o = self.chol_offset();
        let s = self.arena.get_mut(o..).unwrap_or(&mut []);
        row_mut(s, t, d * d)
    }

    /// Splits the arena into the slots, the Cholesky factors and the scratch.
    fn split(&mut self) -> Result<(&mut [f32], &mut [f32], Scratch<'_>)> {
        let cfg = self.st.cfg;
        let c = &cfg.rollout;
        let (k, h, d, u) = (c.particles, c.horizon, c.state_dim(), c.action_dim());
        let (slots, r) = carve(self.arena, cfg.segment * cfg.step_floats())?;
        let (chol, r) = carve(r, (h + 1) * d * d)?;
        let (xbar, r) = carve(r, k * d)?;
        let (ybar, r) = carve(r, k * d)?;
        let (d_raw_f, r) = carve(r, k * 2 * d)?;
        let (d_inp, r) = carve(r, k * (d + u))?;
        let (ubar, r) = carve(r, k * u)?;
        let (d_raw_p, r) = carve(r, k * u)?;
        let (d_s, r) = carve(r, k * d)?;
        let (mbar, r) = carve(r, d)?;
        let (lbar, r) = carve(r, d * d)?;
        let (sbar, r) = carve(r, d * d)?;
        let (w1, r) = carve(r, d * d)?;
        let (w2, r) = carve(r, d * d)?;
        let (mlp, r) = carve(r, cfg.mlp_scratch())?;
        let (pack_f, r) = carve(r, mlp::packed_floats(&c.dynamics))?;
        let (pack_p, _) = carve(r, mlp::packed_floats(&c.policy))?;
        Ok((
            slots,
            chol,
            Scratch {
                xbar,
                ybar,
                d_raw_f,
                d_inp,
                ubar,
                d_raw_p,
                d_s,
                mbar,
                lbar,
                sbar,
                w1,
                w2,
                mlp,
                pack_f,
                pack_p,
            },
        ))
    }
}

/// The buffers of step `t` (slot `t mod segment`) inside `slots` (the slot region at the
/// start of a tape arena).
fn slot_in<'b>(cfg: &TapeConfig, slots: &'b mut [f32], t: usize) -> Result<StepBuffers<'b>> {
    let c = &cfg.rollout;
    let (k, d, u) = (c.particles, c.state_dim(), c.action_dim());
    let sf = cfg.step_floats();
    let at = (t % cfg.segment.max(1)) * sf;
    let slot = slots.get_mut(at..at + sf).ok_or(Error::BufferTooSmall)?;
    let (s, r) = carve(slot, k * d)?;
    let (pol_acts, r) = carve(r, k * c.policy.act_total())?;
    let (uu, r) = carve(r, k * u)?;
    let (inp, r) = carve(r, k * (d + u))?;
    let (dyn_acts, r) = carve(r, k * c.dynamics.act_total())?;
    let (y, _) = carve(r, k * d)?;
    Ok(StepBuffers {
        s: Some(s),
        pol_acts,
        u: uu,
        inp,
        dyn_acts,
        y,
    })
}

/// One step's slot, read-only (the layout of [`Tape::slot`]).
struct Slot<'b> {
    s: &'b [f32],
    pol_acts: &'b [f32],
    inp: &'b [f32],
    dyn_acts: &'b [f32],
    y: &'b [f32],
}

fn read_slot<'b>(cfg: &TapeConfig, slots: &'b [f32], t: usize) -> Result<Slot<'b>> {
    let c = &cfg.rollout;
    let (k, d, u) = (c.particles, c.state_dim(), c.action_dim());
    let sf = cfg.step_floats();
    let at = (t % cfg.segment.max(1)) * sf;
    let s = slots.get(at..at + sf).ok_or(Error::BufferTooSmall)?;
    let take = |s: &'b [f32], n: usize| s.split_at_checked(n).ok_or(Error::BufferTooSmall);
    let (sx, r) = take(s, k * d)?;
    let (pol_acts, r) = take(r, k * c.policy.act_total())?;
    let (_, r) = take(r, k * u)?;
    let (inp, r) = take(r, k * (d + u))?;
    let (dyn_acts, r) = take(r, k * c.dynamics.act_total())?;
    let (y, _) = take(r, k * d)?;
    Ok(Slot {
        s: sx,
        pol_acts,
        inp,
        dyn_acts,
        y,
    })
}

impl Rollout<'_> {
    /// [`Rollout::run`] with the policy's inputs scaled by `scale`, recording on `tape`
    /// what [`Rollout::backward`] needs. The outputs are those of [`Rollout::run`] (for the
    /// identity scale, the same bits).
    ///
    /// # Errors
    /// As [`Rollout::run`]; [`InputScale::validate`]'s errors; [`Error::DimensionMismatch`]
    /// if the tape was made for another rollout configuration. The tape then records nothing.
    pub fn run_taped(
        &mut self,
        model: &Bnn,
        policy: &Policy,
        scale: &InputScale,
        x0_mean: &[f32],
        x0_cov: &[f32],
        tape: &mut Tape,
    ) -> Result<()> {
        self.run_inner(model, policy, Some(scale), x0_mean, x0_cov, Some(tape))
    }

    /// The gradient `∂J/∂θ` of a cost `J` of the fitted moments with respect to the
    /// policy's parameters, by the adjoint of the last [`Rollout::run_taped`] (module docs).
    /// `d_means` (`(H + 1) × D`) and `d_covs` (`(H + 1) × D²`, row-major; symmetrised here)
    /// hold `∂J/∂μ_t` and `∂J/∂Σ_t`; `grad` (`param_count` floats) is overwritten. Only the
    /// tape's arena is written besides `grad`; the rollout is unchanged.
    ///
    /// Work: one adjoint per step (a policy backward with weight gradients and a dynamics
    /// backward without), plus the recomputation of every segment but the last.
    ///
    /// # Errors
    /// Checked first: [`Error::Empty`] unless the last run of this rollout was taped on this
    /// tape; [`Error::DimensionMismatch`] for other shapes or lengths;
    /// [`Error::NonFinite`] for NaN/∞ in `d_means`/`d_covs`; `scale`'s errors. During the
    /// pass: [`Error::NonFinite`] if the gradient overflows (`grad` is then unspecified).
    #[allow(clippy::too_many_arguments)]
    pub fn backward(
        &self,
        model: &Bnn,
        policy: &Policy,
        scale: &InputScale,
        d_means: &[f32],
        d_covs: &[f32],
        tape: &mut Tape,
        grad: &mut [f32],
    ) -> Result<()> {
        let c = self.st.cfg;
        let (k, h, d, ud) = (c.particles, c.horizon, c.state_dim(), c.action_dim());
        let (kd, dd) = (k * d, d * d);
        if !self.st.valid || tape.st.run != Some(self.st.runs) {
            return Err(Error::Empty);
        }
        tape.check_for(&c)?;
        scale.validate(d)?;
        if model.config().shape() != c.dynamics
            || *policy.shape() != c.policy
            || d_means.len() != (h + 1) * d
            || d_covs.len() != (h + 1) * dd
            || grad.len() != c.policy.param_count()
        {
            return Err(Error::DimensionMismatch);
        }
        ensure_finite(d_means)?;
        ensure_finite(d_covs)?;
        let cfg = tape.st.cfg;
        // `max(1)`: the validated segment is ≥ 1; the compiler must see it (no-panic proof).
        let seg = cfg.segment.max(1);
        let particles = self.particles()?;
        let means = self.means()?;
        let (dyn_masks, pol_masks, z_out, z_x) = self.noise();
        let (mcfg, params) = (model.config(), model.params());
        let (lo, hi) = (mcfg.log_std_min, mcfg.log_std_max);
        let (_, in_std, _, out_std) = model.normalisation();
        grad.iter_mut().for_each(|g| *g = 0.0);
        let n_seg = h.div_ceil(seg);
        let last = n_seg - 1;
        let (slots, chol, sc) = tape.split()?;
        sc.xbar.iter_mut().for_each(|v| *v = 0.0);
        // Both nets' weights are fixed for the whole pass: transposed once for all steps.
        let pack_f = mlp::PackedWeights::pack(&c.dynamics, params, sc.pack_f)?;
        let pack_p = mlp::PackedWeights::pack(&c.policy, policy.params(), sc.pack_p)?;
        for sgi in (0..n_seg).rev() {
            let (t0, t1) = (sgi * seg, ((sgi + 1) * seg).min(h));
            if sgi != last {
                for t in t0..t1 {
                    let noise = StepNoise {
                        pol_masks,
                        dyn_masks,
                        eps: row(z_out, t, kd),
                    };
                    let bufs = slot_in(&cfg, slots, t)?;
                    propagate(
                        &c,
                        model,
                        policy,
                        Some(scale),
                        row(particles, t, kd),
                        &noise,
                        bufs,
                    )?;
                }
            }
            for t in (t0..t1).rev() {
                let sl = read_slot(&cfg, slots, t)?;
                let l = row(chol, t + 1, dd);
                let mu = row(means, t + 1, d);
                let z = row(z_x, t + 1, kd);
                // Resampling x = μ + L z.
                for (i, mb) in sc.mbar.iter_mut().enumerate() {
                    let mut s = row(d_means, t + 1, d).get(i).copied().unwrap_or(0.0);
                    for xr in sc.xbar.chunks_exact(d.max(1)) {
                        s += xr.get(i).copied().unwrap_or(0.0);
                    }
                    *mb = s;
                }
                for i in 0..d {
                    for j in 0..d {
                        let mut s = 0.0f32;
                        if j <= i {
                            // Rows by index: a zip of chunk iterators keeps a division
                            // panic path (the firmware's no-panic proof).
                            for r in 0..k {
                                let (xr, zr) = (row(sc.xbar, r, d), row(z, r, d));
                                s += xr.get(i).copied().unwrap_or(0.0)
                                    * zr.get(j).copied().unwrap_or(0.0);
                            }
                        }
                        if let Some(v) = sc.lbar.get_mut(i * d + j) {
                            *v = s;
                        }
                    }
                }
                // Cholesky, plus the cost's own ∂J/∂Σ.
                cholesky_backward(l, sc.lbar, d, sc.w1, sc.w2, sc.sbar)?;
                let dc = row(d_covs, t + 1, dd);
                for i in 0..d {
                    for j in 0..d {
                        let a = dc.get(i * d + j).copied().unwrap_or(0.0);
                        let b = dc.get(j * d + i).copied().unwrap_or(0.0);
                        if let Some(v) = sc.sbar.get_mut(i * d + j) {
                            *v += 0.5 * (a + b);
                        }
                    }
                }
                // Moments: ȳ_k = μ̄/K + 2 Σ̄ (y_k − μ)/(K − 1).
                let (inv_k, two_k1) = (1.0 / k as f32, 2.0 / (k as f32 - 1.0));
                for r in 0..k {
                    let (yb, yr) = (row_mut(sc.ybar, r, d), row(sl.y, r, d));
                    for (i, v) in yb.iter_mut().enumerate() {
                        let mut s = 0.0f32;
                        for (j, (yv, m)) in yr.iter().zip(mu).enumerate() {
                            s += sc.sbar.get(i * d + j).copied().unwrap_or(0.0) * (yv - m);
                        }
                        *v = sc.mbar.get(i).copied().unwrap_or(0.0) * inv_k + two_k1 * s;
                    }
                }
                // The dynamics head.
                let raw = mlp::output(&c.dynamics, sl.dyn_acts, k);
                let eps = row(z_out, t, kd);
                for j in 0..k {
                    let (r_s, e, yb) = (
                        row(raw, j, 2 * d).get(d..).unwrap_or(&[]),
                        row(eps, j, d),
                        row(sc.ybar, j, d),
                    );
                    let dr = row_mut(sc.d_raw_f, j, 2 * d);
                    let (dm, ds) = dr.split_at_mut_checked(d).unwrap_or((&mut [], &mut []));
                    for (((((dmv, dsv), g), os), s), ev) in dm
                        .iter_mut()
                        .zip(ds.iter_mut())
                        .zip(yb)
                        .zip(out_std)
                        .zip(r_s)
                        .zip(e)
                    {
                        let (ls, dls) = bounded_log_std(*s, lo, hi);
                        *dmv = g * os;
                        *dsv = g * os * expf(ls) * ev * dls;
                    }
                }
                mlp::backward_input(
                    &c.dynamics,
                    params,
                    sl.inp,
                    k,
                    Some(dyn_masks),
                    sl.dyn_acts,
                    sc.d_raw_f,
                    sc.d_inp,
                    sc.mlp,
                    Some(&pack_f),
                )?;
                // x̄_t = ȳ + ∂inp/∂x ᵀ(…); ū from the action part of the inputs.
                for j in 0..k {
                    let di = row(sc.d_inp, j, d + ud);
                    let xb = row_mut(sc.xbar, j, d);
                    for ((xv, yv), (g, s)) in xb
                        .iter_mut()
                        .zip(row(sc.ybar, j, d))
                        .zip(di.iter().zip(in_std))
                    {
                        *xv = yv + g / s;
                    }
                    let (du, ds) = (di.get(d..).unwrap_or(&[]), in_std.get(d..).unwrap_or(&[]));
                    for (o, (g, s)) in row_mut(sc.ubar, j, ud).iter_mut().zip(du.iter().zip(ds)) {
                        *o = g / s;
                    }
                }
                policy.backward(
                    sl.s,
                    k,
                    Some(pol_masks),
                    sl.pol_acts,
                    sc.ubar,
                    sc.d_raw_p,
                    grad,
                    sc.d_s,
                    sc.mlp,
                    Some(&pack_p),
                )?;
                for r in 0..k {
                    let (xr, sr) = (row_mut(sc.xbar, r, d), row(sc.d_s, r, d));
                    for ((xv, g), s) in xr.iter_mut().zip(sr).zip(scale.std) {
                        *xv += g / s;
                    }
                }
            }
        }
        ensure_finite(grad)
    }

    /// The fixed random numbers: dynamics masks, policy masks, output noise, resampling
    /// normals (the arena order of [`Rollout::parts`]).
    fn noise(&self) -> (&[f32], &[f32], &[f32], &[f32]) {
        let c = self.st.cfg;
        let (k, h, d) = (c.particles, c.horizon, c.state_dim());
        let a = k * c.dynamics.hidden_total();
        let b = a + k * c.policy.hidden_total();
        let e = b + h * k * d;
        let f = e + (h + 1) * k * d;
        let g = |lo: usize, hi: usize| self.arena.get(lo..hi).unwrap_or(&[]);
        (g(0, a), g(a, b), g(b, e), g(e, f))
    }
}

/// Adjoint of the Cholesky factorisation `Σ = L Lᵀ` (Murray 2016, "Differentiation of the
/// Cholesky decomposition"): given `L̄` (lower triangle read), writes
/// `Σ̄ = sym(L⁻ᵀ Φ(Lᵀ L̄) L⁻¹)` to `out` (symmetric, `d × d`); `w1`, `w2` are `d²` scratch.
///
/// # Errors
/// [`Error::DimensionMismatch`] for wrong lengths.
pub fn cholesky_backward(
    l: &[f32],
    lbar: &[f32],
    d: usize,
    w1: &mut [f32],
    w2: &mut [f32],
    out: &mut [f32],
) -> Result<()> {
    let dd = d * d;
    if [l.len(), lbar.len(), w1.len(), w2.len(), out.len()]
        .iter()
        .any(|n| *n != dd)
        || d > crate::bnn::model::MAX_STATE
    {
        return Err(Error::DimensionMismatch);
    }
    let at = |m: &[f32], i: usize, j: usize| m.get(i * d + j).copied().unwrap_or(0.0);
    // P = Φ(Lᵀ L̄) into w1 (both lower triangular: (LᵀL̄)_ij = Σ_{k ≥ max(i,j)} L_ki L̄_kj).
    for i in 0..d {
        for j in 0..d {
            let mut s = 0.0f32;
            if j <= i {
                for kk in i..d {
                    s += at(l, kk, i) * at(lbar, kk, j);
                }
                if i == j {
                    s *= 0.5;
                }
            }
            if let Some(v) = w1.get_mut(i * d + j) {
                *v = s;
            }
        }
    }
    // X = L⁻ᵀ P, column by column (Lᵀ x = p), into w2.
    let mut col = [0.0f32; crate::bnn::model::MAX_STATE];
    let cv = col.get_mut(..d).ok_or(Error::DimensionMismatch)?;
    for j in 0..d {
        for (i, v) in cv.iter_mut().enumerate() {
            *v = at(w1, i, j);
        }
        linalg::solve_lower_transpose(l, d, cv)?;
        for (i, v) in cv.iter().enumerate() {
            if let Some(o) = w2.get_mut(i * d + j) {
                *o = *v;
            }
        }
    }
    // G = X L⁻¹: row i of G solves Lᵀ g = (row i of X); then Σ̄ = (G + Gᵀ)/2.
    for i in 0..d {
        for (j, v) in cv.iter_mut().enumerate() {
            *v = at(w2, i, j);
        }
        linalg::solve_lower_transpose(l, d, cv)?;
        for (j, v) in cv.iter().enumerate() {
            if let Some(o) = w1.get_mut(i * d + j) {
                *o = *v;
            }
        }
    }
    for i in 0..d {
        for j in 0..d {
            if let Some(o) = out.get_mut(i * d + j) {
                *o = 0.5 * (at(w1, i, j) + at(w1, j, i));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bnn::mlp::MlpShape;
    use crate::bnn::model::{BnnConfig, BnnState};
    use crate::rng::Rng;
    use crate::rollout::RolloutState;

    /// Softplus in f64.
    fn sp(x: f64) -> f64 {
        if x > 30.0 {
            x
        } else {
            (1.0 + x.exp()).ln()
        }
    }

    /// An f64 MLP forward with the layout of [`mlp`] (input-major weights, biases after).
    fn mlp64(shape: &MlpShape, p: &[f64], x: &[f64], mask: &[f32]) -> Vec<f64> {
        let mut a = x.to_vec();
        let mut mo = 0;
        for l in 0..shape.layers() {
            let (ni, no) = shape.layer_dims(l);
            let off = shape.param_offset(l);
            let mut y: Vec<f64> = (0..no).map(|j| p[off + ni * no + j]).collect();
            for i in 0..ni {
                for j in 0..no {
                    y[j] += a[i] * p[off + i * no + j];
                }
            }
            if l < shape.depth {
                for j in 0..no {
                    y[j] = if y[j] > 0.0 {
                        y[j] * mask[mo + j] as f64
                    } else {
                        0.0
                    };
                }
                mo += no;
            }
            a = y;
        }
        a
    }

    fn chol64(a: &[f64], d: usize) -> Vec<f64> {
        let mut l = vec![0.0; d * d];
        for i in 0..d {
            for j in 0..=i {
                let mut s = a[i * d + j];
                for k in 0..j {
                    s -= l[i * d + k] * l[j * d + k];
                }
                l[i * d + j] = if i == j { s.sqrt() } else { s / l[j * d + j] };
            }
        }
        l
    }

    struct Case {
        mcfg: BnnConfig,
        pshape: MlpShape,
        k: usize,
        h: usize,
    }

    fn case() -> Case {
        let mut mcfg = BnnConfig::with_hidden(3, 2, 16, 2);
        mcfg.batch = 4;
        mcfg.max_samples = 4;
        Case {
            mcfg,
            pshape: MlpShape::new(3, &[8, 8], 2),
            k: 12,
            h: 6,
        }
    }

    const LO: [f32; 2] = [-0.5, -2.0];
    const HI: [f32; 2] = [0.5, 1.0];
    const X0: [f32; 3] = [0.3, -0.2, 1.0];
    const X0C: [f32; 9] = [0.04, 0.01, 0.0, 0.01, 0.05, 0.0, 0.0, 0.0, 0.03];
    const SM: [f32; 3] = [0.5, 0.0, 1.0];
    const SS: [f32; 3] = [0.5, 0.7, 2.0];

    /// The cost `J = Σ_t a_t·μ_t + Σ_t tr(B_t Σ_t)` of the particle rollout, recomputed
    /// from scratch in f64 with the rollout's fixed random numbers.
    #[allow(clippy::too_many_arguments)]
    fn cost64(
        c: &Case,
        model: &Bnn,
        noise: (&[f32], &[f32], &[f32], &[f32]),
        x0: &[f32],
        pp: &[f64],
        a: &[f32],
        b: &[f32],
    ) -> f64 {
        let (k, h, d, u) = (c.k, c.h, 3usize, 2usize);
        let (dm, pm, zo, zx) = noise;
        let shape = c.mcfg.shape();
        let wp: Vec<f64> = model.params().iter().map(|v| *v as f64).collect();
        let (im, is, om, os) = model.normalisation();
        let (lo, hi) = (c.mcfg.log_std_min as f64, c.mcfg.log_std_max as f64);
        let mut x: Vec<f64> = x0.iter().map(|v| *v as f64).collect();
        let mut j = 0.0;
        let mut moments = |y: &[f64], t: usize| -> (Vec<f64>, Vec<f64>) {
            let mut mu = vec![0.0; d];
            for r in 0..k {
                for i in 0..d {
                    mu[i] += y[r * d + i] / k as f64;
                }
            }
            let mut s = vec![0.0; d * d];
            for r in 0..k {
                for i in 0..d {
                    for q in 0..d {
                        s[i * d + q] +=
                            (y[r * d + i] - mu[i]) * (y[r * d + q] - mu[q]) / (k as f64 - 1.0);
                    }
                }
            }
            for i in 0..d {
                j += a[t * d + i] as f64 * mu[i];
                for q in 0..d {
                    j += b[(t * d + i) * d + q] as f64 * s[i * d + q];
                }
            }
            (mu, s)
        };
        moments(&x, 0);
        let ph = c.pshape.hidden_total();
        let dh = shape.hidden_total();
        for t in 0..h {
            let mut y = vec![0.0; k * d];
            for r in 0..k {
                let xr = &x[r * d..(r + 1) * d];
                let s: Vec<f64> = (0..d)
                    .map(|i| (xr[i] - SM[i] as f64) / SS[i] as f64)
                    .collect();
                let raw = mlp64(&c.pshape, pp, &s, &pm[r * ph..(r + 1) * ph]);
                let uu: Vec<f64> = (0..u)
                    .map(|i| {
                        let (l, hh) = (LO[i] as f64, HI[i] as f64);
                        0.5 * (hh + l) + 0.5 * (hh - l) * raw[i].tanh()
                    })
                    .collect();
                let inp: Vec<f64> = xr
                    .iter()
                    .chain(&uu)
                    .enumerate()
                    .map(|(i, v)| (v - im[i] as f64) / is[i] as f64)
                    .collect();
                let out = mlp64(&shape, &wp, &inp, &dm[r * dh..(r + 1) * dh]);
                for i in 0..d {
                    let s1 = hi - sp(hi - out[d + i]);
                    let ls = lo + sp(s1 - lo);
                    let e = zo[(t * k + r) * d + i] as f64;
                    y[r * d + i] = xr[i] + om[i] as f64 + os[i] as f64 * (out[i] + ls.exp() * e);
                }
            }
            let (mu, s) = moments(&y, t + 1);
            let l = chol64(&s, d);
            for r in 0..k {
                for i in 0..d {
                    let mut v = mu[i];
                    for q in 0..=i {
                        v += l[i * d + q] * zx[((t + 1) * k + r) * d + q] as f64;
                    }
                    x[r * d + i] = v;
                }
            }
        }
        j
    }

    struct Built {
        mst: BnnState,
        marena: Vec<f32>,
        pp: Vec<f32>,
        a: Vec<f32>,
        b: Vec<f32>,
    }

    fn build(c: &Case) -> Built {
        let mst = BnnState::new(c.mcfg, 3).unwrap();
        let marena = vec![0.0; c.mcfg.floats_needed()];
        let mut pp = vec![0.0; c.pshape.param_count()];
        mlp::init_params(&c.pshape, &mut Rng::from_seed(8), &mut pp).unwrap();
        let (h1, d) = (c.h + 1, 3);
        let mut a = vec![0.0; h1 * d];
        Rng::from_seed(4).fill_normal(&mut a);
        let mut b = vec![0.0; h1 * d * d];
        Rng::from_seed(5).fill_normal(&mut b);
        Built {
            mst,
            marena,
            pp,
            a,
            b,
        }
    }

    #[test]
    fn bptt_gradient_equals_central_differences_of_an_f64_rollout_for_every_parameter_group() {
        let c = case();
        let mut bl = build(&c);
        let mut model = Bnn::init(&mut bl.mst, &mut bl.marena).unwrap();
        // A non-trivial normalisation, so that its adjoint is exercised too.
        let p = model.params().to_vec();
        model
            .load(
                &p,
                &[0.1, -0.2, 0.5, 0.0, -0.5],
                &[0.8, 1.2, 0.6, 0.5, 1.5],
                &[0.01, 0.0, -0.02],
                &[0.1, 0.05, 0.2],
            )
            .unwrap();
        let mut rcfg = RolloutConfig::new(&c.mcfg, c.pshape, c.k, c.h);
        rcfg.policy_dropout = 0.2;
        let mut rst = RolloutState::new(rcfg).unwrap();
        let mut rarena = vec![0.0; rcfg.floats_needed()];
        let mut ro = Rollout::init(&mut rst, &mut rarena, 17).unwrap();
        let scale = InputScale {
            mean: &SM,
            std: &SS,
        };
        let policy = Policy::new(c.pshape, &bl.pp, &LO, &HI).unwrap();
        let mut grads = Vec::new();
        for seg in [c.h, 1, 4] {
            let tcfg = TapeConfig::new(rcfg, seg);
            let mut tst = TapeState::new(tcfg).unwrap();
            let mut tarena = vec![0.0; tcfg.floats_needed()];
            let mut tape = Tape::attach(&mut tst, &mut tarena).unwrap();
            ro.run_taped(&model, &policy, &scale, &X0, &X0C, &mut tape)
                .unwrap();
            assert_eq!(ro.jitter_used(), 0.0);
            let mut g = vec![0.0; c.pshape.param_count()];
            ro.backward(&model, &policy, &scale, &bl.a, &bl.b, &mut tape, &mut g)
                .unwrap();
            grads.push(g);
        }
        // Checkpointing recomputes the same bits.
        assert_eq!(grads[0], grads[1]);
        assert_eq!(grads[0], grads[2]);
        let g = &grads[0];
        let x0 = ro.particles().unwrap()[..c.k * 3].to_vec();
        let noise = ro.noise();
        let p64: Vec<f64> = bl.pp.iter().map(|v| *v as f64).collect();
        let j0 = cost64(&c, &model, noise, &x0, &p64, &bl.a, &bl.b);
        // The f32 rollout's moments give nearly the same cost as the f64 one.
        let mut j32 = 0.0f64;
        let (m, s) = (ro.means().unwrap(), ro.covariances().unwrap());
        for (v, w) in m.iter().zip(&bl.a).chain(s.iter().zip(&bl.b)) {
            j32 += (*v as f64) * (*w as f64);
        }
        assert!((j32 - j0).abs() < 1e-4 * (1.0 + j0.abs()), "{j32} vs {j0}");
        let h = 1e-6;
        let (mut dot, mut n1, mut n2) = (0.0f64, 0.0f64, 0.0f64);
        for l in 0..c.pshape.layers() {
            let (ni, no) = c.pshape.layer_dims(l);
            let off = c.pshape.param_offset(l);
            for (name, range) in [
                ("W", off..off + ni * no),
                ("b", off + ni * no..off + (ni + 1) * no),
            ] {
                let mut worst = 0.0f64;
                let mut scale_g = 0.0f64;
                for q in range {
                    let (mut pa, mut pb) = (p64.clone(), p64.clone());
                    pa[q] += h;
                    pb[q] -= h;
                    let fd = (cost64(&c, &model, noise, &x0, &pa, &bl.a, &bl.b)
                        - cost64(&c, &model, noise, &x0, &pb, &bl.a, &bl.b))
                        / (2.0 * h);
                    worst = worst.max((g[q] as f64 - fd).abs());
                    scale_g = scale_g.max(fd.abs());
                    dot += g[q] as f64 * fd;
                    n1 += (g[q] as f64).powi(2);
                    n2 += fd * fd;
                }
                assert!(scale_g > 1e-3, "layer {l} {name}: vacuous ({scale_g})");
                assert!(
                    worst < 2e-3 * scale_g + 1e-5,
                    "layer {l} {name}: worst error {worst} at gradient scale {scale_g}"
                );
            }
        }
        let cos = dot / (n1.sqrt() * n2.sqrt());
        assert!(cos > 0.99999, "cosine {cos}");
    }

    /// Linear dynamics `δx = A x + B u + c` (no hidden layer, negligible output noise) and a
    /// linear policy `u = mid + half·tanh(W x + b)` at `W = 0`: the moments follow
    /// `μ' = Mμ + Bu + c`, `Σ' = MΣMᵀ` (`M = I + A`), and their tangents in closed form
    /// (`∂/∂b_j`: `δμ' = Mδμ + B e_j g_j`; `∂/∂W_ij`: `δμ' = Mδμ + B e_j g_j μ_i`,
    /// `δΣ' = MδΣMᵀ + MΣe_i vᵀ + v e_iᵀΣMᵀ` with `v = B e_j g_j`, `g_j = half_j(1 − tanh² b_j)`);
    /// the KL gradient `Σ_t ∂KL/∂μ_t·δμ_t + tr(∂KL/∂Σ_t δΣ_t)` is then computed in f64 with
    /// the closed-form KL derivatives and compared with the BPTT gradient.
    #[test]
    fn linear_gaussian_system_moments_and_kl_gradient_match_the_closed_form() {
        use crate::imitation::cost::{CostWeights, TrajectoryCost};
        use nalgebra::{DMatrix, DVector};
        let (d, u, k, h) = (3usize, 2usize, 16usize, 12usize);
        let mut mcfg = BnnConfig::with_hidden(d, u, 8, 0);
        mcfg.log_std_min = -30.0;
        mcfg.batch = 4;
        mcfg.max_samples = 4;
        let mut mst = BnnState::new(mcfg, 1).unwrap();
        let mut marena = vec![0.0; mcfg.floats_needed()];
        let mut model = Bnn::init(&mut mst, &mut marena).unwrap();
        let a = [[-0.05f64, 0.1, 0.0], [0.0, -0.02, 0.08], [0.03, 0.0, -0.1]];
        let bm = [[0.1f64, 0.0], [0.0, 0.2], [0.05, -0.1]];
        let cc = [0.01f64, -0.02, 0.0];
        let n_out = 2 * d;
        let mut p = vec![0.0f32; mcfg.shape().param_count()];
        for j in 0..d {
            for i in 0..d {
                p[i * n_out + j] = a[j][i] as f32;
            }
            for q in 0..u {
                p[(d + q) * n_out + j] = bm[j][q] as f32;
            }
            p[(d + u) * n_out + j] = cc[j] as f32;
            p[(d + u) * n_out + d + j] = -100.0;
        }
        model
            .load(&p, &[0.0; 5], &[1.0; 5], &[0.0; 3], &[1.0; 3])
            .unwrap();
        let pshape = MlpShape::new(d, &[], u);
        let mut pp = vec![0.0f32; pshape.param_count()];
        let bias = [0.3f32, -0.4];
        pp[d * u] = bias[0];
        pp[d * u + 1] = bias[1];
        let (lo, hi) = ([-1.0f32, -2.0], [1.0f32, 1.0]);
        let policy = Policy::new(pshape, &pp, &lo, &hi).unwrap();
        let mut rcfg = RolloutConfig::new(&mcfg, pshape, k, h);
        rcfg.policy_dropout = 0.0;
        let mut rst = RolloutState::new(rcfg).unwrap();
        let mut rarena = vec![0.0; rcfg.floats_needed()];
        let mut ro = Rollout::init(&mut rst, &mut rarena, 4).unwrap();
        let tcfg = TapeConfig::new(rcfg, 5);
        let mut tst = TapeState::new(tcfg).unwrap();
        let mut tarena = vec![0.0; tcfg.floats_needed()];
        let mut tape = Tape::attach(&mut tst, &mut tarena).unwrap();
        let scale = InputScale {
            mean: &[0.0; 3],
            std: &[1.0; 3],
        };
        let m0 = [1.0f32, -0.5, 2.0];
        let s0 = [0.5f32, 0.1, 0.0, 0.1, 0.3, -0.05, 0.0, -0.05, 0.2];
        ro.run_taped(&model, &policy, &scale, &m0, &s0, &mut tape)
            .unwrap();
        // Expert moments: random SPD covariances and means near the trajectory.
        let mut em = vec![0.0f32; (h + 1) * d];
        Rng::from_seed(2).fill_normal(&mut em);
        let mut ec = vec![0.0f32; (h + 1) * d * d];
        let mut rr = Rng::from_seed(3);
        for t in 0..=h {
            let mut bb = [0.0f32; 9];
            rr.fill_normal(&mut bb);
            for i in 0..d {
                for j in 0..d {
                    let mut s = 0.0;
                    for q in 0..d {
                        s += bb[i * d + q] * bb[j * d + q];
                    }
                    ec[(t * d + i) * d + j] = 0.2 * s + if i == j { 0.1 } else { 0.0 };
                }
            }
        }
        let cost = TrajectoryCost::new(&em, &ec, h + 1, d, CostWeights::default()).unwrap();
        let mut work = vec![0.0; TrajectoryCost::work_floats(d)];
        let (mut dm, mut dc) = (vec![0.0; (h + 1) * d], vec![0.0; (h + 1) * d * d]);
        let (means, covs) = (ro.means().unwrap(), ro.covariances().unwrap());
        cost.evaluate(means, covs, Some((&mut dm, &mut dc)), &mut work)
            .unwrap();
        let mut g = vec![0.0f32; pshape.param_count()];
        ro.backward(&model, &policy, &scale, &dm, &dc, &mut tape, &mut g)
            .unwrap();

        // Closed form in f64.
        let mm = DMatrix::from_fn(d, d, |i, j| a[i][j] + if i == j { 1.0 } else { 0.0 });
        let bmat = DMatrix::from_fn(d, u, |i, j| bm[i][j]);
        let th: Vec<f64> = bias.iter().map(|b| (*b as f64).tanh()).collect();
        let uu = DVector::from_fn(u, |j, _| {
            0.5 * (hi[j] + lo[j]) as f64 + 0.5 * (hi[j] - lo[j]) as f64 * th[j]
        });
        let gj: Vec<f64> = (0..u)
            .map(|j| 0.5 * (hi[j] - lo[j]) as f64 * (1.0 - th[j] * th[j]))
            .collect();
        let cv = DVector::from_column_slice(&cc);
        let mut mus = vec![DVector::from_iterator(d, m0.iter().map(|v| *v as f64))];
        let mut sigs = vec![DMatrix::from_row_slice(
            d,
            d,
            &s0.iter().map(|v| *v as f64).collect::<Vec<_>>(),
        )];
        for t in 0..h {
            mus.push(&mm * &mus[t] + &bmat * &uu + &cv);
            sigs.push(&mm * &sigs[t] * mm.transpose());
        }
        for t in 0..=h {
            for i in 0..d {
                let got = means[t * d + i] as f64;
                assert!((got - mus[t][i]).abs() < 1e-4 * (1.0 + mus[t][i].abs()));
                for j in 0..d {
                    let got = covs[(t * d + i) * d + j] as f64;
                    let want = sigs[t][(i, j)];
                    assert!((got - want).abs() < 2e-4 * (0.1 + want.abs()), "Σ{t}{i}{j}");
                }
            }
        }
        // ∂KL_t/∂μ_t, ∂KL_t/∂Σ_t in closed form (f64).
        let dkl = |t: usize| {
            let s1 = &sigs[t];
            let inv = s1.clone().try_inverse().unwrap();
            let e0 = DMatrix::from_fn(d, d, |i, j| ec[(t * d + i) * d + j] as f64);
            let dl = &mus[t] - DVector::from_fn(d, |i, _| em[t * d + i] as f64);
            let v = &inv * &dl;
            let gs = 0.5 * (&inv - &inv * &e0 * &inv - &v * v.transpose());
            (v, gs)
        };
        // Tangents: parameter (i, j) of W (i < d) or b_j (i == d).
        for q in 0..pshape.param_count() {
            let (i, j) = (q / u, q % u);
            let vcol = bmat.column(j) * gj[j];
            let (mut dmu, mut dsig) = (DVector::zeros(d), DMatrix::zeros(d, d));
            let mut want = 0.0f64;
            for t in 0..h {
                let (nmu, nsig) = if i == d {
                    (&mm * &dmu + &vcol, &mm * &dsig * mm.transpose())
                } else {
                    let se = sigs[t].column(i).clone_owned();
                    let cross = &mm * &se * vcol.transpose();
                    (
                        &mm * &dmu + &vcol * mus[t][i],
                        &mm * &dsig * mm.transpose() + &cross + cross.transpose(),
                    )
                };
                dmu = nmu;
                dsig = nsig;
                let (gm, gs) = dkl(t + 1);
                want += gm.dot(&dmu) + gs.component_mul(&dsig).sum();
            }
            let got = g[q] as f64;
            assert!(
                (got - want).abs() < 1e-3 * (1.0 + want.abs()),
                "parameter {q}: BPTT {got} vs closed form {want}"
            );
            assert!(want.abs() > 1e-2, "parameter {q}: vacuous {want}");
        }
    }

    #[test]
    fn bad_input_stale_tapes_and_small_arenas_are_errors_and_change_nothing() {
        let c = case();
        let mut bl = build(&c);
        let model = Bnn::init(&mut bl.mst, &mut bl.marena).unwrap();
        let rcfg = RolloutConfig::new(&c.mcfg, c.pshape, c.k, c.h);
        let mut rst = RolloutState::new(rcfg).unwrap();
        let mut rarena = vec![0.0; rcfg.floats_needed()];
        let mut ro = Rollout::init(&mut rst, &mut rarena, 1).unwrap();
        let scale = InputScale {
            mean: &SM,
            std: &SS,
        };
        let policy = Policy::new(c.pshape, &bl.pp, &LO, &HI).unwrap();
        let tcfg = TapeConfig::new(rcfg, 2);
        assert_eq!(
            TapeState::new(TapeConfig::new(rcfg, 0)).err(),
            Some(Error::InvalidArgument)
        );
        assert_eq!(
            TapeState::new(TapeConfig::new(rcfg, c.h + 1)).err(),
            Some(Error::InvalidArgument)
        );
        let mut tst = TapeState::new(tcfg).unwrap();
        let mut short = vec![0.0; tcfg.floats_needed() - 1];
        assert_eq!(
            Tape::attach(&mut tst, &mut short).err(),
            Some(Error::BufferTooSmall)
        );
        let mut tarena = vec![0.0; tcfg.floats_needed()];
        let mut tape = Tape::attach(&mut tst, &mut tarena).unwrap();
        let mut g = vec![0.0; c.pshape.param_count()];
        // Nothing taped yet.
        assert_eq!(
            ro.backward(&model, &policy, &scale, &bl.a, &bl.b, &mut tape, &mut g),
            Err(Error::Empty)
        );
        ro.run_taped(&model, &policy, &scale, &X0, &X0C, &mut tape)
            .unwrap();
        let before: Vec<u32> = ro.arena.iter().map(|v| v.to_bits()).collect();
        let mut nan = bl.a.clone();
        nan[3] = f32::NAN;
        assert_eq!(
            ro.backward(&model, &policy, &scale, &nan, &bl.b, &mut tape, &mut g),
            Err(Error::NonFinite)
        );
        assert_eq!(
            ro.backward(
                &model,
                &policy,
                &scale,
                &bl.a[1..],
                &bl.b,
                &mut tape,
                &mut g
            ),
            Err(Error::DimensionMismatch)
        );
        let bad_std = [1.0f32, 0.0, 1.0];
        let bad = InputScale {
            mean: &SM,
            std: &bad_std,
        };
        assert_eq!(
            ro.backward(&model, &policy, &bad, &bl.a, &bl.b, &mut tape, &mut g),
            Err(Error::InvalidArgument)
        );
        let other = MlpShape::new(3, &[8], 2);
        let op = vec![0.0; other.param_count()];
        let wrong = Policy::new(other, &op, &LO, &HI).unwrap();
        let mut g2 = vec![0.0; other.param_count()];
        assert_eq!(
            ro.backward(&model, &wrong, &scale, &bl.a, &bl.b, &mut tape, &mut g2),
            Err(Error::DimensionMismatch)
        );
        assert!(g.iter().all(|v| *v == 0.0));
        // A successful backward leaves the rollout unchanged too.
        ro.backward(&model, &policy, &scale, &bl.a, &bl.b, &mut tape, &mut g)
            .unwrap();
        let after: Vec<u32> = ro.arena.iter().map(|v| v.to_bits()).collect();
        assert_eq!(before, after);
        // A run without the tape makes the tape stale.
        ro.run(&model, &policy, &X0, &X0C).unwrap();
        assert_eq!(
            ro.backward(&model, &policy, &scale, &bl.a, &bl.b, &mut tape, &mut g),
            Err(Error::Empty)
        );
        // A tape of another configuration is refused before anything runs.
        let mut r2 = rcfg;
        r2.horizon = c.h - 1;
        let t2 = TapeConfig::new(r2, 2);
        let mut st2 = TapeState::new(t2).unwrap();
        let mut ar2 = vec![0.0; t2.floats_needed()];
        let mut tape2 = Tape::attach(&mut st2, &mut ar2).unwrap();
        let before: Vec<u32> = ro.arena.iter().map(|v| v.to_bits()).collect();
        assert_eq!(
            ro.run_taped(&model, &policy, &scale, &X0, &X0C, &mut tape2),
            Err(Error::DimensionMismatch)
        );
        let after: Vec<u32> = ro.arena.iter().map(|v| v.to_bits()).collect();
        assert_eq!(before, after);
    }

    #[test]
    fn identity_scaled_taped_run_gives_the_bits_of_the_plain_run() {
        let c = case();
        let mut bl = build(&c);
        let model = Bnn::init(&mut bl.mst, &mut bl.marena).unwrap();
        let rcfg = RolloutConfig::new(&c.mcfg, c.pshape, c.k, c.h);
        let policy = Policy::new(c.pshape, &bl.pp, &LO, &HI).unwrap();
        let mut rst = RolloutState::new(rcfg).unwrap();
        let mut rarena = vec![0.0; rcfg.floats_needed()];
        let mut ro = Rollout::init(&mut rst, &mut rarena, 6).unwrap();
        ro.run(&model, &policy, &X0, &X0C).unwrap();
        let plain = ro.particles().unwrap().to_vec();
        let tcfg = TapeConfig::new(rcfg, 3);
        let mut tst = TapeState::new(tcfg).unwrap();
        let mut tarena = vec![0.0; tcfg.floats_needed()];
        let mut tape = Tape::attach(&mut tst, &mut tarena).unwrap();
        let id = InputScale {
            mean: &[0.0; 3],
            std: &[1.0; 3],
        };
        ro.run_taped(&model, &policy, &id, &X0, &X0C, &mut tape)
            .unwrap();
        let bits = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&plain), bits(ro.particles().unwrap()));
        let sc = InputScale {
            mean: &SM,
            std: &SS,
        };
        ro.run_taped(&model, &policy, &sc, &X0, &X0C, &mut tape)
            .unwrap();
        assert_ne!(bits(&plain), bits(ro.particles().unwrap()));
    }

    /// The policy gradient's bits are pinned: nets wide enough (40 hidden units) that the
    /// packed input gradient of an AVX2 build takes both branches of its wide form (dot
    /// tiles for the 40-output layers, lane tiles for the heads), against an FNV-1a of the
    /// gradient computed by the default (SSE2) build. Run in an x86-64-v3 build
    /// (`RUSTFLAGS="-C target-cpu=x86-64-v3" cargo test -p consim-core --lib rollout::tape`)
    /// it proves that build gives the default build's bits (no fused multiply-add either).
    #[test]
    fn policy_gradient_bits_are_those_of_the_default_build() {
        let mut mcfg = BnnConfig::with_hidden(3, 2, 40, 2);
        mcfg.batch = 4;
        mcfg.max_samples = 4;
        let c = Case {
            mcfg,
            pshape: MlpShape::new(3, &[40, 40], 2),
            k: 10,
            h: 5,
        };
        let mut bl = build(&c);
        let model = Bnn::init(&mut bl.mst, &mut bl.marena).unwrap();
        let rcfg = RolloutConfig::new(&c.mcfg, c.pshape, c.k, c.h);
        let mut rst = RolloutState::new(rcfg).unwrap();
        let mut rarena = vec![0.0; rcfg.floats_needed()];
        let mut ro = Rollout::init(&mut rst, &mut rarena, 23).unwrap();
        let scale = InputScale {
            mean: &SM,
            std: &SS,
        };
        let policy = Policy::new(c.pshape, &bl.pp, &LO, &HI).unwrap();
        let tcfg = TapeConfig::new(rcfg, c.h);
        let mut tst = TapeState::new(tcfg).unwrap();
        let mut tarena = vec![0.0; tcfg.floats_needed()];
        let mut tape = Tape::attach(&mut tst, &mut tarena).unwrap();
        ro.run_taped(&model, &policy, &scale, &X0, &X0C, &mut tape)
            .unwrap();
        let mut g = vec![0.0; c.pshape.param_count()];
        ro.backward(&model, &policy, &scale, &bl.a, &bl.b, &mut tape, &mut g)
            .unwrap();
        assert!(g.iter().all(|v| v.is_finite()) && g.iter().filter(|v| **v != 0.0).count() > 100);
        let fnv = g.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, v| {
            (h ^ u64::from(v.to_bits())).wrapping_mul(0x100_0000_01b3)
        });
        assert_eq!(fnv, 0x3ea2_7c8e_5bde_26d6, "gradient FNV-1a {fnv:016x}");
    }
}
