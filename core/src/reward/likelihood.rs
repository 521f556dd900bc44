//! The answer model: the noisy-rational likelihood of eq. 5.5–5.7 with rationality `β`, and
//! the optional weak-preference ("about equal") likelihood of Bıyık et al. (2019).
//!
//! With `z = w·ψ` (ψ = Φ(τ_A) − Φ(τ_B), eq. 5.6):
//! - strict model (`δ = 0`, the thesis): `P(I | w) = σ(I·β·z)`, `I = ±1` (eq. 5.7);
//! - weak model (`δ > 0`): `P(A) = σ(β z − δ)`, `P(B) = σ(−β z − δ)` and
//!   `P(=) = (e^{2δ} − 1)·P(A)·P(B) = 1 − P(A) − P(B)`.
//!
//! Everything is computed in log space with the stable [`log_sigmoid`].

use super::answer::Answer;
use crate::math::special::log_sigmoid;
use libm::{expf, expm1f, logf};

/// `ln(e^{2δ} − 1)`, the constant of the "about equal" log-likelihood; `−∞` for `δ = 0`.
#[inline]
pub fn weak_equal_log_constant(delta: f32) -> f32 {
    logf(expm1f(2.0 * delta))
}

/// Log-likelihood `ln P(answer | w)` of one answer given the logit-free score `z = w·ψ`
/// (eq. 5.7 with rationality `beta`; weak model of Bıyık et al. if `delta > 0`).
///
/// The strict form is `log σ(I·(β·z))`; flipping both `ψ` and the answer gives exactly the
/// same bits (negation is exact). "About equal" under the strict model (`delta == 0`) has
/// probability 0 and gives `−∞`.
#[inline]
pub fn log_likelihood(answer: Answer, z: f32, beta: f32, delta: f32) -> f32 {
    let bz = beta * z;
    if delta > 0.0 {
        match answer {
            Answer::PreferA => log_sigmoid(bz - delta),
            Answer::PreferB => log_sigmoid(-bz - delta),
            Answer::AboutEqual => {
                weak_equal_log_constant(delta) + log_sigmoid(bz - delta) + log_sigmoid(-bz - delta)
            }
        }
    } else {
        match answer {
            Answer::AboutEqual => f32::NEG_INFINITY,
            a => log_sigmoid(a.sign() * bz),
        }
    }
}

/// [`log_likelihood`] with a precomputed `ln(e^{2δ} − 1)` (see [`weak_equal_log_constant`]),
/// for inner loops over many samples.
#[inline]
pub fn log_likelihood_with(answer: Answer, z: f32, beta: f32, delta: f32, eq_const: f32) -> f32 {
    let bz = beta * z;
    if delta > 0.0 {
        match answer {
            Answer::PreferA => log_sigmoid(bz - delta),
            Answer::PreferB => log_sigmoid(-bz - delta),
            Answer::AboutEqual => eq_const + log_sigmoid(bz - delta) + log_sigmoid(-bz - delta),
        }
    } else {
        match answer {
            Answer::AboutEqual => f32::NEG_INFINITY,
            a => log_sigmoid(a.sign() * bz),
        }
    }
}

/// Probability `P(answer | w)` given `z = w·ψ` (eq. 5.7; weak model if `delta > 0`).
#[inline]
pub fn probability(answer: Answer, z: f32, beta: f32, delta: f32) -> f32 {
    expf(log_likelihood(answer, z, beta, delta))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sig(x: f64) -> f64 {
        1.0 / (1.0 + (-x).exp())
    }

    #[test]
    fn strict_matches_eq_5_5_softmax_form() {
        // eq. 5.5: exp(R_A)/(exp(R_A)+exp(R_B)) with R = β w·Φ.
        for i in -20..=20 {
            let z = i as f32 * 0.37;
            for beta in [0.5f32, 1.0, 3.0] {
                let ra = beta as f64 * z as f64;
                let want = ra.exp() / (ra.exp() + 1.0);
                let got = probability(Answer::PreferA, z, beta, 0.0) as f64;
                assert!((got - want).abs() < 1e-6, "z={z} β={beta}");
                let pb = probability(Answer::PreferB, z, beta, 0.0) as f64;
                assert!((got + pb - 1.0).abs() < 1e-6);
            }
        }
        assert_eq!(
            log_likelihood(Answer::AboutEqual, 0.3, 1.0, 0.0),
            f32::NEG_INFINITY
        );
    }

    #[test]
    fn weak_model_sums_to_one_and_matches_biyik_formula() {
        for delta in [0.1f32, 1.0, 3.0] {
            for i in -15..=15 {
                let z = i as f32 * 0.41;
                let a = probability(Answer::PreferA, z, 1.3, delta) as f64;
                let b = probability(Answer::PreferB, z, 1.3, delta) as f64;
                let e = probability(Answer::AboutEqual, z, 1.3, delta) as f64;
                assert!((a + b + e - 1.0).abs() < 2e-6, "δ={delta} z={z}");
                // Bıyık et al.: P(=) = (e^{2δ}−1)/(1 + e^{δ+βz} + e^{δ−βz} + e^{2δ}).
                let (d, bz) = (delta as f64, 1.3 * z as f64);
                let want = ((2.0 * d).exp() - 1.0)
                    / (1.0 + (d + bz).exp() + (d - bz).exp() + (2.0 * d).exp());
                assert!((e - want).abs() < 2e-6);
                assert!((a - sig(bz - d)).abs() < 2e-6);
                assert!(
                    (log_likelihood_with(
                        Answer::AboutEqual,
                        z,
                        1.3,
                        delta,
                        weak_equal_log_constant(delta)
                    ) - log_likelihood(Answer::AboutEqual, z, 1.3, delta))
                    .abs()
                        == 0.0
                );
            }
        }
    }

    #[test]
    fn flip_invariance_is_exact() {
        for i in -30..30 {
            let z = i as f32 * 0.173 + 0.01;
            for a in [Answer::PreferA, Answer::PreferB] {
                assert_eq!(
                    log_likelihood(a, z, 1.7, 0.0).to_bits(),
                    log_likelihood(a.flipped(), -z, 1.7, 0.0).to_bits()
                );
            }
        }
    }
}
