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
/// (strict answers, eq. 5.7 with rationality `beta`; K-way choice stages,
/// [`super::choice`]) to `h` (`d²`) and `b` (`d`), in item order (module documentation).
///
/// A choice stage of rows `ψ_j` has `ln P = −ln(1 + Σ_j e^{−β w·ψ_j})`; with
/// `p_j = e^{−β z_j} / (1 + Σ_i e^{−β z_i})` at `w0` and `μ = Σ_j p_j ψ_j`, its gradient is
/// `β μ` and its Hessian `−β² (Σ_j p_j ψ_j ψ_jᵀ − μ μᵀ)`, so it adds
/// `H_s = β² (Σ_j p_j ψ_j ψ_jᵀ − μ μᵀ)` to `H` and `β μ + H_s w0` to `b`. A stage of one row
/// is the pairwise case (computed as such, bit for bit).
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
    let (psis, codes) = (items.psis(), items.codes());
    let mut i = 0usize;
    // Bounded: every pass consumes at least one item.
    while i < codes.len() {
        let end = items.stage_end(i);
        let rows = psis.get(i * d..end * d).unwrap_or(&[]);
        if end == i + 1 {
            let sign = Answer::from_stored(codes.get(i).copied().unwrap_or(1.0)).sign();
            add_pair(rows, sign, w0, beta, h, b);
        } else {
            add_stage(rows, w0, beta, h, b);
        }
        i = end.max(i + 1);
    }
    Ok(())
}

/// The Laplace term of one strict pairwise answer `sign` to `psi` (eq. 5.7).
fn add_pair(psi: &[f32], sign: f32, w0: &[f32], beta: f32, h: &mut [f32], b: &mut [f32]) {
    let d = b.len();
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

/// The Laplace term of one choice stage of `rows` (`r·d` floats, `2 ≤ r < MAX_CHOICE`;
/// [`accumulate_laplace`]).
fn add_stage(rows: &[f32], w0: &[f32], beta: f32, h: &mut [f32], b: &mut [f32]) {
    use crate::math::exp::exp;
    let d = b.len().max(1);
    // u_0 = 0 (the chosen option against itself), u_j = −β w0·ψ_j.
    let mut m = 0.0f32;
    for psi in rows.chunks_exact(d) {
        m = m.max(-beta * dot(w0, psi));
    }
    let mut total = exp(-m);
    for psi in rows.chunks_exact(d) {
        total += exp(-beta * dot(w0, psi) - m);
    }
    let mut mu = [0.0f32; MAX_DIM];
    let mut mu_w = 0.0f32;
    let bb = beta * beta;
    for psi in rows.chunks_exact(d) {
        let z = dot(w0, psi);
        let p = exp(-beta * z - m) / total;
        for (o, &v) in mu.iter_mut().zip(psi) {
            *o += p * v;
        }
        // Σ_j p_j ψ_j ψ_jᵀ, into H and (applied to w0) into b.
        for (bi, &pi) in b.iter_mut().zip(psi) {
            *bi += bb * p * z * pi;
        }
        for (row, &pi) in h.chunks_exact_mut(d).zip(psi) {
            for (x, &pj) in row.iter_mut().zip(psi) {
                *x += bb * p * pi * pj;
            }
        }
    }
    let mu = mu.get(..d).unwrap_or(&[]);
    for (&v, &w) in mu.iter().zip(w0) {
        mu_w += v * w;
    }
    // b += β μ − β² μ (μ·w0); H −= β² μ μᵀ.
    for (bi, &mi) in b.iter_mut().zip(mu) {
        *bi += beta * mi - bb * mi * mu_w;
    }
    for (row, &mi) in h.chunks_exact_mut(d).zip(mu) {
        for (x, &mj) in row.iter_mut().zip(mu) {
            *x -= bb * mi * mj;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `q(w) − q(w0)` against the exact log-likelihood difference of `items` at distances
    /// `eps` and `eps/2` from `w0` along `dir` (third order: the error falls by about 8).
    fn third_order(items: &EvidenceView<'_>, w0: &[f32; 3], beta: f32, dir: [f32; 3]) {
        let (mut h, mut b) = ([0.0f32; 9], [0.0f32; 3]);
        accumulate_laplace(items, w0, beta, &mut h, &mut b).unwrap();
        let q = QuadraticPrior::new(&h, &b).unwrap();
        let exact = |w: &[f32]| items.log_likelihood(w, beta, 0.0) as f64;
        let err = |eps: f32| {
            let w: std::vec::Vec<f32> = (0..3).map(|i| w0[i] + eps * dir[i]).collect();
            ((q.log_value(&w) - q.log_value(w0)) as f64 - (exact(&w) - exact(w0))).abs()
        };
        let (e1, e2) = (err(0.2), err(0.1));
        assert!(e1 < 0.02, "error {e1}");
        assert!(e2 < e1 / 6.0, "errors {e1} {e2}");
    }

    #[test]
    fn a_choice_stage_folds_to_its_second_order_expansion() {
        // Best-of-4 (3 rows), then a ranking stage of 2 rows, then a pairwise answer.
        let f = [
            0.8f32, -0.3, 0.5, 0.1, 0.4, -0.6, -0.5, 0.2, 0.3, 0.7, 0.6, -0.2,
        ];
        let c = crate::reward::Choice::new(&f, 3, &[2, 0]).unwrap();
        let (mut psis, mut codes) = (std::vec![], std::vec![]);
        c.for_each_row(|lead, p| {
            psis.extend_from_slice(p);
            codes.push(if lead {
                1.0
            } else {
                crate::reward::choice::CONTINUES
            });
        });
        assert_eq!(codes.len(), 5);
        psis.extend_from_slice(&[0.3, 0.3, -0.4]);
        codes.push(-1.0);
        let items = EvidenceView::new(3, &psis, &codes).unwrap();
        for dir in [[1.0f32, -1.0, 1.0], [0.3, 0.9, -0.4], [-0.7, 0.1, 0.6]] {
            third_order(&items, &[0.2, 0.1, -0.3], 2.0, dir);
            third_order(&items, &[-0.4, 0.3, 0.2], 0.7, dir);
        }
        // The Hessian of a stage is positive semi-definite (a concave log-likelihood): its
        // quadratic form is non-negative along random directions.
        let (mut h, mut b) = ([0.0f32; 9], [0.0f32; 3]);
        let stage = EvidenceView::new(3, &psis[..9], &codes[..3]).unwrap();
        accumulate_laplace(&stage, &[0.2, 0.1, -0.3], 2.0, &mut h, &mut b).unwrap();
        for v in [[1.0f32, 0.0, 0.0], [0.3, -0.8, 0.5], [0.0, 1.0, 1.0]] {
            let mut x = 0.0f32;
            for i in 0..3 {
                for j in 0..3 {
                    x += v[i] * h[i * 3 + j] * v[j];
                }
            }
            assert!(x >= -1e-6, "{x}");
        }
    }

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
