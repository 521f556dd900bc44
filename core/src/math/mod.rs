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
