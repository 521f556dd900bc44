//! One-step prediction of the dynamics model by Monte-Carlo dropout (thesis eq. 2.14,
//! `p(y) = ∫ p(y | f_w, x) q(w) dw`, with `S` dropout samples of `q`).
//!
//! Each sample `s` gives a Gaussian `N(μ_s, σ_s²)` over `δx` (denormalised); the predictive
//! distribution is their equal-weight mixture, reported by its mean and per-dimension variance
//! (law of total variance): `μ = 1/S Σ μ_s`, `var = 1/S Σ σ_s² + 1/S Σ (μ_s − μ)²` — the
//! aleatoric and the epistemic part.

use super::mlp;
use super::model::{bounded_log_std, normalise_into, Bnn};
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
    /// written and nothing drawn then.
    pub fn predict(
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
        let p = self.parts();
        for k in 0..samples {
            normalise_into(
                x,
                u,
                p.in_mean,
                p.in_std,
                &mut p.xb[k * n_in..(k + 1) * n_in],
            );
        }
        let masks = &mut p.masks[..samples * shape.hidden_total()];
        mlp::draw_masks(rng, cfg.dropout, masks)?;
        let acts = &mut p.acts[..samples * shape.act_total()];
        mlp::forward(
            &shape,
            p.params,
            &p.xb[..samples * n_in],
            samples,
            Some(masks),
            acts,
        )?;
        let out = mlp::output(&shape, acts, samples);
        let inv = 1.0 / samples as f32;
        for j in 0..d {
            let (om, os) = (p.out_mean[j], p.out_std[j]);
            let mut m = 0.0f32;
            for k in 0..samples {
                m += om + os * out[k * 2 * d + j];
            }
            m *= inv;
            let mut v = 0.0f32;
            for k in 0..samples {
                let e = om + os * out[k * 2 * d + j] - m;
                let (ls, _) =
                    bounded_log_std(out[k * 2 * d + d + j], cfg.log_std_min, cfg.log_std_max);
                let s = os * expf(ls);
                v += e * e + s * s;
            }
            mean[j] = m;
            var[j] = v * inv;
        }
        Ok(())
    }
}
