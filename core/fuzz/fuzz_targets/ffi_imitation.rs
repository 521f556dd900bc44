//! Drives `consim_expert_stats_compute` and `consim_imitation_kl` with arbitrary sizes,
//! lengths, NULL choices and values. Buffers are real (lengths never lie about memory);
//! outputs must stay untouched on every error and be finite on success.
#![no_main]

use consim::imitation::{consim_expert_stats_compute, consim_imitation_kl};
use consim::status::consim_status_t::*;
use libfuzzer_sys::fuzz_target;

fn floats(data: &[u8]) -> Vec<f32> {
    data.chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

const MARK: u32 = 0x7fc0_4321;

fuzz_target!(|data: &[u8]| {
    if data.len() < 6 {
        return;
    }
    let (head, rest) = data.split_at(6);
    let x = floats(rest);
    let (n, steps, dim) = (u32::from(head[0] % 6), u32::from(head[1] % 5), u32::from(head[2] % 10));
    let floor = f32::from(head[3]) * 1e-3 - 0.05;
    let slen = (head[4] as usize).min(x.len());
    let mlen = (head[5] as usize) % 64;
    let mut means = vec![f32::from_bits(MARK); mlen];
    let mut covs = vec![f32::from_bits(MARK); mlen * 4];
    let null_states = head[5] & 0x80 != 0;
    let sp = if null_states { std::ptr::null() } else { x.as_ptr() };
    // SAFETY: every pointer is NULL or points to a live buffer of at least the given length.
    unsafe {
        let s = consim_expert_stats_compute(
            sp,
            slen,
            n,
            steps,
            dim,
            floor,
            means.as_mut_ptr(),
            means.len(),
            covs.as_mut_ptr(),
            covs.len(),
        );
        if s == CONSIM_STATUS_OK {
            assert!(means.iter().chain(&covs).all(|v| v.is_finite()), "non-finite output");
        } else {
            assert!(means.iter().chain(&covs).all(|v| v.to_bits() == MARK), "written on error");
        }
        // The KL: inputs carved from the same floats (dim ≤ 9, beyond the cap on purpose).
        let d = dim as usize;
        if x.len() >= 2 * (d + d * d) {
            let (mu0, r) = x.split_at(d);
            let (c0, r) = r.split_at(d * d);
            let (mu1, r) = r.split_at(d);
            let c1 = &r[..d * d];
            let mut kl = f32::from_bits(MARK);
            let mut gm = vec![f32::from_bits(MARK); d];
            let mut gs = vec![f32::from_bits(MARK); d * d];
            let s = consim_imitation_kl(
                mu0.as_ptr(),
                c0.as_ptr(),
                mu1.as_ptr(),
                c1.as_ptr(),
                dim,
                &mut kl,
                gm.as_mut_ptr(),
                gm.len(),
                gs.as_mut_ptr(),
                gs.len(),
            );
            if s == CONSIM_STATUS_OK {
                assert!(kl.is_finite() && gm.iter().chain(&gs).all(|v| v.is_finite()));
            } else {
                assert_eq!(kl.to_bits(), MARK, "KL written on error");
                assert!(gm.iter().chain(&gs).all(|v| v.to_bits() == MARK));
            }
        }
    }
});
