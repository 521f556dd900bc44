//! `consim_policy_t`: the policy network `π_θ` of thesis chapter 4 (Algorithm 3's output, an
//! MLP `D → hidden… → U` with ReLU hidden layers and tanh squashing into the action box, on
//! inputs scaled `s = (x − m)/σ`) in caller memory: evaluated for one state, saved and loaded
//! in the versioned little-endian layout of `docs/policy-format.md`.

use crate::check::{finite_fields, input, input_value, output, Out};
use crate::handle::{self, assert_layout, Object};
use crate::status::consim_status_t::{self, *};
use consim_core::bnn::mlp::{self, MlpShape, MAX_HIDDEN};
use consim_core::bnn::model::MAX_STATE;
use consim_core::error::ensure_finite;
use consim_core::imitation::saved::{self, PolicyParts};
use consim_core::rng::{Rng, StreamId};
use consim_core::rollout::{InputScale, Policy};
use core::ffi::c_void;

/// Most action dimensions of a `consim_policy_t` (the length of the bound arrays).
pub const CONSIM_POLICY_MAX_ACTION: usize = 16;

/// Bytes of the fixed header in front of a `consim_policy_t`'s arena (used by
/// `CONSIM_POLICY_FOOTPRINT`).
pub const CONSIM_POLICY_HEADER_BYTES: usize = 256;

/// Configuration of a `consim_policy_t`: network `D → hidden… → U` and the action box.
/// `consim_policy_config_default` fills the defaults.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct consim_policy_config_t {
    /// State dimension D (inputs), 1..=32.
    pub state_dim: u32,
    /// Action dimension U (outputs), 1..=CONSIM_POLICY_MAX_ACTION.
    pub action_dim: u32,
    /// Number of hidden layers, 0..=4.
    pub depth: u32,
    /// Hidden widths (1..=1024); entries at `depth..` are ignored.
    pub hidden: [u32; 4],
    /// Lower action bounds (action units, e.g. rad, m/s²); entries at `action_dim..` ignored.
    pub action_low: [f32; CONSIM_POLICY_MAX_ACTION],
    /// Upper action bounds, each above its lower bound; entries at `action_dim..` ignored.
    pub action_high: [f32; CONSIM_POLICY_MAX_ACTION],
    /// Seed of the initial weights (Glorot-normal with ReLU gain, biases U(−0.1, 0.1), from
    /// the imitation stream: the initial policy of the learning loop with the same seed).
    pub seed: u64,
}

/// Opaque handle of a policy network; points into caller memory.
pub struct consim_policy_t {
    _private: [u8; 0],
}

/// The handle's state: shape and action box; the arena holds the parameters `P`, the input
/// offsets and scales (`D` each), then scratch: one row of activations and one scaled input.
pub(crate) struct PolicySlot {
    shape: MlpShape,
    low: [f32; CONSIM_POLICY_MAX_ACTION],
    high: [f32; CONSIM_POLICY_MAX_ACTION],
}

impl PolicySlot {
    fn bounds(&self) -> (&[f32], &[f32]) {
        let u = self.shape.n_out;
        (
            self.low.get(..u).unwrap_or(&[]),
            self.high.get(..u).unwrap_or(&[]),
        )
    }
}

impl Object for PolicySlot {
    const MAGIC: u32 = 0xC515_0B10;
    const HEADER_BYTES: usize = CONSIM_POLICY_HEADER_BYTES;
    fn arena_floats(&self) -> usize {
        let s = &self.shape;
        s.param_count()
            .saturating_add(s.n_in.saturating_mul(3))
            .saturating_add(s.act_total())
    }
    fn consistent(&self) -> bool {
        let s = &self.shape;
        let (lo, hi) = self.bounds();
        s.validate().is_ok()
            && s.n_in <= MAX_STATE
            && s.n_out <= CONSIM_POLICY_MAX_ACTION
            && lo.len() == s.n_out
            && lo
                .iter()
                .zip(hi)
                .all(|(l, h)| l.is_finite() && h.is_finite() && l < h)
    }
}
const _: () = assert_layout::<PolicySlot>();

fn slot_of(c: &consim_policy_config_t) -> Result<PolicySlot, consim_status_t> {
    finite_fields(&c.action_low)?;
    finite_fields(&c.action_high)?;
    let (d, u) = (c.state_dim as usize, c.action_dim as usize);
    let mut hidden = [0usize; MAX_HIDDEN];
    for (o, v) in hidden.iter_mut().zip(c.hidden) {
        *o = v as usize;
    }
    let shape = MlpShape {
        n_in: d,
        hidden,
        depth: c.depth as usize,
        n_out: u,
    };
    shape.validate().map_err(consim_status_t::from)?;
    if d > MAX_STATE || u > CONSIM_POLICY_MAX_ACTION {
        return Err(CONSIM_STATUS_CAPACITY_EXCEEDED);
    }
    let slot = PolicySlot {
        shape,
        low: c.action_low,
        high: c.action_high,
    };
    if !slot.consistent() {
        return Err(CONSIM_STATUS_INVALID_ARGUMENT);
    }
    Ok(slot)
}

/// A policy's arena: parameters, input offsets, input scales, scratch (activations and the
/// scaled input).
struct Arena<'a> {
    params: &'a mut [f32],
    mean: &'a mut [f32],
    std: &'a mut [f32],
    acts: &'a mut [f32],
    s: &'a mut [f32],
}

fn split<'a>(shape: &MlpShape, arena: &'a mut [f32]) -> Result<Arena<'a>, consim_status_t> {
    let d = shape.n_in;
    let (params, r) = arena
        .split_at_mut_checked(shape.param_count())
        .ok_or(CONSIM_STATUS_CORRUPT)?;
    let (mean, r) = r.split_at_mut_checked(d).ok_or(CONSIM_STATUS_CORRUPT)?;
    let (std, r) = r.split_at_mut_checked(d).ok_or(CONSIM_STATUS_CORRUPT)?;
    let (acts, s) = r
        .split_at_mut_checked(shape.act_total())
        .ok_or(CONSIM_STATUS_CORRUPT)?;
    Ok(Arena {
        params,
        mean,
        std,
        acts,
        s,
    })
}

/// Fills `*out_config` with a policy `D → width^depth → U`, every action bounded to
/// [−1, 1], seed 0.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED` (`out_config`). No range
/// check here: `consim_policy_footprint`/`consim_policy_init` validate.
///
/// # Safety
/// `out_config` NULL or valid for writing one `consim_policy_config_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_policy_config_default(
    state_dim: u32,
    action_dim: u32,
    width: u32,
    depth: u32,
    out_config: *mut consim_policy_config_t,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let out = tri!(unsafe { Out::new(out_config) });
    out.write(consim_policy_config_t {
        state_dim,
        action_dim,
        depth,
        hidden: [width; 4],
        action_low: [-1.0; CONSIM_POLICY_MAX_ACTION],
        action_high: [1.0; CONSIM_POLICY_MAX_ACTION],
        seed: 0,
    });
    CONSIM_STATUS_OK
}

/// Writes the bytes of memory a `consim_policy_t` with `config` needs to `*out_bytes`: the
/// header, then `P` parameter floats, the input scaling (`2D`) and scratch (`Σ hidden + U + D`
/// floats), rounded up to `CONSIM_ALIGN` (`CONSIM_POLICY_FOOTPRINT` for equal widths).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_NON_FINITE` (a NaN/inf bound, also at unused entries),
/// `CONSIM_STATUS_INVALID_ARGUMENT` (a zero size, a lower bound not below its upper bound),
/// `CONSIM_STATUS_CAPACITY_EXCEEDED` (D > 32, U > CONSIM_POLICY_MAX_ACTION, depth > 4,
/// width > 1024).
///
/// # Safety
/// `config` NULL or valid for reading one config; `out_bytes` NULL or valid for one `size_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_policy_footprint(
    config: *const consim_policy_config_t,
    out_bytes: *mut usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out_bytes) });
    // SAFETY: forwarded.
    let c = tri!(unsafe { input_value(config) });
    let slot = tri!(slot_of(&c));
    let Some(n) = handle::footprint::<PolicySlot>(slot.arena_floats()) else {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    };
    out.write(n);
    CONSIM_STATUS_OK
}

/// Creates a policy in `mem` (initial weights drawn from `config->seed`, identity input
/// scaling `m = 0`, `σ = 1`) and writes its handle to `*out_policy`. A trained policy's
/// weights, bounds and input scaling come in with `consim_policy_load`.
///
/// Errors: those of `consim_policy_footprint`, plus `CONSIM_STATUS_NULL_POINTER` (`mem`,
/// `out_policy`), `CONSIM_STATUS_MISALIGNED` (`mem` not aligned to `CONSIM_ALIGN`),
/// `CONSIM_STATUS_BUFFER_TOO_SMALL` (`mem_len` below the footprint). Nothing is written on
/// error.
///
/// # Safety
/// `mem` valid for writes of `mem_len` bytes and not holding another live object; `config`
/// valid for reading; `out_policy` valid for writing one pointer.
#[no_mangle]
pub unsafe extern "C" fn consim_policy_init(
    mem: *mut c_void,
    mem_len: usize,
    config: *const consim_policy_config_t,
    out_policy: *mut *mut consim_policy_t,
) -> consim_status_t {
    // SAFETY: forwarded.
    let c = tri!(unsafe { input_value(config) });
    let slot = tri!(slot_of(&c));
    let floats = slot.arena_floats();
    let make = |arena: &mut [f32]| {
        let a = split(&slot.shape, arena)?;
        a.std.fill(1.0);
        let mut rng = Rng::stream(c.seed, StreamId::IMITATION);
        mlp::init_params(&slot.shape, &mut rng, a.params).map_err(consim_status_t::from)?;
        Ok(slot)
    };
    // SAFETY: forwarded from this function's contract.
    unsafe { handle::init_with(mem, mem_len, floats, make, out_policy) }
}

/// De-initialises `policy`; later use gives `CONSIM_STATUS_INVALID_HANDLE`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`.
///
/// # Safety
/// `policy` NULL or pointing to memory given to `consim_policy_init`.
#[no_mangle]
pub unsafe extern "C" fn consim_policy_deinit(policy: *mut consim_policy_t) -> consim_status_t {
    // SAFETY: forwarded.
    unsafe { handle::deinit::<PolicySlot, _>(policy) }
}

/// The deterministic action `out_u[U] = (hi + lo)/2 + (hi − lo)/2 · tanh(r)` for the state
/// `x[D]` (state units), `r` the raw outputs of the network on `s = (x − m)/σ` (no dropout:
/// the deployed policy; the same bits as the rollout's policy step).
/// Bounded work: `P` multiply-adds. Same bits on every target. The policy's memory is not
/// changed (its activation scratch is zeroed again before returning).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_DIMENSION_MISMATCH`
/// (`x_len != D` or `u_len != U`), `CONSIM_STATUS_NON_FINITE` (NaN/inf in `x`, or a state so
/// large that the network overflows). `out_u` is written only on success.
///
/// # Safety
/// `policy` as for `consim_policy_deinit`; `x` valid for reading `x_len` floats; `out_u`
/// valid for writing `u_len` floats, not overlapping `x`.
#[no_mangle]
pub unsafe extern "C" fn consim_policy_act(
    policy: *mut consim_policy_t,
    x: *const f32,
    x_len: usize,
    out_u: *mut f32,
    u_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let x = tri!(unsafe { input(x, x_len) });
    // SAFETY: forwarded.
    let o = tri!(unsafe { output(out_u, u_len) });
    // SAFETY: forwarded.
    let (slot, arena) = tri!(unsafe { handle::get_with_arena::<PolicySlot, _>(policy) });
    let (d, u) = (slot.shape.n_in, slot.shape.n_out);
    if x.len() != d || o.len() != u {
        return CONSIM_STATUS_DIMENSION_MISMATCH;
    }
    tri_core!(ensure_finite(x));
    let ar = tri!(split(&slot.shape, arena));
    let (lo, hi) = slot.bounds();
    let pol = tri_core!(Policy::new(slot.shape, ar.params, lo, hi));
    let mut a = [0.0f32; CONSIM_POLICY_MAX_ACTION];
    let Some(a) = a.get_mut(..u) else {
        return CONSIM_STATUS_CORRUPT;
    };
    for ((o, v), (m, sd)) in
        ar.s.iter_mut()
            .zip(x)
            .zip(ar.mean.iter().zip(ar.std.iter()))
    {
        *o = (v - m) / sd;
    }
    let r = pol.act(ar.s, 1, None, ar.acts, a);
    // Scratch is zeroed after every call, as init leaves it, so no call (failed or not)
    // changes the object's bytes.
    ar.acts.fill(0.0);
    ar.s.fill(0.0);
    tri_core!(r);
    tri_core!(ensure_finite(a));
    for (dst, v) in o.iter_mut().zip(a.iter()) {
        *dst = *v;
    }
    CONSIM_STATUS_OK
}

/// Sets the policy's input scaling `s_i = (x_i − mean[i]) / std[i]` (state units; e.g. the
/// pooled mean and standard deviation of the expert's states, so the network sees inputs of
/// order one). `mean` and `std` hold `D` floats each.
///
/// Errors (the policy is then unchanged): `CONSIM_STATUS_NULL_POINTER`,
/// `CONSIM_STATUS_MISALIGNED`, `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`,
/// `CONSIM_STATUS_DIMENSION_MISMATCH` (`len != D`), `CONSIM_STATUS_NON_FINITE` (NaN/inf),
/// `CONSIM_STATUS_INVALID_ARGUMENT` (a scale `≤ 0`).
///
/// # Safety
/// `policy` as for `consim_policy_deinit`; `mean` and `std` valid for reading `len` floats.
#[no_mangle]
pub unsafe extern "C" fn consim_policy_set_input_scale(
    policy: *mut consim_policy_t,
    mean: *const f32,
    std: *const f32,
    len: usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let m = tri!(unsafe { input(mean, len) });
    // SAFETY: forwarded.
    let sd = tri!(unsafe { input(std, len) });
    // SAFETY: forwarded.
    let (slot, arena) = tri!(unsafe { handle::get_with_arena::<PolicySlot, _>(policy) });
    let ar = tri!(split(&slot.shape, arena));
    tri_core!(InputScale { mean: m, std: sd }.validate(slot.shape.n_in));
    for (o, v) in ar.mean.iter_mut().zip(m) {
        *o = *v;
    }
    for (o, v) in ar.std.iter_mut().zip(sd) {
        *o = *v;
    }
    CONSIM_STATUS_OK
}

/// Writes the bytes `consim_policy_save` writes for `policy` to `*out_bytes`:
/// `4·(12 + 2U + 2D + P)` (`CONSIM_POLICY_SAVE_BYTES` for equal widths).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`.
///
/// # Safety
/// `policy` as for `consim_policy_deinit`; `out_bytes` valid for writing one `size_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_policy_save_size(
    policy: *mut consim_policy_t,
    out_bytes: *mut usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let o = tri!(unsafe { Out::new(out_bytes) });
    // SAFETY: forwarded.
    let slot = tri!(unsafe { handle::get::<PolicySlot, _>(policy) });
    o.write(saved::saved_len(&slot.shape));
    CONSIM_STATUS_OK
}

/// Saves the policy (shape, action bounds, input scaling, weights) into `buf` in the layout of
/// `docs/policy-format.md` (magic "CSPL", version 1, CRC-32 last) and writes its length to
/// `*out_written`. The bytes are the same on every target; the policy is not changed.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_BUFFER_TOO_SMALL`
/// (`buf_len` below `consim_policy_save_size`; nothing written).
///
/// # Safety
/// `policy` as for `consim_policy_deinit`; `buf` valid for writing `buf_len` bytes;
/// `out_written` for one `size_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_policy_save(
    policy: *mut consim_policy_t,
    buf: *mut u8,
    buf_len: usize,
    out_written: *mut usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let b = tri!(unsafe { output(buf, buf_len) });
    // SAFETY: forwarded.
    let o = tri!(unsafe { Out::new(out_written) });
    // SAFETY: forwarded.
    let (slot, arena) = tri!(unsafe { handle::get_with_arena::<PolicySlot, _>(policy) });
    let ar = tri!(split(&slot.shape, arena));
    let (lo, hi) = slot.bounds();
    let pol = tri_core!(Policy::new(slot.shape, ar.params, lo, hi));
    let scale = InputScale {
        mean: ar.mean,
        std: ar.std,
    };
    let n = tri_core!(saved::save(&pol, &scale, b));
    o.write(n);
    CONSIM_STATUS_OK
}

/// Loads weights, action bounds and input scaling saved by `consim_policy_save` from a policy of the same
/// shape (possibly on another target): afterwards `consim_policy_act` gives the saved
/// policy's actions, bit for bit.
///
/// Errors (the policy is then unchanged, byte for byte): `CONSIM_STATUS_NULL_POINTER`,
/// `CONSIM_STATUS_MISALIGNED`, `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`,
/// `CONSIM_STATUS_BUFFER_TOO_SMALL` (shorter than header and checksum),
/// `CONSIM_STATUS_INVALID_ARGUMENT` (wrong magic or version, CRC mismatch, bounds not
/// increasing, an input scale `≤ 0`), `CONSIM_STATUS_DIMENSION_MISMATCH` (length differs from the recorded one —
/// truncated — or another shape), `CONSIM_STATUS_NON_FINITE` (a NaN/inf weight, bound or
/// scaling).
///
/// # Safety
/// `policy` as for `consim_policy_deinit`; `buf` valid for reading `buf_len` bytes, not
/// overlapping the policy's memory.
#[no_mangle]
pub unsafe extern "C" fn consim_policy_load(
    policy: *mut consim_policy_t,
    buf: *const u8,
    buf_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let b = tri!(unsafe { input(buf, buf_len) });
    // SAFETY: forwarded.
    let (slot, arena) = tri!(unsafe { handle::get_with_arena::<PolicySlot, _>(policy) });
    let u = slot.shape.n_out;
    let shape = slot.shape;
    let ar = tri!(split(&shape, arena));
    let (Some(low), Some(high)) = (slot.low.get_mut(..u), slot.high.get_mut(..u)) else {
        return CONSIM_STATUS_CORRUPT;
    };
    let parts = PolicyParts {
        params: ar.params,
        low,
        high,
        mean: ar.mean,
        std: ar.std,
    };
    tri_core!(saved::load(&shape, b, parts));
    CONSIM_STATUS_OK
}

/// A checked policy handle's parts, for the imitation loop (`ffi/src/imitation.rs`), which
/// optimises the parameters in place and sets the action box.
pub(crate) struct PolicyView<'a> {
    pub(crate) shape: MlpShape,
    pub(crate) params: &'a mut [f32],
    pub(crate) mean: &'a [f32],
    pub(crate) std: &'a [f32],
    pub(crate) low: &'a mut [f32],
    pub(crate) high: &'a mut [f32],
}

/// Opens a policy handle.
///
/// # Safety
/// As `handle::get_with_arena`.
pub(crate) unsafe fn view<'a>(h: *mut consim_policy_t) -> Result<PolicyView<'a>, consim_status_t> {
    // SAFETY: forwarded.
    let (slot, arena) = unsafe { handle::get_with_arena::<PolicySlot, _>(h)? };
    let shape = slot.shape;
    let u = shape.n_out;
    let ar = split(&shape, arena)?;
    let (Some(low), Some(high)) = (slot.low.get_mut(..u), slot.high.get_mut(..u)) else {
        return Err(CONSIM_STATUS_CORRUPT);
    };
    Ok(PolicyView {
        shape,
        params: ar.params,
        mean: ar.mean,
        std: ar.std,
        low,
        high,
    })
}
