//! Library and ABI versions, cross-checked against the header macros by the tests.

use core::ffi::c_char;

/// Major version of libconsim (equals the crate's `CARGO_PKG_VERSION_MAJOR`, tested).
pub const CONSIM_VERSION_MAJOR: u32 = 0;
/// Minor version of libconsim.
pub const CONSIM_VERSION_MINOR: u32 = 1;
/// Patch version of libconsim.
pub const CONSIM_VERSION_PATCH: u32 = 0;
/// ABI version: bumped on every incompatible change of a signature, struct or constant.
/// Compare `consim_abi_version()` with this macro at start-up.
pub const CONSIM_ABI_VERSION: u32 = 4;
/// Alignment in bytes that object memory passed to any `consim_X_init` must have.
pub const CONSIM_ALIGN: usize = 8;

/// The library version as a static NUL-terminated string `"MAJOR.MINOR.PATCH"`.
///
/// Never NULL; static storage; do not free.
#[no_mangle]
pub extern "C" fn consim_version() -> *const c_char {
    concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr().cast()
}

/// The ABI version the library was built with; equal to `CONSIM_ABI_VERSION` of a matching
/// header.
#[no_mangle]
pub extern "C" fn consim_abi_version() -> u32 {
    CONSIM_ABI_VERSION
}
