//! The exponential `e^x` in single-precision arithmetic alone: the kernel behind the logistic
//! likelihood `σ(β w·ψ)` of eq. 5.7 and the information gain of section 5.4.
//!
//! libm's `expf` is f32 too, but its special-case branches keep the information-gain loop
//! over the `M` posterior samples scalar; this kernel is branch-free (special cases are
//! selects), so [`exp_slice`] vectorises on x86-64, and it gives the same bits on every target
//! (no `f64`, no fused multiply-add, one fixed operation order).
//!
//! Method (Cody–Waite reduction, then a polynomial):
//! 1. `q = round(x·log₂e)` by the `1.5·2²³` rounding constant (round to nearest even), so
//!    `x = q·ln 2 + r` with `|r| ≤ ½ ln 2` (plus a rounding sliver);
//! 2. `r = (x − q·ln2_hi) − q·ln2_lo`, where `ln2_hi` has 15 significant bits so `q·ln2_hi`
//!    is exact for `|q| ≤ 150` and the first subtraction is exact (Sterbenz);
//! 3. `e^r ≈ 1 + (r + r²·P(r))` with Cephes' degree-5 `P` (Horner, fixed order);
//! 4. `e^x = e^r · 2^{⌊q/2⌋} · 2^{q − ⌊q/2⌋}`: two exact power-of-two factors, so results
//!    near overflow (`q = 128`) and subnormal results (`q` down to −150) round only once.
//!
//! **Error bound: ≤ 1 ulp** of the exact value for every `f32` input, checked exhaustively
//! against an `f64` reference over all 2³² bit patterns (`exhaustive_exp`, run by
//! `scripts/kernels-exhaustive.sh`; the sampled test `exp_meets_bound_on_sampled_inputs`
//! runs in every `cargo test`).
//!
//! Special cases: `exp(NaN) = NaN`; `exp(+∞) = +∞`, `exp(−∞) = +0`; `x > 88.72284`
//! (`0x42b17217`) overflows to `+∞`; results below `2⁻¹²⁶` are subnormal, correctly scaled,
//! and `x < −103.97208` gives `+0`; `exp(±0) = 1`.

use super::{LN2_HI, LN2_LO, ROUND_TO_INT};
use core::f32::consts::LOG2_E;

/// Reduction bounds: below −104 the result is 0, above 89 it is `+∞`; clamping there keeps
/// `q` in `[−150, 129]` without changing any other result.
const X_MIN: f32 = -104.0;
const X_MAX: f32 = 89.0;
/// Cephes `expf` coefficients of `P` (`e^r ≈ 1 + r + r²·P(r)` on `|r| ≤ ½ ln 2`), highest
/// degree first (Cephes' last one, 0.50000001201, is 0.5 in `f32`).
const P: [f32; 6] = [
    1.987_569_1e-4,
    1.398_199_9e-3,
    8.333_452e-3,
    4.166_579_6e-2,
    1.666_666_5e-1,
    0.5,
];

/// `2^n` as an `f32` for `n` in `[−126, 127]` (exponent bits only).
#[inline(always)]
fn pow2(n: i32) -> f32 {
    f32::from_bits(((n + 127) as u32) << 23)
}

/// `e^x` (≤ 1 ulp; see the module documentation for the method and special cases).
///
/// ```
/// use consim_core::math::exp::exp;
/// assert_eq!(exp(0.0), 1.0);
/// assert!((exp(1.0) - core::f32::consts::E).abs() <= f32::EPSILON * 3.0);
/// assert_eq!(exp(-200.0), 0.0);
/// assert_eq!(exp(100.0), f32::INFINITY);
/// ```
#[inline(always)]
pub fn exp(x: f32) -> f32 {
    // A NaN input is returned as it is (the last select), whatever the lanes compute.
    let xc = x.clamp(X_MIN, X_MAX);
    let t = xc * LOG2_E + ROUND_TO_INT;
    let q = t.to_bits() as i32 - ROUND_TO_INT.to_bits() as i32;
    let qf = t - ROUND_TO_INT;
    let r = (xc - qf * LN2_HI) - qf * LN2_LO;
    let mut p = P[0];
    p = p * r + P[1];
    p = p * r + P[2];
    p = p * r + P[3];
    p = p * r + P[4];
    p = p * r + P[5];
    let er = 1.0 + (r + (r * r) * p);
    let q1 = q >> 1;
    let y = er * pow2(q1) * pow2(q - q1);
    if x.is_nan() {
        x
    } else {
        y
    }
}

/// `v ← e^v` for every element (the same bits as [`exp`] element by element; vectorises on
/// x86-64). Cost: one pass, no branch.
pub fn exp_slice(values: &mut [f32]) {
    for v in values.iter_mut() {
        *v = exp(*v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::ulp::{check_sampled, Bound};

    fn reference(x: f32) -> f64 {
        (x as f64).exp()
    }

    pub(crate) const BOUND: Bound = Bound {
        name: "exp",
        max_ulp: 1.0,
    };

    #[test]
    fn exp_meets_bound_on_sampled_inputs() {
        check_sampled(BOUND, exp, reference);
    }

    #[test]
    fn exp_special_cases_and_thresholds() {
        assert!(exp(f32::NAN).is_nan());
        assert_eq!(exp(f32::INFINITY), f32::INFINITY);
        assert_eq!(exp(f32::NEG_INFINITY).to_bits(), 0);
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(-0.0), 1.0);
        // Largest finite result and first overflow (exact thresholds of f32 exp).
        assert!(exp(f32::from_bits(0x42b1_7217)).is_finite());
        assert_eq!(exp(f32::from_bits(0x42b1_7218)), f32::INFINITY);
        // Smallest subnormal result and the first zero: e^x < 2^-150 rounds to 0.
        assert_eq!(exp(-103.972_08).to_bits(), 1);
        assert_eq!(exp(-103.972_09), 0.0);
        assert_eq!(exp(-1.0e30), 0.0);
        assert_eq!(exp(1.0e30), f32::INFINITY);
        // Subnormal results are scaled once: e^{-100} = 3.7200760e-44 (27 subnormal ulps).
        assert_eq!(
            exp(-100.0).to_bits(),
            (3.720_076e-44f64 / 2f64.powi(-149)).round() as u32
        );
    }

    #[test]
    fn exp_slice_equals_scalar() {
        let mut v: Vec<f32> = (0..1037).map(|i| (i as f32 - 500.0) * 0.2137).collect();
        v.extend([f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -0.0, 1e-40]);
        let want: Vec<u32> = v.iter().map(|&x| exp(x).to_bits()).collect();
        exp_slice(&mut v);
        let got: Vec<u32> = v.iter().map(|x| x.to_bits()).collect();
        assert_eq!(got, want);
    }

    #[test]
    #[ignore = "all 2^32 inputs: run by scripts/kernels-exhaustive.sh (release profile)"]
    fn exhaustive_exp() {
        crate::math::ulp::check_exhaustive(BOUND, exp, reference);
    }
}
