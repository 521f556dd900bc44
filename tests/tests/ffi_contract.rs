//! The C ABI contract exercised from Rust (also runs under Miri:
//! `cargo +nightly miri test -p consim-tests --features consim-core/soft-float --test ffi_contract`;
//! the feature swaps libm's inline-assembly sqrt, which Miri cannot run, for the soft one): NULL, misaligned,
//! too-small memory, wrong and de-initialised handles, and that failed calls write nothing.

use consim::math::*;
use consim::rng::*;
use consim::status::consim_status_t::{self, *};
use consim::version::*;
use std::ffi::CStr;
use std::ptr::{null, null_mut};

#[repr(C, align(8))]
struct Mem([u8; 64]);

fn msg(s: consim_status_t) -> String {
    // SAFETY: consim_status_str returns a static NUL-terminated string.
    unsafe { CStr::from_ptr(consim::status::consim_status_str(s as i32)) }
        .to_str()
        .unwrap()
        .to_owned()
}

#[test]
fn status_codes_are_stable_and_described() {
    let codes: Vec<i32> = consim_status_t::ALL.iter().map(|s| *s as i32).collect();
    assert_eq!(codes, (-13..=0).rev().collect::<Vec<_>>());
    assert_eq!(std::mem::size_of::<consim_status_t>(), 4);
    let mut seen = std::collections::HashSet::new();
    for s in consim_status_t::ALL {
        assert!(seen.insert(msg(s)), "duplicate message");
    }
    // SAFETY: static string.
    let unknown = unsafe { CStr::from_ptr(consim::status::consim_status_str(99)) };
    assert_eq!(unknown.to_str().unwrap(), "unknown status");
    // Every core error maps to a distinct negative status.
    use consim_core::Error::*;
    let mapped: std::collections::HashSet<i32> = [
        InvalidArgument,
        NonFinite,
        CapacityExceeded,
        BufferTooSmall,
        DimensionMismatch,
        NotPositiveDefinite,
        NotConverged,
        Empty,
    ]
    .iter()
    .map(|e| consim_status_t::from(*e) as i32)
    .collect();
    assert_eq!(mapped.len(), 8);
    assert!(mapped.iter().all(|c| *c < 0));
}

#[test]
fn version_matches_cargo() {
    // SAFETY: static string.
    let v = unsafe { CStr::from_ptr(consim_version()) }
        .to_str()
        .unwrap();
    assert_eq!(v, env!("CARGO_PKG_VERSION"));
    let want = format!("{CONSIM_VERSION_MAJOR}.{CONSIM_VERSION_MINOR}.{CONSIM_VERSION_PATCH}");
    assert_eq!(v, want);
    assert_eq!(consim_abi_version(), CONSIM_ABI_VERSION);
}

#[test]
fn rng_handle_lifecycle_and_bad_handles() {
    let mut mem = Mem([0; 64]);
    let mut other = Mem([0; 64]);
    let mut h: *mut consim_rng_t = null_mut();
    let mut n = 0usize;
    // SAFETY: all pointers point to live local buffers of the stated sizes, or are NULL.
    unsafe {
        assert_eq!(consim_rng_footprint(&mut n), CONSIM_STATUS_OK);
        assert_eq!(n, CONSIM_RNG_FOOTPRINT);
        // One base pointer for every access, so no reborrow invalidates another (Miri).
        let base = mem.0.as_mut_ptr();
        let p = base.cast();
        assert_eq!(
            consim_rng_init(null_mut(), 64, 1, 0, &mut h),
            CONSIM_STATUS_NULL_POINTER
        );
        assert_eq!(
            consim_rng_init(p, 64, 1, 0, null_mut()),
            CONSIM_STATUS_NULL_POINTER
        );
        assert_eq!(
            consim_rng_init(base.add(4).cast(), 60, 1, 0, &mut h),
            CONSIM_STATUS_MISALIGNED
        );
        assert_eq!(
            consim_rng_init(p, 31, 1, 0, &mut h),
            CONSIM_STATUS_BUFFER_TOO_SMALL
        );
        assert_eq!(
            consim_rng_init(p, 64, 1, 256, &mut h),
            CONSIM_STATUS_INVALID_ARGUMENT
        );
        assert!(h.is_null(), "handle written on error");
        assert_eq!(consim_rng_init(p, 64, 1, 3, &mut h), CONSIM_STATUS_OK);
        assert_eq!(h.cast::<u8>(), base);

        let mut x = 7u32;
        let never: *mut consim_rng_t = other.0.as_mut_ptr().cast();
        assert_eq!(
            consim_rng_next_u32(never, &mut x),
            CONSIM_STATUS_INVALID_HANDLE
        );
        assert_eq!(
            consim_rng_next_u32(null_mut(), &mut x),
            CONSIM_STATUS_NULL_POINTER
        );
        assert_eq!(x, 7);
        // Same stream from the core directly: the C ABI adds and loses nothing.
        let mut core = consim_core::rng::Rng::stream(1, consim_core::rng::StreamId(3));
        let mut buf = [0.0f32; 9];
        assert_eq!(
            consim_rng_fill_normal(h, buf.as_mut_ptr(), 9),
            CONSIM_STATUS_OK
        );
        for v in buf {
            assert_eq!(v.to_bits(), core.normal().to_bits());
        }
        assert_eq!(consim_rng_deinit(h), CONSIM_STATUS_OK);
        assert_eq!(consim_rng_next_u32(h, &mut x), CONSIM_STATUS_INVALID_HANDLE);
        assert_eq!(consim_rng_deinit(h), CONSIM_STATUS_INVALID_HANDLE);
    }
}

#[test]
fn math_writes_nothing_on_error() {
    let a = [4.0f32, 2.0, 2.0, 5.0];
    let bad = [1.0f32, 2.0, 2.0, 1.0];
    let mut l = [-1.0f32; 4];
    let mut ld = -1.0f32;
    // SAFETY: buffers are live and of the stated lengths, or NULL.
    unsafe {
        assert_eq!(
            consim_math_cholesky(bad.as_ptr(), 4, 2, l.as_mut_ptr(), 4, &mut ld),
            CONSIM_STATUS_NOT_POSITIVE_DEFINITE
        );
        assert_eq!(l, [-1.0; 4]);
        assert_eq!(ld, -1.0);
        assert_eq!(
            consim_math_cholesky(a.as_ptr(), 4, 2, l.as_mut_ptr(), 4, &mut ld),
            CONSIM_STATUS_OK
        );
        assert_eq!(l, [2.0, 0.0, 1.0, 2.0]);
        assert!((ld - 16f32.ln()).abs() < 1e-6);
        let mut out = -1.0f32;
        assert_eq!(
            consim_math_dot(null(), a.as_ptr(), 4, &mut out),
            CONSIM_STATUS_NULL_POINTER
        );
        assert_eq!(
            consim_math_dot(a.as_ptr(), a.as_ptr(), usize::MAX / 2, &mut out),
            CONSIM_STATUS_INVALID_ARGUMENT
        );
        let nan = [f32::NAN];
        assert_eq!(
            consim_math_logsumexp(nan.as_ptr(), 1, &mut out),
            CONSIM_STATUS_NON_FINITE
        );
        assert_eq!(out, -1.0);
    }
}
