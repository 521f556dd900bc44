//! Numerically stable scalar functions: logistic sigmoid, log-sigmoid, softplus,
//! log-sum-exp and the binary entropy.
//!
//! These are the building blocks of the noisy-rational answer model of the thesis
//! (eq. 5.5–5.7: `P(I | w) = σ(I·β·w·ψ)`) and of the information gain used to choose queries.
//! Each is written so that it neither overflows nor loses precision for large `|x|`. The
//! exponentials and logarithms are the core's branch-free `f32` kernels ([`super::exp`],
//! [`super::log`]).

use super::exp::exp;
use super::log::{log, log1p};

/// Logistic sigmoid `σ(x) = 1 / (1 + e^{−x})`, the likelihood of eq. 5.7.
///
/// Stable for all `x`: for `x < 0` it evaluates `e^{x} / (1 + e^{x})` so that `e^{−x}` never
/// overflows. `σ(±∞) = 1, 0`; NaN gives NaN.
///
/// ```
/// use consim_core::math::special::sigmoid;
/// assert_eq!(sigmoid(0.0), 0.5);
/// assert!(sigmoid(-200.0) >= 0.0 && sigmoid(200.0) == 1.0);
/// ```
#[inline]
pub fn sigmoid(x: f32) -> f32 {
    if x >= 0.0 {
        1.0 / (1.0 + exp(-x))
    } else {
        let e = exp(x);
        e / (1.0 + e)
    }
}

/// Softplus `ln(1 + e^{x})`, computed as `max(x, 0) + ln(1 + e^{−|x|})`.
///
/// Never overflows; `softplus(x) ≈ x` for large `x` and `≈ e^{x}` for very negative `x`.
#[inline]
pub fn softplus(x: f32) -> f32 {
    if x.is_nan() {
        return x;
    }
    let m = if x > 0.0 { x } else { 0.0 };
    m + log1p(exp(-x.abs()))
}

/// Log-sigmoid `ln σ(x) = −softplus(−x)`: the log-likelihood of one answer (eq. 5.7).
#[inline]
pub fn log_sigmoid(x: f32) -> f32 {
    -softplus(-x)
}

/// Log-sum-exp `ln Σ_i e^{x_i}`, shifted by the maximum so that nothing overflows.
///
/// The sum runs in index order (deterministic). An empty slice gives `−∞` (the logarithm of an
/// empty sum); if the maximum is `+∞` the result is `+∞`; any NaN gives NaN.
pub fn logsumexp(xs: &[f32]) -> f32 {
    let mut m = f32::NEG_INFINITY;
    for &x in xs {
        if x.is_nan() {
            return f32::NAN;
        }
        if x > m {
            m = x;
        }
    }
    if !m.is_finite() {
        return m;
    }
    let mut s = 0.0f32;
    for &x in xs {
        s += exp(x - m);
    }
    m + log(s)
}

/// Binary entropy in nats, `H(p) = −p ln p − (1−p) ln(1−p)`, with `H(0) = H(1) = 0`.
///
/// Values of `p` outside `[0, 1]` are clamped into it; NaN gives NaN.
pub fn binary_entropy(p: f32) -> f32 {
    if p.is_nan() {
        return p;
    }
    let p = p.clamp(0.0, 1.0);
    let term = |q: f32| if q > 0.0 { -q * log(q) } else { 0.0 };
    term(p) + term(1.0 - p)
}

/// Binary entropy of `σ(z)` computed from the logit `z` without forming `σ(z)` first:
/// `H(σ(z)) = softplus(−|z|) + |z|·σ(−|z|)`.
///
/// This keeps full relative precision when `σ(z)` is within rounding of 0 or 1, which the
/// information-gain sums of query selection depend on.
#[inline]
pub fn binary_entropy_logit(z: f32) -> f32 {
    let a = z.abs();
    softplus(-a) + a * sigmoid(-a)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sigmoid64(x: f64) -> f64 {
        1.0 / (1.0 + (-x).exp())
    }

    fn close(a: f32, b: f64, rel: f64) -> bool {
        let b32 = b as f32;
        if a == b32 {
            return true;
        }
        ((a as f64) - b).abs() <= rel * b.abs().max(1e-30)
    }

    #[test]
    fn sigmoid_matches_f64_reference() {
        for i in -400..=400 {
            let x = i as f32 * 0.25;
            assert!(
                close(sigmoid(x), sigmoid64(x as f64), 2e-6),
                "x={x} got {} want {}",
                sigmoid(x),
                sigmoid64(x as f64)
            );
        }
        assert_eq!(sigmoid(f32::INFINITY), 1.0);
        assert_eq!(sigmoid(f32::NEG_INFINITY), 0.0);
        assert!(sigmoid(f32::NAN).is_nan());
    }

    #[test]
    fn sigmoid_symmetry() {
        for i in 0..200 {
            let x = i as f32 * 0.1;
            let s = sigmoid(x) + sigmoid(-x);
            assert!((s - 1.0).abs() <= 2.0 * f32::EPSILON, "x={x} s={s}");
        }
    }

    #[test]
    fn softplus_and_log_sigmoid_match_reference() {
        for i in -300..=300 {
            let x = i as f32 * 0.3;
            let want = (x as f64).max(0.0) + (-(x as f64).abs()).exp().ln_1p();
            assert!(close(softplus(x), want, 3e-6), "x={x}");
            let want_ls = -((-(x as f64)).max(0.0) + (-(x as f64).abs()).exp().ln_1p());
            assert!(close(log_sigmoid(x), want_ls, 3e-6), "x={x}");
        }
        // No overflow far out.
        assert_eq!(softplus(1.0e30), 1.0e30);
        assert_eq!(log_sigmoid(-1.0e30), -1.0e30);
        assert!(softplus(f32::NAN).is_nan());
    }

    #[test]
    fn logsumexp_matches_reference_and_edge_cases() {
        let xs = [1.0f32, -3.0, 0.5, 700.0, 699.0];
        let m = 700.0f64;
        let want = m + xs.iter().map(|&x| (x as f64 - m).exp()).sum::<f64>().ln();
        assert!(close(logsumexp(&xs), want, 1e-6));
        assert_eq!(logsumexp(&[]), f32::NEG_INFINITY);
        assert_eq!(
            logsumexp(&[f32::NEG_INFINITY, f32::NEG_INFINITY]),
            f32::NEG_INFINITY
        );
        assert_eq!(logsumexp(&[1.0, f32::INFINITY]), f32::INFINITY);
        assert!(logsumexp(&[1.0, f32::NAN]).is_nan());
        // ln(2 e^0) = ln 2
        assert!((logsumexp(&[0.0, 0.0]) - core::f32::consts::LN_2).abs() < 1e-7);
    }

    #[test]
    fn binary_entropy_forms_agree() {
        assert_eq!(binary_entropy(0.0), 0.0);
        assert_eq!(binary_entropy(1.0), 0.0);
        assert!((binary_entropy(0.5) - core::f32::consts::LN_2).abs() < 1e-7);
        for i in -200..=200 {
            let z = i as f32 * 0.1;
            let p = sigmoid64(z as f64);
            let want = -p * p.ln() - (1.0 - p) * (1.0 - p).ln();
            assert!(close(binary_entropy_logit(z), want, 1e-5), "z={z}");
            assert!(
                (binary_entropy(sigmoid(z)) - binary_entropy_logit(z)).abs() < 2e-6,
                "z={z}"
            );
        }
        // Far tails: the logit form keeps relative precision.
        let z = 40.0f32;
        let want = (-(z as f64)).exp() * (1.0 + z as f64);
        assert!(close(binary_entropy_logit(z), want, 1e-4));
    }
}
