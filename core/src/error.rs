//! The one error type of the core.
//!
//! Every fallible function in `consim-core` returns [`Result<T>`](Result). The error is a small
//! `Copy` enum so that it can cross the C boundary as a status code (see the `consim-abi`
//! crate's `consim_status_t`, which maps each variant to one negative code).

use core::fmt;

/// Why a call failed. A failed call leaves its object exactly as it was.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Error {
    /// An argument is outside its documented range (for example a negative tolerance, a zero
    /// dimension, or an answer other than the allowed values).
    InvalidArgument,
    /// An input contained NaN or an infinity where finite values are required.
    NonFinite,
    /// A fixed-capacity store is full, or a configured size exceeds a compile-time capacity.
    CapacityExceeded,
    /// A caller-provided buffer is shorter than the documented requirement.
    BufferTooSmall,
    /// Two inputs that must have the same shape do not (for example feature vectors of
    /// different dimension).
    DimensionMismatch,
    /// A matrix that must be symmetric positive definite is not (Cholesky failed).
    NotPositiveDefinite,
    /// An iterative method hit its iteration cap without meeting its tolerance.
    NotConverged,
    /// An operation needs data that is not there yet (for example an empty trajectory or an
    /// empty dataset).
    Empty,
}

/// Short alias used throughout the core.
pub type Result<T> = core::result::Result<T, Error>;

impl Error {
    /// A static, human-readable description of the error.
    pub const fn message(self) -> &'static str {
        match self {
            Error::InvalidArgument => "argument out of its documented range",
            Error::NonFinite => "input contains NaN or infinity",
            Error::CapacityExceeded => "fixed capacity exceeded",
            Error::BufferTooSmall => "buffer too small",
            Error::DimensionMismatch => "dimensions do not match",
            Error::NotPositiveDefinite => "matrix is not positive definite",
            Error::NotConverged => "iteration cap reached before convergence",
            Error::Empty => "no data",
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.message())
    }
}

/// Returns [`Error::NonFinite`] unless every value of `xs` is finite.
pub fn ensure_finite(xs: &[f32]) -> Result<()> {
    if xs.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(Error::NonFinite)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_are_distinct() {
        let all = [
            Error::InvalidArgument,
            Error::NonFinite,
            Error::CapacityExceeded,
            Error::BufferTooSmall,
            Error::DimensionMismatch,
            Error::NotPositiveDefinite,
            Error::NotConverged,
            Error::Empty,
        ];
        for (i, a) in all.iter().enumerate() {
            for b in &all[i + 1..] {
                assert_ne!(a.message(), b.message());
            }
        }
    }

    #[test]
    fn ensure_finite_rejects_nan_and_inf() {
        assert_eq!(ensure_finite(&[1.0, 2.0]), Ok(()));
        assert_eq!(ensure_finite(&[]), Ok(()));
        assert_eq!(ensure_finite(&[1.0, f32::NAN]), Err(Error::NonFinite));
        assert_eq!(ensure_finite(&[f32::INFINITY]), Err(Error::NonFinite));
        assert_eq!(ensure_finite(&[f32::NEG_INFINITY]), Err(Error::NonFinite));
    }
}
