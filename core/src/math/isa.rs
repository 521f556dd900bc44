//! Run-time choice of the vector instruction set for the hot matrix kernels (the dense
//! layers of the BNN and the policy, thesis sections 2.5 and 4.4).
//!
//! A default `cargo build --release` for x86-64 may only assume SSE2 (4 lanes). Every
//! x86-64 CPU since 2013 has AVX2 (8 lanes), which the kernels of [`crate::bnn::mlp`] use
//! twice as well. This module checks the CPU once (`cpuid`, and `xgetbv` for the operating
//! system's support of the 256-bit registers) and runs a [`Wide`] computation either in
//! its portable form (the target's compile-time widths) or, if the CPU has AVX2, in its
//! wide form compiled with AVX2 enabled.
//!
//! **Same bits either way.** The two forms are instances of the *same* generic kernels that
//! differ only in their register-block widths; every kernel fixes its summation order
//! independently of the widths (each output summed in index order, or in the 8-lane order
//! of [`crate::math::kernel`]), and Rust never contracts `a·b + c` into a fused
//! multiply-add (AVX2 enables no FMA here), so each result is the same `f32` operation
//! sequence whichever form runs (tests `wide_and_portable_kernels_agree_bitwise` in
//! `bnn::mlp`, and the golden files shared with the Cortex-M firmware).
//!
//! **The only `unsafe` of consim-core** (DESIGN.md section 3, invariant 4, amended): calling
//! a `#[target_feature]` function from code compiled without that feature is `unsafe` in
//! Rust, because running AVX2 instructions on a CPU without them is undefined behaviour.
//! The call below is sound because it is made only after `cpuid` reported AVX2 and OSXSAVE
//! and `xgetbv` reported that the OS saves the SSE and AVX register state; the three blocks
//! of the check itself (`cpuid` twice, `xgetbv` once) state their own conditions.
//! Builds that already assume AVX2 (`-C target-cpu=native`, `x86-64-v3`), other
//! architectures (Cortex-M, AArch64) and Miri compile none of this and run the portable form.
#![allow(unsafe_code)]

/// A computation with a portable and a 256-bit instantiation of the same kernels.
pub(crate) trait Wide {
    /// What the computation returns.
    type Output;
    /// The instantiation with the compile-time target's register-block widths.
    fn portable(self) -> Self::Output;
    /// The instantiation with AVX2's widths; [`run`] calls it with AVX2 enabled when the CPU
    /// has it. Must have the same bits as [`Wide::portable`].
    fn wide(self) -> Self::Output;
}

/// Runs `k` in its wide form with AVX2 if the CPU has it (checked once, then cached), else
/// in its portable form.
#[inline]
pub(crate) fn run<K: Wide>(k: K) -> K::Output {
    #[cfg(all(target_arch = "x86_64", not(target_feature = "avx2"), not(miri)))]
    if avx2::available() {
        // SAFETY: `available` returned true only if cpuid reports AVX2 and OSXSAVE and
        // xgetbv reports that the OS saves the XMM and YMM state, so every AVX2 instruction
        // in `wide_with_avx2` is supported and its registers are preserved.
        return unsafe { avx2::wide_with_avx2(k) };
    }
    k.portable()
}

/// Whether [`run`] takes the wide AVX2 form on this CPU.
pub fn wide_available() -> bool {
    #[cfg(all(target_arch = "x86_64", not(target_feature = "avx2"), not(miri)))]
    return avx2::available();
    #[cfg(not(all(target_arch = "x86_64", not(target_feature = "avx2"), not(miri))))]
    return false;
}

#[cfg(all(target_arch = "x86_64", not(target_feature = "avx2"), not(miri)))]
mod avx2 {
    use super::Wide;
    use core::arch::x86_64::{__cpuid, __cpuid_count, _xgetbv};
    use core::sync::atomic::{AtomicU8, Ordering};

    /// 0 = not checked yet, 1 = no AVX2, 2 = AVX2 usable.
    static STATE: AtomicU8 = AtomicU8::new(0);

    /// Whether the CPU and the OS support AVX2 (cpuid leaf 1 ECX bits 27 OSXSAVE and 28
    /// AVX, leaf 7 EBX bit 5 AVX2, XCR0 bits 1 and 2 = XMM and YMM state saved). The
    /// answer is cached; two threads racing on the first call store the same value.
    #[inline]
    pub(super) fn available() -> bool {
        match STATE.load(Ordering::Relaxed) {
            2 => true,
            1 => false,
            _ => {
                let yes = detect();
                STATE.store(if yes { 2 } else { 1 }, Ordering::Relaxed);
                yes
            }
        }
    }

    #[cold]
    fn detect() -> bool {
        // SAFETY: `cpuid` exists on every x86-64 CPU; leaf 0 gives the highest leaf, so
        // leaves 1 and 7 are only read when they exist. (Safe on newer compilers, hence
        // the `allow`.)
        #[allow(unused_unsafe)]
        let (max_leaf, ecx1) = unsafe { (__cpuid(0).eax, __cpuid(1).ecx) };
        let (osxsave, avx) = (ecx1 & (1 << 27) != 0, ecx1 & (1 << 28) != 0);
        if max_leaf < 7 || !osxsave || !avx {
            return false;
        }
        // SAFETY: leaf 7 exists (checked above).
        #[allow(unused_unsafe)]
        let ebx7 = unsafe { __cpuid_count(7, 0).ebx };
        if ebx7 & (1 << 5) == 0 {
            return false;
        }
        // SAFETY: OSXSAVE is set, so the OS has enabled XGETBV (and XSAVE exists).
        let xcr0 = unsafe { xcr0() };
        xcr0 & 0b110 == 0b110
    }

    #[target_feature(enable = "xsave")]
    unsafe fn xcr0() -> u64 {
        _xgetbv(0)
    }

    /// `k.wide()` compiled with AVX2 (the kernels are `#[inline(always)]`, so they are
    /// generated inside this function with 256-bit vectors).
    ///
    /// # Safety
    /// The CPU must support AVX2 and the OS must save the YMM state ([`available`]).
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn wide_with_avx2<K: Wide>(k: K) -> K::Output {
        k.wide()
    }
}
