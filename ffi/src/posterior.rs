//! `consim_posterior_t`: the posterior over reward weights `w` (thesis section 5.3, eq. 5.4–5.7,
//! multiple evidence eq. 5.12) in caller memory, with the acquisition functions of section 5.4
//! and 5.10 evaluated on its samples. The core type is
//! [`consim_core::reward::Posterior`]; this file only checks C arguments and forwards.
//!
//! Memory: `CONSIM_POSTERIOR_FOOTPRINT(dim, samples, evidence_capacity)` bytes, aligned to
//! `CONSIM_ALIGN`: a fixed header of `CONSIM_POSTERIOR_HEADER_BYTES` then an `f32` arena of
//! `samples·(dim+3) + evidence_capacity·(dim+1) + 2·dim²` floats. The reference
//! configuration `dim = 5, samples = 512, evidence_capacity = 256` needs 22 984 bytes.

use crate::check::{finite_fields, input, input_value, output, Out};
use crate::handle::{self, assert_layout, footprint, Object};
use crate::status::consim_status_t::{self, *};
use consim_core::query::{self, Acquisition};
use consim_core::reward::{Answer, Posterior, PosteriorConfig, PosteriorState, Prior, Sampler};
use core::ffi::c_void;

/// Bytes of the fixed part of a `consim_posterior_t` (before its arena).
pub const CONSIM_POSTERIOR_HEADER_BYTES: usize = 256;
/// Largest number of answers in one `consim_posterior_add_answers` call and of segments in
/// one segment-information call.
pub const CONSIM_POSTERIOR_MAX_BATCH: usize = 64;
/// Largest number of segments of `consim_posterior_joint_information` (2^8 answer patterns).
pub const CONSIM_POSTERIOR_MAX_JOINT: usize = 8;
/// Footprint in bytes of the reference configuration (dim 5, 512 samples, 256 answers);
/// equals `CONSIM_POSTERIOR_FOOTPRINT(5, 512, 256)` (tested).
pub const CONSIM_POSTERIOR_REFERENCE_FOOTPRINT: usize = 22_984;

/// Sampler `consim_posterior_config_t.sampler`: weighted particles, reweighted per answer,
/// systematically resampled when the effective sample size drops below M/2, then rejuvenated
/// by `rejuvenation_steps` Metropolis steps over all evidence (default).
pub const CONSIM_SAMPLER_PARTICLES: u32 = 0;
/// Sampler: the thesis' Metropolis chain re-run over all evidence after every answer
/// (`step`, `burn_in`, `thinning`), for A/B comparison.
pub const CONSIM_SAMPLER_METROPOLIS: u32 = 1;

/// Prior `consim_posterior_config_t.prior`: uniform in the unit ball ‖w‖ ≤ 1 (thesis
/// section 5.3; default).
pub const CONSIM_PRIOR_UNIT_BALL: u32 = 0;
/// Prior: uniform on the unit sphere ‖w‖ = 1 (APReL's): every sample has unit norm, the
/// Metropolis proposals are projected onto the sphere. Goodness m and alignment are defined
/// as on the ball; on the sphere m = ‖E[w]‖ · alignment.
pub const CONSIM_PRIOR_UNIT_SPHERE: u32 = 1;

const _: () = assert!(
    Prior::UnitBall.code() == CONSIM_PRIOR_UNIT_BALL
        && Prior::UnitSphere.code() == CONSIM_PRIOR_UNIT_SPHERE
);

/// Acquisition: information gain `H(p̄) − Σ π_m H(p_m)` in nats (default).
pub const CONSIM_ACQUISITION_INFORMATION_GAIN: u32 = 0;
/// Acquisition: Sadigh's volume removal `min(E[1 − f_ψ], E[1 − f_−ψ])`,
/// `f = min(1, exp(β w·ψ))` (never the logistic f, which ψ = 0 maximises).
pub const CONSIM_ACQUISITION_VOLUME_REMOVAL: u32 = 1;
/// Acquisition: a uniform random score (a uniformly random query; no gradient, so not a
/// synthesis objective).
pub const CONSIM_ACQUISITION_RANDOM: u32 = 2;
/// Acquisition: joint information I(w; I_1..I_k) of the k ≤ 8 segment answers of a segmented
/// query (eq. 5.12); on one query (k = 1) the information gain.
pub const CONSIM_ACQUISITION_JOINT_INFORMATION: u32 = 3;

// The C codes are the core's one enumeration.
const _: () = assert!(
    Acquisition::InformationGain.code() == CONSIM_ACQUISITION_INFORMATION_GAIN
        && Acquisition::VolumeRemoval.code() == CONSIM_ACQUISITION_VOLUME_REMOVAL
        && Acquisition::Random.code() == CONSIM_ACQUISITION_RANDOM
        && Acquisition::JointInformation.code() == CONSIM_ACQUISITION_JOINT_INFORMATION
);

/// Answer code: τ_A preferred (I = +1).
pub const CONSIM_ANSWER_PREFER_A: i32 = 1;
/// Answer code: τ_B preferred (I = −1).
pub const CONSIM_ANSWER_PREFER_B: i32 = -1;
/// Answer code: "about equal" (only with `delta > 0`).
pub const CONSIM_ANSWER_ABOUT_EQUAL: i32 = 0;
/// Output code of `consim_user_respond` only: the skip teacher "can't tell" (no evidence; a
/// learner closes the query with `consim_learner_skip`). Never an answer to a posterior.
pub const CONSIM_ANSWER_CANT_TELL: i32 = 2;

/// Opaque handle of a posterior; points into memory the caller owns.
pub struct consim_posterior_t {
    _private: [u8; 0],
}

/// Configuration of a posterior. Fill it with `consim_posterior_config_default`, then change
/// fields. Ranges (checked by `consim_posterior_init` / `_footprint`):
/// `1 ≤ dim ≤ 16`, `2 ≤ samples ≤ 65536`, `1 ≤ evidence_capacity ≤ 65536`,
/// `0 < beta ≤ 1000`, `0 ≤ delta ≤ 20`, `0 < step ≤ 2`, `rejuvenation_steps ≤ 10000`,
/// `0 < rejuvenation_scale ≤ 10`, `burn_in ≤ 10^6`, `1 ≤ thinning ≤ 10000`, `prior` a
/// `CONSIM_PRIOR_*` code.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct consim_posterior_config_t {
    /// Feature dimension d (length of w and ψ).
    pub dim: u32,
    /// Number of samples M.
    pub samples: u32,
    /// Maximum number of stored answers (a K-segment answer uses K).
    pub evidence_capacity: u32,
    /// `CONSIM_SAMPLER_PARTICLES` or `CONSIM_SAMPLER_METROPOLIS`.
    pub sampler: u32,
    /// Rationality β of the likelihood σ(I·β·w·ψ) (eq. 5.7; thesis 1).
    pub beta: f32,
    /// Weak-preference margin δ (0 = strict answers only, the thesis default).
    pub delta: f32,
    /// Proposal standard deviation of the Metropolis chain (units of w; default 0.1).
    pub step: f32,
    /// Metropolis steps per particle after each resampling (default 10).
    pub rejuvenation_steps: u32,
    /// Multiplier of the particle-covariance proposal (default 2.38/sqrt(dim)).
    pub rejuvenation_scale: f32,
    /// Burn-in of the Metropolis chain (default 1000).
    pub burn_in: u32,
    /// Thinning of the Metropolis chain (default 50).
    pub thinning: u32,
    /// `CONSIM_PRIOR_UNIT_BALL` (default) or `CONSIM_PRIOR_UNIT_SPHERE`.
    pub prior: u32,
}

pub(crate) fn to_core(c: &consim_posterior_config_t) -> Result<PosteriorConfig, consim_status_t> {
    finite_fields(&[c.beta, c.delta, c.step, c.rejuvenation_scale])?;
    let sampler = match c.sampler {
        CONSIM_SAMPLER_PARTICLES => Sampler::Particles,
        CONSIM_SAMPLER_METROPOLIS => Sampler::Metropolis,
        _ => return Err(CONSIM_STATUS_UNKNOWN_ENUM),
    };
    let prior = Prior::from_code(c.prior).ok_or(CONSIM_STATUS_UNKNOWN_ENUM)?;
    let cfg = PosteriorConfig {
        dim: c.dim as usize,
        samples: c.samples as usize,
        evidence_capacity: c.evidence_capacity as usize,
        beta: c.beta,
        delta: c.delta,
        sampler,
        step: c.step,
        rejuvenation_steps: c.rejuvenation_steps,
        rejuvenation_scale: c.rejuvenation_scale,
        burn_in: c.burn_in,
        thinning: c.thinning,
        prior,
    };
    cfg.validate().map_err(consim_status_t::from)?;
    Ok(cfg)
}

impl Object for PosteriorState {
    const MAGIC: u32 = 0xC515_0004;
    const HEADER_BYTES: usize = CONSIM_POSTERIOR_HEADER_BYTES;
    fn arena_floats(&self) -> usize {
        self.config().floats_needed()
    }
    fn consistent(&self) -> bool {
        self.config().validate().is_ok() && self.evidence_len() <= self.config().evidence_capacity
    }
}
const _: () = assert_layout::<PosteriorState>();

fn footprint_of(cfg: &PosteriorConfig) -> Result<usize, consim_status_t> {
    let floats = PosteriorConfig::floats_for(cfg.dim, cfg.samples, cfg.evidence_capacity)
        .ok_or(CONSIM_STATUS_INVALID_ARGUMENT)?;
    footprint::<PosteriorState>(floats).ok_or(CONSIM_STATUS_INVALID_ARGUMENT)
}

/// Writes the default configuration for the given sizes to `*out_config`: particles, β = 1,
/// δ = 0 (strict), step 0.1, 10 rejuvenation steps with scale 2.38/sqrt(dim), burn-in 1000,
/// thinning 50, the unit-ball prior. The sizes are not range-checked here (`consim_posterior_init` does).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED` (`out_config`).
///
/// # Safety
/// `out_config` must be NULL or valid for writing one `consim_posterior_config_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_posterior_config_default(
    dim: u32,
    samples: u32,
    evidence_capacity: u32,
    out_config: *mut consim_posterior_config_t,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let out = tri!(unsafe { Out::new(out_config) });
    let c = PosteriorConfig::particles(dim as usize, samples as usize, evidence_capacity as usize);
    out.write(consim_posterior_config_t {
        dim,
        samples,
        evidence_capacity,
        sampler: CONSIM_SAMPLER_PARTICLES,
        beta: c.beta,
        delta: c.delta,
        step: c.step,
        rejuvenation_steps: c.rejuvenation_steps,
        rejuvenation_scale: c.rejuvenation_scale,
        burn_in: c.burn_in,
        thinning: c.thinning,
        prior: c.prior.code(),
    });
    CONSIM_STATUS_OK
}

/// Writes the bytes of memory a posterior with `*config` needs to `*out_bytes` (equal to
/// `CONSIM_POSTERIOR_FOOTPRINT(dim, samples, evidence_capacity)`).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_NON_FINITE` (NaN/inf in a float field), `CONSIM_STATUS_INVALID_ARGUMENT`
/// (a field out of range), `CONSIM_STATUS_UNKNOWN_ENUM` (`sampler`, `prior`).
///
/// # Safety
/// `config` valid for reading one config; `out_bytes` valid for writing one `size_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_posterior_footprint(
    config: *const consim_posterior_config_t,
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

/// Creates a posterior in `mem` (at least the footprint, aligned to `CONSIM_ALIGN`): M samples
/// drawn uniformly from the unit ball (the prior, section 5.3), no evidence. `seed` fixes
/// every random stream (same seed and answers ⇒ same bits on every target).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_BUFFER_TOO_SMALL` (`mem_len` below the footprint),
/// `CONSIM_STATUS_NON_FINITE` (NaN/inf in a config float field),
/// `CONSIM_STATUS_INVALID_ARGUMENT` (a config field out of range), `CONSIM_STATUS_UNKNOWN_ENUM`
/// (`sampler`). Nothing is written on error.
///
/// # Safety
/// `mem` valid for writes of `mem_len` bytes and not holding another live object; `config`
/// valid for reading; `out_posterior` valid for writing one pointer.
#[no_mangle]
pub unsafe extern "C" fn consim_posterior_init(
    mem: *mut c_void,
    mem_len: usize,
    config: *const consim_posterior_config_t,
    seed: u64,
    out_posterior: *mut *mut consim_posterior_t,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let c = tri!(unsafe { input_value(config) });
    let cfg = tri!(to_core(&c));
    let floats = cfg.floats_needed();
    // SAFETY: forwarded from this function's contract.
    unsafe {
        handle::init_with(
            mem,
            mem_len,
            floats,
            |arena| {
                Posterior::new(cfg, arena, seed)
                    .map(Posterior::into_state)
                    .map_err(consim_status_t::from)
            },
            out_posterior,
        )
    }
}

/// De-initialises `posterior`; later use gives `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`.
///
/// # Safety
/// `posterior` NULL or the memory given to `consim_posterior_init`.
#[no_mangle]
pub unsafe extern "C" fn consim_posterior_deinit(
    posterior: *mut consim_posterior_t,
) -> consim_status_t {
    // SAFETY: forwarded.
    unsafe { handle::deinit::<PosteriorState, _>(posterior) }
}

/// Runs `f` on the attached posterior and stores the new state only if `f` succeeds.
///
/// # Safety
/// `h` NULL or the memory given to `consim_posterior_init`.
pub(crate) unsafe fn with_posterior<R>(
    h: *mut consim_posterior_t,
    f: impl FnOnce(&mut Posterior<'_>) -> Result<R, consim_status_t>,
) -> Result<R, consim_status_t> {
    // SAFETY: forwarded.
    let (st, arena) = unsafe { handle::get_with_arena::<PosteriorState, _>(h)? };
    // Used inside the Result: moving the posterior out of it would copy it (the stack would
    // hold it twice during the call).
    let mut attached = Posterior::attach(st.clone(), arena);
    let p = match &mut attached {
        Ok(p) => p,
        Err(e) => return Err(consim_status_t::from(*e)),
    };
    let r = f(p)?;
    st.clone_from(p.state());
    Ok(r)
}

fn answers_from(
    codes: &[i32],
    out: &mut [Answer; CONSIM_POSTERIOR_MAX_BATCH],
) -> Result<usize, consim_status_t> {
    if codes.len() > CONSIM_POSTERIOR_MAX_BATCH {
        return Err(CONSIM_STATUS_CAPACITY_EXCEEDED);
    }
    for (o, &c) in out.iter_mut().zip(codes) {
        *o = Answer::from_code(c).map_err(consim_status_t::from)?;
    }
    Ok(codes.len())
}

/// Updates the posterior with one answer to the query `ψ = Φ(τ_A) − Φ(τ_B)` (`psi_len ==
/// dim` floats): `answer` is `CONSIM_ANSWER_PREFER_A` (+1), `CONSIM_ANSWER_PREFER_B` (−1) or,
/// with `delta > 0`, `CONSIM_ANSWER_ABOUT_EQUAL` (0). Cost bounded by the configuration (see
/// the core's `Posterior` documentation).
///
/// Errors (the posterior is then unchanged, bit for bit): `CONSIM_STATUS_NULL_POINTER`,
/// `CONSIM_STATUS_MISALIGNED`, `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`,
/// `CONSIM_STATUS_DIMENSION_MISMATCH` (`psi_len != dim`), `CONSIM_STATUS_NON_FINITE`
/// (NaN/inf in ψ), `CONSIM_STATUS_INVALID_ARGUMENT` (ψ zero or with norm above 10^6, an
/// answer other than +1/−1, or 0 with `delta == 0`), `CONSIM_STATUS_CAPACITY_EXCEEDED`
/// (evidence store full).
///
/// # Safety
/// `posterior` as for `consim_posterior_deinit`; `psi` valid for reading `psi_len` floats.
#[no_mangle]
pub unsafe extern "C" fn consim_posterior_add_answer(
    posterior: *mut consim_posterior_t,
    psi: *const f32,
    psi_len: usize,
    answer: i32,
) -> consim_status_t {
    // SAFETY: forwarded.
    unsafe { consim_posterior_add_answers(posterior, psi, psi_len, &answer, 1) }
}

/// Multiple-evidence update with the `k` answers of a segmented query (eq. 5.12: product of
/// the k segment likelihoods): `psis` holds ψ_1..ψ_k row-major (`psis_len == k·dim`),
/// `answers` the k answer codes. `1 ≤ k ≤ CONSIM_POSTERIOR_MAX_BATCH`.
///
/// Errors: as `consim_posterior_add_answer`, plus `CONSIM_STATUS_CAPACITY_EXCEEDED` for
/// `k > CONSIM_POSTERIOR_MAX_BATCH` or if the k items do not fit, and
/// `CONSIM_STATUS_INVALID_ARGUMENT` for `k == 0`. All-or-nothing: on error nothing changes.
///
/// # Safety
/// `posterior` as for `consim_posterior_deinit`; `psis` valid for `psis_len` floats;
/// `answers` valid for `k` `int32_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_posterior_add_answers(
    posterior: *mut consim_posterior_t,
    psis: *const f32,
    psis_len: usize,
    answers: *const i32,
    k: usize,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let psis = tri!(unsafe { input(psis, psis_len) });
    // SAFETY: as above.
    let codes = tri!(unsafe { input(answers, k) });
    let mut buf = [Answer::PreferA; CONSIM_POSTERIOR_MAX_BATCH];
    let n = tri!(answers_from(codes, &mut buf));
    // SAFETY: forwarded.
    tri!(unsafe {
        with_posterior(posterior, |p| {
            p.update_many(psis, buf.get(..n).unwrap_or(&[]))
                .map_err(consim_status_t::from)
        })
    });
    CONSIM_STATUS_OK
}

/// Read-only access to the attached posterior.
///
/// # Safety
/// As [`with_posterior`].
pub(crate) unsafe fn read<R>(
    h: *mut consim_posterior_t,
    f: impl FnOnce(&Posterior<'_>) -> Result<R, consim_status_t>,
) -> Result<R, consim_status_t> {
    // SAFETY: forwarded.
    let (st, arena) = unsafe { handle::get_with_arena::<PosteriorState, _>(h)? };
    // Used inside the Result (as in `with_posterior`: no second copy on the stack).
    match &Posterior::attach(st.clone(), arena) {
        Ok(p) => f(p),
        Err(e) => Err(consim_status_t::from(*e)),
    }
}

/// Copies `src` to `dst[..src.len()]`, or fails with BUFFER_TOO_SMALL without writing.
fn copy_out(dst: &mut [f32], src: &[f32]) -> Result<(), consim_status_t> {
    let d = dst
        .get_mut(..src.len())
        .ok_or(CONSIM_STATUS_BUFFER_TOO_SMALL)?;
    d.copy_from_slice(src);
    Ok(())
}

/// Copies the samples w_m (row-major M × dim) to `out` (`out_len ≥ M·dim` floats).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_BUFFER_TOO_SMALL`. Nothing written on error.
///
/// # Safety
/// `posterior` as for `consim_posterior_deinit`; `out` valid for writing `out_len` floats.
#[no_mangle]
pub unsafe extern "C" fn consim_posterior_samples(
    posterior: *mut consim_posterior_t,
    out: *mut f32,
    out_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let out = tri!(unsafe { output(out, out_len) });
    // SAFETY: forwarded.
    tri!(unsafe { read(posterior, |p| copy_out(out, p.samples())) });
    CONSIM_STATUS_OK
}

/// Copies the normalised weights π_m (M floats, sum 1) to `out` (`out_len ≥ M`).
///
/// Errors: as `consim_posterior_samples`.
///
/// # Safety
/// As `consim_posterior_samples`.
#[no_mangle]
pub unsafe extern "C" fn consim_posterior_weights(
    posterior: *mut consim_posterior_t,
    out: *mut f32,
    out_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let out = tri!(unsafe { output(out, out_len) });
    // SAFETY: forwarded.
    tri!(unsafe { read(posterior, |p| copy_out(out, p.weights())) });
    CONSIM_STATUS_OK
}

/// Writes the posterior mean E[w] (`dim` floats) to `out` (`out_len ≥ dim`); with
/// `normalised != 0` writes E[w]/|E[w]| instead (zeros if the mean is zero).
///
/// Errors: as `consim_posterior_samples`.
///
/// # Safety
/// As `consim_posterior_samples`.
#[no_mangle]
pub unsafe extern "C" fn consim_posterior_mean(
    posterior: *mut consim_posterior_t,
    normalised: u32,
    out: *mut f32,
    out_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let out = tri!(unsafe { output(out, out_len) });
    // SAFETY: forwarded.
    tri!(unsafe {
        read(posterior, |p| {
            let d = p.config().dim;
            let mut m = [0.0f32; consim_core::reward::MAX_DIM];
            let m = &mut m[..d.min(consim_core::reward::MAX_DIM)];
            if normalised != 0 {
                p.mean_direction(m).map_err(consim_status_t::from)?;
            } else {
                p.mean(m).map_err(consim_status_t::from)?;
            }
            copy_out(out, m)
        })
    });
    CONSIM_STATUS_OK
}

/// Writes the posterior covariance (row-major dim × dim) to `out` (`out_len ≥ dim²`).
///
/// Errors: as `consim_posterior_samples`.
///
/// # Safety
/// As `consim_posterior_samples`.
#[no_mangle]
pub unsafe extern "C" fn consim_posterior_covariance(
    posterior: *mut consim_posterior_t,
    out: *mut f32,
    out_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let out = tri!(unsafe { output(out, out_len) });
    // SAFETY: forwarded.
    tri!(unsafe {
        read(posterior, |p| {
            let d = p.config().dim;
            let mut c = [0.0f32; consim_core::reward::MAX_DIM * consim_core::reward::MAX_DIM];
            let c =
                &mut c[..(d * d).min(consim_core::reward::MAX_DIM * consim_core::reward::MAX_DIM)];
            p.covariance(c).map_err(consim_status_t::from)?;
            copy_out(out, c)
        })
    });
    CONSIM_STATUS_OK
}

/// Writes scalar diagnostics: effective sample size 1/Σπ² (in [1, M]) to `*out_ess`, the
/// number of stored answers to `*out_evidence`. Either pointer may be NULL if not wanted.
///
/// Errors: `CONSIM_STATUS_MISALIGNED`, `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`,
/// `CONSIM_STATUS_NULL_POINTER` (handle NULL).
///
/// # Safety
/// `posterior` as for `consim_posterior_deinit`; each out pointer NULL or valid for writing.
#[no_mangle]
pub unsafe extern "C" fn consim_posterior_stats(
    posterior: *mut consim_posterior_t,
    out_ess: *mut f32,
    out_evidence: *mut usize,
) -> consim_status_t {
    // SAFETY: forwarded (NULL allowed, checked below).
    let ess_out = tri!(unsafe { Out::optional(out_ess) });
    // SAFETY: as above.
    let ev_out = tri!(unsafe { Out::optional(out_evidence) });
    // SAFETY: forwarded.
    let (ess, n) = tri!(unsafe { read(posterior, |p| Ok((p.ess(), p.evidence().len()))) });
    if let Some(o) = ess_out {
        o.write(ess);
    }
    if let Some(o) = ev_out {
        o.write(n);
    }
    CONSIM_STATUS_OK
}

/// Writes the goodness m = E[w·w_true/(|w||w_true|)] (thesis eq. 6.1) to `*out_goodness` and
/// the alignment cos(E[w], w_true) to `*out_alignment` (either may be NULL). `w_true` has
/// `len == dim` floats, finite and non-zero. Note: m rewards an overconfident posterior.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_DIMENSION_MISMATCH`,
/// `CONSIM_STATUS_NON_FINITE`, `CONSIM_STATUS_INVALID_ARGUMENT` (zero `w_true`).
///
/// # Safety
/// `posterior` as for `consim_posterior_deinit`; `w_true` valid for `len` floats; outs NULL or
/// valid for writing one float.
#[no_mangle]
pub unsafe extern "C" fn consim_posterior_goodness(
    posterior: *mut consim_posterior_t,
    w_true: *const f32,
    len: usize,
    out_goodness: *mut f32,
    out_alignment: *mut f32,
) -> consim_status_t {
    // SAFETY: forwarded.
    let w = tri!(unsafe { input(w_true, len) });
    // SAFETY: forwarded (NULL allowed).
    let g_out = tri!(unsafe { Out::optional(out_goodness) });
    // SAFETY: forwarded (NULL allowed).
    let a_out = tri!(unsafe { Out::optional(out_alignment) });
    // SAFETY: forwarded.
    let (g, a) = tri!(unsafe {
        read(posterior, |p| {
            let g = p.goodness(w).map_err(consim_status_t::from)?;
            let a = p.alignment(w).map_err(consim_status_t::from)?;
            Ok((g, a))
        })
    });
    if let Some(o) = g_out {
        o.write(g);
    }
    if let Some(o) = a_out {
        o.write(a);
    }
    CONSIM_STATUS_OK
}

/// Writes the posterior predictive probability P(answer | ψ, D) = Σ π_m P(answer | w_m) of an
/// answer code to a new query ψ (`psi_len == dim`; zero ψ allowed) to `*out`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_DIMENSION_MISMATCH`,
/// `CONSIM_STATUS_NON_FINITE`, `CONSIM_STATUS_INVALID_ARGUMENT` (answer code, norm of ψ).
///
/// # Safety
/// `posterior` as for `consim_posterior_deinit`; `psi` valid for `psi_len` floats; `out`
/// valid for writing one float.
#[no_mangle]
pub unsafe extern "C" fn consim_posterior_predictive(
    posterior: *mut consim_posterior_t,
    psi: *const f32,
    psi_len: usize,
    answer: i32,
    out: *mut f32,
) -> consim_status_t {
    // SAFETY: forwarded.
    let psi = tri!(unsafe { input(psi, psi_len) });
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out) });
    let a = tri_core!(Answer::from_code(answer));
    // SAFETY: forwarded.
    let v = tri!(unsafe {
        read(posterior, |p| {
            p.predictive(psi, a).map_err(consim_status_t::from)
        })
    });
    out.write(v);
    CONSIM_STATUS_OK
}

pub(crate) fn acquisition_of(a: u32) -> Result<Acquisition, consim_status_t> {
    Acquisition::from_u32(a).ok_or(CONSIM_STATUS_UNKNOWN_ENUM)
}

/// Scores the query ψ (`psi_len == dim`; zero allowed) with `acquisition`
/// (`CONSIM_ACQUISITION_*`) on the current samples, writing the score to `*out` (nats for
/// information gain and joint information). With `CONSIM_ACQUISITION_JOINT_INFORMATION`,
/// `psi` may hold `k` segment queries (`psi_len == k·dim`, `1 ≤ k ≤ 8`). The random
/// acquisition advances the posterior's query stream.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_UNKNOWN_ENUM`,
/// `CONSIM_STATUS_DIMENSION_MISMATCH`, `CONSIM_STATUS_NON_FINITE`,
/// `CONSIM_STATUS_INVALID_ARGUMENT` (norm of ψ above 10^6), `CONSIM_STATUS_CAPACITY_EXCEEDED`
/// (joint information of more than 8 segments).
///
/// # Safety
/// As `consim_posterior_predictive`.
#[no_mangle]
pub unsafe extern "C" fn consim_posterior_acquisition(
    posterior: *mut consim_posterior_t,
    acquisition: u32,
    psi: *const f32,
    psi_len: usize,
    out: *mut f32,
) -> consim_status_t {
    let acq = tri!(acquisition_of(acquisition));
    // SAFETY: forwarded.
    let psi = tri!(unsafe { input(psi, psi_len) });
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out) });
    // SAFETY: forwarded.
    let v = tri!(unsafe {
        with_posterior(posterior, |p| {
            let mut rng = p.query_rng().clone();
            let v = acq
                .score(&p.sample_set()?, psi, &mut rng)
                .map_err(consim_status_t::from)?;
            *p.query_rng() = rng;
            Ok(v)
        })
    });
    out.write(v);
    CONSIM_STATUS_OK
}

/// Information gain of ψ and its gradient ∂I/∂ψ (for query synthesis by trajectory
/// optimisation): writes I (nats) to `*out_value` and the gradient to `grad` (`grad_len ≥
/// dim`; `dim` floats written).
///
/// Errors: as `consim_posterior_acquisition` (no enum), plus `CONSIM_STATUS_BUFFER_TOO_SMALL`.
///
/// # Safety
/// As `consim_posterior_predictive`; `grad` valid for writing `grad_len` floats.
#[no_mangle]
pub unsafe extern "C" fn consim_posterior_information_gain_gradient(
    posterior: *mut consim_posterior_t,
    psi: *const f32,
    psi_len: usize,
    grad: *mut f32,
    grad_len: usize,
    out_value: *mut f32,
) -> consim_status_t {
    // SAFETY: forwarded.
    let psi = tri!(unsafe { input(psi, psi_len) });
    // SAFETY: forwarded.
    let grad = tri!(unsafe { output(grad, grad_len) });
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out_value) });
    // SAFETY: forwarded.
    let v = tri!(unsafe {
        read(posterior, |p| {
            let c = p.config();
            let mut g = [0.0f32; consim_core::reward::MAX_DIM];
            let g = &mut g[..c.dim.min(consim_core::reward::MAX_DIM)];
            let v = query::information_gain_gradient(&p.sample_set()?, psi, g)
                .map_err(consim_status_t::from)?;
            copy_out(grad, g)?;
            Ok(v)
        })
    });
    out.write(v);
    CONSIM_STATUS_OK
}

/// Per-segment information gains I_k of `k` segment queries (section 5.10): `psis` row-major
/// `k × dim` (`psis_len == k·dim`), gains written to `out[0..k]` (`out_len ≥ k`).
/// `1 ≤ k ≤ CONSIM_POSTERIOR_MAX_BATCH`.
///
/// Errors: as `consim_posterior_acquisition` (no enum), plus `CONSIM_STATUS_BUFFER_TOO_SMALL`
/// and `CONSIM_STATUS_CAPACITY_EXCEEDED` (`k` too large).
///
/// # Safety
/// `posterior` as for `consim_posterior_deinit`; `psis` valid for `psis_len` floats; `out`
/// valid for writing `out_len` floats.
#[no_mangle]
pub unsafe extern "C" fn consim_posterior_segment_information(
    posterior: *mut consim_posterior_t,
    psis: *const f32,
    psis_len: usize,
    k: usize,
    out: *mut f32,
    out_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let psis = tri!(unsafe { input(psis, psis_len) });
    // SAFETY: forwarded.
    let out = tri!(unsafe { output(out, out_len) });
    if k == 0 {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    }
    if k > CONSIM_POSTERIOR_MAX_BATCH {
        return CONSIM_STATUS_CAPACITY_EXCEEDED;
    }
    if out_len < k {
        return CONSIM_STATUS_BUFFER_TOO_SMALL;
    }
    // SAFETY: forwarded.
    tri!(unsafe {
        read(posterior, |p| {
            let c = p.config();
            if Some(psis.len()) != k.checked_mul(c.dim) {
                return Err(CONSIM_STATUS_DIMENSION_MISMATCH);
            }
            let mut g = [0.0f32; CONSIM_POSTERIOR_MAX_BATCH];
            let g = &mut g[..k.min(CONSIM_POSTERIOR_MAX_BATCH)];
            query::segment_information(&p.sample_set()?, psis, g).map_err(consim_status_t::from)?;
            copy_out(out, g)
        })
    });
    CONSIM_STATUS_OK
}

/// Joint information I(w; I_1..I_k) of all `k ≤ CONSIM_POSTERIOR_MAX_JOINT` answers of a
/// segmented query (eq. 5.12; exact over 2^k answer patterns), written to `*out` (nats).
///
/// Errors: as `consim_posterior_segment_information`.
///
/// # Safety
/// `posterior` as for `consim_posterior_deinit`; `psis` valid for `psis_len` floats; `out`
/// valid for writing one float.
#[no_mangle]
pub unsafe extern "C" fn consim_posterior_joint_information(
    posterior: *mut consim_posterior_t,
    psis: *const f32,
    psis_len: usize,
    k: usize,
    out: *mut f32,
) -> consim_status_t {
    // SAFETY: forwarded.
    let psis = tri!(unsafe { input(psis, psis_len) });
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out) });
    if k == 0 {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    }
    if k > CONSIM_POSTERIOR_MAX_JOINT {
        return CONSIM_STATUS_CAPACITY_EXCEEDED;
    }
    // SAFETY: forwarded.
    let v = tri!(unsafe {
        read(posterior, |p| {
            let c = p.config();
            if Some(psis.len()) != k.checked_mul(c.dim) {
                return Err(CONSIM_STATUS_DIMENSION_MISMATCH);
            }
            query::joint_information(&p.sample_set()?, psis).map_err(consim_status_t::from)
        })
    });
    out.write(v);
    CONSIM_STATUS_OK
}

/// The "smart segment query" (section 5.10): writes the index of the segment with the largest
/// information gain to `*out_index` and its gain to `*out_value` (may be NULL).
///
/// Errors: as `consim_posterior_segment_information`.
///
/// # Safety
/// As `consim_posterior_joint_information`; `out_index` valid for one `uint32_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_posterior_best_segment(
    posterior: *mut consim_posterior_t,
    psis: *const f32,
    psis_len: usize,
    k: usize,
    out_index: *mut u32,
    out_value: *mut f32,
) -> consim_status_t {
    // SAFETY: forwarded.
    let psis = tri!(unsafe { input(psis, psis_len) });
    // SAFETY: forwarded.
    let oi = tri!(unsafe { Out::new(out_index) });
    // SAFETY: forwarded (NULL allowed).
    let ov = tri!(unsafe { Out::optional(out_value) });
    if k == 0 {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    }
    if k > CONSIM_POSTERIOR_MAX_BATCH {
        return CONSIM_STATUS_CAPACITY_EXCEEDED;
    }
    // SAFETY: forwarded.
    let (i, v) = tri!(unsafe {
        read(posterior, |p| {
            let c = p.config();
            if Some(psis.len()) != k.checked_mul(c.dim) {
                return Err(CONSIM_STATUS_DIMENSION_MISMATCH);
            }
            query::best_segment(&p.sample_set()?, psis).map_err(consim_status_t::from)
        })
    });
    oi.write(i as u32);
    if let Some(o) = ov {
        o.write(v);
    }
    CONSIM_STATUS_OK
}

/// Greedy choice of `r = out_len` segments (`1 ≤ r ≤ min(k, 8)`) of `k` segment queries by
/// joint information (within 1 − 1/e of the best r-set); writes the indices in the order
/// picked to `out_indices[0..r]` and the joint information of the set to `*out_value` (may
/// be NULL).
///
/// Errors: as `consim_posterior_segment_information`; `CONSIM_STATUS_INVALID_ARGUMENT` for
/// `r == 0` or `r > k`.
///
/// # Safety
/// As `consim_posterior_joint_information`; `out_indices` valid for `out_len` `uint32_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_posterior_greedy_segments(
    posterior: *mut consim_posterior_t,
    psis: *const f32,
    psis_len: usize,
    k: usize,
    out_indices: *mut u32,
    out_len: usize,
    out_value: *mut f32,
) -> consim_status_t {
    // SAFETY: forwarded.
    let psis = tri!(unsafe { input(psis, psis_len) });
    // SAFETY: forwarded.
    let oi = tri!(unsafe { output(out_indices, out_len) });
    // SAFETY: forwarded (NULL allowed).
    let ov = tri!(unsafe { Out::optional(out_value) });
    if k == 0 || out_len == 0 || out_len > k {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    }
    if k > CONSIM_POSTERIOR_MAX_BATCH || out_len > CONSIM_POSTERIOR_MAX_JOINT {
        return CONSIM_STATUS_CAPACITY_EXCEEDED;
    }
    let mut chosen = [0usize; CONSIM_POSTERIOR_MAX_JOINT];
    // SAFETY: forwarded.
    let v = tri!(unsafe {
        read(posterior, |p| {
            let c = p.config();
            if Some(psis.len()) != k.checked_mul(c.dim) {
                return Err(CONSIM_STATUS_DIMENSION_MISMATCH);
            }
            let chosen = &mut chosen[..out_len.min(CONSIM_POSTERIOR_MAX_JOINT)];
            query::greedy_segments(&p.sample_set()?, psis, chosen).map_err(consim_status_t::from)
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

/// Query choice over a candidate set: the pair (i, j), i < j, of the `n` candidate feature
/// vectors `features` (row-major `n × dim`, `features_len == n·dim`, `2 ≤ n ≤ 1024`, each
/// norm ≤ 5·10^5) whose query ψ = Φ_i − Φ_j maximises `acquisition`, by exhaustive search
/// over all n(n−1)/2 pairs (first maximum in lexicographic order). Writes i, j and the score.
/// Ask "τ_i or τ_j?"; `CONSIM_ANSWER_PREFER_A` then means τ_i. The random acquisition
/// advances the posterior's query stream.
///
/// Cost: n(n−1)/2 acquisition evaluations of M·(dim+1) multiply-adds and 2M exponentials
/// or logarithms each (M samples): 780 pairs for n = 40, but 523 776 pairs for n = 1024
/// (10.5 s with M = 512 on x86-64). Equals `consim_posterior_best_pair_capped` with
/// `max_pairs = n(n−1)/2`; use that function to bound the work.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_UNKNOWN_ENUM`,
/// `CONSIM_STATUS_DIMENSION_MISMATCH`, `CONSIM_STATUS_NON_FINITE`,
/// `CONSIM_STATUS_INVALID_ARGUMENT` (`n < 2`, oversized features),
/// `CONSIM_STATUS_CAPACITY_EXCEEDED` (`n > 1024`). Nothing is written on error.
///
/// # Safety
/// `posterior` as for `consim_posterior_deinit`; `features` valid for `features_len` floats;
/// the outs valid for writing one value each (`out_score` may be NULL).
#[no_mangle]
pub unsafe extern "C" fn consim_posterior_best_pair(
    posterior: *mut consim_posterior_t,
    features: *const f32,
    features_len: usize,
    n: usize,
    acquisition: u32,
    out_first: *mut u32,
    out_second: *mut u32,
    out_score: *mut f32,
) -> consim_status_t {
    let all = query::pair_count(n.min(query::MAX_CANDIDATES)).max(1);
    // SAFETY: forwarded from this function's contract.
    unsafe {
        consim_posterior_best_pair_capped(
            posterior,
            features,
            features_len,
            n,
            acquisition,
            all,
            out_first,
            out_second,
            out_score,
        )
    }
}

/// As `consim_posterior_best_pair`, but evaluating at most `max_pairs` pairs: all
/// P = n(n−1)/2 pairs if `max_pairs ≥ P`, otherwise the `max_pairs` pairs at the
/// lexicographic indices ⌊k·P/max_pairs⌋, k = 0..max_pairs−1 (spread evenly over the
/// candidates; the same pairs on every call, no random numbers). Cost: min(max_pairs, P)
/// acquisition evaluations (each M·(dim+1) multiply-adds and 2M exponentials/logarithms)
/// plus P index increments (`max_pairs = 1000` with M = 512: 1/524 of the 10.5 s full search
/// over n = 1024, about 20 ms by proportion).
///
/// Errors: those of `consim_posterior_best_pair`; `CONSIM_STATUS_INVALID_ARGUMENT` also for
/// `max_pairs == 0`. Nothing is written on error.
///
/// # Safety
/// As `consim_posterior_best_pair`.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_posterior_best_pair_capped(
    posterior: *mut consim_posterior_t,
    features: *const f32,
    features_len: usize,
    n: usize,
    acquisition: u32,
    max_pairs: usize,
    out_first: *mut u32,
    out_second: *mut u32,
    out_score: *mut f32,
) -> consim_status_t {
    let acq = tri!(acquisition_of(acquisition));
    // SAFETY: forwarded.
    let feats = tri!(unsafe { input(features, features_len) });
    // SAFETY: forwarded.
    let o1 = tri!(unsafe { Out::new(out_first) });
    // SAFETY: forwarded.
    let o2 = tri!(unsafe { Out::new(out_second) });
    // SAFETY: forwarded (NULL allowed).
    let os = tri!(unsafe { Out::optional(out_score) });
    // SAFETY: forwarded.
    let c = tri!(unsafe {
        with_posterior(posterior, |p| {
            if Some(feats.len()) != n.checked_mul(p.config().dim) {
                return Err(CONSIM_STATUS_DIMENSION_MISMATCH);
            }
            let mut rng = p.query_rng().clone();
            let c = query::best_pair_within(&p.sample_set()?, feats, acq, max_pairs, &mut rng)
                .map_err(consim_status_t::from)?;
            *p.query_rng() = rng;
            Ok(c)
        })
    });
    o1.write(c.first as u32);
    o2.write(c.second as u32);
    if let Some(o) = os {
        o.write(c.score);
    }
    CONSIM_STATUS_OK
}
