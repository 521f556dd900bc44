//! # libconsim — the C libraries
//!
//! `libconsim.a` and `libconsim.so` are this crate: every `consim_*` function of
//! [`consim_abi`] (the C ABI, `ffi/src`) and nothing of the Rust standard library. The crate is
//! `no_std` on every target and brings the panic handler a `no_std` library needs, so the
//! static library carries no `std` and no `rust_eh_personality` and links beside other Rust
//! static libraries (checked by `scripts/check-packaging.sh`). Builds use `panic = "abort"`;
//! no panic can cross the C boundary, and the firmware build proves at link time that no
//! panic path remains (feature `panic-never`).
//!
//! `build.rs` gives the shared library its SONAME `libconsim.so.<CONSIM_ABI_VERSION>`.
#![no_std]

// Links every `#[no_mangle]` function of the C ABI into the libraries.
extern crate consim_abi;

/// Panic handler of the hosted libraries: ends the process through the C library's `abort()`
/// (C99 7.22.4.1), as `panic = "abort"` does in a `std` build.
#[cfg(not(target_os = "none"))]
#[panic_handler]
fn panic(_info: &core::panic::PanicInfo<'_>) -> ! {
    extern "C" {
        /// The C library's abnormal termination; never returns.
        fn abort() -> !;
    }
    // SAFETY: `abort` takes no arguments, touches no Rust state and never returns; it is the
    // hosted C library's, which every program linking libconsim links (the shared library
    // records the dependency, build.rs).
    unsafe { abort() }
}

/// The unwinding personality routine that the precompiled `core`'s unwind tables name. A
/// release build (LTO, `panic = "abort"`) drops those tables, so its libraries define no such
/// symbol and link beside Rust static libraries (`scripts/check-packaging.sh`); an unoptimised
/// debug build keeps them and would otherwise fail to link the shared library. Never called:
/// with `panic = "abort"` nothing unwinds.
#[cfg(all(debug_assertions, not(target_os = "none")))]
#[no_mangle]
pub extern "C" fn rust_eh_personality() {}

/// Panic handler of the firmware library without the no-panic proof: halts the core.
#[cfg(all(target_os = "none", not(feature = "panic-never")))]
#[panic_handler]
fn panic(_info: &core::panic::PanicInfo<'_>) -> ! {
    loop {
        core::hint::spin_loop();
    }
}

/// Panic handler of the firmware build that proves no panic path remains.
#[cfg(all(target_os = "none", feature = "panic-never"))]
#[panic_handler]
fn panic(_info: &core::panic::PanicInfo<'_>) -> ! {
    extern "C" {
        /// Deliberately undefined: if the linker needs it, a panic path survived.
        fn error_panic_path_reachable_in_libconsim() -> !;
    }
    // SAFETY: never actually called in a successful link; the symbol does not exist, so a
    // build that still references it fails to link (the no-panic proof).
    unsafe { error_panic_path_reachable_in_libconsim() }
}
