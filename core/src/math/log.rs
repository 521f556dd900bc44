//! The natural logarithm `ln x` and `ln(1 + x)` in single-precision arithmetic alone: the
//! entropies of the information gain (section 5.4: `H(σ(z)) = ln(1 + e^{−|z|}) + …`), the
//! log-likelihood of eq. 5.7, and the radius of the polar normal sampler.
//!
//! libm's `log1pf` is f32 but branchy (it keeps the information-gain loop scalar); these
//! kernels are branch-free (special cases are selects), so [`log1p_slice`] vectorises on
//! x86-64, and give the same bits on every target (no `f64`, no fused multiply-add, one fixed
//! operation order).
//!
//! Method (fdlibm's single-precision `logf`/`log1pf`, written without branches):
//! `u = 2^k·m` with `m ∈ [√½, √2)` read off the bit pattern, `f = m − 1` (exact), then
//! `ln(1 + f) = f − ½f² + s·(½f² + R(s²))` with `s = f/(2 + f)` and fdlibm's degree-4 `R`
//! (`2 atanh s` minus its first term), and `ln u = k·ln2_hi + (… + k·ln2_lo)` (Cody–Waite,
//! `k·ln2_hi` exact). For `ln(1 + x)`, `u = 1 + x` is rounded, so its exact rounding error
//! `c = x − (u − 1)` (or `1 − (u − x)` for `x ≥ 1`, Fast2Sum) enters as `c/u`; where
//! `1 + x ∈ [√½, √2)` the formula runs on `f = x` itself and nothing is rounded first.
//!
//! **Error bounds: ≤ 1 ulp** of the exact value for both, every `f32` input, checked
//! exhaustively against an `f64` reference over all 2³² bit patterns (`exhaustive_log`,
//! `exhaustive_log1p`, run by `scripts/kernels-exhaustive.sh`; the sampled tests run in every
//! `cargo test`).
//!
//! Special cases: `ln(NaN) = NaN`, `ln x = NaN` for `x < 0`, `ln(±0) = −∞`, `ln(+∞) = +∞`,
//! subnormal `x` handled exactly (scaled by 2²³ first); `ln(1 + x)`: NaN for NaN and
//! `x < −1`, `−∞` at `x = −1`, `+∞` at `+∞`, and `±0 ↦ ±0`.

use super::{LN2_HI, LN2_LO};

/// fdlibm's `logf` coefficients (`0x3f2aaaaa`, `0x3eccce13`, `0x3e91e9ee`, `0x3e789e26`).
const LG1: f32 = 0.666_666_6;
const LG2: f32 = 0.400_009_72;
const LG3: f32 = 0.284_987_87;
const LG4: f32 = 0.242_790_79;
/// Bit pattern of `√½` rounded to `f32`: mantissas are brought into `[√½, √2)`.
const SQRT_HALF_BITS: u32 = 0x3f35_04f3;

/// `(k, f)` with `u = 2^k·(1 + f)` and `1 + f ∈ [√½, √2)`, for a positive normal `u`
/// (other inputs give values the callers select away).
#[inline(always)]
fn split(u: f32) -> (i32, f32) {
    let ix = u.to_bits().wrapping_add(0x3f80_0000 - SQRT_HALF_BITS);
    let k = (ix >> 23) as i32 - 127;
    let m = f32::from_bits((ix & 0x007f_ffff) + SQRT_HALF_BITS);
    (k, m - 1.0)
}

/// `k·ln 2 + ln(1 + f) + c` for `1 + f ∈ [√½, √2)` and a small correction `c` (the shared
/// core of [`log`] and [`log1p`]; fdlibm's evaluation order).
#[inline(always)]
fn log_core(k: i32, f: f32, c: f32) -> f32 {
    let kf = k as f32;
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * (LG2 + w * LG4);
    let t2 = z * (LG1 + w * LG3);
    let r = t2 + t1;
    let hfsq = 0.5 * f * f;
    kf * LN2_HI - ((hfsq - (s * (hfsq + r) + (kf * LN2_LO + c))) - f)
}

/// The natural logarithm `ln x` (≤ 1 ulp; see the module documentation).
///
/// ```
/// use consim_core::math::log::log;
/// assert_eq!(log(1.0), 0.0);
/// assert!((log(core::f32::consts::E) - 1.0).abs() <= f32::EPSILON);
/// assert_eq!(log(0.0), f32::NEG_INFINITY);
/// assert!(log(-1.0).is_nan());
/// ```
#[inline(always)]
pub fn log(x: f32) -> f32 {
    let subnormal = x < f32::MIN_POSITIVE;
    let xs = if subnormal { x * 8_388_608.0 } else { x };
    let (k, f) = split(xs);
    let y = log_core(if subnormal { k - 23 } else { k }, f, 0.0);
    if x.is_nan() || x < 0.0 {
        f32::NAN
    } else if x == 0.0 {
        f32::NEG_INFINITY
    } else if x == f32::INFINITY {
        x
    } else {
        y
    }
}

/// `ln(1 + x)`, accurate for small `|x|` (≤ 1 ulp; see the module documentation).
///
/// ```
/// use consim_core::math::log::log1p;
/// assert_eq!(log1p(0.0), 0.0);
/// assert_eq!(log1p(1.0e-30), 1.0e-30);
/// assert!((log1p(1.0) - core::f32::consts::LN_2).abs() <= f32::EPSILON);
/// assert_eq!(log1p(-1.0), f32::NEG_INFINITY);
/// ```
#[inline(always)]
pub fn log1p(x: f32) -> f32 {
    let u = 1.0 + x;
    let (k, fu) = split(u);
    let err = if x >= 1.0 {
        1.0 - (u - x)
    } else {
        x - (u - 1.0)
    };
    // Where 1 + x ∈ [√½, √2) (k = 0) the formula runs on x itself: nothing was rounded.
    let direct = k == 0;
    let f = if direct { x } else { fu };
    let c = if direct { 0.0 } else { err / u };
    let y = log_core(k, f, c);
    if x.is_nan() || x < -1.0 {
        f32::NAN
    } else if x == -1.0 {
        f32::NEG_INFINITY
    } else if x == f32::INFINITY || x == 0.0 {
        x
    } else {
        y
    }
}

/// [`log1p`] for `x ∈ [0, 1]` (bit-identical there, tested), without the special cases
/// and the `x ≥ 1` branch of the rounding correction, which cannot occur in that range: the
/// entropy `ln(1 + e^{−|z|}) + …` of the information gain calls it once per particle, where
/// the skipped selects are about 5 % of the work on the Cortex-M4F. Outside `[0, 1]` the
/// result is unspecified (finite for finite `x > −1`).
#[inline(always)]
pub fn log1p_unit(x: f32) -> f32 {
    let u = 1.0 + x;
    let (k, fu) = split(u);
    let direct = k == 0;
    let f = if direct { x } else { fu };
    let c = if direct { 0.0 } else { (x - (u - 1.0)) / u };
    log_core(k, f, c)
}

/// `v ← ln(1 + v)` for every element (the same bits as [`log1p`] element by element;
/// vectorises on x86-64).
pub fn log1p_slice(values: &mut [f32]) {
    for v in values.iter_mut() {
        *v = log1p(*v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::ulp::{check_exhaustive, check_sampled, Bound};

    const LOG: Bound = Bound {
        name: "log",
        max_ulp: 1.0,
    };
    const LOG1P: Bound = Bound {
        name: "log1p",
        max_ulp: 1.0,
    };

    fn log_ref(x: f32) -> f64 {
        (x as f64).ln()
    }

    fn log1p_ref(x: f32) -> f64 {
        (x as f64).ln_1p()
    }

    #[test]
    fn log_meets_bound_on_sampled_inputs() {
        check_sampled(LOG, log, log_ref);
    }

    #[test]
    fn log1p_meets_bound_on_sampled_inputs() {
        check_sampled(LOG1P, log1p, log1p_ref);
    }

    #[test]
    fn special_cases() {
        assert!(log(f32::NAN).is_nan() && log(-1.0e-40).is_nan() && log(-f32::INFINITY).is_nan());
        assert_eq!(log(0.0), f32::NEG_INFINITY);
        assert_eq!(log(-0.0), f32::NEG_INFINITY);
        assert_eq!(log(f32::INFINITY), f32::INFINITY);
        assert_eq!(log(1.0).to_bits(), 0);
        // Smallest subnormal: ln 2^-149 = -103.27893.
        assert_eq!(
            log(f32::from_bits(1)),
            (-149.0 * core::f64::consts::LN_2) as f32
        );
        assert!(log1p(f32::NAN).is_nan() && log1p(-1.5).is_nan());
        assert_eq!(log1p(-1.0), f32::NEG_INFINITY);
        assert_eq!(log1p(f32::INFINITY), f32::INFINITY);
        assert_eq!(log1p(-0.0).to_bits(), (-0.0f32).to_bits());
        assert_eq!(log1p(f32::MAX), (f32::MAX as f64).ln() as f32);
        assert_eq!(log1p(-1.0e-45), -1.0e-45);
    }

    #[test]
    fn unit_form_equals_log1p_on_zero_to_one() {
        // Every 61st bit pattern of [0, 1] (17.5 M values), and both ends.
        let mut n = 0u32;
        for b in (0..=1.0f32.to_bits()).step_by(61).chain([1.0f32.to_bits()]) {
            let x = f32::from_bits(b);
            assert_eq!(log1p_unit(x).to_bits(), log1p(x).to_bits(), "x = {x:e}");
            n += 1;
        }
        assert!(n > 17_000_000);
    }

    #[test]
    fn slice_equals_scalar() {
        let mut v: Vec<f32> = (0..1037).map(|i| (i as f32 - 200.0) * 0.0137).collect();
        v.extend([f32::NAN, f32::INFINITY, -1.0, -0.0, 1e-40, 3.0e38]);
        let want: Vec<u32> = v.iter().map(|&x| log1p(x).to_bits()).collect();
        log1p_slice(&mut v);
        let got: Vec<u32> = v.iter().map(|x| x.to_bits()).collect();
        assert_eq!(got, want);
    }

    #[test]
    #[ignore = "all 2^32 inputs: run by scripts/kernels-exhaustive.sh (release profile)"]
    fn exhaustive_log() {
        check_exhaustive(LOG, log, log_ref);
    }

    #[test]
    #[ignore = "all 2^32 inputs: run by scripts/kernels-exhaustive.sh (release profile)"]
    fn exhaustive_log1p() {
        check_exhaustive(LOG1P, log1p, log1p_ref);
    }
}
