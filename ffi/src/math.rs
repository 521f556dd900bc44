//! `consim_math_*`: the core's deterministic numerics on caller buffers (the same bits as the
//! core computes internally, on every target).

use crate::check::{input, output, Out};
use crate::status::consim_status_t::{self, *};
use consim_core::error::ensure_finite;
use consim_core::math::{kernel, linalg, special};

/// Largest matrix order accepted by `consim_math_cholesky` (its scratch is on the stack:
/// `CONSIM_MATH_MAX_N²` floats = 1 KiB).
pub const CONSIM_MATH_MAX_N: usize = 16;

/// Dot product `Σ a[i]·b[i]` of two arrays of `len` floats, with the core's fixed summation
/// order (8 lanes), written to `*out`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED` (a pointer not aligned for
/// its type), `CONSIM_STATUS_EMPTY` (`len == 0`), `CONSIM_STATUS_INVALID_ARGUMENT` (`len`
/// overflows a byte size), `CONSIM_STATUS_NON_FINITE` (NaN or ±inf in `a` or `b`, or finite
/// inputs whose products or sum overflow `float`). `*out` is written only on success.
///
/// # Safety
/// `a` and `b` valid for reading `len` floats; `out` valid for writing one float.
#[no_mangle]
pub unsafe extern "C" fn consim_math_dot(
    a: *const f32,
    b: *const f32,
    len: usize,
    out: *mut f32,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract (three checked arguments).
    let a = tri!(unsafe { input(a, len) });
    // SAFETY: as above.
    let b = tri!(unsafe { input(b, len) });
    // SAFETY: as above.
    let out = tri!(unsafe { Out::new(out) });
    if len == 0 {
        return CONSIM_STATUS_EMPTY;
    }
    tri_core!(ensure_finite(a));
    tri_core!(ensure_finite(b));
    let d = kernel::dot(a, b);
    if !d.is_finite() {
        return CONSIM_STATUS_NON_FINITE;
    }
    out.write(d);
    CONSIM_STATUS_OK
}

/// Log-sum-exp `ln Σ exp(x[i])` of `len` floats, shifted by the maximum (never overflows),
/// written to `*out`. Entries may be −inf (they contribute nothing); all −inf gives −inf.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`, `CONSIM_STATUS_EMPTY`
/// (`len == 0`), `CONSIM_STATUS_INVALID_ARGUMENT` (`len` overflows), `CONSIM_STATUS_NON_FINITE`
/// (a NaN or +inf). `*out` is written only on success.
///
/// # Safety
/// `x` valid for reading `len` floats; `out` valid for writing one float.
#[no_mangle]
pub unsafe extern "C" fn consim_math_logsumexp(
    x: *const f32,
    len: usize,
    out: *mut f32,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let x = tri!(unsafe { input(x, len) });
    // SAFETY: as above.
    let out = tri!(unsafe { Out::new(out) });
    if len == 0 {
        return CONSIM_STATUS_EMPTY;
    }
    if x.iter().any(|v| v.is_nan() || *v == f32::INFINITY) {
        return CONSIM_STATUS_NON_FINITE;
    }
    out.write(special::logsumexp(x));
    CONSIM_STATUS_OK
}

/// Cholesky factor `L` (lower triangular, `A = L Lᵀ`) of the symmetric positive-definite
/// row-major `n × n` matrix `a` (only its lower triangle is read), written to `l` (`n²`
/// floats, strict upper triangle zero), and `ln |A|` written to `*out_log_det`
/// (`out_log_det` may be NULL if not wanted).
///
/// Ranges: `1 ≤ n ≤ CONSIM_MATH_MAX_N`; `a_len` and `l_len` are element counts and must be
/// at least `n²` (only the first `n²` are used).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER` (`a` or `l`), `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_ARGUMENT` (`n == 0`), `CONSIM_STATUS_CAPACITY_EXCEEDED`
/// (`n > CONSIM_MATH_MAX_N`), `CONSIM_STATUS_BUFFER_TOO_SMALL` (`a_len` or `l_len < n²`),
/// `CONSIM_STATUS_NON_FINITE` (NaN/inf in `a`, or a factor or log-determinant that
/// overflows), `CONSIM_STATUS_NOT_POSITIVE_DEFINITE`. Outputs are written
/// only on success. `a` and `l` may not overlap.
///
/// # Safety
/// `a` valid for reading `a_len` floats; `l` valid for writing `l_len` floats;
/// `out_log_det` NULL or valid for writing one float.
#[no_mangle]
pub unsafe extern "C" fn consim_math_cholesky(
    a: *const f32,
    a_len: usize,
    n: usize,
    l: *mut f32,
    l_len: usize,
    out_log_det: *mut f32,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let a = tri!(unsafe { input(a, a_len) });
    // SAFETY: as above.
    let l = tri!(unsafe { output(l, l_len) });
    // SAFETY: as above (NULL allowed).
    let log_det_out = tri!(unsafe { Out::optional(out_log_det) });
    if n == 0 {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    }
    if n > CONSIM_MATH_MAX_N {
        return CONSIM_STATUS_CAPACITY_EXCEEDED;
    }
    let nn = n * n;
    if a.len() < nn || l.len() < nn {
        return CONSIM_STATUS_BUFFER_TOO_SMALL;
    }
    let mut scratch = [0.0f32; CONSIM_MATH_MAX_N * CONSIM_MATH_MAX_N];
    let s = &mut scratch[..nn];
    tri_core!(linalg::cholesky(&a[..nn], n, s));
    let log_det = tri_core!(linalg::log_det_cholesky(s, n));
    if !log_det.is_finite() || !s.iter().all(|v| v.is_finite()) {
        return CONSIM_STATUS_NON_FINITE;
    }
    l[..nn].copy_from_slice(s);
    if let Some(o) = log_det_out {
        o.write(log_det);
    }
    CONSIM_STATUS_OK
}
