//! The learner's synthesised K-way query (thesis section 5.4 with `K` options, issue 20):
//! `consim_learner_next_choice_synthesized` synthesises `K` trajectories on the learner's
//! posterior from a world's start state (the core's
//! [`consim_core::learn::Learner::next_choice_synthesized`]); the answer goes back in through
//! `consim_learner_answer_choice`. The optimiser's state (~18 KB) and the synthesis' records
//! do not fit the learner's arena, so they live in a caller workspace of
//! `CONSIM_LEARNER_CHOICE_WORK_FLOATS(k, horizon)` floats (`consim_learner_choice_work_floats`);
//! the call needs less than 4 KB of stack. Also the segmented K-way question
//! (`consim_learner_choice_segment`) and a demonstration against alternatives the library
//! samples from a world (`consim_learner_demonstrate_sampled`, the core's
//! [`consim_core::learn::Learner::demonstrate_sampled`]); from the caller's candidates, a
//! K-way query (`consim_learner_choice_from_candidates`) and a batch of pair queries
//! (`consim_learner_batch_from_candidates`, the core's
//! [`consim_core::learn::Learner::batch_from_candidates`]).

use crate::check::{input, optional_output, output, Out};
use crate::learner::{consim_learner_t, with_learner, with_views, Packed, PackedArrays};
use crate::status::consim_status_t::{self, *};
use crate::world::consim_world_t;
use consim_core::learn::Learner;
use consim_core::query::{
    AlternativeBuffers, ChoiceBuffers, ChoiceSynthesisScratch, MAX_JOINT_SEGMENTS,
};
use consim_core::reward::MAX_CHOICE;
use consim_core::sim::World;
use core::mem::{align_of, size_of};

/// Floats at the start of the workspace of `consim_learner_next_choice_synthesized` that
/// hold the optimiser's state; included in `CONSIM_LEARNER_CHOICE_WORK_FLOATS`.
pub const CONSIM_LEARNER_CHOICE_SCRATCH_FLOATS: usize = 4700;
const _: () = assert!(
    size_of::<ChoiceSynthesisScratch>() <= CONSIM_LEARNER_CHOICE_SCRATCH_FLOATS * size_of::<f32>()
        && align_of::<ChoiceSynthesisScratch>() <= align_of::<f32>()
);

/// Workspace floats for `k` options of `h` steps.
const fn work_floats(k: usize, h: usize) -> usize {
    CONSIM_LEARNER_CHOICE_SCRATCH_FLOATS + Learner::choice_work_floats(k, h)
}

/// The optimiser's state laid over the start of a workspace (caller memory borrowed for
/// the call), and the floats after it; `CONSIM_STATUS_BUFFER_TOO_SMALL` if `work` holds
/// fewer than [`CONSIM_LEARNER_CHOICE_SCRATCH_FLOATS`].
fn optimiser_in(
    work: &mut [f32],
) -> Result<(&mut ChoiceSynthesisScratch, &mut [f32]), consim_status_t> {
    let (scratch, rest) = work
        .split_at_mut_checked(CONSIM_LEARNER_CHOICE_SCRATCH_FLOATS)
        .ok_or(CONSIM_STATUS_BUFFER_TOO_SMALL)?;
    let p = scratch.as_mut_ptr().cast::<ChoiceSynthesisScratch>();
    // SAFETY: `p` points to CONSIM_LEARNER_CHOICE_SCRATCH_FLOATS writable floats borrowed
    // exclusively for the returned lifetime (≥ size_of::<ChoiceSynthesisScratch>() bytes,
    // f32 alignment ≥ its alignment: both checked at compile time); a whole valid value (the
    // all-zero blank) is written before the reference is made, and the floats are not used
    // as floats while it lives (the borrow of `scratch`).
    let opt = unsafe {
        p.write(ChoiceSynthesisScratch::BLANK);
        &mut *p
    };
    Ok((opt, rest))
}

/// Writes to `*out_floats` the workspace length `CONSIM_LEARNER_CHOICE_WORK_FLOATS(k, H)` =
/// `CONSIM_LEARNER_CHOICE_SCRATCH_FLOATS + 33·k·H + 4·H + 14·k` floats that
/// `consim_learner_next_choice_synthesized` needs for `k` options on `learner`, `H` being
/// its `synthesis.horizon`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`,
/// `CONSIM_STATUS_CAPACITY_EXCEEDED` (k above `CONSIM_CHOICE_MAX_OPTIONS` = 8),
/// `CONSIM_STATUS_INVALID_ARGUMENT` (k below 2, synthesis disabled: horizon 0).
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; `out_floats` NULL or valid for writing one
/// `size_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_learner_choice_work_floats(
    learner: *mut consim_learner_t,
    k: usize,
    out_floats: *mut usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out_floats) });
    // SAFETY: forwarded.
    let h = tri!(unsafe { with_learner(learner, |l| Ok(l.config().synthesis.horizon)) });
    if k > MAX_CHOICE {
        return CONSIM_STATUS_CAPACITY_EXCEEDED;
    }
    if k < 2 || h == 0 {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    }
    out.write(work_floats(k, h as usize));
    CONSIM_STATUS_OK
}

/// Synthesises a best-of-k query of `k` trajectories (`2 ≤ k ≤ CONSIM_CHOICE_MAX_OPTIONS` =
/// 8) on the learner's posterior, from the current state of `world` (its ego and NPC states
/// are the start; thesis section 5.4 with k options, as `consim_query_synthesize_choice`),
/// with the learner's synthesis settings and starts seeded by `seed`. The objective is the
/// best-of-k information gain (nats, `0 ≤ I ≤ ln k`, written to `*out_value`) whatever the
/// learner's `acquisition` (the only k-way objective; `CONSIM_ACQUISITION_RANDOM` is
/// refused). Every option has `H = synthesis.horizon` steps.
///
/// Writes the k options in the packed form `consim_learner_answer_choice` takes back (each of
/// `H` steps, option c first at `c·H·4`, `c·H·2`, `c·H·5`): the post-step states
/// `x_1..x_H` (`[x, y, θ, v]`, m, m, rad, m/s; all options start from the same state), the
/// controls (`[δ, a]`, rad, m/s²), the per-step features φ_t (5 per step), and, if `npc` is
/// not NULL and `npc_len` not 0, the NPC states after each step (`H·4`, shared by the options). Show them, then
/// give the answer ("option c is best", or a ranking) to `consim_learner_answer_choice` with
/// these arrays and `lengths` all `H`. The learner is not changed (no query is opened, an
/// open pair query stays open), nor is `world`. Deterministic from the seeds; `k = 2` gives
/// the trajectories of `consim_learner_next_query_synthesized` bit for bit when that pair's
/// objective is the information gain of the whole ψ (acquisition information gain, method
/// whole or every segment, or the selective method's whole-information pair).
///
/// Memory: `work` of at least `CONSIM_LEARNER_CHOICE_WORK_FLOATS(k, H)` floats
/// (`consim_learner_choice_work_floats`), the caller's, scratch after the call.
/// Cost: `synthesis.evaluations` evaluations, each k rollouts of H steps and their adjoint
/// passes.
///
/// Errors (nothing is written, the learner is unchanged): `CONSIM_STATUS_NULL_POINTER`,
/// `CONSIM_STATUS_MISALIGNED`, `CONSIM_STATUS_INVALID_HANDLE` (`learner` or `world`),
/// `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_INVALID_ARGUMENT` (k below 2, synthesis disabled,
/// `CONSIM_ACQUISITION_RANDOM`, a learner whose `model` is not `CONSIM_LEARNER_MODEL_SUMMING`
/// (its answer could not go in), synthesis settings out of range for the world's car),
/// `CONSIM_STATUS_CAPACITY_EXCEEDED` (k above 8), `CONSIM_STATUS_BUFFER_TOO_SMALL`
/// (`work_len` below the workspace, `states_len` below `k·H·4`, `controls_len` below
/// `k·H·2`, `phi_len` below `k·H·5`, `npc_len` below `H·4`),
/// `CONSIM_STATUS_DIMENSION_MISMATCH` (posterior dim ≠ 5), `CONSIM_STATUS_NON_FINITE`
/// (every start gave a non-finite value).
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; `world` NULL or the memory given to
/// `consim_world_init`; `work`, `states`, `controls`, `phi` valid for writing `work_len`,
/// `states_len`, `controls_len`, `phi_len` floats, `npc` NULL or for `npc_len`, `out_value`
/// for one float; no buffer overlaps another, the learner or the world.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_learner_next_choice_synthesized(
    learner: *mut consim_learner_t,
    world: *mut consim_world_t,
    seed: u64,
    k: usize,
    work: *mut f32,
    work_len: usize,
    states: *mut f32,
    states_len: usize,
    controls: *mut f32,
    controls_len: usize,
    phi: *mut f32,
    phi_len: usize,
    npc: *mut f32,
    npc_len: usize,
    out_value: *mut f32,
) -> consim_status_t {
    // SAFETY: forwarded (the caller's promises of the # Safety section).
    let work = tri!(unsafe { output(work, work_len) });
    // SAFETY: forwarded.
    let states = tri!(unsafe { output(states, states_len) });
    // SAFETY: forwarded.
    let controls = tri!(unsafe { output(controls, controls_len) });
    // SAFETY: forwarded.
    let phi = tri!(unsafe { output(phi, phi_len) });
    // SAFETY: forwarded.
    let npc = tri!(unsafe { optional_output(npc, npc_len) });
    // SAFETY: forwarded.
    let value_out = tri!(unsafe { Out::new(out_value) });
    // SAFETY: forwarded.
    let w: &World = tri!(unsafe { crate::handle::get::<World, _>(world) });
    let npc_out: &mut [f32] = match npc {
        Some(n) => n,
        None => &mut [],
    };
    // SAFETY: forwarded.
    let value = tri!(unsafe {
        with_learner(learner, |l| {
            if k > MAX_CHOICE {
                return Err(CONSIM_STATUS_CAPACITY_EXCEEDED);
            }
            if k < 2 || l.config().synthesis.horizon == 0 {
                return Err(CONSIM_STATUS_INVALID_ARGUMENT);
            }
            let (opt, rest) = optimiser_in(work)?;
            let bufs = ChoiceBuffers {
                states,
                controls,
                phi,
                npc: npc_out,
            };
            l.next_choice_synthesized(w, seed, k, rest, opt, bufs)
                .map(|r| r.value)
                .map_err(consim_status_t::from)
        })
    });
    value_out.write(value);
    CONSIM_STATUS_OK
}

/// The segmented K-way question (the thesis' selective method, section 5.10, with k
/// options): cuts the k caller options (`2 ≤ k ≤ CONSIM_CHOICE_MAX_OPTIONS`, all of the same
/// number of steps n, packed as for `consim_learner_answer_choice`: e.g. the output of
/// `consim_learner_next_choice_synthesized`) at common steps with the learner's
/// segmentation — for k = 2 the pair's (`consim_segment_pair`), for k > 2 the common
/// refinement of the segmentations of option 0 with each other option (every segment keeps
/// the criterion on all k options; it may hold segments shorter than `min_length`) — drops
/// the segments where two options have equal feature totals, and chooses the kept segment of
/// largest best-of-k information (first on ties). Writes the segment ends (`e_0 < … = n`,
/// exclusive step indices) to `ends`, their number to `*out_segments`, the chosen segment's
/// index into them to `*out_chosen` and its information (nats) to `*out_information`. Ask
/// "which is best over steps [start, end)?" and give the answer to
/// `consim_learner_answer_choice` with each option's steps of that segment (lengths `end −
/// start`). For k = 2 the ends, the chosen segment and the information are those of
/// `consim_learner_next_query_from_pair` on the same pair with the selective method, bit for
/// bit. The learner is not changed. Asking every segment is not offered for k > 2 (answer
/// segment by segment with `consim_learner_answer_choice` instead).
///
/// `work`: `CONSIM_SEGMENT_WORK_LEN(n, segmentation.min_length)` words of scratch (NULL
/// with `work_len` 0 when `min_length` is 1).
///
/// Errors (nothing is written, the learner is unchanged): as
/// `consim_learner_answer_choice` for the options (NULL, misaligned, handle, corrupt, empty,
/// array lengths, NaN, feature totals, k out of range, a grid user model);
/// `CONSIM_STATUS_DIMENSION_MISMATCH` (options of different lengths),
/// `CONSIM_STATUS_BUFFER_TOO_SMALL` (`work_len` below the segmentation's work, `ends_len`
/// below the number of segments), `CONSIM_STATUS_INVALID_ARGUMENT` (a segmentation that
/// cannot be met, e.g. fewer steps than `min_length`), `CONSIM_STATUS_CAPACITY_EXCEEDED`
/// (more than 64 common segments), `CONSIM_STATUS_EMPTY` (two options have equal totals on
/// every segment).
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; each input array valid for reading its length
/// (`lengths` for `k` `uint32_t`); `work` NULL or valid for writing `work_len` words, `ends`
/// for `ends_len`; `out_segments`, `out_chosen` for one `uint32_t`, `out_information` for
/// one float.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_learner_choice_segment(
    learner: *mut consim_learner_t,
    states: *const f32,
    states_len: usize,
    actions: *const f32,
    actions_len: usize,
    features: *const f32,
    features_len: usize,
    lengths: *const u32,
    k: usize,
    work: *mut u32,
    work_len: usize,
    ends: *mut u32,
    ends_len: usize,
    out_segments: *mut u32,
    out_chosen: *mut u32,
    out_information: *mut f32,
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
    // SAFETY: forwarded.
    let work: &mut [u32] = match tri!(unsafe { optional_output(work, work_len) }) {
        Some(w) => w,
        None => &mut [],
    };
    // SAFETY: forwarded.
    let ends = tri!(unsafe { output(ends, ends_len) });
    // SAFETY: forwarded.
    let o_seg = tri!(unsafe { Out::new(out_segments) });
    // SAFETY: forwarded.
    let o_chosen = tri!(unsafe { Out::new(out_chosen) });
    // SAFETY: forwarded.
    let o_info = tri!(unsafe { Out::new(out_information) });
    if k > MAX_CHOICE {
        return CONSIM_STATUS_CAPACITY_EXCEEDED;
    }
    if k < 2 {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    }
    // SAFETY: forwarded.
    let seg = tri!(unsafe {
        with_learner(learner, |l| {
            let p = arrays.packed(l.config().dim())?;
            with_views(&p, k, |v| {
                l.choice_segment(v, work, ends)
                    .map_err(consim_status_t::from)
            })
        })
    });
    o_seg.write(seg.segments as u32);
    o_chosen.write(seg.chosen as u32);
    o_info.write(seg.information);
    CONSIM_STATUS_OK
}

/// A demonstration against sampled alternatives (APReL's `Demonstration` with its sampled
/// trajectories; as `consim_learner_demonstrate` with alternatives the library draws): the
/// driver drove the trajectory of `steps` steps (packed as one trajectory for
/// `consim_learner_demonstrate`: `states` `steps·4`, `actions` `steps·2`, `features`
/// `steps·5`) from the current state of `world` (set the world there: its ego and NPC states
/// are the demonstration's start), and the library draws `n` alternatives
/// (`1 ≤ n ≤ CONSIM_CHOICE_MAX_OPTIONS − 1` = 7) of `steps` steps from that state: random
/// piecewise-constant controls `[δ, a]`, uniform in the learner's `synthesis.control_lower`..
/// `control_upper` box over `min(synthesis.intervals, steps)` intervals, seeded by `seed`,
/// driven by the kinematic bicycle against the world's NPC simulated against the nominal ego
/// (as the synthesis). The posterior is then updated as by `consim_learner_demonstrate` with
/// the demonstration and these alternatives and `beta_d` (`0 < beta_d ≤ 1000`), bit for bit
/// (n evidence rows, folded whole past the capacity; one answer; saved and restored with
/// the learner; the open query, if any, stays open), and the alternatives are written in
/// the packed form `consim_learner_demonstrate` takes (alternative c first at `c·steps·4`,
/// `c·steps·2`, `c·steps·5`): post-step states to `out_states` (`[x, y, θ, v]`, m, m, rad,
/// m/s), controls to `out_controls` (rad, m/s²), per-step features to `out_phi`, and, if
/// `out_npc` is not NULL and `out_npc_len` not 0, the NPC states after each step
/// (`steps·4`, shared). `world` is not changed. Deterministic from `seed`. Cost: `2·n·steps`
/// bicycle, NPC and feature steps.
///
/// Errors (nothing changes, nothing is written): as `consim_learner_demonstrate` for the
/// demonstration (NULL, misaligned, handle, corrupt, empty, array lengths, NaN, feature
/// totals, `beta_d` out of range or NaN, a grid user model, "about equal" answers enabled);
/// `CONSIM_STATUS_INVALID_HANDLE` also for `world`; `CONSIM_STATUS_DIMENSION_MISMATCH` for
/// n = 0 or a posterior dim ≠ 5; `CONSIM_STATUS_CAPACITY_EXCEEDED` for n > 7 or `steps`
/// above the learner's `max_steps`; `CONSIM_STATUS_INVALID_ARGUMENT` without synthesis
/// settings (`synthesis.horizon` 0), a control box outside the world's car limits, or a
/// sampled alternative with the demonstration's totals; `CONSIM_STATUS_BUFFER_TOO_SMALL`
/// (`out_states_len` below `n·steps·4`, `out_controls_len` below `n·steps·2`, `out_phi_len`
/// below `n·steps·5`, `out_npc_len` below `steps·4`); `CONSIM_STATUS_NON_FINITE` (a
/// non-finite state on the way).
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; `world` NULL or the memory given to
/// `consim_world_init`; `states`, `actions`, `features` valid for reading their lengths;
/// `out_states`, `out_controls`, `out_phi` valid for writing their lengths, `out_npc` NULL
/// or for `out_npc_len`; no output overlaps an input, another output, the learner or the
/// world.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_learner_demonstrate_sampled(
    learner: *mut consim_learner_t,
    world: *mut consim_world_t,
    seed: u64,
    n: usize,
    states: *const f32,
    states_len: usize,
    actions: *const f32,
    actions_len: usize,
    features: *const f32,
    features_len: usize,
    steps: u32,
    beta_d: f32,
    out_states: *mut f32,
    out_states_len: usize,
    out_controls: *mut f32,
    out_controls_len: usize,
    out_phi: *mut f32,
    out_phi_len: usize,
    out_npc: *mut f32,
    out_npc_len: usize,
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
    let o_states = tri!(unsafe { output(out_states, out_states_len) });
    // SAFETY: forwarded.
    let o_controls = tri!(unsafe { output(out_controls, out_controls_len) });
    // SAFETY: forwarded.
    let o_phi = tri!(unsafe { output(out_phi, out_phi_len) });
    // SAFETY: forwarded.
    let o_npc: &mut [f32] = match tri!(unsafe { optional_output(out_npc, out_npc_len) }) {
        Some(q) => q,
        None => &mut [],
    };
    // SAFETY: forwarded.
    let w: &World = tri!(unsafe { crate::handle::get::<World, _>(world) });
    let lens = [steps];
    // SAFETY: forwarded.
    tri!(unsafe {
        with_learner(learner, |l| {
            let p = Packed::new(s, a, f, &lens, l.config().dim())?;
            with_views(&p, 1, |v| {
                let demo = v.first().ok_or(CONSIM_STATUS_INVALID_ARGUMENT)?;
                let out = AlternativeBuffers {
                    states: o_states,
                    controls: o_controls,
                    phi: o_phi,
                    npc: o_npc,
                };
                l.demonstrate_sampled(w, demo, n, seed, beta_d, out)
                    .map_err(consim_status_t::from)
            })
        })
    });
    CONSIM_STATUS_OK
}

/// A k-way query from the caller's candidates (APReL's best-of-k or ranking query over a
/// candidate set): chooses `k = out_len` options (`2 ≤ k ≤ min(n, CONSIM_CHOICE_MAX_OPTIONS)`)
/// among `n` candidate trajectories (`2 ≤ n ≤` the learner's `max_candidates`), packed as for
/// `consim_learner_next_query_from_candidates` (`lengths[0..n]`, per-step features of the
/// learner's `dim`), greedily on the learner's posterior as `consim_posterior_greedy_choice`
/// on the candidates' feature totals (the best pair by information gain, then each further
/// option of largest information of `kind`, `CONSIM_CHOICE_*`). Writes the candidate
/// indices in the order picked to `out_indices[0..k]` and the information of the set (nats)
/// to `*out_value` (may be NULL). The posterior and the open query do not change (the saved
/// bytes are the same); show the chosen candidates and give the answer to
/// `consim_learner_answer_choice` with them. Cost: n(n−1)/2 pair evaluations plus
/// Σ_{s=2}^{k−1} (n − s) evaluations of s + 1 options.
///
/// Errors (nothing is written, the learner's state is unchanged): `CONSIM_STATUS_NULL_POINTER`,
/// `CONSIM_STATUS_MISALIGNED`, `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`,
/// `CONSIM_STATUS_UNKNOWN_ENUM` (`kind`), `CONSIM_STATUS_INVALID_ARGUMENT` (n < 2, k < 2,
/// k > n, a grid user model), `CONSIM_STATUS_CAPACITY_EXCEEDED` (n above `max_candidates`,
/// k above 8, or above 6 for a ranking, a trajectory above `max_steps`), and for the
/// candidates as `consim_learner_next_query_from_candidates` (`CONSIM_STATUS_EMPTY`,
/// `CONSIM_STATUS_DIMENSION_MISMATCH`, `CONSIM_STATUS_NON_FINITE`, feature totals).
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; each input array valid for reading its length
/// (`lengths` for `n` `uint32_t`); `out_indices` valid for writing `out_len` `uint32_t`,
/// `out_value` NULL or for one float.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_learner_choice_from_candidates(
    learner: *mut consim_learner_t,
    states: *const f32,
    states_len: usize,
    actions: *const f32,
    actions_len: usize,
    features: *const f32,
    features_len: usize,
    lengths: *const u32,
    n: usize,
    kind: u32,
    out_indices: *mut u32,
    out_len: usize,
    out_value: *mut f32,
) -> consim_status_t {
    let kind = tri!(crate::choice::kind_of(kind));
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
    // SAFETY: forwarded.
    let oi = tri!(unsafe { output(out_indices, out_len) });
    // SAFETY: forwarded (NULL allowed).
    let ov = tri!(unsafe { Out::optional(out_value) });
    if out_len > MAX_CHOICE {
        return CONSIM_STATUS_CAPACITY_EXCEEDED;
    }
    let mut chosen = [0usize; MAX_CHOICE];
    // SAFETY: forwarded.
    let v = tri!(unsafe {
        with_learner(learner, |l| {
            let p = arrays.packed(l.config().dim())?;
            let c = chosen.get_mut(..out_len).unwrap_or(&mut []);
            l.choice_from_candidates(n, |i| p.view(i), kind, c)
                .map_err(consim_status_t::from)
        })
    });
    for (o, &c) in oi.iter_mut().zip(chosen.iter()) {
        *o = c as u32;
    }
    if let Some(o) = ov {
        o.write(v);
    }
    CONSIM_STATUS_OK
}

/// A batch of pair queries from the caller's candidates, for a learner that asks several
/// questions in one stop: chooses `b = out_len` pairs (`1 ≤ b ≤ CONSIM_BATCH_MAX_PAIRS`,
/// `b ≤ n(n−1)/2`) of `n` candidate trajectories (`2 ≤ n ≤` the learner's `max_candidates`),
/// packed as for `consim_learner_next_query_from_candidates` (`lengths[0..n]`, per-step
/// features of the learner's `dim`), at once on the learner's posterior by `method`
/// (`CONSIM_BATCH_GREEDY`: as `consim_posterior_batch_pairs`; `CONSIM_BATCH_DPP`: as
/// `consim_posterior_dpp_pairs` with pool 64, gamma 1 and the automatic bandwidth) on the
/// candidates' feature totals, scoring all n(n−1)/2 pairs. Writes the pairs in the order
/// picked to `out_first[0..b]` / `out_second[0..b]` (first < second) and the joint
/// information of the batch's answers (nats) to `*out_value` (may be NULL). The posterior
/// and the open query do not change (the saved bytes are the same); ask each pair with
/// `consim_learner_next_query_from_pair` and give its answer to `consim_learner_answer`.
/// Cost: greedy, b steps of n(n−1)/2 joint evaluations of ≤ b queries; DPP, n(n−1)/2
/// information gains and b greedy steps over 64 pairs.
///
/// Errors (nothing is written, the learner's state is unchanged): `CONSIM_STATUS_NULL_POINTER`,
/// `CONSIM_STATUS_MISALIGNED`, `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`,
/// `CONSIM_STATUS_UNKNOWN_ENUM` (`method`), `CONSIM_STATUS_INVALID_ARGUMENT` (n < 2, b = 0,
/// b > n(n−1)/2, a grid user model whose queries use its answer model),
/// `CONSIM_STATUS_CAPACITY_EXCEEDED` (n above `max_candidates`, b above
/// `CONSIM_BATCH_MAX_PAIRS`, a trajectory above `max_steps`), and for the candidates as
/// `consim_learner_next_query_from_candidates` (`CONSIM_STATUS_EMPTY`,
/// `CONSIM_STATUS_DIMENSION_MISMATCH`, `CONSIM_STATUS_NON_FINITE`, feature totals).
///
/// # Safety
/// `learner` as for `consim_learner_deinit`; each input array valid for reading its length
/// (`lengths` for `n` `uint32_t`); `out_first`/`out_second` valid for writing `out_len`
/// `uint32_t`, `out_value` NULL or for one float.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_learner_batch_from_candidates(
    learner: *mut consim_learner_t,
    states: *const f32,
    states_len: usize,
    actions: *const f32,
    actions_len: usize,
    features: *const f32,
    features_len: usize,
    lengths: *const u32,
    n: usize,
    method: u32,
    out_first: *mut u32,
    out_second: *mut u32,
    out_len: usize,
    out_value: *mut f32,
) -> consim_status_t {
    let rule = tri!(crate::choice::batch_rule_of(method));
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
    // SAFETY: forwarded.
    let o1 = tri!(unsafe { output(out_first, out_len) });
    // SAFETY: forwarded.
    let o2 = tri!(unsafe { output(out_second, out_len) });
    // SAFETY: forwarded (NULL allowed).
    let ov = tri!(unsafe { Out::optional(out_value) });
    if out_len > MAX_JOINT_SEGMENTS {
        return CONSIM_STATUS_CAPACITY_EXCEEDED;
    }
    let mut first = [0usize; MAX_JOINT_SEGMENTS];
    let mut second = [0usize; MAX_JOINT_SEGMENTS];
    // SAFETY: forwarded.
    let v = tri!(unsafe {
        with_learner(learner, |l| {
            let p = arrays.packed(l.config().dim())?;
            let b = out_len.min(MAX_JOINT_SEGMENTS);
            let (f1, f2) = (&mut first[..b], &mut second[..b]);
            l.batch_from_candidates(n, |i| p.view(i), rule, f1, f2)
                .map_err(consim_status_t::from)
        })
    });
    for ((a, b), (&x, &y)) in o1
        .iter_mut()
        .zip(o2.iter_mut())
        .zip(first.iter().zip(&second))
    {
        *a = x as u32;
        *b = y as u32;
    }
    if let Some(o) = ov {
        o.write(v);
    }
    CONSIM_STATUS_OK
}
