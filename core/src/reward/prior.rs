//! The prior over the reward weights `w` (thesis section 5.3): uniform in the unit ball
//! `‖w‖ ≤ 1` (the thesis, Bıyık et al.) or uniform on the unit sphere `‖w‖ = 1` (APReL's
//! `SamplingBasedBelief`, whose proposal renormalises every sample to unit norm).
//!
//! Only the direction of `w` matters for the answers' order, but under the ball the norm
//! also sets how confident an answer is (`σ(β·w·ψ)` with `‖w‖ < 1`); on the sphere every
//! sample has the full rationality `β`. The posterior is the prior times the likelihood
//! (eq. 5.4) in both cases, with the density taken against the volume (ball) or the surface
//! measure (sphere).
//!
//! Metropolis on the sphere ([`Prior::admit`]): the proposal `w' = (w + s·z)/‖w + s·z‖` with
//! `z ~ N(0, I)` has a density on the sphere that depends on `w·w'` only (it is invariant
//! under the rotations fixing `w`), hence is symmetric, `q(w' | w) = q(w | w')`, and the
//! plain likelihood ratio is the correct acceptance. A correlated proposal `w + s·L z` is
//! not symmetric after the projection, so on the sphere the particle rejuvenation uses the
//! isotropic proposal with the step `s·√(tr Σ / d)` of the particle covariance `Σ`
//! ([`Prior::isotropic_step`]).
//!
//! Metrics ([`super::metrics`]) are defined on both: the goodness `m = E[cos(w, w_true)]`
//! (eq. 6.1) and the alignment `cos(E[w], w_true)`. On the sphere `cos(w, w_true) =
//! w·ŵ_true`, so `m = ‖E[w]‖ · alignment` exactly; on the ball `m` weighs every sample's
//! direction equally whatever its norm.

use crate::math::kernel::dot;
use crate::rng::Rng;
use crate::{Error, Result};
use libm::sqrtf;

/// The prior over `w` (see the module documentation). Pointer-sized (`repr(usize)`), so
/// that [`super::PosteriorConfig`] has no padding byte on 32- and 64-bit targets alike.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
#[repr(usize)]
pub enum Prior {
    /// Uniform in the unit ball `‖w‖ ≤ 1` (thesis section 5.3; default).
    #[default]
    UnitBall,
    /// Uniform on the unit sphere `‖w‖ = 1` (APReL).
    UnitSphere,
}

impl Prior {
    /// The C ABI's code: 0 ball, 1 sphere.
    pub const fn code(self) -> u32 {
        match self {
            Prior::UnitBall => 0,
            Prior::UnitSphere => 1,
        }
    }

    /// The prior of a code ([`Prior::code`]); `None` for an unknown one.
    pub const fn from_code(code: u32) -> Option<Prior> {
        match code {
            0 => Some(Prior::UnitBall),
            1 => Some(Prior::UnitSphere),
            _ => None,
        }
    }

    /// One sample of the prior into `out` ([`Rng::unit_ball`] or [`Rng::unit_sphere`]).
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] if `out` is empty (nothing is drawn then).
    pub fn draw(self, rng: &mut Rng, out: &mut [f32]) -> Result<()> {
        match self {
            Prior::UnitBall => rng.unit_ball(out),
            Prior::UnitSphere => rng.unit_sphere(out),
        }
    }

    /// Whether a Metropolis proposal `w'` is in the support, after moving it there: the ball
    /// keeps `w'` and admits it iff `‖w'‖² ≤ 1` (outside, prior 0: rejected); the sphere
    /// divides `w'` by its norm and admits it unless the norm is 0 or not finite. Cost `d`
    /// multiply-adds (and `d` divisions on the sphere).
    pub fn admit(self, w: &mut [f32]) -> bool {
        let n2 = dot(w, w);
        match self {
            Prior::UnitBall => !(n2.is_nan() || n2 > 1.0),
            Prior::UnitSphere => {
                if !(n2 > 1.0e-30 && n2.is_finite()) {
                    return false;
                }
                let inv = 1.0 / sqrtf(n2);
                w.iter_mut().for_each(|v| *v *= inv);
                true
            }
        }
    }

    /// Moves a chain's start into the support: on the ball a point outside is pulled onto
    /// radius `1 − 10⁻⁶`; on the sphere every point is normalised (a zero or non-finite one
    /// becomes the first axis).
    pub fn start(self, w: &mut [f32]) {
        let n = sqrtf(dot(w, w));
        match self {
            Prior::UnitBall => {
                if n > 1.0 {
                    let s = (1.0 - 1.0e-6) / n;
                    w.iter_mut().for_each(|v| *v *= s);
                }
            }
            Prior::UnitSphere => {
                if n > 1.0e-15 && n.is_finite() {
                    w.iter_mut().for_each(|v| *v /= n);
                } else {
                    w.iter_mut().for_each(|v| *v = 0.0);
                    if let Some(v) = w.first_mut() {
                        *v = 1.0;
                    }
                }
            }
        }
    }

    /// The isotropic step `scale·√(tr(L Lᵀ)/d)` that replaces the correlated proposal
    /// `scale·L z` on the sphere (`factor` the row-major `d × d` factor `L`; `tr(L Lᵀ) =
    /// Σ L_ij²`, the particle covariance's trace). `fallback` if it is not positive finite.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] unless `factor.len() == d²` with `d ≥ 1`.
    pub fn isotropic_step(factor: &[f32], dim: usize, scale: f32, fallback: f32) -> Result<f32> {
        if dim == 0 || dim.checked_mul(dim) != Some(factor.len()) {
            return Err(Error::InvalidArgument);
        }
        let s = scale * sqrtf(dot(factor, factor) / dim as f32);
        Ok(if s > 0.0 && s.is_finite() {
            s
        } else {
            fallback
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_and_admission_follow_the_support() {
        let mut r = Rng::from_seed(3);
        let mut w = [0.0f32; 3];
        let mut mean_r3 = 0.0f64;
        for _ in 0..2000 {
            Prior::UnitSphere.draw(&mut r, &mut w).unwrap();
            assert!((dot(&w, &w) - 1.0).abs() < 1e-5);
            Prior::UnitBall.draw(&mut r, &mut w).unwrap();
            mean_r3 += (dot(&w, &w) as f64).powf(1.5) / 2000.0;
        }
        // Uniform in the 3-ball: ‖w‖³ is uniform on [0, 1], mean 1/2.
        assert!((mean_r3 - 0.5).abs() < 0.03, "{mean_r3}");
        let mut p = [3.0f32, 4.0];
        assert!(!Prior::UnitBall.admit(&mut p));
        assert_eq!(p, [3.0, 4.0]);
        assert!(Prior::UnitSphere.admit(&mut p));
        assert!((p[0] - 0.6).abs() < 1e-6 && (p[1] - 0.8).abs() < 1e-6);
        assert!(!Prior::UnitSphere.admit(&mut [0.0, 0.0]));
        assert!(!Prior::UnitSphere.admit(&mut [f32::NAN, 0.0]));
        let mut s = [0.0f32, 0.0];
        Prior::UnitSphere.start(&mut s);
        assert_eq!(s, [1.0, 0.0]);
        for c in 0..3 {
            assert_eq!(Prior::from_code(c).map(Prior::code), (c < 2).then_some(c));
        }
        // tr(L Lᵀ) of L = [[2, 0], [1, 1]] is 4 + 1 + 1 = 6 → step = 0.5·√3.
        let st = Prior::isotropic_step(&[2.0, 0.0, 1.0, 1.0], 2, 0.5, 0.1).unwrap();
        assert!((st - 0.5 * 3f32.sqrt()).abs() < 1e-6);
        assert_eq!(Prior::isotropic_step(&[0.0; 4], 2, 0.5, 0.1), Ok(0.1));
        assert!(Prior::isotropic_step(&[0.0; 3], 2, 0.5, 0.1).is_err());
    }
}
