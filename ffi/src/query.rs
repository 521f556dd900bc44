//! Query synthesis by trajectory optimisation (thesis section 5.4, after Sadigh et al.): the
//! C ABI of [`consim_core::query::synthesis`]. For a scenario and a posterior, finds the two
//! trajectories (shared start state, piecewise-constant steering/acceleration over
//! `intervals` control intervals, the scenario's NPC held fixed) that maximise information
//! gain, volume removal or the joint information of frozen segments, by multi-start bounded
//! L-BFGS with adjoint gradients, within a total evaluation budget.
//!
//! Memory: the caller gives a float workspace of `CONSIM_SYNTHESIS_WORK_FLOATS(horizon)`
//! floats (`consim_synthesis_work_floats`) and the output buffers; nothing is allocated.
//! The scenario's world and the optimiser's state live at the start of that workspace
//! (`CONSIM_SYNTHESIS_SCRATCH_FLOATS`), so the call needs less than 4 KB of stack.

use crate::check::{finite_fields, input_value, output, output_exact, Out};
use crate::handle;
use crate::posterior::consim_posterior_t;
use crate::status::consim_status_t::{self, *};
use consim_core::features::FEATURES;
use consim_core::query::synthesis::{
    synthesize_into_with, PairBuffers, SynthesisConfig, SynthesisScratch, SynthesisWork,
    MAX_HORIZON, MAX_INTERVALS,
};
use consim_core::query::{Acquisition, MAX_JOINT_SEGMENTS};
use consim_core::reward::{Posterior, PosteriorState};
use consim_core::scenario::Scenario;
use consim_core::sim::{Action, State, World};
use core::mem::{align_of, size_of};

/// Largest `intervals`.
pub const CONSIM_SYNTHESIS_MAX_INTERVALS: u32 = 10;
/// Largest `horizon` (steps).
pub const CONSIM_SYNTHESIS_MAX_HORIZON: u32 = 200;
/// Length of `segment_ends`.
pub const CONSIM_SYNTHESIS_MAX_SEGMENTS: u32 = 8;

const _: () = assert!(
    CONSIM_SYNTHESIS_MAX_INTERVALS as usize == MAX_INTERVALS
        && CONSIM_SYNTHESIS_MAX_HORIZON as usize == MAX_HORIZON
        && CONSIM_SYNTHESIS_MAX_SEGMENTS as usize == MAX_JOINT_SEGMENTS
);

/// Settings of `consim_query_synthesize`. Fill with `consim_synthesis_config_default`, then
/// change fields. Ranges (checked by `consim_query_synthesize`): `1 ≤ intervals ≤ 10`,
/// `intervals ≤ horizon ≤ 200` (0 = the scenario's 148), `starts ≥ 1`,
/// `evaluations ≥ starts`, lower ≤ upper bounds, control bounds within the car's
/// (|δ| ≤ π/4 rad, |a| ≤ 5 m/s²), start speeds within [0, v_max].
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct consim_synthesis_config_t {
    /// `CONSIM_SCENARIO_*` (0..=4).
    pub scenario: u32,
    /// Control intervals per trajectory (default 5).
    pub intervals: u32,
    /// Horizon in steps; 0 = the scenario's (148).
    pub horizon: u32,
    /// L-BFGS starts (default 3).
    pub starts: u32,
    /// Total objective evaluations over all starts (default 150).
    pub evaluations: u32,
    /// Objective, a `CONSIM_ACQUISITION_*` code: information gain (default), volume removal
    /// or joint information of the segments cut at `segment_ends` (eq. 5.12); random is
    /// rejected (no gradient).
    pub objective: u32,
    /// Segments for the joint-information objective, 1..=8.
    pub segments: u32,
    /// Segment ends (steps), strictly increasing, the last (`segment_ends[segments-1]`) equal
    /// to the horizon; only for the joint-information objective.
    pub segment_ends: [u32; 8],
    /// 1 = optimise the shared start state within `start_lower..start_upper`, 0 = use the
    /// scenario's start after the reset with `world_seed`.
    pub optimize_start: u32,
    /// Lower start bound `[x, y, θ, v]` (m, m, rad, m/s).
    pub start_lower: [f32; 4],
    /// Upper start bound.
    pub start_upper: [f32; 4],
    /// Lower control bound `[δ, a]` (rad, m/s²).
    pub control_lower: [f32; 2],
    /// Upper control bound `[δ, a]`.
    pub control_upper: [f32; 2],
    /// Seed of the random starts.
    pub seed: u64,
    /// Seed of the world reset (start jitter of the scenario).
    pub world_seed: u64,
}

/// Checks `c` and returns its scenario and the core settings.
pub(crate) fn core_config(
    c: &consim_synthesis_config_t,
) -> Result<(Scenario, SynthesisConfig), consim_status_t> {
    for f in [
        &c.start_lower[..],
        &c.start_upper,
        &c.control_lower,
        &c.control_upper,
    ] {
        finite_fields(f)?;
    }
    let sc = Scenario::from_u32(c.scenario).ok_or(CONSIM_STATUS_UNKNOWN_ENUM)?;
    let objective = Acquisition::from_u32(c.objective).ok_or(CONSIM_STATUS_UNKNOWN_ENUM)?;
    let mut cfg = settings(c, &sc.config().vehicle)?;
    cfg.objective = objective;
    // Random has no gradient (checked here, before the posterior is looked at; the other
    // settings are validated by the synthesis).
    if objective == Acquisition::Random {
        return Err(CONSIM_STATUS_INVALID_ARGUMENT);
    }
    Ok((sc, cfg))
}

/// What `consim_query_synthesize` keeps at the start of the caller's workspace instead of on
/// its stack (issue 14, item 1): the scenario's world (~1.9 KB) and the optimiser's state
/// (~9.4 KB, of which 4.6 KB are the joint-information objective's arrays).
#[repr(C)]
struct Scratch {
    world: World,
    optimiser: SynthesisScratch,
}

/// Floats at the start of the workspace of `consim_query_synthesize` that hold the
/// scenario's world and the optimiser's state (so that the call stays within 4 KB of stack
/// with every objective); included in `CONSIM_SYNTHESIS_WORK_FLOATS`. 1700 before the
/// joint-information objective's arrays moved here (ABI 4).
pub const CONSIM_SYNTHESIS_SCRATCH_FLOATS: usize = 2852;
const _: () = assert!(
    size_of::<Scratch>() <= CONSIM_SYNTHESIS_SCRATCH_FLOATS * size_of::<f32>()
        && align_of::<Scratch>() <= align_of::<f32>()
);

/// Floats a blank optimiser's state ([`optimiser_in`]) takes: the learner's synthesis
/// scratch (`consim_learner_next_query_synthesized`, at the end of a learner's arena when
/// its synthesis horizon is not 0; in `CONSIM_LEARNER_FOOTPRINT`).
pub const CONSIM_LEARNER_SYNTHESIS_SCRATCH_FLOATS: usize = 2340;
const _: () = assert!(
    size_of::<SynthesisScratch>() <= CONSIM_LEARNER_SYNTHESIS_SCRATCH_FLOATS * size_of::<f32>()
        && align_of::<SynthesisScratch>() <= align_of::<f32>()
);

/// A blank optimiser's state laid over `floats` (caller memory borrowed for the call,
/// instead of ~9.4 KB of stack); `CONSIM_STATUS_BUFFER_TOO_SMALL` if `floats` holds fewer
/// than [`CONSIM_LEARNER_SYNTHESIS_SCRATCH_FLOATS`].
pub(crate) fn optimiser_in(floats: &mut [f32]) -> Result<&mut SynthesisScratch, consim_status_t> {
    if floats.len() < CONSIM_LEARNER_SYNTHESIS_SCRATCH_FLOATS {
        return Err(CONSIM_STATUS_BUFFER_TOO_SMALL);
    }
    let p = floats.as_mut_ptr().cast::<SynthesisScratch>();
    // SAFETY: `p` points to at least CONSIM_LEARNER_SYNTHESIS_SCRATCH_FLOATS writable floats
    // borrowed exclusively for the returned lifetime (≥ size_of::<SynthesisScratch>() bytes,
    // and f32 alignment ≥ align_of::<SynthesisScratch>(): both checked at compile time); a
    // whole valid value (the all-zero blank, a memset) is written before the reference is
    // made, and the floats are not used as floats while it lives (the borrow).
    unsafe {
        p.write(SynthesisScratch::BLANK);
        Ok(&mut *p)
    }
}

/// Workspace floats of `consim_query_synthesize` for horizon `h` (≤ `MAX_HORIZON`).
const fn work_floats(h: usize) -> usize {
    CONSIM_SYNTHESIS_SCRATCH_FLOATS + SynthesisWork::floats_needed(h)
}

/// The core settings of `c` for a car `vehicle` (every field but `scenario`, `objective` and
/// `world_seed`; the objective is information gain).
pub(crate) fn settings(
    c: &consim_synthesis_config_t,
    vehicle: &consim_core::sim::VehicleParams,
) -> Result<SynthesisConfig, consim_status_t> {
    if c.optimize_start > 1 {
        return Err(CONSIM_STATUS_INVALID_ARGUMENT);
    }
    let mut cfg = SynthesisConfig::for_vehicle(vehicle);
    cfg.intervals = c.intervals;
    cfg.horizon = c.horizon;
    cfg.starts = c.starts;
    cfg.evaluations = c.evaluations;
    cfg.segments = c.segments;
    cfg.segment_ends = c.segment_ends;
    cfg.optimize_start = c.optimize_start == 1;
    cfg.start_lower = State::from_array(c.start_lower);
    cfg.start_upper = State::from_array(c.start_upper);
    let [dl, al] = c.control_lower;
    let [du, au] = c.control_upper;
    cfg.control_lower = Action::new(dl, al);
    cfg.control_upper = Action::new(du, au);
    cfg.seed = c.seed;
    Ok(cfg)
}

/// Fills `*out` with the defaults for scenario `scenario`: 5 intervals, the scenario's
/// horizon (0), 3 starts, 150 evaluations, information gain, 1 segment (ends all 0), fixed
/// start (bounds all 0), control bounds `±π/4` rad and `±5` m/s², seeds 0.
///
/// Errors: `CONSIM_STATUS_UNKNOWN_ENUM` (scenario), `CONSIM_STATUS_NULL_POINTER`,
/// `CONSIM_STATUS_MISALIGNED`.
///
/// # Safety
/// `out` NULL or valid for writing one `consim_synthesis_config_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_synthesis_config_default(
    scenario: u32,
    out: *mut consim_synthesis_config_t,
) -> consim_status_t {
    let Some(sc) = Scenario::from_u32(scenario) else {
        return CONSIM_STATUS_UNKNOWN_ENUM;
    };
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out) });
    let d = SynthesisConfig::for_vehicle(&sc.config().vehicle);
    out.write(consim_synthesis_config_t {
        scenario,
        intervals: d.intervals,
        horizon: d.horizon,
        starts: d.starts,
        evaluations: d.evaluations,
        objective: crate::posterior::CONSIM_ACQUISITION_INFORMATION_GAIN,
        segments: d.segments,
        segment_ends: d.segment_ends,
        optimize_start: 0,
        start_lower: [0.0; 4],
        start_upper: [0.0; 4],
        control_lower: d.control_lower.to_array(),
        control_upper: d.control_upper.to_array(),
        seed: 0,
        world_seed: 0,
    });
    CONSIM_STATUS_OK
}

/// Writes to `*out_floats` the workspace length `CONSIM_SYNTHESIS_WORK_FLOATS(horizon)` =
/// `CONSIM_SYNTHESIS_SCRATCH_FLOATS + 62·horizon + 96` floats that `consim_query_synthesize`
/// needs for `horizon` steps (use the scenario's 148 for `horizon = 0` configurations).
///
/// Errors: `CONSIM_STATUS_CAPACITY_EXCEEDED` (horizon above 200),
/// `CONSIM_STATUS_INVALID_ARGUMENT` (horizon 0), `CONSIM_STATUS_NULL_POINTER`,
/// `CONSIM_STATUS_MISALIGNED`.
///
/// # Safety
/// `out_floats` NULL or valid for writing one `size_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_synthesis_work_floats(
    horizon: u32,
    out_floats: *mut usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out_floats) });
    if horizon == 0 {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    }
    if horizon as usize > MAX_HORIZON {
        return CONSIM_STATUS_CAPACITY_EXCEEDED;
    }
    out.write(work_floats(horizon as usize));
    CONSIM_STATUS_OK
}

/// Synthesises a query for the scenario of `config` and the posterior `posterior` (its
/// dimension must be 5, the ConSim features): writes both trajectories — states
/// `x_0..x_H` (`[x, y, θ, v]` per step, `(H+1)·4` floats), controls `u_0..u_{H−1}`
/// (`[δ, a]`, `H·2`) and per-step features `φ_t = φ(x_{t+1}, npc_{t+1})` (`H·5`) — the query
/// `ψ = Φ_A − Φ_B` (5 floats, `psi_len == 5`) and the maximised objective value (nats for information
/// gain). `H` is `config->horizon` or the scenario's 148. Deterministic from the seeds. The
/// posterior is not changed.
///
/// Errors (no output is written): `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_UNKNOWN_ENUM` (scenario or objective),
/// `CONSIM_STATUS_INVALID_ARGUMENT` (the random objective, zero starts or budget, budget below starts, zero
/// intervals or more than the horizon, empty/inverted/out-of-range bounds, bad segment ends,
/// `optimize_start` not 0/1), `CONSIM_STATUS_NON_FINITE` (NaN/inf bounds; every start gave
/// a non-finite value), `CONSIM_STATUS_CAPACITY_EXCEEDED` (intervals above 10, horizon above
/// 200, segments above 8), `CONSIM_STATUS_DIMENSION_MISMATCH` (posterior dimension or
/// `psi_len` not 5),
/// `CONSIM_STATUS_BUFFER_TOO_SMALL` (workspace or an output buffer too short).
///
/// # Safety
/// `config` valid for reading; `posterior` as for `consim_posterior_deinit`; `work` valid
/// for writing `work_len` floats; `states_a`/`states_b` for `states_len`, `controls_a`/
/// `controls_b` for `controls_len`, `phi_a`/`phi_b` for `phi_len` floats, `psi` for `psi_len`
/// floats and `out_value` for one float; no output buffer overlaps another or the posterior.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_query_synthesize(
    config: *const consim_synthesis_config_t,
    posterior: *mut consim_posterior_t,
    work: *mut f32,
    work_len: usize,
    states_a: *mut f32,
    states_b: *mut f32,
    states_len: usize,
    controls_a: *mut f32,
    controls_b: *mut f32,
    controls_len: usize,
    phi_a: *mut f32,
    phi_b: *mut f32,
    phi_len: usize,
    psi: *mut f32,
    psi_len: usize,
    out_value: *mut f32,
) -> consim_status_t {
    // SAFETY: forwarded (the caller's promises of the # Safety section).
    let c = tri!(unsafe { input_value(config) });
    // SAFETY: forwarded.
    let work = tri!(unsafe { output(work, work_len) });
    // SAFETY: forwarded.
    let sa = tri!(unsafe { output(states_a, states_len) });
    // SAFETY: forwarded.
    let sb = tri!(unsafe { output(states_b, states_len) });
    // SAFETY: forwarded.
    let ca = tri!(unsafe { output(controls_a, controls_len) });
    // SAFETY: forwarded.
    let cb = tri!(unsafe { output(controls_b, controls_len) });
    // SAFETY: forwarded.
    let pa = tri!(unsafe { output(phi_a, phi_len) });
    // SAFETY: forwarded.
    let pb = tri!(unsafe { output(phi_b, phi_len) });
    // SAFETY: forwarded.
    let psi_out = tri!(unsafe { output_exact(psi, psi_len, FEATURES) });
    // SAFETY: forwarded.
    let value_out = tri!(unsafe { Out::new(out_value) });
    let (scenario, cfg) = tri!(core_config(&c));
    // SAFETY: forwarded.
    let (st, arena) = tri!(unsafe { handle::get_with_arena::<PosteriorState, _>(posterior) });
    let post = tri_core!(Posterior::attach(st.clone(), arena));
    if post.config().dim != FEATURES {
        return CONSIM_STATUS_DIMENSION_MISMATCH;
    }
    // Buffers are checked by the core before anything is written (the work arena is scratch).
    let Some((scratch, work)) = work.split_at_mut_checked(CONSIM_SYNTHESIS_SCRATCH_FLOATS) else {
        return CONSIM_STATUS_BUFFER_TOO_SMALL;
    };
    let mut ws = tri_core!(SynthesisWork::new(work));
    let scratch = scratch.as_mut_ptr().cast::<Scratch>();
    // SAFETY: `scratch` points to CONSIM_SYNTHESIS_SCRATCH_FLOATS writable floats borrowed
    // exclusively for this call (≥ size_of::<Scratch>() bytes, and f32 alignment ≥
    // align_of::<Scratch>(): both checked at compile time); a whole valid Scratch is written
    // before the reference is made, and the floats are not used as floats again in this call.
    // The two parts are written separately: the optimiser's blank is all zero bits (a
    // memset), the world's blank is the constant `consim_world_init` also writes.
    let Scratch { world, optimiser } = unsafe {
        core::ptr::addr_of_mut!((*scratch).world).write(World::BLANK);
        core::ptr::addr_of_mut!((*scratch).optimiser).write(SynthesisScratch::BLANK);
        &mut *scratch
    };
    // The scenario's world, built in place (it cannot fail for a checked configuration).
    tri_core!(world.init(&scenario));
    world.reset(c.world_seed);
    let h = cfg.effective_horizon(world.config().horizon);
    let short = sa.len() < (h + 1) * 4 || ca.len() < 2 * h || pa.len() < 5 * h;
    if short {
        return CONSIM_STATUS_BUFFER_TOO_SMALL;
    }
    let bufs = PairBuffers {
        states: [sa, sb],
        controls: [ca, cb],
        phi: [pa, pb],
        npc: &mut [],
    };
    let set = tri_core!(post.sample_set());
    let r = tri_core!(synthesize_into_with(
        world, &set, &cfg, &mut ws, bufs, optimiser
    ));
    psi_out.iter_mut().zip(r.psi).for_each(|(o, v)| *o = v);
    value_out.write(r.value);
    CONSIM_STATUS_OK
}
