//! A user's preference answer (thesis section 5.3, eq. 5.6–5.7): which of the two
//! trajectories (or segments) of a query is preferred, or "about equal".

use crate::{Error, Result};

/// A preference answer (section 5.3: `I = +1` if τ_A ≻ τ_B, `I = −1` if τ_B ≻ τ_A).
///
/// [`Answer::AboutEqual`] is the optional weak answer of Bıyık et al. (2019); it is accepted
/// only by a posterior configured with a weak-preference margin `δ > 0`
/// ([`super::PosteriorConfig::delta`]). The thesis uses strict answers only.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Answer {
    /// τ_A preferred: `I = +1`.
    PreferA,
    /// τ_B preferred: `I = −1`.
    PreferB,
    /// "About equal" (weak preference, needs `δ > 0`).
    AboutEqual,
}

impl Answer {
    /// The integer code of the answer: `+1`, `−1`, or `0` for "about equal" (the C ABI's
    /// encoding).
    pub const fn code(self) -> i32 {
        match self {
            Answer::PreferA => 1,
            Answer::PreferB => -1,
            Answer::AboutEqual => 0,
        }
    }

    /// The answer of an integer code (`+1`, `−1`, `0`).
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for any other value.
    pub const fn from_code(code: i32) -> Result<Answer> {
        match code {
            1 => Ok(Answer::PreferA),
            -1 => Ok(Answer::PreferB),
            0 => Ok(Answer::AboutEqual),
            _ => Err(Error::InvalidArgument),
        }
    }

    /// The sign `I` of eq. 5.7 (`+1`, `−1`; `0` for "about equal").
    pub const fn sign(self) -> f32 {
        match self {
            Answer::PreferA => 1.0,
            Answer::PreferB => -1.0,
            Answer::AboutEqual => 0.0,
        }
    }

    /// The opposite answer (what the user says when τ_A and τ_B are swapped).
    pub const fn flipped(self) -> Answer {
        match self {
            Answer::PreferA => Answer::PreferB,
            Answer::PreferB => Answer::PreferA,
            Answer::AboutEqual => Answer::AboutEqual,
        }
    }

    pub(super) fn from_stored(code: f32) -> Answer {
        if code > 0.5 {
            Answer::PreferA
        } else if code < -0.5 {
            Answer::PreferB
        } else {
            Answer::AboutEqual
        }
    }
}
