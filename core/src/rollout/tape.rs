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
        // x̄, ȳ, ∂raw_f (2D), ∂inp (D+U), ū (U), ∂raw_π (U), ∂s (D); μ̄ (D), L̄, Σ̄, two D².
        k.saturating_mul(d + d + 2 * d + (d + u) + u + u + d)
            .saturating_add(d + 4 * d * d)
            .saturating_add(self.mlp_scratch())
    }

    /// Floats of the tape arena (saturating): `segment` slots of [`TapeConfig::step_floats`],
    /// the Cholesky factors `(H + 1) × D²`, and the backward pass's scratch
    /// (`K × (6D + 3U)` + `D + 4D²` + two `K × widest layer` buffers).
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
        let c = &cfg.rollout;
        let (k, d, u) = (c.particles, c.state_dim(), c.action_dim());
        let sf = cfg.step_floats();
        let at = (t % cfg.segment.max(1)) * sf;
        let slot = self
            .arena
            .get_mut(at..at + sf)
            .ok_or(Error::BufferTooSmall)?;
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
        let (mlp, _) = carve(r, cfg.mlp_scratch())?;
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
            },
        ))
    }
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
        let seg = cfg.segment;
        let particles = self.particles()?;
        let means = self.means()?;
        let (dyn_masks, pol_masks, z_out, z_x) = self.noise();
        let (mcfg, params) = (model.config(), model.params());
        let (lo, hi) = (mcfg.log_std_min, mcfg.log_std_max);
        let (_, in_std, _, out_std) = model.normalisation();
        grad.iter_mut().for_each(|g| *g = 0.0);
        let n_seg = h.div_ceil(seg);
        let last = n_seg - 1;
        {
            let (_, _, sc) = tape.split()?;
            sc.xbar.iter_mut().for_each(|v| *v = 0.0);
        }
        for sgi in (0..n_seg).rev() {
            let (t0, t1) = (sgi * seg, ((sgi + 1) * seg).min(h));
            if sgi != last {
                for t in t0..t1 {
                    let noise = StepNoise {
                        pol_masks,
                        dyn_masks,
                        eps: row(z_out, t, kd),
                    };
                    let bufs = tape.slot(t)?;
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
            let (slots, chol, sc) = tape.split()?;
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
                            for (xr, zr) in sc.xbar.chunks_exact(d).zip(z.chunks_exact(d)) {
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
                for (yb, yr) in sc.ybar.chunks_exact_mut(d).zip(sl.y.chunks_exact(d)) {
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
                )?;
                for (xr, sr) in sc.xbar.chunks_exact_mut(d).zip(sc.d_s.chunks_exact(d)) {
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
