//! `consim_user_t`: a simulated user with hidden reward weights (thesis section 6.1; B-Pref's
//! scripted teachers): noisy-rational with rationality β, or the deterministic sign; mistake
//! rate; "about equal" threshold; myopic discount over per-step features. The core type is
//! [`consim_core::reward::SimulatedUser`].

use crate::check::{finite_fields, input, input_value, Out};
use crate::handle::{self, assert_layout, Object};
use crate::status::consim_status_t::{self, *};
use consim_core::reward::{SimulatedUser, UserConfig};
use core::ffi::c_void;

/// Bytes of memory a `consim_user_t` needs (equals `consim_user_footprint`, tested).
pub const CONSIM_USER_FOOTPRINT: usize = 128;

/// Opaque handle of a simulated user; points into memory the caller owns.
pub struct consim_user_t {
    _private: [u8; 0],
}

/// Behaviour of a simulated user. Ranges: `0 < beta ≤ 1000`, `deterministic` 0 or 1,
/// `0 ≤ mistake_rate ≤ 1`, `equal_threshold ≥ 0` (0 = never "about equal"),
/// `0 < myopic_gamma ≤ 1` (1 = no discount), `skip` 0 or 1, `skip_threshold` finite. Set
/// every field (a zeroed struct then the fields you need: `skip = 0` is the thesis' user).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct consim_user_config_t {
    /// Rationality β: P(τ_A) = σ(β·w_true·ψ) (ignored if `deterministic`).
    pub beta: f32,
    /// 1: answer the sign of w_true·ψ (w_true·ψ ≥ 0 gives τ_A); 0: sample.
    pub deterministic: u32,
    /// Probability of flipping the answer.
    pub mistake_rate: f32,
    /// "About equal" when |w_true·ψ| is below this (feature·weight units).
    pub equal_threshold: f32,
    /// Discount γ of `consim_user_answer_steps`: u = Σ_t γ^(T−1−t) w_true·(φ_A(t) − φ_B(t)).
    pub myopic_gamma: f32,
    /// 1: B-Pref's skip teacher, `consim_user_respond` says "can't tell" when
    /// `max(w_true·Φ_A, w_true·Φ_B) ≤ skip_threshold`; 0: never skips.
    pub skip: u32,
    /// Threshold of the skip teacher (feature·weight units; read when `skip == 1`).
    pub skip_threshold: f32,
}

impl Object for SimulatedUser {
    const MAGIC: u32 = 0xC515_0005;
    const HEADER_BYTES: usize = CONSIM_USER_FOOTPRINT;
}
const _: () = assert_layout::<SimulatedUser>();

/// Writes `CONSIM_USER_FOOTPRINT` to `*out_bytes`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`.
///
/// # Safety
/// `out_bytes` NULL or valid for writing one `size_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_user_footprint(out_bytes: *mut usize) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let out = tri!(unsafe { Out::new(out_bytes) });
    out.write(CONSIM_USER_FOOTPRINT);
    CONSIM_STATUS_OK
}

/// Creates a simulated user in `mem` with hidden weights `w_true` (`dim` floats, `1 ≤ dim ≤
/// 16`, finite, not all zero) answering from stream 3 (USER) of `seed`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_BUFFER_TOO_SMALL`, `CONSIM_STATUS_INVALID_ARGUMENT` (config range,
/// `deterministic` or `skip` not 0/1, dim, zero `w_true`), `CONSIM_STATUS_NON_FINITE` (NaN/inf
/// in `w_true` or a config field). Nothing is
/// written on error.
///
/// # Safety
/// `mem` valid for writes of `mem_len` bytes and not holding a live object; `config` valid for
/// reading; `w_true` valid for `dim` floats; `out_user` valid for writing one pointer.
#[no_mangle]
pub unsafe extern "C" fn consim_user_init(
    mem: *mut c_void,
    mem_len: usize,
    config: *const consim_user_config_t,
    w_true: *const f32,
    dim: usize,
    seed: u64,
    out_user: *mut *mut consim_user_t,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let c = tri!(unsafe { input_value(config) });
    // SAFETY: as above.
    let w = tri!(unsafe { input(w_true, dim) });
    tri!(finite_fields(&[
        c.beta,
        c.mistake_rate,
        c.equal_threshold,
        c.myopic_gamma,
        c.skip_threshold
    ]));
    if c.deterministic > 1 || c.skip > 1 {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    }
    let cfg = UserConfig {
        beta: c.beta,
        deterministic: c.deterministic == 1,
        mistake_rate: c.mistake_rate,
        equal_threshold: c.equal_threshold,
        myopic_gamma: c.myopic_gamma,
        skip_threshold: if c.skip == 1 {
            c.skip_threshold
        } else {
            f32::NEG_INFINITY
        },
    };
    let user = tri_core!(SimulatedUser::new(w, cfg, seed));
    // SAFETY: forwarded.
    unsafe { handle::init(mem, mem_len, user, out_user) }
}

/// De-initialises `user`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`.
///
/// # Safety
/// `user` NULL or the memory given to `consim_user_init`.
#[no_mangle]
pub unsafe extern "C" fn consim_user_deinit(user: *mut consim_user_t) -> consim_status_t {
    // SAFETY: forwarded.
    unsafe { handle::deinit::<SimulatedUser, _>(user) }
}

/// The user's answer to the query ψ = Φ(τ_A) − Φ(τ_B) (`psi_len == dim`), written to
/// `*out_answer` as `CONSIM_ANSWER_PREFER_A` (+1), `CONSIM_ANSWER_PREFER_B` (−1) or
/// `CONSIM_ANSWER_ABOUT_EQUAL` (0).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_DIMENSION_MISMATCH`,
/// `CONSIM_STATUS_NON_FINITE`, `CONSIM_STATUS_INVALID_ARGUMENT` (norm of ψ above 10^6).
/// Nothing is drawn on error.
///
/// # Safety
/// `user` as for `consim_user_deinit`; `psi` valid for `psi_len` floats; `out_answer` valid
/// for writing one `int32_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_user_answer(
    user: *mut consim_user_t,
    psi: *const f32,
    psi_len: usize,
    out_answer: *mut i32,
) -> consim_status_t {
    // SAFETY: forwarded.
    let psi = tri!(unsafe { input(psi, psi_len) });
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out_answer) });
    // SAFETY: forwarded.
    let u = tri!(unsafe { handle::get::<SimulatedUser, _>(user) });
    let a = tri_core!(u.answer(psi));
    out.write(a.code());
    CONSIM_STATUS_OK
}

/// The user's answer from per-step features of both trajectories (`phi_a`, `phi_b`, each
/// `len = T·dim` floats, T ≥ 1), with the myopic discount of the config.
///
/// Errors: as `consim_user_answer`, plus `CONSIM_STATUS_INVALID_ARGUMENT` for `len == 0`.
///
/// # Safety
/// `user` as for `consim_user_deinit`; `phi_a`, `phi_b` valid for `len` floats each;
/// `out_answer` valid for writing one `int32_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_user_answer_steps(
    user: *mut consim_user_t,
    phi_a: *const f32,
    phi_b: *const f32,
    len: usize,
    out_answer: *mut i32,
) -> consim_status_t {
    // SAFETY: forwarded.
    let a = tri!(unsafe { input(phi_a, len) });
    // SAFETY: forwarded.
    let b = tri!(unsafe { input(phi_b, len) });
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out_answer) });
    // SAFETY: forwarded.
    let u = tri!(unsafe { handle::get::<SimulatedUser, _>(user) });
    let ans = tri_core!(u.answer_steps(a, b));
    out.write(ans.code());
    CONSIM_STATUS_OK
}

/// The whole teacher on a pair with feature totals `phi_a`, `phi_b` (`a_len == b_len ==
/// dim`): `*out_answer` is `CONSIM_ANSWER_CANT_TELL` (2) when the skip teacher skips
/// (`skip == 1` and `max(w_true·Φ_A, w_true·Φ_B) ≤ skip_threshold`; then close a learner's
/// query with `consim_learner_skip`), else the answer to ψ = Φ_A − Φ_B as `consim_user_answer`
/// gives it (+1, −1, 0). The answer's random numbers are drawn whether or not it skips, so a
/// user's stream does not depend on its threshold.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_DIMENSION_MISMATCH`
/// (a length other than dim), `CONSIM_STATUS_NON_FINITE` (NaN/inf in the features or a
/// non-finite return), `CONSIM_STATUS_INVALID_ARGUMENT` (norm of ψ above 10^6). Nothing is
/// drawn on error.
///
/// # Safety
/// `user` as for `consim_user_deinit`; `phi_a` valid for `a_len` floats, `phi_b` for `b_len`;
/// `out_answer` valid for writing one `int32_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_user_respond(
    user: *mut consim_user_t,
    phi_a: *const f32,
    a_len: usize,
    phi_b: *const f32,
    b_len: usize,
    out_answer: *mut i32,
) -> consim_status_t {
    // SAFETY: forwarded.
    let a = tri!(unsafe { input(phi_a, a_len) });
    // SAFETY: forwarded.
    let b = tri!(unsafe { input(phi_b, b_len) });
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out_answer) });
    // SAFETY: forwarded.
    let u = tri!(unsafe { handle::get::<SimulatedUser, _>(user) });
    let code = match tri_core!(u.respond(a, b)) {
        Some(ans) => ans.code(),
        None => crate::posterior::CONSIM_ANSWER_CANT_TELL,
    };
    out.write(code);
    CONSIM_STATUS_OK
}
