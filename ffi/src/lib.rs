//! # consim-ffi — the C ABI of libconsim
//!
//! A thin, careful layer over `consim-core` (in the style of `rustls-ffi`):
//! - every function is `consim_<object>_<verb>` and returns a [`consim_status_t`] (0 = OK,
//!   negative = error) unless it cannot fail;
//! - objects live in **memory the caller provides** (`consim_X_footprint`, `consim_X_init`,
//!   `consim_X_deinit`); handles carry a magic tag, so a wrong, uninitialised or
//!   de-initialised handle gives `CONSIM_STATUS_INVALID_HANDLE`;
//! - every pointer is checked for NULL and alignment, every buffer pointer is followed by its
//!   length, enums arrive as `uint32_t` and unknown values are rejected;
//! - outputs are written only on success, and a failed call leaves the object unchanged;
//! - no allocation, and no panic can cross the boundary (`panic = "abort"`; the firmware build
//!   proves at link time that no panic path remains, feature `panic-never`).
//!
//! `unsafe` lives here alone; each block states why it is sound in a `// SAFETY:` line.
#![cfg_attr(target_os = "none", no_std)]
#![allow(non_camel_case_types)]

#[macro_use]
mod check;
pub mod bnn;
pub mod features;
pub mod handle;
pub mod imitation;
pub mod math;
pub mod posterior;
pub mod query;
pub mod rng;
pub mod segment;
pub mod status;
pub mod user;
pub mod version;
pub mod world;

pub use status::consim_status_t;

#[cfg(all(target_os = "none", not(feature = "panic-never")))]
#[panic_handler]
fn panic(_info: &core::panic::PanicInfo<'_>) -> ! {
    loop {
        core::hint::spin_loop();
    }
}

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
