//! Compile-time choice of the register-block widths of the hot matrix kernels (the dense
//! layers of the BNN and the policy, thesis sections 2.5 and 4.4).
//!
//! A [`Wide`] computation has a *portable* instantiation (blocks sized for 128-bit vectors:
//! SSE2, NEON, or scalar on Cortex-M) and a *wide* one (blocks sized for AVX2's 256-bit
//! vectors). [`run`] takes the wide one when the build already assumes AVX2
//! (`RUSTFLAGS="-C target-cpu=native"` on an AVX2 machine, or `-C target-cpu=x86-64-v3`),
//! else the portable one.
//!
//! **Same bits either way.** The two forms are instances of the *same* generic kernels that
//! differ only in their register-block widths; every kernel fixes its summation order
//! independently of the widths (each output summed in index order, or in the 8-lane order
//! of [`crate::math::kernel`]), and Rust never contracts `a·b + c` into a fused
//! multiply-add, so each result is the same `f32` operation sequence whichever form runs
//! (test `wide_and_portable_kernels_agree_bitwise` in `bnn::mlp`, and the golden files
//! shared with the Cortex-M firmware).
//!
//! **Why not a run-time switch.** Running the wide form with AVX2 in a default (SSE2) build
//! would need a call of a `#[target_feature]` function after a `cpuid` check, which is
//! `unsafe` in Rust; `unsafe` lives in the `ffi` crate alone (DESIGN.md section 3,
//! invariant 4), so the choice is the build's.

/// A computation with a portable and a 256-bit instantiation of the same kernels.
pub(crate) trait Wide {
    /// What the computation returns.
    type Output;
    /// The instantiation with 128-bit register-block widths.
    fn portable(self) -> Self::Output;
    /// The instantiation with AVX2's widths. Must have the same bits as [`Wide::portable`].
    fn wide(self) -> Self::Output;
}

/// Runs `k` in its wide form if the build assumes AVX2 ([`WIDE`]), else in its portable form.
#[inline]
pub(crate) fn run<K: Wide>(k: K) -> K::Output {
    if WIDE {
        k.wide()
    } else {
        k.portable()
    }
}

/// Whether [`run`] takes the wide (AVX2-width) form: the build's target assumes AVX2.
pub const WIDE: bool = cfg!(all(target_arch = "x86_64", target_feature = "avx2"));
