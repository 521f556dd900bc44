//! `consim_bnn_t` and `consim_rollout_t`: the Bayesian neural network dynamics model
//! (thesis section 4.2, MC-dropout MLP predicting state changes) with its training buffer, and
//! particle rollouts through it (Algorithm 2, fixed random numbers), in caller memory.

use crate::check::{finite_fields, input, input_value, output, Out};
use crate::handle::{self, assert_layout, Object};
use crate::status::consim_status_t::{self, *};
use consim_core::bnn::mlp::MAX_HIDDEN;
use consim_core::bnn::{Bnn, BnnConfig, BnnState, Dataset, DatasetLayout, MlpShape};
use consim_core::rng::Rng;
use consim_core::rollout::{Policy, Rollout, RolloutConfig, RolloutState};
use core::ffi::c_void;

/// Configuration of a `consim_bnn_t`: dynamics network `(D+U) → hidden… → 2D` (mean and
/// bounded log-std of each state change, in normalised units), training set capacity, and
/// training hyper-parameters. `consim_bnn_config_default` fills the defaults.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct consim_bnn_config_t {
    /// State dimension D, 1..=32.
    pub state_dim: u32,
    /// Action dimension U, 1..=16.
    pub action_dim: u32,
    /// Number of hidden layers, 0..=4.
    pub depth: u32,
    /// Hidden widths (1..=1024); entries at `depth..` are ignored.
    pub hidden: [u32; 4],
    /// Capacity of the training set (transitions), ≥ 1.
    pub capacity: u32,
    /// Mini-batch size of training, 1..=4096 (default 100).
    pub batch: u32,
    /// Most dropout samples per prediction, 1..=4096 (default 64).
    pub max_samples: u32,
    /// Dropout probability of every hidden layer, [0, 1) (default 0.1).
    pub dropout: f32,
    /// Lower bound of the log-std head, normalised units (default −10).
    pub log_std_min: f32,
    /// Upper bound of the log-std head, normalised units (default ln 5).
    pub log_std_max: f32,
    /// Adam step size (default 1e-3).
    pub learning_rate: f32,
    /// Factor of the dropout weight penalty / N (eq. 4.3), ≥ 0 (default 1).
    pub weight_decay: f32,
    /// Seed of weight initialisation, mini-batches and training masks.
    pub seed: u64,
}

/// Configuration of a `consim_rollout_t`: particles, horizon, the policy network
/// `D → hidden… → U` and numerical settings.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct consim_rollout_config_t {
    /// Number of particles K, D+1..=65536 (anchors: 100).
    pub particles: u32,
    /// Horizon H in steps, 1..=65536.
    pub horizon: u32,
    /// Hidden layers of the policy network, 0..=4.
    pub policy_depth: u32,
    /// Hidden widths of the policy network; entries at `policy_depth..` ignored.
    pub policy_hidden: [u32; 4],
    /// Dropout rate of the fixed policy masks, [0, 1) (0 = deterministic policy).
    pub policy_dropout: f32,
    /// First diagonal jitter for a covariance that does not factor (state units²), > 0.
    pub jitter: f32,
    /// Retries with 10× larger jitter before CONSIM_STATUS_NOT_POSITIVE_DEFINITE.
    pub jitter_tries: u32,
    /// Seed of the fixed random numbers (masks, output noise, resampling normals).
    pub seed: u64,
}

/// Opaque handle of a BNN dynamics model with its training set; points into caller memory.
pub struct consim_bnn_t {
    _private: [u8; 0],
}

/// Opaque handle of a particle rollout; points into caller memory.
pub struct consim_rollout_t {
    _private: [u8; 0],
}

/// Bytes of the fixed header in front of a `consim_bnn_t`'s arena (used by
/// `CONSIM_BNN_FOOTPRINT`).
pub const CONSIM_BNN_HEADER_BYTES: usize = 320;

pub(crate) struct BnnSlot {
    state: BnnState,
    layout: DatasetLayout,
    len: usize,
}

impl BnnSlot {
    fn model_floats(&self) -> usize {
        self.state.config().floats_needed()
    }
}

impl Object for BnnSlot {
    const MAGIC: u32 = 0xC515_0B00;
    const HEADER_BYTES: usize = CONSIM_BNN_HEADER_BYTES;
    fn arena_floats(&self) -> usize {
        self.model_floats()
            .saturating_add(self.layout.floats_needed())
    }
    fn consistent(&self) -> bool {
        let c = self.state.config();
        c.validate().is_ok()
            && self.layout.validate().is_ok()
            && self.layout.state_dim == c.state_dim
            && self.layout.action_dim == c.action_dim
            && self.len <= self.layout.capacity
    }
}
const _: () = assert_layout::<BnnSlot>();

impl Object for RolloutState {
    const MAGIC: u32 = 0xC515_0B01;
    const HEADER_BYTES: usize = 320;
    fn arena_floats(&self) -> usize {
        self.config().floats_needed()
    }
    fn consistent(&self) -> bool {
        self.config().validate().is_ok()
    }
}
const _: () = assert_layout::<RolloutState>();

fn usz(v: u32) -> usize {
    v as usize
}

fn hidden(h: [u32; 4]) -> [usize; MAX_HIDDEN] {
    let mut out = [0usize; MAX_HIDDEN];
    for (o, v) in out.iter_mut().zip(h) {
        *o = usz(v);
    }
    out
}

fn core_config(c: &consim_bnn_config_t) -> Result<(BnnConfig, DatasetLayout), consim_status_t> {
    finite_fields(&[
        c.dropout,
        c.log_std_min,
        c.log_std_max,
        c.learning_rate,
        c.weight_decay,
    ])?;
    let cfg = BnnConfig {
        state_dim: usz(c.state_dim),
        action_dim: usz(c.action_dim),
        hidden: hidden(c.hidden),
        depth: usz(c.depth),
        dropout: c.dropout,
        log_std_min: c.log_std_min,
        log_std_max: c.log_std_max,
        batch: usz(c.batch),
        max_samples: usz(c.max_samples),
        learning_rate: c.learning_rate,
        weight_decay: c.weight_decay,
    };
    let layout = DatasetLayout {
        state_dim: cfg.state_dim,
        action_dim: cfg.action_dim,
        capacity: usz(c.capacity),
    };
    tri_core_res(cfg.validate())?;
    tri_core_res(layout.validate())?;
    Ok((cfg, layout))
}

fn tri_core_res(r: consim_core::Result<()>) -> Result<(), consim_status_t> {
    r.map_err(consim_status_t::from)
}

fn slot_of(c: &consim_bnn_config_t) -> Result<BnnSlot, consim_status_t> {
    let (cfg, layout) = core_config(c)?;
    let state = BnnState::new(cfg, c.seed).map_err(consim_status_t::from)?;
    Ok(BnnSlot {
        state,
        layout,
        len: 0,
    })
}

fn rollout_config(
    b: &consim_bnn_config_t,
    r: &consim_rollout_config_t,
) -> Result<RolloutConfig, consim_status_t> {
    let (mcfg, _) = core_config(b)?;
    finite_fields(&[r.policy_dropout, r.jitter])?;
    let policy = MlpShape {
        n_in: mcfg.state_dim,
        hidden: hidden(r.policy_hidden),
        depth: usz(r.policy_depth),
        n_out: mcfg.action_dim,
    };
    let cfg = RolloutConfig {
        policy_dropout: r.policy_dropout,
        jitter: r.jitter,
        jitter_tries: r.jitter_tries,
        ..RolloutConfig::new(&mcfg, policy, usz(r.particles), usz(r.horizon))
    };
    tri_core_res(cfg.validate())?;
    Ok(cfg)
}

/// Fills `*out_config` with the defaults for a model `D → width^depth → 2D` holding
/// `capacity` transitions: batch 100, 64 prediction samples, dropout 0.1, log-std in
/// [−10, ln 5], Adam step 1e-3, weight penalty 1, seed 0.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED` (`out_config`). No range
/// check here: `consim_bnn_footprint`/`consim_bnn_init` validate.
///
/// # Safety
/// `out_config` NULL or valid for writing one `consim_bnn_config_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_bnn_config_default(
    state_dim: u32,
    action_dim: u32,
    width: u32,
    depth: u32,
    capacity: u32,
    out_config: *mut consim_bnn_config_t,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let out = tri!(unsafe { Out::new(out_config) });
    let d = BnnConfig::with_hidden(usz(state_dim), usz(action_dim), usz(width), usz(depth));
    out.write(consim_bnn_config_t {
        state_dim,
        action_dim,
        depth,
        hidden: [width; 4],
        capacity,
        batch: d.batch as u32,
        max_samples: d.max_samples as u32,
        dropout: d.dropout,
        log_std_min: d.log_std_min,
        log_std_max: d.log_std_max,
        learning_rate: d.learning_rate,
        weight_decay: d.weight_decay,
        seed: 0,
    });
    CONSIM_STATUS_OK
}

/// Writes the bytes of memory a `consim_bnn_t` with `config` needs to `*out_bytes` (model
/// weights, Adam moments, gradient, workspace and the training set; a multiple of
/// `CONSIM_ALIGN`).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_NON_FINITE` (NaN/inf in a float field), `CONSIM_STATUS_INVALID_ARGUMENT` (a
/// zero size, dropout outside [0, 1), log-std bounds not increasing, non-positive step size,
/// negative penalty, size overflow),
/// `CONSIM_STATUS_CAPACITY_EXCEEDED` (D > 32, U > 16, depth > 4, width > 1024, batch or
/// samples > 4096).
///
/// # Safety
/// `config` NULL or valid for reading one config; `out_bytes` NULL or valid for one `size_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_bnn_footprint(
    config: *const consim_bnn_config_t,
    out_bytes: *mut usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out_bytes) });
    // SAFETY: forwarded.
    let c = tri!(unsafe { input_value(config) });
    let slot = tri!(slot_of(&c));
    let Some(n) = handle::footprint::<BnnSlot>(slot.arena_floats()) else {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    };
    out.write(n);
    CONSIM_STATUS_OK
}

/// Creates a model in `mem` (weights drawn from `config->seed`, identity normalisation, empty
/// training set) and writes its handle to `*out_bnn`.
///
/// Errors: those of `consim_bnn_footprint`, plus `CONSIM_STATUS_NULL_POINTER` (`mem`,
/// `out_bnn`), `CONSIM_STATUS_MISALIGNED` (`mem` not aligned to `CONSIM_ALIGN`),
/// `CONSIM_STATUS_BUFFER_TOO_SMALL` (`mem_len` below the footprint). Nothing is written on
/// error.
///
/// # Safety
/// `mem` valid for writes of `mem_len` bytes and not holding another live object; `config`
/// valid for reading; `out_bnn` valid for writing one pointer.
#[no_mangle]
pub unsafe extern "C" fn consim_bnn_init(
    mem: *mut c_void,
    mem_len: usize,
    config: *const consim_bnn_config_t,
    out_bnn: *mut *mut consim_bnn_t,
) -> consim_status_t {
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out_bnn) });
    // SAFETY: forwarded.
    let c = tri!(unsafe { input_value(config) });
    let slot = tri!(slot_of(&c));
    let mut h: *mut consim_bnn_t = core::ptr::null_mut();
    // SAFETY: forwarded from this function's contract; `h` is a local.
    let s = unsafe { handle::init(mem, mem_len, slot, &mut h) };
    if s != CONSIM_STATUS_OK {
        return s;
    }
    // SAFETY: `h` was just initialised over `mem` with a checked footprint.
    let (slot, arena) = tri!(unsafe { handle::get_with_arena::<BnnSlot, _>(h) });
    let model_floats = slot.model_floats();
    let Some((model_arena, _)) = arena.split_at_mut_checked(model_floats) else {
        return CONSIM_STATUS_BUFFER_TOO_SMALL;
    };
    tri_core!(Bnn::init(&mut slot.state, model_arena));
    out.write(h);
    CONSIM_STATUS_OK
}

/// De-initialises `bnn`; later use gives `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`.
///
/// # Safety
/// `bnn` NULL or pointing to memory given to `consim_bnn_init`.
#[no_mangle]
pub unsafe extern "C" fn consim_bnn_deinit(bnn: *mut consim_bnn_t) -> consim_status_t {
    // SAFETY: forwarded.
    unsafe { handle::deinit::<BnnSlot, _>(bnn) }
}

/// `dst[i] = src[i]` over the common length (lengths are checked by the callers; this form
/// has no length-mismatch panic path for the firmware's no-panic proof).
fn copy(dst: &mut [f32], src: &[f32]) {
    for (a, b) in dst.iter_mut().zip(src) {
        *a = *b;
    }
}

/// Views of a model handle: model, dataset.
///
/// # Safety
/// As `handle::get_with_arena`.
pub(crate) unsafe fn open<'a>(
    h: *mut consim_bnn_t,
) -> Result<(Bnn<'a>, Dataset<'a>, &'a mut usize), consim_status_t> {
    // SAFETY: forwarded.
    let (slot, arena) = unsafe { handle::get_with_arena::<BnnSlot, _>(h)? };
    let mf = slot.model_floats();
    let (ma, da) = arena
        .split_at_mut_checked(mf)
        .ok_or(CONSIM_STATUS_BUFFER_TOO_SMALL)?;
    let model = Bnn::attach(&mut slot.state, ma).map_err(consim_status_t::from)?;
    let data = Dataset::attach(slot.layout, da, slot.len).map_err(consim_status_t::from)?;
    Ok((model, data, &mut slot.len))
}

/// Appends `n` transitions to the training set: states `x[n·D]`, actions `u[n·U]` and next
/// states `x_next[n·D]`, row-major; stores `δx = x_next − x`. All or nothing.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_DIMENSION_MISMATCH`
/// (lengths not `n·D`, `n·U`, `n·D`), `CONSIM_STATUS_NON_FINITE` (NaN/inf anywhere, or a state
/// change `x_next − x` that overflows), `CONSIM_STATUS_INVALID_ARGUMENT` (a state, action or
/// state change of magnitude above 10^12, where training's sums would overflow),
/// `CONSIM_STATUS_CAPACITY_EXCEEDED` (the set would exceed `capacity`). The set is unchanged
/// on error.
///
/// # Safety
/// `bnn` as for `consim_bnn_deinit`; each array valid for reading its length.
#[no_mangle]
pub unsafe extern "C" fn consim_bnn_add_transitions(
    bnn: *mut consim_bnn_t,
    x: *const f32,
    x_len: usize,
    u: *const f32,
    u_len: usize,
    x_next: *const f32,
    x_next_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let x = tri!(unsafe { input(x, x_len) });
    // SAFETY: forwarded.
    let u = tri!(unsafe { input(u, u_len) });
    // SAFETY: forwarded.
    let xn = tri!(unsafe { input(x_next, x_next_len) });
    // SAFETY: forwarded.
    let (_, mut data, len) = tri!(unsafe { open(bnn) });
    tri_core!(data.extend_transitions(x, u, xn));
    *len = data.len();
    CONSIM_STATUS_OK
}

/// Writes the number of stored transitions to `*out_len`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`.
///
/// # Safety
/// `bnn` as for `consim_bnn_deinit`; `out_len` valid for writing one `size_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_bnn_len(
    bnn: *mut consim_bnn_t,
    out_len: *mut usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out_len) });
    // SAFETY: forwarded.
    let (_, data, _) = tri!(unsafe { open(bnn) });
    out.write(data.len());
    CONSIM_STATUS_OK
}

/// Trains for `steps` mini-batch Adam steps on the stored transitions (first refitting the
/// normalisation to them) and writes the last mini-batch objective (Gaussian NLL per row plus
/// the weight penalty / N, normalised units) to `*out_loss`. Deterministic given the seed.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_EMPTY` (no data),
/// `CONSIM_STATUS_INVALID_ARGUMENT` (`steps` 0 or above 2^24), `CONSIM_STATUS_NON_FINITE`
/// (an objective, gradient or updated weight became non-finite). On every error the model
/// (weights, Adam state, normalisation, every byte of its memory) is exactly as before the
/// call: the model keeps an undo copy in its memory for the length of the call.
///
/// # Safety
/// `bnn` as for `consim_bnn_deinit`; `out_loss` valid for writing one float.
#[no_mangle]
pub unsafe extern "C" fn consim_bnn_train(
    bnn: *mut consim_bnn_t,
    steps: u32,
    out_loss: *mut f32,
) -> consim_status_t {
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out_loss) });
    // SAFETY: forwarded.
    let (mut model, data, _) = tri!(unsafe { open(bnn) });
    let loss = tri_core!(model.train(&data, usz(steps)));
    out.write(loss);
    CONSIM_STATUS_OK
}

/// One-step prediction: mean `out_mean[D]` and variance `out_var[D]` of the state change
/// `δx = x_{t+1} − x_t` at state `x[D]` and action `u[U]`, from `samples` dropout masks drawn
/// from `rng` (state units, units²).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT` (either handle), `CONSIM_STATUS_DIMENSION_MISMATCH`
/// (lengths), `CONSIM_STATUS_NON_FINITE`, `CONSIM_STATUS_INVALID_ARGUMENT` (`samples == 0`),
/// `CONSIM_STATUS_CAPACITY_EXCEEDED` (`samples > max_samples`), `CONSIM_STATUS_NON_FINITE`
/// (also when a mean or variance overflows for finite inputs far outside the data). On error
/// neither the outputs, `rng` nor the model change.
///
/// # Safety
/// Handles as for the deinit functions; arrays valid for their lengths; outputs not aliasing
/// inputs.
#[no_mangle]
pub unsafe extern "C" fn consim_bnn_predict(
    bnn: *mut consim_bnn_t,
    x: *const f32,
    x_len: usize,
    u: *const f32,
    u_len: usize,
    samples: u32,
    rng: *mut crate::rng::consim_rng_t,
    out_mean: *mut f32,
    mean_len: usize,
    out_var: *mut f32,
    var_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let x = tri!(unsafe { input(x, x_len) });
    // SAFETY: forwarded.
    let u = tri!(unsafe { input(u, u_len) });
    // SAFETY: forwarded.
    let om = tri!(unsafe { output(out_mean, mean_len) });
    // SAFETY: forwarded.
    let ov = tri!(unsafe { output(out_var, var_len) });
    // SAFETY: forwarded.
    let r = tri!(unsafe { handle::get::<Rng, _>(rng) });
    // SAFETY: forwarded.
    let (mut model, _, _) = tri!(unsafe { open(bnn) });
    let d = model.config().state_dim;
    if om.len() != d || ov.len() != d {
        return CONSIM_STATUS_DIMENSION_MISMATCH;
    }
    let mut m = [0.0f32; consim_core::bnn::model::MAX_STATE];
    let mut v = [0.0f32; consim_core::bnn::model::MAX_STATE];
    let (Some(md), Some(vd)) = (m.get_mut(..d), v.get_mut(..d)) else {
        return CONSIM_STATUS_CAPACITY_EXCEEDED;
    };
    // Predict with a copy of the stream: a failure (an overflowing output) leaves `rng` as
    // it was.
    let mut drawn = r.clone();
    tri_core!(model.predict(x, u, usz(samples), &mut drawn, md, vd));
    *r = drawn;
    copy(om, md);
    copy(ov, vd);
    CONSIM_STATUS_OK
}

/// Writes the bytes a `consim_rollout_t` for a model with `bnn_config` and `config` needs to
/// `*out_bytes`: fixed masks, noise, outputs `(H+1)·(D + D² + K·D)` floats and scratch.
///
/// Errors: those of `consim_bnn_footprint` for `bnn_config`; `CONSIM_STATUS_NON_FINITE` (NaN/inf
/// in `policy_dropout` or `jitter`); `CONSIM_STATUS_INVALID_ARGUMENT` (`K ≤ D`, `H == 0`,
/// dropout outside [0, 1), jitter not positive);
/// `CONSIM_STATUS_CAPACITY_EXCEEDED` (K or H above 65536, policy width/depth beyond caps).
///
/// # Safety
/// Pointers NULL or valid for one value each.
#[no_mangle]
pub unsafe extern "C" fn consim_rollout_footprint(
    bnn_config: *const consim_bnn_config_t,
    config: *const consim_rollout_config_t,
    out_bytes: *mut usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out_bytes) });
    // SAFETY: forwarded.
    let b = tri!(unsafe { input_value(bnn_config) });
    // SAFETY: forwarded.
    let r = tri!(unsafe { input_value(config) });
    let cfg = tri!(rollout_config(&b, &r));
    let Some(n) = handle::footprint::<RolloutState>(cfg.floats_needed()) else {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    };
    out.write(n);
    CONSIM_STATUS_OK
}

/// Creates a rollout in `mem` for models with `bnn_config`, drawing its fixed random numbers
/// from `config->seed` (dropout masks per particle, output noise and whitened resampling
/// normals per step, kept for every run), and writes its handle to `*out_rollout`.
///
/// Errors: those of `consim_rollout_footprint`, `CONSIM_STATUS_NULL_POINTER`,
/// `CONSIM_STATUS_MISALIGNED`, `CONSIM_STATUS_BUFFER_TOO_SMALL`. Nothing written on error.
///
/// # Safety
/// As `consim_bnn_init`.
#[no_mangle]
pub unsafe extern "C" fn consim_rollout_init(
    mem: *mut c_void,
    mem_len: usize,
    bnn_config: *const consim_bnn_config_t,
    config: *const consim_rollout_config_t,
    out_rollout: *mut *mut consim_rollout_t,
) -> consim_status_t {
    // SAFETY: forwarded.
    let b = tri!(unsafe { input_value(bnn_config) });
    // SAFETY: forwarded.
    let r = tri!(unsafe { input_value(config) });
    let cfg = tri!(rollout_config(&b, &r));
    let state = tri_core!(RolloutState::new(cfg));
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out_rollout) });
    let mut h: *mut consim_rollout_t = core::ptr::null_mut();
    // SAFETY: forwarded from this function's contract; `h` is a local.
    let s = unsafe { handle::init(mem, mem_len, state, &mut h) };
    if s != CONSIM_STATUS_OK {
        return s;
    }
    // SAFETY: just initialised with a checked footprint.
    let (st, arena) = tri!(unsafe { handle::get_with_arena::<RolloutState, _>(h) });
    tri_core!(Rollout::init(st, arena, r.seed));
    out.write(h);
    CONSIM_STATUS_OK
}

/// De-initialises `rollout`; later use gives `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`.
///
/// # Safety
/// `rollout` NULL or pointing to memory given to `consim_rollout_init`.
#[no_mangle]
pub unsafe extern "C" fn consim_rollout_deinit(rollout: *mut consim_rollout_t) -> consim_status_t {
    // SAFETY: forwarded.
    unsafe { handle::deinit::<RolloutState, _>(rollout) }
}

/// Runs Algorithm 2: `K` particles from `N(x0_mean[D], x0_cov[D·D])` for `H` steps through
/// `bnn` under the caller's policy network (`policy_params[n_params]` in the core's MLP
/// layout: per layer the weights input-major, `W[i·m + j]` from input i to output j, then the
/// m biases; outputs squashed to `[action_low[j], action_high[j]]` by tanh). At every step the
/// particles' mean and covariance are fitted and the particles resampled `x = μ + L z`.
/// Writes the means `out_means[(H+1)·D]` and covariances `out_covs[(H+1)·D·D]` of steps
/// 0..=H; `consim_rollout_particles` gives the particles.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_DIMENSION_MISMATCH` (lengths, or a model
/// whose shape differs from the rollout's `bnn_config`), `CONSIM_STATUS_NON_FINITE`,
/// `CONSIM_STATUS_INVALID_ARGUMENT` (`action_low[j] >= action_high[j]`),
/// `CONSIM_STATUS_NOT_POSITIVE_DEFINITE` (`x0_cov`, or a fitted covariance, does not factor
/// with the largest jitter). Outputs are written only on success; the model never changes;
/// a failed run leaves every byte of the rollout as it was (the run works on copies inside
/// the rollout's memory), so `consim_rollout_particles` still gives the last successful run.
///
/// # Safety
/// Handles as for the deinit functions; arrays valid for their lengths; outputs not aliasing
/// inputs.
#[no_mangle]
pub unsafe extern "C" fn consim_rollout_run(
    rollout: *mut consim_rollout_t,
    bnn: *mut consim_bnn_t,
    policy_params: *const f32,
    n_params: usize,
    action_low: *const f32,
    action_high: *const f32,
    action_len: usize,
    x0_mean: *const f32,
    x0_mean_len: usize,
    x0_cov: *const f32,
    x0_cov_len: usize,
    out_means: *mut f32,
    means_len: usize,
    out_covs: *mut f32,
    covs_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let pp = tri!(unsafe { input(policy_params, n_params) });
    // SAFETY: forwarded.
    let lo = tri!(unsafe { input(action_low, action_len) });
    // SAFETY: forwarded.
    let hi = tri!(unsafe { input(action_high, action_len) });
    // SAFETY: forwarded.
    let m0 = tri!(unsafe { input(x0_mean, x0_mean_len) });
    // SAFETY: forwarded.
    let s0 = tri!(unsafe { input(x0_cov, x0_cov_len) });
    // SAFETY: forwarded.
    let om = tri!(unsafe { output(out_means, means_len) });
    // SAFETY: forwarded.
    let oc = tri!(unsafe { output(out_covs, covs_len) });
    // SAFETY: forwarded.
    let (st, arena) = tri!(unsafe { handle::get_with_arena::<RolloutState, _>(rollout) });
    // SAFETY: forwarded.
    let (model, _, _) = tri!(unsafe { open(bnn) });
    let cfg = *st.config();
    let (d, h) = (cfg.state_dim(), cfg.horizon);
    if om.len() != (h + 1) * d || oc.len() != (h + 1) * d * d {
        return CONSIM_STATUS_DIMENSION_MISMATCH;
    }
    let policy = tri_core!(Policy::new(cfg.policy, pp, lo, hi));
    let mut ro = tri_core!(Rollout::attach(st, arena));
    tri_core!(ro.run(&model, &policy, m0, s0));
    copy(om, tri_core!(ro.means()));
    copy(oc, tri_core!(ro.covariances()));
    CONSIM_STATUS_OK
}

/// Copies the particles of the last successful run, `out[(H+1)·K·D]` (step, particle,
/// dimension), to `out`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_DIMENSION_MISMATCH` (`len`),
/// `CONSIM_STATUS_EMPTY` (no successful run yet).
///
/// # Safety
/// `rollout` as for `consim_rollout_deinit`; `out` valid for writing `len` floats.
#[no_mangle]
pub unsafe extern "C" fn consim_rollout_particles(
    rollout: *mut consim_rollout_t,
    out: *mut f32,
    len: usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let o = tri!(unsafe { output(out, len) });
    // SAFETY: forwarded.
    let (st, arena) = tri!(unsafe { handle::get_with_arena::<RolloutState, _>(rollout) });
    let ro = tri_core!(Rollout::attach(st, arena));
    let p = tri_core!(ro.particles());
    if p.len() != o.len() {
        return CONSIM_STATUS_DIMENSION_MISMATCH;
    }
    o.copy_from_slice(p);
    CONSIM_STATUS_OK
}
