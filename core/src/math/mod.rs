//! Numerics shared by every module: stable scalar functions ([`special`]), deterministic
//! reduction kernels ([`kernel`]) and small dense linear algebra on caller buffers
//! ([`linalg`]).
//!
//! All transcendental functions are `libm`'s, called directly (never through a float trait
//! whose `std` path a dev-dependency could switch on), so that results are bit-identical
//! across targets.

pub mod kernel;
pub mod linalg;
pub mod special;

/// `x` limited to `[lo, hi]` as `x.max(lo).min(hi)`: unlike `f32::clamp` it has no panic
/// path for run-time bounds (the firmware's no-panic proof); NaN gives `lo`.
#[inline]
pub(crate) fn clamp_to(x: f32, lo: f32, hi: f32) -> f32 {
    x.max(lo).min(hi)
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
