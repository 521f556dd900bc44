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

    use super::super::dataset::DatasetLayout;
    use super::super::model::NEGLIGIBLE_SPREAD;

    const N: usize = 200;

    /// `N` transitions of `δx₀ = 0.3 sin x₀ + 0.2 u`, `x₀ ∈ [−2, 2]`, `u ∈ [−1, 1]`, with
    /// `x₁ = col1(i)` unchanged by the step (its target is exactly 0).
    fn data(buf: &mut Vec<f32>, col1: impl Fn(usize) -> f32) -> Dataset<'_> {
        let layout = DatasetLayout {
            state_dim: 2,
            action_dim: 1,
            capacity: N,
        };
        buf.resize(layout.floats_needed(), 0.0);
        let mut d = Dataset::new(layout, buf).unwrap();
        let mut r = Rng::from_seed(31);
        for i in 0..N {
            let (x0, u) = (r.uniform_in(-2.0, 2.0), r.uniform_in(-1.0, 1.0));
            let x = [x0, col1(i)];
            let next = [x0 + 0.3 * libm::sinf(x0) + 0.2 * u, x[1]];
            d.push_transition(&x, &[u], &next).unwrap();
        }
        d
    }

    fn config() -> BnnConfig {
        BnnConfig {
            batch: 32,
            max_samples: 8,
            ..BnnConfig::with_hidden(2, 1, 16, 2)
        }
    }

    fn model<'a>(st: &'a mut BnnState, arena: &'a mut Vec<f32>) -> Bnn<'a> {
        *st = BnnState::new(config(), 4).unwrap();
        arena.resize(config().floats_needed(), 0.0);
        Bnn::init(st, arena).unwrap()
    }

    /// The normaliser before the negligible-spread rule: two-pass mean and standard deviation
    /// (divisor `N`, index order) floored at `STD_FLOOR`, for every column.
    fn old_normaliser(data: &Dataset, c: usize) -> (f32, f32) {
        let n = data.len();
        let col = |i: usize| data.row(i).unwrap()[c];
        let mut s = 0.0f32;
        for i in 0..n {
            s += col(i);
        }
        let m = s / n as f32;
        let mut s2 = 0.0f32;
        for i in 0..n {
            s2 += (col(i) - m) * (col(i) - m);
        }
        (m, sqrtf(s2 / n as f32).max(STD_FLOOR))
    }

    /// Predictive mean at `(x, u = 0.4)` with the masks of a fixed stream.
    fn predict(b: &mut Bnn, x: [f32; 2]) -> [f32; 2] {
        let (mut m, mut v) = ([0.0; 2], [0.0; 2]);
        let mut r = Rng::from_seed(5);
        b.predict(&x, &[0.4], 8, &mut r, &mut m, &mut v).unwrap();
        m
    }

    /// Lipschitz bound of the predictive mean of output `j` in input `c` for an input scale
    /// `scale`: `std_out_j · ‖W₁[c, :]‖ · Π_hidden ‖W_l‖_F · ‖W_L[:, j]‖ / (1 − p)^depth / scale`
    /// (ReLU is 1-Lipschitz, a dropout mask is `0` or `1/(1 − p)`, and the prediction averages
    /// samples each within the bound).
    fn lipschitz(b: &Bnn, c: usize, j: usize, scale: f32) -> f64 {
        let cfg = config();
        let shape = cfg.shape();
        let layers = shape.layers();
        let norm =
            |v: &mut dyn Iterator<Item = f32>| v.map(|w| (w as f64).powi(2)).sum::<f64>().sqrt();
        let mut bound = b.normalisation().3[j] as f64 / scale as f64;
        for l in 0..layers {
            let (a, m) = shape.layer_dims(l);
            let (w, _) = mlp::layer_params(&shape, b.params(), l);
            bound *= if l == 0 {
                norm(&mut w[c * m..(c + 1) * m].iter().copied())
            } else if l + 1 == layers {
                norm(&mut (0..a).map(|i| w[i * m + j]))
            } else {
                norm(&mut w.iter().copied())
            };
        }
        bound / (1.0 - cfg.dropout as f64).powi(cfg.depth as i32)
    }

    /// A model trained on data whose input `x₁` is constant: the normaliser leaves `x₁`
    /// unscaled, so a move `δ` of `x₁` (a rollout leaving the data) changes the prediction by
    /// at most the Lipschitz bound of a unit-scale input, computed from the weights, which is
    /// of the order of the bound of the ordinary input `x₀`. The same weights with the old
    /// normaliser (`std = STD_FLOOR`) exceed that bound by orders of magnitude, so this test
    /// fails on the old behaviour.
    #[test]
    fn a_constant_input_is_left_unscaled_and_a_move_of_it_stays_bounded() {
        for c1 in [0.0f32, 3.5, -120.25] {
            let mut buf = Vec::new();
            let d = data(&mut buf, |_| c1);
            let (mut st, mut arena) = (BnnState::new(config(), 4).unwrap(), Vec::new());
            let mut b = model(&mut st, &mut arena);
            b.train(&d, 300).unwrap();
            let (im, is, om, os) = b.normalisation();
            assert_eq!((im[1].to_bits(), is[1]), (c1.to_bits(), 1.0));
            // The constant's target (δx₁ = 0) keeps the floored scale; x₀ and u are scaled.
            assert_eq!((om[1], os[1]), (0.0, STD_FLOOR));
            assert_eq!((im[0], is[0]), old_normaliser(&d, 0));
            let (im, is, om, os) = (im.to_vec(), is.to_vec(), om.to_vec(), os.to_vec());
            let delta = 0.5;
            let m0 = predict(&mut b, [0.3, c1]);
            let m1 = predict(&mut b, [0.3, c1 + delta]);
            for j in 0..2 {
                let bound = lipschitz(&b, 1, j, 1.0) * delta as f64;
                let change = (m1[j] - m0[j]).abs() as f64;
                assert!(
                    change <= bound * 1.001 + 1e-6,
                    "c {c1} output {j}: {change} > {bound}"
                );
            }
            // The bound is that of an ordinary input: x₀ (std ≈ 1.15) has one of the same
            // order, where the old factor 1/STD_FLOOR would put the constant's 10⁶ above it.
            let b_x0 = lipschitz(&b, 0, 0, is[0]);
            let b_x1 = lipschitz(&b, 1, 0, 1.0);
            assert!(b_x1 < 100.0 * b_x0 && b_x0 < 100.0 * b_x1, "{b_x0} {b_x1}");
            // The old normaliser on the same weights: x₁'s move enters multiplied by 10⁶.
            let params = b.params().to_vec();
            let mut old_is = is.clone();
            old_is[1] = STD_FLOOR;
            b.load(&params, &im, &old_is, &om, &os).unwrap();
            let o0 = predict(&mut b, [0.3, c1]);
            let o1 = predict(&mut b, [0.3, c1 + delta]);
            let bound = lipschitz(&b, 1, 0, 1.0) * delta as f64;
            let change = (o1[0] - o0[0]).abs() as f64;
            println!("x1 = {c1}: new change {:.3e}, bound {bound:.3e} (x0's {:.3e}), old change {change:.3e}", (m1[0] - m0[0]).abs(), b_x0 * delta as f64);
            assert!(change > 1e3 * bound, "old normaliser: {change} vs {bound}");
        }
    }

    /// The fitted model does not depend on the constant's value: `x₁ = 0` and `x₁ = 3.5`
    /// (exact in f32, so the centred column is exactly 0 in both) give the same weights.
    #[test]
    fn a_centred_constant_input_does_not_change_the_fit() {
        let mut weights = Vec::new();
        for c1 in [0.0f32, 3.5] {
            let mut buf = Vec::new();
            let d = data(&mut buf, |_| c1);
            let (mut st, mut arena) = (BnnState::new(config(), 4).unwrap(), Vec::new());
            let mut b = model(&mut st, &mut arena);
            b.train(&d, 50).unwrap();
            weights.push(b.params().iter().map(|w| w.to_bits()).collect::<Vec<_>>());
        }
        assert_eq!(weights[0], weights[1]);
    }

    /// Data with no constant input column are scaled exactly as before the rule (bits of the
    /// old two-pass normaliser), including a column of small but not negligible spread
    /// (range 0.05 around 1000: above 1e-5 · 1000); a column of range at the threshold counts
    /// as constant, and targets keep the floored standard deviation.
    #[test]
    fn non_constant_columns_are_scaled_as_before_and_the_threshold_is_the_documented_one() {
        let cases: [(f32, f32, bool); 4] = [
            (1000.0, 0.05, false),
            (0.0, 2.0 * NEGLIGIBLE_SPREAD, false),
            (0.0, NEGLIGIBLE_SPREAD, true),
            (1000.0, 0.007_812_5, true), // 2⁻⁷ ≤ 1e-5 · 1000
        ];
        for (centre, range, negligible) in cases {
            let mut buf = Vec::new();
            let d = data(&mut buf, |i| centre + if i % 2 == 0 { range } else { 0.0 });
            let (mut st, mut arena) = (BnnState::new(config(), 4).unwrap(), Vec::new());
            let mut b = model(&mut st, &mut arena);
            b.fit_normalisation(&d).unwrap();
            let (im, is, om, os) = b.normalisation();
            for c in 0..3 {
                let (m, sd) = old_normaliser(&d, c);
                assert_eq!(im[c].to_bits(), m.to_bits(), "column {c}");
                let want = if c == 1 && negligible { 1.0 } else { sd };
                assert_eq!(
                    is[c].to_bits(),
                    want.to_bits(),
                    "{centre} {range} column {c}"
                );
            }
            for j in 0..2 {
                let (m, sd) = old_normaliser(&d, 3 + j);
                assert_eq!(
                    (om[j].to_bits(), os[j].to_bits()),
                    (m.to_bits(), sd.to_bits())
                );
            }
        }
        // A fixed case, independent of the helper: x₀ ∈ {1, 3} and u ∈ {0, 2} have mean 2 and 1
        // and std 1; x₁ = 7 is constant; both targets are constant.
        let layout = DatasetLayout {
            state_dim: 2,
            action_dim: 1,
            capacity: 2,
        };
        let mut buf = vec![0.0; layout.floats_needed()];
        let mut d = Dataset::new(layout, &mut buf).unwrap();
        d.push_transition(&[1.0, 7.0], &[0.0], &[1.5, 7.0]).unwrap();
        d.push_transition(&[3.0, 7.0], &[2.0], &[3.5, 7.0]).unwrap();
        let (mut st, mut arena) = (BnnState::new(config(), 4).unwrap(), Vec::new());
        let mut b = model(&mut st, &mut arena);
        b.fit_normalisation(&d).unwrap();
        let (im, is, om, os) = b.normalisation();
        assert_eq!((im, is), (&[2.0, 7.0, 1.0][..], &[1.0, 1.0, 1.0][..]));
        assert_eq!((om, os), (&[0.5, 0.0][..], &[STD_FLOOR, STD_FLOOR][..]));
    }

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
