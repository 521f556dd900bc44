//! `consim_expert_stats_*` and `consim_imitation_*`: the expert distribution of thesis
//! eq. 4.7 from the caller's demonstrations, the Gaussian KL divergence of the imitation
//! cost eq. 4.9 with its gradient, and the whole imitation loop of Algorithm 3 over the
//! caller's world, model, rollout and policy objects (on caller buffers; no allocation).

use crate::bnn::{self, consim_bnn_t, consim_rollout_t};
use crate::check::{finite_fields, input, input_value, optional_output, output, Out};
use crate::handle;
use crate::policy::{self, consim_policy_t};
use crate::status::consim_status_t::{self, *};
use crate::world::{consim_expert_config_t, consim_world_t, expert_style};
use consim_core::bnn::MlpShape;
use consim_core::error::ensure_finite;
use consim_core::features::{FeatureMap, FEATURES};
use consim_core::imitation::cost::{gaussian_kl, kl_work_floats};
use consim_core::imitation::optimise::MAX_ITERATIONS;
use consim_core::imitation::{
    demonstrate, expert_moments, learn, Adam, AdamConfig, ImitationSystem, IterationReport,
    LearnConfig, PolicyOptimiser, ReportSink, RewardCost, Termination,
};
use consim_core::rollout::tape::{Tape, TapeConfig, TapeState};
use consim_core::rollout::{InputScale, Rollout, RolloutConfig, RolloutState};
use consim_core::sim::vehicle::STATE_DIM;
use consim_core::sim::World;

/// Largest state dimension accepted by `consim_imitation_kl` (its scratch is on the stack:
/// `4·CONSIM_IMITATION_MAX_DIM²` floats = 1 KiB).
pub const CONSIM_IMITATION_MAX_DIM: usize = 8;

/// The expert distribution of thesis eq. 4.7: per step `t` the mean `μ_t = Σ_i x_t^i / n` and
/// the centred covariance `Σ_t = Σ_i (x_t^i − μ_t)(x_t^i − μ_t)ᵀ/(n − 1) + floor·I` of `n`
/// time-aligned demonstrations.
///
/// `states` holds `n × steps × dim` floats, demonstration-major (demonstration `i`, step `t`,
/// dimension `j` at `(i·steps + t)·dim + j`; state units, e.g. m, rad, m/s). `means`
/// receives `steps × dim` floats, `covs` `steps × dim × dim` (row-major, state units²).
/// `floor ≥ 0` (state units²) keeps a step where every demonstration agrees a proper
/// Gaussian. Ranges: `2 ≤ n ≤ 65536`, `1 ≤ steps ≤ 65537`, `1 ≤ dim ≤ 32`; the lengths are
/// element counts and must equal the products above.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_ARGUMENT` (`n < 2`, `steps` or `dim` zero, a floor outside
/// `[0, 1e16]`, a state beyond `±1e16`), `CONSIM_STATUS_CAPACITY_EXCEEDED` (`n`, `steps` or `dim` above its range),
/// `CONSIM_STATUS_DIMENSION_MISMATCH` (a length differs from its product),
/// `CONSIM_STATUS_NON_FINITE` (NaN or ±inf in `states`). Outputs are written only on success.
///
/// # Safety
/// `states` valid for reading `states_len` floats; `means` and `covs` valid for writing
/// `means_len` / `covs_len` floats, not overlapping each other or `states`.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_expert_stats_compute(
    states: *const f32,
    states_len: usize,
    n: u32,
    steps: u32,
    dim: u32,
    floor: f32,
    means: *mut f32,
    means_len: usize,
    covs: *mut f32,
    covs_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let states = tri!(unsafe { input(states, states_len) });
    // SAFETY: as above.
    let means = tri!(unsafe { output(means, means_len) });
    // SAFETY: as above.
    let covs = tri!(unsafe { output(covs, covs_len) });
    tri_core!(expert_moments(
        states,
        n as usize,
        steps as usize,
        dim as usize,
        floor,
        means,
        covs
    ));
    CONSIM_STATUS_OK
}

/// The Gaussian KL divergence of the imitation cost (thesis eq. 4.9, from the expert `0` to
/// the policy `1`, with the `−d` term that eq. 4.5 drops):
/// `KL(N0‖N1) = ½[tr(Σ1⁻¹Σ0) + (μ1 − μ0)ᵀΣ1⁻¹(μ1 − μ0) − d + ln|Σ1| − ln|Σ0|]`, written to
/// `*out_kl` (nats). If `grad_mu` / `grad_cov` are non-NULL, `∂KL/∂μ1` (`dim` floats) and
/// `∂KL/∂Σ1` (`dim²`, symmetric) are written to them.
///
/// Inputs: means `mu0`, `mu1` (`dim` floats), covariances `cov0`, `cov1` (`dim²` floats,
/// row-major, symmetric positive definite; only their lower triangles are factored).
/// Range: `1 ≤ dim ≤ CONSIM_IMITATION_MAX_DIM`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER` (an input or `out_kl`), `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_ARGUMENT` (`dim == 0`), `CONSIM_STATUS_CAPACITY_EXCEEDED`
/// (`dim > CONSIM_IMITATION_MAX_DIM`), `CONSIM_STATUS_DIMENSION_MISMATCH` (`grad_mu_len !=
/// dim` or `grad_cov_len != dim²` for a non-NULL gradient), `CONSIM_STATUS_NON_FINITE` (NaN
/// or ±inf in an input, or a result or gradient that overflows), `CONSIM_STATUS_NOT_POSITIVE_DEFINITE`
/// (a covariance does not factor). Outputs are written only on success.
///
/// # Safety
/// `mu0`, `mu1` valid for reading `dim` floats, `cov0`, `cov1` for `dim²`; `out_kl` valid
/// for writing one float; `grad_mu` / `grad_cov` NULL or valid for writing `grad_mu_len` /
/// `grad_cov_len` floats, not overlapping any other argument.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_imitation_kl(
    mu0: *const f32,
    cov0: *const f32,
    mu1: *const f32,
    cov1: *const f32,
    dim: u32,
    out_kl: *mut f32,
    grad_mu: *mut f32,
    grad_mu_len: usize,
    grad_cov: *mut f32,
    grad_cov_len: usize,
) -> consim_status_t {
    let d = dim as usize;
    if d > CONSIM_IMITATION_MAX_DIM {
        return CONSIM_STATUS_CAPACITY_EXCEEDED;
    }
    // SAFETY: forwarded from this function's contract (d ≤ 8, so d² cannot overflow).
    let mu0 = tri!(unsafe { input(mu0, d) });
    // SAFETY: as above.
    let mu1 = tri!(unsafe { input(mu1, d) });
    // SAFETY: as above.
    let cov0 = tri!(unsafe { input(cov0, d * d) });
    // SAFETY: as above.
    let cov1 = tri!(unsafe { input(cov1, d * d) });
    // SAFETY: as above.
    let out = tri!(unsafe { Out::new(out_kl) });
    // SAFETY: as above (NULL allowed).
    let gm = tri!(unsafe { optional_output(grad_mu, grad_mu_len) });
    // SAFETY: as above (NULL allowed).
    let gs = tri!(unsafe { optional_output(grad_cov, grad_cov_len) });
    if d == 0 {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    }
    if gm.as_deref().is_some_and(|g| g.len() != d)
        || gs.as_deref().is_some_and(|g| g.len() != d * d)
    {
        return CONSIM_STATUS_DIMENSION_MISMATCH;
    }
    let mut work = [0.0f32; 4 * CONSIM_IMITATION_MAX_DIM * CONSIM_IMITATION_MAX_DIM];
    let mut g_mu = [0.0f32; CONSIM_IMITATION_MAX_DIM];
    let mut g_cov = [0.0f32; CONSIM_IMITATION_MAX_DIM * CONSIM_IMITATION_MAX_DIM];
    let (Some(w), Some(a), Some(b)) = (
        work.get_mut(..kl_work_floats(d)),
        g_mu.get_mut(..d),
        g_cov.get_mut(..d * d),
    ) else {
        return CONSIM_STATUS_CAPACITY_EXCEEDED;
    };
    let kl = tri_core!(gaussian_kl(
        mu0,
        cov0,
        mu1,
        cov1,
        d,
        Some((&mut *a, &mut *b)),
        w
    ));
    out.write(kl);
    if let Some(g) = gm {
        g.iter_mut().zip(a.iter()).for_each(|(o, v)| *o = *v);
    }
    if let Some(g) = gs {
        g.iter_mut().zip(b.iter()).for_each(|(o, v)| *o = *v);
    }
    CONSIM_STATUS_OK
}

/// Records `n` demonstrations of the scripted expert of style `*expert` in `world`'s
/// scenario (thesis section 4.5), for `consim_expert_stats_compute`: demonstration `i`
/// resets a copy of the world with seed `seed + i` and lets the expert (acceleration noise
/// seeded with `seed + i`) drive `H` steps (`H` the world's horizon); `states` receives
/// `n × (H + 1) × D` observations (the world's observation, `D` floats, e.g.
/// `[x, y, θ, v, y_npc]`), demonstration-major. A demonstration that ends early (a
/// collision) repeats its last observation; their number goes to `*out_early`. `world` itself
/// is not changed. Range: `1 ≤ n ≤ 65536`. Work: `n·H` world steps.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_NON_FINITE` /
/// `CONSIM_STATUS_INVALID_ARGUMENT` (a style field NaN/inf or out of range, `n == 0`),
/// `CONSIM_STATUS_CAPACITY_EXCEEDED` (`n` or `H` above 65536),
/// `CONSIM_STATUS_DIMENSION_MISMATCH` (`states_len ≠ n·(H+1)·D`). Nothing is written on error.
///
/// # Safety
/// `world` as for `consim_world_deinit`; `expert` one readable config; `states` valid for
/// writing `states_len` floats; `out_early` for one `uint32_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_imitation_demonstrate(
    world: *mut consim_world_t,
    expert: *const consim_expert_config_t,
    n: u32,
    seed: u64,
    states: *mut f32,
    states_len: usize,
    out_early: *mut u32,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let ex = tri!(unsafe { input_value(expert) });
    // SAFETY: as above.
    let states = tri!(unsafe { output(states, states_len) });
    // SAFETY: as above.
    let out = tri!(unsafe { Out::new(out_early) });
    // SAFETY: as above.
    let w = tri!(unsafe { handle::get::<World, _>(world) });
    // By reference: a copy of the configuration (~1.9 KB) would stay on the stack.
    let wc = w.config();
    let style = tri!(expert_style(wc, &ex));
    let early = tri_core!(demonstrate(wc, &style, n as usize, seed, states, None));
    out.write(early as u32);
    CONSIM_STATUS_OK
}

/// The C reports as the core loop's sink.
struct CReports<'a>(&'a mut [consim_imitation_report_t]);

impl ReportSink for CReports<'_> {
    fn capacity(&self) -> usize {
        self.0.len()
    }
    fn record(&mut self, i: usize, r: IterationReport) {
        if let Some(o) = self.0.get_mut(i) {
            *o = consim_imitation_report_t {
                kl_env: r.kl_env,
                kl_model: r.kl_model,
                position_error: r.position_error,
                completed: r.completed,
                collided: r.collided,
                transitions: r.transitions,
                optimisation_failed: u32::from(r.optimisation_failed),
            };
        }
    }
}

/// Settings of `consim_imitation_learn` (thesis Algorithm 3); `consim_imitation_config_default`
/// fills them.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct consim_imitation_config_t {
    /// Outer iterations (train the model, optimise the policy, run it in ConSim), 1..=4096.
    pub iterations: u32,
    /// Episodes of uniformly random actions collected first, 0..=4096 (default 10).
    pub random_episodes: u32,
    /// Random actions are uniform in ± this fraction of the vehicle's bounds, (0, 1] (0.5).
    pub random_fraction: f32,
    /// BNN training steps per iteration, ≥ 1 (default 1000).
    pub train_steps: u32,
    /// Policy optimisation steps (BPTT gradient, clipping, Adam) per iteration, ≥ 1 (100).
    pub policy_iterations: u32,
    /// ConSim episodes of the policy per measurement, 2..=4096 (default 10).
    pub eval_episodes: u32,
    /// Covariance floor of the measured distributions (state units², as the expert's), ≥ 0.
    pub floor: f32,
    /// Adam step size, > 0 (default 3e-3).
    pub learning_rate: f32,
    /// Adam first-moment decay in [0, 1) (0.9).
    pub beta1: f32,
    /// Adam second-moment decay in [0, 1) (0.999).
    pub beta2: f32,
    /// Adam denominator offset, > 0 (1e-8).
    pub epsilon: f32,
    /// Global L2 norm the gradient is clipped to, > 0 (1; +inf for none).
    pub clip: f32,
    /// Tape checkpoint segment in steps, 1..=H (the horizon: the whole rollout is taped; a
    /// shorter segment stores 1/segment of the tape and recomputes, trading time for memory).
    pub tape_segment: u32,
    /// The one seed: policy initialisation, random actions, world resets.
    pub seed: u64,
}

/// What one measurement of the policy in ConSim found (one per iteration, plus the first:
/// the initial policy).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct consim_imitation_report_t {
    /// Imitation cost eq. 4.9 (nats) of the policy's ConSim episodes against the expert's.
    pub kl_env: f32,
    /// The cost on the model after this iteration's optimisation (0 in the last report).
    pub kl_model: f32,
    /// RMS over steps of the distance between the policy's and the expert's mean position (m).
    pub position_error: f32,
    /// Episodes that reached the goal without a collision.
    pub completed: u32,
    /// Episodes that ended in a collision.
    pub collided: u32,
    /// Transitions in the model's training set after this measurement.
    pub transitions: u32,
    /// 1 if this iteration's optimisation failed (the policy was kept as before it), else 0.
    pub optimisation_failed: u32,
}

/// Fills `*out_config` with the defaults: 10 random episodes at half the bounds, 1000
/// training steps, 100 policy steps, 10 evaluation episodes, floor 1e-3, Adam 3e-3 /
/// (0.9, 0.999) / 1e-8, clip 1, the whole rollout taped (segment = `tape_segment` 0 is
/// replaced by the horizon), seed 0; `iterations` as given.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`.
///
/// # Safety
/// `out_config` NULL or valid for writing one config.
#[no_mangle]
pub unsafe extern "C" fn consim_imitation_config_default(
    iterations: u32,
    out_config: *mut consim_imitation_config_t,
) -> consim_status_t {
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out_config) });
    let a = AdamConfig::DEFAULT;
    out.write(consim_imitation_config_t {
        iterations,
        random_episodes: 10,
        random_fraction: 0.5,
        train_steps: 1000,
        policy_iterations: 100,
        eval_episodes: 10,
        floor: 1e-3,
        learning_rate: 3e-3,
        beta1: a.beta1,
        beta2: a.beta2,
        epsilon: a.epsilon,
        clip: a.clip,
        tape_segment: 0,
        seed: 0,
    });
    CONSIM_STATUS_OK
}

/// The core settings and the tape's of a C config for `rollout`'s sizes.
fn learn_config(
    c: &consim_imitation_config_t,
    rc: &RolloutConfig,
) -> Result<(LearnConfig, TapeConfig), consim_status_t> {
    finite_fields(&[
        c.random_fraction,
        c.floor,
        c.learning_rate,
        c.beta1,
        c.beta2,
        c.epsilon,
    ])?;
    if c.clip.is_nan() {
        return Err(CONSIM_STATUS_NON_FINITE);
    }
    let lc = LearnConfig {
        iterations: c.iterations as usize,
        random_episodes: c.random_episodes as usize,
        random_fraction: c.random_fraction,
        train_steps: c.train_steps as usize,
        policy_iterations: c.policy_iterations as usize,
        eval_episodes: c.eval_episodes as usize,
        floor: c.floor,
        adam: AdamConfig {
            learning_rate: c.learning_rate,
            beta1: c.beta1,
            beta2: c.beta2,
            epsilon: c.epsilon,
            clip: c.clip,
        },
        seed: c.seed,
    };
    lc.validate().map_err(consim_status_t::from)?;
    let segment = match c.tape_segment {
        0 => rc.horizon,
        s => s as usize,
    };
    let tc = TapeConfig::new(*rc, segment);
    tc.validate().map_err(consim_status_t::from)?;
    Ok((lc, tc))
}

/// Floats of the work buffer of `consim_imitation_learn` for a policy of `shape` and `cfg`.
fn learn_work_floats(shape: &MlpShape, lc: &LearnConfig, tc: &TapeConfig) -> usize {
    let h = tc.rollout.horizon;
    tc.floats_needed()
        .saturating_add(ImitationSystem::work_floats(shape, h, lc.eval_episodes))
}

/// Writes to `*out_floats` the floats of the work buffer `consim_imitation_learn` needs for
/// `rollout`, `policy` and `config`: the tape (`H/segment` checkpoints of the particles and
/// the taped steps of one segment; see `docs/bench-imitation.md`), Adam moments, gradient
/// and backups (`6P`), the cost's gradients `(H+1)(D+D²)`, the measured episodes
/// `eval_episodes·(H+1)·D` and their moments.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_NON_FINITE`,
/// `CONSIM_STATUS_INVALID_ARGUMENT` (a setting out of range, `tape_segment > H`),
/// `CONSIM_STATUS_DIMENSION_MISMATCH` (the policy's shape differs from the rollout's policy).
///
/// # Safety
/// Handles as for their deinit functions; `config` valid for reading; `out_floats` for
/// writing one `size_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_imitation_work_floats(
    rollout: *mut consim_rollout_t,
    policy: *mut consim_policy_t,
    config: *const consim_imitation_config_t,
    out_floats: *mut usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out_floats) });
    // SAFETY: forwarded.
    let c = tri!(unsafe { input_value(config) });
    // SAFETY: forwarded.
    let (st, _) = tri!(unsafe { handle::get_with_arena::<RolloutState, _>(rollout) });
    // SAFETY: forwarded.
    let pv = tri!(unsafe { policy::view(policy) });
    let rc = *st.config();
    if rc.policy != pv.shape {
        return CONSIM_STATUS_DIMENSION_MISMATCH;
    }
    let (lc, tc) = tri!(learn_config(&c, &rc));
    out.write(learn_work_floats(&pv.shape, &lc, &tc));
    CONSIM_STATUS_OK
}

/// Runs the imitation loop of thesis Algorithm 3 in `world`'s scenario: `random_episodes`
/// episodes of random actions into `bnn`'s training set, then per iteration: train `bnn`
/// (`train_steps`), optimise `policy` on the model (`policy_iterations` steps of the BPTT
/// gradient of the imitation cost eq. 4.9 through `rollout`'s particles, global-norm
/// clipping, Adam), run it for `eval_episodes` ConSim episodes, add their transitions, and
/// write a report; `reports[iterations + 1]` (the first measures the initial policy, drawn
/// from `config->seed`). The expert distribution `expert_means[(H+1)·D]`,
/// `expert_covs[(H+1)·D·D]` comes from `consim_expert_stats_compute` on demonstrations of
/// the same scenario (`H` the world's horizon = the rollout's). The initial state
/// distribution of the model rollouts is the expert's at step 0. The policy's inputs are
/// scaled with its input scaling (set by `consim_policy_load`; identity after init), and its
/// action box becomes the vehicle's `[−max_steer, max_steer] × [−max_accel, max_accel]`.
/// Deterministic from the seed. Bounded work: `iterations × (train_steps + policy_iterations
/// + eval_episodes)` steps plus the random episodes; one call may take long (seconds to
/// minutes for the scenarios' H = 148): the caller chooses `iterations` (and may call again
/// to continue: the model and its data carry over, the policy restarts from `config->seed`).
///
/// Errors checked before anything changes: `CONSIM_STATUS_NULL_POINTER`,
/// `CONSIM_STATUS_MISALIGNED`, `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`,
/// `CONSIM_STATUS_NON_FINITE` (NaN/inf in a setting or the expert moments),
/// `CONSIM_STATUS_INVALID_ARGUMENT` (a setting out of range),
/// `CONSIM_STATUS_DIMENSION_MISMATCH` (the world's observation length ≠ D, U ≠ 2, the
/// rollout's horizon ≠ the world's, the policy's shape ≠ the rollout's policy, the model's
/// sizes, the expert lengths, `reports_len ≠ iterations + 1`),
/// `CONSIM_STATUS_BUFFER_TOO_SMALL` (`work_len` below `consim_imitation_work_floats`).
/// Later errors (the model or a rollout failing, e.g. `CONSIM_STATUS_NOT_POSITIVE_DEFINITE`
/// or `CONSIM_STATUS_NON_FINITE`) stop the loop and leave the objects in the state of the
/// failed step; `reports` are written only on success.
///
/// # Safety
/// Handles as for their deinit functions, distinct objects; arrays valid for their lengths,
/// `work` and `reports` writable and not overlapping anything else.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_imitation_learn(
    world: *mut consim_world_t,
    bnn: *mut consim_bnn_t,
    rollout: *mut consim_rollout_t,
    policy: *mut consim_policy_t,
    expert_means: *const f32,
    expert_means_len: usize,
    expert_covs: *const f32,
    expert_covs_len: usize,
    config: *const consim_imitation_config_t,
    work: *mut f32,
    work_len: usize,
    reports: *mut consim_imitation_report_t,
    reports_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let em = tri!(unsafe { input(expert_means, expert_means_len) });
    // SAFETY: as above.
    let ec = tri!(unsafe { input(expert_covs, expert_covs_len) });
    // SAFETY: as above.
    let c = tri!(unsafe { input_value(config) });
    // SAFETY: as above.
    let work = tri!(unsafe { output(work, work_len) });
    // SAFETY: as above.
    let out = tri!(unsafe { output(reports, reports_len) });
    // SAFETY: as above.
    let w = tri!(unsafe { handle::get::<World, _>(world) });
    // SAFETY: as above.
    let (mut model, mut data, data_len) = tri!(unsafe { bnn::open(bnn) });
    // SAFETY: as above.
    let (rst, rarena) = tri!(unsafe { handle::get_with_arena::<RolloutState, _>(rollout) });
    // SAFETY: as above.
    let pv = tri!(unsafe { policy::view(policy) });
    let rc = rst.config();
    let (lc, tc) = tri!(learn_config(&c, rc));
    // Read by reference, not copied (a copy of the configuration is ~1.9 KB of stack).
    let (h, d, vp) = {
        let wc = w.config();
        (wc.horizon as usize, wc.observation.len(), wc.vehicle)
    };
    let shape = pv.shape;
    let mc = model.config();
    if shape.n_in != d
        || shape.n_out != 2
        || rc.horizon != h
        || rc.policy != shape
        || rc.dynamics != mc.shape()
        || data.layout().state_dim != d
        || data.layout().action_dim != 2
        || em.len() != (h + 1) * d
        || ec.len() != (h + 1) * d * d
        || out.len() != lc.iterations + 1
    {
        return CONSIM_STATUS_DIMENSION_MISMATCH;
    }
    tri_core!(ensure_finite(em));
    tri_core!(ensure_finite(ec));
    let need = learn_work_floats(&shape, &lc, &tc);
    if work.len() < need {
        return CONSIM_STATUS_BUFFER_TOO_SMALL;
    }
    let mut tst = tri_core!(TapeState::new(tc));
    let Some((tarena, rest)) = work.split_at_mut_checked(tc.floats_needed()) else {
        return CONSIM_STATUS_BUFFER_TOO_SMALL;
    };
    // The tape and the rollout used inside their Results: moved out, each would be on the
    // stack twice during the loop (issue 20: the call within 4 KB).
    let mut tape = Tape::attach(&mut tst, tarena);
    let tape = match &mut tape {
        Ok(t) => t,
        Err(e) => return consim_status_t::from(*e),
    };
    let mut ro = Rollout::attach(rst, rarena);
    let ro = match &mut ro {
        Ok(r) => r,
        Err(e) => return consim_status_t::from(*e),
    };
    let mut sys = ImitationSystem {
        world: w,
        model: &mut model,
        data: &mut data,
        rollout: ro,
        tape,
        shape,
        params: pv.params,
        expert_means: em,
        expert_covs: ec,
        scale: InputScale {
            mean: pv.mean,
            std: pv.std,
        },
        work: rest,
    };
    let r = learn(&mut sys, &lc, &mut CReports(out));
    *data_len = data.len();
    tri_core!(r);
    for (o, v) in pv.low.iter_mut().zip([-vp.max_steer, -vp.max_accel]) {
        *o = v;
    }
    for (o, v) in pv.high.iter_mut().zip([vp.max_steer, vp.max_accel]) {
        *o = v;
    }
    CONSIM_STATUS_OK
}

/// Termination id of `consim_imitation_optimise_reward`: every predicted step's reward
/// counts (the model's rollout never ends).
pub const CONSIM_TERMINATION_NONE: u32 = 0;
/// Termination id of `consim_imitation_optimise_reward`: a predicted particle's return ends
/// at a collision as the ConSim episode does, smoothly: step `t` counts with the weight
/// `Π_{s<t} (1 − φ_col(x_s))`, `φ_col` the collision feature (feature 4 of
/// `consim_features_step`).
pub const CONSIM_TERMINATION_COLLISION: u32 = 1;

/// The core termination of a C id.
fn termination(id: u32) -> Result<Termination, consim_status_t> {
    match id {
        CONSIM_TERMINATION_NONE => Ok(Termination::None),
        CONSIM_TERMINATION_COLLISION => Ok(Termination::Collision),
        _ => Err(CONSIM_STATUS_UNKNOWN_ENUM),
    }
}

/// Floats of the work buffer of `consim_imitation_optimise_reward`: the tape, Adam's moments
/// (`2P`), the cost per step (`policy_iterations`) and the optimiser's work.
fn optimise_work_floats(p: usize, iterations: usize, tc: &TapeConfig) -> usize {
    let rc = tc.rollout;
    tc.floats_needed()
        .saturating_add(p.saturating_mul(2))
        .saturating_add(iterations)
        .saturating_add(PolicyOptimiser::work_floats(p, rc.state_dim(), rc.horizon))
}

/// Writes to `*out_floats` the floats of the work buffer `consim_imitation_optimise_reward`
/// needs for `rollout`, `policy` and `config`: the tape (as for
/// `consim_imitation_work_floats`), Adam's moments, gradient and backups (`6P`), the cost
/// of each step (`policy_iterations`), the cost's gradients `(H+1)(D+D²)` and its scratch
/// (`max(7D² + 3D, 4D² + H + 2)`).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_NON_FINITE`,
/// `CONSIM_STATUS_INVALID_ARGUMENT` (a setting out of range, `tape_segment > H`),
/// `CONSIM_STATUS_DIMENSION_MISMATCH` (the policy's shape differs from the rollout's policy).
///
/// # Safety
/// Handles as for their deinit functions; `config` valid for reading; `out_floats` for
/// writing one `size_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_imitation_optimise_reward_work_floats(
    rollout: *mut consim_rollout_t,
    policy: *mut consim_policy_t,
    config: *const consim_imitation_config_t,
    out_floats: *mut usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out_floats) });
    // SAFETY: forwarded.
    let c = tri!(unsafe { input_value(config) });
    // SAFETY: forwarded.
    let (st, _) = tri!(unsafe { handle::get_with_arena::<RolloutState, _>(rollout) });
    // SAFETY: forwarded.
    let pv = tri!(unsafe { policy::view(policy) });
    let rc = *st.config();
    if rc.policy != pv.shape {
        return CONSIM_STATUS_DIMENSION_MISMATCH;
    }
    let (lc, tc) = tri!(learn_config(&c, &rc));
    out.write(optimise_work_floats(
        pv.shape.param_count(),
        lc.policy_iterations,
        &tc,
    ));
    CONSIM_STATUS_OK
}

/// Driving from a learned reward (thesis section 6.2.3): one policy optimisation of
/// Algorithm 3 on the model — `config->policy_iterations` times the particle rollout of
/// `policy` through `bnn` (`rollout`'s fixed random numbers), the BPTT gradient of
/// `J = −(1/K) Σ_k Σ_{t=1..H} S_t w·φ(x_t^k, npc_t)`, global-norm clipping to
/// `config->clip` and an Adam step (`config->learning_rate`, `beta1`, `beta2`, `epsilon`;
/// fresh moments) on the policy's parameters, in place, from their current values.
///
/// `w[CONSIM_FEATURES]`: reward weights over the five features of `consim_features_step`
/// (dimensionless; e.g. a learner's posterior mean). `φ` is evaluated on `world`'s road
/// (read only; its horizon `H` must be the rollout's) at the first four state dimensions of
/// each particle (`[x, y, θ, v]`, m, rad, m/s) beside the NPC's state of step `t`,
/// `npc[(H+1)·4]` (`[x, y, θ, v]` per step, e.g. recorded by `consim_world_run_expert`).
/// `termination`: `CONSIM_TERMINATION_NONE` (`S_t = 1`) or `CONSIM_TERMINATION_COLLISION`
/// (`S_t = Π_{s<t}(1 − φ_col(x_s))`). The rollouts start from `N(x0_mean[D], x0_cov[D·D])`.
/// The policy's input scaling and action box are its own (`consim_policy_init`,
/// `consim_policy_set_input_scale`). Of `config` the fields above and `tape_segment` are
/// used; the others must be in their ranges. `costs`, if not NULL (`costs_len =
/// policy_iterations`), receives `J` before each step; `*out_cost` receives `J` of the final
/// parameters, and the rollout then holds their particles (`consim_rollout_particles`).
/// Deterministic. Bounded work: `policy_iterations + 1` taped rollouts and
/// `policy_iterations` backward passes.
///
/// Errors checked before anything changes: `CONSIM_STATUS_NULL_POINTER`,
/// `CONSIM_STATUS_MISALIGNED`, `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`,
/// `CONSIM_STATUS_UNKNOWN_ENUM` (`termination`), `CONSIM_STATUS_NON_FINITE` (NaN/inf in a
/// setting, `w`, `npc`, `x0_mean` or `x0_cov`), `CONSIM_STATUS_INVALID_ARGUMENT` (a setting
/// out of range), `CONSIM_STATUS_DIMENSION_MISMATCH` (`w_len ≠ CONSIM_FEATURES`, `npc_len ≠
/// (H+1)·4`, `x0` lengths ≠ `D`, `D²`, `D < 4`, the rollout's horizon ≠ the world's, the
/// policy's shape ≠ the rollout's policy, the model's shape ≠ the rollout's, `costs_len`),
/// `CONSIM_STATUS_BUFFER_TOO_SMALL` (`work_len` below
/// `consim_imitation_optimise_reward_work_floats`). Later errors (a rollout failing:
/// `CONSIM_STATUS_NOT_POSITIVE_DEFINITE`, `CONSIM_STATUS_NON_FINITE`) restore the policy's
/// parameters; the rollout then holds the failed step's particles. Outputs are written only
/// on success.
///
/// # Safety
/// Handles as for their deinit functions, distinct objects; arrays valid for their lengths,
/// `work`, `costs` and `out_cost` writable and not overlapping anything else.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_imitation_optimise_reward(
    world: *mut consim_world_t,
    bnn: *mut consim_bnn_t,
    rollout: *mut consim_rollout_t,
    policy: *mut consim_policy_t,
    w: *const f32,
    w_len: usize,
    npc: *const f32,
    npc_len: usize,
    x0_mean: *const f32,
    x0_mean_len: usize,
    x0_cov: *const f32,
    x0_cov_len: usize,
    termination_id: u32,
    config: *const consim_imitation_config_t,
    work: *mut f32,
    work_len: usize,
    costs: *mut f32,
    costs_len: usize,
    out_cost: *mut f32,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let wv = tri!(unsafe { input(w, w_len) });
    // SAFETY: as above.
    let npc = tri!(unsafe { input(npc, npc_len) });
    // SAFETY: as above.
    let m0 = tri!(unsafe { input(x0_mean, x0_mean_len) });
    // SAFETY: as above.
    let s0 = tri!(unsafe { input(x0_cov, x0_cov_len) });
    // SAFETY: as above.
    let c = tri!(unsafe { input_value(config) });
    // SAFETY: as above.
    let work = tri!(unsafe { output(work, work_len) });
    // SAFETY: as above (NULL allowed).
    let costs = tri!(unsafe { optional_output(costs, costs_len) });
    // SAFETY: as above.
    let out = tri!(unsafe { Out::new(out_cost) });
    // SAFETY: as above.
    let world = tri!(unsafe { handle::get::<World, _>(world) });
    // SAFETY: as above.
    let (model, _, _) = tri!(unsafe { bnn::open(bnn) });
    // SAFETY: as above.
    let (rst, rarena) = tri!(unsafe { handle::get_with_arena::<RolloutState, _>(rollout) });
    // SAFETY: as above.
    let pv = tri!(unsafe { policy::view(policy) });
    let term = tri!(termination(termination_id));
    let rc = *rst.config();
    let (lc, tc) = tri!(learn_config(&c, &rc));
    // By reference: a copy of the configuration (~1.9 KB) would stay on the stack.
    let wc = world.config();
    let (h, d) = (rc.horizon, rc.state_dim());
    let shape = pv.shape;
    let iters = lc.policy_iterations;
    if wv.len() != FEATURES
        || npc.len() != (h + 1) * STATE_DIM
        || m0.len() != d
        || s0.len() != d * d
        || d < STATE_DIM
        || wc.horizon as usize != h
        || rc.policy != shape
        || rc.dynamics != model.config().shape()
        || costs.as_deref().is_some_and(|s| s.len() != iters)
    {
        return CONSIM_STATUS_DIMENSION_MISMATCH;
    }
    if iters > MAX_ITERATIONS {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    }
    tri_core!(ensure_finite(m0));
    tri_core!(ensure_finite(s0));
    let p = shape.param_count();
    if work.len() < optimise_work_floats(p, iters, &tc) {
        return CONSIM_STATUS_BUFFER_TOO_SMALL;
    }
    // The world's own road, borrowed (a Features value would hold a ~1.9 KB copy of it, and
    // building one another); the same road and constants as `Features::new(wc)`.
    let map = tri_core!(FeatureMap::for_speed_limit(wc.speed_limit));
    // Element by element (lengths checked above; no `copy_from_slice` panic path for the
    // firmware's no-panic link proof).
    let mut wa = [0.0f32; FEATURES];
    for (a, &v) in wa.iter_mut().zip(wv) {
        *a = v;
    }
    let cost = tri_core!(RewardCost::on_road(world.road(), map, wa, npc, h + 1, term));
    let mut tst = tri_core!(TapeState::new(tc));
    let Some((tarena, rest)) = work.split_at_mut_checked(tc.floats_needed()) else {
        return CONSIM_STATUS_BUFFER_TOO_SMALL;
    };
    let Some((am, rest)) = rest.split_at_mut_checked(p) else {
        return CONSIM_STATUS_BUFFER_TOO_SMALL;
    };
    let Some((av, rest)) = rest.split_at_mut_checked(p) else {
        return CONSIM_STATUS_BUFFER_TOO_SMALL;
    };
    let Some((trace, ow)) = rest.split_at_mut_checked(iters) else {
        return CONSIM_STATUS_BUFFER_TOO_SMALL;
    };
    let mut tape = tri_core!(Tape::attach(&mut tst, tarena));
    let mut ro = tri_core!(Rollout::attach(rst, rarena));
    let mut adam = tri_core!(Adam::new(lc.adam, am, av));
    let opt = PolicyOptimiser {
        model: &model,
        shape,
        low: pv.low,
        high: pv.high,
        scale: InputScale {
            mean: pv.mean,
            std: pv.std,
        },
        x0_mean: m0,
        x0_cov: s0,
        cost,
    };
    let (_, j) = tri_core!(opt.run_and_cost(
        &mut ro,
        &mut tape,
        pv.params,
        &mut adam,
        iters,
        Some(&mut *trace),
        ow
    ));
    if let Some(o) = costs {
        for (c, &v) in o.iter_mut().zip(trace.iter()) {
            *c = v;
        }
    }
    out.write(j);
    CONSIM_STATUS_OK
}
