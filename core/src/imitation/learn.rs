//! The learning loop of thesis Algorithm 3 and section 4.4 ("in the proposed method, the
//! weights of both the policy as well as the dynamics model are updated with each
//! iteration"): random-action transitions from ConSim first; then, per iteration, run the
//! current policy in ConSim (measure it against the expert, add its transitions to the
//! data), train the BNN dynamics model on all data, redraw the rollout's fixed random
//! numbers and optimise the policy on the model ([`PolicyOptimiser::run`]). Everything is
//! drawn from one seed, so a run is reproducible bit for bit.
//!
//! Iteration 0's measurement is the policy with random initial weights (figure 4.4's
//! "iteration 0"); after the last optimisation the policy is measured once more, so
//! `iterations + 1` reports are written.

use super::cost::TrajectoryCost;
use super::expert::expert_moments;
use super::optimise::{Adam, AdamConfig, PolicyOptimiser, RolloutCost};
use crate::bnn::mlp::{self, MlpShape};
use crate::bnn::model::{carve, row};
use crate::bnn::{Bnn, Dataset};
use crate::rng::{Rng, StreamId};
use crate::rollout::tape::Tape;
use crate::rollout::{InputScale, Policy, Rollout};
use crate::sim::vehicle::{Action, ACTION_DIM};
use crate::sim::World;
use crate::{Error, Result};

/// Most outer iterations or episodes of one [`learn`] call.
pub const MAX_LOOP: usize = 1 << 12;

/// Settings of [`learn`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LearnConfig {
    /// Outer iterations of Algorithm 3 (`1..=MAX_LOOP`).
    pub iterations: usize,
    /// Episodes of uniformly random actions collected first (`0..=MAX_LOOP`).
    pub random_episodes: usize,
    /// Random actions are uniform in `±fraction ·` the vehicle's bounds (`(0, 1]`).
    pub random_fraction: f32,
    /// BNN training steps per iteration (`1..`).
    pub train_steps: usize,
    /// Policy optimisation steps per iteration (`1..`).
    pub policy_iterations: usize,
    /// ConSim episodes of the policy per measurement (`2..=MAX_LOOP`).
    pub eval_episodes: usize,
    /// Covariance floor of the measured distributions (state units², as the expert's).
    pub floor: f32,
    /// The policy optimiser.
    pub adam: AdamConfig,
    /// The one seed: policy initialisation, random actions, rollout noise, world resets.
    pub seed: u64,
}

impl LearnConfig {
    /// # Errors
    /// [`Error::InvalidArgument`] for values outside their ranges.
    pub fn validate(&self) -> Result<()> {
        self.adam.validate()?;
        let ok = (1..=MAX_LOOP).contains(&self.iterations)
            && self.random_episodes <= MAX_LOOP
            && self.random_fraction > 0.0
            && self.random_fraction <= 1.0
            && self.train_steps >= 1
            && self.policy_iterations >= 1
            && (2..=MAX_LOOP).contains(&self.eval_episodes)
            && self.floor.is_finite()
            && self.floor >= 0.0;
        if ok {
            Ok(())
        } else {
            Err(Error::InvalidArgument)
        }
    }
}

/// What one measurement of the policy in ConSim found.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IterationReport {
    /// Imitation cost eq. 4.9 of the policy's ConSim episodes (their eq. 4.7 distribution)
    /// against the expert's.
    pub kl_env: f32,
    /// The cost on the model after this iteration's optimisation (0 in the last report).
    pub kl_model: f32,
    /// Root mean square over steps `1..=H` of the distance between the policy's and the
    /// expert's mean position `(x, y)` (m): a plain-units companion of `kl_env`.
    pub position_error: f32,
    /// Episodes that reached the scenario's goal without a collision.
    pub completed: u32,
    /// Episodes that ended in a collision.
    pub collided: u32,
    /// Transitions in the dataset after this measurement.
    pub transitions: u32,
    /// This iteration's policy optimisation failed (a non-finite gradient or a covariance
    /// that does not factor on the model): the policy was kept as it was before it.
    pub optimisation_failed: bool,
}

/// Where [`learn`] writes its `iterations + 1` reports: a slice of [`IterationReport`], or a
/// caller's array of another layout (the C API's `consim_imitation_report_t`).
pub trait ReportSink {
    /// Number of reports the sink holds.
    fn capacity(&self) -> usize;
    /// Stores report `i` (`i < capacity()`; others are ignored).
    fn record(&mut self, i: usize, report: IterationReport);
    /// Sees measurement `i`: the policy parameters `params` measured and its ConSim
    /// episodes (`E × (H + 1) × D` states). Default: nothing (figures 4.4/4.5 use it).
    fn measured(&mut self, _i: usize, _params: &[f32], _episodes: &[f32]) {}
    /// Sees iteration `i`'s optimised policy on the model: the predicted moments
    /// (`(H + 1) × D` means, `(H + 1) × D²` covariances) of the policy measured next, as
    /// `i + 1`. Not called when the optimisation failed. Default: nothing (figure 4.6).
    fn predicted(&mut self, _i: usize, _means: &[f32], _covs: &[f32]) {}
}

impl ReportSink for [IterationReport] {
    fn capacity(&self) -> usize {
        self.len()
    }
    fn record(&mut self, i: usize, report: IterationReport) {
        if let Some(r) = self.get_mut(i) {
            *r = report;
        }
    }
}

/// The objects the loop works on, all borrowed from the caller.
#[derive(Debug)]
pub struct ImitationSystem<'s, 'o> {
    /// The ConSim world of the scenario (its observation is the state `x`).
    pub world: &'s mut World,
    /// The dynamics model over `(x, u) → δx`.
    pub model: &'s mut Bnn<'o>,
    /// Transitions collected so far (appended to until full).
    pub data: &'s mut Dataset<'o>,
    /// The particle rollout (`H` = the scenario's horizon).
    pub rollout: &'s mut Rollout<'o>,
    /// Its tape.
    pub tape: &'s mut Tape<'o>,
    /// Policy shape and parameters (initialised by [`learn`] from the seed).
    pub shape: MlpShape,
    /// Policy parameters, `shape.param_count()` floats.
    pub params: &'s mut [f32],
    /// Expert means (`(H + 1) × D`, eq. 4.7).
    pub expert_means: &'s [f32],
    /// Expert covariances (`(H + 1) × D²`).
    pub expert_covs: &'s [f32],
    /// The policy's input scaling.
    pub scale: InputScale<'s>,
    /// Scratch of [`ImitationSystem::work_floats`] floats.
    pub work: &'s mut [f32],
}

impl ImitationSystem<'_, '_> {
    /// Work floats of [`learn`]: Adam moments (`2P`), the optimiser's work, the measured
    /// episodes `E × (H + 1) × D`, their moments `(H + 1)(D + D²)`, one action row and the
    /// policy's activations for one state.
    pub const fn work_floats(shape: &MlpShape, h: usize, episodes: usize) -> usize {
        let (p, d) = (shape.param_count(), shape.n_in);
        2 * p
            + PolicyOptimiser::work_floats(p, d, h)
            + episodes * (h + 1) * d
            + (h + 1) * (d + d * d)
            + d
            + shape.act_total()
    }
}

/// One policy optimisation on the model, then the cost of its result (the rollout then
/// holds that policy's prediction); `None` if the optimisation failed on a non-finite
/// gradient or a covariance that does not factor, in a step or in the final evaluation
/// (`run_and_cost` restored the parameters).
fn optimise<C: RolloutCost>(
    opt: &PolicyOptimiser<'_, C>,
    rollout: &mut Rollout,
    tape: &mut Tape,
    params: &mut [f32],
    adam: &mut Adam,
    cfg: &LearnConfig,
    ow: &mut [f32],
) -> Result<Option<f32>> {
    match opt.run_and_cost(rollout, tape, params, adam, cfg.policy_iterations, None, ow) {
        Err(Error::NonFinite | Error::NotPositiveDefinite) => Ok(None),
        Err(e) => Err(e),
        Ok((_, j)) => Ok(Some(j)),
    }
}

/// The policy's action for one observation `x` (deterministic network: no dropout masks),
/// squashed into the vehicle's bounds; `s` (`D`) and `acts` (`act_total`) are scratch.
fn act(
    policy: &Policy,
    scale: &InputScale,
    x: &[f32],
    s: &mut [f32],
    acts: &mut [f32],
) -> Result<Action> {
    for ((o, v), (m, sd)) in s.iter_mut().zip(x).zip(scale.mean.iter().zip(scale.std)) {
        *o = (v - m) / sd;
    }
    let mut u = [0.0f32; ACTION_DIM];
    policy.act(s, 1, None, acts, &mut u)?;
    Ok(Action::new(u[0], u[1]))
}

/// Runs Algorithm 3 (module docs) and writes `cfg.iterations + 1` reports.
///
/// # Errors
/// As [`learn_with`].
pub fn learn(
    sys: &mut ImitationSystem,
    cfg: &LearnConfig,
    reports: &mut (impl ReportSink + ?Sized),
) -> Result<()> {
    learn_with::<TrajectoryCost>(sys, cfg, None, reports)
}

/// [`learn`] with the policy optimised on `objective` instead of the imitation cost, e.g.
/// minus a learned reward ([`super::RewardCost`], section 6.2.3); `None` is [`learn`].
/// The measurements are the same (the KL of the ConSim episodes against the expert
/// distribution); `kl_model` then reports the objective on the model.
///
/// # Errors
/// Checked first: [`LearnConfig::validate`]'s errors; [`Error::DimensionMismatch`] unless
/// the shapes agree (`D` = the world's observation length, `U = 2`, the rollout's horizon =
/// the scenario's, the expert moments `(H + 1)` steps, `reports` `iterations + 1` long);
/// [`Error::BufferTooSmall`] for a short `work`. Later errors (a model or rollout failure)
/// stop the loop; the objects then hold the state of the failed step.
pub fn learn_with<C: RolloutCost + Copy>(
    sys: &mut ImitationSystem,
    cfg: &LearnConfig,
    objective: Option<C>,
    reports: &mut (impl ReportSink + ?Sized),
) -> Result<()> {
    cfg.validate()?;
    // Read, not copied: the world's configuration alone is ~1.9 KB (issue 20, 4 KB stack).
    let (h, d, vp) = {
        let wcfg = sys.world.config();
        (wcfg.horizon as usize, wcfg.observation.len(), wcfg.vehicle)
    };
    let (rh, rp) = (sys.rollout.config().horizon, sys.rollout.config().policy);
    let shape = sys.shape;
    let p = shape.param_count();
    let e = cfg.eval_episodes;
    if shape.n_in != d
        || shape.n_out != ACTION_DIM
        || rh != h
        || rp != shape
        || sys.params.len() != p
        || reports.capacity() != cfg.iterations + 1
        || sys.expert_means.len() != (h + 1) * d
        || sys.expert_covs.len() != (h + 1) * d * d
        || sys.data.layout().state_dim != d
        || sys.data.layout().action_dim != ACTION_DIM
    {
        return Err(Error::DimensionMismatch);
    }
    sys.scale.validate(d)?;
    if sys.work.len() < ImitationSystem::work_floats(&shape, h, e) {
        return Err(Error::BufferTooSmall);
    }
    let cost = TrajectoryCost::new(
        sys.expert_means,
        sys.expert_covs,
        h + 1,
        d,
        Default::default(),
    )?;
    let low = [-vp.max_steer, -vp.max_accel];
    let high = [vp.max_steer, vp.max_accel];
    let (am, r) = carve(sys.work, p)?;
    let (av, r) = carve(r, p)?;
    let (ow, r) = carve(r, PolicyOptimiser::work_floats(p, d, h))?;
    let (episodes, r) = carve(r, e * (h + 1) * d)?;
    let (ep_means, r) = carve(r, (h + 1) * d)?;
    let (ep_covs, r) = carve(r, (h + 1) * d * d)?;
    let (s_buf, r) = carve(r, d)?;
    let acts = r
        .get_mut(..shape.act_total())
        .ok_or(Error::BufferTooSmall)?;
    mlp::init_params(
        &shape,
        &mut Rng::stream(cfg.seed, StreamId::IMITATION),
        sys.params,
    )?;
    // Random-action data.
    let mut rng = Rng::stream(cfg.seed, StreamId::BNN_COLLECT);
    let (ms, ma) = (
        cfg.random_fraction * vp.max_steer,
        cfg.random_fraction * vp.max_accel,
    );
    for ep in 0..cfg.random_episodes {
        sys.world
            .reset(cfg.seed.wrapping_add(1_000_000 + ep as u64));
        for _ in 0..h {
            if sys.world.done() || sys.data.len() >= sys.data.layout().capacity {
                break;
            }
            let a = Action::new(rng.uniform_in(-ms, ms), rng.uniform_in(-ma, ma));
            let x = sys.world.observe().0;
            sys.world.step(&a)?;
            let x1 = sys.world.observe().0;
            sys.data.push_transition(
                x.get(..d).unwrap_or(&[]),
                &a.to_array(),
                x1.get(..d).unwrap_or(&[]),
            )?;
        }
    }
    let x0_mean = sys.expert_means.get(..d).ok_or(Error::DimensionMismatch)?;
    let x0_cov = sys
        .expert_covs
        .get(..d * d)
        .ok_or(Error::DimensionMismatch)?;
    for it in 0..=cfg.iterations {
        // Measure the current policy in ConSim and add its transitions.
        let (mut completed, mut collided) = (0u32, 0u32);
        {
            let policy = Policy::new(shape, sys.params, &low, &high)?;
            for (ep, demo) in episodes.chunks_exact_mut(((h + 1) * d).max(1)).enumerate() {
                sys.world
                    .reset(cfg.seed.wrapping_add(2_000_000 + (it * e + ep) as u64));
                let mut last = sys.world.observe().0;
                for (t, row) in demo.chunks_exact_mut(d.max(1)).enumerate() {
                    if t > 0 && !sys.world.done() {
                        let x = last;
                        let a = act(&policy, &sys.scale, x.get(..d).unwrap_or(&[]), s_buf, acts)?;
                        sys.world.step(&a)?;
                        last = sys.world.observe().0;
                        if sys.data.len() < sys.data.layout().capacity {
                            sys.data.push_transition(
                                x.get(..d).unwrap_or(&[]),
                                &a.to_array(),
                                last.get(..d).unwrap_or(&[]),
                            )?;
                        }
                    }
                    row.iter_mut().zip(last).for_each(|(o, v)| *o = v);
                }
                if sys.world.collided() {
                    collided += 1;
                }
                if sys.world.completed() {
                    completed += 1;
                }
            }
        }
        reports.measured(it, sys.params, episodes);
        expert_moments(episodes, e, h + 1, d, cfg.floor, ep_means, ep_covs)?;
        let kl_env = cost.evaluate(ep_means, ep_covs, None, ow)?;
        let mut se = 0.0f32;
        // Rows by index (a zip of chunk iterators keeps a division panic path).
        for t in 1..=h {
            let (pm, xm) = (row(ep_means, t, d), row(sys.expert_means, t, d));
            for (a, b) in pm.iter().zip(xm).take(2) {
                se += (a - b) * (a - b);
            }
        }
        let mut rep = IterationReport {
            kl_env,
            kl_model: 0.0,
            position_error: libm::sqrtf(se / h as f32),
            completed,
            collided,
            transitions: sys.data.len() as u32,
            optimisation_failed: false,
        };
        if it == cfg.iterations {
            reports.record(it, rep);
            break;
        }
        // Train the model on all data, then optimise the policy on it.
        sys.model.train(sys.data, cfg.train_steps)?;
        sys.rollout
            .redraw(cfg.seed.wrapping_add(3_000_000 + it as u64))?;
        let mut adam = Adam::new(cfg.adam, &mut *am, &mut *av)?;
        let opt = PolicyOptimiser {
            model: sys.model,
            shape,
            low: &low,
            high: &high,
            scale: sys.scale,
            x0_mean,
            x0_cov,
            cost,
        };
        let run = match objective {
            Some(c) => optimise(
                &opt.with_cost(c),
                sys.rollout,
                sys.tape,
                sys.params,
                &mut adam,
                cfg,
                ow,
            ),
            None => optimise(&opt, sys.rollout, sys.tape, sys.params, &mut adam, cfg, ow),
        };
        match run? {
            // Keep the policy and go on collecting data.
            None => rep.optimisation_failed = true,
            Some(j) => {
                rep.kl_model = j;
                reports.predicted(it, sys.rollout.means()?, sys.rollout.covariances()?);
            }
        }
        reports.record(it, rep);
    }
    Ok(())
}
