//! `consim_segment_*`: temporal segmentation of a trajectory pair (thesis §5.7–5.8) and
//! segment features, on caller arrays. No object, no handle: every function is reentrant.
//!
//! Trajectories are arrays of `n_steps` states `[x (m), y (m), heading (rad), speed (m/s)]`
//! (`4·n_steps` floats, row-major) sampled every `dt` seconds. A segmentation is given by its
//! segment ends `0 < ends[0] < … < ends[K−1] = n_steps`: segment `k` holds the steps
//! `[ends[k−1], ends[k])` (with `ends[−1] = 0`).

use crate::check::{finite_fields, input, input_value, optional_output_exact, output, Out};
use crate::status::consim_status_t::{self, *};
use consim_core::segment::{
    count_invalid, segment_features, segment_pair_into, segmentation, Attribute, Criterion,
    PairMode, SegmentConfig, Segmentation, State, ATTRIBUTE_COUNT, STATE_DIM,
};

/// Largest number of segments one `consim_segment_pair` call can produce.
pub const CONSIM_SEGMENT_MAX_SEGMENTS: usize = 256;
/// Floats per trajectory state (`[x, y, heading, speed]`).
pub const CONSIM_STATE_DIM: usize = 4;
/// Number of attributes (entries of `consim_segment_config_t::epsilon`).
pub const CONSIM_ATTRIBUTE_COUNT: usize = 3;
/// Index of the speed attribute (m/s) in `epsilon`.
pub const CONSIM_ATTRIBUTE_SPEED: u32 = 0;
/// Index of the heading attribute (rad, unwrapped over time) in `epsilon`.
pub const CONSIM_ATTRIBUTE_HEADING: u32 = 1;
/// Index of the curvature attribute (1/m, heading change per distance) in `epsilon`.
pub const CONSIM_ATTRIBUTE_CURVATURE: u32 = 2;
/// Mode: one greedy scan with the criterion on both trajectories (minimum number of common
/// segments, all valid on both).
pub const CONSIM_SEGMENT_MODE_JOINT: u32 = 0;
/// Mode: the thesis' rule (segment each trajectory alone, apply the cuts of the one with more
/// segments to both; may break the criterion on the other trajectory).
pub const CONSIM_SEGMENT_MODE_THESIS_RULE: u32 = 1;
/// Default curvature minimum speed (m/s) of the curvature floor `v_min·dt`.
pub const CONSIM_SEGMENT_DEFAULT_CURVATURE_MIN_SPEED: f32 = 0.5;
/// Workspace words per step needed when `min_length ≥ 2` (see `CONSIM_SEGMENT_WORK_LEN`).
pub const CONSIM_SEGMENT_WORK_PER_STEP: usize = 21;

// The header constants are literals (cbindgen does not read the core crate); they must equal
// the core's values.
const _: () = {
    assert!(CONSIM_STATE_DIM == STATE_DIM);
    assert!(CONSIM_ATTRIBUTE_COUNT == ATTRIBUTE_COUNT);
    assert!(CONSIM_ATTRIBUTE_SPEED as usize == Attribute::Speed.index());
    assert!(CONSIM_ATTRIBUTE_HEADING as usize == Attribute::Heading.index());
    assert!(CONSIM_ATTRIBUTE_CURVATURE as usize == Attribute::Curvature.index());
    assert!(
        CONSIM_SEGMENT_DEFAULT_CURVATURE_MIN_SPEED
            == consim_core::segment::attribute::DEFAULT_CURVATURE_MIN_SPEED
    );
    assert!(segmentation::work_len(1, 2) == CONSIM_SEGMENT_WORK_PER_STEP + 3);
};

/// Segmentation criterion and limits (thesis §5.7).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct consim_segment_config_t {
    /// Range tolerance `ε` per attribute, indexed by `CONSIM_ATTRIBUTE_*`: a segment is valid
    /// when `max − min ≤ ε` of that attribute over the segment, for every attribute with
    /// `ε ≥ 0` (units m/s, rad, 1/m; `+inf` accepts any range). A negative value (or `-inf`)
    /// switches the attribute off. NaN gives `CONSIM_STATUS_NON_FINITE`.
    pub epsilon: [f32; CONSIM_ATTRIBUTE_COUNT],
    /// `v_min` (m/s, > 0) of the curvature floor `v_min·dt`; use
    /// `CONSIM_SEGMENT_DEFAULT_CURVATURE_MIN_SPEED` if unsure.
    pub curvature_min_speed: f32,
    /// Minimum segment length in steps (≥ 1; 1 = none). With ≥ 2 a workspace of
    /// `CONSIM_SEGMENT_WORK_LEN(n_steps, min_length)` words is needed.
    pub min_length: u32,
    /// Maximum number of segments: 0 = no limit (more than the output capacity is an error);
    /// `1 ≤ m ≤ CONSIM_SEGMENT_MAX_SEGMENTS` relaxes the tolerances by bisection until at most
    /// `m` segments (and the minimum length) can be met.
    pub max_segments: u32,
    /// `CONSIM_SEGMENT_MODE_JOINT` or `CONSIM_SEGMENT_MODE_THESIS_RULE`.
    pub mode: u32,
}

impl consim_segment_config_t {
    pub(crate) fn to_core(self) -> Result<SegmentConfig, consim_status_t> {
        finite_fields(&[self.curvature_min_speed])?;
        let mut criterion = Criterion::none();
        for (e, &v) in criterion.epsilon.iter_mut().zip(&self.epsilon) {
            if v.is_nan() {
                return Err(CONSIM_STATUS_NON_FINITE);
            }
            *e = (v >= 0.0).then_some(v);
        }
        criterion.curvature_min_speed = self.curvature_min_speed;
        let mode = match self.mode {
            CONSIM_SEGMENT_MODE_JOINT => PairMode::Joint,
            CONSIM_SEGMENT_MODE_THESIS_RULE => PairMode::ThesisRule,
            _ => return Err(CONSIM_STATUS_UNKNOWN_ENUM),
        };
        let max_segments = match self.max_segments {
            0 => None,
            m => Some(m as usize),
        };
        Ok(SegmentConfig {
            criterion,
            min_length: self.min_length as usize,
            max_segments,
            mode,
        })
    }
}

/// Checked trajectory: `n_steps` states of 4 floats.
///
/// # Safety
/// As [`input`]: `p` NULL or valid for reading `4·n_steps` floats.
unsafe fn trajectory<'a>(p: *const f32, n_steps: usize) -> Result<&'a [State], consim_status_t> {
    if n_steps.checked_mul(STATE_DIM).is_none() {
        return Err(CONSIM_STATUS_INVALID_ARGUMENT);
    }
    // SAFETY: [f32; 4] has the alignment of f32 (checked by `input`), and the caller promises
    // 4·n_steps floats = n_steps states.
    unsafe { input(p.cast::<State>(), n_steps) }
}

/// Workspace words (`uint32_t`) `consim_segment_pair` needs for `n_steps` steps and minimum
/// length `min_length`: 0 if `min_length ≤ 1`, else `21·n_steps + 3` (saturating). Equals the
/// macro `CONSIM_SEGMENT_WORK_LEN(n_steps, min_length)`. Cannot fail.
#[no_mangle]
pub extern "C" fn consim_segment_work_len(n_steps: usize, min_length: u32) -> usize {
    segmentation::work_len(n_steps, min_length as usize)
}

/// Common segmentation of trajectories A and B (`n_steps` states each, step `dt` s) under
/// `*config` (thesis §5.7): writes the segment ends to `ends[0..K]` and `K` to
/// `*out_n_segments`, and, if `out_epsilon` is not NULL, the tolerances actually used (3
/// floats, `epsilon_len == 3`, −1 for an attribute that is off; larger than configured when
/// `max_segments` forced a relaxation; `epsilon_len` is ignored when `out_epsilon` is NULL).
///
/// `work`/`work_len`: `consim_segment_work_len(n_steps, config->min_length)` words of scratch
/// (may be NULL with `work_len == 0` when `min_length ≤ 1`).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`;
/// `CONSIM_STATUS_DIMENSION_MISMATCH` (`out_epsilon` non-NULL with `epsilon_len != 3`);
/// `CONSIM_STATUS_EMPTY` (`n_steps == 0`); `CONSIM_STATUS_NON_FINITE` (NaN/±inf in a state,
/// `dt` or `curvature_min_speed`, NaN in `epsilon`); `CONSIM_STATUS_INVALID_ARGUMENT` (`dt ≤ 0`,
/// `curvature_min_speed ≤ 0`, `min_length == 0`, `n_steps` overflows, or the minimum length
/// admits no segmentation: infeasible with `max_segments == 0`, or `n_steps < min_length`);
/// `CONSIM_STATUS_UNKNOWN_ENUM` (`mode`); `CONSIM_STATUS_CAPACITY_EXCEEDED`
/// (`max_segments > CONSIM_SEGMENT_MAX_SEGMENTS`, or with `max_segments == 0` more than
/// `CONSIM_SEGMENT_MAX_SEGMENTS` segments needed); `CONSIM_STATUS_BUFFER_TOO_SMALL` (`work_len`
/// too small, or `ends_len` smaller than the number of segments). Nothing is written on error
/// except `work` (scratch, contents unspecified).
///
/// # Safety
/// `states_a`, `states_b` valid for reading `4·n_steps` floats; `config` valid for reading;
/// `work` NULL (with `work_len == 0`) or valid for writing `work_len` words; `ends` valid for
/// writing `ends_len` words; `out_n_segments` valid for writing; `out_epsilon` NULL or valid
/// for writing `epsilon_len` floats. No output may overlap an input.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_segment_pair(
    states_a: *const f32,
    states_b: *const f32,
    n_steps: usize,
    dt: f32,
    config: *const consim_segment_config_t,
    work: *mut u32,
    work_len: usize,
    ends: *mut u32,
    ends_len: usize,
    out_n_segments: *mut usize,
    out_epsilon: *mut f32,
    epsilon_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let a = tri!(unsafe { trajectory(states_a, n_steps) });
    // SAFETY: as above.
    let b = tri!(unsafe { trajectory(states_b, n_steps) });
    // SAFETY: as above.
    let cfg = tri!(unsafe { input_value(config) });
    // SAFETY: as above.
    let ends = tri!(unsafe { output(ends, ends_len) });
    // SAFETY: as above.
    let out_n = tri!(unsafe { Out::new(out_n_segments) });
    // SAFETY: as above (NULL allowed).
    let out_eps = tri!(unsafe { optional_output_exact(out_epsilon, epsilon_len, ATTRIBUTE_COUNT) });
    let work: &mut [u32] = if work.is_null() && work_len == 0 {
        &mut []
    } else {
        // SAFETY: as above.
        tri!(unsafe { output(work, work_len) })
    };
    let cfg = tri!(cfg.to_core());
    let mut seg = Segmentation::<CONSIM_SEGMENT_MAX_SEGMENTS>::empty();
    tri_core!(segment_pair_into(a, b, dt, &cfg, work, &mut seg));
    let Some(dst) = ends.get_mut(..seg.len()) else {
        return CONSIM_STATUS_BUFFER_TOO_SMALL;
    };
    for (d, e) in dst.iter_mut().zip(seg.ends()) {
        *d = *e;
    }
    if let Some(o) = out_eps {
        for (o, e) in o.iter_mut().zip(seg.criterion().epsilon) {
            *o = e.unwrap_or(-1.0);
        }
    }
    out_n.write(seg.len());
    CONSIM_STATUS_OK
}

/// Number of the `n_segments` segments given by `ends` on which the criterion of `*config`
/// (its `epsilon` and `curvature_min_speed`; the other fields are ignored) does **not** hold
/// for the trajectory `states` (`n_steps` states, step `dt` s), written to `*out_count`.
/// 0 means the segmentation is valid on that trajectory; use it to check the thesis' rule.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`; `CONSIM_STATUS_EMPTY`
/// (`n_steps == 0` or `n_segments == 0`); `CONSIM_STATUS_NON_FINITE`;
/// `CONSIM_STATUS_INVALID_ARGUMENT` (`dt ≤ 0`, `curvature_min_speed ≤ 0`, or `ends` not
/// strictly increasing from > 0 to `n_steps`). `*out_count` is written only on success.
///
/// # Safety
/// `states` valid for reading `4·n_steps` floats, `config` for one config, `ends` for
/// `n_segments` words; `out_count` valid for writing.
#[no_mangle]
pub unsafe extern "C" fn consim_segment_count_invalid(
    states: *const f32,
    n_steps: usize,
    dt: f32,
    config: *const consim_segment_config_t,
    ends: *const u32,
    n_segments: usize,
    out_count: *mut usize,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let s = tri!(unsafe { trajectory(states, n_steps) });
    // SAFETY: as above.
    let cfg = tri!(unsafe { input_value(config) });
    // SAFETY: as above.
    let ends = tri!(unsafe { input(ends, n_segments) });
    // SAFETY: as above.
    let out = tri!(unsafe { Out::new(out_count) });
    let cfg = tri!(consim_segment_config_t {
        mode: CONSIM_SEGMENT_MODE_JOINT,
        ..cfg
    }
    .to_core());
    let bad = tri_core!(count_invalid(s, dt, &cfg.criterion, ends));
    out.write(bad);
    CONSIM_STATUS_OK
}

/// Segment features `Φ_k = Σ_{t∈seg k} φ_t` (thesis eq. 5.3 per segment) of one trajectory:
/// `phi` holds the per-step features (`n_steps × n_features` floats, row-major), `ends` the
/// `n_segments` segment ends; `Φ` is written row-major to `out[0 .. n_segments·n_features]`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`; `CONSIM_STATUS_EMPTY`
/// (`n_steps == 0` or `n_segments == 0`); `CONSIM_STATUS_INVALID_ARGUMENT` (`n_features == 0`
/// or a size overflows); `CONSIM_STATUS_DIMENSION_MISMATCH` (`ends` not strictly increasing
/// from > 0 to `n_steps`); `CONSIM_STATUS_BUFFER_TOO_SMALL` (`out_len < n_segments·n_features`);
/// `CONSIM_STATUS_NON_FINITE` (NaN/±inf in `phi`, or a sum overflows). `out` is written only
/// on success.
///
/// # Safety
/// `ends` valid for reading `n_segments` words, `phi` for `n_steps·n_features` floats; `out`
/// valid for writing `out_len` floats and not overlapping the inputs.
#[no_mangle]
pub unsafe extern "C" fn consim_segment_features(
    ends: *const u32,
    n_segments: usize,
    phi: *const f32,
    n_steps: usize,
    n_features: usize,
    out: *mut f32,
    out_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let (ends, phi_len) = tri!(unsafe { feature_args(ends, n_segments, n_steps, n_features) });
    // SAFETY: as above.
    let phi = tri!(unsafe { input(phi, phi_len) });
    // SAFETY: as above.
    let out = tri!(unsafe { output(out, out_len) });
    let dst = tri!(out_prefix(out, n_segments, n_features));
    if n_steps == 0 {
        return CONSIM_STATUS_EMPTY;
    }
    tri_core!(segment_features(ends, phi, n_features, dst));
    CONSIM_STATUS_OK
}

/// Segment query features `ψ_k = Φ_{A,k} − Φ_{B,k}` (thesis eq. 5.7 per segment) of a pair:
/// `phi_a`, `phi_b` per-step features of A and B (`n_steps × n_features` each, row-major);
/// written row-major to `out[0 .. n_segments·n_features]`.
///
/// Errors: as `consim_segment_features`. `out` is written only on success.
///
/// # Safety
/// `ends` valid for reading `n_segments` words, `phi_a` and `phi_b` for
/// `n_steps·n_features` floats each; `out` valid for writing `out_len` floats and not
/// overlapping the inputs.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_segment_psi(
    ends: *const u32,
    n_segments: usize,
    phi_a: *const f32,
    phi_b: *const f32,
    n_steps: usize,
    n_features: usize,
    out: *mut f32,
    out_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let (ends, phi_len) = tri!(unsafe { feature_args(ends, n_segments, n_steps, n_features) });
    // SAFETY: as above.
    let pa = tri!(unsafe { input(phi_a, phi_len) });
    // SAFETY: as above.
    let pb = tri!(unsafe { input(phi_b, phi_len) });
    // SAFETY: as above.
    let out = tri!(unsafe { output(out, out_len) });
    let dst = tri!(out_prefix(out, n_segments, n_features));
    if n_steps == 0 {
        return CONSIM_STATUS_EMPTY;
    }
    tri_core!(consim_core::segment::segment_psi(
        ends, pa, pb, n_features, dst
    ));
    CONSIM_STATUS_OK
}

/// Checks `ends` and the sizes shared by the feature functions; returns `ends` and the length
/// of one `phi` array.
///
/// # Safety
/// `ends` NULL or valid for reading `n_segments` words.
unsafe fn feature_args<'a>(
    ends: *const u32,
    n_segments: usize,
    n_steps: usize,
    n_features: usize,
) -> Result<(&'a [u32], usize), consim_status_t> {
    // SAFETY: forwarded.
    let ends = unsafe { input(ends, n_segments) }?;
    if n_features == 0 {
        return Err(CONSIM_STATUS_INVALID_ARGUMENT);
    }
    let phi_len = n_steps
        .checked_mul(n_features)
        .ok_or(CONSIM_STATUS_INVALID_ARGUMENT)?;
    if n_segments.checked_mul(n_features).is_none() {
        return Err(CONSIM_STATUS_INVALID_ARGUMENT);
    }
    Ok((ends, phi_len))
}

/// The first `n_segments·n_features` floats of `out`, or `CONSIM_STATUS_BUFFER_TOO_SMALL`.
fn out_prefix(
    out: &mut [f32],
    n_segments: usize,
    n_features: usize,
) -> Result<&mut [f32], consim_status_t> {
    let need = n_segments
        .checked_mul(n_features)
        .ok_or(CONSIM_STATUS_INVALID_ARGUMENT)?;
    out.get_mut(..need).ok_or(CONSIM_STATUS_BUFFER_TOO_SMALL)
}
