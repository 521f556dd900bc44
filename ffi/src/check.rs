//! The one place where C arguments are checked: NULL, alignment and length, before any slice
//! or reference is formed. Every exported function goes through these helpers.

use crate::status::consim_status_t::{self, *};
use core::ptr::NonNull;

/// Unwraps a `Result<T, consim_status_t>` or returns the status from the enclosing function.
macro_rules! tri {
    ($e:expr) => {
        match $e {
            Ok(v) => v,
            Err(s) => return s,
        }
    };
}

/// Unwraps a core result, mapping its error to a status and returning it.
macro_rules! tri_core {
    ($e:expr) => {
        match $e {
            Ok(v) => v,
            Err(e) => return $crate::status::consim_status_t::from(e),
        }
    };
}

fn check_ptr<T>(p: *const T) -> Result<(), consim_status_t> {
    if p.is_null() {
        Err(CONSIM_STATUS_NULL_POINTER)
    } else if (p as usize) % core::mem::align_of::<T>() != 0 {
        Err(CONSIM_STATUS_MISALIGNED)
    } else {
        Ok(())
    }
}

fn check_len<T>(len: usize) -> Result<(), consim_status_t> {
    match len.checked_mul(core::mem::size_of::<T>()) {
        Some(bytes) if bytes <= isize::MAX as usize => Ok(()),
        _ => Err(CONSIM_STATUS_INVALID_ARGUMENT),
    }
}

/// `CONSIM_STATUS_NON_FINITE` if any float field of a configuration struct is NaN or ±inf
/// (the README's rule covers configs too); each config conversion calls it before its range
/// checks.
pub(crate) fn finite_fields(fields: &[f32]) -> Result<(), consim_status_t> {
    if fields.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(CONSIM_STATUS_NON_FINITE)
    }
}

/// A checked input array.
///
/// # Safety
/// If `p` is non-NULL it must point to `len` initialised `T` that stay valid and unmodified
/// for `'a` (the C caller's promise, documented on every function).
pub(crate) unsafe fn input<'a, T>(p: *const T, len: usize) -> Result<&'a [T], consim_status_t> {
    check_ptr(p)?;
    check_len::<T>(len)?;
    // SAFETY: p is non-NULL and aligned (checked), len·size_of::<T>() ≤ isize::MAX (checked),
    // and the caller promises `len` valid elements.
    Ok(unsafe { core::slice::from_raw_parts(p, len) })
}

/// `flat` read as `flat.len()/N` rows of `N` floats (e.g. `[x, y, θ, v]` states).
///
/// # Errors
/// `CONSIM_STATUS_DIMENSION_MISMATCH` unless `N ≥ 1` divides `flat.len()`.
pub(crate) fn rows<const N: usize>(flat: &[f32]) -> Result<&[[f32; N]], consim_status_t> {
    if N == 0 || flat.len() % N != 0 {
        return Err(CONSIM_STATUS_DIMENSION_MISMATCH);
    }
    // SAFETY: `[f32; N]` has the size of `N` floats and the alignment of `f32`, so the
    // `len/N` rows cover exactly the valid, aligned floats of `flat`, with its lifetime.
    Ok(unsafe { core::slice::from_raw_parts(flat.as_ptr().cast::<[f32; N]>(), flat.len() / N) })
}

/// A checked input array of fixed size `want` (a state, an action) given with its length
/// `len`: the pointer checks of [`input`], then `CONSIM_STATUS_DIMENSION_MISMATCH` unless
/// `len == want` (the README's rule: every array takes a length).
///
/// # Safety
/// As [`input`].
pub(crate) unsafe fn input_exact<'a, T>(
    p: *const T,
    len: usize,
    want: usize,
) -> Result<&'a [T], consim_status_t> {
    check_ptr(p)?;
    if len != want {
        return Err(CONSIM_STATUS_DIMENSION_MISMATCH);
    }
    // SAFETY: forwarded from this function's contract.
    unsafe { input(p, len) }
}

/// A checked single input value, copied out.
///
/// # Safety
/// If `p` is non-NULL it must point to one initialised `T`.
pub(crate) unsafe fn input_value<T: Copy>(p: *const T) -> Result<T, consim_status_t> {
    check_ptr(p)?;
    // SAFETY: non-NULL and aligned (checked); the caller promises a valid T.
    Ok(unsafe { p.read() })
}

/// A checked output array, to be written only once the call has succeeded.
///
/// # Safety
/// If `p` is non-NULL it must point to `len` writable `T`, not aliased by any other argument,
/// for `'a`.
pub(crate) unsafe fn output<'a, T>(p: *mut T, len: usize) -> Result<&'a mut [T], consim_status_t> {
    check_ptr(p.cast_const())?;
    check_len::<T>(len)?;
    // SAFETY: non-NULL, aligned, length in range (checked); the caller promises `len`
    // writable, unaliased elements.
    Ok(unsafe { core::slice::from_raw_parts_mut(p, len) })
}

/// A checked output array of fixed size `want` given with its length `len`: the pointer
/// checks of [`output`], then `CONSIM_STATUS_DIMENSION_MISMATCH` unless `len == want`.
///
/// # Safety
/// As [`output`].
pub(crate) unsafe fn output_exact<'a, T>(
    p: *mut T,
    len: usize,
    want: usize,
) -> Result<&'a mut [T], consim_status_t> {
    check_ptr(p.cast_const())?;
    if len != want {
        return Err(CONSIM_STATUS_DIMENSION_MISMATCH);
    }
    // SAFETY: forwarded from this function's contract.
    unsafe { output(p, len) }
}

/// As [`output_exact`] for an output the caller may omit: NULL means "not wanted" (`None`,
/// whatever `len`).
///
/// # Safety
/// As [`output`] when `p` is non-NULL.
pub(crate) unsafe fn optional_output_exact<'a, T>(
    p: *mut T,
    len: usize,
    want: usize,
) -> Result<Option<&'a mut [T]>, consim_status_t> {
    if p.is_null() {
        Ok(None)
    } else {
        // SAFETY: forwarded from this function's contract; non-NULL.
        unsafe { output_exact(p, len, want) }.map(Some)
    }
}

/// A checked output array that the caller may omit: NULL means "not wanted" (`None`).
///
/// # Safety
/// As [`output`] when `p` is non-NULL.
pub(crate) unsafe fn optional_output<'a, T>(
    p: *mut T,
    len: usize,
) -> Result<Option<&'a mut [T]>, consim_status_t> {
    if p.is_null() {
        Ok(None)
    } else {
        // SAFETY: forwarded from this function's contract; non-NULL.
        unsafe { output(p, len) }.map(Some)
    }
}

/// A checked pointer to one output value. Writing goes through [`Out::write`], which callers
/// do last, after every fallible step.
pub(crate) struct Out<T>(NonNull<T>);

impl<T> Out<T> {
    /// Checks `p`.
    ///
    /// # Safety
    /// If `p` is non-NULL it must be valid for writing one `T`.
    pub(crate) unsafe fn new(p: *mut T) -> Result<Out<T>, consim_status_t> {
        check_ptr(p.cast_const())?;
        // Non-NULL was just checked.
        NonNull::new(p).map(Out).ok_or(CONSIM_STATUS_NULL_POINTER)
    }

    /// Checks an output pointer the caller may omit: NULL means "not wanted" (`None`).
    ///
    /// # Safety
    /// As [`Out::new`] when `p` is non-NULL.
    pub(crate) unsafe fn optional(p: *mut T) -> Result<Option<Out<T>>, consim_status_t> {
        if p.is_null() {
            Ok(None)
        } else {
            // SAFETY: forwarded from this function's contract; non-NULL.
            unsafe { Out::new(p) }.map(Some)
        }
    }

    /// Writes the value.
    pub(crate) fn write(self, v: T) {
        // SAFETY: the pointer was checked non-NULL and aligned in `new`, whose caller promised
        // it is valid for writes. `write` does not read or drop the old (maybe uninit) value.
        unsafe { self.0.as_ptr().write(v) }
    }
}
