//! One-step prediction of the dynamics model by Monte-Carlo dropout (thesis eq. 2.14,
//! `p(y) = ∫ p(y | f_w, x) q(w) dw`, with `S` dropout samples of `q`).
//!
//! Each sample `s` gives a Gaussian `N(μ_s, σ_s²)` over `δx` (denormalised); the predictive
//! distribution is their equal-weight mixture, reported by its mean and per-dimension variance
//! (law of total variance): `μ = 1/S Σ μ_s`, `var = 1/S Σ σ_s² + 1/S Σ (μ_s − μ)²` — the
//! aleatoric and the epistemic part.

use super::mlp;
use super::model::{bounded_log_std, normalise_into, row, Bnn};
use crate::error::ensure_finite;
use crate::rng::Rng;
use crate::{Error, Result};
use libm::expf;

impl Bnn<'_> {
    /// Predictive mean and variance of `δx = x_{t+1} − x_t` at `(x, u)` from `samples` dropout
    /// masks drawn from `rng` (units of the state, variances in units²). `samples = 1` is one
    /// draw of the network.
    ///
    /// Only the workspace part of the arena is written; parameters and normalisation are
    /// untouched.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for wrong lengths of `x` (`D`), `u` (`U`), `mean`, `var`
    /// (`D`); [`Error::NonFinite`] for NaN/∞ inputs; [`Error::InvalidArgument`] if
    /// `samples == 0`; [`Error::CapacityExceeded`] if `samples > max_samples`. Nothing is
    /// written and nothing drawn then. [`Error::NonFinite`] if a mean or variance overflows
    /// (finite inputs far outside the data's scale): `mean`/`var` then hold garbage and
    /// `rng` has advanced, so callers that promise atomicity (the C layer) predict into
    /// copies. The workspace is zeroed on every exit (it is all zero between calls).
    pub fn predict(
        &mut self,
        x: &[f32],
        u: &[f32],
        samples: usize,
        rng: &mut Rng,
        mean: &mut [f32],
        var: &mut [f32],
    ) -> Result<()> {
        let r = self.predict_into(x, u, samples, rng, mean, var);
        self.clear_work();
        r?;
        if !mean.iter().chain(var.iter()).all(|v| v.is_finite()) {
            return Err(Error::NonFinite);
        }
        Ok(())
    }

    fn predict_into(
        &mut self,
        x: &[f32],
        u: &[f32],
        samples: usize,
        rng: &mut Rng,
        mean: &mut [f32],
        var: &mut [f32],
    ) -> Result<()> {
        let cfg = self.st.cfg;
        let d = cfg.state_dim;
        if x.len() != d || u.len() != cfg.action_dim || mean.len() != d || var.len() != d {
            return Err(Error::DimensionMismatch);
        }
        ensure_finite(x)?;
        ensure_finite(u)?;
        if samples == 0 {
            return Err(Error::InvalidArgument);
        }
        if samples > cfg.max_samples {
            return Err(Error::CapacityExceeded);
        }
        let shape = cfg.shape();
        let n_in = shape.n_in;
        let p = self.parts()?;
        let short = Error::BufferTooSmall;
        let xb = p.xb.get_mut(..samples * n_in).ok_or(short)?;
        for xr in xb.chunks_exact_mut(n_in.max(1)) {
            normalise_into(x, u, p.in_mean, p.in_std, xr);
        }
        let masks = p
            .masks
            .get_mut(..samples * shape.hidden_total())
            .ok_or(short)?;
        let acts = p.acts.get_mut(..samples * shape.act_total()).ok_or(short)?;
        mlp::draw_masks(rng, cfg.dropout, masks)?;
        mlp::forward(&shape, p.params, xb, samples, Some(masks), acts)?;
        let out = mlp::output(&shape, acts, samples);
        let inv = 1.0 / samples as f32;
        let outs = mean.iter_mut().zip(var.iter_mut());
        for (j, ((mo, vo), (om, os))) in outs.zip(p.out_mean.iter().zip(&*p.out_std)).enumerate() {
            let (om, os) = (*om, *os);
            let mu = |o: &[f32]| o.get(j).copied().unwrap_or(0.0);
            let mut m = 0.0f32;
            for k in 0..samples {
                m += om + os * mu(row(out, k, 2 * d));
            }
            m *= inv;
            let mut v = 0.0f32;
            for k in 0..samples {
                let o = row(out, k, 2 * d);
                let e = om + os * mu(o) - m;
                let raw = o.get(d + j).copied().unwrap_or(0.0);
                let (ls, _) = bounded_log_std(raw, cfg.log_std_min, cfg.log_std_max);
                let s = os * expf(ls);
                v += e * e + s * s;
            }
            *mo = m;
            *vo = v * inv;
        }
        Ok(())
    }
}
