//! Synthesis of a best-of-K query by trajectory optimisation (thesis section 5.4 with `K`
//! options; the core's [`consim_core::query::choice_synthesis`]): for a scenario and a
//! posterior, finds `K` trajectories from a shared start state (piecewise-constant steering
//! and acceleration over `intervals` control intervals each, the scenario's NPC held fixed)
//! that maximise the information gain of asking "which is best?", by multi-start bounded
//! L-BFGS with adjoint gradients. `K = 2` is `consim_query_synthesize` with the information
//! gain, bit for bit.
//!
//! Memory: the caller gives a float workspace of `CONSIM_CHOICE_SYNTHESIS_WORK_FLOATS(k, h)`
//! floats (`consim_choice_synthesis_work_floats`) and the output buffers; nothing is
//! allocated. The scenario's world and the optimiser's state live at the start of the
//! workspace (`CONSIM_CHOICE_SYNTHESIS_SCRATCH_FLOATS`), so the call needs less than 4 KB of
//! stack.

use crate::check::{input_value, output, output_exact, Out};
use crate::handle;
use crate::posterior::consim_posterior_t;
use crate::query::{consim_synthesis_config_t, core_config};
use crate::status::consim_status_t::{self, *};
use consim_core::features::FEATURES;
use consim_core::query::synthesis::MAX_HORIZON;
use consim_core::query::{synthesize_choice, ChoiceBuffers, ChoiceSynthesisScratch, ChoiceWork};
use consim_core::reward::{Posterior, PosteriorState, MAX_CHOICE};
use consim_core::sim::World;
use core::mem::{align_of, size_of};

/// What `consim_query_synthesize_choice` keeps at the start of the caller's workspace instead
/// of on its stack: the scenario's world (~1.9 KB) and the optimiser's state (~18 KB).
#[repr(C)]
struct Scratch {
    world: World,
    optimiser: ChoiceSynthesisScratch,
}

/// Floats at the start of the workspace of `consim_query_synthesize_choice` that hold the
/// scenario's world and the optimiser's state; included in
/// `CONSIM_CHOICE_SYNTHESIS_WORK_FLOATS`.
pub const CONSIM_CHOICE_SYNTHESIS_SCRATCH_FLOATS: usize = 5160;
const _: () = assert!(
    size_of::<Scratch>() <= CONSIM_CHOICE_SYNTHESIS_SCRATCH_FLOATS * size_of::<f32>()
        && align_of::<Scratch>() <= align_of::<f32>()
);

/// Workspace floats for `k` options and horizon `h`.
const fn work_floats(k: usize, h: usize) -> usize {
    CONSIM_CHOICE_SYNTHESIS_SCRATCH_FLOATS + ChoiceWork::floats_needed(k, h)
}

/// Writes to `*out_floats` the workspace length `CONSIM_CHOICE_SYNTHESIS_WORK_FLOATS(k,
/// horizon)` = `CONSIM_CHOICE_SYNTHESIS_SCRATCH_FLOATS + 29·k·horizon + 4·horizon + 10·k`
/// floats that `consim_query_synthesize_choice` needs for `k` options of `horizon` steps
/// (use the scenario's 148 for `horizon = 0` configurations).
///
/// Errors: `CONSIM_STATUS_CAPACITY_EXCEEDED` (k above `CONSIM_CHOICE_MAX_OPTIONS` = 8,
/// horizon above 200), `CONSIM_STATUS_INVALID_ARGUMENT` (k below 2, horizon 0),
/// `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`.
///
/// # Safety
/// `out_floats` NULL or valid for writing one `size_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_choice_synthesis_work_floats(
    k: usize,
    horizon: u32,
    out_floats: *mut usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out_floats) });
    if k > MAX_CHOICE || horizon as usize > MAX_HORIZON {
        return CONSIM_STATUS_CAPACITY_EXCEEDED;
    }
    if k < 2 || horizon == 0 {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    }
    out.write(work_floats(k, horizon as usize));
    CONSIM_STATUS_OK
}

/// Synthesises a best-of-K query of `k` trajectories (`2 ≤ k ≤ CONSIM_CHOICE_MAX_OPTIONS` =
/// 8) for the scenario of `config` and the posterior `posterior` (dimension 5, the ConSim
/// features), maximising the information gain (nats, `0 ≤ I ≤ ln k`) of the answer "option
/// c is best" under the Plackett–Luce / softmax model with the posterior's β. `config` as for
/// `consim_query_synthesize`; its `objective` must be `CONSIM_ACQUISITION_INFORMATION_GAIN`
/// (the segments are not used). Writes, option-major (option `c` first at `c·(H+1)·4`,
/// `c·H·2`, `c·H·5`): the states `x_0..x_H` (`[x, y, θ, v]`, m, m, rad, m/s; all options
/// share `x_0`), the controls `u_0..u_{H−1}` (`[δ, a]`, rad, m/s²), the per-step features
/// `φ_t`, the feature totals `Φ_1..Φ_k` (`totals_len == 5·k`) and the information gain
/// (`*out_value`). `H` is `config->horizon` or the scenario's 148. Deterministic from the
/// seeds; `k = 2` gives the bits of `consim_query_synthesize` (information gain). The
/// posterior is not changed.
///
/// Cost: the evaluation budget `config->evaluations`, each `k` rollouts of `H` steps and
/// their adjoint passes.
///
/// Errors (no output is written): `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_UNKNOWN_ENUM`
/// (scenario or objective), `CONSIM_STATUS_INVALID_ARGUMENT` (k below 2, an objective other
/// than the information gain, zero starts or budget, budget below starts, zero intervals or
/// more than the horizon, empty/inverted/out-of-range bounds, `optimize_start` not 0/1),
/// `CONSIM_STATUS_NON_FINITE` (NaN/inf bounds; every start gave a non-finite value),
/// `CONSIM_STATUS_CAPACITY_EXCEEDED` (k above 8, intervals above 10, horizon above 200),
/// `CONSIM_STATUS_DIMENSION_MISMATCH` (posterior dimension not 5, `totals_len` not `5·k`),
/// `CONSIM_STATUS_BUFFER_TOO_SMALL` (workspace below `CONSIM_CHOICE_SYNTHESIS_WORK_FLOATS`,
/// `states_len` below `k·(H+1)·4`, `controls_len` below `k·H·2`, `phi_len` below `k·H·5`).
///
/// # Safety
/// `config` valid for reading; `posterior` as for `consim_posterior_deinit`; `work` valid
/// for writing `work_len` floats; `states`, `controls`, `phi`, `totals` for `states_len`,
/// `controls_len`, `phi_len`, `totals_len` floats and `out_value` for one float; no buffer
/// overlaps another or the posterior.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_query_synthesize_choice(
    config: *const consim_synthesis_config_t,
    posterior: *mut consim_posterior_t,
    k: usize,
    work: *mut f32,
    work_len: usize,
    states: *mut f32,
    states_len: usize,
    controls: *mut f32,
    controls_len: usize,
    phi: *mut f32,
    phi_len: usize,
    totals: *mut f32,
    totals_len: usize,
    out_value: *mut f32,
) -> consim_status_t {
    // SAFETY: forwarded (the caller's promises of the # Safety section).
    let c = tri!(unsafe { input_value(config) });
    // SAFETY: forwarded.
    let work = tri!(unsafe { output(work, work_len) });
    // SAFETY: forwarded.
    let states = tri!(unsafe { output(states, states_len) });
    // SAFETY: forwarded.
    let controls = tri!(unsafe { output(controls, controls_len) });
    // SAFETY: forwarded.
    let phi = tri!(unsafe { output(phi, phi_len) });
    // SAFETY: forwarded.
    let value_out = tri!(unsafe { Out::new(out_value) });
    if k > MAX_CHOICE {
        return CONSIM_STATUS_CAPACITY_EXCEEDED;
    }
    if k < 2 {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    }
    // SAFETY: forwarded.
    let totals_out = tri!(unsafe { output_exact(totals, totals_len, FEATURES * k) });
    let (scenario, cfg) = tri!(core_config(&c));
    // SAFETY: forwarded.
    let (st, arena) = tri!(unsafe { handle::get_with_arena::<PosteriorState, _>(posterior) });
    let post = tri_core!(Posterior::attach(st.clone(), arena));
    if post.config().dim != FEATURES {
        return CONSIM_STATUS_DIMENSION_MISMATCH;
    }
    let Some((scratch, work)) = work.split_at_mut_checked(CONSIM_CHOICE_SYNTHESIS_SCRATCH_FLOATS)
    else {
        return CONSIM_STATUS_BUFFER_TOO_SMALL;
    };
    let mut ws = ChoiceWork::new(work);
    let scratch = scratch.as_mut_ptr().cast::<Scratch>();
    // SAFETY: `scratch` points to CONSIM_CHOICE_SYNTHESIS_SCRATCH_FLOATS writable floats
    // borrowed exclusively for this call (≥ size_of::<Scratch>() bytes, and f32 alignment ≥
    // align_of::<Scratch>(): both checked at compile time); a whole valid Scratch is written
    // (part by part: the optimiser's blank is all zero bits, the world's blank the constant
    // `consim_world_init` also writes) before the reference is made, and the floats are not
    // used as floats again in this call.
    let Scratch { world, optimiser } = unsafe {
        core::ptr::addr_of_mut!((*scratch).world).write(World::BLANK);
        core::ptr::addr_of_mut!((*scratch).optimiser).write(ChoiceSynthesisScratch::BLANK);
        &mut *scratch
    };
    // The scenario's world, built in place (it cannot fail for a checked configuration).
    tri_core!(world.init(&scenario));
    world.reset(c.world_seed);
    let bufs = ChoiceBuffers {
        states,
        controls,
        phi,
        npc: &mut [],
    };
    let set = tri_core!(post.sample_set());
    let r = tri_core!(synthesize_choice(
        world, &set, &cfg, k, &mut ws, bufs, optimiser
    ));
    totals_out
        .iter_mut()
        .zip(r.totals.as_flattened())
        .for_each(|(o, v)| *o = *v);
    value_out.write(r.value);
    CONSIM_STATUS_OK
}
