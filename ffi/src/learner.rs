//! `consim_learner_t`: the thesis' active preference-learning loop (chapter 6) as one object
//! in caller memory — one posterior, the open query's two trajectories, its segmentation and
//! what to ask. The core type is [`consim_core::learn::Learner`]; this file only checks C
//! arguments and forwards.
//!
//! Per iteration: `consim_learner_next_query_synthesized` / `_from_candidates` / `_from_pair`
//! opens a query; `consim_learner_query` says what to ask (the whole pair, every segment, or
//! one segment) and `consim_learner_question` gives each question's steps and ψ;
//! `consim_learner_answer` takes the answers; `consim_learner_goodness`, `_mean`,
//! `_covariance`, `_information` read the posterior. K-way queries (issue 20):
//! `consim_learner_answer_choice` and `_demonstrate` here, the synthesised K-way query and
//! its segmented form in [`crate::learner_choice`].
//!
//! Memory: `consim_learner_footprint` bytes (or `CONSIM_LEARNER_FOOTPRINT(...)`), aligned to
//! `CONSIM_ALIGN`: a header of `CONSIM_LEARNER_HEADER_BYTES`, then the arena: 16-byte rows
//! (states, the posterior, actions, features, segment ψ, candidate totals, synthesis work),
//! then `u32` words (segment ends, segmentation work).

use crate::check::{input, input_value, optional_output, output, Out};
use crate::handle::{self, assert_layout, footprint, Object};
use crate::posterior::{acquisition_of, consim_posterior_config_t};
use crate::query::{consim_synthesis_config_t, CONSIM_LEARNER_SYNTHESIS_SCRATCH_FLOATS};
use crate::segment::consim_segment_config_t;
use crate::status::consim_status_t::{self, *};
use consim_core::features::TrajectoryView;
use consim_core::learn::{
    Ask, Learner, LearnerConfig, LearnerState, Method, SelectivePair, DEFAULT_SAMPLES,
};
use consim_core::reward::misspecified::{UserModel, CELLS};
use consim_core::reward::{Answer, MAX_CHOICE, MAX_DIM};
use consim_core::scenario::Scenario;
use consim_core::sim::World;
use core::ffi::c_void;

/// Bytes of the fixed part of a `consim_learner_t` (before its arena).
pub const CONSIM_LEARNER_HEADER_BYTES: usize = 1024;
/// Method `consim_learner_config_t.method`: one answer about the whole pair (thesis (a)).
pub const CONSIM_LEARNER_METHOD_WHOLE: u32 = 0;
/// Method: one answer per segment of the pair (thesis (b), eq. 5.12).
pub const CONSIM_LEARNER_METHOD_EVERY: u32 = 1;
/// Method: one answer about the most informative segment (thesis (c), section 5.10).
pub const CONSIM_LEARNER_METHOD_SELECTIVE: u32 = 2;
/// Selective pair (synthesis with information gain): the pair maximises the information of
/// the whole ψ, then its most informative segment is asked (the thesis, section 5.4).
pub const CONSIM_SELECTIVE_PAIR_WHOLE_INFORMATION: u32 = 0;
/// Selective pair: the pair maximises the joint information of `selective_cuts` equal frozen
/// segments (segment-aware synthesis, the experiments' default).
pub const CONSIM_SELECTIVE_PAIR_JOINT_INFORMATION: u32 = 1;
/// User model `consim_learner_config_t.model`: the thesis' summing user with known β (eq.
/// 5.7; the default).
pub const CONSIM_LEARNER_MODEL_SUMMING: u32 = 0;
/// User model: the discount γ ∈ {0.9, 0.95, 0.98, 0.99, 1} of a myopic user unknown on a
/// grid, β known (issue 17; the learner's estimate is the grid posterior's).
pub const CONSIM_LEARNER_MODEL_GAMMA: u32 = 1;
/// User model: the rationality multiplier s ∈ {0.5, 1, 2, 4, 8} of β unknown, summed
/// features.
pub const CONSIM_LEARNER_MODEL_BETA: u32 = 2;
/// User model: γ and s unknown (all 25 cells).
pub const CONSIM_LEARNER_MODEL_GAMMA_BETA: u32 = 3;
/// Cells of the grid user models (`consim_learner_model_weights`): 5 discounts × 5
/// rationality multipliers, γ-major.
pub const CONSIM_LEARNER_MODEL_CELLS: u32 = 25;
/// `consim_learner_query_t.ask`: no query is open.
pub const CONSIM_LEARNER_ASK_NONE: u32 = 0;
/// Ask about the whole pair (one answer).
pub const CONSIM_LEARNER_ASK_WHOLE: u32 = 1;
/// Ask about every kept segment (`questions` answers, in segment order).
pub const CONSIM_LEARNER_ASK_EVERY: u32 = 2;
/// Ask about one segment (`chosen`; one answer).
pub const CONSIM_LEARNER_ASK_SEGMENT: u32 = 3;
/// Default number of posterior samples M (512; see the core's `learn` documentation).
pub const CONSIM_LEARNER_DEFAULT_SAMPLES: u32 = 512;
/// Largest `max_steps`.
pub const CONSIM_LEARNER_MAX_STEPS: u32 = 4096;
/// Largest number of segments of one query.
pub const CONSIM_LEARNER_MAX_SEGMENTS: u32 = 64;

const _: () = assert!(
    CONSIM_LEARNER_MODEL_CELLS as usize == consim_core::reward::misspecified::CELLS
        && CONSIM_LEARNER_DEFAULT_SAMPLES as usize == DEFAULT_SAMPLES
        && CONSIM_LEARNER_MAX_STEPS as usize == consim_core::learn::MAX_STEPS
        && CONSIM_LEARNER_MAX_SEGMENTS as usize == consim_core::learn::MAX_QUERY_SEGMENTS
);

/// Opaque handle of a learner; points into memory the caller owns.
pub struct consim_learner_t {
    _private: [u8; 0],
}

/// Configuration of a learner. Fill with `consim_learner_config_default`, then change
/// fields. Ranges (checked by `consim_learner_footprint` / `_init`): `method`
/// `CONSIM_LEARNER_METHOD_*`; `acquisition` `CONSIM_ACQUISITION_*` (random only for
/// candidate sets; joint information is not a pair acquisition, `CONSIM_STATUS_INVALID_ARGUMENT`:
/// the selective method's joint pair is `CONSIM_SELECTIVE_PAIR_*`); `selective_pair` `CONSIM_SELECTIVE_PAIR_*`; `1 ≤ selective_cuts ≤ 8`
/// and `≤ synthesis.horizon` (joint-information selective pair only); `0 < dt ≤ 10` s;
/// `1 ≤ max_steps ≤ 4096`; `max_candidates` 0 or `2..=1024`; `segmentation` as
/// `consim_segment_pair` with `max_segments ≤ 64` (0 = at most 64); `posterior` as
/// `consim_posterior_init`; `synthesis` as `consim_query_synthesize` except: `horizon` is the
/// synthesised length (steps, `≤ max_steps`, `≤ 200`), **0 disables synthesis** (no work
/// memory); `objective`, `segments`, `segment_ends`, `seed` and `world_seed` are ignored (set
/// per query); `scenario` gives the car whose control bounds apply; `model`
/// `CONSIM_LEARNER_MODEL_*` (a grid model needs strict answers, `posterior.delta == 0`,
/// else `CONSIM_STATUS_INVALID_ARGUMENT`); `model_samples` 0 (the posterior's M) or
/// `2..=65536`.
///
/// **User model** (`model`, issue 17): with a grid model the learner keeps, besides its
/// summing posterior, a grid posterior over w with the user's discount γ and/or rationality
/// multiplier unknown, fed the same answers with the discounted feature differences of the
/// asked steps; `consim_learner_mean`, `_covariance`, `_goodness` and `_alignment` read the
/// grid posterior, `consim_learner_model_weights` its cell weights. Its queries are chosen
/// under the grid model: the candidate pair and the selective segment by the information
/// gain (or volume removal) of their discounted differences with the answer probabilities
/// of the grid model, γ and β marginalised; a synthesised pair, with the information gain
/// objective, by the grid information gain of its discounted differences (the other
/// objectives on the grid posterior's particles); `consim_learner_information` stays the summing
/// posterior's. Supported: every method, acquisition and query source. Not supported:
/// `consim_learner_answer_deferred` (`CONSIM_STATUS_INVALID_ARGUMENT`), "about equal"
/// answers, answers past `posterior.evidence_capacity` (`CONSIM_STATUS_CAPACITY_EXCEEDED`:
/// the grid does not fold). Its memory is in `consim_learner_footprint` (not in
/// `CONSIM_LEARNER_FOOTPRINT`, which is the summing model's): `4·(C·(5·d + 1) + M_g·(d + 3 +
/// K) + 2·d² + 4·N·d)` more bytes (`C` the evidence capacity, `M_g` the grid's particles, `K`
/// its cells: 5, or 25 for `CONSIM_LEARNER_MODEL_GAMMA_BETA`; `N` = `max_candidates`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct consim_learner_config_t {
    /// `CONSIM_LEARNER_METHOD_*`.
    pub method: u32,
    /// `CONSIM_ACQUISITION_*` of the query pair.
    pub acquisition: u32,
    /// `CONSIM_SELECTIVE_PAIR_*`.
    pub selective_pair: u32,
    /// Equal frozen segments of the joint-information selective pair (default 3).
    pub selective_cuts: u32,
    /// Step of the trajectories (s), for the segmentation's attributes (default 0.1).
    pub dt: f32,
    /// Longest stored trajectory (steps; default 512).
    pub max_steps: u32,
    /// Largest candidate set (default 64).
    pub max_candidates: u32,
    /// Seed of the posterior's random streams.
    pub seed: u64,
    /// Segmentation of the query pair (default: speed range 1 m/s, heading range 0.1 rad,
    /// at least 10 steps, at most 8 segments, joint mode).
    pub segmentation: consim_segment_config_t,
    /// The posterior (default: dim 5, 512 samples, 1024 answers, β = 1, strict answers).
    pub posterior: consim_posterior_config_t,
    /// Synthesis settings (default: the library's, horizon 148).
    pub synthesis: consim_synthesis_config_t,
    /// `CONSIM_LEARNER_MODEL_*` (default summing).
    pub model: u32,
    /// Particles of a grid model's posterior (0, the default: `posterior.samples`).
    pub model_samples: u32,
}

/// The open query, as `consim_learner_query` reports it.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct consim_learner_query_t {
    /// `CONSIM_LEARNER_ASK_*` (`CONSIM_LEARNER_ASK_NONE` when no query is open).
    pub ask: u32,
    /// Answers `consim_learner_answer` needs (0 with no open query, or when every segment
    /// has ψ = 0: then an answer with k = 0 closes the query).
    pub questions: u32,
    /// Steps of trajectory A and B.
    pub length_a: u32,
    /// Steps of trajectory B.
    pub length_b: u32,
    /// Segments of the pair's segmentation (`consim_learner_segment_ends`).
    pub segments: u32,
    /// Kept segments (ψ_k ≠ 0).
    pub kept: u32,
    /// With `CONSIM_LEARNER_ASK_SEGMENT`: the asked segment (index into the segment ends).
    pub chosen: u32,
    /// 1 if the query was synthesised (NPC states available), else 0.
    pub synthesized: u32,
    /// Answers given so far (a k-segment answer counts k).
    pub answers: u32,
    /// Queries opened so far.
    pub queries: u32,
}

fn method_of(m: u32) -> Result<Method, consim_status_t> {
    Method::from_u32(m).ok_or(CONSIM_STATUS_UNKNOWN_ENUM)
}

pub(crate) fn to_core(c: &consim_learner_config_t) -> Result<LearnerConfig, consim_status_t> {
    let method = method_of(c.method)?;
    let acquisition = acquisition_of(c.acquisition)?;
    let selective_pair =
        SelectivePair::from_u32(c.selective_pair).ok_or(CONSIM_STATUS_UNKNOWN_ENUM)?;
    let sc = Scenario::from_u32(c.synthesis.scenario).ok_or(CONSIM_STATUS_UNKNOWN_ENUM)?;
    let segmentation = c.segmentation.to_core()?;
    let posterior = crate::posterior::to_core(&c.posterior)?;
    let synthesis = crate::query::settings(&c.synthesis, &sc.config().vehicle)?;
    if c.dt.is_nan() {
        return Err(CONSIM_STATUS_NON_FINITE);
    }
    let cfg = LearnerConfig {
        method,
        acquisition,
        selective_pair,
        selective_cuts: c.selective_cuts,
        segmentation,
        dt: c.dt,
        posterior,
        seed: c.seed,
        synthesis,
        max_steps: c.max_steps as usize,
        max_candidates: c.max_candidates as usize,
        model: UserModel::from_u32(c.model).ok_or(CONSIM_STATUS_UNKNOWN_ENUM)?,
        model_samples: c.model_samples as usize,
        model_queries: true,
    };
    cfg.validate().map_err(consim_status_t::from)?;
    Ok(cfg)
}

/// Floats of the synthesis scratch at the end of a learner's arena: the optimiser's state
/// of `consim_learner_next_query_synthesized` if synthesis is enabled, else none.
fn scratch_floats(cfg: &LearnerConfig) -> usize {
    if cfg.synthesis.horizon > 0 {
        CONSIM_LEARNER_SYNTHESIS_SCRATCH_FLOATS
    } else {
        0
    }
}

/// Floats of a learner's arena: `4·rows`, the words (same size as floats), then the
/// synthesis scratch.
fn arena_floats(cfg: &LearnerConfig) -> Option<usize> {
    cfg.rows_needed()
        .checked_mul(4)?
        .checked_add(Learner::words_for(cfg))?
        .checked_add(scratch_floats(cfg))
}

impl Object for LearnerState {
    const MAGIC: u32 = 0xC515_0701;
    const HEADER_BYTES: usize = CONSIM_LEARNER_HEADER_BYTES;
    fn arena_floats(&self) -> usize {
        arena_floats(self.config()).unwrap_or(0)
    }
}
const _: () = assert_layout::<LearnerState>();

fn footprint_of(cfg: &LearnerConfig) -> Result<usize, consim_status_t> {
    let floats = arena_floats(cfg).ok_or(CONSIM_STATUS_INVALID_ARGUMENT)?;
    footprint::<LearnerState>(floats).ok_or(CONSIM_STATUS_INVALID_ARGUMENT)
}

/// The parts of a learner's arena: rows, words, synthesis scratch.
type ArenaParts<'a> = (&'a mut [[f32; 4]], &'a mut [u32], &'a mut [f32]);

/// Views the arena of a learner of configuration `cfg` (`rows·4 + words + scratch` floats,
/// [`arena_floats`]) as (rows, words, scratch).
///
/// # Safety
/// `arena` must be the arena of a learner of configuration `cfg` (aligned for `f32`).
unsafe fn split<'a>(
    cfg: &LearnerConfig,
    arena: &'a mut [f32],
) -> Result<ArenaParts<'a>, consim_status_t> {
    let rows = cfg.rows_needed();
    let (r, rest) = arena
        .split_at_mut_checked(rows * 4)
        .ok_or(CONSIM_STATUS_BUFFER_TOO_SMALL)?;
    let (w, scratch) = rest
        .split_at_mut_checked(Learner::words_for(cfg))
        .ok_or(CONSIM_STATUS_BUFFER_TOO_SMALL)?;
    // SAFETY: `[f32; 4]` has the alignment of f32 and the size of 4 floats; `r` holds
    // exactly `4·rows` floats, so the cast slice covers the same bytes.
    let rows = unsafe { core::slice::from_raw_parts_mut(r.as_mut_ptr().cast::<[f32; 4]>(), rows) };
    // SAFETY: u32 has the size and alignment of f32 and every bit pattern is valid for both;
    // the slice covers the same bytes as `w`.
    let words = unsafe { core::slice::from_raw_parts_mut(w.as_mut_ptr().cast::<u32>(), w.len()) };
    Ok((rows, words, scratch))
}

/// Runs `f` on the learner attached in place to its handle slot (no copy of the state on
/// the stack) and writes the posterior's state back afterwards, whatever `f` returns: the
/// core learner's state is consistent after every call (unchanged when a check fails).
///
/// # Safety
/// `h` NULL or the memory given to `consim_learner_init`.
pub(crate) unsafe fn with_learner<R>(
    h: *mut consim_learner_t,
    f: impl FnOnce(&mut Learner<'_, &mut LearnerState>) -> Result<R, consim_status_t>,
) -> Result<R, consim_status_t> {
    // SAFETY: forwarded.
    unsafe { with_learner_scratch(h, |l, _| f(l)) }
}

/// As [`with_learner`], also lending `f` the learner's synthesis scratch (empty when its
/// synthesis is disabled).
///
/// # Safety
/// As [`with_learner`].
unsafe fn with_learner_scratch<R>(
    h: *mut consim_learner_t,
    f: impl FnOnce(&mut Learner<'_, &mut LearnerState>, &mut [f32]) -> Result<R, consim_status_t>,
) -> Result<R, consim_status_t> {
    // SAFETY: forwarded.
    let (st, arena) = unsafe { handle::get_with_arena::<LearnerState, _>(h)? };
    // The configuration is borrowed, not copied (a copy would put its ~250 B on the stack
    // of every learner call).
    // SAFETY: the arena of a live learner with this configuration.
    let (rows, words, scratch) = unsafe { split(st.config(), arena)? };
    // Used inside the Result: moving the learner out of it would copy its ~250 B (the
    // stack would hold it twice during the call).
    let mut attached = Learner::attach_in(st, rows, words);
    let l = match &mut attached {
        Ok(l) => l,
        Err(e) => return Err(consim_status_t::from(*e)),
    };
    let r = f(l, scratch);
    l.finish();
    r
}

/// Writes the experiments' configuration of `method` (`CONSIM_LEARNER_METHOD_*`) for the
/// car of `scenario` (`CONSIM_SCENARIO_*`) to `*out`: information gain, segment-aware
/// selective pair over 3 cuts, segmentation speed 1 m/s / heading 0.1 rad / at least 10
/// steps / at most 8 segments / joint, `dt` 0.1 s, posterior dim 5 with 512 samples and 1024
/// answers, synthesis defaults with horizon 148, trajectories up to 512 steps, up to 64
/// candidates, seed 0.
///
/// Errors: `CONSIM_STATUS_UNKNOWN_ENUM` (method, scenario), `CONSIM_STATUS_NULL_POINTER`,
/// `CONSIM_STATUS_MISALIGNED`. `*out` is written only on success.
///
/// # Safety
/// `out` NULL or valid for writing one `consim_learner_config_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_learner_config_default(
    method: u32,
    scenario: u32,
    out: *mut consim_learner_config_t,
) -> consim_status_t {
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out) });
    tri!(method_of(method));
    let Some(sc) = Scenario::from_u32(scenario) else {
        return CONSIM_STATUS_UNKNOWN_ENUM;
    };
    let core = LearnerConfig::experiment(
        Method::Whole,
        consim_core::segment::SegmentConfig::new(consim_core::segment::Criterion::none()),
        sc.config().vehicle.dt,
        consim_core::features::FEATURES,
    );
    let mut posterior = core::mem::MaybeUninit::<consim_posterior_config_t>::uninit();
    let p = &core.posterior;
    // SAFETY: a valid local out-pointer.
    tri!(unsafe {
        ok(crate::posterior::consim_posterior_config_default(
            p.dim as u32,
            p.samples as u32,
            p.evidence_capacity as u32,
            posterior.as_mut_ptr(),
        ))
    });
    let mut synthesis = core::mem::MaybeUninit::<consim_synthesis_config_t>::uninit();
    // SAFETY: a valid local out-pointer.
    tri!(unsafe {
        ok(crate::query::consim_synthesis_config_default(
            scenario,
            synthesis.as_mut_ptr(),
        ))
    });
    // SAFETY: both were written by the calls above, which returned OK.
    let (posterior, mut synthesis) = unsafe { (posterior.assume_init(), synthesis.assume_init()) };
    synthesis.horizon = core.synthesis.horizon;
    let mut epsilon = [-1.0f32; 3];
    epsilon[crate::segment::CONSIM_ATTRIBUTE_SPEED as usize] = 1.0;
    epsilon[crate::segment::CONSIM_ATTRIBUTE_HEADING as usize] = 0.1;
    out.write(consim_learner_config_t {
        method,
        acquisition: crate::posterior::CONSIM_ACQUISITION_INFORMATION_GAIN,
        selective_pair: CONSIM_SELECTIVE_PAIR_JOINT_INFORMATION,
        selective_cuts: core.selective_cuts,
        dt: core.dt,
        max_steps: core.max_steps as u32,
        max_candidates: core.max_candidates as u32,
        seed: 0,
        segmentation: consim_segment_config_t {
            epsilon,
            curvature_min_speed: crate::segment::CONSIM_SEGMENT_DEFAULT_CURVATURE_MIN_SPEED,
            min_length: 10,
            max_segments: 8,
            mode: crate::segment::CONSIM_SEGMENT_MODE_JOINT,
        },
        posterior,
        synthesis,
        model: CONSIM_LEARNER_MODEL_SUMMING,
        model_samples: 0,
    });
    CONSIM_STATUS_OK
}

fn ok(s: consim_status_t) -> Result<(), consim_status_t> {
    if s == CONSIM_STATUS_OK {
        Ok(())
    } else {
        Err(s)
    }
}

/// Writes the bytes of memory a learner with `*config` needs to `*out_bytes` (equal to
/// `CONSIM_LEARNER_FOOTPRINT(...)` of its sizes).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_ARGUMENT` (a field out of range), `CONSIM_STATUS_NON_FINITE` (a
/// NaN field), `CONSIM_STATUS_CAPACITY_EXCEEDED` (a size above its maximum),
/// `CONSIM_STATUS_UNKNOWN_ENUM` (an enumeration).
///
/// # Safety
/// `config` valid for reading one config; `out_bytes` valid for writing one `size_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_learner_footprint(
    config: *const consim_learner_config_t,
    out_bytes: *mut usize,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let c = tri!(unsafe { input_value(config) });
    // SAFETY: as above.
    let out = tri!(unsafe { Out::new(out_bytes) });
    let cfg = tri!(to_core(&c));
    out.write(tri!(footprint_of(&cfg)));
    CONSIM_STATUS_OK
}

/// Creates a learner in `mem` (at least the footprint, aligned to `CONSIM_ALIGN`): the
/// posterior's prior samples (seed `config->seed`), no open query.
///
/// Errors: as `consim_learner_footprint`, plus `CONSIM_STATUS_BUFFER_TOO_SMALL` (`mem_len`
/// below the footprint). Nothing is written on error.
///
/// # Safety
/// `mem` valid for writes of `mem_len` bytes and not holding another live object; `config`
/// valid for reading; `out_learner` valid for writing one pointer.
#[no_mangle]
pub unsafe extern "C" fn consim_learner_init(
    mem: *mut c_void,
    mem_len: usize,
    config: *const consim_learner_config_t,
    out_learner: *mut *mut consim_learner_t,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let c = tri!(unsafe { input_value(config) });
    let cfg = tri!(to_core(&c));
    // SAFETY: as above.
    let out = tri!(unsafe { Out::new(out_learner) });
    if mem.is_null() {
        return CONSIM_STATUS_NULL_POINTER;
    }
    if (mem as usize) % crate::version::CONSIM_ALIGN != 0 {
        return CONSIM_STATUS_MISALIGNED;
    }
    let need = tri!(footprint_of(&cfg));
    if mem_len < need {
        return CONSIM_STATUS_BUFFER_TOO_SMALL;
    }
    let floats = tri!(arena_floats(&cfg).ok_or(CONSIM_STATUS_INVALID_ARGUMENT));
    let mut h: *mut consim_learner_t = core::ptr::null_mut();
    // SAFETY: forwarded (mem, mem_len checked above); `h` is a valid local out-pointer.
    // `init_with` zeroes the footprint first, then the learner is built over its arena.
    let s = unsafe {
        handle::init_with(
            mem,
            mem_len,
            floats,
            |arena| {
                // `split` is sound here: `arena` is the one `init_with` formed for this
                // configuration (the enclosing unsafe block covers the call).
                let (rows, words, _) = split(&cfg, arena)?;
                Learner::new(cfg, rows, words)
                    .map(Learner::into_state)
                    .map_err(consim_status_t::from)
            },
            &mut h,
        )
    };
    if s == CONSIM_STATUS_OK {
        out.write(h);
    }
    s
}

/// De-initialises `learner`; later use gives `CONSIM_STATUS_INVALID_HANDLE`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`.
///
/// # Safety
/// `learner` NULL or the memory given to `consim_learner_init`.
#[no_mangle]
pub unsafe extern "C" fn consim_learner_deinit(learner: *mut consim_learner_t) -> consim_status_t {
    // SAFETY: forwarded.
    unsafe { handle::deinit::<LearnerState, _>(learner) }
}

/// Packed caller trajectories (C arrays): trajectory `i` has `lengths[i]` steps and occupies
/// the next `4·lengths[i]` states, `2·lengths[i]` actions and `d·lengths[i]` features of the
/// arrays (one after the other). Read as the core's one trajectory view (given features, no
/// road) by [`Packed::view`]; no array of views is built.
#[derive(Clone, Copy)]
pub(crate) struct Packed<'t> {
    states: &'t [[f32; 4]],
    actions: &'t [f32],
    features: &'t [f32],
    lengths: &'t [u32],
    dim: usize,
}

/// The four C arrays of packed candidates as the caller gave them, read by
/// [`PackedArrays::read`] and checked against each other by [`PackedArrays::packed`].
#[derive(Clone, Copy)]
pub(crate) struct PackedArrays<'t> {
    states: &'t [f32],
    actions: &'t [f32],
    features: &'t [f32],
    lengths: &'t [u32],
}

impl<'t> PackedArrays<'t> {
    /// Reads `states`, `actions`, `features` (floats) and `lengths` (`n` counts), in that
    /// order (the first NULL, misaligned or oversized one gives its status).
    ///
    /// # Safety
    /// Each pointer NULL or valid for reading its length of elements for `'t`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) unsafe fn read(
        states: *const f32,
        states_len: usize,
        actions: *const f32,
        actions_len: usize,
        features: *const f32,
        features_len: usize,
        lengths: *const u32,
        n: usize,
    ) -> Result<Self, consim_status_t> {
        // SAFETY: each pointer with its length, forwarded from this function's contract.
        unsafe {
            Ok(PackedArrays {
                states: input(states, states_len)?,
                actions: input(actions, actions_len)?,
                features: input(features, features_len)?,
                lengths: input(lengths, n)?,
            })
        }
    }

    /// The packed trajectories of `dim` features per step ([`Packed::new`]).
    pub(crate) fn packed(self, dim: usize) -> Result<Packed<'t>, consim_status_t> {
        Packed::new(self.states, self.actions, self.features, self.lengths, dim)
    }
}

impl<'t> Packed<'t> {
    /// Checks that the array lengths are the sums the lengths imply.
    pub(crate) fn new(
        states: &'t [f32],
        actions: &'t [f32],
        features: &'t [f32],
        lengths: &'t [u32],
        dim: usize,
    ) -> Result<Self, consim_status_t> {
        let steps = lengths
            .iter()
            .try_fold(0usize, |a, &n| a.checked_add(n as usize));
        let fits = |len: usize, per: usize| steps.and_then(|s| s.checked_mul(per)) == Some(len);
        let states = crate::check::rows::<4>(states)?;
        if !(fits(states.len(), 1) && fits(actions.len(), 2) && fits(features.len(), dim)) {
            return Err(CONSIM_STATUS_DIMENSION_MISMATCH);
        }
        Ok(Packed {
            states,
            actions,
            features,
            lengths,
            dim,
        })
    }

    /// Trajectory `i` (`O(i)`: its offset is the sum of the lengths before it).
    pub(crate) fn view(&self, i: usize) -> consim_core::Result<TrajectoryView<'t>> {
        let before: usize = self.lengths.iter().take(i).map(|&n| n as usize).sum();
        let n = *self
            .lengths
            .get(i)
            .ok_or(consim_core::Error::InvalidArgument)? as usize;
        let (d, e) = (self.dim, before + n);
        match (
            self.states.get(before..e),
            self.actions.get(2 * before..2 * e),
            self.features.get(d * before..d * e),
        ) {
            (Some(s), Some(a), Some(f)) => TrajectoryView::from_features(s, a, f, d),
            _ => Err(consim_core::Error::DimensionMismatch),
        }
    }
}

/// Opens a query on the best pair of `n` caller trajectories under the configured
/// acquisition (exhaustive over all pairs; with `CONSIM_ACQUISITION_RANDOM` a random pair
/// from the posterior's query stream), writes the chosen indices (`first < second`; A =
/// first) to `*out_first`, `*out_second`, stores both trajectories, segments them and decides
/// what to ask (`consim_learner_query`). An open query is replaced.
///
/// Trajectories are packed one after the other: trajectory `i` has `lengths[i]` steps and
/// takes the next `4·lengths[i]` floats of `states` (post-step `[x, y, θ, v]`, m, m, rad,
/// m/s), `2·lengths[i]` of `actions` (`[δ, a]`, rad, m/s²) and `dim·lengths[i]` of
/// `features` (per-step features φ_t, eq. 5.3); the array lengths must equal the sums.
///
/// Errors (nothing changes, except for the segmentation errors below):
/// `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`, `CONSIM_STATUS_INVALID_HANDLE`,
/// `CONSIM_STATUS_INVALID_ARGUMENT` (`n < 2`; a feature total with norm above 5·10^5),
/// `CONSIM_STATUS_CAPACITY_EXCEEDED` (`n > max_candidates` or `n > CONSIM_LEARNER_MAX_CANDIDATES`, a trajectory longer than
/// `max_steps`), `CONSIM_STATUS_EMPTY` (a trajectory of 0 steps),
/// `CONSIM_STATUS_DIMENSION_MISMATCH` (array lengths), `CONSIM_STATUS_NON_FINITE`. After the
/// pair is stored, a segmentation that cannot be met (`CONSIM_STATUS_INVALID_ARGUMENT`, e.g.
/// fewer steps than `min_length`; `CONSIM_STATUS_CAPACITY_EXCEEDED`, more than 64 segments)
/// leaves no query open; the posterior never changes.
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; each array valid for reading its length.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_learner_next_query_from_candidates(
    learner: *mut consim_learner_t,
    states: *const f32,
    states_len: usize,
    actions: *const f32,
    actions_len: usize,
    features: *const f32,
    features_len: usize,
    lengths: *const u32,
    n: usize,
    out_first: *mut u32,
    out_second: *mut u32,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let arrays = tri!(unsafe {
        PackedArrays::read(
            states,
            states_len,
            actions,
            actions_len,
            features,
            features_len,
            lengths,
            n,
        )
    });
    // SAFETY: as above.
    let o1 = tri!(unsafe { Out::new(out_first) });
    // SAFETY: as above.
    let o2 = tri!(unsafe { Out::new(out_second) });
    // SAFETY: forwarded.
    let (i, j) = tri!(unsafe {
        with_learner(learner, |l| {
            if n < 2 {
                return Err(CONSIM_STATUS_INVALID_ARGUMENT);
            }
            if n > CONSIM_LEARNER_MAX_CANDIDATES {
                return Err(CONSIM_STATUS_CAPACITY_EXCEEDED);
            }
            let p = arrays.packed(l.config().dim())?;
            l.next_query_from_candidates_with(n, |i| p.view(i))
                .map_err(consim_status_t::from)
        })
    });
    o1.write(i as u32);
    o2.write(j as u32);
    CONSIM_STATUS_OK
}

/// Largest candidate set of one C call.
pub const CONSIM_LEARNER_MAX_CANDIDATES: usize = 64;

/// Opens a query on the caller's pair: A has `length_a` steps, B `length_b`, packed one
/// after the other in `states`, `actions`, `features` as for
/// `consim_learner_next_query_from_candidates`. Stores both, segments them and decides what
/// to ask. An open query is replaced.
///
/// Errors: as `consim_learner_next_query_from_candidates` (without the candidate count).
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; each array valid for reading its length.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_learner_next_query_from_pair(
    learner: *mut consim_learner_t,
    states: *const f32,
    states_len: usize,
    actions: *const f32,
    actions_len: usize,
    features: *const f32,
    features_len: usize,
    length_a: u32,
    length_b: u32,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let (s, a, f) = tri!(unsafe {
        (|| {
            Ok((
                input(states, states_len)?,
                input(actions, actions_len)?,
                input(features, features_len)?,
            ))
        })()
    });
    // SAFETY: forwarded.
    tri!(unsafe {
        with_learner(learner, |l| {
            let lengths = [length_a, length_b];
            let p = Packed::new(s, a, f, &lengths, l.config().dim())?;
            l.next_query_from_pair(&p.view(0)?, &p.view(1)?)
                .map_err(consim_status_t::from)
        })
    });
    CONSIM_STATUS_OK
}

/// Opens a query on a pair synthesised from the current state of `world` (its ego and NPC
/// states are the start; thesis section 5.4, as `consim_query_synthesize`) with the
/// configured synthesis settings, the objective of the method and acquisition (volume
/// removal; joint information of `selective_cuts` equal segments for the segment-aware
/// selective pair; else information gain) and starts seeded by `seed`. Both trajectories
/// have `synthesis.horizon` steps; the NPC states are kept (`consim_learner_npc`). An open
/// query is replaced. `world` is not changed.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE` (`learner` or `world`), `CONSIM_STATUS_INVALID_ARGUMENT`
/// (synthesis disabled, `CONSIM_ACQUISITION_RANDOM`, settings out of range for the world's
/// car), `CONSIM_STATUS_DIMENSION_MISMATCH` (posterior dim ≠ 5), `CONSIM_STATUS_NON_FINITE`
/// (every start failed): nothing changes. After the synthesis, a segmentation that cannot
/// be met leaves no query open (as `consim_learner_next_query_from_candidates`).
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; `world` NULL or the memory given to
/// `consim_world_init`.
#[no_mangle]
pub unsafe extern "C" fn consim_learner_next_query_synthesized(
    learner: *mut consim_learner_t,
    world: *mut crate::world::consim_world_t,
    seed: u64,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let w: &World = tri!(unsafe { handle::get::<World, _>(world) });
    // The world is borrowed in place (no ~1.9 KB copy on the stack: a world handle's memory
    // is not the learner's, whose tag differs), the optimiser's state lives in the learner's
    // synthesis scratch (issue 14: the firmware's 4 KB of stack).
    // SAFETY: forwarded.
    tri!(unsafe {
        with_learner_scratch(learner, |l, scratch| {
            if l.config().synthesis.horizon == 0 {
                return Err(CONSIM_STATUS_INVALID_ARGUMENT);
            }
            let opt = crate::query::optimiser_in(scratch)?;
            l.next_query_synthesized_with(w, seed, opt)
                .map_err(consim_status_t::from)
        })
    });
    CONSIM_STATUS_OK
}

/// Writes the open query's description to `*out` (`ask = CONSIM_LEARNER_ASK_NONE` and zero
/// sizes when none is open; the answer and query counts always).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`.
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; `out` valid for writing one
/// `consim_learner_query_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_learner_query(
    learner: *mut consim_learner_t,
    out: *mut consim_learner_query_t,
) -> consim_status_t {
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out) });
    // SAFETY: forwarded.
    let q = tri!(unsafe {
        with_learner(learner, |l| {
            let len = |k| l.trajectory(k).map_or(0, |t| t.len() as u32);
            let (ask, chosen) = match l.ask() {
                None => (CONSIM_LEARNER_ASK_NONE, 0),
                Some(Ask::Whole) => (CONSIM_LEARNER_ASK_WHOLE, 0),
                Some(Ask::Every) => (CONSIM_LEARNER_ASK_EVERY, 0),
                Some(Ask::Segment(_)) => (
                    CONSIM_LEARNER_ASK_SEGMENT,
                    l.question_segment(0).unwrap_or(0) as u32,
                ),
            };
            Ok(consim_learner_query_t {
                ask,
                questions: l.questions() as u32,
                length_a: len(0),
                length_b: len(1),
                segments: l.segment_ends().len() as u32,
                kept: l.segments() as u32,
                chosen,
                synthesized: u32::from(!l.npc().is_empty()),
                answers: l.answers(),
                queries: l.state().queries(),
            })
        })
    });
    out.write(q);
    CONSIM_STATUS_OK
}

/// Copies trajectory `which` (0 = A, 1 = B) of the open query: its `n` post-step states
/// (`4n` floats), actions (`2n`) and per-step features (`dim·n`) into the arrays that are
/// not NULL (each at least that long), and `n` to `*out_n`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER` (`out_n`), `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_EMPTY` (no open query),
/// `CONSIM_STATUS_INVALID_ARGUMENT` (`which > 1`), `CONSIM_STATUS_BUFFER_TOO_SMALL`.
/// Nothing is written on error.
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; each non-NULL array valid for writing its
/// length; `out_n` valid for writing one `size_t`.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_learner_trajectory(
    learner: *mut consim_learner_t,
    which: u32,
    states: *mut f32,
    states_len: usize,
    actions: *mut f32,
    actions_len: usize,
    features: *mut f32,
    features_len: usize,
    out_n: *mut usize,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let (so, ao, fo) = tri!(unsafe {
        (|| {
            Ok((
                optional_output(states, states_len)?,
                optional_output(actions, actions_len)?,
                optional_output(features, features_len)?,
            ))
        })()
    });
    // SAFETY: as above.
    let on = tri!(unsafe { Out::new(out_n) });
    if which > 1 {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    }
    // SAFETY: forwarded.
    let n = tri!(unsafe {
        with_learner(learner, |l| {
            let t = l.trajectory(which as usize).ok_or(CONSIM_STATUS_EMPTY)?;
            let pairs: [(Option<&mut [f32]>, &[f32]); 3] = [
                (so, t.states().as_flattened()),
                (ao, t.actions()),
                (fo, t.phi()),
            ];
            if pairs
                .iter()
                .any(|(o, s)| o.as_ref().is_some_and(|o| o.len() < s.len()))
            {
                return Err(CONSIM_STATUS_BUFFER_TOO_SMALL);
            }
            for (o, s) in pairs {
                if let Some(o) = o {
                    o.iter_mut().zip(s).for_each(|(d, v)| *d = *v);
                }
            }
            Ok(t.len())
        })
    });
    on.write(n);
    CONSIM_STATUS_OK
}

/// Copies the NPC states after each step (`4n` floats, shared by A and B) of a synthesised
/// open query into `npc` (at least `4n`), and `n` to `*out_n` (0 and nothing copied for a
/// query on caller trajectories).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_EMPTY` (no open query),
/// `CONSIM_STATUS_BUFFER_TOO_SMALL`. Nothing is written on error.
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; `npc` valid for writing `npc_len` floats;
/// `out_n` for one `size_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_learner_npc(
    learner: *mut consim_learner_t,
    npc: *mut f32,
    npc_len: usize,
    out_n: *mut usize,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let o = tri!(unsafe { output(npc, npc_len) });
    // SAFETY: as above.
    let on = tri!(unsafe { Out::new(out_n) });
    // SAFETY: forwarded.
    let n = tri!(unsafe {
        with_learner(learner, |l| {
            if l.ask().is_none() {
                return Err(CONSIM_STATUS_EMPTY);
            }
            let s = l.npc();
            let dst = o.get_mut(..s.len()).ok_or(CONSIM_STATUS_BUFFER_TOO_SMALL)?;
            dst.iter_mut().zip(s).for_each(|(o, v)| *o = *v);
            Ok(s.len() / 4)
        })
    });
    on.write(n);
    CONSIM_STATUS_OK
}

/// Copies the segment ends of the open query's segmentation (`e_0 < … < e_{K−1}`, step
/// indices; one end `min(n_A, n_B)` for the whole method or a pair of unequal lengths) into
/// `ends` (at least K) and K to `*out_k`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_EMPTY` (no open query),
/// `CONSIM_STATUS_BUFFER_TOO_SMALL`. Nothing is written on error.
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; `ends` valid for writing `ends_len` words;
/// `out_k` for one `size_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_learner_segment_ends(
    learner: *mut consim_learner_t,
    ends: *mut u32,
    ends_len: usize,
    out_k: *mut usize,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let o = tri!(unsafe { output(ends, ends_len) });
    // SAFETY: as above.
    let ok_ = tri!(unsafe { Out::new(out_k) });
    // SAFETY: forwarded.
    let k = tri!(unsafe {
        with_learner(learner, |l| {
            if l.ask().is_none() {
                return Err(CONSIM_STATUS_EMPTY);
            }
            let e = l.segment_ends();
            let dst = o.get_mut(..e.len()).ok_or(CONSIM_STATUS_BUFFER_TOO_SMALL)?;
            dst.iter_mut().zip(e).for_each(|(o, v)| *o = *v);
            Ok(e.len())
        })
    });
    ok_.write(k);
    CONSIM_STATUS_OK
}

/// Question `i` (`i < questions`) of the open query: its steps `[*out_start, *out_end)` (of
/// both trajectories) and its feature difference ψ into `psi` (`psi_len == dim`; eq. 5.6,
/// or ψ_k of a segment).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_EMPTY` (no open query),
/// `CONSIM_STATUS_INVALID_ARGUMENT` (`i ≥ questions`), `CONSIM_STATUS_DIMENSION_MISMATCH`
/// (`psi_len != dim`). Nothing is written on error.
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; `psi` valid for writing `psi_len` floats;
/// `out_start`, `out_end` for one `uint32_t` each.
#[no_mangle]
pub unsafe extern "C" fn consim_learner_question(
    learner: *mut consim_learner_t,
    i: u32,
    out_start: *mut u32,
    out_end: *mut u32,
    psi: *mut f32,
    psi_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let o = tri!(unsafe { output(psi, psi_len) });
    // SAFETY: as above.
    let os = tri!(unsafe { Out::new(out_start) });
    // SAFETY: as above.
    let oe = tri!(unsafe { Out::new(out_end) });
    // SAFETY: forwarded.
    let (s, e) = tri!(unsafe {
        with_learner(learner, |l| {
            if l.ask().is_none() {
                return Err(CONSIM_STATUS_EMPTY);
            }
            let q = l
                .question(i as usize)
                .ok_or(CONSIM_STATUS_INVALID_ARGUMENT)?;
            if o.len() != q.psi.len() {
                return Err(CONSIM_STATUS_DIMENSION_MISMATCH);
            }
            o.iter_mut().zip(q.psi).for_each(|(d, v)| *d = *v);
            Ok((q.steps.start as u32, q.steps.end as u32))
        })
    });
    os.write(s);
    oe.write(e);
    CONSIM_STATUS_OK
}

/// Reads `k` answer codes (`answers` may be NULL when `k == 0`) and runs `f` on the learner
/// with them: the shared part of `consim_learner_answer` and `consim_learner_answer_deferred`.
///
/// # Safety
/// As `consim_learner_answer`.
unsafe fn answer_with(
    learner: *mut consim_learner_t,
    answers: *const i32,
    k: usize,
    f: impl FnOnce(&mut Learner<'_, &mut LearnerState>, &[Answer]) -> consim_core::Result<()>,
) -> consim_status_t {
    let codes: &[i32] = if k == 0 && answers.is_null() {
        &[]
    } else {
        // SAFETY: forwarded from this function's contract.
        tri!(unsafe { input(answers, k) })
    };
    if codes.len() > CONSIM_LEARNER_MAX_SEGMENTS as usize {
        return CONSIM_STATUS_CAPACITY_EXCEEDED;
    }
    let mut buf = [Answer::PreferA; CONSIM_LEARNER_MAX_SEGMENTS as usize];
    for (o, &c) in buf.iter_mut().zip(codes) {
        *o = tri_core!(Answer::from_code(c));
    }
    let ans = buf.get(..codes.len()).unwrap_or(&[]);
    // SAFETY: forwarded.
    tri!(unsafe { with_learner(learner, |l| f(l, ans).map_err(consim_status_t::from)) });
    CONSIM_STATUS_OK
}

/// Answers the open query with `k == questions` answer codes in question order
/// (`CONSIM_ANSWER_PREFER_A` +1, `CONSIM_ANSWER_PREFER_B` −1, `CONSIM_ANSWER_ABOUT_EQUAL` 0
/// only with `delta > 0`): one multiple-evidence update (eq. 5.12), then the query is
/// closed. `answers` may be NULL when `k == 0` (closes a query without questions). When the
/// evidence store is full, the oldest answers are folded into a quadratic prior first
/// (docs/learner-capacity.md), so a learner keeps learning for life in bounded memory.
/// The update is complete on return: rejuvenation moves still pending from
/// `consim_learner_answer_deferred` run too (at most one resampling's `R·M` moves in all).
///
/// Errors (nothing changes): `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_EMPTY` (no open query),
/// `CONSIM_STATUS_DIMENSION_MISMATCH` (`k != questions`), `CONSIM_STATUS_INVALID_ARGUMENT`
/// (an unknown code, or 0 with `delta == 0`), `CONSIM_STATUS_CAPACITY_EXCEEDED` (`k > 64`,
/// or the store is full and cannot be folded: `delta > 0` or the Metropolis sampler; with a
/// grid user model, when `posterior.evidence_capacity` answers are stored).
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; `answers` valid for reading `k` `int32_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_learner_answer(
    learner: *mut consim_learner_t,
    answers: *const i32,
    k: usize,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    unsafe { answer_with(learner, answers, k, |l, a| l.answer(a)) }
}

/// Views of `k ≤ CONSIM_CHOICE_MAX_OPTIONS` packed trajectories, handed to `f`.
pub(crate) fn with_views<R>(
    p: &Packed<'_>,
    k: usize,
    f: impl FnOnce(&[TrajectoryView<'_>]) -> Result<R, consim_status_t>,
) -> Result<R, consim_status_t> {
    let first = p.view(0)?;
    let mut views = [first; MAX_CHOICE];
    for (i, v) in views.iter_mut().enumerate().take(k).skip(1) {
        *v = p.view(i)?;
    }
    f(views.get(..k).ok_or(CONSIM_STATUS_CAPACITY_EXCEEDED)?)
}

/// A best-of-k or ranking answer (Plackett–Luce, as `consim_posterior_add_choice`) about
/// `k` caller trajectories (`2 ≤ k ≤ CONSIM_CHOICE_MAX_OPTIONS`), packed as for
/// `consim_learner_next_query_from_candidates` (`lengths[0..k]`; per-step features φ_t of the
/// learner's `dim`, whose sums Φ_i are the options): `order` lists the preferred options best
/// first (`order_len` distinct indices below k: 1 for "which is best?", k − 1 or k for a full
/// ranking). Updates the posterior at once (`Σ_i (k − 1 − i)` evidence rows; past the evidence
/// capacity the oldest answers are folded first, a K-way answer always whole); counts as one
/// answer; saved and restored with the learner. A k = 2 answer `{0}` ("the first is better")
/// is bit for bit `consim_learner_answer` with +1 to the pair (trajectory 0, trajectory 1) of
/// the whole method. The open query, if any, stays open.
///
/// Errors (nothing changes): `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_EMPTY` (a trajectory of 0 steps),
/// `CONSIM_STATUS_DIMENSION_MISMATCH` (array lengths), `CONSIM_STATUS_NON_FINITE`,
/// `CONSIM_STATUS_INVALID_ARGUMENT` (k < 2, `order_len` 0 or above k, an index ≥ k or
/// repeated, two options with equal feature totals, a feature total with norm above 5·10^5,
/// k > 2 with `delta > 0`, a learner whose `model` is not `CONSIM_LEARNER_MODEL_SUMMING`:
/// the grid user model has no K-way term), `CONSIM_STATUS_CAPACITY_EXCEEDED` (k or `order_len` above 8, a
/// trajectory longer than `max_steps`, a full store that cannot be folded: `delta > 0` or the
/// Metropolis sampler).
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; each array valid for reading its length;
/// `lengths` for `k` `uint32_t`, `order` for `order_len`.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_learner_answer_choice(
    learner: *mut consim_learner_t,
    states: *const f32,
    states_len: usize,
    actions: *const f32,
    actions_len: usize,
    features: *const f32,
    features_len: usize,
    lengths: *const u32,
    k: usize,
    order: *const u32,
    order_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let arrays = tri!(unsafe {
        PackedArrays::read(
            states,
            states_len,
            actions,
            actions_len,
            features,
            features_len,
            lengths,
            k,
        )
    });
    // SAFETY: as above.
    let ord = tri!(unsafe { input(order, order_len) });
    if k > MAX_CHOICE || order_len > MAX_CHOICE {
        return CONSIM_STATUS_CAPACITY_EXCEEDED;
    }
    let mut idx = [0usize; MAX_CHOICE];
    for (o, &v) in idx.iter_mut().zip(ord) {
        *o = v as usize;
    }
    let idx = idx.get(..order_len).unwrap_or(&[]);
    if k < 2 {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    }
    // SAFETY: forwarded.
    tri!(unsafe {
        with_learner(learner, |l| {
            let p = arrays.packed(l.config().dim())?;
            with_views(&p, k, |v| {
                l.answer_choice(v, idx).map_err(consim_status_t::from)
            })
        })
    });
    CONSIM_STATUS_OK
}

/// A demonstration (APReL's, as `consim_posterior_add_demonstration`): the driver drove
/// trajectory 0 and so preferred it to each of trajectories 1..n−1 (the alternatives: the
/// caller's own or sampled ones; `2 ≤ n ≤ CONSIM_CHOICE_MAX_OPTIONS`), with its own
/// rationality `beta_d` (`0 < beta_d ≤ 1000`) instead of the posterior's β. The n
/// trajectories are packed as for `consim_learner_next_query_from_candidates`
/// (`lengths[0..n]`, per-step features of the learner's `dim`). Updates the posterior at once
/// (n − 1 evidence rows, folded whole past the capacity); counts as one answer; saved and
/// restored with the learner. The open query, if any, stays open.
///
/// Errors (nothing changes): as `consim_learner_answer_choice`;
/// `CONSIM_STATUS_INVALID_ARGUMENT` also for `beta_d` out of range or NaN, n < 2, and a
/// difference of totals above 10^6 once scaled by `beta_d/β`; `CONSIM_STATUS_CAPACITY_EXCEEDED`
/// for n > 8.
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; each array valid for reading its length;
/// `lengths` for `n` `uint32_t`.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_learner_demonstrate(
    learner: *mut consim_learner_t,
    states: *const f32,
    states_len: usize,
    actions: *const f32,
    actions_len: usize,
    features: *const f32,
    features_len: usize,
    lengths: *const u32,
    n: usize,
    beta_d: f32,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let arrays = tri!(unsafe {
        PackedArrays::read(
            states,
            states_len,
            actions,
            actions_len,
            features,
            features_len,
            lengths,
            n,
        )
    });
    if n > MAX_CHOICE {
        return CONSIM_STATUS_CAPACITY_EXCEEDED;
    }
    if n < 2 {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    }
    // SAFETY: forwarded.
    tri!(unsafe {
        with_learner(learner, |l| {
            let p = arrays.packed(l.config().dim())?;
            with_views(&p, n, |v| match v.split_first() {
                Some((demo, alts)) => l
                    .demonstrate(demo, alts, beta_d)
                    .map_err(consim_status_t::from),
                None => Err(CONSIM_STATUS_INVALID_ARGUMENT),
            })
        })
    });
    CONSIM_STATUS_OK
}

/// `consim_learner_answer` with a bounded cost that does not grow with the number of
/// stored answers (real time): the answers are stored and the particles reweighted; when
/// that resamples, the Metropolis rejuvenation moves (`R·M` of them, each over every stored
/// answer) are only scheduled. Run them with `consim_learner_work` when there is time. In
/// between the learner is fully usable (queries, mean, save and restore carry the pending
/// moves); an answer arriving while moves are pending is reweighted in as usual, and a new
/// resampling drops the moves still pending from the previous one. Deterministic: the same
/// calls with the same budgets give the same bits, and run to completion the result is
/// bit-identical to `consim_learner_answer`. Cost on a Cortex-M4F: docs/data-sheet.md.
///
/// Errors (nothing changes): as `consim_learner_answer`; `CONSIM_STATUS_INVALID_ARGUMENT`
/// for a learner with a grid user model (`consim_learner_config_t.model`: its update cannot
/// be deferred).
///
/// # Safety
/// As `consim_learner_answer`.
#[no_mangle]
pub unsafe extern "C" fn consim_learner_answer_deferred(
    learner: *mut consim_learner_t,
    answers: *const i32,
    k: usize,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    unsafe { answer_with(learner, answers, k, |l, a| l.answer_deferred(a)) }
}

/// Runs at most `budget` pending rejuvenation moves (Metropolis proposals over every stored
/// answer, in the order `consim_learner_answer` runs them) and writes to `*remaining` how
/// many are still pending (0: the posterior is fully updated). `budget == 0` only reads the
/// pending count. One move costs `d` normals, `d²` multiply-adds and `n·(d+1)`
/// multiply-adds plus `n` log-sigmoids over the `n` stored answers: about
/// `a + b·n` instructions on a Cortex-M4F (docs/data-sheet.md), so a caller with `I`
/// instructions to spare runs `budget = I / (a + b·n)`.
///
/// Errors (nothing changes): `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`. `*remaining` is written only on success.
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; `remaining` valid for writing one `uint32_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_learner_work(
    learner: *mut consim_learner_t,
    budget: u32,
    remaining: *mut u32,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let o = tri!(unsafe { Out::new(remaining) });
    // SAFETY: forwarded.
    let left =
        tri!(unsafe { with_learner(learner, |l| l.work(budget).map_err(consim_status_t::from)) });
    o.write(left);
    CONSIM_STATUS_OK
}

/// "Can't tell" (B-Pref's skip): closes the open query without evidence — the posterior and
/// its random streams are unchanged — and counts it; writes the number of queries skipped so
/// far to `*out_skipped` (may be NULL).
///
/// Errors (nothing changes): `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_EMPTY` (no query
/// is open).
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; `out_skipped` NULL or valid for one `uint32_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_learner_skip(
    learner: *mut consim_learner_t,
    out_skipped: *mut u32,
) -> consim_status_t {
    // SAFETY: forwarded (NULL allowed).
    let out = tri!(unsafe { Out::optional(out_skipped) });
    // SAFETY: forwarded.
    let n = tri!(unsafe {
        with_learner(learner, |l| {
            l.skip().map_err(consim_status_t::from)?;
            Ok(l.skipped())
        })
    });
    if let Some(o) = out {
        o.write(n);
    }
    CONSIM_STATUS_OK
}

/// Posterior mean E[w] into `out` (`out_len == dim`).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_DIMENSION_MISMATCH`.
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; `out` valid for writing `out_len` floats.
#[no_mangle]
pub unsafe extern "C" fn consim_learner_mean(
    learner: *mut consim_learner_t,
    out: *mut f32,
    out_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let o = tri!(unsafe { output(out, out_len) });
    // SAFETY: forwarded.
    tri!(unsafe {
        with_learner(learner, |l| {
            let mut m = [0.0f32; MAX_DIM];
            let m = m
                .get_mut(..out_len)
                .ok_or(CONSIM_STATUS_DIMENSION_MISMATCH)?;
            l.mean(m).map_err(consim_status_t::from)?;
            o.iter_mut().zip(m.iter()).for_each(|(d, v)| *d = *v);
            Ok(())
        })
    });
    CONSIM_STATUS_OK
}

/// The grid user model's cell weights P(c | answers) into `out` (`out_len ==
/// CONSIM_LEARNER_MODEL_CELLS`, γ-major: cell `5·i + j` is γ ∈ {0.9, 0.95, 0.98, 0.99, 1}[i]
/// and β multiplier ∈ {0.5, 1, 2, 4, 8}[j]); they sum to 1, cells outside the model are 0.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_DIMENSION_MISMATCH` (`out_len`),
/// `CONSIM_STATUS_INVALID_ARGUMENT` (a learner with the summing model).
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; `out` valid for writing `out_len` floats.
#[no_mangle]
pub unsafe extern "C" fn consim_learner_model_weights(
    learner: *mut consim_learner_t,
    out: *mut f32,
    out_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let o = tri!(unsafe { output(out, out_len) });
    if out_len != CELLS {
        return CONSIM_STATUS_DIMENSION_MISMATCH;
    }
    // SAFETY: forwarded.
    tri!(unsafe {
        with_learner(learner, |l| {
            let g = l.grid().ok_or(CONSIM_STATUS_INVALID_ARGUMENT)?;
            let mut c = [0.0f32; CELLS];
            g.cell_weights(&mut c);
            o.iter_mut().zip(c.iter()).for_each(|(d, v)| *d = *v);
            Ok(())
        })
    });
    CONSIM_STATUS_OK
}

/// Posterior covariance, row-major `dim × dim` into `out` (`out_len == dim²`).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_DIMENSION_MISMATCH`.
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; `out` valid for writing `out_len` floats.
#[no_mangle]
pub unsafe extern "C" fn consim_learner_covariance(
    learner: *mut consim_learner_t,
    out: *mut f32,
    out_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let o = tri!(unsafe { output(out, out_len) });
    // SAFETY: forwarded.
    tri!(unsafe {
        with_learner(learner, |l| {
            let mut c = [0.0f32; MAX_DIM * MAX_DIM];
            let c = c
                .get_mut(..out_len)
                .ok_or(CONSIM_STATUS_DIMENSION_MISMATCH)?;
            l.covariance(c).map_err(consim_status_t::from)?;
            o.iter_mut().zip(c.iter()).for_each(|(d, v)| *d = *v);
            Ok(())
        })
    });
    CONSIM_STATUS_OK
}

/// Goodness m = E[w·w_true/(|w||w_true|)] (eq. 6.1) to `*out_m` and, if `out_alignment` is
/// not NULL, cos(E[w], w_true) to `*out_alignment`; `w_true_len == dim`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_DIMENSION_MISMATCH`,
/// `CONSIM_STATUS_NON_FINITE` (NaN/inf in `w_true`), `CONSIM_STATUS_INVALID_ARGUMENT`
/// (`w_true` zero).
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; `w_true` valid for reading `w_true_len` floats;
/// `out_m` (and `out_alignment` unless NULL) valid for writing one float.
#[no_mangle]
pub unsafe extern "C" fn consim_learner_goodness(
    learner: *mut consim_learner_t,
    w_true: *const f32,
    w_true_len: usize,
    out_m: *mut f32,
    out_alignment: *mut f32,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let w = tri!(unsafe { input(w_true, w_true_len) });
    // SAFETY: as above.
    let om = tri!(unsafe { Out::new(out_m) });
    // SAFETY: as above.
    let oa = tri!(unsafe { Out::optional(out_alignment) });
    // SAFETY: forwarded.
    let (m, a) = tri!(unsafe {
        with_learner(learner, |l| {
            let m = l.goodness(w).map_err(consim_status_t::from)?;
            let a = l.alignment(w).map_err(consim_status_t::from)?;
            Ok((m, a))
        })
    });
    om.write(m);
    if let Some(oa) = oa {
        oa.write(a);
    }
    CONSIM_STATUS_OK
}

/// Information (nats) the open query's answers are expected to give: the information gain
/// of its ψ (whole, one segment), the joint information of its segments (every segment,
/// eq. 5.12; above 8 segments the sum of their information gains, an upper bound); 0 for a
/// query without questions.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_EMPTY` (no open query).
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; `out` valid for writing one float.
#[no_mangle]
pub unsafe extern "C" fn consim_learner_information(
    learner: *mut consim_learner_t,
    out: *mut f32,
) -> consim_status_t {
    // SAFETY: forwarded.
    let o = tri!(unsafe { Out::new(out) });
    // SAFETY: forwarded.
    let v =
        tri!(unsafe { with_learner(learner, |l| l.information().map_err(consim_status_t::from)) });
    o.write(v);
    CONSIM_STATUS_OK
}

/// Writes to `*out_bytes` the bytes `consim_learner_save` needs for the learner's current
/// state (it grows while a query is open; at most `consim_learner_max_save_size`).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`.
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; `out_bytes` valid for writing one `size_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_learner_save_size(
    learner: *mut consim_learner_t,
    out_bytes: *mut usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let o = tri!(unsafe { Out::new(out_bytes) });
    // SAFETY: forwarded.
    let n = tri!(unsafe { with_learner(learner, |l| Ok(l.save_len())) });
    o.write(n);
    CONSIM_STATUS_OK
}

/// Writes to `*out_bytes` the largest size `consim_learner_save` can need for a learner of
/// `*config` (size a flash slot with it).
///
/// Errors: as `consim_learner_footprint`.
///
/// # Safety
/// `config` valid for reading one config; `out_bytes` valid for writing one `size_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_learner_max_save_size(
    config: *const consim_learner_config_t,
    out_bytes: *mut usize,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let c = tri!(unsafe { input_value(config) });
    // SAFETY: as above.
    let out = tri!(unsafe { Out::new(out_bytes) });
    let cfg = tri!(to_core(&c));
    out.write(cfg.max_save_len());
    CONSIM_STATUS_OK
}

/// Saves the whole learner (configuration, posterior samples, weights, log-likelihoods,
/// evidence, random-stream positions, the open query if any) into `buf` in the versioned
/// little-endian layout of `docs/learner-format.md` (magic "CSLR", version 1, CRC-32 last),
/// writing its length to `*out_written`. The learner is not changed. The bytes are the same
/// on every target.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_BUFFER_TOO_SMALL` (`buf_len` below
/// `consim_learner_save_size`; nothing written).
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; `buf` valid for writing `buf_len` bytes;
/// `out_written` for one `size_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_learner_save(
    learner: *mut consim_learner_t,
    buf: *mut u8,
    buf_len: usize,
    out_written: *mut usize,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let b = tri!(unsafe { output(buf, buf_len) });
    // SAFETY: as above.
    let o = tri!(unsafe { Out::new(out_written) });
    // SAFETY: forwarded.
    let n = tri!(unsafe { with_learner(learner, |l| l.save(b).map_err(consim_status_t::from)) });
    o.write(n);
    CONSIM_STATUS_OK
}

/// Restores a learner saved by `consim_learner_save` from a learner with the same
/// configuration (possibly on another target): afterwards it asks the next query the saved
/// one would have asked, bit for bit.
///
/// Errors (the learner is then unchanged, byte for byte): `CONSIM_STATUS_NULL_POINTER`,
/// `CONSIM_STATUS_MISALIGNED`, `CONSIM_STATUS_INVALID_HANDLE`,
/// `CONSIM_STATUS_BUFFER_TOO_SMALL` (shorter than a header), `CONSIM_STATUS_INVALID_ARGUMENT`
/// (wrong magic or version, CRC mismatch, inconsistent counts),
/// `CONSIM_STATUS_DIMENSION_MISMATCH` (length differs from the recorded one — truncated —
/// or the configuration differs), `CONSIM_STATUS_NON_FINITE`, `CONSIM_STATUS_CAPACITY_EXCEEDED`.
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; `buf` valid for reading `buf_len` bytes.
#[no_mangle]
pub unsafe extern "C" fn consim_learner_restore(
    learner: *mut consim_learner_t,
    buf: *const u8,
    buf_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let b = tri!(unsafe { input(buf, buf_len) });
    // SAFETY: forwarded.
    tri!(unsafe { with_learner(learner, |l| l.restore(b).map_err(consim_status_t::from)) });
    CONSIM_STATUS_OK
}
