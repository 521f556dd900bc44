//! # consim-abi — the C ABI of libconsim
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
//!   proves at link time that no panic path remains, feature `panic-never` of `consim-ffi`).
//!
//! `unsafe` lives here alone; each block states why it is sound in a `// SAFETY:` line.
//!
//! This crate is a `no_std` rlib on every target: the Rust tests, Miri and the fuzz targets
//! link it and call the C functions directly. The C libraries `libconsim.a` and
//! `libconsim.so` are the crate `consim-ffi` (`ffi/libconsim`), which links this one and adds
//! the panic handler; neither carries anything of the Rust standard library.
#![no_std]
#![allow(non_camel_case_types)]

#[macro_use]
mod check;
pub mod bnn;
pub mod choice;
pub mod features;
pub mod handle;
pub mod imitation;
pub mod learner;
pub mod learner_choice;
pub mod math;
pub mod policy;
pub mod posterior;
pub mod query;
pub mod query_choice;
pub mod rng;
pub mod road;
pub mod segment;
pub mod status;
pub mod user;
pub mod version;
pub mod world;

pub use status::consim_status_t;
