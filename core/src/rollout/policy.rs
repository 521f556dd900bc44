//! The policy `π_θ(x)` evaluated on every particle (thesis Algorithm 2, "Evaluate policy"): an
//! MLP ([`crate::bnn::mlp`], ReLU hidden layers, optional dropout masks = the policy noise
//! `z_θ`) whose raw outputs are squashed into the action box by
//! `u = (hi + lo)/2 + (hi − lo)/2 · tanh(r)` (the anchors' tanh saturation).

use crate::bnn::mlp::{self, MlpShape};
use crate::error::ensure_finite;
use crate::{Error, Result};
use libm::tanhf;

/// A policy network borrowed from the caller: shape `D → hidden… → U`, parameters in the
/// [`mlp`] layout, action bounds `lo < hi` per action dimension (units of the action, e.g.
/// m/s² and rad).
#[derive(Clone, Copy, Debug)]
pub struct Policy<'p> {
    shape: MlpShape,
    params: &'p [f32],
    low: &'p [f32],
    high: &'p [f32],
}

impl<'p> Policy<'p> {
    /// Checks and wraps a policy network.
    ///
    /// # Errors
    /// [`MlpShape::validate`]'s errors; [`Error::DimensionMismatch`] unless
    /// `params.len() == shape.param_count()` and both bounds have `shape.n_out` entries;
    /// [`Error::NonFinite`] for NaN/∞ parameters or bounds; [`Error::InvalidArgument`] unless
    /// `low[i] < high[i]`.
    pub fn new(
        shape: MlpShape,
        params: &'p [f32],
        low: &'p [f32],
        high: &'p [f32],
    ) -> Result<Self> {
        shape.validate()?;
        if params.len() != shape.param_count()
            || low.len() != shape.n_out
            || high.len() != shape.n_out
        {
            return Err(Error::DimensionMismatch);
        }
        ensure_finite(params)?;
        ensure_finite(low)?;
        ensure_finite(high)?;
        if low.iter().zip(high).any(|(l, h)| l >= h) {
            return Err(Error::InvalidArgument);
        }
        Ok(Policy {
            shape,
            params,
            low,
            high,
        })
    }

    /// The network shape.
    pub fn shape(&self) -> &MlpShape {
        &self.shape
    }

    /// The network parameters (layout of [`mlp`]).
    pub fn params(&self) -> &'p [f32] {
        self.params
    }

    /// The action bounds `(lo, hi)`, `U` floats each (units of the action).
    pub fn bounds(&self) -> (&'p [f32], &'p [f32]) {
        (self.low, self.high)
    }

    /// Adjoint of [`Policy::act`] for the same `x`, `masks` and `acts` (thesis section 4.4,
    /// the policy's part of the gradient by backpropagation through time): given
    /// `d_u = ∂J/∂u` (`rows × U`), **adds** `∂J/∂θ` to `grad` (layout of the parameters) and
    /// writes `∂J/∂x` to `d_x` (`rows × D`). Through the squashing,
    /// `∂u/∂r = (hi − lo)/2 · (1 − tanh² r)`. `d_raw` is scratch of `rows × U` floats and
    /// `scratch` of [`mlp::backward_scratch`] floats; `packed`, if given, the policy's
    /// weights packed by [`mlp::PackedWeights::pack`] (the same bits, faster input gradients).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for wrong lengths (nothing written then).
    #[allow(clippy::too_many_arguments)]
    pub fn backward(
        &self,
        x: &[f32],
        rows: usize,
        masks: Option<&[f32]>,
        acts: &[f32],
        d_u: &[f32],
        d_raw: &mut [f32],
        grad: &mut [f32],
        d_x: &mut [f32],
        scratch: &mut [f32],
        packed: Option<&mlp::PackedWeights>,
    ) -> Result<()> {
        let n_out = self.shape.n_out;
        if rows.checked_mul(n_out) != Some(d_u.len()) || d_raw.len() != d_u.len() {
            return Err(Error::DimensionMismatch);
        }
        let raw = mlp::output(&self.shape, acts, rows);
        if raw.len() != d_u.len() {
            return Err(Error::DimensionMismatch);
        }
        let no = n_out.max(1);
        for ((dr, du), rr) in d_raw
            .chunks_exact_mut(no)
            .zip(d_u.chunks_exact(no))
            .zip(raw.chunks_exact(no))
        {
            for (((o, g), r), (lo, hi)) in dr
                .iter_mut()
                .zip(du)
                .zip(rr)
                .zip(self.low.iter().zip(self.high))
            {
                let t = tanhf(*r);
                *o = g * (0.5 * (hi - lo)) * (1.0 - t * t);
            }
        }
        mlp::backward(
            &self.shape,
            self.params,
            x,
            rows,
            masks,
            acts,
            d_raw,
            grad,
            Some(d_x),
            scratch,
            packed,
        )
    }

    /// Actions `u = (hi + lo)/2 + (hi − lo)/2 · tanh(r)`, kept in `[lo, hi]` against rounding
    /// (`rows × U`), for states `x` (`rows × D`) with per-row dropout `masks`
    /// (`rows × hidden_total`, or `None` for the deterministic network); `acts` is scratch of
    /// `rows × act_total` floats.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for wrong lengths (nothing written to `u` then).
    pub fn act(
        &self,
        x: &[f32],
        rows: usize,
        masks: Option<&[f32]>,
        acts: &mut [f32],
        u: &mut [f32],
    ) -> Result<()> {
        let n_out = self.shape.n_out;
        if rows.checked_mul(n_out) != Some(u.len()) {
            return Err(Error::DimensionMismatch);
        }
        mlp::forward(&self.shape, self.params, x, rows, masks, acts)?;
        let raw = mlp::output(&self.shape, acts, rows);
        let no = n_out.max(1);
        for (ur, rr) in u.chunks_exact_mut(no).zip(raw.chunks_exact(no)) {
            for ((uv, r), (lo, hi)) in ur.iter_mut().zip(rr).zip(self.low.iter().zip(self.high)) {
                // Kept inside the box against rounding: with bounds of very different
                // magnitudes (lo = −1, hi = 1e−8) the formula alone can leave it. Written
                // with comparisons, so a NaN (an overflowed network) stays NaN for the
                // callers' finiteness checks (`f32::max` would turn it into `lo`).
                let v = 0.5 * (hi + lo) + 0.5 * (hi - lo) * tanhf(*r);
                *uv = if v < *lo {
                    *lo
                } else if v > *hi {
                    *hi
                } else {
                    v
                };
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A one-input affine policy `r = w x` against the closed form of the squashing, and the
    /// box kept against rounding for bounds of very different magnitudes.
    #[test]
    fn squashing_is_the_closed_form_and_stays_in_the_box() {
        let shape = MlpShape::new(1, &[], 1);
        let params = [0.5f32, 0.0]; // weight, bias
        let (lo, hi) = ([-3.0f32], [2.0f32]);
        let p = Policy::new(shape, &params, &lo, &hi).unwrap();
        let mut acts = [0.0f32; 1];
        for x in [-4.0f32, -0.5, 0.0, 1.0, 3.0] {
            let mut u = [0.0f32];
            p.act(&[x], 1, None, &mut acts, &mut u).unwrap();
            let want = -0.5 + 2.5 * (0.5 * f64::from(x)).tanh();
            assert!((f64::from(u[0]) - want).abs() < 1e-6, "x = {x}");
        }
        let (lo, hi) = ([-1.0f32], [1e-8f32]);
        let p = Policy::new(shape, &params, &lo, &hi).unwrap();
        let mut u = [0.0f32];
        p.act(&[100.0], 1, None, &mut acts, &mut u).unwrap();
        // Unclamped, 0.5·(hi + lo) + 0.5·(hi − lo)·1 rounds to 0 > hi.
        assert_eq!(0.5 * (hi[0] + lo[0]) + 0.5 * (hi[0] - lo[0]), 0.0);
        assert!(u[0] <= hi[0] && u[0] >= lo[0]);
    }
}
