//! Numerics shared by every module: stable scalar functions ([`special`]), deterministic
//! reduction kernels ([`kernel`]), small dense linear algebra on caller buffers ([`linalg`]),
//! and the core's own single-precision transcendental kernels ([`exp`], [`log`], [`trig`]).
//!
//! Transcendental functions are either these kernels (pure `f32` arithmetic, no fused
//! multiply-add, a fixed operation order, error bounds checked over all 2³² inputs) or
//! `libm`'s, called directly (never through a float trait whose `std` path a dev-dependency
//! could switch on), so that results are bit-identical across targets.

pub mod exp;
pub mod kernel;
pub mod linalg;
pub mod log;
pub mod special;
pub mod trig;

use crate::{Error, Result};
#[cfg(test)]
pub(crate) mod ulp;

/// High part of `ln 2` (`0x3f317200`, 15 significant bits): `k·LN2_HI` is exact for
/// `|k| ≤ 512`, which the Cody–Waite reductions of [`exp`] and [`log`] rely on.
pub(crate) const LN2_HI: f32 = 0.693_145_75;
/// `ln 2 − LN2_HI` rounded to `f32` (`0x35bfbe8e`; the remaining error is 5.5·10⁻¹⁴).
pub(crate) const LN2_LO: f32 = 1.428_606_8e-6;
/// `1.5·2²³`: adding it to `|t| < 2²²` rounds `t` to the nearest integer (ties to even),
/// which is then `(t + ROUND_TO_INT) − ROUND_TO_INT` and sits in the low mantissa bits.
pub(crate) const ROUND_TO_INT: f32 = 12_582_912.0;

/// `x` limited to `[lo, hi]` as `x.max(lo).min(hi)`: unlike `f32::clamp` it has no panic
/// path for run-time bounds (the firmware's no-panic proof); NaN gives `lo`.
#[inline]
pub(crate) fn clamp_to(x: f32, lo: f32, hi: f32) -> f32 {
    x.max(lo).min(hi)
}

/// The first `n` floats of `*rest`, which keeps the remainder: one region of an arena carved
/// front to back (the posterior's and the grid posterior's layouts).
///
/// # Errors
/// [`Error::BufferTooSmall`] if fewer than `n` floats remain (`*rest` is then empty).
pub(crate) fn take_front<'b>(rest: &mut &'b mut [f32], n: usize) -> Result<&'b mut [f32]> {
    let r = core::mem::take(rest);
    let (a, b) = r.split_at_mut_checked(n).ok_or(Error::BufferTooSmall)?;
    *rest = b;
    Ok(a)
}

/// Copies `src` into the start of `dst` (the shorter length), element by element: a copy
/// without `copy_from_slice`'s length-mismatch panic path (the firmware build proves that no
/// panic is reachable).
pub(crate) fn copy_prefix<T: Copy>(dst: &mut [T], src: &[T]) {
    for (d, s) in dst.iter_mut().zip(src) {
        *d = *s;
    }
}

/// Moves `xs[from..from + len]` to `xs[to..to + len]` with `to ≤ from` (front to back, so
/// overlapping ranges are fine); elements out of range are skipped. `copy_within` without its
/// panic path.
pub(crate) fn move_left<T: Copy>(xs: &mut [T], from: usize, to: usize, len: usize) {
    for i in 0..len {
        if let Some(&v) = xs.get(from + i) {
            if let Some(d) = xs.get_mut(to + i) {
                *d = v;
            }
        }
    }
}
