//! Policy optimisation of thesis Algorithm 3 (section 4.4, HMD18): with the rollout's random
//! numbers fixed (PEGASUS), repeat a bounded number of times — run the particle rollout
//! under the current policy (taped), evaluate the imitation cost eq. 4.9, compute
//! `∇_θ J` by backpropagation through time ([`crate::rollout::tape`]), clip it to a global
//! L2 norm `ε` ("if ‖∇J‖ > ε then ∇J ← ε ∇J/‖∇J‖"), and take an Adam step.

use crate::bnn::mlp::MlpShape;
use crate::bnn::model::carve;
use crate::bnn::Bnn;
use crate::error::ensure_finite;
use crate::imitation::cost::TrajectoryCost;
use crate::imitation::reward_cost::RewardCost;
use crate::rollout::tape::Tape;
use crate::rollout::{InputScale, Policy, Rollout};
use crate::{Error, Result};
use libm::{powf, sqrtf};

/// Most optimisation iterations of one [`PolicyOptimiser::run`].
pub const MAX_ITERATIONS: usize = 1 << 20;

/// Adam's hyper-parameters and the clipping norm (anchors: learning rate 1e-3, clip 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdamConfig {
    /// Step size (> 0).
    pub learning_rate: f32,
    /// First-moment decay `β1 ∈ [0, 1)` (0.9).
    pub beta1: f32,
    /// Second-moment decay `β2 ∈ [0, 1)` (0.999).
    pub beta2: f32,
    /// Denominator offset `> 0` (1e-8).
    pub epsilon: f32,
    /// Global L2 norm the gradient is clipped to (`> 0`; `f32::INFINITY` for none).
    pub clip: f32,
}

impl AdamConfig {
    /// The anchors' policy optimiser: learning rate 1e-3, β = (0.9, 0.999), ε 1e-8, clip 1.
    pub const DEFAULT: AdamConfig = AdamConfig {
        learning_rate: 1e-3,
        beta1: 0.9,
        beta2: 0.999,
        epsilon: 1e-8,
        clip: 1.0,
    };

    /// # Errors
    /// [`Error::InvalidArgument`] for values outside their ranges.
    pub fn validate(&self) -> Result<()> {
        let ok = self.learning_rate.is_finite()
            && self.learning_rate > 0.0
            && (0.0..1.0).contains(&self.beta1)
            && (0.0..1.0).contains(&self.beta2)
            && self.epsilon.is_finite()
            && self.epsilon > 0.0
            && self.clip > 0.0;
        if ok {
            Ok(())
        } else {
            Err(Error::InvalidArgument)
        }
    }
}

/// Adam (Kingma & Ba) over caller storage for its moments, with global-norm clipping.
#[derive(Debug)]
pub struct Adam<'a> {
    cfg: AdamConfig,
    t: u32,
    m: &'a mut [f32],
    v: &'a mut [f32],
}

impl<'a> Adam<'a> {
    /// Adam for `m.len()` parameters; the moments are zeroed.
    ///
    /// # Errors
    /// [`AdamConfig::validate`]'s errors; [`Error::DimensionMismatch`] unless `m` and `v`
    /// have the same length.
    pub fn new(cfg: AdamConfig, m: &'a mut [f32], v: &'a mut [f32]) -> Result<Adam<'a>> {
        cfg.validate()?;
        if m.len() != v.len() {
            return Err(Error::DimensionMismatch);
        }
        m.iter_mut().chain(v.iter_mut()).for_each(|x| *x = 0.0);
        Ok(Adam { cfg, t: 0, m, v })
    }

    /// Steps taken.
    pub fn steps(&self) -> u32 {
        self.t
    }

    /// Clips `grad` to the global norm `clip` (in place) and takes one Adam step on
    /// `params`; returns the norm before clipping.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for wrong lengths; [`Error::NonFinite`] for a
    /// non-finite gradient. Nothing is changed then.
    pub fn step(&mut self, params: &mut [f32], grad: &mut [f32]) -> Result<f32> {
        if params.len() != self.m.len() || grad.len() != self.m.len() {
            return Err(Error::DimensionMismatch);
        }
        ensure_finite(grad)?;
        let mut ss = 0.0f32;
        for g in grad.iter() {
            ss += g * g;
        }
        let norm = sqrtf(ss);
        if !norm.is_finite() {
            return Err(Error::NonFinite);
        }
        if norm > self.cfg.clip {
            let f = self.cfg.clip / norm;
            grad.iter_mut().for_each(|g| *g *= f);
        }
        let c = self.cfg;
        self.t = self.t.saturating_add(1);
        let t = self.t as f32;
        let (b1t, b2t) = (1.0 - powf(c.beta1, t), 1.0 - powf(c.beta2, t));
        for (((p, g), m), v) in params
            .iter_mut()
            .zip(grad.iter())
            .zip(self.m.iter_mut())
            .zip(self.v.iter_mut())
        {
            *m = c.beta1 * *m + (1.0 - c.beta1) * g;
            *v = c.beta2 * *v + (1.0 - c.beta2) * g * g;
            *p -= c.learning_rate * (*m / b1t) / (sqrtf(*v / b2t) + c.epsilon);
        }
        Ok(norm)
    }

    fn save(&self, m: &mut [f32], v: &mut [f32]) -> u32 {
        m.iter_mut().zip(self.m.iter()).for_each(|(a, b)| *a = *b);
        v.iter_mut().zip(self.v.iter()).for_each(|(a, b)| *a = *b);
        self.t
    }

    fn restore(&mut self, m: &[f32], v: &[f32], t: u32) {
        self.m.iter_mut().zip(m).for_each(|(a, b)| *a = *b);
        self.v.iter_mut().zip(v).for_each(|(a, b)| *a = *b);
        self.t = t;
    }
}

/// Work floats of either [`RolloutCost`] of the library for state dimension `d` and `steps`
/// steps: the larger of [`TrajectoryCost::work_floats`] and [`RewardCost::work_floats`].
pub const fn cost_work_floats(d: usize, steps: usize) -> usize {
    let (a, b) = (
        TrajectoryCost::work_floats(d),
        RewardCost::work_floats(d, steps),
    );
    if a > b {
        a
    } else {
        b
    }
}

/// A differentiable cost of the last run of a particle rollout: the imitation cost eq. 4.9
/// ([`TrajectoryCost`], of the fitted moments) or minus the expected learned reward
/// ([`super::RewardCost`], section 6.2.3, of the resampled particles).
pub trait RolloutCost {
    /// `J` of the last run of `rollout` (`H + 1` steps); with `grad`, `∂J/∂μ_t` and
    /// `∂J/∂Σ_t` (`(H + 1) × D` and `(H + 1) × D²`, the layouts of [`Rollout::backward`]).
    /// `work` holds at least [`cost_work_floats`]`(D, H + 1)` floats.
    ///
    /// # Errors
    /// The cost's own; `grad` is unspecified after an error.
    fn of_rollout(
        &self,
        rollout: &Rollout,
        grad: Option<(&mut [f32], &mut [f32])>,
        work: &mut [f32],
    ) -> Result<f32>;
}

impl RolloutCost for TrajectoryCost<'_> {
    fn of_rollout(
        &self,
        rollout: &Rollout,
        grad: Option<(&mut [f32], &mut [f32])>,
        work: &mut [f32],
    ) -> Result<f32> {
        self.evaluate(rollout.means()?, rollout.covariances()?, grad, work)
    }
}

impl RolloutCost for RewardCost<'_> {
    fn of_rollout(
        &self,
        rollout: &Rollout,
        grad: Option<(&mut [f32], &mut [f32])>,
        work: &mut [f32],
    ) -> Result<f32> {
        let c = rollout.config();
        self.evaluate(
            rollout.means()?,
            rollout.covariances()?,
            rollout.particles()?,
            c.particles,
            c.state_dim(),
            grad,
            work,
        )
    }
}

/// What a policy is optimised against: the dynamics model, the action bounds, the policy's
/// input scaling, the initial state distribution and the cost (by default the imitation
/// cost eq. 4.9).
#[derive(Clone, Copy, Debug)]
pub struct PolicyOptimiser<'p, C = TrajectoryCost<'p>> {
    /// The learnt dynamics model (read only).
    pub model: &'p Bnn<'p>,
    /// Policy shape `D → … → U`.
    pub shape: MlpShape,
    /// Lower action bounds (`U`).
    pub low: &'p [f32],
    /// Upper action bounds (`U`).
    pub high: &'p [f32],
    /// The policy's input scaling.
    pub scale: InputScale<'p>,
    /// Mean of `p(x_0)` (`D`).
    pub x0_mean: &'p [f32],
    /// Covariance of `p(x_0)` (`D²`).
    pub x0_cov: &'p [f32],
    /// The cost (its steps must be `H + 1`).
    pub cost: C,
}

impl PolicyOptimiser<'_> {
    /// Work floats of [`PolicyOptimiser::run`] for `param_count` parameters, state
    /// dimension `d` and horizon `h`: gradient and a backup of parameters and Adam moments
    /// (`4 P`), `∂J/∂μ`, `∂J/∂Σ` (`(H + 1)(D + D²)`) and the cost's work
    /// ([`cost_work_floats`]).
    pub const fn work_floats(param_count: usize, d: usize, h: usize) -> usize {
        4 * param_count + (h + 1) * (d + d * d) + cost_work_floats(d, h + 1)
    }
}

impl<'p, C> PolicyOptimiser<'p, C> {
    /// The same model, bounds, scaling and `p(x_0)` with another cost.
    pub fn with_cost<C2>(&self, cost: C2) -> PolicyOptimiser<'p, C2> {
        PolicyOptimiser {
            model: self.model,
            shape: self.shape,
            low: self.low,
            high: self.high,
            scale: self.scale,
            x0_mean: self.x0_mean,
            x0_cov: self.x0_cov,
            cost,
        }
    }
}

impl<C: RolloutCost> PolicyOptimiser<'_, C> {
    /// The cost `J(θ)` of `params` (one taped run and the cost; no gradient).
    ///
    /// # Errors
    /// As [`Rollout::run_taped`] and [`TrajectoryCost::evaluate`].
    pub fn cost_of(
        &self,
        rollout: &mut Rollout,
        tape: &mut Tape,
        params: &[f32],
        work: &mut [f32],
    ) -> Result<f32> {
        let policy = Policy::new(self.shape, params, self.low, self.high)?;
        rollout.run_taped(
            self.model,
            &policy,
            &self.scale,
            self.x0_mean,
            self.x0_cov,
            tape,
        )?;
        self.cost.of_rollout(rollout, None, work)
    }

    /// `J(θ)` and `∇_θ J` (unclipped) into `grad`.
    ///
    /// # Errors
    /// As [`PolicyOptimiser::cost_of`] and [`Rollout::backward`].
    pub fn gradient(
        &self,
        rollout: &mut Rollout,
        tape: &mut Tape,
        params: &[f32],
        grad: &mut [f32],
        work: &mut [f32],
    ) -> Result<f32> {
        let c = *rollout.config();
        let (h, d) = (c.horizon, c.state_dim());
        let policy = Policy::new(self.shape, params, self.low, self.high)?;
        rollout.run_taped(
            self.model,
            &policy,
            &self.scale,
            self.x0_mean,
            self.x0_cov,
            tape,
        )?;
        let (dm, r) = work
            .split_at_mut_checked((h + 1) * d)
            .ok_or(Error::BufferTooSmall)?;
        let (dc, cw) = r
            .split_at_mut_checked((h + 1) * d * d)
            .ok_or(Error::BufferTooSmall)?;
        let j = self
            .cost
            .of_rollout(rollout, Some((&mut *dm, &mut *dc)), cw)?;
        rollout.backward(self.model, &policy, &self.scale, dm, dc, tape, grad)?;
        Ok(j)
    }

    /// Algorithm 3's inner loop: `iterations` times, `J` and `∇J` at the current `params`,
    /// clip, Adam step. `costs`, if given (`iterations` floats), receives `J` before each
    /// step. Returns `J` of the last iterate evaluated (before its step). Bounded work:
    /// `iterations` gradients.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for `iterations` outside `1..=MAX_ITERATIONS`;
    /// [`Error::DimensionMismatch`] / [`Error::BufferTooSmall`] for wrong lengths (checked
    /// first); any error of an iteration (e.g. [`Error::NotPositiveDefinite`]): `params` and
    /// `adam` are then restored to their values at the call.
    #[allow(clippy::too_many_arguments)]
    pub fn run(
        &self,
        rollout: &mut Rollout,
        tape: &mut Tape,
        params: &mut [f32],
        adam: &mut Adam,
        iterations: usize,
        costs: Option<&mut [f32]>,
        work: &mut [f32],
    ) -> Result<f32> {
        self.steps(rollout, tape, params, adam, iterations, costs, work, false)
            .map(|(last, _)| last)
    }

    /// [`PolicyOptimiser::run`], then `J` of the final parameters
    /// ([`PolicyOptimiser::cost_of`]; the rollout then holds their particles). Returns
    /// `(J of the last iterate before its step, J of the final parameters)`.
    ///
    /// # Errors
    /// As [`PolicyOptimiser::run`]; an error of the final evaluation also restores `params`
    /// and `adam` to their values at the call, so a failed call changes neither.
    #[allow(clippy::too_many_arguments)]
    pub fn run_and_cost(
        &self,
        rollout: &mut Rollout,
        tape: &mut Tape,
        params: &mut [f32],
        adam: &mut Adam,
        iterations: usize,
        costs: Option<&mut [f32]>,
        work: &mut [f32],
    ) -> Result<(f32, f32)> {
        self.steps(rollout, tape, params, adam, iterations, costs, work, true)
    }

    /// The loop of [`PolicyOptimiser::run`], and with `evaluate` the final cost, under one
    /// backup of `params` and `adam`.
    #[allow(clippy::too_many_arguments)]
    fn steps(
        &self,
        rollout: &mut Rollout,
        tape: &mut Tape,
        params: &mut [f32],
        adam: &mut Adam,
        iterations: usize,
        mut costs: Option<&mut [f32]>,
        work: &mut [f32],
        evaluate: bool,
    ) -> Result<(f32, f32)> {
        let c = *rollout.config();
        let p = self.shape.param_count();
        if iterations == 0 || iterations > MAX_ITERATIONS {
            return Err(Error::InvalidArgument);
        }
        if params.len() != p
            || adam.m.len() != p
            || costs.as_deref().is_some_and(|s| s.len() != iterations)
        {
            return Err(Error::DimensionMismatch);
        }
        if work.len() < PolicyOptimiser::work_floats(p, c.state_dim(), c.horizon) {
            return Err(Error::BufferTooSmall);
        }
        let (grad, r) = carve(work, p)?;
        let (bp, r) = carve(r, p)?;
        let (bm, r) = carve(r, p)?;
        let (bv, rest) = carve(r, p)?;
        bp.iter_mut().zip(params.iter()).for_each(|(a, b)| *a = *b);
        let bt = adam.save(bm, bv);
        let mut last = 0.0f32;
        for i in 0..iterations {
            let step = self
                .gradient(rollout, tape, params, grad, rest)
                .and_then(|j| adam.step(params, grad).map(|_| j));
            match step {
                Ok(j) => {
                    last = j;
                    if let Some(s) = costs.as_deref_mut().and_then(|s| s.get_mut(i)) {
                        *s = j;
                    }
                }
                Err(e) => {
                    params.iter_mut().zip(bp.iter()).for_each(|(a, b)| *a = *b);
                    adam.restore(bm, bv, bt);
                    return Err(e);
                }
            }
        }
        if !evaluate {
            return Ok((last, last));
        }
        match self.cost_of(rollout, tape, params, rest) {
            Ok(j) => Ok((last, j)),
            Err(e) => {
                params.iter_mut().zip(bp.iter()).for_each(|(a, b)| *a = *b);
                adam.restore(bm, bv, bt);
                Err(e)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bnn::model::{BnnConfig, BnnState};
    use crate::imitation::cost::CostWeights;
    use crate::rollout::tape::{TapeConfig, TapeState};
    use crate::rollout::{RolloutConfig, RolloutState};

    #[test]
    fn adam_clips_to_the_global_norm_and_matches_a_hand_step() {
        let (mut m, mut v) = ([0.0f32; 2], [0.0f32; 2]);
        let cfg = AdamConfig {
            learning_rate: 0.1,
            ..AdamConfig::DEFAULT
        };
        let mut adam = Adam::new(cfg, &mut m, &mut v).unwrap();
        let mut p = [1.0f32, 2.0];
        let mut g = [3.0f32, 4.0];
        let n = adam.step(&mut p, &mut g).unwrap();
        assert_eq!(n, 5.0);
        assert!((g[0] - 0.6).abs() < 1e-6 && (g[1] - 0.8).abs() < 1e-6);
        // First Adam step: m̂ = g, v̂ = g², so Δ = lr·g/(|g| + ε) = lr·sign(g).
        assert!(
            (p[0] - 0.9).abs() < 1e-6 && (p[1] - 1.9).abs() < 1e-6,
            "{p:?}"
        );
        let mut bad = [f32::NAN, 0.0];
        let before = p;
        assert_eq!(adam.step(&mut p, &mut bad), Err(Error::NonFinite));
        assert_eq!(p, before);
        assert_eq!(adam.steps(), 1);
        assert_eq!(
            AdamConfig {
                clip: 0.0,
                ..AdamConfig::DEFAULT
            }
            .validate(),
            Err(Error::InvalidArgument)
        );
    }

    /// A linear system and a policy that is a constant action `tanh(b)`: the expert
    /// distribution is the rollout of `b*`; optimisation from `b = 0` must find it.
    #[test]
    fn optimisation_recovers_the_expert_policy_of_a_linear_system() {
        let (d, u, k, h) = (2usize, 1usize, 8usize, 10usize);
        let mut mcfg = BnnConfig::with_hidden(d, u, 4, 0);
        mcfg.log_std_min = -30.0;
        mcfg.batch = 4;
        mcfg.max_samples = 4;
        let mut mst = BnnState::new(mcfg, 1).unwrap();
        let mut marena = vec![0.0; mcfg.floats_needed()];
        let mut model = Bnn::init(&mut mst, &mut marena).unwrap();
        let mut p = vec![0.0f32; mcfg.shape().param_count()];
        // x' = x + [0.1 v, u], v the second coordinate.
        p[4] = 0.1; // input 1 (v) → output 0
        p[2 * 4 + 1] = 1.0; // input 2 (u) → output 1
        for j in 0..d {
            p[3 * 4 + d + j] = -100.0;
        }
        model
            .load(&p, &[0.0; 3], &[1.0; 3], &[0.0; 2], &[1.0; 2])
            .unwrap();
        let shape = MlpShape::new(d, &[], u);
        let (lo, hi) = ([-1.0f32], [1.0f32]);
        let mut rcfg = RolloutConfig::new(&mcfg, shape, k, h);
        rcfg.policy_dropout = 0.0;
        let mut rst = RolloutState::new(rcfg).unwrap();
        let mut rarena = vec![0.0; rcfg.floats_needed()];
        let mut ro = Rollout::init(&mut rst, &mut rarena, 2).unwrap();
        let tcfg = TapeConfig::new(rcfg, h);
        let mut tst = TapeState::new(tcfg).unwrap();
        let mut tarena = vec![0.0; tcfg.floats_needed()];
        let mut tape = Tape::attach(&mut tst, &mut tarena).unwrap();
        let scale = InputScale {
            mean: &[0.0; 2],
            std: &[1.0; 2],
        };
        let (x0, x0c) = ([0.0f32, 0.0], [0.01f32, 0.0, 0.0, 0.01]);
        let mut target = vec![0.0f32; shape.param_count()];
        target[2] = 0.4;
        let pol = Policy::new(shape, &target, &lo, &hi).unwrap();
        ro.run_taped(&model, &pol, &scale, &x0, &x0c, &mut tape)
            .unwrap();
        let em = ro.means().unwrap().to_vec();
        let mut ec = ro.covariances().unwrap().to_vec();
        // Widen the expert a little (its spread is not reachable exactly otherwise).
        for t in 0..=h {
            for i in 0..d {
                ec[(t * d + i) * d + i] += 1e-3;
            }
        }
        let cost = TrajectoryCost::new(&em, &ec, h + 1, d, CostWeights::default()).unwrap();
        let opt = PolicyOptimiser {
            model: &model,
            shape,
            low: &lo,
            high: &hi,
            scale,
            x0_mean: &x0,
            x0_cov: &x0c,
            cost,
        };
        let pc = shape.param_count();
        let (mut m, mut v) = (vec![0.0; pc], vec![0.0; pc]);
        let cfg = AdamConfig {
            learning_rate: 0.02,
            ..AdamConfig::DEFAULT
        };
        let mut adam = Adam::new(cfg, &mut m, &mut v).unwrap();
        let mut params = vec![0.0f32; pc];
        let mut work = vec![0.0; PolicyOptimiser::work_floats(pc, d, h)];
        let iters = 300;
        let mut costs = vec![0.0; iters];
        opt.run(
            &mut ro,
            &mut tape,
            &mut params,
            &mut adam,
            iters,
            Some(&mut costs),
            &mut work,
        )
        .unwrap();
        let end = opt.cost_of(&mut ro, &mut tape, &params, &mut work).unwrap();
        assert!(costs[0] > 50.0 * end, "{} → {end}", costs[0]);
        assert!((params[2] - 0.4).abs() < 0.05, "{params:?}");
        // The same seed and start give the same bits.
        let mut again = vec![0.0f32; pc];
        let (mut m2, mut v2) = (vec![0.0; pc], vec![0.0; pc]);
        let mut adam2 = Adam::new(cfg, &mut m2, &mut v2).unwrap();
        opt.run(
            &mut ro, &mut tape, &mut again, &mut adam2, iters, None, &mut work,
        )
        .unwrap();
        assert_eq!(again, params);
        // Bad input changes nothing.
        let before = params.clone();
        assert_eq!(
            opt.run(
                &mut ro,
                &mut tape,
                &mut params,
                &mut adam2,
                0,
                None,
                &mut work
            ),
            Err(Error::InvalidArgument)
        );
        assert_eq!(
            opt.run(
                &mut ro,
                &mut tape,
                &mut params,
                &mut adam2,
                3,
                None,
                &mut work[..10]
            ),
            Err(Error::BufferTooSmall)
        );
        assert_eq!(params, before);
    }
}
