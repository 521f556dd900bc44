//! `consim_features_*`: the reward features of thesis section 6.2 for states the caller
//! supplies (e.g. logged vehicle data): per step φ(x, u) and sums Φ over a step range
//! (eq. 5.3; segments, section 5.7). Five features per step, in this order: road border,
//! lane centre, speed, heading alignment, collision (see `consim_features_step`).
//!
//! Each call builds the scenario's road from `*config` in place on its stack (a few hundred
//! floating-point operations; one 1.5 KB road, within the 4 KB stack budget of every call);
//! the cost per step is one road query and five
//! exponentials or cosines. A road built once and borrowed — a scenario's or the caller's
//! own — is `consim_road_t` (`consim_road_features_*`, the same formulas and bits).

use crate::check::{input, input_exact, input_value, output, output_exact};
use crate::status::consim_status_t::{self, *};
use crate::world::{consim_world_config_t, scenario_config};
use consim_core::features::{FeatureMap, FEATURES};
use consim_core::road::Road;
use consim_core::sim::WorldSource;
use consim_core::sim::{Action, State};

/// Number of features per step (the core's `FEATURES`, checked at compile time).
pub const CONSIM_FEATURES: usize = 5;
const _: () = assert!(CONSIM_FEATURES == FEATURES);

/// The feature map of the scenario of `*c`, its road built in place over `road` (one road on
/// the caller's stack, no copies: issue 14, item 1).
fn scenario_features(
    c: *const consim_world_config_t,
    road: &mut Road,
) -> Result<FeatureMap, consim_status_t> {
    // SAFETY: the callers forward their own contract on `c` (NULL or one readable config).
    let c = unsafe { input_value(c)? };
    let cfg = scenario_config(&c)?;
    cfg.road_into(road)?;
    FeatureMap::new(cfg.feature_config()).map_err(consim_status_t::from)
}

/// Features of one step of the scenario of `*config`, written to `out[0..5]`:
/// 0 border `Σ_b exp(−d_b²/1 m²)` (the nearest border counts 1 off the road),
/// 1 lane centre `exp(−d²/(2·1 m²))`, 2 speed `((v − v_max)/v_max)²`,
/// 3 heading `cos(θ − θ_road)`, 4 collision `exp(−½(d_l²/3² + d_w²/1.2²))` in the ego's
/// heading frame. `ego` and `npc` are `[x, y, heading, speed]` (`ego_len == npc_len == 4`),
/// `action` `[steer, accel]` (`action_len == 2`), `out_len == 5`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_DIMENSION_MISMATCH` (a length other than 4, 2, 4, 5),
/// `CONSIM_STATUS_UNKNOWN_ENUM` (scenario/observation id), `CONSIM_STATUS_INVALID_ARGUMENT`
/// or `CONSIM_STATUS_NON_FINITE` (config values), `CONSIM_STATUS_NON_FINITE` (NaN/inf input).
/// `out` is written only on success.
///
/// # Safety
/// `config` one readable `consim_world_config_t`; `ego`, `action`, `npc` their length of
/// readable floats; `out` `out_len` writable floats.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_features_step(
    config: *const consim_world_config_t,
    ego: *const f32,
    ego_len: usize,
    action: *const f32,
    action_len: usize,
    npc: *const f32,
    npc_len: usize,
    out: *mut f32,
    out_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let step =
        tri!(unsafe { step_arrays(ego, ego_len, action, action_len, npc, npc_len, out, out_len) });
    let mut road = Road::BLANK;
    let map = tri!(scenario_features(config, &mut road));
    step.write(&road, &map)
}

/// The checked arrays of one `*_features_step` call (shared with `consim_road_features_step`).
pub(crate) struct StepArrays<'a> {
    ego: &'a [f32],
    action: &'a [f32],
    npc: &'a [f32],
    out: &'a mut [f32],
}

impl StepArrays<'_> {
    /// Checks the inputs are finite, computes φ on `road` and writes it to `out` (only on
    /// success).
    pub(crate) fn write(self, road: &Road, map: &FeatureMap) -> consim_status_t {
        let phi = tri_core!(map.phi(
            road,
            &tri_core!(State::from_slice(self.ego)),
            &tri_core!(Action::from_slice(self.action)),
            &tri_core!(State::from_slice(self.npc))
        ));
        // Element by element (a `copy_from_slice` of a checked-length slice keeps a panic
        // path the firmware's no-panic link proof rejects).
        self.out.iter_mut().zip(phi).for_each(|(o, v)| *o = v);
        CONSIM_STATUS_OK
    }
}

/// Checks the arrays of one `*_features_step` call: pointers, then the fixed lengths (4, 2,
/// 4, 5: `CONSIM_STATUS_DIMENSION_MISMATCH`); finiteness is checked by
/// [`StepArrays::write`], after the caller's own checks (configuration, handle).
///
/// # Safety
/// Each array NULL or its length of readable (`out`: writable) floats.
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn step_arrays<'a>(
    ego: *const f32,
    ego_len: usize,
    action: *const f32,
    action_len: usize,
    npc: *const f32,
    npc_len: usize,
    out: *mut f32,
    out_len: usize,
) -> Result<StepArrays<'a>, consim_status_t> {
    // SAFETY: forwarded.
    let e = unsafe { input_exact(ego, ego_len, 4)? };
    // SAFETY: forwarded.
    let a = unsafe { input_exact(action, action_len, 2)? };
    // SAFETY: forwarded.
    let n = unsafe { input_exact(npc, npc_len, 4)? };
    // SAFETY: forwarded.
    let out = unsafe { output_exact(out, out_len, FEATURES)? };
    Ok(StepArrays {
        ego: e,
        action: a,
        npc: n,
        out,
    })
}

/// Sum of the features over steps `[begin, end)` of a trajectory of `n_steps` steps given as
/// arrays: `ego` (4 floats per step), `actions` (2 per step), `npc` (4 per step); step `t`
/// pairs `ego[t]`, `actions[t]`, `npc[t]`. Writes Φ to `out[0..5]` (summed in step order;
/// `out_len == 5`).
///
/// Errors: as `consim_features_step`, plus `CONSIM_STATUS_EMPTY` (`n_steps == 0` or
/// `begin == end`), `CONSIM_STATUS_BUFFER_TOO_SMALL` (an array shorter than `n_steps` steps),
/// `CONSIM_STATUS_INVALID_ARGUMENT` (`begin > end` or `end > n_steps`),
/// `CONSIM_STATUS_DIMENSION_MISMATCH` (`out_len != 5`). `out` is written only on success.
///
/// # Safety
/// `config` one readable config; each array its length of readable floats; `out` `out_len`
/// writable floats.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_features_sum(
    config: *const consim_world_config_t,
    ego: *const f32,
    ego_len: usize,
    actions: *const f32,
    actions_len: usize,
    npc: *const f32,
    npc_len: usize,
    n_steps: usize,
    begin: usize,
    end: usize,
    out: *mut f32,
    out_len: usize,
) -> consim_status_t {
    let mut road = Road::BLANK;
    let map = tri!(scenario_features(config, &mut road));
    // SAFETY: forwarded.
    unsafe {
        sum(
            &road,
            &map,
            ego,
            ego_len,
            actions,
            actions_len,
            npc,
            npc_len,
            n_steps,
            begin,
            end,
            out,
            out_len,
        )
    }
}

/// `consim_features_sum` on a given road and feature map (shared with
/// `consim_road_features_sum`).
///
/// # Safety
/// Each array its length of readable floats (or NULL); `out` `out_len` writable floats (or
/// NULL).
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn sum(
    road: &Road,
    map: &FeatureMap,
    ego: *const f32,
    ego_len: usize,
    actions: *const f32,
    actions_len: usize,
    npc: *const f32,
    npc_len: usize,
    n_steps: usize,
    begin: usize,
    end: usize,
    out: *mut f32,
    out_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let e = tri!(unsafe { input(ego, ego_len) });
    // SAFETY: forwarded.
    let a = tri!(unsafe { input(actions, actions_len) });
    // SAFETY: forwarded.
    let n = tri!(unsafe { input(npc, npc_len) });
    // SAFETY: forwarded.
    let out = tri!(unsafe { output_exact(out, out_len, FEATURES) });
    let phi = tri_core!(map.sum_arrays(road, e, a, n, n_steps, begin, end));
    out.copy_from_slice(&phi);
    CONSIM_STATUS_OK
}

/// Features of every step of a trajectory given as arrays (as `consim_features_sum`),
/// written row by row to `out` (5 floats per step, `out_len ≥ 5·n_steps`).
///
/// Errors: as `consim_features_sum` (without the range errors), plus
/// `CONSIM_STATUS_BUFFER_TOO_SMALL` for `out_len < 5·n_steps`. `out` is written only on
/// success.
///
/// # Safety
/// As `consim_features_sum`; `out` `out_len` writable floats.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_features_per_step(
    config: *const consim_world_config_t,
    ego: *const f32,
    ego_len: usize,
    actions: *const f32,
    actions_len: usize,
    npc: *const f32,
    npc_len: usize,
    n_steps: usize,
    out: *mut f32,
    out_len: usize,
) -> consim_status_t {
    let mut road = Road::BLANK;
    let map = tri!(scenario_features(config, &mut road));
    // SAFETY: forwarded.
    unsafe {
        per_step(
            &road,
            &map,
            ego,
            ego_len,
            actions,
            actions_len,
            npc,
            npc_len,
            n_steps,
            out,
            out_len,
        )
    }
}

/// `consim_features_per_step` on a given road and feature map (shared with
/// `consim_road_features_per_step`).
///
/// # Safety
/// Each array its length of readable floats (or NULL); `out` `out_len` writable floats (or
/// NULL).
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn per_step(
    road: &Road,
    map: &FeatureMap,
    ego: *const f32,
    ego_len: usize,
    actions: *const f32,
    actions_len: usize,
    npc: *const f32,
    npc_len: usize,
    n_steps: usize,
    out: *mut f32,
    out_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let e = tri!(unsafe { input(ego, ego_len) });
    // SAFETY: forwarded.
    let a = tri!(unsafe { input(actions, actions_len) });
    // SAFETY: forwarded.
    let n = tri!(unsafe { input(npc, npc_len) });
    // SAFETY: forwarded.
    let out = tri!(unsafe { output(out, out_len) });
    // Validates everything (sizes, finiteness) before anything is written.
    tri_core!(map.sum_arrays(road, e, a, n, n_steps, 0, n_steps));
    tri_core!(map.phi_arrays(road, e, a, n, n_steps, out));
    CONSIM_STATUS_OK
}
