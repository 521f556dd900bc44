//! The probabilistic forward model `f(x, u) → δx` of thesis section 4.2: an MC-dropout MLP
//! ([`super::mlp`]) over normalised inputs `[x, u]` with a heteroscedastic Gaussian head — per
//! state dimension a mean and a bounded log standard deviation, in normalised units.
//!
//! Normalisation (fitted from the data by [`Bnn::train`]; the standardisation behind the
//! model of section 4.2 and eq. 4.3, which the thesis leaves implicit): inputs
//! `x̃ = (x − mean_in) / std_in`, targets `δ̃ = (δx − mean_out) / std_out` (per dimension,
//! centred two-pass estimates with divisor `N`).
//!
//! - An **input** whose spread over the data is negligible — range `max − min ≤`
//!   [`NEGLIGIBLE_SPREAD`]` · max(|mean|, 1)`, the absolute scale being one unit of the data
//!   (1 m, 1 m/s, 1 rad: the rule allows 10 µm around 0, or 84 f32 ulps of a larger
//!   magnitude) — is centred but left unscaled (`std_in = 1`). Centred, so on the data the
//!   column is 0 up to rounding and the fitted model does not depend on the constant's value;
//!   unscaled, so a rollout that moves it by `δ` feeds `δ` (not `δ / 10⁻⁶`) into the network.
//!   Example: the NPC's `y` in overtaking and merge is exactly 0 in every transition, and the
//!   rollout's start spread in it used to enter the network multiplied by 10⁶.
//! - A **target**'s standard deviation is floored at [`STD_FLOOR`]: a small target scale
//!   multiplies the network's output (`δx = mean_out + std_out · δ̃`), so it damps a
//!   prediction and never amplifies one; a target constant over the data stays predicted
//!   constant (to `STD_FLOOR · |δ̃|`) wherever the rollout goes.
//! - Every other column is scaled by its standard deviation, bit for bit as before the rule.
//!
//! Bounded log-std (the soft clamp of the PETS / prob_mbrl anchors):
//! `s₁ = hi − softplus(hi − s)`, `log σ = lo + softplus(s₁ − lo)`, so `lo < log σ < hi`
//! smoothly (more exactly
//! `lo < log σ < hi + softplus(lo − hi)`).

use super::mlp::{self, MlpShape, MAX_HIDDEN};
use crate::math::special::{sigmoid, softplus};
use crate::rng::{Rng, StreamId};
use crate::{Error, Result};

/// Floor of the target normalisation standard deviations (units of the data).
pub const STD_FLOOR: f32 = 1e-6;
/// Relative spread below which an input column counts as constant: its range
/// `max − min ≤ NEGLIGIBLE_SPREAD · max(|mean|, 1)` (data units; see the module doc).
pub const NEGLIGIBLE_SPREAD: f32 = 1e-5;
/// Largest state dimension of the model.
pub const MAX_STATE: usize = 32;
/// Largest action dimension of the model.
pub const MAX_ACTION: usize = 16;

/// Configuration of a [`Bnn`] dynamics model: sizes and hyper-parameters (defaults of the
/// anchors, `pilco-sim-anchors.md` section 1.1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BnnConfig {
    /// State dimension `D` (`1..=MAX_STATE`).
    pub state_dim: usize,
    /// Action dimension `U` (`1..=MAX_ACTION`).
    pub action_dim: usize,
    /// Hidden widths; entries at `depth..` are ignored.
    pub hidden: [usize; MAX_HIDDEN],
    /// Number of hidden layers (`0..=MAX_HIDDEN`).
    pub depth: usize,
    /// Dropout probability `p` of every hidden layer, `0 ≤ p < 1` (default 0.1).
    pub dropout: f32,
    /// Lower bound of the log-std head (normalised units), default −10.
    pub log_std_min: f32,
    /// Upper bound of the log-std head (normalised units), default `ln 5`.
    pub log_std_max: f32,
    /// Mini-batch size of training (rows drawn with replacement), default 100.
    pub batch: usize,
    /// Most dropout samples per prediction ([`Bnn::predict`]).
    pub max_samples: usize,
    /// Adam step size (default 1e-3; the anchors use 1e-4 with 2000 steps per episode).
    pub learning_rate: f32,
    /// Factor `λ` of the dropout weight penalty (eq. 4.3's KL term):
    /// `λ/N · Σ_l [(1 − p_l)/2 ‖W_l‖² + ½‖b_l‖²]`, `p_l` the dropout rate of layer `l`'s
    /// input (0 for the first layer); default 1 (prob_mbrl).
    pub weight_decay: f32,
}

impl BnnConfig {
    /// The anchors' configuration: `(D+U) → 200 → 200 → 2D`, p = 0.1, batch 100.
    pub const fn anchor(state_dim: usize, action_dim: usize) -> BnnConfig {
        BnnConfig::with_hidden(state_dim, action_dim, 200, 2)
    }

    /// A configuration with `depth` hidden layers of `width` units and default
    /// hyper-parameters.
    pub const fn with_hidden(
        state_dim: usize,
        action_dim: usize,
        width: usize,
        depth: usize,
    ) -> BnnConfig {
        BnnConfig {
            state_dim,
            action_dim,
            hidden: [width; MAX_HIDDEN],
            depth,
            dropout: 0.1,
            log_std_min: -10.0,
            log_std_max: 1.609_438, // ln 5
            batch: 100,
            max_samples: 64,
            learning_rate: 1e-3,
            weight_decay: 1.0,
        }
    }

    /// The network shape `(D+U) → hidden… → 2D`.
    pub const fn shape(&self) -> MlpShape {
        MlpShape {
            n_in: self.state_dim + self.action_dim,
            hidden: self.hidden,
            depth: self.depth,
            n_out: 2 * self.state_dim,
        }
    }

    /// Rows of the shared workspace: `max(batch, max_samples)`.
    pub const fn work_rows(&self) -> usize {
        if self.batch > self.max_samples {
            self.batch
        } else {
            self.max_samples
        }
    }

    /// Floats of the model arena: parameters, Adam moments, gradient (4 × `param_count`),
    /// normalisation (`2(D+U) + 2D`), the workspace of [`BnnConfig::work_rows`] rows, and
    /// the undo copy of the trained state ([`BnnConfig::undo_floats`]).
    pub const fn floats_needed(&self) -> usize {
        let s = self.shape();
        let r = self.work_rows();
        4 * s.param_count()
            + 2 * s.n_in
            + 2 * self.state_dim
            + r * (s.n_in + self.state_dim + s.hidden_total() + s.act_total() + s.n_out)
            + self.undo_floats()
            + mlp::backward_scratch(&s, r)
    }

    /// Floats of the undo copy that makes a failed [`Bnn::train`] leave the model unchanged:
    /// parameters and Adam moments (3 × `param_count`) and the normalisation (`2(D+U) + 2D`).
    pub const fn undo_floats(&self) -> usize {
        3 * self.shape().param_count() + 2 * self.shape().n_in + 2 * self.state_dim
    }

    /// # Errors
    /// [`Error::InvalidArgument`] for zero sizes, `p ∉ [0, 1)`, `log_std_min ≥ log_std_max`,
    /// non-positive or non-finite learning rate, negative weight decay;
    /// [`Error::CapacityExceeded`] for dimensions above [`MAX_STATE`]/[`MAX_ACTION`], widths
    /// or depth beyond [`mlp::MAX_WIDTH`]/[`MAX_HIDDEN`], or batch/sample counts above
    /// [`MAX_ROWS`].
    pub fn validate(&self) -> Result<()> {
        if self.state_dim == 0 || self.action_dim == 0 || self.batch == 0 || self.max_samples == 0 {
            return Err(Error::InvalidArgument);
        }
        if self.state_dim > MAX_STATE
            || self.action_dim > MAX_ACTION
            || self.batch > MAX_ROWS
            || self.max_samples > MAX_ROWS
        {
            return Err(Error::CapacityExceeded);
        }
        self.shape().validate()?;
        let ok = (0.0..1.0).contains(&self.dropout)
            && self.log_std_min.is_finite()
            && self.log_std_max.is_finite()
            && self.log_std_min < self.log_std_max
            && self.learning_rate.is_finite()
            && self.learning_rate > 0.0
            && self.weight_decay.is_finite()
            && self.weight_decay >= 0.0;
        if !ok {
            return Err(Error::InvalidArgument);
        }
        Ok(())
    }
}

/// Largest mini-batch and prediction sample count.
pub const MAX_ROWS: usize = 4096;

/// The scalar state of a [`Bnn`] (kept by value, e.g. in a C handle slot): configuration,
/// seed, Adam step count, normalisation flag and the training stream.
#[derive(Clone, Debug, PartialEq)]
pub struct BnnState {
    pub(crate) cfg: BnnConfig,
    pub(crate) seed: u64,
    pub(crate) adam_t: u32,
    pub(crate) train_rng: Rng,
}

impl BnnState {
    /// State for `cfg` and `seed` (weights are drawn from stream `BNN_INIT`, mini-batches and
    /// training masks from `BNN_TRAIN`).
    ///
    /// # Errors
    /// [`BnnConfig::validate`]'s errors.
    pub fn new(cfg: BnnConfig, seed: u64) -> Result<BnnState> {
        cfg.validate()?;
        Ok(BnnState {
            cfg,
            seed,
            adam_t: 0,
            train_rng: Rng::stream(seed, StreamId::BNN_TRAIN),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &BnnConfig {
        &self.cfg
    }

    /// Adam steps taken so far.
    pub fn steps(&self) -> u32 {
        self.adam_t
    }
}

/// Offsets of the arena's parts.
#[derive(Clone, Copy)]
pub(crate) struct Layout {
    pub p: usize,
    pub n_in: usize,
    pub d: usize,
    pub rows: usize,
}

impl Layout {
    pub fn of(cfg: &BnnConfig) -> Layout {
        let s = cfg.shape();
        Layout {
            p: s.param_count(),
            n_in: s.n_in,
            d: cfg.state_dim,
            rows: cfg.work_rows(),
        }
    }
}

/// Mutable views of the arena's parts.
pub(crate) struct Parts<'b> {
    pub params: &'b mut [f32],
    pub adam_m: &'b mut [f32],
    pub adam_v: &'b mut [f32],
    pub grad: &'b mut [f32],
    pub in_mean: &'b mut [f32],
    pub in_std: &'b mut [f32],
    pub out_mean: &'b mut [f32],
    pub out_std: &'b mut [f32],
    /// Inputs, `rows × n_in`.
    pub xb: &'b mut [f32],
    /// Targets, `rows × D`.
    pub yb: &'b mut [f32],
    pub masks: &'b mut [f32],
    pub acts: &'b mut [f32],
    pub dout: &'b mut [f32],
    /// Undo copy of params, Adam moments and normalisation during a training call.
    pub undo: &'b mut [f32],
    pub scratch: &'b mut [f32],
}

/// The MC-dropout BNN dynamics model over a caller arena (thesis section 4.2).
#[derive(Debug)]
pub struct Bnn<'a> {
    pub(crate) st: &'a mut BnnState,
    pub(crate) arena: &'a mut [f32],
}

impl<'a> Bnn<'a> {
    /// Initialises a fresh model in `arena`: Glorot weights from the state's seed (stream
    /// `BNN_INIT`), zero Adam moments, identity normalisation; resets the Adam count and the
    /// training stream.
    ///
    /// # Errors
    /// [`Error::BufferTooSmall`] if `arena.len() < cfg.floats_needed()`; nothing is written
    /// then.
    pub fn init(state: &'a mut BnnState, arena: &'a mut [f32]) -> Result<Bnn<'a>> {
        state.cfg.validate()?;
        if arena.len() < state.cfg.floats_needed() {
            return Err(Error::BufferTooSmall);
        }
        let mut b = Bnn { st: state, arena };
        let cfg = b.st.cfg;
        let shape = cfg.shape();
        let mut rng = Rng::stream(b.st.seed, StreamId::BNN_INIT);
        b.st.adam_t = 0;
        b.st.train_rng = Rng::stream(b.st.seed, StreamId::BNN_TRAIN);
        b.arena.iter_mut().for_each(|v| *v = 0.0);
        {
            let p = b.parts()?;
            mlp::init_params(&shape, &mut rng, p.params)?;
            p.in_std.iter_mut().for_each(|v| *v = 1.0);
            p.out_std.iter_mut().for_each(|v| *v = 1.0);
        }
        Ok(b)
    }

    /// Re-attaches a model whose arena was initialised before (no value is changed).
    ///
    /// # Errors
    /// [`Error::BufferTooSmall`] if the arena is too short for the state's configuration.
    pub fn attach(state: &'a mut BnnState, arena: &'a mut [f32]) -> Result<Bnn<'a>> {
        if arena.len() < state.cfg.floats_needed() {
            return Err(Error::BufferTooSmall);
        }
        Ok(Bnn { st: state, arena })
    }

    /// The configuration.
    pub fn config(&self) -> &BnnConfig {
        &self.st.cfg
    }

    /// The scalar state.
    pub fn state(&self) -> &BnnState {
        self.st
    }

    pub(crate) fn parts(&mut self) -> Result<Parts<'_>> {
        let l = Layout::of(&self.st.cfg);
        let shape = self.st.cfg.shape();
        let r = l.rows;
        let (params, rest) = carve(self.arena, l.p)?;
        let (adam_m, rest) = carve(rest, l.p)?;
        let (adam_v, rest) = carve(rest, l.p)?;
        let (grad, rest) = carve(rest, l.p)?;
        let (in_mean, rest) = carve(rest, l.n_in)?;
        let (in_std, rest) = carve(rest, l.n_in)?;
        let (out_mean, rest) = carve(rest, l.d)?;
        let (out_std, rest) = carve(rest, l.d)?;
        let (xb, rest) = carve(rest, r * l.n_in)?;
        let (yb, rest) = carve(rest, r * l.d)?;
        let (masks, rest) = carve(rest, r * shape.hidden_total())?;
        let (acts, rest) = carve(rest, r * shape.act_total())?;
        let (dout, rest) = carve(rest, r * shape.n_out)?;
        let (undo, scratch) = carve(rest, self.st.cfg.undo_floats())?;
        Ok(Parts {
            params,
            adam_m,
            adam_v,
            grad,
            in_mean,
            in_std,
            out_mean,
            out_std,
            xb,
            yb,
            masks,
            acts,
            dout,
            undo,
            scratch,
        })
    }

    /// Zeroes the gradient and everything after the normalisation (workspace, undo copy,
    /// backward scratch). Training and prediction call it on every exit, so these parts are
    /// all zero between calls and a failed call leaves the arena bit-identical.
    pub(crate) fn clear_work(&mut self) {
        let l = Layout::of(&self.st.cfg);
        if let Some(g) = self.arena.get_mut(3 * l.p..4 * l.p) {
            g.fill(0.0);
        }
        let start = 4 * l.p + 2 * l.n_in + 2 * l.d;
        let end = self.st.cfg.floats_needed();
        if let Some(w) = self.arena.get_mut(start..end) {
            w.fill(0.0);
        }
    }

    /// Copies (`save`) or restores (`!save`) params, Adam moments and normalisation to / from
    /// the undo part.
    pub(crate) fn undo_copy(&mut self, save: bool) -> Result<()> {
        let p = self.parts()?;
        let mut off = 0;
        for part in [
            p.params, p.adam_m, p.adam_v, p.in_mean, p.in_std, p.out_mean, p.out_std,
        ] {
            let n = part.len();
            let u = p.undo.get_mut(off..off + n).ok_or(Error::BufferTooSmall)?;
            if save {
                copy_into(u, part);
            } else {
                copy_into(part, u);
            }
            off += n;
        }
        Ok(())
    }

    /// The network parameters (layout of [`mlp`]), `shape().param_count()` floats.
    pub fn params(&self) -> &[f32] {
        self.arena
            .get(..self.st.cfg.shape().param_count())
            .unwrap_or(&[])
    }

    /// `(mean_in, std_in, mean_out, std_out)`: the normalisation of inputs `[x, u]` and of
    /// targets `δx`.
    pub fn normalisation(&self) -> (&[f32], &[f32], &[f32], &[f32]) {
        let l = Layout::of(&self.st.cfg);
        let base = 4 * l.p;
        // The arena length was checked against the configuration at `init`/`attach`; the
        // empty fallback only keeps this free of a panic path.
        let a = self
            .arena
            .get(base..base + 2 * l.n_in + 2 * l.d)
            .unwrap_or(&[]);
        let (im, rest) = a.split_at_checked(l.n_in).unwrap_or((&[], &[]));
        let (is, rest) = rest.split_at_checked(l.n_in).unwrap_or((&[], &[]));
        let (om, os) = rest.split_at_checked(l.d).unwrap_or((&[], &[]));
        (im, is, om, os)
    }

    /// Loads parameters and normalisation (e.g. a model trained elsewhere, or a hand-built
    /// one). Resets the Adam moments and count.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for wrong lengths; [`Error::NonFinite`] for NaN/∞;
    /// [`Error::InvalidArgument`] for a standard deviation `≤ 0`. The model is unchanged
    /// on error.
    pub fn load(
        &mut self,
        params: &[f32],
        in_mean: &[f32],
        in_std: &[f32],
        out_mean: &[f32],
        out_std: &[f32],
    ) -> Result<()> {
        let l = Layout::of(&self.st.cfg);
        if params.len() != l.p
            || in_mean.len() != l.n_in
            || in_std.len() != l.n_in
            || out_mean.len() != l.d
            || out_std.len() != l.d
        {
            return Err(Error::DimensionMismatch);
        }
        for s in [params, in_mean, in_std, out_mean, out_std] {
            crate::error::ensure_finite(s)?;
        }
        if in_std.iter().chain(out_std).any(|s| *s <= 0.0) {
            return Err(Error::InvalidArgument);
        }
        let p = self.parts()?;
        copy_into(p.params, params);
        copy_into(p.in_mean, in_mean);
        copy_into(p.in_std, in_std);
        copy_into(p.out_mean, out_mean);
        copy_into(p.out_std, out_std);
        p.adam_m.iter_mut().for_each(|v| *v = 0.0);
        p.adam_v.iter_mut().for_each(|v| *v = 0.0);
        self.st.adam_t = 0;
        Ok(())
    }
}

/// Splits the first `n` floats off `s` (arena carving without a panic path).
///
/// # Errors
/// [`Error::BufferTooSmall`] if `s` holds fewer than `n` floats.
pub(crate) fn carve(s: &mut [f32], n: usize) -> Result<(&mut [f32], &mut [f32])> {
    s.split_at_mut_checked(n).ok_or(Error::BufferTooSmall)
}

/// Row `k` of width `w` of the row-major `s` (empty if out of range: the callers validate
/// sizes first, the check only keeps the kernels free of a panic path).
#[inline(always)]
pub(crate) fn row(s: &[f32], k: usize, w: usize) -> &[f32] {
    s.get(k * w..(k + 1) * w).unwrap_or(&[])
}

/// Mutable [`row`].
#[inline(always)]
pub(crate) fn row_mut(s: &mut [f32], k: usize, w: usize) -> &mut [f32] {
    s.get_mut(k * w..(k + 1) * w).unwrap_or(&mut [])
}

/// `dst[i] = src[i]` over the common length (a `copy_from_slice` without its length panic;
/// the callers check the lengths first).
#[inline]
pub(crate) fn copy_into(dst: &mut [f32], src: &[f32]) {
    for (a, b) in dst.iter_mut().zip(src) {
        *a = *b;
    }
}

/// The bounded log-std `log σ` of a raw head output `s` and its derivative `d log σ / ds`.
#[inline]
pub(crate) fn bounded_log_std(s: f32, lo: f32, hi: f32) -> (f32, f32) {
    let s1 = hi - softplus(hi - s);
    let ls = lo + softplus(s1 - lo);
    (ls, sigmoid(hi - s) * sigmoid(s1 - lo))
}

/// Whether an input column of range `range` (`max − min` over the data) and mean `mean`
/// counts as constant: `range ≤ NEGLIGIBLE_SPREAD · max(|mean|, 1)` (module doc).
#[inline]
pub(crate) fn negligible_spread(range: f32, mean: f32) -> bool {
    range <= NEGLIGIBLE_SPREAD * mean.abs().max(1.0)
}

/// Normalised input row `[(x − m)/s, (u − m)/s]`.
#[inline]
pub(crate) fn normalise_into(x: &[f32], u: &[f32], mean: &[f32], std: &[f32], out: &mut [f32]) {
    for (o, ((v, m), s)) in out.iter_mut().zip(x.iter().chain(u).zip(mean).zip(std)) {
        *o = (v - m) / s;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounded_log_std_is_bounded_and_its_derivative_is_right() {
        let (lo, hi) = (-3.0f32, 1.5f32);
        for i in 0..200 {
            let s = -20.0 + 0.2 * i as f32;
            let (ls, d) = bounded_log_std(s, lo, hi);
            // Upper bound up to softplus(lo − hi) (the second clamp adds a little).
            assert!(ls >= lo && ls < hi + softplus(lo - hi) + 1e-6, "{s} {ls}");
            let h = 1e-2;
            let fd =
                (bounded_log_std(s + h, lo, hi).0 - bounded_log_std(s - h, lo, hi).0) / (2.0 * h);
            assert!((fd - d).abs() < 2e-3, "{s}: {fd} vs {d}");
        }
    }

    #[test]
    fn config_validation_and_init() {
        let mut cfg = BnnConfig::with_hidden(5, 2, 32, 2);
        cfg.validate().unwrap();
        cfg.dropout = 1.0;
        assert_eq!(cfg.validate(), Err(Error::InvalidArgument));
        let mut big = BnnConfig::with_hidden(5, 2, mlp::MAX_WIDTH + 1, 2);
        assert_eq!(big.validate(), Err(Error::CapacityExceeded));
        big = BnnConfig::with_hidden(MAX_STATE + 1, 2, 8, 1);
        assert_eq!(BnnState::new(big, 1).err(), Some(Error::CapacityExceeded));
        let cfg = BnnConfig::with_hidden(5, 2, 32, 2);
        let mut st = BnnState::new(cfg, 3).unwrap();
        let mut small = vec![1.0; cfg.floats_needed() - 1];
        assert_eq!(
            Bnn::init(&mut st, &mut small).err(),
            Some(Error::BufferTooSmall)
        );
        assert!(small.iter().all(|v| *v == 1.0));
        let mut arena = vec![0.0; cfg.floats_needed()];
        let b = Bnn::init(&mut st, &mut arena).unwrap();
        let (_, is, _, os) = b.normalisation();
        assert!(is.iter().chain(os).all(|v| *v == 1.0));
        assert!(b.params().iter().any(|v| *v != 0.0));
    }
}
