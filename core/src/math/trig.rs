//! Sine and cosine in single-precision arithmetic alone: the kinematic bicycle model and the
//! heading features of section 3.1 / 6.2 (`ẋ = v cos(θ + β)`, …).
//!
//! libm's `sinf`/`cosf`/`sincosf` evaluate their polynomials in `f64` (`__sindf`,
//! `__cosdf`), which is software arithmetic on a Cortex-M4F's single-precision FPU. This
//! kernel uses no `f64`, no fused multiply-add and one fixed operation order, so it gives the
//! same bits on every target.
//!
//! Method:
//! 1. **Reduction, exact for every input** (Payne–Hanek in integer arithmetic):
//!    `|x| = M·2^E` with a 24-bit integer `M`; the 96 bits of `2/π` that matter at exponent
//!    `E` (those whose product with `M` is not a multiple of 4) are cut from a table of 224
//!    bits, multiplied by `M` (120-bit product), and give the quadrant `n` (nearest multiple
//!    of `π/2`) and the remainder as a 64-bit fraction of a quarter turn; times `π/2`
//!    (64-bit fixed point) it is `r + y` (`r` the rounded remainder, `|r| ≤ π/4`, `y` its
//!    rounding error). The remainder's absolute error is below 2⁻⁶², far below one ulp of the
//!    smallest remainder an `f32` input can have. For `|x| ≤ π/4`, `r = |x|` and `y = 0` (no
//!    reduction is run: a branch, taken by most headings of the simulator); for
//!    `|x| < 2²⁶` the window is one shift of `⌊2/π·2⁹⁶⌋` instead of a table cut, the same
//!    integer (so the same `(n, r, y)` bit for bit; checked on every input of the range).
//! 2. **Kernels** on `|r| ≤ π/4` (fdlibm's single-precision `__kernel_sinf`/`__kernel_cosf`
//!    evaluation order with the tail `y`; Taylor coefficients rounded to `f32`, truncation
//!    below 10⁻¹¹): `sin(r + y) ≈ r − ((r²(½y − r³S) − y) − r³/6)` and
//!    `cos(r + y) ≈ (1 − q) − ((½r² − q) − (r²·C − r·y))`, where the split point `q ∈ {0,
//!    r/4, 0.28125}` (a select) keeps `1 − ½r²` exact.
//! 3. The quadrant `n` swaps and negates the pair; `sin` takes the sign of `x`.
//!
//! **Error bound: ≤ 1 ulp** of the exact value for both outputs on every `f32` input (no
//! range limit: the reduction is exact for all finite inputs), checked exhaustively against
//! an `f64` reference over all 2³² bit patterns (`exhaustive_sincos`, run by
//! `scripts/kernels-exhaustive.sh`; the sampled test runs in every `cargo test`).
//!
//! Special cases: `±∞` and NaN give NaN for both; `sin(±0) = ±0`, `cos(±0) = 1`; subnormal
//! `x` gives `sin x = x`.

/// The first 224 bits of `2/π` after the binary point, behind one zero word (so bit `i`,
/// weight `2⁻ⁱ`, sits at position `i + 31` counted from the most significant bit of word 0).
const TWO_OVER_PI: [u32; 8] = [
    0,
    0xa2f9_836e,
    0x4e44_1529,
    0xfc27_57d1,
    0xf534_ddc0,
    0xdb62_9599,
    0x3c43_9041,
    0xfe51_63ab,
];
/// `π/2·2⁶²` rounded to an integer.
const PIO2_FIXED: i64 = 0x6487_ed51_10b4_611a;
/// `⌊2/π·2⁹⁶⌋`: the table's words 1 to 3 as one integer (the window of every `|x| < 2²⁶`,
/// shifted; [`moderate_window`]).
const TWO_OVER_PI_96: u128 =
    (TWO_OVER_PI[1] as u128) << 64 | (TWO_OVER_PI[2] as u128) << 32 | TWO_OVER_PI[3] as u128;
/// Bit pattern of `2²⁶`: below it [`moderate_window`] replaces [`table_window`].
const MODERATE_BITS: u32 = 0x4c80_0000;
/// `π/4` rounded down to `f32`: inputs up to it need no reduction.
const PIO4: f32 = f32::from_bits(0x3f49_0fda);
/// `sin`: `−1/3!`, `1/5!`, `−1/7!`, `1/9!`, `−1/11!` rounded to `f32`.
const S: [f32; 5] = [
    -1.666_666_7e-1,
    8.333_334e-3,
    -1.984_127e-4,
    2.755_732e-6,
    -2.505_210_8e-8,
];
/// `cos`: `1/4!`, `−1/6!`, `1/8!`, `−1/10!`, `1/12!` rounded to `f32`.
const C: [f32; 5] = [
    4.166_666_8e-2,
    -1.388_888_9e-3,
    2.480_158_8e-5,
    -2.755_732e-7,
    2.087_675_6e-9,
];

/// `(n mod 4, r, y)` with `|x| = n·π/2 + r + y`, `|r| ≤ π/4` (see the module documentation,
/// step 1) for a finite `|x|` above `π/4` given by its bit pattern (others give values the
/// caller selects away). Not inlined: `sincos` is inlined at every call site, and the
/// 128-bit arithmetic here is large on a Cortex-M3 (the M3 firmware's 256 KiB of flash);
/// the call costs a few cycles beside the reduction.
#[inline(never)]
fn reduce(abs_bits: u32) -> (u32, f32, f32) {
    let (m, e) = mantissa_exponent(abs_bits);
    let window = if abs_bits < MODERATE_BITS {
        moderate_window(e)
    } else {
        table_window(e)
    };
    reduce_window(window, m)
}

/// The 96 bits of `2/π` that matter at exponent `e` (`x·2/π = window·m·2⁻⁹⁴` mod 4), cut
/// from the table: bits from index `e − 1` on (lower indices only add multiples of 4).
#[inline(always)]
fn table_window(e: i32) -> u128 {
    let pos = (e - 1 + 31) as u32;
    let word = (pos >> 5) as usize;
    let bits = |i: usize| TWO_OVER_PI[(word + i) & 7] as u128;
    let chunk = (bits(0) << 96) | (bits(1) << 64) | (bits(2) << 32) | bits(3);
    (chunk << (pos & 31)) >> 32
}

/// [`table_window`] for `e ≤ 2` (`|x| < 2²⁶`, [`MODERATE_BITS`]), the same integer with one
/// shift: there the table's window is `⌊2/π·2^{94+e}⌋` (its 96 bits hold the whole integer,
/// nothing is cut above), which is `⌊2/π·2⁹⁶⌋` ([`TWO_OVER_PI_96`]) shifted right by `2 − e`.
/// Checked against [`table_window`] on every `f32` of the range
/// (`exhaustive_moderate_reduction`, run by `scripts/kernels-exhaustive.sh`; sampled in every
/// `cargo test`).
#[inline(always)]
fn moderate_window(e: i32) -> u128 {
    // The shift is 0..=26 for e in [−24, 2]; `min` keeps other exponents defined.
    TWO_OVER_PI_96 >> (2 - e.min(2)) as u32
}

/// `|x| = m·2^e` with the 24-bit integer `m`; `e ≥ −24` for `|x| > π/4` (the clamp keeps
/// other inputs in the table).
#[inline(always)]
fn mantissa_exponent(abs_bits: u32) -> (u32, i32) {
    let m = (abs_bits & 0x007f_ffff) | 0x0080_0000;
    let e = ((abs_bits >> 23) as i32 - 150).max(-24);
    (m, e)
}

/// `(n mod 4, r, y)` from the 96-bit window of `2/π` aligned so that `x·2/π = window·m·2⁻⁹⁴`
/// (mod 4).
#[inline(always)]
fn reduce_window(window: u128, m: u32) -> (u32, f32, f32) {
    // x·2/π = product·2⁻⁹⁴ (mod 4): 2 integer bits, then 94 fraction bits.
    let product = window * m as u128;
    let fraction = (product >> 30) as u64;
    // Round to the nearest quadrant: a fraction ≥ ½ is read as negative (two's complement).
    let n = ((product >> 94) as u32).wrapping_add((fraction >> 63) as u32) & 3;
    let turn = fraction as i64;
    // r + y = turn·2⁻⁶⁴·π/2, formed in units of 2⁻⁶² rad.
    let radians = ((turn as i128 * PIO2_FIXED as i128) >> 64) as i64;
    let r = radians as f32;
    let y = radians.wrapping_sub(r as i64) as f32;
    (
        n,
        r * (1.0 / 4_611_686_018_427_387_904.0),
        y * (1.0 / 4_611_686_018_427_387_904.0),
    )
}

/// `sin(r + y)` for `|r| ≤ π/4`, `|y| ≤ ½ ulp(r)`.
#[inline(always)]
fn kernel_sin(r: f32, y: f32) -> f32 {
    let z = r * r;
    let v = z * r;
    let p = S[1] + z * (S[2] + z * (S[3] + z * S[4]));
    r - ((z * (0.5 * y - v * p) - y) - v * S[0])
}

/// `cos(r + y)` for `|r| ≤ π/4`, `|y| ≤ ½ ulp(r)`.
#[inline(always)]
fn kernel_cos(r: f32, y: f32) -> f32 {
    let z = r * r;
    let p = z * (C[0] + z * (C[1] + z * (C[2] + z * (C[3] + z * C[4]))));
    let a = r.abs();
    let q = if a < 0.3 {
        0.0
    } else if a > 0.781_25 {
        0.281_25
    } else {
        // a/4 (exponent − 2) cut to 12 significant bits, so that 1 − q is exact.
        f32::from_bits((a.to_bits() - 0x0100_0000) & 0xffff_f000)
    };
    let hz = 0.5 * z - q;
    (1.0 - q) - (hz - (z * p - r * y))
}

/// `(sin x, cos x)` (≤ 1 ulp each, every input; see the module documentation).
///
/// ```
/// use consim_core::math::trig::sincos;
/// assert_eq!(sincos(0.0), (0.0, 1.0));
/// let (s, c) = sincos(core::f32::consts::FRAC_PI_6);
/// assert!((s - 0.5).abs() <= f32::EPSILON && (c - 0.75f32.sqrt()).abs() <= f32::EPSILON);
/// assert!(sincos(f32::INFINITY).0.is_nan());
/// ```
#[inline]
pub fn sincos(x: f32) -> (f32, f32) {
    let abs_bits = x.to_bits() & 0x7fff_ffff;
    let a = f32::from_bits(abs_bits);
    // Predictable branches in the simulator's scalar calls: no reduction up to π/4, the
    // window by a shift below 2^26 (the same integer as the table's cut).
    let (n, r, y) = if a <= PIO4 {
        (0, a, 0.0)
    } else {
        reduce(abs_bits)
    };
    let (s, c) = (kernel_sin(r, y), kernel_cos(r, y));
    let (s, c) = if n & 1 == 1 { (c, s) } else { (s, c) };
    let s = if n & 2 == 2 { -s } else { s };
    let c = if (n + 1) & 2 == 2 { -c } else { c };
    let s = f32::from_bits(s.to_bits() ^ (x.to_bits() & 0x8000_0000));
    if x.is_finite() {
        (s, c)
    } else {
        (f32::NAN, f32::NAN)
    }
}

/// `sin x` (the first output of [`sincos`]).
#[inline]
pub fn sin(x: f32) -> f32 {
    sincos(x).0
}

/// `cos x` (the second output of [`sincos`]).
#[inline]
pub fn cos(x: f32) -> f32 {
    sincos(x).1
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::ulp::{check_exhaustive_n, check_sampled_n, Bound};

    const BOUNDS: [Bound; 2] = [
        Bound {
            name: "sin",
            max_ulp: 1.0,
        },
        Bound {
            name: "cos",
            max_ulp: 1.0,
        },
    ];

    fn kernel(x: f32) -> [f32; 2] {
        let (s, c) = sincos(x);
        [s, c]
    }

    fn reference(x: f32) -> [f64; 2] {
        let x = x as f64;
        [x.sin(), x.cos()]
    }

    #[test]
    fn sincos_meets_bound_on_sampled_inputs() {
        check_sampled_n(BOUNDS, kernel, reference);
    }

    #[test]
    fn table_and_constants_are_two_over_pi_and_half_pi() {
        // The table's first 52 bits against f64's 2/π, and π/2 in fixed point against f64.
        let head = ((TWO_OVER_PI[1] as u64) << 32 | TWO_OVER_PI[2] as u64) >> 12;
        let two_over_pi = head as f64 / 2f64.powi(52);
        assert!((two_over_pi - core::f64::consts::FRAC_2_PI).abs() <= 2f64.powi(-52));
        let pio2 = PIO2_FIXED as f64 / 2f64.powi(62);
        assert!((pio2 - core::f64::consts::FRAC_PI_2).abs() <= 2f64.powi(-52));
        assert!((PIO4 as f64) <= core::f64::consts::FRAC_PI_4);
    }

    #[test]
    fn special_cases_and_symmetry() {
        for x in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let (s, c) = sincos(x);
            assert!(s.is_nan() && c.is_nan());
        }
        assert_eq!(sincos(-0.0).0.to_bits(), (-0.0f32).to_bits());
        assert_eq!(sincos(-0.0).1, 1.0);
        assert_eq!(sincos(1.0e-40), (1.0e-40, 1.0));
        for i in 0..10_000 {
            let x = f32::from_bits(0x3000_0000 + i * 0x0000_d2f3);
            let (s, c) = sincos(x);
            let (sn, cn) = sincos(-x);
            assert_eq!((sn.to_bits(), cn.to_bits()), ((-s).to_bits(), c.to_bits()));
            assert_eq!((sin(x), cos(x)), (s, c));
        }
    }

    /// `moderate_window` against the table's `table_window` on the bit patterns `bits` of
    /// `(π/4, 2²⁶)`: the same 96-bit integer (so the same `(n, r, y)`). Returns the number of
    /// inputs checked.
    fn moderate_equals_table(bits: impl Iterator<Item = u32>) -> u64 {
        let mut count = 0u64;
        for b in bits {
            let (_, e) = mantissa_exponent(b);
            assert_eq!(
                moderate_window(e),
                table_window(e),
                "x = {:e}",
                f32::from_bits(b)
            );
            count += 1;
        }
        count
    }

    #[test]
    fn moderate_reduction_equals_table_on_sampled_inputs() {
        // Every 101st pattern of the range, both ends, and the multiples of π/2 nearest to
        // f32 values (the remainders that lose the most bits), also through `sincos`.
        let lo = PIO4.to_bits() + 1;
        let ends = [lo, lo + 1, MODERATE_BITS - 2, MODERATE_BITS - 1];
        let near = (1..20_000u32).flat_map(|k| {
            let b = (k as f32 * core::f32::consts::FRAC_PI_2).to_bits();
            [b - 1, b, b + 1]
        });
        let n = moderate_equals_table((lo..MODERATE_BITS).step_by(101).chain(ends).chain(near));
        assert!(n > 2_100_000, "{n}");
        // The full result against the table's window on the same inputs.
        for b in (lo..MODERATE_BITS).step_by(9973).chain(ends) {
            let (m, e) = mantissa_exponent(b);
            let (n0, r0, y0) = reduce_window(table_window(e), m);
            let (n1, r1, y1) = reduce(b);
            assert_eq!(
                (n1, r1.to_bits(), y1.to_bits()),
                (n0, r0.to_bits(), y0.to_bits())
            );
        }
        // The shortcut is wrong above 2^26 (the table cuts bits off there).
        let (_, e) = mantissa_exponent(MODERATE_BITS + 12_345);
        assert_ne!(moderate_window(e), table_window(e));
    }

    #[test]
    #[ignore = "every f32 of (π/4, 2^26): run by scripts/kernels-exhaustive.sh (release profile)"]
    fn exhaustive_moderate_reduction() {
        let lo = PIO4.to_bits() + 1;
        let n = moderate_equals_table(lo..MODERATE_BITS);
        println!("moderate reduction: all {n} f32 of (pi/4, 2^26) give the table's window");
        assert_eq!(n, u64::from(MODERATE_BITS - lo));
    }

    #[test]
    #[ignore = "all 2^32 inputs: run by scripts/kernels-exhaustive.sh (release profile)"]
    fn exhaustive_sincos() {
        check_exhaustive_n(BOUNDS, kernel, reference);
    }
}
