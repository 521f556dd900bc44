//! Drives the C entry points `consim_math_*` and `consim_rng_*` with arbitrary lengths, NULL
//! choices, offsets and values. Buffers are real (lengths never lie about memory), so the
//! fuzzer exercises the argument checks rather than faulting on garbage pointers.
#![no_main]

use consim::math::{consim_math_cholesky, consim_math_dot, consim_math_logsumexp};
use consim::rng::{consim_rng_deinit, consim_rng_fill_normal, consim_rng_init, consim_rng_unit_ball};
use consim::status::consim_status_t::*;
use libfuzzer_sys::fuzz_target;

fn floats(data: &[u8]) -> Vec<f32> {
    data.chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

fuzz_target!(|data: &[u8]| {
    if data.len() < 4 {
        return;
    }
    let (head, rest) = data.split_at(4);
    let x = floats(rest);
    let n = (head[0] as usize) % 20;
    let len = (head[1] as usize).min(x.len());
    let null_out = head[2] & 1 == 1;
    let mut out = f32::from_bits(0x7fc0_1234);
    let out_ptr = if null_out { std::ptr::null_mut() } else { &mut out as *mut f32 };

    // SAFETY: every pointer is NULL or points to a live buffer of at least the given length.
    unsafe {
        let s = consim_math_dot(x.as_ptr(), x.as_ptr(), len, out_ptr);
        if s != CONSIM_STATUS_OK {
            assert_eq!(out.to_bits(), 0x7fc0_1234, "output written on error");
        } else {
            assert!(out.is_finite() || x[..len].iter().any(|v| v.abs() > 1e18));
        }
        let _ = consim_math_logsumexp(x.as_ptr(), len, out_ptr);
        let mut l = vec![-1.0f32; n * n];
        let before = l.clone();
        let s = consim_math_cholesky(x.as_ptr(), x.len(), n, l.as_mut_ptr(), l.len(), out_ptr);
        if s != CONSIM_STATUS_OK {
            assert_eq!(l, before, "factor written on error");
        }
        // Random stream: init on aligned memory with an arbitrary stream id, draw, deinit.
        let mut mem = [0u64; 8];
        let mut h = std::ptr::null_mut();
        let s = consim_rng_init(mem.as_mut_ptr().cast(), 64, u64::from(head[3]), u32::from(head[1]) * 3, &mut h);
        if s == CONSIM_STATUS_OK {
            let mut buf = vec![0.0f32; n];
            let _ = consim_rng_fill_normal(h, buf.as_mut_ptr(), n);
            let _ = consim_rng_unit_ball(h, buf.as_mut_ptr(), n);
            assert_eq!(consim_rng_deinit(h), CONSIM_STATUS_OK);
            assert_eq!(consim_rng_deinit(h), CONSIM_STATUS_INVALID_HANDLE);
        }
    }
});
