//! Status codes: one `int32_t` for every fallible function.

use consim_core::Error;
use core::ffi::c_char;

/// Result of every fallible libconsim call: `CONSIM_STATUS_OK` (0) or a negative error.
///
/// The type is `int32_t`-sized on every target (never a C `enum`, whose size differs on
/// Cortex-M), so `sizeof(consim_status_t) == 4`. New codes may be added; treat any negative
/// value you do not know as an error and print it with `consim_status_str`.
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum consim_status_t {
    /// Success.
    CONSIM_STATUS_OK = 0,
    /// A required pointer argument was NULL.
    CONSIM_STATUS_NULL_POINTER = -1,
    /// An argument is outside its documented range.
    CONSIM_STATUS_INVALID_ARGUMENT = -2,
    /// An input contained NaN or an infinity.
    CONSIM_STATUS_NON_FINITE = -3,
    /// A fixed capacity (configured or compile-time) would be exceeded.
    CONSIM_STATUS_CAPACITY_EXCEEDED = -4,
    /// A caller buffer (memory for an object, or an output array) is too small.
    CONSIM_STATUS_BUFFER_TOO_SMALL = -5,
    /// A pointer is not aligned as documented (`CONSIM_ALIGN` for object memory, the
    /// element type's alignment for arrays).
    CONSIM_STATUS_MISALIGNED = -6,
    /// The handle is NULL-free but not a live object of the right type (wrong type,
    /// uninitialised, or already de-initialised).
    CONSIM_STATUS_INVALID_HANDLE = -7,
    /// An enumeration value passed as an integer is not one of the documented values.
    CONSIM_STATUS_UNKNOWN_ENUM = -8,
    /// Two inputs that must have the same shape do not.
    CONSIM_STATUS_DIMENSION_MISMATCH = -9,
    /// A matrix that must be positive definite is not.
    CONSIM_STATUS_NOT_POSITIVE_DEFINITE = -10,
    /// An iterative method reached its cap without meeting its tolerance.
    CONSIM_STATUS_NOT_CONVERGED = -11,
    /// The operation needs data that is not there (empty input, empty store).
    CONSIM_STATUS_EMPTY = -12,
    /// The handle's tag is live but its header fails the consistency check (seal, recorded
    /// size, configuration, counters): the object's memory was changed outside libconsim.
    /// Nothing was read beyond the header or written.
    CONSIM_STATUS_CORRUPT = -13,
}

use consim_status_t::*;

impl From<Error> for consim_status_t {
    fn from(e: Error) -> Self {
        match e {
            Error::InvalidArgument => CONSIM_STATUS_INVALID_ARGUMENT,
            Error::NonFinite => CONSIM_STATUS_NON_FINITE,
            Error::CapacityExceeded => CONSIM_STATUS_CAPACITY_EXCEEDED,
            Error::BufferTooSmall => CONSIM_STATUS_BUFFER_TOO_SMALL,
            Error::DimensionMismatch => CONSIM_STATUS_DIMENSION_MISMATCH,
            Error::NotPositiveDefinite => CONSIM_STATUS_NOT_POSITIVE_DEFINITE,
            Error::NotConverged => CONSIM_STATUS_NOT_CONVERGED,
            Error::Empty => CONSIM_STATUS_EMPTY,
        }
    }
}

impl consim_status_t {
    /// Every status, in code order (0, −1, −2, …).
    pub const ALL: [consim_status_t; 14] = [
        CONSIM_STATUS_OK,
        CONSIM_STATUS_NULL_POINTER,
        CONSIM_STATUS_INVALID_ARGUMENT,
        CONSIM_STATUS_NON_FINITE,
        CONSIM_STATUS_CAPACITY_EXCEEDED,
        CONSIM_STATUS_BUFFER_TOO_SMALL,
        CONSIM_STATUS_MISALIGNED,
        CONSIM_STATUS_INVALID_HANDLE,
        CONSIM_STATUS_UNKNOWN_ENUM,
        CONSIM_STATUS_DIMENSION_MISMATCH,
        CONSIM_STATUS_NOT_POSITIVE_DEFINITE,
        CONSIM_STATUS_NOT_CONVERGED,
        CONSIM_STATUS_EMPTY,
        CONSIM_STATUS_CORRUPT,
    ];

    /// Static NUL-terminated message.
    pub const fn message(self) -> &'static str {
        match self {
            CONSIM_STATUS_OK => "ok\0",
            CONSIM_STATUS_NULL_POINTER => "null pointer argument\0",
            CONSIM_STATUS_INVALID_ARGUMENT => "argument out of its documented range\0",
            CONSIM_STATUS_NON_FINITE => "input contains NaN or infinity\0",
            CONSIM_STATUS_CAPACITY_EXCEEDED => "fixed capacity exceeded\0",
            CONSIM_STATUS_BUFFER_TOO_SMALL => "buffer too small\0",
            CONSIM_STATUS_MISALIGNED => "pointer misaligned\0",
            CONSIM_STATUS_INVALID_HANDLE => "invalid, uninitialised or de-initialised handle\0",
            CONSIM_STATUS_UNKNOWN_ENUM => "unknown enumeration value\0",
            CONSIM_STATUS_DIMENSION_MISMATCH => "dimensions do not match\0",
            CONSIM_STATUS_NOT_POSITIVE_DEFINITE => "matrix is not positive definite\0",
            CONSIM_STATUS_NOT_CONVERGED => "iteration cap reached before convergence\0",
            CONSIM_STATUS_EMPTY => "no data\0",
            CONSIM_STATUS_CORRUPT => "object memory corrupted (header check failed)\0",
        }
    }
}

/// A static, NUL-terminated English description of `status`.
///
/// Accepts any integer: values that are not a known status give `"unknown status"`.
/// The returned pointer is never NULL, points to static storage and must not be freed.
#[no_mangle]
pub extern "C" fn consim_status_str(status: i32) -> *const c_char {
    let msg = consim_status_t::ALL
        .iter()
        .find(|s| **s as i32 == status)
        .map_or("unknown status\0", |s| s.message());
    msg.as_ptr().cast()
}
