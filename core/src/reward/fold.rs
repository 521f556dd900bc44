//! Folding old evidence into a quadratic log-prior: how a posterior keeps learning past its
//! evidence capacity (issue 13; an extension of the thesis' section 5.3 posterior).
//!
//! When the store is full, the oldest answers are replaced by the Laplace approximation of
//! their log-likelihood at the posterior mean `w₀`: for a strict answer `I` to `ψ` with
//! `z = I·β·w₀·ψ`, `ln σ(I·β·w·ψ) ≈ const + gᵀw − ½ h (ψ·w)²` with `g = I·β·σ(−z)·ψ +
//! h (ψ·w₀) ψ` and `h = β² σ(z) σ(−z)` (second-order Taylor expansion of eq. 5.7 around `w₀`).
//! Summed over the dropped answers this is `q(w) = bᵀw − ½ wᵀHw` with `H = Σ h ψψᵀ` and
//! `b = Σ g`: `d² + d` floats, however many answers were folded. The posterior's target
//! becomes `1_{‖w‖≤1} exp(q(w)) Π_{stored} P(I_i | w)`; the particles are reweighted to it
//! when folding and the rejuvenation moves use it. Once many answers are stored the posterior
//! is concentrated and the quadratic is accurate where the mass is (measured in
//! docs/learner-capacity.md).

use super::evidence::EvidenceView;
use super::{Answer, MAX_DIM};
use crate::math::kernel::dot;
use crate::math::special::sigmoid;
use crate::{Error, Result};

/// A quadratic log-prior `q(w) = bᵀw − ½ wᵀHw` over caller memory (`H` row-major `d × d`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadraticPrior<'q> {
    h: &'q [f32],
    b: &'q [f32],
}

impl<'q> QuadraticPrior<'q> {
    /// The prior with Hessian `h` (`d²` floats) and linear term `b` (`d` floats).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] unless `h.len() == b.len()²` with `1 ≤ d ≤ MAX_DIM`;
    /// [`Error::NonFinite`] for NaN/±∞.
    pub fn new(h: &'q [f32], b: &'q [f32]) -> Result<Self> {
        let d = b.len();
        if d == 0 || d > MAX_DIM || h.len() != d * d {
            return Err(Error::DimensionMismatch);
        }
        crate::error::ensure_finite(h)?;
        crate::error::ensure_finite(b)?;
        Ok(QuadraticPrior { h, b })
    }

    /// Dimension `d`.
    pub fn dim(&self) -> usize {
        self.b.len()
    }

    /// `q(w) = bᵀw − ½ wᵀHw` (`w` of length `d`; extra entries are ignored).
    pub fn log_value(&self, w: &[f32]) -> f32 {
        let d = self.dim();
        let mut quad = 0.0f32;
        for (row, &wi) in self.h.chunks_exact(d.max(1)).zip(w) {
            quad += wi * dot(row, w.get(..d).unwrap_or(&[]));
        }
        dot(self.b, w.get(..d).unwrap_or(&[])) - 0.5 * quad
    }
}

/// Adds the Laplace approximation at `w0` of the log-likelihood of every item of `items`
/// (strict answers, eq. 5.7 with rationality `beta`) to `h` (`d²`) and `b` (`d`), in item
/// order (module documentation).
///
/// # Errors
/// [`Error::DimensionMismatch`] for lengths that do not match `items.dim()`;
/// [`Error::InvalidArgument`] for an "about equal" item (the weak model is not folded).
/// Nothing is written on error.
pub fn accumulate_laplace(
    items: &EvidenceView<'_>,
    w0: &[f32],
    beta: f32,
    h: &mut [f32],
    b: &mut [f32],
) -> Result<()> {
    let d = items.dim();
    if w0.len() != d || b.len() != d || h.len() != d * d {
        return Err(Error::DimensionMismatch);
    }
    if items.iter().any(|(_, a)| a == Answer::AboutEqual) {
        return Err(Error::InvalidArgument);
    }
    for (psi, a) in items.iter() {
        let sign = a.sign();
        let z = sign * beta * dot(w0, psi);
        let (sp, sn) = (sigmoid(z), sigmoid(-z));
        let hh = beta * beta * sp * sn;
        let pw = dot(psi, w0);
        for (bi, &pi) in b.iter_mut().zip(psi) {
            *bi += sign * beta * sn * pi + hh * pw * pi;
        }
        for (row, &pi) in h.chunks_exact_mut(d.max(1)).zip(psi) {
            for (x, &pj) in row.iter_mut().zip(psi) {
                *x += hh * pi * pj;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quadratic_matches_the_log_likelihood_to_second_order() {
        // One item: q(w) − q(w0) vs ln σ(β w·ψ) − ln σ(β w0·ψ) near w0: the error is third
        // order in the distance (finite differences of the exact function).
        let psi = [0.8f32, -0.3, 0.5];
        let codes = [1.0f32];
        let items = EvidenceView::new(3, &psi, &codes).unwrap();
        let w0 = [0.2f32, 0.1, -0.3];
        let (mut h, mut b) = ([0.0f32; 9], [0.0f32; 3]);
        accumulate_laplace(&items, &w0, 2.0, &mut h, &mut b).unwrap();
        let q = QuadraticPrior::new(&h, &b).unwrap();
        let exact = |w: &[f32]| -> f64 {
            let z: f64 = 2.0
                * w.iter()
                    .zip(&psi)
                    .map(|(a, b)| (*a * *b) as f64)
                    .sum::<f64>();
            -(1.0 + (-z).exp()).ln()
        };
        let err = |eps: f32| {
            let w = [w0[0] + eps, w0[1] - eps, w0[2] + eps];
            ((q.log_value(&w) - q.log_value(&w0)) as f64 - (exact(&w) - exact(&w0))).abs()
        };
        // Third order: halving the distance divides the error by about 8 (first- or
        // second-order mistakes would give 2 or 4).
        let (e1, e2) = (err(0.2), err(0.1));
        assert!(e1 < 0.01, "error {e1}");
        assert!(e2 < e1 / 6.0, "errors {e1} {e2}");
        let mut b2 = b;
        let eq = [0.0f32];
        let weak = EvidenceView::new(3, &psi, &eq).unwrap();
        assert_eq!(
            accumulate_laplace(&weak, &w0, 2.0, &mut h, &mut b2),
            Err(Error::InvalidArgument)
        );
        assert_eq!(b2, b);
    }
}
