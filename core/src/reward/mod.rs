//! Reward inference from preference answers (thesis chapter 5, sections 5.1–5.4 and 5.9–5.10).
//!
//! The reward of a trajectory is linear in its features, `R(τ) = w·Φ(τ)` (eq. 5.3). A query
//! shows two trajectories τ_A, τ_B; their feature difference is `ψ = Φ(τ_A) − Φ(τ_B)`
//! (eq. 5.6) and the answer is `I = +1` (τ_A preferred) or `I = −1` (τ_B preferred). The
//! posterior over `w` starts uniform in the unit ball `‖w‖ ≤ 1` (section 5.3; or on the unit
//! sphere, [`prior`]) and is updated by
//! Bayes' rule (eq. 5.4) with the noisy-rational likelihood `σ(I·β·w·ψ)` (eq. 5.5–5.7), or by a
//! product of `K` such likelihoods for a `K`-segment answer (eq. 5.12). The posterior is kept as
//! `M` weighted samples ([`posterior`]), the evidence in a fixed-capacity store ([`evidence`]).
//!
//! Files: [`evidence`] (the store and the [`Answer`] type), [`likelihood`] (eq. 5.7 and the
//! weak "about equal" likelihood), [`posterior`] (the particle posterior and its A/B baseline),
//! [`mcmc`] (the Metropolis kernel), [`prior`] (unit ball or unit sphere), [`metrics`] (mean, covariance, ESS, goodness eq. 6.1),
//! [`user`] (simulated users), [`misspecified`] (the discount and rationality marginalised on a
//! grid, for a user the summing model misspecifies).

pub mod answer;
pub mod choice;
pub mod evidence;
pub mod fold;
pub mod likelihood;
pub mod mcmc;
pub mod metrics;
pub mod misspecified;
pub mod posterior;
pub mod prior;
pub mod sample_set;
pub mod user;

pub use answer::Answer;
pub use choice::{Choice, MAX_CHOICE};
pub use evidence::EvidenceStore;
pub use posterior::{
    OwnedPosterior, PendingWork, Posterior, PosteriorConfig, PosteriorState, Sampler,
};
pub use prior::Prior;
pub use sample_set::SampleSet;
pub use user::{SimulatedUser, UserConfig};

use crate::{Error, Result};

/// Largest feature dimension `d` (length of `w` and `ψ`; the largest per-step feature row of
/// a [`crate::features::TrajectoryView`]). Bounds the stack scratch of the Metropolis kernel
/// (`3·MAX_DIM` floats).
pub const MAX_DIM: usize = crate::features::MAX_DIM;
/// Largest number of posterior samples `M` (systematic resampling keeps integer counts in
/// `f32`, exact up to 2²⁴).
pub const MAX_SAMPLES: usize = 65_536;
/// Largest evidence capacity (stored answers).
pub const MAX_EVIDENCE: usize = 65_536;
/// Largest accepted Euclidean norm of a feature difference `ψ` (feature units). With
/// `β ≤ MAX_BETA` and `‖w‖ ≤ 1` every logit `β·w·ψ` stays below 10⁹ in magnitude, so every
/// log-likelihood and every sum of them over a full store is finite. Scale features so that
/// differences stay well below this.
pub const MAX_PSI_NORM: f32 = 1.0e6;
/// Largest rationality coefficient `β` (eq. 5.7 with `β`).
pub const MAX_BETA: f32 = 1.0e3;
/// Largest weak-preference margin `δ` (Bıyık et al. 2019); keeps `e^{2δ}` finite in `f32`.
pub const MAX_DELTA: f32 = 20.0;

/// Checks one feature difference `ψ`: length `dim`, finite, norm at most [`MAX_PSI_NORM`], and
/// (unless `allow_zero`) not the zero vector, which carries no information about `w`.
///
/// # Errors
/// [`Error::DimensionMismatch`] (length), [`Error::NonFinite`] (NaN/±∞),
/// [`Error::InvalidArgument`] (zero vector, or norm above [`MAX_PSI_NORM`]).
pub fn check_psi(psi: &[f32], dim: usize, allow_zero: bool) -> Result<()> {
    if psi.len() != dim {
        return Err(Error::DimensionMismatch);
    }
    crate::error::ensure_finite(psi)?;
    let mut n2 = 0.0f32;
    let mut any = false;
    for &v in psi {
        // Scaled to avoid overflow of the square for large finite entries.
        let s = v * (1.0 / MAX_PSI_NORM);
        n2 += s * s;
        any |= v != 0.0;
    }
    if n2.is_nan() || n2 > 1.0 {
        return Err(Error::InvalidArgument);
    }
    if !any && !allow_zero {
        return Err(Error::InvalidArgument);
    }
    Ok(())
}

/// Checks the rationality `β`: finite, `0 < β ≤ MAX_BETA`.
///
/// # Errors
/// [`Error::InvalidArgument`] otherwise (NaN included).
pub fn check_beta(beta: f32) -> Result<()> {
    if beta > 0.0 && beta <= MAX_BETA {
        Ok(())
    } else {
        Err(Error::InvalidArgument)
    }
}

/// Checks a sample set: `dim` in `1..=MAX_DIM`, `samples.len() == M·dim` with
/// `M = weights.len() ≥ 1`, weights finite, non-negative and with positive finite sum.
/// Returns `(M, Σ weights)`.
///
/// # Errors
/// [`Error::InvalidArgument`] (dimension out of range, bad weights, no samples),
/// [`Error::DimensionMismatch`] (lengths), [`Error::NonFinite`] (NaN/±∞ in samples/weights).
pub fn check_samples(samples: &[f32], weights: &[f32], dim: usize) -> Result<(usize, f32)> {
    if dim == 0 || dim > MAX_DIM {
        return Err(Error::InvalidArgument);
    }
    let m = weights.len();
    if m == 0 {
        return Err(Error::InvalidArgument);
    }
    if m.checked_mul(dim) != Some(samples.len()) {
        return Err(Error::DimensionMismatch);
    }
    crate::error::ensure_finite(weights)?;
    crate::error::ensure_finite(samples)?;
    let mut s = 0.0f32;
    for &p in weights {
        if p < 0.0 {
            return Err(Error::InvalidArgument);
        }
        s += p;
    }
    if !(s > 0.0 && s.is_finite()) {
        return Err(Error::InvalidArgument);
    }
    Ok((m, s))
}
