//! `consim_world_t`: a ConSim scenario world in caller memory (thesis chapter 3): reset,
//! step, read state and observation, let the scripted expert drive, record trajectories.
//!
//! Arrays of states are `[x, y, heading, speed]` per step (m, m, rad, m/s), actions
//! `[steering, acceleration]` (rad, m/s²). Step `t` of a recorded trajectory holds the action
//! taken at time `t` and the ego/NPC states it led to.

use crate::check::{
    finite_fields, input, input_exact, input_value, optional_output_exact, output, output_exact,
    Out,
};
use crate::handle::{self, assert_layout, Object};
use crate::status::consim_status_t::{self, *};
use consim_core::scenario::{Scenario, ScenarioConfig};
use consim_core::sim::{Action, Expert, ExpertStyle, Observation, World, WorldConfig};
use core::ffi::c_void;

/// Bytes of memory a `consim_world_t` needs (equals `consim_world_footprint`, tested). The
/// world holds no pointers and no arena; this is a fixed size with room for growth.
pub const CONSIM_WORLD_FOOTPRINT: usize = 2048;

/// Scenario id: two-lane overtaking.
pub const CONSIM_SCENARIO_OVERTAKING: u32 = 0;
/// Scenario id: four lanes.
pub const CONSIM_SCENARIO_FOUR_LANES: u32 = 1;
/// Scenario id: lane merge.
pub const CONSIM_SCENARIO_MERGE: u32 = 2;
/// Scenario id: intersection with crossing traffic.
pub const CONSIM_SCENARIO_INTERSECTION: u32 = 3;
/// Scenario id: roundabout.
pub const CONSIM_SCENARIO_ROUNDABOUT: u32 = 4;

/// Observation id: the scenario's default (overtaking, four lanes, merge: NPC_Y;
/// intersection: NPC_XY; roundabout: NPC_DISTANCE).
pub const CONSIM_OBSERVATION_DEFAULT: u32 = 0;
/// Observation id: `[x, y, heading, speed, y_npc]`.
pub const CONSIM_OBSERVATION_NPC_Y: u32 = 1;
/// Observation id: `[x, y, heading, speed, d_npc]` (centre distance, m).
pub const CONSIM_OBSERVATION_NPC_DISTANCE: u32 = 2;
/// Observation id: `[x, y, heading, speed, x_npc, y_npc]`.
pub const CONSIM_OBSERVATION_NPC_XY: u32 = 3;
/// Longest observation (floats).
pub const CONSIM_OBSERVATION_MAX: usize = 6;

/// Flag of `consim_world_config_t.flags`: no random start jitter at reset (every seed gives
/// the configured start).
pub const CONSIM_WORLD_NO_JITTER: u32 = 1;

/// Configuration of a world: which scenario, and the few settings C callers change. All
/// other constants are the documented defaults of the scenario (lane width 4 m, car 5 × 2 m,
/// IDM a = 3, b = 5, s0 = 10 m, T = 1.5 s, δ = 4; features of section 6.2).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct consim_world_config_t {
    /// `CONSIM_SCENARIO_*` (0..=4).
    pub scenario: u32,
    /// Episode length in steps; 0 = default 148; at most 100000.
    pub horizon: u32,
    /// `CONSIM_OBSERVATION_*`.
    pub observation: u32,
    /// Bit set of `CONSIM_WORLD_*` flags; unknown bits give `CONSIM_STATUS_INVALID_ARGUMENT`.
    pub flags: u32,
    /// Time step in seconds, in (0, 1]; 0 = default 0.1.
    pub dt: f32,
}

/// Style of the scripted expert (thesis section 3.2); start from
/// `consim_expert_default_config`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct consim_expert_config_t {
    /// Cruise speed (m/s), > 0.
    pub target_speed: f32,
    /// Time headway behind a leader (s), ≥ 0.
    pub time_headway: f32,
    /// Overtaking / four lanes: start the lane change when the NPC is this close ahead (m).
    pub lane_change_distance: f32,
    /// Overtaking: return to the right lane once this far ahead of the NPC (m).
    pub return_gap: f32,
    /// Merge: centre distance to the NPC needed to merge (m).
    pub merge_gap: f32,
    /// Intersection / roundabout: time margin of gap acceptance (s).
    pub time_margin: f32,
    /// Standard deviation of Gaussian acceleration noise (m/s²), ≥ 0; 0 = deterministic.
    pub accel_noise: f32,
    /// Four lanes: the lane to end in (1..=3).
    pub target_lane: u32,
}

/// Converts a C world configuration to the core's, checking ids and ranges.
pub(crate) fn scenario_config(
    c: &consim_world_config_t,
) -> Result<ScenarioConfig, consim_status_t> {
    let scenario = Scenario::from_u32(c.scenario).ok_or(CONSIM_STATUS_UNKNOWN_ENUM)?;
    let mut cfg = scenario.config();
    cfg.observation = match c.observation {
        CONSIM_OBSERVATION_DEFAULT => cfg.observation,
        CONSIM_OBSERVATION_NPC_Y => Observation::NpcY,
        CONSIM_OBSERVATION_NPC_DISTANCE => Observation::NpcDistance,
        CONSIM_OBSERVATION_NPC_XY => Observation::NpcXY,
        _ => return Err(CONSIM_STATUS_UNKNOWN_ENUM),
    };
    if c.flags & !CONSIM_WORLD_NO_JITTER != 0 {
        return Err(CONSIM_STATUS_INVALID_ARGUMENT);
    }
    if c.flags & CONSIM_WORLD_NO_JITTER != 0 {
        cfg.npc_position_jitter = 0.0;
        cfg.npc_speed_jitter = 0.0;
        cfg.ego_speed_jitter = 0.0;
    }
    if c.horizon != 0 {
        cfg.horizon = c.horizon;
    }
    if !c.dt.is_finite() {
        return Err(CONSIM_STATUS_NON_FINITE);
    }
    if c.dt != 0.0 {
        cfg.vehicle.dt = c.dt;
    }
    cfg.validate().map_err(consim_status_t::from)?;
    Ok(cfg)
}

pub(crate) fn expert_style(
    world: &WorldConfig,
    c: &consim_expert_config_t,
) -> Result<ExpertStyle, consim_status_t> {
    finite_fields(&[
        c.target_speed,
        c.time_headway,
        c.lane_change_distance,
        c.return_gap,
        c.merge_gap,
        c.time_margin,
        c.accel_noise,
    ])?;
    let mut s = ExpertStyle::default_for(world);
    s.target_speed = c.target_speed;
    s.time_headway = c.time_headway;
    s.lane_change_distance = c.lane_change_distance;
    s.return_gap = c.return_gap;
    s.merge_gap = c.merge_gap;
    s.time_margin = c.time_margin;
    s.accel_noise = c.accel_noise;
    s.target_lane = c.target_lane;
    s.validate().map_err(consim_status_t::from)?;
    Ok(s)
}

/// Opaque handle of a scenario world; points into memory the caller owns.
pub struct consim_world_t {
    _private: [u8; 0],
}

impl Object for World {
    const MAGIC: u32 = 0xC515_0301;
    const HEADER_BYTES: usize = CONSIM_WORLD_FOOTPRINT;
}
const _: () = assert_layout::<World>();
impl handle::Blank for World {
    const BLANK: World = World::BLANK;
}

/// Writes the bytes a `consim_world_t` needs to `*out_bytes` (always `CONSIM_WORLD_FOOTPRINT`).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED` (`out_bytes`).
///
/// # Safety
/// `out_bytes` must be NULL or valid for writing one `size_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_world_footprint(out_bytes: *mut usize) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let out = tri!(unsafe { Out::new(out_bytes) });
    out.write(CONSIM_WORLD_FOOTPRINT);
    CONSIM_STATUS_OK
}

/// Fills `*out` with the default expert style of scenario `scenario`: target speed = the
/// scenario's speed limit (15, 15, 13, 10, 10 m/s), 1 s headway, lane change at 25 m, return
/// 12 m ahead, merge gap 15 m, time margin 1.5 s, noise 0.3 m/s², target lane 2.
///
/// Errors: `CONSIM_STATUS_UNKNOWN_ENUM` (scenario), `CONSIM_STATUS_NULL_POINTER`,
/// `CONSIM_STATUS_MISALIGNED`. `*out` is written only on success.
///
/// # Safety
/// `out` must be NULL or valid for writing one `consim_expert_config_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_expert_default_config(
    scenario: u32,
    out: *mut consim_expert_config_t,
) -> consim_status_t {
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out) });
    let Some(s) = Scenario::from_u32(scenario) else {
        return CONSIM_STATUS_UNKNOWN_ENUM;
    };
    let d = ExpertStyle::default_for(s);
    out.write(consim_expert_config_t {
        target_speed: d.target_speed,
        time_headway: d.time_headway,
        lane_change_distance: d.lane_change_distance,
        return_gap: d.return_gap,
        merge_gap: d.merge_gap,
        time_margin: d.time_margin,
        accel_noise: d.accel_noise,
        target_lane: d.target_lane,
    });
    CONSIM_STATUS_OK
}

/// Creates a world of `*config` in `mem`, reset with `seed`, and writes its handle to
/// `*out_world`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER` (`mem`, `config`, `out_world`),
/// `CONSIM_STATUS_MISALIGNED` (`mem` not aligned to `CONSIM_ALIGN`),
/// `CONSIM_STATUS_BUFFER_TOO_SMALL` (`mem_len < CONSIM_WORLD_FOOTPRINT`),
/// `CONSIM_STATUS_UNKNOWN_ENUM` (scenario or observation id), `CONSIM_STATUS_NON_FINITE`
/// (`dt`), `CONSIM_STATUS_INVALID_ARGUMENT` (horizon > 100000, dt outside (0, 1], unknown
/// flag bits). Nothing is written on error.
///
/// # Safety
/// `mem` valid for writes of `mem_len` bytes and not holding another live object; `config`
/// NULL or pointing to one `consim_world_config_t`; `out_world` NULL or valid for one pointer.
#[no_mangle]
pub unsafe extern "C" fn consim_world_init(
    mem: *mut c_void,
    mem_len: usize,
    config: *const consim_world_config_t,
    seed: u64,
    out_world: *mut *mut consim_world_t,
) -> consim_status_t {
    // SAFETY: forwarded.
    let c = tri!(unsafe { input_value(config) });
    let cfg = tri!(scenario_config(&c));
    // Built in place in `mem` (the ~1.9 KB world never passes through the stack).
    let fill = |w: &mut World| {
        w.init(&cfg).map_err(consim_status_t::from)?;
        w.reset(seed);
        Ok(())
    };
    // SAFETY: forwarded.
    unsafe { handle::init_in_place(mem, mem_len, fill, out_world) }
}

/// De-initialises `world`; later use gives `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`.
///
/// # Safety
/// `world` NULL or pointing to at least `CONSIM_WORLD_FOOTPRINT` readable, writable bytes.
#[no_mangle]
pub unsafe extern "C" fn consim_world_deinit(world: *mut consim_world_t) -> consim_status_t {
    // SAFETY: forwarded.
    unsafe { handle::deinit::<World, _>(world) }
}

/// Starts a new episode with `seed` (start jitter from the seed unless
/// `CONSIM_WORLD_NO_JITTER`). Same seed, same bits.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`.
///
/// # Safety
/// As `consim_world_deinit`.
#[no_mangle]
pub unsafe extern "C" fn consim_world_reset(
    world: *mut consim_world_t,
    seed: u64,
) -> consim_status_t {
    // SAFETY: forwarded.
    let w = tri!(unsafe { handle::get::<World, _>(world) });
    w.reset(seed);
    CONSIM_STATUS_OK
}

/// One step with `action[0..2]` = (steering rad, acceleration m/s²; clamped to ±π/4, ±5;
/// `action_len == 2`): the ego moves (kinematic bicycle), then the NPC (IDM), then collision
/// is checked. Writes the new observation to `obs[0..n]` (`obs_len ≥ n`, n = 5 or 6) and its
/// length to `*out_obs_len`, and `*out_done` = 1 if the episode is over (horizon or
/// collision), else 0.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_DIMENSION_MISMATCH` (`action_len != 2`),
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_BUFFER_TOO_SMALL` (`obs_len` below the
/// observation length), `CONSIM_STATUS_NON_FINITE` (NaN/inf action),
/// `CONSIM_STATUS_INVALID_ARGUMENT` (the episode is already over: reset first). The world
/// and the outputs are unchanged on error.
///
/// # Safety
/// `world` as `consim_world_deinit`; `action` NULL or `action_len` readable floats; `obs`
/// NULL or `obs_len` writable floats; `out_obs_len` NULL or one `size_t`; `out_done` NULL or
/// one `uint32_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_world_step(
    world: *mut consim_world_t,
    action: *const f32,
    action_len: usize,
    obs: *mut f32,
    obs_len: usize,
    out_obs_len: *mut usize,
    out_done: *mut u32,
) -> consim_status_t {
    // SAFETY: forwarded (each pointer checked by the helpers).
    let action = tri!(unsafe { input_exact(action, action_len, 2) });
    // SAFETY: as above.
    let obs = tri!(unsafe { output(obs, obs_len) });
    // SAFETY: as above.
    let out_len = tri!(unsafe { Out::new(out_obs_len) });
    // SAFETY: as above.
    let out_done = tri!(unsafe { Out::new(out_done) });
    // SAFETY: as above.
    let w = tri!(unsafe { handle::get::<World, _>(world) });
    let u = tri_core!(Action::from_slice(action));
    let n = w.config().observation.len();
    if obs.len() < n {
        return CONSIM_STATUS_BUFFER_TOO_SMALL;
    }
    let info = tri_core!(w.step(&u));
    let n = tri_core!(w.observation(obs));
    out_len.write(n);
    out_done.write(u32::from(info.done));
    CONSIM_STATUS_OK
}

/// Writes the ego state `[x, y, heading, speed]` to `out[0..4]` (`out_len == 4`) and the NPC
/// state to `npc_out[0..4]` (`npc_out_len == 4`; `npc_out` may be NULL to skip it, its
/// length is then ignored).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER` (`world`, `out`), `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_DIMENSION_MISMATCH` (`out_len` or, for a non-NULL `npc_out`,
/// `npc_out_len` other than 4), `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`.
/// Nothing is written on error.
///
/// # Safety
/// `world` as `consim_world_deinit`; `out` `out_len` writable floats; `npc_out` NULL or
/// `npc_out_len` writable floats.
#[no_mangle]
pub unsafe extern "C" fn consim_world_state(
    world: *mut consim_world_t,
    out: *mut f32,
    out_len: usize,
    npc_out: *mut f32,
    npc_out_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let out = tri!(unsafe { output_exact(out, out_len, 4) });
    // SAFETY: forwarded (NULL allowed).
    let npc_out = tri!(unsafe { optional_output_exact(npc_out, npc_out_len, 4) });
    // SAFETY: forwarded.
    let w = tri!(unsafe { handle::get::<World, _>(world) });
    // Element by element (no `copy_from_slice` panic path: the no-panic link proof).
    out.iter_mut()
        .zip(w.ego().to_array())
        .for_each(|(o, v)| *o = v);
    if let Some(n) = npc_out {
        n.iter_mut()
            .zip(w.npc_state().to_array())
            .for_each(|(o, v)| *o = v);
    }
    CONSIM_STATUS_OK
}

/// Writes the current observation to `obs[0..n]` and `n` (5 or 6) to `*out_len`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_BUFFER_TOO_SMALL` (`obs_len < n`).
/// Nothing is written on error.
///
/// # Safety
/// `world` as `consim_world_deinit`; `obs` `obs_len` writable floats; `out_len` one `size_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_world_observation(
    world: *mut consim_world_t,
    obs: *mut f32,
    obs_len: usize,
    out_len: *mut usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let obs = tri!(unsafe { output(obs, obs_len) });
    // SAFETY: forwarded.
    let out_len = tri!(unsafe { Out::new(out_len) });
    // SAFETY: forwarded.
    let w = tri!(unsafe { handle::get::<World, _>(world) });
    let n = tri_core!(w.observation(obs));
    out_len.write(n);
    CONSIM_STATUS_OK
}

/// Writes `*out_t` = steps since the reset, `*out_collided`, `*out_completed` (1/0): whether
/// the boxes have overlapped, whether the ego reached the scenario's goal.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`. Nothing is written on error.
///
/// # Safety
/// `world` as `consim_world_deinit`; each output one writable `uint32_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_world_status(
    world: *mut consim_world_t,
    out_t: *mut u32,
    out_collided: *mut u32,
    out_completed: *mut u32,
) -> consim_status_t {
    // SAFETY: forwarded.
    let t = tri!(unsafe { Out::new(out_t) });
    // SAFETY: forwarded.
    let c = tri!(unsafe { Out::new(out_collided) });
    // SAFETY: forwarded.
    let d = tri!(unsafe { Out::new(out_completed) });
    // SAFETY: forwarded.
    let w = tri!(unsafe { handle::get::<World, _>(world) });
    t.write(w.t());
    c.write(u32::from(w.collided()));
    d.write(u32::from(w.completed()));
    CONSIM_STATUS_OK
}

/// Checked output arrays of a trajectory (ego states, actions, NPC states) and their common
/// capacity in steps.
type TrajectoryOut<'a> = (&'a mut [f32], &'a mut [f32], &'a mut [f32], usize);

/// Checks the three trajectory outputs and returns their common step capacity.
///
/// # Safety
/// Each pointer NULL or valid for its length of writable floats.
unsafe fn trajectory_outputs<'a>(
    states: *mut f32,
    states_len: usize,
    actions: *mut f32,
    actions_len: usize,
    npc: *mut f32,
    npc_len: usize,
) -> Result<TrajectoryOut<'a>, consim_status_t> {
    // SAFETY: forwarded.
    let s = unsafe { output(states, states_len)? };
    // SAFETY: forwarded.
    let a = unsafe { output(actions, actions_len)? };
    // SAFETY: forwarded.
    let n = unsafe { output(npc, npc_len)? };
    let cap = (s.len() / 4).min(a.len() / 2).min(n.len() / 4);
    Ok((s, a, n, cap))
}

/// Copies `src` into the front of `dst` (element by element: no length assertion).
fn fill(dst: &mut [f32], src: &[f32]) {
    for (d, v) in dst.iter_mut().zip(src) {
        *d = *v;
    }
}

/// Runs `w` from its state with `policy` for up to `n` steps, writing each step into the
/// arrays; returns the number of steps (stops when the episode ends).
fn record(
    w: &mut World,
    n: usize,
    mut policy: impl FnMut(&World, usize) -> Action,
    states: &mut [f32],
    actions: &mut [f32],
    npc: &mut [f32],
) -> Result<usize, consim_status_t> {
    let mut k = 0;
    for i in 0..n {
        let (Some(s), Some(a), Some(p)) = (
            states.get_mut(4 * i..4 * i + 4),
            actions.get_mut(2 * i..2 * i + 2),
            npc.get_mut(4 * i..4 * i + 4),
        ) else {
            break;
        };
        let u = policy(w, k);
        let info = w.step(&u).map_err(consim_status_t::from)?;
        fill(s, &w.ego().to_array());
        fill(a, &u.to_array());
        fill(p, &w.npc_state().to_array());
        k += 1;
        if info.done {
            break;
        }
    }
    Ok(k)
}

/// Lets the scripted expert of style `*expert` (noise stream from `seed`) drive `world` from
/// its current state to the end of the episode, recording every step: ego states to
/// `states` (4 floats per step), actions to `actions` (2 per step), NPC states to `npc`
/// (4 per step); the number of steps to `*out_steps`. The world ends in the final state.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_NON_FINITE` (NaN/inf
/// in a style field), `CONSIM_STATUS_INVALID_ARGUMENT` (a style value out of range, or the
/// episode is already over), `CONSIM_STATUS_BUFFER_TOO_SMALL` (an array holds
/// fewer than the steps left in the episode). World and arrays are unchanged on error.
///
/// # Safety
/// `world` as `consim_world_deinit`; `expert` one readable `consim_expert_config_t`; each
/// array valid for its length of writable floats and not aliasing another; `out_steps` one
/// `size_t`.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_world_run_expert(
    world: *mut consim_world_t,
    expert: *const consim_expert_config_t,
    seed: u64,
    states: *mut f32,
    states_len: usize,
    actions: *mut f32,
    actions_len: usize,
    npc: *mut f32,
    npc_len: usize,
    out_steps: *mut usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let ex = tri!(unsafe { input_value(expert) });
    // SAFETY: forwarded.
    let (s, a, n, cap) =
        tri!(unsafe { trajectory_outputs(states, states_len, actions, actions_len, npc, npc_len) });
    // SAFETY: forwarded.
    let out_steps = tri!(unsafe { Out::new(out_steps) });
    // SAFETY: forwarded.
    let w = tri!(unsafe { handle::get::<World, _>(world) });
    let style = tri!(expert_style(w.config(), &ex));
    let mut e = tri_core!(Expert::new(&style, seed));
    if w.done() {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    }
    let left = w.steps_left() as usize;
    if cap < left {
        return CONSIM_STATUS_BUFFER_TOO_SMALL;
    }
    let mut copy = *w;
    let k = tri!(record(&mut copy, left, |w, _| e.act(w), s, a, n));
    *w = copy;
    out_steps.write(k);
    CONSIM_STATUS_OK
}

/// Steps `world` with the `n_actions` actions in `actions` (2 floats each), recording each
/// step's ego and NPC states (4 floats each) into `states` and `npc`; stops early when the
/// episode ends. Writes the number of steps taken to `*out_steps`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_EMPTY` (`n_actions == 0`),
/// `CONSIM_STATUS_BUFFER_TOO_SMALL` (`actions_len < 2·n_actions`, or `states`/`npc` hold fewer
/// than `n_actions` steps), `CONSIM_STATUS_NON_FINITE` (a NaN/inf action),
/// `CONSIM_STATUS_INVALID_ARGUMENT` (episode already over, or sizes overflow). World and
/// arrays are unchanged on error.
///
/// # Safety
/// `world` as `consim_world_deinit`; `actions` `actions_len` readable floats; `states`,
/// `npc` their lengths of writable floats, not aliasing; `out_steps` one `size_t`.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_world_rollout(
    world: *mut consim_world_t,
    actions: *const f32,
    actions_len: usize,
    n_actions: usize,
    states: *mut f32,
    states_len: usize,
    npc: *mut f32,
    npc_len: usize,
    out_steps: *mut usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let acts = tri!(unsafe { input(actions, actions_len) });
    // SAFETY: forwarded.
    let s = tri!(unsafe { output(states, states_len) });
    // SAFETY: forwarded.
    let n = tri!(unsafe { output(npc, npc_len) });
    // SAFETY: forwarded.
    let out_steps = tri!(unsafe { Out::new(out_steps) });
    // SAFETY: forwarded.
    let w = tri!(unsafe { handle::get::<World, _>(world) });
    if n_actions == 0 {
        return CONSIM_STATUS_EMPTY;
    }
    let Some(need2) = n_actions.checked_mul(2) else {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    };
    if s.len() / 4 < n_actions || n.len() / 4 < n_actions {
        return CONSIM_STATUS_BUFFER_TOO_SMALL;
    }
    let Some(acts) = acts.get(..need2) else {
        return CONSIM_STATUS_BUFFER_TOO_SMALL;
    };
    tri_core!(consim_core::error::ensure_finite(acts));
    if w.done() {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    }
    let mut copy = *w;
    let mut k = 0;
    // Index loop with `get` (no iterator adapters whose length arithmetic could keep a
    // division-by-zero panic path in the firmware build).
    for i in 0..n_actions {
        let (Some(st), Some(np), Some(a)) = (
            s.get_mut(4 * i..4 * i + 4),
            n.get_mut(4 * i..4 * i + 4),
            acts.get(2 * i..2 * i + 2),
        ) else {
            break;
        };
        let u = tri_core!(Action::from_slice(a));
        let info = tri_core!(copy.step(&u));
        fill(st, &copy.ego().to_array());
        fill(np, &copy.npc_state().to_array());
        k += 1;
        if info.done {
            break;
        }
    }
    *w = copy;
    out_steps.write(k);
    CONSIM_STATUS_OK
}
