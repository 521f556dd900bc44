//! Training of the dynamics model (thesis eq. 4.3, `L(θ) = −L_D(θ) + KL(q(θ) ‖ p(θ))`), in the
//! form of Gal & Ghahramani's MC-dropout objective used by the anchors: the mean Gaussian
//! negative log-likelihood of a mini-batch (one dropout mask per row) plus the dropout weight
//! penalty divided by the number of data `N`,
//!
//! `L = 1/B Σ_k Σ_d [½ ((δ̃_kd − μ_kd)/σ_kd)² + ln σ_kd + ½ ln 2π]
//!      + λ/N Σ_l [(1 − p_l)/2 ‖W_l‖² + ½ ‖b_l‖²]`
//!
//! in normalised units. Minimised by mini-batch Adam (β₁ 0.9, β₂ 0.999, ε 1e-8) for a bounded
//! number of steps; mini-batch rows (with replacement) and masks come from the model's
//! `BNN_TRAIN` stream, so the result is a function of the seed and the data only.

use super::dataset::Dataset;
use super::mlp;
use super::model::{
    bounded_log_std, negligible_spread, normalise_into, row, row_mut, Bnn, STD_FLOOR,
};
use crate::{Error, Result};
use libm::{expf, powf, sqrtf};

/// Most Adam steps one [`Bnn::train`] call may take.
pub const MAX_TRAIN_STEPS: usize = 1 << 24;

const HALF_LN_2PI: f32 = 0.918_938_5;
const BETA1: f32 = 0.9;
const BETA2: f32 = 0.999;
const ADAM_EPS: f32 = 1e-8;

impl Bnn<'_> {
    fn check_data(&self, data: &Dataset) -> Result<()> {
        let l = data.layout();
        if l.state_dim != self.st.cfg.state_dim || l.action_dim != self.st.cfg.action_dim {
            return Err(Error::DimensionMismatch);
        }
        if data.is_empty() {
            return Err(Error::Empty);
        }
        Ok(())
    }

    /// Sets the input and target normalisation from `data`: per dimension the mean and the
    /// standard deviation (centred two-pass, divisor `N`). A target's standard deviation is
    /// floored at [`STD_FLOOR`]; an input whose spread is negligible
    /// ([`negligible_spread`]) keeps its mean and gets scale 1 (see the module doc of
    /// [`super::model`]).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] if the dataset's dimensions differ from the model's;
    /// [`Error::Empty`] if it holds no transition. The model is unchanged on error.
    pub fn fit_normalisation(&mut self, data: &Dataset) -> Result<()> {
        self.check_data(data)?;
        let n = data.len();
        let p = self.parts()?;
        // Columns 0..D+U of a row are the inputs, D+U.. the targets.
        let n_in = p.in_mean.len();
        let means = p.in_mean.iter_mut().chain(p.out_mean.iter_mut());
        let stds = p.in_std.iter_mut().chain(p.out_std.iter_mut());
        for (c, (m, sd)) in means.zip(stds).enumerate() {
            let col = |i: usize| data.row(i).and_then(|r| r.get(c)).copied().unwrap_or(0.0);
            let (mut s, mut lo, mut hi) = (0.0f32, col(0), col(0));
            for i in 0..n {
                let v = col(i);
                s += v;
                lo = lo.min(v);
                hi = hi.max(v);
            }
            let mean = s / n as f32;
            let mut s2 = 0.0f32;
            for i in 0..n {
                let e = col(i) - mean;
                s2 += e * e;
            }
            *m = mean;
            *sd = if c < n_in && negligible_spread(hi - lo, mean) {
                1.0
            } else {
                sqrtf(s2 / n as f32).max(STD_FLOOR)
            };
        }
        Ok(())
    }

    /// The objective `L` of the first `rows` workspace rows (inputs `xb`, targets `yb`,
    /// masks), with `n_data` the `N` of the penalty; if `with_grad`, also `∂L/∂θ` into the
    /// gradient buffer. Sizes are the configuration's (validated at construction).
    pub(crate) fn batch_objective(
        &mut self,
        rows: usize,
        n_data: usize,
        with_grad: bool,
    ) -> Result<f32> {
        let cfg = self.st.cfg;
        let shape = cfg.shape();
        let d = cfg.state_dim;
        let ht = shape.hidden_total();
        let p = self.parts()?;
        let short = Error::BufferTooSmall;
        let acts = p.acts.get_mut(..rows * shape.act_total()).ok_or(short)?;
        let xb = p.xb.get(..rows * shape.n_in).ok_or(short)?;
        let yb = p.yb.get(..rows * d).ok_or(short)?;
        let masks = p.masks.get(..rows * ht).ok_or(short)?;
        let dout = p.dout.get_mut(..rows * shape.n_out).ok_or(short)?;
        mlp::forward(&shape, p.params, xb, rows, Some(masks), acts)?;
        let out = mlp::output(&shape, acts, rows);
        let inv_b = 1.0 / rows as f32;
        let mut nll = 0.0f32;
        for k in 0..rows {
            let (o_mu, o_s) = row(out, k, 2 * d).split_at_checked(d).unwrap_or((&[], &[]));
            let g = row_mut(dout, k, 2 * d);
            let (g_mu, g_s) = g.split_at_mut_checked(d).unwrap_or((&mut [], &mut []));
            let heads = o_mu.iter().zip(o_s).zip(row(yb, k, d));
            for (((mu, s), yv), (gm, gs)) in heads.zip(g_mu.iter_mut().zip(g_s)) {
                let (ls, dls) = bounded_log_std(*s, cfg.log_std_min, cfg.log_std_max);
                let inv_s = expf(-ls);
                let z = (yv - mu) * inv_s;
                nll += 0.5 * z * z + ls + HALF_LN_2PI;
                *gm = -z * inv_s * inv_b;
                *gs = (1.0 - z * z) * dls * inv_b;
            }
        }
        let coef = cfg.weight_decay / n_data as f32;
        let mut pen = 0.0f32;
        for l in 0..shape.layers() {
            let keep = if l == 0 { 1.0 } else { 1.0 - cfg.dropout };
            let (w, bias) = mlp::layer_params(&shape, p.params, l);
            pen += 0.5 * keep * crate::math::kernel::dot(w, w)
                + 0.5 * crate::math::kernel::dot(bias, bias);
        }
        let loss = nll * inv_b + coef * pen;
        if with_grad {
            p.grad.iter_mut().for_each(|g| *g = 0.0);
            mlp::backward(
                &shape,
                p.params,
                xb,
                rows,
                Some(masks),
                acts,
                dout,
                p.grad,
                None,
                p.scratch,
                None,
            )?;
            let mut g_rest = &mut p.grad[..];
            for l in 0..shape.layers() {
                let (a, b) = shape.layer_dims(l);
                let keep = if l == 0 { 1.0 } else { 1.0 - cfg.dropout };
                let (w, bias) = mlp::layer_params(&shape, p.params, l);
                let (gw, r) = g_rest.split_at_mut_checked(a * b).ok_or(short)?;
                let (gb, r) = r.split_at_mut_checked(b).ok_or(short)?;
                g_rest = r;
                for (g, w) in gw.iter_mut().zip(w) {
                    *g += coef * keep * w;
                }
                for (g, w) in gb.iter_mut().zip(bias) {
                    *g += coef * w;
                }
            }
        }
        Ok(loss)
    }

    /// Trains for `steps` Adam steps on mini-batches of `data` and returns the objective of
    /// the last mini-batch (before its update).
    ///
    /// First refits the normalisation to `data` ([`Bnn::fit_normalisation`]), so weights and
    /// normalisation always describe the same data. Each step draws `batch` rows with
    /// replacement and one dropout mask per row from the `BNN_TRAIN` stream. Bounded work:
    /// `steps · batch` forward/backward rows.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`], [`Error::Empty`] as [`Bnn::fit_normalisation`];
    /// [`Error::InvalidArgument`] if `steps == 0` or `steps > MAX_TRAIN_STEPS`;
    /// [`Error::NonFinite`] if an objective, a gradient or an updated parameter becomes
    /// non-finite. The model is bit-identical to before on every error: the parameters, Adam
    /// moments and normalisation are copied to the arena's undo part first and restored on
    /// failure, the scalar state (Adam count, training stream) is restored, and the
    /// workspace is zeroed on every exit (as between calls).
    pub fn train(&mut self, data: &Dataset, steps: usize) -> Result<f32> {
        self.check_data(data)?;
        if steps == 0 || steps > MAX_TRAIN_STEPS {
            return Err(Error::InvalidArgument);
        }
        let before = self.st.clone();
        // Fails only if the arena cannot be carved, before anything is written.
        self.undo_copy(true)?;
        let r = self.train_steps(data, steps);
        if r.is_err() {
            self.undo_copy(false)?;
            *self.st = before;
        }
        self.clear_work();
        r
    }

    fn train_steps(&mut self, data: &Dataset, steps: usize) -> Result<f32> {
        self.fit_normalisation(data)?;
        let cfg = self.st.cfg;
        let shape = cfg.shape();
        let (d, n_in) = (cfg.state_dim, shape.n_in);
        let rows = cfg.batch;
        let n = data.len();
        let mut last = 0.0f32;
        for _ in 0..steps {
            let mut rng = self.st.train_rng.clone();
            {
                let p = self.parts()?;
                for k in 0..rows {
                    let i = rng.below(n as u32) as usize;
                    let Some(r) = data.row(i) else {
                        return Err(Error::Empty);
                    };
                    // A row is `[x, u, δx]`: inputs `..n_in`, targets `n_in..`.
                    let (inp, target) = r.split_at_checked(n_in).ok_or(Error::DimensionMismatch)?;
                    normalise_into(inp, &[], p.in_mean, p.in_std, row_mut(p.xb, k, n_in));
                    let norm = p.out_mean.iter().zip(&*p.out_std);
                    for ((y, t), (m, s)) in row_mut(p.yb, k, d).iter_mut().zip(target).zip(norm) {
                        *y = (t - m) / s;
                    }
                }
                mlp::draw_masks(
                    &mut rng,
                    cfg.dropout,
                    p.masks
                        .get_mut(..rows * shape.hidden_total())
                        .ok_or(Error::BufferTooSmall)?,
                )?;
            }
            let loss = self.batch_objective(rows, n, true)?;
            self.st.train_rng = rng;
            let t = self.st.adam_t.saturating_add(1);
            let p = self.parts()?;
            if !loss.is_finite() || !p.grad.iter().all(|g| g.is_finite()) {
                return Err(Error::NonFinite);
            }
            last = loss;
            let c1 = 1.0 / (1.0 - powf(BETA1, t as f32));
            let c2 = 1.0 / (1.0 - powf(BETA2, t as f32));
            let lr = cfg.learning_rate;
            for (((w, m), v), g) in p
                .params
                .iter_mut()
                .zip(p.adam_m.iter_mut())
                .zip(p.adam_v.iter_mut())
                .zip(p.grad.iter())
            {
                *m = BETA1 * *m + (1.0 - BETA1) * g;
                *v = BETA2 * *v + (1.0 - BETA2) * g * g;
                *w -= lr * (*m * c1) / (sqrtf(*v * c2) + ADAM_EPS);
            }
            if !p.params.iter().all(|w| w.is_finite()) {
                return Err(Error::NonFinite);
            }
            self.st.adam_t = t;
        }
        Ok(last)
    }
}

#[cfg(test)]
mod tests {
    use super::super::model::{BnnConfig, BnnState};
    use super::*;
    use crate::rng::Rng;

    /// ∂L/∂θ of the full objective (NLL head + penalty) against central differences.
    #[test]
    fn objective_gradient_matches_finite_differences() {
        let mut cfg = BnnConfig::with_hidden(2, 1, 6, 2);
        cfg.batch = 5;
        cfg.max_samples = 5;
        cfg.weight_decay = 3.0;
        cfg.log_std_min = -2.0;
        cfg.log_std_max = 1.0;
        let mut st = BnnState::new(cfg, 4).unwrap();
        let mut arena = vec![0.0; cfg.floats_needed()];
        let mut b = Bnn::init(&mut st, &mut arena).unwrap();
        let mut r = Rng::from_seed(8);
        {
            let p = b.parts().unwrap();
            r.fill_normal(&mut p.xb[..15]);
            r.fill_normal(&mut p.yb[..10]);
            mlp::draw_masks(&mut r, 0.1, &mut p.masks[..5 * 12]).unwrap();
        }
        let n_data = 7;
        b.batch_objective(5, n_data, true).unwrap();
        let grad = b.parts().unwrap().grad.to_vec();
        let np = cfg.shape().param_count();
        let h = 2e-3f32;
        for i in 0..np {
            let w0 = b.parts().unwrap().params[i];
            b.parts().unwrap().params[i] = w0 + h;
            let up = b.batch_objective(5, n_data, false).unwrap() as f64;
            b.parts().unwrap().params[i] = w0 - h;
            let dn = b.batch_objective(5, n_data, false).unwrap() as f64;
            b.parts().unwrap().params[i] = w0;
            let fd = (up - dn) / (2.0 * h as f64);
            assert!(
                (fd - grad[i] as f64).abs() <= 3e-3 * (1.0 + fd.abs()),
                "param {i}: fd {fd} vs {}",
                grad[i]
            );
        }
    }
}
