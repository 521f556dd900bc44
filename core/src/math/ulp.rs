//! Test support: the error of an `f32` kernel in ulps of the exact value, measured against an
//! `f64` reference (std's `f64` functions: errors below one `f64` ulp, i.e. 2⁻²⁹ `f32` ulp,
//! so a result's measured error is its true error to that precision, hard rounding cases
//! included), over sampled inputs or exhaustively over all 2³² bit patterns (every core,
//! std threads).

use std::sync::atomic::{AtomicU64, Ordering};

/// A kernel output's documented error bound.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Bound {
    /// Name of the output (e.g. "sin").
    pub name: &'static str,
    /// Largest allowed error in ulps of the exact value.
    pub max_ulp: f64,
}

/// Error of `got` in ulps of the exact value `want` (the ulp of `want`'s binade, subnormal
/// spacing 2⁻¹⁴⁹ below 2⁻¹²⁶). NaN must give NaN; an infinite result or an exact value that
/// rounds to an infinity must match exactly; otherwise infinity means "wrong".
pub(crate) fn ulp_error(got: f32, want: f64) -> f64 {
    if want.is_nan() || got.is_nan() {
        return if want.is_nan() && got.is_nan() {
            0.0
        } else {
            f64::INFINITY
        };
    }
    let rounded = want as f32;
    if rounded.is_infinite() || got.is_infinite() {
        return if got == rounded { 0.0 } else { f64::INFINITY };
    }
    if want == 0.0 {
        return if got == 0.0 { 0.0 } else { f64::INFINITY };
    }
    let binade = ((want.abs().to_bits() >> 52) as i32 - 1023).max(-126);
    ((got as f64) - want).abs() / 2f64.powi(binade - 23)
}

/// Largest error of each output over `inputs`, with the input where it occurs, and the count
/// of results that are not correctly rounded (error above ½ ulp).
fn scan<const N: usize>(
    inputs: impl Iterator<Item = u32>,
    kernel: &impl Fn(f32) -> [f32; N],
    reference: &impl Fn(f32) -> [f64; N],
) -> [(f64, u32, u64); N] {
    let mut worst = [(0.0f64, 0u32, 0u64); N];
    for bits in inputs {
        let x = f32::from_bits(bits);
        let (got, want) = (kernel(x), reference(x));
        for ((w, &g), &r) in worst.iter_mut().zip(&got).zip(&want) {
            let e = ulp_error(g, r);
            if e > 0.5 {
                w.2 += 1;
            }
            if e > w.0 || e.is_nan() {
                w.0 = e;
                w.1 = bits;
            }
        }
    }
    worst
}

/// Folds the scan result `b` into `acc` (larger error wins, counts add up).
fn merge<const N: usize>(acc: &mut [(f64, u32, u64); N], b: [(f64, u32, u64); N]) {
    for (a, b) in acc.iter_mut().zip(b) {
        if b.0 > a.0 || b.0.is_nan() {
            (a.0, a.1) = (b.0, b.1);
        }
        a.2 += b.2;
    }
}

fn assert_within<const N: usize>(bounds: [Bound; N], worst: [(f64, u32, u64); N], what: &str) {
    for (b, (e, bits, misrounded)) in bounds.iter().zip(worst) {
        println!(
            "{} ({what}): max error {e:.4} ulp at x = {:e} (0x{bits:08x}); {misrounded} results \
             not correctly rounded",
            b.name,
            f32::from_bits(bits)
        );
        assert!(
            e <= b.max_ulp,
            "{}: {e} ulp > {} at x = {:e} (0x{bits:08x})",
            b.name,
            b.max_ulp,
            f32::from_bits(bits)
        );
    }
}

/// The inputs every sampled check covers: 2²¹ bit patterns spread over all exponents and
/// both signs (a multiplicative hash is a bijection of `u32`), every pattern within 2¹⁶ of
/// ±0 (subnormals), of ±1 and of ±2, and the special values.
fn sampled_inputs() -> impl Iterator<Item = u32> {
    let spread = (0..1u32 << 21).map(|i| i.wrapping_mul(0x9e37_79b9));
    let near = [0u32, 0x3f80_0000, 0x4000_0000].into_iter().flat_map(|c| {
        (0..1u32 << 16).flat_map(move |d| {
            [
                c + d,
                c.wrapping_sub(d) & 0x7fff_ffff,
                (c + d) | 0x8000_0000,
            ]
        })
    });
    let special = [
        0x7f80_0000u32,
        0xff80_0000,
        0x7fc0_0000,
        0xffc0_0000,
        0x7f7f_ffff,
        0xff7f_ffff,
    ];
    spread.chain(near).chain(special)
}

/// Checks a one-output kernel on [`sampled_inputs`].
pub(crate) fn check_sampled(bound: Bound, kernel: fn(f32) -> f32, reference: fn(f32) -> f64) {
    check_sampled_n([bound], |x| [kernel(x)], |x| [reference(x)]);
}

/// Checks an `N`-output kernel on [`sampled_inputs`].
pub(crate) fn check_sampled_n<const N: usize>(
    bounds: [Bound; N],
    kernel: impl Fn(f32) -> [f32; N],
    reference: impl Fn(f32) -> [f64; N],
) {
    assert_within(
        bounds,
        scan(sampled_inputs(), &kernel, &reference),
        "sampled",
    );
}

/// Checks a one-output kernel on all 2³² inputs.
pub(crate) fn check_exhaustive(bound: Bound, kernel: fn(f32) -> f32, reference: fn(f32) -> f64) {
    check_exhaustive_n([bound], move |x| [kernel(x)], move |x| [reference(x)]);
}

/// Checks an `N`-output kernel on all 2³² inputs, split into 256 blocks handed to one thread
/// per core.
pub(crate) fn check_exhaustive_n<const N: usize>(
    bounds: [Bound; N],
    kernel: impl Fn(f32) -> [f32; N] + Sync,
    reference: impl Fn(f32) -> [f64; N] + Sync,
) {
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    let next = AtomicU64::new(0);
    let results: Vec<[(f64, u32, u64); N]> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                s.spawn(|| {
                    let mut acc = [(0.0f64, 0u32, 0u64); N];
                    loop {
                        let block = next.fetch_add(1, Ordering::Relaxed);
                        if block >= 256 {
                            break acc;
                        }
                        let lo = (block as u32) << 24;
                        merge(&mut acc, scan(lo..=lo | 0x00ff_ffff, &kernel, &reference));
                    }
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let mut worst = [(0.0f64, 0u32, 0u64); N];
    for r in results {
        merge(&mut worst, r);
    }
    assert_within(bounds, worst, "all 2^32 inputs");
}
